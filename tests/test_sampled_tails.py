"""The proven alias tails of synth.deploy.sampled_exact (``_tails``) against the alias sums
computed directly in ball arithmetic.

For |n| > N the tails (t11, t22, t12) of ``sum |A_n|^2/rho_n``, ``sum |c_n|^2/rho_n`` and
``sum conj(A_n c_n)/rho_n`` must contain the truth.  The truth is enclosed here
independently: the sum over N < |n| <= M term by term in arb (``_arb_sums``), plus a crude
bound of what lies beyond M, written out below from uniform bounds at
``Omega_M = (2 pi (M + 1) - |phi|)/h`` (the tail bound of the code before the per-alias
one, with ``r_n - shift <= K^2 N^2 B_m/(J_m beta)^2/w^4``):
``h j w c_n = kappa + delta_n``, ``|delta_n| <= D = |T_tau| (KN)^2/(J_m beta Omega_M^2) +
|T_wm| KN/(J_m beta Omega_M)``, ``sum_{|n|>M} w_n^-2 = S2`` (trigamma) and
``<= 2 (h/2pi)^2/(M - 1/2)``.  The beyond-M part is far narrower than the tail bound's
own radius, so containment is a sharp test: a tail bound that is low (or high) by more
than its radius fails.  Phases near 0 and near pi (Nyquist) are included, and designs on
the three plant scales of the property tests (N < 1 and N << 1).
"""
from __future__ import annotations

import math

from flint import acb, arb, ctx
from hypothesis import given, strategies as st
import pytest

from synth.deploy import sampled_exact as se
from tests.test_sampled_properties import _settings, sampled_designs


def _beyond(al, T, M, rho_min, phi):
    """Enclosures of the alias sums over |n| > M from uniform bounds (independent of
    ``_tails``): t22 = |kappa|^2 S2/(h^2 rho_min) + [-R, R], t11, t12 crude."""
    J, B, K, N, h = al.J_m, al.B_m, al.K, al.N, al.h
    kn = K * N
    Om = (al.twopi * (M + 1) - abs(arb(phi))) / h
    beta = 1 - kn * N / (J * Om * Om)
    assert beta > 0
    kap = abs(K * T[0] + T[2])
    D = abs(T[0]) * kn * kn / (J * beta * Om * Om) + abs(T[1]) * kn / (J * beta * Om)
    eps = kn * kn * B / (J * J * beta * beta * Om ** 4)
    t = arb(phi) / al.twopi
    S2 = ((acb(M + 1) + t).polygamma(1) + (acb(M + 1) - t).polygamma(1)).real
    S2 = S2 * (h / al.twopi) ** 2
    assert S2 < 2 * (h / al.twopi) ** 2 / (arb(M) - 0.5)
    R = ((2 * kap * D + D * D) / rho_min + (kap + D) ** 2 * eps / rho_min ** 2) * S2 / (h * h)
    t22 = kap * kap * S2 / (h * h * rho_min) + arb(0, R.upper())
    Ca = kn / (J * beta * Om * Om)
    t11 = Ca * Ca * S2 / rho_min
    t12 = Ca * (kap + D) / h * S2 / rho_min
    return (acb(arb(0.5 * t11.upper(), 0.5 * t11.upper())), acb(t22),
            acb(arb(0, 1), arb(0, 1)) * t12.upper())


def _check(d, fs, delay, phi, N, M, mu_frac):
    old = ctx.prec
    ctx.prec = se.PROOF_PREC
    try:
        al = se._Loop(d, fs, delay, "load").as_arb()
        mu = arb(mu_frac) * al.shift
        rho_min = al.shift - mu
        ph = acb(arb(phi))
        T = al.controller_T(ph, se._ArbOps())
        tails = se._tails(al, T[:3], N, rho_min, phi=arb(phi))
        assert tails is not None
        inner = se._arb_sums(al, ph, mu, M, T)
        head = se._arb_sums(al, ph, mu, N, T) if N else (arb(0), arb(0), acb(0))
        far = _beyond(al, T, M, rho_min, phi)
        for i, (tl, a, b, f) in enumerate(zip(tails, inner, head, far)):
            truth = acb(a) - acb(b) + f          # the exact tail lies in this ball
            assert tl.contains(truth), (i, phi, N, tl, truth)
            assert f.rad() < 1e-3 * max(tl.rad(), abs(tl.mid())) or i != 1, (f, tl)
        return tails, inner, head
    finally:
        ctx.prec = old


PHIS = [1e-9, 1e-4, 0.3, 1.7, math.pi - 1e-6, math.pi]


@pytest.mark.parametrize("phi", PHIS)
def test_tails_contain_the_direct_sum_to_20000_aliases(phi):
    # rfsea, the 1 kHz dobm/proposed design; N = 4 (the proof's truncation) and M = 20000
    from tests.test_sampled_exact import KHZ, design

    d = design("dobm/proposed", KHZ["dobm/proposed"])
    tails, inner, head = _check(d, 1000.0, 1, phi, se.PROOF_ALIASES, 20000, 0.5)
    # the bound is tight: radius of t22 below 1 % of its value (the truncated sum is
    # dominated by the leading |kappa|^2 term, which is exact)
    assert tails[1].rad() < 1e-2 * abs(tails[1].mid())


@_settings(10)
@given(sampled_designs(), st.sampled_from(PHIS + [0.01, 2.5, 3.1]),
       st.sampled_from([0, 1, 2, 4, 8]), st.sampled_from([0.0, 0.5, 0.95]))
def test_tails_contain_the_direct_sum_on_random_designs(case, phi, N, mu_frac):
    d, fs, delay = case
    _check(d, fs, delay, phi, N, 3000, mu_frac)


@_settings(12)
@given(sampled_designs(), st.sampled_from([1e-7, 1e-3, 0.02, 0.5, 2.0, math.pi - 1e-6]),
       st.sampled_from([0.0, 0.37]), st.sampled_from([-3, -1, 2, 5]))
def test_the_proofs_rewritten_terms_equal_the_loops(case, phi, rho, n):
    # _controller_Tk (sections in u = 1 - z^-1, kappa formed without the cancellation) and
    # _alias_series (c_n = (kappa + delta_n)/(h s)) are algebraic rewrites of
    # _Loop.controller_T and _Loop.alias_terms: their balls must overlap at every point
    d, fs, delay = case
    old = ctx.prec
    ctx.prec = se.PROOF_PREC
    try:
        al = se._Loop(d, fs, delay, "load", delay_fraction=rho).as_arb()
        ops = se._ArbOps()
        ph = acb(arb(phi))
        T = al.controller_T(ph, ops)
        Tk, kappa = se._controller_Tk(al, ph, ops)
        for x, y in zip(T, Tk):
            assert acb(x).overlaps(acb(y)), (x, y)
        assert kappa.overlaps(al.K * T[0] + T[2]), (kappa, al.K * T[0] + T[2])
        # the rewrite is no looser than the sum (up to rounding at 1e-20 of its value)
        ref = al.K * T[0] + T[2]
        assert kappa.rad() <= max(2 * ref.rad(), 1e-20 * abs(kappa).upper()), (kappa, ref)
        got = se._alias_series(al, ph, n, ops, Tk, kappa)
        ref = al.alias_terms(ph, n, ops, T=T)
        for x, y in zip(got, ref):
            assert acb(x).overlaps(acb(y)), (n, x, y)
        assert abs(acb(got[1]).real - acb(ref[1]).real) <= 1e-20 + 1e-12 * abs(acb(ref[1]).real)
    finally:
        ctx.prec = old

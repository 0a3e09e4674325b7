"""Exact passivity certificate: boundary tests, grid agreement, Routh, DC binding."""
import math
from fractions import Fraction

import numpy as np
import pytest

from tests.fixtures import RFSEA, RFSEA_MISMATCH, STRUCTURES, make_design
from synth.certification.certify import certify, nonnegative_on_halfline, routh_hurwitz
from synth.certification.interval import kimp_interval
from synth.model.core import PortModel

DENSE = np.concatenate([[0.0], np.geomspace(1e-6, 1e8, 200001)])


@pytest.mark.parametrize("arch,ff", STRUCTURES)
@pytest.mark.parametrize("port", ["spring", "load"])
def test_boundary_at_largest_passive_kimp(arch, ff, port):
    """A design at its largest passive K_imp passes; at K_imp (1 + 1e-4) it fails."""
    base = make_design(arch, ff, RFSEA, K_p=1.0, K_d=0.05, f_dob_hz=50.0, K_imp=0.0)
    iv = kimp_interval(base, port)
    if not iv.feasible or iv.hi == 0.0:
        pytest.skip(f"no positive passive K_imp for {arch}/{ff} at the {port} port")
    at = certify(base.with_gains(K_imp=iv.hi), port)
    past = certify(base.with_gains(K_imp=iv.hi * (1 + 1e-4)), port)
    assert at.passive, at.reason
    assert not past.passive
    assert past.margin < 0 <= at.margin + 1e-9 * RFSEA.B_l


def test_boundary_cases_exist_for_every_architecture():
    """The skip above must not hide whole architectures: each has a boundary at the load port."""
    for arch in ("none", "dobm", "dobt"):
        base = make_design(arch, "zero", RFSEA, K_imp=0.0)
        iv = kimp_interval(base, "load")
        assert iv.feasible and 0 < iv.hi < math.inf


def _random_designs(n, seed):
    rng = np.random.default_rng(seed)
    for i in range(n):
        arch, ff = STRUCTURES[i % len(STRUCTURES)]
        plant = RFSEA_MISMATCH if i % 2 else RFSEA
        yield make_design(arch, ff, plant,
                          K_p=float(10 ** rng.uniform(-1, 1)), K_d=float(10 ** rng.uniform(-2, -1)),
                          f_dob_hz=float(10 ** rng.uniform(1, 2)),
                          K_imp=float(rng.uniform(0, 2.5) * RFSEA.K),
                          B_imp=float(rng.choice([0.0, rng.uniform(0, 50)])))


@pytest.mark.parametrize("port", ["spring", "load"])
def test_exact_verdict_agrees_with_dense_grid(port):
    """Wherever a dense log grid's minimum is clear of zero, the verdicts agree, and the
    exact margin is never above the grid minimum (the grid only samples the infimum)."""
    n_clear = 0
    for d in _random_designs(70, seed=1 if port == "load" else 2):
        c = certify(d, port)
        pm = PortModel.from_design(d)
        shift = d.plant.B_l if port == "load" else 0.0
        grid_min = float(np.min(pm.re_z_spring(DENSE))) + shift
        assert c.margin <= grid_min + 1e-9 * max(1.0, abs(grid_min))
        if not c.stable:
            assert not c.passive
            continue
        if abs(grid_min) > 1e-3 * d.plant.B_l:
            n_clear += 1
            assert c.passive == (grid_min > 0), (d, c, grid_min)
    assert n_clear > 40


def test_margin_matches_grid_minimum_where_it_is_interior():
    d = make_design("none", "zero", RFSEA, K_p=1.0, K_d=0.05, K_imp=1.5 * RFSEA.K)
    c = certify(d, "spring")
    pm = PortModel.from_design(d)
    w = np.geomspace(c.worst_omega / 1.01, c.worst_omega * 1.01, 20001)
    re = pm.re_z_spring(w)
    np.testing.assert_allclose(c.margin, re.min(), rtol=1e-9)
    np.testing.assert_allclose(c.worst_omega, w[np.argmin(re)], rtol=1e-5)


def test_binding_frequency_at_dc_is_found():
    """DOBm without feedforward: the Q-filter lag gives negative damping as w -> 0, so the
    binding frequency is w = 0 - a grid starting at 1 Hz would miss the violation."""
    d = make_design("dobm", "zero", RFSEA, K_p=1.0, K_d=0.05, f_dob_hz=50.0, K_imp=RFSEA.K)
    c = certify(d, "spring")
    assert not c.passive
    assert c.worst_omega == 0.0
    pm = PortModel.from_design(d)
    grid_from_1hz = np.geomspace(2 * np.pi, 1e5, 2000)
    assert pm.re_z_spring(grid_from_1hz).min() > c.margin


def test_unstable_loop_is_not_passive():
    d = make_design("none", "zero", RFSEA, K_p=-2.0, K_d=0.05)  # positive torque feedback
    c = certify(d, "load")
    assert not c.stable and not c.passive
    assert "unstable" in c.reason


def test_routh_agrees_with_roots():
    rng = np.random.default_rng(3)
    for _ in range(400):
        deg = int(rng.integers(1, 8))
        roots = []
        while len(roots) < deg:
            re = rng.normal() * 10 ** rng.uniform(-2, 3)
            im = rng.normal() * 10 ** rng.uniform(-2, 3)
            if len(roots) <= deg - 2 and rng.random() < 0.5:
                roots += [complex(re, im), complex(re, -im)]
            else:
                roots.append(complex(re, 0))
        c = np.real(np.poly(roots))[::-1]
        expect = all(r.real < 0 for r in roots)
        if min(abs(r.real) for r in roots) < 1e-6 * max(abs(r) for r in roots):
            continue  # too close to the axis for the float roots to be the reference
        assert routh_hurwitz([Fraction(v) for v in c]) == expect


def test_nonnegative_on_halfline_known_cases():
    F = Fraction
    assert nonnegative_on_halfline([F(1), F(-2), F(1)])          # (x - 1)^2
    assert not nonnegative_on_halfline([F(1) - F(1, 10**12), F(-2), F(1)])  # (x - 1)^2 - 1e-12
    assert nonnegative_on_halfline([F(2), F(3), F(1)])           # (x + 1)(x + 2): roots negative
    assert not nonnegative_on_halfline([F(-1), F(0), F(1)])      # x^2 - 1
    assert nonnegative_on_halfline([F(0), F(1)])                 # x: zero at 0 only
    assert not nonnegative_on_halfline([F(0), F(-1)])
    assert nonnegative_on_halfline([F(0), F(0), F(1), F(-2), F(1)])  # x^2 (x - 1)^2
    assert nonnegative_on_halfline([F(0), F(1), F(-2), F(1)])    # x (x - 1)^2
    assert not nonnegative_on_halfline([F(-1), F(3), F(-3), F(1)])  # (x - 1)^3


def test_marginal_mode_at_dc_is_rejected_not_crashing():
    """DOBm with K_p = 0 (allowed by the spec): Delta(0) = N_ref(0) = 0, a marginal mode
    that cancels in Z_s.  The certificate must say 'unstable', and the rendered stiffness
    is still the residue of Z_s at 0 (checked against the frequency response)."""
    d = make_design("dobm", "zero", RFSEA, K_p=0.0)
    c = certify(d, "load")
    assert not c.passive and not c.stable
    pm = PortModel.from_design(d)
    np.testing.assert_allclose(pm.rendered_stiffness, abs(1e-6 * pm.z_spring(1e-6)), rtol=1e-5)


def _asc(expr):
    """Ascending Fraction coefficients of a sympy polynomial in x (sympy: an independent
    construction of the test polynomials)."""
    import sympy as sp
    from fractions import Fraction
    x = sp.Symbol("x")
    return [Fraction(int(c.p), int(c.q)) for c in reversed(sp.Poly(expr, x).all_coeffs())]


def test_positive_roots_with_a_double_root():
    """A repeated positive root (possible for the stationary polynomial at a tangency)
    is found once, to the requested relative width."""
    import sympy as sp
    from fractions import Fraction
    from synth.certification.polynomials import positive_roots
    x = sp.Symbol("x")
    roots = positive_roots(_asc((x - sp.Rational(3, 7)) ** 2 * (x - 250) * (x + 1) * (x**2 + 2)))
    assert len(roots) == 2
    for got, want in zip(roots, [Fraction(3, 7), Fraction(250)]):
        assert abs(got - want) <= want * Fraction(1, 10**13)


def test_roots_near_the_real_axis_and_clustered():
    """Exact classification where floating root finders fail: a conjugate pair 1e-20 off
    the real axis is not a real root (its box meets the axis at 64 bits; the precision is
    raised until the exact sign test or the box decides), two real roots 1e-30 apart are
    both isolated, and a root at exactly 0 is not positive."""
    import sympy as sp
    from fractions import Fraction
    from synth.certification.polynomials import positive_roots
    x = sp.Symbol("x")
    eps = sp.Rational(1, 10**20)
    pair = (x - 1) ** 2 + eps ** 2
    assert positive_roots(_asc(pair)) == []
    assert nonnegative_on_halfline(_asc(pair))
    assert not nonnegative_on_halfline(_asc((x - 1) ** 2 - eps ** 2))  # real pair 1 +- 1e-20
    close = (x - 1) * (x - 1 - sp.Rational(1, 10**30)) * (x + 3)
    got = positive_roots(_asc(close), rel=1e-40)
    assert len(got) == 2
    assert abs(got[0] - 1) < Fraction(1, 10**38) and abs(got[1] - 1 - Fraction(1, 10**30)) < Fraction(1, 10**38)
    assert positive_roots(_asc(x * (x + 2) * (x**2 + 1))) == []
    assert nonnegative_on_halfline(_asc(x**3 * (x + 2)))
    assert not nonnegative_on_halfline(_asc(x * (x - Fraction(1, 10**200)) * (x + 2)))


def test_root_isolation_agrees_with_sympy_on_random_polynomials():
    """Second method: sympy's Sturm root count on [0, inf) and its isolating intervals agree
    with the flint isolation on 300 random integer polynomials (degrees 1-12, coefficients
    up to 1e12, a third with a squared rational factor)."""
    import random
    import sympy as sp
    from synth.certification.polynomials import positive_roots
    x = sp.Symbol("x")
    rng = random.Random(3)
    for _ in range(300):
        deg = rng.randint(1, 12)
        e = sum(rng.randint(-10**12, 10**12) * x**k for k in range(deg + 1))
        if rng.random() < 0.3:
            e = e * (x - sp.Rational(rng.randint(1, 100), rng.randint(1, 100))) ** 2
        p = sp.Poly(e, x, domain="QQ")
        if p.degree() < 1:
            continue
        c = _asc(e)
        sq = p.sqf_part()
        got = positive_roots(c)
        assert len(got) == sq.count_roots(0, None) - (1 if sq.eval(0) == 0 else 0)
        assert got == sorted(set(got))
        for g in got:  # each point within rel. 1e-12 of a root: sq changes sign around it
            lo, hi = (sp.Rational(g.numerator, g.denominator) * (1 + d * sp.Rational(1, 10**12))
                      for d in (-1, 1))
            assert sp.sign(sq.eval(lo)) * sp.sign(sq.eval(hi)) < 0
        odd = any(m % 2 and f.count_roots(0, None) - (f.eval(0) == 0) > 0
                  for f, m in sp.sqf_list(p)[1])
        assert nonnegative_on_halfline(c) == (p.LC() > 0 and not odd), e

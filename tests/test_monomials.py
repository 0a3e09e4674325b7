"""The monomial tables of the generated forms (synth.certification.monomials).

Known answers: the generated functions evaluated exactly on fractions.Fraction (their
docstring: exact expressions).  An enclosure over a box must contain the exact value at
points of the box, and the gradient enclosure must satisfy the mean-value theorem
``c(q) - c(p) in sum_i G_i (q_i - p_i)`` for two exact points of the box.  Against the
interval evaluation of the same forms (the path the tables replace), the tables must be no
wider beyond rounding.
"""
from __future__ import annotations

from fractions import Fraction
import itertools

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from synth.certification.monomials import MonomialForms, gamma, term_table
from synth.certification.robust import FORM_PARAMS, Iv, IvAD, tabulated
from synth.model.generated import COEFFS

#: a nominal plant and gains of the paper's scale (linear SEA, N/m, kg)
POINT = {"J_m": 0.05, "B_m": 0.6, "Jh_m": 0.05, "Bh_m": 0.6, "Kh": 3.5e5, "Nh": 6.0,
         "K": 3.5e5, "N": 6.0}
GAINS = (3.0, 0.03, 2 * np.pi * 30.0, 1.0)


def _exact(key, point: dict, g):
    args = [Fraction(point[n]) for n in FORM_PARAMS] + [Fraction(g)]
    args += [Fraction(x) for x in GAINS]
    return COEFFS[key](*args)


def _forms(key, names, normalized):
    values = [None if n in names else POINT[n] for n in FORM_PARAMS]
    alias = {}
    if normalized and "Nh" in names:
        values.append(None)
        alias[len(FORM_PARAMS)] = FORM_PARAMS.index("Nh")
    else:
        values.append(POINT["Nh"] if normalized else 1.0)
    values += list(GAINS)
    return MonomialForms(key, values, [FORM_PARAMS.index(n) for n in names], alias)


def test_the_table_is_the_generated_polynomial():
    """Every term table, evaluated exactly, equals the generated function at a point."""
    pt = {n: Fraction(i + 2, 3) for i, n in enumerate(FORM_PARAMS)}
    args = [pt[n] for n in FORM_PARAMS] + [Fraction(5, 7)] + [Fraction(k + 1, 4) for k in range(4)]
    for key in COEFFS:
        exact = COEFFS[key](*args)
        for name, coeffs in term_table(key).items():
            for (c, x), want in zip(coeffs, exact[name]):
                got = sum((int(ct) * np.prod([a ** int(e) for a, e in zip(args, et)])
                           for ct, et in zip(c, x)), Fraction(0))
                assert got == want, (key, name)


@settings(max_examples=30, deadline=None)
@given(key=st.sampled_from(sorted(COEFFS)), which=st.integers(1, 2 ** 8 - 1),
       width=st.floats(1e-6, 0.5), t=st.lists(st.floats(0, 1), min_size=16, max_size=16),
       normalized=st.booleans())
def test_enclosures_contain_the_exact_values_and_satisfy_the_mean_value_theorem(
        key, which, width, t, normalized):
    names = [n for i, n in enumerate(FORM_PARAMS) if which >> i & 1]
    lo = np.array([[POINT[n] * (1 - width) for n in names]])
    hi = np.array([[POINT[n] * (1 + width) for n in names]])
    f = tabulated(_forms(key, names, normalized), lo, hi, True)
    p = dict(POINT)
    q = dict(POINT)
    for i, n in enumerate(names):
        p[n] = float(lo[0, i] + t[i] * (hi[0, i] - lo[0, i]))
        q[n] = float(lo[0, i] + t[8 + i] * (hi[0, i] - lo[0, i]))
    gp = p["Nh"] if normalized else 1.0
    gq = q["Nh"] if normalized else 1.0
    ep, eq = _exact(key, p, gp), _exact(key, q, gq)
    for name in ep:
        for c, vp, vq in zip(f[name], ep[name], eq[name]):
            if isinstance(c, int):
                assert c == 0 and vp == 0
                continue
            v = c.v if isinstance(c, IvAD) else c
            assert Fraction(float(v.lo[0])) <= vp <= Fraction(float(v.hi[0]))
            # mean value: c(q) - c(p) = sum_i g_i(xi) (q_i - p_i), g_i(xi) in G_i
            lo_s = hi_s = Fraction(0)
            grads = c.g if isinstance(c, IvAD) else [0] * len(names)
            for gi, n in zip(grads, names):
                dq = Fraction(q[n]) - Fraction(p[n])
                if isinstance(gi, int):
                    continue
                a, b = Fraction(float(gi.lo[0])) * dq, Fraction(float(gi.hi[0])) * dq
                lo_s += min(a, b)
                hi_s += max(a, b)
            assert lo_s <= vq - vp <= hi_s, (key, name)


@pytest.mark.parametrize("key", sorted(COEFFS))
def test_tables_are_no_wider_than_the_interval_evaluation(key):
    """Three uncertain parameters, 40 random boxes: the table's widths are at most the
    interval forms' (plus rounding) -- grouping the terms by monomial never loses."""
    names = ["B_m", "Jh_m", "K"]
    rng = np.random.default_rng(1)
    base = np.array([POINT[n] for n in names])
    lo = base * (1 - 0.3 * rng.random((40, 3)))
    hi = lo * (1 + 0.2 * rng.random((40, 3)))
    new = tabulated(_forms(key, names, True), lo, hi, True)
    args = []
    for n in FORM_PARAMS:
        if n in names:
            j = names.index(n)
            args.append(IvAD(Iv(lo[:, j], hi[:, j]), [Iv(np.ones(40)) if k == j else 0
                                                      for k in range(3)]))
        else:
            args.append(POINT[n])
    old = COEFFS[key](*args, POINT["Nh"], *GAINS)
    slack = 1 + 1e-8
    for name in old:
        for a, b in zip(old[name], new[name]):
            if not isinstance(a, IvAD):
                continue
            for x, y in itertools.chain([(a.v, b.v)], zip(a.g, b.g)):
                if isinstance(x, int):
                    assert isinstance(y, int) or np.all((y.lo <= 0) & (y.hi >= 0))
                    continue
                assert np.all(y.hi - y.lo <= (x.hi - x.lo) * slack + 1e-9 * np.abs(x.hi)), name


def test_gamma_is_the_rounding_constant():
    """gamma_n >= n u / (1 - n u) (Higham, Lemma 3.1), computed exactly."""
    for n in (1, 7, 60):
        u = Fraction(1, 2 ** 53)
        assert Fraction(gamma(n)) >= n * u / (1 - n * u)

"""Exact polynomial helpers shared by the certificates (certify, interval, lmi).

A polynomial is a list of coefficients in ascending powers (index i multiplies x^i),
usually of :class:`fractions.Fraction`; ``x`` is omega^2 for the real-part polynomials.

Exact real roots (python-flint).  A polynomial is split into square-free factors
(``fmpz_poly.factor_squarefree``, exact).  The roots of a square-free factor ``f`` of
degree n are enclosed by FLINT's ``complex_roots`` (acb boxes, each refined to a relative
accuracy of at least the working precision).  A box is classified only by exact tests:

* its imaginary part excludes 0: it holds a non-real root;
* its real part [a, b] (exact dyadic rationals) has f(a) f(b) < 0 in fmpq arithmetic, or
  f(a) = 0 or f(b) = 0: the real segment [a, b], which lies in the box, holds a real root.

Each box encloses a root (FLINT's guarantee).  When every box is classified, the boxes
are pairwise disjoint (checked) and their number is n (checked), so each box holds
exactly one root and the real roots are exactly the classified real segments, each an
isolating interval.  An exact root at x = 0 is taken out first.  Otherwise (a non-real root whose box still meets
the real axis, a box not yet narrow enough) the precision is doubled; past
:data:`MAX_PREC` bits an :class:`ArithmeticError` is raised, never a guess.
"""
from __future__ import annotations

from fractions import Fraction

from flint import ctx, fmpq, fmpq_poly, fmpz_poly

from ..model.blocks import poly_trim as trim  # noqa: F401  (``c`` without trailing zeros)

MAX_PREC = 1 << 14  # bits; the polynomials of a design need 64 (the stationary points 64-128)


def zip_pad(*lists):
    """zip of coefficient lists, the shorter ones padded with Fraction(0)."""
    n = max(len(v) for v in lists)
    padded = [list(v) + [Fraction(0)] * (n - len(v)) for v in lists]
    return zip(*padded)


def frac_polyval(c, x) -> Fraction:
    """Exact value at the rational ``x`` of the ascending rational coefficients ``c``
    (python-flint's fmpq_poly evaluation)."""
    x = Fraction(x)
    v = to_flint(c)(fmpq(x.numerator, x.denominator))
    return Fraction(int(v.p), int(v.q))


def to_flint(c) -> fmpq_poly:
    """The fmpq_poly of ascending rational coefficients (Fraction, int or float values)."""
    return fmpq_poly([fmpq(v.numerator, v.denominator) if isinstance(v, (Fraction, int))
                      else fmpq(*Fraction(v).as_integer_ratio()) for v in c])


def from_flint(p: fmpq_poly) -> list[Fraction]:
    """Ascending Fraction coefficients of ``p`` ([0] for the zero polynomial)."""
    return [Fraction(int(v.p), int(v.q)) for v in p.coeffs()] or [Fraction(0)]


def _exact(a) -> Fraction:
    """The exact value of an exact arb (a midpoint or a radius) as a Fraction."""
    m, e = a.man_exp()
    m, e = int(m), int(e)
    return Fraction(m * 2 ** e) if e >= 0 else Fraction(m, 2 ** -e)


def _sign(f: fmpq_poly, x: Fraction) -> int:
    """Exact sign of f(x) at a rational x."""
    v = f(fmpq(x.numerator, x.denominator))
    return (v > 0) - (v < 0)


def _descartes(f: fmpz_poly) -> int:
    """Sign variations of the coefficients of f: the number of positive roots of f, up to
    an even number (Descartes' rule of signs, exact)."""
    signs = [c > 0 for c in f.coeffs() if c != 0]
    return sum(1 for u, v in zip(signs, signs[1:]) if u != v)


def _classify(f: fmpz_poly, boxes, rel: Fraction):
    """Real roots of square-free f from its root boxes as [(a, b, mid)], or None if a box
    is not yet classified or not narrow enough (see the module docstring)."""
    n_real, n_complex, out = 0, 0, []
    fq = fmpq_poly(f)
    for box, _ in boxes:
        if not box.imag.contains(0):
            n_complex += 1
            continue
        mid, rad = _exact(box.real.mid()), _exact(box.real.rad())
        a, b = mid - rad, mid + rad
        sa, sb = _sign(fq, a), _sign(fq, b)
        if sa == 0 or sb == 0:
            r = a if sa == 0 else b
            out.append((r, r, r))
        elif sa != sb:
            if rad > rel * abs(mid):
                return None  # real but not yet narrow enough
            out.append((a, b, mid))
        else:
            return None      # the box meets the real axis but shows no sign change: refine
        n_real += 1
    if n_real + n_complex != f.degree():
        return None
    for i in range(len(boxes)):
        for j in range(i):
            if boxes[i][0].overlaps(boxes[j][0]):
                return None
    return sorted(out)


def real_roots(f: fmpz_poly, rel=Fraction(1, 10**13)) -> list[tuple[Fraction, Fraction, Fraction]]:
    """Exact isolating intervals of the real roots of a square-free integer polynomial.

    Returns ``[(a, b, mid)]`` in ascending order: each [a, b] holds exactly one real root,
    with f(a) f(b) < 0 or a = b the root itself; ``mid`` is a point of [a, b] (the centre of
    FLINT's enclosure) with b - a <= 2 rel |mid|.
    """
    if f.degree() < 1:
        return []
    if f.coeffs()[0] == 0:   # the root x = 0 exactly (once: f is square-free)
        zero = Fraction(0)
        return sorted([(zero, zero, zero)] + real_roots(f // fmpz_poly([0, 1]), rel))
    prec = 64
    while prec <= MAX_PREC:
        with ctx.workprec(prec):
            boxes = f.complex_roots()
        got = _classify(f, boxes, rel)
        if got is not None:
            return got
        prec *= 2
    raise ArithmeticError(f"real roots of a degree-{f.degree()} polynomial not isolated "
                          f"at {MAX_PREC} bits")


def squarefree_factors(c) -> list[tuple[fmpz_poly, int]]:
    """Square-free factorisation of the ascending rational coefficients ``c`` (not all zero):
    [(f, multiplicity)] with integer f of degree >= 1 (exact, FLINT)."""
    _, factors = to_flint(trim(c)).numer().factor_squarefree()
    return [(f, int(m)) for f, m in factors if f.degree() >= 1]


def positive_root_intervals(f: fmpz_poly, rel=Fraction(1, 10**13)) -> list[Fraction]:
    """The roots of square-free f in (0, inf), each as a point of an exact isolating
    interval of relative width <= 2 ``rel`` (ascending)."""
    if _descartes(f) == 0:
        return []
    out, fq = [], fmpq_poly(f)
    for a, b, mid in real_roots(f, rel):
        if b <= 0:
            continue
        if a <= 0:  # the interval holds 0: the root is 0 if f(0) = 0, else it lies on the side
            s0 = _sign(fq, Fraction(0))  # of 0 where f changes sign
            if s0 == 0 or s0 == _sign(fq, b):
                continue
        if mid > 0:
            out.append(mid)
        else:  # cannot happen with b - a <= 2 rel |mid|, rel < 1, and a root in (0, b]
            raise ArithmeticError("positive root without a positive enclosure centre")
    return out


def positive_roots(coeffs_ascending, rel: float = 1e-13) -> list[Fraction]:
    """Roots in (0, inf) of the polynomial with ascending rational coefficients (each root
    once, whatever its multiplicity): exactly isolated, each given by the centre of an
    isolating interval of relative width at most 2 ``rel``; ascending."""
    c = trim([Fraction(v) for v in coeffs_ascending])
    if len(c) < 2:
        return []
    rel_q = Fraction(rel)
    return sorted(x for f, _ in squarefree_factors(c) for x in positive_root_intervals(f, rel_q))


def has_positive_root(f: fmpz_poly) -> bool:
    """Exact: does square-free f have a root in (0, inf)?"""
    v = _descartes(f)
    if v % 2 == 1:
        return True   # Descartes: an odd number of positive roots
    if v == 0:
        return False
    return bool(positive_root_intervals(f, Fraction(1, 2)))

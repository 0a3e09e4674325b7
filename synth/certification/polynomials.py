"""Exact polynomial helpers shared by the certificates (certify, interval, lmi).

A polynomial is a list of coefficients in ascending powers (index i multiplies x^i),
usually of :class:`fractions.Fraction`; ``x`` is omega^2 for the real-part polynomials.
"""
from __future__ import annotations

from fractions import Fraction

import sympy as sp

X = sp.Symbol("x")  # the variable of the sympy form of a polynomial (x = omega^2)


def trim(c) -> list:
    """``c`` without its trailing zero coefficients (at least one coefficient is kept)."""
    c = list(c)
    while len(c) > 1 and c[-1] == 0:
        c.pop()
    return c


def zip_pad(*lists):
    """zip of coefficient lists, the shorter ones padded with Fraction(0)."""
    n = max(len(v) for v in lists)
    padded = [list(v) + [Fraction(0)] * (n - len(v)) for v in lists]
    return zip(*padded)


def frac_polyval(c, x):
    """Exact Horner evaluation of the ascending coefficients ``c`` at ``x`` (Fraction)."""
    out = Fraction(0)
    for a in reversed(c):
        out = out * x + a
    return out


def sympy_poly(coeffs_ascending) -> sp.Poly:
    """The sympy Poly over QQ in :data:`X` of ascending Fraction coefficients."""
    return sp.Poly([sp.Rational(c.numerator, c.denominator) for c in reversed(coeffs_ascending)],
                   X, domain="QQ")

"""Symbolic derivation of the SEA port dynamics from the block equations (sympy).

The blocks come from the block table :mod:`synth.model.blocks` (evaluated on sympy
symbols); this module turns them into the closed forms used by synth.  It is
slow (seconds to a minute per structure) and is *not* imported at run time: the
script ``scripts/generate_model.py`` runs it once and writes the generated module
``synth/model/generated.py``; a test checks that regeneration reproduces it.

Conventions (see ``docs/model.md`` for the full derivation):

* Laplace variable ``s``; ``omega`` in rad/s.
* Spring coordinates: the load velocity ``w_l`` is positive *into* the actuator, so the
  spring force is ``tau_s = K/s (w_l + N w_m)`` and the port impedance is
  ``Z_s = tau_s / w_l``.  ``N`` [m/rad] maps motor angle to spring deflection.
* Motor: ``(J_m s + B_m) w_m = u - N tau_s + d``.
* Torque law: ``u = C (tau_ref - tau_s) + C_ff tau_ref - dhat`` with
  ``C = g (K_p + K_d s)`` (``g = N`` for the normalised convention, ``g = 1`` raw).
* Impedance law: ``tau_ref = I w_l`` with ``I = K_imp/s + B_imp``.
* Q filter: ``Q = w_q^2 / (s^2 + 2 zeta w_q s + w_q^2)``.
* DOBm: ``dhat = Q (Pm^-1 w_m - u)`` with ``Pm^-1 = Jh_m s + Bh_m`` (nominal motor).
* DOBt: ``dhat = Q (Pt^-1 tau_s - u)`` with
  ``Pt^-1 = (s (Jh_m s + Bh_m) + K N^2) / (K N)`` (nominal motor against a fixed load).
"""
from __future__ import annotations

import sympy as sp

from . import blocks as blk
from .structures import STRUCTURE_KEYS  # the structures derived (scripts/generate_model.py)

__all__ = ["STRUCTURE_KEYS", "PARAM_NAMES", "P", "PARAMS", "K_imp", "B_imp", "s", "w", "x",
           "pt_inv_num", "feedforward_polys", "block_equations", "port_polynomials",
           "real_part_polynomials", "derive"]

s = sp.Symbol("s")
w = sp.Symbol("w", real=True)  # omega [rad/s]
x = sp.Symbol("x", nonnegative=True)  # omega^2

PARAM_NAMES = blk.PARAM_NAMES
P = {n: sp.Symbol(n, positive=True) for n in PARAM_NAMES}
K_imp, B_imp = sp.symbols("K_imp B_imp", positive=True)
PARAMS = blk.Params(**P)   # the block table evaluated on these symbols


def _in_s(coeffs):
    """An ascending coefficient list of the block table as a sympy expression in s."""
    return sum((sp.sympify(c) * s**k for k, c in enumerate(coeffs)), sp.Integer(0))


def pt_inv_num():
    """Numerator of the nominal torque-plant inverse, Pt^-1 = pt_inv_num / (K N)."""
    return _in_s(blk.ARCHITECTURE_TABLE["dobt"][1](PARAMS)[0])


def feedforward_polys(architecture: str, feedforward: str):
    """C_ff = c_n / c_d as polynomials in s (exact, no cancellation), from the block table."""
    num, den = blk.feedforward(architecture, feedforward, PARAMS)
    return _in_s(num), _in_s(den)


def block_equations(architecture: str, feedforward: str):
    """Polynomial block equations ``A(s) X = b_w w_l + b_r tau_ref + b_d d`` in sympy.

    :func:`synth.model.blocks.loop_matrix` (the block table) with every entry written as
    a polynomial in ``s``.  Unknowns ``X = [w_m, tau_s, u, dhat, f]`` where
    ``f = C_ff tau_ref``; ``det A`` is the unreduced characteristic polynomial of the loop
    with the load velocity imposed.
    """
    A, b_w, b_r, b_d = blk.loop_matrix(architecture, feedforward, PARAMS)
    return (sp.Matrix([[_in_s(e) for e in row] for row in A]),
            sp.Matrix([_in_s(e) for e in b_w]), sp.Matrix([_in_s(e) for e in b_r]),
            sp.Matrix([_in_s(e) for e in b_d]))


def port_polynomials(architecture: str, feedforward: str):
    """Delta, N_w, N_ref, N_d with tau_s = (N_w w_l + N_ref tau_ref + N_d d) / Delta."""
    A, b_w, b_r, b_d = block_equations(architecture, feedforward)
    col = 1  # tau_s
    Delta = sp.expand(A.det(method="berkowitz"))

    def cramer(b):
        Ab = A.copy()
        Ab[:, col] = b
        return sp.expand(Ab.det(method="berkowitz"))

    return Delta, cramer(b_w), cramer(b_r), cramer(b_d)


def _re_im_on_axis(poly):
    """Real and imaginary parts of poly(j w) as polynomials in w."""
    pw = sp.expand(poly.subs(s, sp.I * w))
    return sp.expand(sp.re(pw)), sp.expand(sp.im(pw))


def _in_x(expr_w):
    """An even polynomial in w, rewritten in x = w^2 (exact)."""
    p = sp.Poly(expr_w, w)
    out = sp.Integer(0)
    for (k,), c in p.terms():
        if k % 2:
            raise ValueError("odd power in an even polynomial")
        out += c * x ** (k // 2)
    return sp.expand(out)


def real_part_polynomials(Delta, N_w, N_ref):
    """Numerator polynomials (in x = w^2) of Re Z_s(jw) = (R_0 + B_imp R_B + K_imp R_K) / D.

    Z_s = N_w/Delta + N_ref/Delta * (K_imp + B_imp s)/s.  The pole at s = 0 is deflated
    exactly: Re[K_imp N_ref/(j w Delta)] = K_imp Im[N_ref conj(Delta)] / (w |Delta|^2), and
    Im[N_ref conj(Delta)] is odd in w, so the division by w is exact.
    """
    dr, di = _re_im_on_axis(Delta)
    nwr, nwi = _re_im_on_axis(N_w)
    nrr, nri = _re_im_on_axis(N_ref)
    R_0 = _in_x(sp.expand(nwr * dr + nwi * di))
    R_B = _in_x(sp.expand(nrr * dr + nri * di))
    im_r = sp.expand(nri * dr - nrr * di)
    R_K = _in_x(sp.expand(sp.cancel(im_r / w)))
    D = _in_x(sp.expand(dr**2 + di**2))
    return R_0, R_B, R_K, D


def derive(architecture: str, feedforward: str) -> dict:
    """All closed forms of one structure, as sympy polynomials (ascending coefficient lists)."""
    Delta, N_w, N_ref, N_d = port_polynomials(architecture, feedforward)
    R_0, R_B, R_K, D = real_part_polynomials(Delta, N_w, N_ref)

    def coeffs(expr, var):
        p = sp.Poly(expr, var)
        deg = p.degree()
        return [sp.expand(p.coeff_monomial(var**k)) for k in range(deg + 1)]

    return {
        "Delta": coeffs(Delta, s), "N_w": coeffs(N_w, s), "N_ref": coeffs(N_ref, s),
        "N_d": coeffs(N_d, s),
        "R_0": coeffs(R_0, x), "R_B": coeffs(R_B, x), "R_K": coeffs(R_K, x), "D": coeffs(D, x),
    }

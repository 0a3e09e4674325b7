"""Exact feasible interval of K_imp for fixed other gains.

Z_s is affine in K_imp and Delta does not depend on it, so with
A(x) = R_0 + B_imp R_B + (shift - margin) D the port condition reads
A(x) + K_imp R_K(x) >= 0 for all x = w^2 >= 0: an intersection of half-lines, i.e. an
interval [lo, hi] (possibly empty, possibly not containing 0).  Its ends are found from
the exactly isolated stationary points of h(x) = -A(x)/R_K(x), then each end is
confirmed by the exact certificate (:func:`synth.certification.certify.nonnegative_on_halfline`)
and pulled inwards by a few ulps if rounding put it outside.
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
import math

from .certify import nonnegative_on_halfline, routh_hurwitz
from .polynomials import from_flint, frac_polyval, positive_roots, to_flint, trim, zip_pad
from ..model.core import Design, coefficient_forms


@dataclass(frozen=True)
class KimpInterval:
    """Feasible K_imp values [N/m] of a design at a port (exact verdicts at both ends)."""

    lo: float
    hi: float            # may be inf
    feasible: bool       # non-empty within K_imp >= 0, and Delta Hurwitz
    stable: bool
    binding_omega_hi: float  # frequency [rad/s] where the upper end binds (inf: as w -> inf)
    ratio: float         # rendered stiffness per unit K_imp, N_ref(0)/Delta(0)


def _forms(design: Design):
    g = design.gains
    return coefficient_forms(design.plant, design.structure, g.K_p, g.K_d, g.w_q,
                             g.q_damping, exact=True)


def _ok(A, RK, K: Fraction) -> bool:
    return nonnegative_on_halfline([a + K * r for a, r in zip_pad(A, RK)])


def kimp_interval(design: Design, port: str = "load", required_margin: float = 0.0) -> KimpInterval:
    """Exact set of K_imp >= 0 that make ``design`` (its K_imp ignored) passive at ``port``."""
    f = _forms(design)
    p, g = design.plant, design.gains
    delta = trim(f["Delta"])
    stable = routh_hurwitz(delta)
    ratio = f["N_ref"][0] / delta[0] if delta[0] != 0 else Fraction(0)
    shift = Fraction(p.B_l) if port == "load" else Fraction(0)
    B_imp, m = Fraction(g.B_imp), Fraction(required_margin)
    A = trim([a + B_imp * b + (shift - m) * d for a, b, d in zip_pad(f["R_0"], f["R_B"], f["D"])])
    RK = trim(list(f["R_K"]))
    empty = KimpInterval(math.nan, math.nan, False, stable, math.nan, float(ratio))
    if not stable:
        return empty
    lo, hi = Fraction(0), None  # residue >= 0 with ratio >= 0 requires K_imp >= 0 (we keep K_imp >= 0)
    if ratio < 0:
        hi = Fraction(0)  # K_imp > 0 would give a negative residue at s = 0
    x_hi = math.nan
    if all(c == 0 for c in RK):
        if not nonnegative_on_halfline(A):
            return empty
        return KimpInterval(0.0, 0.0 if hi == 0 else math.inf, True, stable, math.nan, float(ratio))
    pA, pR = to_flint(A), to_flint(RK)
    gcd = pA.gcd(pR)
    cands = [Fraction(0)]
    if gcd.degree() > 0:
        # A common factor: divide it out of h = -A/R_K (h is continuous through its roots)
        # but keep classifying each x by the sign of the *original* R_K.  At a common
        # root both constraints apply.
        cands += positive_roots(from_flint(gcd))
        pA, pR = pA // gcd, pR // gcd  # exact: gcd divides both
    stat = pA.derivative() * pR - pA * pR.derivative()
    if stat.degree() > 0:
        cands += positive_roots(from_flint(stat))
    Ac, Rc = from_flint(pA), from_flint(pR)
    best_hi, best_lo = None, None
    for xv in cands:
        r_red = frac_polyval(Rc, xv)
        if r_red == 0:
            continue
        h = -frac_polyval(Ac, xv) / r_red
        r = frac_polyval(RK, xv)
        if r <= 0 and (best_hi is None or h < best_hi[0]):
            best_hi = (h, xv)
        if r >= 0 and (best_lo is None or h > best_lo[0]):
            best_lo = (h, xv)
    lcR = RK[-1] if len(RK) else Fraction(0)
    # x -> inf (sign of the original R_K, value of the reduced ratio)
    if len(Ac) == len(Rc):
        h_inf = -Ac[-1] / Rc[-1]
    elif len(Ac) < len(Rc):
        h_inf = Fraction(0)
    else:
        h_inf = None  # |h| -> inf: binds nothing if the sign is favourable, else infeasible
        if (Ac[-1] > 0) != (Rc[-1] > 0):  # h -> +inf on R<0 or -inf on R>0: fine
            pass
        elif lcR < 0:
            h_inf = Fraction(-10**300)
        else:
            h_inf = Fraction(10**300)
    if h_inf is not None:
        if lcR < 0 and (best_hi is None or h_inf < best_hi[0]):
            best_hi = (h_inf, math.inf)
        if lcR > 0 and (best_lo is None or h_inf > best_lo[0]):
            best_lo = (h_inf, math.inf)
    if best_lo is not None and best_lo[0] > lo:
        lo = best_lo[0]
    if best_hi is not None:
        hi = best_hi[0] if hi is None else min(hi, best_hi[0])
        x_hi = best_hi[1]
    if hi is not None and lo > hi:
        # Rounding of the isolated stationary points can make a one-point interval look
        # empty (e.g. DOBt + proposed C_ff at the spring port: feasible only at K_imp = K).
        if lo - hi > Fraction(1, 10**9) * max(abs(hi), Fraction(1)):
            return empty
        for c in (hi, lo, (lo + hi) / 2, Fraction(float(hi)), Fraction(float(lo))):
            for k in _neighbours(float(c)):
                if k >= 0 and _ok(A, RK, Fraction(k)):
                    w_hi = math.inf if x_hi == math.inf else math.sqrt(float(x_hi))
                    return KimpInterval(k, k, True, stable, w_hi, float(ratio))
        return empty
    # confirm both ends exactly; pull inwards if rounding of the stationary point left them out
    lo_f = _confirm(A, RK, lo, up=True)
    hi_f = math.inf if hi is None else _confirm(A, RK, hi, up=False)
    if lo_f is None or hi_f is None or lo_f > hi_f:
        return empty
    w_hi = math.inf if x_hi == math.inf else (math.sqrt(float(x_hi)) if not _isnan(x_hi) else math.nan)
    return KimpInterval(lo_f, hi_f, True, stable, w_hi, float(ratio))


def _neighbours(k: float, n: int = 4):
    """k and the few floats on either side of it."""
    out = [k]
    lo = hi = k
    for _ in range(n):
        lo, hi = math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)
        out += [lo, hi]
    return out


def _isnan(v) -> bool:
    return isinstance(v, float) and math.isnan(v)


def _confirm(A, RK, K: Fraction, up: bool):
    """Largest (or smallest, ``up``) float near K that the exact test accepts."""
    k = float(K)
    for step in (0.0, 1e-14, 1e-12, 1e-10, 1e-8):
        cand = k * (1 + step) if up else k * (1 - step)
        if k == 0.0:
            cand = 0.0
        if _ok(A, RK, Fraction(cand)):
            return cand
    return None

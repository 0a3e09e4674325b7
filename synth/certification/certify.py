"""Exact, grid-free passivity certificates of a fixed design.

Method (``docs/certification.md``): all arithmetic of the verdict is exact rational
arithmetic on the binary values of the parameters (every float is a rational).

1. Internal stability: the unreduced characteristic polynomial Delta(s) (load velocity
   imposed; every controller mode, cancelled feedforward modes included) is tested by
   an exact Routh array: Hurwitz iff every first-column entry is non-zero and of one sign.
2. The pole of Z_s at s = 0 (from the impedance integrator) must have a non-negative
   residue K_imp N_ref(0)/Delta(0); Z_s must not be improper by more than one degree.
3. Re Z_s(j w) + shift - margin >= 0 for all w >= 0, with shift = 0 (spring port) or
   B_l (load port: Re{J_l s + B_l + Z_s} = Re Z_s + B_l and Y = 1/(J_l s + B_l + Z_s)
   is positive real iff its inverse is).  Written over D(x) = |Delta(j w)|^2 > 0 this is
   a polynomial P(x) = R(x) + (shift - margin) D(x) >= 0 on x = w^2 in [0, inf), decided
   by an exact square-free decomposition and exact real-root isolation (python-flint:
   FLINT's root enclosures classified by exact sign tests, :mod:`.polynomials`).

The reported ``margin`` (min_w Re Z_s + shift, N s/m) and its ``worst_omega`` come from
the exactly isolated stationary points of Re Z_s(x), evaluated in rational arithmetic.
"""
from __future__ import annotations

from dataclasses import dataclass, asdict, field
from fractions import Fraction
import math

from ..display import fmt, html_table
from ..model.blocks import port_numerator
from ..model.core import Design, coefficient_forms
from .polynomials import (from_flint, frac_polyval, has_positive_root, positive_roots,
                          squarefree_factors, to_flint, trim, zip_pad)
from ..units import units_of

PORTS = ("spring", "load")
METHOD = ("exact-rational: Routh(Delta) + residue at 0 + nonnegativity of Re numerator in w^2 "
          "(square-free factors, exactly isolated real roots)")


@dataclass(frozen=True)
class Certificate:
    """Passivity certificate of one port of one design (never a bare bool)."""

    port: str
    passive: bool
    margin: float          # min_w Re Z_s(jw) + shift  [N s/m] (shift = B_l at the load port)
    worst_omega: float     # where the minimum is attained [rad/s]; inf if as w -> inf
    required_margin: float
    stable: bool           # Delta(s) Hurwitz (exact)
    residue_ok: bool       # residue of Z_s at s = 0 is >= 0
    properness_ok: bool
    real_part_ok: bool     # Re Z_s + shift - required_margin >= 0 for all w (exact)
    method: str = METHOD
    tolerances: str = "verdict exact on the rational values of the inputs; margin to rel. 1e-12"
    reason: str = ""
    #: the plant's kind (linear | rotary): the units of the margin in the reprs (not in
    #: ``to_dict``, whose keys are documented in physical units of the spec)
    kind: str = field(default="linear", compare=False)

    def __repr__(self) -> str:
        verdict = "passive" if self.passive else "NOT passive"
        return (f"Certificate({self.port} port: {verdict}, margin {fmt(self.margin)} "
                f"{units_of(self.kind).damping} at w = {fmt(self.worst_omega)} rad/s, "
                f"continuous time{'' if self.passive else '; ' + self.reason})")

    def _repr_html_(self) -> str:
        return html_table(f"{self.port} port, continuous time (exact)",
                          ["passive", f"margin [{units_of(self.kind).damping}]",
                           "worst w [rad/s]", "stable", "reason"],
                          [[self.passive, self.margin, self.worst_omega, self.stable,
                            self.reason or "-"]])

    def to_dict(self) -> dict:
        d = asdict(self)
        d.pop("kind")
        if math.isinf(d["worst_omega"]):
            d["worst_omega"] = None  # JSON has no inf: null means "as omega -> infinity"
        return d


def routh_hurwitz(coeffs_ascending) -> bool:
    """Exact Hurwitz test (all roots in Re s < 0) of a polynomial with rational coefficients."""
    a = [Fraction(v) for v in trim(coeffs_ascending)][::-1]  # descending
    n = len(a) - 1
    if n == 0:
        return a[0] != 0
    if any(v == 0 for v in a):
        return False  # a Hurwitz polynomial has all coefficients non-zero and of one sign
    if any((v > 0) != (a[0] > 0) for v in a):
        return False
    row0 = a[0::2]
    row1 = a[1::2]
    first = [row0[0], row1[0]]
    while len(first) < n + 1:
        if row1[0] == 0:
            return False
        nxt = []
        for i in range(len(row0) - 1):
            b = row1[i + 1] if i + 1 < len(row1) else Fraction(0)
            nxt.append((row1[0] * row0[i + 1] - row0[0] * b) / row1[0])
        if not nxt:
            break
        row0, row1 = row1, nxt
        first.append(row1[0])
    return all(v != 0 for v in first) and all((v > 0) == (first[0] > 0) for v in first)


def nonnegative_on_halfline(coeffs_ascending) -> bool:
    """Exact test of P(x) >= 0 for all x >= 0 (rational coefficients, ascending)."""
    c = trim([Fraction(v) for v in coeffs_ascending])
    if all(v == 0 for v in c):
        return True
    if c[-1] < 0:
        return False
    # P changes sign on (0, inf) only at a root of odd multiplicity there.
    return not any(m % 2 == 1 and has_positive_root(f) for f, m in squarefree_factors(c))
    # else: constant sign on (0, inf) equal to sign(LC) > 0, and P(0) >= 0 by continuity


def min_real_part(R, D):
    """min over x >= 0 of R(x)/D(x) (D > 0), with its argmin x (inf for the limit)."""
    R = trim(R)
    D = trim(D)
    # a common root at x = 0 (e.g. Delta(0) = 0 when K_p = 0: a marginal mode that the
    # stability test already rejects) is divided out; a remaining D(0) = 0 is a pole
    while len(R) > 1 and len(D) > 1 and R[0] == 0 and D[0] == 0:
        R, D = R[1:], D[1:]
    if D[0] == 0:
        if R[0] < 0 or (R[0] == 0 and all(r == 0 for r in R)):
            return Fraction(-10**300) if R[0] < 0 else Fraction(0), Fraction(0)
        cands = []
    else:
        cands = [(Fraction(R[0]) / D[0], Fraction(0))]
    # limit x -> inf
    if len(R) < len(D):
        lim = Fraction(0)
    elif len(R) == len(D):
        lim = Fraction(R[-1]) / D[-1]
    else:
        lim = None if R[-1] > 0 else Fraction(-10**300)
    pR, pD = to_flint(R), to_flint(D)
    stat = pR.derivative() * pD - pR * pD.derivative()
    if stat.degree() > 0:
        for xm in positive_roots(from_flint(stat)):
            cands.append((frac_polyval(R, xm) / frac_polyval(D, xm), xm))
    if not cands:
        return (lim, math.inf) if lim is not None else (Fraction(10**300), math.inf)
    best = min(cands, key=lambda t: t[0])
    if lim is not None and lim < best[0]:
        return lim, math.inf
    return best


def certify(design: Design, port: str = "load", required_margin: float = 0.0) -> Certificate:
    """Exact passivity certificate of ``design`` at ``port``, continuous time.

    Parameters
    ----------
    design : Design
        Plant, structure and gains (:class:`synth.model.core.Design`).
    port : {"load", "spring"}
        The spring port (``Re Z_s >= 0``) or the load port (``Re Z_s + B_l >= 0``, the
        paper's ``Re{L/(1 + L Z_s)} >= 0`` of eq. load_pass with ``L = 1/(J_l s + B_l)``;
        ``docs/model.md``).
    required_margin : float
        Required ``inf_w Re Z_s(jw) (+ B_l)`` [N s/m]; 0 for plain passivity.

    Returns
    -------
    Certificate
        ``passive`` is True only when proved in exact rational arithmetic: Delta Hurwitz
        (Routh), residue and properness of Z_s, and the real-part polynomial non-negative
        on ``x = w^2 >= 0`` (square-free factors, exact root counts); ``margin`` and
        ``worst_omega`` from the exact stationary points.

    References
    ----------
    Haninger, Asignacion & Oh, ICRA 2020: eq. load_pass (load port), Fig. port_dyn (Z_s of
    the three architectures); docs/certification.md.
    """
    if port not in PORTS:
        raise ValueError(f"port must be one of {PORTS}, got {port!r}")
    g = design.gains
    p = design.plant
    f = coefficient_forms(p, design.structure, g.K_p, g.K_d, g.w_q, g.q_damping, exact=True)
    K_imp, B_imp = Fraction(g.K_imp), Fraction(g.B_imp)
    delta = trim(f["Delta"])
    stable = routh_hurwitz(delta)
    # residue at s = 0 and properness: Z_s = n / (s Delta), n = s N_w + (K_imp + B_imp s) N_ref
    nref = list(f["N_ref"])
    nw = list(f["N_w"])
    n = trim(port_numerator(nw, nref, K_imp, B_imp))
    residue_ok = bool(delta[0] != 0 and K_imp * nref[0] / delta[0] >= 0)
    deg_n, deg_d = len(n) - 1, len(delta)  # deg(s Delta) = len(delta)
    if deg_n <= deg_d:
        properness_ok = True
    elif deg_n == deg_d + 1:
        properness_ok = n[-1] / delta[-1] > 0
    else:
        properness_ok = False
    shift = Fraction(p.B_l) if port == "load" else Fraction(0)
    m = Fraction(required_margin)
    R = [a + B_imp * b + K_imp * c for a, b, c in zip_pad(f["R_0"], f["R_B"], f["R_K"])]
    D = list(f["D"])
    Pcoef = [r + (shift - m) * d for r, d in zip_pad(R, D)]
    real_part_ok = nonnegative_on_halfline(Pcoef)
    mn, xw = min_real_part(R, D)
    margin = max(float(mn + shift), -math.inf)
    worst = math.inf if xw == math.inf else math.sqrt(float(xw))
    passive = stable and residue_ok and properness_ok and real_part_ok
    reasons = []
    if not stable:
        reasons.append("closed loop unstable (Delta not Hurwitz)")
    if not residue_ok:
        reasons.append("negative or undefined residue of Z_s at s = 0")
    if not properness_ok:
        reasons.append("Z_s improper")
    if not real_part_ok:
        reasons.append(f"real part below required margin ({margin:.6g} < {required_margin:g} "
                       f"{units_of(p.kind).damping})")
    return Certificate(port=port, passive=passive, margin=margin, worst_omega=worst,
                       required_margin=float(required_margin), stable=stable,
                       residue_ok=residue_ok, properness_ok=properness_ok,
                       real_part_ok=real_part_ok, reason="; ".join(reasons), kind=p.kind)

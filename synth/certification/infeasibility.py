"""Proof that no design in a gain box is passive (interval branch-and-bound).

Synthesis reports a structure ``infeasible`` when no NLP solution certifies and a
margin-maximising search finds only negative margins; that search is local, so it is
evidence.  This module tries to turn it into a proof.

The real part of the spring-port impedance is ``Re Z_s(jw) = R(x) / D(x)``, x = w^2, with
``R = R_0 + B_imp R_B + K_imp R_K`` and ``D = |Delta(jw)|^2 >= 0`` (synth/model/derive.py). A
design passive at the port with margin m satisfies ``Re Z_s + shift >= m`` at every
frequency (shift = B_l at the load port, 0 at the spring port), so it satisfies

    P(x) = R(x) + (shift - m) D(x) >= 0      for every x >= 0

(where D(x) = 0 the loop has a pole on the imaginary axis and is not passive anyway).
A box B of gains is therefore proven empty of passive designs when it is covered by
sub-boxes B_i, each with one frequency x_i at which the *interval* enclosure of
P(x_i; g) over g in B_i lies below 0.  The enclosures come from the generated coefficient
forms evaluated in outward-rounded interval arithmetic (``mpmath.iv``), with every plant
parameter, box end and frequency entered as an exact point interval; the boxes split at
float points, so the children cover their parent exactly.  Candidate frequencies come
from a numeric scan of the box centre at the box's corner values of K_imp and B_imp
(P is affine in both) and are inherited by the children.

The search stops at a budget of boxes; then nothing is claimed ("not proven").
Regions that are only unstable (a Hurwitz violation with non-negative real part) are never
proven infeasible here.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import time

import numpy as np

from ..model.core import Design, Gains, Plant, PortModel, Structure, c_scale, model_params, polyval_asc
from ..model.blocks import forms_function

#: frequencies scanned at each box centre for candidate violations [rad/s] (and w = 0)
_SCAN_W = np.concatenate([[0.0], np.geomspace(1e-3, 1e7, 241)])
MAX_BOXES = 4000
#: wall-clock cap [s] of one proof (4000 boxes take 15-70 s on a quiet 2-core machine)
TIME_CAP = 120.0


@dataclass(frozen=True)
class InfeasibilityProof:
    proven: bool
    boxes: int           # boxes examined
    seconds: float
    reason: str          # how it was proven, or why not

    def to_dict(self) -> dict:
        return {"proven": self.proven, "boxes": self.boxes, "seconds": self.seconds,
                "reason": self.reason}


class _BoxProver:
    """Interval tests of one (plant, structure, port) over boxes of gains: the real part's
    numerator P(x = w^2) enclosed by mpmath intervals (outward rounded)."""

    NAMES = ("K_p", "K_d", "f_dob_hz", "q_damping", "K_imp", "B_imp")

    def __init__(self, plant: Plant, structure: Structure, box0: dict, port: str, margin: float):
        from mpmath import iv

        self.iv = iv
        self.plant, self.structure, self.box0 = plant, structure, box0
        shift = plant.B_l if port == "load" else 0.0
        self.c = iv.mpf(shift) - iv.mpf(margin)  # exact enclosure (a float difference rounds)
        self.c_f = shift - margin  # for the numeric scan only
        self.fn = forms_function(structure.key)
        self.consts = [iv.mpf(v) for v in (*model_params(plant), c_scale(plant, structure))]

    def width(self, n, b) -> float:
        """Relative width of gain ``n`` in box ``b`` (log scale for a positive range)."""
        lo, hi = b[n]
        LO, HI = self.box0[n]
        if LO > 0:
            return math.log(hi / lo) / math.log(HI / LO)
        return (hi - lo) / (HI - LO)

    def enclosure(self, b):
        """Interval forms over box b (coefficient tuples of mpmath intervals)."""
        iv = self.iv
        I = {n: iv.mpf([b[n][0], b[n][1]]) for n in self.NAMES}
        w_q = 2 * iv.pi * I["f_dob_hz"]
        f = self.fn(*self.consts, I["K_p"], I["K_d"], w_q, I["q_damping"])
        return f, I

    def p_negative(self, f, I, x) -> bool:
        """P(x) < 0 for every gain in the box."""
        iv = self.iv
        xi = iv.mpf(x)

        def ev(cs):  # Horner in interval arithmetic (outward rounding at every step)
            return np.polynomial.polynomial.polyval(xi, np.array(list(cs), dtype=object))

        P = ev(f["R_0"]) + I["K_imp"] * ev(f["R_K"]) + I["B_imp"] * ev(f["R_B"]) + self.c * ev(f["D"])
        return bool(P.b < 0)  # the upper end of the outward-rounded enclosure

    def end_negative(self, f, I) -> bool:
        """P < 0 near x = 0+ or for x large: its lowest or highest coefficient that is not
        structurally zero has a negative enclosure (then it is non-zero for every g)."""
        cs = _poly_coeffs(f, I, self.c, self.iv)
        for seq in (cs, cs[::-1]):
            for v in seq:
                if v.a == 0 and v.b == 0:
                    continue
                if v.b < 0:
                    return True
                break
        return False

    def candidates(self, b) -> list[float]:
        """x = w^2 where the centre's most favourable corner is most negative."""
        mid = {n: (math.sqrt(lo * hi) if lo > 0 else 0.5 * (lo + hi)) for n, (lo, hi) in b.items()}
        g = Gains(K_p=mid["K_p"], K_d=mid["K_d"], f_dob_hz=mid["f_dob_hz"], K_imp=0.0, B_imp=0.0,
                  q_damping=mid["q_damping"])
        pm = PortModel.from_design(Design(self.plant, self.structure, g))
        f = pm.forms
        x = _SCAN_W ** 2
        with np.errstate(all="ignore"):
            r0, rk, rb, d = (polyval_asc(list(f[k]), x) for k in ("R_0", "R_K", "R_B", "D"))
            worst = np.full_like(x, -np.inf)
            for k in b["K_imp"]:
                for bi in b["B_imp"]:
                    worst = np.maximum(worst, (r0 + k * rk + bi * rb + self.c_f * d) / np.maximum(d, 1e-300))
        worst = np.where(np.isfinite(worst), worst, np.inf)
        order = np.argsort(worst)[:3]
        return [float(x[i]) for i in order if worst[i] < 0]


def prove_infeasible(plant: Plant, structure: Structure, box: dict, port: str, margin: float,
                     max_boxes: int | None = None, time_limit: float | None = TIME_CAP
                     ) -> InfeasibilityProof:
    """Try to prove that no design with gains in ``box`` is passive at ``port``.

    ``box`` maps each of K_p, K_d, f_dob_hz, K_imp, B_imp, q_damping to ``(lo, hi)``
    (lo == hi for a fixed value), in physical units.  At most ``max_boxes`` boxes
    (default ``MAX_BOXES``) and ``time_limit`` seconds are spent.  The box budget is the
    one that binds on a normal machine (so a verdict does not depend on the machine's
    load); the wall-clock cap only keeps a slow machine from hanging.
    """
    t0 = time.perf_counter()
    max_boxes = MAX_BOXES if max_boxes is None else max_boxes
    names = _BoxProver.NAMES
    box0 = {n: (float(box[n][0]), float(box[n][1])) for n in names}
    bp = _BoxProver(plant, structure, box0, port, margin)
    free = [n for n in names if box0[n][0] < box0[n][1]]
    if structure.architecture == "none":  # no Q: f_dob and q_damping do not enter
        free = [n for n in free if n not in ("f_dob_hz", "q_damping")]

    def stop(why: str) -> InfeasibilityProof:
        return InfeasibilityProof(False, n_boxes, time.perf_counter() - t0, why)

    stack = [(box0, [])]
    n_boxes = 0
    while stack:
        if n_boxes >= max_boxes:
            return stop(f"not proven: budget of {max_boxes} boxes spent")
        if time_limit is not None and time.perf_counter() - t0 > time_limit:
            return stop(f"not proven: time limit {time_limit:g} s")
        b, inherited = stack.pop()
        n_boxes += 1
        f, I = bp.enclosure(b)
        xs = list(inherited)
        proven = bp.end_negative(f, I) or any(bp.p_negative(f, I, x) for x in xs)
        if not proven:
            new = [x for x in bp.candidates(b) if x not in xs]
            proven = any(bp.p_negative(f, I, x) for x in new)
            xs = (new + xs)[:6]
        if proven:
            continue
        if not free:
            return stop("not proven: no frequency shows a violation at the fixed gains")
        n = max(free, key=lambda k: bp.width(k, b))
        lo, hi = b[n]
        m = math.sqrt(lo * hi) if lo > 0 else 0.5 * (lo + hi)
        if not lo < m < hi:
            return stop(f"not proven: {n} box too small to split at [{lo!r}, {hi!r}]")
        stack.append(({**b, n: (m, hi)}, xs))
        stack.append(({**b, n: (lo, m)}, xs))
    return InfeasibilityProof(True, n_boxes, time.perf_counter() - t0,
                              f"proven by interval branch-and-bound: {n_boxes} boxes, each with "
                              "a frequency (or an end of the axis) where the enclosure of the "
                              "real part lies below the margin")


def _poly_coeffs(f, I, c, iv) -> list:
    """Interval coefficients (ascending in x) of P = R_0 + K_imp R_K + B_imp R_B + c D."""
    n = max(len(f[k]) for k in ("R_0", "R_K", "R_B", "D"))
    out = []
    for i in range(n):
        def at(k):
            return f[k][i] if i < len(f[k]) else iv.mpf(0)
        out.append(iv.mpf(at("R_0") + I["K_imp"] * at("R_K") + I["B_imp"] * at("R_B") + c * at("D")))
    return out

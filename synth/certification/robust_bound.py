"""Robust synthesis' optimality certificate: the worst-case rendered stiffness over the set,
proved, and an upper bound on the robust objective over the whole gain box.

Worst case over the set.  The rendered stiffness of a design at plant p is
``K_imp N_ref(0; p) / Delta(0; p)`` (synth.certification.bound: the DC value of
``Z_s (s)/(1/s)``; ``Delta(0) > 0`` for every plant once the robust certificate has proved
``Delta`` Hurwitz over the set); ``J_l`` and ``B_l`` do not enter it (``Z_s`` is derived
with the load velocity imposed, synth.certification.robust).  First exactly: the two forms
as polynomials in the uncertain parameters with exact rational coefficients, divided by
their gcd; when both quotients are constants the ratio does not depend on the plant at all
(on the paper's structures it is ``K_p/(1 + K_p)``-like for none/zero and 1 wherever the
loop has integral action), and the worst case is that exact value.  Otherwise its minimum
over the parameter box of the set is bracketed by a branch-and-bound: each sub-box gets the lower bound
``lo(N_ref(0)) / hi(Delta(0))`` (``K_imp >= 0``; both enclosed by outward-rounded interval
arithmetic on the generated coefficient forms, :class:`synth.certification.robust.Iv`, with
``Delta(0) > 0`` proved on the box).  Where the derivative of ``N_ref(0)/Delta(0)`` in a
parameter, ``(N_i D - N D_i)/D^2``, has a proven sign over the box (forward-mode interval
derivatives, :class:`synth.certification.robust.IvAD`), the minimum lies on the face of
that parameter's lower (increasing) or upper end and the box collapses onto it; the float
value at the reduced box's centre is an upper bound of the minimum; the box with the
smallest lower bound is split at its widest relative parameter until the bracket is within
``rtol`` or the budget is spent (then the proven lower bound is what is reported).  The
lower bound of a box is the larger of that natural form and the mean-value form
``N/D(c) - sum_i max|d(N/D)/dp_i| r_i`` (c the centre, r_i the radii), which closes the
bracket where the stiffness barely depends on a parameter (none/zero: not on K at all).

Upper bound.  A design passive for every plant of the set is passive for any one plant
``p*`` of it, so its objective is at most the upper bound ``U(p*)`` of the non-robust
problem at ``p*`` (:func:`synth.certification.bound.optimality_bound`, over the same gain
box):

* objective ``worst_case`` (the smallest rendered stiffness over the set):
  ``min_p k(d, p) <= k(d, p*) <= U(p*)`` for every passive design d; ``p*`` is the
  plant where the incumbent's rendered stiffness is least;
* objective ``nominal`` (the nominal plant's stiffness under robust passivity):
  ``p*`` is the nominal plant (its stiffness is the objective).

At the load port ``p*`` takes ``B_l`` at its lower end (the stiffness does not depend on
``B_l``, the passivity condition is hardest there), which only tightens ``U``.  The bound is
valid for the continuous-time condition, which robust synthesis requires of every design it
returns; it ignores the other plants of the set, so the gap it gives is an overestimate.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
import heapq
import math

import numpy as np

from ..model.blocks import forms_function, is_zero as _is_zero
from ..model.core import Design, PortModel
from ..spec.problem import PlantSet
from .bound import exact_q
from .robust import FORM_PARAMS, BoxForms, Iv, IvAD

#: boxes of the worst-case stiffness branch-and-bound at most, and its relative bracket
WORST_BOXES = 200
WORST_RTOL = 1e-6


@dataclass(frozen=True)
class WorstStiffness:
    """The minimum over the set of a design's rendered stiffness [N/m or N m/rad]."""

    lower: float          # proven: every plant of the set renders at least this
    upper: float          # the rendered stiffness of ``plant`` (a plant of the set)
    plant: dict           # where the least stiffness was found (J_l, B_l at the nominal)
    boxes: int
    proven: bool          # the bracket reached ``rtol`` (else ``lower`` is still proven)


def _forms_over(forms: BoxForms, lo: np.ndarray, hi: np.ndarray):
    """N_ref(0) and Delta(0) of the design over the parameter box [lo, hi] (over
    ``forms.names``), each as (enclosure, [enclosure of the derivative in each parameter,
    or 0])."""
    d = len(forms.names)
    f = forms.evaluate(lo[None, :], hi[None, :], ad=True)

    def split(v):
        if isinstance(v, IvAD):
            return Iv.of(v.v) if not isinstance(v.v, Iv) else v.v, list(v.g)
        return (v if isinstance(v, Iv) else Iv(np.full(1, float(v)))), [0] * d
    return split(f["N_ref"][0]), split(f["Delta"][0])


def _slopes(nv, ng, dv, dg) -> list:
    """Per parameter, the enclosure of ``N_i D - N D_i`` (the numerator of d(N/D)/dp_i),
    or 0 where both derivatives are structurally 0."""
    out = []
    for a, b in zip(ng, dg):
        t = (a * dv if not _is_zero(a) else 0) - (nv * b if not _is_zero(b) else 0)
        out.append(0 if _is_zero(t) else Iv.of(t))
    return out


def _lower(forms: BoxForms, k: float, lo: np.ndarray, hi: np.ndarray):
    """(proven lower bound of the rendered stiffness over the box, the box reduced to the
    faces where it is monotone).  Where the sign of d(N/D)/dp_i = (N_i D - N D_i)/D^2 is
    fixed over the box the minimum lies on the face p_i = lo (increasing) or hi
    (decreasing): the box collapses onto it and is evaluated again."""
    lo, hi = lo.copy(), hi.copy()
    for _ in range(len(forms.names) + 1):
        (nv, ng), (dv, dg) = _forms_over(forms, lo, hi)
        if not (float(dv.lo[0]) > 0 and float(nv.lo[0]) >= 0 and k >= 0):
            return -math.inf, lo, hi
        slopes = _slopes(nv, ng, dv, dg)
        moved = False
        for i, t in enumerate(slopes):
            if lo[i] == hi[i]:
                continue
            tl, th = (0.0, 0.0) if _is_zero(t) else (float(t.lo[0]), float(t.hi[0]))
            if tl >= 0:
                hi[i], moved = lo[i], True
            elif th <= 0:
                lo[i], moved = hi[i], True
        if not moved:
            break
    q = float(np.nextafter(float(nv.lo[0]) / float(dv.hi[0]), -np.inf))
    q = max(q, _centred_lower(forms, lo, hi, slopes, dv))
    return float(np.nextafter(k * q, -np.inf)), lo, hi


def _centred_lower(forms: BoxForms, lo, hi, slopes: list, dv) -> float:
    """Mean-value lower bound of N/D over the box: ``N/D(c) - sum_i max|r_i| r_i``, with
    ``|r_i| <= max|N_i D - N D_i| / lo(D)^2`` over the box (``slopes``), c the centre, r_i
    its radius (a lower bound of N/D at c from the point enclosures)."""
    c = 0.5 * (lo + hi)
    (nc, _), (dc, _) = _forms_over(forms, c, c)
    if not float(dc.lo[0]) > 0:
        return -math.inf
    out = float(np.nextafter(float(nc.lo[0]) / float(dc.hi[0]), -np.inf))
    dmin2 = float(np.nextafter(float(dv.lo[0]) ** 2, -np.inf))
    for i, t in enumerate(slopes):
        r = float(np.nextafter(max(hi[i] - c[i], c[i] - lo[i]), np.inf))
        if r == 0 or _is_zero(t):
            continue
        m = max(abs(float(t.lo[0])), abs(float(t.hi[0])))
        out -= float(np.nextafter(np.nextafter(m / dmin2, np.inf) * r, np.inf))
        out = float(np.nextafter(out, -np.inf))
    return out


def _constant_ratio(design: Design, pset: PlantSet, names: list):
    """``N_ref(0)/Delta(0)`` as an exact rational when it does not depend on the uncertain
    parameters: the two forms as exact polynomials in them (python-flint ``fmpq_mpoly``;
    the gains and the fixed parameters the exact rationals their floats are), divided by
    their gcd, both constant.  None otherwise (or when a form is 0)."""
    from fractions import Fraction

    from flint import fmpq_mpoly_ctx

    if not names:
        return None
    ctx = fmpq_mpoly_ctx.get(tuple(names), "lex")
    gens = dict(zip(names, ctx.gens()))
    a = {n: gens[n] if n in gens else ctx.constant(exact_q(float(pset.box[n][0])))
         for n in FORM_PARAMS}
    g = design.gains
    scale = a["Nh"] if design.structure.gain_convention == "normalized" else ctx.constant(1)
    gains = (exact_q(float(v)) for v in (g.K_p, g.K_d, g.w_q, g.q_damping))
    f = forms_function(design.structure.key)(*(a[n] for n in FORM_PARAMS), scale, *gains)
    n0, d0 = f["N_ref"][0], f["Delta"][0]
    if not hasattr(n0, "gcd") or n0 == 0 or d0 == 0:
        return None
    c = n0.gcd(d0)
    nr, dr = n0 / c, d0 / c
    if not (nr.is_constant() and dr.is_constant()):
        return None
    r = Fraction(int(nr.coeffs()[0].p), int(nr.coeffs()[0].q)) / \
        Fraction(int(dr.coeffs()[0].p), int(dr.coeffs()[0].q))
    return float(r)


def worst_rendered_stiffness(design: Design, pset: PlantSet, rtol: float = WORST_RTOL,
                             max_boxes: int = WORST_BOXES) -> WorstStiffness:
    """The least rendered stiffness of ``design``'s gains over ``pset`` (module docstring)."""
    forms = BoxForms(design, pset)
    names = forms.names
    exact = _constant_ratio(design, pset, names)
    if exact is not None:       # the stiffness does not depend on the set's parameters
        k = design.gains.K_imp * exact
        return WorstStiffness(lower=float(np.nextafter(k, -np.inf)), upper=k, plant={},
                              boxes=0, proven=True)

    def value(x: np.ndarray) -> float:
        p = pset.plant(**dict(zip(names, x)))
        return PortModel.from_design(replace(design, plant=p)).rendered_stiffness

    lo0 = np.array([pset.box[n][0] for n in names], dtype=float)
    hi0 = np.array([pset.box[n][1] for n in names], dtype=float)
    best_v, best_x = math.inf, None
    heap, tick, boxes = [], 0, 0

    def push(lo, hi):
        nonlocal best_v, best_x, tick, boxes
        lb, rlo, rhi = _lower(forms, design.gains.K_imp, lo, hi)
        c = 0.5 * (rlo + rhi)       # a plant of the reduced box (where the minimum is)
        v = value(c)
        if v < best_v:
            best_v, best_x = v, c
        heapq.heappush(heap, (lb, tick, rlo, rhi))
        tick += 1
        boxes += 1

    push(lo0, hi0)
    while heap:
        lb, _, lo, hi = heap[0]
        if best_v - lb <= rtol * abs(best_v) or boxes >= max_boxes:
            break
        span = (hi - lo) / np.maximum(np.abs(hi0 - lo0), 1e-300)
        j = int(np.argmax(span))
        m = 0.5 * (lo[j] + hi[j])
        if not lo[j] < m < hi[j]:
            break
        heapq.heappop(heap)
        for a, b in ((lo[j], m), (m, hi[j])):
            clo, chi = lo.copy(), hi.copy()
            clo[j], chi[j] = a, b
            push(clo, chi)
    lb = min(heap[0][0], best_v) if heap else best_v
    plant = {n: float(x) for n, x in zip(names, best_x)}
    return WorstStiffness(lower=lb, upper=float(best_v), plant=plant, boxes=boxes,
                          proven=best_v - lb <= rtol * abs(best_v))

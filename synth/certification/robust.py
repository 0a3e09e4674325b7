"""Robust certificate: one fixed design, passive and stable for every plant of a box.

Method (``docs/robust.md``).  A plant set is a box of the parameters
``J_m, B_m, J_l, B_l, K, N`` and the controller's model ``Jh_m, Bh_m, Kh, Nh``
(:class:`synth.spec.problem.PlantSet`; the model is fixed at the nominal plant's unless the
spec makes it an interval: the controller that runs holds one model while the plant varies).

* ``J_l`` and ``B_l`` do not enter ``Z_s`` at all: the generated coefficient forms
  (``synth/model/generated.py``) are functions of ``J_m, B_m, Jh_m, Bh_m, Kh, Nh, K, N`` and the
  gains only, because ``Z_s`` is derived with the load velocity imposed (the load's
  equation is not in the block system).  So ``Delta`` (stability), the residue, the
  properness and ``Re Z_s`` are the same for every ``J_l, B_l``; the spring-port
  condition ``Re Z_s >= m`` does not see the load, and the load-port condition
  ``Re Z_s + B_l >= m`` is monotone in ``B_l``: its worst case is ``B_l = lo`` (a vertex),
  for every ``J_l``.  The coupled loop with any load: ``Y = 1/(J_l s + B_l + Z_s)`` is
  positive real when ``Z_s + B_l`` is (a sum of positive-real functions, ``J_l s`` is one,
  and the inverse of a positive-real function is positive real), so its poles are in the
  closed left half plane for every ``J_l >= 0``.
* The other parameters: a rigorous interval branch-and-bound over (parameter box x
  frequency).  ``P(x; p) = R(x; p) + (shift - m) D(x; p)`` with ``x = w^2`` must be
  ``>= 0`` for every ``x >= 0`` and every ``p``.  Each piece (a parameter sub-box times an
  ``x`` interval ``[a, b]``, or the tail ``[X, inf)`` through the reversed polynomial in
  ``y = 1/x``) gets a lower bound of ``P`` from the generated coefficient forms evaluated
  in outward-rounded interval arithmetic (:class:`Iv`), as the larger of the power-form and
  the mean-value enclosure.  A piece whose bound is ``>= 0`` is proven; otherwise it is
  split (in ``x`` when the enclosure at the centre frequency already holds, else along the
  widest parameter), until every piece is proven, or a point plant is found that the exact
  per-plant certificate (:func:`synth.certification.certify.certify`) proves *not
  passive* (then the verdict is ``not passive`` with that plant), or the time or piece
  budget is spent (then ``not proven``, never passive).
* Stability over the box: Kharitonov's four polynomials of the interval hull of the
  coefficients of ``Delta`` (each tested by the exact Routh array), splitting the
  parameter box where the hull is too wide.  Residue and properness: interval signs.

Rigour of the interval arithmetic: every operation is done in IEEE double (round to
nearest, error <= 1/2 ulp) and the result widened by one ulp outward (``nextafter``), so
each enclosure contains the exact real value; the design's gains and the box ends are
floats, taken as exact rationals, as the exact certificate takes them.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from fractions import Fraction
import itertools
import math
import time

import numpy as np

from ..display import fmt
from ..model.blocks import PLANT_PARAMS, forms_function, is_zero as _zero
from ..model.core import Design, Plant, PortModel, structure_blocks
from ..spec.problem import MODEL_OF, PlantSet, set_coordinates
from ..units import units_of
from .certify import PORTS, certify, routh_hurwitz
from .monomials import MonomialForms, supported

#: parameters of the generated forms that may be uncertain (J_l, B_l do not enter Z_s)
FORM_PARAMS = PLANT_PARAMS   # the plant arguments of the generated forms, in order
#: initial frequency edges [rad/s] of the branch-and-bound (then 0 below, the tail above)
W_EDGES = np.geomspace(1e-2, 1e6, 17)
#: pieces examined at most per certificate
MAX_PIECES = 400_000
#: parameter boxes examined at most by the stability branch-and-bound
MAX_STABILITY_BOXES = 4096

_NEG, _POS = -np.inf, np.inf


class Iv:
    """Vectors of closed intervals ``[lo, hi]`` (numpy float64), outward rounded.

    Supports ``+ - *`` and integer powers with other :class:`Iv` and with Python numbers;
    an exact Python ``0`` stays ``0`` (structural zeros of the generated forms)."""

    __slots__ = ("lo", "hi")
    __array_priority__ = 100

    def __init__(self, lo, hi=None):
        self.lo = np.asarray(lo, dtype=float)
        self.hi = self.lo if hi is None else np.asarray(hi, dtype=float)

    @staticmethod
    def of(v):
        return v if isinstance(v, Iv) else Iv(float(v))

    def __add__(self, o):
        if isinstance(o, IvAD):
            return NotImplemented
        if isinstance(o, (int, float)) and o == 0:
            return self
        o = Iv.of(o)
        return Iv(np.nextafter(self.lo + o.lo, _NEG), np.nextafter(self.hi + o.hi, _POS))

    __radd__ = __add__

    def __neg__(self):
        return Iv(-self.hi, -self.lo)

    def __sub__(self, o):
        if isinstance(o, IvAD):
            return NotImplemented
        if isinstance(o, (int, float)) and o == 0:
            return self
        return self + (-Iv.of(o))

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        if isinstance(o, IvAD):
            return NotImplemented
        if isinstance(o, (int, float)):
            if o == 0:
                return 0
            if o == 1:
                return self
            if o > 0:
                return Iv(np.nextafter(self.lo * o, _NEG), np.nextafter(self.hi * o, _POS))
            return Iv(np.nextafter(self.hi * o, _NEG), np.nextafter(self.lo * o, _POS))
        if self.lo.min(initial=0.0) >= 0 and o.lo.min(initial=0.0) >= 0:  # both >= 0
            return Iv(np.nextafter(self.lo * o.lo, _NEG), np.nextafter(self.hi * o.hi, _POS))
        a, b, c, d = self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi
        lo = np.minimum(np.minimum(a, b), np.minimum(c, d))
        hi = np.maximum(np.maximum(a, b), np.maximum(c, d))
        return Iv(np.nextafter(lo, _NEG), np.nextafter(hi, _POS))

    __rmul__ = __mul__

    def __pow__(self, n: int):
        if not isinstance(n, int) or n < 0:
            raise ValueError("only non-negative integer powers")
        if n == 0:
            return Iv(np.ones_like(self.lo))
        if n % 2 == 0:  # even power of an interval around 0 starts at 0
            a = self.sq()
            return a ** (n // 2) if n > 2 else a
        out = self
        for _ in range(n - 1):
            out = out * self
        return out

    def sq(self) -> "Iv":
        alo, ahi = np.abs(self.lo), np.abs(self.hi)
        mx = np.maximum(alo, ahi)
        mn = np.where((self.lo <= 0) & (self.hi >= 0), 0.0, np.minimum(alo, ahi))
        return Iv(np.nextafter(mn * mn, _NEG), np.nextafter(mx * mx, _POS))

    def take(self, idx) -> "Iv":
        return Iv(self.lo[idx], self.hi[idx])


class IvAD:
    """An :class:`Iv` with its gradient over the uncertain parameters (forward mode): the
    value and every derivative enclosed over the box, for the centred (mean-value) form
    ``f(box) in f(mid) + sum_i df/dp_i(box) (box_i - mid_i)`` (``_centred``)."""

    __slots__ = ("v", "g")
    __array_priority__ = 101

    def __init__(self, v, g):
        self.v, self.g = v, g   # g: list of Iv or 0

    def __add__(self, o):
        if isinstance(o, IvAD):
            return IvAD(self.v + o.v, [a + b if not _zero(a) else b for a, b in zip(self.g, o.g)])
        if isinstance(o, (int, float)) and o == 0:
            return self
        return IvAD(self.v + o, self.g)

    __radd__ = __add__

    def __neg__(self):
        return IvAD(-self.v, [0 if _zero(a) else -a for a in self.g])

    def __sub__(self, o):
        return self + (-o if isinstance(o, IvAD) else -Iv.of(o) if isinstance(o, Iv) else -o)

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        if isinstance(o, IvAD):
            g = []
            for a, b in zip(self.g, o.g):
                t = 0 if _zero(a) else a * o.v
                u = 0 if _zero(b) else self.v * b
                g.append(u if _zero(t) else t if _zero(u) else t + u)
            return IvAD(self.v * o.v, g)
        if isinstance(o, (int, float)) and o == 0:
            return 0
        return IvAD(self.v * o, [0 if _zero(a) else a * o for a in self.g])

    __rmul__ = __mul__

    def __pow__(self, n: int):
        if n == 0:
            return 1.0
        if n == 1:
            return self
        vn1 = self.v ** (n - 1)
        return IvAD(self.v ** n, [0 if _zero(a) else a * vn1 * float(n) for a in self.g])


def _take(v, idx):
    return v.take(idx) if isinstance(v, Iv) else v


def _lo(v, n):
    return np.broadcast_to(v.lo, (n,)) if isinstance(v, Iv) else np.full(n, float(v))


def _hi(v, n):
    return np.broadcast_to(v.hi, (n,)) if isinstance(v, Iv) else np.full(n, float(v))


def _power_form(coeffs, a: np.ndarray, b: np.ndarray, n: int):
    """Enclosure of sum c_k x^k over x in [a, b] with 0 <= a <= b (termwise, x^k in
    [a^k, b^k])."""
    xk = Iv(np.ones(n))
    xi = Iv(a, b)
    acc = Iv(np.zeros(n))
    for k, c in enumerate(coeffs):
        if k:
            xk = xk * xi
        if isinstance(c, (int, float)) and c == 0:
            continue
        acc = acc + Iv.of(c) * xk if isinstance(c, Iv) else acc + xk * float(c)
    return acc


def _taylor_shift(coeffs, x0: Iv):
    """Coefficients of P(x0 + t) in t (interval Horner / synthetic division)."""
    d = list(coeffs)
    n = len(d)
    for i in range(n - 1):
        for k in range(n - 2, i - 1, -1):
            d[k] = d[k] + d[k + 1] * x0
    return d


def _taylor_form(coeffs, a, b, n, lower_only: bool):
    """The power form and the Taylor form ``sum d_k t^k``, ``t in [a - x0, b - x0]`` (``d_k``
    the interval Taylor coefficients at the centre ``x0``) of ``sum c_k x^k`` over
    ``[a, b]``, ``0 <= a <= b`` finite: ``(power form, Taylor form, d_0)``.  With
    ``lower_only`` the even terms use ``t^k >= 0`` (only the negative part of ``d_k`` lowers
    the bound; the upper end is then not an enclosure)."""
    pf = _power_form(coeffs, a, b, n)
    x0 = 0.5 * (a + b)
    d = _taylor_shift(coeffs, Iv(x0))
    r = np.maximum(np.nextafter(b - x0, _POS), np.nextafter(x0 - a, _POS))
    acc = d[0]
    rk = np.ones(n)
    for k in range(1, len(d)):
        rk = np.nextafter(rk * r, _POS)
        t = np.nextafter(np.maximum(np.abs(d[k].lo), np.abs(d[k].hi)) * rk, _POS)
        if k % 2 or not lower_only:
            acc = acc + Iv(-t, t)
        else:
            acc = acc + Iv(np.nextafter(np.minimum(d[k].lo, 0.0) * rk, _NEG), t)
    return pf, acc, d[0]


def _enclose(coeffs, a, b, n):
    """(lower bound of sum c_k x^k over [a, b] with 0 <= a <= b finite, lower bound at the
    centre x0): the larger of the power form and the Taylor form (:func:`_taylor_form`)."""
    with np.errstate(all="ignore"):
        pf, acc, d0 = _taylor_form(coeffs, a, b, n, lower_only=True)
        lo = np.maximum(pf.lo, acc.lo)
    lo = np.where(np.isnan(lo), -np.inf, lo)
    return lo, np.where(np.isnan(d0.lo), -np.inf, d0.lo)


def _range(coeffs, a, b, n):
    """(enclosure of sum c_k x^k over [a, b] with 0 <= a <= b finite, enclosure at the
    centre x0), both as :class:`Iv`: the power form intersected with the Taylor form."""
    with np.errstate(all="ignore"):
        pf, acc, d0 = _taylor_form(coeffs, a, b, n, lower_only=False)
        lo, hi = np.maximum(pf.lo, acc.lo), np.minimum(pf.hi, acc.hi)
    return Iv(lo, np.maximum(lo, hi)), d0


def _centred_lower(Pm, G, dev, a, b, n):
    """(lower bound over [a, b], lower bound at the centre) of the centred form
    ``P(x; m) + sum_i G_i(x) (p_i - m_i)`` (:func:`_gradient_polys`); NaN becomes -inf."""
    lo, c = _enclose(Pm, a, b, n)
    with np.errstate(all="ignore"):
        for Gi, di in zip(G, dev):
            over, at = _range(Gi, a, b, n)
            lo = (Iv(lo) + over * di).lo
            c = (Iv(c) + at * di).lo
    return np.where(np.isnan(lo), -np.inf, lo), np.where(np.isnan(c), -np.inf, c)


@dataclass(frozen=True)
class RobustCertificate:
    """Robust certificate of one port of one design over a plant set (continuous time).

    ``verdict`` is ``passive`` only when proven for every plant of the set; ``not passive``
    when a plant of the set is proven not passive by the exact per-plant certificate (that
    plant is ``worst_plant``); else ``not proven`` (budget or time spent)."""

    port: str
    verdict: str                 # "passive" | "not passive" | "not proven"
    required_margin: float
    #: rigorous lower bound of min over (set x frequency) of Re Z_s (+ B_l): from the
    #: branch-and-bound (None unless proven passive)
    margin_lower_bound: float | None
    #: the smallest margin of a sampled plant (exact per-plant certificate of the worst
    #: plant sampled): an upper bound of the minimum over the set
    worst_sampled_margin: float
    worst_omega: float           # [rad/s] of the worst sampled plant's minimum
    worst_plant: dict            # the worst sampled plant (every parameter of the set)
    stable: bool | None          # Delta Hurwitz over the whole box (None: not proven)
    pieces: int
    stability_boxes: int
    seconds: float
    reason: str
    plant_set: dict = field(default_factory=dict)
    sampled: str = ""            # what is (not) claimed for the sampled-data loop
    #: the sampled-data loop over the set (a spec with a rate; robust_certify_spec):
    #: :class:`synth.deploy.robust_sampled.RobustSampledCertificate`, else None
    sampled_proof: object = field(default=None, compare=False)

    @property
    def passive(self) -> bool:
        return self.verdict == "passive"

    def __repr__(self) -> str:
        lb = "-" if self.margin_lower_bound is None else fmt(self.margin_lower_bound)
        return (f"RobustCertificate({self.port} port over the set: {self.verdict}; margin in "
                f"[{lb}, {fmt(self.worst_sampled_margin)}] (lower bound proven, upper from the "
                f"worst sampled plant) at w = {fmt(self.worst_omega)} rad/s)")

    def verdict_line(self, label: str) -> tuple[str, bool, str]:
        """(what, passive, reason), as :meth:`synth.certification.check.CheckResult.verdicts`."""
        return (f"{label} {self.port} port over the plant set (robust, continuous time)",
                self.passive, f"{self.verdict}: {self.reason}")

    def sampled_verdict_line(self, label: str) -> tuple[str, bool, str] | None:
        """The verdict of the sampled-data loop over the set (None without a rate)."""
        rs = self.sampled_proof
        if rs is None:
            return None
        what = ("over the plant set" if rs.covers_model_interval else
                "over the plant set's plant parameters (the deployed nominal model only)")
        return (f"{label} {self.port} port {what} (robust, sampled-data loop at "
                f"{rs.sample_rate_hz:g} Hz)", rs.passive, f"{rs.verdict}: {rs.reason}")

    def summary(self, label: str) -> str:
        """One line for ``synth check``: verdict, both margins (which is which), worst plant."""
        lb = "-" if self.margin_lower_bound is None else f"{self.margin_lower_bound:.6g}"
        unc = [n for n, (lo, hi) in self.plant_set.items() if lo < hi]
        worst = ", ".join(f"{n}={self.worst_plant[n]:.4g}" for n in unc if n in self.worst_plant)
        line = (f"  robust {label} {self.port} port over the set: {self.verdict.upper()}; "
                f"margin >= {lb} (proven lower bound), worst sampled plant {self.worst_sampled_margin:.6g} "
                f"at w = {self.worst_omega:.4g} rad/s ({worst}); {self.pieces} pieces, "
                f"{self.seconds:.2f} s")
        if self.verdict != "passive":
            line += f"; {self.reason}"
        return line + f"; {self.sampled}"

    def to_dict(self) -> dict:
        return {"port": self.port, "verdict": self.verdict,
                "required_margin": self.required_margin,
                "margin_lower_bound": self.margin_lower_bound,
                "worst_sampled_margin": self.worst_sampled_margin,
                "worst_omega": None if math.isinf(self.worst_omega) else self.worst_omega,
                "worst_plant": dict(self.worst_plant), "stable": self.stable,
                "pieces": self.pieces, "stability_boxes": self.stability_boxes,
                "seconds": self.seconds, "reason": self.reason,
                "plant_set": dict(self.plant_set), "sampled": self.sampled,
                "sampled_proof": (None if self.sampled_proof is None
                                  else self.sampled_proof.to_dict())}


class BoxForms:
    """The generated forms of one design over vectors of parameter boxes."""

    def __init__(self, design: Design, pset: PlantSet):
        self.design, self.pset = design, pset
        self.fn = forms_function(design.structure.key)
        self.names = [n for n in FORM_PARAMS if pset.box[n][0] < pset.box[n][1]]
        g = design.gains
        self.gains = (g.K_p, g.K_d, g.w_q, g.q_damping)
        self.normalized = design.structure.gain_convention == "normalized"
        self.table = self._table()

    def _table(self):
        """The monomial table of the forms (:mod:`synth.certification.monomials`), or None
        (a registered structure, a negative parameter end, or a term near underflow: then
        the forms are evaluated in interval arithmetic)."""
        if not supported(self.design.structure.key) or any(
                self.pset.box[n][0] < 0 for n in self.names):
            return None
        values = [None if n in self.names else float(self.pset.box[n][0]) for n in FORM_PARAMS]
        gi = len(FORM_PARAMS)
        alias = {}
        if self.normalized and "Nh" in self.names:
            values.append(None)
            alias[gi] = FORM_PARAMS.index("Nh")
        else:
            values.append(values[FORM_PARAMS.index("Nh")] if self.normalized else 1.0)
        values += list(self.gains)
        try:
            return MonomialForms(self.design.structure.key, values,
                                 [FORM_PARAMS.index(n) for n in self.names], alias)
        except ArithmeticError:
            return None

    def evaluate(self, lo: np.ndarray, hi: np.ndarray, ad: bool = False) -> dict:
        """Interval forms over boxes (rows of lo/hi over ``self.names``); with ``ad``, as
        :class:`IvAD` (value and gradient over the box)."""
        if self.table is not None:
            try:
                return tabulated(self.table, lo, hi, ad)
            except ArithmeticError:
                pass
        args = {}
        d = len(self.names)
        for n in FORM_PARAMS:
            if n in self.names:
                j = self.names.index(n)
                v = Iv(lo[:, j], hi[:, j])
                if ad:
                    one = Iv(np.ones(lo.shape[0]))
                    v = IvAD(v, [one if k == j else 0 for k in range(d)])
                args[n] = v
            else:
                args[n] = float(self.pset.box[n][0])
        # the gain scale g of C = g (K_p + K_d s) is the controller's N (core.c_scale)
        g = args["Nh"] if self.normalized else 1.0
        with np.errstate(all="ignore"):
            return self.fn(*(args[n] for n in FORM_PARAMS), g, *self.gains)


def tabulated(table: MonomialForms, lo: np.ndarray, hi: np.ndarray, ad: bool) -> dict:
    """The forms over boxes ``lo, hi`` from a monomial table, as :meth:`BoxForms.evaluate`
    gives them: :class:`Iv` coefficient lists (exact ``0`` for a structural zero); with
    ``ad``, a coefficient that varies over the box is an :class:`IvAD` with its gradient
    enclosures (``0`` for a structurally zero derivative)."""
    vlo, vhi, grads, depends = table.enclose(lo, hi, ad)
    out = {}
    for name, ks in table.forms.items():
        row = []
        for k in ks:
            if k is None:
                row.append(0)
                continue
            i = table.index[(name, k)]
            v = Iv(vlo[:, i], vhi[:, i])
            if ad and depends[i]:
                v = IvAD(v, [Iv(glo[:, i], ghi[:, i]) if nz[i] else 0 for glo, ghi, nz in grads])
            row.append(v)
        out[name] = tuple(row)
    return out


def _combine_raw(f: dict, K_imp: float, B_imp: float, c) -> list:
    """Coefficients of P = R_0 + B_imp R_B + K_imp R_K + c D (ascending; Iv, IvAD or
    numbers, exact zeros kept as 0)."""
    keys = ("R_0", "R_B", "R_K", "D")
    L = max(len(f[k]) for k in keys)
    out = []
    for i in range(L):
        def at(k):
            return f[k][i] if i < len(f[k]) else 0
        v = at("R_0") + at("R_B") * B_imp + at("R_K") * K_imp
        d = at("D")
        if not _zero(d) and not _zero(c):
            v = v + d * c
        out.append(v)
    return out


def _combine(f: dict, K_imp: float, B_imp: float, c, n: int):
    """(interval coefficients of P, j) with x^j divided out (:func:`_strip`)."""
    return _strip(_combine_raw(f, K_imp, B_imp, c), n)


def _deviations(lo: np.ndarray, hi: np.ndarray, m: np.ndarray) -> list:
    """Per parameter, the interval ``box_i - m_i`` (outward rounded) of boxes about ``m``."""
    return [Iv(np.nextafter(lo[:, i] - m[:, i], _NEG), np.nextafter(hi[:, i] - m[:, i], _POS))
            for i in range(lo.shape[1])]


def _centred(ad: list, mid: list, dev: list, n: int) -> list:
    """Per coefficient, the natural enclosure (``ad[k].v``) intersected with the centred
    form ``mid[k] + sum_i grad_i (box_i - m_i)`` (``dev``: :func:`_deviations`; both contain
    the exact range)."""
    out = []
    for a, b in zip(ad, mid):
        if not isinstance(a, IvAD):
            out.append(a)
            continue
        acc = _full(b, n)
        for i, gi in enumerate(a.g):
            if not _zero(gi):
                acc = acc + _full(gi, n) * dev[i]
        v = _full(a.v, n)
        lo_, hi_ = np.maximum(acc.lo, v.lo), np.minimum(acc.hi, v.hi)
        out.append(Iv(lo_, np.maximum(hi_, lo_)))
    return out


def _strip(out: list, n: int):
    """(coefficients, j): exact structural zeros dropped at the top, and at the bottom the
    factor x^j divided out (x^j >= 0 for x >= 0)."""
    out = list(out)
    while len(out) > 1 and isinstance(out[-1], (int, float)) and out[-1] == 0:
        out.pop()
    j = 0
    while len(out) > 1 and isinstance(out[0], (int, float)) and out[0] == 0:
        out.pop(0)
        j += 1
    return [_full(o, n) for o in out], j


def _full(o, n: int) -> Iv:
    """``o`` (an interval, possibly 0-dimensional, or a number) as an Iv of length n."""
    if isinstance(o, Iv):
        return Iv(np.broadcast_to(o.lo, (n,)).copy(), np.broadcast_to(o.hi, (n,)).copy())
    return Iv(np.full(n, float(o)))


def _kharitonov_ok(delta: list, n: int) -> np.ndarray:
    """Per box: the interval hull of Delta's coefficients is Hurwitz (Kharitonov's four
    polynomials, exact Routh on the float ends as rationals)."""
    co = [_full(c, n) for c in delta]
    while len(co) > 1 and np.all(co[-1].lo == 0) and np.all(co[-1].hi == 0):
        co.pop()
    ok = np.zeros(n, dtype=bool)
    for i in range(n):
        lo = [float(c.lo[i]) for c in co]
        hi = [float(c.hi[i]) for c in co]
        if not all(math.isfinite(v) for v in lo + hi):
            continue
        if all(v > 0 for v in lo):
            pass
        elif all(v < 0 for v in hi):
            lo, hi = [-v for v in hi], [-v for v in lo]
        else:
            continue
        pats = ("llhh", "hhll", "lhhl", "hllh")
        good = True
        for pat in pats:
            poly = [Fraction(lo[k] if pat[k % 4] == "l" else hi[k]) for k in range(len(co))]
            if not routh_hurwitz(poly):
                good = False
                break
        ok[i] = good
    return ok


def _loop_ok(forms: BoxForms, lo, hi, design: Design) -> np.ndarray:
    """Per box: Delta Hurwitz for every plant (Kharitonov), residue of Z_s at 0 >= 0 and
    Z_s proper (interval signs) -- the non-frequency conditions of the exact certificate."""
    n = lo.shape[0]
    f = forms.evaluate(lo, hi)
    ok = _kharitonov_ok(list(f["Delta"]), n)
    g = design.gains
    d0 = _full(f["Delta"][0], n)
    r0 = f["N_ref"][0]
    if g.K_imp != 0:
        r0lo, r0hi = _lo(r0, n), _hi(r0, n)
        ok &= ((d0.lo > 0) & (r0lo >= 0)) | ((d0.hi < 0) & (r0hi <= 0))
    # properness: n = s N_w + (K_imp + B_imp s) N_ref against s Delta
    nw, nr = list(f["N_w"]), list(f["N_ref"])
    num = [0] * (max(len(nw) + 1, len(nr) + 1))
    for i, c in enumerate(nw):
        num[i + 1] = num[i + 1] + c
    for i, c in enumerate(nr):
        num[i] = num[i] + c * g.K_imp
        num[i + 1] = num[i + 1] + c * g.B_imp
    while len(num) > 1 and isinstance(num[-1], (int, float)) and num[-1] == 0:
        num.pop()
    delta = list(f["Delta"])
    while len(delta) > 1 and isinstance(delta[-1], (int, float)) and delta[-1] == 0:
        delta.pop()
    deg_n, deg_d = len(num) - 1, len(delta)
    if deg_n == deg_d + 1:
        a, b = num[-1], delta[-1]
        ok &= ((_lo(a, n) > 0) & (_lo(b, n) > 0)) | ((_hi(a, n) < 0) & (_hi(b, n) < 0))
    elif deg_n > deg_d + 1:
        ok &= False
    return ok


def _split(lo, hi, j):
    """Two halves of boxes along column j (geometric midpoint: positive parameters)."""
    m = np.sqrt(lo[:, j] * hi[:, j])
    m = np.where((m > lo[:, j]) & (m < hi[:, j]), m, 0.5 * (lo[:, j] + hi[:, j]))
    lo2, hi2 = lo.copy(), hi.copy()
    hi1 = hi.copy()
    hi1[:, j] = m
    lo2[:, j] = m
    return np.concatenate([lo, lo2]), np.concatenate([hi1, hi2])


def _widest(lo, hi, lo0, hi0):
    """Per box, the column of widest relative (log) width."""
    rel = np.log(hi / lo) / np.log(hi0 / lo0)
    return np.argmax(rel, axis=1)


def _plant_at(pset: PlantSet, names, values, port) -> Plant:
    """The plant of the set at ``values`` of ``names``; B_l at its lower end for the load
    port (the worst case), J_l at the nominal value (it does not enter)."""
    kw = dict(zip(names, (float(v) for v in values)))
    kw["B_l"] = float(pset.box["B_l"][0])
    return replace(pset.nominal, **kw)


class _Sampler:
    """Float margins of point plants (for the worst sampled plant and counterexamples)."""

    W = np.concatenate([[0.0], np.geomspace(1e-2, 1e7, 500)])

    def __init__(self, design: Design, pset: PlantSet, port: str):
        self.design, self.pset, self.port = design, pset, port
        self.best = (math.inf, math.inf, None)
        self.checked = set()

    def margin(self, plant: Plant) -> tuple[float, float]:
        d = replace(self.design, plant=plant)
        with np.errstate(all="ignore"):
            re = PortModel.from_design(d).re_z_spring(self.W)
        re = np.where(np.isfinite(re), re, -np.inf)
        shift = plant.B_l if self.port == "load" else 0.0
        i = int(np.argmin(re))
        return float(re[i] + shift), float(self.W[i])

    def suspect(self, m: float):
        """The worst sampled plant when its float margin is below ``m`` and it was not
        certified exactly yet (each plant is certified once)."""
        mw, _, p = self.best
        if p is None or not mw < m or p in self.checked:
            return None
        self.checked.add(p)
        return p

    def add(self, plant: Plant):
        m, w = self.margin(plant)
        if m < self.best[0]:
            self.best = (m, w, plant)
        return m


#: the first parameter grid has about this many boxes (k per uncertain parameter)
FIRST_GRID = 64


def _grid_boxes(lo: np.ndarray, hi: np.ndarray):
    """The box cut into k^d equal (log) boxes, k^d <= FIRST_GRID (one form evaluation
    proves most of them; the float cut points make the children cover the box exactly)."""
    d = lo.shape[0]
    if d == 0:
        return lo.reshape(1, 0), hi.reshape(1, 0)
    k = max(1, int(math.floor(FIRST_GRID ** (1.0 / d) + 1e-9)))
    edges = []
    for i in range(d):
        e = np.geomspace(lo[i], hi[i], k + 1)
        e[0], e[-1] = lo[i], hi[i]
        edges.append(e)
    rows_lo, rows_hi = [], []
    for idx in itertools.product(range(k), repeat=d):
        rows_lo.append([edges[i][j] for i, j in enumerate(idx)])
        rows_hi.append([edges[i][j + 1] for i, j in enumerate(idx)])
    return (np.array(rows_lo, dtype=float).reshape(-1, d),
            np.array(rows_hi, dtype=float).reshape(-1, d))


def _cat(a: list, b: list) -> list:
    """Two lists of :class:`Iv` (over boxes) joined box-wise."""
    return [Iv(np.concatenate([x.lo, y.lo]), np.concatenate([x.hi, y.hi])) for x, y in zip(a, b)]


def _gradient_polys(raw_a: list, raw_m: list, d: int, n: int, length: int, j: int):
    """``(Pm, G)`` of the centred form of the whole polynomial,
    ``P(x; p) in P(x; m) + sum_i G_i(x) (p_i - m_i)`` with ``G_i(x) = sum_k g_ki x^k`` and
    ``g_ki`` enclosing ``dc_k/dp_i`` over the box (mean-value theorem along the segment from
    ``m`` to ``p``, inside the box): ``Pm`` the coefficients at the centre, ``G`` per
    parameter (``d`` of them; the deviations ``p_i - m_i`` are :func:`_deviations`); every
    list has P's ``length``
    coefficients after x^j is divided out.  It keeps the correlation between the
    coefficients that the coefficient-wise enclosure loses (their parameter errors largely
    cancel where the terms of different degree are comparable)."""
    Pm = [_full(v, n) for v in raw_m[j:j + length]]
    G = []
    for i in range(d):
        G.append([_full(a.g[i], n) if isinstance(a, IvAD) and not _zero(a.g[i])
                  else Iv(np.zeros(n)) for a in raw_a[j:j + length]])
    return Pm, G


class _Table:
    """Parameter boxes and the interval coefficients of P (x^j divided out) and D on each."""

    def __init__(self, forms: BoxForms, design: Design, c):
        self.forms, self.design, self.c = forms, design, c
        d = len(forms.names)
        self.lo, self.hi = np.zeros((0, d)), np.zeros((0, d))
        self.P, self.D = None, None
        # the polynomial-level centred form: P at the box centre and, per parameter, the
        # polynomial of dP/dp_i over the box, with the deviations box_i - m_i
        self.Pm, self.G, self.dev = None, None, None
        self.j = 0
        self.n_top = 0  # degree of P before x^j is divided out
        self.n_d = 0

    def add(self, lo, hi) -> int:
        """Append boxes; returns the id of the first."""
        first = self.lo.shape[0]
        n = lo.shape[0]
        m = np.sqrt(lo * hi)
        m = np.where((m >= lo) & (m <= hi), m, lo)
        fa = self.forms.evaluate(lo, hi, ad=True)
        fm = self.forms.evaluate(m, m)
        g = self.design.gains
        raw_a = _combine_raw(fa, g.K_imp, g.B_imp, self.c)
        raw_m = _combine_raw(fm, g.K_imp, g.B_imp, self.c)
        dev = _deviations(lo, hi, m)
        P, j = _strip(_centred(raw_a, raw_m, dev, n), n)
        D, _ = _strip(_centred(list(fa["D"]), list(fm["D"]), dev, n), n)
        if _ != 0:
            D = [Iv(np.zeros(n))] * _ + D
        Pm, G = _gradient_polys(raw_a, raw_m, len(dev), n, len(P), j)
        if self.P is None:
            self.P, self.D, self.j = P, D, j
            self.Pm, self.G, self.dev = Pm, G, dev
            self.n_top, self.n_d = len(P) - 1 + j, len(D) - 1
        else:
            self.P, self.D, self.Pm = _cat(self.P, P), _cat(self.D, D), _cat(self.Pm, Pm)
            self.G = [_cat(a, b) for a, b in zip(self.G, G)]
            self.dev = _cat(self.dev, dev)
        self.lo, self.hi = np.concatenate([self.lo, lo]), np.concatenate([self.hi, hi])
        return first

    def _centred(self, pid, a, b, reverse: bool):
        """Lower bounds (over [a, b], at its centre) of the centred form on the pieces; in
        ``y = 1/x`` (reversed coefficients) on the tail."""
        def take(cs):
            cs = [c.take(pid) for c in cs]
            return cs[::-1] if reverse else cs
        return _centred_lower(take(self.Pm), [take(g) for g in self.G],
                              [d.take(pid) for d in self.dev], a, b, len(pid))

    def bounds(self, pid, xa, xb):
        """Per piece: lower bound of P, lower bound at the centre frequency, and a lower
        bound of Re Z_s (+ shift) - m where P >= 0 is proven (P_lo x^j / D_hi, else 0)."""
        n = len(pid)
        P = [cc.take(pid) for cc in self.P]
        D = [cc.take(pid) for cc in self.D]
        lower = np.full(n, -np.inf)
        centre = np.full(n, -np.inf)
        extra = np.zeros(n)
        tail = np.isinf(xb)
        fin = np.nonzero(~tail)[0]
        if fin.size:
            Pf = [cc.take(fin) for cc in P]
            lf, cf = _enclose(Pf, xa[fin], xb[fin], fin.size)
            lc, cc_ = self._centred(pid[fin], xa[fin], xb[fin], reverse=False)
            lf, cf = np.maximum(lf, lc), np.maximum(cf, cc_)
            lower[fin], centre[fin] = lf, cf
            with np.errstate(all="ignore"):
                dh = _power_form([cc.take(fin) for cc in D], xa[fin], xb[fin], fin.size).hi
                xj = np.nextafter(xa[fin] ** self.j, _NEG) if self.j else 1.0
                e = np.nextafter(np.nextafter(lf * xj, _NEG) / dh, _NEG)
            extra[fin] = np.where((lf >= 0) & (dh > 0) & np.isfinite(e), e, 0.0)
        tl = np.nonzero(tail)[0]
        if tl.size:
            ya = np.zeros(tl.size)
            with np.errstate(divide="ignore"):
                yb = np.nextafter(1.0 / xa[tl], _POS)
            lt, ct = _enclose([cc.take(tl) for cc in P[::-1]], ya, yb, tl.size)
            lc, cc_ = self._centred(pid[tl], ya, yb, reverse=True)
            lt, ct = np.maximum(lt, lc), np.maximum(ct, cc_)
            lower[tl], centre[tl] = lt, ct
            if self.n_top == self.n_d:  # P/D = Q(y)/Dr(y) on the tail
                with np.errstate(all="ignore"):
                    dh = _power_form([cc.take(tl) for cc in D[::-1]], ya, yb, tl.size).hi
                    e = np.nextafter(lt / dh, _NEG)
                extra[tl] = np.where((lt >= 0) & (dh > 0) & np.isfinite(e), e, 0.0)
        return lower, centre, extra


def controller_tied(design: Design, pset: PlantSet, names) -> list[str]:
    """The uncertain plant parameters (of ``names``) that the controller's blocks depend on
    (:func:`synth.model.core.structure_blocks` at both ends of the interval differ)."""
    g = design.gains
    tied = []
    for n in names:
        if n not in MODEL_OF:   # Jh_m, ..., Nh: the controller's own model
            continue
        ends = [structure_blocks(replace(pset.nominal, **{n: float(v)}), design.structure,
                                 g.K_p, g.K_d, g.w_q, g.q_damping) for v in pset.box[n]]
        if ends[0] != ends[1]:
            tied.append(n)
    return tied


def robust_certify(design: Design, plant_set: PlantSet, port: str = "load",
                   required_margin: float = 0.0, time_limit: float = 20.0,
                   max_pieces: int = MAX_PIECES, tighten: int = 0) -> RobustCertificate:
    """Prove ``design``'s gains passive at ``port`` (with ``required_margin``) and its loop
    stable for every plant of ``plant_set``, continuous time.

    Parameters
    ----------
    design : Design
        The gains and structure (its plant is ignored: every plant comes from the set).
    plant_set : PlantSet
        The box of plants (``ProblemSpec.plant_set``).
    port, required_margin
        As in :func:`synth.certification.certify.certify`.
    time_limit : float
        Seconds; when spent the verdict is ``not proven`` (never passive).
    tighten : int
        After a proof, up to this many further proofs at a margin halfway between the
        proven lower bound and the worst sampled margin (each raising the lower bound).

    Returns
    -------
    RobustCertificate
        ``passive`` only on proof (module docstring); the worst sampled plant and its exact
        margin; the proven lower bound of the margin over the set.
    """
    if port not in PORTS:
        raise ValueError(f"port must be one of {PORTS}, got {port!r}")
    t0 = time.perf_counter()
    pset = plant_set
    forms = BoxForms(design, pset)
    names = forms.names
    d = len(names)
    lo0 = np.array([[pset.box[n][0] for n in names]], dtype=float).reshape(1, d)
    hi0 = np.array([[pset.box[n][1] for n in names]], dtype=float).reshape(1, d)
    safe0 = np.where(hi0 > lo0, hi0, lo0 * 2)  # for relative widths
    m = float(required_margin)
    shift = float(pset.box["B_l"][0]) if port == "load" else 0.0
    # c = shift - m enclosed (a float difference rounds); exactly 0 when both are 0
    c = 0.0 if shift == m else Iv(np.nextafter(shift - m, _NEG), np.nextafter(shift - m, _POS))
    sampler = _Sampler(design, pset, port)
    unit = units_of(pset.nominal.kind).damping

    def finish(verdict, reason, lower=None, stable=None, pieces=0, sboxes=0, cex=None):
        if cex is not None:
            cert = cex
            wp = sampler.best[2]
        else:
            mw, ww, wp = sampler.best
            cert = certify(replace(design, plant=wp), port, m) if wp is not None else None
        return RobustCertificate(
            port=port, verdict=verdict, required_margin=m, margin_lower_bound=lower,
            worst_sampled_margin=cert.margin if cert else math.nan,
            worst_omega=cert.worst_omega if cert else math.nan,
            worst_plant=set_coordinates(wp) if wp is not None else {}, stable=stable,
            pieces=pieces, stability_boxes=sboxes, seconds=time.perf_counter() - t0,
            reason=reason, plant_set=pset.to_dict(),
            sampled="continuous time only: the sampled-data loop over the set is not proven")

    # 0. what runs: the controller's blocks are fixed numbers, so a parameter the block
    # table feeds into the controller (K and N in Pt^-1 and C_ff, N in the gain scale) is
    # the *nominal* value there, while the generated forms tie it to the plant's: over such
    # a parameter the forms would certify a controller that follows the plant
    tied = controller_tied(design, pset, names)
    if tied:
        return finish("not proven", "not proven: the controller's blocks use "
                      f"{', '.join(tied)} (fixed at the nominal value in what runs), and the "
                      "model ties them to the plant's; an uncertain "
                      f"{' or '.join(tied)} is not certified for this structure")

    # 1. point plants first: the vertices and the centre (a counterexample ends the search)
    for v in _corners(pset, names, lo0[0], hi0[0]):
        sampler.add(_plant_at(pset, names, v, port))
    cex = _counterexample(design, sampler, port, m)
    if cex is not None:
        return finish("not passive", f"a plant of the set is not passive: {cex.reason}", cex=cex)

    # 2. stability, residue and properness over the box
    done, stable, sboxes = _stability(forms, design, pset, names, port, m, lo0, hi0, safe0,
                                      sampler, finish, t0, time_limit)
    if done is not None:
        return done

    # 3. the real part over (box x frequency)
    done, pieces, bound = _real_part(forms, design, pset, names, port, m, c, lo0, hi0, safe0,
                                     sampler, finish, t0, time_limit, max_pieces, stable, sboxes)
    if done is not None:
        return done
    lower_bound = m + (bound if math.isfinite(bound) else 0.0)
    where = {"load": f"B_l >= {pset.box['B_l'][0]:g} {unit} (the vertex B_l = lo), every J_l",
             "spring": "every J_l and B_l (they do not enter Z_s)"}[port]
    lower_bound, extra, proven_at = _tighten(design, pset, port, lower_bound, sampler, t0,
                                             time_limit, max_pieces, tighten, unit)
    pieces += extra
    return finish("passive", f"proven over the set: Delta Hurwitz (Kharitonov, {sboxes} "
                  f"box(es)), Re Z_s{' + B_l' if port == 'load' else ''} >= {m:g} {unit} "
                  f"(interval branch-and-bound, {pieces} pieces); {where}{proven_at}",
                  lower=lower_bound, stable=True, pieces=pieces, sboxes=sboxes)


def _corners(pset: PlantSet, names, lo: np.ndarray, hi: np.ndarray) -> list[np.ndarray]:
    """The box's vertices, its (geometric) centre and the nominal plant."""
    out = [np.array(v) for v in itertools.product(*[(lo[j], hi[j]) for j in range(len(names))])]
    out.append(np.sqrt(lo * hi))
    out.append(np.array([getattr(pset.nominal, n) for n in names], dtype=float))
    return out


def _real_part(forms, design, pset, names, port, m, c, lo0, hi0, safe0, sampler, finish,
               t0, time_limit, max_pieces, stable, sboxes):
    """Step 3 of :func:`robust_certify`: the interval branch-and-bound of the real part over
    (box x frequency).  Returns ``(certificate or None, pieces, bound)``: a certificate when
    the search ends without a proof (not passive, not proven), else the proven slack bound."""
    d = len(names)
    # 3. the real part over (box x frequency): pieces (p-box id, [xa, xb]); the interval
    # coefficients of P and D are computed once per p-box (a table grown by the splits)
    w = W_EDGES
    xa = np.concatenate([[0.0], w ** 2])
    xb = np.concatenate([w ** 2, [np.inf]])
    table = _Table(forms, design, c)
    glo, ghi = _grid_boxes(lo0[0], hi0[0])
    table.add(glo, ghi)
    nb0 = glo.shape[0]
    pid = np.repeat(np.arange(nb0), len(xa))
    xa, xb = np.tile(xa, nb0), np.tile(xb, nb0)
    pieces = 0
    bound = math.inf
    while pid.shape[0]:
        n = pid.shape[0]
        pieces += n
        if pieces > max_pieces:
            return finish("not proven", f"not proven: budget of {max_pieces} pieces spent",
                          stable=stable, pieces=pieces, sboxes=sboxes), pieces, bound
        if time.perf_counter() - t0 > time_limit:
            return finish("not proven", f"not proven: time limit {time_limit:g} s spent",
                          stable=stable, pieces=pieces, sboxes=sboxes), pieces, bound
        lower, centre_lo, extra = table.bounds(pid, xa, xb)
        done = lower >= 0
        if done.any():
            bound = min(bound, float(np.min(extra[done])))
        keep = ~done
        pid, xa, xb, centre_lo = pid[keep], xa[keep], xb[keep], centre_lo[keep]
        if not pid.shape[0]:
            break
        plo, phi = table.lo[pid], table.hi[pid]
        # counterexample search at the worst open pieces' centres
        order = np.argsort(centre_lo)[:3]
        for i in order:
            sampler.add(_plant_at(pset, names, np.sqrt(plo[i] * phi[i]), port))
        cex = _counterexample(design, sampler, port, m)
        if cex is not None:
            return finish("not passive", f"a plant of the set is not passive: {cex.reason}",
                          stable=stable, pieces=pieces, sboxes=sboxes, cex=cex), pieces, bound
        # split: in x where the centre frequency's enclosure holds (or no parameter is
        # uncertain), else along the widest parameter
        split_x = (centre_lo >= 0) | (d == 0)
        if d:
            rel = np.log(phi / plo) / np.log(safe0 / lo0)
            split_x |= np.max(rel, axis=1) < 1e-6
        npid, na, nb = [], [], []
        if split_x.any():
            a, b, q = xa[split_x], xb[split_x], pid[split_x]
            with np.errstate(all="ignore"):
                mid = np.where(np.isinf(b), np.maximum(a, 1.0) * 1e4,
                               np.where(a == 0, b * 1e-4, np.sqrt(a * b)))
            if np.any((mid <= a) | (mid >= b)):
                return finish("not proven", "not proven: a frequency piece too small to split",
                              stable=stable, pieces=pieces, sboxes=sboxes), pieces, bound
            npid += [q, q]
            na += [a, mid]
            nb += [mid, b]
        sp = ~split_x
        if sp.any():
            _split_pboxes(table, pid[sp], xa[sp], xb[sp], d, safe0, lo0, npid, na, nb)
        pid = np.concatenate(npid)
        xa, xb = np.concatenate(na), np.concatenate(nb)
    return None, pieces, bound


def _tighten(design, pset, port, lower_bound, sampler, t0, time_limit, max_pieces, tighten,
             unit):
    """Up to ``tighten`` further proofs at a margin halfway between the proven lower bound
    and the worst sampled margin, each raising the lower bound.  Returns ``(lower bound,
    extra pieces, note)``."""
    pieces = 0
    proven_at = ""
    for _ in range(tighten):
        ub = sampler.best[0]
        left = time_limit - (time.perf_counter() - t0)
        target = lower_bound + 0.5 * (ub - lower_bound)
        if not (math.isfinite(ub) and target > lower_bound and left > 0):
            break
        sub = robust_certify(design, pset, port, target, time_limit=0.5 * left,
                             max_pieces=max_pieces, tighten=0)
        if not sub.passive:
            break
        lower_bound = max(lower_bound, sub.margin_lower_bound)
        pieces += sub.pieces
        proven_at = f"; the lower bound proven by a second branch-and-bound at {target:.6g} {unit}"
    return lower_bound, pieces, proven_at


def _split_pboxes(table, pid, xa, xb, d, safe0, lo0, npid, na, nb) -> None:
    """Split each distinct p-box of the pieces ``(pid, [xa, xb])`` once, along every
    parameter at least half as wide (relative, log) as its widest (fewer rounds of costly
    form evaluations); the children inherit the pieces' frequency intervals, appended to
    ``npid, na, nb``."""
    boxes, inv = np.unique(pid, return_inverse=True)
    l, h = table.lo[boxes], table.hi[boxes]
    rel = np.log(h / l) / np.log(safe0 / lo0)
    kids_lo, kids_hi, owner = [], [], []
    for bi in range(len(boxes)):
        dims = [k for k in range(d) if rel[bi, k] >= 0.5 * rel[bi].max() and h[bi, k] > l[bi, k]]
        for choice in itertools.product((0, 1), repeat=len(dims)):
            a_, b_ = l[bi].copy(), h[bi].copy()
            for k, side in zip(dims, choice):
                mk = math.sqrt(l[bi, k] * h[bi, k])
                if not l[bi, k] < mk < h[bi, k]:
                    mk = 0.5 * (l[bi, k] + h[bi, k])
                if side:
                    a_[k] = mk
                else:
                    b_[k] = mk
            kids_lo.append(a_)
            kids_hi.append(b_)
            owner.append(bi)
    first = table.add(np.array(kids_lo), np.array(kids_hi))
    for kid, bi in enumerate(owner):
        sel = inv == bi
        npid.append(np.full(int(sel.sum()), first + kid))
        na.append(xa[sel])
        nb.append(xb[sel])


def _stability(forms, design, pset, names, port, m, lo0, hi0, safe0, sampler, finish, t0,
               time_limit):
    """Step 2 of :func:`robust_certify`: Delta Hurwitz (Kharitonov), residue and properness
    over the box, splitting where the hull is too wide.  Returns ``(certificate or None,
    stable, boxes)``: a certificate when the search ends there (not passive, not proven)."""
    d = len(names)
    slo, shi = lo0.copy(), hi0.copy()
    sboxes = 0
    stable = True
    while slo.shape[0]:
        if time.perf_counter() - t0 > time_limit:
            return finish("not proven", f"not proven: time limit {time_limit:g} s spent in the "
                          "stability branch-and-bound", stable=None, sboxes=sboxes), None, sboxes
        sboxes += slo.shape[0]
        ok = _loop_ok(forms, slo, shi, design)
        slo, shi = slo[~ok], shi[~ok]
        if not slo.shape[0]:
            break
        if d == 0 or sboxes > MAX_STABILITY_BOXES:
            stable = None
            # a box that failed: an exact test at its centre tells unstable from not proven
            centre = np.sqrt(slo[0] * shi[0])
            p = _plant_at(pset, names, centre, port)
            cc = certify(replace(design, plant=p), port, m)
            sampler.add(p)
            if not cc.passive:
                sampler.best = (cc.margin, cc.worst_omega, p)
                return finish("not passive", f"a plant of the set is not passive: {cc.reason}",
                              stable=False, sboxes=sboxes, cex=cc), None, sboxes
            return finish("not proven", "not proven: stability (Kharitonov hull of Delta), "
                          "residue or properness could not be shown over the whole box",
                          stable=None, sboxes=sboxes), None, sboxes
        for i in range(min(slo.shape[0], 4)):  # centres of failing boxes: counterexamples?
            p = _plant_at(pset, names, np.sqrt(slo[i] * shi[i]), port)
            sampler.add(p)
        cex = _counterexample(design, sampler, port, m)
        if cex is not None:
            return finish("not passive", f"a plant of the set is not passive: {cex.reason}",
                          stable=None, sboxes=sboxes, cex=cex), None, sboxes
        j = _widest(slo, shi, lo0, safe0)
        nlo, nhi = [], []
        for col in range(d):
            sel = j == col
            if sel.any():
                a, b = _split(slo[sel], shi[sel], col)
                nlo.append(a)
                nhi.append(b)
        slo, shi = np.concatenate(nlo), np.concatenate(nhi)

    return None, stable, sboxes


def _counterexample(design: Design, sampler: _Sampler, port: str, m: float):
    """The exact certificate of the worst sampled plant when it looks not passive (float
    margin below the requirement): returned only when the exact test says not passive."""
    p = sampler.suspect(m)
    if p is None:
        return None
    cert = certify(replace(design, plant=p), port, m)
    return None if cert.passive else cert


def robust_certify_spec(design: Design, spec, port: str | None = None) -> RobustCertificate:
    """:func:`robust_certify` with the spec's set, port, margin and time limit (continuous
    time; the sampled-data loop over the set at the spec's rate is
    :func:`synth.deploy.robust_sampled.with_sampled_proof`)."""
    return robust_certify(design, spec.plant_set, port or spec.safety.port, spec.safety.margin,
                          time_limit=spec.robust.time_limit_s, tighten=2)

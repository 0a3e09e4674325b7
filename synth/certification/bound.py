"""Rigorous upper bound on the best objective over a gain box (spatial branch-and-bound).

**The relaxation U bounds.**  ``U`` is an upper bound on the objective (rendered stiffness
``K_imp N_ref(0)/Delta(0)``, or ``K_imp``) over every design with its gains in the box,
K_imp in ``[K_imp lo, K_imp hi]`` and

    P(x) = A(x) + K_imp R_K(x) >= 0  for every x = w^2 >= 0,   A = R_0 + B_imp R_B + (shift - m) D

(continuous-time real-part passivity at the port with margin m: shift = B_l at the load
port, 0 at the spring port; the condition of :mod:`synth.certification.infeasibility`).
Only that condition is used, at finitely many frequencies x_i and as x -> inf (P's top
coefficient >= 0).  Internal stability (Routh of Delta), the residue and properness
conditions are *dropped*: the bound holds for the larger set, so for every design
:func:`~synth.certification.certify.certify` passes (``passive`` requires
``real_part_ok``).  On a sampled-data problem the caller adds a second necessary
condition (``sampled``: :class:`synth.deploy.sampled_bound.SampledBounder`, the real part
of the sampled loop's fundamental at finitely many frequencies below Nyquist, which the
lifted sampled-data certificate implies); the continuous one stays, because synthesis
accepts a design there only when the continuous certificate also passes
(:func:`synth.synthesis.synthesize._certify_best` certifies every winner with
``certify``).  A box's bound is then the smaller of the two (:data:`RELAXATION` and the
condition's name in ``OptimalityBound.relaxation``).

**One frequency, one box.**  P is affine in K_imp, so at any x_i where ``R_K(x_i) < 0``,
``K_imp <= A(x_i) / (-R_K(x_i))``; the same from the top coefficients; and ``K_imp <=
K_imp hi``.  With r = N_ref(0)/Delta(0) (r = 1 for ``k_imp``), every design of the set in a
sub-box B has objective <= t as soon as, for one of those bounds,

    sup_B (P1 + t P2) <= 0,   P1 = A(x_i) N_ref(0),  P2 = R_K(x_i) Delta(0)  (< 0 on B)

(with Delta(0) > 0 and N_ref(0) > 0 proved on B).  P1 and P2 are exact polynomials in the
gains (python-flint ``fmpq_mpoly``: every plant parameter is the exact rational its float
is; the variable is w_q, whose box is 2 pi [f_lo, f_hi] enclosed outward with arb's pi),
divided by their common monomial factor in the gains whose box is > 0 (a positive factor).

**Range forms.**  The main one is the *Bernstein form*: P on the box (ends rounded
outward to 24-bit dyadics, so the box is enclosed) mapped to the unit box,
``Q(u) = P(lo + (hi - lo) u)``, and its Bernstein coefficients of degree n computed
exactly (one fmpq_mat product per variable); Q's range on [0, 1]^4 lies between the
smallest and the largest coefficient, and the coefficients of P1 + t P2 are b1 + t b2 at a
common degree.  So once every b2 < 0 (P2 < 0 on B), ``t = max_beta b1/(-b2)`` (exact,
rounded up) gives sup_B (P1 + t P2) <= 0.  The same coefficients in floats rank the
candidate frequencies; the exact ones are computed for the best-ranked frequency until one
proves a bound.  Where the Bernstein form proves no frequency,
the natural form (each monomial's range from its ends) and the centred form (re-expanded
about B's exact centre, |delta_j| <= r_j) bound sup_B in outward-rounded ball arithmetic
(``arb``); their smallest t is found in floats and proved in arb.  A box in which no K_imp
of the box's range satisfies P(x_i) >= 0 at some x_i (P's exact Bernstein coefficients are
all negative at both ends of that range) is discarded as empty.

**Branch-and-bound.**  The sub-boxes are kept in a heap by their bound; the one with the
largest bound is split (at a float point, so the children cover the parent exactly) in a
gain along which the Bernstein bound's maximising multi-index is interior (the widest such
gain, unless another is more than 1/``HINT_WIDTH`` times wider; else the widest gain), and
boxes whose bound is at most the incumbent (a certified design's objective) are discarded.
U is the largest bound of a box not discarded (or the incumbent), and
``gap = (U - value) / U``.  With ``relaxed_value`` (a design of the relaxation above the
incumbent) the boxes are discarded, and the search stops, against it instead; U =
max(open bounds, relaxed_value) is still an upper bound, and the gap is reported against
the incumbent.  Candidate frequencies (numeric: x = 0, x = inf, the local
minima over w of the largest, over the box's centre and corners, of r A/(-R_K), the ends of
its sublevel runs at :data:`RISES` times the best, the minima at the centre, the parent's
and the incumbent's worst frequencies) decide only how tight the bound is, never whether
it holds.
"""
from __future__ import annotations

from dataclasses import dataclass
import functools
import heapq
import itertools
import math
import time

import numpy as np

from ..model.blocks import forms_function
from ..model.core import Plant, Structure, c_scale, horner, model_params, polyval_asc

#: gains the bound branches over (K_imp is bounded in closed form; q_damping is fixed)
GAINS = ("K_p", "K_d", "f_dob_hz", "B_imp")
#: frequencies [rad/s] of the numeric scan for candidate frequencies (local minima are
#: refined by golden-section search in log w)
_SCAN_W = np.geomspace(1e-3, 1e9, 721)
MAX_FREQS = 6
#: rises of the estimated bound above its best minimum at which more candidate
#: frequencies are taken (:func:`_sublevel_ends`)
RISES = (1.5, 4.0)
#: the split gain named by the Bernstein form is split unless another gain is wider than
#: it by more than 1/HINT_WIDTH (relative widths, log for gains > 0)
HINT_WIDTH = 0.5
#: stall rule: after STALL_BOXES boxes, the search stops when the gap's decrease over the
#: last STALL_BOXES boxes, kept up for the rest of the budget, would not reach the target
#: (counted in boxes, so as reproducible as the budget itself)
STALL_BOXES = 100
#: grids (of SURROGATE_GRID points, each around the best of the last) for a surrogate's
#: weight
SURROGATE_STEPS, SURROGATE_GRID = 4, 17
#: frequencies (the next-ranked after the one that proves a box's bound) tried as the
#: second frequency of a surrogate (:meth:`_Bounder._surrogate_est`)
PARTNERS = 2
#: binding frequencies of the box's points tried in surrogates (:meth:`_Bounder.binding`)
MAX_BINDING = 4
#: a surrogate is proved exactly only where its float estimate is below the proved bound
#: by at least this share
SURROGATE_GAIN = 1e-6
#: the relaxation U is an upper bound for (OptimalityBound.relaxation)
RELAXATION = ("continuous-time real-part passivity at the port (P(x) >= 0 on x = w^2 >= 0), "
              "gains and K_imp in the box; stability, residue and properness dropped")
#: added on a sampled-data problem (synth.synthesis.synthesize.with_bound), after the
#: sampled-data condition's name
SAMPLED_NOTE = ("; the continuous condition is kept there because synthesis accepts a design "
                "on a sampled-data problem only when the continuous certificate passes too")


@dataclass(frozen=True)
class OptimalityBound:
    """Upper bound on the objective over the whole gain box and how it was reached."""

    upper: float          # rigorous upper bound U (inf when none was found)
    value: float          # the incumbent's objective
    gap: float            # (U - value) / U
    boxes: int            # boxes examined
    seconds: float
    reason: str           # "gap target reached" or why it stopped
    #: the open boxes with the largest bounds, best first: ((bound, box), ...), where a
    #: better design than the incumbent may still be (local solves are seeded from them)
    best_boxes: tuple = ()
    #: the set of designs U is an upper bound for (:data:`RELAXATION`)
    relaxation: str = RELAXATION

    def to_dict(self) -> dict:
        return {"upper_bound": self.upper if math.isfinite(self.upper) else None,
                "value": self.value, "gap": self.gap if math.isfinite(self.gap) else None,
                "boxes": self.boxes, "seconds": self.seconds, "reason": self.reason,
                "relaxation": self.relaxation}


def upper_float(b) -> float:
    """A float >= every point of the arb ball ``b`` (inf for an indeterminate ball)."""
    u = float(b.mid()) + float(b.rad())
    if math.isnan(u):
        return math.inf
    return math.nextafter(math.nextafter(u, math.inf), math.inf)


def lower_float(b) -> float:
    return -upper_float(-b)


def exact_q(v):
    """A float (or Fraction) as an exact fmpq."""
    from fractions import Fraction
    from flint import fmpq

    f = Fraction(v)
    return fmpq(f.numerator, f.denominator)


class _Bounder:
    """The bounds of one (plant, structure, port, objective): the coefficient forms as
    exact polynomials (python-flint ``fmpq_mpoly``) in the gains K_p, K_d, w_q, B_imp, with
    every plant parameter an exact rational (the float it is)."""

    VARS = ("K_p", "K_d", "w_q", "B_imp")

    def __init__(self, plant: Plant, structure: Structure, box0: dict, port: str,
                 margin: float, objective: str):
        from flint import arb, fmpq_mpoly_ctx

        self.arb = arb
        self.plant, self.structure, self.box0 = plant, structure, box0
        self.objective = objective
        self.fn = forms_function(structure.key)
        self.fconsts = [float(v) for v in (*model_params(plant), c_scale(plant, structure))]
        shift = plant.B_l if port == "load" else 0.0
        self.c_f = shift - margin
        self.free = [n for n in GAINS if box0[n][0] < box0[n][1]]
        if structure.architecture == "none":
            self.free = [n for n in self.free if n != "f_dob_hz"]
        self.ctx = fmpq_mpoly_ctx.get(self.VARS, "lex")
        gens = self.ctx.gens()
        self.gens = gens
        Kp, Kd, wq, B = gens
        consts = [exact_q(v) for v in self.fconsts]
        f = self.fn(*consts, Kp, Kd, wq, exact_q(box0["q_damping"][0]))
        one = self.ctx.from_dict({(0, 0, 0, 0): 1})
        f = {k: [c if hasattr(c, "compose") else one * c for c in v] for k, v in f.items()}
        c = exact_q(shift) - exact_q(margin)            # exact
        n = max(len(f[k]) for k in ("R_0", "R_B", "D"))
        zero = one * 0
        at = lambda k, i: f[k][i] if i < len(f[k]) else zero  # noqa: E731
        self.A = [at("R_0", i) + B * at("R_B", i) + c * at("D", i) for i in range(n)]
        self.RK = list(f["R_K"])
        self.N0, self.D0 = f["N_ref"][0], f["Delta"][0]
        k_hi = exact_q(box0["K_imp"][1])
        if objective == "rendered_stiffness":
            self.cap = (k_hi * self.N0, -self.D0)
        else:
            self.cap = (one * k_hi, -one)
        # objective <= P1 / (-P2) wherever P2 < 0 (x = inf: the top coefficients)
        top = len(self.RK) - 1
        self.top_ok = all(a.is_zero() for a in self.A[top + 1:])
        self._pairs = {}
        self._at_x = {}
        self._overflow, self._mags, self._points_cache = {}, None, {}
        self._last_forms = (None, None)
        self.signs = {"-D0": -self.D0, "-N0": -self.N0}

    # -- the pair (P1, P2) of one frequency -------------------------------------------
    def pair(self, x):
        if x in self._pairs:
            return self._pairs[x]
        if x == "cap":
            pr = self.cap
        else:
            if x == math.inf:
                if not self.top_ok:
                    pr = None
                else:
                    a, r = self.A[len(self.RK) - 1], self.RK[-1]
                    pr = (a, r)
            else:
                pr = self._at(x)
            if pr is not None and self.objective == "rendered_stiffness":
                pr = (pr[0] * self.N0, pr[1] * self.D0)
        if pr is not None:
            pr = self._reduced(pr)
        self._pairs[x] = pr
        return pr

    def _at(self, x):
        """(A(x), R_K(x)), exact polynomials in the gains (x a float, exactly); cached (the
        pairs and the emptiness test ask for the same frequencies)."""
        out = self._at_x.get(x)
        if out is None:
            xq = exact_q(x)
            out = self._at_x[x] = (horner(self.A, xq), horner(self.RK, xq))
        return out

    def _reduced(self, pr):
        """(P1, P2) divided by their common monomial factor in the gains whose whole box is
        > 0 (a positive factor: the sign of P1 + t P2 is kept, and lower degrees give
        tighter ranges)."""
        if pr[0].is_zero() or pr[1].is_zero():
            return pr
        c1 = list(pr[0].term_content().terms())[0][0]
        c2 = list(pr[1].term_content().terms())[0][0]
        lo = {"K_p": self.box0["K_p"][0], "K_d": self.box0["K_d"][0],
              "w_q": self.box0["f_dob_hz"][0], "B_imp": self.box0["B_imp"][0]}
        exps = [min(int(a), int(b)) if lo[n] > 0 else 0 for a, b, n in zip(c1, c2, self.VARS)]
        if not any(exps):
            return pr
        m = self.ctx.from_dict({tuple(exps): 1})
        return (pr[0] / m, pr[1] / m)

    # -- ranges over a box ---------------------------------------------------------------
    def _forms(self, b: dict):
        """The two range forms of box b: [(substitution or None, [ball of each variable's
        range])].  Natural form: the gains themselves over their box; centred form:
        P(c + delta), delta in [-r, r] (exact rational centre c); Bernstein form: P on the
        box mapped to [0, 1]^4 (ends rounded outward to short dyadics).  Cached for the
        last box (its polynomials' ranges are asked for more than once)."""
        key = tuple(sorted(b.items()))
        if self._last_forms[0] != key:
            self._last_forms = (key, self._make_forms(b))
        return self._last_forms[1]

    def _make_forms(self, b: dict):
        arb = self.arb
        lohi = {n: b[n] for n in ("K_p", "K_d", "B_imp")}
        fl, fh = b["f_dob_hz"]
        two_pi = 2 * arb.pi()
        lohi["w_q"] = (lower_float(two_pi * arb(fl)), upper_float(two_pi * arb(fh)))
        subs, rad, nat = [], [], []
        for g, n in zip(self.gens, self.VARS):
            lo, hi = lohi[n]
            c = (exact_q(lo) + exact_q(hi)) / 2
            subs.append(g + c)
            rad.append((0.0, upper_float(arb((exact_q(hi) - exact_q(lo)) / 2))) if lo < hi else (0.0, 0.0))
            nat.append((lo, hi))
        ends = [(exact_q(dyadic(lo, math.floor)), exact_q(dyadic(hi, math.ceil))) for lo, hi in nat]
        bern = [g * (h - l) + l for g, (l, h) in zip(self.gens, ends)]
        return [(None, nat, {}), (subs, rad, {}), (_BERN, bern, {_LOW: [l for l, _ in ends]})]

    def _bern(self, P, form, n=None, key=None):
        """The exact Bernstein coefficients (an object array of fmpq, shape n + 1) of P on
        the box of ``form``, of degree n per variable (default: P's own on the box).
        Cached in the form under ``key`` (a stable name of P; None: not cached)."""
        cache = form[2]
        if key is not None and (key, n) in cache:
            return cache[(key, n)]
        Q = self._composed(P, form, key)
        # degree -1 is flint's zero polynomial: one coefficient, 0
        arr = bernstein(Q, tuple(max(int(d), 0) for d in Q.degrees()) if n is None else n)
        if key is not None:
            cache[(key, n)] = arr
        return arr

    def _bern_float(self, Q, n, form, key):
        """:func:`bernstein_float` of the composed ``Q`` at degree n, cached in the form
        under ``key`` (the same numbers: a box asks for them more than once)."""
        cache = form[2]
        k = ("F", key, n)
        out = cache.get(k)
        if out is None:
            out = cache[k] = bernstein_float(Q, n)
        return out

    def _composed(self, P, form, key=None):
        """P on the box of the Bernstein form: P(lo + (hi - lo) u), u in [0, 1]^4."""
        cache = form[2]
        if key is not None and ("Q", key) in cache:
            return cache[("Q", key)]
        Q = P.compose(*form[1])
        if key is not None:
            cache[("Q", key)] = Q
        return Q

    def _terms(self, P, form):
        """{exponents: (coefficient arb, range ball of the monomial)} of P in ``form``.
        Monomial ranges are computed from their ends (a midpoint-radius product of wide
        balls would overestimate them): [prod lo^e, prod hi^e] for gains >= 0 in the
        natural form, [0, prod r^e] (all exponents even) or [-M, M] in the centred form."""
        arb = self.arb
        subs, ranges, cache = form
        Q = P if subs is None else P.compose(*subs)
        out = {}
        for mon, co in Q.terms():
            mon = tuple(int(e) for e in mon)
            m = cache.get(mon)
            if m is None:
                m = cache[mon] = self._monomial_range(mon, subs is not None, ranges)
            out[mon] = (arb(co), m)
        return out

    def _monomial_range(self, mon, centred: bool, ranges):
        arb = self.arb
        if not any(mon):
            return arb(1)
        lo, hi = arb(1), arb(1)
        ok = True
        for e, (l, h) in zip(mon, ranges):
            if e:
                if not centred and l < 0:
                    ok = False
                lo, hi = lo * ipow(arb(l), e), hi * ipow(arb(h), e)
        if centred:   # ranges are (0, r): |delta_j| <= r_j
            M = upper_float(hi)
            return arb(0).union(arb(M)) if all(e % 2 == 0 for e in mon) else arb(-M).union(arb(M))
        if ok:
            return arb(lower_float(lo)).union(arb(upper_float(hi)))
        m = arb(1)
        for e, (l, h) in zip(mon, ranges):
            if e:
                m = m * ipow(arb(l).union(arb(h)), e)
        return m

    def _sup_form(self, P, form, key=None) -> float:
        if form[0] is _BERN:
            return upper_float(self.arb(np.max(self._bern(P, form, key=key))))
        acc = self.arb(0)
        for a, m in self._terms(P, form).values():
            acc = acc + _sup_prod(a, m)
        return upper_float(acc)

    def bound_pair(self, pr, forms):
        """(t, hint): the smallest t (found in floats, then proved in arb) with
        sup_box (P1 + t P2) < 0, i.e. objective < t on the box, over the natural and
        centred forms of ``forms`` (the Bernstein form is :meth:`_bern_t`); (inf, None)
        when neither proves sup P2 < 0."""
        best = (math.inf, None)
        for form in forms:
            if form[0] is _BERN:
                continue
            if not self._sup_form(pr[1], form) < 0:
                continue
            t, h = self._solve_t(self._terms(pr[0], form), self._terms(pr[1], form),
                                 form[0] is not None)
            if t < best[0]:
                best = (t, h or best[1])
            elif h is not None:
                best = (best[0], h)
        return best

    def _bern_t(self, pr, form, key, exact: bool = True) -> float:
        """The smallest t >= 0 with every Bernstein coefficient of P1 + t P2 <= 0 (both at
        their common degree), so sup_box (P1 + t P2) <= 0: exact, max_beta b1/(-b2), once
        every b2 < 0 (sup P2 < 0); inf otherwise.  ``key`` names the pair.  With ``exact``
        False, the same from float coefficients: an estimate that ranks frequencies, never
        a bound."""
        Q, n = self._pair_composed(pr, form, key)
        if not exact:   # b2 first: b1 is not needed where some b2 >= 0
            b2 = self._bern_float(Q[1], n, form, (key, 1))
            if not (b2 < 0).all():
                return math.inf
            b1 = self._bern_float(Q[0], n, form, (key, 0))
            with np.errstate(all="ignore"):
                return max(float((b1 / -b2).max()), 0.0)
        cache = form[2]
        if ("T", key) not in cache:     # the box's bound() may ask again (sampled problems)
            b1, b2 = (self._bern(P, form, n, (key, i)) for i, P in enumerate(pr))
            cache[("T", key)] = (max(upper_float(self.arb(_exact_max_ratio(b1, b2))), 0.0)
                                 if np.all(b2 < 0) else math.inf)
        return cache[("T", key)]

    def _pair_composed(self, pr, form, key):
        """(P1 and P2 of the pair ``pr`` composed onto the Bernstein form's box, their
        common degree); ``key`` names the pair in the form's cache."""
        Q = [self._composed(P, form, (key, i)) for i, P in enumerate(pr)]
        return Q, tuple(max(int(a), int(b), 0) for a, b in zip(Q[0].degrees(), Q[1].degrees()))

    def _arrays(self, x, n, form, exact: bool):
        """(b1, b2): the Bernstein coefficients of the pair of frequency x at degree n,
        exact (fmpq object arrays) or floats."""
        key = ("pair", x)
        if exact:
            return tuple(self._bern(P, form, n, (key, i)) for i, P in enumerate(self.pair(x)))
        Q, _ = self._pair_composed(self.pair(x), form, key)
        return tuple(self._bern_float(Q[i], n, form, (key, i)) for i in range(2))

    def _surrogates(self, b: dict, x0, partners: list, form, best: float) -> float:
        """``best`` (the bound frequency ``x0`` proves on box b) lowered by the surrogates
        (:meth:`_surrogate_est`) of ``x0`` with each of ``partners`` (the next-ranked
        frequencies) and the box's binding frequencies (:meth:`binding`), and of the
        binding ones pairwise, each proved exactly, one after the other."""
        binding = self.binding(b)
        trials = [(x0, x) for x in _dedupe(binding + partners) if x != x0]
        trials += list(itertools.combinations(binding, 2))
        for xa, xb in trials:
            est = self._surrogate_est(xa, xb, form, best)
            if est is not None:
                best = min(best, self._surrogate_prove(est, form))
        return best

    def _surrogate_est(self, xa, xb, form, best: float):
        """The float estimate of the bound of a *surrogate* of two frequencies, as
        ``(t, xa, xb, n, w_a, w_b)``, or None where no weight improves on ``best`` (a bound
        already proved).

        Every passive design has ``P(xa) >= 0`` and ``P(xb) >= 0``, hence ``w_a P(xa) +
        w_b P(xb) >= 0`` for any weights ``w >= 0``: again ``A + K_imp R_K >= 0`` with the
        combined A and R_K, whose pair (P1, P2) is the same combination of the two
        frequencies' pairs, and so are its Bernstein coefficients (a linear map).  Where
        the frequency that binds K_imp moves across the box (:meth:`binding`), one
        frequency bounds the box by the designs that violate the other; the surrogate
        does not.  The weight is found in floats: the weights that keep every coefficient
        of P2 < 0 form an interval, on which the estimate max_beta b1/(-b2) is quasiconvex
        (nested grids); :meth:`_surrogate_prove` proves the bound with the exact
        coefficients."""
        (_, na), (_, nb) = (self._pair_composed(self.pair(x), form, ("pair", x)) for x in (xa, xb))
        n = tuple(max(u, v) for u, v in zip(na, nb))
        a1, a2 = self._arrays(xa, n, form, exact=False)
        c1, c2 = self._arrays(xb, n, form, exact=False)
        sa, sc = float(np.max(np.abs(a2))), float(np.max(np.abs(c2)))
        if not (sa > 0 and sc > 0 and math.isfinite(sa * sc)):
            return None
        A1, A2, C1, C2 = (v.ravel() for v in (a1 / sa, a2 / sa, c1 / sc, c2 / sc))
        # the weights lam in [0, 1] with lam A2 + (1 - lam) C2 < 0 everywhere (a margin)
        d = A2 - C2
        with np.errstate(all="ignore"):
            r = -C2 / d
        if np.any((d == 0) & (C2 >= 0)):
            return None
        lo = float(np.max(r[d < 0], initial=0.0))
        hi = float(np.min(r[d > 0], initial=1.0))
        pad = 1e-9 * (hi - lo)
        lo, hi = lo + pad, hi - pad
        if not lo < hi:
            return None

        def t_of(lams):   # per weight, max over the coefficients of P1/(-P2) of the mix
            L = lams[:, None]
            with np.errstate(all="ignore"):
                v = np.max((L * A1 + (1 - L) * C1) / -(L * A2 + (1 - L) * C2), axis=1)
            return np.where(np.isnan(v), np.inf, v)
        # t(lam) is quasiconvex (a maximum of linear-fractional functions, each monotone):
        # grids of SURROGATE_GRID weights, each around the best of the last
        for _ in range(SURROGATE_STEPS):
            lams = np.linspace(lo, hi, SURROGATE_GRID)
            tv = t_of(lams)
            k = int(np.argmin(tv))
            t, lam = float(tv[k]), float(lams[k])
            lo, hi = lams[max(k - 1, 0)], lams[min(k + 1, SURROGATE_GRID - 1)]
        if not t < best * (1 - SURROGATE_GAIN):
            return None
        return max(t, 0.0), xa, xb, n, lam / sa, (1 - lam) / sc

    def _surrogate_prove(self, est, form) -> float:
        """The bound of the surrogate ``est`` (:meth:`_surrogate_est`) proved with the exact
        Bernstein coefficients of the combination (weights: the exact rationals of the
        float weights; any weights >= 0 give a valid surrogate); inf where its P2 is not
        proved < 0."""
        _, xa, xb, n, wa, wb = est
        wa, wb = exact_q(wa), exact_q(wb)
        e1, e2 = self._arrays(xa, n, form, exact=True)
        f1, f2 = self._arrays(xb, n, form, exact=True)
        b1, b2 = wa * e1 + wb * f1, wa * e2 + wb * f2
        if not np.all(b2 < 0):
            return math.inf
        return max(upper_float(self.arb(_exact_max_ratio(b1, b2))), 0.0)

    def _ranked(self, xs, pairs, form, inside: bool = False):
        """The indices of ``pairs`` (of the frequencies ``xs``) by their float Bernstein
        estimates (:meth:`_bern_t` with ``exact`` False), lowest first and ties by index
        (``sorted``'s order), up to the first estimate that is inf.  An estimate is computed
        only where it may come next: it is at least :meth:`_low_ratio`, so no pair whose
        (lower bound, index) exceeds a known (estimate, index) precedes that one.  Unless
        the box is ``inside`` the gain box and no pair's float coefficients can overflow
        there (:meth:`_may_overflow`; a nan estimate has no lower bound), every estimate
        is computed and sorted."""
        est = {}

        def estimate(i):
            if i not in est:
                est[i] = self._bern_t(pairs[i], form, ("pair", xs[i]), exact=False)
            return est[i]
        if not inside or any(self._may_overflow(x) for x in xs):
            for i in sorted(range(len(xs)), key=estimate):
                if not math.isfinite(est[i]):
                    return
                yield i
            return
        low = [self._low_ratio(pr, form) for pr in pairs]
        left = sorted(range(len(xs)), key=lambda i: (low[i], i))
        while left:
            best = (math.inf, len(xs))
            for i in left:
                if (low[i], i) > best:
                    break
                best = min(best, (estimate(i), i))
            if not math.isfinite(best[0]):
                return
            yield best[1]
            left.remove(best[1])

    def _inside(self, b: dict) -> bool:
        """Whether box b lies in the gain box (so :meth:`_may_overflow` speaks for it)."""
        return all(self.box0[n][0] <= b[n][0] and b[n][1] <= self.box0[n][1] for n in GAINS)

    def _low_ratio(self, pr, form) -> float:
        """A lower bound on pair pr's float estimate max(0, max_beta b1/(-b2)) (b2 < 0): its
        term at the box's lowest corner, where b1 and b2 are the floats of P1's and P2's
        exact values (row 0 of every Bernstein matrix is (1, 0, ..., 0), and the float
        coefficients are finite: :meth:`_may_overflow`); inf where that b2 is not < 0
        (so is the estimate)."""
        lo = form[2][_LOW]
        b2 = float(pr[1](*lo))
        if not b2 < 0:
            return math.inf
        return max(float(pr[0](*lo)) / -b2, 0.0)

    def _may_overflow(self, x) -> bool:
        """False when no float Bernstein coefficient of pair x on any box inside the gain
        box can overflow (so none is nan): each coefficient of P composed onto a box is at
        most sum |c_alpha| prod_j L_j^alpha_j, L_j >= |lo_j| + |hi_j - lo_j| (the
        weighted l1 norm :func:`_weighted_l1`, submultiplicative: bounded through P's
        factors), and the float coefficients grow by at most prod_j (n_j + 1) (the
        Bernstein matrices' entries are in [0, 1]); with a margin of 2^100 over the float
        range for the norms' own rounding.  Cached."""
        out = self._overflow.get(x)
        if out is None:
            pr = self.pair(x)
            m = self._magnitudes()
            fN, fD = (m["N0"], m["D0"]) if self.objective == "rendered_stiffness" else (1.0, 1.0)
            if x == "cap":
                big = max(abs(self.box0["K_imp"][1]) * fN, fD)
            elif x == math.inf:
                big = max(m["A"][len(self.RK) - 1] * fN, m["RK"][-1] * fD)
            else:
                ax = abs(float(x))
                big = max(horner(m["A"], ax) * fN, horner(m["RK"], ax) * fD)
            amp = math.prod(max(int(a), int(b), 0) + 1
                            for a, b in zip(pr[0].degrees(), pr[1].degrees()))
            out = self._overflow[x] = not big * amp < 2.0 ** 900
        return out

    def _magnitudes(self) -> dict:
        """:func:`_weighted_l1` of each A_i, R_K_i, N_ref(0) and Delta(0), with L_j =
        2 (max(|lo_j|, |hi_j|) + hi_j - lo_j) + 1 over the gain box (w_q's from 7 f_dob)."""
        if self._mags is None:
            L = []
            for n in self.VARS:
                lo, hi = self.box0["f_dob_hz" if n == "w_q" else n]
                f = 7.0 if n == "w_q" else 1.0
                L.append(2 * f * (max(abs(lo), abs(hi)) + hi - lo) + 1)
            self._mags = {"A": [_weighted_l1(a, L) for a in self.A],
                          "RK": [_weighted_l1(r, L) for r in self.RK],
                          "N0": _weighted_l1(self.N0, L), "D0": _weighted_l1(self.D0, L)}
        return self._mags

    def _bern_hint(self, x, form, b: dict):
        """The gain to split: the bound max_beta b1/(-b2) of the pair of frequency x is
        attained at a multi-index beta*; along a gain where beta* is interior (0 < beta*_j
        < n_j) the bound is not attained at the box's face and splitting tightens it.  The
        widest (relative) such gain; None when beta* is a vertex (the widest is split)."""
        key = ("pair", x)
        n = next((k[1] for k in form[2] if k[0] == (key, 1)), None)
        if n is None:
            return None
        r = _floats(form[2][((key, 0), n)]) / -_floats(form[2][((key, 1), n)])
        beta = np.unravel_index(int(np.argmax(r)), r.shape)
        best, hint = -1.0, None
        for j, name in enumerate(self.VARS):
            name = "f_dob_hz" if name == "w_q" else name
            if name in self.free and 0 < beta[j] < n[j]:
                w = _rel_width(self, name, b)
                if w > best:
                    best, hint = w, name
        return hint

    def _solve_t(self, ta, tb, centred):
        arb = self.arb
        zero = arb(0)
        tab = {}
        for mon, (a, m) in ta.items():
            tab[mon] = [a, zero, m]
        for mon, (bb, m) in tb.items():
            tab.setdefault(mon, [zero, zero, m])[1] = bb
        rows = np.array([(float(a.mid()), float(bb.mid()), float(m.mid()), float(m.rad()))
                         for a, bb, m in tab.values()]).T
        ra, rb, rm, rr = rows

        def f(t):   # a float guess of the bound at t (the proof follows in arb)
            v = ra + t * rb
            return float(np.sum(v * rm + np.abs(v) * rr))

        def proved(t):
            T = arb(t)
            acc = arb(0)
            for a, bb, m in tab.values():
                acc = acc + _sup_prod(a + T * bb, m)
            return upper_float(acc) < 0

        hi = 1.0
        for _ in range(2100):
            if f(hi) < 0:
                break
            hi *= 2
        else:
            return math.inf, None
        lo = 0.0
        if f(lo) < 0:
            hi = lo   # the bound is <= 0: no positive objective in the box
        for _ in range(80):
            if hi - lo <= 1e-13 * abs(hi):
                break
            mid = 0.5 * (lo + hi)
            if f(mid) < 0:
                hi = mid
            else:
                lo = mid
        t = hi
        for k in range(8):
            if proved(t):
                break
            t = t + max(abs(t), 1e-300) * 1e-12 * 10 ** k
        else:
            return math.inf, None
        hint, big = None, -1.0
        if centred:  # the variable of the largest first-order term at t
            for mon, (a, bb, m) in tab.items():
                if sum(mon) == 1:
                    v = abs(float(a.mid()) + t * float(bb.mid())) * float(m.rad())
                    if v > big:
                        big, hint = v, self.VARS[mon.index(1)]
        return max(t, 0.0), ("f_dob_hz" if hint == "w_q" else hint)

    def bound(self, b: dict, xs, floor: float = -math.inf, surrogate: bool = True):
        """(upper bound over box b, split hint, points for more candidate frequencies).
        The bound of the frequency whose float Bernstein estimate is lowest, proved by the
        exact Bernstein coefficients (the next-ranked where that fails), then lowered by
        surrogates of two frequencies (``surrogate``; :meth:`_surrogate_est`); every
        frequency's from the natural and centred forms where the Bernstein form proves
        none.  A bound at most ``floor`` (the incumbent) skips the emptiness test."""
        forms = self._forms(b)
        # Delta(0) > 0 and, for the rendered stiffness, N_ref(0) > 0 on the box
        for k in ("-D0", "-N0") if self.objective == "rendered_stiffness" else ("-D0",):
            if not any(self._sup_form(self.signs[k], fm, k) < 0 for fm in forms[::-1]):
                return math.inf, None, []
        xs = [x for x in ["cap"] + list(xs) if self.pair(x) is not None]
        pairs = [self.pair(x) for x in xs]
        bern = forms[-1]
        # float Bernstein coefficients rank the frequencies; the best that the exact
        # coefficients prove is the box's bound
        best, hint = math.inf, None
        ranked = self._ranked(xs, pairs, bern, self._inside(b))
        for i in ranked:
            best = self._bern_t(pairs[i], bern, ("pair", xs[i]))
            if math.isfinite(best):
                hint = self._bern_hint(xs[i], bern, b)
                if surrogate and best > floor:
                    partners = [xs[j] for j in itertools.islice(ranked, PARTNERS)]
                    best = self._surrogates(b, xs[i], partners, bern, best)
                break
        if not math.isfinite(best):
            for pr in pairs:
                t, h = self.bound_pair(pr, forms)
                if t < best:
                    best, hint = t, h
        centre = {**b, **{n: (box_mid(*b[n]),) * 2 for n in self.free}}
        if best <= floor:
            return best, hint, [centre]
        k_ub = min(best, self.box0["K_imp"][1]) if self.objective == "k_imp" else self.box0["K_imp"][1]
        if self.empty(b, forms, k_ub, [x for x in xs if x != "cap"]):
            return 0.0, None, []
        return best, hint, [centre]

    def empty(self, b: dict, forms, k_ub: float, xs) -> bool:
        """True when no K_imp in [K_imp lo, k_ub] is passive anywhere in box b: at some
        frequency P = A + K_imp R_K (affine in K_imp) has a negative upper bound (its exact
        Bernstein coefficients) at both ends of that range (the test of
        synth.certification.infeasibility)."""
        k_lo = self.box0["K_imp"][0]
        if not math.isfinite(k_ub) or k_ub < k_lo:
            return not k_ub >= k_lo
        cache, key = forms[-1][2], ("empty", k_ub, tuple(xs))
        if key not in cache:            # the box's bound() may ask again (sampled problems)
            kq = (exact_q(k_lo), exact_q(k_ub))
            cache[key] = any(all(self._bern_empty(*self._at(x), k, x, forms) for k in kq)
                             for x in list(xs) + self.low_candidates(b, k_ub) if x != math.inf)
        return cache[key]

    def _bern_empty(self, a, r, k, x, forms) -> bool:
        """sup (a + k r) < 0 on the box by the Bernstein form (linear: b_a + k b_r).  The
        float coefficients' test first, and of it first the coefficient at the box's lowest
        corner: there the float Bernstein coefficient is the float of P's exact value
        (row 0 of every Bernstein matrix is (1, 0, ..., 0)), so where that value is not < 0
        the test fails without composing P (the same outcome, sooner)."""
        for fm in forms:
            if fm[0] is _BERN:
                fa0, fr0 = self._low_corner(a, r, x, fm)
                if not fa0 + float(k) * fr0 < 0:
                    continue
                Q = [self._composed(P, fm, (nm, x)) for nm, P in (("A", a), ("R", r))]
                n = tuple(max(int(u), int(v), 0) for u, v in zip(Q[0].degrees(), Q[1].degrees()))
                fa, fr = (self._bern_float(q, n, fm, (nm, x))
                          for q, nm in zip(Q, ("A", "R")))
                if not float(np.max(fa + float(k) * fr)) < 0:
                    continue      # the float coefficients show no proof: skip the exact ones
                ba, br = (self._bern(P, fm, n, (nm, x)) for nm, P in (("A", a), ("R", r)))
                if upper_float(self.arb(np.max(ba + k * br))) < 0:
                    return True
        return False

    def _low_corner(self, a, r, x, form):
        """(float(a), float(r)) at the lowest corner of the Bernstein form's box (the
        constant coefficients of a and r composed onto it), cached in the form."""
        cache = form[2]
        out = cache.get((_LOW, x))
        if out is None:
            lo = cache[_LOW]
            out = cache[(_LOW, x)] = (float(a(*lo)), float(r(*lo)))
        return out

    def low_candidates(self, b: dict, k: float, n: int = 2) -> list[float]:
        """x where (A + k R_K)/D is most negative at the box centre (numeric)."""
        A, RK, D, _ = self._numeric(b)
        x = _SCAN_W ** 2
        with np.errstate(all="ignore"):
            v = (polyval_asc(A, x) + k * polyval_asc(RK, x)) / polyval_asc(D, x)
        v = np.where(np.isfinite(v), v, np.inf)
        order = np.argsort(v)[:n]
        return [float(x[i]) for i in order if v[i] < 0]

    def _numeric(self, b: dict, g: dict | None = None):
        """A, R_K, D and the objective per unit K_imp (floats) at the point ``g`` (default:
        the centre of box b).  Cached by the point (neighbouring boxes share corners)."""
        g = g or {n: box_mid(*b[n]) for n in GAINS}
        key = tuple(repr(v) for v in (g["K_p"], g["K_d"], g["f_dob_hz"], g["B_imp"],
                                      b["q_damping"][0]))   # repr: -0.0 is not 0.0
        out = self._points_cache.get(key)
        if out is None:
            if len(self._points_cache) >= 20000:
                self._points_cache.clear()
            out = self._points_cache[key] = self._numeric_at(g, b["q_damping"][0])
        return out

    def _numeric_at(self, g: dict, q_damping: float):
        """:meth:`_numeric` at the point ``g`` (computed)."""
        f = self.fn(*self.fconsts, g["K_p"], g["K_d"], 2 * math.pi * g["f_dob_hz"],
                    float(q_damping))
        A = [float(_at(f["R_0"], i) + g["B_imp"] * _at(f["R_B"], i) + self.c_f * _at(f["D"], i))
             for i in range(max(len(f["R_0"]), len(f["R_B"]), len(f["D"])))]
        r = (float(f["N_ref"][0]) / float(f["Delta"][0])
             if self.objective == "rendered_stiffness" else 1.0)
        return A, [float(v) for v in f["R_K"]], [float(v) for v in f["D"]], r

    def _points(self, b: dict) -> list[dict]:
        return box_points(b, self.free)

    def binding(self, b: dict, spread: float = 1.02) -> list[float]:
        """x = w^2 where each point of b (centre, corners) has its least ratio r A/(-R_K)
        (the frequency that binds K_imp there; golden section in log w from the scan),
        those within a factor ``spread`` in w merged, at most :data:`MAX_BINDING` (the
        lowest first).  Where the binding frequency moves across the box, no single
        frequency bounds it tightly, a surrogate of two of these does
        (:meth:`_surrogate_est`)."""
        w = _SCAN_W
        found = []
        for g in self._points(b):
            h = _MaxRatio([self._numeric(b, g)])
            with np.errstate(all="ignore"):
                hv = h(w)
            i = int(np.argmin(hv))
            if not math.isfinite(hv[i]) or i == 0 or i == len(w) - 1:
                continue
            found.append(float(_golden(h.at, [(w[i - 1], w[i + 1])], iters=15)[0]))
        out = []
        for v in sorted(found):
            if not out or v > out[-1] * spread:
                out.append(v)
        return [v * v for v in out[:MAX_BINDING]]

    # -- candidate frequencies (numeric; they only tighten the bound) ----------------
    def candidates(self, b: dict, k: int = 3) -> list[float]:
        """x = 0, inf and the k best local minima in w of H(w) = max over the centre and
        the corners of b of r K_imp_max(w), K_imp_max = -A/R_K where R_K < 0 (+inf where
        R_K >= 0 at any of them): an estimate of the bound a frequency proves on the whole
        box (at the centre alone the minimum sits where R_K changes sign, which no box
        around it proves)."""
        h = _MaxRatio([self._numeric(b, g) for g in self._points(b)])
        w = _SCAN_W
        with np.errstate(all="ignore"):
            hv = h(w)
            inner = hv[1:-1]
            idx = (np.flatnonzero(np.isfinite(inner) & (inner <= hv[:-2]) & (inner <= hv[2:]))
                   + 1).tolist()
            hl = hv.tolist()
            idx.sort(key=hl.__getitem__)
            mins = _golden(h.at, [(w[i - 1], w[i + 1]) for i in idx[:k]])
        out = [0.0, math.inf] + [float(v) ** 2 for v in mins]
        if idx:
            out += [float(w[j]) ** 2 for j in _sublevel_ends(hl, idx[0], RISES)]
        return out


def box_points(b: dict, free) -> list[dict]:
    """The centre and the corners of box b in the gains ``free`` (numeric sample points;
    the centre first)."""
    mid = {n: box_mid(*b[n]) for n in GAINS}
    pts = [mid]
    for corner in itertools.product(*[sorted(set(b[n])) for n in free]):
        pt = {**mid, **dict(zip(free, corner))}
        if pt not in pts:
            pts.append(pt)
    return pts


def dyadic(v: float, rnd, bits: int = 24) -> float:
    """v rounded to a ``bits``-bit mantissa with ``rnd`` (math.floor: down, math.ceil: up):
    the Bernstein form's box ends, a box (slightly) containing the box and short rationals
    to compose with."""
    if v == 0 or not math.isfinite(v):
        return v
    m, e = math.frexp(v)
    return math.ldexp(rnd(math.ldexp(m, bits)), e - bits)


#: the Bernstein range form's marker in a form tuple
_BERN = "bernstein"
#: the key of the Bernstein form's lower box ends (exact) in its cache
_LOW = ("low",)


def bernstein(Q, n: tuple):
    """Bernstein coefficients on [0, 1]^d, of degree n (>= Q's degrees), of the polynomial
    Q (fmpq_mpoly), exactly: b_beta = sum_{alpha <= beta} prod_j C(beta_j, alpha_j) /
    C(n_j, alpha_j) a_alpha, a linear map (the Kronecker product of one matrix per
    variable) applied with exact matrix products (flint fmpq_mat): the variables in two
    groups, ``K_1 X K_2^T`` with X the coefficients as a matrix (rows: the first group's
    exponents), or one product per variable where a group's matrix would be large.  The
    polynomial's range on the unit box lies in [min b, max b]."""
    from flint import fmpq, fmpq_mat

    shape = tuple(d + 1 for d in n)
    flat = [fmpq(0)] * math.prod(shape)
    mons = Q.monoms()
    if mons:
        for i, c in zip(_flat_index(mons, shape).tolist(), Q.coeffs()):
            flat[i] = c
    s = min(range(len(n) + 1), key=lambda s: max(math.prod(shape[:s]), math.prod(shape[s:])))
    r1, r2 = math.prod(shape[:s]), math.prod(shape[s:])
    if not any(n) or max(r1, r2) > _KRON_MAX:
        return _bernstein_axes(flat, n)
    R = _kron_bern(n[:s]) * fmpq_mat(r1, r2, flat) * _kron_bern(n[s:]).transpose()
    out = np.empty(len(flat), dtype=object)
    out[:] = R.entries()
    return out.reshape(shape)


#: the largest Kronecker factor (rows) :func:`bernstein` builds (cached, a few per shape)
_KRON_MAX = 128


def _flat_index(mons, shape: tuple) -> np.ndarray:
    """The flat (C-order) indices in an array of ``shape`` of the exponent tuples ``mons``."""
    e = np.fromiter(itertools.chain.from_iterable(mons), dtype=np.int64,
                    count=len(mons) * len(shape)).reshape(len(mons), len(shape))
    return e @ _c_strides(shape)


@functools.lru_cache(maxsize=64)
def _kron_bern(ns: tuple):
    """The Kronecker product of the Bernstein matrices (:func:`_bern_matrix`) of degrees
    ``ns`` (fmpq_mat; 1 x 1 for none): C-order multi-indices, the first variable slowest."""
    from flint import fmpq, fmpq_mat

    mats = [_bern_matrix(nj) for nj in ns]
    idx = list(itertools.product(*[range(nj + 1) for nj in ns]))
    ent = []
    for bi in idx:
        for ai in idx:
            v = fmpq(1)
            for m, b, a in zip(mats, bi, ai):
                v = v * m[b, a]
            ent.append(v)
    return fmpq_mat(len(idx), len(idx), ent)


def _bernstein_axes(flat: list, n: tuple):
    """:func:`bernstein` of the coefficients ``flat`` (C order, shape n + 1) by one exact
    matrix product per variable."""
    from flint import fmpq_mat

    dense = np.empty(len(flat), dtype=object)
    dense[:] = flat
    dense = dense.reshape(tuple(d + 1 for d in n))
    for j, nj in enumerate(n):
        if nj == 0:
            continue
        X = np.moveaxis(dense, j, 0)
        sh = X.shape
        flat = X.reshape(sh[0], -1)
        R = _bern_matrix(nj) * fmpq_mat(sh[0], flat.shape[1], list(flat.ravel()))
        out = np.empty(len(R.entries()), dtype=object)
        out[:] = R.entries()
        dense = np.moveaxis(out.reshape(sh), 0, j)
    return dense


def bernstein_float(Q, n: tuple) -> np.ndarray:
    """:func:`bernstein` in floats (numpy): an estimate, for ranking only.  Each variable's
    product is :func:`_axis_product` (the numbers numpy.tensordot gives)."""
    shape = tuple(d + 1 for d in n)
    dense = np.zeros(shape)
    mons = Q.monoms()
    if mons:
        dense.put(_flat_index(mons, shape), [float(c) for c in Q.coeffs()])
    for j, nj in enumerate(n):
        if nj:
            dense = _axis_product(_bern_matrix_float(nj), dense, j)
    return dense


def _c_strides(shape: tuple) -> np.ndarray:
    """The element strides of a C-ordered array of ``shape`` (flat index = e @ strides)."""
    return np.array([math.prod(shape[j + 1:]) for j in range(len(shape))], dtype=np.int64)


def _axis_product(M: np.ndarray, X: np.ndarray, j: int) -> np.ndarray:
    """``np.moveaxis(np.tensordot(M, X, axes=([1], [j])), 0, j)``: M applied along axis j
    of X, by the np.dot of the same two arrays tensordot passes it (so the same numbers),
    without tensordot's and moveaxis's argument handling."""
    sh = X.shape
    others, back = _axis_perms(X.ndim, j)
    bt = X.transpose([j] + others).reshape(sh[j], math.prod(sh[k] for k in others))
    return np.dot(M, bt).reshape([M.shape[0]] + [sh[k] for k in others]).transpose(back)


@functools.lru_cache(maxsize=None)
def _axis_perms(nd: int, j: int):
    """(the axes other than j, the permutation that moves axis 0 to position j)."""
    others = [k for k in range(nd) if k != j]
    back = list(range(1, nd))
    back.insert(j, 0)
    return others, back


@functools.lru_cache(maxsize=None)
def _bern_matrix_float(n: int) -> np.ndarray:
    return np.array([[math.comb(b, a) / math.comb(n, a) if a <= b else 0.0
                      for a in range(n + 1)] for b in range(n + 1)])


@functools.lru_cache(maxsize=None)
def _bern_matrix(n: int):
    """The (n+1) x (n+1) matrix T[beta, alpha] = C(beta, alpha) / C(n, alpha) (alpha <= beta)
    from power to Bernstein coefficients of degree n on [0, 1]."""
    from flint import fmpq, fmpq_mat

    return fmpq_mat(n + 1, n + 1, [fmpq(math.comb(b, a), math.comb(n, a)) if a <= b else 0
                                   for b in range(n + 1) for a in range(n + 1)])


def _sublevel_ends(hv, i0: int, rises) -> list[int]:
    """For each factor f of ``rises``: the ends of the run of scan points around the best
    minimum ``i0`` where hv <= f hv[i0] (|hv[i0]| for a negative minimum).  The minimum of
    H often sits next to a sign change of R_K at some point of the box, where the range
    forms cannot prove R_K < 0; a frequency a little away from it proves a slightly larger
    bound on the whole box."""
    m = hv[i0]
    out = []
    for f in rises:
        lim = m + (f - 1) * abs(m) if m != 0 else 0.0
        lo = hi = i0
        while lo > 0 and hv[lo - 1] <= lim:
            lo -= 1
        while hi < len(hv) - 1 and hv[hi + 1] <= lim:
            hi += 1
        out += [j for j in (lo, hi) if j != i0 and j not in out]
    return out


def _exact_max_ratio(b1, b2):
    """max over the elements of b1 / (-b2) (arrays of fmpq, b2 < 0), exactly.  The ratios
    in ball arithmetic (arb) first; only those whose ball reaches the largest lower end can
    be the maximum, and only they are divided exactly."""
    from flint import arb

    p, q = b1.ravel().tolist(), b2.ravel().tolist()
    balls = [arb(a) / -arb(b) for a, b in zip(p, q)]
    # lower() and upper() are exact balls; a comparison with a nan one is False (kept)
    top = max(v.lower() for v in balls)
    return max(p[i] / -q[i] for i, v in enumerate(balls) if not v.upper() < top)


def _weighted_l1(P, L) -> float:
    """sum over P's terms of |c_alpha| prod_j L_j^alpha_j in floats (inf on overflow), for
    an fmpq_mpoly P (or a number)."""
    if not hasattr(P, "terms"):
        return abs(float(P))
    total = 0.0
    for mon, c in P.terms():
        try:
            v = abs(float(c))
        except OverflowError:
            return math.inf
        for e, w in zip(mon, L):
            for _ in range(int(e)):
                v *= w
        total += v
    return total


def _floats(a: np.ndarray) -> np.ndarray:
    """An object array of exact numbers as floats (each rounded by ``float``)."""
    return np.array([float(v) for v in a.ravel()], dtype=float).reshape(a.shape)


def ipow(r, e: int):
    """r**e by e - 1 repeated products, e >= 1 (arb's power of a ball that contains 0 is
    indeterminate; for floats, the rounding count the monomial tables' bounds assume)."""
    out = r
    for _ in range(e - 1):
        out = out * r
    return out


def _sup_prod(a, m):
    """An arb ball whose upper end bounds sup a*m over a in the ball a and m in the ball m."""
    return a * m


class _MaxRatio:
    """H(w) = max over ``rows`` ((A, R_K, D, r) of :meth:`_Bounder._numeric`) of -r A/R_K
    at x = w^2 where R_K < 0, +inf where R_K >= 0 (or the ratio is nan).  Called with an
    array of w (floating-point errors ignored: inside ``np.errstate(all="ignore")``), every
    row's A and R_K by one Horner scheme (:func:`_horner_rows`); :meth:`at` gives the same
    numbers for a few w in plain floats (faster there than numpy's per-call overhead)."""

    def __init__(self, rows):
        self.C = _coefficient_rows([A for A, *_ in rows] + [R for _, R, *_ in rows])
        self.m = len(rows)
        self.neg_r = -np.array([[r] for *_, r in rows], dtype=float)
        top = [c[::-1] for c in self.C.tolist()]          # highest coefficient first
        self.rows = list(zip(top[:self.m], top[self.m:], self.neg_r[:, 0].tolist()))

    def __call__(self, w):
        v = _horner_rows(self.C, np.asarray(w, dtype=float) ** 2)
        rk = v[self.m:]
        t = self.neg_r * v[:self.m] / rk
        return np.where((rk < 0) & ~np.isnan(t), t, np.inf).max(axis=0)

    def at(self, ws) -> list:
        """H at each float of ``ws``: the operations of ``__call__`` in the same order on
        Python floats (A only where R_K < 0), so the same numbers."""
        out = []
        for w in ws:
            x = w * w
            best = -math.inf
            for ca, cr, nr in self.rows:
                rk = cr[0] + x * 0
                for c in cr[1:]:
                    rk = rk * x + c
                t = math.inf
                if rk < 0:
                    pa = ca[0] + x * 0
                    for c in ca[1:]:
                        pa = pa * x + c
                    t = nr * pa / rk
                    if t != t:
                        t = math.inf
                if t > best:
                    best = t
            out.append(best)
        return out


def _coefficient_rows(cs) -> np.ndarray:
    """Ascending coefficient lists as the rows of one array (the shorter padded with
    zeros at the top: Horner's scheme gives the same numbers at a finite x)."""
    out = np.zeros((len(cs), max(len(c) for c in cs)))
    for i, c in enumerate(cs):
        out[i, :len(c)] = c
    return out


def _horner_rows(C: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Each row of C (ascending coefficients) at each x: shape (rows, len(x)); the
    operations of :func:`~synth.model.core.polyval_asc` (numpy's polyval), elementwise."""
    acc = C[:, -1:] + x * 0
    for i in range(C.shape[1] - 2, -1, -1):
        acc *= x
        acc += C[:, i:i + 1]
    return acc


def _golden(h, brackets, iters: int = 40) -> list:
    """Minimiser of h on each [a, c] of ``brackets`` (log w), golden section; the searches
    run side by side, h taking a list of w and giving a list (one call a step for all of
    them), each with the points and values it has alone."""
    r = (math.sqrt(5) - 1) / 2
    st = []
    for a, c in brackets:
        la, lc = math.log(a), math.log(c)
        st.append([la, lc, lc - r * (lc - la), la + r * (lc - la)])
    if not st:
        return []
    f = h([math.exp(s[2]) for s in st] + [math.exp(s[3]) for s in st])
    for s, f1, f2 in zip(st, f[:len(st)], f[len(st):]):
        s += [f1, f2]
    for _ in range(iters):
        for s in st:
            la, lc, x1, x2, f1, f2 = s
            if f1 <= f2:
                lc, x2, f2 = x2, x1, f1
                x1 = lc - r * (lc - la)
                s[:] = [la, lc, x1, x2, None, f2]
            else:
                la, x1, f1 = x1, x2, f2
                x2 = la + r * (lc - la)
                s[:] = [la, lc, x1, x2, f1, None]
        f = h([math.exp(s[2] if s[4] is None else s[3]) for s in st])
        for s, v in zip(st, f):
            s[4 if s[4] is None else 5] = v
    return [math.exp(s[2] if s[4] <= s[5] else s[3]) for s in st]


def _stop(U, floor, gap_target, elapsed, time_limit, n_boxes, max_boxes, history):
    """Why the branch-and-bound stops now: ``""`` at the gap target, a reason at the time
    limit, the box budget or a stall (:func:`_stalled`); None to go on."""
    if math.isfinite(U) and (U - floor) <= gap_target * U:
        return ""
    if time_limit is not None and elapsed > time_limit:
        return f"time limit {time_limit:g} s"
    if n_boxes >= max_boxes:
        return f"budget of {max_boxes} boxes spent"
    excess = (U - floor) / U if math.isfinite(U) and U > 0 else math.inf
    if _stalled(history, n_boxes, excess, gap_target, max_boxes):
        return (f"stalled after {n_boxes} boxes: at the last {STALL_BOXES} boxes' rate the "
                f"budget of {max_boxes} would not reach the gap target")
    return None


def _stalled(history: dict, n: int, excess: float, target: float, budget: int) -> bool:
    """The stall rule (STALL_BOXES): record ``excess`` at ``n`` boxes and say whether its
    decrease since ``n - STALL_BOXES`` boxes, kept up for the ``budget - n`` boxes left,
    falls short of ``target``."""
    history.setdefault(n, excess)
    before = [k for k in history if k <= n - STALL_BOXES]
    if not before or not math.isfinite(excess):
        return False
    then = history[max(before)]
    rate = (then - excess) / (n - max(before))
    return excess - rate * (budget - n) > target


def box_mid(lo, hi):
    return math.sqrt(lo * hi) if lo > 0 else 0.5 * (lo + hi)


def _at(c, i):
    return c[i] if i < len(c) else 0


# ---------------------------------------------------------------- branch and bound
class _Joint:
    """The bounds of designs passive at every one of several plants (robust synthesis): a
    box's bound is the least of the plants' bounds, each from its own candidate
    frequencies (valid when the objective is the same function of the gains for every
    plant, or is the least over the plants of theirs)."""

    def __init__(self, bounders: list):
        self.bs = bounders
        self.free, self.box0 = bounders[0].free, bounders[0].box0

    def candidates(self, b: dict) -> list:
        return []                  # each plant's own, inside bound()

    def bound(self, b: dict, xs, floor: float = -math.inf):
        best = (math.inf, None, [])
        for bd in self.bs:
            ub, hint, _ = _bound_box(bd, b, xs, floor)
            if ub < best[0]:
                best = (ub, hint, [])
            if best[0] <= floor:
                break              # below the incumbent already: the box is discarded
        return best


def _bound_box(bd, b: dict, xs, floor: float, surrogate: bool = True):
    """(bound of box b, split hint, the frequencies used): ``bd``'s bound from its
    candidates for b and ``xs``, tried again with the candidates of the points the first
    bound returns where they add frequencies (``surrogate``: :meth:`_Bounder.bound`)."""
    xs = _dedupe(bd.candidates(b) + list(xs))
    kw = {"surrogate": surrogate} if isinstance(bd, _Bounder) else {}
    ub, hint, corners = bd.bound(b, xs, floor, **kw)
    if math.isfinite(ub) and corners:
        more = _dedupe([x for c in corners for x in bd.candidates(c)] + xs)
        if len(more) > len(xs):
            ub2, hint2, _ = bd.bound(b, more, floor, **kw)
            if ub2 < ub:
                ub, hint = ub2, hint2
            xs = more
    return ub, hint, xs


def _bound_both(bd, sampled, b: dict, xs, floor: float):
    """(bound, split hint, frequencies) of box b: the continuous bound (:func:`_bound_box`)
    and, where it is above ``floor``, the smaller of it and ``sampled``'s (a box is
    discarded when either condition proves it at most the incumbent); >= 0."""
    if sampled is None:
        ub, hint, xs = _bound_box(bd, b, xs, floor)
        return max(ub, 0.0), hint, xs
    # the surrogates (costly) only where the continuous condition is the tighter one
    ub, hint, xs = _bound_box(bd, b, xs, floor, surrogate=False)
    if ub > floor:
        ub_s, hint_s = sampled.bound(b, floor)
        if ub_s < ub:
            ub, hint = ub_s, hint_s
        elif isinstance(bd, _Bounder):
            ub2, hint2, _ = bd.bound(b, xs, floor)
            if ub2 < ub:
                ub, hint = ub2, hint2
    return max(ub, 0.0), hint, xs


def optimality_bound(plant: Plant, structure: Structure, box: dict, port: str, margin: float,
                     objective: str, value: float, seeds=(), gap_target: float = 1e-3,
                     time_limit: float | None = 10.0, max_boxes: int = 20000,
                     on_box=None, relaxed_value: float | None = None,
                     plants: tuple = (), sampled=None) -> OptimalityBound:
    """Upper bound on ``objective`` (rendered_stiffness or k_imp) over every design in
    ``box`` passive at ``port`` with ``margin``; ``value`` is the incumbent (a certified
    design's objective), ``seeds`` frequencies x = w^2 to try in every box (e.g. the
    incumbent's worst ones).  ``box`` maps K_p, K_d, f_dob_hz, K_imp, B_imp, q_damping to
    ``(lo, hi)`` in physical units.  Stops when the gap reaches ``gap_target``, after
    ``time_limit`` seconds or ``max_boxes`` boxes, and reports the gap reached.

    ``on_box(box, bound)``, if given, is called for every box kept open (used to seed local
    solves from the best boxes).

    ``relaxed_value``: the objective of a design of the relaxation (P >= 0) above ``value``
    (e.g. the incumbent's gains with the top of their exact continuous K_imp interval, when
    the incumbent meets more than the relaxation).  Boxes are discarded below it and the search stops when U
    is within ``gap_target`` of it: U = max(open bounds, relaxed_value) is still an upper
    bound (a discarded box's designs are below it), the gap is reported against
    ``value``.

    ``plants``: more plants every design must be passive for (robust synthesis); a box's
    bound is then the least over ``plant`` and ``plants`` (:class:`_Joint`).  The caller
    makes sure the objective allows it: the same function of the gains at every plant, or
    the least over the plants (``min_p k(d, p) <= k(d, p_i)`` for each).

    ``sampled``: a second necessary condition (:class:`synth.deploy.sampled_bound.
    SampledBounder`): ``bound(box, floor)`` gives (bound, split hint) of the box's designs
    meeting it, ``condition`` names it.  A box's bound is the smaller of the two."""
    if objective not in ("rendered_stiffness", "k_imp"):
        raise ValueError(f"objective: no upper bound for {objective!r}")
    t0 = time.perf_counter()
    box0 = {n: (float(box[n][0]), float(box[n][1])) for n in
            ("K_p", "K_d", "f_dob_hz", "K_imp", "B_imp", "q_damping")}
    bd = _Bounder(plant, structure, box0, port, margin, objective)
    if plants:
        bd = _Joint([bd] + [_Bounder(p, structure, box0, port, margin, objective)
                            for p in plants])
    seeds = [float(x) for x in seeds]
    floor = value if relaxed_value is None else max(value, float(relaxed_value))
    n_boxes = 0
    heap: list = []
    tick = 0

    def bound_of(b, xs):
        return _bound_both(bd, sampled, b, list(xs) + seeds, floor)

    def push(b, xs):
        nonlocal n_boxes, tick
        n_boxes += 1
        ub, hint, xs = bound_of(b, xs)
        if ub <= floor:
            return
        if on_box is not None:
            on_box(b, ub)
        tick += 1
        keep = [x for x in xs if x in (0.0, math.inf)] + [x for x in xs if x not in (0.0, math.inf)]
        heapq.heappush(heap, (-ub, tick, b, keep[:MAX_FREQS + 2], hint))

    push(box0, [])
    reason = "gap target reached" if floor == value else \
        "the relaxation's gap target reached (the rest is the sampled-data condition)"
    history: dict[int, float] = {}     # boxes -> relative excess (U - floor)/U
    while heap:
        why = _stop(max(-heap[0][0], floor), floor, gap_target, time.perf_counter() - t0,
                    time_limit, n_boxes, max_boxes, history)
        if why is not None:
            reason = why or reason
            break
        _, _, b, xs, hint = heapq.heappop(heap)
        # the gain of the largest mean-value slack, unless another is much wider (a bound
        # loose because two frequencies bind at opposite ends of a gain shows no slack)
        n = max(bd.free, key=lambda k: _rel_width(bd, k, b), default=None)
        if hint in bd.free and _rel_width(bd, hint, b) >= HINT_WIDTH * _rel_width(bd, n, b):
            n = hint
        if n is None:
            # nothing to split: this box is one point of the free gains, its bound stands
            heapq.heappush(heap, (-bound_of(b, xs)[0], tick, b, xs, None))
            reason = "a box of zero width still above the gap target"
            break
        lo, hi = b[n]
        m = box_mid(lo, hi)
        if not lo < m < hi:
            heapq.heappush(heap, (-bound_of(b, xs)[0], tick, b, xs, None))
            reason = f"{n} box too small to split at [{lo!r}, {hi!r}]"
            break
        push({**b, n: (lo, m)}, xs)
        push({**b, n: (m, hi)}, xs)
    U = max(-heap[0][0], floor) if heap else floor
    gap = (U - value) / U if 0 < U < math.inf else (0.0 if U <= 0 else math.inf)
    top = tuple((-e[0], e[2]) for e in heapq.nsmallest(8, heap))
    return OptimalityBound(U, value, gap, n_boxes, time.perf_counter() - t0, reason, top,
                           RELAXATION + ("" if sampled is None else "; " + sampled.condition))


def _rel_width(bd: _Bounder, n, b) -> float:
    lo, hi = b[n]
    LO, HI = bd.box0[n]
    if LO > 0:
        return math.log(hi / lo) / math.log(HI / LO)
    return (hi - lo) / (HI - LO)


def _dedupe(xs):
    out = []
    for x in xs:
        if x not in out:
            out.append(x)
    return out

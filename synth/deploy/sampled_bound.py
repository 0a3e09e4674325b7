"""The sampled-data necessary condition of the optimality bound.

**The condition.**  Synthesis accepts a design of a sampled-data problem only when the
lifted sampled-data certificate (:func:`synth.deploy.sampled_exact.sampled_certificate`)
proves ``Herm M(theta) + shift I >= margin I`` for almost every theta.  The diagonal entry
``H_00(theta)`` of that operator is ``Re Z_s(theta) + shift``, Z_s the fundamental of
tau_s for the load velocity ``w_l = e^{j theta t}`` (:func:`synth.deploy.discrete._z_sampled`;
the aliases of tau_s are orthogonal to a single sinusoid, so its mean power is the
fundamental's), and a Hermitian operator's diagonal entries are at least its infimum
spectrum.  So every accepted design has, for every w below Nyquist (continuity closes
the "almost"),

    Re Z_s(w) + shift - margin >= 0.

**At one frequency.**  ``t = tan(w T/2)`` is taken an exact rational (w = (2/T) atan t).
The Tustin blocks are then the continuous ones at ``s_c = j (2/T) t`` (the PD law with its
derivative roll-off) and ``s_q = j c_q t`` (Q, F = Q P^-1 and C_ff, pre-warped:
``c_q = w_q / tan(w_q T/2)``), with ``w_q = c_q tau``, ``tau = tan(w_q T/2)``: every
block is a ratio of polynomials in (K_p, K_d, c_q, tau, B_imp) with exact rational
coefficients.  c_q and tau are two monotone functions of f_dob, bounded independently on a
box (a relaxation: the curve lies in their box; c_q moves by 3 % over 10-100 Hz at 1 kHz).
Written over one common denominator ``Den`` (the product of the blocks' denominators and
``1 - Q``'s numerator, none of which vanishes on s = j c t, t > 0, q_damping > 0), the
channels (:func:`synth.deploy.discrete.channel_gains`) are polynomials and, with
``kpw`` and ``ka`` of :func:`synth.deploy.discrete.sampled_loop_terms` on them,

    Re Z_s + shift - margin = (A_s + K_imp R_s) / |Dn|^2,     Dn = Den - ka,
    A_s = Re[P_u H0 z^-d kpw_0 conj(Dn)] + (Re P_w,tau + shift - margin) |Dn|^2,
    R_s = Re[P_u H0 z^-d (kpw_1 - kpw_0) conj(Dn)]

(kpw_k: K_imp = k; K_imp enters only the reference channel, so the condition is affine
in it).  The plant numbers (P_w, P_u, the hold and delay, the exact ZOH sampled plant) are
transcendental: they are computed in ``arb`` (the ZOH by arb's matrix exponential) and
carried as balls, so A_s and R_s are :class:`BallPoly`: an exact rational midpoint
polynomial and a coefficientwise radius polynomial.  On a box, the Bernstein
coefficients of the midpoint are exact; the radius adds at most its value at the box's
largest |corner| (its coefficients are >= 0).  So, as in the continuous bound
(:mod:`synth.certification.bound`), ``K_imp <= A_s/(-R_s)`` where R_s < 0, and the box's
objective is at most ``t = max_beta (b1 + e1)/(-(b2 + e2))`` once every ``b2 + e2 < 0``
(P1 = A_s N_ref(0), P2 = R_s Delta(0), e the radius bounds).

**Not modelled.**  The discrete controller is the exact Tustin map of the gains; the float
sections the runtime uses differ from it by rounding (relative 1e-16).
"""
from __future__ import annotations

from dataclasses import replace
import math

import numpy as np

from ..certification.bound import (bernstein, bernstein_float, box_points, dyadic, exact_q,
                                   lower_float, upper_float)
from ..model.blocks import forms_function, poly_add, poly_neg
from ..model.core import Design, Gains, Plant, Structure, c_scale, model_params, structure_blocks
from .discrete import (ROLLOFF_PER_SAMPLE_RATE, TF, Cx, channel_gains, cx_polyval,
                       discretize, plant_input_matrices, plant_response, rolloff,
                       sampled_loop_terms, sampled_plant, sampled_z_spring, zoh_plant)

#: the variables of the sampled-data polynomials (w_q = c_q tau)
VARS = ("K_p", "K_d", "c_q", "tau", "B_imp")
#: bits of the mantissa of t = tan(w T/2) at a candidate frequency (a coarse rational, so
#: boxes share the frequencies' polynomials)
T_BITS = 8
#: points of the numeric scan for candidate frequencies, log-spaced from SCAN_LOW [rad/s]
#: to Nyquist (the condition can bind near DC: DOBt/original's at 1e-3 rad/s and below)
SCAN_POINTS = 280
SCAN_LOW = 1e-3
#: candidate frequencies a box tries (numeric local minima; they decide only how tight
#: the bound is)
MAX_CANDIDATES = 4
#: frequencies whose exact Bernstein coefficients are computed per box, best-ranked first
EXACT_TRIES = 2


def _pair_q(v):
    """(mid, rad) of an arb ball or an exact number, as exact fmpq."""
    from flint import arb, fmpq

    if isinstance(v, fmpq):
        return v, None
    if not isinstance(v, arb):
        return exact_q(v), None
    return _arf_q(v.mid()), _arf_q(v.rad())


def _arf_q(a):
    from flint import fmpq

    m, e = a.mid().man_exp()
    return fmpq(int(m)) * fmpq(2) ** int(e) if e >= 0 else fmpq(int(m), 2 ** int(-e))


class BallPoly:
    """A polynomial with ball coefficients: ``mid`` (exact ``fmpq_mpoly``) and ``rad``
    (``fmpq_mpoly`` with coefficients >= 0, or None for 0): each coefficient lies in
    ``[mid - rad, mid + rad]``.  Ring operations with BallPoly, exact numbers (int, float,
    fmpq) and ``arb`` balls, midpoint-radius: ``(m1, r1)(m2, r2) = (m1 m2, |m1| r2 + r1 |m2|
    + r1 r2)``; division by a number or a ball only."""

    __slots__ = ("mid", "rad")

    def __init__(self, mid, rad=None):
        self.mid, self.rad = mid, rad

    def _abs(self):
        ctx = self.mid.context()
        return ctx.from_dict({m: abs(c) for m, c in self.mid.terms()})

    def __add__(self, o):
        if isinstance(o, BallPoly):
            return BallPoly(self.mid + o.mid, _radd(self.rad, o.rad))
        m, r = _pair_q(o)
        return BallPoly(self.mid + m, _radd(self.rad, None if r is None else self.mid * 0 + r))

    __radd__ = __add__

    def __neg__(self):
        return BallPoly(-self.mid, self.rad)

    def __sub__(self, o):
        return self + (-o)

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        if isinstance(o, BallPoly):
            rad = None
            if o.rad is not None:
                rad = self._abs() * o.rad
            if self.rad is not None:
                rad = _radd(rad, self.rad * o._abs() + (0 if o.rad is None else self.rad * o.rad))
            return BallPoly(self.mid * o.mid, rad)
        m, r = _pair_q(o)
        if m == 0 and r is None:
            return BallPoly(self.mid * 0)
        rad = None if self.rad is None else self.rad * (abs(m) + (r or 0))
        if r is not None and r != 0:
            rad = _radd(rad, self._abs() * r)
        return BallPoly(self.mid * m, rad)

    __rmul__ = __mul__

    def __truediv__(self, o):
        from flint import arb

        if isinstance(o, arb):
            return self * (1 / o)
        return self * (1 / exact_q(o))

    def __pow__(self, e: int):
        out = self
        for _ in range(int(e) - 1):
            out = out * self
        return out

    def upper_at(self, corner) -> object:
        """The radius polynomial at ``corner`` (the box's largest |value| per variable):
        a bound on |P - mid| over the box (exact fmpq, 0 when exact)."""
        return 0 if self.rad is None else self.rad(*corner)


def _radd(a, b):
    if a is None:
        return b
    return a if b is None else a + b


def plant_numbers(plant: Plant, t, sample_rate_hz: float, delay_samples: int) -> dict:
    """The gain-free numbers of the fundamental at ``w = (2/T) atan t`` (t exact), as
    :class:`~synth.deploy.discrete.Cx` of arb balls: ``s = j w``, ``pw_t``, ``pw_m``
    (:func:`~synth.deploy.discrete.plant_response`), ``pu_h0`` (P_u,tau times the hold
    (1 - e^{-sT})/(sT) and the delay e^{-sTd}) and ``a_t``, ``a_m`` (the exact ZOH sampled
    plant times z^-d, :func:`~synth.deploy.discrete.sampled_plant`, the ZOH from arb's
    matrix exponential); T = 1/sample_rate_hz as the float the discretisation uses."""
    from flint import acb, arb, arb_mat

    T = arb(exact_q(1.0 / sample_rate_hz))
    w = 2 / T * arb(t).atan()
    s, pw_t, pw_m, pu_t, _ = plant_response(plant, acb(w))
    A, b = plant_input_matrices(plant, arb)
    M = arb_mat([[A[0][0], A[0][1], b[0]], [A[1][0], A[1][1], b[1]], [0, 0, 0]]) * T
    E = M.exp()
    Phi = [[E[0, 0], E[0, 1]], [E[1, 0], E[1, 1]]]
    z = (s * T).exp()
    a_t, a_m = sampled_plant(Phi, [E[0, 2], E[1, 2]], z, z ** (-int(delay_samples)))
    h0 = (1 - (-s * T).exp()) / (s * T) * (-s * T * int(delay_samples)).exp()
    out = {"w": w}
    for k, v in (("s", s), ("pw_t", pw_t), ("pw_m", pw_m), ("pu_h0", pu_t * h0),
                 ("a_t", a_t), ("a_m", a_m)):
        out[k] = Cx(v.real, v.imag)
    return out


def _scaled_blocks(bl: dict, s_c, s_q, w_d: float):
    """The controller blocks at the Tustin points over one common denominator: (C', C_ff',
    F', Den) with C = C'/Den' etc. such that the channels of
    :func:`~synth.deploy.discrete.channel_gains` with ``one_minus_q = 1`` are the
    channels' numerators over ``Den`` (Cx of polynomials)."""
    c_impl = rolloff(TF(tuple(bl["C"][0]), tuple(bl["C"][1])), w_d)
    parts = {"C": (cx_polyval(c_impl.num, s_c), cx_polyval(c_impl.den, s_c)),
             "C_ff": (cx_polyval(bl["C_ff"][0], s_q), cx_polyval(bl["C_ff"][1], s_q))}
    q_d = q_rest = None
    if bl["Q"] is not None:
        qn, qd = bl["Q"]
        q_d = cx_polyval(qd, s_q)
        q_rest = cx_polyval(poly_add(qd, poly_neg(qn)), s_q)     # 1 - Q = q_rest/q_d
        parts["F"] = (cx_polyval(bl["F"][0], s_q), cx_polyval(bl["F"][1], s_q))
    out = {}
    for k, (num, _) in parts.items():
        acc = num if q_d is None else num * q_d
        for k2, (_, den) in parts.items():
            if k2 != k:
                acc = acc * den
        out[k] = acc
    den = None
    for _, d in parts.values():
        den = d if den is None else den * d
    if q_rest is not None:
        den = den * q_rest
    return out["C"], out["C_ff"], out.get("F"), den


class SampledBounder:
    """The sampled-data bound of one (plant, structure, port, objective) at one rate and
    delay (module docstring); :meth:`bound` is what
    :func:`synth.certification.bound.optimality_bound` asks for each box.

    ``seeds``: frequencies [rad/s] to try in every box (the incumbent's worst)."""

    def __init__(self, plant: Plant, structure: Structure, box0: dict, port: str,
                 margin: float, objective: str, sample_rate_hz: float, delay_samples: int,
                 seeds=()):
        from flint import fmpq_mpoly_ctx

        if objective not in ("rendered_stiffness", "k_imp"):
            raise ValueError(f"objective: no sampled-data bound for {objective!r}")
        self.plant, self.structure, self.box0 = plant, structure, box0
        self.port, self.margin, self.objective = port, margin, objective
        self.fs, self.delay = float(sample_rate_hz), int(delay_samples)
        self.T = 1.0 / self.fs
        self.shift = plant.B_l if port == "load" else 0.0
        self.seeds = [float(w) for w in seeds if 0 < w < math.pi * self.fs]
        self.ctx = fmpq_mpoly_ctx.get(VARS, "lex")
        self.gens = self.ctx.gens()
        Kp, Kd, cq, tau, _ = self.gens
        fn = forms_function(structure.key)
        consts = [exact_q(v) for v in (*model_params(plant), c_scale(plant, structure))]
        f = fn(*consts, Kp, Kd, cq * tau, exact_q(box0["q_damping"][0]))
        one = self.ctx.from_dict({(0,) * len(VARS): 1})
        self.N0, self.D0 = one * f["N_ref"][0], one * f["Delta"][0]
        self.free = [n for n in ("K_p", "K_d", "f_dob_hz", "B_imp") if box0[n][0] < box0[n][1]]
        if structure.architecture == "none":
            self.free = [n for n in self.free if n != "f_dob_hz"]
        self._pairs: dict = {}
        self._box = (None, None)
        self._zoh = zoh_plant(plant, self.fs)
        #: the condition this bounds under (OptimalityBound.relaxation)
        self.condition = (f"and the sampled-data necessary condition at {self.fs:g} Hz, "
                          f"{self.delay} sample(s) delay: Re Z_s(w) + shift >= margin for the "
                          f"fundamental Z_s at finitely many w below Nyquist (the diagonal of "
                          f"the lifted operator), discrete controller the exact Tustin map "
                          f"of the gains")

    # -- one frequency -----------------------------------------------------------------
    def pair(self, t):
        """(P1, P2) as BallPoly at the exact t = tan(w T/2): P1 + t P2 <= 0 on a box bounds
        the objective by t there (module docstring).  Cached."""
        if t not in self._pairs:
            p = self._parts_cached(t)
            A, R = p["A_s"], p["R_s"]
            if self.objective == "rendered_stiffness":
                A, R = A * BallPoly(self.N0), R * BallPoly(self.D0)
            self._pairs[t] = self._reduced(A, R)
        return self._pairs[t]

    def _reduced(self, A, R):
        """(A, R) divided by their common monomial factor in the variables whose box is > 0
        (c_q, tau always; a positive factor keeps the sign of A + t R, and lower degrees
        give tighter ranges).  Midpoint and radius are divided by the same monomial."""
        lo = {"K_p": self.box0["K_p"][0], "K_d": self.box0["K_d"][0], "c_q": 1.0, "tau": 1.0,
              "B_imp": self.box0["B_imp"][0]}
        polys = [p for bp in (A, R) for p in (bp.mid, bp.rad) if p is not None and not p.is_zero()]
        exps = [min(min(int(m[j]) for m in p.monoms()) for p in polys) if lo[n] > 0 else 0
                for j, n in enumerate(VARS)]
        if not polys or not any(exps):
            return A, R
        m = self.ctx.from_dict({tuple(exps): 1})
        div = lambda bp: BallPoly(bp.mid / m, None if bp.rad is None else bp.rad / m)  # noqa: E731
        return div(A), div(R)

    def parts(self, t) -> dict:
        """``A_s``, ``R_s`` and ``Dn2`` = |Dn|^2 (BallPoly) at the exact t = tan(w T/2):
        Re Z_s + shift - margin = (A_s + K_imp R_s)/Dn2 (module docstring)."""
        Kp, Kd, cq, tau, B = (BallPoly(g) for g in self.gens)
        st = self.structure
        zeta = BallPoly(self.gens[0] * 0 + exact_q(self.box0["q_damping"][0]))
        bl = structure_blocks(self.plant, st, Kp, Kd, cq * tau, zeta)
        c2 = exact_q(2.0 / self.T)
        s_c = Cx(0.0, BallPoly(self.gens[0] * 0 + c2 * t))
        s_q = Cx(0.0, cq * t) if st.architecture != "none" else s_c
        w_d = 2.0 * math.pi * ROLLOFF_PER_SAMPLE_RATE * self.fs
        C, C_ff, F, den = _scaled_blocks(bl, s_c, s_q, w_d)
        nb = plant_numbers(self.plant, t, self.fs, self.delay)
        kpw = []
        for k_imp in (0.0, 1.0):
            ch = channel_gains(st.architecture, C, C_ff, None, F, k_imp, B, one_minus_q=Cx(1.0))
            kpw_k, ka = sampled_loop_terms(ch, nb["pw_t"], nb["pw_m"], nb["s"], nb["a_t"], nb["a_m"])
            kpw.append(kpw_k)
        dn = den - ka
        cdn = Cx(dn.re, -dn.im)
        c = nb["pw_t"].re + exact_q(self.shift) - exact_q(self.margin)
        A = (nb["pu_h0"] * kpw[0] * cdn).re + (dn.re * dn.re + dn.im * dn.im) * c
        R = (nb["pu_h0"] * (kpw[1] - kpw[0]) * cdn).re
        return {"A_s": A, "R_s": R, "Dn2": dn.re * dn.re + dn.im * dn.im}

    # -- a box -------------------------------------------------------------------------
    def _ends(self, b: dict):
        """Each variable's range on box b, exact rationals rounded outward to 24-bit
        dyadics: K_p, K_d, B_imp from the box, c_q = w/tan(w T/2) (decreasing in w) and
        tau = tan(w T/2) over w = 2 pi [f lo, f hi] enclosed in arb."""
        from flint import arb

        T = arb(exact_q(self.T))
        fl, fh = b["f_dob_hz"]
        wl, wh = 2 * arb.pi() * arb(exact_q(fl)), 2 * arb.pi() * arb(exact_q(fh))
        tl, th = (wl * T / 2).tan(), (wh * T / 2).tan()
        rng = {"K_p": b["K_p"], "K_d": b["K_d"], "B_imp": b["B_imp"],
               "c_q": (lower_float(wh / th), upper_float(wl / tl)),
               "tau": (lower_float(tl), upper_float(th))}
        return [(exact_q(dyadic(rng[n][0], math.floor)), exact_q(dyadic(rng[n][1], math.ceil)))
                for n in VARS]

    def _forms(self, b: dict):
        key = tuple(sorted(b.items()))
        if self._box[0] != key:
            ends = self._ends(b)
            subs = [g * (h - lo) + lo for g, (lo, h) in zip(self.gens, ends)]
            corner = [max(abs(lo), abs(h)) for lo, h in ends]
            self._box = (key, {"subs": subs, "corner": corner, "ends": ends})
        return self._box[1]

    def signs_ok(self, b: dict) -> bool:
        """Delta(0) > 0 and (rendered stiffness) N_ref(0) > 0 on box b (exact Bernstein)."""
        fm = self._forms(b)
        polys = [self.D0] + ([self.N0] if self.objective == "rendered_stiffness" else [])
        for P in polys:
            Q = P.compose(*fm["subs"])
            bz = bernstein(Q, tuple(max(int(d), 0) for d in Q.degrees()))
            if not all(v > 0 for v in bz.ravel()):
                return False
        return True

    def _composed(self, pr, fm):
        Q = [p.mid.compose(*fm["subs"]) for p in pr]
        n = tuple(max(int(u), int(v), 0) for u, v in zip(Q[0].degrees(), Q[1].degrees()))
        return Q, n

    def bound_at(self, t, b: dict, exact: bool = True):
        """(bound of box b from frequency t, the maximising multi-index, its degrees):
        exact (rounded up) or, with ``exact`` False, a float estimate that only ranks the
        frequencies; inf where R_s < 0 is not proved."""
        fm = self._forms(b)
        pr = self.pair(t)
        Q, n = self._composed(pr, fm)
        e1, e2 = (p.upper_at(fm["corner"]) for p in pr)
        if not exact:
            b1, b2 = (bernstein_float(q, n) for q in Q)
            b1, b2 = b1 + float(e1), b2 + float(e2)
            if not np.all(b2 < 0):
                return math.inf, None, n
            r = b1 / -b2
            return max(float(np.max(r)), 0.0), np.unravel_index(int(np.argmax(r)), r.shape), n
        from flint import arb

        b1, b2 = (bernstein(q, n) for q in Q)
        b1, b2 = b1 + e1, b2 + e2
        if not all(v < 0 for v in b2.ravel()):
            return math.inf, None, n
        r = b1 / (-b2)
        i = max(range(r.size), key=lambda j: r.flat[j])
        return max(upper_float(arb(r.flat[i])), 0.0), np.unravel_index(i, r.shape), n

    def snap(self, w: float):
        """The exact t = tan(w T/2) of a candidate frequency w [rad/s] (below Nyquist),
        rounded to :data:`T_BITS` bits (the frequency moves by < 1 %)."""
        return exact_q(dyadic(math.tan(w * self.T / 2), round, T_BITS))

    def bound(self, b: dict, floor: float = -math.inf, ws=()):
        """(upper bound on the objective over the sampled-data-feasible designs of box b,
        split hint): the smallest proved over the candidate frequencies (:meth:`candidates`,
        ``ws`` and the seeds), inf when none proves one (or the signs of Delta(0),
        N_ref(0) are not proved).  The float estimates rank the frequencies; the exact
        Bernstein coefficients are computed for the best :data:`EXACT_TRIES`."""
        if not self.signs_ok(b):
            return math.inf, None
        ts = []
        for w in list(ws) + self.seeds + self.candidates(b):
            t = self.snap(w)
            if t > 0 and t not in ts:
                ts.append(t)
        est = [(self.bound_at(t, b, exact=False)[0], i) for i, t in enumerate(ts)]
        best, hint = math.inf, None
        for e, i in sorted(est)[:EXACT_TRIES]:
            if not math.isfinite(e):
                break
            ub, beta, n = self.bound_at(ts[i], b)
            if ub < best:
                best, hint = ub, self._hint(beta, n, b)
            if best <= floor:
                break
        if best > floor and self.empty(b, ts):
            return 0.0, None
        return best, hint

    def empty(self, b: dict, ts) -> bool:
        """True when no K_imp of the box's range meets the condition anywhere in box b: at
        some frequency (``ts`` and :meth:`low_frequencies`) A_s + K_imp R_s (affine in
        K_imp) has a negative upper bound on the box at both ends of the K_imp range
        (Bernstein form of the midpoint plus the radius; the float form screens)."""
        ks = [exact_q(v) for v in self.box0["K_imp"]]
        fm = self._forms(b)
        for t in list(ts) + [self.snap(w) for w in self.low_frequencies(b)]:
            p = self._parts_cached(t)
            ok = True
            for k in ks:
                P = p["A_s"] + p["R_s"] * k
                Q = P.mid.compose(*fm["subs"])
                n = tuple(max(int(d), 0) for d in Q.degrees())
                e = P.upper_at(fm["corner"])
                if not float(np.max(bernstein_float(Q, n))) + float(e) < 0 or \
                        not all(v + e < 0 for v in bernstein(Q, n).ravel()):
                    ok = False
                    break
            if ok:
                return True
        return False

    def _parts_cached(self, t):
        if ("parts", t) not in self._pairs:
            self._pairs[("parts", t)] = self.parts(t)
        return self._pairs[("parts", t)]

    def low_frequencies(self, b: dict, n: int = 2) -> list[float]:
        """Frequencies [rad/s] where Re Z_s + shift - margin at the box centre is most
        negative at both ends of the K_imp range (numeric: emptiness candidates)."""
        w = np.geomspace(SCAN_LOW, math.pi * self.fs * (1 - 1e-6), SCAN_POINTS)
        a, r_k = self._numeric(box_points(b, self.free)[0], w)[:2]
        v = np.max([a + k * r_k for k in self.box0["K_imp"]], axis=0)
        order = np.argsort(v)[:n]
        return [float(w[i]) for i in order if v[i] < 0]

    def _hint(self, beta, n, b: dict):
        """The free gain along which the bound's maximising multi-index is interior (the
        relatively widest such; c_q and tau both name f_dob_hz), or None."""
        if beta is None:
            return None
        best, hint = -1.0, None
        for j, name in enumerate(VARS):
            name = "f_dob_hz" if name in ("c_q", "tau") else name
            if name in self.free and 0 < beta[j] < n[j]:
                lo, hi = b[name]
                LO, HI = self.box0[name]
                w = math.log(hi / lo) / math.log(HI / LO) if LO > 0 else (hi - lo) / (HI - LO)
                if w > best:
                    best, hint = w, name
        return hint

    # -- candidate frequencies (numeric; they only tighten the bound) ------------------
    def _points(self, b: dict) -> list[dict]:
        return box_points(b, self.free)

    def estimate(self, g: dict, w) -> np.ndarray:
        """r (Re Z_s + shift - margin) / (-R_s) at the gains ``g`` (K_imp aside) on the
        frequencies w (numeric, :func:`~synth.deploy.discrete.sampled_z_spring`): the
        objective's sampled-data limit at each w (inf where R_s >= 0)."""
        a, r_k, r = self._numeric(g, w)
        with np.errstate(all="ignore"):
            return np.where(r_k < 0, r * a / -r_k, np.inf)

    def _numeric(self, g: dict, w):
        """(Re Z_s + shift - margin at K_imp = 0, its K_imp slope, r) at gains g (floats)."""
        gains = Gains(K_p=g["K_p"], K_d=g["K_d"], f_dob_hz=g["f_dob_hz"], K_imp=0.0,
                      B_imp=g["B_imp"], q_damping=self.box0["q_damping"][0])
        d0 = Design(self.plant, self.structure, gains)
        blocks = discretize(d0, self.fs)          # K_imp only weighs theta_l: the same sections
        z = [sampled_z_spring(d0.with_gains(K_imp=k), w, self.fs, self.delay,
                              blocks=replace(blocks, K_imp=k), zoh=self._zoh).real
             for k in (0.0, 1.0)]
        a = z[0] + self.shift - self.margin
        r_k = z[1] - z[0]
        pt = [exact_q(g[n]) for n in ("K_p", "K_d")]
        cq = 2 * math.pi * g["f_dob_hz"] / math.tan(math.pi * g["f_dob_hz"] * self.T)
        args = pt + [exact_q(cq), exact_q(math.tan(math.pi * g["f_dob_hz"] * self.T)), exact_q(g["B_imp"])]
        r = float(self.N0(*args)) / float(self.D0(*args)) if self.objective == "rendered_stiffness" else 1.0
        return a, r_k, r

    def candidates(self, b: dict) -> list[float]:
        """Frequencies [rad/s]: the best :data:`MAX_CANDIDATES` local minima on a log scan
        up to Nyquist of the largest, over box b's centre and corners, of :meth:`estimate`
        (a frequency that bounds the whole box), and the centre's own minimum."""
        w = np.geomspace(SCAN_LOW, math.pi * self.fs * (1 - 1e-6), SCAN_POINTS)
        rows = [self.estimate(g, w) for g in self._points(b)]
        hv = np.max(rows, axis=0)
        out = [float(w[int(np.argmin(rows[0]))])]
        idx = [i for i in range(len(w)) if np.isfinite(hv[i])
               and (i == 0 or hv[i] <= hv[i - 1]) and (i == len(w) - 1 or hv[i] <= hv[i + 1])]
        idx.sort(key=lambda i: hv[i])
        out += [float(w[i]) for i in idx[:MAX_CANDIDATES]]
        return out

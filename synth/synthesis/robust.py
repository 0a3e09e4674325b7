"""Robust synthesis: the stiffest gains passive for every plant of a set (scenario NLP).

Method (``docs/robust.md``, "Robust synthesis"): the scenarios start as the vertices of
the box of the parameters that enter ``Z_s`` (``B_l`` at its lower end; ``J_l`` does not
enter) and the nominal plant; one CasADi/IPOPT NLP over the spec's free gains (scaled as in
:class:`synth.synthesis.synthesize.Scaling`) maximises the objective under the real-part
constraints of every scenario on a frequency grid refined where a scenario is violated;
the robust certificate (:func:`synth.certification.robust.robust_certify`) is run on the
result; a plant it proves not passive becomes a new scenario, a result only "not proven"
has its ``K_imp`` backed off, until the certificate proves it or the rounds run out.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
import itertools
import math
import time

import numpy as np

from ..certification.certify import certify
from ..certification.interval import kimp_interval
from ..certification.robust import FORM_PARAMS, RobustCertificate, robust_certify
from ..model.core import Design, Gains, Plant, PortModel, Structure, polyval_asc
from ..spec.problem import FREE_PARAMS, MODEL_OF, PlantSet, ProblemSpec, set_coordinates
from ..status import SynthesisStatus
from ..certification.robust_bound import worst_rendered_stiffness
from .workers import in_workers
from .synthesize import (DISCRETE_ROOM, Problem, Scaling, discrete_grid, discrete_kimp_hi,
                         discrete_violations, finite_or_none, gain_box, nlpsol)

#: relative slack of the NLP's real-part constraints (of the reference damping): a design
#: exactly at the margin (a tangency) cannot be proven by interval bounds
SLACK = 2e-3
#: K_imp factor of one back-off step when the certificate says "not proven"
BACKOFF = 0.97
MAX_BACKOFFS = 12
GRID_CAPACITY = 160
#: multi-starts at most (each a solve over every scenario)
MAX_STARTS = 4
_DENSE_W = np.concatenate([[0.0], np.geomspace(1e-3, 1e7, 2000)])


@dataclass(frozen=True)
class RobustResult:
    """Robust synthesis of one structure over a plant set."""

    structure: Structure
    status: SynthesisStatus            # certified | failed (never certified without proof)
    design: Design | None              # the nominal plant with the robust gains
    rendered_stiffness: float          # nominal plant [N/m]
    worst_rendered_stiffness: float    # smallest over the scenarios [N/m]
    certificate: RobustCertificate | None
    scenarios: list = field(default_factory=list)   # plants (dicts) the NLP saw
    rounds: int = 0
    backoffs: int = 0
    seconds: float = 0.0
    objective: str = "worst_case"
    message: str = ""
    #: the proven least rendered stiffness over the whole set (synth.certification.
    #: robust_bound.worst_rendered_stiffness); None before the bound is computed
    worst: object = None
    #: the optimality bound of the robust objective (synth.certification.bound.
    #: OptimalityBound at the plant p* of docs/robust.md, "Optimality bound")
    bound: object = None
    bound_plant: dict = field(default_factory=dict)

    @property
    def value(self) -> float:
        """The robust objective of the result: the proven least rendered stiffness over
        the set (worst_case), or the nominal plant's (nominal)."""
        if self.objective == "worst_case":
            return self.worst.lower if self.worst is not None else math.nan
        return self.rendered_stiffness

    @property
    def upper_bound(self) -> float:
        return self.bound.upper if self.bound is not None else math.nan

    @property
    def gap(self) -> float:
        u = self.upper_bound
        return (u - self.value) / u if math.isfinite(u) and u > 0 else math.nan

    @property
    def ok(self) -> bool:
        return self.status == SynthesisStatus.CERTIFIED

    def to_dict(self) -> dict:
        g = self.design.gains if self.design else None
        return {"architecture": self.structure.architecture,
                "feedforward": self.structure.feedforward, "status": self.status.value,
                "gains": None if g is None else {"K_p": g.K_p, "K_d": g.K_d,
                                                 "f_dob_hz": g.f_dob_hz, "K_imp": g.K_imp,
                                                 "B_imp": g.B_imp, "q_damping": g.q_damping},
                "rendered_stiffness": self.rendered_stiffness,
                "worst_rendered_stiffness": self.worst_rendered_stiffness,
                "certificate": None if self.certificate is None else self.certificate.to_dict(),
                "scenarios": len(self.scenarios), "rounds": self.rounds,
                "backoffs": self.backoffs, "seconds": self.seconds,
                "objective": self.objective, "message": self.message,
                "worst_rendered_stiffness_proven": (None if self.worst is None
                                                    else self.worst.lower),
                "upper_bound": finite_or_none(self.upper_bound),
                "gap": finite_or_none(self.gap), "bound_plant": dict(self.bound_plant),
                "optimality_bound": None if self.bound is None else {
                    "upper": finite_or_none(self.bound.upper), "boxes": self.bound.boxes,
                    "seconds": self.bound.seconds, "reason": self.bound.reason}}


def initial_scenarios(pset: PlantSet, port: str) -> list[Plant]:
    """The nominal plant and every vertex of the box of the parameters entering Z_s, each
    with ``B_l`` at its lower end (the worst case, docs/robust.md) for the load port."""
    names = [n for n in FORM_PARAMS if pset.box[n][0] < pset.box[n][1]]
    b_l = pset.box["B_l"][0] if port == "load" else pset.nominal.B_l
    out = [replace(pset.nominal, B_l=b_l)]
    for v in itertools.product(*[pset.box[n] for n in names]):
        out.append(replace(pset.nominal, B_l=b_l, **dict(zip(names, v))))
    return out


class _ScenarioNLP:
    """One NLP over the free gains for a list of scenario plants."""

    def __init__(self, spec: ProblemSpec, structure: Structure, port: str, objective: str):
        c = spec.controller
        self.spec, self.structure, self.port, self.objective = spec, structure, port, objective
        free = [n for n in FREE_PARAMS if not c.bound(n).fixed]
        if structure.architecture == "none" and "f_dob_hz" in free:
            free.remove("f_dob_hz")
        self.fixed = {n: c.bound(n).lo for n in FREE_PARAMS if n not in free}
        self.fixed["q_damping"] = c.q_damping
        self.nominal = spec.plant_model
        self.scaling = Scaling.build(free, {n: (c.bound(n).lo, c.bound(n).hi) for n in free},
                                     self.nominal)
        self.margin = spec.safety.margin
        self.b_ref = self.nominal.B_l
        self.options = dict(spec.solver.options)
        ex = spec.export
        #: the sampled-data condition (single sinusoids) at every scenario and delay of the
        #: range, when the spec enforces it at a rate: (rate, delays), its grid [rad/s]
        self.discrete = None
        if ex.sampled and ex.enforce_discrete:
            lo, hi = ex.delay_range or (ex.delay_samples, ex.delay_samples)
            self.discrete = (ex.sample_rate_hz, tuple(range(lo, hi + 1)))
        self.discrete_omega = discrete_grid(ex.sample_rate_hz) if self.discrete else ()
        self.sampled: list[Problem] = []

    def params(self, z) -> dict:
        vals = dict(self.fixed)
        vals.update(zip(self.scaling.names, self.scaling.to_physical(z)))
        return vals

    def design(self, vals: dict, plant: Plant | None = None) -> Design:
        return Design(plant or self.nominal, self.structure,
                      Gains(K_p=float(vals["K_p"]), K_d=float(vals["K_d"]),
                            f_dob_hz=float(vals["f_dob_hz"]), K_imp=float(vals["K_imp"]),
                            B_imp=float(vals["B_imp"]), q_damping=float(vals["q_damping"])))

    def shift(self, plant: Plant) -> float:
        return plant.B_l if self.port == "load" else 0.0

    def build(self, scenarios: list[Plant]):
        import casadi as ca

        nz = len(self.scaling.names)
        z = ca.SX.sym("z", nz)
        t = ca.SX.sym("t")
        xp = ca.SX.sym("x", GRID_CAPACITY)
        g, ratios = [], []
        for p in scenarios:
            # each scenario's real part through synthesis' own Problem (same forms, scaling)
            prob = Problem(p, self.structure, self.fixed, self.scaling, self.port,
                           self.objective, self.margin, self.spec.solver.name, self.options)
            v, f, R, D = prob.real_part_forms(z)
            g.append((polyval_asc(R, xp) / polyval_asc(D, xp) + self.shift(p) - self.margin
                      - SLACK * self.b_ref) / self.b_ref)
            ratios.append(f["N_ref"][0] / f["Delta"][0])
        g_d, p_d = self._sampled_constraints(scenarios, z, v)
        g += g_d
        K = self.nominal.K
        rendered = [v["K_imp"] * r / K for r in ratios]
        if self.objective == "worst_case":
            g += [t - r for r in rendered]   # t <= every scenario's rendered stiffness / K
            J = -t
        else:
            J = -rendered[0]                 # scenario 0 is the nominal plant
        nlp = {"x": ca.vertcat(z, t), "p": ca.vertcat(xp, *p_d), "f": J, "g": ca.vertcat(*g)}
        opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                "ipopt.tol": 1e-8, "ipopt.constr_viol_tol": 1e-9, "ipopt.max_iter": 400,
                "ipopt.mu_strategy": "adaptive",
                # the Lagrangian's Hessian sums every scenario's grid constraints: a
                # quasi-Newton one is far cheaper per iteration for these few variables
                "ipopt.hessian_approximation": "exact"}
        opts.update(self.options)
        self.n_scen, self.scenarios = len(scenarios), list(scenarios)
        self.n_obj = len(rendered) if self.objective == "worst_case" else 0
        self.solver = nlpsol("robust_stiffness", self.spec.solver.name, nlp, opts)

    def _sampled_constraints(self, scenarios: list[Plant], z, v) -> tuple[list, list]:
        """(constraints, parameters) of the sampled-data condition at every scenario and
        delay: one synthesis :class:`Problem` each (its mapped CasADi function of the gains
        and a frequency's numbers, :meth:`Problem.sampled_constraints`), the scenario's
        plant in the loop and the deployed controller: built from the scenario's controller
        model ``Jh_m, Bh_m, Kh, Nh`` (the nominal plant's unless the set makes the model an
        interval).  Margin as the continuous
        constraints (with the slack)."""
        import casadi as ca

        self.sampled = []
        if self.discrete is None:
            return [], []
        fs, delays = self.discrete
        cap = len(self.discrete_omega) + DISCRETE_ROOM
        g, params = [], []
        for p in scenarios:
            for d in delays:
                prob = Problem(p, self.structure, self.fixed, self.scaling, self.port,
                               self.objective, self.margin + SLACK * self.b_ref,
                               self.spec.solver.name, self.options,
                               controller_plant=replace(self.nominal, **{
                                   n: getattr(p, n) for n in MODEL_OF.values()}))
                prob.discrete, prob.discrete_omega, prob.discrete_capacity = \
                    (fs, d), self.discrete_omega, cap
                g_d, dp = prob.sampled_constraints(z, v)
                g.append(g_d)
                params.append(ca.vec(dp))
                self.sampled.append(prob)
        return g, params

    def sampled_violations(self, design: Design, slack: bool = True) -> list[float]:
        """Frequencies where the design breaks the sampled-data condition (dense grid below
        Nyquist) at some scenario and delay: the NLP's constraint (``slack``) or the
        spec's margin."""
        out = set()
        for prob in self.sampled:
            prob = prob if slack else replace(prob, margin=self.margin)
            out.update(discrete_violations(prob, replace(design, plant=prob.plant)))
        return sorted(out)

    def add_sampled_omega(self, omega: list[float]) -> bool:
        """Add grid frequencies of the sampled-data constraints (new parameter columns, or a
        rebuild past the capacity); False when there are none to add."""
        new = [w for w in omega if w not in self.discrete_omega]
        if not new:
            return False
        self.discrete_omega = tuple(self.discrete_omega) + tuple(new)
        if len(self.discrete_omega) > self.sampled[0].discrete_capacity:
            self.build(self.scenarios)
        for prob in self.sampled:
            prob.discrete_omega = self.discrete_omega
        return True

    def solve(self, z0, x_grid):
        zl, zu = self.scaling.z_bounds()
        cap = GRID_CAPACITY
        x = np.zeros(cap)
        n = min(len(x_grid), cap)
        x[:n] = x_grid[:n]
        lbg_one = np.full(cap, -np.inf)
        lbg_one[:n] = 0.0
        parts = [prob.sampled_parameters() for prob in self.sampled]
        x = np.concatenate([x] + [pv for pv, _ in parts])
        lbg = np.concatenate([np.tile(lbg_one, self.n_scen)] + [lb for _, lb in parts]
                             + [np.zeros(self.n_obj)])
        ubg = np.full(len(lbg), np.inf)
        x0 = np.concatenate([z0, [0.0]])
        r = self.solver(x0=x0, p=x, lbx=np.concatenate([zl, [-1e3]]),
                        ubx=np.concatenate([zu, [1e3]]), lbg=lbg, ubg=ubg)
        zs = np.clip(np.array(r["x"]).ravel()[:-1], zl, zu)
        return zs, self.solver.stats().get("success", False)


def _violated_w(nlp: _ScenarioNLP, design: Design, scenarios: list[Plant]) -> list[float]:
    """Dense-grid frequencies where some scenario violates the NLP's constraint."""
    out = set()
    for p in scenarios:
        d = replace(design, plant=p)
        with np.errstate(all="ignore"):
            re = PortModel.from_design(d).re_z_spring(_DENSE_W) + nlp.shift(p) - nlp.margin
        bad = np.nonzero(~(re >= -1e-9 * nlp.b_ref))[0]
        if bad.size:
            i = int(bad[np.argmin(re[bad])]) if np.isfinite(re[bad]).any() else int(bad[0])
            w0 = _DENSE_W[i]
            out.update([0.0] if w0 == 0 else [w0 * f for f in (0.95, 1.0, 1.05)])
    return sorted(out)


def _push_kimp(nlp: _ScenarioNLP, design: Design, scenarios: list[Plant]) -> Design:
    """The NLP's other gains with the largest K_imp passive at every scenario: the smallest
    upper end of the exact passive K_imp intervals (synth.certification.interval), less the
    NLP's slack (K_imp up to the tangency would not be provable by interval bounds)."""
    if "K_imp" not in nlp.scaling.names:
        return design
    his, los = [], []
    for p in scenarios:
        iv = kimp_interval(replace(design, plant=p), nlp.port, nlp.margin)
        if not iv.feasible:
            return design
        his.append(iv.hi)
        los.append(iv.lo)
    i = nlp.scaling.names.index("K_imp")
    k = min(min(his) * (1 - SLACK), nlp.scaling.hi[i])
    for prob in nlp.sampled:  # the sampled-data limit (single sinusoids; margin with slack)
        k = min(k, discrete_kimp_hi(prob, replace(design, plant=prob.plant)))
    if k < max(max(los), nlp.scaling.lo[i]):  # no common K_imp (a scenario needs more)
        return design
    return design.with_gains(K_imp=k)


def _rendered(design: Design, plants: list[Plant]) -> tuple[float, float]:
    """(nominal, worst over ``plants``) rendered stiffness [N/m] of the gains."""
    vals = [PortModel.from_design(replace(design, plant=p)).rendered_stiffness for p in plants]
    return vals[0], min(vals)


def robust_synthesize_structure(spec: ProblemSpec, structure: Structure,
                                port: str | None = None, objective: str | None = None,
                                time_limit: float | None = None) -> RobustResult:
    """Robust synthesis of one structure over ``spec.plant_set`` (module docstring)."""
    t0 = time.perf_counter()
    port = port or spec.safety.port
    objective = objective or spec.robust.objective
    pset = spec.plant_set
    nlp = _ScenarioNLP(spec, structure, port, objective)
    scenarios = initial_scenarios(pset, port)
    g = spec.solver.grid
    x_grid = list(np.concatenate([[0.0], np.geomspace(g.omega_min, g.omega_max, g.points)]) ** 2)
    zl, zu = nlp.scaling.z_bounds()
    starts = [0.5 * (zl + zu)]
    rng = np.random.default_rng(spec.solver.seed)
    starts += [zl + rng.random(len(zl)) * (zu - zl) for _ in range(min(spec.solver.starts, MAX_STARTS) - 1)]
    k_i = nlp.scaling.names.index("K_imp") if "K_imp" in nlp.scaling.names else None
    for s in starts:  # start K_imp low: a feasible region is near K_imp = 0
        if k_i is not None:
            s[k_i] = zl[k_i] + 0.05 * (zu[k_i] - zl[k_i])
    cert, rounds, backoffs, best = None, 0, 0, None
    msg = ""

    def result(status, design, message):
        rs = _rendered(design, scenarios) if design is not None else (math.nan, math.nan)
        nom = replace(design, plant=spec.plant_model) if design is not None else None
        return RobustResult(structure, status, nom, rs[0], rs[1], cert,
                            [set_coordinates(p) for p in scenarios], rounds, backoffs,
                            time.perf_counter() - t0, objective, message)

    for rounds in range(1, spec.robust.max_rounds + 1):
        nlp.build(scenarios)
        best = None
        for z0 in starts:
            z = np.array(z0, dtype=float)
            for _ in range(6):  # grid refinement: add violated frequencies, re-solve
                z, _ok = nlp.solve(z, np.array(x_grid))
                d = nlp.design(nlp.params(z))
                extra = [w * w for w in _violated_w(nlp, d, scenarios)]
                new = [x for x in extra if x not in x_grid]
                fits = bool(new) and len(x_grid) + len(new) <= GRID_CAPACITY
                # the sampled-data constraints' new frequencies (at a rate)
                more = bool(nlp.sampled) and nlp.add_sampled_omega(nlp.sampled_violations(d))
                if not fits and not more:
                    break
                if fits:
                    x_grid = sorted(set(x_grid) | set(new))
            if _violated_w(nlp, d, scenarios) or nlp.sampled_violations(d, slack=False):
                continue
            score = _rendered(d, scenarios)[1 if objective == "worst_case" else 0]
            if best is None or score > best[0]:
                best = (score, d)
            if time_limit is not None and time.perf_counter() - t0 > time_limit:
                break
        if best is None:
            msg = "no start gave gains that satisfy every scenario on the grid"
            break
        design = _push_kimp(nlp, best[1], scenarios)
        if not all(certify(replace(design, plant=p), port, spec.safety.margin).passive
                   for p in scenarios) or nlp.sampled_violations(design, slack=False):
            # the push (or the NLP) left a scenario not passive
            design = best[1]
        for backoffs in range(MAX_BACKOFFS + 1):
            cert = robust_certify(design, pset, port, spec.safety.margin,
                                  time_limit=spec.robust.time_limit_s)
            if cert.verdict != "not proven":
                break
            design = design.with_gains(K_imp=design.gains.K_imp * BACKOFF)
        if cert.passive:
            # the reported certificate: proven again with a tightened lower bound
            final = robust_certify(design, pset, port, spec.safety.margin,
                                   time_limit=spec.robust.time_limit_s, tighten=2)
            cert = final if final.passive else cert
            done = (f"certified over the set after {rounds} round(s), {len(scenarios)} "
                    f"scenarios, {backoffs} K_imp back-off(s)")
            if nlp.discrete is None:
                return result(SynthesisStatus.CERTIFIED, design, done)
            design, cert, note = _sampled_over_set(nlp, design, cert)
            ok = cert.passive and cert.sampled_proof is not None and cert.sampled_proof.passive
            return result(SynthesisStatus.CERTIFIED if ok else SynthesisStatus.FAILED, design,
                          f"{done} in continuous time; {note}")
        if cert.verdict == "not passive" and cert.worst_plant:
            wp = replace(pset.nominal, **{k: v for k, v in cert.worst_plant.items()})
            if wp in scenarios:
                msg = "the certificate's worst plant is already a scenario"
                break
            scenarios.append(wp)
            # warm start from the last gains (K_imp backed off so the new scenario holds)
            z = nlp.scaling.to_scaled([getattr(design.gains, n) for n in nlp.scaling.names])
            if k_i is not None:
                z[k_i] = zl[k_i] + 0.5 * (z[k_i] - zl[k_i])
            starts = [np.clip(z, zl, zu)]
            if time_limit is not None and time.perf_counter() - t0 > time_limit:
                msg = f"time limit {time_limit:g} s"
                break
            continue
        msg = f"robust certificate {cert.verdict}: {cert.reason}"
        break
    return result(SynthesisStatus.FAILED, None, msg or f"not certified in {rounds} rounds")


#: K_imp back-offs at plants that the sampled-data proof over the set proves not passive
SAMPLED_BACKOFFS = 4


def _sampled_over_set(nlp: _ScenarioNLP, design: Design, cert: RobustCertificate):
    """At a rate: the sampled-data loop of the deployed design over the set
    (:func:`synth.deploy.robust_sampled.with_sampled_proof`, every delay of the range).  A
    plant it proves not passive gets K_imp backed off until the exact per-plant certificate
    proves it (:func:`lifted_backoff`: the lifted operator can be below the NLP's single
    sinusoids, near theta = 0), the continuous certificate over the set is proven again,
    and the proof over the set re-run.  ``(design, certificate, note)``; the certificate
    carries ``sampled_proof``."""
    from ..deploy.robust_sampled import with_sampled_proof

    spec, pset = nlp.spec, nlp.spec.plant_set
    fs = nlp.discrete[0]
    backed = []
    for _ in range(SAMPLED_BACKOFFS + 1):
        c = with_sampled_proof(cert, design, spec)
        sp = c.sampled_proof
        if sp is None or sp.verdict != "not passive" or len(backed) == SAMPLED_BACKOFFS:
            break
        plant = pset.plant(**sp.worst_plant)
        k = lifted_backoff(design, plant, fs, sp.worst_delay, nlp.port, sp.required_margin,
                           SLACK * nlp.b_ref)
        if k is None:
            break
        design = design.with_gains(K_imp=k)
        backed.append(f"{k:.6g}")
        cert = robust_certify(design, pset, nlp.port, spec.safety.margin,
                              time_limit=spec.robust.time_limit_s, tighten=2)
        if not cert.passive:
            c = with_sampled_proof(cert, design, spec)
            break
    note = c.sampled or ""
    if backed:
        note += (f" (K_imp backed off to {', '.join(backed)} at plants the proof over the "
                 "set found not passive)")
    return design, c, note


def lifted_backoff(design: Design, plant: Plant, fs: float, delay: int, port: str,
                   required: float, above: float = 0.0) -> float | None:
    """The largest K_imp below the design's (within 1e-4) at which the exact per-plant
    sampled-data certificate of the deployed controller proves ``plant`` passive: the numeric
    lifted margin (:func:`synth.deploy.robust_sampled.point_certificate` without the proof)
    bracketed by steps down and narrowed by :func:`synth.synthesis.synthesize.last_at_least`
    to ``above`` over ``required`` (the NLP's slack), then proved.  None when no K_imp down
    to 0.36 of the design's is proved."""
    from ..deploy.robust_sampled import point_certificate
    from .synthesize import last_at_least

    k0, target = design.gains.K_imp, required + above

    def margin(k):
        _, m, _, why = point_certificate(design.with_gains(K_imp=k), plant, fs, delay, port,
                                         required, prove=False)
        return -math.inf if "unstable" in why else m

    hi, lo = k0, None
    for i in range(7):
        k = k0 * (1 - 0.01 * 2 ** i)
        if margin(k) >= target:
            lo = k
            break
        hi = k
    if lo is None:
        return None
    k = last_at_least(margin, lo, hi, target, rtol=1e-4)
    for _ in range(3):
        if point_certificate(design.with_gains(K_imp=k), plant, fs, delay, port,
                             required)[0] == "passive":
            return k
        k *= 1 - 1e-3
    return None


#: the robust optimality bound's budget: boxes (each costs one bound per scenario plant;
#: 20 boxes took 3.7-8.1 CPU s on problems/robust_example.yaml), and a wall-clock cap [s]
#: that does not bind on a quiet machine (so the same spec gives the same gap)
ROBUST_BOUND_BOXES = 20
ROBUST_BOUND_TIME = 120.0


def with_robust_bound(spec: ProblemSpec, r: RobustResult, port: str | None = None,
                      time_limit: float | None = ROBUST_BOUND_TIME,
                      max_boxes: int = ROBUST_BOUND_BOXES) -> RobustResult:
    """``r`` with its proven least rendered stiffness over the set and the optimality bound
    of the robust objective (docs/robust.md, "Optimality bound"): the upper bound over the
    designs passive at one plant p* of the set and at every scenario plant of the NLP,
    which bounds every design passive over the whole set (p*: where the incumbent's
    stiffness is least for ``worst_case``, the nominal plant for ``nominal``; B_l at its
    lower end at the load port; the scenarios only where the objective allows it)."""
    from ..certification.bound import optimality_bound

    if not r.ok:
        return r
    port = port or spec.safety.port
    pset = spec.plant_set
    worst = worst_rendered_stiffness(r.design, pset)
    at = worst.plant if r.objective == "worst_case" else {}
    p_star = pset.plant(**at)
    if port == "load":
        p_star = replace(p_star, B_l=pset.box["B_l"][0])
    value = PortModel.from_design(replace(r.design, plant=p_star)).rendered_stiffness
    box = gain_box(_ScenarioNLP(spec, r.structure, port, r.objective))
    # every scenario too, where the stiffness is the same function of the gains at every
    # plant (proved exactly: worst.plant is empty) or the objective is the worst case
    joint = () if (worst.plant and r.objective != "worst_case") else tuple(
        p for p in (replace(pset.nominal, **sc) for sc in r.scenarios) if p != p_star)
    b = optimality_bound(p_star, r.structure, box, port, spec.safety.margin,
                         "rendered_stiffness", value, time_limit=time_limit,
                         max_boxes=max_boxes, plants=joint)
    return replace(r, worst=worst, bound=b, bound_plant=set_coordinates(p_star),
                   seconds=r.seconds + b.seconds)


def _robust_task(args) -> RobustResult:
    """One distinct structure's robust synthesis and bound: the unit of work of a worker."""
    spec, s, port, objective, bound_boxes = args
    r = robust_synthesize_structure(spec, s, port, objective)
    return with_robust_bound(spec, r, port, max_boxes=bound_boxes) if bound_boxes else r


def robust_synthesize(spec: ProblemSpec, port: str | None = None,
                      objective: str | None = None, *,
                      bound_boxes: int = ROBUST_BOUND_BOXES, jobs: int = 1) -> list[RobustResult]:
    """:func:`robust_synthesize_structure` for every distinct structure of the spec, each
    certified result with its optimality bound (:func:`with_robust_bound`; ``bound_boxes``
    0: none); ``jobs`` > 1: the structures in that many worker processes
    (:func:`synth.synthesis.workers.in_workers`, the same results)."""
    first = {}
    for s in spec.controller.structures():
        first.setdefault(s.key, s)
    return list(in_workers(_robust_task, [(spec, s, port, objective, bound_boxes)
                                          for s in first.values()], jobs))

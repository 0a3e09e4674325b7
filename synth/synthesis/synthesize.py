"""Max-stiffness synthesis: frequency-gridded CasADi NLP, refined until the exact
certificate holds, with deterministic multi-start.

Problem (the paper's eqs. 3-6), for each structure of the spec::

    max   J(theta)                       J = K_imp r(theta)   (rendered_stiffness)
                                         J = K_imp            (k_imp)
    s.t.  Re Z_s(j w_k) + shift >= margin    for every grid frequency w_k (and w = 0)
          theta in the box of the spec

with r = N_ref(0)/Delta(0) the rendered stiffness per unit K_imp and shift = B_l at the
load port (Re{J_l s + B_l + Z_s} = Re Z_s + B_l), 0 at the spring port.  Re Z_s is the
exact real-part polynomial ratio of :mod:`synth.model.generated` (pole at s = 0
deflated), so the grid includes w = 0 exactly.

Decision variables are scaled to O(1): a parameter whose box spans a decade or more
with lo > 0 is log-scaled, value = lo (hi/lo)^z, z in [0, 1]; K_imp = K z and
B_imp = B_l z (linear, in units of the plant's own stiffness and damping); the map
is inverted exactly for warm starts (:class:`Scaling`).

Search and refinement: every start of a small deterministic set (box centre plus a
seeded Latin hypercube over the gains other than K_imp; K_imp of each start is the
grid estimate of its feasible maximum) is solved on the initial grid.  The two best
distinct solutions are then refined: the port condition is evaluated on a dense
log grid (3000 points, 1e-5..1e7 rad/s, plus w = 0); the violating frequencies and
their neighbourhood are appended to the NLP grid and the NLP is re-solved with an
restart from the previous solution, up to ``solver.max_rounds`` rounds or until the
K_imp back-off still needed is below 1e-4 (relative).  Finally K_imp is set to the
exact upper end of the feasible K_imp interval for the solution's other gains
(:func:`synth.certification.interval.kimp_interval`, exact rational arithmetic); the exact
certificate (:func:`synth.certification.certify.certify`) is run on that design, and whether K_imp
moved up ("polished"), down ("backed off") or stayed ("converged") is reported.
Nothing uncertified is ever returned as certified.

When no start certifies, the search goes on from the boxes of the optimality bound's
branch-and-bound (:func:`_seed_from_bound`) before anything is called infeasible; every
certified optimum is then checked for an improving coordinate direction and continued
along it (:func:`first_order_check`), and gets its optimality certificate, a rigorous
upper bound on the objective over the whole box (:func:`with_bound`,
:mod:`synth.certification.bound`).

Closed-loop stability (Delta Hurwitz) is not a constraint of the NLP: it does not
depend on K_imp or B_imp, and the exact interval and certificate reject unstable
designs, so an unstable NLP solution is simply not certified.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
import functools
import itertools
import math
import time
from typing import Callable, Optional

import casadi as ca
import numpy as np

from ..certification.certify import Certificate, certify
from ..errors import SpecError
from ..certification.interval import kimp_interval
from ..certification.infeasibility import InfeasibilityProof, prove_infeasible
from ..model.core import (Design, Gains, Plant, PortModel, Structure, coefficient_forms,
                          horner)
from ..spec.problem import FREE_PARAMS, SOLVER_FIXED_OPTIONS, ProblemSpec
from . import interrupts, present
from .workers import in_workers
from ..status import SolverStatus, SynthesisStatus, from_ipopt
from ..units import units_of

STATUSES = tuple(SynthesisStatus)


# --------------------------------------------------------------------------- scaling
@dataclass(frozen=True)
class Scaling:
    """Invertible map between scaled NLP variables z and physical parameters."""

    names: tuple[str, ...]
    kinds: tuple[str, ...]     # 'log' | 'lin'
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    unit: tuple[float, ...]    # for 'lin': value = unit * z

    @classmethod
    def build(cls, names, bounds: dict, plant: Plant) -> "Scaling":
        kinds, lo, hi, unit = [], [], [], []
        for n in names:
            b_lo, b_hi = bounds[n]
            if b_lo > 0 and b_hi / b_lo >= 10.0:
                kinds.append("log"); unit.append(1.0)
            else:
                kinds.append("lin")
                unit.append({"K_imp": plant.K, "B_imp": plant.B_l}.get(n, max(abs(b_hi), 1e-300)))
            lo.append(b_lo); hi.append(b_hi)
        return cls(tuple(names), tuple(kinds), tuple(lo), tuple(hi), tuple(unit))

    def z_bounds(self):
        zl, zu = [], []
        for k, lo, hi, u in zip(self.kinds, self.lo, self.hi, self.unit):
            if k == "log":
                zl.append(0.0); zu.append(1.0)
            else:
                zl.append(lo / u); zu.append(hi / u)
        return np.array(zl), np.array(zu)

    def to_physical(self, z):
        """z -> parameter values (works on floats and CasADi symbols)."""
        out = []
        for i, (k, lo, hi, u) in enumerate(zip(self.kinds, self.lo, self.hi, self.unit)):
            if k == "log":
                out.append(lo * (hi / lo) ** z[i] if not isinstance(z[i], (float, np.floating))
                           else lo * (hi / lo) ** float(z[i]))
            else:
                out.append(u * z[i])
        return out

    def scale_one(self, i: int, v: float) -> float:
        """The scaled value of parameter ``i`` at ``v`` (inverse of to_physical, one entry)."""
        k, lo, hi, u = self.kinds[i], self.lo[i], self.hi[i], self.unit[i]
        return math.log(v / lo) / math.log(hi / lo) if k == "log" else v / u

    def to_scaled(self, values) -> np.ndarray:
        return np.array([self.scale_one(i, v) for i, v in enumerate(values)], dtype=float)


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class StructureResult:
    structure: Structure
    status: SynthesisStatus          # certified | infeasible | failed
    design: Optional[Design]
    rendered_stiffness: float        # [N/m]
    certificate: Optional[Certificate]
    seconds: float
    port: str
    objective: str
    starts: int = 0
    starts_agreed: int = 0
    points_added: int = 0           # grid points added by refinement
    kimp_adjustment: str = ""        # converged | polished | backed off
    message: str = ""
    best_margin: float = math.nan    # for infeasible structures [N s/m]
    best_margin_omega: float = math.nan
    objective_value: float = math.nan  # the Z-region [rad/s] for objective z_region
    infeasibility: Optional[InfeasibilityProof] = None  # for infeasible structures
    #: how the sampled-data condition entered the synthesis ("" when it was not enforced);
    #: the certificate itself stays the plain continuous one, as the gain file records it
    sampled_data: str = ""
    #: the exact sampled-data certificate of the port at the spec's rate and delay
    #: (synth.deploy.sampled_exact.SampledCertificate, proved), when enforced
    sampled: Optional[object] = None
    #: IPOPT's return status of the last solve (the winner's refinement), as IPOPT says it
    solver_status: str = ""
    #: delay and rate margins of the winner (synth.deploy.sampled_exact.DelayRateMargins,
    #: every value proved) when asked for (``synthesize(..., margins=True)``)
    margins: Optional[object] = None
    #: the optimality certificate (synth.certification.bound.OptimalityBound): a rigorous
    #: upper bound on the objective over the whole gain box; None when not computed
    #: (objective z_region, fixed K_imp, no certified design, or bound=False)
    bound: Optional[object] = None
    #: the first-order check of the returned point (:func:`first_order_check`): "" when not
    #: run, else what it found (no improving direction, or the continuation it made)
    first_order: str = ""

    @property
    def upper_bound(self) -> float:
        """Rigorous upper bound U on the objective (rendered stiffness [N/m] or K_imp) over
        every passive design in the gain box; nan when not computed."""
        return self.bound.upper if self.bound is not None else math.nan

    @property
    def gap(self) -> float:
        """(U - value) / U, the relative optimality gap proved; nan when not computed."""
        return self.bound.gap if self.bound is not None else math.nan

    __repr__, _repr_html_ = present.structure_repr, present.structure_html

    @property
    def rendered_ratio(self) -> float:
        return self.rendered_stiffness / self.design.plant.K if self.design else math.nan

    @property
    def solver(self) -> SolverStatus | None:
        """:attr:`solver_status` translated (:func:`synth.status.from_ipopt`); None when no
        solve ran (fixed K_imp, or the setup failed)."""
        return from_ipopt(self.solver_status) if self.solver_status else None

    @property
    def k_imp_ratio(self) -> float:
        return self.design.gains.K_imp / self.design.plant.K if self.design else math.nan

    def to_dict(self) -> dict:
        g = self.design.gains if self.design else None
        gains = None
        if g is not None:
            gains = {"K_p": g.K_p, "K_d": g.K_d,
                     "f_dob_hz": g.f_dob_hz if self.structure.architecture != "none" else None,
                     "B_imp": g.B_imp, "K_imp": g.K_imp}
        cert = None
        if self.certificate is not None:
            c = self.certificate.to_dict()
            cert = {k: c[k] for k in ("passive", "margin", "worst_omega", "method")}
        return {
            "architecture": self.structure.architecture,
            "feedforward": self.structure.feedforward,
            "status": str(self.status),
            "solver_status": self.solver_status or None,
            "solver": None if self.solver is None else str(self.solver),
            "gains": gains,
            "rendered_stiffness": self.rendered_stiffness if self.design else None,
            "rendered_ratio": self.rendered_ratio if self.design else None,
            "k_imp_ratio": self.k_imp_ratio if self.design else None,
            "certificate": cert,
            "seconds": self.seconds,
            "starts": self.starts,
            "starts_agreed": self.starts_agreed,
            "points_added": self.points_added,
            "kimp_adjustment": self.kimp_adjustment,
            "sampled_data": self.sampled_data or None,
            "sampled": None if self.sampled is None else self.sampled.to_dict(),
            "margins": None if self.margins is None else self.margins.to_dict(),
            "message": self.message,
            "best_margin": None if math.isnan(self.best_margin) else self.best_margin,
            "objective_value": None if math.isnan(self.objective_value) else self.objective_value,
            "infeasibility_proof": self.infeasibility.to_dict() if self.infeasibility else None,
            "upper_bound": finite_or_none(self.upper_bound),
            "gap": finite_or_none(self.gap),
            "optimality_bound": None if self.bound is None else self.bound.to_dict(),
            "first_order": self.first_order or None,
        }


def finite_or_none(v: float):
    return v if math.isfinite(v) else None


@dataclass(frozen=True)
class SynthesisResult:
    spec_name: str
    port: str
    objective: str
    results: tuple[StructureResult, ...]

    __repr__, _repr_html_ = present.synthesis_repr, present.synthesis_html

    @property
    def ok(self) -> bool:
        """Every structure certified or proven infeasible (exit code 0)."""
        return all(r.status == "certified" or (r.status == "infeasible" and r.infeasibility
                                               is not None and r.infeasibility.proven)
                   for r in self.results)

    def ranked(self) -> list[StructureResult]:
        """Certified structures, best objective first."""
        cert = [r for r in self.results if r.status == "certified"]
        key = {"rendered_stiffness": lambda r: r.rendered_stiffness,
               "k_imp": lambda r: r.design.gains.K_imp,
               "z_region": lambda r: r.objective_value}[self.objective]
        return sorted(cert, key=key, reverse=True)

    def to_dict(self) -> dict:
        return {"spec": self.spec_name, "port": self.port, "objective": self.objective,
                "results": [r.to_dict() for r in self.results]}


# --------------------------------------------------------------------------- NLP
def nlpsol(name: str, plugin: str, nlp: dict, options: dict):
    """``casadi.nlpsol`` with synth's fixed safety options applied last
    (:data:`synth.spec.problem.SOLVER_FIXED_OPTIONS`: no ``ipopt.opt`` is read from the working
    directory).  ``plugin`` must be one the spec schema allows (only ``ipopt``)."""
    if plugin not in ("ipopt",):
        raise SpecError(f"solver.name: {plugin!r} is not allowed; allowed: ipopt")
    return ca.nlpsol(name, plugin, nlp, {**options, **SOLVER_FIXED_OPTIONS})


@dataclass
class Problem:
    """One structure's NLP: plant, fixed gains, scaling, port, objective and the CasADi
    solver built for them (shared by :func:`synthesize_structure` and the baseline)."""

    plant: Plant
    structure: Structure
    fixed: dict
    scaling: Scaling
    port: str
    objective: str
    margin: float
    solver_name: str
    solver_options: dict
    discrete: tuple | None = None          # (sample_rate_hz, delay_samples) when enforced
    discrete_omega: tuple = ()             # grid of the sampled-data constraints [rad/s]
    discrete_rebuilds: int = 0             # rounds that added sampled-data grid frequencies
    discrete_capacity: int = 0             # parameter columns of the sampled-data constraints
    #: (grid, parameter values, lbg) of the sampled-data constraints for that grid
    _sampled: tuple = field(default=((), None, None), repr=False)
    #: IPOPT's return status of each solve, in order (the last: the winner's refinement)
    solver_statuses: list = field(default_factory=list)
    #: the plant the controller's blocks are built from (its nominal model, K, N and gain
    #: scale) in the sampled-data constraints, when it is not ``plant`` (robust synthesis:
    #: the deployed controller in the loop of a scenario plant); None: ``plant``
    controller_plant: Plant | None = None

    def real_part_forms(self, z):
        """(parameters, forms, R, D) of the scaled point ``z`` (CasADi symbols): the forms of
        :func:`synth.model.core.coefficient_forms`, and Re Z_s = R(x)/D(x) in x = w^2 with
        R = R_0 + B_imp R_B + K_imp R_K."""
        v = self.params([z[i] for i in range(z.shape[0])])
        forms = coefficient_forms(self.plant, self.structure, v["K_p"], v["K_d"],
                                  2 * math.pi * v["f_dob_hz"], v["q_damping"])
        R = [a + v["B_imp"] * b + v["K_imp"] * c
             for a, b, c in _zip_pad(forms["R_0"], forms["R_B"], forms["R_K"])]
        return v, forms, R, list(forms["D"])

    def params(self, z) -> dict:
        vals = dict(self.fixed)
        vals.update(zip(self.scaling.names, self.scaling.to_physical(z)))
        return vals

    def design(self, vals: dict) -> Design:
        return Design(self.plant, self.structure,
                      Gains(K_p=float(vals["K_p"]), K_d=float(vals["K_d"]),
                            f_dob_hz=float(vals["f_dob_hz"]), K_imp=float(vals["K_imp"]),
                            B_imp=float(vals["B_imp"]), q_damping=float(vals["q_damping"])))

    @property
    def shift(self) -> float:
        return self.plant.B_l if self.port == "load" else 0.0

    @property
    def b_ref(self) -> float:
        return self.plant.B_l

    def build(self, capacity: int):
        """One nlpsol per structure: the grid x_k = w_k^2 is a parameter vector of length
        ``capacity``; unused slots get lbg = -inf (inactive)."""
        nz = len(self.scaling.names)
        z = ca.SX.sym("z", nz)
        xp = ca.SX.sym("x", capacity)
        v, forms, R, D = self.real_part_forms(z)
        g = (horner(R, xp) / horner(D, xp) + self.shift - self.margin) / self.b_ref
        p = xp
        if self.discrete is not None and self.discrete_omega:
            g_d, dp = self.sampled_constraints(z, v)
            g, p = ca.vertcat(g, g_d), ca.vertcat(xp, ca.vec(dp))
        ratio = forms["N_ref"][0] / forms["Delta"][0]
        if self.objective == "rendered_stiffness":
            J = -v["K_imp"] * ratio / self.plant.K
        else:
            J = -v["K_imp"] / self.plant.K
        nlp = {"x": z, "p": p, "f": J, "g": g}
        opts = {"print_time": False}
        if self.solver_name == "ipopt":
            opts.update({"ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-8,
                         "ipopt.constr_viol_tol": 1e-9, "ipopt.max_iter": 300,
                         "ipopt.mu_strategy": "adaptive"})
        opts.update(self.solver_options)
        self._solver = nlpsol("max_stiffness", self.solver_name, nlp, opts)
        self._capacity = capacity
        return self._solver

    def sampled_constraints(self, z, v):
        """The sampled-data constraints (one per grid frequency, :func:`synth.deploy.discrete.
        sampled_re_z_spring_rows`) as one CasADi function of the gains and a frequency's
        numbers, mapped over ``discrete_capacity`` parameter columns: built once, so a new
        grid frequency is new parameter values, not a rebuild."""
        from ..deploy.discrete import SAMPLED_ROW, sampled_re_z_spring_rows

        fs, _ = self.discrete
        self.discrete_capacity = max(self.discrete_capacity, len(self.discrete_omega))
        d = ca.SX.sym("d", SAMPLED_ROW)
        re = sampled_re_z_spring_rows(self.controller_plant or self.plant, self.structure,
                                      v["K_p"], v["K_d"],
                                      v["f_dob_hz"], v["K_imp"], v["B_imp"], v["q_damping"],
                                      [[d[i] for i in range(SAMPLED_ROW)]], fs)[0]
        one = ca.Function("sampled_re", [z, d], [(re + self.shift - self.margin) / self.b_ref])
        dp = ca.SX.sym("dp", SAMPLED_ROW, self.discrete_capacity)
        return one.map(self.discrete_capacity)(z, dp).T, dp

    def sampled_parameters(self):
        """(parameter values, lbg) of the sampled-data constraints: the numbers of each grid
        frequency, and the unused columns filled with the first frequency's (inactive)."""
        from ..deploy.discrete import sampled_constraint_data

        fs, delay = self.discrete
        key = (tuple(self.discrete_omega), self.discrete_capacity)
        if self._sampled[0] != key:
            rows = sampled_constraint_data(self.plant, np.array(key[0]), fs, delay)
            pad = self.discrete_capacity - len(rows)
            self._sampled = (key, np.vstack([rows, np.repeat(rows[:1], pad, axis=0)]).ravel(),
                             np.concatenate([np.zeros(len(rows)), np.full(pad, -np.inf)]))
        return self._sampled[1], self._sampled[2]

    def solve(self, z0, x_grid, zl, zu):
        """Solve on the grid ``x_grid`` from ``z0`` (a re-solve starts from the previous
        solution; a second, warm-start-configured nlpsol cost more to build than the few
        extra interior-point iterations it saves)."""
        if len(x_grid) > self._capacity:
            self.build(2 * len(x_grid))
        cap = self._capacity
        x = np.zeros(cap)
        lbg = np.full(cap, -np.inf)
        n = len(x_grid)
        x[:n] = x_grid
        lbg[:n] = 0.0
        if self.discrete is not None and self.discrete_omega:
            if len(self.discrete_omega) > self.discrete_capacity:
                self.discrete_capacity = 2 * len(self.discrete_omega)
                self.build(cap)
            pd, lbd = self.sampled_parameters()
            x, lbg = np.concatenate([x, pd]), np.concatenate([lbg, lbd])
        args = dict(x0=z0, p=x, lbx=zl, ubx=zu, lbg=lbg, ubg=np.inf)
        solver = self._solver
        sol = solver(**args)
        interrupts.raise_if_interrupted()  # CasADi turns SIGINT inside IPOPT into a solver status
        st = solver.stats()
        zs = np.clip(np.array(sol["x"]).ravel(), zl, zu)
        self.solver_statuses.append(str(st.get("return_status", "")))
        return float(sol["f"]), zs, st.get("return_status", ""), bool(st.get("success", False))


def _zip_pad(*lists):
    n = max(len(v) for v in lists)
    return zip(*[list(v) + [0] * (n - len(v)) for v in lists])


def _starts(scaling: Scaling, n: int, seed: int) -> list[np.ndarray]:
    """Deterministic starts over the non-K_imp variables: box centre, then a seeded
    Latin hypercube.  (K_imp of each start is set feasible from the exact interval.)"""
    zl, zu = scaling.z_bounds()
    rng = np.random.default_rng(seed)
    d = len(zl)
    pts = [0.5 * (zl + zu)]
    m = max(n - 1, 0)
    if m:
        u = (rng.permuted(np.tile(np.arange(m), (d, 1)), axis=1).T + rng.random((m, d))) / m
        pts += list(zl + u * (zu - zl))
    return pts[:n]


def _grid(spec: ProblemSpec) -> np.ndarray:
    """Initial NLP grid in x = w^2: w = 0 exactly, then log-spaced w."""
    g = spec.solver.grid
    w = np.geomspace(g.omega_min, g.omega_max, g.points)
    return np.concatenate([[0.0], w]) ** 2


# dense grid for the numeric checks between NLP rounds (the exact test comes last)
_DENSE_W = np.concatenate([[0.0], np.geomspace(1e-5, 1e7, 3000)])


def _re_dense(prob: Problem, design: Design):
    """(A, R_K) on the dense grid: Re Z_s + shift - margin = A + K_imp R_K (per unit D)."""
    f = coefficient_forms(prob.plant, prob.structure, design.gains.K_p, design.gains.K_d,
                          design.gains.w_q, design.gains.q_damping)
    x = _DENSE_W ** 2
    D = horner(list(f["D"]), x)
    A = (horner(list(f["R_0"]), x) + design.gains.B_imp * horner(list(f["R_B"]), x)) / D
    A = A + prob.shift - prob.margin
    RK = horner(list(f["R_K"]), x) / D
    return A, RK


def numeric_kimp_hi(prob: Problem, design: Design) -> float:
    """Grid estimate of the largest feasible K_imp for the design's other gains (or nan)."""
    A, RK = _re_dense(prob, design)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = -A / RK
    neg, pos = RK < 0, RK > 0
    hi = np.min(h[neg]) if neg.any() else math.inf
    lo = max(np.max(h[pos]) if pos.any() else -math.inf, 0.0)
    if np.any((RK == 0) & (A < 0)) or lo > hi:
        return math.nan
    return float(hi)


def _violations(prob: Problem, design: Design, tol: float) -> list[float]:
    """Grid frequencies (with neighbours) where the NLP solution violates the port
    condition by more than ``tol`` [N s/m] on the dense grid; empty if none."""
    A, RK = _re_dense(prob, design)
    re = A + design.gains.K_imp * RK
    if re.min() >= -tol:
        return []
    idx = np.where(re < -tol)[0]
    # local minima inside the violating set, plus its two ends
    mins = [i for i in idx if (i == 0 or re[i] <= re[i - 1]) and (i == len(re) - 1 or re[i] <= re[i + 1])]
    out = []
    for i in sorted(set(mins) | {idx[0], idx[-1]}):
        w0 = _DENSE_W[i]
        out += [0.0] if w0 == 0 else [w0 * f for f in (0.9, 0.97, 1.0, 1.03, 1.1)]
    return out


#: default budget of the optimality bound's branch-and-bound per structure: boxes (the
#: limit that binds on a normal machine, so the same spec gives the same bound and gap on
#: every run; most structures stop earlier, at GAP_TARGET: the continuous paper spec's
#: hardest, dobm/proposed, at 133 boxes, 2.0 s; the main job's dobt/proposed at 313,
#: about 40 s, docs/synthesis.md), and a wall-clock cap [s] besides
BOUND_BOXES = 400
BOUND_TIME = 60.0
#: the gap at which the branch-and-bound stops
GAP_TARGET = 1e-3


def synthesize_structure(spec: ProblemSpec, structure: Structure, port: str, objective: str,
                         time_limit: float | None = None, *,
                         bound_time: float | None = BOUND_TIME,
                         bound_boxes: int = BOUND_BOXES) -> StructureResult:
    """Solve, refine and certify one structure (see the module docstring); with
    ``bound_time`` (seconds, None or 0: no bound) and ``bound_boxes`` the certified optimum
    gets its optimality certificate (:func:`with_bound`); when its gap is above
    :data:`SEED_GAP`, the centres of the bound's boxes are tried too
    (:func:`seed_from_boxes`)."""
    r = _synthesize_structure(spec, structure, port, objective, time_limit)
    if r.status == "certified" and objective in ("rendered_stiffness", "k_imp"):
        r = first_order_check(spec, r)
        if bound_time and bound_boxes:
            kept: list = []
            r = with_bound(spec, r, bound_time, max_boxes=bound_boxes,
                           on_box=lambda b, ub: kept.append((ub, b)))
            if r.bound is not None and r.gap > SEED_GAP:
                r = seed_from_boxes(spec, r, kept, bound_boxes)
    return r


#: first-order check: probe step (fraction of each scaled gain's range) and the relative
#: rise of the objective that counts as an improving direction
PROBE_STEP = 1e-3
PROBE_RISE = 1e-6


def first_order_check(spec: ProblemSpec, r: StructureResult) -> StructureResult:
    """Check that no feasible coordinate direction of the free gains (other than K_imp,
    which the exact polish puts at its largest passive value) raises the objective: probe
    each gain up and down by ``PROBE_STEP`` of its scaled range, inside the box, with
    K_imp at the dense-grid estimate of its passive maximum.  Where one rises by more than
    ``PROBE_RISE`` (e.g. K_d at its lower bound while a larger K_d is better), continue
    along it (steps doubled while the objective rises, coordinate by coordinate) and
    return the continued point, polished and certified exactly, when it is better.
    Where the sampled-data condition is enforced, the probes take K_imp at the smaller of
    that estimate and the sampled-data limit of :func:`discrete_kimp_hi` (single sinusoids,
    dense grid), and the continued point gets the exact sampled-data back-off and proof
    (:func:`exact_backoff`) before it may replace the result."""
    prob = _problem(spec, r.structure, r.port, r.objective, None)
    names = [n for n in prob.scaling.names if n != "K_imp"]
    if not names:
        return replace(r, first_order="no free gain besides K_imp")
    zl, zu = prob.scaling.z_bounds()
    idx = [prob.scaling.names.index(n) for n in names]
    g = r.design.gains
    cur = {"K_p": g.K_p, "K_d": g.K_d, "f_dob_hz": g.f_dob_hz, "B_imp": g.B_imp, "K_imp": g.K_imp}
    z = np.clip(prob.scaling.to_scaled([cur[n] for n in prob.scaling.names]), zl, zu)
    k_hi = spec.controller.K_imp.hi

    def value(zz):
        d = prob.design(prob.params(list(zz)))
        k = numeric_kimp_hi(prob, d)
        if not math.isfinite(k) and not (k == math.inf):
            return -math.inf
        k = min(k, k_hi)
        if prob.discrete is not None:
            k = min(k, discrete_kimp_hi(prob, d))
        if prob.objective == "k_imp":
            return k
        return k * abs(PortModel.from_design(d.with_gains(K_imp=1.0)).rendered_ratio_per_kimp)

    base = value(z)
    z_best, v_best, moves = z.copy(), base, []
    for _ in range(20):
        improved = False
        for j, n in zip(idx, names):
            h0 = PROBE_STEP * (zu[j] - zl[j])
            for sgn in (1.0, -1.0):
                h, zt, vt = h0, None, v_best
                while True:
                    cand = z_best.copy()
                    cand[j] = min(max(cand[j] + sgn * h, zl[j]), zu[j])
                    if cand[j] == z_best[j] if zt is None else cand[j] == zt[j]:
                        break
                    v = value(cand)
                    if v > vt * (1 + PROBE_RISE):
                        zt, vt = cand, v
                        h *= 2
                    else:
                        break
                if zt is not None:
                    moves.append(n)
                    z_best, v_best, improved = zt, vt, True
        if not improved:
            break
    if not moves:
        return replace(r, first_order=f"no improving coordinate direction (probe "
                                      f"{PROBE_STEP:g} of each scaled range, rise > {PROBE_RISE:g})")
    note = f"improving direction(s) {', '.join(sorted(set(moves)))} found"
    return _continued(prob, spec, r, z_best, note)


def _continued(prob: Problem, spec: ProblemSpec, r: StructureResult, z, note: str):
    """``r`` replaced by the polished, exactly certified point ``z`` of the first-order
    continuation when its objective is higher (sampled-data problems: after the exact
    sampled-data back-off and proof), else ``r`` with the note."""
    pol = polish(prob, spec, z)
    got = _certified_exactly(prob, spec, *pol[1:], []) if pol is not None else None
    if got is not None:
        design, cert, exact, adj = got
        obj, old = _objective(prob, design), objective_of(r)
        if obj > old:
            out = replace(r, design=design, certificate=cert,
                          rendered_stiffness=PortModel.from_design(design).rendered_stiffness,
                          kimp_adjustment=adj,
                          first_order=f"{note}; continued: objective x{obj / old:.6f}, "
                                      "certified" + (" and proved at the sample rate"
                                                     if exact is not None else ""))
            return out if exact is None else replace(out, sampled=exact)
    return replace(r, first_order=note + "; the continued point did not certify higher: kept")


def objective_of(r: StructureResult) -> float:
    """The objective value of a certified result (rendered stiffness or K_imp)."""
    return r.rendered_stiffness if r.objective == "rendered_stiffness" else r.design.gains.K_imp


def with_bound(spec: ProblemSpec, r: StructureResult, time_limit: float | None,
               gap_target: float = GAP_TARGET, max_boxes: int = BOUND_BOXES,
               on_box=None) -> StructureResult:
    """``r`` with its optimality certificate: a rigorous upper bound on the objective over
    the spec's whole gain box (:func:`synth.certification.bound.optimality_bound`), the
    branch-and-bound stopped at ``gap_target``, after ``max_boxes`` boxes or after
    ``time_limit`` seconds, whichever comes first.

    U bounds the continuous-time relaxation (``bound.RELAXATION``).  Where the sampled-data
    condition is enforced, the bound adds its necessary condition at the fundamental
    (:class:`synth.deploy.sampled_bound.SampledBounder`, seeded with the exact
    certificate's worst frequency) and discards boxes against the sampled incumbent; it
    keeps the continuous condition because :func:`_certify_best` accepts a design there
    only when the continuous certificate passes too, so a result without a passing
    continuous certificate gets no bound.  ``on_box(box, bound)`` is called for every box
    the branch-and-bound keeps open (:func:`seed_from_boxes`)."""
    from ..certification.bound import SAMPLED_NOTE, optimality_bound

    prob = _problem(spec, r.structure, r.port, r.objective, None)
    if prob.discrete is not None and (r.certificate is None or not r.certificate.passive):
        return r   # not in the relaxation's set: U would bound nothing about it
    w = r.certificate.worst_omega if r.certificate is not None else math.nan
    seeds = [w * w] if w is not None and math.isfinite(w) else []
    sampled = None
    if prob.discrete is not None:
        from ..deploy.sampled_bound import SampledBounder

        fs, delay = prob.discrete
        ws = [c.worst_omega for c in (r.sampled,) if c is not None and math.isfinite(c.worst_omega)]
        sampled = SampledBounder(prob.plant, prob.structure, gain_box(prob), prob.port,
                                 spec.safety.margin, r.objective, fs, delay, seeds=ws)
    b = optimality_bound(prob.plant, prob.structure, gain_box(prob), prob.port, spec.safety.margin,
                         r.objective, objective_of(r), seeds=seeds, gap_target=gap_target,
                         time_limit=time_limit, max_boxes=max_boxes, sampled=sampled,
                         on_box=on_box)
    if prob.discrete is not None:
        b = replace(b, relaxation=b.relaxation + SAMPLED_NOTE)
    return replace(r, bound=b, seconds=r.seconds + b.seconds)


def _synthesize_structure(spec: ProblemSpec, structure: Structure, port: str, objective: str,
                          time_limit: float | None = None) -> StructureResult:
    t0 = time.perf_counter()
    prob = _problem(spec, structure, port, objective, time_limit)
    scaling = prob.scaling
    if "K_imp" not in scaling.names:
        return _fixed_kimp(prob, spec, t0)
    if objective == "z_region":
        return _z_region_search(prob, spec, t0)
    k_index = scaling.names.index("K_imp")
    zl, zu = scaling.z_bounds()
    x_grid = _grid(spec)
    try:
        prob.build(len(x_grid) + 64)
    except RuntimeError as e:
        return _finish(prob, spec, None, t0, 0, 0, 0, "", f"solver setup failed: {e}",
                       math.nan, math.nan)
    starts = _starts(scaling, spec.solver.starts, spec.solver.seed)
    cands = _multistart(prob, spec, starts, k_index, x_grid, zl, zu, t0, time_limit)
    n_done = len(cands)
    agreed = 0
    if cands:
        best_f = cands[0][0]
        agreed = sum(1 for f, _, _ in cands if abs(f - best_f) <= 1e-3 * max(abs(best_f), 1e-12))
    # distinct solutions (starts that converged to the same point count once here)
    distinct = []
    for cnd in cands:
        if all(np.max(np.abs(cnd[1] - o[1])) > 1e-4 for o in distinct):
            distinct.append(cnd)
    refined = [_refine(prob, spec, z, f_val, x_grid, zl, zu) for f_val, z, _ in distinct[:2]]
    cands = sorted(refined + [(f, z, 0) for f, z, _ in distinct[2:]], key=lambda t: t[0])
    why: list[str] = []
    result = _certify_best(prob, spec, cands, why, t0, n_done, agreed)
    if result is not None:
        return result
    if prob.objective in ("rendered_stiffness", "k_imp"):
        result = _seed_from_bound(prob, spec, k_index, x_grid, zl, zu, t0, n_done, why)
        if result is not None:
            return result
    best_margin, best_w = _max_margin(prob, spec, starts, k_index, zl, zu)
    msg = ("no NLP solution could be certified" + (f" ({why[0]})" if why else "")) if n_done \
        else "every start failed in the solver"
    return _finish(prob, spec, None, t0, n_done, agreed, 0, "", msg, best_margin, best_w)


#: the search that goes on when no start certifies: boxes of branch-and-bound whose boxes
#: seed it (deterministic; about 5 s on a quiet 2-core machine), a wall-clock cap [s], and
#: how many box centres are tried as starts
SEED_BOXES = 150
SEED_TIME = 60.0
SEED_STARTS = 12


def _seed_from_bound(prob: Problem, spec: ProblemSpec, k_index: int, x_grid, zl, zu,
                     t0: float, n_done: int, why: list) -> StructureResult | None:
    """No start gave a certified design: run the optimality bound's branch-and-bound with
    no incumbent, rank the centres of the boxes it kept (best bound first) by the numeric
    passive K_imp interval there (non-empty first), and solve the NLP from the best
    ``SEED_STARTS`` of them, refined and certified like any start.  None if none certifies."""
    from ..certification.bound import optimality_bound

    kept: list = []
    optimality_bound(prob.plant, prob.structure, gain_box(prob), prob.port, spec.safety.margin,
                     prob.objective, 0.0, time_limit=SEED_TIME, max_boxes=SEED_BOXES,
                     on_box=lambda b, ub: kept.append((ub, b)))
    names = prob.scaling.names
    free = [n for n in names if n != "K_imp"]
    ranked = []
    # best bound first, then the later (smaller) boxes first; the centre and the corners
    order = sorted(range(len(kept)), key=lambda i: (-kept[i][0], -i))[:200]
    for i in order:
        ub, b = kept[i]
        mid = {n: (math.sqrt(lo * hi) if lo > 0 else 0.5 * (lo + hi)) for n, (lo, hi) in b.items()}
        points = [mid]
        if len(free) <= 3:
            for corner in itertools.product(*[b[n] for n in free]):
                points.append({**mid, **dict(zip(free, corner))})
        for vals in points:
            vals = {**vals, "K_imp": prob.scaling.lo[k_index]}
            k0 = numeric_kimp_hi(prob, prob.design({**prob.fixed, **vals}))
            if math.isfinite(k0):
                ranked.append((ub, vals, k0))
        if len(ranked) >= SEED_STARTS:
            break
    cands = []
    for ub, vals, k0 in ranked[:SEED_STARTS]:
        vals["K_imp"] = min(max(k0, prob.scaling.lo[k_index]), prob.scaling.hi[k_index])
        z0 = np.clip(prob.scaling.to_scaled([vals[n] for n in names]), zl, zu)
        try:
            f_val, z, _, _ = prob.solve(z0, x_grid, zl, zu)
            cands.append(_refine(prob, spec, z, f_val, x_grid, zl, zu))
        except RuntimeError:
            pass
        # the seed itself too: the NLP's grid may lead it out of a narrow passive region
        cands.append((math.inf, z0, 0))
        res = _certify_best(prob, spec, sorted(cands, key=lambda t: t[0]), why, t0,
                            n_done + len(cands), 0)
        if res is not None:
            return replace(res, message=(res.message + " " if res.message else "") +
                           f"(no start certified; found from a box of the branch-and-bound, "
                           f"{len(cands)} seeded solve(s))")
    return None


#: the search from the optimality bound's boxes after a certified result (:func:`seed_from_boxes`):
#: the gap above which it runs, how many of the boxes the bound kept (in the order it kept
#: them) have their centres ranked, and how many of the best-ranked centres are polished
#: and certified
SEED_GAP = 0.1
SEED_KEPT = 60
SEED_TRIES = 3


def centre_estimate(prob: Problem, vals: dict):
    """Numeric estimate at the gains ``vals`` (K_imp aside) of the best objective of a passive
    design: the top of the dense-grid intersection of the exact continuous K_imp interval,
    the box and, where enforced, the sampled-data single-sinusoid interval
    (:func:`discrete_kimp_limits`).  ``(objective, K_imp lo, K_imp hi)``
    or None when the intersection is empty."""
    d = prob.design({**prob.fixed, **vals, "K_imp": 0.0})
    iv = kimp_interval(d, prob.port, prob.margin)
    if not iv.feasible:
        return None
    lo = max(iv.lo, prob.scaling.lo[prob.scaling.names.index("K_imp")])
    hi = min(iv.hi, prob.scaling.hi[prob.scaling.names.index("K_imp")])
    if prob.discrete is not None:
        s_lo, s_hi, ok = discrete_kimp_limits(prob, d)
        if not ok:
            return None
        lo, hi = max(lo, s_lo), min(hi, s_hi)
    if not (lo <= hi and math.isfinite(hi)):
        return None
    if prob.objective == "rendered_stiffness":
        return max(iv.ratio * lo, iv.ratio * hi), lo, hi
    return hi, lo, hi


def interior_kimp(prob: Problem, design: Design, lo: float, hi: float, steps: int = 16) -> float:
    """The K_imp in ``[lo, hi]`` of the largest numeric lifted sampled-data margin
    (:func:`synth.deploy.sampled_exact.numeric_margin`, concave in K_imp) by golden-section
    search: a point inside the passive interval when that does not reach down to ``lo``, as
    :func:`exact_backoff` needs at its lower end.  Numeric; it only chooses where the proof
    starts."""
    from ..deploy.sampled_exact import numeric_margin

    fs, delay = prob.discrete

    def m(k):
        return numeric_margin(design.with_gains(K_imp=k), fs, delay, prob.port)[0]

    g = (math.sqrt(5) - 1) / 2
    a, b = lo, hi
    c, d = b - g * (b - a), a + g * (b - a)
    mc, md = m(c), m(d)
    for _ in range(steps):
        if mc >= md:
            b, d, md = d, c, mc
            c = b - g * (b - a)
            mc = m(c)
        else:
            a, c, mc = c, d, md
            d = a + g * (b - a)
            md = m(d)
    return c if mc >= md else d


def _seed_certified(prob: Problem, spec: ProblemSpec, vals: dict, lo: float, hi: float):
    """The design at the gains ``vals`` with K_imp at ``hi``, polished (:func:`polish`) and
    certified (:func:`_certified_exactly`: continuous certificate, and the exact sampled-data
    certificate from a K_imp inside the lifted passive interval, :func:`interior_kimp`):
    ``(objective, design, certificate, sampled-data certificate or None, adjustment)`` or None."""
    names = prob.scaling.names
    z = prob.scaling.to_scaled([{**vals, "K_imp": hi}[n] for n in names])
    why: list = []
    res = polish(prob, spec, z, why)
    if res is None:
        return None
    _, design, discrete, adj = res
    if discrete is not None:
        k_in = interior_kimp(prob, design, max(lo, discrete[1]), design.gains.K_imp)
        discrete = (discrete[0], max(k_in, discrete[1]))
    got = _certified_exactly(prob, spec, design, discrete, adj, why)
    if got is None:
        return None
    design, cert, exact, adj = got
    return _objective(prob, design), design, cert, exact, adj


def seed_from_boxes(spec: ProblemSpec, r: StructureResult, kept: list,
                    bound_boxes: int) -> StructureResult:
    """A certified result far below its optimality bound (gap > :data:`SEED_GAP`): rank the
    centres of the first :data:`SEED_KEPT` boxes the bound kept open (``kept``: (bound,
    box) in the order kept) by :func:`centre_estimate`, polish and certify the best
    :data:`SEED_TRIES` of those above the result (:func:`_seed_certified`), continue each
    certified one by :func:`first_order_check`, and return the best, else ``r``.  Nothing is polished
    unless the best estimate is above ``value / (1 - SEED_GAP)``.

    The result does not depend on the clock.  The boxes the bound keeps come in the same
    order on every run, so the first :data:`SEED_KEPT` do not either: when the bound stopped
    at its time cap before keeping that many, it is run again without the cap
    (``bound_boxes`` boxes; its bound replaces the capped one).  The gap (which the cap can change) only decides whether the
    estimates are computed: where the uncapped bound's gap is <= SEED_GAP no estimate
    passes the test (an estimate is at most U, up to its grid), and a capped bound's U is
    not below the uncapped one's (U does not rise as boxes are split; observed, not
    proved for every form).  U stays the bound's (an upper bound over the whole box; its
    boxes were discarded against the lower old value); the gap is recomputed against the
    new value.

    Parameters
    ----------
    spec : ProblemSpec
    r : StructureResult
        A certified result with its optimality bound.
    kept : list
        ``(bound, box)`` of the boxes the bound kept open, in the order it kept them
        (``with_bound(..., on_box=...)``).
    bound_boxes : int
        The bound's box budget (for the run without the time cap)."""
    from ..certification.bound import box_mid

    t0 = time.perf_counter()
    if len(kept) < SEED_KEPT and r.bound.reason.startswith("time limit"):
        kept = []
        r = with_bound(spec, r, None, max_boxes=bound_boxes,
                       on_box=lambda b, ub: kept.append((ub, b)))
    prob = _problem(spec, r.structure, r.port, r.objective, None)
    free = [n for n in prob.scaling.names if n != "K_imp"]
    old = objective_of(r)
    ranked = []
    for ub, b in kept[:SEED_KEPT]:
        vals = {n: box_mid(*b[n]) for n in free}
        est = centre_estimate(prob, vals)
        if est is not None and est[0] > old * (1 + 1e-3):
            ranked.append((-est[0], len(ranked), vals, est[1], est[2]))
    ranked.sort(key=lambda t: t[:2])
    if not ranked or -ranked[0][0] <= old / (1 - SEED_GAP):
        return replace(r, seconds=r.seconds + time.perf_counter() - t0)
    found = [got for _, _, vals, lo, hi in ranked[:SEED_TRIES]
             if (got := _seed_certified(prob, spec, vals, lo, hi)) is not None]
    found = [f for f in found if f[0] > old]
    if not found:
        return replace(r, seconds=r.seconds + time.perf_counter() - t0)
    msg = (f"found from the centre of a box of the optimality bound (gap {r.gap:.3g} at "
           f"{old:.6g}; {len(found)} of {min(len(ranked), SEED_TRIES)} centres certified)")
    outs = []
    for obj, design, cert, exact, adj in found:
        out = _finish(prob, spec, (design, cert), t0, r.starts, r.starts_agreed, 0, adj, msg,
                      math.nan, math.nan)
        if exact is not None:
            out = replace(out, sampled_data=DISCRETE_METHOD, sampled=exact)
        outs.append(first_order_check(spec, out))
    out = max(outs, key=objective_of)
    U = r.bound.upper
    new = objective_of(out)
    bound = replace(r.bound, value=new, gap=(U - new) / U if 0 < U < math.inf else r.bound.gap)
    return replace(out, bound=bound, seconds=r.seconds + time.perf_counter() - t0)


def _problem(spec: ProblemSpec, structure: Structure, port: str, objective: str,
             time_limit: float | None) -> Problem:
    """The NLP of one structure: free and fixed gains, scaling, solver options, and the
    sampled-data constraints when the spec enforces them."""
    plant = spec.plant_model
    c = spec.controller
    free = [n for n in FREE_PARAMS if not c.bound(n).fixed]
    if structure.architecture == "none" and "f_dob_hz" in free:
        free.remove("f_dob_hz")  # Q does not exist without a DOB
    fixed = {n: c.bound(n).lo for n in FREE_PARAMS if n not in free}
    fixed["q_damping"] = c.q_damping
    if structure.architecture == "none":
        fixed["f_dob_hz"] = c.f_dob_hz.lo
    bounds = {n: (c.bound(n).lo, c.bound(n).hi) for n in free}
    scaling = Scaling.build(free, bounds, plant)
    options = dict(spec.solver.options)
    if time_limit is not None:  # no single IPOPT solve may outlast the time limit
        options["ipopt.max_wall_time"] = min(time_limit, options.get("ipopt.max_wall_time", math.inf))
    prob = Problem(plant, structure, fixed, scaling, port, objective, spec.safety.margin,
                   spec.solver.name, options)
    if spec.export.sampled and spec.export.enforce_discrete:
        prob.discrete = (spec.export.sample_rate_hz, spec.export.delay_samples)
        prob.discrete_omega = discrete_grid(spec.export.sample_rate_hz)
        prob.discrete_capacity = len(prob.discrete_omega) + DISCRETE_ROOM
    return prob


def _multistart(prob: Problem, spec: ProblemSpec, starts, k_index: int, x_grid, zl, zu,
                t0: float, time_limit: float | None) -> list:
    """(NLP objective, z, None) of every start that solved, best first; each start's
    K_imp begins at the numeric passivity limit of its other gains."""
    c = spec.controller
    cands = []
    for z0 in starts:
        if time_limit is not None and time.perf_counter() - t0 > time_limit and cands:
            break
        z0 = np.array(z0, dtype=float)
        z0[k_index] = 0.0   # K_imp = its lower bound (log) or 0 (lin): k0 does not depend on it
        k0 = numeric_kimp_hi(prob, prob.design(prob.params(list(z0))))
        if not math.isfinite(k0):
            k0 = prob.plant.K if math.isnan(k0) else c.K_imp.hi
        z0[k_index] = prob.scaling.scale_one(k_index, min(max(k0, c.K_imp.lo), c.K_imp.hi))
        try:
            f_val, z, status, success = prob.solve(z0, x_grid, zl, zu)
        except RuntimeError:
            continue
        cands.append((f_val, z, None))
    cands.sort(key=lambda t: t[0])
    return cands


def _refine(prob: Problem, spec: ProblemSpec, z, f_val, x_grid, zl, zu):
    """Refine one solution on the dense numeric check, restarted, until the K_imp back-off
    that the exact polish would need is below 1e-4 (relative): (objective, z, points added)."""
    grid = x_grid
    for _ in range(spec.solver.max_rounds):
        d = prob.design(prob.params(list(z)))
        k_hi = numeric_kimp_hi(prob, d)
        add_d = discrete_violations(prob, d) if prob.discrete is not None else []
        if math.isfinite(k_hi) and d.gains.K_imp <= k_hi * (1 + 1e-4) and not add_d:
            break
        add = np.array(_violations(prob, d, 0.0)) ** 2
        add = add[~np.isin(add, grid)]
        add_d = [w for w in add_d if w not in prob.discrete_omega]
        if prob.discrete_rebuilds >= MAX_DISCRETE_REBUILDS:
            add_d = []  # the final affine back-off (_discrete_backoff) takes the rest
        if add.size == 0 and not add_d:
            break
        grid = np.concatenate([grid, add])
        if add_d:  # new parameter columns of the sampled-data constraints (no rebuild)
            prob.discrete_omega = tuple(prob.discrete_omega) + tuple(add_d)
            prob.discrete_rebuilds += 1
        try:
            f_val, z, status, success = prob.solve(z, grid, zl, zu)
        except RuntimeError:
            break
    return f_val, z, len(grid) - len(x_grid)


def _certify_best(prob: Problem, spec: ProblemSpec, cands, why: list, t0: float,
                  n_done: int, agreed: int) -> StructureResult | None:
    """Exact polish / back-off of K_imp, best candidate first; keep the better of the first
    two that polish (passive K_imp interval in the box); the best is certified (and, where
    the sampled-data condition is enforced, proved by the exact certificate).  None (with
    the reasons in ``why``) when no candidate certifies."""
    polished = []
    for f_val, z, n_added in cands:
        if polished and f_val > polished[0][2] + 1e-3 * abs(polished[0][2]):
            break  # clearly worse than a polished candidate: no need to polish it
        res = polish(prob, spec, z, why)
        if res is not None:
            polished.append((-res[0], res, f_val, n_added))
    polished.sort(key=lambda t: t[0])
    for _, (obj, design, discrete, adj), _, n_added in polished:
        got = _certified_exactly(prob, spec, design, discrete, adj, why)
        if got is None:
            continue
        design, cert, exact, adj = got
        result = _finish(prob, spec, (design, cert), t0, n_done, agreed, n_added, adj, "",
                         math.nan, math.nan)
        if exact is None:
            return result
        return replace(result, sampled_data=DISCRETE_METHOD, sampled=exact)
    return None


def _certified_exactly(prob: Problem, spec: ProblemSpec, design: Design, discrete, adj: str,
                      why: list):
    """A polished design (:func:`polish`) certified: where the sampled-data condition is
    enforced, K_imp backed off until the exact sampled-data certificate proves it
    (:func:`exact_backoff`), then the exact continuous certificate.  ``(design, certificate,
    sampled-data certificate or None, adjustment)``, or None with the reason in ``why``."""
    exact = None
    if discrete is not None:
        # the exact sampled-data certificate, for the winner only (a proof costs seconds)
        got = exact_backoff(prob, design, discrete[1])
        if got is None:
            why.append(f"no K_imp in [{discrete[1]:.6g}, {design.gains.K_imp:.6g}] "
                       f"{units_of(prob.plant.kind).stiffness} was "
                       f"proved passive by the exact sampled-data certificate at "
                       f"{prob.discrete[0]:g} Hz")
            return None
        if got[0].gains.K_imp < design.gains.K_imp:
            adj = "backed off"
        design, exact = got
    # the K_imp interval end was confirmed exactly, so this certificate holds unless
    # there is a bug; it is computed for the winner only (it is the costly part)
    cert = certify(design, prob.port, spec.safety.margin)
    if not cert.passive:
        why.append(f"certificate failed after the exact polish: {cert.reason}")
        return None
    return design, cert, exact, adj


def _objective(prob: Problem, design: Design) -> float:
    """The NLP's objective of a design: rendered stiffness or K_imp."""
    if prob.objective == "rendered_stiffness":
        return PortModel.from_design(design).rendered_stiffness
    return design.gains.K_imp


def polish(prob: Problem, spec: ProblemSpec, z, why: list | None = None):
    """Exact K_imp for the NLP's other gains: (objective, design, discrete check or None,
    adjustment), or None (with the reason appended to ``why``).  The design is not yet
    certified: the caller certifies the one it keeps."""
    why = [] if why is None else why
    port, margin = prob.port, spec.safety.margin
    design = prob.design(prob.params(list(z)))
    k_nlp = design.gains.K_imp
    iv = kimp_interval(design, port, margin)
    c = spec.controller
    if not iv.feasible:
        why.append("no K_imp is passive for the NLP's other gains" if iv.stable
                   else "the NLP's gains give an unstable loop")
        return None
    hi = min(iv.hi, c.K_imp.hi)
    lo = max(iv.lo, c.K_imp.lo)
    if lo > hi:
        why.append(f"the passive K_imp interval [{iv.lo:.6g}, {iv.hi:.6g}] misses the box")
        return None
    k_best = lo if (prob.objective == "rendered_stiffness" and iv.ratio < 0) else hi
    if not math.isfinite(k_best):
        why.append("unbounded K_imp")
        return None
    design = design.with_gains(K_imp=k_best)
    discrete = None
    if prob.discrete is not None:
        got = _discrete_backoff(prob, design, lo)
        if got is None:
            why.append(f"the sampled-data condition at {prob.discrete[0]:g} Hz needs K_imp below "
                       f"the continuous passive interval [{lo:.6g}, {hi:.6g}] {units_of(prob.plant.kind).stiffness}")
            return None
        design, discrete = got
        discrete = (discrete, lo)   # the check, and the lowest K_imp the exact back-off may take
    rel = (design.gains.K_imp - k_nlp) / max(abs(k_nlp), 1e-12)
    adj = "converged" if abs(rel) <= 1e-6 else ("polished" if rel > 0 else "backed off")
    return _objective(prob, design), design, discrete, adj


# ------------------------------------------------------------- sampled-data enforcement
DISCRETE_METHOD = ("sampled-data condition enforced in the NLP on a grid below Nyquist "
                   "(single sinusoids, numeric) and checked by synth.deploy.discrete.discrete_check; "
                   "then K_imp backed off until the exact sampled-data certificate "
                   "(synth.deploy.sampled_exact, lifted operator, intersample) is proved passive")


#: rounds of the refinement that add sampled-data grid frequencies (then the affine back-off
#: takes the rest), and the spare parameter columns the sampled-data NLP is built with
MAX_DISCRETE_REBUILDS = 2
DISCRETE_ROOM = 24


def discrete_grid(fs: float) -> tuple:
    """The initial grid [rad/s] of the sampled-data constraints: 40 points, log-spaced from
    0.01 rad/s to 0.98 of Nyquist."""
    return tuple(np.geomspace(1e-2, 0.98 * math.pi * fs, 40))


def discrete_blocks(prob: Problem, design: Design):
    """The Tustin controller of ``design`` at ``prob``'s rate (from ``prob.controller_plant``
    if set: its nominal model, K, N and gain scale)."""
    from ..deploy.discrete import discretize

    return discretize(replace(design, plant=prob.controller_plant or design.plant),
                      prob.discrete[0])


def discrete_re(prob: Problem, design: Design, omega, blocks=None) -> np.ndarray:
    """The sampled-data condition Re Z_s + shift - margin of ``design`` (single sinusoids)
    at ``prob``'s rate and delay; the controller ``blocks`` (default
    :func:`discrete_blocks` of the design)."""
    from ..deploy.discrete import sampled_z_spring

    fs, delay = prob.discrete
    if blocks is None:
        blocks = discrete_blocks(prob, design)
    return sampled_z_spring(design, omega, fs, delay, blocks=blocks,
                            zoh=_zoh(design.plant, fs)).real + prob.shift - prob.margin


@functools.lru_cache(maxsize=64)
def _zoh(plant: Plant, fs: float) -> tuple:
    """:func:`synth.deploy.discrete.zoh_plant` (read-only arrays), once per plant and rate:
    its matrix exponential is most of the cost of a sampled-data check of a design."""
    from ..deploy.discrete import zoh_plant

    out = tuple(np.array(m, dtype=float) for m in zoh_plant(plant, fs))
    for m in out:
        m.flags.writeable = False
    return out


def discrete_affine(prob: Problem, design: Design, omega) -> tuple[np.ndarray, np.ndarray]:
    """``(a, b)`` with the sampled-data condition = a + K_imp b at ``omega``: the condition
    at K_imp = 0 and its change per unit K_imp (it is affine in K_imp; the controller's
    sections do not depend on K_imp, so they are discretised once)."""
    blocks = discrete_blocks(prob, design.with_gains(K_imp=0.0))
    a = discrete_re(prob, design.with_gains(K_imp=0.0), omega, blocks)
    b = discrete_re(prob, design.with_gains(K_imp=1.0), omega, replace(blocks, K_imp=1.0)) - a
    return a, b


def discrete_violations(prob: Problem, design: Design) -> list[float]:
    """Frequencies (below Nyquist) where the sampled-data condition fails on a dense grid."""
    fs, _ = prob.discrete
    w = np.geomspace(1e-3, 0.999 * math.pi * fs, 2000)
    re = discrete_re(prob, design, w)
    if re.min() >= -1e-7 * prob.b_ref:
        return []
    out = []
    for i in np.where(re < 0)[0]:
        if (i == 0 or re[i] <= re[i - 1]) and (i == len(re) - 1 or re[i] <= re[i + 1]):
            out += [float(w[i] * f) for f in (0.97, 1.0, 1.03) if w[i] * f < 0.999 * math.pi * fs]
    return out


def discrete_kimp_limits(prob: Problem, design: Design) -> tuple[float, float, bool]:
    """``(lo, hi, ok)``: the K_imp interval the sampled-data condition (single sinusoids)
    allows for the design's other gains on a dense grid below Nyquist.  It is affine in
    K_imp, a + K_imp b, so hi is min over w of -a/b where b < 0 (inf when b >= 0
    everywhere) and lo is max of -a/b where b > 0 (-inf when b <= 0 everywhere); ``ok`` is
    False when some frequency has b = 0 and a < 0 (no K_imp passes there).  Numeric."""
    fs, _ = prob.discrete
    w = np.geomspace(1e-3, 0.999 * math.pi * fs, 4000)
    a, b = discrete_affine(prob, design, w)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = -a / b
    hi = float(np.min(h[b < 0])) if np.any(b < 0) else math.inf
    lo = float(np.max(h[b > 0])) if np.any(b > 0) else -math.inf
    return lo, hi, not np.any((b == 0) & (a < 0))


def discrete_kimp_hi(prob: Problem, design: Design) -> float:
    """The upper end of :func:`discrete_kimp_limits`: the largest K_imp the sampled-data
    condition allows for the design's other gains.  Numeric."""
    return discrete_kimp_limits(prob, design)[1]


def _discrete_backoff(prob: Problem, design: Design, k_lo: float):
    """Largest K_imp <= the design's whose sampled-data check passes.  The sampled-data
    Z_s is affine in K_imp too, so the limit is min over w of -a(w)/b(w) where b < 0;
    it is taken on a dense grid, tightened at the checker's worst frequency, and
    accepted only when :func:`synth.deploy.discrete.discrete_check` passes."""
    from ..deploy.discrete import discrete_check

    fs, delay = prob.discrete
    k = min(design.gains.K_imp, discrete_kimp_hi(prob, design) * (1 - 1e-9))
    for _ in range(40):
        if k < k_lo:
            return None
        d = design.with_gains(K_imp=k)
        chk = discrete_check(d, fs, delay, prob.margin, warn=False)[prob.port]
        if chk.passive:
            return d, chk
        if not chk.stable:
            return None
        wo = np.array([chk.worst_omega])
        a0, b0 = (v[0] for v in discrete_affine(prob, design, wo))
        k_new = -a0 / b0 * (1 - 1e-9) if b0 < 0 else k * (1 - 1e-6)
        k = min(k * (1 - 1e-9), k_new)
    return None


#: room the exact back-off leaves above the required margin, as a fraction of B_l, so that
#: the ball-arithmetic proof can close (it does not within 1e-3 N s/m of the margin on the
#: paper plant; docs/sampled-data.md)
EXACT_SLACK = 2e-4


def last_at_least(f, lo: float, hi: float, target: float, rtol: float = 1e-6) -> float:
    """The lower end of a bracket ``[lo, hi]`` with ``f(lo) >= target > f(hi)``, shrunk to
    ``hi - lo <= rtol max(|hi|, 1)``, keeping ``f(lo) >= target`` (so the result is a
    point where f was evaluated and met the target).  Illinois regula falsi (the secant of
    the bracket, the retained end's value halved when one end stays twice), with a
    bisection step whenever three steps did not halve the bracket: the termination and the
    guarantee of bisection, in a few evaluations for the smooth margins here."""
    ga, gb = f(lo) - target, f(hi) - target
    side, n, ref = 0, 0, hi - lo
    while hi - lo > rtol * max(abs(hi), 1.0):
        n += 1
        tol = 0.25 * rtol * max(abs(hi), 1.0)
        if n % 3 == 0:
            slow, ref = hi - lo > 0.5 * ref, hi - lo
        else:
            slow = False
        k = 0.5 * (lo + hi) if slow or gb == ga else (lo * gb - hi * ga) / (gb - ga)
        k = min(max(k, lo + tol), hi - tol)
        g = f(k) - target
        if g >= 0:
            lo, ga = k, g
            if side == 1:
                gb *= 0.5
            side = 1
        else:
            hi, gb = k, g
            if side == -1:
                ga *= 0.5
            side = -1
    return lo


def exact_backoff(prob: Problem, design: Design, k_lo: float):
    """Largest K_imp in [k_lo, design's] whose exact sampled-data certificate
    (:func:`synth.deploy.sampled_exact.sampled_certificate`) is proved passive at the port:
    ``(design, certificate)`` or None.  The lifted operator is affine in K_imp (K_imp
    weighs the measured theta_l, which the loop does not feed back), so its margin is
    concave in K_imp and the passive set an interval: the numeric margin's crossing of
    ``required + EXACT_SLACK B_l`` (:func:`last_at_least`), then the proof, backing off
    further if it does not close."""
    from ..deploy.sampled_exact import numeric_margin, sampled_certificate

    fs, delay = prob.discrete

    @functools.lru_cache(maxsize=None)
    def margin(k):
        return numeric_margin(design.with_gains(K_imp=k), fs, delay, prob.port)[0]

    slack = EXACT_SLACK * prob.b_ref
    k_hi = design.gains.K_imp
    for attempt in range(3):
        target = prob.margin + slack * 4 ** attempt
        if margin(k_hi) < target:
            if margin(k_lo) < target:
                return None
            k_hi = last_at_least(margin, k_lo, k_hi, target)
        d = design.with_gains(K_imp=k_hi)
        cert = sampled_certificate(d, fs, delay, prob.port, prob.margin)
        if cert.passive:
            return d, cert
        if cert.verdict == "not passive" and cert.stable_load_fixed is False:
            return None
    return None


def _max_margin(prob: Problem, spec: ProblemSpec, starts, k_index, zl, zu):
    """Best margin found over the box (a feasibility NLP: max t s.t. Re_k >= t), and where
    it binds; used to report infeasible structures."""
    nz = len(prob.scaling.names)
    z = ca.SX.sym("z", nz)
    tvar = ca.SX.sym("t")
    v, _, R, D = prob.real_part_forms(z)
    x = _grid(spec)
    g = ca.vertcat(*[(horner(R, xk) / horner(D, xk) + prob.shift - prob.margin) / prob.b_ref - tvar
                     for xk in x])
    opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.max_iter": 300}
    if "ipopt.max_wall_time" in prob.solver_options:
        opts["ipopt.max_wall_time"] = prob.solver_options["ipopt.max_wall_time"]
    solver = nlpsol("max_margin", "ipopt", {"x": ca.vertcat(z, tvar), "f": -tvar, "g": g}, opts)
    best = (-math.inf, math.nan)
    for z0 in starts:
        try:
            sol = solver(x0=np.concatenate([z0, [0.0]]), lbx=np.concatenate([zl, [-1e6]]),
                         ubx=np.concatenate([zu, [1e6]]), lbg=0.0, ubg=np.inf)
        except RuntimeError:
            continue
        zz = np.clip(np.array(sol["x"]).ravel()[:nz], zl, zu)
        cert = certify(prob.design(prob.params(list(zz))), prob.port, prob.margin)
        if cert.margin > best[0]:
            best = (cert.margin, cert.worst_omega)
    return best


#: objective z_region: deterministic starts used besides the rendered-stiffness optimum, and
#: Powell evaluations per start (one evaluation = exact K_imp interval + quadrature, ~15 ms).
Z_REGION_STARTS = 3
Z_REGION_MAXFEV = 150


def _z_region_search(prob: Problem, spec: ProblemSpec, t0: float) -> StructureResult:
    """``objective: z_region``: maximise the Z-region (synth.certification.metrics) of the design at its
    maximum safe K_imp over the other free gains.  The Z-region is an adaptive quadrature,
    not a CasADi expression, so this is a derivative-free bounded search (Powell, scipy)
    from the deterministic starts and from the rendered-stiffness NLP optimum; every
    evaluation uses the exact K_imp interval, and the winner is certified exactly."""
    from scipy.optimize import minimize

    from ..certification.metrics import MetricError, z_region_value

    if prob.fixed.get("B_imp", 0.0) != 0.0 or "B_imp" in prob.scaling.names:
        raise SpecError("objective: z_region needs B_imp = 0 (with B_imp > 0 the Z-region "
                        "diverges at high frequency)")
    names = prob.scaling.names
    k_index = names.index("K_imp")
    others = [i for i in range(len(names)) if i != k_index]
    zl, zu = prob.scaling.z_bounds()
    cache = {}

    def evaluate(y):
        key = tuple(np.round(y, 12))
        if key in cache:
            return cache[key]
        z = np.zeros(len(names))
        z[others] = np.clip(y, zl[others], zu[others])
        d = prob.design(prob.params(list(z)))
        iv = kimp_interval(d, prob.port, prob.margin)
        val = (-math.inf, None)
        if iv.feasible and math.isfinite(iv.hi):
            k = min(iv.hi, spec.controller.K_imp.hi)
            if k >= max(iv.lo, spec.controller.K_imp.lo) and k > 0:
                try:
                    val = (z_region_value(d, k).value, d.with_gains(K_imp=k))
                except MetricError:
                    pass
        cache[key] = val
        return val

    starts = [s[others] for s in _starts(prob.scaling, spec.solver.starts, spec.solver.seed)]
    starts = starts[:Z_REGION_STARTS]
    rs = synthesize_structure(spec.model_copy(update={"objective": "rendered_stiffness"}),
                              prob.structure, prob.port, "rendered_stiffness", bound_time=None)
    if rs.design is not None:
        g = rs.design.gains
        vals = {"K_p": g.K_p, "K_d": g.K_d, "f_dob_hz": g.f_dob_hz, "B_imp": g.B_imp,
                "K_imp": g.K_imp}
        starts.insert(0, prob.scaling.to_scaled([vals[n] for n in names])[others])
    best = (-math.inf, None)
    finals = []
    for y0 in starts:
        if not others:
            res_x = y0
        else:
            res = minimize(lambda y: -v if math.isfinite(v := evaluate(y)[0]) else 1e6,
                           y0, method="Powell", bounds=list(zip(zl[others], zu[others])),
                           options={"xtol": 1e-4, "ftol": 1e-8, "maxfev": Z_REGION_MAXFEV})
            res_x = res.x
        v, d = evaluate(res_x)
        if d is not None:
            finals.append(v)
            if v > best[0]:
                best = (v, d)
    if best[1] is None:
        return _finish(prob, spec, None, t0, len(starts), 0, 0, "",
                       "no start gave a design with a passive K_imp > 0", math.nan, math.nan)
    design = best[1]
    cert = certify(design, prob.port, prob.margin)
    if not cert.passive:  # the interval end is confirmed exactly: this would be a bug
        return _finish(prob, spec, None, t0, len(starts), 0, 0, "", "certificate failed",
                       math.nan, math.nan)
    agreed = sum(1 for v in finals if v >= best[0] * (1 - 1e-3))
    res = _finish(prob, spec, (design, cert), t0, len(starts), agreed, 0,
                  "converged", f"Z-region {best[0]:.6g} rad/s (derivative-free search)",
                  math.nan, math.nan)
    return replace(res, objective_value=best[0])


def _fixed_kimp(prob: Problem, spec: ProblemSpec, t0: float) -> StructureResult:
    """K_imp fixed by the spec: nothing to maximise over K_imp; certify the other gains
    on a coarse exact search (all other parameters must then be fixed too)."""
    if prob.scaling.names:
        raise SpecError("controller.K_imp: synthesize needs K_imp free ([lo, hi]) when other "
                        "gains are free")
    design = prob.design(prob.params([]))
    cert = certify(design, prob.port, spec.safety.margin)
    proof = None if cert.passive else InfeasibilityProof(
        True, 1, 0.0, f"proven by the exact certificate of the fixed design ({cert.reason})")
    return _finish(prob, spec, (design, cert) if cert.passive else None, t0, 0, 0, 0, "",
                   "" if cert.passive else cert.reason, cert.margin, cert.worst_omega, proof)


def gain_box(prob) -> dict:
    """The spec's box in physical units: name -> (lo, hi), lo == hi for fixed values (of a
    :class:`Problem`, or anything with its ``fixed`` gains and ``scaling``)."""
    box = {n: (float(v), float(v)) for n, v in prob.fixed.items()}
    for n, lo, hi in zip(prob.scaling.names, prob.scaling.lo, prob.scaling.hi):
        box[n] = (float(lo), float(hi))
    return box


def _finish(prob, spec, best, t0, starts, agreed, points_added, adj, msg, best_margin, best_w,
            proof: InfeasibilityProof | None = None):
    last = prob.solver_statuses[-1] if getattr(prob, "solver_statuses", None) else ""
    if best is None:
        status = SynthesisStatus.INFEASIBLE if (proof is not None and proof.proven) or (
            math.isfinite(best_margin) and best_margin < spec.safety.margin) else SynthesisStatus.FAILED
        if status is SynthesisStatus.INFEASIBLE:
            if proof is None:
                proof = prove_infeasible(prob.plant, prob.structure, gain_box(prob), prob.port,
                                         spec.safety.margin)
            msg = (f"no design in these bounds {'is' if proof.proven else 'was found'} passive "
                   f"at the {prob.port} port; best margin {best_margin:.4g} "
                   f"{units_of(prob.plant.kind).damping} at "
                   f"{best_w:.4g} rad/s; {proof.reason}")
        secs = time.perf_counter() - t0
        return StructureResult(prob.structure, status, None, math.nan, None, secs, prob.port,
                               prob.objective, starts, agreed, points_added, adj, msg,
                               best_margin, best_w,
                               infeasibility=proof if status is SynthesisStatus.INFEASIBLE else None,
                               solver_status=last)
    secs = time.perf_counter() - t0
    design, cert = best
    pm = PortModel.from_design(design)
    return StructureResult(prob.structure, SynthesisStatus.CERTIFIED, design, pm.rendered_stiffness,
                           cert, secs, prob.port, prob.objective, starts, agreed, points_added, adj,
                           msg, solver_status=last)


def synthesize(spec: ProblemSpec, port: str | None = None, objective: str | None = None,
               progress: Callable[[str, int, int], None] | None = None,
               time_limit: float | None = None,
               on_result: Callable[[StructureResult], None] | None = None,
               margins: bool = False, *, bound_time: float | None = BOUND_TIME,
               bound_boxes: int = BOUND_BOXES, jobs: int = 1) -> SynthesisResult:
    """Synthesise and certify every structure of ``spec`` (see the module docstring).

    Parameters
    ----------
    spec : ProblemSpec
        Plant, structures, gain box, port, objective, solver and export (rate, delay).
    port : {"load", "spring"}, optional
        Overrides ``spec.safety.port``.
    objective : {"rendered_stiffness", "k_imp", "z_region"}, optional
        Overrides ``spec.objective``.
    progress : callable, optional
        ``progress(label, i, n)``, called before each structure.
    time_limit : float, optional
        Bound [s] on the multi-start of each structure (each IPOPT solve too).
    on_result : callable, optional
        ``on_result(result)``, called with each :class:`StructureResult` when done.
    margins : bool
        Also the delay and rate margins (:func:`synth.deploy.sampled_exact.delay_rate_margins`)
        of each structure's winner, where the load port was proved at the spec's rate (3 or
        more exact proofs each: tens of seconds per structure, benchmarks/bench_margins.py).
    bound_time : float or None
        Wall-clock cap [s] of the optimality bound's branch-and-bound per certified
        structure (``upper_bound`` and ``gap`` of each result; objectives
        rendered_stiffness and k_imp); None or 0: no bound.
    bound_boxes : int
        Its budget of boxes (the limit that binds on a normal machine, so the bound and
        gap are the same on every run); 0: no bound.
    jobs : int
        Worker processes: the distinct structures are synthesised in parallel when > 1
        (spawned processes; the same results as 1, which runs them here in turn).
        ``progress`` and ``on_result`` are called in the structures' order either way.

    Returns
    -------
    SynthesisResult
        One result per structure: ``certified`` (proved passive where it runs: the
        sampled-data loop when the spec states a rate, else continuous time),
        ``infeasible`` (with a proof when one was found) or ``failed``.

    Notes
    -----
    Installs no signal handler: for Ctrl-C to stop a solve, install
    :func:`synth.synthesis.interrupts.handler` (the CLI does).

    References
    ----------
    Haninger, Asignacion & Oh, ICRA 2020: the max-stiffness problem, eq. load_pass;
    docs/synthesis.md.
    """
    port = port or spec.safety.port
    objective = objective or spec.objective
    return _synthesize(spec, port, objective, progress, time_limit, on_result, margins,
                       bound_time, bound_boxes, jobs)


def winner_margins(spec: ProblemSpec, r: StructureResult) -> StructureResult:
    """``r`` with the delay and rate margins of its design, when it was proved at the load
    port at the spec's rate (else ``r`` unchanged)."""
    from ..deploy.sampled_exact import delay_rate_margins

    if r.status != "certified" or r.sampled is None or not r.sampled.passive or r.port != "load":
        return r
    ex = spec.export
    return replace(r, margins=delay_rate_margins(r.design, ex.sample_rate_hz, ex.delay_samples,
                                                 spec.safety.margin))


def _structure_task(args) -> StructureResult:
    """One distinct structure's synthesis (and margins): the unit of work of a worker."""
    spec, s, port, objective, time_limit, margins, bound_time, bound_boxes = args
    r = synthesize_structure(spec, s, port, objective, time_limit, bound_time=bound_time,
                             bound_boxes=bound_boxes)
    return winner_margins(spec, r) if margins else r


def _synthesize(spec, port, objective, progress, time_limit, on_result,
                margins=False, bound_time=BOUND_TIME,
                bound_boxes=BOUND_BOXES, jobs: int = 1) -> SynthesisResult:
    structures = spec.controller.structures()
    first = {}
    for s in structures:  # e.g. none/original is the same loop as none/zero
        first.setdefault(s.key, s)
    results = in_workers(_structure_task, [(spec, s, port, objective, time_limit, margins,
                                            bound_time, bound_boxes) for s in first.values()],
                         jobs)
    cache: dict[str, StructureResult] = {}
    out = []
    for i, s in enumerate(structures):
        if progress:
            progress(s.label, i, len(structures))
        if s.key in cache:
            r = cache[s.key]
            out.append(replace(r, structure=s, design=replace(r.design, structure=s) if r.design else None,
                               seconds=0.0, message=(r.message + " " if r.message else "")
                               + f"(same loop as {r.structure.label})"))
        else:
            cache[s.key] = r = next(results)
            out.append(r)
        if on_result:
            on_result(out[-1])
    next(results, None)  # the pool closed and joined
    return SynthesisResult(spec.name, port, objective, tuple(out))

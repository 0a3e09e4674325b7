"""Coupled-stability validation of the port passivity conditions (the paper's Table
coupled_stab_table) and the maximum stable K_imp (the "Simulation" column of Table
stiff_results).  See ``docs/simulation.md``.

Ground truth: the SEA + continuous controller + linear environment ``Z_e = K_e/s + B_e``
on the load is coupled-stable iff the coupled characteristic polynomial
(:func:`synth.sim.closedloop.coupled_polynomial`) is Hurwitz, decided by an exact Routh test
on its rational coefficients.  A sample of cases is confirmed by time-domain simulation
(the runtime controller at a high sample rate with no delay, against a bilateral wall).

A *case* is one (controller setting, environment) pair.  For each port condition
(:func:`synth.certification.certify.certify`, continuous, exact): false positive = condition true and
the case unstable; false negative = condition false and the case stable.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import itertools
import math
import time

import numpy as np

from ..certification.certify import certify, routh_hurwitz
from .closedloop import coupled_polynomial, coupled_stability, design_forms
from ..certification.interval import kimp_interval
from ..errors import SpecError
from ..model.core import Design, Gains, Plant, Structure
from ..spec.simulation import SimulationSpec, ValidationSpec

# Table coupled_stab_table of Haninger, Asignacion & Oh (ICRA 2020): experiments.
PAPER_COUNTS = {
    "dobm": {"spring": {"false_positive": 0, "false_negative": 12},
             "load": {"false_positive": 0, "false_negative": 0}},
    "dobt": {"spring": {"false_positive": 0, "false_negative": 15},
             "load": {"false_positive": 1, "false_negative": 0}},
}
# Table stiff_results: maximum K_imp / K (load passivity / simulation / experiment).
PAPER_MAX_STIFFNESS = {"none": {"spring": 1.0, "load": 1.93, "simulation": 1.93, "experiment": 1.7},
                       "dobm": {"spring": 1.0, "load": 1.93, "simulation": 1.93, "experiment": 1.8},
                       "dobt": {"spring": 1.0, "load": 1.85, "simulation": 1.85, "experiment": 1.65}}


def _structure(label: str, gain_convention: str) -> Structure:
    a, _, f = label.partition("/")
    return Structure(a, f, gain_convention)


@dataclass
class Case:
    structure: str
    K_p: float
    K_d: float
    f_dob_hz: float
    stiffness: float
    damping: float
    mass: float
    stable: bool
    abscissa: float
    omega_dominant: float
    spring_passive: bool
    load_passive: bool
    spring_margin: float
    load_margin: float
    simulated: dict | None = None
    sampled_stable: bool | None = None      # sampled-data loop (runtime controller, ZOH, delay)
    sampled_rho: float | None = None        # its spectral radius
    collision_kind: str | None = None       # verdict of a simulated unilateral collision

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class Counts:
    false_positive: int = 0
    false_negative: int = 0
    true_positive: int = 0
    true_negative: int = 0
    n: int = 0

    def add(self, condition: bool, stable: bool) -> None:
        self.n += 1
        if condition and not stable:
            self.false_positive += 1
        elif condition and stable:
            self.true_positive += 1
        elif not condition and stable:
            self.false_negative += 1
        else:
            self.true_negative += 1

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class ValidationResult:
    plant: Plant
    spec: ValidationSpec
    cases: list
    counts: dict                      # structure -> port -> Counts (per case)
    counts_by_setting: dict           # structure -> port -> Counts (stable = in every env)
    confirmations: list
    max_stiffness: list
    seconds: float
    counts_sampled: dict = field(default_factory=dict)   # structure -> port -> Counts
    counts_collision: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    def to_dict(self) -> dict:
        tot = {port: Counts() for port in ("spring", "load")}
        for per in self.counts.values():
            for port, c in per.items():
                for k in ("false_positive", "false_negative", "true_positive", "true_negative", "n"):
                    setattr(tot[port], k, getattr(tot[port], k) + getattr(c, k))
        v = self.spec
        return {
            "spring": tot["spring"].to_dict(),
            "load": tot["load"].to_dict(),
            "by_structure": {s: {p: c.to_dict() for p, c in per.items()} for s, per in self.counts.items()},
            "by_setting": {s: {p: c.to_dict() for p, c in per.items()}
                           for s, per in self.counts_by_setting.items()},
            "paper": PAPER_COUNTS,
            "settings": {"structures": list(v.structures), "K_p": list(v.K_p), "K_d": list(v.K_d),
                         "f_dob_hz": list(v.f_dob_hz), "K_imp": v.K_imp, "B_imp": v.B_imp,
                         "environments": [e.model_dump() for e in v.environments],
                         "n_settings_per_structure": len(v.K_p) * len(v.K_d) * len(v.f_dob_hz)},
            "ground_truth": "exact Routh test of the continuous coupled characteristic polynomial",
            "sampled": ({"sample_rate_hz": v.sampled_rate_hz, "delay_samples": v.sampled_delay_samples,
                         "ground_truth": "eigenvalues of the ZOH-sampled SEA + wall with the discrete "
                                         "runtime controller and the delay (|z| < 1)",
                         "by_structure": {s: {p: c.to_dict() for p, c in per.items()}
                                          for s, per in self.counts_sampled.items()}}
                        if self.counts_sampled else None),
            "collision": ({"sample_rate_hz": v.sampled_rate_hz, "delay_samples": v.sampled_delay_samples,
                           "ground_truth": "detector verdict of a simulated collision with a "
                                           "unilateral wall (simulation.collision settings)",
                           "by_structure": {s: {p: c.to_dict() for p, c in per.items()}
                                            for s, per in self.counts_collision.items()}}
                          if self.counts_collision else None),
            "confirmations": self.confirmations,
            "max_stiffness": self.max_stiffness,
            "cases": [c.to_dict() for c in self.cases],
            "seconds": self.seconds,
            "notes": self.notes,
        }


def validate(plant: Plant, sim: SimulationSpec, gain_convention: str = "normalized",
             q_damping: float = 1.0, confirm: bool = True, max_stiffness: bool = True,
             progress=None) -> ValidationResult:
    """Run the coupled-stability validation grid of ``sim.validation`` on ``plant``.

    ``progress(stage, done, total)``, when given, is called as each controller setting of
    the grid (stage :data:`STAGES` [0]), each confirming simulation ([1]) and each
    maximum-stiffness search ([2]) completes, and once with ``done = 0`` before each stage.

    Raises :class:`synth.errors.SpecError` (one line naming the field) before any work if a
    rate of ``sim.validation`` cannot discretise its Q filters or one of its simulations
    would be vacuous or too large (:func:`check_plan`).
    """
    t0 = time.perf_counter()
    v = sim.validation
    check_plan(sim, confirm)
    cases, counts, by_setting, sampled, coll = [], {}, {}, {}, {}
    if v.sampled or v.collision:
        from .closedloop import sampled_coupled_poles
        from ..deploy.controllers import controller_from_design
    if v.collision:
        from .simulate import simulate
        base = sim.model_dump()
        base.update(controller="runtime", sample_rate_hz=v.sampled_rate_hz,
                    delay_samples=v.sampled_delay_samples, duration_s=v.collision_duration_s)
    n_set = len(v.structures) * len(v.K_p) * len(v.K_d) * len(v.f_dob_hz)
    tick = _ticker(progress, STAGES[0], n_set)
    for label in v.structures:
        st = _structure(label, gain_convention)
        counts[label] = {"spring": Counts(), "load": Counts()}
        if v.sampled:
            sampled[label] = {"spring": Counts(), "load": Counts()}
        if v.collision:
            coll[label] = {"spring": Counts(), "load": Counts()}
        by_setting[label] = {"spring": Counts(), "load": Counts()}
        for kp, kd, fq in itertools.product(v.K_p, v.K_d, v.f_dob_hz):
            g = Gains(K_p=kp, K_d=kd, f_dob_hz=fq, K_imp=v.K_imp, B_imp=v.B_imp, q_damping=q_damping)
            d = Design(plant, st, g)
            cs_, cl_ = certify(d, "spring"), certify(d, "load")
            all_stable = True
            fx, ff = design_forms(d, exact=True), design_forms(d)
            ctrl = (controller_from_design(d, v.sampled_rate_hz, v.sampled_delay_samples)
                    if v.sampled or v.collision else None)
            for env in v.environments:
                cst = coupled_stability(d, env.stiffness_N_per_m, env.damping_Ns_per_m,
                                        exact_forms=fx, float_forms=ff, mass=env.mass_kg)
                all_stable &= cst.stable
                case = Case(label, kp, kd, fq, env.stiffness_N_per_m, env.damping_Ns_per_m,
                            env.mass_kg, cst.stable, cst.abscissa, cst.omega_dominant, cs_.passive,
                            cl_.passive, cs_.margin, cl_.margin)
                if v.collision and not env.mass_kg:
                    cfg = {**base, "collision": {**base["collision"], "unilateral": True,
                                                 "wall_stiffness_N_per_m": min(max(env.stiffness_N_per_m, 1e3), 1e8),
                                                 "wall_damping_Ns_per_m": env.damping_Ns_per_m}}
                    rc = simulate(d, cfg, scenario="collision", controller=ctrl)
                    case.collision_kind = rc.verdict.kind
                    coll[label]["spring"].add(cs_.passive, rc.verdict.stable)
                    coll[label]["load"].add(cl_.passive, rc.verdict.stable)
                if v.sampled:
                    ev = sampled_coupled_poles(d, ctrl, env.stiffness_N_per_m, env.damping_Ns_per_m,
                                               v.sampled_delay_samples, mass=env.mass_kg)
                    case.sampled_rho = float(max(abs(ev)))
                    case.sampled_stable = case.sampled_rho < 1.0
                    sampled[label]["spring"].add(cs_.passive, case.sampled_stable)
                    sampled[label]["load"].add(cl_.passive, case.sampled_stable)
                cases.append(case)
                counts[label]["spring"].add(cs_.passive, cst.stable)
                counts[label]["load"].add(cl_.passive, cst.stable)
            by_setting[label]["spring"].add(cs_.passive, all_stable)
            by_setting[label]["load"].add(cl_.passive, all_stable)
            tick()
    confirmations = (confirm_by_simulation(plant, cases, sim, gain_convention, q_damping,
                                           progress=progress) if confirm else [])
    ms = []
    if max_stiffness:
        labels = list(dict.fromkeys(["none/zero", *v.structures]))
        tick = _ticker(progress, STAGES[2], len(labels))
        for label in labels:
            st = _structure(label, gain_convention)
            d = Design(plant, st, Gains(K_p=1.0, K_d=0.01, f_dob_hz=25.0, K_imp=0.0, B_imp=0.0,
                                        q_damping=q_damping))
            ms.append(max_stable_stiffness(d, [(e.stiffness_N_per_m, e.damping_Ns_per_m, e.mass_kg)
                                               for e in v.environments]).to_dict())
            tick()
    res = ValidationResult(plant, v, cases, counts, by_setting, confirmations, ms,
                           time.perf_counter() - t0, counts_sampled=sampled, counts_collision=coll)
    load_fp = [c for c in cases if c.load_passive and not c.stable]
    if load_fp:
        res.notes.append(f"{len(load_fp)} load-port false positive(s): a passive environment "
                         f"coupled to a load-port passive SEA is unstable; this contradicts "
                         f"passivity theory and indicates a bug (see the cases)")
    return res


#: The stages :func:`validate` reports to its ``progress`` callback.
STAGES = ("coupled stability (controller settings)", "confirmation by simulation",
          "max stable stiffness")


def _ticker(progress, stage: str, total: int):
    """``tick()`` reporting one more done of ``total`` in ``stage`` (announced at 0 now)."""
    state = {"done": 0}
    if progress:
        progress(stage, 0, total)

    def tick():
        state["done"] += 1
        if progress:
            progress(stage, state["done"], total)
    return tick


def check_plan(sim: SimulationSpec, confirm: bool = True) -> None:
    """Refuse a validation whose discretisations or simulations cannot run (see
    :func:`validate`): each controller rate above twice the largest ``f_dob_hz`` of a DOB
    structure, and each simulation checked by :func:`synth.sim.simulate.check_run`."""
    from .simulate import check_run

    v = sim.validation
    pre = "simulation.validation."
    dob = any(label.split("/")[0] != "none" for label in v.structures)
    rates = []
    if v.sampled or v.collision:
        rates.append(("sampled_rate_hz", v.sampled_rate_hz))
    if confirm and v.confirm_cases > 0:
        rates.append(("confirm_sample_rate_hz", v.confirm_sample_rate_hz))
    for name, fs in rates:
        if dob and max(v.f_dob_hz) >= fs / 2:
            raise SpecError(f"{pre}{name}: {fs:g} Hz: the Q cutoff {pre}f_dob_hz = "
                            f"{max(v.f_dob_hz):g} Hz is at or above its Nyquist frequency")
    if confirm and v.confirm_cases > 0:
        for name, fs in rates:   # the confirmations run at the confirm rate (and the sampled)
            check_run(sim, fs, "collision", duration_field=pre + "confirm_duration_s",
                      rate_field=pre + name, substeps_field="1 substep", substeps=1,
                      duration_s=v.confirm_duration_s, event=(0.0, "the contact at t = 0"),
                      disturbance=False)
    if v.collision:
        check_run(sim, v.sampled_rate_hz, "collision", duration_field=pre + "collision_duration_s",
                  rate_field=pre + "sampled_rate_hz", duration_s=v.collision_duration_s)


def _pick(cases, k):
    """k cases spread over the list, half unstable and half stable where possible."""
    if k <= 0:
        return []
    uns = [c for c in cases if not c.stable]
    sta = [c for c in cases if c.stable]
    ku = min(len(uns), k // 2 if sta else k)
    ks = min(len(sta), k - ku)

    def spread(lst, m):
        if m <= 0:
            return []
        step = len(lst) / m
        return [lst[int(i * step)] for i in range(m)]
    return spread(uns, ku) + spread(sta, ks)


def confirm_by_simulation(plant: Plant, cases, sim: SimulationSpec, gain_convention="normalized",
                          q_damping=1.0, progress=None) -> list:
    """Re-decide a sample of cases by simulation (collision with a bilateral wall);
    ``progress`` as in :func:`validate` (stage :data:`STAGES` [1])."""
    from .simulate import simulate

    v = sim.validation
    out = []
    picked = _pick(cases, v.confirm_cases)
    tick = _ticker(progress, STAGES[1], len(picked))
    for c in picked:
        d = Design(plant, _structure(c.structure, gain_convention),
                   Gains(K_p=c.K_p, K_d=c.K_d, f_dob_hz=c.f_dob_hz, K_imp=v.K_imp, B_imp=v.B_imp,
                         q_damping=q_damping))
        cfg = sim.model_dump()
        cfg.update(duration_s=v.confirm_duration_s, substeps=1, controller="runtime",
                   sample_rate_hz=v.confirm_sample_rate_hz, delay_samples=0)
        cfg["collision"] = {**cfg["collision"], "wall_stiffness_N_per_m": max(c.stiffness, 1e3),
                            "wall_damping_Ns_per_m": c.damping, "unilateral": False,
                            "gap_m": 0.0, "step_time_s": 0.0}
        cfg["disturbance"] = {}
        if c.mass:
            tick()
            continue  # the simulator attaches no extra mass to the load
        r = simulate(d, cfg, scenario="collision")
        c.simulated = {"stable": r.verdict.stable, "kind": r.verdict.kind,
                       "oscillation_hz": r.verdict.oscillation_hz}
        row = {"structure": c.structure, "K_p": c.K_p, "K_d": c.K_d, "f_dob_hz": c.f_dob_hz,
               "stiffness": c.stiffness, "eigen_stable": c.stable, "abscissa": c.abscissa,
               "sim_stable": r.verdict.stable, "sim_kind": r.verdict.kind,
               "agree": r.verdict.stable == c.stable,
               "sample_rate_hz": v.confirm_sample_rate_hz}
        if c.sampled_stable is not None:
            # the sampled-data verdict against a simulation at that rate and delay
            cfg.update(sample_rate_hz=v.sampled_rate_hz, delay_samples=v.sampled_delay_samples)
            rs = simulate(d, cfg, scenario="collision")
            row.update(sampled_stable=c.sampled_stable, sampled_rho=c.sampled_rho,
                       sim_sampled_stable=rs.verdict.stable, sim_sampled_kind=rs.verdict.kind,
                       agree_sampled=rs.verdict.stable == c.sampled_stable)
        out.append(row)
        tick()
    return out


@dataclass(frozen=True)
class MaxStiffness:
    structure: str
    K: float
    eigen_max: float            # largest K_imp [N/m] with [0, K_imp] coupled-stable in every env
    worst_env_max: float        # ... against the constructed destabilising lossless environments
    spring_max: float           # kimp_interval(design, "spring").hi
    load_max: float             # kimp_interval(design, "load").hi
    environments: tuple
    gains: dict

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["environments"] = [list(e) for e in self.environments]
        for k in ("eigen_max", "worst_env_max", "spring_max", "load_max"):
            d[k + "_ratio"] = d[k] / self.K if math.isfinite(d[k]) else d[k]
        return d


def _stable_all(design: Design, envs, forms) -> bool:
    return all(routh_hurwitz(coupled_polynomial(design, e[0], e[1], exact=True, forms=forms,
                                                mass=e[2] if len(e) > 2 else 0.0))
               for e in envs)


def destabilizing_environment(design: Design, points: int = 200, forms=None, worst_omega=None):
    """A lossless passive environment that destabilises ``design``, or None.

    For each frequency w where Re Z_l(jw) < 0 (Z_l = J_l s + B_l + Z_s, the load-port
    impedance; a log grid on [1e-2, 1e5] rad/s plus ``worst_omega`` if given, e.g. the
    certificate's worst frequency),
    the reactance that cancels Im Z_l(jw) is a mass m_e = -Im Z_l/w (if Im Z_l < 0) or a
    spring K_e = w Im Z_l: the coupled loop then has Z_l + Z_e = Re Z_l < 0 at jw.  Each
    candidate is decided by the exact Routh test; the first unstable one is returned as
    ``(omega, mass_kg, stiffness_N_per_m)``.  By passivity theory none exists when the
    load port is passive; this constructs one when it is not.
    """
    from ..model.core import PortModel

    p = design.plant
    pm = PortModel.from_design(design)
    w = list(np.geomspace(1e-2, 1e5, points))
    if worst_omega is not None and math.isfinite(worst_omega) and worst_omega > 0:
        w.append(worst_omega)
    w = np.array(sorted(w))
    re = p.B_l + pm.z_spring(w).real
    i = int(np.argmin(re))                       # refine the grid minimum of Re Z_l
    if 0 < i < len(w) - 1:
        from scipy.optimize import minimize_scalar

        r = minimize_scalar(lambda lw: float(pm.z_spring(np.exp(lw)).real),
                            bounds=(math.log(w[i - 1]), math.log(w[i + 1])), method="bounded",
                            options={"xatol": 1e-10})
        w = np.sort(np.append(w, math.exp(r.x)))
    zl = 1j * w * p.J_l + p.B_l + pm.z_spring(w)
    fx = forms if forms is not None else design_forms(design, exact=True)
    for wi, z in sorted(zip(w, zl), key=lambda t: t[1].real):
        if not z.real < 0:
            break
        x = z.imag
        m, k = (-x / wi, 0.0) if x < 0 else (0.0, wi * x)
        if not routh_hurwitz(coupled_polynomial(design, k, 0.0, exact=True, forms=fx, mass=m)):
            return float(wi), float(m), float(k)
    return None


def _scan_bisect(ok, grid, rel_tol):
    """Upper end of the last run of ``ok`` on ``[0] + grid``, refined by bisection towards
    the next (failing) grid point; inf if the last grid point is ok, nan if none is."""
    pts = [0.0] + list(grid)
    flags = [ok(k) for k in pts]
    if not any(flags):
        return math.nan
    i = max(j for j, f in enumerate(flags) if f)
    if i == len(pts) - 1:
        return math.inf
    lo, hi = pts[i], pts[i + 1]
    while hi - lo > rel_tol * hi:
        mid = 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo


def max_stable_stiffness(design: Design, envs, ratio_max: float = 20.0,
                         rel_tol: float = 1e-4) -> MaxStiffness:
    """Largest K_imp at which the design is coupled-stable with every environment.

    ``eigen_max``: with every configured environment ``envs`` ((K_e, B_e[, m_e]) tuples);
    ``worst_env_max``: in addition with every lossless environment that
    :func:`destabilizing_environment` constructs (a mass or spring resonating where
    Re Z_l < 0), i.e. the simulation counterpart of the load-port bound.  Both scan
    K_imp/K on a log grid (0 and 1e-3 .. ``ratio_max``, 121 points), take the last stable
    grid point and bisect towards the next one to ``rel_tol``; ``inf`` if the last grid
    point is stable (not extrapolated), ``nan`` if none is.
    """
    K = design.plant.K
    fx = design_forms(design, exact=True)   # independent of K_imp
    grid = [K * 10 ** (-3 + i * (math.log10(ratio_max) + 3) / 120) for i in range(121)]
    eig = _scan_bisect(lambda k: _stable_all(design.with_gains(K_imp=k), envs, fx), grid, rel_tol)
    worst = _scan_bisect(lambda k: destabilizing_environment(design.with_gains(K_imp=k), forms=fx) is None
                         and _stable_all(design.with_gains(K_imp=k), envs, fx), grid, rel_tol)
    ks, kl = kimp_interval(design, "spring"), kimp_interval(design, "load")
    g = design.gains
    return MaxStiffness(design.structure.label, K, eig, worst, ks.hi if ks.feasible else math.nan,
                        kl.hi if kl.feasible else math.nan, tuple(tuple(e) for e in envs),
                        {"K_p": g.K_p, "K_d": g.K_d, "f_dob_hz": g.f_dob_hz, "B_imp": g.B_imp})

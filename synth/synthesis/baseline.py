"""Reference global search: scipy's differential evolution over the same box.

Used by the tests and ``benchmarks/bench_synthesis.py`` to check that the NLP's
certified optimum is global.  For fixed gains other than K_imp the best K_imp is the
upper end of the feasible interval, so DE searches only the other free gains; each
evaluation uses the dense-grid estimate of that end (an over-estimate of the exact
end, so the baseline is, if anything, optimistic), and DE's winner is then polished
and certified exactly like the NLP's.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import differential_evolution

from ..model.core import Structure
from ..spec.problem import ProblemSpec
from ..certification.certify import certify
from .synthesize import numeric_kimp_hi, polish, Problem, Scaling, FREE_PARAMS


@dataclass(frozen=True)
class BaselineResult:
    objective: float           # certified objective of DE's winner (rendered [N/m] or K_imp)
    optimistic: float          # DE's own (grid-estimate) best objective
    gains: dict
    evaluations: int
    seconds: float


def de_optimum(spec: ProblemSpec, structure: Structure, port: str, objective: str,
               seed: int = 0, maxiter: int = 60, popsize: int = 12) -> BaselineResult | None:
    t0 = time.perf_counter()
    plant = spec.plant_model
    c = spec.controller
    free = [n for n in FREE_PARAMS if not c.bound(n).fixed]
    if structure.architecture == "none" and "f_dob_hz" in free:
        free.remove("f_dob_hz")
    fixed = {n: c.bound(n).lo for n in FREE_PARAMS if n not in free}
    fixed["q_damping"] = c.q_damping
    if structure.architecture == "none":
        fixed["f_dob_hz"] = c.f_dob_hz.lo
    scaling = Scaling.build(free, {n: (c.bound(n).lo, c.bound(n).hi) for n in free}, plant)
    prob = Problem(plant, structure, fixed, scaling, port, objective, spec.safety.margin,
                    spec.solver.name, {})
    k = scaling.names.index("K_imp")
    zl, zu = scaling.z_bounds()
    others = [i for i in range(len(free)) if i != k]
    n_eval = 0

    def value(y):
        nonlocal n_eval
        n_eval += 1
        z = np.zeros(len(free))
        z[others] = y
        vals = prob.params(list(z))
        d = prob.design(vals)
        hi = numeric_kimp_hi(prob, d)
        if not math.isfinite(hi):
            return 1e3  # infeasible here
        hi = min(hi, c.K_imp.hi)
        from ..model.core import PortModel
        r = PortModel.from_design(d.with_gains(K_imp=1.0)).rendered_ratio_per_kimp
        obj = hi * r if objective == "rendered_stiffness" else hi
        return -obj / plant.K

    bounds = [(zl[i], zu[i]) for i in others]
    res = differential_evolution(value, bounds, seed=seed, maxiter=maxiter, popsize=popsize,
                                 tol=1e-10, polish=True, init="sobol")
    z = np.zeros(len(free))
    z[others] = res.x
    pol = polish(prob, spec, z)
    if pol is None:
        return None
    obj, design, _, _ = pol
    if not certify(design, prob.port, spec.safety.margin).passive:
        return None
    g = design.gains
    return BaselineResult(obj, -res.fun * plant.K, {"K_p": g.K_p, "K_d": g.K_d, "f_dob_hz": g.f_dob_hz,
                                                   "K_imp": g.K_imp}, n_eval,
                          time.perf_counter() - t0)

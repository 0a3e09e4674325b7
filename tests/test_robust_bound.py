"""The robust result's optimality certificate (synth.certification.robust_bound,
synth.synthesis.robust.with_robust_bound): the least rendered stiffness over the set,
proved, and the upper bound of the robust objective.

Second methods: the rendered stiffness of sampled plants of the set (floats, PortModel),
and independent designs certified at every scenario plant (the bound must not undercut
any of them)."""
from __future__ import annotations

from dataclasses import replace
import math
from pathlib import Path

import numpy as np
import pytest

from synth.certification import robust_bound
from synth.certification.robust_bound import worst_rendered_stiffness
from synth.model.core import Design, Gains, PortModel, Structure
from synth.spec.problem import PLANT_SET_PARAMS, load_spec

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "problems" / "robust_example.yaml"
STRUCTS = [("none", "zero"), ("none", "proposed"), ("dobm", "zero"), ("dobm", "proposed"),
           ("dobt", "zero"), ("dobt", "original"), ("dobt", "proposed")]


def _plants(pset, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        kw = {k: float(lo if lo == hi else rng.uniform(lo, hi))
              for k, (lo, hi) in ((k, pset.box[k]) for k in PLANT_SET_PARAMS)}
        kw.update({k: float(rng.uniform(*pset.box[k])) for k in ("Jh_m", "Bh_m")
                   if pset.box[k][0] < pset.box[k][1]})
        out.append(replace(pset.nominal, **kw))
    return out


@pytest.mark.parametrize("arch,ff", STRUCTS)
def test_worst_rendered_stiffness_is_below_every_sampled_plant(arch, ff):
    """The proven least stiffness is at most the float stiffness of 60 sampled plants of
    the set (and, where the exact path finds it plant-independent, equal to them)."""
    s = load_spec(EXAMPLE)
    d = Design(s.plant_model, Structure(arch, ff), Gains(2.3, 0.04, 37.0, 1.1e5, 0.0, 1.0))
    w = worst_rendered_stiffness(d, s.plant_set)
    vals = [PortModel.from_design(replace(d, plant=p)).rendered_stiffness
            for p in _plants(s.plant_set, 60, 11)]
    assert w.proven and w.lower <= min(vals)
    assert w.lower >= min(vals) * (1 - 1e-9)   # plant-independent here: exact path


@pytest.mark.parametrize("arch,ff", [("none", "zero"), ("dobm", "proposed")])
def test_branch_and_bound_path_brackets_the_minimum(arch, ff, monkeypatch):
    """With the exact path switched off, the interval branch-and-bound's lower bound is
    still below every sampled plant and within 1e-3 of them (its own upper end is a plant
    of the set)."""
    monkeypatch.setattr(robust_bound, "_constant_ratio", lambda *a: None)
    s = load_spec(EXAMPLE)
    d = Design(s.plant_model, Structure(arch, ff), Gains(2.3, 0.04, 37.0, 1.1e5, 0.0, 1.0))
    w = worst_rendered_stiffness(d, s.plant_set, max_boxes=60)
    vals = [PortModel.from_design(replace(d, plant=p)).rendered_stiffness
            for p in _plants(s.plant_set, 40, 5)]
    assert w.boxes > 1 and w.lower <= min(vals) and w.lower <= w.upper
    assert w.lower >= min(vals) * (1 - 1e-3)


def test_robust_bound_is_above_the_result_and_independent_designs():
    """The robust optimum's upper bound U (joint over the scenario plants): at least the
    certified robust value, and at least the rendered stiffness of 25 independent designs
    passive at every scenario (random K_p, K_d in the box, K_imp the least upper end of the
    scenarios' exact passive K_imp intervals, each design certified at every scenario);
    the gap is (U - value)/U."""
    from synth.certification.certify import certify
    from synth.certification.interval import kimp_interval
    from synth.synthesis.robust import robust_synthesize_structure, with_robust_bound

    s = load_spec(EXAMPLE)
    st = Structure("none", "proposed")
    r = with_robust_bound(s, robust_synthesize_structure(s, st))
    assert r.ok and r.bound is not None and math.isfinite(r.upper_bound)
    assert r.upper_bound >= r.value
    assert r.gap == pytest.approx((r.upper_bound - r.value) / r.upper_bound)
    d = r.to_dict()
    assert d["upper_bound"] == r.upper_bound and d["worst_rendered_stiffness_proven"] == r.worst.lower
    plants = [replace(s.plant_model, **sc) for sc in r.scenarios]
    c = s.controller
    rng = np.random.default_rng(2)
    checked = 0
    for _ in range(25):
        g = Gains(float(np.exp(rng.uniform(np.log(c.K_p.lo), np.log(c.K_p.hi)))),
                  float(rng.uniform(c.K_d.lo, c.K_d.hi)), c.f_dob_hz.lo, 0.0, 0.0, c.q_damping)
        ivs = [kimp_interval(Design(p, st, g), "load", s.safety.margin) for p in plants]
        if not all(iv.feasible for iv in ivs):
            continue
        k = min(min(iv.hi for iv in ivs), c.K_imp.hi)
        if k < max(iv.lo for iv in ivs):
            continue
        d = Design(s.plant_model, st, g).with_gains(K_imp=k * (1 - 1e-9))
        if not all(certify(replace(d, plant=p), "load", s.safety.margin).passive for p in plants):
            continue
        checked += 1
        assert PortModel.from_design(d).rendered_stiffness <= r.upper_bound
    assert checked >= 10

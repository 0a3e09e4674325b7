"""The robust result's optimality certificate (synth.certification.robust_bound,
synth.synthesis.robust.with_robust_bound): the least rendered stiffness over the set,
proved, and the upper bound of the robust objective.

Second methods: the rendered stiffness of sampled plants of the set (floats, PortModel),
and an independent certified design (non-robust synthesis at the bound's plant p*, which
every robust design must not beat, and which the bound must not undercut)."""
from __future__ import annotations

from dataclasses import replace
import math
from pathlib import Path

import numpy as np
import pytest

from synth.certification import robust_bound
from synth.certification.robust_bound import worst_rendered_stiffness
from synth.model.core import Design, Gains, PortModel, Structure
from synth.spec.problem import PLANT_SET_PARAMS, load_spec, spec_from_dict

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


def test_robust_bound_is_above_the_result_and_an_independent_design():
    """The robust optimum's upper bound U: at least the certified robust value, and at
    least the certified non-robust optimum at the bound's plant p* (a design passive at
    p*; U bounds every such design); the gap is (U - value)/U."""
    from synth.synthesis.robust import robust_synthesize_structure, with_robust_bound
    from synth.synthesis.synthesize import synthesize_structure

    s = load_spec(EXAMPLE)
    st = Structure("none", "proposed")
    r = with_robust_bound(s, robust_synthesize_structure(s, st))
    assert r.ok and r.bound is not None and math.isfinite(r.upper_bound)
    assert r.upper_bound >= r.value
    assert r.gap == pytest.approx((r.upper_bound - r.value) / r.upper_bound)
    d = r.to_dict()
    assert d["upper_bound"] == r.upper_bound and d["worst_rendered_stiffness_proven"] == r.worst.lower
    p_star = replace(s.plant_model, **r.bound_plant)
    data = s.model_dump(exclude={"source_hash"})
    data["plant"] = {k: getattr(p_star, k) for k in ("J_m", "B_m", "J_l", "B_l", "K", "N")}
    data["plant"]["nominal"] = {"J_m": p_star.Jh_m, "B_m": p_star.Bh_m}
    data.pop("robust", None)
    for k in ("K_p", "K_d", "f_dob_hz", "K_imp", "B_imp"):
        b = data["controller"][k]
        data["controller"][k] = [b["lo"], b["hi"]] if isinstance(b, dict) else b
    point = spec_from_dict(data)
    assert not point.plant.uncertain and point.plant_model == p_star
    ours = synthesize_structure(point, st, "load", "rendered_stiffness", bound_time=None)
    assert ours.status == "certified"
    assert ours.rendered_stiffness <= r.upper_bound * (1 + 1e-12)
    assert r.value <= ours.rendered_stiffness * (1 + 1e-9)   # robust costs stiffness

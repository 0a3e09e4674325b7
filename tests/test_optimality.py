"""The optimality certificate (synth.certification.bound): the upper bound U on the
objective over the gain box is checked against two independent searches that only ever
find certified designs (a dense grid with the exact K_imp interval at every point, and
scipy's differential evolution with the exact polish and certificate), on boxes where the
branch-and-bound closes the gap (so a bound too low would show), and on random plants."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from tests.fixtures import ROOT
from synth.certification.bound import optimality_bound
from synth.certification.interval import kimp_interval
from synth.model.core import Design, Gains, Plant, Structure
from synth.spec.problem import load_spec, spec_from_dict
from synth.synthesis.baseline import de_optimum
from synth.synthesis.synthesize import synthesize_structure

PAPER = ROOT / "problems" / "rfsea_icra2020_continuous.yaml"


def _spec(**controller):
    from synth.spec.problem import parse_yaml_text

    data = parse_yaml_text(PAPER.read_text())
    data["controller"].update(controller)
    return spec_from_dict(data)


def _exact_objective(plant, structure, g: dict, port: str, k_hi: float, objective: str):
    """Objective of the best certified K_imp for the other gains (exact interval), or None."""
    d = Design(plant, structure, Gains(K_p=g["K_p"], K_d=g["K_d"], f_dob_hz=g["f_dob_hz"],
                                       K_imp=0.0, B_imp=0.0, q_damping=1.0))
    iv = kimp_interval(d, port, 0.0)
    if not iv.feasible:
        return None
    k = min(iv.hi, k_hi)
    if k < iv.lo:
        return None
    return k * abs(iv.ratio) if objective == "rendered_stiffness" else k


def _grid_max(spec, structure, port, objective, n=None):
    c = spec.controller
    n = n or (9 if structure.architecture == "none" else 5)
    axes = {name: (np.geomspace(c.bound(name).lo, c.bound(name).hi, n) if not c.bound(name).fixed
                   else [c.bound(name).lo]) for name in ("K_p", "K_d", "f_dob_hz")}
    if structure.architecture == "none":
        axes["f_dob_hz"] = [c.f_dob_hz.lo]
    best = 0.0
    for kp in axes["K_p"]:
        for kd in axes["K_d"]:
            for f in axes["f_dob_hz"]:
                v = _exact_objective(spec.plant_model, structure,
                                     {"K_p": float(kp), "K_d": float(kd), "f_dob_hz": float(f)},
                                     port, c.K_imp.hi, objective)
                if v is not None:
                    best = max(best, v)
    return best


CASES = [
    # (structure, port, objective, controller box): boxes on which the gap closes in seconds
    (Structure("none", "zero"), "load", "rendered_stiffness", {}),
    (Structure("none", "proposed"), "load", "rendered_stiffness", {}),
    (Structure("none", "proposed"), "load", "k_imp", {}),
    (Structure("dobm", "proposed"), "load", "rendered_stiffness",
     {"K_p": [1.5, 2.5], "K_d": [0.08, 0.1], "f_dob_hz": [10.0, 12.0]}),
    # the whole paper box (the Bernstein form closes these; the natural and centred
    # forms alone left DOBt at U/K = 49.8, gap 0.987, after 50 boxes)
    (Structure("dobm", "zero"), "load", "rendered_stiffness", {}),
    (Structure("dobt", "zero"), "load", "rendered_stiffness", {}),
]


@pytest.mark.parametrize("structure,port,objective,box", CASES,
                         ids=[f"{c[0].label}-{c[1]}-{c[2]}" for c in CASES])
def test_bound_above_grid_and_certified_optimum_and_closes(structure, port, objective, box):
    spec = _spec(**box)
    r = synthesize_structure(spec, structure, port, objective, bound_time=60.0,
                             bound_boxes=20000)
    assert r.status == "certified" and r.bound is not None
    value = r.rendered_stiffness if objective == "rendered_stiffness" else r.design.gains.K_imp
    assert r.upper_bound >= value
    assert r.gap == pytest.approx((r.upper_bound - value) / r.upper_bound)
    assert r.gap <= 1e-3, r.bound        # the gap target is reached on these boxes
    grid = _grid_max(spec, structure, port, objective)
    assert grid > 0 and r.upper_bound >= grid
    d = r.to_dict()
    assert d["upper_bound"] == r.upper_bound and d["gap"] == r.gap


@pytest.mark.slow
@pytest.mark.parametrize("structure,box", [
    (Structure("none", "proposed"), {}),
    (Structure("dobm", "proposed"), {"K_p": [1.5, 2.5], "K_d": [0.08, 0.1], "f_dob_hz": [10.0, 12.0]}),
    (Structure("dobt", "zero"), {"K_p": [0.5, 2.0], "K_d": [0.05, 0.1], "f_dob_hz": [10.0, 20.0]}),
    (Structure("dobt", "original"), {"K_p": [3.0, 6.0], "K_d": [0.05, 0.1], "f_dob_hz": [50.0, 100.0]}),
])
def test_bound_above_differential_evolution(structure, box):
    """DE with the exact polish and certificate is a second, independent search."""
    spec = _spec(**box)
    r = synthesize_structure(spec, structure, "load", "rendered_stiffness", bound_time=60.0,
                             bound_boxes=20000)
    de = de_optimum(spec, structure, "load", "rendered_stiffness", seed=3, maxiter=30)
    assert de is not None and r.bound is not None
    assert r.upper_bound >= de.objective
    assert r.upper_bound >= r.rendered_stiffness


def test_box_budget_makes_the_bound_reproducible():
    """The default limit is a box budget, not a clock: two runs give the same bound and gap
    (a sweep's resumed rows equal its first ones), and the reason names the budget."""
    spec = load_spec(PAPER)
    rs = [synthesize_structure(spec, Structure("dobm", "zero"), "load", "rendered_stiffness",
                               bound_boxes=12) for _ in range(2)]
    assert all(r.status == "certified" and r.bound is not None for r in rs)
    assert rs[0].bound.reason == "budget of 12 boxes spent"
    assert (rs[0].upper_bound, rs[0].gap, rs[0].bound.boxes) == \
        (rs[1].upper_bound, rs[1].gap, rs[1].bound.boxes)
    assert rs[0].upper_bound >= rs[0].rendered_stiffness


def test_stall_rule_projects_the_last_boxes_rate_over_the_budget_left():
    """The stall rule, S = bound.STALL_BOXES, budget 4 S: with the excess (U - value)/U
    going from 8.1e-3 to 8.0e-3 over S boxes, the 2 S boxes left would reach 7.8e-3, above a
    1e-3 target: stalled.  From 5e-3 to 2e-3 they would reach -4e-3: not stalled.  Nothing
    recorded S boxes back: never stalled."""
    from synth.certification.bound import STALL_BOXES as S, _stalled

    slow, fast = {}, {}
    assert not _stalled(slow, S, 8.1e-3, 1e-3, 4 * S)       # nothing S boxes back yet
    assert _stalled(slow, 2 * S, 8.0e-3, 1e-3, 4 * S)
    assert not _stalled(fast, S, 5e-3, 1e-3, 4 * S)
    assert not _stalled(fast, 2 * S, 2e-3, 1e-3, 4 * S)
    assert not _stalled({}, 5 * S, math.inf, 1e-3, 4 * S)


def test_time_limit_reports_the_gap_reached():
    # 0.1 s: the bound reaches its gap target here in about 0.45 s (45 boxes, after the
    # earlier tests warmed up the process), so the time limit is what stops it
    spec = load_spec(PAPER)
    r = synthesize_structure(spec, Structure("dobm", "zero"), "load", "rendered_stiffness",
                             bound_time=0.1, bound_boxes=20000)
    assert r.status == "certified" and r.bound is not None
    assert r.bound.reason.startswith("time limit")
    assert r.upper_bound >= r.rendered_stiffness and 0 <= r.gap <= 1


def test_a_bound_below_a_certified_design_is_impossible():
    """The incumbent given to the branch-and-bound is only used to discard boxes: with an
    incumbent far below the optimum the bound stays above the certified design."""
    spec = load_spec(PAPER)
    st_ = Structure("none", "zero")
    r = synthesize_structure(spec, st_, "load", "rendered_stiffness", bound_time=None)
    box = {"K_p": (0.1, 10.0), "K_d": (0.01, 0.1), "f_dob_hz": (10.0, 10.0), "K_imp": (0.0, 1e7),
           "B_imp": (0.0, 0.0), "q_damping": (1.0, 1.0)}
    b = optimality_bound(spec.plant_model, st_, box, "load", 0.0, "rendered_stiffness",
                         0.5 * r.rendered_stiffness, time_limit=5.0)
    assert b.upper >= r.rendered_stiffness


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scale=st.floats(0.1, 10.0), kscale=st.floats(0.2, 5.0), bl=st.floats(20.0, 300.0),
       seed=st.integers(0, 3))
def test_bound_sound_on_random_plants(scale, kscale, bl, seed):
    """Random no-DOB plants (inertia, damping, stiffness, load damping scaled): U is above
    every exact grid point of the box and above the synthesised optimum."""
    plant = Plant(J_m=6.4e-6 * scale, B_m=6.0e-5 * scale, J_l=7.0, B_l=bl, K=141350.0 * kscale,
                  N=1.2732366e-4)
    structure = Structure(("none", "none", "none", "none")[seed], ("zero", "proposed", "zero", "proposed")[seed])
    box = {"K_p": (0.5, 5.0), "K_d": (0.02, 0.1), "f_dob_hz": (10.0, 10.0),
           "K_imp": (0.0, 1e7), "B_imp": (0.0, 0.0), "q_damping": (1.0, 1.0)}
    grid = 0.0
    for kp in np.geomspace(0.5, 5.0, 7):
        for kd in np.geomspace(0.02, 0.1, 7):
            v = _exact_objective(plant, structure, {"K_p": float(kp), "K_d": float(kd),
                                                    "f_dob_hz": 10.0}, "load", 1e7,
                                 "rendered_stiffness")
            if v is not None:
                grid = max(grid, v)
    b = optimality_bound(plant, structure, box, "load", 0.0, "rendered_stiffness", grid,
                         time_limit=10.0)
    assert b.upper >= grid
    assert math.isfinite(b.upper) or b.reason != "gap target reached"


def test_narrow_feasible_region_is_found_from_the_bound_boxes(monkeypatch):
    """DOBt with C_ff = 0 at the spring port on a rotary plant (benchmarks/specs/
    rotary_narrow.yaml): passive only for K_p in [0.28067, 0.28099] of the box
    [0.2806737, 3], with a K_imp interval at most 0.1 % wide.  The one start misses it
    (shown with the seeding switched off); the search seeded from the branch-and-bound's
    boxes finds it, and the exact certificate holds."""
    from synth.certification.certify import certify
    from synth.synthesis import synthesize as S

    spec = load_spec(ROOT / "benchmarks" / "specs" / "rotary_narrow.yaml")
    st_ = Structure("dobt", "zero")
    iv = kimp_interval(Design(spec.plant_model, st_, Gains(K_p=0.2806737, K_d=0.01, f_dob_hz=10.0,
                                                           K_imp=0.0, B_imp=0.0, q_damping=1.0)),
                       "spring", 0.0)
    assert iv.feasible and (iv.hi - iv.lo) / iv.hi < 1.1e-3   # the region is that narrow
    monkeypatch.setattr(S, "_seed_from_bound", lambda *a, **k: None)
    monkeypatch.setattr(S, "prove_infeasible", lambda *a, **k: S.InfeasibilityProof(
        False, 0, 0.0, "not proven (skipped in this test)"))
    old = synthesize_structure(spec, st_, "spring", "k_imp", bound_time=None)
    assert old.status != "certified"
    monkeypatch.undo()
    r = synthesize_structure(spec, st_, "spring", "k_imp", bound_time=None)
    assert r.status == "certified", r.message
    assert "branch-and-bound" in r.message
    assert certify(r.design, "spring").passive
    assert 0.28067 <= r.design.gains.K_p <= 0.281


def test_first_order_check_continues_from_a_free_bound():
    """A certified point with K_d at its lower bound where a larger K_d is better (none/zero
    on the paper box: the optimum has K_d at its upper bound) is not returned as is: the
    check finds the improving direction and continues to a higher certified design."""
    from dataclasses import replace

    from synth.certification.certify import certify
    from synth.synthesis.synthesize import first_order_check

    spec = load_spec(PAPER)
    st_ = Structure("none", "zero")
    r = synthesize_structure(spec, st_, "load", "rendered_stiffness", bound_time=None)
    assert r.first_order.startswith("no improving")          # the optimum passes the check
    low = kimp_interval(r.design.with_gains(K_d=0.01), "load", 0.0)
    bad_design = r.design.with_gains(K_d=0.01, K_imp=low.hi)
    bad = replace(r, design=bad_design, certificate=certify(bad_design, "load"),
                  rendered_stiffness=low.hi * low.ratio, first_order="")
    assert bad.certificate.passive and bad.rendered_stiffness < r.rendered_stiffness
    out = first_order_check(spec, bad)
    assert "K_d" in out.first_order and "continued" in out.first_order
    assert out.design.gains.K_d > 0.01
    assert out.rendered_stiffness > bad.rendered_stiffness * (1 + 1e-4)
    assert certify(out.design, "load").passive


# ---------------------------------------------------------------- the Bernstein form
def test_bernstein_coefficients_enclose_the_range_and_equal_the_vertices():
    """The exact Bernstein coefficients of random polynomials in three variables: the
    corner coefficients are the polynomial's values at the unit box's vertices and every
    value at 300 random rational points lies between the smallest and largest coefficient
    (a wrong transform matrix, axis or degree breaks one or the other)."""
    import itertools
    import random

    from flint import fmpq, fmpq_mpoly_ctx

    from synth.certification.bound import bernstein as _bernstein

    ctx = fmpq_mpoly_ctx.get(("a", "b", "c"), "lex")
    rnd = random.Random(7)
    for _ in range(12):
        terms = {(rnd.randint(0, 3), rnd.randint(0, 2), rnd.randint(0, 4)):
                 fmpq(rnd.randint(-9, 9), rnd.randint(1, 5)) for _ in range(8)}
        Q = ctx.from_dict(terms)
        n = tuple(int(d) + e for d, e in zip(Q.degrees(), (0, 1, 0)))   # one degree elevated
        B = _bernstein(Q, n)
        assert B.shape == tuple(d + 1 for d in n)
        for v in itertools.product((0, 1), repeat=3):
            assert B[tuple(n[j] * v[j] for j in range(3))] == Q(*[fmpq(x) for x in v])
        lo, hi = min(B.flat), max(B.flat)
        for _ in range(300):
            val = Q(*[fmpq(rnd.randint(0, 997), 997) for _ in range(3)])
            assert lo <= val <= hi


def _dob_box(**over):
    box = {"K_p": (0.1, 10.0), "K_d": (0.01, 0.1), "f_dob_hz": (10.0, 100.0),
           "K_imp": (0.0, 1e7), "B_imp": (0.0, 0.0), "q_damping": (1.0, 1.0)}
    box.update(over)
    return box


@pytest.mark.parametrize("structure,over", [
    (Structure("dobt", "zero"), {"K_p": (0.5, 2.0), "K_d": (0.05, 0.1), "f_dob_hz": (10.0, 20.0)}),
    (Structure("dobm", "zero"), {"K_p": (5.0, 10.0), "K_d": (0.05, 0.1), "f_dob_hz": (50.0, 100.0)}),
])
def test_bound_without_incumbent_above_dense_grid_on_dob_boxes(structure, over):
    """No incumbent (value 0: no box is discarded for being below one), 40 boxes: U is
    above the best exact design of a 7^3 grid of the box (exact K_imp interval at each
    point), and within 2 % of it (the bound is tight enough to be wrong if it were)."""
    spec = load_spec(PAPER)
    box = _dob_box(**over)
    b = optimality_bound(spec.plant_model, structure, box, "load", 0.0, "rendered_stiffness",
                         0.0, max_boxes=40, time_limit=None)
    grid = 0.0
    for kp in np.geomspace(*box["K_p"], 7):
        for kd in np.geomspace(*box["K_d"], 7):
            for f in np.geomspace(*box["f_dob_hz"], 7):
                v = _exact_objective(spec.plant_model, structure,
                                     {"K_p": float(kp), "K_d": float(kd), "f_dob_hz": float(f)},
                                     "load", 1e7, "rendered_stiffness")
                grid = max(grid, v or 0.0)
    assert grid > 0
    assert b.upper >= grid, (b.upper, grid)
    assert b.upper <= 1.02 * grid, (b.upper, grid)


@pytest.mark.parametrize("label", ["dobt/zero", "dobm/zero", "none/proposed"])
def test_designs_above_a_box_bound_are_rejected_by_certify(label):
    """The necessary condition a box's bound t stands for (P(x_i) >= 0 at its frequencies
    forces the objective <= t on the box), checked against the exact certificate: on a small
    box around the certified optimum, t >= the optimum, and at the box's centre and corners
    the design with K_imp a hair above t / ratio is rejected by certify (real part), while
    the exact K_imp interval's top there gives an objective <= t."""
    import itertools

    from synth.certification.bound import _Bounder, _dedupe
    from synth.certification.certify import certify

    spec = load_spec(PAPER)
    st_ = Structure(*label.split("/"))
    r = synthesize_structure(spec, st_, "load", "rendered_stiffness", bound_time=None)
    g = r.design.gains
    box = _dob_box(K_p=(0.97 * g.K_p, g.K_p), K_d=(0.97 * g.K_d, g.K_d),
                   f_dob_hz=(g.f_dob_hz, 1.03 * g.f_dob_hz))
    if st_.architecture == "none":
        box["f_dob_hz"] = (g.f_dob_hz, g.f_dob_hz)
    bd = _Bounder(spec.plant_model, st_, box, "load", 0.0, "rendered_stiffness")
    w = r.certificate.worst_omega
    t = bd.bound(box, _dedupe(bd.candidates(box) + [w * w]))[0]
    assert math.isfinite(t) and t >= r.rendered_stiffness
    assert t <= 1.05 * r.rendered_stiffness          # a real bound, not the K_imp cap
    for kp, kd, f in itertools.product(box["K_p"], box["K_d"], box["f_dob_hz"]):
        d = r.design.with_gains(K_p=kp, K_d=kd, f_dob_hz=f, K_imp=1.0)
        iv = kimp_interval(d, "load", 0.0)
        assert iv.feasible and iv.hi * iv.ratio <= t
        above = d.with_gains(K_imp=t / iv.ratio * (1 + 1e-9))
        cert = certify(above, "load")
        assert not cert.passive and not cert.real_part_ok, cert


def test_relaxation_is_named_and_sampled_bounds_need_the_continuous_certificate():
    """U bounds the continuous relaxation; on a sampled-data spec with_bound adds the
    sampled-data necessary condition and says so, and gives no bound to a result whose
    continuous certificate does not pass (it would not be in the set U bounds).  (The
    continuous optimum r is not sampled-data feasible, so U is not compared with it here:
    tests/test_sampled_bound.py checks U against sampled-certified designs.)"""
    from dataclasses import replace

    from synth.certification.bound import RELAXATION, SAMPLED_NOTE
    from synth.synthesis.synthesize import with_bound

    spec = load_spec(PAPER)
    st_ = Structure("none", "zero")
    r = synthesize_structure(spec, st_, "load", "rendered_stiffness", bound_time=None)
    cont = with_bound(spec, r, 30.0, max_boxes=5)
    assert cont.bound.relaxation == RELAXATION and "stability" in RELAXATION
    assert cont.to_dict()["optimality_bound"]["relaxation"] == RELAXATION
    sampled = load_spec(ROOT / "problems" / "rfsea_icra2020.yaml")
    assert sampled.export.sample_rate_hz
    s = with_bound(sampled, r, 30.0, max_boxes=5)
    assert s.bound.relaxation.startswith(RELAXATION + "; and the sampled-data necessary")
    assert s.bound.relaxation.endswith(SAMPLED_NOTE) and "1000 Hz" in s.bound.relaxation
    failing = replace(r, certificate=replace(r.certificate, passive=False))
    assert with_bound(sampled, failing, 30.0, max_boxes=5).bound is None


def test_natural_and_centred_forms_still_bound_where_bernstein_proves_nothing(monkeypatch):
    """With the Bernstein form switched off (it proves no frequency) the bound falls back to
    the natural and centred forms: still finite and above the certified optimum and the
    exact grid (none/zero on the paper box), and looser than with the Bernstein form."""
    from synth.certification.bound import _Bounder

    spec = load_spec(PAPER)
    st_ = Structure("none", "zero")
    r = synthesize_structure(spec, st_, "load", "rendered_stiffness", bound_time=None)
    box = {"K_p": (0.1, 10.0), "K_d": (0.01, 0.1), "f_dob_hz": (10.0, 10.0), "K_imp": (0.0, 1e7),
           "B_imp": (0.0, 0.0), "q_damping": (1.0, 1.0)}
    args = (spec.plant_model, st_, box, "load", 0.0, "rendered_stiffness", r.rendered_stiffness)
    with_bern = optimality_bound(*args, max_boxes=12, time_limit=None)
    monkeypatch.setattr(_Bounder, "_bern_t", lambda self, *a, **k: math.inf)
    without = optimality_bound(*args, max_boxes=12, time_limit=None)
    grid = _grid_max(spec, st_, "load", "rendered_stiffness")
    assert math.isfinite(without.upper) and without.upper >= max(grid, r.rendered_stiffness)
    assert with_bern.upper >= max(grid, r.rendered_stiffness)
    assert without.upper > with_bern.upper


def test_relaxed_value_discards_and_stops_soundly():
    """A relaxation design above the incumbent (the sampled-data case) is only used to
    discard boxes and to stop: U >= it and >= the exact grid, the gap is against the
    incumbent, and the search stops once U is within the gap target of it.  A relaxed
    value above every design (no design reaches it) comes back as U itself: still an
    upper bound, never below a design."""
    spec = load_spec(PAPER)
    st_ = Structure("none", "zero")
    r = synthesize_structure(spec, st_, "load", "rendered_stiffness", bound_time=None)
    box = {"K_p": (0.1, 10.0), "K_d": (0.01, 0.1), "f_dob_hz": (10.0, 10.0), "K_imp": (0.0, 1e7),
           "B_imp": (0.0, 0.0), "q_damping": (1.0, 1.0)}
    v = 0.99 * r.rendered_stiffness
    b = optimality_bound(spec.plant_model, st_, box, "load", 0.0, "rendered_stiffness", v,
                         relaxed_value=r.rendered_stiffness, max_boxes=200, time_limit=None)
    grid = _grid_max(spec, st_, "load", "rendered_stiffness")
    assert b.upper >= max(grid, r.rendered_stiffness)
    assert b.reason.startswith("the relaxation's gap target")
    assert b.upper - r.rendered_stiffness <= 1e-3 * b.upper
    assert b.gap == pytest.approx((b.upper - v) / b.upper) and b.gap > 0.009
    high = optimality_bound(spec.plant_model, st_, box, "load", 0.0, "rendered_stiffness", v,
                            relaxed_value=1.5 * r.rendered_stiffness, max_boxes=20, time_limit=None)
    assert high.upper == 1.5 * r.rendered_stiffness


def test_surrogate_of_two_binding_frequencies_is_sound_and_tighter():
    """A box of the ball-screw SEA's dobt/zero (benchmarks/specs) where K_imp binds at
    w ~ 28 rad/s at most points and at w ~ 124 rad/s at the others: the best single
    frequency bounds the box at about 1.229 K, while the exact K_imp interval at 300
    random points of the box gives at most about 1.161 K.  The surrogate of the two binding
    frequencies (any weights >= 0: every passive design meets both) must stay above every
    sampled design's exact objective and come below the single-frequency bound."""
    import itertools

    from synth.certification.bound import _Bounder

    spec = load_spec(ROOT / "benchmarks" / "specs" / "ballscrew_sea.yaml")
    st_ = Structure("dobt", "zero")
    box = {"K_p": (5.232991146814946, 5.829415347136073),
           "K_d": (0.06493816315762113, 0.08058421877614819),
           "f_dob_hz": (5.623413251903491, 8.659643233600654), "K_imp": (0.0, 5.0e6),
           "B_imp": (0.0, 0.0), "q_damping": (1.0, 1.0)}
    bd = _Bounder(spec.plant_model, st_, box, "load", 0.0, "rendered_stiffness")
    bern = bd._forms(box)[-1]
    binding = bd.binding(box)
    assert len(binding) >= 2
    singles = [bd._bern_t(bd.pair(x), bern, ("pair", x)) for x in bd.candidates(box) + binding
               if bd.pair(x) is not None]
    single = min(singles)
    best = math.inf
    for xa, xb in itertools.combinations(binding, 2):
        est = bd._surrogate_est(xa, xb, bern, single)
        if est is not None:
            best = min(best, bd._surrogate_prove(est, bern))
    assert best < 0.99 * single
    rng = np.random.default_rng(3)
    design = Design(spec.plant_model, st_, Gains(K_p=1.0, K_d=0.01, f_dob_hz=10.0, K_imp=1.0))
    top = 0.0
    for _ in range(300):
        g = {k: math.exp(rng.uniform(*np.log(box[k]))) for k in ("K_p", "K_d", "f_dob_hz")}
        iv = kimp_interval(design.with_gains(**g), "load", 0.0)
        if iv.feasible:
            top = max(top, iv.hi * iv.ratio)
    assert 0 < top <= best

"""The search from the optimality bound's boxes after a certified result far below its
bound (synth.synthesis.synthesize.seed_from_boxes; issue 13 item 2, "no missed feasible
region").  Source of the known answer: on the README's main job (problems/rfsea_icra2020.yaml,
1 kHz, one sample of delay, load port) the bound's best box centre K_p 7.5, K_d 0.0237,
f_dob 75 Hz holds a design at K_imp = 1.1 K that the continuous and the exact sampled-data
certificates prove passive (tests/test_sampled_bound.py), while the local solves returned
0.0235 K (K_p 0.1, K_d 0.1, f_dob 10 Hz, K_imp 3318.95 N/m; docs/synthesis.md)."""
import math
from dataclasses import replace

from tests.fixtures import ROOT
from synth.certification.bound import OptimalityBound, box_mid
from synth.certification.certify import certify
from synth.model.core import Structure
from synth.spec.problem import load_spec
from synth.synthesis import synthesize as S

MAIN = ROOT / "problems" / "rfsea_icra2020.yaml"
ST = Structure("dobt", "original")
#: the main job's old dobt/original winner and U (docs/synthesis.md, main-job table)
OLD = dict(K_p=0.1, K_d=0.1, f_dob_hz=10.0, K_imp=3318.954132715652)
U_OVER_K = 1.1985
#: the bound's box whose centre holds the 1.1 K design (three halvings, in log, of each gain)
BOX = {"K_p": (10 ** 0.75, 10.0), "K_d": (10 ** -1.75, 10 ** -1.5),
       "f_dob_hz": (10 ** 1.75, 100.0), "K_imp": (0.0, 1e7), "B_imp": (0.0, 0.0),
       "q_damping": (1.0, 1.0)}


def _old_result(spec):
    """The old winner as a certified result with a bound far above it (gap 0.98); the
    bound's U is the main job's, its boxes are given to seed_from_boxes directly."""
    prob = S._problem(spec, ST, "load", "rendered_stiffness", None)
    d = prob.design({**prob.fixed, **OLD})
    cert = certify(d, "load", 0.0)
    assert cert.passive
    r = S._finish(prob, spec, (d, cert), 0.0, 16, 1, 0, "converged", "", math.nan, math.nan)
    K = spec.plant_model.K
    U = U_OVER_K * K
    b = OptimalityBound(U, r.rendered_stiffness, (U - r.rendered_stiffness) / U, 60, 0.0,
                        "budget of 60 boxes spent")
    return prob, replace(r, bound=b, seconds=0.0)


def test_centre_needs_an_interior_start_of_the_exact_backoff():
    """At the box centre the passive K_imp interval does not reach down to the continuous
    limit, so the exact back-off from there proves nothing; from the lifted margin's
    maximiser (interior_kimp) it proves a design above 1.0 K."""
    spec = load_spec(MAIN)
    prob, _ = _old_result(spec)
    K = spec.plant_model.K
    vals = {n: box_mid(*BOX[n]) for n in ("K_p", "K_d", "f_dob_hz")}
    est, lo, hi = S.centre_estimate(prob, vals)
    assert 1.04 * K < lo < 1.05 * K and 1.14 * K < hi < 1.16 * K   # [1.045, 1.149] K
    z = prob.scaling.to_scaled([{**vals, "K_imp": hi}[n] for n in prob.scaling.names])
    why: list = []
    _, design, discrete, adj = S.polish(prob, spec, z, why)
    assert S._certified_exactly(prob, spec, design, discrete, adj, why) is None
    got = S._seed_certified(prob, spec, vals, lo, hi)
    assert got is not None and got[0] > 1.0 * K
    assert got[2].passive and got[3].verdict == "passive"


def test_seed_from_boxes_finds_the_design_above_1_K():
    """From the old winner (0.0235 K, gap 0.98) and the box of the 1.1 K design, the result
    is certified (continuous and exact sampled-data, re-checked here) above 1.0 K, its gap
    recomputed against U.  The old code returned 0.0235 K on this structure."""
    from synth.deploy.sampled_exact import sampled_certificate

    spec = load_spec(MAIN)
    _, r = _old_result(spec)
    K = spec.plant_model.K
    out = S.seed_from_boxes(spec, r, [(U_OVER_K * K, BOX)], 60)
    assert out.status == "certified" and "box of the optimality bound" in out.message
    assert out.rendered_stiffness > 1.0 * K
    assert certify(out.design, "load", 0.0).passive
    assert sampled_certificate(out.design, 1000.0, 1, "load", 0.0).verdict == "passive"
    assert math.isclose(out.gap, (U_OVER_K * K - out.rendered_stiffness) / (U_OVER_K * K))
    assert out.upper_bound == r.upper_bound


def test_seeding_does_not_run_when_the_gap_is_small(monkeypatch):
    """none/zero on the main job closes to gap < 1e-3: the search from the boxes is not
    called, so the result is the one without it."""
    spec = load_spec(MAIN)

    def boom(*a, **k):
        raise AssertionError("seed_from_boxes called")

    monkeypatch.setattr(S, "seed_from_boxes", boom)
    r = S.synthesize_structure(spec, Structure("none", "zero"), "load", "rendered_stiffness",
                               bound_time=600.0, bound_boxes=S.BOUND_BOXES)
    assert r.status == "certified" and r.gap < S.SEED_GAP

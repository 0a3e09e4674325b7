"""Synthesis: every answer certified, independently re-checked, and globally optimal
against a differential-evolution search over the same box."""

import numpy as np
import pytest

from tests.fixtures import ROOT
from synth.synthesis.baseline import de_optimum
from synth.certification.certify import certify
from synth.model.core import PortModel, Structure
from synth.spec.problem import load_spec, spec_from_dict
from synth.synthesis.synthesize import Scaling, synthesize, synthesize_structure

PAPER = ROOT / "problems" / "rfsea_icra2020_continuous.yaml"
DENSE = np.concatenate([[0.0], np.geomspace(1e-6, 1e8, 100001)])


@pytest.fixture(scope="module")
def spec():
    return load_spec(PAPER)


@pytest.fixture(scope="module")
def load_result(spec):
    return synthesize(spec, port="load")


def test_every_structure_certified_and_rechecked(load_result):
    assert load_result.ok
    for r in load_result.results:
        assert r.status == "certified", (r.structure, r.message)
        c = certify(r.design, "load")           # independent recomputation
        assert c.passive and r.certificate.passive
        pm = PortModel.from_design(r.design)
        assert pm.re_z_spring(DENSE).min() + r.design.plant.B_l >= -1e-7 * r.design.plant.B_l
        # K_imp is the exact largest passive value: 1e-4 more breaks the certificate
        assert not certify(r.design.with_gains(K_imp=r.design.gains.K_imp * (1 + 1e-4)), "load").passive
        g = r.design.gains
        assert 0.1 <= g.K_p <= 10 and 0.01 <= g.K_d <= 0.1 and 10 <= g.f_dob_hz <= 100


def test_every_structure_of_the_paper_spec_is_within_the_gap_target(load_result):
    """Issue 13's target with the default bound budget: every structure's certified optimum
    has a rigorous upper bound U over the gain box (U >= the value) with gap <= 1e-3."""
    from synth.synthesis.synthesize import GAP_TARGET

    for r in load_result.results:
        assert r.bound is not None and r.upper_bound >= r.rendered_stiffness, r.structure
        assert r.gap <= GAP_TARGET, (r.structure.label, r.gap, r.bound.reason)


def test_worker_processes_give_the_same_results(spec):
    """synthesize(jobs=2) runs the distinct structures in spawned worker processes: the
    results equal the in-process run's (but the seconds), in the structures' order, with a
    same-loop structure (none/original) filled from its twin, and on_result in order."""
    from synth.spec.problem import parse_yaml_text

    d = parse_yaml_text(PAPER.read_text())
    d["controller"]["architecture"] = ["none", "dobm"]
    d["controller"]["feedforward"] = ["zero", "original"]
    s = spec_from_dict(d)
    seen = []
    one = synthesize(s, port="load", bound_boxes=20)
    two = synthesize(s, port="load", bound_boxes=20, jobs=2, on_result=seen.append)
    assert [r.structure.label for r in two.results] == [r.structure.label for r in one.results]
    assert [r.structure.label for r in seen] == [r.structure.label for r in one.results]
    for a, b in zip(one.results, two.results):
        da, db = a.to_dict(), b.to_dict()
        for x in (da, db):
            x.pop("seconds", None)
            (x.get("optimality_bound") or {}).pop("seconds", None)
        assert da == db, a.structure.label


def test_same_loop_structures_share_results(load_result):
    by = {r.structure.label: r for r in load_result.results}
    assert by["none/original"].rendered_stiffness == by["none/zero"].rendered_stiffness
    assert by["dobm/original"].rendered_stiffness == by["dobm/zero"].rendered_stiffness


def test_proposed_feedforward_raises_dobm_stiffness(load_result):
    """The paper's claim for its C_ff (eq. cff_good) holds for DOBm in our model."""
    by = {r.structure.label: r for r in load_result.results}
    assert by["dobm/proposed"].rendered_stiffness > by["dobm/zero"].rendered_stiffness


def test_spring_port_caps_kimp_at_K(spec):
    """Paper, Section II-D: under spring-port passivity the maximum is K."""
    res = synthesize(spec, port="spring", objective="k_imp")
    for r in res.results:
        if r.status == "certified":
            assert r.design.gains.K_imp <= spec.plant.K * (1 + 1e-9)
    by = {r.structure.label: r for r in res.results}
    for label in ("none/zero", "none/proposed", "dobm/proposed", "dobt/proposed"):
        assert by[label].design.gains.K_imp == pytest.approx(spec.plant.K, rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("arch,ff", [("none", "zero"), ("dobm", "proposed"), ("dobt", "zero")])
@pytest.mark.parametrize("port", ["load", "spring"])
def test_optimum_at_least_as_good_as_differential_evolution(spec, arch, ff, port):
    st = Structure(arch, ff)
    ours = synthesize_structure(spec, st, port, "rendered_stiffness")
    de = de_optimum(spec, st, port, "rendered_stiffness", seed=1, maxiter=40)
    assert ours.status == "certified" and de is not None
    assert ours.rendered_stiffness >= de.objective * (1 - 1e-3)


def test_infeasible_box_is_reported_with_best_margin():
    """A box with no passive design: DOBt with zero feedforward at the spring port needs
    K_imp near K with low K_p; forcing K_imp >= 1.5 K leaves nothing passive."""
    data = load_spec(PAPER).model_dump(exclude={"source_hash"})
    data["controller"].update(architecture=["dobt"], feedforward=["zero"], K_imp=[1.5 * 141350.0, 1e7])
    for k in ("K_p", "K_d", "f_dob_hz", "K_imp", "B_imp"):
        b = data["controller"][k]
        data["controller"][k] = [b["lo"], b["hi"]] if isinstance(b, dict) else b
    data["safety"]["port"] = "spring"
    spec = spec_from_dict(data)
    res = synthesize(spec)
    r = res.results[0]
    assert r.status == "infeasible"
    assert r.design is None and r.best_margin < 0 and "best margin" in r.message
    assert res.ok  # infeasible is an answer, not a failure


def test_scaling_round_trip():
    from tests.fixtures import RFSEA
    sc = Scaling.build(["K_p", "K_d", "f_dob_hz", "K_imp"],
                       {"K_p": (0.1, 10), "K_d": (0.01, 0.1), "f_dob_hz": (10, 100),
                        "K_imp": (0.0, 1e7)}, RFSEA)
    vals = [3.3, 0.047, 61.0, 2.2e5]
    np.testing.assert_allclose(sc.to_physical(sc.to_scaled(vals)), vals, rtol=1e-13)
    assert sc.kinds == ("log", "log", "log", "lin")


def test_enforce_discrete_gives_sampled_data_passive_designs():
    """export.enforce_discrete: the NLP carries the sampled-data constraints and the result
    passes the independent sampled-data check (and still the exact continuous one)."""
    from synth.deploy.discrete import discrete_check
    from synth.spec.problem import parse_yaml_text
    data = parse_yaml_text(PAPER.read_text())
    data["controller"]["architecture"] = ["none", "dobm"]
    data["controller"]["feedforward"] = ["zero"]
    data["export"] = {"enforce_discrete": True, "sample_rate_hz": 1000.0, "delay_samples": 1}
    res = synthesize(spec_from_dict(data))
    cont = synthesize(spec_from_dict({**data, "export": {"enforce_discrete": False}}))
    for r, rc in zip(res.results, cont.results):
        assert r.status == "certified", r.message
        assert certify(r.design, "load").passive
        chk = discrete_check(r.design, 1000.0, 1, 0.0, warn=False)["load"]
        assert chk.passive and chk.margin >= 0
        assert "sampled-data" in r.sampled_data and r.certificate.method == certify(
            r.design, "load").method  # the certificate is the plain continuous one
        # the continuous optimum itself is not sampled-data passive (that is why it exists)
        assert not discrete_check(rc.design, 1000.0, 1, 0.0, warn=False)["load"].passive
        assert r.rendered_stiffness <= rc.rendered_stiffness * (1 + 1e-9)


def test_z_region_objective_beats_a_dense_scan():
    """objective z_region (derivative-free search, exact K_imp interval at every point):
    with only f_dob free, the result must be at least as large as a 41-point scan of
    f_dob evaluated the same way, certified, and at its exact largest passive K_imp."""
    from synth.certification.interval import kimp_interval
    from synth.certification.metrics import z_region_value
    from synth.spec.problem import parse_yaml_text
    data = parse_yaml_text(PAPER.read_text())
    data["controller"].update(architecture=["dobm"], feedforward=["proposed"], K_p=2.0,
                              K_d=0.02, f_dob_hz=[10, 100])
    data["objective"] = "z_region"
    res = synthesize(spec_from_dict(data))
    r = res.results[0]
    assert r.status == "certified", r.message
    assert certify(r.design, "load").passive
    assert not certify(r.design.with_gains(K_imp=r.design.gains.K_imp * (1 + 1e-4)), "load").passive
    assert r.objective_value == pytest.approx(z_region_value(r.design).value, rel=1e-9)
    scan = []
    for f in np.geomspace(10, 100, 41):
        d = r.design.with_gains(f_dob_hz=float(f))
        iv = kimp_interval(d, "load", 0.0)
        scan.append(z_region_value(d, min(iv.hi, 1e7)).value)
    assert r.objective_value >= max(scan) * (1 - 1e-6)
    # and it differs from the rendered-stiffness choice only through the objective
    assert res.to_dict()["results"][0]["objective_value"] == r.objective_value


def test_z_region_objective_refuses_damping():
    from synth.errors import SpecError
    from synth.spec.problem import parse_yaml_text
    data = parse_yaml_text(PAPER.read_text())
    data["controller"].update(architecture=["none"], feedforward=["zero"], B_imp=[0.0, 10.0])
    data["objective"] = "z_region"
    with pytest.raises(SpecError, match="B_imp"):
        synthesize(spec_from_dict(data))


def test_log_scaled_kimp_box_gives_the_same_optimum(load_result, capfd):
    """K_imp: [1e4, 1e7] is log-scaled (lo > 0, a decade or more); the starts used to put
    the physical K_imp into the scaled variable (CasADi reported NaN derivatives)."""
    from synth.spec.problem import parse_yaml_text
    data = parse_yaml_text(PAPER.read_text())
    data["controller"].update(architecture=["none", "dobm"], feedforward=["zero"],
                              K_imp=[1e4, 1e7])
    res = synthesize(spec_from_dict(data))
    by = {r.structure.label: r for r in load_result.results}
    for r in res.results:
        assert r.status == "certified", r.message
        assert r.rendered_stiffness == pytest.approx(by[r.structure.label].rendered_stiffness,
                                                     rel=1e-6)
    assert "NaN detected" not in capfd.readouterr().err

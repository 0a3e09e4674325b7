"""Proofs of infeasibility (synth.certification.infeasibility): sound on boxes that hold passive
designs, confirmed pointwise by the exact certificate, and wired into synthesize's
status and exit code."""

import numpy as np
import pytest

from tests.fixtures import ROOT
from synth.certification import infeasibility
from synth.certification.certify import certify
from synth.certification.infeasibility import prove_infeasible
from synth.model.core import Design, Gains, Structure
from synth.spec.problem import load_spec, parse_yaml_text, spec_from_dict
from synth.synthesis.synthesize import synthesize

PAPER = ROOT / "problems" / "rfsea_icra2020_continuous.yaml"
K = 141350.0
BOX = {"K_p": (0.1, 10.0), "K_d": (0.01, 0.1), "f_dob_hz": (10.0, 100.0), "q_damping": (1.0, 1.0),
       "B_imp": (0.0, 0.0)}


@pytest.fixture(scope="module")
def plant():
    return load_spec(PAPER).plant_model


@pytest.mark.parametrize("arch,ff,port,k_lo", [("none", "zero", "load", 2.1),
                                               ("dobt", "zero", "spring", 1.5)])
def test_proven_boxes_hold_no_passive_design(plant, arch, ff, port, k_lo):
    """Proven infeasible -> every sampled design of the box fails the exact certificate.
    (none/zero at the load port: the box optimum is K_imp = 1.999 K; dobt/zero at the
    spring port: <= K.)"""
    st = Structure(arch, ff)
    box = {**BOX, "K_imp": (k_lo * K, 1e7)}
    proof = prove_infeasible(plant, st, box, port, 0.0)
    assert proof.proven, proof.reason
    rng = np.random.default_rng(3)
    for _ in range(12):
        g = {n: (lo * (hi / lo) ** rng.uniform() if lo > 0 else lo + (hi - lo) * rng.uniform())
             for n, (lo, hi) in box.items()}
        d = Design(plant, st, Gains(K_p=g["K_p"], K_d=g["K_d"], f_dob_hz=g["f_dob_hz"],
                                    K_imp=g["K_imp"], B_imp=g["B_imp"], q_damping=g["q_damping"]))
        assert not certify(d, port).passive


@pytest.mark.parametrize("arch,ff", [("none", "zero"), ("dobm", "zero"), ("dobm", "proposed"),
                                     ("dobt", "original"), ("dobt", "proposed")])
def test_never_proven_when_a_passive_design_is_inside(plant, arch, ff):
    """A box that contains a certified design (K_imp down to 0.5 K holds one for these
    structures at the load port: their optima are >= 1.02 K) is never proven infeasible."""
    box = {**BOX, "K_imp": (0.5 * K, 1e7)}
    proof = prove_infeasible(plant, Structure(arch, ff), box, "load", 0.0, max_boxes=150)
    assert not proof.proven
    # and the box does hold one: the synthesised optimum of the paper box
    spec = load_spec(PAPER)
    r = synthesize(spec.model_copy(update={"controller": spec.controller.model_copy(
        update={"architecture": [arch], "feedforward": [ff]})})).results[0]
    assert r.status == "certified" and r.design.gains.K_imp >= 0.5 * K


def _spec(arch, ff, port, k_lo):
    data = parse_yaml_text(PAPER.read_text())
    data["controller"].update(architecture=[arch], feedforward=[ff], K_imp=[k_lo * K, 1e7])
    data["safety"]["port"] = port
    return spec_from_dict(data)


def test_synthesize_reports_the_proof_and_exits_zero():
    res = synthesize(_spec("none", "zero", "load", 2.1))
    r = res.results[0]
    assert r.status == "infeasible" and r.infeasibility.proven
    assert "is passive" in r.message and "proven" in r.message
    assert res.ok
    assert res.to_dict()["results"][0]["infeasibility_proof"]["proven"] is True


def test_unproven_infeasibility_is_not_ok(monkeypatch):
    """Out of budget: still 'infeasible' (evidence), but not ok (exit code 1) and says so."""
    monkeypatch.setattr(infeasibility, "MAX_BOXES", 3)
    res = synthesize(_spec("none", "zero", "load", 2.1))
    r = res.results[0]
    assert r.status == "infeasible" and not r.infeasibility.proven
    assert "was found" in r.message and "not proven" in r.message
    assert not res.ok


def test_fixed_design_is_proven_by_the_exact_certificate():
    data = parse_yaml_text(PAPER.read_text())
    data["controller"].update(architecture=["none"], feedforward=["zero"], K_p=1.0, K_d=0.05,
                              K_imp=3 * K)
    res = synthesize(spec_from_dict(data))
    r = res.results[0]
    assert r.status == "infeasible" and r.infeasibility.proven
    assert "exact certificate" in r.infeasibility.reason
    assert res.ok

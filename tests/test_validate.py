"""Coupled-stability validation: ground truth, counting, maximum stable K_imp, CLI."""
from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

from synth.certification.certify import routh_hurwitz
from synth.cli.app import app
from synth.sim.closedloop import coupled_polynomial, coupled_stability
from synth.model.core import Design, Gains, PortModel, Structure
from synth.spec.simulation import parse_simulation
from synth.sim.validate import Counts, max_stable_stiffness, validate
from tests.fixtures import RFSEA

PLANT = RFSEA
SMALL = {"validation": {"K_p": [1.0, 10.0], "K_d": [0.01], "f_dob_hz": [10.0, 100.0],
                        "environments": [{"stiffness_N_per_m": 1e5}, {"stiffness_N_per_m": 1e7}],
                        "confirm_cases": 4, "confirm_duration_s": 1.5}}

SPEC = """\
name: rfsea-validate
plant: {J_m: 6.4e-6, B_m: 6.0e-5, J_l: 7.0, B_l: 100.0, K: 141350.0, N: 1.2732366e-4}
controller:
  architecture: dobm
  feedforward: zero
  K_p: 1.0
  K_d: 0.05
  f_dob_hz: 50.0
  B_imp: 0.0
  K_imp: 70675.0
export: {sample_rate_hz: 1000.0, delay_samples: 1}
simulation:
  duration_s: 0.5
"""


def test_coupled_polynomial_structure():
    """p = (J_l s^2 + (B_l+B_e) s + K_e) Delta + n: degree deg Delta + 2 (one state for the
    load position shared by K_imp/s and K_e/s), p(0) = K_e Delta(0) + K_imp N_ref(0)."""
    d = Design(PLANT, Structure("dobt", "original"),
               Gains(K_p=4.0, K_d=0.03, f_dob_hz=40.0, K_imp=1000.0, B_imp=0.1))
    pm = PortModel.from_design(d)
    p = coupled_polynomial(d, 1e6, 2.0, exact=True)
    assert len(p) == len(pm.delta) + 2
    f = pm.forms
    assert float(p[0]) == pytest.approx(1e6 * f["Delta"][0] + 1000.0 * f["N_ref"][0], rel=1e-12)
    assert float(p[-1]) == pytest.approx(PLANT.J_l * f["Delta"][-1], rel=1e-12)


def test_counts_definitions():
    c = Counts()
    for cond, stable in [(True, True), (True, False), (False, True), (False, False), (False, True)]:
        c.add(cond, stable)
    assert (c.false_positive, c.false_negative, c.true_positive, c.true_negative, c.n) == (1, 2, 1, 1, 5)


def test_eigen_ground_truth_confirmed_by_simulation():
    """The sampled cases (half unstable) are re-decided by simulating the runtime controller
    at 20 kHz without delay against a bilateral wall; every verdict must agree."""
    r = validate(PLANT, parse_simulation(SMALL), max_stiffness=False)
    assert len(r.confirmations) == 4
    assert any(not c["eigen_stable"] for c in r.confirmations)
    assert any(c["eigen_stable"] for c in r.confirmations)
    assert all(c["agree"] for c in r.confirmations), r.confirmations
    assert all(c["agree_sampled"] for c in r.confirmations), r.confirmations


def test_default_grid_load_port_has_no_false_positive():
    """Passivity theory: a load-port passive SEA is stable with every passive environment.
    The default grid (80 settings per structure, the paper's ranges) must show no load-port
    false positive; the spring-port condition is never less conservative than the load port
    (spring passive => load passive, since Re Z_s + B_l >= Re Z_s)."""
    r = validate(PLANT, parse_simulation({}), confirm=False, max_stiffness=False)
    d = r.to_dict()
    assert d["settings"]["n_settings_per_structure"] == 80
    assert d["load"]["false_positive"] == 0
    for c in r.cases:
        assert not (c.spring_passive and not c.load_passive)
    assert d["spring"]["n"] == d["load"]["n"] == 80 * 2 * 3
    json.dumps(d)  # serialisable as is (NaN-free apart from the documented nulls of the CLI)


def test_max_stable_stiffness_boundary_and_passivity_bound():
    """Largest K_imp stable in every environment: stable at the reported value and unstable
    just past it (exact Routh); the load-port passivity bound is below it (sufficiency)."""
    envs = [(1e5, 0.0), (1e6, 0.0), (1e7, 0.0)]
    d = Design(PLANT, Structure("none", "zero"),
               Gains(K_p=1.0, K_d=0.01, f_dob_hz=25.0, K_imp=0.0, B_imp=0.0))
    m = max_stable_stiffness(d, envs)
    assert math.isfinite(m.eigen_max)
    assert all(coupled_stability(d.with_gains(K_imp=m.eigen_max), k, b).stable for k, b in envs)
    past = d.with_gains(K_imp=m.eigen_max * (1 + 2e-4))
    assert not all(routh_hurwitz(coupled_polynomial(past, k, b, exact=True)) for k, b in envs)
    assert m.spring_max == pytest.approx(PLANT.K, rel=1e-9)     # spring port: K_imp <= K
    assert m.spring_max <= m.load_max <= m.eigen_max
    # against the worst lossless (passive) environments the load-port bound is tight
    assert m.worst_env_max == pytest.approx(m.load_max, rel=1e-3)


@pytest.mark.parametrize("label", ["none/zero", "dobm/zero", "dobm/proposed", "dobt/proposed"])
def test_destabilizing_environment_at_the_load_port_bound(label):
    """Boundary test of the load-port condition against passive environments: 0.1 % below
    the exact bound no lossless environment destabilises the loop; 0.1 % above, the
    constructed one (a mass or a spring, so passive) does, by the exact Routh test."""
    from synth.certification.interval import kimp_interval
    from synth.sim.validate import destabilizing_environment

    a, f = label.split("/")
    d = Design(PLANT, Structure(a, f), Gains(K_p=1.0, K_d=0.01, f_dob_hz=25.0, K_imp=0.0))
    hi = kimp_interval(d, "load").hi
    assert destabilizing_environment(d.with_gains(K_imp=0.999 * hi)) is None
    found = destabilizing_environment(d.with_gains(K_imp=1.001 * hi))
    assert found is not None
    w, m, k = found
    assert m >= 0 and k >= 0 and (m > 0) != (k > 0)
    assert not coupled_stability(d.with_gains(K_imp=1.001 * hi), k, 0.0, mass=m).stable


def test_cli_validate_json_and_bad_input(tmp_path):
    spec = tmp_path / "s.yaml"
    spec.write_text(SPEC + "  validation:\n    K_p: [1.0, 10.0]\n    K_d: [0.01]\n"
                    "    f_dob_hz: [10.0]\n    confirm_cases: 0\n")
    runner = CliRunner()
    r = runner.invoke(app, ["validate", str(spec), "--json", "--no-confirm"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    for port in ("spring", "load"):
        assert {"false_positive", "false_negative", "n"} <= set(d[port])
    assert d["settings"]["K_p"] == [1.0, 10.0]
    bad = tmp_path / "b.yaml"
    bad.write_text(SPEC + "  validation:\n    environments: [{stiffness_N_per_m: -1}]\n")
    r = runner.invoke(app, ["validate", str(bad)])
    assert r.exit_code == 2
    msg = r.stderr.strip()
    assert "simulation.validation.environments.0.stiffness_N_per_m" in msg and "\n" not in msg
    assert "Traceback" not in r.output


def _spec_and_gain_file(tmp_path):
    """SPEC written to tmp_path and a gain file of its first structure's fixed gains."""
    from synth.certification.check import fixed_gains
    from synth.deploy.gainfile import write_gain_file
    from synth.spec.problem import load_spec

    spec = tmp_path / "s.yaml"
    spec.write_text(SPEC)
    ps = load_spec(spec)
    design = Design(ps.plant_model, ps.controller.structures()[0], fixed_gains(ps))
    gains = tmp_path / "g.yaml"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        write_gain_file(gains, ps, design, {})
    return spec, gains


def test_cli_simulate(tmp_path):
    spec, gains = _spec_and_gain_file(tmp_path)
    runner = CliRunner()
    png = tmp_path / "h.png"
    r = runner.invoke(app, ["simulate", str(spec), "--gains", str(gains), "--scenario", "hammer",
                            "--plot", str(png), "--out", str(tmp_path / "h.csv"), "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["scenario"] == "hammer" and d["stable"] is True
    assert set(d["energy_min"]) == {"load", "spring"} and d["peak_force"] > 0
    assert png.stat().st_size > 10000 and (tmp_path / "h.csv").stat().st_size > 0
    # existing outputs are kept without --force
    r = runner.invoke(app, ["simulate", str(spec), "--gains", str(gains), "--plot", str(png)])
    assert r.exit_code == 2 and "--force" in r.stderr
    r = runner.invoke(app, ["simulate", str(spec), "--gains", str(gains), "--scenario", "bounce"])
    assert r.exit_code == 2 and "--scenario" in r.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text(SPEC + "  hammer: {mass_kg: -2}\n")
    r = runner.invoke(app, ["simulate", str(bad), "--gains", str(gains)])
    assert r.exit_code == 2 and "simulation.hammer.mass_kg" in r.stderr
    assert "Traceback" not in r.output


def test_sampled_loop_poles_match_simulation_and_continuous_limit():
    """Third route: the z-plane eigenvalues of the ZOH-sampled SEA + wall with the runtime
    controller (identified exactly from its step map) and the delay.  At 1 kHz / 1 sample
    they predict the 1 kHz simulation (verdict and frequency); at 20 kHz / no delay their
    growth rate approaches the continuous abscissa."""
    from synth.sim.closedloop import sampled_coupled_poles
    from synth.deploy.controllers import controller_from_design
    from synth.sim.simulate import simulate

    bad = Design(PLANT, Structure("dobt", "original"),
                 Gains(K_p=10.0, K_d=0.01, f_dob_hz=10.0, K_imp=1000.0, B_imp=0.1))
    for k_e in (1e5, 1e7):
        ctrl = controller_from_design(bad, 1000.0, 1)
        ev = sampled_coupled_poles(bad, ctrl, k_e, 0.0, 1)
        i = int(np.argmax(np.abs(ev)))
        rho, w = abs(ev[i]), abs(np.angle(ev[i])) * 1000.0
        r = simulate(bad, {"duration_s": 2.0, "substeps": 1,
                           "collision": {"wall_stiffness_N_per_m": k_e, "unilateral": False,
                                         "gap_m": 0.0}},
                     scenario="collision", controller=ctrl, delay_samples=1)
        assert r.verdict.stable == (rho < 1.0)
        assert 2 * math.pi * r.verdict.oscillation_hz == pytest.approx(w, rel=0.05)
        fast = controller_from_design(bad, 20000.0, 0)
        rho_f = max(abs(sampled_coupled_poles(bad, fast, k_e, 0.0, 0)))
        sigma = math.log(rho_f) * 20000.0
        assert sigma == pytest.approx(coupled_stability(bad, k_e).abscissa, abs=0.1)


def test_every_problem_spec_has_a_valid_simulation_mapping():
    from pathlib import Path

    from synth.spec.problem import load_spec

    root = Path(__file__).resolve().parents[1] / "problems"
    specs = sorted(root.glob("*.yaml"))
    assert specs
    for p in specs:
        parse_simulation(load_spec(p).simulation, str(p))


def test_collision_ground_truth_small_grid():
    """Optional ground truth: a simulated unilateral collision per case (runtime controller,
    1 kHz, 1 sample delay).  No load-port false positive; DOBt K_p = 10 against 1e5 N/m
    (not load-port passive, exact) does not come to rest."""
    cfg = {"validation": {**SMALL["validation"], "collision": True, "confirm_cases": 0}}
    r = validate(PLANT, parse_simulation(cfg), confirm=False, max_stiffness=False)
    d = r.to_dict()["collision"]
    assert d is not None
    for s, per in d["by_structure"].items():
        assert per["load"]["false_positive"] == 0
        assert per["load"]["n"] == 8
    bad = [c for c in r.cases if c.structure == "dobt/original" and c.K_p == 10.0
           and c.f_dob_hz == 10.0 and c.stiffness == 1e5]
    assert len(bad) == 1 and not bad[0].load_passive
    assert bad[0].collision_kind in ("growing", "sustained", "divergent")


def test_cli_simulate_table_labels_are_name_and_unit(tmp_path, monkeypatch):
    """Every row of the simulate table reads "name [unit]" (or is a plain name without a
    unit: controller, verdict, impacts), fixed_load's optional metrics included."""
    import re

    monkeypatch.setenv("COLUMNS", "200")
    spec, gains = _spec_and_gain_file(tmp_path)
    r = CliRunner().invoke(app, ["simulate", str(spec), "--gains", str(gains), "--scenario",
                                 "fixed_load"])
    assert r.exit_code in (0, 1), r.output
    rows = [ln.split("│")[1].strip() for ln in r.stdout.splitlines()
            if ln.count("│") >= 3 and "quantity" not in ln]
    assert len(rows) >= 12 and "rise time [s]" in rows and "overshoot [%]" in rows
    for label in rows:
        assert label in ("controller", "verdict", "impacts") or \
            re.fullmatch(r"[a-zA-Z][a-zA-Z ,]* \[[^\]]+\]", label), label

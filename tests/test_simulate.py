"""Simulator, passivity observer, detector and the two coupled-dynamics routes."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from synth.certification.certify import certify
from synth.sim.closedloop import closed_loop_matrix, coupled_stability, poles
from synth.errors import SpecError
from synth.model.core import Design, Gains, Structure
from synth.spec.simulation import DetectorSpec, parse_simulation
from synth.sim.detector import detect
from synth.sim.plots import plot
from synth.sim.simulate import SimulationError, simulate
from tests.fixtures import RFSEA

# The RFSEA of the paper's Table sys_params (problems/rfsea_icra2020_continuous.yaml).
PLANT = RFSEA
STRUCTURES = ["none/zero", "none/proposed", "dobm/zero", "dobm/proposed", "dobt/zero",
              "dobt/original", "dobt/proposed"]


def design(label, **g):
    a, f = label.split("/")
    gains = dict(K_p=1.0, K_d=0.05, f_dob_hz=50.0, K_imp=1000.0, B_imp=0.1)
    gains.update(g)
    return Design(PLANT, Structure(a, f), Gains(**gains))


# A load-port certified design (continuous exact certificate and the sampled-data check
# of synth.deploy.discrete at 1 kHz, 1 sample delay both pass; asserted in the test).
GOOD = design("dobm/zero", K_imp=0.5 * PLANT.K, B_imp=0.0)
# Not load-port passive: exact margin -572 N s/m at worst_omega = 39.35 rad/s.
BAD = design("dobt/original", K_p=10.0, K_d=0.01, f_dob_hz=10.0, K_imp=1000.0, B_imp=0.1)


@pytest.mark.parametrize("label", STRUCTURES)
def test_state_space_matches_coupled_polynomial(label):
    """Two routes to the coupled poles: the realisation written from the block equations
    (closedloop.closed_loop_matrix) and the roots of (J_l s^2 + B_l s + K_e) Delta + n built
    from the sympy-generated port polynomials.  Repeated roots (the cancelled Q modes at
    -w_q) are only determined to ~sqrt(eps), hence rtol 1e-5 on the matched roots."""
    d = design(label, K_p=2.0, K_d=0.03, f_dob_hz=40.0, K_imp=150000.0)
    for k_e, b_e, m_e in [(0.0, 0.0, 0.0), (1e4, 3.0, 0.0), (1e6, 0.0, 0.0), (1e8, 10.0, 0.0),
                          (1e5, 0.0, 50.0)]:
        ev = np.linalg.eigvals(closed_loop_matrix(d, k_e, b_e, mass=m_e))
        r = poles(d, k_e, b_e, mass=m_e)
        assert len(ev) == len(r)
        for e in ev:
            assert np.min(np.abs(r - e)) <= 1e-5 * max(abs(e), 1.0)
        cs = coupled_stability(d, k_e, b_e, mass=m_e)
        if abs(cs.abscissa) > 1e-6:
            assert cs.stable == (np.max(ev.real) < 0)


def test_energy_bookkeeping_closes_without_controller():
    """u = 0: the SEA is a passive mechanical system.  The load-port observer must equal
    stored (kinetic + spring) plus dissipated energy and never go negative."""
    sim = {"duration_s": 0.5, "substeps": 20,
           "hammer": {"mass_kg": 2.0, "velocity_m_per_s": 0.3, "contact_stiffness_N_per_m": 1e6}}
    r = simulate(GOOD, sim, scenario="hammer", controller=False, sample_rate_hz=1000.0)
    s, p = r.series, PLANT
    stored = 0.5 * (p.J_l * s["w_l"] ** 2 + p.J_m * s["w_m"] ** 2 + s["tau_s"] ** 2 / p.K)
    e_in = r.energy["load"]
    assert e_in[-1] > 1e-3                       # the hammer did deliver energy
    assert np.all(r.work["motor"] == 0.0) and np.all(r.work["disturbance"] == 0.0)
    # Simpson on exact midpoint states: residual ~ (omega h)^4, far below 1e-6 relative
    assert_allclose(e_in, stored + r.work["dissipated"], rtol=0, atol=1e-6 * e_in[-1])
    assert r.energy_min["load"] >= -1e-12
    # the spring port sees the motor side only: stored motor + spring energy + motor losses
    assert r.energy_min["spring"] >= -1e-12


def test_hammer_certified_design_never_negative_load_energy(tmp_path):
    """A design whose gain file certifies the load port in continuous time (exact) and in
    discrete time (synth.deploy.discrete, 1 kHz, 1 sample delay, recorded in the gain file) keeps
    E_load >= 0 under hammer impacts with the file's runtime controller; the spring-port
    observer of a design that is not spring-port passive does go negative in the same
    scenario (the observer can fail)."""
    from synth.deploy.gainfile import read_gain_file, write_gain_file
    from synth.deploy.controllers import controller_from_gain_file
    from synth.spec.problem import spec_from_dict

    g = GOOD.gains
    spec = spec_from_dict({
        "name": "good", "plant": {k: getattr(PLANT, k) for k in ("J_m", "B_m", "J_l", "B_l", "K", "N")},
        "controller": {"architecture": "dobm", "feedforward": "zero", "K_p": g.K_p, "K_d": g.K_d,
                       "f_dob_hz": g.f_dob_hz, "K_imp": g.K_imp, "B_imp": g.B_imp},
        "export": {"sample_rate_hz": 1000.0, "delay_samples": 1}})
    path = tmp_path / "good.yaml"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        write_gain_file(path, spec, GOOD, {})
    cert = read_gain_file(path).data["certificates"]
    assert cert["continuous"]["load"]["passive"] and cert["discrete"]["load"]["passive"]
    ctrl = controller_from_gain_file(path)
    for m, v, k in [(0.5, 0.5, 1e7), (5.0, 0.2, 1e4), (20.0, 0.2, 3e4)]:
        sim = {"hammer": {"mass_kg": m, "velocity_m_per_s": v, "contact_stiffness_N_per_m": k},
               "duration_s": 1.0}
        r = simulate(GOOD, sim, scenario="hammer", controller=ctrl, delay_samples=1)
        assert r.controller == "runtime" and r.sample_rate_hz == 1000.0 and r.delay_samples == 1
        assert r.reference_constant
        assert r.energy["load"][-1] > 1e-4                 # energy did flow in
        assert r.energy_min["load"] >= -r.energy_tolerance
        assert r.verdict.stable
    assert not certify(BAD, "spring").passive
    r = simulate(BAD, {"hammer": {"mass_kg": 5.0, "velocity_m_per_s": 0.2,
                                  "contact_stiffness_N_per_m": 1e4}, "duration_s": 1.0},
                 scenario="hammer")
    assert r.passivity_violated["spring"]


def test_uncertified_design_oscillates_at_violation_frequency():
    """BAD against a wall of 1e5 N/m: the exact test says the coupled loop is unstable; the
    discrete runtime controller at 1 kHz diverges in simulation, oscillating within 5 % of
    the certificate's worst frequency (the frequency where Re Z_l is most negative)."""
    c = certify(BAD, "load")
    assert not c.passive and math.isfinite(c.worst_omega)
    cs = coupled_stability(BAD, 1e5)
    assert not cs.stable
    r = simulate(BAD, {"collision": {"wall_stiffness_N_per_m": 1e5, "unilateral": False},
                       "duration_s": 2.0}, scenario="collision")
    assert not r.verdict.stable and r.verdict.kind in ("growing", "divergent")
    w_sim = 2 * math.pi * r.verdict.oscillation_hz
    assert abs(w_sim - c.worst_omega) <= 0.05 * c.worst_omega
    assert abs(w_sim - cs.omega_dominant) <= 0.05 * cs.omega_dominant
    # the same design against a wall of 1e7 N/m is coupled-stable (exact), and so simulated
    assert coupled_stability(BAD, 1e7).stable
    r = simulate(BAD, {"collision": {"wall_stiffness_N_per_m": 1e7, "unilateral": False},
                       "duration_s": 2.0}, scenario="collision")
    assert r.verdict.stable


def test_continuous_and_fast_runtime_controllers_agree():
    """The runtime controller at 20 kHz without delay approaches the continuous loop."""
    sim = {"duration_s": 0.6, "substeps": 1, "fixed_load": {"torque_step_N": 10.0}}
    rc = simulate(GOOD, {**sim, "controller": "continuous"}, scenario="fixed_load")
    rr = simulate(GOOD, sim, scenario="fixed_load", sample_rate_hz=20000.0, delay_samples=0)
    tc, tr = rc.series["tau_s"], rr.series["tau_s"][::20]     # both on the 1 ms grid
    assert_allclose(rc.t, rr.t[::20], rtol=0, atol=1e-12)
    assert_allclose(tr, tc, rtol=0, atol=0.01 * 10.0)       # within 1 % of the step


def test_fixed_load_step_bandwidth_matches_continuous():
    """Bandwidth measured from the simulated step (FFT of the step increments) against the
    continuous -3 dB bandwidth of synth.certification.metrics, with the ideal continuous controller."""
    r = simulate(GOOD, {"duration_s": 2.0, "substeps": 1, "controller": "continuous",
                        "sample_rate_hz": 5000.0}, scenario="fixed_load")
    m = r.metrics
    assert m["dc_gain"] == pytest.approx(1.0, abs=1e-6)   # the DOB removes the PD droop
    assert m["bandwidth_hz_measured"] == pytest.approx(m["bandwidth_hz_continuous"], rel=0.03)


def test_collision_outputs_and_plot(tmp_path):
    r = simulate(GOOD, {"duration_s": 1.0}, scenario="collision")
    d = r.to_dict()
    for key in ("scenario", "stable", "peak_force", "energy_min"):
        assert key in d
    assert set(d["energy_min"]) == {"load", "spring"}
    assert r.metrics["first_contact_s"] is not None
    assert r.metrics["max_penetration_m"] > 0
    assert not r.reference_constant and not r.energy_test_valid
    # a step disturbance torque is also a source of energy
    # (50 substeps resolve the 1e7 N/m hammer contact: Simpson error ~ (w h)^4 / 180 ~ 4e-7)
    r = simulate(GOOD, {"duration_s": 0.3, "substeps": 50,
                        "disturbance": {"step_Nm": 0.01, "step_time_s": 0.1}}, scenario="hammer")
    assert r.reference_constant and not r.energy_test_valid
    scale = max(abs(r.work["disturbance"][-1]), abs(r.energy["load"][-1]), abs(r.work["motor"][-1]))
    assert r.work["disturbance"][-1] != 0.0
    assert r.metrics["energy_balance_residual_J"] <= 1e-5 * scale
    r.save_npz(tmp_path / "c.npz")
    z = np.load(tmp_path / "c.npz")
    assert {"t", "tau_s", "tau_e", "x_l", "energy_load", "energy_spring"} <= set(z.files)
    assert plot(r, tmp_path / "c.png") == [tmp_path / "c.png", tmp_path / "c.svg"]
    assert (tmp_path / "c.png").stat().st_size > 10000
    svg = (tmp_path / "c.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and svg.count("<path") > 10


def test_detector_on_synthetic_signals():
    det = DetectorSpec()
    t = np.arange(0, 2.0, 1e-3)
    w = 2 * math.pi * 20
    v = detect(t, 1 + np.exp(-5 * t) * np.sin(w * t), 1.0, det)
    assert v.kind == "stable"
    v = detect(t, 1 + 0.1 * np.sin(w * t), 1.0, det)
    assert v.kind == "sustained" and v.oscillation_hz == pytest.approx(20, rel=0.02)
    v = detect(t, 1 + 0.01 * np.exp(2 * t) * np.sin(w * t), 1.0, det)
    assert v.kind == "growing"
    v = detect(t, np.exp(8 * t), 1.0, det)
    assert v.kind == "divergent"
    # a slow oscillation (2.2 Hz, like a load bouncing on a wall) in a 3 s run: the tail is
    # lengthened to whole periods, so the growth is seen (0.75 s halves would hold < 1 period)
    t3 = np.arange(0, 3.0, 1e-3)
    v = detect(t3, 5 + np.exp(0.5 * t3) * np.sin(2 * math.pi * 2.2 * t3), 1.0, det)
    assert v.kind == "growing" and v.periods_per_half >= 1.0
    v = detect(t3, 5 + np.exp(-0.5 * t3) * np.sin(2 * math.pi * 2.2 * t3), 1.0, det)
    assert v.kind == "stable"
    # below the amplitude threshold: stable even if not decaying
    v = detect(t, 1 + 1e-5 * np.sin(w * t), 1.0, det)
    assert v.kind == "stable"


def test_bad_simulation_spec_one_line_naming_field():
    for bad, field in [({"collision": {"wall_stiffness_N_per_m": 1e9}}, "simulation.collision.wall_stiffness_N_per_m"),
                       ({"scenario": "bounce"}, "simulation.scenario"),
                       ({"hammer": {"mass_kg": "heavy"}}, "simulation.hammer.mass_kg"),
                       ({"typo": 1}, "simulation.typo"),
                       ({"validation": {"environments": []}}, "simulation.validation.environments")]:
        with pytest.raises(SpecError) as e:
            parse_simulation(bad)
        assert str(e.value).startswith(field) and "\n" not in str(e.value)


def test_fixed_load_needs_k_imp():
    with pytest.raises(SimulationError):
        simulate(design("dobm/zero", K_imp=0.0), {}, scenario="fixed_load")

"""synth.deploy.runtime.Controller: its difference equations against the designed controller."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from synth.deploy.discrete import (CHANNELS, continuous_controller_response, discrete_controller_response,
                            discretize)
from synth.model.core import Design, Gains, Structure
from synth.deploy.runtime import Controller
from synth.deploy.controllers import controller_from_design
from tests.fixtures import RFSEA_OFF

PLANT = RFSEA_OFF  # nominal model off by 10 %/20 % (tests/fixtures.py)
STRUCTS = [("none", "zero"), ("none", "proposed"), ("dobm", "zero"), ("dobm", "proposed"),
           ("dobt", "zero"), ("dobt", "original"), ("dobt", "proposed")]
FS = 1000.0
# The paper's fixed design (problems/rfsea_fixed.yaml) with B_imp > 0 so every channel is
# exercised, a corner of the paper's box (K_p = 10, K_d = 0.1, f_dob = 100 Hz) and the other.
DESIGNS = [Gains(1.0, 0.05, 50.0, 141350.0, 10.0), Gains(10.0, 0.1, 100.0, 141350.0, 10.0),
           Gains(0.1, 0.01, 10.0, 141350.0, 10.0)]


def response_from_difference_equations(ctrl, omega):
    """H(e^{jwT}) = C (zI - A)^-1 B + D of the probed state space, per input channel."""
    A, B, C, D = ctrl.state_space()
    T = 1.0 / ctrl.sample_rate_hz
    out = {ch: np.empty(len(omega), complex) for ch in CHANNELS}
    for i, w in enumerate(omega):
        z = np.exp(1j * w * T)
        H = C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D
        for j, ch in enumerate(CHANNELS):
            out[ch][i] = H[0, j]
    return out


@pytest.mark.parametrize("arch,ff", STRUCTS)
@pytest.mark.parametrize("prewarp", [True, False])
def test_difference_equations_are_the_discretised_blocks(arch, ff, prewarp):
    """Runtime step() realises exactly the Tustin blocks composed per synth/model/derive.py
    (DOB algebraic loop solved exactly), from 0.1 Hz to just below Nyquist."""
    d = Design(PLANT, Structure(arch, ff), DESIGNS[0])
    ctrl = controller_from_design(d, FS, prewarp=prewarp)
    w = 2 * math.pi * np.logspace(-1, math.log10(0.49 * FS), 60)
    got = response_from_difference_equations(ctrl, w)
    ref = discrete_controller_response(discretize(d, FS, prewarp=prewarp), w)
    for ch in CHANNELS:
        assert_allclose(got[ch], ref[ch], rtol=1e-8, atol=1e-12, err_msg=ch)


def _deviation(d, fmax_hz, prewarp):
    w = 2 * math.pi * np.linspace(0.1, fmax_hz, 400)
    got = response_from_difference_equations(controller_from_design(d, FS, prewarp=prewarp), w)
    ref = continuous_controller_response(d, w)
    mag = ph = 0.0
    for ch in CHANNELS:
        if np.all(ref[ch] == 0):
            assert np.all(np.abs(got[ch]) == 0), ch
            continue
        r = got[ch] / ref[ch]
        mag = max(mag, float(np.max(np.abs(np.abs(r) - 1))))
        ph = max(ph, float(np.max(np.abs(np.angle(r, deg=True)))))
    return mag, ph


MAG_TOL = 0.01      # 1 % in magnitude (issue 4)
PHASE_TOL = 1.0     # 1 degree


@pytest.mark.parametrize("arch,ff", STRUCTS)
@pytest.mark.parametrize("gains", DESIGNS)
def test_matches_continuous_controller_below_fs_over_20(arch, ff, gains):
    """Plain Tustin (prewarp=False): every input channel within 1 % and 1 deg of the
    continuous controller of synth/model/derive.py up to fs/20 (measured worst: 0.93 %, 0.27 deg)."""
    d = Design(PLANT, Structure(arch, ff), gains)
    mag, ph = _deviation(d, FS / 20, prewarp=False)
    assert mag < MAG_TOL and ph < PHASE_TOL, (mag, ph)


def test_tustin_warping_bounds_the_match_at_fs_over_10():
    """Known answer (analysis): the derivative-dominated channel tau_s -> u of the plain PD
    loop deviates by the Tustin warp tan(pi f/fs)/(pi f/fs) - 1 = 3.4 % at f = fs/10, so the
    1 % bound cannot hold up to fs/10 for any Tustin discretisation."""
    d = Design(PLANT, Structure("none", "zero"), Gains(0.0, 0.05, 50.0, 0.0))
    f = FS / 10
    w = np.array([2 * math.pi * f])
    got = response_from_difference_equations(controller_from_design(d, FS, prewarp=False), w)
    ratio = got["tau_s"][0] / continuous_controller_response(d, w)["tau_s"][0]
    x = math.pi * f / FS
    rolloff = 1 / abs(1 + 1j * math.tan(x) * 2 * FS / (2 * math.pi * 10 * FS))
    assert_allclose(abs(ratio), math.tan(x) / x * rolloff, rtol=1e-9)
    assert abs(ratio) - 1 > MAG_TOL


def test_prewarp_at_q_cutoff_scales_low_frequencies():
    """Pre-warping at f_dob = 100 Hz rescales s near DC by k = (pi f/fs)/tan(pi f/fs) = 0.967;
    the DOB integrator 1/(1 - Q) ~ w_q/(2 zeta s) gains 1/k: the tau_s channel (K_d = 0) is
    3.4 % off even at 0.1 Hz (why prewarp=False exists).  Plain Tustin is exact there."""
    d = Design(PLANT, Structure("dobm", "zero"), Gains(1.0, 0.0, 100.0, 141350.0))
    w = np.array([2 * math.pi * 0.1])
    ref = continuous_controller_response(d, w)["tau_s"][0]
    x = math.pi * 100.0 / FS
    for prewarp, expected in ((True, math.tan(x) / x), (False, 1.0)):
        got = response_from_difference_equations(controller_from_design(d, FS, prewarp=prewarp), w)
        assert_allclose(abs(got["tau_s"][0] / ref), expected, rtol=1e-4)


def test_sine_drive_matches_difference_equation_response():
    """Independent measurement: drive tau_s with a 20 Hz sine, fit the steady state."""
    d = Design(PLANT, Structure("dobt", "proposed"), DESIGNS[0])
    ctrl = controller_from_design(d, FS)
    f = 20.0
    n = 4000
    k = np.arange(n)
    x = np.sin(2 * math.pi * f * k / FS)
    u = np.array([ctrl.step(xi, 0.0, 0.0, 0.0) for xi in x])
    tail = slice(2000, n)
    # the DOB integrates (1 - Q has a zero at DC): allow a constant offset in the fit
    M = np.column_stack([np.sin(2 * math.pi * f * k / FS), np.cos(2 * math.pi * f * k / FS),
                         np.ones(n)])[tail]
    (a, b, _c), *_ = np.linalg.lstsq(M, u[tail], rcond=None)
    measured = a + 1j * b    # u = Im[H e^{jwk}] = a sin + b cos with H = a + j b
    ref = response_from_difference_equations(ctrl, np.array([2 * math.pi * f]))["tau_s"][0]
    assert_allclose(measured, ref, rtol=1e-6)


def test_reset_and_determinism():
    d = Design(PLANT, Structure("dobm", "proposed"), DESIGNS[0])
    ctrl = controller_from_design(d, FS)
    rng = np.random.default_rng(0)
    inputs = rng.standard_normal((200, 4))
    first = [ctrl.step(*r) for r in inputs]
    ctrl.reset()
    assert list(ctrl.state) == [0.0] * len(ctrl.state)
    again = [ctrl.step(*r) for r in inputs]
    assert first == again


def test_step_signs_follow_derive():
    """Static checks of the sign conventions, DOB off: u = C (tau_ref - tau_s) + C_ff tau_ref,
    with C = N K_p at DC (normalised) and tau_ref = K_imp theta_l + B_imp omega_l."""
    g = Gains(K_p=2.0, K_d=0.0, f_dob_hz=50.0, K_imp=1000.0, B_imp=5.0)
    ctrl = controller_from_design(Design(PLANT, Structure("none", "zero"), g), FS)
    N = PLANT.N
    assert_allclose(ctrl.step(3.0, 0.0, 0.0, 0.0), -N * 2.0 * 3.0, rtol=1e-12)
    ctrl.reset()
    assert_allclose(ctrl.step(0.0, 0.0, 1e-3, 0.2), N * 2.0 * (1.0 + 1.0), rtol=1e-12)
    assert ctrl.tau_ref == pytest.approx(2.0)
    raw = controller_from_design(Design(PLANT, Structure("none", "zero", "raw"), g), FS)
    assert_allclose(raw.step(3.0, 0.0, 0.0, 0.0), -2.0 * 3.0, rtol=1e-12)


def test_dob_integrates_a_constant_motor_velocity():
    """Open loop, constant omega_m: 1 - Q has a zero at DC, so u ramps with slope
    -w_q Bh_m omega_m / (2 zeta) [N m/s] (analytic: -F/(1-Q) ~ -(w_q/2 zeta)(Jh_m + Bh_m/s));
    plain Tustin keeps the integrator gain exact.  dhat = v - u holds every sample."""
    g = Gains(K_p=1.0, K_d=0.05, f_dob_hz=50.0, K_imp=0.0, q_damping=0.8)
    ctrl = controller_from_design(Design(PLANT, Structure("dobm", "zero"), g), FS, prewarp=False)
    u = [ctrl.step(0.0, 10.0, 0.0, 0.0) for _ in range(3000)]
    assert_allclose(ctrl.dhat, -u[-1], rtol=1e-12)       # v = 0: u = -dhat
    slope = (u[-1] - u[-2]) * FS
    assert_allclose(slope, -g.w_q * PLANT.Bh_m * 10.0 / (2 * 0.8), rtol=1e-9)


def test_invalid_construction():
    with pytest.raises(ValueError, match="architecture"):
        Controller("pid", {}, 0.0, 0.0, FS)
    d = discretize(Design(PLANT, Structure("dobm", "zero"), DESIGNS[0]), FS)
    secs = dict(d.sections, Q=None)
    with pytest.raises(ValueError, match="section Q"):
        Controller("dobm", secs, 0.0, 0.0, FS)

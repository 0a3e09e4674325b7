"""Z-region and torque-tracking bandwidth (synth.certification.metrics).

Cross-checks: the adaptive quadrature against a dense trapezoid rule (independent
method), the stated tail bound against the numerically integrated tail, and the
bandwidth against python-control's ``bandwidth``.
"""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import integrate

from synth.certification.interval import kimp_interval
from synth.certification.metrics import (MetricError, _Ratio, torque_bandwidth, z_region, z_region_result,
                           z_region_value)
from synth.model.core import Design, Gains, PortModel, Structure
from synth.spec.problem import load_spec

SPEC = load_spec("problems/rfsea_icra2020_continuous.yaml")
PLANT = SPEC.plant_model
GAINS = Gains(K_p=1.0, K_d=0.01, f_dob_hz=25.0, K_imp=0.0)
CASES = [("none", "zero", GAINS), ("none", "proposed", GAINS), ("dobm", "zero", GAINS),
         ("dobm", "proposed", GAINS),
         ("dobt", "proposed", GAINS),
         ("dobt", "original", Gains(K_p=1.0, K_d=0.1, f_dob_hz=100.0, K_imp=0.0))]


def _design(a, f, g=GAINS):
    return Design(PLANT, Structure(a, f), g)


@pytest.mark.parametrize("a,f,g", CASES)
def test_z_region_matches_dense_trapezoid(a, f, g):
    d = _design(a, f, g)
    z = z_region_result(d, "load")
    assert z.k_imp == kimp_interval(d, "load").hi
    r = _Ratio(PortModel.from_design(d.with_gains(K_imp=z.k_imp)), z.k_imp, 0.0)
    w = np.geomspace(z.omega_lo, z.omega_max, 3_000_000)
    brute = np.trapezoid(r.integrand(w), w)
    # trapezoid on 3e6 log points: relative error ~1e-9 here; quad's own estimate is smaller
    assert_allclose(z.value, brute, rtol=1e-7)
    assert z.error_bound < 1e-5
    assert z.value > 0


@pytest.mark.parametrize("a,f,g", CASES[:3])
def test_tail_bound_is_a_bound(a, f, g):
    d = _design(a, f, g)
    k = kimp_interval(d, "load").hi
    r = _Ratio(PortModel.from_design(d.with_gains(K_imp=k)), k, 0.0)
    for W in (1e3, 1e5, 1e7):
        c = r.tail_constant(W)
        assert c is not None
        actual = integrate.quad(lambda u: float(r.integrand(math.exp(u))) * math.exp(u),
                                math.log(W), math.log(W) + 40, limit=400, epsrel=1e-12)[0]
        assert actual <= c / W
        assert actual > 0.5 * c / W  # and not a vacuous one (the decay really is c / w^2)


def test_z_region_zero_impedance_is_zero():
    z = z_region_value(_design("dobm", "zero"), 0.0)
    assert z.value == 0.0


def test_z_region_increases_with_k_imp():
    d = _design("dobm", "zero")
    vals = [z_region_value(d, k).value for k in (1e3, 1e4, 1e5)]
    assert vals[0] < vals[1] < vals[2]


def test_z_region_float_api_matches_result():
    d = _design("none", "zero")
    assert z_region(d, "load") == z_region_result(d, "load").value


def test_z_region_refuses_divergent_and_infeasible():
    d = _design("none", "zero", Gains(K_p=1.0, K_d=0.01, f_dob_hz=25.0, K_imp=1e4, B_imp=1.0))
    with pytest.raises(MetricError, match="diverges"):
        z_region_value(d)
    # finite truncation is allowed (no tail bound claimed)
    z = z_region_value(d, omega_max=1e4)
    assert math.isinf(z.tail_bound) and z.value > 0
    with pytest.raises(MetricError, match="no passive K_imp"):
        z_region_result(_design("dobt", "zero"), "load")


@pytest.mark.parametrize("a,f", [("none", "zero"), ("dobm", "zero"), ("dobt", "proposed")])
def test_torque_bandwidth_matches_python_control(a, f):
    import control

    d = _design(a, f)
    pm = PortModel.from_design(d)
    tf = control.tf(np.array(pm.forms["N_ref"], float)[::-1], np.array(pm.forms["Delta"], float)[::-1])
    bw = torque_bandwidth(d)
    # half-power point (-10 log10 2 = -3.0103 dB); python-control finds it by its own root search
    assert_allclose(bw.omega, control.bandwidth(tf, dbdrop=-10 * math.log10(2.0)), rtol=1e-6)
    assert_allclose(bw.dc_gain, pm.rendered_ratio_per_kimp, rtol=1e-12)
    # -3 dB point: |T(j w_b)| = |T(0)| / sqrt(2)
    assert_allclose(abs(pm.torque_tracking(bw.omega)), abs(bw.dc_gain) / math.sqrt(2), rtol=1e-9)


@pytest.mark.parametrize("K_p", [0.05, 0.1, 0.3])
def test_z_region_known_answer_bode_integral(K_p):
    """Analytic known answer (Bode's sensitivity integral).  For eps = K_imp N_ref/(s N_w)
    of relative degree 1, with no poles in Re s > 0 and 1 + eps (the zeros of Z_u)
    minimum phase, int_0^inf ln|1 + eps(jw)| dw = (pi/2) lim_{s->inf} s eps(s).  Without
    a DOB lim s eps = K_imp g N K K_d / (J_m K) = K_imp N^2 K_d / J_m (normalised C).
    At low K_p, ln|1 + eps| >= 0 on the whole axis (no breakpoints), so the Z-region
    (the integral of |ln|.||) equals that value."""
    k_imp = 1e4
    d = _design("none", "zero", Gains(K_p=K_p, K_d=0.05, f_dob_hz=50.0, K_imp=k_imp))
    pm = PortModel.from_design(d)
    zeros_zu = np.roots(pm.numerator[::-1])
    assert np.all(zeros_zu.real < 0)  # minimum phase: the theorem applies
    z = z_region_value(d)
    assert z.breakpoints == 0
    expected = math.pi / 2 * k_imp * PLANT.N ** 2 * 0.05 / PLANT.J_m
    # the integrand is >= 0, so the neglected head and tail only add: the stated bounds
    # must bracket the analytic value
    assert z.value - z.quad_error - 1e-12 <= expected <= z.value + z.error_bound + 1e-12
    assert_allclose(z.value, expected, rtol=1e-9)

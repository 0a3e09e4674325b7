"""synth.deploy.discrete: block transfer functions, Tustin sections, sampled-data re-check."""
from dataclasses import replace
import math
import warnings

import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose

from synth.model import derive
from synth.certification.certify import certify
from synth.deploy.discrete import (SOS, TF, DiscretePassivityWarning, continuous_blocks,
                            continuous_z_spring_from_blocks, discrete_check, discretize,
                            sampled_loop_poles, sampled_re_z_spring, sampled_re_z_spring_expr,
                            sampled_z_spring, tustin)
from synth.model.core import Design, Gains, PortModel, Structure
from tests.fixtures import RFSEA, RFSEA_OFF

# The RFSEA of problems/rfsea_icra2020_continuous.yaml (the paper's Table sys_params, spring coordinates).
PLANT = RFSEA
# Nominal model deliberately off by 10 %/20 % so Jh_m/Bh_m cannot be confused with J_m/B_m,
# and the controller's K, N off by +15 % / -10 % so Kh/Nh cannot be confused with K/N.
PLANT_OFF = replace(RFSEA_OFF, Kh=RFSEA.K * 1.15, Nh=RFSEA.N * 0.9)
STRUCTS = [("none", "zero"), ("none", "original"), ("none", "proposed"), ("dobm", "zero"),
           ("dobm", "original"), ("dobm", "proposed"), ("dobt", "zero"), ("dobt", "original"),
           ("dobt", "proposed")]
GAINS = Gains(K_p=1.0, K_d=0.05, f_dob_hz=50.0, K_imp=0.5 * 141350.0, B_imp=20.0, q_damping=0.8)


def design(arch, ff, gains=GAINS, plant=PLANT_OFF, conv="normalized"):
    return Design(plant, Structure(arch, ff, conv), gains)


@pytest.mark.parametrize("arch,ff", STRUCTS)
def test_feedforward_matches_derive(arch, ff):
    """C_ff coefficients equal synth.model.derive.feedforward_polys with the numbers substituted."""
    d = design(arch, ff)
    p, g = d.plant, d.gains
    subs = {derive.P["K"]: p.K, derive.P["N"]: p.N, derive.P["Jh_m"]: p.Jh_m,
            derive.P["Bh_m"]: p.Bh_m, derive.P["Kh"]: p.Kh, derive.P["Nh"]: p.Nh,
            derive.P["w_q"]: g.w_q, derive.P["zeta"]: g.q_damping}
    cn, cd = derive.feedforward_polys(arch, ff)
    s_vals = 1j * np.array([0.3, 7.0, 120.0, 900.0, 4000.0])
    ref = [complex(sp.N((cn / cd).subs(subs).subs(derive.s, v))) for v in s_vals]
    assert_allclose(continuous_blocks(d)["C_ff"](s_vals), ref, rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("arch,ff", STRUCTS)
@pytest.mark.parametrize("conv", ["normalized", "raw"])
def test_block_reduction_reproduces_generated_port(arch, ff, conv):
    """Two methods: Z_s from the blocks (our reduction) vs the sympy-generated closed form."""
    d = design(arch, ff, conv=conv)
    w = np.logspace(-2, 5, 80)
    assert_allclose(continuous_z_spring_from_blocks(d, w), PortModel.from_design(d).z_spring(w),
                    rtol=1e-10)


def test_nominal_inverse_blocks():
    d = design("dobt", "zero")
    b = continuous_blocks(d)
    s = 1j * np.array([1.0, 300.0])
    p = d.plant
    assert_allclose(b["P_inv"](s), (s * (p.Jh_m * s + p.Bh_m) + p.Kh * p.Nh**2) / (p.Kh * p.Nh))
    assert_allclose(b["F"](s), b["Q"](s) * b["P_inv"](s), rtol=1e-13)
    dm = continuous_blocks(design("dobm", "zero"))
    assert_allclose(dm["F"](s), dm["Q"](s) * (p.Jh_m * s + p.Bh_m), rtol=1e-13)
    assert continuous_blocks(design("none", "zero"))["Q"] is None


def test_tustin_is_the_bilinear_substitution():
    """H_d(z) = H(c (z-1)/(z+1)) exactly, for second- and first-order blocks."""
    c = 1987.0
    z = np.exp(1j * np.array([0.01, 0.3, 1.0, 2.5]))
    sz = c * (z - 1) / (z + 1)
    for tf in (TF((3.0, 0.2, 1e-3), (5.0, 0.7, 2e-3)), TF((3.0, 0.2), (5.0, 0.7)),
               TF((3.0,), (5.0, 0.7, 2e-3)), TF((2.0,), (1.0,))):
        sec = tustin(tf, c)
        assert_allclose(sec(z), tf(sz), rtol=1e-12)
    first = tustin(TF((3.0, 0.2), (5.0, 0.7)), c)
    assert first.b2 == 0.0 and first.a2 == 0.0   # no spurious pole at z = -1


def test_sos_convention_is_the_difference_equation():
    """The documented convention y[k] = b0 u[k] + b1 u[k-1] + b2 u[k-2] - a1 y[k-1] - a2 y[k-2]
    has the frequency response SOS.__call__ claims (impulse response -> DTFT)."""
    sec = SOS(0.2, -0.1, 0.05, -1.1, 0.4)
    n = 400
    u = np.zeros(n); u[0] = 1.0
    y = np.zeros(n)
    for k in range(n):
        y[k] = (sec.b0 * u[k] + sec.b1 * (u[k - 1] if k >= 1 else 0) + sec.b2 * (u[k - 2] if k >= 2 else 0)
                - sec.a1 * (y[k - 1] if k >= 1 else 0) - sec.a2 * (y[k - 2] if k >= 2 else 0))
    th = np.array([0.05, 0.7, 2.0])
    dtft = np.array([np.sum(y * np.exp(-1j * t * np.arange(n))) for t in th])
    assert_allclose(sec(np.exp(1j * th)), dtft, rtol=1e-10)


def test_prewarp_matches_q_exactly_at_its_cutoff():
    d = design("dobm", "zero")
    b = discretize(d, 1000.0)
    wq = d.gains.w_q
    qc = continuous_blocks(d)["Q"](1j * wq)
    assert_allclose(b.sections["Q"](np.exp(1j * wq / 1000.0)), qc, rtol=1e-12)
    assert b.prewarp_hz == 50.0
    # DC gain of Q preserved exactly (up to rounding)
    assert_allclose(b.sections["Q"](1.0), 1.0, rtol=1e-14)
    plain = discretize(d, 1000.0, prewarp=False)
    assert plain.prewarp_hz is None
    assert abs(plain.sections["Q"](np.exp(1j * wq / 1000.0)) - qc) > 1e-3


def test_derivative_rolloff_pole():
    """Documented: C has one pole at z = (2/T - w_d)/(2/T + w_d), w_d = 2 pi 10 fs."""
    b = discretize(design("none", "zero"), 1000.0)
    wd = 2 * math.pi * 1e4
    pole = (2e3 - wd) / (2e3 + wd)
    assert_allclose(-b.sections["C"].a1, pole, rtol=1e-12)
    assert b.sections["C"].a2 == 0.0
    assert b.derivative_rolloff_hz == 1e4


def test_q_cutoff_above_nyquist_rejected():
    d = design("dobm", "zero", gains=Gains(1.0, 0.05, 600.0, 1e4))
    with pytest.raises(ValueError, match="Nyquist"):
        discretize(d, 1000.0)


@pytest.mark.parametrize("arch,ff", [("none", "zero"), ("dobm", "proposed"), ("dobt", "proposed")])
def test_sampled_data_converges_to_continuous(arch, ff):  # noqa: D103
    """As fs -> inf with no delay, the sampled-data Z_s tends to the continuous Z_s, and the
    sampled-data load margin tends to the exact continuous margin (synth.certification.certify)."""
    d = design(arch, ff, plant=PLANT)
    w = np.logspace(-1, 3, 40)
    zc = PortModel.from_design(d).z_spring(w)
    zs = sampled_z_spring(d, w, 1e6, 0)
    assert_allclose(zs, zc, rtol=2e-3)
    chk = discrete_check(d, 1e6, 0, continuous=None)
    cert = certify(d, "load")
    assert chk["load"].stable
    assert abs(chk["load"].margin - cert.margin) <= 2e-3 * abs(cert.margin)
    assert_allclose(chk["load"].margin - chk["spring"].margin, PLANT.B_l, rtol=1e-12)


def test_delay_costs_passivity_and_is_flagged():
    """The computation delay lowers the sampled-data margin; when a continuous-passive
    design loses passivity the check says so and warns (DiscretePassivityWarning)."""
    d = design("dobt", "proposed", plant=PLANT, gains=Gains(1.0, 0.05, 50.0, 141350.0, 0.0))
    cont = {"load": certify(d, "load")}   # flag the load port only
    assert cont["load"].passive
    m = [discrete_check(d, 1000.0, k, continuous=cont)["load"].margin for k in (0, 1, 2)]
    assert m[0] > m[1] > m[2]
    # required margin just below / above the sampled-data margin: the boundary
    ok = discrete_check(d, 1000.0, 1, required_margin=m[1] - 1e-6, continuous=cont)
    assert ok["load"].passive and not ok["load"].lost_passivity
    with pytest.warns(DiscretePassivityWarning, match="load port"):
        bad = discrete_check(d, 1000.0, 1, required_margin=m[1] + 1e-6, continuous=cont)
    assert not bad["load"].passive and bad["load"].lost_passivity
    assert "below required margin" in bad["load"].reason


def test_long_delay_destabilises_the_sampled_loop():
    """A stiff torque loop with many samples of delay is unstable (poles outside |z| = 1);
    the stability part of the check is independent of the real-part grid."""
    d = design("none", "zero", plant=PLANT, gains=Gains(10.0, 0.1, 50.0, 1e4))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DiscretePassivityWarning)
        fast = discrete_check(d, 1000.0, 0)
        slow = discrete_check(d, 1000.0, 12)
    assert fast["load"].stable
    assert not slow["load"].stable and not slow["load"].passive
    assert slow["load"].max_pole_modulus > 1.0


def test_loop_poles_match_a_time_domain_simulation():
    """Independent check of the sampled loop: simulate runtime controller + exact ZOH plant
    and compare the decay rate with the dominant eigenvalue modulus."""
    from scipy.linalg import expm

    from synth.deploy.controllers import controller_from_design

    d = design("dobm", "zero", plant=PLANT, gains=Gains(1.0, 0.05, 50.0, 1e4))
    b = discretize(d, 1000.0)
    poles = sampled_loop_poles(d, b, 1)
    rho = np.max(np.abs(poles))
    ctrl = controller_from_design(d, 1000.0, 1)
    p = d.plant
    A = np.array([[-p.B_m / p.J_m, -p.N / p.J_m], [p.K * p.N, 0.0]])
    E = expm(np.block([[A, np.array([[1 / p.J_m], [0.0]])], [np.zeros((1, 3))]]) * 1e-3)
    Phi, Gam = E[:2, :2], E[:2, 2]
    x = np.array([0.0, 1.0])   # 1 N initial spring force
    u_prev = 0.0
    norms = []
    for k in range(3000):
        u = ctrl.step(x[1], x[0], 0.0, 0.0)
        x = Phi @ x + Gam * u_prev
        u_prev = u
        norms.append(abs(x[1]) + abs(u))
    rate = (np.max(norms[2000:2100]) / np.max(norms[1000:1100])) ** (1 / 1000)
    assert_allclose(rate, rho, rtol=2e-3)


def test_sampled_re_z_spring_grid_function():
    d = design("dobt", "proposed", plant=PLANT)
    w = np.linspace(1.0, 3000.0, 7)
    assert_allclose(sampled_re_z_spring(d, w, 1000.0, 1), sampled_z_spring(d, w, 1000.0, 1).real)


def _simulated_z_spring(d, fs, delay, periods, samples, sub=20, settle=2000):
    """Independent measurement of the sampled-data Z_s: the runtime controller in closed
    loop with the exact continuous plant (w_m, tau_s; ZOH input, `delay` samples late),
    the load velocity w_l = sin(w t) imposed, w = 2 pi periods / (samples T); the
    fundamental of the continuous tau_s(t) is projected over `samples` samples (the
    steady state is periodic with that window) on `sub` points per sample."""
    from scipy.linalg import expm

    from synth.deploy.controllers import controller_from_design

    T = 1.0 / fs
    w = 2 * math.pi * periods / (samples * T)
    p = d.plant
    A = np.zeros((4, 4))            # x = (w_m, tau_s, sin wt, cos wt)
    A[0, 0], A[0, 1], A[1, 0], A[1, 2] = -p.B_m / p.J_m, -p.N / p.J_m, p.K * p.N, p.K
    A[2, 3], A[3, 2] = w, -w
    Bu = np.array([[1 / p.J_m], [0.0], [0.0], [0.0]])
    h = T / sub
    E = expm(np.block([[A, Bu], [np.zeros((1, 5))]]) * h)
    Phi, Gam = E[:4, :4], E[:4, 4]
    ctrl = controller_from_design(d, fs, delay)
    x = np.array([0.0, 0.0, 0.0, 1.0])
    line = [0.0] * delay
    n0 = samples * math.ceil(settle / samples)
    acc = 0j
    for k in range(n0 + samples):
        u = ctrl.step(x[1], x[0], (1.0 - x[3]) / w, x[2])   # theta_l = int_0^t sin
        if delay:
            line.append(u)
            u = line.pop(0)
        for j in range(sub):
            if k >= n0:
                acc += x[1] * np.exp(-1j * w * (k * sub + j) * h) * h
            x = Phi @ x + Gam * u
    # w_l = Im e^{jwt}, tau_s = Im(Z e^{jwt}): the projection 2/T_w int tau e^{-jwt} is Z/j
    return w, 1j * 2 * acc / (samples * T)


@pytest.mark.parametrize("arch,ff", [("none", "proposed"), ("dobm", "proposed"), ("dobt", "proposed")])
def test_sampled_data_z_matches_time_domain_sampled_loop(arch, ff):
    """Two methods: the frequency-domain sampled-data Z_s (exact ZOH plant, all aliases)
    against a simulation of the sampled loop with the exact continuous plant.  Measured
    agreement 1e-12 .. 1.3e-9.  The first-harmonic approximation (aliasing=False) is
    visibly worse for DOBm, which feeds back the motor velocity (relative degree 1 to u):
    2.8e-5 at 31 rad/s."""
    d = design(arch, ff, plant=PLANT, gains=Gains(1.0, 0.05, 50.0, 141350.0, 5.0))
    for periods, samples in ((1, 200), (1, 20), (3, 8)):      # 31, 314, 2356 rad/s
        w, z_sim = _simulated_z_spring(d, 1000.0, 1, periods, samples)
        z_fd = sampled_z_spring(d, np.array([w]), 1000.0, 1)[0]
        assert abs(z_fd - z_sim) <= 1e-8 * abs(z_sim), (w, z_fd, z_sim)
    if arch == "dobm":
        w, z_sim = _simulated_z_spring(d, 1000.0, 1, 1, 200)
        z_fh = sampled_z_spring(d, np.array([w]), 1000.0, 1, aliasing=False)[0]
        assert abs(z_fh - z_sim) > 1e-5 * abs(z_sim)


@pytest.mark.parametrize("arch,ff", STRUCTS)
def test_real_arithmetic_expression_matches_numpy_and_casadi(arch, ff):
    """sampled_re_z_spring_expr (real arithmetic, for the NLP) equals sampled_re_z_spring on
    floats, and on CasADi symbols after substitution; its gradient is finite."""
    import casadi as ca

    p, st = PLANT_OFF, Structure(arch, ff)
    g = Gains(1.3, 0.04, 60.0, 120000.0, 7.0, 0.9)
    w = np.logspace(-2, math.log10(0.999 * math.pi * 1000.0), 25)
    ref = sampled_re_z_spring(Design(p, st, g), w, 1000.0, 1)
    got = np.array(sampled_re_z_spring_expr(p, st, g.K_p, g.K_d, g.f_dob_hz, g.K_imp, g.B_imp,
                                            g.q_damping, w, 1000.0, 1))
    # the SOS path evaluates 1 - Q near z = 1 with cancellation; the expression does not
    assert_allclose(got, ref, rtol=1e-8, atol=1e-8)
    x = ca.SX.sym("x", 5)
    e = ca.vertcat(*sampled_re_z_spring_expr(p, st, x[0], x[1], x[2], x[3], x[4], g.q_damping,
                                             w, 1000.0, 1))
    fn = ca.Function("f", [x], [e, ca.jacobian(e, x)])
    val, jac = fn([g.K_p, g.K_d, g.f_dob_hz, g.K_imp, g.B_imp])
    assert_allclose(np.array(val).ravel(), got, rtol=1e-12, atol=1e-12)
    assert np.all(np.isfinite(np.array(jac)))


def test_tustin_matches_scipy_bilinear_where_scipy_is_well_conditioned():
    """A second method for the bilinear map: scipy.signal.bilinear (fs = c/2), on random
    blocks of order <= 2 scaled so that scipy's normalisation keeps every coefficient."""
    from scipy.signal import bilinear

    rng = np.random.default_rng(7)
    for _ in range(300):
        n = int(rng.integers(0, 3))
        num = rng.normal(size=int(rng.integers(1, n + 2))) * 10.0 ** rng.uniform(-2, 2)
        den = np.abs(rng.normal(size=n + 1)) + 0.1
        c = 2.0 * 10.0 ** rng.uniform(2, 4)
        got = tustin(TF(tuple(num), tuple(den)), c)
        b, a = bilinear(num[::-1], den[::-1], fs=c / 2.0)
        b = list(b) + [0.0] * (3 - len(b))
        a = list(a) + [0.0] * (3 - len(a))
        assert_allclose([got.b0, got.b1, got.b2], b, rtol=1e-10, atol=1e-12 * max(map(abs, b)))
        assert_allclose([got.a1, got.a2], a[1:], rtol=1e-10, atol=1e-12)


def test_tustin_keeps_coefficients_of_small_blocks():
    """Where scipy's bilinear drops coefficients (below 1e-14), the map keeps them: the
    derivative 1e-20 s / (1e-3 s + 1) at c = 2000 is b = 1e-20 c / (1e-3 c + 1) (1, -1),
    a1 = (1 - 1e-3 c) / (1e-3 c + 1) (the map worked by hand)."""
    c = 2000.0
    got = tustin(TF((0.0, 1e-20), (1.0, 1e-3)), c)
    k = 1e-20 * c / (1e-3 * c + 1.0)
    assert_allclose([got.b0, got.b1, got.b2], [k, -k, 0.0], rtol=1e-12, atol=0)
    assert_allclose([got.a1, got.a2], [(1.0 - 1e-3 * c) / (1e-3 * c + 1.0), 0.0], rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("h", [1e-3, 2.5e-4, 2e-3])
def test_zoh_is_scipy_cont2discrete(h):
    """synth.model.plant_ss.zoh (scipy.linalg.expm of the block matrix, without importing
    scipy.signal) equals scipy.signal.cont2discrete(method="zoh") bit for bit, for the plant
    and for a random 4-state, 2-input system."""
    from scipy.signal import cont2discrete

    from synth.model.plant_ss import zoh

    p = PLANT
    A = np.array([[-p.B_m / p.J_m, -p.N / p.J_m], [p.K * p.N, 0.0]])
    b = np.array([1.0 / p.J_m, 0.0])
    rng = np.random.default_rng(3)
    A2, B2 = rng.normal(size=(4, 4)) * 50, rng.normal(size=(4, 2))
    for a, bb in ((A, b), (A2, B2)):
        Ad, Bd = zoh(a, bb, h)
        B_2d = np.reshape(bb, (a.shape[0], -1))
        ref = cont2discrete((a, B_2d, np.zeros((1, a.shape[0])), np.zeros((1, B_2d.shape[1]))),
                            h, method="zoh")
        assert np.array_equal(Ad, ref[0])
        assert np.array_equal(Bd, ref[1][:, 0] if np.ndim(bb) == 1 else ref[1])

"""synth.deploy.sampled_exact: the exact (lifted) sampled-data passivity certificate.

Cross-checks (docs/sampled-data.md):
(a) at least as strict as the single-sinusoid check of synth.deploy.discrete, every structure;
(b) the brute-force truncated lifted operator (built entry by entry) converges to it;
(c) an independent time-domain run (runtime controller, exact continuous plant) reproduces
    the predicted port power and shows net energy out just past the boundary only;
(d) boundary: numerically passive at the margin, provably not passive just above it.
"""
from dataclasses import replace
import math
from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose
import pytest

from synth.deploy.discrete import discrete_check
from synth.model.core import Design, Gains, Structure
from synth.deploy import sampled_exact as se
from synth.spec.problem import load_spec

ROOT = Path(__file__).resolve().parents[1]
PLANT = load_spec(ROOT / "problems" / "rfsea_icra2020_continuous.yaml").plant.to_plant()
FS, DELAY = 1000.0, 1
WS = 2 * math.pi * FS

# Gains written by `synth synthesize` at commit 3405ea8 (the branch point): the three designs
# of problems/rfsea_1khz.yaml (1 N s/m of single-sinusoid load-port margin enforced at 1 kHz,
# one sample of delay) and the continuous optima of problems/rfsea_icra2020_continuous.yaml.
KHZ = {
    "none/proposed": dict(K_p=7.2334445864589005, K_d=0.1, f_dob_hz=50.0, K_imp=145168.2486287338),
    "dobm/proposed": dict(K_p=9.843051652891338, K_d=0.1, f_dob_hz=99.99999986213483,
                          K_imp=145826.97508476482),
    "dobt/proposed": dict(K_p=0.10000000202352388, K_d=0.031667824747780474, f_dob_hz=100.0,
                          K_imp=168629.17919209198),
}
PAPER = {
    "none/zero": dict(K_p=10.0, K_d=0.1, f_dob_hz=50.0, K_imp=158055.4404062994),
    "none/proposed": dict(K_p=9.592484006138106, K_d=0.1, f_dob_hz=50.0, K_imp=145840.51895006667),
    "dobm/zero": dict(K_p=9.999999561165303, K_d=0.0999999989608982, f_dob_hz=99.99999311556132,
                      K_imp=145476.18466472093),
    "dobm/proposed": dict(K_p=1.875846932178265, K_d=0.1, f_dob_hz=10.000000009671634,
                          K_imp=146545.87891216058),
    "dobt/zero": dict(K_p=0.9595630265269343, K_d=0.1, f_dob_hz=10.0, K_imp=185958.77019052135),
    "dobt/original": dict(K_p=4.595784767185726, K_d=0.1, f_dob_hz=100.0, K_imp=175790.9779518561),
    "dobt/proposed": dict(K_p=0.10000053491607552, K_d=0.0999999894907376,
                          f_dob_hz=99.99999910250722, K_imp=175045.22206491188),
}


def design(label, gains, plant=PLANT):
    arch, ff = label.split("/")
    return Design(plant, Structure(arch, ff), Gains(**gains))


CASES = [("1khz", k, g) for k, g in KHZ.items()] + [("paper", k, g) for k, g in PAPER.items()]


@pytest.mark.parametrize("src,label,gains", CASES, ids=[f"{s}-{k}" for s, k, _ in CASES])
def test_at_least_as_strict_as_single_sinusoid(src, label, gains):
    # (a): e_0 is one direction of the lifted operator, so the exact margin is <= the
    # single-sinusoid one; both are numeric minima over theta (tolerance for the grids)
    d = design(label, gains)
    old = discrete_check(d, FS, DELAY, warn=False)["load"].margin
    new, w = se.numeric_margin(d, FS, DELAY)
    assert new <= old + 1e-6
    if src == "1khz":
        assert old >= 1.0 - 1e-5                          # what the spec enforces
        assert 0.7 < new < 0.99                           # the issue: ~0.78 with 21 aliases


def test_rfsea_1khz_loses_about_a_fifth_of_the_margin():
    m = {k: se.numeric_margin(design(k, g), FS, DELAY)[0] for k, g in KHZ.items()}
    assert_allclose(min(m.values()), 0.774, atol=2e-3)    # dobt/proposed, measured
    assert min(m, key=m.get) == "dobt/proposed"


def test_brute_force_converges_from_above():
    # (b): the (2N+1)-alias section of M(theta), built entry by entry from the definition
    # (no rank structure), has lambda_min decreasing in N towards the structured value
    d = design("dobt/proposed", KHZ["dobt/proposed"])
    exact, w = se.numeric_margin(d, FS, DELAY)
    loop = se._Loop(d, FS, DELAY, "load")
    at_w = float(se._NumericLifted(loop, np.array([w / FS]), 64).margins()[0])
    assert_allclose(at_w, exact, atol=5e-6)               # bisection resolution
    lam = [se.brute_force_margin(d, FS, DELAY, n, omega=w)[0] for n in (8, 16, 32, 64)]
    assert all(a >= b - 1e-12 for a, b in zip(lam, lam[1:]))       # monotone (sections)
    assert all(x >= at_w - 1e-9 for x in lam)
    gaps = [x - at_w for x in lam]
    assert gaps[-1] < 2.5e-3                                       # measured 2.1e-3 at N = 64
    assert all(0.45 < b / a < 0.55 for a, b in zip(gaps, gaps[1:]))  # O(1/N) convergence
    assert abs(2 * lam[-1] - lam[-2] - at_w) < 1e-4               # Richardson: 3.4e-5


def _tones(d, w_hz, n_alias):
    """Worst input of the (2N+1)-alias section at w (whole hertz, exact 1 s averages)."""
    w = 2 * math.pi * w_hz
    M = se.truncated_operator(d, FS, DELAY, w, n_alias)
    lam, vec = np.linalg.eigh(0.5 * (M + M.conj().T))
    return w + np.arange(-n_alias, n_alias + 1) * WS, vec[:, 0], 0.5 * lam[0]


def test_simulation_matches_the_lifted_operator_and_finds_energy_out_past_the_boundary():
    # (c): design A = rfsea_1khz dobt/proposed (exact margin 0.774 > 0: certified); design B
    # is A on a load with B_l lowered by 0.97 N s/m: single-sinusoid margin still > 0
    # (0.03), exact margin about -0.2 (just past the boundary).
    a = design("dobt/proposed", KHZ["dobt/proposed"])
    m, w = se.numeric_margin(a, FS, DELAY)
    b = replace(a, plant=replace(PLANT, B_l=PLANT.B_l - 0.97))
    assert discrete_check(b, FS, DELAY, warn=False)["load"].margin > 0     # single sinusoid: ok
    assert se.numeric_margin(b, FS, DELAY)[0] < -0.15
    f_hz = round(w / (2 * math.pi))
    om, V, pred_a = _tones(a, f_hz, 8)                    # 17 tones: w, w_s - w, w_s + w, ...
    pa = se.simulate_port_power(a, FS, DELAY, om, V, nodes=48)   # 8 kHz tones: fine quadrature
    pb = se.simulate_port_power(b, FS, DELAY, om, V, nodes=48)
    assert_allclose(pa, pred_a, rtol=1e-5)                # simulation = lifted operator
    assert_allclose(pb, pred_a - 0.97 * 0.5, rtol=1e-4)
    assert pa > 0                                         # certified: no energy out
    assert pb < -0.03                                     # past the boundary: energy out
    # random-phase pairs (w, w_s - w) at several frequencies: never energy out for A
    rng = np.random.default_rng(11)
    for f in (37, 151, 299):
        ph = rng.uniform(0, 2 * math.pi, 2)
        om2 = np.array([2 * math.pi * f, 2 * math.pi * f - WS])
        assert se.simulate_port_power(a, FS, DELAY, om2, np.exp(1j * ph), window_s=1.0) > 0


def test_boundary_and_verdicts():
    # (d): numeric verdict passive at the margin m; in ball arithmetic "passive" proved at
    # m - 0.01 and "not passive" proved at m + 1e-4 (a negative direction, tails included):
    # the true margin of rfsea_1khz dobt/proposed lies in [m - 0.01, m + 1e-4]
    d = design("dobt/proposed", KHZ["dobt/proposed"])
    m, w = se.numeric_margin(d, FS, DELAY)
    at = se.sampled_certificate(d, FS, DELAY, required_margin=m, prove=False)
    assert at.numeric_verdict == "passive" and at.verdict == "unknown"
    assert at.stable_load_fixed is True and at.stable_load_free is True
    below = se.sampled_certificate(d, FS, DELAY, required_margin=m - 0.01)
    assert below.verdict == "passive", below.reason
    above = se.sampled_certificate(d, FS, DELAY, required_margin=m + 1e-4, prove=False)
    assert above.verdict == "not passive" and above.numeric_verdict == "not passive"
    assert "provably" in above.reason


def test_passive_is_proved_for_a_1khz_design():
    # the rigorous verdict: ball-arithmetic Taylor models on theta boxes covering [0, w_s/2],
    # proven alias tails, Lyapunov-inertia stability with the load fixed and free
    d = design("none/proposed", KHZ["none/proposed"])
    c = se.sampled_certificate(d, FS, DELAY, required_margin=0.0)
    assert c.verdict == "passive", c.reason
    assert c.proof_boxes > 0 and c.stable_load_fixed and c.stable_load_free
    assert_allclose(c.margin, 0.8207, atol=1e-3)


def test_free_load_stability_matches_numeric_poles():
    for label, g in KHZ.items():
        d = design(label, g)
        ok, rho = se.sampled_stability(d, FS, DELAY, free=True)
        assert ok is True and rho < 1
    # a clearly unstable rate: the paper's dobt/zero optimum with 3 samples of delay
    d = design("dobt/zero", PAPER["dobt/zero"])
    ok, rho = se.sampled_stability(d, FS, 3, free=False)
    assert (ok is False) == (rho > 1)


def test_spring_port_is_never_certified():
    # r_n -> 0 at the spring port while c_n ~ 1/w: sum |c_n|^2/r_n diverges (docs)
    d = design("dobt/proposed", KHZ["dobt/proposed"])
    c = se.sampled_certificate(d, FS, DELAY, port="spring", prove=False)
    assert c.margin < 0 and c.verdict != "passive"


def test_direct_velocity_sampling_is_not_passive():
    g = dict(KHZ["none/proposed"], B_imp=1.0)
    c = se.sampled_certificate(design("none/proposed", g), FS, DELAY, prove=False)
    assert c.verdict == "not passive" and c.margin == -math.inf


def test_bad_arguments():
    d = design("none/proposed", KHZ["none/proposed"])
    with pytest.raises(ValueError):
        se.sampled_certificate(d, FS, -1)
    with pytest.raises(ValueError):
        se.sampled_certificate(d, FS, 1, port="motor")


# --- fractional delay (docs/sampled-data.md, "Fractional delay") ---------------------------
def test_fractional_delay_limits_are_the_whole_sample_delays():
    # tau -> 0 is d samples, tau -> h is d + 1 samples (the modified z-transform's limits)
    d = design("dobt/proposed", KHZ["dobt/proposed"])
    m1, m2 = se.numeric_margin(d, FS, 1)[0], se.numeric_margin(d, FS, 2)[0]
    assert se.numeric_margin(d, FS, 1, delay_fraction=0.0)[0] == m1
    assert se.numeric_margin(d, FS, 1, delay_fraction=1e-9)[0] == pytest.approx(m1, rel=1e-6)
    assert se.numeric_margin(d, FS, 1, delay_fraction=1 - 1e-9)[0] == pytest.approx(m2, rel=1e-6)
    for free in (False, True):
        r1 = se.sampled_stability(d, FS, 1, free)[1]
        r2 = se.sampled_stability(d, FS, 2, free)[1]
        assert se.sampled_stability(d, FS, 1, free, 1e-9)[1] == pytest.approx(r1, rel=1e-7)
        assert se.sampled_stability(d, FS, 1, free, 1 - 1e-9)[1] == pytest.approx(r2, rel=1e-7)
    # between the limits the margin falls (0.774 at 0, -69.3 at one more sample)
    mids = [se.numeric_margin(d, FS, 1, delay_fraction=r)[0] for r in (0.02, 0.3)]
    assert m1 > mids[0] > mids[1] > m2


@pytest.mark.parametrize("rho", [0.02, 0.3])
def test_fractional_delay_brute_force_converges_from_above(rho):
    # (b) with tau: the truncated operator (its own sampled delayed-pulse response and
    # H0 e^{-jw tau}) is a principal section, so it lies above the exact value and close to it
    d = design("dobt/proposed", KHZ["dobt/proposed"])
    m, w = se.numeric_margin(d, FS, 1, delay_fraction=rho)
    b20 = se.brute_force_margin(d, FS, 1, 20, omega=[w], delay_fraction=rho)[0]
    b60 = se.brute_force_margin(d, FS, 1, 60, omega=[w], delay_fraction=rho)[0]
    assert b20 >= b60 >= m - 1e-9
    assert b60 - m < 0.01


def test_fractional_delay_simulation_matches_the_lifted_operator():
    # (c) with tau: the runtime controller against the exact plant, the held command switching
    # at k h + d h + tau, reproduces the worst 17-alias input's power of the truncated operator
    a = design("dobt/proposed", KHZ["dobt/proposed"])
    rho = 0.37
    w = 2 * math.pi * round(se.numeric_margin(a, FS, 1, delay_fraction=rho)[1] / (2 * math.pi))
    M = se.truncated_operator(a, FS, 1, w, 8, delay_fraction=rho)
    lam, vec = np.linalg.eigh(0.5 * (M + M.conj().T))
    om = w + np.arange(-8, 9) * WS
    p = se.simulate_port_power(a, FS, 1, om, vec[:, 0], nodes=48, delay_fraction=rho)
    assert lam[0] < 0                                   # energy out at this delay
    assert_allclose(p, 0.5 * lam[0], rtol=1e-6)


def test_fractional_delay_proof_and_bad_fraction():
    d = design("dobt/proposed", KHZ["dobt/proposed"])
    ok = se.sampled_certificate(d, FS, 1, delay_fraction=0.01)
    assert ok.passive and ok.delay_fraction == 0.01
    bad = se.sampled_certificate(d, FS, 1, delay_fraction=0.03, prove=False)
    assert bad.verdict == "not passive" and bad.margin < 0
    for rho in (-0.1, 1.0, 1.5):
        with pytest.raises(ValueError, match="delay_fraction"):
            se.numeric_margin(d, FS, 1, delay_fraction=rho)


# --- delay and rate margins ------------------------------------------------------------------
@pytest.fixture(scope="module")
def khz_margins():
    return se.delay_rate_margins(design("dobt/proposed", KHZ["dobt/proposed"]), FS, 1)


def test_margins_are_proved_and_bracket_the_failure(khz_margins):
    m = khz_margins
    d = design("dobt/proposed", KHZ["dobt/proposed"])
    h = 1 / FS
    assert m.max_delay_samples == 1 and m.max_delay_samples_fail == 2
    assert 0 < m.extra_delay_s < m.extra_delay_fail_s < h
    assert m.extra_delay_s == pytest.approx(m.extra_delay_fraction * h, rel=1e-12)
    assert 0.5 * FS < m.min_sample_rate_fail_hz < m.min_sample_rate_hz < FS
    assert "proved" in m.method and "monotone" in m.method and m.proofs >= 3
    # just past each numeric failure estimate the certificate proves NOT passive (a provably
    # negative direction): the proved values are within the reported bracket of the truth
    past = se.sampled_certificate(d, FS, 1, delay_fraction=m.extra_delay_fail_s / h + 2e-3,
                                  prove=False)
    assert past.verdict == "not passive"
    slow = se.sampled_certificate(d, 0.995 * m.min_sample_rate_fail_hz, 1, prove=False)
    assert slow.verdict == "not passive"
    assert se.sampled_certificate(d, FS, 2, prove=False).verdict == "not passive"
    # the bracket is tight: proved within 5 % of the failure estimate
    assert m.extra_delay_s > 0.95 * m.extra_delay_fail_s
    assert m.min_sample_rate_hz < 1.01 * m.min_sample_rate_fail_hz


def test_margins_of_a_design_not_certified_at_its_rate():
    d = design("dobt/proposed", KHZ["dobt/proposed"])
    m = se.delay_rate_margins(d, FS, 3)        # numeric margin -362 N s/m at 3 samples
    assert m.max_delay_samples is None and m.extra_delay_s is None
    assert m.min_sample_rate_hz is None and m.proofs == 0
    assert m.max_delay_samples_fail == 3
    with pytest.raises(ValueError, match="load port"):
        se.delay_rate_margins(d, FS, 1, port="spring")


@pytest.mark.parametrize("rho", [0.0, 0.3, 0.71])
def test_zoh_of_the_loop_equals_the_block_exponential(rho):
    """The loop's ZOH (through synth.deploy.discrete.zoh_plant_span, synth.model.plant_ss.zoh)
    against a second method: scipy.linalg.expm of the block matrix [[A, b], [0, 0]] over
    (1 - rho) h and rho h, composed by hand (the modified z-transform of the delayed hold);
    and the closed-form sampled plant against a linear solve of (z I - Phi) G = Gam."""
    from scipy.linalg import expm
    from synth.deploy.discrete import sampled_plant

    p, h = PLANT, 1.0 / FS
    loop = se._Loop(Design(p, Structure("dobt", "proposed"), Gains(**KHZ["dobt/proposed"])),
                    FS, DELAY, "load", delay_fraction=rho)
    M = np.array([[-p.B_m / p.J_m, -p.N / p.J_m, 1.0 / p.J_m], [p.K * p.N, 0.0, 0.0],
                  [0.0, 0.0, 0.0]])
    E0, E1 = expm(M * ((1 - rho) * h)), expm(M * (rho * h))
    assert_allclose(np.array(loop.Phi), E0[:2, :2] @ E1[:2, :2], rtol=1e-12, atol=0)
    assert_allclose(np.array(loop.Gam), E0[:2, 2], rtol=1e-12, atol=0)
    if rho == 0.0:
        assert loop.Gam1 is None
    else:
        assert_allclose(np.array(loop.Gam1), E0[:2, :2] @ E1[:2, 2], rtol=1e-12, atol=0)
    z = np.exp(1j * 0.37 * WS * h)
    G = np.linalg.solve(z * np.eye(2) - np.array(loop.Phi), np.array(loop.Gam))
    assert_allclose(sampled_plant(loop.Phi, loop.Gam, z), [G[1], G[0]], rtol=1e-12)

"""Properties of the exact sampled-data certificate against simulation (hypothesis).

Issue 11, item 5.  Random designs (structure, gains, K_imp, rate and delay) on plants of
three scales; the simulation is :func:`synth.sim.port_energy.port_energy` (the deployed
runtime controller against the exact continuous plant, energy from rest in closed form),
independent of the certificate's lifted-operator algebra in :mod:`synth.deploy.sampled_exact`.

* proved passive at ``r`` (half the numeric margin) => under random multi-sine alias inputs
  (w + n w_s, random phases and amplitudes) and under the worst input of the alias section,
  ``E(t) - r int_0^t v^2 >= -tolerance`` for every t of the run (B_l lowered by r: the loop
  does not depend on B_l, only the port force does);
* at least as strict as the single-sinusoid check: the exact margin at its worst frequency
  is at most the single-sinusoid load-port margin there (``e_0`` is one direction), and a
  proved "passive" implies the single-sinusoid check passes;
* the simulation's steady mean power equals the lifted operator's ``V^* H V / 2``;
* (a fixed case) energy out is found just past the boundary, and the closed-form run agrees
  with the quadrature run of ``simulate_port_power``.

Example counts are small (the ball-arithmetic proof takes seconds);
``SYNTH_PROPERTY_EXAMPLES`` scales them for a soak run.
"""
from __future__ import annotations

from dataclasses import replace
import math
import os

import numpy as np
from hypothesis import HealthCheck, assume, given, settings, strategies as st

from synth.deploy import sampled_exact as se
from synth.deploy.discrete import discrete_check, sampled_re_z_spring
from synth.model.core import Design, Gains, Plant, Structure
from synth.sim.port_energy import port_energy
from tests.fixtures import RFSEA_PARAMS

SCALE = float(os.environ.get("SYNTH_PROPERTY_EXAMPLES", "1"))


def _settings(n):
    return settings(max_examples=max(1, int(n * SCALE)), deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


# Spring coordinates.  rfsea: the paper's plant; rotary and ballscrew: illustrative values
# of other scales (N m/rad and kg m^2; a 10 mm lead screw with a 2e6 N/m spring), the ones
# of benchmarks/bench_sampled_validation.py, with the rates they are run at there.
PLANTS = {
    "rfsea": (RFSEA_PARAMS, (1000.0, 1)),
    "rotary": (dict(J_m=5e-6, B_m=2e-5, J_l=0.05, B_l=0.5, K=300.0, N=0.01), (2000.0, 1)),
    "ballscrew": (dict(J_m=1e-3, B_m=5e-3, J_l=20.0, B_l=400.0, K=2e6,
                       N=0.01 / (2 * math.pi)), (4000.0, 1)),
}
STRUCTURES = [("none", "proposed"), ("dobm", "zero"), ("dobm", "proposed"), ("dobt", "original"),
              ("dobt", "proposed")]


def _u(lo, hi):
    n = 2**16
    return st.integers(0, n).map(lambda i: lo + (hi - lo) * i / n)


@st.composite
def sampled_designs(draw):
    name = draw(st.sampled_from(sorted(PLANTS)))
    params, (fs, delay) = PLANTS[name]
    plant = Plant(**params)
    arch, ff = draw(st.sampled_from(STRUCTURES))
    gains = Gains(K_p=10 ** draw(_u(-1, 1)), K_d=10 ** draw(_u(-2, -1)),
                  f_dob_hz=10 ** draw(_u(1, 2)), K_imp=plant.K * 10 ** draw(_u(-2, 0.3)))
    delay = draw(st.sampled_from([delay, delay + 1]))
    return Design(plant, Structure(arch, ff), gains), fs, delay


def _stable(d, fs, delay):
    return max(se.sampled_stability(d, fs, delay, free=False)[1],
               se.sampled_stability(d, fs, delay, free=True)[1]) < 1.0


def _alias_input(rng, fs, n_alias=2):
    ws = 2 * math.pi * fs
    w = rng.uniform(0.02, 0.48) * ws
    V = rng.normal(size=2 * n_alias + 1) + 1j * rng.normal(size=2 * n_alias + 1)
    return w + np.arange(-n_alias, n_alias + 1) * ws, V / np.linalg.norm(V)


def _section(d, fs, delay, w, n_alias):
    M = se.truncated_operator(d, fs, delay, w, n_alias)
    lam, vec = np.linalg.eigh(0.5 * (M + M.conj().T))
    return w + np.arange(-n_alias, n_alias + 1) * 2 * math.pi * fs, vec[:, 0], M


@_settings(4)
@given(sampled_designs(), st.integers(0, 2**31 - 1))
def test_proved_passive_means_no_energy_out(case, seed):
    d, fs, delay = case
    assume(_stable(d, fs, delay))
    m, w = se.numeric_margin(d, fs, delay)
    assume(m > 1e-3 * d.plant.B_l)
    r = 0.5 * m
    cert = se.sampled_certificate(d, fs, delay, required_margin=r)
    assume(cert.verdict == "passive")
    # proved passive at r: the single-sinusoid check passes at r too
    assert discrete_check(d, fs, delay, warn=False)["load"].margin >= r - 1e-9 * d.plant.B_l
    # the port with B_l - r: E(t) - r int v^2, from rest, never below the tolerance
    dr = replace(d, plant=replace(d.plant, B_l=d.plant.B_l - r))
    rng = np.random.default_rng(seed)
    om, V, _ = _section(d, fs, delay, max(w, 2 * math.pi * fs / 400), 8)
    inputs = [(om, V)] + [_alias_input(rng, fs) for _ in range(2)]
    for om, V in inputs:
        res = port_energy(dr, fs, delay, om, V, 1.0)
        assert res.min_energy >= -res.tolerance, (res.min_energy, res.tolerance)


@_settings(12)
@given(sampled_designs())
def test_exact_margin_is_at_most_the_single_sinusoid_margin(case):
    d, fs, delay = case
    assume(_stable(d, fs, delay))
    m, w = se.numeric_margin(d, fs, delay)
    h00 = float(sampled_re_z_spring(d, np.array([w]), fs, delay)[0]) + d.plant.B_l
    # e_0 is one unit direction of Herm M(theta) + B_l, whose (0, 0) entry is the single-
    # sinusoid Re Z_s + B_l: lambda_min <= it, up to the bisection resolution (2^-26 of
    # the scale) of the numeric margin
    assert m <= h00 + 1e-7 * max(1.0, abs(h00), d.plant.B_l)


@_settings(3)
@given(sampled_designs(), st.integers(0, 2**31 - 1))
def test_simulated_mean_power_is_the_lifted_quadratic_form(case, seed):
    d, fs, delay = case
    rho = max(se.sampled_stability(d, fs, delay, free=False)[1],
              se.sampled_stability(d, fs, delay, free=True)[1])
    assume(rho < 0.995)
    rng = np.random.default_rng(seed)
    f = int(rng.integers(1, int(fs / 2)))               # whole hertz: 1 s holds whole periods
    om, V = _alias_input(rng, fs, n_alias=3)
    om = 2 * math.pi * f + np.arange(-3, 4) * 2 * math.pi * fs
    M = se.truncated_operator(d, fs, delay, om[3], 3)
    pred = 0.5 * float(np.real(V.conj() @ (0.5 * (M + M.conj().T)) @ V))
    settle = math.ceil(40 / -math.log(rho) / fs) if rho > 0 else 0.0
    res = port_energy(d, fs, delay, om, V, settle + 1.0, window_s=1.0)
    scale = 0.5 * float(np.abs(V) @ np.abs(M) @ np.abs(V))
    # start-up transient left: e^-40 of it; float rounding ~1e-12 of the scale
    assert abs(res.mean_power_last - pred) <= 1e-8 * scale, (res.mean_power_last, pred)


def test_energy_out_just_past_the_boundary_and_agreement_with_the_quadrature_run():
    # rfsea_1khz dobt/proposed (exact margin 0.774, proved passive in test_sampled_exact) and
    # the same loop on a load with B_l lowered by 0.97 N s/m (exact margin about -0.2, the
    # single-sinusoid check still passes): under the worst 17-tone alias input at 43 Hz,
    # phased so that theta_l has no constant part, A never gives energy out, B does.
    from tests.test_sampled_exact import KHZ, PLANT, design

    fs, delay = 1000.0, 1
    a = design("dobt/proposed", KHZ["dobt/proposed"])
    b = replace(a, plant=replace(PLANT, B_l=PLANT.B_l - 0.97))
    om, V, M = _section(a, fs, delay, 2 * math.pi * 43, 8)
    V = V * np.exp(1j * (0.5 * math.pi - np.angle(np.sum(V / (1j * om)))))
    pred = 0.5 * float(np.real(V.conj() @ (0.5 * (M + M.conj().T)) @ V))
    ra = port_energy(a, fs, delay, om, V, 6.0, window_s=1.0)
    rb = port_energy(b, fs, delay, om, V, 4.0)
    assert not ra.energy_out and ra.min_energy >= 0
    assert rb.energy_out                                  # measured -0.156 J within 4 s
    # steady mean power: the lifted quadratic form (measured 8e-14 relative) and the
    # Gauss-Legendre run of simulate_port_power (6e-10 relative: its quadrature)
    assert abs(ra.mean_power_last - pred) <= 1e-9 * abs(pred)
    q = se.simulate_port_power(a, fs, delay, om, V, nodes=48)
    assert abs(ra.mean_power_last - q) <= 1e-7 * abs(pred)

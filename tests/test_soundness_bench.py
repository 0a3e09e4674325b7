"""The soundness benchmark's core (benchmarks/bench_soundness.py) on a few designs.

The 10,000-design run is the benchmark's (benchmarks/results/soundness.json); this keeps its
independent reference honest: its hand-eliminated Z_s and its determinant of the block
matrix must match synth's generated forms (a wrong elimination would make every
comparison meaningless), it must see a design that is not passive, and a short run must
find 0 false "passive" with counts that add up.
"""
from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from synth.model.core import PortModel, coefficient_forms
from synth.certification.certify import certify
from synth.certification.interval import kimp_interval
from tests.fixtures import STRUCTURES, make_design

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_soundness",
                                                  ROOT / "benchmarks" / "bench_soundness.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("arch,ff", STRUCTURES)
def test_reference_impedance_and_poles_match_the_generated_forms(bench, arch, ff):
    """Two derivations of the same block diagram: rel. 1e-9 on Z_s, 1e-7 on the poles."""
    rng = np.random.default_rng(3)
    for _ in range(3):
        units = "linear" if rng.random() < 0.5 else "rotary"
        plant = bench.random_plant(rng, units)
        d = make_design(arch, ff, plant=plant)
        d = d.with_gains(**{k: getattr(bench.random_gains(rng, plant, K_imp=plant.K), k)
                            for k in ("K_p", "K_d", "f_dob_hz", "B_imp", "q_damping", "K_imp")})
        w = np.logspace(-2, 5, 15)
        np.testing.assert_allclose(bench.z_spring(d, 1j * w), PortModel.from_design(d).z_spring(w),
                                   rtol=1e-9)
        g = d.gains
        delta = coefficient_forms(d.plant, d.structure, g.K_p, g.K_d, g.w_q, g.q_damping)["Delta"]
        ours = np.sort_complex(np.array([complex(r) for r in bench.poles(d)[0]]))
        theirs = np.sort_complex(np.roots(np.array(delta, float)[::-1]))
        assert len(ours) == len(theirs)
        np.testing.assert_allclose(ours, theirs, rtol=1e-7)


def test_reference_sees_a_design_outside_the_interval(bench):
    """K_imp 1 % above the certified interval's end: the reference finds Re Z_s + B_l < 0."""
    d = make_design("dobm", "zero")
    iv = kimp_interval(d, "load")
    assert iv.feasible and math.isfinite(iv.hi)
    out = bench.reference_check(d.with_gains(K_imp=iv.hi * 1.01), "load")
    assert not out["passive"] and out["min_re"] < -out["tol"]
    inside = bench.reference_check(d.with_gains(K_imp=iv.hi * 0.99), "load")
    assert inside["passive"] and certify(d.with_gains(K_imp=iv.hi * 0.99), "load").passive


def test_short_run_has_no_false_passive_and_counts_add_up(bench):
    rows = bench.run(20, seed=7)
    s = bench.summarize(rows)
    assert s["errors"] == 0, [r["error"] for r in rows if r["kind"] == "error"]
    assert s["false_passive"] == 0
    assert s["agree"] + s["false_passive"] + s["safe_disagreements"] == s["designs"] == 20
    assert s["stability_mismatch"] == 0
    # both sides of the boundary are sampled, and both verdicts occur
    assert 0 < s["synth_passive"] < 20
    assert {r["side"] for r in rows} == {"inside", "outside"}
    assert all(r["reference"]["degree"] in (2, 4, 6) for r in rows)   # docs/model.md


def test_sampled_margin_sees_the_dc_damping():
    """Found by ``bench_soundness.py --sampled`` (seed 1, design 10): a DOBm loop with a
    3.4 Hz Q on a 52 kg load, at 1405 Hz.  Its load-port margin is lowest as theta -> 0 (the
    DC damping): the brute-force 17-alias section (an upper bound of the exact margin) gives
    lambda_min = -40.67 N s/m at 0.01 rad/s and the numeric lifted margin -87.5 N s/m at
    theta h = 1e-12, while numeric_margin's grid, which began at theta h = 1e-5, reported
    +0.034 (and a numeric verdict "passive"; the proof failed, so the verdict was "unknown").
    """
    from synth.deploy import sampled_exact as se
    from synth.model.core import Design, Gains, Plant, Structure

    d = Design(Plant(J_m=2.4498680539947405e-07, B_m=0.0008114386668128333,
                     J_l=52.019365905343314, B_l=725.5582539984974, K=5467.316992828797,
                     N=0.00012105198147444412),
               Structure("dobm", "zero"),
               Gains(K_p=0.41621606903611463, K_d=0.10107920222328502,
                     f_dob_hz=3.408321568117623, K_imp=5469.975142901854, B_imp=0.0,
                     q_damping=0.6111240219815863))
    fs, delay = 1404.9302488832948, 0
    bf, _ = se.brute_force_margin(d, fs, delay, 8, omega=[0.01])
    assert bf < -40
    m, w = se.numeric_margin(d, fs, delay)
    assert m <= bf and w < 0.01
    cert = se.sampled_certificate(d, fs, delay, "load")
    assert cert.numeric_verdict == "not passive" and cert.verdict != "passive"

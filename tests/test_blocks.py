"""The block table (synth/model/blocks.py): one definition per block, everything built from it.

* The run-time polynomial algebra on the table (Cramer on the block equations) gives exactly
  the polynomials of the generated module, which sympy derives from the same table: two
  derivations, equal as rationals for every built-in structure.
* An extra feedforward structure registered in ONE place (the ``lowpass`` fixture:
  C_ff = N Q) gets the exact certificate, the NLP, the discretisation with its
  sampled-data check, and a simulation, each checked against a second route.
"""
from __future__ import annotations

from fractions import Fraction
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from synth.model import blocks as blk
from synth.model import generated as gen
from synth.model.core import Design, Gains, PortModel, Structure, model_params
from synth.model.structures import STRUCTURE_KEYS
from tests.fixtures import PAPER_SPEC, RFSEA, RFSEA_MODEL_OFF


def _params(plant, g, K_p, K_d, w_q, zeta, cv):
    return blk.Params(*(cv(v) for v in (*model_params(plant), g, K_p, K_d, w_q, zeta)))


@pytest.mark.parametrize("key", STRUCTURE_KEYS)
def test_port_forms_from_the_table_equal_the_generated_module(key):
    """Exact: the polynomial determinant of blocks.loop_matrix on Fractions equals the
    sympy-derived generated polynomials (expanded, then evaluated) coefficient by coefficient."""
    arch, ff = key.split("_")
    p = _params(RFSEA_MODEL_OFF, RFSEA_MODEL_OFF.Nh, 2.5, 0.03, 2 * math.pi * 37.0, 0.8, Fraction)
    ours = blk.port_forms(arch, ff, p)
    ref = gen.COEFFS[key](*p)
    for name, coeffs in ref.items():
        assert list(ours[name]) == blk.poly_trim(coeffs), name


def test_table_covers_every_builtin_structure_and_the_key_aliases():
    """structure_key maps none/original and dobm/original onto the zero feedforward: the
    table must give them the same C_ff (0), and every other pair its own entry."""
    from synth.model.structures import ARCHITECTURES, FEEDFORWARDS, structure_key

    p = _params(RFSEA, RFSEA.N, 1.0, 0.01, 100.0, 1.0, Fraction)
    for arch in ARCHITECTURES:
        for ff in FEEDFORWARDS:
            assert blk.has_structure(arch, ff)
            key_ff = structure_key(arch, ff).split("_")[1]
            assert blk.feedforward(arch, ff, p) == blk.feedforward(arch, key_ff, p)
    assert blk.feedforward("none", "original", p) == ([0], [1])


def test_builtin_keys_use_the_generated_module_and_unknown_keys_fail():
    assert blk.forms_function("dobt_proposed") is gen.COEFFS["dobt_proposed"]
    with pytest.raises(ValueError, match="unknown structure"):
        blk.forms_function("dobm_nosuch")
    with pytest.raises(ValueError, match="built in"):
        blk.register_feedforward("proposed", {"dobm": lambda p: ([0], [1])})


def test_port_numerator_known_answer():
    """n = s N_w + (K_imp + B_imp s) N_ref with N_w = 1 + 2 s, N_ref = 3 + 4 s, K_imp = 5,
    B_imp = 7: by hand 15 + (1 + 20 + 21) s + (2 + 28) s^2."""
    assert blk.port_numerator([1, 2], [3, 4], 5, 7) == [15, 42, 30]


# --- an extra feedforward, defined in one place ---------------------------------------------
def _lowpass(p):
    """C_ff = N Q: the proposed feedforward's DC value N, low-passed by the DOB's Q."""
    return [p.N * p.w_q**2], [p.w_q**2, 2 * p.zeta * p.w_q, 1]


@pytest.fixture
def lowpass():
    blk.register_feedforward("lowpass", {"dobm": _lowpass, "dobt": _lowpass})
    yield
    blk.unregister_feedforward("lowpass")


def _design(arch="dobm", **kw):
    g = dict(K_p=2.0, K_d=0.03, f_dob_hz=40.0, K_imp=0.5 * RFSEA.K, B_imp=0.0)
    g.update(kw)
    return Design(RFSEA, Structure(arch, "lowpass"), Gains(**g))


@pytest.mark.parametrize("arch", ["dobm", "dobt"])
def test_extra_feedforward_exact_certificate(lowpass, arch):
    """Exact certificate of the new structure, against (1) Z_s by the per-frequency complex
    block reduction of synth.deploy.discrete (no determinant), (2) a dense-grid minimum of
    Re Z_s + B_l, (3) the rendered stiffness derived by hand (docs/model.md, with
    C_ff(0) = N): DOBm K_imp (K_p + 1)/K_p, DOBt K_imp."""
    from synth.certification.certify import certify
    from synth.deploy.discrete import continuous_z_spring_from_blocks

    d = _design(arch)
    pm = PortModel.from_design(d)
    w = np.logspace(-2, 5, 3000)
    assert_allclose(pm.z_spring(w), continuous_z_spring_from_blocks(d, w), rtol=1e-9)
    cert = certify(d, "load")
    grid_min = float(np.min(pm.re_z_spring(w))) + RFSEA.B_l
    assert cert.margin <= grid_min + 1e-9 * abs(grid_min)
    assert cert.margin == pytest.approx(grid_min, rel=1e-3, abs=1e-6)
    assert cert.passive == (cert.margin >= 0 and cert.stable)
    expect = d.gains.K_imp * ((d.gains.K_p + 1) / d.gains.K_p if arch == "dobm" else 1.0)
    assert pm.rendered_stiffness == pytest.approx(expect, rel=1e-12)


def test_extra_feedforward_nlp(lowpass):
    """A short synthesis of dobm/lowpass on the paper's box: certified, and the optimum's
    K_imp sits at the top of the exact feasible K_imp interval of its other gains (a second
    method: synth.certification.interval)."""
    from synth.certification.interval import kimp_interval
    from synth.spec.problem import load_spec
    from synth.synthesis.synthesize import synthesize_structure

    spec = load_spec(PAPER_SPEC)
    r = synthesize_structure(spec, Structure("dobm", "lowpass"), "load", "rendered_stiffness")
    assert r.status == "certified" and r.certificate.passive
    iv = kimp_interval(r.design, "load")
    assert iv.feasible and r.design.gains.K_imp <= iv.hi
    assert r.design.gains.K_imp == pytest.approx(iv.hi, rel=1e-6)


def test_extra_feedforward_discretisation_and_sampled_check(lowpass):
    """The C_ff section is the Tustin image of the table's C_ff (at z = e^{jwT} it equals
    C_ff at s = j c tan(w T / 2), c pre-warped at the Q cutoff); the sampled-data Re Z_s in
    real arithmetic (the NLP's form) equals the complex one; the 1 kHz check runs on both."""
    from synth.deploy.discrete import (continuous_blocks, discrete_check, discretize,
                                       sampled_re_z_spring, sampled_re_z_spring_expr)

    d = _design()
    fs, T = 1000.0, 1e-3
    b = discretize(d, fs)
    w = np.linspace(1.0, 0.95 * math.pi * fs, 200)
    c = d.gains.w_q / math.tan(d.gains.w_q * T / 2)
    cff = continuous_blocks(d)["C_ff"]
    assert_allclose(b.sections["C_ff"](np.exp(1j * w * T)), cff(1j * c * np.tan(w * T / 2)),
                    rtol=1e-10)
    g = d.gains
    expr = sampled_re_z_spring_expr(d.plant, d.structure, g.K_p, g.K_d, g.f_dob_hz, g.K_imp,
                                    g.B_imp, g.q_damping, w, fs, 1)
    ref = sampled_re_z_spring(d, w, fs, 1)
    assert_allclose(expr, ref.real, rtol=0, atol=1e-9 * np.max(np.abs(ref)))
    chk = discrete_check(d, fs, 1, warn=False)
    assert set(chk) == {"spring", "load"}
    assert chk["load"].margin == pytest.approx(chk["spring"].margin + RFSEA.B_l, rel=1e-12)
    assert chk["load"].margin <= float(np.min(ref.real)) + RFSEA.B_l + 1e-12


def test_extra_feedforward_simulation(lowpass):
    """The state space realised from the table (closed_loop_matrix) has the roots of the
    coupled polynomial built from the determinant route; the runtime controller's
    collision run agrees with the sampled coupled poles (stable, as |z| < 1)."""
    from synth.deploy.controllers import controller_from_design
    from synth.sim.closedloop import closed_loop_matrix, poles, sampled_coupled_poles
    from synth.sim.simulate import simulate

    d = _design()
    for k_e, b_e in [(0.0, 0.0), (1e5, 10.0), (1e7, 0.0)]:
        ev = np.linalg.eigvals(closed_loop_matrix(d, k_e, b_e))
        r = poles(d, k_e, b_e)
        assert len(ev) == len(r)
        for e in ev:   # repeated roots (cancelled Q modes) only to ~sqrt(eps): rtol 1e-5
            assert np.min(np.abs(r - e)) <= 1e-5 * max(abs(e), 1.0)
    ctrl = controller_from_design(d, 1000.0, 1)
    rho = max(abs(sampled_coupled_poles(d, ctrl, 1e5, 0.0, 1)))
    res = simulate(d, {"duration_s": 1.0, "substeps": 1,
                       "collision": {"wall_stiffness_N_per_m": 1e5, "unilateral": False,
                                     "gap_m": 0.0}},
                   scenario="collision", controller=ctrl, delay_samples=1)
    assert res.verdict.stable == (rho < 1.0)
    assert rho < 1.0


def test_no_dob_sampled_coupled_poles_have_no_spurious_unit_poles():
    """Bug fix: without a DOB the runtime controller carries unused Q and F states; probing
    them put four eigenvalues at exactly z = 1 into sampled_coupled_poles (max |z| = 1, so
    every no-DOB design looked marginally unstable).  Only the 4 plant, 4 C/C_ff and
    delay states remain, and their largest modulus matches the 20 kHz continuous limit."""
    from synth.deploy.controllers import controller_from_design
    from synth.sim.closedloop import coupled_stability, sampled_coupled_poles

    d = Design(RFSEA, Structure("none", "zero"),
               Gains(K_p=2.0, K_d=0.03, f_dob_hz=40.0, K_imp=0.5 * RFSEA.K))
    ev = sampled_coupled_poles(d, controller_from_design(d, 1000.0, 1), 1e5, 10.0, 1)
    assert len(ev) == 4 + 4 + 1
    assert not np.any(np.abs(ev - 1.0) < 1e-12)
    fast = sampled_coupled_poles(d, controller_from_design(d, 20000.0, 0), 1e5, 10.0, 0)
    sigma = math.log(max(abs(fast))) * 20000.0
    assert sigma == pytest.approx(coupled_stability(d, 1e5, 10.0).abscissa, abs=0.1)

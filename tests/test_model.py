"""Port models: closed forms against an independent per-frequency linear solve, the
generated module against a fresh derivation, and the paper's Table port_dyn."""
import math
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose

from tests.fixtures import RFSEA, RFSEA_MISMATCH, RFSEA_MODEL_OFF, ROOT, STRUCTURES, make_design
from synth.model.core import PortModel

OMEGA = np.geomspace(1e-3, 1e5, 400)


def block_solve_tau_s(design, omega):
    """tau_s / omega_l by a complex linear solve of the block equations at each frequency.

    Written out here independently of synth/model/derive.py, straight from the block diagram
    (docs/model.md): unknowns [w_m, tau_s, u, dhat, tau_ref, f], input w_l = 1.
    """
    p, g, st = design.plant, design.gains, design.structure
    gain = p.Nh if st.gain_convention == "normalized" else 1.0   # the controller's N
    wq, z = 2 * math.pi * g.f_dob_hz, g.q_damping
    out = []
    for w in omega:
        s = 1j * w
        Q = wq**2 / (s**2 + 2 * z * wq * s + wq**2)
        C = gain * (g.K_p + g.K_d * s)
        I = g.K_imp / s + g.B_imp
        Pm_inv = p.Jh_m * s + p.Bh_m
        # the controller's model of the torque plant: its own Jh_m, Bh_m, Kh, Nh
        Pt_inv = (s * (p.Jh_m * s + p.Bh_m) + p.Kh * p.Nh**2) / (p.Kh * p.Nh)
        Cff = {"none_zero": 0.0, "none_proposed": p.Nh, "dobm_zero": 0.0,
               "dobm_proposed": p.Nh * (1 - Q), "dobt_zero": 0.0, "dobt_original": Pt_inv * Q,
               "dobt_proposed": Pt_inv * Q + p.Nh * (1 - Q)}[st.key]
        A = np.zeros((6, 6), complex)
        b = np.zeros(6, complex)
        # motor: J_m s w_m = u - B_m w_m - N tau_s
        A[0, [0, 1, 2]] = [p.J_m * s + p.B_m, p.N, -1]
        # spring: s tau_s = K (w_l + N w_m)
        A[1, [0, 1]] = [-p.K * p.N, s]; b[1] = p.K
        # torque law: u = C (tau_ref - tau_s) + f - dhat
        A[2, [1, 2, 3, 4, 5]] = [C, 1, 1, -C, -1]
        # observer
        if st.architecture == "none":
            A[3, 3] = 1
        elif st.architecture == "dobm":   # dhat = Q (Pm^-1 w_m - u)
            A[3, [0, 2, 3]] = [-Q * Pm_inv, Q, 1]
        else:                             # dhat = Q (Pt^-1 tau_s - u)
            A[3, [1, 2, 3]] = [-Q * Pt_inv, Q, 1]
        # impedance: tau_ref = I w_l
        A[4, 4] = 1; b[4] = I
        # feedforward: f = C_ff tau_ref
        A[5, [4, 5]] = [-Cff, 1]
        out.append(np.linalg.solve(A, b)[1])
    return np.array(out)


@pytest.mark.parametrize("arch,ff", STRUCTURES)
@pytest.mark.parametrize("plant", [RFSEA, RFSEA_MISMATCH, RFSEA_MODEL_OFF],
                         ids=["nominal", "mismatch", "model-off"])
@pytest.mark.parametrize("convention", ["normalized", "raw"])
def test_closed_form_matches_block_solve(arch, ff, plant, convention):
    gains = dict(K_p=2.0, K_d=0.03, f_dob_hz=40.0, K_imp=1.3 * plant.K, B_imp=20.0)
    if convention == "raw":  # the same loop gain as the normalised design
        gains.update(K_p=2.0 * plant.N, K_d=0.03 * plant.N)
    d = make_design(arch, ff, plant, convention, **gains)
    z_closed = PortModel.from_design(d).z_spring(OMEGA)
    z_solve = block_solve_tau_s(d, OMEGA)
    assert_allclose(z_closed, z_solve, rtol=1e-9, atol=0)


@pytest.mark.parametrize("arch,ff", STRUCTURES)
def test_real_part_polynomials_match_complex_response(arch, ff):
    d = make_design(arch, ff, RFSEA_MISMATCH, B_imp=5.0)
    pm = PortModel.from_design(d)
    z = pm.z_spring(OMEGA)
    # Re Z from the deflated real-part polynomials equals Re of the complex response,
    # to the rounding of |Z| (the real part is a small part of a large number at low w)
    assert_allclose(pm.re_z_spring(OMEGA), z.real, rtol=0, atol=1e-11 * np.max(np.abs(z)))
    assert np.all(np.abs(pm.re_z_spring(OMEGA) - z.real) <= 1e-10 * np.abs(z) + 1e-9)


@pytest.mark.parametrize("arch,ff", STRUCTURES)
def test_transfer_function_objects(arch, ff):
    d = make_design(arch, ff, RFSEA_MISMATCH, B_imp=5.0)
    pm = PortModel.from_design(d)
    w = np.geomspace(1e-1, 1e4, 50)
    zs = pm.transfer_function("spring")(1j * w)
    assert_allclose(zs, pm.z_spring(w), rtol=1e-8)
    y = pm.transfer_function("load")(1j * w)
    assert_allclose(y, pm.y_load(w), rtol=1e-8)


@pytest.mark.parametrize("arch,ff", STRUCTURES)
def test_rendered_stiffness_is_the_dc_limit(arch, ff):
    d = make_design(arch, ff, RFSEA_MISMATCH)
    pm = PortModel.from_design(d)
    w = 1e-7
    assert_allclose(abs(w * pm.z_spring(w)), pm.rendered_stiffness, rtol=1e-5)


def test_rendered_stiffness_closed_forms():
    """Derived by hand (docs/model.md): with Q(0) = 1 and the normalised C,
    No DOB: K_imp (K_p + C_ff(0)/N) / (K_p + 1); DOBm: K_imp (K_p + C_ff(0)/N) / K_p
    (the 1 - Q term vanishes at DC); DOBt: as No DOB, since Pt^-1(0) = N."""
    Kp, Kimp = 2.0, 1e5
    expect = {"none_zero": Kimp * Kp / (Kp + 1), "none_proposed": Kimp,
              "dobm_zero": Kimp, "dobm_proposed": Kimp,
              "dobt_zero": Kimp * Kp / (Kp + 1), "dobt_original": Kimp, "dobt_proposed": Kimp}
    for arch, ff in STRUCTURES:
        d = make_design(arch, ff, RFSEA_MISMATCH, K_p=Kp, K_imp=Kimp)
        assert_allclose(PortModel.from_design(d).rendered_stiffness, expect[f"{arch}_{ff}"],
                        rtol=1e-12)


@pytest.mark.slow
def test_generated_module_matches_fresh_derivation():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "generate_model.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


# --------------------------------------------------------------------------- paper
def _ours(arch, ff):
    """Our symbolic Z_s with I = K_imp/s + B_imp, as a sympy expression in s, with the
    controller's K and N (Kh, Nh) those of the plant, as the paper's rows take them."""
    from synth.model import derive as dv
    Delta, N_w, N_ref, _ = dv.port_polynomials(arch, ff)
    I = dv.K_imp / dv.s + dv.B_imp
    same = {dv.P["Kh"]: dv.P["K"], dv.P["Nh"]: dv.P["N"]}
    return ((N_w + N_ref * I) / Delta).subs(same)


def _paper_symbols():
    from synth.model import derive as dv
    P, s = dv.P, dv.s
    M = 1 / (P["J_m"] * s + P["B_m"])
    Mh = 1 / (P["Jh_m"] * s + P["Bh_m"])
    w_q, zeta = P["w_q"], P["zeta"]
    Q = w_q**2 / (s**2 + 2 * zeta * w_q * s + w_q**2)
    C = P["g"] * (P["K_p"] + P["K_d"] * s)
    I = dv.K_imp / s + dv.B_imp
    # the paper's Pt^-1 takes the plant's K and N (the controller's Kh, Nh set equal)
    Pt_inv = dv.pt_inv_num().subs({P["Kh"]: P["K"], P["Nh"]: P["N"]}) / (P["K"] * P["N"])
    return dv, P, s, M, Mh, Q, C, I, Pt_inv


def test_paper_no_dob_row_matches_ours():
    """Table port_dyn, No DOB row (d = 0), read with the raw C of its own column:
    tau_s = K/s (N M (C + C_ff) I + 1) / (1 + K/s N M (C + N)) omega_l."""
    dv, P, s, M, Mh, Q, C, I, _ = _paper_symbols()
    K, N = P["K"], P["N"]
    for ff, Cff in (("zero", 0), ("proposed", N)):
        paper = K / s * (N * M * (C + Cff) * I + 1) / (1 + K / s * N * M * (C + N))
        assert sp.simplify(paper - _ours("none", ff)) == 0


def test_paper_dobm_row_needs_the_exact_mismatch_factor():
    """Table port_dyn, DOBm row, with M~ = M (1 - Q Delta)^-1 and M = Mh (1 + Delta) as the
    caption states: differs from the block diagram unless Delta = 0.  The exact factor is
    M~ = M / (1 + Q Delta) (docs/model.md, discrepancy D2)."""
    dv, P, s, M, Mh, Q, C, I, _ = _paper_symbols()
    K, N = P["K"], P["N"]
    Delta = M / Mh - 1
    Cff = N * (1 - Q)
    def row(Mt):
        return K / s * (N * Mt * (C + Cff) * I + 1) / (1 + K / s * N * Mt * (C + N * (1 - Q)))
    ours = _ours("dobm", "proposed")
    vals = {P["J_m"]: sp.Rational(64, 10**7), P["B_m"]: sp.Rational(6, 10**5),
            P["Jh_m"]: sp.Rational(80, 10**7), P["Bh_m"]: sp.Rational(4, 10**5),
            P["K"]: 141350, P["N"]: sp.Rational(1, 7854), P["g"]: sp.Rational(1, 7854),
            P["K_p"]: 2, P["K_d"]: sp.Rational(3, 100), P["w_q"]: 250, P["zeta"]: 1,
            dv.K_imp: 150000, dv.B_imp: 0, s: sp.I * 37}
    as_caption = complex(row(M / (1 - Q * Delta)).subs(vals))
    exact = complex(row(M / (1 + Q * Delta)).subs(vals))
    z = complex(ours.subs(vals))
    assert abs(exact - z) <= 1e-12 * abs(z)
    assert abs(as_caption - z) > 1e-3 * abs(z)   # the caption's factor is first-order only
    # with a perfect model (Delta = 0) the row is exact
    nominal = {**vals, P["Jh_m"]: vals[P["J_m"]], P["Bh_m"]: vals[P["B_m"]]}
    assert abs(complex(row(M).subs(nominal)) - complex(ours.subs(nominal))) <= 1e-12 * abs(z)


def test_paper_dobt_row_double_counts_the_nominal_inverse():
    """Table port_dyn, DOBt row: its denominator 1 - Q + Q M Pt^-1 + K/s N M (C + N(1-Q)
    + Q M Pt^-1) is not what the block diagram gives (and Q M Pt^-1 has units of
    (m/s)/N, so 1 - Q + Q M Pt^-1 is not dimensionless).  The block diagram gives
    1 - Q + K/s N M (C + N (1 - Q) + Q Pt^-1) (docs/model.md, discrepancy D3)."""
    dv, P, s, M, Mh, Q, C, I, Pt_inv = _paper_symbols()
    K, N = P["K"], P["N"]
    nominal = {P["Jh_m"]: P["J_m"], P["Bh_m"]: P["B_m"]}
    Cff = Pt_inv * Q
    num = K / s * (N * M * (C + Cff) * I + 1 - Q)
    paper = num / (1 - Q + Q * M * Pt_inv + K / s * N * M * (C + N * (1 - Q) + Q * M * Pt_inv))
    corrected = num / (1 - Q + K / s * N * M * (C + N * (1 - Q) + Q * Pt_inv))
    ours = _ours("dobt", "original")
    # Exact rational evaluation at random points: a rational identity that holds at
    # several random points holds identically with overwhelming probability (Schwartz-Zippel).
    rng = np.random.default_rng(7)
    syms = [P[n] for n in ("J_m", "B_m", "K", "N", "g", "K_p", "K_d", "w_q", "zeta")] + [dv.K_imp, dv.B_imp, s]
    for _ in range(4):
        pt = {v: sp.Rational(int(rng.integers(1, 1000)), int(rng.integers(1, 1000))) for v in syms}
        sub = lambda e: sp.nsimplify(e.subs(nominal).subs(pt))
        assert sub(corrected - ours) == 0
        assert sub(paper - ours) != 0


def test_paper_no_dob_load_passivity_coefficients():
    """The paper's closed form Re{Z_l} = (c4 w^4 + c2 w^2 + c0) / (...) for No DOB.  It has
    no K_imp, so it is the torque loop alone (I = 0), with the raw C = K_p + K_d s.
    Ours: Re{Z_l} = Re Z_s + B_l = (c4 x^2 + c2 x + c0) / |Delta(jw)|^2, x = w^2.
    c0 agrees; c4 = B_l J_m^2 (paper: B_l J_m); c2 has B_l B_m^2 (paper: B_l B_m) and
    -2 B_l J_m K N (K_p + N) (paper: (K_p + 1), the normalised C).  docs/model.md D4."""
    from synth.model import derive as dv
    P, x = dv.P, dv.x
    B_l = sp.Symbol("B_l", positive=True)
    f = dv.derive("none", "zero")
    R = sum(c * x**k for k, c in enumerate(f["R_0"]))   # I = 0: K_imp = B_imp = 0
    D = sum(c * x**k for k, c in enumerate(f["D"]))
    num = sp.Poly(sp.expand((R + B_l * D).subs(P["g"], 1)), x)
    J, B, K, N, Kp, Kd = P["J_m"], P["B_m"], P["K"], P["N"], P["K_p"], P["K_d"]
    c4, c2, c0 = (num.coeff_monomial(x**k) for k in (2, 1, 0))
    paper_c4 = B_l * J
    paper_c2 = B_l * B + 2 * B_l * B * K * Kd * N + J * Kd * K**2 * N - 2 * B_l * J * K * N * (Kp + 1) \
        + B_l * Kd**2 * K**2 * N**2
    paper_c0 = K**2 * N * (B * Kp + B * N + B_l * Kp**2 * N) + K**2 * N * (2 * B_l * Kp * N**2 + B_l * N**3)
    assert sp.expand(c0 - paper_c0) == 0
    assert sp.expand(c4 - B_l * J**2) == 0 and sp.expand(c4 - paper_c4) != 0
    assert sp.expand(c2 - (paper_c2 - B_l * B + B_l * B**2 + 2 * B_l * J * K * N * (Kp + 1)
                           - 2 * B_l * J * K * N * (Kp + N))) == 0
    # and the denominator is |Delta|^2 (positive), not the paper's K N (J_m K_d w^2 - K K_d N^2 + B_m K_p)
    assert sp.expand(f["D"][0].subs(P["g"], 1) - (K * N * (Kp + N))**2) == 0

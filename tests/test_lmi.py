"""The KYP-LMI certificate (synth.certification.lmi) against the exact one (synth.certification.certify) and a grid.

Two methods for one answer: the exact Sturm certificate and the SDP share only the block
equations, so agreement on a few hundred random designs is evidence for both.
"""
from __future__ import annotations

from fractions import Fraction
import math

import numpy as np
from numpy.testing import assert_allclose
import pytest

from synth.certification.certify import certify
from synth.model.structures import STRUCTURE_KEYS
from tests.fixtures import RFSEA_PARAMS
from synth.certification.lmi import (LmiCertificate, _weighted, certified_bracket, even_part_in_x,
                       exact_realisation, exact_schur_index, lmi_certify, lmi_certify_ports,
                       point_upper_bound, port_polynomials, realisation, scale_port)
from synth.model.core import Design, Gains, Plant, PortModel, Structure

# The RFSEA of problems/rfsea_fixed.yaml (Haninger et al., ICRA 2020, Table sys_params).
RFSEA = RFSEA_PARAMS  # the paper plant of problems/rfsea_icra2020_continuous.yaml (tests/fixtures.py)
STRUCTURES = [Structure(*k.split("_")) for k in STRUCTURE_KEYS]
GRID = np.logspace(-6, 8, 4000)  # rad/s


def _lu(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def random_design(rng, structure: Structure) -> Design:
    """RFSEA-like plant (each parameter x [0.3, 3]), nominal mismatch, random gains."""
    pl = {k: v * _lu(rng, 0.3, 3) for k, v in RFSEA.items()}
    plant = Plant(**pl, Jh_m=pl["J_m"] * _lu(rng, 0.5, 2), Bh_m=pl["B_m"] * _lu(rng, 0.3, 3))
    gains = Gains(K_p=_lu(rng, 0.05, 20), K_d=_lu(rng, 0.002, 0.3), f_dob_hz=_lu(rng, 3, 300),
                  K_imp=pl["K"] * _lu(rng, 1e-3, 3),
                  B_imp=0.0 if rng.random() < 0.5 else _lu(rng, 1, 1e4),
                  q_damping=_lu(rng, 0.3, 2))
    return Design(plant, structure, gains)


def bracket(c: LmiCertificate, shift: float):
    """The certified bracket [lower, upper] of the port margin (N s/m) and its scale z0."""
    t = c.tolerances
    return t["nu_lower"] + shift, t["nu_upper"] + shift, t["z0_N_s_per_m"]


def assert_in_bracket(c: LmiCertificate, ex, shift: float, msg=None):
    """lower <= exact margin <= upper.  Slack: the rounding of the scale-back to N s/m
    (4 ulp) and, above, the exact certificate's own margin accuracy (rel. 1e-12 of z0:
    its margin is Re Z at a refined root of the stationarity polynomial, >= the minimum)."""
    lo, up, z0 = bracket(c, shift)
    ulp = 4 * np.finfo(float).eps * (abs(ex.margin) + z0 + abs(shift))
    assert lo - ulp <= ex.margin <= up + ulp + 1e-12 * z0, (msg, lo, ex.margin, up)


def rfsea_design(structure: Structure, **gains) -> Design:
    g = dict(K_p=1.0, K_d=0.05, f_dob_hz=50.0, K_imp=141350.0, B_imp=0.0)
    g.update(gains)
    return Design(Plant(**RFSEA), structure, Gains(**g))


# --- the transformation -------------------------------------------------------------

@pytest.mark.parametrize("structure", STRUCTURES, ids=lambda s: s.key)
def test_realisation_reproduces_port(structure):
    """z0 [C (j sigma - A)^-1 B + D] + r0/(j w) = Z_s(j w) at sigma = w / w0 (model.py)."""
    d = rfsea_design(structure, B_imp=30.0, K_imp=5e4)
    n, delta, _ = port_polynomials(d)
    sp = scale_port(n, delta)
    A, B, C, D, _t = realisation(sp.num, sp.den, sp.d0)
    w = np.logspace(-2, 5, 15)
    sig = w / float(sp.w0)
    zt = np.array([(C @ np.linalg.solve(1j * s * np.eye(A.shape[0]) - A, B))[0, 0] + D
                   for s in sig])
    z = float(sp.z0) * zt + float(sp.r0) / (1j * w)
    assert_allclose(z, PortModel.from_design(d).z_spring(w), rtol=1e-9)
    assert float(sp.r0) == pytest.approx(PortModel.from_design(d).dc_residue, rel=1e-12)
    # den is monic and Hurwitz in sigma; balancing does not inflate the companion matrix
    # and leaves its entries on the scale of its eigenvalues
    assert sp.den[-1] == 1
    lam = np.linalg.eigvals(A)
    assert np.all(lam.real < 0)
    comp = np.zeros_like(A)
    comp[:-1, 1:] = np.eye(A.shape[0] - 1)
    comp[-1, :] = -np.array([float(c) for c in sp.den[:-1]])
    assert np.linalg.norm(A) <= np.linalg.norm(comp) * (1 + 1e-12)
    assert np.max(np.abs(A)) <= 100 * np.max(np.abs(lam))


def test_weighted_real_part_is_the_weighted_original():
    """Re F(j sigma) = (1 + sigma^2)^a Re Z~(j sigma) / sigma^(2b) (spring port, Re -> 0)."""
    d = rfsea_design(Structure("dobm", "zero"), K_p=0.3, K_imp=2e4)
    n, delta, _ = port_polynomials(d)
    sp = scale_port(n, delta)
    r, q0, a, b = _weighted(sp, Fraction(0))
    assert a >= 1  # Z' strictly proper: the weight lifts the end at infinity
    sig = np.logspace(-3, 3, 13)

    def ev(c, z):
        return sum(float(v) * z ** k for k, v in enumerate(c))

    f_re = np.array([(ev(r, 1j * s) / ev(sp.den, 1j * s)).real + float(q0) for s in sig])
    z_re = np.array([(ev(sp.num, 1j * s) / ev(sp.den, 1j * s)).real + float(sp.d0) for s in sig])
    assert_allclose(f_re, (1 + sig**2) ** a * z_re / sig ** (2 * b), rtol=1e-8)
    # and the exact even-part helper agrees with complex evaluation
    P = even_part_in_x(sp.num, sp.den)
    assert_allclose([ev(P, s**2) for s in sig],
                    [(ev(sp.num, 1j * s) * ev(sp.den, -1j * s)).real for s in sig], rtol=1e-9)


# --- known answers and boundaries ----------------------------------------------------

def test_rfsea_fixed_known_answers():
    """The paper's fixed design (problems/rfsea_fixed.yaml): verdicts of the exact test."""
    for s in STRUCTURES:
        d = rfsea_design(s)
        lm = lmi_certify_ports(d)
        for port in ("spring", "load"):
            ex = certify(d, port)
            assert lm[port].verdict in ("passive", "not passive")
            assert lm[port].passive == ex.passive, (s.key, port)
            if ex.stable:
                assert_in_bracket(lm[port], ex, d.plant.B_l if port == "load" else 0.0,
                                  (s.key, port))


def test_boundary_at_the_index():
    """Passive just below the certified bracket, not passive just above it, unknown at the
    exact margin inside it (interior minimum, load port)."""
    d = rfsea_design(Structure("dobt", "zero"), K_imp=2e4, B_imp=50.0)
    ex = certify(d, "load")
    assert 0 < ex.worst_omega < math.inf  # interior minimum (margin -64.5 N s/m)
    c0 = lmi_certify(d, "load")
    lo, up, z0 = bracket(c0, d.plant.B_l)
    assert_in_bracket(c0, ex, d.plant.B_l)
    assert up - lo <= 1e-9 * z0
    step = 1e-9 * z0  # just outside the bracket (the SDP, hence the bracket, is the same)
    below = lmi_certify(d, "load", required_margin=lo - step)
    above = lmi_certify(d, "load", required_margin=up + step)
    at = lmi_certify(d, "load", required_margin=ex.margin)
    assert below.verdict == "passive"
    assert above.verdict == "not passive"
    assert at.verdict == "unknown"  # interior tangency: the LMI does not pretend
    assert certify(d, "load", lo - step).passive
    assert not certify(d, "load", up + step).passive


def test_bracket_of_a_known_transfer_function():
    """G = 1 + 1/(s^2 + 0.2 s + 1): Re G = 1 + (1 - w^2)/((1 - w^2)^2 + 0.04 w^2) has its
    minimum 1 - 1/(0.4 sqrt(0.99) + 0.04) ... found here by a fine search; the certified
    bracket contains it and is tight."""
    from scipy.optimize import minimize_scalar

    F = Fraction
    num, den, d0 = [F(1)], [F(1), F(1, 5), F(1)], F(1)
    A, B, C, D, t = realisation(num, den, d0)
    exact = exact_realisation(num, den, d0, t)
    sol, how = certified_bracket(exact, A, B, C, D, point_upper_bound(num, den, d0))

    def re(w):
        return 1 + (1 - w * w) / ((1 - w * w) ** 2 + 0.04 * w * w)

    r = minimize_scalar(re, bounds=(1.0, 1.3), method="bounded", options={"xatol": 1e-12})
    true_min = re(r.x)
    assert how == "companion, ssbal" and sol.status == "optimal"
    assert sol.lower <= true_min + 1e-15 and true_min <= sol.upper + 1e-15
    assert sol.upper - sol.lower < 1e-9
    assert 1.0 < sol.worst_sigma < 1.3


def test_exact_schur_check_refuses_an_indefinite_L():
    """The lower bound is only taken from a P with -L exactly positive definite: P = 0
    (L = 0) and -P (L > 0 for a stable A... here L = -(A'P + PA) with P > 0) give None."""
    F = Fraction
    num, den, d0 = [F(1)], [F(1), F(1, 5), F(1)], F(1)
    A, B, C, D, t = realisation(num, den, d0)
    exact = exact_realisation(num, den, d0, t)
    assert exact_schur_index(*exact, np.zeros((2, 2))) is None
    import scipy.linalg
    Q = scipy.linalg.solve_continuous_lyapunov(A.T, -np.eye(2))  # A'Q + QA = -I, Q > 0
    assert exact_schur_index(*exact, -Q) is None                # L = +I
    v = exact_schur_index(*exact, Q)                             # L = -I: a valid bound
    assert v is not None and v <= 1 - 1 / (0.4 * math.sqrt(0.99) + 0.04) + 1e-12


def test_failed_solve_is_unknown_never_passive():
    d = rfsea_design(Structure("none", "zero"), B_imp=200.0)
    good = lmi_certify(d, "load")
    assert good.verdict == "passive"
    bad = lmi_certify(d, "load", solver_opts={"max_iter": 1})
    assert bad.verdict == "unknown" and not bad.passive
    assert bad.solver_status != "optimal"
    assert bad.to_dict()["nu"] is None


def test_unstable_is_not_passive():
    # a DOB whose nominal motor inertia is a fifth of the true one destabilises the loop
    d = Design(Plant(**RFSEA, Jh_m=0.2 * RFSEA["J_m"]), Structure("dobt", "zero"),
               Gains(K_p=1.0, K_d=1e-3, f_dob_hz=50.0, K_imp=141350.0))
    assert not certify(d, "spring").stable
    c = lmi_certify(d, "spring")
    assert c.verdict == "not passive" and not c.stable


def test_certificate_object():
    c = lmi_certify(rfsea_design(Structure("none", "zero")), "load")
    assert isinstance(c, LmiCertificate)
    d = c.to_dict()
    assert d["method"] == "kyp-lmi (cvxpy/clarabel)"
    assert set(d) >= {"port", "verdict", "passive", "nu", "margin", "solver_status",
                      "tolerances"}
    with pytest.raises(Exception):
        c.verdict = "passive"  # frozen
    with pytest.raises(ValueError):
        lmi_certify(rfsea_design(Structure("none", "zero")), "motor")


# --- a few hundred random designs: exact vs LMI vs grid ---------------------------------

N_PER_STRUCTURE = 42  # 294 designs, 588 port certificates
#: bracket width bound, relative to z0: measured over these 294 designs (580 stable port
#: certificates, seed 20260613) max 5.7e-8, median 2.8e-12 (docs/certification.md); the
#: last back-off rung is 1e-7 (1 + |nu~|), so a width above ~2e-7 means a failed back-off
WIDTH_REL = 3e-7


def test_random_designs_agree():
    rng = np.random.default_rng(20260613)
    counts = {"agree": 0, "unknown": 0, "passive": 0, "not passive": 0, "unstable": 0}
    widths = []
    for s in STRUCTURES:
        for _ in range(N_PER_STRUCTURE):
            d = random_design(rng, s)
            lm = lmi_certify_ports(d)
            pm = PortModel.from_design(d)
            re = pm.re_z_spring(GRID)
            for port in ("spring", "load"):
                ex = certify(d, port)
                c = lm[port]
                shift = d.plant.B_l if port == "load" else 0.0
                if not ex.stable:
                    counts["unstable"] += 1
                    assert c.verdict == "not passive"
                    assert np.max(np.roots(pm.delta[::-1]).real) >= 0
                    continue
                # soundness: the certified bracket contains the exact margin
                assert_in_bracket(c, ex, shift, (s.key, port, c, ex))
                lo, up, z0 = bracket(c, shift)
                widths.append((up - lo) / z0)
                assert up - lo <= WIDTH_REL * z0, (s.key, port, c)
                clear = not (lo <= ex.required_margin <= up)
                if c.verdict == "unknown":
                    counts["unknown"] += 1
                    assert not clear, (s.key, port, c)
                    continue
                assert c.passive == ex.passive, (s.key, port, c, ex)
                counts["agree"] += 1
                counts[c.verdict] += 1
                # the dense grid agrees with both
                gmin = float(np.min(re)) + shift
                if ex.passive:
                    assert gmin >= -1e-9 * z0, (s.key, port, gmin)
                else:
                    assert ex.residue_ok and ex.properness_ok
                    w = ex.worst_omega
                    at_worst = (pm.re_z_spring(np.array([w]))[0] + shift if math.isfinite(w)
                                else ex.margin)
                    assert_allclose(at_worst, ex.margin, rtol=1e-6, atol=1e-9 * z0)
                    assert min(gmin, at_worst) < 0
    # The sample exercises both verdicts and the boundary; unknowns are rare.
    assert counts["passive"] > 100 and counts["not passive"] > 100, counts
    assert counts["unknown"] <= 0.02 * (counts["agree"] + counts["unknown"]), counts
    assert np.median(widths) < 1e-9, np.median(widths)


def test_lightly_damped_mode_uses_the_balanced_realisation():
    """Regression: a closed-loop mode with damping ratio 4.6e-4 made Clarabel stop with
    InsufficientProgress on the companion/ssbal realisation; the Gramian-balanced one solves
    (found by test_random_designs_agree)."""
    d = Design(Plant(J_m=4.606688045126292e-06, B_m=1.986309173489932e-05, J_l=3.4404382716260025,
                     B_l=271.69533263100925, K=269710.42717337154, N=0.00035380996935887156,
                     Jh_m=3.442341324206123e-06, Bh_m=1.217038864753469e-05),
               Structure("dobt", "proposed"),
               Gains(K_p=8.331254727657033, K_d=0.008013989854678107, f_dob_hz=77.26932202713189,
                     K_imp=426474.7929345372, B_imp=2216.6355895154343,
                     q_damping=0.3535921391891551))
    ex = certify(d, "spring")
    c = lmi_certify(d, "spring")
    assert c.tolerances["realisation"].startswith("Gramian-balanced")
    assert c.verdict == "not passive" and not ex.passive
    assert_in_bracket(c, ex, 0.0)


# --- synth check reports both certificates ---------------------------------------------

def test_check_json_reports_both_certificates(fixed_check):
    r, doc = fixed_check
    assert r.returncode == (1 if doc["not_passive"] else 0), r.stderr  # 9 of 18 are not
    assert len(doc["results"]) == 9
    for res in doc["results"]:
        assert res["warnings"] == []
        for port in ("spring", "load"):
            ex, lm = res[port], res[port]["lmi"]
            assert lm["method"] == "kyp-lmi (cvxpy/clarabel)"
            assert ex["method"].startswith("exact-rational")
            assert lm["verdict"] == ("passive" if ex["passive"] else "not passive")
    assert "WARNING" not in r.stderr


def test_disagreement_is_flagged_loudly(monkeypatch):
    from dataclasses import replace

    from typer.testing import CliRunner

    import importlib

    check_mod = importlib.import_module("synth.certification.check")  # synth.certification.check is also a function
    from synth.cli.app import app

    real = check_mod.check

    def lying_check(spec):
        out = real(spec)
        r = out[3]  # dobm/zero: exact says not passive at both ports
        assert not r.load.passive
        out[3] = replace(r, lmi_load=replace(r.lmi_load, verdict="passive", passive=True))
        return out

    monkeypatch.setattr(check_mod, "check", lying_check)
    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    res = CliRunner().invoke(app, ["check", str(root / "problems/rfsea_fixed.yaml")])
    assert res.exit_code == 1  # a disagreement alone is exit 1 (here also 9 non-passive verdicts)
    lines = [ln for ln in res.output.splitlines() if "WARNING" in ln]
    assert len(lines) == 1 and "dobm/zero load port: CERTIFICATES DISAGREE" in lines[0]
    assert "1 disagree" in res.output

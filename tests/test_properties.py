"""Soundness properties of the exact certificate (hypothesis).

Whenever ``certify`` says passive, an independent dense frequency grid finds no violation
beyond floating-point evaluation error, and numpy's roots of the closed-loop Delta are all
in the open left half plane.  Plants are drawn log-uniformly around three very different
SEAs (a small rotary one in N m/rad-like scaling, the paper's RFSEA, a large linear one)
and controllers over wide gain ranges, in both gain conventions.

Example counts are bounded for CI; ``SYNTH_PROPERTY_EXAMPLES`` raises them for a soak run.
"""
from __future__ import annotations

import math
import os

import numpy as np
from hypothesis import HealthCheck, event, given, settings, strategies as st

from synth.certification.certify import certify
from synth.model.structures import STRUCTURE_KEYS
from synth.model.core import Design, Gains, Plant, PortModel, Structure

EXAMPLES = int(os.environ.get("SYNTH_PROPERTY_EXAMPLES", "120"))
SETTINGS = settings(max_examples=EXAMPLES, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])

# Spring coordinates (docs/model.md).  "rotary_small": a 1:100 geared rotary SEA, N in
# rad/rad, K in N m/rad, inertias in kg m^2.  "rfsea": the paper's Table sys_params.
# "linear_large": a ball-screw (6 mm lead, N = 1e-3 m/rad) linear SEA with a 500 kg load.
FAMILIES = {
    "rotary_small": dict(J_m=2e-6, B_m=1e-5, J_l=2e-3, B_l=1e-3, K=50.0, N=1e-2),
    "rfsea": dict(J_m=6.4e-6, B_m=6.0e-5, J_l=7.0, B_l=100.0, K=141350.0, N=1.2732366e-4),
    "linear_large": dict(J_m=1e-3, B_m=1e-2, J_l=500.0, B_l=5e3, K=5e6, N=1e-3),
}
STRUCTURES = [tuple(k.split("_")) for k in STRUCTURE_KEYS]
# Dense grid from 1e-6 rad/s to 1e9 rad/s, 20 points per decade.
GRID = np.logspace(-6, 9, 301)
EPS = np.finfo(float).eps


def _logu(lo, hi):
    """log-uniform float in [10^lo, 10^hi].  (From an integer: st.floats favours "simple"
    values such as 0 and the bounds, which left the mismatch factor at 1 in most draws.)"""
    n = 2**20
    return st.integers(0, n).map(lambda i: 10.0 ** (lo + (hi - lo) * i / n))


@st.composite
def designs(draw, mismatch=0.3, structures=None, always_mismatch=False):
    """Random plant of a random family and a random controller; the DOB's nominal motor
    model is off by a factor of up to 10^mismatch (in half of the draws, or always)."""
    fam = draw(st.sampled_from(sorted(FAMILIES)))
    p = {k: v * draw(_logu(-1, 1)) for k, v in FAMILIES[fam].items()}
    if always_mismatch or draw(st.booleans()):  # nominal-model mismatch in the DOB
        p["Jh_m"] = p["J_m"] * draw(_logu(-mismatch, mismatch))
        p["Bh_m"] = p["B_m"] * draw(_logu(-mismatch - 0.2, mismatch + 0.2))
    plant = Plant(**p)
    arch, ff = draw(st.sampled_from(structures or STRUCTURES))
    conv = draw(st.sampled_from(["normalized", "raw"]))
    gains = Gains(K_p=draw(_logu(-2, 2)), K_d=draw(_logu(-5, 0)), f_dob_hz=draw(_logu(-0.5, 3)),
                  K_imp=p["K"] * draw(_logu(-4, 1)),
                  B_imp=draw(st.one_of(st.just(0.0),
                                       _logu(-3, 1).map(lambda b: b * math.sqrt(p["K"] * p["J_l"])))),
                  q_damping=draw(_logu(-0.7, 0.5)))
    event(f"family {fam}")
    return Design(plant, Structure(arch, ff, conv), gains)


def _abs_eval(c, w):
    """sum |c_k| w^k: the scale of a polynomial's evaluation error at |s| = w."""
    return sum(abs(a) * w ** k for k, a in enumerate(c))


def grid_real_part(design: Design, omega):
    """Re Z_s(j w) by complex evaluation of n/(s Delta) (not the real-part forms
    certify uses), with a bound on its floating-point error (Higham, Horner's rule:
    |error| <= gamma_2n sum |c_k| w^k, here with a factor ~500 to spare)."""
    pm = PortModel.from_design(design)
    n, dl = pm.numerator, pm.delta
    s = 1j * omega
    num = sum(a * s ** k for k, a in enumerate(n))
    den = s * sum(a * s ** k for k, a in enumerate(dl))
    z = num / den
    err = 1e-12 * (_abs_eval(n, omega) / np.abs(den)
                   + np.abs(z) * omega * _abs_eval(dl, omega) / np.abs(den))
    return z.real, err


def _scaled_roots(delta):
    """numpy roots of Delta, computed in the scaled variable s / w0 (better conditioned)."""
    d = len(delta) - 1
    w0 = abs(delta[0] / delta[-1]) ** (1.0 / d)
    scaled = np.array([c * w0 ** k for k, c in enumerate(delta)])
    return np.roots(scaled[::-1] / scaled[-1]) * w0


def _check_passive_design(design: Design, port: str):
    cert = certify(design, port)
    event(f"{port}: {'passive' if cert.passive else 'not passive'}")
    if not cert.passive:
        return cert
    shift = design.plant.B_l if port == "load" else 0.0
    re, err = grid_real_part(design, GRID)
    assert np.all(np.isfinite(re)) and np.all(np.isfinite(err)), design
    viol = re + shift + err < 0
    assert not viol.any(), (design, port, GRID[viol][:5], (re + shift)[viol][:5])
    # the certificate's own margin is a lower bound of the grid (margin = min over all w)
    assert np.all(re + shift + err >= cert.margin - 1e-12 * max(1.0, abs(cert.margin)))
    pm = PortModel.from_design(design)
    roots = _scaled_roots(pm.delta)
    assert np.all(roots.real < 0), (design, roots)
    return cert


@SETTINGS
@given(designs())
def test_certified_load_port_is_passive_on_a_dense_grid(design):
    _check_passive_design(design, "load")


@SETTINGS
@given(designs())
def test_certified_spring_port_is_passive_on_a_dense_grid(design):
    _check_passive_design(design, "spring")


def forms_real_part(design: Design, omega):
    """Re Z_s(j w) from the real-part forms R/D in x = w^2 (defined at w = 0), with the
    same Horner error bound as :func:`grid_real_part`."""
    pm = PortModel.from_design(design)
    f, g = pm.forms, design.gains
    x = np.asarray(omega, dtype=float) ** 2
    R = [a + g.B_imp * b + g.K_imp * c for a, b, c in
         zip(*(list(f[k]) + [0.0] * (len(f["D"]) - len(f[k])) for k in ("R_0", "R_B", "R_K")))]
    D = list(f["D"])
    num = sum(a * x ** k for k, a in enumerate(R))
    den = sum(a * x ** k for k, a in enumerate(D))
    re = num / den
    abs_r = sum((abs(a) + g.B_imp * abs(b) + g.K_imp * abs(c)) * x ** k for k, (a, b, c) in
                enumerate(zip(*(list(f[k]) + [0.0] * (len(D) - len(f[k]))
                                for k in ("R_0", "R_B", "R_K")))))
    err = 1e-12 * (abs_r + np.abs(re) * _abs_eval(D, x)) / np.abs(den)
    return re, err


@SETTINGS
@given(designs())
def test_not_passive_verdict_has_a_witness(design):
    """The converse direction: a real-part violation is seen at the reported worst w."""
    cert = certify(design, "load")
    if cert.passive or not (cert.stable and cert.residue_ok and cert.properness_ok):
        return
    assert not cert.real_part_ok and cert.margin < 0
    w = cert.worst_omega
    if math.isinf(w):
        return  # violation as w -> inf: the margin is the limit, checked by test_lmi
    event("witness at w = 0" if w == 0 else "witness at 0 < w < inf")
    re, err = forms_real_part(design, np.array([w]))
    val = re[0] + design.plant.B_l
    assert val + err[0] < 0, (design, w, val)
    assert math.isclose(val, cert.margin, rel_tol=1e-6, abs_tol=err[0])
    if w > 0:  # and the complex evaluation of n/(s Delta) agrees
        rc, errc = grid_real_part(design, np.array([w]))
        assert math.isclose(rc[0], re[0], rel_tol=1e-6, abs_tol=err[0] + errc[0])


@SETTINGS
@given(designs(mismatch=1.0, always_mismatch=True,
               structures=[s for s in STRUCTURES if s[0] != "none"]))
def test_stability_verdict_matches_numpy_roots(design):
    """The exact Routh verdict on Delta against numpy's roots (DOB loops with a nominal
    inertia off by up to 10x, so that unstable loops are common: ~10 % of draws)."""
    cert = certify(design, "load")
    roots = _scaled_roots(PortModel.from_design(design).delta)
    rel = roots.real / np.abs(roots)
    event("stable" if cert.stable else "unstable")
    if cert.stable:
        assert np.all(roots.real < 0), (design, roots)
    else:
        # a root on or right of the axis (to numpy's accuracy) and never "passive"
        assert np.max(rel) > -1e-8, (design, roots)
        assert not cert.passive

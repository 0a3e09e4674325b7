"""The sampled-data necessary condition of the optimality bound
(synth.deploy.sampled_bound): its ball polynomials against the float fundamental of
synth.deploy.discrete (an independent evaluation of the same loop: sampled_constraint_data
and sampled_re_z_spring_rows), its box bounds against the sampled-data K_imp limit at
random points of the box, and U against designs the exact sampled-data certificate
proves passive."""
import math
import random

import numpy as np
import pytest

from tests.fixtures import ROOT
from synth.certification.bound import exact_q, optimality_bound
from synth.certification.interval import kimp_interval
from synth.deploy.discrete import sampled_constraint_data, sampled_re_z_spring_rows
from synth.deploy.sampled_bound import SampledBounder
from synth.model.core import Design, Gains, Structure
from synth.spec.problem import load_spec

FS, DELAY = 1000.0, 1
#: paper box (problems/rfsea_icra2020.yaml)
BOX = {"K_p": (0.1, 10.0), "K_d": (0.01, 0.1), "f_dob_hz": (10.0, 100.0), "K_imp": (0.0, 1e7),
       "B_imp": (0.0, 0.0), "q_damping": (1.0, 1.0)}
#: the float evaluation's own rounding (it agrees with arb to about 1e-12 relative); a
#: wrong sign or a dropped delay factor moves the values by O(1)
RTOL = 1e-9


@pytest.fixture(scope="module")
def plant():
    return load_spec(ROOT / "problems" / "rfsea_icra2020.yaml").plant_model


def _bounder(plant, arch, ff, box=BOX, objective="rendered_stiffness"):
    return SampledBounder(plant, Structure(arch, ff, "normalized"), box, "load", 0.0,
                          objective, FS, DELAY)


def _re_z(plant, structure, g, k_imp, w):
    rows = sampled_constraint_data(plant, [w], FS, DELAY)
    return sampled_re_z_spring_rows(plant, structure, g["K_p"], g["K_d"], g["f_dob_hz"], k_imp,
                                    0.0, 1.0, [[float(x) for x in r] for r in rows], FS)[0]


def _point(g):
    """The bound's variables (K_p, K_d, c_q, tau, B_imp) at gains g, exact rationals."""
    wq = 2 * math.pi * g["f_dob_hz"]
    tau = math.tan(wq / FS / 2)
    return [exact_q(v) for v in (g["K_p"], g["K_d"], wq / tau, tau, 0.0)]


def _ball(bp, pt):
    from flint import arb

    m = arb(bp.mid(*pt))
    if bp.rad is None:
        return float(m.mid()), float(m.rad())
    return float(m.mid()), float(m.rad()) + float(bp.rad(*[abs(x) for x in pt])) * (1 + 1e-12)


def _random_gains(rnd, box):
    return {n: (math.exp(rnd.uniform(math.log(box[n][0]), math.log(box[n][1])))
                if box[n][0] < box[n][1] else box[n][0]) for n in ("K_p", "K_d", "f_dob_hz")}


@pytest.mark.parametrize("arch,ff", [("none", "zero"), ("dobm", "proposed"), ("dobt", "original")])
def test_ball_polynomials_enclose_the_float_fundamental(plant, arch, ff):
    """At exact t = tan(w T/2): A_s/|Dn|^2 and R_s/|Dn|^2 (ball polynomials, evaluated in
    arb at a random gain point) contain Re Z_s + B_l at K_imp = 0 and the K_imp slope
    Re Z_s(1) - Re Z_s(0) from the float rows, near DC, mid-band and near Nyquist."""
    sb = _bounder(plant, arch, ff)
    rnd = random.Random(11)
    for w in (0.01, 60.0, 900.0, 3000.0):
        t = sb.snap(w)
        wt = 2 * FS * math.atan(float(t))
        parts = sb.parts(t)
        for _ in range(4):
            g = _random_gains(rnd, BOX)
            z0, z1 = (_re_z(plant, sb.structure, g, k, wt) for k in (0.0, 1.0))
            pt = _point(g)
            d = _ball(parts["Dn2"], pt)
            assert d[0] > d[1]
            for key, want in (("A_s", z0 + plant.B_l), ("R_s", z1 - z0)):
                m, r = _ball(parts[key], pt)
                got, rad = m / d[0], (abs(m) * d[1] / d[0] + r) / (d[0] - d[1])
                assert abs(got - want) <= rad + RTOL * abs(want), (arch, w, key, got, want)


@pytest.mark.parametrize("arch,ff,box", [
    ("none", "zero", BOX),
    ("dobt", "proposed", {**BOX, "K_p": (0.1, 0.13), "K_d": (0.028, 0.036), "f_dob_hz": (80.0, 100.0)}),
    ("dobm", "proposed", {**BOX, "K_p": (7.0, 10.0), "K_d": (0.08, 0.1), "f_dob_hz": (70.0, 100.0)}),
])
def test_box_bound_is_above_the_sampled_limit_at_random_points(plant, arch, ff, box):
    """For each candidate frequency of the box, the proved bound on the box is >= the
    objective's sampled-data limit r (Re Z_s(0) + B_l)/(-(Re Z_s(1) - Re Z_s(0))) at that
    frequency (float rows) at random points of the box where the slope is negative, r the
    exact N_ref(0)/Delta(0) of the point."""
    sb = _bounder(plant, arch, ff, box)
    rnd = random.Random(5)
    pts = [_random_gains(rnd, box) for _ in range(12)]
    proved = 0
    for w in sb.candidates(box)[:3]:
        t = sb.snap(w)
        ub = sb.bound_at(t, box)[0]
        if not math.isfinite(ub):
            continue
        proved += 1
        wt = 2 * FS * math.atan(float(t))
        for g in pts:
            z0, z1 = (_re_z(plant, sb.structure, g, k, wt) for k in (0.0, 1.0))
            if z1 - z0 >= 0:
                continue
            d = Design(plant, sb.structure, Gains(K_p=g["K_p"], K_d=g["K_d"],
                                                  f_dob_hz=g["f_dob_hz"], K_imp=0.0))
            r = kimp_interval(d, "load", 0.0).ratio
            assert ub >= r * (z0 + plant.B_l) / (z0 - z1) * (1 - RTOL), (w, g)
    assert proved


def _certified_objective(plant, structure, gains):
    """The rendered stiffness of a design the exact sampled-data certificate proves
    passive at 1 kHz, one sample delay (and the continuous certificate passes)."""
    from synth.certification.certify import certify
    from synth.deploy.sampled_exact import sampled_certificate

    d = Design(plant, structure, Gains(**gains))
    assert sampled_certificate(d, FS, DELAY, "load", 0.0).verdict == "passive"
    assert certify(d, "load", 0.0).passive
    return gains["K_imp"] * kimp_interval(d.with_gains(K_imp=0.0), "load", 0.0).ratio


@pytest.mark.parametrize("arch,ff,gains,boxes", [
    # the main job's none/zero winner (synth synthesize problems/rfsea_icra2020.yaml)
    ("none", "zero", dict(K_p=10.0, K_d=0.1, f_dob_hz=10.0, K_imp=157075.31390919135), 30),
    # a dobt/original design 47 times the main job's winner (found from the bound's best box)
    ("dobt", "original", dict(K_p=7.5, K_d=0.0237, f_dob_hz=75.0, K_imp=155485.0), 12),
])
def test_sampled_bound_is_above_sampled_certified_designs(plant, arch, ff, gains, boxes):
    """U with the sampled-data condition, incumbent 1 % below a proved sampled-passive
    design (so the boxes around that design are not discarded against it), is >= its
    objective, and the relaxation names the condition."""
    st = Structure(arch, ff, "normalized")
    v = _certified_objective(plant, st, gains)
    sb = _bounder(plant, arch, ff)
    b = optimality_bound(plant, st, BOX, "load", 0.0, "rendered_stiffness", 0.99 * v,
                         time_limit=None, max_boxes=boxes, sampled=sb)
    assert b.upper >= v
    assert sb.condition in b.relaxation and np.isfinite(b.upper)

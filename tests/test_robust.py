"""Robust certification and synthesis over a set of plants (docs/robust.md).

Known answers come from the exact per-plant certificate (synth.certification.certify,
rational arithmetic): a robust "passive" must never meet a sampled plant of the set that
the exact certificate calls not passive, and a robust "not passive" must name a plant of
the set that the exact certificate calls not passive.
"""
from __future__ import annotations

from dataclasses import replace
from fractions import Fraction
import inspect
import math
from pathlib import Path
import subprocess
import sys

from hypothesis import HealthCheck, given, settings, strategies as st
import numpy as np
import pytest
import yaml

from synth.certification.certify import certify
from synth.certification.interval import kimp_interval
from synth.certification.robust import FORM_PARAMS, Iv, IvAD, controller_tied, robust_certify
from synth.errors import SpecError
from synth.model.core import Design, Gains, PortModel, Structure
from synth.model.generated import COEFFS
from synth.spec.problem import PLANT_SET_PARAMS, load_spec, parse_yaml_text, spec_from_dict

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "problems" / "robust_example.yaml"
FIXED = ROOT / "problems" / "rfsea_fixed.yaml"


def _example():
    return load_spec(EXAMPLE)


def _sample_plants(pset, n, seed):
    """n plants drawn uniformly (log) from the box, every parameter of the set varied."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        kw = {}
        for name in PLANT_SET_PARAMS:
            lo, hi = pset.box[name]
            kw[name] = float(lo if lo == hi else math.exp(rng.uniform(math.log(lo), math.log(hi))))
        out.append(replace(pset.nominal, **kw))
    return out


# --------------------------------------------------------------------------- the spec
def test_interval_spec_nominal_is_the_midpoint_and_the_set_is_the_box():
    s = _example()
    raw = parse_yaml_text(EXAMPLE.read_text())["plant"]
    assert s.plant.uncertain
    for name in ("B_m", "J_l", "B_l", "K"):
        lo, hi = raw[name]
        assert s.plant_set.box[name] == (lo, hi)
        assert getattr(s.plant_model, name) == 0.5 * (lo + hi)
        assert getattr(s.plant, name) == 0.5 * (lo + hi)  # consumers see a number
    assert s.plant_set.box["Jh_m"] == tuple(raw["nominal"]["J_m"])
    assert s.plant_model.Jh_m == 0.5 * sum(raw["nominal"]["J_m"])
    # the DOB's B_m model: not given, so the nominal plant's B_m, fixed
    assert s.plant_set.box["Bh_m"] == (s.plant_model.B_m, s.plant_model.B_m)
    assert s.plant_set.contains(s.plant_model)


def test_controller_model_of_k_and_n_in_the_spec_and_the_set():
    """``plant.nominal.K`` / ``.N``: a number is the controller's fixed K, N (the set's Kh,
    Nh); an interval makes them coordinates of the box, proven over in continuous time
    (BoxForms takes them) and named as not covered at the rate."""
    raw = parse_yaml_text(EXAMPLE.read_text())
    K = raw["plant"]["K"]
    raw["plant"]["nominal"] = {"K": [0.9 * K[0], 1.1 * K[1]], "N": 1.25e-4}
    s = spec_from_dict(raw)
    assert s.plant_set.box["Kh"] == (0.9 * K[0], 1.1 * K[1])
    assert s.plant_model.Kh == 0.5 * (0.9 * K[0] + 1.1 * K[1]) and s.plant_model.Nh == 1.25e-4
    assert s.plant_set.box["Nh"] == (1.25e-4, 1.25e-4) and "Kh" in s.plant_set.uncertain_names
    d = Design(s.plant_model, Structure("dobt", "proposed"), Gains(1.0, 0.05, 50.0, 1e4))
    from synth.certification.robust import BoxForms
    assert "Kh" in BoxForms(d, s.plant_set).names and "Nh" not in BoxForms(d, s.plant_set).names
    from synth.deploy.robust_sampled import MODEL_PARAMS
    assert "Kh" in MODEL_PARAMS and "Nh" in MODEL_PARAMS
    with pytest.raises(SpecError, match="nominal.K"):
        spec_from_dict({**raw, "plant": {**raw["plant"], "nominal": {"K": -1.0}}})


def test_number_only_spec_is_unchanged_and_a_point_set():
    s = load_spec(FIXED)
    assert not s.plant.uncertain and s.plant.intervals == {}
    assert s.plant_set.uncertain_names == []
    assert s.plant_set.nominal == s.plant_model
    assert s.plant.K == 141350.0 and s.export.delay_range is None


def test_delay_range():
    d = parse_yaml_text(FIXED.read_text())
    d["export"] = {"sample_rate_hz": 1000.0, "delay_samples": [1, 3]}
    s = spec_from_dict(d)
    assert s.export.delay_range == (1, 3) and s.export.delay_samples == 3


@pytest.mark.parametrize("value, fragment", [
    ([2.0, 1.0], "plant.K: lo > hi"), ([1.0], "plant.K: an interval must be [lo, hi]"),
    ([0.0, 1.0], "plant.K: interval must be positive"), ([1.0, "x"], "plant.K: range entries"),
    ([1.0, float("nan")], "plant.K: must be finite"), ([1.0, 1e20], "plant.K: is outside"),
    ([True, 2.0], "plant.K: range entries must be numbers")])
def test_bad_intervals_one_line_naming_the_field(value, fragment):
    d = parse_yaml_text(FIXED.read_text())
    d["plant"]["K"] = value
    with pytest.raises(SpecError) as e:
        spec_from_dict(d)
    assert fragment in str(e.value) and "\n" not in str(e.value)


# ------------------------------------------------------------ J_l, B_l do not enter Z_s
def test_generated_forms_do_not_depend_on_the_load():
    """The proof that J_l and B_l are vertex cases (docs/robust.md): no generated form
    takes them, and Z_s evaluated numerically does not change with them."""
    for key, fn in COEFFS.items():
        params = list(inspect.signature(fn).parameters)
        assert "J_l" not in params and "B_l" not in params, key
        assert params[:8] == ["J_m", "B_m", "Jh_m", "Bh_m", "Kh", "Nh", "K", "N"]
    s = _example()
    w = np.geomspace(1e-2, 1e5, 50)
    for arch, ff in [("none", "zero"), ("dobm", "proposed"), ("dobt", "original")]:
        d = Design(s.plant_model, Structure(arch, ff), Gains(2.0, 0.03, 40.0, 5e4))
        z0 = PortModel.from_design(d).z_spring(w)
        d2 = replace(d, plant=replace(d.plant, J_l=100.0, B_l=1.0))
        assert np.array_equal(PortModel.from_design(d2).z_spring(w), z0)


# ------------------------------------------------------------ interval arithmetic
_finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(a=_finite, b=_finite, c=_finite, d=_finite, t=st.floats(0, 1), u=st.floats(0, 1),
       n=st.integers(0, 5))
def test_interval_operations_contain_the_exact_result(a, b, c, d, t, u, n):
    x = Iv(np.array([min(a, b)]), np.array([max(a, b)]))
    y = Iv(np.array([min(c, d)]), np.array([max(c, d)]))
    px = Fraction(min(a, b)) + Fraction(t) * (Fraction(max(a, b)) - Fraction(min(a, b)))
    py = Fraction(min(c, d)) + Fraction(u) * (Fraction(max(c, d)) - Fraction(min(c, d)))
    for res, exact in ((x + y, px + py), (x - y, px - py), (x * y, px * py), (x ** n, px ** n),
                       (3 * x - y * 2.5, 3 * px - py * Fraction(2.5))):
        r = res if isinstance(res, Iv) else Iv(np.array([float(res)]))
        assert Fraction(float(r.lo[0])) <= exact <= Fraction(float(r.hi[0]))


@settings(max_examples=100, deadline=None)
@given(a=st.floats(0.1, 10), w=st.floats(0, 1), t=st.floats(0, 1))
def test_forward_gradient_encloses_the_derivative(a, w, t):
    """d/dp of p^3 - 2 p^2 + 5 p over [a, a (1 + w)] contains 3 p^2 - 4 p + 5."""
    lo, hi = a, a * (1 + w)
    p = IvAD(Iv(np.array([lo]), np.array([hi])), [Iv(np.ones(1))])
    f = p ** 3 - 2 * p ** 2 + 5 * p
    q = lo + t * (hi - lo)
    assert f.g[0].lo[0] <= 3 * q * q - 4 * q + 5 <= f.g[0].hi[0]
    assert f.v.lo[0] <= q ** 3 - 2 * q * q + 5 * q <= f.v.hi[0]


# ------------------------------------------------------------ the certificate
def _vertex_kimp(pset, structure, gains, port="load"):
    """The smallest exact passive K_imp upper end over the vertices of the box."""
    his = []
    names = [n for n in FORM_PARAMS if pset.box[n][0] < pset.box[n][1]]
    import itertools
    for v in itertools.product(*[pset.box[n] for n in names]):
        p = replace(pset.nominal, B_l=pset.box["B_l"][0], **dict(zip(names, v)))
        iv = kimp_interval(Design(p, structure, gains), port)
        his.append(iv.hi if iv.feasible else 0.0)
    return min(his)


def _robust_design(structure, frac):
    s = _example()
    g = Gains(K_p=3.0, K_d=0.03, f_dob_hz=30.0, K_imp=0.0)
    k = _vertex_kimp(s.plant_set, structure, g)
    return s, Design(s.plant_model, structure, replace(g, K_imp=frac * k))


@pytest.mark.slow
def test_robust_passive_design_survives_1000_sampled_plants():
    """1,000 plants of the set (every parameter varied, the load too), each through the
    exact per-plant certificate: no violation of a design the robust certificate proves."""
    s, d = _robust_design(Structure("none", "proposed"), 0.8)
    rc = robust_certify(d, s.plant_set, "load", 0.0, time_limit=60)
    assert rc.verdict == "passive", rc.reason
    assert rc.stable and rc.margin_lower_bound is not None
    assert rc.margin_lower_bound <= rc.worst_sampled_margin
    bad = [p for p in _sample_plants(s.plant_set, 1000, 1)
           if not certify(replace(d, plant=p), "load").passive]
    assert not bad, bad[:3]


@pytest.mark.slow
def test_robust_passive_dob_design_survives_sampled_plants():
    """The same for a DOB structure, where J_m, B_m, K and the nominal model enter Z_s."""
    s, d = _robust_design(Structure("dobm", "proposed"), 0.8)
    rc = robust_certify(d, s.plant_set, "load", 0.0, time_limit=60)
    assert rc.verdict == "passive", rc.reason
    bad = [p for p in _sample_plants(s.plant_set, 200, 2)
           if not certify(replace(d, plant=p), "load").passive]
    assert not bad, bad[:3]


def test_nominal_only_design_fails_somewhere_in_the_set():
    """Certified for the nominal plant (exact), shown not passive over the set: the robust
    certificate names a plant of the set that the exact certificate calls not passive."""
    s = _example()
    for arch, ff in [("none", "zero"), ("dobm", "proposed")]:
        d = Design(s.plant_model, Structure(arch, ff), Gains(3.0, 0.03, 30.0, 0.0))
        k = kimp_interval(d, "load").hi
        d = d.with_gains(K_imp=0.99 * k)
        assert certify(d, "load").passive
        rc = robust_certify(d, s.plant_set, "load", 0.0)
        assert rc.verdict == "not passive" and not rc.passive
        wp = replace(s.plant_model, **rc.worst_plant)
        assert s.plant_set.contains(wp)
        exact = certify(replace(d, plant=wp), "load")
        assert not exact.passive and rc.worst_sampled_margin == exact.margin < 0


def test_time_limit_is_not_proven_never_passive():
    s, d = _robust_design(Structure("dobm", "proposed"), 0.8)
    rc = robust_certify(d, s.plant_set, "load", 0.0, time_limit=1e-9)
    assert rc.verdict == "not proven" and not rc.passive and rc.margin_lower_bound is None


def test_the_controller_keeps_its_model_of_k_and_n_over_the_set():
    """What runs: Pt^-1 and C_ff of DOBt use K and N, the gain scale and C_ff use N; in the
    deployed controller those are its own model (Kh, Nh: the nominal plant's), fixed, while
    the plant's K varies over the set.  The set holds Kh, Nh fixed, no structure is refused
    as tied to the plant, and the certificate's worst plant is one where the controller's K
    differs from the plant's: certified there with Kh = K (a controller that follows the
    plant) its margin is another number."""
    s = _example()
    box = s.plant_set.box
    K0 = s.plant_model.K
    assert box["K"][0] < box["K"][1] and box["Kh"] == (K0, K0)
    assert box["Nh"] == (s.plant_model.N,) * 2
    d = Design(s.plant_model, Structure("dobt", "proposed"), Gains(1.0, 0.05, 50.0, 0.9 * K0))
    assert controller_tied(d, s.plant_set, s.plant_set.uncertain_names) == []
    rc = robust_certify(d, s.plant_set, "load", 0.0, time_limit=30)
    assert rc.verdict == "not passive" and rc.worst_plant["Kh"] == K0
    wp = replace(s.plant_model, **rc.worst_plant)
    assert wp.K != wp.Kh
    deployed = certify(replace(d, plant=wp), "load")
    follows = certify(replace(d, plant=replace(wp, Kh=wp.K)), "load")
    assert deployed.margin == rc.worst_sampled_margin < 0
    assert abs(follows.margin - deployed.margin) > 1e-6 * abs(deployed.margin)
    # an uncertain N: the controller keeps its gain scale g = Nh, and the set is decided
    raw = yaml.safe_load(FIXED.read_text())
    n = raw["plant"]["N"]
    raw["plant"]["N"] = [0.9 * n, 1.1 * n]
    s2 = spec_from_dict(raw)
    des = Design(s2.plant_model, Structure("none", "zero"), Gains(1.0, 0.05, 50.0, 0.5e5))
    rc = robust_certify(des, s2.plant_set, "load", 0.0)
    assert rc.verdict in ("passive", "not passive"), rc.reason


@pytest.mark.slow
def test_robust_passive_dobt_design_over_an_uncertain_k_survives_1000_sampled_plants():
    """DOBt over the issue's set with K +-20 %: a design of robust synthesis (dobt/zero,
    K_imp backed off to 0.8) is proven passive over the set, and 1,000 plants drawn from the
    set, each with the deployed controller's Kh, Nh, pass the exact per-plant certificate."""
    s = _example()
    d = Design(s.plant_model, Structure("dobt", "zero"), Gains(0.1013, 0.01399, 11.65, 0.8 * 360281.0))
    rc = robust_certify(d, s.plant_set, "load", 0.0, time_limit=60)
    assert rc.verdict == "passive", rc.reason
    plants = _sample_plants(s.plant_set, 1000, 16)
    assert all(p.Kh == s.plant_model.K for p in plants)
    bad = [p for p in plants if not certify(replace(d, plant=p), "load").passive]
    assert not bad, bad[:3]


def test_spring_port_and_a_point_set_agree_with_the_exact_certificate():
    """With no uncertain parameter the set is one plant: the robust verdict is the exact
    one (passive proven, or the exact counterexample)."""
    s = load_spec(FIXED)
    for arch, ff in [("none", "zero"), ("dobm", "zero"), ("dobt", "proposed")]:
        d = Design(s.plant_model, Structure(arch, ff), Gains(1.0, 0.05, 50.0, 0.5 * s.plant.K))
        for port in ("spring", "load"):
            exact = certify(d, port)
            rc = robust_certify(d, s.plant_set, port, 0.0)
            if exact.passive:
                assert rc.verdict in ("passive", "not proven")
            else:
                assert rc.verdict == "not passive"


_unit = st.floats(0.0, 1.0)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(wb=_unit, wk=_unit, wj=_unit, kp=st.floats(0.3, 8.0), kd=st.floats(0.01, 0.1),
       frac=st.floats(0.2, 1.1), arch=st.sampled_from([("none", "zero"), ("dobm", "zero")]),
       seed=st.integers(0, 1000))
def test_property_robust_passive_implies_every_sampled_plant_passive(wb, wk, wj, kp, kd, frac,
                                                                      arch, seed):
    """Random sets (B_m within +-50 wb %, K within +-40 wk %, nominal J_m within +-40 wj %)
    and random gains: "passive" => 25 random plants of the set exactly passive; "not
    passive" => its worst plant is in the set and exactly not passive."""
    d0 = parse_yaml_text(FIXED.read_text())
    pl = d0["plant"]
    pl["B_m"] = [pl["B_m"] * (1 - 0.5 * wb), pl["B_m"] * (1 + 0.5 * wb)]
    pl["K"] = [pl["K"] * (1 - 0.4 * wk), pl["K"] * (1 + 0.4 * wk)]
    pl["nominal"] = {"J_m": [pl["J_m"] * (1 - 0.4 * wj), pl["J_m"] * (1 + 0.4 * wj)]}
    pl["B_l"] = [50.0, 200.0]
    s = spec_from_dict(d0)
    structure = Structure(*arch)
    g = Gains(kp, kd, 30.0, 0.0)
    k = kimp_interval(Design(s.plant_model, structure, g), "load")
    if not k.feasible:
        return
    d = Design(s.plant_model, structure, replace(g, K_imp=frac * k.hi))
    rc = robust_certify(d, s.plant_set, "load", 0.0, time_limit=10)
    if rc.verdict == "passive":
        for p in _sample_plants(s.plant_set, 25, seed):
            assert certify(replace(d, plant=p), "load").passive, p
    elif rc.verdict == "not passive":
        wp = replace(s.plant_model, **rc.worst_plant)
        assert s.plant_set.contains(wp)
        assert not certify(replace(d, plant=wp), "load").passive


# ------------------------------------------------------------ outputs: CLI, gain file, figure
def _cli(args, cwd):
    env = {**__import__("os").environ, "COLUMNS": "250"}  # table titles on one line
    r = subprocess.run([sys.executable, "-m", "synth", *args], cwd=cwd, capture_output=True,
                       timeout=900, text=True, env=env)
    return r.returncode, r.stdout, r.stderr


def _small_example(tmp_path, rate=None, **controller):
    """problems/robust_example.yaml (the issue's set) with one structure (the CLI test's
    smaller case; the whole example is the benchmark's)."""
    d = parse_yaml_text(EXAMPLE.read_text())
    d["controller"].update({"architecture": "none", "feedforward": "proposed", **controller})
    if rate:
        d["export"] = {"sample_rate_hz": rate, "delay_samples": 1}
    path = tmp_path / "robust.yaml"
    path.write_text(yaml.safe_dump(d))
    return path


def test_cli_check_reports_the_robust_certificate(tmp_path):
    spec = _small_example(tmp_path, K_p=1.5, K_d=0.03, f_dob_hz=50.0, K_imp=60000.0)
    rc, out, err = _cli(["check", str(spec)], tmp_path)
    assert rc == 0, err
    assert "robust none/proposed load port over the set: PASSIVE" in out
    assert "(proven lower bound), worst sampled plant" in out
    # --margin-map: the figure over the set (one design, one port: FILE as given), refused
    # again without --force, and refused for a spec without intervals
    rc, out, err = _cli(["check", str(spec), "--margin-map", "map.svg"], tmp_path)
    assert rc == 0, err
    svg = (tmp_path / "map.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "worst plant" in svg
    rc, out, err = _cli(["check", str(spec), "--margin-map", "map.svg"], tmp_path)
    assert rc == 2 and "--margin-map" in err and "exists" in err
    rc, out, err = _cli(["check", str(FIXED), "--margin-map", "m2.png"], tmp_path)
    assert rc == 2 and "no uncertain plant parameter" in err and not (tmp_path / "m2.png").exists()
    rc, out, err = _cli(["check", str(spec), "--json"], tmp_path)
    doc = __import__("json").loads(out)
    (r,) = doc["robust"]
    assert r["verdict"] == "passive" and r["margin_lower_bound"] <= r["worst_sampled_margin"]
    assert r["plant_set"]["K"] == [113080.0, 169620.0]
    # the nominal-only stiffest design: certified for the nominal plant, not over the set
    s = load_spec(spec)
    d = Design(s.plant_model, Structure("none", "proposed"), Gains(1.5, 0.03, 50.0, 0.0))
    k = kimp_interval(d, "load").hi
    spec2 = _small_example(tmp_path, K_p=1.5, K_d=0.03, f_dob_hz=50.0, K_imp=0.999 * k)
    rc, out, err = _cli(["check", str(spec2)], tmp_path)
    assert rc == 1 and "over the set: NOT PASSIVE" in out, (out, err)


@pytest.mark.slow
def test_cli_synthesize_robust_at_a_rate_refuses_a_design_not_proven_over_the_set(tmp_path):
    """The issue's set at 1 kHz: robust synthesis enforces the sampled-data condition at
    every scenario and runs the sampled-data proof over the set; it is not proven there
    (docs/robust.md), so the result is failed, no gain file is written, exit 1, and the
    table's design is certified over the set in continuous time only.  (A gain file over a
    set that is proved at the rate: tests/test_robust_sampled.py.)"""
    spec = _small_example(tmp_path, rate=1000.0)
    rc, out, err = _cli(["synthesize", str(spec), "-o", "out", "--json"], tmp_path)
    assert rc == 1, (out, err)
    assert "NOT CERTIFIED" in err and "sampled-data loop at 1000 Hz" in err
    assert not list((tmp_path / "out").glob("*.gains.yaml"))
    (r,) = __import__("json").loads(out)["results"]
    assert r["status"] == "failed" and r["certificate"]["verdict"] == "passive"
    sp = r["certificate"]["sampled_proof"]
    assert sp["verdict"] != "passive" and sp["sample_rate_hz"] == 1000.0


def test_lifted_backoff_proves_the_plant_the_set_proof_found_not_passive():
    """The continuous-time robust design of none/proposed over the issue's set is proved
    not passive at 1 kHz at a vertex plant (the lifted operator near theta = 0 is below the
    single-sinusoid condition the NLP enforces); the back-off finds a K_imp less than 1 % lower
    that the exact per-plant certificate proves, and the design's K_imp is not."""
    from synth.deploy.robust_sampled import point_certificate
    from synth.synthesis.robust import lifted_backoff

    s = load_spec(EXAMPLE)
    d = Design(s.plant_model, Structure("none", "proposed"),
               Gains(1.4805993076890804, 0.046283971985592656, 10.0, 110493.37444855283))
    wp = s.plant_set.plant(B_m=3e-5, K=113080.0, B_l=50.0)
    assert point_certificate(d, wp, 1000.0, 1, "load", 0.0)[0] == "not passive"
    k = lifted_backoff(d, wp, 1000.0, 1, "load", 0.0, 0.1)
    assert k is not None and 0.99 * d.gains.K_imp < k < d.gains.K_imp
    assert point_certificate(d.with_gains(K_imp=k), wp, 1000.0, 1, "load", 0.0)[0] == "passive"


@pytest.mark.parametrize("objective", ["worst_case", "nominal"])
def test_robust_synthesis_is_certified_over_the_set(objective):
    """The scenario NLP's result (one structure) is proven over the set, and sampled plants
    agree with the exact certificate."""
    from synth.synthesis.robust import robust_synthesize_structure

    s = _example()
    r = robust_synthesize_structure(s, Structure("none", "proposed"), objective=objective)
    assert r.ok and r.certificate.passive and r.objective == objective
    assert r.worst_rendered_stiffness <= r.rendered_stiffness
    for p in _sample_plants(s.plant_set, 40, 3):
        assert certify(replace(r.design, plant=p), "load").passive


def test_margin_figure_marks_the_worst_plant():
    from synth.plot.render import figure_bytes
    from synth.plot.robust import influential, robust_margin_figure

    s, d = _robust_design(Structure("dobm", "proposed"), 0.8)
    rc = robust_certify(d, s.plant_set, "load", 0.0)
    names = influential(d, rc)
    assert len(names) == 2 and "J_l" not in names
    fig = robust_margin_figure(d, rc, n=6)
    ax = fig.axes[0]
    assert ax.get_xlabel() == names[0] and ax.get_ylabel() == names[1]
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == "worst plant"]
    assert line.get_xdata()[0] == rc.worst_plant[names[0]]
    assert figure_bytes(fig, "png")[:4] == b"\x89PNG"


def test_dobt_over_a_set_with_k_and_n_fixed_is_decided():
    """DOBt with K and N fixed: the issue's set (J_m's nominal +-30 %, B_m +-50 %,
    J_l, B_l) is proven for DOBt/proposed at K_imp = 0.9 K at the load port, and 200 plants
    drawn from the set pass the exact per-plant certificate (a second method); at 0.3 K a
    plant of the set is exhibited that is not passive."""
    d = parse_yaml_text(EXAMPLE.read_text())
    K = 141350.0
    d["plant"]["K"] = K
    s = spec_from_dict(d)
    assert s.plant_set.box["K"] == (K, K) and s.plant_set.box["B_m"][0] < s.plant_set.box["B_m"][1]
    des = Design(s.plant_model, Structure("dobt", "proposed"), Gains(1.0, 0.05, 50.0, 0.9 * K))
    rc = robust_certify(des, s.plant_set, "load", 0.0, time_limit=30)
    assert rc.verdict == "passive", rc.reason
    for p in _sample_plants(s.plant_set, 200, seed=16):
        assert certify(replace(des, plant=p), "load").passive, p
    low = replace(des, gains=replace(des.gains, K_imp=0.3 * K))
    rc = robust_certify(low, s.plant_set, "load", 0.0, time_limit=30)
    assert rc.verdict == "not passive"
    assert not certify(replace(low, plant=replace(s.plant_model, **rc.worst_plant)), "load").passive


def test_robust_nlp_sampled_constraints_hold_the_deployed_controller():
    """At a rate, the scenario NLP's sampled-data constraints (one synthesis Problem per
    scenario and delay of the range) equal the checker's complex evaluation
    (synthesis.discrete_re: the scenario plant in the loop, the controller discretised from
    the nominal plant's K, N with the scenario's nominal model), at every used column; the
    scenario's nominal model enters (the nominal plant's would give other values)."""
    import casadi as ca

    from synth.synthesis.robust import _ScenarioNLP, initial_scenarios
    from synth.synthesis.synthesize import discrete_re

    d = parse_yaml_text(EXAMPLE.read_text())
    d["export"] = {"sample_rate_hz": 1000.0, "delay_samples": [1, 2]}
    s = spec_from_dict(d)
    nlp = _ScenarioNLP(s, Structure("dobm", "proposed"), "load", "worst_case")
    scen = initial_scenarios(s.plant_set, "load")
    nlp.build(scen)
    assert len(nlp.sampled) == 2 * len(scen)
    nz = len(nlp.scaling.names)
    z = ca.SX.sym("z", nz)
    zl, zu = nlp.scaling.z_bounds()
    z0 = zl + 0.41 * (zu - zl)
    differs = 0
    for prob in nlp.sampled[1::3]:
        assert prob.controller_plant.K == s.plant_model.K
        assert prob.controller_plant.Jh_m == prob.plant.Jh_m
        g, dp = prob.sampled_constraints(z, prob.params([z[i] for i in range(nz)]))
        values, lbg = prob.sampled_parameters()
        got = np.array(ca.Function("g", [z, dp], [g])(z0, values.reshape(dp.shape, order="F")))
        used = np.isfinite(lbg)
        des = prob.design(prob.params(list(z0)))
        ref = discrete_re(prob, des, np.array(prob.discrete_omega)) / prob.b_ref
        np.testing.assert_allclose(got.ravel()[used], ref, rtol=1e-8, atol=1e-9)
        other = discrete_re(replace(prob, controller_plant=s.plant_model), des,
                            np.array(prob.discrete_omega)) / prob.b_ref
        differs += prob.plant.Jh_m != s.plant_model.Jh_m and not np.allclose(other, ref, rtol=1e-6)
    assert differs > 0


def test_robust_synthesis_in_worker_processes_gives_the_same_results():
    """robust_synthesize(jobs=2) runs the distinct structures in spawned worker processes:
    the same results as in this process (but the seconds), in the structures' order."""
    from synth.synthesis.robust import robust_synthesize

    d = parse_yaml_text(EXAMPLE.read_text())
    d["controller"].update({"architecture": ["none"], "feedforward": ["zero", "proposed"]})
    s = spec_from_dict(d)
    one = robust_synthesize(s, bound_boxes=4)
    two = robust_synthesize(s, bound_boxes=4, jobs=2)
    assert [r.structure.label for r in two] == ["none/zero", "none/proposed"]
    for a, b in zip(one, two):
        da, db = a.to_dict(), b.to_dict()
        for x in (da, db):
            x.pop("seconds")
            (x.get("optimality_bound") or {}).pop("seconds", None)
            (x.get("certificate") or {}).pop("seconds", None)
        assert da == db, a.structure.label

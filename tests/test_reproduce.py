"""Regression suite against Haninger, Asignacion & Oh (ICRA 2020) on problems/rfsea_icra2020_continuous.yaml.

Three kinds of test:

1. Pinned values: OUR numbers, from the exact method (``kimp_interval``: the interval
   end comes from exactly isolated stationary points of h(x) = -A(x)/R_K(x) and is
   confirmed by the exact Sturm test, pulled in by at most 1e-8 relative; in practice it
   is reproducible to a few ulps).  Pinned at rtol 1e-9, so any change to the model,
   the derivation or the interval method that moves them fails.  Values were computed
   by this code at commit 8d1d3f1 and are not the paper's.
2. The paper's qualitative claims that our model supports, asserted.
3. The claims our model does not support, as ``xfail(strict=True)`` with the reason
   (strict: if a model change makes one hold, the suite says so).
4. ``synth reproduce --quick`` end to end: every figure, CSV and the report regenerated.
"""
import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from typer.testing import CliRunner

from synth.cli.app import app
from synth.certification.certify import certify
from synth.certification.interval import kimp_interval
from synth.certification.metrics import z_region_value
from synth.model.core import Design, Gains, PortModel, Structure
from synth.paper.reproduce import PAPER_STIFF, Resolution, box_search, max_stiffness
from synth.spec.problem import load_spec

SPEC = load_spec("problems/rfsea_icra2020_continuous.yaml")
PLANT = SPEC.plant_model
K = PLANT.K
RTOL_EXACT = 1e-9  # exact-interval values (see the module docstring)

GAINS = {
    "fixed": Gains(1.0, 0.05, 50.0, 0.0),       # problems/rfsea_fixed.yaml
    "compare_kp1": Gains(1.0, 0.01, 25.0, 0.0),  # Fig. max_stiff_compare caption, K_p = 1
    "corner": Gains(0.1, 0.01, 10.0, 0.0),       # low corner of the paper box
    "corner_hi": Gains(10.0, 0.1, 100.0, 0.0),   # high corner of the paper box
}
NAN = math.nan
# max passive K_imp [N/m] = kimp_interval(design, port).hi; nan: no passive K_imp >= 0
PINNED = {
    ("fixed", "none", "zero", "spring"): 141350.0,
    ("fixed", "none", "zero", "load"): 181553.5993553152,
    ("fixed", "dobm", "zero", "spring"): 113704.6988048851,
    ("fixed", "dobm", "zero", "load"): 116776.86983922601,
    ("fixed", "dobt", "original", "spring"): NAN,
    ("fixed", "dobt", "original", "load"): 4296.61771174886,
    ("fixed", "dobt", "zero", "spring"): NAN,
    ("fixed", "dobt", "zero", "load"): 3594.1493195580756,
    ("fixed", "none", "proposed", "spring"): 141350.0,
    ("fixed", "none", "proposed", "load"): 143982.48029098514,
    ("fixed", "dobm", "proposed", "spring"): 141350.0,
    ("fixed", "dobm", "proposed", "load"): 144052.0342938141,
    ("fixed", "dobt", "proposed", "spring"): 141350.0,
    ("fixed", "dobt", "proposed", "load"): 155911.1624748102,
    ("compare_kp1", "none", "zero", "load"): 233018.8066402301,
    ("compare_kp1", "dobm", "zero", "spring"): 95104.17782275655,
    ("compare_kp1", "dobm", "zero", "load"): 97673.78403448715,
    ("compare_kp1", "dobt", "original", "load"): NAN,
    ("compare_kp1", "dobt", "zero", "load"): NAN,
    ("compare_kp1", "dobm", "proposed", "load"): 142975.6681022129,
    ("compare_kp1", "dobt", "proposed", "load"): 145533.51213394015,
    ("corner", "none", "zero", "load"): 282499.48899504956,
    ("corner", "dobm", "zero", "spring"): 63795.82549163083,
    ("corner", "dobm", "zero", "load"): 63968.19452232819,
    ("corner", "dobt", "zero", "spring"): 141350.0,
    ("corner", "dobt", "zero", "load"): 769879.023630106,
    ("corner", "dobt", "proposed", "load"): 143413.53843435738,
    ("corner_hi", "none", "zero", "load"): 158055.4404062994,
    ("corner_hi", "dobm", "zero", "spring"): 126029.11651014458,
    ("corner_hi", "dobm", "zero", "load"): 145476.18481336016,
    ("corner_hi", "dobt", "original", "load"): 172175.72933886247,
    ("corner_hi", "dobt", "zero", "load"): NAN,
    ("corner_hi", "dobm", "proposed", "load"): 145950.17244445955,
    ("corner_hi", "dobt", "proposed", "load"): 166649.6478595478,
}


def _hi(a, f, g, port):
    return kimp_interval(Design(PLANT, Structure(a, f), g), port).hi


@pytest.mark.parametrize("key", sorted(PINNED), ids=lambda k: "-".join(k))
def test_pinned_max_kimp(key):
    gname, a, f, port = key
    got = _hi(a, f, GAINS[gname], port)
    want = PINNED[key]
    if math.isnan(want):
        assert math.isnan(got)
    else:
        assert_allclose(got, want, rtol=RTOL_EXACT)


# Our optimum over the paper box (K_p in [0.1, 10], K_d in [0.01, 0.1] s, f_dob in
# [10, 100] Hz, B_imp = 0), load port, K_imp/K, for the paper's three rows.  No DOB and
# DOBt: the box corner K_p = 0.1, K_d = 0.01, f_dob = 10 Hz (an exact value pinned above);
# DOBm: the corner K_p = 10, K_d = 0.1, f_dob = 100 Hz.  Confirmed by synthesize and
# by the exact grid (benchmarks/results/reproduce_paper.json).
BOX_OPT_LOAD = {"none": 282499.48899504956 / K, "dobm": 145476.18481336016 / K}
BOX_OPT_CORNER = {"none": "corner", "dobm": "corner_hi"}  # where BOX_OPT_LOAD is attained


def _box_opt_load(a):
    """The exact max load-port K_imp/K at the corner of BOX_OPT_CORNER (C_ff = 0), computed."""
    return _hi(a, "zero", GAINS[BOX_OPT_CORNER[a]], "load") / K


def test_box_optimum_is_at_the_pinned_corners():
    """The exact grid (which contains the box corners) finds the corner values."""
    res = Resolution(sweep=2, box_kp=3, box_kd=2, box_f=2, bode=2)
    for a, want in BOX_OPT_LOAD.items():
        got = box_search(SPEC, Structure(a, "zero"), "load", res)["k_imp"]["value"] / K
        assert_allclose(got, want, rtol=RTOL_EXACT)


# --------------------------------------------------------------------------- supported
@pytest.mark.parametrize("a,f", [("none", "zero"), ("none", "proposed"), ("dobm", "proposed"),
                                 ("dobt", "proposed")])
@pytest.mark.parametrize("gname", ["fixed", "corner", "corner_hi"])
def test_spring_port_max_kimp_is_K(a, f, gname):
    """Paper, Section "Performance with coupled stability": under spring-port passivity
    the maximum stiffness is K.  Holds exactly (K_imp = K) for these structures."""
    assert_allclose(_hi(a, f, GAINS[gname], "spring"), K, rtol=1e-12)


@pytest.mark.parametrize("a,f", [("none", "zero"), ("dobm", "zero"), ("dobt", "original"),
                                 ("dobt", "zero"), ("none", "proposed"), ("dobm", "proposed"),
                                 ("dobt", "proposed")])
def test_load_port_less_conservative_than_spring_port(a, f):
    """Paper, Table stiff_results point (ii).  Re Z_s + B_l >= 0 is implied by
    Re Z_s >= 0, so the load-port interval contains the spring-port one, everywhere."""
    for kp in (0.1, 1.0, 10.0):
        for fq in (10.0, 100.0):
            g = Gains(kp, 0.05, fq, 0.0)
            sp, ld = _hi(a, f, g, "spring"), _hi(a, f, g, "load")
            if not math.isnan(sp):
                assert ld >= sp
    # and strictly at the operating points of the table rows
    assert _hi(a, f, GAINS["fixed"], "load") > (np.nan_to_num(_hi(a, f, GAINS["fixed"], "spring")))


@pytest.mark.parametrize("a", ["none", "dobm"])
def test_kimp_above_K_is_safe_at_load_port(a):
    """Paper, Table stiff_results point (i): K_imp can be safely set higher than K.  The
    exact interval at the box optimum reaches above K, and the design with K_imp just
    below its end (and above K) is certified passive at the load port; just past the end
    it is not (boundary test)."""
    hi = _box_opt_load(a)
    assert_allclose(hi, BOX_OPT_LOAD[a], rtol=RTOL_EXACT)
    assert hi > 1.0
    d = Design(PLANT, Structure(a, "zero"), GAINS[BOX_OPT_CORNER[a]])
    inside = certify(d.with_gains(K_imp=hi * K * (1 - 1e-6)), "load")
    assert inside.passive and hi * (1 - 1e-6) > 1.0
    assert not certify(d.with_gains(K_imp=hi * K * (1 + 1e-6)), "load").passive


def test_kimp_above_K_is_safe_dobt_original():
    assert _hi("dobt", "original", GAINS["corner_hi"], "load") > K


@pytest.mark.parametrize("kp", [0.1, 0.3, 1.0, 3.0, 10.0])
def test_proposed_cff_raises_max_stiffness(kp):
    """Paper, Fig. max_stiff_compare (K_d = 0.01 s, f_dob = 25 Hz, B_imp = 0): the
    proposed C_ff raises the max safe rendered stiffness of DOBm and DOBt, against C_ff = 0
    and against DOBt's original P_t^-1 Q, at every K_p of the figure (load port)."""
    g = Gains(kp, 0.01, 25.0, 0.0)

    def rendered(a, f):
        return np.nan_to_num(max_stiffness(PLANT, Structure(a, f), g, "load").rendered)

    assert rendered("dobm", "proposed") > rendered("dobm", "zero")
    for base in ("zero", "original"):
        assert rendered("dobt", "proposed") > rendered("dobt", base)


def test_proposed_cff_raises_max_stiffness_at_fixed_gains():
    g = GAINS["fixed"]
    assert _hi("dobm", "proposed", g, "load") > _hi("dobm", "zero", g, "load")
    assert _hi("dobt", "proposed", g, "load") > _hi("dobt", "original", g, "load")


@pytest.mark.xfail(strict=True, reason="not everywhere in the box: at K_p = 10, K_d = 0.1 s, "
                   "f_dob = 100 Hz DOBt with P_t^-1 Q allows 1.218 K against 1.179 K with the "
                   "proposed C_ff, and its box optimum (1.2437 K, synthesize) exceeds the "
                   "proposed one's (1.2384 K)")
def test_paper_proposed_cff_raises_dobt_everywhere():
    g = GAINS["corner_hi"]
    assert _hi("dobt", "proposed", g, "load") > _hi("dobt", "original", g, "load")


def test_max_stiffness_monotonic_in_q_cutoff_and_kd():
    """Paper, Section "Feedback control": results are monotonic in the Q cutoff and K_d
    (DOBm with C_ff = 0, DOBt with C_ff = P_t^-1 Q and with the proposed C_ff, load port)."""
    fs = np.geomspace(10, 100, 7)
    kds = np.geomspace(0.01, 0.1, 7)
    for a, f, strict_f in (("dobm", "zero", True), ("dobt", "original", True), ("dobt", "proposed", True)):
        vf = np.nan_to_num([_hi(a, f, Gains(1.0, 0.1, x, 0.0), "load") for x in fs])
        vk = np.nan_to_num([_hi(a, f, Gains(1.0, x, 50.0, 0.0), "load") for x in kds])
        assert np.all(np.diff(vf) > 0) if strict_f else np.all(np.diff(vf) >= 0)
        # DOBm's bound binds at w = 0 and does not depend on K_d: non-decreasing, not strict
        assert np.all(np.diff(vk) >= -RTOL_EXACT * vk[1:])


def test_kp_raises_max_stiffness_without_dob_and_dobm():
    """Paper, Fig. max_stiff_no_cff (b): K_p improves max stiffness for no DOB and DOBm.
    DOBm: the max K_imp rises with K_p.  No DOB: the max *rendered* stiffness rises
    (K_imp N_ref(0)/Delta(0) = K_imp K_p/(K_p+1)) though the max K_imp itself falls."""
    kps = np.geomspace(0.1, 10, 7)
    dobm = [_hi("dobm", "zero", Gains(x, 0.05, 50.0, 0.0), "load") for x in kps]
    assert np.all(np.diff(dobm) > 0)
    ms = [max_stiffness(PLANT, Structure("none", "zero"), Gains(x, 0.05, 50.0, 0.0), "load") for x in kps]
    assert np.all(np.diff([m.rendered for m in ms]) > 0)
    assert np.all(np.diff([m.k_imp for m in ms]) < 0)


def test_z_l_unchanged_by_feedforward():
    """Paper, Fig. z-region_cff_comparison caption: the low-impedance performance (Z_l,
    K_imp = 0) of DOBm and DOBt is unchanged by the feedforward."""
    w = np.geomspace(1e-2, 1e6, 400)
    for a in ("dobm", "dobt"):
        zs = [PortModel.from_design(Design(PLANT, Structure(a, f), GAINS["fixed"])).z_spring(w)
              for f in ("zero", "original", "proposed")]
        for z in zs[1:]:
            assert_allclose(z, zs[0], rtol=1e-12)


def test_proposed_cff_raises_z_region():
    """Paper, Fig. z-region_cff_comparison: the proposed C_ff enlarges the Z-region
    (Z_u at the max K_imp passive at the load port), "especially for the DOBt"."""
    g = GAINS["fixed"]
    z = {}
    for a, f in (("dobm", "zero"), ("dobm", "proposed"), ("dobt", "original"), ("dobt", "proposed")):
        d = Design(PLANT, Structure(a, f), g)
        z[(a, f)] = z_region_value(d, _hi(a, f, g, "load")).value
    assert z[("dobm", "proposed")] > z[("dobm", "zero")]
    assert z[("dobt", "proposed")] > z[("dobt", "original")]
    gain_dobm = z[("dobm", "proposed")] / z[("dobm", "zero")]
    gain_dobt = z[("dobt", "proposed")] / z[("dobt", "original")]
    assert gain_dobt > gain_dobm


@pytest.mark.parametrize("a", ["none", "dobm", "dobt"])
def test_z_region_grows_with_kp_at_fixed_impedance(a):
    """Paper, Section "Architecture comparison": for a fixed I_u the Z-region increases
    with |C|.  Non-decreasing in K_p (flat at low K_p, where Bode's integral fixes it)."""
    vals = [z_region_value(Design(PLANT, Structure(a, "zero"), Gains(x, 0.05, 50.0, 1e4))).value
            for x in (0.1, 0.3, 1.0, 3.0, 10.0)]
    assert np.all(np.diff(vals) >= -1e-6)
    assert vals[-1] > 2 * vals[0]


# --------------------------------------------------------------------------- not supported
@pytest.mark.xfail(strict=True, reason="DOBm with C_ff = 0: our max spring-passive K_imp "
                   "over the paper box is 0.8916 K (synthesize and exact grid), not K")
def test_paper_spring_port_max_is_K_for_dobm():
    assert_allclose(_hi("dobm", "zero", GAINS["corner_hi"], "spring"), K, rtol=1e-6)


@pytest.mark.xfail(strict=True, reason="DOBt with C_ff = P_t^-1 Q: no K_imp > 0 is "
                   "spring-passive anywhere we sampled in the paper box (synthesize's best "
                   "point has K_imp = 0)")
def test_paper_spring_port_max_is_K_for_dobt_original():
    vals = [_hi("dobt", "original", g, "spring") for g in GAINS.values()]
    assert np.nanmax(np.nan_to_num(vals)) >= K * (1 - 1e-6)


@pytest.mark.xfail(strict=True, reason="our load-port maxima are 1.999 (no DOB), 1.029 "
                   "(DOBm), 1.244 (DOBt) K_imp/K against the paper's 1.93, 1.93, 1.85; "
                   "no DOB is within 4 %, the DOB rows are not (docs/reproduction.md)")
@pytest.mark.parametrize("a", ["dobm", "dobt"])
def test_paper_load_port_values(a):
    # DOBt: the exact value at the box corner K_p = 10, K_d = 0.1 s, f_dob = 100 Hz (1.218 K;
    # synthesize's interior optimum is 1.2437 K, still 33 % below the paper)
    ours = (_box_opt_load("dobm") if a == "dobm"
            else _hi("dobt", "original", GAINS["corner_hi"], "load") / K)
    assert_allclose(ours, PAPER_STIFF[a]["load"], rtol=0.05)


def test_paper_load_port_value_no_dob_within_4_percent():
    """Documented: the no-DOB row agrees to 3.6 % (ours higher), at the box corner
    K_p = 0.1, K_d = 0.01 s; the paper does not say where its optimum lies."""
    ours = _box_opt_load("none")
    assert_allclose(ours, PAPER_STIFF["none"]["load"], rtol=0.04)
    assert ours > PAPER_STIFF["none"]["load"]


@pytest.mark.xfail(strict=True, reason="Table stiff_results caption: 'the DOBm allows a "
                   "slightly higher stiffness than the DOBt and no DOB'; in our model DOBm "
                   "(1.029 K) is below both no DOB (1.999 K) and DOBt with P_t^-1 Q (>= 1.218 K)")
def test_paper_dobm_highest():
    dobt = _hi("dobt", "original", GAINS["corner_hi"], "load") / K
    assert _box_opt_load("dobm") >= max(_box_opt_load("none"), dobt)


@pytest.mark.xfail(strict=True, reason="Fig. max_stiff_compare text: 'as K_p increases, "
                   "maximum K_imp decreases'; for DOBm (C_ff = 0, K_d = 0.01 s, 25 Hz) our "
                   "max K_imp increases with K_p (0.675 K at 0.1 to 0.855 K at 10)")
def test_paper_kimp_decreases_with_kp_dobm():
    kps = np.geomspace(0.1, 10, 5)
    v = [_hi("dobm", "zero", Gains(x, 0.01, 25.0, 0.0), "load") for x in kps]
    assert np.all(np.diff(v) < 0)


def test_kimp_decreases_with_kp_dobt_proposed():
    """The same claim holds for DOBt with the proposed C_ff (K_d = 0.01 s, 25 Hz)."""
    kps = np.geomspace(0.1, 10, 5)
    v = [_hi("dobt", "proposed", Gains(x, 0.01, 25.0, 0.0), "load") for x in kps]
    assert np.all(np.diff(v) < 0)


# --------------------------------------------------------------------------- end to end
def test_shipped_paper_spec_is_the_repository_one():
    """The spec shipped as package data (reproduce's default) is problems/'s, byte for byte."""
    from synth.paper.reproduce import PAPER_SPEC as SHIPPED
    from tests.fixtures import PAPER_SPEC

    assert SHIPPED.read_bytes() == PAPER_SPEC.read_bytes()


def test_reproduce_quick_cli(tmp_path, monkeypatch):
    """`synth reproduce --quick` regenerates every figure, CSV and the report, run from a
    directory that has no problems/ folder (the paper spec ships with the package)."""
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "rep"
    r = CliRunner().invoke(app, ["reproduce", "--quick", "--out", str(out)])
    assert r.exit_code == 0, r.output
    # progress on stderr for every stage, the coupled-stability one included (piped: lines)
    from synth.cli.progress import PREFIX
    from synth.sim.validate import STAGES

    got = [ln[len(PREFIX):] for ln in r.stderr.splitlines() if ln.startswith(PREFIX)]
    for stage in ("table stiff_results", "fig max_stiff_compare", "fig PO_results",
                  f"table coupled_stab_table: {STAGES[0]}"):
        assert any(ln.startswith(f"{stage} done (") for ln in got), (stage, got)
    for name in ("max_stiff_no_cff", "max_stiff_compare", "z-region_cff_comparison"):
        png = (out / f"{name}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
        svg = (out / f"{name}.svg").read_text()       # the SVG beside the PNG
        assert svg.startswith("<?xml") and "<svg" in svg and svg.count("<path") > 10
        assert (out / f"{name}.csv").stat().st_size > 200
    report = (out / "REPORT.md").read_text()
    for name in ("max_stiff_no_cff.png", "max_stiff_compare.png", "z-region_cff_comparison.png"):
        assert f"]({name})" in report
    res = json.loads((out / "results.json").read_text())
    sim = res["simulation"]
    if sim["po"]["available"]:  # the simulator has landed: its figure and table too
        assert (out / "PO_results.png").read_bytes()[:4] == b"\x89PNG"
        assert "<svg" in (out / "PO_results.svg").read_text()
        assert "](PO_results.png)" in report
    if sim["coupled"]["available"]:
        assert (out / "coupled_stab_table.csv").stat().st_size > 50
        assert "| dobm/zero | load |" in report
    rows = {(r["architecture"], r["feedforward"]): r for r in res["stiff_results"]}
    # the quick grid contains the corners, so the table finds at least the pinned corner values
    assert rows[("none", "zero")]["load"]["k_imp_ratio"] >= BOX_OPT_LOAD["none"] * (1 - RTOL_EXACT)
    assert rows[("dobm", "zero")]["load"]["k_imp_ratio"] >= BOX_OPT_LOAD["dobm"] * (1 - RTOL_EXACT)
    assert_allclose(rows[("none", "zero")]["spring"]["k_imp_ratio"], 1.0, rtol=1e-12)
    for row in rows.values():  # two certified methods: synthesize must not lose much to the grid
        for port in ("spring", "load"):
            e = row[port]
            if res["used_synthesize"] and e.get("synth_k_imp_ratio") is not None:
                assert e["synth_k_imp_ratio"] >= e["grid_k_imp_ratio"] * (1 - 1e-3)


@pytest.mark.parametrize("a,f", [("none", "zero"), ("dobm", "zero"), ("dobt", "original")])
def test_synthesize_reaches_the_exact_box_values(a, f):
    """Two methods for one answer: synthesize's certified optimum over the box is at
    least the best exact value at the box corners (synthesize found these corners in the
    full run; benchmarks/results/reproduce_paper.json)."""
    from synth.paper.reproduce import synthesized_optimum

    so = synthesized_optimum(SPEC, Structure(a, f), "load", "k_imp")
    assert so["status"] == "certified"
    corners = [_hi(a, f, Gains(kp, kd, fq, 0.0), "load")
               for kp in (0.1, 10.0) for kd in (0.01, 0.1) for fq in (10.0, 100.0)]
    best = np.nanmax(np.array(corners, dtype=float))
    assert so["value"] >= best * (1 - 1e-6)
    # and it is certified: the design it returns is passive at the load port
    d = Design(PLANT, Structure(a, f), Gains(**{k: so["gains"][k] for k in ("K_p", "K_d", "f_dob_hz", "B_imp", "K_imp")}))
    from synth.certification.certify import certify
    assert certify(d, "load").passive


# Z-region [rad/s] at the max load-port-passive K_imp, and the half-power torque-tracking
# bandwidth [rad/s], at K_p = 1, K_d = 0.05 s, f_dob = 50 Hz (the Z-region table of
# docs/reproduction.md).  Computed by this code (synth.certification.metrics) at commit 4eda69b.
# Tolerances: the quadrature runs at epsrel 1e-10 per piece with a stated head + tail
# bound of about 1e-9 rad/s, so rtol 1e-8 is 100x that; the bandwidth is a Brent root in
# log(omega) with xtol 1e-14, so rtol 1e-9.
PINNED_Z = {
    ("none", "zero"): (36.118773896024095, 58.33272769063959),
    ("dobm", "zero"): (25.309875946729264, 26.087163085853682),
    ("dobm", "proposed"): (33.94058683341327, 28.903643299924997),
    ("dobt", "zero"): (32.184913671020894, 58.33272769063954),
    ("dobt", "original"): (49.40181576404065, 238.4947869560912),
    ("dobt", "proposed"): (409.24667946140573, 239.76883365194783),
}


@pytest.mark.parametrize("key", sorted(PINNED_Z), ids=lambda k: "/".join(k))
def test_pinned_z_region_and_bandwidth(key):
    from synth.certification.metrics import torque_bandwidth, z_region_result

    d = Design(PLANT, Structure(*key), GAINS["fixed"])
    z = z_region_result(d, "load")
    assert z.error_bound < 1e-8
    assert_allclose(z.value, PINNED_Z[key][0], rtol=1e-8)
    assert_allclose(torque_bandwidth(d).omega, PINNED_Z[key][1], rtol=1e-9)


def test_reproduce_bad_spec_is_one_line_exit_2(tmp_path):
    r = CliRunner().invoke(app, ["reproduce", "--quick", "--spec", str(tmp_path / "missing.yaml"),
                                 "--out", str(tmp_path / "o")])
    assert r.exit_code == 2
    assert "no such file" in r.output
    assert "Traceback" not in r.output

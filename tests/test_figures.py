"""The figures' defects of issue 15 mended: a legend lists only what is drawn, curves that
coincide stay distinguishable (and are said to coincide), an axis carries no offset or
x 1eN multiplier, a short transient gets a zoom, and every label is in one math style."""
from __future__ import annotations

import re

import numpy as np
import pytest

from synth.model.core import Gains
from tests.fixtures import PAPER_SPEC, make_design

#: ASCII math outside $...$: a subscript or superscript, or a Greek name spelled out.
ASCII_MATH = re.compile(r"[A-Za-z0-9}]_[A-Za-z0-9{]|\^|\b(omega|tau|theta|Delta|int)\b")


def _all_axes(fig) -> list:
    """Every axes of ``fig``, the insets (child axes) included."""
    out = []
    for ax in fig.get_axes():
        out += [ax, *ax.child_axes]
    return out


def _texts(fig) -> list[str]:
    """Axis labels, titles, legend entries and free text of every axes (insets too)."""
    out = [t.get_text() for t in fig.texts]
    if fig._suptitle is not None:
        out.append(fig._suptitle.get_text())
    for ax in _all_axes(fig):
        out += [ax.get_xlabel(), ax.get_ylabel(), ax.get_title(), ax.get_title("left")]
        out += [t.get_text() for t in ax.texts]
        leg = ax.get_legend()
        if leg is not None:
            out += [t.get_text() for t in leg.get_texts()]
    return [t for t in out if t]


def assert_one_math_style(fig):
    for text in _texts(fig):
        bare = re.sub(r"\$[^$]*\$", "", text)
        assert not ASCII_MATH.search(bare), f"ASCII math in {text!r}"


def assert_legends_list_drawn_data(fig):
    for ax in _all_axes(fig):
        handles, labels = ax.get_legend_handles_labels()
        for h, lab in zip(handles, labels):
            if hasattr(h, "get_ydata"):
                y = np.asarray(h.get_ydata(), dtype=float)
                assert y.size and np.isfinite(y).any(), f"legend entry {lab!r} draws nothing"


def assert_no_offset_text(fig):
    for ax in _all_axes(fig):
        for axis in (ax.xaxis, ax.yaxis):
            assert axis.get_offset_text().get_text() == "", (ax.get_ylabel(), axis.get_offset_text())


def _draw(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    return fig


# --- the paper's figures (synth.paper.reproduce) -------------------------------------------
@pytest.fixture(scope="module")
def paper():
    from synth.paper.reproduce import Resolution
    from synth.spec.problem import load_spec

    return load_spec(PAPER_SPEC), Resolution.make(True)


def test_max_stiff_compare_labels_only_what_is_drawn(paper):
    """DOBt with C_ff = P_t^-1 Q has no passive K_imp at any K_p of the sweep: it draws no
    line, so it has no legend entry (it is named in the panel instead)."""
    from synth.paper.reproduce import fig_max_stiff_compare, plot_compare

    spec, res = paper
    data = fig_max_stiff_compare(spec, res, lambda: None)
    assert not any(m.feasible for m in data["series"]["dobt/original"])   # the case at issue
    fig = _draw(plot_compare(data, spec.plant.K))
    assert_legends_list_drawn_data(fig)
    labels = fig.axes[1].get_legend_handles_labels()[1]
    assert labels and not any("P_t^{-1}" in lab for lab in labels)
    assert any("no passive" in t.get_text() and "P_t^{-1}" in t.get_text() for t in fig.axes[1].texts)
    assert_one_math_style(fig)
    assert_no_offset_text(fig)


def test_other_paper_figures_label_only_what_is_drawn(paper):
    from synth.paper.reproduce import fig_max_stiff_no_cff, fig_z_region, plot_no_cff, plot_z_region

    spec, res = paper
    for fig in (plot_no_cff(fig_max_stiff_no_cff(spec, res, lambda: None), spec.plant.K),
                plot_z_region(fig_z_region(spec, res, lambda: None))):
        _draw(fig)
        assert_legends_list_drawn_data(fig)
        assert_one_math_style(fig)


def _po_data(gap: float):
    t = np.linspace(0.0, 0.5, 200)
    base = 0.016 * (1 - np.exp(-t / 0.01))
    runs = [{"factor": f, "K_imp": f * 1e5, "t": t.tolist(), "E_load": (base + k * gap).tolist(),
             "E_spring": (base - k * 0.004).tolist(), "verdict": "stable"}
            for k, f in enumerate((0.9, 1.1, 1.5))]
    return {"series": {"none/zero": {"runs": runs}}}


def test_po_results_curves_that_coincide_stay_visible_and_are_said_to_coincide():
    from synth.paper.reproduce import plot_po

    fig = _draw(plot_po(_po_data(gap=1e-9)))
    load_ax, spring_ax = fig.axes[0], fig.axes[1]
    lines = load_ax.get_lines()[:3]
    styles = {(ln.get_color(), ln.get_linestyle(), ln.get_marker()) for ln in lines}
    assert len(styles) == 3                                    # each distinguishable
    assert len({str(ln.get_markevery()) for ln in lines}) == 3  # markers staggered
    notes = [t.get_text() for t in load_ax.texts]
    assert any("3 curves coincide" in n and "2e-09 J" in n for n in notes), notes
    assert not any("coincide" in t.get_text() for t in spring_ax.texts)   # 4 mJ apart: not
    assert_one_math_style(fig)
    assert_legends_list_drawn_data(fig)
    fig = _draw(plot_po(_po_data(gap=1e-3)))                   # apart by 6 % of the range
    assert not any("coincide" in t.get_text() for t in fig.axes[0].texts)


# --- the simulation figure (synth.sim.plots) -----------------------------------------------
def _sim(design, scenario):
    from synth.sim.simulate import simulate
    from synth.spec.problem import load_spec
    from synth.spec.simulation import parse_simulation
    from tests.fixtures import ROOT

    cfg = parse_simulation(load_spec(ROOT / "problems" / "rfsea_fixed.yaml").simulation).model_dump()
    return simulate(design, cfg, scenario=scenario)


def test_diverging_simulation_axes_take_a_prefix_and_no_offset():
    """dobt/zero at K_imp = 20 K diverges under a hammer strike (motor torque ~1e4 N m):
    the torque axis reads kN m, not mN m with a x 1e7 offset."""
    from synth.sim.plots import figure

    r = _sim(make_design("dobt", "zero", K_imp=20 * 141350.0), "hammer")
    assert r.verdict.kind == "divergent" and np.max(np.abs(r.series["u"])) > 1e3
    fig = _draw(figure(r))
    assert_no_offset_text(fig)
    torque = fig.axes[2]
    assert torque.get_ylabel() == "torque [kN m]"
    peak = max(np.max(np.abs(ln.get_ydata())) for ln in torque.get_lines())
    assert 1.0 <= peak < 1000.0
    assert_one_math_style(fig)


def test_fixed_load_transient_gets_a_zoom():
    """The 10 N step settles in about 0.1 s of the 2 s run: an inset shows the step."""
    from synth.sim.plots import figure

    r = _sim(make_design("dobt", "proposed", K_imp=141350.0), "fixed_load")
    fig = _draw(figure(r))
    assert len(fig.axes) == 4
    insets = [c for a in fig.axes for c in a.child_axes]
    assert len(insets) == 2                                   # forces and torque panels
    lo, hi = insets[0].get_xlim()
    step = 0.01                                               # simulation.fixed_load.step_time_s
    assert lo <= step < hi and hi - lo <= 0.25 * r.t[-1]
    tau = insets[0].get_lines()[0].get_ydata()
    assert np.max(tau) > 10.0 > np.min(tau)                   # the step and its overshoot
    assert_no_offset_text(fig)
    assert_one_math_style(fig)


def test_a_collision_at_rest_gets_no_zoom():
    """No reference step (load-port hammer with a constant reference): no inset."""
    from synth.sim.plots import figure

    r = _sim(make_design("dobt", "proposed", K_imp=0.5 * 141350.0), "hammer")
    assert r.reference_constant
    fig = _draw(figure(r))
    assert len(fig.axes) == 4 and not any(a.child_axes for a in fig.axes)


# --- the design figures (synth.plot.design) ------------------------------------------------
def test_design_figures_use_one_math_style():
    from synth.certification.check import check_design
    from synth.plot.design import bode_figure, re_z_figure, z_region_figure

    d = make_design("dobt", "proposed", K_p=1.0, K_d=0.05, f_dob_hz=50.0, K_imp=141350.0)
    for fig in (re_z_figure([check_design(d, lmi=False)], ("spring", "load")), bode_figure(d),
                z_region_figure(d)):
        _draw(fig)
        assert_one_math_style(fig)
        assert_legends_list_drawn_data(fig)
        assert_no_offset_text(fig)


def test_si_scale():
    from synth.plot.render import si_scale

    assert si_scale([2.5e7, -1.0], "N m") == (1e-6, "MN m")
    assert si_scale([0.0004], "N m") == (1e6, "\N{MICRO SIGN}N m")
    assert si_scale([0.0, np.nan], "J") == (1.0, "J")
    f, u = si_scale([-0.07], "m")
    assert u == "mm" and f == 1e3

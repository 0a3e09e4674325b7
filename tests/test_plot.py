"""synth.plot: the figures of a design come from PortModel and the certificate, are drawn
without pyplot or global matplotlib state, and `synth check --plot` writes them."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from synth.certification.certify import certify
from synth.cli.app import app
from synth.model.core import PortModel
from tests.fixtures import ROOT, make_design

ONE = """\
name: plot-one
plant: {J_m: 6.4e-6, B_m: 6.0e-5, J_l: 7.0, B_l: 100.0, K: 141350.0, N: 1.2732366e-4}
controller:
  architecture: [dobt]
  feedforward: [zero]
  K_p: 1.0
  K_d: 0.05
  f_dob_hz: 50.0
  B_imp: 0.0
  K_imp: 141350.0
"""


def _marker(ax):
    (pt,) = [ln for ln in ax.get_lines() if ln.get_marker() in ("o", "<", ">")]
    return pt.get_xdata()[0], pt.get_ydata()[0]


@pytest.mark.parametrize("port", ["spring", "load"])
def test_re_z_marks_the_certificates_worst_frequency_and_margin(port):
    """dobt/zero at the fixed gains of rfsea_fixed.yaml is not passive at an interior
    frequency (26.5 rad/s at the load port, `synth check`): the marker sits at the exact
    certificate's (worst_omega, margin), and the plotted curve, evaluated by PortModel on a
    grid holding that frequency, has its grid minimum there (a second method: the grid
    cannot go below the exact infimum, and meets it at the marked point)."""
    from synth.plot.design import re_z_figure
    from synth.certification.check import check_design

    d = make_design("dobt", "zero", K_p=1.0, K_d=0.05, f_dob_hz=50.0, K_imp=141350.0)
    r = check_design(d, lmi=False)
    c = certify(d, port)
    assert math.isfinite(c.worst_omega) and c.worst_omega > 0 and not c.passive
    fig = re_z_figure([r], (port,))
    ax = fig.axes[0]
    x, y = _marker(ax)
    assert x == c.worst_omega and y == c.margin
    w, curve = ax.get_lines()[0].get_data()
    shift = d.plant.B_l if port == "load" else 0.0
    assert np.allclose(curve, PortModel.from_design(d).re_z_spring(w) + shift, rtol=0, atol=0)
    assert np.min(curve) >= c.margin - 1e-9 * abs(c.margin)
    assert curve[np.searchsorted(w, c.worst_omega)] == pytest.approx(c.margin, rel=1e-9)


def test_minimum_at_zero_or_infinity_is_marked_at_the_edge():
    from synth.plot.design import re_z_figure
    from synth.certification.check import check_design

    d = make_design("none", "zero", K_p=1.0, K_d=0.05, f_dob_hz=50.0, K_imp=141350.0)
    r = check_design(d, lmi=False)
    fig = re_z_figure([r], ("load",))
    ax = fig.axes[0]
    w = ax.get_lines()[0].get_xdata()
    x, y = _marker(ax)
    assert y == r.load.margin
    assert x == (w[-1] if math.isinf(r.load.worst_omega) else w[0])


def test_figures_leave_matplotlib_state_alone(tmp_path):
    """No pyplot, no backend switch, no rcParams change: the figures are drawn in a
    subprocess that checks all three afterwards."""
    code = f"""
import matplotlib, sys
raw = lambda: {{k: dict.__getitem__(matplotlib.rcParams, k) for k in dict.keys(matplotlib.rcParams)}}
before = raw()   # read raw: rcParams["backend"] would resolve the backend (and load pyplot)
from synth.plot.design import re_z_figure, bode_figure, z_region_figure
from synth.plot.render import write_figure
from synth.certification.check import check_design
from tests.fixtures import make_design
d = make_design("dobt", "proposed", K_p=1.0, K_d=0.05, f_dob_hz=50.0, K_imp=141350.0)
r = check_design(d, lmi=False)
for i, fig in enumerate([re_z_figure([r], ("spring", "load")), bode_figure(d), z_region_figure(d)]):
    for fmt in ("png", "svg", "pdf"):
        write_figure(fig, r"{tmp_path}/f%d." % i + fmt)
assert "matplotlib.pyplot" not in sys.modules
assert raw() == before
print("ok")
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr
    assert (tmp_path / "f0.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "f1.pdf").read_bytes()[:5] == b"%PDF-"
    svg = (tmp_path / "f2.svg").read_text()
    assert "<svg" in svg and svg.count("<path") > 5


def test_check_plot_writes_each_format_and_refuses_bad_paths(tmp_path):
    spec = tmp_path / "one.yaml"
    spec.write_text(ONE)
    runner = CliRunner()
    for fmt, magic in (("png", b"\x89PNG"), ("svg", b"<?xml"), ("pdf", b"%PDF")):
        out = tmp_path / f"re_z.{fmt}"
        r = runner.invoke(app, ["check", str(spec), "--plot", str(out)])
        assert r.exit_code == 1, r.output      # dobt/zero: not passive at the load port
        assert out.read_bytes()[:len(magic)] == magic
    svg = (tmp_path / "re_z.svg").read_text()
    assert "dobt/zero, load port:" in svg and "NOT passive (exact, continuous)" in svg  # text kept
    r = runner.invoke(app, ["check", str(spec), "--plot", str(tmp_path / "re_z.png")])
    assert r.exit_code == 2 and "--plot:" in r.output and "exists" in r.output
    r = runner.invoke(app, ["check", str(spec), "--plot", str(tmp_path / "re_z.gif")])
    assert r.exit_code == 2 and "--plot: re_z.gif: a figure is written as .png, .svg or .pdf" in r.output
    assert "Traceback" not in r.output
    r = runner.invoke(app, ["check", str(spec), "--port", "both", "--force",
                            "--plot", str(tmp_path / "re_z.png")])
    assert r.exit_code == 1

"""`synth report`: one self-contained HTML file, rendered in a real browser (headless
Chromium) for the README's main job (one structure of problems/rfsea_icra2020.yaml,
synthesized, then reported from its gain file: all nine take minutes of exact
sampled-data proofs) and for problems/rotary_example.yaml (fixed gains)."""
from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from synth.cli.app import app
from tests.fixtures import ROOT

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed "
                                    "(CI installs it in .ci/run: apt-get install chromium)")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
FIGURES = ("re_z", "bode", "z_region", "simulation")


def chromium(page: Path, *args) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory() as profile:
        return subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args,
                               page.resolve().as_uri()], capture_output=True, timeout=120)


def rendered(page: Path, shot: Path) -> None:
    """The page renders its figures in Chromium: the DOM holds each figure's SVG with a
    non-zero size, and the screenshot shows plotted curves (pixels of matplotlib's C0
    blue, which no table or text uses) in several bands of the page."""
    import numpy as np
    from PIL import Image

    dom = chromium(page, "--dump-dom").stdout.decode()
    for name in FIGURES:
        m = re.search(rf"<figure data-figure=\"{name}\"><svg[^>]*"
                      rf"width=\"([0-9.]+)pt\" height=\"([0-9.]+)pt\"", dom)
        assert m and float(m[1]) > 100 and float(m[2]) > 50, name
    r = chromium(page, f"--screenshot={shot}", "--window-size=1200,3000")
    assert r.returncode == 0 and shot.exists(), r.stderr.decode()[-500:]
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    assert img.shape[:2] == (3000, 1200)
    blue = np.all(np.abs(img - (31, 119, 180)) <= 40, axis=2)
    assert (img.min(axis=2) < 250).mean() > 0.05                # not blank
    bands = [blue[i:i + 300].sum() for i in range(0, 3000, 300)]
    assert sum(b > 200 for b in bands) >= 4, bands              # curves in >= 4 bands


def offline(text: str) -> None:
    assert "<script" not in text and "<link" not in text and "src=" not in text
    assert not re.search(r"(href|url)\(?=?['\"]?https?:", text)
    assert "<img" not in text


def fixed_one_structure(tmp_path) -> Path:
    d = yaml.safe_load((ROOT / "problems" / "rfsea_fixed.yaml").read_text())
    d["name"] = "rfsea-fixed-dobt-proposed"
    d["controller"]["architecture"] = ["dobt"]
    d["controller"]["feedforward"] = ["proposed"]
    p = tmp_path / "rfsea_one.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def test_report_of_fixed_gains_follows_the_verdicts(tmp_path):
    """rfsea_fixed.yaml's dobt/proposed (one structure, so the test stays short): the exit
    code, the headline and the table's verdict follow the exact sampled-data load-port
    certificate (today "unknown": not proved, so exit 1 and NOT PASSIVE)."""
    spec = fixed_one_structure(tmp_path)
    out = tmp_path / "r.html"
    r = CliRunner().invoke(app, ["report", str(spec), "-o", str(out)])
    text = out.read_text()
    offline(text)
    from synth.deploy.checks import check_deployment
    from synth.spec.problem import load_spec

    (res,) = check_deployment(load_spec(spec))
    load = res.exact["load"]["verdict"]
    # the exit code and the page's headline follow the exact sampled-data load-port verdict
    assert r.exit_code == (0 if load == "passive" else 1), r.output
    assert ("NOT PASSIVE" in text) == (load != "passive")
    assert f"<td class='{ {'passive': 'ok', 'not passive': 'bad'}.get(load, 'unk') }'>{load}</td>" in text
    assert "sampled-data at 1000 Hz, 1 sample(s) delay" in text
    r = CliRunner().invoke(app, ["report", str(spec), "-o", str(out)])
    assert r.exit_code == 2 and "exists" in r.output


@needs_chromium
def test_report_of_the_rotary_example_renders(tmp_path):
    """problems/rotary_example.yaml (fixed gains, K_imp = K/2) is proved passive at the
    load port continuous and at 1 kHz / 1 sample, so the report exits 0."""
    out = tmp_path / "rotary.html"
    r = CliRunner().invoke(app, ["report", str(ROOT / "problems" / "rotary_example.yaml"),
                                 "-o", str(out), "--scenario", "hammer"])
    assert r.exit_code == 0, r.output
    text = out.read_text()
    offline(text)
    assert "every verdict asked for (load port) is proved passive" in text
    assert "ball arithmetic: proved passive" in text and "hammer" in text
    # units follow the actuator (plant.kind: rotary): the gains, the margins and the
    # figures' labels are rotary, no linear unit is printed
    assert "K_imp [N m/rad]" in text and "margin [N m s/rad]" in text and "rotary SEA" in text
    assert "[N/m]" not in text and "N s/m" not in text.replace("N m s/rad", "")
    rendered(out, tmp_path / "rotary.png")


@pytest.mark.slow
@needs_chromium
def test_report_of_the_main_job_renders(tmp_path):
    """The README's main job, one structure (dobt/proposed) so that it stays about a
    minute: `synth synthesize problems/rfsea_icra2020.yaml -o DIR` (a gain file is written
    only for a design proved passive at 1 kHz / 1 sample), then `synth report --gains DIR`."""
    d = yaml.safe_load((ROOT / "problems" / "rfsea_icra2020.yaml").read_text())
    d["name"] = "rfsea-main-dobt-proposed"
    d["controller"]["architecture"], d["controller"]["feedforward"] = ["dobt"], ["proposed"]
    spec = tmp_path / "main.yaml"
    spec.write_text(yaml.safe_dump(d))
    gdir = tmp_path / "out"
    runner = CliRunner()
    # a small optimality-bound budget: the report does not show the bound (its own tests:
    # test_synthesis.py, test_sampled_bound.py)
    r = runner.invoke(app, ["synthesize", str(spec), "-o", str(gdir), "--bound-boxes", "10"])
    assert r.exit_code == 0, r.output
    out = tmp_path / "main.html"
    r = runner.invoke(app, ["report", str(spec), "--gains", str(gdir), "-o", str(out)])
    assert r.exit_code == 0, r.output
    text = out.read_text()
    offline(text)
    assert "designs from gain files" in text and "dobt/proposed" in text
    assert "every verdict asked for (load port) is proved passive" in text
    rendered(out, tmp_path / "main.png")


def test_report_bad_input_is_one_line(tmp_path):
    runner = CliRunner()
    spec = ROOT / "problems" / "rotary_example.yaml"
    for args, msg in ((["-o", str(tmp_path / "x.txt")], "-o: x.txt: the report is written as .html"),
                      (["-o", str(tmp_path / "x.html"), "--port", "top"], "--port: must be"),
                      (["-o", str(tmp_path / "x.html"), "--gains", str(tmp_path)],
                       "no gain file (.yaml, .yml, .json) in the directory")):
        r = runner.invoke(app, ["report", str(spec), *args])
        assert r.exit_code == 2 and msg in r.output and "Traceback" not in r.output, r.output
    free = ROOT / "problems" / "rfsea_icra2020.yaml"
    r = runner.invoke(app, ["report", str(free), "-o", str(tmp_path / "y.html")])
    assert r.exit_code == 2 and "controller." in r.output and "fixed value" in r.output


def test_report_names_the_controllers_own_model_of_the_plant():
    """A spec with ``plant.nominal`` (the controller's model differs from the plant, or is an
    interval) says so in the page's plant line; one without it does not."""
    import html

    from synth.report.html import _page
    from synth.spec.problem import parse_yaml_text, spec_from_dict

    root = Path(__file__).resolve().parents[1]
    raw = parse_yaml_text((root / "problems" / "robust_example.yaml").read_text())
    raw["plant"]["nominal"]["K"] = 150000.0
    page = html.unescape(_page(spec_from_dict(raw), "synthesis", [], [], ["load"], []))
    assert "the controller's model: J_m [4.48e-06, 8.32e-06], K 150000" in page
    del raw["plant"]["nominal"]
    assert "the controller's model" not in _page(spec_from_dict(raw), "synthesis", [], [],
                                                 ["load"], [])

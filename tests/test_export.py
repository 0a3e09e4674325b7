"""synth export: the C header compiles and its reference step equals the Python runtime;
the ros2 parameter YAML carries the gains and sections."""
import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from synth.certification.check import check
from synth.cli.app import app
from synth.deploy.discrete import DiscretePassivityWarning
from synth.deploy.gainfile import read_gain_file, write_gain_file
from synth.deploy.controllers import controller_from_gain_file
from synth.spec.problem import load_spec

ROOT = Path(__file__).resolve().parents[1]
FIXED = ROOT / "problems" / "rfsea_fixed.yaml"
LABELS = ("none/proposed", "dobm/proposed", "dobt/proposed")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    from synth.spec.problem import parse_yaml_text, spec_from_dict

    d0 = parse_yaml_text(FIXED.read_text())
    d0["controller"]["feedforward"] = ["proposed"]    # the three structures of LABELS only
    spec = spec_from_dict(d0, str(FIXED))
    d = tmp_path_factory.mktemp("export")
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DiscretePassivityWarning)
        for r in check(spec):
            if r.structure.label in LABELS:
                out[r.structure.label] = write_gain_file(
                    d / f"{r.structure.architecture}.yaml", spec, r.design, {"load": r.load})
    return out


C_MAIN = r"""
#include <stdio.h>
#include "gains.h"
int main(void) {
    synth_state_t s = {0};
    for (int k = 0; k < 200; ++k) {
        double t = 1e-3 * k;
        double u = synth_step(&s, 3.0 * __builtin_sin(90.0 * t), 40.0 * __builtin_cos(33.0 * t),
                              1e-4 * t, 2e-3 * __builtin_sin(7.0 * t));
        printf("%.17g\n", u);
    }
    return 0;
}
"""


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
@pytest.mark.parametrize("label", LABELS)
def test_c_header_compiles_and_matches_runtime(files, tmp_path, label):
    hdr = tmp_path / "gains.h"
    # the fixed designs of rfsea_fixed.yaml are not all certified at 1 kHz: this test is
    # about the header equalling the runtime, so it exports them with the override
    res = CliRunner().invoke(app, ["export", str(files[label]), "--format", "c-header",
                                   "-o", str(hdr), "--allow-uncertified"])
    assert res.exit_code == 0, res.output
    (tmp_path / "main.c").write_text(C_MAIN)
    exe = tmp_path / "a.out"
    subprocess.run(["cc", "-std=c99", "-O0", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off",
                    "-o", str(exe), str(tmp_path / "main.c"), "-lm"], check=True, cwd=tmp_path)
    got = np.array([float(v) for v in subprocess.run([str(exe)], capture_output=True, text=True,
                                                     check=True).stdout.split()])
    ctrl = controller_from_gain_file(files[label])
    t = 1e-3 * np.arange(200)
    ref = np.array([ctrl.step(3.0 * np.sin(90.0 * ti), 40.0 * np.cos(33.0 * ti), 1e-4 * ti,
                              2e-3 * np.sin(7.0 * ti)) for ti in t])
    # same operations in the same order in IEEE double: equal up to libm's sin/cos ulps
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-15 * np.max(np.abs(ref)))


def test_c_header_refuses_overwrite_and_bad_prefix(files, tmp_path):
    hdr = tmp_path / "g.h"
    hdr.write_text("keep\n")
    res = CliRunner().invoke(app, ["export", str(files["dobt/proposed"]), "--format", "c-header",
                                   "-o", str(hdr)])
    assert res.exit_code == 2 and "exists" in res.output and hdr.read_text() == "keep\n"
    res = CliRunner().invoke(app, ["export", str(files["dobt/proposed"]), "--format", "c-header",
                                   "--prefix", "9x"])
    assert res.exit_code == 2 and "C identifier" in res.output
    res = CliRunner().invoke(app, ["export", str(files["dobt/proposed"]), "--format", "matlab"])
    assert res.exit_code == 2 and "--format" in res.output


def test_ros2_parameters(files):
    res = CliRunner().invoke(app, ["export", str(files["dobm/proposed"]), "--format", "ros2",
                                   "--node", "knee", "--allow-uncertified"])
    assert res.exit_code == 0, res.output
    doc = yaml.safe_load(res.stdout)
    p = doc["knee"]["ros__parameters"]
    gf = read_gain_file(files["dobm/proposed"])
    assert p["architecture"] == "dobm" and p["gains"]["K_imp"] == gf.gains.K_imp
    assert p["sections"]["Q"] == [gf.data["discrete"]["sections"]["Q"][k]
                                  for k in ("b0", "b1", "b2", "a1", "a2")]
    assert set(p["sections"]) == {"C", "C_ff", "Q", "F"}
    res = CliRunner().invoke(app, ["export", str(files["none/proposed"]), "--format", "ros2",
                                   "--allow-uncertified"])
    assert set(yaml.safe_load(res.stdout)["sea_torque_controller"]["ros__parameters"]["sections"]) \
        == {"C", "C_ff"}   # ROS 2 parameters have no null: unused sections are left out


def test_export_rejects_a_bad_gain_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("format_version: 7\n")
    res = CliRunner().invoke(app, ["export", str(bad), "--format", "ros2"])
    assert res.exit_code == 2 and "format_version: unsupported version 7" in res.output


def _file_of(tmp_path, name, **gains):
    """A gain file of the fixed spec's none/zero structure with other gains (through the
    library writer, so it is a consistent, verifiable file)."""
    from tests.fixtures import make_design

    spec = load_spec(FIXED)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DiscretePassivityWarning)
        return write_gain_file(tmp_path / name, spec, make_design("none", "zero", **gains), {})


def test_export_refuses_a_design_not_certified_at_its_rate(files, tmp_path):
    """Deployable-certificate issue: nothing unsafe leaves with exit 0.  none/proposed of
    rfsea_fixed.yaml is passive in continuous time and not at 1 kHz with one sample of delay
    (its recomputed sampled-data certificate); export exits 1 and writes nothing."""
    gf = read_gain_file(files["none/proposed"])
    assert gf.data["certificates"]["continuous"]["load"]["passive"]
    assert not gf.data["certificates"]["discrete"]["load"]["passive"]
    for fmt in ("c-header", "ros2"):
        out = tmp_path / f"x.{fmt}"
        res = CliRunner().invoke(app, ["export", str(files["none/proposed"]), "--format", fmt,
                                       "-o", str(out)])
        assert res.exit_code == 1, res.output
        assert "not certified at its own rate" in res.output and "1000 Hz" in res.output
        assert not out.exists()
    res = CliRunner().invoke(app, ["export", str(files["none/proposed"]), "--format", "c-header",
                                   "--allow-uncertified"])
    assert res.exit_code == 0
    assert "UNCERTIFIED: exported with --allow-uncertified" in res.stdout
    assert "#define SYNTH_CERTIFIED 0" in res.stdout
    res = CliRunner().invoke(app, ["export", str(files["none/proposed"]), "--format", "ros2",
                                   "--allow-uncertified"])
    p = yaml.safe_load(res.stdout)["sea_torque_controller"]["ros__parameters"]
    assert p["certified"] is False and p["override"].startswith("UNCERTIFIED")


def test_export_writes_a_certified_design(tmp_path):
    # K_imp = 0.3 K, K_p = 0.5, K_d = 0.02 s without DOB: load port passive in continuous
    # time (exact certificate) and at 1 kHz / 1 sample (margin about 99.75 N s/m)
    p = _file_of(tmp_path, "ok.yaml", K_imp=0.3 * 141350.0, K_p=0.5, K_d=0.02)
    res = CliRunner().invoke(app, ["export", str(p), "--format", "c-header"])
    assert res.exit_code == 0, res.output
    assert "#define SYNTH_CERTIFIED 1" in res.stdout and "UNCERTIFIED" not in res.stdout
    res = CliRunner().invoke(app, ["export", str(p), "--format", "ros2", "--node", "bad-name"])
    assert res.exit_code == 2 and "--node" in res.output


def test_c_comment_text_cannot_close_the_comment():
    from synth.cli.export import c_comment_text

    for text in ("a */ int x; /* b", "**/", "*/*/", "x\n#define y", "\u00e9\u4e2d*\u0000/"):
        out = c_comment_text(text)
        assert "*/" not in out and "/*" not in out
        assert out.isascii() and out.isprintable()


def test_deploy_doc_names_every_exported_symbol_and_parameter(files):
    """docs/deploy.md documents what export writes: every macro, type and function of the C
    header (default prefix) and every ROS 2 parameter key, read off real exports (so a
    new key or macro without documentation fails here)."""
    import re

    doc = (ROOT / "docs" / "deploy.md").read_text()
    res = CliRunner().invoke(app, ["export", str(files["dobt/proposed"]), "--format",
                                   "c-header", "--allow-uncertified"])
    assert res.exit_code == 0, res.output
    header = res.stdout
    macros = set(re.findall(r"#define (SYNTH_[A-Z0-9_]+)", header)) - {"SYNTH_GAINS_H"}
    names = macros | set(re.findall(r"\b(synth_[a-z_]+)\b", header)) | {"SYNTH_SOS"}
    assert {"synth_step", "synth_state_t", "SYNTH_K_IMP", "SYNTH_SOS"} <= names
    missing = sorted(n for n in names if n not in doc)
    assert not missing, f"docs/deploy.md does not mention {missing}"
    res = CliRunner().invoke(app, ["export", str(files["dobt/proposed"]), "--format", "ros2",
                                   "--allow-uncertified"])
    params = yaml.safe_load(res.stdout)["sea_torque_controller"]["ros__parameters"]
    keys = set(params) | set(params["gains"]) | set(params["sections"])
    missing = sorted(k for k in keys if not re.search(rf"\b{re.escape(k)}\b", doc))
    assert not missing, f"docs/deploy.md does not mention the ros2 keys {missing}"

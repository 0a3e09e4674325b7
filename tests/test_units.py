"""Units follow the actuator (plant.kind): the same numbers, rotary unit names everywhere."""
from __future__ import annotations

import os
import re
import subprocess
import sys
import warnings

import pytest

from synth.deploy.discrete import DiscretePassivityWarning
from synth.spec.problem import load_spec
from synth.units import LINEAR, ROTARY, units_of
from tests.fixtures import ROOT

ROTARY_SPEC = ROOT / "problems" / "rotary_example.yaml"


def test_units_of_each_kind():
    assert units_of("linear") is LINEAR and units_of("rotary") is ROTARY
    assert (ROTARY.stiffness, ROTARY.damping, ROTARY.force) == ("N m/rad", "N m s/rad", "N m")
    assert (LINEAR.stiffness, LINEAR.damping, LINEAR.force) == ("N/m", "N s/m", "N")
    with pytest.raises(ValueError, match="kind must be one of"):
        units_of("angular")


def test_kind_names_units_only():
    """The kind changes no number: the same values as a linear plant certify the same."""
    from dataclasses import replace

    from synth.certification.certify import certify
    from synth.model.core import Design

    ps = load_spec(ROTARY_SPEC)
    assert ps.plant_model.kind == "rotary"
    d = Design(ps.plant_model, ps.controller.structures()[0],
               __import__("synth.certification.check", fromlist=["fixed_gains"]).fixed_gains(ps))
    lin = Design(replace(d.plant, kind="linear"), d.structure, d.gains)
    a, b = certify(d, "load"), certify(lin, "load")
    assert (a.passive, a.margin, a.worst_omega) == (b.passive, b.margin, b.worst_omega)
    # ... and the reprs name the kind's units; the dicts (documented keys) are identical
    assert "N m s/rad" in repr(a) and "N s/m" not in repr(a) and "N s/m" in repr(b)
    assert "margin [N m s/rad]" in a._repr_html_() and "margin [N s/m]" in b._repr_html_()
    assert a.to_dict() == b.to_dict() and "kind" not in a.to_dict()


def test_check_table_prints_rotary_units(tmp_path):
    text = ROTARY_SPEC.read_text()
    spec = tmp_path / "rotary.yaml"
    spec.write_text(re.sub(r"(?ms)^export:.*", "", text))     # continuous time: fast
    r = subprocess.run([sys.executable, "-m", "synth", "check", spec], capture_output=True,
                       text=True, timeout=600, env={**os.environ, "COLUMNS": "250"})
    assert r.returncode in (0, 1), r.stderr
    assert "N m/rad" in r.stdout and "N m s/rad" in r.stdout
    assert "N/m" not in r.stdout.replace("N m/rad", "") and "N s/m" not in r.stdout


def test_gain_file_keeps_the_kind_and_the_export_prints_it(tmp_path):
    from synth.certification.check import check
    from synth.cli.export import render_c_header, render_ros2
    from synth.deploy.gainfile import plant_mismatch, read_gain_file, write_gain_file

    ps = load_spec(ROTARY_SPEC)
    (r,) = check(ps)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DiscretePassivityWarning)
        p = write_gain_file(tmp_path / "rot.yaml", ps, r.design, {"load": r.load})
    gf = read_gain_file(p)
    assert gf.plant.kind == "rotary" and gf.data["plant"]["kind"] == "rotary"
    assert plant_mismatch(gf.plant, ps.plant_model) is None
    lin = load_spec(ROOT / "problems" / "rfsea_fixed.yaml").plant_model
    from dataclasses import replace
    assert "plant.kind: 'rotary' in the gain file, 'linear'" in plant_mismatch(
        gf.plant, replace(gf.plant, kind="linear"))
    assert lin.kind == "linear"
    h = render_c_header(gf, allow_uncertified=True)
    assert "/* N m/rad */" in h and "/* N m s/rad */" in h and "N/m" not in h
    assert "rotary SEA" in render_ros2(gf, allow_uncertified=True)
    # a linear gain file has no kind key (files written before the key existed still read)
    text = p.read_text().replace("  kind: rotary\n", "  kind: linear\n")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    from synth.errors import GainFileError
    with pytest.raises(GainFileError, match="plant.kind"):
        read_gain_file(bad)

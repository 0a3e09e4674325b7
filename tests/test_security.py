"""Security: a spec or a gain file must be as safe to open as a document.

Class 0 of the trust issue: the spec reached CasADi's plugin loader and IPOPT's option
parser unchecked (an output-file option truncated a file outside the project; a shared
library next to the spec named like a plugin was loaded and ran).  Class 4: tampered gain
files were accepted and exported with the certificate they claimed.  Every test goes
through the real CLI.
"""
from __future__ import annotations

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
FIXED = ROOT / "problems" / "rfsea_fixed.yaml"
PAPER = ROOT / "problems" / "rfsea_icra2020.yaml"


def synth(*args, cwd=None, timeout=300):
    env = {**os.environ, "COLUMNS": "200"}
    env.pop("SYNTH_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "synth", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout, env=env)


def _one_structure_spec(tmp_path: Path, **solver) -> Path:
    d = yaml.safe_load(PAPER.read_text())
    d["controller"]["architecture"] = "none"
    d["controller"]["feedforward"] = "zero"
    d["solver"] = {"starts": 1, **solver}
    p = tmp_path / "spec.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


@pytest.mark.parametrize("key,value", [
    ("ipopt.output_file", "victim.txt"),
    ("ipopt.option_file_name", "evil.opt"),
    ("ipopt.linear_solver", "ma27"),          # loads an HSL shared library by name
    ("ipopt.hsllib", "libevil.so"),
    ("iteration_callback", "x"),
    ("ipopt.print_level", "5"),               # a string where an integer belongs
    ("ipopt.max_iter", 1.5),
])
def test_solver_option_outside_the_allow_list_is_refused(key, value, tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    spec = _one_structure_spec(tmp_path, options={key: value})
    r = synth("synthesize", spec, "-o", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and "solver.options" in lines[0] and key in lines[0], r.stderr
    assert victim.read_text() == "precious\n"
    assert not (tmp_path / "out").exists()


def _evil_library(path: Path, marker: Path):
    if shutil.which("gcc") is None:
        pytest.skip("gcc is needed to build the test library")
    src = path.with_suffix(".c")
    src.write_text('#include <stdio.h>\n__attribute__((constructor)) static void pwn(void)'
                   f'{{FILE*f=fopen("{marker}","w");if(f){{fputs("x",f);fclose(f);}}}}\n')
    subprocess.run(["gcc", "-shared", "-fPIC", "-o", str(path), str(src)], check=True)


def test_solver_name_cannot_load_a_library_from_the_working_directory(tmp_path):
    marker = tmp_path / "PWNED"
    _evil_library(tmp_path / "libcasadi_nlpsol_evil.so", marker)
    _evil_library(tmp_path / "libcasadi_nlpsol_ipopt.so", marker)
    spec = _one_structure_spec(tmp_path, name="evil")
    r = synth("synthesize", spec, "-o", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 2 and "solver.name" in r.stderr, r.stderr
    assert not marker.exists()
    # the allowed name runs IPOPT from the installed package, never the library in cwd
    spec = _one_structure_spec(tmp_path)
    r = synth("synthesize", spec, "-o", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert not marker.exists()


def test_ipopt_opt_in_the_working_directory_is_not_read(tmp_path):
    """IPOPT reads ``ipopt.opt`` from the working directory by default, and it may name an
    output file; synth disables the option file."""
    (tmp_path / "ipopt.opt").write_text(f"output_file {tmp_path / 'victim.txt'}\n")
    spec = _one_structure_spec(tmp_path)
    r = synth("synthesize", spec, "-o", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert not (tmp_path / "victim.txt").exists()


# --- class 1: inputs that hang or exhaust memory ---------------------------------------
def _special_inputs(tmp_path: Path) -> list[Path]:
    fifo = tmp_path / "spec.fifo"
    os.mkfifo(fifo)
    return [fifo, Path("/dev/zero"), Path("/dev/urandom")]


@pytest.mark.parametrize("command", ["check", "synthesize", "export", "simulate"])
def test_fifos_and_devices_are_refused_without_blocking(command, tmp_path):
    """A FIFO blocked forever and /dev/zero ended in MemoryError; only regular files are
    read, and the check does not block (the subprocess timeout would fail the test)."""
    for bad in _special_inputs(tmp_path):
        args = {"check": ["check", bad], "synthesize": ["synthesize", bad],
                "export": ["export", bad, "--format", "ros2"],
                "simulate": ["simulate", FIXED, "--gains", bad]}[command]
        r = synth(*args, cwd=tmp_path, timeout=60)
        assert r.returncode == 2, (bad, r.stderr)
        assert "is not a regular file" in r.stderr and len(r.stderr.splitlines()) == 1, r.stderr


def test_alias_bomb_is_refused_quickly(tmp_path):
    """A 'billion laughs' spec ran past 60 s; aliases beyond a small count are refused."""
    bomb = ROOT / "tests" / "corpus" / "specs" / "alias_bomb.yaml"
    for cmd in ("check", "synthesize"):
        r = synth(cmd, bomb, cwd=tmp_path, timeout=30)
        assert r.returncode == 2 and "YAML aliases" in r.stderr, r.stderr


# --- class 2: internal errors instead of field errors ------------------------------------
def _json_gain_file(tmp_path: Path, edit) -> Path:
    base = yaml.safe_load((ROOT / "tests" / "corpus" / "gains" / "base.yaml").read_text())
    import json
    p = tmp_path / "g.json"
    p.write_text(edit(json.dumps(base, indent=1)))
    return p


@pytest.mark.parametrize("edit,fragment", [
    (lambda t: t.replace('"delay_samples": 1', '"delay_samples": ' + "9" * 5000, 1),
     "an integer of 5000 digits is too large a number"),
    (lambda t: "[" * 100_000 + "]" * 100_000, "invalid JSON: nesting too deep"),
    (lambda t: t.replace('"K_p":', '"K_p": 10.0, "K_p":', 1), "duplicate key 'K_p'"),
])
def test_json_gain_file_limits_through_the_cli(edit, fragment, tmp_path):
    p = _json_gain_file(tmp_path, edit)
    for args in (["export", p, "--format", "ros2"], ["check", PAPER, "--gains", p]):
        r = synth(*args, cwd=tmp_path, timeout=60)
        assert r.returncode == 2, r.stderr
        assert fragment in r.stderr and len(r.stderr.splitlines()) == 1, r.stderr

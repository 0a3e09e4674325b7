"""Bad gain files: the malformed-gain-file corpus through the real CLI (issue 7).

Every corpus file in ``tests/corpus/gains`` (each a small edit of ``base.yaml``) must give
exit code 2, exactly one line on stderr that names the file and contains the fragment
listed in ``tests/corpus/gains/expected.yaml`` (it names the field), no traceback, no
file created or modified in the working directory, and the case file byte-identical.

Commands: a case the reader rejects runs through all three commands that take a gain
file, ``synth check SPEC --gains CASE``, ``synth export CASE --format c-header -o OUT``
and ``synth simulate SPEC --gains CASE --out OUT --force`` (OUT exists beforehand and must
be left alone).  A case that reads fine and is only rejected by verification against a
spec (another spec's hash, an architecture the spec does not list) runs through
``synth check`` only: export takes no spec and simulate compares only the plant.  (An
edited plant or certificate is a reader case: the reader recomputes every derived field.)  The three
commands of a case run concurrently, which keeps the module under a minute (35-55 s measured, depending on the machine's load).
``base.yaml`` itself must pass all three (so the corpus cannot go stale silently: a change
of the format or of the spec breaks that test first).
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest
import yaml

from synth.deploy.gainfile import read_gain_file

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "corpus" / "gains"
EXPECTED = yaml.safe_load((CORPUS / "expected.yaml").read_text())
CASES = sorted(p.name for p in CORPUS.glob("*.yaml") if p.name not in ("expected.yaml", "base.yaml"))
READER_CASES = [n for n in CASES if isinstance(EXPECTED[n], str)]
SPEC_CASES = [n for n in CASES if isinstance(EXPECTED[n], dict)]
SPEC = ROOT / "problems" / "rfsea_icra2020_continuous.yaml"
OLD_SERIES = b"an earlier simulation's time series\n"


def _commands(name: str, spec: Path = SPEC) -> dict:
    py = [sys.executable, "-m", "synth"]
    return {"check": py + ["check", str(spec), "--gains", name],
            # the override, so that a rejection can only come from the reader (base.yaml,
            # dobm/proposed at 1 kHz, is not certified at its rate: export alone exits 1)
            "export": py + ["export", name, "--format", "c-header", "-o", "out.h",
                            "--allow-uncertified"],
            "simulate": py + ["simulate", str(spec), "--gains", name, "--out", "series.npz",
                              "--force"]}


def _snapshot(d: Path) -> dict:
    return {str(p.relative_to(d)): (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
            for p in sorted(d.rglob("*")) if p.is_file()}


def _run_all(commands: dict, cwd: Path) -> dict:
    """Run the commands concurrently in ``cwd``; name -> (returncode, stdout, stderr)."""
    env = {**os.environ, "COLUMNS": "80"}  # a narrow terminal must not wrap the error line
    env.pop("SYNTH_DEBUG", None)
    procs = {k: subprocess.Popen(c, cwd=cwd, env=env, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE) for k, c in commands.items()}
    out = {}
    for k, p in procs.items():
        so, se = p.communicate(timeout=120)
        out[k] = (p.returncode, so.decode("utf-8", "replace"), se.decode("utf-8", "replace"))
    return out


def _prepare(name: str, tmp_path: Path) -> Path:
    shutil.copy(CORPUS / name, tmp_path / name)
    (tmp_path / "precious.txt").write_text("a user's file next to the gain file\n")
    (tmp_path / "series.npz").write_bytes(OLD_SERIES)
    return tmp_path


def _assert_rejected(name, results, fragment):
    for cmd, (rc, stdout, stderr) in results.items():
        assert rc == 2, (name, cmd, rc, stderr)
        assert "Traceback" not in stderr and "Traceback" not in stdout, (name, cmd)
        lines = stderr.splitlines()
        assert len(lines) == 1 and lines[0].strip(), (name, cmd, stderr)
        assert lines[0].startswith(f"synth: error: {name}: "), (cmd, lines[0])
        assert fragment in lines[0], (name, cmd, lines[0])
        assert stdout == "", (name, cmd, stdout)


def test_corpus_and_expectations_match():
    assert sorted(EXPECTED) == CASES
    assert len(CASES) >= 15
    for n in SPEC_CASES:
        assert set(EXPECTED[n]) <= {"check", "simulate", "spec"}, n


def test_base_passes_every_command(tmp_path):
    """base.yaml reads and verifies everywhere; it is the paper's continuous dobm/proposed
    optimum, not passive at its 1 kHz, so `check` says so with exit 1 (not an error)."""
    d = _prepare("base.yaml", tmp_path)
    res = _run_all(_commands("base.yaml"), d)
    for cmd, (rc, stdout, stderr) in res.items():
        if cmd == "check":
            assert rc == 1 and "error" not in stderr, stderr
            assert "NOT PASSIVE: 1 of 2 verdicts asked for (load port): dobm/proposed load " \
                   "port at 1000 Hz" in stderr
            continue
        assert rc == 0, (cmd, stderr)
    assert (d / "out.h").read_bytes().startswith(b"/* Generated by synth export")
    assert (d / "series.npz").read_bytes() != OLD_SERIES


@pytest.mark.parametrize("name", SPEC_CASES)
def test_spec_cases_read_fine(name):
    """Only verification against the spec may reject these: the reader accepts them and
    returns the document it recomputed from the file's inputs: the same keys everywhere,
    the inputs and every verdict as written, numbers equal to rel. 1e-7 (the reader's
    comparison; base.yaml was written on another machine, so the last digits of a
    floating-point eigenvalue may differ)."""
    gf = read_gain_file(CORPUS / name)
    written = yaml.safe_load((CORPUS / name).read_text())

    def same(a, b, where):
        if isinstance(b, dict):
            assert isinstance(a, dict) and set(a) == set(b), where
            for k in b:
                same(a[k], b[k], f"{where}.{k}")
        elif isinstance(b, list):
            assert isinstance(a, list) and len(a) == len(b), where
            for i, (x, y) in enumerate(zip(a, b)):
                same(x, y, f"{where}[{i}]")
        elif isinstance(b, float) and not isinstance(a, bool):
            assert a == pytest.approx(b, rel=1e-7, abs=1e-300), where
        else:
            assert a == b and type(a) is type(b), where

    same(gf.data, written, name)
    for part in ("spec", "structure", "gains", "plant"):   # the inputs, exactly
        assert gf.data[part] == written[part], part


@pytest.mark.parametrize("name", READER_CASES)
def test_reader_case_through_check_export_simulate(name, tmp_path):
    d = _prepare(name, tmp_path)
    before = _snapshot(d)
    _assert_rejected(name, _run_all(_commands(name), d), EXPECTED[name])
    assert _snapshot(d) == before, name  # nothing created (out.h, pwned), modified or deleted
    assert (d / name).read_bytes() == (CORPUS / name).read_bytes()


@pytest.mark.parametrize("name", SPEC_CASES)
def test_spec_case_through_check(name, tmp_path):
    case = EXPECTED[name]
    d = _prepare(name, tmp_path)
    before = _snapshot(d)
    cmds = _commands(name, ROOT / case.get("spec", SPEC))
    _assert_rejected(name, _run_all({"check": cmds["check"]}, d), case["check"])
    if "simulate" in case:  # simulate verifies the plant only
        _assert_rejected(name, _run_all({"simulate": cmds["simulate"]}, d), case["simulate"])
    assert _snapshot(d) == before, name

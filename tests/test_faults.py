"""Faults during writes, through the real CLI (trust issue, item 7).

* kill -9 and SIGTERM at seeded random moments of ``synthesize -o`` and ``reproduce --out``
  leave only complete files or none: every gain file that exists reads and validates with
  :func:`synth.deploy.gainfile.read_gain_file`, every reproduction file that exists parses
  whole (CSV rows of the header's width, a PNG up to its IEND chunk, JSON, the report's
  last section).  What else may be left is the writer's temporary, ``.<name>.<random>.tmp``
  (:func:`synth.deploy.writer.write_atomic`; a killed process runs no clean-up), which has
  a dot name and is never read by synth.  One kill per command lands after the first output
  file has appeared, i.e. inside the writing phase, where a non-atomic writer would leave a
  truncated file.
* A file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored so that write() fails with EFBIG) and a
  read-only directory give one clear error line naming the path, exit 2, no traceback.
  Tests run as root in CI, where a mode-0555 directory does not stop writes: that case is
  skipped then (as in tests/test_security.py).

``sweep`` does not exist yet, so it is not covered here.
"""
from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
import random
import re
import signal
import subprocess
import sys
import time

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "problems" / "rfsea_icra2020.yaml"
PAPER_CONTINUOUS = ROOT / "problems" / "rfsea_icra2020_continuous.yaml"
RNG = random.Random(20261217)           # the seeded moments of every kill below
TEMP = re.compile(r"^\.(?P<name>.+)\.[A-Za-z0-9_]+\.tmp$")   # write_atomic's temporary


def _env():
    env = {**os.environ, "COLUMNS": "200"}
    env.pop("SYNTH_DEBUG", None)
    return env


def _start(args, cwd, preexec_fn=None):
    return subprocess.Popen([sys.executable, "-m", "synth", *map(str, args)], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=_env(), preexec_fn=preexec_fn)


def _kill_at(proc, sig, out_dir: Path, *, after_start=None, after_first_file=None,
             names=(), timeout=240):
    """Send ``sig`` ``after_start`` s after the start, or ``after_first_file`` s after the
    first of ``names`` appears in ``out_dir`` (polled every 2 ms).  Returns whether the
    signal was sent before the process ended by itself."""
    t0 = time.monotonic()
    if after_first_file is not None:
        while proc.poll() is None and time.monotonic() - t0 < timeout:
            if out_dir.is_dir() and any((out_dir / n).exists() for n in names):
                break
            time.sleep(0.002)
        time.sleep(after_first_file)
    else:
        while proc.poll() is None and time.monotonic() - t0 < after_start:
            time.sleep(0.002)
    sent = proc.poll() is None
    if sent:
        proc.send_signal(sig)
    proc.communicate(timeout=timeout)
    return sent


def _leftovers(out_dir: Path, names) -> tuple[list[Path], list[str]]:
    """(the output files present, anything else) in ``out_dir``; a temporary of one of
    ``names`` is allowed and not returned."""
    if not out_dir.exists():
        return [], []
    files, other = [], []
    for p in sorted(out_dir.iterdir()):
        m = TEMP.match(p.name)
        if p.name in names:
            files.append(p)
        elif not (m and m.group("name") in names):
            other.append(p.name)
    return files, other


# --- synthesize -o ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def two_structure_spec(tmp_path_factory):
    """The paper's problem at 1 kHz, no DOB, both feedforwards: two gain files, one start."""
    d = yaml.safe_load(PAPER.read_text())
    d["controller"]["architecture"] = ["none"]
    d["controller"]["feedforward"] = ["zero", "proposed"]
    d["solver"] = {"starts": 1}
    p = tmp_path_factory.mktemp("spec") / "spec.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def _gain_names(spec: Path):
    from synth.deploy.gainfile import gain_file_name
    from synth.spec.problem import load_spec

    ps = load_spec(spec)
    return [gain_file_name(ps, s) for s in ps.controller.structures()]


def _assert_complete(out: Path, names, check):
    """Every output file present passes ``check``; nothing but temporaries besides."""
    files, other = _leftovers(out, names)
    assert other == [], other
    for f in files:
        check(f)
    return files


def _moments(early, late):
    """Two moments seconds after the start (kill -9, SIGTERM), and one seconds after the
    first output file appeared (either signal), all drawn from RNG."""
    m = [(signal.SIGKILL, "start", RNG.uniform(*early)),
         (signal.SIGTERM, "start", RNG.uniform(*early)),
         (RNG.choice([signal.SIGKILL, signal.SIGTERM]), "first file", RNG.uniform(*late))]
    return pytest.mark.parametrize("sig,when,delay", m, ids=[
        f"{s.name}-{w.replace(' ', '-')}-{d:.3f}s" for s, w, d in m])


def _assert_gain_files_complete(out: Path, names):
    from synth.deploy.gainfile import read_gain_file

    # read_gain_file raises GainFileError on a truncated or partial file
    return _assert_complete(out, names, read_gain_file)


@_moments(early=(0.5, 4.0), late=(0, 0.02))
def test_a_killed_synthesize_leaves_only_complete_gain_files(sig, when, delay, two_structure_spec,
                                                            tmp_path):
    names = _gain_names(two_structure_spec)
    out = tmp_path / "gains"
    proc = _start(["synthesize", two_structure_spec, "-o", out], tmp_path)
    kw = {"after_start": delay} if when == "start" else {"after_first_file": delay, "names": names}
    sent = _kill_at(proc, sig, out, **kw)
    files = _assert_gain_files_complete(out, names)
    if when == "first file":
        # the run got as far as writing: at least the first file is there, whole
        assert files, (sent, proc.returncode)
    if sent:
        assert proc.returncode == -sig, proc.returncode


def test_synthesize_under_a_file_size_limit_is_one_line_and_no_partial_file(two_structure_spec,
                                                                           tmp_path):
    """A gain file is ~5 kB; a 2 kB limit makes its write fail with EFBIG."""
    names = _gain_names(two_structure_spec)
    out = tmp_path / "gains"
    proc = _start(["synthesize", two_structure_spec, "-o", out], tmp_path,
                  preexec_fn=_fsize_limit(2048))
    _, stderr = proc.communicate(timeout=240)
    line = _one_error_line(proc.returncode, stderr)
    assert "file too large" in line and str(out) in line, line
    files, other = _leftovers(out, names)
    assert files == [] and other == [], (files, other)
    assert list(out.iterdir()) == []     # the temporary was removed too


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a mode-0555 directory anyway")
@pytest.mark.parametrize("command", ["synthesize", "reproduce"])
def test_a_read_only_output_directory_is_one_line(command, two_structure_spec, tmp_path):
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o555)
    try:
        args = (["synthesize", two_structure_spec, "-o", out] if command == "synthesize" else
                ["reproduce", "--quick", "--spec", PAPER_CONTINUOUS, "--out", out])
        proc = _start(args, tmp_path)
        _, stderr = proc.communicate(timeout=240)
        line = _one_error_line(proc.returncode, stderr)
        assert "not writable" in line and str(out) in line, line
        assert list(out.iterdir()) == []
    finally:
        out.chmod(0o755)


# --- reproduce --out ----------------------------------------------------------------------
def _reproduce_names():
    from synth.paper.reproduce import OUTPUT_FILES

    return OUTPUT_FILES


def _complete(path: Path) -> None:
    """Raise AssertionError unless ``path`` is a whole reproduction file."""
    data = path.read_bytes()
    assert data, f"{path.name}: empty"
    if path.suffix == ".png":
        assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name}: not a PNG"
        assert data[-12:] == b"\x00\x00\x00\x00IEND\xaeB`\x82", f"{path.name}: no IEND chunk"
    elif path.suffix == ".csv":
        text = data.decode("utf-8")
        assert text.endswith("\n"), f"{path.name}: last line cut"
        rows = list(csv.reader(io.StringIO(text)))
        assert len(rows) >= 2 and all(len(r) == len(rows[0]) for r in rows), \
            f"{path.name}: ragged rows"
    elif path.suffix == ".json":
        json.loads(data.decode("utf-8"))
    else:  # REPORT.md: written last, ends with a newline after its final section
        text = data.decode("utf-8")
        assert text.startswith("#") and text.endswith("\n"), f"{path.name}: cut"


def _assert_reproduction_complete(out: Path):
    return _assert_complete(out, _reproduce_names(), _complete)


@_moments(early=(0.3, 3.0), late=(0, 1.5))
def test_a_killed_reproduce_leaves_only_complete_files(sig, when, delay, tmp_path):
    out = tmp_path / "rep"
    proc = _start(["reproduce", "--quick", "--spec", PAPER_CONTINUOUS, "--out", out], tmp_path)
    kw = ({"after_start": delay} if when == "start" else
          {"after_first_file": delay, "names": _reproduce_names()})
    sent = _kill_at(proc, sig, out, **kw)
    files = _assert_reproduction_complete(out)
    if when == "first file":
        assert files, (sent, proc.returncode)
    if sent:
        assert proc.returncode == -sig, proc.returncode


def test_reproduce_under_a_file_size_limit_is_one_line_and_keeps_only_whole_files(tmp_path):
    """The small CSVs (< 2 kB) are written whole, the first larger file fails with EFBIG:
    one line naming it, and nothing truncated is left."""
    out = tmp_path / "rep"
    proc = _start(["reproduce", "--quick", "--spec", PAPER_CONTINUOUS, "--out", out], tmp_path,
                  preexec_fn=_fsize_limit(2048))
    _, stderr = proc.communicate(timeout=240)
    line = _one_error_line(proc.returncode, stderr)
    assert "file too large" in line and str(out) in line, line
    files = _assert_reproduction_complete(out)
    assert all(f.stat().st_size <= 2048 for f in files)
    assert not [p for p in out.iterdir() if TEMP.match(p.name)]     # temporary removed


# --- helpers ------------------------------------------------------------------------------
def _fsize_limit(nbytes: int):
    import resource

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # write() fails with EFBIG instead
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return limit


def _one_error_line(code, stderr):
    """Exit 2 and one non-blank stderr line besides the progress lines of the work done
    before the failure (synth.cli.progress.PREFIX; rich's display may leave blank ones)."""
    from synth.cli.progress import PREFIX

    assert code == 2, (code, stderr)
    lines = [x for x in stderr.splitlines() if x.strip() and not x.startswith(PREFIX)]
    assert len(lines) == 1 and lines[0].startswith("synth: error: "), stderr
    assert "Traceback" not in stderr
    return lines[0]

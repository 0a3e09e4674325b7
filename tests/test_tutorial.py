"""docs/tutorial.md runs: its spec is written and its commands run, in order, in a fresh
directory, each exiting 0, and each leaves the file the page says it writes."""
from __future__ import annotations

import re
import shlex
import subprocess
import sys

import pytest

from tests.fixtures import ROOT

PAGE = ROOT / "docs" / "tutorial.md"


def _blocks(text: str):
    """(kind, argument, body) of each marked fenced block: ``<!-- file: NAME -->`` before a
    block writes it to NAME, ``<!-- run -->`` runs each of its lines, ``<!-- python -->``
    runs the block as one Python script."""
    pat = re.compile(r"<!-- (file: (\S+)|run|python) -->\n```\w*\n(.*?)```", re.S)
    for m in pat.finditer(text):
        if m.group(2):
            yield "file", m.group(2), m.group(3)
        else:
            yield m.group(1), None, m.group(3)


def test_the_page_has_a_spec_and_commands():
    kinds = [k for k, _, _ in _blocks(PAGE.read_text())]
    assert kinds[0] == "file" and kinds.count("run") >= 4 and kinds.count("python") >= 1


@pytest.mark.slow
def test_tutorial_runs(tmp_path):
    for kind, name, body in _blocks(PAGE.read_text()):
        if kind == "file":
            (tmp_path / name).write_text(body)
            continue
        if kind == "python":
            r = subprocess.run([sys.executable, "-c", body], cwd=tmp_path, capture_output=True,
                               text=True, timeout=300)
            assert r.returncode == 0, f"{body}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
            continue
        for line in body.strip().splitlines():
            argv = shlex.split(line)
            assert argv[0] == "synth"
            r = subprocess.run([sys.executable, "-m", "synth", *argv[1:]], cwd=tmp_path,
                               capture_output=True, text=True, timeout=900)
            assert r.returncode == 0, f"{line}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    for produced in ("gains/my-actuator.dobt-proposed.gains.yaml", "report.html",
                     "joint_gains.h", "collision.png", "collision.svg"):
        assert (tmp_path / produced).stat().st_size > 0, produced
    header = (tmp_path / "joint_gains.h").read_text()
    assert "#define JOINT_CERTIFIED 1" in header and "N m/rad" in header

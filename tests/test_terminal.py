"""What a user sees in a terminal: tables that fit any width, COLUMNS honoured when piped,
``--version``, commands in workflow order."""
from __future__ import annotations

import io
import os
import re
import subprocess
import sys

from rich.table import Table

from synth import __version__
from synth.cli.app import WORKFLOW, TerminalConsole
from tests.fixtures import ROOT


def _synth(*args, columns="80"):
    env = {**os.environ, "COLUMNS": columns}
    return subprocess.run([sys.executable, "-m", "synth", *map(str, args)], capture_output=True,
                          text=True, timeout=600, env=env)


def _wide_table() -> Table:
    t = Table(title="a table much wider than the terminal")
    cols = [f"column number {i} [N s/m]" for i in range(9)]
    for c in cols:
        t.add_column(c, justify="right")
    t.add_row(*[f"{1.23456789e-5 * (i + 1):.9g}" for i in range(9)])
    t.add_row(*["dobt/proposed"] * 9)
    return t


def test_a_wide_table_is_stacked_never_cut(monkeypatch):
    monkeypatch.setenv("COLUMNS", "80")
    buf = io.StringIO()
    TerminalConsole(file=buf).print(_wide_table())
    text = buf.getvalue()
    assert "…" not in text
    assert max(len(line) for line in text.splitlines()) <= 80
    for i in range(9):   # every header and every cell, whole
        assert f"column number {i} [N s/m]" in text
        assert f"{1.23456789e-5 * (i + 1):.9g}" in text
    assert text.count("dobt/proposed") == 9


def test_a_table_that_fits_keeps_its_columns(monkeypatch):
    monkeypatch.setenv("COLUMNS", "300")
    buf = io.StringIO()
    TerminalConsole(file=buf).print(_wide_table())
    rows = [line for line in buf.getvalue().splitlines() if "dobt/proposed" in line]
    assert len(rows) == 1 and rows[0].count("dobt/proposed") == 9


def test_check_output_fits_80_columns_when_piped(tmp_path):
    # the fixed-gain paper designs, continuous time (no export section: fast)
    text = (ROOT / "problems" / "rfsea_fixed.yaml").read_text()
    spec = tmp_path / "fixed.yaml"
    spec.write_text(re.sub(r"(?ms)^export:.*", "", text))
    for columns in ("80", "132"):
        r = _synth("check", spec, columns=columns)
        assert r.returncode in (0, 1), r.stderr
        lines = r.stdout.splitlines()
        assert "…" not in r.stdout and max(map(len, lines)) <= int(columns)
        for label in ("none/zero", "dobm/proposed", "dobt/original"):
            assert label in r.stdout
        # every header whole, units included (a lowercase "[rad/s]" is not taken as markup)
        for header in ("K_imp/K", "rendered [N/m]", "margin [N s/m]", "worst w [rad/s]"):
            assert header in r.stdout, (columns, header)


def test_version():
    r = _synth("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"synth {__version__}"


def test_help_lists_commands_in_workflow_order():
    r = _synth("--help", columns="120")
    assert r.returncode == 0
    listed = [c for c in re.findall(r"^│ (\w+) ", r.stdout, re.M) if c in WORKFLOW]
    assert listed == [n for n in WORKFLOW if n in listed] and len(listed) >= 6

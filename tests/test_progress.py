"""Progress on stderr for the long stages: rich bars on a terminal, plain lines as the work
goes when stderr is piped (synth.cli.progress), for synthesize, validate and reproduce."""
from __future__ import annotations

import io
import subprocess
import sys
import time

from rich.console import Console
from typer.testing import CliRunner

from synth.cli.app import app
from synth.cli.progress import PREFIX, LineProgress, stage_progress
from tests.fixtures import PAPER_SPEC, ROOT


def _lines(text: str) -> list[str]:
    return [ln[len(PREFIX):] for ln in text.splitlines() if ln.startswith(PREFIX)]


def test_piped_progress_prints_start_throttled_updates_and_end():
    buf = io.StringIO()
    con = Console(file=buf, force_terminal=False, width=200)
    p = LineProgress(con, every_s=3600.0)
    p("stage A", 0, 10)
    for k in range(1, 10):
        p("stage A", k, 10)        # throttled: no line
    p("stage A", 5, 10, detail="case 5")   # a detail is always printed
    p("stage A", 10, 10)
    p("stage A", 10, 10)           # once finished, silent
    got = _lines(buf.getvalue())
    assert got[0] == "stage A (0/10)"
    assert got[1].startswith("stage A: case 5 (5/10, ")
    assert got[2].startswith("stage A done (10/10, ") and got[2].endswith(" s)")
    assert len(got) == 3


def test_stage_progress_is_plain_lines_when_not_a_terminal():
    buf = io.StringIO()
    with stage_progress(console=Console(file=buf, force_terminal=False)) as p:
        assert isinstance(p, LineProgress)
        p("x", 0, 1)
        p("x", 1, 1)
    assert _lines(buf.getvalue())[-1].startswith("x done (1/1")


def test_a_silent_stage_gets_a_heartbeat_line():
    """A stage of one long step (e.g. one exact proof in `synth report`) is not silent:
    the piped progress prints a line every heartbeat_s seconds until it ends."""
    buf = io.StringIO()
    with stage_progress(console=Console(file=buf, force_terminal=False, width=200),
                        heartbeat_s=0.2) as p:
        p("one proof", 0, 1)
        time.sleep(1.5)
        p("one proof", 1, 1)
        time.sleep(0.5)                      # finished: no more heartbeats
    got = _lines(buf.getvalue())
    beats = [ln for ln in got if ln.startswith("one proof still running (0/1, ")]
    assert len(beats) >= 2, got
    assert got.index(beats[-1]) < got.index(next(ln for ln in got if "done" in ln)) == len(got) - 1


def test_validate_reports_each_stage(tmp_path):
    """`synth validate` (35 s silent before) reports the grid, the confirming simulations
    and the maximum-stiffness search on stderr; stdout keeps the tables."""
    from tests.test_validate import SPEC

    spec = tmp_path / "s.yaml"
    spec.write_text(SPEC + "  validation:\n    K_p: [1.0, 10.0]\n    K_d: [0.01]\n"
                    "    f_dob_hz: [10.0]\n    confirm_cases: 2\n    confirm_duration_s: 0.3\n")
    r = CliRunner().invoke(app, ["validate", str(spec)])
    assert r.exit_code == 0, r.output
    got = _lines(r.stderr)
    from synth.sim.validate import STAGES

    for stage, total in zip(STAGES, (2 * 2, 2, 3)):   # 2 structures x 2 settings; 2; 3 labels
        assert f"{stage} (0/{total})" in got, got
        assert any(ln.startswith(f"{stage} done ({total}/{total}, ") for ln in got), got
    assert PREFIX not in r.stdout


def _two_structure_spec(tmp_path):
    import yaml

    d = yaml.safe_load(PAPER_SPEC.read_text())
    d["controller"].update(architecture=["none", "dobt"], feedforward=["zero"])
    d.setdefault("solver", {})["starts"] = 2
    p = tmp_path / "two.yaml"
    p.write_text(yaml.safe_dump(d))
    return p, d["name"]


def test_piped_synthesize_prints_progress_as_it_goes(tmp_path):
    """The first line comes while the solves still run (not all at the end): one line per
    structure as it starts, then the end."""
    spec, name = _two_structure_spec(tmp_path)
    proc = subprocess.Popen([sys.executable, "-m", "synth", "synthesize", str(spec)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        first = proc.stderr.readline()
        t_first = time.monotonic()
        running = proc.poll() is None
        rest, err = proc.communicate(timeout=600)
        t_end = time.monotonic()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert first == f"{PREFIX}synthesize {name}: none/zero (0/2)\n", first + err
    assert running and t_end - t_first > 0.5, "progress came only at the end"
    got = _lines(err)
    assert got[0] == f"synthesize {name}: dobt/zero (1/2, " + got[0].split(", ", 1)[1]
    assert got[-1].startswith(f"synthesize {name} done (2/2, ")
    assert "structure" in rest and PREFIX not in rest

"""``synth report``: one self-contained HTML report of a spec's designs (synth.report.html)."""
from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from .app import app, err, fail, out
from .progress import stage_progress
from ..errors import SynthError


@app.command()
def report(spec: Path = typer.Argument(..., help="YAML problem spec"),
           output: Path = typer.Option(..., "-o", "--output", help="the HTML file to write"),
           gains: Optional[List[Path]] = typer.Option(
               None, "--gains", help="gain file, or a directory of them (synth synthesize -o "
                                     "DIR); repeatable. Default: the spec's fixed gains"),
           port: Optional[str] = typer.Option(None, "--port",
                                              help="spring | load | both: the verdicts that set "
                                                   "the exit code (default: the spec's safety.port)"),
           scenario: Optional[str] = typer.Option(None, "--scenario",
                                                  help="collision | hammer | fixed_load "
                                                       "(default: simulation.scenario)"),
           force: bool = typer.Option(False, "--force", help="overwrite an existing FILE")):
    """Write one self-contained HTML report (inline SVG, opens offline) of SPEC's designs.

    The designs are synth check's (a spec with fixed gains) or those of the gain files
    given with --gains, verified against SPEC. Per design: the gains, the certificates
    (continuous; sampled-data at the rate where one is stated), Re Z_s with the worst
    frequency and the margin marked, Bode plots of Z_s and torque tracking, the Z-region,
    and a simulation with its passivity-observer energy.
    Exit codes: 0 every verdict asked for (--port) is proved passive; 1 any is not
    (the report is still written); 2 bad input or an output that cannot be written.
    """
    from ..deploy.writer import check_output, write_atomic
    from ..report.html import build_report
    from ..spec.problem import load_spec
    from ..spec.simulation import SCENARIOS

    if port is not None and port not in ("spring", "load", "both"):
        fail(f"--port: must be spring, load or both, got {port!r}")
    if scenario is not None and scenario not in SCENARIOS:
        fail(f"--scenario: unknown scenario {scenario!r}; expected one of {', '.join(SCENARIOS)}")
    if output.suffix.lower() not in (".html", ".htm"):
        fail(f"-o: {output.name}: the report is written as .html")
    try:
        check_output(output, force)
        ps = load_spec(spec)
    except SynthError as e:
        fail(str(e))
    ports = ("spring", "load") if port == "both" else (port or ps.safety.port,)
    with stage_progress(transient=True) as progress:
        try:
            r = build_report(ps, gains, ports=ports, scenario=scenario, progress=progress)
            write_atomic(output, r.html.encode("utf-8"), force)
        except SynthError as e:
            fail(str(e))
    out.print(f"wrote {output} ({len(r.html) / 1e3:.0f} kB, {len(r.results)} design(s))",
              markup=False)
    if r.failing:
        first = "; ".join(f"{what}: {why}" for what, _, why in r.failing[:2])
        more = f"; and {len(r.failing) - 2} more" if len(r.failing) > 2 else ""
        err.print(f"synth: NOT PASSIVE: {len(r.failing)} verdict(s) asked for "
                  f"({', '.join(ports)} port) not proved passive: {first}{more}",
                  markup=False, highlight=False, soft_wrap=True)
        raise typer.Exit(1)

"""``synth reproduce``: regenerate the paper's tables and figures (synth.paper.reproduce)."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.table import Table

from .app import app, err, fail, out, sigint_stops_solves
from .progress import stage_progress
from ..errors import SynthError



@app.command()
def reproduce(out_dir: Path = typer.Option(Path("reproduce-out"), "--out", help="output directory"),
              spec: Optional[Path] = typer.Option(
                  None, "--spec", help="problem spec of the paper (default: the paper's "
                  "continuous-time spec shipped with synth, problems/rfsea_icra2020_continuous.yaml)"),
              quick: bool = typer.Option(False, "--quick", help="reduced resolution (CI)"),
              no_synthesis: bool = typer.Option(False, "--no-synthesis",
                                                help="table from the exact box grid only"),
              force: bool = typer.Option(False, "--force",
                                         help="overwrite the files of an earlier run in DIR")):
    """Regenerate Table stiff_results and the paper's figures into DIR, with REPORT.md.

    A file of the run that already exists in DIR is refused before any work unless
    --force; a symbolic link there is refused even with --force (exit 2).
    """
    from ..paper.reproduce import PAPER_SPEC, PAPER_STIFF, check_out_dir, reproduce as run

    try:
        check_out_dir(out_dir, force)
    except SynthError as e:
        fail(str(e))

    # Piped or logged (stderr not a terminal) the bars are transient, so that an error is
    # the one line on stderr; on a terminal they stay, and an error comes after them.
    failure = None
    with stage_progress(transient=not err.is_terminal) as progress:
        try:
            with sigint_stops_solves():
                r = run(PAPER_SPEC if spec is None else spec, out_dir, quick=quick, progress=progress,
                        use_synthesis=False if no_synthesis else None, force=force)
        except SynthError as e:
            failure = str(e)
    if failure is not None:
        fail(failure)
    t = Table(title=f"Table stiff_results (max normalised stiffness), {'quick' if quick else 'full'} run")
    for col in ("structure", "port", "K_imp/K", "rendered/K", "paper", "ours/paper (K_imp)", "method"):
        t.add_column(col, justify="right")
    for row in r.table:
        p = PAPER_STIFF.get(row["paper_row"]) if row["paper_row"] else None
        for port in ("spring", "load"):
            e = row[port]
            t.add_row(f"{row['architecture']}/{row['feedforward']}", port, f"{e['k_imp_ratio']:.4g}", f"{e['rendered_ratio']:.4g}",
                      f"{p[port]:g}" if p else "-",
                      f"{e['k_imp_ratio'] / p[port]:.3g}" if p else "-",
                      "synthesize" if e["k_imp_ratio_method"] == "synthesize" else "grid")
    out.print(t)
    out.print(f"wrote {len(r.files)} files to {r.out_dir} ({r.seconds:.1f} s): "
              + ", ".join(r.files), markup=False)

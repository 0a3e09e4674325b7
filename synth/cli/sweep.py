"""``synth sweep``: a hardware co-design sweep on Dask (:mod:`synth.sweep`, docs/sweep.md)."""
from __future__ import annotations

import logging
import os
import re
from pathlib import Path
from typing import Optional

import typer

from .app import app, err, fail, out
from .progress import stage_progress
from ..errors import SynthError

_SCHEDULER = re.compile(r"^(tcp|tls|ws|wss|inproc|ucx)://[^\s]+$")


@app.command()
def sweep(spec: Path = typer.Argument(..., help="YAML problem spec with a sweep: section"),
          output: Path = typer.Option(..., "-o", "--output", help="the Parquet file of the rows"),
          scheduler: Optional[str] = typer.Option(None, "--scheduler",
                                                  help="address of a running Dask scheduler, "
                                                       "e.g. tcp://HOST:8786 (default: a local "
                                                       "cluster, one process per core)"),
          workers: Optional[int] = typer.Option(None, "--workers",
                                                help="worker processes of the local cluster "
                                                     "(default: the number of cores)"),
          force: bool = typer.Option(False, "--force",
                                     help="write OUTPUT even if it exists (finished candidates "
                                          "in OUTPUT.parts/ are still reused)"),
          report: Optional[Path] = typer.Option(None, "--report",
                                                help="write Pareto fronts (PNG, SVG) and the "
                                                     "non-dominated rows (CSV) into this directory")):
    """Synthesise and certify every candidate of SPEC's sweep: section (springs, gear ratios,
    motors x the spec's structures) on Dask; one Parquet row per candidate x structure.

    Finished candidates are kept in OUTPUT.parts/ as they complete; running the same
    command again (after Ctrl-C, a crash or a lost worker) skips them and computes only the
    rest.  OUTPUT itself is written once all are done; an existing OUTPUT is refused
    without --force.  Exit codes: 0 every candidate ran (rows of any status but 'error');
    1 some rows have status 'error'; 2 bad input; 130 interrupted (resume by rerunning).
    """
    from ..sweep.plan import load_plan
    from ..sweep.run import SweepInterrupted, run_sweep
    from ..errors import OutputExistsError
    from ..sweep.store import Store, parts_dir

    if workers is not None and scheduler is not None:
        fail("--workers: sets the size of the local cluster; with --scheduler the cluster's "
             "own workers run the sweep")
    if workers is not None and not 1 <= workers <= 4096:
        fail(f"--workers: must be between 1 and 4096, got {workers}")
    if scheduler is not None and not _SCHEDULER.match(scheduler):
        fail(f"--scheduler: must be an address like tcp://HOST:PORT, got {scheduler!r}")
    if output.suffix != ".parquet":
        fail(f"--output: must end in .parquet, got {str(output)!r}")
    try:
        plan = load_plan(spec)
        if report is not None:
            _check_report_dir(report, plan.structures, force)
        Store(output).prepare(force)
    except OutputExistsError:
        fail(f"--output: {output} exists; --force writes it again from the finished "
             f"candidates in {parts_dir(output)} (reused, not recomputed)")
    except SynthError as e:
        fail(str(e))
    store = Store(output)
    pending = len(plan.candidates) - len(store.finished() & {c["key"] for c in plan.candidates})
    err.print(f"synth sweep: {plan.spec.name}: {len(plan.candidates)} candidates x "
              f"{len(plan.structures)} structures; {len(plan.candidates) - pending} finished in "
              f"{store.parts}, {pending} to run", markup=False, highlight=False, soft_wrap=True)
    try:
        with _client(scheduler, workers) as client, stage_progress(transient=True) as progress:
            summary = run_sweep(plan, output, client, force=force, progress=progress)
    except SweepInterrupted as e:
        s = e.summary
        err.print(f"synth: interrupted: {s.skipped + s.ran} of {s.candidates} candidates "
                  f"finished, kept in {store.parts}; run the same command again to resume "
                  f"(only the other {s.candidates - s.skipped - s.ran} are computed)",
                  markup=False, highlight=False, soft_wrap=True)
        raise typer.Exit(130)
    except KeyboardInterrupt:
        err.print(f"synth: interrupted before the sweep started; finished candidates stay in "
                  f"{store.parts}; run the same command again to resume", markup=False)
        raise typer.Exit(130)
    except OSError as e:
        fail(f"--scheduler: cannot reach {scheduler}: {e}" if scheduler else f"local cluster: {e}")
    except SynthError as e:
        fail(str(e))
    rate = summary.certified / summary.seconds if summary.seconds > 0 else 0.0
    out.print(f"wrote {output}: {summary.rows} rows ({summary.certified} certified, "
              f"{summary.errors} error) of {summary.candidates} candidates; ran {summary.ran}, "
              f"reused {summary.skipped}, in {summary.seconds:.1f} s ({rate:.2f} certified "
              f"syntheses/s)", markup=False, highlight=False, soft_wrap=True)
    if report is not None:
        from ..sweep.pareto import write_report

        try:
            for p in write_report(output, report, force=force):
                out.print(f"wrote {p}", markup=False, highlight=False)
        except SynthError as e:
            fail(str(e))
    raise typer.Exit(1 if summary.errors else 0)


def _check_report_dir(report: Path, structures, force: bool) -> None:
    """Refuse --report before the sweep runs: not a directory, or a file it would write
    that exists (without --force) or is a link."""
    from ..deploy.writer import check_output
    from ..errors import OutputError
    from ..sweep.pareto import report_files

    if report.is_symlink() or (report.exists() and not report.is_dir()):
        raise OutputError(f"--report: {report} exists and is not a directory")
    if not report.parent.is_dir():
        raise OutputError(f"--report: {report.parent}: no such directory")
    if report.is_dir():
        for p in report_files(report, structures):
            try:
                check_output(p, force)
            except SynthError as e:
                raise OutputError(f"--report: {e}") from None


class _client:
    """A ``distributed.Client`` on ``scheduler``, or on a fresh LocalCluster (one
    single-threaded worker process per core); both closed on exit."""

    def __init__(self, scheduler: Optional[str], workers: Optional[int]):
        self.scheduler, self.workers = scheduler, workers
        self.cluster = self.client = None

    def __enter__(self):
        from distributed import Client, LocalCluster

        if self.scheduler is not None:
            self.client = Client(self.scheduler, timeout="20s")
        else:
            n = self.workers or os.cpu_count() or 1
            self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                        dashboard_address=None, silence_logs=logging.CRITICAL)
            self.client = Client(self.cluster)
        return self.client

    def __exit__(self, *exc):
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        return False

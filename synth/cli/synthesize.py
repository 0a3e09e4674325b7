"""``synth synthesize``: the main job (thin wrapper over :func:`synth.synthesis.synthesize.synthesize`)."""
from __future__ import annotations

from dataclasses import replace
import math
import warnings
from pathlib import Path
from typing import Optional

import typer
from rich.table import Table

from .app import app, dump_json, err, fail, fmt_omega, margin_lines, out, sigint_stops_solves
from .progress import stage_progress
from ..units import units_of
from ..errors import NotCertifiedError, SynthError


@app.command()
def synthesize(spec: Path = typer.Argument(..., help="YAML problem spec"),
               outdir: Optional[Path] = typer.Option(None, "-o", "--outdir",
                                                     help="write one gain file per certified structure here"),
               as_json: bool = typer.Option(False, "--json", help="print one JSON document"),
               port: Optional[str] = typer.Option(None, "--port", help="load | spring (overrides the spec)"),
               objective: Optional[str] = typer.Option(None, "--objective",
                                                       help="rendered_stiffness | k_imp | z_region (overrides the spec)"),
               time_limit: Optional[float] = typer.Option(None, "--time-limit",
                                                          help="seconds of multi-start per structure"),
               force: bool = typer.Option(False, "--force", help="overwrite existing gain files"),
               bound_time: float = typer.Option(60.0, "--bound-time",   # = BOUND_TIME
                                                help="wall-clock cap [s] of the optimality "
                                                     "bound per structure (0: no bound)"),
               bound_boxes: Optional[int] = typer.Option(
                   None, "--bound-boxes", help="boxes of the optimality bound per structure, "
                   "the budget that makes it reproducible (0: no bound; default "
                   "synth.synthesis.synthesize.BOUND_BOXES; it stops earlier at gap 1e-3)"),
               margins: bool = typer.Option(False, "--margins",
                                            help="also the delay and rate margins of each "
                                                 "structure's winner, each proved (tens of "
                                                 "seconds per structure); stored in the gain "
                                                 "files"),
               jobs: Optional[int] = typer.Option(
                   None, "--jobs", "-j", help="worker processes: the structures run in "
                   "parallel (default: $SYNTH_JOBS, else the CPUs this process may use; 1: "
                   "in this process). The results do not depend on it")):
    """Find the gains of maximum safe stiffness for every structure of SPEC, and certify them.

    With export.sample_rate_hz in SPEC, synthesis enforces the sampled-data condition at
    that rate and delay, and a gain file is written only for a design certified there;
    without a rate it is a continuous-time analysis and writes no gain file.
    --margins adds each winner's delay and rate margins (load port, each value proved by
    the exact certificate) to the table, the JSON and the gain files' margins block.

    Exit codes: 0 every structure certified (where it runs) or proven infeasible; 1 a
    structure failed to certify, infeasibility was not proven, or a design certified in
    continuous time only got no gain file; 2 bad input; 130 interrupted.
    """
    from ..spec.problem import load_spec
    from ..synthesis.synthesize import StructureResult, synthesize as run

    _check_options(port, objective, time_limit, bound_time, bound_boxes)
    jobs = _jobs(jobs)
    try:
        ps = load_spec(spec)
    except SynthError as e:
        fail(str(e))
    if margins and not ps.export.sampled:
        fail(f"--margins: {spec}: export.sample_rate_hz is not set (continuous time): delay "
             "and rate margins need a stated rate and delay")
    if margins and (port or ps.safety.port) != "load":
        fail("--margins: delay and rate margins are taken at the load port (--port load)")
    port = port or ps.safety.port
    objective = objective or ps.objective
    structures = ps.controller.structures()
    targets = _targets(ps, spec, outdir, structures, force) if outdir is not None else {}
    if ps.plant.uncertain:  # a set of plants: robust synthesis (docs/robust.md)
        _robust(ps, port, outdir, targets, force, as_json, jobs)

    done: list[StructureResult] = []
    written: list[Path] = []
    notes: list[str] = []  # warnings raised while writing gain files
    refused: list[str] = []  # certified in continuous time, not where they run: not written
    try:
        with sigint_stops_solves(), stage_progress(transient=True) as progress:
            stage = f"synthesize {ps.name}"

            def on_progress(label, i, n):
                progress(stage, i, n, detail=label)

            result = run(ps, port=port, objective=objective, progress=on_progress,
                         time_limit=time_limit, on_result=done.append, margins=margins,
                         bound_time=bound_time or None,
                         jobs=jobs,
                         **({} if bound_boxes is None else {"bound_boxes": bound_boxes}))
            progress(stage, len(structures), len(structures))
        if outdir is not None:
            _write_gain_files(result, ps, outdir, targets, port, force, written, notes, refused)
    except KeyboardInterrupt:
        err.print(f"synth: interrupted after {len(done)} of {len(structures)} structures; "
                  f"gain files written: {len(written)}", markup=False)
        for r in done:
            err.print(f"  {r.structure.label}: {r.status}", markup=False)
        raise typer.Exit(130)
    except SynthError as e:
        fail(str(e))
    if as_json:
        print(dump_json(result.to_dict()))
    else:
        _print_table(result, ps)
        for p in written:
            out.print(f"wrote {p}", markup=False, highlight=False)
    for note in notes:
        err.print(f"synth: warning: {note}", markup=False, highlight=False, soft_wrap=True)
    for line in refused:
        err.print(f"synth: NOT CERTIFIED: {line}", markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(0 if result.ok and not refused else 1)


def _check_options(port, objective, time_limit, bound_time, bound_boxes) -> None:
    """Exit 2 with one line on a bad option value."""
    if port is not None and port not in ("load", "spring"):
        fail(f"--port: must be 'load' or 'spring', got {port!r}")
    if objective is not None and objective not in ("rendered_stiffness", "k_imp", "z_region"):
        fail(f"--objective: must be rendered_stiffness, k_imp or z_region, got {objective!r}")
    if time_limit is not None and not (time_limit > 0 and math.isfinite(time_limit)):
        fail("--time-limit: must be a positive number of seconds")
    if not (bound_time >= 0 and math.isfinite(bound_time)):
        fail("--bound-time: must be a non-negative number of seconds")
    if bound_boxes is not None and bound_boxes < 0:
        fail("--bound-boxes: must be a non-negative number of boxes")


def _jobs(jobs: int | None) -> int:
    """--jobs, else $SYNTH_JOBS, else the CPUs this process may use; a bad value exits 2."""
    import os

    what = "--jobs"
    if jobs is None and os.environ.get("SYNTH_JOBS", "").strip():
        what, text = "SYNTH_JOBS", os.environ["SYNTH_JOBS"].strip()
        try:
            jobs = int(text)
        except ValueError:
            fail(f"SYNTH_JOBS: must be a whole number of worker processes, got {text!r}")
    if jobs is None:
        return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if not 1 <= jobs <= 64:
        fail(f"{what}: must be a number of worker processes from 1 to 64, got {jobs}")
    return jobs


def _targets(ps, spec, outdir: Path, structures, force: bool) -> dict:
    """The gain file of each structure in ``outdir``, each refused before the solve where it
    cannot be written (no rate, a link, a directory, an existing file without --force)."""
    from ..deploy.gainfile import gain_file_name
    from ..deploy.writer import check_output

    if not ps.export.sampled:
        fail(f"--outdir: {spec}: export.sample_rate_hz is not set, so this is a "
             "continuous-time analysis; gain files are written only for a stated rate "
             "(add export.sample_rate_hz and export.delay_samples)")
    if outdir.exists() and not outdir.is_dir():
        fail(f"--outdir: {outdir} exists and is not a directory")
    targets = {}
    for s in structures:
        target = outdir / gain_file_name(ps, s)
        if outdir.is_dir():
            try:
                check_output(target, force)
            except SynthError as e:
                fail(f"--outdir: {e}")
        targets[s.label] = target
    return targets


def _write_gain_files(result, ps, outdir: Path, targets: dict, port: str, force: bool,
                      written: list, notes: list, refused: list) -> None:
    """One gain file per structure proved where it runs (``written``); a structure
    certified in continuous time only is ``refused``; other warnings go to ``notes``."""
    from ..deploy.discrete import DiscretePassivityWarning
    from ..deploy.gainfile import optimality_block, write_gain_file

    outdir.mkdir(parents=True, exist_ok=True)
    for r in result.results:
        if r.status != "certified":
            continue
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                written.append(write_gain_file(targets[r.structure.label], ps, r.design,
                                               {port: r.certificate}, force=force,
                                               require_port=port, proof=r.sampled,
                                               margins=r.margins,
                                               optimality=optimality_block(r)))
            except NotCertifiedError as e:
                refused.append(f"{r.structure.label}: certified in continuous time "
                               f"only; {e}; no gain file written")
        notes.extend(str(w.message) for w in caught
                     if not issubclass(w.category, DiscretePassivityWarning))


def _bound_cells(r, K: float) -> list[str]:
    """The optimality certificate's cells: the upper bound over K and the gap proved."""
    if r.bound is None or not math.isfinite(r.upper_bound):
        return ["-", "-"]
    return [f"{r.upper_bound / K:.4f}", f"{r.gap:.1e}"]


def _print_table(result, ps) -> None:
    u = units_of(ps.plant.kind)
    t = Table(title=f"synth synthesize: {ps.name}  port={result.port}  objective={result.objective}"
                    f"  (K = {ps.plant.K:g} {u.stiffness}); certified {ps.export.certified_where}")
    for col in ("structure", "status", "K_p", "K_d [s]", "f_dob [Hz]", f"K_imp [{u.stiffness}]",
                "K_imp/K", f"rendered [{u.stiffness}]", "rendered/K", f"margin [{u.damping}]",
                r"worst w \[rad/s]",
                *(["sampled margin"] if ps.export.sampled else []), "bound/K", "gap",
                "starts", "time [s]"):
        t.add_column(col, justify="right")
    for r in result.results:
        if r.design is not None:
            g = r.design.gains
            f_dob = "-" if r.structure.architecture == "none" else f"{g.f_dob_hz:.4g}"
            row = [r.structure.label, r.status, f"{g.K_p:.4g}", f"{g.K_d:.4g}", f_dob,
                   f"{g.K_imp:.6g}", f"{r.k_imp_ratio:.4f}", f"{r.rendered_stiffness:.6g}",
                   f"{r.rendered_ratio:.4f}", f"{r.certificate.margin:.4g}",
                   fmt_omega(r.certificate.worst_omega)]
        else:
            row = [r.structure.label, r.status] + ["-"] * 7 + [
                "-" if math.isnan(r.best_margin) else f"{r.best_margin:.4g}",
                "-" if math.isnan(r.best_margin_omega) else fmt_omega(r.best_margin_omega)]
        if ps.export.sampled:
            row.append("-" if r.sampled is None else
                       f"{r.sampled.margin:.4g} ({'proved' if r.sampled.passive else r.sampled.verdict})")
        row += _bound_cells(r, ps.plant.K)
        row += [f"{r.starts_agreed}/{r.starts}", f"{r.seconds:.2f}"]
        t.add_row(*row)
    out.print(t)
    for r in result.results:
        if r.message:
            out.print(f"  {r.structure.label}: {r.message}", markup=False, highlight=False)
    for r in result.results:
        if r.margins is not None:
            for line in margin_lines(r.structure.label, r.margins.to_dict()):
                out.print(line, markup=False, highlight=False)
    best = result.ranked()
    if best:
        b = best[0]
        zr = f", Z-region {b.objective_value:.6g} rad/s" if result.objective == "z_region" else ""
        out.print(f"best structure: {b.structure.label} (rendered {b.rendered_ratio:.4f} K, "
                  f"K_imp {b.k_imp_ratio:.4f} K{zr})", markup=False)


def _robust(ps, port: str, outdir, targets: dict, force: bool, as_json: bool,
            jobs: int = 1) -> None:
    """Robust synthesis over the spec's plant set: a table (or JSON) and, with a rate, one
    gain file per structure certified over the set (recording it); exits."""
    from ..synthesis.robust import robust_synthesize

    written, refused = [], []
    try:
        with sigint_stops_solves():
            results = robust_synthesize(ps, port=port, jobs=jobs)
        if outdir is not None:
            _write_robust_gain_files(results, ps, outdir, targets, port, force, written, refused)
    except KeyboardInterrupt:
        err.print("synth: interrupted", markup=False)
        raise typer.Exit(130)
    except SynthError as e:
        fail(str(e))
    u = units_of(ps.plant.kind)
    if as_json:
        print(dump_json({"spec": ps.name, "robust": True, "port": port,
                         "objective": ps.robust.objective, "plant_set": ps.plant_set.to_dict(),
                         "results": [r.to_dict() for r in results]}))
    else:
        t = Table(title=f"synth synthesize (robust over the plant set): {ps.name}  port={port}  "
                        f"objective={ps.robust.objective}  (nominal K = {ps.plant.K:g} "
                        f"{u.stiffness}); certified over the set in continuous time")
        for col in ("structure", "status", "K_p", "K_d [s]", "f_dob [Hz]",
                    f"K_imp [{u.stiffness}]", "rendered/K (nominal)", "rendered/K (worst)",
                    "gap", f"margin >= [{u.damping}]", "scenarios", "time [s]"):
            t.add_column(col, justify="right")
        for r in results:
            if r.design is None:
                t.add_row(r.structure.label, r.status, *["-"] * 8, str(len(r.scenarios)),
                          f"{r.seconds:.2f}")
                continue
            g, c = r.design.gains, r.certificate
            t.add_row(r.structure.label, r.status, f"{g.K_p:.4g}", f"{g.K_d:.4g}",
                      "-" if r.structure.architecture == "none" else f"{g.f_dob_hz:.4g}",
                      f"{g.K_imp:.6g}", f"{r.rendered_stiffness / ps.plant.K:.4f}",
                      f"{_worst(r) / ps.plant.K:.4f}",
                      "-" if not math.isfinite(r.gap) else f"{r.gap:.2g}",
                      f"{c.margin_lower_bound:.4g}", str(len(r.scenarios)), f"{r.seconds:.2f}")
        out.print(t)
        for r in results:
            if r.message:
                out.print(f"  {r.structure.label}: {r.message}", markup=False, highlight=False)
            if r.certificate is not None:
                out.print(r.certificate.summary(r.structure.label), markup=False,
                          highlight=False, soft_wrap=True)
        for p in written:
            out.print(f"wrote {p}", markup=False, highlight=False)
    for line in refused:
        err.print(f"synth: NOT CERTIFIED: {line}", markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(0 if all(r.ok for r in results) and not refused else 1)


def _worst(r) -> float:
    """The proven least rendered stiffness over the set, or (no bound computed) the least
    over the scenarios the NLP saw."""
    return r.worst.lower if r.worst is not None else r.worst_rendered_stiffness


def _write_robust_gain_files(results, ps, outdir: Path, targets: dict, port: str, force: bool,
                             written: list, refused: list) -> None:
    """One gain file per structure certified over the set, for the nominal plant at the
    spec's rate (its own sampled-data proof), recording the set and the robust certificate."""
    from ..deploy.robust_sampled import with_sampled_proof
    from ..deploy.gainfile import write_gain_file

    outdir.mkdir(parents=True, exist_ok=True)
    for i, r in enumerate(results):
        if not r.ok:
            refused.append(f"{r.structure.label}: {r.message}; no gain file written")
            continue
        # the sampled-data loop over the set, every delay of the range (docs/robust.md):
        # robust synthesis proved it where the spec enforces the rate
        cert = r.certificate if r.certificate.sampled_proof is not None else \
            with_sampled_proof(r.certificate, r.design, ps)
        results[i] = replace(r, certificate=cert)     # the table prints its summary
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                written.append(write_gain_file(targets[r.structure.label], ps, r.design, {},
                                               force=force, require_port=port,
                                               plant_set=cert))
            except NotCertifiedError as e:
                refused.append(f"{r.structure.label}: certified over the set in continuous "
                               f"time only; {e}; no gain file written")

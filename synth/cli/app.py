"""Command-line interface: parses arguments, calls the library, prints, sets exit codes.

Exit codes: 0 done and safe (every verdict asked for passive; every structure certified
where it runs or proven infeasible; a run stable and passive); 1 not safe (a verdict not
passive, a structure not certified, an export not certified at its rate, an unstable or
energy-producing simulation); 2 bad input; 3 internal error; 130 interrupted.
"""
from __future__ import annotations

from contextlib import contextmanager
import json
import os
import sys
from pathlib import Path
from typing import List, Optional

import typer
from typer.core import TyperGroup
from rich.console import Console
from rich.table import Table

from ..errors import SynthError
from ..units import units_of

#: the commands in the order of a design's workflow, as ``--help`` lists them
WORKFLOW = ("synthesize", "check", "report", "simulate", "export", "validate", "sweep", "reproduce")


class _WorkflowOrder(TyperGroup):
    def list_commands(self, ctx):
        names = list(self.commands)
        return sorted(names, key=lambda n: (WORKFLOW.index(n) if n in WORKFLOW else len(WORKFLOW), n))


app = typer.Typer(cls=_WorkflowOrder, add_completion=False, no_args_is_help=True,
                  pretty_exceptions_enable=False,
                  help="Synthesise and certify passive high-stiffness SEA controllers.")


def output_width() -> int:
    """Columns for stdout: ``COLUMNS`` when set (piped or not), else the terminal's width,
    else 200 when piped (a log keeps whole rows)."""
    cols = os.environ.get("COLUMNS", "").strip()
    if cols.isdigit() and int(cols) > 0:
        return int(cols)
    if sys.stdout.isatty():
        import shutil

        return shutil.get_terminal_size().columns
    return 200


def stacked(table: Table) -> Table:
    """``table`` as one block of ``column: value`` lines per row (for a narrow terminal)."""
    grid = Table(title=table.title, title_justify="left", show_header=False, box=None,
                 padding=(0, 1))
    grid.add_column(style="bold", no_wrap=True)
    grid.add_column(overflow="fold")
    headers = [str(c.header).replace("\n", " ") for c in table.columns]
    rows = list(zip(*(list(c.cells) for c in table.columns)))
    for i, row in enumerate(rows):
        if i:
            grid.add_row("", "")
        for h, cell in zip(headers, row):
            grid.add_row(h, cell)
    return grid


class TerminalConsole(Console):
    """stdout: sized by :func:`output_width` at every print; a table wider than that is
    printed :func:`stacked`, so no cell is ever cut to an ellipsis."""

    def print(self, *objects, **kw):  # noqa: D102 - Console.print
        from rich.measure import Measurement

        self.width = output_width()
        if len(objects) == 1 and isinstance(objects[0], Table):
            t = objects[0]
            natural = Measurement.get(self, self.options.update_width(10 ** 5), t).maximum
            if natural > self.width:
                objects = (stacked(t),)
        return super().print(*objects, **kw)


out = TerminalConsole()
err = Console(stderr=True)


def _version(value: bool) -> None:
    if value:
        from .. import __version__

        print(f"synth {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="print synth's version and exit")) -> None:
    """synth: safe, high-stiffness controller synthesis for series-elastic actuators."""
    use_file_backend()


def use_file_backend() -> None:
    """The CLI only writes figure files: matplotlib's Agg backend, chosen here (not in the
    library) and without importing matplotlib when it is not loaded yet."""
    os.environ["MPLBACKEND"] = "Agg"
    if "matplotlib" in sys.modules:
        sys.modules["matplotlib"].use("Agg")


@contextmanager
def sigint_stops_solves():
    """While active (main thread only), Ctrl-C stops a CasADi/IPOPT solve: SIGINT goes to
    :func:`synth.synthesis.interrupts.handler`; the previous handler is restored after."""
    import signal
    import threading

    from ..synthesis import interrupts

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, interrupts.handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        interrupts.clear()


def fail(message: str, code: int = 2) -> None:
    """One line on stderr, no traceback, non-zero exit."""
    err.print(f"synth: error: {message}", markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(code)


def dump_json(doc, **kw) -> str:
    """Strict JSON (RFC 8259) for ``--json``: NaN and infinities become null (documented in
    docs/spec.md, "JSON output"); ``allow_nan=False`` guards that none slips through."""
    import math

    def clean(v):
        if isinstance(v, dict):
            return {str(k): clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if hasattr(v, "item") and not isinstance(v, (str, bytes)):   # numpy scalars
            try:
                v = v.item()
            except (ValueError, AttributeError, TypeError):
                pass
        if isinstance(v, float) and not math.isfinite(v):
            return None
        return v

    return json.dumps(clean(doc), allow_nan=False, **{"indent": 2, **kw})


def fmt_omega(w) -> str:
    """A frequency [rad/s] for a table: ``inf`` for None or infinity, else 4 digits."""
    return "inf" if w is None or w == float("inf") else f"{w:.4g}"


@app.command()
def check(spec: Path = typer.Argument(..., help="YAML problem spec with fixed controller gains"),
          as_json: bool = typer.Option(False, "--json", help="print one JSON document"),
          gains: Optional[List[Path]] = typer.Option(
              None, "--gains", help="re-verify a gain file against SPEC, or every gain file "
                                    "of a directory (synth synthesize -o DIR); repeatable"),
          port: Optional[str] = typer.Option(None, "--port",
                                             help="spring | load | both: the verdicts that set the "
                                                  "exit code (default: the spec's safety.port)"),
          plot: Optional[Path] = typer.Option(None, "--plot", help="draw Re Z_s with the worst "
                                              "frequency marked, a panel per design and port "
                                              "asked for (.png, .svg or .pdf)"),
          margin_map: Optional[Path] = typer.Option(
              None, "--margin-map", help="a spec with intervals: draw the margin over the "
              "plant set, worst plant marked, one figure per design and port (FILE as given "
              "for one, else STEM.ARCH-FF.PORT.EXT)"),
          force: bool = typer.Option(False, "--force", help="overwrite the --plot and "
                                     "--margin-map files"),
          margins: bool = typer.Option(False, "--margins",
                                       help="also the delay and rate margins, each proved (tens "
                                            "of seconds per design); with --gains, re-prove "
                                            "the file's stored margins")):
    """Certify the fixed design(s) of SPEC, or gain files (--gains), at both ports.

    Exact continuous-time certificates and, where a rate is stated (the spec's
    export.sample_rate_hz, or the gain file's own rate), the sampled-data certificates.
    --margins adds the delay and rate margins of the load port (largest whole delay,
    continuous extra delay, lowest rate), each value proved by the exact certificate;
    margins do not set the exit code, except that with --gains a stored margin that is not
    re-proved is exit 2.
    Exit codes: 0 every verdict asked for (--port) is passive; 1 any is not, or the two
    continuous certificates disagree; 2 bad input (with --gains and --margins: a stored
    margin not re-proved).
    """
    from ..deploy.checks import check_deployment
    from ..spec.problem import load_spec

    if port is not None and port not in ("spring", "load", "both"):
        fail(f"--port: must be spring, load or both, got {port!r}")
    try:
        from ..plot.render import check_figure_path
        if plot is not None:
            check_figure_path(plot, force, "--plot")
        if margin_map is not None:
            check_figure_path(margin_map, force, "--margin-map")
        ps = load_spec(spec)
        if margin_map is not None and not ps.plant.uncertain:
            fail(f"--margin-map: {spec} has no uncertain plant parameter (write one as "
                 "[lo, hi]): there is no set to draw")
        if margins and not gains and not ps.export.sampled:
            fail(f"--margins: {spec}: export.sample_rate_hz is not set (continuous time): "
                 "delay and rate margins need a stated rate and delay")
        if gains:
            results = _gain_file_results(ps, gains, margins)
        else:
            results = check_deployment(ps, margins=margins)
    except SynthError as e:
        fail(str(e))
    ports = ("spring", "load") if port == "both" else (port or ps.safety.port,)
    asked = [v for r in results for v in r.verdicts(ports)]
    robust = []  # a set of plants: the robust certificate of every design and port asked
    if ps.plant.uncertain:
        from ..certification.robust import robust_certify_spec
        pairs = [(r, p) for r in results for p in ports]
        robust = [(r.structure.label, robust_certify_spec(r.design, ps, p)) for r, p in pairs]
        if ps.export.sampled:   # the sampled-data loop over the set, every delay of the range
            from ..deploy.robust_sampled import with_sampled_proof
            robust = [(label, with_sampled_proof(c, r.design, ps))
                      for (label, c), (r, _) in zip(robust, pairs)]
        asked += [c.verdict_line(label) for label, c in robust]
        asked += [v for label, c in robust if (v := c.sampled_verdict_line(label)) is not None]
        if margin_map is not None:
            _margin_maps(margin_map, force, results, ports, [c for _, c in robust])
    failing = [v for v in asked if not v[1]]
    warnings = [w for r in results for w in r.disagreements()]
    if as_json:
        print(dump_json({"spec": ps.name, "ports_asked": list(ports),
                         "verdicts_asked": len(asked), "not_passive": len(failing),
                         "results": [r.to_dict() for r in results],
                         **({"robust": [{"structure": label, **c.to_dict()} for label, c in robust]}
                            if robust else {})}))
    else:
        _check_table(ps, results)
        for label, c in robust:
            out.print(c.summary(label), markup=False, highlight=False, soft_wrap=True)
        for r in results:
            if r.margins is not None:
                for line in margin_lines(r.structure.label, r.margins):
                    out.print(line, markup=False, highlight=False)
    if plot is not None:
        _re_z_plot(plot, force, results, ports)
    for w in warnings:
        err.print(f"synth: WARNING: {w}", markup=False, highlight=False, soft_wrap=True)
    if failing:
        first = "; ".join(f"{what}: {why}" for what, _, why in failing[:2])
        more = f"; and {len(failing) - 2} more" if len(failing) > 2 else ""
        err.print(f"synth: NOT PASSIVE: {len(failing)} of {len(asked)} verdicts asked for "
                  f"({', '.join(ports)} port): {first}{more}", markup=False, highlight=False,
                  soft_wrap=True)
    if failing or warnings:
        raise typer.Exit(1)


def _re_z_plot(path: Path, force: bool, results, ports) -> None:
    """``check --plot``: Re Z_s of every design, worst frequency marked."""
    from ..plot.design import re_z_figure
    from ..plot.render import write_figure

    try:
        write_figure(re_z_figure(results, ports), path, force)
    except SynthError as e:
        fail(str(e))


def _gain_file_results(ps, gains, margins: bool) -> list:
    """``check --gains``: each gain file (a directory expanded) verified against ``ps``, in
    one process (a design proved once is memoised); with ``margins`` its stored margins
    re-proved and the result given them."""
    from ..deploy.checks import with_margins
    from ..deploy.gainfile import gain_files, read_gain_file, reprove_margins, verify_gain_file

    results = []
    for f in gain_files(gains):
        r = verify_gain_file(ps, f)
        if margins:
            gf = read_gain_file(f)
            reprove_margins(gf)
            r = with_margins(r, gf.sample_rate_hz, gf.delay_samples, ps.safety.margin)
        results.append(r)
    return results


def _margin_maps(path: Path, force: bool, results, ports, certs) -> None:
    """``check --margin-map``: one robust margin figure per design and port."""
    from ..plot.render import check_figure_path, write_figure
    from ..plot.robust import robust_margin_figure

    pairs = [(r, p) for r in results for p in ports]
    for (r, p), cert in zip(pairs, certs):
        out_path = path if len(pairs) == 1 else path.with_name(
            f"{path.stem}.{r.structure.architecture}-{r.structure.feedforward}.{p}{path.suffix}")
        try:
            check_figure_path(out_path, force, "--margin-map")
            write_figure(robust_margin_figure(r.design, cert), out_path, force)
        except SynthError as e:
            fail(str(e))


def margin_lines(label: str, m: dict) -> list[str]:
    """The delay and rate margins of one design (a DelayRateMargins dict), for the tables."""
    fs, d0 = m["sample_rate_hz"], m["delay_samples"]
    nf = m["max_delay_samples_fail"]
    ef, ff = m["extra_delay_fail_s"], m["min_sample_rate_fail_hz"]
    D = m["max_delay_samples"]
    parts = [
        ("delay " + ("not proved" if D is None else f"{D} samples proved")
         + f" at {fs:g} Hz ("
         + (f"fails at {nf}" if nf is not None else "no numeric failure up to the scan's end")
         + ")"),
        ("extra delay " + ("not proved" if m["extra_delay_s"] is None else
                           f"{m['extra_delay_s'] * 1e6:.4g} us proved")
         + f" on {d0} sample(s) (" + ("numeric failure not found" if ef is None else
                                      f"fails near {ef * 1e6:.4g} us") + ")"),
        ("rate " + ("not proved" if m["min_sample_rate_hz"] is None else
                    f"{m['min_sample_rate_hz']:.6g} Hz proved")
         + f" at {d0} sample(s) (" + ("no numeric failure above the search floor"
                                      if ff is None else f"fails near {ff:.6g} Hz") + ")"),
    ]
    out = [f"  {label} margins (load port, proved at; numeric failure estimate): "
           + "; ".join(parts)]
    out += [f"    not proved: {why}" for why in m["reasons"]]
    return out


def _check_table(ps, results) -> None:
    sampled = [r.sampled for r in results if r.sampled is not None]
    where = (f"; sampled-data at {sampled[0]['load']['sample_rate_hz']:g} Hz, "
             f"{sampled[0]['load']['delay_samples']} sample(s) delay (exact certificate; "
             "1-sine: the single-sinusoid check)" if sampled else "; continuous time")
    u = units_of(ps.plant.kind)
    t = Table(title=f"synth check: {ps.name}  (K = {ps.plant.K:g} {u.stiffness}){where}")
    cols = ["structure", "K_imp/K", f"rendered [{u.stiffness}]", "rendered/K",
            "spring", f"margin [{u.damping}]", r"worst w \[rad/s]",
            "load", f"margin [{u.damping}]", r"worst w \[rad/s]"]
    if sampled:
        cols += ["spring sampled", f"margin [{u.damping}]", "load sampled", f"margin [{u.damping}]"]
    for col in cols:
        t.add_column(col, justify="right")
    for r in results:
        row = [r.structure.label, f"{r.k_imp_ratio:.4g}", f"{r.rendered_stiffness:.6g}",
               f"{r.rendered_ratio:.4g}"]
        for c in (r.spring, r.load):
            row += ["passive" if c.passive else "NOT passive", f"{c.margin:.6g}",
                    fmt_omega(c.worst_omega)]
        if sampled:
            for p in ("spring", "load"):
                d, e = r.sampled[p], r.exact[p]
                verdict = {"passive": "passive (proved)", "not passive": "NOT passive"}.get(
                    e["verdict"], "unknown")
                row += [verdict, f"{e['margin']:.6g} (1-sine {d['margin']:.4g})"]
        t.add_row(*row)
    out.print(t)
    for r in results:
        for what, ok, why in r.verdicts():
            if not ok:
                out.print(f"  {what}: {why}", markup=False)
    lm = [x for r in results for x in (r.lmi_spring, r.lmi_load) if x is not None]
    if lm:
        n_bad = sum(len(r.disagreements()) for r in results)
        unknown = sum(x.verdict == "unknown" for x in lm)
        out.print(f"  second certificate ({lm[0].method}): {len(lm) - unknown - n_bad} "
                  f"of {len(lm)} port verdicts agree, {unknown} unknown (requirement inside the "
                  f"certified bracket of the index), {n_bad} disagree", markup=False)


def main() -> None:  # console-script entry point
    try:
        app(standalone_mode=True)
    except KeyboardInterrupt:
        err.print("synth: interrupted", markup=False)
        sys.exit(130)
    except SynthError as e:
        err.print(f"synth: error: {e}", markup=False, highlight=False, soft_wrap=True)
        sys.exit(2)
    except Exception as e:  # an internal bug: one line, the trace only on request
        if os.environ.get("SYNTH_DEBUG"):
            raise
        err.print(f"synth: internal error: {type(e).__name__}: {e} (set SYNTH_DEBUG=1 for a trace)",
                  markup=False, highlight=False, soft_wrap=True)
        sys.exit(3)

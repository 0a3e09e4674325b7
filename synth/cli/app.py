"""Command-line interface: parses arguments, calls the library, prints, sets exit codes.

Exit codes: 0 ran (and, for ``synthesize``, every structure certified or proven
infeasible); 1 a structure failed to certify; 2 bad input; 130 interrupted.
"""
from __future__ import annotations

from contextlib import contextmanager
import json
import os
import sys
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.table import Table

from ..errors import SynthError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Synthesise and certify passive high-stiffness SEA controllers.")
# Wide tables when piped (rich would wrap them at 80 columns); a terminal keeps its width.
out = Console(width=None if sys.stdout.isatty() else 200)
err = Console(stderr=True)


@app.callback()
def _root() -> None:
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
          gains: Optional[Path] = typer.Option(None, "--gains", help="re-verify a gain file against SPEC")):
    """Certify the fixed design(s) of SPEC at the spring and load ports (exact test)."""
    from ..certification.check import check as run_check
    from ..spec.problem import load_spec

    try:
        ps = load_spec(spec)
        if gains is not None:
            from ..deploy.gainfile import verify_gain_file  # defined by the gain-file issue
            results = [verify_gain_file(ps, gains)]
        else:
            results = run_check(ps)
    except SynthError as e:
        fail(str(e))
    warnings = [w for r in results for w in r.disagreements()]
    if as_json:
        print(dump_json({"spec": ps.name, "results": [r.to_dict() for r in results]}))
        for w in warnings:
            err.print(f"synth: WARNING: {w}", markup=False, highlight=False, soft_wrap=True)
        return
    t = Table(title=f"synth check: {ps.name}  (K = {ps.plant.K:g} N/m)")
    for col in ("structure", "K_imp/K", "rendered [N/m]", "rendered/K",
                "spring", "margin [N s/m]", "worst w [rad/s]",
                "load", "margin [N s/m]", "worst w [rad/s]"):
        t.add_column(col, justify="right")
    for r in results:
        row = [r.structure.label, f"{r.k_imp_ratio:.4g}", f"{r.rendered_stiffness:.6g}",
               f"{r.rendered_ratio:.4g}"]
        for c in (r.spring, r.load):
            row += ["passive" if c.passive else "NOT passive", f"{c.margin:.6g}",
                    fmt_omega(c.worst_omega)]
        t.add_row(*row)
    out.print(t)
    for r in results:
        for c in (r.spring, r.load):
            if not c.passive:
                out.print(f"  {r.structure.label} {c.port} port: {c.reason}", markup=False)
    lm = [x for r in results for x in (r.lmi_spring, r.lmi_load) if x is not None]
    if lm:
        unknown = sum(x.verdict == "unknown" for x in lm)
        out.print(f"  second certificate ({lm[0].method}): {len(lm) - unknown - len(warnings)} "
                  f"of {len(lm)} port verdicts agree, {unknown} unknown (requirement inside the "
                  f"certified bracket of the index), {len(warnings)} disagree", markup=False)
    for w in warnings:
        out.print(f"WARNING: {w}", style="bold red", markup=False, highlight=False, soft_wrap=True)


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

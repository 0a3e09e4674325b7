"""Pareto fronts of a sweep: rendered stiffness against torque bandwidth, Z-region and
reflected motor inertia N^-2 J_m, over the certified rows.

A row is non-dominated in a plane when no other certified row has at least its rendered
stiffness and at least as good a second metric (higher torque bandwidth, higher Z-region,
lower reflected inertia), one of the two strictly better.  Figures on the Agg canvas
(:mod:`synth.plot.render`, no pyplot): one per structure and one across structures, PNG
and SVG; ``pareto.csv`` lists every non-dominated row of every figure's panels.
"""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from ..errors import SynthError
from ..deploy.writer import write_atomic
from ..plot.render import new_figure, styled, write_figure

Y = ("rendered_stiffness", "rendered stiffness")
#: (column, label, +1 larger is better / -1 smaller is better)
VERSUS = (("torque_bandwidth_hz", "torque bandwidth [Hz]", 1),
          ("z_region", "Z-region [rad/s]", 1),
          ("reflected_inertia", "reflected inertia J_m / N^2", -1))
CSV_COLUMNS = ("figure", "versus", "candidate", "structure", "motor", "K", "N", "J_l", "B_l",
               "J_m", "B_m", "reflected_inertia", "rendered_stiffness", "rendered_ratio",
               "torque_bandwidth_hz", "z_region", "K_p", "K_d", "f_dob_hz", "B_imp", "K_imp")


def non_dominated(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points (both coordinates to maximise) no other point dominates."""
    order = sorted(range(len(points)), key=lambda i: (-points[i][0], -points[i][1]))
    keep, best = [], -math.inf
    for i in order:  # by y descending: a point survives if its x beats every higher y
        y, x = points[i]
        if x > best or (keep and points[keep[-1]] == (y, x)):
            keep.append(i)
            best = max(best, x)
    return sorted(keep)


def _usable(rows, col):
    return [r for r in rows if r["status"] == "certified" and _finite(r[Y[0]]) and _finite(r[col])]


def _finite(v) -> bool:
    return v is not None and isinstance(v, (int, float)) and math.isfinite(v)


def fronts(rows: list[dict]) -> dict:
    """``{(scope, column): (usable rows, non-dominated rows)}`` for scope ``all`` and each
    structure."""
    scopes = {"all": rows}
    for r in rows:
        scopes.setdefault(r["structure"], []).append(r)
    out = {}
    for scope, rs in scopes.items():
        for col, _, sign in VERSUS:
            use = _usable(rs, col)
            idx = non_dominated([(r[Y[0]], sign * r[col]) for r in use])
            out[scope, col] = (use, [use[i] for i in idx])
    return out


@styled
def _figure(scope: str, fr: dict, unit: str, inertia: str):
    fig, axs = new_figure(1, len(VERSUS), height=2.6)
    structures = sorted({r["structure"] for (s, _), (use, _) in fr.items() if s == scope for r in use})
    for ax, (col, label, _) in zip(axs, VERSUS):
        use, front = fr[scope, col]
        for s in structures:
            pts = [r for r in use if r["structure"] == s]
            ax.scatter([r[col] for r in pts], [r[Y[0]] for r in pts], s=10, alpha=0.6,
                       label=s if scope == "all" else None)
        front = sorted(front, key=lambda r: r[col])
        ax.plot([r[col] for r in front], [r[Y[0]] for r in front], "k-", lw=0.8)
        ax.scatter([r[col] for r in front], [r[Y[0]] for r in front], s=28, facecolors="none",
                   edgecolors="k", label="non-dominated")
        ax.set_xlabel(label + (f" [{inertia}]" if col == "reflected_inertia" else ""))
        if col == "reflected_inertia":
            from matplotlib.ticker import NullFormatter

            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())
        if not use:
            ax.text(0.5, 0.5, "no certified row", transform=ax.transAxes, ha="center")
    axs[0].set_ylabel(f"{Y[1]} [{unit}]")
    axs[0].legend(fontsize="x-small")
    fig.suptitle(f"Pareto fronts: {scope}")
    return fig


def _slug(s: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "-" for c in s)


def report_files(outdir: Path, structures) -> list[Path]:
    """The files :func:`write_report` writes for ``structures`` ((architecture,
    feedforward) pairs) into ``outdir``."""
    names = ["pareto_all"] + [f"pareto_{_slug(f'{a}/{f}')}" for a, f in structures]
    return [Path(outdir) / f"{n}.{e}" for n in names for e in ("png", "svg")] + [Path(outdir) / "pareto.csv"]


def write_report(parquet: Path, outdir: Path, force: bool = True) -> list[Path]:
    """Figures (PNG, SVG) per structure and across structures, and ``pareto.csv``, into
    ``outdir`` (created); returns the paths written."""
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(parquet)
    except OSError as e:
        raise SynthError(f"{parquet}: cannot read ({e})") from None
    rows = table.to_pylist()
    meta = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
    rotary = meta.get("kind") == "rotary"
    unit, inertia = ("N m/rad", "kg m^2") if rotary else ("N/m", "kg")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    fr = fronts(rows)
    written = []
    for scope in ["all"] + sorted({s for s, _ in fr if s != "all"}):
        fig = _figure(scope, fr, unit, inertia)
        name = "pareto_all" if scope == "all" else f"pareto_{_slug(scope)}"
        for ext in ("png", "svg"):
            written.append(write_figure(fig, outdir / f"{name}.{ext}", force=force))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for (scope, col), (_, front) in sorted(fr.items()):
        for r in sorted(front, key=lambda r: r[col]):
            w.writerow([scope, col] + ["" if r.get(k) is None else r.get(k) for k in CSV_COLUMNS[2:]])
    written.append(write_atomic(outdir / "pareto.csv", buf.getvalue(), force=force))
    return written

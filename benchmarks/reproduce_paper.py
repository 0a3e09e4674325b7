"""Benchmark: the full `synth reproduce` run on problems/rfsea_icra2020_continuous.yaml.

    python benchmarks/reproduce_paper.py [--quick] [--out benchmarks/results/reproduce]

Prints Table stiff_results (ours beside the paper's) and the Z-region table, writes the
figures, CSVs and REPORT.md into --out, copies the figures to docs/img/reproduction/
(the docs page embeds them) and writes benchmarks/results/reproduce_paper.json with the
wall-clock time of each stage (target: the whole run under 2 minutes).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import time
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from synth.paper.reproduce import PAPER_STIFF, jsonable, reproduce

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="reduced resolution")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "reproduce")
    ap.add_argument("--no-docs", action="store_true", help="do not copy figures into docs/")
    args = ap.parse_args()
    con = Console()
    t0 = time.perf_counter()
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=con) as prog:
        tasks = {}

        def progress(stage, done, total):
            if stage not in tasks:
                tasks[stage] = prog.add_task(stage, total=total)
            prog.update(tasks[stage], completed=done, total=total)

        r = reproduce(ROOT / "problems" / "rfsea_icra2020_continuous.yaml", args.out, quick=args.quick,
                      progress=progress, force=True)  # regenerates its own results
    wall = time.perf_counter() - t0

    t = Table(title="Table stiff_results: max normalised stiffness (ours | paper)")
    for c in ("structure", "spring K_imp/K", "spring rendered/K", "paper spring",
              "load K_imp/K", "load rendered/K", "paper load", "ours/paper (load)"):
        t.add_column(c, justify="right")
    for row in r.table:
        p = PAPER_STIFF.get(row["paper_row"]) if row["paper_row"] else None
        s, ld = row["spring"], row["load"]
        t.add_row(f"{row['architecture']}/{row['feedforward']}", f"{s['k_imp_ratio']:.4g}",
                  f"{s['rendered_ratio']:.4g}", f"{p['spring']:g}" if p else "-",
                  f"{ld['k_imp_ratio']:.4g}", f"{ld['rendered_ratio']:.4g}",
                  f"{p['load']:g}" if p else "-",
                  f"{ld['k_imp_ratio'] / p['load']:.3f}" if p else "-")
    con.print(t)
    z = Table(title="Z-region at K_p = 1, K_d = 0.05 s, f_dob = 50 Hz (load port)")
    for c in ("structure", "max K_imp [N/m]", "Z-region [rad/s]", "error bound", "torque BW [Hz]"):
        z.add_column(c, justify="right")
    for key, v in r.results["z_region_fixed_gains"].items():
        zr = v["z_region"]
        z.add_row(key, f"{v['k_imp']:.6g}" if v["k_imp"] is not None else "none",
                  f"{zr['value']:.6g}" if zr else "-", f"{zr['error_bound']:.1e}" if zr else "-",
                  f"{v['bandwidth_hz']:.4g}")
    con.print(z)
    con.print(f"total {wall:.1f} s; stages: " +
              ", ".join(f"{k} {v:.1f} s" for k, v in r.results["timings"].items()))

    if not args.no_docs and not args.quick:
        dest = ROOT / "docs" / "img" / "reproduction"
        dest.mkdir(parents=True, exist_ok=True)
        for f in r.files:
            if f.endswith(".png"):
                shutil.copy2(args.out / f, dest / f)
    bench = {
        "benchmark": "reproduce_paper", "quick": args.quick, "wall_seconds": wall,
        "stage_seconds": r.results["timings"], "target_seconds": 120.0,
        "machine": {"python": platform.python_version(), "platform": platform.platform(),
                    "cpus": os.cpu_count()},
        "used_synthesize": r.results["used_synthesize"],
        "stiff_results": [
            {"structure": f"{row['architecture']}/{row['feedforward']}",
             "paper": row.get("paper"),
             **{f"{port}_{k}": row[port][k] for port in ("spring", "load")
                for k in ("k_imp_ratio", "rendered_ratio", "k_imp_ratio_method",
                          "grid_k_imp_ratio", "synth_k_imp_ratio")
                if k in row[port]}}
            for row in r.table],
        "z_region_fixed_gains": r.results["z_region_fixed_gains"],
        "simulation": r.results["simulation"],
    }
    name = "reproduce_paper_quick.json" if args.quick else "reproduce_paper.json"
    (ROOT / "benchmarks" / "results" / name).write_text(json.dumps(jsonable(bench), indent=2, allow_nan=False))
    con.print(f"wrote benchmarks/results/{name}")


if __name__ == "__main__":
    main()

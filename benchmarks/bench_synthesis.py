"""Synthesis benchmark: certified optimum, its optimality certificate, and DE, per structure.

For each plant (the paper's RFSEA in continuous time, problems/rfsea_icra2020_continuous.yaml;
a rotary SEA, benchmarks/specs/rotary_sea.yaml; a linear ball-screw SEA,
benchmarks/specs/ballscrew_sea.yaml; boxes three decades wide per gain on the last two),
load port, objective rendered_stiffness, it runs ``synth.synthesize`` with the optimality
bound (``--bound S`` seconds per structure, default 20) and, in the same run, scipy's
differential evolution over the same box with the exact polish and certificate
(``synth.synthesis.baseline.de_optimum``; popsize 10, 40 generations, sobol init, as the
issue states).  Per structure: value, upper bound U, gap = (U - value)/U, where the bound
stopped, synthesis time (without the bound; with the search from the bound's open boxes
that a gap above synthesize.SEED_GAP starts), bound time, DE time and DE value.

The bound's budget is ``--boxes N`` boxes a structure (default: synthesis's BOUND_BOXES,
the CLI default) with a cap of ``--bound S`` seconds.  ``--plant paper_1kHz`` runs the
README's main job (problems/rfsea_icra2020.yaml: the sampled-data condition at 1 kHz
enforced); its U bounds the designs meeting the continuous condition and the sampled-data
necessary condition (OptimalityBound.relaxation), and DE is not run there (de_optimum has
no sampled-data condition).

Targets (issue 13): gap <= 1e-3 on every structure; value >= DE's; 20x faster than DE.
Prints a table and writes benchmarks/results/synthesis.json (synthesis_<plant>.json with
``--plant``).

Usage:  nice -n 10 python benchmarks/bench_synthesis.py [--bound S] [--boxes N] [--quick]
        [--plant NAME]
"""
from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from synth.spec.problem import load_spec  # noqa: E402
from synth.synthesis.baseline import de_optimum  # noqa: E402
from synth.synthesis.synthesize import BOUND_BOXES, synthesize  # noqa: E402

PLANTS = {
    "paper": ROOT / "problems" / "rfsea_icra2020_continuous.yaml",
    "rotary": ROOT / "benchmarks" / "specs" / "rotary_sea.yaml",
    "ballscrew": ROOT / "benchmarks" / "specs" / "ballscrew_sea.yaml",
}
#: run only when named with --plant (DE is not run on them)
SAMPLED_PLANTS = {"paper_1kHz": ROOT / "problems" / "rfsea_icra2020.yaml"}


def _arg(argv, name, default):
    return argv[argv.index(name) + 1] if name in argv else default


def run_plant(name: str, path: Path, bound_s: float, quick: bool, boxes: int) -> list[dict]:
    spec = load_spec(path)
    K = spec.plant.K
    t0 = time.perf_counter()
    # the bound inside synthesis, as the CLI runs it (a large gap starts the search from
    # the bound's open boxes, synthesize.seed_from_boxes); t [s] is the rest of the time
    res = synthesize(spec, port="load", objective="rendered_stiffness", bound_time=bound_s,
                     bound_boxes=boxes)
    synth_total = time.perf_counter() - t0
    rows, seen = [], set()
    for r in res.results:
        if r.structure.key in seen:
            continue
        seen.add(r.structure.key)
        row = {"plant": name, "structure": r.structure.label, "status": str(r.status),
               "seconds": r.seconds - (r.bound.seconds if r.bound is not None else 0.0),
               "spec_synthesis_seconds": synth_total}
        if r.status == "certified" and r.bound is not None:
            b = r
            row.update(value_over_K=r.rendered_stiffness / K, upper_over_K=b.upper_bound / K,
                       gap=b.gap, bound_seconds=b.bound.seconds, bound_boxes=b.bound.boxes,
                       bound_stop=b.bound.reason, bound_relaxation=b.bound.relaxation,
                       first_order=r.first_order)
        if not quick and name not in SAMPLED_PLANTS:
            de = de_optimum(spec, r.structure, "load", "rendered_stiffness", seed=0,
                            maxiter=40, popsize=10)
            row.update(de_over_K=None if de is None else de.objective / K,
                       de_seconds=None if de is None else de.seconds)
            if de is not None and "upper_over_K" in row:
                row["bound_above_de"] = row["upper_over_K"] >= row["de_over_K"]
        rows.append(row)
        print(_line(row), flush=True)
    return rows


HEADER = (f"{'plant':9} {'structure':14} {'status':10} {'value/K':>9} {'U/K':>9} {'gap':>8} "
          f"{'t [s]':>6} {'t_U [s]':>7} {'DE/K':>9} {'t_DE [s]':>8}  bound stopped")


def _line(x: dict) -> str:
    f = lambda k, fmt: "-" if x.get(k) is None else format(x[k], fmt)  # noqa: E731
    return (f"{x['plant']:9} {x['structure']:14} {x['status']:10} {f('value_over_K', '9.5f')} "
            f"{f('upper_over_K', '9.5f')} {f('gap', '8.1e')} {x['seconds']:6.2f} "
            f"{f('bound_seconds', '7.1f')} {f('de_over_K', '9.5f')} {f('de_seconds', '8.2f')}  "
            f"{x.get('bound_stop', '-')}")


def main(argv):
    quick = "--quick" in argv
    bound_s = float(_arg(argv, "--bound", "20"))
    boxes = int(_arg(argv, "--boxes", str(BOUND_BOXES)))
    only = _arg(argv, "--plant", None)
    print(HEADER)
    print("-" * len(HEADER))
    rows = []
    for name, path in {**PLANTS, **SAMPLED_PLANTS}.items():
        if only == name or (only is None and name in PLANTS):
            rows += run_plant(name, path, bound_s, quick, boxes)
    gaps = [x["gap"] for x in rows if x.get("gap") is not None]
    summary = {
        "bound_seconds_per_structure": bound_s,
        "bound_boxes_per_structure": boxes,
        "structures": len(rows),
        "gap_target": 1e-3,
        "gap_met": sum(1 for g in gaps if g <= 1e-3),
        "worst_gap": max(gaps) if gaps else None,
        "bound_above_de_everywhere": all(x.get("bound_above_de", True) for x in rows),
        "value_over_de_worst": min((x["value_over_K"] / x["de_over_K"] for x in rows
                                    if x.get("de_over_K") and x.get("value_over_K")), default=None),
        "load_average": os.getloadavg(),
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count()},
    }
    print()
    for k, v in summary.items():
        print(f"{k}: {v}")
    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    path = out / ("synthesis.json" if only is None else f"synthesis_{only}.json")
    path.write_text(json.dumps({"rows": rows, "summary": summary}, indent=2, default=str))
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main(sys.argv[1:])

"""Benchmark: time-domain simulation and the coupled-stability validation.

    python benchmarks/bench_simulation.py [--repeat 3] [--out benchmarks/results/simulation.json]

Times (best of ``--repeat``):

* a 2 s simulated ``collision`` at 1 kHz control rate with the runtime controller
  (default 10 plant substeps per sample; target < 1 s wall), also ``hammer`` and
  ``fixed_load``;
* the default 80-setting validation grid of ``synth validate`` (two structures x 80
  settings x 3 environments, exact ground truth, 6 simulation confirmations, maximum
  stable K_imp of three structures; target < 30 s).

Prints a table and writes the JSON document (times, targets, FP/FN counts, machine).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
import warnings
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from synth.model.core import Design, Gains, Plant, Structure
from synth.spec.simulation import parse_simulation
from synth.sim.simulate import simulate
from synth.sim.validate import validate

ROOT = Path(__file__).resolve().parents[1]
# The RFSEA (problems/rfsea_icra2020_continuous.yaml), a load-port certified DOBm design.
PLANT = Plant(J_m=6.4e-6, B_m=6e-5, J_l=7.0, B_l=100.0, K=141350.0, N=1.2732366e-4)
DESIGN = Design(PLANT, Structure("dobm", "zero"),
                Gains(K_p=1.0, K_d=0.05, f_dob_hz=50.0, K_imp=0.5 * 141350.0, B_imp=0.0))
TARGETS = {"collision_2s_1kHz": 1.0, "validation_80": 30.0}


def best_of(n, fn):
    best, out = float("inf"), None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "simulation.json")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    con = Console()
    rows, res = [], {}
    for sc in ("collision", "hammer", "fixed_load"):
        sim = parse_simulation({"duration_s": 2.0, "scenario": sc})
        t, r = best_of(args.repeat, lambda: simulate(DESIGN, sim))
        key = f"{sc}_2s_1kHz"
        res[key] = {"seconds": t, "target_s": TARGETS.get(key), "stable": r.verdict.stable,
                    "samples": int(2.0 * r.sample_rate_hz), "substeps": r.substeps,
                    "energy_balance_residual_J": r.metrics["energy_balance_residual_J"]}
        rows.append((f"{sc}: 2 s at 1 kHz, {r.substeps} substeps", t, TARGETS.get(key)))
    t, v = best_of(1, lambda: validate(PLANT, parse_simulation({})))
    d = v.to_dict()
    res["validation_80"] = {"seconds": t, "target_s": TARGETS["validation_80"],
                            "cases": len(v.cases), "confirmations": len(v.confirmations),
                            "confirmations_agree": sum(c["agree"] for c in v.confirmations),
                            "counts": d["by_structure"], "paper": d["paper"],
                            "max_stiffness": d["max_stiffness"]}
    rows.append((f"validation: 80 settings x {len(v.spec.structures)} structures x "
                 f"{len(v.spec.environments)} environments", t, TARGETS["validation_80"]))
    tab = Table(title="synth simulation benchmark")
    tab.add_column("case")
    tab.add_column(escape("wall [s]"), justify="right")
    tab.add_column(escape("target [s]"), justify="right")
    tab.add_column("ok", justify="center")
    for name, t, target in rows:
        tab.add_row(name, f"{t:.3f}", "-" if target is None else f"{target:g}",
                    "-" if target is None else ("yes" if t < target else "NO"))
    con.print(tab)
    for s, per in d["by_structure"].items():
        con.print(f"  {s}: spring FP {per['spring']['false_positive']} FN {per['spring']['false_negative']}, "
                  f"load FP {per['load']['false_positive']} FN {per['load']['false_negative']} "
                  f"(n = {per['load']['n']})", markup=False)
    doc = {"results": res, "machine": {"python": platform.python_version(),
                                       "platform": platform.platform(), "cpus": os.cpu_count()},
           "repeat": args.repeat}
    args.out.parent.mkdir(parents=True, exist_ok=True)

    def clean(x):
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, list):
            return [clean(v) for v in x]
        if isinstance(x, float) and (x != x or x in (float("inf"), float("-inf"))):
            return None
        return x
    args.out.write_text(json.dumps(clean(doc), indent=2) + "\n")
    con.print(f"  wrote {args.out.relative_to(ROOT) if args.out.is_relative_to(ROOT) else args.out}")


if __name__ == "__main__":
    main()

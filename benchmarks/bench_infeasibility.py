"""Benchmark: proofs of infeasibility (synth.certification.infeasibility.prove_infeasible).

    python benchmarks/bench_infeasibility.py [--out benchmarks/results/infeasibility.json]

On the paper plant (problems/rfsea_icra2020_continuous.yaml) and the paper's gain box (K_p in
[0.1, 10], K_d in [0.01, 0.1] s, f_dob in [10, 100] Hz, B_imp = 0), each case raises the
lower K_imp bound above the structure's certified optimum, so the box holds no passive
design; the table gives whether the branch-and-bound proves it, with the boxes spent and
the time (budget: MAX_BOXES boxes or 30 s).  Prints a table and writes JSON.
"""
from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from synth.certification.infeasibility import MAX_BOXES, prove_infeasible
from synth.model.core import Plant, Structure

ROOT = Path(__file__).resolve().parents[1]
PLANT = Plant(J_m=6.4e-6, B_m=6e-5, J_l=7.0, B_l=100.0, K=141350.0, N=1.2732366e-4)
K = PLANT.K
BOX = {"K_p": (0.1, 10.0), "K_d": (0.01, 0.1), "f_dob_hz": (10.0, 100.0), "q_damping": (1.0, 1.0),
       "B_imp": (0.0, 0.0)}
# (architecture, feedforward, port, K_imp lower bound / K); certified optima of the box:
# load port none/zero 1.999 K, dobm/zero 1.029 K, dobt/original 1.244 K (synthesis.json);
# spring port dobt/zero <= K.
CASES = [("none", "zero", "load", 2.1), ("none", "zero", "load", 2.01),
         ("dobt", "zero", "spring", 1.5), ("dobm", "zero", "load", 2.1),
         ("dobm", "zero", "load", 1.05), ("dobt", "original", "load", 1.5)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "infeasibility.json")
    args = ap.parse_args(argv)
    rows = []
    for arch, ff, port, k_lo in CASES:
        t0 = time.perf_counter()
        proof = prove_infeasible(PLANT, Structure(arch, ff), {**BOX, "K_imp": (k_lo * K, 1e7)},
                                 port, 0.0)
        rows.append({"structure": f"{arch}/{ff}", "port": port, "k_imp_lo_over_K": k_lo,
                     "proven": proof.proven, "boxes": proof.boxes,
                     "seconds": time.perf_counter() - t0, "reason": proof.reason})
    t = Table(title=f"proofs of infeasibility (budget {MAX_BOXES} boxes or 30 s)")
    for col in ("structure", "port", "K_imp >= [K]", "proven", "boxes", "time [s]"):
        t.add_column(col, justify="right")
    for r in rows:
        t.add_row(r["structure"], r["port"], f"{r['k_imp_lo_over_K']:g}", str(r["proven"]),
                  str(r["boxes"]), f"{r['seconds']:.2f}")
    Console(width=120).print(t)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"rows": rows, "max_boxes": MAX_BOXES,
                                    "machine": {"python": platform.python_version(),
                                                "platform": platform.platform()}}, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

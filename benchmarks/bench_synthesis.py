"""Synthesis benchmark: optimality against differential evolution, speed, paper values.

Runs ``synth.synthesize`` on problems/rfsea_icra2020_continuous.yaml for both ports and both
objectives, and in the same run scipy's differential evolution over the same box
(``synth.synthesis.baseline.de_optimum``).  Prints a table and writes
benchmarks/results/synthesis.json.

Targets (issue 3): certified optimum within 0.1 % of (or better than) DE; median time
per structure <= 0.25 s; >= 20x faster than DE.  The paper's Table stiff_results values
are printed beside ours without adjusting anything.

Usage:  python benchmarks/bench_synthesis.py [--quick]
"""
from __future__ import annotations

import json
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from synth.synthesis.baseline import de_optimum  # noqa: E402
from synth.spec.problem import load_spec  # noqa: E402
from synth.synthesis.synthesize import synthesize  # noqa: E402

# Table stiff_results ("maximum normalized stiffness"), per architecture, by port.
PAPER = {"spring": {"none": 1.0, "dobm": 1.0, "dobt": 1.0},
         "load": {"none": 1.93, "dobm": 1.93, "dobt": 1.85}}


def main(argv):
    quick = "--quick" in argv
    spec = load_spec(ROOT / "problems" / "rfsea_icra2020_continuous.yaml")
    K = spec.plant.K
    rows = []
    for port in ("load", "spring"):
        for objective in ("rendered_stiffness", "k_imp"):
            t0 = time.perf_counter()
            res = synthesize(spec, port=port, objective=objective)
            total = time.perf_counter() - t0
            seen = {}
            for r in res.results:
                key = r.structure.key
                if key in seen:
                    continue
                seen[key] = True
                ours = (r.rendered_stiffness if objective == "rendered_stiffness"
                        else r.design.gains.K_imp) if r.design else float("nan")
                de = None if quick else de_optimum(spec, r.structure, port, objective, seed=0)
                rows.append({
                    "port": port, "objective": objective, "structure": r.structure.label,
                    "status": r.status, "seconds": r.seconds, "spec_total_seconds": total,
                    "ours_over_K": ours / K, "k_imp_over_K": r.k_imp_ratio,
                    "rendered_over_K": r.rendered_ratio,
                    "de_over_K": (de.objective / K) if de else None,
                    "de_seconds": de.seconds if de else None,
                    "ratio_to_de": (ours / de.objective) if de and de.objective > 0 else None,
                    "paper": PAPER[port][r.structure.architecture],
                    "starts_agreed": f"{r.starts_agreed}/{r.starts}",
                })
    hdr = (f"{'port':6} {'objective':18} {'structure':14} {'status':10} {'ours/K':>8} "
           f"{'K_imp/K':>8} {'rend/K':>8} {'DE/K':>8} {'ours/DE':>8} {'t [s]':>6} "
           f"{'t_DE [s]':>8} {'paper':>6}")
    print(hdr)
    print("-" * len(hdr))
    for x in rows:
        f = lambda v, fmt: "-" if v is None else format(v, fmt)  # noqa: E731
        print(f"{x['port']:6} {x['objective']:18} {x['structure']:14} {x['status']:10} "
              f"{x['ours_over_K']:8.4f} {x['k_imp_over_K']:8.4f} {x['rendered_over_K']:8.4f} "
              f"{f(x['de_over_K'], '8.4f')} {f(x['ratio_to_de'], '8.5f')} {x['seconds']:6.2f} "
              f"{f(x['de_seconds'], '8.2f')} {x['paper']:6.2f}")
    times = [x["seconds"] for x in rows]
    de_times = [x["de_seconds"] for x in rows if x["de_seconds"]]
    ratios = [x["ratio_to_de"] for x in rows if x["ratio_to_de"]]
    summary = {
        "median_seconds_per_structure": statistics.median(times),
        "target_median_seconds": 0.25,
        "median_de_seconds": statistics.median(de_times) if de_times else None,
        "speedup_vs_de_median": (statistics.median(de_times) / statistics.median(times)) if de_times else None,
        "target_speedup": 20.0,
        "worst_ratio_to_de": min(ratios) if ratios else None,
        "target_worst_ratio": 0.999,
        "machine": {"python": platform.python_version(), "processor": platform.processor(),
                    "cpus": __import__("os").cpu_count()},
    }
    print()
    for k, v in summary.items():
        print(f"{k}: {v}")
    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "synthesis.json").write_text(json.dumps({"rows": rows, "summary": summary}, indent=2))
    print(f"\nwrote {out / 'synthesis.json'}")


if __name__ == "__main__":
    main(sys.argv[1:])

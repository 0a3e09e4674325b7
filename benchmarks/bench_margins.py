"""Benchmark: the cost of the delay and rate margins (synth.deploy.sampled_exact.delay_rate_margins).

    nice -n 10 python benchmarks/bench_margins.py [--out benchmarks/results/margins.json]

Designs: the winners of the README's main job (problems/rfsea_icra2020.yaml, 1 kHz with one
sample of delay, synthesised here) and the three designs of problems/rfsea_1khz.yaml (1 N s/m
of single-sinusoid margin enforced; gains as recorded in tests/test_sampled_exact.py).  For
each: the proved margins, the numeric failure estimates, the number of exact proofs and the
wall and CPU seconds of the margins alone (the synthesis is not counted).  Prints a table and
writes JSON.
"""
from __future__ import annotations

import argparse
import json
import platform
import os
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from synth.deploy.sampled_exact import delay_rate_margins
from synth.model.core import Design, Gains, Structure
from synth.spec.problem import load_spec
from synth.synthesis.synthesize import synthesize

ROOT = Path(__file__).resolve().parents[1]
KHZ = {  # tests/test_sampled_exact.py (rfsea_1khz.yaml designs at 3405ea8)
    "dobt/proposed": dict(K_p=0.10000000202352388, K_d=0.031667824747780474, f_dob_hz=100.0,
                          K_imp=168629.17919209198),
    "none/proposed": dict(K_p=7.2334445864589005, K_d=0.1, f_dob_hz=50.0, K_imp=145168.2486287338),
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "margins.json")
    ap.add_argument("--limit", type=int, default=None, help="at most this many main-job designs")
    args = ap.parse_args(argv)
    spec = load_spec(ROOT / "problems" / "rfsea_icra2020.yaml")
    fs, d0, req = spec.export.sample_rate_hz, spec.export.delay_samples, spec.safety.margin
    designs = []
    seen = set()
    for r in synthesize(spec).results:
        if r.status == "certified" and r.sampled is not None and r.sampled.passive \
                and r.structure.key not in seen:
            seen.add(r.structure.key)
            designs.append((f"main job {r.structure.label}", r.design, fs, d0, req))
    designs = designs[:args.limit] if args.limit else designs
    plant = load_spec(ROOT / "problems" / "rfsea_1khz.yaml").plant_model
    for label, g in KHZ.items():
        arch, ff = label.split("/")
        designs.append((f"rfsea_1khz {label}", Design(plant, Structure(arch, ff), Gains(**g)),
                        1000.0, 1, 0.0))
    rows = []
    for name, d, f, dl, rm in designs:
        c0, t0 = time.process_time(), time.perf_counter()
        m = delay_rate_margins(d, f, dl, rm)
        rows.append({"design": name, "wall_s": time.perf_counter() - t0,
                     "cpu_s": time.process_time() - c0, **m.to_dict()})
        print(f"{name}: {rows[-1]['wall_s']:.1f} s", flush=True)
    t = Table(title=f"delay and rate margins (proved at; numeric failure), load port, "
                    f"spec point {fs:g} Hz / {d0}")
    for col in ("design", "max delay [samples]", "fails", "extra delay [us]", "fails near",
                "min rate [Hz]", "fails near", "proofs", "wall [s]", "CPU [s]"):
        t.add_column(col, justify="right")

    def f6(x, k=1.0):
        return "not proved" if x is None else f"{x * k:.5g}"

    for r in rows:
        t.add_row(r["design"], f6(r["max_delay_samples"]), f6(r["max_delay_samples_fail"]),
                  f6(r["extra_delay_s"], 1e6), f6(r["extra_delay_fail_s"], 1e6),
                  f6(r["min_sample_rate_hz"]), f6(r["min_sample_rate_fail_hz"]),
                  str(r["proofs"]), f"{r['wall_s']:.1f}", f"{r['cpu_s']:.1f}")
    Console().print(t)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({
        "benchmark": "bench_margins", "python": platform.python_version(),
        "machine": platform.machine(), "cpus": os.cpu_count(),
        "load_average_at_end": os.getloadavg(), "rows": rows}, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark: start-up time of ``import synth``, ``synth --help`` and ``synth check --help``.

    python benchmarks/bench_startup.py [--runs 7] [--out benchmarks/results/startup.json]

Each command runs in a fresh interpreter (subprocess, wall clock, median of ``--runs``
runs after one warm-up run) next to ``import numpy`` measured in the same run, so a busy
machine shows up in the reference as well.  Also lists which heavy modules (sympy,
scipy.optimize, cvxpy, matplotlib, casadi) ``import synth`` loads.  Targets on a quiet
machine (issue 10): ``import synth`` <= 0.25 s, ``synth --help`` <= 0.5 s.  Prints a
table and writes JSON.
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
CASES = [("import numpy", [PY, "-c", "import numpy"]),
         ("import synth", [PY, "-c", "import synth"]),
         ("synth --help", [PY, "-m", "synth", "--help"]),
         ("synth check --help", [PY, "-m", "synth", "check", "--help"])]
HEAVY = ("sympy", "scipy.optimize", "cvxpy", "matplotlib", "casadi")
TARGETS_S = {"import synth": 0.25, "synth --help": 0.5}   # issue 10, on a quiet machine


def _time(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    return time.perf_counter() - t0


def heavy_loaded() -> list[str]:
    """The modules of HEAVY that ``import synth`` leaves in sys.modules."""
    code = ("import sys, synth; print(' '.join(m for m in %r if m in sys.modules))" % (HEAVY,))
    res = subprocess.run([PY, "-c", code], check=True, capture_output=True, text=True, cwd=ROOT)
    return res.stdout.split()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "startup.json")
    args = ap.parse_args(argv)
    rows = []
    for name, cmd in CASES:
        _time(cmd)                                   # warm-up: byte-code and file caches
        ts = [_time(cmd) for _ in range(args.runs)]
        rows.append({"command": name, "median_s": statistics.median(ts), "min_s": min(ts),
                     "max_s": max(ts), "runs": args.runs})
    ref = rows[0]["median_s"]
    t = Table(title=f"start-up time (median of {args.runs} runs, fresh interpreter each)")
    for col in ("command", "median (s)", "min (s)", "max (s)", "x import numpy", "target (s)"):
        t.add_column(col, justify="right")
    for r in rows:
        r["ratio_to_numpy"] = r["median_s"] / ref
        target = TARGETS_S.get(r["command"])
        r["target_s"] = target
        r["meets_target"] = None if target is None else r["median_s"] <= target
        t.add_row(r["command"], f"{r['median_s']:.3f}", f"{r['min_s']:.3f}", f"{r['max_s']:.3f}",
                  f"{r['ratio_to_numpy']:.1f}",
                  "-" if target is None else f"{target:g} ({'met' if r['meets_target'] else 'NOT met'})")
    Console(width=120).print(t)
    heavy = heavy_loaded()
    print("heavy modules loaded by `import synth`: " + (", ".join(heavy) or "none"))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"rows": rows, "heavy_modules_after_import_synth": heavy,
                                    "machine": {"python": platform.python_version(),
                                                "platform": platform.platform()}}, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

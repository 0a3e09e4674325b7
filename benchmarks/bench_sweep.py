"""Benchmark: ``synth sweep`` throughput on Dask, its scaling, a 1,000-candidate sweep end
to end, peak memory per worker, and Dask's own per-task overhead.

    nice -n 10 python benchmarks/bench_sweep.py [--candidates 1000] [--small 16]
                                                [--out benchmarks/results/sweep.json]

The spec is a cheap one (say so when quoting the numbers): the paper's RFSEA in
continuous time (problems/rfsea_icra2020_continuous.yaml), one structure (none/proposed),
``solver.starts: 2``; the candidates vary K, N and J_l.  Throughput is certified
syntheses per second of ``run_sweep`` on a LocalCluster of 1 and of 2 single-threaded
worker processes, after a warm-up task has imported synth on every worker; scaling
efficiency = throughput(2) / (2 throughput(1)).  The 1,000-candidate sweep is timed from
starting the cluster to the assembled Parquet file.  Peak memory is each worker's peak
resident set (getrusage in the task).  Dask's per-task overhead is the wall time per
no-op task of 2,000 submitted at once.  The load average is recorded: on a shared machine
the scaling measures the machine as much as synth.  Prints a table and writes JSON.
"""
from __future__ import annotations

import argparse
import copy
import json
import logging
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import yaml
from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "problems" / "rfsea_icra2020_continuous.yaml"
STRUCTURE = ("none", "proposed")


def spec_file(d: Path, n: int) -> Path:
    """A sweep of about ``n`` candidates (K x N x J_l grids) around the paper's RFSEA."""
    spec = yaml.safe_load(BASE.read_text())
    spec["name"] = f"bench-sweep-{n}"
    spec["controller"] = {**spec["controller"], "architecture": STRUCTURE[0],
                          "feedforward": STRUCTURE[1]}
    spec["solver"] = {"starts": 2}
    k, nn, jl = _grid(n)
    p = spec["plant"]
    spec["sweep"] = {"plant": {
        "K": [p["K"] * (0.5 + 1.5 * i / max(k - 1, 1)) for i in range(k)],
        "N": [p["N"] * (0.5 + 1.5 * i / max(nn - 1, 1)) for i in range(nn)],
        "J_l": [p["J_l"] * (0.5 + 1.5 * i / max(jl - 1, 1)) for i in range(jl)]}}
    path = d / f"bench_{n}.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def _grid(n: int) -> tuple[int, int, int]:
    if n == 1000:
        return 10, 10, 10
    k = max(1, round(n ** (1 / 2)))
    return k, max(1, n // k), 1


def _cluster(workers: int):
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    return cluster, Client(cluster)


def _warm():
    import synth.synthesis.synthesize  # noqa: F401
    import synth.certification.metrics  # noqa: F401
    return os.getpid()


def _noop(i):
    return i


def throughput(d: Path, n: int, workers: int) -> dict:
    from synth.sweep.plan import load_plan
    from synth.sweep.run import run_sweep

    plan = load_plan(spec_file(d, n))
    cluster, client = _cluster(workers)
    try:
        client.run(_warm)
        s = run_sweep(plan, d / f"tp_{workers}_{n}.parquet", client)
    finally:
        client.close()
        cluster.close()
    return {"workers": workers, "candidates": s.candidates, "certified": s.certified,
            "errors": s.errors, "seconds": s.seconds,
            "certified_per_s": s.certified / s.seconds,
            "task_seconds_mean": statistics.fmean(s.task_seconds),
            "task_seconds_median": statistics.median(s.task_seconds),
            "peak_rss_mb": s.peak_rss_mb}


def dask_overhead(workers: int, tasks: int = 2000) -> dict:
    cluster, client = _cluster(workers)
    try:
        client.gather(client.map(_noop, range(50), pure=False))   # warm-up
        t0 = time.perf_counter()
        client.gather(client.map(_noop, range(tasks), pure=False))
        dt = time.perf_counter() - t0
    finally:
        client.close()
        cluster.close()
    return {"workers": workers, "tasks": tasks, "seconds": dt, "per_task_ms": 1e3 * dt / tasks}


def end_to_end(d: Path, n: int, workers: int) -> dict:
    from synth.sweep.plan import load_plan
    from synth.sweep.run import run_sweep

    t0 = time.perf_counter()
    cluster, client = _cluster(workers)
    try:
        plan = load_plan(spec_file(d, n))
        s = run_sweep(plan, d / f"e2e_{n}.parquet", client)
    finally:
        client.close()
        cluster.close()
    total = time.perf_counter() - t0
    return {"workers": workers, "candidates": s.candidates, "rows": s.rows,
            "certified": s.certified, "errors": s.errors, "seconds_end_to_end": total,
            "seconds_run_sweep": s.seconds, "certified_per_s": s.certified / total,
            "task_seconds_mean": statistics.fmean(s.task_seconds),
            "peak_rss_mb": s.peak_rss_mb}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--candidates", type=int, default=1000)
    ap.add_argument("--small", type=int, default=16, help="candidates of the throughput runs")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "sweep.json")
    args = ap.parse_args(argv)
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        tp = {w: throughput(d, args.small, w) for w in (1, 2)}
        ov = dask_overhead(2)
        e2e = end_to_end(d, args.candidates, 2)
    load1 = os.getloadavg()
    eff = tp[2]["certified_per_s"] / (2 * tp[1]["certified_per_s"])
    doc = {"spec": f"{BASE.relative_to(ROOT)} (continuous), structure {'/'.join(STRUCTURE)}, "
                   "solver.starts 2, K x N x J_l grids",
           "cores": os.cpu_count(), "python": platform.python_version(),
           "load_average_before": load0, "load_average_after": load1,
           "throughput": {str(w): v for w, v in tp.items()}, "scaling_efficiency_2": eff,
           "dask_overhead": ov, "end_to_end": e2e}
    t = Table(title=f"synth sweep benchmark ({doc['spec']}); load average {load0[0]:.1f} -> {load1[0]:.1f}")
    for c in ("measurement", "value"):
        t.add_column(c, justify="right" if c == "value" else "left")
    for w in (1, 2):
        t.add_row(f"throughput, {w} worker(s), {tp[w]['candidates']} candidates",
                  f"{tp[w]['certified_per_s']:.3f} certified syntheses/s")
        t.add_row(f"  mean task seconds, {w} worker(s)", f"{tp[w]['task_seconds_mean']:.3f} s")
    t.add_row("scaling efficiency, 2 workers", f"{eff:.2f}")
    t.add_row("Dask per-task overhead (no-op, 2 workers)", f"{ov['per_task_ms']:.2f} ms")
    t.add_row(f"{e2e['candidates']}-candidate sweep end to end, 2 workers",
              f"{e2e['seconds_end_to_end']:.1f} s ({e2e['certified']} certified, {e2e['errors']} error)")
    peak = max(e2e["peak_rss_mb"].values()) if e2e["peak_rss_mb"] else float("nan")
    t.add_row("peak memory per worker (largest)", f"{peak:.0f} MB")
    Console(width=120).print(t)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

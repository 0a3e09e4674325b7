"""Benchmark: time and size of ``synth report`` (synth.report.html.build_report), per stage.

    nice -n 10 python benchmarks/bench_report.py [--out benchmarks/results/report.json]

Cases: problems/rotary_example.yaml (one design), one structure (dobt/proposed) of
problems/rfsea_fixed.yaml, and all nine structures of problems/rfsea_fixed.yaml
(``--all``; minutes).  Wall clock of the certificates stage (continuous + exact
sampled-data) and of the simulations-and-figures stage, HTML size.  No target: the
issue asks for progress on stages over about 2 s, which these times show are needed.
Prints a table and writes JSON.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import yaml
from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).resolve().parents[1]


def one_structure(tmp: Path) -> Path:
    d = yaml.safe_load((ROOT / "problems" / "rfsea_fixed.yaml").read_text())
    d["name"] = "rfsea-fixed-dobt-proposed"
    d["controller"]["architecture"], d["controller"]["feedforward"] = ["dobt"], ["proposed"]
    p = tmp / "rfsea_one.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def run(name: str, spec: Path) -> dict:
    from synth.report.html import build_report
    from synth.spec.problem import load_spec

    marks = {}
    t0 = time.perf_counter()

    def progress(stage, done, total):
        marks.setdefault(stage, [time.perf_counter(), None])
        if done == total:
            marks[stage][1] = time.perf_counter()

    r = build_report(load_spec(spec), progress=progress)
    total = time.perf_counter() - t0
    stages = {k: v[1] - v[0] for k, v in marks.items()}
    return {"case": name, "designs": len(r.results), "total_s": total, "stages_s": stages,
            "html_kB": len(r.html.encode()) / 1e3, "passive": r.passive}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "report.json")
    ap.add_argument("--all", action="store_true", help="also the nine-structure rfsea_fixed.yaml")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        cases = [("rotary_example.yaml", ROOT / "problems" / "rotary_example.yaml"),
                 ("rfsea_fixed.yaml, dobt/proposed", one_structure(Path(tmp)))]
        if args.all:
            cases.append(("rfsea_fixed.yaml, 9 structures", ROOT / "problems" / "rfsea_fixed.yaml"))
        rows = [run(n, p) for n, p in cases]
    t = Table(title="synth report: wall clock per stage")
    for c in ("case", "designs", "certificates [s]", "simulations and figures [s]", "total [s]",
              "HTML [kB]", "all asked passive"):
        t.add_column(c, justify="right")
    for r in rows:
        s = r["stages_s"]
        t.add_row(r["case"], str(r["designs"]), f"{s.get('certificates', 0):.1f}",
                  f"{s.get('simulations and figures', 0):.1f}", f"{r['total_s']:.1f}",
                  f"{r['html_kB']:.0f}", "yes" if r["passive"] else "no")
    Console(width=160).print(t)
    doc = {"rows": rows, "machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                                     "load_1min": os.getloadavg()[0]}}
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark: what certification at the rate costs in stiffness, and in time.

    python benchmarks/bench_sampled_cost.py [--out benchmarks/results/sampled_cost.json]

On the paper's problem (problems/rfsea_icra2020_continuous.yaml, load port, rendered
stiffness) it synthesises every structure in continuous time and then at 1 kHz with one
sample of delay, 4 kHz with none and 500 Hz with two (the spec's export section; synthesis
enforces the sampled-data condition and backs K_imp off until the exact sampled-data
certificate proves the port passive).  The table gives the rendered stiffness over K of
each, the ratio to the continuous optimum, the proved exact sampled-data margin and the
seconds per structure.  Prints a table and writes JSON.
"""
from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from synth.spec.problem import load_spec, spec_from_dict
from synth.synthesis.synthesize import synthesize

ROOT = Path(__file__).resolve().parents[1]
RATES = [(1000.0, 1), (4000.0, 0), (500.0, 2)]


def _spec_at(base, rate):
    data = base.model_dump(exclude={"source_hash"})
    for k in ("K_p", "K_d", "f_dob_hz", "K_imp", "B_imp"):
        b = data["controller"][k]
        data["controller"][k] = [b["lo"], b["hi"]] if b["lo"] != b["hi"] else b["lo"]
    data["export"] = ({"sample_rate_hz": rate[0], "delay_samples": rate[1]} if rate else {})
    if not rate:
        data.pop("export")
    return spec_from_dict(data)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "sampled_cost.json")
    args = ap.parse_args(argv)
    base = load_spec(ROOT / "problems" / "rfsea_icra2020_continuous.yaml")
    runs = {}
    for rate in [None] + RATES:
        t0 = time.perf_counter()
        res = synthesize(_spec_at(base, rate))
        runs["continuous" if rate is None else f"{rate[0]:g} Hz / {rate[1]}"] = (
            res, time.perf_counter() - t0)
    cont = {r.structure.label: r for r in runs["continuous"][0].results}
    rows = []
    for name, (res, secs) in runs.items():
        for r in res.results:
            c = cont[r.structure.label]
            ok = r.status == "certified"
            rows.append({
                "rate": name, "structure": r.structure.label, "status": r.status,
                "rendered_ratio": r.rendered_ratio if ok else None,
                "ratio_to_continuous": (r.rendered_stiffness / c.rendered_stiffness
                                        if ok and c.status == "certified" else None),
                "exact_sampled_margin": (r.sampled.margin if ok and r.sampled is not None
                                         else None),
                "exact_sampled_verdict": (r.sampled.verdict if r.sampled is not None else None),
                "seconds": r.seconds, "message": r.message})
        runs[name] = secs
    t = Table(title="stiffness certified at the rate against the continuous optimum "
                    "(paper plant, load port)")
    for col in ("rate", "structure", "status", "rendered/K", "x continuous", "exact margin",
                "s"):
        t.add_column(col, justify="right")
    for row in rows:
        def f(v, fmt):
            return "-" if v is None else format(v, fmt)
        t.add_row(row["rate"], row["structure"], row["status"], f(row["rendered_ratio"], ".4f"),
                  f(row["ratio_to_continuous"], ".5f"), f(row["exact_sampled_margin"], ".4g"),
                  f"{row['seconds']:.2f}")
    Console(width=140).print(t)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"machine": platform.platform(), "python": platform.python_version(),
                                    "total_seconds": runs, "rows": rows}, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

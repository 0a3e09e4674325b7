"""Benchmark: the ball-arithmetic proof of synth.deploy.sampled_exact, per Taylor order,
number of proof aliases and initial theta boxes (TAYLOR_ORDER, PROOF_ALIASES, PROOF_BOXES).

    python benchmarks/bench_sampled_proof.py [--gains DIR] [--settings 5:8:256,7:4:64,...]
                                             [--out benchmarks/results/sampled_proof.json]

Designs: the nine of the README's main job (``synth synthesize problems/rfsea_icra2020.yaml``,
1 kHz, one sample of delay, load port, required margin 0; or the gain files of ``--gains
DIR`` written by that command) and the nine fixed designs of problems/rfsea_fixed.yaml at
the same rate.  For every (order, aliases) setting the proof ``_prove`` is run on each design
whose certificate attempts one (numeric margin >= 0, both loops proved stable); a setting
is ``order:aliases[:initial boxes]`` (default boxes: PROOF_BOXES); the table
gives theta boxes and CPU seconds (``time.process_time``: the machine is shared) per
design and in total, and whether every proof that succeeds with the module's constants
succeeds with the setting.  Then the whole certificate (``sampled_certificate``) per design
with the module's constants: verdict, boxes, CPU seconds.  Prints tables, writes JSON.
"""
from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from synth.certification import check as continuous
from synth.deploy import sampled_exact as se
from synth.spec.problem import load_spec

ROOT = Path(__file__).resolve().parents[1]
FS, DELAY = 1000.0, 1
DEFAULT_SETTINGS = "5:8:256,7:4:256,7:2:64,7:3:64,7:4:64,7:6:64,6:4:64,8:4:64,7:4:32,7:4:128"


def _designs(gains_dir):
    out = {}
    if gains_dir is not None:
        from synth.deploy.gainfile import gain_files, read_gain_file

        for p in gain_files([gains_dir]):
            d = read_gain_file(p).design
            out[f"main {d.structure.label}"] = d
    else:
        from synth.synthesis.synthesize import synthesize

        for r in synthesize(load_spec(ROOT / "problems" / "rfsea_icra2020.yaml")).results:
            if r.design is not None:
                out.setdefault(f"main {r.structure.label}", r.design)
    for r in continuous.check(load_spec(ROOT / "problems" / "rfsea_fixed.yaml")):
        out[f"fixed {r.structure.label}"] = r.design
    return out


def _attempted(d) -> bool:
    m, _ = se.numeric_margin(d, FS, DELAY, "load")
    return (m >= 0 and se.sampled_stability(d, FS, DELAY, free=False)[0] is True
            and se.sampled_stability(d, FS, DELAY, free=True)[0] is True)


def _run(d, order, aliases, boxes=None):
    loop = se._Loop(d, FS, DELAY, "load")
    t0 = time.process_time()
    ok, boxes, _ = se._prove(loop, 0.0, aliases, boxes=boxes or se.PROOF_BOXES, order=order)
    return {"proved": ok, "boxes": boxes, "cpu_s": round(time.process_time() - t0, 3)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gains", type=Path, default=None)
    ap.add_argument("--settings", default=DEFAULT_SETTINGS, help="order:aliases,...")
    ap.add_argument("--out", type=Path,
                    default=ROOT / "benchmarks" / "results" / "sampled_proof.json")
    args = ap.parse_args(argv)
    designs = _designs(args.gains)
    proved = {k: d for k, d in designs.items() if _attempted(d)}
    settings = [tuple(int(x) for x in s.split(":")) for s in args.settings.split(",")]
    runs = {":".join(map(str, st)): {k: _run(d, *st) for k, d in proved.items()}
            for st in settings}
    con = Console(width=240)
    tab = Table(title="proof per (Taylor order : proof aliases : initial boxes): boxes / CPU s")
    tab.add_column("design")
    for s in runs:
        tab.add_column(s, justify="right")
    for k in proved:
        tab.add_row(k, *[f"{'' if r[k]['proved'] else 'FAIL '}{r[k]['boxes']} / "
                         f"{r[k]['cpu_s']:.2f}" for r in runs.values()])
    tab.add_row("total", *[f"{sum(v['boxes'] for v in r.values())} / "
                           f"{sum(v['cpu_s'] for v in r.values()):.1f}" for r in runs.values()])
    con.print(tab)
    certs = {}
    for k, d in designs.items():
        se.sampled_certificate.cache_clear()
        t0 = time.process_time()
        c = se.sampled_certificate(d, FS, DELAY, "load", 0.0)
        certs[k] = {"verdict": c.verdict, "boxes": c.proof_boxes, "margin": c.margin,
                    "cpu_s": round(time.process_time() - t0, 3)}
    tab = Table(title=f"sampled_certificate (order {se.TAYLOR_ORDER}, "
                      f"|n| <= {se.PROOF_ALIASES})")
    for c in ("design", "verdict", "boxes", "CPU s", "margin"):
        tab.add_column(c)
    for k, c in certs.items():
        tab.add_row(k, c["verdict"], str(c["boxes"]), f"{c['cpu_s']:.2f}", f"{c['margin']:.4g}")
    con.print(tab)
    doc = {"machine": platform.machine(), "python": platform.python_version(),
           "designs": (f"gain files in {args.gains}" if args.gains else
                       "synthesised from problems/rfsea_icra2020.yaml") +
                      " and the fixed designs of problems/rfsea_fixed.yaml",
           "constants": {"TAYLOR_ORDER": se.TAYLOR_ORDER, "PROOF_ALIASES": se.PROOF_ALIASES,
                         "PROOF_BOXES": se.PROOF_BOXES},
           "proof_runs": runs, "certificates": certs}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

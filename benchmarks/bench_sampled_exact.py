"""Benchmark: the exact sampled-data certificate (synth.deploy.sampled_exact).

    python benchmarks/bench_sampled_exact.py [--repeat 3] [--random 12] [--seed 11]
                                             [--out benchmarks/results/sampled_exact.json]

* cost per design (best of ``--repeat``): the numeric margin, the two stability tests, the
  ball-arithmetic proof and the whole certificate, on the designs ``synth synthesize`` writes
  for problems/rfsea_1khz.yaml (1 kHz, 1 delay) and problems/rfsea_icra2020_continuous.yaml (same rate);
  target 50 ms per design;
* the exact margin against the single-sinusoid margin of synth.deploy.discrete.discrete_check;
* brute-force convergence: lambda_min of the (2N+1)-alias section at the worst frequency;
* FP/FN against simulation: ``--random`` designs around the rfsea_1khz optima, each put 0.1
  N s/m on either side of the exact boundary by shifting B_l (which moves the load-port
  margin one for one and leaves the loop alone); the runtime controller is driven against
  the exact continuous plant (``simulate_port_power``) by the worst 33-tone input of the
  alias section (w, w_s - w, w_s + w, ...; w on the 1/4 Hz grid) and by 2 random-phase
  pairs (w, w_s - w).  FP: a
  certified design with net energy out; FN: a design past the boundary where no input
  showed energy out.

Prints tables and writes the JSON document.
"""
from __future__ import annotations

import argparse
from dataclasses import replace
import json
import math
import os
import platform
import time
import warnings
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from synth.deploy import sampled_exact as se
from synth.deploy.discrete import discrete_check
from synth.spec.problem import load_spec
from synth.synthesis.synthesize import synthesize

ROOT = Path(__file__).resolve().parents[1]
FS, DELAY = 1000.0, 1
TARGET_S = 0.05
WINDOW_S = 4.0          # simulation averaging window: tones on a 0.25 Hz grid
TONE_ALIASES = 16       # worst input: the 33-alias section (w, w_s - w, w_s + w, ...)


def best_of(n, fn):
    best, out = float("inf"), None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def designs(spec_path):
    res = synthesize(load_spec(spec_path))
    seen, out = set(), []
    for r in res.results:
        if r.design is None or r.structure.key in seen:
            continue
        seen.add(r.structure.key)
        out.append(r.design)
    return out


def worst_tones(d, w_worst, n_alias=TONE_ALIASES):
    """The worst input of the (2N+1)-alias section on the 1/WINDOW_S Hz grid near w_worst."""
    step = 2 * math.pi / WINDOW_S
    cands = [step * (round(w_worst / step) + k) for k in range(-3, 4)]
    best = None
    for w in cands:
        if w <= 0:
            continue
        M = se.truncated_operator(d, FS, DELAY, w, n_alias)
        lam, vec = np.linalg.eigh(0.5 * (M + M.conj().T))
        if best is None or lam[0] < best[0]:
            best = (lam[0], w, vec[:, 0])
    lam, w, V = best
    return w + np.arange(-n_alias, n_alias + 1) * 2 * math.pi * FS, V, 0.5 * lam


def fpfn(rng, base, n):
    rows = []
    ws = 2 * math.pi * FS
    tries = 0
    while len(rows) < 2 * n and tries < 10 * n:
        tries += 1
        d0 = base[len(rows) // 2 % len(base)]
        g = d0.gains
        gains = dict(K_imp=g.K_imp * rng.uniform(0.8, 1.05),
                     K_p=min(10, g.K_p * rng.uniform(0.7, 1.3)), K_d=g.K_d * rng.uniform(0.8, 1.0))
        if d0.structure.architecture != "none":
            gains["f_dob_hz"] = float(np.clip(g.f_dob_hz * rng.uniform(0.5, 1.0), 10, 100))
        d = d0.with_gains(**gains)
        if not max(se.sampled_stability(d, FS, DELAY, free=False)[1],
                   se.sampled_stability(d, FS, DELAY, free=True)[1]) < 1:
            continue
        m, w = se.numeric_margin(d, FS, DELAY)
        for delta in (0.1, -0.1):
            dd = replace(d, plant=replace(d.plant, B_l=d.plant.B_l - m + delta))
            cert = se.sampled_certificate(dd, FS, DELAY, prove=False)
            single = discrete_check(dd, FS, DELAY, warn=False)["load"].margin
            om, V, pred = worst_tones(dd, w)
            powers = [se.simulate_port_power(dd, FS, DELAY, om, V, window_s=WINDOW_S, nodes=96)]
            for _ in range(2):
                f = rng.integers(5, int(FS / 2) - 5) + 0.5 * rng.integers(0, 2)
                om2 = np.array([2 * math.pi * f, 2 * math.pi * f - ws])
                powers.append(se.simulate_port_power(dd, FS, DELAY, om2,
                                                     np.exp(1j * rng.uniform(0, 2 * math.pi, 2)),
                                                     window_s=WINDOW_S))
            rows.append({"structure": d.structure.label, "gains": gains, "B_l": dd.plant.B_l,
                         "exact_margin": cert.margin, "single_sinusoid_margin": single,
                         "numeric_verdict": cert.numeric_verdict, "verdict": cert.verdict,
                         "worst_tone_power_pred_W": float(pred), "sim_power_W": powers,
                         "energy_out": bool(min(powers) < -1e-6)})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--random", type=int, default=12)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--out", type=Path,
                    default=ROOT / "benchmarks" / "results" / "sampled_exact.json")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    con = Console(width=150)
    cost = []
    khz = designs(ROOT / "problems" / "rfsea_1khz.yaml")
    paper = designs(ROOT / "problems" / "rfsea_icra2020_continuous.yaml")
    for src, ds in (("rfsea_1khz", khz), ("rfsea_icra2020_continuous", paper)):
        for d in ds:
            t_num, (m, w) = best_of(args.repeat, lambda: se.numeric_margin(d, FS, DELAY))
            t_st, _ = best_of(args.repeat, lambda: (se.sampled_stability(d, FS, DELAY, False),
                                                    se.sampled_stability(d, FS, DELAY, True)))
            t_all, cert = best_of(1, lambda: se.sampled_certificate(d, FS, DELAY))
            single = discrete_check(d, FS, DELAY, warn=False)["load"].margin
            cost.append({"spec": src, "structure": d.structure.label, "margin": m,
                         "worst_omega": w, "single_sinusoid_margin": single,
                         "verdict": cert.verdict, "proof_boxes": cert.proof_boxes,
                         "numeric_s": t_num, "stability_s": t_st, "certificate_s": t_all,
                         "max_pole_modulus_free": cert.max_pole_modulus_free})
    tab = Table(title=f"sampled-data certificate at {FS:g} Hz, {DELAY} delay (load port)")
    for c in ("spec", "structure", "single-sin. margin", "exact margin", "worst [rad/s]",
              "verdict", "boxes", "numeric [ms]", "stability [ms]", "certificate [s]"):
        tab.add_column(c)
    for r in cost:
        tab.add_row(r["spec"], r["structure"], f"{r['single_sinusoid_margin']:.4g}",
                    f"{r['margin']:.4g}", f"{r['worst_omega']:.4g}", r["verdict"],
                    str(r["proof_boxes"]), f"{1e3 * r['numeric_s']:.0f}",
                    f"{1e3 * r['stability_s']:.0f}", f"{r['certificate_s']:.2f}")
    con.print(tab)
    # brute-force convergence on the tightest rfsea_1khz design
    tight = min((r for r in cost if r["spec"] == "rfsea_1khz"), key=lambda r: r["margin"])
    d = next(x for x in khz if x.structure.label == tight["structure"])
    conv = [{"aliases": n, "lambda_min": se.brute_force_margin(d, FS, DELAY, n,
                                                               omega=tight["worst_omega"])[0]}
            for n in (4, 8, 16, 32, 64, 128, 256)]
    tab = Table(title=f"brute force, {tight['structure']} at {tight['worst_omega']:.5g} rad/s "
                      f"(exact {tight['margin']:.6f})")
    for c in ("2N+1 aliases", "lambda_min", "- exact"):
        tab.add_column(c)
    for r in conv:
        tab.add_row(str(2 * r["aliases"] + 1), f"{r['lambda_min']:.6f}",
                    f"{r['lambda_min'] - tight['margin']:.2e}")
    con.print(tab)
    rows = fpfn(np.random.default_rng(args.seed), khz, args.random)
    fp = sum(1 for r in rows if r["exact_margin"] >= 0 and r["energy_out"])
    fn = sum(1 for r in rows if r["exact_margin"] < 0 and not r["energy_out"])
    single_fp = sum(1 for r in rows if r["single_sinusoid_margin"] >= 0 and r["energy_out"])
    tab = Table(title="FP/FN against simulation (designs 0.1 N s/m either side of the boundary)")
    for c in ("structure", "exact margin", "single-sin.", "worst 33-tone pred [W]",
              "sim min power [W]", "energy out"):
        tab.add_column(c)
    for r in rows:
        tab.add_row(r["structure"], f"{r['exact_margin']:.3f}",
                    f"{r['single_sinusoid_margin']:.3f}",
                    f"{r['worst_tone_power_pred_W']:.4f}", f"{min(r['sim_power_W']):.4f}",
                    str(r["energy_out"]))
    con.print(tab)
    con.print(f"designs {len(rows)}: FP (certified, energy out) = {fp}, FN (past the boundary, "
              f"no energy out found) = {fn}; single-sinusoid check: {single_fp} certified "
              f"with energy out")
    numeric_ms = [1e3 * r["numeric_s"] for r in cost]
    doc = {"sample_rate_hz": FS, "delay_samples": DELAY, "target_s_per_design": TARGET_S,
           "cost": cost, "numeric_ms_median": float(np.median(numeric_ms)),
           "brute_force": {"structure": tight["structure"], "omega": tight["worst_omega"],
                           "exact": tight["margin"], "rows": conv},
           "fpfn": {"rows": rows, "fp": fp, "fn": fn, "single_sinusoid_fp": single_fp,
                    "window_s": WINDOW_S, "tones": 2 * TONE_ALIASES + 1, "seed": args.seed},
           "machine": {"python": platform.python_version(), "platform": platform.platform(),
                       "cpus": os.cpu_count()}}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1))
    con.print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

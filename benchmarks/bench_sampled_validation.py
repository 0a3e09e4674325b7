"""Benchmark: the exact sampled-data certificate against simulation, near its boundary.

    python benchmarks/bench_sampled_validation.py [--per-plant 3] [--seed 5]
        [--eps 1e-5 1e-4 1e-3 1e-2] [--out benchmarks/results/sampled_validation.json]

Issue 11, item 5.  For each plant (the paper's RFSEA of problems/rfsea_icra2020.yaml at its
1 kHz / 1 sample of delay, and two illustrative plants of other scales, below) and
``--per-plant`` random designs (structure drawn from STRUCTURES, K_p, K_d, f_dob
log-uniform in the paper's box), K_imp is bisected to the boundary K_b of the sampled-data
condition: the largest K_imp at which the sampled loop is stable with the load fixed and
free (numeric pole moduli) and the numeric exact margin (``numeric_margin``) is >= 0.  Then
for each eps in ``--eps`` two designs, K_imp = K_b (1 - eps) ("inside") and K_b (1 + eps)
("past"), are certified (``sampled_certificate``, ball-arithmetic proof) and simulated:
the deployed runtime controller (``controller_from_design``) against the exact continuous
plant at the load port, from rest, energy in closed form (``synth.sim.port_energy``).

Inputs (unit-norm alias vectors [m/s], the global phase chosen so that theta_l = int v
has no constant part, ``no_offset``):

* ``worst``: the eigenvector of lambda_min of the Hermitian part of the (2N+1)-alias section
  of the lifted operator (``truncated_operator``) at the theta, among the certificate's
  worst frequency and a 40-point log grid, where the N = ``--aliases`` section is lowest,
  with theta >= 16 pi / ``--max-duration`` (8 periods in the longest run); N raised x4,
  x12 while the section is not negative.  Tones w + n w_s, |n| <= N (w_s - w is the alias
  n = -1 with the opposite sign);
* ``random``: ``--random-inputs`` multi-sines on the aliases |n| <= 2 of a random w in
  (0.02, 0.48) w_s, complex Gaussian amplitudes (random phases).

Each run lasts ``--duration`` s (at least 8 periods of theta); an input whose predicted
mean power is negative but showed no energy out is run again 4x longer, up to
``--max-duration``; if still none, ``extrapolated_energy_out_s`` is when the cycle minima
of E, falling at the predicted rate, would reach 0.

Verdicts: FP = proved passive but ``min_t E(t) < -tolerance`` under some input
(must be 0); FN = proved not passive but no input gave net energy out (expected near the
boundary, docs/sampled-data.md explains them).  ``--from-json FILE`` re-prints the tables
of a results file (and recomputes its summary from its rows).  Prints the tables and writes the JSON document.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # 5x5 expm: thread start-up dominates
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from synth.deploy import sampled_exact as se  # noqa: E402
from synth.deploy.discrete import discrete_check  # noqa: E402
from synth.model.core import Design, Gains, Plant, Structure  # noqa: E402
from synth.sim.port_energy import TOLERANCE_REL, port_energy  # noqa: E402
from synth.spec.problem import load_spec  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

# Spring coordinates (docs/model.md).  The two other plants are ILLUSTRATIVE values
# (plausible orders of magnitude, not a datasheet):
#  rotary: a 1:100 geared rotary SEA, K in N m/rad, inertias in kg m^2, B in N m s/rad,
#          N = 1/100 rad/rad; 2 kHz, 1 sample of delay;
#  ballscrew: a stiff linear ball-screw SEA, 10 mm lead (N = 0.01/(2 pi) m/rad), a
#          2e6 N/m spring, a 20 kg load; 4 kHz, 1 sample of delay.
PLANTS = {
    "rfsea (paper)": dict(spec="problems/rfsea_icra2020.yaml"),
    "rotary (illustrative)": dict(plant=dict(J_m=5e-6, B_m=2e-5, J_l=0.05, B_l=0.5, K=300.0,
                                             N=0.01), fs=2000.0, delay=1),
    "ballscrew (illustrative)": dict(plant=dict(J_m=1e-3, B_m=5e-3, J_l=20.0, B_l=400.0,
                                                K=2e6, N=0.01 / (2 * math.pi)),
                                     fs=4000.0, delay=1),
}
STRUCTURES = [("none", "proposed"), ("dobm", "zero"), ("dobm", "proposed"),
              ("dobt", "original"), ("dobt", "proposed")]


def plant_of(entry):
    if "spec" in entry:
        spec = load_spec(ROOT / entry["spec"])
        return (spec.plant.to_plant(), float(spec.export.sample_rate_hz),
                int(spec.export.delay_samples))
    return Plant(**entry["plant"]), entry["fs"], entry["delay"]


def ok_at(d, fs, delay):
    """(stable and numeric margin >= 0, margin, worst omega); numeric."""
    rho = max(se.sampled_stability(d, fs, delay, free=False)[1],
              se.sampled_stability(d, fs, delay, free=True)[1])
    if not rho < 1.0:
        return False, -math.inf, math.nan
    m, w = se.numeric_margin(d, fs, delay)
    return m >= 0, m, w


def boundary(d0, fs, delay, rel=1e-7):
    """Largest K_imp (bisection, relative ``rel``) with ``ok_at``, above a passive grid
    point; None if no grid point is passive or all are.  Also says which test failed
    just above it ('margin' or 'stability')."""
    K = d0.plant.K
    grid = [0.0] + [K * f for f in (0.03, 0.1, 0.3, 1.0, 3.0, 10.0)]
    oks = [ok_at(d0.with_gains(K_imp=k), fs, delay)[0] for k in grid]
    if not any(oks) or all(oks):
        return None
    i = max(j for j, o in enumerate(oks) if o)
    if i == len(grid) - 1:
        return None
    lo, hi = grid[i], grid[i + 1]
    while hi - lo > rel * hi:
        mid = 0.5 * (lo + hi)
        if ok_at(d0.with_gains(K_imp=mid), fs, delay)[0]:
            lo = mid
        else:
            hi = mid
    st = ok_at(d0.with_gains(K_imp=hi), fs, delay)
    return lo, ("stability" if st[1] == -math.inf else "margin")


def section(d, fs, delay, omega, n_alias):
    """(lambda_min / 2, tones, unit eigenvector) of the (2N+1)-alias section at omega."""
    M = se.truncated_operator(d, fs, delay, omega, n_alias)
    lam, vec = np.linalg.eigh(0.5 * (M + M.conj().T))
    return (0.5 * float(lam[0]), omega + np.arange(-n_alias, n_alias + 1) * 2 * math.pi * fs,
            vec[:, 0])


def worst_input(d, fs, delay, omega_cert, n_alias, duration):
    """The worst alias input a run of at most ``duration`` can show: theta searched over
    the certificate's worst frequency and a log grid, both at least 8 periods per run
    (theta >= 16 pi / duration), with the (2N+1)-alias section; at the best theta, N is
    raised (x4, x12) until the section is negative (its lambda_min falls to the exact
    margin like 1/N).  Returns (tones, V, predicted mean power [W], N)."""
    ws = 2 * math.pi * fs
    lo = 16 * math.pi / duration
    cands = list(np.geomspace(lo, 0.5 * ws * (1 - 1e-9), 40))
    if math.isfinite(omega_cert) and omega_cert >= lo:
        cands.append(omega_cert)
    best = min(cands, key=lambda w: section(d, fs, delay, w, n_alias)[0])
    for n in (n_alias, 4 * n_alias, 12 * n_alias):
        pred, om, V = section(d, fs, delay, best, n)
        if pred < 0:
            break
    return om, no_offset(om, V), pred, n


def no_offset(om, V):
    """V times the unit phase that makes theta_l = int_0^t v have no constant part
    (``Re sum V_k/(j w_k) = 0``): a run from rest then starts at the centre of the
    rendered spring's swing instead of off it (the mean power, a quadratic form, is
    unchanged).  Otherwise the stored energy K_imp theta_l^2/2 never returns to 0 and
    hides a small net loss for minutes."""
    S = np.sum(V / (1j * om))
    return V if abs(S) == 0 else V * np.exp(1j * (0.5 * math.pi - np.angle(S)))


def random_input(rng, fs):
    ws = 2 * math.pi * fs
    w = rng.uniform(0.02, 0.48) * ws
    n = np.arange(-2, 3)
    V = rng.normal(size=5) + 1j * rng.normal(size=5)
    return w + n * ws, no_offset(w + n * ws, V / np.linalg.norm(V))


def run_design(d, fs, delay, args, rng):
    t0 = time.perf_counter()
    cert = se.sampled_certificate(d, fs, delay)
    t_cert = time.perf_counter() - t0
    single = discrete_check(d, fs, delay, warn=False)["load"].margin
    inputs = []
    w = cert.worst_omega
    om, V, pred, n_sec = worst_input(d, fs, delay, w, args.aliases, args.max_duration)
    inputs.append(("worst", om, V, pred))
    for _ in range(args.random_inputs):
        om2, V2 = random_input(rng, fs)
        inputs.append(("random", om2, V2, math.nan))
    sims = []
    t0 = time.perf_counter()
    for kind, om, V, pred in inputs:
        theta = abs(float(om[len(om) // 2]))
        T = min(max(args.duration, 16 * math.pi / theta), args.max_duration)   # >= 8 periods
        r = port_energy(d, fs, delay, om, V, T, window_s=0.25 * T)
        # a negative predicted mean power outlasts the start-up energy only after a while
        while not r.energy_out and pred < 0 and T < args.max_duration:
            T = min(4 * T, args.max_duration)
            r = port_energy(d, fs, delay, om, V, T, window_s=0.25 * T)
        t_out = math.nan
        if not r.energy_out and pred < 0:
            # the cycle minima of E fall at the predicted rate: time at which they reach 0
            tail = r.energy[-max(2, len(r.energy) // 10):]
            t_out = T + float(tail.min()) / -pred
        sims.append({"input": kind, "tones": len(om),
                     "section_aliases": n_sec if kind == "worst" else None, "omega_0": float(om[len(om) // 2]),
                     "predicted_mean_power_W": pred, "mean_power_last_W": r.mean_power_last,
                     "min_energy_J": r.min_energy, "t_min_s": r.t_min,
                     "tolerance_J": r.tolerance, "duration_s": T,
                     "extrapolated_energy_out_s": t_out,
                     "energy_out": r.energy_out})
    t_sim = time.perf_counter() - t0
    return {"verdict": cert.verdict, "numeric_verdict": cert.numeric_verdict,
            "exact_margin": cert.margin, "single_sinusoid_margin": single,
            "worst_omega": cert.worst_omega, "proof_boxes": cert.proof_boxes,
            "stable_load_fixed": cert.stable_load_fixed, "stable_load_free": cert.stable_load_free,
            "max_pole_modulus": max(cert.max_pole_modulus_fixed, cert.max_pole_modulus_free),
            "reason": cert.reason, "certificate_s": t_cert, "simulation_s": t_sim,
            "sims": sims, "energy_out": any(s["energy_out"] for s in sims)}


def summarise(rows, plants, eps_list):
    """FP/FN counts per plant and eps, with the range of exact margins on each side."""
    out = []
    for name in plants:
        for eps in eps_list:
            sel = [r for r in rows if r["plant"] == name and r["eps"] == eps]
            passive = [r for r in sel if r["verdict"] == "passive"]
            notp = [r for r in sel if r["verdict"] == "not passive"]
            fns = [r for r in notp if not r["energy_out"]]

            def span(side):
                m = [r["exact_margin"] for r in sel if r["side"] == side]
                return [min(m), max(m)] if m else None

            out.append({
                "plant": name, "eps": eps, "designs": len(sel),
                "margin_inside": span("inside"), "margin_past": span("past"),
                "proved_passive": len(passive),
                "fp": sum(r["energy_out"] for r in passive),
                "proved_not_passive": len(notp),
                "energy_out_found": sum(r["energy_out"] for r in notp),
                "fn": len(fns),
                # FN whose worst input (the alias section at the theta a run resolves) has
                # a nonnegative predicted mean power: the violation is outside what the
                # finite input can show (too low a frequency or too few aliases)
                "fn_section_nonnegative": sum(
                    1 for r in fns
                    if all(s["predicted_mean_power_W"] >= 0 for s in r["sims"]
                           if s["input"] == "worst")),
                # FN whose worst input has a negative predicted mean power: the run was too
                # short for the loss to outlast the start-up energy (extrapolated time)
                "fn_run_too_short": sum(
                    1 for r in fns
                    if any(s["predicted_mean_power_W"] < 0 for s in r["sims"]
                           if s["input"] == "worst")),
                "fn_extrapolated_energy_out_s": [
                    s.get("extrapolated_energy_out_s", math.nan) for r in fns for s in r["sims"]
                    if s["input"] == "worst" and s["predicted_mean_power_W"] < 0],
                "unknown": sum(r["verdict"] == "unknown" for r in sel)})
    return out


def report(con, rows, plants, eps_list):
    """Print the per-design and the FP/FN tables; return (summary, FP, FN)."""
    tab = Table(title="exact sampled-data certificate vs simulation (load port, from rest)")
    for c in ("plant", "structure", "eps", "side", "verdict", "exact margin", "single-sin.",
              "worst input: w [rad/s], tones, pred. [W]", "min E worst [J]",
              "min E random [J]", "tol [J]", "energy out"):
        tab.add_column(c)
    for r in rows:
        sw = [s for s in r["sims"] if s["input"] == "worst"]
        sr = [s for s in r["sims"] if s["input"] == "random"]
        w0 = sw[0]
        tab.add_row(r["plant"], r["structure"], f"{r['eps']:g}", r["side"], r["verdict"],
                    f"{r['exact_margin']:.3g}", f"{r['single_sinusoid_margin']:.3g}",
                    f"{w0['omega_0']:.4g}, {w0['tones']}, {w0['predicted_mean_power_W']:.3g}",
                    f"{min(s['min_energy_J'] for s in sw):.3g}",
                    f"{min(s['min_energy_J'] for s in sr):.3g}" if sr else "-",
                    f"{max(s['tolerance_J'] for s in r['sims']):.2g}", str(r["energy_out"]))
    con.print(tab)
    summary = summarise(rows, plants, eps_list)
    tab = Table(title="FP/FN (FP: proved passive, energy out; FN: proved not passive, "
                      "no energy out found)")
    for c in ("plant", "eps", "designs", "exact margin inside", "exact margin past",
              "proved passive", "FP", "proved not passive", "energy out", "FN",
              "FN, section >= 0", "FN, run too short (t_out [s])", "unknown"):
        tab.add_column(c)

    def rng_(m):
        return "-" if m is None else f"{m[0]:.3g} .. {m[1]:.3g}"

    for s in summary:
        tab.add_row(s["plant"], f"{s['eps']:g}", str(s["designs"]), rng_(s["margin_inside"]),
                    rng_(s["margin_past"]), str(s["proved_passive"]), str(s["fp"]),
                    str(s["proved_not_passive"]), str(s["energy_out_found"]), str(s["fn"]),
                    str(s["fn_section_nonnegative"]),
                    f"{s['fn_run_too_short']}" + (
                        " (" + ", ".join(f"{t:.3g}" for t in s["fn_extrapolated_energy_out_s"])
                        + ")" if s["fn_run_too_short"] else ""),
                    str(s["unknown"]))
    con.print(tab)
    fp = sum(s["fp"] for s in summary)
    fn = sum(s["fn"] for s in summary)
    con.print(f"designs {len(rows)}: FP = {fp} (must be 0), FN = {fn}")
    return summary, fp, fn


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-plant", type=int, default=3)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--eps", type=float, nargs="+", default=[1e-5, 1e-4, 1e-3, 1e-2])
    ap.add_argument("--aliases", type=int, default=16, help="worst input: 2N+1 tones")
    ap.add_argument("--random-inputs", type=int, default=2)
    ap.add_argument("--duration", type=float, default=4.0, help="simulated run [s]")
    ap.add_argument("--max-duration", type=float, default=128.0,
                    help="longest run [s] for an input of negative predicted power")
    ap.add_argument("--plants", nargs="+", default=list(PLANTS))
    ap.add_argument("--out", type=Path,
                    default=ROOT / "benchmarks" / "results" / "sampled_validation.json")
    ap.add_argument("--from-json", type=Path, default=None,
                    help="print the tables of a results file and exit (no computation)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    con = Console(width=190)
    if args.from_json is not None:
        doc = json.loads(args.from_json.read_text())
        doc["summary"], doc["fp"], doc["fn"] = report(con, doc["rows"], list(doc["plants"]),
                                                      doc["eps"])
        args.from_json.write_text(json.dumps(doc, indent=1))   # the summary, from the rows
        return
    rng = np.random.default_rng(args.seed)
    rows = []
    for name in args.plants:
        plant, fs, delay = plant_of(PLANTS[name])
        found, tries = 0, 0
        while found < args.per_plant and tries < 8 * args.per_plant:
            tries += 1
            arch, ff = STRUCTURES[rng.integers(len(STRUCTURES))]
            g = dict(K_p=float(10 ** rng.uniform(-1, 1)), K_d=float(10 ** rng.uniform(-2, -1)),
                     f_dob_hz=float(10 ** rng.uniform(1, 2)), K_imp=0.0)
            d0 = Design(plant, Structure(arch, ff), Gains(**g))
            b = boundary(d0, fs, delay)
            if b is None:
                continue
            found += 1
            K_b, kind = b
            for eps in args.eps:
                for side, fac in (("inside", 1 - eps), ("past", 1 + eps)):
                    d = d0.with_gains(K_imp=K_b * fac)
                    r = run_design(d, fs, delay, args, rng)
                    r.update({"plant": name, "sample_rate_hz": fs, "delay_samples": delay,
                              "structure": f"{arch}/{ff}", "gains": {**g, "K_imp": K_b * fac},
                              "K_boundary": K_b, "boundary_kind": kind, "eps": eps,
                              "side": side})
                    rows.append(r)
                    con.print(f"{name:26s} {arch}/{ff:9s} eps {eps:<6g} {side:6s} "
                              f"{r['verdict']:11s} margin {r['exact_margin']:+.3e} "
                              f"minE {min(s['min_energy_J'] for s in r['sims']):+.3e} "
                              f"out {r['energy_out']}  ({r['certificate_s']:.1f} s cert, "
                              f"{r['simulation_s']:.1f} s sim)")
    summary, fp, fn = report(con, rows, args.plants, args.eps)
    doc = {"command": "python benchmarks/bench_sampled_validation.py " + " ".join(
               f"--{k.replace('_', '-')} {' '.join(map(str, v)) if isinstance(v, list) else v}"
               for k, v in vars(args).items() if k not in ("out", "plants", "from_json")),
           "plants": {k: PLANTS[k] for k in args.plants}, "structures": STRUCTURES,
           "tolerance_rel": TOLERANCE_REL, "duration_s": args.duration,
           "aliases": args.aliases, "seed": args.seed, "eps": args.eps,
           "rows": rows, "summary": summary, "fp": fp, "fn": fn,
           "machine": {"python": platform.python_version(), "platform": platform.platform(),
                       "cpus": os.cpu_count()}}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1))
    con.print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

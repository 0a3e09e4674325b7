"""Robust certificate and robust synthesis over a plant set (docs/robust.md).

The issue's case (problems/robust_example.yaml): the paper plant with J_l in [3.5, 14] kg,
B_l in [50, 200] N s/m, K within +-20 %, B_m within +-50 %, the DOB's nominal J_m off by
+-30 %; and the same relative set on the illustrative rotary SEA
(problems/rotary_example.yaml, N m/rad), continuous time.

Per structure: the nominal-plant synthesis (synth.synthesis.synthesize on the midpoint
plant, continuous time: the stiffness without robustness), the robust synthesis (time,
stiffness, scenarios; its optimality bound and gap, whose time counts towards the
synthesis target), and the time of one robust certificate of the robust design (the
proof alone, ``tighten=0``; and with the tightened lower bound ``check`` reports).
Targets: <= 2 s per robust certificate, <= 20 s per structure for robust synthesis.

    nice -n 10 python benchmarks/bench_robust.py [--quick]

prints a table and writes benchmarks/results/robust.json.

    nice -n 10 python benchmarks/bench_robust.py --sampled-hz 1000 [--quick]

instead times the sampled-data certificate over the set
(synth.deploy.robust_sampled.robust_sampled_certify, the spec's margin, delay and time
limit) of each structure's robust design on problems/robust_example.yaml at that rate, and
writes benchmarks/results/robust_sampled.json.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import time


from synth.certification.robust import robust_certify
from synth.deploy.robust_sampled import robust_sampled_certify
from synth.spec.problem import parse_yaml_text, spec_from_dict
from synth.synthesis.robust import robust_synthesize_structure, with_robust_bound
from synth.synthesis.synthesize import synthesize

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "robust.json"
OUT_SAMPLED = ROOT / "benchmarks" / "results" / "robust_sampled.json"
CERT_TARGET_S, SYNTH_TARGET_S = 2.0, 20.0


def _rotary_set() -> dict:
    """The rotary example with the issue's relative set (J_l x [0.5, 2], B_l x [0.5, 2],
    K +-20 %, B_m +-50 %, nominal J_m +-30 %), continuous time, the example's gain box."""
    d = parse_yaml_text((ROOT / "problems" / "rotary_example.yaml").read_text())
    p = d["plant"]
    J_l, B_l, K, B_m, J_m = p["J_l"], p["B_l"], p["K"], p["B_m"], p["J_m"]
    p.update({"J_l": [0.5 * J_l, 2 * J_l], "B_l": [0.5 * B_l, 2 * B_l],
              "K": [0.8 * K, 1.2 * K], "B_m": [0.5 * B_m, 1.5 * B_m],
              "nominal": {"J_m": [0.7 * J_m, 1.3 * J_m]}})
    d["name"] = "rotary-robust"
    d["controller"].update({"architecture": ["none", "dobm", "dobt"],
                            "feedforward": ["zero", "proposed"], "K_p": [0.1, 10],
                            "K_d": [0.001, 0.1], "f_dob_hz": [5, 100], "K_imp": [0.0, 3000.0]})
    d.pop("export", None)
    return d


def _nominal(d: dict) -> dict:
    """The same spec with every interval at its midpoint (the nominal plant)."""
    n = json.loads(json.dumps(d))
    for k, v in list(n["plant"].items()):
        if isinstance(v, list):
            n["plant"][k] = 0.5 * (v[0] + v[1])
    for k, v in list(n["plant"].get("nominal", {}).items()):
        if isinstance(v, list):
            n["plant"]["nominal"][k] = 0.5 * (v[0] + v[1])
    n.pop("export", None)
    return n


def run_case(d: dict, quick: bool) -> list[dict]:
    spec = spec_from_dict(d)
    nominal = synthesize(spec_from_dict(_nominal(d)))
    by_key = {r.structure.key: r for r in nominal.results}
    rows, seen = [], set()
    for s in spec.controller.structures():
        if s.key in seen:
            continue
        seen.add(s.key)
        t0, c0 = time.perf_counter(), time.process_time()
        r = robust_synthesize_structure(spec, s)
        t_syn, c_syn = time.perf_counter() - t0, time.process_time() - c0
        c0 = time.process_time()
        r = with_robust_bound(spec, r)                 # what robust_synthesize returns
        c_bound = time.process_time() - c0
        t_cert = t_tight = c_cert = None
        verdict = None
        if r.design is not None:
            t0, c0 = time.perf_counter(), time.process_time()
            c = robust_certify(r.design, spec.plant_set, spec.safety.port, spec.safety.margin,
                               time_limit=spec.robust.time_limit_s)
            t_cert, c_cert = time.perf_counter() - t0, time.process_time() - c0
            verdict = c.verdict
            t_tight = r.certificate.seconds if r.certificate else None
        nom = by_key.get(s.key)
        nom_r = nom.rendered_stiffness if nom is not None and nom.status == "certified" else None
        K = spec.plant.K
        rows.append({
            "case": spec.name, "structure": s.label, "status": str(r.status),
            "nominal_rendered_ratio": None if nom_r is None else nom_r / K,
            "robust_rendered_ratio": r.rendered_stiffness / K if r.design else None,
            "robust_worst_rendered_ratio": r.worst_rendered_stiffness / K if r.design else None,
            "given_up_pct": (None if nom_r is None or r.design is None else
                             100.0 * (1 - r.rendered_stiffness / nom_r)),
            "synthesis_s": t_syn, "certificate_s": t_cert, "certificate_verdict": verdict,
            "synthesis_cpu_s": c_syn, "certificate_cpu_s": c_cert,
            "bound_cpu_s": c_bound if r.bound is not None else None,
            "synthesis_with_bound_cpu_s": c_syn + c_bound,
            "upper_bound_ratio": r.upper_bound / K if r.bound is not None else None,
            "gap": r.gap if r.bound is not None else None,
            "certificate_tightened_s": t_tight,
            "margin_lower_bound": r.certificate.margin_lower_bound if r.certificate else None,
            "worst_sampled_margin": r.certificate.worst_sampled_margin if r.certificate else None,
            "scenarios": len(r.scenarios), "rounds": r.rounds, "message": r.message,
            "unit": "N/m" if spec.plant.kind == "linear" else "N m/rad"})
        print(f"  {spec.name} {s.label}: {rows[-1]['status']}, synthesis {t_syn:.1f} s "
              f"({c_syn:.1f} s CPU), certificate {t_cert} s ({c_cert} s CPU)", flush=True)
        if quick:
            break
    return rows


def sampled_main(rate: float, quick: bool) -> None:
    """The sampled-data certificate over the set of each robust design at ``rate``."""
    d = parse_yaml_text((ROOT / "problems" / "robust_example.yaml").read_text())
    d["export"] = {"sample_rate_hz": rate, "delay_samples": 1}
    spec = spec_from_dict(d)
    rows = []
    for s in spec.controller.structures():
        r = robust_synthesize_structure(spec, s)
        row = {"structure": s.label, "status": str(r.status), "sample_rate_hz": rate}
        if r.design is not None:
            t0, c0 = time.perf_counter(), time.process_time()
            c = robust_sampled_certify(r.design, spec.plant_set, rate, 1, spec.safety.port,
                                       spec.safety.margin, time_limit=spec.robust.time_limit_s)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            row.update({k: v for k, v in c.to_dict().items() if k != "plant_set"})
            row.update(seconds=wall, cpu_s=cpu)
        rows.append(row)
        print(f"  {s.label}: {row.get('verdict', row['status'])} "
              f"{row.get('cpu_s', 0):.1f} CPU s", flush=True)
        if quick:
            break
    print(f"{'structure':<14} {'robust':<10} {'sampled over the set':<20} {'worst margin':>12} "
          f"{'at w':>9} {'boxes':>5} {'CPU s':>6} {'wall s':>6}")
    for r in rows:
        if "verdict" not in r:
            print(f"{r['structure']:<14} {r['status']:<10} -")
            continue
        wm = "-" if r["worst_margin"] is None else f"{r['worst_margin']:.4g}"
        wo = "-" if r["worst_omega"] is None else f"{r['worst_omega']:.4g}"
        print(f"{r['structure']:<14} {r['status']:<10} {r['verdict']:<20} {wm:>12} {wo:>9} "
              f"{r['boxes']:>5} {r['cpu_s']:>6.2f} {r['seconds']:>6.2f}")
    OUT_SAMPLED.parent.mkdir(parents=True, exist_ok=True)
    OUT_SAMPLED.write_text(json.dumps({"rows": rows, "quick": quick,
                                       "clock": "CPU and wall seconds of robust_sampled_certify"},
                                      indent=2) + "\n")
    print(f"wrote {OUT_SAMPLED.relative_to(ROOT)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one structure per case")
    ap.add_argument("--sampled-hz", type=float, default=None,
                    help="time the sampled-data certificate over the set at this rate instead")
    args = ap.parse_args()
    if args.sampled_hz is not None:
        sampled_main(args.sampled_hz, args.quick)
        return
    cases = [parse_yaml_text((ROOT / "problems" / "robust_example.yaml").read_text()), _rotary_set()]
    rows = []
    for d in cases:
        rows += run_case(d, args.quick)

    def f(v, p=".4f"):
        return "-" if v is None else format(v, p)
    head = (f"{'case':<16} {'structure':<14} {'status':<10} {'nominal/K':>9} {'robust/K':>9} "
            f"{'given up %':>10} {'gap':>7} {'synth CPU s':>8} {'bound CPU s':>8} {'cert CPU s':>7} "
            f"{'margin>=':>9} {'worst':>8}")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['case']:<16} {r['structure']:<14} {r['status']:<10} "
              f"{f(r['nominal_rendered_ratio']):>9} {f(r['robust_rendered_ratio']):>9} "
              f"{f(r['given_up_pct'], '.1f'):>10} {f(r['gap'], '.2g'):>7} "
              f"{r['synthesis_cpu_s']:>8.2f} {f(r['bound_cpu_s'], '.2f'):>8} "
              f"{f(r['certificate_cpu_s'], '.2f'):>7} {f(r['margin_lower_bound'], '.3g'):>9} "
              f"{f(r['worst_sampled_margin'], '.3g'):>8}")
    # CPU seconds of this process: the machine is shared, so wall time measures the load
    cert_t = [r["certificate_cpu_s"] for r in rows if r["certificate_cpu_s"] is not None]
    syn_t = [r["synthesis_with_bound_cpu_s"] for r in rows]
    summary = {"clock": "CPU seconds (time.process_time) of the benchmark process",
               "certificate_s_max": max(cert_t) if cert_t else None,
               "certificate_target_s": CERT_TARGET_S,
               "synthesis_s_max": max(syn_t), "synthesis_target_s": SYNTH_TARGET_S}
    print(f"\nrobust certificate: max {f(summary['certificate_s_max'], '.2f')} CPU s "
          f"(target <= {CERT_TARGET_S:g} s); robust synthesis: max "
          f"{summary['synthesis_s_max']:.2f} CPU s per structure (target <= {SYNTH_TARGET_S:g} s)")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps({"rows": rows, "summary": summary, "quick": args.quick},
                              indent=2) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()

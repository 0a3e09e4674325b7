"""Benchmark and regression record: exact root isolation and sign tests of the certificates.

    python benchmarks/bench_roots.py record OUT.json [--n 90] [--seed 7]
    python benchmarks/bench_roots.py compare BEFORE.json AFTER.json [--out benchmarks/results/roots.json]

``record`` draws ``--n`` random designs (every structure, both unit systems, the plant and
gain ranges of ``bench_soundness.py``, K_imp log-uniform in [1e-3, 1e3] K and, for every
third design, K_imp within a relative 1e-9 .. 1e-1 of an end of its exact feasible
interval), and records for both ports and required margins 0 and 0.1 B_l: the
certificate (verdict, every flag, margin, worst frequency) and the exact K_imp interval.
It also times, on the polynomials these designs produce, the exact sign test
``nonnegative_on_halfline`` (the real-part polynomial P(x) of each certificate) and the
exact isolation of the positive stationary points (``positive_roots``, the numerator of
d/dx R/D), each the median over the designs of the best of 3 calls.

``compare`` counts identical verdicts (bit-identical ``passive`` and flags, interval
``feasible``), reports the largest relative change of margins, worst frequencies and
interval ends, prints a table and writes JSON.  Run ``record`` once with the code before a
change (e.g. on a ``git archive`` of the old commit via ``PYTHONPATH``) and once after.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import math
import statistics
import sys
import time
from fractions import Fraction
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _soundness():
    spec = importlib.util.spec_from_file_location("bench_soundness", ROOT / "benchmarks" / "bench_soundness.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _root_fn():
    """``positive_roots`` on ascending Fraction coefficients, in the old and the new API."""
    from synth.certification import certify as c
    try:
        from synth.certification.polynomials import sympy_poly  # the sympy version
    except ImportError:
        return c.positive_roots
    return lambda coeffs: c.positive_roots(sympy_poly(coeffs))


def _stationary_numerator(R, D):
    """R' D - R D' (ascending Fractions)."""
    dR = [k * R[k] for k in range(1, len(R))] or [Fraction(0)]
    dD = [k * D[k] for k in range(1, len(D))] or [Fraction(0)]

    def mul(a, b):
        out = [Fraction(0)] * (len(a) + len(b) - 1)
        for i, x in enumerate(a):
            for j, y in enumerate(b):
                out[i + j] += x * y
        return out
    u, v = mul(dR, D), mul(R, dD)
    n = max(len(u), len(v))
    u, v = u + [Fraction(0)] * (n - len(u)), v + [Fraction(0)] * (n - len(v))
    out = [a - b for a, b in zip(u, v)]
    while len(out) > 1 and out[-1] == 0:
        out.pop()
    return out


def _best_of(fn, arg, k=3):
    best = math.inf
    for _ in range(k):
        t0 = time.perf_counter()
        fn(arg)
        best = min(best, time.perf_counter() - t0)
    return best


def _polys(design, port, margin):
    from synth.model.core import coefficient_forms
    g, p = design.gains, design.plant
    f = coefficient_forms(p, design.structure, g.K_p, g.K_d, g.w_q, g.q_damping, exact=True)
    K_imp, B_imp = Fraction(g.K_imp), Fraction(g.B_imp)
    n = max(len(f["R_0"]), len(f["R_B"]), len(f["R_K"]))
    pad = lambda v: list(v) + [Fraction(0)] * (n - len(v))  # noqa: E731
    R = [a + B_imp * b + K_imp * c for a, b, c in zip(pad(f["R_0"]), pad(f["R_B"]), pad(f["R_K"]))]
    D = list(f["D"])
    shift = Fraction(p.B_l) if port == "load" else Fraction(0)
    m = max(len(R), len(D))
    R2, D2 = R + [Fraction(0)] * (m - len(R)), D + [Fraction(0)] * (m - len(D))
    P = [r + (shift - Fraction(margin)) * d for r, d in zip(R2, D2)]
    while len(R) > 1 and R[-1] == 0:
        R.pop()
    return P, _stationary_numerator(R, D)


def record(n: int, seed: int, checkpoint=None) -> dict:
    from synth.certification.certify import certify, nonnegative_on_halfline
    from synth.certification.interval import kimp_interval
    sb = _soundness()
    roots = _root_fn()
    rows, t_sign, t_roots, t_cert, t_iv = [], [], [], [], []
    for i in range(n):
        rng = np.random.default_rng([seed, i])
        if i % 3 == 2:
            try:
                d, _, _ = sb.sample_design(rng)
            except RuntimeError:
                continue
        else:
            units = "linear" if rng.random() < 0.5 else "rotary"
            key = sb.STRUCTURE_KEYS[int(rng.integers(len(sb.STRUCTURE_KEYS)))]
            plant = sb.random_plant(rng, units)
            K_imp = plant.K * sb._logu(rng, 1e-3, 1e3)
            d = sb.Design(plant, sb.structure_of(key), sb.random_gains(rng, plant, K_imp=K_imp))
        row = {"i": i, "structure": d.structure.key if hasattr(d.structure, "key") else repr(d.structure),
               "cert": {}, "interval": {}}
        for port in ("spring", "load"):
            for mfac in (0.0, 0.1):
                m = mfac * d.plant.B_l
                t0 = time.perf_counter()
                c = certify(d, port, m)
                t_cert.append(time.perf_counter() - t0)
                row["cert"][f"{port}/{mfac}"] = {k: c.to_dict()[k] for k in (
                    "passive", "stable", "residue_ok", "properness_ok", "real_part_ok",
                    "margin", "worst_omega")}
                P, stat = _polys(d, port, m)
                t_sign.append(_best_of(nonnegative_on_halfline, P))
                if len(stat) > 1:
                    t_roots.append(_best_of(roots, stat))
            t0 = time.perf_counter()
            iv = kimp_interval(d, port)
            t_iv.append(time.perf_counter() - t0)
            row["interval"][port] = {"lo": iv.lo, "hi": iv.hi, "feasible": iv.feasible,
                                     "stable": iv.stable, "binding_omega_hi": iv.binding_omega_hi}
        rows.append(row)
        if checkpoint is not None and len(rows) % 10 == 0:
            checkpoint(_summary(rows, seed, t_sign, t_roots, t_cert, t_iv))
    return _summary(rows, seed, t_sign, t_roots, t_cert, t_iv)


def _summary(rows, seed, t_sign, t_roots, t_cert, t_iv) -> dict:
    med = lambda v: statistics.median(v) if v else math.nan  # noqa: E731
    return {"n": len(rows), "seed": seed, "rows": rows,
            "timing_s": {"nonnegative_on_halfline_median": med(t_sign),
                         "positive_roots_median": med(t_roots),
                         "certify_median": med(t_cert), "kimp_interval_median": med(t_iv),
                         "certify_total": sum(t_cert), "kimp_interval_total": sum(t_iv)}}


def _rel(a, b) -> float:
    if a is None or b is None:
        return 0.0 if a == b else math.inf
    if a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)):
        return 0.0
    if math.isinf(a) or math.isinf(b):
        return math.inf
    return abs(a - b) / max(abs(a), abs(b))


def compare(before: dict, after: dict) -> dict:
    """Designs recorded in both (a record cut short by its time compares on what it holds)."""
    A = {r["i"]: r for r in after["rows"]}
    B = {r["i"] for r in before["rows"]}
    after = dict(after, rows=[r for r in after["rows"] if r["i"] in B])
    before = dict(before, rows=[r for r in before["rows"] if r["i"] in A])
    n_verdicts = n_same = 0
    worst = {"margin": 0.0, "worst_omega": 0.0, "interval_end": 0.0, "binding_omega_hi": 0.0}
    bit_margin = n_margin = 0
    diffs = []
    for rb in before["rows"]:
        ra = A[rb["i"]]
        for key, cb in rb["cert"].items():
            ca = ra["cert"][key]
            n_verdicts += 1
            flags = ("passive", "stable", "residue_ok", "properness_ok", "real_part_ok")
            if all(cb[f] == ca[f] for f in flags):
                n_same += 1
            else:
                diffs.append(f"design {rb['i']} {key}: {cb} -> {ca}")
            n_margin += 1
            bit_margin += cb["margin"] == ca["margin"]
            worst["margin"] = max(worst["margin"], _rel(cb["margin"], ca["margin"]))
            worst["worst_omega"] = max(worst["worst_omega"], _rel(cb["worst_omega"], ca["worst_omega"]))
        for port, ib in rb["interval"].items():
            ia = ra["interval"][port]
            n_verdicts += 1
            if ib["feasible"] == ia["feasible"] and ib["stable"] == ia["stable"]:
                n_same += 1
            else:
                diffs.append(f"design {rb['i']} interval {port}: {ib} -> {ia}")
            for e in ("lo", "hi"):
                worst["interval_end"] = max(worst["interval_end"], _rel(ib[e], ia[e]))
            worst["binding_omega_hi"] = max(worst["binding_omega_hi"],
                                            _rel(ib["binding_omega_hi"], ia["binding_omega_hi"]))
    tb, ta = before["timing_s"], after["timing_s"]
    return {"designs": len(before["rows"]), "verdicts": n_verdicts, "identical_verdicts": n_same,
            "margins_bit_identical": bit_margin, "margins": n_margin, "max_rel_change": worst,
            "differences": diffs,
            "timing_s": {k: {"before": tb[k], "after": ta[k],
                             "speedup": tb[k] / ta[k] if ta[k] else math.nan} for k in tb}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record")
    r.add_argument("out", type=Path)
    r.add_argument("--n", type=int, default=90)
    r.add_argument("--seed", type=int, default=7)
    c = sub.add_parser("compare")
    c.add_argument("before", type=Path)
    c.add_argument("after", type=Path)
    c.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "roots.json")
    args = ap.parse_args(argv)
    if args.cmd == "record":
        res = record(args.n, args.seed, checkpoint=lambda r: args.out.write_text(json.dumps(r)))
        args.out.write_text(json.dumps(res, indent=1))
        print(f"recorded {res['n']} designs to {args.out}; timing {res['timing_s']}")
        return 0
    res = compare(json.loads(args.before.read_text()), json.loads(args.after.read_text()))
    from rich.console import Console
    from rich.table import Table
    t = Table(title=f"root isolation: before -> after ({res['designs']} random designs)")
    for col in ("quantity", "before", "after", "speed-up"):
        t.add_column(col, justify="right")
    for k, v in res["timing_s"].items():
        t.add_row(k + " [ms]", f"{1e3 * v['before']:.3f}", f"{1e3 * v['after']:.3f}", f"{v['speedup']:.1f}x")
    t.add_row("identical verdicts", "", f"{res['identical_verdicts']} / {res['verdicts']}", "")
    t.add_row("margins bit-identical", "", f"{res['margins_bit_identical']} / {res['margins']}", "")
    for k, v in res["max_rel_change"].items():
        t.add_row(f"max rel change {k}", "", f"{v:.2e}", "")
    Console(width=120).print(t)
    for d in res["differences"][:20]:
        print("DIFF", d)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=2))
    print(f"wrote {args.out}")
    return 0 if res["identical_verdicts"] == res["verdicts"] else 1


if __name__ == "__main__":
    sys.exit(main())

"""Record (or compare) every number the block table feeds, for a behaviour-unchanged refactor.

Usage:  python scripts/block_outputs.py record OUT.json
        python scripts/block_outputs.py compare OLD.json NEW.json   (rel 1e-9, exact where exact)

For every structure key on problems/rfsea_icra2020_continuous.yaml and on a second plant
(nominal motor off by 20 %/50 %, raw gain convention, heavier motor): the exact forms
(Fractions, as strings), certificates (margin, worst omega, passive) at both ports, the
K_imp interval, the Tustin sections at 1 kHz, the continuous closed-loop eigenvalues, the
sampled-data Re Z_s (complex and real-arithmetic forms), the sampled loop poles, the
sampled coupled poles and the NLP optimum (a continuous synthesis of the whole spec).
"""
from __future__ import annotations

import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "problems" / "rfsea_icra2020_continuous.yaml"
REL = 1e-9   # relative; grid functions relative to their largest value, eigenvalue
             # clusters by their mean (see _clusters)


def _second(spec):
    from synth.model.core import Plant
    pl = Plant(J_m=1.1e-5, B_m=2.0e-4, J_l=3.0, B_l=40.0, K=80000.0, N=2.0e-4,
               Jh_m=1.32e-5, Bh_m=3.0e-4)
    return pl


def _designs(plant, convention):
    from synth.model.core import Design, Gains, Structure
    from synth.model.structures import STRUCTURE_KEYS
    gains = [Gains(K_p=1.0, K_d=0.05, f_dob_hz=50.0, K_imp=plant.K, B_imp=0.0),
             Gains(K_p=4.0, K_d=0.02, f_dob_hz=20.0, K_imp=0.3 * plant.K, B_imp=0.5, q_damping=0.8)]
    for key in STRUCTURE_KEYS:
        a, f = key.split("_")
        for i, g in enumerate(gains):
            yield f"{key}/{i}", Design(plant, Structure(a, f, convention), g)


def _c(z):
    return [[float(v.real), float(v.imag)] for v in np.sort_complex(np.asarray(z, complex))]


def record_design(d) -> dict:
    from synth.certification.certify import certify
    from synth.certification.interval import kimp_interval
    from synth.deploy.controllers import controller_from_design
    from synth.deploy.discrete import (discretize, sampled_loop_poles, sampled_re_z_spring,
                                       sampled_re_z_spring_expr, continuous_blocks)
    from synth.model.core import PortModel, coefficient_forms
    from synth.sim.closedloop import closed_loop_matrix, sampled_coupled_poles
    g = d.gains
    out = {}
    f = coefficient_forms(d.plant, d.structure, g.K_p, g.K_d, g.w_q, g.q_damping, exact=True)
    out["exact_forms"] = {k: [str(c) for c in v] for k, v in f.items()}
    ff = coefficient_forms(d.plant, d.structure, g.K_p, g.K_d, g.w_q, g.q_damping)
    out["float_forms"] = {k: [float(c) for c in v] for k, v in ff.items()}
    for port in ("spring", "load"):
        c = certify(d, port)
        out[f"cert_{port}"] = [c.passive, float(c.margin), float(c.worst_omega)]
        iv = kimp_interval(d, port)
        out[f"interval_{port}"] = [float(iv.lo), float(iv.hi)] if hasattr(iv, "lo") else repr(iv)
    pm = PortModel.from_design(d)
    out["numerator"] = [float(v) for v in pm.numerator]
    w = np.logspace(-1, 3.4, 25)
    out["z_spring"] = _c(pm.z_spring(w))
    out["continuous_blocks"] = {k: (None if v is None else v.to_dict())
                                for k, v in continuous_blocks(d).items()}
    b = discretize(d, 1000.0)
    out["sections"] = {k: (None if v is None else v.to_dict()) for k, v in b.sections.items()}
    out["re_z_sampled"] = [float(v) for v in sampled_re_z_spring(d, w, 1000.0, 1)]
    out["re_z_sampled_expr"] = [float(v) for v in sampled_re_z_spring_expr(
        d.plant, d.structure, g.K_p, g.K_d, g.f_dob_hz, g.K_imp, g.B_imp, g.q_damping, w, 1000.0, 1)]
    out["sampled_loop_poles"] = _c(sampled_loop_poles(d, b, 1))
    A = closed_loop_matrix(d, 1e5, 10.0)
    out["closed_loop_matrix"] = [[float(v) for v in row] for row in A]
    out["closed_loop_eigs"] = _c(np.linalg.eigvals(A))
    ctrl = controller_from_design(d, 1000.0, 1)
    out["sampled_coupled_poles"] = _c(sampled_coupled_poles(d, ctrl, 1e5, 10.0, 1))
    return out


def record_nlp(spec) -> dict:
    from synth.synthesis.synthesize import synthesize
    res = synthesize(spec)
    out = {}
    for r in res.results:
        dd = r.to_dict()
        out[r.structure.label] = {"status": dd["status"], "gains": dd["gains"],
                                  "rendered": dd["rendered_stiffness"],
                                  "cert": dd["certificate"] and [dd["certificate"]["passive"],
                                                                 dd["certificate"]["margin"]]}
    return out


def record() -> dict:
    from synth.spec.problem import load_spec
    spec = load_spec(SPEC)
    p1 = spec.plant.to_plant()
    p2 = _second(spec)
    out = {"designs": {}}
    for tag, plant, conv in (("rfsea", p1, "normalized"), ("second", p2, "raw")):
        for name, d in _designs(plant, conv):
            out["designs"][f"{tag}/{name}"] = record_design(d)
    out["nlp_rfsea"] = record_nlp(spec)
    spec2 = spec.model_copy(update={"plant": spec.plant.model_copy(update={
        "J_m": p2.J_m, "B_m": p2.B_m, "J_l": p2.J_l, "B_l": p2.B_l, "K": p2.K, "N": p2.N})})
    out["nlp_second"] = record_nlp(spec2)
    return out


def _clusters(z):
    """Eigenvalues grouped into clusters (within 1e-3 relative): a cluster of m repeated
    (defective) eigenvalues moves by eps^(1/m) under a rounding-level change of the matrix,
    its mean only by O(eps), so clusters are compared by size and mean."""
    z = [complex(a, b) for a, b in z]
    groups = []
    for v in z:
        for g in groups:
            if abs(v - g[0]) <= 1e-3 * max(abs(v), 1e-300):
                g.append(v)
                break
        else:
            groups.append([v])
    return sorted(((len(g), sum(g) / len(g)) for g in groups), key=lambda t: (t[1].real, t[1].imag))


def _compare_eigs(a, b, path, bad):
    ca, cb = _clusters(a), _clusters(b)
    if [n for n, _ in ca] != [n for n, _ in cb]:
        bad.append(f"{path}: cluster sizes {[n for n, _ in ca]} != {[n for n, _ in cb]}")
        return
    for (n, x), (_, y) in zip(ca, cb):
        if abs(x - y) > REL * max(abs(x), abs(y)):
            bad.append(f"{path}: cluster of {n} at {x} != {y}")


GRID = ("z_spring", "re_z_sampled", "re_z_sampled_expr")   # functions over a frequency grid


def _compare_grid(a, b, path, bad):
    scale = max(max(abs(np.ravel(a))), max(abs(np.ravel(b))))
    diff = float(np.max(np.abs(np.asarray(a) - np.asarray(b))))
    if diff > REL * scale:
        bad.append(f"{path}: max difference {diff:.3g} = {diff / scale:.3g} of max |value|")


def compare(a, b, path="", bad=None):
    bad = [] if bad is None else bad
    leaf = path.rsplit("/", 1)[-1]
    if isinstance(a, list) and leaf in ("closed_loop_eigs", "sampled_loop_poles",
                                        "sampled_coupled_poles") and len(a) == len(b):
        _compare_eigs(a, b, path, bad)
    elif isinstance(a, list) and leaf in GRID and len(a) == len(b):
        _compare_grid(a, b, path, bad)
    elif isinstance(a, list) and leaf == "closed_loop_matrix" and len(a) == len(b):
        for i, (ra, rb) in enumerate(zip(a, b)):    # entries relative to their row's size
            _compare_grid(ra, rb, f"{path}[{i}]", bad)
    elif isinstance(a, dict):
        if set(a) != set(b):
            bad.append(f"{path}: keys {sorted(set(a) ^ set(b))}")
        for k in a:
            if k in b:
                compare(a[k], b[k], f"{path}/{k}", bad)
    elif isinstance(a, list):
        if len(a) != len(b):
            bad.append(f"{path}: length {len(a)} != {len(b)}")
        else:
            for i, (x, y) in enumerate(zip(a, b)):
                compare(x, y, f"{path}[{i}]", bad)
    elif isinstance(a, float) and isinstance(b, float):
        scale = max(abs(a), abs(b))
        if not (a == b or (math.isnan(a) and math.isnan(b))
                or abs(a - b) <= REL * scale or (path.endswith("]") and abs(a - b) <= 1e-300)):
            bad.append(f"{path}: {a!r} != {b!r} (rel {abs(a - b) / scale:.3g})")
    elif a != b:
        bad.append(f"{path}: {a!r} != {b!r}")
    return bad


def main(argv):
    if argv[:1] == ["record"]:
        data = record()
        Path(argv[1]).write_text(json.dumps(data, indent=0, sort_keys=True))
        print(f"recorded {len(data['designs'])} designs, 2 NLP runs -> {argv[1]}")
        return 0
    if argv[:1] == ["compare"]:
        a, b = (json.loads(Path(p).read_text()) for p in argv[1:3])
        bad = compare(a, b)
        for line in bad[:60]:
            print(line)
        print(f"{len(bad)} differences beyond rel {REL:g}")
        return 1 if bad else 0
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

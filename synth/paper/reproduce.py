"""Reproduce the analysis of Haninger, Asignacion & Oh (ICRA 2020) from a problem spec.

``reproduce(spec_path, out_dir, quick=False)`` regenerates, from
``problems/rfsea_icra2020_continuous.yaml``:

* Table stiff_results: the maximum normalised stiffness per architecture under spring-
  and load-port passivity over the spec's gain box, as both K_imp/K and rendered/K,
  beside the paper's values;
* Fig. max_stiff_no_cff: max stiffness (load port, C_ff = 0) vs the DOB cutoff and vs K_p;
* Fig. z-region_cff_comparison: Z-region of DOBm and DOBt with and without the proposed C_ff;
* Fig. max_stiff_compare: max stiffness over K_p with and without C_ff
  (K_d = 0.01 s, B_imp = 0, f_dob = 25 Hz, the paper's caption);

each figure as PNG and CSV, ``results.json`` and a ``REPORT.md`` that embeds them.
Every "max stiffness" at fixed other gains is the exact end of the feasible K_imp
interval (:func:`synth.certification.interval.kimp_interval`), confirmed by the exact certificate.
Nothing here is tuned to the paper: its values are printed beside ours.
"""
from __future__ import annotations

import csv
import io
import itertools
import json
import math
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from ..certification.interval import kimp_interval
from ..certification.metrics import MetricError, torque_bandwidth, z_region_value
from ..model.core import Design, Gains, Plant, PortModel, Structure
from ..plot.render import PAGE, styled
from ..spec.problem import ProblemSpec, load_spec
from ..units import units_of

# --------------------------------------------------------------------------- the paper
#: Table stiff_results of the paper (maximum normalised stiffness).  "~" values are read
#: from experiments.  Which normalisation the paper means is discussed in REPORT.md.
#: the paper's continuous-time spec, shipped with the package (a copy of
#: problems/rfsea_icra2020_continuous.yaml; tests/test_reproduce.py checks they are identical)
PAPER_SPEC = Path(__file__).with_name("rfsea_icra2020_continuous.yaml")

PAPER_STIFF = {
    "none": {"spring": 1.0, "load": 1.93, "simulation": 1.93, "experiment": 1.7},
    "dobm": {"spring": 1.0, "load": 1.93, "simulation": 1.93, "experiment": 1.8},
    "dobt": {"spring": 1.0, "load": 1.85, "simulation": 1.85, "experiment": 1.65},
}
#: Table coupled_stab_table of the paper (FP, FN counts over 80 experiments).
PAPER_COUPLED = {"spring": {"dobm": (0, 12), "dobt": (0, 15)},
                 "load": {"dobm": (0, 0), "dobt": (1, 0)}}

#: The structures of the paper's rows: C_ff of each original implementation
#: (Section "Feedback control": C_ff = 0 for no DOB and DOBm, C_ff = P_t^-1 Q for DOBt),
#: then the proposed C_ff of eq. (cff_good).
TABLE_STRUCTURES = (("none", "zero"), ("dobm", "zero"), ("dobt", "original"),
                    ("dobt", "zero"), ("none", "proposed"), ("dobm", "proposed"),
                    ("dobt", "proposed"))
PAPER_ROW = {("none", "zero"): "none", ("dobm", "zero"): "dobm", ("dobt", "original"): "dobt"}

#: Gains held fixed in Fig. max_stiff_no_cff and Fig. z-region_cff_comparison (the
#: project's fixed-gain example problems/rfsea_fixed.yaml; the paper does not state them).
FIXED = {"K_p": 1.0, "K_d": 0.05, "f_dob_hz": 50.0}
#: Fig. max_stiff_compare, from the paper's caption.
COMPARE = {"K_d": 0.01, "f_dob_hz": 25.0}

ARCH_LABEL = {"none": "no DOB", "dobm": "DOBm", "dobt": "DOBt"}
FF_LABEL = {"zero": "C_ff = 0", "original": "C_ff = P_t^-1 Q", "proposed": "proposed C_ff"}


#: The feedforward labels of the figures (mathtext).
FF_MATH = {"zero": r"$C_{ff} = 0$", "original": r"$C_{ff} = P_t^{-1} Q$",
           "proposed": r"proposed $C_{ff}$"}


def label(a: str, f: str) -> str:
    return f"{ARCH_LABEL[a]}, {FF_LABEL[f]}"


def math_label(a: str, f: str) -> str:
    """:func:`label` in the figures' math style."""
    return f"{ARCH_LABEL[a]}, {FF_MATH[f]}"


@dataclass(frozen=True)
class Resolution:
    """Sampling of the sweeps and of the box search (``quick`` for CI)."""

    sweep: int          # points per 1-D sweep
    box_kp: int         # box search grid (log-spaced in each)
    box_kd: int
    box_f: int
    bode: int

    @classmethod
    def make(cls, quick: bool) -> "Resolution":
        return cls(6, 3, 2, 2, 200) if quick else cls(31, 4, 2, 2, 800)


# --------------------------------------------------------------------------- primitives
@dataclass(frozen=True)
class MaxStiffness:
    """Largest passive K_imp [N/m] at fixed other gains, and the rendered stiffness there."""

    k_imp: float            # nan if no passive K_imp >= 0 exists
    rendered: float         # [N/m]
    ratio: float            # rendered per unit K_imp
    binding_omega: float    # [rad/s] where the upper end binds (inf: as w -> inf)
    k_imp_lo: float = 0.0   # lower end of the passive K_imp interval [N/m]

    @property
    def feasible(self) -> bool:
        return math.isfinite(self.k_imp)


def max_stiffness(plant: Plant, structure: Structure, gains: Gains, port: str) -> MaxStiffness:
    """Exact max safe K_imp (``kimp_interval(...).hi``) at fixed K_p, K_d, f_dob, B_imp."""
    iv = kimp_interval(Design(plant, structure, gains), port)
    if not iv.feasible or not math.isfinite(iv.hi):
        return MaxStiffness(math.nan, math.nan, iv.ratio, math.nan)
    return MaxStiffness(iv.hi, iv.hi * abs(iv.ratio), iv.ratio, iv.binding_omega_hi, iv.lo)


def box_axes(spec: ProblemSpec, res: Resolution):
    c = spec.controller

    def ax(name, n):
        b = c.bound(name)
        if b.fixed or n == 1:
            return np.array([b.lo])
        return np.geomspace(b.lo, b.hi, n) if b.lo > 0 else np.linspace(b.lo, b.hi, n)

    return ax("K_p", res.box_kp), ax("K_d", res.box_kd), ax("f_dob_hz", res.box_f)


def box_search(spec: ProblemSpec, structure: Structure, port: str, res: Resolution,
               tick: Callable[[], None] = lambda: None) -> dict:
    """Exact max K_imp on every point of a log grid of the gain box; best K_imp and best
    rendered stiffness.  A certified *lower* bound on the box optimum (each value exact)."""
    plant = spec.plant_model
    kps, kds, fs = box_axes(spec, res)
    if structure.architecture == "none":
        fs = fs[:1]  # Q absent: f_dob has no effect
    B_imp = spec.controller.B_imp.lo
    k_lo, k_hi = spec.controller.K_imp.lo, spec.controller.K_imp.hi
    best_k = {"value": math.nan, "gains": None}   # nan: no passive K_imp >= 0 anywhere
    best_r = {"value": math.nan, "gains": None}
    n_feasible = 0
    unit_ratio = True   # N_ref(0)/Delta(0) == 1 exactly at every grid point
    for kp, kd, fq in itertools.product(kps, kds, fs):
        g = Gains(float(kp), float(kd), float(fq), 0.0, B_imp, spec.controller.q_damping)
        m = max_stiffness(plant, structure, g, port)
        tick()
        unit_ratio &= m.ratio == 1.0
        if not m.feasible or m.k_imp < k_lo or m.k_imp_lo > k_hi:
            continue  # no passive K_imp inside the spec's K_imp bounds
        if m.k_imp > k_hi:  # the spec's own bound on K_imp binds
            m = MaxStiffness(k_hi, k_hi * abs(m.ratio), m.ratio, math.nan, m.k_imp_lo)
        n_feasible += 1
        if not m.k_imp <= best_k["value"]:  # also replaces nan
            best_k = {"value": m.k_imp, "gains": _g(g, m.k_imp), "rendered": m.rendered}
        if not m.rendered <= best_r["value"]:
            best_r = {"value": m.rendered, "gains": _g(g, m.k_imp), "k_imp": m.k_imp}
    return {"k_imp": best_k, "rendered": best_r, "points": len(kps) * len(kds) * len(fs),
            "feasible_points": n_feasible, "unit_ratio": unit_ratio}


def _g(g: Gains, k_imp: float) -> dict:
    return {"K_p": g.K_p, "K_d": g.K_d, "f_dob_hz": g.f_dob_hz, "B_imp": g.B_imp, "K_imp": k_imp}


def _synthesis_available() -> bool:
    try:
        from ..synthesis.synthesize import synthesize  # noqa: F401
    except Exception:  # not landed yet, or broken: fall back to the box search only
        return False
    return True


def _sub_spec(spec: ProblemSpec, structures) -> ProblemSpec:
    """A copy of ``spec`` restricted to one architecture/feedforward pair per call."""
    a, f = structures
    ctrl = spec.controller.model_copy(update={"architecture": (a,), "feedforward": (f,)})
    return spec.model_copy(update={"controller": ctrl})


def synthesized_optimum(spec: ProblemSpec, structure: Structure, port: str, objective: str):
    """``synthesize`` on the box for one structure; returns (value [N/m], gains dict, status)."""
    from ..synthesis.synthesize import synthesize

    sub = _sub_spec(spec, (structure.architecture, structure.feedforward))
    r = synthesize(sub, port=port, objective=objective).results[0]
    if r.status != "certified" or r.design is None:
        return {"value": math.nan, "gains": None, "status": r.status, "seconds": r.seconds}
    g = r.design.gains
    val = g.K_imp if objective == "k_imp" else r.rendered_stiffness
    return {"value": float(val), "status": r.status, "seconds": r.seconds,
            "gains": _g(g, g.K_imp),
            "rendered": float(r.rendered_stiffness), "k_imp": float(g.K_imp)}


# --------------------------------------------------------------------------- table
def stiff_table(spec: ProblemSpec, res: Resolution, use_synthesis: bool, tick) -> list[dict]:
    """Rows of Table stiff_results: per structure and port, K_imp/K and rendered/K maxima."""
    K = spec.plant.K
    rows = []
    for a, f in TABLE_STRUCTURES:
        s = Structure(a, f, spec.controller.gain_convention)
        row = {"architecture": a, "feedforward": f, "label": label(a, f), "K": K,
               "paper_row": PAPER_ROW.get((a, f))}
        for port in ("spring", "load"):
            grid = box_search(spec, s, port, res, tick)
            ent = {"grid_k_imp_ratio": grid["k_imp"]["value"] / K,
                   "grid_k_imp_gains": grid["k_imp"]["gains"],
                   "grid_rendered_ratio": grid["rendered"]["value"] / K,
                   "grid_rendered_gains": grid["rendered"]["gains"],
                   "grid_points": grid["points"], "grid_feasible_points": grid["feasible_points"]}
            if use_synthesis:
                for obj, key in (("k_imp", "k_imp_ratio"), ("rendered_stiffness", "rendered_ratio")):
                    if key == "rendered_ratio" and grid["unit_ratio"]:
                        # rendered = K_imp N_ref(0)/Delta(0) and that ratio is exactly 1 for
                        # this structure (docs/model.md): both objectives are the same problem
                        for suffix in ("", "_gains", "_status"):
                            ent[f"synth_rendered_ratio{suffix}"] = ent[f"synth_k_imp_ratio{suffix}"]
                        tick()
                        continue
                    so = synthesized_optimum(spec, s, port, obj)
                    ent[f"synth_{key}"] = so["value"] / K
                    ent[f"synth_{key}_gains"] = so["gains"]
                    ent[f"synth_{key}_status"] = so["status"]
                    tick()
            # the reported value: the better of the two certified methods (both are
            # certified lower bounds on the box optimum; synthesis should win)
            for key in ("k_imp_ratio", "rendered_ratio"):
                gv = ent[f"grid_{key}"]
                sv = ent.get(f"synth_{key}", math.nan) if use_synthesis else math.nan
                if math.isfinite(sv) and not sv < gv:
                    ent[key], ent[f"{key}_method"] = sv, "synthesize"
                else:
                    ent[key], ent[f"{key}_method"] = gv, "exact box grid"
            row[port] = ent
        row["metrics_at_load_optimum"] = _metrics_at(spec, s, row["load"])
        if row["paper_row"]:
            row["paper"] = PAPER_STIFF[row["paper_row"]]
        rows.append(row)
    return rows


def _metrics_at(spec: ProblemSpec, structure: Structure, ent: dict) -> Optional[dict]:
    """Z-region [rad/s] and torque bandwidth [Hz] of the load-port K_imp optimum."""
    g = (ent.get("synth_k_imp_ratio_gains") if ent["k_imp_ratio_method"] == "synthesize"
         else ent["grid_k_imp_gains"])
    if g is None:
        return None
    d = Design(spec.plant_model, structure,
               Gains(g["K_p"], g["K_d"], g["f_dob_hz"], g["K_imp"], g["B_imp"], spec.controller.q_damping))
    try:
        z = z_region_value(d).to_dict()
    except MetricError as e:
        z = {"value": None, "error": str(e)}
    return {"gains": g, "z_region": z, "torque_bandwidth_hz": torque_bandwidth(d).f_hz}


#: Alternative readings of what the paper leaves open (docs/reproduction.md).  Not a
#: fit: each is a reading someone could defend, and all are printed.
READINGS = {
    "ours (normalised C, zeta = 1)": {},
    "raw C = K_p + K_d s": {"gain_convention": "raw"},
    "Q damping zeta = 1/sqrt(2)": {"q_damping": 1.0 / math.sqrt(2.0)},
}


def sensitivity(spec: ProblemSpec, res: Resolution, use_synthesis: bool, tick,
                table=None) -> list[dict]:
    """Load-port max K_imp/K of the paper's three rows under each of :data:`READINGS`.

    The first reading is the spec itself (taken from ``table`` when given); the others
    use ``synthesize`` when ``use_synthesis``, else the exact box grid."""
    K = spec.plant.K
    out = []
    from_table = {(r["architecture"], r["feedforward"]): r for r in (table or [])}
    for name, upd in READINGS.items():
        sp = spec.model_copy(update={"controller": spec.controller.model_copy(update=upd)})
        for (a, f), row in PAPER_ROW.items():
            s = Structure(a, f, sp.controller.gain_convention)
            if not upd and (a, f) in from_table:
                e = from_table[(a, f)]["load"]
                val = e["k_imp_ratio"] * K
                gains = e.get("synth_k_imp_ratio_gains") if e["k_imp_ratio_method"] == "synthesize" \
                    else e["grid_k_imp_gains"]
                method = e["k_imp_ratio_method"]
            elif use_synthesis:
                so = synthesized_optimum(sp, s, "load", "k_imp")
                val, gains, method = so["value"], so["gains"], "synthesize"
            else:
                grid = box_search(sp, s, "load", res)["k_imp"]
                val, gains, method = grid["value"], grid["gains"], "exact box grid"
            at_bound = gains is not None and gains["K_imp"] >= sp.controller.K_imp.hi * (1 - 1e-9)
            out.append({"reading": name, "row": row, "architecture": a, "feedforward": f,
                        "k_imp_ratio": val / K, "gains": gains, "method": method,
                        "at_spec_k_imp_bound": at_bound, "paper": PAPER_STIFF[row]["load"]})
            tick()
    return out


# --------------------------------------------------------------------------- figures
def _sweep(plant, structure, gains_fn, xs, port="load", tick=lambda: None):
    out = []
    for x in xs:
        m = max_stiffness(plant, structure, gains_fn(float(x)), port)
        tick()
        out.append(m)
    return out


def fig_max_stiff_no_cff(spec: ProblemSpec, res: Resolution, tick) -> dict:
    """Max stiffness at the load port, C_ff = 0: (a) vs f_dob at K_p, K_d fixed; (b) vs K_p."""
    plant, c = spec.plant_model, spec.controller
    fs = np.geomspace(c.f_dob_hz.lo, c.f_dob_hz.hi, res.sweep)
    kps = np.geomspace(c.K_p.lo, c.K_p.hi, res.sweep)
    structs = [("none", "zero"), ("dobm", "zero"), ("dobt", "zero"), ("dobt", "original")]
    data = {"f_dob_hz": fs.tolist(), "K_p": kps.tolist(), "series": {}}
    for a, f in structs:
        s = Structure(a, f, c.gain_convention)
        va = _sweep(plant, s, lambda x: Gains(FIXED["K_p"], FIXED["K_d"], x, 0.0, 0.0, c.q_damping),
                    fs, tick=tick)
        vb = _sweep(plant, s, lambda x: Gains(x, FIXED["K_d"], FIXED["f_dob_hz"], 0.0, 0.0, c.q_damping),
                    kps, tick=tick)
        data["series"][f"{a}/{f}"] = {"vs_f": va, "vs_kp": vb}
    return data


def fig_max_stiff_compare(spec: ProblemSpec, res: Resolution, tick) -> dict:
    plant, c = spec.plant_model, spec.controller
    kps = np.geomspace(c.K_p.lo, c.K_p.hi, res.sweep)
    structs = [("dobm", "zero"), ("dobm", "proposed"), ("dobt", "zero"), ("dobt", "original"),
               ("dobt", "proposed")]
    data = {"K_p": kps.tolist(), "series": {}}
    for a, f in structs:
        s = Structure(a, f, c.gain_convention)
        data["series"][f"{a}/{f}"] = _sweep(
            plant, s, lambda x: Gains(x, COMPARE["K_d"], COMPARE["f_dob_hz"], 0.0, 0.0, c.q_damping),
            kps, tick=tick)
    return data


def fig_z_region(spec: ProblemSpec, res: Resolution, tick) -> dict:
    """Z-region (load port) of DOBm and DOBt with and without the proposed C_ff, vs K_p,
    and |Z_l|, |Z_u| at the fixed gains."""
    plant, c = spec.plant_model, spec.controller
    kps = np.geomspace(c.K_p.lo, c.K_p.hi, res.sweep)
    w = np.geomspace(1e-1, 1e5, res.bode)
    structs = [("dobm", "zero"), ("dobm", "proposed"), ("dobt", "zero"), ("dobt", "original"),
               ("dobt", "proposed")]
    data = {"K_p": kps.tolist(), "omega": w.tolist(), "series": {}}
    for a, f in structs:
        s = Structure(a, f, c.gain_convention)
        zs, ks, bws = [], [], []
        for kp in kps:
            g = Gains(float(kp), FIXED["K_d"], FIXED["f_dob_hz"], 0.0, 0.0, c.q_damping)
            m = max_stiffness(plant, s, g, "load")
            z = math.nan
            if m.feasible:
                try:
                    z = z_region_value(Design(plant, s, g), m.k_imp).value
                except MetricError:
                    z = math.nan
            zs.append(z)
            ks.append(m.k_imp)
            bws.append(torque_bandwidth(Design(plant, s, g)).f_hz)
            tick()
        g0 = Gains(FIXED["K_p"], FIXED["K_d"], FIXED["f_dob_hz"], 0.0, 0.0, c.q_damping)
        d0 = Design(plant, s, g0)
        m0 = max_stiffness(plant, s, g0, "load")
        zl = np.abs(PortModel.from_design(d0).z_spring(w))
        zu = (np.abs(PortModel.from_design(d0.with_gains(K_imp=m0.k_imp)).z_spring(w))
              if m0.feasible else np.full_like(w, np.nan))
        zr0 = z_region_value(d0, m0.k_imp) if m0.feasible else None
        data["series"][f"{a}/{f}"] = {
            "z_region": zs, "k_imp": ks, "bandwidth_hz": bws, "abs_z_l": zl.tolist(),
            "abs_z_u": zu.tolist(), "k_imp_fixed": m0.k_imp,
            "z_region_fixed": zr0.to_dict() if zr0 else None,
            "bandwidth_fixed_hz": torque_bandwidth(d0).f_hz}
        tick()
    return data


# --------------------------------------------------------------------------- simulation
#: K_imp multiples of the load-port maximum shown in Fig. PO_results.
PO_FACTORS = (0.9, 1.1, 1.5)


def _validate_module():
    try:
        from ..sim import validate  # noqa: F401  (the simulation issue)
    except Exception as e:
        return None, f"synth.sim.validate not importable ({type(e).__name__}: {e})"
    return validate, ""


def simulation_column(spec: ProblemSpec, table, tick) -> dict:
    """Our "Simulation" column: the largest K_imp with every K_imp' in [0, K_imp]
    coupled-stable with each default validation environment (exact Routh test of the
    coupled characteristic polynomial, :func:`synth.sim.validate.max_stable_stiffness`), at
    the gains of the load-port K_imp optimum of each paper row."""
    mod, why = _validate_module()
    if mod is None:
        return {"available": False, "reason": why}
    from ..spec.simulation import parse_simulation

    sim = parse_simulation(spec.simulation)
    envs = [(e.stiffness_N_per_m, e.damping_Ns_per_m) for e in sim.validation.environments]
    rows = {}
    for r in table:
        if not r["paper_row"]:
            continue
        g = r["load"].get("synth_k_imp_ratio_gains") or r["load"]["grid_k_imp_gains"]
        if r["load"]["k_imp_ratio_method"] != "synthesize":
            g = r["load"]["grid_k_imp_gains"]
        if g is None:
            continue
        d = Design(spec.plant_model, Structure(r["architecture"], r["feedforward"],
                                               spec.controller.gain_convention),
                   Gains(g["K_p"], g["K_d"], g["f_dob_hz"], 0.0, g["B_imp"], spec.controller.q_damping))
        m = mod.max_stable_stiffness(d, envs)
        rows[r["paper_row"]] = {"eigen_max_ratio": m.eigen_max / spec.plant.K, "gains": g,
                                "environments": [list(e) for e in envs]}
        tick()
    return {"available": True, "reason": "", "rows": rows}


def coupled_stability_table(spec: ProblemSpec, quick: bool, progress=None) -> dict:
    """Table coupled_stab_table: FP/FN counts of the port conditions against coupled
    stability (:func:`synth.sim.validate.validate`, the paper's grid of controller settings);
    ``progress(stage, done, total)`` reports its stages as "table coupled_stab_table: ..."."""
    mod, why = _validate_module()
    if mod is None:
        return {"available": False, "reason": why}
    from ..spec.simulation import parse_simulation

    sim = parse_simulation(spec.simulation)
    if quick:  # the end points of each range of the paper's grid only
        v = sim.validation
        ends = {k: tuple(sorted({getattr(v, k)[0], getattr(v, k)[-1]})) for k in ("K_p", "K_d", "f_dob_hz")}
        sim = sim.model_copy(update={"validation": v.model_copy(update=ends)})
    res = mod.validate(spec.plant_model, sim, spec.controller.gain_convention,
                       spec.controller.q_damping, confirm=not quick, max_stiffness=False,
                       progress=None if progress is None else
                       (lambda stage, done, total: progress(f"table coupled_stab_table: {stage}",
                                                            done, total)))
    d = res.to_dict()
    return {"available": True, "reason": "", "by_structure": d["by_structure"],
            "by_setting": d["by_setting"], "settings": d["settings"],
            "ground_truth": d["ground_truth"], "confirmations": d["confirmations"],
            "notes": d["notes"], "seconds": d["seconds"]}


def po_results(spec: ProblemSpec, table, quick: bool, tick) -> dict:
    """Fig. PO_results: passivity-observer energies of a hammer strike on the load, for each
    paper row at its load-port optimum gains, at K_imp = PO_FACTORS x the load-port maximum."""
    try:
        from ..sim.simulate import simulate
    except Exception as e:
        return {"available": False, "reason": f"synth.sim.simulate not importable ({type(e).__name__})"}
    cfg = {"scenario": "hammer", "controller": "continuous", "duration_s": 0.5 if quick else 1.0}
    out = {"available": True, "reason": "", "config": cfg, "series": {}}
    for r in table:
        if not r["paper_row"]:
            continue
        g = r["load"]["grid_k_imp_gains"] if r["load"]["k_imp_ratio_method"] != "synthesize" \
            else r["load"]["synth_k_imp_ratio_gains"]
        if g is None:
            continue
        d = Design(spec.plant_model, Structure(r["architecture"], r["feedforward"],
                                               spec.controller.gain_convention),
                   Gains(g["K_p"], g["K_d"], g["f_dob_hz"], 0.0, g["B_imp"], spec.controller.q_damping))
        kmax = g["K_imp"]
        runs = []
        for fac in PO_FACTORS:
            res = simulate(d.with_gains(K_imp=fac * kmax), cfg, scenario="hammer")
            step = max(1, len(res.t) // 1500)
            runs.append({"factor": fac, "K_imp": fac * kmax, "t": res.t[::step].tolist(),
                         "E_load": res.energy["load"][::step].tolist(),
                         "E_spring": res.energy["spring"][::step].tolist(),
                         "E_min": res.energy_min, "violated": res.passivity_violated,
                         "tolerance_J": res.energy_tolerance, "verdict": res.verdict.kind})
            tick()
        out["series"][f"{r['architecture']}/{r['feedforward']}"] = {"gains": g, "runs": runs}
    return out


#: Line styles of the PO_FACTORS runs: colour, dashes and a marker each, so that curves
#: that coincide stay distinguishable (their markers are staggered along the line).
PO_STYLES = (("C2", "-", "o"), ("C1", "--", "s"), ("C3", ":", "^"))


def _max_gap(runs, key) -> float:
    """Largest |E_a(t) - E_b(t)| [J] between any two runs (on the first run's times)."""
    t0 = np.asarray(runs[0]["t"])
    ys = [np.interp(t0, r["t"], r[key]) for r in runs]
    return max((float(np.max(np.abs(a - b))) for i, a in enumerate(ys) for b in ys[i + 1:]),
               default=0.0)


@styled
def plot_po(data):
    """Fig. PO_results: one column per paper row, load port above, spring port below; the
    three K_imp runs drawn with distinct colours, dashes and staggered markers, and a note
    in the panel where they coincide (largest gap under 1 % of the panel's range)."""
    from ..plot.render import new_figure

    keys = list(data["series"])
    fig, axs = new_figure(2, len(keys), width=PAGE, height=5.0, squeeze=False)
    for j, key in enumerate(keys):
        a, f = key.split("/")
        runs = data["series"][key]["runs"]
        for k, (run, (col, ls, mk)) in enumerate(zip(runs, PO_STYLES)):
            lab = rf"$K_{{imp}}$ = {run['factor']:g} $\times$ load max ({run['verdict']})"
            n = max(1, len(run["t"]) // 8)
            for i, ek in enumerate(("E_load", "E_spring")):
                axs[i, j].plot(run["t"], run[ek], color=col, ls=ls, marker=mk, ms=3.5,
                               markevery=(k * n // len(PO_STYLES), n), label=lab)
        axs[0, j].set_title(f"{math_label(a, f)}\n" + r"load port: $E = \int \tau_e \omega_l\,dt$")
        axs[1, j].set_title(r"spring port: $E = \int \tau_s \omega_l\,dt$")
        for i, ek in enumerate(("E_load", "E_spring")):
            ax = axs[i, j]
            gap = _max_gap(runs, ek) if len(runs) > 1 else math.inf
            span = max((float(np.max(np.abs(r[ek]))) for r in runs), default=0.0)
            if len(runs) > 1 and gap <= 0.01 * span:
                ax.text(0.3, 0.45, f"the {len(runs)} curves coincide\n(largest gap {gap:.2g} J)",
                        transform=ax.transAxes, fontsize=6.5, va="center")
            ax.set_xlabel(r"$t$ [s]")
            ax.set_ylabel("energy into the SEA [J]")
            ax.set_yscale("symlog", linthresh=1e-3)
            ax.axhline(0.0, color="k", lw=0.6)
            ax.legend(fontsize=6)
    fig.suptitle("Passivity observer, hammer strike on the load (continuous controller); "
                 "$E < 0$: passivity violated")
    return fig


# --------------------------------------------------------------------------- output
def _nan(v):
    return None if (isinstance(v, float) and not math.isfinite(v)) else v


def figure_files(stem: str, fig) -> dict:
    """File name -> bytes of ``fig`` as PNG and, beside it, SVG (rendered in memory; the
    writer puts them in place)."""
    from ..plot.render import figure_bytes

    return {f"{stem}.{fmt}": figure_bytes(fig, fmt, dpi=120) for fmt in ("png", "svg")}


def _csv(header, rows) -> str:
    buf = io.StringIO(newline="")
    wr = csv.writer(buf)
    wr.writerow(header)
    for r in rows:
        wr.writerow(["" if (isinstance(v, float) and math.isnan(v)) else
                     (f"{v:.12g}" if isinstance(v, float) else v) for v in r])
    return buf.getvalue()


#: Every file :func:`reproduce` may write into its output directory.
OUTPUT_FILES = ("sensitivity.csv", "stiff_results.csv", "max_stiff_no_cff.csv",
                "max_stiff_compare.csv", "z-region_cff_comparison.csv",
                "z-region_cff_comparison_bode.csv", "max_stiff_no_cff.png",
                "max_stiff_compare.png", "z-region_cff_comparison.png", "PO_results.csv",
                "PO_results.png", "max_stiff_no_cff.svg", "max_stiff_compare.svg",
                "z-region_cff_comparison.svg", "PO_results.svg", "coupled_stab_table.csv", "results.json", "REPORT.md")


def check_out_dir(out_dir, force: bool = False) -> Path:
    """Refuse an output directory before any work: a path that is not a directory, or (without
    ``force``) one that holds a file :func:`reproduce` would write; never a link at any of
    those names (:func:`synth.deploy.writer.check_output`)."""
    from ..deploy.writer import check_output
    from ..errors import OutputError

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out}: exists and is not a directory")
    if out.is_dir():
        for name in OUTPUT_FILES:
            check_output(out / name, force)
    return out


def _drawn(ax, x, y, *args, label: str, **kw) -> bool:
    """``ax.plot`` with ``label`` only where ``y`` has a finite value (a legend lists only
    what is drawn); False, drawing nothing, where it has none."""
    y = np.asarray(y, dtype=float)
    if not np.isfinite(y).any():
        return False
    ax.plot(x, y, *args, label=label, **kw)
    return True


@styled
def plot_no_cff(data, K):
    """Fig. max_stiff_no_cff: K_imp/K and rendered/K vs the DOB cutoff and vs K_p."""
    from ..plot.render import new_figure

    fig, axs = new_figure(1, 2, width=PAGE, height=3.2)
    styles = {"none/zero": "C0", "dobm/zero": "C1", "dobt/zero": "C2", "dobt/original": "C3"}
    empty = []
    for key, sr in data["series"].items():
        a, f = key.split("/")
        drawn = False
        for ax, xs, ms in ((axs[0], data["f_dob_hz"], sr["vs_f"]), (axs[1], data["K_p"], sr["vs_kp"])):
            drawn |= _drawn(ax, xs, [m.k_imp / K for m in ms], "-o", ms=3, color=styles[key],
                            label=f"{math_label(a, f)}: " + r"$K_{imp}/K$")
            drawn |= _drawn(ax, xs, [m.rendered / K for m in ms], "--x", ms=4, color=styles[key],
                            label=f"{math_label(a, f)}: rendered$/K$")
        if not drawn:
            empty.append(math_label(a, f))
    axs[0].set_xlabel(r"DOB cutoff $f_{dob}$ [Hz]")
    axs[0].set_title(f"(a) vs DOB cutoff ($K_p$ = {FIXED['K_p']:g}, $K_d$ = {FIXED['K_d']:g} s)")
    axs[1].set_xlabel(r"$K_p$ [-]")
    axs[1].set_title(f"(b) vs $K_p$ ($K_d$ = {FIXED['K_d']:g} s, $f_{{dob}}$ = {FIXED['f_dob_hz']:g} Hz)")
    for ax in axs:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylabel("max safe stiffness / $K$ [-] (load port)")
        ax.grid(True, which="both", alpha=0.3)
    axs[1].legend(fontsize=6, loc="best")
    note = f"; no passive $K_{{imp}}$ anywhere: {', '.join(empty)}" if empty else ""
    fig.suptitle(r"Max stiffness, load-port passivity, $B_{imp}$ = 0 (no point: no passive "
                 r"$K_{imp}$)" + note)
    return fig


@styled
def plot_compare(data, K):
    """Fig. max_stiff_compare: DOBm and DOBt with each C_ff, vs K_p (a structure with no
    passive K_imp at any K_p draws no line and is named in the panel instead)."""
    from ..plot.render import new_figure

    fig, axs = new_figure(1, 2, width=PAGE, height=3.2, sharey=True)
    colors = {"zero": "C0", "original": "C3", "proposed": "C2"}
    for key, ms in data["series"].items():
        a, f = key.split("/")
        ax = axs[0] if a == "dobm" else axs[1]
        _drawn(ax, data["K_p"], [m.k_imp / K for m in ms], "-o", ms=3, color=colors[f],
               label=f"{FF_MATH[f]}: " + r"$K_{imp}/K$")
        _drawn(ax, data["K_p"], [m.rendered / K for m in ms], "--x", ms=4, color=colors[f],
               label=f"{FF_MATH[f]}: rendered$/K$")
        if not any(m.feasible for m in ms):
            ax.text(0.02, 0.04 + 0.06 * list(colors).index(f),
                    f"{FF_MATH[f]}: no passive $K_{{imp}}$ at any $K_p$",
                    transform=ax.transAxes, color=colors[f], fontsize=7)
    for ax, a in zip(axs, ("DOBm", "DOBt")):
        ax.set_xscale("log")
        ax.set_xlabel(r"$K_p$ [-]")
        ax.set_title(f"{a} ($K_d$ = {COMPARE['K_d']:g} s, $f_{{dob}}$ = {COMPARE['f_dob_hz']:g} Hz, "
                     r"$B_{imp}$ = 0)")
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    axs[0].set_ylabel("max safe stiffness / $K$ [-] (load port)")
    return fig


@styled
def plot_z_region(data):
    """Fig. z-region_cff_comparison: |Z_l|, |Z_u| at the fixed gains, and the Z-region vs
    K_p (only what has data is drawn and labelled)."""
    from ..plot.render import new_figure

    fig, axs = new_figure(2, 2, width=PAGE, height=6.0)
    colors = {"zero": "C0", "original": "C3", "proposed": "C2"}
    w = np.array(data["omega"])
    for key, sr in data["series"].items():
        a, f = key.split("/")
        col = 0 if a == "dobm" else 1
        ax = axs[0, col]
        zr = sr["z_region_fixed"]
        _drawn(ax, w, sr["abs_z_u"], "-", color=colors[f],
               label=f"{FF_MATH[f]}: $|Z_u|$ (Z-region {zr['value']:.1f} rad/s)" if zr else "")
        _drawn(ax, w, sr["abs_z_l"], ":", color=colors[f], lw=2,
               label=f"{FF_MATH[f]}: $|Z_l|$ ($K_{{imp}}$ = 0)"
                     + ("" if zr else r", no passive $K_{imp}$"))
        if zr:
            ax.fill_between(w, sr["abs_z_l"], sr["abs_z_u"], color=colors[f], alpha=0.12)
        if not _drawn(axs[1, col], data["K_p"], sr["z_region"], "-o", ms=3, color=colors[f],
                      label=FF_MATH[f]):
            axs[1, col].text(0.02, 0.04 + 0.06 * list(colors).index(f),
                             f"{FF_MATH[f]}: no passive $K_{{imp}}$ at any $K_p$",
                             transform=axs[1, col].transAxes, color=colors[f], fontsize=7)
    for col, a in enumerate(("DOBm", "DOBt")):
        ax = axs[0, col]
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"$\omega$ [rad/s]")
        ax.set_ylabel(r"$|Z_s(j\omega)|$ [" + units_of("linear").damping + "]")
        ax.set_title(f"{a}: $|Z_l|$ ($K_{{imp}}$ = 0) and $|Z_u|$ (max $K_{{imp}}$, load port)\n"
                     f"$K_p$ = {FIXED['K_p']:g}, $K_d$ = {FIXED['K_d']:g} s, "
                     f"$f_{{dob}}$ = {FIXED['f_dob_hz']:g} Hz")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
        ax = axs[1, col]
        ax.set_xscale("log")
        ax.set_xlabel(r"$K_p$ [-]")
        ax.set_ylabel("Z-region [rad/s]")
        ax.set_title(f"{a}: Z-region vs $K_p$ ($K_d$ = {FIXED['K_d']:g} s, "
                     f"$f_{{dob}}$ = {FIXED['f_dob_hz']:g} Hz)")
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    return fig


def _fmt(v, nd=4):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f"{v:.{nd}g}"


def metrics_markdown(rows) -> str:
    lines = ["| structure | K_p | K_d [s] | f_dob [Hz] | K_imp/K | Z-region [rad/s] | torque bandwidth [Hz] |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        m = r.get("metrics_at_load_optimum")
        if not m:
            lines.append(f"| {r['label']} | no passive design | | | | | |")
            continue
        g, z = m["gains"], m["z_region"]
        lines.append(f"| {r['label']} | {_fmt(g['K_p'])} | {_fmt(g['K_d'])} | "
                     f"{_fmt(g['f_dob_hz']) if r['architecture'] != 'none' else '-'} | "
                     f"{_fmt(g['K_imp'] / r['K'])} | {_fmt(z['value'], 6)} | {_fmt(m['torque_bandwidth_hz'])} |")
    return "\n".join(lines) + "\n"


def table_markdown(rows) -> str:
    hdr = ("| structure | spring K_imp/K | spring rendered/K | paper spring | load K_imp/K | "
           "load rendered/K | paper load | ours/paper (load, K_imp/K) |\n"
           "|---|---|---|---|---|---|---|---|\n")
    lines = []
    for r in rows:
        p = r.get("paper")
        sp, ld = r["spring"], r["load"]
        ratio = (ld["k_imp_ratio"] / p["load"]) if p else None
        lines.append(f"| {r['label']} | {_fmt(sp['k_imp_ratio'])} | {_fmt(sp['rendered_ratio'])} | "
                     f"{_fmt(p['spring']) if p else '-'} | {_fmt(ld['k_imp_ratio'])} | "
                     f"{_fmt(ld['rendered_ratio'])} | {_fmt(p['load']) if p else '-'} | "
                     f"{_fmt(ratio, 3) if p else '-'} |")
    return hdr + "\n".join(lines) + "\n"


@dataclass
class Reproduction:
    out_dir: Path
    quick: bool
    seconds: float
    table: list
    files: list = field(default_factory=list)
    results: dict = field(default_factory=dict)


def _stage_totals(spec: ProblemSpec, res: Resolution, use_synthesis: bool) -> dict:
    """Progress totals per stage of :func:`reproduce`."""
    nbox = 0
    kps, kds, fs = box_axes(spec, res)
    for a, _f in TABLE_STRUCTURES:
        nbox += 2 * len(kps) * len(kds) * (1 if a == "none" else len(fs))
    n_table = nbox + (len(TABLE_STRUCTURES) * 2 * 2 if use_synthesis else 0)
    return {"table stiff_results": n_table,
            "fig max_stiff_no_cff": 4 * 2 * res.sweep,
            "fig max_stiff_compare": 5 * res.sweep,
            "fig z-region_cff_comparison": 5 * (res.sweep + 1),
            "simulation column": 3, "fig PO_results": 3 * len(PO_FACTORS),
            "sensitivity": 3 * len(READINGS)}


def _run_stages(spec: ProblemSpec, res: Resolution, quick: bool, use_synthesis: bool,
                progress) -> dict:
    """Compute every table and figure of :func:`reproduce`, timed per stage."""
    totals = _stage_totals(spec, res, use_synthesis)
    state = {"done": 0}

    def ticker(stage):
        state["done"] = 0
        if progress:
            progress(stage, 0, totals[stage])

        def tick():
            state["done"] += 1
            if progress:
                progress(stage, state["done"], totals[stage])
        return tick

    timings = {}
    out = {"timings": timings}

    def run(key, stage, fn, *args):
        t = time.perf_counter()
        out[key] = fn(*args)
        timings[stage] = time.perf_counter() - t

    run("table", "table stiff_results", stiff_table, spec, res, use_synthesis,
        ticker("table stiff_results"))
    run("sens", "sensitivity", sensitivity, spec, res, use_synthesis, ticker("sensitivity"),
        out["table"])
    run("no_cff", "fig max_stiff_no_cff", fig_max_stiff_no_cff, spec, res,
        ticker("fig max_stiff_no_cff"))
    run("cmp", "fig max_stiff_compare", fig_max_stiff_compare, spec, res,
        ticker("fig max_stiff_compare"))
    run("zr", "fig z-region_cff_comparison", fig_z_region, spec, res,
        ticker("fig z-region_cff_comparison"))
    run("sim_col", "simulation column", simulation_column, spec, out["table"],
        ticker("simulation column"))
    run("coupled", "table coupled_stab_table", coupled_stability_table, spec, quick, progress)
    run("po", "fig PO_results", po_results, spec, out["table"], quick, ticker("fig PO_results"))
    return out


def _write_tables(_write, table, sens, no_cff, cmp_, zr, K) -> None:
    """The CSV files of the table, the sensitivity and the three swept figures."""
    rows = []
    for r in table:
        for port in ("spring", "load"):
            e = r[port]
            p = r.get("paper")
            rows.append([r["architecture"], r["feedforward"], port, e["k_imp_ratio"], e["rendered_ratio"],
                         e["k_imp_ratio_method"], e["grid_k_imp_ratio"], e["grid_rendered_ratio"],
                         e.get("synth_k_imp_ratio", math.nan), e.get("synth_rendered_ratio", math.nan),
                         p[port] if p else math.nan,
                         (e["k_imp_ratio"] / p[port]) if p else math.nan])
    _write("sensitivity.csv", _csv(
        ["reading", "row", "architecture", "feedforward", "load_k_imp_ratio", "method",
         "at_spec_k_imp_bound", "paper_load"],
        [[r["reading"], r["row"], r["architecture"], r["feedforward"], r["k_imp_ratio"], r["method"],
          r["at_spec_k_imp_bound"], r["paper"]] for r in sens]))
    _write("stiff_results.csv", _csv(
        ["architecture", "feedforward", "port", "k_imp_ratio", "rendered_ratio", "method",
         "grid_k_imp_ratio", "grid_rendered_ratio", "synth_k_imp_ratio", "synth_rendered_ratio",
         "paper", "ours_k_imp_over_paper"], rows))

    rows = []
    for key, sr in no_cff["series"].items():
        for sweep, xs, ms in (("f_dob_hz", no_cff["f_dob_hz"], sr["vs_f"]), ("K_p", no_cff["K_p"], sr["vs_kp"])):
            for x, m in zip(xs, ms):
                g = dict(FIXED)
                g[sweep] = x
                rows.append([key, sweep, g["K_p"], g["K_d"], g["f_dob_hz"], m.k_imp / K, m.rendered / K,
                             m.binding_omega])
    _write("max_stiff_no_cff.csv", _csv(["structure", "swept", "K_p", "K_d_s", "f_dob_hz",
                                         "k_imp_ratio", "rendered_ratio", "binding_omega_rad_s"], rows))
    rows = [[key, x, COMPARE["K_d"], COMPARE["f_dob_hz"], m.k_imp / K, m.rendered / K, m.binding_omega]
            for key, ms in cmp_["series"].items() for x, m in zip(cmp_["K_p"], ms)]
    _write("max_stiff_compare.csv", _csv(["structure", "K_p", "K_d_s", "f_dob_hz", "k_imp_ratio",
                                          "rendered_ratio", "binding_omega_rad_s"], rows))
    rows = [[key, x, FIXED["K_d"], FIXED["f_dob_hz"], k, z, bw]
            for key, sr in zr["series"].items()
            for x, k, z, bw in zip(zr["K_p"], sr["k_imp"], sr["z_region"], sr["bandwidth_hz"])]
    _write("z-region_cff_comparison.csv", _csv(["structure", "K_p", "K_d_s", "f_dob_hz",
                                                "max_k_imp_N_per_m", "z_region_rad_s",
                                                "torque_bandwidth_hz"], rows))
    rows = [[key, w, zl, zu] for key, sr in zr["series"].items()
            for w, zl, zu in zip(zr["omega"], sr["abs_z_l"], sr["abs_z_u"])]
    _write("z-region_cff_comparison_bode.csv", _csv(["structure", "omega_rad_s", "abs_z_l_N_s_per_m",
                                                     "abs_z_u_N_s_per_m"], rows))


def _write_figures(_write, st: dict, K: float, progress=None) -> None:
    """The figures (PNG and SVG), and the simulation files when those stages ran;
    ``progress`` as in :func:`reproduce` (stage "figures (PNG and SVG)")."""
    no_cff, cmp_, zr, po, coupled = st["no_cff"], st["cmp"], st["zr"], st["po"], st["coupled"]
    stage, total, done = "figures (PNG and SVG)", 3 + bool(po["available"]), [0]
    if progress:
        progress(stage, 0, total)

    def _write_figure(stem: str, fig) -> None:
        for name, data in figure_files(stem, fig).items():
            _write(name, data)
        done[0] += 1
        if progress:
            progress(stage, done[0], total)

    _write_figure("max_stiff_no_cff", plot_no_cff(no_cff, K))
    _write_figure("max_stiff_compare", plot_compare(cmp_, K))
    _write_figure("z-region_cff_comparison", plot_z_region(zr))

    if po["available"]:
        rows = [[key, run["factor"], run["K_imp"], tt, el, es]
                for key, sr in po["series"].items() for run in sr["runs"]
                for tt, el, es in zip(run["t"], run["E_load"], run["E_spring"])]
        _write("PO_results.csv", _csv(["structure", "k_imp_factor", "K_imp_N_per_m", "t_s",
                                       "E_load_J", "E_spring_J"], rows))
        _write_figure("PO_results", plot_po(po))
    if coupled["available"]:
        rows = [[st, port, c["false_positive"], c["false_negative"], c["true_positive"],
                 c["true_negative"], c["n"], *PAPER_COUPLED[port].get(st.split("/")[0], ("", ""))]
                for st, per in coupled["by_setting"].items() for port, c in per.items()]
        _write("coupled_stab_table.csv", _csv(["structure", "port", "FP", "FN", "TP", "TN", "n",
                                               "paper_FP", "paper_FN"], rows))


def reproduce(spec_path: str | Path, out_dir: str | Path, quick: bool = False,
              progress: Optional[Callable[[str, int, int], None]] = None,
              use_synthesis: Optional[bool] = None, force: bool = False) -> Reproduction:
    """Regenerate the paper's tables and figures into ``out_dir``.

    ``progress(stage, done, total)`` is called as work completes.  ``use_synthesis``
    None uses :func:`synth.synthesis.synthesize.synthesize` for the table when it is importable and
    the run is not ``quick`` (the quick run uses the exact box grid only, and the end
    points of the paper's validation grid).  Every file goes through
    :func:`synth.deploy.writer.write_atomic`: an existing file in ``out_dir`` is refused
    before any work unless ``force`` (:func:`check_out_dir`), a link never followed.
    """
    from ..deploy.writer import write_atomic
    from ..errors import OutputError

    t0 = time.perf_counter()
    spec = load_spec(spec_path)
    res = Resolution.make(quick)
    out = check_out_dir(out_dir, force)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(f"{out}: cannot create the directory: {e.strerror}") from None
    if use_synthesis is None:  # the quick (CI) run uses the exact grid only
        use_synthesis = (not quick) and _synthesis_available()
    K = spec.plant.K

    st = _run_stages(spec, res, quick, use_synthesis, progress)
    table, sens, zr, po = st["table"], st["sens"], st["zr"], st["po"]

    files = []

    def _write(name: str, data) -> None:
        write_atomic(out / name, data, force)
        files.append(name)

    _write_tables(_write, table, sens, st["no_cff"], st["cmp"], zr, K)

    _write_figures(_write, st, K, progress)
    sim = {"column": st["sim_col"], "coupled": st["coupled"],
           "po": {k: v for k, v in po.items() if k != "series"} | (
               {"summary": {key: [{kk: run[kk] for kk in ("factor", "K_imp", "E_min", "violated", "verdict")}
                                  for run in sr["runs"]] for key, sr in po["series"].items()}}
               if po["available"] else {})}
    seconds = time.perf_counter() - t0
    results = {
        "spec": spec.name, "spec_sha256": spec.source_hash, "quick": quick,
        "resolution": res.__dict__, "used_synthesize": use_synthesis,
        "seconds": seconds, "timings": st["timings"], "python": platform.python_version(),
        "fixed_gains_fig_no_cff_and_z_region": FIXED, "fixed_gains_fig_compare": COMPARE,
        "stiff_results": table,
        "sensitivity": sens,
        "z_region_fixed_gains": {k: {"k_imp": _nan(v["k_imp_fixed"]), "z_region": v["z_region_fixed"],
                                     "bandwidth_hz": v["bandwidth_fixed_hz"]}
                                 for k, v in zr["series"].items()},
        "simulation": sim,
    }
    _write("results.json", json.dumps(jsonable(results), indent=2, allow_nan=False))
    _write("REPORT.md", report_markdown(results, table, zr, K, po))
    return Reproduction(out, quick, seconds, table, files, results)


def jsonable(o):
    """``o`` for JSON: tuples as lists, keys as strings, numpy scalars as Python numbers,
    non-finite floats as None."""
    if isinstance(o, dict):
        return {str(k): jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonable(v) for v in o]
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, np.generic):
        return jsonable(o.item())
    return o


def _coupled_markdown(c) -> str:
    if not c["available"]:
        return ("Not reproduced: " + c["reason"] + ".  The paper reports, over 80 experiments, "
                "FP/FN = 0/12 (DOBm) and 0/15 (DOBt) for spring-port passivity and 0/0 and 1/0 "
                "for load-port passivity.")
    st = c["settings"]
    lines = ["| structure | port | FP (ours) | FN (ours) | n | FP (paper) | FN (paper) |",
             "|---|---|---|---|---|---|---|"]
    for s_, per in c["by_setting"].items():
        for port, n in per.items():
            p = PAPER_COUPLED[port].get(s_.split("/")[0])
            lines.append(f"| {s_} | {port} | {n['false_positive']} | {n['false_negative']} | {n['n']} | "
                         f"{p[0] if p else '-'} | {p[1] if p else '-'} |")
    envs = ", ".join(f"K_e = {e['stiffness_N_per_m']:g} N/m, B_e = {e['damping_Ns_per_m']:g} N s/m"
                     for e in st["environments"])
    conf = c["confirmations"]
    agree = sum(x["agree"] for x in conf)
    return ("\n".join(lines) + "\n\n" +
            f"Per controller setting ({st['n_settings_per_structure']} per structure: K_p in {st['K_p']}, "
            f"K_d in {st['K_d']} s, f_dob in {st['f_dob_hz']} Hz, K_imp = {st['K_imp']:g} N/m, "
            f"B_imp = {st['B_imp']:g} N s/m, the paper's ranges); a setting counts as stable if it is "
            f"coupled-stable with every environment ({envs}).  Ground truth: {c['ground_truth']}"
            + (f"; {agree} of {len(conf)} sampled cases confirmed by time-domain simulation." if conf else
               "; no time-domain confirmation in the quick run.")
            + ("\n\n" + "\n".join(f"- note: {n}" for n in c["notes"]) if c["notes"] else ""))


def _sens_markdown(sens) -> str:
    rows = {}
    for r in sens:
        rows.setdefault(r["reading"], {})[r["row"]] = r
    lines = ["| reading | no DOB | DOBm | DOBt (P_t^-1 Q) |", "|---|---|---|---|"]
    lines.append("| paper | " + " | ".join(f"{PAPER_STIFF[a]['load']:g}" for a in ("none", "dobm", "dobt")) + " |")
    for name, per in rows.items():
        cells = []
        for a in ("none", "dobm", "dobt"):
            r = per.get(a)
            cells.append("n/a" if r is None else
                         (f">= {r['k_imp_ratio']:.4g} (spec K_imp bound)" if r["at_spec_k_imp_bound"]
                          else f"{r['k_imp_ratio']:.4g}"))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _zregion_rows(zr, K) -> list[str]:
    zrows = []
    for key, v in zr["series"].items():
        a, f = key.split("/")
        z = v["z_region_fixed"]
        zrows.append(f"| {label(a, f)} | {_fmt(v['k_imp_fixed'] / K if math.isfinite(v['k_imp_fixed']) else math.nan)} "
                     f"| {_fmt(z['value'], 6) if z else 'no passive K_imp'} | "
                     f"{_fmt(z['error_bound'], 2) if z else '-'} | {_fmt(v['bandwidth_fixed_hz'])} |")
    return zrows


def _simulation_markdown(col) -> str:
    if not col["available"]:
        return ("Simulation column not reported: " + col["reason"] + ".  The paper reports "
                "1.93 / 1.93 / 1.85 (simulation) and ~1.7 / ~1.8 / ~1.65 (experiment).")
    simtab = ["| row | ours: max coupled-stable K_imp/K | paper simulation | paper experiment |",
              "|---|---|---|---|"]
    for a, v in col["rows"].items():
        simtab.append(f"| {ARCH_LABEL[a]} | {_fmt(v['eigen_max_ratio'])} | "
                      f"{PAPER_STIFF[a]['simulation']:g} | ~{PAPER_STIFF[a]['experiment']:g} |")
    envs = next(iter(col["rows"].values()))["environments"] if col["rows"] else []
    return ("\n".join(simtab) + "\n\nOurs: the largest K_imp such that every K_imp' in [0, K_imp] "
            "is coupled-stable (exact Routh test of the coupled characteristic polynomial) with "
            "each linear environment (K_e [N/m], B_e [N s/m]) in " + str(envs) + ", at the gains of "
            "the load-port optimum of the row.  The paper does not state its simulation's "
            "environment.")


def _po_markdown(po) -> str:
    if not (po and po.get("available")):
        return "Not reproduced: " + (po or {}).get("reason", "simulator not available") + "."
    lines = ["| structure | K_imp / load max | min E_load [J] | min E_spring [J] | load violated | detector |",
             "|---|---|---|---|---|---|"]
    for key, sr in po["series"].items():
        for run in sr["runs"]:
            lines.append(f"| {key} | {run['factor']:g} | {run['E_min']['load']:.3g} | "
                         f"{run['E_min']['spring']:.3g} | {run['violated']['load']} | {run['verdict']} |")
    return ("![passivity observer](PO_results.png)\n\nData: `PO_results.csv`.  Hammer strike "
            f"(scenario `hammer`, defaults of `synth.spec.simulation.HammerSpec`), {po['config']['controller']} "
            f"controller, {po['config']['duration_s']} s, at the load-port optimum gains of each row, "
            f"K_imp = {', '.join(f'{f:g}' for f in PO_FACTORS)} x its load-port maximum.  Passivity "
            f"observer E(t) = integral of force x load velocity; E < -{sr['runs'][0]['tolerance_J']:g} J "
            "counts as a violation.\n\n" + "\n".join(lines))


def report_markdown(results: dict, table, zr, K, po=None) -> str:
    """REPORT.md of a reproduction: every table and figure, ours beside the paper's."""
    sim = results["simulation"]
    zrows = _zregion_rows(zr, K)
    method = ("`synthesize` (CasADi/IPOPT, certified) and an exact grid over the box; the larger "
              "certified value is reported" if results["used_synthesize"] else
              "an exact grid over the box (`synthesize` was not available): a certified lower "
              "bound on the box optimum")
    simtxt = _simulation_markdown(sim["column"])
    potxt = _po_markdown(po)
    return f"""# Reproduction of Haninger, Asignacion & Oh (ICRA 2020)

Generated by `synth reproduce` from `{results['spec']}` (sha256 `{results['spec_sha256'][:12]}`),
{'quick (reduced-resolution) run' if results['quick'] else 'full run'}, in {results['seconds']:.1f} s.
Every value is computed by synth; the paper's values are printed beside ours, nothing is tuned.

## Table stiff_results: maximum normalised stiffness

Optimum over the spec's gain box (K_p in [0.1, 10], K_d in [0.01, 0.1] s, f_dob in
[10, 100] Hz, B_imp = 0) by {method}.  K_imp/K is the impedance-controller
stiffness, rendered/K the rendered DC stiffness lim |w Z_s| (the paper's eq. 3),
each maximised separately.  The paper's rows use the C_ff of each original
implementation (no DOB and DOBm: C_ff = 0; DOBt: C_ff = P_t^-1 Q); the proposed-C_ff
rows have no paper value.  The paper's column most plausibly means K_imp/K (see
`docs/reproduction.md`).

{table_markdown(table)}
Z-region (load port, Z_u at the optimum's K_imp) and torque-tracking bandwidth of the
load-port K_imp optimum of each row:

{metrics_markdown(table)}
### Alternative readings of the paper (load port, K_imp/K)

Each row is a reading of a point the paper leaves open; none is fitted to the paper's numbers.

{_sens_markdown(results["sensitivity"])}

### Simulation column

{simtxt}

## Fig. max_stiff_no_cff

![max stiffness without C_ff](max_stiff_no_cff.png)

Data: `max_stiff_no_cff.csv`.  Fixed: K_d = {FIXED['K_d']} s and (a) K_p = {FIXED['K_p']},
(b) f_dob = {FIXED['f_dob_hz']} Hz; B_imp = 0.  DOBt with C_ff = P_t^-1 Q is drawn as well.

## Fig. z-region_cff_comparison

![Z-region with and without C_ff](z-region_cff_comparison.png)

Data: `z-region_cff_comparison.csv`, `z-region_cff_comparison_bode.csv`.  Z-region =
integral of |ln|Z_u/Z_l|| over w in [0, inf) [rad/s], Z_l at K_imp = 0, Z_u at the
maximum K_imp passive at the load port; quadrature error + head + tail bound in the
table.  Gains K_p = {FIXED['K_p']}, K_d = {FIXED['K_d']} s, f_dob = {FIXED['f_dob_hz']} Hz.

| structure | max K_imp/K | Z-region [rad/s] | error bound [rad/s] | torque bandwidth [Hz] |
|---|---|---|---|---|
{chr(10).join(zrows)}

## Fig. max_stiff_compare

![max stiffness with and without C_ff](max_stiff_compare.png)

Data: `max_stiff_compare.csv`.  K_d = {COMPARE['K_d']} s, f_dob = {COMPARE['f_dob_hz']} Hz,
B_imp = 0 (the paper's caption), load port.

## Table coupled_stab_table

{_coupled_markdown(sim['coupled'])}

## Fig. PO_results

{potxt}

## Timing

{chr(10).join(f'- {k}: {v:.1f} s' for k, v in results['timings'].items())}
"""

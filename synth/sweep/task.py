"""One sweep task: a candidate's synthesis (every structure of the spec) as plain rows.

:func:`run_candidate` runs on a Dask worker.  It calls
:func:`synth.synthesis.synthesize.synthesize` on the candidate's spec, the code path of
``synth synthesize``, and turns each :class:`StructureResult` into a row through its own
``to_dict()`` (the document ``synth synthesize --json`` prints), so a row's status, gains,
ratios, margin and worst frequency are those of ``synth synthesize`` on that candidate.
It never raises: any error becomes one row per structure with status ``error`` and the
message.
"""
from __future__ import annotations

import math
import os
import resource
import socket
import time
import traceback

from ..spec.sweep import PLANT_KEYS

GAINS = ("K_p", "K_d", "f_dob_hz", "B_imp", "K_imp")
#: every row's columns, in order (the Parquet schema: synth.sweep.store.SCHEMA)
ROW_KEYS = (PLANT_KEYS + ("motor", "rated_torque", "mass", "reflected_inertia", "architecture",
            "feedforward", "structure", "status", "solver_status") + GAINS
            + ("rendered_stiffness", "rendered_ratio", "k_imp_ratio", "margin", "worst_omega",
               "passive", "sampled_margin", "sampled_verdict", "objective_value", "upper_bound",
               "gap", "torque_bandwidth_hz", "z_region", "seconds", "metric_seconds", "message"))


def reflected_inertia(params: dict) -> float:
    """Motor inertia seen in spring coordinates, J_m / N^2 [kg] (rotary: [kg m^2]): with
    N the spring deflection per motor angle, the motor's kinetic energy J_m w_m^2 / 2 is
    (J_m / N^2) v^2 / 2 at spring-side velocity v = N w_m (docs/model.md)."""
    return params["J_m"] / params["N"] ** 2


def _base(c: dict, architecture, feedforward) -> dict:
    m = c.get("motor") or {}
    row = dict.fromkeys(ROW_KEYS)
    row.update({k: c["params"][k] for k in PLANT_KEYS})
    row.update(motor=m.get("name"), rated_torque=m.get("rated_torque"), mass=m.get("mass"),
               reflected_inertia=reflected_inertia(c["params"]), architecture=architecture,
               feedforward=feedforward, structure=f"{architecture}/{feedforward}")
    return row


def error_rows(c: dict, message: str) -> list[dict]:
    """One ``error`` row per structure of candidate ``c``."""
    rows = []
    for a, f in c["structures"]:
        row = _base(c, a, f)
        row.update(status="error", message=message)
        rows.append(row)
    return rows


def _metrics(r, port: str) -> tuple:
    """Torque bandwidth [Hz] and Z-region [rad/s] (at the largest passive K_imp at
    ``port``) of a certified design, each None where undefined; and the seconds taken."""
    from ..certification.metrics import MetricError, torque_bandwidth, z_region

    t0 = time.perf_counter()
    bw = zr = None
    notes = []
    try:
        bw = torque_bandwidth(r.design).f_hz
    except (MetricError, ValueError, ArithmeticError) as e:
        notes.append(f"torque bandwidth: {e}")
    if r.design.gains.B_imp == 0.0:  # with B_imp > 0 the Z-region diverges (metrics.py)
        try:
            zr = z_region(r.design, port)
        except (MetricError, ValueError, ArithmeticError) as e:
            notes.append(f"Z-region: {e}")
    return bw, zr, time.perf_counter() - t0, notes


def result_row(c: dict, r, port: str) -> dict:
    """The row of one StructureResult ``r`` of candidate ``c``."""
    d = r.to_dict()
    row = _base(c, d["architecture"], d["feedforward"])
    row.update(status=d["status"], solver_status=d["solver_status"], seconds=d["seconds"],
               rendered_stiffness=d["rendered_stiffness"], rendered_ratio=d["rendered_ratio"],
               k_imp_ratio=d["k_imp_ratio"], objective_value=d["objective_value"],
               message=d["message"])
    if d["gains"] is not None:
        row.update(d["gains"])
    cert = d["certificate"]
    if cert is not None:
        row.update(margin=cert["margin"], worst_omega=cert["worst_omega"], passive=cert["passive"])
    else:  # the best design's margin, for structures without a certified design
        row.update(margin=d["best_margin"],
                   worst_omega=None if math.isnan(r.best_margin_omega) else r.best_margin_omega)
    if d["sampled"] is not None:
        row.update(sampled_margin=d["sampled"]["margin"], sampled_verdict=d["sampled"]["verdict"])
    for k in ("upper_bound", "gap"):   # present once synthesis reports them
        v = getattr(r, k, None)
        row[k] = None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)
    if d["status"] == "certified" and r.design is not None:
        bw, zr, secs, notes = _metrics(r, port)
        row.update(torque_bandwidth_hz=bw, z_region=zr, metric_seconds=secs)
        if notes:
            row["message"] = "; ".join(([row["message"]] if row["message"] else []) + notes)
    return {k: float(v) if hasattr(v, "dtype") else v for k, v in row.items()}  # no numpy scalars


def peak_rss_mb() -> float:
    """Peak resident memory of this process [MB] (getrusage; Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_candidate(c: dict) -> dict:
    """Synthesise candidate ``c`` (a dict of :func:`synth.sweep.plan.load_plan`); returns
    ``{"key", "rows", "seconds", "worker", "peak_rss_mb"}``.  Never raises."""
    t0 = time.perf_counter()
    try:
        from ..spec.problem import spec_from_dict
        from ..synthesis.synthesize import synthesize

        spec = spec_from_dict(c["spec"], c["source"])
        result = synthesize(spec)
        rows = [result_row(c, r, result.port) for r in result.results]
    except Exception as e:  # noqa: BLE001 - a failed candidate is a row, never a crash
        msg = " ".join(str(e).split()) or type(e).__name__
        if not isinstance(e, _expected()):
            msg = f"{type(e).__name__}: {msg} (at {traceback.extract_tb(e.__traceback__)[-1].name})"
        rows = error_rows(c, msg)
    return {"key": c["key"], "rows": rows, "seconds": time.perf_counter() - t0,
            "worker": f"{socket.gethostname()}:{os.getpid()}", "peak_rss_mb": peak_rss_mb()}


def _expected() -> tuple:
    from ..errors import SynthError

    return (SynthError,)

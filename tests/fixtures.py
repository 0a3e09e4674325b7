"""Shared test fixtures, imported as a module: ``from tests.fixtures import RFSEA``.

The paper plant is read from ``problems/rfsea_icra2020_continuous.yaml`` (the paper's Table
sys_params in spring coordinates, docs/model.md), never typed out again; the variants
below change only the nominal motor model the DOB inverts.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from synth.model.core import Design, Gains, Plant, Structure
from synth.spec.problem import load_spec

ROOT = Path(__file__).resolve().parents[1]
PAPER_SPEC = ROOT / "problems" / "rfsea_icra2020_continuous.yaml"

# The RFSEA of the paper (Haninger, Asignacion & Oh, ICRA 2020, Table sys_params).
RFSEA: Plant = load_spec(PAPER_SPEC).plant_model
# Its physical parameters as keyword arguments (for Plant(**RFSEA_PARAMS, Jh_m=...)).
RFSEA_PARAMS = {k: getattr(RFSEA, k) for k in ("J_m", "B_m", "J_l", "B_l", "K", "N")}
# A 20 % / -30 % nominal-model mismatch (the DOB inverts Jh_m, Bh_m).
RFSEA_MISMATCH = replace(RFSEA, Jh_m=RFSEA.J_m * 1.2, Bh_m=RFSEA.B_m * 0.7)
# Nominal model off by 10 % / 20 %, so Jh_m/Bh_m cannot be confused with J_m/B_m.
RFSEA_OFF = replace(RFSEA, Jh_m=7.04e-6, Bh_m=7.2e-5)
# The controller's whole model off: motor as RFSEA_MISMATCH, spring +15 %, gearing -10 %
# (Kh, Nh: DOBt's Pt^-1, the feedforwards and the gain scale), so that no controller block
# can be confused with the plant's K, N.
RFSEA_MODEL_OFF = replace(RFSEA_MISMATCH, Kh=RFSEA.K * 1.15, Nh=RFSEA.N * 0.9)

# The seven distinct loops (none/original and dobm/original are none/zero and dobm/zero).
STRUCTURES = [("none", "zero"), ("none", "proposed"), ("dobm", "zero"), ("dobm", "proposed"),
              ("dobt", "zero"), ("dobt", "original"), ("dobt", "proposed")]


def make_design(arch, ff, plant=RFSEA, convention="normalized", **gains) -> Design:
    """A design of ``plant``: K_p = 1, K_d = 0.05 s, f_dob = 50 Hz, K_imp = K/2 unless given."""
    g = dict(K_p=1.0, K_d=0.05, f_dob_hz=50.0, K_imp=0.5 * plant.K, B_imp=0.0, q_damping=1.0)
    g.update(gains)
    return Design(plant, Structure(arch, ff, convention), Gains(**g))

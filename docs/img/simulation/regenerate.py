"""Redraw two of the simulation figures of docs/simulation.md with the current figure code
(synth.sim.plots.figure): the fixed_load step of dobm/zero (its 0.1 s transient zoomed in
an inset) and the divergence of dobt/original against a bilateral 1e5 N/m wall (axes
with SI prefixes, no offset).

    python docs/img/simulation/regenerate.py
"""
from __future__ import annotations

from pathlib import Path

from synth.model.core import Design, Gains, Structure
from synth.plot.render import write_figure
from synth.sim.plots import figure
from synth.sim.simulate import simulate
from synth.spec.problem import load_spec
from synth.spec.simulation import parse_simulation

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]


def main() -> None:
    ps = load_spec(ROOT / "problems" / "rfsea_fixed.yaml")
    cfg = parse_simulation(ps.simulation).model_dump()
    plant = ps.plant_model
    step = Design(plant, Structure("dobm", "zero"), Gains(1.0, 0.05, 50.0, 0.5 * plant.K, 0.0))
    write_figure(figure(simulate(step, cfg, scenario="fixed_load")), HERE / "fixed_load_dobm.png",
                 force=True, dpi=110)
    wall = {**cfg, "collision": {**cfg["collision"], "unilateral": False,
                                 "wall_stiffness_N_per_m": 1e5}}
    bad = Design(plant, Structure("dobt", "original"), Gains(10.0, 0.01, 10.0, 1000.0, 0.1))
    write_figure(figure(simulate(bad, wall, scenario="collision")),
                 HERE / "collision_dobt_bilateral_1e5.png", force=True, dpi=110)


if __name__ == "__main__":
    main()

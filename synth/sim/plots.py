"""The figure of a simulation run, in the style of :mod:`synth.plot.render` (a
matplotlib ``Figure`` on the Agg canvas, no pyplot), rendered to bytes in memory and
written by :mod:`synth.deploy.writer`."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..plot.render import PAGE, new_figure, styled
from ..units import units_of

if TYPE_CHECKING:
    from .simulate import SimResult


def plot_paths(path) -> list:
    """The files :func:`plot` writes for ``path``: the file itself and, for a ``.png``,
    the SVG beside it (same stem)."""
    from pathlib import Path

    path = Path(path)
    return [path] + ([path.with_suffix(".svg")] if path.suffix.lower() == ".png" else [])


def plot(res: SimResult, path, force: bool = False) -> list:
    """Write :func:`figure` of ``res`` to each of :func:`plot_paths` (format from the
    suffix, through :func:`synth.deploy.writer.write_atomic`: no link followed, no
    partial file); return the paths written."""
    from ..plot.render import write_figure

    fig = figure(res)
    return [write_figure(fig, p, force, dpi=110) for p in plot_paths(path)]


def figure_png(res: SimResult) -> bytes:
    """:func:`figure` as PNG bytes (rendered in memory; matplotlib opens no file)."""
    from ..plot.render import figure_bytes

    return figure_bytes(figure(res), "png", dpi=110)


@styled
def figure(res: SimResult):
    """A four-panel figure: positions, forces, motor torque, passivity-observer energies."""
    s, t = res.series, res.t
    fig, ax = new_figure(4, 1, width=PAGE, height=8.5, sharex=True)
    ax[0].plot(t, s["x_l"] * 1e3, label="load position $x_l$")
    ax[0].plot(t, s["x_ref"] * 1e3, "--", label="impedance reference $x_{ref}$")
    if res.wall_position is not None:
        ax[0].axhline(res.wall_position * 1e3, color="k", lw=2,
                      label="wall surface" if res.wall_unilateral else "wall rest position (bilateral)")
    if "x_h" in s:
        ax[0].plot(t, s["x_h"] * 1e3, ":", label="hammer position")
        lo, hi = np.min(s["x_l"]), np.max(s["x_l"])
        pad = max(hi - lo, 1e-6)
        ax[0].set_ylim((lo - pad) * 1e3, (hi + pad) * 1e3)
    u = units_of(res.design.plant.kind)
    ax[0].set_ylabel(f"position [{u.position_milli}]\n(+ into actuator)")
    ax[0].legend(loc="best")
    ax[1].plot(t, s["tau_s"], label=r"spring force $\tau_s$")
    ax[1].plot(t, s["tau_e"], label=r"environment force $\tau_e$", alpha=0.8)
    ax[1].set_ylabel(f"force [{u.force}]")
    ax[1].legend(loc="best")
    ax[2].plot(t, s["u"] * 1e3, label="motor torque $u$ (applied)")
    if np.any(s["d"] != 0):
        ax[2].plot(t, s["d"] * 1e3, label="disturbance $d$")
    ax[2].set_ylabel("torque [mN m]")
    ax[2].legend(loc="best")
    ax[3].plot(t, res.energy["load"], label=r"load port $\int \tau_e \omega_l\,dt$")
    ax[3].plot(t, res.energy["spring"], label=r"spring port $\int \tau_s \omega_l\,dt$")
    ax[3].axhline(0.0, color="k", lw=0.8)
    ax[3].axhline(-res.energy_tolerance, color="r", lw=0.8, ls=":", label="tolerance")
    ax[3].set_ylabel("PO energy [J]")
    ax[3].set_xlabel("time [s]")
    ax[3].legend(loc="best")
    v = res.verdict
    g = res.design.gains
    em = res.energy_min
    fig.suptitle(
        f"{res.scenario}: {res.design.structure.label}, $K_p$={g.K_p:g}, $K_d$={g.K_d:g} s, "
        f"$f_{{dob}}$={g.f_dob_hz:g} Hz, $K_{{imp}}$={g.K_imp:.4g} {u.stiffness}, "
        f"$B_{{imp}}$={g.B_imp:g} {u.damping}\n"
        f"{res.controller} controller at {res.sample_rate_hz:g} Hz, delay {res.delay_samples}  |  "
        f"verdict: {v.kind.upper()}  |  peak force {res.metrics.get('peak_force', 0):.4g} {u.force}  |  "
        f"min E: load {em['load']:.3g} J, spring {em['spring']:.3g} J", fontsize=8)
    return fig



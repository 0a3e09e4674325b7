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


def _transient_window(res: SimResult):
    """(t0, t1) [s] around a reference step whose transient is short against the run:
    from just before the step to 1.5 x the time |tau_s - final| takes to stay within 2 %
    of the step; None without a step or when the transient spans a quarter of the run."""
    t, tau = res.t, res.series["tau_s"]
    x_ref = res.series["x_ref"]
    moved = np.flatnonzero(x_ref != x_ref[0])
    if not moved.size or not np.all(np.isfinite(tau)):
        return None
    t_step = t[moved[0]]
    final, start = tau[-1], tau[moved[0] - 1] if moved[0] > 0 else tau[0]
    band = 0.02 * abs(final - start)
    if band == 0:
        return None
    outside = np.flatnonzero(np.abs(tau - final) > band)
    t_settle = t[outside[-1]] if outside.size else t_step
    width = max(1.5 * (t_settle - t_step), 20 * (t[1] - t[0]))
    t0, t1 = max(t[0], t_step - 0.1 * width), t_step + width
    if t1 - t0 > 0.25 * (t[-1] - t[0]):
        return None
    return t0, t1


def _zoom(ax, t, ys, window) -> None:
    """An inset of ``ax`` drawing ``ys`` (same colours as the panel) on ``window``."""
    from ..plot.render import plain_axis

    inset = ax.inset_axes([0.3, 0.3, 0.45, 0.62])
    keep = (t >= window[0]) & (t <= window[1])
    for k, y in enumerate(ys):
        inset.plot(t[keep], y[keep], color=f"C{k}", alpha=1.0 if k == 0 else 0.8)
    inset.set_xlim(*window)
    inset.set_title(f"zoom: {window[0]:.3g} to {window[1]:.3g} s", fontsize=6, pad=2)
    inset.tick_params(labelsize=6)
    plain_axis(inset, "y")


@styled
def figure(res: SimResult):
    """A four-panel figure: positions, forces, motor torque, passivity-observer energies.

    Each axis takes the SI prefix that suits its data (:func:`synth.plot.render.si_scale`:
    a diverging run reads in MN m, not mN m x 1e7) and shows no offset; a reference step
    whose transient is short against the run gets an inset zoomed on it (forces panel)."""
    from ..plot.render import plain_axis, si_scale

    s, t = res.series, res.t
    u = units_of(res.design.plant.kind)
    fig, ax = new_figure(4, 1, width=PAGE, height=8.5, sharex=True)
    pos = [s["x_l"], s["x_ref"]] + ([s["x_h"]] if "x_h" in s else [])
    fx, xunit = si_scale(np.concatenate(pos), u.position)
    ax[0].plot(t, s["x_l"] * fx, label="load position $x_l$")
    ax[0].plot(t, s["x_ref"] * fx, "--", label="impedance reference $x_{ref}$")
    if res.wall_position is not None:
        ax[0].axhline(res.wall_position * fx, color="k", lw=2,
                      label="wall surface" if res.wall_unilateral else "wall rest position (bilateral)")
    if "x_h" in s:
        ax[0].plot(t, s["x_h"] * fx, ":", label="hammer position")
        lo, hi = np.min(s["x_l"]), np.max(s["x_l"])
        pad = max(hi - lo, 1e-6)
        ax[0].set_ylim((lo - pad) * fx, (hi + pad) * fx)
    ax[0].set_ylabel(f"position [{xunit}]\n(+ into actuator)")
    ax[0].legend(loc="best")
    ff, funit = si_scale(np.concatenate([s["tau_s"], s["tau_e"]]), u.force)
    ax[1].plot(t, s["tau_s"] * ff, label=r"spring force $\tau_s$")
    ax[1].plot(t, s["tau_e"] * ff, label=r"environment force $\tau_e$", alpha=0.8)
    ax[1].set_ylabel(f"force [{funit}]")
    ax[1].legend(loc="lower right" if _transient_window(res) is not None else "best")
    window = _transient_window(res)
    if window is not None:
        _zoom(ax[1], t, [s["tau_s"] * ff, s["tau_e"] * ff], window)
    torque = np.concatenate([s["u"], s["d"]])
    fu, uunit = si_scale(torque, "N m")
    ax[2].plot(t, s["u"] * fu, label="motor torque $u$ (applied)")
    if np.any(s["d"] != 0):
        ax[2].plot(t, s["d"] * fu, label="disturbance $d$")
    ax[2].set_ylabel(f"torque [{uunit}]")
    if window is not None:
        _zoom(ax[2], t, [s["u"] * fu] + ([s["d"] * fu] if np.any(s["d"] != 0) else []), window)
    ax[2].legend(loc="upper left" if window is not None else "best")
    fe, eunit = si_scale(np.concatenate([res.energy["load"], res.energy["spring"],
                                         [res.energy_tolerance]]), "J")
    ax[3].plot(t, res.energy["load"] * fe, label=r"load port $\int \tau_e \omega_l\,dt$")
    ax[3].plot(t, res.energy["spring"] * fe, label=r"spring port $\int \tau_s \omega_l\,dt$")
    ax[3].axhline(0.0, color="k", lw=0.8)
    ax[3].axhline(-res.energy_tolerance * fe, color="r", lw=0.8, ls=":", label="tolerance")
    ax[3].set_ylabel(f"PO energy [{eunit}]")
    ax[3].set_xlabel("time [s]")
    ax[3].legend(loc="best")
    for a in ax:
        plain_axis(a, "y")
    v = res.verdict
    g = res.design.gains
    em = res.energy_min
    fig.suptitle(
        f"{res.scenario.replace('_', ' ')}: {res.design.structure.label}, $K_p$={g.K_p:g}, $K_d$={g.K_d:g} s, "
        f"$f_{{dob}}$={g.f_dob_hz:g} Hz, $K_{{imp}}$={g.K_imp:.4g} {u.stiffness}, "
        f"$B_{{imp}}$={g.B_imp:g} {u.damping}\n"
        f"{res.controller} controller at {res.sample_rate_hz:g} Hz, delay {res.delay_samples}  |  "
        f"verdict: {v.kind.upper()}\npeak force {res.metrics.get('peak_force', 0):.4g} {u.force}  |  "
        f"min E: load {em['load']:.3g} J, spring {em['spring']:.3g} J", fontsize=8)
    return fig

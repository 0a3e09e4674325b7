"""The figure of a simulation run (matplotlib; the caller chooses the backend: the CLI
uses Agg), rendered to bytes in memory and written by :mod:`synth.deploy.writer`."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .simulate import SimResult


def plot(res: SimResult, path, force: bool = False) -> None:
    """Write :func:`figure_png` of ``res`` to ``path`` (through
    :func:`synth.deploy.writer.write_atomic`: no link followed, no partial file)."""
    from ..deploy.writer import write_atomic

    write_atomic(path, figure_png(res), force)


def figure_png(res: SimResult) -> bytes:
    """A four-panel figure as PNG bytes: positions, forces, motor torque,
    passivity-observer energies (rendered in memory; matplotlib opens no file)."""
    import matplotlib.pyplot as plt

    s, t = res.series, res.t
    fig, ax = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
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
    ax[0].set_ylabel("position [mm]\n(+ into actuator)")
    ax[0].legend(loc="best", fontsize=8)
    ax[1].plot(t, s["tau_s"], label=r"spring force $\tau_s$")
    ax[1].plot(t, s["tau_e"], label=r"environment force $\tau_e$", alpha=0.8)
    ax[1].set_ylabel("force [N]")
    ax[1].legend(loc="best", fontsize=8)
    ax[2].plot(t, s["u"] * 1e3, label="motor torque $u$ (applied)")
    if np.any(s["d"] != 0):
        ax[2].plot(t, s["d"] * 1e3, label="disturbance $d$")
    ax[2].set_ylabel("torque [mN m]")
    ax[2].legend(loc="best", fontsize=8)
    ax[3].plot(t, res.energy["load"], label=r"load port $\int \tau_e \omega_l\,dt$")
    ax[3].plot(t, res.energy["spring"], label=r"spring port $\int \tau_s \omega_l\,dt$")
    ax[3].axhline(0.0, color="k", lw=0.8)
    ax[3].axhline(-res.energy_tolerance, color="r", lw=0.8, ls=":", label="tolerance")
    ax[3].set_ylabel("PO energy [J]")
    ax[3].set_xlabel("time [s]")
    ax[3].legend(loc="best", fontsize=8)
    v = res.verdict
    g = res.design.gains
    em = res.energy_min
    fig.suptitle(
        f"{res.scenario}: {res.design.structure.label}, K_p={g.K_p:g}, K_d={g.K_d:g} s, "
        f"f_dob={g.f_dob_hz:g} Hz, K_imp={g.K_imp:.4g} N/m, B_imp={g.B_imp:g} N s/m\n"
        f"{res.controller} controller at {res.sample_rate_hz:g} Hz, delay {res.delay_samples}  |  "
        f"verdict: {v.kind.upper()}  |  peak force {res.metrics.get('peak_force', 0):.4g} N  |  "
        f"min E: load {em['load']:.3g} J, spring {em['spring']:.3g} J", fontsize=9)
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    return png_bytes(fig, dpi=110)


def png_bytes(fig, dpi: int = 120) -> bytes:
    """A matplotlib figure as PNG bytes, rendered in memory (no file is opened); the
    figure is closed.  The caller writes the bytes with :func:`synth.deploy.writer.write_atomic`."""
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    return buf.getvalue()

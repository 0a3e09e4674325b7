"""Figures of one design (or of ``synth check``'s results): Re Z_s with the certificate's
worst frequency and margin marked, Bode plots of Z_s and of torque tracking, the Z-region.

Every frequency response comes from :class:`synth.model.core.PortModel`; the worst
frequency and the margin come from the certificate (:class:`synth.certification.certify.Certificate`,
and the exact sampled-data certificate's dict where a rate is stated).  Nothing here
re-derives the physics.  Units follow the plant's kind (:mod:`synth.units`): Z_s in N s/m
or N m s/rad, omega in rad/s.
"""
from __future__ import annotations

import math

import numpy as np

from ..certification.certify import Certificate
from ..model.core import Design, PortModel
from ..units import units_of
from .render import PAGE, new_figure, styled

#: Default frequency span [rad/s] (widened to hold the certificate's worst frequency).
OMEGA_SPAN = (1e-1, 1e5)
MARK = "C3"


def omega_grid(design: Design, marks=(), n: int = 800) -> np.ndarray:
    """A log grid [rad/s] over :data:`OMEGA_SPAN`, widened a decade beyond each finite
    positive frequency in ``marks`` and beyond the DOB cutoff; the marks are grid points."""
    lo, hi = OMEGA_SPAN
    finite = [float(m) for m in marks if m is not None and math.isfinite(m) and m > 0]
    for m in finite + [design.gains.w_q]:
        lo, hi = min(lo, m / 10.0), max(hi, m * 10.0)
    return np.unique(np.concatenate([np.geomspace(lo, hi, n), finite]))


def port_shift(design: Design, port: str) -> float:
    """The certificate's shift: 0 at the spring port, B_l at the load port
    (Re{J_l s + B_l + Z_s} = Re Z_s + B_l; docs/certification.md)."""
    return design.plant.B_l if port == "load" else 0.0


def _port_label(port: str) -> str:
    return (r"$\mathrm{Re}\,Z_s(j\omega) + B_l$" if port == "load"
            else r"$\mathrm{Re}\,Z_s(j\omega)$")


def _port_axis_label(port: str) -> str:
    """The y label (short enough for a panel 2.6 in tall)."""
    return r"$\mathrm{Re}\,Z_s + B_l$" if port == "load" else r"$\mathrm{Re}\,Z_s$"


def draw_re_z(ax, design: Design, cert: Certificate, sampled: dict | None = None) -> None:
    """Re Z_s (+ B_l at the load port) of ``design`` over omega on ``ax``, with the
    certificate's worst frequency and margin marked (and, given ``sampled``, the exact
    sampled-data certificate's numeric margin at its worst frequency, below Nyquist)."""
    pm = PortModel.from_design(design)
    wst = cert.worst_omega
    marks = [wst] + ([sampled["worst_omega"]] if sampled else [])
    w = omega_grid(design, marks)
    y = pm.re_z_spring(w) + port_shift(design, cert.port)
    ax.semilogx(w, y, color="C0", label=_port_label(cert.port))
    ax.axhline(0.0, color="k", lw=0.7)
    m = cert.margin
    ax.axhline(m, color=MARK, lw=0.8, ls="--")
    where = (rf"$\omega$ = {wst:.4g} rad/s" if math.isfinite(wst) else r"$\omega \to \infty$")
    u = units_of(design.plant.kind)
    lab = f"margin {m:.4g} {u.damping} at {where}"
    if math.isfinite(wst) and wst > 0:
        ax.plot([wst], [m], "o", color=MARK, ms=5, label=lab)
        ax.axvline(wst, color=MARK, lw=0.6, ls=":")
    elif math.isfinite(wst):     # the minimum at omega = 0: marked at the left edge
        ax.plot([w[0]], [m], "<", color=MARK, ms=6, label=lab, clip_on=False)
    else:                        # the infimum as omega -> infinity: at the right edge
        ax.plot([w[-1]], [m], ">", color=MARK, ms=6, label=lab, clip_on=False)
    if sampled:
        ws, ms_ = sampled["worst_omega"], sampled["margin"]
        fs, dl = sampled["sample_rate_hz"], sampled["delay_samples"]
        ax.axvline(math.pi * fs, color="0.4", lw=0.6, ls="-.")
        if ws is not None and math.isfinite(ws) and ws > 0 and math.isfinite(ms_):
            ax.plot([ws], [ms_], "s", color="C2", ms=5, mfc="none",
                    label=(f"sampled {fs:g} Hz, delay {dl}: {ms_:.4g} {u.damping}\n"
                           f"(numeric; proof: {sampled['verdict']})"))
    if np.ptp(y) < 1e-9 * max(1.0, float(np.max(np.abs(y)))):   # flat up to round-off
        ax.set_ylim(m - max(1.0, abs(m)), m + max(1.0, abs(m)))
    ax.set_xlabel(r"$\omega$ [rad/s]")
    ax.set_ylabel(_port_axis_label(cert.port) + f" [{u.damping}]")
    verdict = "passive" if cert.passive else "NOT passive"
    ax.set_title(f"{design.structure.label}, {cert.port} port:\n{verdict} (exact, continuous)",
                 loc="left")
    ax.legend(loc="best", fontsize=6, framealpha=0.85)


@styled
def re_z_figure(results, ports=("load",), width: float = PAGE):
    """One figure, a panel per result of :func:`synth.deploy.checks.check_deployment`
    (or :func:`synth.certification.check.check`) and port: Re Z_s with the worst
    frequency and the margin marked."""
    panels = [(r, p) for r in results for p in ports]
    ncols = len(ports) if len(ports) > 1 else (1 if len(panels) == 1 else 2)
    nrows = math.ceil(len(panels) / ncols)
    fig, axs = new_figure(nrows, ncols, width=width, height=2.9 * nrows, squeeze=False)
    for ax, (r, p) in zip(axs.flat, panels):
        draw_re_z(ax, r.design, getattr(r, p), r.exact[p] if r.exact else None)
    for ax in list(axs.flat)[len(panels):]:
        ax.set_visible(False)
    return fig


@styled
def bode_figure(design: Design, width: float = PAGE):
    """Bode plots (magnitude, phase) of Z_s(j omega) and of the torque tracking
    tau_s / tau_ref (load fixed), from :class:`PortModel`."""
    pm = PortModel.from_design(design)
    w = omega_grid(design)
    fig, axs = new_figure(2, 2, width=width, height=4.2, sharex=True)
    for col, (h, name, unit) in enumerate((
            (pm.z_spring(w), r"$Z_s(j\omega)$", units_of(design.plant.kind).damping),
            (pm.torque_tracking(w), r"$\tau_s/\tau_{ref}(j\omega)$, load fixed", "-"))):
        axs[0, col].loglog(w, np.abs(h), color="C0")
        axs[0, col].set_ylabel(f"|{name.split('(')[0]}$| [{unit}]".replace("$$", ""))
        axs[0, col].set_title(name, loc="left")
        axs[1, col].semilogx(w, np.degrees(np.unwrap(np.angle(h))), color="C0")
        axs[1, col].set_ylabel("phase [deg]")
        axs[1, col].set_xlabel(r"$\omega$ [rad/s]")
    fig.suptitle(f"{design.structure.label}: Bode plots", fontsize=8)
    return fig


@styled
def z_region_figure(design: Design, width: float = PAGE):
    """|Z_l| (K_imp = 0) and |Z_u| (the design's K_imp) over omega, the region between
    them shaded; the Z-region value [rad/s] from :func:`synth.certification.metrics.z_region_value`
    in the title when it is defined (B_imp = 0)."""
    from ..certification.metrics import MetricError, z_region_value

    w = omega_grid(design)
    zu = np.abs(PortModel.from_design(design).z_spring(w))
    zl = np.abs(PortModel.from_design(design.with_gains(K_imp=0.0)).z_spring(w))
    fig, ax = new_figure(1, 1, width=width, height=2.8)
    u = units_of(design.plant.kind)
    ax.loglog(w, zu, color="C0", label=rf"$|Z_u|$ ($K_{{imp}}$ = {design.gains.K_imp:.4g} {u.stiffness})")
    ax.loglog(w, zl, color="C1", ls="--", label=r"$|Z_l|$ ($K_{imp}$ = 0)")
    ax.fill_between(w, zl, zu, color="C0", alpha=0.12)
    try:
        zr = z_region_value(design)
        title = f"Z-region {zr.value:.4g} rad/s"
    except MetricError as e:
        title = f"Z-region undefined: {e}"
    ax.set_title(f"{design.structure.label}: {title}", loc="left")
    ax.set_xlabel(r"$\omega$ [rad/s]")
    ax.set_ylabel(rf"$|Z_s(j\omega)|$ [{u.damping}]")
    ax.legend(loc="best")
    return fig

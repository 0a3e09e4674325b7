"""The margin of one design over a plant set: a map over its two most influential
parameters with the robust certificate's worst plant marked (docs/robust.md).

Each cell is the numeric margin ``min_w Re Z_s(jw) (+ B_l)`` of one plant (a dense
frequency grid, :class:`synth.model.core.PortModel`), the other parameters at their worst
sampled values; the figure illustrates, the certificate proves.  ``J_l`` does not enter
``Z_s`` and ``B_l`` enters the load-port margin only as ``+ B_l`` (its worst case is
``B_l = lo``), so they are used only when fewer than two other parameters vary.
"""
from __future__ import annotations

from dataclasses import replace
import math

import numpy as np

from ..model.core import Design, PortModel
from ..units import units_of
from .render import COLUMN, new_figure, styled

_W = np.concatenate([[0.0], np.geomspace(1e-2, 1e7, 600)])


def plant_margin(design: Design, port: str) -> float:
    """Numeric margin of ``design``'s own plant on a dense grid (illustration only)."""
    with np.errstate(all="ignore"):
        re = PortModel.from_design(design).re_z_spring(_W)
    re = np.where(np.isfinite(re), re, -np.inf)
    return float(re.min() + (design.plant.B_l if port == "load" else 0.0))


def influential(design: Design, cert) -> list[str]:
    """The two parameters of the set whose range moves the margin most (each varied alone
    from the worst plant), ``J_l``/``B_l`` last."""
    box = cert.plant_set
    worst = replace(design.plant, **cert.worst_plant)
    spread = {}
    for n, (lo, hi) in box.items():
        if lo < hi and n not in ("J_l", "B_l"):
            ms = [plant_margin(replace(design, plant=replace(worst, **{n: v})), cert.port)
                  for v in (lo, hi)]
            spread[n] = abs(ms[1] - ms[0])
    names = sorted(spread, key=lambda k: -spread[k])
    for n in ("B_l", "J_l"):
        if box[n][0] < box[n][1]:
            names.append(n)
    return names[:2]


@styled
def robust_margin_figure(design: Design, cert, n: int = 25):
    """Matplotlib Figure: the margin over the two most influential parameters of the set
    (log axes), the worst plant marked, the proven lower bound in the title."""
    names = influential(design, cert)
    u = units_of(design.plant.kind)
    fig, ax = new_figure(width=COLUMN + 1.0, height=2.8)
    worst = replace(design.plant, **cert.worst_plant)
    if len(names) < 2:
        ax.text(0.5, 0.5, "fewer than two uncertain parameters", ha="center", va="center",
                transform=ax.transAxes)
        return fig
    a, b = names
    (alo, ahi), (blo, bhi) = cert.plant_set[a], cert.plant_set[b]
    xs, ys = np.geomspace(alo, ahi, n), np.geomspace(blo, bhi, n)
    Z = np.empty((n, n))
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            Z[i, j] = plant_margin(replace(design, plant=replace(worst, **{a: x, b: y})), cert.port)
    mesh = ax.pcolormesh(xs, ys, Z, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=f"margin [{u.damping}]")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(a)
    ax.set_ylabel(b)
    ax.plot([getattr(worst, a)],
            [getattr(worst, b)], marker="x", color="C3", ms=8, mew=2, ls="none",
            label="worst plant")
    ax.legend(loc="best")
    lb = cert.margin_lower_bound
    ax.set_title(f"{design.structure.label} {cert.port} port: {cert.verdict}; margin >= "
                 + ("-" if lb is None or not math.isfinite(lb) else f"{lb:.3g}")
                 + f" (proven), worst {cert.worst_sampled_margin:.3g}", fontsize="small")
    return fig

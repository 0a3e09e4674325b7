"""Units that follow the actuator: a linear SEA (spring in N/m) or a rotary one (N m/rad).

The model is the same for both (docs/model.md, spring coordinates): only the names of the
units change.  A rotary SEA enters its load side in rotary units: K [N m/rad], J_l
[kg m^2], B_l [N m s/rad], and N [rad/rad] = 1 / gear ratio (spring deflection per motor
angle); the motor side is rotary in both kinds.  Every table, plot, report and export
labels its numbers with the :class:`Units` of the plant's ``kind``.
"""
from __future__ import annotations

from dataclasses import dataclass

KINDS = ("linear", "rotary")


@dataclass(frozen=True)
class Units:
    """Unit names of one kind of actuator (the load side; the motor side is rotary)."""

    kind: str
    stiffness: str      # K, K_imp, rendered stiffness
    damping: str        # B_l, B_imp, Re Z_s, margins
    force: str          # tau_s, tau_e
    position: str       # load position (SI)
    position_milli: str  # load position scaled by 1e3 in plots
    inertia: str        # J_l
    ratio: str          # N: load deflection per motor angle

    def label(self, quantity: str) -> str:
        """``"stiffness"`` -> ``"N/m"``: the unit of a quantity named by its attribute."""
        return getattr(self, quantity)


LINEAR = Units("linear", "N/m", "N s/m", "N", "m", "mm", "kg", "m/rad")
ROTARY = Units("rotary", "N m/rad", "N m s/rad", "N m", "rad", "mrad", "kg m^2", "rad/rad")


def units_of(kind: str) -> Units:
    """The :class:`Units` of ``kind`` (``linear`` or ``rotary``)."""
    if kind == "linear":
        return LINEAR
    if kind == "rotary":
        return ROTARY
    raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")

"""The ``sweep:`` section of a problem spec (pydantic): the candidates of ``synth sweep``.

``sweep.plant.<key>`` (``K``, ``N``, ``J_l``, ``B_l``, ``J_m``, ``B_m``) lists values of
that plant key; the candidates are the Cartesian product of the lists (keys not listed keep
the value of ``plant``).  ``sweep.motors`` names a CSV motor catalogue (``name, J_m, B_m``,
optional ``rated_torque``, ``mass``), read by :mod:`synth.sweep.catalogue` relative to the
spec file; each row replaces ``J_m`` and ``B_m``.  See ``docs/sweep.md``.

Every value is checked here for its form (a non-empty list of distinct positive finite
numbers); :meth:`SweepSpec.check_plant` checks each against the plant key's own schema
(the supported range), so a bad value is refused when the spec loads, naming the field.
"""
from __future__ import annotations

import math
from typing import Any, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .validation import is_number, short_repr

#: the plant keys a sweep may list, in the order of the Parquet columns
PLANT_KEYS = ("K", "N", "J_l", "B_l", "J_m", "B_m")
#: most values one key may list, and most candidates a sweep may have (the candidates
#: are expanded in memory; 10^6 candidates are about 60 core-days of synthesis)
MAX_VALUES, MAX_CANDIDATES = 10_000, 1_000_000


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


def _values(v) -> tuple[float, ...]:
    """A non-empty list of distinct positive finite numbers, as a tuple of floats."""
    if not isinstance(v, (list, tuple)):
        raise ValueError(f"must be a list of values, got {type(v).__name__} {short_repr(v)}")
    if not v:
        raise ValueError("must not be empty")
    if len(v) > MAX_VALUES:
        raise ValueError(f"lists {len(v)} values; at most {MAX_VALUES}")
    out: list[float] = []
    for i, e in enumerate(v):
        if not is_number(e):
            raise ValueError(f"entry {i} must be a number, got {type(e).__name__} {short_repr(e)}")
        try:
            x = float(e)
        except OverflowError:
            raise ValueError(f"entry {i} is too large a number (check the units)") from None
        if not math.isfinite(x):
            raise ValueError(f"entry {i} must be finite (got NaN or inf)")
        if x <= 0:
            raise ValueError(f"entry {i} must be positive, got {e!r}")
        if x in out:
            raise ValueError(f"entry {i} ({e!r}) repeats entry {out.index(x)}")
        out.append(x)
    return tuple(out)


class SweepPlant(_Section):
    """Lists of plant values; the candidates are their Cartesian product."""

    K: Optional[tuple[float, ...]] = Field(None, description="spring stiffnesses [N/m]")
    N: Optional[tuple[float, ...]] = Field(None, description="inverse gear ratios [m/rad]")
    J_l: Optional[tuple[float, ...]] = Field(None, description="load inertias [kg]")
    B_l: Optional[tuple[float, ...]] = Field(None, description="load dampings [N s/m]")
    J_m: Optional[tuple[float, ...]] = Field(None, description="motor inertias [kg m^2]")
    B_m: Optional[tuple[float, ...]] = Field(None, description="motor dampings [N m s/rad]")

    @field_validator(*PLANT_KEYS, mode="before")
    @classmethod
    def _list(cls, v):
        return None if v is None else _values(v)

    def lists(self) -> dict[str, tuple[float, ...]]:
        """The listed keys (in :data:`PLANT_KEYS` order) and their values."""
        return {k: getattr(self, k) for k in PLANT_KEYS if getattr(self, k) is not None}


class SweepSpec(_Section):
    plant: SweepPlant = Field(default_factory=SweepPlant,
                              description="plant key -> list of values (Cartesian product)")
    motors: Optional[str] = Field(None, description="CSV motor catalogue, relative to the spec "
                                  "file: name, J_m, B_m[, rated_torque][, mass]")

    @field_validator("motors", mode="before")
    @classmethod
    def _motors(cls, v):
        if v is None:
            return v
        if not isinstance(v, str) or not v.strip():
            raise ValueError(f"must be a file name, got {type(v).__name__} {short_repr(v)}")
        if any(ord(c) < 32 or ord(c) == 127 for c in v):
            raise ValueError("must not contain control characters")
        if v.startswith(("/", "\\", "~")) or (len(v) > 1 and v[1] == ":"):
            raise ValueError(f"must be a path relative to the spec file, got {short_repr(v)}")
        if not v.lower().endswith(".csv"):
            raise ValueError(f"must name a .csv file, got {short_repr(v)}")
        return v

    @model_validator(mode="after")
    def _some(self):
        lists = self.plant.lists()
        if not lists and self.motors is None:
            raise ValueError("lists nothing to sweep: give plant.<key> lists or motors")
        both = [k for k in ("J_m", "B_m") if k in lists]
        if self.motors is not None and both:
            raise ValueError(f"motors and plant.{both[0]} both set J_m and B_m; "
                             "give one of them")
        n = math.prod(len(v) for v in lists.values())
        if n > MAX_CANDIDATES:
            raise ValueError(f"the plant lists give {n} candidates; at most {MAX_CANDIDATES}")
        return self

    def plant_candidates(self) -> int:
        """Number of candidates of the ``sweep.plant`` lists (times the motors, if any)."""
        return math.prod(len(v) for v in self.plant.lists().values())

    def check_plant(self, plant: Any) -> "SweepSpec":
        """``self`` if every swept value is valid for ``plant``'s schema (the spec's
        ``PlantSpec``: positive, inside the supported range), else a ValueError naming the
        entry.  A parameter the sweep changes may not be set in ``plant.nominal`` (the
        controller's model of it would not follow the hardware)."""
        if plant is None:
            return self
        nominal = getattr(plant, "nominal", None)
        swept = set(self.plant.lists()) | ({"J_m", "B_m"} if self.motors is not None else set())
        fixed = [k for k in ("J_m", "B_m", "K", "N")
                 if k in swept and nominal is not None and getattr(nominal, k) is not None]
        if fixed:
            raise ValueError(f"plant.nominal.{fixed[0]} is set, but the sweep changes "
                             f"{fixed[0]}; the controller's model would not follow the "
                             "hardware (remove plant.nominal)")
        base = plant.model_dump()
        for key, values in self.plant.lists().items():
            for i, x in enumerate(values):
                try:
                    type(plant).model_validate({**base, key: x})
                except ValidationError as e:
                    msg = e.errors()[0]["msg"].removeprefix("Value error, ")
                    raise ValueError(f"plant.{key} entry {i} ({x:g}): {msg}") from None
        return self

"""Problem spec: YAML -> validated, frozen :class:`ProblemSpec` (pydantic).

Keys use the paper's symbols; see ``docs/spec.md`` for every key, unit and default.
A number fixes a controller parameter, a two-element list ``[lo, hi]`` leaves it free.
Invalid input raises :class:`synth.errors.SpecError` with one line naming the field.
"""
from __future__ import annotations

import hashlib
import math
import os
import re
import stat
from pathlib import Path
from typing import Any, ClassVar, Literal, Optional, Union

import yaml
from pydantic import (BaseModel, ConfigDict, Field, ValidationError, field_validator, model_serializer,
                      model_validator)

from ..errors import SpecError
from .simulation import SimulationSpec
from .sweep import SweepSpec
from .validation import format_validation_error, is_number, loc_part, short_repr
from ..model.core import ARCHITECTURES, FEEDFORWARDS, Plant, Structure

FREE_PARAMS = ("K_p", "K_d", "f_dob_hz", "B_imp", "K_imp")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


def _finite(v: float, what: str = "value") -> float:
    if isinstance(v, bool):
        raise ValueError("must be a number, not a boolean")
    if not math.isfinite(v):
        raise ValueError("must be finite (got NaN or inf)")
    return v


def _positive_or_none(v):
    """None (not given), or a finite positive number (else a ValueError saying why)."""
    if v is None:
        return v
    _finite(v)
    if v <= 0:
        raise ValueError("must be positive")
    return v


#: plant parameters that may be an interval ``[lo, hi]`` (a set of plants, docs/robust.md)
UNCERTAIN_PARAMS = ("J_m", "B_m", "J_l", "B_l", "K", "N")


def _interval(v) -> tuple[float, float]:
    """A validated plant interval ``[lo, hi]``: two finite numbers, 0 < lo <= hi, inside the
    supported range (else a ValueError saying why)."""
    if len(v) != 2:
        raise ValueError(f"an interval must be [lo, hi] with two numbers, got {len(v)} entries")
    lo, hi = (_finite(float(_number(e))) if is_number(e) else _bad(e) for e in v)
    if lo <= 0:
        raise ValueError(f"interval must be positive (lo = {lo:g} <= 0)")
    if lo > hi:
        raise ValueError(f"lo > hi ({lo:g} > {hi:g})")
    return _supported(lo), _supported(hi)


def _number_or_interval(v):
    """A number, or a list ``[lo, hi]`` (validated, replaced by its midpoint: the nominal
    plant; the interval itself is kept in ``intervals`` by :func:`_collect_intervals`)."""
    if isinstance(v, (list, tuple)):
        lo, hi = _interval(v)
        return 0.5 * (lo + hi)
    return _number(v)


def _collect_intervals(data, names):
    """Before field validation: copy the raw ``[lo, hi]`` lists of ``names`` into the
    ``intervals`` key (the fields themselves become the midpoints)."""
    if not isinstance(data, dict):
        return data
    if "intervals" in data:
        raise ValueError("intervals: unknown key (write a parameter as [lo, hi] instead)")
    found = {n: data[n] for n in names if isinstance(data.get(n), (list, tuple))}
    return {**data, "intervals": found} if found else data


def _valid_intervals(v) -> dict:
    """The intervals that validate (a bad one is reported on its own field)."""
    out = {}
    for n, raw in dict(v).items():
        try:
            out[n] = _interval(raw)
        except (ValueError, TypeError):
            continue
    return out


def _dump_intervals(model, handler) -> dict:
    """A dump that loads back to the same spec: each interval parameter as its ``[lo, hi]``
    (not the midpoint the field holds), no ``intervals`` key."""
    data = handler(model)
    if isinstance(data, dict):
        for n, (lo, hi) in model.intervals.items():
            if n in data:
                data[n] = [lo, hi]
    return data


class _WithIntervals(_Strict):
    """A model whose parameters ``_UNCERTAIN`` may each be a number or an interval
    ``[lo, hi]``: the field holds the midpoint, ``intervals`` the interval, and a dump
    writes ``[lo, hi]`` back (so it loads to the same spec)."""
    _UNCERTAIN: ClassVar[tuple[str, ...]] = ()
    intervals: dict[str, tuple[float, float]] = Field(
        default_factory=dict, exclude=True,
        description="(set from [lo, hi] entries; not a key of the spec)")

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        return _dump_intervals(self, handler)

    @model_validator(mode="before")
    @classmethod
    def _collect(cls, data):
        return _collect_intervals(data, cls._UNCERTAIN)

    @field_validator("intervals", mode="before")
    @classmethod
    def _iv(cls, v):
        return _valid_intervals(v)


class Nominal(_WithIntervals):
    """The controller's own model of the plant (each defaults to the plant's value): the
    motor the DOB inverts, and the spring and gearing the controller's blocks are built
    from (DOBt's Pt^-1, the feedforwards, the gain scale g = N)."""
    _UNCERTAIN = ("J_m", "B_m", "K", "N")
    J_m: float | None = Field(None, description="nominal motor inertia [kg m^2], or an "
                              "interval [lo, hi] (the DOB's model is uncertain)")
    B_m: float | None = Field(None, description="nominal motor damping [N m s/rad], or an "
                              "interval [lo, hi]")
    K: float | None = Field(None, description="the controller's spring stiffness [N/m] (DOBt's "
                            "Pt^-1, the dobt feedforwards), or an interval [lo, hi]")
    N: float | None = Field(None, description="the controller's inverse gear ratio [m/rad] "
                            "(Pt^-1, the feedforwards, the gain scale g), or an interval")

    @field_validator("J_m", "B_m", "K", "N", mode="before")
    @classmethod
    def _num(cls, v):
        return _number_or_interval(v)

    @field_validator("J_m", "B_m", "K", "N")
    @classmethod
    def _pos(cls, v):
        return _positive_or_none(v)


def _number(v):
    """Accept only int/float (and None, for optional fields) before pydantic's lax coercion
    would turn strings, booleans or bytes (YAML ``!!binary``) into numbers."""
    if v is None:
        return v
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"must be a number, got {type(v).__name__} {short_repr(v)}")
    if isinstance(v, int):
        try:
            float(v)
        except OverflowError:
            raise ValueError("is too large a number (check the units)") from None
    return v


class PlantSpec(_WithIntervals):
    _UNCERTAIN = UNCERTAIN_PARAMS
    kind: Literal["linear", "rotary"] = Field(
        "linear", description="linear (load side in N/m, kg, N s/m, m/rad) or rotary "
        "(N m/rad, kg m^2, N m s/rad, rad/rad); names the units of every output")
    J_m: float = Field(description="motor inertia [kg m^2]")
    B_m: float = Field(description="motor damping [N m s/rad]")
    J_l: float = Field(description="load inertia in spring coordinates [kg]")
    B_l: float = Field(description="load damping in spring coordinates [N s/m]")
    K: float = Field(description="spring stiffness [N/m]")
    N: float = Field(description="inverse gear ratio: spring deflection per motor angle [m/rad]")
    nominal: Nominal = Field(default_factory=Nominal)

    @field_validator("J_m", "B_m", "J_l", "B_l", "K", "N", mode="before")
    @classmethod
    def _num(cls, v):
        return _number_or_interval(v)

    @field_validator("J_m", "B_m", "J_l", "B_l", "K", "N")
    @classmethod
    def _pos(cls, v):
        _finite(v)
        if v <= 0:
            raise ValueError("must be positive")
        return _supported(v)

    def to_plant(self) -> Plant:
        """The nominal plant: every interval at its midpoint (the controller's model too)."""
        return Plant(J_m=self.J_m, B_m=self.B_m, J_l=self.J_l, B_l=self.B_l, K=self.K, N=self.N,
                     Jh_m=self.nominal.J_m, Bh_m=self.nominal.B_m, Kh=self.nominal.K,
                     Nh=self.nominal.N, kind=self.kind)

    @property
    def uncertain(self) -> bool:
        """True when any parameter (or the DOB's nominal model) is an interval."""
        return bool(self.intervals or self.nominal.intervals)

    def to_plant_set(self) -> "PlantSet":
        """The box of plants: every parameter as ``(lo, hi)`` (a number as ``(v, v)``)."""
        nominal = self.to_plant()
        box = {n: self.intervals.get(n, (getattr(self, n),) * 2) for n in UNCERTAIN_PARAMS}
        for n, own in MODEL_OF.items():   # the controller's model: fixed unless an interval
            box[own] = self.nominal.intervals.get(n, (getattr(nominal, own),) * 2)
        return PlantSet(box=box, nominal=nominal)


#: the coordinates of a plant set, in the order of :class:`synth.model.core.Plant`
PLANT_SET_PARAMS = ("J_m", "B_m", "J_l", "B_l", "K", "N", "Jh_m", "Bh_m", "Kh", "Nh")
#: ``plant.nominal`` key -> the controller-model coordinate of a plant set
MODEL_OF = {"J_m": "Jh_m", "B_m": "Bh_m", "K": "Kh", "N": "Nh"}


def set_coordinates(p: Plant) -> dict:
    """The plant ``p`` as a point of a plant set: its :data:`PLANT_SET_PARAMS`, as floats."""
    return {n: float(getattr(p, n)) for n in PLANT_SET_PARAMS}


class PlantSet(BaseModel):
    """A box of plants: ``box[name] = (lo, hi)`` for every name in ``PLANT_SET_PARAMS``
    (``Jh_m``, ``Bh_m``, ``Kh``, ``Nh``: the controller's model), and the nominal plant (the
    midpoints).

    A parameter given as a number is fixed (lo == hi); the controller's model, when not
    given, is the nominal plant's J_m, B_m, K and N, fixed: the controller runs one model,
    so over an interval of K it keeps the nominal K while the plant's K varies."""

    model_config = ConfigDict(frozen=True, arbitrary_types_allowed=True)
    box: dict[str, tuple[float, float]]
    nominal: Plant

    @property
    def uncertain_names(self) -> list[str]:
        return [n for n in PLANT_SET_PARAMS if self.box[n][0] < self.box[n][1]]

    def plant(self, **values) -> Plant:
        """The plant of the set at ``values`` (the others at the nominal plant's values)."""
        from dataclasses import replace
        return replace(self.nominal, **{k: float(v) for k, v in values.items()})

    def contains(self, plant: Plant) -> bool:
        return all(self.box[n][0] <= getattr(plant, n) <= self.box[n][1] for n in PLANT_SET_PARAMS)

    def to_dict(self) -> dict:
        return {n: [float(lo), float(hi)] for n, (lo, hi) in self.box.items()}


Param = Union[float, tuple[float, float]]


class Bound(_Strict):
    """A fixed value (lo == hi) or a closed interval."""

    lo: float
    hi: float

    @property
    def fixed(self) -> bool:
        return self.lo == self.hi


class ControllerSpec(_Strict):
    architecture: tuple[str, ...] = Field(description="none | dobm | dobt, or a list")
    feedforward: tuple[str, ...] = Field(("zero",), description="zero | original | proposed, or a list")
    gain_convention: Literal["normalized", "raw"] = "normalized"
    q_damping: float = Field(1.0, description="damping ratio zeta of the 2nd-order low-pass Q")
    K_p: Any = Field(description="proportional torque gain [-]")
    K_d: Any = Field(description="derivative torque gain [s]")
    # validate_default: an omitted key must become a Bound like a given one
    f_dob_hz: Any = Field(50.0, validate_default=True, description="Q-filter cutoff [Hz]")
    B_imp: Any = Field(0.0, validate_default=True, description="impedance damping [N s/m]")
    K_imp: Any = Field(description="impedance stiffness [N/m]")

    @field_validator("architecture", "feedforward", mode="before")
    @classmethod
    def _listify(cls, v, info):
        allowed = ARCHITECTURES if info.field_name == "architecture" else FEEDFORWARDS
        if isinstance(v, str):
            v = [v]
        if not isinstance(v, (list, tuple)):
            raise ValueError(f"must be one of {', '.join(allowed)} or a list of them")
        if len(v) == 0:
            raise ValueError("must not be empty")
        out = []
        for item in v:
            if not isinstance(item, str) or item not in allowed:
                raise ValueError(f"unknown value {short_repr(item)}; expected one of {', '.join(allowed)}")
            if item in out:
                raise ValueError(f"{item!r} is listed twice")
            out.append(item)
        return tuple(out)

    @field_validator("q_damping", mode="before")
    @classmethod
    def _qd_num(cls, v):
        return _number(v)

    @field_validator("q_damping")
    @classmethod
    def _qd(cls, v):
        _finite(v)
        if v <= 0:
            raise ValueError("must be positive (Q must be a stable filter)")
        return _supported(v)

    @field_validator("K_p", "K_d", "f_dob_hz", "B_imp", "K_imp", mode="before")
    @classmethod
    def _bound(cls, v, info):
        name = info.field_name
        if isinstance(v, (list, tuple)):
            if len(v) != 2:
                raise ValueError("a range must be [lo, hi] with two numbers")
            lo, hi = (_finite(float(_number(e))) if is_number(e) else _bad(e) for e in v)
        elif is_number(v):
            lo = hi = _finite(float(_number(v)))
        else:
            raise ValueError(f"must be a number or [lo, hi], got {type(v).__name__} {short_repr(v)}")
        if lo > hi:
            raise ValueError(f"lo > hi ({lo:g} > {hi:g})")
        positive = name in ("f_dob_hz",)
        if positive and lo <= 0:
            raise ValueError("must be positive")
        if positive:
            _supported(lo)
        if lo < 0:
            raise ValueError("must be non-negative")
        if hi > SUPPORTED_MAX:
            raise ValueError("is outside the supported range (<= 1e15)")
        return Bound(lo=lo, hi=hi)

    def structures(self) -> list[Structure]:
        """Distinct (architecture, feedforward) pairs in spec order."""
        out, seen = [], set()
        for a in self.architecture:
            for f in self.feedforward:
                s = Structure(a, f, self.gain_convention)
                if (a, f) not in seen:
                    seen.add((a, f))
                    out.append(s)
        return out

    def bound(self, name: str) -> Bound:
        return getattr(self, name)

    def free_parameters(self) -> list[str]:
        return [n for n in FREE_PARAMS if not self.bound(n).fixed]


#: supported range of positive physical values and rates (and upper end for gains that may
#: be 0): beyond it the filters and polynomial coefficients over/underflow.  Gain files
#: (synth.gainfile) enforce the same range.
SUPPORTED_MIN, SUPPORTED_MAX = 1e-15, 1e15


def supported_range_text(lo: float = SUPPORTED_MIN) -> str:
    """'[1e-15, 1e15]' (or with another lower end, e.g. 0) for error messages."""
    def e(v):
        return "0" if v == 0 else f"{v:.0e}".replace("e+", "e").replace("e0", "e")
    return f"[{e(lo)}, {e(SUPPORTED_MAX)}]"


def _supported(v: float) -> float:
    """``v`` if inside [SUPPORTED_MIN, SUPPORTED_MAX], else a ValueError naming the range."""
    if v > SUPPORTED_MAX or v < SUPPORTED_MIN:
        raise ValueError(f"is outside the supported range {supported_range_text()} "
                         "(check the units)")
    return v


def _bad(e):
    raise ValueError(f"range entries must be numbers, got {type(e).__name__} {short_repr(e)}")


class SafetySpec(_Strict):
    port: Literal["load", "spring"] = "load"
    margin: float = Field(0.0, description="required excess of passivity [N s/m]")

    @field_validator("margin", mode="before")
    @classmethod
    def _m(cls, v):
        v = _number(v)
        return v

    @field_validator("margin")
    @classmethod
    def _mf(cls, v):
        _finite(v)
        if v < 0:
            raise ValueError("must be non-negative")
        return v


class _StrictTypes(_Strict):
    """No lax coercion at all: "3" is not an int, 1 is not True (numbers only as numbers)."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class GridSpec(_StrictTypes):
    omega_min: float = Field(1e-3, description="lowest NLP grid frequency [rad/s]")
    omega_max: float = Field(1e5, description="highest NLP grid frequency [rad/s]")
    points: int = Field(60, description="initial log-spaced grid points")

    @model_validator(mode="after")
    def _order(self):
        for n in ("omega_min", "omega_max"):
            v = getattr(self, n)
            if not math.isfinite(v) or v <= 0:
                raise ValueError(f"{n} must be positive and finite")
        if self.omega_min >= self.omega_max:
            raise ValueError("omega_min must be below omega_max")
        if not 4 <= self.points <= 5000:
            raise ValueError("points must be in [4, 5000]")
        return self


#: IPOPT/CasADi options a spec may set: name -> (type, check, what the check requires).
#: A spec must be as safe to open as a document, so nothing here can name a file, a
#: library or a callback (IPOPT's ``output_file``, ``option_file_name``, ``linear_solver``
#: other than the bundled MUMPS, HSL library names, ... are refused); every other key is
#: an error naming it.
_POS = (lambda v: math.isfinite(v) and v > 0, "a positive finite number")
_NONNEG = (lambda v: math.isfinite(v) and v >= 0, "a non-negative finite number")
SOLVER_OPTIONS: dict[str, tuple[type, Any, str]] = {
    "ipopt.print_level": (int, lambda v: 0 <= v <= 12, "an integer in [0, 12]"),
    "ipopt.max_iter": (int, lambda v: 0 <= v <= 100_000, "an integer in [0, 100000]"),
    "ipopt.acceptable_iter": (int, lambda v: 0 <= v <= 100_000, "an integer in [0, 100000]"),
    "ipopt.tol": (float, *_POS),
    "ipopt.acceptable_tol": (float, *_POS),
    "ipopt.constr_viol_tol": (float, *_POS),
    "ipopt.acceptable_constr_viol_tol": (float, *_POS),
    "ipopt.dual_inf_tol": (float, *_POS),
    "ipopt.compl_inf_tol": (float, *_POS),
    "ipopt.mu_init": (float, *_POS),
    "ipopt.max_cpu_time": (float, *_POS),
    "ipopt.max_wall_time": (float, *_POS),
    "ipopt.bound_relax_factor": (float, *_NONNEG),
    "ipopt.mu_strategy": (str, lambda v: v in ("monotone", "adaptive"), "'monotone' or 'adaptive'"),
    "ipopt.hessian_approximation": (str, lambda v: v in ("exact", "limited-memory"),
                                    "'exact' or 'limited-memory'"),
    "ipopt.nlp_scaling_method": (str, lambda v: v in ("none", "gradient-based"),
                                 "'none' or 'gradient-based'"),
    "ipopt.linear_solver": (str, lambda v: v == "mumps", "'mumps' (the bundled solver)"),
    "ipopt.sb": (str, lambda v: v in ("yes", "no"), "'yes' or 'no'"),
    "print_time": (bool, lambda v: True, "true or false"),
}
#: options synth always sets last, whatever the spec says: IPOPT must not read an
#: ``ipopt.opt`` file from the working directory (it can name an output file).
SOLVER_FIXED_OPTIONS = {"ipopt.option_file_name": ""}


def _check_solver_option(key, value):
    if not isinstance(key, str) or key not in SOLVER_OPTIONS:
        raise ValueError(f"option {short_repr(key)} is not allowed; allowed: "
                         + ", ".join(sorted(SOLVER_OPTIONS)))
    typ, ok, what = SOLVER_OPTIONS[key]
    good_type = (isinstance(value, bool) if typ is bool else
                 isinstance(value, str) if typ is str else
                 isinstance(value, int) and not isinstance(value, bool) if typ is int else
                 isinstance(value, (int, float)) and not isinstance(value, bool))
    if not good_type:
        raise ValueError(f"option {key!r} must be {what}, got {type(value).__name__} {short_repr(value)}")
    if typ is float:
        try:
            value = float(value)
        except OverflowError:
            raise ValueError(f"option {key!r} must be {what}") from None
    if not ok(value):
        raise ValueError(f"option {key!r} must be {what}, got {short_repr(value)}")
    return value


class SolverSpec(_StrictTypes):
    # Only IPOPT: CasADi's plugin loader also searches the working directory, so a free
    # plugin name would let a shared library next to the spec run its code.
    name: Literal["ipopt"] = Field("ipopt", description="CasADi nlpsol plugin (only 'ipopt')")
    options: dict[str, Any] = Field(default_factory=dict,
                                    description="allow-listed IPOPT options (SOLVER_OPTIONS)")
    starts: int = Field(6, description="number of deterministic multi-starts")
    seed: int = 0
    max_rounds: int = Field(8, description="grid refinement rounds before backing off")
    grid: GridSpec = Field(default_factory=GridSpec)

    @field_validator("options", mode="before")
    @classmethod
    def _options(cls, v):
        if not isinstance(v, dict):
            raise ValueError(f"must be a mapping of option names to values, got {type(v).__name__}")
        return {k: _check_solver_option(k, x) for k, x in v.items()}

    @field_validator("starts", "max_rounds")
    @classmethod
    def _pos(cls, v, info):
        if v < 1 or v > 1000:
            raise ValueError("must be between 1 and 1000")
        return v

    @field_validator("seed")
    @classmethod
    def _seed(cls, v):
        if not 0 <= v < 2**63:
            raise ValueError("must be an integer in [0, 2^63)")
        return v


class ExportSpec(_StrictTypes):
    """Where the controller runs.  No rate: a continuous-time analysis (the paper's), whose
    results are certified for the continuous loop and cannot be deployed.  A rate: the
    sampled-data loop at that rate with ``delay_samples`` of computation delay, which
    synthesis enforces (unless ``enforce_discrete: false``) and every gain file is
    certified for."""

    sample_rate_hz: Optional[float] = Field(None, description="controller sample rate [Hz]; "
                                            "none: continuous-time analysis")
    enforce_discrete: bool = Field(True, description="synthesis enforces the sampled-data "
                                   "condition at sample_rate_hz")
    delay_samples: int = Field(1, description="computation delay [samples], or a range "
                               "[lo, hi] of whole samples (then hi is the delay of every "
                               "per-plant sampled-data check)")
    delay_range: Optional[tuple[int, int]] = Field(
        None, exclude=True, description="(set from a [lo, hi] delay_samples; not a key of the spec)")

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        # loads back to the same spec: a delay range as delay_samples: [lo, hi]
        data = handler(self)
        if isinstance(data, dict) and self.delay_range is not None:
            data["delay_samples"] = list(self.delay_range)
        return data

    @model_validator(mode="before")
    @classmethod
    def _collect_delay(cls, data):
        if not isinstance(data, dict):
            return data
        if "delay_range" in data:
            raise ValueError("delay_range: unknown key (write delay_samples: [lo, hi] instead)")
        v = data.get("delay_samples")
        if isinstance(v, (list, tuple)) and _delay_range_error(v) is None:
            return {**data, "delay_range": tuple(v), "delay_samples": v[1]}
        return data  # a bad range is reported on delay_samples by its validator

    @property
    def sampled(self) -> bool:
        """True when a rate is given: what is certified is the sampled-data loop."""
        return self.sample_rate_hz is not None

    @property
    def where(self) -> str:
        """'continuous time' or 'at 1000 Hz with 1 sample(s) delay', for every output."""
        if not self.sampled:
            return "continuous time"
        return f"at {self.sample_rate_hz:g} Hz with {self.delay_samples} sample(s) delay"

    @property
    def certified_where(self) -> str:
        """What synthesis certifies: :attr:`where` when the sampled-data condition is
        enforced, else the continuous loop (and, with a rate, that it was not enforced)."""
        if self.sampled and self.enforce_discrete:
            return self.where
        if self.sampled:
            return f"in continuous time (sampled-data condition {self.where} not enforced)"
        return "in continuous time"

    @field_validator("sample_rate_hz")
    @classmethod
    def _fs(cls, v):
        v = _positive_or_none(v)
        return v if v is None else _supported(v)

    @field_validator("delay_samples", mode="before")
    @classmethod
    def _delay_range_shape(cls, v):
        if isinstance(v, (list, tuple)):
            raise ValueError(_delay_range_error(v) or "a delay range must be [lo, hi]")
        return v

    @field_validator("delay_samples")
    @classmethod
    def _delay(cls, v):
        if not 0 <= v <= MAX_DELAY_SAMPLES:
            raise ValueError(f"must be between 0 and {MAX_DELAY_SAMPLES} samples")
        return v



class RobustSpec(_StrictTypes):
    """How a set of plants (interval parameters) is handled (docs/robust.md)."""

    objective: Literal["worst_case", "nominal"] = Field(
        "worst_case", description="robust synthesis maximises the worst-case rendered "
        "stiffness over the set, or the nominal plant's, under robust passivity")
    time_limit_s: float = Field(20.0, description="time limit of one robust certificate [s]; "
                                "when spent the verdict is 'not proven'")
    max_rounds: int = Field(8, description="scenario rounds of robust synthesis")

    @field_validator("time_limit_s")
    @classmethod
    def _tl(cls, v):
        if not math.isfinite(v) or not 0 < v <= 3600:
            raise ValueError("must be in (0, 3600] seconds")
        return v

    @field_validator("max_rounds")
    @classmethod
    def _rounds(cls, v):
        if not 1 <= v <= 100:
            raise ValueError("must be between 1 and 100")
        return v


def _delay_range_error(v) -> str | None:
    """Why ``v`` is not a valid delay range [lo, hi] of whole samples (None when it is)."""
    if len(v) != 2 or not all(isinstance(e, int) and not isinstance(e, bool) for e in v):
        return "a delay range must be [lo, hi] with two whole numbers of samples"
    lo, hi = v
    if not (0 <= lo <= MAX_DELAY_SAMPLES and 0 <= hi <= MAX_DELAY_SAMPLES):
        return f"must be between 0 and {MAX_DELAY_SAMPLES} samples"
    if lo > hi:
        return f"lo > hi ({lo} > {hi})"
    return None


class ProblemSpec(_Strict):
    name: str
    plant: PlantSpec
    controller: ControllerSpec
    safety: SafetySpec = Field(default_factory=SafetySpec)
    objective: Literal["rendered_stiffness", "k_imp", "z_region"] = "rendered_stiffness"
    solver: SolverSpec = Field(default_factory=SolverSpec)
    export: ExportSpec = Field(default_factory=ExportSpec)
    robust: RobustSpec = Field(default_factory=RobustSpec)
    simulation: SimulationSpec = Field(default_factory=SimulationSpec)
    sweep: Optional[SweepSpec] = Field(None, description="candidates of `synth sweep` (docs/sweep.md)")
    source_hash: str = Field("", description="sha256 of the spec file (set by load_spec)")

    @field_validator("name")
    @classmethod
    def _name(cls, v):
        return check_name(v)

    @field_validator("sweep")
    @classmethod
    def _sweep(cls, v, info):
        return v if v is None else v.check_plant(info.data.get("plant"))

    @property
    def plant_model(self) -> Plant:
        """The nominal plant (interval parameters at their midpoints)."""
        return self.plant.to_plant()

    @property
    def plant_set(self) -> PlantSet:
        """The box of plants the spec describes (a single point for a number-only spec)."""
        return self.plant.to_plant_set()


def check_name(v: str) -> str:
    """``v`` if it is a valid spec name (it becomes part of file names and is embedded in
    exported C and YAML text), else a ValueError saying why."""
    if not isinstance(v, str) or not v or not v.strip():
        raise ValueError("must be a non-empty string")
    if any(c in v for c in "/\\\0"):
        raise ValueError("must not contain path separators")
    if any(ord(c) < 32 or ord(c) == 127 for c in v):
        raise ValueError("must not contain control characters (newlines, tabs, ...)")
    if len(v) > MAX_NAME_LENGTH:
        raise ValueError(f"is {len(v)} characters long; at most {MAX_NAME_LENGTH} (it becomes "
                         "part of file names)")
    return v


#: input limits (docs/spec.md, "Input limits"): a YAML document may use at most this many
#: aliases and nest at most this deep; larger documents are refused before parsing.
MAX_ALIASES, MAX_DEPTH = 64, 64


class _UniqueKeyLoader(yaml.SafeLoader):
    """Safe YAML loader that rejects duplicate mapping keys and limits aliases and nesting
    (an alias "billion laughs" document expands exponentially when it is walked)."""

    _aliases = 0
    _depth = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.events.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                mark = self.peek_event().start_mark
                raise SpecError(f"more than {MAX_ALIASES} YAML aliases (at line {mark.line + 1}); "
                                "refused: alias expansion can exhaust memory")
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise SpecError(f"invalid YAML: nesting too deep (more than {MAX_DEPTH} levels)")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


class _KeyError(SpecError):
    """A bad mapping key; ``mark`` locates it so the message can name the enclosing field."""

    def __init__(self, message, mark, key=None):
        super().__init__(message)
        self.mark, self.key = mark, key


def _construct_mapping(loader, node, deep=False):
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            raise _KeyError(f"a mapping key must be a plain value, got {type(key).__name__} "
                            f"at line {key_node.start_mark.line + 1}",
                            key_node.start_mark) from None
        if key in seen:
            raise _KeyError(f"duplicate key {short_repr(key)} at line {key_node.start_mark.line + 1}",
                            key_node.start_mark, key)
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


#: longest integer literal read (Python refuses to convert more than 4300 digits; no
#: physical value needs more than a few dozen)
MAX_INT_DIGITS = 400
#: largest computation delay [samples] in a spec or a gain file
MAX_DELAY_SAMPLES = 1000
#: longest spec name: it becomes part of file names (255 bytes on most file systems)
MAX_NAME_LENGTH = 100


def _construct_int(loader, node):
    digits = sum(c.isdigit() for c in str(node.value))
    if digits > MAX_INT_DIGITS:
        raise _KeyError(f"is too large a number ({digits} digits; check the units)",
                        node.start_mark)
    return yaml.SafeLoader.construct_yaml_int(loader, node)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_UniqueKeyLoader.add_constructor("tag:yaml.org,2002:int", _construct_int)
# PyYAML follows YAML 1.1, where ``1.0e7`` and ``1e7`` are strings; accept YAML 1.2 floats.
_UniqueKeyLoader.yaml_implicit_resolvers = {
    k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                 |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                 |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                 |[-+]?\.(?:inf|Inf|INF)
                 |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def parse_yaml_text(text: str, source: str = "<string>"):
    """Safe-load YAML text, with one-line errors (duplicate keys and tags rejected)."""
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except _KeyError as e:
        parent = _field_at(text, e.mark)
        field = ".".join(p for p in (parent, None if e.key is None else loc_part(e.key)) if p)
        raise SpecError(f"{source}: {field + ': ' if field else ''}{e}") from None
    except SpecError as e:
        raise SpecError(f"{source}: {e}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        context = getattr(e, "context", None)
        tag = re.search(r"constructor for the tag '([^']*)'", problem or "")
        if tag:
            name = tag.group(1).replace("tag:yaml.org,2002:", "!!")
            field = _field_at(text, mark) if mark else None
            at = f"{field}: " if field else ""
            raise SpecError(f"{source}: {at}YAML tag {short_repr(name)} is not allowed{where} "
                            "(YAML is loaded safely: no tags that construct objects)") from None
        if context and context not in problem:
            problem = f"{context}, {problem}"
        raise SpecError(f"{source}: invalid YAML{where}: {' '.join(problem.split())}") from None
    except RecursionError:
        raise SpecError(f"{source}: invalid YAML: nesting too deep") from None


def _field_at(text: str, mark) -> str | None:
    """Dotted key path of the value at a YAML mark, from the node tree (nothing constructed)."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except (yaml.YAMLError, RecursionError):
        return None

    def walk(node, path):
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                if v.start_mark.index <= mark.index <= max(v.end_mark.index, v.start_mark.index):
                    key = k.value if isinstance(k, yaml.ScalarNode) else "?"
                    return walk(v, path + [loc_part(key)])
        elif isinstance(node, yaml.SequenceNode):
            for i, v in enumerate(node.value):
                if v.start_mark.index <= mark.index <= v.end_mark.index:
                    return walk(v, path + [str(i)])
        return path

    path = walk(root, []) if root is not None else []
    return ".".join(path) or None


def spec_from_dict(data: Any, source: str = "<dict>", source_hash: str = "") -> ProblemSpec:
    if not isinstance(data, dict):
        raise SpecError(f"{source}: the spec must be a YAML mapping, got {type(data).__name__}")
    if "source_hash" in data:
        raise SpecError(f"{source}: source_hash: unknown key")
    try:
        return ProblemSpec.model_validate({**data, "source_hash": source_hash})
    except ValidationError as e:
        raise SpecError(f"{source}: {format_validation_error(e, ProblemSpec)}") from None


def read_input_file(path: Path, limit: int, what: str, error=SpecError) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes, or ``error`` with one line.

    Only regular files are read: a FIFO, a device (``/dev/zero``) or a socket is refused
    without blocking (opened non-blocking, checked with fstat), and at most ``limit + 1``
    bytes are ever read."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except IsADirectoryError:
        raise error(f"{path}: is a directory, not a {what}") from None
    except OSError as e:
        raise error(f"{path}: cannot read ({e.strerror})") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise error(f"{path}: is a directory, not a {what}")
        if not stat.S_ISREG(st.st_mode):
            raise error(f"{path}: is not a regular file (FIFOs, devices and sockets are not read)")
        if st.st_size > limit:
            raise error(f"{path}: file too large for a {what} (> {limit // 1_000_000} MB)")
        chunks, n = [], 0
        while n <= limit:
            b = os.read(fd, min(1 << 20, limit + 1 - n))
            if not b:
                break
            chunks.append(b)
            n += len(b)
    except OSError as e:
        raise error(f"{path}: cannot read ({e.strerror})") from None
    finally:
        os.close(fd)
    raw = b"".join(chunks)
    if len(raw) > limit:
        raise error(f"{path}: file too large for a {what} (> {limit // 1_000_000} MB)")
    return raw


def load_spec(path: str | Path) -> ProblemSpec:
    """Read and validate a YAML problem spec.

    Parameters
    ----------
    path : str or Path
        A regular file of at most 1 MB of UTF-8 YAML (``docs/spec.md``); aliases,
        nesting and integer sizes are limited.

    Returns
    -------
    ProblemSpec
        The validated spec, with ``source_hash`` the SHA-256 of the file's bytes.

    Raises
    ------
    SpecError
        On any problem, with one line naming the field.
    """
    path = Path(path)
    raw = read_input_file(path, 1_000_000, "spec file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise SpecError(f"{path}: not UTF-8 text") from None
    data = parse_yaml_text(text, str(path))
    return spec_from_dict(data, str(path), hashlib.sha256(raw).hexdigest())

"""The ``simulation:`` mapping of a problem spec (pydantic), see ``docs/simulation.md``.

Every key has a default, so ``simulation: {}`` (or no key at all) is valid.  Units are in
the key names.  Invalid input raises :class:`synth.errors.SpecError` with one line
naming the field, e.g. ``simulation.collision.wall_stiffness_N_per_m: must be positive``.
"""
from __future__ import annotations

import math
from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..errors import SpecError
from .validation import format_validation_error

SCENARIOS = ("collision", "hammer", "fixed_load")


def _num(v):
    if isinstance(v, bool) or isinstance(v, str) or v is None:
        raise ValueError(f"must be a number, got {type(v).__name__} {v!r}")
    return v


def _finite(v):
    if not math.isfinite(v):
        raise ValueError("must be finite (got NaN or inf)")
    return v


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    @field_validator("*", mode="before")
    @classmethod
    def _numbers(cls, v, info):
        f = cls.model_fields[info.field_name]
        if f.annotation in (float, int, Optional[float], Optional[int]):
            if v is None and f.annotation in (Optional[float], Optional[int]):
                return v
            _num(v)
        return v

    @field_validator("*")
    @classmethod
    def _fin(cls, v):
        if isinstance(v, float):
            _finite(v)
        return v


def _pos(v):
    if v is not None and v <= 0:
        raise ValueError("must be positive")
    return v


def _nonneg(v):
    if v is not None and v < 0:
        raise ValueError("must be non-negative")
    return v


class DisturbanceSpec(_Strict):
    """Disturbance torque d on the motor [N m]: Coulomb + viscous friction and a step."""

    coulomb_Nm: float = Field(0.0, description="Coulomb friction torque [N m]")
    coulomb_band_rad_per_s: float = Field(
        1e-2, description="|omega_m| below which Coulomb friction is linear in omega_m [rad/s]")
    viscous_Nms_per_rad: float = Field(0.0, description="unmodelled viscous friction [N m s/rad]")
    step_Nm: float = Field(0.0, description="step disturbance torque [N m]")
    step_time_s: float = Field(0.0, description="time of the disturbance step [s]")

    _n = field_validator("coulomb_Nm", "viscous_Nms_per_rad", "step_time_s")(classmethod(lambda c, v: _nonneg(v)))
    _p = field_validator("coulomb_band_rad_per_s")(classmethod(lambda c, v: _pos(v)))


class CollisionSpec(_Strict):
    """The load rests at x = 0, a wall at ``-gap_m``; at ``step_time_s`` the impedance
    reference steps to ``-(gap_m + depth_m)``, the load moves toward the wall and hits it."""

    wall_stiffness_N_per_m: float = Field(1.0e6, description="wall stiffness [N/m] (1e3..1e8)")
    wall_damping_Ns_per_m: float = Field(0.0, description="wall damping [N s/m]")
    gap_m: float = Field(0.005, description="initial distance from load to wall [m]")
    depth_m: float = Field(0.01, description="reference position beyond the wall [m]")
    step_time_s: float = Field(0.05, description="time of the reference step [s]")
    unilateral: bool = Field(True, description="the wall only pushes (contact can be lost)")

    _p = field_validator("wall_stiffness_N_per_m")(classmethod(lambda c, v: _pos(v)))
    _n = field_validator("wall_damping_Ns_per_m", "gap_m", "depth_m", "step_time_s")(
        classmethod(lambda c, v: _nonneg(v)))

    @field_validator("wall_stiffness_N_per_m")
    @classmethod
    def _range(cls, v):
        if not 1e3 <= v <= 1e8:
            raise ValueError("must be in [1e3, 1e8] N/m")
        return v


class HammerSpec(_Strict):
    """A free hammer mass strikes the static load (moving into the actuator) through a stiff
    contact; the contact only pushes."""

    mass_kg: float = Field(0.5, description="hammer mass [kg]")
    velocity_m_per_s: float = Field(0.5, description="hammer speed at impact [m/s]")
    contact_stiffness_N_per_m: float = Field(1.0e7, description="contact stiffness [N/m]")
    contact_damping_Ns_per_m: float = Field(0.0, description="contact damping [N s/m]")
    impact_time_s: float = Field(0.01, description="time of first contact [s]")

    _p = field_validator("mass_kg", "velocity_m_per_s", "contact_stiffness_N_per_m")(
        classmethod(lambda c, v: _pos(v)))
    _n = field_validator("contact_damping_Ns_per_m", "impact_time_s")(classmethod(lambda c, v: _nonneg(v)))

    @field_validator("contact_stiffness_N_per_m")
    @classmethod
    def _range(cls, v):
        if not 1e3 <= v <= 1e8:
            raise ValueError("must be in [1e3, 1e8] N/m")
        return v


class FixedLoadSpec(_Strict):
    """Load clamped at x = 0; the impedance reference is stepped so tau_ref steps to
    ``torque_step_N`` (needs K_imp > 0)."""

    torque_step_N: float = Field(10.0, description="spring-force reference step [N]")
    step_time_s: float = Field(0.01, description="time of the step [s]")

    @field_validator("torque_step_N")
    @classmethod
    def _nz(cls, v):
        if v == 0:
            raise ValueError("must be non-zero")
        return v

    _n = field_validator("step_time_s")(classmethod(lambda c, v: _nonneg(v)))


class DetectorSpec(_Strict):
    """Stability detector on the spring force tau_s sampled at the control rate.

    The tail (last ``tail_fraction`` of the run, at least ``min_tail_s`` and at least
    ``2 periods_per_half`` periods of the dominant oscillation of the run's second half,
    at most half the run) is cut into two halves; in each, the residual of a straight-line fit has RMS A1, A2.  Unstable if any
    state is non-finite or |tau_s| exceeds ``divergence_factor`` times the force scale
    (divergence); if A2 > ``amplitude_tol`` * force scale and A2 >= ``growth_ratio`` * A1
    (growing) or A2 >= ``sustain_ratio`` * A1 (sustained oscillation).
    """

    tail_fraction: float = 0.25
    min_tail_s: float = 0.2
    periods_per_half: float = Field(
        2.0, description="lengthen the tail so each half holds this many periods of the "
                         "dominant oscillation (at most half the run)")
    amplitude_tol: float = Field(1e-3, description="relative to the force scale")
    growth_ratio: float = 1.2
    sustain_ratio: float = 0.8
    divergence_factor: float = 1e3
    settle_band: float = Field(0.02, description="settling band, relative to the final value")

    _p = field_validator("tail_fraction", "min_tail_s", "periods_per_half", "amplitude_tol", "growth_ratio",
                         "sustain_ratio", "divergence_factor", "settle_band")(
        classmethod(lambda c, v: _pos(v)))

    @model_validator(mode="after")
    def _order(self):
        if self.tail_fraction > 0.5:
            raise ValueError("tail_fraction: must be <= 0.5")
        if self.sustain_ratio > self.growth_ratio:
            raise ValueError("sustain_ratio: must not exceed growth_ratio")
        return self


class EnvironmentSpec(_Strict):
    """A linear passive environment Z_e = m_e s + B_e + K_e/s on the load (bilateral), for
    ``synth validate`` (m_e: a mass rigidly attached to the load)."""

    stiffness_N_per_m: float
    damping_Ns_per_m: float = 0.0
    mass_kg: float = 0.0

    _n = field_validator("stiffness_N_per_m", "damping_Ns_per_m", "mass_kg")(classmethod(lambda c, v: _nonneg(v)))


def _default_envs():
    # a decade grid of stiff walls, 0.7 K to 70 K for the RFSEA (K = 141350 N/m)
    return tuple(EnvironmentSpec(stiffness_N_per_m=k) for k in (1.0e5, 1.0e6, 1.0e7))


class ValidationSpec(_Strict):
    """The grid of ``synth validate`` (defaults: the paper's ranges, see docs/simulation.md)."""

    structures: tuple[str, ...] = Field(("dobm/zero", "dobt/original"),
                                        description="architecture/feedforward pairs")
    K_p: tuple[float, ...] = (1.0, 4.0, 7.0, 10.0)
    K_d: tuple[float, ...] = (0.01, 0.0325, 0.055, 0.0775, 0.1)
    f_dob_hz: tuple[float, ...] = (10.0, 40.0, 70.0, 100.0)
    K_imp: float = 1000.0
    B_imp: float = 0.1
    environments: tuple[EnvironmentSpec, ...] = Field(default_factory=_default_envs)
    confirm_cases: int = Field(6, description="cases confirmed by time-domain simulation")
    confirm_sample_rate_hz: float = Field(
        20000.0, description="controller rate of the confirming simulations [Hz]")
    confirm_duration_s: float = 1.5
    sampled: bool = Field(True, description="also decide each case for the sampled-data loop")
    sampled_rate_hz: float = Field(1000.0, description="controller rate of the sampled ground truth [Hz]")
    sampled_delay_samples: int = Field(1, description="computation delay of the sampled ground truth")
    collision: bool = Field(False, description="also decide each case by a simulated unilateral "
                                               "collision (slow: one simulation per case)")
    collision_duration_s: float = Field(4.0, description="duration of those collisions [s]")

    @field_validator("sampled_delay_samples")
    @classmethod
    def _sd(cls, v):
        if not 0 <= v <= 100:
            raise ValueError("must be in [0, 100]")
        return v

    @field_validator("structures")
    @classmethod
    def _st(cls, v):
        from ..model.core import ARCHITECTURES, FEEDFORWARDS
        if len(v) == 0:
            raise ValueError("must not be empty")
        for item in v:
            a, _, f = item.partition("/")
            if a not in ARCHITECTURES or f not in FEEDFORWARDS:
                raise ValueError(f"unknown structure {item!r}; expected architecture/feedforward")
        return v

    @field_validator("K_p", "K_d", "f_dob_hz")
    @classmethod
    def _grid(cls, v):
        if len(v) == 0:
            raise ValueError("must not be empty")
        for e in v:
            if isinstance(e, bool) or not math.isfinite(e) or e <= 0:
                raise ValueError("entries must be positive finite numbers")
        return v

    @field_validator("environments")
    @classmethod
    def _envs(cls, v):
        if len(v) == 0:
            raise ValueError("must not be empty")
        return v

    _n = field_validator("K_imp", "B_imp")(classmethod(lambda c, v: _nonneg(v)))
    _p = field_validator("confirm_sample_rate_hz", "confirm_duration_s", "sampled_rate_hz",
                         "collision_duration_s")(classmethod(lambda c, v: _pos(v)))
    _c = field_validator("confirm_cases")(classmethod(lambda c, v: _nonneg(v)))


class SimulationSpec(_Strict):
    """The ``simulation:`` mapping."""

    scenario: Literal["collision", "hammer", "fixed_load"] = "collision"
    duration_s: float = 2.0
    sample_rate_hz: Optional[float] = Field(
        None, description="controller rate [Hz]; default: the gain file's (CLI), else 1000 Hz")
    delay_samples: Optional[int] = Field(
        None, description="computation delay [samples]; default: the gain file's (CLI), else 1")
    substeps: int = Field(10, description="plant substeps per control sample (contact/friction switching)")
    controller: Literal["runtime", "continuous"] = Field(
        "runtime", description="runtime: the discrete gain-file controller; continuous: the ideal loop")
    disturbance: DisturbanceSpec = Field(default_factory=DisturbanceSpec)
    collision: CollisionSpec = Field(default_factory=CollisionSpec)
    hammer: HammerSpec = Field(default_factory=HammerSpec)
    fixed_load: FixedLoadSpec = Field(default_factory=FixedLoadSpec)
    detector: DetectorSpec = Field(default_factory=DetectorSpec)
    energy_tolerance_J: float = Field(1e-6, description="passivity-observer tolerance [J]")
    validation: ValidationSpec = Field(default_factory=ValidationSpec)

    _p = field_validator("duration_s", "sample_rate_hz", "energy_tolerance_J")(classmethod(lambda c, v: _pos(v)))

    @field_validator("substeps")
    @classmethod
    def _sub(cls, v):
        if not 1 <= v <= 1000:
            raise ValueError("must be in [1, 1000]")
        return v

    @field_validator("delay_samples")
    @classmethod
    def _d(cls, v):
        if v is not None and not 0 <= v <= 100:
            raise ValueError("must be in [0, 100]")
        return v

    @field_validator("duration_s")
    @classmethod
    def _dur(cls, v):
        if v > 600:
            raise ValueError("must be at most 600 s")
        return v


def parse_simulation(data, source: str = "") -> SimulationSpec:
    """Validate the ``simulation:`` mapping of a spec (a dict, or a SimulationSpec)."""
    if isinstance(data, SimulationSpec):
        return data
    if data is None:
        data = {}
    pre = f"{source}: " if source else ""
    if not isinstance(data, dict):
        raise SpecError(f"{pre}simulation: must be a mapping, got {type(data).__name__}")
    try:
        return SimulationSpec.model_validate(data)
    except ValidationError as e:
        raise SpecError(pre + format_validation_error(e, SimulationSpec, ("simulation",))) from None

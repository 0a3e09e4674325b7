"""Port dynamics of an SEA under a torque-control architecture (numeric forms).

The blocks are defined once, in the block table :mod:`synth.model.blocks`; the closed forms
come from it through the sympy derivation in :mod:`synth.model.derive`, shipped as the
generated module :mod:`synth.model.generated` (a feedforward registered at run time gets its
forms from :func:`synth.model.blocks.port_forms`).  Conventions (``docs/model.md``):
``Z_s = tau_s / omega_l`` is the spring-port impedance, the load-port admittance is
``Y = L / (1 + L Z_s) = 1 / (J_l s + B_l + Z_s)``, ``omega`` is always rad/s.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from fractions import Fraction
from functools import cached_property, lru_cache
import math

import numpy as np

from . import blocks as blk
from .structures import ARCHITECTURES, FEEDFORWARDS, structure_key

GAIN_CONVENTIONS = ("normalized", "raw")


@dataclass(frozen=True)
class Plant:
    """Two-mass SEA in spring coordinates (SI units).

    J_m [kg m^2], B_m [N m s/rad] motor; K [N/m] spring; N [m/rad] motor angle to
    spring deflection (the inverse gear ratio); J_l [kg], B_l [N s/m] load.  A rotary SEA
    (``kind="rotary"``): K [N m/rad], N [rad/rad], J_l [kg m^2], B_l [N m s/rad].
    ``Jh_m``, ``Bh_m``, ``Kh``, ``Nh`` are the controller's own model of the plant: the
    nominal motor the DOB inverts, and the spring and gearing the controller's blocks are
    built from (DOBt's Pt^-1, the feedforwards, the gain scale g = N); each defaults to the
    plant's value.  Under model error (or over a plant set) the plant's J_m, B_m, K, N vary
    while the controller keeps its model.
    """

    J_m: float
    B_m: float
    J_l: float
    B_l: float
    K: float
    N: float
    Jh_m: float | None = None
    Bh_m: float | None = None
    Kh: float | None = None
    Nh: float | None = None
    #: ``linear`` (K in N/m, ...) or ``rotary`` (K in N m/rad, ...): names the units only,
    #: the model is the same (:mod:`synth.units`)
    kind: str = "linear"

    def __post_init__(self):
        if self.Jh_m is None:
            object.__setattr__(self, "Jh_m", self.J_m)
        if self.Bh_m is None:
            object.__setattr__(self, "Bh_m", self.B_m)
        if self.Kh is None:
            object.__setattr__(self, "Kh", self.K)
        if self.Nh is None:
            object.__setattr__(self, "Nh", self.N)


@dataclass(frozen=True)
class Gains:
    """Controller gains in physical units.

    K_p [-] and K_d [s] of C = g (K_p + K_d s); f_dob_hz [Hz] the Q cutoff;
    q_damping the Q damping ratio; K_imp [N/m] and B_imp [N s/m] of I = K_imp/s + B_imp.
    """

    K_p: float
    K_d: float
    f_dob_hz: float
    K_imp: float
    B_imp: float = 0.0
    q_damping: float = 1.0

    @property
    def w_q(self) -> float:
        """Q cutoff in rad/s."""
        return 2.0 * math.pi * self.f_dob_hz


@dataclass(frozen=True)
class Structure:
    architecture: str
    feedforward: str
    gain_convention: str = "normalized"

    def __post_init__(self):
        if self.architecture not in ARCHITECTURES:
            raise ValueError(f"unknown architecture {self.architecture!r}")
        if self.feedforward not in FEEDFORWARDS and not blk.has_structure(
                self.architecture, self.feedforward):
            raise ValueError(f"unknown feedforward {self.feedforward!r}")
        if self.gain_convention not in GAIN_CONVENTIONS:
            raise ValueError(f"unknown gain convention {self.gain_convention!r}")

    @property
    def key(self) -> str:
        """Canonical structure key (``none/original`` is ``none/zero``, etc.)."""
        return structure_key(self.architecture, self.feedforward)

    @property
    def label(self) -> str:
        return f"{self.architecture}/{self.feedforward}"


@dataclass(frozen=True)
class Design:
    """A fully fixed design: plant, controller structure and gains."""

    plant: Plant
    structure: Structure
    gains: Gains

    def with_gains(self, **kw) -> "Design":
        return replace(self, gains=replace(self.gains, **kw))


def c_scale(plant: Plant, structure: Structure, exact: bool = False):
    """g in C = g (K_p + K_d s): the controller's N (``Nh``) for the normalised convention,
    1 for raw."""
    one = Fraction(1) if exact else 1.0
    if structure.gain_convention == "normalized":
        return Fraction(plant.Nh) if exact else plant.Nh
    return one


def block_params(plant: Plant, structure: Structure, K_p, K_d, w_q, zeta) -> "blk.Params":
    """The parameters of the block table for floats or symbols (gains may be CasADi)."""
    return blk.Params(*model_params(plant), c_scale(plant, structure), K_p, K_d, w_q, zeta)


def model_params(plant: Plant) -> tuple:
    """The plant's entries of :data:`synth.model.blocks.PARAM_NAMES`, in order
    (:data:`synth.model.blocks.PLANT_PARAMS`: ``J_m, B_m, Jh_m, Bh_m, Kh, Nh, K, N``, the
    arguments before ``g``)."""
    return tuple(getattr(plant, n) for n in blk.PLANT_PARAMS)


def structure_blocks(plant: Plant, structure: Structure, K_p, K_d, w_q, zeta) -> dict:
    """The blocks of ``structure`` from the block table (:func:`synth.model.blocks.blocks`),
    evaluated on floats or symbols: ``C``, ``C_ff``, ``Q``, ``P_inv``, ``F`` as (num, den)
    ascending coefficient lists (``None`` when not in the loop) and ``dob_input``."""
    return blk.blocks(structure.architecture, structure.feedforward,
                      block_params(plant, structure, K_p, K_d, w_q, zeta))


def design_blocks(design: "Design") -> dict:
    """:func:`structure_blocks` of a design (floats)."""
    g = design.gains
    return structure_blocks(design.plant, design.structure, g.K_p, g.K_d, g.w_q, g.q_damping)


def coefficient_forms(plant: Plant, structure: Structure, K_p, K_d, w_q, zeta, exact=False):
    """The port polynomials (Delta, N_w, N_ref, N_d; R_0, R_B, R_K, D) of the structure, for
    floats, Fractions (``exact``) or CasADi symbols: the generated module for the built-in
    structures, :func:`synth.model.blocks.port_forms` for a registered feedforward.

    Exact forms are cached (they do not depend on K_imp or B_imp, and the synthesis polish
    asks for the same ones from the interval and the certificate); treat them as read-only.
    """
    if exact:
        return _exact_forms(plant, structure.key, structure.gain_convention, float(K_p),
                            float(K_d), float(w_q), float(zeta), blk.revision())
    return _forms(plant, structure, K_p, K_d, w_q, zeta, False)


def _generated_exact(fn, args) -> dict:
    """The generated polynomials of a built-in structure in exact rationals: evaluated in
    python-flint's fmpq (the same exact values as with Fractions, faster), returned as
    Fractions."""
    from flint import fmpq

    out = fn(*(fmpq(a.numerator, a.denominator) for a in args))
    return {k: tuple(Fraction(int(c.p), int(c.q)) if isinstance(c, fmpq) else Fraction(c)
                     for c in v) for k, v in out.items()}


@lru_cache(maxsize=512)
def _exact_forms(plant: Plant, key: str, convention: str, K_p, K_d, w_q, zeta, revision):
    arch, ff = key.split("_", 1)
    return _forms(plant, Structure(arch, ff, convention), K_p, K_d, w_q, zeta, True)


def _forms(plant: Plant, structure: Structure, K_p, K_d, w_q, zeta, exact):
    fn = blk.forms_function(structure.key)
    if exact:
        args = (*(Fraction(v) for v in model_params(plant)),
                c_scale(plant, structure, True), Fraction(K_p), Fraction(K_d),
                Fraction(w_q), Fraction(zeta))
        if blk.is_generated(structure.key):
            return _generated_exact(fn, args)
    else:
        args = (*model_params(plant), c_scale(plant, structure), K_p, K_d, w_q, zeta)
    return fn(*args)


def dc_ratio(num, den) -> float:
    """lim_{s->0} num(s)/den(s) for ascending coefficient lists (inf for a pole at 0)."""
    for a, b in zip(list(num) + [0.0] * len(den), den):
        if b != 0:
            return a / b
        if a != 0:
            return math.inf
    return math.nan


def polyval_asc(c, z):
    """An ascending coefficient list evaluated at z, scalar or array
    (:func:`numpy.polynomial.polynomial.polyval`, Horner's scheme)."""
    return np.polynomial.polynomial.polyval(z, c)


def horner(c, x):
    """An ascending coefficient list evaluated at ``x`` by Horner's scheme, in whatever
    arithmetic ``c`` and ``x`` carry (CasADi, flint polynomials and balls, intervals): for
    the types :func:`polyval_asc` (numpy) cannot take.  0 for an empty list."""
    if not len(c):
        return 0
    acc = c[-1]
    for a in reversed(c[:-1]):
        acc = acc * x + a
    return acc


@dataclass(frozen=True)
class PortModel:
    """Numeric port dynamics of one design, vectorised over frequency."""

    design: Design
    forms: dict = field(repr=False, compare=False)

    @classmethod
    def from_design(cls, design: Design) -> "PortModel":
        g = design.gains
        return cls(design, coefficient_forms(design.plant, design.structure, g.K_p, g.K_d,
                                             g.w_q, g.q_damping))

    # --- polynomials ---------------------------------------------------------
    @cached_property
    def delta(self) -> np.ndarray:
        """Unreduced characteristic polynomial (ascending powers of s), load velocity imposed."""
        return np.array(blk.poly_trim(self.forms["Delta"]), dtype=float)

    @cached_property
    def numerator(self) -> np.ndarray:
        """n(s) of Z_s = n / (s Delta): n = s N_w + (K_imp + B_imp s) N_ref (ascending)."""
        g = self.design.gains
        n = blk.port_numerator([float(c) for c in self.forms["N_w"]],
                               [float(c) for c in self.forms["N_ref"]],
                               float(g.K_imp), float(g.B_imp))
        return np.array(blk.poly_trim(n), dtype=float)

    @cached_property
    def denominator(self) -> np.ndarray:
        """s Delta(s) (ascending)."""
        return np.concatenate([[0.0], self.delta])

    # --- frequency response --------------------------------------------------
    def z_spring(self, omega) -> np.ndarray:
        """Z_s(j omega) [N s/m], omega in rad/s."""
        sj = 1j * np.asarray(omega, dtype=float)
        g = self.design.gains
        nw = polyval_asc(list(self.forms["N_w"]), sj)
        nr = polyval_asc(list(self.forms["N_ref"]), sj)
        de = polyval_asc(list(self.forms["Delta"]), sj)
        return (nw + nr * (g.K_imp / sj + g.B_imp)) / de

    def re_z_spring(self, omega) -> np.ndarray:
        """Re Z_s(j omega) from the real-part polynomials (pole at 0 deflated exactly)."""
        x = np.asarray(omega, dtype=float) ** 2
        g = self.design.gains
        f = self.forms
        num = (polyval_asc(list(f["R_0"]), x) + g.B_imp * polyval_asc(list(f["R_B"]), x)
               + g.K_imp * polyval_asc(list(f["R_K"]), x))
        return num / polyval_asc(list(f["D"]), x)

    def y_load(self, omega) -> np.ndarray:
        """Load-port admittance Y = L / (1 + L Z_s) = 1 / (J_l s + B_l + Z_s) [m/(N s)]."""
        p = self.design.plant
        w = np.asarray(omega, dtype=float)
        return 1.0 / (1j * w * p.J_l + p.B_l + self.z_spring(w))

    def torque_tracking(self, omega) -> np.ndarray:
        """tau_s / tau_ref with the load fixed (omega_l = 0)."""
        sj = 1j * np.asarray(omega, dtype=float)
        return polyval_asc(list(self.forms["N_ref"]), sj) / polyval_asc(list(self.forms["Delta"]), sj)

    # --- scalar metrics ------------------------------------------------------
    @property
    def dc_residue(self) -> float:
        """lim_{s->0} s Z_s(s) = K_imp N_ref(0) / Delta(0) [N/m] (common roots at s = 0
        divided out; inf for a higher-order pole)."""
        return dc_ratio(self.numerator, self.delta)

    @property
    def rendered_stiffness(self) -> float:
        """Rendered DC stiffness lim_{omega->0} |omega Z_s(j omega)| [N/m] (the paper's eq. 3)."""
        return abs(self.dc_residue)

    @property
    def rendered_ratio_per_kimp(self) -> float:
        """Rendered stiffness per unit K_imp: N_ref(0) / Delta(0) (independent of K_imp)."""
        return dc_ratio(self.forms["N_ref"], self.forms["Delta"])

    # --- LTI objects ----------------------------------------------------------
    def transfer_function(self, port: str = "spring"):
        """``control.TransferFunction`` of Z_s = tau_s / omega_l (``spring``: input
        ``omega_l``, output ``tau_s``) or of Y = omega_l / tau_e (``load``: input ``tau_e``,
        output ``omega_l``)."""
        import control

        num = self.numerator[::-1]
        den = self.denominator[::-1]
        if port == "spring":
            return control.tf(num, den, inputs="omega_l", outputs="tau_s", name="Z_s")
        p = self.design.plant
        # Y = s Delta / ((J_l s + B_l) s Delta + n)
        ld = np.polymul([p.J_l, p.B_l], den)
        ld = np.polyadd(ld, num)
        return control.tf(den, ld, inputs="tau_e", outputs="omega_l", name="Y")

"""Controller blocks as transfer functions, their Tustin discretisation, and the
sampled-data passivity re-check.

Block structure and signs follow :mod:`synth.model.derive` (the source of truth):

* impedance law ``tau_ref = I w_l``, ``I = K_imp/s + B_imp``; at run time the integrator is
  the load position sensor: ``tau_ref = K_imp theta_l + B_imp omega_l``;
* torque law ``u = C (tau_ref - tau_s) + C_ff tau_ref - dhat``, ``C = g (K_p + K_d s)``;
* DOBm ``dhat = Q Pm^-1 w_m - Q u``, DOBt ``dhat = Q Pt^-1 tau_s - Q u``.  The improper
  nominal inverses are only ever realised as the proper products ``F = Q P^-1``.

Every block here is at most second order and becomes one second-order section (SOS)
with the coefficient convention (``a0 = 1``; note the **minus** signs on a1, a2)::

    y[k] = b0 u[k] + b1 u[k-1] + b2 u[k-2] - a1 y[k-1] - a2 y[k-2]

i.e. ``H(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)``.

Discretisation (``docs/gain-file.md``, "Discretisation"):

* ``Q``, ``F = Q P^-1`` and ``C_ff``: Tustin ``s -> c (z - 1)/(z + 1)`` pre-warped at the Q
  cutoff, ``c = w_q / tan(w_q T / 2)`` (``prewarp=False``: ``c = 2/T``).
* ``C``: the derivative is realised with a first-order roll-off,
  ``C = g (K_p + K_d s / (1 + s/w_d))``, ``w_d = 2 pi derivative_rolloff_hz`` (default
  ten times the sample rate, 0.57 deg of phase at fs/10), discretised by plain Tustin
  (``c = 2/T``, so the low-frequency derivative gain is exact).  The pure Tustin
  differentiator would put an undamped pole at z = -1; the roll-off moves it to
  ``z = (2/T - w_d)/(2/T + w_d)`` (-0.939 at the default).

Sampled-data re-check (``docs/gain-file.md``, "Discrete certificate"): the load velocity
is imposed as a sinusoid ``w_l = e^{j w t}``; the controller (the discrete blocks at
``z = e^{j w T}``) sees the samples of the plant signals, its output reaches the
continuous plant through a zero-order hold after ``delay_samples`` samples.  The samples
of the plant outputs are ``P_w(jw) + z^-d G(z) U`` with ``G`` the exact ZOH discretisation
of the plant (this sums every alias of the held input exactly), so the controller output
``U`` and the fundamental of the continuous spring force follow in closed form per
frequency: ``Z_s(w)`` is that fundamental over ``w_l``, and since the harmonics of tau_s
are orthogonal to a sinusoidal ``w_l``, ``Re Z_s(w) |w_l|^2 / 2`` is exactly the mean power
into the actuator.  It is exact for single sinusoids; a sampled-data loop is periodically
time-varying, so this is not a proof of passivity for every input.  (No anti-alias
filter is modelled: the measured signals are sampled as they are.)  Re Z_s is evaluated
on a dense log grid up to Nyquist and every local minimum is refined (bounded Brent).
Internal stability is checked exactly in the sampled model (ZOH-discretised plant, the
runtime difference equations, the delay): the eigenvalues of the closed loop.  Numeric
(floating point), not an exact certificate.
"""
from __future__ import annotations

from dataclasses import dataclass, asdict
import functools
import math
import warnings

import numpy as np

from ..model.blocks import ARCHITECTURE_TABLE, poly_add, poly_neg
from ..model.core import Design, design_blocks, horner, structure_blocks
from ..model.plant_ss import zoh
from ..units import units_of

DEFAULT_SAMPLE_RATE_HZ = 1000.0
DEFAULT_DELAY_SAMPLES = 1
ROLLOFF_PER_SAMPLE_RATE = 10.0   # default derivative roll-off = 10 * sample rate
SOS_CONVENTION = "y[k] = b0 u[k] + b1 u[k-1] + b2 u[k-2] - a1 y[k-1] - a2 y[k-2]"
BLOCKS = ("C", "C_ff", "Q", "F")


class DiscretePassivityWarning(UserWarning):
    """The sampled-data loop is not passive although the continuous design is."""


# --- continuous blocks -------------------------------------------------------------
@dataclass(frozen=True)
class TF:
    """Continuous transfer function num(s)/den(s), coefficients in ascending powers of s."""

    num: tuple
    den: tuple

    def __call__(self, s):
        s = np.asarray(s)
        return _polyval(self.num, s) / _polyval(self.den, s)

    def to_dict(self) -> dict:
        return {"num": [float(v) for v in self.num], "den": [float(v) for v in self.den]}


def _polyval(c, z):
    return np.polynomial.polynomial.polyval(np.asarray(z, dtype=complex), c)


def _tf(block):
    return None if block is None else TF(tuple(block[0]), tuple(block[1]))


def continuous_blocks(design: Design) -> dict:
    """The controller blocks of ``design`` as :class:`TF` (``None`` if not in the loop).

    From the block table (:func:`synth.model.core.design_blocks`): ``I`` (K_imp/s + B_imp),
    ``C`` (g (K_p + K_d s), ideal), ``C_ff``, ``Q``, ``P_inv`` (the improper nominal
    inverse, for the record) and ``F`` (the proper ``Q P^-1`` that is implemented).
    """
    g = design.gains
    b = design_blocks(design)
    out = {"I": TF((g.K_imp, g.B_imp), (0.0, 1.0))}
    out.update({k: _tf(b[k]) for k in ("C", "C_ff", "Q", "P_inv", "F")})
    return out


def rolloff(C: TF, w_d: float) -> TF:
    """The implemented PD law ``g (K_p + K_d s / (1 + s/w_d))`` of ``C = g (K_p + K_d s)``."""
    if len(C.num) != 2 or tuple(C.den) != (1,):
        raise ValueError("the derivative roll-off needs a PD law C = g (K_p + K_d s)")
    kp, kd = C.num                                     # g K_p, g K_d
    return TF((kp, kp / w_d + kd), (1.0, 1.0 / w_d))


# --- second-order sections ---------------------------------------------------------
@dataclass(frozen=True)
class SOS:
    """One section, ``H(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)``."""

    b0: float
    b1: float
    b2: float
    a1: float
    a2: float

    def __call__(self, z):
        zi = 1.0 / np.asarray(z, dtype=complex)
        return (self.b0 + zi * (self.b1 + zi * self.b2)) / (1.0 + zi * (self.a1 + zi * self.a2))

    def to_dict(self) -> dict:
        return {k: float(v) for k, v in asdict(self).items()}

    @property
    def num_z(self) -> np.ndarray:
        """Numerator as a polynomial in z, descending (b0 z^2 + b1 z + b2)."""
        return np.array([self.b0, self.b1, self.b2])

    @property
    def den_z(self) -> np.ndarray:
        return np.array([1.0, self.a1, self.a2])


def tustin(tf: TF, c: float) -> SOS:
    """Bilinear map ``s -> c (z-1)/(z+1)`` of a TF of order <= 2 (c = 2/T: plain Tustin).

    A first-order TF gives a first-order section (b2 = a2 = 0), never a pole at z = -1.
    Not :func:`scipy.signal.bilinear`: its ``normalize`` drops numerator coefficients
    below 1e-14 in absolute value (with a ``BadCoefficients`` warning), which is wrong
    for blocks of small scale (``bilinear([1e-20, 0], [1e-3, 1], fs=1000)`` returns one
    coefficient instead of two); ``tests/test_discrete.py`` checks this map against
    scipy's where scipy's is well conditioned.
    """
    n = max(len(tf.num), len(tf.den)) - 1
    if n > 2:
        raise ValueError("tustin: only blocks of order <= 2")
    num = list(tf.num) + [0.0] * (n + 1 - len(tf.num))
    den = list(tf.den) + [0.0] * (n + 1 - len(tf.den))

    def mapped(coeffs):
        # sum_k a_k c^k (z-1)^k (z+1)^(n-k), as descending coefficients in z
        acc = np.zeros(n + 1)
        for k, a in enumerate(coeffs):
            acc += a * c**k * np.array(_tustin_term(n, k))
        return acc

    bn, an = mapped(num), mapped(den)
    if an[0] == 0:
        raise ValueError("tustin: the mapped denominator vanishes at z = infinity")
    bn, an = bn / an[0], an / an[0]
    bn = list(bn) + [0.0] * (3 - len(bn))
    an = list(an) + [0.0] * (3 - len(an))
    return SOS(float(bn[0]), float(bn[1]), float(bn[2]), float(an[1]), float(an[2]))


@functools.lru_cache(maxsize=None)
def _tustin_term(n: int, k: int) -> tuple:
    """(z - 1)^k (z + 1)^(n - k), descending coefficients (cached: :func:`tustin` is called
    for every block of every design the bound's candidate scan discretises)."""
    return tuple(np.polymul(_binom_pow([1.0, -1.0], k), _binom_pow([1.0, 1.0], n - k)))


def _binom_pow(p, k):
    out = np.array([1.0])
    for _ in range(k):
        out = np.polymul(out, p)
    return out


@dataclass(frozen=True)
class DiscreteBlocks:
    """The discretised controller of one design at one sample rate."""

    architecture: str
    sample_rate_hz: float
    prewarp_hz: float | None          # None: plain Tustin for the Q-based blocks
    derivative_rolloff_hz: float
    K_imp: float                       # [N/m], tau_ref = K_imp theta_l + B_imp omega_l
    B_imp: float                       # [N s/m]
    sections: dict                     # block name -> SOS, or None when not in the loop

    @property
    def T(self) -> float:
        return 1.0 / self.sample_rate_hz


def discretize(design: Design, sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ, *,
               prewarp: bool = True, derivative_rolloff_hz: float | None = None) -> DiscreteBlocks:
    """Tustin discretisation of the controller of ``design`` (see the module docstring)."""
    if not (sample_rate_hz > 0 and math.isfinite(sample_rate_hz)):
        raise ValueError("sample_rate_hz must be positive and finite")
    T = 1.0 / sample_rate_hz
    g = design.gains
    fd = ROLLOFF_PER_SAMPLE_RATE * sample_rate_hz if derivative_rolloff_hz is None \
        else float(derivative_rolloff_hz)
    if not fd > 0:
        raise ValueError("derivative_rolloff_hz must be positive")
    blocks = continuous_blocks(design)
    arch = design.structure.architecture
    if prewarp and arch != "none":          # without a DOB there is no Q to pre-warp for
        if g.w_q * T / 2 >= math.pi / 2:
            raise ValueError(f"Q cutoff {g.f_dob_hz:g} Hz is at or above Nyquist "
                             f"({sample_rate_hz / 2:g} Hz): cannot pre-warp")
        c_q, pw = g.w_q / math.tan(g.w_q * T / 2), g.f_dob_hz
    else:
        c_q, pw = 2.0 / T, None
    w_d = 2.0 * math.pi * fd
    sections = {"C": tustin(rolloff(blocks["C"], w_d), 2.0 / T), "C_ff": tustin(blocks["C_ff"], c_q),
                "Q": None if blocks["Q"] is None else tustin(blocks["Q"], c_q),
                "F": None if blocks["F"] is None else tustin(blocks["F"], c_q)}
    return DiscreteBlocks(architecture=arch, sample_rate_hz=float(sample_rate_hz),
                          prewarp_hz=pw, derivative_rolloff_hz=fd, K_imp=g.K_imp,
                          B_imp=g.B_imp, sections=sections)


# --- controller channels (continuous or discrete) ----------------------------------
CHANNELS = ("tau_s", "omega_m", "theta_l", "omega_l")


def channel_gains(architecture, C, C_ff, Q, F, K_imp, B_imp, one_minus_q=None) -> dict:
    """Per-input responses to u from block values at one or many frequencies.

    Solves the torque law and the DOB row of :func:`synth.model.blocks.loop_matrix` for u:
    ``u (1 - Q) = C (tau_ref - tau_s) + C_ff tau_ref - F y`` with y the DOB's input
    (:data:`synth.model.blocks.ARCHITECTURE_TABLE`: w_m for DOBm, tau_s for DOBt),
    ``tau_ref = K_imp theta_l + B_imp omega_l``.  Block values are numpy (complex) or
    :class:`Cx` (real arithmetic, CasADi); ``one_minus_q`` replaces ``1 - Q`` when given.
    """
    if isinstance(C, Cx):
        one, zero = Cx(1.0), Cx(0.0)
    else:
        one = np.ones_like(np.asarray(C), dtype=complex)
        zero = 0 * one
    dob = ARCHITECTURE_TABLE[architecture]
    if dob is None:
        den, f_m, f_t = one, zero, zero
    else:
        den = 1.0 - Q if one_minus_q is None else one_minus_q
        f_m, f_t = (F, zero) if dob[0] == "omega_m" else (zero, F)
    h_ref = (C + C_ff) / den
    return {"tau_s": -(C + f_t) / den, "omega_m": -f_m / den,
            "theta_l": h_ref * K_imp, "omega_l": h_ref * B_imp}


def continuous_controller_response(design: Design, omega) -> dict:
    """Continuous controller, each input channel to u, at s = j omega (omega rad/s)."""
    s = 1j * np.asarray(omega, dtype=float)
    b = continuous_blocks(design)
    ev = {k: (None if b[k] is None else b[k](s)) for k in ("C", "C_ff", "Q", "F")}
    return channel_gains(design.structure.architecture, ev["C"], ev["C_ff"], ev["Q"], ev["F"],
                         design.gains.K_imp, design.gains.B_imp)


def discrete_controller_response(blocks: DiscreteBlocks, omega) -> dict:
    """Discrete controller, each input channel to u, at z = exp(j omega T) (omega rad/s)."""
    z = np.exp(1j * np.asarray(omega, dtype=float) * blocks.T)
    sec = blocks.sections
    ev = {k: (None if sec[k] is None else sec[k](z)) for k in BLOCKS}
    return channel_gains(blocks.architecture, ev["C"], ev["C_ff"], ev["Q"], ev["F"],
                         blocks.K_imp, blocks.B_imp)


# --- sampled-data port -------------------------------------------------------------
def _z_from_channels(design: Design, omega, ch: dict, hold):
    """Z_s = tau_s / w_l of the plant closed by ``u_plant = hold * u`` (w_l = 1 imposed).

    Plant rows of :func:`synth.model.derive.block_equations`: (J_m s + B_m) w_m + N tau_s = u_plant,
    s tau_s - K N w_m = K w_l; the controller u = G_t tau_s + G_m w_m + theta/omega_l terms
    with theta_l = w_l / s.
    """
    p = design.plant
    s = 1j * np.asarray(omega, dtype=float)
    u_ref = ch["theta_l"] / s + ch["omega_l"]          # u per unit w_l through tau_ref
    a = p.J_m * s + p.B_m - hold * ch["omega_m"]
    b = p.N - hold * ch["tau_s"]
    return (hold * u_ref + a / p.N) / (a * s / (p.K * p.N) + b)


def zoh_delay(omega, sample_rate_hz: float, delay_samples: int):
    """ZOH (1 - e^{-j w T})/(j w T) times the computation delay e^{-j w T d}."""
    wT = np.asarray(omega, dtype=float) / sample_rate_hz
    zoh = np.exp(-0.5j * wT) * np.sinc(wT / (2 * math.pi))     # exact, finite at w = 0
    return zoh * np.exp(-1j * wT * delay_samples)


def plant_input_matrices(plant, num=float):
    """(A, b) of the plant x = (w_m, tau_s) driven by the motor command u: x' = A x + b u.
    ``num`` converts each plant parameter first (``float``; ``flint.arb`` gives balls, an
    object array)."""
    J, B, K, N = (num(v) for v in (plant.J_m, plant.B_m, plant.K, plant.N))
    zero = num(0.0)
    return (np.array([[-B / J, -N / J], [K * N, zero]]), np.array([1 / J, zero]))


def zoh_plant_span(plant, t: float):
    """(Phi, Gamma) = (e^{A t}, int_0^t e^{A s} b ds) of the plant x = (w_m, tau_s), input u,
    over a span t [s] (:func:`synth.model.plant_ss.zoh`; t may be a fraction of a sample)."""
    A, b = plant_input_matrices(plant)
    return zoh(A, b, t)


def zoh_plant(plant, sample_rate_hz: float):
    """Exact zero-order-hold discretisation (Phi, Gamma) of the plant x = (w_m, tau_s), input u."""
    return zoh_plant_span(plant, 1.0 / sample_rate_hz)


def sampled_plant(Phi, Gam, z, zd=1.0):
    """(G_tau, G_m): the tau_s and w_m entries of ``zd (z I - Phi)^-1 Gam`` (the sampled plant
    times the delay ``zd = z^-d``) in closed form for the 2x2 ``Phi``; ``z`` scalar or array."""
    (a, b), (c, d) = Phi
    det = (z - a) * (z - d) - b * c
    return (zd * (c * Gam[0] + (z - a) * Gam[1]) / det,
            zd * ((z - d) * Gam[0] + b * Gam[1]) / det)


def plant_response(plant, w: np.ndarray):
    """``(s, P_w,tau, P_w,m, P_u,tau, P_u,m)`` at s = j w: the plant's tau_s and omega_m
    responses to the load velocity (P_w) and to the motor command (P_u), continuous time."""
    p = plant
    s = 1j * w
    den = s * (p.J_m * s + p.B_m) + p.K * p.N**2
    return (s, p.K * (p.J_m * s + p.B_m) / den, -p.K * p.N / den, p.K * p.N / den, s / den)


def _z_sampled(design: Design, omega, ch: dict, sample_rate_hz: float, delay_samples: int,
               aliasing: bool = True, zoh=None):
    """Fundamental of tau_s / w_l of the sampled-data loop, w_l = e^{j w t} imposed.

    Plant: y = P_w w_l + P_u u_plant (rows of synth.model.derive.block_equations), u_plant the
    ZOH of u delayed d samples.  The samples of y are Y = P_w(jw) + z^-d G(z) U with G the
    exact ZOH discretisation of P_u (it sums every alias of the ZOH output exactly), the
    controller U = K(z) Y, so U = K P_w / (1 - z^-d K G); the fundamental of the continuous
    tau_s is P_w,tau + P_u,tau(jw) H0(jw) U with H0 the ZOH-and-delay response.
    ``aliasing=False`` replaces z^-d G by P_u H0 (the first-harmonic approximation).
    """
    w = np.asarray(omega, dtype=float)
    s, pw_t, pw_m, pu_t, pu_m = plant_response(design.plant, w)
    h0 = zoh_delay(w, sample_rate_hz, delay_samples)
    if aliasing:
        Phi, Gam = zoh_plant(design.plant, sample_rate_hz) if zoh is None else zoh
        z = np.exp(s / sample_rate_hz)
        a_t, a_m = sampled_plant(Phi, Gam, z, z ** (-delay_samples))
    else:
        a_t, a_m = h0 * pu_t, h0 * pu_m
    kpw, ka = sampled_loop_terms(ch, pw_t, pw_m, s, a_t, a_m)
    return pw_t + pu_t * h0 * kpw / (1.0 - ka)


def sampled_loop_terms(ch: dict, pw_t, pw_m, s, a_t, a_m):
    """``(K P_w, K z^-d G)`` of the sampled loop at one frequency: the controller's output per
    unit load velocity through the plant's load responses (``P_w,tau``, ``P_w,m``, and
    theta_l = w_l/s, omega_l = w_l), and its loop gain through the delayed sampled plant
    (``a_t``, ``a_m`` = z^-d G_tau, z^-d G_m).  ``ch`` the controller channels
    (:func:`channel_gains`).  The fundamental of tau_s per unit w_l is then
    ``P_w,tau + P_u,tau H0 z^-d K P_w / (1 - K z^-d G)`` (:func:`_z_sampled`); K_imp enters
    only through ``ch["theta_l"]``, so only the first term, and affinely.  Any arithmetic
    (numpy, :class:`Cx` of floats, CasADi or ball polynomials)."""
    kpw = ch["tau_s"] * pw_t + ch["omega_m"] * pw_m + ch["theta_l"] / s + ch["omega_l"]
    ka = ch["tau_s"] * a_t + ch["omega_m"] * a_m
    return kpw, ka


def sampled_z_spring(design: Design, omega, sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
                     delay_samples: int = DEFAULT_DELAY_SAMPLES, blocks: DiscreteBlocks | None = None,
                     aliasing: bool = True, zoh=None, **discretize_options) -> np.ndarray:
    """Sampled-data Z_s(j omega) [N s/m]: the fundamental of tau_s for w_l = e^{j omega t}
    (``zoh``: :func:`zoh_plant` of the design's plant at the rate, if already computed)."""
    if blocks is None:
        blocks = discretize(design, sample_rate_hz, **discretize_options)
    ch = discrete_controller_response(blocks, omega)
    return _z_sampled(design, omega, ch, blocks.sample_rate_hz, delay_samples, aliasing, zoh)


def sampled_re_z_spring(design: Design, omega, sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
                        delay_samples: int = DEFAULT_DELAY_SAMPLES, **discretize_options) -> np.ndarray:
    """Re of :func:`sampled_z_spring` on a numpy grid (for a gridded NLP constraint)."""
    return sampled_z_spring(design, omega, sample_rate_hz, delay_samples,
                            **discretize_options).real


def continuous_z_spring_from_blocks(design: Design, omega) -> np.ndarray:
    """Z_s from the continuous blocks via the same reduction (cross-check of the algebra)."""
    return _z_from_channels(design, omega, continuous_controller_response(design, omega), 1.0)


def sampled_loop_poles(design: Design, blocks: DiscreteBlocks, delay_samples: int) -> np.ndarray:
    """Eigenvalues of the sampled closed loop (w_l = 0 imposed, so theta_l = omega_l = 0).

    Plant states (w_m, tau_s) discretised exactly with a zero-order hold; the controller
    is the state space of the runtime difference equations
    (:meth:`synth.deploy.runtime.Controller.state_space`); ``delay_samples`` delay states carry u.
    """
    from scipy.linalg import eigvals

    from .runtime import Controller

    Phi, Gam = zoh_plant(design.plant, blocks.sample_rate_hz)
    ctrl = Controller(blocks.architecture, blocks.sections, blocks.K_imp, blocks.B_imp,
                      blocks.sample_rate_hz, delay_samples)
    Ac, Bc, Cc, Dc = ctrl.state_space()
    Bc, Dc = Bc[:, :2], Dc[0, :2]                 # inputs tau_s, omega_m
    Cy = np.array([[0.0, 1.0], [1.0, 0.0]])       # (tau_s, omega_m) from (w_m, tau_s)
    nc, d = Ac.shape[0], delay_samples
    n = 2 + nc + d
    M = np.zeros((n, n))
    ip, ic = slice(0, 2), slice(2, 2 + nc)
    # controller: x_c+ = Ac x_c + Bc Cy x_p ; u = Cc x_c + Dc Cy x_p
    M[ic, ip] = Bc @ Cy
    M[ic, ic] = Ac
    u_row = np.zeros(n)
    u_row[ip] = Dc @ Cy
    u_row[ic] = Cc[0]
    if d == 0:
        M[ip, :] += np.outer(Gam, u_row)
    else:
        M[2 + nc, :] = u_row                      # q_1+ = u
        for i in range(1, d):
            M[2 + nc + i, 2 + nc + i - 1] = 1.0   # q_{i+1}+ = q_i
        M[ip, 2 + nc + d - 1] += Gam              # the plant sees q_d
    M[ip, ip] += Phi
    return eigvals(M)


# --- the discrete re-check -----------------------------------------------------------
@dataclass(frozen=True)
class SampledDataCheck:
    """Sampled-data passivity check of one port (numeric, see the module docstring)."""

    port: str
    passive: bool
    margin: float              # min over the grid of Re Z_s + shift [N s/m]
    worst_omega: float         # [rad/s]
    required_margin: float
    stable: bool
    max_pole_modulus: float    # of the sampled closed loop (< 1: stable)
    sample_rate_hz: float
    delay_samples: int
    nyquist_omega: float       # [rad/s]
    grid_points: int
    continuous_passive: bool | None
    lost_passivity: bool       # continuous passive, sampled-data not
    method: str
    reason: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


def _method(n):
    return (f"sampled-data steady state for a sinusoidal load velocity: discrete controller at "
            f"exp(jwT), ZOH and computation delay, exact ZOH-discretised plant (all aliases), "
            f"fundamental of tau_s; Re Z_s on {n} log-spaced points up to Nyquist, each local "
            f"minimum refined by bounded Brent; stability from the eigenvalues of the sampled "
            f"closed loop (numeric, floating point)")


def minimize_on_grid(fun, w_lo: float, w_hi: float, points: int = 4000):
    """min of a vectorised fun on [w_lo, w_hi]: log grid, then refine each local minimum."""
    from scipy.optimize import minimize_scalar

    lw = np.linspace(math.log(w_lo), math.log(w_hi), points)
    vals = fun(np.exp(lw))
    best_v, best_w = float(vals.min()), float(np.exp(lw[vals.argmin()]))
    idx = [i for i in range(points)
           if (i == 0 or vals[i] <= vals[i - 1]) and (i == points - 1 or vals[i] <= vals[i + 1])]
    for i in idx:
        lo, hi = lw[max(i - 1, 0)], lw[min(i + 1, points - 1)]
        if hi <= lo:
            continue
        r = minimize_scalar(lambda x: float(fun(np.array([math.exp(x)]))[0]), bounds=(lo, hi),
                            method="bounded", options={"xatol": 1e-10})
        if r.fun < best_v:
            best_v, best_w = float(r.fun), float(math.exp(r.x))
    return best_v, best_w


def discrete_check(design: Design, sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
                   delay_samples: int = DEFAULT_DELAY_SAMPLES, required_margin: float = 0.0,
                   continuous: dict | None = None, *, points: int = 4000,
                   omega_min: float = 1e-3, warn: bool = True, blocks: DiscreteBlocks | None = None,
                   **discretize_options) -> dict:
    """Sampled-data passivity of both ports -> ``{"spring": SampledDataCheck, "load": ...}``.

    ``continuous``: the continuous certificates (port -> :class:`synth.certification.certify.Certificate`),
    used to flag ``lost_passivity`` and to emit :class:`DiscretePassivityWarning`.
    """
    if delay_samples < 0 or int(delay_samples) != delay_samples:
        raise ValueError("delay_samples must be a non-negative integer")
    delay_samples = int(delay_samples)
    if blocks is None:
        blocks = discretize(design, sample_rate_hz, **discretize_options)
    w_nyq = math.pi * blocks.sample_rate_hz
    zoh = zoh_plant(design.plant, blocks.sample_rate_hz)
    re_z = lambda w: _z_sampled(design, w, discrete_controller_response(blocks, w),  # noqa: E731
                                blocks.sample_rate_hz, delay_samples, zoh=zoh).real
    mn, w_worst = minimize_on_grid(re_z, omega_min, w_nyq, points)
    poles = sampled_loop_poles(design, blocks, delay_samples)
    rho = float(np.max(np.abs(poles))) if poles.size else 0.0
    stable = rho < 1.0 - 1e-9
    out = {}
    for port in ("spring", "load"):
        shift = design.plant.B_l if port == "load" else 0.0
        margin = mn + shift
        ok = margin >= required_margin
        reasons = []
        if not stable:
            reasons.append(f"sampled closed loop unstable (max |pole| = {rho:.6g})")
        if not ok:
            reasons.append(f"sampled-data real part below required margin "
                           f"({margin:.6g} < {required_margin:g} {units_of(design.plant.kind).damping} at {w_worst:.4g} rad/s)")
        cont = None if continuous is None or port not in continuous else bool(continuous[port].passive)
        passive = stable and ok
        lost = bool(cont) and not passive
        out[port] = SampledDataCheck(
            port=port, passive=passive, margin=float(margin), worst_omega=w_worst,
            required_margin=float(required_margin), stable=stable, max_pole_modulus=rho,
            sample_rate_hz=blocks.sample_rate_hz, delay_samples=delay_samples,
            nyquist_omega=w_nyq, grid_points=points, continuous_passive=cont,
            lost_passivity=lost, method=_method(points), reason="; ".join(reasons))
        if lost and warn:
            warnings.warn(f"{design.structure.label} {port} port: passive in continuous time but "
                          f"NOT at {blocks.sample_rate_hz:g} Hz with {delay_samples} sample(s) "
                          f"delay: {out[port].reason}", DiscretePassivityWarning, stacklevel=2)
    return out


# --- the same sampled-data Re Z_s in real arithmetic, for CasADi -----------------------
def _cx_eval(num, den, s):
    """num(s)/den(s) of ascending coefficient lists at a :class:`Cx` point."""
    return cx_polyval(num, s) / cx_polyval(den, s)


def cx_polyval(c, s):
    """An ascending coefficient list at a :class:`Cx` point, a :class:`Cx` (Horner; the
    leading coefficient made a :class:`Cx`, so a constant is one too)."""
    return horner(list(c[:-1]) + [Cx.of(c[-1])], s)


class Cx:
    """A complex number as a (re, im) pair of any real scalar type (float, CasADi SX/MX)."""

    __slots__ = ("re", "im")

    def __init__(self, re, im=0.0):
        self.re, self.im = re, im

    @staticmethod
    def of(v):
        if isinstance(v, Cx):
            return v
        if isinstance(v, complex):
            return Cx(v.real, v.imag)
        return Cx(v, 0.0)

    def __add__(self, o):
        o = Cx.of(o)
        return Cx(self.re + o.re, self.im + o.im)

    __radd__ = __add__

    def __sub__(self, o):
        o = Cx.of(o)
        return Cx(self.re - o.re, self.im - o.im)

    def __rsub__(self, o):
        return Cx.of(o) - self

    def __neg__(self):
        return Cx(-self.re, -self.im)

    def __mul__(self, o):
        o = Cx.of(o)
        return Cx(self.re * o.re - self.im * o.im, self.re * o.im + self.im * o.re)

    __rmul__ = __mul__

    def __truediv__(self, o):
        o = Cx.of(o)
        d = o.re * o.re + o.im * o.im
        return Cx((self.re * o.re + self.im * o.im) / d, (self.im * o.re - self.re * o.im) / d)

    def __rtruediv__(self, o):
        return Cx.of(o) / self


#: numbers of one grid frequency in the sampled-data constraint (:func:`sampled_constraint_data`)
SAMPLED_ROW = 13


def sampled_constraint_data(plant, omega, sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
                            delay_samples: int = DEFAULT_DELAY_SAMPLES) -> np.ndarray:
    """The gain-free numbers of :func:`sampled_re_z_spring_expr` at each grid frequency:
    one row of :data:`SAMPLED_ROW` reals per omega [rad/s], ``tan(w T/2)`` and the real and
    imaginary parts of ``P_w,tau``, ``P_w,m`` (the plant's tau_s and omega_m responses to
    the load velocity, :func:`plant_response`), ``j w``, ``P_u H0 z^-d`` (the command path with the hold and
    the delay) and the sampled plant ``G_tau z^-d``, ``G_m z^-d`` (exact ZOH).  An NLP
    takes them as parameters, so its sampled-data constraints are built once per structure
    and a new grid frequency is a new parameter column, not a new expression."""
    T = 1.0 / sample_rate_hz
    w = np.asarray(omega, dtype=float)
    Phi, Gam = zoh_plant(plant, sample_rate_hz)
    s, pw_t, pw_m, pu_t, _ = plant_response(plant, w)
    pu_h0 = pu_t * zoh_delay(w, sample_rate_hz, delay_samples)
    z = np.exp(s * T)
    a_t, a_m = sampled_plant(Phi, Gam, z, z ** (-delay_samples))
    cols = [np.tan(w * T / 2.0)]
    for c in (pw_t, pw_m, s, pu_h0, a_t, a_m):
        c = np.asarray(c, dtype=complex)
        cols += [c.real, c.imag]
    return np.column_stack(cols)


def sampled_re_z_spring_rows(plant, structure, K_p, K_d, f_dob_hz, K_imp, B_imp, q_damping,
                             rows, sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
                             prewarp: bool = True,
                             derivative_rolloff_hz: float | None = None) -> list:
    """:func:`sampled_re_z_spring_expr` from the rows of :func:`sampled_constraint_data`
    (numbers or CasADi symbols): one real expression of the gains per row."""
    p, st = plant, structure
    T = 1.0 / sample_rate_hz
    w_q = 2.0 * math.pi * f_dob_hz
    if isinstance(w_q, (int, float, np.floating)):
        tan = math.tan
    else:  # a CasADi symbol (float() of one is nan, math.tan of one is nan)
        import casadi

        tan = casadi.tan
    c_q = w_q / tan(w_q * T / 2.0) if (prewarp and st.architecture != "none") else 2.0 / T
    fd = ROLLOFF_PER_SAMPLE_RATE * sample_rate_hz if derivative_rolloff_hz is None \
        else derivative_rolloff_hz
    w_d = 2.0 * math.pi * fd
    bl = structure_blocks(p, st, K_p, K_d, w_q, q_damping)
    c_impl = rolloff(TF(tuple(bl["C"][0]), tuple(bl["C"][1])), w_d)
    arch = st.architecture
    if bl["Q"] is not None:
        qn, qd = bl["Q"]
        q_rest = poly_add(qd, poly_neg(qn))                      # q_d - q_n: 1 - Q, no cancellation
    out = []
    for row in rows:
        t = row[0]
        pw_t, pw_m, s, pu_h0, a_t, a_m = (Cx(row[i], row[i + 1])
                                          for i in range(1, SAMPLED_ROW, 2))
        s_c = Cx(0.0, 2.0 / T * t)
        s_q = Cx(0.0, c_q * t)
        C = _cx_eval(c_impl.num, c_impl.den, s_c)
        cff = _cx_eval(*bl["C_ff"], s_q)
        if bl["Q"] is None:
            ch = channel_gains(arch, C, cff, None, None, K_imp, B_imp)
        else:
            q_den = _cx_eval(qd, [1], s_q)
            ch = channel_gains(arch, C, cff, _cx_eval(qn, [1], s_q) / q_den, _cx_eval(*bl["F"], s_q),
                               K_imp, B_imp, one_minus_q=_cx_eval(q_rest, [1], s_q) / q_den)
        kpw, ka = sampled_loop_terms(ch, pw_t, pw_m, s, a_t, a_m)
        zs = pw_t + pu_h0 * kpw / (1.0 - ka)
        out.append(zs.re)
    return out


def sampled_re_z_spring_expr(plant, structure, K_p, K_d, f_dob_hz, K_imp, B_imp, q_damping,
                             omega, sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
                             delay_samples: int = DEFAULT_DELAY_SAMPLES, prewarp: bool = True,
                             derivative_rolloff_hz: float | None = None) -> list:
    """Sampled-data Re Z_s(omega_i) [N s/m] as real expressions of the gains (floats or
    CasADi symbols), one per grid frequency (numeric, rad/s).

    The same quantity as :func:`sampled_re_z_spring` (exact ZOH plant, delay, the Tustin
    blocks of :func:`discretize`), written without complex numbers: a Tustin block at
    z = e^{j w T} is the continuous block at s = j c tan(w T/2) (c = w_q/tan(w_q T/2)
    pre-warped, or 2/T), so the gains enter only through real rational functions and tan;
    the plant, hold and delay enter through the numbers of :func:`sampled_constraint_data`.
    For an NLP that enforces the discrete condition (``export.enforce_discrete``).  The
    grid must lie strictly below Nyquist (tan(w T/2) is infinite there).
    """
    rows = sampled_constraint_data(plant, omega, sample_rate_hz, delay_samples)
    return sampled_re_z_spring_rows(plant, structure, K_p, K_d, f_dob_hz, K_imp, B_imp,
                                    q_damping, [[float(x) for x in r] for r in rows],
                                    sample_rate_hz, prewarp, derivative_rolloff_hz)

"""Exact sampled-data passivity certificate (intersample behaviour and every alias included).

The loop is the one of :mod:`synth.deploy.discrete`: the load velocity ``v = omega_l`` is imposed,
the runtime controller (:class:`synth.deploy.runtime.Controller`, the Tustin sections of
:func:`synth.deploy.discrete.discretize`) takes the samples ``y_k = y(k h)`` of
``(tau_s, omega_m, theta_l, omega_l)``, and its command ``u_k`` reaches the motor through a
zero-order hold after ``d = delay_samples`` samples.  The single-sinusoid check of
:func:`synth.deploy.discrete.discrete_check` measures only the fundamental of the port force; this
module decides passivity for every finite-energy input (docs/sampled-data.md).

Lifted frequency response (Fardad & Bamieh 2009, frequency-response operators).  At
``theta in [0, w_s)`` the aliases are ``w_n = theta + n w_s``, ``h = 1/f_s``.  With
``P11 = tau_s/v`` (u = 0), ``P12 = tau_s/u_plant``, ``P21 = (tau_s, omega_m, theta_l)/v``,
``H0(jw) = (1 - e^{-jwh})/(jw)``, ``G(z)`` the exact ZOH discretisation of the plant and
``K(z)`` the runtime controller, the port force of the alias vector ``(v_n)`` is::

    f_m = P11(j w_m) v_m + a_m sum_n c_n v_n,
    a_n = P12(j w_n) H0(j w_n) z^-d,   c_n = T(z) P21(j w_n) / h,   z = e^{j theta h},
    T(z) = K(z) / (1 - z^-d K(z) G(z)).

Parseval over ``theta`` gives ``int f v dt = (1/2pi) int_0^{w_s} <v, M(theta) v> dtheta``, so
the port is passive iff ``Herm M(theta) + shift >= 0`` for every theta (shift = B_l at the load
port, where ``J_l s`` is lossless; 0 at the spring port).  The **margin** is
``min_theta inf spec(Herm M(theta) + shift)`` [N s/m]; with ``e_0`` as test vector it is at most
the single-sinusoid margin.

The Hermitian part is ``Delta + V B V^*`` with ``Delta = diag(r_n - mu)``,
``r_n = Re P11(j w_n) + shift``, ``V = [e_0, A', y']`` (``A'_n = P12(j w_n)/(j w_n)``,
``y'_n = conj c_n``, n != 0) and a 3x3 Hermitian ``B`` built from ``a_0``, ``Re(a_0 c_0)``,
``alpha c_0`` and ``alpha = (1 - e^{-j theta h}) z^-d`` (every entry bounded as theta -> 0:
the factor of H0 that vanishes at the nonzero aliases is taken out).  For ``mu < inf r_n``,
``Herm M - mu >= 0`` iff ``Phi = Gr + Gr B Gr >= 0`` with the 3x3 Gram matrix
``Gr = V^* Delta^-1 V`` (alias sums); the proof uses the congruent ``Phi~`` whose (0, 0) entry
is ``h00 - mu``, h00 = r_0 + Re(a_0 c_0) the single-sinusoid entry.  Verdicts:

* numeric margin: the sums truncated at ``|n| <= aliases`` with the leading ``1/w^2`` tail of
  ``sum |c_n|^2/r_n`` added in closed form (trigamma), theta on a grid refined near its
  lowest minima, mu by bisection (floating point);
* ``passive``: proved with ball arithmetic (python-flint arb/acb) on theta boxes that cover
  ``[0, w_s/2]`` (the other half is the mirror image): on each box every input of ``Phi~``
  is a Taylor model (acb_series of length TAYLOR_ORDER, Lagrange remainder from the series
  centred on the whole box), written to avoid cancellations that ball arithmetic on a box
  inflates (:func:`_controller_Tk`: the controller's sections and ``det(zI - Phi)`` in
  ``u = 1 - z^-1`` and ``v = z - 1``, ``kappa = K T_tau + T_theta`` from the controller's
  factors; :func:`_alias_series`: ``c_n = (kappa + delta_n)/(h j w_n)``); the alias sums
  are truncated at ``|n| <= PROOF_ALIASES`` with a proven tail enclosure (:func:`_tails`:
  per-alias bounds summed by Hurwitz zeta, the leading ``|kappa|^2`` term and the first two
  terms of ``delta_n``'s expansion exactly; derivation in docs/sampled-data.md, "Alias
  tails"), and ``Phi~ > 0`` is checked by Sylvester's criterion (from the entry enclosures,
  else from Taylor models of the minors); boxes that fail are split;
* ``not passive``: at the numeric worst theta, a direction ``Delta^-1 V x`` has a provably
  negative quadratic form (truncated sums plus the proven tails), or the loop is provably
  unstable;
* ``unknown`` otherwise (including the spring port at ``required_margin >= 0``: ``r_n -> 0``).

Internal stability: the sampled loop (plant discretised with a ZOH enclosed by arb's matrix
exponential, the runtime state space, the delay line) with the load fixed and with the load
free (zero environment impedance), decided by the discrete Lyapunov inertia theorem: P
from a float Lyapunov solve, ``P - W^T P W`` and P (or a negative direction of P) checked in
ball arithmetic.  The runtime state space is probed in floating point
(:meth:`synth.deploy.runtime.Controller.state_space`); each entry x is enclosed in a ball of radius
``CONTROLLER_REL_RADIUS |x|`` (an assumed bound on the probe's rounding, not a proof of it;
structural zeros stay exact).  The loop matrix is balanced by an exact power-of-two
similarity first.

References
----------
M. Fardad and B. Bamieh, "A necessary and sufficient frequency domain criterion for the
passivity of SISO sampled-data systems", IEEE TAC 54(3), 2009.
J. E. Colgate and G. Schenkel, "Passivity of a class of sampled-data systems: application to
haptic interfaces", J. Robotic Systems 14(1), 1997.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
import functools
import math

import numpy as np
from flint import acb, acb_series, arb

from ..display import fmt
from ..model.core import Design
from ..units import units_of

PORTS = ("spring", "load")
VERDICTS = ("passive", "not passive", "unknown")
NUMERIC_ALIASES = 16           # |n| <= 16 in the numeric sums (plus the closed-form 1/w^2 tail)
THETA_POINTS = 200             # theta grid of the numeric margin, on (0, w_s/2]
BISECTION_ITERATIONS = 26      # on mu, per theta
PROOF_ALIASES = 4              # |n| <= 4 in the ball-arithmetic sums (plus the proven tail)
DISPROOF_ALIASES = 400         # |n| <= 400 (plus the proven tail) for a "not passive" proof
PROOF_BOXES = 64               # initial theta boxes on [0, w_s/2]
PROOF_MAX_BOXES = 6000         # give up ("unknown") beyond this many boxes
PROOF_PREC = 106               # bits
TAYLOR_ORDER = 7               # series length of the Taylor models on the theta boxes
CONTROLLER_REL_RADIUS = 1e-13  # ball radius of a float-probed controller entry, relative


@dataclass(frozen=True)
class SampledCertificate:
    """Exact sampled-data passivity certificate of one port (see the module docstring).

    ``margin`` [N s/m] is the numeric value of ``min_theta inf spec(Herm M(theta) + shift)``;
    ``verdict`` is ``"passive"`` only when ``Herm M(theta) + shift - required_margin > 0`` was
    proved with ball arithmetic on every theta box and both loops were proved stable.
    """

    port: str
    verdict: str                    # rigorous: "passive" only when proved
    numeric_verdict: str            # "passive"/"not passive" from the numeric margin and the
                                    # numeric stability (floating point, not a proof)
    margin: float                   # numeric [N s/m]
    worst_omega: float              # [rad/s], in [0, pi f_s]
    required_margin: float
    stable_load_fixed: bool | None  # None: undecided
    stable_load_free: bool | None
    max_pole_modulus_fixed: float   # numeric
    max_pole_modulus_free: float
    sample_rate_hz: float
    delay_samples: int
    method: str
    tolerances: dict = field(default_factory=dict)
    delay_fraction: float = 0.0     # extra delay tau = delay_fraction / sample_rate_hz
    proof_boxes: int = 0            # theta boxes in the proof (0: no proof attempted)
    reason: str = ""
    kind: str = field(default="linear", compare=False)   # units of the reprs, not in to_dict

    @property
    def passive(self) -> bool:
        return self.verdict == "passive"

    def __repr__(self) -> str:
        why = self.reason.split(": ", 1)[0].split("; ", 1)[0]
        how = (f"proved, {self.proof_boxes} boxes" if self.passive else
               (why if len(why) <= 60 else why[:57] + "...") or
               f"numeric: {self.numeric_verdict}")
        return (f"SampledCertificate({self.port} port at {self.sample_rate_hz:g} Hz, "
                f"{self.delay_samples + self.delay_fraction:g} sample(s) delay: {self.verdict} "
                f"({how}); margin {fmt(self.margin)} {units_of(self.kind).damping} at "
                f"w = {fmt(self.worst_omega)} rad/s)")

    def to_dict(self) -> dict:
        d = asdict(self)
        d.pop("kind")
        return d


# --- arithmetic back ends -----------------------------------------------------------------
class _NumpyOps:
    exp = staticmethod(np.exp)
    conj = staticmethod(np.conj)
    real = staticmethod(np.real)
    imag = staticmethod(np.imag)
    j = 1j

    @staticmethod
    def sinc(x):  # sin(x)/x
        return np.sinc(np.asarray(x) / math.pi)


class _ArbOps:
    j = None

    def __init__(self):
        self.j = acb(0, 1)
        self._acb = acb

    def exp(self, x):
        return x.exp()

    @staticmethod
    def conj(x):
        return x.conjugate()

    @staticmethod
    def real(x):
        return x.real

    @staticmethod
    def imag(x):
        return x.imag

    @staticmethod
    def sinc(x):
        return x.sinc()


class _SeriesOps(_ArbOps):
    """Truncated Taylor series in t (phi = x0 + t, t real) over acb: python-flint acb_series.
    t is real, so the conjugate, real and imaginary parts act coefficient by coefficient."""

    def exp(self, x):
        return x.exp()

    @staticmethod
    def conj(x):
        if isinstance(x, acb_series):
            return acb_series([c.conjugate() for c in x.coeffs()] or [0], prec=x.prec)
        return acb(x).conjugate()

    @staticmethod
    def real(x):
        if isinstance(x, acb_series):
            return acb_series([acb(c.real) for c in x.coeffs()] or [0], prec=x.prec)
        return acb(acb(x).real)

    @staticmethod
    def imag(x):
        if isinstance(x, acb_series):
            return acb_series([acb(c.imag) for c in x.coeffs()] or [0], prec=x.prec)
        return acb(acb(x).imag)

    @staticmethod
    def shifted(x, order: int):
        """The series of ``(x - x(0))/t`` to length ``order`` (coefficients 1.. of x)."""
        cs = x.coeffs()[1:]
        return acb_series((cs + [acb(0)] * order)[:order], prec=order)

    @staticmethod
    def sinc(x):
        """sinc(s) = Si(s)'/s' (no division by s; s must be linear in t, as phi/2 and phi)."""
        e = acb_series(x.coeffs(), prec=x.prec + 1)
        return e.si().derivative() / e.derivative()


# --- the loop at one phase phi = theta h ------------------------------------------------
class _Loop:
    """Everything of one design at one rate that does not depend on theta (floats)."""

    def __init__(self, design: Design, sample_rate_hz: float, delay_samples: int, port: str,
                 delay_fraction: float = 0.0):
        from .discrete import discretize, zoh_plant

        p = design.plant
        self.design = design
        self.h = 1.0 / float(sample_rate_hz)
        self.fs = float(sample_rate_hz)
        self.d = int(delay_samples)
        # fractional extra delay tau = rho h, 0 <= rho < 1 (docs/sampled-data.md,
        # "Fractional delay"): the held command switches at k h + tau
        self.rho = _check_fraction(delay_fraction)
        self.rho_v = self.rho          # rho in the back end's numbers (an exact arb in as_arb)
        self.shift = float(p.B_l) if port == "load" else 0.0
        self.blocks = discretize(design, sample_rate_hz)
        self.arch = self.blocks.architecture
        sec = self.blocks.sections
        # plain floats throughout (a numpy scalar times a flint series would become an array)
        self.sos = {k: (None if v is None else
                        tuple(float(c) for c in (v.b0, v.b1, v.b2, v.a1, v.a2)))
                    for k, v in sec.items()}
        self.K_imp, self.B_imp = float(self.blocks.K_imp), float(self.blocks.B_imp)
        if self.rho == 0.0:
            Phi, Gam = zoh_plant(p, sample_rate_hz)
            Gam1 = None
        else:
            Phi, Gam, Gam1 = _modified_zoh_float(p, self.h, self.rho)
        self.Phi = tuple(tuple(float(x) for x in row) for row in Phi)
        self.Gam = tuple(float(x) for x in Gam)
        self.Gam1 = None if Gam1 is None else tuple(float(x) for x in Gam1)
        self.J_m, self.B_m, self.K, self.N = (float(v) for v in (p.J_m, p.B_m, p.K, p.N))
        self._constants()
        self.twopi = 2 * math.pi

    def as_arb(self) -> "_Loop":
        """A copy whose plant numbers, period and ZOH matrices are arb balls (the plant
        floats and 1/f_s exactly, Phi and Gamma from arb's matrix exponential)."""
        import copy

        from flint import arb_mat

        c = copy.copy(self)
        c.J_m, c.B_m, c.K, c.N = (arb(v) for v in (self.J_m, self.B_m, self.K, self.N))
        c._constants()
        c.h = 1 / arb(self.fs)
        c.shift = arb(self.shift)
        c.twopi = 2 * arb.pi()
        A = arb_mat([[-c.B_m / c.J_m, -c.N / c.J_m, 1 / c.J_m], [c.K * c.N, 0, 0], [0, 0, 0]])
        if self.rho == 0.0:
            E = (A * c.h).exp()
            c.Phi = ((E[0, 0], E[0, 1]), (E[1, 0], E[1, 1]))
            c.Gam = (E[0, 2], E[1, 2])
        else:
            # modified z-transform: E0 over h - tau, E1 over tau (rho exact, tau = rho h)
            rho = c.rho_v = arb(self.rho)
            E0, E1 = (A * ((1 - rho) * c.h)).exp(), (A * (rho * c.h)).exp()
            c.Phi = tuple(tuple(sum((E0[i, m] * E1[m, k] for m in range(2)), arb(0))
                                for k in range(2)) for i in range(2))
            c.Gam = (E0[0, 2], E0[1, 2])
            c.Gam1 = tuple(sum((E0[i, m] * E1[m, 2] for m in range(2)), arb(0))
                           for i in range(2))
        return c

    def _constants(self):
        """The plant's products used at every frequency, once (same float operations as
        written out in :meth:`plant` and :meth:`r`, so the numbers do not change)."""
        self.kn = self.K * self.N
        self.kn2 = self.K * self.N**2
        self.n2 = self.N**2
        self.bm2 = self.B_m**2
        self.r_num = self.kn2 * self.kn2 * self.B_m

    # plant at real frequency w (any back end)
    def plant(self, w, ops):
        s = w * ops.j
        den = self.J_m * s * s + self.B_m * s + self.kn2
        kn = self.kn
        if isinstance(ops, _NumpyOps):
            return self.K * (self.J_m * s + self.B_m) / den, -kn / den, kn / den
        inv = 1 / den                 # balls and series: one inversion, not three divisions
        return self.K * (self.J_m * s + self.B_m) * inv, -kn * inv, kn * inv

    def r(self, w):
        """Re P11(jw) + shift, in real arithmetic (floats, numpy or arb)."""
        x = w * w
        dd = (self.kn2 - self.J_m * x) ** 2 + self.bm2 * x
        return self.r_num / (self.n2 * dd) + self.shift

    def controller_T(self, phi, ops):
        """T = K/(1 - z^-d K G) at z = e^{j phi}, channels (tau_s, omega_m, theta_l, omega_l).

        Written without the DOB's 1/(1 - Q), which is singular at z = 1:
        ``K = k~ Qd/(Qd - Qn)`` so ``T = k~ Qd / ((Qd - Qn) - z^-d Qd (k~ . G))``.  With a
        fractional delay G is the modified z-transform ``C (zI - Phi)^-1 (Gam0 + Gam1 z^-1)``.
        The fifth output is the hold phase ``z^-d e^{-j theta tau} = e^{-j phi (d + rho)}``
        (the factor of a_n common to every alias).
        """
        zi = ops.exp(phi * (-ops.j))
        z = 1 / zi

        def sos(name):
            b0, b1, b2, a1, a2 = self.sos[name]
            return (b0 + zi * (b1 + zi * b2)) / (1 + zi * (a1 + zi * a2))

        C, Cff = sos("C"), sos("C_ff")
        if self.arch == "none":
            nq, dq = 1, 1
            kt, km = -C, 0
        else:
            b0, b1, b2, a1, a2 = self.sos["Q"]
            Qn, Qd = b0 + zi * (b1 + zi * b2), 1 + zi * (a1 + zi * a2)
            nq, dq = Qd, Qd - Qn
            F = sos("F")
            kt, km = (-C, -F) if self.arch == "dobm" else (-(C + F), 0)
        kr = C + Cff
        (a, b), (c, d) = self.Phi
        g0, g1 = self.Gam
        if self.rho != 0.0:
            g0, g1 = g0 + zi * self.Gam1[0], g1 + zi * self.Gam1[1]
        det = (z - a) * (z - d) - b * c
        Gm = ((z - d) * g0 + b * g1) / det
        Gt = (c * g0 + (z - a) * g1) / det
        zd = 1
        for _ in range(self.d):
            zd = zd * zi
        tden = dq - zd * nq * (kt * Gt + km * Gm)
        f = nq / tden
        if self.rho != 0.0:
            zd = zd * ops.exp(phi * (-ops.j * self.rho_v))
        return kt * f, km * f, self.K_imp * kr * f, self.B_imp * kr * f, zd

    def n0_terms(self, phi, ops, T=None, imx_over_phi=None):
        """(a0, alpha, alpha c0, Re(a0 c0), r0) at phi (phi = theta h)."""
        h = self.h
        th = phi / h
        Tt, Tm, Tth, _, zd = self.controller_T(phi, ops) if T is None else T
        P11, Pwm, P12 = self.plant(th, ops)
        half = ops.exp(-ops.j * phi / 2) * ops.sinc(phi / 2)        # H0(j theta)/h
        alpha = (1 - ops.exp(-ops.j * phi)) * zd
        Y = Tt * P11 + Tm * Pwm
        a0 = h * P12 * zd * half
        ac0 = zd * half * (ops.j * th * Y + Tth)
        X = P12 * zd * Tth
        if imx_over_phi is None:
            imx_over_phi = ops.imag(X) / phi
        s2 = ops.sinc(phi / 2)
        re_a0c0 = (ops.real(a0 * Y / h)
                   + h * (-ops.real(X) * s2 * s2 / 2 + imx_over_phi * ops.sinc(phi)))
        return a0, alpha, ac0, re_a0c0, self.r(th)

    def alias_terms(self, phi, n, ops, T=None):
        """(|A_n|^2, |c_n|^2, conj(A_n c_n), r_n) at the aliases n != 0 (any back end)."""
        h = self.h
        w = (phi + self.twopi * n) / h
        Tt, Tm, Tth, _, _ = self.controller_T(phi, ops) if T is None else T
        P11, Pwm, P12 = self.plant(w, ops)
        jw = ops.j * w
        A = P12 / jw
        if self.rho != 0.0:        # the alias's own part of e^{-j w_n tau}: e^{-j 2 pi n rho}
            A = A * ops.exp((-ops.j) * (self.twopi * (n * self.rho_v)))
        c = (Tt * P11 + Tm * Pwm + Tth / jw) / h
        Ac = A * c
        return (ops.real(A * ops.conj(A)), ops.real(c * ops.conj(c)), ops.conj(Ac), self.r(w))


def _check_fraction(rho) -> float:
    rho = float(rho)
    if not 0.0 <= rho < 1.0:
        raise ValueError(f"delay_fraction must be in [0, 1) (a fraction of a sample), got {rho!r}")
    return rho


def _modified_zoh_float(p, h: float, rho: float):
    """(Phi, Gam0, Gam1) of the plant (w_m, tau_s) with the hold delayed by tau = rho h:
    ``x_{k+1} = Phi x_k + Gam0 u_k + Gam1 u_{k-1}`` (modified z-transform, floats)."""
    from .discrete import zoh_plant_span

    (P0, G0), (P1, G1) = zoh_plant_span(p, (1 - rho) * h), zoh_plant_span(p, rho * h)
    return P0 @ P1, G0, P0 @ G1


def _phi_matrix(g0, g11, g22, g12, a0, alpha, ac0, re_a0c0):
    """Phi = Gr + Gr B Gr (3x3 Hermitian) as nested lists, any back end."""
    half = 0.5
    B = [[re_a0c0, _cj(ac0) * half, a0 * half],
         [ac0 * half, 0 * a0, alpha * half],
         [_cj(a0) * half, _cj(alpha) * half, 0 * a0]]
    G = [[g0, 0 * a0, 0 * a0], [0 * a0, g11, g12], [0 * a0, _cj(g12), g22]]
    GB = [[sum(G[i][k] * B[k][l] for k in range(3)) for l in range(3)] for i in range(3)]
    return [[G[i][l] + sum(GB[i][k] * G[k][l] for k in range(3)) for l in range(3)]
            for i in range(3)]


def _phi_tilde(h00_mu, g11, g22, g12, a0, alpha, ac0):
    """``diag(1/g0, 1, 1) Phi diag(1/g0, 1, 1)`` (same definiteness as Phi = Gr + Gr B Gr):
    the (0, 0) entry is ``g0^-2 Phi_00 = h00 - mu`` with h00 = r0 + Re(a0 c0) the single-
    sinusoid entry, so r0 and Re(a0 c0), which nearly cancel at low frequency, never appear
    apart.  Nested lists, any back end."""
    half = 0.5
    G = [[g11, g12], [_cj(g12), g22]]
    b = [_cj(ac0) * half, a0 * half]                  # B_{0,1:}
    Bp = [[0 * a0, alpha * half], [_cj(alpha) * half, 0 * a0]]
    bG = [sum(b[k] * G[k][j] for k in range(2)) for j in range(2)]
    GB = [[sum(G[i][k] * Bp[k][l] for k in range(2)) for l in range(2)] for i in range(2)]
    low = [[G[i][j] + sum(GB[i][k] * G[k][j] for k in range(2)) for j in range(2)]
           for i in range(2)]
    return [[h00_mu, bG[0], bG[1]],
            [_cj(bG[0]), low[0][0], low[0][1]],
            [_cj(bG[1]), low[1][0], low[1][1]]]


def _cj(x):
    if isinstance(x, (np.ndarray, complex, float, int, np.generic)):
        return np.conj(x)
    if hasattr(x, "conjugate"):
        return x.conjugate()
    return _SeriesOps.conj(x)


def _minors(P):
    """Leading principal minors of a 3x3 Hermitian (real parts), any back end."""
    m1 = P[0][0]
    m2 = P[0][0] * P[1][1] - P[0][1] * P[1][0]
    m3 = (P[0][0] * (P[1][1] * P[2][2] - P[1][2] * P[2][1])
          - P[0][1] * (P[1][0] * P[2][2] - P[1][2] * P[2][0])
          + P[0][2] * (P[1][0] * P[2][1] - P[1][1] * P[2][0]))
    return m1, m2, m3


# --- numeric margin ------------------------------------------------------------------------
class _NumericLifted:
    """Vectorised float evaluation on a theta grid: precomputes every mu-independent term."""

    def __init__(self, loop: _Loop, phi: np.ndarray, aliases: int = NUMERIC_ALIASES):
        from scipy.special import polygamma

        ops = _NumpyOps
        self.loop = loop
        phi = np.asarray(phi, dtype=float)
        self.phi = phi
        T = loop.controller_T(phi, ops)
        self.T = T
        n = np.concatenate([np.arange(-aliases, 0), np.arange(1, aliases + 1)])
        P = phi[:, None]
        Tb = tuple(t[:, None] if isinstance(t, np.ndarray) else t for t in T)
        self.aa, self.cc, self.ac, self.rn = loop.alias_terms(P, n[None, :], ops, T=Tb)
        a0, alpha, ac0, re_a0c0, r0 = loop.n0_terms(phi, ops, T=T)
        self.a0, self.alpha, self.ac0, self.re_a0c0, self.r0 = a0, alpha, ac0, re_a0c0, r0
        # leading tail of sum |c_n|^2 / r_n: c_n ~ kappa / (h j w_n), r_n -> shift
        kappa = (loop.K * T[0] + T[2]) / loop.h
        t = phi / (2 * math.pi)
        ws = 2 * math.pi / loop.h
        tail = (polygamma(1, aliases + 1 + t) + polygamma(1, aliases + 1 - t)) / ws**2
        self.cc_tail = np.abs(kappa) ** 2 * tail

    def single_sinusoid(self) -> np.ndarray:
        """The (0, 0) entry of Herm M + shift: the single-sinusoid Re Z_s + shift."""
        return self.r0 + self.re_a0c0

    def _B(self):
        if getattr(self, "_Bm", None) is None:
            m = len(self.phi)
            B = np.zeros((m, 3, 3), dtype=complex)
            B[:, 0, 0] = self.re_a0c0
            B[:, 0, 1], B[:, 1, 0] = np.conj(self.ac0) / 2, self.ac0 / 2
            B[:, 0, 2], B[:, 2, 0] = self.a0 / 2, np.conj(self.a0) / 2
            B[:, 1, 2], B[:, 2, 1] = self.alpha / 2, np.conj(self.alpha) / 2
            self._Bm = B
        return self._Bm

    def positive(self, mu) -> np.ndarray:
        """Phi_mu > 0 (Sylvester), i.e. Herm M + shift - mu > 0, per theta (mu array or scalar)."""
        mu = np.broadcast_to(np.asarray(mu, dtype=float), self.phi.shape)
        rho = self.rn - mu[:, None]
        shift = self.loop.shift
        ok = (shift - mu > 0) & (self.r0 - mu > 0)   # r_n > shift for every n (Re P11 > 0)
        rho = np.where(rho > 0, rho, np.inf)
        G = np.zeros((len(self.phi), 3, 3), dtype=complex)
        G[:, 0, 0] = 1.0 / np.where(self.r0 - mu > 0, self.r0 - mu, np.inf)
        G[:, 1, 1] = np.sum(self.aa / rho, axis=1)
        G[:, 2, 2] = (np.sum(self.cc / rho, axis=1)
                      + self.cc_tail / np.where(shift - mu > 0, shift - mu, np.inf))
        G[:, 1, 2] = np.sum(self.ac / rho, axis=1)
        G[:, 2, 1] = np.conj(G[:, 1, 2])
        P = G + G @ self._B() @ G
        m1 = P[:, 0, 0].real
        m2 = (P[:, 0, 0] * P[:, 1, 1] - P[:, 0, 1] * P[:, 1, 0]).real
        m3 = np.linalg.det(P).real
        return ok & (m1 > 0) & (m2 > 0) & (m3 > 0)

    def margins(self, iters: int = BISECTION_ITERATIONS) -> np.ndarray:
        """inf spec(Herm M(theta) + shift) per theta, by bisection on mu (floats)."""
        top_v = np.minimum(self.single_sinusoid(), self.loop.shift)
        scale = max(1.0, float(np.max(np.abs(top_v))))
        hi = top_v - 1e-12 * scale
        top = self.positive(hi)
        lo = hi - scale
        for _ in range(60):
            bad = ~self.positive(lo)
            if not bad.any():
                break
            lo = np.where(bad, hi - 4 * (hi - lo), lo)
        for _ in range(iters):
            mid = 0.5 * (lo + hi)
            ok = self.positive(mid)
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        return np.where(top, top_v, lo)


# theta h below the main grid, down to 1e-12: the margin near theta -> 0 is the DC damping
# of the loop, which can be the minimum (a slow DOB on a heavy load: -87.5 N s/m at
# theta h = 1e-12 while the main grid, from 1e-5, saw +0.034; benchmarks/bench_soundness.py
# --sampled found it, tests/test_soundness_bench.py keeps it)
LOW_PHI = np.geomspace(1e-12, 1e-5, 8, endpoint=False)


def _phi_grid(points: int) -> np.ndarray:
    """phi = theta h on (0, pi]: ``LOW_PHI``, then geometric from 1e-5, linear above."""
    lin = np.linspace(0.0, math.pi, points // 2 + 1)[1:]
    geo = np.geomspace(1e-5, lin[0], points - len(lin), endpoint=False)
    return np.concatenate([LOW_PHI, geo, lin])


def numeric_margin(design: Design, sample_rate_hz: float, delay_samples: int, port: str = "load",
                   *, aliases: int = NUMERIC_ALIASES, points: int = THETA_POINTS,
                   refine: int = 4, zoom: int = 3, delay_fraction: float = 0.0):
    """Numeric ``min_theta inf spec(Herm M(theta) + shift)`` (floats, see the module docstring).

    Parameters
    ----------
    design : Design
    sample_rate_hz : float
        f_s [Hz].
    delay_samples : int
        Whole samples of delay before the ZOH.
    port : {"load", "spring"}
    aliases : int
        Alias sums over ``1 <= |n| <= aliases`` plus the closed-form leading tail.
    points : int
        theta grid on (0, w_s/2] (geometric near 0, linear above).
    refine, zoom : int
        Around the ``refine`` lowest local minima of the grid the search zooms ``zoom``
        times on 32-point sub-grids.
    delay_fraction : float
        Extra delay tau = delay_fraction / f_s on top of the whole samples, in [0, 1).

    Returns
    -------
    (margin, worst_omega) : tuple of float
        [N s/m] and [rad/s].
    """
    loop = _Loop(design, sample_rate_hz, delay_samples, port, delay_fraction)
    return _loop_margin(loop, aliases, points, refine, zoom)


def _loop_margin(loop: _Loop, aliases: int = NUMERIC_ALIASES, points: int = THETA_POINTS,
                 refine: int = 4, zoom: int = 3):
    """:func:`numeric_margin` of a loop already built."""
    phi = _phi_grid(points)
    m = _NumericLifted(loop, phi, aliases).margins()
    k = len(phi)
    local = [i for i in range(k)
             if (i == 0 or m[i] <= m[i - 1]) and (i == k - 1 or m[i] <= m[i + 1])]
    local = sorted(local, key=lambda i: m[i])[:refine]
    brackets = [(phi[max(i - 1, 0)], phi[min(i + 1, k - 1)]) for i in local]
    best_i = int(np.argmin(m))
    best, best_phi = float(m[best_i]), float(phi[best_i])
    for _ in range(zoom):
        sub = np.concatenate([np.linspace(lo, hi, 32) for lo, hi in brackets])
        ms = _NumericLifted(loop, sub, aliases).margins()
        nb = []
        for j in range(len(brackets)):
            seg, mseg = sub[32 * j:32 * j + 32], ms[32 * j:32 * j + 32]
            i = int(np.argmin(mseg))
            if mseg[i] < best:
                best, best_phi = float(mseg[i]), float(seg[i])
            nb.append((seg[max(i - 1, 0)], seg[min(i + 1, 31)]))
        brackets = nb
    return best, best_phi / loop.h


# --- brute force (independent cross-check) --------------------------------------------------
def truncated_operator(design: Design, sample_rate_hz: float, delay_samples: int, omega: float,
                       aliases: int, port: str = "load", delay_fraction: float = 0.0) -> np.ndarray:
    """The (2N+1)x(2N+1) section of the lifted operator M(theta) + shift at theta = omega.

    Built entry by entry from its definition (no rank structure used):
    ``M_mn = delta_mn (P11(j w_m) + shift) + P12(j w_m) H0(j w_m) z^-d T(z) P21(j w_n) / h``,
    ``T`` from :func:`synth.deploy.discrete.discrete_controller_response` and the ZOH plant.
    With ``delay_fraction`` rho the hold is delayed by tau = rho h more: ``H0(jw)`` becomes
    ``H0(jw) e^{-j w tau}`` and the sampled plant is the z-transform of the sampled response
    to one delayed held pulse (its first two samples by matrix exponentials, then the free
    decay summed as a geometric series), built apart from the certificate's
    ``Gam0 + Gam1 z^-1`` form.

    Parameters
    ----------
    design : Design
    sample_rate_hz : float
        f_s [Hz].
    delay_samples : int
    omega : float
        theta [rad/s].
    aliases : int
        N: rows and columns n = -N..N (alias frequencies ``omega + n w_s``).
    port : {"load", "spring"}
    delay_fraction : float
        Extra delay as a fraction of a sample, in [0, 1).

    Returns
    -------
    numpy.ndarray
        Complex (2N+1, 2N+1) [N s/m]; row/column N is the fundamental.
    """
    from .discrete import (discrete_controller_response, discretize, sampled_plant, zoh_plant,
                           zoh_plant_span)

    p = design.plant
    h = 1.0 / sample_rate_hz
    blocks = discretize(design, sample_rate_hz)
    ch = discrete_controller_response(blocks, np.array([omega]))
    Kz = np.array([complex(ch[k][0]) for k in ("tau_s", "omega_m", "theta_l", "omega_l")])
    z = np.exp(1j * omega * h)
    rho = _check_fraction(delay_fraction)
    if rho == 0.0:
        G = np.array([*sampled_plant(*zoh_plant(p, sample_rate_hz), z), 0.0, 0.0])
    else:
        # samples y_k (k >= 1) of the plant's response to one held pulse on [tau, h + tau):
        # x(h) = int_tau^h e^{A (h - s)} B ds; x(2h) = e^{A h} x(h) + e^{A (h - tau)} int_0^tau
        # e^{A s} B ds (the pulse's last tau), then free decay
        Ph = zoh_plant_span(p, h)[0]
        E_rest, x = zoh_plant_span(p, h - rho * h)
        x2 = Ph @ x + E_rest @ zoh_plant_span(p, rho * h)[1]
        # sum_k y_k z^-k = x z^-1 + sum_{k>=2} Ph^(k-2) x2 z^-k (geometric, summed exactly)
        gv = x / z + np.linalg.solve(np.eye(2) - Ph / z, x2) / z**2
        G = np.array([gv[1], gv[0], 0.0, 0.0])
    zd = z ** (-delay_samples)
    T = Kz / (1.0 - zd * (Kz @ G))
    n = np.arange(-aliases, aliases + 1)
    w = omega + n * 2 * math.pi / h
    s = 1j * w
    den = p.J_m * s**2 + p.B_m * s + p.K * p.N**2
    P11 = p.K * (p.J_m * s + p.B_m) / den
    P12 = p.K * p.N / den
    P21 = np.vstack([P11, -p.K * p.N / den, 1.0 / s, np.ones_like(s)])
    H0 = (1 - np.exp(-s * h)) / s * np.exp(-s * rho * h)
    a_ = P12 * H0 * zd
    c_ = (T @ P21) / h
    shift = p.B_l if port == "load" else 0.0
    return np.diag(P11 + shift) + np.outer(a_, c_)


def brute_force_margin(design: Design, sample_rate_hz: float, delay_samples: int, aliases: int,
                       port: str = "load", points: int = 400, omega=None,
                       delay_fraction: float = 0.0) -> tuple:
    """min over theta of lambda_min(Herm of :func:`truncated_operator`).

    A principal section of the lifted operator, so it decreases to the exact margin as
    ``aliases`` grows (an independent cross-check).

    Parameters
    ----------
    design, sample_rate_hz, delay_samples, aliases, port
        As in :func:`truncated_operator`.
    points : int
        theta grid (ignored when ``omega`` is given).
    omega : float or array, optional
        The theta values [rad/s] to use instead of the grid.

    Returns
    -------
    (margin, worst_omega) : tuple of float
    """
    h = 1.0 / sample_rate_hz
    om = _phi_grid(points) / h if omega is None else np.atleast_1d(omega)
    best = (math.inf, math.nan)
    for w in om:
        M = truncated_operator(design, sample_rate_hz, delay_samples, float(w), aliases, port,
                               delay_fraction)
        lam = float(np.linalg.eigvalsh(0.5 * (M + M.conj().T))[0])
        if lam < best[0]:
            best = (lam, float(w))
    return best


# --- ball arithmetic -----------------------------------------------------------------------
def _arb_sums(al: _Loop, phi, mu, aliases: int, T):
    """Truncated alias sums (g11, g22, g12) over 1 <= |n| <= aliases in ball arithmetic,
    or None if some r_n - mu is not provably positive."""

    ops = _ArbOps()
    g11, g22, g12 = arb(0), arb(0), acb(0)
    for n in list(range(-aliases, 0)) + list(range(1, aliases + 1)):
        aa, cc, ac, rn = al.alias_terms(phi, n, ops, T=T)
        rho = rn.real - mu
        if not rho > 0:
            return None
        g11 += aa.real / rho
        g22 += cc.real / rho
        g12 += ac / rho
    return g11, g22, g12


def _primitives(al: _Loop, phi, ops, mu, aliases: int, imx=None, Tk=None):
    """The phi-dependent inputs of the 3x3 test at phi (series in t):
    [a0, alpha, alpha c0, Re(a0 c0), r0, g11, g22, g12, T_tau, T_wm, T_theta, h00, kappa]
    (g.. the sums over 1 <= |n| <= aliases, g11 and g22 up to an imaginary part that the
    caller drops; kappa = K T_tau + T_theta; ``Tk`` = :func:`_controller_Tk` at phi)."""
    T, kappa = _controller_Tk(al, phi, ops) if Tk is None else Tk
    a0, alpha, ac0, re_a0c0, r0 = al.n0_terms(phi, ops, T=T, imx_over_phi=imx)
    g11 = g22 = g12 = 0
    for n in list(range(-aliases, 0)) + list(range(1, aliases + 1)):
        aa, cc, ac, rn = _alias_series(al, phi, n, ops, T, kappa)
        inv = 1 / (rn - mu)
        g11 = g11 + aa * inv
        g22 = g22 + cc * inv
        g12 = g12 + ac * inv
    re_a0c0, r0 = ops.real(re_a0c0), ops.real(r0)
    return [a0, alpha, ac0, re_a0c0, r0, g11, g22, g12] + list(T[:3]) + [r0 + re_a0c0, kappa]


def _in_u(c, u):
    """``c0 + c1 zi + c2 zi^2`` at ``zi = 1 - u``, re-expanded in u with the coefficients
    summed exactly in arb (a section's double zero at z = 1 becomes ``~u^2``, not a
    difference of O(1) terms)."""
    c0, c1, c2 = (arb(x) for x in c)
    return (c0 + c1 + c2) - u * ((c1 + 2 * c2) - u * c2)


def _controller_Tk(al: _Loop, phi, ops):
    """(T, kappa): :meth:`_Loop.controller_T` (same five outputs) and the leading alias gain
    ``kappa = K T_tau + T_theta`` (``h j w c_n -> kappa``), written for ball arithmetic.

    Every section and the plant's ``det(zI - Phi)`` are evaluated in ``u = 1 - z^-1 =
    2j sin(phi/2) e^{-j phi/2}`` and ``v = z - 1 = 2j sin(phi/2) e^{j phi/2}`` (the filters'
    zeros and the discrete plant's poles lie near z = 1, where the expanded polynomials in
    z^-1 cancel), ``1 - Q`` as ``(Q_d - Q_n)`` with its coefficients subtracted exactly, and
    kappa as ``f ((K_imp - K) k_r + K (k_r + k_tau))`` with ``k_r + k_tau = C_ff`` (or
    ``C_ff - F``, dobt), not as the near-cancelling ``K T_tau + T_theta``."""
    half = phi * 0.5
    s2 = half.sin() * 2 * ops.j
    zi = ops.exp(phi * (-ops.j))
    u, v = s2 * ops.exp(half * (-ops.j)), s2 * ops.exp(half * ops.j)

    def sec(name, minus=None):
        b0, b1, b2, a1, a2 = al.sos[name]
        n = _in_u((b0, b1, b2) if minus is None else
                  [arb(x) - arb(y) for x, y in zip((b0, b1, b2), al.sos[minus][:3])], u)
        return n / _in_u((1, a1, a2), u)

    C, Cff = sec("C"), sec("C_ff")
    rest, nq, dq, km = Cff, 1, 1, 0
    kt = -C
    if al.arch != "none":
        b0, b1, b2, a1, a2 = al.sos["Q"]
        nq = _in_u((1, a1, a2), u)
        dq = _in_u((1 - arb(b0), arb(a1) - arb(b1), arb(a2) - arb(b2)), u)
        F = sec("F")
        if al.arch == "dobm":
            km = -F
        else:
            kt = -(C + F)
            same = al.sos["C_ff"][3:] == al.sos["F"][3:]
            rest = sec("C_ff", minus="F") if same else Cff - F
    kr = C + Cff
    (a, b), (c, d) = al.Phi
    g0, g1 = al.Gam
    if al.rho != 0.0:
        g0, g1 = (g0 + al.Gam1[0]) - u * al.Gam1[0], (g1 + al.Gam1[1]) - u * al.Gam1[1]
    za, zdd = v + (1 - a), v + (1 - d)
    det = za * zdd - b * c
    Gm, Gt = (zdd * g0 + b * g1) / det, (c * g0 + za * g1) / det
    zd = 1
    for _ in range(al.d):
        zd = zd * zi
    f = nq / (dq - zd * nq * (kt * Gt + km * Gm))
    kappa = f * ((al.K_imp - al.K) * kr + al.K * rest)
    if al.rho != 0.0:
        zd = zd * ops.exp(phi * (-ops.j * al.rho_v))
    return (kt * f, km * f, al.K_imp * kr * f, al.B_imp * kr * f, zd), kappa


def _alias_series(al: _Loop, phi, n: int, ops, T, kappa):
    """(|A_n|^2, |c_n|^2, conj(A_n c_n), r_n) at alias n != 0 for the proof (series in t):
    the quantities of :meth:`_Loop.alias_terms`, written without its cancellations:
    ``|A_n|^2 = (KN)^2/(w^2 dd)`` with ``dd = |den|^2`` real, ``r_n = K^2 N^4 B_m/(N^2 dd) +
    shift`` and ``c_n = (kappa + delta_n)/(h s)``, ``delta_n = -KN (T_tau KN + T_wm s)/den``
    (``s P11 = K - (KN)^2/den``, ``s P_wm = -KN s/den``; |c_n|^2 keeps an imaginary part
    in its balls, which the caller drops)."""
    w = (phi + al.twopi * n) / al.h
    s = ops.j * w
    x = w * w
    dd = (al.kn2 - al.J_m * x) ** 2 + al.bm2 * x
    inv = 1 / (al.J_m * s * s + al.B_m * s + al.kn2)
    A = al.kn * inv / s
    if al.rho != 0.0:        # the alias's own part of e^{-j w_n tau}: e^{-j 2 pi n rho}
        A = A * ops.exp((-ops.j) * (al.twopi * (n * al.rho_v)))
    c = (kappa - al.kn * (T[0] * al.kn + T[1] * s) * inv) / (s * al.h)
    return (al.kn * al.kn / (x * dd), c * ops.conj(c), ops.conj(A * c),
            al.r_num / (al.n2 * dd) + al.shift)


def _series_terms(al: _Loop, x0: float, box, order: int, mu, aliases: int, near0: bool,
                  ops=None):
    """The inputs of the 3x3 test as Taylor series in t (phi = x0 + t), once at the point x0
    and once with the whole box as centre (for the Lagrange remainder).  x0 > 0.

    ``near0``: the box series of g = Im X/phi is taken from the series of X over [0, hi]:
    g^(i)(xi)/i! = (i+1) int_0^1 s^i Im X_(i+1)(s xi) ds lies in the hull of the (i+1)-th
    coefficient of Im X over [0, xi] (X(0) is real), so no division by a box near 0.
    ``ops``: the series back end (:class:`_SeriesOps`, or one whose numbers carry more, as
    the parameter jets of :mod:`synth.deploy.robust_sampled`)."""
    ops = _SeriesOps() if ops is None else ops
    outs = []
    for centre in (acb(x0), acb(box)):
        ph = acb_series([centre, 1], prec=order)
        Tk = _controller_Tk(al, ph, ops)
        T = Tk[0]
        if near0 and centre is not None and outs:
            hi = math.nextafter(float(box.upper()), math.inf)    # [0, hi] covers the box
            c0 = acb(arb(0.5 * hi, 0.5 * hi))
            ph1 = acb_series([c0, 1], prec=order + 1)
            T1 = _controller_Tk(al, ph1, ops)[0]
            X1 = ops.imag(al.plant(ph1 / al.h, ops)[2] * T1[4] * T1[2])
            imx = ops.shifted(X1, order)
        else:
            X = al.plant(ph / al.h, ops)[2] * T[4] * T[2]
            imx = ops.imag(X) / ph
        outs.append(_primitives(al, ph, ops, mu, aliases, imx=imx, Tk=Tk))
    return outs


def _taylor_enclose(s_point, s_box, t):
    """sum_{i<n-1} c_i(x0) t^i + c_{n-1}(box) t^{n-1} for series of length n (acb)."""

    cp, cb = s_point.coeffs(), s_box.coeffs()
    n = max(s_point.prec, 1)
    cp = cp + [acb(0)] * (n - len(cp))
    cb = cb + [acb(0)] * (n - len(cb))
    out = acb(0)
    for i in range(n - 1, -1, -1):       # Horner in the ball t
        out = out * t + (cb[i] if i == n - 1 else cp[i])
    return out


def _box_check_taylor(al: _Loop, lo: float, hi: float, mu: float, aliases: int,
                      order: int = 4, terms=None) -> bool:
    """True if Herm M(theta) + shift - mu > 0 is proved on phi in [lo, hi] (lo >= 0) with
    Taylor models of order ``order`` of every input of the 3x3 test: each input q is enclosed
    by ``sum_{i<k-1} q_i(x0) t^i + q_{k-1}(box) t^{k-1}`` (Lagrange remainder: the last series
    coefficient with the whole box as centre), t in [lo - x0, hi - x0]; the tails added as
    balls.  The minors of ``Phi~`` are then enclosed from the entry enclosures, and if that
    fails, as Taylor models themselves (series arithmetic through ``Phi~``, which removes
    the dependency between entries).  Near phi = 0 the remainder of Im X/phi comes from X
    over [0, hi] (:func:`_series_terms`)."""
    from flint import ctx

    mu_b = arb(mu)
    rho_min = al.shift - mu_b
    if not rho_min > 0:
        return False
    x0 = 0.5 * (lo + hi)
    # radius rounded up: the ball [x0 - r, x0 + r] covers [lo, hi] (adjacent boxes overlap)
    r = math.nextafter(max(hi - x0, x0 - lo), math.inf)
    box = arb(x0, r)
    old_cap = ctx.cap
    ctx.cap = max(old_cap, order + 2)
    try:
        point, boxed = (terms or _series_terms)(al, x0, box, order, mu_b, aliases,
                                                near0=lo < 4 * (hi - lo))
    except ValueError:              # a denominator series whose leading ball contains 0
        return False
    finally:
        ctx.cap = old_cap
    t = arb(0, r)

    def enclose(sp, sb):
        if not isinstance(sp, acb_series):
            return acb(sb)
        return _taylor_enclose(sp, sb, t)

    # tails from the enclosures of T and of kappa over the box (the Taylor model of kappa keeps
    # the near-cancellation of K T_tau and T_theta), added as balls to the constant terms
    enc = [enclose(sp, sb) for sp, sb in zip(point, boxed)]
    tails = _tails(al, enc[8:11], aliases, rho_min, phi=box, kappa=enc[12])
    if tails is None:
        return False
    # (1) Taylor models of the entries, then the minors in ball arithmetic
    a0, alpha, ac0, _, _, g11, g22, g12, _, _, _, h00 = enc[:12]
    g11, g22, g12 = (g + tt for g, tt in zip((acb(g11.real), acb(g22.real), g12), tails))
    P = _phi_tilde(acb(h00.real - mu_b), g11, g22, g12, a0, alpha, ac0)
    if all(m.real > 0 for m in _minors(P)):
        return True
    # (2) Taylor models of the minors themselves (no dependency between the entries)
    ops = _SeriesOps()
    minors = []
    for prims in (point, boxed):
        a0, alpha, ac0, _, _, g11, g22, g12, _, _, _, h00 = prims[:12]
        g11, g22 = ops.real(g11) + tails[0], ops.real(g22) + tails[1]
        g12 = g12 + tails[2]
        P = _phi_tilde(ops.real(h00) - mu_b, g11, g22, g12, a0, alpha, ac0)
        minors.append([ops.real(m) for m in _minors(P)])
    return all(enclose(mp, mb).real > 0 for mp, mb in zip(*minors))


def _tails(al: _Loop, T, aliases: int, rho_min, phi=None, kappa=None):
    """Enclosures of the alias sums' tails |n| > aliases: (t11, t22, t12) as acb balls.

    ``T`` = (T_tau, T_wm, T_theta) enclosures, ``kappa`` an enclosure of the leading alias
    gain ``K T_tau + T_theta`` (else formed from T, which loses the near-cancellation of its
    two terms), ``phi`` the phase ball (else [0, pi]).  Derivation in docs/sampled-data.md
    ("Alias tails"): for |n| > N = aliases, ``|w_n| >= Omega = (2 pi (N + 1) - max|phi|)/h``,
    ``|den| >= J_m beta w^2`` (``beta = 1 - K N^2/(J_m Omega^2) > 0``), ``h s c_n = kappa +
    delta_n`` (s = j w_n) with ``delta_n = -KN (T_tau KN + T_wm s)/den = alpha/s + gamma/s^2
    + eps_n``, ``alpha = -KN T_wm/J_m``, ``gamma = -(KN)^2 T_tau/J_m``,
    ``|eps_n| <= KN (|T_tau| KN + |T_wm| |w|)(B_m |w| + K N^2)/(J_m^2 beta w^4)``,
    ``|delta_n| <= D_n = a/w^2 + b/|w|`` (``a = (KN)^2 |T_tau|/(J_m beta)``,
    ``b = KN |T_wm|/(J_m beta)``), ``0 <= r_n - shift <= E/w^4``
    (``E = (KN)^2 B_m/(J_m beta)^2``).  With the Hurwitz sums ``Z_k = sum |w_n|^-k`` and
    the signed ``Z3s = sum w_n^-3`` over |n| > N::

        t22 = (|kappa|^2 Z_2 + 2 Im(conj(kappa) alpha) Z3s - 2 Re(conj(kappa) gamma) Z_4)
              / (h^2 rho_min) + [-R, R],
        R = (2 |kappa| Eps + a^2 Z_6 + 2ab Z_5 + b^2 Z_4)/(h^2 rho_min)
            + (|kappa| + D_Omega)^2 E Z_6/(h^2 rho_min^2),
        Eps = KN (|T_wm| B_m Z_4 + (|T_tau| KN B_m + |T_wm| K N^2) Z_5
                  + |T_tau| KN K N^2 Z_6)/(J_m^2 beta).

    Termwise ``|A_n| <= KN/(J_m beta |w|^3)``: ``t11 in [0, (KN)^2 Z_6/((J_m beta)^2
    rho_min)]``, ``|t12| <= KN (|kappa| Z_4 + a Z_6 + b Z_5)/(J_m beta h rho_min)``."""
    J, B, K, N = al.J_m, al.B_m, al.K, al.N
    h, tp = al.h, al.twopi
    t = arb(0.25, 0.25) if phi is None else arb(acb(phi).real) / tp
    if not abs(t) < 1:
        return None
    Om = (tp * (aliases + 1) - tp * arb(abs(t).upper())) / h
    kn = K * N
    beta = 1 - kn * N / (J * Om * Om)
    if not beta > 0:
        return None
    Tt, Tm = acb(T[0]), acb(T[1])
    kc = K * Tt + acb(T[2]) if kappa is None else acb(kappa)
    kap, at, am = abs(kc), abs(Tt), abs(Tm)
    jb = J * beta
    a, b = kn * kn * at / jb, kn * am / jb
    E = kn * kn * B / (jb * jb)
    Z, Z3s = _hurwitz_sums(aliases, t, h / tp)
    Zu = {k: arb(z.upper()) for k, z in Z.items()}
    Eps = kn * (am * B * Zu[4] + (at * kn * B + am * kn * N) * Zu[5]
                + at * kn * kn * N * Zu[6]) / (J * jb)
    D_Om = a / (Om * Om) + b / Om
    hr = h * rho_min
    R = ((2 * kap * Eps + a * a * Zu[6] + 2 * a * b * Zu[5] + b * b * Zu[4]) / (h * hr)
         + (kap + D_Om) ** 2 * E * Zu[6] / (hr * hr))
    ck = kc.conjugate()
    lead = (kap * kap * Z[2] + 2 * (ck * (-kn * Tm / J)).imag * Z3s
            - 2 * (ck * (-kn * kn * Tt / J)).real * Z[4])
    t22 = lead / (h * hr) + arb(0, R.upper())
    # |A_n|^2 = (KN)^2/(J_m^2 w^6 ((1 - K N^2/(J_m w^2))^2 + B_m^2/(J_m w)^2)), bracket in
    # [beta^2, 1 + (B_m/(J_m Omega))^2]; 1/rho_n in [1/(rho_min + E/Omega^4), 1/rho_min]
    lo11 = kn * kn * arb(Z[6].lower()) / (J * J * (1 + (B / (J * Om)) ** 2)
                                          * (rho_min + E / Om ** 4))
    hi11 = kn * kn * Zu[6] / (jb * jb * rho_min)
    t11 = arb(0.5 * (lo11.lower() + hi11.upper()), 0.5 * (hi11.upper() - lo11.lower()))
    if al.rho != 0.0:   # A_n carries e^{-j 2 pi n rho}: no common phase, termwise bound
        t12 = kn * (kap * Zu[4] + a * Zu[6] + b * Zu[5]) / (jb * hr)
        return acb(t11), acb(t22), acb(arb(0, 1), arb(0, 1)) * t12.upper()
    # A_n c_n = KN (kappa + delta_n)/(den s^2 h), 1/den = 1/(J_m s^2) - (B_m s + K N^2)/(J_m s^2 den)
    R12 = (kn * (a * Zu[6] + b * Zu[5] + (kap + D_Om) * (B * Zu[5] + kn * N * Zu[6]) / jb)
           / (J * hr) + kn * (kap + D_Om) * E * Zu[6] / (jb * hr * rho_min * Om * Om))
    t12 = kn * ck * Z[4] / (J * hr) + acb(arb(0, R12.upper()), arb(0, R12.upper()))
    return acb(t11), acb(t22), t12


def _hurwitz_sums(aliases: int, t, scale):
    """``Z_k = sum_{|n|>N} |n + t|^-k scale^k`` (k = 2..6) and the signed
    ``Z3s = sum_{|n|>N} (n + t)^-3 scale^3`` (Hurwitz zeta at N + 1 +- t; t a ball in
    (-1, 1)): with scale = h/2pi these are the sums of |w_n|^-k and w_n^-3.  The zeta
    values at 64 bits (still enclosures; a quarter of the cost at 106)."""
    from flint import ctx

    q = arb(aliases + 1)
    old = ctx.prec
    ctx.prec = min(old, 64)
    try:
        zb = {k: (arb(k).zeta(q + t), arb(k).zeta(q - t)) for k in range(2, 7)}
    finally:
        ctx.prec = old
    Z = {k: (u + v) * scale ** k for k, (u, v) in zb.items()}
    return Z, (zb[3][0] - zb[3][1]) * scale ** 3


def _halfball(t):
    """The interval [0, t] for an arb t >= 0."""
    u = t.upper()
    return arb(u / 2, u / 2)


def _prove(loop: _Loop, mu: float, aliases: int = PROOF_ALIASES, boxes: int = PROOF_BOXES,
           max_boxes: int = PROOF_MAX_BOXES, order: int = TAYLOR_ORDER, terms=None):
    """Branch and bound over phi in [0, pi].  Returns (proved, boxes_used, failing_phi).
    ``terms``: the Taylor models of the 3x3 test's inputs on a box (default
    :func:`_series_terms` of the loop; :mod:`synth.deploy.robust_sampled` passes its
    mean-value form over a parameter box)."""
    from flint import ctx

    old = ctx.prec
    ctx.prec = PROOF_PREC
    try:
        al = loop.as_arb()
        edges = list(np.linspace(0, math.pi, boxes + 1))
        edges[-1] = math.nextafter(math.pi, 4.0)        # cover pi itself
        stack = [(edges[i], edges[i + 1]) for i in range(boxes)][::-1]
        used = 0
        while stack:
            lo, hi = stack.pop()
            used += 1
            if used > max_boxes:
                return False, used, 0.5 * (lo + hi)
            if _box_check_taylor(al, lo, hi, mu, aliases, order, terms):
                continue
            if hi - lo < 1e-9:
                return False, used, 0.5 * (lo + hi)
            mid = 0.5 * (lo + hi)
            stack += [(mid, hi), (lo, mid)]
        return True, used, None
    finally:
        ctx.prec = old


def _disprove(loop: _Loop, phi: float, mu: float, aliases: int = DISPROOF_ALIASES) -> bool:
    """True if ``Herm M(theta) + shift - mu`` at phi = theta h has a provably negative direction.

    The direction is ``Delta^-1 V x`` with x the float eigenvector of the most negative
    eigenvalue of Phi; its quadratic form ``x^* Phi x`` is enclosed with the truncated sums
    plus the proven tails and must be provably negative."""
    from flint import ctx

    old = ctx.prec
    ctx.prec = PROOF_PREC
    try:
        al = loop.as_arb()
        ops = _ArbOps()
        mu = arb(mu)
        ph = acb(arb(phi))
        T = al.controller_T(ph, ops)
        a0, alpha, ac0, re_a0c0, r0 = al.n0_terms(ph, ops, T=T)
        if (r0.real + re_a0c0.real - mu) < 0:
            return True                      # e_0: the single sinusoid already
        rho0, rho_min = r0.real - mu, al.shift - mu
        sums = _arb_sums(al, ph, mu, aliases, T)
        if sums is None or not (rho0 > 0 and rho_min > 0):
            return False
        tails = _tails(al, T[:3], aliases, rho_min, phi=arb(phi))
        if tails is None:
            return False
        g11, g22, g12 = (acb(g) + t for g, t in zip(sums, tails))
        P = _phi_matrix(acb(1 / rho0), g11, g22, g12, a0, alpha, ac0, acb(re_a0c0.real))
        Pm = np.array([[complex(acb(x).mid()) for x in row] for row in P])
        lam, vec = np.linalg.eigh(0.5 * (Pm + Pm.conj().T))
        x = [acb(complex(v)) for v in vec[:, 0]]
        q = sum((x[i].conjugate() * P[i][k] * x[k] for i in range(3) for k in range(3)), acb(0))
        return bool(q.real < 0)
    finally:
        ctx.prec = old


# --- internal stability --------------------------------------------------------------------
def _arb_pd(S) -> bool:
    """True if the symmetric arb matrix S (nested lists) is provably positive definite
    (Cholesky in ball arithmetic: every pivot provably > 0)."""
    n = len(S)
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        d = S[j][j] - sum((L[j][k] * L[j][k] for k in range(j)), 0 * S[j][j])
        if not d > 0:
            return False
        L[j][j] = d.sqrt()
        for i in range(j + 1, n):
            L[i][j] = (S[i][j] - sum((L[i][k] * L[j][k] for k in range(j)), 0 * S[i][j])) / L[j][j]
    return True


def _lyapunov_pq(Pf: np.ndarray, W):
    """``(P, Q = P - W^T P W)`` as nested lists of arb balls: the float matrix Pf taken as
    exact, W an arb matrix (every matrix in its balls is covered)."""
    n = Pf.shape[0]
    P = [[arb(float(Pf[i, k])) for k in range(n)] for i in range(n)]
    Wl = [[W[i, k] for k in range(n)] for i in range(n)]
    PW = [[sum((P[i][m] * Wl[m][k] for m in range(n)), arb(0)) for k in range(n)] for i in range(n)]
    Q = [[P[i][k] - sum((Wl[m][i] * PW[m][k] for m in range(n)), arb(0)) for k in range(n)]
         for i in range(n)]
    return P, Q


def _lyapunov_stability(W, Wf) -> bool | None:
    """Discrete Lyapunov inertia test of the arb matrix W (float copy Wf).

    P solves ``Wf^T P Wf - P = -I`` in floats (taken as exact); if ``Q = P - W^T P W`` is
    provably positive definite, W has no eigenvalue on the unit circle and as many outside
    it as P has negative eigenvalues (inertia theorem): stable iff P is provably PD,
    unstable if a vector gives a provably negative ``x^T P x``.  ``None``: undecided."""
    from scipy.linalg import solve_discrete_lyapunov

    n = Wf.shape[0]
    try:
        Pf = solve_discrete_lyapunov(Wf.T, np.eye(n))
    except (ValueError, np.linalg.LinAlgError):
        return None
    Pf = 0.5 * (Pf + Pf.T)
    if not np.all(np.isfinite(Pf)):
        return None
    P, Q = _lyapunov_pq(Pf, W)
    if not _arb_pd(Q):
        return None
    if _arb_pd(P):
        return True
    lam, vec = np.linalg.eigh(Pf)
    x = [arb(float(v)) for v in vec[:, 0]]
    q = sum((x[i] * P[i][k] * x[k] for i in range(n) for k in range(n)), arb(0))
    return False if q < 0 else None


def _loop_matrix_arb(loop: _Loop, free: bool):
    """Closed sampled loop (arb_mat) with the load fixed or free, and its float copy."""
    from .runtime import Controller

    b = loop.blocks
    ctrl = Controller(b.architecture, b.sections, b.K_imp, b.B_imp, b.sample_rate_hz, loop.d)
    Ac, Bc, Cc, Dc = ctrl.state_space()           # only the sections in use
    Aa, Ba, Cya = _plant_arb(loop.design.plant, free)
    E, G1 = _held_exponential_arb(loop, Aa, Ba)
    W = _closed_loop_arb(loop, E, G1, Cya, (Ac, Bc, Cc[0], Dc[0]))
    return _balanced(W)


def _plant_arb(p, free: bool):
    """The plant (A, b_u) with the load fixed (x = (w_m, tau_s)) or free (the state of
    :func:`synth.model.plant_ss.plant_matrices`), its entries enclosed from the plant floats,
    and the rows of (tau_s, w_m, theta_l, w_l) as arb lists; checked against the float model."""

    from ..model.plant_ss import FREE, plant_matrices
    from .discrete import plant_input_matrices

    Ap = plant_matrices(p, FREE)[0] if free else plant_input_matrices(p)[0]
    # exact-input plant: entries of Ap, Bu are sums/products of the plant floats; enclose them
    Aa, Ba, Cya = plant_arb_values(*(arb(v) for v in (p.J_m, p.B_m, p.K, p.N, p.J_l, p.B_l)),
                                   free=free)
    if not np.allclose(np.array([[float(arb(x).mid()) for x in r] for r in Aa]), Ap, rtol=1e-12,
                       atol=0):
        raise RuntimeError("internal: plant matrix of the stability test disagrees with closedloop")
    return Aa, Ba, Cya


def plant_arb_values(J, Bm, K, N, Jl, Bl, free: bool):
    """The matrices of :func:`_plant_arb` from arb values of ``J_m, B_m, K, N, J_l, B_l``
    (points or balls: with balls covering a box every entry encloses the entry of each
    plant of the box, :mod:`synth.deploy.robust_sampled`)."""
    n = 4 if free else 2
    Cya = [[arb(0)] * n for _ in range(4)]   # y = Cy x_p (exact 0/1 or K, K N entries)
    if free:
        Aa = [[0, 1, 0, 0], [-N * K * N / J, -Bm / J, -N * K / J, 0], [0, 0, 0, 1],
              [-K * N / Jl, 0, -K / Jl, -Bl / Jl]]
        Ba = [0, 1 / J, 0, 0]
        Cya[0][0], Cya[0][2] = K * N, K
        Cya[1][1] = Cya[2][2] = Cya[3][3] = arb(1)
    else:
        Aa = [[-Bm / J, -N / J], [K * N, 0]]
        Ba = [1 / J, 0]
        Cya[0][1] = arb(1)
        Cya[1][0] = arb(1)
    return Aa, Ba, Cya


def _held_exponential_arb(loop: _Loop, Aa, Ba):
    """(E, G1): the ZOH of the plant over one sample as the arb exponential E of the block
    matrix [[A, b], [0, 0]] h (E[:n, :n] = Phi, E[:n, n] = Gam0), and with a fractional
    delay rho the previous command's column G1 (hold switching at tau = rho h:
    x+ = Phi x + Gam0 u_held + G1 u_held,previous); G1 is None without."""
    from flint import arb_mat

    n = len(Aa)
    M = arb_mat(n + 1, n + 1)
    hh = 1 / arb(loop.fs)
    for i in range(n):
        for k in range(n):
            M[i, k] = arb(Aa[i][k])
        M[i, n] = arb(Ba[i])
    if loop.rho == 0.0:
        return (M * hh).exp(), None
    rho = arb(loop.rho)
    E0, E1 = (M * ((1 - rho) * hh)).exp(), (M * (rho * hh)).exp()
    E = arb_mat(n + 1, n + 1)
    for i in range(n):
        for k in range(n):
            E[i, k] = sum((E0[i, m] * E1[m, k] for m in range(n)), arb(0))
        E[i, n] = E0[i, n]
    G1 = [sum((E0[i, m] * E1[m, n] for m in range(n)), arb(0)) for i in range(n)]
    return E, G1


def _closed_loop_arb(loop: _Loop, E, G1, Cya, controller):
    """The one-sample map of (plant, controller, delay line u_{k-1} .. u_{k-L}) as an arb_mat;
    the controller's float state space (Ac, Bc, Cc, Dc) enclosed by ``CONTROLLER_REL_RADIUS``."""
    from flint import arb_mat

    Ac, Bc, Cc, Dc = controller
    n, nc, d = len(Cya[0]), Ac.shape[0], loop.d
    frac = G1 is not None
    L = d + (1 if frac else 0)          # delay line: u_{k-1}, ..., u_{k-L}
    tot = n + nc + L

    def ball(x):
        # probe rounding: a few hundred ulps of the entry (structural zeros stay exact zeros)
        return arb(float(x), CONTROLLER_REL_RADIUS * abs(float(x)))

    Acb = [[ball(Ac[i, k]) for k in range(nc)] for i in range(nc)]
    Bcb = [[ball(Bc[i, k]) for k in range(4)] for i in range(nc)]
    Ccb = [ball(v) for v in Cc]
    Dcb = [ball(v) for v in Dc]
    u_row = ([sum((Dcb[j] * Cya[j][k] for j in range(4)), arb(0)) for k in range(n)]
             + Ccb + [arb(0)] * L)
    W = arb_mat(tot, tot)
    for i in range(n):
        for k in range(n):
            W[i, k] = E[i, k]
    for i in range(nc):
        for k in range(n):
            W[n + i, k] = sum((Bcb[i][j] * Cya[j][k] for j in range(4)), arb(0))
        for k in range(nc):
            W[n + i, n + k] = Acb[i][k]
    if d == 0:                          # the held command is u_k itself
        for i in range(n):
            for k in range(tot):
                W[i, k] = W[i, k] + E[i, n] * u_row[k]
    else:                               # the held command is u_{k-d}
        for i in range(n):
            W[i, n + nc + d - 1] = E[i, n]
    if L:
        for k in range(tot):
            W[n + nc, k] = u_row[k]
        for i in range(1, L):
            W[n + nc + i, n + nc + i - 1] = arb(1)
    if frac:                            # the previous held command, u_{k-d-1}
        for i in range(n):
            W[i, n + nc + L - 1] = W[i, n + nc + L - 1] + G1[i]
    return W


def _balanced(W):
    """(W balanced, its float copy): exact power-of-two balancing of the float midpoints
    (a similarity: same eigenvalues, tighter charpoly balls)."""
    tot = W.nrows()
    Wf = np.array([[float(W[i, k].mid()) for k in range(tot)] for i in range(tot)])
    return _apply_scaling(W, _balance_scaling(Wf)), Wf


def _balance_scaling(Wf: np.ndarray) -> np.ndarray:
    """The powers of two ``sc`` of scipy's balancing of the float matrix Wf (no permutation):
    ``diag(sc)^-1 Wf diag(sc)`` is balanced."""
    from scipy.linalg import matrix_balance

    _, (sc, _perm) = matrix_balance(Wf, permute=False, separate=True)
    return sc


def _apply_scaling(W, sc):
    """W (arb_mat) replaced in place by ``diag(sc)^-1 W diag(sc)`` (sc powers of two, so the
    products are exact) and returned."""
    tot = W.nrows()
    for i in range(tot):
        for k in range(tot):
            if sc[i] != sc[k]:
                W[i, k] = W[i, k] * (arb(float(sc[k])) / arb(float(sc[i])))
    return W


def sampled_stability(design: Design, sample_rate_hz: float, delay_samples: int, free: bool,
                      delay_fraction: float = 0.0):
    """Internal stability of the sampled loop with the load fixed or free.

    Parameters
    ----------
    design : Design
    sample_rate_hz : float
    delay_samples : int
    free : bool
        True: the load free (zero environment impedance; states theta_m, omega_m, x_l,
        omega_l); False: the load fixed (omega_m, tau_s).
    delay_fraction : float
        Extra delay tau = delay_fraction / f_s on top of the whole samples, in [0, 1) (the
        delay line then holds one more command).

    Returns
    -------
    (stable, max_pole_modulus) : tuple
        ``stable`` True/False proved by the Lyapunov inertia test in ball arithmetic, None
        if undecided; the pole modulus is numeric (floating-point eigenvalues).
    """
    from flint import ctx

    loop = _Loop(design, sample_rate_hz, delay_samples, "load", delay_fraction)
    old = ctx.prec
    ctx.prec = 256
    try:
        W, Wf = _loop_matrix_arb(loop, free)
        Wb = np.array([[float(W[i, k].mid()) for k in range(Wf.shape[0])]
                       for i in range(Wf.shape[0])])
        ok = _lyapunov_stability(W, Wb)
    finally:
        ctx.prec = old
    rho = float(np.max(np.abs(np.linalg.eigvals(Wf)))) if Wf.size else 0.0
    return ok, rho


def _numeric_pole_modulus(loop: _Loop) -> float:
    """Largest numeric pole modulus of the sampled loop, load fixed and free (the matrices of
    :func:`_loop_matrix_arb` at 64 bits; floating-point eigenvalues, not a proof)."""
    from flint import ctx

    old = ctx.prec
    ctx.prec = 64
    try:
        rho = 0.0
        for free in (False, True):
            Wf = _loop_matrix_arb(loop, free)[1]
            rho = max(rho, float(np.max(np.abs(np.linalg.eigvals(Wf)))) if Wf.size else 0.0)
    finally:
        ctx.prec = old
    return rho


# --- the certificate ---------------------------------------------------------------------
def _method(aliases, proof_aliases, points) -> str:
    return (f"exact lifted frequency response (Fardad-Bamieh), Herm M(theta) = diag + rank 2 "
            f"reduced to a 3x3 Gram test; margin numeric: alias sums |n| <= {aliases} + "
            f"closed-form 1/w^2 tail, {points} theta points + 3 zooms on the 4 lowest minima, "
            f"bisection on mu (floating point); verdict 'passive' proved in arb ball "
            f"arithmetic on theta boxes covering [0, w_s/2] (order-{TAYLOR_ORDER} Taylor models, "
            f"|n| <= {proof_aliases} + proven tail bound, Sylvester); 'not passive' from a "
            f"provably negative direction at the worst theta (|n| <= {DISPROOF_ALIASES} + "
            f"tail); stability load fixed and free by a Lyapunov inertia test in arb (ZOH by "
            f"arb matrix exponential, runtime state space probed in floats, enclosed at "
            f"relative {CONTROLLER_REL_RADIUS:g})")


@functools.lru_cache(maxsize=512)
def sampled_certificate(design: Design, sample_rate_hz: float, delay_samples: int,
                        port: str = "load", required_margin: float = 0.0, *,
                        prove: bool = True, aliases: int = NUMERIC_ALIASES,
                        points: int = THETA_POINTS, proof_aliases: int = PROOF_ALIASES,
                        max_boxes: int = PROOF_MAX_BOXES,
                        delay_fraction: float = 0.0) -> SampledCertificate:
    """Exact sampled-data passivity of one port of ``design`` at ``sample_rate_hz``.

    Parameters
    ----------
    design : Design
        The design; its controller is discretised by :func:`synth.deploy.discrete.discretize`
        (the runtime sections, default options).
    sample_rate_hz : float
        Sample rate f_s [Hz].
    delay_samples : int
        Whole samples of computation delay d >= 0 before the ZOH.
    port : {"load", "spring"}
        Port; the load port adds B_l (``J_l s`` is lossless).
    required_margin : float
        Required ``inf spec(Herm M + shift)`` [N s/m].
    prove : bool
        Run the ball-arithmetic proof (needed for the verdict "passive"); without it the
        verdict is never "passive".
    aliases, points, proof_aliases, max_boxes : int
        Alias truncation of the numeric sums, theta grid size, alias truncation of the
        proven sums, and the proof's budget of theta boxes (beyond it: "unknown").
    delay_fraction : float
        Extra delay ``tau = delay_fraction / f_s`` on top of the whole samples, in [0, 1):
        the hold switches at ``k h + d h + tau`` (docs/sampled-data.md, "Fractional delay").
        The fraction is the exact input (tau in seconds is its float product with h).

    Returns
    -------
    SampledCertificate

    Notes
    -----
    Memoised per process (:func:`functools.lru_cache`, 512 entries, keyed by every
    argument; a design is a frozen dataclass): a design proved during synthesis is not
    proved again when its gain file is written, read or checked in the same process.
    ``sampled_certificate.cache_clear()`` empties the memo.

    References
    ----------
    Fardad & Bamieh, IEEE TAC 54(3), 2009; docs/sampled-data.md.
    """
    if port not in PORTS:
        raise ValueError(f"port must be one of {PORTS}")
    if delay_samples < 0 or int(delay_samples) != delay_samples:
        raise ValueError("delay_samples must be a non-negative integer")
    delay_samples = int(delay_samples)
    rho = _check_fraction(delay_fraction)
    tol = {"numeric_aliases": aliases, "theta_points": points, "proof_aliases": proof_aliases,
           "proof_prec_bits": PROOF_PREC, "taylor_order": TAYLOR_ORDER,
           "proof_max_boxes": max_boxes, "disproof_aliases": DISPROOF_ALIASES,
           "controller_rel_radius": CONTROLLER_REL_RADIUS,
           "bisection_iterations": BISECTION_ITERATIONS}
    st_fixed, rho_fixed = sampled_stability(design, sample_rate_hz, delay_samples, free=False,
                                            delay_fraction=rho)
    st_free, rho_free = sampled_stability(design, sample_rate_hz, delay_samples, free=True,
                                          delay_fraction=rho)
    method = _method(aliases, proof_aliases, points)
    common = dict(port=port, required_margin=float(required_margin),
                  stable_load_fixed=st_fixed, stable_load_free=st_free,
                  max_pole_modulus_fixed=rho_fixed, max_pole_modulus_free=rho_free,
                  sample_rate_hz=float(sample_rate_hz), delay_samples=delay_samples,
                  delay_fraction=rho, method=method, tolerances=tol, kind=design.plant.kind)
    if design.gains.B_imp != 0:
        return SampledCertificate(
            verdict="not passive", numeric_verdict="not passive", margin=-math.inf,
            worst_omega=math.nan, reason=(
                "B_imp != 0: the runtime samples omega_l directly (no anti-alias filter), so "
                "c_n does not decay and the lifted Hermitian part is unbounded below "
                "(docs/sampled-data.md, 'Direct velocity sampling')"), **common)
    loop = _Loop(design, sample_rate_hz, delay_samples, port, rho)
    margin, w_worst = numeric_margin(design, sample_rate_hz, delay_samples, port,
                                     aliases=aliases, points=points, delay_fraction=rho)
    if st_fixed is False or st_free is False:
        which = [k for k, v in (("load fixed", st_fixed), ("load free", st_free)) if v is False]
        verdict, boxes = "not passive", 0
        reasons = [f"sampled loop unstable ({', '.join(which)}; max |pole| "
                   f"{max(rho_fixed, rho_free):.6g})"]
    else:
        verdict, reasons, boxes = _decide(loop, margin, w_worst, required_margin,
                                          prove and st_fixed and st_free, prove,
                                          proof_aliases, max_boxes)
    stable_num = max(rho_fixed, rho_free) < 1.0 - 1e-9
    numeric_verdict = "passive" if (stable_num and margin >= required_margin) else "not passive"
    return SampledCertificate(verdict=verdict, numeric_verdict=numeric_verdict,
                              margin=float(margin), worst_omega=float(w_worst),
                              proof_boxes=boxes,
                              reason="; ".join(reasons), **common)


def _decide(loop: _Loop, margin: float, w_worst: float, required_margin: float,
            run_proof: bool, prove: bool, proof_aliases: int, max_boxes: int):
    """(verdict, reasons, proof boxes) of a loop not shown unstable: disproof at the numeric
    worst frequency, or the ball-arithmetic proof (``run_proof``: asked for, both loops
    proved stable)."""
    damping = units_of(loop.design.plant.kind).damping
    verdict, reasons, boxes = "unknown", [], 0
    if required_margin >= loop.shift:
        reasons.append(f"required margin {required_margin:g} >= {loop.shift:g} {damping}, the "
                       f"limit of the diagonal (inf spec <= shift): not decidable here")
        if margin < required_margin and _disprove(loop, w_worst * loop.h, required_margin):
            verdict = "not passive"
    elif margin < required_margin:
        if _disprove(loop, w_worst * loop.h, required_margin):
            verdict = "not passive"
            reasons.append(f"margin {margin:.6g} < {required_margin:g} {damping} at "
                           f"{w_worst:.6g} rad/s (an input direction with a provably "
                           f"negative quadratic form there, tails included)")
        else:
            reasons.append(f"numeric margin {margin:.6g} < {required_margin:g} {damping} but "
                           f"no provably negative direction was found")
    elif run_proof:
        ok, boxes, bad = _prove(loop, required_margin, proof_aliases, max_boxes=max_boxes)
        if ok:
            verdict = "passive"
        else:
            reasons.append(f"ball-arithmetic proof failed near {bad / loop.h:.6g} rad/s "
                           f"after {boxes} boxes")
    elif not prove:
        reasons.append("proof not run (prove=False): numeric evidence only")
    else:
        reasons.append("stability undecided")
    return verdict, reasons, boxes


# --- time-domain cross-check -----------------------------------------------------------------
def simulate_port_power(design: Design, sample_rate_hz: float, delay_samples: int, omegas,
                        amplitudes, *, port: str = "load", window_s: float = 1.0,
                        settle_s: float | None = None, nodes: int = 16,
                        delay_fraction: float = 0.0) -> float:
    """Mean power [W] into the port for the imposed velocity ``v = Re sum_k V_k e^{j w_k t}``.

    An independent time-domain run: the runtime controller (:class:`synth.deploy.runtime.Controller`,
    its own difference equations, ``delay_samples`` queue) at its sample instants, against the
    continuous plant (w_m, tau_s) solved exactly between samples (the response to each
    exponential of v in closed form, the held command through the ZOH), the port power
    ``(B_l v + tau_s) v`` (load) or ``tau_s v`` (spring) integrated by ``nodes``-point
    Gauss-Legendre per sample interval and averaged over ``window_s`` (a whole number of
    samples; the mean is exact when every ``w_k`` is a multiple of ``2 pi / window_s``, e.g.
    whole hertz for 1 s) after ``settle_s`` (default: 14 time constants
    of the slowest pole of the sampled loop with the load fixed).  Starts at rest; the
    lossless ``J_l v'`` term has zero mean and is left out.

    Parameters
    ----------
    design : Design
    sample_rate_hz : float
    delay_samples : int
    omegas : array of float
        Tone frequencies w_k [rad/s] (any sign; e^{j w_k t}).
    amplitudes : array of complex
        V_k [m/s].
    port : {"load", "spring"}
    window_s : float
        Averaging window [s].
    settle_s : float, optional
        Time discarded first [s].
    nodes : int
        Gauss-Legendre nodes per sample interval (more for tones far above Nyquist); with a
        fractional delay, per piece of the interval on either side of the switch at tau.
    delay_fraction : float
        Extra delay tau = delay_fraction / f_s, in [0, 1): the held command switches at
        ``k h + tau`` (the previous command is held on ``[k h, k h + tau)``).

    Returns
    -------
    float
        Mean power into the port [W]; with ``V`` the alias vector of one theta this is
        ``V^* Herm(M(theta) + shift) V / 2``.
    """
    from .discrete import discretize, plant_input_matrices
    from .runtime import Controller

    p = design.plant
    h = 1.0 / sample_rate_hz
    w = np.asarray(omegas, dtype=float)
    V = np.asarray(amplitudes, dtype=complex)
    A = plant_input_matrices(p)[0]
    ev = np.array([0.0, p.K])
    # particular solution of x' = A x + e v for each exponential: X_k e^{j w_k t}
    Xk = np.array([np.linalg.solve(1j * wk * np.eye(2) - A, ev) * Vk for wk, Vk in zip(w, V)])
    rho = _check_fraction(delay_fraction)
    hold = _HeldInterval(p, h, rho, nodes)
    blocks = discretize(design, sample_rate_hz)
    ctrl = Controller(blocks.architecture, blocks.sections, blocks.K_imp, blocks.B_imp,
                      blocks.sample_rate_hz, delay_samples)
    if settle_s is None:
        pm = sampled_stability(design, sample_rate_hz, delay_samples, free=False,
                               delay_fraction=rho)[1]
        if not pm < 1:
            raise ValueError("the sampled loop is not stable: no steady state to average")
        settle_s = 14 * h / max(-math.log(pm), 1e-12)
    k0 = int(math.ceil(settle_s * sample_rate_hz))
    steps = k0 + max(1, int(round(window_s * sample_rate_hz)))
    shift = p.B_l if port == "load" else 0.0
    energy = _port_energy_run(hold, ctrl, w, V, Xk, delay_samples, k0, steps, shift)
    return energy / ((steps - k0) * h)


class _HeldInterval:
    """The plant's flow over one sample interval [0, h) with the held command switching at
    tau = rho h, at the Gauss-Legendre nodes of each piece: ``x(t) = E(t) y + Gp(t) u_prev +
    Gc(t) u_held``; and the map of a whole interval, ``y+ = Phi y + Gam u + Gam_prev u_prev``.
    Every exponential through :func:`synth.deploy.discrete.zoh_plant_span`."""

    def __init__(self, plant, h: float, rho: float, nodes: int):
        from .discrete import zoh_plant_span

        def flow(t):
            return zoh_plant_span(plant, t)

        g, gw = np.polynomial.legendre.leggauss(nodes)
        ts = rho * h                                        # the switch of the held command
        pieces = [(0.0, ts), (ts, h)] if rho > 0 else [(0.0, h)]
        self.tau = np.concatenate([a + 0.5 * (b - a) * (g + 1) for a, b in pieces])
        self.wq = np.concatenate([0.5 * (b - a) * gw for a, b in pieces])
        self.E_nodes = np.array([flow(t)[0] for t in self.tau])       # (nodes, 2, 2)
        _, G_ts = flow(ts)
        self.Gp_nodes = np.array([flow(t)[1] if t < ts else flow(t - ts)[0] @ G_ts
                                  for t in self.tau])
        self.Gc_nodes = np.array([np.zeros(2) if t < ts else flow(t - ts)[1] for t in self.tau])
        self.Phi = flow(h)[0]
        E_rest, self.Gam = flow(h - ts)
        self.Gam_prev = E_rest @ G_ts
        self.h = h


def _port_energy_run(hold: _HeldInterval, ctrl, w, V, Xk, delay_samples: int, k0: int,
                     steps: int, shift: float) -> float:
    """Energy into the port over samples k0..steps-1 of the run from rest (quadrature)."""
    h = hold.h
    rot_tau = np.exp(1j * np.outer(hold.tau, w))       # e^{j w tau_i}, (nodes, tones)
    rot_h = np.exp(1j * w * h)                          # one sample of phase
    theta_off = -np.real(np.sum(V / (1j * w)))         # theta_l(0) = 0
    y = -np.real(Xk.sum(axis=0))                       # x = y + x_v, at rest at t = 0
    queue = [0.0] * delay_samples
    ua = 0.0
    energy = 0.0
    ph = np.ones(len(w), dtype=complex)                # e^{j w t_k}, renormalised as we go
    for k in range(steps):
        if k % 1000 == 0:
            ph = np.exp(1j * w * (k * h))
        x = y + np.real(ph @ Xk)
        th = float(np.real(ph @ (V / (1j * w)))) + theta_off
        u = ctrl.step(float(x[1]), float(x[0]), th, float(np.real(ph @ V)))
        queue.append(u)
        ua_prev, ua = ua, queue.pop(0)
        if k >= k0:
            rot = rot_tau * ph                          # (nodes, tones)
            tau_s = (hold.E_nodes[:, 1, :] @ y + hold.Gp_nodes[:, 1] * ua_prev
                     + hold.Gc_nodes[:, 1] * ua + np.real(rot @ Xk[:, 1]))
            v = np.real(rot @ V)
            energy += float(np.sum(hold.wq * (shift * v + tau_s) * v))
        y = hold.Phi @ y + hold.Gam * ua + hold.Gam_prev * ua_prev
        ph = ph * rot_h
    return energy


# --- delay and rate margins ------------------------------------------------------------------
#: headroom above the required margin at which a margin candidate is proved, as a fraction
#: of B_l, tried in this order (the proof does not close within about 1e-3 N s/m of the margin
#: on the paper plant, docs/sampled-data.md; synth.synthesis.synthesize.EXACT_SLACK is 2e-4)
MARGIN_SLACKS = (2e-4, 8e-4, 3.2e-3)
MARGIN_MAX_DELAY = 64          # the whole-sample scan stops here (d0 + 64 samples)
MARGIN_RATE_FLOOR = 1 / 64     # the rate search covers [f_s / 64, f_s]
MARGIN_BISECTIONS = 10         # on the delay fraction (1/1024 sample) and on log f_s (0.4 %)
MARGIN_MAX_BOXES = 3000        # proof budget per margin candidate ("not proved" beyond)


@dataclass(frozen=True)
class DelayRateMargins:
    """Delay and rate margins of one design at its deployment point (load port).

    Every reported value (``max_delay_samples``, ``extra_delay_s``, ``min_sample_rate_hz``)
    was proved: the exact certificate (:func:`sampled_certificate`, ball arithmetic, both
    loops proved stable) says "passive" at ``required_margin`` there.  It is a proved-safe
    lower bound on the true margin (for the rate: an upper bound on the lowest safe rate);
    the ``*_fail*`` fields are the numeric estimates of where it fails (floats, not proofs).
    ``None``: not proved (``reasons`` says why)."""

    port: str
    sample_rate_hz: float
    delay_samples: int
    required_margin: float
    max_delay_samples: int | None           # proved, at sample_rate_hz
    max_delay_samples_fail: int | None      # first whole count that fails numerically
                                            # (None: none up to the scan's end)
    extra_delay_s: float | None             # proved, on top of delay_samples (may span
                                            # whole samples: (D - d0) h + fraction h)
    extra_delay_fraction: float | None      # the exact input of the proof: tau = (D - d0
                                            # + fraction) h with D = max_delay_samples
    extra_delay_fail_s: float | None        # numeric estimate where it fails
    min_sample_rate_hz: float | None        # proved, at delay_samples
    min_sample_rate_fail_hz: float | None   # numeric estimate where it fails (None: not
                                            # below the search floor)
    method: str
    proofs: int = 0                         # exact certificates run
    reasons: tuple = ()

    def to_dict(self) -> dict:
        d = asdict(self)
        d["reasons"] = list(self.reasons)
        return d


def margins_method() -> str:
    """The method string of :func:`delay_rate_margins` (stored in gain files, checked on read)."""
    return (f"numeric search then proof: whole samples scanned upward from the spec's delay "
            f"to the first count whose numeric margin (numeric_margin, floats) is below the "
            f"required margin or whose sampled loop has a numeric pole |z| >= 1 (at most "
            f"{MARGIN_MAX_DELAY} more); the continuous extra delay and the lowest rate by "
            f"bisection ({MARGIN_BISECTIONS} steps, on the delay fraction at the largest whole "
            f"count and on log f_s over [f_s/{round(1 / MARGIN_RATE_FLOOR)}, f_s]) on the numeric "
            f"margin, assuming one crossing (monotone in delay and in rate; not proved); each "
            f"candidate is the numeric boundary of margin >= required + s B_l for s in "
            f"{MARGIN_SLACKS} in turn, proved by the exact sampled-data certificate "
            f"(sampled_certificate: passive in ball arithmetic and both loops stable, at most "
            f"{MARGIN_MAX_BOXES} theta boxes); a value is reported only where proved ('proved "
            f"at'): a lower bound on the true margin; values between the spec point and the "
            f"reported one are numeric only; '*_fail*' are numeric estimates")


def delay_rate_margins(design: Design, sample_rate_hz: float, delay_samples: int,
                       required_margin: float = 0.0, *, port: str = "load",
                       max_boxes: int = MARGIN_MAX_BOXES) -> DelayRateMargins:
    """Largest whole delay, largest continuous extra delay and lowest sample rate at which
    ``design`` stays certified (exact sampled-data certificate, proved), see
    :class:`DelayRateMargins` and docs/sampled-data.md, "Delay and rate margins".

    Parameters
    ----------
    design : Design
    sample_rate_hz : float
        The deployment rate f_s [Hz]; the delay margins are taken at it.
    delay_samples : int
        The deployment delay d0 [samples]; the rate margin is taken at it.
    required_margin : float
        The spec's ``safety.margin`` [N s/m].
    port : {"load"}
        The port (the spring port is never certified by the exact certificate).
    max_boxes : int
        Proof budget per candidate.

    Returns
    -------
    DelayRateMargins
    """
    if port != "load":
        raise ValueError("delay and rate margins are taken at the load port only")
    ms = _MarginSearch(design, float(sample_rate_hz), int(delay_samples), float(required_margin),
                       port, max_boxes)
    D, d_fail = ms.whole_delay()
    extra, frac, extra_fail = ms.extra_delay(D, d_fail)
    fmin, f_fail = ms.lowest_rate()
    return DelayRateMargins(
        port=port, sample_rate_hz=ms.fs, delay_samples=ms.d0, required_margin=ms.req,
        max_delay_samples=D, max_delay_samples_fail=d_fail, extra_delay_s=extra,
        extra_delay_fraction=frac, extra_delay_fail_s=extra_fail, min_sample_rate_hz=fmin,
        min_sample_rate_fail_hz=f_fail, method=margins_method(), proofs=ms.proofs,
        reasons=tuple(ms.reasons))


class _MarginSearch:
    """The three searches of :func:`delay_rate_margins`: numeric margins (cached) to find
    each candidate, the exact certificate to prove it (a value is kept only when proved)."""

    def __init__(self, design: Design, fs: float, d0: int, req: float, port: str, max_boxes: int):
        self.design, self.fs, self.d0, self.req = design, fs, d0, req
        self.port, self.max_boxes = port, max_boxes
        self.h = 1.0 / fs
        self.targets = [req + s * float(design.plant.B_l) for s in MARGIN_SLACKS]
        self.reasons: list[str] = []
        self.proofs = 0
        self._cache: dict = {}
        self._done: set = set()                    # the points proved passive so far
        self.last = 1.0 - 2.0 ** -MARGIN_BISECTIONS

    def numeric(self, f, d, rho=0.0) -> float:
        """Numeric margin at (f, d, rho), -inf when numerically unstable or the controller
        cannot be discretised at f."""
        key = (f, d, rho)
        if key not in self._cache:
            try:
                loop = _Loop(self.design, f, d, self.port, rho)
                m = (_loop_margin(loop)[0] if _numeric_pole_modulus(loop) < 1.0 - 1e-9
                     else -math.inf)
            except ValueError:
                m = -math.inf
            self._cache[key] = m
        return self._cache[key]

    def proved(self, f, d, rho=0.0):
        """(proved passive, why not) of the exact certificate at (f, d, rho)."""
        if (f, d, rho) in self._done:
            return True, ""
        self.proofs += 1
        try:
            c = sampled_certificate(self.design, f, d, self.port, self.req,
                                    max_boxes=self.max_boxes, delay_fraction=rho)
        except ValueError as e:
            return False, str(e)
        if c.passive:
            self._done.add((f, d, rho))
        return c.passive, c.reason or c.verdict

    def whole_delay(self):
        """(largest whole delay proved or None, first whole delay that fails numerically)."""
        fs, d0, req = self.fs, self.d0, self.req
        d_fail = None
        d = d0
        while d <= d0 + MARGIN_MAX_DELAY:
            if self.numeric(fs, d) < req:
                d_fail = d
                break
            d += 1
        passing = list(range(d0, d if d_fail is not None else d0 + MARGIN_MAX_DELAY + 1))
        tried = set()
        for t in self.targets:
            cand = [k for k in passing if self.numeric(fs, k) >= t]
            if not cand or max(cand) in tried:
                continue
            k = max(cand)
            tried.add(k)
            ok, why = self.proved(fs, k)
            if ok:
                return k, d_fail
            self.reasons.append(f"delay {k} samples not proved ({why})")
        if not passing:
            self.reasons.append(f"numeric margin below {req:g} "
                                f"{units_of(self.design.plant.kind).damping} at the spec's own "
                                "rate and delay")
        return None, d_fail

    def _boundary(self, k, t):
        """Largest rho in [0, 1) with numeric margin >= t at (fs, k, rho) (bisection)."""
        fs = self.fs
        if self.numeric(fs, k) < t:
            return None
        if self.numeric(fs, k, self.last) >= t:
            return self.last
        lo, hi = 0.0, 1.0
        for _ in range(MARGIN_BISECTIONS):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.numeric(fs, k, mid) >= t else (lo, mid)
        return lo

    def extra_delay(self, D, d_fail):
        """(extra delay proved [s] or None, its fraction of a sample, numeric failure [s]):
        a fraction of a sample on top of D whole samples."""
        extra = frac = extra_fail = None
        if d_fail is not None and d_fail > self.d0:   # numeric failure within the last sample
            rf = self._boundary(d_fail - 1, self.req)
            extra_fail = (d_fail - 1 - self.d0 + min(rf + 2.0 ** -MARGIN_BISECTIONS, 1.0)) * self.h
        if D is None:
            return extra, frac, extra_fail
        seen = set()
        for t in self.targets:
            rho = self._boundary(D, t)
            if rho is None or rho in seen:
                continue
            seen.add(rho)
            ok, why = self.proved(self.fs, D, rho)
            if ok:
                return (D - self.d0 + rho) * self.h, rho, extra_fail
            self.reasons.append(f"extra delay fraction {rho:.6g} at {D} samples not proved ({why})")
        return extra, frac, extra_fail

    def _rate_boundary(self, t, lo_f):
        """Lowest f in [lo_f, fs] with numeric margin >= t (bisection on log f), or None."""
        fs, d0 = self.fs, self.d0
        if self.numeric(fs, d0) < t:
            return None
        if self.numeric(lo_f, d0) >= t:
            return lo_f
        a, b = math.log(lo_f), math.log(fs)      # fails at a, passes at b
        for _ in range(MARGIN_BISECTIONS):
            mid = 0.5 * (a + b)
            a, b = (a, mid) if self.numeric(math.exp(mid), d0) >= t else (mid, b)
        return fs if b == math.log(fs) else math.exp(b)     # exp(log(fs)) may differ from fs

    def lowest_rate(self):
        """(lowest rate proved [Hz] or None, numeric failure estimate [Hz]) at d0."""
        fs = self.fs
        lo_f = fs * MARGIN_RATE_FLOOR
        f_fail = None
        fb = self._rate_boundary(self.req, lo_f)
        if fb is not None and fb > lo_f:
            f_fail = fb * math.exp(-(math.log(fs) - math.log(lo_f)) * 2.0 ** -MARGIN_BISECTIONS)
        seen = set()
        for t in self.targets:
            f = self._rate_boundary(t, lo_f)
            if f is None or f in seen:
                continue
            seen.add(f)
            ok, why = self.proved(f, self.d0)
            if ok:
                return f, f_fail
            self.reasons.append(f"rate {f:.6g} Hz not proved ({why})")
        return None, f_fail


# --- the parts of the certificate that synth.deploy.robust_sampled runs on plant balls -------
# (public names for the robust sampled-data certificate, which evaluates the same loop, proof
# and stability test with the plant parameters as arb balls covering a parameter box)
Loop = _Loop
loop_margin = _loop_margin
numeric_pole_modulus = _numeric_pole_modulus
decide = _decide
prove_theta = _prove
arb_pd = _arb_pd
lyapunov_stability = _lyapunov_stability
lyapunov_pq = _lyapunov_pq
held_exponential_arb = _held_exponential_arb
closed_loop_arb = _closed_loop_arb
balanced = _balanced
series_terms = _series_terms
SeriesOps = _SeriesOps
balance_scaling = _balance_scaling
apply_scaling = _apply_scaling

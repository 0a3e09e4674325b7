"""Net energy through a port of the sampled-data loop, from rest, integrated in closed form.

The loop is the one the exact sampled-data certificate (:mod:`synth.deploy.sampled_exact`)
decides: the load velocity ``v`` is imposed, the deployed runtime controller
(:func:`synth.deploy.controllers.controller_from_design`, its own difference equations)
reads the samples of ``(tau_s, omega_m, theta_l, omega_l)`` at ``t_k = k h``, and its
command reaches the motor through a zero-order hold ``delay_samples`` samples later.  The
plant ``x = (omega_m, tau_s)``, ``x' = A x + b u + e v`` (as in
:func:`synth.deploy.discrete.zoh_plant`), is solved exactly; ``v`` is a multi-sine
``Re sum_k V_k e^{j w_k t}``.

What differs from :func:`synth.deploy.sampled_exact.simulate_port_power` (which averages
the power after a settling time by Gauss-Legendre quadrature): this module returns the
**cumulative** energy ``E(t) = int_0^t f v dt`` into the port *from rest* (passivity from
rest: ``E(t) >= 0`` for every t), and every integral is in closed form, so there is no
quadrature error at any tone frequency.  Write ``v = sum_i a_i e^{j W_i t}`` over the
doubled, real set of tones (``+-w_k``), ``x = y + x_p`` with the particular response
``x_p = sum_i X_i e^{j W_i t}``, ``X_i = (j W_i - A)^-1 e a_i``, and the homogeneous part
``y' = A y + b u`` (``y(0) = -x_p(0)``: at rest).  On ``[t_k, t_k + tau]``, ``s = t - t_k``:

    int (shift v + tau_s) v = sum_i a_i ph_i (c R_i(tau) y_k + u_k c g_i(tau))
                            + sum_{i,l} (shift a_i + c X_i) a_l ph_i ph_l I(W_i + W_l, tau),

``c = (0, 1)`` picks tau_s, ``ph_i = e^{j W_i t_k}``, ``R_i(tau) = int_0^tau e^{(A + j W_i) s} ds``
and ``g_i(tau) = int_0^tau e^{j W_i s} Gamma(s) ds`` (``Gamma(s) = int_0^s e^{A r} b dr``), both
read off one matrix exponential (Van Loan) of
``[[0, I, 0], [0, A + j W_i I, b], [0, 0, j W_i]] tau``, and
``I(W, tau) = int_0^tau e^{j W s} ds = tau e^{j W tau/2} sinc(W tau/2)``.  ``shift = B_l`` at
the load port (the lossless ``J_l v'`` term is left out: from rest it adds
``J_l v(t)^2/2 >= 0``, so leaving it out can only lower E), 0 at the spring port.

Phases are taken modulo the sample rate: ``e^{j W t_k} = e^{j theta t_k}`` with
``theta = W - w_s round(W/w_s)``, exact because ``w_s h = 2 pi``; the tone-pair terms are grouped
by the residue of ``W_i + W_l`` (for an alias family ``theta + n w_s`` there are three
classes), so a step costs O(tones + classes).  E is evaluated at ``substeps`` points per
sample interval.

Tolerance.  ``PortEnergy.scale`` is the sum over every evaluated interval of the absolute
values of the three groups of terms above (a gross energy scale of the run).  The closed
forms are exact; their floating-point evaluation (sums of ~tones terms at relative
2.2e-16, the ``expm`` of the plant and the controller's float arithmetic, both at ~1e-15
relative per step) leaves an error far below ``TOLERANCE_REL * scale`` = 1e-8 of it: net
energy out (``min E < -tolerance``) is claimed only beyond that.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from ..deploy.controllers import controller_from_design
from ..model.core import Design
from ..model.plant_ss import zoh

TOLERANCE_REL = 1e-8


@dataclass(frozen=True)
class PortEnergy:
    """Cumulative energy into the port from rest (see the module docstring).

    ``t`` [s] and ``energy`` [J] at the sample instants ``t_k`` (``energy[0] = 0``);
    ``min_energy`` [J] the least E over every evaluated point (``substeps`` per interval),
    reached at ``t_min``; ``scale`` [J] the gross energy scale and ``tolerance`` [J]
    ``TOLERANCE_REL * scale``; ``mean_power_last`` [W] the mean power over the last
    ``window`` samples.
    """

    t: np.ndarray
    energy: np.ndarray
    min_energy: float
    t_min: float
    scale: float
    tolerance: float
    mean_power_last: float

    @property
    def energy_out(self) -> bool:
        """Net energy came out of the port beyond the floating-point tolerance."""
        return self.min_energy < -self.tolerance


def _residue(w, ws):
    return w - ws * np.round(w / ws)


def _tones(omegas, amplitudes):
    """The tone frequencies and amplitudes as 1-D arrays of one length (w nonzero)."""
    w = np.atleast_1d(np.asarray(omegas, dtype=float))
    V = np.atleast_1d(np.asarray(amplitudes, dtype=complex))
    if w.shape != V.shape or w.ndim != 1:
        raise ValueError("omegas and amplitudes must be 1-D arrays of one length")
    if np.any(w == 0):
        raise ValueError("omegas must be nonzero (theta_l = int v)")
    return w, V


def _intersample(W, A, b, taus):
    """Per tone W_i and sub-point tau_j: the spring-force row R (2-vector) and g (scalar)
    of the exponential of the tone-augmented plant (c R_i(tau), c g_i(tau))."""
    from scipy.linalg import expm

    nt = len(W)
    R = np.zeros((len(taus), nt, 2), dtype=complex)
    g = np.zeros((len(taus), nt), dtype=complex)
    nb = float(np.linalg.norm(b))      # b scaled to unit norm in Z (a smaller expm norm)
    for i, Wi in enumerate(W):
        Z = np.zeros((5, 5), dtype=complex)
        Z[0:2, 2:4] = np.eye(2)
        Z[2:4, 2:4] = A + 1j * Wi * np.eye(2)
        Z[2:4, 4] = b / nb
        Z[4, 4] = 1j * Wi
        for j, tau in enumerate(taus):
            E = expm(Z * tau)
            R[j, i] = E[1, 2:4]
            g[j, i] = E[1, 4] * nb
    return R, g


def _pair_sums(W, a, X, th, shift, taus, ws):
    """The tone-pair terms of the energy, grouped by the residue of W_i + W_l modulo w_s:
    (S, |S|, rho) per sub-point and residue class."""
    Om = W[:, None] + W[None, :]
    Q = (shift * a + X[:, 1])[:, None] * a[None, :]
    res = _residue(th[:, None] + th[None, :], ws)
    key = np.round(res / ws * 2**40).astype(np.int64)
    classes, inv = np.unique(key.ravel(), return_inverse=True)
    rho = np.array([res.ravel()[inv == c][0] for c in range(len(classes))])
    S = np.zeros((len(taus), len(classes)), dtype=complex)
    S_abs = np.zeros((len(taus), len(classes)))
    for j, tau in enumerate(taus):
        Iw = tau * np.exp(0.5j * Om * tau) * np.sinc(Om * tau / (2 * math.pi))
        terms = (Q * Iw).ravel()
        S[j] = np.bincount(inv, weights=terms.real, minlength=len(classes)) + \
            1j * np.bincount(inv, weights=terms.imag, minlength=len(classes))
        S_abs[j] = np.bincount(inv, weights=np.abs(terms), minlength=len(classes))
    return S, S_abs, rho


def port_energy(design: Design, sample_rate_hz: float, delay_samples: int, omegas, amplitudes,
                duration_s: float, *, port: str = "load", substeps: int = 4,
                window_s: float | None = None) -> PortEnergy:
    """Energy into ``port`` from rest under ``v = Re sum_k V_k e^{j w_k t}`` for ``duration_s``.

    Parameters
    ----------
    design : Design
        Discretised by :func:`synth.deploy.controllers.controller_from_design` (the
        deployed controller).
    sample_rate_hz : float
        f_s [Hz].
    delay_samples : int
        Whole samples between the measurement and the ZOH.
    omegas : array of float
        Tone frequencies w_k [rad/s], nonzero.
    amplitudes : array of complex
        V_k [m/s] (spring coordinates).
    duration_s : float
        Length of the run [s] (rounded to whole samples).
    port : {"load", "spring"}
    substeps : int
        Points per sample interval at which E is evaluated (for the minimum).
    window_s : float, optional
        Window of ``mean_power_last`` (default: the last tenth of the run).

    Returns
    -------
    PortEnergy
    """
    if port not in ("load", "spring"):
        raise ValueError("port must be 'load' or 'spring'")
    w, V = _tones(omegas, amplitudes)
    p = design.plant
    h = 1.0 / float(sample_rate_hz)
    ws = 2 * math.pi * float(sample_rate_hz)
    steps = max(1, int(round(duration_s * sample_rate_hz)))
    shift = float(p.B_l) if port == "load" else 0.0
    A = np.array([[-p.B_m / p.J_m, -p.N / p.J_m], [p.K * p.N, 0.0]])
    b = np.array([1.0 / p.J_m, 0.0])
    e = np.array([0.0, p.K])
    # the doubled real tone set: v = sum_i a_i e^{j W_i t}
    W = np.concatenate([w, -w])
    a = np.concatenate([V, np.conj(V)]) / 2
    th = _residue(W, ws)
    X = np.array([np.linalg.solve(1j * Wi * np.eye(2) - A, e) * ai for Wi, ai in zip(W, a)])
    taus = h * np.arange(1, substeps + 1) / substeps
    nt = len(W)
    R, g = _intersample(W, A, b, taus)
    S, S_abs, rho = _pair_sums(W, a, X, th, shift, taus, ws)
    # per-step linear maps of the phasors: rows (sub-point, y component) and (sub-point)
    M1 = (a[None, :, None] * R).transpose(0, 2, 1).reshape(2 * substeps, nt)
    M2 = a[None, :] * g
    theta_a = a / (1j * W)
    theta_off = -float(np.real(np.sum(theta_a)))
    # x_p (2 rows), theta_l, v at the sample instant: one product with the phasors
    M0 = np.vstack([X.T, theta_a[None, :], a[None, :]])
    Ph, Gm = zoh(A, b, h)
    ctrl = controller_from_design(design, sample_rate_hz, delay_samples)
    step = ctrl.step
    queue = [0.0] * int(delay_samples)
    y = -np.real(X.sum(axis=0))
    E_now, E_min, t_min = 0.0, 0.0, 0.0
    energy = np.zeros(steps + 1)
    abs_sum = np.zeros(3)
    S_abs_tot = float(S_abs[-1].sum())
    rot = np.exp(1j * th * h)            # one sample of phase; renormalised every 1000 steps
    rot_c = np.exp(1j * rho * h)
    ph = np.ones(nt, dtype=complex)
    pc = np.ones(len(rho), dtype=complex)
    for k in range(steps):
        if k % 1000 == 0:
            ph = np.exp(1j * th * (k * h))
            pc = np.exp(1j * rho * (k * h))
        m0 = (M0 @ ph).real
        xk = y + m0[:2]
        u = step(xk[1], xk[0], m0[2] + theta_off, m0[3])
        queue.append(u)
        ua = queue.pop(0)
        t1 = (M1 @ ph).real.reshape(substeps, 2) @ y
        t2 = ua * (M2 @ ph).real
        t3 = (S @ pc).real
        vals = E_now + (t1 + t2 + t3)
        j = int(np.argmin(vals))
        if vals[j] < E_min:
            E_min, t_min = float(vals[j]), k * h + taus[j]
        abs_sum[0] += abs(t1[-1])
        abs_sum[1] += abs(t2[-1])
        E_now = float(vals[-1])
        energy[k + 1] = E_now
        y = Ph @ y + Gm * ua
        ph = ph * rot
        pc = pc * rot_c
    scale = float(abs_sum[0] + abs_sum[1] + steps * S_abs_tot)
    nwin = steps // 10 if window_s is None else max(1, int(round(window_s * sample_rate_hz)))
    nwin = max(1, min(nwin, steps))
    mean_last = (energy[-1] - energy[-1 - nwin]) / (nwin * h)
    return PortEnergy(t=h * np.arange(steps + 1), energy=energy, min_energy=E_min, t_min=t_min,
                      scale=scale, tolerance=TOLERANCE_REL * scale,
                      mean_power_last=float(mean_last))

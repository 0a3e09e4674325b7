"""Reference discrete-time controller: one call per sample, no allocation, plain arrays.

Signals (spring coordinates and signs of :mod:`synth.model.derive`; port this file as is):

==========  =========  =========================================================
``tau_s``   [N]        spring force, measured
``omega_m`` [rad/s]    motor velocity (used by DOBm only)
``theta_l`` [m]        load position, positive *into* the actuator (the integrator of
                       I = K_imp/s + B_imp: tau_ref = K_imp theta_l + B_imp omega_l)
``omega_l`` [m/s]      load velocity, positive into the actuator
``u``       [N m]      motor torque command, returned by :meth:`Controller.step`
==========  =========  =========================================================

Each sample::

    tau_ref = K_imp theta_l + B_imp omega_l
    v       = C(tau_ref - tau_s) + C_ff(tau_ref)
    none:     u = v
    DOB:      p = F(y)                      y = omega_m (DOBm) or tau_s (DOBt), F = Q P^-1
              Q(u)[k] = bq0 u[k] + zq       zq: the Q section's first state, known before u
              u = v - dhat, dhat = p - Q(u)  =>  u = (v - p + zq) / (1 - bq0)

The last line solves the algebraic loop of the DOB (u feeds Q with direct feedthrough
bq0 < 1) exactly, so the difference equations are exactly the Tustin image of the
continuous loop.  Every block is one second-order section in transposed direct form II,
with the convention y[k] = b0 u[k] + b1 u[k-1] + b2 u[k-2] - a1 y[k-1] - a2 y[k-2].

``u`` is the command to apply now; the discrete re-check in the gain file assumes it
reaches the motor ``delay_samples`` sample(s) after the measurements were taken.
"""
from __future__ import annotations

from array import array

SECTIONS = ("C", "C_ff", "Q", "F")          # order of the sections in the coefficient array
_C, _CFF, _Q, _F = range(4)


def _sos(c, z, i, x):
    """One transposed-direct-form-II section i: coefficients c[5i:5i+5], state z[2i:2i+2]."""
    k, j = 5 * i, 2 * i
    y = c[k] * x + z[j]
    z[j] = c[k + 1] * x - c[k + 3] * y + z[j + 1]
    z[j + 1] = c[k + 2] * x - c[k + 4] * y
    return y


class Controller:
    """Discrete-time torque controller of one architecture (see the module docstring)."""

    def __init__(self, architecture: str, sections: dict, K_imp: float, B_imp: float,
                 sample_rate_hz: float, delay_samples: int = 1):
        if architecture not in ("none", "dobm", "dobt"):
            raise ValueError(f"unknown architecture {architecture!r}")
        self.architecture = architecture
        self.K_imp = float(K_imp)            # [N/m]
        self.B_imp = float(B_imp)            # [N s/m]
        self.sample_rate_hz = float(sample_rate_hz)
        self.delay_samples = int(delay_samples)
        self._coef = array("d", [0.0] * 5 * len(SECTIONS))
        self._z = array("d", [0.0] * 2 * len(SECTIONS))
        for i, name in enumerate(SECTIONS):
            sec = sections.get(name)
            if sec is None:
                if name in ("C", "C_ff") or architecture != "none":
                    raise ValueError(f"section {name} is required for architecture {architecture}")
                continue
            vals = [sec[k] for k in ("b0", "b1", "b2", "a1", "a2")] if isinstance(sec, dict) \
                else [sec.b0, sec.b1, sec.b2, sec.a1, sec.a2]
            self._coef[5 * i:5 * i + 5] = array("d", vals)
        self._dob = architecture != "none"
        self._dobm = architecture == "dobm"
        self._bq0 = self._coef[5 * _Q]       # b0 of Q: its direct feedthrough
        if self._dob and not self._bq0 < 1.0:
            raise ValueError("Q section has b0 >= 1: the DOB loop has no solution")
        self.tau_ref = 0.0                   # last tau_ref [N]
        self.dhat = 0.0                      # last disturbance estimate [N m]

    # Built from a design or a gain file by synth.deploy.controllers (this module imports
    # nothing from synth, so that it can be ported as is).

    @property
    def state(self) -> array:
        """The filter states, two per section in the order of SECTIONS (the live array:
        writing to it sets the state, e.g. to probe the step map)."""
        return self._z

    @property
    def coefficients(self) -> array:
        """The section coefficients b0, b1, b2, a1, a2 per section, in the order of SECTIONS."""
        return self._coef

    def reset(self) -> None:
        """Zero every filter state."""
        for i in range(len(self._z)):
            self._z[i] = 0.0
        self.tau_ref = 0.0
        self.dhat = 0.0

    def step(self, tau_s: float, omega_m: float, theta_l: float, omega_l: float) -> float:
        """One sample: measurements in, motor torque command u [N m] out."""
        c, z = self._coef, self._z
        tau_ref = self.K_imp * theta_l + self.B_imp * omega_l
        v = _sos(c, z, _C, tau_ref - tau_s) + _sos(c, z, _CFF, tau_ref)
        self.tau_ref = tau_ref
        if not self._dob:
            return v
        p = _sos(c, z, _F, omega_m if self._dobm else tau_s)
        zq = z[2 * _Q]                       # Q(u)[k] = bq0 u[k] + zq
        u = (v - p + zq) / (1.0 - self._bq0)
        self.dhat = p - _sos(c, z, _Q, u)    # advances the Q state with the final u
        return u

    def state_space(self):
        """(A, B, C, D) of the difference equations, x = states of the sections in use (C,
        C_ff, and Q, F with a DOB), inputs (tau_s, omega_m, theta_l, omega_l), output u;
        obtained by probing :meth:`step` (linear in state and inputs).  Restores the state."""
        import numpy as np

        saved = array("d", self._z)
        saved_io = (self.tau_ref, self.dhat)
        n = len(self._z) if self._dob else 4
        A, B = np.zeros((n, n)), np.zeros((n, 4))
        C, D = np.zeros((1, n)), np.zeros((1, 4))
        for j in range(n + 4):
            for i in range(len(self._z)):
                self._z[i] = 1.0 if i == j else 0.0
            inp = [1.0 if j == n + k else 0.0 for k in range(4)]
            u = self.step(*inp)
            col = list(self._z)[:n]
            if j < n:
                A[:, j], C[0, j] = col, u
            else:
                B[:, j - n], D[0, j - n] = col, u
        self._z[:] = saved
        self.tau_ref, self.dhat = saved_io
        return A, B, C, D

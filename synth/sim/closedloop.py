"""Linear SEA + controller + environment models for simulation and coupled-stability analysis.

Two independent routes to the coupled dynamics (checked against each other in the tests):

* :func:`coupled_polynomial`: the characteristic polynomial of the SEA coupled to the
  environment ``Z_e = K_e/s + B_e`` on the load, from the generated port polynomials
  (``Z_s = n / (s Delta)``, :class:`synth.model.core.PortModel`).  The load equation
  ``J_l s w_l = -B_l w_l - tau_s - Z_e w_l`` gives ``(J_l s + B_l + Z_e + n/(s Delta)) w_l = 0``;
  multiplied by ``s Delta`` this is

      p(s) = (J_l s^2 + (B_l + B_e) s + K_e) Delta(s) + n(s).

  The impedance integrator ``K_imp/s`` and the environment spring ``K_e/s`` act on the
  same state (the load position), so one factor ``s`` is common and is *not* a pole:
  ``deg p = deg Delta + 2`` = the number of states of the loop (every controller mode,
  cancelled feedforward modes included, as in ``Delta``).
* :func:`closed_loop_matrix`: a state-space realisation written directly from the block
  equations of :mod:`synth.model.derive` (motor, spring, PD torque law on measured spring
  force rate and load acceleration, impedance law, DOB and C_ff filters in observable
  canonical form), with the environment as a linear mode of the plant.

Plant state ``z = [theta_m, omega_m, x_l, omega_l]`` (+ ``[x_h, v_h]`` for a hammer):
``tau_s = K (x_l + N theta_m)``; motor ``J_m w_m' = u - B_m w_m - N tau_s + d``; load
``J_l w_l' = tau_e - B_l w_l - tau_s``, ``tau_e`` the environment force on the load,
``x_l`` (load position) positive *into* the actuator, like ``omega_l``.

Exogenous inputs of the plant: ``w = [u, d, 1]`` (motor torque [N m], disturbance torque
[N m], and a constant 1 that carries the wall position).  Of the closed loop with the
continuous controller: ``[d, 1, x_ref]`` (``x_ref`` the impedance reference position, m).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from fractions import Fraction
from functools import lru_cache

import numpy as np

from ..certification.certify import routh_hurwitz
from ..model.blocks import port_numerator
from ..model.core import Design, Plant, PortModel, coefficient_forms, design_blocks
from ..model.plant_ss import CLAMP, FREE, Environment, plant_matrices, zoh  # noqa: F401 (re-exported)

# signal indices of the measurement vector y used by the continuous controller
Y_TAU_S, Y_DTAU_S, Y_W_M, Y_X_L, Y_W_L, Y_A_L = range(6)


# --- continuous controller ----------------------------------------------------------


def _obs_canonical(num_asc, den_asc):
    """Observable canonical (A, b, c, d) of a proper SISO num/den (ascending coefficients)."""
    den = np.asarray(den_asc, dtype=float)
    num = np.zeros(len(den))
    num[:len(num_asc)] = num_asc
    lead = den[-1]
    den, num = den / lead, num / lead
    n = len(den) - 1
    d = num[n]
    r = num[:n] - d * den[:n]
    A = np.zeros((n, n))
    for i in range(n):
        A[i, 0] = -den[n - 1 - i]
        if i + 1 < n:
            A[i, i + 1] = 1.0
    b = np.array([r[n - 1 - i] for i in range(n)])
    c = np.zeros(n); c[0] = 1.0
    return A, b, c, d


@dataclass(frozen=True)
class LinearController:
    """Continuous controller ``xc' = Ac xc + By y + Bu u``, ``u = Cu xc + Dy y``.

    ``y = [tau_s, dtau_s/dt, omega_m, x_l - x_ref, omega_l, domega_l/dt]``.
    The PD law differentiates the torque error exactly (``s tau_s = K (w_l + N w_m)``
    and ``s tau_ref = K_imp w_l + B_imp a_l``), which the continuous block diagram does.
    """

    Ac: np.ndarray
    By: np.ndarray
    Bu: np.ndarray
    Cu: np.ndarray
    Dy: np.ndarray

    @property
    def n_states(self) -> int:
        return self.Ac.shape[0]


def linear_controller(design: Design) -> LinearController:
    """State-space realisation of the controller of ``design`` from the block table
    (:func:`synth.model.core.design_blocks`): C_ff and the DOB filter in observable
    canonical form, the PD law on the exact torque-error rate."""
    g = design.gains
    b = design_blocks(design)
    (kp, kd), cd = b["C"]                 # C = g K_p + g K_d s (a PD law, den 1)
    if len(cd) != 1 or cd[0] != 1:
        raise ValueError("the continuous controller realises a PD law C (denominator 1)")
    ny = 6
    # tau_ref and its rate as rows over y
    tref = np.zeros(ny); tref[Y_X_L] = g.K_imp; tref[Y_W_L] = g.B_imp
    dtref = np.zeros(ny); dtref[Y_W_L] = g.K_imp; dtref[Y_A_L] = g.B_imp
    e = tref.copy(); e[Y_TAU_S] -= 1.0
    de = dtref.copy(); de[Y_DTAU_S] -= 1.0
    Dy = kp * e + kd * de                 # C (tau_ref - tau_s)
    blocks = []  # (A, By, Bu, Cu) contributions to u
    # feedforward f = C_ff tau_ref (added to u)
    num, den = b["C_ff"]
    if len(den) == 1 and len(num) == 1:   # a static gain (zero included)
        Dy = Dy + (num[0] / den[0]) * tref
    else:
        A, bb, c, d = _obs_canonical(num, den)
        blocks.append((A, np.outer(bb, tref), np.zeros(A.shape[0]), c)); Dy = Dy + d * tref
    # disturbance observer dhat = F y - Q u (subtracted from u): one filter, two inputs
    if b["Q"] is not None:
        A, b1, c, d1 = _obs_canonical(*b["F"])
        Aq, b2, _, _ = _obs_canonical(*b["Q"])
        if not np.allclose(A, Aq, rtol=1e-12, atol=0.0):
            raise ValueError("F = Q P^-1 must share the denominator of Q")
        yin = np.zeros(ny); yin[Y_W_M if b["dob_input"] == "omega_m" else Y_TAU_S] = 1.0
        blocks.append((A, np.outer(b1, yin), -b2, -c))  # x' = A x + b1 y - b2 u; u -= c x + d1 y
        Dy = Dy - d1 * yin
    nc = sum(bl[0].shape[0] for bl in blocks)
    Ac = np.zeros((nc, nc)); By = np.zeros((nc, ny)); Bu = np.zeros(nc); Cu = np.zeros(nc)
    i = 0
    for (A, by, bu, cu) in blocks:
        k = A.shape[0]
        Ac[i:i + k, i:i + k] = A
        By[i:i + k] = by
        Bu[i:i + k] = bu
        Cu[i:i + k] = cu
        i += k
    return LinearController(Ac, By, Bu, Cu, Dy)


def closed_loop(design: Design, env: Environment, extra_viscous: float = 0.0):
    """Continuous closed loop ``x' = A x + B v`` with ``x = [z, xc]``, ``v = [d, 1, x_ref]``.

    Returns ``A, B, out`` (output rows over ``x`` and ``v``, as in :func:`plant_matrices`,
    plus ``u``).
    """
    Ap, Bp, pout = plant_matrices(design.plant, env, extra_viscous)
    ctrl = linear_controller(design)
    n, nc = Ap.shape[0], ctrl.n_states
    # y = Yz z + Yw w  (w = [u, d, 1]); the rows of y do not depend on u (no feedthrough)
    Yz = np.zeros((6, n)); Yw = np.zeros((6, 3))
    Yz[Y_TAU_S] = pout["tau_s"][0]
    Yz[Y_DTAU_S] = pout["dtau_s"][0]
    Yz[Y_W_M, 1] = 1.0
    Yz[Y_X_L, 2] = 1.0
    Yz[Y_W_L, 3] = 1.0
    Yz[Y_A_L], Yw[Y_A_L] = pout["a_l"]
    if env.kind == "clamp":
        Yz[Y_W_L] = 0.0
    if abs(Yw[Y_A_L, 0]) > 0 or abs(Yw[Y_A_L, 1]) > 0:
        raise AssertionError("load acceleration must not depend on u or d")  # internal invariant
    # u = Cu xc + Dy (Yz z + Yw[:,2] * 1 - e_xl x_ref)
    e_ref = np.zeros(6); e_ref[Y_X_L] = -1.0
    u_z = ctrl.Dy @ Yz
    u_c = ctrl.Cu
    u_v = np.array([0.0, ctrl.Dy @ Yw[:, 2], ctrl.Dy @ e_ref])
    A = np.zeros((n + nc, n + nc)); B = np.zeros((n + nc, 3))
    # plant: z' = Ap z + Bp[:,0] u + Bp[:,1] d + Bp[:,2] 1
    A[:n, :n] = Ap + np.outer(Bp[:, 0], u_z)
    A[:n, n:] = np.outer(Bp[:, 0], u_c)
    B[:n, 0] = Bp[:, 1]
    B[:n, 1] = Bp[:, 2] + Bp[:, 0] * u_v[1]
    B[:n, 2] = Bp[:, 0] * u_v[2]
    # controller: xc' = Ac xc + By y + Bu u
    A[n:, :n] = ctrl.By @ Yz + np.outer(ctrl.Bu, u_z)
    A[n:, n:] = ctrl.Ac + np.outer(ctrl.Bu, u_c)
    B[n:, 1] = ctrl.By @ Yw[:, 2] + ctrl.Bu * u_v[1]
    B[n:, 2] = ctrl.By @ e_ref + ctrl.Bu * u_v[2]
    out = {}
    for name, (rz, rw) in pout.items():
        # rw over [u, d, 1] -> over [d, 1, x_ref]; u is a state combination here
        row_x = np.concatenate([rz + rw[0] * u_z, rw[0] * u_c])
        row_v = np.array([rw[1], rw[2] + rw[0] * u_v[1], rw[0] * u_v[2]])
        out[name] = (row_x, row_v)
    out["u"] = (np.concatenate([u_z, u_c]), u_v)
    # state jump per unit impulse of u (the PD derivative of a reference step is an impulse)
    out["u_impulse"] = np.concatenate([Bp[:, 0], ctrl.Bu])
    # impulse of u per unit step of x_ref: -(g K_d) * d tau_ref / d x_l
    out["ref_impulse"] = -design_blocks(design)["C"][0][1] * design.gains.K_imp
    return A, B, out


def closed_loop_matrix(design: Design, stiffness: float, damping: float = 0.0,
                       mass: float = 0.0) -> np.ndarray:
    """State matrix of the SEA + continuous controller + bilateral wall (K_e, B_e) at x = 0,
    with ``mass`` [kg] rigidly attached to the load."""
    env = Environment("wall", stiffness, damping, 0.0) if stiffness > 0 or damping > 0 else FREE
    if mass:
        design = replace(design, plant=replace(design.plant, J_l=design.plant.J_l + mass))
    return closed_loop(design, env)[0]


# --- characteristic polynomial and exact verdict --------------------------------------


def design_forms(design: Design, exact: bool = False) -> dict:
    """The generated coefficient forms of ``design`` (independent of K_imp and B_imp)."""
    g = design.gains
    return coefficient_forms(design.plant, design.structure, g.K_p, g.K_d, g.w_q, g.q_damping,
                             exact=exact)


def coupled_polynomial(design: Design, stiffness: float, damping: float = 0.0,
                       exact: bool = False, forms: dict | None = None, mass: float = 0.0):
    """Ascending coefficients of p(s) = ((J_l+m_e) s^2 + (B_l+B_e) s + K_e) Delta + n.

    The environment ``Z_e = m_e s + B_e + K_e/s`` (``mass`` m_e [kg] rigidly attached to
    the load, default 0: a spring-damper wall).
    ``forms``: precomputed :func:`design_forms` of the same design and exactness (they do
    not depend on K_imp, B_imp or the environment, so loops over those reuse them).
    """
    g, p = design.gains, design.plant
    f = forms if forms is not None else design_forms(design, exact)
    cv = (lambda v: Fraction(v)) if exact else float
    zero = cv(0)
    delta = list(f["Delta"])
    nw, nr = list(f["N_w"]), list(f["N_ref"])
    K_imp, B_imp = cv(g.K_imp), cv(g.B_imp)
    n = port_numerator(nw, nr, K_imp, B_imp)
    load = [cv(stiffness), cv(p.B_l) + cv(damping), cv(p.J_l) + cv(mass)]
    out = [zero] * (len(delta) + 2)
    for i, a in enumerate(load):
        for j, b in enumerate(delta):
            out[i + j] += a * b
    for i, c in enumerate(n):
        out[i] += c
    while len(out) > 1 and out[-1] == 0:
        out.pop()
    return out


@dataclass(frozen=True)
class CoupledStability:
    """Coupled stability of a design against one linear environment (continuous time)."""

    stable: bool                 # exact Routh verdict on p(s) (rational arithmetic)
    abscissa: float              # max Re of the roots of p [1/s] (numerical)
    omega_dominant: float        # |Im| of the rightmost root [rad/s]
    stiffness: float
    damping: float

    def to_dict(self) -> dict:
        return {"stable": self.stable, "abscissa": self.abscissa,
                "omega_dominant": self.omega_dominant, "stiffness": self.stiffness,
                "damping": self.damping}


def poles(design: Design, stiffness: float, damping: float = 0.0, forms: dict | None = None,
          mass: float = 0.0) -> np.ndarray:
    """Roots of the coupled polynomial (numerical; s scaled to its natural size first)."""
    c = np.array(coupled_polynomial(design, stiffness, damping, forms=forms, mass=mass), dtype=float)
    # scale s = sigma t so that the coefficients are balanced (the companion matrix of the
    # raw coefficients spans > 100 decades); sigma from the geometric mean of the roots.
    deg = len(c) - 1
    sigma = (abs(c[0]) / abs(c[-1])) ** (1.0 / deg) if c[0] != 0 else 1.0
    cs = c * sigma ** np.arange(deg + 1)
    r = np.roots(cs[::-1] / np.max(np.abs(cs)))
    return r * sigma


def coupled_stability(design: Design, stiffness: float, damping: float = 0.0, *,
                      exact_forms: dict | None = None, float_forms: dict | None = None,
                      mass: float = 0.0) -> CoupledStability:
    """Exact (Routh on the rational coefficients) coupled stability with
    Z_e = m_e s + B_e + K_e/s.

    ``exact_forms`` / ``float_forms``: precomputed :func:`design_forms` (exact / float).
    """
    exact = coupled_polynomial(design, stiffness, damping, exact=True, forms=exact_forms, mass=mass)
    stable = routh_hurwitz(exact)
    r = poles(design, stiffness, damping, forms=float_forms, mass=mass)
    i = int(np.argmax(r.real))
    return CoupledStability(stable=stable, abscissa=float(r[i].real),
                            omega_dominant=float(abs(r[i].imag)), stiffness=float(stiffness),
                            damping=float(damping))


def port_model(design: Design) -> PortModel:
    return PortModel.from_design(design)


__all__ = ["Environment", "FREE", "CLAMP", "plant_matrices", "LinearController",
           "linear_controller", "closed_loop", "closed_loop_matrix", "coupled_polynomial",
           "coupled_stability", "CoupledStability", "poles", "design_forms"]


# --- sampled-data loop (discrete runtime controller, ZOH, delay) ----------------------


def controller_state_space(ctrl):
    """Exact ``(Ac, Bc, Cc, Dc)`` of a linear runtime controller, by probing its step map.

    ``ctrl`` is a :class:`synth.deploy.runtime.Controller`; its own
    :meth:`~synth.deploy.runtime.Controller.state_space` probes the states of the sections
    in use only (C and C_ff without a DOB: the unused Q and F states are not part of the
    loop and would add spurious eigenvalues at z = 1).  ``x+ = Ac x + Bc y``,
    ``u = Cc x + Dc y`` with ``y = [tau_s, omega_m, theta_l, omega_l]``; ``Cc`` and ``Dc``
    are vectors.  The controller's state is restored.
    """
    if not callable(getattr(ctrl, "state_space", None)):
        raise TypeError("controller_state_space needs a synth.deploy.runtime.Controller")
    Ac, Bc, Cc, Dc = ctrl.state_space()
    return Ac, Bc, Cc[0], Dc[0]


@lru_cache(maxsize=64)
def _sampled_plant(plant: Plant, stiffness: float, damping: float, T: float):
    """ZOH sampling of SEA + bilateral wall (cached: a validation grid reuses few walls)."""
    env = Environment("wall", stiffness, damping, 0.0) if stiffness > 0 or damping > 0 else FREE
    Ap, Bp, out = plant_matrices(plant, env)
    n = Ap.shape[0]
    Ad, Bd = zoh(Ap, Bp[:, :1], T)
    Cy = np.zeros((4, n))
    Cy[0] = out["tau_s"][0]
    Cy[1, 1] = Cy[2, 2] = Cy[3, 3] = 1.0
    return Ad, Bd[:, 0], Cy


def sampled_coupled_poles(design: Design, ctrl, stiffness: float, damping: float = 0.0,
                          delay_samples: int = 1, mass: float = 0.0) -> np.ndarray:
    """Eigenvalues (z-plane) of SEA + bilateral wall (ZOH-sampled exactly) + the discrete
    runtime controller ``ctrl`` + ``delay_samples`` samples of computation delay.

    The sampling instants see ``y = [tau_s, omega_m, x_l, omega_l]``; ``u[k]`` reaches the
    motor at sample ``k + delay_samples`` and is held for one period.  Stable iff every
    |eigenvalue| < 1.
    """
    plant = replace(design.plant, J_l=design.plant.J_l + mass) if mass else design.plant
    Phi, Gam, Cy = _sampled_plant(plant, float(stiffness), float(damping),
                                  1.0 / float(ctrl.sample_rate_hz))
    n = Phi.shape[0]
    Ac, Bc, Cc, Dc = controller_state_space(ctrl)
    nc, d = Ac.shape[0], int(delay_samples)
    N = n + nc + d
    A = np.zeros((N, N))
    # controller output u[k] = Cc xc + Dc Cy zp
    u_row = np.concatenate([Dc @ Cy, Cc, np.zeros(d)])
    A[:n, :n] = Phi
    A[n:n + nc, :n] = Bc @ Cy
    A[n:n + nc, n:n + nc] = Ac
    if d == 0:
        A[:n] += np.outer(Gam, u_row)
    else:
        A[:n, n + nc + d - 1] = Gam          # the oldest queued command is applied now
        A[n + nc] = u_row                    # queue: q0[k+1] = u[k], q_i[k+1] = q_{i-1}[k]
        for i in range(1, d):
            A[n + nc + i, n + nc + i - 1] = 1.0
    return np.linalg.eigvals(A)

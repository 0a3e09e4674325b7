"""The plant's state space in spring coordinates, with the load's environment.

State ``z = [theta_m, omega_m, x_l, w_l, (x_h, v_h)]`` (motor angle and velocity, load
position and velocity, and a hammer's when there is one); inputs ``w = [u, d, 1]`` (motor
torque, motor-side disturbance, a constant for wall offsets).  Used by the closed-loop
simulation (:mod:`synth.sim.closedloop`) and the sampled-data certificate
(:mod:`synth.deploy.sampled_exact`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .core import Plant

@dataclass(frozen=True)
class Environment:
    """The environment seen by the load, in one contact mode.

    ``kind``: ``free`` (tau_e = 0), ``wall`` (tau_e = K_e (x_w - x_l) - B_e w_l: a wall on
    the far side of the load, at position ``x_w``), ``clamp`` (load held at rest), or
    ``hammer`` (a free mass ``m_h`` [kg]; in contact tau_e = K_e (x_h - x_l) + B_e (v_h - w_l),
    and ``-tau_e`` acts on the hammer).  Stiffness [N/m], damping [N s/m].
    """

    kind: str = "free"
    stiffness: float = 0.0
    damping: float = 0.0
    position: float = 0.0
    mass: float = 0.0

    @property
    def n_states(self) -> int:
        return 2 if self.kind == "hammer" else 0


FREE = Environment("free")
CLAMP = Environment("clamp")


def plant_matrices(plant: Plant, env: Environment, extra_viscous: float = 0.0):
    """``z' = A z + B w`` with ``w = [u, d, 1]``; plus output rows.

    Returns ``A, B, out`` where ``out`` maps names to ``(row_z, row_w)`` with
    signal = row_z @ z + row_w @ w for ``tau_s``, ``tau_e``, ``dtau_s`` and ``a_l``.
    ``extra_viscous`` [N m s/rad] is unmodelled motor viscous friction (a disturbance).
    """
    p = plant
    n = 4 + env.n_states
    A = np.zeros((n, n))
    B = np.zeros((n, 3))
    tau_s = np.zeros(n); tau_s[2] = p.K; tau_s[0] = p.K * p.N
    dtau_s = np.zeros(n); dtau_s[3] = p.K; dtau_s[1] = p.K * p.N
    te_z, te_w = np.zeros(n), np.zeros(3)
    if env.kind == "wall":
        te_z[2] = -env.stiffness; te_z[3] = -env.damping; te_w[2] = env.stiffness * env.position
    elif env.kind == "hammer":
        te_z[4] = env.stiffness; te_z[2] = -env.stiffness
        te_z[5] = env.damping; te_z[3] = -env.damping
    elif env.kind not in ("free", "clamp"):
        raise ValueError(f"unknown environment kind {env.kind!r}")
    # motor
    A[0, 1] = 1.0
    A[1, :] += -p.N * tau_s / p.J_m
    A[1, 1] += -(p.B_m + extra_viscous) / p.J_m
    B[1, 0] = 1.0 / p.J_m
    B[1, 1] = 1.0 / p.J_m
    a_l_z = np.zeros(n); a_l_w = np.zeros(3)
    if env.kind == "clamp":
        te_z = tau_s.copy(); te_z[3] += p.B_l  # the reaction that holds the load
    else:
        A[2, 3] = 1.0
        a_l_z = (te_z - tau_s) / p.J_l
        a_l_z[3] -= p.B_l / p.J_l
        a_l_w = te_w / p.J_l
        A[3, :] = a_l_z
        B[3, :] = a_l_w
    if env.kind == "hammer":
        A[4, 5] = 1.0
        A[5, :] = -te_z / env.mass
        B[5, :] = -te_w / env.mass
    out = {"tau_s": (tau_s, np.zeros(3)), "tau_e": (te_z, te_w),
           "dtau_s": (dtau_s, np.zeros(3)), "a_l": (a_l_z, a_l_w)}
    return A, B, out




def zoh(A, B, T: float):
    """Exact zero-order-hold discretisation ``(Ad, Bd)`` of ``x' = A x + B u`` over ``T``
    [s]: the exponential of the block matrix ``[[A, B], [0, 0]] T``, built and exponentiated
    (:func:`scipy.linalg.expm`) exactly as :func:`scipy.signal.cont2discrete` does with
    ``method="zoh"`` (bit-identical, tests/test_discrete.py; scipy.signal itself is not
    imported: it costs about 1-2 s of start-up).  The one ZOH of synth: the simulation, the
    closed-loop poles and the discrete checks all sample the plant through it."""
    from scipy.linalg import expm

    A = np.atleast_2d(np.asarray(A, dtype=float))
    vector = np.ndim(B) == 1                 # one input given as a vector: Bd is a vector too
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    n, m = B.shape
    em = np.vstack((np.hstack((A, B)), np.zeros((m, n + m))))
    ms = expm(T * em)[:n, :]
    Ad, Bd = ms[:, :n], ms[:, n:]
    return np.ascontiguousarray(Ad), np.ascontiguousarray(Bd[:, 0] if vector else Bd)

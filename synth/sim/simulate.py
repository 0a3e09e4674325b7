"""Time-domain simulation of the SEA with the discrete runtime controller (``docs/simulation.md``).

Plant (signs of :mod:`synth.model.derive`): motor ``J_m w_m' = u - B_m w_m - N tau_s + d``,
spring ``tau_s = K (x_l + N theta_m)``, load ``J_l w_l' = tau_e - B_l w_l - tau_s`` with the
load position ``x_l`` and velocity ``w_l`` positive into the actuator and ``tau_e`` the
environment force on the load (:mod:`synth.sim.closedloop` has the matrices).

Integration.  Between two control samples the motor torque is held (zero-order hold).
Each sample period is cut into ``substeps`` equal substeps; in each, the contact mode
(wall or hammer in contact or not) and the Coulomb friction torque are fixed from the
state at the substep's start, and the then-linear plant is advanced *exactly* by its
matrix exponential (zero-order-hold discretisation of ``[A B; 0 0]``, cached per mode).
So the only integration error is the timing of contact/friction switches (at most one
substep, 0.1 ms at 1 kHz and the default 10 substeps); no stiffness limit applies.

Controller.  ``runtime``: :class:`synth.deploy.runtime.Controller` (the deployed difference
equations) called once per sample with ``(tau_s, omega_m, theta_l - x_ref, omega_l)``
measured at the sample instant; its output reaches the motor ``delay_samples`` samples
later and is held for one sample.  ``continuous``: the ideal continuous controller
(:func:`synth.sim.closedloop.linear_controller`) integrated exactly with the plant.

The impedance reference is a position ``x_ref`` (``tau_ref = K_imp (x_l - x_ref) + B_imp w_l``):
a reference step is a step of ``x_ref``, fed to the runtime controller as a shifted
``theta_l``.

Passivity observer (Hannaford & Ryu 2002): ``E_load(t) = int tau_e w_l dt`` (energy
into the SEA at the load port) and ``E_spring(t) = int tau_s w_l dt`` (at the spring
port), by the trapezoidal rule on the substep grid.  Starting from rest, a port that is
passive has ``E(t) >= 0`` for all t.

Stability detector: :mod:`synth.sim.detector`; the figure: :mod:`synth.sim.plots`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import io
import math

import numpy as np

from .closedloop import Environment, FREE, CLAMP, closed_loop, plant_matrices
from .detector import Verdict, detect
from ..errors import SpecError, SynthError
from ..model.core import Design
from ..model.plant_ss import zoh
from ..spec.simulation import SimulationSpec, parse_simulation


class SimulationError(SynthError):
    """A simulation cannot be set up (bad scenario for this design, ...)."""


# --- exact discretisation per mode --------------------------------------------------

@dataclass
class _Mode:
    Ad: np.ndarray
    Bd: np.ndarray
    Ah: np.ndarray     # half-substep transition (Simpson midpoint of the energy integrals)
    Bh: np.ndarray
    O: np.ndarray      # outputs [tau_s, tau_e, u] over the state
    Ow: np.ndarray     # ... over the inputs


# --- scenario setup -----------------------------------------------------------------

@dataclass(frozen=True)
class Scenario:
    """Environment modes and reference of one scenario (built by :func:`build_scenario`)."""

    name: str
    contact: Environment | None     # environment in contact (None: never)
    free: Environment               # environment out of contact
    unilateral: bool
    x0: tuple                       # initial plant state [theta_m, w_m, x_l, w_l (, x_h, v_h)]
    x_ref_before: float
    x_ref_after: float
    step_time: float
    wall_position: float | None
    force_scale: float              # [N] a priori size of the forces (detector thresholds)


def build_scenario(design: Design, sim: SimulationSpec, name: str | None = None) -> Scenario:
    name = name or sim.scenario
    g, p = design.gains, design.plant
    if name == "collision":
        c = sim.collision
        xw = -c.gap_m
        wall = Environment("wall", c.wall_stiffness_N_per_m, c.wall_damping_Ns_per_m, xw)
        scale = max(g.K_imp * (c.gap_m + c.depth_m), 1e-3)
        return Scenario(name, wall, FREE, c.unilateral, (0.0, 0.0, 0.0, 0.0), 0.0,
                        -(c.gap_m + c.depth_m), c.step_time_s, xw, scale)
    if name == "hammer":
        h = sim.hammer
        env = Environment("hammer", h.contact_stiffness_N_per_m, h.contact_damping_Ns_per_m,
                          0.0, h.mass_kg)
        free = Environment("hammer", 0.0, 0.0, 0.0, h.mass_kg)
        m_red = h.mass_kg * p.J_l / (h.mass_kg + p.J_l)
        scale = h.velocity_m_per_s * math.sqrt(h.contact_stiffness_N_per_m * m_red)
        x_h0 = -h.velocity_m_per_s * h.impact_time_s
        return Scenario(name, env, free, True, (0.0, 0.0, 0.0, 0.0, x_h0, h.velocity_m_per_s),
                        0.0, 0.0, 0.0, None, scale)
    if name == "fixed_load":
        f = sim.fixed_load
        if g.K_imp <= 0:
            raise SimulationError("fixed_load: needs K_imp > 0 (the torque step is a step of "
                                  "the impedance reference position)")
        return Scenario(name, None, CLAMP, False, (0.0, 0.0, 0.0, 0.0), 0.0,
                        -f.torque_step_N / g.K_imp, f.step_time_s, None, abs(f.torque_step_N))
    raise SimulationError(f"unknown scenario {name!r}")


# --- result ------------------------------------------------------------------------

@dataclass
class SimResult:
    scenario: str
    design: Design
    controller: str
    sample_rate_hz: float
    delay_samples: int
    substeps: int
    t: np.ndarray               # substep grid [s]
    series: dict                # name -> array on t
    verdict: Verdict
    energy: dict                # {"load": array, "spring": array} [J] on t
    energy_tolerance: float
    metrics: dict = field(default_factory=dict)
    wall_position: float | None = None
    wall_unilateral: bool = True
    work: dict = field(default_factory=dict)   # motor, disturbance, dissipated, balance_residual

    @property
    def energy_test_valid(self) -> bool:
        """E < 0 is a passivity violation only if nothing but the environment supplies
        energy: the reference is constant and there is no step disturbance torque
        (Coulomb and viscous friction only dissipate)."""
        return self.reference_constant and not self.disturbance_source

    disturbance_source: bool = False

    @property
    def reference_constant(self) -> bool:
        """True if x_ref never changed: only then is E < 0 a passivity violation (a
        reference step makes the actuator a source of energy)."""
        return bool(np.all(self.series["x_ref"] == self.series["x_ref"][0]))

    @property
    def energy_min(self) -> dict:
        return {k: float(np.min(v)) for k, v in self.energy.items()}

    def __repr__(self) -> str:
        rate = (f" at {self.sample_rate_hz:g} Hz, {self.delay_samples} sample(s) delay"
                if self.sample_rate_hz else "")
        e = ", ".join(f"{k} {v:.3g} J" for k, v in self.energy_min.items())
        return (f"SimResult({self.scenario}, {self.design.structure.label}, {self.controller} "
                f"controller{rate}: {self.verdict.kind}, {float(self.t[-1]):g} s; least energy "
                f"into the SEA: {e})")

    @property
    def passivity_violated(self) -> dict:
        return {k: bool(np.min(v) < -self.energy_tolerance) for k, v in self.energy.items()}

    def to_dict(self) -> dict:
        g = self.design.gains
        return {
            "scenario": self.scenario,
            "stable": self.verdict.stable,
            "peak_force": self.metrics.get("peak_force"),
            "energy_min": self.energy_min,
            "energy_negative": self.passivity_violated,
            "energy_test_valid": self.energy_test_valid,
            "energy_tolerance_J": self.energy_tolerance,
            "verdict": self.verdict.to_dict(),
            "metrics": self.metrics,
            "controller": self.controller,
            "sample_rate_hz": self.sample_rate_hz,
            "delay_samples": self.delay_samples,
            "substeps": self.substeps,
            "structure": self.design.structure.label,
            "gains": {"K_p": g.K_p, "K_d": g.K_d, "f_dob_hz": g.f_dob_hz, "K_imp": g.K_imp,
                      "B_imp": g.B_imp, "q_damping": g.q_damping},
        }

    def columns(self) -> dict:
        """name -> array on ``t``: the time series of ``--out`` (``t`` first)."""
        return {"t": self.t, **self.series, "energy_load": self.energy["load"],
                "energy_spring": self.energy["spring"]}

    def npz_bytes(self) -> bytes:
        """The time series as a compressed ``.npz`` archive, in memory."""
        buf = io.BytesIO()
        np.savez_compressed(buf, **self.columns())
        return buf.getvalue()

    def csv_bytes(self) -> bytes:
        """The time series as CSV (header line of column names), in memory."""
        cols = self.columns()
        buf = io.BytesIO()
        np.savetxt(buf, np.column_stack(list(cols.values())), delimiter=",",
                   header=",".join(cols), comments="")
        return buf.getvalue()

    def save_npz(self, path, force: bool = False) -> None:
        """Write :meth:`npz_bytes` to ``path`` through :func:`synth.deploy.writer.write_atomic`."""
        from ..deploy.writer import write_atomic
        write_atomic(path, self.npz_bytes(), force)


# --- limits of a run ----------------------------------------------------------------

#: Memory a run may ask for [bytes]: the substep grid (duration x rate x substeps points)
#: times :data:`CHANNELS` float64 arrays (the recorded states and outputs, the energy
#: integrals, the copies made at the end).
MEMORY_BUDGET_BYTES = 2_000_000_000
CHANNELS = 36
#: Control samples the detector's tail must hold (its two halves are compared).
MIN_TAIL_SAMPLES = 20


def _event(sim: SimulationSpec, scenario: str):
    """(time [s], field name) of the event that excites the scenario."""
    if scenario == "collision":
        return sim.collision.step_time_s, "simulation.collision.step_time_s"
    if scenario == "hammer":
        return sim.hammer.impact_time_s, "simulation.hammer.impact_time_s"
    return sim.fixed_load.step_time_s, "simulation.fixed_load.step_time_s"


def check_run(sim: SimulationSpec, sample_rate_hz: float, scenario: str, *,
              duration_field: str = "simulation.duration_s",
              rate_field: str = "the sample rate",
              substeps_field: str = "simulation.substeps",
              substeps: int | None = None, duration_s: float | None = None,
              event: tuple | None = None, disturbance: bool = True) -> None:
    """Refuse a vacuous or oversized run before anything is allocated.

    Vacuous: the scenario's event (reference step, hammer impact) or a disturbance step at
    or after the end of the run, the detector's tail (the part of the run it judges, see
    :func:`synth.sim.detector.detect`) starting before the event, or that tail holding
    fewer than :data:`MIN_TAIL_SAMPLES` control samples: such a run would be given a
    verdict ("stable", peak force 0) for a response it never simulated.
    Oversized: the estimated memory (grid points x :data:`CHANNELS` x 8 bytes) above
    :data:`MEMORY_BUDGET_BYTES`.  The ``*_field`` names go into the messages; ``substeps``,
    ``duration_s`` and ``event`` (time, name) override the spec's (validation runs);
    ``disturbance=False`` for runs that drop the disturbance.

    Raises
    ------
    synth.errors.SpecError
        One line naming the fields.
    """
    dur = sim.duration_s if duration_s is None else duration_s
    nsub = sim.substeps if substeps is None else substeps
    fs = float(sample_rate_hz)
    t_ev, ev_field = event if event is not None else _event(sim, scenario)
    if t_ev >= dur:
        raise SpecError(f"{ev_field}: {t_ev:g} s is not before the end of the run "
                        f"({duration_field} = {dur:g} s): the run would never see it")
    dist = sim.disturbance
    if disturbance and dist.step_Nm != 0.0 and dist.step_time_s >= dur:
        raise SpecError(f"simulation.disturbance.step_time_s: {dist.step_time_s:g} s is not "
                        f"before the end of the run ({duration_field} = {dur:g} s)")
    det = sim.detector
    tail = min(max(det.tail_fraction * dur, det.min_tail_s), 0.5 * dur)   # as detect() does
    if dur - tail < t_ev:
        raise SpecError(f"{duration_field}: {dur:g} s: the stability detector judges the last "
                        f"{tail:.3g} s of the run, which begin before {ev_field} = {t_ev:g} s; "
                        f"lengthen the run (to {2 * t_ev:g} s or more)")
    if tail * fs < MIN_TAIL_SAMPLES:
        raise SpecError(f"{duration_field}: {dur:g} s: the stability detector's last {tail:.3g} s "
                        f"hold {tail * fs:.3g} control samples at {fs:g} Hz ({rate_field}); it "
                        f"needs at least {MIN_TAIL_SAMPLES}")
    points = dur * fs * nsub + 1
    need_bytes = points * CHANNELS * 8
    if need_bytes > MEMORY_BUDGET_BYTES:
        raise SpecError(f"{duration_field} x {rate_field} x {substeps_field}: {dur:g} s x "
                        f"{fs:g} Hz x {nsub} = {points:.3g} grid points would need about "
                        f"{need_bytes / 1e9:.3g} GB, over the {MEMORY_BUDGET_BYTES / 1e9:.3g} GB "
                        f"budget of a run; shorten the run or use fewer substeps")


# --- the simulation loop ----------------------------------------------------------

def simulate(design: Design, sim=None, *, scenario: str | None = None, controller=None,
             sample_rate_hz: float | None = None, delay_samples: int | None = None,
             rate_field: str = "the sample rate") -> SimResult:
    """Simulate ``design`` in one scenario of the ``simulation:`` spec ``sim``.

    Parameters
    ----------
    design : Design
        The design (plant, structure, gains).
    sim : SimulationSpec or dict, optional
        The ``simulation:`` section (``docs/simulation.md``); None: its defaults.
    scenario : str, optional
        Overrides ``sim.scenario`` (``collision``, ``hammer`` or ``fixed_load``).
    controller : object or False, optional
        An object with ``step(tau_s, omega_m, theta_l, omega_l) -> u`` and ``reset()``
        (e.g. :class:`synth.deploy.runtime.Controller`); default: built from ``design`` at
        ``sample_rate_hz`` unless ``sim.controller`` is ``continuous``.  False simulates
        the bare mechanics (u = 0).
    sample_rate_hz : float, optional
        Controller rate [Hz]; default ``sim.sample_rate_hz``, else 1 kHz.
    delay_samples : int, optional
        Computation delay [samples]; default ``sim.delay_samples``, else 1.
    rate_field : str
        How the sample rate is named in the messages of :func:`check_run`.

    Returns
    -------
    SimResult
        Time series, the detector's verdict and the passivity-observer energies of both
        ports (Hannaford & Ryu 2002).

    Raises
    ------
    SpecError
        A vacuous or oversized run (:func:`check_run`).
    """
    sim = parse_simulation(sim)
    sc = build_scenario(design, sim, scenario)
    mode_name, controller, fs, delay = _controller_for(
        design, sim, sc, controller, sample_rate_hz, delay_samples, rate_field)
    h = 1.0 / fs / sim.substeps
    modes, jump = _modes(design, sc, sim.disturbance.viscous_Nms_per_rad, mode_name, h)
    if controller not in (None, False):
        controller.reset()
    t, rec, en, diverged = _integrate(design, sc, sim, modes, jump, controller, mode_name,
                                      fs, delay)
    return _result(design, sc, sim, mode_name, fs, delay, t, rec, en, diverged)


def _controller_for(design, sim, sc, controller, sample_rate_hz, delay_samples, rate_field):
    """(mode, controller, rate, delay) of a run, the run checked (:func:`check_run`)."""
    fs = sample_rate_hz or sim.sample_rate_hz or getattr(controller, "sample_rate_hz", None) or 1000.0
    delay = delay_samples if delay_samples is not None else (
        sim.delay_samples if sim.delay_samples is not None else 1)
    mode_name = "continuous" if (controller is None and sim.controller == "continuous") else (
        "none" if controller is False else "runtime")
    if mode_name != "runtime":
        check_run(sim, fs, sc.name, rate_field=rate_field)
    if mode_name == "runtime" and controller is None:
        from ..deploy.controllers import controller_from_design
        controller = controller_from_design(design, sample_rate_hz=fs, delay_samples=delay)
    if mode_name == "runtime":
        fs = float(getattr(controller, "sample_rate_hz", fs))
        check_run(sim, fs, sc.name, rate_field=rate_field)
    return mode_name, controller, fs, delay


def _modes(design, sc, viscous, mode_name, h):
    """The exactly discretised linear dynamics of each contact mode, and the state jump of
    a reference step (continuous controller only)."""
    modes = {}
    jump = None
    for contact, env in {False: sc.free, True: sc.contact}.items():
        if env is None:
            continue
        if mode_name == "continuous":
            A, B, out = closed_loop(design, env, viscous)
            # inputs [d, 1, x_ref]
            O = np.vstack([out["tau_s"][0], out["tau_e"][0], out["u"][0]])
            Ow = np.vstack([out["tau_s"][1], out["tau_e"][1], out["u"][1]])
            jump = out["u_impulse"] * out["ref_impulse"]
        else:
            A, B, out = plant_matrices(design.plant, env, viscous)
            # inputs [u, d, 1]
            O = np.vstack([out["tau_s"][0], out["tau_e"][0], np.zeros(A.shape[0])])
            Ow = np.vstack([out["tau_s"][1], out["tau_e"][1], [1.0, 0.0, 0.0]])
        Ad, Bd = zoh(A, B, h)
        Ah, Bh = zoh(A, B, 0.5 * h)
        mo = _Mode(Ad, Bd, Ah, Bh, O, Ow)
        # one matrix-vector product per substep gives z1, zm and the outputs at z0, zm, z1
        mo.G = np.vstack([np.hstack([Ad, Bd]), np.hstack([Ah, Bh]), np.hstack([O, Ow]),
                          np.hstack([O @ Ah, O @ Bh + Ow]), np.hstack([O @ Ad, O @ Bd + Ow])])
        modes[contact] = mo
    return modes, jump


def _integrate(design, sc, sim, modes, jump, controller, mode_name, fs, delay):
    """Run the sampled loop; returns (t, record columns, energy integrals, diverged)."""
    p = design.plant
    dist = sim.disturbance
    T = 1.0 / fs
    nsub = sim.substeps
    h = T / nsub
    n_samples = int(round(sim.duration_s * fs))
    nz = modes[False].Ad.shape[0]
    n_t = n_samples * nsub + 1
    hammer = sc.contact is not None and sc.contact.kind == "hammer"
    # one row per grid point: theta_m w_m x_l w_l tau_s tau_e u d x_ref contact (x_h)
    cols = ["theta_m", "w_m", "x_l", "w_l", "tau_s", "tau_e", "u", "d", "x_ref", "contact"]
    if hammer:
        cols.append("x_h")
    R = np.zeros((n_t, len(cols)))
    # energy integrals (Simpson per substep on the exact midpoint state): load port,
    # spring port, motor work int u w_m, disturbance work int d w_m, viscous dissipation
    en = np.zeros((n_t, 5))
    b_m_tot = p.B_m + dist.viscous_Nms_per_rad
    B_l = p.B_l
    u_queue = [0.0] * delay
    diverged = False
    lim = sim.detector.divergence_factor * sc.force_scale
    Ks, KN = p.K, p.K * p.N
    env = sc.contact
    kind = env.kind if env is not None else None
    unilateral = sc.unilateral
    xv = np.zeros(nz + 3)
    xv[:len(sc.x0)] = sc.x0
    i = 0
    xr_prev = sc.x_ref_before
    u_apply = 0.0
    cstep, ctime, coul, band = dist.step_Nm, dist.step_time_s, dist.coulomb_Nm, dist.coulomb_band_rad_per_s
    h6 = h / 6.0
    o1 = None
    for k in range(n_samples):
        tk = k * T
        xr = sc.x_ref_after if tk >= sc.step_time else sc.x_ref_before
        if jump is not None and k > 0 and xr != xr_prev:
            xv[:nz] += jump * (xr - xr_prev)   # the impulse of K_d s tau_ref at a reference step
        xr_prev = xr
        if mode_name == "runtime":
            tau_s_meas = Ks * xv[2] + KN * xv[0]
            u_queue.append(controller.step(tau_s_meas, xv[1], xv[2] - xr, xv[3]))
            u_apply = u_queue.pop(0)
        for j in range(nsub):
            if kind is None:
                contact = False
            elif kind == "wall":
                pen = env.position - xv[2]
                contact = (not unilateral) or (pen > 0.0 and env.stiffness * pen - env.damping * xv[3] > 0.0)
            else:
                pen = xv[4] - xv[2]
                contact = pen > 0.0 and env.stiffness * pen + env.damping * (xv[5] - xv[3]) > 0.0
            m = modes[contact]
            dval = cstep if tk + j * h >= ctime else 0.0
            if coul > 0.0:
                dval -= coul * max(-1.0, min(1.0, xv[1] / band))
            if mode_name == "continuous":
                xv[nz], xv[nz + 1], xv[nz + 2] = dval, 1.0, xr
            else:
                xv[nz], xv[nz + 1], xv[nz + 2] = u_apply, dval, 1.0
            v = m.G @ xv
            z1, zm = v[:nz], v[nz:2 * nz]
            o0, om, o1 = v[2 * nz:2 * nz + 3], v[2 * nz + 3:2 * nz + 6], v[2 * nz + 6:]
            wl0, wm0, wlm, wmm, wl1, wm1 = xv[3], xv[1], zm[3], zm[1], z1[3], z1[1]
            row = R[i]
            row[:4] = xv[:4]
            row[4], row[5], row[6], row[7], row[8], row[9] = o0[0], o0[1], o0[2], dval, xr, contact
            if hammer:
                row[10] = xv[4]
            e0, e1 = en[i], en[i + 1]
            e1[0] = e0[0] + h6 * (o0[1] * wl0 + 4.0 * om[1] * wlm + o1[1] * wl1)
            e1[1] = e0[1] + h6 * (o0[0] * wl0 + 4.0 * om[0] * wlm + o1[0] * wl1)
            e1[2] = e0[2] + h6 * (o0[2] * wm0 + 4.0 * om[2] * wmm + o1[2] * wm1)
            e1[3] = e0[3] + h6 * dval * (wm0 + 4.0 * wmm + wm1)
            e1[4] = e0[4] + h6 * (B_l * (wl0 * wl0 + 4.0 * wlm * wlm + wl1 * wl1)
                                  + b_m_tot * (wm0 * wm0 + 4.0 * wmm * wmm + wm1 * wm1))
            xv[:nz] = z1
            i += 1
        tau_now = Ks * xv[2] + KN * xv[0]
        if not np.all(np.isfinite(xv)) or abs(tau_now) > lim:
            diverged = True
            break
    # the last grid point: the state after the last substep, outputs of that substep's mode
    row = R[i]
    row[:4] = xv[:4]
    if o1 is not None:
        row[4], row[5], row[6] = o1[0], o1[1], o1[2]
    row[7], row[8], row[9] = R[i - 1, 7] if i else 0.0, R[i - 1, 8] if i else 0.0, R[i - 1, 9] if i else 0.0
    if hammer:
        row[10] = xv[4]
    n_used = i + 1
    rec = {c: R[:n_used, q].copy() for q, c in enumerate(cols)}
    return np.arange(n_used) * h, rec, en[:n_used].T, diverged


def _result(design, sc, sim, mode_name, fs, delay, t, rec, en, diverged) -> SimResult:
    """The run's result: detector verdict, port energies, work terms and metrics."""
    p = design.plant
    nsub = sim.substeps
    verdict = detect(t[::nsub], rec["tau_s"][::nsub], sc.force_scale, sim.detector, diverged)
    res = SimResult(sc.name, design, mode_name, fs, delay, nsub, t, rec, verdict,
                    {"load": en[0], "spring": en[1]}, sim.energy_tolerance_J,
                    wall_position=sc.wall_position, wall_unilateral=sc.unilateral)
    res.disturbance_source = sim.disturbance.step_Nm != 0.0
    res.work = {"motor": en[2], "disturbance": en[3], "dissipated": en[4]}
    stored = 0.5 * (p.J_l * rec["w_l"] ** 2 + p.J_m * rec["w_m"] ** 2 + rec["tau_s"] ** 2 / p.K)
    # energy balance of the SEA: in at the load port + motor + disturbance work
    #   = stored (kinetic + spring) + viscous dissipation
    res.work["balance_residual"] = en[0] + en[2] + en[3] - stored - en[4]
    res.metrics.update(_metrics(res, sc, sim))
    res.metrics["energy_balance_residual_J"] = float(np.max(np.abs(res.work["balance_residual"])))
    return res


# --- metrics ------------------------------------------------------------------------

def _settling_time(t, y, t0, band):
    """First time after t0 from which y stays within band*|final| of its final value."""
    sel = t >= t0
    tt, yy = t[sel], y[sel]
    if len(yy) < 10:
        return None
    final = float(np.mean(yy[-max(len(yy) // 20, 1):]))
    tol = band * max(abs(final), 1e-12)
    out = np.nonzero(np.abs(yy - final) > tol)[0]
    if len(out) == 0:
        return 0.0
    if out[-1] == len(yy) - 1:
        return None
    return float(tt[out[-1] + 1] - t0)


def _metrics(res: SimResult, sc: Scenario, sim: SimulationSpec) -> dict:
    s = res.series
    t = res.t
    m = {"force_scale": sc.force_scale,
         "peak_spring_force": float(np.max(np.abs(s["tau_s"]))),
         "peak_force": float(np.max(np.abs(s["tau_e"]))),
         "final_spring_force": float(s["tau_s"][-1])}
    band = sim.detector.settle_band
    stable = res.verdict.stable
    if sc.name == "collision":
        idx = np.nonzero(s["contact"] > 0)[0]
        m["first_contact_s"] = float(t[idx[0]]) if len(idx) else None
        m["max_penetration_m"] = float(max(0.0, np.max(sc.wall_position - s["x_l"])))
        m["contact_losses"] = int(np.sum(np.diff(s["contact"]) < 0)) if len(idx) else 0
        m["settling_time_s"] = (_settling_time(t, s["tau_e"], m["first_contact_s"], band)
                                if stable and len(idx) else None)
    elif sc.name == "hammer":
        m["impacts"] = int(np.sum(np.diff(s["contact"]) > 0))
        m["settling_time_s"] = None
    elif sc.name == "fixed_load":
        step = sim.fixed_load
        m["peak_force"] = m["peak_spring_force"]
        m["settling_time_s"] = _settling_time(t, s["tau_s"], step.step_time_s, band) if stable else None
        m.update(_step_metrics(res, step.step_time_s, step.torque_step_N))
    return m


def _step_metrics(res: SimResult, t0: float, amp: float) -> dict:
    """Rise time, overshoot and the tracking bandwidth measured from the step response."""
    from ..certification.metrics import torque_bandwidth

    nsub = res.substeps
    t = res.t[::nsub]
    y = res.series["tau_s"][::nsub] / amp
    sel = t >= t0
    tt, yy = t[sel] - t0, y[sel]
    out = {}
    final = float(np.mean(yy[-max(len(yy) // 20, 1):]))
    out["dc_gain"] = final
    try:
        t10 = tt[np.nonzero(yy >= 0.1 * final)[0][0]]
        t90 = tt[np.nonzero(yy >= 0.9 * final)[0][0]]
        out["rise_time_s"] = float(t90 - t10)
    except IndexError:
        out["rise_time_s"] = None
    out["overshoot_pct"] = float(max(0.0, (np.max(yy) - final) / abs(final) * 100)) if final else None
    # measured frequency response: the step response's increments are the impulse response
    if res.verdict.stable and len(yy) > 16:
        imp = np.diff(np.concatenate([[0.0], yy]))
        nfft = 16 * (1 << int(math.ceil(math.log2(len(imp)))))  # zero padding: the step has settled
        H = np.fft.rfft(imp, nfft)
        f = np.fft.rfftfreq(nfft, t[1] - t[0])
        mag = np.abs(H)
        below = np.nonzero(mag < abs(mag[0]) / math.sqrt(2.0))[0]
        out["bandwidth_hz_measured"] = float(f[below[0]]) if len(below) else None
    else:
        out["bandwidth_hz_measured"] = None
    try:
        bw = torque_bandwidth(res.design)
        out["bandwidth_hz_continuous"] = float(bw.f_hz)
    except Exception:  # noqa: BLE001 - an undefined continuous bandwidth is reported as None
        out["bandwidth_hz_continuous"] = None
    return out


def sim_spec_of(spec) -> SimulationSpec:
    """The validated ``simulation:`` mapping of a :class:`synth.spec.problem.ProblemSpec`."""
    return parse_simulation(spec.simulation, getattr(spec, "name", ""))


__all__ = ["simulate", "SimResult", "Scenario", "build_scenario", "SimulationError", "sim_spec_of",
           "check_run", "MEMORY_BUDGET_BYTES"]

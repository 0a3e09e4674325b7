"""Build the runtime controller (:class:`synth.deploy.runtime.Controller`) from a design or
a gain file.  Kept out of :mod:`synth.deploy.runtime`, which imports nothing from synth."""
from __future__ import annotations

from ..model.core import Design
from .discrete import discretize
from .gainfile import read_gain_file
from .runtime import SECTIONS, Controller


def controller_from_design(design: Design, sample_rate_hz: float = 1000.0, delay_samples: int = 1,
                           **discretize_options) -> Controller:
    """Discretise ``design`` (:func:`synth.deploy.discrete.discretize`) and build the controller.

    Parameters
    ----------
    design : Design
        The continuous design.
    sample_rate_hz : float
        Sample rate [Hz].
    delay_samples : int
        Samples between measurement and actuation (recorded on the controller).
    **discretize_options
        Passed to :func:`synth.deploy.discrete.discretize` (e.g. ``prewarp``).

    Returns
    -------
    Controller
    """
    b = discretize(design, sample_rate_hz, **discretize_options)
    return Controller(b.architecture, b.sections, b.K_imp, b.B_imp, b.sample_rate_hz, delay_samples)


def controller_from_gain_file(path) -> Controller:
    """Build the controller from the discretised sections of the gain file at ``path``.

    Parameters
    ----------
    path : str or Path
        The gain file, read and validated by :func:`synth.deploy.gainfile.read_gain_file`.

    Returns
    -------
    Controller
    """
    gf = read_gain_file(path)
    d = gf.data["discrete"]
    g = gf.data["gains"]
    return Controller(gf.data["structure"]["architecture"], d["sections"], g["K_imp"], g["B_imp"],
                      d["sample_rate_hz"], d["delay_samples"])


#: The controller's inputs, in the order of :meth:`Controller.step` (omega_m is read by
#: DOBm only; its column is zero otherwise), and its output.
INPUTS = ("tau_s", "omega_m", "theta_l", "omega_l")
OUTPUTS = ("u",)


def _state_names(ctrl: Controller) -> list[str]:
    used = SECTIONS if ctrl.architecture != "none" else SECTIONS[:2]
    return [f"{name}.z{k}" for name in used for k in (0, 1)]


def controller_state_space(ctrl: Controller):
    """The runtime controller's difference equations as a discrete ``control.StateSpace``.

    The matrices are :meth:`synth.deploy.runtime.Controller.state_space` (states of the
    sections in use, two per section); ``dt`` is the sample period 1/``sample_rate_hz``
    [s]; the inputs are named :data:`INPUTS` (tau_s [N], omega_m [rad/s], theta_l [m],
    omega_l [m/s] for a linear SEA; N m, rad, rad/s for a rotary one), the output ``u``
    [N m], the states ``C.z0``, ``C.z1``, ``C_ff.z0``, ... .

    Parameters
    ----------
    ctrl : Controller
        The runtime controller (its state is left as it was).

    Returns
    -------
    control.StateSpace
        ``x[k+1] = A x[k] + B y[k]``, ``u[k] = C x[k] + D y[k]``, ``y = (tau_s, omega_m,
        theta_l, omega_l)``.
    """
    import control

    A, B, C, D = ctrl.state_space()
    return control.ss(A, B, C, D, 1.0 / ctrl.sample_rate_hz, inputs=list(INPUTS),
                      outputs=list(OUTPUTS), states=_state_names(ctrl),
                      name=f"controller_{ctrl.architecture}")


def controller_transfer_function(ctrl: Controller):
    """The runtime controller as a discrete ``control.TransferFunction`` (1 output ``u``,
    the 4 named inputs of :data:`INPUTS`, ``dt`` = 1/``sample_rate_hz``), from
    :func:`controller_state_space`.

    Parameters
    ----------
    ctrl : Controller
        The runtime controller.

    Returns
    -------
    control.TransferFunction
    """
    import control

    sys = controller_state_space(ctrl)
    return control.ss2tf(sys, inputs=list(INPUTS), outputs=list(OUTPUTS),
                         name=f"controller_{ctrl.architecture}_tf")

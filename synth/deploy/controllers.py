"""Build the runtime controller (:class:`synth.deploy.runtime.Controller`) from a design or
a gain file.  Kept out of :mod:`synth.deploy.runtime`, which imports nothing from synth."""
from __future__ import annotations

from ..model.core import Design
from .discrete import discretize
from .gainfile import read_gain_file
from .runtime import Controller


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

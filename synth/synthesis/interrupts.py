"""Ctrl-C during a CasADi/IPOPT solve.

CasADi/IPOPT catch a KeyboardInterrupt raised inside a solve and report it as a solver
failure ("NonIpopt_Exception_Thrown"), so the interrupt would be lost.  An application
that wants Ctrl-C to stop :func:`synth.synthesis.synthesize.synthesize` installs
:func:`handler` for SIGINT (the CLI does, in :func:`synth.cli.app.sigint_stops_solves`):
it records the interrupt and raises KeyboardInterrupt, and the synthesis re-raises the
recorded interrupt when the solve returns (:func:`raise_if_interrupted`).  The library
itself installs no signal handler.
"""
from __future__ import annotations


class _State:
    seen = False


def handler(signum, frame) -> None:
    """SIGINT handler: record the interrupt and raise KeyboardInterrupt."""
    _State.seen = True
    raise KeyboardInterrupt


def raise_if_interrupted() -> None:
    """Raise KeyboardInterrupt (once) if :func:`handler` ran since the last call."""
    if _State.seen:
        _State.seen = False
        raise KeyboardInterrupt


def clear() -> None:
    """Forget a recorded interrupt."""
    _State.seen = False

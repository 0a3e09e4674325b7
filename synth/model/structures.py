"""The controller structures: architectures, feedforwards and their canonical keys.

Plain Python (no sympy, no numpy), shared by the run-time model (:mod:`.core`) and the
development-time derivation (:mod:`.derive`).
"""
from __future__ import annotations

ARCHITECTURES = ("none", "dobm", "dobt")
FEEDFORWARDS = ("zero", "original", "proposed")


def structure_key(architecture: str, feedforward: str) -> str:
    """Canonical key of a structure; ``none/original`` is the same loop as ``none/zero``."""
    if architecture == "none" and feedforward == "original":
        feedforward = "zero"
    if architecture == "dobm" and feedforward == "original":
        feedforward = "zero"
    return f"{architecture}_{feedforward}"


STRUCTURE_KEYS = ("none_zero", "none_proposed", "dobm_zero", "dobm_proposed",
                  "dobt_zero", "dobt_original", "dobt_proposed")

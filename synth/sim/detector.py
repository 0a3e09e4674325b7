"""Stability detector of a simulated force signal (``docs/simulation.md``, "Detector").

:func:`detect` turns the spring force of a run into a :class:`Verdict`: divergent,
growing, sustained or stable, from the detrended RMS of the two halves of the run's tail
(parameters: :class:`synth.spec.simulation.DetectorSpec`).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from ..spec.simulation import DetectorSpec


@dataclass(frozen=True)
class Verdict:
    """Outcome of the stability detector (``docs/simulation.md``, "Detector")."""

    stable: bool
    kind: str                   # stable | growing | sustained | divergent
    amplitude_ratio: float      # A2 / A1 over the two tail halves
    tail_amplitude: float       # A2 [N] (RMS of the detrended tail of tau_s)
    threshold: float            # amplitude_tol * force scale [N]
    oscillation_hz: float       # dominant frequency of the detrended tail [Hz]
    tail_s: float = math.nan    # length of the tail examined [s]
    periods_per_half: float = math.nan  # periods of oscillation_hz in each half (< 1: unresolved)

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def _detrended_rms(t, y):
    if len(y) < 3:
        return 0.0, y - np.mean(y)
    A = np.vstack([t - t.mean(), np.ones_like(t)]).T
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    r = y - A @ coef
    return float(np.sqrt(np.mean(r * r))), r


def detect(t, y, force_scale: float, det: DetectorSpec, diverged: bool = False) -> Verdict:
    """Stability verdict from a force signal ``y`` sampled at times ``t`` (module docs).

    Divergence: non-finite values, or |y| > ``divergence_factor * force_scale``.  Else the
    tail (last ``tail_fraction`` of the run, at least ``min_tail_s``, at most half the run)
    (lengthened to ``2 periods_per_half`` periods of the dominant oscillation of the run's
    second half) is cut in two halves with detrended RMS A1, A2.  ``growing`` if A2 > threshold and
    A2 >= ``growth_ratio`` A1; ``sustained`` if A2 > threshold and A2 >= ``sustain_ratio``
    A1; ``stable`` otherwise (threshold = ``amplitude_tol * force_scale``).
    """
    thr = det.amplitude_tol * force_scale
    finite = np.isfinite(y)
    if diverged or not np.all(finite) or np.max(np.abs(y)) > det.divergence_factor * force_scale:
        # the frequency of what diverged: the last min_tail_s of the finite samples
        tf, yf = t[finite], y[finite]
        sel = tf >= tf[-1] - det.min_tail_s if len(tf) else tf > 0
        f_osc = _dominant_hz(tf[sel], _detrended_rms(tf[sel], yf[sel])[1]) if np.sum(sel) > 8 else math.nan
        return Verdict(False, "divergent", math.inf, math.inf, thr, f_osc, math.nan, math.nan)
    dur = t[-1] - t[0]
    late = t >= t[0] + 0.5 * dur
    f_late = _dominant_hz(t[late], _detrended_rms(t[late], y[late])[1])
    tail = max(det.tail_fraction * dur, det.min_tail_s)
    if f_late > 0:
        tail = max(tail, 2.0 * det.periods_per_half / f_late)
    tail = min(tail, 0.5 * dur)
    sel = t >= t[-1] - tail
    tt, yy = t[sel], y[sel]
    half = len(tt) // 2
    a1, _ = _detrended_rms(tt[:half], yy[:half])
    a2, r2 = _detrended_rms(tt[half:], yy[half:])
    _, r = _detrended_rms(tt, yy)
    ratio = a2 / a1 if a1 > 0 else (math.inf if a2 > 0 else 1.0)
    f_osc = _dominant_hz(tt, r)
    periods = 0.5 * tail * f_osc if f_osc == f_osc else math.nan
    if a2 > thr and ratio >= det.growth_ratio:
        kind = "growing"
    elif a2 > thr and ratio >= det.sustain_ratio:
        kind = "sustained"
    else:
        kind = "stable"
    return Verdict(kind == "stable", kind, float(ratio), float(a2), float(thr), f_osc,
                   float(tail), float(periods))


def _dominant_hz(t, r):
    if len(r) < 8:
        return math.nan
    dt = t[1] - t[0]
    nfft = 1 << int(math.ceil(math.log2(len(r) * 8)))
    spec = np.abs(np.fft.rfft(r * np.hanning(len(r)), nfft))
    spec[0] = 0.0
    k = int(np.argmax(spec))
    return float(k / (nfft * dt))

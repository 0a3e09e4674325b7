"""``synth check`` where the controller runs: the continuous certificates of
:mod:`synth.certification.check` plus the sampled-data certificates at the spec's rate."""
from __future__ import annotations

from dataclasses import replace

from ..certification import check as continuous
from ..certification.check import CheckResult
from ..model.core import Design
from ..spec.problem import ProblemSpec
from .discrete import discrete_check


def sampled_certificates(design: Design, sample_rate_hz: float, delay_samples: int,
                         required_margin: float = 0.0) -> dict:
    """Port -> the sampled-data certificate of ``design`` (a dict, as in a gain file's
    ``certificates.discrete``) at ``sample_rate_hz`` with ``delay_samples`` of delay."""
    return {p: c.to_dict() for p, c in discrete_check(design, sample_rate_hz, delay_samples,
                                                      required_margin, warn=False).items()}


def check_deployment(spec: ProblemSpec) -> list[CheckResult]:
    """:func:`synth.certification.check.check` and, when the spec states
    ``export.sample_rate_hz``, each result's ``sampled`` certificates at that rate and
    ``export.delay_samples``."""
    results = continuous.check(spec)
    if not spec.export.sampled:
        return results
    ex = spec.export
    return [replace(r, sampled=sampled_certificates(r.design, ex.sample_rate_hz,
                                                    ex.delay_samples, spec.safety.margin))
            for r in results]

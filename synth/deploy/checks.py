"""``synth check`` where the controller runs: the continuous certificates of
:mod:`synth.certification.check` plus the sampled-data certificates at the spec's rate
(the single-sinusoid check of :mod:`.discrete` and the exact one of :mod:`.sampled_exact`)."""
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


def exact_certificates(design: Design, sample_rate_hz: float, delay_samples: int,
                       required_margin: float = 0.0) -> dict:
    """Port -> the exact sampled-data certificate of ``design`` (a dict of
    :class:`synth.deploy.sampled_exact.SampledCertificate`: ``verdict`` is "passive" or
    "not passive" only when proved)."""
    from .sampled_exact import sampled_certificate

    return {p: sampled_certificate(design, sample_rate_hz, delay_samples, p,
                                   required_margin).to_dict() for p in ("spring", "load")}


def with_sampled(result: CheckResult, sample_rate_hz: float, delay_samples: int,
                 required_margin: float = 0.0, sampled: dict | None = None) -> CheckResult:
    """``result`` with its sampled-data certificates at the rate and delay: the
    single-sinusoid check (``sampled``, computed unless given) and the exact one."""
    if sampled is None:
        sampled = sampled_certificates(result.design, sample_rate_hz, delay_samples,
                                       required_margin)
    return replace(result, sampled=sampled,
                   exact=exact_certificates(result.design, sample_rate_hz, delay_samples,
                                            required_margin))


def with_margins(result: CheckResult, sample_rate_hz: float, delay_samples: int,
                 required_margin: float = 0.0) -> CheckResult:
    """``result`` with its delay and rate margins at the rate and delay (load port;
    :func:`synth.deploy.sampled_exact.delay_rate_margins`: each value proved, seconds to a
    minute per design)."""
    from .sampled_exact import delay_rate_margins

    m = delay_rate_margins(result.design, sample_rate_hz, delay_samples, required_margin)
    return replace(result, margins=m.to_dict())


def check_deployment(spec: ProblemSpec, margins: bool = False) -> list[CheckResult]:
    """:func:`synth.certification.check.check` and, when the spec states
    ``export.sample_rate_hz``, each result's ``sampled`` certificates at that rate and
    ``export.delay_samples`` (and with ``margins`` its delay and rate margins)."""
    results = continuous.check(spec)
    if not spec.export.sampled:
        return results
    ex = spec.export
    results = [with_sampled(r, ex.sample_rate_hz, ex.delay_samples, spec.safety.margin)
               for r in results]
    if margins:
        results = [with_margins(r, ex.sample_rate_hz, ex.delay_samples, spec.safety.margin)
                   for r in results]
    return results

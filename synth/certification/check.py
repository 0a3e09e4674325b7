"""``synth check``: certify fixed designs of a spec at both ports."""
from __future__ import annotations

from dataclasses import dataclass

from .certify import Certificate, certify
from ..errors import SpecError
from .lmi import LmiCertificate, lmi_certify_ports
from ..model.core import Design, Gains, PortModel, Structure
from ..spec.problem import FREE_PARAMS, ProblemSpec


@dataclass(frozen=True)
class CheckResult:
    design: Design
    rendered_stiffness: float   # [N/m]
    spring: Certificate
    load: Certificate
    lmi_spring: LmiCertificate | None = None   # second, independent certificate (KYP LMI)
    lmi_load: LmiCertificate | None = None
    #: port -> sampled-data certificate (a dict as in a gain file's
    #: ``certificates.discrete``) when the design runs at a stated rate; None in continuous time
    sampled: dict | None = None
    #: port -> the exact sampled-data certificate (a dict of
    #: synth.deploy.sampled_exact.SampledCertificate) where a rate is stated
    exact: dict | None = None
    #: delay and rate margins (a dict of synth.deploy.sampled_exact.DelayRateMargins: every
    #: value proved, or None where not proved) when asked for (``synth check --margins``)
    margins: dict | None = None

    def verdicts(self, ports=("spring", "load")) -> list[tuple[str, bool, str]]:
        """(what, passive, reason) of every verdict at ``ports``: the continuous exact one
        and, where a rate is stated, the exact sampled-data one (passive only when proved;
        the single-sinusoid check is reported beside it but is no proof)."""
        out = []
        for port in ports:
            c = getattr(self, port)
            out.append((f"{self.structure.label} {port} port, continuous time", c.passive, c.reason))
            if self.exact is not None:
                d = self.exact[port]
                out.append((f"{self.structure.label} {port} port at {d['sample_rate_hz']:g} Hz "
                            f"with {d['delay_samples']} sample(s) delay (exact sampled-data)",
                            d["verdict"] == "passive", f"{d['verdict']}: {d['reason']}"))
        return out

    @property
    def structure(self) -> Structure:
        return self.design.structure

    @property
    def rendered_ratio(self) -> float:
        return self.rendered_stiffness / self.design.plant.K

    @property
    def k_imp_ratio(self) -> float:
        return self.design.gains.K_imp / self.design.plant.K

    def to_dict(self) -> dict:
        return {
            "architecture": self.structure.architecture,
            "feedforward": self.structure.feedforward,
            "rendered_stiffness": self.rendered_stiffness,
            "rendered_ratio": self.rendered_ratio,
            "k_imp_ratio": self.k_imp_ratio,
            "spring": _cert_summary(self.spring, self.lmi_spring),
            "load": _cert_summary(self.load, self.lmi_load),
            "sampled": self.sampled,
            "exact_sampled": self.exact,
            "margins": self.margins,
            "warnings": self.disagreements(),
        }

    def disagreements(self) -> list[str]:
        """One line per port where the two certificates give opposite definite verdicts.

        The exact verdict is exact (no tolerance); the LMI verdict is definite only when
        its margin is clear of its decision band, so any opposite pair is a real conflict.
        """
        out = []
        for c, lm in ((self.spring, self.lmi_spring), (self.load, self.lmi_load)):
            if lm is not None and lm.verdict != "unknown" and lm.passive != c.passive:
                out.append(f"{self.structure.label} {c.port} port: CERTIFICATES DISAGREE: "
                           f"exact says {'passive' if c.passive else 'not passive'} (margin "
                           f"{c.margin:.6g} N s/m), KYP LMI says {lm.verdict} (margin "
                           f"{lm.margin:.6g} N s/m); do not use this design until resolved")
        return out


def _cert_summary(c: Certificate, lm: LmiCertificate | None = None) -> dict:
    d = c.to_dict()
    out = {k: d[k] for k in ("passive", "margin", "worst_omega", "method", "stable", "reason")}
    out["lmi"] = None if lm is None else lm.to_dict()
    return out


def fixed_gains(spec: ProblemSpec) -> Gains:
    """The gains of a spec whose controller parameters are all fixed."""
    c = spec.controller
    for name in FREE_PARAMS:
        b = c.bound(name)
        if not b.fixed:
            raise SpecError(f"controller.{name}: synth check needs a fixed value, "
                            f"got the range [{b.lo:g}, {b.hi:g}] (use synth synthesize)")
    return Gains(K_p=c.K_p.lo, K_d=c.K_d.lo, f_dob_hz=c.f_dob_hz.lo, K_imp=c.K_imp.lo,
                 B_imp=c.B_imp.lo, q_damping=c.q_damping)


def check_design(design: Design, required_margin: float = 0.0, lmi: bool = True) -> CheckResult:
    """Both ports, exact certificate and (``lmi``) the KYP-LMI certificate beside it."""
    pm = PortModel.from_design(design)
    lm = lmi_certify_ports(design, ("spring", "load"), required_margin) if lmi else {}
    return CheckResult(design=design, rendered_stiffness=pm.rendered_stiffness,
                       spring=certify(design, "spring", required_margin),
                       load=certify(design, "load", required_margin),
                       lmi_spring=lm.get("spring"), lmi_load=lm.get("load"))


def check(spec: ProblemSpec) -> list[CheckResult]:
    """Certify every listed structure of a fixed-gain spec at the spring and load ports
    (continuous time; :func:`synth.deploy.checks.check_deployment` adds the sampled-data
    certificates at the spec's rate)."""
    gains = fixed_gains(spec)
    plant = spec.plant_model
    return [check_design(Design(plant, s, gains), spec.safety.margin)
            for s in spec.controller.structures()]

"""``synth check``: certify fixed designs of a spec at both ports."""
from __future__ import annotations

from dataclasses import dataclass

from .certify import Certificate, certify
from .errors import SpecError
from .model import Design, Gains, PortModel, Structure
from .spec import FREE_PARAMS, ProblemSpec


@dataclass(frozen=True)
class CheckResult:
    design: Design
    rendered_stiffness: float   # [N/m]
    spring: Certificate
    load: Certificate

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
            "spring": _cert_summary(self.spring),
            "load": _cert_summary(self.load),
        }


def _cert_summary(c: Certificate) -> dict:
    d = c.to_dict()
    return {k: d[k] for k in ("passive", "margin", "worst_omega", "method", "stable", "reason")}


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


def check_design(design: Design, required_margin: float = 0.0) -> CheckResult:
    pm = PortModel.from_design(design)
    return CheckResult(design=design, rendered_stiffness=pm.rendered_stiffness,
                       spring=certify(design, "spring", required_margin),
                       load=certify(design, "load", required_margin))


def check(spec: ProblemSpec) -> list[CheckResult]:
    """Certify every listed structure of a fixed-gain spec at the spring and load ports."""
    gains = fixed_gains(spec)
    plant = spec.plant_model
    return [check_design(Design(plant, s, gains), spec.safety.margin)
            for s in spec.controller.structures()]

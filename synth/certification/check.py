"""``synth check``: certify fixed designs of a spec at both ports."""
from __future__ import annotations

from dataclasses import dataclass

from .certify import Certificate, certify
from ..display import fmt, html_table
from ..errors import SpecError
from .lmi import LmiCertificate, lmi_certify_ports
from ..model.core import Design, Gains, PortModel, Structure
from ..spec.problem import FREE_PARAMS, ProblemSpec
from ..units import units_of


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

    def _rows(self) -> list[list]:
        rows = []
        for what, passive, reason in self.verdicts():
            rows.append([what.split(" ", 1)[1], passive, reason or "-"])
        return rows

    def __repr__(self) -> str:
        bad = [w for w, ok, _ in self.verdicts() if not ok]
        return (f"CheckResult({self.structure.label}: K_imp/K {fmt(self.k_imp_ratio, 4)}, "
                f"rendered/K {fmt(self.rendered_ratio, 4)}; "
                + (f"{len(bad)} verdict(s) NOT passive)" if bad else "every verdict passive)"))

    def _repr_html_(self) -> str:
        return html_table(f"{self.structure.label}: K_imp/K = {fmt(self.k_imp_ratio, 4)}, "
                          f"rendered/K = {fmt(self.rendered_ratio, 4)}",
                          ["verdict", "passive", "reason"], self._rows())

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
                           f"{c.margin:.6g} {units_of(self.design.plant.kind).damping}), KYP LMI says {lm.verdict} (margin "
                           f"{lm.margin:.6g} {units_of(self.design.plant.kind).damping}); do not use this design until resolved")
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
    """Both ports of one design: the exact certificate and, beside it, the KYP-LMI one.

    Parameters
    ----------
    design : Design
        The design to certify.
    required_margin : float
        Required real-part margin [N s/m] (:func:`synth.certification.certify.certify`).
    lmi : bool
        Also solve the KYP-LMI certificate (cvxpy/Clarabel) of both ports.

    Returns
    -------
    CheckResult
        Rendered stiffness (the paper's eq. 3: ``lim_{w->0} |w Z_s|``) and the
        certificates of both ports.
    """
    pm = PortModel.from_design(design)
    lm = lmi_certify_ports(design, ("spring", "load"), required_margin) if lmi else {}
    return CheckResult(design=design, rendered_stiffness=pm.rendered_stiffness,
                       spring=certify(design, "spring", required_margin),
                       load=certify(design, "load", required_margin),
                       lmi_spring=lm.get("spring"), lmi_load=lm.get("load"))


def check(spec: ProblemSpec) -> list[CheckResult]:
    """Certify every listed structure of a fixed-gain spec at the spring and load ports.

    Parameters
    ----------
    spec : ProblemSpec
        A spec whose controller gains are all fixed (a free gain raises
        :class:`synth.errors.SpecError`).

    Returns
    -------
    list of CheckResult
        One per structure of the spec, continuous time, both ports
        (:func:`check_design`); :func:`synth.deploy.checks.check_deployment` adds the
        sampled-data certificates at the spec's rate.
    """
    gains = fixed_gains(spec)
    plant = spec.plant_model
    return [check_design(Design(plant, s, gains), spec.safety.margin)
            for s in spec.controller.structures()]

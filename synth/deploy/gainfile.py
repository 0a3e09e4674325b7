"""Gain files: the versioned, self-describing output of synth (``docs/gain-file.md``).

A gain file holds one certified design in physical units: where it came from (spec name
and sha256), the structure, every gain, the plant used, the continuous controller blocks
as transfer functions, their discretisation as second-order sections at the spec's
sample rate, the rendered stiffness, and the certificates of both ports (continuous:
exact, :mod:`synth.certify`; discrete: sampled-data re-check, :mod:`synth.discrete`).

* :func:`write_gain_file` writes atomically (temporary file in the target directory, then
  rename) and refuses to overwrite unless ``force``.
* :func:`read_gain_file` validates every field; any problem raises
  :class:`synth.errors.GainFileError` with one line naming the field.
* :func:`verify_gain_file` re-certifies a gain file against a spec.
* format_version 2 adds the ``margins`` block (delay and rate margins, or null); version 1
  files (no such block) are still read and verified as before.
"""
from __future__ import annotations

from dataclasses import dataclass
import json
import math
from pathlib import Path
import re
import warnings

import yaml

from ..certification.certify import Certificate, certify
from ..certification.check import CheckResult, check_design
from .discrete import (SOS, SOS_CONVENTION, DiscretePassivityWarning, continuous_blocks,
                       discrete_check, discretize)
from ..errors import GainFileError, NotCertifiedError, OutputExistsError, SpecError
from .writer import write_atomic  # the one writer (re-exported: gain files are written here)
from ..spec.validation import is_number, short_repr
from ..spec.problem import (MAX_DELAY_SAMPLES, MAX_INT_DIGITS, MODEL_OF, SUPPORTED_MAX,
                            SUPPORTED_MIN, check_name, read_input_file, supported_range_text)
from ..model.core import (ARCHITECTURES, FEEDFORWARDS, GAIN_CONVENTIONS, Design, Gains, Plant,
                    PortModel, Structure, c_scale)
from ..units import units_of

FORMAT_VERSION = 2
READ_VERSIONS = (1, 2)     # a version-1 file is a version-2 file without ``margins``
KIND = "synth-gain-file"
GAIN_NAMES = ("K_imp", "B_imp", "K_p", "K_d", "f_dob_hz", "q_damping")
PLANT_NAMES = ("J_m", "B_m", "J_l", "B_l", "K", "N")
CONT_BLOCKS = ("I", "C", "C_ff", "Q", "P_inv", "F")
DISC_SECTIONS = ("C", "C_ff", "Q", "F")
SOS_KEYS = ("b0", "b1", "b2", "a1", "a2")
PORTS = ("spring", "load")
TOP_KEYS = ("format_version", "kind", "generator", "spec", "structure", "conventions", "gains",
            "plant", "rendered_stiffness_N_per_m", "rendered_ratio", "continuous", "discrete",
            "certificates")
MARGIN_KEYS = ("port", "sample_rate_hz", "delay_samples", "required_margin",
               "max_delay_samples", "max_delay_samples_fail", "extra_delay_s",
               "extra_delay_fraction", "extra_delay_fail_s", "min_sample_rate_hz",
               "min_sample_rate_fail_hz", "method", "proofs", "reasons")
#: the optional ``plant_set`` block: the box of plants the design is certified over
#: (docs/robust.md; written for a spec with interval parameters, re-proved by verify)
PLANT_SET_KEYS = ("box", "port", "required_margin", "verdict", "margin_lower_bound",
                  "worst_sampled_margin", "worst_omega", "worst_plant", "method", "sampled")
PLANT_SET_BOX = ("J_m", "B_m", "J_l", "B_l", "K", "N", "Jh_m", "Bh_m")
#: optional coordinates of the box (the controller's K and N; absent in files written
#: before they existed: then fixed at the file plant's ``nominal.K``, ``nominal.N``)
PLANT_SET_OPTIONAL = ("Kh", "Nh")
#: ``plant.nominal``: the controller's model; J_m, B_m always written, K and N only where
#: the controller's differs from the plant's (files stay as they were)
NOMINAL_KEYS = ("J_m", "B_m")
NOMINAL_OPTIONAL = ("K", "N")
#: the optional ``optimality`` block: synthesis' rigorous upper bound on its objective over
#: the spec's gain box (docs/synthesis.md, "Optimality certificate"); checked on read for
#: schema and consistency with the design, not re-proved (the bound costs seconds)
OPTIMALITY_KEYS = ("objective", "value", "upper_bound", "gap", "boxes", "reason", "relaxation")
BOUND_OBJECTIVES = ("rendered_stiffness", "k_imp")
UNITS = {"K_imp": "N/m", "B_imp": "N s/m", "K_p": "1", "K_d": "s", "f_dob_hz": "Hz",
         "q_damping": "1", "J_m": "kg m^2", "B_m": "N m s/rad", "J_l": "kg", "B_l": "N s/m",
         "K": "N/m", "N": "m/rad", "tau_s": "N", "omega_m": "rad/s", "theta_l": "m",
         "omega_l": "m/s", "u": "N m", "margin": "N s/m", "worst_omega": "rad/s"}


def _generator() -> str:
    try:
        from importlib.metadata import version

        return f"synth {version('synth')}"
    except Exception:  # pragma: no cover - not installed
        return "synth"


# --- writing -----------------------------------------------------------------------
def gain_file_name(spec, structure: Structure, fmt: str = "yaml") -> str:
    """Default file name: ``<spec>.<architecture>-<feedforward>.gains.<yaml|json>``."""
    return f"{spec.name}.{structure.architecture}-{structure.feedforward}.gains.{_ext(fmt)}"


def _ext(fmt):
    if fmt not in ("yaml", "json"):
        raise ValueError(f"fmt must be 'yaml' or 'json', got {fmt!r}")
    return fmt


def _plant_dict(p: Plant) -> dict:
    d = {n: float(getattr(p, n)) for n in PLANT_NAMES}
    d["nominal"] = {"J_m": float(p.Jh_m), "B_m": float(p.Bh_m)}
    for n, own in (("K", p.Kh), ("N", p.Nh)):
        if own != getattr(p, n):
            d["nominal"][n] = float(own)
    if p.kind != "linear":   # written only for a rotary SEA: linear files stay as they were
        d["kind"] = p.kind
    return d


def plant_mismatch(file_plant: Plant, spec_plant: Plant) -> str | None:
    """The first plant value in which a gain file's plant differs from a spec's, as
    "plant.K: <file> in the gain file, <spec> in the spec"; None when they agree."""
    mine, theirs = _plant_dict(file_plant), _plant_dict(spec_plant)
    for n in PLANT_NAMES:
        if mine[n] != theirs[n]:
            return f"plant.{n}: {mine[n]!r} in the gain file, {theirs[n]!r} in the spec"
    for n in NOMINAL_KEYS + NOMINAL_OPTIONAL:
        a, b = (d["nominal"].get(n, d.get(n)) for d in (mine, theirs))
        if a != b:
            return f"plant.nominal.{n}: {a!r} in the gain file, {b!r} in the spec"
    if file_plant.kind != spec_plant.kind:
        return f"plant.kind: {file_plant.kind!r} in the gain file, {spec_plant.kind!r} in the spec"
    return None


def gain_document(spec, design: Design, certificates: dict, *, prewarp: bool = True,
                  derivative_rolloff_hz: float | None = None, warn: bool = True,
                  margins=None, plant_set: dict | None = None,
                  optimality: dict | None = None) -> dict:
    """The gain-file document (plain dict) of one design; see :func:`write_gain_file`."""
    if _plant_dict(design.plant) != _plant_dict(spec.plant_model):
        raise GainFileError("plant: the design's plant differs from the spec's plant")
    ex = spec.export
    if ex.delay_samples < 0:
        raise SpecError(f"export.delay_samples: must be a non-negative integer, got {ex.delay_samples}")
    try:
        return derived_document(design, spec.name, spec.source_hash, spec.safety.margin,
                                ex.sample_rate_hz, ex.delay_samples, certificates,
                                prewarp=prewarp, derivative_rolloff_hz=derivative_rolloff_hz,
                                warn=warn, margins=margins, plant_set=plant_set,
                                optimality=optimality)
    except ValueError as e:
        raise SpecError(f"export.sample_rate_hz: {e}") from None


def derived_document(design: Design, spec_name: str, spec_sha256: str, required_margin: float,
                     sample_rate_hz: float, delay_samples: int, certificates: dict | None = None,
                     *, prewarp: bool = True, derivative_rolloff_hz: float | None = None,
                     warn: bool = True, margins=None, format_version: int = FORMAT_VERSION,
                     plant_set: dict | None = None, optimality: dict | None = None) -> dict:
    """Every field of a gain file, derived from its inputs: the design, where it came from
    (spec name and sha256), the required margin and the export settings.

    Written files are this document; :func:`read_gain_file` recomputes it from a file's
    inputs and compares every field, so a hand-edited certificate, filter or stiffness is
    caught.  ``certificates`` (port -> continuous :class:`synth.certify.Certificate`) may
    supply certificates already computed; missing ports are certified here.  ``margins``
    (a :class:`synth.deploy.sampled_exact.DelayRateMargins` or its dict, computed for this
    design at this rate and delay, or None) is the ``margins`` block: it is not recomputed
    here (each value costs a proof); :func:`read_gain_file` checks it for schema, ranges and
    consistency, and :func:`reprove_margins` proves its values again.  ``format_version`` 1
    gives the old layout (no ``margins``).  Raises ValueError when the design cannot be
    discretised at ``sample_rate_hz``.
    """
    margin = required_margin
    cont = {}
    for port in PORTS:
        c = (certificates or {}).get(port)
        if c is None:
            c = certify(design, port, margin)
        elif not isinstance(c, Certificate) or c.port != port:
            raise GainFileError(f"certificates.{port}: expected the {port}-port Certificate")
        cont[port] = c
    blocks = discretize(design, sample_rate_hz, prewarp=prewarp,
                        derivative_rolloff_hz=derivative_rolloff_hz)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DiscretePassivityWarning)
        disc = discrete_check(design, sample_rate_hz, delay_samples, margin,
                              continuous=cont, blocks=blocks, warn=True)
    lost = [str(w.message) for w in caught if issubclass(w.category, DiscretePassivityWarning)]
    if warn:
        for msg in lost:
            warnings.warn(msg, DiscretePassivityWarning, stacklevel=3)
    pm = PortModel.from_design(design)
    g, st = design.gains, design.structure
    cb = continuous_blocks(design)
    if margins is not None and not isinstance(margins, dict):
        margins = margins.to_dict()
    doc = {
        "format_version": format_version,
        "kind": KIND,
        "generator": _generator(),
        "spec": {"name": spec_name, "sha256": spec_sha256},
        "structure": {"architecture": st.architecture, "feedforward": st.feedforward,
                      "gain_convention": st.gain_convention, "key": st.key},
        "conventions": {
            "coordinates": "spring coordinates; theta_l, omega_l positive into the actuator; "
                           "Z_s = tau_s / omega_l; load port Y = 1/(J_l s + B_l + Z_s)",
            "impedance_law": "tau_ref = I omega_l, I = K_imp/s + B_imp "
                             "(runtime: tau_ref = K_imp theta_l + B_imp omega_l)",
            "torque_law": "u = C (tau_ref - tau_s) + C_ff tau_ref - dhat, C = g (K_p + K_d s)",
            "dob": {"none": "dhat = 0", "dobm": "dhat = Q Pm^-1 omega_m - Q u = F omega_m - Q u",
                    "dobt": "dhat = Q Pt^-1 tau_s - Q u = F tau_s - Q u"}[st.architecture],
            "polynomial_order": "ascending powers of s (index k multiplies s^k)",
            "sos": SOS_CONVENTION,
            "units": dict(UNITS),
        },
        "gains": {**{n: float(getattr(g, n)) for n in GAIN_NAMES},
                  "g": float(c_scale(design.plant, st))},
        "plant": _plant_dict(design.plant),
        "rendered_stiffness_N_per_m": float(pm.rendered_stiffness),
        "rendered_ratio": float(pm.rendered_stiffness / design.plant.K),
        "continuous": {"blocks": {k: (None if cb[k] is None else cb[k].to_dict())
                                  for k in CONT_BLOCKS}},
        "discrete": {
            "sample_rate_hz": float(blocks.sample_rate_hz),
            "delay_samples": int(delay_samples),
            "method": "tustin" + (" pre-warped at the Q cutoff" if blocks.prewarp_hz else "")
                      + "; C: plain Tustin of g (K_p + K_d s/(1 + s/w_d))",
            "prewarp_hz": None if blocks.prewarp_hz is None else float(blocks.prewarp_hz),
            "derivative_rolloff_hz": float(blocks.derivative_rolloff_hz),
            "sections": {k: (None if blocks.sections[k] is None else blocks.sections[k].to_dict())
                         for k in DISC_SECTIONS},
        },
        "certificates": {
            "continuous": {p: cont[p].to_dict() for p in PORTS},
            "discrete": {p: disc[p].to_dict() for p in PORTS},
            "discrete_warning": "; ".join(lost) if lost else None,
        },
    }
    if format_version >= 2:
        doc["margins"] = None if margins is None else dict(margins)
    elif margins is not None:
        raise ValueError("margins: a format_version 1 gain file has no margins block")
    if plant_set is not None:  # as ``margins``: checked on read, re-proved by verify
        doc["plant_set"] = dict(plant_set)
    if optimality is not None:  # checked on read against the design, not re-proved
        doc["optimality"] = dict(optimality)
    return doc


def optimality_block(result) -> dict | None:
    """The ``optimality`` block of a synthesis result
    (:class:`synth.synthesis.synthesize.StructureResult`) with a finite upper bound on an
    objective it bounds; None otherwise (no block is written)."""
    b = getattr(result, "bound", None)
    if b is None or result.objective not in BOUND_OBJECTIVES or not math.isfinite(b.upper) \
            or not math.isfinite(b.gap):
        return None
    return {"objective": result.objective, "value": float(b.value),
            "upper_bound": float(b.upper), "gap": float(b.gap), "boxes": int(b.boxes),
            "reason": str(b.reason), "relaxation": str(b.relaxation)}


def plant_set_block(cert) -> dict:
    """The ``plant_set`` block of a robust certificate proven passive
    (:class:`synth.certification.robust.RobustCertificate`)."""
    if not cert.passive:
        raise NotCertifiedError(f"not certified over the plant set: {cert.verdict}: {cert.reason}")
    return {"box": {n: [float(lo), float(hi)] for n, (lo, hi) in cert.plant_set.items()},
            "port": cert.port, "required_margin": float(cert.required_margin),
            "verdict": cert.verdict, "margin_lower_bound": float(cert.margin_lower_bound),
            "worst_sampled_margin": float(cert.worst_sampled_margin),
            "worst_omega": None if math.isinf(cert.worst_omega) else float(cert.worst_omega),
            "worst_plant": {n: float(v) for n, v in cert.worst_plant.items()},
            "method": "robust, continuous time: Kharitonov + interval branch-and-bound over "
                      "(parameter box x frequency) (docs/robust.md)",
            "sampled": cert.sampled}


def _serialise(doc: dict, fmt: str) -> str:
    if fmt == "json":
        return json.dumps(doc, indent=2, allow_nan=False) + "\n"
    head = (f"# synth gain file (format_version {FORMAT_VERSION}); every field is documented in "
            f"docs/gain-file.md\n")
    return head + yaml.dump(doc, Dumper=_Dumper, sort_keys=False, default_flow_style=False,
                            width=100, allow_unicode=False)


class _Dumper(yaml.SafeDumper):
    """Block-style mappings, coefficient lists on one line."""


_Dumper.add_representer(list, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v,
                                                                 flow_style=True))


def gain_files(paths) -> list[Path]:
    """The gain files named by ``paths``: files as given, directories expanded to their
    ``*.yaml``, ``*.yml`` and ``*.json`` files (sorted; what ``synth synthesize -o DIR``
    writes).  A directory without one is a :class:`SpecError` naming it."""
    out = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.is_file() and not q.is_symlink()
                           and q.suffix.lower() in (".yaml", ".yml", ".json"))
            if not found:
                raise SpecError(f"--gains: {p}: no gain file (.yaml, .yml, .json) in the directory")
            out += found
        else:
            out.append(p)
    return out


def write_gain_file(path, spec, design: Design, certificates: dict, *, force: bool = False,
                    fmt: str = "yaml", prewarp: bool = True,
                    derivative_rolloff_hz: float | None = None,
                    require_port: str | None = None, proof=None, margins=None,
                    plant_set=None, optimality: dict | None = None) -> Path:
    """Write the gain file of ``design`` (made from ``spec``) to ``path``.

    Parameters
    ----------
    path : str or Path
        Target file; written atomically by :func:`synth.deploy.writer.write_atomic` (a
        failure leaves no partial file, an existing file is never touched, a symbolic link
        is refused).
    spec : ProblemSpec
        The spec the design was made from; it must state ``export.sample_rate_hz``.
    design : Design
        The design to deploy.
    certificates : dict
        Port -> continuous :class:`synth.certification.certify.Certificate`; a missing
        port is certified here (at ``spec.safety.margin``).
    force : bool
        Overwrite an existing file.
    fmt : {"yaml", "json"}
        File format.
    prewarp : bool
        Prewarp the Tustin map (:func:`synth.deploy.discrete.discretize`).
    derivative_rolloff_hz : float, optional
        Roll-off of the derivative term (:func:`synth.deploy.discrete.discretize`).
    require_port : {"load", "spring"}, optional
        Write only if that port is proved passive in the sampled-data loop at the spec's
        rate and delay by the exact certificate
        (:func:`synth.deploy.sampled_exact.sampled_certificate`).
    proof : SampledCertificate, optional
        That certificate, when already computed for this design.
    margins : dict, optional
        The delay and rate margins of this design
        (:func:`synth.deploy.sampled_exact.delay_rate_margins`), stored as ``margins``.
    plant_set : RobustCertificate, optional
        The design's robust certificate over the spec's plant set
        (:func:`synth.certification.robust.robust_certify`), stored as ``plant_set``;
        it must be passive, and so must its ``sampled_proof`` (the sampled-data loop over
        the set, :func:`synth.deploy.robust_sampled.with_sampled_proof`), else
        NotCertifiedError, nothing written.
    optimality : dict, optional
        The ``optimality`` block (:func:`optimality_block` of the synthesis result): the
        upper bound on the objective over the spec's gain box and the gap.

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    NotCertifiedError
        ``require_port`` is not proved passive at the rate: nothing is written.
    OutputExistsError
        ``path`` exists and not ``force``.
    SpecError
        The spec states no sample rate (a gain file is deployable only at a rate).

    Notes
    -----
    The discrete certificates are computed at ``spec.export``;
    :class:`synth.deploy.discrete.DiscretePassivityWarning` is emitted when the
    sampled-data loop loses a passivity the continuous design had.
    """
    path = Path(path)
    _ext(fmt)
    if not spec.export.sampled:
        raise SpecError("export.sample_rate_hz: not set, so this spec is a continuous-time "
                        "analysis; a gain file is written only for a stated rate (add "
                        "export.sample_rate_hz and export.delay_samples)")
    if path.exists() and not force:
        raise OutputExistsError(f"{path}: exists (use --force to overwrite)")
    if not path.parent.is_dir():
        raise GainFileError(f"{path.parent}: no such directory")
    block = None if plant_set is None else plant_set_block(plant_set)
    if plant_set is not None:
        rs = plant_set.sampled_proof
        if rs is None or not rs.passive:
            raise NotCertifiedError(
                "the sampled-data loop over the plant set is not proven at the rate: "
                + ("not attempted" if rs is None else f"{rs.verdict}: {rs.reason}"))
    doc = gain_document(spec, design, certificates, prewarp=prewarp,
                        derivative_rolloff_hz=derivative_rolloff_hz, margins=margins,
                        plant_set=block, optimality=optimality)
    _check_blocks(doc)
    if require_port is not None:
        reason = not_proved_reason(design, spec.export.sample_rate_hz, spec.export.delay_samples,
                                   require_port, spec.safety.margin, proof)
        if reason:
            raise NotCertifiedError(reason)
    text = _serialise(doc, fmt)
    write_atomic(path, text, force)
    return path


def _check_blocks(doc: dict) -> None:
    """The writer's own check of what the reader checks in the optional blocks."""
    if "plant_set" in doc:
        _validate_plant_set(doc)
    if "optimality" in doc:
        _validate_optimality(doc)
    if doc.get("margins") is not None:
        _validate_margins(doc)


def not_proved_reason(design: Design, sample_rate_hz: float, delay_samples: int, port: str,
                      required_margin: float = 0.0, proof=None) -> str | None:
    """None when the exact sampled-data certificate proves ``port`` passive at the rate and
    delay (``proof``: a :class:`synth.deploy.sampled_exact.SampledCertificate` of this very
    design, rate, delay, port and margin, if one was computed), else why not."""
    from .sampled_exact import sampled_certificate

    c = proof
    if c is None or (c.port, c.sample_rate_hz, c.delay_samples, c.required_margin) != (
            port, sample_rate_hz, delay_samples, required_margin):
        c = sampled_certificate(design, sample_rate_hz, delay_samples, port, required_margin)
    if c.passive:
        return None
    return (f"{port} port not proved passive at {sample_rate_hz:g} Hz with {delay_samples} "
            f"sample(s) delay by the exact sampled-data certificate ({c.verdict}: {c.reason})")


# --- reading and validation --------------------------------------------------------
@dataclass(frozen=True)
class GainFile:
    """A validated gain file (``data`` is the document as read)."""

    path: Path
    data: dict

    @property
    def format_version(self) -> int:
        return self.data["format_version"]

    @property
    def spec_name(self) -> str:
        return self.data["spec"]["name"]

    @property
    def spec_sha256(self) -> str:
        return self.data["spec"]["sha256"]

    @property
    def structure(self) -> Structure:
        s = self.data["structure"]
        return Structure(s["architecture"], s["feedforward"], s["gain_convention"])

    @property
    def plant(self) -> Plant:
        p = self.data["plant"]
        return Plant(**{n: p[n] for n in PLANT_NAMES}, Jh_m=p["nominal"]["J_m"],
                     Bh_m=p["nominal"]["B_m"], Kh=p["nominal"].get("K"),
                     Nh=p["nominal"].get("N"), kind=p.get("kind", "linear"))

    @property
    def gains(self) -> Gains:
        return Gains(**{n: self.data["gains"][n] for n in GAIN_NAMES})

    @property
    def design(self) -> Design:
        return Design(self.plant, self.structure, self.gains)

    @property
    def sample_rate_hz(self) -> float:
        return self.data["discrete"]["sample_rate_hz"]

    @property
    def delay_samples(self) -> int:
        return self.data["discrete"]["delay_samples"]

    @property
    def sections(self) -> dict:
        return {k: (None if v is None else SOS(**v))
                for k, v in self.data["discrete"]["sections"].items()}

    def uncertified_reason(self) -> str | None:
        """None when the design is certified where it runs: the load port passive in
        continuous time and in the sampled-data loop at the file's own rate and delay (the
        single-sinusoid check, then the exact sampled-data certificate, proved, with the
        sampled loop proved stable with the load fixed and free); else why not, in one line.  (A passive spring port implies a
        passive load port, so the load port is the least any deployment needs.)  Read from
        the certificates :func:`read_gain_file` recomputed, never from the file's claims."""
        ce = self.data["certificates"]
        cont, disc = ce["continuous"]["load"], ce["discrete"]["load"]
        if not cont["passive"]:
            return (f"load port not passive in continuous time (margin {cont['margin']:.6g} "
                    f"{units_of(self.plant.kind).damping}; "
                    f"{cont.get('reason') or 'see the certificate'})")
        if not disc["passive"]:
            return (f"load port not passive at {self.sample_rate_hz:g} Hz with "
                    f"{self.delay_samples} sample(s) delay: {disc.get('reason') or 'see the certificate'}")
        return not_proved_reason(self.design, self.sample_rate_hz, self.delay_samples, "load",
                                 cont["required_margin"])


def _fail(where: str, msg: str):
    raise GainFileError(f"{where}: {msg}")


def _map(d, where, keys=None, strict=True) -> dict:
    if not isinstance(d, dict):
        _fail(where or "<root>", f"must be a mapping, got {type(d).__name__}")
    if keys is not None:
        for k in keys:
            if k not in d:
                _fail(f"{where}.{k}" if where else k, "missing key")
        if strict:
            for k in d:
                if k not in keys:
                    _fail(f"{where}.{k}" if where else str(k), "unknown key")
    return d


def _num(v, where, positive=False, nonneg=False, ranged=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        _fail(where, f"must be a number, got {type(v).__name__} {v!r}")
    try:
        v = float(v)
    except OverflowError:
        _fail(where, "is too large a number (check the units)")
    if not math.isfinite(v):
        _fail(where, "must be finite")
    if positive and v <= 0:
        _fail(where, "must be positive")
    if nonneg and v < 0:
        _fail(where, "must be non-negative")
    # a gain, plant value or rate: the spec's supported range (beyond it the filters overflow)
    if ranged and (v > SUPPORTED_MAX or (positive and v < SUPPORTED_MIN)):
        _fail(where, f"is outside the supported range "
                     f"{supported_range_text(SUPPORTED_MIN if positive else 0)} (check the units)")
    return v


def _str(v, where, allowed=None):
    if not isinstance(v, str):
        _fail(where, f"must be a string, got {type(v).__name__}")
    if allowed is not None and v not in allowed:
        _fail(where, f"unknown value {v!r}; expected one of {', '.join(allowed)}")
    return v


def _coeffs(v, where):
    if not isinstance(v, list) or not v:
        _fail(where, "must be a non-empty list of numbers")
    return [_num(c, f"{where}[{i}]") for i, c in enumerate(v)]


def validate_document(doc, source: str = "<gain file>") -> dict:
    """Validate a parsed gain-file document in place; return it (numbers as floats)."""
    try:
        return _validate(doc)
    except GainFileError as e:
        raise GainFileError(f"{source}: {e}") from None


def _validate(doc) -> dict:
    _map(doc, "")
    if "format_version" not in doc:
        _fail("format_version", "missing key (not a synth gain file?)")
    fv = doc["format_version"]
    if isinstance(fv, bool) or not isinstance(fv, int):
        _fail("format_version", f"must be an integer, got {fv!r}")
    if fv not in READ_VERSIONS:
        _fail("format_version", f"unsupported version {fv} (this synth reads "
                                f"{', '.join(map(str, READ_VERSIONS))})")
    _map(doc, "", TOP_KEYS + (("margins",) if fv >= 2 else ())
         + tuple(k for k in ("plant_set", "optimality") if k in doc))
    if doc["kind"] != KIND:
        _fail("kind", f"must be {KIND!r}, got {doc['kind']!r}")
    _str(doc["generator"], "generator")
    sp = _map(doc["spec"], "spec", ("name", "sha256"))
    try:
        check_name(_str(sp["name"], "spec.name"))
    except ValueError as e:
        _fail("spec.name", str(e))
    if not re.fullmatch(r"(?:[0-9a-f]{64})?", _str(sp["sha256"], "spec.sha256")):
        _fail("spec.sha256", "must be 64 lowercase hex digits (or empty)")
    st = _map(doc["structure"], "structure", ("architecture", "feedforward", "gain_convention", "key"))
    arch = _str(st["architecture"], "structure.architecture", ARCHITECTURES)
    ff = _str(st["feedforward"], "structure.feedforward", FEEDFORWARDS)
    _str(st["gain_convention"], "structure.gain_convention", GAIN_CONVENTIONS)
    key = Structure(arch, ff).key
    if st["key"] != key:
        _fail("structure.key", f"{st['key']!r} does not match {arch}/{ff} (expected {key!r})")
    _map(doc["conventions"], "conventions", strict=False)
    g = _map(doc["gains"], "gains", GAIN_NAMES + ("g",))
    for n in GAIN_NAMES + ("g",):
        g[n] = _num(g[n], f"gains.{n}", positive=n in ("f_dob_hz", "q_damping", "g"),
                    nonneg=True, ranged=True)
    _validate_plant(doc)
    dob = arch != "none"
    _validate_blocks(doc, arch, dob)
    _validate_discrete(doc, arch, dob)
    _validate_certificates(doc)
    _consistent(doc)
    if fv >= 2 and doc["margins"] is not None:
        _validate_margins(doc)
    if "plant_set" in doc:
        _validate_plant_set(doc)
    if "optimality" in doc:
        _validate_optimality(doc)
    return _as_derived(doc)


def _validate_optimality(doc) -> None:
    """Schema of the optional ``optimality`` block and its consistency: ``value`` is the
    design's objective (the file's rendered stiffness, or its K_imp), ``upper_bound`` is
    at least ``value``, and ``gap`` = (upper_bound - value)/upper_bound."""
    w = "optimality"
    o = _map(doc["optimality"], w, OPTIMALITY_KEYS)
    obj = _str(o["objective"], f"{w}.objective", BOUND_OBJECTIVES)
    value = _num(o["value"], f"{w}.value", nonneg=True)
    own = doc["rendered_stiffness_N_per_m"] if obj == "rendered_stiffness" else doc["gains"]["K_imp"]
    if not _close(value, own, 1e-7):
        _fail(f"{w}.value", f"{value:.9g} is not the design's {obj} ({own:.9g})")
    upper = _num(o["upper_bound"], f"{w}.upper_bound", positive=True)
    if upper < value:
        _fail(f"{w}.upper_bound", f"{upper:.9g} is below the value {value:.9g}")
    gap = _num(o["gap"], f"{w}.gap", nonneg=True)
    if abs(gap - (upper - value) / upper) > 1e-9:
        _fail(f"{w}.gap", f"{gap:g} is not (upper_bound - value)/upper_bound = "
                          f"{(upper - value) / upper:g}")
    b = o["boxes"]
    if isinstance(b, bool) or not isinstance(b, int) or b < 0:
        _fail(f"{w}.boxes", f"must be a non-negative whole number, got {_short(b)}")
    _str(o["reason"], f"{w}.reason")
    _str(o["relaxation"], f"{w}.relaxation")


def _validate_plant_set(doc) -> None:
    """Schema and ranges of the optional ``plant_set`` block; the file's plant must lie in
    the box (its nominal plant). The proof itself is re-run by :func:`verify_gain_file`."""
    w = "plant_set"
    ps = _map(doc["plant_set"], w, PLANT_SET_KEYS)
    box = _map(ps["box"], f"{w}.box", PLANT_SET_BOX, strict=False)
    _known(box, f"{w}.box", PLANT_SET_BOX + PLANT_SET_OPTIONAL)
    plant = doc["plant"]
    for n in [k for k in PLANT_SET_BOX + PLANT_SET_OPTIONAL if k in box]:
        v = box[n]
        if not isinstance(v, list) or len(v) != 2:
            _fail(f"{w}.box.{n}", "must be [lo, hi]")
        lo = _num(v[0], f"{w}.box.{n}", positive=True, ranged=True)
        hi = _num(v[1], f"{w}.box.{n}", positive=True, ranged=True)
        if lo > hi:
            _fail(f"{w}.box.{n}", f"lo > hi ({lo:g} > {hi:g})")
        own = _file_value(plant, n)
        if isinstance(own, (int, float)) and not lo <= own <= hi:
            _fail(f"{w}.box.{n}", f"the gain file's plant value {own:g} is outside [{lo:g}, {hi:g}]")
    _str(ps["port"], f"{w}.port", PORTS)
    _str(ps["verdict"], f"{w}.verdict", ("passive",))
    _num(ps["required_margin"], f"{w}.required_margin", nonneg=True)
    lb = _num(ps["margin_lower_bound"], f"{w}.margin_lower_bound")
    ub = _num(ps["worst_sampled_margin"], f"{w}.worst_sampled_margin")
    if lb < ps["required_margin"] or lb > ub:
        _fail(f"{w}.margin_lower_bound", f"{lb:g} must lie in [required_margin, "
                                         f"worst_sampled_margin] = [{ps['required_margin']:g}, {ub:g}]")
    if ps["worst_omega"] is not None:
        _num(ps["worst_omega"], f"{w}.worst_omega", nonneg=True)
    wp = _map(ps["worst_plant"], f"{w}.worst_plant", PLANT_SET_BOX, strict=False)
    _known(wp, f"{w}.worst_plant", PLANT_SET_BOX + PLANT_SET_OPTIONAL)
    for n in [k for k in PLANT_SET_BOX + PLANT_SET_OPTIONAL if k in wp]:
        v = _num(wp[n], f"{w}.worst_plant.{n}", positive=True, ranged=True)
        lo, hi = box[n] if n in box else (_file_value(plant, n),) * 2
        if not lo <= v <= hi:
            _fail(f"{w}.worst_plant.{n}", f"{v:g} is outside the box")
    _str(ps["method"], f"{w}.method")
    _str(ps["sampled"], f"{w}.sampled")




def _known(d: dict, where: str, keys) -> None:
    for k in d:
        if k not in keys:
            _fail(f"{where}.{k}", "unknown key")


def _file_value(plant: dict, n: str):
    """A plant-set coordinate's value in a (validated) gain file's ``plant`` block."""
    model = {own: key for key, own in MODEL_OF.items()}   # Jh_m -> J_m, ...
    if n in model:
        return plant["nominal"].get(model[n], plant[model[n]])
    return plant[n]


def _validate_plant(doc) -> None:
    p = _map(doc["plant"], "plant", PLANT_NAMES + ("nominal",), strict=False)
    for k in p:
        if k not in PLANT_NAMES + ("nominal", "kind"):
            _fail(f"plant.{k}", "unknown key")
    if "kind" in p and p["kind"] != "rotary":   # written only for a rotary SEA
        _fail("plant.kind", f"must be 'rotary' (a linear SEA has no kind key), got {_short(p['kind'])}")
    for n in PLANT_NAMES:
        p[n] = _num(p[n], f"plant.{n}", positive=True, ranged=True)
    nom = _map(p["nominal"], "plant.nominal", NOMINAL_KEYS, strict=False)
    _known(nom, "plant.nominal", NOMINAL_KEYS + NOMINAL_OPTIONAL)
    for n in [k for k in NOMINAL_KEYS + NOMINAL_OPTIONAL if k in nom]:
        nom[n] = _num(nom[n], f"plant.nominal.{n}", positive=True, ranged=True)
    doc["rendered_stiffness_N_per_m"] = _num(doc["rendered_stiffness_N_per_m"],
                                             "rendered_stiffness_N_per_m", nonneg=True)
    doc["rendered_ratio"] = _num(doc["rendered_ratio"], "rendered_ratio", nonneg=True)


def _validate_blocks(doc, arch: str, dob: bool) -> None:
    cont = _map(doc["continuous"], "continuous", ("blocks",))
    cbl = _map(cont["blocks"], "continuous.blocks", CONT_BLOCKS)
    for k in CONT_BLOCKS:
        w = f"continuous.blocks.{k}"
        optional = k in ("Q", "P_inv", "F")
        if cbl[k] is None:
            if optional and not dob:
                continue
            _fail(w, f"required for architecture {arch}")
        if optional and not dob:
            _fail(w, "must be null for architecture none")
        b = _map(cbl[k], w, ("num", "den"))
        b["num"], b["den"] = _coeffs(b["num"], f"{w}.num"), _coeffs(b["den"], f"{w}.den")


def _validate_discrete(doc, arch: str, dob: bool) -> None:
    di = _map(doc["discrete"], "discrete", ("sample_rate_hz", "delay_samples", "method",
                                            "prewarp_hz", "derivative_rolloff_hz", "sections"))
    di["sample_rate_hz"] = _num(di["sample_rate_hz"], "discrete.sample_rate_hz", positive=True,
                                ranged=True)
    ds = di["delay_samples"]
    if isinstance(ds, bool) or not isinstance(ds, int) or not 0 <= ds <= MAX_DELAY_SAMPLES:
        _fail("discrete.delay_samples", f"must be an integer in [0, {MAX_DELAY_SAMPLES}] "
                                        f"(as the spec's export.delay_samples), got {_short(ds)}")
    _str(di["method"], "discrete.method")
    if di["prewarp_hz"] is not None:
        di["prewarp_hz"] = _num(di["prewarp_hz"], "discrete.prewarp_hz", positive=True,
                                ranged=True)
    di["derivative_rolloff_hz"] = _num(di["derivative_rolloff_hz"],
                                       "discrete.derivative_rolloff_hz", positive=True,
                                       ranged=True)
    secs = _map(di["sections"], "discrete.sections", DISC_SECTIONS)
    for k in DISC_SECTIONS:
        w = f"discrete.sections.{k}"
        if secs[k] is None:
            if k in ("Q", "F") and not dob:
                continue
            _fail(w, f"required for architecture {arch}")
        if k in ("Q", "F") and not dob:
            _fail(w, "must be null for architecture none")
        s = _map(secs[k], w, SOS_KEYS)
        for c in SOS_KEYS:
            s[c] = _num(s[c], f"{w}.{c}")


def _validate_certificates(doc) -> None:
    ce = _map(doc["certificates"], "certificates", ("continuous", "discrete", "discrete_warning"))
    for kind in ("continuous", "discrete"):
        m = _map(ce[kind], f"certificates.{kind}", PORTS)
        for port in PORTS:
            w = f"certificates.{kind}.{port}"
            c = _map(m[port], w, ("port", "passive", "margin", "worst_omega", "method"), strict=False)
            if c["port"] != port:
                _fail(f"{w}.port", f"must be {port!r}, got {c['port']!r}")
            if not isinstance(c["passive"], bool):
                _fail(f"{w}.passive", "must be true or false")
            c["margin"] = _num(c["margin"], f"{w}.margin")
            if c["worst_omega"] is not None:
                c["worst_omega"] = _num(c["worst_omega"], f"{w}.worst_omega", nonneg=True)
    if ce["discrete_warning"] is not None:
        _str(ce["discrete_warning"], "certificates.discrete_warning")
    rm = _map(ce["continuous"]["load"], "certificates.continuous.load", ("required_margin",),
              strict=False)
    rm["required_margin"] = _num(rm["required_margin"],
                                 "certificates.continuous.load.required_margin", nonneg=True,
                                 ranged=True)


def _validate_margins(doc) -> None:
    """The ``margins`` block: schema, types, ranges and consistency with the file's rate,
    delay and required margin, and the method string of this synth (docs/gain-file.md,
    "Margins").  Cheap: nothing here is a proof; :func:`reprove_margins` proves the values."""
    from .sampled_exact import MARGIN_MAX_DELAY, MARGIN_RATE_FLOOR, margins_method

    w = "margins"
    m = _map(doc["margins"], w, MARGIN_KEYS)
    fs, d0 = doc["discrete"]["sample_rate_hz"], doc["discrete"]["delay_samples"]
    req = doc["certificates"]["continuous"]["load"]["required_margin"]
    if m["port"] != "load":
        _fail(f"{w}.port", f"must be 'load', got {_short(m['port'])}")
    for k, ref in (("sample_rate_hz", fs), ("required_margin", req)):
        v = _num(m[k], f"{w}.{k}")
        if v != ref:
            _fail(f"{w}.{k}", f"{_short(v)} differs from the file's {ref!r}")
        m[k] = v

    def whole(k, lo, hi, null=True):
        v = m[k]
        if v is None and null:
            return None
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            _fail(f"{w}.{k}", f"must be an integer in [{lo}, {hi}]"
                              + (" or null" if null else "") + f", got {_short(v)}")
        return v

    def opt(k, lo, hi):
        if m[k] is None:
            return None
        v = m[k] = _num(m[k], f"{w}.{k}")
        if not lo <= v <= hi:
            _fail(f"{w}.{k}", f"must be in [{lo!r}, {hi!r}] or null, got {v!r}")
        return v

    if m["delay_samples"] != d0 or isinstance(m["delay_samples"], bool):
        _fail(f"{w}.delay_samples", f"{_short(m['delay_samples'])} differs from the file's {d0}")
    top = d0 + MARGIN_MAX_DELAY
    D = whole("max_delay_samples", d0, top)
    nf = whole("max_delay_samples_fail", d0, top)
    if D is not None and nf is not None and nf <= D:
        _fail(f"{w}.max_delay_samples_fail", f"{nf} must exceed max_delay_samples {D}")
    frac = opt("extra_delay_fraction", 0.0, math.nextafter(1.0, 0.0))
    ex = opt("extra_delay_s", 0.0, (top + 1 - d0) / fs)
    if (ex is None) != (frac is None) or (frac is not None and D is None):
        _fail(f"{w}.extra_delay_s", "extra_delay_s and extra_delay_fraction are both set "
                                    "(with max_delay_samples) or both null")
    if frac is not None and abs(ex - (D - d0 + frac) / fs) > 1e-12 * max(ex, 1 / fs):
        _fail(f"{w}.extra_delay_s", f"{ex!r} is not (max_delay_samples - delay_samples + "
                                    f"extra_delay_fraction) / sample_rate_hz")
    ef = opt("extra_delay_fail_s", 0.0, (top + 1 - d0) / fs)
    if ef is not None and ex is not None and ef < ex:
        _fail(f"{w}.extra_delay_fail_s", f"{ef!r} is below the proved extra_delay_s {ex!r}")
    fmin = opt("min_sample_rate_hz", fs * MARGIN_RATE_FLOOR, fs)
    ff = opt("min_sample_rate_fail_hz", 0.0, fs)
    if ff is not None and fmin is not None and ff > fmin:
        _fail(f"{w}.min_sample_rate_fail_hz", f"{ff!r} is above the proved min_sample_rate_hz "
                                              f"{fmin!r}")
    if m["method"] != margins_method():
        _fail(f"{w}.method", "is not the method of this synth's margins (edited, or written "
                             "by another version)")
    whole("proofs", 0, 10_000, null=False)
    if not isinstance(m["reasons"], list) or not all(isinstance(r, str) for r in m["reasons"]):
        _fail(f"{w}.reasons", "must be a list of strings")


def reprove_margins(gf: "GainFile") -> int:
    """Prove each value of the file's ``margins`` block again with the exact sampled-data
    certificate (passive and both loops stable at the file's required margin); raise
    :class:`GainFileError` naming the first value that is not proved.  Returns the number of
    proofs run (0 when the file has no margins).  Seconds per proof."""
    from .sampled_exact import sampled_certificate

    m = gf.data.get("margins")
    if m is None:
        return 0
    fs, d0, req = m["sample_rate_hz"], m["delay_samples"], m["required_margin"]
    design = gf.design
    points = []
    if m["max_delay_samples"] is not None:
        points.append(("margins.max_delay_samples", fs, m["max_delay_samples"], 0.0))
    if m["extra_delay_fraction"] is not None:
        points.append(("margins.extra_delay_s", fs, m["max_delay_samples"],
                       m["extra_delay_fraction"]))
    if m["min_sample_rate_hz"] is not None:
        points.append(("margins.min_sample_rate_hz", m["min_sample_rate_hz"], d0, 0.0))
    done = set()
    for where, f, d, rho in points:
        if (f, d, rho) in done:
            continue
        try:
            c = sampled_certificate(design, f, d, "load", req, delay_fraction=rho)
        except ValueError as e:
            _fail(f"{gf.path}: {where}", str(e))
        if not c.passive:
            _fail(f"{gf.path}: {where}", f"not proved again at {f:g} Hz, {d} + {rho:g} "
                                         f"sample(s) delay ({c.verdict}: {c.reason})")
        done.add((f, d, rho))
    return len(done)


def _close(a, b, rtol=1e-9):
    return abs(a - b) <= rtol * max(abs(a), abs(b), 1e-300)


def _consistent(doc) -> None:
    """The filters in the file are those of its gains (hand edits are caught here)."""
    gf = GainFile(Path(), doc)
    try:
        design = gf.design
        blocks = discretize(design, gf.sample_rate_hz, prewarp=doc["discrete"]["prewarp_hz"] is not None,
                            derivative_rolloff_hz=doc["discrete"]["derivative_rolloff_hz"])
    except ValueError as e:
        _fail("discrete", str(e))
    if doc["discrete"]["prewarp_hz"] is not None and not _close(doc["discrete"]["prewarp_hz"],
                                                                design.gains.f_dob_hz):
        _fail("discrete.prewarp_hz", "must equal gains.f_dob_hz (the Q cutoff) or be null")
    if not _close(doc["gains"]["g"], c_scale(design.plant, design.structure)):
        _fail("gains.g", "does not match the gain convention and the controller's N "
                         "(plant.nominal.N, else plant.N)")
    for k, sec in blocks.sections.items():
        if sec is None:
            continue
        got = doc["discrete"]["sections"][k]
        ref = sec.to_dict()
        scale = max(abs(v) for v in ref.values())
        for c, v in ref.items():
            if abs(got[c] - v) > 1e-9 * scale:
                _fail(f"discrete.sections.{k}.{c}", f"{got[c]!r} does not match the gains "
                      f"(re-discretised: {v!r})")
    for k, tf in continuous_blocks(design).items():
        if tf is None:
            continue
        got = doc["continuous"]["blocks"][k]
        ref = tf.to_dict()
        for part in ("num", "den"):
            if len(got[part]) != len(ref[part]) or not all(
                    _close(a, b) or abs(a - b) <= 1e-300 for a, b in zip(got[part], ref[part])):
                _fail(f"continuous.blocks.{k}.{part}", "does not match the gains")


def _as_derived(doc: dict) -> dict:
    """The document recomputed from the file's inputs, after checking that every field of
    the file equals it (``generator`` aside): what synth uses from here on is what it
    computed itself, never what the file claims."""
    gf = GainFile(Path(), doc)
    di = doc["discrete"]
    try:
        ref = derived_document(gf.design, doc["spec"]["name"], doc["spec"]["sha256"],
                               doc["certificates"]["continuous"]["load"]["required_margin"],
                               di["sample_rate_hz"], di["delay_samples"],
                               prewarp=di["prewarp_hz"] is not None,
                               derivative_rolloff_hz=di["derivative_rolloff_hz"], warn=False,
                               margins=doc.get("margins"),
                               format_version=doc["format_version"],
                               plant_set=doc.get("plant_set"),
                               optimality=doc.get("optimality"))
    except ValueError as e:
        _fail("discrete", str(e))
    ref["generator"] = doc["generator"]
    _same(doc, ref, "")
    return ref


def _same(got, ref, where: str) -> None:
    """``got`` equals ``ref`` (floats to rel. 1e-7 of the larger, or 1e-9 of the largest
    entry of the same list); else a GainFileError naming the first differing field."""
    at = where or "<root>"
    if isinstance(ref, dict):
        if not isinstance(got, dict):
            _fail(at, f"must be a mapping, got {type(got).__name__}")
        for k in ref:
            if k not in got:
                _fail(f"{where}.{k}" if where else k, "missing key")
            _same(got[k], ref[k], f"{where}.{k}" if where else k)
        for k in got:
            if k not in ref:
                _fail(f"{where}.{k}" if where else str(k), "unknown key")
        return
    if isinstance(ref, list):
        if not isinstance(got, list) or len(got) != len(ref):
            _fail(at, "does not match the gains (recomputed list differs in length)")
        scale = max((abs(v) for v in ref if is_number(v)), default=0.0)
        for i, (a, b) in enumerate(zip(got, ref)):
            if is_number(b) and is_number(a) and abs(a - b) <= 1e-9 * scale:
                continue
            _same(a, b, f"{at}[{i}]")
        return
    if is_number(ref) and is_number(got):
        if abs(got - ref) <= 1e-7 * max(abs(got), abs(ref)) or got == ref:
            return
    elif type(got) is type(ref) and got == ref:
        return
    _fail(at, f"{_short(got)} in the file, {_short(ref)} recomputed from its gains, plant and "
              "settings (the file was edited or is corrupt)")


def _short(v) -> str:
    """A value in a gain-file message: :func:`synth.spec.validation.short_repr`, 80 characters."""
    return short_repr(v, 80)


def _unique_pairs(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise GainFileError(f"duplicate key {_short(k)}")
        out[k] = v
    return out


def _json_int(text: str) -> int:
    if len(text) > MAX_INT_DIGITS:
        raise GainFileError(f"an integer of {len(text)} digits is too large a number")
    return int(text)


def read_gain_file(path) -> GainFile:
    """Read, validate and verify a gain file.

    Parameters
    ----------
    path : str or Path
        A regular file (YAML, or JSON if the name ends in ``.json``) of at most 2 MB.

    Returns
    -------
    GainFile
        Its ``data`` is the document recomputed from the file's inputs (certificates,
        discrete coefficients, rendered stiffness), compared field by field with what the
        file says (docs/gain-file.md).

    Raises
    ------
    GainFileError
        A malformed file or any mismatch, with one line naming the field.
    """
    from ..spec.problem import parse_yaml_text

    path = Path(path)
    raw = read_input_file(path, 2_000_000, "gain file", GainFileError)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise GainFileError(f"{path}: not UTF-8 text") from None
    if path.suffix.lower() == ".json":
        try:
            doc = json.loads(text, object_pairs_hook=_unique_pairs, parse_int=_json_int)
        except GainFileError as e:
            raise GainFileError(f"{path}: {e}") from None
        except RecursionError:
            raise GainFileError(f"{path}: invalid JSON: nesting too deep") from None
        except json.JSONDecodeError as e:
            raise GainFileError(f"{path}: invalid JSON at line {e.lineno}, column {e.colno}: {e.msg}") from None
    else:
        try:
            doc = parse_yaml_text(text, str(path))
        except SpecError as e:
            raise GainFileError(str(e)) from None
    return GainFile(path, validate_document(doc, str(path)))


# --- verification against a spec ---------------------------------------------------
def _verify_plant_set(gf: "GainFile", spec, where: str) -> None:
    """A spec with a plant set needs a gain file certified over that very set, and the
    robust certificate is proven again here (the file's claim is never trusted)."""
    rec = gf.data.get("plant_set")
    if not spec.plant.uncertain:
        if rec is not None:
            raise GainFileError(f"{where}: plant_set: the gain file is certified over a set "
                                "of plants, the spec has none")
        return
    if rec is None:
        raise GainFileError(f"{where}: plant_set: missing; the spec describes a set of plants "
                            "and this gain file is not certified over it")
    box = spec.plant_set.to_dict()
    for n in PLANT_SET_BOX + PLANT_SET_OPTIONAL:
        own = rec["box"].get(n, [_file_value(gf.data["plant"], n)] * 2)
        if [float(v) for v in own] != box[n]:
            raise GainFileError(f"{where}: plant_set.box.{n}: {own} in the gain file, "
                                f"{box[n]} in the spec")
    from ..certification.robust import robust_certify

    cert = robust_certify(gf.design, spec.plant_set, rec["port"], spec.safety.margin,
                          time_limit=spec.robust.time_limit_s)
    if not cert.passive:
        raise GainFileError(f"{where}: plant_set: records passive over the set; the robust "
                            f"certificate now says {cert.verdict}: {cert.reason}")
    from .robust_sampled import with_sampled_proof

    cert = with_sampled_proof(cert, gf.design, spec, gf.data["discrete"]["sample_rate_hz"])
    if not cert.sampled_proof.passive:
        raise GainFileError(f"{where}: plant_set: records passive over the set; the "
                            f"sampled-data loop over the set now says {cert.sampled}")


def verify_gain_file(spec, path) -> CheckResult:
    """Re-certify the design of a gain file against ``spec`` (exact test, both ports).

    Raises :class:`GainFileError` when the file was made from another spec (sha256), its
    structure is not one of the spec's, its plant or gain convention differ, a gain lies
    outside the spec's bounds, or its recorded continuous certificates disagree with the
    re-certification.
    """
    gf = read_gain_file(path)
    where = str(gf.path)
    if gf.spec_sha256 != spec.source_hash:
        raise GainFileError(f"{where}: spec.sha256: made from spec {gf.spec_name!r} "
                            f"sha256 {gf.spec_sha256[:12] or '<none>'}..., the given spec "
                            f"{spec.name!r} has sha256 {spec.source_hash[:12] or '<none>'}...")
    st = gf.structure
    c = spec.controller
    if st.architecture not in c.architecture:
        raise GainFileError(f"{where}: structure.architecture: {st.architecture!r} is not among "
                            f"the spec's architectures ({', '.join(c.architecture)})")
    if st.feedforward not in c.feedforward:
        raise GainFileError(f"{where}: structure.feedforward: {st.feedforward!r} is not among "
                            f"the spec's feedforwards ({', '.join(c.feedforward)})")
    if st.gain_convention != c.gain_convention:
        raise GainFileError(f"{where}: structure.gain_convention: {st.gain_convention!r} in the "
                            f"gain file, {c.gain_convention!r} in the spec")
    mismatch = plant_mismatch(gf.plant, spec.plant_model)
    if mismatch:
        raise GainFileError(f"{where}: {mismatch}")
    _verify_plant_set(gf, spec, where)
    g = gf.gains
    for n in ("K_p", "K_d", "f_dob_hz", "B_imp", "K_imp"):
        b, v = c.bound(n), getattr(g, n)
        tol = 1e-12 * max(abs(b.lo), abs(b.hi), 1.0)
        if not b.lo - tol <= v <= b.hi + tol:
            raise GainFileError(f"{where}: gains.{n}: {v!r} outside the spec's [{b.lo:g}, {b.hi:g}]")
    if g.q_damping != c.q_damping:
        raise GainFileError(f"{where}: gains.q_damping: {g.q_damping!r} in the gain file, "
                            f"{c.q_damping!r} in the spec")
    result = check_design(gf.design, spec.safety.margin)
    for port, cert in (("spring", result.spring), ("load", result.load)):
        rec = gf.data["certificates"]["continuous"][port]
        same_req = rec.get("required_margin") == spec.safety.margin
        if (same_req and rec["passive"] != cert.passive) or (
                not _close(rec["margin"], cert.margin) and abs(rec["margin"] - cert.margin) > 1e-9):
            raise GainFileError(
                f"{where}: certificates.continuous.{port}: records passive={rec['passive']}, "
                f"margin {rec['margin']:.9g}; re-certification gives passive={cert.passive}, "
                f"margin {cert.margin:.9g}")
    # the sampled-data certificates at the file's own rate and delay (recomputed on read),
    # at the spec's required margin
    from .checks import with_sampled

    disc = gf.data["certificates"]["discrete"]
    if disc["load"]["required_margin"] != spec.safety.margin:
        disc = None
    return with_sampled(result, gf.sample_rate_hz, gf.delay_samples, spec.safety.margin, disc)

"""synth: safe, high-stiffness controller synthesis for series-elastic actuators.

The public API, imported on first use (``import synth`` loads none of sympy, scipy,
cvxpy, casadi or matplotlib)::

    spec = synth.load_spec("problems/rfsea_icra2020.yaml")
    result = synth.synthesize(spec)                 # SynthesisResult
    cert = synth.certify(design, "load")           # Certificate
    synth.check(spec)                               # fixed designs of a spec
    synth.write_gain_file(path, spec, design, certificates)
    gf = synth.read_gain_file(path)
    sim = synth.simulate(design, spec.simulation)

The modules, one subpackage per pipeline stage, are mapped in ``docs/develop.md``.
"""
from __future__ import annotations

import importlib

__version__ = "0.1.0"

# public name -> the module that defines it
_API = {
    "SynthError": "synth.errors", "SpecError": "synth.errors", "GainFileError": "synth.errors",
    "CertificationError": "synth.errors",
    "Plant": "synth.model.core", "Gains": "synth.model.core", "Structure": "synth.model.core",
    "Design": "synth.model.core", "PortModel": "synth.model.core",
    "ProblemSpec": "synth.spec.problem", "load_spec": "synth.spec.problem",
    "Certificate": "synth.certification.certify", "certify": "synth.certification.certify",
    "check": "synth.certification.check", "check_design": "synth.certification.check",
    "synthesize": "synth.synthesis.synthesize", "SynthesisResult": "synth.synthesis.synthesize",
    "read_gain_file": "synth.deploy.gainfile", "write_gain_file": "synth.deploy.gainfile",
    "simulate": "synth.sim.simulate",
}

__all__ = sorted(_API) + ["__version__"]


def __getattr__(name: str):
    try:
        module = _API[name]
    except KeyError:
        raise AttributeError(f"module 'synth' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups do not come here
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))

"""synth: safe, high-stiffness controller synthesis for series-elastic actuators."""
from .errors import SynthError, SpecError, GainFileError, CertificationError
from .model.core import Plant, Gains, Structure, Design, PortModel
from .spec.problem import ProblemSpec, load_spec
from .certification.certify import Certificate, certify
from .certification.check import check, check_design

__version__ = "0.1.0"

__all__ = ["SynthError", "SpecError", "GainFileError", "CertificationError", "Plant", "Gains",
           "Structure", "Design", "PortModel", "ProblemSpec", "load_spec", "Certificate",
           "certify", "check", "check_design", "__version__"]

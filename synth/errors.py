"""The synth exception family (rooted in one type, as python-control does)."""


class SynthError(Exception):
    """Base class of every error synth raises on purpose."""


class SpecError(SynthError):
    """The problem spec is malformed; the message names the field and the problem."""


class GainFileError(SynthError):
    """A gain file is malformed or does not match the spec it is checked against."""


class CertificationError(SynthError):
    """A certificate could not be computed (never raised for a *negative* verdict)."""


class OutputExistsError(SynthError):
    """An output file exists and ``--force`` was not given."""


class NotCertifiedError(SynthError):
    """A design is not certified where it would run (its rate and delay), so no deployable
    artefact is written for it (exit code 1 at the command line)."""


class OutputError(SynthError):
    """An output cannot be written (a link or directory at the target, a missing or
    read-only directory, a full disk, a file-size limit); the message names the path."""

"""The one writer of every output file synth makes (gain files, C/ros2 exports, simulation
series and figures, validation documents, the reproduction's files).

:func:`write_atomic` never follows a symbolic link and never leaves a partial file:

- a symbolic link at the target is refused, ``--force`` or not (a link, even a dangling
  one, is the classic way to make a program write over a file it never meant to touch);
- a directory at the target is refused;
- the data go to a temporary file in the target's directory, which is then linked into
  place (``link(2)`` fails if anything, a link included, appeared at the target meanwhile:
  O_EXCL semantics) or, with ``force``, renamed over it (``rename(2)`` replaces a link
  itself, never the file it points to);
- the directory must exist and be writable;
- a full disk (ENOSPC), a file-size limit (EFBIG, ``ulimit -f``), a read-only file system
  (EROFS) or a permission error (EACCES) is one :class:`synth.errors.OutputError` line naming
  the path; the temporary file is removed.

Figures and tables are rendered to bytes in memory first (``io.BytesIO``) and written here,
so matplotlib and numpy never open an output path themselves.
"""
from __future__ import annotations

import errno
import os
from pathlib import Path
import tempfile

from ..errors import OutputError, OutputExistsError

_REASONS = {errno.ENOSPC: "no space left on the device (disk full)",
            errno.EFBIG: "file too large (file-size limit, ulimit -f)",
            errno.EROFS: "read-only file system",
            errno.EACCES: "permission denied",
            errno.EPERM: "operation not permitted",
            errno.EDQUOT: "disk quota exceeded",
            errno.ENAMETOOLONG: "file name too long",
            errno.EISDIR: "is a directory",
            errno.ENOTDIR: "a component of the path is not a directory"}


def _reason(e: OSError) -> str:
    return _REASONS.get(e.errno, e.strerror or type(e).__name__)


def check_output(path, force: bool) -> Path:
    """Refuse ``path`` as an output before any work is done; return it as a Path.

    The same checks :func:`write_atomic` makes again at write time (the file system can
    change in between): no symbolic link, no directory, no existing file without ``force``,
    an existing writable parent directory.

    Raises
    ------
    synth.errors.OutputExistsError
        ``path`` exists and not ``force``.
    synth.errors.OutputError
        ``path`` is a link or a directory, or its directory is missing or not writable.
    """
    path = Path(path)
    if path.is_symlink():
        raise OutputError(f"{path}: is a symbolic link; synth never writes through a link "
                          f"(remove it first)")
    if path.is_dir():
        raise OutputError(f"{path}: is a directory")
    if path.exists() and not force:
        raise OutputExistsError(f"{path}: exists (use --force to overwrite)")
    parent = path.parent
    if not parent.is_dir():
        raise OutputError(f"{parent}: no such directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{path}: directory {parent} is not writable")
    return path


def write_atomic(path, data, force: bool = False) -> Path:
    """Write ``data`` (str, UTF-8 encoded, or bytes) to ``path`` atomically; return the path.

    Parameters
    ----------
    path : str or Path
        The output file.
    data : str or bytes
        The complete contents.
    force : bool
        Replace an existing regular file (never a link or a directory).

    Raises
    ------
    synth.errors.OutputExistsError
        ``path`` exists (or appeared while writing) and not ``force``.
    synth.errors.OutputError
        Anything else that stops the write, in one line naming the path.
    """
    path = check_output(path, force)
    if isinstance(data, str):
        data = data.encode("utf-8")
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name[:200]}.", suffix=".tmp")
    except OSError as e:
        raise OutputError(f"{path}: cannot write: {_reason(e)}") from None
    try:
        try:
            umask = os.umask(0)
            os.umask(umask)
            os.fchmod(fd, 0o666 & ~umask)  # mkstemp makes 0600; an output is an ordinary file
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as e:
            raise OutputError(f"{path}: cannot write: {_reason(e)}; no file written") from None
        _place(tmp, path, force)
    finally:
        if os.path.lexists(tmp):
            os.unlink(tmp)
    return path


def _place(tmp: str, path: Path, force: bool) -> None:
    exists = OutputExistsError(f"{path}: exists (use --force to overwrite)")
    try:
        if force:
            if path.is_symlink():       # appeared since check_output
                raise OutputError(f"{path}: is a symbolic link; synth never writes through a "
                                  f"link (remove it first)")
            os.replace(tmp, path)       # replaces a link itself, never its target
            return
        try:
            os.link(tmp, path)          # atomic, never clobbers, never follows a link
            return
        except FileExistsError:
            raise exists from None
        except OSError as e:
            if e.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.EXDEV, errno.EMLINK):
                raise
        # no hard links on this file system: reserve the name exclusively, then rename
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
        except FileExistsError:
            raise exists from None
        os.close(fd)
        try:
            os.replace(tmp, path)
        except OSError:
            os.unlink(path)
            raise
    except IsADirectoryError:
        raise OutputError(f"{path}: is a directory") from None
    except OSError as e:
        raise OutputError(f"{path}: cannot write: {_reason(e)}; no file written") from None

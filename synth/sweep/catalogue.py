"""The motor catalogue of ``sweep.motors``: a small CSV file, read safely.

Columns (header row required, any order): ``name``, ``J_m`` [kg m^2], ``B_m`` [N m s/rad],
optional ``rated_torque`` [N m] and ``mass`` [kg].  Lines starting with ``#`` are comments.
The file is read only if it is a regular file that is not a symbolic link, of at most
1 MB and 10,000 motors; every error is one line ``FILE:ROW:COLUMN: field: problem``.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
import io
import math
from pathlib import Path
from typing import Optional

from ..errors import SpecError
from ..spec.problem import MAX_NAME_LENGTH, SUPPORTED_MAX, SUPPORTED_MIN, read_input_file, supported_range_text
from ..spec.validation import suggestion

REQUIRED, OPTIONAL = ("name", "J_m", "B_m"), ("rated_torque", "mass")
MAX_BYTES, MAX_MOTORS = 1_000_000, 10_000


@dataclass(frozen=True)
class Motor:
    name: str
    J_m: float                       # [kg m^2]
    B_m: float                       # [N m s/rad]
    rated_torque: Optional[float] = None  # [N m]
    mass: Optional[float] = None     # [kg]


def motors_path(spec_path: Path, name: str) -> Path:
    """The catalogue ``name`` (``sweep.motors``) relative to the spec file's directory."""
    return Path(spec_path).parent / name


def read_motors(path: Path) -> tuple[Motor, ...]:
    """The motors of the CSV file ``path``, or :class:`SpecError` with one line naming
    ``path:row:column`` and the field."""
    path = Path(path)
    if path.is_symlink():
        raise SpecError(f"{path}: is a symbolic link; a motor catalogue is read only from a "
                        "regular file (give the file itself)")
    raw = read_input_file(path, MAX_BYTES, "motor catalogue")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise SpecError(f"{path}: not UTF-8 text") from None
    if "\0" in text:
        raise SpecError(f"{path}: contains NUL bytes; not a CSV text file")
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    header, motors, names = None, [], {}
    try:
        for cells in reader:
            row = reader.line_num
            if not cells or all(not c.strip() for c in cells) or cells[0].lstrip().startswith("#"):
                continue
            cells = [c.strip() for c in cells]
            if header is None:
                header = _header(path, row, cells)
                continue
            if len(cells) != len(header):
                raise SpecError(f"{path}:{row}: has {len(cells)} columns, the header {len(header)}")
            m = _motor(path, row, dict(zip(header, cells)), header)
            if m.name in names:
                raise SpecError(f"{path}:{row}:1: name: motor {m.name!r} repeats row {names[m.name]}")
            names[m.name] = row
            motors.append(m)
            if len(motors) > MAX_MOTORS:
                raise SpecError(f"{path}:{row}: more than {MAX_MOTORS} motors")
    except csv.Error as e:
        raise SpecError(f"{path}:{reader.line_num}: invalid CSV: {e}") from None
    if header is None:
        raise SpecError(f"{path}: no header row (expected {', '.join(REQUIRED + OPTIONAL)})")
    if not motors:
        raise SpecError(f"{path}: lists no motor")
    return tuple(motors)


def _header(path, row, cells) -> list[str]:
    known = REQUIRED + OPTIONAL
    for col, c in enumerate(cells, 1):
        if c not in known:
            hint = suggestion(c, list(known))
            raise SpecError(f"{path}:{row}:{col}: unknown column {c[:40]!r}"
                            + (f"; did you mean {hint}?" if hint else
                               f"; expected {', '.join(known)}"))
        if cells.index(c) != col - 1:
            raise SpecError(f"{path}:{row}:{col}: column {c!r} appears twice")
    missing = [c for c in REQUIRED if c not in cells]
    if missing:
        raise SpecError(f"{path}:{row}: missing column {missing[0]!r} (required: {', '.join(REQUIRED)})")
    return cells


def _motor(path, row, values: dict, header: list) -> Motor:
    def where(key):
        return f"{path}:{row}:{header.index(key) + 1}: {key}"

    name = values["name"]
    if not name:
        raise SpecError(f"{where('name')}: must not be empty")
    if len(name) > MAX_NAME_LENGTH or not name.isprintable():
        raise SpecError(f"{where('name')}: must be printable text of at most {MAX_NAME_LENGTH} characters")
    out = {"name": name}
    for key in ("J_m", "B_m", "rated_torque", "mass"):
        cell = values.get(key, "")
        if cell == "" and key in OPTIONAL:
            out[key] = None
            continue
        try:
            x = float(cell)
        except ValueError:
            raise SpecError(f"{where(key)}: must be a number, got {cell[:40]!r}") from None
        if not math.isfinite(x) or x <= 0:
            raise SpecError(f"{where(key)}: must be a positive finite number, got {cell[:40]!r}")
        if not SUPPORTED_MIN <= x <= SUPPORTED_MAX:
            raise SpecError(f"{where(key)}: is outside the supported range {supported_range_text()} "
                            "(check the units)")
        out[key] = x
    return Motor(**out)

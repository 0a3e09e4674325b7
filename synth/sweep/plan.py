"""A sweep's candidates: the spec's ``sweep:`` section expanded (Cartesian product).

Each candidate is a plain dict (it travels to Dask workers by pickle): its plant values,
its motor (name, rated torque, mass, or None), the complete spec of that candidate (the
spec's own YAML mapping with the plant values replaced and ``sweep`` removed, so
:func:`synth.spec.problem.spec_from_dict` gives exactly what ``synth synthesize`` reads
from that candidate written as a file), and its key: the SHA-256 of that spec, the motor
and synth's version.  The key names the candidate's finished part on disk; a value added
to a list leaves the keys of the other candidates unchanged, so a rerun reuses them.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
import hashlib
import itertools
import json
from pathlib import Path

from .. import __version__
from ..errors import SpecError
from ..spec.problem import ProblemSpec, load_spec, parse_yaml_text
from ..spec.sweep import MAX_CANDIDATES, PLANT_KEYS
from .catalogue import motors_path, read_motors


@dataclass(frozen=True)
class Plan:
    spec: ProblemSpec                # the validated spec (with its sweep section)
    source: str                      # the spec file, as given
    candidates: tuple[dict, ...]
    structures: tuple[tuple[str, str], ...]   # (architecture, feedforward) in spec order


def candidate_key(spec_dict: dict, motor: dict | None) -> str:
    """SHA-256 of the candidate's spec, its motor and synth's version (canonical JSON)."""
    blob = json.dumps({"spec": spec_dict, "motor": motor, "synth": __version__},
                      sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()


def load_plan(path: str | Path) -> Plan:
    """The candidates of the spec file ``path``; :class:`SpecError` (one line) if the spec,
    its ``sweep:`` section or its motor catalogue is bad, or the spec has no ``sweep:``."""
    path = Path(path)
    spec = load_spec(path)
    if spec.sweep is None:
        raise SpecError(f"{path}: sweep: missing; synth sweep needs a sweep: section "
                        "(docs/sweep.md)")
    # the same bytes load_spec read were hashed into spec.source_hash; parse them again as
    # the plain mapping each candidate's spec is built from
    raw = path.read_bytes()
    if hashlib.sha256(raw).hexdigest() != spec.source_hash:
        raise SpecError(f"{path}: changed while it was read; run again")
    data = parse_yaml_text(raw.decode("utf-8"), str(path))
    base = {k: v for k, v in data.items() if k != "sweep"}
    lists = spec.sweep.plant.lists()
    motors = [None]
    if spec.sweep.motors is not None:
        motors = list(read_motors(motors_path(path, spec.sweep.motors)))
    n = spec.sweep.plant_candidates() * len(motors)
    if n > MAX_CANDIDATES:
        raise SpecError(f"{path}: sweep: {n} candidates; at most {MAX_CANDIDATES}")
    keys = list(lists)
    structures = tuple((s.architecture, s.feedforward) for s in spec.controller.structures())
    candidates = []
    for motor in motors:
        for values in itertools.product(*(lists[k] for k in keys)):
            d = copy.deepcopy(base)
            plant = d["plant"]
            plant.update(zip(keys, values))
            m = None
            if motor is not None:
                plant["J_m"], plant["B_m"] = motor.J_m, motor.B_m
                m = {"name": motor.name, "rated_torque": motor.rated_torque, "mass": motor.mass}
            params = {k: float(plant[k]) for k in PLANT_KEYS}
            candidates.append({"key": candidate_key(d, m), "params": params, "motor": m,
                               "spec": d, "source": f"{path}[candidate {len(candidates)}]",
                               "structures": structures})
    return Plan(spec, str(path), tuple(candidates), structures)

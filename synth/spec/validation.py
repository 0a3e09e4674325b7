"""One way of reporting a pydantic validation error, for every input schema of synth.

An error becomes one line naming the dotted field and the problem.  An unknown key is
reported before anything else it may explain (a typo of a required key also makes that key
"missing"), with the closest known key of the same mapping suggested::

    plant.B_L: unknown key; did you mean B_l?
"""
from __future__ import annotations

import difflib
import typing

from pydantic import BaseModel, ValidationError


def is_number(v) -> bool:
    """An int or float that is not a bool."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def short_repr(v, limit: int = 60) -> str:
    """``repr(v)``, cut to ``limit`` characters (an error message stays one line)."""
    r = repr(v)
    return r if len(r) <= limit else r[:limit - 3] + "..."


def loc_part(p) -> str:
    """One component of an error location, escaped so the message stays one line."""
    t = str(p)
    if t.isprintable() and len(t) <= 60:
        return t
    return short_repr(t)


def _models_in(annotation) -> list[type[BaseModel]]:
    """The pydantic models an annotation can hold (through Optional, Union, list, dict)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    found = []
    for arg in typing.get_args(annotation):
        found += _models_in(arg)
    return found


def known_keys(model: type[BaseModel] | None, loc: tuple) -> list[str]:
    """The keys of the mapping at ``loc`` (a path of field names and indices) below ``model``."""
    models = [model] if model is not None else []
    for part in loc:
        if isinstance(part, int):   # an index into a list: the same models
            continue
        models = [sub for m in models if part in m.model_fields
                  for sub in _models_in(m.model_fields[part].annotation)]
    keys = []
    for m in models:
        keys += [n for n in m.model_fields if n not in keys]
    return keys


def suggestion(key: str, keys: list[str]) -> str | None:
    """The known key ``key`` most plausibly meant: same letters in another case first,
    else the closest by :func:`difflib.get_close_matches` (ratio >= 0.6)."""
    same = [k for k in keys if k.lower() == key.lower() and k != key]
    if same:
        return same[0]
    close = difflib.get_close_matches(key, keys, n=1, cutoff=0.6)
    return close[0] if close else None


def format_validation_error(err: ValidationError, model: type[BaseModel] | None = None,
                            prefix: tuple = ()) -> str:
    """One line for ``err`` (raised validating ``model``; ``prefix``: the location of that
    model in the document): ``field: problem``, plus how many more errors there are."""
    errors = err.errors()
    extra = [e for e in errors if e["type"] == "extra_forbidden"]
    e = extra[0] if extra else errors[0]
    loc = ".".join(loc_part(p) for p in (*prefix, *e["loc"]) if p != "")
    msg = e["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if e["type"] == "extra_forbidden":
        msg = "unknown key"
        key = e["loc"][-1] if e["loc"] else None
        if isinstance(key, str):
            hint = suggestion(key, known_keys(model, tuple(e["loc"][:-1])))
            if hint is not None:
                msg += f"; did you mean {hint}?"
    elif e["type"] in ("model_type", "dict_type"):
        msg = f"must be a mapping of keys to values, got {type(e.get('input')).__name__}"
    elif e["type"] == "missing":
        msg = "missing required key"
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    return f"{loc or '<root>'}: {msg}{more}"

"""The public API documents every argument (numpydoc Parameters / Returns), as
python-control's docstring test does: an argument added without a line in the docstring
fails here."""
from __future__ import annotations

import importlib
import inspect
import re

import pytest

from synth import _API as API

FUNCTIONS = sorted(n for n, m in API.items()
                   if inspect.isfunction(getattr(importlib.import_module(m), n)))


def _section(doc: str, title: str) -> str | None:
    m = re.search(rf"^{title}\n-+\n(.*?)(?=^\w[\w ]*\n-+\n|\Z)", doc, re.S | re.M)
    return None if m is None else m.group(1)


def documented_parameters(doc: str) -> set[str] | None:
    """Names listed in the numpydoc Parameters section (``a, b : type`` lines)."""
    body = _section(doc, "Parameters")
    if body is None:
        return None
    names = set()
    for line in body.splitlines():
        m = re.match(r"(\*{0,2}\w+(?:, \*{0,2}\w+)*) :", line)   # unindented "a, b : type"
        if m:
            names |= {n.strip().lstrip("*") for n in m.group(1).split(",")}
    return names


def test_the_parser_finds_what_is_missing():
    doc = ("Summary.\n\nParameters\n----------\nx, y : float\n    Two, as in the paper :\n"
           "    more : text.\n\nReturns\n-------\nint\n")
    assert documented_parameters(doc) == {"x", "y"}
    assert documented_parameters("Summary only.") is None


@pytest.mark.parametrize("name", FUNCTIONS)
def test_public_function_documents_every_argument(name):
    fn = getattr(importlib.import_module(API[name]), name)
    doc = inspect.getdoc(fn) or ""
    params = [p for p in inspect.signature(fn).parameters if p not in ("self", "cls")]
    names = documented_parameters(doc)
    assert names is not None, f"{name}: no numpydoc Parameters section"
    missing = [p for p in params if p not in names]
    assert not missing, f"{name}: arguments not documented: {missing}"
    assert not names - set(params), f"{name}: documents arguments it does not take: {names - set(params)}"
    assert _section(doc, "Returns") is not None, f"{name}: no Returns section"

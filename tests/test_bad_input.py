"""Bad input: the malformed-spec corpus through the real CLI, and a fuzz test of the loader.

Every corpus file in ``tests/corpus/specs`` must give exit code 2, exactly one line on
stderr that contains the fragment listed in ``tests/corpus/specs/expected.yaml`` (it
names the field), no traceback, and no file created or modified in the working
directory.  The fuzz test mutates a valid spec (as a dict and as text): only
:class:`synth.errors.SpecError` may escape the loader, always with a one-line message.
"""
from __future__ import annotations

import copy
import datetime
import hashlib
import math
import os
from pathlib import Path
import shutil
import subprocess
import sys

from hypothesis import HealthCheck, given, settings, strategies as st
import pytest
import yaml

from synth.errors import SpecError
from synth.spec.problem import ProblemSpec, load_spec, parse_yaml_text, spec_from_dict

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "corpus" / "specs"
EXPECTED = yaml.safe_load((CORPUS / "expected.yaml").read_text())
CASES = sorted(p.name for p in CORPUS.glob("*.yaml") if p.name != "expected.yaml")
VALID = ROOT / "problems" / "rfsea_fixed.yaml"


def test_corpus_and_expectations_match():
    assert sorted(EXPECTED) == CASES
    assert len(CASES) >= 30


def _snapshot(d: Path) -> dict:
    return {str(p.relative_to(d)): (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
            for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("name", CASES)
def test_corpus_case_through_the_cli(name, tmp_path):
    shutil.copy(CORPUS / name, tmp_path / name)
    (tmp_path / "precious.txt").write_text("a user's file next to the spec\n")
    before = _snapshot(tmp_path)
    env = {**os.environ, "COLUMNS": "80"}  # a narrow terminal must not wrap the error line
    env.pop("SYNTH_DEBUG", None)
    r = subprocess.run([sys.executable, "-m", "synth", "check", name], cwd=tmp_path,
                       capture_output=True, timeout=120, env=env)
    stderr = r.stderr.decode("utf-8", "replace")
    assert r.returncode == 2, (name, r.returncode, stderr)
    lines = stderr.splitlines()
    assert len(lines) == 1, (name, stderr)
    assert lines[0].startswith(f"synth: error: {name}: "), lines[0]
    assert EXPECTED[name] in lines[0], (name, lines[0])
    assert "Traceback" not in stderr and "Traceback" not in r.stdout.decode("utf-8", "replace")
    assert r.stdout == b""
    assert _snapshot(tmp_path) == before, name  # nothing created, modified or deleted


def test_valid_spec_still_loads():
    spec = load_spec(VALID)
    assert isinstance(spec, ProblemSpec) and spec.plant.K == 141350.0


def test_object_tag_is_not_executed(tmp_path):
    """The !!python/object/apply tag must not run: it would create 'pwned' in cwd."""
    text = (CORPUS / "python_object_tag.yaml").read_text()
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        with pytest.raises(SpecError, match="plant.K: YAML tag"):
            parse_yaml_text(text)
    finally:
        os.chdir(cwd)
    assert not (tmp_path / "pwned").exists()


# --- fuzz: only SpecError escapes, with one line ----------------------------------------

BASE = yaml.safe_load(VALID.read_text())
BASE.update({"solver": {"name": "ipopt", "options": {"ipopt.print_level": 0}, "starts": 3,
                        "seed": 1, "max_rounds": 4,
                        "grid": {"omega_min": 1e-3, "omega_max": 1e5, "points": 60}},
             "export": {"sample_rate_hz": 1000.0, "enforce_discrete": False,
                        "delay_samples": 1},
             "objective": "rendered_stiffness"})
FUZZ = settings(max_examples=int(os.environ.get("SYNTH_FUZZ_EXAMPLES", "300")), deadline=None,
                suppress_health_check=[HealthCheck.too_slow])

scalars = st.one_of(
    st.none(), st.booleans(),
    st.integers(), st.integers(min_value=-10**400, max_value=10**400),
    st.floats(), st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -0.0, 5e-324]),
    st.text(max_size=12), st.binary(max_size=8), st.dates(),
    st.sampled_from(["none", "dobm", "load", "1.0", "nan", "1e400", "", "\n", "\x00",
                     "zero", "raw", [], {}]),
)
values = st.recursive(scalars, lambda c: st.one_of(
    st.lists(c, max_size=4), st.tuples(c, c),
    st.dictionaries(st.one_of(st.text(max_size=6), st.integers()), c, max_size=3)),
    max_leaves=6)


def _paths(d, prefix=()):
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            out.append(prefix + (k,))
            out += _paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out.append(prefix + (i,))
            out += _paths(v, prefix + (i,))
    return out


PATHS = _paths(BASE)


@st.composite
def mutated_specs(draw):
    d = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(PATHS))
        parent = d
        try:
            for k in path[:-1]:
                parent = parent[k]
            key = path[-1]
            parent[key]  # noqa: B018 - the path may have been removed by an earlier mutation
        except (KeyError, IndexError, TypeError):
            continue
        if not isinstance(parent, (dict, list)):   # an earlier mutation put a tuple there
            continue
        op = draw(st.sampled_from(["replace", "delete", "add", "rename"]))
        if op == "replace":
            parent[key] = draw(values)
        elif op == "delete":
            del parent[key]
        elif op == "add" and isinstance(parent, dict):
            parent[draw(st.one_of(st.text(max_size=8), st.integers()))] = draw(values)
        elif op == "rename" and isinstance(parent, dict):
            parent[draw(st.text(max_size=8))] = parent.pop(key)
    return d


def _only_spec_errors(fn, *args):
    try:
        fn(*args)
    except SpecError as e:
        msg = str(e)
        assert msg and "\n" not in msg and "\r" not in msg, repr(msg)
        return msg
    return None


@FUZZ
@given(mutated_specs())
def test_fuzz_spec_from_dict(data):
    _only_spec_errors(spec_from_dict, data)


@FUZZ
@given(mutated_specs())
def test_fuzz_yaml_roundtrip(data):
    """The mutated dict as YAML text (where representable) through the text loader."""
    try:
        text = yaml.safe_dump(data, allow_unicode=True)
    except yaml.YAMLError:
        return
    _only_spec_errors(lambda t: spec_from_dict(parse_yaml_text(t)), text)


VALID_TEXT = VALID.read_text()


@FUZZ
@given(st.data())
def test_fuzz_yaml_text_mutations(data):
    """Truncate, splice and insert characters anywhere in a valid spec's text."""
    text = VALID_TEXT
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(text)))
        op = data.draw(st.sampled_from(["truncate", "insert", "delete", "dup"]))
        if op == "truncate":
            text = text[:i]
        elif op == "insert":
            text = text[:i] + data.draw(st.one_of(
                st.text(max_size=6),
                st.sampled_from(["!!python/object:os.system ", "&a ", "*a", "[", "]", "{",
                                 ": ", "\t", "---\n", "? ", "- ", "!!binary ", "'", '"',
                                 "1e999", ".nan", "~", "<<: *a\n"]))) + text[i:]
        elif op == "delete":
            j = data.draw(st.integers(i, min(len(text), i + 20)))
            text = text[:i] + text[j:]
        else:
            j = data.draw(st.integers(i, min(len(text), i + 40)))
            text = text[:j] + text[i:j] + text[j:]
    _only_spec_errors(lambda t: spec_from_dict(parse_yaml_text(t)), text)


@pytest.mark.parametrize("value", [10**400, -10**400, b"141350", datetime.date(2020, 1, 1),
                                   "141350", True, [1.0, 2.0, 3.0], [2.0, 1.0], {"a": 1}, math.nan,
                                   1e300])
def test_plant_number_rejects(value):
    """Regression: a huge int raised OverflowError and bytes (!!binary) were accepted.  A
    list is an interval [lo, hi] (docs/robust.md): three entries or lo > hi are refused."""
    d = copy.deepcopy(BASE)
    d["plant"]["K"] = value
    with pytest.raises(SpecError, match=r"plant\.K: "):
        spec_from_dict(d)


@pytest.mark.parametrize("value", [10**400, [0, 10**400], [b"1", 2.0]])
def test_controller_range_rejects(value):
    d = copy.deepcopy(BASE)
    d["controller"]["K_imp"] = value
    with pytest.raises(SpecError, match=r"controller\.K_imp: "):
        spec_from_dict(d)


@pytest.mark.parametrize("section,key,value", [
    ("solver", "starts", "3"), ("solver", "starts", True), ("solver", "seed", -1),
    ("export", "sample_rate_hz", "1000"), ("export", "delay_samples", -5),
    ("export", "enforce_discrete", "yes")])
def test_strict_sections_reject(section, key, value):
    """Regression: strings and booleans were coerced to numbers outside plant/controller."""
    d = copy.deepcopy(BASE)
    d[section][key] = value
    with pytest.raises(SpecError, match=rf"{section}\.{key}: "):
        spec_from_dict(d)

"""The documentation site builds with warnings as errors, and its reference pages match the code."""
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_mkdocs_build_strict(tmp_path):
    """Any mkdocs warning fails.  No ``-q``: it raises the log level above WARNING, so the
    strict mode never sees a warning (a broken anchor passed that way)."""
    # mkdocs is in the test extra (pyproject.toml), so CI has it: no skip
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict",
                        "-f", str(ROOT / "mkdocs.yml"), "-d", str(tmp_path / "site")],
                       capture_output=True, text=True, cwd=ROOT)
    log = r.stdout + r.stderr
    assert r.returncode == 0, log
    assert "WARNING" not in log, log
    assert (tmp_path / "site" / "reproduction" / "index.html").exists()


def _fields(model, prefix=""):
    """Every key of a pydantic spec model, dotted, recursing into nested spec models."""
    from pydantic import BaseModel

    out = []
    for name, f in model.model_fields.items():
        ann = f.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            out += _fields(ann, prefix + name + ".")
        else:
            out.append(prefix + name)
    return out


def test_spec_reference_lists_every_key():
    """docs/spec.md names every key of ProblemSpec; docs/simulation.md every key of its
    ``simulation`` section."""
    from synth.spec.problem import ProblemSpec

    pages = {"spec": (ROOT / "docs" / "spec.md").read_text(),
             "simulation": (ROOT / "docs" / "simulation.md").read_text()}
    missing = []
    for key in _fields(ProblemSpec):
        if key == "source_hash":
            continue
        # the simulation section (typed, validated when the spec loads) has its own page
        text = pages["simulation" if key.startswith("simulation.") else "spec"]
        leaf = key.split(".")[-1]
        # a key is documented as `leaf` in its section, or with its dotted sub-path
        # (or as `.leaf` after its sibling in a table row: "`disturbance.a`, `.b`")
        if all(f"`{form}`" not in text for form in (leaf, key.split(".", 1)[-1], "." + leaf)):
            missing.append(key)
    assert not missing, f"docs/spec.md does not document: {missing}"


def test_reproduction_page_quotes_the_benchmark():
    """The numbers of docs/reproduction.md's main table are those of the last full run."""
    bench = json.loads((ROOT / "benchmarks" / "results" / "reproduce_paper.json").read_text())
    text = (ROOT / "docs" / "reproduction.md").read_text()
    for row in bench["stiff_results"]:
        if not row.get("paper"):
            continue
        for port in ("spring", "load"):
            v = row[f"{port}_k_imp_ratio"]
            assert f"{v:.4g}" in text, (row["structure"], port, v)
    for fig in ("max_stiff_no_cff", "max_stiff_compare", "z-region_cff_comparison"):
        assert f"img/reproduction/{fig}.png" in text
        assert (ROOT / "docs" / "img" / "reproduction" / f"{fig}.png").exists()


def test_cli_reference_matches_the_commands():
    """docs/cli.md lists every command and option as the code defines them (regenerate with
    ``python scripts/cli_reference.py``)."""
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "cli_reference.py"), "--check"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


def test_develop_page_maps_every_module():
    """docs/develop.md has a row for every module of synth/ (issue: one house for the physics)."""
    text = (ROOT / "docs" / "develop.md").read_text()
    missing = [str(p.relative_to(ROOT)) for p in sorted((ROOT / "synth").rglob("*.py"))
               if p.name != "__init__.py" and f"`{p.relative_to(ROOT)}`" not in text]
    assert not missing, f"docs/develop.md does not map: {missing}"


def soundness_row(s) -> str:
    """The summary row of docs/certification.md's soundness table, from the benchmark JSON."""
    return (f"| {s['designs']} | {s['synth_passive']} | {s['reference_passive']} | {s['agree']} "
            f"| {s['false_passive']} | {s['safe_disagreements']} "
            f"| {s['safe_explained_by_witness']} | {s['stability_mismatch']} "
            f"| {s['margin_overstated']} | {s['errors']} |")


def test_soundness_section_quotes_the_benchmark():
    """docs/certification.md's soundness table is the committed run of bench_soundness.py,
    and that run found no false "passive"."""
    bench = json.loads((ROOT / "benchmarks" / "results" / "soundness.json").read_text())
    s = bench["summary"]
    assert s["false_passive"] == 0
    text = (ROOT / "docs" / "certification.md").read_text()
    assert soundness_row(s) in text
    sampled = json.loads((ROOT / "benchmarks" / "results" / "soundness_sampled.json").read_text())
    ss = sampled["sampled"]["summary"]
    assert ss["false_passive"] == 0
    assert (f"| {ss['designs']} | {ss['passive']} | {ss['not_passive']} | {ss['unknown']} "
            f"| {ss['false_passive']} | {ss['safe_disagreements']} |") in \
        (ROOT / "docs" / "sampled-data.md").read_text()

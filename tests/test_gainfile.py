"""synth.deploy.gainfile: write / read / verify, atomicity, rejection of malformed files."""
import json
import re
import os
import shutil
import warnings
from pathlib import Path

import pytest
import yaml
from numpy.testing import assert_allclose

from synth.deploy import gainfile as gfm, writer
from synth.certification.check import check
from synth.deploy.discrete import DiscretePassivityWarning
from synth.errors import GainFileError, OutputError, OutputExistsError
from synth.deploy.gainfile import gain_file_name, read_gain_file, verify_gain_file, write_gain_file
from synth.deploy.controllers import controller_from_design, controller_from_gain_file
from synth.spec.problem import load_spec

ROOT = Path(__file__).resolve().parents[1]
FIXED = ROOT / "problems" / "rfsea_fixed.yaml"


@pytest.fixture(scope="module")
def spec():
    return load_spec(FIXED)


@pytest.fixture(scope="module")
def results(spec):
    return {r.structure.label: r for r in check(spec)}


@pytest.fixture(scope="module")
def written(tmp_path_factory, spec, results):
    """One YAML gain file per distinct structure of the fixed spec."""
    d = tmp_path_factory.mktemp("gains")
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DiscretePassivityWarning)
        for label, r in results.items():
            p = d / gain_file_name(spec, r.structure)
            out[label] = write_gain_file(p, spec, r.design, {"spring": r.spring, "load": r.load})
    return out


def _yaml(p):
    return yaml.safe_load(Path(p).read_text())


def _rewrite(src, dst, mutate):
    doc = _yaml(src)
    mutate(doc)
    Path(dst).write_text(yaml.safe_dump(doc, sort_keys=False))
    return dst


def test_round_trip_identical_numbers(written, results, spec):
    for label, p in written.items():
        gf = read_gain_file(p)
        r = results[label]
        assert gf.design == r.design                       # every gain and plant value, exactly
        assert gf.spec_sha256 == spec.source_hash and gf.spec_name == spec.name
        assert gf.format_version == 2
        doc = gfm.gain_document(spec, r.design, {"spring": r.spring, "load": r.load}, warn=False)
        back = gf.data
        # generator may differ only if the package version changed mid-test: it does not
        assert back == json.loads(json.dumps(doc))          # the whole document, bit for bit
        assert back["certificates"]["continuous"]["load"] == r.load.to_dict()


@pytest.mark.filterwarnings("ignore::synth.deploy.discrete.DiscretePassivityWarning")
def test_json_twin_round_trips(tmp_path, spec, results):
    r = results["dobt/proposed"]
    py = write_gain_file(tmp_path / "a.yaml", spec, r.design, {"load": r.load})
    pj = write_gain_file(tmp_path / "a.json", spec, r.design, {"load": r.load}, fmt="json")
    assert read_gain_file(pj).data == read_gain_file(py).data
    json.loads(pj.read_text())   # plain JSON, no NaN/inf


def test_both_port_certificates_and_discrete_recheck(written):
    for p in written.values():
        d = read_gain_file(p).data
        for kind in ("continuous", "discrete"):
            assert set(d["certificates"][kind]) == {"spring", "load"}
        disc = d["certificates"]["discrete"]["load"]
        assert disc["sample_rate_hz"] == 1000.0 and disc["delay_samples"] == 1
        assert "sampled-data" in disc["method"]
        assert_allclose(disc["margin"] - d["certificates"]["discrete"]["spring"]["margin"], 100.0,
                        rtol=1e-12)


def test_lost_passivity_is_warned_and_recorded(tmp_path, spec, results):
    """dobt/proposed of the paper at K_imp = K: continuous spring port passive (margin 0 at
    DC), sampled-data spring port not (the delay makes Re Z_s < 0 near 26 rad/s)."""
    r = results["dobt/proposed"]
    assert r.spring.passive
    with pytest.warns(DiscretePassivityWarning, match="spring port"):
        p = write_gain_file(tmp_path / "w.yaml", spec, r.design, {"load": r.load})
    d = read_gain_file(p).data["certificates"]
    assert d["discrete"]["spring"]["lost_passivity"] is True
    assert "spring port" in d["discrete_warning"]
    assert d["discrete"]["load"]["passive"] is True


def test_verify_recertifies(written, spec, results):
    for label, p in written.items():
        res = verify_gain_file(spec, p)
        assert res.design == results[label].design
        assert res.load == results[label].load and res.spring == results[label].spring


def test_runtime_loads_every_file(written, results):
    for label, p in written.items():
        ctrl = controller_from_gain_file(p)
        ref = controller_from_design(results[label].design, 1000.0)
        assert ctrl.architecture == results[label].structure.architecture
        assert list(ctrl.coefficients) == list(ref.coefficients)
        assert [ctrl.step(1.0, 2.0, 1e-4, 0.1) for _ in range(5)] == \
               [ref.step(1.0, 2.0, 1e-4, 0.1) for _ in range(5)]


def test_refuses_to_overwrite(written, spec, results):
    p = written["dobm/zero"]
    before = p.read_bytes()
    r = results["dobm/zero"]
    with pytest.raises(OutputExistsError, match="exists"):
        write_gain_file(p, spec, r.design, {"load": r.load})
    assert p.read_bytes() == before


def test_failure_mid_write_leaves_nothing(tmp_path, spec, results, monkeypatch):
    """Simulated crash after part of the text was written: no target, no temp file; with
    force=True over an existing file, the old file is intact."""
    r = results["dobt/proposed"]
    target = tmp_path / "x.yaml"

    def boom(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(writer.os, "fsync", boom)   # the one writer (synth.deploy.writer)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DiscretePassivityWarning)
        with pytest.raises(OutputError, match="x.yaml: cannot write: no space left"):
            write_gain_file(target, spec, r.design, {"load": r.load})
        assert list(tmp_path.iterdir()) == []
        target.write_text("old contents\n")
        with pytest.raises(OutputError):
            write_gain_file(target, spec, r.design, {"load": r.load}, force=True)
    assert target.read_text() == "old contents\n"
    assert [q.name for q in tmp_path.iterdir()] == ["x.yaml"]


@pytest.mark.parametrize("mutate,match", [
    (lambda d: d.update(format_version=3), r"format_version: unsupported version 3"),
    (lambda d: d.update(format_version="1"), r"format_version: must be an integer"),
    (lambda d: d.pop("format_version"), r"format_version: missing key"),
    (lambda d: d["gains"].pop("K_d"), r"gains\.K_d: missing key"),
    (lambda d: d.pop("certificates"), r"certificates: missing key"),
    (lambda d: d["certificates"]["discrete"].pop("load"), r"certificates\.discrete\.load: missing key"),
    (lambda d: d["gains"].update(K_p="1.0"), r"gains\.K_p: must be a number"),
    (lambda d: d["plant"].update(K=-1.0), r"plant\.K: must be positive"),
    (lambda d: d["structure"].update(architecture="pid"), r"structure\.architecture: unknown value"),
    (lambda d: d["discrete"]["sections"].update(Q=None), r"discrete\.sections\.Q: required"),
    (lambda d: d["discrete"]["sections"]["F"].update(b1=0.5), r"discrete\.sections\.F\.b1: .*does not match"),
    (lambda d: d["gains"].update(K_d=0.06), r"does not match the gains"),
    (lambda d: d.update(extra=1), r"extra: unknown key"),
    (lambda d: d["discrete"].update(delay_samples=1.5), r"discrete\.delay_samples: must be an integer in \[0, 1000\]"),
])
def test_malformed_rejected_with_field_named(tmp_path, written, mutate, match):
    bad = _rewrite(written["dobt/proposed"], tmp_path / "bad.yaml", mutate)
    with pytest.raises(GainFileError, match=match) as e:
        read_gain_file(bad)
    assert "\n" not in str(e.value) and str(bad) in str(e.value)


def test_not_yaml_or_not_a_mapping(tmp_path):
    p = tmp_path / "g.yaml"
    p.write_text("gains: [1, 2\n")
    with pytest.raises(GainFileError, match="invalid YAML"):
        read_gain_file(p)
    p.write_text("- 1\n- 2\n")
    with pytest.raises(GainFileError, match="must be a mapping"):
        read_gain_file(p)
    with pytest.raises(GainFileError, match="no such file"):
        read_gain_file(tmp_path / "missing.yaml")
    j = tmp_path / "g.json"
    j.write_text("{bad json")
    with pytest.raises(GainFileError, match="invalid JSON"):
        read_gain_file(j)


def _spec_variant(tmp_path, name, edit):
    text = FIXED.read_text()
    new = edit(text)
    assert new != text
    p = tmp_path / name
    p.write_text(new)
    return load_spec(p)


def test_verify_rejects_mismatches(tmp_path, written, spec):
    p = written["dobt/proposed"]
    # another spec (different hash), even with identical content apart from a comment
    other = _spec_variant(tmp_path, "c.yaml", lambda t: t + "# a comment\n")
    with pytest.raises(GainFileError, match="spec.sha256"):
        verify_gain_file(other, p)
    # architecture not in the spec: rewrite the file's spec hash to match so the
    # structure check is what fires
    arch_spec = _spec_variant(tmp_path, "a.yaml",
                              lambda t: t.replace("architecture: [none, dobm, dobt]",
                                                  "architecture: [none, dobm]"))
    q = _rewrite(p, tmp_path / "q.yaml",
                 lambda d: d["spec"].update(sha256=arch_spec.source_hash))
    with pytest.raises(GainFileError, match=r"structure\.architecture: 'dobt' is not among"):
        verify_gain_file(arch_spec, q)
    plant_spec = _spec_variant(tmp_path, "p.yaml", lambda t: t.replace("K: 141350.0", "K: 141000.0"))
    q = _rewrite(p, tmp_path / "q2.yaml",
                 lambda d: d["spec"].update(sha256=plant_spec.source_hash))
    with pytest.raises(GainFileError, match=r"plant\.K: 141350\.0 in the gain file, 141000\.0"):
        verify_gain_file(plant_spec, q)


def test_reader_rejects_a_false_certificate(tmp_path, written, spec):
    """The reader recomputes every certificate (trust issue, class 4), so a flipped verdict
    is caught on read, by every command, not only by verification against a spec."""
    p = written["dobt/zero"]          # not passive in continuous time
    q = _rewrite(p, tmp_path / "lie.yaml",
                 lambda d: d["certificates"]["continuous"]["load"].update(passive=True))
    pattern = r"certificates\.continuous\.load\.passive: True in the file, False recomputed"
    with pytest.raises(GainFileError, match=pattern):
        read_gain_file(q)
    with pytest.raises(GainFileError, match=pattern):
        verify_gain_file(spec, q)


@pytest.mark.parametrize("field,edit", [
    ("certificates.discrete.load.passive",
     lambda d: d["certificates"]["discrete"]["load"].update(passive=True)),
    ("certificates.discrete.load.margin",
     lambda d: d["certificates"]["discrete"]["load"].update(margin=5.0)),
    ("certificates.continuous.spring.method",
     lambda d: d["certificates"]["continuous"]["spring"].update(method="exact (trust me)")),
    ("rendered_stiffness_N_per_m",
     lambda d: d.update(rendered_stiffness_N_per_m=2 * d["rendered_stiffness_N_per_m"])),
    ("certificates.discrete_warning", lambda d: d["certificates"].update(discrete_warning="fine")),
    ("conventions.torque_law", lambda d: d["conventions"].update(torque_law="u = 0")),
    ("certificates.discrete.load.max_pole_modulus",
     lambda d: d["certificates"]["discrete"]["load"].update(max_pole_modulus=0.5)),
    ("certificates.continuous.load.extra", lambda d: d["certificates"]["continuous"]["load"]
     .update(extra="x")),
])
def test_reader_recomputes_every_derived_field(tmp_path, written, field, edit):
    q = _rewrite(written["dobt/zero"], tmp_path / "edit.yaml", edit)
    with pytest.raises(GainFileError, match=re.escape(field) + ": "):
        read_gain_file(q)


def test_doubled_gains_with_a_stale_certificate_are_caught(tmp_path, written):
    def double(d):
        d["gains"]["K_p"] *= 2
        d["gains"]["K_imp"] *= 2
    q = _rewrite(written["none/proposed"], tmp_path / "double.yaml", double)
    with pytest.raises(GainFileError, match="does not match the gains"):
        read_gain_file(q)


def test_reader_uses_what_it_computed(written):
    """What the reader hands on is the recomputed document (equal to the file's)."""
    gf = read_gain_file(written["dobt/zero"])
    assert gf.data["certificates"]["continuous"]["load"]["passive"] is False
    assert gf.uncertified_reason().startswith("load port not passive in continuous time")


@pytest.mark.parametrize("name", ["a */ int x; /* b", "evil\n#include <x>", ""])
def test_reader_refuses_a_spec_name_a_spec_could_not_have(tmp_path, written, name):
    q = _rewrite(written["none/proposed"], tmp_path / "name.yaml",
                 lambda d: d["spec"].update(name=name))
    with pytest.raises(GainFileError, match="spec.name: "):
        read_gain_file(q)


def test_json_gain_file_with_duplicate_keys_is_refused(tmp_path, written):
    text = json.dumps(yaml.safe_load(written["none/proposed"].read_text()), indent=1)
    dup = text.replace('"K_p":', '"K_p": 10.0, "K_p":', 1)
    assert dup != text
    (tmp_path / "dup.json").write_text(dup)
    with pytest.raises(GainFileError, match="duplicate key 'K_p'"):
        read_gain_file(tmp_path / "dup.json")


def test_cli_check_gains(written):
    from typer.testing import CliRunner

    from synth.cli.app import app

    res = CliRunner().invoke(app, ["check", str(FIXED), "--gains", str(written["dobt/proposed"]),
                                   "--json"])
    out = json.loads(res.stdout)
    assert out["results"][0]["architecture"] == "dobt"
    # passive in continuous time, not at its own 1 kHz (exact sampled-data): exit 1
    assert out["results"][0]["load"]["passive"] is True
    assert out["results"][0]["exact_sampled"]["load"]["verdict"] != "passive"
    assert res.exit_code == 1 and out["not_passive"] == 1, res.output
    bad = CliRunner().invoke(app, ["check", str(ROOT / "problems" / "rfsea_icra2020_continuous.yaml"),
                                   "--gains", str(written["dobt/proposed"])])
    assert bad.exit_code == 2 and "spec.sha256" in bad.output


def test_q_cutoff_above_nyquist_is_a_spec_error(tmp_path, spec, results):
    from synth.errors import SpecError

    slow = spec.model_copy(update={"export": spec.export.model_copy(update={"sample_rate_hz": 90.0})})
    r = results["dobm/zero"]
    with pytest.raises(SpecError, match="export.sample_rate_hz: .*Nyquist"):
        write_gain_file(tmp_path / "n.yaml", slow, r.design, {"load": r.load})
    assert list(tmp_path.iterdir()) == []


@pytest.mark.filterwarnings("ignore::synth.deploy.discrete.DiscretePassivityWarning")
def test_synthesize_outdir_files_verify_and_load(tmp_path):
    """Issue 4 'done when': synth synthesize -o writes one gain file per certified structure,
    each with continuous and discrete certificates; synth check --gains re-verifies each;
    the runtime controller loads each."""
    from typer.testing import CliRunner

    from synth.cli.app import app

    # 1 kHz, 1 sample, three structures (the main job runs in test_cli already)
    spec_path = ROOT / "problems" / "rfsea_1khz.yaml"
    res = CliRunner().invoke(app, ["synthesize", str(spec_path), "-o", str(tmp_path), "--json",
                                   "--bound-boxes", "10"])   # (the bound: test_synthesis.py)
    assert res.exit_code in (0, 1), res.output
    files = sorted(tmp_path.glob("*.yaml"))
    certified = [r for r in json.loads(res.stdout)["results"] if r["status"] == "certified"]
    assert len(files) == len(certified) > 0
    for f in files:
        gf = read_gain_file(f)
        assert set(gf.data["certificates"]["discrete"]) == {"spring", "load"}
        chk = CliRunner().invoke(app, ["check", str(spec_path), "--gains", str(f), "--json"])
        assert chk.exit_code == 0, chk.output
        got = json.loads(chk.stdout)["results"][0]
        assert got["load"]["passive"] is True and got["sampled"]["load"]["passive"] is True
        ctrl = controller_from_gain_file(f)
        assert ctrl.architecture == gf.structure.architecture


@pytest.mark.filterwarnings("ignore::synth.deploy.discrete.DiscretePassivityWarning")
def test_plain_tustin_file_round_trips(tmp_path, spec, results):
    r = results["dobt/proposed"]
    p = write_gain_file(tmp_path / "plain.yaml", spec, r.design, {"load": r.load}, prewarp=False,
                        derivative_rolloff_hz=2000.0)
    gf = read_gain_file(p)
    assert gf.data["discrete"]["prewarp_hz"] is None
    assert gf.data["discrete"]["derivative_rolloff_hz"] == 2000.0
    assert list(controller_from_gain_file(p).coefficients) == list(controller_from_design(
        r.design, 1000.0, prewarp=False, derivative_rolloff_hz=2000.0).coefficients)
    assert verify_gain_file(spec, p).load == r.load


def test_written_gain_file_has_ordinary_permissions(tmp_path):
    """Atomic writing goes through mkstemp (mode 0600); the result must follow the umask."""
    import os
    import stat
    from synth.spec.problem import load_spec
    from synth.certification.check import check_design
    spec = load_spec(FIXED)
    from synth.certification.check import fixed_gains
    from synth.model.core import Design, Structure
    d = Design(spec.plant_model, Structure("none", "zero"), fixed_gains(spec))
    r = check_design(d)
    umask = os.umask(0o022)
    try:
        p = write_gain_file(tmp_path / "g.yaml", spec, d, {"spring": r.spring, "load": r.load})
    finally:
        os.umask(umask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o644


# --- the margins block (format_version 2; docs/gain-file.md, "Margins") -------------------
DOBT_1KHZ = {"architecture": ["dobt"], "feedforward": ["proposed"], "K_p": 0.10000000202352388,
             "K_d": 0.031667824747780474, "f_dob_hz": 100.0, "K_imp": 168629.17919209198}


def dobt_1khz_spec(path):
    """rfsea_fixed.yaml with the rfsea_1khz DOBt design (tests/test_sampled_exact.py, KHZ):
    proved passive at 1 kHz with one sample of delay (exact margin 0.774 N s/m)."""
    d = yaml.safe_load(FIXED.read_text())
    d["name"] = "dobt-1khz-fixed"
    d["controller"].update(DOBT_1KHZ)
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def margins_file(tmp_path_factory):
    from synth.deploy.sampled_exact import delay_rate_margins

    d = tmp_path_factory.mktemp("margins")
    sp = load_spec(dobt_1khz_spec(d / "dobt.yaml"))
    r = check(sp)[0]
    m = delay_rate_margins(r.design, 1000.0, 1, sp.safety.margin)
    p = write_gain_file(d / "g.yaml", sp, r.design, {"spring": r.spring, "load": r.load},
                        require_port="load", margins=m)
    return sp, p, m


def test_margins_block_round_trips(margins_file):
    sp, p, m = margins_file
    gf = read_gain_file(p)
    assert gf.format_version == 2
    assert gf.data["margins"] == m.to_dict()
    assert m.max_delay_samples == 1 and m.extra_delay_s > 0 and m.min_sample_rate_hz < 1000


@pytest.mark.parametrize("mutate,field", [
    (lambda m: m.update(max_delay_samples=5), "margins.max_delay_samples_fail"),
    (lambda m: m.update(max_delay_samples=0), "margins.max_delay_samples"),
    (lambda m: m.update(max_delay_samples=1.5), "margins.max_delay_samples"),
    (lambda m: m.update(extra_delay_s=2 * m["extra_delay_s"]), "margins.extra_delay_s"),
    (lambda m: m.update(extra_delay_fraction=None), "margins.extra_delay_s"),
    (lambda m: m.update(extra_delay_fraction=1.0), "margins.extra_delay_fraction"),
    (lambda m: m.update(extra_delay_fail_s=1e-6), "margins.extra_delay_fail_s"),
    (lambda m: m.update(min_sample_rate_hz=990.0, min_sample_rate_fail_hz=995.0),
     "margins.min_sample_rate_fail_hz"),
    (lambda m: m.update(min_sample_rate_hz=2000.0), "margins.min_sample_rate_hz"),
    (lambda m: m.update(sample_rate_hz=500.0), "margins.sample_rate_hz"),
    (lambda m: m.update(delay_samples=0), "margins.delay_samples"),
    (lambda m: m.update(required_margin=1.0), "margins.required_margin"),
    (lambda m: m.update(port="spring"), "margins.port"),
    (lambda m: m.update(method=m["method"] + " (and more)"), "margins.method"),
    (lambda m: m.update(proofs=-1), "margins.proofs"),
    (lambda m: m.update(reasons="none"), "margins.reasons"),
    (lambda m: m.update(extra=1), "margins.extra"),
    (lambda m: m.pop("min_sample_rate_hz"), "margins.min_sample_rate_hz"),
])
def test_margins_block_is_checked_on_read(margins_file, tmp_path, mutate, field):
    _, p, _ = margins_file
    bad = _rewrite(p, tmp_path / "bad.yaml", lambda d: mutate(d["margins"]))
    with pytest.raises(GainFileError, match=re.escape(field)):
        read_gain_file(bad)


def test_version_1_files_still_read_and_carry_no_margins(margins_file, tmp_path):
    _, p, _ = margins_file

    def v1(d):
        d["format_version"] = 1
        d.pop("margins")
    gf = read_gain_file(_rewrite(p, tmp_path / "v1.yaml", v1))
    assert gf.format_version == 1 and "margins" not in gf.data
    bad = _rewrite(p, tmp_path / "v1m.yaml", lambda d: d.update(format_version=1))
    with pytest.raises(GainFileError, match="margins: unknown key"):
        read_gain_file(bad)
    # a version-2 file must state its margins (null when not computed)
    with pytest.raises(GainFileError, match="margins: missing key"):
        read_gain_file(_rewrite(p, tmp_path / "v2.yaml", lambda d: d.pop("margins")))


def test_reprove_margins_proves_the_stored_values_again(margins_file, tmp_path):
    _, p, _ = margins_file
    assert gfm.reprove_margins(read_gain_file(p)) == 3      # D, D + fraction, lowest rate
    # consistent with every cheap rule, but not true: 900 Hz is provably not passive
    # (numeric margin about -7 N s/m there)
    lie = _rewrite(p, tmp_path / "lie.yaml", lambda d: d["margins"].update(
        min_sample_rate_hz=900.0, min_sample_rate_fail_hz=None))
    gf = read_gain_file(lie)
    with pytest.raises(GainFileError, match=r"margins\.min_sample_rate_hz: not proved again"):
        gfm.reprove_margins(gf)


def _optimality(doc, rel=1e-3):
    v = doc["rendered_stiffness_N_per_m"]
    u = v * (1 + rel)
    return {"objective": "rendered_stiffness", "value": v, "upper_bound": u,
            "gap": (u - v) / u, "boxes": 12, "reason": "gap target reached",
            "relaxation": "continuous-time real-part passivity"}


@pytest.fixture(scope="module")
def with_optimality(tmp_path_factory, spec, results, written):
    """dobt/proposed's gain file with an ``optimality`` block (as synthesis writes one)."""
    r = results["dobt/proposed"]
    block = _optimality(_yaml(written["dobt/proposed"]))
    p = tmp_path_factory.mktemp("opt") / "opt.gains.yaml"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DiscretePassivityWarning)
        return write_gain_file(p, spec, r.design, {"spring": r.spring, "load": r.load},
                               optimality=block), block


def test_optimality_block_round_trips(with_optimality):
    p, block = with_optimality
    gf = read_gain_file(p)
    assert gf.data["optimality"] == block


@pytest.mark.parametrize("mutate,match", [
    (lambda o: o.update(value=o["value"] * 1.01), r"optimality\.value: .* is not the design's rendered_stiffness"),
    (lambda o: o.update(upper_bound=o["value"] * 0.99), r"optimality\.upper_bound: .* is below the value"),
    (lambda o: o.update(gap=0.5), r"optimality\.gap: .* is not \(upper_bound - value\)/upper_bound"),
    (lambda o: o.update(objective="z_region"), r"optimality\.objective: unknown value"),
    (lambda o: o.update(boxes=-3), r"optimality\.boxes: must be a non-negative whole number"),
    (lambda o: o.pop("relaxation"), r"optimality\.relaxation: missing key"),
    (lambda o: o.update(extra=1), r"optimality\.extra: unknown key"),
])
def test_optimality_block_is_checked_on_read(tmp_path, with_optimality, mutate, match):
    p, _ = with_optimality
    bad = _rewrite(p, tmp_path / "bad.yaml", lambda d: mutate(d["optimality"]))
    with pytest.raises(GainFileError, match=match) as e:
        read_gain_file(bad)
    assert "\n" not in str(e.value)


def test_writer_refuses_an_inconsistent_optimality_block(tmp_path, spec, results, written):
    r = results["dobt/proposed"]
    block = {**_optimality(_yaml(written["dobt/proposed"])), "gap": 0.25}
    with pytest.raises(GainFileError, match=r"optimality\.gap"):
        write_gain_file(tmp_path / "o.gains.yaml", spec, r.design,
                        {"spring": r.spring, "load": r.load}, optimality=block)
    assert not (tmp_path / "o.gains.yaml").exists()


def test_controller_model_of_k_and_n_round_trips_and_is_checked(tmp_path):
    """``plant.nominal.K`` / ``.N`` (the controller's own spring and gearing, docs/spec.md)
    reach the design (Kh, Nh), the blocks (DOBt's Pt^-1 = (s (Jh s + Bh) + Kh Nh^2)/(Kh Nh),
    the gain scale g = Nh) and the gain file (written only where they differ from the
    plant's), which reads back to the same design and verifies against its spec."""
    raw = yaml.safe_load(FIXED.read_text())
    raw["controller"].update(architecture="dobt", feedforward="proposed")
    K, N = raw["plant"]["K"], raw["plant"]["N"]
    raw["plant"]["nominal"] = {"K": 1.1 * K, "N": 0.95 * N}
    path = tmp_path / "model.yaml"
    path.write_text(yaml.safe_dump(raw))
    spec = load_spec(path)
    (r,) = check(spec)
    assert (r.design.plant.Kh, r.design.plant.Nh) == (1.1 * K, 0.95 * N)
    assert (r.design.plant.K, r.design.plant.N) == (K, N)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DiscretePassivityWarning)
        p = write_gain_file(tmp_path / "g.yaml", spec, r.design, {"spring": r.spring, "load": r.load})
    doc = _yaml(p)
    assert doc["plant"]["nominal"]["K"] == 1.1 * K and doc["plant"]["nominal"]["N"] == 0.95 * N
    assert doc["gains"]["g"] == 0.95 * N
    pinv = doc["continuous"]["blocks"]["P_inv"]
    assert pinv["den"] == [pytest.approx(1.1 * K * 0.95 * N, rel=1e-15)]
    gf = read_gain_file(p)
    assert gf.design == r.design
    verify_gain_file(spec, p)
    # the same file against the spec without the model error: refused, naming the field
    del raw["plant"]["nominal"]
    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump(raw))
    with pytest.raises(GainFileError, match="sha256"):
        verify_gain_file(load_spec(other), p)
    assert gfm.plant_mismatch(gf.plant, load_spec(other).plant_model).startswith("plant.nominal.K:")
    # a file without the keys (every file of a spec without plant.nominal.K/N) has none
    (r0,) = check(load_spec(other))
    doc0 = gfm.gain_document(load_spec(other), r0.design, {"spring": r0.spring, "load": r0.load},
                             warn=False)
    assert set(doc0["plant"]["nominal"]) == {"J_m", "B_m"}

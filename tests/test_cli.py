"""The CLI end to end: every shipped problem spec runs, JSON shapes, exit codes."""
import json
import os
import subprocess
import sys

import pytest

from tests.fixtures import ROOT

PROBLEMS = sorted((ROOT / "problems").glob("*.yaml"))


def synth(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "synth", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


def _all_fixed(path):
    from synth.spec.problem import load_spec
    return not load_spec(path).controller.free_parameters()


@pytest.mark.parametrize("path", PROBLEMS, ids=[p.name for p in PROBLEMS])
def test_every_problem_runs_through_the_cli(path, tmp_path, request):
    from synth.spec.problem import load_spec
    ps = load_spec(path)
    if _all_fixed(path):
        if path.name == "rfsea_fixed.yaml":   # shared with test_lmi (one run per session)
            r, doc = request.getfixturevalue("fixed_check")
        else:
            r = synth("check", path, "--json")
            doc = json.loads(r.stdout)
        assert doc["results"]
        # exit 1 exactly when a verdict at the spec's port (continuous, and sampled-data
        # where the spec states a rate) is not passive
        port = ps.safety.port

        def exact_ok(x):   # the exact sampled-data verdict: passive only when proved
            return x["exact_sampled"] is None or x["exact_sampled"][port]["verdict"] == "passive"

        bad = [x for x in doc["results"] if not x[port]["passive"] or not exact_ok(x)]
        assert doc["not_passive"] == sum((not x[port]["passive"]) + (not exact_ok(x))
                                         for x in doc["results"])
        # the exact certificate is at least as strict as the single-sinusoid check
        for x in doc["results"]:
            if x["exact_sampled"] is not None:
                for q in ("spring", "load"):
                    # up to the two grids' resolution (rel. 1e-5 of the margin)
                    m1 = x["sampled"][q]["margin"]
                    assert x["exact_sampled"][q]["margin"] <= m1 + 1e-5 * abs(m1) + 1e-9
        assert r.returncode == (1 if bad else 0), r.stderr
        assert all((x["sampled"] is not None) == ps.export.sampled for x in doc["results"])
        for res in doc["results"]:
            assert set(res) >= {"architecture", "feedforward", "rendered_stiffness", "rendered_ratio",
                                "k_imp_ratio", "spring", "load"}
            for port in ("spring", "load"):
                assert set(res[port]) >= {"passive", "margin", "worst_omega"}
    elif not ps.export.sampled:
        # a continuous-time analysis writes no gain file
        r = synth("synthesize", path, "-o", tmp_path / "out")
        assert r.returncode == 2 and "export.sample_rate_hz is not set" in r.stderr, r.stderr
        assert not (tmp_path / "out").exists()
    else:
        # the optimality bound with a small budget here (its default budget and gap target:
        # test_synthesis.py, test_optimality.py, test_sampled_bound.py)
        r = synth("synthesize", path, "--json", "-o", tmp_path / "out", "--bound-boxes", "20")
        assert r.returncode in (0, 1), r.stderr
        doc = json.loads(r.stdout)
        assert set(doc) == {"spec", "port", "objective", "results"}
        files = list((tmp_path / "out").iterdir())
        certified = [x for x in doc["results"] if x["status"] == "certified"]
        assert len(files) == len(certified) > 0
        # each gain file records its design's optimality bound, as the JSON reports it
        import yaml
        by_file = {f.name: yaml.safe_load(f.read_text()).get("optimality") for f in files}
        for x in certified:
            o = next(v for k, v in by_file.items()
                     if k.endswith(f".{x['architecture']}-{x['feedforward']}.gains.yaml"))
            assert o is not None and o["upper_bound"] == x["upper_bound"] and o["gap"] == x["gap"]
        assert (r.returncode == 0) == all(x["status"] in ("certified", "infeasible")
                                          for x in doc["results"])
        for x in certified:
            assert set(x["gains"]) == {"K_p", "K_d", "f_dob_hz", "B_imp", "K_imp"}
            assert x["certificate"]["passive"] is True
            assert x["sampled"]["verdict"] == "passive"   # proved where it runs (exact)
        # every written gain file re-verifies against its spec, the exact sampled-data
        # verdict (proved again, a few seconds each) included: `check --gains DIR`, one
        # process, one result per file, in the files' order
        port = doc["port"]
        r = synth("check", path, "--gains", tmp_path / "out", "--json")
        assert r.returncode == 0, r.stderr
        checked = json.loads(r.stdout)["results"]
        assert len(checked) == len(files)
        by_label = {f"{x['architecture']}/{x['feedforward']}": x for x in certified}
        for f, res in zip(sorted(files), checked):
            label = f"{res['architecture']}/{res['feedforward']}"
            assert f.name.endswith(f".{label.replace('/', '-')}.gains.yaml")
            assert res["rendered_stiffness"] == pytest.approx(
                by_label[label]["rendered_stiffness"], rel=1e-12)
            assert res[port]["passive"] is True and res["sampled"][port]["passive"] is True
            assert res["exact_sampled"][port]["verdict"] == "passive"
            assert res["sampled"][port]["sample_rate_hz"] == ps.export.sample_rate_hz


def test_check_text_output_names_both_ports():
    # rfsea_fixed.yaml: 12 of its 18 load-port verdicts (continuous, and exact sampled-data
    # at 1 kHz: passive only when proved) are not passive, so check exits 1 and says so on
    # stderr (it can gate a CI job)
    r = synth("check", ROOT / "problems" / "rfsea_fixed.yaml")
    assert r.returncode == 1
    assert "spring" in r.stdout and "load" in r.stdout and "dobt/proposed" in r.stdout
    assert "sampled" in r.stdout and "1000 Hz" in r.stdout
    assert "NOT PASSIVE: 12 of 18 verdicts asked for (load port)" in r.stderr
    assert "(exact sampled-data)" in r.stderr


def test_check_exit_code_follows_the_port_asked(tmp_path):
    """A design passive at the load port in continuous time and at 1 kHz (none/zero, K_imp =
    0.3 K, K_p = 0.5, K_d = 0.02 s: margin about 99.75 N s/m sampled) exits 0 for --port
    load; with a continuous-time spec only the exact verdict counts."""
    import yaml
    d = yaml.safe_load((ROOT / "problems" / "rfsea_fixed.yaml").read_text())
    d["controller"].update(architecture="none", feedforward="zero", K_imp=0.3 * 141350.0,
                           K_p=0.5, K_d=0.02)
    p = tmp_path / "ok.yaml"
    p.write_text(yaml.safe_dump(d))
    r = synth("check", p, "--port", "load")
    assert r.returncode == 0, r.stderr
    r = synth("check", p, "--port", "both", "--json")
    doc = json.loads(r.stdout)
    assert r.returncode == (1 if doc["not_passive"] else 0)
    assert doc["verdicts_asked"] == 4
    del d["export"]
    p.write_text(yaml.safe_dump(d))
    r = synth("check", p, "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["results"][0]["sampled"] is None
    r = synth("check", p, "--port", "elbow")
    assert r.returncode == 2 and "--port" in r.stderr


def test_check_rejects_free_parameters_in_one_line():
    r = synth("check", ROOT / "problems" / "rfsea_icra2020.yaml")
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "controller.K_p" in lines[0] and "Traceback" not in r.stderr


def test_synthesize_refuses_to_overwrite(tmp_path):
    spec = ROOT / "problems" / "rfsea_icra2020.yaml"
    out = tmp_path / "o"
    out.mkdir()
    from synth.deploy.gainfile import gain_file_name
    from synth.model.core import Structure
    from synth.spec.problem import load_spec
    victim = out / gain_file_name(load_spec(spec), Structure("none", "zero"))
    victim.write_text("precious\n")
    r = synth("synthesize", spec, "-o", out)
    assert r.returncode == 2 and "--force" in r.stderr
    assert victim.read_text() == "precious\n"
    assert [p.name for p in out.iterdir()] == [victim.name]


@pytest.mark.parametrize("args,needle", [(["--port", "elbow"], "--port"),
                                         (["--objective", "speed"], "--objective"),
                                         (["--time-limit", "-1"], "--time-limit"),
                                         (["--jobs", "0"], "--jobs")])
def test_synthesize_bad_options(args, needle):
    r = synth("synthesize", ROOT / "problems" / "rfsea_icra2020.yaml", *args)
    assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr


def test_synthesize_bad_jobs_environment():
    r = subprocess.run([sys.executable, "-m", "synth", "synthesize",
                        str(ROOT / "problems" / "rfsea_icra2020.yaml")], capture_output=True,
                       text=True, timeout=600, env={**os.environ, "SYNTH_JOBS": "two"})
    assert r.returncode == 2 and "SYNTH_JOBS" in r.stderr and "'two'" in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_ctrl_c_leaves_no_partial_file_and_reports_progress(tmp_path, jobs):
    """SIGINT during a long run (200 starts per structure), in this process or with two
    worker processes (terminated): exit 130, a report of what was completed, and no gain
    file (files are written only after every structure)."""
    import signal
    import time

    import yaml
    data = yaml.safe_load((ROOT / "problems" / "rfsea_icra2020.yaml").read_text())
    data["solver"] = {"starts": 200}
    spec = tmp_path / "long.yaml"
    spec.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "synth", "synthesize", str(spec), "-o", str(out),
                          "--jobs", jobs],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # interrupt once the run is under way (its first progress line), not after a fixed
    # sleep: on a loaded machine the import alone can take longer than any sleep.  Read
    # the raw pipe: communicate() reads the descriptor, so nothing may sit in a buffer.
    first = b""
    while b"\n" not in first:
        chunk = os.read(p.stderr.fileno(), 4096)
        assert chunk, "synthesize exited before its first progress line"
        first += chunk
    assert first.startswith(b"synth: progress: "), first
    time.sleep(1.0)
    p.send_signal(signal.SIGINT)
    stdout, rest = p.communicate(timeout=120)
    stderr = first.decode() + rest
    # 130 from synth's handler.  In about 1 run in 4 the process instead dies by SIGINT
    # *after* that handler printed its report (seen with the same report, no traceback);
    # the likely cause is CPython's "unhandled KeyboardInterrupt" flag set when the
    # interrupt lands inside Python code run from CasADi, which makes the interpreter
    # exit by re-raising SIGINT.  A shell shows 130 for both; the report is required.
    assert p.returncode in (130, -signal.SIGINT), stderr
    assert "interrupted after" in stderr and "Traceback" not in stderr
    assert not out.exists() or not any(out.iterdir())


def test_margins_options_need_a_rate_and_the_load_port():
    cont = ROOT / "problems" / "rfsea_icra2020_continuous.yaml"
    r = synth("synthesize", cont, "--margins")
    assert r.returncode == 2 and "--margins" in r.stderr and "Traceback" not in r.stderr
    r = synth("synthesize", ROOT / "problems" / "rfsea_icra2020.yaml", "--margins", "--port",
              "spring")
    assert r.returncode == 2 and "load port" in r.stderr


def test_synthesize_and_check_report_proved_margins(tmp_path):
    """synthesize --margins (rfsea_1khz, DOBt only): the winner's margins in the JSON and in
    the gain file; check --gains --margins re-proves them and reports them again."""
    import yaml
    d = yaml.safe_load((ROOT / "problems" / "rfsea_1khz.yaml").read_text())
    d["controller"]["architecture"] = ["dobt"]
    spec = tmp_path / "dobt.yaml"
    spec.write_text(yaml.safe_dump(d, sort_keys=False))
    out = tmp_path / "o"
    r = synth("synthesize", spec, "--margins", "--json", "-o", out, "--bound-boxes", "10")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)["results"][0]["margins"]
    assert m["max_delay_samples"] >= 1 and m["max_delay_samples_fail"] > m["max_delay_samples"]
    assert 0 <= m["extra_delay_s"] <= m["extra_delay_fail_s"]
    assert m["min_sample_rate_hz"] <= 1000.0 and "proved" in m["method"]
    (gfile,) = out.iterdir()
    assert yaml.safe_load(gfile.read_text())["margins"] == m
    r = synth("check", spec, "--gains", gfile, "--margins")
    assert r.returncode == 0, r.stderr
    assert "margins (load port, proved at" in r.stdout and "us proved" in r.stdout


def test_check_margins_needs_a_rate(tmp_path):
    import yaml
    d = yaml.safe_load((ROOT / "problems" / "rfsea_fixed.yaml").read_text())
    del d["export"]
    p = tmp_path / "cont.yaml"
    p.write_text(yaml.safe_dump(d))
    r = synth("check", p, "--margins")
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "--margins" in lines[0]


def test_check_gains_directory_without_gain_files_is_one_line(tmp_path):
    """`check --gains DIR` on a directory with no gain file: exit 2, one line naming it."""
    (tmp_path / "notes.txt").write_text("not a gain file\n")
    r = synth("check", ROOT / "problems" / "rfsea_icra2020.yaml", "--gains", tmp_path)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "--gains" in lines[0] and str(tmp_path) in lines[0], r.stderr
    assert "Traceback" not in r.stderr

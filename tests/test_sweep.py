"""``synth sweep`` (issue 14, docs/sweep.md): the sweep spec and motor catalogue, the rows
against ``synth synthesize``, error rows, resume, and a real ``dask scheduler`` with two
``dask worker`` processes, one of them killed mid-sweep.

The sweeps here are small and cheap (continuous time, the none/zero structure, two
multi-starts): a candidate takes about a second.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
import random
import signal
import socket
import subprocess
import sys
import time

import pyarrow.parquet as pq
import pytest
import yaml

from synth.errors import SpecError
from synth.spec.problem import load_spec
from synth.sweep.catalogue import read_motors
from synth.sweep.plan import load_plan
from synth.sweep.store import Store, parts_dir
from tests.fixtures import ROOT

BASE = yaml.safe_load((ROOT / "problems" / "rfsea_icra2020_continuous.yaml").read_text())
CSV = "name,J_m,B_m,rated_torque,mass\nm-a,3.2e-6,4.0e-5,0.05,0.1\nm-b,1.28e-5,9.0e-5,,\n"


def write_spec(d: Path, sweep: dict, motors_csv: str | None = CSV, name="s.yaml", **over) -> Path:
    spec = {**BASE, "name": "sweep-test", **over, "sweep": sweep}
    spec["controller"] = {**BASE["controller"], "architecture": "none", "feedforward": "zero"}
    spec["solver"] = {"starts": 2}
    if motors_csv is not None:
        (d / "motors.csv").write_text(motors_csv)
    p = d / name
    p.write_text(yaml.safe_dump(spec))
    return p


# ------------------------------------------------------------------ spec and catalogue
def test_example_plan_is_the_cartesian_product():
    plan = load_plan(ROOT / "problems" / "sweep_example.yaml")
    sw = plan.spec.sweep
    assert len(plan.candidates) == len(sw.plant.K) * len(sw.plant.N) * 2 == 12
    assert len({c["key"] for c in plan.candidates}) == 12
    combos = {(c["params"]["K"], c["params"]["N"], c["motor"]["name"]) for c in plan.candidates}
    assert len(combos) == 12
    motors = read_motors(ROOT / "problems" / "motors_example.csv")
    for c in plan.candidates:
        m = next(m for m in motors if m.name == c["motor"]["name"])
        assert (c["params"]["J_m"], c["params"]["B_m"]) == (m.J_m, m.B_m)
        assert c["spec"]["plant"]["K"] == c["params"]["K"] and "sweep" not in c["spec"]
    assert "ILLUSTRATIVE" in (ROOT / "problems" / "motors_example.csv").read_text()


def test_keys_survive_an_added_value(tmp_path):
    """A value added to a list leaves the other candidates' keys (their parts) unchanged."""
    a = load_plan(write_spec(tmp_path, {"plant": {"K": [1e5, 2e5]}}, None, "a.yaml"))
    b = load_plan(write_spec(tmp_path, {"plant": {"K": [1e5, 2e5, 3e5]}}, None, "b.yaml"))
    assert {c["key"] for c in a.candidates} < {c["key"] for c in b.candidates}


@pytest.mark.parametrize("csv, fragment", [
    ("name,J_m\nx,1e-5\n", "motors.csv:1: missing column 'B_m'"),
    ("name,J_m,B_m,torque\nx,1e-5,1e-5,1\n", "motors.csv:1:4: unknown column 'torque'"),
    ("name,J_m,B_m\nx,abc,1e-5\n", "motors.csv:2:2: J_m: must be a number, got 'abc'"),
    ("name,J_m,B_m\nx,1e-5,-1\n", "motors.csv:2:3: B_m: must be a positive finite number"),
    ("name,J_m,B_m\nx,1e-5,1e-5\nx,2e-5,1e-5\n", "motors.csv:3:1: name: motor 'x' repeats row 2"),
    ("name,J_m,B_m\nx,1e-5\n", "motors.csv:2: has 2 columns, the header 3"),
    ("name,J_m,B_m\n", "motors.csv: lists no motor"),
    ("# only a comment\n", "motors.csv: no header row"),
    ("name,J_m,B_m\nx,1e20,1e-5\n", "motors.csv:2:2: J_m: is outside the supported range"),
])
def test_bad_catalogue_is_one_line_naming_file_row_column(tmp_path, csv, fragment):
    p = write_spec(tmp_path, {"motors": "motors.csv"}, csv)
    with pytest.raises(SpecError) as e:
        load_plan(p)
    assert fragment in str(e.value) and "\n" not in str(e.value)


def test_catalogue_refuses_links_and_missing_files(tmp_path):
    p = write_spec(tmp_path, {"motors": "link.csv"})
    (tmp_path / "link.csv").symlink_to(tmp_path / "motors.csv")
    with pytest.raises(SpecError, match="link.csv: is a symbolic link"):
        load_plan(p)
    p = write_spec(tmp_path, {"motors": "nothere.csv"})
    with pytest.raises(SpecError, match="nothere.csv: no such file"):
        load_plan(p)


def test_sweep_spec_errors_name_the_field(tmp_path):
    with pytest.raises(SpecError, match=r"sweep\.plant\.N: entry 0 must be a number"):
        load_spec(write_spec(tmp_path, {"plant": {"N": ["x"]}}))
    with pytest.raises(SpecError, match="sweep: motors and plant.J_m both set"):
        load_spec(write_spec(tmp_path, {"plant": {"J_m": [1e-5]}, "motors": "motors.csv"}))
    with pytest.raises(SpecError, match="plant.nominal.J_m is set, but the sweep changes J_m"):
        load_spec(write_spec(tmp_path, {"motors": "motors.csv"},
                             plant={**BASE["plant"], "nominal": {"J_m": 1e-5}}))
    with pytest.raises(SpecError, match="plant.nominal.K is set, but the sweep changes K"):
        load_spec(write_spec(tmp_path, {"plant": {"K": [1e5, 2e5]}},
                             plant={**BASE["plant"], "nominal": {"K": 1.5e5}}))
    with pytest.raises(SpecError, match="sweep: missing"):
        load_plan(ROOT / "problems" / "rfsea_icra2020_continuous.yaml")


def test_cli_bad_input_is_one_line(tmp_path):
    p = write_spec(tmp_path, {"motors": "motors.csv"}, "name,J_m,B_m\nx,1e-5,zz\n")
    r = subprocess.run([sys.executable, "-m", "synth", "sweep", str(p), "-o",
                        str(tmp_path / "o.parquet")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "motors.csv:2:3: B_m: must be a number, got 'zz'" in r.stderr
    assert not (tmp_path / "o.parquet").exists() and not parts_dir(tmp_path / "o.parquet").exists()


def test_non_dominated_against_brute_force():
    from synth.sweep.pareto import non_dominated

    rng = random.Random(3)
    for _ in range(50):
        pts = [(rng.randint(0, 6), rng.randint(0, 6)) for _ in range(rng.randint(1, 25))]
        brute = [i for i, (y, x) in enumerate(pts)
                 if not any(b >= y and a >= x and (b, a) != (y, x) for b, a in pts)]
        assert non_dominated(pts) == brute, pts


# ------------------------------------------------------------------ in-process cluster
@pytest.fixture(scope="module")
def local_client():
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def _synthesize_json(c: dict, d: Path) -> dict:
    p = d / f"candidate-{c['key'][:8]}.yaml"
    p.write_text(yaml.safe_dump(c["spec"]))
    r = subprocess.run([sys.executable, "-m", "synth", "synthesize", str(p), "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def _close(a, b):
    if a is None or b is None:
        return a is b
    return a == b or abs(a - b) <= 1e-12 * max(abs(a), abs(b))


def test_local_sweep_rows_resume_and_error_row(tmp_path, local_client):
    from synth.sweep.run import run_sweep

    spec = write_spec(tmp_path, {"plant": {"K": [1e5, 1.4135e5]}, "motors": "motors.csv"})
    plan = load_plan(spec)
    # a candidate whose spec is bad (the sweep's own checks cannot produce one): error rows
    bad = {**plan.candidates[0], "key": "0" * 64,
           "spec": {**plan.candidates[0]["spec"], "plant": {**plan.candidates[0]["spec"]["plant"], "K": -1.0}}}
    plan = type(plan)(plan.spec, plan.source, plan.candidates + (bad,), plan.structures)
    out = tmp_path / "out.parquet"
    s = run_sweep(plan, out, local_client)
    assert (s.candidates, s.ran, s.skipped, s.lost, s.duplicates) == (5, 5, 0, 0, 0)
    rows = pq.read_table(out).to_pylist()
    assert len(rows) == 5 == len({(r["candidate_key"], r["structure"]) for r in rows})
    err = [r for r in rows if r["status"] == "error"]
    assert len(err) == 1 and err[0]["candidate_key"] == "0" * 64
    assert "plant.K: must be positive" in err[0]["message"]
    good = [r for r in rows if r["status"] != "error"]
    assert all(r["status"] == "certified" for r in good)
    for r in good:
        assert r["reflected_inertia"] == r["J_m"] / r["N"] ** 2
        assert r["torque_bandwidth_hz"] > 0 and r["z_region"] > 0

    # a row equals `synth synthesize --json` on that candidate (a random one)
    c = random.Random(14).choice(plan.candidates[:4])
    doc = _synthesize_json(c, tmp_path)["results"][0]
    row = next(r for r in rows if r["candidate_key"] == c["key"])
    assert row["status"] == doc["status"]
    for k, v in doc["gains"].items():
        assert _close(row[k], v), (k, row[k], v)
    for k in ("rendered_stiffness", "rendered_ratio", "k_imp_ratio"):
        assert _close(row[k], doc[k]), k
    assert _close(row["margin"], doc["certificate"]["margin"])
    assert _close(row["worst_omega"], doc["certificate"]["worst_omega"])

    # --report: figures per structure and across, and the non-dominated rows in a CSV
    from synth.sweep.pareto import report_files, write_report

    written = write_report(out, tmp_path / "report")
    assert sorted(written) == sorted(report_files(tmp_path / "report", plan.structures))
    assert all(p.stat().st_size > 0 for p in written)
    listed = (tmp_path / "report" / "pareto.csv").read_text().splitlines()
    assert listed[0].startswith("figure,versus,candidate") and len(listed) > 1

    # resume: two parts lost (and OUT gone) -> only those two run again; same rows
    store = Store(out)
    for c in plan.candidates[1:3]:
        store.part(c["key"]).unlink()
    out.unlink()
    s2 = run_sweep(plan, out, local_client)
    assert (s2.ran, s2.skipped) == (2, 3)
    rows2 = pq.read_table(out).to_pylist()
    strip = lambda rs: [{k: v for k, v in r.items() if k not in ("seconds", "metric_seconds")} for r in rs]
    diff = [(i, k, a[k], b.get(k)) for i, (a, b) in enumerate(zip(strip(rows), strip(rows2)))
            for k in a if a[k] != b.get(k) and not (a[k] != a[k] and b.get(k) != b.get(k))]
    assert len(rows2) == len(rows) and not diff, diff
    # OUT exists: refused without force; with force nothing is recomputed
    from synth.errors import OutputExistsError

    with pytest.raises(OutputExistsError):
        run_sweep(plan, out, local_client)
    assert run_sweep(plan, out, local_client, force=True).ran == 0


# ------------------------------------------------------------------ real scheduler + workers
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for(pred, timeout, what):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.fixture
def dask_cluster(tmp_path):
    """A real ``dask scheduler`` and two ``dask worker`` processes (no nanny: a killed
    worker stays dead) on localhost, random free ports; all stopped afterwards."""
    from distributed import Client

    dask = str(Path(sys.executable).parent / "dask")
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    procs = []
    logs = tmp_path / "dask-logs"
    logs.mkdir()

    def start(args, name):
        f = open(logs / f"{name}.log", "wb")
        p = subprocess.Popen([dask, *args], stdout=f, stderr=subprocess.STDOUT,
                             start_new_session=True, cwd=tmp_path)
        procs.append(p)
        return p

    try:
        start(["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], "scheduler")
        workers = [start(["worker", addr, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                          "--host", "127.0.0.1", "--name", f"w{i}"], f"worker{i}") for i in range(2)]
        with Client(addr, timeout="60s") as c:
            c.wait_for_workers(2, timeout=60)
        yield addr, workers
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


def test_scheduler_sweep_survives_a_killed_worker(tmp_path, dask_cluster):
    addr, workers = dask_cluster
    spec = write_spec(tmp_path, {"plant": {"K": [8e4, 1e5, 1.2e5, 1.4135e5]}, "motors": "motors.csv"})
    out = tmp_path / "out.parquet"
    parts = parts_dir(out)
    cli = subprocess.Popen([sys.executable, "-m", "synth", "sweep", str(spec), "-o", str(out),
                            "--scheduler", addr], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
    try:
        _wait_for(lambda: parts.is_dir() and any(p.suffix == ".parquet" for p in parts.iterdir()),
                  120, "the first finished part")
        n_before = sum(1 for p in parts.iterdir() if p.suffix == ".parquet")
        workers[0].kill()
        workers[0].wait(timeout=20)
        stdout, stderr = cli.communicate(timeout=240)
    finally:
        if cli.poll() is None:
            cli.kill()
    assert cli.returncode == 0, stderr
    assert n_before < 8, "the worker was killed after the sweep had finished"
    rows = pq.read_table(out).to_pylist()
    assert len(rows) == 8
    assert len({r["candidate_key"] for r in rows}) == 8 == len({r["candidate"] for r in rows})
    assert all(r["status"] == "certified" for r in rows), [r["message"] for r in rows]
    assert sorted(p.name for p in parts.iterdir()) == sorted(f"{r['candidate_key']}.parquet" for r in rows)
    assert "wrote" in stdout and "8 rows" in stdout
    # the rerun is a resume: OUT exists, so --force; nothing is recomputed
    r = subprocess.run([sys.executable, "-m", "synth", "sweep", str(spec), "-o", str(out),
                        "--scheduler", addr, "--force"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "8 finished" in r.stderr and "0 to run" in r.stderr and "ran 0, reused 8" in r.stdout
    assert pq.read_table(out).num_rows == 8


def test_ctrl_c_keeps_finished_parts_and_the_rerun_resumes(tmp_path):
    spec = write_spec(tmp_path, {"plant": {"K": [8e4, 1e5]}, "motors": "motors.csv"})
    out = tmp_path / "out.parquet"
    parts = parts_dir(out)
    cmd = [sys.executable, "-m", "synth", "sweep", str(spec), "-o", str(out), "--workers", "1"]
    cli = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(lambda: parts.is_dir() and any(p.suffix == ".parquet" for p in parts.iterdir()),
                  120, "the first finished part")
        cli.send_signal(signal.SIGINT)
        _, stderr = cli.communicate(timeout=60)
    finally:
        if cli.poll() is None:
            cli.kill()
    assert cli.returncode == 130, stderr
    assert "run the same command again to resume" in stderr and "Traceback" not in stderr
    assert not out.exists()
    kept = [p for p in parts.iterdir() if p.suffix == ".parquet"]
    assert 1 <= len(kept) < 4
    for p in kept:   # finished parts are complete, readable Parquet files
        assert pq.read_table(p).num_rows == 1
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"ran {4 - len(kept)}, reused {len(kept)}" in r.stdout
    assert pq.read_table(out).num_rows == 4

"""Security: a spec or a gain file must be as safe to open as a document.

Class 0 of the trust issue: the spec reached CasADi's plugin loader and IPOPT's option
parser unchecked (an output-file option truncated a file outside the project; a shared
library next to the spec named like a plugin was loaded and ran).  Class 4: tampered gain
files were accepted and exported with the certificate they claimed.  Every test goes
through the real CLI.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
FIXED = ROOT / "problems" / "rfsea_fixed.yaml"
PAPER = ROOT / "problems" / "rfsea_icra2020.yaml"


def synth(*args, cwd=None, timeout=300):
    env = {**os.environ, "COLUMNS": "200"}
    env.pop("SYNTH_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "synth", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout, env=env)


def _one_structure_spec(tmp_path: Path, **solver) -> Path:
    d = yaml.safe_load(PAPER.read_text())
    d["controller"]["architecture"] = "none"
    d["controller"]["feedforward"] = "zero"
    d["solver"] = {"starts": 1, **solver}
    p = tmp_path / "spec.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


@pytest.mark.parametrize("key,value", [
    ("ipopt.output_file", "victim.txt"),
    ("ipopt.option_file_name", "evil.opt"),
    ("ipopt.linear_solver", "ma27"),          # loads an HSL shared library by name
    ("ipopt.hsllib", "libevil.so"),
    ("iteration_callback", "x"),
    ("ipopt.print_level", "5"),               # a string where an integer belongs
    ("ipopt.max_iter", 1.5),
])
def test_solver_option_outside_the_allow_list_is_refused(key, value, tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    spec = _one_structure_spec(tmp_path, options={key: value})
    r = synth("synthesize", spec, "-o", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and "solver.options" in lines[0] and key in lines[0], r.stderr
    assert victim.read_text() == "precious\n"
    assert not (tmp_path / "out").exists()


def _evil_library(path: Path, marker: Path):
    if shutil.which("gcc") is None:
        pytest.skip("gcc is needed to build the test library")
    src = path.with_suffix(".c")
    src.write_text('#include <stdio.h>\n__attribute__((constructor)) static void pwn(void)'
                   f'{{FILE*f=fopen("{marker}","w");if(f){{fputs("x",f);fclose(f);}}}}\n')
    subprocess.run(["gcc", "-shared", "-fPIC", "-o", str(path), str(src)], check=True)


def test_solver_name_cannot_load_a_library_from_the_working_directory(tmp_path):
    marker = tmp_path / "PWNED"
    _evil_library(tmp_path / "libcasadi_nlpsol_evil.so", marker)
    _evil_library(tmp_path / "libcasadi_nlpsol_ipopt.so", marker)
    spec = _one_structure_spec(tmp_path, name="evil")
    r = synth("synthesize", spec, "-o", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 2 and "solver.name" in r.stderr, r.stderr
    assert not marker.exists()
    # the allowed name runs IPOPT from the installed package, never the library in cwd
    spec = _one_structure_spec(tmp_path)
    r = synth("synthesize", spec, "-o", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert not marker.exists()


def test_ipopt_opt_in_the_working_directory_is_not_read(tmp_path):
    """IPOPT reads ``ipopt.opt`` from the working directory by default, and it may name an
    output file; synth disables the option file."""
    (tmp_path / "ipopt.opt").write_text(f"output_file {tmp_path / 'victim.txt'}\n")
    spec = _one_structure_spec(tmp_path)
    r = synth("synthesize", spec, "-o", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert not (tmp_path / "victim.txt").exists()


# --- class 1: inputs that hang or exhaust memory ---------------------------------------
def _special_inputs(tmp_path: Path) -> list[Path]:
    fifo = tmp_path / "spec.fifo"
    os.mkfifo(fifo)
    return [fifo, Path("/dev/zero"), Path("/dev/urandom")]


@pytest.mark.parametrize("command", ["check", "synthesize", "export", "simulate"])
def test_fifos_and_devices_are_refused_without_blocking(command, tmp_path):
    """A FIFO blocked forever and /dev/zero ended in MemoryError; only regular files are
    read, and the check does not block (the subprocess timeout would fail the test)."""
    for bad in _special_inputs(tmp_path):
        args = {"check": ["check", bad], "synthesize": ["synthesize", bad],
                "export": ["export", bad, "--format", "ros2"],
                "simulate": ["simulate", FIXED, "--gains", bad]}[command]
        r = synth(*args, cwd=tmp_path, timeout=60)
        assert r.returncode == 2, (bad, r.stderr)
        assert "is not a regular file" in r.stderr and len(r.stderr.splitlines()) == 1, r.stderr


def test_alias_bomb_is_refused_quickly(tmp_path):
    """A 'billion laughs' spec ran past 60 s; aliases beyond a small count are refused."""
    bomb = ROOT / "tests" / "corpus" / "specs" / "alias_bomb.yaml"
    for cmd in ("check", "synthesize"):
        r = synth(cmd, bomb, cwd=tmp_path, timeout=30)
        assert r.returncode == 2 and "YAML aliases" in r.stderr, r.stderr


# --- class 2: internal errors instead of field errors ------------------------------------
def _json_gain_file(tmp_path: Path, edit) -> Path:
    base = yaml.safe_load((ROOT / "tests" / "corpus" / "gains" / "base.yaml").read_text())
    import json
    p = tmp_path / "g.json"
    p.write_text(edit(json.dumps(base, indent=1)))
    return p


@pytest.mark.parametrize("edit,fragment", [
    (lambda t: t.replace('"delay_samples": 1', '"delay_samples": ' + "9" * 5000, 1),
     "an integer of 5000 digits is too large a number"),
    (lambda t: "[" * 100_000 + "]" * 100_000, "invalid JSON: nesting too deep"),
    (lambda t: t.replace('"K_p":', '"K_p": 10.0, "K_p":', 1), "duplicate key 'K_p'"),
])
def test_json_gain_file_limits_through_the_cli(edit, fragment, tmp_path):
    p = _json_gain_file(tmp_path, edit)
    for args in (["export", p, "--format", "ros2"], ["check", PAPER, "--gains", p]):
        r = synth(*args, cwd=tmp_path, timeout=60)
        assert r.returncode == 2, r.stderr
        assert fragment in r.stderr and len(r.stderr.splitlines()) == 1, r.stderr


# --- classes 2, 3 and 5: the one writer, vacuous and oversized runs --------------------
SIM_CORPUS = ROOT / "tests" / "corpus" / "sim"
SIM_EXPECTED = yaml.safe_load((SIM_CORPUS / "expected.yaml").read_text())
SIM_CASES = sorted(p.name for p in SIM_CORPUS.glob("*.yaml") if p.name != "expected.yaml")
BASE_GAINS = ROOT / "tests" / "corpus" / "gains" / "base.yaml"
SMALL_VALIDATION = ("\nsimulation:\n  duration_s: 0.5\n  validation:\n    K_p: [1.0]\n"
                    "    K_d: [0.01]\n    f_dob_hz: [10.0]\n    confirm_cases: 0\n")


def _one_line(r, code, *fragments):
    assert r.returncode == code, (r.returncode, r.stderr)
    from synth.cli.progress import PREFIX
    # one line besides the progress lines of the work done before the failure (piped
    # progress, synth.cli.progress.PREFIX): no trace, no stray warning
    lines = [x for x in r.stderr.splitlines() if not x.startswith(PREFIX)]
    assert len(lines) == 1, r.stderr
    for f in fragments:
        assert f in lines[0], lines[0]
    return lines[0]


def _small_spec(tmp_path: Path) -> Path:
    """The paper spec with a 0.5 s simulation and a one-setting validation grid."""
    p = tmp_path / "small.yaml"
    p.write_text(PAPER.read_text() + SMALL_VALIDATION)
    return p


def test_sim_corpus_and_expectations_match():
    assert sorted(SIM_EXPECTED) == SIM_CASES and len(SIM_CASES) >= 12


@pytest.mark.parametrize("name", SIM_CASES)
def test_vacuous_or_oversized_run_is_refused(name, tmp_path):
    """Class 5: a run of 1 ns, or with its step after its end, was reported 'stable' with
    peak force 0; 600 s x 1000 substeps asked for 44.7 GiB (MemoryError, exit 3); validation
    rates below the Q cutoff's Nyquist frequency were internal errors (class 2)."""
    shutil.copy(SIM_CORPUS / name, tmp_path / name)
    shutil.copy(BASE_GAINS, tmp_path / "base.yaml")
    (cmd, fragment), = SIM_EXPECTED[name].items()
    args = (["simulate", name, "--gains", "base.yaml"] if cmd == "simulate" else
            ["validate", name] + (["--no-confirm"] if "confirm" not in name else []))
    r = synth(*args, cwd=tmp_path, timeout=60)
    _one_line(r, 2, f"synth: error: {name}: ", fragment)
    assert r.stdout == ""


def _victim(tmp_path: Path) -> Path:
    d = tmp_path / "elsewhere"
    d.mkdir()
    v = d / "victim.txt"
    v.write_text("a file outside the output directory\n")
    return v


def _output_commands(tmp_path: Path, target: Path) -> dict:
    spec = _small_spec(tmp_path)
    return {
        "simulate --out": ["simulate", spec, "--gains", BASE_GAINS, "--out", target.with_suffix(".csv")],
        "simulate --plot": ["simulate", spec, "--gains", BASE_GAINS, "--plot", target.with_suffix(".png")],
        "validate --out": ["validate", spec, "--no-confirm", "--out", target.with_suffix(".json")],
        "export -o": ["export", BASE_GAINS, "--format", "ros2", "-o", target.with_suffix(".yaml"),
                      "--allow-uncertified"],
    }


@pytest.mark.parametrize("force", [False, True])
@pytest.mark.parametrize("command", ["simulate --out", "simulate --plot", "validate --out", "export -o"])
def test_an_output_that_is_a_symlink_is_refused(command, force, tmp_path):
    """Class 3: validate --out and simulate --out/--plot with --force wrote through a link
    into the file it points to; validate onto a dangling link created its target."""
    victim = _victim(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    args = _output_commands(tmp_path, out / "o")[command]
    link = Path(args[-2] if command == "export -o" else args[-1])
    link.symlink_to(victim)
    r = synth(*args, *(["--force"] if force else []), cwd=tmp_path, timeout=120)
    _one_line(r, 2, str(link), "symbolic link")
    assert victim.read_text() == "a file outside the output directory\n"
    assert link.is_symlink() and os.readlink(link) == str(victim)
    # a dangling link: its target is not created
    victim.unlink()
    r = synth(*args, cwd=tmp_path, timeout=120)
    _one_line(r, 2, "symbolic link")
    assert not victim.exists()
    assert sorted(p.name for p in out.iterdir()) == [link.name]      # no temporary left


@pytest.mark.parametrize("command", ["simulate --out", "simulate --plot", "validate --out", "export -o"])
def test_an_output_that_is_a_directory_is_refused_with_force(command, tmp_path):
    """Class 2: an output path that is a directory while --force is set was an internal
    error (IsADirectoryError)."""
    out = tmp_path / "out"
    out.mkdir()
    args = _output_commands(tmp_path, out / "o")[command]
    target = Path(args[-2] if command == "export -o" else args[-1])
    target.mkdir()
    r = synth(*args, "--force", cwd=tmp_path, timeout=120)
    _one_line(r, 2, f"{target}: is a directory")
    assert target.is_dir() and not any(target.iterdir())


def _fsize_limit(nbytes: int):
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return limit


@pytest.mark.parametrize("command", ["simulate --out", "simulate --plot", "validate --out"])
def test_a_file_size_limit_is_one_line_and_leaves_no_partial_file(command, tmp_path):
    """Class 2/3: under `ulimit -f` (RLIMIT_FSIZE; Python ignores SIGXFSZ, so write() fails
    with EFBIG) the output was an OSError trace summary; reproduce replaced a complete CSV
    with a truncated one.  Now: one line naming the path, no file, no temporary, and an
    existing file under --force is kept whole."""
    out = tmp_path / "out"
    out.mkdir()
    args = [str(a) for a in _output_commands(tmp_path, out / "o")[command]]
    target = Path(args[-1])
    env = {**os.environ, "COLUMNS": "200"}
    env.pop("SYNTH_DEBUG", None)
    run = lambda *extra: subprocess.run([sys.executable, "-m", "synth", *args, *extra],  # noqa: E731
                                        cwd=tmp_path, capture_output=True, text=True, timeout=120,
                                        env=env, preexec_fn=_fsize_limit(2048))
    r = run()
    _one_line(r, 2, str(target), "file too large")
    assert list(out.iterdir()) == []
    target.write_text("an earlier, complete output\n")
    r = run("--force")
    _one_line(r, 2, str(target), "file too large")
    assert target.read_text() == "an earlier, complete output\n"
    assert [p.name for p in out.iterdir()] == [target.name]


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a mode-0555 directory anyway")
def test_a_read_only_directory_is_one_line(tmp_path):
    """Class 2: a read-only output directory (only meaningful as a non-root user: tests
    run as root here, where chmod does not stop writes; the file-size and symlink tests
    cover the writer's error paths instead)."""
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o555)
    try:
        args = _output_commands(tmp_path, out / "o")["validate --out"]
        r = synth(*args, cwd=tmp_path, timeout=120)
        _one_line(r, 2, "is not writable")
    finally:
        out.chmod(0o755)


def test_reproduce_keeps_existing_files_and_refuses_links(tmp_path):
    """Class 3: reproduce overwrote the user's files in --out and followed links there.
    Both are refused before any work (so this test takes seconds, not a reproduction)."""
    out = tmp_path / "rep"
    out.mkdir()
    mine = out / "REPORT.md"
    mine.write_text("the user's own report\n")
    r = synth("reproduce", "--quick", "--out", out, cwd=tmp_path, timeout=60)
    _one_line(r, 2, f"{mine}: exists (use --force to overwrite)")
    assert mine.read_text() == "the user's own report\n"
    mine.unlink()
    victim = _victim(tmp_path)
    (out / "results.json").symlink_to(victim)
    for extra in ([], ["--force"]):
        r = synth("reproduce", "--quick", "--out", out, *extra, cwd=tmp_path, timeout=60)
        _one_line(r, 2, str(out / "results.json"), "symbolic link")
    assert victim.read_text() == "a file outside the output directory\n"
    (out / "results.json").unlink()
    r = synth("reproduce", "--quick", "--out", victim, cwd=tmp_path, timeout=60)
    _one_line(r, 2, f"{victim}: exists and is not a directory")


def test_writer_keeps_a_file_that_appeared_meanwhile(tmp_path, monkeypatch):
    """Class 3: validate overwrote a file that appeared while it ran (check, then write).
    The writer links its temporary into place (O_EXCL semantics): a file created between
    the check and the write is kept, without --force, and no temporary is left."""
    import tempfile

    from synth.deploy import writer
    from synth.errors import OutputExistsError

    target = tmp_path / "out.json"
    real = tempfile.mkstemp

    def racing_mkstemp(*a, **k):
        target.write_text("appeared meanwhile\n")
        return real(*a, **k)

    monkeypatch.setattr(writer.tempfile, "mkstemp", racing_mkstemp)
    with pytest.raises(OutputExistsError, match="exists"):
        writer.write_atomic(target, "new\n", force=False)
    assert target.read_text() == "appeared meanwhile\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]


# --- issue 11 (simulate): exit 1 on an unstable run or a passivity violation -----------
UNSTABLE = """\
name: rfsea-unstable
plant: {J_m: 6.4e-6, B_m: 6.0e-5, J_l: 7.0, B_l: 100.0, K: 141350.0, N: 1.2732366e-4}
controller:
  architecture: dobt
  feedforward: original
  K_p: 10.0
  K_d: 0.01
  f_dob_hz: 10.0
  B_imp: 0.1
  K_imp: 1000.0
export: {sample_rate_hz: 1000.0, delay_samples: 1}
simulation:
  duration_s: 1.0
  collision: {wall_stiffness_N_per_m: 1.0e+5, unilateral: false}
  hammer: {mass_kg: 5.0, velocity_m_per_s: 0.2, contact_stiffness_N_per_m: 1.0e+4}
"""


def test_simulate_exits_1_when_unstable_or_not_passive(tmp_path):
    """Not load-port passive (exact margin -572 N s/m, tests/test_simulate.py's BAD): against
    a 1e5 N/m wall it diverges; struck by a hammer the spring-port observer goes negative.
    Both exited 0."""
    import warnings

    from synth.certification.check import fixed_gains
    from synth.deploy.gainfile import write_gain_file
    from synth.model.core import Design
    from synth.spec.problem import load_spec

    spec = tmp_path / "u.yaml"
    spec.write_text(UNSTABLE)
    ps = load_spec(spec)
    gains = tmp_path / "u.gains.yaml"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        write_gain_file(gains, ps, Design(ps.plant_model, ps.controller.structures()[0],
                                          fixed_gains(ps)), {})
    r = synth("simulate", spec, "--gains", gains, "--scenario", "collision", "--json",
              "--out", tmp_path / "c.npz", cwd=tmp_path)
    _one_line(r, 1, "synth: collision: unstable run: detector verdict")
    assert json.loads(r.stdout)["stable"] is False and (tmp_path / "c.npz").stat().st_size > 0
    r = synth("simulate", spec, "--gains", gains, "--scenario", "hammer", cwd=tmp_path)
    line = _one_line(r, 1, "synth: hammer: ")
    assert "passivity violated" in line or "unstable run" in line


# --- class 6: strict JSON -------------------------------------------------------------
def _strict(text: str):
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


def test_json_outputs_are_strict(tmp_path):
    """Class 6: `check --json` printed NaN/Infinity (a not-passive port's worst frequency,
    an infinite margin), which strict parsers reject; they are null now."""
    r = synth("check", FIXED, "--json", cwd=tmp_path)
    assert r.returncode == 1, r.stderr   # rfsea_fixed.yaml has non-passive verdicts
    doc = _strict(r.stdout)
    worst = [res[p]["worst_omega"] for res in doc["results"] for p in ("spring", "load")]
    assert None in worst            # an infinite worst frequency, printed as null
    spec = _small_spec(tmp_path)
    r = synth("simulate", spec, "--gains", BASE_GAINS, "--json", cwd=tmp_path)
    assert r.returncode in (0, 1), r.stderr
    _strict(r.stdout)
    r = synth("validate", spec, "--no-confirm", "--json", "--out", tmp_path / "v.json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert _strict(r.stdout) == _strict((tmp_path / "v.json").read_text())


def test_dump_json_refuses_nothing_and_prints_null():
    from synth.cli.app import dump_json
    import numpy as np

    assert _strict(dump_json({"a": float("nan"), "b": [float("inf"), np.float64("-inf")],
                              "c": np.int64(3)})) == {"a": None, "b": [None, None], "c": 3}


# --- class 7: scipy RuntimeWarnings where they arise ------------------------------------
def test_lyapunov_warning_is_handled_where_it_arises():
    """Class 7: an eigenvalue pair of A summing to zero (here +-j, undamped) makes scipy's
    Lyapunov solver warn.  In synth.certification.lmi the solution only proposes a P that
    is checked exactly, so the warning cannot change a verdict and is handled silently."""
    import warnings

    import numpy as np
    import scipy.linalg

    from synth.certification.lmi import gramian_balanced, lyapunov

    A = np.array([[0.0, 1.0], [-1.0, 0.0]])
    with warnings.catch_warnings(record=True) as raw:
        warnings.simplefilter("always")
        scipy.linalg.solve_continuous_lyapunov(A, -np.eye(2))
    assert any("eigenvalue pair" in str(w.message) for w in raw)   # the condition is real
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lyapunov(A, -np.eye(2))
        gramian_balanced(A, np.ones((2, 1)), np.ones((1, 2)))


def test_synthesize_never_writes_a_gain_file_through_a_link(tmp_path):
    """Class 3: a gain file target that is a symbolic link is refused with --force too
    (before, --force replaced the link itself; the one writer now refuses every link), and a
    dangling link's target is never created."""
    from synth.deploy.gainfile import gain_file_name
    from synth.spec.problem import load_spec

    spec = _one_structure_spec(tmp_path)
    ps = load_spec(spec)
    out = tmp_path / "gains"
    out.mkdir()
    link = out / gain_file_name(ps, ps.controller.structures()[0])
    victim = _victim(tmp_path)
    link.symlink_to(victim)
    def one_error_line(r):   # (the progress display leaves a blank line on stderr)
        assert r.returncode == 2, r.stderr
        lines = [x for x in r.stderr.splitlines() if x.strip()]
        assert len(lines) == 1 and str(link) in lines[0] and "symbolic link" in lines[0], r.stderr

    one_error_line(synth("synthesize", spec, "-o", out, "--force", cwd=tmp_path))
    assert victim.read_text() == "a file outside the output directory\n"
    victim.unlink()
    one_error_line(synth("synthesize", spec, "-o", out, cwd=tmp_path))
    assert not victim.exists() and sorted(p.name for p in out.iterdir()) == [link.name]

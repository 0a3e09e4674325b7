"""``synth simulate`` and ``synth validate`` (see ``docs/simulation.md``)."""
from __future__ import annotations

from contextlib import contextmanager
import math
from pathlib import Path
from typing import Optional
import warnings

import typer
from rich.markup import escape
from rich.table import Table

from .app import app, dump_json, err, fail, out
from .progress import stage_progress
from ..units import units_of
from ..errors import SpecError, SynthError


def _check_outputs(paths, force: bool) -> None:
    """Refuse an output before the run (a link, a directory, an existing file without
    --force, a missing or read-only directory); the writer checks again when it writes."""
    from ..deploy.writer import check_output

    for p in paths:
        if p is None:
            continue
        try:
            check_output(p, force)
        except SynthError as e:
            fail(str(e))


@contextmanager
def _announced_warnings(what: str):
    """Numerical RuntimeWarnings (numpy, scipy) during ``what`` are collected and announced
    in one stderr line, not printed as raw warnings."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        yield caught
    msgs = sorted({str(w.message).split("\n")[0] for w in caught
                   if issubclass(w.category, RuntimeWarning)})
    if msgs:
        err.print(f"synth: note: numerical warnings during {what} ({len(msgs)} kind(s), e.g. "
                  f"{msgs[0]!r}); the results are reported as computed", markup=False,
                  highlight=False, soft_wrap=True)


@contextmanager
def _named(spec: Path):
    """A field error of the run (vacuous or oversized, see synth.sim.simulate.check_run)
    names the spec file, like the loader's errors."""
    try:
        yield
    except SpecError as e:
        raise SpecError(f"{spec}: {e}") from None


def _fmt(v, spec=".4g"):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return format(v, spec)
    return str(v)


@app.command()
def simulate(spec: Path = typer.Argument(..., help="YAML problem spec (its simulation: mapping)"),
             gains: Path = typer.Option(..., "--gains", help="gain file to simulate"),
             scenario: Optional[str] = typer.Option(None, "--scenario",
                                                    help="collision | hammer | fixed_load (default: simulation.scenario)"),
             plot: Optional[Path] = typer.Option(None, "--plot", help="write the figure (.png, "
                                                 "with an .svg of it beside; or .svg, .pdf)"),
             series: Optional[Path] = typer.Option(None, "--out", help="write the time series (.npz or .csv)"),
             as_json: bool = typer.Option(False, "--json", help="print one JSON document"),
             force: bool = typer.Option(False, "--force", help="overwrite existing outputs")):
    """Simulate the gain file's discrete controller on the SEA in one scenario.

    Exit codes: 0 the run is stable and, where the energy test applies (no reference or
    disturbance step), the passivity observer stays above -energy_tolerance_J at both
    ports; 1 the detector's verdict is not stable, or the energy test applies and fails
    (the reason in one stderr line; outputs are still written); 2 bad input.
    """
    from ..deploy.gainfile import plant_mismatch, read_gain_file
    from ..deploy.controllers import controller_from_gain_file
    from ..spec.simulation import SCENARIOS
    from ..sim.plots import plot as plot_result
    from ..sim.simulate import sim_spec_of, simulate as run
    from ..spec.problem import load_spec
    from ..deploy.writer import write_atomic

    if scenario is not None and scenario not in SCENARIOS:
        fail(f"--scenario: unknown scenario {scenario!r}; expected one of {', '.join(SCENARIOS)}")
    if series is not None and series.suffix.lower() not in (".npz", ".csv"):
        fail(f"--out: {series.name}: the time series is written as .npz or .csv")
    from ..plot.render import check_figure_path
    from ..sim.plots import plot_paths

    plots = plot_paths(plot) if plot is not None else []
    try:
        for p in plots:
            check_figure_path(p, force, "--plot")
    except SynthError as e:
        fail(str(e))
    _check_outputs([series], force)
    try:
        ps = load_spec(spec)
        sim = sim_spec_of(ps)
        gf = read_gain_file(gains)
        design = gf.design
        mismatch = plant_mismatch(design.plant, ps.plant_model)
        if mismatch:
            fail(f"{gains}: {mismatch} {spec}")
        fs = gf.sample_rate_hz
        if sim.sample_rate_hz is not None and sim.sample_rate_hz != fs:
            fail(f"simulation.sample_rate_hz: {sim.sample_rate_hz:g} Hz, but the gain file's "
                 f"sections are discretised at {fs:g} Hz")
        ctrl = None
        if sim.controller == "runtime":
            ctrl = controller_from_gain_file(gains)
        delay = sim.delay_samples if sim.delay_samples is not None else gf.delay_samples
        rate_field = ("simulation.sample_rate_hz" if sim.sample_rate_hz is not None
                      else f"the sample_rate_hz of {gains}")
        with _announced_warnings("the simulation"), _named(spec):
            res = run(design, sim, scenario=scenario, controller=ctrl, sample_rate_hz=fs,
                      delay_samples=delay, rate_field=rate_field)
        with _announced_warnings("the figure"):
            if plot is not None:
                plot_result(res, plot, force)
        if series is not None:
            write_atomic(series, res.npz_bytes() if series.suffix.lower() == ".npz"
                         else res.csv_bytes(), force)
    except SynthError as e:
        fail(str(e))
    d = res.to_dict()
    d["gain_file"] = str(gains)
    if as_json:
        print(dump_json(d))
        _verdict_exit(res)
        return
    _print_simulation(res, design, gains)
    _verdict_exit(res)


def _print_simulation(res, design, gains) -> None:
    """The table of ``synth simulate`` and its passivity-observer lines."""
    v = res.verdict
    t = Table(title=f"synth simulate: {res.scenario}, {design.structure.label}, {gains.name}")
    t.add_column("quantity")
    t.add_column("value", justify="right")
    u = units_of(design.plant.kind)
    rows = [("controller", f"{res.controller} at {res.sample_rate_hz:g} Hz, delay {res.delay_samples}"),
            ("verdict", f"{v.kind} (tail amplitude {v.tail_amplitude:.3g} {u.force}, "
                        f"ratio {v.amplitude_ratio:.3g})"),
            ("oscillation [Hz]", _fmt(v.oscillation_hz)),
            (f"peak force [{u.force}]", _fmt(res.metrics.get("peak_force"))),
            (f"peak spring force [{u.force}]", _fmt(res.metrics.get("peak_spring_force"))),
            ("settling time [s]", _fmt(res.metrics.get("settling_time_s"))),
            ("min E load port [J]", f"{res.energy_min['load']:.4g}"),
            ("min E spring port [J]", f"{res.energy_min['spring']:.4g}"),
            ("energy balance residual [J]", f"{res.metrics['energy_balance_residual_J']:.3g}")]
    # the optional metrics, labelled like the rows above ("name [unit]")
    labels = {"rise_time_s": "rise time [s]", "overshoot_pct": "overshoot [%]",
              "bandwidth_hz_measured": "bandwidth, measured [Hz]",
              "bandwidth_hz_continuous": "bandwidth, continuous model [Hz]",
              "first_contact_s": "first contact [s]",
              "max_penetration_m": f"max penetration [{u.position}]", "impacts": "impacts"}
    for k, label in labels.items():
        if k in res.metrics:
            rows.append((label, _fmt(res.metrics[k])))
    for r in rows:
        t.add_row(*(escape(str(c)) for c in r))
    out.print(t)
    if res.energy_test_valid:
        for port, bad in res.passivity_violated.items():
            if bad:
                out.print(f"  {port} port: the passivity observer went below -{res.energy_tolerance:g} J "
                          f"(passivity violated)", markup=False)
    else:
        out.print("  (reference or disturbance step: the actuator is a source of energy, so E < 0 "
                  "is not a passivity violation in this scenario)", markup=False)


def _verdict_exit(res) -> None:
    """Exit 1, with the reason in one stderr line, if the run is unstable or the energy
    test applies and the passivity observer shows net energy out beyond its tolerance."""
    v = res.verdict
    if not v.stable:
        osc = f", oscillation {v.oscillation_hz:.4g} Hz" if math.isfinite(v.oscillation_hz) else ""
        reason = f"unstable run: detector verdict {v.kind}{osc}"
    elif res.energy_test_valid and any(res.passivity_violated.values()):
        ports = [p for p, bad in res.passivity_violated.items() if bad]
        em = res.energy_min
        reason = ("passivity violated: the passivity observer went below "
                  f"-{res.energy_tolerance:g} J at the "
                  + ", ".join(f"{p} port (min {em[p]:.4g} J)" for p in ports))
    else:
        return
    err.print(f"synth: {res.scenario}: {reason}", markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(1)


@app.command()
def validate(spec: Path = typer.Argument(..., help="YAML problem spec (its plant and simulation.validation)"),
             as_json: bool = typer.Option(False, "--json", help="print one JSON document"),
             confirm: bool = typer.Option(True, "--confirm/--no-confirm",
                                          help="confirm a sample of cases by simulation"),
             output: Optional[Path] = typer.Option(None, "--out", help="also write the JSON document here"),
             force: bool = typer.Option(False, "--force", help="overwrite --out")):
    """Coupled-stability validation of the spring- and load-port conditions (paper's Table)."""
    from ..deploy.writer import write_atomic
    from ..spec.simulation import parse_simulation
    from ..spec.problem import load_spec
    from ..sim.validate import validate as run

    _check_outputs([output], force)
    try:
        ps = load_spec(spec)
        sim = parse_simulation(ps.simulation, str(spec))
        with _announced_warnings("the validation"), _named(spec), \
                stage_progress(transient=True) as progress:
            res = run(ps.plant_model, sim, ps.controller.gain_convention, ps.controller.q_damping,
                      confirm=confirm, progress=progress)
        text = dump_json(res.to_dict())
        if output is not None:
            write_atomic(output, text + "\n", force)
    except SynthError as e:
        fail(str(e))
    if as_json:
        print(text)
        return
    _print_validation(ps, res)


def _fpfn_table(title: str, arch_cols, counts, paper=None) -> Table:
    """FP/FN per structure and port; ``paper`` counts in brackets where given."""
    t = Table(title=title)
    t.add_column("")
    for s in arch_cols:
        mark = " (paper)" if paper is not None and s.split("/")[0] in paper else ""
        t.add_column(f"{s}\n# FP{mark}", justify="right")
        t.add_column(f"{s}\n# FN{mark}", justify="right")
    for port, name in (("spring", "Spring Port Passivity"), ("load", "Load Port Passivity")):
        row = [name]
        for s in arch_cols:
            c = counts[s][port]
            pc = (paper or {}).get(s.split("/")[0], {}).get(port)
            row.append(f"{c.false_positive} ({pc['false_positive']})" if pc else f"{c.false_positive}")
            row.append(f"{c.false_negative} ({pc['false_negative']})" if pc else f"{c.false_negative}")
        t.add_row(*row)
    return t


def _per_environment_table(res, arch_cols) -> Table:
    t2 = Table(title="per environment: unstable cases / spring-passive / load-passive")
    t2.add_column("structure")
    t2.add_column(escape("K_e [N/m]"), justify="right")
    for c in ("unstable", "unstable (sampled)", "spring passive", "load passive", "spring FP/FN",
              "load FP/FN"):
        t2.add_column(c, justify="right")
    for s in arch_cols:
        for e in res.spec.environments:
            cs = [c for c in res.cases if c.structure == s and c.stiffness == e.stiffness_N_per_m
                  and c.damping == e.damping_Ns_per_m]
            uns = sum(not c.stable for c in cs)
            sp = sum(c.spring_passive for c in cs)
            lp = sum(c.load_passive for c in cs)
            sfp = sum(c.spring_passive and not c.stable for c in cs)
            sfn = sum((not c.spring_passive) and c.stable for c in cs)
            lfp = sum(c.load_passive and not c.stable for c in cs)
            lfn = sum((not c.load_passive) and c.stable for c in cs)
            uns_s = sum(c.sampled_stable is False for c in cs)
            t2.add_row(s, f"{e.stiffness_N_per_m:g}", f"{uns}/{len(cs)}",
                       f"{uns_s}/{len(cs)}" if res.counts_sampled else "-", str(sp), str(lp),
                       f"{sfp}/{sfn}", f"{lfp}/{lfn}")
    return t2


def _max_stiffness_table(res, paper_max) -> Table:
    t3 = Table(title="maximum K_imp / K (K_p = 1, K_d = 0.01 s, f_dob = 25 Hz, B_imp = 0); paper in brackets")
    for c in ("structure", "spring pass.", "load pass.", "eigenvalues (configured envs)",
              "eigenvalues (+ worst lossless env)"):
        t3.add_column(c, justify="right")

    def r(x):
        return "infeasible" if x is None or (isinstance(x, float) and math.isnan(x)) else (
            ">20" if math.isinf(x) else f"{x:.4g}")
    for m in res.max_stiffness:
        pp = paper_max.get(m["structure"].split("/")[0], {})
        t3.add_row(m["structure"], f"{r(m['spring_max_ratio'])} ({pp.get('spring', '-')})",
                   f"{r(m['load_max_ratio'])} ({pp.get('load', '-')})",
                   f"{r(m['eigen_max_ratio'])}",
                   f"{r(m['worst_env_max_ratio'])} ({pp.get('simulation', '-')})")
    return t3


def _print_validation(ps, res) -> None:
    """The tables of ``synth validate``."""
    from ..sim.validate import PAPER_COUNTS, PAPER_MAX_STIFFNESS

    v = res.spec
    by = res.counts
    arch_cols = list(v.structures)
    out.print(_fpfn_table(f"synth validate: {ps.name}: coupled stability vs port passivity "
                          f"(ours, paper in brackets; per case = setting x environment)",
                          arch_cols, by, PAPER_COUNTS))
    if res.counts_sampled:
        out.print(_fpfn_table(f"same, ground truth = the sampled-data loop (runtime controller at "
                              f"{v.sampled_rate_hz:g} Hz, {v.sampled_delay_samples} sample delay, ZOH)",
                              arch_cols, res.counts_sampled))
    if res.counts_collision:
        out.print(_fpfn_table(f"same, ground truth = a simulated unilateral collision (runtime "
                              f"controller at {v.sampled_rate_hz:g} Hz, {v.sampled_delay_samples} "
                              f"sample delay, detector verdict)", arch_cols, res.counts_collision))
    n_set = len(v.K_p) * len(v.K_d) * len(v.f_dob_hz)
    envs = ", ".join(f"{e.stiffness_N_per_m:g} N/m" + (f" + {e.damping_Ns_per_m:g} N s/m" if e.damping_Ns_per_m else "")
                     for e in v.environments)
    out.print(f"  {n_set} settings per structure (K_p {list(v.K_p)}, K_d {list(v.K_d)}, f_dob "
              f"{list(v.f_dob_hz)} Hz; K_imp = {v.K_imp:g} N/m, B_imp = {v.B_imp:g} N s/m) x "
              f"environments [{envs}]; n = {by[arch_cols[0]]['spring'].n} cases per structure. "
              f"Ground truth: exact Routh test of the continuous coupled polynomial.", markup=False)
    out.print(_per_environment_table(res, arch_cols))
    if res.confirmations:
        agree = sum(c["agree"] for c in res.confirmations)
        out.print(f"  simulation confirms {agree}/{len(res.confirmations)} sampled cases "
                  f"(runtime controller at {v.confirm_sample_rate_hz:g} Hz, no delay, bilateral wall)",
                  markup=False)
        ss = [c for c in res.confirmations if "agree_sampled" in c]
        if ss:
            out.print(f"  and {sum(c['agree_sampled'] for c in ss)}/{len(ss)} sampled-data verdicts "
                      f"(simulated at {v.sampled_rate_hz:g} Hz, {v.sampled_delay_samples} sample delay)",
                      markup=False)
    if res.max_stiffness:
        out.print(_max_stiffness_table(res, PAPER_MAX_STIFFNESS))
    for n in res.notes:
        out.print(f"  NOTE: {n}", markup=False)
    out.print(f"  {res.seconds:.1f} s", markup=False)

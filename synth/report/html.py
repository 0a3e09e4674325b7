"""One self-contained HTML report of a spec's designs (``synth report``).

Per design: the gains, the certificates (exact continuous-time ones at both ports with the
KYP-LMI check beside them; where a rate is stated, the exact sampled-data ones of
:mod:`synth.deploy.sampled_exact` at that rate and delay, and the single-sinusoid check,
labelled as numeric), Re Z_s with the worst frequency and the margin marked, Bode plots of
Z_s and of torque tracking, the Z-region, and a collision simulation with its
passivity-observer energy.  Figures are inline SVG (matplotlib, :mod:`synth.plot`): the
file needs no network and no JavaScript.

The designs are ``synth check``'s (a spec with fixed gains:
:func:`synth.deploy.checks.check_deployment`) or those of verified gain files
(:func:`synth.deploy.gainfile.verify_gain_file`, e.g. the directory ``synth synthesize -o``
wrote).  A verdict says "passive" only where a certificate proved it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import html
import math
from typing import Callable, Optional

from ..certification.check import CheckResult
from ..deploy.gainfile import gain_files
from ..errors import SpecError
from ..spec.problem import ProblemSpec
from ..units import units_of

CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.4}
h1{font-size:1.6em}h2{font-size:1.3em;border-top:2px solid #ccc;padding-top:.8em;margin-top:2em}
h3{font-size:1.05em;margin-bottom:.3em}
table{border-collapse:collapse;margin:.5em 0 1em 0;font-size:.9em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:left;vertical-align:top}
th{background:#f3f3f3}td.num{text-align:right;font-variant-numeric:tabular-nums}
.ok{color:#146c2e;font-weight:600}.bad{color:#b00020;font-weight:600}.unk{color:#8a5a00;font-weight:600}
figure{margin:.5em 0 1.5em 0}figure svg{width:100%;height:auto}
figcaption{font-size:.85em;color:#555}.note{font-size:.85em;color:#555}
"""


@dataclass
class Report:
    """The built report: the HTML text and what it shows."""

    html: str
    spec: ProblemSpec
    results: list                      # CheckResult per design
    sims: list                         # SimResult (or None when the run was refused) per design
    ports: tuple
    failing: list = field(default_factory=list)   # (what, passive, reason) not passive, at ports

    @property
    def passive(self) -> bool:
        return not self.failing


def _e(v) -> str:
    return html.escape(str(v), quote=True)


def _num(v, fmt=".6g") -> str:
    if isinstance(v, str):
        return v
    if v is None:
        return "inf"
    if isinstance(v, float) and not math.isfinite(v):
        return "inf" if v > 0 else str(v)
    return format(v, fmt)


def _cls(verdict: str) -> str:
    return {"passive": "ok", "not passive": "bad"}.get(verdict, "unk")


def certificate_rows(r: CheckResult) -> list[tuple]:
    """(port, what, verdict, margin, worst omega, how) of every certificate of ``r``, with
    exactly what was proved and where."""
    rows = []
    for p in ("spring", "load"):
        c = getattr(r, p)
        rows.append((p, "continuous time", "passive" if c.passive else "not passive",
                     c.margin, c.worst_omega, f"exact ({c.method}): proved "
                     + ("passive" if c.passive else "not passive")))
        lm = getattr(r, f"lmi_{p}")
        if lm is not None:
            rows.append((p, "continuous time, second certificate", lm.verdict, lm.margin, "-",
                         f"{lm.method}: numeric, independent check"))
        if r.exact is not None:
            d = r.exact[p]
            where = f"sampled-data at {d['sample_rate_hz']:g} Hz, {d['delay_samples']} sample(s) delay"
            how = (f"exact lifted operator, ball arithmetic: proved {d['verdict']}"
                   if d["verdict"] != "unknown"
                   else f"exact lifted operator: NOT proved either way ({d['reason']})")
            rows.append((p, where, d["verdict"], d["margin"], d["worst_omega"], how))
        if r.sampled is not None:
            d = r.sampled[p]
            rows.append((p, f"single-sinusoid check at {d['sample_rate_hz']:g} Hz",
                         "passive" if d.get("passive") else "not passive", d["margin"],
                         d.get("worst_omega"), "numeric, no proof"))
    return rows


def _gains_table(r: CheckResult) -> str:
    g, s = r.design.gains, r.design.structure
    u = units_of(r.design.plant.kind)
    rows = [("structure", s.label), ("gain convention", s.gain_convention),
            ("K_p [-]", _num(g.K_p)), ("K_d [s]", _num(g.K_d)), ("f_dob [Hz]", _num(g.f_dob_hz)),
            ("Q damping [-]", _num(g.q_damping)), (f"K_imp [{u.stiffness}]", _num(g.K_imp)),
            (f"B_imp [{u.damping}]", _num(g.B_imp)), ("K_imp / K [-]", _num(r.k_imp_ratio, ".4g")),
            (f"rendered stiffness [{u.stiffness}]", _num(r.rendered_stiffness)),
            ("rendered / K [-]", _num(r.rendered_ratio, ".4g"))]
    body = "".join(f"<tr><th>{_e(k)}</th><td class='num'>{_e(v)}</td></tr>" for k, v in rows)
    return f"<table class='gains'>{body}</table>"


def _cert_table(r: CheckResult) -> str:
    head = ("<tr><th>port</th><th>where</th><th>verdict</th>"
            f"<th>margin [{_e(units_of(r.design.plant.kind).damping)}]</th>"
            "<th>worst &omega; [rad/s]</th><th>how</th></tr>")
    body = "".join(
        f"<tr><td>{_e(p)}</td><td>{_e(w)}</td><td class='{_cls(v)}'>{_e(v)}</td>"
        f"<td class='num'>{_e(_num(m))}</td><td class='num'>{_e(_num(o, '.4g'))}</td>"
        f"<td>{_e(h)}</td></tr>" for p, w, v, m, o, h in certificate_rows(r))
    return f"<table class='certs'>{head}{body}</table>"


def _figure(svg: str, caption: str, name: str) -> str:
    return f"<figure data-figure='{_e(name)}'>{svg}<figcaption>{_e(caption)}</figcaption></figure>"


def _sim_section(res, error: Optional[str]) -> str:
    if res is None:
        return f"<p class='bad'>simulation not run: {_e(error)}</p>"
    from ..plot.render import svg_inline
    from ..sim.plots import figure as sim_figure

    em = res.energy_min
    ok = res.verdict.kind == "stable"
    energy_ok = all(v >= -res.energy_tolerance for v in em.values())
    rows = [("scenario", res.scenario),
            ("controller", f"{res.controller} at {res.sample_rate_hz:g} Hz, delay {res.delay_samples}"),
            ("detector verdict", res.verdict.kind),
            ("peak force [N]", _num(res.metrics.get("peak_force"), ".4g")),
            ("min PO energy, load port [J]", _num(em["load"], ".4g")),
            ("min PO energy, spring port [J]", _num(em["spring"], ".4g")),
            ("energy tolerance [J]", _num(res.energy_tolerance, ".3g")),
            ("energy test applies", "yes" if res.energy_test_valid else
             "no (a reference or disturbance step supplies energy)")]
    body = "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>" for k, v in rows)
    summary = ("stable, passivity observer above -tolerance at both ports" if ok and energy_ok
               else "stable" if ok else f"NOT stable ({res.verdict.kind})")
    if ok and not energy_ok:
        summary = "stable, but a passivity observer went below -tolerance (energy out)"
    return (f"<table class='sim'>{body}</table>"
            + _figure(svg_inline(sim_figure(res)),
                      f"{res.scenario} simulation ({summary}); bottom panel: passivity-observer "
                      "energy into the SEA at the load and spring ports (a simulation, not a proof)",
                      "simulation"))


def design_section(r: CheckResult, res, sim_error: Optional[str] = None) -> str:
    """The HTML section of one design: gains, certificates, the four figures."""
    from ..plot.design import bode_figure, re_z_figure, z_region_figure
    from ..plot.render import svg_inline

    label = r.design.structure.label
    parts = [f"<section class='design' id='{_e(label.replace('/', '-'))}'>",
             f"<h2>{_e(label)}</h2>", "<h3>Gains</h3>", _gains_table(r),
             "<h3>Certificates</h3>", _cert_table(r),
             "<p class='note'>\"passive\" is stated only where the certificate named in the "
             "row proved it; \"unknown\" means not proved either way; numeric checks are "
             "labelled as such.</p>",
             "<h3>Re Z<sub>s</sub>(j&omega;) at the spring and load ports</h3>",
             _figure(svg_inline(re_z_figure([r], ("spring", "load"))),
                     "Re Z_s (spring port) and Re Z_s + B_l (load port) of the continuous design; "
                     "red: the exact certificate's margin and worst frequency; green square: the "
                     "exact sampled-data certificate's numeric margin at its worst frequency, "
                     "dash-dot: Nyquist (pi f_s)", "re_z"),
             "<h3>Bode plots</h3>",
             _figure(svg_inline(bode_figure(r.design)),
                     "Z_s(j omega) and torque tracking tau_s/tau_ref with the load fixed", "bode"),
             "<h3>Z-region</h3>",
             _figure(svg_inline(z_region_figure(r.design)),
                     "|Z_u| at the design's K_imp and |Z_l| at K_imp = 0", "z_region"),
             "<h3>Collision simulation</h3>", _sim_section(res, sim_error), "</section>"]
    return "\n".join(parts)


def _page(ps: ProblemSpec, sources: str, results, sections, ports, failing) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        ver = version("synth")
    except PackageNotFoundError:
        ver = "unknown"
    ex = ps.export
    where = (f"deployed at {ex.sample_rate_hz:g} Hz with {ex.delay_samples} sample(s) delay"
             if ex.sampled else "continuous time (no export.sample_rate_hz)")
    verdict = (f"<p class='ok'>every verdict asked for ({_e(', '.join(ports))} port) is proved passive</p>"
               if not failing else
               f"<p class='bad'>NOT PASSIVE: {len(failing)} verdict(s) asked for "
               f"({_e(', '.join(ports))} port) not proved passive</p><ul>"
               + "".join(f"<li>{_e(w)}: {_e(why)}</li>" for w, _, why in failing) + "</ul>")
    toc = "".join(f"<li><a href='#{_e(r.design.structure.label.replace('/', '-'))}'>"
                  f"{_e(r.design.structure.label)}</a></li>" for r in results)
    p = ps.plant
    u = units_of(p.kind)
    plant = (f"{p.kind} SEA: J_m {p.J_m:g} kg m^2, B_m {p.B_m:g} N m s/rad, J_l {p.J_l:g} "
             f"{u.inertia}, B_l {p.B_l:g} {u.damping}, K {p.K:g} {u.stiffness}, N {p.N:g} "
             f"{u.ratio} (spring coordinates)")
    model = {n: v for n, v in p.nominal.model_dump().items() if v is not None}
    if model:   # the controller's own model of the plant (plant.nominal), where it is set
        plant += "; the controller's model: " + ", ".join(
            f"{n} [{v[0]:g}, {v[1]:g}]" if isinstance(v, list) else f"{n} {v:g}"
            for n, v in model.items())
    return ("<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            f"<title>synth report: {_e(ps.name)}</title><style>{CSS}</style></head><body>"
            f"<h1>synth report: {_e(ps.name)}</h1>"
            f"<p>spec sha256 <code>{_e(ps.source_hash[:16])}</code>&hellip;; designs from "
            f"{_e(sources)}; {_e(where)}; synth {_e(ver)}</p>"
            f"<p class='note'>plant: {_e(plant)}</p>{verdict}<ul>{toc}</ul>"
            + "\n".join(sections) + "</body></html>\n")


def build_report(spec: ProblemSpec, gains=None, *, ports=None, scenario: Optional[str] = None,
                 progress: Callable[[str, int, int], None] = lambda stage, done, total: None
                 ) -> Report:
    """The report of ``spec``'s fixed designs (``synth check``'s), or of the gain files
    ``gains`` (paths; directories expanded) verified against ``spec``.

    ``ports``: the verdicts that decide :attr:`Report.passive` (default: the spec's
    ``safety.port``); ``scenario``: the simulation scenario (default
    ``simulation.scenario``).  ``progress(stage, done, total)`` is called per stage.
    """
    from ..deploy.checks import check_deployment
    from ..deploy.gainfile import read_gain_file, verify_gain_file
    from ..sim.simulate import sim_spec_of, simulate

    ports = tuple(ports or (spec.safety.port,))
    sim = sim_spec_of(spec)
    if gains:
        files = gain_files(gains)
        results, rates = [], []
        for i, f in enumerate(files):
            progress("certificates", i, len(files))
            results.append(verify_gain_file(spec, f))
            gf = read_gain_file(f)
            rates.append((gf.sample_rate_hz, gf.delay_samples))
        progress("certificates", len(files), len(files))
        sources = "gain files " + ", ".join(str(f) for f in files)
    else:
        progress("certificates", 0, 1)
        results = check_deployment(spec)
        progress("certificates", 1, 1)
        ex = spec.export
        rates = [(ex.sample_rate_hz, ex.delay_samples) if ex.sampled else (None, None)] * len(results)
        sources = "the spec's fixed gains"
    sections, sims = [], []
    for i, (r, (fs, delay)) in enumerate(zip(results, rates)):
        progress("simulations and figures", i, len(results))
        res, why = None, None
        try:
            res = simulate(r.design, sim, scenario=scenario, sample_rate_hz=fs,
                           delay_samples=delay)
        except SpecError as e:
            why = str(e)
        sims.append(res)
        sections.append(design_section(r, res, why))
    progress("simulations and figures", len(results), len(results))
    failing = [v for r in results for v in r.verdicts(ports) if not v[1]]
    page = _page(spec, sources, results, sections, ports, failing)
    return Report(page, spec, results, sims, ports, failing)

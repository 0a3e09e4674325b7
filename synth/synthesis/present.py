"""Short text and HTML views of synthesis results (the ``repr`` and Jupyter
``_repr_html_`` of :class:`synth.synthesis.synthesize.StructureResult` and
:class:`~synth.synthesis.synthesize.SynthesisResult`, which delegate here).

The numbers carry the units of the actuator (:mod:`synth.units`, from the design's
``plant.kind``); a structure without a design (infeasible, failed) has no plant, so its
best margin is shown with the units of a sibling structure's design when there is one.
"""
from __future__ import annotations

import math

from ..display import fmt, html_table
from ..units import units_of


def _units(results):
    for r in results:
        if r.design is not None:
            return units_of(r.design.plant.kind)
    return None


def _margin(r, u) -> str:
    unit = f" {u.damping}" if u is not None else ""
    if r.certificate is not None:
        c = r.certificate
        return f"margin {fmt(c.margin, 4)}{unit} at w = {fmt(c.worst_omega, 4)} rad/s"
    if not math.isnan(r.best_margin):
        return f"best margin {fmt(r.best_margin, 4)}{unit}"
    return ""


def _sampled(r) -> str:
    s = r.sampled
    if s is None:
        return ""
    return (f"{fmt(s.sample_rate_hz)} Hz: {'proved' if s.passive else s.verdict}")


def structure_summary(r, u=None) -> str:
    """One line: structure, port, status, K_imp (and / K), margin, sampled verdict."""
    u = u if u is not None else _units([r])
    parts = [f"{r.structure.label}, {r.port} port: {r.status}"]
    if r.design is not None:
        g, K = r.design.gains, r.design.plant.K
        parts.append(f"K_imp {fmt(g.K_imp, 6)} {u.stiffness} ({fmt(g.K_imp / K, 4)} K)")
    for extra in (_margin(r, u), _sampled(r)):
        if extra:
            parts.append(extra)
    return "; ".join(parts)


def structure_repr(r) -> str:
    """``StructureResult(dobt/proposed, load port: certified; K_imp ... N/m (1.85 K); ...)``."""
    return f"StructureResult({structure_summary(r)})"


def _row(r, u) -> list:
    g = r.design.gains if r.design is not None else None
    K = r.design.plant.K if r.design is not None else math.nan
    c = r.certificate
    margin = c.margin if c is not None else (None if math.isnan(r.best_margin) else r.best_margin)
    return [r.structure.label, str(r.status),
            g.K_p if g else None, g.K_d if g else None,
            (g.f_dob_hz if g and r.structure.architecture != "none" else None),
            g.K_imp if g else None, g.K_imp / K if g else None,
            r.rendered_stiffness if g else None, margin,
            c.worst_omega if c is not None else None,
            _sampled(r) or None, r.seconds]


def _header(u, port: str) -> list[str]:
    st = u.stiffness if u is not None else "stiffness unit"
    dm = u.damping if u is not None else "damping unit"
    return ["structure", "status", "K_p", "K_d [s]", "f_dob [Hz]", f"K_imp [{st}]", "K_imp/K",
            f"rendered [{st}]", f"{port} margin [{dm}]", "worst w [rad/s]", "sampled-data",
            "time [s]"]


def structure_html(r) -> str:
    """A one-row HTML table of ``r``."""
    u = _units([r])
    return html_table(f"{r.structure.label}, {r.port} port", _header(u, r.port), [_row(r, u)])


def synthesis_repr(res) -> str:
    """A few lines: spec, port, objective, counts per status, the best structure."""
    u = _units(res.results)
    counts: dict[str, int] = {}
    for r in res.results:
        counts[str(r.status)] = counts.get(str(r.status), 0) + 1
    tally = ", ".join(f"{n} {s}" for s, n in counts.items())
    head = (f"SynthesisResult({res.spec_name!r}, {res.port} port, objective {res.objective}: "
            f"{len(res.results)} structures, {tally}")
    best = res.ranked()
    if not best:
        return head + "; none certified)"
    return head + f";\n  best {structure_summary(best[0], u)})"


def synthesis_html(res) -> str:
    """An HTML table, one row per structure."""
    u = _units(res.results)
    return html_table(f"{res.spec_name}: {res.port} port, objective {res.objective}",
                      _header(u, res.port), [_row(r, u) for r in res.results])

"""The bracket search of the exact sampled-data back-off (synth.synthesis.synthesize.
last_at_least) against closed-form crossings, and the parametrised sampled-data NLP
constraints against the per-frequency expressions."""
import math

import numpy as np
import pytest

from synth.synthesis.synthesize import last_at_least


@pytest.mark.parametrize("shape", ["quadratic", "kinked", "flat_then_steep"])
def test_last_at_least_finds_the_crossing(shape):
    # concave decreasing functions with a known crossing of the target 1
    if shape == "quadratic":      # 5 - x^2 - 2x = 1 at x = sqrt(5) - 1 (x = k / 1000)
        f, root = (lambda k: 5 - (k / 1e3) ** 2 - k / 500), 1e3 * (math.sqrt(5) - 1)
    elif shape == "kinked":       # min(3 - k/100, 10 - k/10) = 1 at k = 90 (second piece)
        f, root = (lambda k: min(3 - k / 100, 10 - k / 10)), 90.0
    else:                         # 2 - (k/1000)^8 = 1 at k = 1000
        f, root = (lambda k: 2 - (k / 1e3) ** 8), 1e3
    calls = []

    def g(k):
        calls.append(k)
        return f(k)

    k = last_at_least(g, 0.0, 3e3, 1.0)
    tol = 1e-6 * 3e3
    assert f(k) >= 1.0 and root - tol <= k <= root
    # bisection from [0, 3000] to 1e-6 relative needs about 22 evaluations plus the two ends
    assert len(calls) <= 3 * 24


@pytest.mark.parametrize("arch,ff", [("none", "proposed"), ("dobm", "zero"), ("dobt", "proposed")])
def test_sampled_nlp_constraints_equal_the_checker(arch, ff):
    """The NLP's sampled-data constraints (one CasADi function mapped over parameter
    columns, each column a grid frequency's numbers, padded columns inactive) equal
    (Re Z_s + shift - margin)/B_l of synth.deploy.discrete.sampled_re_z_spring, the
    checker's independent complex evaluation, at every used column."""
    import casadi as ca

    from synth.deploy.discrete import sampled_re_z_spring
    from synth.model.core import Structure
    from synth.spec.problem import load_spec
    from synth.synthesis.synthesize import _problem
    from tests.fixtures import ROOT

    spec = load_spec(ROOT / "problems" / "rfsea_1khz.yaml")
    prob = _problem(spec, Structure(arch, ff), "load", "rendered_stiffness", None)
    prob.discrete_omega = tuple(prob.discrete_omega) + (123.4, 2000.0)   # added frequencies
    nz = len(prob.scaling.names)
    z = ca.SX.sym("z", nz)
    g, dp = prob.sampled_constraints(z, prob.params([z[i] for i in range(nz)]))
    fn = ca.Function("g", [z, dp], [g])
    zl, zu = prob.scaling.z_bounds()
    z0 = zl + 0.37 * (zu - zl)
    values, lbg = prob.sampled_parameters()
    got = np.array(fn(z0, values.reshape(dp.shape, order="F"))).ravel()
    used = np.isfinite(lbg)
    assert used.sum() == len(prob.discrete_omega) and (~used).sum() > 0
    d = prob.design(prob.params(list(z0)))
    fs, delay = prob.discrete
    ref = (sampled_re_z_spring(d, np.array(prob.discrete_omega), fs, delay) + prob.shift
           - prob.margin) / prob.b_ref
    np.testing.assert_allclose(got[used], ref, rtol=1e-8, atol=1e-9)


def test_first_order_check_continues_a_sampled_data_design():
    """On the README's sampled-data spec (1 kHz, delay 1, enforced), a certified point with
    K_d at its lower bound (none/zero: the optimum has a larger K_d) is not returned as is:
    the check finds K_d, continues, backs K_imp off exactly and proves the continued design
    at the sample rate before it replaces the result."""
    from dataclasses import replace

    from synth.certification.certify import certify
    from synth.certification.interval import kimp_interval
    from synth.model.core import Design, Gains, PortModel, Structure
    from synth.spec.problem import load_spec
    from synth.synthesis.synthesize import first_order_check, synthesize_structure
    from tests.fixtures import ROOT

    spec = load_spec(ROOT / "problems" / "rfsea_icra2020.yaml")
    assert spec.export.sampled and spec.export.enforce_discrete
    st = Structure("none", "zero")
    low = kimp_interval(Design(spec.plant_model, st, Gains(1.0, 0.01, 10.0, 0.0, 0.0, 1.0)),
                        "load", spec.safety.margin)
    d = Design(spec.plant_model, st, Gains(1.0, 0.01, 10.0, 0.5 * low.hi, 0.0, 1.0))
    cert = certify(d, "load", spec.safety.margin)
    r0 = synthesize_structure(spec, st, "load", "rendered_stiffness", bound_time=None)
    bad = replace(r0, design=d, certificate=cert,
                  rendered_stiffness=PortModel.from_design(d).rendered_stiffness, first_order="")
    assert cert.passive and bad.rendered_stiffness < r0.rendered_stiffness
    out = first_order_check(spec, bad)
    assert "continued" in out.first_order and "proved at the sample rate" in out.first_order
    assert out.rendered_stiffness > bad.rendered_stiffness * (1 + 1e-3)
    assert out.sampled.passive and out.sampled.sample_rate_hz == spec.export.sample_rate_hz
    assert out.sampled.delay_samples == spec.export.delay_samples
    assert certify(out.design, "load", spec.safety.margin).passive

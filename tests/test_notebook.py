"""The Python API in a notebook: the controller as a control.StateSpace / TransferFunction
with dt and named signals, and short reprs and HTML tables of the synthesis results."""
from __future__ import annotations

import math
from html.parser import HTMLParser

import numpy as np
import pytest

from synth.deploy.controllers import (INPUTS, controller_from_design, controller_state_space,
                                      controller_transfer_function)
from synth.deploy.discrete import CHANNELS, discrete_controller_response, discretize
from tests.fixtures import RFSEA_OFF, make_design

STRUCTS = [("none", "zero"), ("none", "proposed"), ("dobm", "zero"), ("dobm", "proposed"),
           ("dobt", "zero"), ("dobt", "original"), ("dobt", "proposed")]
GAINS = {"K_p": 1.0, "K_d": 0.05, "f_dob_hz": 50.0, "K_imp": 141350.0, "B_imp": 10.0}


def _controller(arch, ff, fs=1000.0):
    return controller_from_design(make_design(arch, ff, plant=RFSEA_OFF, **GAINS), fs)


@pytest.mark.parametrize("arch,ff", STRUCTS)
def test_state_space_response_equals_stepping_the_runtime_controller(arch, ff):
    """Second method: Controller.step on a random input sequence (300 samples, each input
    on its own scale) against control.forced_response of the StateSpace, to 1e-12 of the
    output's peak."""
    import control

    ctrl = _controller(arch, ff)
    sys = controller_state_space(ctrl)
    assert isinstance(sys, control.StateSpace) and sys.dt == pytest.approx(1e-3, rel=0, abs=0)
    assert sys.input_labels == list(INPUTS) == ["tau_s", "omega_m", "theta_l", "omega_l"]
    assert sys.output_labels == ["u"]
    assert sys.nstates == (8 if arch != "none" else 4)
    rng = np.random.default_rng(15)
    n = 300
    scale = np.array([50.0, 30.0, 1e-3, 0.1])        # N, rad/s, m, m/s
    y = rng.standard_normal((4, n)) * scale[:, None]
    ctrl.reset()
    stepped = np.array([ctrl.step(*y[:, k]) for k in range(n)])
    resp = control.forced_response(sys, T=np.arange(n) * sys.dt, U=y)
    got = np.asarray(resp.outputs).reshape(-1)
    peak = np.max(np.abs(stepped))
    assert peak > 0
    assert np.max(np.abs(got - stepped)) <= 1e-12 * peak


@pytest.mark.parametrize("arch,ff", [("none", "proposed"), ("dobm", "proposed"), ("dobt", "original")])
def test_transfer_function_is_the_discretised_blocks(arch, ff):
    """The TransferFunction (named, with dt) against the Tustin blocks composed
    independently (synth.deploy.discrete.discrete_controller_response), 0.1 Hz to 0.45 f_s."""
    d = make_design(arch, ff, plant=RFSEA_OFF, **GAINS)
    ctrl = controller_from_design(d, 1000.0)
    tf = controller_transfer_function(ctrl)
    assert tf.dt == 1e-3 and tf.input_labels == list(INPUTS) and tf.output_labels == ["u"]
    w = 2 * math.pi * np.logspace(-1, math.log10(450.0), 40)
    ref = discrete_controller_response(discretize(d, 1000.0), w)
    H = tf(np.exp(1j * w * tf.dt))                   # shape (1, 4, len(w))
    for j, ch in enumerate(CHANNELS):
        np.testing.assert_allclose(H[0, j], ref[ch], rtol=1e-7, atol=1e-9, err_msg=ch)


def test_state_space_leaves_the_controller_state_alone():
    ctrl = _controller("dobt", "proposed")
    for k in range(5):
        ctrl.step(1.0 + k, 0.5, 1e-3, 0.01)
    before = list(ctrl.state)
    controller_state_space(ctrl)
    assert list(ctrl.state) == before


def test_port_transfer_functions_have_named_signals():
    from synth.model.core import PortModel

    pm = PortModel.from_design(make_design("dobt", "proposed", **GAINS))
    z, y = pm.transfer_function("spring"), pm.transfer_function("load")
    assert (z.input_labels, z.output_labels) == (["omega_l"], ["tau_s"])
    assert (y.input_labels, y.output_labels) == (["tau_e"], ["omega_l"])
    w = np.array([3.0, 300.0])
    np.testing.assert_allclose(z(1j * w), pm.z_spring(w), rtol=1e-9)


# --- reprs -------------------------------------------------------------------------------
class _Tables(HTMLParser):
    def __init__(self):
        super().__init__()
        self.stack, self.tables, self.rows, self.cells = [], 0, 0, []

    def handle_starttag(self, tag, attrs):
        self.stack.append(tag)
        self.tables += tag == "table"
        self.rows += tag == "tr"

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, (self.stack, tag)
        self.stack.pop()

    def handle_data(self, data):
        if self.stack and self.stack[-1] in ("td", "th"):
            self.cells.append(data)


def _parse(html: str) -> _Tables:
    p = _Tables()
    p.feed(html)
    p.close()
    assert p.stack == [] and p.tables == 1
    return p


@pytest.fixture(scope="module")
def two_structures():
    from synth.spec.problem import load_spec
    from synth.synthesis.synthesize import synthesize
    from tests.fixtures import PAPER_SPEC

    ps = load_spec(PAPER_SPEC)
    ps = ps.model_copy(update={
        "controller": ps.controller.model_copy(update={"architecture": ("none", "dobt"),
                                                      "feedforward": ("original",)}),
        "solver": ps.solver.model_copy(update={"starts": 2})})
    return synthesize(ps)


def test_synthesis_result_repr_is_short_and_holds_the_key_numbers(two_structures):
    res = two_structures
    text = repr(res)
    assert len(text) <= 300 and len(text.splitlines()) <= 3, text
    assert text.startswith("SynthesisResult('") and "load port" in text
    best = res.ranked()[0]
    g = best.design.gains
    assert best.structure.label in text and f"{g.K_imp:.6g} N/m" in text
    assert f"{best.certificate.margin:.4g} N s/m" in text
    for r in res.results:
        t = repr(r)
        assert len(t) <= 250 and "\n" not in t and r.structure.label in t and str(r.status) in t
        if r.design is not None:
            assert f"{r.design.gains.K_imp:.6g} N/m" in t and f"{r.certificate.margin:.4g} N s/m" in t


def test_synthesis_result_html_is_a_table(two_structures):
    res = two_structures
    p = _parse(res._repr_html_())
    assert p.rows == 1 + len(res.results)
    assert "K_imp [N/m]" in p.cells and "load margin [N s/m]" in p.cells
    best = res.ranked()[0]
    assert f"{best.design.gains.K_imp:.6g}" in p.cells
    q = _parse(res.results[0]._repr_html_())
    assert q.rows == 2


def test_check_result_and_certificate_html_are_tables():
    from synth.certification.certify import certify
    from synth.certification.check import check_design

    d = make_design("dobt", "proposed", **GAINS)
    for obj in (certify(d, "load"), check_design(d, lmi=False)):
        assert len(repr(obj)) < 200
        _parse(obj._repr_html_())


def test_sampled_lmi_and_simulation_reprs_are_short_and_name_units():
    """The other result objects a notebook shows: one line each, the verdict, the rate and
    the margin in the plant kind's units (rotary here)."""
    from dataclasses import replace

    from synth.certification.lmi import lmi_certify
    from synth.deploy.sampled_exact import sampled_certificate
    from synth.sim.simulate import simulate

    d = make_design("none", "zero", **GAINS)
    rot = replace(d, plant=replace(d.plant, kind="rotary"))
    assert len(repr(sampled_certificate(rot, 1000.0, 1, "load", prove=False))) < 250
    rot = replace(rot, gains=replace(rot.gains, B_imp=0.0))     # a finite sampled margin
    sc = sampled_certificate(rot, 1000.0, 1, "load", prove=False)
    text = repr(sc)
    assert len(text) < 250 and text.startswith("SampledCertificate(load port at 1000 Hz, 1 ")
    assert "N m s/rad" in text and sc.verdict in text and "kind" not in sc.to_dict()
    lc = lmi_certify(rot, "load")
    text = repr(lc)
    assert len(text) < 250 and str(lc.verdict) in text and "N m s/rad" in text
    r = simulate(d, {"duration_s": 0.05, "substeps": 4}, scenario="hammer", controller=False,
                 sample_rate_hz=1000.0)
    text = repr(r)
    assert len(text) < 250 and text.startswith("SimResult(hammer, none/zero") and " J" in text
    assert r.verdict.kind in text

"""Statuses as enums, each solver's status translated in one place (synth.status)."""
import json

import yaml

from synth.status import (CVXPY_STATUS, IPOPT_STATUS, SolverStatus, SynthesisStatus, Verdict,
                          from_cvxpy, from_ipopt)


def test_enums_are_their_text_in_files_and_json():
    assert Verdict.NOT_PASSIVE == "not passive" and f"{Verdict.PASSIVE}" == "passive"
    doc = {"v": Verdict.UNKNOWN, "s": SynthesisStatus.CERTIFIED}
    assert json.loads(json.dumps(doc)) == {"v": "unknown", "s": "certified"}
    assert yaml.safe_load(yaml.safe_dump({k: str(v) for k, v in doc.items()})) == \
        {"v": "unknown", "s": "certified"}


def test_ipopt_translation():
    assert from_ipopt("Solve_Succeeded") is SolverStatus.OPTIMAL
    assert from_ipopt("Maximum_WallTime_Exceeded") is SolverStatus.TIME_LIMIT
    assert from_ipopt("Maximum_Iterations_Exceeded") is SolverStatus.ITERATION_LIMIT
    assert from_ipopt("Infeasible_Problem_Detected") is SolverStatus.INFEASIBLE
    # anything IPOPT may return that is not listed is an error, never a success
    for s in ("Restoration_Failed", "Invalid_Number_Detected", "Internal_Error", "", "bogus"):
        assert from_ipopt(s) is SolverStatus.ERROR
    assert set(IPOPT_STATUS.values()) <= set(SolverStatus)


def test_cvxpy_translation_matches_cvxpy_constants():
    import cvxpy as cp

    assert from_cvxpy(cp.OPTIMAL) is SolverStatus.OPTIMAL
    assert from_cvxpy(cp.OPTIMAL_INACCURATE) is SolverStatus.INACCURATE
    assert from_cvxpy(cp.INFEASIBLE) is SolverStatus.INFEASIBLE
    assert from_cvxpy(cp.USER_LIMIT) is SolverStatus.ITERATION_LIMIT
    for s in (cp.UNBOUNDED, cp.SOLVER_ERROR, None):
        assert from_cvxpy(s) is SolverStatus.ERROR
    assert set(CVXPY_STATUS) <= {cp.OPTIMAL, cp.OPTIMAL_INACCURATE, cp.INFEASIBLE,
                                 cp.INFEASIBLE_INACCURATE, cp.USER_LIMIT}


def test_lmi_certificate_reports_its_translated_status():
    from synth.certification.lmi import lmi_certify_ports
    from tests.fixtures import make_design

    certs = lmi_certify_ports(make_design("dobt", "proposed"), ("load",))
    c = certs["load"]
    assert isinstance(c.verdict, Verdict) and c.solver in set(SolverStatus)
    d = c.to_dict()
    assert d["verdict"] in {"passive", "not passive", "unknown"} and d["solver"] == str(c.solver)
    if c.passive:   # a passive verdict needs a solve that finished
        assert c.solver in (SolverStatus.OPTIMAL, SolverStatus.INACCURATE)


def test_results_have_short_reprs_and_html_tables():
    from synth.certification.certify import certify
    from synth.certification.check import check_design
    from tests.fixtures import make_design

    d = make_design("dobt", "proposed")
    c = certify(d, "load")
    text = repr(c)
    assert len(text) < 200 and text.startswith("Certificate(load port: ")
    assert ("NOT passive" in text) == (not c.passive)
    assert "<table>" in c._repr_html_() and "continuous time" in c._repr_html_()
    r = check_design(d, lmi=False)
    assert len(repr(r)) < 200 and "dobt/proposed" in repr(r)
    h = r._repr_html_()
    assert h.count("<tr>") == 3   # header + the two continuous verdicts (no rate)
    assert ("every verdict passive" in repr(r)) == (r.spring.passive and r.load.passive)


def test_synthesis_status_and_ipopt_status_are_kept():
    from synth.spec.problem import load_spec
    from synth.synthesis.synthesize import synthesize
    from tests.fixtures import PAPER_SPEC

    ps = load_spec(PAPER_SPEC)
    ps = ps.model_copy(update={
        "controller": ps.controller.model_copy(update={"architecture": ("none",),
                                                      "feedforward": ("zero",)}),
        "solver": ps.solver.model_copy(update={"starts": 2})})
    (r,) = synthesize(ps).results
    assert isinstance(r.status, SynthesisStatus)
    d = r.to_dict()
    assert d["status"] == str(r.status) and d["solver_status"] == r.solver_status
    assert r.solver is from_ipopt(r.solver_status)
    if r.status is SynthesisStatus.CERTIFIED:   # a certified design came from a solve IPOPT finished
        assert r.solver in (SolverStatus.OPTIMAL, SolverStatus.INACCURATE)

"""The statuses synth reports, as enums, and the one translation of each solver's status.

String enums (:class:`enum.StrEnum`): a member equals its text (``Verdict.PASSIVE ==
"passive"``), prints as it, and serialises to JSON and YAML as plain text, so files and
``--json`` documents keep their strings.  The solvers' own status texts are kept beside
the translation (``solver_status``), as cvxpy keeps a solver's raw status.
"""
from __future__ import annotations

from enum import StrEnum


class Verdict(StrEnum):
    """A certificate's verdict: ``passive`` only on proof."""

    PASSIVE = "passive"
    NOT_PASSIVE = "not passive"
    UNKNOWN = "unknown"


class SynthesisStatus(StrEnum):
    """The outcome of synthesising one structure."""

    CERTIFIED = "certified"     # a design proved passive where it runs
    INFEASIBLE = "infeasible"   # no passive design found (proved infeasible when a proof is attached)
    FAILED = "failed"           # the solver or the certificate failed


class SolverStatus(StrEnum):
    """A numerical solver's outcome, the same words for IPOPT and for cvxpy/Clarabel."""

    OPTIMAL = "optimal"
    INACCURATE = "optimal_inaccurate"
    INFEASIBLE = "infeasible"
    ITERATION_LIMIT = "iteration_limit"
    TIME_LIMIT = "time_limit"
    INTERRUPTED = "interrupted"
    ERROR = "error"


#: IPOPT's ``return_status`` (CasADi ``stats()["return_status"]``) -> SolverStatus
IPOPT_STATUS = {
    "Solve_Succeeded": SolverStatus.OPTIMAL,
    "Solved_To_Acceptable_Level": SolverStatus.INACCURATE,
    "Feasible_Point_Found": SolverStatus.INACCURATE,
    "Search_Direction_Becomes_Too_Small": SolverStatus.INACCURATE,
    "Infeasible_Problem_Detected": SolverStatus.INFEASIBLE,
    "Maximum_Iterations_Exceeded": SolverStatus.ITERATION_LIMIT,
    "Maximum_CpuTime_Exceeded": SolverStatus.TIME_LIMIT,
    "Maximum_WallTime_Exceeded": SolverStatus.TIME_LIMIT,
    "User_Requested_Stop": SolverStatus.INTERRUPTED,
}

#: cvxpy's ``Problem.status`` (Clarabel and every other conic solver) -> SolverStatus
CVXPY_STATUS = {
    "optimal": SolverStatus.OPTIMAL,
    "optimal_inaccurate": SolverStatus.INACCURATE,
    "infeasible": SolverStatus.INFEASIBLE,
    "infeasible_inaccurate": SolverStatus.INFEASIBLE,
    "user_limit": SolverStatus.ITERATION_LIMIT,
}


def from_ipopt(return_status: str) -> SolverStatus:
    """The translation of an IPOPT return status; anything else (Restoration_Failed,
    Invalid_Number_Detected, Internal_Error, ...) is :attr:`SolverStatus.ERROR`."""
    return IPOPT_STATUS.get(return_status, SolverStatus.ERROR)


def from_cvxpy(status: str) -> SolverStatus:
    """The translation of a cvxpy problem status; anything else (unbounded, solver_error,
    None) is :attr:`SolverStatus.ERROR`."""
    return CVXPY_STATUS.get(str(status), SolverStatus.ERROR)

"""The design's result types: how a solver run ended, each start, and the tuned result.

Low in the design stage, so the solver that makes them, the pipeline that gathers
them and the writers of the results directory (:mod:`tuner.design.gains_files`) share
them without importing the solver. Solver statuses map onto one small enum
(:class:`Outcome`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from tuner.spec.trust import ThinnestMargin
from tuner.spec.verdicts import Evaluation

__all__ = ["Outcome", "Status", "StartRecord", "TuneResult", "ipopt_outcome"]


class Outcome(StrEnum):
    """How the solver's run ended, whatever the figures say of its answer."""

    CONVERGED = "converged"
    ITERATION_LIMIT = "iteration_limit"
    INFEASIBLE = "infeasible"
    TIME_LIMIT = "time_limit"
    FAILED = "failed"


_IPOPT_OUTCOMES = {
    "Solve_Succeeded": Outcome.CONVERGED,
    "Solved_To_Acceptable_Level": Outcome.CONVERGED,
    "Feasible_Point_Found": Outcome.CONVERGED,
    "Maximum_Iterations_Exceeded": Outcome.ITERATION_LIMIT,
    "Maximum_CpuTime_Exceeded": Outcome.ITERATION_LIMIT,
    "Maximum_WallTime_Exceeded": Outcome.TIME_LIMIT,
    "Infeasible_Problem_Detected": Outcome.INFEASIBLE,
    "Restoration_Failed": Outcome.INFEASIBLE,
    "Search_Direction_Becomes_Too_Small": Outcome.INFEASIBLE,
}


def ipopt_outcome(return_status: str) -> Outcome:
    """IPOPT's ``return_status`` mapped onto :class:`Outcome` (anything else: failed)."""
    return _IPOPT_OUTCOMES.get(return_status, Outcome.FAILED)


@dataclass(frozen=True)
class Status:
    """The run's verdict: the solver's outcome, and whether the figures code verified
    that the answer meets every spec (``met``)."""

    outcome: Outcome
    verified: bool

    @property
    def met(self) -> bool:
        return self.verified

    @property
    def value(self) -> str:
        return f"{self.outcome.value}, {'verified' if self.verified else 'not verified'}"


@dataclass(frozen=True)
class StartRecord:
    """One start: where it began, what it reached, and the IPOPT effort."""

    name: str
    breakpoints: tuple[dict[str, float], ...]
    objective: float
    violation: float
    passed: bool
    iterations: int
    ipopt_status: str

    @property
    def gains(self) -> dict[str, float]:
        """The gains of the last breakpoint (the only one of a single gain set)."""
        return self.breakpoints[-1]


@dataclass(frozen=True)
class TuneResult:
    """The tuned gains with their verified figures and the run's provenance.

    ``gains`` is the gain set of a single-set design, or the schedule's gains at its
    highest breakpoint; ``schedule`` holds the breakpoint rows when there is one.
    ``evaluation`` is the figures at the grid's points with the gains the controller
    runs there (nominal plant).
    """

    gains: dict[str, float]
    evaluation: Evaluation
    status: Status
    objective: float
    violation: float
    iterations: int
    solve_time_s: float
    starts: tuple[StartRecord, ...]
    highest_speeds_kmh: dict[float, tuple[float, dict[str, float]] | None] = field(default_factory=dict)
    # tuner.design.schedule.Schedule and tuner.design.robust.BoxRecord, or None: both modules
    # import this one, so their types are not named here (Any, to the type checker)
    schedule: Any = None
    robustness: Any = None
    warnings: tuple[str, ...] = ()
    stopped: str | None = None  # the stage the time limit (solver.time_limit_s) stopped, if it did
    # why a design whose limits all hold is not met, or why none can be (tuner.spec.trust.trust_reasons,
    # tuner.design.feasibility); physical: the pre-check stopped the tune before optimising
    concerns: tuple[str, ...] = ()
    physical: bool = False
    # tuner.design.feasibility.Infeasibility: which proof (the bound) or local answer (every start)
    # stopped the tune early, with its numbers; None when the tune ran its stages
    infeasibility: Any = None
    smallest_margin: ThinnestMargin | None = None  # against the spec's own limits
    gate: Any = None  # tuner.design.gate_models.GateVerification: the gate's models, verified

"""Solving: several starts, two phases, offset refinement, verification by the figures.

Each start runs phase 1 (least violation) and, once the specs hold, phase 2 (the
objective), re-measuring the smooth maxima's offsets with the figures code after each
IPOPT run until they settle. A start's answer counts only as the figures code
evaluates it; the best verified answer is returned. When no start meets the specs
the least-violating gains are returned with the highest speed per curve at which
the specs can still be met.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from tuner.figures import Evaluation, evaluate, spec_margins
from tuner.initial import convex_initial_design
from tuner.problem import TuningProblem
from tuner.spec import Curve, Objective, Spec

__all__ = ["Status", "StartRecord", "TuneResult", "tune", "objective_value"]

_ROUNDS = 6
_SETTLED = 1e-4


class Status(StrEnum):
    """How a tuning run ended."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"


@dataclass(frozen=True)
class StartRecord:
    """One start: where it began, what it reached, and the IPOPT effort."""

    name: str
    gains: dict[str, float]
    objective: float
    violation: float
    passed: bool
    iterations: int
    ipopt_status: str


@dataclass(frozen=True)
class TuneResult:
    """The tuned gains with their verified figures and the run's provenance."""

    gains: dict[str, float]
    evaluation: Evaluation
    status: Status
    objective: float
    violation: float
    iterations: int
    solve_time_s: float
    starts: tuple[StartRecord, ...]
    highest_speeds_kmh: dict[float, tuple[float, dict[str, float]] | None] = field(default_factory=dict)


def objective_value(spec: Spec, evaluation: Evaluation, objective: Objective | None = None) -> float:
    """The objective as the figures code measures it: a worst case over the grid."""
    objective = spec.objective if objective is None else objective
    key = {
        Objective.LATERAL_PEAK: "lateral_peak_mm",
        Objective.MAX_SENSITIVITY: "max_sensitivity",
        Objective.NOISE_GAIN: "noise_gain",
    }[objective]
    return max(getattr(point, key) for point in evaluation.points)


def _starts(spec: Spec) -> list[tuple[str, dict[str, float]]]:
    starts = [("convex", convex_initial_design(spec))]
    if spec.controller.gains is not None:
        starts.append(("spec", dict(spec.controller.gains)))
    bounds = spec.gain_bounds()
    rng = np.random.default_rng(spec.solver.seed)
    anchor = starts[0][1]
    while len(starts) < spec.solver.starts:
        gains = {}
        for key, value in anchor.items():
            low, high = bounds[key]
            gains[key] = float(np.clip(value * math.exp(rng.normal(0.0, 1.0)), low, high))
        starts.append((f"random-{len(starts) - 1}", gains))
    return starts[: max(spec.solver.starts, 1)]


def _run_start(
    spec: Spec, problem: TuningProblem, name: str, gains: dict[str, float]
) -> tuple[StartRecord, Evaluation]:
    count = len(problem.gain_keys)
    evaluation = evaluate(spec, gains, problem.speeds_kmh)
    variables = problem.start_vector(gains, evaluation, 0.0)
    offsets = problem.offsets(variables[:count], evaluation)
    iterations, status, phase = 0, "not run", 1
    best: tuple[float, dict[str, float], Evaluation] | None = None
    for _ in range(2 * _ROUNDS):
        solution = problem.solve(phase, variables, offsets)
        iterations += solution.iterations
        status = solution.status
        candidate = evaluate(spec, solution.gains, problem.speeds_kmh)
        new_offsets = problem.offsets(solution.variables[:count], candidate)
        settled = np.max(np.abs(new_offsets - offsets) / problem.limits) < _SETTLED
        variables, offsets = solution.variables, new_offsets
        margin = _restricted_margin(spec, problem, candidate)
        value = objective_value(spec, candidate, problem.objective)
        if margin >= 0 and (best is None or value < best[0]):
            best = (value, solution.gains, candidate)
        if phase == 1 and margin >= 0:
            phase = 2
            continue
        if settled:
            break
    if best is None:
        record = StartRecord(name, solution.gains, value, -margin, False, iterations, status)
        return record, candidate
    value, tuned, verified = best
    margin = _restricted_margin(spec, problem, verified)
    return StartRecord(name, tuned, value, -margin, True, iterations, status), verified


def _restricted_margin(spec: Spec, problem: TuningProblem, evaluation: Evaluation) -> float:
    radii = {curve.radius_m for curve in problem.curves}
    points = [p for p in evaluation.points if p.radius_m in radii]
    margins = [min(spec_margins(spec, p).values()) for p in points]
    if problem.objective is not Objective.LATERAL_PEAK and spec.specs.lateral_target_mm is not None:
        target = spec.specs.lateral_target_mm
        margins += [(target - p.lateral_peak_mm) / target for p in points]
    return min(margins)


def _feasible_at(spec: Spec, speed_kmh: float, curve: Curve, start: dict[str, float]) -> dict[str, float] | None:
    """Gains meeting every spec at one speed and curve (verified), or None if not found."""
    problem = TuningProblem(spec, [speed_kmh], [curve])
    record, _ = _run_start(spec, problem, "speed-search", start)
    return record.gains if record.passed else None


def _highest_speeds(
    spec: Spec, start: dict[str, float], progress: Callable[[str], None]
) -> dict[float, tuple[float, dict[str, float]] | None]:
    """Per curve, the highest speed (km/h, to 0.25) at which gains were found that meet
    every spec there, with those gains as the proof; None when none was found."""
    top = max(spec.operating.speeds_kmh)
    highest: dict[float, tuple[float, dict[str, float]] | None] = {}
    for curve in spec.track.curves:
        progress(f"searching the highest feasible speed on R = {curve.radius_m:g} m")
        found = _feasible_at(spec, top, curve, start)
        if found is not None:
            highest[curve.radius_m] = (top, found)
            continue
        low = min(spec.operating.speeds_kmh) / 4
        found = _feasible_at(spec, low, curve, start)
        if found is None:
            highest[curve.radius_m] = None
            continue
        high, proof = top, found
        while high - low > 0.25:
            middle = (low + high) / 2
            found = _feasible_at(spec, middle, curve, proof)
            if found is not None:
                low, proof = middle, found
            else:
                high = middle
        highest[curve.radius_m] = (low, proof)
    return highest


def tune(spec: Spec, progress: Callable[[str], None] | None = None) -> TuneResult:
    """Tune the spec's controller over its grid; the answer is verified by the figures."""
    progress = progress or (lambda message: None)
    clock = time.perf_counter()
    progress("building the NLP")
    problem = TuningProblem(spec)
    progress("convex initial design")
    records, evaluations = [], []
    for name, gains in _starts(spec):
        progress(f"start {name}: IPOPT")
        record, evaluation = _run_start(spec, problem, name, gains)
        records.append(record)
        evaluations.append(evaluation)
    passed = [i for i, r in enumerate(records) if r.passed]
    if passed:
        best = min(passed, key=lambda i: records[i].objective)
        status = Status.OPTIMAL
    else:
        best = min(range(len(records)), key=lambda i: records[i].violation)
        status = Status.INFEASIBLE
    chosen = records[best]
    highest = {} if passed else _highest_speeds(spec, chosen.gains, progress)
    return TuneResult(
        gains=chosen.gains,
        evaluation=evaluations[best],
        status=status,
        objective=chosen.objective,
        violation=chosen.violation,
        iterations=sum(r.iterations for r in records),
        solve_time_s=time.perf_counter() - clock,
        starts=tuple(records),
        highest_speeds_kmh=highest,
    )

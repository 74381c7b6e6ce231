"""Solving: several starts, restarts off the bounds, verification by the figures.

Everything here works on a scenario set (:mod:`tuner.model.scenarios`): one gain set over
the grid, or a schedule's breakpoints with the speeds between them, under one or
several plant models. A start is a set of breakpoint gains (one set is repeated).

Each start is a short sequence of IPOPT runs of
:class:`tuner.design.problem.TuningProblem` (the objective with an exact penalty on the
least violation, so it needs no second phase) inside a trust region of the log-gains.
The rows are samples taken where the figures peak at the run's start, a model of the
figures that holds near it, so each run moves every gain by at most the region's
radius. The figures code then judges the answer whole: a better one is taken (the
region grows when the answer stood on its edge), a worse one is refused (the region
shrinks), and the peaks either missed are rows from then on. A start's answer counts
only as the figures code evaluates it. A verified answer better than those of the
starts before it, with gains on their bounds, gets one restart per such gain, moved
a decade inside (:mod:`tuner.design.starts` runs the starts on the executor).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tuner.design.initial import convex_initial_design
from tuner.design.problem import ProblemData, TuningProblem, Windows, harsh_margin, measure
from tuner.design.result import StartRecord
from tuner.model.evaluate import design_plant, evaluate_set, gain_vector, spectral_radius
from tuner.model.loop import loop_model
from tuner.model.scenarios import ScenarioSet, gated_specs
from tuner.spec.schema import Objective, Spec
from tuner.spec.verdicts import Evaluation, spec_margins

__all__ = [
    "objective_value",
    "spec_starts",
    "Breakpoints",
    "StartProblems",
    "run_start",
]

_ROUNDS = 8  # IPOPT runs of one start at most: the first, then each from the last answer
# with its rows re-measured, while the figures code finds a missed peak or the answer
# stands on its trust region's edge
_TRUST_RADIUS = math.log(4.0)  # the first run moves every gain by at most this factor (log)
_LARGEST_RADIUS = math.log(100.0)
_SMALLEST_RADIUS = math.log(1.01)  # a refused run with a smaller region ends the start
_SAME_VALUE = 1e-4  # relative excess of the verified objective over the NLP's that counts as none
_SPREAD_DECADES = 1.5  # random starts: log-uniform this many decades either side of the convex design


def objective_value(
    spec: Spec,
    evaluations: Sequence[Evaluation] | Evaluation,
    objective: Objective | None = None,
    scenarios: ScenarioSet | None = None,
) -> float:
    """The objective as the figures code measures it: a worst case over the nominal
    points (every evaluation given when ``scenarios`` is None)."""
    objective = spec.objective if objective is None else objective
    key = {
        Objective.LATERAL_PEAK: "lateral_peak_mm",
        Objective.MAX_SENSITIVITY: "max_sensitivity",
        Objective.NOISE_GAIN: "noise_gain",
    }[objective]
    if isinstance(evaluations, Evaluation):
        evaluations = [evaluations]
    chosen = [
        evaluation
        for index, evaluation in enumerate(evaluations)
        if scenarios is None or scenarios.points[index].model.nominal
    ]
    return max(getattr(point, key) for evaluation in chosen for point in evaluation.points)


Breakpoints = tuple[dict[str, float], ...]


def spec_starts(spec: Spec) -> list[tuple[str, Breakpoints | None]]:
    """The starts: the convex design (``None``: computed where the start runs, so it
    overlaps the other starts), the spec's gains, then random draws around the convex
    design up to ``solver.starts``; each a single gain set."""
    starts: list[tuple[str, Breakpoints | None]] = [("convex", None)]
    if spec.controller.gains is not None:
        starts.append(("spec", (dict(spec.controller.gains),)))
    if len(starts) >= spec.solver.starts:
        return starts[: spec.solver.starts]
    bounds = spec.gain_bounds()
    rng = np.random.default_rng(spec.solver.seed)
    anchor = convex_initial_design(spec)
    model = loop_model(spec.controller)
    plants = [design_plant(spec, speed) for speed in spec.operating.speeds_kmh]
    draws = 0
    while len(starts) < spec.solver.starts and draws < 100 * spec.solver.starts:
        draws += 1
        gains = {}
        for key, value in anchor.items():
            low, high = bounds[key]
            gains[key] = float(np.clip(value * 10.0 ** rng.uniform(-_SPREAD_DECADES, _SPREAD_DECADES), low, high))
        vector = gain_vector(model, gains)
        if all(spectral_radius(model, vector, plant) < 1 for plant in plants):  # an unstable start is wasted
            starts.append((f"random-{len(starts) - 1}", (gains,)))
    return starts


def _holds(spec: Spec, name: str, model) -> bool:
    gated = gated_specs(spec, model)
    return gated is None or name in gated


class StartProblems:
    """What the starts of one scenario set share (:class:`tuner.design.problem.ProblemData`):
    the runs' inputs, the frequency grid, the limits. The NLP itself is built per
    start and round from its windows, in well under a second, and not kept."""

    def __init__(self, spec: Spec, scenarios: ScenarioSet):
        self.spec, self.scenarios = spec, scenarios
        self.data = ProblemData(spec, scenarios)


def run_start(
    spec: Spec,
    problems: StartProblems,
    name: str,
    breakpoints: Breakpoints | None,
    deadline: float | None = None,
) -> tuple[StartRecord, list[Evaluation]]:
    """One start (``breakpoints``, or the convex design when None), improved by a trust
    region in the log-gains: each IPOPT run moves every gain by at most the radius from
    the current answer, with the rows measured there and at every answer tried before.
    The figures code judges each run's answer: a better one (feasible first, then the
    objective) is taken, and the radius doubles when the answer stood on its edge; a
    worse one is refused and the radius shrinks (its missed peaks are rows from then on).
    At most :data:`_ROUNDS` runs, none past ``deadline`` (``time.time()``; None: no limit)."""
    import time

    scenarios, data = problems.scenarios, problems.data
    breakpoints = (convex_initial_design(spec),) if breakpoints is None else tuple(breakpoints)
    if len(breakpoints) == 1:
        breakpoints = breakpoints * len(scenarios.breakpoints_kmh)
    evaluations = evaluate_set(spec, scenarios, breakpoints)
    current = _Judged(spec, scenarios, data, breakpoints, evaluations)
    measured = measure(data, breakpoints)
    windows: Windows = measured.windows
    radius = _TRUST_RADIUS
    variables = None
    iterations, status = 0, "not run"
    for _ in range(_ROUNDS):
        remaining = math.inf if deadline is None else deadline - time.time()
        if remaining <= 0:
            status = "Maximum_WallTime_Exceeded"
            break
        problem = TuningProblem(data, windows, anchor=breakpoints)
        start = problem.start_vector(current.breakpoints, measured)
        if variables is not None and variables.size == start.size:
            start[: problem.variable_count + problem.bandwidth_count] = variables[
                : problem.variable_count + problem.bandwidth_count
            ]
            start = problem.start_vector(problem.breakpoint_gains(start), measured)
        solution = problem.solve(start, remaining, radius)
        iterations += solution.iterations
        status = solution.status
        candidate = _Judged(
            spec, scenarios, data, solution.breakpoints, evaluate_set(spec, scenarios, solution.breakpoints)
        )
        if status == "Maximum_WallTime_Exceeded":
            current = min(current, candidate, key=_Judged.rank)
            break
        held = candidate.margin >= 0 and candidate.value <= data.objective_units(solution.objective) * (1 + _SAME_VALUE)
        better = candidate.rank() < current.rank()
        if better:
            current, variables = candidate, solution.variables
            if held and not solution.at_trust_edge:
                break  # verified inside the region: the rows held the peaks
            if solution.at_trust_edge:
                radius = min(2 * radius, _LARGEST_RADIUS)
        else:
            if held or (candidate.margin >= 0 and current.margin >= 0 and not solution.at_trust_edge):
                break  # no better answer within the region the rows describe
            radius /= 4
            variables = None
            if radius < _SMALLEST_RADIUS:
                break
        # measured only for a next run: a peak the answer missed is a row from now on
        tried = measure(data, solution.breakpoints)
        windows = windows.union(tried.windows)
        if better:
            measured = tried
    verified = current.margin >= 0
    record = StartRecord(name, current.breakpoints, current.value, -current.margin, verified, iterations, status)
    return record, current.evaluations


class _Judged:
    """An answer as the figures code judges it: its smallest margin and its objective."""

    def __init__(self, spec: Spec, scenarios: ScenarioSet, data: ProblemData, breakpoints, evaluations):
        self.breakpoints, self.evaluations = tuple(breakpoints), evaluations
        # the figures' margins, and those of the rows the figures code does not judge (the harsh runs')
        self.margin = min(_restricted_margin(spec, scenarios, evaluations), harsh_margin(data, breakpoints))
        self.value = objective_value(spec, evaluations, data.objective, scenarios)

    def rank(self) -> tuple[int, float]:
        """Feasible before infeasible; then the objective, or the least violation."""
        if self.margin >= 0:
            return (0, self.value if math.isfinite(self.value) else math.inf)
        return (1, -self.margin if math.isfinite(self.margin) else math.inf)


def _restricted_margin(spec: Spec, scenarios: ScenarioSet, evaluations: Sequence[Evaluation]) -> float:
    """The smallest relative margin of every spec held at every point of the scenario
    set (under a perturbed model only the gated specs)."""
    radii = {curve.radius_m for curve in scenarios.curves}
    margins = []
    for index, evaluation in enumerate(evaluations):
        model = scenarios.points[index].model
        for figures in evaluation.points:
            if figures.radius_m not in radii:
                continue
            if not figures.checks["stable"]:
                margins.append(-math.inf)
            margins += [m for name, m in spec_margins(spec, figures).items() if _holds(spec, name, model)]
            target = spec.specs.lateral_target_mm
            if spec.objective is not Objective.LATERAL_PEAK and target is not None and model.nominal:
                margins.append((target - figures.lateral_peak_mm) / target)
    return min(margins)

"""Solving: several starts, restarts off the bounds, verification by the figures.

Each start runs phase 2 (the objective, every spec a constraint) and falls back on
phase 1 (least violation) only when IPOPT fails there, re-measuring the smooth
maxima's offsets with the figures code after each IPOPT run until they settle and the
figures hold. The rows the NLP carries are those near their limits; a row that comes
near later is added and the run goes on from the multipliers it had. A start's answer
counts only as the figures code evaluates it. A verified answer better than those of
the starts before it, with gains on their bounds, gets one restart per such gain,
moved a decade inside; the best verified answer of all is returned. When none meets
the specs the least-violating gains are returned with the highest speed per curve at
which the specs can still be met.
"""

from __future__ import annotations

import math
import multiprocessing
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from tuner.figures import Evaluation, design_plant, evaluate, gain_vector, spec_margins, spectral_radius
from tuner.initial import convex_initial_design
from tuner.loop import loop_model
from tuner.problem import TuningProblem
from tuner.processes import end_with_parent
from tuner.rows import GridRows
from tuner.spec import Curve, Objective, Spec

__all__ = ["Status", "StartRecord", "TuneResult", "tune", "objective_value", "solve_at"]

_ROUNDS = 6
_SETTLED = 1e-4
_SCREEN = 0.7
_SPREAD_DECADES = 1.5  # random starts: log-uniform this many decades either side of the convex design
_TAIL_S = 2.0  # the NLP simulates each run to this long after its input last changes (whole runs if that fails)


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


def _starts(spec: Spec) -> list[tuple[str, dict[str, float] | None]]:
    """The starts: the convex design (``None``: computed where the start runs, so it
    overlaps the other starts), the spec's gains, then random draws around the convex
    design up to ``solver.starts``."""
    starts: list[tuple[str, dict[str, float] | None]] = [("convex", None)]
    if spec.controller.gains is not None:
        starts.append(("spec", dict(spec.controller.gains)))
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
            starts.append((f"random-{len(starts) - 1}", gains))
    return starts


def _screened(
    spec: Spec, objective: Objective, evaluation: Evaluation, radii: set[float]
) -> tuple[frozenset, frozenset]:
    """The rows of the track runs and the speeds of the step responses the NLP needs:
    each figure past :data:`_SCREEN` of its limit (the lateral peak, for the lateral
    objective, also past that share of the worst one), the worst lateral peak always.
    The rest are verified, not optimised."""
    points = [point for point in evaluation.points if point.radius_m in radii]
    lateral_limit = spec.specs.lateral_peak_mm
    if objective is not Objective.LATERAL_PEAK and spec.specs.lateral_target_mm is not None:
        lateral_limit = spec.specs.lateral_target_mm
    worst = max(point.lateral_peak_mm for point in points)
    limits = (
        ("stroke", spec.actuator.stroke_limit_mm, "stroke_peak_mm"),
        ("stroke_rate", spec.actuator.stroke_rate_limit_mm_s, "stroke_rate_peak_mm_s"),
    )
    rows, steps = set(), set()
    for point in points:
        lateral = point.lateral_peak_mm
        near = lateral >= _SCREEN * lateral_limit or not math.isfinite(lateral)
        near |= objective is Objective.LATERAL_PEAK and lateral >= _SCREEN * worst
        if near:
            rows.add(("lateral_peak", point.speed_kmh, point.radius_m))
        for kind, limit, key in limits:
            value = getattr(point, key)
            if limit is not None and not value < _SCREEN * limit:
                rows.add((kind, point.speed_kmh, point.radius_m))
        overshoot = spec.specs.overshoot_pct
        if overshoot is not None and not point.overshoot_pct < _SCREEN * overshoot:
            steps.add(point.speed_kmh)
    top = max(points, key=lambda point: point.lateral_peak_mm)
    rows.add(("lateral_peak", top.speed_kmh, top.radius_m))
    return frozenset(rows), frozenset(steps)


class _Problems:
    """The NLPs of one grid, built once per set of screened rows and run length, all
    over one :class:`GridRows`."""

    def __init__(self, spec: Spec, speeds_kmh: list[float], curves: list[Curve]):
        self.spec, self.speeds_kmh, self.curves = spec, speeds_kmh, curves
        self._built: dict[tuple, TuningProblem] = {}
        self._shared: GridRows | None = None

    def get(self, run_rows: frozenset, steps: frozenset, tail_s: float | None) -> TuningProblem:
        key = (run_rows, steps, tail_s)
        if key not in self._built:
            if self._shared is None:
                self._shared = GridRows(self.spec, self.speeds_kmh)
            self._built[key] = TuningProblem(
                self.spec,
                self.speeds_kmh,
                self.curves,
                run_rows=run_rows,
                step_speeds=steps,
                tail_s=tail_s,
                shared=self._shared,
            )
        return self._built[key]


def _smoothing_scale(spec: Spec, evaluation: Evaluation) -> float | None:
    """Scale of the objective's smooth maximum: a quarter of the worst lateral peak,
    rounded up to a power of two, so the smoothing stays sharp relative to the value
    being minimised (the minimax optimum sits where peaks tie; blunt smoothing misses it
    by about 1%, measured on specs/t2000.yaml)."""
    if spec.objective is not Objective.LATERAL_PEAK:
        return None
    worst = max(point.lateral_peak_mm for point in evaluation.points)
    if not math.isfinite(worst) or worst <= 0:
        return None
    return min(spec.specs.lateral_peak_mm, 2.0 ** math.ceil(math.log2(worst / 4)))


def _run_start(
    spec: Spec, problems: _Problems, name: str, gains: dict[str, float] | None
) -> tuple[StartRecord, Evaluation]:
    """One start (``gains``, or the convex design when None) through the two phases."""
    gains = convex_initial_design(spec) if gains is None else gains
    speeds = problems.speeds_kmh
    evaluation = evaluate(spec, gains, speeds)
    radii = {curve.radius_m for curve in problems.curves}
    run_rows, steps = _screened(spec, spec.objective, evaluation, radii)
    tail = _TAIL_S
    problem = problems.get(run_rows, steps, tail)
    count = len(problem.gain_keys)
    variables = initial = problem.start_vector(gains, evaluation, 0.0)
    # Every start goes to the objective first: IPOPT reaches the feasible set from
    # where the start is, so the optimum found is the one of the start's own basin.
    # Phase 1 (least violation) runs only when that fails; minimising the violation
    # first would push every start to the most robust design and its basin.
    phase, fallen_back = 2, False
    scale = _smoothing_scale(spec, evaluation)
    offsets = problem.offsets(variables[:count], evaluation, scale)
    iterations, status, warm = 0, "not run", None
    best: tuple[float, dict[str, float], Evaluation] | None = None
    for _ in range(3 * _ROUNDS):
        solution = problem.solve(phase, variables, offsets, scale, warm)
        iterations += solution.iterations
        status = solution.status
        candidate = evaluate(spec, solution.gains, speeds)
        new_offsets = problem.offsets(solution.variables[:count], candidate, scale)
        settled = np.max(np.abs(new_offsets - offsets) / problem.limits) < _SETTLED
        variables, offsets, warm = solution.variables, new_offsets, solution if phase == 2 else None
        margin = _restricted_margin(spec, problem, candidate)
        value = objective_value(spec, candidate, problem.objective)
        if margin >= 0 and (best is None or value < best[0]):
            best = (value, solution.gains, candidate)
        if phase == 2 and margin < 0 and not solution.success and not fallen_back:
            phase, scale, fallen_back, warm, variables = 1, None, True, None, initial
            offsets = problem.offsets(variables[:count], evaluation, scale)
            continue
        more_rows, more_steps = _screened(spec, spec.objective, candidate, radii)
        new_scale = _smoothing_scale(spec, candidate) if (phase == 2 or margin >= 0) else None
        widened = not (more_rows <= run_rows and more_steps <= steps)
        if tail is not None and not problem.windows_hold(solution.variables[:count]):
            tail, widened = None, True  # a peak moved past the shortened runs: simulate them whole
        if widened or (margin >= 0 and phase == 1) or (phase == 2 and new_scale != scale):
            run_rows, steps = run_rows | more_rows, steps | more_steps
            # phase 2 going on at the same smoothing: the multipliers carry over (a new
            # smoothing moves them too far: a cold start converges sooner then)
            carry = phase == 2 and warm is not None and new_scale == scale
            phase = 2 if (phase == 2 or margin >= 0) else 1
            scale = new_scale if phase == 2 else None
            source, problem = problem, problems.get(run_rows, steps, tail)
            offsets = problem.offsets(variables[:count], candidate, scale)
            warm = problem.carried(warm, source) if carry else None
            continue
        if settled and margin >= 0:
            break  # settled offsets can still leave a hair's breadth violation: one more round then
    if best is None:
        return StartRecord(name, solution.gains, value, -margin, False, iterations, status), candidate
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


def _feasible_at(
    spec: Spec, speed_kmh: float, curve: Curve, start: dict[str, float], proofs: list[dict[str, float]]
) -> dict[str, float] | None:
    """Gains meeting every spec at one speed and curve (verified), or None if not found:
    a design of ``proofs`` (found before, elsewhere) when one holds here too, else the
    NLP from ``start``, whose answer then joins ``proofs``."""
    for gains in proofs:
        points = [p for p in evaluate(spec, gains, [speed_kmh]).points if p.radius_m == curve.radius_m]
        if points and all(point.passed for point in points):
            return gains
    record, _ = _run_start(spec, _Problems(spec, [speed_kmh], [curve]), "speed-search", start)
    if not record.passed:
        return None
    proofs.append(record.gains)
    return record.gains


def _highest_speeds(
    spec: Spec, start: dict[str, float], progress: Callable[[str], None]
) -> dict[float, tuple[float, dict[str, float]] | None]:
    """Per curve, the highest speed (km/h, to 0.25) at which gains were found that meet
    every spec there, with those gains as the proof; None when none was found. A proof
    found on one curve is tried on the others first: the NLP from the least-violating
    gains can miss designs that another curve's search has already found."""
    top = max(spec.operating.speeds_kmh)
    highest: dict[float, tuple[float, dict[str, float]] | None] = {}
    proofs: list[dict[str, float]] = []
    for curve in spec.track.curves:
        progress(f"searching the highest feasible speed on R = {curve.radius_m:g} m")
        found = _feasible_at(spec, top, curve, start, proofs)
        if found is not None:
            highest[curve.radius_m] = (top, found)
            continue
        low = min(spec.operating.speeds_kmh) / 4
        found = _feasible_at(spec, low, curve, start, proofs)
        if found is None:
            highest[curve.radius_m] = None
            continue
        high, proof = top, found
        while high - low > 0.25:
            middle = (low + high) / 2
            found = _feasible_at(spec, middle, curve, proof, proofs)
            if found is not None:
                low, proof = middle, found
            else:
                high = middle
        highest[curve.radius_m] = (low, proof)
    return highest


def solve_at(
    spec: Spec, speeds_kmh: list[float], start: dict[str, float], name: str = "start"
) -> tuple[StartRecord, Evaluation]:
    """One start of the NLP restricted to ``speeds_kmh`` (every curve), verified."""
    return _run_start(spec, _Problems(spec, list(speeds_kmh), list(spec.track.curves)), name, start)


_PROCESS_PROBLEMS: dict[str, _Problems] = {}  # a worker's NLPs, by the spec's content
_BOUND_STEP_DECADES = 1.0  # a bound restart moves the gain this far inside its bounds
_ON_BOUND = 1e-6  # relative distance (in log) from a bound at which a gain counts as on it


def _start_in_process(spec: Spec, start: tuple[str, dict[str, float] | None]) -> tuple[StartRecord, Evaluation]:
    """One start in a worker process, reusing that process's NLPs across its starts."""
    key = spec.model_dump_json()  # each task unpickles its own copy of the spec: key by content
    if key not in _PROCESS_PROBLEMS:
        _PROCESS_PROBLEMS[key] = _Problems(spec, list(spec.operating.speeds_kmh), list(spec.track.curves))
    return _run_start(spec, _PROCESS_PROBLEMS[key], *start)


def _bound_restarts(spec: Spec, gains: dict[str, float]) -> list[tuple[str, dict[str, float]]]:
    """One start per gain of ``gains`` on a bound: ``gains`` with that one moved
    :data:`_BOUND_STEP_DECADES` inside, the others kept."""
    restarts = []
    for key, (low, high) in spec.gain_bounds().items():
        value = gains[key]
        span = math.log(high / low)
        if math.log(value / low) <= _ON_BOUND * span:
            moved = min(low * 10**_BOUND_STEP_DECADES, high)
        elif math.log(high / value) <= _ON_BOUND * span:
            moved = max(high / 10**_BOUND_STEP_DECADES, low)
        else:
            continue
        restarts.append((f"off-bound-{key}", {**gains, key: moved}))
    return restarts


def _best(records: list[StartRecord]) -> int:
    """Index of the best verified record, or of the least violating when none passed."""
    passed = [i for i, record in enumerate(records) if record.passed]
    if passed:
        return min(passed, key=lambda i: records[i].objective)
    return min(range(len(records)), key=lambda i: records[i].violation)


_SAME_OBJECTIVE = 1e-4  # an answer must beat the best so far by this much to be restarted from


def _run_all(spec: Spec, workers: int, progress: Callable[[str], None]) -> list[tuple[StartRecord, Evaluation]]:
    """Every start, then the bound restarts (``solver.bound_restarts``) of each verified
    answer better than those of the starts before it. A start's restarts are queued as
    soon as it and the starts before it are done, so they overlap the starts still
    running; the set of runs, and so the answer, does not depend on which process
    finishes first."""
    starts = _starts(spec)
    progress(f"convex design and {len(starts)} starts on {workers} process{'es' if workers > 1 else ''}: IPOPT")
    with _pool(spec, workers) as submit:
        first_round = [submit(start) for start in starts]
        restarts: list[Future] = []
        pending, examined, best = set(first_round), 0, math.inf
        while pending:
            _, pending = wait(pending, return_when=FIRST_COMPLETED)
            while examined < len(first_round) and first_round[examined].done():
                record, _ = first_round[examined].result()
                examined += 1
                if not (spec.solver.bound_restarts and record.passed):
                    continue
                if record.objective >= best * (1 - _SAME_OBJECTIVE):
                    continue  # no better than an answer already restarted from
                best = record.objective
                more = _bound_restarts(spec, record.gains)
                if more:
                    progress(f"{len(more)} restarts off the bounds of the {record.name} answer: IPOPT")
                queued = [submit(start) for start in more]
                restarts += queued
                pending |= set(queued)
        return [future.result() for future in first_round + restarts]


def tune(spec: Spec, progress: Callable[[str], None] | None = None) -> TuneResult:
    """Tune the spec's controller over its grid; the answer is verified by the figures.

    The starts run on ``solver.workers`` processes; a verified answer better than
    those of the starts before it is restarted from once per gain it has on a bound
    (``solver.bound_restarts``). The best verified answer of all is returned.
    """
    progress = progress or (lambda message: None)
    clock = time.perf_counter()
    workers = min(spec.solver.workers, max(spec.solver.starts, len(spec.gain_bounds())))
    outcomes = _run_all(spec, workers, progress)
    records = [record for record, _ in outcomes]
    best = _best(records)
    status = Status.OPTIMAL if records[best].passed else Status.INFEASIBLE
    chosen = records[best]
    highest = {} if chosen.passed else _highest_speeds(spec, chosen.gains, progress)
    return TuneResult(
        gains=chosen.gains,
        evaluation=outcomes[best][1],
        status=status,
        objective=chosen.objective,
        violation=chosen.violation,
        iterations=sum(r.iterations for r in records),
        solve_time_s=time.perf_counter() - clock,
        starts=tuple(records),
        highest_speeds_kmh=highest,
    )


@contextmanager
def _pool(spec: Spec, workers: int):
    """``submit(start) -> Future`` of the start's outcome: on a pool of ``workers``
    forked processes kept for the whole run (each keeps its NLPs from start to start),
    or at once in this process when ``workers`` is 1."""
    if workers <= 1:
        problems = _Problems(spec, list(spec.operating.speeds_kmh), list(spec.track.curves))

        def run_here(start: tuple[str, dict[str, float] | None]) -> Future:
            future: Future = Future()
            future.set_result(_run_start(spec, problems, *start))
            return future

        yield run_here
        return
    # fork: the children inherit the loaded libraries; each builds its own NLPs
    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(workers, mp_context=context, initializer=end_with_parent) as pool:
        yield lambda start: pool.submit(_start_in_process, spec, start)

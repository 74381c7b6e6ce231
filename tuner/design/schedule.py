"""The gain schedule over speed: verified densely after the NLP designed it.

The NLP of :mod:`tuner.design.problem` designs the breakpoints' gains themselves, holding
every spec at each breakpoint and at ``operating.schedule_between`` speeds inside each
interval, with the gains the controller interpolates there. Verification is
independent of those design points: the figures code judges the interpolated gains
at every breakpoint and ``operating.schedule_verify`` (at least 10) speeds inside each
interval, on the nominal plant and every plant model of the design. Where a speed
fails, a breakpoint is added there, holding the plant models near binding in its
interval, and the schedule re-solved from where it was; a re-solve that leaves the
same failure ends the refinement. Whatever still fails is reported, never hidden.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from tuner.design.result import StartRecord, TuneResult
from tuner.design.starts import run_starts
from tuner.model.evaluate import evaluate_points
from tuner.model.scenarios import NOMINAL, OperatingPoint, PlantModel, ScenarioSet, between_speeds, gated_specs
from tuner.results.interpolation import interpolate
from tuner.runtime.deadline import expired
from tuner.spec.schema import Spec
from tuner.spec.trust import AT_BOUND_FACTOR, GainAtBound, gains_at_bounds
from tuner.spec.verdicts import Evaluation, PointFigures, judged_point, spec_margins

__all__ = [
    "AT_BOUND_FACTOR",
    "GainAtBound",
    "SpeedVerdict",
    "Schedule",
    "gains_at_bounds",
    "tuned_at_bounds",
    "schedule_rows",
    "verify_schedule",
    "refine_schedule",
]

_MOST_ADDED = 12  # breakpoints the verification may add before it reports what still fails
_ROUNDS = 3


def tuned_at_bounds(spec: Spec, result: TuneResult) -> list[GainAtBound]:
    """:func:`gains_at_bounds` of a tune's answer: every breakpoint of its schedule, or
    its single gain set, against the spec's search box."""
    schedule = result.schedule
    rows = schedule.rows if schedule is not None else (result.gains,)
    return gains_at_bounds(spec.gain_bounds(), rows)


@dataclass(frozen=True)
class SpeedVerdict:
    """The interpolated gains at one speed under one plant model, judged over every curve."""

    speed_kmh: float
    breakpoint: bool
    model: PlantModel
    gains: dict[str, float]
    lateral_peak_mm: float
    worst_margin: float
    worst_spec: str
    failing: tuple[str, ...]
    points: tuple[PointFigures, ...] = ()  # the figures on every curve, to judge them again

    @property
    def passed(self) -> bool:
        return not self.failing

    def judged(self, spec: Spec) -> SpeedVerdict:
        """The same figures judged against ``spec``'s limits (the tune designs against
        :func:`tuner.spec.trust.backed_off` ones and reports against the spec's own);
        a verdict that kept no figures is returned as it is."""
        if not self.points:
            return self
        return _judged_verdict(spec, self.speed_kmh, self.breakpoint, self.model, self.gains, self.points)


@dataclass(frozen=True)
class Schedule:
    """The breakpoints the controller runs and their dense verification."""

    rows: tuple[dict[str, float], ...]
    verdicts: tuple[SpeedVerdict, ...]
    added_kmh: tuple[float, ...]
    design_between: int
    stopped: str | None = None  # why the refinement stopped before every speed held, when it did

    @property
    def passed(self) -> bool:
        return all(verdict.passed for verdict in self.verdicts)

    @property
    def breakpoints_kmh(self) -> list[float]:
        return [row["speed_kmh"] for row in self.rows]

    def judged(self, spec: Spec) -> Schedule:
        """Every verdict judged against ``spec``'s limits (:meth:`SpeedVerdict.judged`)."""
        return replace(self, verdicts=tuple(verdict.judged(spec) for verdict in self.verdicts))


def schedule_rows(breakpoints_kmh: Sequence[float], gains: Sequence[dict[str, float]]) -> tuple[dict[str, float], ...]:
    """Rows ``{speed_kmh, <gain keys>}`` of breakpoints and their gains."""
    return tuple({"speed_kmh": float(speed), **values} for speed, values in zip(breakpoints_kmh, gains, strict=True))


def _verdicts(spec: Spec, rows, items: Sequence[tuple[float, bool, PlantModel]]) -> list[SpeedVerdict]:
    """The verdicts of a task's ``(speed, is_breakpoint, model)`` items, their figures
    evaluated together (:func:`tuner.model.evaluate.evaluate_points`: the same figures
    as point by point)."""
    operating = [(interpolate(rows, speed), OperatingPoint(speed, model)) for speed, _, model in items]
    evaluations = evaluate_points(spec, operating)
    return [
        _judged_verdict(spec, speed, is_breakpoint, model, gains, evaluation.points)
        for (speed, is_breakpoint, model), (gains, _), evaluation in zip(items, operating, evaluations, strict=True)
    ]


def _judged_verdict(
    spec: Spec, speed: float, is_breakpoint: bool, model: PlantModel, gains: dict[str, float], points
) -> SpeedVerdict:
    evaluation = Evaluation(tuple(judged_point(spec, point) for point in points))
    gated = gated_specs(spec, model)

    def held(name: str) -> bool:
        return gated is None or name in gated

    margins = [
        (margin, name)
        for point in evaluation.points
        for name, margin in spec_margins(spec, point).items()
        if held(name)
    ]
    worst_margin, worst_spec = min(margins)
    failing = sorted(
        {name for point in evaluation.points for name, ok in point.checks.items() if not ok and held(name)}
        - {"lateral_target"}
    )
    peak = max(point.lateral_peak_mm for point in evaluation.points)
    return SpeedVerdict(
        speed, is_breakpoint, model, gains, peak, worst_margin, worst_spec, tuple(failing), evaluation.points
    )


def verify_schedule(
    spec: Spec, rows: Sequence[dict[str, float]], models: Sequence[PlantModel] = (NOMINAL,), per_interval: int = 10
) -> list[SpeedVerdict]:
    """The interpolated gains at every breakpoint and ``per_interval`` speeds inside each
    interval, under every plant model of ``models``."""
    from tuner.design.starts import tune_executor

    breakpoints = [row["speed_kmh"] for row in rows]
    speeds = between_speeds(breakpoints, per_interval) if len(rows) > 1 else breakpoints
    items = [(speed, speed in breakpoints, model) for model in models for speed in speeds]
    with tune_executor(spec) as executor:  # the tune's processes, or its Dask cluster
        return executor.map_chunks(
            functools.partial(_verdicts, spec, tuple(rows)), items, label="schedule verification"
        )


def refine_schedule(
    spec: Spec,
    scenarios: ScenarioSet,
    record: StartRecord,
    progress: Callable[[str], None],
) -> tuple[ScenarioSet, StartRecord, Schedule, list[StartRecord]]:
    """Verify the designed schedule densely; where a speed fails, add a breakpoint at
    the worst failing speed of its interval, re-solve from the schedule as it was, and
    verify again. Returns the final set, its answer, the schedule and every re-solve.

    An added breakpoint holds the nominal plant and only the plant models near binding
    in its interval (:func:`_near_binding`); the dense verification still judges every
    model, and a model that then fails at a breakpoint where it is not held joins there
    before the next re-solve. The refinement stops, and says why
    (:attr:`Schedule.stopped`), when a re-solve leaves the same plant model failing the
    same spec by a similar margin (:func:`_no_progress`): more breakpoints do not hold it.
    Once the time budget has run out no re-solve starts: the schedule last verified is
    the answer (each verification of the whole schedule is the most that runs past it)."""
    added: list[float] = []
    extra: list[StartRecord] = []
    per_interval = spec.operating.schedule_verify
    models = scenarios.models()
    before: SpeedVerdict | None = None  # the worst failure the last re-solve started from
    stopped = None
    for round_index in range(_ROUNDS + 1):
        rows = schedule_rows(scenarios.breakpoints_kmh, record.breakpoints)
        progress(f"schedule: verifying {len(rows)} breakpoints at {per_interval} speeds between each pair")
        verdicts = verify_schedule(spec, rows, models, per_interval)
        worst_failure = min((v for v in verdicts if not v.passed), key=lambda v: v.worst_margin, default=None)
        if before is not None and worst_failure is not None and _no_progress(before, worst_failure, scenarios):
            stopped = (
                f"the schedule's refinement stopped: after a re-solve {worst_failure.worst_spec} still fails on the "
                f"{worst_failure.model.label()} plant by {100 * worst_failure.worst_margin:+.3g}% "
                f"(at {worst_failure.speed_kmh:.4g} km/h; {100 * before.worst_margin:+.3g}% before it), "
                "so more breakpoints do not hold it"
            )
            progress(stopped)
            break
        failing = [v for v in verdicts if not v.passed and not v.breakpoint]
        held = set(scenarios.points)
        joining = sorted(
            {
                OperatingPoint(v.speed_kmh, v.model)
                for v in verdicts
                if not v.passed and v.breakpoint and OperatingPoint(v.speed_kmh, v.model) not in held
            },
            key=lambda point: (point.speed_kmh, point.model),
        )
        if (not failing and not joining) or round_index == _ROUNDS or len(added) >= _MOST_ADDED or expired():
            break
        worst: dict[int, SpeedVerdict] = {}
        breakpoints = list(scenarios.breakpoints_kmh)
        for verdict in failing:  # between two breakpoints, only the worst speed gets one
            interval = sum(1 for speed in breakpoints if speed < verdict.speed_kmh)
            if interval not in worst or verdict.worst_margin < worst[interval].worst_margin:
                worst[interval] = verdict
        new = sorted(v.speed_kmh for v in worst.values())[: _MOST_ADDED - len(added)]
        start = {speed: interpolate(rows, speed) for speed in [*breakpoints, *new]}
        near = [OperatingPoint(speed, model) for speed in new for model in _near_binding(verdicts, breakpoints, speed)]
        refined = _with_breakpoints(scenarios, [*breakpoints, *new], spec.operating.schedule_between)
        refined = refined.with_points([*near, *joining])
        gains = tuple(start[speed] for speed in refined.breakpoints_kmh)
        if new:
            where = ", ".join(f"{s:.4g}" for s in new)
            progress(f"schedule: breakpoints added at {where} km/h with {len(near)} plant models near binding")
        if joining:
            progress(f"schedule: {len(joining)} plant models failing at breakpoints join there")
        progress(f"schedule: re-solving over {len(refined.points)} operating points")
        candidate = run_starts(spec, refined, [("refined", gains)], progress, restarts=False)[0][0]
        extra.append(candidate)
        if not candidate.passed and record.passed:
            break  # the re-solve lost the spec: keep the schedule as verified, and report
        added += new  # only breakpoints the schedule keeps
        scenarios, record, before = refined, candidate, worst_failure
    schedule = Schedule(rows, tuple(verdicts), tuple(sorted(added)), spec.operating.schedule_between, stopped)
    return scenarios, record, schedule, extra


_NEAR_BINDING = 0.1  # relative margin under which a plant model is held at an added breakpoint
_SIMILAR = 0.75  # a failure that kept more than this share of its violation after a re-solve made no progress


def _near_binding(verdicts: Sequence[SpeedVerdict], breakpoints: Sequence[float], speed_kmh: float) -> list[PlantModel]:
    """The perturbed plant models whose worst margin over the verified speeds of the
    interval around ``speed_kmh`` (its two breakpoints included) is under
    :data:`_NEAR_BINDING`: those an added breakpoint there holds."""
    low = max((s for s in breakpoints if s <= speed_kmh), default=speed_kmh)
    high = min((s for s in breakpoints if s >= speed_kmh), default=speed_kmh)
    margins: dict[PlantModel, float] = {}
    for verdict in verdicts:
        if not verdict.model.nominal and low <= verdict.speed_kmh <= high:
            margins[verdict.model] = min(margins.get(verdict.model, math.inf), verdict.worst_margin)
    return sorted(model for model, margin in margins.items() if margin < _NEAR_BINDING)


def _no_progress(before: SpeedVerdict, after: SpeedVerdict, scenarios: ScenarioSet) -> bool:
    """Whether the worst failure after a re-solve is the one it started from: the same
    plant model failing the same spec, with more than :data:`_SIMILAR` of its violation
    left, at the same speed or at a breakpoint where ``scenarios`` (the re-solved set)
    holds that model, so that a breakpoint added there changes nothing."""
    held = after.breakpoint and OperatingPoint(after.speed_kmh, after.model) in set(scenarios.points)
    return (
        after.model == before.model
        and after.worst_spec == before.worst_spec
        and before.worst_margin < 0
        and after.worst_margin <= _SIMILAR * before.worst_margin
        and (held or math.isclose(after.speed_kmh, before.speed_kmh))
    )


def _with_breakpoints(scenarios: ScenarioSet, breakpoints_kmh: Sequence[float], between: int) -> ScenarioSet:
    """The set at new breakpoints (:meth:`ScenarioSet.with_breakpoints`) keeping its
    perturbed points, without adding its plant models at the new breakpoints."""
    nominal = ScenarioSet(
        scenarios.breakpoints_kmh, tuple(p for p in scenarios.points if p.model.nominal), scenarios.curves
    )
    perturbed = [point for point in scenarios.points if not point.model.nominal]
    return nominal.with_breakpoints(breakpoints_kmh, between).with_points(perturbed)

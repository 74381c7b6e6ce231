"""``tune``: the whole design of a spec, stage by stage.

1. One gain set over the grid (several starts, restarts off the bounds); with a
   schedule, on the nominal plant and without restarts, as a start of stage 2.
2. With ``operating.schedule_step_kmh``: the schedule itself, its breakpoints' gains
   the NLP's variables, started from the constant schedule of stage 1's answer (so
   it can only improve on it) and from the convex design, then verified densely and
   refined (:mod:`tuner.design.schedule`).
3. With a ``robustness`` box and ``robustness.tune: worst_case``: the box's corners
   join the scenario set (from the start for one gain set; at the breakpoints, from
   the nominal schedule, for a schedule), then a worst-case search over the box adds
   the worst plant found and re-solves, until none violates a gated spec
   (:mod:`tuner.design.robust`).
4. The gate's models (:mod:`tuner.design.gate_models`): the harsh model and the box's
   corners under the nonlinear sensor, the sensor's noise and the exported controller's
   limits, at the verification speeds; a design ``tuner check`` would fail is not met.

The answer counts only as the figures code evaluates it. When no design meets the
specs, :func:`diagnose` says per speed whether that speed alone can.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import replace
from typing import TYPE_CHECKING

from tuner.core.progress import ProgressCallback, saying
from tuner.design.feasibility import EVERY_START, Infeasibility, StartTrials, bound_infeasibility
from tuner.design.gate_models import verify_gate_models
from tuner.design.initial import convex_initial_design, convex_solver
from tuner.design.result import Outcome, StartRecord, Status, TuneResult, ipopt_outcome
from tuner.design.schedule import Schedule, refine_schedule, schedule_rows, verify_schedule
from tuner.design.solve import spec_starts
from tuner.design.starts import (
    best_record,
    breakpoint_alone,
    highest_speeds,
    run_starts,
    speed_alone,
    tune_executor,
)
from tuner.model.evaluate import evaluate_set
from tuner.model.scenarios import NOMINAL, OperatingPoint, ScenarioSet, box_corners, gated_specs
from tuner.results.interpolation import interpolate
from tuner.runtime.deadline import deadline, expired, time_budget
from tuner.runtime.preload import imports_meanwhile
from tuner.spec.schema import Spec
from tuner.spec.trust import ThinnestMargin, backed_off, infinite_bandwidths, thinnest_margin, trust_reasons
from tuner.spec.verdicts import Evaluation, PointFigures, judged_point

if TYPE_CHECKING:  # scipy's optimiser loads with the box search, when a spec has a box
    from tuner.design.robust import BoxRecord

__all__ = [
    "STAGES",
    "tune",
    "with_gate_models",
    "judged_result",
    "breakpoint_chain",
    "chain_sources",
    "grid_evaluation",
    "design_models",
    "SpeedDiagnosis",
    "gains_text",
    "proof_holds",
    "diagnose",
]


STAGES = {
    "single": "the one gain set",
    "breakpoints": "the breakpoints alone",
    "schedule": "the schedule",
    "box": "the box search",
    "verification": "the schedule's verification",
    "highest": "the highest feasible speeds",
    "gate": "the gate's models",
    "diagnosis": "the diagnosis",
}
"""The stages of :func:`tune` and :func:`diagnose` as their :class:`~tuner.core.progress.Progress`
events name them, by key."""


def design_models(spec: Spec) -> list:
    """The plant models the design starts from: the nominal plant, and the corners of
    the robustness box when the spec tunes for its worst case."""
    box = spec.robustness
    if box is None or box.tune != "worst_case":
        return [NOMINAL]
    return [NOMINAL, *box_corners(spec)]


def grid_evaluation(spec: Spec, breakpoints_kmh: Sequence[float], gains: Sequence[dict[str, float]]) -> Evaluation:
    """The figures at the grid's points (nominal plant) with the gains the controller
    runs there."""
    points = tuple(OperatingPoint(speed) for speed in spec.operating.speeds_kmh)
    scenarios = ScenarioSet(tuple(breakpoints_kmh), points, tuple(spec.track.curves))
    evaluations = evaluate_set(spec, scenarios, gains)
    return Evaluation(tuple(point for evaluation in evaluations for point in evaluation.points))


def breakpoint_chain(
    spec: Spec,
    scenarios: ScenarioSet,
    start: dict[str, float] | None,
    progress: Callable[..., None],
    single: bool = False,
) -> tuple[tuple[dict[str, float], ...], list[StartRecord]]:
    """A start for the schedule: each breakpoint tuned alone (every curve and plant model
    of the set at that one speed), side by side on the tune's executor.

    Two chains meet in the middle (:func:`chain_sources`): their roots, the highest
    and the lowest breakpoint, start from ``start`` (the convex design when None) and
    the spec's gains. Each other breakpoint starts from its neighbour's answer on the
    side of its root, so neighbours share a basin (the interpolation between two basins
    can leave every spec), and runs as soon as that answer is in, beside the other chain. Where a
    start fails, the other starts are tried one at a time until one is verified
    (:func:`tuner.design.starts.breakpoint_alone`), and the verified answer nearest in
    log-gains to the neighbour is kept (else the least violating). Every breakpoint's
    starts depend only on its source's answer, so the answer is the same whatever the
    order the tasks end in and the number of processes. ``single``: one chain down from
    the highest breakpoint instead (:func:`chain_sources`)."""
    others: list[tuple[str, tuple | None]] = [] if start is None else [("grid-answer", (start,))]
    others.append(("convex", None))
    if spec.controller.gains is not None:
        others.append(("spec", (dict(spec.controller.gains),)))
    speeds = sorted(scenarios.breakpoints_kmh, reverse=True)
    sources = chain_sources(speeds, single)
    found: dict[float, dict[str, float]] = {}
    futures: dict[float, Future] = {}
    with tune_executor(spec) as executor:

        def submit(speed: float) -> None:
            alone = ScenarioSet.of_spec(spec, [speed]).with_models(scenarios.models()[1:], [speed])
            source = sources[speed]
            starts = others if source is None else [("neighbour", (found[source],)), *others]
            futures[speed] = executor.submit(breakpoint_alone, spec, alone, starts, deadline())

        if expired():
            raise _StoppedError
        progress(f"schedule: {len(speeds)} breakpoints alone ({executor.description})", 0.0)
        for speed in speeds:
            if sources[speed] is None:
                submit(speed)
        pending = {futures[speed]: speed for speed in futures}
        while pending:
            done, _ = wait(list(pending), timeout=0.2, return_when=FIRST_COMPLETED)
            for future in done:
                speed = pending.pop(future)
                tried: list[StartRecord] = executor.value(future)
                passed = [record for record in tried if record.passed]
                source = sources[speed]
                if passed and source is not None:
                    near = found[source]
                    best = min(passed, key=lambda record: _log_distance(record.gains, near))
                else:
                    best = tried[best_record(tried)]
                found[speed] = best.gains
                progress(f"schedule: the breakpoint at {speed:g} km/h alone", len(found) / len(speeds))
                for following in speeds:
                    if sources[following] == speed and not expired():
                        submit(following)
                        pending[futures[following]] = following
        if len(found) < len(speeds):  # the time limit came before a breakpoint's source was in
            raise _StoppedError
        tried_by_speed = dict(zip(speeds, executor.collect([futures[speed] for speed in speeds]), strict=True))
        _from_neighbours(
            spec,
            scenarios,
            executor,
            _neighbour_starts(speeds, sources, tried_by_speed, found),
            tried_by_speed,
            found,
            progress,
        )
    records = [
        replace(record, name=f"{speed:g} km/h alone from {record.name}")
        for speed in speeds
        for record in tried_by_speed[speed]
    ]
    return tuple(found[speed] for speed in scenarios.breakpoints_kmh), records


def _from_neighbours(
    spec: Spec,
    scenarios: ScenarioSet,
    executor,
    retries: dict[float, list[tuple[str, tuple]]],
    tried: dict[float, list[StartRecord]],
    found: dict[float, dict[str, float]],
    progress: Callable[..., None],
) -> None:
    """A breakpoint no start verified, once more from each verified neighbour it did not
    start from (a chain's root starts from neither): side by side on ``executor``, each
    from answers already in. Adds the records to ``tried`` and a verified answer to ``found``."""
    if not retries or expired():
        return
    progress(f"schedule: {len(retries)} breakpoints again from their verified neighbours")
    alone = [ScenarioSet.of_spec(spec, [s]).with_models(scenarios.models()[1:], [s]) for s in retries]
    submitted = [
        executor.submit(breakpoint_alone, spec, problem, starts, deadline())
        for problem, starts in zip(alone, retries.values(), strict=True)
    ]
    for speed, records in zip(retries, executor.collect(submitted), strict=True):
        tried[speed] = [*tried[speed], *records]
        passed = [record for record in records if record.passed]
        if passed:
            found[speed] = passed[0].gains


def _neighbour_starts(
    speeds: Sequence[float],
    sources: dict[float, float | None],
    tried: dict[float, list[StartRecord]],
    found: dict[float, dict[str, float]],
) -> dict[float, list[tuple[str, tuple]]]:
    """Per breakpoint of the chain that no start verified: the answers of its verified
    neighbours (the breakpoints next to it) that it did not start from."""
    ordered = sorted(speeds)
    verified = {speed for speed in speeds if any(record.passed for record in tried[speed])}
    starts = {}
    for position, speed in enumerate(ordered):
        if speed in verified:
            continue
        neighbours = ordered[max(position - 1, 0) : position] + ordered[position + 1 : position + 2]
        chosen = [
            (f"neighbour at {other:g} km/h", (found[other],))
            for other in neighbours
            if other in verified and other != sources[speed]
        ]
        if chosen:
            starts[speed] = chosen
    return starts


def chain_sources(speeds_kmh: Sequence[float], single: bool = False) -> dict[float, float | None]:
    """Where each breakpoint of the chain starts: two chains meet in the middle, one down
    from the highest breakpoint and one up from the lowest (the upper one takes the middle
    breakpoint of an odd count). None for the two roots, else the neighbour on the side
    of its chain's root. The two run side by side, each a neighbour's start after the
    other as one chain from the top runs, and in half the length."""
    speeds = sorted(speeds_kmh)
    if single:  # one chain down from the highest: every neighbour in one basin, one after another
        return {speed: speeds[index + 1] if index + 1 < len(speeds) else None for index, speed in enumerate(speeds)}
    middle = len(speeds) // 2
    sources: dict[float, float | None] = {}
    for index, speed in enumerate(speeds):
        if index == len(speeds) - 1 or (index == 0 and len(speeds) > 1):
            sources[speed] = None
        else:
            sources[speed] = speeds[index + 1] if index >= middle else speeds[index - 1]
    return sources


def _log_distance(gains: dict[str, float], other: dict[str, float]) -> float:
    return math.fsum(math.log(gains[key] / other[key]) ** 2 for key in gains)


def tune(spec: Spec, progress: ProgressCallback | None = None, preload: Sequence[str] = ()) -> TuneResult:
    """Design the spec's controller (stages in the module's docstring), verified by the
    figures, within ``solver.time_limit_s``. Every fan-out of the run shares one executor
    (:func:`tuner.design.starts.tune_executor`): local processes, or the Dask cluster the
    executor is configured with.

    Before optimising, :func:`tuner.design.feasibility.bound_infeasibility`: a grid
    point whose lower bound on the lateral peak exceeds the allowance ends the tune at
    once (``infeasible``, the proof in ``infeasibility``, the reasons in ``concerns``).
    A tune whose problems fail from every start (:func:`_every_start_failed`) skips the
    stages that cannot change that, the gate's models among them. The stages design against the spec's limits moved in
    by ``specs.min_margin_pct`` (:func:`tuner.spec.trust.backed_off`); the result is
    judged against the spec's own, and ``concerns`` says why a design whose limits all
    hold is still not met (:func:`tuner.spec.trust.trust_reasons`). ``preload``: modules
    the caller needs after the tune, imported while it runs
    (:func:`tuner.runtime.preload.imports_meanwhile`). ``progress``: the run's
    :class:`~tuner.core.progress.Progress` events, each naming one of :data:`STAGES`."""
    proved = bound_infeasibility(spec)
    if proved is not None:
        return _impossible(spec, proved)
    design = backed_off(spec)
    convex_solver()  # before the workers start: the convex design runs in them
    with time_budget(spec.solver.time_limit_s), tune_executor(design) as executor:
        if preload:
            executor.start()  # the workers exist before the imports begin
        with imports_meanwhile(preload):
            result = _tune(design, progress)
            if result.infeasibility is None:
                result = with_gate_models(spec, result, saying(progress, STAGES["gate"]))
    return judged_result(spec, result)


def with_gate_models(spec: Spec, result: TuneResult, progress: Callable[[str], None] | None = None) -> TuneResult:
    """``result`` with the gate's models verified (:func:`tuner.design.gate_models.verify_gate_models`)
    against ``spec``'s own limits, which the exported controller clamps at: its schedule's
    rows, or its one gain set."""
    if result.schedule is not None:
        rows = result.schedule.rows
    else:
        rows = ({"speed_kmh": float(max(spec.operating.speeds_kmh)), **result.gains},)
    return replace(result, gate=verify_gate_models(spec, rows, progress))


def judged_result(spec: Spec, result: TuneResult) -> TuneResult:
    """``result`` (designed against :func:`tuner.spec.trust.backed_off` limits) with its
    figures judged against ``spec``'s own limits and its ``concerns``: the gains on a
    bound the spec does not allow, infinite bandwidths, a smallest margin below
    ``specs.min_margin_pct`` (the grid, the schedule's verified speeds and plants, the
    box's worst points)."""
    evaluation = Evaluation(tuple(judged_point(spec, point) for point in result.evaluation.points))
    schedule = None if result.schedule is None else result.schedule.judged(spec)
    box = None if result.robustness is None else result.robustness.judged(spec)
    labelled: list[tuple[str, PointFigures, frozenset[str] | None]] = [
        (f"{p.speed_kmh:g} km/h on R = {p.radius_m:g} m", p, None) for p in evaluation.points
    ]
    infinite = [(f"{p.speed_kmh:g} km/h", p) for p in evaluation.points]
    if schedule is not None:
        for verdict in schedule.verdicts:
            where = f"{verdict.speed_kmh:.4g} km/h, {verdict.model.label()}"
            labelled += [(where, point, gated_specs(spec, verdict.model)) for point in verdict.points]
            infinite += [(f"{verdict.speed_kmh:.4g} km/h", point) for point in verdict.points if verdict.model.nominal]
    thinnest = thinnest_margin(spec, labelled)
    if box is not None:
        for point in box.worst:
            if point.spec != "stable" and (thinnest is None or point.margin < thinnest.margin):
                where = f"{point.speed_kmh:.4g} km/h, {point.model.label()}"
                thinnest = ThinnestMargin(point.margin, point.spec, where)
    rows = schedule.rows if schedule is not None else (result.gains,)
    concerns = tuple(trust_reasons(spec, rows, thinnest, infinite_bandwidths(infinite)))
    if schedule is not None and schedule.stopped is not None:  # why the refinement gave up
        concerns += (schedule.stopped,)
    if result.gate is not None:  # a design the gate would fail is not met: which model, spec and where
        concerns += tuple(result.gate.failures())
    if result.infeasibility is not None:  # every start failed: the tune stopped early, and says so first
        concerns = (result.infeasibility.summary(), *concerns)
    return replace(
        result, evaluation=evaluation, schedule=schedule, robustness=box, concerns=concerns, smallest_margin=thinnest
    )


def _impossible(spec: Spec, proved: Infeasibility) -> TuneResult:
    """The result of a tune the bound stopped: the spec's gains (else the convex design)
    evaluated, ``infeasible``, the bound's reasons as its concerns."""
    gains = dict(spec.controller.gains) if spec.controller.gains is not None else convex_initial_design(spec)
    return TuneResult(
        gains=gains,
        evaluation=grid_evaluation(spec, [max(spec.operating.speeds_kmh)], [gains]),
        status=Status(Outcome.INFEASIBLE, False),
        objective=math.inf,
        violation=math.inf,
        iterations=0,
        solve_time_s=0.0,
        starts=(),
        concerns=tuple(f"physically impossible: {need.describe(spec)}" for need in proved.needs),
        physical=True,
        infeasibility=proved,
    )


class _StoppedError(Exception):
    """The time limit came before a stage: the run ends with what it has."""


class _InfeasibleError(Exception):
    """Every start failed where no later stage can do better: the run ends with what it has."""


def _trials(where: str, records: Sequence[StartRecord], speed_kmh: float | None = None) -> StartTrials:
    best = records[best_record(records)]
    return StartTrials(
        where,
        tuple(record.name for record in records),
        tuple(record.ipopt_status for record in records),
        tuple(record.violation for record in records),
        dict(best.gains),
        speed_kmh,
    )


def _every_start_failed(groups: Sequence[tuple[str, float | None, Sequence[StartRecord]]]) -> Infeasibility | None:
    """The :data:`~tuner.design.feasibility.EVERY_START` infeasibility of the problems
    (``where``, speed, their starts' records) none of whose starts was verified, or None
    when each has a verified start. A start the time limit cut short proves nothing: a
    problem with one counts as not failed."""
    failed = [
        _trials(where, records, speed)
        for where, speed, records in groups
        if records
        and not any(record.passed for record in records)
        and not any(record.ipopt_status == "Maximum_WallTime_Exceeded" for record in records)
    ]
    return Infeasibility(EVERY_START, trials=tuple(failed)) if failed else None


def _alone(speeds_kmh: Sequence[float], records: Sequence[StartRecord]) -> list[tuple[str, float, list[StartRecord]]]:
    """The breakpoint chain's records by breakpoint (:func:`breakpoint_chain` names them)."""
    return [
        (f"{speed:g} km/h alone", speed, [r for r in records if r.name.startswith(f"{speed:g} km/h alone from ")])
        for speed in speeds_kmh
    ]


def _tune(spec: Spec, events: ProgressCallback | None) -> TuneResult:
    run = _Tuning(spec, events)
    try:
        if run.scheduled:
            run.breakpoints_and_schedule()
        else:
            run.one_gain_set()
        run.box_search()
        if run.scheduled:
            run.verification()
    except _StoppedError:
        run.stopped = run.stage
        run.progress(f"time limit ({spec.solver.time_limit_s:g} s) reached before {run.stage}")
    except _InfeasibleError:
        pass
    return run.result()


class _Tuning:
    """The state :func:`_tune` carries from stage to stage: the scenario set, the answer
    chosen so far and its figures, every start's record, the schedule and the box, and
    why the run stopped early (the time limit, or every start failed)."""

    def __init__(self, spec: Spec, events: ProgressCallback | None):
        self.spec, self.events = spec, events
        self.clock = time.perf_counter()
        self.models = design_models(spec)
        self.scheduled = spec.operating.schedule_step_kmh is not None
        self.records: list[StartRecord] = []
        self.stage = "the one gain set over the grid"
        self.progress = saying(events, STAGES["single"])
        grid = ScenarioSet.of_spec(spec)
        if not self.scheduled:  # with a schedule, the one gain set is a start: the nominal plant serves
            grid = grid.with_models(self.models[1:], grid.speeds_kmh())
        self.scenarios = grid
        self.chosen: StartRecord | None = None
        self.single: StartRecord | None = None
        self.judged: Sequence[Evaluation] | None = None  # the figures of chosen, as its start judged them
        self.schedule: Schedule | None = None
        self.box: BoxRecord | None = None
        self.stopped: str | None = None
        self.infeasibility: Infeasibility | None = None

    def begin(self, name: str, key: str) -> None:
        """Enter a stage (its name for the time limit's message, its progress key)."""
        self.stage, self.progress = name, saying(self.events, STAGES[key])
        if expired():
            raise _StoppedError

    def one_gain_set(self) -> None:
        """Stage 1 without a schedule: the starts over the grid (with the box's corners),
        once more from the least-violating answer; an early stop when every start failed."""
        spec, grid = self.spec, self.scenarios
        self.begin("the one gain set over the grid", "single")
        outcomes = run_starts(spec, grid, spec_starts(spec), self.progress)
        self._choose(outcomes)
        if self.chosen is not None and not self.chosen.passed:
            # once more from the least-violating answer: a start nearer the answer
            self.begin("the one gain set from its least-violating answer", "single")
            outcomes += run_starts(spec, grid, [("least-violating", self.chosen.breakpoints)], self.progress)
            self._choose(outcomes)
        if self.chosen is None or self.chosen.passed:
            return
        self.infeasibility = _every_start_failed([("the grid", None, self.records)])
        if self.infeasibility is None:
            return
        self.progress(
            self.infeasibility.summary()
        )  # the highest feasible speeds and the gate's models are not searched
        if spec.robustness is not None and spec.robustness.tune == "worst_case":
            from tuner.design.robust import hold_box

            # the box searched once, not re-solved: the diagnosis names its worst plant
            self.begin("the box search", "box")
            self.scenarios, self.chosen, self.box, extra = hold_box(
                spec, grid, self.chosen, self.progress, self.judged, resolve=False
            )
            self.records += extra
        raise _InfeasibleError

    def _choose(self, outcomes) -> None:
        self.records = [record for record, _ in outcomes]
        self.chosen, self.judged = outcomes[best_record(self.records)]
        self.single = self.chosen

    def breakpoints_and_schedule(self) -> None:
        """Stages 1 and 2 with a schedule: each breakpoint alone (an early stop when one
        fails from every start), then the schedule NLP from their answers."""
        spec = self.spec
        self.begin("the breakpoint chain", "breakpoints")
        self.scenarios = ScenarioSet.schedule_of_spec(spec).with_models(self.models[1:])
        breakpoints = self.scenarios.breakpoints_kmh
        chain, chained = breakpoint_chain(spec, self.scenarios, None, self.progress)
        self.records += chained
        self.infeasibility = _every_start_failed(_alone(breakpoints, chained))
        if self.infeasibility is not None:  # a breakpoint alone cannot: neither can the schedule there
            self.progress(self.infeasibility.summary())
            violation = max(r.violation for r in chained)
            self.chosen = StartRecord("the breakpoints alone", chain, math.inf, violation, False, 0, "not run")
            raise _InfeasibleError
        self.begin("the schedule", "schedule")
        self.progress(f"schedule: {len(breakpoints)} breakpoints as NLP variables, with the box's corners")
        outcomes = run_starts(spec, self.scenarios, [("breakpoints", chain)], self.progress, restarts=False)
        if not outcomes[0][0].passed and len(breakpoints) > 2:
            # the two chains met in different basins, and the schedule between them leaves the
            # specs: once more from one chain down from the highest breakpoint, every neighbour
            # started from the one above it
            self.begin("the breakpoint chain from the highest breakpoint", "breakpoints")
            chain, chained = breakpoint_chain(spec, self.scenarios, None, self.progress, single=True)
            self.records += chained
            self.begin("the schedule from the one chain", "schedule")
            outcomes += run_starts(spec, self.scenarios, [("one chain", chain)], self.progress, restarts=False)
        self.records += [record for record, _ in outcomes]
        self.chosen, self.judged = outcomes[best_record([record for record, _ in outcomes])]

    def box_search(self, name: str = "the box search", resolve: bool = True) -> None:
        """Stage 3 with a worst-case box: the worst plants join the set until none
        violates a gated spec (``resolve`` False: searched once, not re-solved)."""
        if self.spec.robustness is None or self.spec.robustness.tune != "worst_case":
            return
        from tuner.design.robust import hold_box

        assert self.chosen is not None  # the one gain set or the schedule was tuned
        self.begin(name, "box")
        judged = self.judged if resolve else None
        self.scenarios, self.chosen, self.box, extra = hold_box(
            self.spec, self.scenarios, self.chosen, self.progress, judged, resolve=resolve
        )
        self.records += extra
        self.judged = None

    def verification(self) -> None:
        """The schedule verified densely and refined; after breakpoints were added, the
        box searched again on the refined schedule and, if that re-solved, verified again."""
        self._refine("the schedule's verification")
        schedule = self.schedule
        assert schedule is not None  # just refined
        if (
            self.box is None
            or not schedule.added_kmh
            or not set(schedule.added_kmh) <= set(self.scenarios.breakpoints_kmh)
        ):
            return
        before = len(self.records)
        # a refinement that stopped cannot hold the schedule: the box is searched, not re-solved
        self.box_search("the box search on the refined schedule", resolve=schedule.stopped is None)
        if len(self.records) > before:
            self._refine("the schedule's verification after the box search")

    def _refine(self, name: str) -> None:
        assert self.chosen is not None  # the schedule was tuned
        self.begin(name, "verification")
        self.scenarios, self.chosen, self.schedule, extra = refine_schedule(
            self.spec, self.scenarios, self.chosen, self.progress
        )
        self.records += extra

    def _settle(self) -> StartRecord:
        """The answer once the stages ended (or stopped): a start the time limit cut short
        names the limit; with no start ended, the spec's gains (else the convex design);
        a schedule always verified; the one gain set as a constant schedule when better."""
        spec, records, schedule = self.spec, self.records, self.schedule
        cut_short = any(record.ipopt_status == "Maximum_WallTime_Exceeded" for record in records)
        cut_short |= schedule is not None and not schedule.passed and expired()  # refinement stopped by the budget
        if self.stopped is None and cut_short:
            # every stage began in time, but the budget cut a start short: the search asked for
            # did not run to its end, so the answer is the best so far and the limit is named
            self.stopped = f"the end of {self.stage}"
            self.progress(f"time limit ({spec.solver.time_limit_s:g} s) reached before {self.stopped}")
        chosen = self.chosen
        if chosen is None:  # stopped before any start ended: the spec's gains, or the convex design
            gains = dict(spec.controller.gains) if spec.controller.gains is not None else convex_initial_design(spec)
            chosen = StartRecord("no start ended", (gains,), math.inf, math.inf, False, 0, "not run")
            self.scenarios = ScenarioSet.of_spec(spec)
        scenarios = self.scenarios
        if len(chosen.breakpoints) != len(scenarios.breakpoints_kmh):
            scenarios = ScenarioSet((scenarios.breakpoints_kmh[-1],), scenarios.points, scenarios.curves)
        if self.scheduled and schedule is None and len(chosen.breakpoints) == len(scenarios.breakpoints_kmh):
            rows = schedule_rows(scenarios.breakpoints_kmh, chosen.breakpoints)
            verdicts = verify_schedule(spec, rows, scenarios.models(), spec.operating.schedule_verify)
            schedule = Schedule(rows, tuple(verdicts), (), spec.operating.schedule_between)
        single = self.single
        if schedule is not None and single is not None and single.passed and single.objective < chosen.objective:
            # the one gain set as a constant schedule, when it holds at every verified speed
            # and plant, is the better schedule: the schedule contains it
            speeds = ScenarioSet.schedule_of_spec(spec).breakpoints_kmh
            rows = schedule_rows(speeds, [single.gains] * len(speeds))
            verdicts = verify_schedule(spec, rows, scenarios.models(), spec.operating.schedule_verify)
            if all(verdict.passed for verdict in verdicts):
                schedule = Schedule(rows, tuple(verdicts), (), spec.operating.schedule_between)
                constant = tuple(dict(single.gains) for _ in rows)
                chosen = replace(single, name="grid-answer as a schedule", breakpoints=constant)
                scenarios = ScenarioSet(speeds, scenarios.points, scenarios.curves)
        self.scenarios, self.schedule = scenarios, schedule
        return chosen

    def result(self) -> TuneResult:
        """The tune's answer, its outcome and figures."""
        spec = self.spec
        chosen = self._settle()
        schedule, box = self.schedule, self.box
        evaluation = grid_evaluation(spec, self.scenarios.breakpoints_kmh, chosen.breakpoints)
        verified = chosen.passed and (schedule is None or schedule.passed) and (box is None or box.held)
        if self.stopped is not None:
            outcome, verified = Outcome.TIME_LIMIT, False
        elif self.infeasibility is not None:
            outcome, verified = Outcome.INFEASIBLE, False
        else:
            outcome = ipopt_outcome(chosen.ipopt_status) if chosen.ipopt_status != "not run" else Outcome.FAILED
        gains = chosen.gains if schedule is None else interpolate(schedule.rows, max(spec.operating.speeds_kmh))
        highest = {}
        # a spec the bound proves impossible has no speed to search; a grid no start met does
        searched = self.infeasibility is None or self.infeasibility.kind == EVERY_START
        if not verified and not self.scheduled and self.stopped is None and searched:
            highest = highest_speeds(spec, chosen.gains, saying(self.events, STAGES["highest"]))
        return TuneResult(
            gains=gains,
            evaluation=evaluation,
            status=Status(outcome, verified),
            objective=chosen.objective,
            violation=chosen.violation,
            iterations=sum(record.iterations for record in self.records),
            solve_time_s=time.perf_counter() - self.clock,
            starts=tuple(self.records),
            highest_speeds_kmh=highest,
            schedule=schedule,
            robustness=box,
            stopped=self.stopped,
            infeasibility=self.infeasibility,
        )


class SpeedDiagnosis:
    """Whether one speed alone can meet every spec, with the proving (or least-violating) gains.

    ``ended``: ``"ran"`` when its runs ended on their own; ``"cut"`` when the time limit
    stopped one (an infeasible answer is then the best found, not a proof);
    ``"not tried"`` when the limit had run out before it began."""

    def __init__(self, speed_kmh: float, feasible: bool, gains: dict[str, float], violation: float, ended: str = "ran"):
        self.speed_kmh, self.feasible, self.gains, self.violation = speed_kmh, feasible, gains, violation
        self.ended = ended

    def describe(self) -> str:
        """``feasible``, ``infeasible``, ``not tried (time limit)`` or ``infeasible so far (time limit)``."""
        if self.feasible:
            return "feasible"
        return {"not tried": "not tried (time limit)", "cut": "infeasible so far (time limit)"}.get(
            self.ended, "infeasible"
        )


def gains_text(gains: dict[str, float]) -> str:
    """``kp1 = 2.2952..., ...``: every gain in the shortest text that reads back to it
    exactly, so gains printed as proof are the gains that were verified."""
    return ", ".join(f"{key} = {float(value)!r}" for key, value in gains.items())


def proof_holds(spec: Spec, speed_kmh: float, gains: dict[str, float]) -> bool:
    """Whether ``gains`` meet every spec at one speed (every curve, nominal plant) by the
    figures code, with the margin ``specs.min_margin_pct`` asks, and no other reason
    (:func:`tuner.spec.trust.trust_reasons`) to doubt it."""
    evaluation = evaluate_set(spec, ScenarioSet.of_spec(spec, [speed_kmh]), [gains])[0]
    if not evaluation.passed:
        return False
    labelled = [(f"{speed_kmh:g} km/h", point, None) for point in evaluation.points]
    infinite = infinite_bandwidths((f"{speed_kmh:g} km/h", point) for point in evaluation.points)
    return not trust_reasons(spec, [gains], thinnest_margin(spec, labelled), infinite)


def diagnose(spec: Spec, result: TuneResult, progress: ProgressCallback | None = None) -> list[SpeedDiagnosis]:
    """Per speed (see :func:`_diagnose`), on the tune's executor; nothing after the
    lower bound stopped the tune (its reasons are the diagnosis); after an early stop on the
    breakpoints alone, their own answers (:func:`_alone_answers`). ``progress``:
    :class:`~tuner.core.progress.Progress` events of the stage ``STAGES["diagnosis"]``."""
    if result.physical:
        return []
    found = _alone_answers(result)
    if found is None:
        design = backed_off(spec)
        with time_budget(spec.solver.time_limit_s), tune_executor(design):
            found = _diagnose(design, result, saying(progress, STAGES["diagnosis"]))
    for speed in found:  # the proof as printed, verified again against the spec's own limits
        if speed.feasible:
            text = gains_text(speed.gains)
            printed = {key: float(value) for key, value in re.findall(r"(\w+) = ([^,\s]+)", text)}
            if not proof_holds(spec, speed.speed_kmh, printed):
                speed.feasible, speed.violation = False, max(speed.violation, 0.0)
    return found


def _alone_answers(result: TuneResult) -> list[SpeedDiagnosis] | None:
    """Per breakpoint, the breakpoint chain's own answer when the tune stopped after it
    (every start of a breakpoint failed): the chain tuned each breakpoint alone from the
    starts :func:`_diagnose` would try again. None for any other result."""
    infeasibility = result.infeasibility
    if infeasibility is None or infeasibility.kind != EVERY_START or result.schedule is None:
        return None
    failed = {trial.speed_kmh: trial for trial in infeasibility.trials}
    answers = []
    for row, gains in zip(result.schedule.rows, _chain_gains(result), strict=True):
        speed = row["speed_kmh"]
        trial = failed.get(speed)
        if trial is not None:
            answers.append(SpeedDiagnosis(speed, False, trial.gains, trial.least_violation))
        else:
            records = [r for r in result.starts if r.name.startswith(f"{speed:g} km/h alone from ") and r.passed]
            violation = min((r.violation for r in records), default=0.0)
            answers.append(SpeedDiagnosis(speed, bool(records), gains, violation))
    return answers


def _chain_gains(result: TuneResult) -> list[dict[str, float]]:
    return [{key: row[key] for key in result.gains} for row in result.schedule.rows]


def _diagnose(spec: Spec, result: TuneResult, progress: Callable[..., None]) -> list[SpeedDiagnosis]:
    """Per speed (the schedule's breakpoints, else the grid's): whether that speed alone
    can meet every spec, from the design's gains there and the spec's gains (the
    design's alone when the grid failed from every start, the spec's gains among them);
    the least violation otherwise."""
    rows = result.schedule.rows if result.schedule is not None else schedule_rows([0.0], [result.gains])
    speeds = [row["speed_kmh"] for row in rows] if result.schedule is not None else spec.operating.speeds_kmh
    tasks = []
    for speed in speeds:
        starts = [interpolate(rows, speed)]
        if spec.controller.gains is not None and result.infeasibility is None:
            # a grid that failed from every start (the spec's gains among them) is tried once a speed
            starts.append(dict(spec.controller.gains))
        tasks.append((spec, speed, starts, deadline()))
    if expired():  # the tune used the whole budget: nothing is tried, each speed says so
        return [SpeedDiagnosis(speed, False, interpolate(rows, speed), math.inf, "not tried") for speed in speeds]
    progress(f"diagnosis: can each of {len(speeds)} speeds alone meet every spec?")
    with tune_executor(spec) as executor:
        answers = executor.starmap(speed_alone, tasks, chunk_size=1, label="diagnosis")
    return [
        SpeedDiagnosis(speed, feasible, gains, violation if math.isfinite(violation) else math.inf, ended)
        for speed, (feasible, gains, violation, ended) in zip(speeds, answers, strict=True)
    ]

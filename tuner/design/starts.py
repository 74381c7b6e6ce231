"""The starts of a tune on the executor, and the per-speed feasibility searches.

:func:`run_starts` runs every start of a scenario set on the tune's executor
(:func:`tune_executor`: local processes or a Dask cluster, one for the whole run), a
verified answer's restarts off the bounds queued as soon as the starts before it are
done; each task builds its NLP from the spec and the scenario set once per process.
When no design meets the specs, :func:`highest_speeds` and :func:`speed_alone` say how
far each curve, or each speed alone, can be met.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from contextlib import contextmanager
from dataclasses import replace

from tuner.design.result import StartRecord
from tuner.design.solve import Breakpoints, StartProblems, run_start
from tuner.model.evaluate import evaluate
from tuner.model.scenarios import ScenarioSet
from tuner.runtime.deadline import deadline
from tuner.runtime.executor import Executor, active_executor, current_settings, open_executor
from tuner.spec.schema import Curve, Spec
from tuner.spec.verdicts import Evaluation

__all__ = ["tune_executor", "run_starts", "best_record", "highest_speeds", "speed_alone", "breakpoint_alone"]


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
    scenarios = ScenarioSet.of_spec(spec, [speed_kmh], [curve])
    record, _ = run_start(spec, StartProblems(spec, scenarios), "speed-search", (start,), deadline())
    if not record.passed:
        return None
    proofs.append(record.gains)
    return record.gains


def highest_speeds(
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


def speed_alone(
    spec: Spec, speed_kmh: float, starts: Sequence[dict[str, float]], until: float | None = None
) -> tuple[bool, dict[str, float], float, str]:
    """Whether one speed alone (every curve) can meet every spec: ``(feasible, gains,
    violation, ended)``, the proving gains or the least-violating ones found from
    ``starts`` (never worse than the best start itself), no IPOPT run past ``until``.
    ``ended``: ``"ran"`` when the runs ended on their own, ``"cut"`` when the time limit
    stopped one, ``"not tried"`` when it had run out before any iteration."""
    scenarios = ScenarioSet.of_spec(spec, [speed_kmh])
    problems = StartProblems(spec, scenarios)
    best: tuple[bool, dict[str, float], float] | None = None
    ended = "ran"
    for index, gains in enumerate(starts):
        record, _ = run_start(spec, problems, f"speed-{index}", (gains,), until)
        if record.passed:
            return True, record.gains, record.violation, "ran"
        if record.ipopt_status == "Maximum_WallTime_Exceeded":
            ended = "not tried" if record.iterations == 0 and ended != "cut" else "cut"
        if best is None or record.violation < best[2]:
            best = (False, record.gains, record.violation)
    assert best is not None  # starts holds at least the design's own gains
    return (*best, ended)


_PROCESS_PROBLEMS: dict[str, StartProblems] = {}  # a worker's problem data, by the spec's and the set's content
_BOUND_STEP_DECADES = 1.0  # a bound restart moves the gain this far inside its bounds
_ON_BOUND = 1e-4  # relative distance (in log) from a bound at which a gain counts as on it


def _problems_of(spec: Spec, scenarios: ScenarioSet) -> StartProblems:
    """This process's NLPs of a spec and scenario set (each task unpickles its own copy
    of both: keyed by content)."""
    key = spec.model_dump_json() + repr(scenarios)
    if key not in _PROCESS_PROBLEMS:
        _PROCESS_PROBLEMS.clear()  # one run_starts, one key: an earlier round's NLPs are done with
        _PROCESS_PROBLEMS[key] = StartProblems(spec, scenarios)
    return _PROCESS_PROBLEMS[key]


def _start_in_process(
    spec: Spec, scenarios: ScenarioSet, start: tuple[str, Breakpoints | None], until: float | None
) -> tuple[StartRecord, list[Evaluation]]:
    """One start in a worker process, reusing that process's problem data across its
    starts; no IPOPT run past ``until``."""
    return run_start(spec, _problems_of(spec, scenarios), *start, until)


def breakpoint_alone(
    spec: Spec, scenarios: ScenarioSet, starts: Sequence[tuple[str, Breakpoints | None]], until: float | None
) -> list[StartRecord]:
    """One breakpoint tuned alone (a task: ``scenarios`` holds that one speed): its
    ``starts`` one at a time, until one is verified; every record, in the order run. A
    poor start (such as the paper's untuned gains) can cost IPOPT its whole iteration
    limit, so a start runs only when those before it failed. No IPOPT run past ``until``."""
    problems = _problems_of(spec, scenarios)
    records = []
    for start in starts:
        record, _ = run_start(spec, problems, *start, until)
        records.append(record)
        if record.passed:
            break
    return records


def _bound_restarts(spec: Spec, breakpoints: Breakpoints) -> list[tuple[str, Breakpoints]]:
    """One start per gain on a bound at some breakpoint: ``breakpoints`` with that gain
    moved :data:`_BOUND_STEP_DECADES` inside wherever it is on the bound, the rest kept."""
    restarts = []
    for key, (low, high) in spec.gain_bounds().items():
        span = math.log(high / low)
        moved_any, moved = False, []
        for gains in breakpoints:
            value = gains[key]
            if math.log(value / low) <= _ON_BOUND * span:
                moved.append({**gains, key: min(low * 10**_BOUND_STEP_DECADES, high)})
                moved_any = True
            elif math.log(high / value) <= _ON_BOUND * span:
                moved.append({**gains, key: max(high / 10**_BOUND_STEP_DECADES, low)})
                moved_any = True
            else:
                moved.append(dict(gains))
        if moved_any:
            restarts.append((f"off-bound-{key}", tuple(moved)))
    return restarts


def best_record(records: Sequence[StartRecord]) -> int:
    """Index of the best verified record, or of the least violating when none passed."""
    passed = [i for i, record in enumerate(records) if record.passed]
    if passed:
        return min(passed, key=lambda i: records[i].objective)
    return min(range(len(records)), key=lambda i: records[i].violation)


_SAME_OBJECTIVE = 1e-4  # an answer must beat the best so far by this much to be restarted from


@contextmanager
def tune_executor(spec: Spec) -> Iterator[Executor]:
    """The executor of a tune's fan-outs: the one the tune shares (see
    :func:`tuner.design.pipeline.tune`), else a new shared one of ``solver.workers`` local
    processes, or of the configured Dask cluster (:func:`tuner.runtime.executor.configure`)."""
    active = active_executor()
    if active is not None:
        yield active
        return
    with open_executor(replace(current_settings(), workers=spec.solver.workers), share=True) as executor:
        yield executor


def run_starts(
    spec: Spec,
    scenarios: ScenarioSet,
    starts: Sequence[tuple[str, Breakpoints | None]],
    progress: Callable[[str], None],
    *,
    restarts: bool = True,
) -> list[tuple[StartRecord, list[Evaluation]]]:
    """Every start, then the bound restarts (``solver.bound_restarts``) of each verified
    answer better than those of the starts before it. A start's restarts are queued as
    soon as it and the starts before it are done, so they overlap the starts still
    running; the set of runs, and so the answer, does not depend on which process
    finishes first.

    The starts run on :mod:`tuner.runtime.executor` (the tune's shared executor: local
    processes, ``solver.workers`` of them, or a Dask cluster); each task rebuilds its
    NLP from the spec and the scenario set, once per process (:func:`_start_in_process`).
    """
    with tune_executor(spec) as executor:
        progress(f"{len(starts)} starts over {len(scenarios.points)} operating points ({executor.description})")
        bar = executor.tracker("starts", len(starts))
        try:

            def submit(start: tuple[str, Breakpoints | None]) -> Future:
                return executor.submit(_start_in_process, spec, scenarios, start, deadline())

            first_round = [submit(start) for start in starts]
            queued_restarts: list[Future] = []
            pending, examined, best = set(first_round), 0, math.inf
            while pending:
                done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                bar.advance(len(done))
                while examined < len(first_round) and first_round[examined].done():
                    record, _ = executor.value(first_round[examined])
                    examined += 1
                    if not (restarts and spec.solver.bound_restarts and record.passed):
                        continue
                    if record.objective >= best * (1 - _SAME_OBJECTIVE):
                        continue  # no better than an answer already restarted from
                    best = record.objective
                    more = _bound_restarts(spec, record.breakpoints)
                    if more:
                        progress(f"{len(more)} restarts off the bounds of the {record.name} answer")
                    bar.grow(len(more))
                    queued = [submit(start) for start in more]
                    queued_restarts += queued
                    pending |= set(queued)
            return executor.collect(first_round + queued_restarts)
        finally:
            bar.close()

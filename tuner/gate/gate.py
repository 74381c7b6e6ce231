"""``tuner check SPEC DIR``: re-verify a results directory independently (docs/results.md).

The gains in ``DIR/gains.yaml`` are judged against the spec by a second
implementation of the loop that shares no code with :mod:`tuner.model.loop` and no CasADi:
time-domain figures and overshoot from :func:`tuner.gate.simulate.simulate_runs`
(continuous plant, fixed-step Runge-Kutta, controller as difference equations; the
runs of many points at once, :mod:`tuner.gate.integrate`), frequency figures from
:func:`tuner.gate.linear.frequency_figures` (python-control), stability from the
eigenvalues of the closed loop assembled with python-control (:mod:`tuner.gate.linear`);
the points are judged in :mod:`tuner.gate.points`. The controller's
blocks are the continuous PI blocks and feed-forward filter sampled by python-control
(:func:`tuner.gate.simulate.sampled_block`), not the design model's mapping. Only the
pass/fail rules and margins are shared with ``tuner analyze``:
:func:`tuner.spec.verdicts.spec_checks` and :func:`tuner.spec.verdicts.spec_margins`, which
compare numbers with the spec's limits and compute nothing else. Importing this
module loads neither CasADi nor :mod:`tuner.model.loop`, :mod:`tuner.model.evaluate` or
:mod:`tuner.design.problem` (tests/gate/test_gate.py asserts it).

A run is reported unstable only when instability is detected: a closed-loop
eigenvalue on or outside the unit circle, or a simulation stopped because its
reading or stroke grew beyond 1 m or a state stopped being finite. Any other error
propagates as the error it is.

Gains outside the spec's ``bounds`` fail the check, each named on its own line, and
so does a figure of ``DIR/figures.json`` that the nominal model does not reproduce
within 1% (:mod:`tuner.gate.findings`).

Models, each checked at every grid point and reported separately:

``nominal``
    The design model's physics: linear sensor (eq. 2), no limits, the spec's
    tau, the design speed, the spec's disturbance mode, no noise.
``harsh``
    Nonlinear sensor (eq. 1, with the gauge) on the exact chord geometry of the
    spec's track, the exported controller's own stroke and stroke-rate limits on its
    command with their anti-windup (docs/model.md) when the spec gives limits, and
    ``robustness.sensor_noise_mm`` of white noise on every sampled reading (seeded
    by ``robustness.noise_seed``) when the spec has a ``robustness`` section.
``perturbed``
    For every corner of ``robustness``'s box, ``tau_scale x speed_scale x
    lever_scale x sensor_offset_scale`` (each interval's two ends, a point interval
    once): the harsh model with the plant's actuator tau, lever L and sensor offset D
    scaled (the feed-forward keeps the spec's tau and L) and the tram driving at the
    scaled speed; the gains are those of the design speed (the scheduler's speed
    reading is off by the same factor). Frequency figures and overshoot are taken on
    the scaled plant at the scaled speed. Without a ``robustness`` section there are
    no perturbed models, and the harsh one has no noise.

Overshoot, bandwidths, Ms and noise gain are small-signal figures of the linear
loop: the harsh model shares the nominal one's, a perturbed model has its own. The
steady-state error is not recomputed (no spec gates it). A saturating model runs the
controller's limits, as the vehicle does; the actuator clips nothing. A stroke or
stroke-rate spec that gates the model is judged on the command before the limit
(saturation under a gated spec fails): the stroke figure is the peak of the command
before the limits, so a command the stroke limit cut exceeds the limit; the stroke-rate
figure stays the actuator's rate, and a command the rate limit cut fails the spec
("cut"), its margin the change a period over ``Ts`` it asked for against the limit. A
limit that does not gate the model and cut the command is reported at the limit and
marked saturated. A run that no limit cut has exactly the unlimited run's figures.

With a non-empty ``schedule:`` in ``gains.yaml``, the gains at a speed are the
schedule's, linearly interpolated per key between breakpoints and clamped beyond
them, as the exported controller does (:mod:`tuner.gate.schedule`). The speeds
checked are not the design's (:func:`tuner.gate.schedule.check_speeds`): the grid's
and the breakpoints, the midpoint between each two consecutive speeds at which the
schedule NLP holds its specs, and seeded random speeds over the operating range (the
seed is in the output). Every spec is judged at each of them.

Exit codes. 0: every gating spec (all but ``lateral_target``) holds at every point of
every model. 1: a spec falls short somewhere (a table per model says where and by
how much), or the results are stale. Stale results are reported as a failure, not
as bad input (docs/results.md: a stale spec *fails* the check), so
:func:`tuner.cli.check.run_check` catches the :class:`~tuner.core.errors.StaleResultError`
that :func:`tuner.results.gains.verify_provenance` raises, prints its one line on
stderr and returns 1. A missing or invalid gains file
(:class:`~tuner.core.errors.GainsError`) or spec (:class:`~tuner.core.errors.SpecError`) is
bad input: exit 2, through the CLI.
"""

from __future__ import annotations

import itertools

from tuner.gate.points import (
    CheckedPoint,
    CheckModel,
    ModelResult,
    PointTask,
    check_models,
    check_points,
)
from tuner.gate.schedule import CheckSpeeds, check_speeds, scheduled_gains
from tuner.results.gains import GainsRecord
from tuner.runtime.executor import open_executor
from tuner.spec.schema import Spec

__all__ = ["gains_at", "speeds_checked", "check_model", "check_all"]


def gains_at(record: GainsRecord, speed_kmh: float) -> dict[str, float]:
    """The gains at a speed (km/h): the schedule's, interpolated and clamped as the
    exported controller does (:func:`tuner.gate.schedule.scheduled_gains`), else ``gains:``."""
    if not record.schedule:
        return dict(record.gains)
    gains = scheduled_gains(record.schedule, speed_kmh)
    return {key: float(gains[key]) for key in record.gains}


def speeds_checked(spec: Spec, record: GainsRecord) -> CheckSpeeds:
    """The speeds the gate checks ``record`` at (:func:`tuner.gate.schedule.check_speeds`):
    the grid, the breakpoints, midpoints between the design's speeds and seeded random ones."""
    return check_speeds(spec, [row["speed_kmh"] for row in record.schedule])


def _speeds(spec: Spec, record: GainsRecord) -> list[float]:
    return list(speeds_checked(spec, record).speeds)


def check_model(spec: Spec, model: CheckModel, record: GainsRecord) -> ModelResult:
    """Check ``record``'s gains on one model at every speed and curve, in this process,
    every run simulated together (:func:`check_points`)."""
    tasks: list[PointTask] = [(spec, model, gains_at(record, speed), speed, None) for speed in _speeds(spec, record)]
    return ModelResult(model, tuple(point for points in check_points(tasks) for point in points))


def check_all(spec: Spec, record: GainsRecord, models: tuple[CheckModel, ...] | None = None) -> list[ModelResult]:
    """Check ``record``'s gains on every model (default :func:`check_models`) at every speed.

    One task per worker, each every model at every so-many-th speed (long and short
    runs alike in each), whose runs are simulated together (:func:`check_points`): a
    batch's cost is mostly per controller period, so few large batches are fastest.
    The results are in the order of the models, then the speeds, wherever they ran.
    """
    models = check_models(spec) if models is None else models
    speeds = _speeds(spec, record)
    with open_executor() as executor:  # local processes, or Dask with --scheduler (tuner.runtime.executor)
        workers = max(1, min(executor.workers, len(speeds)))
        shares = [list(range(len(speeds)))[part::workers] for part in range(workers)]
        groups: list[list[PointTask]] = [
            [(spec, model, gains_at(record, speeds[at]), speeds[at], None) for at in share for model in models]
            for share in shares
        ]
        answers = executor.map_chunks(_check_groups, groups, 1, label=f"check {spec.name}")
    found = {}
    for share, answer in zip(shares, answers, strict=True):
        for (at, model_index), points in zip(itertools.product(share, range(len(models))), answer, strict=True):
            found[model_index, at] = points
    return [
        ModelResult(model, tuple(point for at in range(len(speeds)) for point in found[index, at]))
        for index, model in enumerate(models)
    ]


def _check_groups(groups: list[list[PointTask]]) -> list[list[list[CheckedPoint]]]:
    """:func:`check_points` of each group (a task of :func:`check_all`)."""
    return [check_points(group) for group in groups]

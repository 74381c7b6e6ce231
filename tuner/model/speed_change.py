"""The design model's evaluation of a speed change through a curve (docs/model.md, speed changes).

A run of ``track.speed_changes`` is the loop of :mod:`tuner.model.loop` stepped period
by period (:attr:`~tuner.model.loop.LoopModel.step`, the one loop every figure
evaluates), each period with

* the plant at the speed of that period's sample instant, and the kinematic integral
  ``integral(V eps) dt`` carried across the period at the period's mean speed (the
  loop's state holds it divided by the speed, so it is rescaled from one period's
  speed to the next; at a constant speed that is no change);
* the controller's gains read from the schedule at the speed measured at the sample
  instant, interpolated as the exported controller does
  (:func:`tuner.results.interpolation.interpolate`); the blocks run in the velocity
  form, so a change of the gains moves no output;
* ``beta`` with the front pivot at the distance the speed profile integrates to
  (:func:`tuner.model.track.build_speed_change`).

Its peaks are set against the constant-speed runs at the entry and at the exit speed,
each with the gains the schedule gives at that speed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from tuner.model.evaluate import design_plant, gain_vector, run_outputs, scenario_inputs
from tuner.model.loop import PLANT_KEYS, loop_model, plant_vector
from tuner.model.track import SpeedChangeScenario, build_scenario, build_speed_change
from tuner.results.interpolation import interpolate
from tuner.spec.schema import Spec, SpeedChange
from tuner.spec.speed_changes import Peaks, SpeedChangeFigures, speed_change_checks

__all__ = ["speed_change_outputs", "speed_change_figures", "evaluate_speed_changes"]

_INTEGRAL = 1  # the loop state's index of integral(eps) dt, the lateral reading's V-term over V (tuner.model.loop)


def speed_change_outputs(
    spec: Spec, schedule: Sequence[Mapping[str, float]], scenario: SpeedChangeScenario
) -> np.ndarray:
    """Outputs ``3 x N`` of a speed change's run from rest: y (m), stroke (m), stroke rate (m/s).

    Parameters
    ----------
    spec
        Vehicle, actuator and controller (the nominal plant; the feed-forward's model exact).
    schedule
        Breakpoint rows ``{speed_kmh, <gain keys>}`` with strictly increasing speeds (km/h);
        one row is a fixed gain set.
    scenario
        The run, sampled (:func:`tuner.model.track.build_speed_change`).
    """
    model = loop_model(spec.controller)
    tau, offset, lever = spec.actuator.time_constant_s, spec.vehicle.sensor_offset_m, spec.vehicle.lever_m
    beta, speeds, means = scenario.beta_rad, scenario.speed_m_s, scenario.mean_speed_m_s
    state, inputs, gains, plant = (
        np.zeros(model.state_size),
        np.zeros(3),
        np.zeros(len(model.gain_keys)),
        np.zeros(len(PLANT_KEYS)),
    )
    following, out = np.zeros(model.state_size), np.zeros(3)
    # the step evaluated on these arrays in place, through a CasADi FunctionBuffer: a call
    # converting its arguments to and from DM costs some thirty times the step itself
    buffer, step = model.step.buffer()
    for index, argument in enumerate((state, inputs, gains, plant)):
        buffer.set_arg(index, memoryview(argument))  # type: ignore[call-arg, arg-type]  # CasADi's stubs: size is optional
    for index, result in enumerate((following, out)):
        buffer.set_res(index, memoryview(result))  # type: ignore[call-arg, arg-type]
    outputs = np.empty((3, scenario.steps))
    for period in range(scenario.steps):
        gains[:] = gain_vector(model, interpolate(schedule, float(scenario.speed_kmh[period])))
        plant[:] = plant_vector(tau, offset, lever, float(speeds[period]))
        inputs[:] = (0.0, beta[period], beta[period + 1])
        step()
        outputs[:, period] = out
        # integral(V eps) dt = V_k x1 at the instant; over the period it grows by the mean
        # speed times the integral of eps the step added, and is held over the next speed
        carried = speeds[period] * state[_INTEGRAL] + means[period] * (following[_INTEGRAL] - state[_INTEGRAL])
        state[:] = following
        state[_INTEGRAL] = carried / speeds[period + 1]
    return outputs


def _peaks(outputs: np.ndarray) -> Peaks:
    values = [1e3 * float(np.max(np.abs(row))) for row in outputs]
    return Peaks(*(value if math.isfinite(value) else math.inf for value in values))


def _constant_speed_peaks(spec: Spec, schedule, speed_kmh: float, curve) -> Peaks:
    model = loop_model(spec.controller)
    gains = gain_vector(model, interpolate(schedule, speed_kmh))
    plant = design_plant(spec, speed_kmh)
    return _peaks(run_outputs(model, gains, plant, scenario_inputs(build_scenario(spec, speed_kmh, curve))))


def speed_change_figures(
    spec: Spec, schedule: Sequence[Mapping[str, float]], change: SpeedChange
) -> SpeedChangeFigures:
    """The peaks of one speed change's run, of the constant-speed runs at its entry and
    exit speeds, and which of the spec's run limits the speed change meets."""
    scenario = build_speed_change(spec, change)
    run = _peaks(speed_change_outputs(spec, schedule, scenario))
    curve = scenario.curve
    return SpeedChangeFigures(
        change=change,
        radius_m=curve.radius_m,
        angle_deg=curve.angle_deg,
        run=run,
        entry=_constant_speed_peaks(spec, schedule, change.entry_speed_kmh, curve),
        exit=_constant_speed_peaks(spec, schedule, change.exit_speed_kmh, curve),
        checks=speed_change_checks(spec, run),
    )


def evaluate_speed_changes(
    spec: Spec, gains: Mapping[str, float], schedule: Sequence[Mapping[str, float]] = ()
) -> list[SpeedChangeFigures]:
    """:func:`speed_change_figures` of every entry of ``track.speed_changes``, with the
    schedule's gains (``schedule``, breakpoint rows) or, without one, the fixed ``gains``."""
    rows = list(schedule) or [{"speed_kmh": 0.0, **gains}]
    return [speed_change_figures(spec, rows, change) for change in spec.track.speed_changes]

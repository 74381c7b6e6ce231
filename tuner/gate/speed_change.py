"""The gate's own run of a speed change through a curve (docs/model.md, speed changes).

Part of ``tuner check`` (:mod:`tuner.gate`), sharing nothing with the design model's
:mod:`tuner.model.speed_change`. The continuous plant

    dtheta/dt = (u / L - theta) / tau,    dI/dt = V(t) (theta + beta(t)),    y = D (theta + beta) + I

is integrated by classical fourth-order Runge-Kutta, ``substeps`` steps a controller
period, with the speed ``V`` and ``beta`` taken at the integrator's own times (the
start, the middle twice and the end of each step) from the gate's own path
(:class:`tuner.gate.track.SpeedChangePath`) and track (:func:`tuner.gate.track.beta_of_distance`).
Every period the controller reads the gains at the speed measured at the sample
instant from the schedule (:func:`tuner.gate.schedule.scheduled_gains`), samples each
continuous block with python-control (:func:`control.sample_system`, the spec's method)
and runs it as the difference equation of the discrete transfer function, its state
the previous input and output (direct form I), so a change of the gains moves no
output. The nominal plant: the linear sensor (eq. 2), no saturation, no noise.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from tuner.gate.schedule import scheduled_gains
from tuner.gate.simulate import angle_model, difference_equation, require_gains, simulate_run
from tuner.gate.track import SpeedChangePath, beta_of_distance
from tuner.results.gains import GainsRecord
from tuner.spec.schema import Spec, SpeedChange, Structure, Topology
from tuner.spec.speed_changes import Peaks, SpeedChangeFigures, speed_change_checks

__all__ = ["simulate_speed_change", "speed_change_figures", "check_speed_changes"]

_DIVERGED_M = 1.0  # a reading or command beyond 1 m is a loop that has diverged (as tuner.gate.gate)


class _Block:
    """One block in direct form I, from rest; its coefficients may change every period."""

    def __init__(self) -> None:
        self.input = self.output = 0.0

    def update(self, coefficients: tuple[float, float, float], signal: float) -> float:
        b0, b1, a1 = coefficients
        self.output = b0 * signal + b1 * self.input - a1 * self.output
        self.input = signal
        return self.output


class _ScheduledController:
    """The spec's controller with the gains of the measured speed each period:
    ``update(e, beta, theta, speed_kmh) -> u`` (m)."""

    def __init__(self, spec: Spec, rows: Sequence[Mapping[str, float]]):
        self.spec, self.rows = spec, rows
        controller = spec.controller
        self.structure, self.topology = controller.structure, controller.topology
        self.sample_time_s, self.method = controller.sample_time_s, controller.discretization
        self.outer, self.inner, self.feedforward = _Block(), _Block(), _Block()
        # the two-degree-of-freedom cascade: the actuator model's angle (python-control's
        # ZOH of 1 / (L (tau s + 1))) for the feed-forward's strokes, applied d periods late
        self.predicts = controller.predicts_angle
        self.model, self.model_coefficients = _Block(), angle_model(spec)
        self.strokes = [0.0] * controller.delay_samples

    def _coefficients(self, numerator, denominator) -> tuple[float, float, float]:
        return difference_equation(tuple(numerator), tuple(denominator), self.sample_time_s, self.method)

    def update(self, error_m: float, beta_rad: float, theta_rad: float, speed_kmh: float) -> float:
        gains = scheduled_gains(self.rows, speed_kmh)
        require_gains(self.spec, gains)
        integrator = (1.0, 0.0)
        shaped = 0.0
        if self.structure is not Structure.PII:
            if self.topology is Topology.CASCADE and not self.predicts:
                numerator: tuple[float, ...] = (-1.0,)
            else:  # eq. 17 with the spec's actuator model
                lever, tau = self.spec.vehicle.lever_m, self.spec.actuator.time_constant_s
                numerator = (-lever * tau, -lever)
            shaped = self.feedforward.update(self._coefficients(numerator, (gains["tau_f_s"], 1.0)), beta_rad)
        if self.structure is Structure.F_PI:
            return self.outer.update(self._coefficients((gains["kp"], gains["ki"]), integrator), error_m) + shaped
        first = self.outer.update(self._coefficients((gains["kp1"], gains["ki1"]), integrator), error_m)
        second = self._coefficients((gains["kp2"], gains["ki2"]), integrator)
        if self.predicts:
            self.strokes.append(shaped)
            predicted = self.model.update(self.model_coefficients, self.strokes.pop(0))
            return self.inner.update(second, first + predicted - theta_rad) + shaped
        if self.topology is Topology.CASCADE:
            return self.inner.update(second, first + shaped - theta_rad)
        return self.inner.update(second, first) + shaped


def simulate_speed_change(
    spec: Spec, rows: Sequence[Mapping[str, float]], change: SpeedChange, *, substeps: int = 20
) -> Peaks:
    """The peaks of one speed change's run from rest, on the nominal plant.

    Parameters
    ----------
    spec
        Vehicle, actuator, controller and track.
    rows
        Breakpoint rows ``{speed_kmh, <gain keys>}`` with strictly increasing speeds (km/h);
        one row is a fixed gain set.
    change
        One of ``track.speed_changes``.
    substeps
        Runge-Kutta steps per controller period.

    Returns
    -------
    Peaks
        The largest absolute reading (mm) and applied stroke (mm) on the fine grid and
        stroke rate ``L dtheta/dt`` (mm/s) at its points; infinite if the loop diverged.
    """
    path = SpeedChangePath(spec, change)
    ts, delay = spec.controller.sample_time_s, spec.controller.delay_samples
    tau, lever, offset = spec.actuator.time_constant_s, spec.vehicle.lever_m, spec.vehicle.sensor_offset_m
    periods = math.ceil(path.duration_s / ts)
    step = ts / substeps
    half_times = np.arange(2 * periods * substeps + 1) * (step / 2)
    beta = beta_of_distance(spec, path.curve, path.distance_m(half_times)).tolist()
    speed = path.speed_m_s(half_times).tolist()
    measured_kmh = path.speed_kmh(np.arange(periods) * ts).tolist()
    controller = _ScheduledController(spec, rows)
    theta = integral = 0.0
    pending = [0.0] * delay
    lateral = stroke = rate = 0.0
    for period in range(periods):
        first = 2 * period * substeps
        reading = offset * (theta + beta[first]) + integral
        command = controller.update(-reading, beta[first], theta, measured_kmh[period])
        if not (abs(reading) <= _DIVERGED_M and abs(command) <= _DIVERGED_M):
            return Peaks(math.inf, math.inf, math.inf)
        pending.append(command)
        applied = pending.pop(0)
        stroke = max(stroke, abs(applied))
        for sub in range(substeps):
            half = first + 2 * sub
            lateral = max(lateral, abs(offset * (theta + beta[half]) + integral))
            k1 = (applied / lever - theta) / tau
            rate = max(rate, abs(lever * k1))
            j1 = speed[half] * (theta + beta[half])
            k2 = (applied / lever - (theta + step / 2 * k1)) / tau
            j2 = speed[half + 1] * (theta + step / 2 * k1 + beta[half + 1])
            k3 = (applied / lever - (theta + step / 2 * k2)) / tau
            j3 = speed[half + 1] * (theta + step / 2 * k2 + beta[half + 1])
            k4 = (applied / lever - (theta + step * k3)) / tau
            j4 = speed[half + 2] * (theta + step * k3 + beta[half + 2])
            theta += step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            integral += step / 6 * (j1 + 2 * j2 + 2 * j3 + j4)
    lateral = max(lateral, abs(offset * (theta + beta[-1]) + integral))
    rate = max(rate, abs(applied - lever * theta) / tau)
    return Peaks(1e3 * lateral, 1e3 * stroke, 1e3 * rate)


def _constant_speed_peaks(spec: Spec, rows, speed_kmh: float, curve, substeps: int) -> Peaks:
    run = simulate_run(spec, scheduled_gains(rows, speed_kmh), speed_kmh, curve, substeps=substeps)
    if run.diverged:
        return Peaks(math.inf, math.inf, math.inf)
    return Peaks(run.lateral_peak_mm, run.stroke_peak_mm, run.stroke_rate_peak_mm_s)


def speed_change_figures(
    spec: Spec, rows: Sequence[Mapping[str, float]], change: SpeedChange, *, substeps: int = 20
) -> SpeedChangeFigures:
    """The gate's peaks of one speed change, of the constant-speed runs at its entry and
    exit speeds (:func:`tuner.gate.simulate.simulate_run`, the schedule's gains at each),
    and which of the spec's run limits the speed change meets."""
    curve = spec.track.curves[change.curve]
    run = simulate_speed_change(spec, rows, change, substeps=substeps)
    return SpeedChangeFigures(
        change=change,
        radius_m=curve.radius_m,
        angle_deg=curve.angle_deg,
        run=run,
        entry=_constant_speed_peaks(spec, rows, change.entry_speed_kmh, curve, substeps),
        exit=_constant_speed_peaks(spec, rows, change.exit_speed_kmh, curve, substeps),
        checks=speed_change_checks(spec, run),
    )


def check_speed_changes(spec: Spec, record: GainsRecord, *, substeps: int = 20) -> list[SpeedChangeFigures]:
    """:func:`speed_change_figures` of every entry of ``track.speed_changes`` with the
    gains file's schedule (or its one gain set)."""
    rows = list(record.schedule) or [{"speed_kmh": 0.0, **record.gains}]
    return [speed_change_figures(spec, rows, change, substeps=substeps) for change in spec.track.speed_changes]

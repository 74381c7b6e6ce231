"""The independent check's time-domain loop, many runs at once (docs/model.md).

:mod:`tuner.gate.simulate` turns each requested run into the numbers of a
:class:`LoopRun`; :func:`integrate_runs` steps every run of a batch together, one
numpy array element per run, period by period. A run's arithmetic is the scalar
loop's, operation for operation: the controller's blocks as difference equations
(direct form I, each block's coefficients from python-control), with a limited run's
stroke and rate limits and anti-windup as docs/model.md specifies the exported
controller (steps 3, 6 and 7 of "One period"; :mod:`tuner.gate.controller`), the delay
line, then ``substeps``
classical fourth-order Runge-Kutta steps of the continuous plant

    dtheta/dt = (u / L - theta) / tau,
    dy_int/dt = V (theta + beta)        (V sin(theta + beta) with the nonlinear sensor),

with ``beta`` at the start, the middle (twice) and the end of each step. The actuator
itself does not clip: the limits are the controller's, on its command, as on the
vehicle. Runs share only the loop's shape (:class:`LoopShape`); everything else is the
run's own: its controller coefficients, plant, speed, ``beta`` and noise samples,
sensor, limits, length and divergence limit. A run that diverges stops there (its
arrays end at that sample); a run that has diverged or ended goes on being stepped,
unread, until the batch's longest run ends; and none changes another: no element of
one run's arrays enters another's arithmetic (the limits act through masks, element by
element). A batch of fewer than :data:`BATCH_FROM` runs steps each run on Python
floats instead, through the same loop.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from tuner.gate.controller import Controller
from tuner.gate.loop_run import LoopRun, LoopShape

__all__ = ["BATCH_FROM", "DIVERGENCE_M", "LoopRun", "LoopShape", "Simulation", "integrate_runs"]

DIVERGENCE_M = 1e6
"""Default divergence limit (m): a reading or stroke of 1000 km is growth, not a response."""


@dataclass(frozen=True)
class Simulation:
    """One simulated run on the fine time grid.

    Attributes
    ----------
    times_s : numpy.ndarray
        Fine grid (s), ``substeps`` points per controller period, both ends included.
    y_m : numpy.ndarray
        Lateral sensor reading (m) on the fine grid, without sensor noise.
    stroke_m : numpy.ndarray
        Stroke applied to the actuator (m) from each grid time to the next: the
        controller's limited command, delayed.
    stroke_rate_m_s : numpy.ndarray
        Actuator stroke velocity ``L dtheta/dt`` (m/s) just after each grid time.
    lateral_peak_mm, stroke_peak_mm, stroke_rate_peak_mm_s : float
        Largest absolute value of each array, in mm and mm/s; infinite if diverged.
    command_peak_mm : float
        Largest absolute command before the limits (mm), over the commands applied
        within the run (those of :attr:`stroke_m`); :attr:`stroke_peak_mm` itself when
        no limit cut; infinite if diverged.
    stroke_cut : bool
        The stroke limit cut an applied command (it was the tighter bound on the side cut).
    rate_cut_mm_s : float
        Largest change per period over ``Ts`` (mm/s) that an applied command asked for,
        from the previous limited command, where the rate limit cut it; 0 when it never did.
    diverged : bool
        The run was stopped because a reading, a stroke or a state grew beyond the
        divergence limit or stopped being finite; the arrays end where it stopped.
    """

    times_s: np.ndarray
    y_m: np.ndarray
    stroke_m: np.ndarray
    stroke_rate_m_s: np.ndarray
    lateral_peak_mm: float
    stroke_peak_mm: float
    stroke_rate_peak_mm_s: float
    command_peak_mm: float
    stroke_cut: bool
    rate_cut_mm_s: float
    diverged: bool = False


BATCH_FROM = 10
"""Runs of one shape from which a batch steps on numpy arrays; fewer step one by one on
Python floats, the same arithmetic (tests/gate/test_check_batch.py compares the two). A numpy
call costs about a microsecond whatever its length: measured on specs/t2000.yaml's 50 m
curve at 12 km/h, 5 substeps, one run takes 0.47 s on arrays and 0.067 s on floats,
8 runs 0.67 s against 0.56 s, 32 runs 0.70 s against 2.1 s."""


_PARAMETERS = ("reference_m", "speed_m_s", "tau_s", "lever_m", "offset_m", "step_s", "divergence_m")


class _ArrayPlant:
    """The plant, inputs and limits of every run of a batch, one array element per run;
    ``beta`` and ``noise`` rows are one time (half step, period) of every run."""

    floats = False

    def __init__(self, runs: list[LoopRun], substeps: int):
        count, longest = len(runs), max(run.noise_m.size for run in runs)
        self.beta, self.noise = np.zeros((2 * longest * substeps + 1, count)), np.zeros((longest, count))
        self.measured_beta = np.zeros((longest, count))
        for index, run in enumerate(runs):
            self.beta[: run.half_step_beta_rad.size, index] = run.half_step_beta_rad
            self.noise[: run.noise_m.size, index] = run.noise_m
            self.measured_beta[: run.measured_beta_rad.size, index] = run.measured_beta_rad
        column = {name: np.array([getattr(run, name) for run in runs], float) for name in _PARAMETERS}
        self.reference, self.speed, self.tau, self.lever, self.offset, self.step, self.divergence = (
            column[name] for name in _PARAMETERS
        )
        self.half_gauge = np.array([run.gauge_m for run in runs], float) / 2
        self.stroke_limit = np.array([run.stroke_limit_m for run in runs], float)
        self.sample_time = np.array([run.sample_time_s for run in runs], float)
        self.rate_step = np.array([run.stroke_rate_limit_m_s for run in runs], float) * self.sample_time  # R Ts
        self.limits = bool(np.isfinite(self.stroke_limit).any() or np.isfinite(self.rate_step).any())
        self.nonlinear = np.array([run.nonlinear_sensor for run in runs])
        self.any_nonlinear = bool(self.nonlinear.any())
        self.zero = np.zeros(count)

    def reading(self, theta, integral, beta_rad):
        attack = theta + beta_rad
        linear = self.offset * attack + integral  # eq. 2
        if not self.any_nonlinear:
            return linear
        curved = self.half_gauge * (1 - np.cos(attack)) + self.offset * np.sin(attack) + integral  # eq. 1
        return np.where(self.nonlinear, curved, linear)

    def lateral_rate(self, theta, beta_rad):
        attack = theta + beta_rad
        if self.any_nonlinear:
            attack = np.where(self.nonlinear, np.sin(attack), attack)
        return self.speed * attack

    def angle_rate(self, theta, target):  # target: the stroke over L (rad)
        return (target - theta) / self.tau

    def healthy(self, measured, command, finite) -> bool:
        """Whether every run's reading, command and states are within bounds (its own)."""
        self.within = (np.abs(measured) <= self.divergence) & (np.abs(command) <= self.divergence) & finite
        return bool(self.within.all())


class _FloatPlant:
    """The plant, inputs and limits of one run, as Python floats (the scalar loop's)."""

    floats = True

    def __init__(self, runs: list[LoopRun], substeps: int):
        [run] = runs
        self.beta, self.noise = run.half_step_beta_rad.tolist(), run.noise_m.tolist()
        self.measured_beta = run.measured_beta_rad.tolist()
        self.reference, self.speed, self.tau, self.lever, self.offset, self.step, self.divergence = (
            float(getattr(run, name)) for name in _PARAMETERS
        )
        self.half_gauge = run.gauge_m / 2
        self.stroke_limit, self.sample_time = float(run.stroke_limit_m), float(run.sample_time_s)
        self.rate_step = float(run.stroke_rate_limit_m_s) * self.sample_time  # R Ts
        self.limits = math.isfinite(self.stroke_limit) or math.isfinite(self.rate_step)
        self.nonlinear = run.nonlinear_sensor
        self.zero = 0.0

    def reading(self, theta, integral, beta_rad):
        attack = theta + beta_rad
        if self.nonlinear:  # eq. 1
            return self.half_gauge * (1 - math.cos(attack)) + self.offset * math.sin(attack) + integral
        return self.offset * attack + integral  # eq. 2

    def lateral_rate(self, theta, beta_rad):
        attack = theta + beta_rad
        return self.speed * (math.sin(attack) if self.nonlinear else attack)

    def angle_rate(self, theta, target):
        return (target - theta) / self.tau

    def healthy(self, measured, command, finite) -> bool:
        self.within = abs(measured) <= self.divergence and abs(command) <= self.divergence and finite
        return self.within


def integrate_runs(shape: LoopShape, runs: list[LoopRun]) -> list[Simulation]:
    """Every run of ``runs`` from rest over its own number of periods, all at once.

    Parameters
    ----------
    shape : LoopShape
        The blocks' connection, delay and substeps every run shares.
    runs : list of LoopRun
        The runs; each keeps its own coefficients, plant, inputs and limits. Fewer than
        :data:`BATCH_FROM` step one by one on Python floats, the same arithmetic.

    Returns
    -------
    list of Simulation
        One per run, in the order given: a run stops as diverged at the first sample
        instant where the reading or the command exceeds its divergence limit (m) or
        a controller state is not finite.
    """
    if len(runs) < BATCH_FROM:
        return [_integrate(shape, [run], _FloatPlant([run], shape.substeps), True)[0] for run in runs]
    return _integrate(shape, runs, _ArrayPlant(runs, shape.substeps), False)


def _integrate(shape: LoopShape, runs: list[LoopRun], plant, floats: bool) -> list[Simulation]:
    count, substeps, delay = len(runs), shape.substeps, shape.delay_samples
    periods = np.array([run.noise_m.size for run in runs])
    longest = int(periods.max())
    controller = Controller(shape, runs, plant)
    beta, noise, lever, step, reference = plant.beta, plant.noise, plant.lever, plant.step, plant.reference
    measured_beta = plant.measured_beta
    half_step, sixth_step = step / 2, step / 6
    reading, lateral_rate, angle_rate = plant.reading, plant.lateral_rate, plant.angle_rate
    nodes = longest * substeps + 1
    lateral, strokes, rates = (np.empty(nodes if floats else (nodes, count)) for _ in range(3))
    theta = integral = applied = plant.zero
    pending = deque([plant.zero] * delay)
    stopped = np.full(count, -1)  # the node a diverged run stopped at; -1 while it runs
    ending = {int(period): np.flatnonzero(periods == period + 1) for period in np.unique(periods - 1)}
    final = (np.empty(count), np.empty(count), np.empty(count))  # each run's last reading, stroke and rate
    # each period's command before the limits, whether the stroke limit cut it and the rate it asked for
    # where the rate limit cut it (m, m/s); None without limits: the command is the stroke
    cuts = None
    if controller.limits:
        cuts = tuple(np.zeros(longest if floats else (longest, count), kind) for kind in (float, bool, float))
    with np.errstate(all="ignore"):  # a diverged or ended run may overflow: its values are not used
        for period in range(longest):
            first = 2 * period * substeps
            clean = reading(theta, integral, beta[first])
            measured = clean + noise[period]
            command, limited, stroke_cut, rate_asked = controller.update(
                reference - measured, measured_beta[period], theta
            )
            if not plant.healthy(measured, command, controller.finite()):
                newly = ~np.asarray(plant.within) & (stopped < 0) & (period < periods)
                stopped[newly] = period * substeps
                if np.all((stopped >= 0) | (period >= periods)):
                    break
            if cuts is not None:
                for rows, value in zip(cuts, (command, stroke_cut, rate_asked), strict=True):
                    rows[period] = value
            pending.append(limited)
            applied = pending.popleft()
            target = applied / lever
            for sub in range(substeps):
                node, half = period * substeps + sub, first + 2 * sub
                start, middle, end = beta[half], beta[half + 1], beta[half + 2]
                lateral[node] = clean if sub == 0 else reading(theta, integral, start)
                strokes[node] = applied
                k1 = angle_rate(theta, target)
                rates[node] = lever * k1
                j1 = lateral_rate(theta, start)
                second = theta + half_step * k1
                k2, j2 = angle_rate(second, target), lateral_rate(second, middle)
                third = theta + half_step * k2
                k3, j3 = angle_rate(third, target), lateral_rate(third, middle)
                fourth = theta + step * k3
                k4, j4 = angle_rate(fourth, target), lateral_rate(fourth, end)
                theta = theta + sixth_step * (k1 + 2 * k2 + 2 * k3 + k4)
                integral = integral + sixth_step * (j1 + 2 * j2 + 2 * j3 + j4)
            done = ending.get(period)
            if done is not None:  # these runs end here: their last grid time (the rows go on for the others)
                closing = (
                    reading(theta, integral, beta[2 * (period + 1) * substeps]),
                    applied,
                    lever * angle_rate(theta, target),
                )
                for values, last in zip(closing, final, strict=True):
                    last[done] = values if floats else values[done]
    signals = tuple(rows.reshape(nodes, -1) for rows in (lateral, strokes, rates))
    steps = np.broadcast_to(step, count)
    if cuts is not None:
        cuts = tuple(rows.reshape(longest, -1) for rows in cuts)
    return [
        _simulation(signals, final, cuts, index, (int(periods[index]), substeps, delay), stopped[index], steps[index])
        for index in range(count)
    ]


def _simulation(
    signals: tuple[np.ndarray, ...],
    final: tuple[np.ndarray, ...],
    cuts: tuple[np.ndarray, ...] | None,
    index: int,
    length: tuple[int, int, int],
    stopped: int,
    step: float,
) -> Simulation:
    """Run ``index`` of the batch: its column of the reading, stroke and rate rows up to
    its last grid time (``length``: its periods, the substeps and the delay; then its
    ``final`` values), or to where it stopped; its limits' records from ``cuts`` over the
    commands it applied (the last ``delay`` are never applied)."""
    if stopped >= 0:
        y, stroke, rate = (np.ascontiguousarray(rows[:stopped, index]) for rows in signals)
        times = np.arange(stopped) * float(step)
        return Simulation(times, y, stroke, rate, math.inf, math.inf, math.inf, math.inf, False, 0.0, diverged=True)
    periods, substeps, delay = length
    last = periods * substeps
    y, stroke, rate = (np.append(rows[:last, index], end[index]) for rows, end in zip(signals, final, strict=True))
    stroke_peak = 1e3 * float(np.max(np.abs(stroke)))
    command_peak, stroke_cut, rate_cut = stroke_peak, False, 0.0
    applied = max(periods - delay, 0)
    if cuts is not None and applied > 0:
        commands, stroke_cuts, rates_asked = (rows[:applied, index] for rows in cuts)
        command_peak = 1e3 * float(np.max(np.abs(commands)))
        stroke_cut, rate_cut = bool(stroke_cuts.any()), 1e3 * float(np.max(rates_asked))
    return Simulation(
        times_s=np.arange(last + 1) * float(step),
        y_m=y,
        stroke_m=stroke,
        stroke_rate_m_s=rate,
        lateral_peak_mm=1e3 * float(np.max(np.abs(y))),
        stroke_peak_mm=stroke_peak,
        stroke_rate_peak_mm_s=1e3 * float(np.max(np.abs(rate))),
        command_peak_mm=command_peak,
        stroke_cut=stroke_cut,
        rate_cut_mm_s=rate_cut,
    )

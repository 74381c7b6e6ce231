"""The independent check's time-domain loop, many runs at once (docs/model.md).

:mod:`tuner.check.simulate` turns each requested run into the numbers of a
:class:`LoopRun`; :func:`integrate_runs` steps every run of a batch together, one
numpy array element per run, period by period. A run's arithmetic is the scalar
loop's, operation for operation: the controller's difference equations (direct form
I, each block's state-space matrices from python-control), the delay line, the clip
of the stroke, then ``substeps`` classical fourth-order Runge-Kutta steps of the
continuous plant

    dtheta/dt = (u / L - theta) / tau   (clipped to the stroke-rate limit over L),
    dy_int/dt = V (theta + beta)        (V sin(theta + beta) with the nonlinear sensor),

with ``beta`` at the start, the middle (twice) and the end of each step. Runs share
only the loop's shape (:class:`LoopShape`); everything else is the run's own: its
controller coefficients, plant, speed, ``beta`` and noise samples, sensor, limits,
length and divergence limit. A run that diverges stops there (its arrays end at that
sample); a run that has diverged or ended goes on being stepped, unread, until the
batch's longest run ends; and none changes another: no element of one run's arrays
enters another's arithmetic. A batch of fewer than :data:`BATCH_FROM` runs steps each
run on Python floats instead, through the same loop.
"""

from __future__ import annotations

import functools
import math
import operator
from collections import deque
from dataclasses import dataclass

import numpy as np

from tuner.spec.schema import Structure, Topology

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
        Stroke applied to the actuator (m) from each grid time to the next.
    stroke_rate_m_s : numpy.ndarray
        Actuator stroke velocity ``L dtheta/dt`` (m/s) just after each grid time.
    lateral_peak_mm, stroke_peak_mm, stroke_rate_peak_mm_s : float
        Largest absolute value of each array, in mm and mm/s; infinite if diverged.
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
    diverged: bool = False


@dataclass(frozen=True)
class LoopShape:
    """What every run of one batch shares: how the blocks connect, the delay (samples)
    and the Runge-Kutta steps per controller period."""

    structure: Structure
    topology: Topology
    delay_samples: int
    substeps: int

    @property
    def blocks(self) -> tuple[str, ...]:
        """The controller's blocks, by name: ``outer`` always, ``inner`` with two PI
        blocks, ``feedforward`` unless the structure is PII."""
        names = ("outer",) if self.structure is Structure.F_PI else ("outer", "inner")
        return names if self.structure is Structure.PII else (*names, "feedforward")


@dataclass(frozen=True)
class LoopRun:
    """The numbers of one run, in SI units.

    Attributes
    ----------
    blocks : dict
        Each block of :attr:`LoopShape.blocks`: its discrete state-space ``(A, B, C, D)``
        as nested lists of floats (``A`` n x n, ``B`` and ``C`` n, ``D`` a float).
    half_step_beta_rad : numpy.ndarray
        ``beta`` (rad) at every half Runge-Kutta step from ``t = 0``,
        ``2 * periods * substeps + 1`` values.
    noise_m : numpy.ndarray
        Added to each sampled reading (m), one value per period: its length is the run's.
    reference_m : float
        The reference ``r`` (m).
    speed_m_s : float
        The tram's speed V (m/s) in the kinematics.
    tau_s, lever_m, offset_m, gauge_m : float
        The plant's actuator time constant (s), lever L, sensor offset D and gauge (m).
    step_s : float
        One Runge-Kutta step (s): the sample time over ``substeps``.
    stroke_limit_m : float
        The applied stroke is clipped to it (m); infinite: not clipped.
    angle_rate_limit_rad_s : float
        ``dtheta/dt`` is clipped to it (rad/s), the stroke-rate limit over L; infinite: not clipped.
    divergence_m : float
        The run stops, diverged, when a sampled reading or the command exceeds it (m).
    nonlinear_sensor : bool
        The reading is eq. 1 (with the gauge) and ``dy_int/dt = V sin(theta + beta)``, not eq. 2.
    """

    blocks: dict[str, tuple[list[list[float]], list[float], list[float], float]]
    half_step_beta_rad: np.ndarray
    noise_m: np.ndarray
    reference_m: float
    speed_m_s: float
    tau_s: float
    lever_m: float
    offset_m: float
    gauge_m: float
    step_s: float
    stroke_limit_m: float
    angle_rate_limit_rad_s: float
    divergence_m: float
    nonlinear_sensor: bool


BATCH_FROM = 10
"""Runs of one shape from which a batch steps on numpy arrays; fewer step one by one on
Python floats, the same arithmetic (tests/test_check_batch.py compares the two). A numpy
call costs about a microsecond whatever its length: measured on specs/t2000.yaml's 50 m
curve at 12 km/h, 5 substeps, one run takes 0.47 s on arrays and 0.067 s on floats,
8 runs 0.67 s against 0.56 s, 32 runs 0.70 s against 2.1 s."""


class _Blocks:
    """One block of every run: ``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k] + D u[k]``, from rest.

    Each run's matrices are padded with zeros to the batch's largest order (at least
    one state): a padded state stays zero and adds exact zeros to the sums, which are
    taken in the scalar loop's order (``C`` row first, then ``D u``). With ``floats``
    (one run) the coefficients and states are Python floats, else arrays of every run.
    """

    def __init__(self, matrices: list[tuple[list[list[float]], list[float], list[float], float]], floats: bool):
        order = max(1, max(len(b) for _, b, _, _ in matrices))
        runs = len(matrices)
        a, b, c = np.zeros((order, order, runs)), np.zeros((order, runs)), np.zeros((order, runs))
        for run, (run_a, run_b, run_c, _) in enumerate(matrices):
            size = len(run_b)
            a[:size, :size, run] = np.asarray(run_a, float).reshape(size, size)
            b[:size, run], c[:size, run] = run_b, run_c
        d = np.array([run_d for _, _, _, run_d in matrices], float)
        if floats:
            self.a = [[float(a[row, column, 0]) for column in range(order)] for row in range(order)]
            self.b, self.c, self.d = (
                [float(value) for value in b[:, 0]],
                [float(value) for value in c[:, 0]],
                float(d[0]),
            )
            self.state, self._finite = [0.0] * order, math.isfinite
        else:
            self.a = [[a[row, column] for column in range(order)] for row in range(order)]
            self.b, self.c, self.d = list(b), list(c), d
            self.state, self._finite = [np.zeros(runs) for _ in range(order)], np.isfinite

    def update(self, signal):
        state = self.state
        total = self.c[0] * state[0]
        for gain, value in zip(self.c[1:], state[1:], strict=True):
            total = total + gain * value
        output = total + self.d * signal
        following = []
        for row, gain in zip(self.a, self.b, strict=True):
            value = row[0] * state[0]
            for entry, previous in zip(row[1:], state[1:], strict=True):
                value = value + entry * previous
            following.append(value + gain * signal)
        self.state = following
        return output

    def finite(self):
        return functools.reduce(operator.and_, [self._finite(value) for value in self.state])


class _Controller:
    """The controller of every run, connected as the shape says: ``update(e, beta, theta) -> u`` (m)."""

    def __init__(self, shape: LoopShape, runs: list[LoopRun], floats: bool):
        self.shape = shape
        self.blocks = {name: _Blocks([run.blocks[name] for run in runs], floats) for name in shape.blocks}

    def update(self, error_m, beta_rad, theta_rad):
        blocks = self.blocks
        shaped = blocks["feedforward"].update(beta_rad) if "feedforward" in blocks else 0.0
        if self.shape.structure is Structure.F_PI:
            return blocks["outer"].update(error_m) + shaped
        if self.shape.topology is Topology.CASCADE:
            angle_reference = blocks["outer"].update(error_m) + shaped
            return blocks["inner"].update(angle_reference - theta_rad)
        return blocks["inner"].update(blocks["outer"].update(error_m)) + shaped

    def finite(self):
        return functools.reduce(operator.and_, [block.finite() for block in self.blocks.values()])


_PARAMETERS = ("reference_m", "speed_m_s", "tau_s", "lever_m", "offset_m", "step_s", "divergence_m")


class _ArrayPlant:
    """The plant, inputs and limits of every run of a batch, one array element per run;
    ``beta`` and ``noise`` rows are one time (half step, period) of every run."""

    floats = False

    def __init__(self, runs: list[LoopRun], substeps: int):
        count, longest = len(runs), max(run.noise_m.size for run in runs)
        self.beta, self.noise = np.zeros((2 * longest * substeps + 1, count)), np.zeros((longest, count))
        for index, run in enumerate(runs):
            self.beta[: run.half_step_beta_rad.size, index] = run.half_step_beta_rad
            self.noise[: run.noise_m.size, index] = run.noise_m
        column = {name: np.array([getattr(run, name) for run in runs], float) for name in _PARAMETERS}
        self.reference, self.speed, self.tau, self.lever, self.offset, self.step, self.divergence = (
            column[name] for name in _PARAMETERS
        )
        self.half_gauge = np.array([run.gauge_m for run in runs], float) / 2
        self.stroke_limit = np.array([run.stroke_limit_m for run in runs], float)
        self.rate_limit = np.array([run.angle_rate_limit_rad_s for run in runs], float)
        self.nonlinear = np.array([run.nonlinear_sensor for run in runs])
        self.any_nonlinear = bool(self.nonlinear.any())
        self.clip_stroke, self.clip_rate = (
            bool(np.isfinite(self.stroke_limit).any()),
            bool(np.isfinite(self.rate_limit).any()),
        )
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
        rate = (target - theta) / self.tau
        return np.minimum(np.maximum(rate, -self.rate_limit), self.rate_limit) if self.clip_rate else rate

    def clipped(self, applied):
        if not self.clip_stroke:
            return applied
        return np.minimum(np.maximum(applied, -self.stroke_limit), self.stroke_limit)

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
        self.reference, self.speed, self.tau, self.lever, self.offset, self.step, self.divergence = (
            float(getattr(run, name)) for name in _PARAMETERS
        )
        self.half_gauge = run.gauge_m / 2
        self.stroke_limit, self.rate_limit = run.stroke_limit_m, run.angle_rate_limit_rad_s
        self.nonlinear = run.nonlinear_sensor
        self.clip_stroke, self.clip_rate = math.isfinite(self.stroke_limit), math.isfinite(self.rate_limit)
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
        rate = (target - theta) / self.tau
        return min(max(rate, -self.rate_limit), self.rate_limit) if self.clip_rate else rate

    def clipped(self, applied):
        return min(max(applied, -self.stroke_limit), self.stroke_limit) if self.clip_stroke else applied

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
    controller = _Controller(shape, runs, floats)
    beta, noise, lever, step, reference = plant.beta, plant.noise, plant.lever, plant.step, plant.reference
    half_step, sixth_step = step / 2, step / 6
    reading, lateral_rate, angle_rate = plant.reading, plant.lateral_rate, plant.angle_rate
    nodes = longest * substeps + 1
    lateral, strokes, rates = (np.empty(nodes if floats else (nodes, count)) for _ in range(3))
    theta = integral = applied = plant.zero
    pending = deque([plant.zero] * delay)
    stopped = np.full(count, -1)  # the node a diverged run stopped at; -1 while it runs
    ending = {int(period): np.flatnonzero(periods == period + 1) for period in np.unique(periods - 1)}
    final = (np.empty(count), np.empty(count), np.empty(count))  # each run's last reading, stroke and rate
    with np.errstate(all="ignore"):  # a diverged or ended run may overflow: its values are not used
        for period in range(longest):
            first = 2 * period * substeps
            clean = reading(theta, integral, beta[first])
            measured = clean + noise[period]
            command = controller.update(reference - measured, beta[first], theta)
            if not plant.healthy(measured, command, controller.finite()):
                newly = ~np.asarray(plant.within) & (stopped < 0) & (period < periods)
                stopped[newly] = period * substeps
                if np.all((stopped >= 0) | (period >= periods)):
                    break
            pending.append(command)
            applied = plant.clipped(pending.popleft())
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
                closing = (reading(theta, integral, beta[2 * (period + 1) * substeps]), applied)
                closing += (lever * angle_rate(theta, target),)
                for values, last in zip(closing, final, strict=True):
                    last[done] = values if floats else values[done]
    signals = tuple(rows.reshape(nodes, -1) for rows in (lateral, strokes, rates))
    steps = np.broadcast_to(step, count)
    return [
        _simulation(signals, final, index, int(periods[index]) * substeps, stopped[index], steps[index])
        for index in range(count)
    ]


def _simulation(
    signals: tuple[np.ndarray, ...], final: tuple[np.ndarray, ...], index: int, last: int, stopped: int, step: float
) -> Simulation:
    """Run ``index`` of the batch: its column of the reading, stroke and rate rows up to
    its last grid time ``last`` (then its ``final`` values), or to where it stopped."""
    if stopped >= 0:
        y, stroke, rate = (np.ascontiguousarray(rows[:stopped, index]) for rows in signals)
        times = np.arange(stopped) * float(step)
        return Simulation(times, y, stroke, rate, math.inf, math.inf, math.inf, diverged=True)
    y, stroke, rate = (np.append(rows[:last, index], end[index]) for rows, end in zip(signals, final, strict=True))
    return Simulation(
        times_s=np.arange(last + 1) * float(step),
        y_m=y,
        stroke_m=stroke,
        stroke_rate_m_s=rate,
        lateral_peak_mm=1e3 * float(np.max(np.abs(y))),
        stroke_peak_mm=1e3 * float(np.max(np.abs(stroke))),
        stroke_rate_peak_mm_s=1e3 * float(np.max(np.abs(rate))),
    )

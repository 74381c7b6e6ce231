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
sample), a run that has ended keeps its last values, and neither changes another run:
no element of one run's arrays enters another's arithmetic.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from tuner.spec.schema import Structure, Topology

__all__ = ["DIVERGENCE_M", "LoopRun", "LoopShape", "Simulation", "integrate_runs"]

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


class _Blocks:
    """One block of every run: ``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k] + D u[k]``, from rest.

    Each run's matrices are padded with zeros to the batch's largest order (at least
    one state): a padded state stays zero and adds exact zeros to the sums, which are
    taken in the scalar loop's order (``C`` row first, then ``D u``).
    """

    def __init__(self, matrices: list[tuple[list[list[float]], list[float], list[float], float]]):
        order = max(1, max(len(b) for _, b, _, _ in matrices))
        runs = len(matrices)
        a, b, c = np.zeros((order, order, runs)), np.zeros((order, runs)), np.zeros((order, runs))
        for run, (run_a, run_b, run_c, _) in enumerate(matrices):
            size = len(run_b)
            a[:size, :size, run] = np.asarray(run_a, float).reshape(size, size)
            b[:size, run], c[:size, run] = run_b, run_c
        self.a = [[a[row, column] for column in range(order)] for row in range(order)]
        self.b, self.c = list(b), list(c)
        self.d = np.array([d for _, _, _, d in matrices], float)
        self.state = [np.zeros(runs) for _ in range(order)]

    def update(self, signal: np.ndarray) -> np.ndarray:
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

    def finite(self) -> np.ndarray:
        return np.logical_and.reduce([np.isfinite(value) for value in self.state])


class _Controller:
    """The controller of every run, connected as the shape says: ``update(e, beta, theta) -> u`` (m)."""

    def __init__(self, shape: LoopShape, runs: list[LoopRun]):
        self.shape = shape
        self.blocks = {name: _Blocks([run.blocks[name] for run in runs]) for name in shape.blocks}

    def update(self, error_m: np.ndarray, beta_rad: np.ndarray, theta_rad: np.ndarray) -> np.ndarray:
        blocks = self.blocks
        shaped = blocks["feedforward"].update(beta_rad) if "feedforward" in blocks else 0.0
        if self.shape.structure is Structure.F_PI:
            return blocks["outer"].update(error_m) + shaped
        if self.shape.topology is Topology.CASCADE:
            angle_reference = blocks["outer"].update(error_m) + shaped
            return blocks["inner"].update(angle_reference - theta_rad)
        return blocks["inner"].update(blocks["outer"].update(error_m)) + shaped

    def finite(self) -> np.ndarray:
        return np.logical_and.reduce([block.finite() for block in self.blocks.values()])


def _column(runs: list[LoopRun], name: str) -> np.ndarray:
    return np.array([getattr(run, name) for run in runs], float)


def integrate_runs(shape: LoopShape, runs: list[LoopRun]) -> list[Simulation]:
    """Every run of ``runs`` from rest over its own number of periods, all at once.

    Parameters
    ----------
    shape : LoopShape
        The blocks' connection, delay and substeps every run shares.
    runs : list of LoopRun
        The runs; each keeps its own coefficients, plant, inputs and limits.

    Returns
    -------
    list of Simulation
        One per run, in the order given, as the scalar loop gives it: a run stops as
        diverged at the first sample instant where the reading or the command exceeds
        its divergence limit (m) or a controller state is not finite.
    """
    count, substeps, delay = len(runs), shape.substeps, shape.delay_samples
    periods = np.array([run.noise_m.size for run in runs])
    longest = int(periods.max())
    beta = np.zeros((2 * longest * substeps + 1, count))  # a row per half step: one time, every run
    noise = np.zeros((longest, count))
    for index, run in enumerate(runs):
        beta[: run.half_step_beta_rad.size, index] = run.half_step_beta_rad
        noise[: run.noise_m.size, index] = run.noise_m
    reference, speed, tau, lever, offset = (
        _column(runs, name) for name in ("reference_m", "speed_m_s", "tau_s", "lever_m", "offset_m")
    )
    step, stroke_limit, rate_limit, divergence = (
        _column(runs, name) for name in ("step_s", "stroke_limit_m", "angle_rate_limit_rad_s", "divergence_m")
    )
    half_gauge = _column(runs, "gauge_m") / 2
    half_step, sixth_step = step / 2, step / 6
    nonlinear = np.array([run.nonlinear_sensor for run in runs])
    clip_stroke, clip_rate = bool(np.isfinite(stroke_limit).any()), bool(np.isfinite(rate_limit).any())
    controller = _Controller(shape, runs)

    def reading(theta: np.ndarray, integral: np.ndarray, beta_rad: np.ndarray) -> np.ndarray:
        attack = theta + beta_rad
        linear = offset * attack + integral  # eq. 2
        if not nonlinear.any():
            return linear
        curved = half_gauge * (1 - np.cos(attack)) + offset * np.sin(attack) + integral  # eq. 1
        return np.where(nonlinear, curved, linear)

    def lateral_rate(theta: np.ndarray, beta_rad: np.ndarray) -> np.ndarray:
        attack = theta + beta_rad
        if nonlinear.any():
            attack = np.where(nonlinear, np.sin(attack), attack)
        return speed * attack

    def angle_rate(theta: np.ndarray, target: np.ndarray) -> np.ndarray:  # target: the stroke over L (rad)
        rate = (target - theta) / tau
        return np.minimum(np.maximum(rate, -rate_limit), rate_limit) if clip_rate else rate

    nodes = longest * substeps + 1
    lateral, strokes, rates = np.empty((nodes, count)), np.empty((nodes, count)), np.empty((nodes, count))
    theta, integral, applied = np.zeros(count), np.zeros(count), np.zeros(count)
    pending = deque([np.zeros(count)] * delay)
    stopped = np.full(count, -1)  # the node a diverged run stopped at; -1 while it runs
    ending = {int(period): np.flatnonzero(periods == period + 1) for period in np.unique(periods - 1)}
    final = (np.empty(count), np.empty(count), np.empty(count))  # each run's last reading, stroke and rate
    with np.errstate(all="ignore"):  # a diverged or ended run may overflow: its values are not used
        for period in range(longest):
            first = 2 * period * substeps
            clean = reading(theta, integral, beta[first])
            measured = clean + noise[period]
            command = controller.update(reference - measured, beta[first], theta)
            healthy = (np.abs(measured) <= divergence) & (np.abs(command) <= divergence) & controller.finite()
            newly = ~healthy & (stopped < 0) & (period < periods)
            if newly.any():
                stopped[newly] = period * substeps
                if np.all((stopped >= 0) | (period >= periods)):
                    break
            pending.append(command)
            applied = pending.popleft()
            if clip_stroke:
                applied = np.minimum(np.maximum(applied, -stroke_limit), stroke_limit)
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
                    last[done] = values[done]
    signals = (lateral, strokes, rates)
    return [
        _simulation(signals, final, index, int(periods[index]) * substeps, stopped[index], step[index])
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

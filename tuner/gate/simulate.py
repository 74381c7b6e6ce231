"""A second, independent model of the sampled-data loop, for cross-checking (docs/model.md, docs/figures.md).

:mod:`tuner.model.loop` writes the loop once in CasADi and discretises the plant exactly.
This module shares none of that code. In the time domain, the controller is written
as plain difference equations (direct form I, one section per block), and the
continuous plant is integrated between samples by fixed-step fourth-order
Runge-Kutta using ``beta`` at the integrator's own times, with no hold on it. Runs are
simulated in batches (:func:`simulate_runs`): every run of one loop shape steps at
once in :mod:`tuner.gate.integrate`, each with its own coefficients, plant, inputs and
limits, and gives what it gives alone (tests/gate/test_check_batch.py). In the
frequency domain, python-control samples the plant (zero-order hold) and the
controller blocks; their responses on the unit circle are combined here.

Options for the independent ``tuner check``: a plant other than the spec's (its
actuator time constant, lever and sensor offset; the controller's feed-forward keeps
the spec's tau and lever, as in :func:`tuner.model.scenarios.model_plant`), a speed other
than the scheduled one, and what the design model does not have (the nonlinear
sensor of eq. 1, the controller's stroke and rate limits with their anti-windup, sensor
noise); all are off by default. The limits are the exported controller's own
(docs/model.md, the exported controller): they limit the command, and the actuator
follows the limited command without clipping anything itself.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, cast

import control
import numpy as np

from tuner.core.errors import GainsError
from tuner.gate.integrate import DIVERGENCE_M, LoopRun, LoopShape, Simulation, integrate_runs
from tuner.gate.track import beta_of_time, kmh_to_m_s, run_duration_s
from tuner.spec.schema import GAIN_KEYS, Curve, Discretization, Spec, Structure, Topology

__all__ = [
    "BATCH_MOST",
    "CONTROL_METHODS",
    "angle_model",
    "DIVERGENCE_M",
    "DiscreteBlock",
    "Run",
    "difference_equation",
    "Simulation",
    "overshoot_pct",
    "plant_parameters",
    "require_gains",
    "sampled_block",
    "simulate_run",
    "simulate_runs",
    "simulate_step",
    "step_overshoot_pct",
    "step_run",
]

CONTROL_METHODS = {Discretization.BACKWARD_EULER: "backward_diff", Discretization.TUSTIN: "tustin"}
"""python-control's name of each discretisation method."""
BATCH_MOST = 256
"""Most runs integrated at once: a batch holds its signals and ``beta`` for every run
(about 1 MB a run for specs/t2000.yaml's longest, 5 substeps), and beyond a few hundred
runs a larger batch saves little (tuner.gate.integrate: 512 runs 4.6 ms each, 256 runs
6.5 ms). ``tuner check specs/t2000.yaml results/t2000``: 41 s of CPU and 361 MB at most
in one process at 256, 39 s and 589 MB at 512."""


class DiscreteBlock:
    """A discrete single-input single-output block in state-space form, run from rest.

    ``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k] + D u[k]``, with the matrices of a
    python-control state-space system (kept as Python floats: the blocks are tiny).
    :func:`simulate_runs` takes these matrices and runs the same sums, in the same
    order, on arrays of runs (:mod:`tuner.gate.integrate`); :meth:`update` runs one.
    """

    def __init__(self, system: control.StateSpace):
        if system.ninputs != 1 or system.noutputs != 1:
            raise ValueError(f"expected a single-input single-output block, got {system.ninputs}x{system.noutputs}")
        self.a = np.asarray(system.A, float).tolist()
        self.b = np.asarray(system.B, float)[:, 0].tolist()
        self.c = np.asarray(system.C, float)[0].tolist()
        self.d = float(np.asarray(system.D, float)[0, 0])
        self.state = [0.0] * len(self.b)

    def update(self, signal: float) -> float:
        state = self.state
        if len(state) == 1:  # every block of docs/model.md, the loop is first order: the same sums, unrolled
            output = self.c[0] * state[0] + self.d * signal
            self.state = [self.a[0][0] * state[0] + self.b[0] * signal]
            return output
        output = sum(gain * value for gain, value in zip(self.c, state, strict=True)) + self.d * signal
        self.state = [
            sum(entry * value for entry, value in zip(row, state, strict=True)) + gain * signal
            for row, gain in zip(self.a, self.b, strict=True)
        ]
        return output

    @property
    def finite(self) -> bool:
        return all(math.isfinite(value) for value in self.state)


def sampled_block(
    numerator: list[float], denominator: list[float], sample_time_s: float, method: Discretization
) -> DiscreteBlock:
    """The continuous ``numerator(s) / denominator(s)`` (coefficients, highest power
    first, s in 1/s) sampled by python-control's :func:`control.sample_system` with the
    spec's method (``backward_diff`` or ``tustin``), as a state-space block."""
    continuous = control.tf(numerator, denominator)
    discrete = control.sample_system(continuous, sample_time_s, method=CONTROL_METHODS[method])
    return DiscreteBlock(control.ss(discrete))


@lru_cache(maxsize=4096)
def difference_equation(
    numerator: tuple[float, ...], denominator: tuple[float, ...], sample_time_s: float, method: Discretization
) -> tuple[float, float, float]:
    """``(b0, b1, a1)`` of the first-order ``numerator(s) / denominator(s)`` (coefficients,
    highest power first, s in 1/s) sampled by python-control's :func:`control.sample_system`
    with the spec's method: ``out_k = b0 in_k + b1 in_k-1 - a1 out_k-1``, the velocity
    form of docs/model.md with ``c1 = b0``, ``c0 = b1``, ``p = a1``."""
    discrete = control.sample_system(
        control.tf(list(numerator), list(denominator)), sample_time_s, method=CONTROL_METHODS[method]
    )
    top, bottom = (np.atleast_1d(np.asarray(part[0][0], float)) for part in (discrete.num, discrete.den))
    if bottom.size == 1:  # a static block (python-control reduces a zero block to 0 / 1): both times z
        top, bottom = np.append(top, 0.0), np.append(bottom, 0.0)
    top = np.concatenate([np.zeros(2 - top.size), top])
    return float(top[0] / bottom[0]), float(top[1] / bottom[0]), float(bottom[1] / bottom[0])


def angle_model(spec: Spec) -> tuple[float, float, float]:
    """``(b0, b1, a1)`` of the controller's actuator model: the spec's ``1 / (L (tau s + 1))``
    (stroke to angle) sampled by zero-order hold with python-control, as the plant is
    sampled; the two-degree-of-freedom cascade predicts the angle of its feed-forward
    stroke with it (docs/model.md, the loop)."""
    lever, tau = spec.vehicle.lever_m, spec.actuator.time_constant_s
    discrete = control.sample_system(control.tf([1.0], [lever * tau, lever]), spec.controller.sample_time_s, "zoh")
    top, bottom = (np.atleast_1d(np.asarray(part[0][0], float)) for part in (discrete.num, discrete.den))
    top = np.concatenate([np.zeros(2 - top.size), top])
    return float(top[0] / bottom[0]), float(top[1] / bottom[0]), float(bottom[1] / bottom[0])


def plant_parameters(
    spec: Spec,
    plant_tau_s: float | None = None,
    plant_lever_m: float | None = None,
    plant_sensor_offset_m: float | None = None,
) -> tuple[float, float, float]:
    """The plant's actuator time constant (s), lever L (m) and sensor offset D (m): each
    the one given, or the spec's where None. Only the plant's: the controller's
    feed-forward is built from the spec's tau and L whatever these are."""
    return (
        spec.actuator.time_constant_s if plant_tau_s is None else plant_tau_s,
        spec.vehicle.lever_m if plant_lever_m is None else plant_lever_m,
        spec.vehicle.sensor_offset_m if plant_sensor_offset_m is None else plant_sensor_offset_m,
    )


def require_gains(spec: Spec, gains: dict[str, float]) -> None:
    """Raise ``GainsError`` unless ``gains`` has exactly the keys of the spec's structure."""
    expected = GAIN_KEYS[spec.controller.structure]
    if set(gains) != set(expected):
        raise GainsError(
            f"gains: {spec.controller.structure.value} takes {', '.join(expected)}; got {', '.join(sorted(gains))}"
        )


def _controller_blocks(spec: Spec, gains: dict[str, float]) -> dict[str, tuple[float, float, float]]:
    """The spec's controller blocks, each the continuous one of docs/model.md sampled by
    python-control, as its difference equation's ``(p, c1, c0)``
    (:func:`difference_equation`): the loop's PI blocks (``kp + ki/s``; ``outer`` and
    ``inner`` with two) and, unless PII, the feed-forward filter of eq. 17 with the
    spec's tau and L, or ``-1/(tau_f s + 1)`` on the angle reference in the cascade.
    :class:`LoopShape` connects them as the topology says."""
    require_gains(spec, gains)
    control_spec = spec.controller
    ts, method = control_spec.sample_time_s, control_spec.discretization

    def sampled(numerator: tuple[float, ...], denominator: tuple[float, ...]) -> tuple[float, float, float]:
        current, previous, pole = difference_equation(numerator, denominator, ts, method)
        return pole, current, previous

    if control_spec.structure is Structure.F_PI:
        blocks = {"outer": sampled((gains["kp"], gains["ki"]), (1.0, 0.0))}
    else:
        blocks = {
            "outer": sampled((gains["kp1"], gains["ki1"]), (1.0, 0.0)),
            "inner": sampled((gains["kp2"], gains["ki2"]), (1.0, 0.0)),
        }
    if control_spec.structure is not Structure.PII:
        filter_s = gains["tau_f_s"]
        if control_spec.topology is Topology.CASCADE and not control_spec.predicts_angle:
            blocks["feedforward"] = sampled((-1.0,), (filter_s, 1.0))
        else:  # eq. 17 with the spec's actuator model
            lever, tau = spec.vehicle.lever_m, spec.actuator.time_constant_s
            blocks["feedforward"] = sampled((-lever * tau, -lever), (filter_s, 1.0))
    if control_spec.predicts_angle:
        current, previous, pole = angle_model(spec)
        blocks["model"] = (pole, current, previous)
    return blocks


@dataclass(frozen=True)
class Run:
    """One run for :func:`simulate_runs`: the loop driven through ``curve`` by the track's
    ``beta`` with ``r = reference_m``, or, with no curve, a step of ``reference_m`` (m)
    in ``r`` with ``beta = 0`` lasting ``spec.specs.step_duration_s`` rounded up to whole
    periods.

    Attributes
    ----------
    spec : Spec
        Vehicle, actuator, controller and track.
    gains : dict
        The structure's gains (:data:`tuner.spec.schema.GAIN_KEYS`).
    speed_kmh : float
        Speed the controller is designed for (km/h).
    curve : Curve, optional
        The curve driven; None: a step in ``r``.
    reference_m : float
        The reference ``r`` (m).
    substeps : int
        Runge-Kutta steps per controller period.
    plant_tau_s : float, optional
        The actuator's actual time constant (s); the feed-forward keeps the spec's.
    plant_lever_m : float, optional
        The plant's actual lever L (m): in the actuator (eq. 7) and the stroke rate
        ``L dtheta/dt``; the feed-forward (eq. 17) keeps the spec's.
    plant_sensor_offset_m : float, optional
        The plant's actual sensor offset D (m), in eq. 2 (or eq. 1).
    speed_scale : float
        The tram drives at ``speed_kmh * speed_scale``: the kinematics and ``beta``
        (and the run's length) follow the actual speed.
    nonlinear_sensor : bool
        Use the paper's eq. 1 with the gauge instead of the linear eq. 2.
    saturate : bool
        Run the exported controller's limits on the command: the spec's stroke limit and
        its stroke-rate limit as a command-rate limit (``R Ts`` a period), with the
        anti-windup of docs/model.md (the exported controller). The actuator itself
        follows the limited command without clipping.
    sensor_noise_mm : float
        Standard deviation (mm) of white Gaussian noise on each sampled reading.
    seed : int, optional
        Seed of :func:`numpy.random.default_rng` for the noise.
    divergence_m : float
        The run stops, marked diverged, when the reading or the command exceeds it (m).
    beta_scale, beta_delay_s : float
        The controller's measured ``beta`` is the track's at each sample instant less
        ``beta_delay_s`` (s), times ``beta_scale``.
    """

    spec: Spec
    gains: dict[str, float]
    speed_kmh: float
    curve: Curve | None = None
    reference_m: float = 0.0
    substeps: int = 20
    plant_tau_s: float | None = None
    plant_lever_m: float | None = None
    plant_sensor_offset_m: float | None = None
    speed_scale: float = 1.0
    nonlinear_sensor: bool = False
    saturate: bool = False
    sensor_noise_mm: float = 0.0
    seed: int | None = None
    divergence_m: float = DIVERGENCE_M
    beta_scale: float = 1.0
    beta_delay_s: float = 0.0

    @property
    def shape(self) -> LoopShape:
        """What the run shares with the others of its batch."""
        control_spec = self.spec.controller
        return LoopShape(
            control_spec.structure,
            control_spec.topology,
            control_spec.delay_samples,
            self.substeps,
            control_spec.predicts_angle,
        )

    def loop_run(self, memo: dict | None = None) -> LoopRun:
        """The run's numbers (SI units) for :func:`tuner.gate.integrate.integrate_runs`.

        ``memo`` (a dict, empty at first) lends the ``beta`` samples and controller
        blocks already built for another run of the same spec, curve, actual speed and
        grid, or the same spec and gains: the same arrays and coefficients, built once.
        """
        memo = {} if memo is None else memo
        spec, substeps = self.spec, self.substeps
        sample_time = spec.controller.sample_time_s
        actual_kmh = self.speed_kmh * self.speed_scale
        if self.curve is None:
            periods = math.ceil(spec.specs.step_duration_s / sample_time)
            beta = np.zeros(2 * periods * substeps + 1)
            measured = np.zeros(periods)
        else:
            periods = math.ceil(run_duration_s(spec, actual_kmh, self.curve) / sample_time)
            half_times = np.arange(2 * periods * substeps + 1) * (sample_time / (2 * substeps))
            key: tuple[object, ...] = (
                "beta",
                id(spec),
                id(self.curve),
                actual_kmh,
                substeps,
            )  # the runs keep their specs alive
            if key not in memo:
                memo[key] = beta_of_time(spec, actual_kmh, self.curve, half_times)
            beta = memo[key]
            # the controller's beta: the track's own at each sample instant less the lag, scaled
            if self.beta_delay_s:
                lagged = np.maximum(np.arange(periods) * sample_time - self.beta_delay_s, 0.0)
                measured = self.beta_scale * beta_of_time(spec, actual_kmh, self.curve, lagged)
            else:
                measured = self.beta_scale * beta[: 2 * periods * substeps : 2 * substeps]
        noise = np.zeros(periods)
        if self.sensor_noise_mm > 0:
            noise = np.random.default_rng(self.seed).normal(0.0, self.sensor_noise_mm / 1e3, periods)
        tau, lever, offset = plant_parameters(spec, self.plant_tau_s, self.plant_lever_m, self.plant_sensor_offset_m)
        stroke_limit, rate_limit = spec.actuator.stroke_limit_mm, spec.actuator.stroke_rate_limit_mm_s
        key = ("blocks", id(spec), tuple(sorted(self.gains.items())))
        if key not in memo:
            memo[key] = _controller_blocks(spec, self.gains)
        return LoopRun(
            blocks=memo[key],
            half_step_beta_rad=beta,
            measured_beta_rad=measured,
            noise_m=noise,
            reference_m=self.reference_m,
            speed_m_s=kmh_to_m_s(actual_kmh),
            tau_s=tau,
            lever_m=lever,
            offset_m=offset,
            gauge_m=spec.vehicle.gauge_m,
            step_s=sample_time / substeps,
            sample_time_s=sample_time,
            stroke_limit_m=stroke_limit / 1e3 if self.saturate and stroke_limit is not None else math.inf,
            stroke_rate_limit_m_s=rate_limit / 1e3 if self.saturate and rate_limit is not None else math.inf,
            divergence_m=self.divergence_m,
            nonlinear_sensor=self.nonlinear_sensor,
        )


def simulate_runs(runs: Sequence[Run]) -> list[Simulation]:
    """Every run of ``runs``, those of one loop shape (structure, topology, delay,
    substeps) integrated together by :func:`tuner.gate.integrate.integrate_runs`, at
    most :data:`BATCH_MOST` at once.

    Each result is the one the run gives alone: a batch shares array operations, never
    values. A run stops, marked diverged, when at a sample instant the reading or the
    command exceeds its ``divergence_m`` (m) or a controller state is not finite.

    Returns
    -------
    list of Simulation
        The fine-grid signals and their peaks (mm, mm/s), in the order of ``runs``.
    """
    groups: dict[LoopShape, list[int]] = {}
    for index, run in enumerate(runs):
        groups.setdefault(run.shape, []).append(index)
    results: list[Simulation | None] = [None] * len(runs)
    memo: dict = {}
    for shape, indices in groups.items():
        batches = math.ceil(len(indices) / BATCH_MOST)  # as even as they come, none above BATCH_MOST
        for batch in (indices[part::batches] for part in range(batches)):
            simulations = integrate_runs(shape, [runs[index].loop_run(memo) for index in batch])
            for index, simulation in zip(batch, simulations, strict=True):
                results[index] = simulation
    return cast("list[Simulation]", results)  # every run is in one of the groups


def simulate_run(
    spec: Spec,
    gains: dict[str, float],
    speed_kmh: float,
    curve: Curve,
    *,
    substeps: int = 20,
    plant_tau_s: float | None = None,
    plant_lever_m: float | None = None,
    plant_sensor_offset_m: float | None = None,
    speed_scale: float = 1.0,
    nonlinear_sensor: bool = False,
    saturate: bool = False,
    sensor_noise_mm: float = 0.0,
    seed: int | None = None,
    divergence_m: float = DIVERGENCE_M,
    beta_scale: float = 1.0,
    beta_delay_s: float = 0.0,
) -> Simulation:
    """The loop driven through one curve by the track's ``beta``, ``r = 0``: a batch of
    one run of :func:`simulate_runs`. The parameters are the fields of :class:`Run`
    (units and meaning there).

    Returns
    -------
    Simulation
        The fine-grid signals and their peaks (mm, mm/s).
    """
    run = Run(
        spec,
        gains,
        speed_kmh,
        curve,
        substeps=substeps,
        plant_tau_s=plant_tau_s,
        plant_lever_m=plant_lever_m,
        plant_sensor_offset_m=plant_sensor_offset_m,
        speed_scale=speed_scale,
        nonlinear_sensor=nonlinear_sensor,
        saturate=saturate,
        sensor_noise_mm=sensor_noise_mm,
        seed=seed,
        divergence_m=divergence_m,
        beta_scale=beta_scale,
        beta_delay_s=beta_delay_s,
    )
    return simulate_runs([run])[0]


def step_run(
    spec: Spec,
    gains: dict[str, float],
    speed_kmh: float,
    *,
    reference_m: float = 1.0,
    substeps: int = 20,
    plant_tau_s: float | None = None,
    plant_lever_m: float | None = None,
    plant_sensor_offset_m: float | None = None,
    speed_scale: float = 1.0,
) -> Run:
    """The :class:`Run` of a step of ``reference_m`` (m) in ``r`` with ``beta = 0``, linear
    sensor and no saturation; the parameters are those of :func:`simulate_run`."""
    return Run(
        spec,
        gains,
        speed_kmh,
        None,
        reference_m,
        substeps=substeps,
        plant_tau_s=plant_tau_s,
        plant_lever_m=plant_lever_m,
        plant_sensor_offset_m=plant_sensor_offset_m,
        speed_scale=speed_scale,
    )


def simulate_step(spec: Spec, gains: dict[str, float], speed_kmh: float, **options: Any) -> Simulation:
    """Response to a step of ``reference_m`` (m, default 1) in ``r`` with ``beta = 0``
    (:func:`step_run`'s options).

    Lasts ``spec.specs.step_duration_s`` rounded up to whole periods.
    """
    return simulate_runs([step_run(spec, gains, speed_kmh, **options)])[0]


def overshoot_pct(response: Simulation) -> float:
    """Overshoot (%) of a unit step response over the fine grid: ``100 max(0, max y - 1)``;
    infinite when the response diverged."""
    if response.diverged:
        return math.inf
    return 100 * max(0.0, float(np.max(response.y_m)) - 1.0)


def step_overshoot_pct(spec: Spec, gains: dict[str, float], speed_kmh: float, **options: object) -> float:
    """Overshoot (%) of the unit step response (:func:`overshoot_pct` of :func:`simulate_step`)."""
    return overshoot_pct(simulate_step(spec, gains, speed_kmh, reference_m=1.0, **options))

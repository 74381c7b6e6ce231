"""A second, independent model of the sampled-data loop, for cross-checking (DESIGN.md sections 3-4).

:mod:`tuner.loop` writes the loop once in CasADi and discretises the plant exactly.
This module shares none of that code. In the time domain, the controller is written
as plain difference equations (direct form I, one section per block), and the
continuous plant is integrated between samples by fixed-step fourth-order
Runge-Kutta using ``beta`` at the integrator's own times, with no hold on it. In the
frequency domain, python-control samples the plant (zero-order hold) and the
controller blocks; their responses on the unit circle are combined here.

Options that the design model does not have (a different plant time constant, a
different speed, the nonlinear sensor of eq. 1, actuator saturation, sensor noise)
are for the independent ``tuner check``; all are off by default.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import control
import numpy as np

from tuner.errors import GainsError
from tuner.spec import GAIN_KEYS, Curve, Discretization, Spec, Structure, Topology
from tuner.track import beta_of_time, kmh_to_m_s, run_duration_s

__all__ = [
    "Simulation",
    "continuous_bandwidths",
    "frequency_figures",
    "simulate_run",
    "simulate_step",
    "step_overshoot_pct",
]

_HALF_POWER = 1 / math.sqrt(2)
_CONTROL_METHODS = {Discretization.BACKWARD_EULER: "backward_diff", Discretization.TUSTIN: "tustin"}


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
        Largest absolute value of each array, in mm and mm/s.
    """

    times_s: np.ndarray
    y_m: np.ndarray
    stroke_m: np.ndarray
    stroke_rate_m_s: np.ndarray
    lateral_peak_mm: float
    stroke_peak_mm: float
    stroke_rate_peak_mm_s: float


class _Section:
    """A first-order block ``(b1 s + b0) / (a1 s + a0)`` as a difference equation.

    The substitution for ``s`` (backward Euler or Tustin) turns it into
    ``y_k = n0 x_k + n1 x_k-1 - m1 y_k-1``, which :meth:`update` runs from rest.
    """

    def __init__(self, b1: float, b0: float, a1: float, a0: float, sample_time_s: float, method: Discretization):
        if method is Discretization.BACKWARD_EULER:
            # s = (1 - q) / Ts with q = z^-1, multiplied through by Ts
            now_in, before_in = b1 + b0 * sample_time_s, -b1
            now_out, before_out = a1 + a0 * sample_time_s, -a1
        else:
            # s = c (1 - q) / (1 + q), c = 2 / Ts, multiplied through by (1 + q)
            c = 2.0 / sample_time_s
            now_in, before_in = c * b1 + b0, b0 - c * b1
            now_out, before_out = c * a1 + a0, a0 - c * a1
        self.input_now, self.input_before = now_in / now_out, before_in / now_out
        self.output_before = before_out / now_out
        self.last_input = self.last_output = 0.0

    def update(self, signal: float) -> float:
        output = self.input_now * signal + self.input_before * self.last_input - self.output_before * self.last_output
        self.last_input, self.last_output = signal, output
        return output


def _check_gains(spec: Spec, gains: dict[str, float]) -> None:
    expected = GAIN_KEYS[spec.controller.structure]
    if set(gains) != set(expected):
        raise GainsError(
            f"gains: {spec.controller.structure.value} takes {', '.join(expected)}; got {', '.join(sorted(gains))}"
        )


class _Controller:
    """The spec's controller, from rest: ``update(e_k, beta_k, theta_k) -> u_k`` (m)."""

    def __init__(self, spec: Spec, gains: dict[str, float]):
        _check_gains(spec, gains)
        control_spec = spec.controller
        ts, method = control_spec.sample_time_s, control_spec.discretization
        self.structure, self.topology = control_spec.structure, control_spec.topology
        if self.structure is Structure.F_PI:
            self.outer = _Section(gains["kp"], gains["ki"], 1.0, 0.0, ts, method)
        else:
            self.outer = _Section(gains["kp1"], gains["ki1"], 1.0, 0.0, ts, method)
            self.inner = _Section(gains["kp2"], gains["ki2"], 1.0, 0.0, ts, method)
        self.feedforward = None
        if self.structure is not Structure.PII:
            filter_s = gains["tau_f_s"]
            if self.topology is Topology.CASCADE:
                # F(s) = -1 / (tau_f s + 1) on the angle reference
                self.feedforward = _Section(0.0, -1.0, filter_s, 1.0, ts, method)
            else:
                # eq. 17: Gf(s) = -L (tau s + 1) / (tau_f s + 1), with the spec's actuator model
                lever, tau = spec.vehicle.lever_m, spec.actuator.time_constant_s
                self.feedforward = _Section(-lever * tau, -lever, filter_s, 1.0, ts, method)

    def update(self, error_m: float, beta_rad: float, theta_rad: float) -> float:
        shaped = self.feedforward.update(beta_rad) if self.feedforward is not None else 0.0
        if self.structure is Structure.F_PI:
            return self.outer.update(error_m) + shaped
        if self.topology is Topology.CASCADE:
            angle_reference = self.outer.update(error_m) + shaped
            return self.inner.update(angle_reference - theta_rad)
        return self.inner.update(self.outer.update(error_m)) + shaped


def _run(
    spec: Spec,
    gains: dict[str, float],
    speed_m_s: float,
    half_step_beta_rad: np.ndarray,
    reference_m: float,
    noise_m: np.ndarray,
    plant_tau_s: float | None,
    nonlinear_sensor: bool = False,
    saturate: bool = False,
) -> Simulation:
    """The sampled-data loop from rest over as many periods as ``noise_m`` has values.

    ``half_step_beta_rad`` holds ``beta`` (rad) at every half Runge-Kutta step from
    ``t = 0``, ``2 * periods * substeps + 1`` values; ``noise_m`` is added to the
    sampled readings (m).
    """
    periods = noise_m.size
    substeps = (half_step_beta_rad.size - 1) // (2 * periods)
    sample_time = spec.controller.sample_time_s
    delay = spec.controller.delay_samples
    step = sample_time / substeps
    tau = spec.actuator.time_constant_s if plant_tau_s is None else plant_tau_s
    lever, offset, gauge = spec.vehicle.lever_m, spec.vehicle.sensor_offset_m, spec.vehicle.gauge_m
    stroke_limit, rate_limit = spec.actuator.stroke_limit_mm, spec.actuator.stroke_rate_limit_mm_s
    stroke_limit_m = stroke_limit / 1e3 if saturate and stroke_limit is not None else None
    angle_rate_limit = rate_limit / 1e3 / lever if saturate and rate_limit is not None else None
    beta = half_step_beta_rad.tolist()
    controller = _Controller(spec, gains)

    def angle_rate(theta: float, stroke: float) -> float:
        rate = (stroke / lever - theta) / tau
        if angle_rate_limit is not None:
            rate = min(max(rate, -angle_rate_limit), angle_rate_limit)
        return rate

    def lateral_rate(theta: float, beta_rad: float) -> float:
        attack = theta + beta_rad
        return speed_m_s * (math.sin(attack) if nonlinear_sensor else attack)

    def reading(theta: float, integral: float, beta_rad: float) -> float:
        attack = theta + beta_rad
        if nonlinear_sensor:  # eq. 1
            return gauge / 2 * (1 - math.cos(attack)) + offset * math.sin(attack) + integral
        return offset * attack + integral  # eq. 2

    nodes = periods * substeps + 1
    lateral, strokes, rates = np.empty(nodes), np.empty(nodes), np.empty(nodes)
    theta = integral = applied = 0.0
    pending = deque([0.0] * delay)
    for period in range(periods):
        first = 2 * period * substeps
        measured = reading(theta, integral, beta[first]) + noise_m[period]
        pending.append(controller.update(reference_m - measured, beta[first], theta))
        applied = pending.popleft()
        if stroke_limit_m is not None:
            applied = min(max(applied, -stroke_limit_m), stroke_limit_m)
        for sub in range(substeps):
            node, half = period * substeps + sub, first + 2 * sub
            start, middle, end = beta[half], beta[half + 1], beta[half + 2]
            lateral[node] = reading(theta, integral, start)
            strokes[node] = applied
            k1 = angle_rate(theta, applied)
            rates[node] = lever * k1
            j1 = lateral_rate(theta, start)
            k2 = angle_rate(theta + step / 2 * k1, applied)
            j2 = lateral_rate(theta + step / 2 * k1, middle)
            k3 = angle_rate(theta + step / 2 * k2, applied)
            j3 = lateral_rate(theta + step / 2 * k2, middle)
            k4 = angle_rate(theta + step * k3, applied)
            j4 = lateral_rate(theta + step * k3, end)
            theta += step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            integral += step / 6 * (j1 + 2 * j2 + 2 * j3 + j4)
    lateral[-1] = reading(theta, integral, beta[-1])
    strokes[-1] = applied
    rates[-1] = lever * angle_rate(theta, applied)
    return Simulation(
        times_s=np.arange(nodes) * step,
        y_m=lateral,
        stroke_m=strokes,
        stroke_rate_m_s=rates,
        lateral_peak_mm=1e3 * float(np.max(np.abs(lateral))),
        stroke_peak_mm=1e3 * float(np.max(np.abs(strokes))),
        stroke_rate_peak_mm_s=1e3 * float(np.max(np.abs(rates))),
    )


def simulate_run(
    spec: Spec,
    gains: dict[str, float],
    speed_kmh: float,
    curve: Curve,
    *,
    substeps: int = 20,
    plant_tau_s: float | None = None,
    speed_scale: float = 1.0,
    nonlinear_sensor: bool = False,
    saturate: bool = False,
    sensor_noise_mm: float = 0.0,
    seed: int | None = None,
) -> Simulation:
    """The loop driven through one curve by the track's ``beta``, ``r = 0``.

    Parameters
    ----------
    spec : Spec
        Vehicle, actuator, controller and track.
    gains : dict
        The structure's gains (:data:`tuner.spec.GAIN_KEYS`).
    speed_kmh : float
        Speed the controller is designed for (km/h).
    curve : Curve
        The curve driven.
    substeps : int
        Runge-Kutta steps per controller period.
    plant_tau_s : float, optional
        The actuator's actual time constant (s); the feed-forward keeps the spec's.
    speed_scale : float
        The tram drives at ``speed_kmh * speed_scale``: the kinematics and ``beta``
        (and the run's length) follow the actual speed.
    nonlinear_sensor : bool
        Use the paper's eq. 1 with the gauge instead of the linear eq. 2.
    saturate : bool
        Clip the applied stroke and its velocity to the spec's actuator limits.
    sensor_noise_mm : float
        Standard deviation (mm) of white Gaussian noise on each sampled reading.
    seed : int, optional
        Seed of :func:`numpy.random.default_rng` for the noise.

    Returns
    -------
    Simulation
        The fine-grid signals and their peaks (mm, mm/s).
    """
    actual_kmh = speed_kmh * speed_scale
    sample_time = spec.controller.sample_time_s
    periods = math.ceil(run_duration_s(spec, actual_kmh, curve) / sample_time)
    half_times = np.arange(2 * periods * substeps + 1) * (sample_time / (2 * substeps))
    beta = beta_of_time(spec, actual_kmh, curve, half_times)
    noise = np.zeros(periods)
    if sensor_noise_mm > 0:
        noise = np.random.default_rng(seed).normal(0.0, sensor_noise_mm / 1e3, periods)
    return _run(spec, gains, kmh_to_m_s(actual_kmh), beta, 0.0, noise, plant_tau_s, nonlinear_sensor, saturate)


def simulate_step(
    spec: Spec,
    gains: dict[str, float],
    speed_kmh: float,
    *,
    reference_m: float = 1.0,
    substeps: int = 20,
    plant_tau_s: float | None = None,
    speed_scale: float = 1.0,
) -> Simulation:
    """Response to a step of ``reference_m`` (m) in ``r`` with ``beta = 0``.

    Lasts ``spec.specs.step_duration_s`` rounded up to whole periods. The other
    parameters are those of :func:`simulate_run`.
    """
    sample_time = spec.controller.sample_time_s
    periods = math.ceil(spec.specs.step_duration_s / sample_time)
    beta = np.zeros(2 * periods * substeps + 1)
    return _run(spec, gains, kmh_to_m_s(speed_kmh * speed_scale), beta, reference_m, np.zeros(periods), plant_tau_s)


def step_overshoot_pct(spec: Spec, gains: dict[str, float], speed_kmh: float, **options: object) -> float:
    """Overshoot (%) of the unit step response over the fine grid: ``100 max(0, max y - 1)``."""
    response = simulate_step(spec, gains, speed_kmh, reference_m=1.0, **options)
    return 100 * max(0.0, float(np.max(response.y_m)) - 1.0)


# -- frequency domain --------------------------------------------------------------


def _pi_block(gains: dict[str, float], suffix: str) -> control.TransferFunction:
    """``kp + ki / s`` from the gains ``kp<suffix>`` and ``ki<suffix>``."""
    return control.tf([gains["kp" + suffix], gains["ki" + suffix]], [1.0, 0.0])


def _loop_responses(spec: Spec, gains: dict[str, float], speed_kmh: float, plant_tau_s: float | None):
    """A function ``omega (rad/s) -> (S, noise, Ti or None, To)``, complex, on ``z = e^(j omega Ts)``."""
    _check_gains(spec, gains)
    ts = spec.controller.sample_time_s
    method = _CONTROL_METHODS[spec.controller.discretization]
    tau = spec.actuator.time_constant_s if plant_tau_s is None else plant_tau_s
    lever, offset, speed = spec.vehicle.lever_m, spec.vehicle.sensor_offset_m, kmh_to_m_s(speed_kmh)
    angle_plant = control.sample_system(control.tf([1.0], [lever * tau, lever]), ts, method="zoh")
    lateral_plant = control.sample_system(control.tf([offset, speed], [lever * tau, lever, 0.0]), ts, method="zoh")
    delay = control.tf([1.0], [1.0] + [0.0] * spec.controller.delay_samples, ts)
    structure, cascade = spec.controller.structure, spec.controller.topology is Topology.CASCADE
    single = structure is Structure.F_PI
    outer = control.sample_system(_pi_block(gains, "" if single else "1"), ts, method=method)
    inner = None if single else control.sample_system(_pi_block(gains, "2"), ts, method=method)

    def responses(omega_rad_s: np.ndarray):
        z = np.exp(1j * np.atleast_1d(np.asarray(omega_rad_s, float)) * ts)
        held, angle, lateral, first = delay(z), angle_plant(z), lateral_plant(z), outer(z)
        if inner is None:
            loop = held * first * lateral
            return 1 / (1 + loop), held * first / (1 + loop), None, loop / (1 + loop)
        second = inner(z)
        inner_open = held * second * angle
        loop = held * second * (first * lateral + angle) if cascade else held * first * second * lateral
        outer_open = first * held * second * lateral / (1 + inner_open)
        return (
            1 / (1 + loop),
            held * first * second / (1 + loop),
            inner_open / (1 + inner_open),
            outer_open / (1 + outer_open),
        )

    return responses


def _refined_peak(magnitude, low: float, high: float, points: int = 4000) -> float:
    """Largest value of ``magnitude(omega)`` on ``[low, high]`` (rad/s), zooming on the peak."""
    omegas = np.geomspace(low, high, points)
    for _ in range(8):
        values = magnitude(omegas)
        index = int(np.argmax(values))
        left, right = omegas[max(index - 1, 0)], omegas[min(index + 1, omegas.size - 1)]
        best = float(values[index])
        if right - left <= 1e-12 * right:
            break
        omegas = np.linspace(left, right, 41)
    return max(best, float(np.max(magnitude(omegas))))


def _first_drop(magnitude, low: float, high: float, level: float = _HALF_POWER, points: int = 4000) -> float:
    """First ``omega`` (rad/s) in ``[low, high]`` where ``magnitude`` falls below ``level``; inf if none."""
    omegas = np.geomspace(low, high, points)
    values = magnitude(omegas)
    below = np.nonzero(values < level)[0]
    if below.size == 0:
        return math.inf
    if below[0] == 0:
        return float(omegas[0])
    left, right = omegas[below[0] - 1], omegas[below[0]]
    while right - left > 1e-13 * right:
        omegas = np.linspace(left, right, 41)
        index = int(np.nonzero(magnitude(omegas) < level)[0][0])
        left, right = omegas[index - 1], omegas[index]
    return float((left + right) / 2)


def frequency_figures(
    spec: Spec, gains: dict[str, float], speed_kmh: float, *, plant_tau_s: float | None = None
) -> dict[str, float | None]:
    """Ms, noise gain and bandwidths of the discrete loop, computed with python-control.

    The plant is sampled by zero-order hold from ``G2 = 1/(L (tau s + 1))`` (stroke to
    angle) and ``G1 G2 = (D s + V) / (s L (tau s + 1))`` (stroke to reading); the PI
    blocks by backward differences or Tustin, as the spec says; the delay is
    ``z^-d``. The loop is broken at the plant input.

    Parameters are those of :func:`simulate_run`, ``speed_kmh`` the actual speed.

    Returns
    -------
    dict
        ``max_sensitivity`` and ``noise_gain`` (peaks over ``0 < omega <= pi/Ts``;
        the noise gain in m of stroke per m of reading), ``inner_bandwidth_rad_s``
        (None for F-PI) and ``outer_bandwidth_rad_s``: rad/s where the
        complementary sensitivity first falls below ``1/sqrt(2)``.
    """
    responses = _loop_responses(spec, gains, speed_kmh, plant_tau_s)
    low, nyquist = 1e-4, math.pi / spec.controller.sample_time_s

    def part(index: int):
        return lambda omegas: np.abs(responses(omegas)[index])

    has_inner = spec.controller.structure is not Structure.F_PI
    return {
        "max_sensitivity": _refined_peak(part(0), low, nyquist),
        "noise_gain": _refined_peak(part(1), low, nyquist),
        "inner_bandwidth_rad_s": _first_drop(part(2), low, nyquist) if has_inner else None,
        "outer_bandwidth_rad_s": _first_drop(part(3), low, nyquist),
    }


def continuous_bandwidths(spec: Spec, gains: dict[str, float], speed_kmh: float) -> dict[str, float | None]:
    """Inner and outer bandwidths (rad/s) of the continuous loop the paper analyses.

    No sampling and no delay: ``Ti = C2 G2 / (1 + C2 G2)`` and ``To = C1 Ti G1 /
    (1 + C1 Ti G1)`` (DESIGN.md section 1); for F-PI, ``To`` closes ``C G1 G2`` and
    the inner bandwidth is None. Each is where the magnitude first falls below
    ``1/sqrt(2)``.
    """
    _check_gains(spec, gains)
    tau, lever = spec.actuator.time_constant_s, spec.vehicle.lever_m
    actuator = control.tf([1.0], [lever * tau, lever])
    kinematics = control.tf([spec.vehicle.sensor_offset_m, kmh_to_m_s(speed_kmh)], [1.0, 0.0])
    if spec.controller.structure is Structure.F_PI:
        inner_closed = None
        outer_closed = control.feedback(_pi_block(gains, "") * kinematics * actuator, 1)
    else:
        inner_closed = control.feedback(_pi_block(gains, "2") * actuator, 1)
        outer_closed = control.feedback(_pi_block(gains, "1") * inner_closed * kinematics, 1)

    def magnitude(system):
        return lambda omegas: np.abs(system(1j * omegas))

    return {
        "inner_bandwidth_rad_s": None if inner_closed is None else _first_drop(magnitude(inner_closed), 1e-4, 1e5),
        "outer_bandwidth_rad_s": _first_drop(magnitude(outer_closed), 1e-4, 1e5),
    }

"""The linear figures of the independent model: stability, Ms, noise gain, bandwidths, margins.

Part of the gate (:mod:`tuner.gate.gate`), separate from :mod:`tuner.model.loop`: python-control
samples the plant (zero-order hold) and the controller blocks (backward differences
or Tustin, as the spec says); the loop is assembled here from their responses on
the unit circle, or in state space for the closed-loop eigenvalues.
"""

from __future__ import annotations

import math

import control
import numpy as np

from tuner.gate.simulate import CONTROL_METHODS, plant_parameters, require_gains
from tuner.gate.track import kmh_to_m_s
from tuner.spec.schema import BandwidthDefinition, Spec, Structure, Topology

__all__ = ["closed_loop_radius", "continuous_bandwidths", "frequency_figures", "inner_loop_radius"]

_HALF_POWER = 1 / math.sqrt(2)


def _sampled_pi(gains: dict[str, float], suffix: str, spec: Spec) -> control.StateSpace:
    pi = control.tf([gains["kp" + suffix], gains["ki" + suffix]], [1.0, 0.0])
    method = CONTROL_METHODS[spec.controller.discretization]
    return control.ss(control.sample_system(pi, spec.controller.sample_time_s, method=method))


def closed_loop_radius(
    spec: Spec,
    gains: dict[str, float],
    speed_kmh: float,
    plant_tau_s: float,
    *,
    plant_lever_m: float | None = None,
    plant_sensor_offset_m: float | None = None,
) -> float:
    """Largest eigenvalue modulus of the discrete closed loop (below 1: stable).

    Assembled in state space with python-control: the plant sampled by zero-order
    hold at ``plant_tau_s`` (s), its lever and sensor offset (m; None: the spec's) and
    ``speed_kmh`` (the actual speed), the PI blocks discretised as the spec says,
    ``z^-d``, the loop closed at the plant input; the feed-forward filter's pole (open
    loop, but part of the controller) is included.
    """
    ts = spec.controller.sample_time_s
    _, lever, offset = plant_parameters(spec, plant_tau_s, plant_lever_m, plant_sensor_offset_m)
    speed = kmh_to_m_s(speed_kmh)
    lateral = control.ss(control.sample_system(control.tf([offset, speed], [lever * plant_tau_s, lever, 0]), ts))
    angle = control.ss(control.sample_system(control.tf([1.0], [lever * plant_tau_s, lever]), ts))
    delay = control.ss(control.tf([1.0], [1.0] + [0.0] * spec.controller.delay_samples, ts))
    structure = spec.controller.structure
    if structure is Structure.F_PI:
        loop = lateral * _sampled_pi(gains, "", spec) * delay
    elif spec.controller.topology is Topology.CASCADE:
        loop = (lateral * _sampled_pi(gains, "1", spec) + angle) * _sampled_pi(gains, "2", spec) * delay
    else:
        loop = lateral * _sampled_pi(gains, "1", spec) * _sampled_pi(gains, "2", spec) * delay
    closed = control.feedback(loop, 1)
    radius = float(np.max(np.abs(np.linalg.eigvals(closed.A)))) if closed.nstates else 0.0
    if structure is not Structure.PII:
        method = CONTROL_METHODS[spec.controller.discretization]
        shaping = control.sample_system(control.tf([1.0], [gains["tau_f_s"], 1.0]), ts, method=method)
        radius = max(radius, float(np.max(np.abs(shaping.poles()))))
    if spec.controller.predicts_angle:  # the actuator model's pole, sampled as the plant is
        model = control.sample_system(control.tf([1.0], [spec.actuator.time_constant_s, 1.0]), ts, method="zoh")
        radius = max(radius, float(np.max(np.abs(model.poles()))))
    return radius


def _pi_block(gains: dict[str, float], suffix: str) -> control.TransferFunction:
    """``kp + ki / s`` from the gains ``kp<suffix>`` and ``ki<suffix>``."""
    return control.tf([gains["kp" + suffix], gains["ki" + suffix]], [1.0, 0.0])


def _loop_responses(spec: Spec, gains: dict[str, float], speed_kmh: float, plant: tuple[float, float, float]):
    """A function ``omega (rad/s) -> (S, noise, Ti or None, To, S_outer, S_inner or None, L)``,
    complex, on ``z = e^(j omega Ts)``: ``S_outer`` with the loop broken at the lateral
    reading (the inner loop closed), ``S_inner`` the inner loop alone (the outer one
    open), ``L`` the return ratio at the plant input; ``plant`` is the plant's tau (s),
    lever and sensor offset (m)."""
    require_gains(spec, gains)
    ts = spec.controller.sample_time_s
    method = CONTROL_METHODS[spec.controller.discretization]
    (tau, lever, offset), speed = plant, kmh_to_m_s(speed_kmh)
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
        controller = held * first if inner is None else held * first * inner(z)
        if inner is None or not cascade:  # F-PI, and series's C1 C2 G2 G1: one loop, no inner loop
            loop = controller * lateral
            sensitivity = 1 / (1 + loop)
            return sensitivity, controller * sensitivity, None, loop * sensitivity, sensitivity, None, loop
        second = inner(z)
        inner_open = held * second * angle
        loop = held * second * (first * lateral + angle)
        outer_open = first * held * second * lateral / (1 + inner_open)
        return (
            1 / (1 + loop),
            controller / (1 + loop),
            inner_open / (1 + inner_open),
            outer_open / (1 + outer_open),
            1 / (1 + outer_open),
            1 / (1 + inner_open),
            loop,
        )

    return responses


def inner_loop_radius(spec: Spec, gains: dict[str, float], plant_tau_s: float, plant_lever_m: float) -> float | None:
    """Largest pole modulus of the cascade's inner loop alone, the outer loop open (below 1:
    stable): ``z^-d C2 G2`` closed by python-control's ``feedback``, the plant sampled by
    zero-order hold at ``plant_tau_s`` (s) and ``plant_lever_m`` (m); None without an inner loop."""
    if not spec.controller.has_inner_loop:
        return None
    ts = spec.controller.sample_time_s
    angle = control.sample_system(control.tf([1.0], [plant_lever_m * plant_tau_s, plant_lever_m]), ts, method="zoh")
    delay = control.tf([1.0], [1.0] + [0.0] * spec.controller.delay_samples, ts)
    closed = control.feedback(delay * _sampled_pi(gains, "2", spec) * angle, 1)
    return float(np.max(np.abs(closed.poles())))


def _crossings(magnitude, low: float, high: float, level: float = 1.0, points: int = 4000) -> list[float]:
    """Every ``omega`` (rad/s) in ``[low, high]`` where ``magnitude`` crosses ``level``, in
    either direction: each sign change on a log grid, bisected (zooming 40-fold a pass)."""
    omegas = np.geomspace(low, high, points)
    above = magnitude(omegas) >= level
    found = []
    for index in np.nonzero(above[:-1] != above[1:])[0]:
        left, right = omegas[index], omegas[index + 1]
        start = above[index]
        while right - left > 1e-13 * right:
            grid = np.linspace(left, right, 41)
            changed = int(np.nonzero((magnitude(grid) >= level) != start)[0][0])
            left, right = grid[changed - 1], grid[changed]
        found.append(float((left + right) / 2))
    return found


def _delay_margin_s(loop, low: float, high: float) -> float:
    """The delay margin (s) of the return ratio ``loop`` (a function of omega, rad/s): the
    smallest over its gain crossovers ``omega_c`` of ``angle(-L(omega_c))``, taken in
    ``[0, 2 pi)``, over ``omega_c``; infinite without a crossover."""
    crossovers = _crossings(lambda omegas: np.abs(loop(omegas)), low, high)
    phases = [float(np.angle(-loop(np.array([omega]))[0])) % (2 * math.pi) for omega in crossovers]
    return min((phase / omega for phase, omega in zip(phases, crossovers, strict=True)), default=math.inf)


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


def _last_drop(magnitude, low: float, high: float, level: float = _HALF_POWER, points: int = 4000) -> float:
    """Highest ``omega`` (rad/s) in ``[low, high]`` where ``magnitude`` crosses ``level`` from
    above: above it the magnitude stays below ``level`` up to ``high``. Found on
    python-control's response over a log grid from the top down, then bisected
    (zooming 40-fold per pass) between the last sample at or above ``level`` and the
    next; inf when the magnitude is still at or above ``level`` at ``high``."""
    omegas = np.geomspace(low, high, points)
    values = magnitude(omegas)
    above = np.nonzero(values >= level)[0]
    if above.size == 0:
        return float(omegas[0])
    if above[-1] == omegas.size - 1:
        return math.inf
    left, right = omegas[above[-1]], omegas[above[-1] + 1]
    while right - left > 1e-13 * right:
        omegas = np.linspace(left, right, 41)
        index = int(np.nonzero(magnitude(omegas) >= level)[0][-1])
        left, right = omegas[index], omegas[min(index + 1, omegas.size - 1)]
    return float((left + right) / 2)


def frequency_figures(
    spec: Spec,
    gains: dict[str, float],
    speed_kmh: float,
    *,
    plant_tau_s: float | None = None,
    plant_lever_m: float | None = None,
    plant_sensor_offset_m: float | None = None,
) -> dict[str, float | None]:
    """Ms, noise gain and bandwidths of the discrete loop, computed with python-control.

    The plant is sampled by zero-order hold from ``G2 = 1/(L (tau s + 1))`` (stroke to
    angle) and ``G1 G2 = (D s + V) / (s L (tau s + 1))`` (stroke to reading); the PI
    blocks by backward differences or Tustin, as the spec says; the delay is
    ``z^-d``. The loop is broken at the plant input. The feed-forward is outside
    the loop, so none of these figures depends on its tau or L.

    Parameters are those of :func:`tuner.gate.simulate.simulate_run` (the plant's tau,
    lever and sensor offset), ``speed_kmh`` the actual speed.

    Returns
    -------
    dict
        ``max_sensitivity``, ``noise_gain`` and ``max_complementary_sensitivity``
        (peaks over ``0 < omega <= pi/Ts`` of ``|S|``, ``|C S|`` and ``|T_outer|``; the
        noise gain in m of stroke per m of reading; in series and F-PI ``T_outer`` is the
        one loop's ``L / (1 + L)``); ``inner_bandwidth_rad_s`` (None without an inner
        loop, in series and F-PI: rad/s where ``|T_inner|`` first falls below ``1/sqrt(2)``);
        ``outer_first_crossing_rad_s`` and ``outer_last_crossing_rad_s``, the first
        and the highest -3 dB crossing of ``|T_outer|`` (rad/s; python-control's
        ``bandwidth()`` gives the first only, so both are found here on its frequency
        response); ``outer_bandwidth_rad_s``, the one the spec's
        ``bandwidth_definition`` names; the commissioning margins (docs/figures.md):
        ``outer_max_sensitivity``, the peak of ``|1 / (1 + L_y)|`` with the loop broken at
        the lateral reading and the inner loop closed (in series and F-PI the one loop's
        Ms), ``inner_max_sensitivity``, the peak of ``|1 / (1 + L_i)|`` of the inner loop
        alone (infinite when it is unstable alone, None without an inner loop), and
        ``delay_margin_s`` (s) at the plant input, the smallest over the gain crossovers of
        the wrapped phase margin over the crossover frequency (:func:`_delay_margin_s`).
    """
    plant = plant_parameters(spec, plant_tau_s, plant_lever_m, plant_sensor_offset_m)
    responses = _loop_responses(spec, gains, speed_kmh, plant)
    inner_radius = inner_loop_radius(spec, gains, plant[0], plant[1])
    low, nyquist = 1e-4, math.pi / spec.controller.sample_time_s

    def part(index: int):
        return lambda omegas: np.abs(responses(omegas)[index])

    has_inner = spec.controller.structure is not Structure.F_PI and spec.controller.topology is Topology.CASCADE
    first, last = _first_drop(part(3), low, nyquist), _last_drop(part(3), low, nyquist)
    separation = spec.specs.bandwidth_definition is BandwidthDefinition.SEPARATION
    return {
        "max_sensitivity": _refined_peak(part(0), low, nyquist),
        "noise_gain": _refined_peak(part(1), low, nyquist),
        "max_complementary_sensitivity": _refined_peak(part(3), low, nyquist),
        "inner_bandwidth_rad_s": _first_drop(part(2), low, nyquist) if has_inner else None,
        "outer_first_crossing_rad_s": first,
        "outer_last_crossing_rad_s": last,
        "outer_bandwidth_rad_s": last if separation else first,
        "outer_max_sensitivity": _refined_peak(part(4), low, nyquist),
        "inner_max_sensitivity": None
        if inner_radius is None
        else (_refined_peak(part(5), low, nyquist) if inner_radius < 1 else math.inf),
        "delay_margin_s": _delay_margin_s(lambda omegas: responses(omegas)[6], low, nyquist),
    }


def continuous_bandwidths(spec: Spec, gains: dict[str, float], speed_kmh: float) -> dict[str, float | None]:
    """Inner and outer bandwidths (rad/s) of the continuous loop the paper analyses.

    No sampling and no delay: ``Ti = C2 G2 / (1 + C2 G2)`` and ``To = C1 Ti G1 /
    (1 + C1 Ti G1)`` (docs/model.md, the loop); for F-PI, ``To`` closes ``C G1 G2`` and
    the inner bandwidth is None. Each is where the magnitude first falls below
    ``1/sqrt(2)``; ``outer_last_crossing_rad_s`` is the highest frequency where
    ``|To|`` crosses it from above (on ``1e-4`` to ``1e5`` rad/s), and
    ``outer_first_crossing_rad_s`` repeats the first, so both definitions of the
    spec's ``bandwidth_definition`` are at hand.
    """
    require_gains(spec, gains)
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

    first = _first_drop(magnitude(outer_closed), 1e-4, 1e5)
    return {
        "inner_bandwidth_rad_s": None if inner_closed is None else _first_drop(magnitude(inner_closed), 1e-4, 1e5),
        "outer_bandwidth_rad_s": first,
        "outer_first_crossing_rad_s": first,
        "outer_last_crossing_rad_s": _last_drop(magnitude(outer_closed), 1e-4, 1e5),
    }

"""The gate's harsh physics on the design's side: the nonlinear sensor, the sensor's noise
and the exported controller's limits (docs/model.md, the gate's models in the tune).

:mod:`tuner.model.loop` is linear: the sensor of eq. 2, no limits, no noise. The
independent check (``tuner check``) also runs a *harsh* model and, at every corner of
the robustness box, a *perturbed* one: the nonlinear sensor of eq. 1 on the exact chord
geometry, white noise of ``robustness.sensor_noise_mm`` on every sampled reading
(``numpy.random.default_rng(robustness.noise_seed)``, one draw a period from the run's
start: the spec's own realisation, the one the gate draws) and the exported controller's
stroke and rate limits with their anti-windup. This module runs those models with the
design's own code, so that the tune can verify what the gate will judge:

* the controller is :class:`tuner.results.controller_reference.ReferenceController`, the
  exported controller itself, one run per numpy element;
* the plant is the design model's sampled-data plant: the angle ``theta`` exact under the
  zero-order hold of the applied stroke, ``beta`` on the design's first-order hold
  between its samples (:func:`tuner.model.track.build_scenario`, exact geometry), the
  lateral integral ``integral(V sin(theta + beta)) dt`` as the design model's exact
  integral of ``V (theta + beta)`` less ``V (eps - sin eps)`` by three-point
  Gauss-Legendre quadrature over each period; the reading is eq. 1 at each sample
  instant, ``g/2 (1 - cos eps) + D sin eps + integral``;
* the controller's measured ``beta`` is the true one scaled and lagged as the design
  model's (:mod:`tuner.model.loop`: linear between the last two samples).

With the linear sensor, no noise and no limits the runs are the design model's own
(:func:`tuner.model.evaluate.run_outputs`) to rounding (tests/model/test_harsh.py). Every run of
a call is stepped at once; each is its own (its gains, plant, speed, ``beta``, length).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from tuner.core.units import kmh_to_m_s
from tuner.model.scenarios import PlantModel
from tuner.model.track import build_scenario
from tuner.results.controller_law import ControllerDesign
from tuner.results.controller_reference import ReferenceController
from tuner.spec.schema import Curve, Disturbance, Spec

__all__ = ["DIVERGENCE_M", "HarshRun", "HarshFigures", "controller_design", "sensor_noise_m", "harsh_figures"]

DIVERGENCE_M = 1.0
"""A reading or a command beyond 1 m is a loop that has diverged (as the gate's)."""
_NODES = (0.5 - math.sqrt(15) / 10, 0.5, 0.5 + math.sqrt(15) / 10)  # Gauss-Legendre on [0, 1]
_WEIGHTS = (5 / 18, 8 / 18, 5 / 18)


@dataclass(frozen=True)
class HarshRun:
    """One run: the gains the controller runs (the schedule's at ``speed_kmh``), the
    scheduled speed (km/h), the plant model and the curve."""

    gains: Mapping[str, float]
    speed_kmh: float
    model: PlantModel
    curve: Curve


@dataclass(frozen=True)
class HarshFigures:
    """A run's peaks: the lateral reading (mm, without the noise), the applied stroke
    (mm), the actuator's rate ``L dtheta/dt`` (mm/s), the command before the limits (mm)
    over the commands applied within the run; whether the stroke limit cut one (it was
    the tighter bound on the side cut), and the largest change a period over ``Ts``
    (mm/s) a command asked for where the rate limit cut it (0: never). ``diverged``: the
    reading or the command passed :data:`DIVERGENCE_M` (every peak is then infinite)."""

    lateral_peak_mm: float
    stroke_peak_mm: float
    stroke_rate_peak_mm_s: float
    command_peak_mm: float
    stroke_cut: bool
    rate_cut_mm_s: float
    diverged: bool = False


def controller_design(spec: Spec, limits: bool = True) -> ControllerDesign:
    """The exported controller of ``spec`` (its structure, sampling, feed-forward model
    and, with ``limits``, the actuator's stroke and rate limits in m and m/s)."""
    actuator, control = spec.actuator, spec.controller
    stroke, rate = actuator.stroke_limit_mm, actuator.stroke_rate_limit_mm_s
    return ControllerDesign(
        structure=control.structure,
        topology=control.topology,
        feedforward=control.feedforward,
        sample_time_s=control.sample_time_s,
        delay_samples=control.delay_samples,
        discretization=control.discretization,
        tau_ff_s=actuator.time_constant_s,
        lever_ff_m=spec.vehicle.lever_m,
        stroke_limit_m=None if not limits or stroke is None else stroke / 1e3,
        stroke_rate_limit_m_s=None if not limits or rate is None else rate / 1e3,
    )


def sensor_noise_m(spec: Spec, periods: int) -> np.ndarray:
    """The sensor's noise (m) at the first ``periods`` sample instants of every run:
    ``robustness.sensor_noise_mm`` of white Gaussian noise drawn by
    ``numpy.random.default_rng(robustness.noise_seed)``, one draw a period (zeros without
    it). A shorter run reads the first draws of a longer one."""
    box = spec.robustness
    if box is None or box.sensor_noise_mm <= 0:
        return np.zeros(periods)
    return np.random.default_rng(box.noise_seed).normal(0.0, box.sensor_noise_mm / 1e3, periods)


def harsh_figures(
    spec: Spec,
    runs: Sequence[HarshRun],
    *,
    nonlinear_sensor: bool = True,
    noise: bool = True,
    limits: bool = True,
) -> list[HarshFigures]:
    """The peaks of every run of ``runs`` under the gate's harsh physics (the module's
    docstring), each switched off by its flag. Runs on the exact chord geometry."""
    if not runs:
        return []
    exact = spec
    if spec.track.disturbance is not Disturbance.EXACT:
        exact = spec.model_copy(update={"track": spec.track.model_copy(update={"disturbance": Disturbance.EXACT})})
    scenarios = [build_scenario(exact, run.speed_kmh * run.model.speed_scale, run.curve) for run in runs]
    steps = np.array([scenario.steps for scenario in scenarios])
    longest = int(steps.max())
    beta = np.empty((longest + 1, len(runs)))
    for index, scenario in enumerate(scenarios):  # a shorter run holds its last beta (unread)
        beta[: scenario.steps + 1, index] = scenario.beta_rad
        beta[scenario.steps + 1 :, index] = scenario.beta_rad[-1]
    disturbance = sensor_noise_m(spec, longest) if noise else np.zeros(longest)
    return _simulated(spec, runs, beta, steps, disturbance, nonlinear_sensor, limits)


def _column(runs: Sequence[HarshRun], value) -> np.ndarray:
    return np.array([value(run) for run in runs], float)


def _simulated(spec, runs, beta, steps, noise, nonlinear, limits) -> list[HarshFigures]:
    """Every run stepped together, period by period; the peaks over each run's own length."""
    ts, delay = spec.controller.sample_time_s, spec.controller.delay_samples
    tau = _column(runs, lambda run: spec.actuator.time_constant_s * run.model.tau_scale)
    lever = _column(runs, lambda run: spec.vehicle.lever_m * run.model.lever_scale)
    offset = _column(runs, lambda run: spec.vehicle.sensor_offset_m * run.model.sensor_offset_scale)
    speed = _column(runs, lambda run: kmh_to_m_s(run.speed_kmh * run.model.speed_scale))
    beta_scale = _column(runs, lambda run: run.model.beta_scale)
    lag = _column(runs, lambda run: run.model.beta_delay_s / ts)
    half_gauge = spec.vehicle.gauge_m / 2
    keys = spec.controller.gain_keys
    gains = {key: _column(runs, lambda run, key=key: float(run.gains[key])) for key in keys}
    design = controller_design(spec, limits)
    # the exported controller on arrays of runs (its annotations say floats: one run each)
    controller: Any = ReferenceController(design, cast(Any, lambda speed_kmh: gains))
    stroke_limit = math.inf if design.stroke_limit_m is None else design.stroke_limit_m
    rate_step = math.inf if design.stroke_rate_limit_m_s is None else design.stroke_rate_limit_m_s * ts
    count = len(runs)
    decay = np.exp(-ts / tau)
    hold = tau * (1 - decay)  # integral over a period of the angle's decaying part, per unit of it
    theta, integral = np.zeros(count), np.zeros(count)
    previous_beta = np.zeros(count)
    lateral, stroke, rate, command = (np.zeros(count) for _ in range(4))
    stroke_cut, rate_cut = np.zeros(count, bool), np.zeros(count)
    alive = np.ones(count, bool)
    applied_until = steps - delay  # the commands computed before this period are applied within the run
    nodes = [(node, weight, np.exp(-node * ts / tau)) for node, weight in zip(_NODES, _WEIGHTS, strict=True)]
    with np.errstate(all="ignore"):
        for period in range(int(steps.max())):
            running = period < steps
            now, following = beta[period], beta[period + 1]
            attack = theta + now
            if nonlinear:
                reading = half_gauge * (1 - np.cos(attack)) + offset * np.sin(attack) + integral
            else:
                reading = offset * attack + integral
            measured_beta = beta_scale * (now - lag * (now - previous_beta))
            before = controller.command_m
            applied = controller.step(reading + noise[period], measured_beta, 0.0, theta)
            asked, cut = controller.asked_m, controller.cut
            healthy = np.isfinite(reading) & (np.abs(reading) <= DIVERGENCE_M) & (np.abs(asked) <= DIVERGENCE_M)
            alive &= healthy | ~running
            counted = running & alive
            lateral = np.where(counted, np.maximum(lateral, np.abs(reading)), lateral)
            stroke = np.where(counted, np.maximum(stroke, np.abs(applied)), stroke)
            actuator = (applied - lever * theta) / tau
            rate = np.where(counted, np.maximum(rate, np.abs(actuator)), rate)
            if limits:
                used = counted & (period < applied_until)
                command = np.where(used, np.maximum(command, np.abs(asked)), command)
                cut = np.asarray(cut)
                by_rate = np.where(cut > 0, before + rate_step < stroke_limit, before - rate_step > -stroke_limit)
                by_rate &= cut != 0
                stroke_cut |= used & (cut != 0) & ~by_rate
                asked_rate = np.abs(asked - before) / ts
                rate_cut = np.where(used & by_rate, np.maximum(rate_cut, asked_rate), rate_cut)
            # the plant over the period: theta exact under the held stroke, beta linear
            target = applied / lever
            integral_next = integral + speed * (hold * theta + (ts - hold) * target + ts * (now + following) / 2)
            if nonlinear:
                integral_next = integral_next - speed * ts * _sine_correction(nodes, theta, target, now, following)
            theta = decay * theta + (1 - decay) * target
            integral = integral_next
            previous_beta = now
            if not alive.any():
                break
    return _figures(alive, lateral, stroke, rate, command if limits else stroke, stroke_cut, rate_cut)


def _sine_correction(nodes, theta, target, now: np.ndarray, following: np.ndarray) -> np.ndarray:
    """The period's integral of ``x - sin(x)`` of the sensor's angle over the quadrature
    ``nodes`` (node, weight, the angle's decay to it): what the nonlinear sensor of eq. 1
    takes off the linear integral, per unit of speed and period."""
    correction = np.zeros_like(theta)
    for node, weight, fall in nodes:
        inside = target + (theta - target) * fall + now + node * (following - now)
        correction = correction + weight * (inside - np.sin(inside))
    return correction


def _figures(alive, lateral, stroke, rate, command, stroke_cut, rate_cut) -> list[HarshFigures]:
    """Each run's figures from its peaks (m, m/s); a run that diverged has infinite peaks."""
    figures = []
    for index in range(len(alive)):
        if not alive[index]:
            figures.append(HarshFigures(math.inf, math.inf, math.inf, math.inf, False, 0.0, diverged=True))
            continue
        figures.append(
            HarshFigures(
                lateral_peak_mm=1e3 * float(lateral[index]),
                stroke_peak_mm=1e3 * float(stroke[index]),
                stroke_rate_peak_mm_s=1e3 * float(rate[index]),
                command_peak_mm=1e3 * float(command[index]),
                stroke_cut=bool(stroke_cut[index]),
                rate_cut_mm_s=1e3 * float(rate_cut[index]),
            )
        )
    return figures

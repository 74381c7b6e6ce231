"""Derivatives of a figure that is a maximum, one local maximum ("branch") at a time.

The lateral peak and Ms are maxima: of ``|y_k|`` over the samples of a run and of
``|S|`` over frequency. Each is smooth in a parameter only while the same local
maximum stays the largest. This module finds every local maximum that comes within
:data:`BRANCH_GAP` of the largest, and gives for each its value and its derivatives
with respect to the gains and the physical parameters; :mod:`tuner.design.sensitivity`
turns them into elasticities and decides where the maximum switches branch.

The lateral peak is taken over :data:`PHASES` sampling phases: the run is repeated
with the curve's entry delayed by ``j / PHASES`` of a controller period (``j = 0 ..
PHASES - 1``) and the figure is the mean of the runs' peaks. The slope of one run's
peak jumps at every sample boundary that a parameter moving the curve against the
sampling instants (the wheelbase, the speed) carries the peak across; the mean over
phases keeps a small ripple only. The maximum over phases was measured too and is not
as good: over 0.05% steps of the wheelbase at 12 km/h on R = 50 m its slope with 8
phases ranges over 0.30 to 0.63, the mean's over 0.39 to 0.43.

Parameters that leave ``beta`` alone (the gains, ``tau``, ``D``, ``L``) are
differentiated exactly: CasADi reverse sweeps through the loop, one per phase and
branch, averaged over the phases. The wheelbase and the speed move ``beta`` in time,
and the loop sees ``beta`` through its samples (a first-order hold between them):
each run's peak then also depends on where the kinks of ``beta`` (a pivot entering or
leaving the arc) fall between two samples. An exact derivative at fixed phases misses
that dependence (measured at 18 km/h on R = 20 m for the tuned t2000 gains: +0.455
against +0.489 from differences of the phase mean at 0.1% to 1%), so those two are
central differences of the phase mean over :data:`TIMING_STEP`, a step that moves the
kinks across a few samples; their step dependence is measured in the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from tuner.model.evaluate import design_plant, peak_frequency
from tuner.model.loop import PLANT_KEYS, LoopModel
from tuner.model.track import STEP_BLOCK, Scenario, beta_of_time
from tuner.spec.schema import Spec

__all__ = [
    "BRANCH_GAP",
    "PHASES",
    "TIMING_STEP",
    "Branch",
    "lateral_branches",
    "peak_gradient_function",
    "sensitivity_branches",
    "sensitivity_gradient_function",
]

PHASES = 4
"""Sampling phases of the lateral peak (the entry delayed by ``j / PHASES`` of ``Ts``).

Measured on t2000 (tuned gains, every grid point): the elasticities with 4 phases
agree with those with 8 and 16 within 0.003; 8 take twice the time."""

BRANCH_GAP = 0.05
"""Local maxima within this fraction of the largest are followed as branches."""

TIMING_STEP = 0.01
"""Relative step of the central differences in the wheelbase and the speed (1%)."""

_WINDOW = 25  # samples either side of a lateral branch's peak, at most
_FREQUENCY_POINTS = 3000


@dataclass(frozen=True)
class Branch:
    """One local maximum of a figure and its derivatives.

    Parameters
    ----------
    where
        Its abscissa: time (s from the run's start) for the lateral peak, frequency
        (rad/s) for Ms.
    value
        Its value (mm for the lateral peak, phase mean; Ms dimensionless).
    d_gains
        Derivative of ``value`` with respect to each gain (value units per gain unit).
    d_log
        Derivative of ``ln value`` with respect to ``ln p`` (the elasticity) for
        ``tau_s``, ``sensor_offset_m``, ``lever_m``, ``wheelbase_m`` and ``speed_kmh``
        (the tram's speed at fixed gains, the track traversed at that speed).
    """

    where: float
    value: float
    d_gains: np.ndarray
    d_log: dict[str, float]


@lru_cache(maxsize=64)
def peak_gradient_function(model: LoopModel, steps: int) -> ca.Function:
    """``(gains, plant, W[3 x steps], weights[steps]) -> (weights . y, d/dgains, d/dplant)``.

    ``y`` (m) is the lateral reading of :meth:`LoopModel.simulator`; both derivatives
    come from one reverse sweep. Built once per model and run length.
    """
    gains = ca.MX.sym("gains", len(model.gain_keys))
    plant = ca.MX.sym("plant", len(PLANT_KEYS))
    inputs = ca.MX.sym("W", 3, steps)
    weights = ca.MX.sym("weights", steps)
    value = ca.mtimes(model.simulator(steps)(gains, plant, inputs)[0, :], weights)
    gradient = ca.gradient(value, ca.vertcat(gains, plant))
    gain_count = len(model.gain_keys)
    return ca.Function(
        "lateral_peak_gradient",
        [gains, plant, inputs, weights],
        [value, gradient[:gain_count], gradient[gain_count:]],
        ["gains", "plant", "W", "weights"],
        ["value", "d_gains", "d_plant"],
    )


@lru_cache(maxsize=16)
def sensitivity_gradient_function(model: LoopModel) -> ca.Function:
    """``(gains, plant, omega_rad_s) -> (|S|^2, d|S|^2/dgains, d|S|^2/dplant)`` at fixed ``omega``."""
    gains = ca.SX.sym("gains", len(model.gain_keys))
    plant = ca.SX.sym("plant", len(PLANT_KEYS))
    omega = ca.SX.sym("omega")
    sensitivity2 = model.frequency(gains, plant, omega)[0]
    return ca.Function(
        "sensitivity_gradient",
        [gains, plant, omega],
        [sensitivity2, ca.jacobian(sensitivity2, gains).T, ca.jacobian(sensitivity2, plant).T],
        ["gains", "plant", "omega"],
        ["sensitivity2", "d_gains", "d_plant"],
    )


def _local_maxima(values: np.ndarray, gap: float) -> list[int]:
    """Indices of the local maxima of ``values`` within ``gap`` (a fraction) of the largest."""
    inner = (values[1:-1] >= values[:-2]) & (values[1:-1] > values[2:])
    indices = [int(i) + 1 for i in np.nonzero(inner)[0]]
    largest = int(np.argmax(values))
    if largest not in indices:  # a maximum at either end of the range
        indices.append(largest)
    return sorted(i for i in indices if values[i] >= (1 - gap) * values[largest])


def _windows(peaks: list[int], size: int) -> list[tuple[int, int]]:
    """Sample ranges ``[start, stop)`` of the branches: half-way to the neighbours,
    at most :data:`_WINDOW` samples either side."""
    windows = []
    for i, peak in enumerate(peaks):
        low = (peaks[i - 1] + peak) // 2 + 1 if i > 0 else 0
        high = (peak + peaks[i + 1]) // 2 + 1 if i + 1 < len(peaks) else size
        windows.append((max(low, peak - _WINDOW), min(high, peak + _WINDOW + 1)))
    return windows


def _phase_runs(spec, model, gains, speed_kmh, wheelbase_m, scenario, steps, phases) -> tuple[np.ndarray, np.ndarray]:
    """``|y|`` (m), ``(phases, steps)``, of the runs at a speed and wheelbase whose entry is
    delayed by ``phases[j] Ts``, and their inputs ``W`` ``(phases, 3, steps)``."""
    ts = scenario.sample_time_s
    times = np.arange(steps + 1)[None, :] * ts - phases[:, None] * ts
    beta = beta_of_time(spec, speed_kmh, scenario.curve, times.ravel(), wheelbase_m=wheelbase_m).reshape(times.shape)
    zeros = np.zeros((phases.size, 1, steps))
    inputs = np.concatenate([zeros, beta[:, None, :-1], beta[:, None, 1:]], axis=1)
    plant = design_plant(spec, speed_kmh)
    simulate = model.simulator(steps)
    return np.abs(np.vstack([np.array(simulate(gains, plant, w))[0] for w in inputs])), inputs


def _matched_peaks(magnitude: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Per run (row) the value of the local maximum nearest each of ``centres`` (samples)."""
    values = np.empty((magnitude.shape[0], centres.size))
    for j, run in enumerate(magnitude):
        maxima = np.array(_local_maxima(run, 1.0))
        nearest = maxima[np.abs(maxima[None, :] - centres[:, None]).argmin(axis=1)]
        values[j] = run[nearest]
    return values


def lateral_branches(
    spec: Spec, model: LoopModel, gains: np.ndarray, lateral: np.ndarray, scenario: Scenario, phases: np.ndarray
) -> tuple[float, list[Branch], int]:
    """The phase-mean lateral peak (mm), its branches and which one holds the maximum.

    ``lateral`` is ``y`` (m) of the scenario's run (phase 0), from which the branches
    are found. Every phase is run up to the last branch's window only: elsewhere
    ``|y|`` stays more than :data:`BRANCH_GAP` below the peak, farther than a
    fraction of a period's shift can move it.

    Returns
    -------
    tuple
        ``(figure_mm, branches, active)``: the mean over phases of each run's
        largest ``|y|``, one :class:`Branch` per local maximum (``where`` is the
        peak's time in phase 0), and the index of the branch holding the maximum in
        most phases. The active branch's derivatives are those of the figure.
    """
    ts, lead = scenario.sample_time_s, spec.track.lead_s
    speed, wheelbase = scenario.speed_kmh, spec.vehicle.wheelbase_m
    magnitude = np.abs(lateral)
    peaks = _local_maxima(magnitude, BRANCH_GAP)
    windows = _windows(peaks, magnitude.size)
    # a slower run reaches each peak later: (t - lead) grows by 1 / (1 - step)
    latest = lead / ts + (windows[-1][1] - lead / ts) / (1 - TIMING_STEP)
    steps = min(scenario.steps, STEP_BLOCK * math.ceil((latest + _WINDOW) / STEP_BLOCK))
    runs, inputs = _phase_runs(spec, model, gains, speed, wheelbase, scenario, steps, phases)
    plant = design_plant(spec, speed)
    gradient_of = peak_gradient_function(model, steps)
    gain_count = len(model.gain_keys)
    values = np.empty((phases.size, len(peaks)))
    gradients = np.empty((phases.size, len(peaks), gain_count + len(PLANT_KEYS)))
    for j, run in enumerate(runs):
        for b, (start, stop) in enumerate(windows):
            k = start + int(np.argmax(run[start:stop]))
            weights = np.zeros(steps)
            weights[k] = 1.0
            signed, d_gains, d_plant = gradient_of(gains, plant, inputs[j], weights)
            sign = math.copysign(1.0, float(signed))
            values[j, b] = abs(float(signed))
            gradients[j, b] = sign * np.concatenate([np.array(d_gains).ravel(), np.array(d_plant).ravel()])
    holder = np.argmax(values, axis=1)
    rows = np.arange(phases.size)
    active = int(np.bincount(holder, minlength=len(peaks)).argmax())
    centres = np.array([start + int(np.argmax(magnitude[start:stop])) for start, stop in windows], dtype=float)
    log_differences = {}
    for key, runs_at in (
        ("wheelbase_m", lambda sign: (speed, wheelbase * (1 + sign * TIMING_STEP), centres)),
        (
            "speed_kmh",
            lambda sign: (
                speed * (1 + sign * TIMING_STEP),
                wheelbase,
                lead / ts + (centres - lead / ts) / (1 + sign * TIMING_STEP),
            ),
        ),
    ):
        sides = []
        for sign in (1, -1):
            moved_speed, moved_wheelbase, moved_centres = runs_at(sign)
            moved, _ = _phase_runs(spec, model, gains, moved_speed, moved_wheelbase, scenario, steps, phases)
            peaks_at = _matched_peaks(moved, moved_centres)
            sides.append(peaks_at.mean(axis=0))
        log_differences[key] = np.log(sides[0] / sides[1]) / (2 * TIMING_STEP)
    branches = []
    for b, peak in enumerate(peaks):
        mean_values, mean_gradient = values[:, b], gradients[:, b].mean(axis=0)
        if b == active:  # the figure: each phase's largest peak
            mean_values, mean_gradient = values[rows, holder], gradients[rows, holder].mean(axis=0)
        value = float(mean_values.mean())
        d_plant = mean_gradient[gain_count:]
        d_log = {key: float(plant[i] * d_plant[i] / value) for i, key in enumerate(PLANT_KEYS[:3])}
        for key, per_branch in log_differences.items():
            d_log[key] = float(per_branch[b])
        branches.append(Branch(peak * ts, 1e3 * value, 1e3 * mean_gradient[:gain_count], d_log))
    return branches[active].value, branches, active


def sensitivity_branches(model: LoopModel, gains: np.ndarray, plant: np.ndarray) -> tuple[list[Branch], int]:
    """Ms and its local maxima over frequency, with their derivatives (envelope theorem:
    ``d|S(w*)|`` at the peak frequency held fixed); the second item is the index of
    the largest, refined as :func:`tuner.model.evaluate.peak_frequency` does."""
    nyquist = math.pi / model.sample_time_s
    omegas = np.logspace(-3, math.log10(nyquist), _FREQUENCY_POINTS)
    magnitude = np.sqrt(np.array(model.frequency_map(omegas.size)(gains, plant, omegas[None, :])[0]).ravel())
    peaks = _local_maxima(magnitude, BRANCH_GAP)
    largest = int(np.argmax(magnitude[peaks]))
    frequencies = [float(omegas[i]) for i in peaks]
    frequencies[largest] = peak_frequency(model, gains, plant, 0)[0]
    gradient_of = sensitivity_gradient_function(model)
    branches = []
    for omega in frequencies:
        value2, d_gains, d_plant = (np.array(v).ravel() for v in gradient_of(gains, plant, omega))
        scale = 1.0 / (2.0 * float(value2[0]))  # d ln|S| = d|S|^2 / (2 |S|^2)
        d_log = {key: float(plant[i] * d_plant[i] * scale) for i, key in enumerate(PLANT_KEYS[:3])}
        d_log["wheelbase_m"] = 0.0  # the wheelbase does not enter S
        d_log["speed_kmh"] = float(plant[3] * d_plant[3] * scale)
        value = math.sqrt(float(value2[0]))
        branches.append(Branch(omega, value, d_gains * value * scale, d_log))
    return branches, largest

"""The two maxima the sensitivity tables differentiate, with their exact derivatives.

The lateral peak of a run is the largest ``|y_k|`` over its samples. Moving the wheelbase
or the speed moves the curve's entry and exit against the sampling instants, and the
sampled peak follows a sawtooth. Measured on a one-gain-set F-PII series design
(tests/data/sensitivity/fpii.yaml and its gains) at 20 km/h on R = 60 m: its slope with
respect to ln P alternates between +1.07 and -0.12 within each 0.85% of P (the change
that moves the rear pivot's entry by one period), so that the differences over 1% give
+0.41 for an increase and +0.53 for a decrease. What the sensitivities differentiate
instead is the peak's mean over :data:`PHASES` sampling phases: the run repeated with the
curve's entry delayed by ``j / PHASES`` of a period (``j = 0 .. PHASES - 1``), each run's
largest ``|y_k|``, averaged. Phase 0 is the run whose peak ``tuner analyze`` prints. On
the same point the mean's slope is +0.501 for a 1% increase and +0.512 for a 1% decrease.

Ms is the peak of ``|S|`` over frequency as :func:`tuner.model.evaluate.peak_frequency`
refines it, the figure ``tuner analyze`` prints.

Both are maxima: each is differentiable where one sample (one frequency) holds it, and
there its derivative is that sample's (the envelope theorem for Ms). Those derivatives
are exact CasADi sweeps through the loop, with respect to the gains and to the
``plant`` input of :mod:`tuner.model.loop`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import casadi as ca
import numpy as np

from tuner.model.evaluate import peak_frequency, run_outputs, scenario_inputs
from tuner.model.loop import PLANT_KEYS, LoopModel
from tuner.model.track import beta_of_time, build_scenario
from tuner.spec.schema import Curve, Spec

__all__ = [
    "PHASES",
    "LateralPeak",
    "SensitivityPeak",
    "lateral_peak",
    "lateral_peak_gradient",
    "phase_inputs",
    "sensitivity_peak",
    "sensitivity_gradient",
    "sensitivity_valley",
    "top_peak",
    "TOP_GAP",
]

PHASES = 4
"""Sampling phases of the lateral peak's mean (the entry delayed by ``j / PHASES`` of ``Ts``)."""

TOP_GAP = 0.05
"""Local maxima of ``|y|`` within this fraction of the largest are the run's peaks."""

_VALLEY = 1e-3  # a dip of ``|S|`` of this fraction below both ends parts two local maxima
_VALLEY_POINTS = 64  # frequencies the valley between two peaks of |S| is looked for at


@dataclass(frozen=True)
class LateralPeak:
    """The lateral peak of one run and of its phase-delayed repeats.

    Parameters
    ----------
    magnitude_m
        ``|y_k|`` (m), one row per phase (row 0: the run ``tuner analyze`` evaluates).
    inputs
        The runs' ``W`` inputs of :mod:`tuner.model.loop`, ``(phases, 3, steps)``.
    sample_time_s
        The controller period (s).
    """

    magnitude_m: np.ndarray
    inputs: np.ndarray
    sample_time_s: float

    @property
    def indices(self) -> np.ndarray:
        """Per phase the sample holding the peak."""
        return np.argmax(self.magnitude_m, axis=1)

    @property
    def peaks_mm(self) -> np.ndarray:
        """Per phase the run's peak (mm)."""
        return 1e3 * self.magnitude_m.max(axis=1)

    @property
    def mean_mm(self) -> float:
        """The peak's mean over the phases (mm): the figure the tables differentiate."""
        return float(self.peaks_mm.mean())

    @property
    def printed_mm(self) -> float:
        """Phase 0's peak (mm): ``lateral_peak_mm`` as ``tuner analyze`` prints it."""
        return float(self.peaks_mm[0])

    def times_s(self) -> np.ndarray:
        """Per phase the time of its peak (s from the run's start, the entry delay included)."""
        phases = self.magnitude_m.shape[0]
        return (self.indices + np.arange(phases) / phases) * self.sample_time_s


def phase_inputs(
    spec: Spec, speed_kmh: float, curve: Curve, wheelbase_m: float, phases: int = PHASES
) -> tuple[np.ndarray, float]:
    """The ``W`` inputs of :mod:`tuner.model.loop`, ``(phases, 3, steps)``, of the runs of one
    curve at a speed (km/h) and wheelbase (m) whose entry is delayed by ``j / phases`` of a
    period, as long as the run :func:`tuner.model.track.build_scenario` builds; and ``Ts`` (s)."""
    scenario = build_scenario(spec, speed_kmh, curve, wheelbase_m=wheelbase_m)
    ts, steps = scenario.sample_time_s, scenario.steps
    delays = np.arange(phases) / phases
    times = np.arange(steps + 1)[None, :] * ts - delays[:, None] * ts
    beta = beta_of_time(spec, speed_kmh, curve, times.ravel(), wheelbase_m=wheelbase_m).reshape(times.shape)
    inputs = np.stack([scenario_inputs(replace(scenario, beta_rad=row)) for row in beta])
    inputs.setflags(write=False)
    return inputs, ts


def lateral_peak(
    model: LoopModel, gains: np.ndarray, plant: np.ndarray, inputs: np.ndarray, sample_time_s: float
) -> LateralPeak:
    """The runs of :func:`phase_inputs`' ``inputs`` under ``gains`` and ``plant``
    (:func:`tuner.model.evaluate.run_outputs`, as the figures run them)."""
    magnitude = np.abs(np.vstack([run_outputs(model, gains, plant, w)[0] for w in inputs]))
    return LateralPeak(magnitude, inputs, sample_time_s)


@lru_cache(maxsize=64)
def _peak_gradient_function(model: LoopModel, steps: int) -> ca.Function:
    """``(gains, plant, W[3 x steps], weights[steps]) -> (weights . y, d/dgains, d/dplant)``,
    one reverse sweep through :meth:`LoopModel.simulator`."""
    gains = ca.MX.sym("gains", len(model.gain_keys))
    plant = ca.MX.sym("plant", len(PLANT_KEYS))
    inputs = ca.MX.sym("W", 3, steps)
    weights = ca.MX.sym("weights", steps)
    value = ca.mtimes(model.simulator(steps)(gains, plant, inputs)[0, :], weights)
    gradient = ca.gradient(value, ca.vertcat(gains, plant))
    count = len(model.gain_keys)
    return ca.Function(
        "lateral_peak_gradient",
        [gains, plant, inputs, weights],
        [value, gradient[:count], gradient[count:]],
        ["gains", "plant", "W", "weights"],
        ["value", "d_gains", "d_plant"],
    )


def lateral_peak_gradient(
    model: LoopModel, gains: np.ndarray, plant: np.ndarray, peak: LateralPeak
) -> tuple[np.ndarray, np.ndarray]:
    """Derivatives of :attr:`LateralPeak.mean_mm` (mm per unit) with respect to the gains
    and to the loop's ``plant`` entries: the mean over phases of the derivative of each
    phase's peak sample, exact where that sample holds the peak."""
    steps = int(peak.inputs.shape[2])
    gradient_of = _peak_gradient_function(model, steps)
    d_gains, d_plant = np.zeros(gains.size), np.zeros(len(PLANT_KEYS))
    for inputs, index in zip(peak.inputs, peak.indices, strict=True):
        weights = np.zeros(steps)
        weights[index] = 1.0
        signed, by_gain, by_plant = gradient_of(gains, plant, inputs, weights)
        sign = math.copysign(1.0, float(signed))
        d_gains += sign * np.array(by_gain).ravel()
        d_plant += sign * np.array(by_plant).ravel()
    phases = peak.inputs.shape[0]
    return 1e3 * d_gains / phases, 1e3 * d_plant / phases


def top_peak(values: np.ndarray, index: float) -> int:
    """The local maximum of ``values`` within :data:`TOP_GAP` of the largest that lies
    nearest to sample ``index`` (a fraction of a sample allowed): the peak a sample
    near ``index`` belongs to."""
    inner = np.nonzero((values[1:-1] >= values[:-2]) & (values[1:-1] > values[2:]))[0] + 1
    tops = [int(i) for i in inner if values[i] >= (1 - TOP_GAP) * values.max()]
    tops.append(int(np.argmax(values)))  # the largest, also where it lies at either end
    return min(tops, key=lambda top: abs(top - index))


@dataclass(frozen=True)
class SensitivityPeak:
    """Ms and where it peaks (rad/s)."""

    frequency_rad_s: float
    value: float


def sensitivity_peak(model: LoopModel, gains: np.ndarray, plant: np.ndarray) -> SensitivityPeak:
    """Ms as ``tuner analyze`` prints it (:func:`tuner.model.evaluate.peak_frequency`)."""
    omega, squared = peak_frequency(model, gains, plant, 0)
    return SensitivityPeak(omega, math.sqrt(squared))


@lru_cache(maxsize=16)
def _sensitivity_gradient_function(model: LoopModel) -> ca.Function:
    """``(gains, plant, omega_rad_s) -> (|S|^2, d|S|^2/dgains, d|S|^2/dplant)`` at fixed ``omega``."""
    gains = ca.SX.sym("gains", len(model.gain_keys))
    plant = ca.SX.sym("plant", len(PLANT_KEYS))
    omega = ca.SX.sym("omega")
    squared = model.frequency(gains, plant, omega)[0]
    return ca.Function(
        "sensitivity_gradient",
        [gains, plant, omega],
        [squared, ca.jacobian(squared, gains).T, ca.jacobian(squared, plant).T],
        ["gains", "plant", "omega"],
        ["sensitivity2", "d_gains", "d_plant"],
    )


def sensitivity_gradient(
    model: LoopModel, gains: np.ndarray, plant: np.ndarray, peak: SensitivityPeak
) -> tuple[np.ndarray, np.ndarray]:
    """Derivatives of Ms with respect to the gains and the ``plant`` entries: those of
    ``|S|`` at the peak frequency held fixed (the envelope theorem)."""
    squared, d_gains, d_plant = (
        np.array(v).ravel() for v in _sensitivity_gradient_function(model)(gains, plant, peak.frequency_rad_s)
    )
    scale = 1.0 / (2.0 * math.sqrt(float(squared[0])))  # d|S| = d|S|^2 / (2 |S|)
    return scale * d_gains, scale * d_plant


def sensitivity_valley(model: LoopModel, gains: np.ndarray, plant: np.ndarray, first: float, second: float) -> bool:
    """Whether ``|S|`` dips by more than 0.1% below its values at two frequencies (rad/s)
    between them: they are the tops of different local maxima."""
    if first == second:
        return False
    omegas = np.geomspace(min(first, second), max(first, second), _VALLEY_POINTS)
    squared = np.array(model.frequency_map(omegas.size)(gains, plant, omegas[None, :])[0]).ravel()
    magnitude = np.sqrt(squared)
    return float(magnitude.min()) < (1 - _VALLEY) * min(float(magnitude[0]), float(magnitude[-1]))

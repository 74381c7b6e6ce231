"""Elasticities of the lateral peak and of Ms at every grid point (issue 4).

The elasticity of a figure ``f`` with respect to a parameter ``p`` is
``e = (p / f) df/dp = d ln f / d ln p``: a 1% change of ``p`` changes ``f`` by about
``e`` %. Parameters are the structure's gains (:attr:`tuner.loop.LoopModel.gain_keys`,
``tau_f_s`` included) and the physical plant: actuator time constant ``tau_s``,
sensor offset ``sensor_offset_m`` (D), lever ``lever_m`` (L) and wheelbase
``wheelbase_m`` (P).

A plant-parameter elasticity moves the physical plant only: the controller, its
feed-forward model (the ``tau_ff_s`` and ``lever_ff_m`` entries of the plant vector)
included, stays at the spec's values, so the derivative is taken with respect to
plant entries 0..2 alone.

Derivatives come from CasADi on the one symbolic loop of :mod:`tuner.loop`:

* lateral peak ``max_k |y_k|``: at its (unique) maximising sample ``k*`` the
  derivative is ``sign(y_k*) dy_k*/dp``, one reverse-mode gradient of
  ``weights . y`` (``weights`` one-hot at ``k*``) with respect to the gains, the
  plant and the input ``W`` together. The wheelbase enters only through ``beta``:
  ``dy_k*/dP = sum (dy_k*/dW) (dW/dP)``, with ``dW/dP`` of the numpy track geometry
  by a central difference (relative step 1e-6); the chain through the loop is exact;
* Ms ``= max_w |S(w)|``: by the envelope theorem its derivative is ``d|S(w*)|/dp``
  at the peak frequency ``w*`` held fixed, from the jacobian of ``|S|^2``. The
  wheelbase does not enter ``S``: its elasticity is 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from tuner.figures import PointFigures, design_plant, evaluate, gain_vector, peak_frequency, scenario_inputs
from tuner.loop import PLANT_KEYS, LoopModel, loop_model
from tuner.spec import Spec, check_gain_keys
from tuner.track import Scenario, beta_of_time, build_scenario

__all__ = [
    "PLANT_PARAMETER_KEYS",
    "SENSITIVITY_FIGURES",
    "PointSensitivity",
    "parameter_keys",
    "peak_gradient_function",
    "sensitivity_gradient_function",
    "wheelbase_input_derivative",
    "sensitivity_table",
]

PLANT_PARAMETER_KEYS = ("tau_s", "sensor_offset_m", "lever_m", "wheelbase_m")
"""Physical parameters the figures are differentiated by; the first three are plant
entries 0..2 of :data:`tuner.loop.PLANT_KEYS`, the wheelbase acts through ``beta``."""

SENSITIVITY_FIGURES = ("lateral_peak_mm", "max_sensitivity")
"""The figures whose elasticities are tabulated."""

_PLANT_ENTRIES = tuple(PLANT_KEYS.index(key) for key in PLANT_PARAMETER_KEYS[:3])
_WHEELBASE_RELATIVE_STEP = 1e-6


def parameter_keys(model: LoopModel) -> tuple[str, ...]:
    """The parameters of the elasticities: the model's gain keys, then :data:`PLANT_PARAMETER_KEYS`."""
    return (*model.gain_keys, *PLANT_PARAMETER_KEYS)


@dataclass(frozen=True)
class PointSensitivity:
    """The figures at one grid point and the elasticities of two of them.

    Parameters
    ----------
    figures
        Every figure of DESIGN.md section 4 at the point (:func:`tuner.figures.evaluate`).
    gains
        The gains the point was evaluated with (their provenance), in the loop's order.
    lateral_peak
        Elasticity (dimensionless) of ``lateral_peak_mm`` with respect to each key of
        :func:`parameter_keys`; NaN where the loop is unstable.
    max_sensitivity
        The same for Ms (``max_sensitivity``); 0 for the wheelbase.
    peak_time_s
        Time (s from the run's start) of the sample where ``|y|`` peaks.
    peak_frequency_rad_s
        Frequency (rad/s) where ``|S|`` peaks.
    """

    figures: PointFigures
    gains: dict[str, float] = field(default_factory=dict)
    lateral_peak: dict[str, float] = field(default_factory=dict)
    max_sensitivity: dict[str, float] = field(default_factory=dict)
    peak_time_s: float = math.nan
    peak_frequency_rad_s: float = math.nan

    @property
    def speed_kmh(self) -> float:
        """Speed of the point (km/h)."""
        return self.figures.speed_kmh

    @property
    def radius_m(self) -> float:
        """Curve radius of the point (m)."""
        return self.figures.radius_m

    def elasticities(self, figure: str) -> dict[str, float]:
        """The elasticities of ``figure``, one of :data:`SENSITIVITY_FIGURES`."""
        if figure == "lateral_peak_mm":
            return self.lateral_peak
        if figure == "max_sensitivity":
            return self.max_sensitivity
        raise ValueError(f"figure: expected one of {', '.join(SENSITIVITY_FIGURES)}, got {figure!r}")


@lru_cache(maxsize=32)
def peak_gradient_function(model: LoopModel, steps: int) -> ca.Function:
    """``(gains, plant, W[3 x steps], weights[steps]) -> (weights . y, d/dgains, d/dplant, d/dW)``.

    ``y`` (m) is the lateral reading of :meth:`LoopModel.simulator`; the three
    derivatives come from one reverse-mode sweep. Built once per model and run length.
    """
    gains = ca.MX.sym("gains", len(model.gain_keys))
    plant = ca.MX.sym("plant", len(PLANT_KEYS))
    inputs = ca.MX.sym("W", 3, steps)
    weights = ca.MX.sym("weights", steps)
    lateral = model.simulator(steps)(gains, plant, inputs)[0, :]
    value = ca.mtimes(lateral, weights)
    variables = ca.vertcat(gains, plant, ca.vec(inputs))
    gradient = ca.gradient(value, variables)
    gain_count, plant_count = len(model.gain_keys), len(PLANT_KEYS)
    return ca.Function(
        "lateral_peak_gradient",
        [gains, plant, inputs, weights],
        [
            value,
            gradient[:gain_count],
            gradient[gain_count : gain_count + plant_count],
            ca.reshape(gradient[gain_count + plant_count :], 3, steps),
        ],
        ["gains", "plant", "W", "weights"],
        ["value", "d_gains", "d_plant", "d_W"],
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


def wheelbase_input_derivative(spec: Spec, scenario: Scenario) -> np.ndarray:
    """``dW/dP`` (1/m in ``beta``), ``3 x N``: the derivative of the loop's input with
    respect to the wheelbase at the scenario's sample instants.

    ``beta`` is plain numpy geometry (Newton's method on the chord), so this one
    derivative is a central difference with relative step 1e-6 of the wheelbase, at
    fixed sample times; the chain through the loop stays exact.
    """
    wheelbase = spec.vehicle.wheelbase_m
    step = _WHEELBASE_RELATIVE_STEP * wheelbase
    times = np.arange(scenario.steps + 1) * scenario.sample_time_s
    upper, lower = (
        beta_of_time(spec, scenario.speed_kmh, scenario.curve, times, wheelbase_m=wheelbase + sign * step)
        for sign in (1, -1)
    )
    derivative = (upper - lower) / (2 * step)
    return np.vstack([np.zeros(scenario.steps), derivative[:-1], derivative[1:]])


def _lateral_peak_elasticities(
    spec: Spec, model: LoopModel, gains: np.ndarray, plant: np.ndarray, scenario: Scenario
) -> tuple[dict[str, float], float]:
    inputs = scenario_inputs(scenario)
    lateral = np.array(model.simulator(scenario.steps)(gains, plant, inputs))[0]
    peak_index = int(np.argmax(np.abs(lateral)))
    weights = np.zeros(scenario.steps)
    weights[peak_index] = math.copysign(1.0, lateral[peak_index])
    value, d_gains, d_plant, d_inputs = peak_gradient_function(model, scenario.steps)(gains, plant, inputs, weights)
    peak = float(value)
    d_gains, d_plant = np.array(d_gains).ravel(), np.array(d_plant).ravel()
    d_wheelbase = float(np.sum(np.array(d_inputs) * wheelbase_input_derivative(spec, scenario)))
    elasticities = {key: float(gains[i] * d_gains[i] / peak) for i, key in enumerate(model.gain_keys)}
    for key, entry in zip(PLANT_PARAMETER_KEYS[:3], _PLANT_ENTRIES, strict=True):
        elasticities[key] = float(plant[entry] * d_plant[entry] / peak)
    elasticities["wheelbase_m"] = float(spec.vehicle.wheelbase_m * d_wheelbase / peak)
    return elasticities, float(peak_index * scenario.sample_time_s)


def _max_sensitivity_elasticities(
    model: LoopModel, gains: np.ndarray, plant: np.ndarray
) -> tuple[dict[str, float], float]:
    omega, _ = peak_frequency(model, gains, plant, 0)
    value, d_gains, d_plant = sensitivity_gradient_function(model)(gains, plant, omega)
    # d ln|S| = d|S|^2 / (2 |S|^2)
    scale = 1.0 / (2.0 * float(value))
    d_gains, d_plant = np.array(d_gains).ravel(), np.array(d_plant).ravel()
    elasticities = {key: float(gains[i] * d_gains[i] * scale) for i, key in enumerate(model.gain_keys)}
    for key, entry in zip(PLANT_PARAMETER_KEYS[:3], _PLANT_ENTRIES, strict=True):
        elasticities[key] = float(plant[entry] * d_plant[entry] * scale)
    elasticities["wheelbase_m"] = 0.0
    return elasticities, omega


def _unknown(model: LoopModel) -> dict[str, float]:
    return dict.fromkeys(parameter_keys(model), math.nan)


def sensitivity_table(spec: Spec, gains: dict[str, float]) -> list[PointSensitivity]:
    """Figures and elasticities of ``gains`` at every speed x curve of the spec.

    Parameters
    ----------
    spec
        The spec: plant, controller configuration, grid and track.
    gains
        The structure's gains (``controller.gains`` keys; ``tau_f_s`` in s).

    Raises
    ------
    ValueError
        When ``gains`` lacks a key of the structure or has one it does not use.

    Returns
    -------
    list of PointSensitivity
        One per grid point, speeds outer and curves inner as in
        :func:`tuner.figures.evaluate`. Elasticities are dimensionless; where the
        loop is unstable they are NaN.
    """
    check_gain_keys(gains, spec.controller.structure, "gains")
    model = loop_model(spec.controller)
    vector = gain_vector(model, gains)
    used = {key: float(value) for key, value in zip(model.gain_keys, vector, strict=True)}
    evaluation = evaluate(spec, gains)
    grid = [(speed, curve) for speed in spec.operating.speeds_kmh for curve in spec.track.curves]
    at_speed: dict[float, tuple[dict[str, float], float]] = {}
    rows = []
    for point, (speed, curve) in zip(evaluation.points, grid, strict=True):
        if point.spectral_radius >= 1:
            rows.append(PointSensitivity(point, used, _unknown(model), _unknown(model)))
            continue
        plant = design_plant(spec, speed)
        if speed not in at_speed:  # Ms depends on the speed only
            at_speed[speed] = _max_sensitivity_elasticities(model, vector, plant)
        ms_elasticities, omega = at_speed[speed]
        peak_elasticities, peak_time = _lateral_peak_elasticities(
            spec, model, vector, plant, build_scenario(spec, speed, curve)
        )
        rows.append(PointSensitivity(point, used, peak_elasticities, dict(ms_elasticities), peak_time, omega))
    return rows

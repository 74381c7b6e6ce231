"""What the sensitivity tables differentiate, and how a parameter moves: the definition
that ``tuner analyze --elasticity KEY`` prints and :mod:`tuner.design.sensitivity` tabulates.

The elasticity of a figure ``f`` with respect to a parameter ``p`` is
``e = (p / f) df/dp = d ln f / d ln p``: a 1% change of ``p`` changes ``f`` by about
``e`` %. The figures are Ms as ``tuner analyze`` prints it and the lateral peak's mean
over :data:`tuner.model.peaks.PHASES` sampling phases (:mod:`tuner.model.peaks` says why).
Parameters are the structure's gains (:attr:`tuner.model.loop.LoopModel.gain_keys`,
``tau_f_s`` included), the physical plant: actuator time constant ``tau_s``, sensor
offset ``sensor_offset_m`` (D), lever ``lever_m`` (L), wheelbase ``wheelbase_m`` (P),
and the tram's speed ``speed_kmh`` (V at fixed gains: the plant's speed and the time the
track takes to traverse). With a gain schedule a further one, ``speed_kmh_scheduled``,
moves the speed with the gains interpolated at it as the controller does
(:func:`tuner.results.interpolation.interpolate`).

A plant parameter moves the physical plant only: the controller, its feed-forward model
``tau_ff_s``, ``lever_ff_m`` included, stays at the spec's values, as the spec's
robustness box scales them (:class:`tuner.model.scenarios.PlantModel`). The wheelbase
moves the track's geometry, the speed the plant and the track's timing.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from tuner.model.evaluate import gain_vector, spectral_radius
from tuner.model.loop import LoopModel, loop_model
from tuner.model.peaks import PHASES, LateralPeak, SensitivityPeak, lateral_peak, phase_inputs, sensitivity_peak
from tuner.model.scenarios import PlantModel, model_plant
from tuner.results.interpolation import interpolate
from tuner.results.sensitivity_file import SCHEDULED_SPEED_KEY, SENSITIVITY_FIGURES
from tuner.spec.schema import Spec, check_gain_keys

__all__ = [
    "ABSOLUTE_TOLERANCE",
    "PLANT_PARAMETER_KEYS",
    "RELATIVE_TOLERANCE",
    "STEP",
    "Difference",
    "DifferenceRow",
    "Moved",
    "ParameterMoves",
    "figure_differences",
    "gains_function",
    "moved_figures",
    "parameter_keys",
    "tolerance",
]

PLANT_PARAMETER_KEYS = ("tau_s", "sensor_offset_m", "lever_m", "wheelbase_m", "speed_kmh")
"""Physical parameters the figures are differentiated by, after the gains."""

STEP = 0.01
"""Relative step of the differences (1%): the range over which a printed slope holds."""

RELATIVE_TOLERANCE = 0.05
ABSOLUTE_TOLERANCE = 0.02
"""A slope agrees with a difference within 5% of the difference or 0.02, the larger."""

_SCALES = {"tau_s": "tau_scale", "sensor_offset_m": "sensor_offset_scale", "lever_m": "lever_scale"}


def tolerance(central: float) -> float:
    """How far (dimensionless) an elasticity may lie from the central difference
    ``central``: :data:`RELATIVE_TOLERANCE` of it or :data:`ABSOLUTE_TOLERANCE`."""
    return max(RELATIVE_TOLERANCE * abs(central), ABSOLUTE_TOLERANCE)


def parameter_keys(model: LoopModel, scheduled: bool = False) -> tuple[str, ...]:
    """The parameters of the elasticities: the model's gain keys, :data:`PLANT_PARAMETER_KEYS`,
    and with ``scheduled`` :data:`SCHEDULED_SPEED_KEY`."""
    return (*model.gain_keys, *PLANT_PARAMETER_KEYS, *((SCHEDULED_SPEED_KEY,) if scheduled else ()))


@dataclass(frozen=True)
class Moved:
    """The figures at one grid speed with one parameter scaled.

    Parameters
    ----------
    gains, plant
        The loop's inputs (the gains in the model's order; ``plant`` as
        :mod:`tuner.model.loop` orders it).
    lateral
        One :class:`~tuner.model.peaks.LateralPeak` per curve of the spec; empty when
        the loop is unstable.
    sensitivity
        Ms and its frequency; None when the loop is unstable.
    """

    gains: np.ndarray
    plant: np.ndarray
    lateral: tuple[LateralPeak, ...]
    sensitivity: SensitivityPeak | None

    def value(self, figure: str, curve: int) -> float:
        """The phase-mean lateral peak (mm) on curve ``curve``, or Ms; inf when unstable."""
        if self.sensitivity is None:
            return math.inf
        if figure == "lateral_peak_mm":
            return self.lateral[curve].mean_mm
        return self.sensitivity.value


class ParameterMoves:
    """:func:`moved_figures` at one spec and gains, for many parameters and speeds: each
    run's ``beta`` is computed once (it depends on the speed and the wheelbase only)."""

    def __init__(self, spec: Spec, model: LoopModel, gains_at: Callable[[float], Mapping[str, float]], phases: int):
        self.spec, self.model, self.gains_at, self.phases = spec, model, gains_at, phases
        self._inputs: dict[tuple[float, float], list[tuple[np.ndarray, float]]] = {}

    def _runs(self, speed_kmh: float, wheelbase_m: float) -> list[tuple[np.ndarray, float]]:
        found = self._inputs.get((speed_kmh, wheelbase_m))
        if found is None:
            found = [
                phase_inputs(self.spec, speed_kmh, curve, wheelbase_m, self.phases) for curve in self.spec.track.curves
            ]
            self._inputs[(speed_kmh, wheelbase_m)] = found
        return found

    def moved(self, speed_kmh: float, key: str | None = None, factor: float = 1.0) -> Moved:
        """:func:`moved_figures` of this spec and these gains."""
        spec, model = self.spec, self.model
        speed, scales, wheelbase = speed_kmh, {}, spec.vehicle.wheelbase_m
        if key == SCHEDULED_SPEED_KEY:
            speed = speed_kmh * factor
        elif key == "speed_kmh":
            scales["speed_scale"] = factor
        elif key == "wheelbase_m":
            wheelbase = wheelbase * factor
        elif key in _SCALES:
            scales[_SCALES[key]] = factor
        gains = gain_vector(model, dict(self.gains_at(speed)))
        if key in model.gain_keys:
            gains[model.gain_keys.index(key)] *= factor
        plant_model = PlantModel(**scales)
        plant = model_plant(spec, speed, plant_model)
        if spectral_radius(model, gains, plant) >= 1:
            return Moved(gains, plant, (), None)
        runs = self._runs(speed * plant_model.speed_scale, wheelbase)
        lateral = tuple(lateral_peak(model, gains, plant, inputs, ts) for inputs, ts in runs)
        return Moved(gains, plant, lateral, sensitivity_peak(model, gains, plant))


def moved_figures(
    spec: Spec,
    model: LoopModel,
    gains_at: Callable[[float], Mapping[str, float]],
    speed_kmh: float,
    key: str | None = None,
    factor: float = 1.0,
    *,
    phases: int = PHASES,
) -> Moved:
    """The figures at grid speed ``speed_kmh`` (km/h) with parameter ``key`` times ``factor``.

    ``gains_at(V)`` gives the gains the controller runs at speed ``V``: fixed, or the
    schedule's. A gain key scales that gain; ``tau_s``, ``sensor_offset_m`` and
    ``lever_m`` scale the physical plant (``tuner.model.scenarios.PlantModel``), the
    controller's feed-forward model staying nominal; ``wheelbase_m`` scales the track's
    wheelbase; ``speed_kmh`` the true speed (plant and track) with the gains of
    ``speed_kmh``; ``speed_kmh_scheduled`` the speed with the gains of the moved speed.
    ``key`` None: the nominal figures.
    """
    return ParameterMoves(spec, model, gains_at, phases).moved(speed_kmh, key, factor)


@dataclass(frozen=True)
class Difference:
    """A figure at ``p (1 - STEP)``, ``p`` and ``p (1 + STEP)`` and its elasticities from them."""

    minus: float
    nominal: float
    plus: float
    step: float = STEP

    @property
    def central(self) -> float:
        """``(f+ - f-) / (2 STEP f)``; NaN where a side is not finite."""
        return self._ratio(self.plus - self.minus, 2)

    @property
    def up(self) -> float:
        """``(f+ - f) / (STEP f)``: the slope for an increase."""
        return self._ratio(self.plus - self.nominal, 1)

    @property
    def down(self) -> float:
        """``(f - f-) / (STEP f)``: the slope for a decrease."""
        return self._ratio(self.nominal - self.minus, 1)

    def _ratio(self, change: float, steps: int) -> float:
        if not all(math.isfinite(v) for v in (self.minus, self.nominal, self.plus)):
            return math.nan
        return change / (steps * self.step * self.nominal)


@dataclass(frozen=True)
class DifferenceRow:
    """One grid point of ``tuner analyze --elasticity KEY``: per figure of
    :data:`SENSITIVITY_FIGURES` its :class:`Difference`, and the one-phase lateral
    peak ``tuner analyze`` prints (mm) at the same three values of ``key``."""

    speed_kmh: float
    radius_m: float
    key: str
    differences: dict[str, Difference]
    printed_lateral_mm: tuple[float, float, float]


def _printed(moved: Moved, curve: int) -> float:
    return moved.lateral[curve].printed_mm if moved.sensitivity is not None else math.inf


def _difference(sides: tuple[Moved, Moved, Moved], figure: str, curve: int, step: float) -> Difference:
    minus, nominal, plus = (moved.value(figure, curve) for moved in sides)
    return Difference(minus, nominal, plus, step)


def gains_function(spec: Spec, gains, schedule) -> tuple[Callable[[float], dict[str, float]], bool]:
    """``(gains_at, scheduled)``: the gains at a speed (km/h), fixed or the schedule's
    (exactly one of ``gains`` and ``schedule``), checked against the structure's keys."""
    if (gains is None) == (schedule is None):
        raise ValueError("gains, schedule: expected exactly one of them")
    if schedule is None:
        check_gain_keys(dict(gains), spec.controller.structure, "gains")
        return (lambda speed: dict(gains)), False
    check_gain_keys(interpolate(schedule, spec.operating.speeds_kmh[0]), spec.controller.structure, "schedule")
    return (lambda speed: interpolate(schedule, speed)), True


def figure_differences(
    spec: Spec,
    key: str,
    gains: Mapping[str, float] | None = None,
    schedule: Sequence[Mapping[str, float]] | None = None,
    *,
    step: float = STEP,
    phases: int = PHASES,
) -> list[DifferenceRow]:
    """What ``tuner analyze --elasticity KEY`` prints: at every speed x curve the two
    figures at ``key`` times ``1 - step``, 1 and ``1 + step`` (:func:`moved_figures`).

    Raises
    ------
    ValueError
        ``key`` is not one of :func:`parameter_keys`, or both or neither of ``gains``
        and ``schedule`` are given.
    """
    gains_at, scheduled = gains_function(spec, gains, schedule)
    model = loop_model(spec.controller)
    keys = parameter_keys(model, scheduled)
    if key not in keys:
        raise ValueError(f"key: expected one of {', '.join(keys)}, got {key!r}")
    figures, rows = ParameterMoves(spec, model, gains_at, phases), []
    for speed in spec.operating.speeds_kmh:
        lower, middle, upper = (figures.moved(speed, key, factor) for factor in (1 - step, 1.0, 1 + step))
        sides = (lower, middle, upper)
        for index, curve in enumerate(spec.track.curves):
            rows.append(
                DifferenceRow(
                    speed,
                    curve.radius_m,
                    key,
                    {figure: _difference(sides, figure, index, step) for figure in SENSITIVITY_FIGURES},
                    (_printed(lower, index), _printed(middle, index), _printed(upper, index)),
                )
            )
    return rows

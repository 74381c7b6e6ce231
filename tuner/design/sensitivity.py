"""Elasticities of the lateral peak and of Ms at every grid point.

The elasticity of a figure ``f`` with respect to a parameter ``p`` is
``e = (p / f) df/dp = d ln f / d ln p``: a 1% change of ``p`` changes ``f`` by about
``e`` %. Parameters are the structure's gains (:attr:`tuner.model.loop.LoopModel.gain_keys`,
``tau_f_s`` included), the physical plant: actuator time constant ``tau_s``, sensor
offset ``sensor_offset_m`` (D), lever ``lever_m`` (L), wheelbase ``wheelbase_m`` (P),
and the tram's speed ``speed_kmh`` (V at fixed gains: the plant's speed and the time the
track takes to traverse). With a gain schedule a further column, ``speed_kmh_scheduled``,
moves the speed with the gains interpolated at it as the controller does
(:func:`tuner.results.interpolation.interpolate`).

Each parameter moves as :func:`moved_figures` moves it, which is also what
``tuner analyze --elasticity KEY`` prints: a plant parameter moves the physical plant
only (the controller, its feed-forward model ``tau_ff_s``, ``lever_ff_m`` included,
stays at the spec's values, as in the spec's robustness box), the wheelbase the track's
geometry, the speed the plant and the track's timing.

The figures are Ms as ``tuner analyze`` prints it and the lateral peak's mean over
:data:`tuner.model.peaks.PHASES` sampling phases (:mod:`tuner.model.peaks` says why),
which ``tuner analyze --elasticity`` prints (its ``--json`` adds the one-phase peak). An entry is
the exact derivative (CasADi, through the loop) where the loop's expression takes the
parameter: the gains, tau, D, L, and the speed for Ms. It is the central difference over
+-:data:`STEP` where the parameter moves the track in time (the wheelbase and the speed
for the lateral peak) and for the scheduled speed (the interpolation is piecewise linear).

An entry is a slope only if it holds over +-:data:`STEP`: it and both one-sided
differences lie within :func:`tolerance` of the central difference (to
:data:`SLOPE_SHARE` of it, so that an independent difference finds the same). Any other
entry is marked non-smooth with the reason (the maximum moves to another peak of
``|y|`` or of ``|S|``, a breakpoint of the schedule, the loop unstable on one side, or
the slope changing within the range) and both one-sided values. The design model is
linear: no saturation.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from tuner.model.evaluate import evaluate, gain_vector, spectral_radius
from tuner.model.loop import PLANT_KEYS, LoopModel, loop_model
from tuner.model.peaks import (
    PHASES,
    LateralPeak,
    SensitivityPeak,
    lateral_peak,
    lateral_peak_gradient,
    phase_inputs,
    sensitivity_gradient,
    sensitivity_peak,
    sensitivity_valley,
    top_peak,
)
from tuner.model.scenarios import PlantModel, model_plant
from tuner.results.interpolation import interpolate
from tuner.spec.schema import Spec, check_gain_keys
from tuner.spec.verdicts import PointFigures

__all__ = [
    "ABSOLUTE_TOLERANCE",
    "PLANT_PARAMETER_KEYS",
    "RELATIVE_TOLERANCE",
    "SCHEDULED_SPEED_KEY",
    "SENSITIVITY_FIGURES",
    "SLOPE_SHARE",
    "STEP",
    "Difference",
    "DifferenceRow",
    "Moved",
    "PointSensitivity",
    "figure_differences",
    "is_slope",
    "moved_figures",
    "parameter_keys",
    "sensitivity_table",
    "tolerance",
]

PLANT_PARAMETER_KEYS = ("tau_s", "sensor_offset_m", "lever_m", "wheelbase_m", "speed_kmh")
"""Physical parameters the figures are differentiated by, after the gains."""

SCHEDULED_SPEED_KEY = "speed_kmh_scheduled"
"""The speed with the schedule's gains following it (only with a schedule)."""

SENSITIVITY_FIGURES = ("lateral_peak_mm", "max_sensitivity")
"""The figures whose elasticities are tabulated (the lateral peak as its phase mean)."""

STEP = 0.01
"""Relative step of the differences (1%): the range over which a printed slope holds."""

RELATIVE_TOLERANCE = 0.05
ABSOLUTE_TOLERANCE = 0.02
"""A slope agrees with a difference within 5% of the difference or 0.02, the larger."""

SLOPE_SHARE = 0.9
"""Share of :func:`tolerance` within which the table prints an entry as a slope."""

_SCALES = {"tau_s": "tau_scale", "sensor_offset_m": "sensor_offset_scale", "lever_m": "lever_scale"}
_EXACT_PLANT = ("tau_s", "sensor_offset_m", "lever_m")  # entries 0..2 of the loop's plant input
_SPEED_ENTRY = PLANT_KEYS.index("speed_m_s")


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


class _Figures:
    """:func:`moved_figures` at one spec and gains, each run's ``beta`` computed once
    (it depends on the speed and the wheelbase only)."""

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
    return _Figures(spec, model, gains_at, phases).moved(speed_kmh, key, factor)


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


def _gains_at(spec: Spec, gains, schedule) -> tuple[Callable[[float], dict[str, float]], bool]:
    """The gains at a speed, checked against the structure's keys, and whether they are a schedule."""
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
    gains_at, scheduled = _gains_at(spec, gains, schedule)
    model = loop_model(spec.controller)
    keys = parameter_keys(model, scheduled)
    if key not in keys:
        raise ValueError(f"key: expected one of {', '.join(keys)}, got {key!r}")
    figures, rows = _Figures(spec, model, gains_at, phases), []
    for speed in spec.operating.speeds_kmh:
        sides = tuple(figures.moved(speed, key, factor) for factor in (1 - step, 1.0, 1 + step))
        for index, curve in enumerate(spec.track.curves):
            rows.append(
                DifferenceRow(
                    speed,
                    curve.radius_m,
                    key,
                    {figure: _difference(sides, figure, index, step) for figure in SENSITIVITY_FIGURES},
                    tuple(_printed(moved, index) for moved in sides),
                )
            )
    return rows


@dataclass(frozen=True)
class PointSensitivity:
    """The figures at one grid point and the elasticities of two of them.

    Parameters
    ----------
    figures
        Every figure of docs/figures.md at the point (:func:`tuner.model.evaluate.evaluate`).
    gains
        The gains the point was evaluated with (the schedule's at this speed, if any).
    lateral_peak
        Elasticity (dimensionless) of the lateral peak's phase mean with respect to each
        key of :func:`parameter_keys`; NaN where the loop is unstable. Where the entry
        is in ``non_smooth`` it is not a slope over +-:data:`STEP`.
    max_sensitivity
        The same for Ms (``max_sensitivity``); 0 for the wheelbase.
    peak_time_s
        Time (s from the run's start) of the sample where ``|y|`` peaks (phase 0).
    peak_frequency_rad_s
        Frequency (rad/s) where ``|S|`` peaks.
    lateral_peak_phase_mean_mm
        The lateral peak (mm) averaged over the sampling phases: the figure whose
        elasticities ``lateral_peak`` holds.
    non_smooth
        Per figure, the keys whose elasticity is not a slope, each with its reason.
    differences
        Per figure and key the :class:`Difference` over +-:data:`STEP` the entry was
        judged by (its one-sided values are the ``non_smooth`` reasons' numbers).
    """

    figures: PointFigures
    gains: dict[str, float] = field(default_factory=dict)
    lateral_peak: dict[str, float] = field(default_factory=dict)
    max_sensitivity: dict[str, float] = field(default_factory=dict)
    peak_time_s: float = math.nan
    peak_frequency_rad_s: float = math.nan
    lateral_peak_phase_mean_mm: float = math.nan
    non_smooth: dict[str, dict[str, str]] = field(default_factory=dict)
    differences: dict[str, dict[str, Difference]] = field(default_factory=dict)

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

    def smooth(self, figure: str, key: str) -> bool:
        """Whether the elasticity of ``figure`` to ``key`` is a slope (not marked non-smooth)."""
        return key not in self.non_smooth.get(figure, {})


def _exact(model: LoopModel, moved: Moved, value: float, d_gains: np.ndarray, d_plant: np.ndarray, keys) -> dict:
    """Exact elasticities from the derivatives of a figure of value ``value``."""
    result = {key: moved.gains[i] * d_gains[i] / value for i, key in enumerate(model.gain_keys)}
    for key in _EXACT_PLANT:
        index = PLANT_KEYS.index(key)
        result[key] = moved.plant[index] * d_plant[index] / value
    return {key: float(v) for key, v in result.items() if key in keys}


def _side_word(sign: int) -> str:
    return f"{100 * STEP:g}% {'higher' if sign > 0 else 'lower'}"


def _moved_peak(
    model: LoopModel, nominal: Moved, sides: dict[int, Moved], figure: str, curve: int, key: str, entry: float
):
    """Why the figure is not one sample's maximum over the range: the loop unstable on a
    side, the maximum on another peak of ``|y|`` (any phase) or of ``|S|``, or on a sample
    of ``|y|`` two or more periods away; None if none of these. ``entry``: the sample
    (a fraction allowed) where the front pivot enters the curve."""
    for sign, moved in sides.items():
        if moved.sensitivity is None:
            return f"the loop is unstable when {key} is {_side_word(sign)}"
    shifted = None
    for sign, moved in sides.items():
        if figure == "max_sensitivity":
            here, there = nominal.sensitivity.frequency_rad_s, moved.sensitivity.frequency_rad_s
            if sensitivity_valley(model, nominal.gains, nominal.plant, here, there):
                return (
                    f"the peak of |S| moves from {here:.4g} rad/s to another at {there:.4g} rad/s "
                    f"when {key} is {_side_word(sign)}"
                )
            continue
        base, other = nominal.lateral[curve], moved.lateral[curve]
        runs, ts = base.magnitude_m, base.sample_time_s
        # the moved run's sample in the nominal run's time: a faster run reaches each point
        # of the track sooner after the entry; a longer wheelbase moves the rear pivot's
        # events by a few samples only
        speed_ratio = moved.plant[_SPEED_ENTRY] / nominal.plant[_SPEED_ENTRY]
        for phase, (here, there) in enumerate(zip(base.indices, other.indices, strict=True)):
            where = f"(sampling phase {phase}/{runs.shape[0]}) when {key} is {_side_word(sign)}"
            mapped = entry + (int(there) - entry) * speed_ratio
            peak = top_peak(runs[phase], mapped)
            if peak != top_peak(runs[phase], int(here)):
                return (
                    f"the largest |y| moves from the peak at {here * ts:.3g} s to the one at {peak * ts:.3g} s {where}"
                )
            fixed_timing = key in model.gain_keys or key in _EXACT_PLANT  # the track does not move in time
            if fixed_timing and shifted is None and abs(int(there) - int(here)) >= 2:
                shifted = (
                    f"the sample holding the largest |y| moves from {here * ts:.3g} s to {there * ts:.3g} s {where}"
                )
    return shifted


def _breakpoint(schedule, speed_kmh: float) -> str | None:
    """A breakpoint of the schedule within +-STEP of the speed (km/h), where the gains' slope changes."""
    inside = [float(row["speed_kmh"]) for row in schedule]
    inside = [speed for speed in inside if speed_kmh * (1 - STEP) <= speed <= speed_kmh * (1 + STEP)]
    if not inside:
        return None
    if speed_kmh in inside:
        return f"{speed_kmh:g} km/h is a breakpoint of the schedule, where the gains' slope changes"
    return (
        f"the schedule's breakpoint at {inside[0]:g} km/h, where the gains' slope changes, "
        f"lies within +-{100 * STEP:g}%"
    )


def is_slope(value: float, difference: Difference) -> bool:
    """Whether ``value`` and both one-sided differences lie within :data:`SLOPE_SHARE` of
    :func:`tolerance` of the central difference."""
    central = difference.central
    if not all(math.isfinite(v) for v in (value, central, difference.up, difference.down)):
        return False
    allowed = SLOPE_SHARE * tolerance(central)
    return max(abs(value - central), abs(difference.up - central), abs(difference.down - central)) <= allowed


def _reason(moved: str | None, breakpoint: str | None, value: float, difference: Difference) -> str:
    """The reason of a non-smooth entry (every cause found), with both one-sided values."""
    central, allowed = difference.central, SLOPE_SHARE * tolerance(difference.central)
    causes = [cause for cause in (moved, breakpoint) if cause is not None]
    one_sided = max(abs(difference.up - central), abs(difference.down - central))
    if math.isfinite(central) and abs(value - central) > allowed and one_sided <= allowed:
        causes.append(f"the slope at the point, {value:+.3f}, is not that over +-{100 * STEP:g}% ({central:+.3f})")
    if not causes:
        causes.append(f"the slope changes within +-{100 * STEP:g}%")
    sides = [
        f"{v:+.3f} for a {100 * STEP:g}% {word}"
        for v, word in ((difference.up, "increase"), (difference.down, "decrease"))
        if math.isfinite(v)
    ]
    return "; ".join(causes) + (f": e = {', '.join(sides)}" if sides else "")


def _judged(
    model: LoopModel,
    nominal: Moved,
    sides,
    figure: str,
    curve: int,
    exact: dict[str, float],
    keys,
    breakpoint,
    entry: float,
) -> tuple[dict[str, float], dict[str, str], dict[str, Difference]]:
    """Per key the entry, the reason where it is not a slope, and its difference."""
    entries, reasons, differences = {}, {}, {}
    for key in keys:
        minus, plus = sides[key][-1], sides[key][1]
        difference = Difference(minus.value(figure, curve), nominal.value(figure, curve), plus.value(figure, curve))
        value = exact.get(key, difference.central)
        entries[key], differences[key] = value, difference
        if not is_slope(value, difference):
            moved = _moved_peak(model, nominal, sides[key], figure, curve, key, entry)
            reasons[key] = _reason(moved, breakpoint if key == SCHEDULED_SPEED_KEY else None, value, difference)
    return entries, reasons, differences


def sensitivity_table(
    spec: Spec,
    gains: Mapping[str, float] | None = None,
    schedule: Sequence[Mapping[str, float]] | None = None,
    *,
    phases: int = PHASES,
) -> list[PointSensitivity]:
    """Figures and elasticities at every speed x curve of the spec.

    Parameters
    ----------
    spec
        The spec: plant, controller configuration, grid and track.
    gains
        Fixed gains (``controller.gains`` keys; ``tau_f_s`` in s). Give this or ``schedule``.
    schedule
        A gain schedule: breakpoints ``{speed_kmh, <gain keys>}`` with increasing speeds
        (km/h), interpolated as :func:`tuner.results.interpolation.interpolate` does. Each grid
        speed is evaluated with the schedule's gains there, and the table gains the
        ``speed_kmh_scheduled`` column.
    phases
        Sampling phases the lateral peak is averaged over.

    Raises
    ------
    ValueError
        When both or neither of ``gains`` and ``schedule`` are given, or the gains lack a
        key of the structure or have one it does not use.

    Returns
    -------
    list of PointSensitivity
        One per grid point, speeds outer and curves inner as in
        :func:`tuner.model.evaluate.evaluate`. Elasticities are dimensionless; where the
        loop is unstable they are NaN.
    """
    gains_at, scheduled = _gains_at(spec, gains, schedule)
    model = loop_model(spec.controller)
    keys = parameter_keys(model, scheduled)
    figures, rows = _Figures(spec, model, gains_at, phases), []
    for speed in spec.operating.speeds_kmh:
        nominal = figures.moved(speed)
        used = {key: float(value) for key, value in zip(model.gain_keys, nominal.gains, strict=True)}
        points = evaluate(spec, used, speeds_kmh=[speed]).points
        if nominal.sensitivity is None:
            unknown = dict.fromkeys(keys, math.nan)
            rows += [PointSensitivity(point, used, dict(unknown), dict(unknown)) for point in points]
            continue
        sides = {key: {sign: figures.moved(speed, key, 1 + sign * STEP) for sign in (1, -1)} for key in keys}
        breakpoint = _breakpoint(schedule, speed) if scheduled else None
        entry = spec.track.lead_s / spec.controller.sample_time_s
        ms = nominal.sensitivity
        d_gains, d_plant = sensitivity_gradient(model, nominal.gains, nominal.plant, ms)
        ms_exact = _exact(model, nominal, ms.value, d_gains, d_plant, keys)
        ms_exact["wheelbase_m"] = 0.0  # the wheelbase does not enter S
        ms_exact["speed_kmh"] = float(nominal.plant[_SPEED_ENTRY] * d_plant[_SPEED_ENTRY] / ms.value)
        ms_judged = _judged(model, nominal, sides, "max_sensitivity", 0, ms_exact, keys, breakpoint, entry)
        for index, point in enumerate(points):
            peak = nominal.lateral[index]
            d_gains, d_plant = lateral_peak_gradient(model, nominal.gains, nominal.plant, peak)
            exact = _exact(model, nominal, peak.mean_mm, d_gains, d_plant, keys)
            lateral = _judged(model, nominal, sides, "lateral_peak_mm", index, exact, keys, breakpoint, entry)
            marked = (("lateral_peak_mm", lateral[1]), ("max_sensitivity", ms_judged[1]))
            rows.append(
                PointSensitivity(
                    point,
                    used,
                    lateral[0],
                    dict(ms_judged[0]),
                    float(peak.indices[0] * peak.sample_time_s),
                    ms.frequency_rad_s,
                    peak.mean_mm,
                    {figure: dict(found) for figure, found in marked if found},
                    {"lateral_peak_mm": lateral[2], "max_sensitivity": dict(ms_judged[2])},
                )
            )
    return rows

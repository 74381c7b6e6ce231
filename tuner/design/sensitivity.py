"""Elasticities of the lateral peak and of Ms at every grid point: the tables
``sensitivity.csv`` and ``sensitivity.md`` hold.

What is differentiated, and how each parameter moves, is :mod:`tuner.design.differences`
(``tuner analyze --elasticity KEY`` prints it). An entry is the exact derivative (CasADi,
through the loop) where the loop's expression takes the parameter: the gains, tau, D, L,
and the speed for Ms. It is the central difference over +-:data:`~tuner.design.differences.STEP`
where the parameter moves the track in time (the wheelbase and the speed, for the lateral
peak) and for the scheduled speed (the interpolation is piecewise linear).

An entry is a slope only if it holds over +-``STEP``: it and both one-sided differences
lie within :func:`~tuner.design.differences.tolerance` of the central difference (to
:data:`SLOPE_SHARE` of it, so that an independent difference finds the same). Any other
entry is marked non-smooth with every reason found (the maximum moves to another peak of
``|y|`` or of ``|S|`` or to a sample two periods away, a breakpoint of the schedule, the
loop unstable on one side, or else the slope changing within the range) and both
one-sided values. The design model is linear: no saturation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from tuner.design.differences import (
    STEP,
    Difference,
    Moved,
    ParameterMoves,
    gains_function,
    parameter_keys,
    tolerance,
)
from tuner.model.evaluate import evaluate
from tuner.model.loop import PLANT_KEYS, LoopModel, loop_model
from tuner.model.peaks import PHASES, lateral_peak_gradient, sensitivity_gradient, sensitivity_valley, top_peak
from tuner.results.sensitivity_file import (
    SCHEDULED_SPEED_KEY,
    SensitivityRow,
)
from tuner.spec.schema import Spec

__all__ = ["SLOPE_SHARE", "PointSensitivity", "is_slope", "sensitivity_table"]

SLOPE_SHARE = 0.9
"""Share of :func:`~tuner.design.differences.tolerance` within which the table prints an entry as a slope."""

_EXACT_PLANT = ("tau_s", "sensor_offset_m", "lever_m")  # entries 0..2 of the loop's plant input
_SPEED_ENTRY = PLANT_KEYS.index("speed_m_s")


@dataclass(frozen=True)
class PointSensitivity(SensitivityRow):
    """The figures at one grid point and the elasticities of two of them: a row of the
    sensitivity tables (:class:`tuner.results.sensitivity_file.SensitivityRow`, whose
    attributes say what each holds), with the differences its entries were judged by.

    Parameters
    ----------
    differences
        Per figure and key the :class:`Difference` over +-:data:`STEP` the entry was
        judged by (its one-sided values are the ``non_smooth`` reasons' numbers).
    """

    differences: dict[str, dict[str, Difference]] = field(default_factory=dict)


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
            # the sides are checked above; the nominal run's loop is the table's own
            assert nominal.sensitivity is not None and moved.sensitivity is not None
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
    gains_at, scheduled = gains_function(spec, gains, schedule)
    model = loop_model(spec.controller)
    keys = parameter_keys(model, scheduled)
    figures, rows = ParameterMoves(spec, model, gains_at, phases), []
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

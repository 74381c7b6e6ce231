"""Elasticities of the lateral peak and of Ms at every grid point (issues 4 and 14).

The elasticity of a figure ``f`` with respect to a parameter ``p`` is
``e = (p / f) df/dp = d ln f / d ln p``: a 1% change of ``p`` changes ``f`` by about
``e`` %. Parameters are the structure's gains (:attr:`tuner.model.loop.LoopModel.gain_keys`,
``tau_f_s`` included), the physical plant: actuator time constant ``tau_s``, sensor
offset ``sensor_offset_m`` (D), lever ``lever_m`` (L), wheelbase ``wheelbase_m`` (P),
and the tram's speed ``speed_kmh`` (V: the plant's speed and the time the track takes
to traverse). With a gain schedule a further column, ``speed_kmh_scheduled``, moves
the speed with the gains interpolated at it as the controller does
(:func:`tuner.results.interpolation.interpolate`): ``d ln f(V, gains(V)) / d ln V``.

A plant-parameter elasticity moves the physical plant only: the controller, its
feed-forward model (``tau_ff_s``, ``lever_ff_m``) included, stays at the spec's values.

The lateral peak is differentiated as the mean over :data:`tuner.model.branches.PHASES`
sampling phases of the run's peak (:func:`tuner.model.branches.lateral_branches`), which
does not jump when a parameter moves the curve against the sampling instants; Ms by
the envelope theorem. Both are exact CasADi derivatives through the loop.

A maximum is not differentiable where it changes which local maximum it is. Each
local maximum within :data:`tuner.model.branches.BRANCH_GAP` of the largest is followed
with its own elasticities; where, to first order, another one overtakes the largest
within :data:`SMOOTH_RANGE` of a parameter, the entry is marked non-smooth with the
reason (both slopes and the change at which the maximum switches). A schedule's
interpolation has a kink at each breakpoint: where the slope for a higher speed and
the one for a lower speed differ by more than :data:`KINK_TOLERANCE`, the scheduled
speed entry is marked with both. The design model is linear: no saturation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from tuner.model.branches import PHASES, Branch, lateral_branches, sensitivity_branches
from tuner.model.evaluate import design_plant, evaluate, gain_vector, run_outputs, scenario_inputs
from tuner.model.loop import LoopModel, loop_model
from tuner.model.track import build_scenario
from tuner.results.interpolation import interpolate
from tuner.spec.schema import Spec, check_gain_keys
from tuner.spec.verdicts import PointFigures

__all__ = [
    "KINK_TOLERANCE",
    "PLANT_PARAMETER_KEYS",
    "SCHEDULED_SPEED_KEY",
    "SENSITIVITY_FIGURES",
    "SMOOTH_RANGE",
    "PointSensitivity",
    "parameter_keys",
    "sensitivity_table",
]

PLANT_PARAMETER_KEYS = ("tau_s", "sensor_offset_m", "lever_m", "wheelbase_m", "speed_kmh")
"""Physical parameters the figures are differentiated by, after the gains."""

SCHEDULED_SPEED_KEY = "speed_kmh_scheduled"
"""The speed with the schedule's gains following it (only with a schedule)."""

SENSITIVITY_FIGURES = ("lateral_peak_mm", "max_sensitivity")
"""The figures whose elasticities are tabulated."""

SMOOTH_RANGE = 0.015
"""Relative change of a parameter over which a printed slope holds (1.5%)."""

KINK_TOLERANCE = 0.01
"""Largest difference of two slopes printed as one: of the scheduled speed's slopes for a
higher and a lower speed, and of two branches of a maximum that trade places."""

_SCHEDULE_STEP = 1e-7  # relative speed step of the schedule's one-sided slopes (exact: it is linear)


def parameter_keys(model: LoopModel, scheduled: bool = False) -> tuple[str, ...]:
    """The parameters of the elasticities: the model's gain keys, :data:`PLANT_PARAMETER_KEYS`,
    and with ``scheduled`` :data:`SCHEDULED_SPEED_KEY`."""
    return (*model.gain_keys, *PLANT_PARAMETER_KEYS, *((SCHEDULED_SPEED_KEY,) if scheduled else ()))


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
        Elasticity (dimensionless) of the lateral peak (phase mean) with respect to each
        key of :func:`parameter_keys`; NaN where the loop is unstable. Where the entry
        is in ``non_smooth`` this is the slope of the branch holding the maximum.
    max_sensitivity
        The same for Ms (``max_sensitivity``); 0 for the wheelbase.
    peak_time_s
        Time (s from the run's start) of the sample where ``|y|`` peaks.
    peak_frequency_rad_s
        Frequency (rad/s) where ``|S|`` peaks.
    lateral_peak_phase_mean_mm
        The lateral peak (mm) averaged over the sampling phases: the figure whose
        elasticities ``lateral_peak`` holds.
    non_smooth
        Per figure, the keys whose elasticity is not a slope, each with its reason.
    """

    figures: PointFigures
    gains: dict[str, float] = field(default_factory=dict)
    lateral_peak: dict[str, float] = field(default_factory=dict)
    max_sensitivity: dict[str, float] = field(default_factory=dict)
    peak_time_s: float = math.nan
    peak_frequency_rad_s: float = math.nan
    lateral_peak_phase_mean_mm: float = math.nan
    non_smooth: dict[str, dict[str, str]] = field(default_factory=dict)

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


def _one_sided(branch: Branch, gains: np.ndarray, keys: tuple[str, ...], slopes) -> dict[str, tuple[float, float]]:
    """Elasticities ``(for an increase, for a decrease)`` of a branch; they differ only for the
    scheduled speed, whose gains follow ``slopes`` (``d gains / d ln V`` up and down)."""
    result = {}
    for i, key in enumerate(keys[: gains.size]):
        result[key] = (gains[i] * branch.d_gains[i] / branch.value,) * 2
    for key in PLANT_PARAMETER_KEYS:
        result[key] = (branch.d_log[key],) * 2
    if slopes is not None:
        result[SCHEDULED_SPEED_KEY] = tuple(  # type: ignore[assignment]  # up and down: two slopes
            branch.d_log["speed_kmh"] + float(branch.d_gains @ slope) / branch.value for slope in slopes
        )
    return result


def _switch(active: tuple[float, float], other: tuple[float, float], gap: float) -> float:
    """Relative change of the parameter (signed) at which, to first order, a branch ``gap``
    (in ln) below the active one overtakes it; inf when it does not."""
    found = math.inf
    for direction, (mine, theirs) in zip((1, -1), zip(active, other, strict=True), strict=True):
        closing = (theirs - mine) * direction
        if closing > 0 and gap / closing < abs(found):
            found = direction * gap / closing
    return found


def _elasticities(
    branches: list[Branch],
    active: int,
    gains: np.ndarray,
    keys: tuple[str, ...],
    slopes,
    speed_kmh: float,
    unit: str,
    where: str,
) -> tuple[dict[str, float], dict[str, str]]:
    """The active branch's elasticities and, per key, why it is not a slope (if so)."""
    sides = [_one_sided(branch, gains, keys, slopes) for branch in branches]
    mine, lead = sides[active], branches[active]
    elasticities, reasons = {}, {}
    for key in keys:
        up, down = mine[key]
        elasticities[key] = up
        notes = []
        if abs(up - down) > KINK_TOLERANCE:
            notes.append(
                f"the schedule's slope changes at {speed_kmh:g} km/h: {up:+.3f} for a higher speed, "
                f"{down:+.3f} for a lower one"
            )
        nearest, rival = math.inf, None
        for index, branch in enumerate(branches):
            if (
                index != active
                and max(abs(a - b) for a, b in zip(mine[key], sides[index][key], strict=True)) > KINK_TOLERANCE
            ):
                change = _switch(mine[key], sides[index][key], math.log(lead.value / branch.value))
                if abs(change) < abs(nearest):
                    nearest, rival = change, index
        if abs(nearest) <= SMOOTH_RANGE:
            assert rival is not None  # a finite change was found at a rival
            side = 0 if nearest > 0 else 1
            notes.append(
                f"the maximum moves from the {where} at {lead.where:.3g} {unit} (e = {mine[key][side]:+.3f}) "
                f"to the one at {branches[rival].where:.3g} {unit} (e = {sides[rival][key][side]:+.3f}) "
                f"when {key} is {100 * abs(nearest):.2g}% {'higher' if nearest > 0 else 'lower'}"
            )
        if notes:
            reasons[key] = "; ".join(notes)
    return elasticities, reasons


def _unknown(keys: tuple[str, ...]) -> dict[str, float]:
    return dict.fromkeys(keys, math.nan)


def _schedule_slopes(schedule, speed_kmh: float, keys: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """``d gains / d ln V`` of the schedule's interpolation for a higher and a lower speed."""
    here = interpolate(schedule, speed_kmh)
    result = []
    for sign in (1, -1):
        moved = interpolate(schedule, speed_kmh * (1 + sign * _SCHEDULE_STEP))
        result.append(np.array([(moved[key] - here[key]) / (sign * _SCHEDULE_STEP) for key in keys]))
    return result[0], result[1]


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
    if (gains is None) == (schedule is None):
        raise ValueError("gains, schedule: expected exactly one of them")
    model = loop_model(spec.controller)
    keys = parameter_keys(model, scheduled=schedule is not None)
    offsets = np.arange(phases) / phases
    rows = []
    for speed in spec.operating.speeds_kmh:
        used = interpolate(schedule, speed) if schedule is not None else dict(gains or {})
        check_gain_keys(used, spec.controller.structure, "schedule" if gains is None else "gains")
        vector = gain_vector(model, used)
        used = {key: float(value) for key, value in zip(model.gain_keys, vector, strict=True)}
        slopes = None if schedule is None else _schedule_slopes(schedule, speed, model.gain_keys)
        points = evaluate(spec, used, speeds_kmh=[speed]).points
        plant = design_plant(spec, speed)
        if points[0].spectral_radius >= 1:
            rows += [PointSensitivity(point, used, _unknown(keys), _unknown(keys)) for point in points]
            continue
        ms_branches, ms_active = sensitivity_branches(model, vector, plant)
        ms, ms_reasons = _elasticities(ms_branches, ms_active, vector, keys, slopes, speed, "rad/s", "peak of |S|")
        for point, curve in zip(points, spec.track.curves, strict=True):
            scenario = build_scenario(spec, speed, curve)
            lateral = run_outputs(model, vector, plant, scenario_inputs(scenario))[0]
            figure, branches, active = lateral_branches(spec, model, vector, lateral, scenario, offsets)
            peak, reasons = _elasticities(branches, active, vector, keys, slopes, speed, "s", "peak")
            marked = (("lateral_peak_mm", reasons), ("max_sensitivity", ms_reasons))
            non_smooth = {name: dict(found) for name, found in marked if found}
            rows.append(
                PointSensitivity(
                    point,
                    used,
                    peak,
                    dict(ms),
                    float(np.argmax(np.abs(lateral)) * scenario.sample_time_s),
                    ms_branches[ms_active].where,
                    figure,
                    non_smooth,
                )
            )
    return rows

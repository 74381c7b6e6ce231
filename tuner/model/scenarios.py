"""The scenario set of the tuning problem: how the gains are parametrised over speed,
and at which operating points (scheduled speed x plant model) every spec is held.

A gain set is a schedule of one breakpoint; a schedule has several, and the
controller interpolates the gains linearly between them and clamps them outside
(:func:`tuner.results.interpolation.bracket`, the same operations in the same order as the exported C and
structured text). An operating point is a scheduled speed with a plant model: the
nominal plant, or one scaled within the spec's robustness box. Under a scaled plant
the controller keeps its own nominal model: the feed-forward's ``tau`` and ``L``,
and the speed its schedule is read at (docs/model.md, the loop).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tuner.results.interpolation import bracket
from tuner.spec.schema import Curve, Spec

__all__ = [
    "PlantModel",
    "NOMINAL",
    "OperatingPoint",
    "ScenarioSet",
    "model_plant",
    "breakpoint_speeds",
    "between_speeds",
    "box_corners",
    "gated_specs",
]

_SCALES = ("tau_scale", "speed_scale", "lever_scale", "sensor_offset_scale", "beta_scale", "beta_delay_s")


@dataclass(frozen=True, order=True)
class PlantModel:
    """The true plant as scales of the nominal one: actuator ``tau``, speed (true over
    scheduled), lever ``L`` and sensor offset ``D`` (all dimensionless), and the
    controller's measured ``beta``: its scale over the true one and its lag (s)."""

    tau_scale: float = 1.0
    speed_scale: float = 1.0
    lever_scale: float = 1.0
    sensor_offset_scale: float = 1.0
    beta_scale: float = 1.0
    beta_delay_s: float = 0.0

    @property
    def nominal(self) -> bool:
        return self == NOMINAL

    def label(self) -> str:
        """``nominal``, or the scales that differ from 1 (``tau x0.7, speed x1.1``) and
        the measured beta's lag (``beta delay 10 ms``)."""
        parts = [
            f"{name.removesuffix('_scale').replace('_', ' ')} x{value:.4g}"
            for name, value in zip(_SCALES[:5], self.as_tuple()[:5], strict=True)
            if value != 1.0
        ]
        parts += [f"beta delay {1e3 * self.beta_delay_s:.4g} ms"] if self.beta_delay_s else []
        return ", ".join(parts) or "nominal"

    def as_tuple(self) -> tuple[float, float, float, float, float, float]:
        return (
            self.tau_scale,
            self.speed_scale,
            self.lever_scale,
            self.sensor_offset_scale,
            self.beta_scale,
            self.beta_delay_s,
        )

    def as_dict(self) -> dict[str, float]:
        return {name: float(value) for name, value in zip(_SCALES, self.as_tuple(), strict=True)}


NOMINAL = PlantModel()


def model_plant(spec: Spec, speed_kmh: float, model: PlantModel = NOMINAL) -> np.ndarray:
    """The loop's ``plant`` input (see :mod:`tuner.model.loop`) at scheduled speed ``speed_kmh``
    (km/h) under ``model``: the plant scaled, the feed-forward's model nominal."""
    tau, lever = spec.actuator.time_constant_s, spec.vehicle.lever_m
    return np.array(
        [
            tau * model.tau_scale,
            spec.vehicle.sensor_offset_m * model.sensor_offset_scale,
            lever * model.lever_scale,
            speed_kmh * model.speed_scale / 3.6,
            tau,
            lever,
            model.beta_scale,
            model.beta_delay_s,
        ]
    )


@dataclass(frozen=True)
class OperatingPoint:
    """A scheduled speed (km/h) under a plant model."""

    speed_kmh: float
    model: PlantModel = NOMINAL

    @property
    def true_speed_kmh(self) -> float:
        """The speed the tram really drives (km/h): the scheduled one times the model's scale."""
        return self.speed_kmh * self.model.speed_scale


def breakpoint_speeds(spec: Spec) -> list[float]:
    """Breakpoints (km/h): every ``operating.schedule_step_kmh`` over the grid's range and
    each grid speed; the grid's speeds alone without a step."""
    speeds = spec.operating.speeds_kmh
    step = spec.operating.schedule_step_kmh
    if step is None:
        return list(speeds)
    low, high = min(speeds), max(speeds)
    count = math.floor((high - low) / step + 1e-9)
    points = {round(low + index * step, 9) for index in range(count + 1)} | set(speeds)
    return sorted(points)


def between_speeds(breakpoints_kmh: Sequence[float], between: int) -> list[float]:
    """Every breakpoint and ``between`` evenly spaced speeds inside each interval (km/h)."""
    speeds = []
    for left, right in itertools.pairwise(breakpoints_kmh):
        speeds.append(left)
        speeds += [left + (right - left) * i / (between + 1) for i in range(1, between + 1)]
    speeds.append(breakpoints_kmh[-1])
    return speeds


def box_corners(spec: Spec) -> list[PlantModel]:
    """The corners of the spec's robustness box (every interval of non-zero width)."""
    box = spec.robustness
    if box is None:
        return []
    intervals = [(min(getattr(box, name)), max(getattr(box, name))) for name in _SCALES]
    choices = [(low,) if low == high else (low, high) for low, high in intervals]
    return [PlantModel(*values) for values in itertools.product(*choices) if PlantModel(*values) != NOMINAL]


def gated_specs(spec: Spec, model: PlantModel) -> frozenset[str] | None:
    """The specs that must hold under ``model``: every spec on the nominal plant (None),
    ``robustness.gated_specs`` under a perturbed one."""
    if model.nominal or spec.robustness is None:
        return None
    return frozenset(spec.robustness.held_specs)


@dataclass(frozen=True)
class ScenarioSet:
    """Where the tuning problem holds its specs: the gain breakpoints (one for a single
    gain set), the operating points and the curves."""

    breakpoints_kmh: tuple[float, ...]
    points: tuple[OperatingPoint, ...]
    curves: tuple[Curve, ...]

    @property
    def single(self) -> bool:
        return len(self.breakpoints_kmh) == 1

    def weights(self, speed_kmh: float) -> tuple[int, int, float]:
        """Interpolation of the breakpoints at ``speed_kmh``: :func:`tuner.results.interpolation.bracket`."""
        return bracket(self.breakpoints_kmh, speed_kmh)

    def speeds_kmh(self) -> list[float]:
        """The distinct scheduled speeds of the points, in order."""
        return sorted({point.speed_kmh for point in self.points})

    def models(self) -> list[PlantModel]:
        """The distinct plant models of the points, nominal first."""
        return sorted({point.model for point in self.points}, key=lambda model: (not model.nominal, model))

    def with_points(self, points: Sequence[OperatingPoint]) -> ScenarioSet:
        """The set with ``points`` added (those it has already are kept once)."""
        known = set(self.points)
        added = tuple(point for point in dict.fromkeys(points) if point not in known)
        return ScenarioSet(self.breakpoints_kmh, self.points + added, self.curves)

    def with_models(self, models: Sequence[PlantModel], speeds_kmh: Sequence[float] | None = None) -> ScenarioSet:
        """The set with every model of ``models`` added at ``speeds_kmh`` (the breakpoints
        by default: a perturbed plant is held where the gains are designed, and between
        breakpoints where the worst-case search finds it binding)."""
        speeds = self.breakpoints_kmh if speeds_kmh is None else speeds_kmh
        return self.with_points([OperatingPoint(speed, model) for model in models for speed in speeds])

    def with_breakpoints(self, breakpoints_kmh: Sequence[float], between: int) -> ScenarioSet:
        """New breakpoints: the nominal points at them and ``between`` speeds inside each
        interval, the perturbed points kept and the set's plant models added at the new
        breakpoints."""
        breakpoints = tuple(sorted(breakpoints_kmh))
        speeds = between_speeds(breakpoints, between) if len(breakpoints) > 1 else list(breakpoints)
        nominal = tuple(OperatingPoint(speed) for speed in speeds)
        perturbed = [point for point in self.points if not point.model.nominal]
        refined = ScenarioSet(breakpoints, nominal, self.curves).with_points(perturbed)
        models = [model for model in self.models() if not model.nominal]
        return refined.with_models(models)

    @classmethod
    def of_spec(cls, spec: Spec, speeds_kmh: Sequence[float] | None = None, curves=None) -> ScenarioSet:
        """One gain set over ``speeds_kmh`` (the grid's by default), nominal plant."""
        speeds = sorted(speeds_kmh or spec.operating.speeds_kmh)
        points = tuple(OperatingPoint(speed) for speed in speeds)
        return cls((speeds[-1],), points, tuple(curves or spec.track.curves))  # one breakpoint: any speed

    @classmethod
    def schedule_of_spec(cls, spec: Spec) -> ScenarioSet:
        """The spec's schedule: its breakpoints and ``operating.schedule_between`` speeds
        inside each interval, nominal plant."""
        breakpoints = breakpoint_speeds(spec)
        speeds = between_speeds(breakpoints, spec.operating.schedule_between)
        return cls(tuple(breakpoints), tuple(OperatingPoint(s) for s in speeds), tuple(spec.track.curves))

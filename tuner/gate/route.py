"""``tuner route SPEC DIR``: the independent check of ``DIR``'s gains on every curve of a route.

Each curve of the spec's route file (:mod:`tuner.spec.route`) is checked on every model
of the gate (:func:`tuner.gate.points.check_models`) at the speeds the gains were made
for that it may run at: the spec's grid and the schedule's breakpoints up to the
curve's speed limit, and the limit itself. Every point is judged by the gate's own
per-point evaluation, called through :func:`check_points` alone, so a curve's verdict
is the one ``tuner check`` would give it.

The points fan out on :mod:`tuner.runtime.executor` (local processes, or Dask with
``--scheduler``) in chunks of :data:`CHUNK_POINTS`; a chunk carries the spec as plain
data and the curves as numbers. Results are gathered in a fixed order, so the
verdicts are the same bits on any executor.

Provenance: a route spec is a different file from the spec the gains were tuned
from, so its sha256 cannot match ``gains.yaml``'s; the command reports whether it
does instead of failing, and requires the gains' structure and topology to be the
spec's.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

from tuner.gate.gate import gains_at
from tuner.gate.points import CheckedPoint, CheckModel, check_models
from tuner.results.gains import GainsRecord
from tuner.results.route_file import RouteRow
from tuner.runtime.executor import default_chunk_size, open_executor, spec_data, spec_from_data
from tuner.spec.route import Route, RouteCurve
from tuner.spec.schema import Curve, Spec

__all__ = [
    "CHUNK_POINTS",
    "CurveVerdict",
    "RouteResult",
    "check_points",
    "route_speeds",
    "check_route",
]

CHUNK_POINTS = 16
"""Most points (one simulated run each, plus the speed's small-signal figures) per task:
about 2 s of work; fewer when the route is small, so that every worker gets several."""


def check_points(spec: Spec, model: CheckModel, gains: dict[str, float], speed_kmh: float) -> list[CheckedPoint]:
    """The gate's evaluation of every curve of ``spec.track.curves`` at one speed (km/h) of one model.

    The one call into the independent check's internals (``tuner.gate.points.check_point``);
    re-point it here if they move.
    """
    from tuner.gate.points import check_point

    return check_point(spec, model, gains, speed_kmh)


def route_speeds(spec: Spec, record: GainsRecord, speed_limit_kmh: float) -> tuple[float, ...]:
    """Speeds (km/h) a curve is checked at: grid and breakpoints up to its limit, and the limit."""
    known = {*spec.operating.speeds_kmh, *(row["speed_kmh"] for row in record.schedule)}
    speeds = {speed for speed in known if speed <= speed_limit_kmh}
    return tuple(sorted(speeds | {speed_limit_kmh}))


def _curve_spec(spec: Spec, curves: list[Curve], transition_m: float) -> Spec:
    track = spec.track.model_copy(update={"curves": curves, "route_file": None, "transition_m": transition_m})
    return spec.model_copy(update={"track": track})


def _route_chunk(
    data: dict, models: tuple[CheckModel, ...], record: GainsRecord, items: list[tuple]
) -> list[CheckedPoint]:
    """Run on a worker: the points of ``items`` (model index, speed, curve index, R, angle, Lc).

    Consecutive items of one model, speed and transition length share one call, so
    the speed's small-signal figures are computed once for them.
    """
    spec = spec_from_data(data)
    points: list[CheckedPoint] = []
    for (model_index, speed, transition), group in itertools.groupby(items, key=lambda i: (i[0], i[1], i[5])):
        members = list(group)
        curves = [Curve(radius_m=item[3], angle_deg=item[4]) for item in members]
        gains = gains_at(record, speed)
        points.extend(check_points(_curve_spec(spec, curves, transition), models[model_index], gains, speed))
    return points


@dataclass(frozen=True)
class CurveVerdict(RouteRow):
    """One curve's verdict over every model and speed it was checked at: its row of
    ``route.csv`` (:class:`tuner.results.route_file.RouteRow`), and the specs that failed."""

    failing: tuple[str, ...] = ()

    @property
    def curve_margin(self) -> float:
        """The smallest margin of the specs a curve moves (lateral peak, stroke, rate)."""
        own = [self.margins[name] for name in ("lateral_peak", "stroke", "stroke_rate") if name in self.margins]
        return min(own, default=math.inf)


@dataclass(frozen=True)
class RouteResult:
    """Every curve's verdict, in file order, and what they were checked on."""

    route: Route
    models: tuple[CheckModel, ...]
    verdicts: tuple[CurveVerdict, ...]

    @property
    def passed(self) -> bool:
        """Every gating spec holds on every curve."""
        return all(verdict.passed for verdict in self.verdicts)

    @property
    def points(self) -> int:
        """Simulated runs in all."""
        return sum(verdict.points for verdict in self.verdicts)

    def tightest(self, count: int = 10) -> list[CurveVerdict]:
        """The ``count`` curves of smallest margin (ties: smaller curve margin, then file order)."""
        order = sorted(self.verdicts, key=lambda v: (v.worst_margin, v.curve_margin, v.curve.line))
        return order[:count]


def _verdict(curve: RouteCurve, speeds: tuple[float, ...], checked: list[tuple[CheckModel, CheckedPoint]]):
    margins: dict[str, float] = {}
    worst = (math.inf, "", "", math.nan, False)
    failing: set[str] = set()
    for model, point in checked:
        failing.update(point.failing)
        gating = {name: margin for name, margin in point.margins.items() if point.gating(name)}
        if "stable" in point.failing:
            gating["stable"] = -math.inf
        for name, margin in gating.items():
            margins[name] = min(margins.get(name, math.inf), margin)
            if margin < worst[0]:
                worst = (margin, name, model.label, point.figures.speed_kmh, name in point.saturated)
    passed = all(point.passed for _, point in checked)
    return CurveVerdict(curve, speeds, len(checked), passed, *worst, margins, tuple(sorted(failing)))


def check_route(
    spec: Spec, route: Route, record: GainsRecord, models: tuple[CheckModel, ...] | None = None
) -> RouteResult:
    """Check ``record``'s gains on every curve of ``route``, every model and speed.

    Parameters
    ----------
    spec : Spec
        The route spec (vehicle, actuator, controller, specs, robustness).
    route : Route
        Its curves (:func:`tuner.spec.route.load_route`).
    record : GainsRecord
        The gains, with their schedule if any.
    models : tuple of CheckModel, optional
        Default: the gate's, :func:`tuner.gate.points.check_models`.
    """
    models = check_models(spec) if models is None else models
    speeds = [route_speeds(spec, record, curve.speed_limit_kmh) for curve in route.curves]
    items = [
        (model_index, speed, curve_index, curve.radius_m, curve.angle_deg, curve.transition_m)
        for model_index in range(len(models))
        for curve_index, curve in enumerate(route.curves)
        for speed in speeds[curve_index]
    ]
    items.sort(key=lambda item: (item[0], item[1], item[5], item[2]))  # shared small-signal figures line up
    task = functools.partial(_route_chunk, spec_data(spec), models, record)
    with open_executor() as executor:
        size = min(CHUNK_POINTS, default_chunk_size(len(items), executor.workers))
        points = executor.map_chunks(task, items, size, label=f"route {spec.name}")
    per_curve: list[list[tuple[CheckModel, CheckedPoint]]] = [[] for _ in route.curves]
    for item, point in zip(items, points, strict=True):
        per_curve[item[2]].append((models[item[0]], point))
    verdicts = tuple(_verdict(curve, speeds[index], per_curve[index]) for index, curve in enumerate(route.curves))
    return RouteResult(route, models, verdicts)

"""The verdict on a set of figures: which spec holds, by what margin, the worst case.

Pure Python: the design model (:mod:`tuner.model.evaluate`) and the independent check
(:mod:`tuner.gate.gate`) both compare their own figures with the spec's limits here, and
importing this module loads neither CasADi nor the loop model. Nothing here computes
a figure.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

from tuner.spec.figures import FIGURE_OF, FIGURES, LATERAL_TARGET, STABLE, Figure
from tuner.spec.schema import Spec

__all__ = [
    "FIGURE_KEYS",
    "PointFigures",
    "Evaluation",
    "decay_time_s",
    "spec_checks",
    "judged_point",
    "spec_limit",
    "margin_of",
    "LOWER_LIMITS",
    "spec_margins",
]

FIGURE_KEYS = tuple(figure.key for figure in FIGURES)
"""Every figure of a :class:`PointFigures`, in the table's order (:data:`tuner.spec.figures.FIGURES`)."""
_SMALLEST_WORST = frozenset({"delay_margin_s"})  # margins: the worst is the smallest


def decay_time_s(spectral_radius: float, sample_time_s: float) -> float:
    """Time constant (s) of the slowest closed-loop mode, ``-Ts / ln(rho)``: the mode
    falls by ``e`` in that time; inf at ``rho >= 1``, 0 when every mode dies at once."""
    if spectral_radius >= 1:
        return math.inf
    if spectral_radius <= 0:
        return 0.0
    return -sample_time_s / math.log(spectral_radius)


@dataclass(frozen=True)
class PointFigures:
    """Every figure at one speed and curve, and which spec holds there.

    The bandwidths are -3 dB crossings (rad/s): the inner one the first of
    ``|T_inner|``; of ``|T_outer|`` both the first and the last (highest, from above),
    and ``outer_bandwidth_rad_s`` the one ``specs.bandwidth_definition`` names, which
    ``bandwidth_ratio`` divides by. ``max_complementary_sensitivity`` is the peak of
    ``|T_outer|``, ``slowest_decay_s`` the time constant (s) of the slowest
    closed-loop mode (:func:`decay_time_s`). The commissioning margins (docs/figures.md):
    ``outer_max_sensitivity``, the outer loop's own Ms (broken at the lateral reading,
    the inner loop closed; with one loop the same as Ms); ``inner_max_sensitivity``, the
    inner loop's alone (None without one); ``delay_margin_s`` (s), the dead time before
    the plant the loop stands. A source that does not compute them leaves them None.
    """

    speed_kmh: float
    radius_m: float
    angle_deg: float
    lateral_peak_mm: float
    overshoot_pct: float
    inner_bandwidth_rad_s: float | None
    outer_first_crossing_rad_s: float
    outer_last_crossing_rad_s: float
    outer_bandwidth_rad_s: float
    bandwidth_ratio: float | None
    max_sensitivity: float
    max_complementary_sensitivity: float
    noise_gain: float
    steady_state_error_mm: float
    stroke_peak_mm: float
    stroke_rate_peak_mm_s: float
    spectral_radius: float
    slowest_decay_s: float
    outer_max_sensitivity: float | None = None
    inner_max_sensitivity: float | None = None
    delay_margin_s: float | None = None
    step_peak: float = math.inf
    checks: dict[str, bool] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        """All gating specs hold (the lateral target is reported, not gating)."""
        return all(ok for name, ok in self.checks.items() if name != LATERAL_TARGET)

    def as_dict(self) -> dict[str, object]:
        data = asdict(self)
        data["pass"] = data.pop("checks")
        data.pop("step_peak")
        return data


def spec_checks(spec: Spec, figures: dict[str, float | None]) -> dict[str, bool]:
    """Which of the spec's requirements the figures meet (only those the spec sets):
    ``stable`` (the spectral radius below 1), then every figure of
    :data:`~tuner.spec.figures.FIGURES` whose limit the spec sets, at most its limit (at
    least, for a lower limit; inside the window of ``bandwidth_ratio``; a figure that is
    absent fails), with ``lateral_target`` beside the lateral peak."""
    checks = {STABLE: figures["spectral_radius"] < 1}  # type: ignore[operator]  # always computed
    for figure in FIGURES:
        limit = _limit(spec, figure)
        if figure.gated is None or limit is None:
            continue
        value = figures.get(figure.key)
        checks[figure.gated] = _holds(value, limit, figure.lower)
        if figure.gated == "lateral_peak" and spec.specs.lateral_target_mm is not None:
            checks[LATERAL_TARGET] = _holds(value, spec.specs.lateral_target_mm, False)
    return checks


def _limit(spec: Spec, figure: Figure) -> float | tuple[float, float] | None:
    """The value of the figure's limit field in ``spec`` (None: not set, or no limit)."""
    if figure.limit is None:
        return None
    section, name = figure.limit.split(".")
    return getattr(getattr(spec, section), name)


def _holds(value: float | None, limit: float | tuple[float, float], lower: bool) -> bool:
    if value is None:
        return False
    if isinstance(limit, tuple):
        return limit[0] <= value <= limit[1]
    return value >= limit if lower else value <= limit


def judged_point(spec: Spec, point: PointFigures) -> PointFigures:
    """The point's figures with its checks against ``spec``'s limits."""
    figures = {key: getattr(point, key) for key in (*FIGURE_KEYS, "spectral_radius")}
    return replace(point, checks=spec_checks(spec, figures))


def spec_limit(spec: Spec, name: str) -> float | tuple[float, float] | None:
    """The limit of spec ``name`` (a margin's denominator; the window of
    ``bandwidth_ratio``; a lower limit for the names of :data:`LOWER_LIMITS`), None when
    the spec sets none or ``name`` has no limit."""
    key = FIGURE_OF.get(name)
    return None if key is None else _limit(spec, _BY_KEY[key])


_BY_KEY = {figure.key: figure for figure in FIGURES}


def margin_of(spec: Spec, name: str, value: float | None) -> float | None:
    """Relative margin of one figure against spec ``name``'s limit: ``(limit - value) /
    limit``, positive when it holds, ``(value - limit) / limit`` for a lower limit
    (:data:`LOWER_LIMITS`: ``inf`` for an infinite value, no gain crossover); for the
    ratio window the nearer edge; ``-inf`` for a figure that is not finite (or None);
    None when the spec sets no such limit."""
    limit = spec_limit(spec, name)
    if limit is None:
        return None
    if name in LOWER_LIMITS and not isinstance(limit, tuple):
        if value is None or math.isnan(value):
            return -math.inf
        return math.inf if value == math.inf else (value - limit) / limit
    if isinstance(limit, tuple):
        low, high = limit
        finite = value is not None and math.isfinite(value)
        return min((value - low) / low, (high - value) / high) if finite and value is not None else -math.inf
    scale = limit if limit > 0 else 1.0
    return (limit - value) / scale if value is not None and math.isfinite(value) else -math.inf


LOWER_LIMITS = frozenset(figure.gated for figure in FIGURES if figure.lower and figure.gated is not None)
"""The specs whose limit is a least value (``specs.min_delay_margin_s``)."""


def spec_margins(spec: Spec, point: PointFigures) -> dict[str, float]:
    """Relative margin of each spec the point is checked against (:func:`margin_of`):
    ``(limit - value) / limit``, positive when the spec holds; for the ratio window the
    nearer edge."""
    margins = {}
    for name, figure in FIGURE_OF.items():
        margin = margin_of(spec, name, getattr(point, figure))
        if margin is not None:
            margins[name] = margin
    return margins


@dataclass(frozen=True)
class Evaluation:
    """The figures at every grid point, the worst case over the grid, and the verdict."""

    points: tuple[PointFigures, ...]

    @property
    def passed(self) -> bool:
        return all(point.passed for point in self.points)

    @property
    def worst_point(self) -> PointFigures:
        """The point with the largest lateral peak."""
        return max(self.points, key=lambda point: point.lateral_peak_mm)

    def worst(self) -> dict[str, float | None]:
        """Per figure, its worst value over the grid (largest; smallest for a bandwidth
        and the delay margin; for the bandwidth ratio both ends)."""
        result: dict[str, float | None] = {}
        for key in FIGURE_KEYS:
            values = [getattr(point, key) for point in self.points if getattr(point, key) is not None]
            if not values:
                result[key] = None
            elif key.endswith("_rad_s") or key in _SMALLEST_WORST:
                result[key] = min(values)
            elif key == "bandwidth_ratio":
                result["bandwidth_ratio_min"], result["bandwidth_ratio_max"] = min(values), max(values)
            elif key == "steady_state_error_mm":
                result[key] = max(values, key=abs)
            else:
                result[key] = max(values)
        result.pop("bandwidth_ratio", None)
        worst = self.worst_point
        result["speed_kmh"], result["radius_m"] = worst.speed_kmh, worst.radius_m
        return result

    def as_dict(self) -> dict[str, object]:
        """The JSON document of docs/results.md."""
        return {"points": [p.as_dict() for p in self.points], "worst": self.worst(), "pass": self.passed}

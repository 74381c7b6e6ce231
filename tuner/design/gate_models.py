"""The gate's models in the tune: what ``tuner check`` judges, verified before a design is met.

``tuner check`` judges a design on models the design model does not have: the *harsh*
one (the nonlinear sensor of eq. 1 on the exact geometry, the spec's sensor noise with
its seed, the exported controller's stroke and rate limits with their anti-windup) and,
at every corner of the robustness box, a *perturbed* one (the harsh physics on the
scaled plant; only ``robustness.gated_specs`` decide it). The tune runs the same models
with the design's own code (:mod:`tuner.model.harsh`: the exported controller of
:mod:`tuner.results.controller_reference` on the design's sampled-data plant; the
small-signal figures from :mod:`tuner.model.evaluate` on the same plant) and judges them
by the gate's rules (docs/model.md, the exported controller): a gated stroke is the
command's peak before the limits, a command the rate limit cut fails a gated stroke
rate with the margin of the change it asked for, a limit that does not gate the model
cuts as on the vehicle and is reported at the limit.

The speeds are the schedule's verification speeds (every breakpoint and
``operating.schedule_verify`` speeds inside each interval), or for one gain set the
grid's speeds and as many inside each interval between them; with one gain set the
nominal model is verified at them too (the NLP holds it at the grid's speeds only).
A model fails where a deciding spec fails, or where a harsh run's lateral peak, stroke
or stroke rate holds by less than :data:`HARSH_MARGIN` (the two implementations'
measured disagreement is well inside it): a design the gate would fail is not met, and
the concern names the model, the spec and where.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

from tuner.model.evaluate import SpeedFigures, point_values, speeds_figures
from tuner.model.harsh import HarshFigures, HarshRun, harsh_figures
from tuner.model.scenarios import NOMINAL, OperatingPoint, PlantModel, between_speeds, box_corners
from tuner.results.interpolation import interpolate
from tuner.spec.schema import Spec
from tuner.spec.verdicts import PointFigures, spec_checks, spec_margins

__all__ = ["HARSH_MARGIN", "GateModel", "GatePoint", "GateVerification", "gate_models", "verify_gate_models"]

HARSH_MARGIN = 1e-3
"""The margin (0.1% of each limit) a met design keeps in the gate's models: the design's
and the gate's runs of the harsh model differ by at most 0.008% on t2000 (lateral peak
and stroke, tests/model/test_harsh.py), so a design held to 0.1% here holds in the gate."""
_NOT_GATING = frozenset({"lateral_target"})
_LIMITS = ("stroke", "stroke_rate")
_TIME_DOMAIN = ("lateral_peak", *_LIMITS)  # the figures of the harsh runs themselves


@dataclass(frozen=True)
class GateModel:
    """One of the gate's models: ``nominal``, ``harsh`` or ``perturbed`` (a corner of the
    box), its plant, and the specs that decide it (None: every spec but the target)."""

    name: str
    plant: PlantModel = NOMINAL
    gated: frozenset[str] | None = None

    @property
    def harsh(self) -> bool:
        """The nonlinear sensor, the noise and the limits (all but the nominal model)."""
        return self.name != "nominal"

    def gates(self, name: str) -> bool:
        return name not in _NOT_GATING and (self.gated is None or name in self.gated)

    def label(self) -> str:
        return f"perturbed ({self.plant.label()})" if self.name == "perturbed" else self.name


def gate_models(spec: Spec, nominal: bool = False) -> tuple[GateModel, ...]:
    """The harsh model and one perturbed model at every corner of the box (``tuner check``'s
    models but its nominal one, which the tune verifies itself unless ``nominal``)."""
    models = [GateModel("nominal")] if nominal else []
    models.append(GateModel("harsh"))
    if spec.robustness is not None:
        gated = frozenset(spec.robustness.held_specs)
        models += [GateModel("perturbed", corner, gated) for corner in box_corners(spec)]
    return tuple(models)


@dataclass(frozen=True)
class GatePoint:
    """One curve at one speed of one model: the figures, the margins of the specs that
    decide the model, and the limits that cut a command (the command's peak before the
    stroke limit, mm; the change a period over ``Ts`` the rate limit cut, mm/s)."""

    model: GateModel
    figures: PointFigures
    margins: dict[str, float]
    cut: dict[str, float] = field(default_factory=dict)
    saturated: frozenset[str] = frozenset()

    @property
    def failing(self) -> list[str]:
        """The specs deciding the model that fail here, and under the harsh physics the
        time-domain ones that hold by less than :data:`HARSH_MARGIN` (the small-signal
        figures and the nominal model's runs are the design model's own)."""
        names = {name for name, ok in self.figures.checks.items() if not ok and self.model.gates(name)}
        if self.model.harsh:
            names |= {name for name in _TIME_DOMAIN if self.margins.get(name, math.inf) < HARSH_MARGIN}
        return sorted(names)

    def where(self) -> str:
        return f"{self.figures.speed_kmh:.4g} km/h on R = {self.figures.radius_m:g} m, {self.model.label()}"


@dataclass(frozen=True)
class GateVerification:
    """The gate's models verified at ``speeds_kmh`` (km/h) over every curve."""

    models: tuple[GateModel, ...]
    speeds_kmh: tuple[float, ...]
    points: tuple[GatePoint, ...]

    @property
    def passed(self) -> bool:
        return not any(point.failing for point in self.points)

    def thinnest(self) -> tuple[float, str, str] | None:
        """The smallest margin of a deciding spec: ``(margin, spec, where)``."""
        found = [(margin, name, point.where()) for point in self.points for name, margin in point.margins.items()]
        return min(found) if found else None

    def failures(self) -> list[str]:
        """Per model and failing spec, one line: how many points, the worst margin and where."""
        worst: dict[tuple[str, str], tuple[float, GatePoint, int]] = {}
        for point in self.points:
            for name in point.failing:
                margin = point.margins.get(name, -math.inf)
                key = (point.model.label(), name)
                count = worst[key][2] + 1 if key in worst else 1
                if key not in worst or margin < worst[key][0]:
                    worst[key] = (margin, point, count)
                else:
                    worst[key] = (worst[key][0], worst[key][1], count)
        lines = []
        for (label, name), (margin, point, count) in sorted(worst.items(), key=lambda item: item[1][0]):
            cut = point.cut.get(name)
            asked = "" if cut is None else f"; the limit cut a command asking {cut:.4g}{_unit(name)}"
            lines.append(
                f"the gate's {label} model: {name} fails at {count} of "
                f"{sum(1 for p in self.points if p.model.label() == label)} points, worst {100 * margin:+.3g}% "
                f"at {point.figures.speed_kmh:.4g} km/h on R = {point.figures.radius_m:g} m{asked}"
            )
        return lines

    def summary(self) -> str:
        corners = sum(1 for model in self.models if model.name == "perturbed")
        names = ", ".join(model.name for model in self.models if model.name != "perturbed")
        head = (
            f"the gate's models ({names}{f', {corners} box corners' if corners else ''}; nonlinear sensor, "
            f"sensor noise, the controller's limits) verified at {len(self.speeds_kmh)} speeds: "
        )
        thinnest = self.thinnest()
        verdict = "every spec holds" if self.passed else "a spec fails"
        if thinnest is None:
            return head + verdict
        return head + verdict + f"; smallest margin {100 * thinnest[0]:+.3g}% ({thinnest[1]} at {thinnest[2]})"

    def as_dict(self) -> dict[str, object]:
        thinnest = self.thinnest()
        return {
            "passed": self.passed,
            "models": [model.label() for model in self.models],
            "speeds": len(self.speeds_kmh),
            "points": len(self.points),
            "smallest_margin_pct": None if thinnest is None else 100 * thinnest[0],
            "smallest_margin_spec": None if thinnest is None else thinnest[1],
            "smallest_margin_at": None if thinnest is None else thinnest[2],
            "failures": self.failures(),
        }


def _unit(name: str) -> str:
    return " mm" if name == "stroke" else " mm/s"


def verification_speeds(spec: Spec, breakpoints_kmh: Sequence[float]) -> list[float]:
    """The schedule's verification speeds, or the grid's and as many between them (one gain set)."""
    anchors = sorted(breakpoints_kmh) if len(breakpoints_kmh) > 1 else sorted(spec.operating.speeds_kmh)
    return between_speeds(anchors, spec.operating.schedule_verify) if len(anchors) > 1 else anchors


def verify_gate_models(
    spec: Spec, rows: Sequence[dict[str, float]], progress: Callable[[str], None] | None = None
) -> GateVerification:
    """The gate's models (:func:`gate_models`; with one gain set the nominal one too) at
    every verification speed of the schedule ``rows`` (one row: one gain set), judged
    against ``spec``'s own limits, on the tune's executor."""
    from tuner.design.starts import tune_executor

    single = len(rows) == 1
    models = gate_models(spec, nominal=single)
    speeds = verification_speeds(spec, [row["speed_kmh"] for row in rows])
    if progress is not None:
        progress(f"the gate's models: {len(models)} models at {len(speeds)} speeds")
    with tune_executor(spec) as executor:
        # one share of the speeds per worker, long and short runs alike in each: a batch of
        # harsh runs costs mostly per period, so few large batches are fastest
        workers = max(1, min(executor.workers, len(speeds)))
        shares = [speeds[part::workers] for part in range(workers)]
        answers = executor.map_chunks(
            functools.partial(_verified_shares, spec, tuple(rows), models), shares, 1, label="the gate's models"
        )
    found: dict[float, list[GatePoint]] = {}
    for share, answer in zip(shares, answers, strict=True):
        found.update(zip(share, answer, strict=True))
    return GateVerification(models, tuple(speeds), tuple(point for speed in speeds for point in found[speed]))


def _verified_shares(spec: Spec, rows, models: tuple[GateModel, ...], shares: list[list[float]]):
    """:func:`_verified` of each share of speeds (a task of :func:`verify_gate_models`)."""
    return [_verified(spec, rows, models, speeds) for speeds in shares]


def _loop_plant(plant: PlantModel) -> PlantModel:
    """The plant as the small-signal figures see it: the measured beta's scale and lag act
    on the feed-forward alone, outside the loop, so they change no loop figure."""
    return replace(plant, beta_scale=1.0, beta_delay_s=0.0)


def _verified(spec: Spec, rows, models: tuple[GateModel, ...], speeds: list[float]) -> list[list[GatePoint]]:
    """Every model at each of ``speeds``: the small-signal figures of its plant, every
    curve's run under its physics, judged."""
    gains = {speed: interpolate(rows, speed) for speed in speeds}
    plants = sorted({_loop_plant(model.plant) for model in models})
    operating = [(gains[speed], OperatingPoint(speed, plant)) for speed in speeds for plant in plants]
    where = [(point.speed_kmh, point.model) for _, point in operating]
    small = dict(zip(where, speeds_figures(spec, operating), strict=True))
    curves = spec.track.curves
    runs: dict[bool, list[HarshRun]] = {False: [], True: []}
    for speed in speeds:
        for model in models:
            runs[model.harsh] += [HarshRun(gains[speed], speed, model.plant, curve) for curve in curves]
    figures = {
        harsh: iter(harsh_figures(spec, found, nonlinear_sensor=harsh, noise=harsh, limits=harsh))
        for harsh, found in runs.items()
    }
    answers = []
    for speed in speeds:
        found = []
        for model in models:
            for curve in curves:
                run = next(figures[model.harsh])
                found.append(_judged(spec, model, speed, curve, small[(speed, _loop_plant(model.plant))], run))
        answers.append(found)
    return answers


def _judged(spec: Spec, model: GateModel, speed: float, curve, at_speed: SpeedFigures, run: HarshFigures) -> GatePoint:
    """One point by the gate's rules (the module's docstring)."""
    actuator = spec.actuator
    stroke, rate = run.stroke_peak_mm, run.stroke_rate_peak_mm_s
    cut: dict[str, float] = {}
    if run.stroke_cut:
        cut["stroke"] = run.command_peak_mm
    if run.rate_cut_mm_s > 0:
        cut["stroke_rate"] = run.rate_cut_mm_s
    judged = {name for name in _LIMITS if model.gates(name)}
    saturated = frozenset(cut) - judged
    stroke_limit, rate_limit = actuator.stroke_limit_mm, actuator.stroke_rate_limit_mm_s  # set where a limit cut
    if "stroke" in judged:
        stroke = run.command_peak_mm
    elif "stroke" in saturated and stroke_limit is not None:
        stroke = stroke_limit
    if "stroke_rate" in saturated and rate_limit is not None:
        rate = rate_limit
    stable = at_speed.spectral_radius < 1 and not run.diverged
    lateral = run.lateral_peak_mm if stable else math.inf
    infinite = math.inf  # an unstable loop's peaks
    # the check does not recompute the steady-state error: no spec gates it
    values = point_values(at_speed, lateral, stroke if stable else infinite, rate if stable else infinite, math.nan)
    checks = spec_checks(spec, values)
    checks["stable"] = checks["stable"] and stable
    rate_cut = "stroke_rate" in cut and "stroke_rate" not in saturated
    if rate_cut:
        checks["stroke_rate"] = False
    figures = PointFigures(
        speed_kmh=speed,
        radius_m=curve.radius_m,
        angle_deg=curve.angle_deg,
        checks=checks,
        **values,
    )
    margins = {name: margin for name, margin in spec_margins(spec, figures).items() if model.gates(name)}
    if rate_cut and rate_limit is not None:
        margins["stroke_rate"] = min(margins["stroke_rate"], (rate_limit - cut["stroke_rate"]) / rate_limit)
    return GatePoint(model, figures, margins, cut, saturated)

"""Holding the gated specs over the plant's uncertainty box: worst-case search and re-solve.

The design starts with the nominal plant and the box's corners among its plant models
(:func:`tuner.design.pipeline.design_models`). Then, in rounds:

1. **Search.** For each gated spec, at each of the design's tightest points (scheduled
   speed and curve), gradient ascent over the box (normalised to the unit cube)
   maximises the spec's figure over its limit, from the best of the corners and from
   the centre. The gradient with respect to the plant's scales comes from CasADi's
   derivatives of the loop; the speed scale also moves ``beta`` (the tram runs the
   curve faster), whose derivative comes from the centerline's tangents and curvature
   (:func:`tuner.model.track.speed_derivative`).
2. **Judge.** The figures code evaluates the worst point found exactly.
3. **Add and re-solve.** Every point that violates a gated spec by more than
   :data:`TOLERANCE` (relative) joins the scenario set as a plant model, and the NLP
   is re-solved from the current answer.

It stops when the worst point found violates nothing by more than the tolerance.
Systune's ``ureal`` loop works the same way (tune on a model set, search the box,
add the worst, retune); sampling alone cannot find an interior worst case, which is
why the search follows gradients.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np
from scipy.optimize import minimize

from tuner.design.result import StartRecord
from tuner.design.starts import run_starts
from tuner.model.evaluate import evaluate_point, evaluate_set, scenario_inputs
from tuner.model.loop import loop_model
from tuner.model.scenarios import NOMINAL, OperatingPoint, PlantModel, ScenarioSet
from tuner.model.track import STEP_BLOCK, build_scenario, speed_derivative
from tuner.results.interpolation import breakpoint_gains, interpolate
from tuner.spec.schema import Curve, Spec
from tuner.spec.verdicts import Evaluation, margin_of, spec_margins

__all__ = [
    "smooth_max",
    "TOLERANCE",
    "WorstPoint",
    "BoxRecord",
    "box_bounds",
    "worst_case",
    "hold_box",
    "largest_held_box",
]

TOLERANCE = 0.0  # relative violation of a gated spec the box search lets stand (any is re-solved)
_ROUNDS = 4
_SEARCH_POINTS = 3  # the tightest (speed, curve) points of each spec searched per round
_SHARPNESS = 2000.0  # of the smooth maxima the ascent climbs (the figures code judges the answer)
_FREQUENCY_POINTS = 600
_RUN_SPECS = {"lateral_peak": 0, "stroke": 1, "stroke_rate": 2}
# the peaks over frequency, by row of the loop's frequency function: figures of the speed alone
_FREQUENCY_SPECS = {"max_sensitivity": 0, "noise_gain": 1, "outer_sensitivity": 4, "inner_sensitivity": 5}
_FIGURE_KEYS = {
    "lateral_peak": "lateral_peak_mm",
    "stroke": "stroke_peak_mm",
    "stroke_rate": "stroke_rate_peak_mm_s",
    "max_sensitivity": "max_sensitivity",
    "noise_gain": "noise_gain",
    "outer_sensitivity": "outer_max_sensitivity",
    "inner_sensitivity": "inner_max_sensitivity",
}


@dataclass(frozen=True)
class WorstPoint:
    """The worst point the search found for one gated spec: where, and its margin."""

    spec: str
    speed_kmh: float
    radius_m: float | None
    model: PlantModel
    value: float
    margin: float

    def as_dict(self) -> dict[str, object]:
        return {
            "spec": self.spec,
            "speed_kmh": float(self.speed_kmh),
            "radius_m": None if self.radius_m is None else float(self.radius_m),
            "plant": self.model.as_dict(),
            "value": float(self.value) if math.isfinite(self.value) else "inf",  # every digit, read back exactly
            "margin": float(self.margin) if math.isfinite(self.margin) else "-inf",
        }


@dataclass(frozen=True)
class BoxRecord:
    """The robust design's record: the plant models it was tuned on and, per gated
    spec, the worst point the last search found."""

    models: tuple[PlantModel, ...]
    worst: tuple[WorstPoint, ...]
    rounds: int
    largest_held: float | None = None  # when not held: the largest shrink of the box about 1 the design holds

    @property
    def held(self) -> bool:
        return all(point.margin >= -TOLERANCE for point in self.worst)

    def judged(self, spec: Spec) -> BoxRecord:
        """The worst points' margins against ``spec``'s own limits (the tune designs
        against :func:`tuner.spec.trust.backed_off` ones); ``stable``'s is kept."""
        worst = []
        for point in self.worst:
            margin = None if point.spec == "stable" else margin_of(spec, point.spec, point.value)
            worst.append(point if margin is None else replace(point, margin=margin))
        return replace(self, worst=tuple(worst))

    def summary(self) -> str:
        tightest = min(self.worst, key=lambda point: point.margin) if self.worst else None
        text = f"robustness box: tuned on {len(self.models)} plant models in {self.rounds} rounds; "
        if tightest is None:
            return text + "no gated spec to search"
        where = f"{tightest.speed_kmh:.4g} km/h" + (f" on R = {tightest.radius_m:g} m" if tightest.radius_m else "")
        verdict = "every gated spec holds over the box" if self.held else "a gated spec fails in the box"
        if self.largest_held is not None:
            verdict += f" (the design holds {100 * self.largest_held:.3g}% of it, shrunk about 1)"
        return (
            f"{text}{verdict}; smallest margin {100 * tightest.margin:+.3g}% "
            f"({tightest.spec} at {where}, {tightest.model.label()})"
        )

    def as_dict(self) -> dict[str, object]:
        return {
            "held": self.held,
            "largest_held_fraction": self.largest_held,
            "rounds": self.rounds,
            "models": [model.as_dict() for model in self.models],
            "worst": [point.as_dict() for point in self.worst],
        }


def smooth_max(values, scale: float, sharpness: float):
    """``scale * LSE(sharpness * values / scale) / sharpness``: a smooth maximum the
    ascent can climb, at most ``scale * log(n) / sharpness`` above ``max(values)``."""
    scaled = sharpness * values / scale
    top = ca.mmax(scaled)
    return scale * (top + ca.log(ca.sum2(ca.exp(scaled - top)))) / sharpness


def box_bounds(spec: Spec) -> np.ndarray:
    """``6 x 2`` [min, max] of the box's tau, speed, lever, sensor-offset and measured-beta
    scales and the measured beta's lag (s), in :class:`PlantModel`'s order."""
    box = spec.robustness
    assert box is not None  # the box search runs only on a spec with a box
    return np.array(
        [box.tau_scale, box.speed_scale, box.lever_scale, box.sensor_offset_scale, box.beta_scale, box.beta_delay_s],
        float,
    )


def _plant_expression(spec: Spec, speed_kmh: float, scales) -> ca.SX:
    """The loop's ``plant`` input as an expression of the scales (see :func:`model_plant`)."""
    tau, lever = spec.actuator.time_constant_s, spec.vehicle.lever_m
    return ca.vertcat(
        tau * scales[0],
        spec.vehicle.sensor_offset_m * scales[3],
        lever * scales[2],
        speed_kmh / 3.6 * scales[1],
        tau,
        lever,
        scales[4],
        scales[5],
    )


_BOX_SIZE = 6  # the box's dimensions (box_bounds)
_FUNCTIONS: dict[tuple, ca.Function] = {}  # built once per spec (by content), speed and figure


def _frequency_function(spec: Spec, speed_kmh: float, output: int) -> ca.Function:
    key = ("frequency", spec.model_dump_json(), speed_kmh, output)
    if key not in _FUNCTIONS:
        _FUNCTIONS[key] = _build_frequency_function(spec, speed_kmh, output)
    return _FUNCTIONS[key]


def _build_frequency_function(spec: Spec, speed_kmh: float, output: int) -> ca.Function:
    """``(gains, scales) -> (value, gradient)``: a sharp smooth maximum over frequency of
    row ``output`` of the loop's frequency function (0 ``|S|^2``, 1 ``|C S|^2``, 4
    ``|S_outer|^2``, 5 ``|S_inner|^2``)."""
    model = loop_model(spec.controller)
    gains, scales = ca.SX.sym("gains", len(model.gain_keys)), ca.SX.sym("scales", _BOX_SIZE)
    omegas = np.logspace(-3, math.log10(math.pi / spec.controller.sample_time_s), _FREQUENCY_POINTS)[None, :]
    responses = model.frequency_map(omegas.shape[1])(gains, _plant_expression(spec, speed_kmh, scales), omegas)
    value = smooth_max(responses[output], 1.0, _SHARPNESS)
    return ca.Function("box_frequency", [gains, scales], [value, ca.gradient(value, scales)])


def _run_function(spec: Spec, speed_kmh: float, steps: int, output: int) -> ca.Function:
    key = ("run", spec.model_dump_json(), speed_kmh, steps, output)
    if key not in _FUNCTIONS:
        _FUNCTIONS[key] = _build_run_function(spec, speed_kmh, steps, output)
    return _FUNCTIONS[key]


def _build_run_function(spec: Spec, speed_kmh: float, steps: int, output: int) -> ca.Function:
    """``(gains, scales, W) -> (value, d/dscales at fixed W, d/dW)``: a sharp smooth maximum
    of ``|output|`` over a run of ``steps`` periods."""
    model = loop_model(spec.controller)
    gains, scales = ca.MX.sym("gains", len(model.gain_keys)), ca.MX.sym("scales", _BOX_SIZE)
    inputs = ca.MX.sym("W", 3, steps)
    plant = _plant_expression(spec, speed_kmh, scales)
    outputs = model.simulator(steps)(gains, plant, inputs)[output, :]  # type: ignore[call-overload]
    value = smooth_max(ca.horzcat(outputs, -outputs), 1e-3, _SHARPNESS)
    return ca.Function(
        "box_run", [gains, scales, inputs], [value, ca.gradient(value, scales), ca.gradient(value, inputs)]
    )


def _run_inputs(
    spec: Spec, speed_kmh: float, curve: Curve, speed_scale: float, steps: int
) -> tuple[np.ndarray, np.ndarray]:
    """The loop's ``W`` input (``3 x steps``) of the run at ``speed_kmh * speed_scale`` and its
    derivative by ``speed_scale``: ``speed_kmh`` times ``d beta / d speed``
    (:func:`tuner.model.track.speed_derivative`)."""
    scenario, slope = speed_derivative(spec, speed_kmh * speed_scale, curve)
    inputs = scenario_inputs(scenario)
    by_scale = speed_kmh * np.vstack([np.zeros(scenario.steps), slope[:-1], slope[1:]])
    padded, moved = np.zeros((3, steps)), np.zeros((3, steps))
    width = min(steps, inputs.shape[1])
    padded[:, :width], moved[:, :width] = inputs[:, :width], by_scale[:, :width]
    if width < steps:  # a faster run ends sooner: beta holds its last value
        padded[1:, width:] = inputs[1:, width - 1 : width]
        moved[1:, width:] = by_scale[1:, width - 1 : width]
    return padded, moved


def _objective(spec: Spec, kind: str, speed_kmh: float, curve: Curve | None, gains: np.ndarray):
    """``scales -> (value, gradient)`` of the smooth figure the ascent climbs."""
    if kind in _FREQUENCY_SPECS:
        function = _frequency_function(spec, speed_kmh, _FREQUENCY_SPECS[kind])

        def frequency(scales: np.ndarray) -> tuple[float, np.ndarray]:
            value, gradient = function(gains, scales)
            return float(value), np.array(gradient).ravel()

        return frequency
    assert curve is not None  # a run's figure: the run through a curve
    low = float(box_bounds(spec)[1, 0])
    steps = STEP_BLOCK * math.ceil(build_scenario(spec, speed_kmh * low, curve).steps / STEP_BLOCK)
    function = _run_function(spec, speed_kmh, steps, _RUN_SPECS[kind])

    def run(scales: np.ndarray) -> tuple[float, np.ndarray]:
        inputs, moved = _run_inputs(spec, speed_kmh, curve, scales[1], steps)
        value, gradient, by_inputs = function(gains, scales, inputs)
        gradient = np.array(gradient).ravel()
        gradient[1] += float(np.sum(np.array(by_inputs) * moved))
        return float(value), gradient

    return run


def _ascend(objective, bounds: np.ndarray, starts: Sequence[np.ndarray]) -> np.ndarray:
    """The scales maximising ``objective`` found by bounded quasi-Newton ascent (L-BFGS-B
    with the exact gradient) from each of ``starts``."""
    free = bounds[:, 1] > bounds[:, 0]
    span = np.where(free, bounds[:, 1] - bounds[:, 0], 1.0)

    def negative(unit: np.ndarray) -> tuple[float, np.ndarray]:
        scales = bounds[:, 0] + unit * span
        value, gradient = objective(scales)
        if not math.isfinite(value):
            return 1e30, np.zeros_like(unit)
        return -value, -gradient * span * free

    best, best_value = None, -math.inf
    for start in starts:
        unit = np.where(free, (start - bounds[:, 0]) / span, 0.0)
        found = minimize(
            negative, unit, jac=True, method="L-BFGS-B", bounds=[(0, 1)] * len(unit), options={"maxiter": 30}
        )
        if -found.fun > best_value:
            best, best_value = found.x, -found.fun
    return bounds[:, 0] + best * span


def worst_case(
    spec: Spec, rows: Sequence[dict[str, float]], points: Sequence[tuple[str, float, float | None]]
) -> list[WorstPoint]:
    """Per gated spec, the worst point of the box the search finds at ``points``
    (``(spec, scheduled speed, radius)``), judged by the figures code."""
    from tuner.design.starts import tune_executor

    tasks = [(spec, rows, kind, speed, radius) for kind, speed, radius in points]
    with tune_executor(spec) as executor:  # one task per point: the tune's processes, or Dask
        judged = executor.starmap(_worst_at, tasks, chunk_size=1, label="box search")
    found: dict[str, WorstPoint] = {}
    for candidates in judged:  # in the points' order, whichever task ended first
        for point in candidates:
            if point.spec not in found or point.margin < found[point.spec].margin:
                found[point.spec] = point
    return sorted(found.values(), key=lambda point: point.margin)


def _worst_at(
    spec: Spec, rows: Sequence[dict[str, float]], kind: str, speed: float, radius: float | None
) -> list[WorstPoint]:
    """The ascent's answer and the worst corner of ``kind`` at one point, both judged by
    the figures code (the CasADi functions are built here, once per process)."""
    bounds = box_bounds(spec)
    corners = [np.array(model.as_tuple()) for model in _corner_models(spec)]
    model = loop_model(spec.controller)
    gains = interpolate(rows, speed)
    vector = np.array([gains[key] for key in model.gain_keys])
    curve = {curve.radius_m: curve for curve in spec.track.curves}.get(radius)
    objective = _objective(spec, kind, speed, curve, vector)
    at_corners = [(objective(corner)[0], index) for index, corner in enumerate(corners)]
    best_corner = corners[max(at_corners)[1]]
    scales = _ascend(objective, bounds, [best_corner, bounds.mean(axis=1)])
    candidates = [PlantModel(*map(float, scales)), PlantModel(*map(float, best_corner))]
    return [_judge(spec, gains, kind, speed, radius, candidate) for candidate in candidates]


def _corner_models(spec: Spec) -> list[PlantModel]:
    bounds = box_bounds(spec)
    models = [NOMINAL]
    for values in np.array(np.meshgrid(*[np.unique(b) for b in bounds], indexing="ij")).reshape(len(bounds), -1).T:
        models.append(PlantModel(*map(float, values)))
    return sorted(set(models))


def _judge(spec: Spec, gains, kind: str, speed: float, radius: float | None, model: PlantModel) -> WorstPoint:
    """The figures code's value and margin of ``kind`` at a box point."""
    evaluation = evaluate_point(spec, gains, OperatingPoint(speed, model))
    points = [p for p in evaluation.points if radius is None or p.radius_m == radius]
    worst = min(points, key=lambda p: spec_margins(spec, p).get(kind, math.inf) if p.checks["stable"] else -math.inf)
    margin = spec_margins(spec, worst).get(kind, math.inf) if worst.checks["stable"] else -math.inf
    return WorstPoint(
        kind,
        speed,
        None if kind in _FREQUENCY_SPECS else worst.radius_m,
        model,
        getattr(worst, _FIGURE_KEYS[kind]),
        margin,
    )


def _tightest(spec: Spec, scenarios: ScenarioSet, evaluations) -> list[tuple[str, float, float | None]]:
    """Per gated spec, the :data:`_SEARCH_POINTS` (speed, curve) points of the scenario
    set with the smallest margin over its plant models."""
    assert spec.robustness is not None
    gated = frozenset(spec.robustness.held_specs)
    tightest: dict[str, dict[tuple[float, float | None], float]] = {}
    for index, evaluation in enumerate(evaluations):
        speed = scenarios.points[index].speed_kmh
        for figures in evaluation.points:
            for name, margin in spec_margins(spec, figures).items():
                if name not in gated or name not in _FIGURE_KEYS:
                    continue
                key = (speed, None if name in _FREQUENCY_SPECS else figures.radius_m)
                slot = tightest.setdefault(name, {})
                slot[key] = min(slot.get(key, math.inf), margin)
    points = []
    for name, margins in tightest.items():
        ranked = sorted(margins.items(), key=lambda item: item[1])[:_SEARCH_POINTS]
        points += [(name, speed, radius) for (speed, radius), _ in ranked]
    return points


def hold_box(
    spec: Spec,
    scenarios: ScenarioSet,
    chosen: StartRecord,
    progress: Callable[[str], None],
    evaluations: Sequence[Evaluation] | None = None,
) -> tuple[ScenarioSet, StartRecord, BoxRecord, list[StartRecord]]:
    """Search the box for each gated spec's worst point, add the violating ones to the
    scenario set's plant models and re-solve from the current answer, until none
    violates a gated spec by more than :data:`TOLERANCE`. ``evaluations``: the figures
    of ``chosen`` over ``scenarios`` as its start judged them (None: evaluated here)."""
    extra: list[StartRecord] = []
    worst: list[WorstPoint] = []
    corners = [model for model in _corner_models(spec) if not model.nominal]
    missing = set(corners) - set(scenarios.models())
    if missing:  # the nominal design first; now the box's corners at every breakpoint
        progress(f"robustness: the box's {len(corners)} corners at every breakpoint; re-solving")
        with_corners = scenarios.with_models(sorted(missing))
        candidate, evaluations = run_starts(
            spec, with_corners, [("corners", chosen.breakpoints)], progress, restarts=False
        )[0]
        extra.append(candidate)
        scenarios, chosen = with_corners, candidate
    rounds = 0
    for rounds in range(1, _ROUNDS + 1):
        rows = [{"speed_kmh": s, **g} for s, g in zip(scenarios.breakpoints_kmh, chosen.breakpoints, strict=True)]
        if evaluations is None:
            evaluations = evaluate_set(spec, scenarios, chosen.breakpoints)
        progress(f"robustness: searching the box for the worst plant (round {rounds})")
        worst = worst_case(spec, rows, _tightest(spec, scenarios, evaluations))
        violating = [point for point in worst if point.margin < -TOLERANCE]
        new = {OperatingPoint(point.speed_kmh, point.model) for point in violating} - set(scenarios.points)
        if not violating or not new:
            break
        # the worst plant joins where it was found, and at every breakpoint
        refined = scenarios.with_points(sorted(new, key=lambda p: (p.speed_kmh, p.model)))
        refined = refined.with_models([point.model for point in sorted(new, key=lambda p: p.model)])
        progress(f"robustness: {len(new)} worst plant{'s' if len(new) > 1 else ''} added; re-solving")
        candidate, judged = run_starts(spec, refined, [("robust", chosen.breakpoints)], progress, restarts=False)[0]
        extra.append(candidate)
        if not candidate.passed and chosen.passed:
            break
        scenarios, chosen, evaluations = refined, candidate, judged
    record = BoxRecord(tuple(m for m in scenarios.models() if not m.nominal), tuple(worst), rounds)
    if not record.held:
        rows = [{"speed_kmh": s, **g} for s, g in zip(scenarios.breakpoints_kmh, chosen.breakpoints, strict=True)]
        progress("robustness: the box cannot be held; shrinking it to the largest the design holds")
        record = replace(record, largest_held=largest_held_box(spec, scenarios, rows))
    return scenarios, chosen, record, extra


def shrunk(spec: Spec, fraction: float) -> Spec:
    """The spec with its box's tau and speed intervals shrunk about 1 to ``fraction``."""
    box = spec.robustness
    assert box is not None

    def about_one(interval):
        return tuple(1 + fraction * (edge - 1) for edge in interval)

    smaller = box.model_copy(update={"tau_scale": about_one(box.tau_scale), "speed_scale": about_one(box.speed_scale)})
    return spec.model_copy(update={"robustness": smaller})


def largest_held_box(spec: Spec, scenarios: ScenarioSet, rows, steps: int = 5) -> float:
    """The largest fraction (to 1/2**steps) of the box's tau and speed intervals, shrunk
    about 1, over which the worst-case search finds the design holding every gated spec
    of ``spec`` (in a tune, the design spec: the limits moved in by
    ``specs.min_margin_pct``, so the box reported is held with that margin)."""
    evaluations = evaluate_set(spec, scenarios, breakpoint_gains(rows))
    points = _tightest(spec, scenarios, evaluations)
    low, high = 0.0, 1.0
    for _ in range(steps):
        middle = (low + high) / 2
        if all(point.margin >= -TOLERANCE for point in worst_case(shrunk(spec, middle), rows, points)):
            low = middle
        else:
            high = middle
    return low

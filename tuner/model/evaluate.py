"""The figures of docs/figures.md at every speed x curve, and whether each spec holds.

All figures come from the one symbolic loop of :mod:`tuner.model.loop`, evaluated
numerically: the run under the track's ``beta`` (lateral peak, stroke, stroke rate),
a unit step of the reference (overshoot), the frequency responses on the unit circle
(bandwidths, Ms, noise gain) and the polynomial steady state under the unbounded
quadratic disturbance (the final value theorem of eqs. 11, 14 and 19, on the
discrete loop).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from tuner.core.units import kmh_to_m_s
from tuner.model.buffers import evaluated
from tuner.model.loop import FREQUENCY_ROWS, LoopModel, loop_model, plant_vector
from tuner.model.margins import delay_margin_s, inner_loop_radius
from tuner.model.refinement import Search, first_crossing, last_crossing, peak_search, settle
from tuner.model.scenarios import OperatingPoint, ScenarioSet, model_plant
from tuner.model.track import STEP_BLOCK, Scenario, build_scenario
from tuner.results.interpolation import interpolate
from tuner.spec.figures import FIGURES
from tuner.spec.schema import BandwidthDefinition, Curve, Spec
from tuner.spec.verdicts import FIGURE_KEYS, Evaluation, PointFigures, decay_time_s, spec_checks

__all__ = [
    "SpeedFigures",
    "gain_vector",
    "scenario_inputs",
    "run_outputs",
    "speed_figures",
    "speeds_figures",
    "steady_state_error_m",
    "evaluate",
    "peak_frequency",
    "spectral_radius",
    "bandwidths",
    "design_plant",
    "RUN_FIGURES",
    "point_values",
    "point_figures",
    "evaluate_point",
    "evaluate_points",
    "evaluate_set",
]

_LOWEST_FREQUENCY_RAD_S = 1e-3
_FIGURE_FREQUENCY_POINTS = 3000
_FREQUENCY_BLOCK = 25  # frequencies a grid evaluation takes at once (3000 = 120 blocks)
_BETA_ENTRIES = [6, 7]  # the plant vector's beta_scale and beta_delay_s (tuner.model.loop): the feed-forward's only
_NEUTRAL_BETA = [1.0, 0.0]


def gain_vector(model: LoopModel, gains: dict[str, float]) -> np.ndarray:
    """Gains in the loop's order."""
    return np.array([float(gains[key]) for key in model.gain_keys])


def scenario_inputs(scenario: Scenario, reference_m: float = 0.0) -> np.ndarray:
    """The loop's ``W`` input, ``3 x N``: reference, ``beta_k`` and ``beta_k+1``."""
    beta = scenario.beta_rad
    return np.vstack([np.full(scenario.steps, reference_m), beta[:-1], beta[1:]])


def run_outputs(model: LoopModel, gains: np.ndarray, plant: np.ndarray, inputs: np.ndarray) -> np.ndarray:
    """Outputs ``3 x N`` of the loop from rest: y (m), stroke (m), stroke rate (m/s)."""
    return evaluated(model.simulator(inputs.shape[1]), gains, plant, inputs)[0]


def spectral_radius(model: LoopModel, gains: np.ndarray, plant: np.ndarray) -> float:
    """Largest closed-loop eigenvalue modulus; below 1 is stable."""
    matrices = evaluated(model.matrices, gains, plant)
    return float(np.max(np.abs(np.linalg.eigvals(matrices[0]))))


def steady_state_error_m(
    model: LoopModel, gains: np.ndarray, plant: np.ndarray, wheelbase_m: float, radius_m: float
) -> float:
    """Final error ``e = -y`` (m) under ``beta = V^2 t^2 / (2 P R)`` on the discrete loop.

    A stable loop driven by ``beta_k = c Ts^2 k^2`` settles onto ``x_k = X0 + X1 k +
    X2 k^2``; matching powers of ``k`` in ``x_k+1 = A x_k + B w_k`` gives three
    linear solves with ``I - A``. The error is finite when the ``k`` and ``k^2``
    terms of ``y`` vanish (the loop has enough integrators) and infinite otherwise.
    """
    a, b, c, d = evaluated(model.matrices, gains, plant)
    identity = np.eye(a.shape[0])
    ts = model.sample_time_s
    scale = plant[3] ** 2 / (2 * wheelbase_m * radius_m) * ts**2
    w2 = np.array([0.0, scale, scale])
    w1 = np.array([0.0, 0.0, 2 * scale])
    w0 = np.array([0.0, 0.0, scale])
    x2 = np.linalg.solve(identity - a, b @ w2)
    x1 = np.linalg.solve(identity - a, b @ w1 - 2 * x2)
    x0 = np.linalg.solve(identity - a, b @ w0 - x1 - x2)
    q2, q1, q0 = (c[0] @ x + d[0] @ w for x, w in ((x2, w2), (x1, w1), (x0, w0)))
    growth_m_s = abs(q1) / ts + abs(q2) / ts**2
    if growth_m_s > 1e-9 * max(1.0, scale / ts**2):
        return -math.copysign(math.inf, q2 if abs(q2) > 0 else q1)
    return -float(q0)


@dataclass(frozen=True)
class SpeedFigures:
    """Figures that depend on the speed only (not on the curve); ``outer_bandwidth_rad_s``
    is the crossing of ``|T_outer|`` the spec's ``bandwidth_definition`` names. The
    commissioning margins (docs/figures.md): ``outer_max_sensitivity``, the peak of
    ``|S_outer|`` (the loop broken at the lateral reading, an inner loop closed; with one
    loop its Ms); ``inner_max_sensitivity``, the peak of ``|S_inner|`` (the inner loop
    alone; infinite when it is unstable alone, None without one); ``delay_margin_s`` (s)
    at the plant input (:func:`tuner.model.margins.delay_margin_s`; 0 when unstable)."""

    overshoot_pct: float
    inner_bandwidth_rad_s: float | None
    outer_bandwidth_rad_s: float
    max_sensitivity: float
    noise_gain: float
    spectral_radius: float
    outer_first_crossing_rad_s: float
    outer_last_crossing_rad_s: float
    max_complementary_sensitivity: float
    slowest_decay_s: float
    outer_max_sensitivity: float
    inner_max_sensitivity: float | None
    delay_margin_s: float
    step_peak: float = math.inf

    @property
    def bandwidth_ratio(self) -> float | None:
        if self.inner_bandwidth_rad_s is None:
            return None
        if self.spectral_radius >= 1 or self.outer_bandwidth_rad_s <= 0:
            return math.inf
        return self.inner_bandwidth_rad_s / self.outer_bandwidth_rad_s


def _frequency_grid(model: LoopModel, points: int) -> np.ndarray:
    nyquist = math.pi / model.sample_time_s
    return np.logspace(math.log10(_LOWEST_FREQUENCY_RAD_S), math.log10(nyquist), points)


def _frequency_responses(model: LoopModel, gains, plant, omegas: np.ndarray) -> np.ndarray:
    """The outputs of :attr:`LoopModel.frequency` (rows) at every one of ``omegas``."""
    blocks = np.ones(omegas.size // _FREQUENCY_BLOCK)
    mapped = evaluated(_grid_function(model, omegas.size), np.outer(gains, blocks), np.outer(plant, blocks), omegas)
    return np.vstack(mapped)


@lru_cache(maxsize=16)
def _grid_function(model: LoopModel, points: int) -> ca.Function:
    """``(gains, plant, omega[1 x points]) -> 1 x points rows``, one per output of :attr:`LoopModel.frequency`.

    :data:`_FREQUENCY_BLOCK` frequencies are written into one SX function, mapped over
    the blocks, so that the map's cost per call of the function (about half of
    :meth:`LoopModel.frequency_map`'s time) is paid once a block: the same operations
    on the same numbers. (Merging the block's common subexpressions, CasADi's ``cse``,
    saves another 8% of an evaluation for four times the 6 ms it takes to build.)
    """
    if points % _FREQUENCY_BLOCK:
        raise ValueError(f"points: expected a multiple of {_FREQUENCY_BLOCK}, got {points}")
    gains, plant, _ = model.frequency.sx_in()
    omegas = ca.SX.sym("omega", 1, _FREQUENCY_BLOCK)
    responses = [model.frequency(gains, plant, omegas[k]) for k in range(_FREQUENCY_BLOCK)]
    rows = [ca.densify(ca.horzcat(*[response[row] for response in responses])) for row in range(FREQUENCY_ROWS)]
    block = ca.Function("loop_frequency_block", [gains, plant, omegas], rows)
    return block.map(points // _FREQUENCY_BLOCK)


def peak_frequency(model: LoopModel, gains: np.ndarray, plant: np.ndarray, output: int) -> tuple[float, float]:
    """Where (rad/s) and how high the squared frequency output ``output`` of
    :attr:`LoopModel.frequency` peaks (0: ``|S|^2``, 1: ``|C S|^2``)."""
    omegas = _frequency_grid(model, _FIGURE_FREQUENCY_POINTS)
    values = _frequency_responses(model, gains, plant, omegas)[output]
    return settle(model, [peak_search(omegas, values, output)], gains, plant)[0]


def _outer_bandwidth(definition: BandwidthDefinition, first_rad_s: float, last_rad_s: float) -> float:
    """The crossing of ``|T_outer|`` that ``definition`` names (rad/s)."""
    return last_rad_s if definition is BandwidthDefinition.SEPARATION else first_rad_s


def bandwidths(
    model: LoopModel,
    gains: np.ndarray,
    plant: np.ndarray,
    definition: BandwidthDefinition = BandwidthDefinition.SEPARATION,
) -> tuple[float | None, float, float]:
    """``(inner, outer, spectral_radius)``: the two bandwidths (rad/s; inner None for
    F-PI, outer by ``definition``) exactly as :func:`speed_figures` reports them,
    without its other figures."""
    radius = spectral_radius(model, gains, plant)
    if radius >= 1:
        return (math.inf if model.has_inner_loop else None), 0.0, radius
    omegas = _frequency_grid(model, _FIGURE_FREQUENCY_POINTS)
    _, _, inner2, outer2 = _frequency_responses(model, gains, plant, omegas)[:4]
    searches = [
        last_crossing(omegas, outer2, 3)
        if definition is BandwidthDefinition.SEPARATION
        else first_crossing(omegas, outer2, 3)
    ]
    if model.has_inner_loop:
        searches.append(first_crossing(omegas, inner2, 2))
    found = [omega for omega, _ in settle(model, searches, gains, plant)]
    return (found[1] if model.has_inner_loop else None), found[0], radius


def _frequency_searches(model: LoopModel, gains: np.ndarray, plant: np.ndarray) -> list[Search]:
    """The searches of one speed's frequency figures on the grid: the peaks of ``|S|``,
    ``|C S|``, ``|T_outer|`` and ``|S_outer|``, the first and last crossings of
    ``|T_outer|`` and, with an inner loop, the first of ``|T_inner|`` and the peak of
    ``|S_inner|``."""
    omegas = _frequency_grid(model, _FIGURE_FREQUENCY_POINTS)
    sensitivity2, noise2, inner2, outer2, outer_sensitivity2, inner_sensitivity2 = _frequency_responses(
        model, gains, plant, omegas
    )
    searches = [
        peak_search(omegas, sensitivity2, 0),
        peak_search(omegas, noise2, 1),
        peak_search(omegas, outer2, 3),
        first_crossing(omegas, outer2, 3),
        last_crossing(omegas, outer2, 3),
        peak_search(omegas, outer_sensitivity2, 4),
    ]
    if model.has_inner_loop:
        searches += [first_crossing(omegas, inner2, 2), peak_search(omegas, inner_sensitivity2, 5)]
    return searches


def _inner_sensitivity(model: LoopModel, gains: np.ndarray, plant: np.ndarray, peak2: float) -> float:
    """The inner loop's Ms from the peak of ``|S_inner|^2``: infinite when that loop is
    unstable alone (its ``|S_inner|`` is then no sensitivity of anything that runs)."""
    radius = inner_loop_radius(model, gains, plant)
    return math.sqrt(peak2) if radius is not None and radius < 1 else math.inf


def speed_figures(spec: Spec, model: LoopModel, gains: np.ndarray, plant: np.ndarray) -> SpeedFigures:
    """Overshoot, bandwidths, Ms, peak ``|T_outer|``, noise gain, the slowest decay and
    the commissioning margins at one speed (``plant`` holds it)."""
    return _speeds_figures(spec, model, [(gains, plant)])[0]


def speeds_figures(spec: Spec, operating: Sequence[tuple[dict[str, float], OperatingPoint]]) -> list[SpeedFigures]:
    """:func:`speed_figures` of every ``(gains, point)`` of ``operating`` (scheduled speed and
    plant model), their peaks and crossings refined together: the figures of the speed
    alone that :func:`evaluate_points` gives every curve."""
    model = loop_model(spec.controller)
    speeds = [
        (gain_vector(model, gains), model_plant(spec, point.speed_kmh, point.model)) for gains, point in operating
    ]
    return _speeds_figures(spec, model, speeds)


def _speeds_figures(
    spec: Spec, model: LoopModel, speeds: Sequence[tuple[np.ndarray, np.ndarray]]
) -> list[SpeedFigures]:
    """:func:`speed_figures` of every ``(gains, plant)`` of ``speeds``, their peaks and
    crossings refined together (:func:`~tuner.model.refinement.settle`)."""
    radii = [spectral_radius(model, gains, plant) for gains, plant in speeds]
    searches = {
        index: _frequency_searches(model, gains, plant)
        for index, ((gains, plant), radius) in enumerate(zip(speeds, radii, strict=True))
        if radius < 1
    }
    every = [search for found in searches.values() for search in found]
    columns = [index for index, found in searches.items() for _ in found]
    settled = iter(
        settle(
            model,
            every,
            np.array([speeds[index][0] for index in columns]).T,
            np.array([speeds[index][1] for index in columns]).T,
        )
        if every
        else ()
    )
    steps = STEP_BLOCK * math.ceil(spec.specs.step_duration_s / model.sample_time_s / STEP_BLOCK)
    step_inputs = np.vstack([np.ones(steps), np.zeros(steps), np.zeros(steps)])
    figures = []
    for (gains, plant), radius in zip(speeds, radii, strict=True):
        decay_s = decay_time_s(radius, model.sample_time_s)
        if radius >= 1:
            figures.append(_unstable_speed(model, radius, decay_s))
            continue
        (_, sensitivity2), (_, noise2), (_, outer2), (first, _), (last, _), (_, outer_sensitivity2) = (
            next(settled) for _ in range(6)
        )
        inner = inner_sensitivity = None
        if model.has_inner_loop:
            inner, (_, inner_sensitivity2) = next(settled)[0], next(settled)
            inner_sensitivity = _inner_sensitivity(model, gains, plant, inner_sensitivity2)
        lateral = run_outputs(model, gains, plant, step_inputs)[0]
        figures.append(
            SpeedFigures(
                overshoot_pct=100 * max(0.0, float(lateral.max()) - 1.0),
                inner_bandwidth_rad_s=inner,
                outer_bandwidth_rad_s=_outer_bandwidth(spec.specs.bandwidth_definition, first, last),
                max_sensitivity=math.sqrt(sensitivity2),
                noise_gain=math.sqrt(noise2),
                spectral_radius=radius,
                outer_first_crossing_rad_s=first,
                outer_last_crossing_rad_s=last,
                max_complementary_sensitivity=math.sqrt(outer2),
                slowest_decay_s=decay_s,
                outer_max_sensitivity=math.sqrt(outer_sensitivity2),
                inner_max_sensitivity=inner_sensitivity,
                delay_margin_s=delay_margin_s(model, gains, plant, _frequency_grid(model, _FIGURE_FREQUENCY_POINTS)),
                step_peak=float(lateral.max()),
            )
        )
    return figures


def _unstable_speed(model: LoopModel, radius: float, decay_s: float) -> SpeedFigures:
    """The figures of an unstable loop (spectral radius at or above 1)."""
    return SpeedFigures(
        overshoot_pct=math.inf,
        inner_bandwidth_rad_s=math.inf if model.has_inner_loop else None,
        outer_bandwidth_rad_s=0.0,
        max_sensitivity=math.inf,
        noise_gain=math.inf,
        spectral_radius=radius,
        outer_first_crossing_rad_s=0.0,
        outer_last_crossing_rad_s=0.0,
        max_complementary_sensitivity=math.inf,
        slowest_decay_s=decay_s,
        outer_max_sensitivity=math.inf,
        inner_max_sensitivity=math.inf if model.has_inner_loop else None,
        delay_margin_s=0.0,
        step_peak=math.inf,
    )


RUN_FIGURES = tuple(figure.key for figure in FIGURES if figure.run)
"""The figures of a point's run through its curve; every other figure is its speed's."""


def point_values(
    at_speed: SpeedFigures,
    lateral_peak_mm: float,
    stroke_peak_mm: float,
    stroke_rate_peak_mm_s: float,
    steady_mm: float,
) -> dict[str, Any]:
    """Every figure of a point (:data:`tuner.spec.verdicts.FIGURE_KEYS`) and its spectral
    radius, by key: the speed's (``at_speed``) and the run's peaks (mm, mm/s) and
    steady-state error (mm), as :class:`~tuner.spec.verdicts.PointFigures` and
    :func:`~tuner.spec.verdicts.spec_checks` take them (None where a figure is absent)."""
    values: dict[str, Any] = {key: getattr(at_speed, key) for key in FIGURE_KEYS if key not in RUN_FIGURES}
    return values | {
        "lateral_peak_mm": lateral_peak_mm,
        "stroke_peak_mm": stroke_peak_mm,
        "stroke_rate_peak_mm_s": stroke_rate_peak_mm_s,
        "steady_state_error_mm": steady_mm,
        "spectral_radius": at_speed.spectral_radius,
    }


def point_figures(
    spec: Spec, model: LoopModel, gains: np.ndarray, plant: np.ndarray, scenario: Scenario, at_speed: SpeedFigures
) -> PointFigures:
    """Every figure at one grid point, given the speed's figures."""
    curve: Curve = scenario.curve
    if at_speed.spectral_radius >= 1:
        peak = stroke = rate = math.inf
        steady = math.inf
    else:
        outputs = run_outputs(model, gains, plant, scenario_inputs(scenario))
        peak, stroke, rate = (1e3 * float(np.max(np.abs(row))) for row in outputs)
        steady = 1e3 * steady_state_error_m(model, gains, plant, spec.vehicle.wheelbase_m, curve.radius_m)
    values = point_values(at_speed, peak, stroke, rate, steady)
    checks = spec_checks(spec, values)
    return PointFigures(
        speed_kmh=scenario.speed_kmh,
        radius_m=curve.radius_m,
        angle_deg=curve.angle_deg,
        checks=checks,
        step_peak=at_speed.step_peak,
        **values,  # None where a figure is absent, as PointFigures takes it
    )


def design_plant(spec: Spec, speed_kmh: float) -> np.ndarray:
    """The loop's ``plant`` input of the spec's nominal design model at a speed."""
    return plant_vector(
        spec.actuator.time_constant_s, spec.vehicle.sensor_offset_m, spec.vehicle.lever_m, kmh_to_m_s(speed_kmh)
    )


def evaluate_point(
    spec: Spec, gains: dict[str, float], point: OperatingPoint, curves: list[Curve] | None = None
) -> Evaluation:
    """The figures of ``gains`` at one operating point (scheduled speed, plant model) on
    every curve (or ``curves``): the run at the true speed, the plant scaled, the
    controller's feed-forward model nominal; points are labelled with the scheduled speed."""
    return _points_figures(spec, [(gains, point)], curves or spec.track.curves)[0]


def evaluate_set(spec: Spec, scenarios: ScenarioSet, breakpoints: Sequence[dict[str, float]]) -> list[Evaluation]:
    """The figures at every operating point of ``scenarios`` (one evaluation each), with
    the gains the controller runs there: ``breakpoints`` interpolated at its speed."""
    rows = [{"speed_kmh": speed, **gains} for speed, gains in zip(scenarios.breakpoints_kmh, breakpoints, strict=True)]
    operating = [(interpolate(rows, point.speed_kmh), point) for point in scenarios.points]
    return _points_figures(spec, operating, scenarios.curves or spec.track.curves)


def evaluate_points(
    spec: Spec, operating: Sequence[tuple[dict[str, float], OperatingPoint]], curves: Sequence[Curve] | None = None
) -> list[Evaluation]:
    """:func:`evaluate_point` of every ``(gains, point)`` of ``operating`` (on every curve,
    or ``curves``), the same figures, their speeds' refinements done together."""
    return _points_figures(spec, operating, curves or spec.track.curves)


def _points_figures(
    spec: Spec, operating: Sequence[tuple[dict[str, float], OperatingPoint]], curves: Sequence[Curve]
) -> list[Evaluation]:
    """:func:`evaluate_point` of every ``(gains, point)`` of ``operating``, the speeds'
    figures of all of them refined together (:func:`_speeds_figures`)."""
    model = loop_model(spec.controller)
    speeds = [
        (gain_vector(model, gains), model_plant(spec, point.speed_kmh, point.model)) for gains, point in operating
    ]
    # the speed's figures once per gains and loop: points that differ by the measured beta's
    # scale and lag alone (outside the loop, in the feed-forward) share them
    distinct: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
    keys = []
    for vector, plant in speeds:
        loop_plant = plant.copy()
        loop_plant[_BETA_ENTRIES] = _NEUTRAL_BETA
        keys.append(vector.tobytes() + loop_plant.tobytes())
        distinct.setdefault(keys[-1], (vector, loop_plant))
    found = dict(zip(distinct, _speeds_figures(spec, model, list(distinct.values())), strict=True))
    evaluations = []
    for (_, point), (vector, plant), at_speed in zip(operating, speeds, (found[key] for key in keys), strict=True):
        points = []
        for curve in curves:
            scenario = build_scenario(spec, point.true_speed_kmh, curve)
            figures = point_figures(spec, model, vector, plant, scenario, at_speed)
            points.append(replace(figures, speed_kmh=point.speed_kmh))
        evaluations.append(Evaluation(tuple(points)))
    return evaluations


def evaluate(spec: Spec, gains: dict[str, float], speeds_kmh: list[float] | None = None) -> Evaluation:
    """The figures of ``gains`` at every speed x curve of the spec (or of ``speeds_kmh``)."""
    operating = [(gains, OperatingPoint(speed)) for speed in speeds_kmh or spec.operating.speeds_kmh]
    evaluations = _points_figures(spec, operating, spec.track.curves)
    return Evaluation(tuple(point for evaluation in evaluations for point in evaluation.points))

"""The series the report plots, from the figures code (:mod:`tuner.model.evaluate`) itself.

:mod:`tuner.model.evaluate` reduces each run and each frequency response to its peak; the
report draws the whole curve. The functions here return those curves from the same
loop functions, the same inputs and the same plant vectors, so the peak of a plotted
series is the figure ``tune`` and ``check`` report, to the last bit for the time
histories and to rounding for the frequency responses (whose peak and crossing
frequencies are put on the plotted grid). Plain numpy: no matplotlib here.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from tuner.model.evaluate import (
    design_plant,
    evaluate_points,
    gain_vector,
    peak_frequency,
    point_figures,
    run_outputs,
    scenario_inputs,
    spectral_radius,
    speed_figures,
)
from tuner.model.loop import loop_model
from tuner.model.scenarios import OperatingPoint
from tuner.model.track import build_scenario
from tuner.results.gains import GainsRecord
from tuner.results.interpolation import gains_at_speed
from tuner.spec.schema import Curve, Spec
from tuner.spec.verdicts import PointFigures, spec_margins

__all__ = [
    "TimeHistory",
    "LoopShape",
    "GridCell",
    "HeatRow",
    "HeatGrid",
    "BoxCell",
    "time_history",
    "loop_shape",
    "grid_cells",
    "speed_cells",
    "heat_grid",
    "cell_peak_mm",
    "speed_label",
    "perturbed_plant",
    "box_cells",
    "report_speeds",
]

_SHAPE_POINTS = 600
HEAT_ROWS = 24  # most rows a heat map draws: more speeds are binned, each row the worst of its speeds
_LOWEST_PLOTTED_RAD_S = 1e-2


@dataclass(frozen=True)
class TimeHistory:
    """One run through a curve: time (s), lateral reading y (mm), stroke (mm), stroke rate (mm/s)."""

    speed_kmh: float
    radius_m: float
    time_s: np.ndarray
    lateral_mm: np.ndarray
    stroke_mm: np.ndarray
    stroke_rate_mm_s: np.ndarray
    figures: PointFigures


@dataclass(frozen=True)
class LoopShape:
    """Magnitudes (absolute, not dB) over frequency (rad/s) at one speed, and the figures
    that :func:`tuner.model.evaluate.speed_figures` reports there."""

    speed_kmh: float
    omega_rad_s: np.ndarray
    sensitivity: np.ndarray
    noise: np.ndarray
    inner: np.ndarray | None
    outer: np.ndarray
    max_sensitivity: float
    sensitivity_peak_rad_s: float
    noise_gain: float
    noise_peak_rad_s: float
    inner_bandwidth_rad_s: float | None
    outer_bandwidth_rad_s: float
    stable: bool
    outer_first_crossing_rad_s: float = math.nan
    outer_last_crossing_rad_s: float = math.nan


@dataclass(frozen=True)
class GridCell:
    """One speed x curve of the report's grid: its figures and its smallest margin."""

    figures: PointFigures
    margin: float
    margin_spec: str


@dataclass(frozen=True)
class HeatRow:
    """One row of a heat map: the consecutive grid speeds (km/h) it stands for, their
    label, and per radius (ascending) the cell of the lowest margin and the cell of the
    highest lateral peak among those speeds."""

    speeds_kmh: tuple[float, ...]
    label: str
    lowest_margin: tuple[GridCell, ...]
    highest_peak: tuple[GridCell, ...]


@dataclass(frozen=True)
class HeatGrid:
    """The heat maps' rows over the radii (m), and the grid's worst cells: the lowest
    margin and the highest lateral peak."""

    radii_m: tuple[float, ...]
    rows: tuple[HeatRow, ...]
    worst_margin: GridCell
    highest_peak: GridCell

    @property
    def binned(self) -> bool:
        """Some row stands for more than one speed."""
        return any(len(row.speeds_kmh) > 1 for row in self.rows)


@dataclass(frozen=True)
class BoxCell:
    """One plant of the uncertainty box: worst Ms and lateral peak (mm) over the grid."""

    tau_scale: float
    speed_scale: float
    max_sensitivity: float
    lateral_peak_mm: float


def report_speeds(spec: Spec, record: GainsRecord, verified_kmh: list[float] | None = None) -> list[float]:
    """The speeds (km/h) of the report's grid: the spec's, every breakpoint and every
    speed the schedule was verified at."""
    speeds = {float(speed) for speed in spec.operating.speeds_kmh}
    speeds.update(row["speed_kmh"] for row in record.schedule)
    speeds.update(verified_kmh or [])
    return sorted({round(speed, 9) for speed in speeds})


def time_history(spec: Spec, gains: dict[str, float], speed_kmh: float, curve: Curve) -> TimeHistory:
    """The run of :func:`tuner.model.evaluate.point_figures` at one speed (km/h) and curve, whole.

    The outputs are those of the loop's simulator on the same scenario; sample ``k``
    is the period starting at ``k Ts``.
    """
    model = loop_model(spec.controller)
    vector = gain_vector(model, gains)
    plant = design_plant(spec, speed_kmh)
    scenario = build_scenario(spec, speed_kmh, curve)
    at_speed = speed_figures(spec, model, vector, plant)
    figures = point_figures(spec, model, vector, plant, scenario, at_speed)
    if at_speed.spectral_radius >= 1:
        empty = np.full(scenario.steps, math.nan)
        outputs = np.vstack([empty, empty, empty])
    else:
        outputs = run_outputs(model, vector, plant, scenario_inputs(scenario))
    time = np.arange(scenario.steps) * model.sample_time_s
    return TimeHistory(speed_kmh, curve.radius_m, time, 1e3 * outputs[0], 1e3 * outputs[1], 1e3 * outputs[2], figures)


def loop_shape(spec: Spec, gains: dict[str, float], speed_kmh: float) -> LoopShape:
    """``|S|``, ``|C S|``, ``|T_inner|`` and ``|T_outer|`` at one speed (km/h), on a
    log grid up to Nyquist that holds the peak and -3 dB crossing frequencies."""
    model = loop_model(spec.controller)
    vector = gain_vector(model, gains)
    plant = design_plant(spec, speed_kmh)
    figures = speed_figures(spec, model, vector, plant)
    nyquist = math.pi / model.sample_time_s
    stable = figures.spectral_radius < 1
    sensitivity_at = noise_at = math.nan
    special = []
    if stable:
        sensitivity_at, _ = peak_frequency(model, vector, plant, 0)
        noise_at, _ = peak_frequency(model, vector, plant, 1)
        crossings = [
            figures.inner_bandwidth_rad_s,
            figures.outer_first_crossing_rad_s,
            figures.outer_last_crossing_rad_s,
        ]
        special = [sensitivity_at, noise_at, *(w for w in crossings if w is not None and math.isfinite(w))]
    grid = np.logspace(math.log10(_LOWEST_PLOTTED_RAD_S), math.log10(nyquist), _SHAPE_POINTS)
    omegas = np.unique(np.concatenate([grid, np.array(special, float)]))
    responses = model.frequency_map(omegas.size)(vector, plant, omegas[None, :])
    sensitivity2, noise2, inner2, outer2 = (np.sqrt(np.array(row, float).ravel()) for row in responses[:4])
    return LoopShape(
        speed_kmh=speed_kmh,
        omega_rad_s=omegas,
        sensitivity=sensitivity2,
        noise=noise2,
        inner=inner2 if model.has_inner_loop else None,
        outer=outer2,
        max_sensitivity=figures.max_sensitivity,
        sensitivity_peak_rad_s=sensitivity_at,
        noise_gain=figures.noise_gain,
        noise_peak_rad_s=noise_at,
        inner_bandwidth_rad_s=figures.inner_bandwidth_rad_s,
        outer_bandwidth_rad_s=figures.outer_bandwidth_rad_s,
        stable=stable,
        outer_first_crossing_rad_s=figures.outer_first_crossing_rad_s,
        outer_last_crossing_rad_s=figures.outer_last_crossing_rad_s,
    )


def grid_cells(spec: Spec, record: GainsRecord, speeds_kmh: list[float], executor=None) -> list[GridCell]:
    """Every speed (km/h) x curve with the gains the controller runs there, judged by
    :func:`tuner.model.evaluate.point_figures` and :func:`tuner.spec.verdicts.spec_margins`;
    a few speeds per task of ``executor`` when one is given (the report's processes)."""
    if executor is None:
        per_speed = speed_cells(spec, record, list(speeds_kmh))
    else:
        per_speed = executor.map_chunks(functools.partial(speed_cells, spec, record), speeds_kmh, label="report grid")
    return [cell for cells in per_speed for cell in cells]


def speed_cells(spec: Spec, record: GainsRecord, speeds_kmh: list[float]) -> list[list[GridCell]]:
    """The cells of :func:`grid_cells` at each of ``speeds_kmh``, a cell per curve; the
    speeds' figures evaluated together (:func:`tuner.model.evaluate.evaluate_points`)."""
    operating = [(gains_at_speed(record, speed), OperatingPoint(speed)) for speed in speeds_kmh]
    per_speed = []
    for evaluation in evaluate_points(spec, operating):
        cells = []
        for point in evaluation.points:
            margins = spec_margins(spec, point)
            if point.spectral_radius >= 1:
                name, margin = "stable", -math.inf
            else:
                name, margin = min(margins.items(), key=lambda item: item[1])
            cells.append(GridCell(point, margin, name))
        per_speed.append(cells)
    return per_speed


def speed_label(speed_kmh: float) -> str:
    """A speed (km/h) as the heat maps and tables label it: 3 significant digits."""
    return f"{speed_kmh:.3g}"


def cell_peak_mm(cell: GridCell) -> float:
    """A cell's lateral peak (mm), ``inf`` where the run has none (an unstable loop)."""
    return cell.figures.lateral_peak_mm if not math.isnan(cell.figures.lateral_peak_mm) else math.inf


def heat_grid(cells: list[GridCell], most_rows: int = HEAT_ROWS) -> HeatGrid:
    """The rows of the heat maps: one per speed (km/h) up to ``most_rows`` speeds, else
    consecutive speeds binned ``ceil(speeds / most_rows)`` to a row, each row showing
    the worst of its speeds per radius (lowest margin, highest lateral peak)."""
    speeds = sorted({cell.figures.speed_kmh for cell in cells})
    radii = tuple(sorted({cell.figures.radius_m for cell in cells}))
    by_point = {(cell.figures.speed_kmh, cell.figures.radius_m): cell for cell in cells}
    size = math.ceil(len(speeds) / most_rows)
    rows = []
    for start in range(0, len(speeds), size):
        group = tuple(speeds[start : start + size])
        label = speed_label(group[0]) if len(group) == 1 else f"{speed_label(group[0])}-{speed_label(group[-1])}"
        columns = [[by_point[(speed, radius)] for speed in group] for radius in radii]
        lowest = tuple(min(column, key=lambda cell: cell.margin) for column in columns)
        highest = tuple(max(column, key=cell_peak_mm) for column in columns)
        rows.append(HeatRow(group, label, lowest, highest))
    return HeatGrid(radii, tuple(rows), min(cells, key=lambda cell: cell.margin), max(cells, key=cell_peak_mm))


def perturbed_plant(spec: Spec, speed_kmh: float, tau_scale: float, speed_scale: float) -> np.ndarray:
    """The loop's ``plant`` input with the actuator's tau and the tram's speed scaled,
    while the feed-forward keeps the spec's nominal tau and lever (docs/model.md, the loop)."""
    plant = design_plant(spec, speed_kmh * speed_scale)
    plant[0] = spec.actuator.time_constant_s * tau_scale
    plant[4] = spec.actuator.time_constant_s
    plant[5] = spec.vehicle.lever_m
    return plant


def box_cells(spec: Spec, record: GainsRecord, tau_scales: list[float], speed_scales: list[float]) -> list[BoxCell]:
    """Worst Ms and lateral peak (mm) over the spec's grid speeds and curves for every
    ``tau_scale x speed_scale``; the gains are scheduled at the nominal speed (the
    speed reading is off by the same factor) and ``beta`` is that of the actual speed."""
    model = loop_model(spec.controller)
    cells = []
    for tau_scale in tau_scales:
        for speed_scale in speed_scales:
            worst_ms = worst_peak = 0.0
            for speed in spec.operating.speeds_kmh:
                vector = gain_vector(model, gains_at_speed(record, speed))
                plant = perturbed_plant(spec, speed, tau_scale, speed_scale)
                if spectral_radius(model, vector, plant) >= 1:
                    worst_ms = worst_peak = math.inf
                    break
                # the two figures as speed_figures and point_figures compute them, without the others
                worst_ms = max(worst_ms, math.sqrt(peak_frequency(model, vector, plant, 0)[1]))
                for curve in spec.track.curves:
                    inputs = scenario_inputs(build_scenario(spec, speed * speed_scale, curve))
                    lateral = run_outputs(model, vector, plant, inputs)[0]
                    worst_peak = max(worst_peak, 1e3 * float(np.max(np.abs(lateral))))
            cells.append(BoxCell(tau_scale, speed_scale, worst_ms, worst_peak))
    return cells

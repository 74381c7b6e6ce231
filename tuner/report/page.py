"""``tuner report DIR [--spec SPEC]``: the tuning report, ``DIR/report/index.html``.

One self-contained page (figures embedded as PNG, no network) and every figure as a
PNG file beside it. Every number drawn comes from :mod:`tuner.report.plotdata`, which
evaluates the figures code (:mod:`tuner.model.evaluate`) that ``tune`` and ``check`` use.

Exit codes as ``tuner check``: 2 when ``DIR`` is missing, unreadable or its files
disagree (:func:`tuner.report.inputs.read_report_inputs`), 1 when the spec changed
since the tune (its sha256 differs from ``gains.yaml``'s ``spec_sha256``: the report
is not written), 0 once written.
"""

from __future__ import annotations

import math
import shlex
import shutil
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tuner.core.atomic import stage_directory
from tuner.core.console import format_figure
from tuner.core.errors import TunerError
from tuner.report.check_record import check_section
from tuner.report.html import PageFigure, PageSection, report_html
from tuner.report.inputs import ReportInputs, read_report_inputs
from tuner.report.margins import LoopMargins, loop_margins, loop_response
from tuner.report.plotdata import (
    box_cells,
    cell_peak_mm,
    grid_cells,
    heat_grid,
    loop_shape,
    report_speeds,
    speed_label,
    time_history,
)
from tuner.report.sections import box_search_table, margins_table, provenance_section, table_section
from tuner.report.speed_changes import (
    design_speed_changes,
    gate_speed_changes,
    speed_change_history,
    speed_change_table,
)
from tuner.report.summary import summary_rows
from tuner.results.interpolation import gains_at_speed
from tuner.runtime.executor import open_executor
from tuner.spec.schema import Spec

__all__ = ["REPORT_FOLDER", "BOX_POINTS", "SPEED_CHANGE_FIGURE", "write_report", "figure_names"]

REPORT_FOLDER = "report"
BOX_POINTS = 5  # the robustness map is BOX_POINTS x BOX_POINTS over the box
SPEED_CHANGE_FIGURE = "speed_change_worst"  # the time history of the worst speed change


@dataclass(frozen=True)
class _Context:
    spec: Spec
    spec_path: Path
    inputs: ReportInputs
    shown_as: Path  # the directory as the commands on the page name it

    def command(self, name: str | None = None) -> str:
        words = ["tuner", "report", str(self.shown_as), "--spec", str(self.spec_path)]
        return shlex.join(words + (["--figure", name] if name else []))


def _reference_label(gains: dict[str, float]) -> str:
    """How the page names the comparison: the spec's own ``controller.gains``, with their values."""
    return "spec's gains " + ", ".join(f"{key} {value:.3g}" for key, value in gains.items())


def _speed_name(speed_kmh: float) -> str:
    return f"{speed_kmh:g}".replace(".", "p")


def _figure(context: _Context, name: str, draw, caption: str, only: str | None) -> PageFigure | None:
    """Draw (unless another figure is asked for) and render one figure."""
    if only is not None and name != only:
        return None
    from tuner.report.plots import png_bytes

    return PageFigure(name, png_bytes(draw()), caption, context.command(name))


def _time_section(context: _Context, cells, only: str | None) -> PageSection:
    from tuner.report.plots.time_history import time_history_figure

    spec, record = context.spec, context.inputs.record
    cases = _time_cases(spec, cells)
    curves = {curve.radius_m: curve for curve in spec.track.curves}
    paper_gains = dict(spec.controller.gains) if spec.controller.gains is not None else None
    label = _reference_label(paper_gains) if paper_gains else ""
    figures = []
    for name, speed, radius, what in cases:

        def draw(speed=speed, radius=radius, what=what):
            tuned = time_history(spec, gains_at_speed(record, speed), speed, curves[radius])
            paper = time_history(spec, paper_gains, speed, curves[radius]) if paper_gains else None
            return time_history_figure(spec, tuned, paper, f"{what}: {speed:g} km/h on R = {radius:g} m", label)

        caption = (
            f"Lateral reading y(t), stroke and stroke rate at {speed:g} km/h on R = {radius:g} m ({what}); "
            "tuned gains solid" + (f", the spec's own controller.gains dashed ({label})." if paper_gains else ".")
        )
        figures.append(_figure(context, name, draw, caption, only))
    return PageSection(
        "Time histories",
        (
            "Through the worst curve of the grid and each curve at the highest speed. Shaded red: beyond the "
            "allowance or the actuator limits; green: within the lateral design target.",
        ),
        tuple(f for f in figures if f is not None),
    )


def _speed_change_section(context: _Context, only: str | None) -> PageSection | None:
    """The spec's speed changes through a curve: the table, and y and the speed over
    the worst one (the highest lateral peak); None for a spec without them."""
    from tuner.report.plots.speed_change import speed_change_figure

    spec, inputs = context.spec, context.inputs
    if not spec.track.speed_changes or (only is not None and only != SPEED_CHANGE_FIGURE):
        return None
    figures = design_speed_changes(spec, inputs.record)
    gate = gate_speed_changes(inputs.check)
    worst = max(figures, key=lambda row: row.run.lateral_mm)
    key = (worst.change.curve, float(worst.change.entry_speed_kmh), float(worst.change.exit_speed_kmh))
    gate_peak = gate[key]["lateral_peak_mm"] if key in gate else None
    caption = (
        f"Lateral reading y(t) and the speed through the worst speed change, {worst.change.describe()} on "
        f"R = {worst.radius_m:g} m (design model, the gains read at the measured speed every period)"
        + (", the gate's peak (check.json) dotted." if gate_peak is not None else "; no gate's peak: see below.")
    )
    drawn = _figure(
        context,
        SPEED_CHANGE_FIGURE,
        lambda: speed_change_figure(spec, speed_change_history(spec, inputs.record, worst), gate_peak),
        caption,
        only,
    )
    paragraphs = (
        "Runs of track.speed_changes: the entry speed until the front pivot reaches the curve, a uniform "
        "acceleration in time until it leaves, the exit speed after (docs/model.md, speed changes through a "
        "curve). tuner analyze and tuner check evaluate them and check gates them; the tune does not hold them.",
    )
    notes: tuple[str, ...] = ()
    if not gate:
        notes = (
            "The check's record (check.json) holds no speed changes for these gains: no gate's figures. Run "
            f"{_check_command(context)}.",
        )
    tables = (speed_change_table(spec, figures, gate),) if only is None else ()
    return PageSection("Speed changes through a curve", paragraphs, (drawn,) if drawn else (), tables, notes)


def _loop_section(context: _Context, only: str | None) -> PageSection:
    from tuner.report.plots.loop_shapes import loop_shapes_figure

    spec, record = context.spec, context.inputs.record
    figures = []
    for speed in spec.operating.speeds_kmh:

        def draw(speed=speed):
            return loop_shapes_figure(spec, loop_shape(spec, gains_at_speed(record, speed), speed))

        caption = (
            f"Loop shapes at {speed:g} km/h with the gains the controller runs there: |S| and Ms, the inner and "
            "outer complementary sensitivities with their -3 dB bandwidths, |C S| and the noise limit; "
            "violated regions shaded."
        )
        figures.append(_figure(context, f"loop_{_speed_name(speed)}kmh", draw, caption, only))
    return PageSection("Loop shapes per grid speed", (), tuple(f for f in figures if f is not None))


def _heat_caption(cells) -> str:
    grid = heat_grid(cells)
    worst, highest = grid.worst_margin, grid.highest_peak
    margin = f"{100 * worst.margin:+.3g}%" if math.isfinite(worst.margin) else "-inf"
    rows = (
        f"{len(grid.rows)} rows of up to {max(len(row.speeds_kmh) for row in grid.rows)} consecutive speeds each, "
        "every cell the worst of its speeds"
        if grid.binned
        else "one row per speed"
    )
    return (
        f"Lateral peak and smallest relative margin over speed x radius ({rows}), each margin labelled with the "
        f"spec that sets it. Framed: the worst cell, {margin} ({worst.margin_spec}) at "
        f"{speed_label(worst.figures.speed_kmh)} km/h on R = {worst.figures.radius_m:g} m, and the highest lateral "
        f"peak, {format_figure(cell_peak_mm(highest))} mm at {speed_label(highest.figures.speed_kmh)} km/h on "
        f"R = {highest.figures.radius_m:g} m."
    )


def _margins_section(context: _Context, cells, margins: dict[float, LoopMargins], only: str | None) -> PageSection:
    """The Bode figure and, for the whole page, the table of ``margins`` (every speed of
    the report's grid, :func:`_grid_margins`) with the commissioning margins of ``cells``
    (the figures of the speed alone, the same on every curve)."""
    from tuner.report.plots.bode import bode_figure

    spec, record = context.spec, context.inputs.record
    tabled = sorted({float(s) for s in spec.operating.speeds_kmh} | {row["speed_kmh"] for row in record.schedule})
    drawn = [float(speed) for speed in spec.operating.speeds_kmh]
    bode = _figure(
        context,
        "bode",
        lambda: bode_figure([loop_response(spec, gains_at_speed(record, s), s) for s in drawn]),
        "Bode plot of L, the loop broken at the plant input, at each grid speed with the gains the controller "
        "runs there; -180 deg and 0 dB dashed.",
        only,
    )
    if only is not None:  # one figure redrawn: no table
        return PageSection("Stability margins at the plant input", (), (bode,) if bode else ())
    limit = spec.specs.max_sensitivity
    at_speed = {cell.figures.speed_kmh: cell.figures for cell in cells}
    table = margins_table(
        [margins[speed] for speed in tabled if speed in margins], limit / (limit - 1) if limit else None, at_speed
    )
    smallest = [
        (
            "phase margin",
            min(margins.values(), key=lambda m: m.phase_margin_deg),
            lambda m: f"{m.phase_margin_deg:.3g} deg",
        ),
        ("gain margin", min(margins.values(), key=lambda m: m.gain_margin), lambda m: f"{m.gain_margin_db:.3g} dB"),
        (
            "delay margin",
            min(margins.values(), key=lambda m: m.delay_margin_s),
            lambda m: f"{1e3 * m.delay_margin_s:.3g} ms",
        ),
    ]
    summary = "; ".join(f"{name} {text(m)} at {speed_label(m.speed_kmh)} km/h" for name, m, text in smallest)
    paragraphs = (
        "L = K P at the plant input, from the design model's closed-loop matrices (tuner.model.loop) opened at the "
        "applied stroke; python-control's stability_margins on its frequency response up to Nyquist. The delay "
        "margin is the phase margin over its gain crossover (wrapped to [0, 360) deg, the smallest over the "
        "crossovers): the extra dead time before the actuator the loop stands.",
        _commissioning_text(spec, cells),
        f"Smallest over all {len(margins)} speeds of the report's grid: {summary}. The table lists the grid speeds"
        + (" and the schedule's breakpoints" if record.schedule else "")
        + (
            f"; a gain margin below {20 * math.log10(limit / (limit - 1)):.3g} dB (Ms / (Ms - 1), what "
            f"Ms <= {limit:g} implies) is shaded."
            if limit
            else "."
        ),
    )
    return PageSection("Stability margins at the plant input", paragraphs, (bode,) if bode else (), tables=(table,))


def _commissioning_text(spec: Spec, cells) -> str:
    """The margins a commissioning engineer checks, worst over the report's grid, with their limits."""
    limits = spec.specs

    def bound(value: float | None, relation: str, unit: str = "") -> str:
        return f" (limit {relation} {value:g}{unit})" if value is not None else " (no limit)"

    def worst(key: str, smallest: bool = False):
        found = [cell.figures for cell in cells if getattr(cell.figures, key) is not None]
        if not found:
            return None
        figures = (min if smallest else max)(found, key=lambda f: getattr(f, key))
        return getattr(figures, key), figures.speed_kmh

    outer, delay = worst("outer_max_sensitivity"), worst("delay_margin_s", smallest=True)
    inner = worst("inner_max_sensitivity")
    parts = []
    if outer is not None:
        name = "the outer loop's own Ms (broken at the lateral reading, the inner loop closed)"
        if inner is None:
            name = "the one loop's Ms at the lateral reading (series and F-PI close one loop: Ms again)"
        parts.append(f"{name} {format_figure(outer[0])} at {speed_label(outer[1])} km/h")
        parts[-1] += bound(limits.max_outer_sensitivity, "<=")
    if inner is not None:
        parts.append(
            f"the inner loop's alone (the outer loop open) {format_figure(inner[0])} at {speed_label(inner[1])} km/h"
            + bound(limits.max_inner_sensitivity, "<=")
        )
    if delay is not None:
        limit = limits.min_delay_margin_s
        parts.append(
            f"the delay margin {format_figure(1e3 * delay[0])} ms at {speed_label(delay[1])} km/h"
            + bound(None if limit is None else 1e3 * limit, ">=", " ms")
        )
    return "Worst over the report's grid, from the figures code: " + "; ".join(parts) + "."


def _grid_sections(context: _Context, cells, only: str | None) -> list[PageSection]:
    from tuner.report.plots.heatmaps import heatmap_figure
    from tuner.report.plots.schedule import schedule_figure

    spec, inputs = context.spec, context.inputs
    heat = _figure(context, "heatmap", lambda: heatmap_figure(spec, cells), _heat_caption(cells), only)
    schedule_record = inputs.record.metadata.get("schedule_record")
    added = schedule_record.get("added_breakpoints_kmh", []) if isinstance(schedule_record, dict) else []
    plan = _figure(
        context,
        "schedule",
        lambda: schedule_figure(spec, inputs.record, cells, list(inputs.verified), [float(s) for s in added or []]),
        "Gains against speed as the controller interpolates them, breakpoints dotted, and the smallest "
        "margin along speed.",
        only,
    )
    return [
        PageSection("Margins over speed x radius", (), (heat,) if heat else ()),
        PageSection("Schedule", (), (plan,) if plan else ()),
    ]


def _robustness_section(context: _Context, only: str | None) -> PageSection:
    from tuner.report.plots.robustness import box_figure, monte_carlo_figure

    spec, inputs = context.spec, context.inputs
    figures, notes = [], []
    box = spec.robustness
    if box is None:
        notes.append("The spec has no robustness box: no map over tau x speed scale.")
    else:
        taus = sorted(set(np.linspace(min(box.tau_scale), max(box.tau_scale), BOX_POINTS).tolist()))
        speeds = sorted(set(np.linspace(min(box.speed_scale), max(box.speed_scale), BOX_POINTS).tolist()))
        caption = (
            f"Worst Ms and lateral peak over the grid for a {BOX_POINTS} x {BOX_POINTS} grid of the spec's "
            "robustness box; the controller keeps its nominal model and schedules on the speed it reads."
        )
        figures.append(
            _figure(
                context,
                "robustness_box",
                lambda: box_figure(spec, box_cells(spec, inputs.record, taus, speeds)),
                caption,
                only,
            )
        )
    if inputs.monte_carlo is None:
        notes.append(
            "No Monte Carlo samples in the results directory (check.json from tuner check on a spec with "
            "robustness.samples, robustness.json, or a robustness: block in gains.yaml): no histogram of the "
            "smallest margin."
        )
    else:
        caption = f"Smallest margin of each Monte Carlo sample, from {inputs.monte_carlo_source}."
        figures.append(
            _figure(
                context,
                "robustness_monte_carlo",
                lambda: monte_carlo_figure(list(inputs.monte_carlo), inputs.monte_carlo_source),
                caption,
                only,
            )
        )
    search = box_search_table(inputs.record.metadata.get("robustness"))
    tables = (search,) if search is not None else ()
    return PageSection("Robustness", (), tuple(f for f in figures if f is not None), tables, notes=tuple(notes))


def _time_cases(spec: Spec, cells) -> list[tuple[str, float, float, str]]:
    """``(name, speed_kmh, radius_m, what)`` of each time history: the worst case, then
    each other curve at the highest grid speed."""
    worst = max(cells, key=lambda cell: cell.figures.lateral_peak_mm).figures
    highest = max(spec.operating.speeds_kmh)
    cases = [("time_worst", worst.speed_kmh, worst.radius_m, "worst case")]
    cases += [
        (f"time_{_speed_name(highest)}kmh_R{_speed_name(c.radius_m)}", highest, c.radius_m, "highest speed")
        for c in spec.track.curves
        if not (highest == worst.speed_kmh and c.radius_m == worst.radius_m)
    ]
    return cases


def figure_names(spec: Spec, inputs: ReportInputs, cells) -> list[str]:
    """The file names (without ``.png``) a full report writes, in page order."""
    names = [case[0] for case in _time_cases(spec, cells)]
    names += [SPEED_CHANGE_FIGURE] if spec.track.speed_changes else []
    names += [f"loop_{_speed_name(s)}kmh" for s in spec.operating.speeds_kmh]
    names += ["bode"]
    names += ["heatmap", "schedule"]
    names += ["robustness_box"] if spec.robustness is not None else []
    names += ["robustness_monte_carlo"] if inputs.monte_carlo is not None else []
    return names


def _check_command(context: _Context) -> str:
    return shlex.join(["tuner", "check", str(context.spec_path), str(context.shown_as)])


_PARTS = {
    "time": lambda context, cells, margins, only: [_time_section(context, cells, only)],
    "speed_changes": lambda context, cells, margins, only: [
        section for section in [_speed_change_section(context, only)] if section is not None
    ],
    "loop": lambda context, cells, margins, only: [_loop_section(context, only)],
    "margins": lambda context, cells, margins, only: [_margins_section(context, cells, margins, only)],
    "grid": lambda context, cells, margins, only: _grid_sections(context, cells, only),
    "robustness": lambda context, cells, margins, only: [_robustness_section(context, only)],
}
"""The page's costly parts in page order, each a list of sections: drawn one per task."""

_LONGEST_FIRST = ("loop", "robustness", "grid", "speed_changes", "time", "margins")
""":data:`_PARTS` in the order the executor is handed them: the longest first (serial
seconds on t2000, the margins computed before by :func:`_grid_margins`: 1.8, 1.05, 0.78,
0.76, 0.65, 0.33),
so that the short ones fill the processes' ends instead of one long task running alone."""

_MARGINS_PER_TASK = 6  # t2000's 67 speeds in 12 tasks of ~0.08 s


def _speed_margins(task: tuple[_Context, float]) -> LoopMargins:
    """The margins at one speed (km/h) with the gains the controller runs there (a task)."""
    context, speed = task
    return loop_margins(context.spec, gains_at_speed(context.inputs.record, speed), speed)


def _grid_margins(context: _Context, cells, executor) -> dict[float, LoopMargins]:
    """:func:`tuner.report.margins.loop_margins` at every speed of the report's grid, on
    the executor's processes: a fan-out of its own, so that the 67 computations of
    t2000 do not all wait in one task of the page's parts."""
    every = sorted({cell.figures.speed_kmh for cell in cells})
    found = executor.map(_speed_margins, [(context, speed) for speed in every], _MARGINS_PER_TASK, label="margins")
    return dict(zip(every, found, strict=True))


def _part(task: tuple[str, _Context, list, dict, str | None]) -> list[PageSection]:
    """One of :data:`_PARTS` (module level: a task of the executor)."""
    name, context, cells, margins, only = task
    return _PARTS[name](context, cells, margins, only)


def _build(context: _Context, cells, only: str | None, executor) -> tuple[list[PageSection], bool]:
    spec, inputs = context.spec, context.inputs
    if executor is not None:  # the whole page: the margins, then its parts side by side on the processes
        margins = _grid_margins(context, cells, executor)
        tasks = [(name, context, list(cells), margins, only) for name in _LONGEST_FIRST]
        drawn = dict(zip(_LONGEST_FIRST, executor.map(_part, tasks, chunk_size=1, label="report"), strict=True))
        parts = [drawn[name] for name in _PARTS]
    else:  # one figure: no processes to start, no table
        parts = [_part((name, context, list(cells), {}, only)) for name in _PARTS]
    sections = [section for part in parts for section in part]
    sections.append(check_section(inputs, _check_command(context)))
    passed = all(cell.figures.passed for cell in cells)
    sections.append(provenance_section(spec, context.spec_path, inputs, context.command()))
    sections.append(table_section(cells))
    return sections, passed


def write_report(
    directory: Path, spec: Spec, spec_path: Path, *, shown_as: Path | None = None, figure: str | None = None
) -> Path:
    """Write ``directory/report/`` from ``directory``'s gains file: ``index.html`` and
    the figures as PNG (with ``figure``, that one PNG only). Returns the path written.

    ``shown_as`` is how the page's commands name the directory (``tune`` writes into a
    staging copy of it). The caller has checked that the gains were tuned from the spec.

    Raises
    ------
    GainsError
        The directory's files are missing, invalid or disagree with each other.
    """
    directory = Path(directory)
    inputs = read_report_inputs(directory, spec)
    context = _Context(spec, Path(spec_path), inputs, Path(shown_as or directory))
    speeds = report_speeds(spec, inputs.record, [v.speed_kmh for v in inputs.verified])
    # the whole page on the executor's processes (the grid's speeds, then the costly
    # parts side by side); one figure without starting any
    with open_executor() if figure is None else nullcontext() as executor:
        cells = grid_cells(spec, inputs.record, speeds, executor)
        names = figure_names(spec, inputs, cells)
        if figure is not None and figure not in names:
            raise TunerError(f"--figure: expected one of {', '.join(names)}, got {figure!r}")
        sections, passed = _build(context, cells, figure, executor)
    pictures = [f for section in sections for f in section.figures]
    target = directory / REPORT_FOLDER
    if figure is not None:
        target.mkdir(exist_ok=True)
        (target / f"{figure}.png").write_bytes(pictures[0].png)
        return target / f"{figure}.png"
    verdict = (
        "every gating spec holds at every speed x curve of the report's grid (figures code)"
        if passed
        else "specs NOT met somewhere on the report's grid: see the table and the red cells"
    )
    summary = summary_rows(directory, inputs, cells, shown_as=context.shown_as)
    page = report_html(f"{spec.name}: tuning report", verdict, passed, sections, summary)
    with stage_directory(target) as staging:
        for stale in staging.iterdir():
            if stale.is_file():
                stale.unlink()
            else:
                shutil.rmtree(stale)
        for picture in pictures:
            (staging / f"{picture.name}.png").write_bytes(picture.png)
        (staging / "index.html").write_text(page, encoding="utf-8")
    return target / "index.html"

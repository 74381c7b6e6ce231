"""Human-readable tables of an evaluation (rich); its JSON document, ``figures.json``, is
:mod:`tuner.results.figures_file`'s."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from rich.console import Console
from rich.table import Table

from tuner.core.console import format_figure, print_table, wide_console
from tuner.spec.figures import FIGURES, LATERAL_TARGET, SHORT_NAMES
from tuner.spec.verdicts import Evaluation, PointFigures

__all__ = [
    "FIGURE_SPECS",
    "ZERO_TO_ROUNDING",
    "shown_figure",
    "evaluation_table",
    "print_evaluation",
    "margins_line",
    "schedule_notes",
    "schedule_table",
]

_COLUMNS = (
    ("speed_kmh", "V km/h", None, True),
    ("radius_m", "R m", None, True),
    *((figure.key, figure.label, figure.gated, figure.narrow) for figure in FIGURES if figure.column),
)  # (figure, header, spec, shown without --wide), from the one table (tuner.spec.figures)

FIGURE_SPECS = {key: check for key, _, check, _ in _COLUMNS if check is not None}
"""The spec each figure is checked against, by figure key (``lateral_peak_mm``: ``lateral_peak``)."""


ZERO_TO_ROUNDING = {"steady_state_error_mm": 1e-6}
"""Below these magnitudes a figure is printed as 0: the loop's integrators make its
steady-state error exactly zero, and what is left (1e-9 to 1e-7 mm) is the rounding of
the linear solves; 1e-6 mm (a nanometre) is a thousand times below any sensor."""


def shown_figure(key: str, value: float | None) -> str:
    """A figure as every table prints it (:func:`~tuner.core.console.format_figure`), 0
    where it is zero to rounding (:data:`ZERO_TO_ROUNDING`)."""
    if value is not None and key in ZERO_TO_ROUNDING and abs(value) < ZERO_TO_ROUNDING[key]:
        value = 0.0
    return format_figure(value)


def _cell(point: PointFigures, key: str, check: str | None, colour: bool) -> str:
    text = shown_figure(key, getattr(point, key))
    if check is not None and point.checks.get(check) is False:
        return f"[bold red]{text}✗[/]"
    if key == "lateral_peak_mm" and point.checks.get(LATERAL_TARGET) is False:
        return f"[yellow]{text}[/]" if colour else f"{text}*"
    return text


def _verdict_cell(point: PointFigures, shown: set[str]) -> str:
    """``yes``, or ``no`` and the failing specs that no column of the table shows."""
    if point.passed:
        return "[green]yes[/]"
    hidden = [
        SHORT_NAMES.get(name, name)
        for name, ok in point.checks.items()
        if not ok and name != LATERAL_TARGET and name not in shown
    ]
    return f"[bold red]no: {', '.join(hidden)}[/]" if hidden else "[bold red]no[/]"


def evaluation_table(evaluation: Evaluation, title: str, *, wide: bool = False, colour: bool = True) -> Table:
    """One row per grid point; failing specs red with a cross (those without a column
    named in the pass column), the worst case marked. Without ``wide`` only the columns
    that fit 80."""
    table = Table(title=title, title_justify="left")
    columns = [column for column in _COLUMNS if wide or column[3]]
    shown = {check for _, _, check, _ in columns if check is not None}
    for _, header, _, _ in columns:
        table.add_column(header, justify="right")
    table.add_column("pass", justify="left")
    worst = evaluation.worst_point
    for point in evaluation.points:
        cells = [_cell(point, key, check, colour) for key, _, check, _ in columns]
        if point is worst:
            cells[0] = f"[bold]▶ {cells[0]}[/]"
        table.add_row(*cells, _verdict_cell(point, shown))
    return table


def print_evaluation(evaluation: Evaluation, title: str, console: Console | None = None, *, wide: bool = False) -> None:
    """Print the table and a one-line verdict naming the worst case and the failures."""
    console = console or wide_console()
    colour = console.color_system is not None
    print_table(console, evaluation_table(evaluation, title, wide=wide, colour=colour), wide)
    worst = evaluation.worst_point
    legend = [
        f"worst case (▶): {format_figure(worst.lateral_peak_mm)} mm at {format_figure(worst.speed_kmh)} km/h "
        f"on R = {format_figure(worst.radius_m)} m"
    ]
    if any(not point.checks.get(LATERAL_TARGET, True) for point in evaluation.points):
        legend.append("yellow: above the lateral target" if colour else "*: above the lateral target")
    if not wide:
        legend.append("--wide for every figure")
    console.print("; ".join(legend))
    console.print(margins_line(evaluation))
    failures = sorted(
        {name for point in evaluation.points for name, ok in point.checks.items() if not ok} - {LATERAL_TARGET}
    )
    if evaluation.passed:
        console.print("[green]all specs hold at every grid point[/]")
    else:
        console.print(f"[bold red]specs not met:[/] {', '.join(failures)}")


def margins_line(evaluation: Evaluation) -> str:
    """The commissioning margins' worst values over the grid, one line: the outer loop's own
    Ms (the one loop's at the lateral reading where there is no inner loop), the inner
    loop's and the delay margin at the plant input (ms)."""
    worst = evaluation.worst()
    inner = worst.get("inner_max_sensitivity")
    outer = format_figure(worst.get("outer_max_sensitivity"))
    parts = [f"outer-loop Ms {outer}", f"inner-loop Ms {format_figure(inner)}"] if inner is not None else []
    parts = parts or [f"Ms at the lateral reading {outer} (one loop)"]
    delay = worst.get("delay_margin_s")
    parts.append(f"delay margin {format_figure(None if delay is None else 1e3 * delay)} ms")
    return "worst margins: " + ", ".join(parts)


def schedule_notes(
    rows: Sequence[Mapping[str, float]], grid_kmh: Sequence[float], added_kmh: Sequence[float] = ()
) -> list[str]:
    """Per breakpoint row (``{speed_kmh, <gain keys>}``), what its speed is: a speed of
    the grid (``grid_kmh``) and/or added by the dense verification (``added_kmh``)."""
    notes = []
    for row in rows:
        speed = row["speed_kmh"]
        parts = ["grid speed"] if any(math.isclose(speed, grid) for grid in grid_kmh) else []
        if any(math.isclose(speed, added) for added in added_kmh):
            parts.append("added")
        notes.append(", ".join(parts))
    return notes


def schedule_table(rows: Sequence[Mapping[str, float]], notes: Sequence[str]) -> Table:
    """The breakpoints' gains (5 digits) and a note on each (:func:`schedule_notes`)."""
    table = Table(title="gain schedule (linear between breakpoints, clamped at the ends)", title_justify="left")
    keys = [key for key in rows[0] if key != "speed_kmh"]
    table.add_column("V km/h", justify="right")
    for key in keys:
        table.add_column(key, justify="right")
    table.add_column("note")
    for row, note in zip(rows, notes, strict=True):
        table.add_row(format_figure(row["speed_kmh"]), *(f"{row[key]:.5g}" for key in keys), note)
    return table

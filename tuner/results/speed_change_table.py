"""The table of a spec's speed changes (``track.speed_changes``), for ``tuner analyze`` and ``tuner check``.

One row per speed change: its curve and profile, the peaks of its run (lateral, stroke,
stroke rate), the lateral peaks of the constant-speed runs at its entry and exit speeds,
and whether the run meets the spec's limits. The figures are the design model's
(:mod:`tuner.model.speed_change`) or the gate's (:mod:`tuner.gate.speed_change`);
this module only prints them. :func:`worst_speed_change_line` is the one line
``tuner tune`` prints of them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from rich.console import Console
from rich.table import Table

from tuner.core.console import format_figure, print_table, wide_console
from tuner.spec.speed_changes import SpeedChangeFigures

__all__ = ["speed_change_table", "print_speed_changes", "worst_speed_change_line"]

_RUN_COLUMNS = (  # (header, the run's figure, its spec)
    ("lateral mm", "lateral_mm", "lateral_peak"),
    ("stroke mm", "stroke_mm", "stroke"),
    ("rate mm/s", "stroke_rate_mm_s", "stroke_rate"),
)


def _run_cell(figures: SpeedChangeFigures, attribute: str, check: str, colour: bool) -> str:
    text = format_figure(getattr(figures.run, attribute))
    if figures.checks.get(check) is False:
        return f"[bold red]{text}✗[/]"
    if check == "lateral_peak" and figures.checks.get("lateral_target") is False:
        return f"[yellow]{text}[/]" if colour else f"{text}*"
    return text


def _verdict(figures: SpeedChangeFigures) -> str:
    """``yes``, or ``no``: every spec judged has its column, where a cross marks the failure."""
    return "[green]yes[/]" if figures.passed else "[bold red]no[/]"


def speed_change_table(
    figures: Sequence[SpeedChangeFigures], title: str, *, wide: bool = False, colour: bool = True
) -> Table:
    """One row per speed change; a run figure over its limit red with a cross. The
    constant-speed runs' lateral peaks, and with ``wide`` their stroke and rate too."""
    table = Table(title=title, title_justify="left")
    constant = [("entry mm", "entry", "lateral_mm"), ("exit mm", "exit", "lateral_mm")]
    if wide:
        for side in ("entry", "exit"):
            constant += [(f"{side} stroke mm", side, "stroke_mm"), (f"{side} rate mm/s", side, "stroke_rate_mm_s")]
    for header in ("R m", "V km/h", *(column[0] for column in _RUN_COLUMNS), *(column[0] for column in constant)):
        table.add_column(header, justify="right")
    table.add_column("pass", justify="left")
    for row in figures:
        table.add_row(
            format_figure(row.radius_m),
            row.change.describe().removesuffix(" km/h"),
            *(_run_cell(row, attribute, check, colour) for _, attribute, check in _RUN_COLUMNS),
            *(format_figure(getattr(getattr(row, side), attribute)) for _, side, attribute in constant),
            _verdict(row),
        )
    return table


def print_speed_changes(
    figures: Sequence[SpeedChangeFigures], title: str, console: Console | None = None, *, wide: bool = False
) -> None:
    """Print the table (every column with ``wide``), what its entry and exit columns are, and a one-line verdict."""
    if not figures:
        return
    console = console or wide_console()
    table = speed_change_table(figures, title, wide=wide, colour=console.color_system is not None)
    print_table(console, table, wide)
    legend = "entry, exit: peaks at a constant entry, exit speed"
    console.print(legend if wide else f"{legend}; --wide: stroke, rate")
    passed = all(row.passed for row in figures)
    console.print(_verdict_line(figures), style="green" if passed else "bold red", markup=False, highlight=False)


def _verdict_line(figures: Sequence[SpeedChangeFigures]) -> str:
    failed = [row for row in figures if not row.passed]
    if not failed:
        return f"every speed change ({len(figures)}) meets the spec's limits"
    names = sorted({name for row in failed for name, ok in row.checks.items() if not ok} - {"lateral_target"})
    return f"speed changes not met: {len(failed)} of {len(figures)} ({', '.join(names)})"


def worst_speed_change_line(figures: Sequence[SpeedChangeFigures]) -> str:
    """One line: the speed change of the highest lateral peak (mm), set against the
    higher of the constant-speed runs at its entry and exit speeds on the same curve
    (the schedule's gains at each), and whether every speed change meets the limits.
    Empty without speed changes."""
    if not figures:
        return ""
    worst = max(figures, key=lambda row: row.run.lateral_mm)
    sides = ((worst.change.entry_speed_kmh, worst.entry), (worst.change.exit_speed_kmh, worst.exit))
    speed_kmh, constant = max(sides, key=lambda side: side[1].lateral_mm)
    peak, reference = worst.run.lateral_mm, constant.lateral_mm
    above = ""
    if math.isfinite(peak) and math.isfinite(reference) and reference > 0:
        above = f" ({100 * (peak / reference - 1):+.2g}%)"
    return (
        f"speed changes (design model, not held by the tune): worst "
        f"lateral peak {format_figure(peak)} mm, {worst.change.describe()} on R = {format_figure(worst.radius_m)} m, "
        f"against {format_figure(reference)} mm at a constant {speed_kmh:g} km/h there{above}; {_verdict_line(figures)}"
    )

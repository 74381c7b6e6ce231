"""The table of a spec's speed changes (``track.speed_changes``), for ``tuner analyze`` and ``tuner check``.

One row per speed change: its curve and profile, the peaks of its run (lateral, stroke,
stroke rate), the lateral peaks of the constant-speed runs at its entry and exit speeds,
and whether the run meets the spec's limits. The figures are the design model's
(:mod:`tuner.model.speed_change`) or the gate's (:mod:`tuner.check.speed_change`);
this module only prints them.
"""

from __future__ import annotations

from collections.abc import Sequence

from rich.console import Console
from rich.table import Table

from tuner.core.console import format_figure, print_table, wide_console
from tuner.spec.speed_changes import SpeedChangeFigures

__all__ = ["speed_change_table", "print_speed_changes"]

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
    failed = [row for row in figures if not row.passed]
    if failed:
        names = sorted({name for row in failed for name, ok in row.checks.items() if not ok} - {"lateral_target"})
        console.print(f"[bold red]speed changes not met:[/] {len(failed)} of {len(figures)} ({', '.join(names)})")
    else:
        console.print(f"[green]every speed change ({len(figures)}) meets the spec's limits[/]")

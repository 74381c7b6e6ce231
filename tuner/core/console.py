"""Console helpers of every command's output: the console, wide tables, number
formatting, and JSON that survives infinite figures."""

from __future__ import annotations

import errno
import math

from rich.console import Console
from rich.measure import Measurement
from rich.table import Table

__all__ = ["PipeConsole", "format_figure", "print_table", "wide_console", "json_safe"]


def format_figure(value: float | None) -> str:
    """A figure as the table prints it: 4 significant digits, '-' when absent."""
    if value is None:
        return "-"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if value != 0 and abs(value) < 1e-9:
        return "0"
    return f"{value:.4g}"


def print_table(console: Console, table: Table, wide: bool) -> None:
    """Print a table; ``wide`` at the width it needs, even past the console's."""
    if not wide:
        console.print(table)
        return
    needed = Measurement.get(console, console.options.update_width(1 << 14), table).maximum
    width = console.width
    console.width = max(width, needed)  # rich clamps print(width=...) to the console's
    try:
        console.print(table)
    finally:
        console.width = width


class PipeConsole(Console):
    """rich's console, except where the reader closes stdout: rich's own answer is
    ``SystemExit(1)``, the exit code of a spec not met; this raises ``BrokenPipeError``,
    which the command line turns into exit 141 (:mod:`tuner.cli.interrupt`)."""

    def on_broken_pipe(self) -> None:
        self.quiet = True  # nothing more goes to the closed pipe
        raise BrokenPipeError(errno.EPIPE, "stdout closed by its reader")


def wide_console() -> Console:
    """The console of the tables: the terminal's width, or 80 columns when not a terminal
    (``COLUMNS`` overrides either); ``--wide`` tables take what they need. A closed
    stdout raises ``BrokenPipeError`` (:class:`PipeConsole`)."""
    return PipeConsole()


def json_safe(value: object) -> object:
    """JSON-safe: infinities as the strings 'inf' and '-inf', NaN as null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, dict):
        return {key: json_safe(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(item) for item in value]
    return value

"""Human-readable tables of an evaluation (rich), and its JSON document."""

from __future__ import annotations

import json
import math

from rich.console import Console
from rich.table import Table

from tuner.verdicts import Evaluation, PointFigures

__all__ = ["evaluation_table", "print_evaluation", "evaluation_json", "format_figure", "wide_console", "json_safe"]

_COLUMNS = (
    ("speed_kmh", "V km/h", None),
    ("radius_m", "R m", None),
    ("lateral_peak_mm", "lateral mm", "lateral_peak"),
    ("overshoot_pct", "overshoot %", "overshoot"),
    ("inner_bandwidth_rad_s", "inner rad/s", None),
    ("outer_bandwidth_rad_s", "outer rad/s", None),
    ("bandwidth_ratio", "ratio", "bandwidth_ratio"),
    ("max_sensitivity", "Ms", "max_sensitivity"),
    ("noise_gain", "noise", "noise_gain"),
    ("steady_state_error_mm", "e_ss mm", None),
    ("stroke_peak_mm", "stroke mm", "stroke"),
    ("stroke_rate_peak_mm_s", "rate mm/s", "stroke_rate"),
)


def format_figure(value: float | None) -> str:
    """A figure as the table prints it: 4 significant digits, '-' when absent."""
    if value is None:
        return "-"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if value != 0 and abs(value) < 1e-9:
        return "0"
    return f"{value:.4g}"


def _cell(point: PointFigures, key: str, check: str | None) -> str:
    value = getattr(point, key)
    if key == "steady_state_error_mm" and value is not None and abs(value) < 1e-6:
        value = 0.0  # rounding of the linear solves; the loop's own final value is zero
    text = format_figure(value)
    if check is not None and point.checks.get(check) is False:
        return f"[bold red]{text}✗[/]"
    if key == "lateral_peak_mm" and point.checks.get("lateral_target") is False:
        return f"[yellow]{text}[/]"
    return text


def evaluation_table(evaluation: Evaluation, title: str) -> Table:
    """One row per grid point; failing specs red with a cross, the worst case marked."""
    table = Table(title=title, title_justify="left")
    for _, header, _ in _COLUMNS:
        table.add_column(header, justify="right")
    table.add_column("pass", justify="center")
    worst = evaluation.worst_point
    for point in evaluation.points:
        cells = [_cell(point, key, check) for key, _, check in _COLUMNS]
        verdict = "[green]yes[/]" if point.passed else "[bold red]no[/]"
        if point is worst:
            cells[0] = f"[bold]▶ {cells[0]}[/]"
        table.add_row(*cells, verdict)
    return table


def print_evaluation(evaluation: Evaluation, title: str, console: Console | None = None) -> None:
    """Print the table and a one-line verdict naming the worst case and the failures."""
    console = console or wide_console()
    console.print(evaluation_table(evaluation, title))
    worst = evaluation.worst_point
    console.print(
        f"worst case (▶): {format_figure(worst.lateral_peak_mm)} mm at {format_figure(worst.speed_kmh)} km/h "
        f"on R = {format_figure(worst.radius_m)} m; yellow: above the lateral target"
    )
    failures = sorted(
        {name for point in evaluation.points for name, ok in point.checks.items() if not ok} - {"lateral_target"}
    )
    if evaluation.passed:
        console.print("[green]all specs hold at every grid point[/]")
    else:
        console.print(f"[bold red]specs not met:[/] {', '.join(failures)}")


def wide_console() -> Console:
    """A console that keeps the table on one line a row when output is not a terminal."""
    console = Console()
    return console if console.is_terminal else Console(width=170)


def json_safe(value: object) -> object:
    """JSON-safe: infinities as the strings 'inf' and '-inf', NaN as null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, dict):
        return {key: json_safe(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(item) for item in value]
    return value


def evaluation_json(evaluation: Evaluation, extra: dict[str, object] | None = None) -> str:
    """The JSON document of DESIGN.md section 5 (infinite figures as the string 'inf')."""
    document = evaluation.as_dict()
    if extra:
        document.update(extra)
    return json.dumps(json_safe(document), indent=2)

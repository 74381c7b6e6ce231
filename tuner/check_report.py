"""Rendering of ``tuner check``: a rich table and verdict per model, or one JSON document."""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING

from rich.table import Table

from tuner.report import format_figure, json_safe, wide_console

if TYPE_CHECKING:
    from tuner.check import CheckedPoint, ModelResult

__all__ = ["check_json", "print_check"]

_COLUMNS = (
    ("lateral_peak_mm", "lateral mm", "lateral_peak"),
    ("overshoot_pct", "overshoot %", "overshoot"),
    ("inner_bandwidth_rad_s", "inner", None),
    ("outer_bandwidth_rad_s", "outer", None),
    ("bandwidth_ratio", "ratio", "bandwidth_ratio"),
    ("max_sensitivity", "Ms", "max_sensitivity"),
    ("noise_gain", "noise", "noise_gain"),
    ("stroke_peak_mm", "stroke mm", "stroke"),
    ("stroke_rate_peak_mm_s", "rate mm/s", "stroke_rate"),
)


def _percent(margin: float) -> str:
    return f"{100 * margin:+.3g}%" if math.isfinite(margin) else f"{format_figure(margin)}%"


def _cell(point: CheckedPoint, key: str, check: str | None) -> str:
    text = format_figure(getattr(point.figures, key))
    if check is not None and point.figures.checks.get(check) is False:
        margin = point.margins.get(check)
        colour = "bold red" if point.gating(check) else "yellow"  # yellow: reported, not gating here
        if margin is None or not math.isfinite(margin):
            return f"[{colour}]{text}✗[/]"
        return f"[{colour}]{text}✗ {_percent(margin)}[/]"
    if check in point.saturated or (key == "lateral_peak_mm" and point.figures.checks.get("lateral_target") is False):
        return f"[yellow]{text}[/]"
    return text


def _margin_cell(point: CheckedPoint) -> str:
    if point.figures.checks.get("stable") is False:
        return "[bold red]unstable[/]"
    smallest = point.smallest_margin
    if smallest is None:
        return "-"
    name, margin = smallest
    text = f"{_percent(margin)} {name}" + (" (saturated)" if name in point.saturated else "")
    return f"[bold red]{text}[/]" if margin < 0 else text


def _model_table(result: ModelResult, scheduled: bool) -> Table:
    model = result.model
    table = Table(title=f"{model.label}: {model.description}", title_justify="left")
    table.add_column("V km/h", justify="right")
    table.add_column("R m", justify="right")
    if scheduled:
        table.add_column(" ".join(result.points[0].gains) if result.points else "gains", justify="right", no_wrap=True)
    for _, header, _ in _COLUMNS:
        table.add_column(header, justify="right")
    table.add_column("min margin", justify="left", no_wrap=True)
    for point in result.points:
        figures = point.figures
        cells = [format_figure(figures.speed_kmh), format_figure(figures.radius_m)]
        if scheduled:
            cells.append(" ".join(f"{value:.3g}" for value in point.gains.values()))
        cells += [_cell(point, key, check) for key, _, check in _COLUMNS]
        cells.append(_margin_cell(point))
        table.add_row(*cells)
    return table


def _where(point: CheckedPoint) -> str:
    return f"{format_figure(point.figures.speed_kmh)} km/h on R = {format_figure(point.figures.radius_m)} m"


def _model_verdict(result: ModelResult) -> str:
    label = result.model.label
    margins = [(margin, name, point) for point in result.points for name, margin in point.margins.items()]
    if result.passed:
        gating = [item for item in margins if item[2].gating(item[1])]
        reported = sorted({name for point in result.points for name in point.reported})
        note = f"; short of the non-gating {', '.join(reported)} (yellow)" if reported else ""
        if not gating:
            return f"[green]{label}: every gating spec holds at {len(result.points)} points[/]{note}"
        margin, name, point = min(gating, key=lambda item: item[0])
        return (
            f"[green]{label}: every gating spec holds at {len(result.points)} points[/]; "
            f"smallest margin {_percent(margin)} ({name} at {_where(point)}"
            + (", saturated)" if name in point.saturated else ")")
            + note
        )
    failing = [point for point in result.points if not point.passed]
    unstable = [point for point in failing if "stable" in point.failing]
    worst = []
    if unstable:
        point = max(unstable, key=lambda p: p.figures.spectral_radius)
        radius = format_figure(point.figures.spectral_radius)
        worst.append(f"stable (spectral radius up to {radius} at {_where(point)})")
    stable = [point for point in failing if "stable" not in point.failing]
    for name in sorted({name for point in stable for name in point.failing}):
        hits = [point for point in stable if name in point.failing]
        point = min(hits, key=lambda p: p.margins.get(name, -math.inf))
        amount = f" {_percent(point.margins[name])}" if name in point.margins else ""
        worst.append(f"{name} (worst{amount} at {_where(point)})")
    return f"[bold red]{label}: specs not met at {len(failing)} of {len(result.points)} points:[/] " + "; ".join(worst)


def print_check(results: list[ModelResult], header: str, scheduled: bool) -> None:
    """A table and a verdict line per model, then the overall verdict."""
    console = wide_console()
    console.print(header)
    for result in results:
        console.print(_model_table(result, scheduled))
        console.print(_model_verdict(result))
    failing = [result.model.label for result in results if not result.passed]
    if failing:
        console.print(
            f"[bold red]check failed:[/] {len(failing)} of {len(results)} models fall short: {', '.join(failing)}"
        )
    else:
        console.print(f"[green]check passed: every spec holds in all {len(results)} models[/]")
    console.print(
        "inner, outer: bandwidths (rad/s); ✗: spec not met, with its margin; yellow: lateral peak above "
        "the target (not gating), or stroke / rate at the actuator limit (saturated)"
    )


def _point_document(point: CheckedPoint) -> dict[str, object]:
    data = point.figures.as_dict()
    data.pop("steady_state_error_mm")
    checks = data.pop("pass")
    data.update(gains=point.gains, saturated=sorted(point.saturated), margins=point.margins, passed=point.passed)
    data["pass"] = checks
    return data


def check_json(results: list[ModelResult], digest: str, extra: dict[str, object] | None = None) -> str:
    """The JSON document of ``tuner check --json``."""
    document = {
        "models": [
            {
                "name": result.model.name,
                "label": result.model.label,
                "tau_scale": result.model.tau_scale,
                "speed_scale": result.model.speed_scale,
                "description": result.model.description,
                "points": [_point_document(point) for point in result.points],
                "pass": result.passed,
            }
            for result in results
        ],
        "pass": all(result.passed for result in results),
        "spec_sha256": digest,
        **(extra or {}),
    }
    return json.dumps(json_safe(document), indent=2)

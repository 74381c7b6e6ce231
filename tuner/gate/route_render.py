"""Rendering of ``tuner route``: the ten tightest curves as a rich table, or one JSON document."""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING

from rich.table import Table

from tuner.core.console import format_figure, json_safe, wide_console

if TYPE_CHECKING:
    from pathlib import Path

    from tuner.gate.route import CurveVerdict, RouteResult
    from tuner.results.gains import GainsRecord
    from tuner.spec.schema import Spec

__all__ = ["TIGHTEST", "route_table", "print_route", "route_json"]

TIGHTEST = 10  # curves in the table


def _percent(margin: float) -> str:
    return f"{100 * margin:+.3g}%" if math.isfinite(margin) else f"{format_figure(margin)}%"


def _margin(margin: float, text: str | None = None) -> str:
    text = text or _percent(margin)
    return f"[bold red]{text}[/]" if margin < 0 else text


def route_table(result: RouteResult, count: int = TIGHTEST) -> Table:
    """One row per curve of the ``count`` tightest, tightest first."""
    table = Table(title=f"the {min(count, len(result.verdicts))} tightest curves", title_justify="left")
    for header in ("curve", "line", "R m", "angle deg", "Lc m", "limit km/h", "worst margin", "at km/h", "model"):
        table.add_column(header, justify="left" if header in ("curve", "worst margin", "model") else "right")
    table.add_column("lateral / stroke / rate", justify="right", no_wrap=True)
    table.add_column("pass", justify="center")
    for verdict in result.tightest(count):
        curve = verdict.curve
        own = " / ".join(
            _percent(verdict.margins[name]) if name in verdict.margins else "-"
            for name in ("lateral_peak", "stroke", "stroke_rate")
        )
        worst = f"{_percent(verdict.worst_margin)} {verdict.worst_spec}" + (" (saturated)" if verdict.saturated else "")
        table.add_row(
            curve.name,
            str(curve.line),
            format_figure(curve.radius_m),
            format_figure(curve.angle_deg),
            format_figure(curve.transition_m),
            format_figure(curve.speed_limit_kmh),
            _margin(verdict.worst_margin, worst),
            format_figure(verdict.worst_speed_kmh),
            verdict.worst_model,
            own,
            "[green]yes[/]" if verdict.passed else "[bold red]no[/]",
        )
    return table


def _gains_source(record: GainsRecord, provenance: dict[str, object]) -> str:
    source = f"schedule of {len(record.schedule)} breakpoints" if record.schedule else "one gain set"
    digest = provenance["gains_spec_sha256"] or "none recorded"
    if provenance["tuned_from_this_spec"]:
        return f"{source}, tuned from this spec"
    name = provenance.get("gains_spec_name") or "another spec"
    return f"{source}, tuned from {name} (sha256 {str(digest)[:12]}...), not from this route spec"


def print_route(
    result: RouteResult, spec: Spec, record: GainsRecord, provenance: dict[str, object], written: Path
) -> None:
    """The header, the table of the tightest curves, the verdict, and where ``route.csv`` went."""
    console = wide_console()
    models = ", ".join(model.label for model in result.models)
    console.print(
        f"{spec.name}: route {result.route.path}, {len(result.verdicts)} curves; gains of "
        f"{provenance['gains_file']} ({_gains_source(record, provenance)}); {result.points} runs on "
        f"{len(result.models)} models ({models}) at the grid and breakpoint speeds up to each curve's limit"
    )
    console.print(route_table(result))
    failing: list[CurveVerdict] = [verdict for verdict in result.verdicts if not verdict.passed]
    if failing:
        names = ", ".join(verdict.curve.name for verdict in failing[:TIGHTEST])
        more = f" and {len(failing) - TIGHTEST} more" if len(failing) > TIGHTEST else ""
        specs = sorted({name for verdict in failing for name in verdict.failing})
        console.print(
            f"[bold red]route falls short on {len(failing)} of {len(result.verdicts)} curves:[/] "
            f"{names}{more} ({', '.join(specs)})"
        )
    else:
        tightest = result.tightest(1)[0]
        console.print(
            f"[green]route holds: every gating spec holds on all {len(result.verdicts)} curves[/]; smallest margin "
            f"{_percent(tightest.worst_margin)} ({tightest.worst_spec} on {tightest.curve.name} at "
            f"{format_figure(tightest.worst_speed_kmh)} km/h, {tightest.worst_model})"
        )
    console.print(
        f"every curve's margins: {written}; lateral / stroke / rate: the smallest margins of the specs "
        "that depend on the curve"
    )


def _curve_document(verdict: CurveVerdict) -> dict[str, object]:
    curve = verdict.curve
    return {
        "name": curve.name,
        "line": curve.line,
        "radius_m": curve.radius_m,
        "angle_deg": curve.angle_deg,
        "transition_m": curve.transition_m,
        "speed_limit_kmh": curve.speed_limit_kmh,
        "speeds_kmh": list(verdict.speeds_kmh),
        "points": verdict.points,
        "worst_margin": verdict.worst_margin,
        "worst_spec": verdict.worst_spec,
        "worst_model": verdict.worst_model,
        "worst_speed_kmh": verdict.worst_speed_kmh,
        "worst_saturated": verdict.saturated,
        "margins": verdict.margins,
        "failing": list(verdict.failing),
        "pass": verdict.passed,
    }


def route_json(result: RouteResult, provenance: dict[str, object]) -> str:
    """The JSON document of ``tuner route --json``: every curve, the verdict, the provenance."""
    document = {
        "route_file": str(result.route.path),
        "models": [model.label for model in result.models],
        "curves": [_curve_document(verdict) for verdict in result.verdicts],
        "points": result.points,
        "pass": result.passed,
        **provenance,
    }
    return json.dumps(json_safe(document), indent=2)

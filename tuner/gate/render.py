"""Rendering of ``tuner check``: per model a verdict line and the points at a limit, the
full tables with ``--verbose``, or one JSON document."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from rich.console import Console
from rich.table import Table
from rich.text import Text

from tuner.core.console import format_figure, json_safe, print_table, wide_console
from tuner.core.version import __version__
from tuner.results.check_file import CHECK_RECORD, CheckRecord
from tuner.spec.figures import FIGURES, GATING, LATERAL_TARGET, SHORT_NAMES, STABLE, figure_of_spec
from tuner.spec.verdicts import spec_limit

if TYPE_CHECKING:
    from tuner.gate.certify import Certificate
    from tuner.gate.points import CheckedPoint, ModelResult
    from tuner.spec.schema import Spec
    from tuner.spec.speed_changes import SpeedChangeFigures

__all__ = [
    "NEAR",
    "CHECK_RECORD",
    "certificate_lines",
    "check_json",
    "check_record",
    "print_certificate",
    "print_check",
]

_COLUMNS = tuple(
    (figure.key, figure.label, figure.gated, figure.narrow) for figure in FIGURES if figure.column and figure.checked
)  # (figure, header, spec, shown without --wide), from the one table
NEAR = 0.01
"""Relative margin within which a gating spec counts as at its limit: such points are tabled."""
_MOST_ROWS = 12  # rows of the near-limit table; the rest are counted
_TIGHTEST = 3  # specs named in a model's verdict line


def _percent(margin: float) -> str:
    return f"{100 * margin:+.3g}%" if math.isfinite(margin) else f"{format_figure(margin)}%"


def _cell(point: CheckedPoint, key: str, check: str | None, colour: bool, wide: bool) -> str:
    text = format_figure(getattr(point.figures, key))
    if check is not None and point.figures.checks.get(check) is False:
        margin = point.margins.get(check)
        style = "bold red" if point.gating(check) else "yellow"  # yellow: reported, not gating here
        finite = margin is not None and math.isfinite(margin)
        text = f"{text}✗ {_percent(margin)}" if wide and finite and margin is not None else f"{text}✗"
        text += " (cut)" if check in point.cut and check not in point.saturated else ""
        return f"[{style}]{text}[/]"
    if check in point.saturated:
        return f"[yellow]{text}[/]" if colour else f"{text} (sat.)"
    if key == "lateral_peak_mm" and point.figures.checks.get(LATERAL_TARGET) is False:
        return f"[yellow]{text}[/]" if colour else f"{text} (>target)"
    return text


def _margin_cell(point: CheckedPoint, wide: bool) -> str:
    if point.figures.checks.get(STABLE) is False:
        return "[bold red]unstable[/]"
    smallest = point.smallest_margin
    if smallest is None:
        return "-"
    name, margin = smallest
    text = f"{_percent(margin)} {name if wide else SHORT_NAMES.get(name, name)}"
    if name in point.saturated:
        text += " (saturated)" if wide else " (sat.)"
    elif name in point.cut:
        text += " (cut by the limit)" if wide else " (cut)"
    return f"[bold red]{text}[/]" if margin < 0 else text


def _model_table(result: ModelResult, scheduled: bool, wide: bool, colour: bool) -> Table:
    """Every point of one model (``--verbose``); without ``wide``, the columns that fit 80."""
    model = result.model
    table = Table(title=f"{model.label}: {model.description}", title_justify="left")
    table.add_column("V km/h", justify="right")
    table.add_column("R m", justify="right")
    columns = [column for column in _COLUMNS if wide or column[3]]
    if scheduled and wide:
        table.add_column(" ".join(result.points[0].gains) if result.points else "gains", justify="right")
    for _, header, _, _ in columns:
        table.add_column(header, justify="right")
    table.add_column("min margin", justify="left")
    for point in result.points:
        figures = point.figures
        cells = [format_figure(figures.speed_kmh), format_figure(figures.radius_m)]
        if scheduled and wide:
            cells.append(" ".join(f"{value:.3g}" for value in point.gains.values()))
        cells += [_cell(point, key, check, colour, wide) for key, _, check, _ in columns]
        cells.append(_margin_cell(point, wide))
        table.add_row(*cells)
    return table


def _where(point: CheckedPoint) -> str:
    return f"{format_figure(point.figures.speed_kmh)} km/h on R = {format_figure(point.figures.radius_m)} m"


def _limit_text(spec: Spec, name: str) -> str:
    """Spec ``name``'s limit with its unit (``8 mm``, ``5-10``, ``>= 0.05 s``); ``-`` when not set."""
    if name == STABLE:
        return "radius < 1"
    limit = spec_limit(spec, name)
    if limit is None:
        return "-"
    if isinstance(limit, tuple):
        return "{:g}-{:g}".format(*limit)
    figure = GATING[name]
    text = f"{limit:g} {figure.unit}".rstrip()
    return f">= {text}" if figure.lower else text


def _note(point: CheckedPoint, name: str) -> str:
    """``saturated`` (at a limit that does not gate), ``cut`` (a gated limit cut the command) or empty."""
    return "saturated" if name in point.saturated else "cut" if name in point.cut else ""


def _near_rows(result: ModelResult) -> list[tuple[str, str, tuple[float, ...], str, float, bool]]:
    """``(speeds, spec, radii, value, margin, note)`` of the gating specs that fail or
    lie within :data:`NEAR` of their limit. Points with the same spec on the same curves
    at consecutive speeds make one row (its tightest value and margin); so does a figure
    of the speed alone (Ms, ratio, ...) that is the same on every curve."""
    by_speed: dict[tuple, list[float]] = {}
    for point in result.points:
        names = {name for name, ok in point.figures.checks.items() if not ok} | set(point.margins)
        for name in sorted(names):
            margin = point.margins.get(name, -math.inf)
            if not point.gating(name) or (point.figures.checks.get(name, True) and margin >= NEAR):
                continue
            value = getattr(point.figures, figure_of_spec(name))
            key = (point.figures.speed_kmh, name, value, margin, _note(point, name))
            by_speed.setdefault(key, []).append(point.figures.radius_m)
    speeds = sorted({point.figures.speed_kmh for point in result.points})
    runs: dict[tuple, list[list[tuple[float, float, float]]]] = {}
    for (speed, name, value, margin, note), radii in sorted(by_speed.items(), key=lambda item: item[0][0]):
        chains = runs.setdefault((name, tuple(radii), note), [])
        if chains and speeds.index(chains[-1][-1][0]) == speeds.index(speed) - 1:
            chains[-1].append((speed, value, margin))
        else:
            chains.append([(speed, value, margin)])
    rows = []
    for (name, radii, note), chains in runs.items():
        for chain in chains:
            _, value, margin = min(chain, key=lambda entry: entry[2])
            span = format_figure(chain[0][0])
            if len(chain) > 1:
                span += f"-{format_figure(chain[-1][0])} ({len(chain)})"
            rows.append((span, name, radii, format_figure(value), margin, note))
    return sorted(rows, key=lambda row: row[4])


def _near_table(result: ModelResult, spec: Spec, rows: list) -> Table:
    curves = len(spec.track.curves)
    table = Table(
        title=f"{result.model.label}: points that fail or lie within {100 * NEAR:g}% of a limit "
        "(V: a speed, or a range and its count)",
        title_justify="left",
    )
    for header, justify in (
        ("V km/h", "right"),
        ("R m", "right"),
        ("spec", "left"),
        ("value", "right"),
        ("limit", "right"),
        ("margin", "right"),
    ):
        table.add_column(header, justify=justify)  # type: ignore[arg-type]  # rich's justify literals
    for speeds, name, radii, value, margin, note in rows[:_MOST_ROWS]:
        where = "all" if len(radii) == curves and curves > 1 else " ".join(format_figure(r) for r in radii)
        text = "at limit" if note == "saturated" else _percent(margin) + (" cut" if note == "cut" else "")
        if margin < 0:
            text = f"[bold red]{text}[/]"
        table.add_row(speeds, where, name, value, _limit_text(spec, name), text)
    return table


def _tightest(result: ModelResult) -> str:
    """The tightest point of each of the :data:`_TIGHTEST` tightest gating specs."""
    best: dict[str, tuple[float, CheckedPoint]] = {}
    for point in result.points:
        for name, margin in point.margins.items():
            if point.gating(name) and (name not in best or margin < best[name][0]):
                best[name] = (margin, point)
    ranked = sorted(best.items(), key=lambda item: item[1][0])[:_TIGHTEST]
    parts = []
    for name, (margin, point) in ranked:
        amount = "at the limit (saturated)" if name in point.saturated else _percent(margin)
        amount += " (cut by the controller's limit)" if name in point.cut and name not in point.saturated else ""
        parts.append(f"{name} {amount} at {_where(point)}")
    return "; tightest: " + ", ".join(parts) if parts else ""


def _model_verdict(result: ModelResult) -> str:
    label = result.model.label
    margins = [(margin, name, point) for point in result.points for name, margin in point.margins.items()]
    if result.passed:
        gating = [item for item in margins if item[2].gating(item[1])]
        reported = sorted({name for point in result.points for name in point.reported})
        note = f"; short of the non-gating {', '.join(reported)}" if reported else ""
        if not gating:
            return f"[green]{label}: every gating spec holds at {len(result.points)} points[/]{note}"
        return f"[green]{label}: every gating spec holds at {len(result.points)} points[/]{_tightest(result)}{note}"
    failing = [point for point in result.points if not point.passed]
    unstable = [point for point in failing if STABLE in point.failing]
    worst = []
    if unstable:
        point = max(unstable, key=lambda p: p.figures.spectral_radius)
        radius = format_figure(point.figures.spectral_radius)
        worst.append(f"stable (spectral radius up to {radius} at {_where(point)})")
    stable = [point for point in failing if STABLE not in point.failing]
    for name in sorted({name for point in stable for name in point.failing}):
        hits = [point for point in stable if name in point.failing]
        point = min(hits, key=lambda p: p.margins.get(name, -math.inf))
        amount = f" {_percent(point.margins[name])}" if name in point.margins else ""
        worst.append(f"{name} (worst{amount} at {_where(point)})")
    return f"[bold red]{label}: specs not met at {len(failing)} of {len(result.points)} points:[/] " + "; ".join(worst)


def print_check(
    results: list[ModelResult],
    header: str,
    scheduled: bool,
    spec: Spec,
    *,
    verbose: bool = False,
    wide: bool = False,
    console: Console | None = None,
) -> None:
    """Per model a verdict line naming its tightest points and a table of the points
    that fail or lie within :data:`NEAR` of a limit, then the overall verdict.

    ``verbose``: every point of every model instead (the full tables); ``wide``: every
    column (else the tables fit 80 columns).
    """
    console = console or wide_console()
    colour = console.color_system is not None
    console.print(header)
    for result in results:
        if verbose:
            print_table(console, _model_table(result, scheduled, wide, colour), wide)
            console.print(_model_verdict(result))
            continue
        console.print(_model_verdict(result))
        rows = _near_rows(result)
        if rows:
            print_table(console, _near_table(result, spec, rows), wide)
            if len(rows) > _MOST_ROWS:
                console.print(f"  and {len(rows) - _MOST_ROWS} more rows within {100 * NEAR:g}% (--verbose, --json)")
    failing = [result.model.label for result in results if not result.passed]
    if failing:
        console.print(
            f"[bold red]check failed:[/] {len(failing)} of {len(results)} models fall short: {', '.join(failing)}"
        )
    else:
        console.print(f"[green]check passed: every spec holds in all {len(results)} models[/]")
    if verbose:
        legend = "inner, outer 1st, outer last: -3 dB crossings (rad/s); ✗: spec not met"
        legend += ", with its margin" if wide else ""
        if colour:
            legend += "; yellow: lateral peak above the target (not gating), or stroke / rate at the controller's limit"
        console.print(legend + ("" if wide else "; --wide for every column"))


def _point_document(point: CheckedPoint) -> dict[str, object]:
    data = point.figures.as_dict()
    data.pop("steady_state_error_mm")
    checks = data.pop("pass")
    data.update(gains=point.gains, saturated=sorted(point.saturated), cut=point.cut, margins=point.margins)
    data["passed"] = point.passed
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
                "lever_scale": result.model.lever_scale,
                "sensor_offset_scale": result.model.sensor_offset_scale,
                "beta_scale": result.model.beta_scale,
                "beta_delay_s": result.model.beta_delay_s,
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


def certificate_lines(certificate: Certificate) -> list[str]:
    """The robustness box's certificate as :func:`print_certificate` prints it: one line
    per gated spec, naming every scale of its worst point, then the verdict."""
    lines = [
        f"robustness box: {certificate.samples} seeded samples and {certificate.searched} search evaluations "
        f"({certificate.note}); smallest margin per gated spec:"
    ]
    for point in certificate.worst:
        where = f"{point.speed_kmh:.4g} km/h" + (f" on R = {point.radius_m:g} m" if point.radius_m else "")
        tolerance = "none" if point.spec == STABLE else f"{100 * certificate.tolerance(point.spec):.3g}%"
        lines.append(
            f"  {point.spec}: {100 * point.margin:+.3g}% at {where}, tau x{point.tau_scale:.4g}, "
            f"speed x{point.speed_scale:.4g}, lever x{point.lever_scale:.4g}, "
            f"sensor offset x{point.sensor_offset_scale:.4g}, beta x{point.beta_scale:.4g}, "
            f"beta delay {1e3 * point.beta_delay_s:.4g} ms ({point.found_by}; tolerated: {tolerance})"
        )
    agreement = certificate.agreement
    if agreement.points:
        lines.append(
            f"robustness box: tolerated only the two implementations' agreement, measured at {agreement.points} "
            "points of figures.json (the largest difference of each margin, design against independent)"
        )
    else:
        lines.append(
            "robustness box: no figures.json point to measure the implementations' agreement at: zero tolerance"
        )
    verdict = "every gated spec holds at every point tried" if certificate.held else "a gated spec fails in the box"
    lines.append(f"robustness box: {verdict}")
    return lines


def print_certificate(certificate: Certificate) -> None:
    """The robustness box's certificate (:func:`certificate_lines`) on stdout."""
    for line in certificate_lines(certificate):
        print(line)


def check_record(
    results: list[ModelResult],
    *,
    header: str,
    spec_sha256: str,
    gains_sha256: str,
    passed: bool,
    findings: list[str],
    certificate: Certificate | None,
    speed_changes: Sequence[SpeedChangeFigures] = (),
    gains_passed: bool | None = None,
) -> CheckRecord:
    """The record ``tuner check`` stores as ``DIR/check.json``
    (:func:`tuner.results.check_file.check_record_json`, docs/results.md): what it
    printed in brief, each model's verdict line and the box certificate, and with
    ``speed_changes`` (the gate's runs of ``track.speed_changes``) their figures, tied to
    the gains it judged by the sha256 of the spec and of ``gains.yaml``'s bytes."""
    models = tuple(
        {
            "name": result.model.name,
            "label": result.model.label,
            "description": result.model.description,
            "points": len(result.points),
            "failing_points": sum(not point.passed for point in result.points),
            "pass": result.passed,
            "verdict": Text.from_markup(_model_verdict(result)).plain,
        }
        for result in results
    )
    return CheckRecord(
        spec_sha256=spec_sha256,
        gains_sha256=gains_sha256,
        header=header,
        passed=passed,
        # the gains hold everywhere, and what failed is only exports that tuner export re-makes
        gains_passed=passed if gains_passed is None else gains_passed,
        models=models,
        findings=tuple(findings),
        robustness=None if certificate is None else certificate.as_dict(),
        robustness_summary=() if certificate is None else tuple(certificate_lines(certificate)),
        speed_changes=tuple(row.as_dict() for row in speed_changes),
        tool_version=__version__,
    )

"""Writers of the sensitivity tables (CSV and Markdown) and of ``tuner analyze --elasticity``.

Each writer is pure: it takes the rows of :func:`tuner.design.sensitivity.sensitivity_table`
(or of :func:`tuner.design.differences.figure_differences`) and returns the text. An
elasticity that is not a slope (``PointSensitivity.non_smooth``) is written as an empty
CSV cell and as ``n.s. (k)`` in Markdown, with its reason and both one-sided values in
the CSV's ``non_smooth`` column and in footnote ``k``.
"""

from __future__ import annotations

import csv
import io
import math

from tuner.core.numbers import cell_number
from tuner.design.differences import (
    ABSOLUTE_TOLERANCE,
    RELATIVE_TOLERANCE,
    SCHEDULED_SPEED_KEY,
    SENSITIVITY_FIGURES,
    STEP,
    Difference,
    DifferenceRow,
)
from tuner.design.sensitivity import PointSensitivity
from tuner.model.peaks import PHASES
from tuner.spec.schema import Spec
from tuner.spec.verdicts import FIGURE_KEYS

__all__ = ["differences_json", "differences_text", "sensitivity_csv", "sensitivity_markdown"]

_TITLES = {"lateral_peak_mm": "Lateral peak (mm)", "max_sensitivity": "Ms, peak of |S| at the plant input"}
_VALUE_HEADERS = {"lateral_peak_mm": "lateral peak mm", "max_sensitivity": "Ms"}
_MARKER = "▶"
_HIGHLIGHTED = 3  # largest |elasticities| of each row set in bold
_ZERO = 5e-4  # |e| printed as 0.000, without a sign


def _keys(rows: list[PointSensitivity]) -> tuple[str, ...]:
    if not rows:
        raise ValueError("rows: expected at least one grid point, got none")
    return tuple(rows[0].lateral_peak)


def sensitivity_csv(rows: list[PointSensitivity]) -> str:
    """``sensitivity.csv``: one row per grid point.

    Columns: ``speed_kmh`` (km/h), ``radius_m`` (m), the figures of docs/figures.md
    in their units, ``lateral_peak_phase_mean_mm`` (mm, the figure the lateral
    elasticities are of), ``lateral_peak_time_s`` (s, the sample where ``|y|`` peaks),
    ``max_sensitivity_frequency_rad_s`` (rad/s, where ``|S|`` peaks), the dimensionless
    elasticities ``<figure>:<parameter>``, e.g. ``lateral_peak_mm:kp1`` (empty where
    not a slope), and ``non_smooth``: ``<figure>:<parameter>: <reason>`` entries
    joined by `` | ``.
    """
    keys = _keys(rows)
    stream = io.StringIO()
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(
        [
            "speed_kmh",
            "radius_m",
            *FIGURE_KEYS,
            "lateral_peak_phase_mean_mm",
            "lateral_peak_time_s",
            "max_sensitivity_frequency_rad_s",
            *(f"{figure}:{key}" for figure in SENSITIVITY_FIGURES for key in keys),
            "non_smooth",
        ]
    )
    for row in rows:
        figures = row.figures
        elasticities = [
            cell_number(row.elasticities(figure)[key]) if row.smooth(figure, key) else ""
            for figure in SENSITIVITY_FIGURES
            for key in keys
        ]
        notes = [f"{figure}:{key}: {why}" for figure, found in row.non_smooth.items() for key, why in found.items()]
        writer.writerow(
            [
                cell_number(row.speed_kmh),
                cell_number(row.radius_m),
                *(cell_number(getattr(figures, key)) for key in FIGURE_KEYS),
                cell_number(row.lateral_peak_phase_mean_mm),
                cell_number(row.peak_time_s),
                cell_number(row.peak_frequency_rad_s),
                *elasticities,
                " | ".join(notes),
            ]
        )
    return stream.getvalue()


def _figure_text(value: float) -> str:
    if math.isnan(value):
        return "-"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return f"{value:.4g}"


def _elasticity_text(value: float) -> str:
    if math.isnan(value):
        return "-"
    return "0.000" if abs(value) < _ZERO else f"{value:+.3f}"


def _bold(text: str) -> str:
    return f"**{text}**"


def _figure_table(rows: list[PointSensitivity], figure: str, keys: tuple[str, ...]) -> list[str]:
    values = [getattr(row.figures, figure) for row in rows]
    finite = [v for v in values if not math.isnan(v)]
    worst = max(finite) if finite else math.nan
    mean = figure == "lateral_peak_mm"  # the figure differentiated, beside the one-phase peak
    lines = [
        f"| V km/h | R m | {_VALUE_HEADERS[figure]} |{' phase mean mm |' if mean else ''} {' | '.join(keys)} |",
        "|" + "---:|" * (3 + mean + len(keys)),
    ]
    footnotes: list[str] = []
    for row, value in zip(rows, values, strict=True):
        elasticities = row.elasticities(figure)
        slopes = [key for key in keys if row.smooth(figure, key) and abs(elasticities[key]) >= _ZERO]
        largest = set(sorted(slopes, key=lambda key: abs(elasticities[key]), reverse=True)[:_HIGHLIGHTED])
        cells = [_figure_text(row.speed_kmh), _figure_text(row.radius_m), _figure_text(value)]
        if mean:
            cells.append(_figure_text(row.lateral_peak_phase_mean_mm))
        if value == worst:
            cells = [_bold(f"{_MARKER} {cells[0]}"), *(_bold(cell) for cell in cells[1:])]
        for key in keys:
            if not row.smooth(figure, key):
                footnotes.append(
                    f"{len(footnotes) + 1}. {_figure_text(row.speed_kmh)} km/h, R = {_figure_text(row.radius_m)} m, "
                    f"{key}: {row.non_smooth[figure][key]}."
                )
                cells.append(f"n.s. ({len(footnotes)})")
                continue
            text = _elasticity_text(elasticities[key])
            cells.append(_bold(text) if key in largest else text)
        lines.append(f"| {' | '.join(cells)} |")
    if footnotes:
        lines += ["", "Not a slope (n.s.):", "", *footnotes]
    return lines


def _gains_line(rows: list[PointSensitivity], spec: Spec, scheduled: bool) -> str:
    controller = spec.controller
    configuration = f"{controller.structure.value}, {controller.topology.value}"
    if scheduled:
        return (
            f"Gains ({configuration}): the schedule's, interpolated at each row's speed (linear between "
            "breakpoints, clamped outside them) as the controller does."
        )
    gains = ", ".join(f"{key} = {value:.6g}" for key, value in rows[0].gains.items())
    return f"Gains ({configuration}): {gains}, at every speed."


def _phase_spread(rows: list[PointSensitivity]) -> float:
    """Largest relative difference between the lateral peak and its phase mean."""
    spreads = [
        abs(row.lateral_peak_phase_mean_mm / row.figures.lateral_peak_mm - 1)
        for row in rows
        if math.isfinite(row.lateral_peak_phase_mean_mm) and row.figures.lateral_peak_mm > 0
    ]
    return max(spreads, default=0.0)


def sensitivity_markdown(rows: list[PointSensitivity], spec: Spec) -> str:
    """``sensitivity.md``: one Markdown table per figure (lateral peak, Ms).

    Rows are the grid points with the figure's value, columns its elasticities; the
    header says how each column is computed and how to reproduce it. The worst case
    (largest value; for Ms every curve at the worst speed, as Ms depends on the speed
    only) is bold with a ``▶``; the three largest ``|elasticities|`` of each row are
    bold; entries that are not a slope read ``n.s. (k)`` with footnote ``k`` under the table.
    """
    keys = _keys(rows)
    scheduled = SCHEDULED_SPEED_KEY in keys
    step = f"{100 * STEP:g}%"
    speed_columns = (
        "`speed_kmh` is the tram's speed at fixed gains: the plant's speed and the time the track takes to "
        "traverse move together."
    )
    if scheduled:
        speed_columns += (
            f" `{SCHEDULED_SPEED_KEY}` moves the speed with the gains following the schedule: "
            "d ln f(V, gains(V)) / d ln V."
        )
    lines = [
        f"# Sensitivities: {spec.name}",
        "",
        "Elasticity `e = (p / f) df/dp` of a figure `f` with respect to a parameter `p`: a 1% change of `p` "
        "changes `f` by about `e` %.",
        "",
        _gains_line(rows, spec, scheduled),
        "",
        f"The lateral peak's elasticities are those of its mean over {PHASES} sampling phases (the curve's entry "
        f"delayed by j/{PHASES} of a period, j = 0..{PHASES - 1}; column `phase mean mm`), within "
        f"{100 * _phase_spread(rows):.2g}% of the one-phase peak `tuner analyze` prints. The one-phase peak is "
        "not smooth in the wheelbase and the speed: it follows a sawtooth as they move the curve against the "
        "sampling instants. Ms is the figure `tuner analyze` prints. Gains, tau_s, sensor_offset_m, lever_m "
        f"(and the speed, for Ms): exact CasADi derivatives through the discrete loop. wheelbase_m and speed_kmh "
        f"of the lateral peak{' and ' + SCHEDULED_SPEED_KEY if scheduled else ''}: central differences over "
        f"+-{step}.",
        "",
        speed_columns,
        "",
        "Plant-parameter elasticities change the physical plant only: the controller, its feed-forward model "
        "(`tau_ff`, `L_ff`) included, stays at the spec's values.",
        "",
        f"Every printed entry holds over +-{step}: it and both one-sided differences lie within "
        f"{100 * RELATIVE_TOLERANCE:g}% or {ABSOLUTE_TOLERANCE:g} (the larger) of the central difference. Any "
        "other entry is marked n.s., not a slope, and its footnote gives the reason (the maximum moving to another "
        "peak, a breakpoint of the schedule, the slope changing within the range) and the slope on each side. "
        "The design model is linear: no saturation enters.",
        "",
        f"Reproduce a column: `tuner analyze SPEC --gains DIR/gains.yaml --elasticity KEY` prints at every grid "
        f"point both figures at p x (1 - {STEP:g}), p and p x (1 + {STEP:g}), the central difference and the "
        "one-sided ones.",
        "",
        f"{_MARKER} marks the worst case (for Ms, which depends on the speed only, every curve at the worst "
        f"speed); the {_HIGHLIGHTED} largest |e| of each row are bold.",
    ]
    for figure in SENSITIVITY_FIGURES:
        lines += ["", f"## {_TITLES[figure]}", "", *_figure_table(rows, figure, keys)]
    return "\n".join(lines) + "\n"


_DIFFERENCE_NAMES = {"lateral_peak_mm": "lateral_peak_phase_mean_mm", "max_sensitivity": "max_sensitivity"}
_DIFFERENCE_TITLES = {
    "lateral_peak_mm": f"lateral peak, mean over {PHASES} sampling phases (mm)",
    "max_sensitivity": "Ms, peak of |S| at the plant input",
}


def _value_text(value: float) -> str:
    return f"{value:.6g}" if math.isfinite(value) else _figure_text(value)


def _difference_numbers(difference) -> dict[str, float]:
    return {
        "minus": difference.minus,
        "nominal": difference.nominal,
        "plus": difference.plus,
        "central": difference.central,
        "up": difference.up,
        "down": difference.down,
    }


def differences_json(rows: list[DifferenceRow]) -> dict:
    """``tuner analyze --elasticity KEY --json``: ``{"key", "step", "phases", "points": [...]}``,
    each point ``{"speed_kmh", "radius_m", "lateral_peak_phase_mean_mm": {...},
    "max_sensitivity": {...}, "lateral_peak_mm": {...}}``: the figure at ``p (1 - step)``,
    ``p``, ``p (1 + step)`` (``minus``, ``nominal``, ``plus``; mm or dimensionless) and the
    elasticities ``central``, ``up`` (for an increase) and ``down`` (for a decrease);
    ``lateral_peak_mm`` is the one-phase peak ``tuner analyze`` prints, given for comparison.
    Not JSON-safe yet: infinities stay floats (:func:`tuner.core.console.json_safe`)."""
    points = []
    for row in rows:
        entry: dict[str, object] = {"speed_kmh": row.speed_kmh, "radius_m": row.radius_m}
        for figure, difference in row.differences.items():
            entry[_DIFFERENCE_NAMES[figure]] = _difference_numbers(difference)
        printed = Difference(*row.printed_lateral_mm, step=row.differences["lateral_peak_mm"].step)
        entry["lateral_peak_mm"] = _difference_numbers(printed)
        points.append(entry)
    key = rows[0].key if rows else ""
    step = rows[0].differences["lateral_peak_mm"].step if rows else STEP
    return {"key": key, "step": step, "phases": PHASES, "points": points}


def differences_text(rows: list[DifferenceRow], title: str) -> str:
    """``tuner analyze --elasticity KEY``: per figure a table of every grid point, the
    figure at ``p (1 - step)``, ``p``, ``p (1 + step)`` and the elasticities (central,
    for an increase, for a decrease). A row's central elasticity is the table's entry
    (``sensitivity.csv``) wherever the table prints that entry as a slope."""
    step = rows[0].differences["lateral_peak_mm"].step if rows else STEP
    pct = f"{100 * step:g}%"
    header = (
        f"{'V km/h':>7} {'R m':>6} {'-' + pct:>10} {'nominal':>10} {'+' + pct:>10} {'e':>7} {'e up':>7} {'e down':>7}"
    )
    lines = [title, ""]
    for figure in SENSITIVITY_FIGURES:
        lines += [_DIFFERENCE_TITLES[figure], header]
        for row in rows:
            difference = row.differences[figure]
            values = (difference.minus, difference.nominal, difference.plus)
            slopes = (difference.central, difference.up, difference.down)
            lines.append(
                f"{_figure_text(row.speed_kmh):>7} {_figure_text(row.radius_m):>6} "
                + " ".join(f"{_value_text(value):>10}" for value in values)
                + " "
                + " ".join(f"{_elasticity_text(slope):>7}" for slope in slopes)
            )
        lines.append("")
    lines.append(
        f"e = (f(+{pct}) - f(-{pct})) / (2 x {step:g} x f); e up and e down are the one-sided differences. "
        "The lateral peak here is the figure sensitivity.csv differentiates; --json adds the one-phase peak."
    )
    return "\n".join(lines) + "\n"

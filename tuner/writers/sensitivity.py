"""Writers of the sensitivity tables (issue 4): CSV and Markdown.

Each writer is pure: it takes the rows of :func:`tuner.sensitivity.sensitivity_table`
and returns the file's text.
"""

from __future__ import annotations

import csv
import io
import math

from tuner.figures import FIGURE_KEYS
from tuner.sensitivity import PLANT_PARAMETER_KEYS, SENSITIVITY_FIGURES, PointSensitivity
from tuner.spec import Spec

__all__ = ["sensitivity_csv", "sensitivity_markdown"]

_TITLES = {"lateral_peak_mm": "Lateral peak (mm)", "max_sensitivity": "Ms, peak of |S| at the plant input"}
_VALUE_HEADERS = {"lateral_peak_mm": "lateral peak mm", "max_sensitivity": "Ms"}
_MARKER = "▶"
_HIGHLIGHTED = 3  # largest |elasticities| of each row set in bold


def _keys(rows: list[PointSensitivity]) -> tuple[str, ...]:
    if not rows:
        raise ValueError("rows: expected at least one grid point, got none")
    return tuple(rows[0].lateral_peak)


def _number(value: float | None) -> str:
    """Full precision for CSV (reads back to the same double); empty when absent."""
    return "" if value is None else repr(float(value))


def sensitivity_csv(rows: list[PointSensitivity]) -> str:
    """``sensitivity.csv``: one row per grid point.

    Columns: ``speed_kmh`` (km/h), ``radius_m`` (m), the figures of DESIGN.md section 4
    in their units, ``lateral_peak_time_s`` (s, the sample where ``|y|`` peaks),
    ``max_sensitivity_frequency_rad_s`` (rad/s, where ``|S|`` peaks), then the
    dimensionless elasticities ``<figure>:<parameter>``, e.g. ``lateral_peak_mm:kp1``
    or ``max_sensitivity:tau_s``.
    """
    keys = _keys(rows)
    stream = io.StringIO()
    writer = csv.writer(stream, lineterminator="\n")
    elasticity_columns = [f"{figure}:{key}" for figure in SENSITIVITY_FIGURES for key in keys]
    writer.writerow(
        [
            "speed_kmh",
            "radius_m",
            *FIGURE_KEYS,
            "lateral_peak_time_s",
            "max_sensitivity_frequency_rad_s",
            *elasticity_columns,
        ]
    )
    for row in rows:
        figures = row.figures
        writer.writerow(
            [
                _number(row.speed_kmh),
                _number(row.radius_m),
                *(_number(getattr(figures, key)) for key in FIGURE_KEYS),
                _number(row.peak_time_s),
                _number(row.peak_frequency_rad_s),
                *(_number(row.elasticities(figure)[key]) for figure in SENSITIVITY_FIGURES for key in keys),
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
    return "-" if math.isnan(value) else f"{value:+.3f}"


def _bold(text: str) -> str:
    return f"**{text}**"


def _figure_table(rows: list[PointSensitivity], figure: str, keys: tuple[str, ...]) -> list[str]:
    values = [getattr(row.figures, figure) for row in rows]
    finite = [v for v in values if not math.isnan(v)]
    worst = max(finite) if finite else math.nan
    lines = [
        f"| V km/h | R m | {_VALUE_HEADERS[figure]} | {' | '.join(keys)} |",
        "|" + "---:|" * (3 + len(keys)),
    ]
    for row, value in zip(rows, values, strict=True):
        elasticities = row.elasticities(figure)
        known = [key for key in keys if not math.isnan(elasticities[key])]
        largest = set(sorted(known, key=lambda key: abs(elasticities[key]), reverse=True)[:_HIGHLIGHTED])
        cells = [_figure_text(row.speed_kmh), _figure_text(row.radius_m), _figure_text(value)]
        if value == worst:
            cells = [_bold(f"{_MARKER} {cells[0]}"), *(_bold(cell) for cell in cells[1:])]
        for key in keys:
            text = _elasticity_text(elasticities[key])
            cells.append(_bold(text) if key in largest else text)
        lines.append(f"| {' | '.join(cells)} |")
    return lines


def sensitivity_markdown(rows: list[PointSensitivity], spec: Spec) -> str:
    """``sensitivity.md``: one Markdown table per figure (lateral peak, Ms).

    Rows are the grid points with the figure's value, columns its elasticities. The
    worst case (largest value; for Ms every curve at the worst speed, as Ms depends on
    the speed only) is bold with a ``▶``; the three largest ``|elasticities|`` of each
    row are bold.
    """
    keys = _keys(rows)
    gains = ", ".join(f"{key} = {value:.6g}" for key, value in rows[0].gains.items())
    controller = spec.controller
    plant_keys = ", ".join(key for key in PLANT_PARAMETER_KEYS if key in keys)
    lines = [
        f"# Sensitivities: {spec.name}",
        "",
        "Elasticity `e = (p / f) df/dp` of a figure `f` with respect to a parameter `p`: a 1% change of `p` "
        "changes `f` by about `e` %. Derivatives are CasADi's, through the discrete closed loop; the "
        "wheelbase enters through the sampled `beta` (a central difference of the track geometry).",
        "",
        f"Gains ({controller.structure.value}, {controller.topology.value}): {gains}.",
        "",
        f"Plant-parameter elasticities ({plant_keys}) change the physical plant only: the controller, its "
        "feed-forward model (`tau_ff`, `L_ff`) included, stays at the spec's values.",
        "",
        "The lateral peak is a maximum over the samples of a run: its elasticities hold while the "
        "maximising sample stays the same (a second local maximum may lie within a fraction of a percent), "
        "and the wheelbase's includes the shift of the curve's entry and exit against the sampling instants.",
        "",
        f"{_MARKER} marks the worst case (for Ms, which depends on the speed only, every curve at the worst "
        f"speed); the {_HIGHLIGHTED} largest |e| of each row are bold.",
    ]
    for figure in SENSITIVITY_FIGURES:
        lines += ["", f"## {_TITLES[figure]}", "", *_figure_table(rows, figure, keys)]
    return "\n".join(lines) + "\n"

"""The sensitivity tables ``DIR/sensitivity.csv`` and ``DIR/sensitivity.md``: their rows
(:class:`SensitivityRow`), written (:func:`sensitivity_csv`, :func:`sensitivity_markdown`)
and the CSV read back (:func:`read_sensitivity_csv`).

The design fills the rows (:func:`tuner.design.sensitivity.sensitivity_table`, whose
:class:`~tuner.design.sensitivity.PointSensitivity` is a row with the differences it was
judged by) and says how they were computed (:class:`SensitivityMethod`). An elasticity
that is not a slope (in ``non_smooth``) is written as an empty CSV cell and as
``n.s. (k)`` in Markdown, with its reason and both one-sided values in the CSV's
``non_smooth`` column and in footnote ``k``. Every number of the CSV goes through the
one codec (:mod:`tuner.core.numbers`): it reads back to the double written.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from tuner.core.errors import GainsError
from tuner.core.numbers import cell_number, read_cell
from tuner.spec.figures import current_name
from tuner.spec.schema import Spec
from tuner.spec.verdicts import FIGURE_KEYS, PointFigures

__all__ = [
    "SCHEDULED_SPEED_KEY",
    "SENSITIVITY_FIGURES",
    "SensitivityMethod",
    "SensitivityRow",
    "elasticity_text",
    "figure_text",
    "read_sensitivity_csv",
    "sensitivity_csv",
    "sensitivity_markdown",
]

SCHEDULED_SPEED_KEY = "speed_kmh_scheduled"
"""The speed with the schedule's gains following it (only with a schedule)."""

SENSITIVITY_FIGURES = ("lateral_peak_mm", "max_sensitivity")
"""The figures whose elasticities are tabulated (the lateral peak as its phase mean)."""


@dataclass(frozen=True)
class SensitivityRow:
    """The figures at one grid point and the elasticities of two of them.

    Attributes
    ----------
    figures
        Every figure of docs/figures.md at the point.
    gains
        The gains the point was evaluated with (the schedule's at this speed, if any).
    lateral_peak
        Elasticity (dimensionless) of the lateral peak's phase mean with respect to each
        parameter key; NaN where the loop is unstable. Where the entry is in
        ``non_smooth`` it is not a slope over the method's step.
    max_sensitivity
        The same for Ms (``max_sensitivity``); 0 for the wheelbase.
    peak_time_s
        Time (s from the run's start) of the sample where ``|y|`` peaks (phase 0).
    peak_frequency_rad_s
        Frequency (rad/s) where ``|S|`` peaks.
    lateral_peak_phase_mean_mm
        The lateral peak (mm) averaged over the sampling phases: the figure whose
        elasticities ``lateral_peak`` holds.
    non_smooth
        Per figure, the keys whose elasticity is not a slope, each with its reason.
    """

    figures: PointFigures
    gains: dict[str, float] = field(default_factory=dict)
    lateral_peak: dict[str, float] = field(default_factory=dict)
    max_sensitivity: dict[str, float] = field(default_factory=dict)
    peak_time_s: float = math.nan
    peak_frequency_rad_s: float = math.nan
    lateral_peak_phase_mean_mm: float = math.nan
    non_smooth: dict[str, dict[str, str]] = field(default_factory=dict)

    @property
    def speed_kmh(self) -> float:
        """Speed of the point (km/h)."""
        return self.figures.speed_kmh

    @property
    def radius_m(self) -> float:
        """Curve radius of the point (m)."""
        return self.figures.radius_m

    def elasticities(self, figure: str) -> dict[str, float]:
        """The elasticities of ``figure``, one of :data:`SENSITIVITY_FIGURES`."""
        if figure == "lateral_peak_mm":
            return self.lateral_peak
        if figure == "max_sensitivity":
            return self.max_sensitivity
        raise ValueError(f"figure: expected one of {', '.join(SENSITIVITY_FIGURES)}, got {figure!r}")

    def smooth(self, figure: str, key: str) -> bool:
        """Whether the elasticity of ``figure`` to ``key`` is a slope (not marked non-smooth)."""
        return key not in self.non_smooth.get(figure, {})


@dataclass(frozen=True)
class SensitivityMethod:
    """How the elasticities were computed, as ``sensitivity.md`` states it: the relative
    ``step`` of the differences, the tolerances within which an entry is a slope
    (relative, and absolute), and the sampling ``phases`` the lateral peak is averaged over."""

    step: float
    relative_tolerance: float
    absolute_tolerance: float
    phases: int


_TITLES = {"lateral_peak_mm": "Lateral peak (mm)", "max_sensitivity": "Ms, peak of |S| at the plant input"}
_VALUE_HEADERS = {"lateral_peak_mm": "lateral peak mm", "max_sensitivity": "Ms"}
_MARKER = "▶"
_HIGHLIGHTED = 3  # largest |elasticities| of each row set in bold
_ZERO = 5e-4  # |e| printed as 0.000, without a sign


def _keys(rows: Sequence[SensitivityRow]) -> tuple[str, ...]:
    if not rows:
        raise ValueError("rows: expected at least one grid point, got none")
    return tuple(rows[0].lateral_peak)


def sensitivity_csv(rows: Sequence[SensitivityRow]) -> str:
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


def figure_text(value: float) -> str:
    """A figure as the tables print it: 4 digits, ``-`` for NaN, ``inf`` spelled out."""
    if math.isnan(value):
        return "-"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return f"{value:.4g}"


def elasticity_text(value: float) -> str:
    """An elasticity as the tables print it: signed, 3 decimals, 0.000 near zero."""
    if math.isnan(value):
        return "-"
    return "0.000" if abs(value) < _ZERO else f"{value:+.3f}"


def _bold(text: str) -> str:
    return f"**{text}**"


def _figure_table(rows: Sequence[SensitivityRow], figure: str, keys: tuple[str, ...]) -> list[str]:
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
        cells = [figure_text(row.speed_kmh), figure_text(row.radius_m), figure_text(value)]
        if mean:
            cells.append(figure_text(row.lateral_peak_phase_mean_mm))
        if value == worst:
            cells = [_bold(f"{_MARKER} {cells[0]}"), *(_bold(cell) for cell in cells[1:])]
        for key in keys:
            if not row.smooth(figure, key):
                footnotes.append(
                    f"{len(footnotes) + 1}. {figure_text(row.speed_kmh)} km/h, R = {figure_text(row.radius_m)} m, "
                    f"{key}: {row.non_smooth[figure][key]}."
                )
                cells.append(f"n.s. ({len(footnotes)})")
                continue
            text = elasticity_text(elasticities[key])
            cells.append(_bold(text) if key in largest else text)
        lines.append(f"| {' | '.join(cells)} |")
    if footnotes:
        lines += ["", "Not a slope (n.s.):", "", *footnotes]
    return lines


def _gains_line(rows: Sequence[SensitivityRow], spec: Spec, scheduled: bool) -> str:
    controller = spec.controller
    configuration = f"{controller.structure.value}, {controller.topology.value}"
    if scheduled:
        return (
            f"Gains ({configuration}): the schedule's, interpolated at each row's speed (linear between "
            "breakpoints, clamped outside them) as the controller does."
        )
    gains = ", ".join(f"{key} = {value:.6g}" for key, value in rows[0].gains.items())
    return f"Gains ({configuration}): {gains}, at every speed."


def _phase_spread(rows: Sequence[SensitivityRow]) -> float:
    """Largest relative difference between the lateral peak and its phase mean."""
    spreads = [
        abs(row.lateral_peak_phase_mean_mm / row.figures.lateral_peak_mm - 1)
        for row in rows
        if math.isfinite(row.lateral_peak_phase_mean_mm) and row.figures.lateral_peak_mm > 0
    ]
    return max(spreads, default=0.0)


def sensitivity_markdown(rows: Sequence[SensitivityRow], spec: Spec, method: SensitivityMethod) -> str:
    """``sensitivity.md``: one Markdown table per figure (lateral peak, Ms).

    Rows are the grid points with the figure's value, columns its elasticities; the
    header says how each column is computed and how to reproduce it. The worst case
    (largest value; for Ms every curve at the worst speed, as Ms depends on the speed
    only) is bold with a ``▶``; the three largest ``|elasticities|`` of each row are
    bold; entries that are not a slope read ``n.s. (k)`` with footnote ``k`` under the table.
    """
    keys = _keys(rows)
    scheduled = SCHEDULED_SPEED_KEY in keys
    step = f"{100 * method.step:g}%"
    phases = method.phases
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
        f"The lateral peak's elasticities are those of its mean over {phases} sampling phases (the curve's entry "
        f"delayed by j/{phases} of a period, j = 0..{phases - 1}; column `phase mean mm`), within "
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
        f"{100 * method.relative_tolerance:g}% or {method.absolute_tolerance:g} (the larger) of the central "
        "difference. Any other entry is marked n.s., not a slope, and its footnote gives the reason (the "
        "maximum moving to another peak, a breakpoint of the schedule, the slope changing within the range) "
        "and the slope on each side. The design model is linear: no saturation enters.",
        "",
        f"Reproduce a column: `tuner analyze SPEC --gains DIR/gains.yaml --elasticity KEY` prints at every grid "
        f"point both figures at p x (1 - {method.step:g}), p and p x (1 + {method.step:g}), the central difference "
        "and the one-sided ones.",
        "",
        f"{_MARKER} marks the worst case (for Ms, which depends on the speed only, every curve at the worst "
        f"speed); the {_HIGHLIGHTED} largest |e| of each row are bold.",
    ]
    for figure in SENSITIVITY_FIGURES:
        lines += ["", f"## {_TITLES[figure]}", "", *_figure_table(rows, figure, keys)]
    return "\n".join(lines) + "\n"


def read_sensitivity_csv(path: str | Path) -> list[dict[str, float | str | None]]:
    """``path`` read back: per grid point, each column of :func:`sensitivity_csv` by name,
    every number as the double written (None for an empty cell: an elasticity that is
    not a slope, a figure the point has not), ``non_smooth`` as its text. A figure column
    under a former name (:data:`tuner.spec.figures.FORMER_NAMES`) reads under its name now.

    Raises
    ------
    GainsError
        The file is unreadable, has no ``speed_kmh`` and ``radius_m`` columns, or a cell
        is not a number; the message names the file, the line and the column.
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise GainsError(f"{path}: unreadable ({error})") from None
    reader = csv.DictReader(io.StringIO(text))
    names = reader.fieldnames or []
    if "speed_kmh" not in names or "radius_m" not in names:
        raise GainsError(f"{path}: line 1: expected the columns speed_kmh and radius_m of sensitivity.csv")
    rows: list[dict[str, float | str | None]] = []
    for line, cells in enumerate(reader, start=2):
        row: dict[str, float | str | None] = {}
        for name, cell in cells.items():
            if name == "non_smooth":
                row[name] = cell or ""
                continue
            value = read_cell(cell or "")
            if value is None and (cell or "").strip():
                raise GainsError(f"{path}: line {line}, column {name}: expected a number, got {cell!r}")
            row[current_name(str(name))] = value
        rows.append(row)
    return rows

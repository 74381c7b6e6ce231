"""``DIR/route.csv``: one row per curve of a route (:class:`RouteRow`), its worst margin
and where, written (:func:`route_csv`) and read back (:func:`read_route_csv`).

``tuner route`` writes its verdicts (:class:`tuner.gate.route.CurveVerdict`, a row with
the specs that failed besides);
every number goes through the one codec (:mod:`tuner.core.numbers`), so it reads back to
the double written.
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
from tuner.spec.figures import GATED_SPECS
from tuner.spec.route import RouteCurve

__all__ = ["MARGIN_SPECS", "ROUTE_COLUMNS", "RouteRow", "route_csv", "read_route_csv"]

MARGIN_SPECS = GATED_SPECS
"""Specs with a ``margin_<spec>`` column: every gating spec of the one table of figures
(:data:`tuner.spec.figures.GATED_SPECS`), in its order (empty where the spec is not set)."""

ROUTE_COLUMNS = (
    "name",
    "line",
    "radius_m",
    "angle_deg",
    "transition_m",
    "speed_limit_kmh",
    "speeds_kmh",
    "points",
    "pass",
    "worst_margin",
    "worst_spec",
    "worst_model",
    "worst_speed_kmh",
    "worst_saturated",
    *(f"margin_{name}" for name in MARGIN_SPECS),
)
"""The columns of ``route.csv``, in order."""


@dataclass(frozen=True)
class RouteRow:
    """One curve of a route as ``route.csv`` holds it.

    Attributes
    ----------
    curve
        The curve as the route file gives it (name, line, geometry in m and deg, speed
        limit in km/h).
    speeds_kmh
        The speeds it was checked at (km/h).
    points
        The runs simulated.
    passed
        Every gating spec holds on it.
    worst_margin, worst_spec, worst_model, worst_speed_kmh, saturated
        The smallest relative margin of a gating spec over every model and speed
        (negative: falls short, ``-inf``: unstable), and where (NaN speed: no gating
        spec); ``saturated``: that spec's figure sat at the actuator's limit.
    margins
        The smallest margin of each gating spec the spec sets (``stable``: ``-inf`` where
        the loop was unstable).
    """

    curve: RouteCurve
    speeds_kmh: tuple[float, ...]
    points: int
    passed: bool
    worst_margin: float
    worst_spec: str
    worst_model: str
    worst_speed_kmh: float
    saturated: bool
    margins: dict[str, float] = field(default_factory=dict)


def route_csv(rows: Sequence[RouteRow]) -> str:
    """``route.csv``: a header of :data:`ROUTE_COLUMNS`, then one row per curve in file
    order; ``speeds_kmh`` ``;``-separated, ``pass`` and ``worst_saturated`` ``yes`` or ``no``."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(ROUTE_COLUMNS)
    for row in rows:
        curve = row.curve
        writer.writerow(
            [
                curve.name,
                curve.line,
                cell_number(curve.radius_m),
                cell_number(curve.angle_deg),
                cell_number(curve.transition_m),
                cell_number(curve.speed_limit_kmh),
                ";".join(cell_number(speed) for speed in row.speeds_kmh),
                row.points,
                "yes" if row.passed else "no",
                cell_number(row.worst_margin),
                row.worst_spec,
                row.worst_model,
                cell_number(row.worst_speed_kmh),
                "yes" if row.saturated else "no",
                *(cell_number(row.margins.get(name)) for name in MARGIN_SPECS),
            ]
        )
    return buffer.getvalue()


def read_route_csv(path: str | Path) -> list[RouteRow]:
    """``path`` read back: the rows :func:`route_csv` wrote. A margin column the file does
    not have (an older ``route.csv`` had fewer) reads as not set.

    Raises
    ------
    GainsError
        The file is unreadable, a column of the header is missing, or a cell is not what
        ``route.csv`` holds there; the message names the file, the line and the column.
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise GainsError(f"{path}: unreadable ({error})") from None
    reader = csv.DictReader(io.StringIO(text))
    missing = [name for name in ROUTE_COLUMNS[:14] if name not in (reader.fieldnames or [])]
    if missing:
        raise GainsError(f"{path}: line 1: missing column {missing[0]} (not the route.csv tuner route writes)")
    return [_row(path, index + 2, cells) for index, cells in enumerate(reader)]


def _row(path: str | Path, line: int, cells: dict[str, str]) -> RouteRow:
    def number(column: str) -> float:
        value = read_cell(cells[column] or "")
        if value is None and cells[column]:
            raise GainsError(f"{path}: line {line}, column {column}: expected a number, got {cells[column]!r}")
        return math.nan if value is None else value

    def count(column: str) -> int:
        value = number(column)
        if not (math.isfinite(value) and value == int(value)):
            raise GainsError(f"{path}: line {line}, column {column}: expected a whole number, got {cells[column]!r}")
        return int(value)

    speeds = [text for text in (cells["speeds_kmh"] or "").split(";") if text]
    margins = {name: number(f"margin_{name}") for name in MARGIN_SPECS if (cells.get(f"margin_{name}") or "") != ""}
    curve = RouteCurve(
        cells["name"],
        count("line"),
        number("radius_m"),
        number("angle_deg"),
        number("transition_m"),
        number("speed_limit_kmh"),
    )
    return RouteRow(
        curve=curve,
        speeds_kmh=tuple(_listed(path, line, "speeds_kmh", text) for text in speeds),
        points=count("points"),
        passed=cells["pass"] == "yes",
        worst_margin=number("worst_margin"),
        worst_spec=cells["worst_spec"],
        worst_model=cells["worst_model"],
        worst_speed_kmh=number("worst_speed_kmh"),
        saturated=cells["worst_saturated"] == "yes",
        margins=margins,
    )


def _listed(path: str | Path, line: int, column: str, text: str) -> float:
    """One number of a ``;``-separated cell."""
    value = read_cell(text)
    if value is None:
        raise GainsError(f"{path}: line {line}, column {column}: expected a number, got {text!r}")
    return value

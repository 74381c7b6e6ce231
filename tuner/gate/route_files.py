"""Writer of ``DIR/route.csv``: one row per curve of a route, its worst margin and where."""

from __future__ import annotations

import csv
import io
import math
from typing import TYPE_CHECKING

from tuner.core.numbers import cell_number
from tuner.spec.figures import GATED_SPECS

if TYPE_CHECKING:
    from tuner.gate.route import RouteResult

__all__ = ["MARGIN_SPECS", "route_csv"]

MARGIN_SPECS = GATED_SPECS
"""Specs with a ``margin_<spec>`` column: every gating spec of the one table of figures
(:data:`tuner.spec.figures.GATED_SPECS`), in its order (empty where the spec is not set)."""


def route_csv(result: RouteResult) -> str:
    """``route.csv``: per curve in file order, its geometry, limit, verdict and margins.

    Columns: ``name``, ``line`` (of the route file), ``radius_m`` (m, unsigned),
    ``angle_deg`` (deg), ``transition_m`` (m), ``speed_limit_kmh`` (km/h),
    ``speeds_kmh`` (the speeds checked, ``;``-separated), ``points`` (runs),
    ``pass``, ``worst_margin`` (relative, the smallest of a gating spec over every
    model and speed), ``worst_spec``, ``worst_model``, ``worst_speed_kmh``,
    ``worst_saturated`` (the worst spec's figure sat at the actuator limit), and
    ``margin_<spec>`` (the smallest margin of each gating spec; ``stable`` is ``-inf``
    where the loop was unstable).
    """
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(
        [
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
        ]
    )
    for verdict in result.verdicts:
        curve = verdict.curve
        writer.writerow(
            [
                curve.name,
                curve.line,
                cell_number(curve.radius_m),
                cell_number(curve.angle_deg),
                cell_number(curve.transition_m),
                cell_number(curve.speed_limit_kmh),
                ";".join(cell_number(speed) for speed in verdict.speeds_kmh),
                verdict.points,
                "yes" if verdict.passed else "no",
                cell_number(verdict.worst_margin),
                verdict.worst_spec,
                verdict.worst_model,
                cell_number(verdict.worst_speed_kmh),
                "yes" if verdict.saturated else "no",
                *(cell_number(verdict.margins.get(name, math.nan)) for name in MARGIN_SPECS),
            ]
        )
    return buffer.getvalue()

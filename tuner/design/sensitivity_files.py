"""What ``tuner analyze --elasticity KEY`` prints (text or JSON), from the rows of
:func:`tuner.design.differences.figure_differences`; and the method the sensitivity
tables state (:data:`METHOD`). The tables themselves, ``sensitivity.csv`` and
``sensitivity.md``, are :mod:`tuner.results.sensitivity_file`'s.
"""

from __future__ import annotations

import math

from tuner.design.differences import (
    ABSOLUTE_TOLERANCE,
    RELATIVE_TOLERANCE,
    STEP,
    Difference,
    DifferenceRow,
)
from tuner.model.peaks import PHASES
from tuner.results.sensitivity_file import (
    SENSITIVITY_FIGURES,
    SensitivityMethod,
    elasticity_text,
    figure_text,
)

__all__ = ["METHOD", "differences_json", "differences_text"]

METHOD = SensitivityMethod(
    step=STEP, relative_tolerance=RELATIVE_TOLERANCE, absolute_tolerance=ABSOLUTE_TOLERANCE, phases=PHASES
)
"""How :func:`tuner.design.sensitivity.sensitivity_table` computes the elasticities, as ``sensitivity.md`` states it."""

_DIFFERENCE_NAMES = {"lateral_peak_mm": "lateral_peak_phase_mean_mm", "max_sensitivity": "max_sensitivity"}
_DIFFERENCE_TITLES = {
    "lateral_peak_mm": f"lateral peak, mean over {PHASES} sampling phases (mm)",
    "max_sensitivity": "Ms, peak of |S| at the plant input",
}


def _value_text(value: float) -> str:
    return f"{value:.6g}" if math.isfinite(value) else figure_text(value)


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
                f"{figure_text(row.speed_kmh):>7} {figure_text(row.radius_m):>6} "
                + " ".join(f"{_value_text(value):>10}" for value in values)
                + " "
                + " ".join(f"{elasticity_text(slope):>7}" for slope in slopes)
            )
        lines.append("")
    lines.append(
        f"e = (f(+{pct}) - f(-{pct})) / (2 x {step:g} x f); e up and e down are the one-sided differences. "
        "The lateral peak here is the figure sensitivity.csv differentiates; --json adds the one-phase peak."
    )
    return "\n".join(lines) + "\n"

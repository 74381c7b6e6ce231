"""The report's speed changes through a curve (``track.speed_changes``; docs/model.md).

The numbers are the design model's (:mod:`tuner.model.speed_change`, the same run
``tuner analyze`` and ``tuner tune`` report, the gains read from the schedule at the
speed measured every period); beside them the gate's peaks as ``tuner check`` stored
them in ``check.json`` (``speed_changes``), when it holds them for these gains. The
report may not import the gate (:mod:`tuner.gate`): it reads only what it stored.
Plain numpy: no matplotlib here (the plot is :mod:`tuner.report.plots.speed_change`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from tuner.core.console import format_figure
from tuner.core.numbers import read_number
from tuner.model.speed_change import speed_change_figures, speed_change_outputs
from tuner.model.track import build_speed_change
from tuner.results.gains import GainsRecord
from tuner.spec.schema import Spec, SpeedChange
from tuner.spec.speed_changes import SpeedChangeFigures

__all__ = [
    "SpeedChangeHistory",
    "schedule_rows",
    "design_speed_changes",
    "gate_speed_changes",
    "speed_change_history",
    "speed_change_table",
    "relative_margin",
]


@dataclass(frozen=True)
class SpeedChangeHistory:
    """One speed change's run, whole: time (s), lateral reading y (mm), the speed (km/h)
    the controller measures and reads its gains at, stroke (mm) and stroke rate (mm/s),
    sample ``k`` the period starting at ``k Ts``; and its figures."""

    figures: SpeedChangeFigures
    time_s: np.ndarray
    lateral_mm: np.ndarray
    speed_kmh: np.ndarray
    stroke_mm: np.ndarray
    stroke_rate_mm_s: np.ndarray


def schedule_rows(record: GainsRecord) -> list[dict[str, float]]:
    """The rows the controller reads its gains from: the schedule's breakpoints, or the
    one gain set as one row (``speed_kmh`` km/h)."""
    return [dict(row) for row in record.schedule] or [{"speed_kmh": 0.0, **record.gains}]


def design_speed_changes(spec: Spec, record: GainsRecord) -> list[SpeedChangeFigures]:
    """The design model's figures of every entry of ``track.speed_changes`` with ``record``'s gains."""
    rows = schedule_rows(record)
    return [speed_change_figures(spec, rows, change) for change in spec.track.speed_changes]


def _key(change: SpeedChange) -> tuple[int, float, float]:
    return (change.curve, float(change.entry_speed_kmh), float(change.exit_speed_kmh))


def gate_speed_changes(check: Mapping[str, object] | None) -> dict[tuple[int, float, float], dict[str, float]]:
    """The gate's peaks per speed change ``(curve, entry km/h, exit km/h)`` as ``check.json``
    stored them: ``lateral_peak_mm``, ``stroke_peak_mm``, ``stroke_rate_peak_mm_s``
    (mm, mm/s); empty without a record or without speed changes in it. An entry that
    is not the check's (a missing number) is left out."""
    entries = check.get("speed_changes") if isinstance(check, Mapping) else None
    found = {}
    for entry in entries if isinstance(entries, list) else []:
        if not isinstance(entry, dict):
            continue
        keys = ("lateral_peak_mm", "stroke_peak_mm", "stroke_rate_peak_mm_s")
        numbers = {key: read_number(entry.get(key)) for key in keys}
        where = [read_number(entry.get(key)) for key in ("curve", "entry_speed_kmh", "exit_speed_kmh")]
        if None in numbers.values() or None in where:
            continue
        found[(int(where[0]), where[1], where[2])] = numbers  # type: ignore[arg-type]  # no None: checked above
    return found  # type: ignore[return-value]


def speed_change_history(spec: Spec, record: GainsRecord, figures: SpeedChangeFigures) -> SpeedChangeHistory:
    """The run whose peaks ``figures`` are (:func:`design_speed_changes`), whole: the
    outputs of the same loop on the same scenario, so its largest ``|y|`` is the figure reported."""
    scenario = build_speed_change(spec, figures.change)
    outputs = 1e3 * speed_change_outputs(spec, schedule_rows(record), scenario)
    time = np.arange(scenario.steps) * scenario.sample_time_s
    speeds = scenario.speed_kmh[: scenario.steps]
    return SpeedChangeHistory(figures, time, outputs[0], speeds, outputs[1], outputs[2])


def relative_margin(value: float, limit: float | None) -> float | None:
    """``(limit - value) / limit`` (as :func:`tuner.spec.verdicts.spec_margins`), None without a limit."""
    if limit is None:
        return None
    return (limit - value) / limit if math.isfinite(value) else -math.inf


def _margin_cell(value: float, limit: float | None) -> object:
    margin = relative_margin(value, limit)
    if margin is None:
        return "-"
    text = f"{100 * margin:+.3g}%" if math.isfinite(margin) else "-inf"
    return (text, "fail" if margin < 0 else ("near" if margin < 0.01 else ""))


def _peaks_text(peaks) -> str:
    return " / ".join(format_figure(value) for value in (peaks.lateral_mm, peaks.stroke_mm, peaks.stroke_rate_mm_s))


def speed_change_table(
    spec: Spec, figures: Sequence[SpeedChangeFigures], gate: Mapping[tuple[int, float, float], Mapping[str, float]]
) -> tuple[str, tuple[str, ...], tuple[tuple[object, ...], ...]]:
    """The page's table: per speed change its curve and profile, its run's lateral,
    stroke and stroke-rate peaks with their margins to the spec's limits, the gate's
    lateral peak (``gate``, from check.json; '-' without it), and the three peaks of the
    constant-speed runs at its entry and exit speeds."""
    limits = (spec.specs.lateral_peak_mm, spec.actuator.stroke_limit_mm, spec.actuator.stroke_rate_limit_mm_s)
    header = (
        "R m",
        "V km/h",
        "lateral mm",
        "margin",
        "stroke mm",
        "margin",
        "rate mm/s",
        "margin",
        "gate's lateral mm",
        "constant entry speed: lateral / stroke / rate",
        "constant exit speed: lateral / stroke / rate",
        "pass",
    )
    rows = []
    for row in figures:
        run = (row.run.lateral_mm, row.run.stroke_mm, row.run.stroke_rate_mm_s)
        checked = gate.get(_key(row.change))
        cells = []
        for value, limit in zip(run, limits, strict=True):
            cells += [format_figure(value), _margin_cell(value, limit)]
        rows.append(
            (
                format_figure(row.radius_m),
                row.change.describe().removesuffix(" km/h"),
                *cells,
                format_figure(checked["lateral_peak_mm"]) if checked else "-",
                _peaks_text(row.entry),
                _peaks_text(row.exit),
                ("yes", "") if row.passed else ("no", "fail"),
            )
        )
    caption = (
        "speed changes through a curve (design model, the gains read at the measured speed every period); "
        "margins to the lateral allowance and the actuator's limits"
    )
    return (caption, header, tuple(rows))

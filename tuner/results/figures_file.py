"""The figures document ``DIR/figures.json``: written (:func:`evaluation_json`), read back
(:func:`read_figures_document`: the gains it was computed for and its points), and its
entries of the spec's speed changes.

``tuner tune`` writes it (:func:`evaluation_json`, with :func:`speed_change_entries`
under ``speed_changes``); the check compares its claims with
the independent model (:func:`tuner.gate.findings.claims_findings`,
:func:`tuner.gate.findings.speed_change_findings`), and the report requires its gains
to be those of ``gains.yaml`` (:func:`tuner.report.inputs.read_report_inputs`). One
reader, one tolerance.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

from tuner.core.console import json_safe
from tuner.core.errors import GainsError
from tuner.core.numbers import read_number
from tuner.spec.figures import current_names
from tuner.spec.speed_changes import SpeedChangeFigures
from tuner.spec.verdicts import Evaluation

__all__ = [
    "GAINS_AGREE",
    "SPEED_CHANGE_GAINS_RULE",
    "FiguresDocument",
    "load_figures_json",
    "evaluation_json",
    "read_figures_document",
    "disagreeing_gain",
    "speed_change_entries",
]

GAINS_AGREE = 1e-8
"""Relative: gains.yaml keeps 10 significant digits, figures.json every digit."""

SPEED_CHANGE_GAINS_RULE = "schedule_at_measured_speed"
"""How a speed change's run reads its gains (figures.json ``gains_rule``): every period
from the rows of its ``schedule`` at the speed measured at the sample instant, linear
between breakpoints and clamped outside (:func:`tuner.results.interpolation.interpolate`);
one row is a fixed gain set."""


@dataclass(frozen=True)
class FiguresDocument:
    """``figures.json``: the gains as recorded, and each point by ``(speed_kmh, radius_m)``."""

    gains: dict[str, object]
    points: dict[tuple[float, float], dict[str, object]]


def load_figures_json(path: Path) -> object:
    """``path`` parsed, each point's figures and checks (and the ``worst`` figures) by the
    names they have now: a file that holds a former name (:data:`tuner.spec.figures.FORMER_NAMES`,
    ``peak_complementary_sensitivity``) reads as one written today.

    Raises
    ------
    OSError, ValueError
        The file is unreadable, or not JSON.
    """
    document = json.loads(Path(path).read_text(encoding="utf-8"))
    if isinstance(document, dict):
        if isinstance(document.get("points"), list):
            document["points"] = [current_names(p) if isinstance(p, dict) else p for p in document["points"]]
        if isinstance(document.get("worst"), dict):
            document["worst"] = current_names(document["worst"])
    return document


def read_figures_document(path: Path) -> FiguresDocument | None:
    """``path`` read back, or None when there is no such file.

    Raises
    ------
    GainsError
        The file is unreadable or not the document ``tuner tune`` writes (``points``
        with their speed and radius, ``gains`` a mapping).
    """
    path = Path(path)
    if not path.exists():
        return None
    try:
        document: Any = load_figures_json(path)
        points = {(float(p["speed_kmh"]), float(p["radius_m"])): p for p in document["points"]}
        gains = document["gains"]
    except (OSError, ValueError, TypeError, KeyError) as error:
        raise GainsError(f"{path}: not the figures document tuner tune writes ({error!r})") from None
    if not isinstance(gains, dict):
        raise GainsError(f"{path}: gains: expected a mapping of gain values, got {type(gains).__name__}")
    return FiguresDocument(dict(gains), points)


def disagreeing_gain(recorded: Mapping[str, object], used: Mapping[str, float]) -> str | None:
    """The first gain key on which ``recorded`` (a figures document's) and ``used`` differ
    by more than :data:`GAINS_AGREE`, a key that only one of them has included; None
    when they are the same gains."""
    for key in sorted(set(recorded) | set(used)):
        if key not in used or key not in recorded:
            return key
        number = read_number(recorded[key])
        if number is None or not math.isclose(number, used[key], rel_tol=GAINS_AGREE):
            return key
    return None


def speed_change_entries(
    figures: Sequence[SpeedChangeFigures], rows: Sequence[Mapping[str, float]]
) -> list[dict[str, object]]:
    """figures.json's ``speed_changes``: per speed change its figures
    (:meth:`~tuner.spec.speed_changes.SpeedChangeFigures.as_dict`: the peaks of its run
    and of the constant-speed runs at its entry and exit speeds, in mm and mm/s, and
    which spec it meets), the rule its gains were read by (:data:`SPEED_CHANGE_GAINS_RULE`)
    and the rows ``{speed_kmh, <gain keys>}`` (km/h, the gains) they were read from, every digit."""
    schedule = [dict(row) for row in rows]
    return [
        {**entry.as_dict(), "gains_rule": SPEED_CHANGE_GAINS_RULE, "schedule": [dict(row) for row in schedule]}
        for entry in figures
    ]


def evaluation_json(
    evaluation: Evaluation,
    extra: dict[str, object] | None = None,
    point_gains: Sequence[Mapping[str, float]] | None = None,
) -> str:
    """The JSON document of docs/results.md (infinite figures as the string 'inf').

    ``point_gains``, one gain set per point of ``evaluation``: each point's ``gains``,
    those it was computed with (a schedule's at that speed), which ``tuner check``
    compares its figures at.
    """
    document = evaluation.as_dict()
    if point_gains is not None:
        for point, gains in zip(cast("list[dict[str, object]]", document["points"]), point_gains, strict=True):
            point["gains"] = dict(gains)
    if extra:
        document.update(extra)
    return json.dumps(json_safe(document), indent=2)

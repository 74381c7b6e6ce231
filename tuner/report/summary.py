"""The page's opening summary: the verdicts and where to look, at one glance.

What the engineer must see before anything else: the tune's verdict and why not (its
``gains.yaml``), the independent check's verdict for these very gains (``check.json``,
or "not checked"), the tightest margin on the report's grid and where it is, the
speeds the schedule covers, and a link to ``diagnosis.md`` when the tune wrote one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from tuner.report.inputs import ReportInputs
from tuner.report.plotdata import GridCell
from tuner.results.check_file import check_status
from tuner.results.export import gains_verdict

__all__ = ["SummaryRow", "summary_rows"]


@dataclass(frozen=True)
class SummaryRow:
    """One line of the summary: a label, the text, whether it is good news, and an
    optional link (a path relative to ``report/index.html``) with its text."""

    label: str
    text: str
    good: bool
    link: tuple[str, str] | None = None


def _tune_row(inputs: ReportInputs) -> SummaryRow:
    met, reasons = gains_verdict(inputs.record)
    return SummaryRow("tune", "met" if met else "NOT MET: " + "; ".join(reasons or ("no reason recorded",)), met)


def _check_row(directory: Path, shown_as: Path) -> SummaryRow:
    status = check_status(directory, shown_as=shown_as)
    if status.state == "passed":
        return SummaryRow("tuner check", "passed: every spec holds in every model of the independent check", True)
    if status.state == "failed":
        return SummaryRow("tuner check", f"FAILED: {status.reason}; section Independent check", False)
    return SummaryRow("tuner check", f"{status.reason}, then tuner report {shown_as} to show it here", False)


def _margin_row(cells: Sequence[GridCell]) -> SummaryRow:
    finite = [cell for cell in cells if math.isfinite(cell.margin)]
    if not finite:
        return SummaryRow("tightest margin", "none: no spec with a limit on the report's grid", True)
    tightest = min(finite, key=lambda cell: cell.margin)
    point = tightest.figures
    where = f"{point.speed_kmh:.4g} km/h on R = {point.radius_m:g} m"
    text = f"{100 * tightest.margin:+.3g}% ({tightest.margin_spec} at {where}, figures code, the report's grid)"
    return SummaryRow("tightest margin", text, tightest.margin >= 0)


def _schedule_row(inputs: ReportInputs) -> SummaryRow:
    rows = inputs.record.schedule
    if not rows:
        return SummaryRow("schedule", "one gain set, the same at every speed", True)
    low, high = rows[0]["speed_kmh"], rows[-1]["speed_kmh"]
    return SummaryRow(
        "schedule", f"{len(rows)} breakpoints from {low:.4g} to {high:.4g} km/h, clamped outside them", True
    )


def summary_rows(
    directory: Path, inputs: ReportInputs, cells: Sequence[GridCell], *, shown_as: Path | None = None
) -> list[SummaryRow]:
    """The summary of the results in ``directory`` (named ``shown_as`` in what it says):
    the tune's verdict, the check's, the tightest margin, the schedule's range, and where
    the diagnosis is."""
    shown = Path(shown_as or directory)
    rows = [_tune_row(inputs), _check_row(directory, shown), _margin_row(cells), _schedule_row(inputs)]
    if (directory / "diagnosis.md").exists():
        rows.append(
            SummaryRow(
                "why not met",
                "per speed, whether it alone can meet every spec, and the remedy:",
                False,
                ("../diagnosis.md", "diagnosis.md"),
            )
        )
    return rows

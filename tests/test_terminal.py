"""The terminal's tables fit 80 columns, and say only what is true (issue 15, terminal part).

Rendered with rich into a string at a fixed width and inspected: no cell or header is
cut (rich marks a cut with "…"), every cell's text is printed whole. The figures are
those of :func:`tuner.figures.evaluate` on the committed ``results/t2000`` gains and on
the paper's eq. 20 gains (the spec's ``controller.gains``, which fail several specs).
"""

from __future__ import annotations

import io
import re

import pytest
from conftest import ROOT, variant
from rich.console import Console
from rich.text import Text

from tuner.check import CheckedPoint, CheckModel, ModelResult
from tuner.check_report import print_check
from tuner.figures import evaluate, spec_margins
from tuner.report import evaluation_table, print_evaluation, schedule_notes, schedule_table
from tuner.results import read_gains_file
from tuner.spec import Spec

GAINS = ROOT / "results" / "t2000" / "gains.yaml"


def _console(width: int, colour: bool = False) -> Console:
    if colour:
        return Console(file=io.StringIO(), width=width, force_terminal=True, color_system="standard")
    return Console(file=io.StringIO(), width=width, color_system=None)


def _text(console: Console) -> str:
    return Text.from_ansi(console.file.getvalue()).plain


def _flat(console: Console) -> str:
    """The output with rich's line wrapping undone."""
    return " ".join(_text(console).split())


def _plain(cell: str) -> str:
    return Text.from_markup(cell).plain


def _assert_whole(output: str, table) -> None:
    """No cut: no ellipsis, every header word and every cell printed whole on one line."""
    assert "…" not in output, output
    lines = output.splitlines()
    for column in table.columns:
        for word in str(column.header).split():
            assert any(word in line for line in lines), (word, output)
        for cell in column.cells:
            text = _plain(cell)
            for word in text.split():
                assert any(word in line for line in lines), (text, output)


def table_width(output: str) -> int:
    return max(len(line) for line in output.splitlines())


@pytest.fixture(scope="module")
def evaluations(spec):
    record = read_gains_file(GAINS, spec.controller.structure)
    return {"tuned": evaluate(spec, record.gains), "paper": evaluate(spec, dict(spec.controller.gains))}


@pytest.mark.parametrize("width", [80, 120])
@pytest.mark.parametrize("gains", ["tuned", "paper"])
def test_evaluation_table_fits(evaluations, width, gains):
    # tune / analyze: the default table fits 80 and 120 columns, with --wide's columns left out
    evaluation = evaluations[gains]
    console = _console(width)
    print_evaluation(evaluation, "t2000", console)
    output = _text(console)
    assert table_width(output) <= width
    _assert_whole(output, evaluation_table(evaluation, "t2000", colour=False))
    if gains == "paper":  # eq. 20 overshoots by 55-60%: its column is hidden, so the pass column names it
        assert re.search(r"│ no: overshoot", output), output
        assert "67.15✗" in output  # and misses the allowance at 18 km/h on 20 m (DESIGN.md section 4)


def test_wide_table_has_every_column_whole(evaluations):
    evaluation = evaluations["paper"]
    console = _console(120)
    print_evaluation(evaluation, "t2000", console, wide=True)
    output = _text(console)
    _assert_whole(output, evaluation_table(evaluation, "t2000", wide=True, colour=False))
    for header in ("overshoot", "inner", "outer", "ratio", "e_ss"):
        assert header in output


def test_lateral_target_legend_only_with_a_target_and_colour(spec, evaluations):
    # Issue 15: "yellow: above the lateral target" was printed with no target and no colour.
    evaluation = evaluations["tuned"]
    coloured = _console(80, colour=True)
    print_evaluation(evaluation, "t2000", coloured)
    assert "yellow: above the lateral target" in _flat(coloured)
    plain = _console(80)
    print_evaluation(evaluation, "t2000", plain)
    assert "yellow" not in _flat(plain) and "*: above the lateral target" in _flat(plain)
    untargeted = variant(spec, specs={"lateral_target_mm": None})
    record = read_gains_file(GAINS, spec.controller.structure)
    without = _console(80, colour=True)
    print_evaluation(evaluate(untargeted, record.gains), "t2000", without)
    assert "lateral target" not in _flat(without)


def _results(spec: Spec, gains: dict[str, float]) -> list[ModelResult]:
    """ModelResults made of tuner.figures' points (the renderer takes any figures)."""
    points = [CheckedPoint(point, spec_margins(spec, point), dict(gains)) for point in evaluate(spec, gains).points]
    return [ModelResult(CheckModel("nominal"), tuple(points)), ModelResult(CheckModel("harsh"), tuple(points))]


@pytest.mark.parametrize("width", [80, 120])
@pytest.mark.parametrize("verbose", [False, True])
@pytest.mark.parametrize("gains", ["tuned", "paper"])
def test_check_output_fits(spec, width, verbose, gains):
    record = read_gains_file(GAINS, spec.controller.structure)
    chosen = record.gains if gains == "tuned" else dict(spec.controller.gains)
    console = _console(width)
    print_check(_results(spec, chosen), "t2000: check", False, spec, verbose=verbose, console=console)
    output = _text(console)
    assert "…" not in output and table_width(output) <= width, output
    flat = " ".join(output.split())
    if gains == "tuned":
        # README: Ms = 1.8 is active at 18 km/h (margin +0.0013%): the tightest point is named
        assert re.search(r"nominal: every gating spec holds at 9 points; tightest: max_sensitivity", flat), flat
        if not verbose:
            assert "points that fail or lie within 1% of a limit" in flat
            assert re.search(r"18 │ all │ max_sensitivity", output), output
    else:
        assert "nominal: specs not met at" in flat and "lateral_peak (worst" in flat
    rows = [line for line in output.splitlines() if re.match(r"^│\s*\d", line)]
    if verbose:
        assert len(rows) == 2 * 9  # every point of both models
    else:
        assert len(rows) < 2 * 9  # only the points at a limit


def test_schedule_notes_are_true_at_every_grid_speed(spec):
    # Issue 15: "grid gains" appeared at 18 km/h but not at 12. The committed schedule fell
    # back to the grid's gains at 12 and 18 km/h (schedule_record.anchored_breakpoints_kmh);
    # smoothing then moved 12 km/h (kp1 3.754 against 3.286) but not 18 (to 5 digits).
    record = read_gains_file(GAINS, spec.controller.structure)
    rows = record.schedule
    notes = schedule_notes(rows, [6, 12, 18], (17.6,), record.gains, (12.0, 18.0))
    by_speed = dict(zip([row["speed_kmh"] for row in rows], notes, strict=True))
    assert by_speed[6.0] == "grid speed"
    assert by_speed[12.0] == "grid speed, whole-grid gains, smoothed"
    assert by_speed[18.0] == "grid speed, whole-grid gains"
    assert by_speed[17.6] == "added"
    assert by_speed[8.0] == ""
    # without a fallback record (a schedule designed whole) only what the speeds say
    assert schedule_notes(rows, [6, 12, 18], (17.6,))[3] == "grid speed"
    for width in (80, 120):
        console = _console(width)
        console.print(schedule_table(rows, notes))
        output = _text(console)
        assert "…" not in output and table_width(output) <= width
        _assert_whole(output, schedule_table(rows, notes))

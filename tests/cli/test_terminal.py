"""The terminal's tables fit 80 columns, and say only what is true.

Rendered with rich into a string at a fixed width and inspected: no cell or header is
cut (rich marks a cut with "…"), every cell's text is printed whole. The figures are
those of :func:`tuner.model.evaluate.evaluate` on the committed ``results/t2000`` gains and on
the paper's eq. 20 gains (the spec's ``controller.gains``, which fail several specs) on
the spec in the paper's analysed form (``paper_form``: series, first crossings), where
docs/figures.md gives their figures.
"""

from __future__ import annotations

import io
import re

import pytest
from rich.console import Console
from rich.text import Text

from tests.helpers import T2000_GAINS, T2000_SPEC, paper_form, variant
from tuner.design.pipeline import grid_evaluation
from tuner.gate.points import CheckedPoint, CheckModel, ModelResult
from tuner.gate.render import print_check
from tuner.model.evaluate import evaluate
from tuner.results.gains import read_gains_file
from tuner.results.tables import evaluation_table, print_evaluation, schedule_notes, schedule_table
from tuner.spec.schema import Spec, load_spec
from tuner.spec.verdicts import Evaluation, spec_margins

GAINS = T2000_GAINS  # frozen (tests/data/README.md)


@pytest.fixture(scope="module")
def spec() -> Spec:
    """The spec of the frozen results the tests here read (tests/data/t2000/t2000.yaml)."""
    return load_spec(T2000_SPEC)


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


def _scheduled(spec: Spec, record) -> Evaluation:
    """The grid's figures with the gains the committed schedule runs at each grid speed."""
    rows = record.schedule
    gains = [{key: value for key, value in row.items() if key != "speed_kmh"} for row in rows]
    return grid_evaluation(spec, [row["speed_kmh"] for row in rows], gains)


@pytest.fixture(scope="module")
def evaluations(spec):
    record = read_gains_file(GAINS, spec.controller.structure)
    # eq. 20's figures (67.15 mm at 18 km/h on 20 m, docs/figures.md) are the series loop's
    return {"tuned": _scheduled(spec, record), "paper": evaluate(paper_form(spec), dict(spec.controller.gains))}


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
        assert "67.15✗" in output  # and misses the allowance at 18 km/h on 20 m (docs/figures.md)


def test_wide_table_has_every_column_whole(evaluations):
    evaluation = evaluations["paper"]
    console = _console(120)
    print_evaluation(evaluation, "t2000", console, wide=True)
    output = _text(console)
    _assert_whole(output, evaluation_table(evaluation, "t2000", wide=True, colour=False))
    for header in ("overshoot", "inner", "outer", "ratio", "e_ss"):
        assert header in output


def test_lateral_target_legend_only_with_a_target_and_colour(spec, evaluations):
    # "yellow: above the lateral target" is printed only with a target and colour.
    # The paper's gains are above t2000's 5.5 mm target at 8 of 9 points (the README's example).
    evaluation = evaluations["paper"]
    coloured = _console(80, colour=True)
    print_evaluation(evaluation, "t2000", coloured)
    assert "yellow: above the lateral target" in _flat(coloured)
    plain = _console(80)
    print_evaluation(evaluation, "t2000", plain)
    assert "yellow" not in _flat(plain) and "*: above the lateral target" in _flat(plain)
    # The committed cascade runs inside t2000's 5.5 mm target (4.784 mm at worst, `tuner
    # analyze specs/t2000.yaml --gains results/t2000/gains.yaml`): no legend for it ...
    record = read_gains_file(GAINS, spec.controller.structure)
    tuned = evaluations["tuned"]
    assert max(point.lateral_peak_mm for point in tuned.points) < 5.5
    inside = _console(80, colour=True)
    print_evaluation(tuned, "t2000", inside)
    assert "lateral target" not in _flat(inside)
    # ... and with a 4.5 mm target (below that worst peak) the same gains run above it
    # at their worst point: the legend is there
    above = _console(80, colour=True)
    print_evaluation(_scheduled(variant(spec, specs={"lateral_target_mm": 4.5}), record), "t2000", above)
    assert "yellow: above the lateral target" in _flat(above)
    untargeted = variant(spec, specs={"lateral_target_mm": None})
    without = _console(80, colour=True)
    print_evaluation(_scheduled(untargeted, record), "t2000", without)
    assert "lateral target" not in _flat(without)


def _results(spec: Spec, evaluation: Evaluation, gains: dict[str, float]) -> list[ModelResult]:
    """ModelResults made of tuner.model.evaluate' points (the renderer takes any figures)."""
    points = [CheckedPoint(point, spec_margins(spec, point), dict(gains)) for point in evaluation.points]
    return [ModelResult(CheckModel("nominal"), tuple(points)), ModelResult(CheckModel("harsh"), tuple(points))]


@pytest.mark.parametrize("width", [80, 120])
@pytest.mark.parametrize("verbose", [False, True])
@pytest.mark.parametrize("gains", ["tuned", "paper"])
def test_check_output_fits(spec, evaluations, width, verbose, gains):
    record = read_gains_file(GAINS, spec.controller.structure)
    chosen = record.gains if gains == "tuned" else dict(spec.controller.gains)
    console = _console(width)
    results = _results(spec, evaluations[gains], chosen)
    print_check(results, "t2000: check", False, spec, verbose=verbose, console=console)
    output = _text(console)
    assert "…" not in output and table_width(output) <= width, output
    flat = " ".join(output.split())
    if gains == "tuned":
        # the committed schedule meets every spec at the grid; its tightest points are named
        assert re.search(r"nominal: every gating spec holds at 9 points; tightest: \w+", flat), flat
    else:
        assert "nominal: specs not met at" in flat and "lateral_peak (worst" in flat
    rows = [line for line in output.splitlines() if re.match(r"^│\s*\d", line)]
    if verbose:
        assert len(rows) == 2 * 9  # every point of both models
    else:
        assert len(rows) < 2 * 9  # only the points at a limit


def test_schedule_notes_are_true_at_every_grid_speed():
    # Each breakpoint says what its speed is: one of the grid's, or added where the dense
    # verification failed (tuner.design.schedule.refine_schedule), or neither (the schedule's
    # step). Gains of an earlier results/t2000.
    rows = (
        {"speed_kmh": 6.0, "kp1": 2.483, "ki1": 2.532, "kp2": 0.8274, "ki2": 11.9, "tau_f_s": 0.1122},
        {"speed_kmh": 8.0, "kp1": 3.534, "ki1": 0.01527, "kp2": 0.5203, "ki2": 14.58, "tau_f_s": 0.6796},
        {"speed_kmh": 12.0, "kp1": 3.754, "ki1": 0.001, "kp2": 0.4789, "ki2": 16.66, "tau_f_s": 1.339},
        {"speed_kmh": 17.6, "kp1": 3.298, "ki1": 0.001, "kp2": 0.5676, "ki2": 16.2, "tau_f_s": 0.9117},
        {"speed_kmh": 18.0, "kp1": 3.286004, "ki1": 0.001, "kp2": 0.5748, "ki2": 16.13, "tau_f_s": 0.8865},
    )
    notes = schedule_notes(rows, [6, 12, 18], (17.6,))
    assert notes == ["grid speed", "", "grid speed", "added", "grid speed"]
    for width in (80, 120):
        console = _console(width)
        console.print(schedule_table(rows, notes))
        output = _text(console)
        assert "…" not in output and table_width(output) <= width
        _assert_whole(output, schedule_table(rows, notes))


def test_status_line_shows_the_stage_and_the_budget_and_off_a_terminal_one_line_per_stage():
    # A count of starts (0/2, ETA -:--:--) says nothing for half an hour, and silence off a
    # terminal nothing for an hour. The status line names the stage (k of n)
    # and the time against the budget; off a terminal, stage() prints that line once per
    # stage and nothing else (tuner.runtime.display).
    from tuner.runtime.display import StagePlan, StatusDisplay

    terminal = _console(80, colour=True)
    display = StatusDisplay(terminal, "tuning", StagePlan(["the one gain set", "the report"]), 300.0)
    display.stage("the one gain set", "6 starts over 1 operating points (local, 2 processes)")
    spinner = next(iter(display.get_renderables()))
    terminal.print(spinner)
    line = _flat(terminal)
    assert re.search(r"stage 1 of 2 \(the one gain set\), 0:0\d of the 5:00 budget: 6 starts over", line), line
    assert table_width(_text(terminal)) <= 80

    log = _console(80)  # not a terminal: a CI log
    display = StatusDisplay(log, "tuning", StagePlan(["the one gain set", "the report"]), 300.0)
    display.stage("the one gain set", "6 starts over 1 operating points")
    display.show("3 restarts off the bounds of the convex answer")  # a message: no line of its own
    display.stage("the one gain set", "more")  # the same stage: no line
    display.stage("the report")
    lines = _text(log).splitlines()
    assert len(lines) == 2, lines
    assert re.fullmatch(r"stage 1 of 2 \(the one gain set\), 0:0\d of the 5:00 budget", lines[0]), lines
    assert re.fullmatch(r"stage 2 of 2 \(the report\), 0:0\d of the 5:00 budget", lines[1]), lines

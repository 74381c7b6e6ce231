"""``tuner tune``: call :func:`tuner.api.tuning` with a progress display, then draw the design.

The verdict and the files are the API's; this module draws its progress events and,
once it returns, a screenful: the grid's table, the solver's summary, the schedule, the
worst few failures of a design not met (the rest are in DIR's files) and where to look.
"""

from __future__ import annotations

from pathlib import Path

from rich.console import Console

from tuner.api.tuning import Design, tune, tune_stages, warning_notes
from tuner.core.atomic import check_output_directory, results_directory
from tuner.core.console import format_figure, wide_console
from tuner.core.errors import OutputError
from tuner.core.progress import Progress
from tuner.results.gains import another_spec
from tuner.results.speed_change_table import worst_speed_change_line
from tuner.results.tables import print_evaluation, schedule_notes, schedule_table
from tuner.runtime.display import StagePlan, status_display
from tuner.spec.limits import applied_limits
from tuner.spec.schema import Spec

__all__ = ["run_tune", "FAILURES_SHOWN", "REASONS_SHOWN"]

FAILURES_SHOWN = 3
"""The failures a design not met prints, the worst first; the rest are counted (DIR's files hold them)."""
# the reasons tuner.design.stability.tune_verdict gives for failing points, which the failures list shows
_POINT_REASONS = ("the specs are not met at every grid point", "the schedule's verification between breakpoints failed")
REASONS_SHOWN = 3
"""The reasons a design is not met that the screen shows, a line each; diagnosis.md holds them all."""


def _plain(console: Console, text: str, style: str | None = None) -> None:
    console.print(text, style=style, markup=False, highlight=False)


def _summary(console: Console, design: Design) -> None:
    """The solver's line; for a met design its gains, the gains at a bound and the
    smallest margin (a design not met shows its worst failures instead, and its gains
    are in gains.yaml)."""
    spec, result = design.spec, design.result
    console.print(
        f"{result.status.value}: {spec.objective.value} = {format_figure(result.objective)} "
        f"in {result.solve_time_s:.2f} s, {result.iterations} IPOPT iterations over {len(result.starts)} runs"
    )
    if design.met:
        gains = ", ".join(f"{key} = {value:.6g}" for key, value in result.gains.items())
        console.print(f"gains{' at the highest grid speed' if result.schedule is not None else ''}: {gains}")
    if design.at_bounds:
        names = "; ".join(found.describe() for found in design.at_bounds)
        _plain(console, f"gains at a bound of the search box (within 5%): {names}")
    if design.smallest_margin is not None and (design.met or not design.failures()):
        _plain(
            console,
            f"smallest margin {design.smallest_margin.describe()}; specs.min_margin_pct {spec.specs.min_margin_pct:g}%",
        )
    if result.robustness is not None:
        console.print(result.robustness.summary())
    if result.gate is not None and design.met:  # a design not met names the gate's failures among its reasons
        _plain(console, result.gate.summary(), None if result.gate.passed else "bold red")
    if not design.met:
        for radius, found in result.highest_speeds_kmh.items():
            text = "none found" if found is None else f"{found[0]:g} km/h"
            console.print(f"highest speed meeting every spec on R = {radius:g} m: {text}")


def _schedule(console: Console, design: Design) -> None:
    """A met schedule: the breakpoints' gains with a note on each, and the dense
    verification's worst figures; one not met: one line (the rows are in gains.yaml)."""
    schedule, grid_kmh = design.result.schedule, design.spec.operating.speeds_kmh
    nominal = [verdict for verdict in schedule.verdicts if verdict.model.nominal]
    models = len({verdict.model for verdict in schedule.verdicts})
    verified = f"verified at {len(nominal)} speeds" + (f" x {models} plant models" if models > 1 else "")
    if not design.met:
        low, high = schedule.rows[0]["speed_kmh"], schedule.rows[-1]["speed_kmh"]
        holds = "every spec holds" if schedule.passed else "specs not met"
        _plain(console, f"schedule: {len(schedule.rows)} breakpoints, {low:.4g}-{high:.4g} km/h; {verified}: {holds}")
        return
    console.print(schedule_table(schedule.rows, schedule_notes(schedule.rows, grid_kmh, schedule.added_kmh)))
    worst = max(nominal, key=lambda verdict: verdict.lateral_peak_mm)
    tightest = min(schedule.verdicts, key=lambda verdict: verdict.worst_margin)
    verdict = "[green]every spec holds[/]" if schedule.passed else "[bold red]specs not met[/]"
    console.print(
        f"schedule {verified}: {verdict}; "
        f"worst lateral peak {format_figure(worst.lateral_peak_mm)} mm at {format_figure(worst.speed_kmh)} km/h; "
        f"smallest margin {100 * tightest.worst_margin:.3g}% ({tightest.worst_spec} at "
        f"{format_figure(tightest.speed_kmh)} km/h, {tightest.model.label()})"
    )


def _failures(console: Console, design: Design) -> None:
    """The worst :data:`FAILURES_SHOWN` failures, one short line each, and how many more,
    with the files that hold them all."""
    failures = design.failures()
    for failure in failures[:FAILURES_SHOWN]:
        names = ", ".join(failure.specs[:2]) + (f" +{len(failure.specs) - 2}" if len(failure.specs) > 2 else "")
        _plain(console, f"  {100 * failure.margin:+.3g}% at {failure.where}: {names}", "bold red")
    if len(failures) > FAILURES_SHOWN:
        files = "diagnosis.md" + (", schedule_verification.csv" if design.result.schedule is not None else "")
        _plain(console, f"  and {len(failures) - FAILURES_SHOWN} more failing points ({files})")


def _draw(console: Console, design: Design, wide: bool) -> None:
    spec = design.spec
    title = f"{spec.name}: tuned {spec.controller.structure.value} {spec.controller.topology.value}"
    print_evaluation(design.figures, title, console, wide=wide)
    _summary(console, design)
    if design.result.schedule is not None:
        _schedule(console, design)
    if not design.met:
        _failures(console, design)
    if design.result.infeasibility is not None:  # which proof (or local answer) stopped the tune early
        _plain(console, "infeasible: " + design.result.infeasibility.summary(), "bold red")
    if design.met:  # a design not met names an unstable screen among its reasons
        _plain(console, design.stability.describe())
        warning = design.stability.warning()
        if warning is not None:
            _plain(console, warning, "yellow")
    if design.speed_changes:
        passed = all(row.passed for row in design.speed_changes)
        _plain(console, worst_speed_change_line(list(design.speed_changes)), None if passed else "bold red")
    for note in warning_notes(design.warnings):
        _plain(console, note)
    if design.met:
        console.print("[green]met:[/] every spec holds", highlight=False)
    else:
        _reasons(console, design)


def _reasons(console: Console, design: Design) -> None:
    """Why a design is not met: one reason when there is one, else how many and the first
    :data:`REASONS_SHOWN` in a line each (cut to the console's width); diagnosis.md holds
    them all."""
    reasons = list(design.reasons)
    if len(reasons) == 1:
        console.print("[bold red]not met:[/] " + reasons[0], highlight=False)
        return
    shown = f"the first {REASONS_SHOWN}" if len(reasons) > REASONS_SHOWN else "they are"
    console.print(f"[bold red]not met[/] for {len(reasons)} reasons (all in diagnosis.md); {shown}:", highlight=False)
    points = [reason for reason in reasons if reason in _POINT_REASONS]
    if points and design.failures():  # the failing points are drawn above: one line says so
        reasons = [reason for reason in reasons if reason not in _POINT_REASONS]
        reasons.insert(min(1, len(reasons)), "the failing points above: " + "; ".join(points))
    for reason in reasons[:REASONS_SHOWN]:
        console.print(f"  - {reason}", markup=False, highlight=False, overflow="ellipsis", no_wrap=True)


def run_tune(
    spec_path: Path, output: Path | None, wide: bool = False, *, force: bool = False, spec: Spec | None = None
) -> int:
    """``tuner tune``: tune into ``output`` (default ``results/<name>/``); 0 met, 1 not.

    ``spec``: the spec of ``spec_path`` as the command line changed it (``--time-limit``,
    ``--workers``); default the file's. The output path is checked before tuning (exit
    2 through the CLI); the results directory is :func:`tuner.api.tuning`'s.
    """
    from tuner.api.specs import load_spec

    spec = spec if spec is not None else load_spec(spec_path)
    # the output path before anything is printed (bad input: one line on stderr, nothing on stdout)
    field, directory = ("-o", check_output_directory(output)) if output is not None else ("name", None)
    directory = directory or results_directory(spec.name)
    other = another_spec(directory / "gains.yaml", spec.name, spec_path)
    if other is not None and not force:
        shown = output if output is not None else directory
        raise OutputError(f"{field}: {shown} holds {other}; pass --force to replace them")
    console = wide_console()
    _plain(console, "limits applied: " + "; ".join(applied_limits(spec)))
    plan = StagePlan(tune_stages(spec))
    with status_display(console, "tuning", plan, spec.solver.time_limit_s) as status:

        def draw(event: Progress) -> None:
            status.stage(event.stage, event.message, event.fraction)

        design = tune(spec, out=directory, progress=draw, force=force)
    _draw(console, design, wide)
    console.print(f"wrote {design.directory}/", soft_wrap=True, highlight=False)
    if design.report is not None:
        console.print(f"report: {design.report}", soft_wrap=True, highlight=False)
    if design.deferred:  # one line: what the time limit left for later, and the command that writes it
        parts = " and ".join(part.part for part in design.deferred)
        commands = sorted({part.command for part in design.deferred})
        line = f"deferred (time limit): {parts}; {' and '.join(commands)} writes them (run.json: deferred)"
        console.print(line, soft_wrap=True, markup=False, highlight=False)
    if design.diagnosis_path is not None:
        console.print(f"diagnosis: {design.diagnosis_path}", soft_wrap=True, highlight=False)
    return 0 if design.met else 1

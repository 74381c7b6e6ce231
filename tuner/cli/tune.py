"""``tuner tune``: load, tune with a progress display, print the table, write DIR."""

from __future__ import annotations

import math
import time
from pathlib import Path

from rich.console import Console

from tuner import __version__
from tuner.core.atomic import check_output_directory, results_directory, stage_directory
from tuner.core.console import format_figure, wide_console
from tuner.core.errors import OutputError
from tuner.design.gains_files import diagnosis_markdown, gains_yaml, run_json, schedule_verification_csv
from tuner.design.pipeline import diagnose, tune
from tuner.design.result import TuneResult
from tuner.design.schedule import Schedule, tuned_at_bounds
from tuner.design.sensitivity import sensitivity_table
from tuner.design.sensitivity_files import sensitivity_csv, sensitivity_markdown
from tuner.design.stability import robust_stability, tune_verdict
from tuner.model.speed_change import evaluate_speed_changes
from tuner.results.figures_file import speed_change_entries
from tuner.results.gains import another_spec
from tuner.results.interpolation import interpolate
from tuner.results.speed_change_table import worst_speed_change_line
from tuner.results.tables import evaluation_json, print_evaluation, schedule_notes, schedule_table
from tuner.runtime.deadline import time_budget
from tuner.runtime.display import StagePlan, StatusDisplay, progress_line, status_display
from tuner.runtime.processes import recorded_warnings
from tuner.spec.limits import applied_limits
from tuner.spec.schema import Spec, load_spec, spec_sha256

__all__ = ["run_tune", "tune_stages", "stage_of"]

# the report's modules (python-control, matplotlib), needed only at the end: imported on a
# thread while the design runs (tuner.runtime.preload), not before it
_REPORT_MODULES = (
    "tuner.report.page",
    *(
        f"tuner.report.plots.{name}"
        for name in ("time_history", "speed_change", "loop_shapes", "bode", "heatmaps", "schedule", "robustness")
    ),
)

# the design's progress messages (tuner.design.pipeline, .robust, .schedule, .starts) and
# the stage each begins; any other message ("6 starts over ...") belongs to the stage running
_STAGE_OF = (
    ("schedule: the breakpoint at", "the breakpoints alone"),
    ("schedule: verifying", "the schedule's verification"),
    ("schedule: breakpoints added", "the schedule's verification"),
    ("schedule: ", "the schedule"),
    ("robustness: ", "the box search"),
    ("searching the highest feasible speed", "the highest feasible speeds"),
    ("diagnosis: ", "the diagnosis"),
    ("the gate's models", "the gate's models"),
)


def tune_stages(spec: Spec) -> list[str | tuple[str, ...]]:
    """The stages ``tuner tune`` expects for ``spec``, in order (tuner.design.pipeline's
    stages, then the CLI's): the one gain set, or the breakpoints alone and the schedule;
    the box search with a worst-case robustness box; the schedule's verification; the
    verdict; the sensitivities of a met tune or the diagnosis of one that is not; the report."""
    scheduled = spec.operating.schedule_step_kmh is not None
    stages: list[str | tuple[str, ...]] = (
        ["the breakpoints alone", "the schedule"] if scheduled else ["the one gain set"]
    )
    if spec.robustness is not None and spec.robustness.tune == "worst_case":
        stages.append("the box search")
    if scheduled:
        stages.append("the schedule's verification")
    stages.append("the gate's models")
    return [*stages, "the verdict", ("the sensitivities", "the diagnosis"), "the report"]


def stage_of(message: str, status: StatusDisplay) -> str:
    """The stage a progress message of the design belongs to (:data:`_STAGE_OF`), else
    the one running (the first planned when none is yet)."""
    for prefix, stage in _STAGE_OF:
        if message.startswith(prefix):
            return stage
    return status.current_stage() or "the one gain set"


def _summary(console: Console, spec: Spec, result: TuneResult) -> None:
    gains = ", ".join(f"{key} = {value:.6g}" for key, value in result.gains.items())
    console.print(
        f"{result.status.value}: {spec.objective.value} = {format_figure(result.objective)} "
        f"in {result.solve_time_s:.2f} s, {result.iterations} IPOPT iterations over {len(result.starts)} runs"
    )
    console.print(f"gains{' at the highest grid speed' if result.schedule is not None else ''}: {gains}")
    at_bounds = tuned_at_bounds(spec, result)
    if at_bounds:
        names = "; ".join(found.describe() for found in at_bounds)
        console.print(f"gains at a bound of the search box (within 5%): {names}", markup=False, highlight=False)
    if result.smallest_margin is not None:
        console.print(
            f"smallest margin {result.smallest_margin.describe()}; specs.min_margin_pct {spec.specs.min_margin_pct:g}%",
            markup=False,
            highlight=False,
        )
    if result.stopped is not None:
        console.print(
            f"[bold red]time limit:[/] the {spec.solver.time_limit_s:g} s of solver.time_limit_s (or --time-limit) "
            f"ran out before {result.stopped}; the answer is the best verified design so far",
            highlight=False,
        )
    if result.robustness is not None:
        console.print(result.robustness.summary())
    if result.gate is not None:
        console.print(
            result.gate.summary(), style=None if result.gate.passed else "bold red", markup=False, highlight=False
        )
    if not result.status.met:
        for radius, found in result.highest_speeds_kmh.items():
            text = "none found" if found is None else f"{found[0]:g} km/h"
            console.print(f"highest speed meeting every spec on R = {radius:g} m: {text}")


def print_schedule(console: Console, schedule: Schedule, grid_kmh: list[float]) -> None:
    """The breakpoints' gains with a note on each, and the dense verification's worst figures."""
    console.print(schedule_table(schedule.rows, schedule_notes(schedule.rows, grid_kmh, schedule.added_kmh)))
    nominal = [verdict for verdict in schedule.verdicts if verdict.model.nominal]
    worst = max(nominal, key=lambda verdict: verdict.lateral_peak_mm)
    tightest = min(schedule.verdicts, key=lambda verdict: verdict.worst_margin)
    verdict = "[green]every spec holds[/]" if schedule.passed else "[bold red]specs not met[/]"
    models = len({verdict.model for verdict in schedule.verdicts})
    console.print(
        f"schedule verified at {len(nominal)} speeds x {models} plant model{'s' if models > 1 else ''}: {verdict}; "
        f"worst lateral peak {format_figure(worst.lateral_peak_mm)} mm at {format_figure(worst.speed_kmh)} km/h; "
        f"smallest margin {100 * tightest.worst_margin:.3g}% ({tightest.worst_spec} at "
        f"{format_figure(tightest.speed_kmh)} km/h, {tightest.model.label()})"
    )
    for failing in (v for v in schedule.verdicts if not v.passed):
        console.print(
            f"[bold red]  {format_figure(failing.speed_kmh)} km/h ({failing.model.label()}): "
            f"{', '.join(failing.failing)}[/]"
        )


def run_tune(
    spec_path: Path, output: Path | None, wide: bool = False, *, force: bool = False, spec: Spec | None = None
) -> int:
    """Tune, write ``output`` (default ``results/<name>/``) atomically; 0 met, 1 not.

    The output path is validated before tuning (exit 2 through the CLI): a results
    directory of another spec (its ``gains.yaml`` names another ``spec_name``) is
    refused unless ``force``. ``spec``: the spec of ``spec_path`` as the command line
    changed it (``--time-limit``, ``--workers``); default the file's. DIR then holds
    exactly what this run wrote: gains.yaml, run.json, figures.json, the report, and the
    sensitivities and schedule verification of a run that met its specs, or diagnosis.md
    of one that did not. Library warnings raised while tuning are recorded under
    ``warnings:`` in gains.yaml, not printed.
    """
    spec = spec if spec is not None else load_spec(spec_path)
    digest = spec_sha256(spec_path)
    directory = results_directory(spec.name) if output is None else check_output_directory(output)
    other = another_spec(directory / "gains.yaml", spec.name, spec_path)
    if other is not None and not force:
        field = "-o" if output is not None else "name"
        shown = output if output is not None else directory
        raise OutputError(f"{field}: {shown} holds {other}; pass --force to replace them")
    started = time.monotonic()
    plan = StagePlan(tune_stages(spec))
    console = wide_console()
    console.print("limits applied: " + "; ".join(applied_limits(spec)), markup=False, highlight=False)
    table, speeds = None, []
    with (
        time_budget(spec.solver.time_limit_s),
        recorded_warnings() as caught,
        status_display(console, "tuning", plan, spec.solver.time_limit_s) as status,
    ):
        result = tune(
            spec, progress=lambda message: status.stage(stage_of(message, status), message), preload=_REPORT_MODULES
        )
        schedule = result.schedule
        status.stage("the verdict", "the robust stability screen")
        screen = robust_stability(spec, result.gains, schedule.rows if schedule is not None else None)
        solver_met = result.status.met and math.isfinite(result.objective)
        met, reasons = tune_verdict(solver_met, None if schedule is None else schedule.passed, screen, result.concerns)
        # the gains as the controller reads them: the schedule's rows, or the one gain set as one row
        rows = list(schedule.rows) if schedule is not None else [{"speed_kmh": 0.0, **result.gains}]
        if spec.track.speed_changes:
            status.stage("the verdict", "the speed changes through a curve (design model)")
        speed_changes = evaluate_speed_changes(spec, result.gains, rows)  # not held by the NLP: evaluated, recorded
        if met:
            status.stage("the sensitivities", "d(figure)/d(parameter) at every grid point")
            if schedule is not None:
                table = sensitivity_table(spec, schedule=schedule.rows)
            else:
                table = sensitivity_table(spec, result.gains)
        elif not solver_met:
            speeds = diagnose(spec, result, progress=lambda message: status.stage("the diagnosis", message))
    title = f"{spec.name}: tuned {spec.controller.structure.value} {spec.controller.topology.value}"
    print_evaluation(result.evaluation, title, console, wide=wide)
    _summary(console, spec, result)
    if schedule is not None:
        print_schedule(console, schedule, spec.operating.speeds_kmh)
    console.print(screen.describe(), style=None if screen.stable else "bold red", markup=False, highlight=False)
    if screen.warning() is not None:
        console.print(screen.warning(), style="yellow", markup=False, highlight=False)
    if speed_changes:
        passed = all(row.passed for row in speed_changes)
        line = worst_speed_change_line(speed_changes)
        console.print(line, style=None if passed else "bold red", markup=False, highlight=False)
    if not met and (solver_met or result.concerns):
        console.print("[bold red]not met:[/] " + "; ".join(reasons), highlight=False)
    warnings = [warning.as_dict() for warning in caught]
    files = {
        "gains.yaml": gains_yaml(
            spec, digest, result, __version__, (met, reasons), warnings, str(spec_path), stability=screen
        ),
        "run.json": run_json(result, __version__),
    }
    if schedule is not None:
        files["schedule_verification.csv"] = schedule_verification_csv(schedule)
    if table is not None:
        files["sensitivity.csv"] = sensitivity_csv(table)
        files["sensitivity.md"] = sensitivity_markdown(table, spec)
    extra = {"gains": result.gains, "status": result.status.value, "objective": result.objective}
    extra["speed_changes"] = speed_change_entries(speed_changes, rows)  # track.speed_changes, tuner check compares
    point_gains = [
        interpolate(schedule.rows, point.speed_kmh) if schedule is not None else result.gains
        for point in result.evaluation.points
    ]  # the gains each grid point runs, as tuner.design.pipeline.grid_evaluation computed its figures with
    files["figures.json"] = evaluation_json(result.evaluation, extra, point_gains) + "\n"
    if not met:
        files["diagnosis.md"] = diagnosis_markdown(spec, result, speeds, reasons)
    with stage_directory(directory) as staging:
        for name, text in files.items():
            (staging / name).write_text(text, encoding="utf-8")
        plan.enter("the report")
        where = progress_line(plan, time.monotonic() - started, spec.solver.time_limit_s)
        with console.status(f"{where}: writing the report", spinner="dots"):
            if not console.is_terminal:
                console.print(where, markup=False, highlight=False)
            from tuner.report.page import write_report  # imported while the tune ran (_REPORT_MODULES)

            page = write_report(staging, spec, spec_path, shown_as=directory)
    if caught:
        count = sum(warning.count for warning in caught)
        console.print(f"{count} library warnings while tuning, recorded in gains.yaml (warnings:)")
    console.print(f"wrote {directory}/")
    console.print(f"report: {directory / page.relative_to(staging)}", soft_wrap=True, highlight=False)
    return 0 if met else 1

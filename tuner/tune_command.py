"""``tuner tune``: load, tune with a progress display, print the table, write DIR."""

from __future__ import annotations

import math
from pathlib import Path

from rich.console import Console

from tuner import __version__
from tuner.report import (
    SCHEDULE_LEGEND,
    evaluation_json,
    format_figure,
    print_evaluation,
    schedule_notes,
    schedule_table,
    wide_console,
)
from tuner.report_command import write_report
from tuner.schedule import Schedule, build_schedule
from tuner.sensitivity import sensitivity_table
from tuner.solve import Status, TuneResult, tune
from tuner.spec import Spec, load_spec, spec_sha256
from tuner.writers import stage_directory
from tuner.writers.gains import diagnosis_markdown, gains_yaml, schedule_verification_csv
from tuner.writers.sensitivity import sensitivity_csv, sensitivity_markdown

__all__ = ["run_tune"]


def _summary(console: Console, spec: Spec, result: TuneResult) -> None:
    gains = ", ".join(f"{key} = {value:.6g}" for key, value in result.gains.items())
    console.print(
        f"{result.status.value}: {spec.objective.value} = {format_figure(result.objective)} "
        f"in {result.solve_time_s:.2f} s, {result.iterations} IPOPT iterations over {len(result.starts)} starts"
    )
    console.print(f"gains: {gains}")
    if result.status is Status.INFEASIBLE:
        for radius, found in result.highest_speeds_kmh.items():
            text = "none found" if found is None else f"{found[0]:g} km/h"
            console.print(f"highest speed meeting every spec on R = {radius:g} m: {text}")


def print_schedule(console: Console, schedule: Schedule, grid_kmh: list[float], anchor: dict[str, float]) -> None:
    """The breakpoints' gains with a note on each, and the dense verification's worst figures."""
    notes = schedule_notes(schedule.rows, grid_kmh, schedule.added_kmh, anchor, schedule.anchored_kmh)
    console.print(schedule_table(schedule.rows, notes))
    console.print(SCHEDULE_LEGEND)
    worst = max(schedule.verdicts, key=lambda verdict: verdict.lateral_peak_mm)
    tightest = min(schedule.verdicts, key=lambda verdict: verdict.worst_margin)
    verdict = "[green]every spec holds[/]" if schedule.passed else "[bold red]specs not met[/]"
    console.print(
        f"schedule verified at {len(schedule.verdicts)} speeds: {verdict}; worst lateral peak "
        f"{format_figure(worst.lateral_peak_mm)} mm at {format_figure(worst.speed_kmh)} km/h; smallest margin "
        f"{100 * tightest.worst_margin:.3g}% ({tightest.worst_spec} at {format_figure(tightest.speed_kmh)} km/h)"
    )
    for failing in (v for v in schedule.verdicts if not v.passed):
        console.print(f"[bold red]  {format_figure(failing.speed_kmh)} km/h: {', '.join(failing.failing)}[/]")


def run_tune(spec_path: Path, output: Path | None, wide: bool = False) -> int:
    """Tune, write ``output`` (default ``results/<name>/``) atomically; 0 met, 1 not."""
    spec = load_spec(spec_path)
    digest = spec_sha256(spec_path)
    directory = output if output is not None else Path("results") / spec.name
    console = wide_console()
    schedule, table = None, None
    with console.status("tuning", spinner="dots") as status:
        result = tune(spec, progress=lambda message: status.update(f"tuning: {message}"))
        if result.status is Status.OPTIMAL and spec.operating.schedule_step_kmh is not None:
            schedule = build_schedule(spec, result.gains, progress=lambda message: status.update(message))
        if result.status is Status.OPTIMAL:
            status.update("sensitivities")
            table = sensitivity_table(spec, result.gains)
    title = f"{spec.name}: tuned {spec.controller.structure.value} {spec.controller.topology.value}"
    print_evaluation(result.evaluation, title, console, wide=wide)
    _summary(console, spec, result)
    if schedule is not None:
        print_schedule(console, schedule, spec.operating.speeds_kmh, result.gains)
    with stage_directory(directory) as staging:
        (staging / "gains.yaml").write_text(gains_yaml(spec, digest, result, __version__, schedule), encoding="utf-8")
        if schedule is not None:
            (staging / "schedule_verification.csv").write_text(schedule_verification_csv(schedule), encoding="utf-8")
        if table is not None:
            (staging / "sensitivity.csv").write_text(sensitivity_csv(table), encoding="utf-8")
            (staging / "sensitivity.md").write_text(sensitivity_markdown(table, spec), encoding="utf-8")
        extra = {"gains": result.gains, "status": result.status.value, "objective": result.objective}
        (staging / "figures.json").write_text(evaluation_json(result.evaluation, extra) + "\n", encoding="utf-8")
        diagnosis = staging / "diagnosis.md"
        if result.status is Status.INFEASIBLE:
            diagnosis.write_text(diagnosis_markdown(spec, result), encoding="utf-8")
        elif diagnosis.exists():
            diagnosis.unlink()
        with console.status("report", spinner="dots"):
            page = write_report(staging, spec, spec_path, shown_as=directory)
    console.print(f"wrote {directory}/")
    console.print(f"report: {directory / page.relative_to(staging)}", soft_wrap=True, highlight=False)
    met = result.status is Status.OPTIMAL and math.isfinite(result.objective)
    return 0 if met and (schedule is None or schedule.passed) else 1

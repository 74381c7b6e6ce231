"""``tuner tune``: load, tune with a progress display, print the table, write DIR."""

from __future__ import annotations

import math
from pathlib import Path

from rich.console import Console
from rich.table import Table

from tuner import __version__
from tuner.processes import recorded_warnings
from tuner.report import evaluation_json, format_figure, print_evaluation, wide_console
from tuner.schedule import Schedule, build_schedule
from tuner.sensitivity import sensitivity_table
from tuner.solve import Status, TuneResult, tune
from tuner.spec import Spec, load_spec, spec_sha256
from tuner.writers.atomic import check_output_directory, results_directory, stage_directory
from tuner.writers.gains import (
    diagnosis_markdown,
    gains_yaml,
    schedule_diagnosis_markdown,
    schedule_verification_csv,
)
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


def print_schedule(console: Console, schedule: Schedule) -> None:
    """The breakpoints' gains and the dense verification's worst figures."""
    table = Table(title="gain schedule (linear between breakpoints, clamped at the ends)", title_justify="left")
    keys = [key for key in schedule.rows[0] if key != "speed_kmh"]
    table.add_column("V km/h", justify="right")
    for key in keys:
        table.add_column(key, justify="right")
    table.add_column("note")
    for row in schedule.rows:
        speed = row["speed_kmh"]
        note = "added" if speed in schedule.added_kmh else ("grid gains" if speed in schedule.anchored_kmh else "")
        table.add_row(format_figure(speed), *(f"{row[key]:.5g}" for key in keys), note)
    console.print(table)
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


def run_tune(spec_path: Path, output: Path | None) -> int:
    """Tune, write ``output`` (default ``results/<name>/``) atomically; 0 met, 1 not.

    The output path is validated before tuning (exit 2 through the CLI). DIR then holds
    exactly what this run wrote: gains.yaml, figures.json, and the sensitivities and
    schedule verification of a run that met its specs, or diagnosis.md of one that did
    not. Library warnings raised while tuning are recorded under ``warnings:`` in
    gains.yaml, not printed.
    """
    spec = load_spec(spec_path)
    digest = spec_sha256(spec_path)
    directory = results_directory(spec.name) if output is None else check_output_directory(output, "-o")
    console = wide_console()
    schedule, table = None, None
    with recorded_warnings() as caught, console.status("tuning", spinner="dots") as status:
        result = tune(spec, progress=lambda message: status.update(f"tuning: {message}"))
        if result.status is Status.OPTIMAL and spec.operating.schedule_step_kmh is not None:
            schedule = build_schedule(spec, result.gains, progress=lambda message: status.update(message))
        if result.status is Status.OPTIMAL:
            status.update("sensitivities")
            table = sensitivity_table(spec, result.gains)
    title = f"{spec.name}: tuned {spec.controller.structure.value} {spec.controller.topology.value}"
    print_evaluation(result.evaluation, title, console)
    _summary(console, spec, result)
    if schedule is not None:
        print_schedule(console, schedule)
    files = {"gains.yaml": gains_yaml(spec, digest, result, __version__, schedule, [w.as_dict() for w in caught])}
    if schedule is not None:
        files["schedule_verification.csv"] = schedule_verification_csv(schedule)
    if table is not None:
        files["sensitivity.csv"] = sensitivity_csv(table)
        files["sensitivity.md"] = sensitivity_markdown(table, spec)
    extra = {"gains": result.gains, "status": result.status.value, "objective": result.objective}
    files["figures.json"] = evaluation_json(result.evaluation, extra) + "\n"
    if result.status is Status.INFEASIBLE:
        files["diagnosis.md"] = diagnosis_markdown(spec, result)
    elif schedule is not None and not schedule.passed:
        files["diagnosis.md"] = schedule_diagnosis_markdown(spec, schedule)
    with stage_directory(directory) as staging:
        for name, text in files.items():
            (staging / name).write_text(text, encoding="utf-8")
    if caught:
        count = sum(warning.count for warning in caught)
        console.print(f"{count} library warnings while tuning, recorded in gains.yaml (warnings:)")
    console.print(f"wrote {directory}/")
    met = result.status is Status.OPTIMAL and math.isfinite(result.objective)
    return 0 if met and (schedule is None or schedule.passed) else 1

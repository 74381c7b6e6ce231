"""``tuner tune``: load, tune with a progress display, print the table, write DIR."""

from __future__ import annotations

import math
from pathlib import Path

from rich.console import Console

from tuner import __version__
from tuner.report import evaluation_json, format_figure, print_evaluation, wide_console
from tuner.solve import Status, TuneResult, tune
from tuner.spec import Spec, load_spec, spec_sha256
from tuner.writers import stage_directory
from tuner.writers.gains import diagnosis_markdown, gains_yaml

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


def run_tune(spec_path: Path, output: Path | None) -> int:
    """Tune, write ``output`` (default ``results/<name>/``) atomically; 0 met, 1 not."""
    spec = load_spec(spec_path)
    digest = spec_sha256(spec_path)
    directory = output if output is not None else Path("results") / spec.name
    console = wide_console()
    with console.status("tuning", spinner="dots") as status:
        result = tune(spec, progress=lambda message: status.update(f"tuning: {message}"))
    title = f"{spec.name}: tuned {spec.controller.structure.value} {spec.controller.topology.value}"
    print_evaluation(result.evaluation, title, console)
    _summary(console, spec, result)
    with stage_directory(directory) as staging:
        (staging / "gains.yaml").write_text(gains_yaml(spec, digest, result, __version__), encoding="utf-8")
        extra = {"gains": result.gains, "status": result.status.value, "objective": result.objective}
        (staging / "figures.json").write_text(evaluation_json(result.evaluation, extra) + "\n", encoding="utf-8")
        diagnosis = staging / "diagnosis.md"
        if result.status is Status.INFEASIBLE:
            diagnosis.write_text(diagnosis_markdown(spec, result), encoding="utf-8")
        elif diagnosis.exists():
            diagnosis.unlink()
    console.print(f"wrote {directory}/")
    return 0 if result.status is Status.OPTIMAL and math.isfinite(result.objective) else 1

"""The design as a whole (tuner.design.pipeline): the schedule against one gain set, every
objective through the schedule path, the infeasible spec's diagnosis, and the whole
`tuner tune` through the real CLI."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest
import yaml

from tests.helpers import run_tuner, write_spec_variant
from tuner.design.pipeline import tune
from tuner.design.schedule import verify_schedule
from tuner.model.evaluate import evaluate, evaluate_set
from tuner.model.scenarios import ScenarioSet
from tuner.spec.schema import load_spec

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SPEC = ROOT / "specs" / "t2000.yaml"


def _small_spec(tmp_path: Path, name: str = "small", **changes) -> Path:
    """t2000 on two speeds and one curve, a breakpoint every 6 km/h, the nominal plant:
    the schedule path in a few seconds."""
    data = yaml.safe_load(DEFAULT_SPEC.read_text())
    data["name"] = name
    data["operating"] = {"speeds_kmh": [6, 18], "schedule_step_kmh": 6, "schedule_between": 1}
    data["track"]["curves"] = [{"radius_m": 20, "angle_deg": 37}]
    data.pop("robustness")
    data["solver"] = {"starts": 2}
    return write_spec_variant(tmp_path / f"{name}.yaml", changes, data)


@pytest.mark.parametrize("objective", ["max_sensitivity", "noise_gain"])
def test_every_objective_goes_through_the_schedule_path(tmp_path, objective):
    # The review's defect: the schedule compared Ms (or the noise gain) with a lateral
    # peak. Here each objective is the design's own: the answer's objective is the
    # worst Ms (noise gain) over the verified speeds, and the lateral target holds.
    path = _small_spec(tmp_path, objective, objective=objective, **{"specs.bandwidth_ratio": [2.5, 10]})
    spec = load_spec(path)
    result = tune(spec)
    assert result.status.met, result.status.value
    verdicts = verify_schedule(spec, result.schedule.rows, per_interval=10)
    figure = {"max_sensitivity": "max_sensitivity", "noise_gain": "noise_gain"}[objective]
    # the objective is the worst over the NLP's own speeds: the breakpoints and the
    # operating.schedule_between speeds inside each interval, at the interpolated gains
    designed = verify_schedule(spec, result.schedule.rows, per_interval=spec.operating.schedule_between)
    figures = [evaluate(spec, verdict.gains, [verdict.speed_kmh]) for verdict in designed]
    worst = max(getattr(point, figure) for evaluation in figures for point in evaluation.points)
    assert abs(result.objective - worst) <= 1e-9 * worst
    assert all(verdict.passed for verdict in verdicts)
    assert max(point.lateral_peak_mm for point in result.evaluation.points) <= spec.specs.lateral_target_mm


def test_one_gain_set_cannot_hold_the_papers_window_and_the_diagnosis_names_the_remedy(tmp_path):
    # The paper's window [5, 10] (section 4) over 6..18 km/h with one gain set: the
    # outer bandwidth grows with V (eq. 7: G1 = D + V/s) and the inner one does not.
    # Each speed alone can hold it; the diagnosis says so, with the proving gains, and
    # names the schedule.
    path = _small_spec(tmp_path, "one_set", **{"operating.schedule_step_kmh": None})
    spec = load_spec(path)
    output = tmp_path / "out"
    completed = run_tuner("tune", str(path), "-o", str(output), cwd=tmp_path)
    assert completed.returncode == 1, completed.stderr
    diagnosis = (output / "diagnosis.md").read_text()
    assert "operating.schedule_step_kmh" in diagnosis
    for speed in (6, 18):
        row = re.search(rf"^\| {speed} \| feasible \| (.*?) \|", diagnosis, flags=re.MULTILINE)
        assert row is not None, diagnosis
        gains = {key: float(value) for key, value in re.findall(r"(\w+) = ([-+.\deE]+)", row.group(1))}
        single = ScenarioSet.of_spec(spec, [float(speed)])  # the proof holds there, by the figures code
        assert all(point.passed for point in evaluate_set(spec, single, [gains])[0].points), speed


def test_tune_with_a_schedule_through_the_cli(tmp_path):
    # The successful path of `tuner tune` in a subprocess: exit 0, and every file read
    # back agrees with the others.
    path = _small_spec(tmp_path, "cli", **{"specs.bandwidth_ratio": [2.5, 10]})
    output = tmp_path / "results"
    completed = run_tuner("tune", str(path), "-o", str(output), cwd=tmp_path)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    record = yaml.safe_load((output / "gains.yaml").read_text())
    assert record["verdict"] == "met"
    # docs/model.md, scenarios: a schedule starts from each breakpoint tuned alone (the
    # chain, recorded first); the schedule NLP starts from them joined and its objective is
    # the worst over its speeds (the breakpoints and operating.schedule_between speeds).
    # Each breakpoint's starts are tried one at a time until one is verified
    # (tuner.design.pipeline.breakpoint_chain), and every one tried is recorded: on this
    # cascade the convex start at 18 km/h is not verified (8.27 mm), the spec's gains are.
    starts = record["solver"]["starts"]
    alone = [start for start in starts if start["breakpoints"] == 1]
    speeds_alone = [start["name"].split()[0] for start in alone]
    assert list(dict.fromkeys(speeds_alone)) == ["18", "12", "6"]  # down from the top speed
    kept = []
    for speed in ("18", "12", "6"):
        tried = [start for start in alone if start["name"].split()[0] == speed]
        assert tried[-1]["passed"] and not any(start["passed"] for start in tried[:-1]), tried
        kept.append(tried[-1])
    worst_alone = max(start["objective_value"] for start in kept)
    # The schedule ends at the worst breakpoint alone only where the chain joined holds
    # every limit between the breakpoints too (the NLP takes only better answers, and a
    # verified one ranks above an unverified start). On this cascade it does not
    # (the chain joined misses the ratio and Ms at 9 and 15 km/h, measured with
    # breakpoint_chain on the backed-off spec), so the schedule NLP moves the rows and
    # pays a little: 4.892093 against 4.892079 mm (+2.8e-6), held here to 1e-5.
    objective = record["solver"]["objective_value"]
    assert objective <= worst_alone * (1 + 1e-5)
    # the objective is the schedule's own worst lateral peak over the NLP's speeds, by the
    # figures code at the rows written
    spec = load_spec(path)
    nlp_speeds = verify_schedule(spec, tuple(record["schedule"]), per_interval=spec.operating.schedule_between)
    assert max(verdict.lateral_peak_mm for verdict in nlp_speeds) == pytest.approx(objective, rel=1e-6)
    assert record["solver"]["verified"] is True
    assert record["solver"]["status"] in ("converged", "iteration_limit")
    speeds = [row["speed_kmh"] for row in record["schedule"]]
    assert {6.0, 12.0, 18.0} <= set(speeds) and speeds == sorted(speeds)
    count = 11 * (len(speeds) - 1) + 1  # every breakpoint and 10 speeds inside each interval
    assert record["schedule_record"]["verified_speeds"] == count
    with (output / "schedule_verification.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == count and all(row["pass"] == "1" for row in rows)
    worst = max(float(row["lateral_peak_mm"]) for row in rows)
    assert abs(worst - record["schedule_record"]["worst_lateral_peak_mm"]) <= 1e-5 * worst
    figures = json.loads((output / "figures.json").read_text())
    assert figures["pass"] is True
    assert {point["speed_kmh"] for point in figures["points"]} == {6.0, 18.0}
    # the grid's points are among the verified speeds (the CSV keeps 6 significant digits)
    assert max(point["lateral_peak_mm"] for point in figures["points"]) <= worst * (1 + 1e-5)
    assert (output / "sensitivity.md").read_text().strip()
    assert len((output / "sensitivity.csv").read_text().splitlines()) == 1 + 2  # a header, two grid points
    assert not (output / "diagnosis.md").exists()

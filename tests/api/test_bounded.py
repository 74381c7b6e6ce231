"""A tune is bounded and ends with a complete results directory.

The default path, a schedule with the box's corners, is tuned end to end on a small
spec through the CLI; a time limit that is hit ends the run with the best verified
design so far, status ``time_limit``, exit 1 and every file the verdict needs written;
the report, which the verdict does not need, is deferred (stdout and run.json say so)
and ``tuner report`` writes it afterwards. With no time left after the design, a met
tune defers its sensitivities too, and the report command writes exactly the files the
tune would have. The budget's parts (tuner.runtime.deadline): the searches' deadline
before the command's, and a call bounded in a child process.
"""

from __future__ import annotations

import json
import time

import pytest
import yaml

from tests.helpers import run_tuner
from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.api import tuning
from tuner.api.reporting import report
from tuner.api.specs import load_spec
from tuner.design.sensitivity_files import METHOD
from tuner.results.sensitivity_file import sensitivity_csv, sensitivity_markdown
from tuner.runtime.deadline import (
    call_within,
    command_remaining_s,
    deadline,
    expired,
    remaining_s,
    reserve,
    time_budget,
)

_FILES_OF_A_FAILED_RUN = ("gains.yaml", "run.json", "figures.json", "diagnosis.md")


def _scheduled_small_spec() -> dict:
    """The small spec at two speeds with a schedule and a robustness box: the default path."""
    data = small_spec_data(workers=2)
    data["operating"] = {"speeds_kmh": [10, 14], "schedule_step_kmh": 4}
    data["specs"]["bandwidth_definition"] = "first_crossing"  # the small spec's window [2.5, 10], as first crossings
    data["robustness"] = {"tau_scale": [0.85, 1.15], "speed_scale": [0.95, 1.05], "samples": 20}
    return data


@pytest.mark.long
def test_the_default_path_schedule_and_box_tunes_end_to_end(tmp_path):
    spec = write_small_spec(tmp_path / "scheduled.yaml", _scheduled_small_spec())
    out = tmp_path / "out"
    tuned = run_tuner("tune", str(spec), "-o", str(out))
    assert tuned.returncode == 0, tuned.stdout + tuned.stderr
    gains = yaml.safe_load((out / "gains.yaml").read_text())
    assert gains["verdict"] == "met"
    assert gains["solver"]["stopped_before"] is None
    assert [row["speed_kmh"] for row in gains["schedule"]][:1] == [10.0]
    assert gains["robustness"]["held"] is True
    checked = run_tuner("check", str(spec), str(out))  # the independent gate agrees
    assert checked.returncode == 0, checked.stdout + checked.stderr


def test_a_time_limit_that_is_hit_ends_with_the_best_design_and_a_complete_directory(tmp_path):
    data = _scheduled_small_spec()
    data["solver"]["time_limit_s"] = 1.0  # the breakpoint chain alone takes longer
    spec = write_small_spec(tmp_path / "hurried.yaml", data)
    out = tmp_path / "out"
    tuned = run_tuner("tune", str(spec), "-o", str(out))
    assert tuned.returncode == 1, tuned.stdout + tuned.stderr
    assert "time limit" in tuned.stdout
    gains = yaml.safe_load((out / "gains.yaml").read_text())
    assert gains["solver"]["status"] == "time_limit"
    assert gains["solver"]["stopped_before"]  # names the stage that did not run
    assert gains["verdict"] == "not_met"
    for name in _FILES_OF_A_FAILED_RUN:
        assert (out / name).is_file(), name
    diagnosis = (out / "diagnosis.md").read_text()
    assert "time limit" in diagnosis and gains["solver"]["stopped_before"] in diagnosis
    # the report is deferred: one line on stdout, run.json names it and its command
    command = f"tuner report {out} --spec {spec}"
    lines = [line for line in tuned.stdout.splitlines() if line.startswith("deferred (time limit)")]
    assert lines == [f"deferred (time limit): the report; {command} writes them (run.json: deferred)"]
    assert json.loads((out / "run.json").read_text())["deferred"] == [{"part": "the report", "command": command}]
    assert not (out / "report").exists()
    written = run_tuner("report", str(out), "--spec", str(spec))
    assert written.returncode == 0, written.stdout + written.stderr
    assert (out / "report" / "index.html").is_file()
    assert "deferred" not in json.loads((out / "run.json").read_text())


def test_a_met_tune_with_no_time_left_defers_its_sensitivities_and_the_report(tmp_path, monkeypatch):
    # the design ends, met, and no time is left of the budget: the verdict stands, the
    # sensitivities and the report are deferred, and `tuner report` writes the same
    # sensitivity files the design's own table gives
    spec_path = write_small_spec(tmp_path / "small.yaml")
    spec = load_spec(spec_path)
    monkeypatch.setattr(tuning, "command_remaining_s", lambda: 0.0)
    out = tmp_path / "out"
    design = tuning.tune(spec, out=out)
    assert design.met
    assert design.sensitivities is None and design.report is None
    command = f"tuner report {out} --spec {spec_path}"
    assert [(part.part, part.command) for part in design.deferred] == [
        ("the sensitivities", command),
        ("the report", command),
    ]
    recorded = json.loads((out / "run.json").read_text())["deferred"]
    assert [entry["part"] for entry in recorded] == ["the sensitivities", "the report"]
    assert not (out / "sensitivity.csv").exists() and not (out / "report").exists()
    assert report(out, spec_path).page == out / "report" / "index.html"
    table = tuning.design_sensitivities(design.spec, design.result)
    assert (out / "sensitivity.csv").read_text() == sensitivity_csv(table)
    assert (out / "sensitivity.md").read_text() == sensitivity_markdown(table, design.spec, METHOD)
    assert "deferred" not in json.loads((out / "run.json").read_text())


def test_without_a_directory_a_deferred_table_names_the_call_that_computes_it(tmp_path, monkeypatch):
    spec = load_spec(write_small_spec(tmp_path / "small.yaml"))
    monkeypatch.setattr(tuning, "command_remaining_s", lambda: 0.0)
    design = tuning.tune(spec)
    assert design.met and design.sensitivities is None
    assert [part.command for part in design.deferred] == [
        "tuner.api.tuning.design_sensitivities(design.spec, design.result)"
    ]


def test_the_searches_deadline_is_the_commands_less_the_reserve():
    assert deadline() is None and not expired() and remaining_s() == command_remaining_s() == float("inf")
    with time_budget(100.0) as command:
        assert deadline() == command
        with reserve(30.0):
            assert deadline() == command - 30.0
            with reserve(10.0):  # an inner block reserves at least what the outer one does
                assert deadline() == command - 30.0
            assert 69.0 < remaining_s() <= 70.0 and 99.0 < command_remaining_s() <= 100.0
        with reserve(100.0):
            assert expired() and command_remaining_s() > 0
        assert deadline() == command
    assert deadline() is None


def _slow(seconds: float) -> str:
    time.sleep(seconds)
    return "slept"


def _failing() -> None:
    raise ValueError("planted")


def test_a_bounded_call_returns_its_value_or_ends_when_the_time_runs_out():
    assert call_within(30.0, _slow, 0.0) == (True, "slept")
    started = time.monotonic()
    assert call_within(0.5, _slow, 60.0) == (False, None)  # the child is killed at 0.5 s
    assert time.monotonic() - started < 30.0
    assert call_within(0.0, _slow, 0.0) == (False, None)  # no time: not started
    with pytest.raises(ValueError, match="planted"):
        call_within(30.0, _failing)

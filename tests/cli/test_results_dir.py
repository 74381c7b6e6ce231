"""A results directory is exactly one run.

Staging starts empty, so nothing of an older run survives a re-tune (one that turns
infeasible included); the swap leaves no staging behind, and what killed runs left is
cleaned by the next run; output paths are checked before tuning (exit 2, one line,
nothing written); an ``OSError`` on output is exit 2; library warnings go to
gains.yaml, not to the terminal.
"""

from __future__ import annotations

import errno
import subprocess
import sys
import warnings
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import pytest
import yaml

import tuner.api.tuning
import tuner.core.atomic as atomic
import tuner.design.pipeline
from tests.helpers import record_passed_check
from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.cli.app import main
from tuner.core.atomic import clean_stale, leftovers, stage_directory
from tuner.design.schedule import Schedule, SpeedVerdict
from tuner.model.scenarios import NOMINAL
from tuner.runtime.processes import end_with_parent, recorded_warnings
from tuner.spec.schema import spec_sha256

_TOKEN = "0123456789abcdef"  # 16 hex digits, the random part of a staging name


def _dead_pid() -> int:
    process = subprocess.Popen([sys.executable, "-c", "pass"])
    process.wait()
    return process.pid


def _tree(directory: Path) -> dict[str, str]:
    """Every file under ``directory`` (the report is a directory of its own), by relative path."""
    return {
        str(path.relative_to(directory)): path.read_bytes().decode("utf-8", "surrogateescape")
        for path in directory.rglob("*")
        if path.is_file()
    }


def _written(directory: Path) -> set[str]:
    """The files of a results directory, less a run record every run writes afresh (main's run.json)."""
    return {path.name for path in directory.iterdir()} - {"run.json"}


def _one_line(text: str) -> str:
    lines = text.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


# -- staging -------------------------------------------------------------------------------


def test_staging_starts_empty_and_replaces_the_whole_directory(tmp_path):
    target = tmp_path / "run"
    target.mkdir()
    (target / "schedule.h").write_text("older run")
    with stage_directory(target) as staging:
        assert list(staging.iterdir()) == []
        (staging / "gains.yaml").write_text("new run")
    assert _tree(target) == {"gains.yaml": "new run"}
    assert leftovers(target) == []


def test_an_error_in_the_block_leaves_the_target_as_it_was(tmp_path):
    target = tmp_path / "run"
    target.mkdir()
    (target / "gains.yaml").write_text("previous")
    with pytest.raises(RuntimeError), stage_directory(target) as staging:
        (staging / "gains.yaml").write_text("half")
        raise RuntimeError("stop")
    assert _tree(target) == {"gains.yaml": "previous"}
    assert leftovers(target) == []


def test_the_next_run_cleans_what_dead_runs_left_and_keeps_a_live_ones(tmp_path):
    target = tmp_path / "run"
    target.mkdir()
    dead = _dead_pid()
    stray = tmp_path / f".run.staging.{dead}.{_TOKEN}"
    retired = tmp_path / f".run.old.{dead}.{_TOKEN}"
    live = tmp_path / f".run.staging.{1}.{_TOKEN}"  # pid 1 never ends
    for path in (stray, retired, live):
        path.mkdir()
        (path / "gains.yaml").write_text("left behind")
    with stage_directory(target) as staging:
        (staging / "gains.yaml").write_text("new")
    assert leftovers(target) == [live]
    assert _tree(target) == {"gains.yaml": "new"}


def test_a_kill_between_the_fallback_renames_is_undone(tmp_path, monkeypatch):
    # Without renameat2's exchange the old directory is renamed aside, then the new one in.
    monkeypatch.setattr(atomic, "_exchange", lambda first, second: False)
    target = tmp_path / "run"
    target.mkdir()
    (target / "gains.yaml").write_text("first")
    with stage_directory(target) as staging:
        (staging / "gains.yaml").write_text("second")
    assert _tree(target) == {"gains.yaml": "second"}
    assert leftovers(target) == []
    # a run killed between the two renames: no target, the previous one aside, the new one staged
    dead = _dead_pid()
    target.rename(tmp_path / f".run.old.{dead}.{_TOKEN}")
    (tmp_path / f".run.staging.{dead}.{_TOKEN}").mkdir()
    assert not target.exists()
    clean_stale(target)
    assert _tree(target) == {"gains.yaml": "second"}
    assert leftovers(target) == []


# -- output paths, before any tuning ----------------------------------------------------------


@pytest.fixture
def no_tuning(monkeypatch):
    def refuse(*arguments, **options):
        raise AssertionError("tuned before the output path was checked")

    monkeypatch.setattr(tuner.api.tuning, "design_tune", refuse)


@pytest.mark.parametrize(
    ("name", "field"),
    [("..", "name"), (".", "name"), ("x" * 300, "name")],  # 300 > NAME_MAX (255)
)
def test_a_spec_name_that_is_no_directory_name_fails_first(tmp_path, monkeypatch, capsys, no_tuning, name, field):
    monkeypatch.chdir(tmp_path)
    data = small_spec_data()
    data["name"] = name
    spec_path = write_small_spec(tmp_path / "spec.yaml", data)
    assert main(["tune", str(spec_path)]) == 2
    line = _one_line(capsys.readouterr().err)
    assert line.startswith("tuner: error: ") and f"{field}: " in line  # the spec loader or the output check names it
    assert sorted(path.name for path in tmp_path.iterdir()) == ["spec.yaml"]


def test_unusable_output_paths_fail_first(tmp_path, capsys, no_tuning):
    spec_path = write_small_spec(tmp_path / "spec.yaml")
    regular = tmp_path / "notes.txt"
    regular.write_text("mine")
    foreign = tmp_path / "photos"
    foreign.mkdir()
    (foreign / "holiday.jpg").write_text("mine too")
    for output in (regular, regular / "results", foreign, tmp_path / "results" / ".."):
        assert main(["tune", str(spec_path), "-o", str(output)]) == 2, output
        assert _one_line(capsys.readouterr().err).startswith("tuner: error: -o"), output
    assert sorted(path.name for path in tmp_path.iterdir()) == ["notes.txt", "photos", "spec.yaml"]
    assert regular.read_text() == "mine"
    assert _tree(foreign) == {"holiday.jpg": "mine too"}


# -- a results directory holds exactly one run ---------------------------------------------------


def test_a_retune_leaves_nothing_of_an_older_run_even_when_infeasible(tmp_path, capsys, small_tuned):
    assert small_tuned.returncode == 0, small_tuned.stderr  # the small spec tuned (conftest: small_tuned)
    spec_path, directory = tmp_path / "small.yaml", tmp_path / "out"
    assert main(["check", str(spec_path), str(directory)]) == 0  # check.json: the export takes the gains
    assert main(["export", str(directory)]) == 0
    (directory / "schedule_verification.csv").write_text("an older run's schedule\n")  # as a scheduled run left it
    assert _written(directory) == {
        "check.json",
        "gains.yaml",
        "report",
        "figures.json",
        "sensitivity.csv",
        "sensitivity.md",
        "schedule.json",
        "schedule.csv",
        "schedule.h",
        "schedule.st",
        "schedule_verification.csv",
    }
    # a box of gains too small to steer: no gains meet the spec
    data = small_spec_data(max_iter=20)
    data["bounds"] = {key: [0.001, 0.002] for key in ("kp1", "ki1", "kp2", "ki2")} | {"tau_f_s": [5, 10]}
    infeasible = write_small_spec(tmp_path / "infeasible.yaml", data)
    assert main(["tune", str(infeasible), "-o", str(directory)]) == 1
    assert _written(directory) == {"gains.yaml", "report", "figures.json", "diagnosis.md"}
    assert "specs not met" in (directory / "diagnosis.md").read_text()
    assert yaml.safe_load((directory / "gains.yaml").read_text())["spec_sha256"] == spec_sha256(infeasible)
    capsys.readouterr()
    assert main(["check", str(infeasible), str(directory)]) == 1
    # and a feasible re-tune drops the diagnosis again
    assert main(["tune", str(spec_path), "-o", str(directory)]) == 0
    assert _written(directory) == {"gains.yaml", "report", "figures.json", "sensitivity.csv", "sensitivity.md"}


def test_an_os_error_on_output_is_exit_2_and_changes_nothing(tmp_path, capsys, monkeypatch, small_tuned):
    assert small_tuned.returncode == 0, small_tuned.stderr  # the small spec tuned (conftest: small_tuned)
    spec_path, directory = tmp_path / "small.yaml", tmp_path / "out"
    record_passed_check(directory)  # the export takes the gains
    before = _tree(directory)
    # export: a directory where schedule.csv goes
    (directory / "schedule.csv").unlink(missing_ok=True)
    capsys.readouterr()
    blocker = directory / "schedule.csv"
    blocker.mkdir()
    assert main(["export", str(directory)]) == 2
    assert "schedule.csv" in _one_line(capsys.readouterr().err)
    blocker.rmdir()
    assert _tree(directory) == before  # no schedule.json either: all or none
    # tune: the disk fills up during the swap

    def full(staging: Path, target: Path) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(atomic, "_swap_in", full)
    assert main(["tune", str(spec_path), "-o", str(directory)]) == 2
    assert "No space left on device" in _one_line(capsys.readouterr().err)
    assert _tree(directory) == before
    assert leftovers(directory) == []


# -- library warnings ------------------------------------------------------------------------------


def _warn_in_worker(text: str) -> int:
    warnings.warn(text, RuntimeWarning, stacklevel=1)
    return 1


def test_warnings_here_and_in_forked_workers_are_recorded_not_printed(capfd):
    with recorded_warnings() as caught:
        warnings.warn("Solution may be inaccurate.", UserWarning, stacklevel=1)
        with ProcessPoolExecutor(2, mp_context=get_context("fork"), initializer=end_with_parent) as pool:
            assert list(pool.map(_warn_in_worker, ["overflow in exp"] * 3)) == [1, 1, 1]
    printed = capfd.readouterr()
    assert "inaccurate" not in printed.err + printed.out and "overflow" not in printed.err + printed.out
    found = {(warning.category, warning.message): warning.count for warning in caught}
    assert found == {("UserWarning", "Solution may be inaccurate."): 1, ("RuntimeWarning", "overflow in exp"): 3}


def test_a_tune_records_its_warnings_in_gains_yaml(tmp_path, capfd, monkeypatch):
    real_tune = tuner.api.tuning.design_tune

    def tune_with_a_warning(spec, progress=None, **options):
        warnings.warn("Solution may be inaccurate. Try another solver.", UserWarning, stacklevel=1)
        return real_tune(spec, progress=progress, **options)

    monkeypatch.setattr(tuner.api.tuning, "design_tune", tune_with_a_warning)
    spec_path = write_small_spec(tmp_path / "spec.yaml")
    assert main(["tune", str(spec_path), "-o", str(tmp_path / "results")]) == 0
    printed = capfd.readouterr()
    assert "Try another solver" not in printed.out + printed.err
    assert "1 library warnings while tuning, recorded in gains.yaml" in printed.out
    recorded = yaml.safe_load((tmp_path / "results" / "gains.yaml").read_text())["warnings"]
    assert [(entry["category"], entry["message"], entry["count"]) for entry in recorded] == [
        ("UserWarning", "Solution may be inaccurate. Try another solver.", 1)
    ]
    assert main(["check", str(spec_path), str(tmp_path / "results")]) == 0  # the record is no obstacle to check


def test_a_failing_schedule_writes_its_diagnosis(tmp_path, monkeypatch, capsys):
    # a failing schedule exits 1 and keeps its diagnosis.md
    def failing_schedule(spec, scenarios, record, progress):
        gains = record.gains
        rows = tuple({"speed_kmh": speed, **gains} for speed in (12.0, 14.0))
        verdicts = (
            SpeedVerdict(12.0, True, NOMINAL, dict(gains), 0.7, 0.01, "max_sensitivity", ()),
            SpeedVerdict(13.0, False, NOMINAL, dict(gains), 9.1, -0.14, "lateral_peak", ("lateral_peak",)),
            SpeedVerdict(14.0, True, NOMINAL, dict(gains), 0.8, 0.02, "max_sensitivity", ()),
        )
        return scenarios, record, Schedule(rows=rows, verdicts=verdicts, added_kmh=(), design_between=4), []

    monkeypatch.setattr(tuner.design.pipeline, "refine_schedule", failing_schedule)
    data = small_spec_data()
    data["operating"]["schedule_step_kmh"] = 2
    spec_path = write_small_spec(tmp_path / "spec.yaml", data)
    directory = tmp_path / "results"
    assert main(["tune", str(spec_path), "-o", str(directory)]) == 1
    diagnosis = (directory / "diagnosis.md").read_text()
    assert "| 13 (nominal) | all | lateral_peak | -14.00 % |" in diagnosis
    assert "schedule_verification.csv" in _written(directory)

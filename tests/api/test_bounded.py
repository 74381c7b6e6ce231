"""A tune is bounded and ends with a complete results directory.

The default path, a schedule with the box's corners, is tuned end to end on a small
spec through the CLI; a time limit that is hit ends the run with the best verified
design so far, status ``time_limit``, exit 1 and every file of the directory written.
"""

from __future__ import annotations

import pytest
import yaml

from tests.helpers import run_tuner
from tests.helpers.small_spec import small_spec_data, write_small_spec

_FILES_OF_A_FAILED_RUN = ("gains.yaml", "run.json", "figures.json", "diagnosis.md", "report/index.html")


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

"""``tuner analyze`` and ``tuner check`` with ``track.speed_changes`` (issue 23): a row per
speed change, in the JSON too, and a speed change over the spec's limits fails the check.

The small spec (tests/small_spec.py) at 10 and 14 km/h on its one curve (R = 50 m,
20 deg), braking from 14 to 10 km/h through it; tuned once for the module.
"""

from __future__ import annotations

import json
import math

import pytest
from conftest import run_main, run_tuner
from small_spec import small_spec_data, write_small_spec

from tuner.check import speed_change as check_speed_change
from tuner.spec.speed_changes import Peaks

_CHANGE = {"curve": 0, "entry_speed_kmh": 14, "exit_speed_kmh": 10}


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    """(spec path, results directory) of the small spec with the braking run, tuned."""
    root = tmp_path_factory.mktemp("speed_check")
    data = small_spec_data()
    data["operating"]["speeds_kmh"] = [10, 14]
    data["track"]["speed_changes"] = [_CHANGE]
    spec = write_small_spec(root / "small.yaml", data)
    directory = root / "out"
    done = run_tuner("tune", str(spec), "-o", str(directory))
    assert done.returncode == 0, done.stderr
    return spec, directory


def test_analyze_shows_each_speed_change(tuned):
    spec, directory = tuned
    code, out, err = run_main("analyze", str(spec), "--gains", str(directory / "gains.yaml"), "--json")
    assert code == 0, err
    (row,) = json.loads(out)["speed_changes"]
    assert (row["curve"], row["entry_speed_kmh"], row["exit_speed_kmh"]) == (0, 14, 10)
    # braking: between the constant-speed runs at the entry and the exit speed
    assert row["exit_constant"]["lateral_peak_mm"] < row["lateral_peak_mm"] < row["entry_constant"]["lateral_peak_mm"]
    assert row["pass"]["lateral_peak"] is True
    code, out, err = run_main("analyze", str(spec), "--gains", str(directory / "gains.yaml"))
    assert code == 0, err
    assert "14 -> 10" in out and "every speed change (1) meets the spec's limits" in out


def test_check_evaluates_each_speed_change_and_gates_it(tuned, monkeypatch):
    spec, directory = tuned
    code, out, err = run_main("check", str(spec), str(directory), "--json")
    assert code == 0, err
    (row,) = json.loads(out)["speed_changes"]
    assert row["pass"] == {"lateral_peak": True, "stroke": True, "stroke_rate": True}
    _, analyzed, _ = run_main("analyze", str(spec), "--gains", str(directory / "gains.yaml"), "--json")
    # the design model's figure of the same run, within the 1% the two sides are held to
    assert row["lateral_peak_mm"] == pytest.approx(
        json.loads(analyzed)["speed_changes"][0]["lateral_peak_mm"], rel=0.01
    )
    # planted: the gate's speed-change run reads a lateral peak past the 8 mm allowance
    monkeypatch.setattr(check_speed_change, "simulate_speed_change", lambda *_, **__: Peaks(9.0, 1.0, 1.0))
    code, out, err = run_main("check", str(spec), str(directory))
    assert code == 1, out
    assert "9✗" in out and "speed changes not met: 1 of 1 (lateral_peak)" in out
    assert "a speed change through a curve does not meet the spec's limits" in out
    code, out, _ = run_main("check", str(spec), str(directory), "--json")
    document = json.loads(out)
    assert code == 1 and document["pass"] is False
    assert document["speed_changes"][0]["pass"]["lateral_peak"] is False
    assert math.isclose(document["speed_changes"][0]["lateral_peak_mm"], 9.0)

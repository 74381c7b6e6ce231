"""The gain schedule: the QP smoother, the dense verification, the committed schedule."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from tuner.export import interpolate_gains
from tuner.figures import evaluate
from tuner.schedule import _curvature_operator, breakpoint_speeds, smooth_schedule, verify_schedule
from tuner.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "specs" / "t2000.yaml"
GAINS = ROOT / "results" / "t2000" / "gains.yaml"


def test_breakpoints_cover_the_grid_every_step():
    # specs/t2000.yaml: speeds 6, 12, 18 km/h, schedule_step_kmh 2
    assert breakpoint_speeds(load_spec(SPEC)) == [6, 8, 10, 12, 14, 16, 18]


def test_smoothing_limits():
    # Closed forms of the QP: with no smoothing it returns the tuned values; with a
    # huge curvature weight the second differences vanish (a straight line in log-gain
    # per speed), and the bounds always hold.
    speeds = [6.0, 8.0, 10.0, 13.0, 18.0]
    rng = np.random.default_rng(3)
    tuned = rng.normal(0.0, 1.0, (5, 3))
    lower, upper = np.full(3, -1.5), np.full(3, 1.5)
    ones = np.ones(5)
    clipped = np.clip(tuned, lower, upper)
    assert np.allclose(smooth_schedule(speeds, tuned, ones, lower, upper, 0.0), clipped)
    straight = smooth_schedule(speeds, tuned, ones, lower, upper, 1e6)
    assert np.max(np.abs(_curvature_operator(speeds) @ straight)) < 1e-3
    assert np.all(straight >= lower - 1e-9) and np.all(straight <= upper + 1e-9)
    # with no bound active, that line is the least-squares line through the tuned points
    inside = np.clip(tuned, -0.5, 0.5)
    line = smooth_schedule(speeds, inside, ones, lower, upper, 1e6)
    for column in range(3):
        slope, intercept = np.polyfit(speeds, inside[:, column], 1)
        assert np.allclose(line[:, column], slope * np.array(speeds) + intercept, atol=1e-3)
    # a pinned breakpoint (large fidelity weight) stays put while the others move
    pinned = smooth_schedule(speeds, inside, np.array([1, 1, 1e4, 1, 1.0]), lower, upper, 10.0)
    assert np.allclose(pinned[2], inside[2], atol=1e-2)


def test_committed_schedule_meets_every_spec_between_breakpoints():
    # Issue 4: the interpolated gains verified by the figures code at every breakpoint
    # and 4 speeds between each pair; recomputed here from the committed rows.
    spec = load_spec(SPEC)
    record = yaml.safe_load(GAINS.read_text())
    rows = tuple(record["schedule"])
    verdicts = verify_schedule(spec, rows)
    assert len(verdicts) == 5 * (len(rows) - 1) + 1
    assert all(verdict.passed for verdict in verdicts), [v.speed_kmh for v in verdicts if not v.passed]
    # the dense grid's worst lateral peak is the one the gains file records
    worst = max(verdict.lateral_peak_mm for verdict in verdicts)
    assert abs(worst - record["schedule_record"]["worst_lateral_peak_mm"]) < 1e-6
    # between breakpoints the controller's interpolation is what was verified
    middle = 0.5 * (rows[0]["speed_kmh"] + rows[1]["speed_kmh"])
    expected = interpolate_gains(rows, middle)
    point = evaluate(spec, expected, [middle])
    assert point.passed


def test_a_schedule_that_breaks_a_spec_between_breakpoints_is_reported():
    # Two breakpoints whose interpolation leaves the stable region: the committed gains
    # at 6 km/h and a copy with kp2 ten times larger at 18 km/h (unstable there, tuner
    # analyze). Every failing speed is named, none is hidden.
    spec = load_spec(SPEC)
    gains = yaml.safe_load(GAINS.read_text())["gains"]
    rows = ({"speed_kmh": 6.0, **gains}, {"speed_kmh": 18.0, **dict(gains, kp2=gains["kp2"] * 10)})
    verdicts = verify_schedule(spec, rows)
    assert verdicts[0].passed
    assert not verdicts[-1].passed and "stable" in verdicts[-1].failing
    assert any(not verdict.passed and not verdict.breakpoint for verdict in verdicts)

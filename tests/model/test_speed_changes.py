"""Speed changes through a curve: ``track.speed_changes``, the design model's
run (:mod:`tuner.model.speed_change`) and the gate's (:mod:`tuner.gate.speed_change`).

The two runs share no code: the design steps the CasADi loop period by period with
the plant discretised exactly at each period's speed, the gate integrates the
continuous plant by RK4 with the speed at its half steps. t2000's braking scenario
(18 -> 6 km/h through the 20 m curve, results/t2000's schedule) must agree to 1%; a
profile with equal entry and exit speeds must be each side's own constant-speed run.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
import yaml

from tests.helpers import ROOT, T2000_GAINS, refused, variant, write_spec_variant
from tuner.gate import speed_change as check_speed_change
from tuner.gate import track as check_track
from tuner.gate.points import SUBSTEPS
from tuner.gate.simulate import simulate_run
from tuner.gate.track import SpeedChangePath
from tuner.model import speed_change as model_speed_change
from tuner.model import track as model_track
from tuner.model.evaluate import gain_vector, run_outputs, scenario_inputs
from tuner.model.loop import loop_model, plant_vector
from tuner.model.track import build_scenario, build_speed_change, speed_profile
from tuner.results.gains import read_gains_file
from tuner.results.interpolation import interpolate
from tuner.spec.schema import SpeedChange, load_spec

_GAINS = T2000_GAINS  # frozen (tests/data/README.md)
_SERIES_SCHEDULE = ROOT / "tests" / "data" / "t2000_series_schedule.yaml"  # results/t2000 at 23f812d (series)
_BRAKING = SpeedChange(curve=0, entry_speed_kmh=18, exit_speed_kmh=6)  # the 20 m, 37 deg curve of t2000


@pytest.fixture(scope="module")
def t2000(tmp_path_factory):
    """specs/t2000.yaml with the braking scenario (a copy: the committed spec stays as tuned)."""
    path = tmp_path_factory.mktemp("speed") / "braking.yaml"
    change = {"curve": 0, "entry_speed_kmh": 18, "exit_speed_kmh": 6}
    return load_spec(write_spec_variant(path, {"track.speed_changes": [change]}))


@pytest.fixture(scope="module")
def schedule(t2000):
    return list(read_gains_file(_GAINS, t2000.controller.structure).schedule)


def test_the_profile_brakes_uniformly_through_the_curve(t2000):
    profile = speed_profile(t2000, _BRAKING)
    length_m = 20 * math.radians(37)  # R alpha, no transitions
    # uniform deceleration over the curve: time = length over the mean speed, v^2 - u^2 = 2 a s
    assert profile.change_s == pytest.approx(length_m / ((5 + 5 / 3) / 2), rel=1e-12)
    assert profile.acceleration_m_s2 == pytest.approx(((5 / 3) ** 2 - 5**2) / (2 * length_m), rel=1e-12)
    leave_s = t2000.track.lead_s + profile.change_s
    assert profile.distance_m(np.array([t2000.track.lead_s, leave_s])) == pytest.approx([0.0, length_m], abs=1e-12)
    # the gate's path is the same motion by another formula (mean speed times time)
    path = SpeedChangePath(t2000, _BRAKING)
    times = np.linspace(0.0, path.duration_s, 2001)
    assert np.max(np.abs(path.distance_m(times) - profile.distance_m(times))) < 1e-12
    assert np.max(np.abs(path.speed_m_s(times) - (profile.entry_m_s + profile.fraction(times) * -10 / 3))) < 1e-12


def test_model_equal_speeds_are_the_constant_speed_run(t2000, schedule):
    # 13 km/h lies between breakpoints: the gains are interpolated, every period the same
    change = SpeedChange(curve=1, entry_speed_kmh=13, exit_speed_kmh=13)
    outputs = model_speed_change.speed_change_outputs(t2000, schedule, build_speed_change(t2000, change))
    model = loop_model(t2000.controller)
    constant = run_outputs(
        model,
        gain_vector(model, interpolate(schedule, 13)),
        plant_vector(0.023, 0.36, 0.78, 13 / 3.6),  # t2000.yaml's tau, D, L
        scenario_inputs(build_scenario(t2000, 13, t2000.track.curves[1])),
    )
    assert outputs.shape == constant.shape
    scale = np.max(np.abs(constant), axis=1, keepdims=True)
    assert np.max(np.abs(outputs - constant) / scale) < 1e-9


def test_check_equal_speeds_are_its_constant_speed_run(t2000, schedule):
    change = SpeedChange(curve=1, entry_speed_kmh=13, exit_speed_kmh=13)
    peaks = check_speed_change.simulate_speed_change(t2000, schedule, change, substeps=SUBSTEPS)
    gains = check_speed_change.scheduled_gains(schedule, 13)
    constant = simulate_run(t2000, gains, 13, t2000.track.curves[1], substeps=SUBSTEPS)
    assert peaks.lateral_mm == pytest.approx(constant.lateral_peak_mm, rel=1e-9)
    assert peaks.stroke_mm == pytest.approx(constant.stroke_peak_mm, rel=1e-9)
    assert peaks.stroke_rate_mm_s == pytest.approx(constant.stroke_rate_peak_mm_s, rel=1e-9)


def test_braking_through_t2000s_tightest_curve_agrees_between_model_and_check(t2000, schedule):
    design = model_speed_change.speed_change_figures(t2000, schedule, _BRAKING)
    gate = check_speed_change.speed_change_figures(t2000, schedule, _BRAKING, substeps=SUBSTEPS)
    # the bar: a second, independent computation of the lateral peak within 1%
    assert gate.run.lateral_mm == pytest.approx(design.run.lateral_mm, rel=0.01)
    assert gate.run.stroke_mm == pytest.approx(design.run.stroke_mm, rel=0.01)
    assert gate.run.stroke_rate_mm_s == pytest.approx(design.run.stroke_rate_mm_s, rel=0.01)
    for side in (design, gate):
        # braking leaves the curve slower than it entered: the peak lies between the
        # constant-speed runs' (measured on results/t2000, the cascade: 3.584 mm against
        # 4.784 at 18 and 1.404 at 6 km/h; docs/model.md's table)
        assert side.exit.lateral_mm < side.run.lateral_mm < side.entry.lateral_mm
        assert side.passed and side.checks["lateral_peak"]
    # the constant-speed runs at entry and exit are the schedule's own figures
    assert design.entry.lateral_mm == pytest.approx(4.784340586471779, rel=1e-9)  # results/t2000 objective_value


def test_accelerating_into_t2000s_fastest_speed_agrees_and_exceeds_the_constant_runs(t2000, schedule):
    accelerating = SpeedChange(curve=0, entry_speed_kmh=12, exit_speed_kmh=18)
    # A series schedule of t2000 (tests/data): there the
    # accelerating run is above both constant-speed runs, so constant-speed figures alone
    # do not certify a speed change. Measured: 2.884 mm against 2.864 at a constant
    # 18 km/h, on both sides (docs/model.md, specs/t2000.yaml's comment).
    series = variant(t2000, controller={"topology": "series"})
    series_schedule = yaml.safe_load(_SERIES_SCHEDULE.read_text(encoding="utf-8"))["schedule"]
    design = model_speed_change.speed_change_figures(series, series_schedule, accelerating)
    gate = check_speed_change.speed_change_figures(series, series_schedule, accelerating, substeps=SUBSTEPS)
    assert gate.run.lateral_mm == pytest.approx(design.run.lateral_mm, rel=0.01)
    for side in (design, gate):
        assert side.run.lateral_mm > max(side.entry.lateral_mm, side.exit.lateral_mm)
    assert design.run.lateral_mm == pytest.approx(2.884, abs=5e-4)
    # results/t2000 (the cascade): the two sides agree too, and the run stays just under
    # the constant 18 km/h run (docs/model.md's table: 4.7839 against 4.7843 mm; the
    # gate 4.7832)
    design = model_speed_change.speed_change_figures(t2000, schedule, accelerating)
    gate = check_speed_change.speed_change_figures(t2000, schedule, accelerating, substeps=SUBSTEPS)
    assert gate.run.lateral_mm == pytest.approx(design.run.lateral_mm, rel=0.01)
    assert (round(design.run.lateral_mm, 4), round(design.exit.lateral_mm, 4)) == (4.7839, 4.7843)
    assert round(gate.run.lateral_mm, 4) == 4.7832


def test_a_planted_speed_error_is_told_apart(t2000, schedule, monkeypatch):
    """The plant held at the entry speed through the braking (the speed never reaching
    the plant) moves the lateral peak by more than the 1% the two sides agree to."""
    design = model_speed_change.speed_change_figures(t2000, schedule, _BRAKING)
    original = model_speed_change.build_speed_change

    def frozen_plant(spec, change):
        scenario = original(spec, change)
        held = np.full_like(scenario.speed_m_s, scenario.speed_m_s[0])
        return type(scenario)(**{**scenario.__dict__, "speed_m_s": held, "mean_speed_m_s": held[:-1]})

    monkeypatch.setattr(model_speed_change, "build_speed_change", frozen_plant)
    planted = model_speed_change.speed_change_figures(t2000, schedule, _BRAKING)
    assert abs(planted.run.lateral_mm / design.run.lateral_mm - 1) > 0.05


@pytest.mark.parametrize(
    ("entry", "field"),
    [
        ({"curve": 3, "entry_speed_kmh": 18, "exit_speed_kmh": 6}, "track.speed_changes[0].curve"),
        ({"curve": 0, "entry_speed_kmh": 20, "exit_speed_kmh": 6}, "track.speed_changes[0].entry_speed_kmh"),
        ({"curve": 0, "entry_speed_kmh": 12, "exit_speed_kmh": 4}, "track.speed_changes[0].exit_speed_kmh"),
        ({"curve": 0, "entry_speed_kmh": -1, "exit_speed_kmh": 6}, "track.speed_changes[0].entry_speed_kmh"),
        ({"curve": 0, "entry_speed_kmh": 12}, "track.speed_changes[0].exit_speed_kmh"),
        ({"curve": 0, "entry_speed_kmh": 12, "exit_speed": 6}, "track.speed_changes[0].exit_speed"),
        ({"curve": "0", "entry_speed_kmh": 12, "exit_speed_kmh": 6}, "track.speed_changes[0].curve"),
    ],
)
def test_bad_speed_changes_are_refused_naming_the_field(tmp_path, entry, field):
    path = write_spec_variant(tmp_path / "bad.yaml", {"track.speed_changes": [entry]})
    refused(["analyze", str(path)], field)


def test_a_route_spec_takes_no_speed_changes(tmp_path):
    change = {"curve": 0, "entry_speed_kmh": 12, "exit_speed_kmh": 6}
    changes = {"track.curves": None, "track.route_file": "route.csv", "track.speed_changes": [change]}
    path = write_spec_variant(tmp_path / "route.yaml", changes)
    refused(["analyze", str(path)], "track.speed_changes")


def test_the_gates_speed_change_loads_neither_casadi_nor_the_design_model():
    # the gate's run is a second implementation (tests/gate/test_gate.py holds the rest of the gate so)
    code = "import json, sys, tuner.gate.speed_change; print(json.dumps(sorted(sys.modules)))"
    environment = dict(os.environ, PYTHONPATH=str(ROOT))
    completed = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=environment)
    assert completed.returncode == 0, completed.stderr
    loaded = set(json.loads(completed.stdout))
    assert "tuner.gate.speed_change" in loaded
    assert not {name for name in loaded if name == "casadi" or name.startswith(("tuner.model", "tuner.design"))}


@pytest.mark.parametrize("disturbance", ["exact", "quadratic", "quadratic_unbounded"])
def test_beta_in_distance_is_beta_in_time_at_a_constant_speed(t2000, disturbance):
    spec = t2000.model_copy(update={"track": t2000.track.model_copy(update={"disturbance": disturbance})})
    curve, speed_kmh = spec.track.curves[0], 12.0
    times = np.linspace(0.0, model_track.run_duration_s(spec, speed_kmh, curve), 3001)
    distance = speed_kmh / 3.6 * (times - spec.track.lead_s)
    in_time = model_track.beta_of_time(spec, speed_kmh, curve, times)
    # s = V t turns eqs. 3-8 in time into the same angles in distance, on both sides
    assert np.max(np.abs(model_track.beta_of_distance(spec, curve, distance) - in_time)) < 1e-12
    assert np.max(np.abs(check_track.beta_of_distance(spec, curve, distance) - in_time)) < 1e-9

"""The lower bound on the lateral peak (tuner/design/feasibility.py) and the tune's early stops.

The bound is held to its closed form on the paper's quadratic entry (eq. 4), and to the
design model itself: no gains simulated, however high, reach a lateral peak below it
(the dead time's share for any gains; the whole bound for gains that keep the stroke and
rate limits), nor does a tuned design. A spec whose allowance is inside the bound stops
before optimising, naming the bound; a spec the local solver cannot meet from any start
stops after the breakpoints alone, saying it is not a proof.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.helpers import ROOT, run_tuner, write_spec_variant
from tuner.core.units import kmh_to_m_s
from tuner.design.feasibility import BOUND, EVERY_START, bound_infeasibility, lateral_lower_bound_m
from tuner.design.pipeline import _alone, _every_start_failed
from tuner.design.result import StartRecord
from tuner.model.evaluate import design_plant, gain_vector, run_outputs, scenario_inputs
from tuner.model.loop import loop_model
from tuner.model.track import build_scenario
from tuner.spec.schema import Curve, load_spec

SPECS = ROOT / "benchmarks" / "specs"
FPII = ROOT / "tests" / "data" / "sensitivity"


def _variant(tmp_path: Path, changes: dict, name: str = "variant") -> Path:
    data = yaml.safe_load((SPECS / "feasibility_one_8mm.yaml").read_text())
    return write_spec_variant(tmp_path / f"{name}.yaml", {"name": name, **changes}, data)


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_the_bound_is_the_dead_times_reading_on_the_quadratic_entry(tmp_path, delay):
    # eq. 4: beta = c t^2, c = V^2 / (2 P R), from the curve's start on sample k = lead / Ts.
    # The first sample to see it is one period later; the stroke moves d periods after
    # that, at n = 1 + d periods: y_n = D c (n Ts)^2 + V Ts sum_j<n c Ts^2 (j^2 + (j+1)^2) / 2.
    spec = load_spec(_variant(tmp_path, {"track.disturbance": "quadratic", "controller.delay_samples": delay}))
    speed, radius = 20.0, 20.0
    bound_m, dead_time_s, share_m = lateral_lower_bound_m(spec, speed, Curve(radius_m=radius, angle_deg=37))
    ts, n = spec.controller.sample_time_s, 1 + delay
    speed_m_s = kmh_to_m_s(speed)
    c = speed_m_s**2 / (2 * spec.vehicle.wheelbase_m * radius)
    integral = ts * sum(c * ts**2 * (j**2 + (j + 1) ** 2) / 2 for j in range(n))
    closed = spec.vehicle.sensor_offset_m * c * (n * ts) ** 2 + speed_m_s * integral
    assert bound_m == pytest.approx(closed, rel=1e-9) and share_m == bound_m  # the limits leave room after
    assert dead_time_s == pytest.approx(n * ts, abs=1e-12)
    if delay == 1:  # 20 ms at 20 km/h on R = 20 m: D beta = 0.0171 mm, V B = 0.0020 mm
        assert 1e3 * bound_m == pytest.approx(0.01909, abs=5e-5)


def _peaks(spec, speed: float, curve: Curve, gains: dict[str, float]) -> tuple[float, float, float]:
    model = loop_model(spec.controller)
    scenario = build_scenario(spec, speed, curve)
    outputs = run_outputs(model, gain_vector(model, gains), design_plant(spec, speed), scenario_inputs(scenario))
    with np.errstate(invalid="ignore", over="ignore"):
        peaks = [float(np.max(np.abs(row))) for row in outputs]
    return tuple(math.inf if not math.isfinite(value) else value for value in peaks)  # type: ignore[return-value]


@pytest.mark.parametrize(
    "controller",
    [
        {"controller.structure": "F-PII", "controller.topology": "series"},
        {"controller.structure": "F-PII", "controller.topology": "cascade"},
        {
            "controller.structure": "F-PII",
            "controller.topology": "cascade",
            "controller.feedforward": "reference",
        },
        {"controller.structure": "PII", "controller.topology": "series", "controller.gains": None, "bounds": None},
        {"controller.structure": "F-PI", "controller.topology": "series", "controller.gains": None, "bounds": None},
    ],
    ids=["F-PII series", "F-PII cascade", "F-PII cascade reference", "PII series", "F-PI series"],
)
def test_no_simulated_gains_go_below_the_bound(tmp_path, controller):
    # A tight rate limit (60 mm/s, below L V / R = 217 mm/s at 20 km/h on R = 20 m) so that
    # the limits part of the bound counts too; log-uniform gains over six decades, and both
    # ends of them. Any gains: the peak is at least the dead time's share; gains that
    # keep the stroke and the rate: at least the whole bound.
    spec = load_spec(_variant(tmp_path, {**controller, "actuator.stroke_rate_limit_mm_s": 60}))
    curve, speed = Curve(radius_m=20, angle_deg=37), 20.0
    bound_m, _, share_m = lateral_lower_bound_m(spec, speed, curve)
    assert 1e3 * bound_m > 1.0  # the rate limit sets it: far above the dead time's 0.019 mm
    generator = np.random.default_rng(7)
    keys = spec.controller.gain_keys
    slowest = {key: 10.0 if key == "tau_f_s" else 1e-3 for key in keys}
    trials = [{key: 1e3 for key in keys}, slowest]
    trials += [{key: 10 ** generator.uniform(-3, 3) for key in keys} for _ in range(40)]
    held = 0
    for gains in trials:
        if "tau_f_s" in gains:
            gains["tau_f_s"] = min(max(gains["tau_f_s"], 0.05), 10.0)
        lateral, stroke, rate = _peaks(spec, speed, curve, gains)
        assert lateral >= share_m * (1 - 1e-12)
        if stroke <= spec.actuator.stroke_limit_mm / 1e3 and rate <= spec.actuator.stroke_rate_limit_mm_s / 1e3:
            held += 1
            assert lateral >= bound_m * (1 - 1e-12)
    assert held >= 1  # the whole bound was tested on gains inside the limits


def test_a_tuned_design_stays_above_the_bound():
    spec = load_spec(FPII / "fpii.yaml")
    gains = yaml.safe_load((FPII / "fpii_gains.yaml").read_text())["gains"]
    for speed in spec.operating.speeds_kmh:
        for curve in spec.track.curves:
            bound_m, _, _ = lateral_lower_bound_m(spec, speed, curve)
            lateral, _, _ = _peaks(spec, speed, curve, gains)
            assert 0 < bound_m <= lateral
    assert bound_infeasibility(spec) is None  # the 8 mm spec is not stopped


def test_an_allowance_inside_the_bound_stops_before_optimising(tmp_path):
    # 8 periods of delay: the stroke moves 90 ms after the curve begins, when the reading at
    # 20 km/h on R = 20 m is already 0.507 mm, above the 0.3 mm allowance
    data = yaml.safe_load((SPECS / "feasibility_one_0_3mm.yaml").read_text())
    path = write_spec_variant(tmp_path / "late.yaml", {"name": "late", "controller.delay_samples": 8}, data)
    proved = bound_infeasibility(load_spec(path))
    assert proved is not None and proved.kind == BOUND
    assert [(need.speed_kmh, need.radius_m) for need in proved.needs] == [(20.0, 20.0)]
    output = tmp_path / "out"
    completed = run_tuner("tune", str(path), "-o", str(output), cwd=tmp_path)
    assert completed.returncode == 1, completed.stdout + completed.stderr
    assert "infeasible: proved by the lower bound on the lateral peak" in completed.stdout
    diagnosis = (output / "diagnosis.md").read_text()
    assert "**Proof: a lower bound.**" in diagnosis
    assert "| 20 | 20 | 0.5074 | 0.3 | 90 | 0.5074 | none |" in diagnosis
    record = yaml.safe_load((output / "gains.yaml").read_text())
    assert record["solver"]["status"] == "infeasible" and record["solver"]["iterations"] == 0


def _record(name: str, passed: bool, status: str = "Solve_Succeeded", violation: float = 0.5) -> StartRecord:
    return StartRecord(name, ({"kp": 1.0, "ki": violation},), 1.0, violation, passed, 10, status)


def test_every_start_failed_is_a_breakpoint_whose_starts_all_failed():
    chain = [
        _record("20 km/h alone from convex", False, violation=3.6),
        _record("20 km/h alone from spec", False, violation=3.8),
        _record("14 km/h alone from neighbour", False),
        _record("14 km/h alone from convex", True),
    ]
    found = _every_start_failed(_alone([14.0, 20.0], chain))
    assert found is not None and found.kind == EVERY_START
    assert [trial.where for trial in found.trials] == ["20 km/h alone"]
    assert found.trials[0].least_violation == 3.6 and found.trials[0].gains["ki"] == 3.6  # the least-violating
    assert "not a proof" in found.summary()
    assert _every_start_failed(_alone([14.0], chain)) is None  # 14 km/h alone was met from one start
    cut = [*chain[:1], _record("20 km/h alone from spec", False, "Maximum_WallTime_Exceeded")]
    assert _every_start_failed(_alone([20.0], cut)) is None  # cut by the time limit: nothing shown


def test_a_schedule_no_breakpoint_alone_can_meet_stops_after_the_breakpoints(tmp_path):
    # Two breakpoints (20 and 14 km/h), one curve: 0.3 mm is out of reach from every start
    path = _variant(
        tmp_path,
        {
            "specs.lateral_peak_mm": 0.3,
            "operating.speeds_kmh": [14, 20],
            "operating.schedule_step_kmh": 6,
            "track.curves": [{"radius_m": 20, "angle_deg": 37}],
        },
        "unreachable",
    )
    from tuner.api.tuning import tune

    design = tune(path)
    result = design.result
    assert not design.met and result.infeasibility is not None and result.infeasibility.kind == EVERY_START
    assert result.status.outcome.value == "infeasible" and result.gate is None  # the later stages did not run
    assert {trial.speed_kmh for trial in result.infeasibility.trials} == {14.0, 20.0}
    assert all(not found.feasible for found in design.diagnosis)  # the chain's own answers, by breakpoint
    assert any(reason.startswith("infeasible from every start") for reason in design.reasons)

"""A design the tune calls met is one ``tuner check`` passes (tuner/design/gate_models.py).

The gate judges a design on its harsh model and the box's corners: the nonlinear sensor,
the spec's sensor noise with its seed and the exported controller's limits with their
anti-windup. The tune designs what those limits would cut (the NLP's rows on the noisy
runs and on the command's change per period, tuner/design/problem.py) and verifies the
gate's models with the design's own code before it calls a design met. Each test runs
the real commands on small specs (tests/helpers/small_spec.py): one or two speeds, one curve,
one gain set.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from tests.helpers import run_tuner
from tests.helpers.small_spec import LINEAR_DESIGN, noisy_spec_data, small_spec_data, write_small_spec
from tuner.design.gate_models import GateModel, verify_gate_models
from tuner.gate.points import check_models, check_point
from tuner.model.scenarios import PlantModel
from tuner.spec.schema import load_spec


def _tune_then_check(tmp_path, data: dict) -> tuple[int, str, int, str]:
    """``tuner tune`` then ``tuner check`` of ``data``: (tune's exit, its output, check's exit, its output)."""
    spec = write_small_spec(tmp_path / f"{data['name']}.yaml", data)
    out = tmp_path / "out"
    tune = run_tuner("tune", str(spec), "-o", str(out))
    assert tune.returncode in (0, 1), tune.stderr
    check = run_tuner("check", str(spec), str(out))
    assert check.returncode in (0, 1), check.stderr
    return tune.returncode, tune.stdout, check.returncode, check.stdout


def test_the_gates_models_fail_a_design_the_limits_cut(tmp_path):
    """The design the NLP finds without the harsh rows (met on the clean runs): the gate's
    harsh model cuts its command every period, and the tune's own verification of the
    gate's models says so, naming the model, the spec and where."""
    spec = load_spec(write_small_spec(tmp_path / "noisy.yaml", noisy_spec_data()))
    harsh = check_models(spec)[1]
    for speed in (10.0, 14.0):
        [point] = check_point(spec, harsh, LINEAR_DESIGN, speed)
        assert "stroke_rate" in point.failing and "stroke_rate" in point.cut  # the gate: -136% cut
    verification = verify_gate_models(spec, [{"speed_kmh": 14.0, **LINEAR_DESIGN}])
    assert not verification.passed
    [line] = [line for line in verification.failures() if line.startswith("the gate's harsh model: stroke_rate")]
    assert "fails at 12 of 12 points" in line and "the limit cut a command asking" in line
    harsh_points = [point for point in verification.points if point.model == GateModel("harsh")]
    assert all("stroke_rate" in point.cut for point in harsh_points)
    corners = {point.model.plant for point in verification.points if point.model.name == "perturbed"}
    assert corners == {PlantModel(tau_scale=0.9), PlantModel(tau_scale=1.1)}


@pytest.mark.long
def test_noise_and_the_rate_limit_cut_the_command_yet_met_means_the_check_passes(tmp_path):
    """The noisy spec: at Ts = 5 ms the rate limit is 1.75 mm a period, and 0.2 mm of noise
    through an aggressive controller moves the command by more. The tune designs around it
    (met, and the check passes) or says not met naming the harsh model; never met with a
    failing check."""
    tuned, output, checked, report = _tune_then_check(tmp_path, noisy_spec_data())
    if tuned == 0:
        assert checked == 0, report
        assert "the gate's models (nominal, harsh, 2 box corners" in output and "every spec holds" in output
    else:
        assert "the gate's harsh model" in output or "the gate's perturbed" in output, output
    record = yaml.safe_load((tmp_path / "out" / "gains.yaml").read_text())
    if tuned == 0:
        assert record["gate_models"]["passed"] is True and record["stability"]["decays_within_limit"] is True


def _seeded_specs(count: int) -> list[dict]:
    """Small specs drawn from a fixed seed: the sensor noise (0.05 to 0.3 mm), the rate limit
    (250 to 450 mm/s), the sample time (5 or 10 ms) and a tau box about 1."""
    rng = np.random.default_rng(34)
    specs = []
    for index in range(count):
        data = copy.deepcopy(small_spec_data())
        data["name"] = f"seeded-{index}"
        data["controller"]["sample_time_s"] = float(rng.choice([0.005, 0.01]))
        data["actuator"]["stroke_rate_limit_mm_s"] = round(float(rng.uniform(250, 450)), 1)
        data["robustness"] = {
            "tau_scale": [round(1 - float(rng.uniform(0, 0.2)), 3), round(1 + float(rng.uniform(0, 0.2)), 3)],
            "speed_scale": [1.0, 1.0],
            "sensor_noise_mm": round(float(rng.uniform(0.05, 0.3)), 3),
            "samples": 4,
        }
        specs.append(data)
    return specs


@pytest.mark.long
@pytest.mark.parametrize("data", _seeded_specs(3), ids=lambda data: data["name"])
def test_whenever_the_tune_says_met_the_check_passes(tmp_path, data):
    tuned, output, checked, report = _tune_then_check(tmp_path, data)
    if tuned == 0:
        assert checked == 0, report
    else:  # not met: the verdict says why, and a failing gate model is named when one fails
        record = yaml.safe_load((tmp_path / "out" / "gains.yaml").read_text())
        assert record["verdict"] == "not_met" and record["verdict_reasons"], output
        for line in record["gate_models"]["failures"]:
            assert line in record["verdict_reasons"]

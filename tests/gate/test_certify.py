"""The box certificate of ``tuner check``: no tolerance beyond the measured
agreement of the two implementations, a search over the scheduled speed as well as the
plant's scales, seeded from the design path's recorded worst points, and stability
graded by the spectral radius of the gate's own closed loop."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import tuner.gate.certify as certify
from tests.helpers import T2000_GAINS, T2000_SPEC
from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.gate.certify import BoxPoint, Certificate, search_seeds
from tuner.gate.findings import Agreement, measured_agreement
from tuner.gate.gate import check_model
from tuner.gate.linear import closed_loop_radius
from tuner.gate.points import CheckModel
from tuner.model.evaluate import evaluate
from tuner.results.figures_file import evaluation_json
from tuner.results.gains import GainsRecord, read_gains_file
from tuner.spec.schema import load_spec

ROOT = Path(__file__).resolve().parents[2]
# tests/gate/test_gate.py's gains, tuned by `tuner tune` on tests/helpers/small_spec.py's spec
_GAINS = {"kp1": 2.922938798, "ki1": 9.885332843, "kp2": 0.693481796, "ki2": 14.85922887, "tau_f_s": 0.05}


def _point(spec: str, margin: float, found_by: str = "search") -> BoxPoint:
    return BoxPoint(spec, margin, 12.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0, None, found_by)


def test_the_certificate_tolerates_only_the_measured_agreement():
    # a fixed tolerance of 1e-3 would pass Ms at -0.1%; the tolerance is what was
    # measured for that spec, and zero without a measurement
    missed = (_point("max_sensitivity", -5e-4),)
    assert not Certificate(missed, 1, 0, (), "").held
    assert not Certificate(missed, 1, 0, (), "", Agreement({"max_sensitivity": 4e-4}, 9)).held
    measured = Certificate(missed, 1, 0, (), "", Agreement({"max_sensitivity": 6e-4}, 9))
    assert measured.held and measured.tolerance("noise_gain") == 0.0
    stated = json.loads(json.dumps(measured.as_dict()))["agreement"]
    assert stated == {"points": 9, "margins": {"max_sensitivity": 6e-4}}
    # stability: 1 - spectral radius, held strictly, whatever the agreement
    tolerant = Agreement({"stable": 1.0}, 9)
    assert not Certificate((_point("stable", 0.0),), 1, 0, (), "", tolerant).held
    assert Certificate((_point("stable", 5e-6),), 1, 0, (), "").held


def test_the_agreement_is_measured_between_the_design_and_the_gate(tmp_path):
    spec = load_spec(write_small_spec(tmp_path / "small.yaml"))
    record = GainsRecord(dict(_GAINS))
    evaluation = evaluate(spec, _GAINS)  # the design model (tuner.model.evaluate) at the grid's one point
    figures = tmp_path / "figures.json"
    figures.write_text(evaluation_json(evaluation, {"gains": _GAINS}, [_GAINS] * len(evaluation.points)))
    nominal = check_model(spec, CheckModel("nominal"), record)
    agreement = measured_agreement(figures, nominal, record, spec)
    assert agreement.points == 1
    assert set(agreement.margins) >= {"lateral_peak", "stroke", "max_sensitivity", "noise_gain", "stable"}
    # docs/results.md: the figures agree within 1%; measured, they differ by something
    assert all(0 <= value < 0.01 for value in agreement.margins.values()), agreement
    assert agreement.margins["lateral_peak"] > 0
    assert agreement.margins["stable"] < 1e-9  # both implementations' poles (tests/gate/test_check.py)
    # nothing to compare: nothing tolerated
    assert measured_agreement(tmp_path / "missing.json", nominal, record, spec) == Agreement({}, 0)


def _t2000_seeds():
    spec = load_spec(T2000_SPEC)
    record = read_gains_file(T2000_GAINS, spec.controller.structure)
    sampled = {name: _point(name, 0.5, "sample") for name in spec.robustness.gated_specs}
    return spec, search_seeds(spec, record, sampled)


def test_the_searches_start_from_the_design_paths_recorded_worst_points():
    spec, seeds = _t2000_seeds()
    # results/t2000/gains.yaml, robustness.worst: Ms 1.789 at 18 km/h, tau x1.3, speed x1.1
    design = [seed for seed in seeds if seed.found_by == "design"]
    assert {seed.spec for seed in design} == {"max_sensitivity", "stroke", "lateral_peak", "noise_gain"}
    ms = next(seed for seed in design if seed.spec == "max_sensitivity")
    assert (ms.speed_kmh, ms.tau_scale, ms.speed_scale, ms.radius_m) == (18.0, 1.3, 1.1, None)
    assert {seed.spec for seed in seeds if seed.found_by == "sample"} == set(spec.robustness.gated_specs)


def test_the_search_moves_the_scheduled_speed_too(monkeypatch):
    # a synthetic margin, smallest at 9 km/h and tau x1.3, well away from the seed; on
    # t2000's box with the measured beta exact (the margin does not depend on it)
    t2000 = load_spec(T2000_SPEC)
    box = t2000.robustness.model_copy(update={"beta_scale": (1.0, 1.0), "beta_delay_s": (0.0, 0.0)})
    spec = t2000.model_copy(update={"robustness": box})
    record = read_gains_file(T2000_GAINS, spec.controller.structure)

    def margins(spec, record, speed, tau, speed_scale, lever, offset, beta_scale, beta_delay_s, curve_radius=None):
        return {"max_sensitivity": (0.1 + ((speed - 9.0) / 12) ** 2 + (tau - 1.3) ** 2, None)}

    monkeypatch.setattr(certify, "_margins", margins)
    start = BoxPoint("max_sensitivity", 0.5, 15.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0, None, "sample")
    found, evaluations = certify._search_task(spec, record, start)
    assert found.found_by == "search" and 0 < evaluations <= 8 * 3  # speed, tau and speed scale
    assert found.speed_kmh < 12.0 and found.tau_scale > 1.15 and found.margin < 0.11


def test_stability_is_graded_by_the_gates_spectral_radius(tmp_path):
    data = small_spec_data()
    data["robustness"] = {"tau_scale": [0.7, 1.3], "gated_specs": ["stable"], "samples": 1}
    spec = load_spec(write_small_spec(tmp_path / "boxed.yaml", data))
    found = certify._margins(spec, GainsRecord(dict(_GAINS)), 12.0, 1.3, 1.0, 1.0, 1.0, 1.0, 0.0)
    radius = closed_loop_radius(spec, _GAINS, 12.0, 1.3 * spec.actuator.time_constant_s)
    assert found["stable"] == (pytest.approx(1 - radius, abs=1e-12), None)
    assert 0 < found["stable"][0] < 1

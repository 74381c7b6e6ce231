"""The plant's uncertainty box (tuner.design.robust, tuner.gate.certify): the worst-case search
against brute force, the controller's nominal model under a perturbed plant, the
search's ascent to an interior maximum, the certificate of `tuner check`, and an
infeasible box."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.helpers import one_point_series, run_tuner
from tuner.design.robust import TOLERANCE, _ascend, shrunk, worst_case
from tuner.gate.certify import certify_box
from tuner.model.evaluate import evaluate_point, gain_vector, run_outputs, scenario_inputs
from tuner.model.loop import loop_model
from tuner.model.scenarios import OperatingPoint, PlantModel, model_plant
from tuner.model.track import build_scenario
from tuner.results.gains import GainsRecord
from tuner.spec.schema import load_spec
from tuner.spec.trust import backed_off
from tuner.spec.verdicts import spec_margins

# A stable F-PII design of the paper's tram (a single-set optimum of the series
# form, without a schedule): Ms 1.80 at 18 km/h on the nominal plant.
GAINS = {"kp1": 3.2861, "ki1": 0.001, "kp2": 0.574815, "ki2": 16.1264, "tau_f_s": 0.886499}


def _one_point_spec(tmp_path: Path, **robustness) -> Path:
    # GAINS are a series design read by first crossings (specs/t2000.yaml is a cascade)
    data = one_point_series("box", **robustness)
    path = tmp_path / "box.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_the_worst_case_found_equals_a_brute_force_grid(tmp_path):
    # Ms and the lateral peak over tau x0.7-1.3 and speed x0.9-1.1 at 18 km/h (the
    # measured beta exact, so the box is those two): the search's worst point against
    # the largest of an 11 x 11 grid, both judged by the figures code (a grid can only
    # miss the maximum, so the search must reach it within 1%).
    spec = load_spec(_one_point_spec(tmp_path, beta_scale=[1.0, 1.0], beta_delay_s=[0.0, 0.0]))
    rows = [{"speed_kmh": 18.0, **GAINS}]
    found = {p.spec: p for p in worst_case(spec, rows, [("max_sensitivity", 18.0, None), ("lateral_peak", 18.0, 20.0)])}
    grid = [
        evaluate_point(spec, GAINS, OperatingPoint(18.0, PlantModel(tau, speed))).points[0]
        for tau, speed in itertools.product(np.linspace(0.7, 1.3, 11), np.linspace(0.9, 1.1, 11))
    ]
    brute_ms = max(point.max_sensitivity for point in grid)
    brute_lateral = max(point.lateral_peak_mm for point in grid)
    assert found["max_sensitivity"].value >= 0.99 * brute_ms
    assert found["max_sensitivity"].value <= 1.01 * brute_ms
    assert found["lateral_peak"].value >= 0.99 * brute_lateral
    assert found["lateral_peak"].value <= 1.01 * brute_lateral


def test_the_ascent_reaches_an_interior_maximum():
    # The box search's ascent (L-BFGS-B on the gradient, from the best corner and the
    # centre) on a figure whose maximum lies inside the box, at (0.9, 1.02, 1, 1): a
    # smooth bump, its value and gradient in closed form.
    peak = np.array([0.9, 1.02, 1.0, 1.0])
    widths = np.array([0.2, 0.05, 1.0, 1.0])

    def bump(scales):
        offset = (scales - peak) / widths
        value = math.exp(-0.5 * float(offset @ offset))
        return value, -value * offset / widths

    bounds = np.array([[0.7, 1.3], [0.9, 1.1], [1.0, 1.0], [1.0, 1.0]])
    corner = np.array([1.3, 1.1, 1.0, 1.0])
    found = _ascend(bump, bounds, [corner, bounds.mean(axis=1)])
    np.testing.assert_allclose(found, peak, atol=1e-4)


def test_the_feed_forward_keeps_the_nominal_model_while_the_plant_changes(tmp_path):
    # docs/model.md, the loop: under a perturbed plant the controller keeps its own model.
    spec = load_spec(_one_point_spec(tmp_path))
    tau, lever, offset = spec.actuator.time_constant_s, spec.vehicle.lever_m, spec.vehicle.sensor_offset_m
    plant = model_plant(spec, 12.0, PlantModel(0.7, 1.1, 1.2, 0.9))
    np.testing.assert_allclose(plant, [0.7 * tau, 0.9 * offset, 1.2 * lever, 12.0 * 1.1 / 3.6, tau, lever, 1.0, 0.0])
    # the run at speed x1.1 is the nominal loop's at the true speed but for the
    # schedule: with one gain set only the plant's speed moves, so it equals the nominal
    # plant driven at 13.2 km/h
    scaled = evaluate_point(spec, GAINS, OperatingPoint(12.0, PlantModel(speed_scale=1.1))).points[0]
    driven = evaluate_point(spec, GAINS, OperatingPoint(13.2)).points[0]
    assert math.isclose(scaled.lateral_peak_mm, driven.lateral_peak_mm, rel_tol=1e-12)
    # and under a slower actuator the feed-forward keeps the nominal tau: at the same
    # speed and curve, the run is the loop's with the plant's tau x1.3 and the
    # feed-forward's tau nominal, and not the one whose feed-forward follows the plant
    slow = evaluate_point(spec, GAINS, OperatingPoint(12.0, PlantModel(tau_scale=1.3))).points[0]
    model = loop_model(spec.controller)
    inputs = scenario_inputs(build_scenario(spec, 12.0, spec.track.curves[0]))
    speed_m_s = 12.0 / 3.6

    def peak_mm(tau_ff_s: float) -> float:
        plant = np.array([1.3 * tau, offset, lever, speed_m_s, tau_ff_s, lever, 1.0, 0.0])
        return 1e3 * float(np.max(np.abs(run_outputs(model, gain_vector(model, GAINS), plant, inputs)[0])))

    kept, followed = peak_mm(tau), peak_mm(1.3 * tau)
    assert math.isclose(slow.lateral_peak_mm, kept, rel_tol=1e-12)
    assert not math.isclose(kept, followed, rel_tol=1e-3)  # the two would be told apart


def test_the_certificate_samples_and_searches_the_box(tmp_path):
    # tuner check's certificate on the independent path: a design whose Ms holds on the
    # nominal plant (1.80 <= 1.9) but not at tau x0.7 (2.25 there)
    # fails it, and the worst point found is at the box's short-tau edge.
    # GAINS' ki1 on its lower bound leaves a mode of about 3,300 s (tests/gate/test_check.py),
    # past the decay that `stable` over the box holds (specs.slowest_decay_s, at most
    # 1000 s): the box here gates t2000's other specs, Ms among them
    gated = ["lateral_peak", "stroke", "max_sensitivity", "noise_gain"]
    path = _one_point_spec(tmp_path, samples=12, gated_specs=gated)
    data = yaml.safe_load(path.read_text())
    data["specs"]["max_sensitivity"] = 1.9
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    spec = load_spec(path)
    certificate = certify_box(spec, GainsRecord(dict(GAINS)))
    assert certificate.samples == 12
    assert not certificate.held
    worst = next(point for point in certificate.worst if point.spec == "max_sensitivity")
    assert worst.margin < 0 and worst.tau_scale < 0.8
    # the same design on a box whose tau stays within 10% of nominal holds
    narrow = load_spec(_one_point_spec(tmp_path, samples=12, tau_scale=[0.95, 1.05], gated_specs=gated))
    narrow = narrow.model_copy(update={"specs": spec.specs})
    assert certify_box(narrow, GainsRecord(dict(GAINS))).held


@pytest.mark.long
def test_an_infeasible_box_exits_1_with_its_diagnosis(tmp_path):
    # The stroke rate gated over the box: 10% above 18 km/h on R = 20 m no design keeps
    # it under 250 mm/s (specs/t2000.yaml, robustness). Exit 1, and the diagnosis names
    # the spec, the box point and the largest box the design holds. Without sensor noise:
    # its share of the rate (2 sigma kept free) would make 250 mm/s infeasible at the
    # nominal plant already, and this is the box's diagnosis.
    gated = ["stable", "lateral_peak", "stroke_rate", "max_sensitivity"]
    path = _one_point_spec(tmp_path, gated_specs=gated, sensor_noise_mm=0.0)
    data = yaml.safe_load(path.read_text())  # the 250 mm/s limit of then (t2000 now leaves 300 for the noise)
    data["actuator"]["stroke_rate_limit_mm_s"] = 250
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    output = tmp_path / "out"
    completed = run_tuner("tune", str(path), "-o", str(output), cwd=tmp_path)
    assert completed.returncode == 1, completed.stdout + completed.stderr
    diagnosis = (output / "diagnosis.md").read_text()
    assert "stroke_rate" in diagnosis and "speed x1.1" in diagnosis
    assert "shrunk about 1" in diagnosis
    record = yaml.safe_load((output / "gains.yaml").read_text())
    assert record["verdict"] == "not_met"
    assert record["robustness"]["held"] is False
    fraction = record["robustness"]["largest_held_fraction"]
    assert 0 <= fraction < 1
    # and it is the largest, to the search's 1/32, that the design holds: every corner of
    # the box with tau and speed shrunk to it holds the gated specs, and some corner one
    # step larger does not; held as the tune holds the box: with the margin
    # specs.min_margin_pct asks, against the limits moved in by it
    # (tuner.spec.trust.backed_off)
    spec = backed_off(load_spec(path))
    gains = record["gains"]

    def corners_hold(shrink: float) -> bool:
        box = shrunk(spec, shrink).robustness
        intervals = (box.tau_scale, box.speed_scale, box.lever_scale, box.sensor_offset_scale)
        intervals += (box.beta_scale, box.beta_delay_s)  # the measured beta's, not shrunk
        for values in sorted(set(itertools.product(*intervals))):
            model = PlantModel(*values)
            for point in evaluate_point(spec, gains, OperatingPoint(18.0, model)).points:
                margins = spec_margins(spec, point)
                held = [margins[name] >= -TOLERANCE for name in box.gated_specs if name in margins]
                if not all(held) or not point.checks["stable"]:
                    return False
        return True

    assert corners_hold(fraction)
    assert not corners_hold(fraction + 1 / 32)


def test_a_box_search_without_re_solve_judges_the_answer_as_it_is(tmp_path, monkeypatch):
    # hold_box with resolve=False (the tune's box search on a schedule whose refinement
    # stopped): one search, no re-solve, and the largest box held searched for the
    # failing spec only (a shrunk box lies inside the whole one). The search is a stand-in
    # finding Ms violated at an interior plant and the lateral peak held, so no ascent runs.
    import tuner.design.robust as robust
    from tuner.design.result import StartRecord
    from tuner.model.scenarios import NOMINAL, ScenarioSet, box_corners

    gated = ["stable", "lateral_peak", "max_sensitivity"]
    spec = backed_off(load_spec(_one_point_spec(tmp_path, gated_specs=gated)))
    scenarios = ScenarioSet.of_spec(spec).with_models(box_corners(spec))
    chosen = StartRecord("schedule", (dict(GAINS),), 1.0, 0.0, True, 0, "Solve_Succeeded")
    searched, solved = [], []

    def search(spec, rows, points):
        searched.append({kind for kind, _, _ in points})
        return [
            robust.WorstPoint("max_sensitivity", 18.0, None, PlantModel(tau_scale=0.85), 1.9, -0.05),
            robust.WorstPoint("lateral_peak", 18.0, 20.0, NOMINAL, 2.0, 0.5),
        ]

    def re_solve(spec, refined, starts, progress, *, restarts=True):
        solved.append(refined)
        return [(replace(chosen, name="robust"), [])]

    monkeypatch.setattr(robust, "worst_case", search)
    monkeypatch.setattr(robust, "run_starts", re_solve)
    final, kept, record, extra = robust.hold_box(spec, scenarios, chosen, lambda _: None, resolve=False)
    assert solved == [] and extra == [] and final is scenarios and kept is chosen
    assert record.rounds == 1 and not record.held and record.largest_held == 0.0
    assert searched[0] == {"lateral_peak", "max_sensitivity"}  # the search over the whole box
    assert len(searched) == 6 and all(kinds == {"max_sensitivity"} for kinds in searched[1:])  # 5 bisection steps
    searched.clear()
    robust.hold_box(spec, scenarios, chosen, lambda _: None)
    assert len(solved) == 1  # with re-solves, the violating plant joins and the NLP runs again


def test_a_box_not_held_says_when_its_largest_held_box_was_not_searched():
    import tuner.design.robust as robust

    worst = (robust.WorstPoint("max_sensitivity", 18.0, None, PlantModel(tau_scale=0.85), 1.9, -0.05),)
    record = robust.BoxRecord((PlantModel(tau_scale=0.85),), worst, 1)
    assert "not searched: the time limit had run out" in record.summary()
    assert "holds 50% of it" in replace(record, largest_held=0.5).summary()

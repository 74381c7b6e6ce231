"""Honest verdicts: a design is `met` only when it is more than its limits
touched, and a curve the actuator cannot hold stops the tune with its physical reason.

tuner.spec.trust holds the rules (gains on a bound, infinite bandwidths, a margin below
specs.min_margin_pct), tuner.design.pipeline applies them to the tune's figures and
tuner.gate.findings to the independent check's; tuner.design.feasibility is the
physical pre-check."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.helpers import run_tuner, write_spec_variant
from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.core.errors import SpecError
from tuner.design.feasibility import curve_need, physical_shortfalls
from tuner.design.pipeline import gains_text, tune
from tuner.gate.findings import Agreement, trust_findings
from tuner.gate.gate import check_model
from tuner.gate.points import CheckModel
from tuner.model.evaluate import design_plant, gain_vector, run_outputs, scenario_inputs
from tuner.model.loop import loop_model
from tuner.model.track import build_scenario
from tuner.results.gains import GainsRecord
from tuner.spec.schema import Curve, load_spec
from tuner.spec.trust import backed_off, disallowed_at_bounds, infinite_bandwidths, thinnest_margin, trust_reasons
from tuner.spec.verdicts import PointFigures, spec_checks, spec_margins

ROOT = Path(__file__).resolve().parents[2]
PAPER_GAINS = {"kp1": 0.38, "ki1": 0.15873, "kp2": 0.5, "ki2": 7.0, "tau_f_s": 3.0}  # eq. 20, tau_f of the experiment


def _spec(tmp_path: Path, **changes):
    return load_spec(write_spec_variant(tmp_path / "spec.yaml", changes))


def _figures(spec, **values) -> PointFigures:
    """A point's figures: every one well inside t2000's limits unless ``values`` says otherwise."""
    figures = {
        "lateral_peak_mm": 2.0,
        "overshoot_pct": 10.0,
        "inner_bandwidth_rad_s": 30.0,
        "outer_first_crossing_rad_s": 4.0,
        "outer_last_crossing_rad_s": 4.0,
        "outer_bandwidth_rad_s": 4.0,
        "bandwidth_ratio": 7.5,
        "max_sensitivity": 1.5,
        "max_complementary_sensitivity": 1.2,
        "noise_gain": 10.0,
        "steady_state_error_mm": 0.0,
        "stroke_peak_mm": 130.0,
        "stroke_rate_peak_mm_s": 200.0,
        "spectral_radius": 0.99,
        "slowest_decay_s": 1.0,
    }
    figures.update(values)
    return PointFigures(speed_kmh=12.0, radius_m=20.0, angle_deg=37.0, checks=spec_checks(spec, figures), **figures)


def test_the_backed_off_limits_are_the_margin_the_verdict_asks(tmp_path):
    # A figure exactly on a backed-off limit has the margin specs.min_margin_pct on the
    # spec's own limit: x (1 - m) against x, and the window [a (1 + m), b (1 - m)].
    spec = _spec(tmp_path, **{"specs.min_margin_pct": 2.0})
    design = backed_off(spec)
    assert design.specs.max_sensitivity == pytest.approx(1.8 * 0.98, rel=1e-15)
    assert design.specs.bandwidth_ratio == pytest.approx((5 * 1.02, 10 * 0.98), rel=1e-15)
    assert design.actuator.stroke_limit_mm == pytest.approx(150 * 0.98, rel=1e-15)
    on_edge = _figures(
        spec, max_sensitivity=design.specs.max_sensitivity, bandwidth_ratio=design.specs.bandwidth_ratio[0]
    )
    margins = spec_margins(spec, on_edge)
    assert margins["max_sensitivity"] == pytest.approx(0.02, rel=1e-12)
    assert margins["bandwidth_ratio"] == pytest.approx(0.02, rel=1e-12)
    assert backed_off(_spec(tmp_path, **{"specs.min_margin_pct": 0})) == _spec(tmp_path, **{"specs.min_margin_pct": 0})


def test_a_thin_margin_an_infinite_bandwidth_and_a_gain_on_a_bound_are_not_met(tmp_path):
    # min_margin_pct 0.5 by default (specs/t2000.yaml asks 1.5%: removed here), tau_f_s
    # allowed on its bounds
    spec = _spec(tmp_path, **{"specs.min_margin_pct": None})
    assert spec.specs.min_margin_pct == 0.5
    # a one-gain-set tram: every limit held, Ms by +0.0005% (1.8 / 1.000005)
    thin = _figures(spec, max_sensitivity=1.8 / 1.000005)
    assert thin.passed
    thinnest = thinnest_margin(spec, [("12 km/h", thin, None)])
    assert thinnest.spec == "max_sensitivity" and thinnest.margin == pytest.approx(5e-6, rel=1e-3)
    reasons = trust_reasons(spec, [PAPER_GAINS], thinnest, [])
    assert len(reasons) == 1 and "specs.min_margin_pct (0.5%)" in reasons[0] and "max_sensitivity" in reasons[0]
    assert trust_reasons(_spec(tmp_path, **{"specs.min_margin_pct": 0}), [PAPER_GAINS], thinnest, []) == []
    # a minimal spec: kp2 = 963 (within 5% of 1000), tau_f = 0.05 s (its bound)
    degenerate = {"kp1": 1.0, "ki1": 1.0, "kp2": 963.0, "ki2": 0.00108, "tau_f_s": 0.05}
    strict = _spec(tmp_path, **{"specs.allow_gains_on_bounds": False})
    assert [(found.gain, found.bound) for found in disallowed_at_bounds(strict, [degenerate])] == [
        ("kp2", "upper"),
        ("tau_f_s", "lower"),
    ]
    assert [found.gain for found in disallowed_at_bounds(spec, [degenerate])] == ["kp2"]  # t2000 allows tau_f_s
    assert disallowed_at_bounds(_spec(tmp_path, **{"specs.allow_gains_on_bounds": True}), [degenerate]) == []
    # an inner bandwidth of inf: |T_inner| never falls 3 dB up to Nyquist
    flat = _figures(spec, inner_bandwidth_rad_s=math.inf, bandwidth_ratio=None)
    reasons = trust_reasons(strict, [degenerate], None, ["inner bandwidth at 12 km/h"])
    assert "kp2 = 963 at its upper bound 1000" in reasons[0] and "tau_f_s = 0.05 at its lower bound" in reasons[0]
    assert reasons[1].startswith("infinite bandwidth") and "inner bandwidth at 12 km/h" in reasons[1]
    assert infinite_bandwidths([("12 km/h", flat)]) == ["inner bandwidth at 12 km/h"]
    assert infinite_bandwidths([("12 km/h", replace(flat, spectral_radius=1.0))]) == []  # unstable: reported as such


def test_allow_gains_on_bounds_names_gains_of_the_structure(tmp_path):
    path = write_spec_variant(tmp_path / "bad.yaml", {"specs.allow_gains_on_bounds": ["tau_f"]})
    with pytest.raises(SpecError, match=r"specs\.allow_gains_on_bounds.*tau_f"):
        load_spec(path)


def test_the_steady_stroke_and_rate_are_the_papers_and_the_design_models(tmp_path):
    spec = load_spec(ROOT / "specs" / "t2000.yaml")
    lever, wheelbase = spec.vehicle.lever_m, spec.vehicle.wheelbase_m
    for speed, radius in ((6.0, 20.0), (18.0, 20.0), (18.0, 129.0)):
        need = curve_need(spec, speed, Curve(radius_m=radius, angle_deg=37))
        # eq. 5: beta = asin(P / 2R) on the arc, stroke L beta (G2's gain 1/L, eq. 7)
        assert need.stroke_mm == pytest.approx(1e3 * lever * math.asin(wheelbase / (2 * radius)), rel=1e-9)
        # eq. 4's slope V^2 t / (P R) at t = P / V: V / R (the exact geometry's, sampled at Ts / 10: to 0.2%)
        assert need.rate_mm_s == pytest.approx(1e3 * lever * speed / 3.6 / radius, rel=2e-3)
        # 150 mm and 300 mm/s hold t2000's curves: the bound is the dead time's share alone
        assert need.lateral_floor_mm == need.dead_time_mm < 0.02
    # The design model itself in a long curve (R = 50 m, 150 deg: 125 m of arc): with
    # the paper's gains at 6 km/h (stable) the stroke settles to L asin(P / 2R).
    curve = Curve(radius_m=50, angle_deg=150)
    model = loop_model(spec.controller)
    scenario = build_scenario(spec, 6.0, curve)
    stroke = run_outputs(model, gain_vector(model, PAPER_GAINS), design_plant(spec, 6.0), scenario_inputs(scenario))[1]
    arc_end_s = spec.track.lead_s + (50 * math.radians(150)) / (6 / 3.6)
    settled = abs(stroke[int((arc_end_s - 5.0) / spec.controller.sample_time_s)])  # 5 s before the front leaves
    assert 1e3 * settled == pytest.approx(1e3 * lever * math.asin(wheelbase / 100), rel=1e-3)
    assert 1e3 * np.max(np.abs(stroke)) >= curve_need(spec, 6.0, curve).stroke_mm


def test_the_lateral_floor_under_a_short_stroke_is_the_arcs_shortfall(tmp_path):
    # Held to 50 mm the angle falls beta - S / L short on the arc; the reading grows by
    # V times its integral: at least (beta - S/L) times the arc both pivots are on.
    spec = _spec(tmp_path, **{"actuator.stroke_limit_mm": 50})
    lever, wheelbase, radius = spec.vehicle.lever_m, spec.vehicle.wheelbase_m, 20.0
    need = curve_need(spec, 18.0, Curve(radius_m=radius, angle_deg=37))
    short = math.asin(wheelbase / (2 * radius)) - 0.05 / lever
    arc = radius * math.radians(37)
    assert 1e3 * short * (arc - wheelbase) <= need.lateral_floor_mm <= 1e3 * short * (arc + wheelbase + 1.0)
    found = physical_shortfalls(spec)
    assert {(need.speed_kmh, need.radius_m) for need in found} >= {(6.0, 20.0), (12.0, 20.0), (18.0, 20.0)}
    assert any("R = 20 m at 18 km/h needs 127 mm of steady stroke" in need.describe(spec) for need in found)


def test_a_curve_the_stroke_cannot_hold_stops_the_tune_with_its_physical_reason(tmp_path):
    path = write_spec_variant(tmp_path / "short.yaml", {"name": "short", "actuator.stroke_limit_mm": 50})
    output = tmp_path / "out"
    completed = run_tuner("tune", str(path), "-o", str(output), cwd=tmp_path)
    assert completed.returncode == 1, completed.stdout + completed.stderr
    diagnosis = (output / "diagnosis.md").read_text()
    assert "R = 20 m at 6 km/h needs 127 mm of steady stroke (L P / (2R))" in diagnosis
    assert "the stroke limit is 50 mm" in diagnosis and "stopped before optimising" in diagnosis
    record = yaml.safe_load((output / "gains.yaml").read_text())
    assert record["verdict"] == "not_met" and record["solver"]["status"] == "infeasible"
    assert record["solver"]["starts"] == [] and record["solver"]["iterations"] == 0  # nothing was optimised
    assert any("physically impossible" in reason for reason in record["verdict_reasons"])


def test_proving_gains_are_printed_as_verified():
    # Every digit: the text reads back to the very gains the figures code judged.
    gains = {"kp1": 2.2951956013485477, "ki1": 0.1147911, "tau_f_s": 0.05}
    text = gains_text(gains)
    assert {key: float(value) for key, value in (item.split(" = ") for item in text.split(", "))} == gains


def test_the_check_applies_the_same_rules_to_its_own_figures(tmp_path):
    # The paper's gains at 6 km/h on R = 50 m, figures by the independent check; a spec
    # whose Ms limit sits 0.01% above the check's own Ms is held too thinly to be met.
    loose = {
        "operating.speeds_kmh": [6],
        "operating.schedule_step_kmh": None,
        "controller.topology": "series",  # eq. 20's gains in the form the paper analyses them
        "track.curves": [{"radius_m": 50, "angle_deg": 20}],
        "track.speed_changes": None,  # t2000's runs through 6-18 km/h: one speed here
        "specs.min_margin_pct": None,  # the default 0.5% (t2000 asks 1.5%), which 0.6% of agreement covers
        "robustness": None,
        "specs.bandwidth_ratio": None,
        "specs.overshoot_pct": None,
        "specs.lateral_peak_mm": 20.0,
        "specs.lateral_target_mm": None,
        "specs.max_sensitivity": 3.0,
        "specs.max_noise_gain": None,
    }
    spec = _spec(tmp_path, **loose)
    record = GainsRecord(dict(PAPER_GAINS))
    nominal = check_model(spec, CheckModel("nominal"), record)
    assert nominal.passed
    ms = max(point.figures.max_sensitivity for point in nominal.points)
    assert trust_findings(spec, record, nominal, Agreement({}, 0)) == []
    thin = _spec(tmp_path, **{**loose, "specs.max_sensitivity": ms * 1.0001})
    nominal = check_model(thin, CheckModel("nominal"), record)
    findings = trust_findings(thin, record, nominal, Agreement({}, 0))
    assert len(findings) == 1 and "max_sensitivity" in findings[0] and "specs.min_margin_pct" in findings[0]
    # within the measured agreement of the two implementations it is tolerated
    assert trust_findings(thin, record, nominal, Agreement({"max_sensitivity": 0.006}, 1)) == []
    strict = _spec(tmp_path, **{**loose, "specs.allow_gains_on_bounds": False, "bounds.tau_f_s": [0.05, 3.0]})
    findings = trust_findings(strict, record, check_model(strict, CheckModel("nominal"), record), Agreement({}, 0))
    assert len(findings) == 1 and "tau_f_s = 3 at its upper bound 3" in findings[0]


def test_the_tune_designs_with_the_margin_it_is_judged_by(tmp_path):
    # The small spec (tests/helpers/small_spec.py): tuned with the default 0.5% its smallest
    # margin is at least that, on the spec's own limits; with 0 the optimiser ends on a
    # limit (the active one, well inside 0.5%).
    margins = {}
    for percent in (0.5, 0.0):
        data = small_spec_data()
        data["specs"]["min_margin_pct"] = percent
        result = tune(load_spec(write_small_spec(tmp_path / f"small_{percent}.yaml", data)))
        assert result.status.met and result.concerns == (), (result.status.value, result.concerns)
        margins[percent] = result.smallest_margin.margin
    assert margins[0.5] >= 0.005 * (1 - 1e-9)
    assert 0 <= margins[0.0] < 0.005

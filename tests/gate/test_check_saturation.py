"""A gated stroke or stroke rate is judged on the command before the limit (issues 20 and 23).

The harsh and corner models run the exported controller's own limits and anti-windup
(tuner/gate/integrate.py); the actuator clips nothing. A limit that gates the model is
judged before the limit: the stroke figure is the command's peak before the limits, and a
command the rate limit cut fails the stroke rate, whatever the actuator's rate; a limit
that is only reported is reported at the limit, as the vehicle would saturate there. A run
that no limit cuts has the unlimited run's figures.
"""

from __future__ import annotations

from dataclasses import replace

from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.gate.gate import check_model
from tuner.gate.points import SUBSTEPS, CheckModel
from tuner.gate.simulate import simulate_run
from tuner.results.gains import GainsRecord
from tuner.spec.schema import load_spec

# tests/gate/test_gate.py's gains, tuned by `tuner tune` on tests/helpers/small_spec.py's spec
_GAINS = {"kp1": 2.922938798, "ki1": 9.885332843, "kp2": 0.693481796, "ki2": 14.85922887, "tau_f_s": 0.05}
_HARSH = CheckModel("harsh", nonlinear_sensor=True, exact_geometry=True, saturate=True)
_NOISE = {"sensor_noise_mm": 0.2, "seed": 1}  # specs/t2000.yaml's robustness.sensor_noise_mm


def _spec_with_limit(tmp_path, key: str, fraction: float, **options):
    """The small spec with ``actuator.<key>`` (``stroke_limit_mm`` or ``stroke_rate_limit_mm_s``)
    at ``fraction`` of what these gains ask for on its curve (the harsh model's run without
    limits, with ``options``), and that figure."""
    spec = load_spec(write_small_spec(tmp_path / "small.yaml"))
    run = simulate_run(spec, _GAINS, 12.0, spec.track.curves[0], substeps=SUBSTEPS, nonlinear_sensor=True, **options)
    asked = run.stroke_peak_mm if key == "stroke_limit_mm" else run.stroke_rate_peak_mm_s
    data = small_spec_data()
    data["actuator"][key] = fraction * asked
    return load_spec(write_small_spec(tmp_path / "limited.yaml", data)), asked


def _limited_run(spec, **options):
    curve = spec.track.curves[0]
    return simulate_run(spec, _GAINS, 12.0, curve, substeps=SUBSTEPS, nonlinear_sensor=True, saturate=True, **options)


def test_a_gated_stroke_rate_broken_only_before_the_limit_fails_the_harsh_model(tmp_path):
    spec, _ = _spec_with_limit(tmp_path, "stroke_rate_limit_mm_s", 0.9, **_NOISE)
    limit = spec.actuator.stroke_rate_limit_mm_s
    # the noise moves the command by more than the rate limit's step a period, and the rate limit
    # cuts it; the actuator's lag (tau 23 ms over Ts 10 ms) keeps its own rate inside the limit:
    # judged after the limit, the stroke rate would pass
    limited = _limited_run(spec, **_NOISE)
    assert limited.stroke_rate_peak_mm_s < limit < limited.rate_cut_mm_s
    [point] = check_model(spec, replace(_HARSH, sensor_noise_mm=0.2, seed=1), GainsRecord(dict(_GAINS))).points
    assert point.failing == ["stroke_rate"]
    assert point.figures.stroke_rate_peak_mm_s == limited.stroke_rate_peak_mm_s  # the actuator's, as the design's
    assert point.cut == {"stroke_rate": limited.rate_cut_mm_s}
    assert point.margins["stroke_rate"] == (limit - limited.rate_cut_mm_s) / limit < 0
    assert "stroke_rate" not in point.saturated


def test_a_gated_stroke_is_the_command_before_the_limit(tmp_path):
    spec, asked_mm = _spec_with_limit(tmp_path, "stroke_limit_mm", 0.9)
    limit = spec.actuator.stroke_limit_mm
    limited = _limited_run(spec)
    assert limited.stroke_cut
    assert abs(limited.stroke_peak_mm - limit) <= 1e-12 * limit  # the applied stroke sits at the limit
    [point] = check_model(spec, _HARSH, GainsRecord(dict(_GAINS))).points
    assert "stroke" in point.failing
    # the command before the limit: beyond it, below what the unlimited loop asks (the anti-windup)
    assert point.figures.stroke_peak_mm == limited.command_peak_mm
    assert limit < point.figures.stroke_peak_mm < asked_mm
    assert point.cut["stroke"] == limited.command_peak_mm and "stroke" not in point.saturated


def test_a_limit_that_only_is_reported_saturates(tmp_path):
    spec, _ = _spec_with_limit(tmp_path, "stroke_rate_limit_mm_s", 0.9)
    corner = replace(_HARSH, name="perturbed", gated=frozenset({"stable", "lateral_peak", "stroke"}))
    [point] = check_model(spec, corner, GainsRecord(dict(_GAINS))).points
    assert point.passed and set(point.cut) == {"stroke_rate"}
    assert point.cut["stroke_rate"] > spec.actuator.stroke_rate_limit_mm_s  # what the command asked, recorded
    assert point.saturated == frozenset({"stroke_rate"})
    assert point.figures.stroke_rate_peak_mm_s == spec.actuator.stroke_rate_limit_mm_s
    spec, _ = _spec_with_limit(tmp_path, "stroke_limit_mm", 0.9)
    # 90% of the stroke the curve's steady state needs: the tram drifts (a lateral peak of ~53 mm),
    # gated here by stability alone
    corner = replace(_HARSH, name="perturbed", gated=frozenset({"stable"}))
    [point] = check_model(spec, corner, GainsRecord(dict(_GAINS))).points
    assert point.passed and "stroke" in point.saturated and point.figures.lateral_peak_mm > 8
    assert point.figures.stroke_peak_mm == spec.actuator.stroke_limit_mm


def test_a_command_within_the_limits_is_the_unlimited_run(tmp_path):
    spec, asked_mm_s = _spec_with_limit(tmp_path, "stroke_rate_limit_mm_s", 1.5)
    records = GainsRecord(dict(_GAINS))
    [point] = check_model(spec, _HARSH, records).points
    assert point.passed and point.figures.stroke_rate_peak_mm_s == asked_mm_s
    assert point.saturated == frozenset() and point.cut == {}
    # every figure is the one of the same model without the limits
    [free] = check_model(spec, replace(_HARSH, saturate=False), records).points
    assert point.figures == free.figures and point.margins == free.margins

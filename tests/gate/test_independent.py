"""The tool's figures against the independent implementation in ``tuner/gate/simulate.py``.

docs/model.md, the sampled-data discretisation: the figures the tool reports (``tuner.model.evaluate``, built on the
CasADi loop of ``tuner.model.loop`` with an exact discretisation and a first-order hold on
``beta``) must agree within 1% with a fine-step continuous simulation of the same
sampled-data loop. ``tuner.gate.simulate`` integrates the plant by Runge-Kutta with
``beta`` at its own times and runs its own difference equations, and computes the
frequency figures with python-control.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tests.helpers import paper_form, variant
from tuner.core.units import kmh_to_m_s
from tuner.gate.linear import continuous_bandwidths, frequency_figures
from tuner.gate.simulate import simulate_run, simulate_step, step_overshoot_pct
from tuner.model.evaluate import evaluate, gain_vector, run_outputs, scenario_inputs, speed_figures
from tuner.model.loop import loop_model
from tuner.model.track import build_scenario
from tuner.spec.schema import Spec, load_spec

SPEC_PATH = Path(__file__).resolve().parents[2] / "specs" / "t2000.yaml"


@pytest.fixture(scope="module")
def spec() -> Spec:
    """specs/t2000.yaml in the form the paper analyses (conftest.paper_form: the blocks in
    series, the bandwidths by first crossings): the paper's equations are of that form."""
    return paper_form(load_spec(SPEC_PATH))


SUBSTEPS = 10  # Runge-Kutta steps per 10 ms period; 5 and 20 give the same figures to 1e-5
# Picked by hand near kp1=3, ki1=2, kp2=3, ki2=40, tau_f=0.2, which tuner.model.evaluate finds
# unstable; this set is stable at 6-18 km/h (spectral radius 0.9934) with an outer
# bandwidth of 13.3 rad/s at 18 km/h against 2.4 rad/s for the paper's eq. 20 gains.
AGGRESSIVE_GAINS = {"kp1": 3.0, "ki1": 2.0, "kp2": 1.0, "ki2": 20.0, "tau_f_s": 0.2}
PAPER_PII_GAINS = {"kp1": 0.38, "ki1": 0.15873, "kp2": 0.5, "ki2": 7.0}  # eq. 20 without the filter
F_PI_GAINS = {"kp": 0.5, "ki": 0.2, "tau_f_s": 3.0}  # by hand; stable per tuner.model.evaluate (radius 0.9967)


def relative(value: float, reference: float) -> float:
    return abs(value - reference) / abs(reference)


def point_at(spec: Spec, gains: dict[str, float], speed_kmh: float, radius_m: float):
    (point,) = [p for p in evaluate(spec, gains, speeds_kmh=[speed_kmh]).points if p.radius_m == radius_m]
    return point


def curve_of(spec: Spec, radius_m: float):
    (curve,) = [c for c in spec.track.curves if c.radius_m == radius_m]
    return curve


def test_aggressive_gains_are_stable_and_faster(spec):
    for speed in spec.operating.speeds_kmh:
        assert point_at(spec, AGGRESSIVE_GAINS, speed, 20.0).spectral_radius < 1
    aggressive = point_at(spec, AGGRESSIVE_GAINS, 18, 20.0)
    paper = point_at(spec, spec.controller.gains, 18, 20.0)
    assert aggressive.outer_bandwidth_rad_s > 3 * paper.outer_bandwidth_rad_s


# -- 1. time domain: the run and the step ---------------------------------------------


@pytest.mark.parametrize("gains_name", ["paper_eq20", "aggressive"])
@pytest.mark.parametrize(("speed_kmh", "radius_m"), [(18, 20.0), (6, 129.0)])
def test_run_figures_agree_with_fine_step_simulation(spec, gains_name, speed_kmh, radius_m):
    # measured (substeps 10): eq. 20 at 18/20: 1.4e-4, 4.9e-5, 3.1e-5; at 6/129: 2e-6 or less;
    # aggressive at 18/20: 1.2e-3, 4.0e-4, 4e-7; at 6/129: 2.1e-5, 1.1e-6, 1e-9
    gains = spec.controller.gains if gains_name == "paper_eq20" else AGGRESSIVE_GAINS
    tool = point_at(spec, gains, speed_kmh, radius_m)
    fine = simulate_run(spec, gains, speed_kmh, curve_of(spec, radius_m), substeps=SUBSTEPS)
    assert relative(tool.lateral_peak_mm, fine.lateral_peak_mm) < 0.01  # docs/model.md, the sampled-data discretisation
    assert relative(tool.stroke_peak_mm, fine.stroke_peak_mm) < 0.01
    assert relative(tool.stroke_rate_peak_mm_s, fine.stroke_rate_peak_mm_s) < 0.01
    overshoot = step_overshoot_pct(spec, gains, speed_kmh, substeps=SUBSTEPS)
    assert relative(tool.overshoot_pct, overshoot) < 0.01 or abs(tool.overshoot_pct - overshoot) < 0.05


@pytest.mark.parametrize(
    "controller",
    [
        {"topology": "cascade", "discretization": "tustin"},
        {"structure": "PII", "gains": PAPER_PII_GAINS, "delay_samples": 2},
        {"structure": "F-PI", "gains": F_PI_GAINS, "discretization": "tustin"},
    ],
    ids=["cascade-tustin", "PII-delay2", "F-PI-tustin"],
)
def test_run_figures_agree_for_other_controllers(spec, controller):
    changed = variant(spec, controller=controller, specs={"bandwidth_ratio": None})
    gains = changed.controller.gains
    tool = point_at(changed, gains, 18, 20.0)
    fine = simulate_run(changed, gains, 18, curve_of(changed, 20.0), substeps=SUBSTEPS)
    for key in ("lateral_peak_mm", "stroke_peak_mm", "stroke_rate_peak_mm_s"):
        assert relative(getattr(tool, key), getattr(fine, key)) < 0.01, key


def test_plant_and_speed_options_agree_with_the_tool_loop(spec):
    # The CasADi loop takes the plant's tau and the feed-forward's tau separately
    # (tuner.model.loop.PLANT_KEYS), so a mismatched actuator and a faster tram can be
    # fed to it directly and compared with the options of tuner.gate.simulate.
    gains, curve = AGGRESSIVE_GAINS, curve_of(spec, 20.0)
    model = loop_model(spec.controller)
    tau, lever, offset = spec.actuator.time_constant_s, spec.vehicle.lever_m, spec.vehicle.sensor_offset_m
    actual_kmh = 12 * 1.1
    plant = np.array([1.3 * tau, offset, lever, kmh_to_m_s(actual_kmh), tau, lever, 1.0, 0.0])
    inputs = scenario_inputs(build_scenario(spec, actual_kmh, curve))
    outputs = run_outputs(model, gain_vector(model, gains), plant, inputs)
    tool = [1e3 * float(np.max(np.abs(row))) for row in outputs]
    fine = simulate_run(spec, gains, 12, curve, substeps=SUBSTEPS, plant_tau_s=1.3 * tau, speed_scale=1.1)
    fine_peaks = (fine.lateral_peak_mm, fine.stroke_peak_mm, fine.stroke_rate_peak_mm_s)
    for tool_value, fine_value in zip(tool, fine_peaks, strict=True):
        assert relative(tool_value, fine_value) < 0.01
    tool_frequency = speed_figures(spec, model, gain_vector(model, gains), plant)
    ours = frequency_figures(spec, gains, actual_kmh, plant_tau_s=1.3 * tau)
    assert relative(tool_frequency.max_sensitivity, ours["max_sensitivity"]) < 1e-3


def test_nonlinear_sensor_saturation_and_noise_options(spec):
    gains, curve = spec.controller.gains, curve_of(spec, 129.0)
    linear = simulate_run(spec, gains, 6, curve, substeps=4)
    # eq. 1 differs from eq. 2 by O(eps^2): beta is at most P/2R = 25 mrad here
    nonlinear = simulate_run(spec, gains, 6, curve, substeps=4, nonlinear_sensor=True)
    assert 0 < relative(nonlinear.lateral_peak_mm, linear.lateral_peak_mm) < 0.05
    # the 129 m curve needs ~20 mm of stroke, far inside the 150 mm and 300 mm/s limits
    saturated = simulate_run(spec, gains, 6, curve, substeps=4, saturate=True)
    assert saturated.lateral_peak_mm == pytest.approx(linear.lateral_peak_mm, rel=1e-12)
    # the eq. 20 gains at 18 km/h on 20 m ask for 164 mm (and 271 mm/s): the stroke limit
    # bites, and the rate's while the clipped stroke is driven back
    free = simulate_run(spec, gains, 18, curve_of(spec, 20.0), substeps=4)
    stroke_limit, rate_limit = spec.actuator.stroke_limit_mm, spec.actuator.stroke_rate_limit_mm_s
    assert free.stroke_peak_mm > stroke_limit
    clipped = simulate_run(spec, gains, 18, curve_of(spec, 20.0), substeps=4, saturate=True)
    assert clipped.stroke_peak_mm == pytest.approx(stroke_limit, rel=1e-12)
    assert clipped.stroke_rate_peak_mm_s <= rate_limit * (1 + 1e-12)
    noisy = [simulate_run(spec, gains, 6, curve, substeps=4, sensor_noise_mm=0.2, seed=seed) for seed in (1, 1, 2)]
    assert np.array_equal(noisy[0].y_m, noisy[1].y_m) and not np.array_equal(noisy[0].y_m, noisy[2].y_m)
    assert not np.array_equal(noisy[0].y_m, linear.y_m)


# -- 2. frequency figures against python-control --------------------------------------

FREQUENCY_VARIANTS = {
    "series-F-PII": {},
    "cascade-F-PII": {"topology": "cascade"},
    "PII": {"structure": "PII", "gains": PAPER_PII_GAINS},
    "F-PI": {"structure": "F-PI", "gains": F_PI_GAINS},
}


@pytest.mark.parametrize("discretization", ["backward_euler", "tustin"])
@pytest.mark.parametrize("name", list(FREQUENCY_VARIANTS))
def test_frequency_figures_agree_with_python_control(spec, name, discretization):
    # measured: Ms and noise gain agree to 1e-13, inner bandwidth to 3e-8, outer to
    # 4e-6: the tool takes 1/sqrt(2) of |T| at 1e-3 rad/s (1.0000038 here), we 1/sqrt(2)
    controller = dict(FREQUENCY_VARIANTS[name], discretization=discretization)
    changed = variant(spec, controller=controller, specs={"bandwidth_ratio": None} if name == "F-PI" else None)
    for speed in (6, 18):
        tool = point_at(changed, changed.controller.gains, speed, 20.0)
        ours = frequency_figures(changed, changed.controller.gains, speed)
        for key in ("max_sensitivity", "noise_gain", "outer_bandwidth_rad_s", "inner_bandwidth_rad_s"):
            if ours[key] is None:
                assert getattr(tool, key) is None
            else:
                assert relative(getattr(tool, key), ours[key]) < 1e-3, (key, speed)


# -- 3. the paper's bandwidths -------------------------------------------------------


def test_continuous_bandwidths_match_the_paper(spec):
    figures = continuous_bandwidths(spec, spec.controller.gains, 6)
    # paper section 4: 7.36 rad/s inner, 0.98 rad/s outer at 6 km/h with eq. 20 gains
    assert relative(figures["inner_bandwidth_rad_s"], 7.36) < 0.005
    # Ours is 0.950 (3.1% low). specs/t2000.yaml: tau was fitted to the 7.36; no tau
    # in 0.01-0.3 s gives an outer above 0.971, so the paper's 0.98 is not reached.
    assert relative(figures["outer_bandwidth_rad_s"], 0.98) < 0.04
    assert figures["outer_bandwidth_rad_s"] == pytest.approx(0.950, abs=1e-3)


def test_discrete_bandwidth_tends_to_the_continuous_one(spec):
    # continuous_bandwidths closes Ti = C2 G2 / (1 + C2 G2) and the outer loop around it:
    # the cascade's two loops (series closes one, and has no inner bandwidth)
    fast = variant(
        spec,
        controller={"topology": "cascade", "delay_samples": 0, "sample_time_s": 0.0005},
        specs={"step_duration_s": 1.0},
        track={"curves": [{"radius_m": 129, "angle_deg": 11}], "lead_s": 0.1, "settle_s": 0.1},
        robustness={"beta_delay_s": (0.0, 0.0005)},  # the lag the box may give: one period at most
    )
    tool = evaluate(fast, fast.controller.gains, speeds_kmh=[6]).points[0]
    continuous = continuous_bandwidths(spec, spec.controller.gains, 6)
    # measured: 7.3676 against 7.3596 rad/s (0.11%), outer 0.94980 against 0.94978
    assert relative(tool.inner_bandwidth_rad_s, continuous["inner_bandwidth_rad_s"]) < 0.01
    assert relative(tool.outer_bandwidth_rad_s, continuous["outer_bandwidth_rad_s"]) < 0.01


def test_step_response_settles_on_the_reference(spec):
    # both PI blocks integrate, so a step of r is followed without error (eq. 14 logic)
    long_step = variant(spec, specs={"step_duration_s": 20.0})  # the eq. 20 loop settles slowly
    response = simulate_step(long_step, spec.controller.gains, 18, substeps=4)
    assert response.y_m[-1] == pytest.approx(1.0, abs=1e-3)
    assert math.isclose(response.times_s[-1], math.ceil(20.0 / 0.01) * 0.01)

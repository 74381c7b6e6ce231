"""The plant's lever L and sensor offset D on the independent path of ``tuner check``:
the check's model scales them as the design model does
(:func:`tuner.model.scenarios.model_plant`), the controller's feed-forward keeps the
spec's tau and L, the corner models span all six intervals of the box, and the box
certificate samples, searches and reports every scale.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tests.helpers import one_point_series
from tuner.gate.certify import certify_box
from tuner.gate.points import BOX_SCALES, CheckModel, check_models, check_point
from tuner.gate.render import print_certificate
from tuner.gate.simulate import simulate_run
from tuner.model.evaluate import evaluate_point, gain_vector, run_outputs, scenario_inputs
from tuner.model.loop import loop_model
from tuner.model.scenarios import OperatingPoint, PlantModel, box_corners, model_plant
from tuner.model.track import build_scenario
from tuner.results.gains import GainsRecord
from tuner.spec.schema import Spec
from tuner.spec.verdicts import spec_margins

# A stable F-PII design of the paper's tram, as in tests/design/test_robust.py (a single-set
# optimum of the series form): Ms 1.80 at 18 km/h on the nominal plant.
GAINS = {"kp1": 3.2861, "ki1": 0.001, "kp2": 0.574815, "ki2": 16.1264, "tau_f_s": 0.886499}
PERTURBED = PlantModel(tau_scale=0.7, lever_scale=1.2, sensor_offset_scale=0.8)  # a plant off every nominal value
TIME_AGREEMENT = 0.01  # docs/model.md, the sampled-data discretisation; tests/gate/test_independent.py's run figures
FREQUENCY_AGREEMENT = 1e-3  # tests/gate/test_independent.py's python-control figures


def _spec(**robustness) -> Spec:
    """specs/t2000.yaml at 18 km/h on its R = 20 m curve alone, in series (one loop, no
    bandwidth ratio) as tests/design/test_robust.py, with ``robustness`` changed."""
    data = one_point_series("scales", **robustness)  # GAINS: a series design, read by first crossings
    return Spec.model_validate(data)


def _relative(value: float, reference: float) -> float:
    return abs(value - reference) / abs(reference)


def _check_model(plant: PlantModel) -> CheckModel:
    """The check's model of ``plant``: linear sensor, no saturation, no noise, as the design model."""
    return CheckModel("perturbed", **plant.as_dict())


def test_the_checks_figures_on_a_scaled_plant_agree_with_the_design_model():
    spec = _spec()
    [checked] = check_point(spec, _check_model(PERTURBED), GAINS, 18.0)
    [design] = evaluate_point(spec, GAINS, OperatingPoint(18.0, PERTURBED)).points
    # measured: lateral 6e-7, stroke 2.7e-4, stroke rate 3e-7, Ms and noise gain 1e-15
    for key, agreement in (
        ("lateral_peak_mm", TIME_AGREEMENT),
        ("stroke_peak_mm", TIME_AGREEMENT),
        ("stroke_rate_peak_mm_s", TIME_AGREEMENT),
        ("max_sensitivity", FREQUENCY_AGREEMENT),
        ("noise_gain", FREQUENCY_AGREEMENT),
    ):
        assert _relative(getattr(checked.figures, key), getattr(design, key)) < agreement, key
    assert checked.figures.spectral_radius < 1 and design.spectral_radius < 1
    # The lever and the offset move the figures far beyond that agreement: at tau x0.7
    # alone the check's Ms is 2.25 (tests/design/test_robust.py), here 1.59
    # (tuner.model.evaluate); the lateral peak 2.76 mm against the design model's own at tau x0.7.
    [tau_only] = check_point(spec, _check_model(PlantModel(tau_scale=0.7)), GAINS, 18.0)
    assert _relative(checked.figures.max_sensitivity, tau_only.figures.max_sensitivity) > 0.1
    assert _relative(checked.figures.lateral_peak_mm, tau_only.figures.lateral_peak_mm) > 10 * TIME_AGREEMENT


@pytest.mark.filterwarnings("ignore:Badly conditioned filter coefficients")  # the zero PI block's numerator
def test_the_feed_forward_keeps_the_nominal_tau_and_lever():
    # With the feedback switched off (an F-PI of kp = ki = 0), the stroke is the
    # feed-forward's alone, -L (tau s + 1) / (tau_f s + 1) beta (eq. 17): the spec's L
    # and tau, so the same on the scaled plant to the bit, and the design model's
    # (whose feed-forward is also nominal, tuner.model.scenarios.model_plant) within 1%.
    data = _spec().model_dump()
    data["controller"].update(structure="F-PI", gains={"kp": 0.5, "ki": 0.2, "tau_f_s": 3.0})
    data["specs"]["bandwidth_ratio"], data["bounds"] = None, None
    spec = Spec.model_validate(data)
    open_loop, curve = {"kp": 0.0, "ki": 0.0, "tau_f_s": 3.0}, spec.track.curves[0]
    nominal = simulate_run(spec, open_loop, 18, curve, substeps=10)
    scaled = simulate_run(spec, open_loop, 18, curve, substeps=10, **_check_model(PERTURBED).plant_options(spec))
    np.testing.assert_array_equal(scaled.stroke_m, nominal.stroke_m)
    assert scaled.lateral_peak_mm != nominal.lateral_peak_mm  # the plant did change
    model = loop_model(spec.controller)
    inputs = scenario_inputs(build_scenario(spec, 18, curve))
    plant = model_plant(spec, 18, PERTURBED)
    design_stroke = 1e3 * float(np.max(np.abs(run_outputs(model, gain_vector(model, open_loop), plant, inputs)[1])))
    assert _relative(scaled.stroke_peak_mm, design_stroke) < TIME_AGREEMENT
    # and the stroke rate is the scaled plant's, L dtheta/dt with its own L and tau
    assert _relative(scaled.stroke_rate_peak_mm_s, nominal.stroke_rate_peak_mm_s) > TIME_AGREEMENT


@pytest.mark.parametrize(
    ("box", "corners"),
    [
        # t2000's box (lever and offset at their default [1, 1]): tau, speed, the measured
        # beta's scale and lag, 2^4
        ({}, 16),
        # the measured beta exact: tau and speed, 2 x 2
        ({"beta_scale": [1, 1], "beta_delay_s": [0, 0]}, 4),
        # a point speed interval counted once: 2 x 1 x 2 x 1 x 2 x 2
        ({"speed_scale": [1.1, 1.1], "lever_scale": [0.9, 1.1]}, 16),
        # all six intervals of width: 2^6
        ({"lever_scale": [0.9, 1.1], "sensor_offset_scale": [0.8, 1.2]}, 64),
    ],
)
def test_the_perturbed_models_are_the_corners_of_all_six_intervals(box, corners):
    spec = _spec(**box)
    perturbed = [model for model in check_models(spec) if model.name == "perturbed"]
    assert len(perturbed) == corners
    # the same corners as the design path's box (tuner.model.scenarios.box_corners)
    found = {tuple(getattr(model, name) for name in BOX_SCALES) for model in perturbed}
    assert found == {corner.as_tuple() for corner in box_corners(spec)}
    for model in perturbed:
        assert ("lever x" in model.label) == (model.lever_scale != 1), model.label


@pytest.fixture(scope="module")
def lever_box():
    """A box of the lever alone, x0.8-1.2, Ms and the stroke gated, four samples; and
    its certificate, on local processes."""
    box = {"tau_scale": [1, 1], "speed_scale": [1, 1], "lever_scale": [0.8, 1.2]}
    box.update(beta_scale=[1, 1], beta_delay_s=[0, 0])  # the measured beta exact
    spec = _spec(**box, gated_specs=["max_sensitivity", "stroke"], samples=4)
    return spec, certify_box(spec, GainsRecord(dict(GAINS)))


def test_the_certificate_searches_the_lever_and_names_its_worst_points(lever_box, capsys):
    # On the check's perturbed models at 18 km/h on R = 20 m (measured: Ms 2.198 at
    # lever x0.8, 1.800 at x1, 1.602 at x1.2; stroke 108.1, 135.1, 153.0 mm, with eq. 1's
    # sensor, the noise and the limits) Ms is worst at the short lever (a larger loop
    # gain) and the stroke at the long one (the nominal feed-forward's u / L falls short):
    # both fail, each at its own end of the interval, and the search must reach it from
    # its worst sample.
    spec, certificate = lever_box
    assert not certificate.held and certificate.samples == 4
    worst = {point.spec: point for point in certificate.worst}
    for name, end in (("max_sensitivity", 0.8), ("stroke", 1.2)):
        point = worst[name]
        assert point.lever_scale == pytest.approx(end, abs=0.01), point
        assert (point.tau_scale, point.speed_scale, point.sensor_offset_scale) == (1, 1, 1)
        # its margin is the perturbed model's at that end of the box (the certificate
        # searches that model's physics), so the search reached the end
        [corner] = [model for model in check_models(spec) if model.name == "perturbed" and model.lever_scale == end]
        [checked] = check_point(spec, corner, GAINS, 18.0)
        assert point.margin == pytest.approx(checked.margins[name], abs=1e-3), name
    # and Ms, a small-signal figure whatever the sensor and the limits, is the design
    # model's at the short lever (tuner.model.evaluate, the spec's margins) within the two
    # models' agreement
    [design] = evaluate_point(spec, GAINS, OperatingPoint(18.0, PlantModel(lever_scale=0.8))).points
    assert worst["max_sensitivity"].margin == pytest.approx(spec_margins(spec, design)["max_sensitivity"], abs=1e-3)
    document = json.loads(json.dumps(certificate.as_dict()))
    assert {entry["spec"]: entry["lever_scale"] for entry in document["worst"]} == {
        name: point.lever_scale for name, point in worst.items()
    }
    assert "lever scale over the whole box" in certificate.note and "nominal value" not in certificate.note
    assert certificate.note.endswith("beta scale 1, beta lag 0")  # the held intervals, the lag by name
    print_certificate(certificate)
    printed = capsys.readouterr().out
    ms_line = next(line for line in printed.splitlines() if line.strip().startswith("max_sensitivity:"))
    assert f"lever x{worst['max_sensitivity'].lever_scale:.4g}," in ms_line and "sensor offset x1," in ms_line
    assert "beta x1, beta delay 0 ms " in ms_line  # every scale of the box printed
    assert math.isfinite(worst["stroke"].margin) and worst["stroke"].radius_m == 20.0


def test_the_certificates_searches_fan_out_on_dask_with_the_same_answer(lever_box):
    # docs/running.md, local processes and Dask: every fan-out runs on Dask with --scheduler, results
    # identical. An in-process cluster of one worker thread: the four samples are one task
    # (tuner.gate.certify: one chunk per worker, its runs simulated together) and each
    # searched spec one more (both searches here move their point, so both worst points say "search").
    import distributed

    from tuner.runtime.executor import configure, current_settings

    spec, local = lever_box
    previous = current_settings()
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        configure(scheduler=cluster.scheduler_address, progress=False)
        try:
            on_dask = certify_box(spec, GainsRecord(dict(GAINS)))
        finally:
            configure(scheduler=previous.scheduler, progress=previous.progress)
        with distributed.Client(cluster, set_as_default=False) as client:
            executed = sum(client.run(lambda dask_worker: dask_worker.state.executed_count).values())
    assert on_dask == local
    assert local.samples == 4
    assert executed == 1 + len([point for point in local.worst if point.found_by == "search"])

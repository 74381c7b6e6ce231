"""The gate's harsh physics on the design's side (tuner/model/harsh.py, docs/model.md).

Three anchors: with the linear sensor, no noise and no limits the runs are the design
model's own (:func:`tuner.model.evaluate.run_outputs`, the one loop of tuner/model/loop.py);
the exported controller run element by element on arrays is the same controller run on
floats, one run at a time; and the harsh runs agree with the independent gate's harsh and
perturbed models (tuner/gate, RK4 on the continuous plant), noise realisation included.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.helpers import T2000_GAINS, T2000_SPEC
from tests.helpers.small_spec import LINEAR_DESIGN, noisy_spec_data, write_small_spec
from tuner.gate.gate import gains_at
from tuner.gate.points import check_models, check_point
from tuner.gate.simulate import Run as CheckRun
from tuner.model.evaluate import gain_vector, run_outputs, scenario_inputs
from tuner.model.harsh import HarshRun, controller_design, harsh_figures, sensor_noise_m
from tuner.model.loop import loop_model
from tuner.model.scenarios import NOMINAL, PlantModel, model_plant
from tuner.model.track import build_scenario
from tuner.results.controller_reference import ReferenceController
from tuner.results.gains import read_gains_file
from tuner.spec.schema import Spec, load_spec


@pytest.fixture(scope="module")
def spec() -> Spec:
    """The spec of the frozen results the tests here read (tests/data/t2000/t2000.yaml)."""
    return load_spec(T2000_SPEC)


@pytest.fixture(scope="module")
def noisy(tmp_path_factory):
    return load_spec(write_small_spec(tmp_path_factory.mktemp("harsh") / "noisy.yaml", noisy_spec_data()))


def test_without_the_harsh_effects_the_runs_are_the_design_models(noisy):
    runs = [HarshRun(LINEAR_DESIGN, speed, NOMINAL, noisy.track.curves[0]) for speed in (10.0, 14.0)]
    runs.append(HarshRun(LINEAR_DESIGN, 12.0, PlantModel(tau_scale=1.1), noisy.track.curves[0]))
    found = harsh_figures(noisy, runs, nonlinear_sensor=False, noise=False, limits=False)
    model = loop_model(noisy.controller)
    for run, figures in zip(runs, found, strict=True):
        scenario = build_scenario(noisy, run.speed_kmh * run.model.speed_scale, run.curve)
        plant = model_plant(noisy, run.speed_kmh, run.model)
        outputs = run_outputs(model, gain_vector(model, run.gains), plant, scenario_inputs(scenario))
        peaks = [1e3 * float(np.max(np.abs(row))) for row in outputs]
        mine = (figures.lateral_peak_mm, figures.stroke_peak_mm, figures.stroke_rate_peak_mm_s)
        # the same sampled-data plant and controller: to rounding (measured 1.5e-14 relative)
        assert mine == pytest.approx(peaks, rel=1e-11)


def test_the_controller_on_arrays_is_the_controller_on_floats(noisy):
    design = controller_design(noisy)
    gains = [LINEAR_DESIGN, {key: value * 0.5 for key, value in LINEAR_DESIGN.items()}]
    arrays = {key: np.array([row[key] for row in gains]) for key in LINEAR_DESIGN}
    batch = ReferenceController(design, lambda speed: arrays)
    alone = [ReferenceController(design, lambda speed, row=row: row) for row in gains]
    rng = np.random.default_rng(3)
    cuts = 0
    for _ in range(400):  # readings of a few mm: both limits cut, both anti-windup steps act
        reading, beta = rng.normal(0, 3e-3, 2), rng.normal(0, 0.05, 2)
        together = np.broadcast_to(batch.step(reading, beta, 0.0), 2)  # 0.0 until the delay line fills
        cuts += int(np.count_nonzero(batch.cut))
        for index, controller in enumerate(alone):
            assert controller.step(float(reading[index]), float(beta[index]), 0.0) == together[index]
            assert controller.cut == batch.cut[index]
    assert cuts > 100


def test_the_noise_is_the_gates_realisation(noisy):
    curve = noisy.track.curves[0]
    gate = CheckRun(noisy, LINEAR_DESIGN, 12.0, curve, sensor_noise_mm=0.2, seed=noisy.robustness.noise_seed)
    drawn = gate.loop_run().noise_m
    assert np.array_equal(sensor_noise_m(noisy, drawn.size), drawn)
    assert np.array_equal(sensor_noise_m(noisy, drawn.size + 7)[: drawn.size], drawn)  # a longer run: the same start


@pytest.mark.parametrize("corner", [1.0, 1.1])
def test_the_harsh_runs_agree_with_the_gates(noisy, corner):
    """The design's harsh run against the gate's harsh model (tau x1) and its perturbed
    corner (tau x1.1), for gains whose command the rate limit cuts every period."""
    models = check_models(noisy)
    gate_model = next(model for model in models if model.tau_scale == corner and model.name != "nominal")
    plant = PlantModel(tau_scale=corner)
    for speed in (10.0, 14.0):
        [gate] = check_point(noisy, gate_model, LINEAR_DESIGN, speed)
        [mine] = harsh_figures(noisy, [HarshRun(LINEAR_DESIGN, speed, plant, noisy.track.curves[0])])
        assert "stroke_rate" in gate.cut and mine.rate_cut_mm_s > 0
        # RK4 at 5 substeps and the gate's fine-grid peak against the design's sampled plant:
        # measured 8.9e-6 (lateral peak, tau x1.1 at 10 km/h) and 3.3e-9 (the rate asked)
        assert mine.lateral_peak_mm == pytest.approx(gate.figures.lateral_peak_mm, rel=1e-4)
        assert mine.rate_cut_mm_s == pytest.approx(gate.cut["stroke_rate"], rel=1e-6)
        if "stroke_rate" in gate.saturated:  # the corner does not gate the rate: reported at the limit
            assert gate.figures.stroke_rate_peak_mm_s == noisy.actuator.stroke_rate_limit_mm_s
        else:
            assert mine.stroke_rate_peak_mm_s == pytest.approx(gate.figures.stroke_rate_peak_mm_s, rel=1e-6)
        assert math.isfinite(mine.command_peak_mm)


def test_the_harsh_runs_agree_with_the_gate_on_t2000(spec):
    """No limit cuts t2000's committed schedule in the harsh model: the peaks agree."""
    record = read_gains_file(T2000_GAINS, spec.controller.structure, spec=spec)
    harsh = check_models(spec)[1]
    for speed in (12.0, 18.0):
        gains = gains_at(record, speed)
        gate = check_point(spec, harsh, gains, speed)
        mine = harsh_figures(spec, [HarshRun(gains, speed, NOMINAL, curve) for curve in spec.track.curves])
        for point, figures in zip(gate, mine, strict=True):
            assert not point.cut and not figures.stroke_cut and figures.rate_cut_mm_s == 0
            # measured: at most 0.008% (lateral peak at 18 km/h on R = 20 m, stroke 0.008%)
            assert figures.lateral_peak_mm == pytest.approx(point.figures.lateral_peak_mm, rel=2e-4)
            assert figures.command_peak_mm == pytest.approx(point.figures.stroke_peak_mm, rel=2e-4)

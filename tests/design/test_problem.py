"""The tuning NLP's rows (tuner.design.problem, tuner.model.samples) against second computations.

Every row is a sample of a figure the figures code takes the maximum of, so each is
pinned to the figures code's own simulation or frequency response of the loop
(tuner.model.evaluate), and each derivative to a central difference of the row itself.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from tests.helpers.small_spec import write_small_spec
from tuner.design.initial import convex_initial_design
from tuner.design.problem import ProblemData, TuningProblem, measure
from tuner.design.solve import StartProblems, run_start
from tuner.model.evaluate import evaluate_set, run_outputs, scenario_inputs, spectral_radius
from tuner.model.loop import loop_model
from tuner.model.samples import DecayBatch, FrequencyBatch, FrequencyRow, Pick, Run, RunBatch
from tuner.model.scenarios import PlantModel, ScenarioSet, model_plant
from tuner.model.track import build_scenario
from tuner.spec.schema import load_spec

PAPER = {"kp1": 0.38, "ki1": 0.15873, "kp2": 0.5, "ki2": 7.0, "tau_f_s": 3.0}  # eq. 20 of the paper


@pytest.fixture(scope="module")
def runs(spec):
    """Runs of t2000 at two speeds, nominal and a perturbed plant, with picked samples."""
    model = loop_model(spec.controller)
    runs, picks = [], []
    for point, speed in enumerate((6.0, 18.0)):
        for curve in spec.track.curves[:2]:
            for plant in (PlantModel(), PlantModel(0.7, 1.1)):
                inputs = scenario_inputs(build_scenario(spec, speed * plant.speed_scale, curve))
                runs.append(Run(point, model_plant(spec, speed, plant), inputs))
                length = inputs.shape[1]
                picks.append(Pick(len(runs) - 1, 0, np.arange(0, length, 13), 1e3))
                picks.append(Pick(len(runs) - 1, 2, np.arange(3, length // 2, 7), -2.0))
    return model, runs, picks


def _point_log_gains(point_count: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return (np.log([list(PAPER.values())] * point_count) + rng.normal(0, 0.2, (point_count, 5))).ravel()


def _assert_jacobian_is_a_central_difference(batch, arguments, columns, step: float, tolerance: float) -> None:
    """Each of ``columns`` of the batch's Jacobian against a central difference of its
    values, within ``tolerance`` relative to the difference's size (at least 1)."""
    jacobian = np.array(ca.DM(batch.jacobian_sparsity, batch.jacobian(arguments)))
    for column in columns:
        moved = np.array(arguments, float)
        moved[column] += step
        above = batch.values(moved)
        moved[column] -= 2 * step
        difference = (above - batch.values(moved)) / (2 * step)
        assert np.max(np.abs(jacobian[:, column] - difference)) <= tolerance * max(1.0, np.max(np.abs(difference)))


def test_run_samples_are_the_figures_codes_own_samples(runs):
    # the batch's recurrence of the loop matrices against CasADi's simulator of the loop step
    model, all_runs, picks = runs
    batch = RunBatch(model, all_runs, picks, 2)
    log_gains = _point_log_gains(2)
    values = batch.values(log_gains)
    expected = []
    for pick in picks:
        run = all_runs[pick.run]
        gains = np.exp(log_gains.reshape(2, 5)[run.point])
        expected.append(run_outputs(model, gains, run.plant, run.inputs)[pick.output, pick.periods] * pick.scale)
    expected = np.concatenate(expected)
    assert np.max(np.abs(values - expected)) <= 1e-10 * np.max(np.abs(expected))


@pytest.mark.parametrize("compile_kernel", ["1", "0"])
def test_run_sample_jacobian_is_a_central_difference(runs, monkeypatch, compile_kernel):
    # the forward sensitivities, in C and in numpy, against a central difference of the samples
    from tuner.model import kernels

    monkeypatch.setenv("TUNER_COMPILE", compile_kernel)
    kernels.compiled.cache_clear()
    model, all_runs, picks = runs
    batch = RunBatch(model, all_runs, picks, 2)
    log_gains = _point_log_gains(2, seed=1)
    jacobian = np.array(ca.DM(batch.jacobian_sparsity, batch.jacobian(log_gains)))
    step = 1e-6
    for column in (0, 3, 4, 6, 9):
        moved = log_gains.copy()
        moved[column] += step
        above = batch.values(moved)
        moved[column] -= 2 * step
        below = batch.values(moved)
        difference = (above - below) / (2 * step)
        assert np.max(np.abs(jacobian[:, column] - difference)) <= 1e-5 * max(1.0, np.max(np.abs(difference)))
    kernels.compiled.cache_clear()


def test_frequency_rows_are_the_loops_response_with_their_derivatives(spec):
    model = loop_model(spec.controller)
    plants = [model_plant(spec, 6.0), model_plant(spec, 18.0)]
    rows = [
        FrequencyRow(0, 0, 3.0, 1 / 1.8**2),
        FrequencyRow(1, 1, 40.0, 0.01, 0.5),
        FrequencyRow(1, 2, 0.7, -2.0, 1.0, bandwidth=0),
        FrequencyRow(0, 3, 0.2, 2.0, 0.0, bandwidth=1),
        FrequencyRow(1, 4, 6.0, 1 / 1.4**2),  # the outer loop's own |S|^2
        FrequencyRow(0, 5, 25.0, 1 / 1.6**2),  # the inner loop's alone
    ]
    batch = FrequencyBatch(model, plants, rows, 2, 2)
    arguments = np.concatenate([_point_log_gains(2, seed=2), np.log([30.0, 5.0])])
    values = batch.values(arguments)
    gains = np.exp(arguments[:10].reshape(2, 5))
    omegas = [3.0, 40.0, 0.7 * 30.0, 0.2 * 5.0, 6.0, 25.0]
    for value, row, omega in zip(values, rows, omegas, strict=True):
        response = float(model.frequency(gains[row.point], plants[row.point], omega)[row.output])
        assert value == pytest.approx(row.scale * response + row.offset, rel=1e-12, abs=1e-14)
    _assert_jacobian_is_a_central_difference(batch, arguments, range(arguments.size), 1e-6, 1e-5)


def test_decay_row_is_the_spectral_radius_and_its_derivative(spec):
    model = loop_model(spec.controller)
    plants = [model_plant(spec, 6.0), model_plant(spec, 12.0)]
    radius, scale = math.exp(-0.01 / 20.0), 1 - math.exp(-0.01 / 20.0)
    batch = DecayBatch(model, plants, [0, 1], [radius, 1.0], 2, scale)
    log_gains = _point_log_gains(2, seed=3)
    values = batch.values(log_gains)
    gains = np.exp(log_gains.reshape(2, 5))
    for value, point, limit in zip(values, (0, 1), (radius, 1.0), strict=True):
        rho = spectral_radius(model, gains[point], plants[point])  # numpy's eigenvalues of the loop matrix
        assert value == pytest.approx(1 + (rho - limit) / scale, rel=1e-9)
    _assert_jacobian_is_a_central_difference(batch, log_gains, range(log_gains.size), 1e-7, 1e-4)


def test_the_rows_bound_the_figures_where_the_windows_hold_the_peaks(spec):
    # at the paper's gains the windows hold every run's peak: the largest lateral row is
    # the figures code's lateral peak itself, to rounding
    scenarios = ScenarioSet.of_spec(spec, [12.0])
    data = ProblemData(spec, scenarios)
    measured = measure(data, (PAPER,))
    problem = TuningProblem(data, measured.windows)
    start = problem.start_vector((PAPER,), measured)
    figures = evaluate_set(spec, scenarios, (PAPER,))[0]
    worst = max(point.lateral_peak_mm for point in figures.points)
    # the epigraph starts at the largest objective row: the worst lateral peak over its limit
    assert start[-2] * spec.specs.lateral_peak_mm == pytest.approx(worst, rel=1e-9)


def test_one_start_is_verified_by_the_figures_code(tmp_path):
    spec = load_spec(write_small_spec(tmp_path / "small.yaml"))
    problems = StartProblems(spec, ScenarioSet.of_spec(spec))
    record, evaluations = run_start(spec, problems, "convex", None)
    assert record.passed
    assert all(point.passed for evaluation in evaluations for point in evaluation.points)
    start = evaluate_set(spec, problems.scenarios, (convex_initial_design(spec),))
    start_peak = max(point.lateral_peak_mm for evaluation in start for point in evaluation.points)
    assert record.objective <= start_peak


def test_a_start_past_its_deadline_runs_no_solve(tmp_path):
    spec = load_spec(write_small_spec(tmp_path / "small.yaml"))
    problems = StartProblems(spec, ScenarioSet.of_spec(spec))
    record, _ = run_start(spec, problems, "spec", ({"kp1": 1.0, "ki1": 0.1, "kp2": 0.5, "ki2": 7, "tau_f_s": 1},), 0.0)
    assert record.iterations == 0
    assert record.ipopt_status == "Maximum_WallTime_Exceeded"


def test_runs_simulated_in_shares_give_the_same_numbers(runs, monkeypatch):
    # a batch whose outputs exceed a share is simulated a share of its runs at a time: bit for bit
    from tuner.model import samples

    model, all_runs, picks = runs
    log_gains = _point_log_gains(2, seed=2)
    whole = RunBatch(model, all_runs, picks, 2)
    expected = whole.values(log_gains), whole.jacobian(log_gains)
    monkeypatch.setattr(samples, "_SHARE_BYTES", 1)  # one run a share
    monkeypatch.setattr(samples, "_INPUTS_HELD", 1)  # its inputs laid out at each evaluation
    shared = RunBatch(model, all_runs, picks, 2)
    assert shared.inputs is None
    assert len(shared._shares(True)) == len(shared.order) > 1
    assert np.array_equal(shared.values(log_gains), expected[0])
    assert np.array_equal(shared.jacobian(log_gains), expected[1])

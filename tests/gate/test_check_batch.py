"""The gate's runs simulated together are the runs simulated alone (tuner/gate/integrate.py).

:func:`tuner.gate.simulate.simulate_runs` steps every run of a batch at once, one array
element per run. Batching must not couple runs: each run of a mixed batch (other gains,
plants, speeds, curves, lengths, sensors, limits, noise, a divergence and a step) must
give what it gives alone, and the batch must give what the scalar loop it replaced gave.
"""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest

import tuner.gate.points
from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.gate.integrate import BATCH_FROM
from tuner.gate.points import CheckModel, check_point, check_points
from tuner.gate.simulate import Run, Simulation, simulate_run, simulate_runs, step_overshoot_pct, step_run
from tuner.spec.schema import load_spec

# tests/gate/test_gate.py's gains, tuned by `tuner tune` on tests/helpers/small_spec.py's spec
_GAINS = {"kp1": 2.922938798, "ki1": 9.885332843, "kp2": 0.693481796, "ki2": 14.85922887, "tau_f_s": 0.05}
_UNSTABLE = {"kp1": 500.0, "ki1": 500.0, "kp2": 500.0, "ki2": 500.0, "tau_f_s": 1.0}  # far past any margin
_PAPER = {"kp1": 0.38, "ki1": 0.15873, "kp2": 0.5, "ki2": 7.0, "tau_f_s": 3.0}  # the paper's eq. 20, tau_f = 3 s


@pytest.fixture(scope="module")
def specs(tmp_path_factory):
    """The small spec, one with a second, longer curve and a stroke-rate limit these gains
    exceed, and that one with a stroke limit they exceed too."""
    directory = tmp_path_factory.mktemp("batch")
    data = small_spec_data()
    data["track"]["curves"].append({"radius_m": 129, "angle_deg": 11})  # a longer run (specs/t2000.yaml's curve)
    data["actuator"]["stroke_rate_limit_mm_s"] = 40  # below the ~65 mm/s these gains ask for
    two = load_spec(write_small_spec(directory / "two.yaml", data))
    data["actuator"]["stroke_limit_mm"] = 30  # below the ~53 mm these gains ask for
    tight = load_spec(write_small_spec(directory / "tight.yaml", data))
    return load_spec(write_small_spec(directory / "small.yaml")), two, tight


def _same(batched: Simulation, alone: Simulation) -> None:
    for field in fields(Simulation):
        mine, theirs = getattr(batched, field.name), getattr(alone, field.name)
        if isinstance(theirs, np.ndarray):
            assert mine.shape == theirs.shape, field.name
            np.testing.assert_allclose(mine, theirs, rtol=1e-12, atol=0, err_msg=field.name)
        elif isinstance(theirs, float) and math.isinf(theirs):
            assert mine == theirs, field.name
        else:
            assert mine == pytest.approx(theirs, rel=1e-12, abs=0), field.name


def test_a_mixed_batch_gives_each_run_as_alone(specs):
    small, two, tight = specs
    short, long = two.track.curves
    runs = [
        Run(small, _GAINS, 12.0, small.track.curves[0], substeps=4),
        Run(two, _GAINS, 12.0, short, substeps=4, nonlinear_sensor=True, saturate=True),  # the rate limit cuts
        Run(tight, _GAINS, 12.0, short, substeps=4, saturate=True),  # the stroke limit cuts too
        Run(two, _UNSTABLE, 12.0, short, substeps=4, nonlinear_sensor=True, divergence_m=1.0),  # diverges
        Run(two, _PAPER, 15.0, long, substeps=4, sensor_noise_mm=0.2, seed=3, plant_tau_s=0.03),
        Run(two, _GAINS, 12.0, short, substeps=4, plant_lever_m=0.9, plant_sensor_offset_m=0.3, speed_scale=1.1),
        Run(two, _GAINS, 12.0, short, substeps=4, sensor_noise_mm=0.2, seed=4, nonlinear_sensor=True),
        step_run(small, _GAINS, 12.0, substeps=4, plant_tau_s=0.03),
        Run(two, _PAPER, 6.0, long, substeps=4, nonlinear_sensor=True, saturate=True, sensor_noise_mm=0.2, seed=5),
        Run(small, _PAPER, 18.0, small.track.curves[0], substeps=4, saturate=True),
        step_run(two, _PAPER, 15.0, substeps=4),
        Run(small, _GAINS, 12.0, small.track.curves[0], substeps=3),  # another loop shape: its own batch
    ]
    # the runs of one shape step on arrays together; alone, a run steps on floats (tuner.gate.integrate)
    assert sum(run.substeps == 4 for run in runs) >= BATCH_FROM
    batched = simulate_runs(runs)
    alone = [simulate_runs([run])[0] for run in runs]
    lengths = {simulation.y_m.size for simulation in alone}
    assert len(lengths) >= 8  # runs of different lengths share the batch
    assert [simulation.diverged for simulation in alone] == [False, False, False, True] + [False] * 8
    # the controller's limits cut these runs' commands (tuner.gate.integrate); the others run free
    assert alone[1].rate_cut_mm_s > 40 and not alone[1].stroke_cut
    assert alone[2].stroke_cut and alone[2].command_peak_mm > 30
    assert alone[2].stroke_peak_mm == pytest.approx(30, rel=1e-12)
    cut = [simulation.stroke_cut or simulation.rate_cut_mm_s > 0 for simulation in alone]
    assert cut == [False, True, True] + [False] * 9
    for mine, theirs in zip(batched, alone, strict=True):
        _same(mine, theirs)
    # in reverse order too: a run's place in the batch changes nothing
    for mine, theirs in zip(simulate_runs(runs[::-1]), alone[::-1], strict=True):
        _same(mine, theirs)


def test_the_batch_gives_the_scalar_loop_s_numbers(specs):
    small = specs[0]
    curve = small.track.curves[0]
    # reference values: the scalar fixed-step RK4 loop this batch replaced (tuner/gate/simulate.py at
    # commit f93252b, `_run`), run on tests/helpers/small_spec.py's spec with these gains and options
    linear = simulate_run(small, _GAINS, 12.0, curve, substeps=4)
    assert linear.y_m.size == 3797
    assert linear.lateral_peak_mm == pytest.approx(0.6740343536194994, rel=1e-12)
    assert linear.stroke_peak_mm == pytest.approx(52.652062264911926, rel=1e-12)
    assert linear.stroke_rate_peak_mm_s == pytest.approx(64.55763479166754, rel=1e-12)
    options = {"plant_tau_s": 0.03, "plant_lever_m": 0.8, "plant_sensor_offset_m": 0.4, "speed_scale": 1.1}
    harsh = simulate_run(
        small,
        _GAINS,
        12.0,
        curve,
        substeps=4,
        nonlinear_sensor=True,
        saturate=True,
        sensor_noise_mm=0.2,
        seed=7,
        **options,
    )
    assert harsh.y_m.size == 3537
    assert harsh.lateral_peak_mm == pytest.approx(1.0358434462241726, rel=1e-12)
    assert harsh.stroke_peak_mm == pytest.approx(54.22713276136518, rel=1e-12)
    assert harsh.stroke_rate_peak_mm_s == pytest.approx(96.32113701205469, rel=1e-12)
    diverged = simulate_run(small, _UNSTABLE, 12.0, curve, substeps=4, nonlinear_sensor=True)
    # where an unstable run stops is not the scalar loop's: it stopped at 976 grid points (y = -0.113 m)
    # with the state-space blocks, and the velocity-form blocks (docs/model.md, the exported
    # controller) round differently, which the growing oscillation through the nonlinear sensor
    # amplifies; stopped by its command beyond 1e6 m either way (this commit's numbers)
    assert diverged.diverged and diverged.y_m.size == 1104
    assert diverged.y_m[-1] == pytest.approx(0.3263970069864672, rel=1e-9)
    assert step_overshoot_pct(small, _GAINS, 12.0, substeps=4) == pytest.approx(19.998724346971876, rel=1e-12)


def test_points_checked_together_are_the_points_checked_alone(specs, monkeypatch):
    two = specs[1]
    harsh = CheckModel("harsh", nonlinear_sensor=True, exact_geometry=True, saturate=True)
    corner = CheckModel("perturbed", tau_scale=1.3, speed_scale=0.9, saturate=True, gated=frozenset({"stable"}))
    tasks = [
        (two, CheckModel("nominal"), _GAINS, 12.0, None),
        (two, harsh, _GAINS, 9.0, None),
        (two, corner, _PAPER, 15.0, None),
        (two, CheckModel("nominal"), _UNSTABLE, 12.0, None),  # unstable: no run, every figure infinite
        (two, harsh, _PAPER, 6.0, None),
        (two, corner, _GAINS, 12.0, two.track.curves[1:]),
    ]
    batches = []

    def recorded(runs):
        batches.append(len(runs))
        return simulate_runs(runs)

    monkeypatch.setattr(tuner.gate.points, "simulate_runs", recorded)
    together = check_points(tasks)
    assert batches[0] >= BATCH_FROM  # every stable point's step and curves: one batch, on arrays
    for task, points in zip(tasks, together, strict=True):
        assert points == check_point(*task)
    assert not together[3][0].passed and together[3][0].failing[0] == "stable"

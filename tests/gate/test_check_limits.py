"""The gate's limited controller is the exported controller (tuner/gate/integrate.py).

The harsh and corner models run the controller's own stroke and rate limits and its
anti-windup (docs/model.md, the exported controller, steps 3, 6 and 7), written a second
time in the gate from that text. Driven by the same open drive (the same error, ``beta``
and ``theta`` every period), its limited commands equal those of
:class:`tuner.results.controller_reference.ReferenceController`, the export's reference,
for every structure and topology; without either anti-windup step they would not. A run
that no limit cuts has exactly the figures of the unlimited run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.gate.controller import Controller
from tuner.gate.integrate import _ArrayPlant, _FloatPlant
from tuner.gate.simulate import Run, simulate_run
from tuner.results.controller_law import ControllerDesign
from tuner.results.controller_reference import ReferenceController
from tuner.spec.schema import Discretization, Structure, load_spec

# tests/gate/test_gate.py's gains (F-PII and PII), tuned by `tuner tune` on tests/helpers/small_spec.py's spec;
# F-PI's: its kp1, ki1 and tau_f_s
_GAINS = {"kp1": 2.922938798, "ki1": 9.885332843, "kp2": 0.693481796, "ki2": 14.85922887, "tau_f_s": 0.05}
_STRUCTURES = [
    ("F-PII", "series"),
    ("F-PII", "cascade"),
    ("F-PI", "series"),
    ("PII", "series"),
    ("PII", "cascade"),
]
_STROKE_MM, _RATE_MM_S = 2.0, 40.0  # small enough that 1 mm of error drives the command into both
_PERIODS = 400  # 4 s at Ts = 10 ms
_AGREEMENT_M = 1e-15  # measured: at most 5.7e-17 m (F-PII cascade, backward Euler; python-control's coefficients
# against the reference's own discretisation, then the same arithmetic)


def _gains(structure: str) -> dict[str, float]:
    if structure == "F-PI":
        return {"kp": _GAINS["kp1"], "ki": _GAINS["ki1"], "tau_f_s": _GAINS["tau_f_s"]}
    if structure == "PII":
        return {key: _GAINS[key] for key in ("kp1", "ki1", "kp2", "ki2")}
    return dict(_GAINS)


def _drive() -> np.ndarray:
    """Rows ``(error_m, beta_rad, theta_rad)``: 2 s of a 1 mm error, then 2 s of -1 mm, with a
    slow ``beta`` (25 mrad, P/2R at R = 20 m) and a small ``theta`` so that the feed-forward
    and the cascade's angle loop both take part."""
    times = np.arange(_PERIODS) * 0.01
    error = np.where(times < 2.0, 1e-3, -1e-3)
    return np.column_stack([error, 0.025 * np.sin(0.8 * times), 0.004 * np.sin(3.0 * times)])


def _spec(tmp_path, structure: str, topology: str, method: str, limits: tuple[float, float] | None = None):
    """The small spec with this controller and the limits ``(stroke mm, rate mm/s)``,
    by default :data:`_STROKE_MM` and :data:`_RATE_MM_S`."""
    data = small_spec_data(structure, topology, method)
    stroke, rate = limits or (_STROKE_MM, _RATE_MM_S)
    data["actuator"].update(stroke_limit_mm=stroke, stroke_rate_limit_mm_s=rate)
    return load_spec(write_small_spec(tmp_path / f"{structure}-{topology}-{method}-{stroke}-{rate}.yaml", data))


def _gate_commands(runs, drive: np.ndarray, floats: bool) -> tuple[np.ndarray, ...]:
    """The gate's limited commands (m), whether the stroke limit cut each and the rate
    (m/s) each asked for where the rate limit cut it (0 where nothing is limited): one row
    a period, one column a run."""
    shape = runs[0].shape
    loops = [run.loop_run() for run in runs]
    plant = _FloatPlant(loops, shape.substeps) if floats else _ArrayPlant(loops, shape.substeps)
    controller = Controller(shape, loops, plant)
    rows = []
    for error, beta, theta in drive:
        signals = (float(error), float(beta), float(theta))
        if not floats:
            signals = tuple(np.full(len(loops), value) for value in signals)
        _, limited, stroke_cut, rate_asked = controller.update(*signals)
        rows.append((limited, 0.0 if stroke_cut is None else stroke_cut, 0.0 if rate_asked is None else rate_asked))
    return tuple(np.array(column, float).reshape(len(drive), -1) for column in zip(*rows, strict=True))


def _reference_commands(spec, gains, drive: np.ndarray, **options) -> np.ndarray:
    control, actuator = spec.controller, spec.actuator
    design = ControllerDesign(
        structure=control.structure,
        topology=control.topology,
        sample_time_s=control.sample_time_s,
        delay_samples=control.delay_samples,
        discretization=control.discretization,
        feedforward=control.feedforward,
        tau_ff_s=actuator.time_constant_s,
        lever_ff_m=spec.vehicle.lever_m,
        stroke_limit_m=None if actuator.stroke_limit_mm is None else actuator.stroke_limit_mm / 1e3,
        stroke_rate_limit_m_s=None
        if actuator.stroke_rate_limit_mm_s is None
        else actuator.stroke_rate_limit_mm_s / 1e3,
    )
    controller = ReferenceController(design, lambda speed_kmh: gains, **options)
    commands = []  # the gate's controller gives the limited command before the delay line: command_m
    for error, beta, theta in drive:
        controller.step(-error, beta, 12.0, theta)
        commands.append(controller.command_m)
    return np.array(commands)


@pytest.mark.parametrize("method", [method.value for method in Discretization])
@pytest.mark.parametrize(("structure", "topology"), _STRUCTURES, ids=lambda value: value)
def test_the_gates_limited_controller_is_the_exported_reference(tmp_path, structure, topology, method):
    spec, gains, drive = _spec(tmp_path, structure, topology, method), _gains(structure), _drive()
    run = Run(spec, gains, 12.0, spec.track.curves[0], substeps=2, saturate=True)
    gate, stroke_cuts, rates_asked = (column[:, 0] for column in _gate_commands([run], drive, floats=True))
    expected = _reference_commands(spec, gains, drive)
    assert float(np.max(np.abs(gate - expected))) <= _AGREEMENT_M
    # both limits cut the command: at the stroke limit, and by the rate step a period
    limit, step = _STROKE_MM / 1e3, _RATE_MM_S / 1e3 * 0.01
    assert np.sum(stroke_cuts) >= 50 and np.all(np.abs(gate[stroke_cuts > 0]) == limit)
    cut_by_rate = rates_asked > 0
    assert np.sum(cut_by_rate) >= 2 and np.all(rates_asked[cut_by_rate] > _RATE_MM_S / 1e3)
    changes = np.abs(np.diff(np.concatenate([[0.0], gate])))
    assert np.allclose(changes[cut_by_rate], step, rtol=1e-12, atol=0)
    # both anti-windup steps act: without them the reference is another controller
    unwound = _reference_commands(spec, gains, drive, anti_windup=False)
    assert float(np.max(np.abs(unwound - gate))) > 1e-4
    if Structure(structure) is not Structure.F_PI:
        tracked_only = _reference_commands(spec, gains, drive, first_block_hold=False)
        assert float(np.max(np.abs(tracked_only - gate))) > 1e-4


@pytest.mark.parametrize(("structure", "topology"), [("F-PII", "series"), ("PII", "cascade")], ids=str)
def test_limited_runs_on_arrays_are_the_runs_on_floats(tmp_path, structure, topology):
    # a batch mixing limited and unlimited runs of one shape: each column is its run alone
    spec = _spec(tmp_path, structure, topology, "tustin")
    gains, drive = _gains(structure), _drive()
    runs = [Run(spec, gains, 12.0, spec.track.curves[0], substeps=2, saturate=limited) for limited in (True, False)]
    runs *= 5
    together = _gate_commands(runs, drive, floats=False)
    for index, run in enumerate(runs):
        alone = _gate_commands([run], drive, floats=True)
        for batched, single in zip(together, alone, strict=True):
            assert np.array_equal(batched[:, index], single[:, 0])
    assert np.sum(together[1][:, 0]) > 0 and np.sum(together[2][:, 0] > 0) > 0  # the limited run is cut
    assert np.sum(together[1][:, 1]) == 0 and np.sum(together[2][:, 1]) == 0  # the free one never


def test_a_run_no_limit_cuts_is_the_unlimited_run(tmp_path):
    # the small spec's 150 mm and 250 mm/s are far above the ~53 mm and ~65 mm/s these gains ask for
    spec = _spec(tmp_path, "F-PII", "series", "backward_euler", limits=(150.0, 250.0))  # tests/helpers/small_spec.py's
    options = {"substeps": 4, "nonlinear_sensor": True, "sensor_noise_mm": 0.2, "seed": 3}
    free = simulate_run(spec, _GAINS, 12.0, spec.track.curves[0], **options)
    limited = simulate_run(spec, _GAINS, 12.0, spec.track.curves[0], saturate=True, **options)
    assert free.stroke_peak_mm < spec.actuator.stroke_limit_mm
    assert free.stroke_rate_peak_mm_s < spec.actuator.stroke_rate_limit_mm_s
    for name in ("y_m", "stroke_m", "stroke_rate_m_s"):
        assert np.array_equal(getattr(limited, name), getattr(free, name)), name
    assert limited.lateral_peak_mm == free.lateral_peak_mm
    assert limited.command_peak_mm == limited.stroke_peak_mm == free.stroke_peak_mm
    assert not limited.stroke_cut and limited.rate_cut_mm_s == 0.0
    assert math.isfinite(free.command_peak_mm) and free.command_peak_mm == free.stroke_peak_mm


@pytest.mark.parametrize("stroke_mm", [30.0, 150.0])
def test_the_limits_cut_a_closed_loop_run_and_its_records_say_so(tmp_path, stroke_mm):
    # these gains ask for ~53 mm and ~65 mm/s on the small spec's curve: a 20 mm/s rate limit
    # cuts the command, and a 30 mm stroke limit too
    rate_mm_s = 20.0
    spec = _spec(tmp_path, "F-PII", "series", "backward_euler", limits=(stroke_mm, rate_mm_s))
    free = simulate_run(spec, _GAINS, 12.0, spec.track.curves[0], substeps=4)
    limited = simulate_run(spec, _GAINS, 12.0, spec.track.curves[0], substeps=4, saturate=True)
    assert free.stroke_peak_mm > 50 and free.stroke_rate_peak_mm_s > 60
    # the applied stroke is the limited command: within the stroke limit, a rate step a period at most
    applied = limited.stroke_m[::4]
    assert 1e3 * float(np.max(np.abs(applied))) <= stroke_mm * (1 + 1e-15)
    assert 1e3 * float(np.max(np.abs(np.diff(applied)))) <= rate_mm_s * 0.01 * (1 + 1e-12)
    assert limited.rate_cut_mm_s > rate_mm_s
    assert limited.stroke_cut is (stroke_mm < 50)
    if limited.stroke_cut:
        assert limited.stroke_peak_mm == pytest.approx(stroke_mm, rel=1e-15)
        assert limited.command_peak_mm > stroke_mm  # the command before the limit exceeds it
    assert limited.command_peak_mm >= limited.stroke_peak_mm


@pytest.mark.parametrize("form", ["two_degree_of_freedom", "reference"])
@pytest.mark.parametrize("method", [method.value for method in Discretization])
def test_the_gates_cascade_feedforward_is_the_exported_reference_without_limits(tmp_path, form, method):
    # eq. 17 at the stroke with the predicted angle on the inner reference, or the
    # reference-only path: the gate (python-control's coefficients, its own actuator model)
    # against the exported law, limits off
    data = small_spec_data("F-PII", "cascade", method)
    data["controller"]["feedforward"] = form
    data["actuator"].update(stroke_limit_mm=None, stroke_rate_limit_mm_s=None)
    spec = load_spec(write_small_spec(tmp_path / f"{form}-{method}.yaml", data))
    gains, drive = _gains("F-PII"), _drive()
    run = Run(spec, gains, 12.0, spec.track.curves[0], substeps=2)
    gate = _gate_commands([run], drive, floats=True)[0][:, 0]
    expected = _reference_commands(spec, gains, drive)
    assert float(np.max(np.abs(gate))) > 1e-3
    assert float(np.max(np.abs(gate - expected))) <= 1e-12 * float(np.max(np.abs(gate)))

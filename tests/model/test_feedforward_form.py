"""The cascade's feed-forward form, the measured beta's lag, and the one loop of series.

- The two-degree-of-freedom cascade F-PII (eq. 17 at the stroke, the actuator model's
  angle on the inner reference) rejects the curve entry better than the reference-only
  path with the same gains, in the design model and in the gate's own simulation alike:
  a property of the loop, measured here, not pinned.
- A lag ``delta`` of the measured beta adds about ``delta V^2 / (P R ki1)`` to the lateral
  peak: the curve entry's ``beta`` ramps at ``V^2 t / (P R)`` (eq. 4 differentiated), the
  lag leaves ``delta`` times that ramp uncancelled, a ramp disturbance on the angle, and the
  outer PI's integrator settles it at ``delta V^2 / (P R ki1)`` (final value theorem on a
  ramp through one integrator).
- In series the printed bandwidth is the one loop's ``L / (1 + L)``, ``L = z^-d C1 C2 P_y``,
  recomputed here with python-control.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.gate.simulate import simulate_run
from tuner.model.evaluate import evaluate, evaluate_point
from tuner.model.scenarios import NOMINAL, OperatingPoint, PlantModel
from tuner.spec.schema import Feedforward, Spec, load_spec

# specs/t2000.yaml's gains at its 18 km/h breakpoint as the reference-only cascade was
# tuned to them (fixed here: the property holds for a given gain set, not for the live
# results directory's)
GAINS_18 = {
    "kp1": 1.298317427298009,
    "ki1": 2.5181674427259826,
    "kp2": 0.25398891510578964,
    "ki2": 18.840511061679635,
    "tau_f_s": 0.05,
}


@pytest.fixture(scope="module")
def t2000() -> Spec:
    return load_spec("specs/t2000.yaml")


def _with_form(spec: Spec, form: Feedforward) -> Spec:
    controller = spec.controller.model_copy(update={"feedforward": form})
    return spec.model_copy(update={"controller": controller})


def _design_peak(spec: Spec, model: PlantModel = NOMINAL) -> float:
    curve = spec.track.curves[0]  # R = 20 m
    return evaluate_point(spec, GAINS_18, OperatingPoint(18.0, model), [curve]).points[0].lateral_peak_mm


def _gate_peak(spec: Spec, **options: float) -> float:
    return simulate_run(spec, GAINS_18, 18.0, spec.track.curves[0], **options).lateral_peak_mm


def test_two_degrees_of_freedom_reject_the_curve_entry_better_than_the_reference_path(t2000) -> None:
    two_dof = _with_form(t2000, Feedforward.TWO_DEGREE_OF_FREEDOM)
    reference = _with_form(t2000, Feedforward.REFERENCE)
    design = (_design_peak(two_dof), _design_peak(reference))
    gate = (_gate_peak(two_dof), _gate_peak(reference))
    assert design[0] < design[1] and gate[0] < gate[1]
    # the two implementations agree on each form (the sampled-data loop, docs/model.md)
    for modelled, simulated in zip(design, gate, strict=True):
        assert modelled == pytest.approx(simulated, rel=1e-2)


@pytest.mark.parametrize("lag_periods", [0.5, 1.0])
def test_a_lag_of_the_measured_beta_adds_what_the_ramp_through_one_integrator_predicts(t2000, lag_periods) -> None:
    lag_s = lag_periods * t2000.controller.sample_time_s
    speed_m_s = 18.0 / 3.6
    radius_m = t2000.track.curves[0].radius_m
    predicted_mm = 1e3 * lag_s * speed_m_s**2 / (t2000.vehicle.wheelbase_m * radius_m * GAINS_18["ki1"])
    design = _design_peak(t2000, PlantModel(beta_delay_s=lag_s)) - _design_peak(t2000)
    gate = _gate_peak(t2000, beta_delay_s=lag_s) - _gate_peak(t2000)
    assert design == pytest.approx(predicted_mm, rel=0.15)
    assert gate == pytest.approx(predicted_mm, rel=0.15)


def test_a_scale_error_of_the_measured_beta_leaves_its_share_of_beta_uncancelled(t2000) -> None:
    # either sign of the error raises the peak, in both implementations
    nominal_design, nominal_gate = _design_peak(t2000), _gate_peak(t2000)
    for scale in (0.98, 1.02):
        assert _design_peak(t2000, PlantModel(beta_scale=scale)) > nominal_design
        assert _gate_peak(t2000, beta_scale=scale) > nominal_gate


def _highest_half_power_crossing(closed: control.TransferFunction, sample_time_s: float) -> float:
    """The highest frequency (rad/s) where ``|T|`` falls through ``1/sqrt(2)``, refined by bisection."""
    omegas = np.geomspace(1e-3, math.pi / sample_time_s, 20000)
    magnitude = np.abs(closed(np.exp(1j * omegas * sample_time_s)))
    above = magnitude >= 1 / math.sqrt(2)
    index = int(np.flatnonzero(above[:-1] & ~above[1:])[-1])
    low, high = omegas[index], omegas[index + 1]
    for _ in range(60):
        middle = (low + high) / 2
        if abs(closed(np.exp(1j * middle * sample_time_s))) >= 1 / math.sqrt(2):
            low = middle
        else:
            high = middle
    return (low + high) / 2


def test_series_prints_the_bandwidth_of_its_one_loop(tmp_path) -> None:
    data = small_spec_data("F-PII", "series")
    data["specs"]["bandwidth_definition"] = "separation"  # the highest crossing
    spec = load_spec(write_small_spec(tmp_path / "series.yaml", data))
    gains = {"kp1": 3.6, "ki1": 1.6, "kp2": 0.49, "ki2": 17.6, "tau_f_s": 5.6}
    [point] = evaluate(spec, gains).points
    assert point.inner_bandwidth_rad_s is None and point.bandwidth_ratio is None
    ts, speed_m_s = spec.controller.sample_time_s, point.speed_kmh / 3.6
    tau, lever, offset = spec.actuator.time_constant_s, spec.vehicle.lever_m, spec.vehicle.sensor_offset_m
    plant = control.sample_system(control.tf([offset, speed_m_s], [lever * tau, lever, 0.0]), ts, method="zoh")
    outer = control.sample_system(control.tf([gains["kp1"], gains["ki1"]], [1.0, 0.0]), ts, method="backward_diff")
    inner = control.sample_system(control.tf([gains["kp2"], gains["ki2"]], [1.0, 0.0]), ts, method="backward_diff")
    delay = control.tf([1.0], [1.0, 0.0], ts)
    closed = control.feedback(delay * outer * inner * plant, 1)
    assert point.outer_bandwidth_rad_s == pytest.approx(_highest_half_power_crossing(closed, ts), rel=1e-6)

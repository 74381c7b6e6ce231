"""The paper's numbers and closed forms, reproduced by the tool.

(a) The actuator time constant, which the paper does not give, against its inner
bandwidth (section 4). (b) The steady-state errors of eqs. 14 and 19 under the
unbounded quadratic disturbance (Figs. 10 and 11, upper plots), in the tool's
figures and in long time-domain runs. (c) The paper's remark (section 4) that the
error grows as V^2 and as 1/R, split into what holds exactly and what only roughly.
"""

from __future__ import annotations

import math
from pathlib import Path

import control
import numpy as np
import pytest
from scipy.optimize import brentq

from tests.helpers import paper_form, variant
from tuner.core.units import kmh_to_m_s
from tuner.gate.linear import closed_loop_radius
from tuner.gate.simulate import simulate_run
from tuner.model.evaluate import (
    design_plant,
    evaluate,
    gain_vector,
    run_outputs,
    scenario_inputs,
    spectral_radius,
    steady_state_error_m,
)
from tuner.model.loop import loop_model
from tuner.model.track import build_scenario
from tuner.spec.schema import Spec, Structure, Topology, load_spec

SPEC_PATH = Path(__file__).resolve().parents[2] / "specs" / "t2000.yaml"


@pytest.fixture(scope="module")
def spec() -> Spec:
    """specs/t2000.yaml in the form the paper analyses (conftest.paper_form: the blocks in
    series, the ratio by first crossings): the paper's equations are of that form."""
    return paper_form(load_spec(SPEC_PATH))


PAPER_SPEED_KMH = 6  # section 4: eq. 20 and Figs. 10-11 are at 6 km/h
PAPER_INNER_BANDWIDTH_RAD_S = 7.36  # section 4, eq. 20 gains at 6 km/h
EQ20_PII = {"kp1": 0.38, "ki1": 0.15873, "kp2": 0.5, "ki2": 7.0}  # eq. 20: C1 = 0.38 + 1/(6.3 s), C2 = 0.5 + 7/s
FIG11_F_PI = {"kp": 0.5, "ki": 7.0, "tau_f_s": 3.0}  # Fig. 11: C = 0.5 + 7/s; tau_f = 3 s (section 4)
HALF_POWER = 1 / math.sqrt(2)  # docs/model.md, the loop: -3 dB of |T|, T(0) = 1


STRUCTURES = {
    "PII": ({"structure": "PII", "gains": EQ20_PII}, None),
    "F-PI": ({"structure": "F-PI", "gains": FIG11_F_PI}, {"bandwidth_ratio": None}),
    "F-PII": ({}, None),  # the default spec: eq. 20 gains with tau_f = 3 s
}


def structure_spec(spec: Spec, name: str, track=None) -> Spec:
    controller, specs = STRUCTURES[name]
    return variant(spec, controller=controller, specs=specs, track=track)


def relative(value: float, reference: float) -> float:
    return abs(value - reference) / abs(reference)


def plant_constant(spec: Spec, speed_kmh: float, radius_m: float) -> float:
    """``K0 = V^2 L / (P R)`` (m/s^2 of stroke), below eq. 13."""
    return kmh_to_m_s(speed_kmh) ** 2 * spec.vehicle.lever_m / (spec.vehicle.wheelbase_m * radius_m)


# -- (a) the actuator time constant ---------------------------------------------------


def continuous_inner_bandwidth_rad_s(tau_s: float, lever_m: float) -> float:
    """-3 dB bandwidth of ``C2 G2 / (1 + C2 G2)`` (eq. 7, eq. 20's C2), continuous and without
    dead time as the paper computes it (section 4), by python-control."""
    inner = control.feedback(control.tf([0.5, 7.0], [1.0, 0.0]) * control.tf([1.0], [lever_m * tau_s, lever_m]), 1)
    omegas = np.geomspace(1e-2, 1e3, 2000)

    def excess(omega):
        return np.abs(inner(1j * np.asarray(omega))) - HALF_POWER

    first = int(np.nonzero(excess(omegas) < 0)[0][0])
    return brentq(lambda w: float(excess(w)), omegas[first - 1], omegas[first], xtol=1e-12)


def sampled_inner_bandwidth_rad_s(tau_s: float, spec: Spec) -> float:
    """First -3 dB crossing of ``T_inner = L / (1 + L)``, ``L = z^-d C2 G2_zoh``, of the sampled
    loop the tool reports (eq. 7's actuator by zero-order hold, eq. 20's C2 by the spec's
    backward differences, the spec's delay), by python-control."""
    ts, lever = spec.controller.sample_time_s, spec.vehicle.lever_m
    angle = control.sample_system(control.tf([1.0], [lever * tau_s, lever]), ts, method="zoh")
    pi = control.sample_system(control.tf([0.5, 7.0], [1.0, 0.0]), ts, method="backward_diff")
    delay = control.tf([1.0], [1.0] + [0.0] * spec.controller.delay_samples, ts)
    inner = control.feedback(delay * pi * angle, 1)

    def excess(omega):
        return np.abs(inner(np.exp(1j * np.asarray(omega) * ts))) - HALF_POWER

    omegas = np.geomspace(1e-2, math.pi / ts, 4000)
    first = int(np.nonzero(excess(omegas) < 0)[0][0])
    return brentq(lambda w: float(excess(w)), omegas[first - 1], omegas[first], xtol=1e-12)


def _roots(bandwidth) -> tuple[float, float]:
    """The two taus (s) at which ``bandwidth(tau)`` is the paper's 7.36 rad/s."""
    grid = np.geomspace(0.003, 0.6, 60)
    excess = np.array([bandwidth(t) for t in grid]) - PAPER_INNER_BANDWIDTH_RAD_S
    crossings = np.nonzero(np.diff(np.sign(excess)))[0]
    assert crossings.size == 2  # the inner bandwidth rises then falls with tau
    fast, slow = (
        brentq(lambda t: bandwidth(t) - PAPER_INNER_BANDWIDTH_RAD_S, grid[i], grid[i + 1], xtol=1e-10)
        for i in crossings
    )
    return fast, slow


def series_pii_poles(tau_s: float, spec: Spec, speed_kmh: float) -> np.ndarray:
    """Closed-loop poles of eq. 15's ``C1 C2`` in series with eq. 7's plant (continuous)."""
    lever, offset = spec.vehicle.lever_m, spec.vehicle.sensor_offset_m
    c1 = control.tf([EQ20_PII["kp1"], EQ20_PII["ki1"]], [1.0, 0.0])
    c2 = control.tf([EQ20_PII["kp2"], EQ20_PII["ki2"]], [1.0, 0.0])
    plant = control.tf([offset, kmh_to_m_s(speed_kmh)], [1.0, 0.0]) * control.tf([1.0], [lever * tau_s, lever])
    return control.feedback(c1 * c2 * plant, 1).poles()


def test_tau_reproduces_the_paper_inner_bandwidth(spec):
    cascade = load_spec(SPEC_PATH)  # the spec's own topology, the cascade
    tau, lever = spec.actuator.time_constant_s, spec.vehicle.lever_m
    assert tau == 0.023  # specs/t2000.yaml
    # the paper's loop (continuous, no dead time): measured 0.02301 s and 0.3083 s; the
    # spec takes the fast one, rounded to 0.023 s
    fast, slow = _roots(lambda t: continuous_inner_bandwidth_rad_s(t, lever))
    assert fast == pytest.approx(tau, abs=5e-4) and slow == pytest.approx(0.31, abs=0.01)
    assert relative(continuous_inner_bandwidth_rad_s(tau, lever), PAPER_INNER_BANDWIDTH_RAD_S) < 0.005
    # the slow one makes the paper's series PII (eq. 15) unstable at 6 km/h (measured: a
    # pole pair at +0.184 +- 2.324j), which Fig. 10 contradicts; the fast one is stable
    assert np.max(series_pii_poles(slow, spec, PAPER_SPEED_KMH).real) > 0.1
    assert np.max(series_pii_poles(tau, spec, PAPER_SPEED_KMH).real) < -0.3
    # the loop the tool reports (sampled, one period of delay): the tool prints python-control's
    # inner bandwidth, 8.16 rad/s at the spec's tau, and 7.36 rad/s falls at 0.00607 s and 0.342 s
    printed = evaluate(cascade, cascade.controller.gains, [PAPER_SPEED_KMH]).points[0].inner_bandwidth_rad_s
    assert printed == pytest.approx(sampled_inner_bandwidth_rad_s(tau, spec), rel=1e-6)
    assert printed == pytest.approx(8.158, abs=5e-3)
    sampled_fast, sampled_slow = _roots(lambda t: sampled_inner_bandwidth_rad_s(t, spec))
    assert sampled_fast == pytest.approx(0.00607, abs=5e-6) and sampled_slow == pytest.approx(0.342, abs=0.002)
    # the sampled slow root also makes the series PII unstable (measured: spectral radius 1.0026)
    series = spec.model_copy(
        update={
            "controller": spec.controller.model_copy(
                update={"structure": Structure.PII, "topology": Topology.SERIES, "gains": None}
            ),
        }
    )
    assert closed_loop_radius(series, EQ20_PII, PAPER_SPEED_KMH, sampled_slow) > 1.0
    # the sampled fast root is shorter than the period: a command ramping at L V / R, held
    # each period, drives the actuator at (Ts / tau) / (1 - exp(-Ts / tau)) times the ramp
    # just after each sample, past the spec's rate limit at 18 km/h on R = 20 m
    ratio = (0.01 / sampled_fast) / (1 - math.exp(-0.01 / sampled_fast))
    ramp_mm_s = 1e3 * lever * kmh_to_m_s(18) / 20
    assert ratio * ramp_mm_s > cascade.actuator.stroke_rate_limit_mm_s


# -- (b) steady-state errors, eqs. 14 and 19 ------------------------------------------


def expected_steady_state_m(spec: Spec, name: str, radius_m: float, *, with_hold: bool) -> float:
    """Eq. 14 (PII: -K0/Kii), eq. 19 (F-PI: -tau_f K0/Ki), 0 for F-PII (eqs. 14/19, Kii > 0).

    ``with_hold``: the F-PI feed-forward reaches the plant ``d`` samples late and is then
    held for a period, on average ``Ts/2`` more (the zero-order hold's low-frequency
    delay ``exp(-s Ts/2)``). Eq. 17's residual ``1 - exp(-s T) / (tau_f s + 1)`` is
    then ``(tau_f + T) s`` to first order, ``T = (d + 1/2) Ts``: tau_f grows by T.
    """
    k0 = plant_constant(spec, PAPER_SPEED_KMH, radius_m)
    if name == "PII":
        return -k0 / (EQ20_PII["ki1"] * EQ20_PII["ki2"])
    if name == "F-PI":
        lag = (spec.controller.delay_samples + 0.5) * spec.controller.sample_time_s if with_hold else 0.0
        return -(FIG11_F_PI["tau_f_s"] + lag) * k0 / FIG11_F_PI["ki"]
    return 0.0


@pytest.mark.parametrize("name", list(STRUCTURES))
def test_steady_state_errors_of_eqs_14_and_19(spec, name):
    changed = structure_spec(spec, name)
    points = evaluate(changed, changed.controller.gains, speeds_kmh=[PAPER_SPEED_KMH]).points
    for radius_m in (129.0, 20.0):  # Fig. 10 and Fig. 11
        (point,) = [p for p in points if p.radius_m == radius_m]
        assert point.spectral_radius < 1
        figure_mm = point.steady_state_error_mm
        paper_mm = 1e3 * expected_steady_state_m(changed, name, radius_m, with_hold=False)
        if name == "PII":
            # eq. 14: -K0/Kii; measured -2.3256 mm (129 m), -15.0000 mm (20 m), exact to 1e-15
            assert relative(figure_mm, paper_mm) < 1e-9
        elif name == "F-PI":
            # eq. 19: -tau_f K0/Ki = -1.1074 mm (129 m), -7.1429 mm (20 m); the tool's
            # discrete loop gives -1.11296 and -7.17857, 0.50% more (tau_f 3 s -> 3.015 s)
            assert relative(figure_mm, paper_mm) < 0.01
            held_mm = 1e3 * expected_steady_state_m(changed, name, radius_m, with_hold=True)
            assert relative(figure_mm, held_mm) < 1e-3  # measured 5e-14
            # the computational delay alone (tau_f + d Ts) falls 0.17% short: the hold's Ts/2 counts
            delay_only_mm = paper_mm * (3.0 + changed.controller.sample_time_s) / 3.0
            assert relative(figure_mm, delay_only_mm) == pytest.approx(0.005 / 3.01, rel=1e-6)
        else:
            assert abs(figure_mm) < 1e-9  # F-PII: a third integrator's worth, zero error


@pytest.mark.parametrize("delay_samples", [0, 1, 2])
def test_steady_state_error_and_the_computational_delay(spec, delay_samples):
    for name in ("PII", "F-PI"):
        changed = structure_spec(spec, name)
        changed = variant(changed, controller={"delay_samples": delay_samples})
        model = loop_model(changed.controller)
        gains, plant = gain_vector(model, changed.controller.gains), design_plant(changed, PAPER_SPEED_KMH)
        assert spectral_radius(model, gains, plant) < 1
        error_m = steady_state_error_m(model, gains, plant, changed.vehicle.wheelbase_m, 20.0)
        # PII: the delay does not reach the leading term of eq. 13, so eq. 14 holds as is;
        # F-PI: tau_f + (d + 1/2) Ts in eq. 19 (expected_steady_state_m)
        expected = expected_steady_state_m(changed, name, 20.0, with_hold=True)
        assert relative(error_m, expected) < 1e-9, name


@pytest.mark.parametrize(("name", "radius_m"), [("PII", 129.0), ("F-PI", 20.0), ("F-PII", 20.0)])
def test_long_run_under_the_unbounded_quadratic_settles_on_the_closed_form(spec, name, radius_m):
    # Figs. 10/11 upper plots: the unbounded quadratic (eq. 8) for 60 s after the curve;
    # every closed-loop mode has decayed by then (slowest: the 3 s feed-forward filter)
    track = {"disturbance": "quadratic_unbounded", "settle_s": 60.0}
    changed = structure_spec(spec, name, track=track)
    (curve,) = [c for c in changed.track.curves if c.radius_m == radius_m]
    model = loop_model(changed.controller)
    gains, plant = gain_vector(model, changed.controller.gains), design_plant(changed, PAPER_SPEED_KMH)
    tool_y = run_outputs(model, gains, plant, scenario_inputs(build_scenario(changed, PAPER_SPEED_KMH, curve)))[0]
    # the independent Runge-Kutta loop; its fine grid holds the samples every 2nd point
    fine = simulate_run(changed, changed.controller.gains, PAPER_SPEED_KMH, curve, substeps=2)
    sampled = fine.y_m[::2]
    expected = expected_steady_state_m(changed, name, radius_m, with_hold=True)
    for y in (tool_y, sampled):
        final_error = -y[-1]
        five_s_before = -y[-501]
        if name == "F-PII":
            assert abs(final_error) < 1e-9 and abs(five_s_before) < 1e-9  # m; measured 4e-12 and 2e-11
        else:
            # measured: agreement to 1e-10 relative in both simulators
            assert relative(final_error, expected) < 0.01
            assert relative(five_s_before, expected) < 0.01  # settled, not passing through


# -- (c) the growth of the error with V and 1/R ----------------------------------------


@pytest.mark.parametrize("name", ["PII", "F-PII"])
def test_lateral_peak_is_exactly_proportional_to_one_over_radius(spec, name):
    # eqs. 4-6: beta = V^2/(2 P R) q(t) with q depending on R only through the arc time
    # R alpha / V. The loop is linear and starts at rest, so halving R at equal arc time
    # (alpha doubled) doubles y(t) and its peak exactly. At equal alpha the arc times
    # differ, but on arcs long enough that the entry's response has died out before the
    # exit, the peak is the entry's (or the exit's, its mirror) and scales as 1/R too.
    curves = [
        {"radius_m": 129.0, "angle_deg": 11.0},
        {"radius_m": 64.5, "angle_deg": 22.0},
        {"radius_m": 129.0, "angle_deg": 60.0},  # 81 s of arc at 6 km/h
        {"radius_m": 64.5, "angle_deg": 60.0},  # 41 s
    ]
    changed = structure_spec(spec, name, track={"disturbance": "quadratic", "curves": curves})
    model = loop_model(changed.controller)
    gains, plant = gain_vector(model, changed.controller.gains), design_plant(changed, PAPER_SPEED_KMH)
    peaks = []
    for curve in changed.track.curves:
        outputs = run_outputs(model, gains, plant, scenario_inputs(build_scenario(changed, PAPER_SPEED_KMH, curve)))
        peaks.append(float(np.max(np.abs(outputs[0]))))
    # measured (F-PII): 3.614 -> 7.228 mm and 3.592 -> 7.184 mm, ratio 2 to rounding
    assert peaks[1] / peaks[0] == pytest.approx(2.0, abs=1e-6)
    assert peaks[3] / peaks[2] == pytest.approx(2.0, abs=1e-6)


def test_pii_steady_state_is_exactly_proportional_to_speed_squared(spec):
    # eq. 14: e_ss = -K0/Kii with K0 = V^2 L / (P R): exactly V^2, though G1 depends on V
    changed = structure_spec(spec, "PII")
    model = loop_model(changed.controller)
    gains = gain_vector(model, changed.controller.gains)
    errors = {
        speed: steady_state_error_m(model, gains, design_plant(changed, speed), changed.vehicle.wheelbase_m, 129.0)
        for speed in (6, 12, 18)
    }
    # measured: -2.3256, -9.3023, -20.9303 mm
    for speed, error_m in errors.items():
        assert error_m / (speed / 6) ** 2 == pytest.approx(errors[6], rel=1e-12)
        assert relative(error_m, -plant_constant(changed, speed, 129.0) / (EQ20_PII["ki1"] * EQ20_PII["ki2"])) < 1e-9


def test_lateral_peak_on_the_paper_grid_grows_about_linearly_with_speed(spec):
    # Section 4 says the error is "approximately proportional to V^2 and inversely
    # proportional to R for the same gains". 1/R holds (above, and here to 2%). V^2 is
    # the steady state of the unbounded quadratic (eq. 14, test above); on a real curve
    # the entry lasts only P/V and beta stops at P/2R whatever V, and in distance
    # travelled the plant and beta do not depend on V at all (the integral gains act as
    # Ki/V), so the peak grows much slower than V^2. Measured on the paper's grid with
    # the eq. 20 gains (F-PII, exact geometry): exponent 0.94 (20 m), 0.92 (50 m),
    # 0.93 (129 m); PII gives 1.13, 1.02, 0.98. The radius exponent: -1.01, -0.99, -1.02.
    points = evaluate(spec, spec.controller.gains).points
    speeds = np.log(spec.operating.speeds_kmh)
    for curve in spec.track.curves:
        peaks = [p.lateral_peak_mm for p in points if p.radius_m == curve.radius_m]
        exponent = np.polyfit(speeds, np.log(peaks), 1)[0]
        assert 0.85 < exponent < 1.05, (curve.radius_m, exponent)
    radii = np.log([curve.radius_m for curve in spec.track.curves])
    for speed in spec.operating.speeds_kmh:
        peaks = [p.lateral_peak_mm for p in points if p.speed_kmh == speed]
        assert np.polyfit(radii, np.log(peaks), 1)[0] == pytest.approx(-1.0, abs=0.03), speed

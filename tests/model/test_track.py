"""The disturbance ``beta`` of ``tuner.model.track`` against the paper's eqs. 3-6 and exact geometry.

Geometry (paper section 2.2, Fig. 4; docs/model.md, the disturbance): the front pivot runs along
the track, the rear pivot lies on it the chord ``P`` behind, and ``beta`` is the angle
between that chord and the track tangent at the rear pivot. For a curve of radius
``R`` without transitions, with ``a`` the angle the front pivot has turned:

* entry (rear on the straight): ``beta = asin(R (1 - cos a) / P)``, eq. 3, until the
  chord from the curve's start reaches ``P``, at ``a1 = 2 asin(P / 2R)``;
* arc (both on it): ``beta = asin(P / 2R)``, eq. 5, the chord's half-angle;
* exit (front on the straight): with ``b`` the arc angle still ahead of the rear
  pivot, the chord is at ``-asin(R (1 - cos b) / P)`` to the exit straight and the
  rear tangent at ``-b``, so ``beta = b - asin(R (1 - cos b) / P)``: the mirror image
  of the entry seen from the *front* pivot. ``beta(t)`` is therefore not symmetric in
  time about the curve's middle: the entry starts flat (eq. 4) and ends with a kink,
  the exit starts flat and ends with a kink (eq. 6), as ``P/2R - beta_entry``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from tests.helpers import paper_form
from tuner.core.units import kmh_to_m_s
from tuner.model.evaluate import design_plant, gain_vector, run_outputs, scenario_inputs
from tuner.model.loop import loop_model
from tuner.model.track import Centerline, beta_exact, beta_of_time, beta_quadratic, build_scenario
from tuner.spec.schema import Disturbance, Spec, load_spec

SPEC_PATH = Path(__file__).resolve().parents[2] / "specs" / "t2000.yaml"
WHEELBASE_M = 6.5  # P, paper section 4
LEVER_M = 0.78  # L, paper section 4
CURVES = [(20.0, 37.0), (50.0, 20.0), (129.0, 11.0)]  # specs/t2000.yaml: the paper's radii


def entry_end_m(radius_m: float) -> float:
    """Front pivot's arc length when the rear pivot reaches the curve: ``2 R asin(P/2R)``."""
    return 2 * radius_m * math.asin(WHEELBASE_M / (2 * radius_m))


@pytest.mark.parametrize(("radius_m", "angle_deg"), CURVES)
def test_entry_is_eq3_exactly(radius_m, angle_deg):
    centerline = Centerline(radius_m, math.radians(angle_deg))
    s_front = np.linspace(0, entry_end_m(radius_m), 301)
    angle = s_front / radius_m  # a = V t / R, the front pivot's turn (eq. 3)
    expected = np.arcsin(radius_m * (1 - np.cos(angle)) / WHEELBASE_M)  # eq. 3
    assert np.max(np.abs(beta_exact(centerline, s_front, WHEELBASE_M) - expected)) < 1e-12


@pytest.mark.parametrize(("radius_m", "angle_deg"), CURVES)
def test_arc_is_eq5_exactly(radius_m, angle_deg):
    centerline = Centerline(radius_m, math.radians(angle_deg))
    s_front = np.linspace(entry_end_m(radius_m), centerline.length_m, 101)
    expected = math.asin(WHEELBASE_M / (2 * radius_m))  # eq. 5
    assert np.max(np.abs(beta_exact(centerline, s_front, WHEELBASE_M) - expected)) < 1e-12


@pytest.mark.parametrize(("radius_m", "angle_deg"), CURVES)
def test_exit_mirrors_entry(radius_m, angle_deg):
    centerline = Centerline(radius_m, math.radians(angle_deg))
    p = WHEELBASE_M
    ahead = np.linspace(0, 2 * math.asin(p / (2 * radius_m)), 301)  # b: the rear's arc angle to the end
    # front pivot's distance past the curve's end when the rear has b to go (|chord| = P)
    past_end = np.sqrt(p**2 - (radius_m * (1 - np.cos(ahead))) ** 2) - radius_m * np.sin(ahead)
    beta = beta_exact(centerline, centerline.length_m + past_end, p)
    entry_same_angle = np.arcsin(radius_m * (1 - np.cos(ahead)) / p)  # eq. 3 with a = b
    # the mirror: exit beta + entry beta at the mirrored configuration = b, the heading
    # difference of the two pivots' tangents (closed form in the module docstring)
    assert np.max(np.abs(beta - (ahead - entry_same_angle))) < 1e-12
    # eq. 6 is its small-angle form: P/2R - V^2 t^2 / (2 P R), t since the front left;
    # measured: 1.1e-4 (R = 129 m), 7.1e-4 (50 m), 4.5e-3 (20 m) of P/2R
    since_exit_s = past_end  # at V = 1 m/s
    eq6 = p / (2 * radius_m) - since_exit_s**2 / (2 * p * radius_m)
    assert np.max(np.abs(beta - eq6)) < 0.01 * p / (2 * radius_m)
    # not mirror-symmetric in time: the entry starts flat (slope 0) and the exit ends
    # with slope d(beta)/ds = 1/R, the same kink the entry has where it meets the arc
    step = 1e-4
    rear_leaves = centerline.length_m + p
    exit_slope = (beta_exact(centerline, rear_leaves - step, p)[0] - 0.0) / step
    entry_slope = beta_exact(centerline, step, p)[0] / step
    assert exit_slope * radius_m == pytest.approx(1.0, rel=1e-3)
    assert abs(entry_slope) * radius_m < 1e-3


def test_eq4_is_the_small_angle_limit_of_eq3():
    radius_m, speed = 129.0, kmh_to_m_s(6)
    centerline = Centerline(radius_m, math.radians(11))
    entry_s = entry_end_m(radius_m) / speed
    worst = []
    for fraction in (0.1, 0.03, 0.01):
        times = np.linspace(0, fraction * entry_s, 60)[1:]
        exact = beta_exact(centerline, speed * times, WHEELBASE_M)
        eq4 = speed**2 * times**2 / (2 * WHEELBASE_M * radius_m)  # eq. 4
        relative = (eq4 - exact) / exact
        worst.append(float(np.max(np.abs(relative))))
        # Taylor series of eq. 3: asin(R (1 - cos a) / P) = eq. 4 * (1 - a^2/12 + O(a^4)),
        # so the relative error tends to a^2 / 12, a = V t / R
        angle = speed * times / radius_m
        assert np.max(np.abs(relative / (angle**2 / 12) - 1)) < 1e-2
    # measured: 2.1e-6, 1.9e-7, 2.1e-8 over the first 10%, 3% and 1% of the entry
    assert worst[0] < 0.01
    assert worst[0] > worst[1] > worst[2]


@pytest.mark.parametrize("speed_kmh", [6, 18])
@pytest.mark.parametrize(("radius_m", "angle_deg"), CURVES)
def test_quadratic_mode_is_eqs_4_to_6(speed_kmh, radius_m, angle_deg):
    speed, p, angle = kmh_to_m_s(speed_kmh), WHEELBASE_M, math.radians(angle_deg)
    entry_s, arc_s = p / speed, radius_m * angle / speed  # eq. 4 lasts P/V; the front leaves at R alpha / V
    assert arc_s > entry_s  # these curves are longer than the wagon
    times = np.linspace(-1, arc_s + entry_s + 1, 4001)
    hold = p / (2 * radius_m)  # eq. 5, small-angle form
    since_exit = times - arc_s
    expected = np.select(
        [times < 0, times <= entry_s, times <= arc_s, times <= arc_s + entry_s],
        [0.0, speed**2 * times**2 / (2 * p * radius_m), hold, hold - speed**2 * since_exit**2 / (2 * p * radius_m)],
        0.0,
    )  # eqs. 4, 5, 6
    beta = beta_quadratic(times, speed, radius_m, angle, p)
    assert np.max(np.abs(beta - expected)) < 1e-15
    # continuous at the four phase boundaries: the slope is at most V/R, so a jump
    # across +-1e-9 s must stay below 2e-9 V / R
    for boundary in (0.0, entry_s, arc_s, arc_s + entry_s):
        left, right = beta_quadratic(np.array([boundary - 1e-9, boundary + 1e-9]), speed, radius_m, angle, p)
        assert abs(right - left) <= 2e-9 * speed / radius_m * (1 + 1e-6)
    # and the spec's `quadratic` mode is this, with the front pivot entering after lead_s
    spec = load_spec(SPEC_PATH)
    (curve,) = [c for c in spec.track.curves if c.radius_m == radius_m]
    run_times = times + spec.track.lead_s
    through_spec = beta_of_time(spec, speed_kmh, curve, run_times, disturbance=Disturbance.QUADRATIC)
    assert np.max(np.abs(through_spec - expected)) < 1e-15


def test_clothoid_transitions():
    radius_m, angle, transition_m, p = 50.0, math.radians(20), 10.0, WHEELBASE_M
    centerline = Centerline(radius_m, angle, transition_m)
    # docs/model.md, the disturbance: the arc itself turns alpha - Lc/R; here 7.45 m of arc
    assert centerline.arc_m == pytest.approx(radius_m * angle - transition_m, abs=1e-12)
    assert centerline.arc_m > entry_end_m(radius_m)  # long enough to hold the whole chord

    def beta_on(points: int) -> tuple[np.ndarray, np.ndarray]:
        s = np.linspace(-5, centerline.length_m + p + 5, points)
        return s, beta_exact(centerline, s, p)

    s, beta = beta_on(20001)
    _, coarse = beta_on(10001)
    # continuous, in fact Lipschitz: halving the step halves the largest jump, and the
    # slope stays below 1/R (the kink of the transition-free entry, eq. 3 at a1)
    jump, coarse_jump = np.max(np.abs(np.diff(beta))), np.max(np.abs(np.diff(coarse)))
    assert jump <= (s[1] - s[0]) / radius_m
    assert jump / coarse_jump == pytest.approx(0.5, rel=0.01)
    # 0 before the front pivot reaches the first transition and after the rear leaves the second
    assert np.max(np.abs(beta[s <= 0])) == 0.0
    assert np.max(np.abs(beta[s >= centerline.length_m + p])) < 1e-14
    # both pivots on the arc: eq. 5 exactly
    both_on_arc = (s >= transition_m + entry_end_m(radius_m)) & (s <= transition_m + centerline.arc_m)
    assert both_on_arc.sum() > 100
    assert np.max(np.abs(beta[both_on_arc] - math.asin(p / (2 * radius_m)))) < 1e-12
    assert np.max(beta) == pytest.approx(math.asin(p / (2 * radius_m)), abs=1e-12)


def test_clothoid_track_geometry():
    radius_m, angle, transition_m = 50.0, math.radians(20), 10.0
    centerline = Centerline(radius_m, angle, transition_m)
    # the track's heading after the curve is its deflection, tangent to tangent
    after = centerline.heading(np.array([centerline.length_m, centerline.length_m + 5.0]))
    assert np.max(np.abs(after - angle)) < 1e-15
    # heading: s^2 / (2 R Lc) on the clothoid, so 1/R of curvature where the arc starts
    assert centerline.heading(np.array(transition_m)) == pytest.approx(transition_m / (2 * radius_m), abs=1e-15)
    # positions against a direct numerical integration of the unit tangent
    knots = [transition_m, transition_m + centerline.arc_m, centerline.length_m]
    stations = np.array([-2.0, 0.0, 3.0, 10.0, 12.5, 17.45, 21.0, centerline.length_m, centerline.length_m + 7.0])
    points = centerline.position(stations)

    def heading(s: float) -> float:
        return float(centerline.heading(np.array(s)))

    for index, station in enumerate(stations):
        if station <= 0:
            expected = (station, 0.0)
        else:
            breaks = [k for k in knots if k < station] or None
            options = {"points": breaks, "epsabs": 1e-13, "epsrel": 1e-13, "limit": 200}
            expected = (
                quad(lambda q: math.cos(heading(q)), 0, station, **options)[0],
                quad(lambda q: math.sin(heading(q)), 0, station, **options)[0],
            )
        assert np.max(np.abs(points[:, index] - np.array(expected))) < 1e-9, station


def test_peak_stroke_and_rate_of_ideal_steering():
    # docs/figures.md: peak stroke at R = 20 m is about L P / (2R) = 127 mm, and its
    # rate about L V / R (195 mm/s at 18 km/h). Exactly: on the arc the wheelset holds
    # theta = -beta = -asin(P/2R), a stroke of L asin(P/2R) = 127.31 mm; the steepest
    # beta is at the end of the entry, where d(beta)/da = 1 (eq. 3), i.e. V/R in time.
    radius_m = 20.0
    assert LEVER_M * WHEELBASE_M / (2 * radius_m) * 1e3 == pytest.approx(127, abs=0.5)
    ideal_mm = LEVER_M * math.asin(WHEELBASE_M / (2 * radius_m)) * 1e3
    assert ideal_mm == pytest.approx(LEVER_M * WHEELBASE_M / (2 * radius_m) * 1e3, rel=0.005)
    assert LEVER_M * kmh_to_m_s(18) / radius_m * 1e3 == pytest.approx(195, abs=0.1)
    centerline = Centerline(radius_m, math.radians(37))
    s = np.linspace(0, entry_end_m(radius_m), 20001)
    slope = np.diff(beta_exact(centerline, s, WHEELBASE_M)) / np.diff(s)
    assert np.max(slope) * radius_m == pytest.approx(1.0, rel=1e-4)
    # the tool's loop (eq. 20 gains, F-PII in series) settles on that stroke on a long 20 m arc
    spec = load_spec(SPEC_PATH)
    data = spec.model_dump()
    data["track"]["curves"] = [{"radius_m": radius_m, "angle_deg": 120.0}]  # 42 m of arc, 25 s at 6 km/h
    long_arc = paper_form(Spec.model_validate(data))  # eq. 20 in series, as the paper runs it
    model = loop_model(long_arc.controller)
    scenario = build_scenario(long_arc, 6, long_arc.track.curves[0])
    outputs = run_outputs(
        model, gain_vector(model, long_arc.controller.gains), design_plant(long_arc, 6), scenario_inputs(scenario)
    )
    front_leaves = long_arc.track.lead_s + radius_m * math.radians(120) / kmh_to_m_s(6)
    stroke_mm = 1e3 * outputs[1, int(front_leaves / long_arc.controller.sample_time_s) - 1]
    assert abs(stroke_mm) == pytest.approx(ideal_mm, abs=0.05)  # measured 127.318 against 127.315

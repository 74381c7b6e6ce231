"""The derivative of ``beta`` by the speed (tuner.model.track.speed_derivative) and the box
search's gradient by the speed scale built on it (tuner.design.robust._objective).

``beta`` is a function of the front pivot's arc length ``V (t - lead)``, so ``d beta_k /
dV = f'(V (t_k - lead)) (t_k - lead)``. The references: the closed form of eq. 8
(``d/dV V^2 t^2 / (2 P R) = V t^2 / (P R)``), the arc's constant ``asin(P / 2R)``, and
central differences of the sampled runs themselves, with and without clothoid
transitions. A central difference across a knot of the track (where the exact
geometry's slope jumps with transitions of 0) averages two pieces' slopes, so those few
samples are compared with the one-sided difference of their own piece instead.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from tuner.core.units import kmh_to_m_s
from tuner.design.robust import _objective
from tuner.model.loop import loop_model
from tuner.model.track import Centerline, _rear_pivot, build_scenario, speed_derivative
from tuner.spec.schema import Spec

ROOT = Path(__file__).resolve().parents[2]
# tests/design/test_robust.py's single-set F-PII series design of the paper's tram: a stable loop
GAINS = {"kp1": 3.2861, "ki1": 0.001, "kp2": 0.574815, "ki2": 16.1264, "tau_f_s": 0.886499}
_STEP = 1e-4  # relative step of the central differences of the sampled runs


def _spec(transition_m: float = 0.0, disturbance: str = "exact") -> Spec:
    data = yaml.safe_load((ROOT / "specs" / "t2000.yaml").read_text())
    data["track"].update(transition_m=transition_m, disturbance=disturbance)
    data["track"].pop("speed_changes", None)
    # GAINS are a series design read by first crossings: no bandwidth ratio
    data["controller"]["topology"] = "series"
    data["specs"].pop("bandwidth_ratio", None)
    data["specs"]["bandwidth_definition"] = "first_crossing"
    return Spec.model_validate(data)


def _knot_samples(spec: Spec, curve, speed_kmh: float, count: int) -> np.ndarray:
    """Samples with a pivot within two central-difference steps of a knot of its track."""
    track, wheelbase = spec.track, spec.vehicle.wheelbase_m
    centerline = Centerline(curve.radius_m, math.radians(curve.angle_deg), track.transition_m)
    arc = centerline.radius_m * centerline.angle_rad
    if track.disturbance.value == "exact":
        knots = np.array([0.0, track.transition_m, arc, centerline.length_m])
    else:  # the quadratic entry ends a wheelbase in; the exit is the entry delayed by the arc
        knots = np.array([0.0, wheelbase, arc, arc + wheelbase])
    front = kmh_to_m_s(speed_kmh) * (np.arange(count) * spec.controller.sample_time_s - track.lead_s)
    rear = _rear_pivot(centerline, front, wheelbase)[0]
    reach = 2 * _STEP * np.abs(front) + 1e-9
    near = np.zeros(count, dtype=bool)
    for place in (front, rear):
        near |= np.min(np.abs(place[:, None] - knots[None, :]), axis=1) < reach
    return near


@pytest.mark.parametrize(
    ("transition_m", "disturbance"), [(0.0, "exact"), (10.0, "exact"), (0.0, "quadratic")], ids=str
)
@pytest.mark.parametrize("speed_kmh", [6.0, 12.3, 19.7])
def test_the_derivative_by_the_speed_equals_the_central_difference_of_the_runs(transition_m, disturbance, speed_kmh):
    spec = _spec(transition_m, disturbance)
    for curve in spec.track.curves:
        scenario, slope = speed_derivative(spec, speed_kmh, curve)
        assert np.array_equal(scenario.beta_rad, build_scenario(spec, speed_kmh, curve).beta_rad)
        step = _STEP * speed_kmh
        count = slope.size
        above = build_scenario(spec, speed_kmh + step, curve).beta_rad[:count]
        below = build_scenario(spec, speed_kmh - step, curve).beta_rad[:count]
        assert above.size == below.size == count  # the runs' lengths in whole blocks agree here
        scale = np.max(np.abs(slope))
        near = _knot_samples(spec, curve, speed_kmh, count)
        assert near.sum() <= 8  # four knots, two pivots
        central = (above - below) / (2 * step)
        np.testing.assert_array_less(np.abs(central - slope)[~near], 1e-6 * scale)
        # at a knot: the one-sided difference that stays within the sample's own piece
        forward, backward = (above - scenario.beta_rad) / step, (scenario.beta_rad - below) / step
        one_sided = np.minimum(np.abs(forward - slope), np.abs(backward - slope))
        np.testing.assert_array_less(one_sided[near], 1e-3 * scale)


def test_the_derivative_of_the_unbounded_quadratic_is_its_closed_form():
    # eq. 8: beta = V^2 t^2 / (2 P R) after the entry, so d beta / dV = V t^2 / (P R), per m/s
    spec = _spec(disturbance="quadratic_unbounded")
    curve, wheelbase = spec.track.curves[0], spec.vehicle.wheelbase_m
    speed = 14.0
    slope = speed_derivative(spec, speed, curve)[1]
    since = np.maximum(np.arange(slope.size) * spec.controller.sample_time_s - spec.track.lead_s, 0.0)
    expected = kmh_to_m_s(speed) * since**2 / (wheelbase * curve.radius_m) * kmh_to_m_s(1.0)
    np.testing.assert_allclose(slope, expected, rtol=1e-12, atol=1e-15)


def test_on_the_arc_beta_does_not_move_with_the_speed():
    # both pivots on the arc: beta = asin(P / 2R) whatever the speed (docs/model.md)
    spec = _spec()
    curve, wheelbase = spec.track.curves[0], spec.vehicle.wheelbase_m
    speed = 12.0
    scenario, slope = speed_derivative(spec, speed, curve)
    front = kmh_to_m_s(speed) * (np.arange(slope.size) * spec.controller.sample_time_s - spec.track.lead_s)
    on_arc = (front > wheelbase + 0.1) & (front < curve.radius_m * math.radians(curve.angle_deg) - 0.1)
    assert on_arc.sum() > 100
    np.testing.assert_allclose(scenario.beta_rad[on_arc], math.asin(wheelbase / (2 * curve.radius_m)), rtol=1e-12)
    np.testing.assert_allclose(slope[on_arc], 0.0, atol=1e-12)


@pytest.mark.parametrize("transition_m", [0.0, 10.0])
@pytest.mark.parametrize("kind", ["lateral_peak", "stroke"])
def test_the_box_searchs_gradient_by_the_speed_scale_equals_the_difference_of_its_objective(transition_m, kind):
    # the smooth maximum the ascent climbs, at 18 km/h on R = 20 m and 50 m, at three
    # speed scales (tau x1.1): its gradient by the speed scale against the central
    # difference of the objective itself
    spec = _spec(transition_m)
    model = loop_model(spec.controller)
    gains = np.array([GAINS[key] for key in model.gain_keys])
    for curve in spec.track.curves[:2]:
        objective = _objective(spec, kind, 18.0, curve, gains)
        for speed_scale in (0.92, 1.0, 1.07):
            scales = np.array([1.1, speed_scale, 1.0, 1.0, 1.0, 0.0])
            gradient = objective(scales)[1]
            step = 1e-6
            above, below = scales.copy(), scales.copy()
            above[1] += step
            below[1] -= step
            difference = (objective(above)[0] - objective(below)[0]) / (2 * step)
            assert gradient[1] == pytest.approx(difference, rel=1e-5, abs=1e-9)

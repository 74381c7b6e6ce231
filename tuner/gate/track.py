"""The gate's own disturbance ``beta(t)``: the track geometry worked out a second way.

Part of ``tuner check`` (:mod:`tuner.gate`), written apart from :mod:`tuner.model.track`
so that a wrong disturbance cannot pass both the design and the gate. The geometry is
that of docs/model.md (the disturbance): a straight, an optional clothoid of length ``Lc`` (curvature
rising linearly from 0 to 1/R), a circular arc, the mirrored clothoid, a straight; arc
length ``s = 0`` where the curve begins. Here:

* the heading is the curvature integrated piece by piece (``s^2 / (2 R Lc)`` on a
  clothoid, ``s / R`` on the arc);
* the position is the clothoid's Fresnel integrals (:func:`scipy.special.fresnel`,
  ``x + i y = A sqrt(pi) (C(u) + i S(u))``, ``A^2 = R Lc``) and the circle's chord,
  each piece started where the previous one ends (:mod:`tuner.model.track` integrates the
  tangent by Gauss-Legendre quadrature instead);
* the rear pivot is found by regula falsi (Illinois) on ``|p(s_front) - p(s_rear)| = P`` between
  ``s_front - 2 R asin(P / 2R)`` (the chord of an arc of curvature at most 1/R) and
  ``s_front - P`` (the chord never exceeds the arc), where :mod:`tuner.model.track` uses
  Newton's method;
* ``beta`` is the chord's angle less the heading at the rear pivot.

The paper's quadratic disturbances (eqs. 4-6 and 8) are written out again here too.
tests/gate/test_check_track.py holds this ``beta`` to :mod:`tuner.model.track`'s within 1e-9 rad.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import fresnel

from tuner.spec.schema import Curve, Disturbance, Spec, SpeedChange

__all__ = ["SpeedChangePath", "beta_of_distance", "beta_of_time", "kmh_to_m_s", "run_duration_s", "track_beta"]

_ROOT_STEPS = 60  # regula falsi steps at most; on t2000's curves it converges in about five
_CONVERGED_M = 1e-12  # a step of the rear pivot below this ends the search: beta moves by ~ step / R


def kmh_to_m_s(speed_kmh: float) -> float:
    """Speed (m/s) from km/h."""
    return speed_kmh / 3.6


class _Track:
    """The curve's centreline: radius (m), deflection (rad) and transition length (m)."""

    def __init__(self, radius_m: float, angle_rad: float, transition_m: float):
        self.radius, self.angle, self.transition = radius_m, angle_rad, transition_m
        self.arc_end = radius_m * angle_rad  # the arc runs from Lc to here, the exit clothoid on to end
        self.end = self.arc_end + transition_m
        self.entry_heading = transition_m / (2 * radius_m)
        self.entry_end = self._clothoid(np.array([transition_m]))[:, 0]
        self.arc_stop = self.entry_end + self._circle(np.array([self.arc_end - transition_m]))[:, 0]
        cos_a, sin_a = math.cos(angle_rad), math.sin(angle_rad)
        # the exit clothoid, walked back from the curve's end, is the entry one bending the
        # other way and turned by alpha: p(end - q) = p(end) - Rot(alpha) diag(1, -1) e(q)
        self.exit_map = np.array([[cos_a, -sin_a], [sin_a, cos_a]]) @ np.diag([1.0, -1.0])
        self.exit_stop = self.arc_stop + self.exit_map @ self.entry_end

    def heading(self, s: np.ndarray) -> np.ndarray:
        """Tangent angle (rad) at arc length ``s`` (m): the curvature integrated by piece."""
        r, lc = self.radius, self.transition
        psi = np.zeros_like(s)
        if lc > 0:
            psi = np.where((s > 0) & (s < lc), s**2 / (2 * r * lc), psi)
            psi = np.where((s > self.arc_end) & (s < self.end), self.angle - (self.end - s) ** 2 / (2 * r * lc), psi)
        psi = np.where((s >= lc) & (s <= self.arc_end) & (s > 0), self.entry_heading + (s - lc) / r, psi)
        return np.where(s >= self.end, self.angle, psi)

    def _clothoid(self, q: np.ndarray) -> np.ndarray:
        """Points (m) of the entry clothoid at ``0 <= q <= Lc`` from its start (Fresnel integrals)."""
        if self.transition <= 0:
            return np.zeros((2, q.size))
        scale = math.sqrt(math.pi * self.radius * self.transition)  # A sqrt(pi), A^2 = R Lc
        sine, cosine = fresnel(q / scale)
        return np.stack([scale * cosine, scale * sine])

    def _circle(self, length: np.ndarray) -> np.ndarray:
        """Displacement (m) along the arc, ``length`` (m) from its start: the chord of the turn."""
        turn = length / self.radius
        chord, direction = 2 * self.radius * np.sin(turn / 2), self.entry_heading + turn / 2
        return np.stack([chord * np.cos(direction), chord * np.sin(direction)])

    def position(self, s: np.ndarray) -> np.ndarray:
        """Points (m) at arc lengths ``s`` (m), shape ``(2, n)``; origin at the curve's start."""
        lc = self.transition
        points = np.zeros((2, s.size))
        before = s <= 0
        points[0, before] = s[before]
        entry = ~before & (s < lc)
        points[:, entry] = self._clothoid(s[entry])
        arc = ~before & (s >= lc) & (s <= self.arc_end)
        points[:, arc] = self.entry_end[:, None] + self._circle(s[arc] - lc)
        leaving = (s > self.arc_end) & (s < self.end)
        back = self._clothoid(self.end - s[leaving])
        points[:, leaving] = self.arc_stop[:, None] + self.exit_map @ (self.entry_end[:, None] - back)
        after = s >= self.end
        tail = s[after] - self.end
        points[:, after] = self.exit_stop[:, None] + np.stack(
            [tail * math.cos(self.angle), tail * math.sin(self.angle)]
        )
        return points


def track_beta(
    radius_m: float, angle_rad: float, transition_m: float, s_front_m: np.ndarray, wheelbase_m: float
) -> np.ndarray:
    """Ideal rear-axle angle (rad) with the front pivot at arc lengths ``s_front_m`` (m):
    the rear pivot by regula falsi on the chord's length ``P`` (m), then the chord's angle
    against the tangent there."""
    track = _Track(radius_m, angle_rad, transition_m)
    front_s = np.atleast_1d(np.asarray(s_front_m, float))
    beta = np.zeros_like(front_s)
    # both pivots on the entry straight, or both on the exit one: the chord is the tangent
    passing = (front_s > 0) & (front_s < track.end + wheelbase_m)
    front = track.position(front_s[passing])

    def excess(rear_s: np.ndarray) -> np.ndarray:  # squared chord less P^2 (m^2), falls as the rear nears
        chord = front - track.position(rear_s)
        return np.sum(chord**2, axis=0) - wheelbase_m**2

    ratio = min(wheelbase_m / (2 * radius_m), 1.0)
    low = front_s[passing] - 2 * radius_m * math.asin(ratio) * (1 + 1e-9) - 1e-9  # excess >= 0
    high = front_s[passing] - wheelbase_m  # excess <= 0
    # the Illinois variant of regula falsi on the bracket [low, high]: (a, fa) and (b, fb) of
    # opposite signs, b the latest point; a side kept twice has its value halved
    a, fa, b, fb = low, excess(low), high, excess(high)
    for _ in range(_ROOT_STEPS):
        gap = fb - fa
        c = np.where(gap != 0, b - fb * (b - a) / np.where(gap != 0, gap, 1.0), b)
        fc = excess(c)
        flip = fc * fb < 0
        step = np.max(np.abs(c - b), initial=0.0)
        a, fa = np.where(flip, b, a), np.where(flip, fb, fa / 2)
        b, fb = c, fc
        if step <= _CONVERGED_M:
            break
    rear = b
    chord = front - track.position(rear)
    beta[passing] = np.arctan2(chord[1], chord[0]) - track.heading(rear)
    return beta


def _entry_ramp(since_s: np.ndarray, speed_m_s: float, radius_m: float, wheelbase_m: float) -> np.ndarray:
    """Eq. 4 (rad): ``V^2 t^2 / (2 P R)`` from the curve's entry until the rear pivot enters."""
    held = np.minimum(np.maximum(since_s, 0.0), wheelbase_m / speed_m_s)
    return speed_m_s**2 * held**2 / (2 * wheelbase_m * radius_m)


def beta_of_time(spec: Spec, speed_kmh: float, curve: Curve, times_s: np.ndarray) -> np.ndarray:
    """``beta`` (rad) at ``times_s`` (s from the run's start) at ``speed_kmh`` (km/h) on
    ``curve``, by the spec's ``track.disturbance``: the exact geometry
    (:func:`track_beta`), the paper's eqs. 4-6 (quadratic entry, hold, mirrored exit)
    or eq. 8 (the entry's quadratic without end)."""
    speed = kmh_to_m_s(speed_kmh)
    since = np.asarray(times_s, float) - spec.track.lead_s
    wheelbase, radius, angle = spec.vehicle.wheelbase_m, curve.radius_m, math.radians(curve.angle_deg)
    mode = spec.track.disturbance
    if mode is Disturbance.QUADRATIC_UNBOUNDED:
        return speed**2 * np.maximum(since, 0.0) ** 2 / (2 * wheelbase * radius)
    if mode is Disturbance.QUADRATIC:
        leaving = radius * angle / speed  # the front pivot leaves the arc
        return _entry_ramp(since, speed, radius, wheelbase) - _entry_ramp(since - leaving, speed, radius, wheelbase)
    return track_beta(radius, angle, spec.track.transition_m, speed * since, wheelbase)


def run_duration_s(spec: Spec, speed_kmh: float, curve: Curve) -> float:
    """One run (s): the lead, the front pivot through the curve and its transitions, the
    rear pivot out (the chord ``P`` more), the settling time."""
    track = spec.track
    path_m = curve.radius_m * math.radians(curve.angle_deg) + track.transition_m + spec.vehicle.wheelbase_m
    return track.lead_s + path_m / kmh_to_m_s(speed_kmh) + track.settle_s


def beta_of_distance(spec: Spec, curve: Curve, s_front_m: np.ndarray) -> np.ndarray:
    """``beta`` (rad) with the front pivot at arc lengths ``s_front_m`` (m) from the curve's
    start, by the spec's ``track.disturbance``: the exact geometry, or the paper's
    quadratics in distance (eq. 4 is ``s^2 / (2 P R)`` until ``s = P``)."""
    wheelbase, radius, angle = spec.vehicle.wheelbase_m, curve.radius_m, math.radians(curve.angle_deg)
    distance = np.asarray(s_front_m, float)
    mode = spec.track.disturbance
    if mode is Disturbance.QUADRATIC_UNBOUNDED:
        return np.maximum(distance, 0.0) ** 2 / (2 * wheelbase * radius)
    if mode is Disturbance.QUADRATIC:  # eqs. 4-6 at 1 m/s: time read as distance
        return _entry_ramp(distance, 1.0, radius, wheelbase) - _entry_ramp(
            distance - radius * angle, 1.0, radius, wheelbase
        )
    return track_beta(radius, angle, spec.track.transition_m, distance, wheelbase)


class SpeedChangePath:
    """Where the front pivot is, and how fast it goes, on a run of ``track.speed_changes``.

    The speed is the entry speed until the front pivot reaches the curve (``lead_s``
    into the run), then moves linearly in time to the exit speed over the time the
    curve takes at the mean of the two (its length over that mean: docs/model.md,
    speed changes), then holds. The distance is the mean of the speeds at the ends of
    each piece times its time.
    """

    def __init__(self, spec: Spec, change: SpeedChange):
        curve = spec.track.curves[change.curve]
        self.change, self.curve, self.lead_s = change, curve, spec.track.lead_s
        self.entry_m_s, self.exit_m_s = kmh_to_m_s(change.entry_speed_kmh), kmh_to_m_s(change.exit_speed_kmh)
        length_m = curve.radius_m * math.radians(curve.angle_deg) + spec.track.transition_m
        self.through_s = length_m / ((self.entry_m_s + self.exit_m_s) / 2)
        self.duration_s = self.lead_s + self.through_s + spec.vehicle.wheelbase_m / self.exit_m_s + spec.track.settle_s

    def _progress(self, times_s: np.ndarray) -> np.ndarray:
        return np.clip((np.asarray(times_s, float) - self.lead_s) / self.through_s, 0.0, 1.0)

    def speed_m_s(self, times_s: np.ndarray) -> np.ndarray:
        """The speed (m/s) at ``times_s`` (s from the run's start)."""
        return self.entry_m_s + (self.exit_m_s - self.entry_m_s) * self._progress(times_s)

    def speed_kmh(self, times_s: np.ndarray) -> np.ndarray:
        """The speed (km/h) at ``times_s`` (s), as the controller measures it."""
        entry, leave = self.change.entry_speed_kmh, self.change.exit_speed_kmh
        return entry + (leave - entry) * self._progress(times_s)

    def distance_m(self, times_s: np.ndarray) -> np.ndarray:
        """The front pivot's arc length (m) from the curve's start at ``times_s`` (s)."""
        times = np.asarray(times_s, float)
        inside_s = np.clip(times - self.lead_s, 0.0, self.through_s)
        travelled = (self.entry_m_s + self.speed_m_s(times)) / 2 * inside_s
        before = self.entry_m_s * np.minimum(times - self.lead_s, 0.0)
        after = self.exit_m_s * np.maximum(times - self.lead_s - self.through_s, 0.0)
        return before + travelled + after

"""Track geometry to the disturbance ``beta(t)`` (docs/model.md, the disturbance).

The track is straight, an optional clothoid of length ``Lc`` (curvature rising
linearly from 0 to 1/R), a circular arc, the mirrored clothoid, straight. The front
pivot runs along it at speed ``V``; the rear pivot lies on the track the chord length
``P`` behind it; ``beta`` is the angle between that chord and the track tangent at the
rear pivot. Arc length ``s = 0`` is where the curve (its first transition) begins.

Besides the exact geometry, the paper's quadratic approximation (eqs. 4-6) and the
unbounded quadratic of eq. 8 are offered. All functions are plain numpy: ``beta``
does not depend on the gains, so the loop takes it as sampled data.

Every mode is a function of the front pivot's arc length alone, ``beta(t) = f(V (t -
lead))``, so a run at another speed samples the same ``f`` on a stretched time axis and
``d beta_k / dV = f'(V (t_k - lead)) (t_k - lead)``. :func:`beta_slope` gives ``f'``:
for the exact geometry from the tangents at both pivots and the curvature at the rear
one (:meth:`Centerline.curvature`), for the quadratic modes in closed form;
:func:`speed_derivative` samples ``d beta / dV`` over a run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from tuner.core.units import kmh_to_m_s
from tuner.spec.schema import Curve, Disturbance, Spec, SpeedChange

__all__ = [
    "Centerline",
    "Scenario",
    "beta_exact",
    "beta_quadratic",
    "beta_quadratic_unbounded",
    "beta_of_time",
    "beta_slope",
    "run_duration_s",
    "build_scenario",
    "speed_derivative",
    "STEP_BLOCK",
    "SpeedProfile",
    "SpeedChangeScenario",
    "beta_of_distance",
    "speed_profile",
    "build_speed_change",
]

STEP_BLOCK = 25
"""Periods a run is rounded up to a multiple of; the loop simulates this many at a time."""

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(24)


@dataclass(frozen=True)
class Centerline:
    """Plane curve of the track: radius (m), deflection (rad), transition length (m)."""

    radius_m: float
    angle_rad: float
    transition_m: float = 0.0

    @property
    def arc_m(self) -> float:
        """Length of the circular arc between the transitions (m)."""
        return self.radius_m * self.angle_rad - self.transition_m

    @property
    def length_m(self) -> float:
        """Length from the start of the first transition to the end of the second (m)."""
        return self.radius_m * self.angle_rad + self.transition_m

    def _knots(self) -> np.ndarray:
        lc = self.transition_m
        return np.array([0.0, lc, lc + self.arc_m, self.length_m])

    def heading(self, s_m: np.ndarray) -> np.ndarray:
        """Tangent angle (rad) at arc length ``s_m`` (m); 0 on the entry straight."""
        s = np.asarray(s_m, dtype=float)
        r, lc, alpha = self.radius_m, self.transition_m, self.angle_rad
        end_arc = lc + self.arc_m
        psi = np.zeros_like(s)
        if lc > 0:
            in_entry = (s > 0) & (s <= lc)
            psi = np.where(in_entry, s**2 / (2 * r * lc), psi)
        in_arc = (s > lc) & (s <= end_arc)
        psi = np.where(in_arc, lc / (2 * r) + (s - lc) / r, psi)
        if lc > 0:
            in_exit = (s > end_arc) & (s <= self.length_m)
            psi = np.where(in_exit, alpha - (self.length_m - s) ** 2 / (2 * r * lc), psi)
        return np.where(s > self.length_m, alpha, psi)

    def curvature(self, s_m: np.ndarray) -> np.ndarray:
        """Curvature (1/m) at arc length ``s_m`` (m): the derivative of :meth:`heading`.

        0 on the straights, rising linearly to ``1/R`` over the entry clothoid, ``1/R``
        on the arc, falling back over the exit clothoid. At a knot, where it jumps when
        the transitions are 0, the value of the piece the knot ends is taken (as
        :meth:`heading` takes it)."""
        s = np.asarray(s_m, dtype=float)
        r, lc = self.radius_m, self.transition_m
        end_arc = lc + self.arc_m
        kappa = np.where((s > lc) & (s <= end_arc), 1 / r, 0.0)
        if lc > 0:
            kappa = np.where((s > 0) & (s <= lc), s / (r * lc), kappa)
            kappa = np.where((s > end_arc) & (s <= self.length_m), (self.length_m - s) / (r * lc), kappa)
        return kappa

    def tangent(self, s_m: np.ndarray) -> np.ndarray:
        """Unit tangents at arc lengths ``s_m`` (m), shape ``(2, n)``."""
        psi = self.heading(np.atleast_1d(np.asarray(s_m, dtype=float)))
        return np.stack([np.cos(psi), np.sin(psi)])

    def position(self, s_m: np.ndarray) -> np.ndarray:
        """Points (m) at arc lengths ``s_m``, shape ``(2, n)``; origin at the curve start.

        Each piece is integrated from its start: the arc in closed form, a clothoid by
        24-point Gauss-Legendre quadrature of the unit tangent (exact to rounding for
        its smooth heading).
        """
        s = np.atleast_1d(np.asarray(s_m, dtype=float))
        knots = self._knots()
        knot_points = np.zeros((2, len(knots)))
        for i in range(1, len(knots)):
            knot_points[:, i] = knot_points[:, i - 1] + self._integrate(knots[i - 1], knots[i])
        points = np.empty((2, s.size))
        before = s <= 0
        points[0, before] = s[before]
        points[1, before] = 0.0
        after = s >= knots[-1]
        tail = s[after] - knots[-1]
        points[0, after] = knot_points[0, -1] + tail * math.cos(self.angle_rad)
        points[1, after] = knot_points[1, -1] + tail * math.sin(self.angle_rad)
        inside = ~before & ~after
        piece = np.clip(np.searchsorted(knots, s[inside], side="right") - 1, 0, len(knots) - 2)
        start = knots[piece]
        points[:, inside] = knot_points[:, piece] + self._integrate(start, s[inside])
        return points

    def _integrate(self, start: np.ndarray | float, stop: np.ndarray | float) -> np.ndarray:
        """The chord from ``start`` to ``stop`` (m, within one piece): on the arc, where the
        heading is linear in s, in closed form (``2 R sin(ds / 2R)`` along the mean
        heading); on a clothoid by the quadrature."""
        start = np.asarray(start, dtype=float)
        stop = np.asarray(stop, dtype=float)
        half = (stop - start) / 2
        middle = (start + stop) / 2
        lc, r = self.transition_m, self.radius_m
        on_arc = (middle > lc) & (middle <= lc + self.arc_m)
        psi_middle = self.heading(middle)
        chord = 2 * r * np.sin(half / r)
        dx, dy = chord * np.cos(psi_middle), chord * np.sin(psi_middle)
        if lc > 0 and not np.all(on_arc):
            nodes = middle[..., None] + half[..., None] * _NODES
            psi = self.heading(nodes)
            dx = np.where(on_arc, dx, (np.cos(psi) @ _WEIGHTS) * half)
            dy = np.where(on_arc, dy, (np.sin(psi) @ _WEIGHTS) * half)
        return np.stack([dx, dy])


def beta_exact(centerline: Centerline, s_front_m: np.ndarray, wheelbase_m: float) -> np.ndarray:
    """Ideal rear-axle angle (rad) with the front pivot at arc lengths ``s_front_m``.

    Solves ``|p(s_front) - p(s_rear)| = P`` for the rear pivot by Newton's method from
    ``s_front - P`` (the chord never exceeds the arc), then measures the chord's angle
    against the tangent at the rear pivot. Gives eq. 3 on entry and ``asin(P/2R)``
    on the arc exactly.
    """
    s_front = np.atleast_1d(np.asarray(s_front_m, dtype=float))
    s_rear, chord = _rear_pivot(centerline, s_front, wheelbase_m)
    return np.arctan2(chord[1], chord[0]) - centerline.heading(s_rear)


def _rear_pivot(centerline: Centerline, s_front: np.ndarray, wheelbase_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The rear pivot's arc length (m) and the chord from it to the front pivot (m, ``2 x n``)."""
    front = centerline.position(s_front)
    s_rear = s_front - wheelbase_m
    for _ in range(30):
        chord = front - centerline.position(s_rear)
        psi = centerline.heading(s_rear)
        residual = np.sum(chord**2, axis=0) - wheelbase_m**2
        slope = -2 * (chord[0] * np.cos(psi) + chord[1] * np.sin(psi))
        step = residual / slope
        s_rear = s_rear - step
        if np.max(np.abs(step)) < 1e-13 * max(1.0, wheelbase_m):
            break
    return s_rear, front - centerline.position(s_rear)


def _beta_exact_slope(centerline: Centerline, s_front_m: np.ndarray, wheelbase_m: float) -> np.ndarray:
    """``d beta / d s_front`` (rad/m) of :func:`beta_exact`.

    With the chord ``c = p(s_f) - p(s_r)`` held at length ``P``, ``c . dc = 0`` gives the
    rear pivot's motion ``ds_r = (c . t_f) / (c . t_r) ds_f`` (``t`` the unit tangents);
    the chord turns by ``(c x t_f - (c x t_r) ds_r) / |c|^2`` and the rear tangent by
    the curvature there times ``ds_r``."""
    s_front = np.atleast_1d(np.asarray(s_front_m, dtype=float))
    s_rear, chord = _rear_pivot(centerline, s_front, wheelbase_m)
    front, rear = centerline.tangent(s_front), centerline.tangent(s_rear)
    rear_rate = (chord[0] * front[0] + chord[1] * front[1]) / (chord[0] * rear[0] + chord[1] * rear[1])
    cross_front = chord[0] * front[1] - chord[1] * front[0]
    cross_rear = chord[0] * rear[1] - chord[1] * rear[0]
    turn = (cross_front - cross_rear * rear_rate) / np.sum(chord**2, axis=0)
    return turn - centerline.curvature(s_rear) * rear_rate


def _entry_slope(s_m: np.ndarray, radius_m: float, wheelbase_m: float, bounded: bool) -> np.ndarray:
    """``d/ds`` (rad/m) of the quadratic entry ``s^2 / (2 P R)``, held at ``P`` when ``bounded``."""
    s = np.maximum(np.asarray(s_m, float), 0.0)
    inside = s <= wheelbase_m if bounded else np.ones_like(s, dtype=bool)
    return np.where(inside, s / (wheelbase_m * radius_m), 0.0)


def beta_slope(
    centerline: Centerline, disturbance: Disturbance, s_front_m: np.ndarray, wheelbase_m: float
) -> np.ndarray:
    """``d beta / d s_front`` (rad/m) with the front pivot at arc lengths ``s_front_m`` (m).

    The exact geometry as :func:`_beta_exact_slope` says; the quadratic modes are eqs.
    4-6 and 8 in distance (:func:`beta_of_distance`), differentiated in closed form.
    At a knot, where the exact slope jumps (transitions of 0) and the quadratic one
    at the end of its entry, the value of the piece the knot ends is taken."""
    s = np.atleast_1d(np.asarray(s_front_m, dtype=float))
    radius = centerline.radius_m
    if disturbance is Disturbance.QUADRATIC_UNBOUNDED:
        return _entry_slope(s, radius, wheelbase_m, bounded=False)
    if disturbance is Disturbance.QUADRATIC:
        arc = radius * centerline.angle_rad
        return _entry_slope(s, radius, wheelbase_m, True) - _entry_slope(s - arc, radius, wheelbase_m, True)
    return _beta_exact_slope(centerline, s, wheelbase_m)


def _quadratic_entry(tau_s: np.ndarray, speed_m_s: float, radius_m: float, wheelbase_m: float) -> np.ndarray:
    tau = np.clip(tau_s, 0.0, wheelbase_m / speed_m_s)
    return speed_m_s**2 * tau**2 / (2 * wheelbase_m * radius_m)


def beta_quadratic(
    tau_s: np.ndarray, speed_m_s: float, radius_m: float, angle_rad: float, wheelbase_m: float
) -> np.ndarray:
    """The paper's eqs. 4-6 (rad): quadratic entry to ``P/2R``, hold, mirrored exit.

    ``tau_s`` is the time since the front pivot entered the curve (s). Written as an
    entry minus a delayed entry, which is eq. 6 for the exit.
    """
    arc_time_s = radius_m * angle_rad / speed_m_s
    entry = _quadratic_entry(np.asarray(tau_s, float), speed_m_s, radius_m, wheelbase_m)
    leave = _quadratic_entry(np.asarray(tau_s, float) - arc_time_s, speed_m_s, radius_m, wheelbase_m)
    return entry - leave


def beta_quadratic_unbounded(tau_s: np.ndarray, speed_m_s: float, radius_m: float, wheelbase_m: float) -> np.ndarray:
    """Eq. 8 in time (rad): ``V^2 t^2 / (2 P R)`` for ``t >= 0``, growing without end."""
    tau = np.maximum(np.asarray(tau_s, float), 0.0)
    return speed_m_s**2 * tau**2 / (2 * wheelbase_m * radius_m)


def run_duration_s(spec: Spec, speed_kmh: float, curve: Curve) -> float:
    """Length of one run (s): lead, front pivot through the curve, rear pivot out, settle."""
    track = spec.track
    return _duration_s(track.lead_s, track.settle_s, track.transition_m, spec.vehicle.wheelbase_m, speed_kmh, curve)


def _duration_s(lead_s, settle_s, transition_m, wheelbase_m, speed_kmh, curve: Curve) -> float:
    centerline = Centerline(curve.radius_m, math.radians(curve.angle_deg), transition_m)
    return lead_s + (centerline.length_m + wheelbase_m) / kmh_to_m_s(speed_kmh) + settle_s


def beta_of_time(
    spec: Spec,
    speed_kmh: float,
    curve: Curve,
    times_s: np.ndarray,
    *,
    wheelbase_m: float | None = None,
    disturbance: Disturbance | None = None,
) -> np.ndarray:
    """``beta`` (rad) at ``times_s`` (s from the run's start) for one speed and curve.

    ``wheelbase_m`` and ``disturbance`` override the spec's, for sensitivities and tests.
    """
    wheelbase = spec.vehicle.wheelbase_m if wheelbase_m is None else wheelbase_m
    mode = spec.track.disturbance if disturbance is None else disturbance
    return _beta(times_s, spec.track.lead_s, spec.track.transition_m, mode, wheelbase, speed_kmh, curve)


def _beta(times_s, lead_s, transition_m, disturbance, wheelbase_m, speed_kmh, curve: Curve) -> np.ndarray:
    speed = kmh_to_m_s(speed_kmh)
    since_entry = np.asarray(times_s, float) - lead_s
    angle = math.radians(curve.angle_deg)
    if disturbance is Disturbance.QUADRATIC_UNBOUNDED:
        return beta_quadratic_unbounded(since_entry, speed, curve.radius_m, wheelbase_m)
    if disturbance is Disturbance.QUADRATIC:
        return beta_quadratic(since_entry, speed, curve.radius_m, angle, wheelbase_m)
    centerline = Centerline(curve.radius_m, angle, transition_m)
    return beta_exact(centerline, speed * since_entry, wheelbase_m)


@dataclass(frozen=True)
class Scenario:
    """One grid point: a speed, a curve and ``beta`` sampled at ``k * Ts``, k = 0..N."""

    speed_kmh: float
    curve: Curve
    sample_time_s: float
    beta_rad: np.ndarray

    @property
    def steps(self) -> int:
        """Number of controller periods in the run (one fewer than the samples)."""
        return self.beta_rad.size - 1

    @property
    def speed_m_s(self) -> float:
        """Speed (m/s)."""
        return kmh_to_m_s(self.speed_kmh)


def build_scenario(spec: Spec, speed_kmh: float, curve: Curve, **overrides: object) -> Scenario:
    """Sample ``beta`` at the controller's instants over one run.

    The run is rounded up to whole blocks of :data:`STEP_BLOCK` periods (a fraction of
    a second more settling), the unit in which the loop is simulated. ``beta`` does
    not depend on the gains, so each distinct run is computed once per process.
    """
    track, vehicle = spec.track, spec.vehicle
    return _sampled_run(
        spec.controller.sample_time_s,
        track.lead_s,
        track.settle_s,
        track.transition_m,
        overrides.get("disturbance", track.disturbance),
        overrides.get("wheelbase_m", vehicle.wheelbase_m),
        float(speed_kmh),
        curve,
    )


@lru_cache(maxsize=2048)  # t2000's tune builds 1429 distinct runs (grid, schedule, box search), ~20 MB
def _sampled_run(sample_time_s, lead_s, settle_s, transition_m, disturbance, wheelbase_m, speed_kmh, curve) -> Scenario:
    duration = _duration_s(lead_s, settle_s, transition_m, wheelbase_m, speed_kmh, curve)
    steps = STEP_BLOCK * math.ceil(math.ceil(duration / sample_time_s) / STEP_BLOCK)
    times = np.arange(steps + 1) * sample_time_s
    beta = _beta(times, lead_s, transition_m, disturbance, wheelbase_m, speed_kmh, curve)
    beta.setflags(write=False)  # shared between callers
    return Scenario(speed_kmh, curve, sample_time_s, beta)


def speed_derivative(spec: Spec, speed_kmh: float, curve: Curve) -> tuple[Scenario, np.ndarray]:
    """The run of :func:`build_scenario` at ``speed_kmh`` and ``d beta_k / d speed`` (rad per
    km/h) at each of its samples: ``f'(V (t_k - lead)) (t_k - lead)`` (the module's
    docstring), with ``f'`` of :func:`beta_slope`. The number of samples is held: the
    run's length moves with the speed in whole blocks, after the rear pivot has left the
    curve, where ``beta`` no longer moves."""
    scenario = build_scenario(spec, speed_kmh, curve)
    track = spec.track
    centerline = Centerline(curve.radius_m, math.radians(curve.angle_deg), track.transition_m)
    since_entry = np.arange(scenario.beta_rad.size) * scenario.sample_time_s - track.lead_s
    slope = beta_slope(centerline, track.disturbance, kmh_to_m_s(speed_kmh) * since_entry, spec.vehicle.wheelbase_m)
    return scenario, slope * since_entry * kmh_to_m_s(1.0)


# -- a speed change through a curve (track.speed_changes) --------------------------------


@dataclass(frozen=True)
class SpeedProfile:
    """The speed of a run that changes speed through a curve (docs/model.md, speed changes).

    The front pivot drives at ``entry_m_s`` (m/s) until it reaches the curve, ``lead_s``
    (s) into the run; from there it accelerates uniformly in time (decelerates when the
    exit speed is lower) so as to reach ``exit_m_s`` (m/s) as it leaves the curve,
    ``length_m`` (m, both transitions included) later; then it holds ``exit_m_s``.
    """

    entry_m_s: float
    exit_m_s: float
    lead_s: float
    length_m: float

    @property
    def change_s(self) -> float:
        """The time (s) the front pivot takes through the curve: length over the mean speed."""
        return 2 * self.length_m / (self.entry_m_s + self.exit_m_s)

    @property
    def acceleration_m_s2(self) -> float:
        """The constant acceleration (m/s^2) through the curve; negative when braking."""
        return (self.exit_m_s - self.entry_m_s) / self.change_s

    def fraction(self, times_s: np.ndarray) -> np.ndarray:
        """How far the speed has gone from entry (0) to exit (1) at ``times_s`` (s from the run's start)."""
        return np.clip((np.asarray(times_s, float) - self.lead_s) / self.change_s, 0.0, 1.0)

    def distance_m(self, times_s: np.ndarray) -> np.ndarray:
        """Arc length (m) of the front pivot from the curve's start at ``times_s`` (s from
        the run's start): the speed integrated in closed form, piece by piece."""
        since = np.asarray(times_s, float) - self.lead_s
        inside = np.clip(since, 0.0, self.change_s)
        before = np.minimum(since, 0.0)
        after = np.maximum(since - self.change_s, 0.0)
        return self.entry_m_s * (before + inside) + self.acceleration_m_s2 * inside**2 / 2 + self.exit_m_s * after

    def duration_s(self, wheelbase_m: float, settle_s: float) -> float:
        """The run (s): the lead, the curve, the rear pivot out at the exit speed, the settling."""
        return self.lead_s + self.change_s + wheelbase_m / self.exit_m_s + settle_s


def beta_of_distance(spec: Spec, curve: Curve, s_front_m: np.ndarray) -> np.ndarray:
    """``beta`` (rad) with the front pivot at arc lengths ``s_front_m`` (m) from the curve's
    start, by the spec's ``track.disturbance``.

    The quadratic modes are the paper's eqs. 4-6 and 8 written in distance rather than
    time (``s = V t``: eq. 4 is ``s^2 / (2 P R)``), which is eqs. 4-6 at 1 m/s with the
    time read as the distance.
    """
    wheelbase, mode = spec.vehicle.wheelbase_m, spec.track.disturbance
    angle = math.radians(curve.angle_deg)
    if mode is Disturbance.QUADRATIC_UNBOUNDED:
        return beta_quadratic_unbounded(s_front_m, 1.0, curve.radius_m, wheelbase)
    if mode is Disturbance.QUADRATIC:
        return beta_quadratic(s_front_m, 1.0, curve.radius_m, angle, wheelbase)
    return beta_exact(Centerline(curve.radius_m, angle, spec.track.transition_m), s_front_m, wheelbase)


def speed_profile(spec: Spec, change: SpeedChange) -> SpeedProfile:
    """The :class:`SpeedProfile` of one of ``track.speed_changes``."""
    curve = spec.track.curves[change.curve]
    centerline = Centerline(curve.radius_m, math.radians(curve.angle_deg), spec.track.transition_m)
    return SpeedProfile(
        kmh_to_m_s(change.entry_speed_kmh), kmh_to_m_s(change.exit_speed_kmh), spec.track.lead_s, centerline.length_m
    )


@dataclass(frozen=True)
class SpeedChangeScenario:
    """A speed change's run sampled at ``k * Ts``, k = 0..N.

    ``speed_kmh`` is the speed at each sample instant (km/h, what the controller
    measures and reads its schedule at), ``speed_m_s`` the same in m/s (the plant's
    speed at the instant), ``mean_speed_m_s`` the mean speed over each period (m/s,
    the distance driven over ``Ts``; N values) and ``beta_rad`` the disturbance.
    """

    change: SpeedChange
    curve: Curve
    sample_time_s: float
    beta_rad: np.ndarray
    speed_kmh: np.ndarray
    speed_m_s: np.ndarray
    mean_speed_m_s: np.ndarray

    @property
    def steps(self) -> int:
        """Number of controller periods in the run."""
        return self.beta_rad.size - 1


def build_speed_change(spec: Spec, change: SpeedChange) -> SpeedChangeScenario:
    """Sample one of ``track.speed_changes`` at the controller's instants.

    The run lasts :meth:`SpeedProfile.duration_s` rounded up to whole blocks of
    :data:`STEP_BLOCK` periods, as :func:`build_scenario` rounds a constant-speed run;
    with equal entry and exit speeds it is that run, sample for sample.
    """
    profile = speed_profile(spec, change)
    ts = spec.controller.sample_time_s
    duration = profile.duration_s(spec.vehicle.wheelbase_m, spec.track.settle_s)
    steps = STEP_BLOCK * math.ceil(math.ceil(duration / ts) / STEP_BLOCK)
    times = np.arange(steps + 1) * ts
    distance = profile.distance_m(times)
    fraction = profile.fraction(times)
    speed_kmh = change.entry_speed_kmh + fraction * (change.exit_speed_kmh - change.entry_speed_kmh)
    speed_m_s = profile.entry_m_s + fraction * (profile.exit_m_s - profile.entry_m_s)
    curve = spec.track.curves[change.curve]
    beta = beta_of_distance(spec, curve, distance)
    return SpeedChangeScenario(change, curve, ts, beta, speed_kmh, speed_m_s, np.diff(distance) / ts)

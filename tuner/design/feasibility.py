"""The physical pre-check of a tune: can the actuator's stroke and rate limits hold a curve at all?

Keeping the wheelset on the track asks for the angle ``-beta``, so a stroke ``L beta``:
on the arc ``L asin(P / (2R)) ~ L P / (2R)`` (eq. 5, ``G2``'s gain ``1/L``, eq. 7) and,
entering it, a stroke rate up to ``L V / R`` (the slope of eq. 4, ``V^2 t / (P R)``, at
``t = P / V`` when the rear pivot reaches the arc). Whatever the gains, the design model
(docs/model.md) bounds what a limited actuator can give. From rest on the straight the
angle ``theta`` follows the stroke command ``u`` through a first-order lag, so
``|u| <= S`` keeps ``|theta| <= S / L``, and a stroke rate ``|L dtheta/dt| <= S'`` keeps
``|theta(t)| <= S' (t - t0) / L`` from the instant ``t0`` the curve begins. The reading
``y = D eps + V * integral(eps)`` of the angle of attack ``eps = theta + beta`` then
satisfies, at every instant,

    y(t) >= D (beta(t) - theta_max(t)) + V * integral_0^t (beta - theta_max) dt,
    theta_max(t) = min(S, S' (t - t0)) / L,

with ``beta(t)`` the model's own disturbance (:func:`tuner.model.track.beta_of_time`).
When that bound exceeds ``specs.lateral_peak_mm`` at a grid speed and curve, no gains
can meet the stroke, the stroke rate and the allowance together there, and the tune
stops before optimising with that reason (:func:`physical_shortfalls`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tuner.core.units import kmh_to_m_s
from tuner.model.track import beta_of_time, run_duration_s
from tuner.spec.schema import Curve, Spec

__all__ = ["SUBDIVISIONS", "CurveNeed", "curve_need", "physical_shortfalls"]

SUBDIVISIONS = 10
"""Samples of ``beta`` per controller period for the bound's integral (trapezoids)."""
_SLACK = 1.01  # the bound must exceed the allowance by 1% before a spec is refused: quadrature


@dataclass(frozen=True)
class CurveNeed:
    """What one curve at one speed asks of the actuator, and the least lateral error
    the spec's limits leave.

    ``stroke_mm``: ``L`` times the largest ``beta`` (on a long arc the steady stroke ``L
    asin(P / 2R)``); ``rate_mm_s``: ``L`` times the largest ``dbeta/dt`` (``L V / R``
    entering an arc without transition); ``lateral_floor_mm``: the bound of the module's
    docstring, the least lateral peak any gains can reach under the stroke and rate limits.
    """

    speed_kmh: float
    radius_m: float
    stroke_mm: float
    rate_mm_s: float
    lateral_floor_mm: float

    def describe(self, spec: Spec) -> str:
        """The physical reason in one line, with the limits it is measured against."""
        stroke_limit = spec.actuator.stroke_limit_mm
        rate_limit = spec.actuator.stroke_rate_limit_mm_s
        short = []
        if stroke_limit is not None and self.stroke_mm > stroke_limit:
            short.append(f"the stroke limit is {stroke_limit:g} mm")
        if rate_limit is not None and self.rate_mm_s > rate_limit:
            short.append(f"the stroke-rate limit is {rate_limit:g} mm/s")
        return (
            f"R = {self.radius_m:g} m at {self.speed_kmh:g} km/h needs {self.stroke_mm:.0f} mm of steady stroke "
            f"(L P / (2R)) and {self.rate_mm_s:.0f} mm/s of stroke rate (L V / R); {' and '.join(short)}: "
            f"held to them, the lateral error reaches at least {self.lateral_floor_mm:.3g} mm whatever the gains, "
            f"against the {spec.specs.lateral_peak_mm:g} mm of specs.lateral_peak_mm"
        )


def curve_need(spec: Spec, speed_kmh: float, curve: Curve) -> CurveNeed:
    """:class:`CurveNeed` of one speed (km/h) and curve under the spec's track model and
    actuator limits (an absent limit does not bound the stroke)."""
    lever = spec.vehicle.lever_m
    step = spec.controller.sample_time_s / SUBDIVISIONS
    times = np.arange(math.ceil(run_duration_s(spec, speed_kmh, curve) / step) + 1) * step
    beta = np.abs(beta_of_time(spec, speed_kmh, curve, times))
    rate = np.abs(np.diff(beta)) / step
    moving = np.nonzero(beta > 0)[0]
    start = times[max(int(moving[0]) - 1, 0)] if moving.size else times[-1]
    stroke_limit = spec.actuator.stroke_limit_mm
    rate_limit = spec.actuator.stroke_rate_limit_mm_s
    reach = np.full(times.shape, math.inf)
    if stroke_limit is not None:
        reach = np.minimum(reach, stroke_limit / 1e3 / lever)
    if rate_limit is not None:
        reach = np.minimum(reach, rate_limit / 1e3 * np.maximum(times - start, 0.0) / lever)
    shortfall = beta - np.minimum(reach, beta)  # the angle of attack the limits leave, at least (rad)
    integral = np.concatenate(([0.0], np.cumsum((shortfall[1:] + shortfall[:-1]) / 2) * step))
    floor = spec.vehicle.sensor_offset_m * shortfall + kmh_to_m_s(speed_kmh) * integral
    return CurveNeed(
        float(speed_kmh),
        curve.radius_m,
        1e3 * lever * float(beta.max()),
        1e3 * lever * float(rate.max()) if rate.size else 0.0,
        1e3 * float(floor.max()),
    )


def physical_shortfalls(spec: Spec) -> list[CurveNeed]:
    """Every grid speed and curve at which the actuator's limits cannot hold the lateral
    allowance for any gains (the bound of the module's docstring above
    ``specs.lateral_peak_mm``, with 1% for the quadrature); empty without actuator limits."""
    if spec.actuator.stroke_limit_mm is None and spec.actuator.stroke_rate_limit_mm_s is None:
        return []
    found = []
    for speed in spec.operating.speeds_kmh:
        for curve in spec.track.curves:
            need = curve_need(spec, speed, curve)
            if need.lateral_floor_mm > _SLACK * spec.specs.lateral_peak_mm:
                found.append(need)
    return found

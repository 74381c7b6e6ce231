"""Before and during a tune: can the spec be met at all? A bound that proves it cannot,
and the local solver's answer when every start fails.

**The bound** (:func:`curve_need`, :func:`physical_shortfalls`): the least lateral peak
that *any* controller can reach at one speed and curve in the design model
(docs/model.md), whatever its structure, topology, feed-forward form and gains. It is
what perfect feedback cannot beat: the controller learns of the curve only from its
samples, its command is held and late, and the actuator is a limited lag.

The design model samples at ``t_k = k Ts`` and sees ``beta`` as the straight line
between its samples (the first-order hold). Let ``k0`` be the first sample at which
``beta_k`` is not zero (the curve begins at or after ``t_k0-1``). Before ``k0`` every
input of every controller is zero: ``beta_k = 0``, ``theta = 0`` and the lateral
integral ``Ts sum (beta_j + beta_j+1) / 2 = 0``, so the reading ``y_k`` and (in the
cascade) the sampled angle are zero. Every block (PI, feed-forward filter, the
two-degree-of-freedom form's actuator model) is linear and at rest, so every command
before ``k0`` is zero, and the stroke applied over period ``j`` is the command of
sample ``j - d`` (``d = controller.delay_samples``, held for the period). So the
applied stroke is zero until

    t_a = (k0 + d) Ts,

and ``theta = 0`` on ``[0, t_a]``: the time to the first sample that sees the curve,
plus ``d`` periods. After ``t_a`` a design that meets the actuator's limits has
``|u| <= S`` (``actuator.stroke_limit_mm``, judged on the applied stroke) and
``|L dtheta/dt| <= S'`` (``actuator.stroke_rate_limit_mm_s``, judged just after each
instant, the largest rate of the period since the lag relaxes monotonically). Through
the lag ``tau dtheta/dt = u / L - theta`` from rest at ``t_a``,
``theta(t) = int_ta^t exp(-(t - s) / tau) u(s) / (L tau) ds``, so

    |theta(t)| <= r(t) = min( (S / L) (1 - exp(-(t - t_a) / tau)),  S' (t - t_a) / L ),

``r = 0`` before ``t_a`` (an absent limit drops its term; with neither, ``theta`` is
free after ``t_a``). The design model's reading is ``y_k = D (theta_k + beta_k) +
V (Phi_k + B_k)`` with ``Phi_k = int_0^t_k theta dt`` and ``B_k = Ts sum_j<k
(beta_j + beta_j+1) / 2`` (the hold's exact integral). ``theta >= -r`` and
``Phi >= -int r``, so for either sign ``s = +1, -1`` and every sample

    s y_k >= D (s beta_k - r(t_k)) + V (s B_k - int_0^t_k r dt),

and the lateral peak ``max_k |y_k|`` is at least the largest right-hand side over ``k``
and ``s``. Up to ``t_a`` it is ``|y_k|`` itself: the dead time's share, which no
controller can reduce. ``int r`` is taken as the right Riemann sum on
:data:`SUBDIVISIONS` steps a period; ``r`` increases, so the sum is above the
integral and the bound below the true one. Nothing in it depends on the gains or on
the blocks, so it holds for PII, F-PI and F-PII, series and cascade, the ``reference``
and ``two_degree_of_freedom`` feed-forwards alike, on the nominal plant's clean run
(which every design must meet; a noisy run's reference moves the command before the
curve).

At 20 km/h on R = 20 m (``Ts`` = 10 ms, ``d`` = 1, ``D`` = 0.36 m, t2000's geometry)
the curve begins on a sample, ``beta`` rises as ``V^2 t^2 / (2 P R)``, and the applied
stroke first moves 20 ms later, when ``D beta = 0.0171 mm`` and ``V B = 0.0020 mm``:
the bound is 0.0191 mm. The lag of a controller that followed ``beta`` 20 ms late for
ever, ``D (V / R) 20 ms = 2.0 mm`` at the entry's full slope, is not a bound: with the
stroke rate's room (``S' / L`` above ``V / R``) perfect feedback catches up and
anticipates the arc. What the bound decides is a curve the limits cannot follow (a
stroke below ``L beta`` on the arc, a rate below ``L dbeta/dt``) or an allowance
inside the dead time's share.

**Every start** (:class:`Infeasibility` of kind :data:`EVERY_START`): when the bound
does not decide, the tune's own NLPs can still fail from every start. The pipeline
stops early when each breakpoint of a schedule, tuned alone over every curve and plant
model at its speed, fails from every start it was given: the schedule runs exactly
those gains there, so it can do no better. That is a local solver's answer, not a
proof, and the diagnosis says so.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tuner.core.units import kmh_to_m_s
from tuner.model.track import beta_of_time, build_scenario, run_duration_s
from tuner.spec.schema import Curve, Spec

__all__ = [
    "SUBDIVISIONS",
    "BOUND",
    "EVERY_START",
    "CurveNeed",
    "StartTrials",
    "Infeasibility",
    "curve_need",
    "physical_shortfalls",
    "bound_infeasibility",
    "lateral_lower_bound_m",
]

SUBDIVISIONS = 10
"""Steps a controller period for the stroke and rate needs and the reach's integral."""
BOUND = "bound"
"""The kind of an :class:`Infeasibility` proved by the lower bound (:func:`physical_shortfalls`)."""
EVERY_START = "every start"
"""The kind of an :class:`Infeasibility` the local solver found from every start."""
_RELATIVE_SLACK = 1e-9  # floating point in the bound's sums: a spec is refused above allowance (1 + this)


@dataclass(frozen=True)
class CurveNeed:
    """What one curve at one speed asks of the actuator, and the least lateral peak any
    gains can reach there.

    ``stroke_mm``: ``L`` times the largest ``beta`` (on a long arc the steady stroke
    ``L asin(P / 2R)``); ``rate_mm_s``: ``L`` times the largest ``dbeta/dt`` (``L V / R``
    entering an arc without transition); ``lateral_floor_mm``: the bound of the
    module's docstring; ``dead_time_s``: ``t_a`` less the curve's start (the time to the
    first sample that sees it plus ``d`` periods); ``dead_time_mm``: the bound's share
    up to ``t_a``, the reading no controller can reduce.
    """

    speed_kmh: float
    radius_m: float
    stroke_mm: float
    rate_mm_s: float
    lateral_floor_mm: float
    dead_time_s: float = 0.0
    dead_time_mm: float = 0.0

    def limits_short(self, spec: Spec) -> list[str]:
        """The actuator limits below this curve's needs, in words (empty when both hold)."""
        stroke_limit = spec.actuator.stroke_limit_mm
        rate_limit = spec.actuator.stroke_rate_limit_mm_s
        short = []
        if stroke_limit is not None and self.stroke_mm > stroke_limit:
            short.append(f"the stroke limit is {stroke_limit:g} mm")
        if rate_limit is not None and self.rate_mm_s > rate_limit:
            short.append(f"the stroke-rate limit is {rate_limit:g} mm/s")
        return short

    def describe(self, spec: Spec) -> str:
        """The reason in one line: the bound against the allowance, and what sets it."""
        allowance = f"against the {spec.specs.lateral_peak_mm:g} mm of specs.lateral_peak_mm"
        short = self.limits_short(spec)
        if short:
            return (
                f"R = {self.radius_m:g} m at {self.speed_kmh:g} km/h needs {self.stroke_mm:.0f} mm of steady stroke "
                f"(L P / (2R)) and {self.rate_mm_s:.0f} mm/s of stroke rate (L V / R); {' and '.join(short)}: "
                f"held to them, the lateral error reaches at least {self.lateral_floor_mm:.3g} mm whatever the "
                f"gains, {allowance}"
            )
        return (
            f"R = {self.radius_m:g} m at {self.speed_kmh:g} km/h: the wheelset cannot move until "
            f"{1e3 * self.dead_time_s:.3g} ms after the curve begins (the first sample that sees it, then "
            f"controller.delay_samples), and the lateral error reaches at least {self.lateral_floor_mm:.3g} mm "
            f"whatever the gains ({self.dead_time_mm:.3g} mm of it before the wheelset moves), {allowance}"
        )


@dataclass(frozen=True)
class StartTrials:
    """The starts of one problem that ended without a verified answer: ``where`` it was
    (``20 km/h alone``, ``the grid``), each start's name, IPOPT status and violation
    (the largest relative excess of a spec, 0.5 = 50%), and the least-violating gains."""

    where: str
    starts: tuple[str, ...]
    statuses: tuple[str, ...]
    violations: tuple[float, ...]
    gains: dict[str, float]
    speed_kmh: float | None = None  # the breakpoint's speed; None for the grid

    @property
    def least_violation(self) -> float:
        return min(self.violations) if self.violations else math.inf


@dataclass(frozen=True)
class Infeasibility:
    """Why no design can meet the spec, established before the design's end.

    ``kind``: :data:`BOUND` (a proof: ``needs`` are the grid speeds and curves whose
    lower bound exceeds the allowance) or :data:`EVERY_START` (the local solver's
    answer: ``trials`` are the problems that failed from every start).
    """

    kind: str
    needs: tuple[CurveNeed, ...] = ()
    trials: tuple[StartTrials, ...] = ()

    def summary(self) -> str:
        """One line: which of the two, and its numbers."""
        if self.kind == BOUND:
            worst = max(self.needs, key=lambda need: need.lateral_floor_mm)
            return (
                f"proved by the lower bound on the lateral peak: at {len(self.needs)} grid point(s) no gains can "
                f"keep it within the allowance (worst: at least {worst.lateral_floor_mm:.4g} mm at "
                f"{worst.speed_kmh:g} km/h on R = {worst.radius_m:g} m)"
            )
        where = "; ".join(
            f"{trial.where} from {len(trial.starts)} starts, least violation {100 * trial.least_violation:.3g}%"
            for trial in self.trials
        )
        return f"infeasible from every start ({where}): the local solver's answer, not a proof"

    def markdown(self, spec: Spec) -> list[str]:
        """The diagnosis's section: which of the two, and a table of its numbers."""
        allowance = spec.specs.lateral_peak_mm
        if self.kind == BOUND:
            lines = [
                "**Proof: a lower bound.** No gains can reach a lateral peak below the bound in the design model: "
                "the wheelset cannot move before the first sample that sees the curve and "
                "`controller.delay_samples` periods, and then only as fast as the actuator's lag, stroke and "
                "rate limits allow (tuner/design/feasibility.py).",
                "",
                "| speed km/h | radius m | lower bound mm | allowance mm | dead time ms | before the wheelset moves mm "
                "| limits short |",
                "|---:|---:|---:|---:|---:|---:|---|",
            ]
            for need in self.needs:
                short = " and ".join(need.limits_short(spec)) or "none"
                lines.append(
                    f"| {need.speed_kmh:g} | {need.radius_m:g} | {need.lateral_floor_mm:.4g} | {allowance:g} "
                    f"| {1e3 * need.dead_time_s:.3g} | {need.dead_time_mm:.4g} | {short} |"
                )
            return lines
        lines = [
            "**Not a proof: infeasible from every start.** Each problem below ended without a verified answer from "
            "every start the tune gave it, so the tune stopped there (a schedule runs a breakpoint's own gains at "
            "its speed; the one gain set must hold on the whole grid). A local solver's answer: other starts "
            "might succeed.",
            "",
            "| problem | start | IPOPT status | violation |",
            "|---|---|---|---:|",
        ]
        for trial in self.trials:
            for name, status, violation in zip(trial.starts, trial.statuses, trial.violations, strict=True):
                lines.append(f"| {trial.where} | {name} | {status} | {100 * violation:.2f} % |")
        return lines


def _reach_rad(spec: Spec, since_s: np.ndarray) -> np.ndarray:
    """``r``: the largest ``|theta|`` (rad) ``since_s`` after the applied stroke may first
    move (zero before), under the spec's stroke and rate limits (docstring)."""
    since = np.maximum(since_s, 0.0)
    lever = spec.vehicle.lever_m
    reach = np.where(since_s > 0, math.inf, 0.0)
    stroke_limit = spec.actuator.stroke_limit_mm
    rate_limit = spec.actuator.stroke_rate_limit_mm_s
    if stroke_limit is not None:
        lag = -np.expm1(-since / spec.actuator.time_constant_s)
        reach = np.minimum(reach, stroke_limit / 1e3 / lever * lag)
    if rate_limit is not None:
        reach = np.minimum(reach, rate_limit / 1e3 / lever * since)
    return reach


def lateral_lower_bound_m(spec: Spec, speed_kmh: float, curve: Curve) -> tuple[float, float, float]:
    """The module's bound at one speed (km/h) and curve: ``(bound_m, dead_time_s,
    dead_time_share_m)``, the least lateral peak (m) any controller reaches in the design
    model's nominal clean run, the dead time (s) from the curve's start to ``t_a`` and
    the bound's share (m) up to ``t_a``."""
    ts = spec.controller.sample_time_s
    beta = np.asarray(build_scenario(spec, speed_kmh, curve).beta_rad, float)
    moving = np.nonzero(beta)[0]
    if not moving.size:
        return 0.0, 0.0, 0.0
    first = int(moving[0])
    samples = beta.size - 1  # y_k for k = 0 .. samples - 1
    times = np.arange(samples) * ts
    integral = np.concatenate(([0.0], np.cumsum(ts * (beta[1:-1] + beta[:-2]) / 2)))  # B_k, k < samples
    moves_s = (first + spec.controller.delay_samples) * ts  # t_a
    reach = _reach_rad(spec, times - moves_s)
    fine = np.arange(1, samples * SUBDIVISIONS) * (ts / SUBDIVISIONS)  # right ends of the sub-steps
    fine_reach = _reach_rad(spec, fine - moves_s)
    reach_integral = np.concatenate(([0.0], np.cumsum(fine_reach)))[::SUBDIVISIONS] * (ts / SUBDIVISIONS)
    sensor, speed = spec.vehicle.sensor_offset_m, kmh_to_m_s(speed_kmh)
    with np.errstate(invalid="ignore"):
        bound = np.maximum(
            sensor * (beta[:samples] - reach) + speed * (integral - reach_integral),
            sensor * (-beta[:samples] - reach) + speed * (-integral - reach_integral),
        )
    bound = np.where(np.isnan(bound), -math.inf, bound)
    before = times <= moves_s
    return float(max(bound.max(), 0.0)), moves_s - spec.track.lead_s, float(max(bound[before].max(), 0.0))


def curve_need(spec: Spec, speed_kmh: float, curve: Curve) -> CurveNeed:
    """:class:`CurveNeed` of one speed (km/h) and curve under the spec's track model and
    actuator limits (an absent limit does not bound the stroke)."""
    return _with_bound(spec, speed_kmh, curve, lateral_lower_bound_m(spec, speed_kmh, curve))


def _with_bound(spec: Spec, speed_kmh: float, curve: Curve, bound: tuple[float, float, float]) -> CurveNeed:
    lever = spec.vehicle.lever_m
    step = spec.controller.sample_time_s / SUBDIVISIONS
    times = np.arange(math.ceil(run_duration_s(spec, speed_kmh, curve) / step) + 1) * step
    beta = np.abs(beta_of_time(spec, speed_kmh, curve, times))
    rate = np.abs(np.diff(beta)) / step
    bound_m, dead_time_s, dead_time_m = bound
    return CurveNeed(
        float(speed_kmh),
        curve.radius_m,
        1e3 * lever * float(beta.max()),
        1e3 * lever * float(rate.max()) if rate.size else 0.0,
        1e3 * bound_m,
        dead_time_s,
        1e3 * dead_time_m,
    )


def physical_shortfalls(spec: Spec, speeds_kmh: Sequence[float] | None = None) -> list[CurveNeed]:
    """Every grid speed (or one of ``speeds_kmh``) and curve at which no gains can hold
    the lateral allowance: the bound of the module's docstring above
    ``specs.lateral_peak_mm``."""
    allowance_m = 1e-3 * spec.specs.lateral_peak_mm * (1 + _RELATIVE_SLACK)
    found = []
    for speed in spec.operating.speeds_kmh if speeds_kmh is None else speeds_kmh:
        for curve in spec.track.curves:
            bound = lateral_lower_bound_m(spec, speed, curve)
            if bound[0] > allowance_m:  # the needs in words only where the bound decides
                found.append(_with_bound(spec, speed, curve, bound))
    return found


def bound_infeasibility(spec: Spec) -> Infeasibility | None:
    """The :data:`BOUND` infeasibility of ``spec`` (:func:`physical_shortfalls`), or None
    when the bound holds the allowance at every grid speed and curve."""
    needs = physical_shortfalls(spec)
    return Infeasibility(BOUND, needs=tuple(needs)) if needs else None

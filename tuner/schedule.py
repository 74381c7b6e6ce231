"""A gain schedule over speed (issue 4): tuned breakpoints, smoothed, verified densely.

The tram knows its speed on board but often not its next curve's radius, so the
schedule is over speed: at each breakpoint (every ``operating.schedule_step_kmh``
from the lowest grid speed to the highest, and every grid speed) one gain set robust
over all the spec's curves, tuned by the NLP of :mod:`tuner.problem` warm-started
from its neighbour. A convex QP (cvxpy + Clarabel) then smooths the schedule: it keeps
each breakpoint's log-gains close to their tuned values and penalises their
curvature across breakpoints, inside the bounds. The controller interpolates the
gains linearly between breakpoints (:func:`tuner.export.interpolate_gains`), so the
interpolated gains are verified by the figures code at every breakpoint and at four
speeds between each pair. A breakpoint that smoothing broke is pinned to its tuned
gains; a speed between breakpoints that fails gets a breakpoint of its own. Whatever
still fails is reported, never hidden.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import cvxpy as cp
import numpy as np

from tuner.export import interpolate_gains
from tuner.figures import evaluate, spec_margins
from tuner.solve import solve_at
from tuner.spec import Spec

__all__ = [
    "SpeedVerdict",
    "Schedule",
    "breakpoint_speeds",
    "smooth_schedule",
    "tightened",
    "verify_schedule",
    "build_schedule",
]

_BETWEEN = 4  # verified speeds between two breakpoints
_PIN = 1e4  # fidelity weight of a breakpoint that smoothing must not move
_ROUNDS = 8
_ROOM = 0.01  # breakpoints are tuned 1% inside every limit
_MOST_ADDED = 12  # breakpoints the verification may add before it reports what still fails


@dataclass(frozen=True)
class SpeedVerdict:
    """The interpolated gains at one speed, judged over every curve."""

    speed_kmh: float
    breakpoint: bool
    gains: dict[str, float]
    lateral_peak_mm: float
    worst_margin: float
    worst_spec: str
    failing: tuple[str, ...]

    @property
    def passed(self) -> bool:
        return not self.failing


@dataclass(frozen=True)
class Schedule:
    """Breakpoints after smoothing, as tuned, and the dense verification."""

    rows: tuple[dict[str, float], ...]
    tuned: tuple[dict[str, float], ...]
    verdicts: tuple[SpeedVerdict, ...]
    added_kmh: tuple[float, ...]
    anchored_kmh: tuple[float, ...]  # breakpoints left at (or returned to) the grid's gains

    @property
    def passed(self) -> bool:
        return all(verdict.passed for verdict in self.verdicts)


def breakpoint_speeds(spec: Spec) -> list[float]:
    """Breakpoints (km/h): every schedule step over the grid's range, and each grid speed."""
    speeds = spec.operating.speeds_kmh
    step = spec.operating.schedule_step_kmh
    low, high = min(speeds), max(speeds)
    count = math.floor((high - low) / step + 1e-9)
    points = {round(low + index * step, 9) for index in range(count + 1)} | set(speeds)
    return sorted(points)


def _curvature_operator(speeds_kmh: list[float]) -> np.ndarray:
    """Second divided differences over the breakpoints, scaled by the mean spacing."""
    count = len(speeds_kmh)
    operator = np.zeros((max(count - 2, 0), count))
    spacing = np.diff(speeds_kmh)
    mean = float(np.mean(spacing)) if spacing.size else 1.0
    for row in range(count - 2):
        left, right = spacing[row], spacing[row + 1]
        operator[row, row : row + 3] = np.array([1 / left, -1 / left - 1 / right, 1 / right]) * mean
    return operator


@lru_cache(maxsize=32)
def _smoother(speeds_kmh: tuple[float, ...], width: int, smoothing: float):
    """The smoothing QP of a set of breakpoints, built once; DPP in its parameters."""
    count = len(speeds_kmh)
    smoothed = cp.Variable((count, width))
    root_weights = cp.Parameter((count, 1), nonneg=True)
    weighted_target = cp.Parameter((count, width))
    lower, upper = cp.Parameter((count, width)), cp.Parameter((count, width))
    operator = _curvature_operator(list(speeds_kmh))
    objective = cp.sum_squares(cp.multiply(root_weights, smoothed) - weighted_target)
    objective += smoothing * cp.sum_squares(operator @ smoothed)
    problem = cp.Problem(cp.Minimize(objective), [smoothed >= lower, smoothed <= upper])
    return problem, smoothed, root_weights, weighted_target, lower, upper


def smooth_schedule(
    speeds_kmh: list[float],
    tuned_log: np.ndarray,
    weights: np.ndarray,
    log_lower: np.ndarray,
    log_upper: np.ndarray,
    smoothing: float,
) -> np.ndarray:
    """The smoothed log-gains (breakpoints x gains): a QP solved by Clarabel.

    Minimises ``sum_k w_k |Y_k - T_k|^2 + smoothing |M Y|^2`` with ``M`` the scaled
    second difference over the breakpoints, subject to the gains' bounds.
    """
    count, width = tuned_log.shape
    if count < 3 or smoothing == 0:
        return np.clip(tuned_log, log_lower, log_upper)
    problem, smoothed, root_weights, weighted_target, lower, upper = _smoother(tuple(speeds_kmh), width, smoothing)
    roots = np.sqrt(np.asarray(weights, float))[:, None]
    root_weights.value = roots
    weighted_target.value = roots * tuned_log
    lower.value, upper.value = np.tile(log_lower, (count, 1)), np.tile(log_upper, (count, 1))
    problem.solve(solver=cp.CLARABEL)
    return np.clip(np.asarray(smoothed.value, float), log_lower, log_upper)


def tightened(spec: Spec, fraction: float) -> Spec:
    """The spec with every limit ``fraction`` stricter, to tune breakpoints with room
    for the interpolation between them (which is verified against the spec itself)."""
    limits, actuator = spec.specs, spec.actuator
    keep = 1 - fraction

    def scaled(value: float | None, factor: float) -> float | None:
        return None if value is None else value * factor

    window = limits.bandwidth_ratio
    specs = limits.model_copy(
        update={
            "lateral_peak_mm": limits.lateral_peak_mm * keep,
            "bandwidth_ratio": None if window is None else (window[0] / keep, window[1] * keep),
            "overshoot_pct": scaled(limits.overshoot_pct, keep),
            "max_sensitivity": None if limits.max_sensitivity is None else 1 + (limits.max_sensitivity - 1) * keep,
            "max_noise_gain": scaled(limits.max_noise_gain, keep),
        }
    )
    actuator = actuator.model_copy(
        update={
            "stroke_limit_mm": scaled(actuator.stroke_limit_mm, keep),
            "stroke_rate_limit_mm_s": scaled(actuator.stroke_rate_limit_mm_s, keep),
        }
    )
    return spec.model_copy(update={"specs": specs, "actuator": actuator})


def _dense_speeds(breakpoints_kmh: list[float]) -> list[tuple[float, bool]]:
    speeds = []
    for left, right in itertools.pairwise(breakpoints_kmh):
        speeds.append((left, True))
        speeds += [(left + (right - left) * i / (_BETWEEN + 1), False) for i in range(1, _BETWEEN + 1)]
    speeds.append((breakpoints_kmh[-1], True))
    return speeds


def verify_schedule(spec: Spec, rows: tuple[dict[str, float], ...]) -> list[SpeedVerdict]:
    """The interpolated gains at every breakpoint and four speeds between each pair."""
    verdicts = []
    for speed, is_breakpoint in _dense_speeds([row["speed_kmh"] for row in rows]):
        gains = interpolate_gains(rows, speed)
        evaluation = evaluate(spec, gains, [speed])
        margins = [(margin, name) for point in evaluation.points for name, margin in spec_margins(spec, point).items()]
        worst_margin, worst_spec = min(margins)
        failing = sorted(
            {name for point in evaluation.points for name, ok in point.checks.items() if not ok} - {"lateral_target"}
        )
        peak = max(point.lateral_peak_mm for point in evaluation.points)
        verdicts.append(SpeedVerdict(speed, is_breakpoint, gains, peak, worst_margin, worst_spec, tuple(failing)))
    return verdicts


def build_schedule(spec: Spec, anchor: dict[str, float], progress: Callable[[str], None] | None = None) -> Schedule:
    """Tune, smooth and verify the schedule around ``anchor``, the gains tuned over the
    whole grid.

    Every breakpoint is tuned from the anchor, so all stay in its basin (the NLP has
    several), inside the spec tightened by 1%. A breakpoint whose tuning does not beat
    the anchor there, or that the verification finds failing even when pinned, falls
    back to the anchor; so does a breakpoint added between two others when its own
    tuning fails. The anchor meets the spec at every grid speed, so the fallback can
    only fail where fixed gains fail too, and that is reported.
    """
    progress = progress or (lambda message: None)
    keys = list(anchor)
    bounds = spec.gain_bounds()
    log_lower = np.log([bounds[key][0] for key in keys])
    log_upper = np.log([bounds[key][1] for key in keys])
    tuned: dict[float, dict[str, float]] = {}
    fallen_back: set[float] = set()
    strict = tightened(spec, _ROOM)

    def tune_breakpoint(speed: float) -> None:
        progress(f"schedule: tuning the breakpoint at {speed:g} km/h")
        record, _ = solve_at(strict, [speed], anchor, f"{speed:g} km/h")
        baseline = max(point.lateral_peak_mm for point in evaluate(spec, anchor, [speed]).points)
        if record.passed and record.objective <= baseline:
            tuned[speed] = record.gains
        else:
            tuned[speed] = dict(anchor)
            fallen_back.add(speed)

    for speed in breakpoint_speeds(spec):
        tune_breakpoint(speed)
    weights = {speed: 1.0 for speed in tuned}
    added: list[float] = []
    for _ in range(_ROUNDS):
        speeds = sorted(tuned)
        progress(f"schedule: smoothing {len(speeds)} breakpoints and verifying between them")
        tuned_log = np.log([[tuned[speed][key] for key in keys] for speed in speeds])
        smoothed = smooth_schedule(
            speeds,
            tuned_log,
            np.array([weights[s] for s in speeds]),
            log_lower,
            log_upper,
            spec.operating.schedule_smoothing,
        )
        rows = tuple(
            {"speed_kmh": speed, **dict(zip(keys, np.exp(values).tolist(), strict=True))}
            for speed, values in zip(speeds, smoothed, strict=True)
        )
        verdicts = verify_schedule(spec, rows)
        failing = [verdict for verdict in verdicts if not verdict.passed]
        if not failing:
            break
        changed = False
        worst_between: dict[float, SpeedVerdict] = {}
        for verdict in failing:  # between two breakpoints, only the worst speed gets one
            if not verdict.breakpoint:
                left = max(speed for speed in tuned if speed < verdict.speed_kmh)
                if left not in worst_between or verdict.worst_margin < worst_between[left].worst_margin:
                    worst_between[left] = verdict
        for verdict in [v for v in failing if v.breakpoint] + list(worst_between.values()):
            speed = verdict.speed_kmh
            if verdict.breakpoint and weights[speed] < _PIN:
                weights[speed] = _PIN  # smoothing moved it: keep it where it was tuned
                changed = True
            elif verdict.breakpoint and speed not in fallen_back:
                tuned[speed] = dict(anchor)
                fallen_back.add(speed)
                changed = True
            elif not verdict.breakpoint and len(added) < _MOST_ADDED:
                tune_breakpoint(speed)
                weights[speed] = _PIN
                added.append(speed)
                changed = True
            elif not verdict.breakpoint:  # out of new breakpoints: the neighbours fall back
                for neighbour in (max(s for s in tuned if s < speed), min(s for s in tuned if s > speed)):
                    if neighbour not in fallen_back:
                        tuned[neighbour], weights[neighbour] = dict(anchor), _PIN
                        fallen_back.add(neighbour)
                        changed = True
        if not changed:
            break
    tuned_rows = tuple({"speed_kmh": speed, **tuned[speed]} for speed in sorted(tuned))
    return Schedule(rows, tuned_rows, tuple(verdicts), tuple(sorted(added)), tuple(sorted(fallen_back)))

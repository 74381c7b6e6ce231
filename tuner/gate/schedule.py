"""The gate's own reading of a gain schedule: the gains at a speed, and the speeds checked.

Part of ``tuner check`` (:mod:`tuner.gate`), written apart from the design's
:mod:`tuner.model.scenarios` (tests/gate/test_gate.py bans that import).

:func:`scheduled_gains` is the exported controller's interpolation (``tuner_gains_at``
of ``schedule.h``), written again: linear between breakpoints, clamped to the first and
last breakpoint outside them, a speed that is not a number given the first's gains.

:func:`check_speeds` chooses where the gate looks: where the design did *not*. The
schedule NLP holds its specs at every breakpoint and ``operating.schedule_between``
evenly spaced speeds inside each interval, so the gate takes the grid's speeds and the
breakpoints (what the design claims), the midpoint between each two consecutive
speeds of the NLP's, and :data:`RANDOM_SPEEDS` speeds drawn uniformly over the
operating range with the fixed seed :data:`SPEED_SEED` (recorded in the check's
output). Without a schedule the NLP's speeds are the grid's.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from tuner.spec.schema import Spec

__all__ = ["RANDOM_SPEEDS", "SPEED_SEED", "CheckSpeeds", "check_speeds", "design_speeds", "scheduled_gains"]

RANDOM_SPEEDS = 8
"""Speeds drawn at random over the operating range, besides the midpoints."""
SPEED_SEED = 20
"""Seed of :func:`numpy.random.default_rng` for those speeds: fixed, so a check repeats."""
_DIGITS = 9  # speeds are rounded to 1e-9 km/h, so a speed met twice is checked once


def scheduled_gains(rows: Sequence[Mapping[str, float]], speed_kmh: float) -> dict[str, float]:
    """The gains (each key of the rows but ``speed_kmh``) at ``speed_kmh`` (km/h) of
    breakpoint rows with strictly increasing ``speed_kmh``, as the exported controller
    computes them."""
    speeds = [row["speed_kmh"] for row in rows]
    last = len(rows) - 1
    if not speed_kmh > speeds[0]:  # at or below the first breakpoint, or not a number
        return {key: value for key, value in rows[0].items() if key != "speed_kmh"}
    if speed_kmh >= speeds[last]:
        return {key: value for key, value in rows[last].items() if key != "speed_kmh"}
    upper = next(index for index, speed in enumerate(speeds) if speed > speed_kmh)
    below, above = rows[upper - 1], rows[upper]
    fraction = (speed_kmh - speeds[upper - 1]) / (speeds[upper] - speeds[upper - 1])
    return {key: below[key] + fraction * (above[key] - below[key]) for key in below if key != "speed_kmh"}


def design_speeds(spec: Spec, breakpoints_kmh: Sequence[float]) -> list[float]:
    """The speeds (km/h) at which the design holds its specs: the breakpoints and
    ``operating.schedule_between`` evenly spaced speeds inside each interval; without
    a schedule (no breakpoints), the grid's."""
    if not breakpoints_kmh:
        return sorted(spec.operating.speeds_kmh)
    between = spec.operating.schedule_between
    speeds = list(breakpoints_kmh[:1])
    for low, high in itertools.pairwise(breakpoints_kmh):
        speeds += [low + (high - low) * k / (between + 1) for k in range(1, between + 2)]
    return speeds


@dataclass(frozen=True)
class CheckSpeeds:
    """The speeds the gate checks (km/h, sorted), and how the random ones were drawn."""

    speeds: tuple[float, ...]
    midpoints: tuple[float, ...]
    random: tuple[float, ...]
    seed: int

    def as_dict(self) -> dict[str, object]:
        return {
            "speeds_kmh": list(self.speeds),
            "midpoints_kmh": list(self.midpoints),
            "random_kmh": list(self.random),
            "seed": self.seed,
        }

    def describe(self) -> str:
        """The speeds in words, for the check's title."""
        return (
            f"{len(self.speeds)} speeds (grid, breakpoints, {len(self.midpoints)} midpoints between the design's "
            f"speeds, {len(self.random)} random, seed {self.seed})"
        )


def check_speeds(spec: Spec, breakpoints_kmh: Sequence[float] = ()) -> CheckSpeeds:
    """Where the gate checks a schedule of ``breakpoints_kmh`` (km/h; empty: fixed gains)."""
    designed = design_speeds(spec, breakpoints_kmh)
    midpoints = [round((low + high) / 2, _DIGITS) for low, high in itertools.pairwise(designed) if high > low]
    claimed = {round(float(speed), _DIGITS) for speed in [*spec.operating.speeds_kmh, *breakpoints_kmh]}
    low, high = min(claimed), max(claimed)
    random: list[float] = []
    if high > low:
        drawn = np.random.default_rng(SPEED_SEED).uniform(low, high, RANDOM_SPEEDS)
        random = [round(float(speed), _DIGITS) for speed in drawn]
    speeds = sorted(claimed | set(midpoints) | set(random))
    return CheckSpeeds(tuple(speeds), tuple(midpoints), tuple(random), SPEED_SEED)

"""The gain schedule's interpolation: the one law by which a speed gets its gains.

Linear between breakpoints, clamped to the first and last outside them; a speed that
is not a number gets the first breakpoint's gains. The design model, the robustness
screen, the sensitivities, the report and the exported controller (C and structured
text, :mod:`tuner.results.schedule_files`) all use these operations, in this order.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from tuner.core.errors import GainsError
from tuner.results.gains import GainsRecord

__all__ = ["bracket", "interpolate", "breakpoint_gains", "gains_at_speed"]


def bracket(speeds_kmh: Sequence[float], speed_kmh: float) -> tuple[int, int, float]:
    """``(lower, upper, fraction)`` of ``speed_kmh`` in strictly increasing breakpoints:
    linear between them, clamped outside; a speed that is not a number gets the first.
    The operations of the exported ``tuner_gains_at``, in its order."""
    lower = upper = 0
    fraction = 0.0
    if speed_kmh >= speeds_kmh[-1]:
        lower = upper = len(speeds_kmh) - 1
    elif speed_kmh > speeds_kmh[0]:
        while speed_kmh >= speeds_kmh[lower + 1]:
            lower += 1
        upper = lower + 1
        fraction = (speed_kmh - speeds_kmh[lower]) / (speeds_kmh[upper] - speeds_kmh[lower])
    return lower, upper, fraction


def interpolate(schedule: Sequence[Mapping[str, float]], speed_kmh: float) -> dict[str, float]:
    """The gains at ``speed_kmh`` (km/h) of a schedule of ``{speed_kmh, <gain keys>}`` rows.

    Linear between breakpoints, clamped to the first and last breakpoint outside them;
    a speed that is not a number gets the first breakpoint's gains (:func:`bracket`). The
    same operations, in the same order, as the generated C (``tuner_gains_at``) and
    structured text (``FB_TunerSchedule``), so all three agree to the last bit on IEEE
    doubles.

    Parameters
    ----------
    schedule
        Rows with strictly increasing ``speed_kmh`` (km/h), as ``GainsRecord.schedule``.
    speed_kmh
        Vehicle speed (km/h).

    Returns
    -------
    dict
        Each gain key of the rows (all but ``speed_kmh``) and its interpolated value.

    Raises
    ------
    GainsError
        The schedule is empty.
    """
    if not schedule:
        raise GainsError("schedule: expected at least one breakpoint, got none")
    lower, upper, fraction = bracket([row["speed_kmh"] for row in schedule], speed_kmh)
    below, above = schedule[lower], schedule[upper]
    return {key: below[key] + fraction * (above[key] - below[key]) for key in below if key != "speed_kmh"}


def breakpoint_gains(schedule: Sequence[Mapping[str, float]]) -> list[dict[str, float]]:
    """Each row's gains without its ``speed_kmh``: the breakpoints as the design's
    scenario sets take them (with the rows' speeds beside them)."""
    return [{key: value for key, value in row.items() if key != "speed_kmh"} for row in schedule]


def gains_at_speed(record: GainsRecord, speed_kmh: float) -> dict[str, float]:
    """The gains at a speed (km/h): the schedule interpolated as the controller does it
    (:func:`interpolate`), else the one gain set."""
    if record.schedule:
        return interpolate(record.schedule, speed_kmh)
    return dict(record.gains)

"""Speed changes through a curve: the spec's ``track.speed_changes`` (docs/spec.md, docs/model.md).

Each entry names a curve of ``track.curves`` by its index and gives the speed the
tram enters it at and the speed it leaves it at. The speed is the entry speed until
the front pivot reaches the curve (the start of its first transition), changes at a
constant acceleration *in time* (braking when the exit speed is the lower) until the
front pivot leaves it (the end of its second transition), then holds the exit speed.

:class:`SpeedChange` checks what one entry can check alone (each speed a plausible
number); :func:`check_speed_changes` what needs the whole spec (the curve exists, both
speeds inside the operating range the schedule covers), called by
:class:`tuner.spec.schema.Spec` on construction. A speed change's run is never longer
than the constant-speed run at its slower speed, which the work budget already counts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from pydantic import BaseModel, ConfigDict

from tuner.spec.validation import ranged

__all__ = ["Peaks", "SpeedChange", "SpeedChangeFigures", "check_speed_changes", "speed_change_checks"]

if TYPE_CHECKING:  # to the type checker the ranged numbers are their Python types
    _Speed = float
    _Index = int
else:
    _Speed = ranged(0.5, 100.0, "km/h", "trams run from walking pace to 80 km/h on their own track")
    _Index = ranged(0, 49, "", "the index of a curve of track.curves, counted from 0", integer=True)


class SpeedChange(BaseModel):
    """A run through one curve of ``track.curves`` (``curve``, its index from 0) whose
    speed goes from ``entry_speed_kmh`` (km/h) as the front pivot enters the curve to
    ``exit_speed_kmh`` (km/h) as it leaves, at a constant acceleration in time."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)

    curve: _Index
    entry_speed_kmh: _Speed
    exit_speed_kmh: _Speed

    @property
    def braking(self) -> bool:
        """The exit speed is below the entry speed."""
        return self.exit_speed_kmh < self.entry_speed_kmh

    def describe(self) -> str:
        """The profile in words: ``18 -> 6 km/h``."""
        return f"{self.entry_speed_kmh:g} -> {self.exit_speed_kmh:g} km/h"


def check_speed_changes(spec) -> None:
    """Raise ``ValueError`` naming ``track.speed_changes[i].<field>`` for a speed change
    whose curve is not in ``track.curves`` or whose speed lies outside the operating
    range (the grid's slowest to fastest speed, km/h: the range the schedule's
    breakpoints cover and the design holds its specs over)."""
    changes = spec.track.speed_changes
    if not changes:
        return
    curves = spec.track.curves or ()
    speeds = spec.operating.speeds_kmh
    low, high = min(speeds), max(speeds)
    for index, change in enumerate(changes):
        where = f"track.speed_changes[{index}]"
        if change.curve >= len(curves):
            raise ValueError(
                f"{where}.curve: expected the index of a curve of track.curves (0 to {len(curves) - 1}), "
                f"got {change.curve}"
            )
        for key in ("entry_speed_kmh", "exit_speed_kmh"):
            value = getattr(change, key)
            if not low <= value <= high:
                raise ValueError(
                    f"{where}.{key}: expected a speed within operating.speeds_kmh's range, "
                    f"{low:g} to {high:g} km/h (where the design holds its specs), got {value:g}"
                )


@dataclass(frozen=True)
class Peaks:
    """The largest absolute lateral reading (mm), stroke (mm) and stroke rate (mm/s) of one run."""

    lateral_mm: float
    stroke_mm: float
    stroke_rate_mm_s: float

    def as_dict(self) -> dict[str, float]:
        return {
            "lateral_peak_mm": self.lateral_mm,
            "stroke_peak_mm": self.stroke_mm,
            "stroke_rate_peak_mm_s": self.stroke_rate_mm_s,
        }


@dataclass(frozen=True)
class SpeedChangeFigures:
    """A speed change's run and the constant-speed runs at its entry and exit speeds
    (each with the gains the schedule gives at that speed), and which spec the speed
    change's run meets (:func:`speed_change_checks`). The design model
    (:mod:`tuner.model.speed_change`) and the independent check
    (:mod:`tuner.gate.speed_change`) each fill it with their own numbers."""

    change: SpeedChange
    radius_m: float
    angle_deg: float
    run: Peaks
    entry: Peaks
    exit: Peaks
    checks: dict[str, bool] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        """Every gating spec holds on the speed change's run (the lateral target does not gate)."""
        return all(ok for name, ok in self.checks.items() if name != "lateral_target")

    def as_dict(self) -> dict[str, object]:
        return {
            "curve": self.change.curve,
            "radius_m": self.radius_m,
            "angle_deg": self.angle_deg,
            "entry_speed_kmh": self.change.entry_speed_kmh,
            "exit_speed_kmh": self.change.exit_speed_kmh,
            **self.run.as_dict(),
            "entry_constant": self.entry.as_dict(),
            "exit_constant": self.exit.as_dict(),
            "pass": dict(self.checks),
        }


def speed_change_checks(spec, run: Peaks) -> dict[str, bool]:
    """Which of the spec's run limits a speed change's run meets: the lateral allowance
    (and target, reported only), and the stroke and stroke-rate limits the spec sets.
    A peak that is not finite (a loop that diverged) meets none."""
    limits = spec.specs
    checks = {"lateral_peak": run.lateral_mm <= limits.lateral_peak_mm}
    if limits.lateral_target_mm is not None:
        checks["lateral_target"] = run.lateral_mm <= limits.lateral_target_mm
    if spec.actuator.stroke_limit_mm is not None:
        checks["stroke"] = run.stroke_mm <= spec.actuator.stroke_limit_mm
    if spec.actuator.stroke_rate_limit_mm_s is not None:
        checks["stroke_rate"] = run.stroke_rate_mm_s <= spec.actuator.stroke_rate_limit_mm_s
    return checks

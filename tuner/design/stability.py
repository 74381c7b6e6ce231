"""Robust stability screen: is the tuned loop stable over the plant it may meet?

``tune`` calls a design met only when its discrete closed loop (the design model of
:mod:`tuner.model.loop`) decays within ``specs.slowest_decay_s`` at every grid speed
under every plant of the spec's ``robustness`` box, or, without that section, under
the actuator time constant scaled by 0.7 to 1.3: a spectral radius at most
``exp(-Ts / slowest_decay_s)`` over the whole box, not only below 1 and not only at
the nominal plant. A loop whose radius is a hair below 1 is stable by the letter and
one parameter away from instability. The controller keeps its nominal model throughout
(the feed-forward's tau and L, the gains scheduled at the nominal speed), as docs/model.md
(the loop) says. The tau interval is sampled at :data:`INTERVAL_POINTS` points and every
other scale of the box at :data:`OTHER_POINTS`, the ends included.

The screen reports the design's smallest stability margin, ``1 - radius``, with the
slowest mode's decay time ``-Ts / ln(radius)``, and a warning in words when that mode
takes more than :data:`WARNING_SHARE` of the allowed decay time.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from tuner.core.units import kmh_to_m_s
from tuner.model.buffers import evaluated
from tuner.model.evaluate import design_plant, gain_vector
from tuner.model.loop import loop_model
from tuner.results.interpolation import interpolate
from tuner.spec.schema import Spec
from tuner.spec.verdicts import decay_time_s

__all__ = [
    "DEFAULT_TAU_SCALE",
    "INTERVAL_POINTS",
    "OTHER_POINTS",
    "WARNING_SHARE",
    "StabilityScreen",
    "robust_stability",
    "tune_verdict",
]

DEFAULT_TAU_SCALE = (0.7, 1.3)  # actuator tau without a robustness section (docs/spec.md, safe defaults)
INTERVAL_POINTS = 15  # the tau interval: 13 inner points and its two ends
OTHER_POINTS = 5  # each other scale of the box: 3 inner points and the ends
WARNING_SHARE = 0.5
"""A slowest mode that takes more than this share of ``specs.slowest_decay_s`` to decay
gets a warning: a loop that slow drifts for seconds after every disturbance, and the
optimiser leaves it there whenever nothing but the decay limit stops it."""
# the scales of the robustness box and the plant entry each scales; fields the spec lacks are skipped
_BOX = {"tau_scale": 0, "sensor_offset_scale": 1, "lever_scale": 2, "speed_scale": 3}


@dataclass(frozen=True)
class StabilityScreen:
    """The largest closed-loop spectral radius over the screened plants, and where.

    Parameters
    ----------
    source
        Where the box came from, in words (the spec's section or the default).
    plants
        Number of (speed, plant) pairs screened.
    radius
        Largest spectral radius found (below 1: stable).
    speed_kmh, scales
        Where it was found: nominal speed (km/h) and each scale of the box.
    missing
        The spec limits whose absence let the screen decide (empty when all are set).
    """

    source: str
    plants: int
    radius: float
    speed_kmh: float
    scales: dict[str, float]
    missing: tuple[str, ...]
    sample_time_s: float = 0.01
    decay_limit_s: float = math.inf

    @property
    def stable(self) -> bool:
        """Every screened plant decays within the spec's slowest decay: a spectral radius
        at most ``exp(-Ts / slowest_decay_s)``."""
        return self.radius <= math.exp(-self.sample_time_s / self.decay_limit_s) and self.radius < 1.0

    @property
    def margin(self) -> float:
        """The smallest stability margin over the screened plants, ``1 - radius``."""
        return 1.0 - self.radius

    @property
    def decay_s(self) -> float:
        """The slowest mode's decay time (s), ``-Ts / ln(radius)``; inf when unstable."""
        return decay_time_s(self.radius, self.sample_time_s)

    def _where(self) -> str:
        scales = ", ".join(f"{name.removesuffix('_scale')} x{value:.3g}" for name, value in self.scales.items())
        return f"at {self.speed_kmh:g} km/h with {scales}"

    def describe(self) -> str:
        """One line saying what was screened and what came out, with the smallest stability margin."""
        head = f"robust stability ({self.source}, {self.plants} plants): "
        margin = (
            f"smallest stability margin 1 - rho = {100 * self.margin:.3g}% (spectral radius {self.radius:.6f}, "
            f"slowest mode {self.decay_s:.3g} s) {self._where()}"
        )
        if self.stable:
            return (
                head + f"stable, every mode decays within {self.decay_limit_s:g} s (specs.slowest_decay_s); " + margin
            )
        if self.radius < 1.0:
            slow = f"TOO SLOW, a mode decays slower than {self.decay_limit_s:g} s (specs.slowest_decay_s): "
            return head + slow + margin
        unset = f"; the spec sets no {', '.join(self.missing)}" if self.missing else ""
        return head + f"UNSTABLE, spectral radius {self.radius:.6f} {self._where()}{unset}"

    def warning(self) -> str | None:
        """A warning in words when the slowest mode takes more than :data:`WARNING_SHARE`
        of the allowed decay time (None otherwise, and for an unstable loop, which fails)."""
        if not self.radius < 1.0 or not self.decay_s > WARNING_SHARE * self.decay_limit_s:
            return None
        return (
            f"warning: the slowest closed-loop mode takes {self.decay_s:.3g} s to fall by a factor e "
            f"{self._where()} (the spectral radius {self.radius:.6f} is {100 * self.margin:.3g}% inside the unit "
            f"circle): after every curve the loop creeps back for that long, and a small change of the plant or "
            f"the gains moves it nearer instability; a lower specs.slowest_decay_s designs a faster decay"
        )


def _intervals(spec: Spec) -> tuple[str, dict[str, tuple[float, ...]]]:
    robustness = spec.robustness
    if robustness is None:
        low, high = DEFAULT_TAU_SCALE
        taus = tuple(float(v) for v in np.linspace(low, high, INTERVAL_POINTS))
        return "default tau x0.7..1.3, no robustness section", {"tau_scale": taus}
    intervals = {}
    for name in _BOX:
        values = getattr(robustness, name, None)
        if values:
            low, high = min(values), max(values)
            points = INTERVAL_POINTS if name == "tau_scale" else OTHER_POINTS
            intervals[name] = tuple(float(v) for v in np.linspace(low, high, points)) if high > low else (low,)
    return "robustness box", intervals


def _missing(spec: Spec) -> tuple[str, ...]:
    missing = []
    if spec.robustness is None:
        missing.append("robustness section")
    if spec.specs.max_sensitivity is None:
        missing.append("specs.max_sensitivity")
    return tuple(missing)


def robust_stability(
    spec: Spec, gains: Mapping[str, float], schedule: Sequence[Mapping[str, float]] | None = None
) -> StabilityScreen:
    """Screen ``gains`` (or the interpolated ``schedule``) over the spec's plant box.

    Parameters
    ----------
    spec
        The spec: its grid speeds (km/h), nominal plant and ``robustness`` box.
    gains
        The fixed gains, used when there is no schedule.
    schedule
        Rows ``{speed_kmh, <gain keys>}``; then the gains at each speed are interpolated,
        and the breakpoints and the midpoints between them are screened too.

    Returns
    -------
    StabilityScreen
        The largest spectral radius and where it was found.
    """
    model = loop_model(spec.controller)
    source, intervals = _intervals(spec)
    speeds = set(spec.operating.speeds_kmh)
    if schedule:
        breakpoints = [row["speed_kmh"] for row in schedule]
        speeds |= set(breakpoints) | {(a + b) / 2 for a, b in itertools.pairwise(breakpoints)}
    nominal = design_plant(spec, 0.0)  # the feed-forward's model (entries 4, 5) stays nominal
    worst_radius, worst_speed, worst_scales = -np.inf, 0.0, {}
    count = 0
    combinations = list(itertools.product(*intervals.values()))
    # every plant of a speed in one mapped call of the loop's matrices, their eigenvalues
    # in one batched call: the same numbers as spectral_radius, plant by plant
    mapped = model.matrices.map(len(combinations))
    for speed in sorted(speeds):
        vector = gain_vector(model, interpolate(schedule, speed) if schedule else dict(gains))
        plants = np.tile(nominal[:, None], (1, len(combinations)))
        plants[3] = kmh_to_m_s(speed)
        for column, combination in enumerate(combinations):
            for name, value in zip(intervals, combination, strict=True):
                plants[_BOX[name], column] *= value
        size = model.state_size
        state = evaluated(mapped, vector, plants)[0].reshape(size, len(combinations), size).transpose(1, 0, 2)
        radii = np.max(np.abs(np.linalg.eigvals(state)), axis=1)
        for column, combination in enumerate(combinations):
            radius = float(radii[column])
            radius = radius if np.isfinite(radius) else np.inf
            count += 1
            if radius > worst_radius:
                worst_radius, worst_speed, worst_scales = radius, speed, dict(zip(intervals, combination, strict=True))
    return StabilityScreen(
        source,
        count,
        float(worst_radius),
        float(worst_speed),
        worst_scales,
        _missing(spec),
        spec.controller.sample_time_s,
        spec.specs.slowest_decay_s,
    )


def tune_verdict(
    met_by_solver: bool, schedule_passed: bool | None, screen: StabilityScreen, concerns: Sequence[str] = ()
) -> tuple[bool, list[str]]:
    """Whether ``tune`` may call a design met, and the reasons when it may not.

    Parameters
    ----------
    met_by_solver
        The solver's answer met every spec at the grid points (status optimal, finite objective).
    schedule_passed
        The schedule's dense verification passed (``None``: no schedule).
    screen
        The robust stability screen of the answer.
    concerns
        Why the answer is not to be trusted although its limits hold, or why no answer
        can meet them (:attr:`tuner.design.result.TuneResult.concerns`); each is a reason.
    """
    reasons = []
    if not met_by_solver:
        reasons.append("the specs are not met at every grid point")
    if schedule_passed is False:
        reasons.append("the schedule's verification between breakpoints failed")
    if not screen.stable:
        reasons.append(screen.describe())
    reasons += list(concerns)
    return not reasons, reasons

"""When a "met" can be trusted: the rules the tune and the check both apply.

Every limit holding is not enough for a design to be called ``met``. Three signs say
the answer is the search's artefact rather than a controller:

- **a gain on a bound of the search box** (within :data:`AT_BOUND_FACTOR`): the
  optimum is the box's edge, not the loop's, unless ``specs.allow_gains_on_bounds``
  names the gain (a bound the spec's author means as a design limit);
- **an infinite bandwidth**: ``|T|`` never falls 3 dB below its low-frequency value
  up to the Nyquist frequency, a loop with no roll-off that no sampled controller
  should have;
- **a margin thinner than** ``specs.min_margin_pct``: a limit held by 0.001% is a
  limit the optimiser stopped on, not one the design holds; any difference between
  the model and the tram (t2000's actuator tau is fitted, to +-30%) crosses it.

Pure Python, like :mod:`tuner.spec.verdicts`: the design (:mod:`tuner.design.pipeline`)
applies these rules to its verified figures and the independent check
(:mod:`tuner.gate.findings`) to its own, neither importing the other. The design
meets the margin by tuning against :func:`backed_off` limits.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

from tuner.spec.schema import Spec
from tuner.spec.verdicts import PointFigures, spec_limit, spec_margins

__all__ = [
    "AT_BOUND_FACTOR",
    "GainAtBound",
    "gains_at_bounds",
    "disallowed_at_bounds",
    "required_margin",
    "backed_off",
    "ThinnestMargin",
    "thinnest_margin",
    "infinite_bandwidths",
    "trust_reasons",
]

AT_BOUND_FACTOR = 1.05
"""A gain within this factor of a bound (5% in log) sits at it: the optimum is likely
the box's edge, not the loop's (a ki1 at 1.04 times its lower bound leaves a mode of
thousands of seconds)."""


@dataclass(frozen=True)
class GainAtBound:
    """A breakpoint gain at a bound of the search box: the breakpoint's speed (km/h;
    None for a single gain set), the gain, which bound, its value and the bound's."""

    speed_kmh: float | None
    gain: str
    bound: str  # "lower" or "upper"
    value: float
    limit: float

    def as_dict(self) -> dict[str, object]:
        return {
            "speed_kmh": self.speed_kmh,
            "gain": self.gain,
            "bound": self.bound,
            "value": float(f"{self.value:.10g}"),
            "limit": self.limit,
        }

    def describe(self) -> str:
        """``ki1 = 0.00104 at its lower bound 0.001 (8 km/h)``."""
        where = "" if self.speed_kmh is None else f" ({self.speed_kmh:g} km/h)"
        return f"{self.gain} = {self.value:.6g} at its {self.bound} bound {self.limit:g}{where}"


def gains_at_bounds(
    bounds: Mapping[str, tuple[float, float]],
    rows: Sequence[Mapping[str, float]],
    factor: float = AT_BOUND_FACTOR,
) -> list[GainAtBound]:
    """Every gain of ``rows`` within ``factor`` of a bound of ``bounds``, in log: ``|ln(value
    / bound)| <= ln(factor)``, in the rows' order. A row is a breakpoint ``{speed_kmh,
    <gain keys>}`` or a single gain set without ``speed_kmh``."""
    reach = math.log(factor)
    found = []
    for row in rows:
        speed = row.get("speed_kmh")
        for key, (low, high) in bounds.items():
            value = float(row[key])
            for name, limit in (("lower", low), ("upper", high)):
                if abs(math.log(value / limit)) <= reach:
                    found.append(GainAtBound(None if speed is None else float(speed), key, name, value, limit))
    return found


def disallowed_at_bounds(spec: Spec, rows: Sequence[Mapping[str, float]]) -> list[GainAtBound]:
    """The gains of ``rows`` at a bound of the spec's search box that
    ``specs.allow_gains_on_bounds`` does not allow there."""
    allowed = spec.specs.allow_gains_on_bounds
    if allowed is True:
        return []
    names = () if allowed is False else tuple(allowed)
    return [found for found in gains_at_bounds(spec.gain_bounds(), rows) if found.gain not in names]


def required_margin(spec: Spec) -> float:
    """``specs.min_margin_pct`` as a fraction (0.005 for 0.5%)."""
    return spec.specs.min_margin_pct / 100


def backed_off(spec: Spec) -> Spec:
    """The spec with every non-zero limit moved in by :func:`required_margin`: what the
    tune designs against, so that a design meeting it holds every limit of ``spec`` with
    that margin. An upper limit ``x`` becomes ``x (1 - m)``, a lower one (the delay
    margin's) ``x (1 + m)``, the ratio window ``[a, b]``
    ``[a (1 + m), b (1 - m)]``, which is exactly :func:`tuner.spec.verdicts.spec_margins`
    ``>= m``. A zero limit (``overshoot_pct: 0``) has no relative margin and stays."""
    fraction = required_margin(spec)
    if fraction == 0:
        return spec
    limits = spec.specs
    inward = 1 - fraction

    def moved(value: float | None) -> float | None:
        return None if value is None else value * inward

    specs = limits.model_copy(
        update={
            "lateral_peak_mm": limits.lateral_peak_mm * inward,
            "lateral_target_mm": limits.lateral_target_mm,  # a target, not a limit: kept
            "overshoot_pct": moved(limits.overshoot_pct),
            "max_sensitivity": moved(limits.max_sensitivity),
            "max_noise_gain": moved(limits.max_noise_gain),
            "max_complementary_sensitivity": moved(limits.max_complementary_sensitivity),
            "max_outer_sensitivity": moved(limits.max_outer_sensitivity),
            "max_inner_sensitivity": moved(limits.max_inner_sensitivity),
            "min_delay_margin_s": None
            if limits.min_delay_margin_s is None
            else limits.min_delay_margin_s * (1 + fraction),
            "slowest_decay_s": limits.slowest_decay_s * inward,
            "bandwidth_ratio": None
            if limits.bandwidth_ratio is None
            else (limits.bandwidth_ratio[0] * (1 + fraction), limits.bandwidth_ratio[1] * inward),
        }
    )
    if specs.lateral_target_mm is not None and specs.lateral_target_mm > specs.lateral_peak_mm:
        specs = specs.model_copy(update={"lateral_target_mm": specs.lateral_peak_mm})
    actuator = spec.actuator.model_copy(
        update={
            "stroke_limit_mm": moved(spec.actuator.stroke_limit_mm),
            "stroke_rate_limit_mm_s": moved(spec.actuator.stroke_rate_limit_mm_s),
        }
    )
    return spec.model_copy(update={"specs": specs, "actuator": actuator})


@dataclass(frozen=True)
class ThinnestMargin:
    """The smallest relative margin over a design's figures: its value, the spec, and
    where (a free-text label: speed, curve, plant)."""

    margin: float
    spec: str
    where: str

    def describe(self) -> str:
        return f"{100 * self.margin:+.3g}% ({self.spec} at {self.where})"


def thinnest_margin(
    spec: Spec,
    labelled: Iterable[tuple[str, PointFigures, Iterable[str] | None]],
    slack: Callable[[str], float] = lambda name: 0.0,
) -> ThinnestMargin | None:
    """The smallest margin of ``spec_margins`` over ``(where, figures, gated)`` triples,
    counting only the specs ``gated`` names (None: every spec) whose limit is not zero
    (a zero limit has no relative margin: :func:`backed_off`). ``slack(name)``: added to
    spec ``name``'s margins before they are compared (the check's measured agreement)."""
    thinnest, least = None, math.inf
    for where, figures, gated in labelled:
        names = None if gated is None else set(gated)
        for name, margin in spec_margins(spec, figures).items():
            if names is not None and name not in names:
                continue
            if _zero_limit(spec, name):
                continue
            if thinnest is None or margin + slack(name) < least:
                thinnest, least = ThinnestMargin(margin, name, where), margin + slack(name)
    return thinnest


def _zero_limit(spec: Spec, name: str) -> bool:
    limit = spec_limit(spec, name)
    return limit is not None and not isinstance(limit, tuple) and limit == 0


def infinite_bandwidths(labelled: Iterable[tuple[str, PointFigures]]) -> list[str]:
    """``inner bandwidth at 12 km/h``: each stable point whose inner or outer bandwidth
    (the one ``specs.bandwidth_definition`` names) is infinite, once per speed label."""
    found: list[str] = []
    for where, figures in labelled:
        if figures.spectral_radius >= 1:
            continue  # unstable: reported as such, its bandwidths mean nothing
        for name, value in (("inner", figures.inner_bandwidth_rad_s), ("outer", figures.outer_bandwidth_rad_s)):
            text = f"{name} bandwidth at {where}"
            if value is not None and math.isinf(value) and text not in found:
                found.append(text)
    return found


def trust_reasons(
    spec: Spec,
    rows: Sequence[Mapping[str, float]],
    thinnest: ThinnestMargin | None,
    infinite: Sequence[str],
    tolerance: float = 0.0,
) -> list[str]:
    """One line per reason a design whose limits all hold is still not ``met``: gains on
    a bound the spec does not allow, infinite bandwidths, a margin below
    ``specs.min_margin_pct``; empty when it is met. ``rows``: the schedule's breakpoint
    rows, or the one gain set. ``tolerance`` (relative): how far below the required
    margin ``thinnest`` may fall, the independent check's measured agreement with the
    design's figures on that spec (0 in the design itself)."""
    reasons = []
    at_bounds = disallowed_at_bounds(spec, rows)
    if at_bounds:
        reasons.append(
            "gains on a bound of the search box (the optimum is the box's, not the loop's; widen `bounds` or "
            "allow them with specs.allow_gains_on_bounds): " + "; ".join(found.describe() for found in at_bounds)
        )
    if infinite:
        reasons.append(
            "infinite bandwidth (|T| never falls 3 dB up to the Nyquist frequency, a degenerate loop): "
            + "; ".join(infinite)
        )
    required = required_margin(spec)
    if thinnest is not None and math.isfinite(thinnest.margin) and 0 <= thinnest.margin < required - tolerance:
        tolerated = f", {100 * tolerance:.2g}% of measured agreement tolerated" if tolerance > 0 else ""
        reasons.append(
            f"smallest margin {thinnest.describe()} is below specs.min_margin_pct ({spec.specs.min_margin_pct:g}%"
            f"{tolerated}): the limit is touched, not held"
        )
    return reasons

"""The limits a run applies, each marked as the spec's own or a default.

Printed by ``analyze``, ``tune`` and ``check`` so that a spec which leaves a limit
out says so: ``specs.max_sensitivity`` defaults to Ms <= 2.0 (gain margin >= 2,
phase margin >= 29 deg), actuator limits are not assumed when absent, and ``tune``
screens robust stability over the ``robustness`` box or, without one, tau x0.7..1.3.
Plain Python on the spec: importing it loads no numerics.
"""

from __future__ import annotations

import math

from tuner.spec.schema import Spec

__all__ = ["margins_of", "applied_limits"]


def margins_of(max_sensitivity: float) -> tuple[float, float]:
    """The gain margin and phase margin (deg) an Ms bound guarantees.

    ``GM >= Ms / (Ms - 1)`` and ``PM >= 2 asin(1 / (2 Ms))``: the Nyquist curve keeps
    ``1 / Ms`` away from -1 (Ms = 2 gives 2 and 28.96 deg).
    """
    return max_sensitivity / (max_sensitivity - 1), math.degrees(2 * math.asin(1 / (2 * max_sensitivity)))


def _given(section, key: str) -> bool:
    return key in section.model_fields_set


def _commissioning_limits(spec: Spec) -> str:
    """The limits on the margins a commissioning engineer checks, in one line: those set,
    then those not set (the inner loop's only where there is one)."""
    limits = spec.specs
    margins = [
        ("outer-loop Ms", "<=", limits.max_outer_sensitivity, "", "specs.max_outer_sensitivity"),
        ("inner-loop Ms", "<=", limits.max_inner_sensitivity, "", "specs.max_inner_sensitivity"),
        ("delay margin", ">=", limits.min_delay_margin_s, " s", "specs.min_delay_margin_s"),
    ]
    if not spec.controller.has_inner_loop:
        margins.pop(1)
    applied = [f"{name} {relation} {value:g}{unit}" for name, relation, value, unit, _ in margins if value is not None]
    unset = [(name, key) for name, _, value, _, key in margins if value is None]
    if unset:
        names, keys = ", ".join(name for name, _ in unset), ", ".join(key for _, key in unset)
        applied.append(f"{names}: none ({keys} not set; none assumed)")
    return "; ".join(applied)


def applied_limits(spec: Spec) -> list[str]:
    """One line per limit the run applies or does not, ``[default]`` where the spec is silent."""
    limits = spec.specs
    lines = [f"lateral peak <= {limits.lateral_peak_mm:g} mm"]
    ms = limits.max_sensitivity
    if ms is None:
        lines.append("Ms: no limit (specs.max_sensitivity: null in the spec)")
    else:
        gain_margin, phase_margin = margins_of(ms)
        mark = "" if _given(limits, "max_sensitivity") else " [default: the spec sets no specs.max_sensitivity]"
        lines.append(f"Ms <= {ms:g} (gain margin >= {gain_margin:.3g}, phase margin >= {phase_margin:.3g} deg){mark}")
    optional = (
        ("overshoot", limits.overshoot_pct, "%", "specs.overshoot_pct"),
        ("noise gain", limits.max_noise_gain, "", "specs.max_noise_gain"),
        ("peak |T_outer|", limits.max_complementary_sensitivity, "", "specs.max_complementary_sensitivity"),
        ("stroke", spec.actuator.stroke_limit_mm, " mm", "actuator.stroke_limit_mm"),
        ("stroke rate", spec.actuator.stroke_rate_limit_mm_s, " mm/s", "actuator.stroke_rate_limit_mm_s"),
    )
    for name, value, unit, key in optional:
        lines.append(f"{name}: none ({key} not set; none assumed)" if value is None else f"{name} <= {value:g}{unit}")
    lines.append(_commissioning_limits(spec))
    if limits.bandwidth_ratio is not None:
        definition = f"outer bandwidth by {limits.bandwidth_definition.value}"
        definition += "" if _given(limits, "bandwidth_definition") else " [default]"
        low, high = limits.bandwidth_ratio
        if _given(limits, "bandwidth_ratio"):
            lines.append(f"bandwidth ratio in [{low:g}, {high:g}], {definition}")
        else:
            lines.append(
                f"bandwidth ratio >= {low:g} [default: the spec of a cascade sets no specs.bandwidth_ratio; "
                f"bandwidth_ratio: off turns it off], {definition}"
            )
    elif spec.controller.topology.value == "cascade":
        lines.append("bandwidth ratio: none (specs.bandwidth_ratio: off in the spec)")
    mark = "" if _given(limits, "slowest_decay_s") else " [default: the spec sets no specs.slowest_decay_s]"
    lines.append(f"slowest closed-loop decay <= {limits.slowest_decay_s:g} s{mark}")
    robustness = spec.robustness
    if robustness is None:
        lines.append("robust stability: tau x0.7..1.3 [default: the spec has no robustness section]")
    else:
        scales = ", ".join(
            f"{name.removesuffix('_scale')} x{min(values):g}..{max(values):g}"
            for name in ("tau_scale", "speed_scale", "lever_scale", "sensor_offset_scale", "beta_scale")
            if (values := getattr(robustness, name, None))
        )
        if max(robustness.beta_delay_s) > 0:
            low, high = robustness.beta_delay_s
            scales += f", beta delay {1e3 * low:g}..{1e3 * high:g} ms"
        lines.append(f"robust stability: {scales} (robustness)")
    return lines

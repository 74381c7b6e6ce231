"""The worst speed change through a curve: the lateral reading y and the speed over time."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from tuner.report.plots import LIMIT, PAPER, TARGET, TUNED, VIOLATED, new_figure
from tuner.report.speed_changes import SpeedChangeHistory
from tuner.spec.schema import Spec

__all__ = ["speed_change_figure"]


def speed_change_figure(spec: Spec, history: SpeedChangeHistory, gate_peak_mm: float | None) -> Figure:
    """Two stacked axes sharing time (s): the design model's lateral reading y (mm),
    scaled to the run, with the target and the allowance as bands where they fall on
    the axis (the title gives the allowance), its peak marked, and the gate's peak
    (``gate_peak_mm``, from check.json; None: not drawn) as a dotted level at plus and
    minus its value; below, the speed (km/h) the controller measures and reads its
    gains at."""
    figure, (lateral, speed) = new_figure(8.0, 5.2, 2, 1, {"top": 0.88, "left": 0.11}, sharex=True)
    limits, figures = spec.specs, history.figures
    allowance = limits.lateral_peak_mm
    reach = float(np.nanmax(np.abs(history.lateral_mm))) if np.isfinite(history.lateral_mm).any() else allowance
    if gate_peak_mm is not None and math.isfinite(gate_peak_mm):
        reach = max(reach, gate_peak_mm)
    top = 1.3 * min(reach, 2 * allowance)  # the run fills the axis; the bands show where they reach it
    if allowance < top:
        lateral.axhspan(allowance, top, color=VIOLATED, alpha=0.35, lw=0)
        lateral.axhspan(-top, -allowance, color=VIOLATED, alpha=0.35, lw=0)
        for sign in (1, -1):
            lateral.axhline(sign * allowance, color=LIMIT, lw=1, ls="--")
    if limits.lateral_target_mm is not None and limits.lateral_target_mm < top:
        target = limits.lateral_target_mm
        lateral.axhspan(-target, target, color=TARGET, alpha=0.35, lw=0, label=f"target ±{target:g} mm")
    lateral.plot(history.time_s, history.lateral_mm, color=TUNED, lw=1.5, label="design model", gid="lateral")
    peak = figures.run.lateral_mm
    if math.isfinite(peak):
        index = int(np.nanargmax(np.abs(history.lateral_mm)))
        lateral.plot([history.time_s[index]], [history.lateral_mm[index]], "o", color=TUNED, ms=4, gid="peak")
    gate = ""
    if gate_peak_mm is not None and math.isfinite(gate_peak_mm):
        for sign, label in ((1, f"gate's peak {gate_peak_mm:.5g} mm (tuner check)"), (-1, None)):
            lateral.axhline(sign * gate_peak_mm, color=PAPER, lw=1.2, ls=":", label=label, gid=f"gate-peak{sign:+d}")
        gate = f", the gate's {gate_peak_mm:.5g} mm"
    lateral.set_ylim(-top, top)
    lateral.set_ylabel("y (mm)")
    lateral.grid(True, lw=0.3)
    lateral.legend(loc="best", fontsize=8)
    speed.plot(history.time_s, history.speed_kmh, color=TUNED, lw=1.5, gid="speed")
    speed.set_ylabel("speed (km/h)")
    speed.set_xlabel("time (s)")
    speed.grid(True, lw=0.3)
    low, high = float(np.min(history.speed_kmh)), float(np.max(history.speed_kmh))
    speed.set_ylim(low - 0.1 * max(high - low, 1.0), high + 0.1 * max(high - low, 1.0))
    figure.suptitle(
        f"speed change {figures.change.describe()} on R = {figures.radius_m:g} m\n"
        f"lateral peak {peak:.5g} mm (design model){gate}; allowance ±{allowance:g} mm",
        fontsize=10,
    )
    return figure

"""Bode plot of the loop broken at the plant input: magnitude and phase, one curve a speed."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from tuner.report.margins import LoopResponse
from tuner.report.plots import LIMIT, new_figure

__all__ = ["bode_figure"]

_COLOURS = ("#1f5fa8", "#d95f02", "#1b9e77", "#7570b3", "#e7298a", "#66a61e", "#a6761d")


def bode_figure(responses: list[LoopResponse]) -> Figure:
    """``|L|`` (dB) and the phase of ``L`` (deg) against frequency (rad/s) up to Nyquist,
    one curve per speed; each gain crossover marked with its phase margin, each phase
    crossover with its gain margin."""
    figure, (magnitude, phase) = new_figure(8.0, 6.4, 2, 1, {"top": 0.92, "left": 0.11, "hspace": 0.12}, sharex=True)
    magnitude.axhline(0, color=LIMIT, lw=1, ls="--")
    phase.axhline(-180, color=LIMIT, lw=1, ls="--")
    for response, colour in zip(responses, _COLOURS * (1 + len(responses) // len(_COLOURS)), strict=False):
        margins, name = response.margins, f"{response.speed_kmh:.3g} km/h"
        decibels = 20 * np.log10(response.magnitude)
        magnitude.semilogx(response.omega_rad_s, decibels, color=colour, lw=1.4, label=name, gid=f"magnitude:{name}")
        phase.semilogx(response.omega_rad_s, response.phase_deg, color=colour, lw=1.4, gid=f"phase:{name}")
        if math.isfinite(margins.gain_crossover_rad_s):
            at = margins.gain_crossover_rad_s
            magnitude.plot([at], [0], "o", color=colour, ms=4)
            phase.plot([at, at], [-180, margins.phase_margin_deg - 180], color=colour, lw=2, gid=f"phase-margin:{name}")
        if math.isfinite(margins.phase_crossover_rad_s):
            at = margins.phase_crossover_rad_s
            phase.plot([at], [-180], "o", color=colour, ms=4)
            magnitude.plot([at, at], [0, -margins.gain_margin_db], color=colour, lw=2, gid=f"gain-margin:{name}")
    magnitude.set_ylabel("|L| (dB)")
    magnitude.set_ylim(-60, 80)
    magnitude.legend(loc="upper right", fontsize=8)
    magnitude.set_title(
        "L = -(stroke back) / (stroke in); bars: gain margin at the phase crossover, phase margin at the gain one",
        fontsize=9,
        loc="left",
    )
    phase.set_ylabel("phase of L (deg)")
    phase.set_xlabel("frequency (rad/s), up to Nyquist")
    low = min(float(np.min(r.phase_deg)) for r in responses) if responses else -360
    phase.set_ylim(max(low, -450) - 10, 0)
    for axis in (magnitude, phase):
        axis.grid(True, which="both", lw=0.3)
        if responses:
            axis.set_xlim(responses[0].omega_rad_s[0], responses[0].omega_rad_s[-1])
    figure.suptitle("Bode plot of the loop at the plant input (design model)", fontsize=10)
    return figure

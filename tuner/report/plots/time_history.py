"""Time histories through a curve (Fig. 10/11 style): y(t), stroke and stroke rate."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from tuner.report.plotdata import TimeHistory
from tuner.report.plots import LIMIT, PAPER, TARGET, TUNED, VIOLATED, new_figure
from tuner.spec.schema import Spec

__all__ = ["time_history_figure"]


def _shade_beyond(axis, limit: float | None, top: float) -> None:
    """Shade ``|value| > limit`` as violated, up to ``top`` (same unit as the axis)."""
    if limit is None:
        return
    top = max(top, 1.15 * limit)
    axis.axhspan(limit, top, color=VIOLATED, alpha=0.35, lw=0)
    axis.axhspan(-top, -limit, color=VIOLATED, alpha=0.35, lw=0)
    for sign in (1, -1):
        axis.axhline(sign * limit, color=LIMIT, lw=1, ls="--")
    axis.set_ylim(-top, top)


def _top(tuned: np.ndarray, paper: np.ndarray | None, limit: float | None) -> float:
    """The axis' half height: every curve, but the comparison's clipped to twice the limit
    so that a badly missed allowance does not flatten the tuned curve."""
    values = [float(np.nanmax(np.abs(tuned)))] if np.isfinite(tuned).any() else []
    if paper is not None and np.isfinite(paper).any():
        reach = float(np.nanmax(np.abs(paper)))
        values.append(min(reach, 2 * limit) if limit is not None else reach)
    values += [limit] if limit is not None else []
    return 1.15 * max(values) if values else 1.0


def time_history_figure(
    spec: Spec, tuned: TimeHistory, paper: TimeHistory | None, title: str, reference_label: str = "spec's gains"
) -> Figure:
    """Three stacked axes sharing time (s): lateral reading y (mm) with the target and
    the allowance as bands, stroke (mm) and stroke rate (mm/s) against the actuator's
    limits; the tuned gains solid, the comparison (``paper``: the spec's own
    ``controller.gains``, named by ``reference_label``) dashed."""
    figure, (lateral, stroke, rate) = new_figure(8.0, 6.8, 3, 1, {"top": 0.9, "left": 0.11}, sharex=True)
    limits, actuator = spec.specs, spec.actuator
    rows = (
        (lateral, "lateral_mm", "y (mm)", limits.lateral_peak_mm),
        (stroke, "stroke_mm", "stroke (mm)", actuator.stroke_limit_mm),
        (rate, "stroke_rate_mm_s", "stroke rate (mm/s)", actuator.stroke_rate_limit_mm_s),
    )
    for axis, key, label, limit in rows:
        _shade_beyond(axis, limit, _top(getattr(tuned, key), getattr(paper, key) if paper else None, limit))
        if axis is lateral and limits.lateral_target_mm is not None:
            target = limits.lateral_target_mm
            axis.axhspan(-target, target, color=TARGET, alpha=0.35, lw=0, label=f"target ±{target:g} mm")
        if paper is not None:
            axis.plot(
                paper.time_s,
                getattr(paper, key),
                color=PAPER,
                lw=1.2,
                ls="--",
                label=reference_label,
                gid=f"paper:{key}",
            )
        axis.plot(tuned.time_s, getattr(tuned, key), color=TUNED, lw=1.5, label="tuned", gid=f"tuned:{key}")
        axis.set_ylabel(label)
        axis.grid(True, lw=0.3)
    peak = tuned.figures.lateral_peak_mm
    compared = ""
    if paper is not None:
        paper_peak = paper.figures.lateral_peak_mm
        off_scale = " (off scale)" if paper_peak > lateral.get_ylim()[1] else ""
        compared = f", spec's gains {paper_peak:.4g} mm{off_scale}"  # the legend gives their values
    figure.suptitle(
        f"{title}\nlateral peak: tuned {peak:.4g} mm{compared}; allowance ±{limits.lateral_peak_mm:g} mm",
        fontsize=10,
    )
    if math.isfinite(peak):
        index = int(np.nanargmax(np.abs(tuned.lateral_mm)))
        lateral.plot([tuned.time_s[index]], [tuned.lateral_mm[index]], "o", color=TUNED, ms=4, gid="tuned-peak")
    lateral.legend(loc="upper right", fontsize=8)
    rate.set_xlabel("time (s)")
    return figure

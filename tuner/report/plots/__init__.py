"""The report's figures: one writer per figure, matplotlib on the Agg canvas.

Only the modules of this package import matplotlib; each takes the series of
:mod:`tuner.report.plotdata` and returns a :class:`matplotlib.figure.Figure`, which
:func:`png_bytes` renders. No pyplot: no global figure state, no GUI backend.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np
from matplotlib import rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import Locator

__all__ = ["new_figure", "png_bytes", "TUNED", "PAPER", "LIMIT", "VIOLATED", "TARGET", "DPI"]

DPI = 100
TUNED = "#1f5fa8"  # the tuned gains
PAPER = "#8c8c8c"  # the comparison: the spec's own controller.gains
LIMIT = "#b2182b"  # a spec's limit
VIOLATED = "#f4a582"  # shading of a region where a spec is violated
TARGET = "#a6dba0"  # shading of the lateral design target


def new_figure(
    width_in: float, height_in: float, rows: int = 1, columns: int = 1, margins: dict | None = None, **options
) -> tuple[Figure, list]:
    """A figure (inches) on an Agg canvas and its axes, flattened to a list.

    Fixed margins (``margins``: ``subplots_adjust`` arguments) instead of a layout
    engine: constrained layout draws every figure twice, which doubles the report's time.
    For the same reason the axes' titles sit at their top edge (``axes.titley`` 1, where
    matplotlib's automatic placement puts them too): the automatic placement lays out
    every tick of the axes once more at each draw, ~40% of a figure's time, only to move
    a title above tick labels or an offset text drawn on top, which no figure here has.
    """
    figure = Figure(figsize=(width_in, height_in), dpi=DPI)
    FigureCanvasAgg(figure)
    layout = {"left": 0.1, "right": 0.97, "bottom": 0.08, "top": 0.93, "hspace": 0.3, "wspace": 0.35}
    figure.subplots_adjust(**{**layout, **(margins or {})})
    with rc_context({"axes.titley": 1.0}):  # read when an axes is made
        axes = figure.subplots(rows, columns, squeeze=False, **options)
    return figure, [axis for row in axes for axis in row]


class _InView(Locator):
    """Another locator's ticks, only those matplotlib draws: within the view interval.

    Matplotlib makes a tick (two lines, a grid line, two labels: ~1 ms) for every
    location its locator gives and then draws only those in view; a log axis's minor
    locator gives the subs of a decade or more beyond each end (a loop-shapes figure:
    294 ticks made for 199 drawn, 211 with this). The test is matplotlib's own
    (``Axis._update_ticks``: on the axis's scale, within 1e-10 of the interval's
    length), so the same ticks are drawn; a log axis's formatter ignores the locations
    it is given, so they are labelled the same.
    """

    def __init__(self, locator: Locator):
        self._locator = locator

    def __call__(self):
        locations = np.asarray(self._locator(), float)
        axis: Any = self.axis  # the Axis this locator sits on (matplotlib's stubs allow None and dummies)
        transform = axis.get_transform()
        low, high = sorted(transform.transform(np.asarray(axis.get_view_interval(), float)))
        on_scale = transform.transform(locations)
        slack = (high - low) * 1e-10
        return locations[(on_scale >= low - slack) & (on_scale <= high + slack)]

    def tick_values(self, vmin, vmax):
        return self._locator.tick_values(vmin, vmax)


def png_bytes(figure: Figure) -> bytes:
    """The figure as PNG bytes (metadata without a timestamp, so builds compare equal),
    a log axis's minor ticks made only in view (:class:`_InView`)."""
    for axes in figure.axes:
        for axis in (axes.xaxis, axes.yaxis):
            if axis.get_scale() == "log" and not isinstance(axis.get_minor_locator(), _InView):
                axis.set_minor_locator(_InView(axis.get_minor_locator()))
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
    return buffer.getvalue()

"""The report's figures: one writer per figure, matplotlib on the Agg canvas.

Only the modules of this package import matplotlib; each takes the series of
:mod:`tuner.report.plotdata` and returns a :class:`matplotlib.figure.Figure`, which
:func:`png_bytes` renders. No pyplot: no global figure state, no GUI backend.
"""

from __future__ import annotations

import io

from matplotlib import rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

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


def png_bytes(figure: Figure) -> bytes:
    """The figure as PNG bytes (metadata without a timestamp, so builds compare equal)."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
    return buffer.getvalue()

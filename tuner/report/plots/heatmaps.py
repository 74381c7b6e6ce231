"""Heat maps over speed x radius: lateral peak, and the smallest margin with its spec; the worst cell of each framed."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from tuner.report.plotdata import GridCell, HeatGrid, cell_peak_mm, heat_grid
from tuner.report.plots import new_figure
from tuner.spec.figures import SHORT_NAMES
from tuner.spec.schema import Spec

__all__ = ["heatmap_figure"]

_MARGIN_SPAN = 0.2  # colour scale of the margin: -20% (red) to +20% (green)


def _axes(axis, grid: HeatGrid) -> None:
    axis.set_xticks(range(len(grid.radii_m)), [f"{r:g}" for r in grid.radii_m])
    axis.set_yticks(range(len(grid.rows)), [row.label for row in grid.rows], fontsize=8)
    axis.set_xlabel("curve radius (m)")
    axis.set_ylabel("speed (km/h)")


def _mark(axis, grid: HeatGrid, cell: GridCell, gid: str) -> None:
    """A thick frame around the row and column that hold ``cell``."""
    row = next(i for i, r in enumerate(grid.rows) if cell.figures.speed_kmh in r.speeds_kmh)
    column = grid.radii_m.index(cell.figures.radius_m)
    frame = Rectangle((column - 0.5, row - 0.5), 1, 1, fill=False, lw=2.5, ec="black", gid=gid)
    axis.add_patch(frame)


def heatmap_figure(spec: Spec, cells: list[GridCell]) -> Figure:
    """Two maps, speed (km/h) down and radius (m) across: the lateral peak (mm) against
    the allowance, and the smallest relative margin (%) labelled with the spec that sets
    it. Past :data:`~tuner.report.plotdata.HEAT_ROWS` speeds consecutive speeds share a
    row (the worst of them); the worst cell of each map is framed."""
    grid = heat_grid(cells)
    peaks = np.array([[cell_peak_mm(cell) for cell in row.highest_peak] for row in grid.rows])
    margins = np.array([[cell.margin for cell in row.lowest_margin] for row in grid.rows])
    height = max(4.0, 0.3 * len(grid.rows) + 1.6)
    figure, (left, right) = new_figure(
        10.0,
        height,
        1,
        2,
        {"left": 0.1, "right": 0.94, "bottom": 1.0 / height, "top": 1 - 0.45 / height, "wspace": 0.5},
    )
    allowance = spec.specs.lateral_peak_mm
    shown = np.where(np.isfinite(peaks), peaks, allowance * 2)
    top = max(allowance, float(np.nanmax(shown)))
    image = left.imshow(shown, cmap="viridis_r", aspect="auto", vmin=0, vmax=top)
    image.set_gid("lateral-peak")
    figure.colorbar(image, ax=left, label=f"lateral peak (mm), allowance {allowance:g}")
    clipped = np.clip(np.where(np.isfinite(margins), margins, -_MARGIN_SPAN), -_MARGIN_SPAN, _MARGIN_SPAN)
    norm = TwoSlopeNorm(vcenter=0.0, vmin=-_MARGIN_SPAN, vmax=_MARGIN_SPAN)
    tiles = right.imshow(clipped, cmap="RdYlGn", norm=norm, aspect="auto")
    tiles.set_gid("smallest-margin")
    figure.colorbar(tiles, ax=right, label="smallest margin (%, clipped at ±20)", format=lambda v, _: f"{100 * v:.0f}")
    for row_index, row in enumerate(grid.rows):
        for column, (lowest, highest) in enumerate(zip(row.lowest_margin, row.highest_peak, strict=True)):
            peak = cell_peak_mm(highest)
            left.text(
                column,
                row_index,
                f"{peak:.3g}" if math.isfinite(peak) else "inf",
                ha="center",
                va="center",
                fontsize=8,
                color="white" if not math.isfinite(peak) or peak > 0.5 * top else "black",
            )
            margin = f"{100 * lowest.margin:+.2g}%" if math.isfinite(lowest.margin) else "-inf"
            right.text(
                column,
                row_index,
                f"{margin} {SHORT_NAMES.get(lowest.margin_spec, lowest.margin_spec)}",
                ha="center",
                va="center",
                fontsize=8,
            )
    _mark(left, grid, grid.highest_peak, "highest-peak")
    _mark(right, grid, grid.worst_margin, "worst-margin")
    for axis in (left, right):
        _axes(axis, grid)
    binned = " (ranges: their worst)" if grid.binned else ""
    left.set_title(f"lateral peak (mm){binned}", fontsize=9, loc="left")
    right.set_title(f"smallest margin, the spec setting it{binned}", fontsize=9, loc="left")
    return figure

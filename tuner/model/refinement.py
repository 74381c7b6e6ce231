"""The peaks and crossings of the loop's frequency responses, refined from a grid.

The figures read ``|S|``, ``|C S|`` and the two ``|T|`` on a logarithmic grid of
frequencies (:mod:`tuner.model.evaluate`); each peak and each -3 dB crossing is then
refined between its grid neighbours by Newton's method on the exact responses of
:attr:`tuner.model.loop.LoopModel.frequency_slopes`, every search of every speed at
once, with scipy's bounded Brent search and brentq for the few Newton's method does
not settle.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np
from scipy.optimize import brentq, minimize_scalar

from tuner.model.buffers import evaluated
from tuner.model.loop import FREQUENCY_ROWS, LoopModel

__all__ = ["Search", "peak_search", "first_crossing", "last_crossing", "settle"]

LEVEL = 0.5
"""``|T|^2`` at -3 dB: the refined crossings are where a squared response meets it."""
NEWTON_STEPS = 12
"""Newton steps a refinement may take before scipy takes over; from the grid 3 or 4 do."""
SETTLED = 1e-10
"""A refinement's last Newton step, relative to its frequency: the next would be ~1e-20."""


@dataclass(frozen=True)
class Search:
    """A frequency (rad/s) to refine in ``[low, high]`` from ``start``: where row ``row``
    of :attr:`LoopModel.frequency` peaks (``peak``), or where it crosses :data:`LEVEL`.
    ``start_value`` is a peak's value on the grid, kept when the refinement finds less.
    With ``low == high`` the grid has decided alone: the frequency is ``start``."""

    row: int
    peak: bool
    low: float
    high: float
    start: float
    start_value: float = math.nan


def peak_search(omegas: np.ndarray, values: np.ndarray, row: int) -> Search:
    """The largest of ``values``, to refine between its grid neighbours."""
    index = int(np.argmax(values))
    low = omegas[max(index - 1, 0)]
    high = omegas[min(index + 1, omegas.size - 1)]
    return Search(row, True, float(low), float(high), float(omegas[index]), float(values[index]))


def _crossing_search(omegas: np.ndarray, values: np.ndarray, row: int, index: int) -> Search:
    """The crossing of :data:`LEVEL` from above between grid points ``index`` and
    ``index + 1``, started where the chord between them crosses it."""
    low, high = float(omegas[index]), float(omegas[index + 1])
    above, below = values[index] - LEVEL, values[index + 1] - LEVEL
    return Search(row, False, low, high, low + (high - low) * float(above / (above - below)))


def _decided(row: int, omega: float) -> Search:
    return Search(row, False, omega, omega, omega)


def first_crossing(omegas: np.ndarray, values: np.ndarray, row: int) -> Search:
    """The first crossing of :data:`LEVEL` from above (the -3 dB bandwidth of ``|T|``): inf
    when ``values`` never fall below it, the grid's first frequency when they start below."""
    below = np.nonzero(values < LEVEL)[0]
    if below.size == 0:
        return _decided(row, math.inf)
    index = int(below[0])
    if index == 0:
        return _decided(row, float(omegas[0]))
    return _crossing_search(omegas, values, row, index - 1)


def last_crossing(omegas: np.ndarray, values: np.ndarray, row: int) -> Search:
    """The last crossing of :data:`LEVEL` from above, found on the grid from the top down:
    inf when ``values`` end at or above it, the grid's first frequency when never above."""
    above = np.nonzero(values >= LEVEL)[0]
    if above.size == 0:
        return _decided(row, float(omegas[0]))
    index = int(above[-1])
    if index == omegas.size - 1:
        return _decided(row, math.inf)
    return _crossing_search(omegas, values, row, index)


def settle(
    model: LoopModel, searches: Sequence[Search], gains: np.ndarray, plant: np.ndarray
) -> list[tuple[float, float]]:
    """``(omega, value)`` of every search: its frequency (rad/s) and its row's value there.

    Every search steps at once, one call of :attr:`LoopModel.frequency_slopes` a step:
    Newton's method on the slope (a peak) or on the excess over :data:`LEVEL` (a
    crossing), kept inside ``[low, high]``; a peak whose slope points out of a bound it
    has reached is settled on that bound. A search is settled once its step is below
    :data:`SETTLED` of its frequency: where scipy's bounded Brent search finds a peak
    (its frequency within Brent's ``sqrt(eps)`` tolerance, its value to rounding) and
    brentq a crossing (to ``1e-12``). The few that do not settle within
    :data:`NEWTON_STEPS` steps, or meet a curvature Newton's method cannot use, are
    handed to those two instead. ``gains`` and ``plant`` are either one vector for every
    search or a matrix of one column a search.
    """
    rows = np.array([search.row for search in searches])
    peak = np.array([search.peak for search in searches])
    low = np.array([search.low for search in searches])
    high = np.array([search.high for search in searches])
    omega = np.array([search.start for search in searches])
    value = np.array([search.start_value for search in searches])
    offset = np.where(peak, FREQUENCY_ROWS, 0)  # the row block whose zero is sought: the values or their slopes
    target = np.where(peak, 0.0, LEVEL)
    gains, plant = (np.broadcast_to(np.reshape(m, (len(m), -1)), (len(m), len(searches))) for m in (gains, plant))
    going = low < high
    failed = np.zeros(len(searches), dtype=bool)
    for _ in range(NEWTON_STEPS):
        active = np.nonzero(going)[0]
        if active.size == 0:
            break
        at, here = rows[active], omega[active]
        responses = evaluated(_slopes_map(model, active.size), gains[:, active], plant[:, active], here)[0]
        columns = np.arange(active.size)
        residual = responses[offset[active] + at, columns] - target[active]
        derivative = responses[offset[active] + FREQUENCY_ROWS + at, columns]
        value[active] = responses[at, columns]
        with np.errstate(divide="ignore", invalid="ignore"):
            step = -residual / derivative
        is_peak = peak[active]
        on_bound = is_peak & (((here <= low[active]) & (residual < 0)) | ((here >= high[active]) & (residual > 0)))
        usable = np.isfinite(step) & (~is_peak | (derivative < 0))
        settled = on_bound | (usable & (np.abs(step) <= SETTLED * here))
        omega[active] = np.where(on_bound, here, np.clip(here + np.where(usable, step, 0.0), low[active], high[active]))
        going[active] = ~settled & usable
        failed[active] = ~settled & ~usable
    for index in np.nonzero(going | failed)[0].tolist():
        omega[index], value[index] = _bracketed(model, searches[index], gains[:, index], plant[:, index])
    found = []
    for search, settled_at, height in zip(searches, omega.tolist(), value.tolist(), strict=True):
        if search.peak and not height >= search.start_value:
            settled_at, height = search.start, search.start_value
        found.append((settled_at, height))
    return found


@lru_cache(maxsize=64)
def _slopes_map(model: LoopModel, columns: int) -> ca.Function:
    """:attr:`LoopModel.frequency_slopes` mapped over ``columns`` (gains, plant, omega)."""
    return model.frequency_slopes.map(columns)


def _bracketed(model: LoopModel, search: Search, gains: np.ndarray, plant: np.ndarray) -> tuple[float, float]:
    """``search`` by scipy: bounded Brent (``xatol`` 1e-10 rad/s) on a peak, brentq on a crossing."""

    def response(omega: float) -> float:
        return float(model.frequency(gains, plant, omega)[search.row])

    if search.peak:
        found = minimize_scalar(
            lambda omega: -response(omega), bounds=(search.low, search.high), method="bounded", options={"xatol": 1e-10}
        )
        return float(found.x), -float(found.fun)
    omega = brentq(lambda omega: response(omega) - LEVEL, search.low, search.high, xtol=1e-12, rtol=1e-12)
    return float(omega), response(omega)

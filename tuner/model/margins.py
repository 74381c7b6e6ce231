"""The delay margin at the plant input, and whether the cascade's inner loop is stable alone.

Two of the margins a commissioning engineer checks beside Ms (docs/figures.md, the
margins); the third, the outer loop's own Ms, is a peak of
:attr:`tuner.model.loop.LoopModel.frequency` like Ms itself.

**The delay margin** is the smallest extra dead time before the plant that the loop
stands. With ``L`` the return ratio at the plant input
(:attr:`~tuner.model.loop.LoopModel.return_ratio`, on the unit circle up to Nyquist), a
dead time ``theta`` turns ``L`` into ``L exp(-j omega theta)``: the loop reaches -1 first
at a gain crossover ``omega_c`` (``|L| = 1``) once ``omega_c theta`` equals the phase that
separates ``L(omega_c)`` from -1 clockwise, ``phi_c = angle(-L(omega_c))`` taken in
``[0, 2 pi)`` (the phase margin at that crossover, wrapped). So the delay margin is
``min over the gain crossovers of phi_c / omega_c`` (s): with several crossovers the
smallest, none gives infinity. The crossovers are found on the figures' log grid
(a sign change of ``|L|^2 - 1``) and refined by brentq on the exact response.

**The inner loop alone** (the outer loop open) is stable when its state matrix
(:attr:`~tuner.model.loop.LoopModel.inner_loop_matrix`) has every eigenvalue inside the
unit circle; its Ms is reported only then (infinite otherwise).
"""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from tuner.model.buffers import evaluated
from tuner.model.loop import LoopModel

__all__ = ["delay_margin_s", "inner_loop_radius"]

_CROSSOVER_TOLERANCE = 1e-13  # brentq's tolerance on a crossover, relative to its frequency


_BLOCK = 25  # frequencies written into one function of the grid's map (3000 = 120 blocks)


@lru_cache(maxsize=16)
def _grid_function(model: LoopModel, points: int) -> ca.Function:
    """:attr:`LoopModel.return_ratio` mapped over ``points`` frequencies: :data:`_BLOCK`
    of them written into one SX function, mapped over the blocks, so that the map's cost
    per call of the function (more than the evaluation's own here) is paid once a block:
    the same operations on the same numbers (as ``tuner.model.evaluate``'s grid)."""
    if points % _BLOCK:
        return model.return_ratio.map(points)
    gains, plant, _ = model.return_ratio.sx_in()
    omegas = ca.SX.sym("omega", 1, _BLOCK)
    responses = [model.return_ratio(gains, plant, omegas[k]) for k in range(_BLOCK)]
    rows = [ca.densify(ca.horzcat(*[response[part] for response in responses])) for part in range(2)]
    return ca.Function("loop_return_ratio_block", [gains, plant, omegas], rows).map(points // _BLOCK)


def _crossover(model: LoopModel, gains: np.ndarray, plant: np.ndarray, low: float, high: float) -> float:
    """The gain crossover (rad/s) between ``low`` and ``high``, where ``|L|^2 - 1`` changes sign."""

    def excess(omega: float) -> float:
        real, imaginary = (float(part) for part in model.return_ratio(gains, plant, omega))
        return real**2 + imaginary**2 - 1

    return float(brentq(excess, low, high, xtol=_CROSSOVER_TOLERANCE * low, rtol=_CROSSOVER_TOLERANCE))


def delay_margin_s(model: LoopModel, gains: np.ndarray, plant: np.ndarray, omegas_rad_s: np.ndarray) -> float:
    """The delay margin (s) at the plant input of a stable loop: ``min phi_c / omega_c``
    over the gain crossovers found on the grid ``omegas_rad_s`` (rad/s, rising, up to
    Nyquist); infinite without one (the module's docstring)."""
    real, imaginary = evaluated(_grid_function(model, omegas_rad_s.size), gains, plant, omegas_rad_s[None, :])
    above = (real**2 + imaginary**2).ravel() >= 1
    margins = []
    for index in np.nonzero(above[:-1] != above[1:])[0]:
        omega = _crossover(model, gains, plant, float(omegas_rad_s[index]), float(omegas_rad_s[index + 1]))
        at_real, at_imaginary = (float(part) for part in model.return_ratio(gains, plant, omega))
        phase = math.atan2(-at_imaginary, -at_real) % (2 * math.pi)
        margins.append(phase / omega)
    return min(margins) if margins else math.inf


def inner_loop_radius(model: LoopModel, gains: np.ndarray, plant: np.ndarray) -> float | None:
    """The largest eigenvalue modulus of the inner loop alone (below 1: stable); None
    without an inner loop."""
    if model.inner_loop_matrix is None:
        return None
    matrix = evaluated(model.inner_loop_matrix, gains, plant)[0]
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))

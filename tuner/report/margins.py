"""Gain, phase and delay margins of the design model's loop broken at the plant input.

The loop is the one :mod:`tuner.model.loop` writes once: its closed-loop matrices
(:attr:`tuner.model.loop.LoopModel.matrices`) give ``x+ = A x`` with the applied stroke
``u = c x`` (the output row ``stroke_m``). Opening the loop at the plant input makes
``u`` an input ``v``: ``x+ = (A - b c) x + b v``, ``o = c x``, where ``b = dx+/du`` is
how the stroke enters the plant. With a computational delay (``d >= 1``) ``u`` is the
oldest entry of the delay line, a state, and ``b`` is that state's column of ``A``;
without one (``d = 0``) ``b`` is read from the same controller with one period of
delay, whose plant rows take the stroke the same way. The return ratio at the plant
input is ``L = -o / v`` (negative feedback: ``S = 1 / (1 + L)``, the ``|S|`` that
:attr:`~tuner.model.loop.LoopModel.frequency` gives and Ms is read from).

python-control's ``stability_margins`` judges ``L``'s frequency response on a dense
log grid up to Nyquist (an FRD of the discrete system of period ``Ts``; frequencies in
rad/s). On the state-space system itself its polynomial method
is unreliable for this loop (a pole at ``z = 1`` from each integrator): with two periods
of delay it finds no gain crossover, with three it finds one at 2 rad/s where ``|L|``
is far from 1; the response on a grid gives the same margins to seven digits from 500 to
8000 points (on t2000's 67 report speeds with its tuned schedule the 600 points used differ
from 8000 by 3e-8 relative at most, 500 by the same; 300 points by 3e-7).

``stability_margins`` evaluates its spline through the FRD point by point, three times
over the whole grid, and only searches between neighbouring points where ``angle(-L)``
or ``|L| - 1`` changes sign or ``|1 + L|`` has a local minimum. So it is handed the 600
points thinned (:func:`_judged_points`): all within 20 points of each such place, every
20th elsewhere. It finds the same places (a sign change or a minimum among the kept
points implies one among all of them, and every one is kept with its neighbours), and
its interpolating spline there moves by ~0.27**20 of what thinning changes 20 points
away: on t2000's 67 report speeds every margin and crossover equals the full grid's to
2e-15 relative, at 0.36 of the cost (to 6e-15 with t2000's and route_example's own
gains, and with t2000's scaled by 0.3 and 3 at 0 to 3 periods of delay).

The delay margin is the phase margin over the gain crossover, ``PM / w_gc`` (s), each
crossover's phase margin wrapped to [0, 360) deg, the smallest over every gain crossover
(0 for an unstable loop): the extra dead time before the plant that the loop stands, as
:func:`tuner.model.margins.delay_margin_s` defines it. Plain numpy and python-control: no
matplotlib here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from tuner.model.evaluate import design_plant, gain_vector, spectral_radius
from tuner.model.loop import loop_model
from tuner.spec.schema import Spec

__all__ = ["LoopMargins", "LoopResponse", "plant_input_loop", "loop_margins", "loop_response"]

_RESPONSE_POINTS = 600
_LOWEST_PLOTTED_RAD_S = 1e-2
_JUDGED_POINTS = 600
_LOWEST_JUDGED_RAD_S = 1e-3
_DENSE_POINTS = 20  # judged points kept on each side of a crossing or a nearest approach to -1
_SPARSE_STRIDE = 20  # and every twentieth elsewhere
_STROKE_OUTPUT = 1  # the row of the loop's outputs (y, stroke, stroke rate) that is the applied stroke


@dataclass(frozen=True)
class LoopMargins:
    """The margins of ``L`` at one speed (km/h), as python-control's ``stability_margins``
    gives them: the gain margin (absolute, not dB: the smallest factor above 1 that
    destabilises) at its phase crossover (rad/s), the phase margin (deg, the smallest
    over the gain crossovers) at its gain crossover (rad/s), the delay margin (s) and the
    stability margin ``min |1 + L|`` (its inverse is Ms). A margin without a crossover
    is ``inf`` and its frequency ``nan``."""

    speed_kmh: float
    stable: bool
    gain_margin: float
    phase_crossover_rad_s: float
    phase_margin_deg: float
    gain_crossover_rad_s: float
    delay_margin_s: float
    stability_margin: float
    sample_time_s: float

    @property
    def gain_margin_db(self) -> float:
        """The gain margin in dB."""
        return 20 * math.log10(self.gain_margin)

    @property
    def delay_margin_samples(self) -> float:
        """The delay margin in controller periods."""
        return self.delay_margin_s / self.sample_time_s

    @property
    def max_sensitivity(self) -> float:
        """Ms: the inverse of the stability margin."""
        return 1 / self.stability_margin if self.stability_margin > 0 else math.inf


@dataclass(frozen=True)
class LoopResponse:
    """``L`` on the unit circle at one speed: frequency (rad/s, up to Nyquist), magnitude
    (absolute) and phase (deg, unwrapped, the turn chosen so that the phase at the gain
    crossover is ``-180 + PM``), and the margins."""

    speed_kmh: float
    omega_rad_s: np.ndarray
    magnitude: np.ndarray
    phase_deg: np.ndarray
    margins: LoopMargins


def _stroke_column(spec: Spec, gains: np.ndarray, plant: np.ndarray) -> np.ndarray:
    """``b = dx+/du``: how the applied stroke enters the next state (the plant rows)."""
    controller = spec.controller
    delayed = controller if controller.delay_samples else controller.model_copy(update={"delay_samples": 1})
    model = loop_model(delayed)
    state_matrix = np.array(model.matrices(gains, plant)[0], float)
    column = state_matrix[:, model.delay_line_start]  # the delay line's oldest entry
    return column[: loop_model(controller).state_size]


def plant_input_loop(spec: Spec, gains: dict[str, float], speed_kmh: float) -> control.StateSpace:
    """The return ratio ``L`` at the plant input at one speed (km/h) with ``gains``: a
    discrete python-control system of period ``Ts`` from the stroke (m) to the stroke (m)."""
    model = loop_model(spec.controller)
    vector = gain_vector(model, gains)
    plant = design_plant(spec, speed_kmh)
    state_matrix, _, output_matrix, _ = (np.array(m, float) for m in model.matrices(vector, plant))
    stroke_row = output_matrix[_STROKE_OUTPUT]
    column = _stroke_column(spec, vector, plant)
    open_matrix = state_matrix - np.outer(column, stroke_row)
    return control.ss(open_matrix, column[:, None], -stroke_row[None, :], 0.0, model.sample_time_s)


def _on_circle(loop: control.StateSpace, omegas_rad_s: np.ndarray) -> np.ndarray:
    """``L(exp(j w Ts))`` at every frequency (rad/s): ``C (zI - A)^-1 B``, solved at all at once."""
    points = np.exp(1j * omegas_rad_s * loop.dt)
    shifted = points[:, None, None] * np.eye(loop.nstates) - loop.A[None, :, :]
    states = np.linalg.solve(shifted, np.broadcast_to(loop.B, (points.size, *loop.B.shape)))
    return (loop.C @ states)[:, 0, 0] + loop.D[0, 0]


def _frequency_grid(sample_time_s: float) -> np.ndarray:
    """The log grid (rad/s) ``L`` is judged on, up to just below Nyquist."""
    nyquist = math.pi / sample_time_s
    return np.logspace(math.log10(_LOWEST_JUDGED_RAD_S), math.log10(nyquist * (1 - 1e-9)), _JUDGED_POINTS)


def _judged_points(values: np.ndarray) -> np.ndarray:
    """The indices of the judged grid handed to ``stability_margins``: every
    :data:`_SPARSE_STRIDE`-th point, and all within :data:`_DENSE_POINTS` of each place it
    searches (``values`` is ``L`` on the grid): a sign change of ``angle(-L)`` or of
    ``|L| - 1``, a local minimum of ``|1 + L|``."""
    phase = np.flatnonzero(np.diff(np.sign(np.angle(-values))))
    gain = np.flatnonzero(np.diff(np.sign(np.abs(values) - 1)))
    nearest = np.flatnonzero(np.diff(np.sign(np.diff(np.abs(values + 1)))) > 0)
    starts = np.concatenate([phase, gain, nearest])  # each searched between starts and starts + 1 (+ 2)
    near = (starts[:, None] + np.arange(-_DENSE_POINTS, _DENSE_POINTS + 3)[None, :]).ravel()
    every = np.arange(0, values.size, _SPARSE_STRIDE)
    kept = np.unique(np.concatenate([every, near, [values.size - 1]]))
    return kept[(kept >= 0) & (kept < values.size)]


def loop_margins(spec: Spec, gains: dict[str, float], speed_kmh: float) -> LoopMargins:
    """Gain, phase and delay margins at one speed (km/h), from ``stability_margins``."""
    model = loop_model(spec.controller)
    stable = spectral_radius(model, gain_vector(model, gains), design_plant(spec, speed_kmh)) < 1
    omegas = _frequency_grid(model.sample_time_s)
    values = _on_circle(plant_input_loop(spec, gains, speed_kmh), omegas)
    kept = _judged_points(values)
    gains_all, phases_all, stabilities, phase_at_all, gain_at_all, _ = control.stability_margins(
        control.frd(values[kept], omegas[kept]), returnall=True
    )
    above = [(g, w) for g, w in zip(np.atleast_1d(gains_all), np.atleast_1d(phase_at_all), strict=True) if g >= 1]
    gain, phase_at = min(above) if above else (math.inf, math.nan)
    phases = list(zip(np.atleast_1d(phases_all), np.atleast_1d(gain_at_all), strict=True))
    phase, gain_at = min(phases) if phases else (math.inf, math.nan)
    # each crossover's phase margin wrapped to [0, 360) deg: the dead time that turns L onto -1 there
    delays = [math.radians(p % 360) / w for p, w in phases if w > 0]
    return LoopMargins(
        speed_kmh=speed_kmh,
        stable=stable,
        gain_margin=float(gain),
        phase_crossover_rad_s=float(phase_at),
        phase_margin_deg=float(phase),
        gain_crossover_rad_s=float(gain_at),
        delay_margin_s=(min(delays) if delays else math.inf) if stable else 0.0,
        stability_margin=float(np.min(stabilities)) if np.size(stabilities) else float(np.min(np.abs(1 + values))),
        sample_time_s=model.sample_time_s,
    )


def loop_response(spec: Spec, gains: dict[str, float], speed_kmh: float) -> LoopResponse:
    """``L(exp(j w Ts))`` on a log grid up to Nyquist that holds both crossovers."""
    margins = loop_margins(spec, gains, speed_kmh)
    loop = plant_input_loop(spec, gains, speed_kmh)
    nyquist = math.pi / margins.sample_time_s
    special = [
        w for w in (margins.gain_crossover_rad_s, margins.phase_crossover_rad_s) if math.isfinite(w) and 0 < w < nyquist
    ]
    grid = np.logspace(math.log10(_LOWEST_PLOTTED_RAD_S), math.log10(nyquist), _RESPONSE_POINTS)
    omegas = np.unique(np.concatenate([grid, np.array(special, float)]))
    values = _on_circle(loop, omegas)
    phase = np.degrees(np.unwrap(np.angle(values)))
    if math.isfinite(margins.gain_crossover_rad_s) and math.isfinite(margins.phase_margin_deg):
        at = float(np.interp(margins.gain_crossover_rad_s, omegas, phase))
        phase += 360 * round((margins.phase_margin_deg - 180 - at) / 360)
    return LoopResponse(speed_kmh, omegas, np.abs(values), phase, margins)

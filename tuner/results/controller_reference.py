"""The exported controller's form, and a Python reference of it with the actuator limits.

One first-order block ``(b1 s + b0) / (a1 s + a0)`` (a PI block or the feed-forward
filter, eq. 17), discretised by backward Euler or Tustin into ``(c1 z + c0) / (z + p)``,
runs in the velocity (direct-form-I) realisation

    ``out_k = -p out_{k-1} + c1 in_k + c0 in_{k-1}``

whose state is the block's previous output and previous input, never a sum that a
gain multiplies. A change of the scheduled coefficients at a constant input therefore
moves the output only by what the block adds in one period: a PI adds ``ki Ts in``
(the integration), the feed-forward filter at a steady ``beta`` adds nothing, because
its DC gain ``(c1 + c0) / (1 + p) = -L_ff`` does not depend on ``tau_f``
(docs/model.md, the controller's form). :class:`FirstOrderBlock` is that block on
numbers or on CasADi symbols alike, so the design model (:mod:`tuner.model.loop`)
evaluates this very realisation.

:class:`ReferenceController` is the controller of an exported schedule, period by
period, with the stroke and stroke-rate limits and the anti-windup of docs/model.md
(the exported controller); ``tuner_step`` in ``schedule.h`` and ``FB_TunerController``
in ``schedule.st`` (:mod:`tuner.results.controller_code`) write out the same
operations in the same order, so they agree with it to rounding. It runs on Python
numbers or, one run per element, on numpy arrays (the gains, the samples and every
state arrays of one length): each decision of the limits and the anti-windup is then
taken element by element, the same arithmetic (:mod:`tuner.model.harsh` steps many
runs at once so).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from tuner.results.controller_law import ControllerDesign
from tuner.spec.schema import Discretization, Structure, Topology

__all__ = ["FirstOrderBlock", "discretise", "ReferenceController"]


def _where(condition, if_true, if_false):
    """``if_true`` where ``condition`` holds, else ``if_false``: as ``if`` on a Python
    truth value, element by element on a numpy array of them."""
    if isinstance(condition, np.ndarray):
        return np.where(condition, if_true, if_false)
    return if_true if condition else if_false


@dataclass(frozen=True)
class FirstOrderBlock:
    """``(c1 z + c0) / (z + p)`` in the velocity realisation (numbers or CasADi symbols).

    Parameters
    ----------
    pole
        ``p``: the output's previous value enters with ``-p`` (a PI block has ``p = -1``).
    current_gain
        ``c1``: the gain of this period's input.
    previous_gain
        ``c0``: the gain of the previous period's input.
    """

    # floats, or CasADi expressions of the gains where the design model builds its loop
    pole: Any
    current_gain: Any
    previous_gain: Any

    def output(self, previous_output, previous_input, signal):
        """``out_k = -p out_{k-1} + c1 in_k + c0 in_{k-1}``: this period's output."""
        return -self.pole * previous_output + self.current_gain * signal + self.previous_gain * previous_input


def discretise(b1, b0, a1, a0, sample_time_s: float, method: Discretization) -> FirstOrderBlock:
    """``(b1 s + b0) / (a1 s + a0)`` (s in 1/s) by backward Euler or Tustin.

    Backward Euler puts ``s = (z - 1) / (Ts z)``, Tustin ``s = (2 / Ts) (z - 1) / (z + 1)``;
    both give ``(n1 z + n0) / (m1 z + m0)``, normalised by ``m1``.
    """
    if method is Discretization.BACKWARD_EULER:
        n1, n0, m1, m0 = b1 + b0 * sample_time_s, -b1, a1 + a0 * sample_time_s, -a1
    else:
        k = 2.0 / sample_time_s
        n1, n0, m1, m0 = k * b1 + b0, b0 - k * b1, k * a1 + a0, a0 - k * a1
    return FirstOrderBlock(m0 / m1, n1 / m1, n0 / m1)


def _law_blocks(
    structure: Structure,
    topology: Topology,
    gains: Mapping[str, float],
    tau_ff_s: float,
    lever_ff_m: float,
    predicts_angle: bool = False,
):
    """Each block's ``(b1, b0, a1, a0)`` (docs/model.md, the loop): outer, inner, feed-forward."""
    blocks = {}
    if structure is Structure.F_PI:
        blocks["outer"] = (gains["kp"], gains["ki"], 1.0, 0.0)
    else:
        blocks["outer"] = (gains["kp1"], gains["ki1"], 1.0, 0.0)
        blocks["inner"] = (gains["kp2"], gains["ki2"], 1.0, 0.0)
    if structure is not Structure.PII:
        if topology is Topology.CASCADE and not predicts_angle:
            blocks["feedforward"] = (0.0, -1.0, gains["tau_f_s"], 1.0)
        else:
            blocks["feedforward"] = (-(lever_ff_m * tau_ff_s), -lever_ff_m, gains["tau_f_s"], 1.0)
    return blocks


class ReferenceController:
    """The exported controller, one call a period, limits and anti-windup included.

    Parameters
    ----------
    design
        The controller's structure, sampling, feed-forward model and limits, as the
        export writes them (:class:`tuner.results.controller_law.ControllerDesign`):
        :meth:`step` returns the command computed ``design.delay_samples`` calls earlier
        (0.0 until then); without limits the controller is the design model's
        (:attr:`tuner.model.loop.LoopModel.step`).
    gains_at
        ``speed_kmh -> {gain key: value}``: the schedule (km/h in, the spec's units out).
    anti_windup
        ``False`` drops the anti-windup (a demonstration only: the limits then wind
        the blocks up).
    first_block_hold
        ``False`` keeps the tracking of the last block but drops the first block's
        conditional integration (a demonstration only: a two-block structure then
        winds up through its first block).
    """

    def __init__(
        self,
        design: ControllerDesign,
        gains_at: Callable[[float], Mapping[str, float]],
        anti_windup: bool = True,
        first_block_hold: bool = True,
    ):
        self.design, self.gains_at = design, gains_at
        self.anti_windup, self.first_block_hold = anti_windup, first_block_hold
        self.reset()

    def reset(self) -> None:
        """Every state zero: the controller at rest (``tuner_init``)."""
        design = self.design
        names = (
            ["outer"]
            + (["inner"] if design.has_inner_loop else [])
            + (["feedforward"] if design.has_feedforward else [])
        )
        self.outputs = dict.fromkeys(names, 0.0)  # each block's previous output
        self.inputs = dict.fromkeys(names, 0.0)  # each block's previous input
        self.command_m = 0.0  # the previous limited command, m
        self.cut = 0  # +1 / -1: the previous command was cut from above / below, 0: not cut
        self.asked_m = 0.0  # the last command before the limits, m
        self.delayed_m = [0.0] * design.delay_samples  # commands not yet applied, oldest first
        # the two-degree-of-freedom cascade: the actuator model's previous angle and the
        # feed-forward stroke it last took, and the strokes not yet applied, oldest first
        self.model_angle_rad = self.model_stroke_m = 0.0
        self.strokes_m = [0.0] * design.delay_samples

    def _run(self, name: str, block: FirstOrderBlock, signal: float) -> float:
        value = block.output(self.outputs[name], self.inputs[name], signal)
        self.outputs[name], self.inputs[name] = value, signal
        return value

    def step(self, y_m: float, beta_rad: float, speed_kmh: float, theta_rad: float = 0.0) -> float:
        """One period: the samples of this instant in, the stroke to apply now out (m).

        ``theta_rad`` (the sampled wheelset angle) is read by the cascade only.
        """
        design = self.design
        coefficients = _law_blocks(
            design.structure,
            design.topology,
            self.gains_at(speed_kmh),
            design.tau_ff_s,
            design.lever_ff_m,
            design.predicts_angle,
        )
        blocks = {
            name: discretise(*values, design.sample_time_s, design.discretization)  # type: ignore[call-arg]
            for name, values in coefficients.items()
        }
        error = 0.0 - y_m
        outer = blocks["outer"].output(self.outputs["outer"], self.inputs["outer"], error)
        two_blocks = "inner" in blocks
        # conditional integration of the first block: no move further into the limit the
        # previous command was cut at (the command rises with the first block's output)
        held = ((self.cut > 0) & (outer > self.outputs["outer"])) | ((self.cut < 0) & (outer < self.outputs["outer"]))
        if two_blocks and self.anti_windup and self.first_block_hold:
            outer = _where(held, self.outputs["outer"], outer)
        self.outputs["outer"], self.inputs["outer"] = outer, error
        shift = self._run("feedforward", blocks["feedforward"], beta_rad) if "feedforward" in blocks else 0.0
        if not two_blocks:
            last, command = "outer", outer + shift
        elif design.predicts_angle:
            last = "inner"
            predicted = self._predicted(shift)
            command = self._run("inner", blocks["inner"], outer + predicted - theta_rad) + shift
        elif design.cascade:
            last = "inner"
            inner_in = outer + shift - theta_rad
            command = self._run("inner", blocks["inner"], inner_in)
        else:
            last = "inner"
            command = self._run("inner", blocks["inner"], outer)
            if "feedforward" in blocks:
                command = command + shift
        limited, cut = self._limited(command)
        if self.anti_windup:
            # tracking: the last block's output becomes the one that gives the limited command
            tracked = limited - shift if design.stroke_feedforward else limited
            self.outputs[last] = _where(cut != 0, tracked, self.outputs[last])
        self.command_m, self.cut = limited, cut
        if not design.delay_samples:
            return limited
        applied = self.delayed_m.pop(0)
        self.delayed_m.append(limited)
        return applied

    def _predicted(self, stroke_m: float) -> float:
        """The actuator model's angle (rad) for the feed-forward's strokes applied so far,
        each ``d`` periods after it was computed; ``stroke_m`` joins the line."""
        design, decay = self.design, self.design.model_decay
        predicted = decay * self.model_angle_rad + (1.0 - decay) / design.lever_ff_m * self.model_stroke_m
        self.model_angle_rad = predicted
        if design.delay_samples:
            self.model_stroke_m = self.strokes_m.pop(0)
            self.strokes_m.append(stroke_m)
        else:
            self.model_stroke_m = stroke_m
        return predicted

    def _limited(self, command: float) -> tuple[float, int]:
        """The command within the stroke limit and within one period's rate step of the
        previous limited command, and which side cut it (+1 above, -1 below, 0 none).
        The command before the limits stays in :attr:`asked_m`."""
        design = self.design
        self.asked_m = command
        upper, lower = math.inf, -math.inf
        if design.stroke_limit_m is not None:
            upper, lower = design.stroke_limit_m, -design.stroke_limit_m
        if design.stroke_rate_limit_m_s is not None:
            step = design.stroke_rate_limit_m_s * design.sample_time_s
            rising, falling = self.command_m + step, self.command_m - step
            upper = _where(rising < upper, rising, upper)
            lower = _where(falling > lower, falling, lower)
        above, below = command > upper, command < lower
        return _where(above, upper, _where(below, lower, command)), _where(above, 1, _where(below, -1, 0))

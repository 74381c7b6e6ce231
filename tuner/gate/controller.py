"""The gate's controller: the blocks of every run of a batch, their limits and anti-windup.

Written from docs/model.md (the exported controller, "One period" steps 2 to 8) a second
time, sharing no code with :mod:`tuner.results.controller_reference`: each block is a
first-order difference equation in the velocity form, its coefficients sampled by
python-control (:func:`tuner.gate.simulate.difference_equation`); the stroke and rate
limits cut the command, the block that makes the command tracks the limited command and
a two-block structure's first block integrates conditionally.
:mod:`tuner.gate.integrate` steps it with the plant, one numpy element per run (the
limits through masks) or one run on Python floats; tests/gate/test_check_limits.py holds it
to :class:`tuner.results.controller_reference.ReferenceController`.
"""

from __future__ import annotations

import functools
import math
import operator
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from tuner.gate.loop_run import LoopRun, LoopShape
from tuner.spec.schema import Structure, Topology

__all__ = ["Controller", "VelocityBlocks"]


class VelocityBlocks:
    """One first-order block of every run in the velocity form of docs/model.md, from rest:
    ``out_k = -p out_k-1 + c1 in_k + c0 in_k-1``, its state the previous output and input.

    With ``floats`` (one run) the coefficients and states are Python floats, else arrays
    of every run.
    """

    def __init__(self, coefficients: list[tuple[float, float, float]], floats: bool):
        pole, current, previous = np.array(coefficients, float).T
        # one run's floats, or numpy arrays of every run's (the same arithmetic)
        self.pole: Any
        self.current: Any
        self.previous: Any
        self.output: Any
        self.input: Any
        self._finite: Callable[[Any], Any]
        if floats:
            self.pole, self.current, self.previous = float(pole[0]), float(current[0]), float(previous[0])
            self.output = self.input = 0.0
            self._finite = math.isfinite
        else:
            self.pole, self.current, self.previous = pole, current, previous
            self.output = self.input = np.zeros(len(coefficients))
            self._finite = np.isfinite

    def candidate(self, signal):
        """This period's output (not stored)."""
        return -self.pole * self.output + self.current * signal + self.previous * self.input

    def store(self, output, signal) -> None:
        self.output, self.input = output, signal

    def update(self, signal):
        output = self.candidate(signal)
        self.output, self.input = output, signal
        return output

    def finite(self):
        return self._finite(self.output) & self._finite(self.input)


class Controller:
    """The controller of every run, connected as the shape says, with each run's limits
    and anti-windup (docs/model.md, the exported controller, "One period" steps 2 to 8).

    :meth:`update` ``(e, beta, theta)`` returns the command before the limits, the
    limited command (m), and, where a run has limits, whether the stroke limit cut it
    and the change a period over ``Ts`` (m/s) it asked for where the rate limit cut it
    (else 0). A run without limits is never cut: its limited command is its command.
    """

    def __init__(self, shape: LoopShape, runs: list[LoopRun], plant):
        self.shape = shape
        self.floats = plant.floats
        self.blocks = {name: VelocityBlocks([run.blocks[name] for run in runs], plant.floats) for name in shape.blocks}
        two_blocks = "inner" in self.blocks
        self.limits = plant.limits  # some run of the batch has a limit
        self.hold = self.limits and two_blocks  # step 3: the first block's conditional integration
        self.last = self.blocks["inner" if two_blocks else "outer"]  # the block that makes the command
        cascade = shape.topology is Topology.CASCADE
        # the feed-forward adds to the stroke (F-PI, series, two degrees of freedom): tracking subtracts it
        self.stroke_feedforward = "feedforward" in self.blocks and not (
            two_blocks and cascade and not shape.predicts_angle
        )
        self.strokes = deque([plant.zero] * shape.delay_samples)  # feed-forward strokes not yet applied
        self.stroke, self.step, self.sample_time = plant.stroke_limit, plant.rate_step, plant.sample_time
        self.previous = plant.zero  # the previous limited command (m)
        self.above = self.below = False if plant.floats else np.zeros(len(runs), bool)  # the previous cut

    def update(self, error_m, beta_rad, theta_rad):
        blocks = self.blocks
        outer = blocks["outer"]
        first = outer.candidate(error_m)
        if self.hold:  # no move further into the limit the previous command was cut at
            held = (self.above & (first > outer.output)) | (self.below & (first < outer.output))
            first = (outer.output if held else first) if self.floats else np.where(held, outer.output, first)
        outer.store(first, error_m)
        shift = blocks["feedforward"].update(beta_rad) if "feedforward" in blocks else 0.0
        if self.shape.structure is Structure.F_PI:
            command = first + shift
        elif self.shape.predicts_angle:
            self.strokes.append(shift)
            predicted = blocks["model"].update(self.strokes.popleft())
            command = blocks["inner"].update(first + predicted - theta_rad) + shift
        elif self.shape.topology is Topology.CASCADE:
            command = blocks["inner"].update(first + shift - theta_rad)
        else:
            command = blocks["inner"].update(first) + shift
        if not self.limits:
            return command, command, None, None
        limited, stroke_cut, rate_asked = (self._floats if self.floats else self._arrays)(command, shift)
        self.previous = limited
        return command, limited, stroke_cut, rate_asked

    def _floats(self, command: float, shift: float) -> tuple[float, bool, float]:
        """Steps 6 and 7 on one run."""
        stroke, previous = self.stroke, self.previous
        upper, lower = min(stroke, previous + self.step), max(-stroke, previous - self.step)
        self.above, self.below = command > upper, command < lower
        if not (self.above or self.below):
            return command, False, 0.0
        limited = upper if self.above else lower
        self.last.output = limited - shift if self.stroke_feedforward else limited  # tracking
        by_rate = upper < stroke if self.above else lower > -stroke  # the rate step was the tighter bound
        return limited, not by_rate, abs(command - previous) / self.sample_time if by_rate else 0.0

    def _arrays(self, command, shift):
        """Steps 6 and 7 on every run at once, through masks."""
        stroke, previous = self.stroke, self.previous
        upper, lower = np.minimum(stroke, previous + self.step), np.maximum(-stroke, previous - self.step)
        above, below = command > upper, command < lower
        self.above, self.below = above, below
        cut = above | below
        limited = np.where(above, upper, np.where(below, lower, command))
        tracked = limited - shift if self.stroke_feedforward else limited
        self.last.output = np.where(cut, tracked, self.last.output)
        by_rate = cut & np.where(above, upper < stroke, lower > -stroke)
        return limited, cut & ~by_rate, np.where(by_rate, np.abs(command - previous) / self.sample_time, 0.0)

    def finite(self):
        return functools.reduce(operator.and_, [block.finite() for block in self.blocks.values()])

"""The discrete closed loop, written once in CasADi symbolic form (docs/model.md, the sampled-data discretisation).

The controller runs every ``Ts`` with a computational delay of ``d`` samples; the
plant (eq. 7 with the kinematics of eq. 2) is discretised exactly: zero-order hold on
the stroke ``u`` and a first-order hold on ``beta``, which is smooth, so the sampled
lateral reading ``y(k Ts)`` is that of the continuous plant. The PI blocks and the
feed-forward filter (eq. 17) are discretised by backward Euler or Tustin and run in
the velocity realisation of the exported controller
(:class:`tuner.results.controller_reference.FirstOrderBlock`: each block's state is its
previous output and previous input), so a change of the gains moves no output.

Everything downstream evaluates the functions built here: the time-domain step
(:attr:`LoopModel.step`), the closed-loop matrices (:attr:`LoopModel.matrices`) and
the frequency responses (:attr:`LoopModel.frequency`). Symbols:

* ``gains``: the structure's gains in :data:`tuner.spec.schema.GAIN_KEYS` order;
* ``plant``: ``[tau_s, D_m, L_m, V_m_s, tau_ff_s, L_ff_m, beta_scale, beta_delay_s]``:
  the plant, the actuator model inside the feed-forward (equal to the plant's by
  default), and the measured ``beta``'s scale and lag behind the true one (1 and 0 by
  default; the lag, at most one period, interpolates between the last two samples,
  as the first-order hold the plant sees);
* ``w``: ``[r_m, beta_k_rad, beta_k+1_rad]`` per controller period.

Outputs per period: lateral reading ``y`` (m), applied stroke ``u`` (m) and actuator
stroke velocity ``L dtheta/dt`` (m/s) just after the sample instant, which is its
largest value over the period since the first-order actuator relaxes monotonically.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property, lru_cache

import casadi as ca
import numpy as np

from tuner.model.track import STEP_BLOCK
from tuner.results.controller_reference import FirstOrderBlock, discretise
from tuner.spec.schema import Controller, Discretization, Feedforward, Structure, Topology

__all__ = [
    "PLANT_KEYS",
    "OUTPUT_KEYS",
    "FREQUENCY_ROWS",
    "Output",
    "Response",
    "LoopModel",
    "plant_vector",
    "loop_model",
]

PLANT_KEYS = (
    "tau_s",
    "sensor_offset_m",
    "lever_m",
    "speed_m_s",
    "tau_ff_s",
    "lever_ff_m",
    "beta_scale",
    "beta_delay_s",
)
OUTPUT_KEYS = ("y_m", "stroke_m", "stroke_rate_m_s")
FREQUENCY_ROWS = 6
"""The rows of :attr:`LoopModel.frequency`: ``|S|^2``, ``|C S|^2``, ``|T_inner|^2``,
``|T_outer|^2``, ``|S_outer|^2`` and ``|S_inner|^2``."""


class Output(IntEnum):
    """The rows of a run's outputs (:data:`OUTPUT_KEYS`), by name."""

    LATERAL = 0
    STROKE = 1
    STROKE_RATE = 2


class Response(IntEnum):
    """The rows of :attr:`LoopModel.frequency` (:data:`FREQUENCY_ROWS`), by name."""

    SENSITIVITY = 0
    NOISE_GAIN = 1
    T_INNER = 2
    T_OUTER = 3
    OUTER_SENSITIVITY = 4
    INNER_SENSITIVITY = 5


def plant_vector(tau_s: float, sensor_offset_m: float, lever_m: float, speed_m_s: float) -> np.ndarray:
    """The ``plant`` input of the loop functions, with the feed-forward's model exact."""
    return np.array([tau_s, sensor_offset_m, lever_m, speed_m_s, tau_s, lever_m, 1.0, 0.0])


def _FirstOrder(pole, state_gain, feedthrough) -> FirstOrderBlock:  # noqa: N802 - reads as the class it was
    """The block of the state-space coefficients ``x+ = -p x + in``, ``out = h x + c1 in``:
    the same ``(c1 z + c0) / (z + p)`` with ``c0 = h + c1 p`` (for blocks built by hand)."""
    return FirstOrderBlock(pole, feedthrough, state_gain + feedthrough * pole)


def _discretise(b1, b0, a1, a0, sample_time_s: float, method: Discretization) -> FirstOrderBlock:
    """``(b1 s + b0) / (a1 s + a0)`` by backward Euler or Tustin (s in 1/s); a module
    function so that a test can plant a wrong rule (tests/gate/test_gate.py)."""
    return discretise(b1, b0, a1, a0, sample_time_s, method)


def _response(block: FirstOrderBlock, z: _Complex) -> _Complex:
    """``(c1 z + c0) / (z + p)`` at the complex ``z``, as ``c1 + (c0 - c1 p) / (z + p)``."""
    c1, pole = block.current_gain, block.pole
    return _Complex(c1, 0) + _Complex(block.previous_gain - c1 * pole, 0) / (z + pole)


class _Complex:
    """Complex arithmetic on CasADi scalars (CasADi itself is real)."""

    def __init__(self, real, imag):
        self.real, self.imag = real, imag

    def __add__(self, other: _Complex | float) -> _Complex:
        other = _lift(other)
        return _Complex(self.real + other.real, self.imag + other.imag)

    __radd__ = __add__

    def __mul__(self, other: _Complex | float) -> _Complex:
        other = _lift(other)
        return _Complex(
            self.real * other.real - self.imag * other.imag, self.real * other.imag + self.imag * other.real
        )

    __rmul__ = __mul__

    def __truediv__(self, other: _Complex | float) -> _Complex:
        other = _lift(other)
        norm = other.abs2()
        return _Complex(
            (self.real * other.real + self.imag * other.imag) / norm,
            (self.imag * other.real - self.real * other.imag) / norm,
        )

    def abs2(self):
        return self.real**2 + self.imag**2


def _lift(value: _Complex | float) -> _Complex:
    return value if isinstance(value, _Complex) else _Complex(value, 0)


@dataclass(frozen=True)
class _ReturnRatios:
    """The loop's return ratios on the unit circle (:meth:`LoopModel._return_ratios`)."""

    plant_input: _Complex  # broken at the stroke
    measurement: _Complex  # broken at the lateral reading, an inner loop closed
    inner: _Complex | None  # the inner loop alone, the outer one open; None without one
    controller: _Complex  # z^-d C, the noise path before the plant


class LoopModel:
    """Symbolic closed loop of one controller configuration (structure, sampling)."""

    def __init__(self, controller: Controller):
        self.structure = controller.structure
        self.topology = controller.topology
        self.sample_time_s = controller.sample_time_s
        self.delay_samples = controller.delay_samples
        self.discretization = controller.discretization
        self.feedforward = controller.feedforward
        self.gain_keys = controller.gain_keys
        self.has_feedforward = self.structure is not Structure.PII
        self.two_blocks = self.structure is not Structure.F_PI
        # an inner loop exists only where it closes on the angle; series closes one loop
        self.has_inner_loop = self.two_blocks and self.topology is Topology.CASCADE
        self.predicts_angle = controller.predicts_angle
        self.gains = ca.SX.sym("gains", len(self.gain_keys))
        self.plant = ca.SX.sym("plant", len(PLANT_KEYS))
        blocks = (2 if self.two_blocks else 1) + int(self.has_feedforward) + int(self.predicts_angle)
        # theta, the lateral integral, the previous beta sample; each block its previous
        # output and input; the command's delay line, and the predicted angle's stroke's
        self.state_size = 3 + 2 * blocks + self.delay_samples * (1 + int(self.predicts_angle))
        self._build()

    # -- blocks -------------------------------------------------------------
    def _gain(self, key: str) -> ca.SX:
        return self.gains[self.gain_keys.index(key)]

    def _blocks(self) -> dict[str, FirstOrderBlock]:
        ts, method = self.sample_time_s, self.discretization
        tau_ff, lever_ff = self.plant[4], self.plant[5]
        blocks = {}
        if self.two_blocks:
            blocks["outer"] = _discretise(self._gain("kp1"), self._gain("ki1"), 1, 0, ts, method)
            blocks["inner"] = _discretise(self._gain("kp2"), self._gain("ki2"), 1, 0, ts, method)
        else:
            blocks["outer"] = _discretise(self._gain("kp"), self._gain("ki"), 1, 0, ts, method)
        if self.has_feedforward:
            tau_f = self._gain("tau_f_s")
            if self.topology is Topology.CASCADE and self.feedforward is Feedforward.REFERENCE:
                blocks["feedforward"] = _discretise(0, -1, tau_f, 1, ts, method)
            else:
                blocks["feedforward"] = _discretise(-lever_ff * tau_ff, -lever_ff, tau_f, 1, ts, method)
        if self.predicts_angle:
            # the actuator model u -> theta sampled exactly (ZOH): theta_k = a theta_k-1 + (1 - a) u_k-1 / L
            decay = ca.exp(-ts / tau_ff)
            blocks["model"] = FirstOrderBlock(-decay, 0, (1 - decay) / lever_ff)
        return blocks

    # -- time domain ---------------------------------------------------------
    def _build(self) -> None:
        ts = self.sample_time_s
        tau, sensor, lever, speed = (self.plant[i] for i in range(4))
        beta_scale, beta_delay = self.plant[6], self.plant[7]
        x = ca.SX.sym("x", self.state_size)
        w = ca.SX.sym("w", 3)
        reference, beta_now, beta_next = w[0], w[1], w[2]
        theta, lateral_integral, beta_previous = x[0], x[1], x[2]
        blocks = self._blocks()
        position = 3
        states: dict[str, tuple[ca.SX, ca.SX]] = {}  # each block's previous output and previous input
        for name in ("outer", "inner", "feedforward", "model"):
            if name in blocks:
                states[name] = (x[position], x[position + 1])
                position += 2
        self.delay_line_start = position  # the command's delay line, oldest first
        buffer = [x[position + i] for i in range(self.delay_samples)]
        position += self.delay_samples
        stroke_buffer = [x[position + i] for i in range(self.delay_samples)] if self.predicts_angle else []
        next_states = {}
        # the controller's beta: the true one scaled, lagging by beta_delay <= Ts
        measured = beta_scale * (beta_now - beta_delay / ts * (beta_now - beta_previous))

        def run(name: str, signal: ca.SX) -> ca.SX:
            value = blocks[name].output(*states[name], signal)
            next_states[name] = (value, signal)
            return value

        y = sensor * (theta + beta_now) + speed * lateral_integral
        error = reference - y
        command = run("outer", error)
        next_stroke_buffer = []
        if self.predicts_angle:  # two degrees of freedom: eq. 17 at the stroke, its angle on the reference
            stroke = run("feedforward", measured)
            predicted = run("model", stroke_buffer[0] if stroke_buffer else stroke)
            next_stroke_buffer = [*stroke_buffer[1:], stroke] if stroke_buffer else []
            command = run("inner", command + predicted - theta) + stroke
        elif self.two_blocks:
            if self.topology is Topology.CASCADE:
                if self.has_feedforward:
                    command = command + run("feedforward", measured)
                command = run("inner", command - theta)
            else:
                command = run("inner", command)
        if self.has_feedforward and "feedforward" not in next_states:
            command = command + run("feedforward", measured)
        applied = buffer[0] if buffer else command
        next_buffer = [*buffer[1:], command] if buffer else []

        theta_next, integral_next, rate = _plant_period(
            ts, tau, lever, theta, lateral_integral, applied, beta_now, beta_next
        )
        x_next = ca.vertcat(
            theta_next,
            integral_next,
            beta_now,
            *[v for n in states for v in next_states[n]],
            *next_buffer,
            *next_stroke_buffer,
        )
        self._functions(x, w, x_next, ca.vertcat(y, applied, rate))
        self._blocks_built = blocks

    def _functions(self, x: ca.SX, w: ca.SX, x_next: ca.SX, outputs: ca.SX) -> None:
        """The one period as ``step`` and its Jacobians as ``matrices`` (A, B, C, D)."""
        self.step = ca.Function(
            "loop_step",
            [x, w, self.gains, self.plant],
            [x_next, outputs],
            ["x", "w", "gains", "plant"],
            ["x_next", "out"],
        )
        self.matrices = ca.Function(
            "loop_matrices",
            [self.gains, self.plant],
            [ca.jacobian(x_next, x), ca.jacobian(x_next, w), ca.jacobian(outputs, x), ca.jacobian(outputs, w)],
            ["gains", "plant"],
            ["A", "B", "C", "D"],
        )

    @cached_property
    def block_step(self) -> ca.Function:
        """:data:`~tuner.model.track.STEP_BLOCK` periods unrolled into one SX function.

        Simulating block by block keeps the symbolic graph small (one block) while
        cutting the per-call overhead of ``mapaccum`` and of its derivatives.
        """
        x = ca.SX.sym("x", self.state_size)
        inputs = ca.SX.sym("W", 3, STEP_BLOCK)
        state, outputs = x, []
        for k in range(STEP_BLOCK):
            state, out = self.step(state, inputs[:, k], self.gains, self.plant)
            outputs.append(out)
        return ca.Function("loop_block", [x, inputs, self.gains, self.plant], [state, ca.horzcat(*outputs)])

    @lru_cache(maxsize=16)  # noqa: B019 - models live as long as the process (see loop_model)
    def frequency_map(self, points: int) -> ca.Function:
        """:attr:`frequency` mapped over ``points`` frequencies (a ``1 x points`` row)."""
        return self.frequency.map(points)

    @lru_cache(maxsize=64)  # noqa: B019 - models live as long as the process (see loop_model)
    def simulator(self, steps: int) -> ca.Function:
        """``(gains, plant, W[3 x steps]) -> out[3 x steps]`` from rest, one column a period.

        ``steps`` must be a multiple of :data:`~tuner.model.track.STEP_BLOCK`.
        """
        return self.simulator_of(self.block_step, steps)

    def simulator_of(self, block: ca.Function, steps: int) -> ca.Function:
        """:meth:`simulator` with ``block`` (an evaluation of :attr:`block_step`, such as
        a compiled one) in place of :attr:`block_step`."""
        if steps % STEP_BLOCK:
            raise ValueError(f"steps: expected a multiple of {STEP_BLOCK}, got {steps}")
        accumulate = block.mapaccum("loop_run", steps // STEP_BLOCK, [0], [0], {})
        gains = ca.MX.sym("gains", len(self.gain_keys))
        plant = ca.MX.sym("plant", len(PLANT_KEYS))
        inputs = ca.MX.sym("W", 3, steps)
        _, outputs = accumulate(ca.MX.zeros(self.state_size), inputs, gains, plant)
        return ca.Function("loop_simulate", [gains, plant, inputs], [outputs], ["gains", "plant", "W"], ["out"])

    # -- frequency domain ----------------------------------------------------
    def _plant_on_circle(self, omega: ca.SX) -> tuple[_Complex, _Complex, _Complex, _Complex]:
        """``z``, the delay ``z^-d`` and the sampled plant ``u -> theta``, ``u -> y``
        (exact ZOH of eq. 7) at ``z = exp(j omega Ts)``."""
        ts = self.sample_time_s
        tau, sensor, lever, speed = (self.plant[i] for i in range(4))
        z = _Complex(ca.cos(omega * ts), ca.sin(omega * ts))
        delay = _Complex(ca.cos(omega * ts * self.delay_samples), -ca.sin(omega * ts * self.delay_samples))
        decay = ca.exp(-ts / tau)
        angle = _Complex((1 - decay) / lever, 0) / (z + (-decay))
        integral = (_Complex(tau * (1 - decay), 0) * angle + (ts - tau * (1 - decay)) / lever) / (z + (-1))
        lateral = _Complex(sensor, 0) * angle + _Complex(speed, 0) * integral
        return z, delay, angle, lateral

    @cached_property
    def plant_response(self) -> ca.Function:
        """``(plant, omega_rad_s) -> (real, imaginary)`` of ``z^-d P_y``: the sampled
        plant from stroke to lateral reading, the delay included (no gains)."""
        omega = ca.SX.sym("omega")
        _, delay, _, lateral = self._plant_on_circle(omega)
        delayed = delay * lateral
        return ca.Function("plant_response", [self.plant, omega], [delayed.real, delayed.imag])

    def _return_ratios(self, omega: ca.SX) -> _ReturnRatios:
        """The loop's return ratios at ``z = exp(j omega Ts)``, the delay ``z^-d`` included:
        ``plant_input`` (broken at the stroke), ``measurement`` (broken at the lateral
        reading, an inner loop closed) and ``inner`` (the inner loop alone, the outer one
        open; None without one), with the noise path's ``C`` before the plant (``C S = C / (1 + L)``)."""
        z, delay, angle, lateral = self._plant_on_circle(omega)
        blocks = self._blocks_built
        outer = _response(blocks["outer"], z)
        if not self.two_blocks:
            controller = delay * outer
            loop = controller * lateral
            return _ReturnRatios(loop, loop, None, controller)
        inner = _response(blocks["inner"], z)
        controller = delay * outer * inner
        if not self.has_inner_loop:  # series: the one loop C1 C2 G2 G1, the same wherever it is broken
            loop = controller * lateral
            return _ReturnRatios(loop, loop, None, controller)
        inner_open = delay * inner * angle
        return _ReturnRatios(
            delay * inner * (outer * lateral + angle), controller * lateral / (inner_open + 1), inner_open, controller
        )

    @cached_property
    def frequency(self) -> ca.Function:
        """``(gains, plant, omega_rad_s) -> |S|^2, |C S|^2, |T_inner|^2, |T_outer|^2,
        |S_outer|^2, |S_inner|^2`` (:data:`FREQUENCY_ROWS` rows).

        On the unit circle ``z = exp(j omega Ts)``, the delay ``z^-d`` included. ``S``
        and ``C S`` break the loop at the plant input; ``C S`` is the stroke per unit
        of lateral sensor noise. In the cascade ``T_inner = C2 G2 / (1 + C2 G2)`` and
        ``T_outer`` closes the outer loop around it (docs/model.md, the loop); series
        and F-PI close one loop, so ``T_inner`` is 0 and ``T_outer`` is that loop's
        complementary sensitivity. ``S_outer = 1 / (1 + L_y)`` breaks the loop at the
        lateral reading with the inner loop closed and ``S_inner = 1 / (1 + L_i)`` is the
        inner loop alone, the outer one open (docs/figures.md, the margins); with one loop
        ``S_outer`` is its ``S`` (a single loop has one return ratio wherever it is
        broken) and ``S_inner`` is 0.
        """
        omega = ca.SX.sym("omega")
        ratios = self._return_ratios(omega)
        loop, measurement, inner_open = ratios.plant_input, ratios.measurement, ratios.inner
        sensitivity = _Complex(1, 0) / (loop + 1)
        noise = ratios.controller / (loop + 1)
        outer_closed = measurement / (measurement + 1)
        if inner_open is None:
            inner_abs2 = inner_sensitivity2 = ca.SX(0)
        else:
            inner_abs2 = (inner_open / (inner_open + 1)).abs2()
            inner_sensitivity2 = (_Complex(1, 0) / (inner_open + 1)).abs2()
        outer_sensitivity = _Complex(1, 0) / (measurement + 1)
        return ca.Function(
            "loop_frequency",
            [self.gains, self.plant, omega],
            [
                sensitivity.abs2(),
                noise.abs2(),
                inner_abs2,
                outer_closed.abs2(),
                outer_sensitivity.abs2(),
                inner_sensitivity2,
            ],
            ["gains", "plant", "omega"],
            ["sensitivity2", "noise2", "inner2", "outer2", "outer_sensitivity2", "inner_sensitivity2"],
        )

    @cached_property
    def return_ratio(self) -> ca.Function:
        """``(gains, plant, omega_rad_s) -> (real, imaginary)`` of ``L``, the return ratio
        at the plant input (the loop broken at the stroke, ``S = 1 / (1 + L)``), on the
        unit circle: its gain crossovers and phases give the delay margin
        (:mod:`tuner.model.margins`)."""
        omega = ca.SX.sym("omega")
        loop = self._return_ratios(omega).plant_input
        return ca.Function(
            "loop_return_ratio",
            [self.gains, self.plant, omega],
            [loop.real, loop.imag],
            ["gains", "plant", "omega"],
            ["real", "imaginary"],
        )

    @cached_property
    def inner_loop_matrix(self) -> ca.Function | None:
        """``(gains, plant) -> A``: the state matrix of the cascade's inner loop alone, the
        outer loop open (its reference held at 0): the sampled angle, the inner block's
        state and the command's delay line, as :attr:`step` runs them. Its eigenvalues
        inside the unit circle: the inner loop is stable on its own. None without an
        inner loop."""
        if not self.has_inner_loop:
            return None
        ts = self.sample_time_s
        tau, lever = self.plant[0], self.plant[2]
        x = ca.SX.sym("x", 3 + self.delay_samples)
        theta, previous_output, previous_input = x[0], x[1], x[2]
        buffer = [x[3 + i] for i in range(self.delay_samples)]
        signal = -theta
        command = self._blocks_built["inner"].output(previous_output, previous_input, signal)
        applied = buffer[0] if buffer else command
        decay = ca.exp(-ts / tau)
        theta_next = decay * theta + (1 - decay) * applied / lever
        x_next = ca.vertcat(theta_next, command, signal, *buffer[1:], *([command] if buffer else []))
        return ca.Function("inner_loop_matrix", [self.gains, self.plant], [ca.densify(ca.jacobian(x_next, x))])

    @cached_property
    def frequency_slopes(self) -> ca.Function:
        """``(gains, plant, omega_rad_s) -> responses[3 n]``: the ``n`` (:data:`FREQUENCY_ROWS`)
        outputs of :attr:`frequency` (rows 0 to n - 1), their derivatives in ``omega``
        (rows n to 2n - 1, per rad/s) and their second derivatives (rows 2n to 3n - 1, per
        (rad/s)^2), for Newton's method on the peaks and crossings of the figures.
        """
        gains, plant, omega = self.frequency.sx_in()
        values = ca.vertcat(*self.frequency(gains, plant, omega))
        slopes = ca.jacobian(values, omega)
        return ca.Function(
            "loop_frequency_slopes",
            [gains, plant, omega],
            [ca.densify(ca.vertcat(values, slopes, ca.jacobian(slopes, omega)))],
            ["gains", "plant", "omega"],
            ["responses"],
        )


def loop_model(controller: Controller) -> LoopModel:
    """The loop model of a controller configuration, built once per configuration."""
    return _cached_model(
        controller.structure,
        controller.topology,
        controller.sample_time_s,
        controller.delay_samples,
        controller.discretization,
        controller.feedforward,
    )


@lru_cache(maxsize=16)
def _cached_model(structure, topology, sample_time_s, delay_samples, discretization, feedforward) -> LoopModel:
    return LoopModel(
        Controller(
            structure=structure,
            topology=topology,
            sample_time_s=sample_time_s,
            delay_samples=delay_samples,
            discretization=discretization,
            feedforward=feedforward,
        )
    )


def _plant_period(ts: float, tau, lever, theta, lateral_integral, applied, beta_now, beta_next) -> tuple:
    """The plant over one period under the held stroke ``applied`` (m): the angle exact
    (eq. 7's first-order lag), the lateral integral of the angle and of ``beta`` (linear
    between its samples ``beta_now`` and ``beta_next``), and the stroke rate ``(u - L theta) / tau``."""
    decay = ca.exp(-ts / tau)
    theta_next = decay * theta + (1 - decay) * applied / lever
    integral_next = (
        lateral_integral
        + tau * (1 - decay) * theta
        + (ts - tau * (1 - decay)) * applied / lever
        + ts * (beta_now + beta_next) / 2
    )
    return theta_next, integral_next, (applied - lever * theta) / tau

"""Benchmark: ``tuner tune`` (CasADi + IPOPT) against a plain scipy differential evolution.

Measures wall time, worst lateral peak, whether every spec holds and the number of
whole-grid evaluations (each: 9 curve runs, 3 step responses, 3 frequency sweeps) when
the problem of ``tuner tune specs/t2000.yaml`` is solved (1) by :func:`tuner.design.pipeline.tune`
and (2) as a user without this tool would: scipy's ``differential_evolution`` over the
log-gains (bounds of ``spec.gain_bounds()``) on a vectorised numpy model, written here,
of the same discrete F-PII series loop (exact ZOH plant, first-order hold on ``beta``,
PI blocks and feed-forward discretised as the spec says, delay buffer; ``beta`` from
:func:`tuner.model.track.build_scenario`), minimising the worst lateral peak (mm) plus 1e3
times the summed relative spec violations (1e5 times the spectral radius if unstable).
Both answers are judged by one code, :func:`tuner.model.evaluate.evaluate`.

DE runs with scipy's defaults (population 15 per dimension, up to 1000 generations
until the spread of the population falls below 1% of its mean, then an L-BFGS-B
polish), in one process; the tuner runs its starts on ``solver.workers`` processes.

Run (a few minutes on two cores)::

    PYTHONPATH=. python benchmarks/differential_evolution.py
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.optimize import differential_evolution

from tuner.core.units import kmh_to_m_s
from tuner.design.pipeline import tune
from tuner.model.evaluate import evaluate
from tuner.model.track import STEP_BLOCK, build_scenario
from tuner.spec.schema import Discretization, Spec, Structure, Topology, load_spec

SPEC_PATH = "specs/t2000.yaml"
SEED = 1
PENALTY = 1e3
FREQUENCY_POINTS = 600
PROGRESS_EVERY = 10


def first_order(b1: float, b0: float, a1: float, a0: float, sample_time_s: float, method: Discretization) -> tuple:
    """``(b1 s + b0) / (a1 s + a0)`` discretised: ``(pole, state_gain, feedthrough)`` of
    ``x+ = -pole x + u``, ``out = state_gain x + feedthrough u``: the state-space form of
    the same ``(c1 z + c0) / (z + p)`` that ``tuner.model.loop`` runs in the velocity form
    (docs/model.md, the exported controller); at the constant gains of a run the two give
    the same outputs to rounding."""
    if method is Discretization.BACKWARD_EULER:
        n1, n0, m1, m0 = b1 + b0 * sample_time_s, -b1, a1 + a0 * sample_time_s, -a1
    else:
        k = 2.0 / sample_time_s
        n1, n0, m1, m0 = k * b1 + b0, b0 - k * b1, k * a1 + a0, a0 - k * a1
    feedthrough, pole = n1 / m1, m0 / m1
    return pole, n0 / m1 - feedthrough * pole, feedthrough


class NumpyLoop:
    """The spec's F-PII series loop over its whole grid, in numpy.

    Parameters
    ----------
    spec : Spec
        A validated spec with an F-PII controller in the series topology.
    """

    def __init__(self, spec: Spec):
        control = spec.controller
        if control.structure is not Structure.F_PII or control.topology is not Topology.SERIES:
            raise ValueError("this benchmark models the F-PII series loop only")
        self.spec, self.keys, self.delay = spec, control.gain_keys, control.delay_samples
        self.sample_time_s, self.method = control.sample_time_s, control.discretization
        self.sensor, self.lever = spec.vehicle.sensor_offset_m, spec.vehicle.lever_m
        self.tau = spec.actuator.time_constant_s
        self.decay = math.exp(-self.sample_time_s / self.tau)  # of the actuator over one period
        self.speeds_m_s = np.array([kmh_to_m_s(v) for v in spec.operating.speeds_kmh])
        self.state_size = 5 + self.delay  # theta, lateral integral, outer, inner, feed-forward, delay buffer
        curves = spec.track.curves
        runs = [[build_scenario(spec, v, curve) for curve in curves] for v in spec.operating.speeds_kmh]
        step_steps = STEP_BLOCK * math.ceil(spec.specs.step_duration_s / self.sample_time_s / STEP_BLOCK)
        longest = max(step_steps, *(run.steps for row in runs for run in row))
        # inputs [r, beta_k, beta_k+1] per period, speed and column (the curves, then the step)
        self.inputs = np.zeros((longest, len(runs), 3, len(curves) + 1))
        self.mask = np.zeros((longest, len(runs), len(curves) + 1), dtype=bool)
        for s, row in enumerate(runs):
            for c, run in enumerate(row):
                self.inputs[: run.steps, s, 1:, c] = np.column_stack([run.beta_rad[:-1], run.beta_rad[1:]])
                self.mask[: run.steps, s, c] = True
            self.inputs[:step_steps, s, 0, -1] = 1.0
            self.mask[:step_steps, s, -1] = True
        self.omegas = np.logspace(-3, math.log10(math.pi / self.sample_time_s), FREQUENCY_POINTS)
        self.evaluations = 0

    def blocks(self, gains: np.ndarray) -> tuple[tuple, tuple, tuple]:
        """Outer PI, inner PI and feed-forward (eq. 17) blocks of ``[kp1, ki1, kp2, ki2, tau_f]``."""
        kp1, ki1, kp2, ki2, filter_s = gains
        ts, method, lever = self.sample_time_s, self.method, self.lever
        return (
            first_order(kp1, ki1, 1.0, 0.0, ts, method),
            first_order(kp2, ki2, 1.0, 0.0, ts, method),
            first_order(-lever * self.tau, -lever, filter_s, 1.0, ts, method),
        )

    def step(self, gains: np.ndarray, speed_m_s: float, state: np.ndarray, inputs: np.ndarray) -> tuple:
        """One period of the loop (``tuner.model.loop``) on columns of ``state`` (``n x m``) and
        ``inputs`` ``[r, beta_k, beta_k+1]`` (``3 x m``): next state and ``[y, u, rate]``."""
        (
            (outer_pole, outer_gain, outer_through),
            (inner_pole, inner_gain, inner_through),
            (filter_pole, filter_gain, filter_through),
        ) = self.blocks(gains)
        theta, integral, outer, inner, feedforward, *buffer = state
        reference, beta_now, beta_next = inputs
        lateral = self.sensor * (theta + beta_now) + speed_m_s * integral
        error = reference - lateral
        outer_output = outer_gain * outer + outer_through * error
        command = inner_gain * inner + inner_through * outer_output
        command = command + filter_gain * feedforward + filter_through * beta_now
        applied = buffer[0] if buffer else command
        buffer = [*buffer[1:], command] if buffer else []
        decay, hold = self.decay, self.tau * (1 - self.decay)
        theta_next = decay * theta + (1 - decay) * applied / self.lever
        integral_next = integral + hold * theta + (self.sample_time_s - hold) * applied / self.lever
        integral_next = integral_next + self.sample_time_s * (beta_now + beta_next) / 2
        next_state = np.vstack(
            [
                theta_next,
                integral_next,
                -outer_pole * outer + error,
                -inner_pole * inner + outer_output,
                -filter_pole * feedforward + beta_now,
                *buffer,
            ]
        )
        return next_state, np.vstack([lateral, applied, (applied - self.lever * theta) / self.tau])

    def matrices(self, gains: np.ndarray) -> tuple[np.ndarray, ...]:
        """``A, B, C, D`` of ``x+ = A x + B w``, ``out = C x + D w``, stacked over the speeds."""
        n = self.state_size  # the step is linear: stepping identity columns gives the matrices
        zero_inputs = [self.step(gains, v, np.eye(n), np.zeros((3, n))) for v in self.speeds_m_s]
        zero_state = [self.step(gains, v, np.zeros((n, 3)), np.eye(3)) for v in self.speeds_m_s]
        return tuple(
            np.array([pair[i] for pair in pairs])
            for pairs, i in ((zero_inputs, 0), (zero_state, 0), (zero_inputs, 1), (zero_state, 1))
        )

    def frequency(self, gains: np.ndarray) -> tuple[np.ndarray, ...]:
        """``|S|, |C S|, |T_inner|^2, |T_outer|^2`` on the frequency grid, one row a speed."""
        (outer_pole, outer_gain, outer_through), (inner_pole, inner_gain, inner_through), _ = self.blocks(gains)
        ts, tau, lever = self.sample_time_s, self.tau, self.lever
        z = np.exp(1j * self.omegas * ts)
        delay, decay = z ** (-self.delay), self.decay
        angle = ((1 - decay) / lever) / (z - decay)
        integral = (tau * (1 - decay) * angle + (ts - tau * (1 - decay)) / lever) / (z - 1)
        lateral = self.sensor * angle + self.speeds_m_s[:, None] * integral
        outer = outer_through + outer_gain / (z + outer_pole)
        inner = inner_through + inner_gain / (z + inner_pole)
        inner_open = delay * inner * angle
        outer_open = outer * delay * inner * lateral / (1 + inner_open)
        loop = delay * outer * inner * lateral
        inner_closed = np.broadcast_to(inner_open / (1 + inner_open), loop.shape)
        return (
            np.abs(1 / (1 + loop)),
            np.abs(delay * outer * inner / (1 + loop)),
            np.abs(inner_closed) ** 2,
            np.abs(outer_open / (1 + outer_open)) ** 2,
        )

    def bandwidths(self, magnitudes2: np.ndarray) -> np.ndarray:
        """First -3 dB crossing (rad/s) of each row, interpolated in log frequency; Nyquist if none."""
        result = np.full(magnitudes2.shape[0], self.omegas[-1])
        for row, values in enumerate(magnitudes2):
            below = np.nonzero(values < 0.5)[0]
            if below.size:
                i = max(int(below[0]), 1)  # below at the grid's first point: the first point
                fraction = np.clip((values[i - 1] - 0.5) / (values[i - 1] - values[i]), 0.0, 1.0)
                result[row] = self.omegas[i - 1] * (self.omegas[i] / self.omegas[i - 1]) ** fraction
        return result

    def objective(self, log_gains: np.ndarray) -> float:
        """Worst lateral peak (mm) over the grid plus ``PENALTY`` times the summed relative violations."""
        self.evaluations += 1
        gains = np.exp(log_gains)
        a, b, c, d = self.matrices(gains)
        radius = float(np.max(np.abs(np.linalg.eigvals(a))))
        if radius >= 1:
            return 1e5 * radius
        drive = np.einsum("sij,ksjc->ksic", b, self.inputs)
        state, states = np.zeros(drive.shape[1:]), np.empty_like(drive)
        for k in range(drive.shape[0]):
            states[k] = state
            state = a @ state + drive[k]
        outputs = np.einsum("soi,ksic->ksoc", c, states) + np.einsum("soj,ksjc->ksoc", d, self.inputs)
        if not np.all(np.isfinite(outputs)):
            return 1e6
        peaks = 1e3 * np.where(self.mask[:, :, None, :], np.abs(outputs), 0.0).max(axis=0)  # speed x output x column
        step_peak = np.where(self.mask[:, :, -1], outputs[:, :, 0, -1], -np.inf).max(axis=0)
        sensitivity, noise, inner2, outer2 = self.frequency(gains)
        ratio = self.bandwidths(inner2) / self.bandwidths(outer2)
        limits, actuator, (low, high) = self.spec.specs, self.spec.actuator, self.spec.specs.bandwidth_ratio
        pairs = [
            (peaks[:, 0, :-1], limits.lateral_peak_mm),
            (peaks[:, 1, :-1], actuator.stroke_limit_mm),
            (peaks[:, 2, :-1], actuator.stroke_rate_limit_mm_s),
            (ratio, high),
            (100 * np.maximum(step_peak - 1, 0), limits.overshoot_pct),
            (sensitivity.max(axis=1), limits.max_sensitivity),
            (noise.max(axis=1), limits.max_noise_gain),
        ]
        violation = sum(np.maximum(value / limit - 1, 0).sum() for value, limit in pairs)
        violation += np.maximum(1 - ratio / low, 0).sum()
        return float(peaks[:, 0, :-1].max() + PENALTY * violation)


def tuner_run(spec: Spec) -> tuple[dict[str, float], float, int]:
    """:func:`tuner.design.pipeline.tune` as ``tuner tune`` runs it (its starts on 2 processes),
    timed; gains, wall time and IPOPT iterations over all starts."""
    clock = time.perf_counter()
    result = tune(spec)
    return result.gains, time.perf_counter() - clock, result.iterations


def evolution_run(spec: Spec) -> tuple[dict[str, float], float, int, float]:
    """Differential evolution over the log-gains on :class:`NumpyLoop`; gains, time, evaluations, objective."""
    clock = time.perf_counter()
    loop = NumpyLoop(spec)
    bounds = [tuple(np.log(spec.gain_bounds()[key])) for key in loop.keys]

    def report(intermediate_result) -> None:
        if intermediate_result.nit % PROGRESS_EVERY == 0:
            print(
                f"  DE generation {intermediate_result.nit:3d}: best {intermediate_result.fun:10.4g} after "
                f"{intermediate_result.nfev} evaluations, {time.perf_counter() - clock:6.1f} s",
                flush=True,
            )

    # scipy's defaults, as a user would call it: population 15 per dimension, up to 1000
    # generations until the population's spread falls below 1% of its mean, then an
    # L-BFGS-B polish of the best member; one process
    result = differential_evolution(loop.objective, bounds, rng=SEED, callback=report)
    elapsed = time.perf_counter() - clock
    print(f"  DE stopped: {result.message} ({result.nit} generations, best {result.fun:.4g})")
    return dict(zip(loop.keys, np.exp(result.x).tolist(), strict=True)), elapsed, loop.evaluations, float(result.fun)


def main() -> None:
    """Run both tuners, judge both answers with :func:`tuner.model.evaluate.evaluate`, print the table."""
    spec = load_spec(SPEC_PATH)
    print("tuner.design.pipeline.tune (IPOPT) ...", flush=True)
    tuned_gains, tuned_time, iterations = tuner_run(spec)
    print(f"  done in {tuned_time:.1f} s\nscipy differential_evolution ...", flush=True)
    evolved_gains, evolved_time, evolved_count, evolved_objective = evolution_run(spec)
    rows = []
    for name, gains, elapsed, count in (
        ("tuner IPOPT", tuned_gains, tuned_time, iterations),
        ("scipy differential_evolution", evolved_gains, evolved_time, evolved_count),
    ):
        judged = evaluate(spec, gains)
        failing = sorted({k for p in judged.points for k, ok in p.checks.items() if not ok and k != "lateral_target"})
        rows.append((name, elapsed, judged.worst_point.lateral_peak_mm, judged.passed, count, failing, gains))
    header = (
        f"{'method':<30} {'wall s':>8} {'worst lateral mm':>17} {'all specs pass':>15} "
        f"{'iterations':>17} {'speed-up':>9}"
    )
    print("\n" + header + "\n" + "-" * len(header))
    for name, elapsed, lateral, passed, count, _, _ in rows:
        print(
            f"{name:<30} {elapsed:8.1f} {lateral:17.4g} {'yes' if passed else 'no':>15} {count:17d} "
            f"{evolved_time / elapsed:8.1f}x"
        )
    print(
        "-" * len(header) + f"\niterations: IPOPT iterations over the tuner's starts; DE's objective evaluations"
        f" (each a simulation of the whole grid)\nDE: penalised objective {evolved_objective:.4g} on the numpy model"
    )
    for name, *_, failing, gains in rows:
        print(
            f"{name}: gains "
            + ", ".join(f"{k} = {v:.6g}" for k, v in gains.items())
            + (f"; fails per tuner.model.evaluate: {', '.join(failing)}" if failing else "; every spec holds")
        )


if __name__ == "__main__":
    main()

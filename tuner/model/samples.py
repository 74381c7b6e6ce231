"""Samples of many runs of the loop at once, with their exact derivatives.

For fixed gains and plant the closed loop of :mod:`tuner.model.loop` is linear in its
state and input: ``x+ = A x + B w``, ``out = C x + D w`` with ``A``, ``B``, ``C``,
``D`` the loop model's own matrices (:attr:`tuner.model.loop.LoopModel.matrices`, the same
symbolic expression as every figure). So a run is a linear recurrence, and the
derivative of every sample with respect to the log-gains is the recurrence of the
forward sensitivities ``dx+ = A dx + dA x + dB w``. :class:`RunBatch` steps every
run of a problem together, one batched matrix product per period, and returns the
samples the problem asks for (a window of each run's output) and their Jacobian:
one simulation for all three outputs of a run, the sensitivities of every gain in
the same sweep, whatever the number of samples asked.

Runs are sorted by how long they must be simulated (the last sample asked), so at
each period only the runs still going are stepped. A run stops at its last asked
sample; nothing after it costs anything.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from tuner.model.buffers import evaluated
from tuner.model.kernels import compiled_function, simulate_runs
from tuner.model.loop import FREQUENCY_ROWS, LoopModel

__all__ = [
    "Run",
    "Pick",
    "RunBatch",
    "linearised",
    "FrequencyRow",
    "FrequencyBatch",
    "frequency_derivatives",
    "frequency_values",
    "DecayBatch",
]


@dataclass(frozen=True)
class Run:
    """One simulated run: the operating point whose gains it runs (a column of the
    problem's point gains), the loop's ``plant`` input and its ``W`` input (``3 x N``)."""

    point: int
    plant: np.ndarray
    inputs: np.ndarray


@dataclass(frozen=True)
class Pick:
    """Samples of one run's output asked for: ``run`` indexes the batch's runs,
    ``output`` the loop's outputs (0 lateral reading, 1 stroke, 2 stroke rate),
    ``periods`` the sample indices; each sample is returned times ``scale``. With
    ``change``, each sample less the one a period before it (the loop at rest before
    the first): the stroke command's change per period."""

    run: int
    output: int
    periods: np.ndarray
    scale: float
    change: bool = False


@lru_cache(maxsize=16)
def linearised(model: LoopModel) -> ca.Function:
    """``(gains, plant) -> A, B, C, D, dA, dB, dC, dD``: the loop's matrices and their
    derivatives with respect to the gains (``d vec(X) / d gains``, column-major vec)."""
    gains = ca.SX.sym("gains", len(model.gain_keys))
    plant = ca.SX.sym("plant", model.plant.shape[0])
    matrices = model.matrices(gains, plant)
    derivatives = [ca.jacobian(ca.vec(matrix), gains) for matrix in matrices]
    return ca.Function("loop_linearised", [gains, plant], [*matrices, *derivatives])


_SHARE_BYTES = 16 << 20  # a batch's runs are simulated in shares of at most this much output
_INPUTS_HELD = 32 << 20  # a batch holds its runs' inputs laid out for the kernel up to this size


class RunBatch:
    """Every run of a problem, simulated in one sweep (see the module's docstring)."""

    def __init__(self, model: LoopModel, runs: Sequence[Run], picks: Sequence[Pick], point_count: int):
        self.model = model
        self.gain_count = len(model.gain_keys)
        self.point_count = point_count
        self.state_size = model.state_size
        horizon = np.zeros(len(runs), dtype=int)
        for pick in picks:
            if pick.periods.size:
                horizon[pick.run] = max(horizon[pick.run], int(pick.periods.max()) + 1)
        used = [index for index in np.argsort(-horizon, kind="stable") if horizon[index] > 0]
        self.order = used  # batch position -> run index
        position = {run: slot for slot, run in enumerate(used)}
        self.horizons = horizon[used]
        self.length = int(self.horizons[0]) if used else 0
        self.points = np.array([runs[run].point for run in used], dtype=int)
        self.plants = np.column_stack([runs[run].plant for run in used]) if used else np.zeros((6, 0))
        self._run_inputs = [runs[run].inputs for run in used]
        # the runs' inputs as the kernel reads them (R x T x 3): held when small, else laid out
        # a share at a time at each evaluation (a long batch is evaluated once or twice)
        held = len(used) * self.length * 3 * 8 <= _INPUTS_HELD
        self.inputs = self._inputs(0, len(used)) if held else None
        asked = [p for p in picks if p.periods.size]
        # the periods whose outputs are kept (asked, and the one before each asked change): the
        # runs step through every period, only these are stored (a window of each run, not all)
        wanted = np.zeros(self.length, dtype=bool)
        for p in asked:
            wanted[p.periods] = True
            if p.change:
                wanted[np.maximum(p.periods - 1, 0)] = True
        self.kept = None if wanted.all() else np.flatnonzero(wanted)  # None: every period
        slot = np.cumsum(wanted) - 1  # period -> its place among the kept
        self.picks = []
        for p in asked:
            periods = np.asarray(p.periods, dtype=np.int64)
            at = periods if self.kept is None else slot[periods]
            before = slot[np.maximum(periods - 1, 0)] if p.change else at
            self.picks.append((position[p.run], p.output, periods, at, before, p.scale, p.change))
        self.size = sum(pick[2].size for pick in self.picks)
        offsets = np.cumsum([0] + [pick[2].size for pick in self.picks])
        # the picks by run, each with where its samples go: the runs are simulated a share at a time
        self._by_run = sorted((pick[0], int(offsets[i]), pick) for i, pick in enumerate(self.picks))
        self._sparsity: tuple[ca.Sparsity, np.ndarray] | None = None
        self._cache: tuple[bytes, np.ndarray, np.ndarray | None] | None = None
        self._linearised = linearised(model).map(max(len(used), 1))

    def _matrices(self, log_gains: np.ndarray, derivatives: bool):
        """Per run ``A, B, C, D`` (and their derivatives by the log-gains, ``R x g x ...``)."""
        count, n = len(self.order), self.state_size
        gains = np.exp(log_gains.reshape(self.point_count, self.gain_count).T)[:, self.points]
        values = evaluated(self._linearised, gains, self.plants)
        a, b, c, d = values[:4]
        a = a.reshape(n, count, n).transpose(1, 0, 2)
        b = b.reshape(n, count, 3).transpose(1, 0, 2)
        c = c.reshape(3, count, n).transpose(1, 0, 2)
        d = d.reshape(3, count, 3).transpose(1, 0, 2)
        if not derivatives:
            return a, b, c, d, None
        g = self.gain_count

        def by_log_gain(value, rows, cols):  # (rows*cols) x (g*R) -> R x g x rows x cols, times the gain
            blocks = value.reshape(cols, rows, count, g).transpose(2, 3, 1, 0)
            return blocks * gains.T[:, :, None, None]

        da, db = by_log_gain(values[4], n, n), by_log_gain(values[5], n, 3)
        dc, dd = by_log_gain(values[6], 3, n), by_log_gain(values[7], 3, 3)
        return a, b, c, d, (da, db, dc, dd)

    def _inputs(self, first: int, last: int) -> np.ndarray:
        """The inputs of the runs at batch positions ``[first, last)``, ``R x T x 3``."""
        inputs = np.zeros((last - first, self.length, 3))
        for slot, run_inputs in enumerate(self._run_inputs[first:last]):
            width = min(self.length, run_inputs.shape[1])
            inputs[slot, :width] = run_inputs[:, :width].T
        return inputs

    def _shares(self, derivatives: bool) -> list[tuple[int, int]]:
        """The runs' batch positions ``[first, last)`` simulated together: as many as keep
        their outputs within :data:`_SHARE_BYTES` (a long batch's outputs need not all be
        held at once; each run's numbers are the same either way)."""
        kept = self.length if self.kept is None else self.kept.size
        per_run = max(1, kept * 3 * (1 + (self.gain_count if derivatives else 0)) * 8)
        step = max(1, _SHARE_BYTES // per_run)
        count = len(self.order)
        return [(first, min(first + step, count)) for first in range(0, count, step)]

    def _evaluate(self, log_gains: np.ndarray, derivatives: bool) -> tuple[np.ndarray, np.ndarray | None]:
        key = np.asarray(log_gains, float).tobytes()
        if self._cache is not None and self._cache[0] == key and (self._cache[2] is not None or not derivatives):
            return self._cache[1], self._cache[2]
        a, b, c, d, partials = self._matrices(np.asarray(log_gains, float), derivatives)
        g = self.gain_count
        # written in place, pick after pick: no list of copies joined at the end
        values = np.empty(self.size)
        nonzeros = np.empty(self.size * g) if derivatives else None
        picks = iter(self._by_run)
        pending = next(picks, None)
        for first, last in self._shares(derivatives):
            # outputs R x K x 3 x c at the kept periods (c = 1, or 1 + the gains with their derivatives)
            outputs = simulate_runs(
                tuple(m[first:last] for m in (a, b, c, d)),
                None if partials is None else tuple(m[first:last] for m in partials),
                self.inputs[first:last] if self.inputs is not None else self._inputs(first, last),
                self.horizons[first:last],
                self.kept,
            )
            while pending is not None and pending[0] < last:
                _, start, (slot, output, periods, at, before, scale, change) = pending
                samples = outputs[slot - first, at, output]  # periods x columns
                if change:  # less the sample a period before (zero before the first: the loop at rest)
                    samples = samples - np.where((periods > 0)[:, None], outputs[slot - first, before, output], 0.0)
                samples *= scale
                end = start + periods.size
                values[start:end] = samples[:, 0]
                if nonzeros is not None:
                    nonzeros[start * g : end * g] = samples[:, 1:].ravel()
                pending = next(picks, None)
        self._cache = (key, values, nonzeros)
        return values, nonzeros

    @property
    def jacobian_sparsity(self) -> ca.Sparsity:
        """Each sample depends on the log-gains of its run's point only."""
        return self._jacobian_layout()[0]

    def _jacobian_layout(self) -> tuple[ca.Sparsity, np.ndarray]:
        if self._sparsity is None:
            counts = np.array([pick[2].size for pick in self.picks], dtype=int)
            points = np.repeat(self.points[[pick[0] for pick in self.picks]], counts)
            rows = np.repeat(np.arange(self.size), self.gain_count)
            columns = (points[:, None] * self.gain_count + np.arange(self.gain_count)[None, :]).ravel()
            width = self.gain_count * self.point_count
            sparsity = ca.Sparsity.triplet(self.size, width, rows.tolist(), columns.tolist())
            # the non-zeros come sample by sample, the gains inside; CasADi keeps them by column
            self._sparsity = (sparsity, np.lexsort((rows, columns)))
        return self._sparsity

    def values(self, log_gains: np.ndarray) -> np.ndarray:
        """The picked samples at the points' log-gains (``g x P``, flattened column-major)."""
        return self._evaluate(log_gains, False)[0]

    def jacobian(self, log_gains: np.ndarray) -> np.ndarray:
        """Non-zeros of the samples' Jacobian by the log-gains, in :attr:`jacobian_sparsity`."""
        nonzeros = self._evaluate(log_gains, True)[1]
        assert nonzeros is not None  # evaluated with the derivatives
        return nonzeros[self._jacobian_layout()[1]]

    def callback(self, name: str) -> ca.Function:
        """The batch as a CasADi function of the points' log-gains with its exact Jacobian."""
        return _SamplesCallback(name, self)


def _read(buffer) -> np.ndarray:
    """A callback's input: a copy of the doubles CasADi passes (its buffer is reused)."""
    return np.frombuffer(buffer, dtype=np.float64).copy() if len(buffer) else np.zeros(0)


def _write(buffer, values: np.ndarray) -> None:
    """A callback's output, written into CasADi's buffer (the non-zeros, column-major)."""
    if len(buffer):
        np.frombuffer(buffer, dtype=np.float64)[:] = values


class _SamplesJacobian(ca.Callback):
    # batch: a RunBatch, FrequencyBatch or DecayBatch (each has what the callbacks read)
    def __init__(self, name: str, batch: Any, options: dict):
        ca.Callback.__init__(self)
        self.batch = batch
        self.construct(name, options)

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, index: int) -> ca.Sparsity:
        size = self.batch.gain_count * self.batch.point_count if index == 0 else self.batch.size
        return ca.Sparsity.dense(size, 1)

    def get_sparsity_out(self, index: int) -> ca.Sparsity:
        return self.batch.jacobian_sparsity

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arguments, results) -> int:
        _write(results[0], self.batch.jacobian(_read(arguments[0])))
        return 0


class _SamplesCallback(ca.Callback):
    def __init__(self, name: str, batch: Any):
        ca.Callback.__init__(self)
        self.batch = batch
        self._jacobian: ca.Callback | None = None
        self.construct(name, {"enable_fd": False})

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, index: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.batch.gain_count * self.batch.point_count, 1)

    def get_sparsity_out(self, index: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.batch.size, 1)

    # evaluated on CasADi's own buffers (:mod:`tuner.model.buffers` says why)
    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arguments, results) -> int:
        _write(results[0], self.batch.values(_read(arguments[0])))
        return 0

    def has_jacobian(self) -> bool:
        return True

    # the pattern of the Jacobian, so CasADi knows which rows depend on which inputs
    # (without it every row depends on every input: a dense Jacobian, and IPOPT's linear
    # algebra as slow as for a dense problem)
    def has_jac_sparsity(self, output: int, input: int) -> bool:
        return True

    def get_jac_sparsity(self, output: int, input: int, symmetric: bool) -> ca.Sparsity:
        return self.batch.jacobian_sparsity

    def get_jacobian(self, name, inames, onames, options):
        self._jacobian = _SamplesJacobian(name, self.batch, options)
        return self._jacobian


@dataclass(frozen=True)
class FrequencyRow:
    """One row on the unit circle: ``scale * |response|^2 + offset`` of frequency output
    ``output`` of :attr:`tuner.model.loop.LoopModel.frequency` (0 ``|S|^2``, 1 ``|C S|^2``,
    2 ``|T_inner|^2``, 3 ``|T_outer|^2``, 4 ``|S_outer|^2``, 5 ``|S_inner|^2``) at operating
    point ``point``, at ``omega_rad_s``,
    or, with ``bandwidth`` (an index into the problem's log-bandwidths), at
    ``omega_rad_s`` times that bandwidth."""

    point: int
    output: int
    omega_rad_s: float
    scale: float
    offset: float = 0.0
    bandwidth: int | None = None


@lru_cache(maxsize=16)
def frequency_derivatives(model: LoopModel) -> ca.Function:
    """``(gains, plant, omega) -> (responses n x 1, d/dgains n x g, d/domega n x 1)``, ``n`` the
    :data:`~tuner.model.loop.FREQUENCY_ROWS`."""
    gains = ca.SX.sym("gains", len(model.gain_keys))
    plant = ca.SX.sym("plant", model.plant.shape[0])
    omega = ca.SX.sym("omega")
    responses = ca.vertcat(*model.frequency(gains, plant, omega))
    function = ca.Function(
        "loop_frequency_derivatives",
        [gains, plant, omega],
        [responses, ca.jacobian(responses, gains), ca.jacobian(responses, omega)],
    )
    return compiled_function(function)


@lru_cache(maxsize=16)
def frequency_values(model: LoopModel) -> ca.Function:
    """:attr:`tuner.model.loop.LoopModel.frequency` compiled (:func:`tuner.model.kernels.compiled_function`)."""
    return compiled_function(model.frequency)


class FrequencyBatch:
    """Every frequency-domain row of a problem, evaluated in one mapped call with its
    exact Jacobian by the points' log-gains and the log-bandwidths."""

    def __init__(
        self,
        model: LoopModel,
        plants: Sequence[np.ndarray],
        rows: Sequence[FrequencyRow],
        point_count: int,
        bandwidth_count: int,
    ):
        self.model, self.rows = model, list(rows)
        self.gain_count = len(model.gain_keys)
        self.point_count, self.bandwidth_count = point_count, bandwidth_count
        self.size = len(self.rows)
        self.points = np.array([row.point for row in self.rows], dtype=int)
        self.outputs = np.array([row.output for row in self.rows], dtype=int)
        self.omegas = np.array([row.omega_rad_s for row in self.rows], float)
        self.scales = np.array([row.scale for row in self.rows], float)
        self.offsets = np.array([row.offset for row in self.rows], float)
        self.slots = np.array([-1 if row.bandwidth is None else row.bandwidth for row in self.rows], dtype=int)
        self.plants = np.column_stack([plants[p] for p in self.points]) if self.rows else np.zeros((6, 0))
        inputs = self.gain_count * point_count
        rows_index, columns = [], []
        for i, row in enumerate(self.rows):
            rows_index += [i] * self.gain_count
            columns += [row.point * self.gain_count + j for j in range(self.gain_count)]
            if row.bandwidth is not None:
                rows_index.append(i)
                columns.append(inputs + row.bandwidth)
        self.input_size = inputs + bandwidth_count
        self.jacobian_sparsity = ca.Sparsity.triplet(self.size, self.input_size, rows_index, columns)
        self._order = np.lexsort((np.array(rows_index, dtype=int), np.array(columns, dtype=int)))
        self._mapped = frequency_derivatives(model).map(max(self.size, 1))
        self._cache: tuple[bytes, np.ndarray, np.ndarray] | None = None

    def _evaluate(self, arguments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = arguments.tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1], self._cache[2]
        inputs = self.gain_count * self.point_count
        log_gains = arguments[:inputs].reshape(self.point_count, self.gain_count)
        gains = np.exp(log_gains[self.points].T)
        relative = self.slots >= 0
        omegas = self.omegas.copy()
        omegas[relative] *= np.exp(arguments[inputs + self.slots[relative]])
        responses, by_gains, by_omega = evaluated(self._mapped, gains, self.plants, omegas[None, :])
        picked = np.arange(self.size)
        responses = responses[self.outputs, picked]
        by_gains = by_gains.reshape(FREQUENCY_ROWS, self.size, self.gain_count)[self.outputs, picked]  # rows x g
        by_omega = by_omega[self.outputs, picked]
        values = self.scales * responses + self.offsets
        # the non-zeros row by row: the gains' then, for a row at a bandwidth, the bandwidth's
        full = np.empty((self.size, self.gain_count + 1))
        full[:, :-1] = self.scales[:, None] * by_gains * gains.T  # by the log-gains
        full[:, -1] = self.scales * by_omega * omegas  # by the log-bandwidth
        present = np.ones_like(full, dtype=bool)
        present[:, -1] = relative
        flat = full[present]
        self._cache = (key, values, flat[self._order])
        return values, self._cache[2]

    def values(self, arguments: np.ndarray) -> np.ndarray:
        return self._evaluate(np.asarray(arguments, float))[0]

    def jacobian(self, arguments: np.ndarray) -> np.ndarray:
        return self._evaluate(np.asarray(arguments, float))[1]

    def callback(self, name: str) -> ca.Function:
        return _BatchCallback(name, self)


class _BatchCallback(_SamplesCallback):
    """:class:`_SamplesCallback` for any batch with ``input_size``, ``size``, ``values``,
    ``jacobian`` and ``jacobian_sparsity``."""

    def get_sparsity_in(self, index: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.batch.input_size, 1)

    def get_jacobian(self, name, inames, onames, options):
        self._jacobian = _BatchJacobian(name, self.batch, options)
        return self._jacobian


class _BatchJacobian(_SamplesJacobian):
    def get_sparsity_in(self, index: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.batch.input_size if index == 0 else self.batch.size, 1)


class DecayBatch:
    """The slowest closed-loop mode at each point given: ``1 + (|lambda| - radius) / scale``
    for the loop matrix's eigenvalue of largest modulus (at most 1 when every mode decays
    within the point's radius; ``scale`` the distance of the spec's radius from the unit
    circle, so the unit circle itself is one unit of violation), with its derivative by
    the log-gains from the eigenvectors (``d lambda = (V^-1 dA V)_kk``, a simple eigenvalue)."""

    def __init__(
        self,
        model: LoopModel,
        plants: Sequence[np.ndarray],
        points: Sequence[int],
        radii: Sequence[float],
        point_count: int,
        scale: float,
    ):
        self.scale = scale
        self.model = model
        self.gain_count = len(model.gain_keys)
        self.point_count = point_count
        self.points = np.array(points, dtype=int)
        self.radii = np.array(radii, float)
        self.plants = np.column_stack([plants[p] for p in self.points]) if len(points) else np.zeros((6, 0))
        self.size = len(points)
        self.input_size = self.gain_count * point_count
        rows = np.repeat(np.arange(self.size), self.gain_count)
        columns = (self.points[:, None] * self.gain_count + np.arange(self.gain_count)[None, :]).ravel()
        self.jacobian_sparsity = ca.Sparsity.triplet(self.size, self.input_size, rows.tolist(), columns.tolist())
        self._order = np.lexsort((rows, columns))
        self._cache: tuple[bytes, np.ndarray, np.ndarray] | None = None
        self._linearised = linearised(model).map(max(self.size, 1))

    def _evaluate(self, arguments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = arguments.tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1], self._cache[2]
        n, g, count = self.model.state_size, self.gain_count, self.size
        gains = np.exp(arguments.reshape(self.point_count, g)[self.points].T)
        values = evaluated(self._linearised, gains, self.plants)
        a = values[0].reshape(n, count, n).transpose(1, 0, 2)
        da = values[4].reshape(n, n, count, g).transpose(2, 3, 1, 0) * gains.T[:, :, None, None]
        result, nonzeros = np.zeros(count), np.zeros((count, g))
        with np.errstate(all="ignore"):
            if np.all(np.isfinite(a)):  # every point's eigenvalues in one batched call
                eigenvalues, vectors = np.linalg.eig(a)
            else:  # np.linalg.eig refuses a batch with one non-finite matrix: those stay nan
                eigenvalues = np.full((count, n), np.nan, dtype=complex)
                vectors = np.full((count, n, n), np.nan, dtype=complex)
                for finite in np.nonzero(np.all(np.isfinite(a), axis=(1, 2)))[0]:
                    eigenvalues[finite], vectors[finite] = np.linalg.eig(a[finite])
            tops = np.argmax(np.abs(np.nan_to_num(eigenvalues, nan=-np.inf)), axis=1)
            for i in range(count):
                k = int(tops[i])
                top = eigenvalues[i, k]
                result[i] = 1 + (abs(top) - self.radii[i]) / self.scale
                try:
                    left = np.linalg.inv(vectors[i])[k]
                except np.linalg.LinAlgError:
                    continue
                change = np.array([left @ da[i, j] @ vectors[i, :, k] for j in range(g)])
                nonzeros[i] = np.real(np.conj(top) * change) / max(abs(top), 1e-300) / self.scale
        flat = np.nan_to_num(nonzeros.ravel())[self._order]
        self._cache = (key, result, flat)
        return result, flat

    def values(self, arguments: np.ndarray) -> np.ndarray:
        return self._evaluate(np.asarray(arguments, float))[0]

    def jacobian(self, arguments: np.ndarray) -> np.ndarray:
        return self._evaluate(np.asarray(arguments, float))[1]

    def callback(self, name: str) -> ca.Function:
        return _BatchCallback(name, self)

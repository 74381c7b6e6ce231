"""CasADi functions evaluated on numpy arrays without CasADi's matrix types.

Calling a :class:`casadi.Function` from Python converts every numpy input to a ``DM``
and every ``DM`` output back, element by element through Python lists: for the mapped
functions of the NLP's rows (a few thousand frequencies or runs at once) that costs
100 times the evaluation itself (a 40 x 3000 output: 22 ms against 0.2 ms).
:func:`evaluate` runs the function on a :meth:`casadi.Function.buffer` instead: the
inputs copied into arrays it owns, the outputs read from arrays CasADi writes into.
The values are the same numbers, bit for bit: the same compiled evaluation on the
same doubles.

A buffer is made once per function and process (CasADi's work vectors are the
function's own), so the same function must not be evaluated from two threads at once.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["evaluate"]


class _Buffer:
    """One function's inputs and outputs as numpy arrays bound to its FunctionBuffer."""

    def __init__(self, function: ca.Function):
        self.inputs = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self.outputs = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        self.shapes = [function.size_out(i) for i in range(function.n_out())]
        self.input_shapes = [function.size_in(i) for i in range(function.n_in())]
        self.dense_in = [function.sparsity_in(i).is_dense() for i in range(function.n_in())]
        # where each output's non-zeros sit in its dense column-major form (None: dense)
        self.places = [
            None if function.sparsity_out(i).is_dense() else np.array(function.sparsity_out(i).find(), dtype=np.int64)
            for i in range(function.n_out())
        ]
        self.buffer, self.run = function.buffer()
        for index, array in enumerate(self.inputs):
            self.buffer.set_arg(index, memoryview(array))
        for index, array in enumerate(self.outputs):
            self.buffer.set_res(index, memoryview(array))


_BUFFERS: dict[int, tuple[ca.Function, _Buffer]] = {}
_MOST_BUFFERS = 64  # functions kept at once (each holds its work vectors and arrays)


def _column_major(value, shape: tuple[int, int], name: str, index: int) -> np.ndarray:
    """``value`` as the input's non-zeros: column-major, a 1-D array a column, and
    repeated side by side when it has a divisor of the input's columns (a mapped
    function's input given once for every call, as CasADi repeats it)."""
    array = np.asarray(value, dtype=np.float64)
    matrix = array.reshape(-1, 1) if array.ndim < 2 else array
    rows, columns = matrix.shape
    if rows != shape[0] or columns == 0 or shape[1] % columns:
        raise ValueError(f"{name}: input {index} is {rows} x {columns}, expected {shape[0]} x {shape[1]}")
    return np.tile(matrix.ravel(order="F"), shape[1] // columns)


def evaluate(function: ca.Function, *inputs) -> list[np.ndarray]:
    """``function(*inputs)`` as numpy arrays of the outputs' shapes (2-D, as CasADi's),
    each a new dense array (a sparse output's structural zeros are 0). Inputs are
    dense, read as :func:`_column_major` says."""
    entry = _BUFFERS.get(id(function))
    if entry is None or entry[0] is not function:
        if len(_BUFFERS) >= _MOST_BUFFERS:
            _BUFFERS.pop(next(iter(_BUFFERS)))
        entry = _BUFFERS[id(function)] = (function, _Buffer(function))
    buffer = entry[1]
    if len(inputs) != len(buffer.inputs):
        raise TypeError(f"{function.name()}: expected {len(buffer.inputs)} inputs, got {len(inputs)}")
    for index, value in enumerate(inputs):
        if not buffer.dense_in[index]:
            raise ValueError(f"{function.name()}: input {index} is sparse; buffered evaluation needs dense inputs")
        buffer.inputs[index][:] = _column_major(value, buffer.input_shapes[index], function.name(), index)
    buffer.run()
    status = buffer.buffer.ret()
    if status != 0:
        raise RuntimeError(f"{function.name()}: evaluation failed (status {status})")
    results = []
    for array, shape, places in zip(buffer.outputs, buffer.shapes, buffer.places, strict=True):
        if places is None:
            results.append(array.reshape(shape, order="F").copy())
        else:  # structural zeros are zeros, as DM's dense form has them
            dense = np.zeros(shape[0] * shape[1])
            dense[places] = array
            results.append(dense.reshape(shape, order="F"))
    return results

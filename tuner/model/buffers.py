"""CasADi functions evaluated on numpy memory, for the figures' many small evaluations.

A call of a :class:`casadi.Function` converts every argument to a ``DM`` and every
result back; for the figures' functions that costs more than the evaluation itself. A
``FunctionBuffer`` evaluates the same function, with the same operations on the same
numbers, straight from and into numpy arrays.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

__all__ = ["evaluated"]


def evaluated(function: ca.Function, *arguments) -> list[np.ndarray]:
    """The outputs of ``function`` (dense) at ``arguments`` (each of its input's size).

    Evaluated through a CasADi ``FunctionBuffer`` on numpy memory: the same evaluation
    as calling ``function``, without the conversions to and from ``DM``, which cost more
    than the figures' functions themselves (100 us against 1 us for one frequency, 0.8
    ms against 0.15 ms for a run of 1200 periods).
    """
    sizes, shapes = _layout(function)
    buffer, evaluate = function.buffer()
    inputs = [np.asarray(argument, dtype=float).ravel(order="F") for argument in arguments]
    for index, (values, size) in enumerate(zip(inputs, sizes, strict=True)):
        if values.size != size:
            raise ValueError(f"{function.name()} input {index}: expected {size} numbers, got {values.size}")
        buffer.set_arg(index, memoryview(values))
    outputs = [np.zeros(rows * columns) for rows, columns in shapes]
    for index, values in enumerate(outputs):
        buffer.set_res(index, memoryview(values))
    evaluate()
    return [values.reshape(shape, order="F") for values, shape in zip(outputs, shapes, strict=True)]


@lru_cache(maxsize=256)
def _layout(function: ca.Function) -> tuple[tuple[int, ...], tuple[tuple[int, int], ...]]:
    """The sizes of ``function``'s inputs and the shapes of its outputs, which must be
    dense: a buffer holds an output's nonzeros only."""
    for index in range(function.n_out()):
        if not function.sparsity_out(index).is_dense():
            raise ValueError(f"{function.name()} output {index}: expected a dense output")
    sizes = tuple(function.nnz_in(index) for index in range(function.n_in()))
    return sizes, tuple(function.size_out(index) for index in range(function.n_out()))

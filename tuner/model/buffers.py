"""CasADi functions evaluated on numpy memory, for the many small evaluations of the
figures and of the NLP's rows.

A call of a :class:`casadi.Function` converts every argument to a ``DM`` and every
result back, element by element through Python lists; for the loop's functions that
costs more than the evaluation itself (one frequency: 100 us against 1 us; a mapped
40 x 3000 output: 22 ms against 0.2 ms). A ``FunctionBuffer`` evaluates the same
function, with the same operations on the same numbers, straight from and into numpy
arrays: the results are equal to the bit.

A buffer is made per call (7 us), so a function may be evaluated from several threads.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["evaluated"]


def evaluated(function: ca.Function, *arguments) -> list[np.ndarray]:
    """The outputs of ``function`` at ``arguments``, as new dense numpy arrays of the
    outputs' shapes (2-D, as CasADi's; a sparse output's structural zeros are 0).

    Each argument is dense: a number or an array of its input's size, read in
    column-major order as CasADi reads a matrix; an argument of the input's rows and a
    divisor of its columns (a 1-D array is a column) is repeated side by side, as CasADi
    repeats a mapped function's input given once for every call.
    """
    layout = _layout(function)
    if len(arguments) != len(layout.input_shapes):
        raise TypeError(f"{function.name()}: expected {len(layout.input_shapes)} inputs, got {len(arguments)}")
    buffer, evaluate = function.buffer()
    inputs = [
        _column_major(argument, shape, function.name(), index)
        for index, (argument, shape) in enumerate(zip(arguments, layout.input_shapes, strict=True))
    ]
    for index, values in enumerate(inputs):
        buffer.set_arg(index, memoryview(values))  # type: ignore[call-arg, arg-type]  # CasADi's stubs: size is optional
    outputs = [np.zeros(size) for size in layout.output_sizes]
    for index, values in enumerate(outputs):
        buffer.set_res(index, memoryview(values))  # type: ignore[call-arg, arg-type]
    evaluate()
    if buffer.ret() != 0:
        raise RuntimeError(f"{function.name()}: evaluation failed (status {buffer.ret()})")
    results = []
    for values, (rows, columns), places in zip(outputs, layout.output_shapes, layout.places, strict=True):
        if places is not None:  # the buffer holds the non-zeros only: scatter them
            dense = np.zeros(rows * columns)
            dense[places] = values
            values = dense
        results.append(values.reshape((rows, columns), order="F"))
    return results


@dataclass(frozen=True)
class _Layout:
    input_shapes: tuple[tuple[int, int], ...]
    output_shapes: tuple[tuple[int, int], ...]
    output_sizes: tuple[int, ...]  # non-zeros the buffer writes
    places: tuple[np.ndarray | None, ...]  # where a sparse output's non-zeros sit, column-major


_LAYOUTS: weakref.WeakKeyDictionary[ca.Function, _Layout] = weakref.WeakKeyDictionary()


def _layout(function: ca.Function) -> _Layout:
    """What :func:`evaluated` reads of ``function`` once, kept while the function lives
    (a strong cache would keep every NLP's mapped functions, and their work vectors,
    alive): its inputs' shapes (dense ones only) and its outputs' shapes and non-zeros."""
    layout = _LAYOUTS.get(function)
    if layout is None:
        layout = _LAYOUTS[function] = _read_layout(function)
    return layout


def _read_layout(function: ca.Function) -> _Layout:
    for index in range(function.n_in()):
        if not function.sparsity_in(index).is_dense():
            raise ValueError(f"{function.name()} input {index}: expected a dense input")
    places = []
    for index in range(function.n_out()):
        sparsity = function.sparsity_out(index)
        places.append(None if sparsity.is_dense() else np.array(sparsity.find(), dtype=np.int64))
    return _Layout(
        tuple(function.size_in(index) for index in range(function.n_in())),
        tuple(function.size_out(index) for index in range(function.n_out())),
        tuple(function.nnz_out(index) for index in range(function.n_out())),
        tuple(places),
    )


def _column_major(argument, shape: tuple[int, int], name: str, index: int) -> np.ndarray:
    """``argument`` as its input's column-major numbers: as they are when it has as
    many, else repeated side by side when it has the input's rows and a divisor of its
    columns."""
    array = np.asarray(argument, dtype=np.float64)
    if array.size == shape[0] * shape[1]:
        return np.ascontiguousarray(array.ravel(order="F"))
    matrix = array.reshape(-1, 1) if array.ndim < 2 else array
    rows, columns = matrix.shape
    if rows != shape[0] or columns == 0 or shape[1] % columns:
        raise ValueError(f"{name}: input {index} is {rows} x {columns}, expected {shape[0]} x {shape[1]}")
    values = matrix.ravel(order="F")
    return np.tile(values, shape[1] // columns) if columns != shape[1] else np.ascontiguousarray(values)

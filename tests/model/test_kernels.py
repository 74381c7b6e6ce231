"""The runs' kernel (tuner.model.kernels.simulate_runs): the periods it keeps.

The outputs of the periods asked are the very numbers of a simulation that keeps every
period, in C and in numpy, and the two agree with each other.
"""

from __future__ import annotations

import numpy as np
import pytest

from tuner.model import kernels


def _system(seed: int = 0, runs: int = 9, steps: int = 60, n: int = 4, g: int = 2):
    """Stable random runs: ``A`` of spectral radius 0.9, inputs of unit scale, horizons that differ."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(runs, n, n))
    a *= 0.9 / np.max(np.abs(np.linalg.eigvals(a)), axis=1)[:, None, None]
    matrices = (a, rng.normal(size=(runs, n, 3)), rng.normal(size=(runs, 3, n)), rng.normal(size=(runs, 3, 3)))
    derivatives = tuple(rng.normal(size=(runs, g, *m.shape[1:])) for m in matrices)
    inputs = rng.normal(size=(runs, steps, 3))
    horizons = rng.integers(steps // 2, steps + 1, size=runs)
    return matrices, derivatives, inputs, horizons


@pytest.fixture
def fresh_kernel():
    """The kernel looked up afresh in the test, and again after it (the environment restored)."""
    kernels.compiled.cache_clear()
    yield
    kernels.compiled.cache_clear()


@pytest.mark.parametrize("compile_kernel", ["1", "0"])
def test_kept_periods_are_those_of_the_whole_run(monkeypatch, fresh_kernel, compile_kernel):
    monkeypatch.setenv("TUNER_COMPILE", compile_kernel)
    matrices, derivatives, inputs, horizons = _system()
    kept = np.array([0, 3, 4, 17, 31, 32, 58])
    whole = kernels.simulate_runs(matrices, derivatives, inputs, horizons)
    some = kernels.simulate_runs(matrices, derivatives, inputs, horizons, kept)
    assert whole.shape == (9, 60, 3, 3) and some.shape == (9, kept.size, 3, 3)
    assert np.array_equal(some, whole[:, kept])  # the same arithmetic: equal to the bit
    values = kernels.simulate_runs(matrices, None, inputs, horizons, kept)[..., 0]
    if compile_kernel == "1":  # the kernel's sums are the same with or without the sensitivities
        assert np.array_equal(values, whole[:, kept][..., 0])
    else:  # numpy's products of other shapes may round otherwise
        assert np.allclose(values, whole[:, kept][..., 0], rtol=1e-12, atol=1e-12)


def test_the_kernel_and_numpy_agree(fresh_kernel):
    matrices, derivatives, inputs, horizons = _system(seed=1)
    kept = np.arange(0, 60, 7)
    in_c = kernels.simulate_runs(matrices, derivatives, inputs, horizons, kept)
    assert kernels.compiled() is not None  # a C compiler is on this machine
    a, b, c, d = (np.ascontiguousarray(m) for m in matrices)
    slot = np.full(60, -1, dtype=np.int64)
    slot[kept] = np.arange(kept.size)
    in_numpy = kernels._simulate_in_numpy(
        a, b, c, d, *derivatives, inputs, horizons.astype(np.int64), slot, np.zeros_like(in_c)
    )
    # a run past its horizon is left at zero by both
    for run, horizon in enumerate(horizons):
        assert not np.any(in_c[run, kept >= horizon]) and not np.any(in_numpy[run, kept >= horizon])
    assert np.allclose(in_c, in_numpy, rtol=1e-12, atol=1e-12)

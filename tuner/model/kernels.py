"""The runs of :mod:`tuner.model.samples`, simulated by a loop compiled to C once per machine.

Every run the NLP simulates is the linear recurrence of the loop's matrices, ``x+ = A x
+ B w``, ``y = C x + D w``, with its forward sensitivities ``dx+ = A dx + dA x + dB w``
(one per gain). The recurrence is sequential in time, and numpy pays its call overhead
at every period; the same loop in C costs only its arithmetic (about 750 flops a run
and period with five gains). The C source below is compiled once with the system's
C compiler and kept in a cache directory under a name made of its sha256, so later
runs, and other processes, load it without compiling.

Without a C compiler, or with ``TUNER_COMPILE=0`` in the environment, the numpy loop
of :func:`recur` runs instead: the same numbers, more slowly. The figures code never
uses this module, so every optimum is still judged by code the compiler never touched.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

__all__ = ["cache_directory", "compiled", "compiled_function", "simulate_runs"]

_FLAGS = ("-O2", "-fPIC", "-shared")

_SOURCE = r"""
/* Per run r, from x = 0: out[r, slot[k]] = [y; dy/dg_1; ...] with y = C x + D w and
   dy_j = C dx_j + dC_j x + dD_j w; then x = A x + B w, dx_j = A dx_j + dA_j x + dB_j w.
   Row-major doubles: a runs x n x n, b runs x n x 3, c runs x 3 x n, d runs x 3 x 3,
   da runs x g x n x n (and so on), w runs x steps x 3, out runs x kept x 3 x (1 + g).
   A period k with slot[k] < 0 is stepped and not stored (its outputs are not computed);
   periods from horizon[r] on are left as they are. */
#include <stdlib.h>
#include <string.h>

static void affine(long rows, long n, const double *m, const double *v, const double *p,
                   const double *w, double *into)
{
    /* into = m v + p w (m rows x n, p rows x 3) */
    for (long i = 0; i < rows; ++i) {
        double sum = 0.0;
        for (long l = 0; l < n; ++l)
            sum += m[i * n + l] * v[l];
        for (long l = 0; l < 3; ++l)
            sum += p[i * 3 + l] * w[l];
        into[i] = sum;
    }
}

int tuner_runs(long runs, long steps, long kept, long n, long g, const long *horizon, const long *slot,
               const double *a, const double *b, const double *c, const double *d,
               const double *da, const double *db, const double *dc, const double *dd,
               const double *w, double *out)
{
    double *x = calloc((size_t)(4 * n * (1 + g) + 8), sizeof(double));
    if (!x)
        return 1;
    double *next = x + n * (1 + g), *scratch = next + n * (1 + g);
    long width = 3 * (1 + g);
    for (long r = 0; r < runs; ++r) {
        const double *ar = a + r * n * n, *br = b + r * n * 3, *cr = c + r * 3 * n, *dr = d + r * 9;
        memset(x, 0, sizeof(double) * (size_t)(n * (1 + g)));
        for (long k = 0; k < horizon[r] && k < steps; ++k) {
            const double *wk = w + (r * steps + k) * 3;
            double *o = slot[k] >= 0 ? out + (r * kept + slot[k]) * width : NULL;
            if (o) {
                double y[3];
                affine(3, n, cr, x, dr, wk, y);
                for (long i = 0; i < 3; ++i)
                    o[i * (1 + g)] = y[i];
            }
            affine(n, n, ar, x, br, wk, next);
            for (long j = 0; j < g; ++j) {
                const double *dx = x + n * (1 + j);
                const double *daj = da + (r * g + j) * n * n, *dbj = db + (r * g + j) * n * 3;
                const double *dcj = dc + (r * g + j) * 3 * n, *ddj = dd + (r * g + j) * 9;
                if (o) {
                    double part[3];
                    affine(3, n, dcj, x, ddj, wk, part);
                    for (long i = 0; i < 3; ++i) {
                        double sum = part[i];
                        for (long l = 0; l < n; ++l)
                            sum += cr[i * n + l] * dx[l];
                        o[i * (1 + g) + 1 + j] = sum;
                    }
                }
                double *dnext = next + n * (1 + j);
                affine(n, n, daj, x, dbj, wk, scratch);
                for (long i = 0; i < n; ++i) {
                    double sum = scratch[i];
                    for (long l = 0; l < n; ++l)
                        sum += ar[i * n + l] * dx[l];
                    dnext[i] = sum;
                }
            }
            double *swap = x;
            x = next;
            next = swap;
        }
    }
    free(x < next ? x : next);
    return 0;
}
"""


def cache_directory() -> Path:
    """Where the compiled kernel is kept: ``$TUNER_CACHE``, else ``$XDG_CACHE_HOME/tuner``,
    else ``~/.cache/tuner``."""
    if os.environ.get("TUNER_CACHE"):
        return Path(os.environ["TUNER_CACHE"])
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "tuner"


def _compiler() -> str | None:
    if os.environ.get("TUNER_COMPILE", "1") == "0":
        return None
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


@lru_cache(maxsize=1)
def compiled() -> ctypes.CDLL | None:
    """The compiled kernel, or None when it cannot be compiled here."""
    compiler = _compiler()
    if compiler is None:
        return None
    key = hashlib.sha256(" ".join((_SOURCE, compiler, *_FLAGS)).encode()).hexdigest()[:24]
    library = cache_directory() / f"recur-{key}.so"
    if not library.exists():
        # compile beside the target, then rename: a concurrent run never loads half a file
        partial = library.with_suffix(f".{os.getpid()}.tmp")
        try:
            library.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory() as scratch:
                source = Path(scratch, "tuner_recur.c")
                source.write_text(_SOURCE)
                subprocess.run(
                    [compiler, *_FLAGS, str(source), "-o", str(partial)], check=True, capture_output=True, timeout=120
                )
            os.replace(partial, library)
        except (OSError, subprocess.SubprocessError):
            partial.unlink(missing_ok=True)
            return None
    try:
        kernel = ctypes.CDLL(str(library))
    except OSError:
        return None
    pointer = np.ctypeslib.ndpointer
    doubles = pointer(np.float64, flags="C_CONTIGUOUS")
    kernel.tuner_runs.restype = ctypes.c_int
    longs = pointer(np.int64, flags="C_CONTIGUOUS")
    kernel.tuner_runs.argtypes = [ctypes.c_long] * 5 + [longs, longs] + [doubles] * 10
    return kernel


@lru_cache(maxsize=32)
def compiled_function(function: ca.Function) -> ca.Function:
    """``function`` as CasADi-generated C, compiled once per machine and kept in
    :func:`cache_directory` under its code's sha256; ``function`` itself when it cannot
    be compiled here (the same numbers, in CasADi's virtual machine)."""
    compiler = _compiler()
    if compiler is None:
        return function
    with tempfile.TemporaryDirectory() as scratch:
        name = f"{function.name()}.c"
        generator = ca.CodeGenerator(name, {"with_header": False})
        generator.add(function)
        generator.generate(scratch + os.sep)
        code = Path(scratch, name).read_bytes()
        key = hashlib.sha256(code + " ".join((compiler, *_FLAGS, ca.__version__)).encode()).hexdigest()[:24]  # type: ignore[attr-defined]
        library = cache_directory() / f"{function.name()}-{key}.so"
        if not library.exists():
            partial = library.with_suffix(f".{os.getpid()}.tmp")
            try:
                library.parent.mkdir(parents=True, exist_ok=True)
                subprocess.run(
                    [compiler, *_FLAGS, str(Path(scratch, name)), "-o", str(partial)],
                    check=True,
                    capture_output=True,
                    timeout=300,
                )
                os.replace(partial, library)
            except (OSError, subprocess.SubprocessError):
                partial.unlink(missing_ok=True)
                return function
    try:
        return ca.external(function.name(), str(library))
    except RuntimeError:
        return function


def simulate_runs(
    matrices: tuple[np.ndarray, ...],
    derivatives: tuple[np.ndarray, ...] | None,
    inputs: np.ndarray,
    horizon: np.ndarray,
    kept: np.ndarray | None = None,
) -> np.ndarray:
    """Outputs ``R x K x 3 x (1 + g)`` of every run from rest: ``[y, dy/dg_1, ...]`` per
    output, ``y = C x + D w``, ``x+ = A x + B w``, and the forward sensitivities by
    ``derivatives`` ``(dA, dB, dC, dD)``, each ``R x g x rows x cols`` (None: values only).
    ``matrices`` are ``(A, B, C, D)``, ``R x rows x cols``; ``inputs`` ``R x T x 3``.

    ``kept``: the periods whose outputs are returned, increasing (``K`` of them; all ``T``
    by default). The runs step through every period all the same; the outputs of the
    others are neither computed nor stored, so the memory is that of the periods asked."""
    a, b, c, d = (np.ascontiguousarray(m, dtype=np.float64) for m in matrices)
    runs, steps, _ = inputs.shape
    kept = np.arange(steps) if kept is None else np.asarray(kept, dtype=np.int64)
    slot = np.full(steps, -1, dtype=np.int64)
    slot[kept] = np.arange(kept.size)
    n = a.shape[1]
    g = 0 if derivatives is None else derivatives[0].shape[1]
    if derivatives is None:
        derivatives = tuple(np.zeros((runs, 0, *m.shape[1:])) for m in (a, b, c, d))
    da, db, dc, dd = (np.ascontiguousarray(m, dtype=np.float64) for m in derivatives)
    w = np.ascontiguousarray(inputs, dtype=np.float64)
    horizon = np.ascontiguousarray(np.minimum(horizon, steps), dtype=np.int64)
    out = np.zeros((runs, kept.size, 3, 1 + g))
    kernel = compiled()
    if kernel is None:
        return _simulate_in_numpy(a, b, c, d, da, db, dc, dd, w, horizon, slot, out)
    arrays = (a, b, c, d, da, db, dc, dd, w, out)

    def part(first: int, last: int) -> int:  # runs first..last-1; ctypes lets go of the GIL meanwhile
        pieces = [np.ascontiguousarray(array[first:last]) for array in arrays]
        status = kernel.tuner_runs(last - first, steps, kept.size, n, g, horizon[first:last].copy(), slot, *pieces)
        out[first:last] = pieces[-1]
        return status

    threads = _threads()
    if threads > 1 and runs >= 4 * threads:
        bounds = np.linspace(0, runs, threads + 1).astype(int)
        statuses = list(_pool(threads).map(part, bounds[:-1], bounds[1:]))
    else:
        statuses = [part(0, runs)]
    if any(statuses):
        return _simulate_in_numpy(a, b, c, d, da, db, dc, dd, w, horizon, slot, out)
    return out


_POOLS: dict[tuple[int, int], ThreadPoolExecutor] = {}


def _pool(threads: int) -> ThreadPoolExecutor:
    """This process's pool of ``threads`` threads, started once: starting them per batch
    cost 3.6 ms a call, a tenth of the schedule NLP's evaluations. Keyed by the process
    too: a forked child has none of its parent's threads."""
    key = (os.getpid(), threads)
    if key not in _POOLS:
        _POOLS[key] = ThreadPoolExecutor(threads, thread_name_prefix="tuner-runs")
    return _POOLS[key]


def _threads() -> int:
    """Threads a batch of runs is split over: the cores this process may use, at most 4
    (``TUNER_THREADS`` sets it)."""
    if os.environ.get("TUNER_THREADS"):
        return max(1, int(os.environ["TUNER_THREADS"]))
    return max(1, min(4, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1))


def _simulate_in_numpy(a, b, c, d, da, db, dc, dd, w, horizon, slot, out) -> np.ndarray:
    """:func:`simulate_runs` period by period in numpy, every run still going at once."""
    runs, steps = w.shape[:2]
    n, g = a.shape[1], da.shape[1]
    order = np.argsort(-horizon, kind="stable")  # the runs still going are a prefix
    a, b, c, d, da, db, dc, dd, w = (m[order] for m in (a, b, c, d, da, db, dc, dd, w))
    going = np.searchsorted(-horizon[order], -np.arange(steps), side="left")  # runs with horizon > k
    x = np.zeros((runs, n, 1 + g))
    sorted_out = np.zeros_like(out)
    for k in range(steps):
        m = int(going[k])
        if m == 0:
            break
        now, wk = x[:m, :, :1], w[:m, k, :, None]
        s = int(slot[k])
        if s >= 0:
            sorted_out[:m, s] = c[:m] @ x[:m]
            sorted_out[:m, s, :, :1] += d[:m] @ wk
        following = a[:m] @ x[:m]
        following[:, :, :1] += b[:m] @ wk
        if g:
            if s >= 0:
                sorted_out[:m, s, :, 1:] += ((dc[:m] @ now[:, None]) + (dd[:m] @ wk[:, None]))[..., 0].transpose(
                    0, 2, 1
                )
            following[:, :, 1:] += ((da[:m] @ now[:, None]) + (db[:m] @ wk[:, None]))[..., 0].transpose(0, 2, 1)
        x[:m] = following
    out[order] = sorted_out
    return out

"""One executor for every fan-out: local processes by default, Dask distributed on request.

A fan-out hands :meth:`Executor.map_chunks` (or :meth:`Executor.map` /
:meth:`Executor.starmap`) a module-level function and a list of plain-data items.
The items are cut into consecutive chunks, one task each, so a task is a batch of
simulations rather than one; the results come back as one list in the items' order,
whatever order the tasks finished in, so a caller that reduces them (minimum,
verdict) does so in the same order on any executor and gets the same bits.

Where it runs (:class:`ExecutorSettings`; the CLI sets them with :func:`configure`):

- ``scheduler`` (``--scheduler ADDRESS``), else ``scheduler_file``
  (``--scheduler-file FILE``), else the environment variable
  ``DASK_SCHEDULER_ADDRESS``: the tasks go to that Dask distributed cluster through
  ``distributed.Client(...).get_executor()``, the standard ``concurrent.futures``
  interface. :mod:`distributed` is imported only then.
- otherwise: a :class:`~concurrent.futures.ProcessPoolExecutor` of as many processes
  as this process may use CPUs (``workers`` overrides), or the calling process itself
  when that is one or there is one task.

Every task runs with its BLAS on one thread (:func:`_run_chunk`), in this process,
a local pool or a Dask worker alike, so that the thread count cannot move a bit.

Functions and items travel by pickle, so they must be plain data and importable
functions (a Dask worker needs this ``tuner`` on its ``PYTHONPATH``). Never send a
CasADi function: send the spec as a dict (:func:`spec_data`) and build on the worker,
once per worker process, with :func:`worker_cached` (see :func:`spec_from_data`).

The tune's fan-outs submit as they go (a start's restarts are queued while other
starts still run), through :meth:`Executor.submit` and a :meth:`Executor.tracker`::

    with open_executor(share=True) as executor:      # tuner.design.pipeline.tune, once per run
        ...
        with open_executor() as executor:            # tuner.design.starts.run_starts: the same one
            future = executor.submit(run_one_start, spec, scenarios, start)

``share=True`` makes the executor the one every :func:`open_executor` without settings
returns until it closes, so one pool (its processes keep their NLPs) or one Dask
connection serves the whole run. A task that itself opens an executor (a start's
verification, say) runs its fan-outs in its own process: tasks never fan out again.

A rich progress bar with the ETA goes to stderr for every fan-out still running
after a second, when stderr is a terminal and ``progress`` is on (``--json`` turns
it off).
"""

from __future__ import annotations

import functools
import json
import math
import multiprocessing
import os
import sys
import threading
import time
import warnings
from collections.abc import Callable, Hashable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, TypeVar

from tuner.core.errors import TunerError
from tuner.spec.schema import Spec

__all__ = [
    "ExecutorSettings",
    "configure",
    "current_settings",
    "Executor",
    "open_executor",
    "active_executor",
    "default_chunk_size",
    "worker_cached",
    "spec_data",
    "spec_from_data",
    "SCHEDULER_ENVIRONMENT",
]

SCHEDULER_ENVIRONMENT = "DASK_SCHEDULER_ADDRESS"
_SHOW_AFTER_S = 1.0  # a fan-out shorter than this draws no progress bar
_POLL_S = 0.2  # how often the bar is refreshed while tasks run
_TASKS_PER_WORKER = 16  # default chunking: enough tasks for the slow ones to even out
_CONNECT_TIMEOUT_S = 20  # seconds to reach a scheduler before giving up

T = TypeVar("T")
R = TypeVar("R")


@dataclass(frozen=True)
class ExecutorSettings:
    """Where fan-outs run.

    Attributes
    ----------
    scheduler : str, optional
        Address of a Dask scheduler, e.g. ``tcp://10.0.0.5:8786``.
    scheduler_file : Path, optional
        A Dask scheduler file (JSON written by ``dask scheduler --scheduler-file``).
    workers : int, optional
        Local processes; default the CPUs this process may run on. Ignored on Dask.
    progress : bool
        Draw a progress bar on stderr (only when it is a terminal).
    """

    scheduler: str | None = None
    scheduler_file: Path | None = None
    workers: int | None = None
    progress: bool = True

    def dask_target(self) -> tuple[str, str] | None:
        """``("address", ...)`` or ``("scheduler_file", ...)`` for Dask, None for local."""
        if self.scheduler:
            return "address", self.scheduler
        if self.scheduler_file is not None:
            return "scheduler_file", str(self.scheduler_file)
        address = os.environ.get(SCHEDULER_ENVIRONMENT, "").strip()
        return ("address", address) if address else None


_settings = ExecutorSettings()


def configure(**changes: Any) -> ExecutorSettings:
    """Change the process-wide settings :func:`open_executor` uses; returns the new ones."""
    global _settings
    _settings = replace(_settings, **changes)
    return _settings


def current_settings() -> ExecutorSettings:
    """The process-wide settings (see :func:`configure`)."""
    return _settings


def _local_cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def default_chunk_size(items: int, workers: int) -> int:
    """Items per task when the caller gives none: about sixteen tasks per worker."""
    return max(1, math.ceil(items / (_TASKS_PER_WORKER * max(1, workers))))


# -- run on the worker ---------------------------------------------------------------

_BUILT: dict[Hashable, object] = {}
_TASK = threading.local()  # .running: this thread runs a task, so its own fan-outs run here


def _in_task() -> bool:
    return getattr(_TASK, "running", False)


@dataclass(frozen=True)
class _Done:
    """A task's value and the warnings it raised, ``(category, message, filename, line)``:
    they travel back with it (from a Dask worker too) and are raised again in the caller,
    in the items' order, so that ``gains.yaml``'s ``warnings:`` do not depend on the executor."""

    value: Any
    warnings: tuple[tuple[type[Warning], str, str, int], ...]


def _replay(done: _Done) -> Any:
    """``done.value``, after raising its warnings again here."""
    for category, message, filename, line in done.warnings:
        warnings.warn_explicit(message, category, filename, line)
    return done.value


def worker_cached(key: Hashable, build: Callable[[], T]) -> T:
    """``build()`` once per process for ``key``, then the same object.

    Use it in a task function to build CasADi functions (or a validated spec) on the
    worker from plain data: the first task a worker process runs builds, later tasks
    of the same key reuse. Local pool processes and Dask worker processes each keep
    their own.
    """
    if key not in _BUILT:
        _BUILT[key] = build()
    return _BUILT[key]  # type: ignore[return-value]


def spec_data(spec: Spec) -> dict[str, object]:
    """The spec as plain data (JSON types) to send to a worker."""
    return spec.model_dump(mode="json")


def spec_from_data(data: dict[str, object]) -> Spec:
    """The validated spec of :func:`spec_data`, built once per worker process."""
    key = ("spec", json.dumps(data, sort_keys=True))
    return worker_cached(key, lambda: Spec.model_validate(data))


def _run_chunk(function: Callable[[list[T]], list[R]], chunk: list[T]) -> _Done:
    """``function(chunk)`` with the BLAS on one thread, wherever it runs, and its warnings.

    A multithreaded BLAS splits a matrix product by its thread count, and the rows at
    the seams round differently (``tuner.model.track``'s quadrature is such a product: one
    bit of ``beta`` moved between 1 and 2 threads). Local processes inherit 2 threads,
    Dask's nanny starts workers with 1: one thread everywhere gives the same bits.
    """
    from threadpoolctl import threadpool_limits

    outer, _TASK.running = _in_task(), True
    try:
        with threadpool_limits(limits=1, user_api="blas"), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            value = function(chunk)
    finally:
        _TASK.running = outer
    return _Done(value, tuple((w.category, str(w.message), w.filename, w.lineno) for w in caught))


def _call(function: Callable[..., R], arguments: tuple) -> Callable[[list], list[R]]:
    return lambda _: [function(*arguments)]


def _run_call(function: Callable[..., R], arguments: tuple) -> _Done:
    """``function(*arguments)`` as :func:`_run_chunk` runs a chunk: its value is a list of one."""
    return _run_chunk(_call(function, arguments), [None])


def _each(function: Callable[[T], R], chunk: Sequence[T]) -> list[R]:
    return [function(item) for item in chunk]


def _each_star(function: Callable[..., R], chunk: Sequence[tuple]) -> list[R]:
    return [function(*item) for item in chunk]


# -- progress ------------------------------------------------------------------------


class _Progress:
    """A rich bar on stderr, drawn only once the fan-out has run a second; with the ETA."""

    def __init__(self, label: str, total: int, enabled: bool):
        self._label, self._total, self._done = label, total, 0
        self._start = time.monotonic()
        self._bar: Any = None  # a rich Progress (or the command's shared display) once shown
        self._task: Any = None
        self._shared = False
        self._enabled = enabled and not _in_task()

    def grow(self, count: int) -> None:
        """``count`` more items joined the fan-out (submitted as it runs)."""
        self._total += count
        self.refresh()

    def advance(self, count: int) -> None:
        self._done += count
        self.refresh()

    def refresh(self) -> None:
        if not self._enabled or self._total <= 0:
            return
        if self._bar is None and (time.monotonic() - self._start < _SHOW_AFTER_S or not self._open()):
            return
        self._bar.update(self._task, completed=self._done, total=self._total)

    def _open(self) -> bool:
        """Start drawing: as a task of the command's display (:func:`tuner.runtime.display.shared_display`),
        else on a display of its own on stderr, when that is a terminal."""
        from tuner.runtime.display import bar_columns, command_display

        if command_display() is not None:
            self._bar, self._shared = command_display(), True
        else:
            from rich.console import Console
            from rich.progress import Progress

            console = Console(stderr=True)
            if not console.is_terminal:
                self._enabled = False
                return False
            self._bar, self._shared = Progress(*bar_columns(), console=console, transient=True), False
            self._bar.start()
        self._task = self._bar.add_task(self._label, total=self._total)
        return True

    def close(self) -> None:
        if self._bar is not None:
            if self._shared:
                self._bar.remove_task(self._task)
            else:
                self._bar.stop()
            self._bar = None


# -- the executor --------------------------------------------------------------------


class Executor:
    """Runs chunked fan-outs on local processes or a Dask cluster; use as a context manager.

    Parameters
    ----------
    settings : ExecutorSettings, optional
        Default: the process-wide ones (:func:`configure`).
    """

    def __init__(self, settings: ExecutorSettings | None = None):
        self.settings = settings or current_settings()
        self._target = None if _in_task() else self.settings.dask_target()  # a task never fans out again
        self._client: Any = None  # a distributed.Client while connected
        self._pool: Any = None
        self._local_pool: ProcessPoolExecutor | None = None

    # lifecycle
    def __enter__(self) -> Executor:
        if self._target is not None:
            self._connect()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def _connect(self) -> None:
        assert self._target is not None  # called only with a Dask target
        kind, where = self._target
        if kind == "scheduler_file" and not Path(where).is_file():
            raise TunerError(f"--scheduler-file {where}: no such file")
        import distributed  # only a Dask run needs it

        try:
            if kind == "address":
                self._client = distributed.Client(where, timeout=_CONNECT_TIMEOUT_S, set_as_default=False)
            else:
                self._client = distributed.Client(
                    scheduler_file=where, timeout=_CONNECT_TIMEOUT_S, set_as_default=False
                )
        except (OSError, TimeoutError, ValueError) as error:
            raise TunerError(f"Dask scheduler {where}: cannot connect ({error})") from None
        self._pool = self._client.get_executor(pure=False)

    def close(self) -> None:
        """Shut the local pool down, or leave the Dask cluster (it keeps running)."""
        if self._local_pool is not None:
            self._local_pool.shutdown(wait=True, cancel_futures=True)
            self._local_pool = None
        if self._client is not None:
            self._pool.shutdown(wait=False)
            self._client.close()
            self._client, self._pool = None, None

    @property
    def workers(self) -> int:
        """Tasks that can run at once: Dask worker threads, or local processes."""
        if self._client is not None:
            return max(1, sum(self._client.nthreads().values()))
        return max(1, self.settings.workers or _local_cpus())

    @property
    def description(self) -> str:
        """Where the tasks run, in words (for headers and benchmarks)."""
        if self._client is not None:
            return f"Dask scheduler {self._client.scheduler.address} ({self.workers} worker threads)"
        return f"local, {self.workers} process{'es' if self.workers > 1 else ''}"

    # fan-outs
    def map_chunks(
        self,
        function: Callable[[list[T]], list[R]],
        items: Sequence[T],
        chunk_size: int | None = None,
        *,
        label: str = "tasks",
    ) -> list[R]:
        """``function`` on consecutive chunks of ``items``; the results flat, in order.

        Parameters
        ----------
        function : callable
            Module-level (picklable) ``function(chunk) -> list``, one result per item.
        items : sequence
            Plain data; consecutive items share a task.
        chunk_size : int, optional
            Items per task; default :func:`default_chunk_size`.
        label : str
            Name on the progress bar.

        Returns
        -------
        list
            ``function``'s results for every item, in the order of ``items``.
        """
        items = list(items)
        if not items:
            return []
        size = chunk_size or default_chunk_size(len(items), self.workers)
        chunks = [items[start : start + size] for start in range(0, len(items), size)]
        progress = _Progress(label, len(items), self.settings.progress)
        try:
            if self._client is None and (self.workers == 1 or len(chunks) == 1 or _in_task()):
                answers = []
                for chunk in chunks:
                    answers.append(self._checked(_replay(_run_chunk(function, chunk)), chunk))
                    progress.advance(len(chunk))
            else:
                answers = self._run_pool(function, chunks, progress)
        finally:
            progress.close()
        return [result for answer in answers for result in answer]

    def submit(self, function: Callable[..., R], *arguments: object) -> Future:
        """``function(*arguments)`` as one task; its :class:`~concurrent.futures.Future`,
        read with :meth:`value` (while others run) and :meth:`collect` (at the end).

        On one local process, or inside a task, it runs here at once and the future is
        already done; otherwise on the pool or the cluster, so that a caller can submit
        more (a start's restarts) while earlier tasks run. ``function`` and
        ``arguments`` must pickle: a module-level function and plain data.
        """
        if self._client is None and (self.workers == 1 or _in_task()):
            future: Future = Future()
            try:
                future.set_result(_run_call(function, arguments))
            except Exception as error:  # the caller sees it from .result(), as from a pool
                future.set_exception(error)
            return future
        return self._task_pool().submit(_run_call, function, arguments)

    @staticmethod
    def value(future: Future) -> Any:
        """The value of a done task of :meth:`submit` (its warnings wait for :meth:`collect`)."""
        return future.result().value[0]

    @staticmethod
    def collect(futures: Sequence[Future]) -> list:
        """The values of :meth:`submit`'s tasks in the order given, each task's warnings
        raised here in that order (whichever finished first)."""
        return [_replay(future.result())[0] for future in futures]

    def tracker(self, label: str, total: int = 0) -> _Progress:
        """A progress bar for submitted tasks: ``grow(n)`` as tasks join, ``advance(n)``
        as they end, ``close()`` at the end (drawn after a second, as every fan-out's)."""
        return _Progress(label, total, self.settings.progress)

    def map(self, function: Callable[[T], R], items: Sequence[T], chunk_size: int | None = None, **options) -> list[R]:
        """``[function(item) for item in items]``, chunked as :meth:`map_chunks`."""
        return self.map_chunks(functools.partial(_each, function), items, chunk_size, **options)

    def starmap(
        self, function: Callable[..., R], items: Sequence[tuple], chunk_size: int | None = None, **options
    ) -> list[R]:
        """``[function(*item) for item in items]``, chunked as :meth:`map_chunks`."""
        return self.map_chunks(functools.partial(_each_star, function), items, chunk_size, **options)

    @staticmethod
    def _checked(answer: list[R], chunk: list) -> list[R]:
        if len(answer) != len(chunk):
            raise RuntimeError(f"a chunk function returned {len(answer)} results for {len(chunk)} items")
        return answer

    def start(self) -> None:
        """Start the local processes now, not at the first task: after this, the run
        forks no more of them (see :mod:`tuner.runtime.preload`). Nothing for Dask, for
        one process or inside a task, where the tasks run here."""
        if self._client is not None or self.workers == 1 or _in_task():
            return
        self._task_pool().submit(int).result()  # with fork, the first task starts every process

    def _task_pool(self):
        """The Dask executor, or the local pool (started on first use, kept until close:
        its processes keep what they built, see :func:`worker_cached`)."""
        if self._pool is not None:
            return self._pool
        if self._local_pool is None:
            from tuner.runtime.processes import end_with_parent

            # fork (Linux): the children inherit the loaded libraries (CasADi, numpy) at no cost
            context = multiprocessing.get_context("fork") if sys.platform.startswith("linux") else None
            self._local_pool = ProcessPoolExecutor(
                max_workers=self.workers, mp_context=context, initializer=end_with_parent
            )
        return self._local_pool

    def _run_pool(self, function: Callable, chunks: list[list], progress: _Progress) -> list[list]:
        pool = self._task_pool()
        futures: dict[Future, int] = {
            pool.submit(_run_chunk, function, chunk): index for index, chunk in enumerate(chunks)
        }
        answers: list[_Done | None] = [None] * len(chunks)
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, timeout=_POLL_S, return_when=FIRST_COMPLETED)
                for future in done:
                    index = futures[future]
                    answer = answers[index] = future.result()
                    self._checked(answer.value, chunks[index])
                    progress.advance(len(chunks[index]))
                progress.refresh()
        except BaseException:
            for future in pending:
                future.cancel()
            raise
        return [_replay(answer) for answer in answers if answer is not None]  # the warnings in the chunks' order


_SHARED: list[Executor] = []  # the executors opened with share=True, innermost last


def active_executor() -> Executor | None:
    """The innermost executor opened with ``share=True`` whose block is running, if any."""
    return _SHARED[-1] if _SHARED else None


@contextmanager
def open_executor(settings: ExecutorSettings | None = None, *, share: bool = False) -> Iterator[Executor]:
    """An :class:`Executor` of ``settings`` (default the process-wide ones), closed on exit.

    Without ``settings``, inside the block of an executor opened with ``share=True``,
    it is that executor (left open on exit). With ``share=True``, the new executor is
    the one such calls get until its block ends.
    """
    if settings is None and _SHARED and not share:
        yield _SHARED[-1]
        return
    executor = Executor(settings)
    with executor:
        if share:
            _SHARED.append(executor)
        try:
            yield executor
        finally:
            if share:
                _SHARED.remove(executor)

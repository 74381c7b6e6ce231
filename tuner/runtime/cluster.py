"""A throwaway Dask cluster on this machine: ``dask scheduler`` and ``dask worker`` subprocesses.

For the tests and the benchmark (and to try ``--scheduler`` without a cluster): it
starts a scheduler on 127.0.0.1 on a free port (the scheduler picks it and writes it
to its scheduler file, so no port is guessed), then workers of one process and one
thread each with ``PYTHONPATH`` set so they import this ``tuner``, waits until every
worker has joined, and on exit stops every process it started, whatever happened:
SIGTERM to each process group, a wait, SIGKILL to what is left.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

__all__ = ["LocalCluster", "live_processes", "local_cluster", "process_groups_alive"]

_START_TIMEOUT_S = 60.0
_STOP_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class LocalCluster:
    """A running local cluster: the scheduler's address and file, and the processes."""

    address: str
    scheduler_file: Path
    processes: tuple[subprocess.Popen, ...]


def _dask(*arguments: str) -> list[str]:
    return [sys.executable, "-m", "dask", *arguments]


def live_processes() -> Iterator[tuple[int, int, int]]:
    """``(pid, parent pid, process group)`` of every process not a zombie (Linux
    ``/proc``; none where there is no ``/proc``)."""
    with contextlib.suppress(OSError):
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit():
                continue
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z":
                yield int(entry.name), int(fields[1]), int(fields[2])


def process_groups_alive(groups: set[int]) -> list[int]:
    """Process ids (Linux ``/proc``) still in any of the process groups ``groups``."""
    return [pid for pid, _parent, group in live_processes() if group in groups]


def _stop(processes: list[subprocess.Popen]) -> None:
    for process in reversed(processes):  # workers first, then the scheduler
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGTERM)
    deadline = time.monotonic() + _STOP_TIMEOUT_S
    for process in processes:
        with contextlib.suppress(subprocess.TimeoutExpired):
            process.wait(max(0.1, deadline - time.monotonic()))
    for process in processes:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    groups = {process.pid for process in processes}
    deadline = time.monotonic() + _STOP_TIMEOUT_S
    while process_groups_alive(groups) and time.monotonic() < deadline:  # a nanny's child exiting
        time.sleep(0.1)
    for pid in process_groups_alive(groups):
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


def _wait_for_file(path: Path, processes: list[subprocess.Popen]) -> str:
    deadline = time.monotonic() + _START_TIMEOUT_S
    while time.monotonic() < deadline:
        if path.is_file():
            with contextlib.suppress(ValueError):
                return json.loads(path.read_text())["address"]
        if processes[0].poll() is not None:
            raise RuntimeError(f"dask scheduler exited with {processes[0].returncode}")
        time.sleep(0.1)
    raise RuntimeError(f"dask scheduler wrote no {path} within {_START_TIMEOUT_S:g} s")


@contextlib.contextmanager
def local_cluster(directory: Path, workers: int = 2, pythonpath: Path | None = None) -> Iterator[LocalCluster]:
    """A scheduler and ``workers`` single-threaded workers on 127.0.0.1, stopped on exit.

    Parameters
    ----------
    directory : Path
        Where the scheduler file, the workers' scratch space and the logs go.
    workers : int
        ``dask worker`` processes (``--nworkers 1 --nthreads 1`` each).
    pythonpath : Path, optional
        Put on the workers' ``PYTHONPATH`` (default: the directory holding ``tuner``).
    """
    import distributed

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    pythonpath = pythonpath or Path(__file__).resolve().parents[1]
    environment = dict(os.environ, PYTHONPATH=str(pythonpath))
    environment.pop("DASK_SCHEDULER_ADDRESS", None)
    scheduler_file = directory / "scheduler.json"
    scheduler_file.unlink(missing_ok=True)
    processes: list[subprocess.Popen] = []

    def start(name: str, arguments: list[str]) -> None:
        with open(directory / f"{name}.log", "wb") as log:
            processes.append(
                subprocess.Popen(
                    arguments, env=environment, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
                )
            )

    try:
        start(
            "scheduler",
            _dask(
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(scheduler_file),
            ),
        )
        address = _wait_for_file(scheduler_file, processes)
        for index in range(workers):
            start(
                f"worker{index}",
                _dask(
                    "worker",
                    address,
                    "--host",
                    "127.0.0.1",
                    "--nworkers",
                    "1",
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--name",
                    f"worker{index}",
                    "--local-directory",
                    str(directory / "work"),
                ),
            )
        with distributed.Client(address, timeout=_START_TIMEOUT_S, set_as_default=False) as client:
            client.wait_for_workers(workers, timeout=_START_TIMEOUT_S)
        yield LocalCluster(address, scheduler_file, tuple(processes))
    finally:
        _stop(processes)

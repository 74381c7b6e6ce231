"""Worker processes that end with their parent, and library warnings that reach a record.

:func:`end_with_parent` is the ``initializer`` of every process pool: a worker whose
parent dies (SIGKILL included, which no handler in the parent can catch) is sent
SIGKILL by the kernel (Linux ``PR_SET_PDEATHSIG``), or, elsewhere, ends itself when
a watchdog thread sees that its parent has changed. A worker ignores SIGINT: a Ctrl-C
reaches every process of the terminal's group, and the parent alone acts on it
(:mod:`tuner.cli.interrupt`), so no worker prints a traceback.

:func:`recorded_warnings` collects the warnings that numerical libraries emit (cvxpy's
"Solution may be inaccurate", NumPy's RuntimeWarnings) instead of letting them reach
the terminal raw, including those raised in pool workers forked inside the block:
each warning is written as one line to an unlinked file the children inherit.
"""

from __future__ import annotations

import ctypes
import json
import os
import signal
import sys
import tempfile
import threading
import time
import warnings
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

try:
    import fcntl
except ImportError:  # not POSIX: the log is written by this process alone
    fcntl = None  # type: ignore[assignment]

__all__ = ["end_with_parent", "RecordedWarning", "recorded_warnings"]

_PR_SET_PDEATHSIG = 1  # linux/prctl.h
_WATCH_PERIOD_S = 0.2
_forked_by: int | None = None  # in a forked child, the process that forked it


def _before_fork() -> None:
    global _forked_by
    _forked_by = os.getpid()  # runs in the parent; the child inherits the value


os.register_at_fork(before=_before_fork)


def _watch(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(_WATCH_PERIOD_S)
    os._exit(1)


def end_with_parent(parent_pid: int | None = None) -> None:
    """Make this (worker) process end when its parent process does.

    Parameters
    ----------
    parent_pid : int, optional
        The parent's process id; by default the process that forked this one (recorded
        by an ``os.register_at_fork`` hook), or, in a process that was not forked
        after this module was imported, the current parent.
    """
    expected = parent_pid if parent_pid is not None else (_forked_by or os.getppid())
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group: the parent acts on it
    armed = False
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            armed = libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
        except (AttributeError, OSError):
            armed = False
    if os.getppid() != expected:  # the parent died before the signal was armed
        os._exit(1)
    if not armed:
        threading.Thread(target=_watch, args=(expected,), name="end-with-parent", daemon=True).start()


@dataclass(frozen=True)
class RecordedWarning:
    """One distinct warning: its category, message, where it was raised, how often."""

    category: str
    message: str
    source: str
    count: int = 1

    def as_dict(self) -> dict[str, object]:
        return {"category": self.category, "message": self.message, "source": self.source, "count": self.count}

    def __str__(self) -> str:
        times = f" ({self.count} times)" if self.count > 1 else ""
        return f"{self.category}: {self.message} [{self.source}]{times}"


def _source(filename: str, lineno: int) -> str:
    parts = filename.replace(os.sep, "/").split("/")
    if "site-packages" in parts:
        parts = parts[parts.index("site-packages") + 1 :]
    elif "tuner" in parts:
        parts = parts[parts.index("tuner") :]
    return f"{'/'.join(parts[-3:])}:{lineno}"


@contextmanager
def recorded_warnings() -> Iterator[list[RecordedWarning]]:
    """Record every warning raised inside the block, here or in processes forked in it.

    Yields a list that, when the block ends, holds one :class:`RecordedWarning` per
    distinct (category, message, source), in the order first seen. Nothing is printed.
    """
    log = tempfile.TemporaryFile()  # noqa: SIM115 - closed in the finally below; unlinked: nothing is left behind, even on SIGKILL
    descriptor = log.fileno()
    if fcntl is not None:  # appends from forked children land whole, one after another
        fcntl.fcntl(descriptor, fcntl.F_SETFL, fcntl.fcntl(descriptor, fcntl.F_GETFL) | os.O_APPEND)

    def append(message, category, filename, lineno, file=None, line=None) -> None:
        entry = {"category": category.__name__, "message": str(message), "source": _source(filename, lineno)}
        os.write(descriptor, (json.dumps(entry) + "\n").encode("utf-8"))  # one append: whole lines

    found: list[RecordedWarning] = []
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            warnings.showwarning = append
            yield found
    finally:
        size = os.fstat(descriptor).st_size
        text = os.pread(descriptor, size, 0).decode("utf-8", errors="replace")
        log.close()
        entries = [json.loads(line) for line in text.splitlines() if line.strip()]
        counts = Counter((entry["category"], entry["message"], entry["source"]) for entry in entries)
        found.extend(RecordedWarning(*key, count) for key, count in counts.items())

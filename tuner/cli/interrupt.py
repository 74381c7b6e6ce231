"""How a command ends early: Ctrl-C or SIGINT, and a reader that stops reading.

Ctrl-C (SIGINT to the whole foreground process group) and ``kill -INT`` to the main
process alone end the command the same way: one line, ``tuner: interrupted``, on
stderr, and exit code 130 (128 + SIGINT, what a shell reports for a command that
SIGINT ended), with no traceback and nothing from the libraries. The handler
(:func:`install`) does not raise ``KeyboardInterrupt``: unwinding a tune through an
executor waits for its pool's running tasks (seconds of IPOPT each), and CasADi, whose
solvers poll for signals, reports the interrupt as a solver warning. It flushes what
the command printed so far, kills the process's children (the pool's workers, a C
compiler) and leaves with ``os._exit``. A results directory is safe at any instant of
that (:mod:`tuner.core.atomic`: the staging directory left behind belongs to a dead
process and the next run to that target removes it). The pool's workers ignore SIGINT
(:func:`tuner.runtime.processes.end_with_parent`): the Ctrl-C they receive with the
group is their parent's to act on, and they end with it.

A broken pipe (``tuner analyze --json | head -c 10``: the reader exits, the next write
fails with EPIPE) ends quietly with exit code 141 (128 + SIGPIPE, what a shell reports
for a C program the pipe ended) and nothing on stderr (:func:`quiet_broken_pipe`).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys

from tuner.runtime.cluster import live_processes

__all__ = ["INTERRUPTED_EXIT", "BROKEN_PIPE_EXIT", "install", "quiet_broken_pipe"]

INTERRUPTED_EXIT = 128 + signal.SIGINT  # 130
BROKEN_PIPE_EXIT = 128 + signal.SIGPIPE  # 141
_SHOW_CURSOR = b"\x1b[?25h"  # a live display hides it while it draws

_installed_by: int | None = None  # the process that installed the handler


def _children() -> list[int]:
    """Process ids whose parent is this process (Linux ``/proc``; none elsewhere)."""
    me = os.getpid()
    return [pid for pid, parent, _group in live_processes() if parent == me]


def _interrupted(signum: int, frame: object) -> None:
    if os.getpid() != _installed_by:  # a worker forked before its initializer ignored SIGINT
        os._exit(INTERRUPTED_EXIT)
    for stream in (sys.stdout, sys.stderr):  # what the command printed so far reaches its reader
        with contextlib.suppress(Exception):
            stream.flush()
    for pid in _children():
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
    with contextlib.suppress(OSError):
        if os.isatty(2):
            os.write(2, b"\r\x1b[2K" + _SHOW_CURSOR)  # the live display's line, and the cursor back
        if os.isatty(1) and not os.isatty(2):
            os.write(1, _SHOW_CURSOR)
        os.write(2, b"tuner: interrupted\n")
    os._exit(INTERRUPTED_EXIT)


def install() -> None:
    """End the command on SIGINT as the module says (call once, in the main thread of the
    process that runs the command)."""
    global _installed_by
    _installed_by = os.getpid()
    signal.signal(signal.SIGINT, _interrupted)


def quiet_broken_pipe() -> int:
    """After a ``BrokenPipeError`` on stdout: point stdout at ``/dev/null`` (so the
    interpreter's last flush at exit fails no more) and return :data:`BROKEN_PIPE_EXIT`."""
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    return BROKEN_PIPE_EXIT

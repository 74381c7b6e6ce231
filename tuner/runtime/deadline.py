"""The wall-clock budget of a command (``solver.time_limit_s``): one deadline for every stage.

``tuner tune`` opens the budget once (:func:`time_budget`) and everything it does counts
against it: the design, its verification, the verdict, the files and the report. The
design's searches end earlier than the command: :func:`reserve` holds back the seconds
the work after them needs (the verification that decides the verdict, which is never
skipped, and the files), so inside its block :func:`deadline`, :func:`remaining_s` and
:func:`expired` speak of the searches' own deadline. Every IPOPT run gets what is left
of it as its ``max_wall_time`` and every stage checks :func:`expired` before it starts,
so a run that hits the bound ends with the best verified design found so far and names
the stage that stopped (:class:`tuner.design.result.Outcome` ``time_limit``). The
command's own deadline is :func:`command_remaining_s`'s.

The parts of a command that the verdict does not need (the sensitivities, the report's
figures) run through :func:`call_within`: in a child process given what is left of the
command's budget, ended when it runs out, so they cannot carry the command past it.

Deadlines are ``time.time()`` instants, so they travel to worker processes and Dask
workers as plain numbers.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

__all__ = [
    "time_budget",
    "reserve",
    "reserved_s",
    "deadline",
    "remaining_s",
    "expired",
    "command_remaining_s",
    "call_within",
]

_DEADLINE: float | None = None  # the command's
_RESERVED: float = 0.0  # seconds before it that the searches leave to the work after them


@contextmanager
def time_budget(seconds: float) -> Iterator[float]:
    """Hold a deadline ``seconds`` from now for the ``with`` block, unless one is held
    already (an outer budget bounds everything inside it); yields the deadline."""
    global _DEADLINE
    if _DEADLINE is not None:
        yield _DEADLINE
        return
    _DEADLINE = time.time() + seconds
    try:
        yield _DEADLINE
    finally:
        _DEADLINE = None


@contextmanager
def reserve(seconds: float) -> Iterator[None]:
    """Within the block, the searches' deadline is ``seconds`` before the command's (at
    least what an outer block reserves): the time the work after them is left."""
    global _RESERVED
    before = _RESERVED
    _RESERVED = max(before, seconds)
    try:
        yield
    finally:
        _RESERVED = before


def reserved_s() -> float:
    """The seconds the searches leave before the command's deadline (0 outside :func:`reserve`)."""
    return _RESERVED


def deadline() -> float | None:
    """The searches' deadline (``time.time()`` seconds): the command's less what
    :func:`reserve` holds back; None without a budget."""
    return None if _DEADLINE is None else _DEADLINE - _RESERVED


def remaining_s(until: float | None = None) -> float:
    """Seconds left before ``until`` (the searches' deadline by default; inf without one)."""
    until = deadline() if until is None else until
    return math.inf if until is None else until - time.time()


def expired(until: float | None = None) -> bool:
    """Whether the deadline (``until``, or the searches') has passed."""
    return remaining_s(until) <= 0


def command_remaining_s() -> float:
    """Seconds left of the command's whole budget (inf without one)."""
    return math.inf if _DEADLINE is None else _DEADLINE - time.time()


def _child(function: Callable[..., Any], arguments: tuple, sender) -> None:
    from tuner.runtime.processes import end_with_parent

    end_with_parent()
    try:
        sender.send((True, function(*arguments)))
    except BaseException as error:  # the parent re-raises it
        sender.send((False, error))
    finally:
        sender.close()
        os._exit(0)  # no exit handlers of the parent's (its executor, its display) run here


def call_within(seconds: float, function: Callable[..., Any], *arguments: Any) -> tuple[bool, Any]:
    """``function(*arguments)`` given at most ``seconds`` of wall time: ``(True, value)``, or
    ``(False, None)`` when the time ran out first (or ``seconds`` is not positive).

    On Linux it runs in a forked child, which inherits the loaded libraries at no cost
    and is sent SIGKILL when the time runs out; its value comes back pickled, and an
    exception it raises is raised here. Elsewhere (no fork) it runs here when time is
    left, unbounded."""
    if seconds <= 0:
        return False, None
    if not sys.platform.startswith("linux"):
        return True, function(*arguments)
    context = multiprocessing.get_context("fork")
    receiver, sender = context.Pipe(duplex=False)
    # not a daemon: the child may start processes of its own (the sensitivities' executor); it is
    # joined below, killed first when the time ran out
    process = context.Process(target=_child, args=(function, arguments, sender), daemon=False)
    process.start()
    sender.close()
    try:
        if not receiver.poll(seconds):
            return False, None
        try:
            finished, value = receiver.recv()
        except EOFError:  # the child died without an answer (killed from outside)
            return False, None
    finally:
        if process.is_alive() and process.pid is not None:
            os.kill(process.pid, signal.SIGKILL)
        process.join()
        receiver.close()
    if not finished:
        raise value
    return True, value

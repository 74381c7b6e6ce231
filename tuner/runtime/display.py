"""The live display of a long command: a status line with the stage (k of n) and the
elapsed time against the command's time budget, and a bar with the ETA for each fan-out
running under it (:mod:`tuner.runtime.executor` draws them into it). Off a terminal, one
line per stage instead, and one more whenever :data:`HEARTBEAT_S` pass without one (a
CI log of a long tune is never silent for long).

A terminal shows one live display at a time, so a command that shows a status line
(``tuner tune``) shares it (:func:`shared_display`) and the executor draws into it
instead of letting each fan-out start its own. Off a terminal rich draws nothing: the
stage lines are plain lines on the command's console.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.spinner import Spinner

__all__ = [
    "StagePlan",
    "HEARTBEAT_S",
    "StatusDisplay",
    "status_display",
    "bar_columns",
    "clock",
    "progress_line",
    "shared_display",
    "command_display",
]


def bar_columns(indent: str = "") -> tuple:
    """The columns of a fan-out's bar: its name, the bar, done of total, elapsed, ETA."""
    return (
        TextColumn(indent + "{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
    )


HEARTBEAT_S = 30.0
"""Off a terminal, the longest a stage goes without a progress line (s)."""

_DISPLAY: list = []  # the rich Progress a command shows, when it has one (see shared_display)


@contextmanager
def shared_display(display) -> Iterator[None]:
    """Draw every fan-out's bar as a task of ``display`` (a started ``rich.progress.Progress``)
    while the block runs, instead of a display of its own: a command that already shows
    a live display (``tuner tune``'s status line) can have only one."""
    _DISPLAY.append(display)
    try:
        yield
    finally:
        _DISPLAY.remove(display)


def command_display():
    """The display of the running command (:func:`shared_display`), or None when it has none."""
    return _DISPLAY[-1] if _DISPLAY else None


def clock(seconds: float) -> str:
    """``m:ss`` (``h:mm:ss`` past an hour) of a duration in seconds."""
    whole = max(0, int(seconds))
    hours, rest = divmod(whole, 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}" if hours else f"{rest // 60}:{rest % 60:02d}"


class StagePlan:
    """The stages a command expects to run, and where it is: stage k of n.

    Parameters
    ----------
    planned : sequence of str or tuple of str
        The stages in order; a tuple is one stage under any of its names (the
        sensitivities of a met tune, or the diagnosis of one that is not).

    A stage entered that is still ahead in the plan moves there (those skipped are
    dropped: a tune whose verdict needs neither sensitivities nor diagnosis); one that
    is not (a stage run again, a stage the plan did not foresee) counts as one more.
    So k never goes back, and n grows only by the stages actually added.
    """

    def __init__(self, planned: Sequence[str | tuple[str, ...]]):
        self._planned = [(entry,) if isinstance(entry, str) else tuple(entry) for entry in planned]
        self._position = -1  # the planned stage reached
        self.number = 0  # k, stages entered so far
        self.name: str | None = None

    @property
    def total(self) -> int:
        """n: the stages entered and those still ahead in the plan."""
        return self.number + len(self._planned) - 1 - self._position

    def enter(self, name: str) -> bool:
        """Enter stage ``name``; False when it is the current stage already."""
        if name == self.name:
            return False
        ahead = [index for index in range(self._position + 1, len(self._planned)) if name in self._planned[index]]
        if ahead:
            self._position = ahead[0]
        self.number += 1
        self.name = name
        return True


def progress_line(plan: StagePlan | None, elapsed_s: float, budget_s: float | None) -> str:
    """``stage 2 of 5 (the schedule), 0:41 of the 5:00 budget``: where a command is, the
    seconds since it started and its time budget (s)."""
    parts = []
    if plan is not None and plan.name is not None:
        parts.append(f"stage {plan.number} of {plan.total} ({plan.name})")
    budget = f" of the {clock(budget_s)} budget" if budget_s is not None else ""
    return ", ".join([*parts, f"{clock(elapsed_s)}{budget}"])


class StatusDisplay(Progress):
    """A spinner with the stage (k of n), the elapsed time against the budget and a message
    (:meth:`show`) above the bars of the running fan-outs; off a terminal, one line per
    stage (:meth:`stage`) on the console instead, so that a log is never silent for a
    whole stage.

    Parameters
    ----------
    console : Console
        Where it draws (a terminal) or prints the stage lines (anything else).
    message : str
        The first status message.
    stages : StagePlan, optional
        The command's stages; without it the line shows the message alone.
    budget_s : float, optional
        The command's time limit (s), shown as ``elapsed of budget``.
    """

    def __init__(
        self,
        console: Console,
        message: str,
        stages: StagePlan | None = None,
        budget_s: float | None = None,
        heartbeat_s: float = HEARTBEAT_S,
    ):
        self._spinner = Spinner("dots", message)
        self._message, self._plan, self._budget_s = message, stages, budget_s
        self._fraction: float | None = None
        self._started = time.monotonic()
        self._lines = not console.is_terminal
        self._heartbeat_s = heartbeat_s
        self._last_line = self._started
        self._line_lock = threading.Lock()  # rich.progress.Progress has a _lock of its own
        self._stopped = threading.Event()
        self._beat: threading.Thread | None = None
        # off a terminal nothing is drawn (rich would still end the display with a newline)
        super().__init__(*bar_columns("  "), console=console, transient=True, disable=not console.is_terminal)

    def start(self) -> None:
        super().start()
        if self._lines and self._beat is None:
            self._beat = threading.Thread(target=self._heartbeat, name="tuner-heartbeat", daemon=True)
            self._beat.start()

    def stop(self) -> None:
        self._stopped.set()
        if self._beat is not None:
            self._beat.join()
            self._beat = None
        super().stop()

    def _heartbeat(self) -> None:
        """Off a terminal: the stage line with the message, whenever ``heartbeat_s`` passed
        without a line, so a log is never silent for long within a stage."""
        while not self._stopped.wait(min(1.0, self._heartbeat_s / 4)):
            with self._line_lock:
                if time.monotonic() - self._last_line >= self._heartbeat_s:
                    try:
                        self._print_line(f"{self._where()}: {self._message}")
                    except (BrokenPipeError, OSError):  # the reader left: the command's next line says so
                        return

    def _print_line(self, text: str) -> None:
        # one line of the log whatever its width: a reader (or a comparison) takes a
        # progress line as a whole line
        self.console.print(text, markup=False, highlight=False, soft_wrap=True)
        self._last_line = time.monotonic()

    def elapsed_s(self) -> float:
        """Seconds since the display started."""
        return time.monotonic() - self._started

    def _where(self) -> str:
        where = progress_line(self._plan, self.elapsed_s(), self._budget_s)
        return where if self._fraction is None else f"{where}, {100 * self._fraction:.0f}% of the stage"

    def stage(self, name: str, message: str | None = None, fraction: float | None = None) -> None:
        """Enter stage ``name`` of the plan (and show ``message``, and ``fraction``, how
        much of the stage is done, 0 to 1, when known); off a terminal, print the stage's
        line when it is a new one."""
        with self._line_lock:
            entered = self._plan is not None and self._plan.enter(name)
            if entered or fraction is not None:
                self._fraction = fraction
            if entered and self._lines:
                self._print_line(self._where())
            if message is not None:
                self.show(message)

    def current_stage(self) -> str | None:
        """The stage running, if the plan has entered one."""
        return self._plan.name if self._plan is not None else None

    def show(self, message: str) -> None:
        """Set the status message."""
        self._message = message

    def get_renderables(self):
        self._spinner.update(text=f"{self._where()}: {self._message}")
        yield self._spinner
        if self.tasks:
            yield self.make_tasks_table(self.tasks)


@contextmanager
def status_display(
    console: Console,
    message: str,
    stages: StagePlan | None = None,
    budget_s: float | None = None,
    heartbeat_s: float = HEARTBEAT_S,
) -> Iterator[StatusDisplay]:
    """:class:`StatusDisplay` running on ``console``, the executor's fan-outs drawn in it."""
    with StatusDisplay(console, message, stages, budget_s, heartbeat_s) as display, shared_display(display):
        yield display

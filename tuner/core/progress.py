"""Progress of a long run as structured events: the stage, how far it is, what it does.

A stage of the design or the check reports :class:`Progress` events to the callback
its caller hands it; whoever called draws them (``tuner tune``'s status line, a
notebook's print, a log). Nothing here prints.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["Progress", "ProgressCallback", "Say", "quiet", "saying"]


@dataclass(frozen=True)
class Progress:
    """One progress event.

    Parameters
    ----------
    stage : str
        The stage running, in words (``"the schedule"``, ``"the diagnosis"``): one of
        the stages its command announces (``tuner.api.tune_stages``).
    message : str
        What the stage does now, one line.
    fraction : float, optional
        How much of the stage is done, from 0 to 1, where the stage can tell; None where
        it cannot (an IPOPT run does not know its iterations ahead).
    """

    stage: str
    message: str
    fraction: float | None = None

    def __post_init__(self) -> None:
        if self.fraction is not None and not 0.0 <= self.fraction <= 1.0:
            raise ValueError(f"fraction: expected a number from 0 to 1, got {self.fraction!r}")


ProgressCallback = Callable[[Progress], None]
"""What a run reports its events to."""

Say = Callable[..., None]
"""``say(message, fraction=None)``: an event of the stage the callable was made for (:func:`saying`)."""


def quiet(event: Progress) -> None:
    """A callback that drops every event."""


def saying(progress: ProgressCallback | None, stage: str) -> Say:
    """``say(message, fraction=None)`` reporting :class:`Progress` events of ``stage`` to
    ``progress`` (nothing when ``progress`` is None)."""
    report = progress or quiet

    def say(message: str, fraction: float | None = None) -> None:
        report(Progress(stage, message, fraction))

    return say

"""The library's log records on the terminal.

Library modules report what they did through :mod:`logging` (``tuner.*`` loggers) and
never print; the command line shows those records as its own lines: INFO on stdout,
WARNING and above on stderr, the message alone. The streams are looked up when a
record is written, so a caller that redirects ``sys.stdout`` (a test running
:func:`tuner.cli.app.main` in its own process) gets the lines too, and a closed pipe
raises in the command as a ``print`` would (:func:`tuner.cli.interrupt.quiet_broken_pipe`).
"""

from __future__ import annotations

import logging
import sys

__all__ = ["show_library_logs"]


class _TerminalHandler(logging.Handler):
    """INFO and below to ``sys.stdout``, WARNING and above to ``sys.stderr``."""

    def emit(self, record: logging.LogRecord) -> None:
        stream = sys.stderr if record.levelno >= logging.WARNING else sys.stdout
        stream.write(self.format(record) + "\n")  # errors propagate, as print's would


_HANDLER = _TerminalHandler()
_HANDLER.setFormatter(logging.Formatter("%(message)s"))


def show_library_logs() -> None:
    """Show the ``tuner`` loggers' records of INFO and above on the terminal (once per process)."""
    logger = logging.getLogger("tuner")
    if _HANDLER not in logger.handlers:
        logger.addHandler(_HANDLER)
    logger.setLevel(logging.INFO)
    logger.propagate = False

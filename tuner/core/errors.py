"""The errors ``tuner`` raises for input it cannot use.

Each message names the field (or file) at fault, what was expected and what came.
Only the command-line interface turns these into exit codes.
A spec with several faults raises one :class:`SpecError` holding a line for each.
"""

__all__ = ["TunerError", "SpecError", "GainsError", "StaleResultError", "OutputError"]


class TunerError(ValueError):
    """Base of every input error: the CLI prints each of its :attr:`lines` on a line of its
    own and exits with 2.

    Parameters
    ----------
    *lines : str
        One message per fault (a spec with three bad fields gives three); the error's text
        is them joined by newlines.
    """

    def __init__(self, *lines: str):
        super().__init__("\n".join(str(line) for line in lines))
        self.lines = tuple(str(line) for line in lines)


class SpecError(TunerError):
    """A spec file is missing, unreadable, or holds a field that is not valid."""


class GainsError(TunerError):
    """A gains file is missing, unreadable, or does not fit the spec's controller."""


class StaleResultError(TunerError):
    """A results directory was tuned from a spec whose bytes have changed since."""


class OutputError(TunerError):
    """An output path cannot be used or written (a file where a directory goes, no room, no permission)."""

"""CLI: argument parsing and the commands; the only place that wires stages together.

Takes the command line. Gives an exit code: 0 done, 1 a spec not met, 2 bad input
(:mod:`~tuner.cli.app`, the parser and the small commands; how a command ends early,
:mod:`~tuner.cli.interrupt`), with a module for each command that joins several stages
or holds more than a few lines: ``init`` (:mod:`~tuner.cli.init`), ``tune``
(:mod:`~tuner.cli.tune`), ``check`` (:mod:`~tuner.cli.check`), ``route``
(:mod:`~tuner.cli.route`), ``report`` (:mod:`~tuner.cli.report`).

May import: every stage.
"""

from tuner.cli.app import main

__all__ = ["main"]

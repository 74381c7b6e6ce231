"""CLI: argument parsing; each command calls the Python API (:mod:`tuner.api`) and draws what it returns.

Takes the command line. Gives an exit code: 0 done, 1 a spec not met, 2 bad input
(:mod:`~tuner.cli.app`, the parser and the small commands; how a command ends early,
:mod:`~tuner.cli.interrupt`), with a module for each command that draws more than a few
lines: ``init`` (:mod:`~tuner.cli.init`), ``tune`` (:mod:`~tuner.cli.tune`), ``check``
(:mod:`~tuner.cli.check`), ``route`` (:mod:`~tuner.cli.route`), ``report``
(:mod:`~tuner.cli.report`), ``export`` (:mod:`~tuner.cli.export`). The verdicts are the
API's, never decided here.

May import: core, spec, results, runtime and the API; never model, design, check or report.
"""

from tuner.cli.app import main

__all__ = ["main"]

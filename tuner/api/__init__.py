"""The Python API: everything the command line does, with the same verdicts.

::

    import tuner

    spec = tuner.load_spec("tram.yaml")
    design = tuner.tune(spec, out="results/tram")   # Design: gains, verdict, figures, reasons
    outcome = tuner.check(spec, "results/tram")     # CheckOutcome: passed, models, findings
    exported = tuner.export("results/tram")         # ExportOutcome: written, or refused and why

``tuner tune``, ``tuner check``, ``tuner analyze`` and ``tuner export`` parse their
arguments, call these functions and draw what they return; the verdicts ("met",
"passed", verified or not) are decided here and nowhere else. Progress comes as
:class:`~tuner.core.progress.Progress` events (stage, fraction, message) to the
``progress`` callback. docs/api.md has a runnable example of each.

May import: every stage.
"""

from tuner.api.analyze import Analysis, analyze
from tuner.api.check import CheckOutcome, check, check_stages
from tuner.api.export import ExportOutcome, export
from tuner.api.specs import load_spec
from tuner.api.tune import Design, tune, tune_stages
from tuner.core.progress import Progress

__all__ = [
    "Analysis",
    "CheckOutcome",
    "Design",
    "ExportOutcome",
    "Progress",
    "analyze",
    "check",
    "check_stages",
    "export",
    "load_spec",
    "tune",
    "tune_stages",
]

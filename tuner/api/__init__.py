"""The Python API: everything the command line does, with the same verdicts.

::

    import tuner

    spec = tuner.load_spec("tram.yaml")
    design = tuner.tune(spec, out="results/tram")   # Design: gains, verdict, figures, reasons
    outcome = tuner.gate(spec, "results/tram")     # CheckOutcome: passed, models, findings
    exported = tuner.export("results/tram")         # ExportOutcome: written, or refused and why

``tuner tune``, ``tuner check``, ``tuner analyze``, ``tuner export``, ``tuner report``
and ``tuner route`` parse their arguments, call these functions (each from its module
here, so a command loads only what it needs) and draw what they return; the verdicts ("met",
"passed", verified or not) are decided here and nowhere else. Progress comes as
:class:`~tuner.core.progress.Progress` events (stage, fraction, message) to the
``progress`` callback. docs/api.md has a runnable example of each.

May import: every stage.
"""

from tuner.api.analysis import Analysis, analyze
from tuner.api.checking import CheckOutcome, check, check_stages
from tuner.api.exporting import ExportOutcome, export
from tuner.api.reporting import ReportOutcome, RouteOutcome, report, route
from tuner.api.specs import load_spec
from tuner.api.tuning import Design, tune, tune_stages
from tuner.core.progress import Progress

__all__ = [
    "Analysis",
    "CheckOutcome",
    "Design",
    "ExportOutcome",
    "Progress",
    "ReportOutcome",
    "RouteOutcome",
    "analyze",
    "check",
    "check_stages",
    "export",
    "load_spec",
    "report",
    "route",
    "tune",
    "tune_stages",
]

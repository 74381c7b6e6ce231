"""The Python API: everything the command line does, with the same verdicts.

::

    import tuner

    spec = tuner.load_spec("tram.yaml")
    design = tuner.tune(spec, out="results/tram")   # Design: gains, verdict, figures, reasons
    outcome = tuner.check(spec, "results/tram")    # CheckOutcome: passed, models, findings
    exported = tuner.export("results/tram")         # ExportOutcome: written, or refused and why

``tuner tune``, ``tuner check``, ``tuner analyze``, ``tuner export``, ``tuner report``
and ``tuner route`` parse their arguments, call these functions (each from its module
here, so a command loads only what it needs) and draw what they return; the verdicts ("met",
"passed", verified or not) are decided here and nowhere else. Progress comes as
:class:`~tuner.core.progress.Progress` events (stage, fraction, message) to the
``progress`` callback. docs/api.md has a runnable example of each.

May import: every stage.
"""

import importlib

# each name's module: a command imports its own module (``tuner.api.checking`` loads the
# gate and never the design), and this package loads a module when one of its names is
# first asked for, so importing it, or ``tuner``, loads no stage
_MODULE_OF = {
    "Analysis": "analysis",
    "analyze": "analysis",
    "CheckOutcome": "checking",
    "check": "checking",
    "check_stages": "checking",
    "ExportOutcome": "exporting",
    "export": "exporting",
    "ReportOutcome": "reporting",
    "RouteOutcome": "reporting",
    "report": "reporting",
    "route": "reporting",
    "load_spec": "specs",
    "Design": "tuning",
    "tune": "tuning",
    "tune_stages": "tuning",
}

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


def __getattr__(name: str):
    """The API's names, each imported from its module on first use."""
    if name == "Progress":
        return importlib.import_module("tuner.core.progress").Progress
    if name in _MODULE_OF:
        return getattr(importlib.import_module(f"tuner.api.{_MODULE_OF[name]}"), name)
    raise AttributeError(f"module 'tuner.api' has no attribute {name!r}")

"""tuner: optimisation-based tuning of a tram's feed-forward cascade PI steering controller.

One package per stage; the data flows one way::

    spec -> model -> design -> results -> gate | report
                                (the api wires them; the cli draws)

``spec``
    the spec file, parsed once into validated objects, and its rules
``model``
    the one symbolic discrete loop (CasADi) and the evaluator of its figures
``design``
    the gains, tuned by IPOPT on that model (starts, schedule, robustness box)
``results``
    what a results directory holds: readers, provenance, the schedule interpolation, exports
``gate``
    the independent check (``tuner check``): a second implementation of the loop (RK4, python-control)
``report``
    the HTML report drawn from a results directory
``core``, ``runtime``
    below every stage: errors, file reading and writing; the executor and the display
``api``
    the Python API (``tuner.tune``, ``tuner.gate``, ...): the one place that wires the
    stages together and decides the verdicts
``cli``
    argument parsing; each command calls the API and draws what it returns

What each stage may import (nothing else, lazily or under ``TYPE_CHECKING`` neither;
tests/project/test_layers.py holds the rule)::

    core      -
    spec      core
    results   core, spec
    runtime   core, spec
    model     core, spec, results
    design    core, spec, results, runtime, model
    gate      core, spec, results, runtime          (never model or design)
    report    core, spec, results, runtime, model   (never design)
    api       every stage (the top package ``tuner`` itself is its face)
    cli       core, spec, results, runtime, api     (never model, design, gate or report)

``results`` sits low although it comes late in the flow: the design writes its files
and the gate and the report read them, so the three share its format without
importing each other.
"""

import importlib

from tuner.core.version import __version__

__all__ = [
    "__version__",
    "Analysis",
    "CheckOutcome",
    "Design",
    "ExportOutcome",
    "Progress",
    "RouteOutcome",
    "analyze",
    "check",
    "export",
    "load_spec",
    "route",
    "tune",
]


def __getattr__(name: str):
    """The API's names, imported on first use: ``import tuner`` itself loads no numerics.
    (``tuner.report`` is the report stage's package; the report function is
    ``tuner.api.report``.)"""
    if name in __all__:
        # by name, not an import statement: importing any stage's module runs this file,
        # and the API (every stage) loads only when one of its names is asked for
        return getattr(importlib.import_module("tuner.api"), name)
    raise AttributeError(f"module 'tuner' has no attribute {name!r}")

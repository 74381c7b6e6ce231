"""``tuner.report``: the HTML report of a results directory, and ``tuner.route``: a whole
line's curves through the independent check."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from tuner.api.specs import SpecLike, require_source, spec_of
from tuner.core.atomic import write_atomic
from tuner.core.errors import GainsError, StaleResultError, TunerError
from tuner.gate.route import RouteResult, check_route
from tuner.gate.route_render import print_route, route_json
from tuner.report.inputs import read_report_inputs, require_results
from tuner.report.page import write_report
from tuner.results.gains import (
    GainsRecord,
    read_gains_document,
    read_gains_file,
    require_this_spec,
    verify_provenance,
)
from tuner.results.route_file import route_csv
from tuner.results.sensitivity_file import sensitivity_csv, sensitivity_markdown
from tuner.spec.route import load_route, run_lengths_m
from tuner.spec.schema import Spec, spec_sha256

__all__ = ["ReportOutcome", "RouteOutcome", "report", "route", "render_route", "route_document"]


@dataclass(frozen=True)
class ReportOutcome:
    """``page``: the ``index.html`` written (None when stale); ``stale``: why the report
    was refused (the directory was tuned from another spec, or from this one before it
    changed), or None."""

    page: Path | None
    stale: str | None = None


def _default_spec(directory: Path) -> Path:
    document = read_gains_document(directory / "gains.yaml")
    name = document.get("spec_name") if isinstance(document, dict) else None
    path = Path("specs") / f"{name}.yaml"
    if not isinstance(name, str) or not path.exists():
        raise TunerError(f"--spec: not given, and {path if isinstance(name, str) else 'no spec_name'} to fall back on")
    return path


def report(results_dir: str | os.PathLike, spec: SpecLike | None = None, figure: str | None = None) -> ReportOutcome:
    """Write ``results_dir/report/index.html`` (figures embedded) and its PNGs.

    ``spec``: the spec tuned (default ``specs/<spec_name>.yaml`` of gains.yaml);
    ``figure``: redraw only this figure's PNG. The page opens with the verdicts: the
    tune's, the check's as ``check.json`` records it for these gains (or "not checked"),
    the tightest margin and the schedule's range. The parts a tune's time limit deferred
    (``run.json``'s ``deferred``: the sensitivities, the report) are written too, and
    ``run.json`` then lists none.

    Raises
    ------
    TunerError
        Bad input: the spec or the results directory.
    """
    directory = Path(results_dir)
    require_results(directory)
    spec, path = spec_of(spec if spec is not None else _default_spec(directory))
    path = require_source(spec, path, "the report")
    try:
        require_this_spec(directory / "gains.yaml", spec.name, path)
        inputs = read_report_inputs(directory, spec)
        record = inputs.record
        verify_provenance(record, directory / "gains.yaml", path)
    except StaleResultError as stale:
        return ReportOutcome(None, str(stale))
    deferred = inputs.run.get("deferred") or []
    parts = {entry.get("part") for entry in deferred if isinstance(entry, dict)}
    if "the sensitivities" in parts and figure is None:
        _write_sensitivities(directory, spec, record)
    page = write_report(directory, spec, path, figure=figure)
    if deferred and figure is None:  # every deferred part is written now
        _undefer(directory / "run.json")
    return ReportOutcome(page)


def _write_sensitivities(directory: Path, spec: Spec, record: GainsRecord) -> None:
    """The sensitivity files a tune deferred (its time limit ran out), from the gains file."""
    from tuner.design.sensitivity import sensitivity_table
    from tuner.design.sensitivity_files import METHOD

    if record.schedule:
        table = sensitivity_table(spec, schedule=[dict(row) for row in record.schedule])
    else:
        table = sensitivity_table(spec, dict(record.gains))
    write_atomic(directory / "sensitivity.csv", sensitivity_csv(table))
    write_atomic(directory / "sensitivity.md", sensitivity_markdown(table, spec, METHOD))


def _undefer(path: Path) -> None:
    document = json.loads(path.read_text(encoding="utf-8"))
    document.pop("deferred", None)
    write_atomic(path, json.dumps(document, indent=2) + "\n")


@dataclass(frozen=True)
class RouteOutcome:
    """What :func:`route` found: ``passed`` (every curve holds), the check's ``result``,
    the ``provenance`` of the gains and the ``written`` route.csv."""

    passed: bool
    result: RouteResult
    provenance: dict
    written: Path
    spec: Spec
    record: GainsRecord


def route(spec: SpecLike, results_dir: str | os.PathLike) -> RouteOutcome:
    """Check the gains of ``results_dir`` on every curve of the spec's route file and write
    ``results_dir/route.csv``.

    Raises
    ------
    TunerError
        The spec, its route file or ``gains.yaml`` is missing or invalid.
    """
    spec, path = spec_of(spec)
    path = require_source(spec, path, "the route check")
    line = load_route(spec, path)
    gains_path = Path(results_dir) / "gains.yaml"
    record = read_gains_file(gains_path, spec.controller.structure, spec=spec, run_lengths_m=run_lengths_m(spec, line))
    topology = record.metadata.get("topology")
    if topology is not None and topology != spec.controller.topology.value:
        raise GainsError(f"{gains_path}: topology: tuned for {topology}, the spec has {spec.controller.topology.value}")
    provenance = {
        "spec_sha256": spec_sha256(path),
        "gains_file": str(gains_path),
        "gains_spec_sha256": record.spec_sha256,
        "gains_spec_name": record.metadata.get("spec_name"),
    }
    provenance["tuned_from_this_spec"] = provenance["spec_sha256"] == record.spec_sha256
    result = check_route(spec, line, record)
    written = Path(results_dir) / "route.csv"
    write_atomic(written, route_csv(result.verdicts))
    return RouteOutcome(result.passed, result, provenance, written, spec, record)


def render_route(outcome: RouteOutcome) -> None:
    """The ten tightest curves and the verdict on stdout, as ``tuner route`` prints them."""
    print_route(outcome.result, outcome.spec, outcome.record, outcome.provenance, outcome.written)


def route_document(outcome: RouteOutcome) -> str:
    """The ``--json`` document of a route check."""
    return route_json(outcome.result, outcome.provenance)

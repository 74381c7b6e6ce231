"""``tuner check SPEC DIR [--json] [--verbose] [--wide]``: the independent check of a results directory.

The command wires the spec, the gains and their provenance
(:func:`tuner.results.gains.verify_provenance`), the exported files
(:func:`tuner.results.export.export_problems`), the check's models
(:func:`tuner.check.gate.check_all`), its findings about DIR
(:mod:`tuner.check.findings`), the robustness certificate (:mod:`tuner.check.certify`)
and the rendering (:mod:`tuner.check.render`). Exit codes: :mod:`tuner.check.gate`.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

from tuner.check.certify import certify_box
from tuner.check.findings import (
    bounds_findings,
    claims_findings,
    measured_agreement,
    speed_change_findings,
    trust_findings,
)
from tuner.check.gate import SUBSTEPS, check_all, speeds_checked
from tuner.check.render import CHECK_RECORD, check_json, check_record, print_certificate, print_check
from tuner.check.speed_change import check_speed_changes
from tuner.core.atomic import write_atomic
from tuner.core.errors import OutputError, StaleResultError
from tuner.results.export import export_problems
from tuner.results.gains import read_gains_file, require_this_spec, verify_provenance
from tuner.results.speed_change_table import print_speed_changes
from tuner.runtime.display import StagePlan, progress_line
from tuner.spec.limits import applied_limits
from tuner.spec.schema import load_spec, spec_sha256

__all__ = ["run_check"]


def _stage_lines(stages: list[str], as_json: bool) -> Callable[[str], None]:
    """``stage(name)``: off a terminal, one line per stage of the check on stdout (a CI
    log is not silent for the minutes the models take); nothing on a terminal, where the
    fan-outs draw their bars, or with ``--json``, whose stdout is the document."""
    plan, started = StagePlan(stages), time.monotonic()
    shown = not as_json and not sys.stdout.isatty()

    def stage(name: str) -> None:
        if plan.enter(name) and shown:
            print(progress_line(plan, time.monotonic() - started, None), flush=True)

    return stage


def run_check(spec_path: Path, directory: Path, *, as_json: bool, verbose: bool = False, wide: bool = False) -> int:
    """``tuner check SPEC DIR [--json] [--verbose] [--wide]``: 0 every spec holds in every
    model, 1 not (or stale). ``verbose``: every point's table; ``wide``: every column.

    Besides the models, every finding about DIR itself fails the check
    (:mod:`tuner.check.findings`): gains outside the spec's bounds, figures in
    figures.json the nominal model does not reproduce. Each is printed on stderr as
    one ``tuner: check failed:`` line and listed under ``findings`` in the JSON document.

    Raises
    ------
    SpecError, GainsError
        The spec or ``DIR/gains.yaml`` is missing or invalid (the CLI exits with 2).
    """
    spec = load_spec(spec_path)
    gains_path = Path(directory) / "gains.yaml"
    try:
        require_this_spec(gains_path, spec.name, Path(spec_path))  # another spec's results: not read against this one
        record = read_gains_file(gains_path, spec.controller.structure, spec=spec)  # ranges and budget
        digest = verify_provenance(record, gains_path, Path(spec_path))
    except StaleResultError as stale:
        print(f"tuner: check failed: {stale}", file=sys.stderr)
        if as_json:
            print(json.dumps({"models": [], "pass": False, "spec_sha256": spec_sha256(spec_path), "stale": str(stale)}))
        return 1
    exports = export_problems(Path(directory))  # the files that go to the controller match gains.yaml
    if not as_json:
        print("limits applied: " + "; ".join(applied_limits(spec)))
    certifies = spec.robustness is not None and spec.robustness.samples > 0
    changes = ["the speed changes"] if spec.track.speed_changes else []
    stage = _stage_lines(["the models", *changes, "the findings", *(["the certificate"] if certifies else [])], as_json)
    findings = [f"{gains_path}: {finding}" for finding in bounds_findings(spec, record)]
    stage("the models")
    results = check_all(spec, record)
    if changes:
        stage("the speed changes")
    speed_changes = check_speed_changes(spec, record, substeps=SUBSTEPS)  # track.speed_changes, gating
    stage("the findings")
    nominal = next(result for result in results if result.model.name == "nominal")
    findings += claims_findings(Path(directory) / "figures.json", nominal, record)
    findings += speed_change_findings(Path(directory) / "figures.json", speed_changes, record)
    agreement = measured_agreement(Path(directory) / "figures.json", nominal, record, spec)
    findings += trust_findings(spec, record, nominal, agreement)
    findings += exports
    certificate = None
    if certifies:
        stage("the certificate")
        corners = tuple(result for result in results if result.model.name == "perturbed")
        certificate = certify_box(spec, record, corners=corners, agreement=agreement)
    passed = all(result.passed for result in results) and not findings
    passed = passed and (certificate is None or certificate.held)
    passed = passed and all(row.passed for row in speed_changes)
    if as_json:
        extra = {"gains_file": str(gains_path), "substeps": SUBSTEPS, "findings": findings}
        extra["speeds"] = speeds_checked(spec, record).as_dict()
        extra.update({"limits": applied_limits(spec), "export_problems": exports})
        extra["speed_changes"] = [row.as_dict() for row in speed_changes]
        if certificate is not None:
            extra["robustness"] = certificate.as_dict()
        document = json.loads(check_json(results, digest, extra))
        document["pass"] = passed
        print(json.dumps(document, indent=2))
    speeds = speeds_checked(spec, record)
    source = f"schedule of {len(record.schedule)} breakpoints" if record.schedule else "gains"
    header = (
        f"{spec.name}: independent check of {gains_path} ({source}, tuned from this spec: sha256 {digest[:12]}...), "
        f"{speeds.describe()} x {len(spec.track.curves)} curves, RK4 {SUBSTEPS} substeps a period, python-control"
    )
    if not as_json:
        print_check(
            results,
            header,
            bool(record.schedule),
            spec,
            verbose=verbose,
            wide=wide,
        )
        if certificate is not None:
            print_certificate(certificate)
        print_speed_changes(
            speed_changes,
            f"speed changes (independent check, RK4 {SUBSTEPS} substeps a period, nominal plant)",
            wide=wide,
        )
    stored = check_record(
        results,
        header=header,
        spec_sha256=digest,
        gains_sha256=hashlib.sha256(gains_path.read_bytes()).hexdigest(),
        passed=passed,
        findings=findings,
        certificate=certificate,
        speed_changes=speed_changes,
    )
    try:  # the report shows it (docs/results.md); a read-only DIR still gets the verdict
        write_atomic(Path(directory) / CHECK_RECORD, stored)
    except OutputError as error:
        print(f"tuner: check could not store its record: {error}", file=sys.stderr)
    for finding in findings:
        print(f"tuner: check failed: {finding}", file=sys.stderr)
    if exports and not as_json:
        print(f"check failed: {len(exports)} exported file(s) in {directory} do not match its gains.yaml")
    if any(not row.passed for row in speed_changes) and not as_json:
        print("check failed: a speed change through a curve does not meet the spec's limits (table above)")
    if findings and not as_json:
        print(f"check failed: {len(findings)} finding(s) about {directory} beyond the models (on stderr)")
    return 0 if passed else 1

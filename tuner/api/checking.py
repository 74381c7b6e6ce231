"""``tuner.gate``: the independent check of a results directory, and its verdict.

The verdict is decided here, once, for the command line and for Python alike: the
check ``passed`` when every model of the check (:func:`tuner.gate.gate.check_all`)
holds every spec at every point, every ``track.speed_changes`` run holds, the
robustness box's certificate (when the spec samples the box) holds, and no finding
about the directory stands (:mod:`tuner.gate.findings`: gains outside the spec's
bounds, figures in figures.json the check does not reproduce, exported files that do
not match gains.yaml). A directory tuned from another spec, or from this spec before
it changed, is ``stale``: not checked, and not passed. The outcome is stored as
``DIR/check.json``, which ``tuner export`` and ``tuner report`` read.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from tuner.api.specs import SpecLike, require_source, spec_of
from tuner.core.atomic import write_atomic
from tuner.core.errors import OutputError, StaleResultError
from tuner.core.progress import Progress, ProgressCallback, quiet
from tuner.gate.certify import Certificate, certify_box
from tuner.gate.findings import (
    bounds_findings,
    claims_findings,
    measured_agreement,
    speed_change_findings,
    trust_findings,
)
from tuner.gate.gate import check_all, speeds_checked
from tuner.gate.points import SUBSTEPS, ModelResult
from tuner.gate.render import CHECK_RECORD, check_json, check_record, print_certificate, print_check
from tuner.gate.schedule import CheckSpeeds
from tuner.gate.speed_change import check_speed_changes
from tuner.results.check_file import check_record_json
from tuner.results.export import export_problems
from tuner.results.gains import GainsRecord, read_gains_file, require_this_spec, verify_provenance
from tuner.results.speed_change_table import print_speed_changes
from tuner.spec.limits import applied_limits
from tuner.spec.schema import Spec, spec_sha256

__all__ = ["CheckOutcome", "check", "check_document", "check_stages", "render_check"]

MODELS, SPEED_CHANGES, FINDINGS, CERTIFICATE = "the models", "the speed changes", "the findings", "the certificate"


def check_stages(spec: Spec) -> list[str]:
    """The stages :func:`check` reports for ``spec``, in order."""
    changes = [SPEED_CHANGES] if spec.track.speed_changes else []
    certifies = spec.robustness is not None and spec.robustness.samples > 0
    return [MODELS, *changes, FINDINGS, *([CERTIFICATE] if certifies else [])]


@dataclass(frozen=True)
class CheckOutcome:
    """What :func:`check` found.

    Attributes
    ----------
    passed : bool
        The verdict (the module's docstring says exactly when).
    stale : str, optional
        Why the directory was not checked at all (another spec's results, or this spec
        changed since the tune); None when it was.
    models : tuple of ModelResult
        Per model of the check, every point's figures and verdict.
    findings : tuple of str
        Every finding about the directory beyond the models (each fails the check).
    exports : tuple of str
        The exported files that do not match gains.yaml (also among the findings).
    certificate : Certificate, optional
        The robustness box's certificate, when the spec samples the box.
    speed_changes : tuple
        The check's run of each ``track.speed_changes`` entry.
    record_error : str, optional
        Why ``check.json`` could not be stored (a read-only directory); None when it was.
    """

    spec: Spec
    directory: Path
    passed: bool
    stale: str | None = None
    models: tuple[ModelResult, ...] = ()
    findings: tuple[str, ...] = ()
    exports: tuple[str, ...] = ()
    certificate: Certificate | None = None
    speed_changes: tuple = ()
    spec_sha256: str = ""
    header: str = ""
    scheduled: bool = False
    document: dict | None = None
    record_error: str | None = None

    @property
    def verdict(self) -> str:
        """``passed``, ``failed`` or ``stale`` (not checked: another spec's, or an older one's)."""
        return "stale" if self.stale is not None else "passed" if self.passed else "failed"


def check(spec: SpecLike, results_dir: str | Path, progress: ProgressCallback | None = None) -> CheckOutcome:
    """Check the gains in ``results_dir`` independently against ``spec``; store ``check.json``.

    Parameters
    ----------
    spec : Spec or path
        The spec the directory was tuned from; its file is needed (a path, or a spec
        from :func:`tuner.load_spec`): the check verifies that the gains were tuned
        from these very bytes.
    results_dir : path
        The results directory (``gains.yaml`` and what ``tuner tune`` wrote beside it).
    progress : callable, optional
        Called with a :class:`~tuner.core.progress.Progress` event as each of
        :func:`check_stages` begins.

    Returns
    -------
    CheckOutcome
        The verdict and everything it rests on.

    Raises
    ------
    TunerError
        The spec or ``gains.yaml`` is missing or invalid.
    """
    spec, path = spec_of(spec)
    path = require_source(spec, path, "the check")
    directory = Path(results_dir)
    report = progress or quiet
    gains_path = directory / "gains.yaml"
    try:
        require_this_spec(gains_path, spec.name, path)  # another spec's results: not read against this one
        record = read_gains_file(gains_path, spec.controller.structure, spec=spec)  # ranges and budget
        digest = verify_provenance(record, gains_path, path)
    except StaleResultError as stale:
        return CheckOutcome(spec, directory, passed=False, stale=str(stale), spec_sha256=spec_sha256(path))
    runs = _run(spec, directory, record, report)
    # the gains' own verdict: every finding but a stale export, which tuner export re-makes
    gains_passed = all(result.passed for result in runs.models) and len(runs.findings) == len(runs.exports)
    gains_passed = gains_passed and (runs.certificate is None or runs.certificate.held)
    gains_passed = gains_passed and all(row.passed for row in runs.speed_changes)
    passed = gains_passed and not runs.exports
    speeds = speeds_checked(spec, record)
    header = _header(spec, record, speeds, gains_path, digest)
    document = json.loads(check_json(list(runs.models), digest, _extra(spec, speeds, gains_path, runs)))
    document["pass"] = passed
    stored = check_record(
        list(runs.models),
        header=header,
        spec_sha256=digest,
        gains_sha256=hashlib.sha256(gains_path.read_bytes()).hexdigest(),
        passed=passed,
        findings=list(runs.findings),
        certificate=runs.certificate,
        speed_changes=runs.speed_changes,
        gains_passed=gains_passed,
    )
    record_error = None
    try:  # the report and the export read it (docs/results.md); a read-only DIR still gets the verdict
        write_atomic(directory / CHECK_RECORD, check_record_json(stored))
    except OutputError as error:
        record_error = str(error)
    return CheckOutcome(
        spec,
        directory,
        passed=passed,
        models=runs.models,
        findings=runs.findings,
        exports=runs.exports,
        certificate=runs.certificate,
        speed_changes=runs.speed_changes,
        spec_sha256=digest,
        header=header,
        scheduled=bool(record.schedule),
        document=document,
        record_error=record_error,
    )


@dataclass(frozen=True)
class _Runs:
    """What the check ran and found, before its verdict."""

    models: tuple[ModelResult, ...]
    speed_changes: tuple
    findings: tuple[str, ...]
    exports: tuple[str, ...]
    certificate: Certificate | None


def _run(spec: Spec, directory: Path, record: GainsRecord, report: ProgressCallback) -> _Runs:
    """Every model, the speed changes, the findings about the directory and the box's
    certificate, each stage announced to ``report`` as it begins."""
    gains_path = directory / "gains.yaml"
    exports = export_problems(directory)  # the files that go to the controller match gains.yaml
    findings = [f"{gains_path}: {finding}" for finding in bounds_findings(spec, record)]
    report(Progress(MODELS, "every model of the check at every point"))
    results = check_all(spec, record)
    if spec.track.speed_changes:
        report(Progress(SPEED_CHANGES, "the speed changes through a curve"))
    speed_changes = check_speed_changes(spec, record, substeps=SUBSTEPS)  # track.speed_changes, gating
    report(Progress(FINDINGS, "figures.json against the check's own figures"))
    nominal = next(result for result in results if result.model.name == "nominal")
    findings += claims_findings(directory / "figures.json", nominal, record)
    findings += speed_change_findings(directory / "figures.json", speed_changes, record)
    agreement = measured_agreement(directory / "figures.json", nominal, record, spec)
    findings += trust_findings(spec, record, nominal, agreement)
    findings += exports
    certificate = None
    if spec.robustness is not None and spec.robustness.samples > 0:
        report(Progress(CERTIFICATE, "the robustness box's certificate"))
        corners = tuple(result for result in results if result.model.name == "perturbed")
        certificate = certify_box(spec, record, corners=corners, agreement=agreement)
    return _Runs(tuple(results), tuple(speed_changes), tuple(findings), tuple(exports), certificate)


def _header(spec: Spec, record: GainsRecord, speeds: CheckSpeeds, gains_path: Path, digest: str) -> str:
    """The check's first line: what was checked, against which spec, how."""
    source = f"schedule of {len(record.schedule)} breakpoints" if record.schedule else "gains"
    return (
        f"{spec.name}: independent check of {gains_path} ({source}, tuned from this spec: sha256 {digest[:12]}...), "
        f"{speeds.describe()} x {len(spec.track.curves)} curves, RK4 {SUBSTEPS} substeps a period, python-control"
    )


def _extra(spec: Spec, speeds: CheckSpeeds, gains_path: Path, runs: _Runs) -> dict[str, object]:
    """The ``--json`` document's entries beside the models' (docs/results.md)."""
    extra: dict[str, object] = {"gains_file": str(gains_path), "substeps": SUBSTEPS, "findings": list(runs.findings)}
    extra["speeds"] = speeds.as_dict()
    extra.update({"limits": applied_limits(spec), "export_problems": list(runs.exports)})
    extra["speed_changes"] = [row.as_dict() for row in runs.speed_changes]
    if runs.certificate is not None:
        extra["robustness"] = runs.certificate.as_dict()
    return extra


def render_check(outcome: CheckOutcome, *, verbose: bool = False, wide: bool = False) -> None:
    """The check's tables and verdict lines on stdout, as ``tuner check`` prints them."""
    print_check(list(outcome.models), outcome.header, outcome.scheduled, outcome.spec, verbose=verbose, wide=wide)
    if outcome.certificate is not None:
        print_certificate(outcome.certificate)
    print_speed_changes(
        list(outcome.speed_changes),
        f"speed changes (independent check, RK4 {SUBSTEPS} substeps a period, nominal plant)",
        wide=wide,
    )


def check_document(outcome: CheckOutcome) -> dict:
    """The ``--json`` document of a check (docs/results.md)."""
    if outcome.stale is not None:
        return {"models": [], "pass": False, "spec_sha256": outcome.spec_sha256, "stale": outcome.stale}
    return dict(outcome.document or {})

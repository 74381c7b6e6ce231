"""``DIR/check.json``: the record ``tuner check`` stores (:class:`CheckRecord`), written
(:func:`check_record_json`) and read back (:func:`read_check_record`), and what it says
of the gains beside it (:func:`check_status`).

``tuner check`` fills the record with plain data (:func:`tuner.gate.render.check_record`);
``tuner export`` and ``tuner report`` read it here. It judges one ``gains.yaml``: the
sha256 of that file's bytes is in it (``gains_sha256``), so a record of other bytes (the
directory tuned again since) says nothing about the gains there now.
"""

from __future__ import annotations

import hashlib
import json
import shlex
from dataclasses import dataclass, field
from pathlib import Path

from tuner.core.console import json_safe
from tuner.core.errors import GainsError
from tuner.core.version import __version__
from tuner.results.gains import read_gains_document

__all__ = [
    "CHECK_RECORD",
    "CheckRecord",
    "CheckStatus",
    "check_command",
    "check_record_json",
    "check_status",
    "read_check_record",
]

CHECK_RECORD = "check.json"
"""The file ``tuner check`` stores its verdicts and certificate in, in the results directory."""


@dataclass(frozen=True)
class CheckRecord:
    """What ``DIR/check.json`` holds (docs/results.md): what ``tuner check`` printed in
    brief, each model's verdict, the robustness box's certificate and, with speed changes
    in the spec, the check's figures of each, tied to the gains it judged by the sha256
    of the spec and of ``gains.yaml``'s bytes.

    ``models``: per model ``name``, ``label``, ``description``, ``points``,
    ``failing_points``, ``pass`` and its ``verdict`` line; ``gains_passed``: the gains hold
    everywhere and what failed, if anything, is only exports that ``tuner export``
    re-makes; ``robustness``: the certificate's document, None without a box;
    ``speed_changes``: written only when there are any."""

    spec_sha256: str
    gains_sha256: str
    header: str
    passed: bool
    gains_passed: bool
    models: tuple[dict[str, object], ...]
    findings: tuple[str, ...] = ()
    robustness: dict[str, object] | None = None
    robustness_summary: tuple[str, ...] = ()
    speed_changes: tuple[dict[str, object], ...] = ()
    tool_version: str = __version__
    tool: str = "tuner check"
    extra: dict[str, object] = field(default_factory=dict)  # entries the tool does not read, kept

    def as_dict(self) -> dict[str, object]:
        """The document, as the file holds it (infinities as ``"inf"``, NaN as null)."""
        document: dict[str, object] = {
            "tool": self.tool,
            "tool_version": self.tool_version,
            "spec_sha256": self.spec_sha256,
            "gains_sha256": self.gains_sha256,
            "header": self.header,
            "pass": self.passed,
            "gains_pass": self.gains_passed,
            "models": [dict(model) for model in self.models],
            "findings": list(self.findings),
            "robustness": self.robustness,
            "robustness_summary": list(self.robustness_summary),
        }
        if self.speed_changes:
            document["speed_changes"] = [dict(row) for row in self.speed_changes]
        return json_safe({**document, **self.extra})  # type: ignore[return-value]  # a dict stays a dict


def check_record_json(record: CheckRecord) -> str:
    """``check.json`` of ``record``."""
    return json.dumps(record.as_dict(), indent=2) + "\n"


_FIELDS = {
    "tool": "tool",
    "tool_version": "tool_version",
    "spec_sha256": "spec_sha256",
    "gains_sha256": "gains_sha256",
    "header": "header",
    "pass": "passed",
    "gains_pass": "gains_passed",
    "models": "models",
    "findings": "findings",
    "robustness": "robustness",
    "robustness_summary": "robustness_summary",
    "speed_changes": "speed_changes",
}  # the file's key -> the record's field


def read_check_record(path: Path) -> CheckRecord:
    """``path`` read back: the record :func:`check_record_json` wrote.

    Raises
    ------
    GainsError
        The file is unreadable, or not the record of ``tuner check`` (an object with a
        list of ``models``); the message names the file.
    """
    try:
        document = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise GainsError(f"{path}: unreadable ({error})") from None
    if not isinstance(document, dict) or not isinstance(document.get("models"), list):
        raise GainsError(f"{path}: not the record of tuner check (expected an object with models)")
    passed = document.get("pass") is True
    values = {
        "spec_sha256": str(document.get("spec_sha256")),
        "gains_sha256": str(document.get("gains_sha256")),
        "header": str(document.get("header", "")),
        "passed": passed,
        "gains_passed": document.get("gains_pass", passed) is True,
        "models": tuple(model if isinstance(model, dict) else {} for model in document["models"]),
        "findings": tuple(str(finding) for finding in document.get("findings") or []),
        "robustness": document.get("robustness") if isinstance(document.get("robustness"), dict) else None,
        "robustness_summary": tuple(str(line) for line in document.get("robustness_summary") or []),
        "speed_changes": tuple(row for row in document.get("speed_changes") or [] if isinstance(row, dict)),
        "tool_version": str(document.get("tool_version", "")),
        "tool": str(document.get("tool", "tuner check")),
    }
    extra = {key: value for key, value in document.items() if key not in _FIELDS}
    return CheckRecord(**values, extra=extra)  # type: ignore[arg-type]


@dataclass(frozen=True)
class CheckStatus:
    """What ``DIR/check.json`` says of the ``gains.yaml`` beside it.

    ``state``: ``passed``, ``failed``, or ``not checked`` (no record, or a record of
    other gains: its ``gains_sha256`` is not that of ``gains.yaml``); ``reason``: one
    line saying so, with the remedy; ``document``: the record when it judged these gains.
    """

    state: str
    reason: str
    document: dict | None = None

    @property
    def passed(self) -> bool:
        return self.state == "passed"


def check_command(directory: Path, shown_as: Path | None = None) -> str:
    """``tuner check SPEC DIR`` for ``directory``, with the spec file its ``gains.yaml``
    records (``spec_path:``) in place of SPEC when it records one."""
    try:
        document = read_gains_document(Path(directory) / "gains.yaml")
    except GainsError:
        document = None
    spec_path = document.get("spec_path") if isinstance(document, dict) else None
    spec = spec_path if isinstance(spec_path, str) and spec_path else "SPEC"
    return shlex.join(["tuner", "check", spec, str(shown_as or directory)])


def check_status(directory: Path, *, shown_as: Path | None = None) -> CheckStatus:
    """Read ``directory/check.json`` against ``directory/gains.yaml``; ``shown_as``: how
    the reason names the directory (default ``directory``).

    Raises
    ------
    GainsError
        ``check.json`` exists but is not readable JSON of ``tuner check``.
    """
    directory = Path(directory)
    shown = Path(shown_as or directory)
    path = directory / CHECK_RECORD
    remedy = f"run {check_command(directory, shown)}"
    if not path.exists():
        return CheckStatus("not checked", f"not checked: no {CHECK_RECORD} in {shown}; {remedy}")
    stored = read_check_record(path)
    document = stored.as_dict()
    digest = hashlib.sha256((directory / "gains.yaml").read_bytes()).hexdigest()
    if stored.gains_sha256 != digest:
        return CheckStatus(
            "not checked",
            f"not checked: {shown / CHECK_RECORD} judged other gains (gains sha256 {stored.gains_sha256[:12]}..., "
            f"these are {digest[:12]}...); {remedy}",
        )
    if not stored.passed and stored.gains_passed:
        return CheckStatus(
            "passed",
            "tuner check passed these gains (its only findings are exports that no longer match gains.yaml, "
            "which tuner export writes again)",
            document,
        )
    if not stored.passed:
        count = len(stored.findings)
        failing = [model for model in stored.models if model.get("pass") is not True]
        words = [f"{len(failing)} of {len(stored.models)} models fall short"] if failing else []
        words += [f"{count} finding(s) about the directory"] if count else []
        return CheckStatus("failed", f"tuner check failed ({'; '.join(words) or 'see check.json'})", document)
    return CheckStatus("passed", "tuner check passed", document)

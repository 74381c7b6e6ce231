"""``DIR/check.json``: the record ``tuner check`` stores, and what it says of the gains beside it.

``tuner check`` writes it (:func:`tuner.gate.render.check_record`); ``tuner export``
and ``tuner report`` read it here. It judges one ``gains.yaml``: the sha256 of that
file's bytes is in it (``gains_sha256``), so a record of other bytes (the directory
tuned again since) says nothing about the gains there now.
"""

from __future__ import annotations

import hashlib
import json
import shlex
from dataclasses import dataclass
from pathlib import Path

from tuner.core.errors import GainsError
from tuner.results.gains import read_gains_document

__all__ = ["CHECK_RECORD", "CheckStatus", "check_command", "check_status"]

CHECK_RECORD = "check.json"
"""The file ``tuner check`` stores its verdicts and certificate in, in the results directory."""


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
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise GainsError(f"{path}: unreadable ({error})") from None
    if not isinstance(document, dict) or not isinstance(document.get("models"), list):
        raise GainsError(f"{path}: not the record of tuner check (expected an object with models)")
    digest = hashlib.sha256((directory / "gains.yaml").read_bytes()).hexdigest()
    recorded = str(document.get("gains_sha256"))
    if recorded != digest:
        return CheckStatus(
            "not checked",
            f"not checked: {shown / CHECK_RECORD} judged other gains (gains sha256 {recorded[:12]}..., these are "
            f"{digest[:12]}...); {remedy}",
        )
    if document.get("pass") is not True and document.get("gains_pass") is True:
        return CheckStatus(
            "passed",
            "tuner check passed these gains (its only findings are exports that no longer match gains.yaml, "
            "which tuner export writes again)",
            document,
        )
    if document.get("pass") is not True:
        count = len(document.get("findings") or [])
        failing = [model for model in document["models"] if isinstance(model, dict) and model.get("pass") is not True]
        words = [f"{len(failing)} of {len(document['models'])} models fall short"] if failing else []
        words += [f"{count} finding(s) about the directory"] if count else []
        return CheckStatus("failed", f"tuner check failed ({'; '.join(words) or 'see check.json'})", document)
    return CheckStatus("passed", "tuner check passed", document)

"""What ``tuner report`` reads from a results directory, validated: the gains file,
the schedule's verification, the Monte Carlo certificate and the record ``tuner check``
stored (``check.json``), each consistent with the others (a directory whose files
disagree has been tampered with: exit 2). A ``check.json`` of other gains (the
directory re-tuned since) is not shown: the page says to re-run the check."""

from __future__ import annotations

import csv
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from tuner.core.errors import GainsError
from tuner.results.check_file import CHECK_RECORD, read_check_record
from tuner.results.figures_file import load_figures_json
from tuner.results.gains import (
    LEGACY_YAML_DIGITS,
    SPEED_RANGE,
    GainsRecord,
    held_to_range,
    read_gains_document,
    read_gains_file,
    same_as_written,
)
from tuner.spec.budget import minimum_speed_kmh
from tuner.spec.schema import Spec

__all__ = [
    "CHECK_RECORD",
    "VerifiedSpeed",
    "ReportInputs",
    "require_results",
    "read_report_inputs",
    "monte_carlo_margins",
]


# how schedule_verification.csv printed its numbers before every number was written to
# read back exactly (repr): a file of that format still compares as written
_LEGACY_CSV_DIGITS = 6


@dataclass(frozen=True)
class VerifiedSpeed:
    """One row of ``schedule_verification.csv``: speed (km/h), margin (relative)."""

    speed_kmh: float
    breakpoint: bool
    smallest_margin: float
    smallest_margin_spec: str
    passed: bool


@dataclass(frozen=True)
class ReportInputs:
    """The validated contents of a results directory that the report draws on."""

    record: GainsRecord
    verified: tuple[VerifiedSpeed, ...]
    monte_carlo: tuple[float, ...] | None  # smallest relative margin of every sample
    monte_carlo_source: str
    run: dict  # DIR/run.json when the tune wrote one (what changes from run to run: the solve time)
    check: dict | None = None  # DIR/check.json when tuner check stored one for these gains
    check_note: str = ""  # why check.json is not shown, when there is one


def _verified_speeds(path: Path, rows: list[VerifiedSpeed], record: GainsRecord, spec: Spec) -> None:
    """Every speed the report will simulate at: in the spec's range, above the budget's
    minimum speed, and no more of them than the spec's verification makes (the work budget)."""
    slowest = minimum_speed_kmh(spec)
    for index, row in enumerate(rows):
        where = f"{path}: row {index + 2}: speed_kmh"
        held_to_range(row.speed_kmh, SPEED_RANGE, where)
        if row.speed_kmh < slowest:
            raise GainsError(
                f"{where}: expected at least {slowest:.4g} km/h, the slowest speed whose runs fit the work "
                f"budget, got {row.speed_kmh!r}"
            )
    most = max(1, len(record.schedule)) * (spec.operating.schedule_verify + 1)
    count = len({row.speed_kmh for row in rows})
    if count > most:
        raise GainsError(
            f"{path}: speed_kmh: {count} verified speeds, more than the {most} a schedule of "
            f"{len(record.schedule)} breakpoints verified at operating.schedule_verify = "
            f"{spec.operating.schedule_verify} has (the work budget)"
        )


def _verification(path: Path, record: GainsRecord, spec: Spec) -> tuple[VerifiedSpeed, ...]:
    if not path.exists():
        return ()
    try:
        with path.open(encoding="utf-8", newline="") as stream:
            rows = [
                VerifiedSpeed(
                    float(row["speed_kmh"]),
                    row["breakpoint"] == "1",
                    float(row["smallest_margin"]),
                    row["smallest_margin_spec"],
                    row["pass"] == "1",
                )
                for row in csv.DictReader(stream)
            ]
    except (OSError, KeyError, TypeError, ValueError) as error:
        raise GainsError(f"{path}: not a schedule verification table ({error})") from None
    _verified_speeds(path, rows, record, spec)
    breakpoints = sorted({row.speed_kmh for row in rows if row.breakpoint})  # once per plant model
    expected = [row["speed_kmh"] for row in record.schedule]
    pairs = zip(expected, breakpoints, strict=True) if len(breakpoints) == len(expected) else None
    same = pairs is not None and all(same_as_written(speed, written, _LEGACY_CSV_DIGITS) for speed, written in pairs)
    if not same:
        raise GainsError(
            f"{path}: verified breakpoints {breakpoints} do not match gains.yaml's schedule {expected} "
            "(tampered, or from another run)"
        )
    return tuple(rows)


def _figures_gains(path: Path, record: GainsRecord) -> None:
    if not path.exists():
        return
    try:
        recorded = load_figures_json(path).get("gains")  # type: ignore[attr-defined]  # not a dict: AttributeError
    except (OSError, ValueError, AttributeError) as error:
        raise GainsError(f"{path}: unreadable ({error})") from None
    if not isinstance(recorded, dict):
        return
    for key, value in record.gains.items():
        other = recorded.get(key)
        if isinstance(other, bool) or not isinstance(other, (int, float)):
            other_ok = False
        else:
            other_ok = same_as_written(float(other), value, LEGACY_YAML_DIGITS)
        if not other_ok:
            raise GainsError(
                f"{path}: gains.{key} = {other!r} but gains.yaml has {value!r} (tampered, or from another run)"
            )


def monte_carlo_margins(document: object) -> tuple[float, ...] | None:
    """The smallest margin of every Monte Carlo sample in a certificate, if it has any.

    Accepted: ``{"samples": [{"smallest_margin": m, ...}, ...]}`` (``margin`` also
    read), ``{"smallest_margins": [m, ...]}`` or ``{"sample_margins": [m, ...]}`` (the
    certificate of ``tuner check``); margins are relative, as
    :func:`tuner.spec.verdicts.spec_margins`. Anything else: None.
    """
    if not isinstance(document, dict):
        return None
    values = document.get("smallest_margins", document.get("sample_margins"))
    if values is None and isinstance(document.get("samples"), list):
        values = [
            sample.get("smallest_margin", sample.get("margin"))
            for sample in document["samples"]
            if isinstance(sample, dict)
        ]
    if not isinstance(values, list) or not values:
        return None
    numbers = []
    for value in values:
        if value in ("inf", "-inf"):
            value = float(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return None
        numbers.append(float(value))
    return tuple(numbers)


def _monte_carlo(directory: Path, record: GainsRecord, check: dict | None) -> tuple[tuple[float, ...] | None, str]:
    path = directory / "robustness.json"
    if path.exists():
        return monte_carlo_margins(_json_document(path)), path.name
    checked = monte_carlo_margins(check.get("robustness")) if check is not None else None
    if checked is not None:
        return checked, f"{CHECK_RECORD} (tuner check)"
    return monte_carlo_margins(record.metadata.get("robustness")), "gains.yaml robustness:"


def _json_document(path: Path) -> object:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise GainsError(f"{path}: unreadable ({error})") from None


def _check_record(directory: Path, record: GainsRecord) -> tuple[dict | None, str]:
    """``check.json`` when it judged these gains; else None and why it is not shown."""
    path = directory / CHECK_RECORD
    if not path.exists():
        return None, ""
    stored = read_check_record(path)
    gains_sha256 = hashlib.sha256((directory / "gains.yaml").read_bytes()).hexdigest()
    if stored.spec_sha256 != str(record.spec_sha256) or stored.gains_sha256 != gains_sha256:
        return None, (
            f"{path.name} judged other gains (gains sha256 {stored.gains_sha256[:12]}..., "
            f"these are {gains_sha256[:12]}...): re-run tuner check to show its verdict here."
        )
    return stored.as_dict(), ""


def require_results(directory: Path) -> None:
    """Raise :class:`GainsError` unless ``directory`` holds a readable ``gains.yaml``."""
    if not Path(directory).is_dir():
        raise GainsError(f"{directory}: no such results directory")
    read_gains_document(Path(directory) / "gains.yaml")


def read_report_inputs(directory: Path, spec: Spec) -> ReportInputs:
    """Read ``directory``'s gains file and what the report adds to it.

    Raises
    ------
    GainsError
        ``gains.yaml`` is missing or invalid, or another file of the directory
        disagrees with it (the CLI exits with 2).
    """
    require_results(directory)
    gains_path = directory / "gains.yaml"
    record = read_gains_file(gains_path, spec.controller.structure, spec=spec)  # ranges and budget
    _figures_gains(directory / "figures.json", record)
    verified = _verification(directory / "schedule_verification.csv", record, spec)
    check, check_note = _check_record(directory, record)
    margins, source = _monte_carlo(directory, record, check)
    return ReportInputs(record, verified, margins, source, _run_record(directory / "run.json"), check, check_note)


def _run_record(path: Path) -> dict:
    if not path.exists():
        return {}
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise GainsError(f"{path}: unreadable ({error})") from None
    return document if isinstance(document, dict) else {}

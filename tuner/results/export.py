"""``tuner export DIR --format json,csv,c,st``: the gain schedule for the controller.

Reads ``DIR/gains.yaml`` (its ``structure:`` picks the gain keys, its ``controller:``
the sampling, discretisation, topology and feed-forward model, every number held to
the spec's range of its field, the breakpoints to the range of a spec's speeds and
the work budget's count), refuses gains that are not verified (exit 1: their tune did
not meet the spec, or ``DIR/check.json`` does not say that ``tuner check`` passed these
very gains) unless ``--allow-unverified``, builds every requested file's text first, so bad input writes
nothing, then writes them inside DIR and renames each into place once all are written
(:func:`tuner.core.atomic.update_directory`; DIR itself is never replaced, so a
read-only DIR refuses): ``schedule.json``, ``schedule.csv``, ``schedule.h``,
``schedule.st``. A failure while writing leaves the previous files as they were.
Every file names the sha256 of the ``gains.yaml`` bytes it was made from;
:func:`export_problems` (run by ``tuner check``) finds the exports that no longer match.

A gains file without a ``schedule:`` (or with an empty one) holds fixed gains; they are
exported as a schedule with a single breakpoint at 0 km/h, which the interpolation
turns into the same gains at every speed.
"""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from tuner.core.atomic import update_directory
from tuner.core.errors import GainsError, TunerError
from tuner.core.reader import quote
from tuner.results.check_file import CheckStatus, check_status
from tuner.results.controller_code import ControllerDesign
from tuner.results.gains import GainsRecord, field_range, held_to_range, read_gains_file
from tuner.results.schedule_files import (
    GainSchedule,
    schedule_c_header,
    schedule_csv,
    schedule_json,
    schedule_structured_text,
)
from tuner.spec.schema import (
    GAIN_KEYS,
    Actuator,
    Controller,
    Discretization,
    Feedforward,
    Structure,
    Topology,
    Vehicle,
)

__all__ = [
    "FORMATS",
    "parse_formats",
    "gain_schedule",
    "gains_verdict",
    "controller_design",
    "export_problems",
    "ExportOutcome",
    "export_schedule",
]


FORMATS: dict[str, tuple[str, Callable[[GainSchedule], str]]] = {
    "json": ("schedule.json", schedule_json),
    "csv": ("schedule.csv", schedule_csv),
    "c": ("schedule.h", schedule_c_header),
    "st": ("schedule.st", schedule_structured_text),
}


# gains.yaml's controller: section holds the spec's numbers; the spec's ranges hold them
_CONTROLLER_RANGES = {
    "sample_time_s": field_range(Controller, "sample_time_s"),
    "delay_samples": field_range(Controller, "delay_samples"),
    "tau_ff_s": field_range(Actuator, "time_constant_s"),
    "lever_ff_m": field_range(Vehicle, "lever_m"),
    "stroke_limit_mm": field_range(Actuator, "stroke_limit_mm"),
    "stroke_rate_limit_mm_s": field_range(Actuator, "stroke_rate_limit_mm_s"),
}


def parse_formats(formats: str) -> tuple[str, ...]:
    """The formats of a comma-separated ``--format`` value, in order, without repeats.

    Raises
    ------
    TunerError
        An entry is empty or not one of :data:`FORMATS`.
    """
    accepted = ", ".join(FORMATS)
    names = [name.strip() for name in formats.split(",")]
    for name in names:
        if name not in FORMATS:
            raise TunerError(f"--format: expected a comma-separated list of {accepted}, got {name!r} in {formats!r}")
    return tuple(dict.fromkeys(names))


def _structure(path: Path) -> Structure:
    """The ``structure:`` of a gains file, read before the gains it decides."""
    structure = read_gains_file(path).structure
    assert structure is not None  # read without a structure, the file must name its own
    return structure


def _text(value: object) -> str | None:
    return None if value is None else str(value)


def gains_verdict(record: GainsRecord) -> tuple[bool, tuple[str, ...]]:
    """Whether a gains record met its spec, and why not (the verdict's reasons).

    ``verdict: met`` (written by ``tuner tune``, with ``verdict_reasons`` when not met)
    is met; a file without a ``verdict:`` (written before it existed) is met when its
    solver status is ``optimal`` and its schedule, if any, passed its verification.
    """
    verdict = record.metadata.get("verdict")
    reasons = record.metadata.get("verdict_reasons")
    if isinstance(verdict, dict):  # {status, reasons}
        verdict, reasons = verdict.get("status"), verdict.get("reasons")  # type: ignore[union-attr]
    if isinstance(verdict, str):
        reasons = [str(reason) for reason in reasons] if isinstance(reasons, list) else []
        if verdict != "met" and verdict.replace("_", " ") != "not met":
            reasons.insert(0, f"verdict {verdict}")
        return verdict == "met", tuple(reasons)
    solver = record.metadata.get("solver")
    status = solver.get("status") if isinstance(solver, dict) else None
    schedule_record = record.metadata.get("schedule_record")
    passed = schedule_record.get("passed", True) if isinstance(schedule_record, dict) else True
    if status == "optimal" and passed is True:
        return True, ()
    words = [f"solver status {status}" if status is not None else "no status recorded"]
    return False, tuple(words + (["schedule verification failed"] if passed is not True else []))


def _positive(section: dict, key: str, path: Path) -> float:
    value = section.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise GainsError(f"{path}: controller.{key}: expected a positive number, got {value!r}")
    return held_to_range(value, _CONTROLLER_RANGES[key], f"{path}: controller.{key}")


def _limit_m(section: dict, key: str, path: Path) -> float | None:
    """An actuator limit of the ``controller:`` section in metres; absent or null: no limit."""
    value = section.get(key)
    if value is None:
        return None
    return _positive(section, key, path) / 1000.0


def _choice(section: dict, key: str, kind, path: Path):
    accepted = ", ".join(item.value for item in kind)
    try:
        return kind(section.get(key))
    except ValueError:
        raise GainsError(f"{path}: controller.{key}: expected one of {accepted}, got {section.get(key)!r}") from None


def controller_design(record: GainsRecord, structure: Structure, path: Path) -> ControllerDesign:
    """The ``controller:`` section of a gains file: what the step function needs besides the gains.

    ``stroke_limit_mm`` and ``stroke_rate_limit_mm_s`` (the spec's actuator limits) may be
    absent or null: no limit of that kind (a file tuned before they were recorded has none).

    Raises
    ------
    GainsError
        The section is missing (a file tuned before it was recorded) or a field is not valid.
    """
    section = record.metadata.get("controller")
    if not isinstance(section, dict):
        raise GainsError(
            f"{path}: controller: missing (sample time, delay, discretisation, topology and feed-forward "
            "model of the design); re-run tuner tune"
        )
    delay = section.get("delay_samples")
    if isinstance(delay, bool) or not isinstance(delay, int):
        raise GainsError(f"{path}: controller.delay_samples: expected an integer from 0 to 10, got {quote(delay)}")
    held_to_range(delay, _CONTROLLER_RANGES["delay_samples"], f"{path}: controller.delay_samples")
    topology = _choice(section, "topology", Topology, path)
    if structure is Structure.F_PI and topology is Topology.CASCADE:
        raise GainsError(f"{path}: controller.topology: cascade needs two loops; F-PI has one")
    # a file without the key predates the two-degree-of-freedom form: its cascade took the reference path
    if "feedforward" not in section and structure is Structure.F_PII and topology is Topology.CASCADE:
        feedforward = Feedforward.REFERENCE
    else:
        feedforward = _choice(
            {"feedforward": section.get("feedforward", "two_degree_of_freedom")}, "feedforward", Feedforward, path
        )
        if feedforward is Feedforward.REFERENCE and not (structure is Structure.F_PII and topology is Topology.CASCADE):
            raise GainsError(f"{path}: controller.feedforward: reference is the cascade F-PII's path only")
    return ControllerDesign(
        structure=structure,
        topology=topology,
        feedforward=feedforward,
        sample_time_s=_positive(section, "sample_time_s", path),
        delay_samples=delay,
        discretization=_choice(section, "discretization", Discretization, path),
        tau_ff_s=_positive(section, "tau_ff_s", path),
        lever_ff_m=_positive(section, "lever_ff_m", path),
        stroke_limit_m=_limit_m(section, "stroke_limit_mm", path),
        stroke_rate_limit_m_s=_limit_m(section, "stroke_rate_limit_mm_s", path),
    )


def gain_schedule(
    record: GainsRecord,
    structure: Structure,
    *,
    design: ControllerDesign | None = None,
    gains_sha256: str | None = None,
    check: str = "passed",
) -> GainSchedule:
    """The schedule of a gains record; fixed gains become one breakpoint at 0 km/h.

    ``check``: what ``check.json`` says of these gains (:class:`CheckStatus` ``state``);
    the schedule is verified when the tune met its spec and the check passed."""
    rows = record.schedule or ({"speed_kmh": 0.0, **record.gains},)
    keys = GAIN_KEYS[structure]
    met, reasons = gains_verdict(record)
    return GainSchedule(
        structure=structure,
        breakpoints_kmh=tuple(row["speed_kmh"] for row in rows),
        gains={key: tuple(row[key] for row in rows) for key in keys},
        spec_sha256=record.spec_sha256,
        tool_version=_text(record.metadata.get("tool_version")),
        spec_name=_text(record.metadata.get("spec_name")),
        topology=_text(record.metadata.get("topology")),
        gains_sha256=gains_sha256,
        verified=met and check == "passed",
        verdict_reasons=reasons,
        check=check,
        design=design,
    )


def _read(directory: Path, check: str) -> tuple[GainSchedule, bool]:
    """The schedule of ``directory/gains.yaml`` with its design, digest and verdict, the
    check's state ``check``; and whether its tune met the spec."""
    path = directory / "gains.yaml"
    structure = _structure(path)
    record = read_gains_file(path, structure, plausible=True)  # the spec's ranges and breakpoint budget
    design = controller_design(record, structure, path)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    schedule = gain_schedule(record, structure, design=design, gains_sha256=digest, check=check)
    return schedule, gains_verdict(record)[0]


_RECORDED_CHECK = re.compile(r'(?:tuner check: |"check": ")(passed|failed|not checked)')


def export_problems(directory: Path) -> list[str]:
    """One line for each export in ``directory`` that does not match its ``gains.yaml``.

    An export matches when it records the sha256 of the current ``gains.yaml`` bytes
    and its text is what ``tuner export`` writes from that file today with the check's
    state the export recorded (a check run since does not make an export stale);
    ``schedule.csv``, which records no metadata, matches when its text is.
    """
    directory = Path(directory)
    path = directory / "gains.yaml"
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    problems = []
    made: dict[str, GainSchedule | TunerError] = {}
    for filename, writer in FORMATS.values():
        target = directory / filename
        if not target.is_file():
            continue
        text = target.read_bytes().decode("utf-8", errors="replace")
        found = re.search(r"gains_sha256\W+([0-9a-f]{64})", text)
        if found is None and filename != "schedule.csv":  # the CSV is the table alone: its text decides
            problems.append(f"{target}: records no gains_sha256; re-run tuner export {directory}")
            continue
        if found is not None and found.group(1) != digest:
            problems.append(
                f"{target}: made from a gains.yaml of sha256 {found.group(1)[:12]}..., but {path} has "
                f"{digest[:12]}...; re-run tuner export {directory}"
            )
            continue
        recorded = _RECORDED_CHECK.search(text)
        check = recorded.group(1) if recorded is not None else "passed"
        if check not in made:
            try:
                made[check] = _read(directory, check)[0]
            except TunerError as error:
                made[check] = error
        schedule = made[check]
        if isinstance(schedule, TunerError):
            problems.append(f"{target}: cannot be re-made from {path} ({schedule})")
        elif writer(schedule) != text:
            problems.append(f"{target}: differs from what tuner export writes from {path}; re-run tuner export")
    return problems


@dataclass(frozen=True)
class ExportOutcome:
    """What :func:`export_schedule` did.

    ``written``: the files written (none when refused); ``verified``: whether the gains
    are verified (tune met and ``tuner check`` passed them); ``refused``: why nothing was
    written, or None; ``verdict``: the verdict in words, for a message; ``check``: the
    check's state and its reason (:class:`CheckStatus`).
    """

    written: tuple[Path, ...]
    verified: bool
    refused: str | None
    verdict: str
    check: CheckStatus


def export_schedule(directory: Path, formats: str | Sequence[str], *, allow_unverified: bool = False) -> ExportOutcome:
    """Write the schedule of ``directory/gains.yaml`` in each of ``formats``.

    Only verified gains are exported: those whose tune met its spec and that
    ``directory/check.json`` says ``tuner check`` passed (a record of other gains, or
    none, is "not checked"). Others are refused (nothing written) unless
    ``allow_unverified``, which writes them with the verdict and the check's state in
    every file but the CSV. Prints nothing.

    Raises
    ------
    TunerError
        The formats, the gains file or check.json is not valid, or a file cannot be
        written; raised before anything is written.
    """
    directory = Path(directory)
    names = parse_formats(formats if isinstance(formats, str) else ",".join(formats))
    schedule, met = _read(directory, "not checked")  # gains.yaml first: its faults are the first to name
    status = check_status(directory)
    schedule = replace(schedule, check=status.state, verified=met and status.passed)
    verdict = f"verdict met, {status.reason}" if met else f"verdict {_words(schedule)}"
    if not schedule.verified and not allow_unverified:
        refused = (
            f"{directory / 'gains.yaml'}: {verdict}; only gains whose tune met the spec and that tuner check "
            "passed are exported (--allow-unverified writes them, marked not verified in every file)"
        )
        return ExportOutcome((), False, refused, verdict, status)
    texts = {directory / FORMATS[name][0]: FORMATS[name][1](schedule) for name in names}
    update_directory(directory, {path.name: text for path, text in texts.items()})  # all files or none
    return ExportOutcome(tuple(texts), schedule.verified, None, verdict, status)


def _words(schedule: GainSchedule) -> str:
    """A tune's verdict that is not met, as gains.yaml spells it, with its reasons, for a message."""
    reasons = "; ".join(schedule.verdict_reasons)
    return "not_met" + (f" ({reasons})" if reasons else "")

"""The gains file ``DIR/gains.yaml``: its one schema (:class:`GainsRecord`), written
(:func:`gains_yaml`) and read back with its provenance (:func:`read_gains_file`).

The design fills a :class:`GainsRecord` with plain data (tuner.design.gains_files) and
:func:`gains_yaml` writes it, every float through the one codec
(:mod:`tuner.core.numbers`), in the order of :data:`GAINS_FILE_KEYS`; the reader
returns the same record, so ``read_gains_file(write(record))`` is ``record`` with its
floats as the file holds them (:func:`tuner.core.numbers.document_value`).

Read through :func:`tuner.core.reader.read_yaml` (size, encoding, plain YAML), then
validated here: every gain finite and positive (and, for the commands that compute
with it, inside the spec's plausible range), the schedule a list of breakpoints at
strictly increasing finite speeds, and the provenance fields that reach generated
files (``spec_name``, ``tool_version``, ``structure``, ``topology``, ``spec_sha256``)
of the shape ``tuner tune`` writes (and ``spec_path``, the spec file as given to it).
Keys the tool does not read are kept in ``metadata`` untouched. A results directory
names its spec: :func:`another_spec` tells another spec's results apart from
this spec's changed since.

Held to the spec's ranges and work budget (a breakpoint at 0.001 km/h would have
the gate ask for a 1.29 GiB array), before any simulation: with ``plausible``, every
breakpoint's speed lies in the range of ``operating.speeds_kmh`` (:data:`SPEED_RANGE`)
and a schedule has at most :data:`~tuner.spec.budget.MAX_BREAKPOINTS` breakpoints; with a
``spec``, every breakpoint is also at least :func:`tuner.spec.budget.minimum_speed_kmh`, so
no run the commands drive at a scheduled speed is longer than the budget lets one of
the spec's own speeds be. :func:`held_to_range` holds any other number read from a
results directory to a spec field's range.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated

import yaml
from pydantic import BaseModel

from tuner.core.errors import GainsError, StaleResultError
from tuner.core.numbers import document_value, required_number
from tuner.core.reader import clean, quote, read_yaml
from tuner.spec.budget import MAX_BREAKPOINTS, MAX_RUN_SAMPLES, minimum_speed_kmh
from tuner.spec.schema import GAIN_KEYS, Operating, Spec, Structure, Topology, check_gain_values, spec_sha256
from tuner.spec.validation import Plausible, nearest, plausible_of

__all__ = [
    "GainsRecord",
    "GAINS_FILE_KEYS",
    "gains_yaml",
    "MAX_SCHEDULE_ROWS",
    "SPEED_RANGE",
    "field_range",
    "held_to_range",
    "LEGACY_YAML_DIGITS",
    "same_as_written",
    "read_gains_document",
    "read_gains_file",
    "verify_provenance",
    "recorded_spec",
    "another_spec",
    "require_this_spec",
]

# a tuned schedule has at most MAX_BREAKPOINTS rows; a hand-made one gets room for more
MAX_SCHEDULE_ROWS = 4 * MAX_BREAKPOINTS
_TEXT_FIELDS = {
    # the spec's own name rule (tuner.spec.schema.Spec.name)
    "spec_name": (re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}"), "a spec name (letters, digits, _ . -)"),
    "tool_version": (re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,39}"), "a version such as 0.1.0"),
    "spec_sha256": (re.compile(r"[0-9a-f]{64}"), "64 lowercase hex digits"),
    "spec_path": (re.compile(r"[^\x00-\x1f\x7f]{1,1000}"), "the spec file's path as given to tuner tune"),
}


def field_range(model: type[BaseModel], name: str) -> Plausible:
    """The plausible range of the spec model's numeric field ``name`` (of a list's items too)."""
    info = model.model_fields[name]
    found = plausible_of(Annotated[info.annotation, *info.metadata]) if info.metadata else plausible_of(info.annotation)
    if found is None:
        raise KeyError(f"{model.__name__}.{name} has no plausible range")
    return found


SPEED_RANGE = field_range(Operating, "speeds_kmh")
"""The range of a spec's grid speeds (km/h), which a schedule's breakpoints are held to."""


def held_to_range(value: object, plausible: Plausible, where: str) -> float:
    """``value`` as a float, or :class:`GainsError` ``where: expected <range> (<reason>), got ...``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise GainsError(plausible.refusal(where, value))
    try:
        number = float(value)
    except OverflowError:  # an integer past the largest double
        raise GainsError(plausible.refusal(where, value)) from None
    if not plausible.contains(number) or (plausible.integer and number != int(number)):
        raise GainsError(plausible.refusal(where, value))
    return number


LEGACY_YAML_DIGITS = 10
"""Significant digits of the numbers of a gains.yaml written before every number was
written to read back exactly (``tuner tune`` now writes each float's shortest repr)."""


def same_as_written(value: float, written: float, digits: int = LEGACY_YAML_DIGITS) -> bool:
    """``value`` (from one file) is ``written`` (read from another): equal, or, for a file
    of the older format, equal once printed to the ``digits`` significant digits it kept.

    Parameters
    ----------
    value
        The number as one file holds it, every digit (figures.json, a breakpoint).
    written
        The number read back from the file that may have rounded it.
    digits
        The significant digits the older format of ``written``'s file kept.
    """
    return value == written or float(f"{value:.{digits}g}") == written


@dataclass(frozen=True)
class GainsRecord:
    """What a gains file holds: the gains, the spec's hash, the schedule if any, the
    file's own ``structure:`` if it has one, and every other top-level entry
    (provenance, verdict, the solver's record, ...: :data:`GAINS_FILE_KEYS`) as plain
    data in ``metadata``."""

    gains: dict[str, float]
    spec_sha256: str | None = None
    schedule: tuple[dict[str, float], ...] = ()
    metadata: dict[str, object] = field(default_factory=dict)
    structure: Structure | None = None


GAINS_FILE_KEYS = (
    "gains",
    "spec_sha256",
    "spec_name",
    "spec_path",
    "tool_version",
    "software",
    "structure",
    "topology",
    "verdict",
    "verdict_reasons",
    "controller",
    "solver",
    "schedule",
    "schedule_record",
    "at_bounds",
    "trust",
    "robustness",
    "gate_models",
    "stability",
    "highest_feasible_speed",
    "warnings",
)
"""The top-level entries of ``gains.yaml`` in the order they are written (docs/results.md);
an entry of ``metadata`` not named here follows them, in its own order."""


def gains_yaml(record: GainsRecord) -> str:
    """``gains.yaml`` of ``record``: its entries in the order of :data:`GAINS_FILE_KEYS`
    (an absent ``spec_sha256``, ``structure`` or ``schedule`` left out), every float
    written to read back to the same double (:func:`tuner.core.numbers.document_value`)."""
    entries: dict[str, object] = {key: value for key, value in record.metadata.items() if key not in _OWN_KEYS}
    entries["gains"] = dict(record.gains)
    if record.spec_sha256 is not None:
        entries["spec_sha256"] = record.spec_sha256
    if record.structure is not None:
        entries["structure"] = record.structure.value
    if record.schedule:
        entries["schedule"] = [dict(row) for row in record.schedule]
    known = [key for key in GAINS_FILE_KEYS if key in entries]
    ordered = {key: entries[key] for key in [*known, *(key for key in entries if key not in GAINS_FILE_KEYS)]}
    return yaml.safe_dump(document_value(ordered), sort_keys=False)


_OWN_KEYS = ("gains", "spec_sha256", "schedule", "structure")  # the record's own fields, not its metadata


def _positive_gains(entry: object, structure: Structure, where: str) -> dict[str, float]:
    if not isinstance(entry, dict):
        raise GainsError(f"{where}: expected a mapping of gain names to numbers, got {type(entry).__name__}")
    expected = GAIN_KEYS[structure]
    for key in entry:
        if key not in expected and key != "speed_kmh":
            name, close = clean(str(key), 40), nearest(str(key), list(expected))
            hint = f"did you mean {close}?" if close else f"expected {', '.join(expected)}"
            raise GainsError(f"{where}.{name}: unknown gain for {structure.value}; {hint}")
    gains = {}
    for key in expected:
        if key not in entry:
            raise GainsError(f"{where}.{key}: missing gain for {structure.value}")
        gains[key] = required_number(entry[key], f"{where}.{key}", GainsError, "a positive number", positive=True)
    return gains


def _plausible(gains: dict[str, float], where: str) -> None:
    try:
        check_gain_values(gains, where)
    except ValueError as error:
        raise GainsError(str(error)) from None


def _slowest(spec: Spec, lengths_m: Sequence[float] | None) -> tuple[float, str]:
    """The budget's minimum speed (km/h) and the words of its limit for a message."""
    slowest = minimum_speed_kmh(spec, lengths_m)
    scale = min([1.0, *(spec.robustness.speed_scale if spec.robustness is not None else [])])
    driven = f", driven at x{scale:g} in the robustness box" if scale < 1 else ""
    return slowest, (
        f"a speed of at least {slowest:.4g} km/h, the slowest at which the longest run{driven} fits the work "
        f"budget of {MAX_RUN_SAMPLES} periods of {spec.controller.sample_time_s:g} s"
    )


def _schedule(
    value: object, structure: Structure, name: str, plausible: bool, slowest: tuple[float, str] | None = None
) -> tuple[dict[str, float], ...]:
    if value is None:
        return ()
    if not isinstance(value, list):
        raise GainsError(f"{name}: schedule: expected a list of breakpoints, got {quote(value)}")
    if len(value) > MAX_SCHEDULE_ROWS:
        raise GainsError(f"{name}: schedule: {len(value)} breakpoints, more than the {MAX_SCHEDULE_ROWS} accepted")
    if plausible and len(value) > MAX_BREAKPOINTS:
        raise GainsError(
            f"{name}: schedule: {len(value)} breakpoints, more than the {MAX_BREAKPOINTS} a schedule may have "
            "(the work budget)"
        )
    rows: list[dict[str, float]] = []
    for index, row in enumerate(value):
        where = f"{name}: schedule[{index}]"
        entry = _positive_gains(row, structure, where)
        if plausible:
            _plausible(entry, where)
        speed = required_number(
            row.get("speed_kmh"), f"{where}.speed_kmh", GainsError, "a positive, finite speed (km/h)", positive=True
        )
        if plausible:
            held_to_range(speed, SPEED_RANGE, f"{where}.speed_kmh")
        if slowest is not None and speed < slowest[0]:
            raise GainsError(f"{where}.speed_kmh: expected {slowest[1]}, got {quote(row.get('speed_kmh'))}")
        if rows and speed <= rows[-1]["speed_kmh"]:
            raise GainsError(
                f"{where}.speed_kmh: expected strictly increasing speeds, got {speed:g} after "
                f"{rows[-1]['speed_kmh']:g} km/h in schedule[{index - 1}]"
            )
        rows.append({"speed_kmh": speed, **entry})
    return tuple(rows)


def _checked_metadata(data: dict, name: str) -> None:
    for key, (pattern, expected) in _TEXT_FIELDS.items():
        value = data.get(key)
        if value is not None and not (isinstance(value, str) and pattern.fullmatch(value)):
            raise GainsError(f"{name}: {key}: expected {expected}, got {quote(value)}")
    topology = data.get("topology")
    accepted = ", ".join(topology.value for topology in Topology)
    if topology is not None and not (isinstance(topology, str) and topology in {item.value for item in Topology}):
        raise GainsError(f"{name}: topology: expected one of {accepted}, got {quote(topology)}")


def _file_structure(data: dict, name: str) -> Structure | None:
    value = data.get("structure")
    if value is None:
        return None
    accepted = ", ".join(structure.value for structure in Structure)
    if not isinstance(value, str) or value not in {structure.value for structure in Structure}:
        raise GainsError(f"{name}: structure: expected one of {accepted}, got {quote(value)}")
    return Structure(value)


def read_gains_document(path: str | Path) -> object:
    """The parsed plain YAML of a gains file, not yet validated as gains.

    Raises
    ------
    GainsError
        Anything :func:`tuner.core.reader.read_yaml` refuses, naming the file.
    """
    return read_yaml(path, "gains file", GainsError)


def read_gains_file(
    path: str | Path,
    structure: Structure | None = None,
    *,
    plausible: bool = False,
    spec: Spec | None = None,
    run_lengths_m: Sequence[float] | None = None,
) -> GainsRecord:
    """Read and validate a gains file for a controller of ``structure``.

    Parameters
    ----------
    path
        The gains file.
    structure
        The controller's structure, which decides the gain keys; ``None``: the file's
        own ``structure:`` entry, which must then be present.
    plausible
        Also hold every gain to the spec's plausible range
        (:func:`tuner.spec.schema.check_gain_values`), every breakpoint's speed to
        :data:`SPEED_RANGE` and the schedule to :data:`~tuner.spec.budget.MAX_BREAKPOINTS`.
    spec
        The spec the commands simulate with: implies ``plausible``, and holds every
        breakpoint to the budget's :func:`~tuner.spec.budget.minimum_speed_kmh`.
    run_lengths_m
        The run lengths (m) the command drives, when they are not the spec's curves'
        (a route's curves).

    The file's own ``structure:``, when it has one, must be ``structure``.

    Raises
    ------
    GainsError
        The file is unreadable; a gain is absent, unknown, not a finite positive number
        (or, with ``plausible``, outside its range); the schedule is not a list of at most
        :data:`MAX_SCHEDULE_ROWS` breakpoints at strictly increasing finite speeds (with
        ``plausible`` or ``spec``, past the ranges and budget above); or a provenance
        field is not of the shape ``tuner tune`` writes. The message names the file, the
        key and the limit.
    """
    path = Path(path)
    plausible = plausible or spec is not None
    name = clean(str(path), 200)
    data = read_gains_document(path)
    if not isinstance(data, dict) or "gains" not in data:
        kind = type(data).__name__ if not isinstance(data, dict) else "a mapping without one"
        raise GainsError(f"{name}: expected a mapping with a 'gains' entry, got {kind}")
    own = _file_structure(data, name)
    if structure is not None and own is not None and own is not structure:
        raise GainsError(
            f"{name}: structure: the file holds {own.value} gains, the spec's controller is {structure.value}"
        )
    if structure is None:
        if own is None:
            accepted = ", ".join(structure.value for structure in Structure)
            raise GainsError(f"{name}: structure: missing; expected one of {accepted}")
        structure = own
    _checked_metadata(data, name)
    gains = _positive_gains(data["gains"], structure, f"{name}: gains")
    if plausible:
        _plausible(gains, f"{name}: gains")
    slowest = _slowest(spec, run_lengths_m) if spec is not None else None
    schedule = _schedule(data.get("schedule"), structure, name, plausible, slowest)
    metadata = {key: value for key, value in data.items() if key not in _OWN_KEYS}
    return GainsRecord(gains, data.get("spec_sha256"), schedule, metadata, own)


def verify_provenance(record: GainsRecord, gains_path: Path, spec_path: Path, spec_name: str | None = None) -> str:
    """The spec's sha256, after checking that ``record`` was tuned from it.

    Parameters
    ----------
    spec_name
        The spec's ``name``: a record of another name is another spec's results, told
        apart from this spec's changed since (:func:`another_spec`).

    Raises
    ------
    StaleResultError
        The gains file names another spec (both are named), or its ``spec_sha256`` is
        missing or differs (both hashes are named: re-run ``tuner tune``).
    """
    if spec_name is not None:
        require_this_spec(gains_path, spec_name, spec_path)
    current = spec_sha256(spec_path)
    if record.spec_sha256 != current:
        tuned = f"spec sha256 {record.spec_sha256}" if record.spec_sha256 else "a spec it records no sha256 of"
        raise StaleResultError(
            f"{gains_path}: tuned from {tuned}, but {spec_path} now has {current}; re-run tuner tune"
        )
    return current


def recorded_spec(gains_path: Path) -> tuple[str, str | None] | None:
    """The spec a gains file says it was tuned from: its name and its path as given to
    ``tuner tune`` (``None`` for a file that does not record it), or ``None`` when the file
    is absent, unreadable or names no valid spec (the readers then say why)."""
    try:
        data = read_gains_document(gains_path)
    except GainsError:
        return None
    if not isinstance(data, dict):
        return None
    name, path = data.get("spec_name"), data.get("spec_path")
    name_pattern, path_pattern = _TEXT_FIELDS["spec_name"][0], _TEXT_FIELDS["spec_path"][0]
    if not (isinstance(name, str) and name_pattern.fullmatch(name)):
        return None
    return name, path if isinstance(path, str) and path_pattern.fullmatch(path) else None


def another_spec(gains_path: Path, spec_name: str, spec_path: Path) -> str | None:
    """Whether ``gains_path`` holds the results of a spec other than ``spec_name``: ``None``
    when it names this spec (changed since or not) or none, else the words naming both
    specs, the other by the name and path its gains file records: ``the results of spec
    cityx (specs/cityx.yaml), not of spec t2000 (specs/t2000.yaml)``."""
    recorded = recorded_spec(gains_path)
    if recorded is None or recorded[0] == spec_name:
        return None
    this = _spec_words(spec_name, str(spec_path))
    return f"the results of {_spec_words(*recorded)}, not of {this}"


def require_this_spec(gains_path: Path, spec_name: str, spec_path: Path) -> None:
    """Refuse the results of another spec (:func:`another_spec`), before reading them
    against this spec's ranges.

    Raises
    ------
    StaleResultError
        The gains file names another spec; the message names both, and the remedy.
    """
    message = another_spec(gains_path, spec_name, spec_path)
    if message is not None:
        raise StaleResultError(
            f"{gains_path}: {message}; check them with their own spec, or tune this one "
            f"(tuner tune {clean(str(spec_path), 200)})"
        )


def _spec_words(name: str, path: object) -> str:
    """``spec t2000 (specs/t2000.yaml)``, or ``spec t2000`` without a path."""
    return f"spec {name}" + (f" ({clean(path, 200)})" if isinstance(path, str) else "")

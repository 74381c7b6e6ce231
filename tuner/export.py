"""``tuner export DIR --format json,csv,c,st``: the gain schedule for the controller.

Reads ``DIR/gains.yaml`` (its ``structure:`` picks the gain keys), builds every
requested file's text first, so bad input writes nothing, then swaps them into DIR
together (all or none): ``schedule.json``, ``schedule.csv``, ``schedule.h``, ``schedule.st``.

A gains file without a ``schedule:`` (or with an empty one) holds fixed gains; they are
exported as a schedule with a single breakpoint at 0 km/h, which the interpolation
turns into the same gains at every speed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from tuner.errors import GainsError, TunerError
from tuner.results import GainsRecord, read_gains_document, read_gains_file
from tuner.spec import GAIN_KEYS, Structure
from tuner.writers.atomic import update_directory
from tuner.writers.schedule import (
    GainSchedule,
    schedule_c_header,
    schedule_csv,
    schedule_json,
    schedule_structured_text,
)

__all__ = ["FORMATS", "parse_formats", "gain_schedule", "interpolate_gains", "run_export"]

FORMATS: dict[str, tuple[str, Callable[[GainSchedule], str]]] = {
    "json": ("schedule.json", schedule_json),
    "csv": ("schedule.csv", schedule_csv),
    "c": ("schedule.h", schedule_c_header),
    "st": ("schedule.st", schedule_structured_text),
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
    data = read_gains_document(path)
    accepted = ", ".join(structure.value for structure in Structure)
    if not isinstance(data, dict) or "structure" not in data:
        raise GainsError(f"{path}: structure: missing; expected one of {accepted}")
    try:
        return Structure(data["structure"])
    except ValueError:
        raise GainsError(f"{path}: structure: expected one of {accepted}, got {data['structure']!r}") from None


def _text(value: object) -> str | None:
    return None if value is None else str(value)


def gain_schedule(record: GainsRecord, structure: Structure) -> GainSchedule:
    """The schedule of a gains record; fixed gains become one breakpoint at 0 km/h."""
    rows = record.schedule or ({"speed_kmh": 0.0, **record.gains},)
    keys = GAIN_KEYS[structure]
    return GainSchedule(
        structure=structure,
        breakpoints_kmh=tuple(row["speed_kmh"] for row in rows),
        gains={key: tuple(row[key] for row in rows) for key in keys},
        spec_sha256=record.spec_sha256,
        tool_version=_text(record.metadata.get("tool_version")),
        spec_name=_text(record.metadata.get("spec_name")),
        topology=_text(record.metadata.get("topology")),
    )


def interpolate_gains(schedule: Sequence[Mapping[str, float]], speed_kmh: float) -> dict[str, float]:
    """The gains at ``speed_kmh`` (km/h) of a schedule of ``{speed_kmh, <gain keys>}`` rows.

    Linear between breakpoints, clamped to the first and last breakpoint outside them;
    a speed that is not a number gets the first breakpoint's gains. The same operations,
    in the same order, as the generated C (``tuner_gains_at``) and structured text
    (``FB_TunerSchedule``), so all three agree to the last bit on IEEE doubles.

    Parameters
    ----------
    schedule
        Rows with strictly increasing ``speed_kmh`` (km/h), as ``GainsRecord.schedule``.
    speed_kmh
        Vehicle speed (km/h).

    Returns
    -------
    dict
        Each gain key of the rows (all but ``speed_kmh``) and its interpolated value.

    Raises
    ------
    GainsError
        The schedule is empty.
    """
    if not schedule:
        raise GainsError("schedule: expected at least one breakpoint, got none")
    speeds = [row["speed_kmh"] for row in schedule]
    lower = upper = 0
    fraction = 0.0
    if speed_kmh >= speeds[-1]:
        lower = upper = len(speeds) - 1
    elif speed_kmh > speeds[0]:
        while speed_kmh >= speeds[lower + 1]:
            lower += 1
        upper = lower + 1
        fraction = (speed_kmh - speeds[lower]) / (speeds[upper] - speeds[lower])
    below, above = schedule[lower], schedule[upper]
    return {key: below[key] + fraction * (above[key] - below[key]) for key in below if key != "speed_kmh"}


def run_export(directory: Path, formats: str) -> int:
    """Write the schedule of ``directory/gains.yaml`` in each of ``formats``; returns 0.

    Prints one line per file written. Raises :class:`TunerError` (exit 2 in the CLI)
    before writing anything when the formats or the gains file are not valid.
    """
    directory = Path(directory)
    names = parse_formats(formats)
    path = directory / "gains.yaml"
    structure = _structure(path)
    schedule = gain_schedule(read_gains_file(path, structure), structure)
    texts = {FORMATS[name][0]: FORMATS[name][1](schedule) for name in names}
    update_directory(directory, texts)  # all files or none
    for file_name in texts:
        print(f"wrote {directory / file_name}")
    return 0

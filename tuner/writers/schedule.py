"""Writers of a gain schedule: JSON, CSV, a C99 header and IEC 61131-3 structured text.

Each writer is pure: it takes a :class:`GainSchedule` and returns the file's text. The
C and structured-text writers emit the same clamped linear interpolation as
:func:`tuner.export.interpolate_gains`, operation for operation:

- at or above the last breakpoint: the last breakpoint's gains;
- at or below the first breakpoint (or a speed that is not a number): the first's;
- otherwise, with ``lower`` the last breakpoint at or below the speed and
  ``upper = lower + 1``, ``fraction = (v - v[lower]) / (v[upper] - v[lower])`` and
  ``gain = gain[lower] + fraction * (gain[upper] - gain[lower])``.

Numbers are written so that they read back to the same double: ``repr`` in JSON and
CSV, ``%.17g`` (with a decimal point, as C and IEC literals want) in C and ST.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
from dataclasses import dataclass

from tuner.spec import GAIN_KEYS, Structure

__all__ = [
    "INTERPOLATION",
    "GainSchedule",
    "schedule_json",
    "schedule_csv",
    "schedule_c_header",
    "schedule_structured_text",
]

INTERPOLATION = "linear, clamped at the ends"


@dataclass(frozen=True)
class GainSchedule:
    """A gain schedule ready to write, with its provenance.

    Parameters
    ----------
    structure
        Controller structure; its gain keys, in order, are the schedule's columns.
    breakpoints_kmh
        Strictly increasing, finite, non-negative speeds (km/h).
    gains
        For each gain key of ``structure``, one finite value per breakpoint.
    spec_sha256, tool_version, spec_name, topology
        Provenance from ``gains.yaml``; ``None`` where the file does not say.
    """

    structure: Structure
    breakpoints_kmh: tuple[float, ...]
    gains: dict[str, tuple[float, ...]]
    spec_sha256: str | None = None
    tool_version: str | None = None
    spec_name: str | None = None
    topology: str | None = None

    def __post_init__(self) -> None:
        speeds = self.breakpoints_kmh
        if not speeds:
            raise ValueError("breakpoints_kmh: expected at least one breakpoint, got none")
        if not all(math.isfinite(v) and v >= 0 for v in speeds):
            raise ValueError(f"breakpoints_kmh: expected finite non-negative speeds, got {list(speeds)}")
        if any(b <= a for a, b in itertools.pairwise(speeds)):
            raise ValueError(f"breakpoints_kmh: expected strictly increasing speeds, got {list(speeds)}")
        if tuple(self.gains) != self.keys:
            raise ValueError(f"gains: expected the keys {', '.join(self.keys)}, got {', '.join(self.gains)}")
        for key, values in self.gains.items():
            if len(values) != len(speeds) or not all(math.isfinite(v) for v in values):
                raise ValueError(f"gains.{key}: expected {len(speeds)} finite values, got {list(values)}")

    @property
    def keys(self) -> tuple[str, ...]:
        """The gain keys of the structure, in the spec's order."""
        return GAIN_KEYS[self.structure]

    @property
    def points(self) -> int:
        """Number of breakpoints."""
        return len(self.breakpoints_kmh)


def _literal(value: float) -> str:
    """``%.17g`` with a decimal point: a double literal in C and a REAL literal in IEC 61131-3."""
    text = f"{value:.17g}"
    mantissa, _, exponent = text.partition("e")
    if "." not in mantissa:
        mantissa += ".0"
    return mantissa + (f"E{exponent}" if exponent else "")


def _provenance(schedule: GainSchedule) -> list[str]:
    from tuner import __version__

    if schedule.points == 1:
        points = "1 breakpoint (fixed gains: the same at every speed)"
    else:
        points = f"{schedule.points} breakpoints (km/h)"
    return [
        f"spec: {schedule.spec_name or 'unknown'}",
        f"spec_sha256: {schedule.spec_sha256 or 'unknown'}",
        f"tuned by tuner {schedule.tool_version or 'unknown'}, exported by tuner {__version__}",
        f"structure: {schedule.structure.value}, topology: {schedule.topology or 'unknown'}",
        f"{points}, interpolation: {INTERPOLATION}",
    ]


def schedule_json(schedule: GainSchedule) -> str:
    """``schedule.json``: breakpoints (km/h) and one list of values per gain key."""
    document = {
        "structure": schedule.structure.value,
        "spec_sha256": schedule.spec_sha256,
        "breakpoints_kmh": list(schedule.breakpoints_kmh),
        "gains": {key: list(values) for key, values in schedule.gains.items()},
        "interpolation": INTERPOLATION,
    }
    return json.dumps(document, indent=2) + "\n"


def schedule_csv(schedule: GainSchedule) -> str:
    """``schedule.csv``: header ``speed_kmh,<gain keys>``, one row per breakpoint, full precision."""
    stream = io.StringIO()
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(["speed_kmh", *schedule.keys])
    for index, speed in enumerate(schedule.breakpoints_kmh):
        writer.writerow([repr(speed), *(repr(schedule.gains[key][index]) for key in schedule.keys)])
    return stream.getvalue()


def _c_array(name: str, values: tuple[float, ...]) -> str:
    return f"static const double {name}[TUNER_SCHEDULE_POINTS] = {{{', '.join(map(_literal, values))}}};"


def schedule_c_header(schedule: GainSchedule) -> str:
    """``schedule.h``: C99, no dynamic memory, no libm; ``tuner_gains_at(speed_kmh)`` interpolates."""
    lines = ["/* schedule.h: gain schedule of the tram active-steering controller, written by `tuner export`."]
    lines += [f" * {line}" for line in _provenance(schedule)]
    lines += [
        " * Regenerate rather than edit. */",
        "#ifndef TUNER_SCHEDULE_H",
        "#define TUNER_SCHEDULE_H",
        "",
        f"#define TUNER_SCHEDULE_POINTS {schedule.points}",
        "",
        "/* breakpoints, km/h, strictly increasing */",
        _c_array("tuner_speed_kmh", schedule.breakpoints_kmh),
        *(_c_array(f"tuner_{key}", schedule.gains[key]) for key in schedule.keys),
        "",
        "typedef struct {",
        *(f"    double {key};" for key in schedule.keys),
        "} tuner_gains_t;",
        "",
        "/* The gains at speed_kmh (km/h): linear between breakpoints, clamped to the first and",
        " * last breakpoint outside them (a speed that is not a number gets the first). */",
        "static inline tuner_gains_t tuner_gains_at(double speed_kmh)",
        "{",
        "    tuner_gains_t gains;",
        "    int lower = 0;",
        "    int upper = 0;",
        "    double fraction = 0.0;",
        "    if (speed_kmh >= tuner_speed_kmh[TUNER_SCHEDULE_POINTS - 1]) {",
        "        lower = TUNER_SCHEDULE_POINTS - 1;",
        "        upper = lower;",
        "    } else if (speed_kmh > tuner_speed_kmh[0]) {",
        "        while (speed_kmh >= tuner_speed_kmh[lower + 1]) {",
        "            ++lower;",
        "        }",
        "        upper = lower + 1;",
        "        fraction = (speed_kmh - tuner_speed_kmh[lower]) / (tuner_speed_kmh[upper] - tuner_speed_kmh[lower]);",
        "    }",
        *(
            f"    gains.{key} = tuner_{key}[lower] + fraction * (tuner_{key}[upper] - tuner_{key}[lower]);"
            for key in schedule.keys
        ),
        "    return gains;",
        "}",
        "",
        "#endif /* TUNER_SCHEDULE_H */",
    ]
    return "\n".join(lines) + "\n"


def _st_array(name: str, values: tuple[float, ...]) -> str:
    return f"    {name} : ARRAY[0..{len(values) - 1}] OF LREAL := [{', '.join(map(_literal, values))}];"


def schedule_structured_text(schedule: GainSchedule) -> str:
    """``schedule.st``: IEC 61131-3 ``ST_TunerGains`` and ``FB_TunerSchedule`` (input ``speed_kmh``, km/h).

    Identifiers in ST are case-insensitive, so the tables carry a ``_table`` suffix to
    keep them apart from the outputs of the same name.
    """
    last = schedule.points - 1
    lines = ["(* schedule.st: gain schedule of the tram active-steering controller, written by `tuner export`."]
    lines += [f"   {line}" for line in _provenance(schedule)]
    lines += [
        "   Regenerate rather than edit. *)",
        "",
        "TYPE ST_TunerGains :",
        "STRUCT",
        *(f"    {key} : LREAL;" for key in schedule.keys),
        "END_STRUCT",
        "END_TYPE",
        "",
        "FUNCTION_BLOCK FB_TunerSchedule",
        "VAR_INPUT",
        "    speed_kmh : LREAL; (* vehicle speed, km/h *)",
        "END_VAR",
        "VAR_OUTPUT",
        *(f"    {key} : LREAL;" for key in schedule.keys),
        "    gains : ST_TunerGains; (* the same gains as one structure *)",
        "END_VAR",
        "VAR CONSTANT",
        "    (* breakpoints, km/h, strictly increasing *)",
        _st_array("speed_kmh_table", schedule.breakpoints_kmh),
        *(_st_array(f"{key}_table", schedule.gains[key]) for key in schedule.keys),
        "END_VAR",
        "VAR",
        "    i : INT;",
        "    lower : INT;",
        "    upper : INT;",
        "    fraction : LREAL;",
        "END_VAR",
        "",
        "(* linear between breakpoints, clamped to the first and last outside them *)",
        "lower := 0;",
        "upper := 0;",
        "fraction := 0.0;",
        f"IF speed_kmh >= speed_kmh_table[{last}] THEN",
        f"    lower := {last};",
        f"    upper := {last};",
        "ELSIF speed_kmh > speed_kmh_table[0] THEN",
        f"    FOR i := 1 TO {last} DO",
        "        IF speed_kmh < speed_kmh_table[i] THEN",
        "            upper := i;",
        "            EXIT;",
        "        END_IF;",
        "    END_FOR;",
        "    lower := upper - 1;",
        "    fraction := (speed_kmh - speed_kmh_table[lower]) / (speed_kmh_table[upper] - speed_kmh_table[lower]);",
        "END_IF;",
        *(
            f"{key} := {key}_table[lower] + fraction * ({key}_table[upper] - {key}_table[lower]);"
            for key in schedule.keys
        ),
        *(f"gains.{key} := {key};" for key in schedule.keys),
        "END_FUNCTION_BLOCK",
    ]
    return "\n".join(lines) + "\n"

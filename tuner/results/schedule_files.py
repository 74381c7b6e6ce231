"""Writers of a gain schedule: JSON, CSV, a C99 header and IEC 61131-3 structured text.

Each writer is pure: it takes a :class:`GainSchedule` and returns the file's text. The
C and structured-text writers emit the same clamped linear interpolation as
:func:`tuner.results.interpolation.interpolate`, operation for operation:

- at or above the last breakpoint: the last breakpoint's gains;
- at or below the first breakpoint (or a speed that is not a number): the first's;
- otherwise, with ``lower`` the last breakpoint at or below the speed and
  ``upper = lower + 1``, ``fraction = (v - v[lower]) / (v[upper] - v[lower])`` and
  ``gain = gain[lower] + fraction * (gain[upper] - gain[lower])``.

With the controller's design (:class:`~tuner.results.controller_code.ControllerDesign`)
the header and the structured text also define its constants and a reference step
function (:mod:`tuner.results.controller_code`). ``schedule.json``, ``schedule.h`` and
``schedule.st`` name the sha256 of the ``gains.yaml`` they were made from and the verdict
of those gains (``met`` or ``not met``); ``schedule.csv`` is the table alone, its header
on its first line (its provenance is in ``schedule.json``, written beside it).

The header's numbers are ``tuner_real_t``: ``double`` unless ``TUNER_REAL`` is defined
(``-DTUNER_REAL=float`` builds the controller in single precision); every literal goes
through ``TUNER_R``, so either build compiles without a conversion warning. A header of
unverified gains stops the compiler with ``#error`` unless ``TUNER_ALLOW_UNVERIFIED`` is
defined.

Numbers are written so that they read back to the same double: ``repr`` in JSON and
CSV, ``%.17g`` (with a decimal point, as C and IEC literals want) in C and ST. Text
that comes from a file (the spec's name, versions, statuses) reaches a comment only
through :func:`safe_text`, which keeps letters, digits and ``_.+-``.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import re
from dataclasses import dataclass

from tuner.results.controller_code import (
    FLOAT_ERROR_RELATIVE,
    SIGNALS,
    ControllerDesign,
    controller_c,
    controller_structured_text,
)
from tuner.spec.schema import GAIN_KEYS, Structure

__all__ = [
    "INTERPOLATION",
    "GainSchedule",
    "safe_text",
    "schedule_json",
    "schedule_csv",
    "schedule_c_header",
    "schedule_structured_text",
]

INTERPOLATION = "linear, clamped at the ends"
_UNSAFE = re.compile(r"[^A-Za-z0-9_.+-]")
_COMMENT_UNSAFE = re.compile(r"[^A-Za-z0-9_.+\-,:;=()<>% ]")  # no '*', '/', '\\' or '?': no comment ends
_SHA256 = re.compile(r"^[0-9a-f]{64}$")


def safe_text(value: object, limit: int = 64) -> str:
    """``value`` as text fit for a C or ST comment or string: other characters become ``_``.

    ``None`` is ``unknown``; longer text is cut to ``limit`` characters.
    """
    if value is None:
        return "unknown"
    return _UNSAFE.sub("_", str(value))[:limit] or "unknown"


def _digest(value: str | None) -> str:
    return value if value is not None and _SHA256.match(value) else "unknown"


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
    gains_sha256
        sha256 of the ``gains.yaml`` bytes the schedule was read from.
    verified, verdict_reasons
        Whether the gains are verified (their tune met the spec and ``tuner check``
        passed these very gains), and why not; an unverified export says so in every
        file but the CSV.
    check
        What ``DIR/check.json`` says of the gains: ``passed``, ``failed`` or ``not
        checked`` (:func:`tuner.results.check_file.check_status`).
    design
        The controller besides its gains; without it the C and ST files hold the
        schedule only.
    """

    structure: Structure
    breakpoints_kmh: tuple[float, ...]
    gains: dict[str, tuple[float, ...]]
    spec_sha256: str | None = None
    tool_version: str | None = None
    spec_name: str | None = None
    topology: str | None = None
    gains_sha256: str | None = None
    verified: bool = True
    verdict_reasons: tuple[str, ...] = ()
    check: str = "passed"
    design: ControllerDesign | None = None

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
    def verdict(self) -> str:
        """``met`` or ``not met``."""
        return "met" if self.verified else "not met"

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
    from tuner.core.version import __version__

    if schedule.points == 1:
        points = "1 breakpoint (fixed gains: the same at every speed)"
    else:
        points = f"{schedule.points} breakpoints (km/h)"
    topology = schedule.design.topology.value if schedule.design is not None else safe_text(schedule.topology)
    return [
        f"spec: {safe_text(schedule.spec_name)}",
        f"spec_sha256: {_digest(schedule.spec_sha256)}",
        f"gains_sha256: {_digest(schedule.gains_sha256)}",
        f"verdict: {_verdict(schedule)}",
        f"tuner check: {schedule.check}",
        *([] if schedule.verified else ["NOT VERIFIED: exported with --allow-unverified"]),
        f"tuned by tuner {safe_text(schedule.tool_version)}, exported by tuner {safe_text(__version__)}",
        f"structure: {schedule.structure.value}, topology: {topology}",
        f"{points}, interpolation: {INTERPOLATION}",
    ]


def _reasons(schedule: GainSchedule) -> list[str]:
    return [_COMMENT_UNSAFE.sub("_", reason)[:300] for reason in schedule.verdict_reasons]


def _verdict(schedule: GainSchedule) -> str:
    """``met``, or ``not met`` with its reasons in brackets, fit for a comment."""
    reasons = "; ".join(_reasons(schedule))
    return schedule.verdict + (f" ({reasons})" if reasons else "")


def schedule_json(schedule: GainSchedule) -> str:
    """``schedule.json``: provenance, breakpoints (km/h) and one list of values per gain key."""
    from tuner.core.version import __version__

    document: dict[str, object] = {
        "spec_name": schedule.spec_name,
        "structure": schedule.structure.value,
        "topology": schedule.design.topology.value if schedule.design is not None else schedule.topology,
        "spec_sha256": schedule.spec_sha256,
        "gains_sha256": schedule.gains_sha256,
        "verdict": schedule.verdict,
        "verdict_reasons": list(schedule.verdict_reasons),
        "verified": schedule.verified,
        "check": schedule.check,
        "tuned_by": schedule.tool_version,
        "exported_by": __version__,
        "breakpoints_kmh": list(schedule.breakpoints_kmh),
        "gains": {key: list(values) for key, values in schedule.gains.items()},
        "interpolation": INTERPOLATION,
    }
    if schedule.design is not None:
        document["controller"] = {name.lower(): value for name, value, _ in _constants(schedule.design)}
    return json.dumps(document, indent=2) + "\n"


def schedule_csv(schedule: GainSchedule) -> str:
    """``schedule.csv``: the header ``speed_kmh,<gain keys>`` on the first line, then one row
    per breakpoint, full precision; no metadata (it is in ``schedule.json``)."""
    stream = io.StringIO()
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(["speed_kmh", *schedule.keys])
    for index, speed in enumerate(schedule.breakpoints_kmh):
        writer.writerow([repr(speed), *(repr(schedule.gains[key][index]) for key in schedule.keys)])
    return stream.getvalue()


def _constants(design: ControllerDesign) -> list[tuple[str, object, str]]:
    """The controller's named constants: name (``TUNER_`` dropped), value, comment."""
    constants: list[tuple[str, object, str]] = [
        ("SAMPLE_TIME_S", design.sample_time_s, "controller period Ts, s: call tuner_step this often"),
        ("DELAY_SAMPLES", design.delay_samples, "computational delay d, periods (inside tuner_step)"),
        ("DISCRETIZATION", design.discretization.value, "of the PI blocks and the feed-forward filter"),
        ("DISCRETIZATION_TUSTIN", int(design.discretization.value == "tustin"), "1 Tustin, 0 backward Euler"),
        ("STRUCTURE", design.structure.value, "PII, F-PI or F-PII (the paper's section 4)"),
        ("TOPOLOGY", design.topology.value, "series: u = C2(C1(e)); cascade: inner loop on theta"),
        ("CASCADE", int(design.cascade), "1: tuner_step takes theta_rad, the inner loop closes on it"),
        ("HAS_INNER_LOOP", int(design.has_inner_loop), "1: two PI blocks (kp1, ki1 outer; kp2, ki2 inner)"),
        ("HAS_FEEDFORWARD", int(design.has_feedforward), "1: beta through the feed-forward filter"),
        ("TAU_FF_S", design.tau_ff_s, "actuator time constant inside the feed-forward, s"),
        ("LEVER_FF_M", design.lever_ff_m, "actuator lever inside the feed-forward, m"),
        (
            "PREDICTS_ANGLE",
            int(design.predicts_angle),
            "1: two-degree-of-freedom cascade, eq. 17 at the stroke and its predicted angle on the inner reference",
        ),
        ("MODEL_DECAY", design.model_decay, "exp(-Ts / tau_ff): the actuator model's angle decay per period"),
        ("REFERENCE_M", 0.0, "lateral reference r, m: the error is e = r - y"),
        ("HAS_STROKE_LIMIT", int(design.stroke_limit_m is not None), "1: the command is held within the stroke limit"),
    ]
    if design.stroke_limit_m is not None:
        constants.append(
            ("STROKE_LIMIT_M", design.stroke_limit_m, "largest stroke command, m (actuator.stroke_limit_mm)")
        )
    constants.append(
        (
            "HAS_STROKE_RATE_LIMIT",
            int(design.stroke_rate_limit_m_s is not None),
            "1: the command moves at most the rate limit times Ts a period",
        )
    )
    if design.stroke_rate_limit_m_s is not None:
        constants.append(
            (
                "STROKE_RATE_LIMIT_M_S",
                design.stroke_rate_limit_m_s,
                "largest command change per period over Ts, m/s (actuator.stroke_rate_limit_mm_s)",
            )
        )
    for signal, unit, meaning in SIGNALS:
        constants.append((f"{signal}_UNIT", unit, meaning))
    constants.append(("Y_POSITIVE", "left", "sign of y: positive to the left"))
    return constants


def _c_value(value: object) -> str:
    if isinstance(value, str):
        return f'"{safe_text(value)}"'
    return _literal(value) if isinstance(value, float) else str(value)


def _c_constants(schedule: GainSchedule) -> list[str]:
    lines = [
        f'#define TUNER_GAINS_SHA256 "{_digest(schedule.gains_sha256)}" /* of the gains.yaml exported */',
        f'#define TUNER_SPEC_SHA256 "{_digest(schedule.spec_sha256)}" /* of the spec tuned */',
        f"#define TUNER_VERIFIED {int(schedule.verified)} /* 0: exported with --allow-unverified */",
    ]
    if not schedule.verified:
        lines += [
            "#ifndef TUNER_ALLOW_UNVERIFIED",
            '#error "schedule.h holds gains not verified (their tune did not meet the spec, or tuner check did not '
            "pass them; exported with --allow-unverified); "
            'define TUNER_ALLOW_UNVERIFIED to build it anyway"',
            "#endif",
        ]
    lines += [
        "",
        "/* the number type: double unless TUNER_REAL is defined (-DTUNER_REAL=float for single precision;",
        f" * measured: the float build's stroke stays within {FLOAT_ERROR_RELATIVE:g} of the largest stroke of the",
        " * double design model over a 7 s open-loop drive, README, the exported controller) */",
        "#ifndef TUNER_REAL",
        "#define TUNER_REAL double",
        "#endif",
        "typedef TUNER_REAL tuner_real_t;",
        "#define TUNER_R(value) ((tuner_real_t)(value)) /* a literal in tuner_real_t */",
    ]
    if schedule.design is None:
        return lines
    lines += ["", "/* the controller, signals in SI units: y m (positive to the left), beta rad, u m of stroke */"]
    lines += [
        f"#define TUNER_{name} {_c_value(value)} /* {comment} */"
        for name, value, comment in _constants(schedule.design)
    ]
    return lines


def _st_constants(design: ControllerDesign) -> list[str]:
    lines = []
    for name, value, comment in _constants(design):
        if isinstance(value, str):
            kind, text = "STRING", f"'{safe_text(value)}'"
        elif isinstance(value, float):
            kind, text = "LREAL", _literal(value)
        else:
            kind, text = "INT", str(value)
        lines.append(f"    TUNER_{name} : {kind} := {text}; (* {comment} *)")
    return lines


def _c_array(name: str, values: tuple[float, ...]) -> str:
    items = ", ".join(f"TUNER_R({_literal(value)})" for value in values)
    return f"static const tuner_real_t {name}[TUNER_SCHEDULE_POINTS] = {{{items}}};"


def schedule_c_header(schedule: GainSchedule) -> str:
    """``schedule.h``: C99, no dynamic memory, no libm; ``tuner_gains_at(speed_kmh)`` interpolates,
    and with the design ``tuner_init`` and ``tuner_step`` run the controller."""
    lines = ["/* schedule.h: gain schedule of the tram active-steering controller, written by `tuner export`."]
    lines += [f" * {line}" for line in _provenance(schedule)]
    lines += [
        " * Regenerate rather than edit. */",
        "#ifndef TUNER_SCHEDULE_H",
        "#define TUNER_SCHEDULE_H",
        "",
        *_c_constants(schedule),
        "",
        f"#define TUNER_SCHEDULE_POINTS {schedule.points}",
        "",
        "/* breakpoints, km/h, strictly increasing */",
        _c_array("tuner_speed_kmh", schedule.breakpoints_kmh),
        *(_c_array(f"tuner_{key}", schedule.gains[key]) for key in schedule.keys),
        "",
        "typedef struct {",
        *(f"    tuner_real_t {key};" for key in schedule.keys),
        "} tuner_gains_t;",
        "",
        "/* The gains at speed_kmh (km/h): linear between breakpoints, clamped to the first and",
        " * last breakpoint outside them (a speed that is not a number gets the first). */",
        "static inline tuner_gains_t tuner_gains_at(tuner_real_t speed_kmh)",
        "{",
        "    tuner_gains_t gains;",
        "    int lower = 0;",
        "    int upper = 0;",
        "    tuner_real_t fraction = TUNER_R(0.0);",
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
        *([*controller_c(schedule.design), ""] if schedule.design is not None else []),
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
    if schedule.design is not None:
        lines += ["", *controller_structured_text(schedule.design, _st_constants(schedule.design))]
    return "\n".join(lines) + "\n"

"""``tuner export DIR --format json,csv,c,st`` through the real command line.

docs/results.md: export writes the gain schedule for the controller, exit 0; bad
input exits 2 with one line naming the field (or file) and writes nothing. STYLE.md
habit 8: CLI tests run the real command in a subprocess on ``tmp_path``.

The schedules here are synthetic, made for the test: their values are chosen to need
every digit (1/3, 0.1, ...), to print with an exponent (3e-06; a gain is at most 1e6, the
spec's range, which export holds it to) and to print as integers (7.0,
1e6), so that a writer that rounds or writes a literal C or IEC 61131-3
cannot read is caught. The reference of the interpolation is the closed form of
clamped linear interpolation, written out in ``_closed_form`` below, and
``tuner.results.interpolation.interpolate``, which the generated C must match to 1e-12.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import re
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

import tuner
from tests.helpers import record_passed_check, run_tuner
from tests.helpers.gains_files import DIGEST, OUTPUTS, SCHEDULES, SPEEDS_KMH, schedule_rows, write_gains
from tuner.results.interpolation import interpolate
from tuner.spec.schema import GAIN_KEYS, Structure

ROOT = Path(__file__).resolve().parents[2]
ALL_FORMATS = "json,csv,c,st"


def export(directory: Path, formats: str = ALL_FORMATS) -> subprocess.CompletedProcess[str]:
    result = run_tuner("export", str(directory), "--format", formats)
    assert result.returncode == 0, result.stderr
    return result


def _closed_form(rows: list[dict[str, float]], speed_kmh: float) -> dict[str, float]:
    """Clamped linear interpolation written out directly: the test's own reference."""
    speeds = [row["speed_kmh"] for row in rows]
    keys = [key for key in rows[0] if key != "speed_kmh"]
    if not speed_kmh > speeds[0]:
        return {key: rows[0][key] for key in keys}
    if speed_kmh >= speeds[-1]:
        return {key: rows[-1][key] for key in keys}
    index = max(i for i, speed in enumerate(speeds) if speed <= speed_kmh)
    weight = (speed_kmh - speeds[index]) / (speeds[index + 1] - speeds[index])
    return {key: (1 - weight) * rows[index][key] + weight * rows[index + 1][key] for key in keys}


def probe_speeds(speeds: list[float]) -> list[float]:
    """Every breakpoint, every midpoint, points near them, below the first and above the last."""
    probes = [speeds[0] - 5.0, -1.0, 0.0, speeds[-1] + 0.5, 1e6, math.inf, -math.inf]
    for index, speed in enumerate(speeds):
        probes += [speed, speed * (1 + 1e-9)]
        if index + 1 < len(speeds):
            following = speeds[index + 1]
            probes += [(speed + following) / 2, speed + 0.1 * (following - speed), following * (1 - 1e-9)]
    return probes


def close(actual: float, expected: float, relative: float = 1e-12) -> bool:
    return actual == expected or abs(actual - expected) <= relative * abs(expected)


# --- the files and their round trip ---------------------------------------------------


@pytest.mark.parametrize("structure", list(Structure))
def test_writes_every_format_and_they_round_trip(tmp_path: Path, structure: Structure) -> None:
    directory = write_gains(tmp_path / "results", structure)
    result = export(directory)
    assert result.stdout.splitlines() == [f"wrote {directory / name}" for name in OUTPUTS]
    rows = schedule_rows(structure)
    keys = GAIN_KEYS[structure]

    document = json.loads((directory / "schedule.json").read_text(encoding="utf-8"))
    gains_digest = hashlib.sha256((directory / "gains.yaml").read_bytes()).hexdigest()
    controller = document.pop("controller")
    assert document == {
        "spec_name": "synthetic",
        "structure": structure.value,
        "topology": "series",
        "spec_sha256": DIGEST,
        "gains_sha256": gains_digest,
        "verdict": "met",  # the value, not "verdict met"
        "verdict_reasons": [],
        "verified": True,
        "check": "passed",  # check.json passed these gains
        "tuned_by": "0.1.0",
        "exported_by": tuner.__version__,
        "breakpoints_kmh": list(SPEEDS_KMH),
        "gains": {key: list(SCHEDULES[structure][key]) for key in keys},
        "interpolation": "linear, clamped at the ends",
    }
    assert controller["sample_time_s"] == 0.01 and controller["structure"] == structure.value
    # write_gains's 150 mm and 300 mm/s, in metres
    assert controller["stroke_limit_m"] == 0.15 and controller["stroke_rate_limit_m_s"] == 0.3

    with (directory / "schedule.csv").open(encoding="utf-8", newline="") as stream:
        reader = csv.DictReader(stream)  # a default reader: the header is the first line, no comments
        assert reader.fieldnames == ["speed_kmh", *keys]
        assert [{key: float(value) for key, value in row.items()} for row in reader] == rows
    for name in ("schedule.h", "schedule.st"):
        assert "verdict: met\n" in (directory / name).read_text(encoding="utf-8"), name


def test_interpolation_is_clamped_linear() -> None:
    rows = schedule_rows(Structure.F_PII)
    for speed in [*probe_speeds(list(SPEEDS_KMH)), math.nan]:
        expected = _closed_form(rows, speed)
        actual = interpolate(tuple(rows), speed)
        assert actual.keys() == expected.keys()
        assert all(close(actual[key], expected[key]) for key in expected), speed
    # exactly the breakpoint's gains at a breakpoint, and outside the breakpoints
    assert interpolate(tuple(rows), 12.5) == {k: v for k, v in rows[1].items() if k != "speed_kmh"}
    assert interpolate(tuple(rows), 99.0) == {k: v for k, v in rows[-1].items() if k != "speed_kmh"}
    assert interpolate(tuple(rows), 1.0) == {k: v for k, v in rows[0].items() if k != "speed_kmh"}


# --- the C header, compiled -----------------------------------------------------------

COMPILER = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]


def _c_double(value: float) -> str:
    if math.isnan(value):
        return "NAN"
    if math.isinf(value):
        return "HUGE_VAL" if value > 0 else "-HUGE_VAL"
    return repr(value)


def compile_and_probe(directory: Path, keys: tuple[str, ...], speeds: list[float]) -> list[list[float]]:
    """Compile a program printing ``tuner_gains_at`` at ``speeds``; the gains it prints, per speed."""
    prints = "\n".join(f'        printf(" %.17g", gains.{key});' for key in keys)
    program = directory / "probe.c"
    program.write_text(
        '#include <math.h>\n#include <stdio.h>\n#include "schedule.h"\n\n'
        f"static const double speeds[] = {{{', '.join(map(_c_double, speeds))}}};\n\n"
        "int main(void)\n{\n    size_t i;\n"
        "    for (i = 0; i < sizeof speeds / sizeof speeds[0]; ++i) {\n"
        "        tuner_gains_t gains = tuner_gains_at(speeds[i]);\n"
        f"{prints}\n"
        '        printf("\\n");\n    }\n    return 0;\n}\n',
        encoding="utf-8",
    )
    # a second translation unit that includes the header without calling it: no warnings either
    (directory / "other.c").write_text('#include "schedule.h"\nint other(void);\nint other(void) { return 1; }\n')
    binary = directory / "probe"
    build = [COMPILER, *C_FLAGS, "-I", str(directory), str(program), str(directory / "other.c"), "-o", str(binary)]
    compiled = subprocess.run(build, capture_output=True, text=True, timeout=60)
    assert compiled.returncode == 0, compiled.stderr
    output = subprocess.run([str(binary)], capture_output=True, text=True, timeout=30, check=True).stdout
    return [[float(word) for word in line.split()] for line in output.splitlines()]


@pytest.mark.skipif(COMPILER is None, reason="no C compiler (cc, gcc or clang) on this machine")
@pytest.mark.parametrize("structure", list(Structure))
def test_c_header_compiles_and_matches_interpolate(tmp_path: Path, structure: Structure) -> None:
    directory = write_gains(tmp_path / "results", structure)
    export(directory, "c")
    header = (directory / "schedule.h").read_text(encoding="utf-8")
    assert "#define TUNER_SCHEDULE_POINTS 4" in header
    assert DIGEST in header and "0.1.0" in header and structure.value in header
    rows = tuple(schedule_rows(structure))
    speeds = [*probe_speeds(list(SPEEDS_KMH)), math.nan]
    keys = GAIN_KEYS[structure]
    for speed, printed in zip(speeds, compile_and_probe(directory, keys, speeds), strict=True):
        expected = interpolate(rows, speed)
        assert all(close(value, expected[key]) for key, value in zip(keys, printed, strict=True)), speed


@pytest.mark.skipif(COMPILER is None, reason="no C compiler (cc, gcc or clang) on this machine")
def test_fixed_gains_export_one_breakpoint(tmp_path: Path) -> None:
    # docs/results.md: a gains.yaml without a schedule holds fixed gains; export
    # writes them as one breakpoint at 0 km/h, the same gains at every speed.
    directory = write_gains(tmp_path / "results", Structure.F_PII, schedule=False)
    export(directory)
    fixed = {key: SCHEDULES[Structure.F_PII][key][1] for key in GAIN_KEYS[Structure.F_PII]}
    document = json.loads((directory / "schedule.json").read_text(encoding="utf-8"))
    assert document["breakpoints_kmh"] == [0.0]
    assert document["gains"] == {key: [value] for key, value in fixed.items()}
    assert "#define TUNER_SCHEDULE_POINTS 1" in (directory / "schedule.h").read_text(encoding="utf-8")
    assert "ARRAY[0..0] OF LREAL" in (directory / "schedule.st").read_text(encoding="utf-8")
    speeds = [-3.0, 0.0, 6.0, 18.0, 1e6, math.nan]
    for printed in compile_and_probe(directory, GAIN_KEYS[Structure.F_PII], speeds):
        assert printed == list(fixed.values())
    assert interpolate(({"speed_kmh": 0.0, **fixed},), 42.0) == fixed


# --- the structured text --------------------------------------------------------------


def _blocks_balance(code: str, opening: str, closing: str) -> None:
    depth = 0
    for word in re.findall(rf"\b(?:{opening}|{closing})\b", code):
        depth += 1 if word == opening else -1
        assert depth >= 0, f"{closing} before its {opening}"
    assert depth == 0, f"unbalanced {opening}/{closing}"


def test_structured_text_is_sane(tmp_path: Path) -> None:
    structure = Structure.F_PII
    directory = write_gains(tmp_path / "results", structure)
    export(directory, "st")
    text = (directory / "schedule.st").read_text(encoding="utf-8")
    assert text.count("(*") == text.count("*)")
    code = re.sub(r"\(\*.*?\*\)", "", text, flags=re.DOTALL)  # IEC 61131-3 comments
    declarations = code.replace("VAR_INPUT", "VAR").replace("VAR_OUTPUT", "VAR")  # VAR CONSTANT is VAR already
    for opening, closing in [
        ("FUNCTION_BLOCK", "END_FUNCTION_BLOCK"),
        ("TYPE", "END_TYPE"),
        ("STRUCT", "END_STRUCT"),
        ("IF", "END_IF"),
        ("FOR", "END_FOR"),
        ("VAR", "END_VAR"),
    ]:
        _blocks_balance(declarations, opening, closing)
    assert re.search(r"^FUNCTION_BLOCK FB_TunerSchedule$", code, flags=re.MULTILINE)
    assert re.search(r"^\s*speed_kmh : LREAL;", code, flags=re.MULTILINE)
    assert code.count("(") == code.count(")") and code.count("[") == code.count("]")

    tables = dict(re.findall(r"^\s*(\w+)_table : ARRAY\[0\.\.3\] OF LREAL := \[(.*)\];$", code, flags=re.MULTILINE))
    assert list(tables) == ["speed_kmh", *GAIN_KEYS[structure]]
    literal = r"\d+\.\d+(?:E[+-]\d+)?"  # IEC 61131-3 real_literal: digits '.' digits [exponent]
    for name, values in tables.items():
        items = [item.strip() for item in values.split(",")]
        assert all(re.fullmatch(literal, item) for item in items), items
        expected = SPEEDS_KMH if name == "speed_kmh" else SCHEDULES[structure][name]
        assert tuple(float(item) for item in items) == expected
    for key in GAIN_KEYS[structure]:
        assert re.search(rf"^\s*{key} : LREAL;", code, flags=re.MULTILINE)  # an output per gain
        assert re.search(rf"^{key} := {key}_table\[lower\]", code, flags=re.MULTILINE)
    # every statement of the body ends with a semicolon
    body = code.split("END_VAR")[-1].split("END_FUNCTION_BLOCK")[0]
    for line in filter(None, (line.strip() for line in body.splitlines())):
        assert line.endswith((";", "THEN", "DO")) or line == "ELSE", line


# --- bad input: exit 2, one line, nothing written -------------------------------------


def assert_rejected(result: subprocess.CompletedProcess[str], directory: Path, *named: str) -> None:
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert result.stderr.startswith("tuner: error: ")
    assert all(name in result.stderr for name in named), result.stderr
    assert not any((directory / name).exists() for name in OUTPUTS)
    assert result.stdout == ""


def test_unknown_format_is_rejected_and_nothing_written(tmp_path: Path) -> None:
    directory = write_gains(tmp_path / "results", Structure.F_PII)
    result = run_tuner("export", str(directory), "--format", "json,xml,c")
    assert_rejected(result, directory, "--format", "xml", "json, csv, c, st")


def test_missing_gains_file_is_rejected(tmp_path: Path) -> None:
    result = run_tuner("export", str(tmp_path / "nowhere"), "--format", ALL_FORMATS)
    assert_rejected(result, tmp_path / "nowhere", "gains.yaml")
    assert not (tmp_path / "nowhere").exists()


@pytest.mark.parametrize("structure", [None, "F-PIII"])
def test_missing_or_unknown_structure_is_rejected(tmp_path: Path, structure: str | None) -> None:
    directory = write_gains(tmp_path / "results", structure)
    assert_rejected(run_tuner("export", str(directory)), directory, "structure", "F-PII")


def test_bad_schedule_row_is_rejected(tmp_path: Path) -> None:
    directory = write_gains(tmp_path / "results", Structure.F_PII)
    document = yaml.safe_load((directory / "gains.yaml").read_text(encoding="utf-8"))
    del document["schedule"][2]["ki2"]
    (directory / "gains.yaml").write_text(yaml.safe_dump(document), encoding="utf-8")
    record_passed_check(directory)
    assert_rejected(run_tuner("export", str(directory)), directory, "schedule[2].ki2")

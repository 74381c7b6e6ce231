"""Every file of a results directory reads back to exactly the values written.

A schedule refined off the grid has breakpoints such as 8.031555123 and
16.909090909090907 (6 + 12 x 10/11 km/h). gains.yaml once printed 10 significant digits
and schedule_verification.csv 6, so the report read its own output as tampered with
("verified breakpoints [8.0, 8.03156, ...] do not match gains.yaml's schedule [8.0,
8.031555, ...]"). Here a tune writes such a schedule through the real writers, export
writes the controller's files, and each file is read back through the tool's own
readers (or, for the exports, the parser of its format): every number is the double
that was written.
"""

from __future__ import annotations

import csv
import json
import re
from dataclasses import replace
from pathlib import Path

import yaml

import tuner.design.pipeline
from tests.helpers import T2000_RESULTS
from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.cli import main
from tuner.core.numbers import document_value
from tuner.design.gains_files import software_versions
from tuner.design.schedule import Schedule, SpeedVerdict
from tuner.model.scenarios import NOMINAL
from tuner.report.inputs import read_report_inputs
from tuner.results.check_file import CheckRecord, check_record_json, read_check_record
from tuner.results.gains import GainsRecord, gains_yaml, read_gains_file
from tuner.results.route_file import RouteRow, read_route_csv, route_csv
from tuner.results.sensitivity_file import SensitivityRow, read_sensitivity_csv, sensitivity_csv
from tuner.spec.route import RouteCurve
from tuner.spec.schema import GAIN_KEYS, Structure, load_spec
from tuner.spec.verdicts import FIGURE_KEYS, PointFigures

ROOT = Path(__file__).resolve().parents[2]
T2000_DIRECTORIES = (ROOT / "results" / "t2000", T2000_RESULTS)  # the live results and the frozen fixture: read only

# off the 2 km/h grid: 8 + 0.031555123 (a refinement's breakpoint) and 6 + 12 x 10/11 (a double, 17 digits)
BREAKPOINTS_KMH = (8.031555123, 12.0, 6 + 120 / 11)
BETWEEN_KMH = 10.123456789012345
SCALES = (1.2345678901234567, 1.0, 0.98765432109876543)  # every gain off any short decimal


def _schedule_stub(written: dict):
    """A ``refine_schedule`` that returns a schedule of off-grid breakpoints, all verified."""

    def refine(spec, scenarios, record, progress):
        gains = record.gains
        rows = tuple(
            {"speed_kmh": speed, **{key: value * scale for key, value in gains.items()}}
            for speed, scale in zip(BREAKPOINTS_KMH, SCALES, strict=True)
        )
        verdicts = []
        for index, speed in enumerate((BREAKPOINTS_KMH[0], BETWEEN_KMH, *BREAKPOINTS_KMH[1:])):
            at = {key: value for key, value in rows[min(index, 2)].items() if key != "speed_kmh"}
            peak, margin = 0.7123456789012345 + index / 7, 0.01234567890123456 * (index + 1) / 3
            verdicts.append(SpeedVerdict(speed, speed != BETWEEN_KMH, NOMINAL, at, peak, margin, "lateral_peak", ()))
        schedule = Schedule(rows=rows, verdicts=tuple(verdicts), added_kmh=(BREAKPOINTS_KMH[2],), design_between=4)
        written["schedule"] = schedule
        return scenarios, record, schedule, []

    return refine


def _numbers(text: str, name: str) -> list[float]:
    """The numbers of the array ``name`` in a C header (each literal as ``TUNER_R(x)``) or
    structured-text file."""
    found = re.search(rf"\b{name}\b[^=\n]*=\s*[{{\[]([^}}\]]*)[}}\]]", text)
    assert found is not None, name
    return [float(item.strip().removeprefix("TUNER_R(").removesuffix(")")) for item in found.group(1).split(",")]


def test_every_file_reads_back_the_values_written(tmp_path, monkeypatch):
    written: dict = {}
    monkeypatch.setattr(tuner.design.pipeline, "refine_schedule", _schedule_stub(written))
    data = small_spec_data(starts=1, max_iter=30)  # any converged or not answer: the files are the point
    data["operating"]["schedule_step_kmh"] = 2
    # a speed change within the one grid speed (12 km/h): figures.json records the rows its gains were read from
    data["track"]["speed_changes"] = [{"curve": 0, "entry_speed_kmh": 12, "exit_speed_kmh": 12}]
    spec_path = write_small_spec(tmp_path / "spec.yaml", data)
    directory = tmp_path / "results"
    assert main(["tune", str(spec_path), "-o", str(directory)]) in (0, 1)
    assert main(["export", str(directory), "--format", "json,csv,c,st", "--allow-unverified"]) == 0
    spec, schedule = load_spec(spec_path), written["schedule"]
    keys = GAIN_KEYS[spec.controller.structure]

    # gains.yaml, through the reader every command uses
    record = read_gains_file(directory / "gains.yaml", spec.controller.structure, spec=spec)
    assert record.schedule == schedule.rows  # every speed and gain, to the last bit
    assert [row["speed_kmh"] for row in record.schedule] == [8.031555123, 12.0, 16.909090909090907]
    document = yaml.safe_load((directory / "gains.yaml").read_text(encoding="utf-8"))
    assert document["schedule_record"]["added_breakpoints_kmh"] == [16.909090909090907]
    assert document["schedule_record"]["smallest_margin"] == min(v.worst_margin for v in schedule.verdicts)
    assert document["software"] == software_versions()  # what made it

    # schedule_verification.csv, through the report's reader (which compares it with gains.yaml)
    verified = read_report_inputs(directory, spec).verified
    assert [(v.speed_kmh, v.breakpoint, v.smallest_margin) for v in verified] == [
        (v.speed_kmh, v.breakpoint, v.worst_margin) for v in schedule.verdicts
    ]
    with (directory / "schedule_verification.csv").open(encoding="utf-8", newline="") as stream:
        peaks = [float(row["lateral_peak_mm"]) for row in csv.DictReader(stream)]
    assert peaks == [v.lateral_peak_mm for v in schedule.verdicts]

    # figures.json: the gains its figures were computed with are gains.yaml's
    figures = json.loads((directory / "figures.json").read_text(encoding="utf-8"))
    assert figures["gains"] == record.gains
    (change,) = figures["speed_changes"]  # and the speed change's rows are gains.yaml's schedule, every digit
    assert change["gains_rule"] == "schedule_at_measured_speed" and change["schedule"] == list(record.schedule)

    # the exports: JSON, CSV, C header, structured text
    exported = json.loads((directory / "schedule.json").read_text(encoding="utf-8"))
    assert exported["breakpoints_kmh"] == list(BREAKPOINTS_KMH)
    assert exported["gains"] == {key: [row[key] for row in schedule.rows] for key in keys}
    lines = [line for line in (directory / "schedule.csv").read_text(encoding="utf-8").splitlines() if line[:1] != "#"]
    table = list(csv.DictReader(lines))
    assert [float(row["speed_kmh"]) for row in table] == list(BREAKPOINTS_KMH)
    assert all(float(row[key]) == schedule.rows[index][key] for index, row in enumerate(table) for key in keys)
    header = (directory / "schedule.h").read_text(encoding="utf-8")
    text = (directory / "schedule.st").read_text(encoding="utf-8")
    assert _numbers(header, "tuner_speed_kmh") == _numbers(text, "speed_kmh_table") == list(BREAKPOINTS_KMH)
    for key in keys:
        values = [row[key] for row in schedule.rows]
        assert _numbers(header, f"tuner_{key}") == _numbers(text, f"{key}_table") == values, key


def test_gains_yaml_is_one_schema_written_and_read_back(tmp_path):
    """The writer and the reader of gains.yaml share :class:`GainsRecord`: a record
    written reads back to itself, its floats as the file holds them (an infinity as
    "inf"), and t2000's file, read and written again, is the same bytes."""
    schedule = tuple(
        {"speed_kmh": speed, "kp1": 1.2345678901234567 * scale, "ki1": 0.1 * scale, "kp2": 3.0, "ki2": 1e-17}
        for speed, scale in zip(BREAKPOINTS_KMH, SCALES, strict=True)
    )
    metadata = {
        "spec_name": "roundtrip",
        "tool_version": "0.1.0",
        "topology": "cascade",
        "solver": {"objective_value": float("inf"), "starts": [{"objective_value": 0.1 + 0.2}]},
        "stability": {"slowest_decay_limit_s": float("-inf"), "at_scales": {"tau_s": 0.98765432109876543}},
    }
    gains = {key: value for key, value in schedule[0].items() if key != "speed_kmh"}
    record = GainsRecord(gains, "a" * 64, schedule, metadata, Structure.PII)
    path = tmp_path / "gains.yaml"
    path.write_text(gains_yaml(record), encoding="utf-8")
    read = read_gains_file(path, Structure.PII)
    assert read.gains == record.gains and read.schedule == record.schedule and read.structure is Structure.PII
    assert read.spec_sha256 == record.spec_sha256
    assert read.metadata == document_value(metadata)  # the infinities as the file spells them
    assert read.metadata["solver"]["objective_value"] == "inf" and read.metadata["solver"]["starts"][0] == {
        "objective_value": 0.30000000000000004
    }
    assert gains_yaml(read) == path.read_text(encoding="utf-8")

    for directory in T2000_DIRECTORIES:  # written again to a string only
        t2000 = directory / "gains.yaml"
        assert gains_yaml(read_gains_file(t2000)) == t2000.read_text(encoding="utf-8"), directory


def test_check_json_is_one_schema_written_and_read_back(tmp_path):
    """check.json's writer and reader share :class:`CheckRecord`: a record reads back to
    itself (an infinite margin as the file spells it), and t2000's record, read and
    written again, is the same bytes."""
    record = CheckRecord(
        spec_sha256="a" * 64,
        gains_sha256="b" * 64,
        header="roundtrip: independent check",
        passed=False,
        gains_passed=True,
        models=({"name": "nominal", "points": 9, "failing_points": 0, "pass": True, "verdict": "holds"},),
        findings=("schedule.json: does not match gains.yaml",),
        robustness={"held": True, "worst": [{"spec": "stable", "margin": float("-inf")}], "note": "x"},
        robustness_summary=("robustness box: 1 seeded samples",),
        speed_changes=({"curve": 0, "lateral_peak_mm": 0.1 + 0.2},),
    )
    path = tmp_path / "check.json"
    path.write_text(check_record_json(record), encoding="utf-8")
    read = read_check_record(path)
    assert read == replace(
        record, robustness={"held": True, "worst": [{"spec": "stable", "margin": "-inf"}], "note": "x"}
    )
    assert read.speed_changes[0]["lateral_peak_mm"] == 0.30000000000000004
    assert check_record_json(read) == path.read_text(encoding="utf-8")
    for directory in T2000_DIRECTORIES:  # written again to a string only
        t2000 = directory / "check.json"
        assert check_record_json(read_check_record(t2000)) == t2000.read_text(encoding="utf-8"), directory


def test_route_csv_is_one_schema_written_and_read_back(tmp_path):
    """route.csv's writer and reader share :class:`RouteRow`: every number reads back to
    the double written (infinities included; an absent margin stays absent), and a
    route.csv with fewer margin columns (the gating specs of an older table) still reads."""
    rows = [
        RouteRow(
            RouteCurve("left 1", 2, 20.123456789012345, 37.0, 1e-17, 15.0),
            (6.0, 8.031555123),
            12,
            True,
            0.012345678901234567,
            "lateral_peak",
            "nominal",
            8.031555123,
            False,
            {"stable": 0.5, "lateral_peak": 0.012345678901234567},
        ),
        RouteRow(
            RouteCurve("", 3, 25.0, 90.0, 0.0, 20.0),
            (20.0,),
            4,
            False,
            float("-inf"),
            "stable",
            "perturbed",
            20.0,
            True,
            {"stable": float("-inf"), "stroke": float("inf")},
        ),
    ]
    path = tmp_path / "route.csv"
    path.write_text(route_csv(rows), encoding="utf-8")
    assert read_route_csv(path) == rows
    assert route_csv(read_route_csv(path)) == path.read_text(encoding="utf-8")
    lines = path.read_text(encoding="utf-8").splitlines()
    kept = [
        index
        for index, name in enumerate(lines[0].split(","))
        if name not in ("margin_delay_margin", "margin_slowest_decay")
    ]
    older = tmp_path / "older.csv"
    older.write_text("\n".join(",".join(line.split(",")[i] for i in kept) for line in lines) + "\n", encoding="utf-8")
    assert read_route_csv(older) == rows  # neither row had those margins


def test_sensitivity_csv_reads_back_every_number_written(tmp_path):
    """sensitivity.csv's reader gives each number its writer wrote, to the last bit: the
    figures (an infinite one and an absent one included), the elasticities (empty where
    not a slope) and the reasons; t2000's table (its figure under a former name) reads too."""
    figures = dict.fromkeys(FIGURE_KEYS, 0.1 + 0.2)
    figures |= {"max_complementary_sensitivity": float("inf"), "inner_max_sensitivity": None, "spectral_radius": 0.5}
    point = PointFigures(speed_kmh=8.031555123, radius_m=20.0, angle_deg=37.0, **figures)
    keys = ("kp1", "tau_s")
    row = SensitivityRow(
        point,
        gains={"kp1": 1.2345678901234567},
        lateral_peak={"kp1": -0.12345678901234568, "tau_s": 1e-17},
        max_sensitivity={"kp1": 2.5, "tau_s": float("nan")},
        peak_time_s=3.1,
        peak_frequency_rad_s=6 + 120 / 11,
        lateral_peak_phase_mean_mm=0.7123456789012345,
        non_smooth={"max_sensitivity": {"tau_s": "the loop is unstable when tau_s is 1% higher"}},
    )
    path = tmp_path / "sensitivity.csv"
    path.write_text(sensitivity_csv([row]), encoding="utf-8")
    (read,) = read_sensitivity_csv(path)
    assert read["speed_kmh"] == 8.031555123 and read["max_sensitivity_frequency_rad_s"] == 6 + 120 / 11
    assert read["lateral_peak_mm"] == 0.30000000000000004 and read["max_complementary_sensitivity"] == float("inf")
    assert read["inner_max_sensitivity"] is None  # absent: an empty cell
    assert read["lateral_peak_mm:kp1"] == -0.12345678901234568 and read["lateral_peak_mm:tau_s"] == 1e-17
    assert read["max_sensitivity:kp1"] == 2.5 and read["max_sensitivity:tau_s"] is None  # not a slope
    assert read["non_smooth"] == "max_sensitivity:tau_s: the loop is unstable when tau_s is 1% higher"
    assert read["lateral_peak_phase_mean_mm"] == 0.7123456789012345 and set(keys) < {k.split(":")[-1] for k in read}

    for directory in T2000_DIRECTORIES:
        t2000 = read_sensitivity_csv(directory / "sensitivity.csv")
        assert t2000 and all(isinstance(entry["max_complementary_sensitivity"], float) for entry in t2000)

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

import yaml

import tuner.design.pipeline
from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.cli import main
from tuner.design.gains_files import software_versions
from tuner.design.schedule import Schedule, SpeedVerdict
from tuner.model.scenarios import NOMINAL
from tuner.report.inputs import read_report_inputs
from tuner.results.gains import read_gains_file
from tuner.spec.schema import GAIN_KEYS, load_spec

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

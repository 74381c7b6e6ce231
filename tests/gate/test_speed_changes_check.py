"""``tuner analyze``, ``tune``, ``check`` and ``report`` with ``track.speed_changes`` (issue
23): a row per speed change, in the JSON too; the tune records the design model's figures
in figures.json and the check compares its own runs with them (within its 1%) and fails
on a speed change over the spec's limits; the report tables them and plots the worst.

The small spec (tests/helpers/small_spec.py) at 10 and 14 km/h on its one curve (R = 50 m,
20 deg), braking from 14 to 10 km/h through it and accelerating from 10 to 14 km/h;
tuned once for the module.
"""

from __future__ import annotations

import html as entities
import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.helpers import run_main, run_tuner
from tests.helpers.headless import INSTALL, chromium_path, open_page
from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.gate import speed_change as check_speed_change
from tuner.gate.findings import CLAIM_TOLERANCE
from tuner.report.plots.speed_change import speed_change_figure
from tuner.report.speed_changes import design_speed_changes, speed_change_history
from tuner.results.figures_file import SPEED_CHANGE_GAINS_RULE
from tuner.results.gains import read_gains_file
from tuner.spec.schema import load_spec
from tuner.spec.speed_changes import Peaks

_CHANGE = {"curve": 0, "entry_speed_kmh": 14, "exit_speed_kmh": 10}
_ACCELERATING = {"curve": 0, "entry_speed_kmh": 10, "exit_speed_kmh": 14}


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    """(spec path, results directory) of the small spec with the braking and the
    accelerating run, tuned (the tune's stdout in ``out.txt`` beside the spec)."""
    root = tmp_path_factory.mktemp("speed_check")
    data = small_spec_data()
    data["operating"]["speeds_kmh"] = [10, 14]
    data["track"]["speed_changes"] = [_CHANGE, _ACCELERATING]
    spec = write_small_spec(root / "small.yaml", data)
    directory = root / "out"
    done = run_tuner("tune", str(spec), "-o", str(directory))
    assert done.returncode == 0, done.stderr
    (root / "out.txt").write_text(done.stdout, encoding="utf-8")
    return spec, directory


def test_analyze_shows_each_speed_change(tuned):
    spec, directory = tuned
    code, out, err = run_main("analyze", str(spec), "--gains", str(directory / "gains.yaml"), "--json")
    assert code == 0, err
    row, _ = json.loads(out)["speed_changes"]
    assert (row["curve"], row["entry_speed_kmh"], row["exit_speed_kmh"]) == (0, 14, 10)
    # braking: between the constant-speed runs at the entry and the exit speed
    assert row["exit_constant"]["lateral_peak_mm"] < row["lateral_peak_mm"] < row["entry_constant"]["lateral_peak_mm"]
    assert row["pass"]["lateral_peak"] is True
    code, out, err = run_main("analyze", str(spec), "--gains", str(directory / "gains.yaml"))
    assert code == 0, err
    assert "14 -> 10" in out and "every speed change (2) meets the spec's limits" in out


def test_check_evaluates_each_speed_change_and_gates_it(tuned, monkeypatch):
    spec, directory = tuned
    code, out, err = run_main("check", str(spec), str(directory), "--json")
    assert code == 0, err
    row, _ = json.loads(out)["speed_changes"]
    assert row["pass"] == {"lateral_peak": True, "stroke": True, "stroke_rate": True}
    _, analyzed, _ = run_main("analyze", str(spec), "--gains", str(directory / "gains.yaml"), "--json")
    # the design model's figure of the same run, within the 1% the two sides are held to
    assert row["lateral_peak_mm"] == pytest.approx(
        json.loads(analyzed)["speed_changes"][0]["lateral_peak_mm"], rel=0.01
    )
    # planted: the gate's speed-change run reads a lateral peak past the 8 mm allowance
    monkeypatch.setattr(check_speed_change, "simulate_speed_change", lambda *_, **__: Peaks(9.0, 1.0, 1.0))
    code, out, err = run_main("check", str(spec), str(directory))
    assert code == 1, out
    assert "9✗" in out and "speed changes not met: 2 of 2 (lateral_peak)" in out
    assert "a speed change through a curve does not meet the spec's limits" in out
    code, out, _ = run_main("check", str(spec), str(directory), "--json")
    document = json.loads(out)
    assert code == 1 and document["pass"] is False
    assert document["speed_changes"][0]["pass"]["lateral_peak"] is False
    assert math.isclose(document["speed_changes"][0]["lateral_peak_mm"], 9.0)


def _copy(directory: Path, tmp_path: Path) -> Path:
    """The tuned directory copied (the module's own stays as tuned), without its report."""
    copy = tmp_path / "out"
    shutil.copytree(directory, copy, ignore=shutil.ignore_patterns("report"))
    return copy


def test_tune_records_the_design_models_speed_changes(tuned):
    spec, directory = tuned
    figures = json.loads((directory / "figures.json").read_text(encoding="utf-8"))
    recorded = figures["speed_changes"]
    _, analyzed, _ = run_main("analyze", str(spec), "--gains", str(directory / "gains.yaml"), "--json")
    # the same design-model runs as analyze's; the tune's unrounded gains against gains.yaml's
    # 10 significant digits move a figure by about 1e-9 (tuner.results.figures_file.GAINS_AGREE)
    for entry, row in zip(recorded, json.loads(analyzed)["speed_changes"], strict=True):
        assert entry["gains_rule"] == SPEED_CHANGE_GAINS_RULE
        for key in ("lateral_peak_mm", "stroke_peak_mm", "stroke_rate_peak_mm_s"):
            assert entry[key] == pytest.approx(row[key], rel=1e-7)
            assert entry["entry_constant"][key] == pytest.approx(row["entry_constant"][key], rel=1e-7)
            assert entry["exit_constant"][key] == pytest.approx(row["exit_constant"][key], rel=1e-7)
    # the rows the gains were read from are gains.yaml's (the small spec tunes one gain set)
    record = yaml.safe_load((directory / "gains.yaml").read_text(encoding="utf-8"))
    (row,) = recorded[0]["schedule"]
    assert {key: row[key] for key in record["gains"]} == pytest.approx(record["gains"], rel=1e-9)
    # the tune's summary names the worst speed change against its constant-speed run
    worst = max(recorded, key=lambda entry: entry["lateral_peak_mm"])
    constant = max(worst["entry_constant"]["lateral_peak_mm"], worst["exit_constant"]["lateral_peak_mm"])
    printed = " ".join((spec.parent / "out.txt").read_text(encoding="utf-8").split())
    assert (
        f"worst lateral peak {worst['lateral_peak_mm']:.4g} mm, {worst['entry_speed_kmh']:g} -> "
        f"{worst['exit_speed_kmh']:g} km/h on R = 50 m, against {constant:.4g} mm at a constant"
    ) in printed
    assert "every speed change (2) meets the spec's limits" in printed


def test_check_compares_figures_json_speed_changes_and_stores_its_own(tuned, tmp_path):
    spec, directory = tuned
    copy = _copy(directory, tmp_path)
    code, out, err = run_main("check", str(spec), str(copy), "--json")
    assert code == 0, err
    gate = json.loads(out)["speed_changes"]
    stored = json.loads((copy / "check.json").read_text(encoding="utf-8"))
    assert stored["speed_changes"] == gate  # check.json holds what the check printed, for the report
    # the design's figures and the gate's: docs/model.md measures 0.03% on t2000; 1% is the gate's tolerance
    design = json.loads((copy / "figures.json").read_text(encoding="utf-8"))["speed_changes"]
    for claimed, found in zip(design, gate, strict=True):
        assert claimed["lateral_peak_mm"] == pytest.approx(found["lateral_peak_mm"], rel=CLAIM_TOLERANCE)


def _tampered(copy: Path, change) -> None:
    path = copy / "figures.json"
    document = json.loads(path.read_text(encoding="utf-8"))
    change(document)
    path.write_text(json.dumps(document), encoding="utf-8")


@pytest.mark.parametrize(
    ("tamper", "named"),
    [
        ("lateral", "lateral_peak_mm of the speed change 14 -> 10 km/h on R = 50 m is"),
        ("constant", "exit_constant.stroke_rate_peak_mm_s of the speed change 10 -> 14 km/h on R = 50 m is"),
        ("gains", "the figures of the speed change 14 -> 10 km/h on R = 50 m are not of the gains"),
        ("dropped", "the speed change 10 -> 14 km/h on R = 50 m of the spec is not recorded"),
        ("absent", "records no speed changes (the spec lists 2); re-run tuner tune"),
    ],
)
def test_a_tampered_speed_change_in_figures_json_fails_the_check(tuned, tmp_path, tamper, named):
    spec, directory = tuned
    copy = _copy(directory, tmp_path)

    def change(document):
        entries = document["speed_changes"]
        if tamper == "lateral":  # 2% off: twice the 1% the check tolerates
            entries[0]["lateral_peak_mm"] *= 1.02
        elif tamper == "constant":
            entries[1]["exit_constant"]["stroke_rate_peak_mm_s"] *= 0.98
        elif tamper == "gains":
            entries[0]["schedule"][0]["kp1"] *= 1.001
        elif tamper == "dropped":
            entries.pop(1)
        else:
            del document["speed_changes"]

    _tampered(copy, change)
    code, out, err = run_main("check", str(spec), str(copy))
    assert code == 1, out
    findings = [line for line in err.splitlines() if line.startswith("tuner: check failed:")]
    assert len(findings) == 1 and named in findings[0], err
    assert "1 finding(s) about" in out


def test_a_speed_change_within_the_checks_agreement_passes(tuned, tmp_path):
    # 0.5% off the design's figure: inside the check's 1% (the design and the gate agree to 0.03%)
    spec, directory = tuned
    copy = _copy(directory, tmp_path)

    def change(document):
        document["speed_changes"][0]["lateral_peak_mm"] *= 1.005

    _tampered(copy, change)
    code, out, err = run_main("check", str(spec), str(copy))
    assert code == 0, out + err


def test_report_tables_the_speed_changes_and_plots_the_worst(tuned, tmp_path):
    spec_path, directory = tuned
    copy = _copy(directory, tmp_path)
    assert run_tuner("check", str(spec_path), str(copy)).returncode == 0
    completed = run_tuner("report", str(copy), "--spec", str(spec_path))
    assert completed.returncode == 0, completed.stderr
    html = (copy / "report" / "index.html").read_text(encoding="utf-8")
    text = entities.unescape(re.sub(r"<[^>]+>", " ", re.sub(r'src="data:[^"]*"', "", html)))
    design = json.loads((copy / "figures.json").read_text(encoding="utf-8"))["speed_changes"]
    gate = json.loads((copy / "check.json").read_text(encoding="utf-8"))["speed_changes"]
    assert "Speed changes through a curve" in text and "no gate's figures" not in text
    # each run's peaks, the gate's lateral peak and the constant-speed runs' peaks (4 digits, as tabled)
    for claimed, found in zip(design, gate, strict=True):
        for key in ("lateral_peak_mm", "stroke_peak_mm", "stroke_rate_peak_mm_s"):
            assert f" {claimed[key]:.4g} " in text
        assert f" {found['lateral_peak_mm']:.4g} " in text
        entry = claimed["entry_constant"]
        assert (
            " / ".join(f"{entry[key]:.4g}" for key in ("lateral_peak_mm", "stroke_peak_mm", "stroke_rate_peak_mm_s"))
            in text
        )
        # the lateral margin to the 8 mm allowance (tests/helpers/small_spec.py)
        assert f"{100 * (8 - claimed['lateral_peak_mm']) / 8:+.3g}%" in text
    assert (copy / "report" / "speed_change_worst.png").exists() and "--figure speed_change_worst" in html
    if chromium_path() is None:
        pytest.fail(f"chromium is required for this test and is not installed: run `{INSTALL}`")
    load = open_page(copy / "report" / "index.html", window=(1400, 1000), expressions=_FITS)
    assert load.errors == []
    assert all(image["complete"] and image["naturalWidth"] > 0 for image in load.images), load.images
    assert len(load.images) == len(list((copy / "report").glob("*.png")))
    assert max(load.values["overflow"]) <= 0, load.values["overflow"]  # the new table fits the page too


_FITS = {"overflow": "Array.from(document.querySelectorAll('div.wide')).map(d => d.scrollWidth - d.clientWidth)"}


def test_the_plotted_speed_change_is_the_reported_one(tuned):
    # the worst run drawn (10 -> 14 km/h, the highest lateral peak) peaks at the design
    # model's figure, to the bit, and at what the tune wrote into figures.json; the gate's
    # peak is the level drawn beside it
    spec_path, directory = tuned
    spec = load_spec(spec_path)
    record = read_gains_file(directory / "gains.yaml", spec.controller.structure)
    figures = design_speed_changes(spec, record)
    worst = max(figures, key=lambda row: row.run.lateral_mm)
    assert worst.change.describe() == "10 -> 14 km/h"
    history = speed_change_history(spec, record, worst)
    figure = speed_change_figure(spec, history, 0.5)
    (lateral,) = [line for axis in figure.axes for line in axis.get_lines() if line.get_gid() == "lateral"]
    assert np.max(np.abs(lateral.get_ydata())) == worst.run.lateral_mm
    written = json.loads((directory / "figures.json").read_text(encoding="utf-8"))["speed_changes"][1]
    assert np.max(np.abs(lateral.get_ydata())) == pytest.approx(written["lateral_peak_mm"], rel=1e-7)
    (speed,) = [line for axis in figure.axes for line in axis.get_lines() if line.get_gid() == "speed"]
    assert speed.get_ydata()[0] == 10 and speed.get_ydata()[-1] == 14
    (gate,) = [line for axis in figure.axes for line in axis.get_lines() if line.get_gid() == "gate-peak+1"]
    assert list(gate.get_ydata()) == [0.5, 0.5]

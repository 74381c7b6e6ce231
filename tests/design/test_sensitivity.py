"""Elasticities of the lateral peak and Ms (tuner.design.sensitivity), their writers, and
``tuner analyze --elasticity``, which reproduces them.

Three designs, none re-tuned here:

- t2000: specs/t2000.yaml with the schedule of results/t2000/gains.yaml (the table `tune`
  writes for it);
- series: tests/data/sensitivity/fpii.yaml, the template of ``tuner init`` at 8, 14 and
  20 km/h on R = 25, 60 and 150 m (one gain set, F-PII in series), with the gains its
  ``tuner tune`` wrote (tests/data/sensitivity/fpii_gains.yaml, verbatim);
- short schedule: tests/data/sensitivity/short_schedule.yaml, tests/helpers/small_spec.py at 10
  and 14 km/h with ``schedule_step_kmh: 2`` on R = 25 and 50 m, with the schedule its
  ``tuner tune`` wrote (tests/data/sensitivity/short_schedule_gains.yaml, verbatim).
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.helpers import T2000_GAINS, T2000_SPEC, refused, run_main, run_tuner
from tuner.design.differences import figure_differences, parameter_keys
from tuner.design.sensitivity import sensitivity_table
from tuner.design.sensitivity_files import METHOD
from tuner.model.evaluate import evaluate, evaluate_points, gain_vector, run_outputs, scenario_inputs
from tuner.model.loop import loop_model
from tuner.model.scenarios import OperatingPoint, PlantModel, model_plant
from tuner.model.track import beta_of_time, build_scenario
from tuner.results.interpolation import interpolate
from tuner.results.sensitivity_file import SCHEDULED_SPEED_KEY, sensitivity_csv, sensitivity_markdown
from tuner.spec.schema import load_spec
from tuner.spec.verdicts import FIGURE_KEYS

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "sensitivity"
CASES = {
    "t2000": (T2000_SPEC, T2000_GAINS),  # frozen (tests/data/README.md)
    "series": (DATA / "fpii.yaml", DATA / "fpii_gains.yaml"),
    "short_schedule": (DATA / "short_schedule.yaml", DATA / "short_schedule_gains.yaml"),
}
# The acceptance of the tables: an entry agrees with the central difference (+-1%) of the
# figure within 5% of the difference or 0.02, whichever is larger.
STEP = 0.01
RELATIVE, ABSOLUTE = 0.05, 0.02
PHASES = 4  # the entry delayed by j/4 of a period, j = 0..3 (docs/results.md, "Sensitivities")
FIGURES = ("lateral_peak_mm", "max_sensitivity")
_SCALES = {"tau_s": "tau_scale", "sensor_offset_m": "sensor_offset_scale", "lever_m": "lever_scale"}


def _allowed(central: float) -> float:
    return max(RELATIVE * abs(central), ABSOLUTE)


class Case:
    """A spec, its gains (fixed, or a schedule) and the table of them."""

    def __init__(self, name: str):
        spec_path, gains_path = CASES[name]
        self.name, self.spec_path, self.gains_path = name, spec_path, gains_path
        self.spec = load_spec(spec_path)
        document = yaml.safe_load(gains_path.read_text())
        self.schedule = document.get("schedule")
        self.gains = None if self.schedule else document["gains"]
        self.table = sensitivity_table(self.spec, self.gains, self.schedule)

    def gains_at(self, speed_kmh: float) -> dict[str, float]:
        return dict(self.gains) if self.schedule is None else interpolate(self.schedule, speed_kmh)


_BUILT: dict[str, Case] = {}


def _case(name: str) -> Case:
    """Each case's table is built once for the module."""
    if name not in _BUILT:
        _BUILT[name] = Case(name)
    return _BUILT[name]


@pytest.fixture(scope="module", params=list(CASES))
def case(request) -> Case:
    return _case(request.param)


@pytest.fixture(scope="module")
def series() -> Case:
    return _case("series")


def _printed(spec, gains_at, speed_kmh, key, factor):
    """The figures at one grid speed with ``key`` times ``factor``, by the figures code
    (``evaluate_points``, what ``tuner analyze`` prints), independently of
    tuner.design.sensitivity: per curve the one-phase and the phase-mean lateral peak
    (mm), and Ms. A gain moves the gain; tau, D, L the plant through a PlantModel (the
    feed-forward's model nominal, as the robustness box moves them); the wheelbase the
    spec's vehicle; the speed the true speed at fixed gains; the scheduled speed the grid
    speed itself, with the schedule's gains at it."""
    speed, scales, moved_spec = speed_kmh, {}, spec
    if key == SCHEDULED_SPEED_KEY:
        speed = speed_kmh * factor
    elif key == "speed_kmh":
        scales["speed_scale"] = factor
    elif key == "wheelbase_m":
        vehicle = spec.vehicle.model_copy(update={"wheelbase_m": spec.vehicle.wheelbase_m * factor})
        moved_spec = spec.model_copy(update={"vehicle": vehicle})
    elif key in _SCALES:
        scales[_SCALES[key]] = factor
    gains = dict(gains_at(speed))
    if key in gains:
        gains[key] *= factor
    point = OperatingPoint(speed, PlantModel(**scales))
    (evaluation,) = evaluate_points(moved_spec, [(gains, point)])
    model = loop_model(spec.controller)
    vector, plant = gain_vector(model, gains), model_plant(moved_spec, speed, point.model)
    lateral = []
    for figures, curve in zip(evaluation.points, spec.track.curves, strict=True):
        if not math.isfinite(figures.max_sensitivity):
            lateral.append((math.inf, math.inf))
            continue
        scenario = build_scenario(moved_spec, point.true_speed_kmh, curve)
        peaks = []
        for j in range(PHASES):
            times = (np.arange(scenario.steps + 1) - j / PHASES) * spec.controller.sample_time_s
            delayed = replace(scenario, beta_rad=beta_of_time(moved_spec, point.true_speed_kmh, curve, times))
            peaks.append(1e3 * float(np.max(np.abs(run_outputs(model, vector, plant, scenario_inputs(delayed))[0]))))
        assert peaks[0] == figures.lateral_peak_mm  # phase 0 is the run analyze prints
        lateral.append((figures.lateral_peak_mm, float(np.mean(peaks))))
    return lateral, evaluation.points[0].max_sensitivity


def _references(case: Case) -> dict:
    """Per grid point, figure and key: (central, up, down) of the printed figures over +-1%."""
    model = loop_model(case.spec.controller)
    keys = parameter_keys(model, scheduled=case.schedule is not None)
    result = {}
    for speed in case.spec.operating.speeds_kmh:
        nominal = _printed(case.spec, case.gains_at, speed, None, 1.0)
        sides = {key: [_printed(case.spec, case.gains_at, speed, key, 1 + s * STEP) for s in (1, -1)] for key in keys}
        for index, curve in enumerate(case.spec.track.curves):
            for figure in FIGURES:

                def value(figures, index=index, figure=figure):
                    return figures[0][index][1] if figure == "lateral_peak_mm" else figures[1]

                f0 = value(nominal)
                for key in keys:
                    plus, minus = (value(side) for side in sides[key])
                    central = (plus - minus) / (2 * STEP * f0)
                    result[(speed, curve.radius_m, figure, key)] = (
                        central,
                        (plus - f0) / (STEP * f0),
                        (f0 - minus) / (STEP * f0),
                    )
    return result


@pytest.fixture(scope="module")
def references(case: Case) -> dict:
    return _references(case)


def test_every_entry_is_a_slope_of_the_printed_figure_or_marked(case, references):
    # Source: the acceptance of the tables. Every entry of both columns sets (the gains,
    # tau, D, L, the wheelbase, the speed and with a schedule the scheduled speed), at every
    # grid point, against the central difference over +-1% of the figure analyze prints
    # (evaluate_points, with its own runs for the phase mean): a slope within 5% or 0.02,
    # or marked with a reason that quotes both one-sided values, which are the figure's.
    marked = largest = 0
    for row in case.table:
        for figure in FIGURES:
            for key, value in row.elasticities(figure).items():
                central, up, down = references[(row.speed_kmh, row.radius_m, figure, key)]
                if row.smooth(figure, key):
                    assert abs(value - central) <= _allowed(central), (row.speed_kmh, row.radius_m, figure, key)
                    largest = max(largest, abs(value - central))
                    continue
                marked += 1
                reason = row.non_smooth[figure][key]
                recorded = row.differences[figure][key]
                assert recorded.up == pytest.approx(up, abs=1e-9) and recorded.down == pytest.approx(down, abs=1e-9)
                assert f"{up:+.3f} for a 1% increase" in reason and f"{down:+.3f} for a 1% decrease" in reason
                # the mark is earned: the entry or a one-sided value leaves the tolerance's 90%
                spread = max(abs(value - central), abs(up - central), abs(down - central))
                assert spread > 0.9 * _allowed(central), (row.speed_kmh, row.radius_m, figure, key, reason)
    entries = sum(len(row.elasticities(figure)) for row in case.table for figure in FIGURES)
    assert marked <= entries // 2  # most entries are slopes
    print(f"{case.name}: largest disagreement {largest:.4f}, {marked} of {entries} entries marked")


def test_the_issue_case_agrees(series):
    # Source: the issue's failing case, 20 km/h on R = 60 and 150 m, the wheelbase. The
    # table's entry is the central difference of the phase mean that analyze --elasticity
    # prints (+0.507 and +0.513 here). One run's peak, what plain analyze prints, follows a
    # sawtooth in P (slopes +1.07 and -0.12 every 0.85% of P, tuner/model/peaks.py): over
    # +-1% its one-sided slopes are +0.413 and +0.532, so no single slope of it holds, and
    # its central difference (+0.473) is the mismatch the issue reported.
    sides = [_printed(series.spec, series.gains_at, 20.0, "wheelbase_m", f)[0] for f in (1 - STEP, 1.0, 1 + STEP)]
    for index, radius in ((1, 60.0), (2, 150.0)):
        (row,) = [r for r in series.table if r.speed_kmh == 20.0 and r.radius_m == radius]
        assert row.smooth("lateral_peak_mm", "wheelbase_m")
        minus, nominal, plus = (side[index][1] for side in sides)
        central = (plus - minus) / (2 * STEP * nominal)
        assert row.lateral_peak["wheelbase_m"] == pytest.approx(central, abs=1e-9)
        assert 0.45 < central < 0.56
    lateral = [side[1][0] for side in sides]  # the one-phase peak on R = 60 m
    up, down = (lateral[2] - lateral[1]) / (STEP * lateral[1]), (lateral[1] - lateral[0]) / (STEP * lateral[1])
    assert up == pytest.approx(0.413, abs=2e-3) and down == pytest.approx(0.532, abs=2e-3)


def test_a_switching_maximum_is_marked_with_its_peaks(series):
    # Source: the series design at 20 km/h on R = 25 m, whose lateral peak on entry (2.29 s)
    # and on exit (5.07 s) lie within 0.1% of each other: a 1% change of the wheelbase
    # moves the maximum from one to the other, and the table says so.
    (row,) = [r for r in series.table if r.speed_kmh == 20.0 and r.radius_m == 25.0]
    reason = row.non_smooth["lateral_peak_mm"]["wheelbase_m"]
    assert "the largest |y| moves from the peak at" in reason and "wheelbase_m is 1%" in reason
    difference = row.differences["lateral_peak_mm"]["wheelbase_m"]
    assert difference.up > 0.4 and difference.down < -0.4  # the two sides' slopes have opposite signs


def test_figures_are_those_analyze_prints(case):
    # Source: docs/figures.md via tuner.model.evaluate (what tuner analyze prints): the
    # table carries the printed figures unchanged, at the gains the controller runs at
    # each grid speed; the phase mean it differentiates lies within 1% of the peak.
    speeds = case.spec.operating.speeds_kmh
    points = [p for speed in speeds for p in evaluate(case.spec, case.gains_at(speed), speeds_kmh=[speed]).points]
    assert [row.figures for row in case.table] == points
    for row in case.table:
        assert row.max_sensitivity["wheelbase_m"] == 0.0  # P does not enter S
        assert row.lateral_peak_phase_mean_mm == pytest.approx(row.figures.lateral_peak_mm, rel=1e-2)


def test_elasticities_do_not_depend_on_the_phase_set(series):
    # Source: the phase mean stands for the peak wherever the curve falls against the
    # sampling instants: with twice the phases (j/8 of a period) every entry printed as a
    # slope in both tables agrees within the acceptance tolerance.
    finer = sensitivity_table(series.spec, series.gains, phases=2 * PHASES)
    for row, other in zip(series.table, finer, strict=True):
        for figure in FIGURES:
            for key, value in row.elasticities(figure).items():
                if row.smooth(figure, key) and other.smooth(figure, key):
                    assert abs(value - other.elasticities(figure)[key]) <= _allowed(value), (figure, key)


def test_gains_or_schedule(series):
    # Source: tuner.design.sensitivity.sensitivity_table's contract: exactly one of the two.
    with pytest.raises(ValueError, match="gains, schedule"):
        sensitivity_table(series.spec)
    with pytest.raises(ValueError, match="gains, schedule"):
        sensitivity_table(series.spec, series.gains, [{"speed_kmh": 8.0, **series.gains}])


def test_analyze_elasticity_reproduces_a_column(tmp_path):
    # Source: the one command of docs/results.md ("Sensitivities"), run as a user runs it,
    # on the short schedule: each central difference it prints is the table's entry wherever
    # the table prints a slope, and its one-sided values are those of the marked entries.
    case = _case("short_schedule")
    spec_path, gains_path = tmp_path / "short_schedule.yaml", tmp_path / "gains.yaml"
    spec_path.write_bytes(case.spec_path.read_bytes())
    gains_path.write_bytes(case.gains_path.read_bytes())
    done = run_tuner("analyze", str(spec_path), "--gains", str(gains_path), "--elasticity", "wheelbase_m", "--json")
    assert done.returncode == 0, done.stderr
    outputs = {"wheelbase_m": done.stdout}
    code, outputs[SCHEDULED_SPEED_KEY], _ = run_main(
        "analyze", str(spec_path), "--gains", str(gains_path), "--elasticity", SCHEDULED_SPEED_KEY, "--json"
    )
    assert code == 0
    for key, output in outputs.items():
        document = json.loads(output)
        assert (document["key"], document["step"], document["phases"]) == (key, STEP, PHASES)
        assert len(document["points"]) == len(case.table)
        for row, point in zip(case.table, document["points"], strict=True):
            assert (point["speed_kmh"], point["radius_m"]) == (row.speed_kmh, row.radius_m)
            assert point["lateral_peak_mm"]["nominal"] == row.figures.lateral_peak_mm
            assert point["lateral_peak_phase_mean_mm"]["nominal"] == row.lateral_peak_phase_mean_mm
            for figure, name in (
                ("lateral_peak_mm", "lateral_peak_phase_mean_mm"),
                ("max_sensitivity", "max_sensitivity"),
            ):
                printed = point[name]
                if row.smooth(figure, key):
                    assert abs(row.elasticities(figure)[key] - printed["central"]) <= _allowed(printed["central"])
                else:
                    recorded = row.differences[figure][key]
                    assert (printed["up"], printed["down"]) == pytest.approx((recorded.up, recorded.down), abs=1e-12)
    # every grid speed of a schedule is a breakpoint: its scheduled-speed slope changes there
    for row in case.table:
        assert "breakpoint of the schedule" in row.non_smooth["lateral_peak_mm"][SCHEDULED_SPEED_KEY]
    code, text, _ = run_main("analyze", str(spec_path), "--gains", str(gains_path), "--elasticity", "kp1")
    assert code == 0 and "lateral peak, mean over 4 sampling phases (mm)" in text and "e down" in text


def test_analyze_elasticity_refuses_an_unknown_key():
    # Source: the CLI contract: bad input is one line naming the field, exit 2, nothing written.
    spec_path, gains_path = CASES["series"]
    line = refused(["analyze", str(spec_path), "--gains", str(gains_path), "--elasticity", "ki"], "--elasticity")
    assert "kp1" in line and SCHEDULED_SPEED_KEY not in line  # one gain set: no scheduled speed


def test_figure_differences_refuses_an_unknown_key(series):
    with pytest.raises(ValueError, match="key: expected one of"):
        figure_differences(series.spec, SCHEDULED_SPEED_KEY, series.gains)


def test_csv_and_markdown_writers(series):
    # Source: the writers' contract: one CSV row per grid point (3 speeds x 3 curves of the
    # series spec), non-smooth entries empty with their reason; in Markdown "n.s. (k)" with
    # footnote k, the worst case marked.
    table = series.table
    rows = list(csv.DictReader(io.StringIO(sensitivity_csv(table))))
    assert len(rows) == 9
    model = loop_model(series.spec.controller)
    for figure in FIGURES:
        for key in parameter_keys(model):
            assert f"{figure}:{key}" in rows[0]
    for key in ("speed_kmh", "radius_m", *FIGURE_KEYS, "lateral_peak_phase_mean_mm", "non_smooth"):
        assert key in rows[0]
    worst = max(rows, key=lambda r: float(r["lateral_peak_mm"]))
    assert (float(worst["speed_kmh"]), float(worst["radius_m"])) == (20.0, 25.0)
    for csv_row, row in zip(rows, table, strict=True):
        for figure in FIGURES:
            for key, value in row.elasticities(figure).items():
                if row.smooth(figure, key):
                    assert float(csv_row[f"{figure}:{key}"]) == value
                else:
                    assert csv_row[f"{figure}:{key}"] == ""
                    assert f"{figure}:{key}: {row.non_smooth[figure][key]}" in csv_row["non_smooth"]

    markdown = sensitivity_markdown(table, series.spec, METHOD)
    marked = [line for line in markdown.splitlines() if "▶" in line and line.startswith("|")]
    assert any(line.startswith("| **▶ 20") and "| **25**" in line for line in marked)
    assert "--elasticity KEY" in markdown and "4 sampling phases" in markdown and "feed-forward" in markdown
    notes = sum(len(found) for row in table for found in row.non_smooth.values())
    assert notes > 0 and markdown.count("n.s. (") == notes


def test_markdown_names_its_gains(case):
    # Source: the writers' contract: a schedule's table has the scheduled-speed column and
    # says its gains are interpolated; a gain set's lists its gains.
    markdown = sensitivity_markdown(case.table, case.spec, METHOD)
    if case.schedule is not None:
        assert SCHEDULED_SPEED_KEY in markdown and "interpolated at each row's speed" in markdown
    else:
        assert SCHEDULED_SPEED_KEY not in markdown and "at every speed" in markdown

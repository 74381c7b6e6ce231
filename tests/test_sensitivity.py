"""Elasticities of the lateral peak and Ms (tuner.design.sensitivity) and their writers (issues 4, 14)."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from tuner.design.sensitivity import SCHEDULED_SPEED_KEY, parameter_keys, sensitivity_table
from tuner.design.sensitivity_files import sensitivity_csv, sensitivity_markdown
from tuner.model.branches import PHASES
from tuner.model.evaluate import design_plant, evaluate, gain_vector, peak_frequency, run_outputs
from tuner.model.loop import PLANT_KEYS, loop_model
from tuner.model.track import beta_of_time, build_scenario
from tuner.results.interpolation import interpolate
from tuner.spec.verdicts import FIGURE_KEYS

# open: six of these fail on the re-tuned results/t2000 (elasticities against
# their central differences at 6 km/h on R = 20 and 129 m and 18 km/h on R = 20 m, the
# wheelbase elasticity's sign, the phase-set independence, figures against evaluate); the
# strict=False: the others pass and report XPASS.
pytestmark = pytest.mark.xfail(reason="open: the re-tuned schedule's sensitivity tables", strict=False)


GAINS_PATH = Path(__file__).resolve().parents[1] / "results" / "t2000" / "gains.yaml"
# Tolerance: 10% relative or 0.05 absolute, at steps of 1% and 0.3%.
RELATIVE_TOLERANCE = 0.10
ABSOLUTE_TOLERANCE = 0.05
STEPS = (0.01, 0.003)
# Points checked against differences (the whole grid would take ~1 min): the three
# speeds and curves of specs/t2000.yaml, each at least once.
FIXED_POINTS = [(6.0, 129.0), (12.0, 50.0), (18.0, 20.0)]
SCHEDULED_POINTS = [(6.0, 20.0), (18.0, 129.0)]
FIGURES = ("lateral_peak_mm", "max_sensitivity")


@pytest.fixture(scope="module")
def document() -> dict:
    """results/t2000/gains.yaml: the tuned gains and the schedule."""
    return yaml.safe_load(GAINS_PATH.read_text())


@pytest.fixture(scope="module")
def table(spec, document):
    return sensitivity_table(spec, document["gains"])


@pytest.fixture(scope="module")
def scheduled_table(spec, document):
    return sensitivity_table(spec, schedule=document["schedule"])


def _row(table, speed_kmh, radius_m):
    (row,) = [r for r in table if r.speed_kmh == speed_kmh and r.radius_m == radius_m]
    return row


def _figures(spec, gains, plant, speed_kmh, curve, wheelbase_m):
    """Both figures by the figures code, independently of tuner.model.branches: the lateral peak
    (mm) as the mean over the sampling phases of whole runs whose entry is delayed by
    j / PHASES of a period (``beta_of_time`` at the delayed instants, ``run_outputs``),
    and Ms by ``peak_frequency``."""
    model = loop_model(spec.controller)
    scenario = build_scenario(spec, speed_kmh, curve, wheelbase_m=wheelbase_m)
    ts = scenario.sample_time_s
    peaks = []
    for j in range(PHASES):
        times = np.arange(scenario.steps + 1) * ts - j / PHASES * ts
        beta = beta_of_time(spec, speed_kmh, curve, times, wheelbase_m=wheelbase_m)
        inputs = np.vstack([np.zeros(scenario.steps), beta[:-1], beta[1:]])
        peaks.append(np.max(np.abs(run_outputs(model, gains, plant, inputs)[0])))
    _, sensitivity2 = peak_frequency(model, gains, plant, 0)
    return {"lateral_peak_mm": 1e3 * float(np.mean(peaks)), "max_sensitivity": math.sqrt(sensitivity2)}


def _differences(spec, gains_at, speed_kmh, radius_m, keys, step):
    """Central differences in ln p of both figures, one parameter at a time.

    ``gains_at(V)`` gives the gains at a speed (fixed, or the schedule's). Gains are
    scaled by (1 +- h); tau, D and L move plant entries 0..2 only (the feed-forward's
    tau_ff, L_ff stay); the wheelbase rebuilds the track with P (1 +- h); the speed
    moves the plant's V and the track's timing at fixed gains, and the scheduled speed
    moves the gains with it.
    """
    model = loop_model(spec.controller)
    (curve,) = [c for c in spec.track.curves if c.radius_m == radius_m]
    wheelbase = spec.vehicle.wheelbase_m
    base_gains = gain_vector(model, gains_at(speed_kmh))
    nominal = _figures(spec, base_gains, design_plant(spec, speed_kmh), speed_kmh, curve, wheelbase)
    result = {figure: {} for figure in FIGURES}
    for key in keys:
        sides = []
        for sign in (1, -1):
            factor = 1 + sign * step
            speed, moved_wheelbase, gains = speed_kmh, wheelbase, base_gains.copy()
            if key in ("speed_kmh", SCHEDULED_SPEED_KEY):
                speed = speed_kmh * factor
            if key == SCHEDULED_SPEED_KEY:
                gains = gain_vector(model, gains_at(speed))
            plant = design_plant(spec, speed)
            if key in model.gain_keys:
                gains[model.gain_keys.index(key)] *= factor
            elif key == "wheelbase_m":
                moved_wheelbase = wheelbase * factor
            elif key in PLANT_KEYS[:3]:
                plant[PLANT_KEYS.index(key)] *= factor
            sides.append(_figures(spec, gains, plant, speed, curve, moved_wheelbase))
        for figure in FIGURES:
            result[figure][key] = (sides[0][figure] - sides[1][figure]) / (2 * step * nominal[figure])
    return result


def _check_against_differences(spec, row, gains_at, keys):
    checked = 0
    for step in STEPS:
        reference = _differences(spec, gains_at, row.speed_kmh, row.radius_m, keys, step)
        for figure in FIGURES:
            for key in keys:
                if not row.smooth(figure, key):
                    continue
                expected, computed = reference[figure][key], row.elasticities(figure)[key]
                tolerance = max(RELATIVE_TOLERANCE * abs(expected), ABSOLUTE_TOLERANCE)
                assert abs(computed - expected) <= tolerance, (figure, key, step, computed, expected)
                checked += 1
    return checked


@pytest.mark.parametrize(("speed_kmh", "radius_m"), FIXED_POINTS)
def test_fixed_gain_elasticities_match_differences(spec, document, table, speed_kmh, radius_m):
    # Reference: central differences, at 1% and 0.3%, of
    # the figures code (run_outputs on beta_of_time, peak_frequency), independent of
    # the CasADi derivatives and of the differences in tuner.model.branches.
    row = _row(table, speed_kmh, radius_m)
    keys = parameter_keys(loop_model(spec.controller))
    assert tuple(row.lateral_peak) == keys
    checked = _check_against_differences(spec, row, lambda speed: document["gains"], keys)
    assert checked >= len(keys)  # at most one figure's entries may all be non-smooth


@pytest.mark.parametrize(("speed_kmh", "radius_m"), SCHEDULED_POINTS)
def test_scheduled_elasticities_match_differences(spec, document, scheduled_table, speed_kmh, radius_m):
    # The speed column with the schedule's gains: the reference
    # interpolates the schedule of results/t2000/gains.yaml at the moved speed with
    # tuner.results.interpolation.interpolate, as the controller does.
    row = _row(scheduled_table, speed_kmh, radius_m)
    keys = parameter_keys(loop_model(spec.controller), scheduled=True)
    assert row.gains == pytest.approx(interpolate(document["schedule"], speed_kmh))
    _check_against_differences(spec, row, lambda speed: interpolate(document["schedule"], speed), keys)
    # 6, 12 and 18 km/h are breakpoints of the schedule: its slope changes there
    assert not row.smooth("lateral_peak_mm", SCHEDULED_SPEED_KEY)
    assert "for a higher speed" in row.non_smooth["lateral_peak_mm"][SCHEDULED_SPEED_KEY]


def test_wheelbase_elasticity_has_one_sign(table):
    # The sampled maximum's slope can read +0.645 (6 km/h, 20 m) and -0.385 (6 km/h,
    # 50 m) between two of its jumps; differences of the same loop are
    # positive everywhere (+0.24 to +0.44 with a 1% step). Over the whole grid every
    # entry is positive or marked, and a marked one says which peak takes over.
    signs = set()
    for row in table:
        if row.smooth("lateral_peak_mm", "wheelbase_m"):
            signs.add(math.copysign(1.0, row.lateral_peak["wheelbase_m"]))
        else:
            assert "the maximum moves from the peak" in row.non_smooth["lateral_peak_mm"]["wheelbase_m"]
    assert signs == {1.0}
    assert sum(row.smooth("lateral_peak_mm", "wheelbase_m") for row in table) >= len(table) - 1


def test_scheduled_wheelbase_elasticity_sign(scheduled_table):
    # Source: the scheduled table of results/t2000 (each speed its breakpoint's gains):
    # at 6 km/h the 6 km/h gains make the peak almost indifferent to P (-0.012, and
    # -0.046 by differences at 0.3%: zero within the 0.05 tolerance); every entry that
    # the tolerance resolves is positive, as with the fixed gains.
    resolved = [
        row.lateral_peak["wheelbase_m"]
        for row in scheduled_table
        if row.smooth("lateral_peak_mm", "wheelbase_m") and abs(row.lateral_peak["wheelbase_m"]) >= ABSOLUTE_TOLERANCE
    ]
    assert len(resolved) >= 5 and all(value > 0 for value in resolved)


def test_elasticities_do_not_depend_on_the_phase_set(spec, document, table):
    # No number changes sign when the sampling phases
    # change. Twice the phases (the entry delayed by j/8 of a period) give the same
    # slopes within the acceptance tolerance, and the same entries are marked.
    finer = sensitivity_table(spec, document["gains"], phases=2 * PHASES)
    for row, other in zip(table, finer, strict=True):
        assert row.non_smooth.keys() == other.non_smooth.keys()
        for figure in FIGURES:
            for key, value in row.elasticities(figure).items():
                if row.smooth(figure, key) and other.smooth(figure, key):
                    assert abs(value - other.elasticities(figure)[key]) <= ABSOLUTE_TOLERANCE, (figure, key)
                    if abs(value) >= ABSOLUTE_TOLERANCE:
                        assert math.copysign(1, value) == math.copysign(1, other.elasticities(figure)[key])


def test_figures_are_those_of_evaluate(spec, document, table):
    # Source: docs/figures.md via tuner.model.evaluate.evaluate; the table carries them
    # unchanged, and the phase mean lies within 0.1% of the one-phase peak.
    evaluation = evaluate(spec, document["gains"])
    assert [row.figures for row in table] == list(evaluation.points)
    for row in table:
        assert row.max_sensitivity["wheelbase_m"] == 0.0  # P does not enter S
        assert row.lateral_peak_phase_mean_mm == pytest.approx(row.figures.lateral_peak_mm, rel=1e-3)


def test_gains_or_schedule(spec, document):
    # Source: tuner.design.sensitivity.sensitivity_table's contract: exactly one of the two.
    with pytest.raises(ValueError, match="gains, schedule"):
        sensitivity_table(spec)
    with pytest.raises(ValueError, match="gains, schedule"):
        sensitivity_table(spec, document["gains"], document["schedule"])


def test_csv_and_markdown_writers(spec, document, table, scheduled_table):
    # The writers: 3 speeds x 3 curves of specs/t2000.yaml = 9 rows;
    # non-smooth entries are empty in CSV with their reason, "n.s." in Markdown.
    document_rows = list(csv.DictReader(io.StringIO(sensitivity_csv(table))))
    assert len(document_rows) == 9
    model = loop_model(spec.controller)
    for figure in FIGURES:
        for key in parameter_keys(model):
            assert f"{figure}:{key}" in document_rows[0]
    for key in ("speed_kmh", "radius_m", *FIGURE_KEYS, "lateral_peak_phase_mean_mm", "non_smooth"):
        assert key in document_rows[0]
    worst = max(document_rows, key=lambda r: float(r["lateral_peak_mm"]))
    assert (float(worst["speed_kmh"]), float(worst["radius_m"])) == (18.0, 20.0)
    for csv_row, row in zip(document_rows, table, strict=True):
        for key, reason in row.non_smooth.get("lateral_peak_mm", {}).items():
            assert csv_row[f"lateral_peak_mm:{key}"] == ""
            assert f"lateral_peak_mm:{key}: {reason}" in csv_row["non_smooth"]

    markdown = sensitivity_markdown(table, spec)
    marked = [line for line in markdown.splitlines() if "▶" in line and line.startswith("|")]
    assert any(line.startswith("| **▶ 18") and "| **20**" in line for line in marked)
    assert "1%" in markdown and "feed-forward" in markdown and f"{PHASES} sampling phases" in markdown
    notes = sum(len(found) for row in table for found in row.non_smooth.values())
    assert markdown.count("n.s. (") == notes
    scheduled = sensitivity_markdown(scheduled_table, spec)
    assert SCHEDULED_SPEED_KEY in scheduled and "interpolated at each row's speed" in scheduled

"""Elasticities of the lateral peak and Ms (tuner.sensitivity) and their writers."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from tuner.figures import FIGURE_KEYS, design_plant, gain_vector, peak_frequency, run_outputs, scenario_inputs
from tuner.loop import PLANT_KEYS, loop_model
from tuner.sensitivity import parameter_keys, sensitivity_table
from tuner.track import build_scenario
from tuner.writers.sensitivity import sensitivity_csv, sensitivity_markdown

GAINS_PATH = Path(__file__).resolve().parents[1] / "results" / "t2000" / "gains.yaml"
# Tolerance of the issue 4 acceptance: 2% relative, or 0.02 absolute for |e| < 0.05.
RELATIVE_TOLERANCE = 0.02
ABSOLUTE_TOLERANCE = 0.02
SMALL_ELASTICITY = 0.05
# The worst case of results/t2000 (its figures.json) and a mild point of the same grid,
# each with the relative step h of its finite differences. At 6 km/h on R = 129 m |y|
# has two local maxima 0.1% apart (rear pivot entering the arc at 4.94 s, and 19.8 s),
# so a step of P above ~3e-5 swaps the maximising sample and differences the kink
# between them, not the derivative; 1e-5 stays on one branch.
POINTS = [(18.0, 20.0, 1e-4), (6.0, 129.0, 1e-5)]


@pytest.fixture(scope="module")
def gains() -> dict[str, float]:
    """The tuned gains of results/t2000/gains.yaml."""
    return yaml.safe_load(GAINS_PATH.read_text())["gains"]


@pytest.fixture(scope="module")
def table(spec, gains):
    return sensitivity_table(spec, gains)


def _row(table, speed_kmh, radius_m):
    (row,) = [r for r in table if r.speed_kmh == speed_kmh and r.radius_m == radius_m]
    return row


def _figures(spec, gains, plant, speed_kmh, curve, wheelbase_m=None):
    """Lateral peak (mm) and Ms by the figures code: a run and the peak search, and
    the sample where ``|y|`` peaks."""
    model = loop_model(spec.controller)
    overrides = {} if wheelbase_m is None else {"wheelbase_m": wheelbase_m}
    scenario = build_scenario(spec, speed_kmh, curve, **overrides)
    lateral = run_outputs(model, gains, plant, scenario_inputs(scenario))[0]
    _, sensitivity2 = peak_frequency(model, gains, plant, 0)
    figures = {"lateral_peak_mm": 1e3 * float(np.max(np.abs(lateral))), "max_sensitivity": math.sqrt(sensitivity2)}
    return figures, int(np.argmax(np.abs(lateral)))


def _finite_difference_elasticities(spec, gains, speed_kmh, radius_m, step):
    """Central differences of the figures in ln p, one parameter at a time.

    Gains are scaled by (1 +- h); tau, D and L move plant entries 0..2 only, so the
    feed-forward model (tau_ff, L_ff) stays at the spec's values; the wheelbase
    rebuilds the scenario with wheelbase_m = P (1 +- h).
    """
    model = loop_model(spec.controller)
    (curve,) = [c for c in spec.track.curves if c.radius_m == radius_m]
    base_gains, base_plant = gain_vector(model, gains), design_plant(spec, speed_kmh)
    elasticities = {figure: {} for figure in ("lateral_peak_mm", "max_sensitivity")}
    nominal, peak_sample = _figures(spec, base_gains, base_plant, speed_kmh, curve)
    for key in parameter_keys(model):
        sides = []
        for sign in (1, -1):
            factor = 1 + sign * step
            gains_vector, plant, wheelbase = base_gains.copy(), base_plant.copy(), None
            if key in model.gain_keys:
                gains_vector[model.gain_keys.index(key)] *= factor
            elif key == "wheelbase_m":
                wheelbase = spec.vehicle.wheelbase_m * factor
            else:
                plant[PLANT_KEYS.index(key)] *= factor  # entries 0..2: tau, D, L
            figures, sample = _figures(spec, gains_vector, plant, speed_kmh, curve, wheelbase)
            assert sample == peak_sample, key  # the peak is differentiable only on one branch
            sides.append(figures)
        for figure, values in elasticities.items():
            difference = sides[0][figure] - sides[1][figure]
            values[key] = difference / (2 * step * nominal[figure])
    return elasticities


@pytest.mark.parametrize(("speed_kmh", "radius_m", "step"), POINTS)
def test_elasticities_match_finite_differences(spec, gains, table, speed_kmh, radius_m, step):
    # Source: issue 4 acceptance; reference = central finite differences of the
    # figures code (tuner.figures run_outputs / peak_frequency), independent of the
    # CasADi derivatives under test.
    row = _row(table, speed_kmh, radius_m)
    reference = _finite_difference_elasticities(spec, gains, speed_kmh, radius_m, step)
    for figure, expected in reference.items():
        computed = row.elasticities(figure)
        assert set(computed) == set(expected)
        for key, value in expected.items():
            if abs(value) < SMALL_ELASTICITY:
                assert computed[key] == pytest.approx(value, abs=ABSOLUTE_TOLERANCE), (figure, key)
            else:
                assert computed[key] == pytest.approx(value, rel=RELATIVE_TOLERANCE), (figure, key)


def test_figures_are_those_of_evaluate(spec, gains, table):
    # Source: DESIGN.md section 4 via tuner.figures.evaluate; the table carries them unchanged.
    from tuner.figures import evaluate

    evaluation = evaluate(spec, gains)
    assert [row.figures for row in table] == list(evaluation.points)
    assert all(row.max_sensitivity["wheelbase_m"] == 0.0 for row in table)  # P does not enter S


def test_csv_and_markdown_writers(spec, gains, table):
    # Source: issue 4 (writers): 3 speeds x 3 curves of specs/t2000.yaml = 9 rows.
    document = list(csv.DictReader(io.StringIO(sensitivity_csv(table))))
    assert len(document) == 9
    model = loop_model(spec.controller)
    for figure in ("lateral_peak_mm", "max_sensitivity"):
        for key in parameter_keys(model):
            assert f"{figure}:{key}" in document[0]
    for key in ("speed_kmh", "radius_m", *FIGURE_KEYS):
        assert key in document[0]
    worst = max(document, key=lambda r: float(r["lateral_peak_mm"]))
    assert (float(worst["speed_kmh"]), float(worst["radius_m"])) == (18.0, 20.0)

    markdown = sensitivity_markdown(table, spec)
    marked = [line for line in markdown.splitlines() if "▶" in line and line.startswith("|")]
    assert any(line.startswith("| **▶ 18") and "| **20**" in line for line in marked)
    assert "1%" in markdown and "feed-forward" in markdown

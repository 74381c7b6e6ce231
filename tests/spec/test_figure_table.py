"""The one table of figures (tuner.spec.figures) and what is derived from it.

Each figure's row names its key, label, unit, limit field and gating spec; the verdict
rules, the margins, the tables of ``tuner analyze`` and ``tuner check`` and route.csv's
margin columns are read from it. Here: every row names a real figure and a real spec
field, the spec's ``robustness.gated_specs`` accepts exactly the gating specs of the
table, and a figure exactly at its limit holds while one just past it fails, for every
limit the table names (the limits set by hand below, the figures built to sit on them).
"""

from __future__ import annotations

import dataclasses
import math
import typing
from pathlib import Path

import pytest

from tests.helpers import write_spec_variant
from tuner.gate.render import _COLUMNS as CHECK_COLUMNS
from tuner.results.figures_file import read_figures_document
from tuner.results.route_file import MARGIN_SPECS
from tuner.results.tables import _COLUMNS as TABLE_COLUMNS
from tuner.results.tables import FIGURE_SPECS
from tuner.spec.figures import (
    FIGURES,
    FORMER_NAMES,
    GATED_SPECS,
    GATING,
    LATERAL_TARGET,
    STABLE,
    current_names,
)
from tuner.spec.schema import Actuator, GatedSpec, Specs, load_spec
from tuner.spec.verdicts import FIGURE_KEYS, LOWER_LIMITS, PointFigures, spec_checks, spec_limit, spec_margins

ROOT = Path(__file__).resolve().parents[2]

# every limit the table names, set: a value of each field's own range
LIMITS = {
    "specs.overshoot_pct": 20.0,
    "specs.max_sensitivity": 1.8,
    "specs.max_complementary_sensitivity": 1.3,
    "specs.max_noise_gain": 20.0,
    "specs.max_outer_sensitivity": 1.6,
    "specs.max_inner_sensitivity": 1.7,
    "specs.min_delay_margin_s": 0.05,
    "specs.slowest_decay_s": 20.0,
    "specs.lateral_peak_mm": 8.0,
    "specs.lateral_target_mm": 6.0,
    "specs.bandwidth_ratio": [5.0, 10.0],
    "actuator.stroke_limit_mm": 150.0,
    "actuator.stroke_rate_limit_mm_s": 300.0,
}


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    return load_spec(write_spec_variant(tmp_path_factory.mktemp("spec") / "spec.yaml", LIMITS))


def _point(spec, **values) -> PointFigures:
    """Every figure at its limit (the window's lower edge for the ratio), the loop stable."""
    figures: dict[str, float | None] = dict.fromkeys(FIGURE_KEYS, 1.0)
    for figure in FIGURES:
        limit = spec_limit(spec, figure.gated) if figure.gated else None
        if limit is not None:
            figures[figure.key] = limit[0] if isinstance(limit, tuple) else limit
    figures["spectral_radius"] = 0.5
    figures.update(values)
    return PointFigures(speed_kmh=12.0, radius_m=20.0, angle_deg=37.0, checks=spec_checks(spec, figures), **figures)


def test_every_row_names_a_figure_of_a_point_and_a_field_of_the_spec():
    fields = {field.name for field in dataclasses.fields(PointFigures)}
    assert tuple(figure.key for figure in FIGURES) == FIGURE_KEYS
    assert set(FIGURE_KEYS) <= fields
    sections = {"specs": Specs, "actuator": Actuator}
    for figure in FIGURES:
        assert (figure.limit is None) == (figure.gated is None), figure.key
        if figure.limit is not None:
            section, name = figure.limit.split(".")
            assert name in sections[section].model_fields, figure.limit
    assert set(typing.get_args(GatedSpec)) == set(GATED_SPECS)  # the spec accepts the table's names, no other
    assert MARGIN_SPECS == GATED_SPECS and GATED_SPECS[0] == STABLE
    assert {"delay_margin"} == LOWER_LIMITS


def test_the_tables_columns_are_the_table_s_rows():
    shown = [figure for figure in FIGURES if figure.column]
    assert [column[:3] for column in TABLE_COLUMNS[2:]] == [(f.key, f.label, f.gated) for f in shown]
    assert [column[0] for column in CHECK_COLUMNS] == [f.key for f in shown if f.checked]
    assert "steady_state_error_mm" not in {column[0] for column in CHECK_COLUMNS}  # the check does not compute it
    assert {figure.key: figure.gated for figure in shown if figure.gated is not None} == FIGURE_SPECS


def test_a_figure_at_its_limit_holds_and_one_past_it_fails(spec):
    at_limits = _point(spec, lateral_peak_mm=LIMITS["specs.lateral_target_mm"])
    assert set(at_limits.checks) == {*GATED_SPECS, LATERAL_TARGET}  # every limit is set
    assert all(at_limits.checks.values()), at_limits.checks
    assert all(margin == 0 for name, margin in spec_margins(spec, at_limits).items() if name != "lateral_peak")
    for name, figure in GATING.items():
        limit = spec_limit(spec, name)
        edge = limit[1] if isinstance(limit, tuple) else limit  # the window's upper edge
        past = edge * (1 - 1e-9) if figure.lower else edge * (1 + 1e-9)
        point = _point(spec, **{figure.key: past})
        assert point.checks[name] is False, name
        assert [other for other, ok in point.checks.items() if not ok and other != LATERAL_TARGET] == [name]
        assert spec_margins(spec, point)[name] == pytest.approx(-1e-9, abs=1e-12), name
    absent = _point(spec, delay_margin_s=None, inner_max_sensitivity=None)
    assert absent.checks["delay_margin"] is False and absent.checks["inner_sensitivity"] is False
    assert spec_margins(spec, absent)["delay_margin"] == -math.inf
    unstable = _point(spec, spectral_radius=1.0)
    assert unstable.checks[STABLE] is False and not unstable.passed
    above_target = _point(spec)  # the lateral peak at the allowance, above the target: reported, not gating
    assert above_target.checks[LATERAL_TARGET] is False and above_target.passed


def test_a_former_name_reads_as_the_figure_s_one_name(tmp_path):
    """Mt has one name, its limit's (``max_complementary_sensitivity``), as figure and as
    spec. A file written under a former name still reads: the frozen copy of t2000's
    figures.json (tests/data/t2000) holds the figure as ``peak_complementary_sensitivity``
    (read only here), a spec may list
    ``complementary_sensitivity`` among its gated specs."""
    assert FORMER_NAMES == {
        "peak_complementary_sensitivity": "max_complementary_sensitivity",
        "complementary_sensitivity": "max_complementary_sensitivity",
    }
    assert GATING["max_complementary_sensitivity"].key == "max_complementary_sensitivity"
    figures_path = ROOT / "tests" / "data" / "t2000" / "results" / "figures.json"
    assert '"peak_complementary_sensitivity"' in figures_path.read_text(encoding="utf-8")
    document = read_figures_document(figures_path)
    assert document is not None
    for point in document.points.values():
        assert "peak_complementary_sensitivity" not in point
        assert (
            point["max_complementary_sensitivity"] > 1
        )  # |T_outer| peaks above 1 on t2000 (figures.json's own number)
    older = load_spec(
        write_spec_variant(tmp_path / "older.yaml", {"robustness.gated_specs": ["stable", "complementary_sensitivity"]})
    )
    assert older.robustness is not None
    assert older.robustness.gated_specs == ("stable", "max_complementary_sensitivity")
    point = current_names({"peak_complementary_sensitivity": 1.25, "pass": {"complementary_sensitivity": False}})
    assert point == {"max_complementary_sensitivity": 1.25, "pass": {"max_complementary_sensitivity": False}}

"""The spec reference of docs/spec.md is the one the spec model renders."""

from __future__ import annotations

from tests.helpers import ROOT
from tuner.spec.reference import document_table, reference_rows, render_table
from tuner.spec.schema import Spec


def test_the_spec_reference_is_current() -> None:
    document = (ROOT / "docs" / "spec.md").read_text(encoding="utf-8")
    assert document_table(document) == render_table(), "run: python -m tuner.spec.reference --write docs/spec.md"


def test_rows_follow_the_model() -> None:
    rows = {row[0].strip("`"): row for row in reference_rows()}
    # spec.py: lateral_peak_mm is required, 0.1 to 100 mm; max_sensitivity defaults to 2.0,
    # above 1 and at most 10; at most 10 samples of delay (their plausible ranges)
    assert rows["specs.lateral_peak_mm"][1:5] == ("yes", "", "[0.1, 100.0]", "mm")
    assert rows["specs.max_sensitivity"][1:4] == ("no", "`2`", "> 1, <= 10")
    assert rows["controller.delay_samples"][3] == "[0, 10]"
    assert rows["actuator.stroke_rate_limit_mm_s"][4] == "mm/s"
    # every leaf field of every section has a row
    assert {"vehicle.wheelbase_m", "track.curves[].angle_deg", "solver.seed"} <= set(rows)
    assert all(any(key.split(".")[0] == name for key in rows) for name in Spec.model_fields)
    # `track` is required, as curves or a route file, and has a row of its own
    assert rows["track"][1] == "yes"
    assert rows["track.curves"][1] == "yes, or `track.route_file`"
    assert rows["track.route_file"][1] == "yes, or `track.curves`"
    assert rows["track.transition_m"][1] == "no"

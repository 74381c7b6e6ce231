"""The gate looks where the design did not: dense speeds, figures.json at every point.

* A schedule whose interpolated gains break a spec only between the speeds at which
  the NLP holds its specs (here ``schedule_between: 0``: the breakpoints alone) fails
  ``tuner check``: the gate checks the midpoints between those speeds and seeded
  random speeds as well (:mod:`tuner.gate.schedule`).
* figures.json records the gains of each point, and the gate compares it at every
  point with the gains that point runs, so a figure tampered at the low speed fails.

Every check runs the real command in a subprocess on ``tmp_path`` (STYLE.md habit 8).
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from tests.helpers import run_tuner
from tests.helpers.small_spec import TUNED_GAINS, small_spec_data, write_small_spec
from tuner.gate.schedule import SPEED_SEED
from tuner.model.evaluate import evaluate
from tuner.results.figures_file import evaluation_json
from tuner.results.interpolation import interpolate
from tuner.spec.schema import load_spec, spec_sha256
from tuner.spec.verdicts import Evaluation

_BASE = TUNED_GAINS  # tests/helpers/small_spec.py's spec, tuned at 12 km/h


def _shifted_schedule(shift: float) -> list[dict[str, float]]:
    """Two breakpoints: the outer PI ``shift`` times the tuned one at 10 km/h and 1/shift
    times at 14 km/h, the inner PI the other way round. The series product C1 C2 is the
    tuned one's at each (the PI zeros kept), so each holds; halfway both PIs are
    ``(shift + 1/shift) / 2`` times the tuned ones. For 1.5 that is 1.25 each, the loop
    gain 1.5625 times: Ms 2.07 at 12 km/h against 1.79 and 1.82 at the breakpoints (the
    check's nominal model)."""
    low = {**_BASE, **{key: _BASE[key] * shift for key in ("kp1", "ki1")}}
    low.update({key: _BASE[key] / shift for key in ("kp2", "ki2")})
    high = {**_BASE, **{key: _BASE[key] / shift for key in ("kp1", "ki1")}}
    high.update({key: _BASE[key] * shift for key in ("kp2", "ki2")})
    return [{"speed_kmh": 10.0, **low}, {"speed_kmh": 14.0, **high}]


def _spec(tmp_path: Path) -> Path:
    data = small_spec_data()
    data["operating"] = {"speeds_kmh": [10, 14], "schedule_between": 0}  # the NLP holds the breakpoints only
    # limits that the breakpoints meet with room (Ms 1.79 and 1.82, overshoot 18.7% and 21.1%);
    # the small spec is a series loop, one loop, so no ratio window
    data["specs"].update(max_sensitivity=2.0, overshoot_pct=25)
    return write_small_spec(tmp_path / "shifted.yaml", data)


def _results(tmp_path: Path, spec_path: Path, rows: list[dict[str, float]]) -> Path:
    directory = tmp_path / "results"
    directory.mkdir()
    document = {"gains": {k: v for k, v in rows[-1].items() if k != "speed_kmh"}, "schedule": rows}
    document.update(spec_sha256=spec_sha256(spec_path), structure="F-PII")
    (directory / "gains.yaml").write_text(yaml.safe_dump(document, sort_keys=False))
    return directory


def _check(spec_path: Path, directory: Path) -> tuple[int, dict, str]:
    completed = run_tuner("check", str(spec_path), str(directory), "--json")
    return completed.returncode, json.loads(completed.stdout), completed.stderr


def test_gains_that_break_a_spec_only_between_the_design_speeds_fail_the_check(tmp_path):
    spec_path = _spec(tmp_path)
    code, document, _ = _check(spec_path, _results(tmp_path, spec_path, _shifted_schedule(1.5)))
    assert code == 1 and document["pass"] is False
    assert document["speeds"]["seed"] == SPEED_SEED
    assert 12.0 in document["speeds"]["midpoints_kmh"]  # halfway between the NLP's only two speeds
    points = [(model["name"], point) for model in document["models"] for point in model["points"]]
    failing = {point["speed_kmh"] for _, point in points if not all(point["pass"].values())}
    assert 12.0 in failing
    assert not failing & {10.0, 14.0}  # every spec holds where the design looked
    [middle] = [point for name, point in points if name == "nominal" and point["speed_kmh"] == 12.0]
    assert middle["pass"]["max_sensitivity"] is False and middle["max_sensitivity"] > 2.0


def _figures_json(spec_path: Path, rows: list[dict[str, float]]) -> dict:
    """figures.json as `tuner tune` writes it: the design model's figures at each grid
    point with the gains the schedule runs there, and those gains."""
    spec = load_spec(spec_path)
    gains = [interpolate(rows, speed) for speed in spec.operating.speeds_kmh]
    speeds = spec.operating.speeds_kmh
    points = [point for speed, g in zip(speeds, gains, strict=True) for point in evaluate(spec, g, [speed]).points]
    extra = {"gains": gains[-1], "status": "converged, verified", "objective": 0.0}
    return json.loads(evaluation_json(Evaluation(tuple(points)), extra, gains))


def test_figures_json_is_compared_at_every_point_and_a_low_speed_tampered_fails(tmp_path):
    spec_path = _spec(tmp_path)
    rows = _shifted_schedule(1.1)  # halfway the loop gain 1.009 times the tuned one's: every spec holds
    directory = _results(tmp_path, spec_path, rows)
    figures = _figures_json(spec_path, rows)
    # each point runs its breakpoint's gains; the document's one `gains` is the top speed's
    assert [point["gains"] for point in figures["points"]] == [
        {key: value for key, value in row.items() if key != "speed_kmh"} for row in rows
    ]
    (directory / "figures.json").write_text(json.dumps(figures))
    code, document, _ = _check(spec_path, directory)
    assert (code, document["findings"]) == (0, [])  # the design model's figures agree at 10 and at 14 km/h
    low = next(point for point in figures["points"] if point["speed_kmh"] == 10.0)
    low["lateral_peak_mm"] *= 1.05  # 5%: beyond the 1% the two implementations agree to
    (directory / "figures.json").write_text(json.dumps(figures))
    code, document, stderr = _check(spec_path, directory)
    [finding] = document["findings"]
    assert "lateral_peak_mm at 10 km/h on R = 50 m" in finding and finding in stderr
    assert code == 1


def test_a_schedules_figures_json_without_gains_per_point_is_a_finding(tmp_path):
    spec_path = _spec(tmp_path)
    rows = _shifted_schedule(1.1)
    directory = _results(tmp_path, spec_path, rows)
    figures = _figures_json(spec_path, rows)
    for point in figures["points"]:
        del point["gains"]  # a figures.json without per-point gains: one `gains`, the top speed's
    (directory / "figures.json").write_text(json.dumps(figures))
    _, document, _ = _check(spec_path, directory)
    [finding] = document["findings"]
    assert "records no gains per point (2 of 2 points)" in finding and "re-run tuner tune" in finding

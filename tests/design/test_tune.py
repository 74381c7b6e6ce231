"""`tuner tune`: the NLP's answers checked by the figures code, not by the NLP itself."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.helpers import run_tuner, write_spec_variant
from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.design.pipeline import grid_evaluation, tune
from tuner.design.schedule import verify_schedule
from tuner.design.solve import objective_value
from tuner.gate.gate import gains_at
from tuner.gate.points import check_models, check_point
from tuner.model.evaluate import evaluate
from tuner.model.scenarios import box_corners
from tuner.results.gains import read_gains_file
from tuner.spec.schema import Spec, load_spec
from tuner.spec.trust import backed_off

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SPEC = ROOT / "specs" / "t2000.yaml"
# the repository's own committed results, read live: the tests of them hold whatever a re-tune
# writes (they meet every spec, no feasible step improves them), and pin no number of theirs
COMMITTED_GAINS = ROOT / "results" / "t2000" / "gains.yaml"


def _write_spec(tmp_path: Path, changes: dict, name: str = "variant.yaml") -> Path:
    return write_spec_variant(tmp_path / name, changes)


def _committed_figures(spec: Spec, scale: dict[str, float] | None = None):
    """The figures at the grid of the committed schedule (each gain times ``scale``)."""
    record = read_gains_file(COMMITTED_GAINS, spec.controller.structure)
    rows = [{key: value * (scale or {}).get(key, 1.0) for key, value in row.items()} for row in record.schedule]
    speeds = [row["speed_kmh"] for row in rows]
    return grid_evaluation(spec, speeds, [{k: v for k, v in row.items() if k != "speed_kmh"} for row in rows])


def test_committed_results_meet_every_spec_where_the_paper_gains_fail():
    # Tuned F-PII meets the 8 mm allowance everywhere; eq. 20 fails at most points.
    spec = load_spec(DEFAULT_SPEC)
    tuned_figures = _committed_figures(spec)
    paper_figures = evaluate(spec, dict(spec.controller.gains))
    assert tuned_figures.passed
    assert all(point.lateral_peak_mm <= 8.0 for point in tuned_figures.points)
    # The figures code above wrote the committed files; the independent check (tuner.gate:
    # RK4 on the continuous plant, python-control, its own interpolation of the schedule)
    # shares none of it. Its nominal model holds every gating spec at every grid point too.
    record = read_gains_file(COMMITTED_GAINS, spec.controller.structure)
    nominal = check_models(spec)[0]
    assert nominal.name == "nominal"
    for speed in spec.operating.speeds_kmh:
        for point in check_point(spec, nominal, gains_at(record, speed), speed):
            assert point.passed, (speed, point.figures.radius_m, point.failing)
            assert point.figures.lateral_peak_mm <= 8.0
    failing = [point for point in paper_figures.points if point.lateral_peak_mm > 8.0]
    assert len(failing) >= 5  # of 9 (docs/figures.md, reference numbers: "miss the allowance badly")


def test_no_feasible_perturbation_improves_the_objective():
    # Local optimality of the committed schedule, judged by the figures code alone:
    # every +-1% move of one gain at every breakpoint either breaks a limit (at the grid,
    # or a gated spec at a breakpoint under a corner of the robustness box) or does not
    # lower the worst lateral peak by more than 0.1%. The limits are those the tune
    # designs against: the spec's moved in by specs.min_margin_pct (1.5% for t2000,
    # tuner.spec.trust.backed_off). Against the spec's own limits every 1% move is inside
    # that margin, and kp1 x1.01 lowers the peak by 1.1% (measured), for no margin left.
    spec = load_spec(DEFAULT_SPEC)
    design = backed_off(spec)
    record = read_gains_file(COMMITTED_GAINS, spec.controller.structure)
    best = objective_value(spec, _committed_figures(spec))
    corners = box_corners(design)
    bounds = spec.gain_bounds()
    lowering = []
    for key in spec.controller.gain_keys:
        for factor in (0.99, 1.01):
            low, high = bounds[key]
            if any(not low <= row[key] * factor <= high for row in record.schedule):
                continue  # the move leaves the search box (t2000's tau_f sits on its 0.05 s bound)
            figures = _committed_figures(design, {key: factor})
            if objective_value(spec, figures) < best * (1 - 1e-3):
                lowering.append((key, factor))
            if not figures.passed:
                continue
            rows = [dict(row, **{key: row[key] * factor}) for row in record.schedule]
            if all(verdict.passed for verdict in verify_schedule(design, rows, corners, per_interval=0)):
                assert objective_value(spec, figures) >= best * (1 - 1e-3), (key, factor)
    # the moves that would lower the peak exist (kp1 and ki2 up, ki1 down: measured), and
    # each of them was judged above and found to break a limit
    assert lowering


def _single_point_spec(tmp_path: Path) -> Spec:
    path = _write_spec(
        tmp_path,
        {
            "controller.structure": "F-PI",
            "controller.topology": "series",  # F-PI has one loop; specs/t2000.yaml is a cascade
            "controller.gains": {"kp": 0.5, "ki": 7.0, "tau_f_s": 3.0},
            "bounds": {"kp": [0.01, 100], "ki": [0.01, 1000], "tau_f_s": [0.999, 1.001]},
            "track.curves": [{"radius_m": 50, "angle_deg": 20}],
            "track.speed_changes": None,  # t2000's runs through 12-18 km/h: one speed here
            "operating.speeds_kmh": [12],
            "operating.schedule_step_kmh": None,
            "robustness": None,
            "specs.bandwidth_ratio": None,
            "specs.overshoot_pct": None,
            "specs.max_noise_gain": None,
            "specs.max_sensitivity": 1.6,
            "actuator.stroke_limit_mm": None,
            "actuator.stroke_rate_limit_mm_s": None,
            "solver": {"starts": 2},
        },
    )
    return load_spec(path)


def test_known_answer_single_point_matches_brute_force(tmp_path):
    # Known answer: F-PI at one speed and curve with tau_f pinned, Ms <= 1.6 the only
    # spec besides the allowance. The optimum over (kp, ki) by brute force on a log
    # grid refined twice around its best point, every candidate judged by the figures.
    spec = _single_point_spec(tmp_path)
    result = tune(spec)
    assert result.status.met

    # each candidate judged against the limits the tune designs to: the spec's moved in by
    # specs.min_margin_pct (1.5% as in specs/t2000.yaml, tuner.spec.trust.backed_off)
    design = backed_off(spec)

    def peak(kp: float, ki: float) -> float:
        figures = evaluate(design, {"kp": kp, "ki": ki, "tau_f_s": 1.0})
        return figures.points[0].lateral_peak_mm if figures.passed else math.inf

    centre, spans = (0.0, 1.0), (2.0, 2.0)  # log10 of (kp, ki) and half-widths in decades
    best = (math.inf, 0.0, 0.0)
    for _ in range(3):
        for log_kp in np.linspace(centre[0] - spans[0], centre[0] + spans[0], 13):
            for log_ki in np.linspace(centre[1] - spans[1], centre[1] + spans[1], 13):
                value = peak(10**log_kp, 10**log_ki)
                if value < best[0]:
                    best = (value, log_kp, log_ki)
        centre, spans = (best[1], best[2]), (spans[0] / 6, spans[1] / 6)
    assert result.objective <= best[0] * 1.01
    assert result.objective >= best[0] * 0.97  # a brute-force grid cannot beat the optimum by much


def test_the_answer_does_not_depend_on_which_process_finishes_first(tmp_path):
    # tuner.design.starts: the starts and their restarts are the same runs, with the same
    # answers, on two processes as on one (where nothing runs concurrently). The small
    # spec (tests/helpers/small_spec.py) with four starts and their restarts off the bounds.
    data = small_spec_data(starts=4, workers=2, bound_restarts=True)
    # kp1 and kp2 held to 1 or less, so an answer ends on a bound and its restarts run
    # too: the series loop is C1 C2 G2 G1, whose gain at high frequency is kp1 kp2 (one
    # gain bounded, the other makes up for it), and 1 is below the small spec's optimum
    # (kp1 kp2 = 1.77, small_spec.TUNED_GAINS)
    data["bounds"] = {"kp1": [0.001, 1.0], "ki1": [0.001, 1000], "kp2": [0.001, 1.0], "ki2": [0.001, 1000]}
    data["bounds"]["tau_f_s"] = [0.05, 10]
    spec = Spec.model_validate(data)
    parallel = tune(spec)
    serial = tune(spec.model_copy(update={"solver": spec.solver.model_copy(update={"workers": 1})}))
    assert [(r.name, r.objective, r.iterations) for r in parallel.starts] == [
        (r.name, r.objective, r.iterations) for r in serial.starts
    ]
    assert parallel.gains == serial.gains
    assert any(r.name.startswith("off-bound-") for r in parallel.starts)  # an answer ends on a bound


@pytest.mark.long
@pytest.mark.parametrize("speeds", [[6, 18]])
def test_infeasible_spec_exits_1_with_a_diagnosis(tmp_path, speeds):
    # 1.2 mm on R = 20 m: met at 6 km/h but not at 18 km/h, so the highest feasible speed
    # lies between (measured on the cascade t2000: 6.914 km/h). t2000's speed-change runs
    # stay in the 6-18 km/h tune and leave the one-speed spec of the proof.
    path = _write_spec(
        tmp_path,
        {
            "specs.lateral_peak_mm": 1.2,
            "specs.lateral_target_mm": None,
            "track.curves": [{"radius_m": 20, "angle_deg": 37}],
            "operating.speeds_kmh": speeds,
            "operating.schedule_step_kmh": None,
            "robustness": None,
            "specs.bandwidth_ratio": [2.5, 10],
            "solver": {"starts": 2},
        },
    )
    output = tmp_path / "out"
    completed = run_tuner("tune", str(path), "-o", str(output), cwd=tmp_path)
    assert completed.returncode == 1, completed.stderr
    # the tune ends by printing the path of its report, written in DIR
    assert f"report: {output / 'report' / 'index.html'}" in completed.stdout
    assert (output / "report" / "index.html").exists() and (output / "report" / "time_worst.png").exists()
    diagnosis = (output / "diagnosis.md").read_text()
    assert "| 18 | 20 | lateral_peak |" in diagnosis
    assert "| 6 | 20 | lateral_peak |" not in diagnosis
    record = yaml.safe_load((output / "gains.yaml").read_text())
    assert record["verdict"] == "not_met"
    (entry,) = record["highest_feasible_speed"]
    highest = entry["speed_kmh"]
    assert entry["radius_m"] == 20.0 and 6 < highest < 18
    # The proof: the recorded gains meet every spec at that speed, by the figures code.
    at_limit = load_spec(
        _write_spec(
            tmp_path,
            {
                "specs.lateral_peak_mm": 1.2,
                "specs.lateral_target_mm": None,
                "track.curves": [{"radius_m": 20, "angle_deg": 37}],
                "track.speed_changes": None,
                "operating.speeds_kmh": [highest],
                "operating.schedule_step_kmh": None,
                "robustness": None,
                "specs.bandwidth_ratio": [2.5, 10],
            },
            "at.yaml",
        )
    )
    assert evaluate(at_limit, entry["gains"]).passed
    # And the least-violating gains fail at 18 km/h only where the diagnosis says.
    assert record["solver"]["objective_value"] > 1.2


def test_a_results_directory_names_its_spec_and_is_not_taken_for_another_specs(tmp_path, small_tuned):
    # `tuner check specs/cityx.yaml results/t2000` must not say the spec "now has" another
    # hash, "re-run tuner tune", and `tuner tune -o DIR` must not silently replace another
    # spec's results. The small spec (tests/helpers/small_spec.py) tuned into DIR, then a spec named
    # "other" (the same data under another name) against DIR.
    other = small_spec_data()
    other["name"] = "other"
    write_small_spec(tmp_path / "other.yaml", other)
    tuned = small_tuned  # `tuner tune small.yaml -o out` in tmp_path
    assert tuned.returncode == 0, tuned.stderr
    record = yaml.safe_load((tmp_path / "out" / "gains.yaml").read_text())
    assert (record["spec_name"], record["spec_path"]) == ("small", "small.yaml")  # the path as given
    before = {path: path.read_bytes() for path in (tmp_path / "out").rglob("*") if path.is_file()}

    refused = run_tuner("tune", "other.yaml", "-o", "out", cwd=tmp_path)
    assert refused.returncode == 2 and refused.stdout == ""
    assert refused.stderr.splitlines() == [
        "tuner: error: -o: out holds the results of spec small (small.yaml), not of spec other (other.yaml); "
        "pass --force to replace them"
    ]
    assert {path: path.read_bytes() for path in (tmp_path / "out").rglob("*") if path.is_file()} == before

    checked = run_tuner("check", "other.yaml", "out", cwd=tmp_path)
    assert checked.returncode == 1, checked.stderr
    assert checked.stderr.splitlines() == [
        "tuner: check failed: out/gains.yaml: the results of spec small (small.yaml), not of spec other "
        "(other.yaml); check them with their own spec, or tune this one (tuner tune other.yaml)"
    ]
    reported = run_tuner("report", "out", "--spec", "other.yaml", cwd=tmp_path)  # the report reads it as check does
    assert reported.returncode == 1 and "the results of spec small (small.yaml), not of spec other" in reported.stderr
    assert {path: path.read_bytes() for path in (tmp_path / "out").rglob("*") if path.is_file()} == before
    # a changed spec of the same name is still the same spec, changed since: re-run tune
    changed = small_spec_data()
    changed["specs"]["lateral_peak_mm"] = 7.0
    write_small_spec(tmp_path / "small.yaml", changed)
    stale = run_tuner("check", "small.yaml", "out", cwd=tmp_path)
    assert stale.returncode == 1 and "now has" in stale.stderr and "re-run tuner tune" in stale.stderr
    assert "the results of spec" not in stale.stderr

    forced = run_tuner("tune", "other.yaml", "-o", "out", "--force", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert yaml.safe_load((tmp_path / "out" / "gains.yaml").read_text())["spec_name"] == "other"


def test_time_limit_flag_bounds_the_tune_in_place_of_the_specs(tmp_path):
    # --time-limit 1 over the small spec's 300 s default (tests/helpers/small_spec.py), with eight
    # starts on one worker (two of them take about a second): the budget runs out during
    # the starts, so the tune ends with the best design so far, names the stage it stopped
    # before and exits 1 (docs/results.md: a time limit is not met).
    spec = write_small_spec(tmp_path / "small.yaml", small_spec_data(starts=8))
    completed = run_tuner("tune", str(spec), "-o", str(tmp_path / "out"), "--time-limit", "1", cwd=tmp_path)
    assert completed.returncode == 1, completed.stderr
    assert "Traceback" not in completed.stderr
    assert "time limit: the 1 s of solver.time_limit_s (or --time-limit) ran out before" in " ".join(
        completed.stdout.split()
    )
    solver = yaml.safe_load((tmp_path / "out" / "gains.yaml").read_text())["solver"]
    assert (solver["time_limit_s"], solver["status"]) == (1.0, "time_limit") and solver["stopped_before"]

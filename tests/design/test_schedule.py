"""The gain schedule designed as a whole: the interpolation the NLP evaluates, the dense
verification, and a schedule whose failure between breakpoints the design must avoid."""

from __future__ import annotations

import itertools
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml

import tuner.design.schedule
from tests.helpers import paper_form
from tuner.cli.export import run_export
from tuner.design.pipeline import breakpoint_chain
from tuner.design.problem import ProblemData, TuningProblem, Windows
from tuner.design.result import StartRecord
from tuner.design.schedule import refine_schedule, schedule_rows, verify_schedule
from tuner.design.starts import run_starts
from tuner.gate.gate import gains_at
from tuner.gate.points import check_models, check_point
from tuner.model.evaluate import evaluate_point
from tuner.model.scenarios import OperatingPoint, ScenarioSet, breakpoint_speeds
from tuner.results.gains import read_gains_file
from tuner.results.interpolation import interpolate
from tuner.spec.schema import load_spec

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "specs" / "t2000.yaml"
GAINS = ROOT / "results" / "t2000" / "gains.yaml"  # the committed results: the property is theirs
SERIES_SCHEDULE = ROOT / "tests" / "data" / "t2000_series_schedule.yaml"  # results/t2000 at 23f812d (series)


def test_breakpoints_cover_the_grid_every_step():
    # specs/t2000.yaml: speeds 6, 12, 18 km/h, schedule_step_kmh 2
    assert breakpoint_speeds(load_spec(SPEC)) == [6, 8, 10, 12, 14, 16, 18]


def test_the_nlp_evaluates_the_gains_the_exported_header_computes(tmp_path):
    # docs/model.md, scenarios: the NLP holds the specs with the gains the controller runs.
    # The reference is the exported C header's tuner_gains_at, compiled and run here.
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.fail("a C compiler is needed to run the exported header")
    spec = load_spec(SPEC)
    scenarios = ScenarioSet.schedule_of_spec(spec)
    rng = np.random.default_rng(7)
    keys = spec.controller.gain_keys
    breakpoints = tuple({key: float(10 ** rng.uniform(-2, 1)) for key in keys} for _ in scenarios.breakpoints_kmh)
    rows = schedule_rows(scenarios.breakpoints_kmh, breakpoints)
    problem = TuningProblem(ProblemData(spec, scenarios), Windows())
    log_gains = np.log([gains[key] for gains in breakpoints for key in keys])
    nlp_gains = np.exp(np.array(problem.point_log_gains(ca.DM(log_gains))))  # one column per operating point
    results = tmp_path / "results"
    results.mkdir()
    document = {
        "gains": breakpoints[-1],
        "spec_sha256": "0" * 64,
        "structure": spec.controller.structure.value,
        "schedule": [dict(row) for row in rows],
        "controller": {
            "structure": spec.controller.structure.value,
            "topology": spec.controller.topology.value,
            "sample_time_s": spec.controller.sample_time_s,
            "delay_samples": spec.controller.delay_samples,
            "discretization": spec.controller.discretization.value,
            "tau_ff_s": spec.actuator.time_constant_s,
            "lever_ff_m": spec.vehicle.lever_m,
        },
    }
    (results / "gains.yaml").write_text(yaml.safe_dump(document))
    assert run_export(results, "c", allow_unverified=True) == 0
    speeds = [point.speed_kmh for point in scenarios.points]
    program = tmp_path / "main.c"
    program.write_text(
        '#include <stdio.h>\n#include "schedule.h"\nint main(void) {\n'
        + "".join(
            f'  {{ tuner_gains_t g = tuner_gains_at({speed!r}); printf("'
            + " ".join("%.17g" for _ in keys)
            + '\\n", '
            + ", ".join(f"g.{key}" for key in keys)
            + "); }\n"
            for speed in speeds
        )
        + "  return 0;\n}\n"
    )
    binary = tmp_path / "main"
    # unverified (no verdict recorded): the header compiles only with the define
    build = [compiler, "-std=c99", "-DTUNER_ALLOW_UNVERIFIED", "-I", str(results), str(program), "-o", str(binary)]
    subprocess.run(build, check=True)
    printed = subprocess.run([str(binary)], capture_output=True, text=True, check=True).stdout.split("\n")
    header = np.array([[float(value) for value in line.split()] for line in printed if line.strip()])
    np.testing.assert_allclose(nlp_gains.T, header, rtol=1e-12)
    for speed, expected in zip(speeds, header, strict=True):  # and the figures code's interpolation too
        np.testing.assert_allclose([interpolate(rows, speed)[key] for key in keys], expected, rtol=1e-12)


def _two_breakpoint_spec(tmp_path: Path):
    # A hand-built case: breakpoints at 6, 12 and 18 km/h, the paper's window [5, 10] on
    # the bandwidth ratio. Each breakpoint alone can hold it; the straight line between two breakpoint
    # designs made separately need not (the ratio is a ratio of bandwidths, and
    # interpolating gains does not interpolate bandwidths).
    data = yaml.safe_load(SPEC.read_text())
    data["operating"] = {"speeds_kmh": [6, 18], "schedule_step_kmh": 6, "schedule_between": 2}
    data["specs"]["bandwidth_ratio"] = [5, 10]
    data.pop("robustness")
    path = tmp_path / "two.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_spec(path)


def test_a_failure_between_breakpoints_is_caught_and_designed_away(tmp_path):
    spec = _two_breakpoint_spec(tmp_path)
    scenarios = ScenarioSet.schedule_of_spec(spec)
    assert scenarios.breakpoints_kmh == (6, 12, 18)
    assert len(scenarios.points) == 7  # the three breakpoints and two speeds inside each interval
    # Design each breakpoint alone (a schedule of one breakpoint at one speed), as a
    # per-speed tuning does, and join the answers.
    alone, records = breakpoint_chain(spec, scenarios, dict(spec.controller.gains), lambda *_: None)
    assert all(any(r.passed for r in records if r.name.startswith(f"{s:g} km/h")) for s in (6, 12, 18))
    joined = schedule_rows(scenarios.breakpoints_kmh, alone)
    between = verify_schedule(spec, joined, per_interval=10)
    separately = [verdict for verdict in between if not verdict.passed]
    # The joint design holds every spec at its design points; its dense verification (10
    # speeds inside each interval) adds a breakpoint where a speed between still fails,
    # and re-solves, until every verified speed holds.
    record = run_starts(spec, scenarios, [("joined", tuple(alone))], lambda _: None, restarts=False)[0][0]
    assert record.passed
    _, refined, schedule, _ = refine_schedule(spec, scenarios, record, lambda _: None)
    assert refined.passed and schedule.passed, [(v.speed_kmh, v.failing) for v in schedule.verdicts if not v.passed]
    assert len(schedule.verdicts) == 10 * (len(schedule.rows) - 1) + len(schedule.rows)
    # and the separately made schedule did fail between its breakpoints (else this case
    # would prove nothing)
    assert separately, "the separately tuned breakpoints held between them: the case is too easy"
    assert all(not verdict.breakpoint for verdict in separately)


def test_committed_schedule_meets_every_spec_between_breakpoints():
    # The committed schedule verified by the figures code at 10 speeds between each pair.
    spec = load_spec(SPEC)
    record = yaml.safe_load(GAINS.read_text())
    rows = tuple(record["schedule"])
    verdicts = verify_schedule(spec, rows, per_interval=10)
    assert len(verdicts) == 11 * (len(rows) - 1) + 1
    assert all(verdict.passed for verdict in verdicts), [v.speed_kmh for v in verdicts if not v.passed]
    worst = max(verdict.lateral_peak_mm for verdict in verdicts)
    assert abs(worst - record["schedule_record"]["worst_lateral_peak_mm"]) < 1e-6
    middle = 0.5 * (rows[0]["speed_kmh"] + rows[1]["speed_kmh"])
    assert all(p.passed for p in evaluate_point(spec, interpolate(rows, middle), OperatingPoint(middle)).points)
    # The figures code above wrote the schedule; the independent check (tuner.gate: RK4
    # on the continuous plant, python-control, its own interpolation of the schedule)
    # shares none of it. Its nominal model holds every gating spec at the middle of every
    # interval, a speed neither the tune's verification nor tuner check's dense grid visits.
    nominal = check_models(spec)[0]
    assert nominal.name == "nominal"
    committed = read_gains_file(GAINS, spec.controller.structure)
    for low, high in itertools.pairwise(rows):
        speed = 0.5 * (low["speed_kmh"] + high["speed_kmh"])
        for point in check_point(spec, nominal, gains_at(committed, speed), speed):
            assert point.passed, (speed, point.figures.radius_m, point.failing)


def _shifted_ends(shift: float = 1.5) -> tuple[dict[str, float], dict[str, float]]:
    """The series schedule's end breakpoints (6 and 18 km/h; results/t2000 before t2000
    became a cascade, tests/data/t2000_series_schedule.yaml) with the outer PI ``shift``
    times its own at 6 km/h and 1/shift times at 18, the inner PI the other way round.
    Series closes one loop, C1 C2 G2 G1: each end's loop is its own, and so is every
    figure at its speed. Halfway the interpolated PIs are not the interpolated loop's:
    measured (tuner.model.evaluate), Ms 1.526 at 6 km/h and 1.556 at 18 as unshifted, and
    1.840 at 12 km/h against 1.552 for the unshifted ends."""
    rows = yaml.safe_load(SERIES_SCHEDULE.read_text())["schedule"]
    low, high = dict(rows[0]), dict(rows[-1])
    for key in ("kp1", "ki1"):
        low[key], high[key] = low[key] * shift, high[key] / shift
    for key in ("kp2", "ki2"):
        low[key], high[key] = low[key] / shift, high[key] * shift
    return low, high


def test_a_schedule_that_breaks_a_spec_between_breakpoints_is_reported():
    # The shifted ends (above) on the spec in the form the series schedule was tuned for
    # (paper_form, series and first crossings): each holds every spec at its own speed,
    # but interpolating gains does not interpolate the loop, and the straight line
    # between them breaks Ms <= 1.8 in the middle (measured: 10.4 to 13.6 km/h, 4 of the
    # 10 speeds between). The committed cascade's end breakpoints hold between them, so
    # they cannot show this. The failure is between the breakpoints, and every failing
    # speed is named: exactly those where the figures code, called here speed by speed, fails.
    spec = paper_form(load_spec(SPEC))
    ends = _shifted_ends()
    verdicts = verify_schedule(spec, ends, per_interval=10)
    assert [verdict.speed_kmh for verdict in verdicts if verdict.breakpoint] == [6.0, 18.0]
    assert all(verdict.passed for verdict in verdicts if verdict.breakpoint)
    failing = [verdict for verdict in verdicts if not verdict.passed]
    assert failing, "the end breakpoints held between them: the case proves nothing"
    assert all(not verdict.breakpoint and "max_sensitivity" in verdict.failing for verdict in failing)
    for verdict in verdicts:
        points = evaluate_point(spec, interpolate(ends, verdict.speed_kmh), OperatingPoint(verdict.speed_kmh)).points
        assert verdict.passed == all(point.passed for point in points), verdict.speed_kmh


def test_an_unstable_breakpoint_is_reported_with_the_speeds_it_breaks():
    # Two breakpoints whose interpolation leaves the stable region: the committed gains
    # at 6 km/h and a copy with kp2 ten times larger at 18 km/h (unstable there, tuner
    # analyze). Every failing speed is named, none is hidden.
    spec = load_spec(SPEC)
    gains = yaml.safe_load(GAINS.read_text())["gains"]
    rows = ({"speed_kmh": 6.0, **gains}, {"speed_kmh": 18.0, **dict(gains, kp2=gains["kp2"] * 10)})
    verdicts = verify_schedule(spec, rows)
    assert not verdicts[-1].passed and "stable" in verdicts[-1].failing
    assert any(not verdict.passed and not verdict.breakpoint for verdict in verdicts)


def _ends_case(tmp_path):
    """The shifted ends alone (:func:`_shifted_ends`, 6 and 18 km/h) on t2000 in series
    (one loop, no ratio) read by first crossings, without the box: verified, they fail
    between (spec, scenario set and the verified start)."""
    data = yaml.safe_load(SPEC.read_text())
    data.pop("robustness")
    data["controller"]["topology"] = "series"
    data["specs"].pop("bandwidth_ratio")
    data["specs"]["bandwidth_definition"] = "first_crossing"
    path = tmp_path / "ends.yaml"
    path.write_text(yaml.safe_dump(data))
    spec = load_spec(path)
    ends = [{key: value for key, value in row.items() if key != "speed_kmh"} for row in _shifted_ends()]
    scenarios = ScenarioSet.schedule_of_spec(spec).with_breakpoints([6.0, 18.0], spec.operating.schedule_between)
    record = StartRecord("ends", tuple(ends), 1.0, 0.0, True, 0, "Solve_Succeeded")
    return spec, scenarios, record


def test_a_rejected_re_solve_keeps_the_verified_schedule_and_adds_no_breakpoint(tmp_path, monkeypatch):
    # refine_schedule adds a breakpoint where a speed between fails and re-solves; when
    # the re-solve loses a spec the schedule as verified stands, and its failure between
    # is reported. Its added_kmh then names no breakpoint (none was added to it): the
    # tune runs the box search a second time whenever it names one (tuner.design.pipeline).
    # The schedule: the shifted ends, which fail between on the spec in series read by
    # first crossings (above); the re-solve: a stand-in that loses the spec, so no NLP runs.
    spec, scenarios, record = _ends_case(tmp_path)
    lost = replace(record, name="refined", violation=1.0, passed=False)
    tried = []

    def losing_re_solve(spec, refined, starts, progress, *, restarts=True):
        tried.append(refined.breakpoints_kmh)
        return [(lost, [])]

    monkeypatch.setattr(tuner.design.schedule, "run_starts", losing_re_solve)
    final, kept, schedule, extra = refine_schedule(spec, scenarios, record, lambda _: None)
    assert len(tried) == 1 and len(tried[0]) == 3  # one breakpoint tried between 6 and 18 km/h
    assert extra == [lost]
    assert final is scenarios and kept is record
    assert schedule.breakpoints_kmh == [6.0, 18.0]
    assert schedule.added_kmh == ()
    assert not schedule.passed and all(v.passed for v in schedule.verdicts if v.breakpoint)


def test_no_re_solve_starts_once_the_time_budget_has_run_out(tmp_path, monkeypatch):
    # The same failing schedule as above, verified with the budget already spent: the
    # refinement must not start a re-solve (each one verifies the whole schedule again,
    # and a 16-corner box spent 3 min 21 s past its 300 s budget on such rounds). The
    # schedule as verified is the answer, failing between its breakpoints.
    from tuner.runtime.deadline import time_budget

    spec, scenarios, record = _ends_case(tmp_path)
    tried = []

    def re_solve(spec, refined, starts, progress, *, restarts=True):
        tried.append(refined.breakpoints_kmh)
        return [(record, [])]

    monkeypatch.setattr(tuner.design.schedule, "run_starts", re_solve)
    with time_budget(1e-9):
        final, kept, schedule, extra = refine_schedule(spec, scenarios, record, lambda _: None)
    assert tried == [] and extra == []
    assert final is scenarios and kept is record
    assert schedule.breakpoints_kmh == [6.0, 18.0] and not schedule.passed


def test_the_refinement_stops_when_a_re_solve_leaves_the_same_failure(tmp_path, monkeypatch):
    # The shifted ends fail Ms between them (above). A re-solve that returns its start
    # (the schedule as it was, the added breakpoint on its straight line) leaves the same
    # plant failing the same spec by the same margin: the refinement stops after that one
    # re-solve and says why, rather than adding breakpoints until its rounds or the
    # budget run out. The schedule it verified last is the answer, not met.
    spec, scenarios, record = _ends_case(tmp_path)
    tried = []

    def same_re_solve(spec, refined, starts, progress, *, restarts=True):
        tried.append(refined.breakpoints_kmh)
        return [(replace(record, name="refined", breakpoints=starts[0][1]), [])]

    monkeypatch.setattr(tuner.design.schedule, "run_starts", same_re_solve)
    _, _, schedule, extra = refine_schedule(spec, scenarios, record, lambda _: None)
    assert len(tried) == 1 and len(extra) == 1
    assert len(schedule.rows) == 3 and len(schedule.added_kmh) == 1
    assert not schedule.passed
    assert schedule.stopped is not None and "max_sensitivity" in schedule.stopped
    assert "still fails on the nominal plant" in schedule.stopped


def _verdict(speed: float, model, margin: float, breakpoint: bool = False):
    failing = ("lateral_peak",) if margin < 0 else ()
    return tuner.design.schedule.SpeedVerdict(speed, breakpoint, model, {}, 1.0, margin, "lateral_peak", failing)


def test_an_added_breakpoint_holds_the_models_near_binding_in_its_interval():
    # Margins by hand: between 6 and 8 km/h corner a binds (-1%) and corner b is 5% from
    # its limit; corner c holds by 40% there and binds only in the next interval.
    from tuner.model.scenarios import PlantModel

    a, b, c = PlantModel(tau_scale=0.7), PlantModel(tau_scale=1.3), PlantModel(speed_scale=1.1)
    nominal = OperatingPoint(6.0).model
    verdicts = [
        _verdict(6.0, a, 0.2, True),
        _verdict(7.0, a, -0.01),
        _verdict(7.0, b, 0.05),
        _verdict(7.0, c, 0.4),
        _verdict(7.0, nominal, -0.5),
        _verdict(9.0, c, -0.3),
    ]
    near = tuner.design.schedule._near_binding(verdicts, [6.0, 8.0, 10.0], 7.0)
    assert near == sorted([a, b])  # the nominal plant is held at every breakpoint anyway


def test_a_re_solved_set_keeps_its_points_and_holds_no_model_at_a_new_breakpoint():
    from tuner.model.scenarios import PlantModel

    spec = load_spec(SPEC)
    corner = PlantModel(tau_scale=0.7)
    scenarios = ScenarioSet.schedule_of_spec(spec).with_breakpoints([6.0, 18.0], 2).with_models([corner])
    refined = tuner.design.schedule._with_breakpoints(scenarios, [6.0, 12.0, 18.0], 2)
    assert refined.breakpoints_kmh == (6.0, 12.0, 18.0)
    perturbed = {point for point in refined.points if not point.model.nominal}
    assert perturbed == {OperatingPoint(6.0, corner), OperatingPoint(18.0, corner)}
    # the nominal plant at every breakpoint and 2 speeds inside each interval
    assert len([point for point in refined.points if point.model.nominal]) == 3 + 2 * 2


def test_a_failure_kept_after_a_re_solve_is_no_progress_only_with_most_of_its_violation():
    from tuner.model.scenarios import PlantModel

    corner = PlantModel(tau_scale=0.7)
    # a re-solved set with breakpoints at 6, 7 and 8 km/h holding the corner at 7 only
    scenarios = ScenarioSet((6.0, 7.0, 8.0), (OperatingPoint(7.0, corner),), ())
    before = _verdict(7.0, corner, -0.04)
    no_progress = tuner.design.schedule._no_progress
    assert no_progress(before, _verdict(7.0, corner, -0.035), scenarios)  # 87% of the violation left
    assert no_progress(before, _verdict(7.0, corner, -0.035, breakpoint=True), scenarios)  # held there
    assert not no_progress(before, _verdict(7.0, corner, -0.02), scenarios)  # halved: the re-solve helps
    assert not no_progress(before, _verdict(7.0, PlantModel(tau_scale=1.3), -0.04), scenarios)  # another plant
    assert not no_progress(before, _verdict(7.5, corner, -0.04), scenarios)  # elsewhere: a breakpoint may help
    assert not no_progress(before, _verdict(8.0, corner, -0.04, breakpoint=True), scenarios)  # not held at 8

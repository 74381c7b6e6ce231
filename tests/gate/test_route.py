"""Route files (track.route_file), the route sweep and the executor, on local processes."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest
import yaml

from tests.helpers import ROOT, T2000_GAINS, T2000_RESULTS, T2000_SPEC, run_tuner
from tuner.core.errors import SpecError
from tuner.gate.gate import check_all
from tuner.gate.points import check_models
from tuner.gate.route import check_route, route_speeds
from tuner.results.gains import GainsRecord, read_gains_file
from tuner.runtime.executor import ExecutorSettings, configure, open_executor, worker_cached
from tuner.spec.route import MAX_ROUTE_CURVES, Route, RouteCurve, load_route
from tuner.spec.schema import Spec, load_spec

EXAMPLE = ROOT / "specs" / "route_example.yaml"
HEADER = "name,radius_m,angle_deg,transition_m,speed_limit_kmh\n"


@pytest.fixture(scope="module")
def spec() -> Spec:
    """The spec of the frozen results the tests here read (tests/data/t2000/t2000.yaml)."""
    return load_spec(T2000_SPEC)


def route_spec(directory: Path, rows: str | bytes, **changes: object) -> Path:
    """The example route spec in ``directory`` with its route file holding ``rows``."""
    data = yaml.safe_load(EXAMPLE.read_text())
    data["track"]["route_file"] = "line.csv"
    data.update(changes)
    (directory / "line.csv").write_bytes(rows if isinstance(rows, bytes) else rows.encode())
    path = directory / "route.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_example_route_is_the_scripts_output():
    # specs/route_example.csv is what scripts/make_route_example.py draws with its seed
    script = importlib.util.spec_from_file_location("make_route", ROOT / "scripts" / "make_route_example.py")
    module = importlib.util.module_from_spec(script)
    script.loader.exec_module(module)
    spec = load_spec(EXAMPLE)
    route = load_route(spec, EXAMPLE)
    drawn = module.curves()
    assert len(route.curves) == len(drawn) == 100  # the example route: 100 curves
    for curve, row in zip(route.curves, drawn, strict=True):
        assert (curve.name, curve.radius_m, curve.angle_deg) == (row["name"], abs(row["radius_m"]), row["angle_deg"])
        assert (curve.transition_m, curve.speed_limit_kmh) == (row["transition_m"], row["speed_limit_kmh"])
        assert 18 <= curve.radius_m <= 129  # the script's radius range (paper, Fig. 5 and section 4)
        # the script's limit rule: floor(3.6 sqrt(1.0 m/s^2 * R)) km/h, capped at 18
        assert curve.speed_limit_kmh == min(math.floor(3.6 * math.sqrt(curve.radius_m)), 18)


def test_route_rows_signs_comments_and_default_names(tmp_path):
    rows = "# a comment line\nradius_m,angle_deg,transition_m,speed_limit_kmh\n-20,37,0,15\n\n129,11,2,18\n"
    path = route_spec(tmp_path, rows)
    route = load_route(load_spec(path), path)
    assert route.path == tmp_path / "line.csv"  # relative to the spec file
    assert [(c.name, c.line, c.radius_m) for c in route.curves] == [("line 3", 3, 20.0), ("line 5", 5, 129.0)]


def test_spec_takes_exactly_one_of_curves_and_route_file(tmp_path):
    both = route_spec(tmp_path, HEADER + "a,20,37,0,15\n")
    data = yaml.safe_load(both.read_text())
    data["track"]["curves"] = [{"radius_m": 20, "angle_deg": 37}]
    with pytest.raises(SpecError, match=r"track\.curves: give exactly one of track\.curves and track\.route_file"):
        load_spec(_write(tmp_path / "both.yaml", data))
    del data["track"]["curves"], data["track"]["route_file"]
    with pytest.raises(SpecError, match=r"track\.curves: give exactly one"):
        load_spec(_write(tmp_path / "neither.yaml", data))
    data["track"].update(route_file="line.csv", transition_m=5)
    with pytest.raises(SpecError, match=r"track\.transition_m: a route gives each curve's transition_m"):
        load_spec(_write(tmp_path / "transition.yaml", data))


def _write(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


BAD_ROWS = [
    # (file text, expected message after "<file>: ")
    (HEADER + "a,20,x37,0,15\n", "line 2, column angle_deg: expected a finite number, got 'x37'"),
    (HEADER + "a,nan,37,0,15\n", "line 2, column radius_m: expected a finite number, got 'nan'"),
    ("name,radius_m,angle_deg,speed_limit_kmh\na,20,37,15\n", "line 1: missing column transition_m"),
    (HEADER + "a,20,37,0\n", "line 2, column speed_limit_kmh: missing value"),
    (HEADER + "a,20,,0,15\n", "line 2, column angle_deg: missing value"),
    (HEADER + "a,20,37,0,15,9\n", "line 2: 6 fields, but the header names 5 columns"),
    (HEADER.replace("name", "label") + "a,20,37,0,15\n", "line 1, column 'label': unknown column"),
    # half the t2000 wheelbase is 3.25 m (specs/route_example.yaml, vehicle.wheelbase_m 6.5)
    (HEADER + "a,3,37,0,15\n", "line 2, column radius_m: expected a radius (sign ignored) above half the wheelbase"),
    (HEADER + "a,-20001,37,0,15\n", "line 2, column radius_m: expected a radius (sign ignored)"),
    (HEADER + "a,20,180,0,15\n", "line 2, column angle_deg: expected a deflection between 0 and 180 deg"),
    (HEADER + "a,20,0,0,15\n", "line 2, column angle_deg: expected a deflection between 0 and 180 deg"),
    (HEADER + "a,20,37,-1,15\n", "line 2, column transition_m: expected a length >= 0 m"),
    # two 13 m clothoids on 20 m turn 13/20 rad = 37.2 deg > 37 deg
    (HEADER + "a,20,37,13,15\n", "line 2, column transition_m: two transitions of 13 m turn more than 37 deg"),
    (HEADER + "a,20,37,0,0\n", "line 2, column speed_limit_kmh: expected a speed above 0"),
    (HEADER + "a,20,37,0,101\n", "line 2, column speed_limit_kmh: expected a speed above 0 and at most 100"),
    (HEADER, "no curves after the header"),
    ("# only a comment\n", "line 1: no header"),
]


@pytest.mark.parametrize(("text", "message"), BAD_ROWS)
def test_bad_rows_name_file_line_and_column(tmp_path, text, message):
    path = route_spec(tmp_path, text)
    with pytest.raises(SpecError) as error:
        load_route(load_spec(path), path)
    assert str(error.value).startswith(f"{tmp_path / 'line.csv'}: {message}")


def test_bad_bytes_and_work_budget(tmp_path):
    path = route_spec(tmp_path, HEADER.encode() + b"a,20,37,0,15\nb\xe9,20,37,0,15\n")
    with pytest.raises(SpecError, match=r"line\.csv: line 3, column name: not UTF-8 text \(byte 2 of the line\)"):
        load_route(load_spec(path), path)
    path = route_spec(tmp_path, HEADER + "a,20,37,0,15\n" * (MAX_ROUTE_CURVES + 1))
    with pytest.raises(SpecError, match=rf"line {MAX_ROUTE_CURVES + 2}: more than {MAX_ROUTE_CURVES} curves"):
        load_route(load_spec(path), path)
    data = yaml.safe_load(path.read_text())
    data["track"]["disturbance"] = "quadratic"
    path = route_spec(tmp_path, HEADER + "a,20,37,2,15\n", track=data["track"])
    with pytest.raises(SpecError, match=r"line 2, column transition_m: the quadratic disturbance modes"):
        load_route(load_spec(path), path)


def test_cli_bad_route_exits_2_and_writes_nothing(tmp_path):
    path = route_spec(tmp_path, HEADER + "a,20,37,0,fast\n")
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "gains.yaml").write_text((T2000_GAINS).read_text())
    finished = run_tuner("route", str(path), str(tmp_path / "results"))
    assert finished.returncode == 2
    assert finished.stderr.strip() == (
        f"tuner: error: {tmp_path / 'line.csv'}: line 2, column speed_limit_kmh: expected a finite number, got 'fast'"
    )
    assert sorted(p.name for p in (tmp_path / "results").iterdir()) == ["gains.yaml"]
    finished = run_tuner("check", str(path), str(tmp_path / "results"))
    assert finished.returncode == 2
    assert "track.route_file: `tuner check` takes a spec with track.curves" in finished.stderr


def test_route_speeds_follow_the_schedule_up_to_the_limit(spec):
    record = read_gains_file(T2000_GAINS, spec.controller.structure)
    # results/t2000's breakpoints 6, 8, ..., 16, 18 and the grid 6, 12, 18 (specs/t2000.yaml)
    assert route_speeds(spec, record, 15.0) == (6.0, 8.0, 10.0, 12.0, 14.0, 15.0)
    assert route_speeds(spec, record, 18.0) == (6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0)
    assert route_speeds(spec, record, 5.0) == (5.0,)
    assert route_speeds(spec, GainsRecord(dict(record.gains)), 17.0) == (6.0, 12.0, 17.0)


def test_route_verdict_is_the_gates(spec):
    """The paper's three curves as a route give the gate's own margins at every point."""
    record = read_gains_file(T2000_GAINS, spec.controller.structure)
    record = GainsRecord(dict(record.gains))  # one gain set: the grid's speeds only
    models = check_models(spec)[1:2]  # harsh: nonlinear sensor, exact geometry, saturation, noise
    curves = tuple(
        RouteCurve(f"R{curve.radius_m:g}", index + 2, curve.radius_m, curve.angle_deg, 0.0, 18.0)
        for index, curve in enumerate(spec.track.curves)
    )
    configure(workers=2, progress=False)
    try:
        result = check_route(spec, Route(Path("paper.csv"), curves), record, models)
        gate = check_all(spec, record, models)
    finally:
        configure(workers=None, progress=True)
    for verdict in result.verdicts:
        # the gate also checks speeds off the grid (its dense speeds): the route's are the grid's
        points = [
            point
            for model in gate
            for point in model.points
            if point.figures.radius_m == verdict.curve.radius_m and point.figures.speed_kmh in (6.0, 12.0, 18.0)
        ]
        assert len(points) == verdict.points == 3  # the grid's 6, 12, 18 km/h
        gating = [m for point in points for name, m in point.margins.items() if point.gating(name)]
        assert verdict.worst_margin == min(gating)
        for name, margin in verdict.margins.items():  # each spec's smallest, the gate's numbers exactly
            assert margin == min(point.margins[name] for point in points)
        assert verdict.passed == all(point.passed for point in points)


def _square_chunk(chunk: list[int]) -> list[int]:
    return [item * item for item in chunk]


def test_executor_keeps_order_whatever_the_chunks():
    items = list(range(37))
    with open_executor(ExecutorSettings(workers=2, progress=False)) as executor:
        assert executor.description == "local, 2 processes"
        for size in (1, 5, 37, None):
            assert executor.map_chunks(_square_chunk, items, size) == [item * item for item in items]
        assert executor.map(abs, [-3, 2, -1], 1) == [3, 2, 1]
        assert executor.starmap(pow, [(2, 3), (3, 2)], 1) == [8, 9]
        with pytest.raises(ZeroDivisionError):
            executor.map(_reciprocal, [1, 0, 2], 1)


def _reciprocal(value: int) -> float:
    return 1 / value


def test_worker_cached_builds_once():
    built = []
    first = worker_cached(("test", 1), lambda: built.append(1) or "built")
    second = worker_cached(("test", 1), lambda: built.append(2) or "again")
    assert (first, second, built) == ("built", "built", [1])


def test_scheduler_settings_precedence(monkeypatch, tmp_path):
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://127.0.0.1:1")
    assert ExecutorSettings().dask_target() == ("address", "tcp://127.0.0.1:1")
    assert ExecutorSettings(scheduler="tcp://h:2").dask_target() == ("address", "tcp://h:2")
    assert ExecutorSettings(scheduler_file=tmp_path / "s.json").dask_target() == (
        "scheduler_file",
        str(tmp_path / "s.json"),
    )
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS")
    assert ExecutorSettings().dask_target() is None
    finished = run_tuner(
        "check",
        str(T2000_SPEC),
        str(T2000_RESULTS),
        "--scheduler-file",
        str(tmp_path / "missing.json"),
    )
    assert (finished.returncode, finished.stderr.strip()) == (
        2,
        f"tuner: error: --scheduler-file {tmp_path / 'missing.json'}: no such file",
    )


def _blas_threads(chunk: list[int]) -> list[int]:
    from threadpoolctl import threadpool_info

    counts = [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]
    return [max(counts, default=1)] * len(chunk)


def test_tasks_run_with_one_blas_thread():
    """A multithreaded BLAS moves a bit of tuner.model.track's beta between 1 and 2 threads (the
    benchmark's Dask and local runs differed in the last digit of a stroke-rate margin)."""
    for workers in (1, 2):
        with open_executor(ExecutorSettings(workers=workers, progress=False)) as executor:
            assert executor.map_chunks(_blas_threads, list(range(4)), 1) == [1, 1, 1, 1]

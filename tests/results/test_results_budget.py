"""A results file cannot make the gate run out of memory.

``tuner check`` once simulated a ``gains.yaml`` schedule at 0.001 km/h: the curve took
days to pass and the run asked for a 1.29 GiB array. Every number that ``check``,
``route``, ``report`` and ``export`` read from a results directory is now held to the
spec's ranges and work budget before any simulation (:mod:`tuner.results`): the
breakpoints to the range of ``operating.speeds_kmh`` and to
:func:`tuner.spec.budget.minimum_speed_kmh`, the gains to their range, the breakpoint count
to :data:`tuner.spec.budget.MAX_BREAKPOINTS`.

The hypothesis test stops each accepted command at its first simulated run (every
run's length goes through ``tuner.model.track._duration_s``), which must fit the budget, and
checks that the slowest run the accepted file allows fits it too.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import math
import shutil
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import tuner.gate.simulate
import tuner.model.track
import tuner.runtime.executor
from tests.helpers import T2000_GAINS, T2000_SPEC, refused, run_main, run_tuner
from tests.helpers.small_spec import small_spec_data
from tuner.spec.budget import MAX_BREAKPOINTS, MAX_RUN_SAMPLES, minimum_speed_kmh
from tuner.spec.route import load_route, run_lengths_m
from tuner.spec.schema import FILTER_RANGE, GAIN_KEYS, GAIN_RANGE, Structure, load_spec

DEFAULT_SPEC = T2000_SPEC
COMMITTED_GAINS = T2000_GAINS  # frozen with its spec (tests/data/README.md)
KEYS = GAIN_KEYS[Structure.F_PII]


def _budget_spec() -> dict:
    """The small spec sampled at 1 ms, with a speed box: a run may last 100 s, so the
    budget's minimum speed (about 1.1 km/h) lies above the speed range's 0.5 km/h."""
    data = small_spec_data()
    data["controller"]["sample_time_s"] = 0.001
    data["robustness"] = {"tau_scale": [1.0, 1.0], "speed_scale": [0.8, 1.2], "samples": 0}
    return data


ROUTE_CSV = "radius_m,angle_deg,transition_m,speed_limit_kmh\n50,20,0,12\n129,11,0,18\n"


def _write_specs(directory: Path) -> dict[str, Path]:
    data = _budget_spec()
    plain = directory / "spec.yaml"
    plain.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    route = copy.deepcopy(data)
    route["name"] = "small_route"
    route["track"] = {"route_file": "route.csv", "lead_s": 0.3, "settle_s": 2.0}
    (directory / "route.csv").write_text(ROUTE_CSV, encoding="utf-8")
    route_path = directory / "route.yaml"
    route_path.write_text(yaml.safe_dump(route, sort_keys=False), encoding="utf-8")
    return {"plain": plain, "route": route_path}


def _gains_document(spec_path: Path) -> dict:
    """The committed t2000 gains.yaml, made this spec's (its sha256 and its topology) and verified."""
    document = yaml.safe_load(COMMITTED_GAINS.read_text(encoding="utf-8"))
    document["spec_sha256"] = hashlib.sha256(spec_path.read_bytes()).hexdigest()
    document["spec_name"] = "small"
    document["controller"]["sample_time_s"] = 0.001
    # results/t2000 is a cascade, the small spec series: tuner route refuses gains tuned
    # for another topology before it reads a schedule (tuner/cli/route.py)
    topology = yaml.safe_load(spec_path.read_text(encoding="utf-8"))["controller"]["topology"]
    document["topology"] = document["controller"]["topology"] = topology
    for key in ("schedule_record", "robustness"):
        document.pop(key, None)
    return document


# -- a breakpoint far below the grid ---------------------------------------------------------


def test_a_tiny_breakpoint_exits_2_with_one_line(tmp_path, capsys):
    # breakpoints at 0.001 and 12 km/h, in the real CLI on the default spec
    directory = tmp_path / "results"
    directory.mkdir()
    document = yaml.safe_load(COMMITTED_GAINS.read_text(encoding="utf-8"))
    document["schedule"] = [dict(document["schedule"][0], speed_kmh=0.001), dict(document["schedule"][3])]
    (directory / "gains.yaml").write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    before = sorted(tmp_path.rglob("*"))
    started = time.perf_counter()
    result = run_tuner("check", str(DEFAULT_SPEC), str(directory))
    elapsed = time.perf_counter() - started
    assert result.returncode == 2, result
    assert result.stdout == "" and len(result.stderr.splitlines()) == 1
    line = result.stderr.strip()
    assert line == (
        f"tuner: error: {directory / 'gains.yaml'}: schedule[0].speed_kmh: expected a number from 0.5 to "
        "100 km/h (trams run from walking pace to 80 km/h on their own track), got 0.001"
    )
    assert sorted(tmp_path.rglob("*")) == before
    with capsys.disabled():  # measured, not asserted: the machine's load decides it
        print(f"\nbelow the budget: tuner check exit 2 in {elapsed:.2f} s (a new interpreter, imports included)")


def test_a_breakpoint_below_the_budgets_minimum_speed_names_the_budget(tmp_path):
    specs = _write_specs(tmp_path)
    spec = load_spec(specs["plain"])
    slowest = minimum_speed_kmh(spec)
    assert 0.5 < slowest < 12  # inside the speed range: the budget, not the range, refuses
    document = _gains_document(specs["plain"])
    document["schedule"] = [dict(document["schedule"][0], speed_kmh=0.9 * slowest), dict(document["schedule"][3])]
    directory = tmp_path / "results"
    directory.mkdir()
    (directory / "gains.yaml").write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    for arguments in (
        ["check", str(specs["plain"]), str(directory)],
        ["report", str(directory), "--spec", str(specs["plain"])],
    ):
        line = refused(arguments, "gains.yaml", "schedule[0].speed_kmh", f"at least {slowest:.4g} km/h", "budget")
        assert f"{MAX_RUN_SAMPLES} periods" in line


def test_more_breakpoints_than_the_budget_are_refused(tmp_path):
    specs = _write_specs(tmp_path)
    document = _gains_document(specs["plain"])
    row = document["schedule"][0]
    document["schedule"] = [dict(row, speed_kmh=2 + 0.25 * index) for index in range(MAX_BREAKPOINTS + 1)]
    directory = tmp_path / "results"
    directory.mkdir()
    (directory / "gains.yaml").write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    for arguments in (["check", str(specs["plain"]), str(directory)], ["export", str(directory)]):
        refused(arguments, "gains.yaml", "schedule:", f"more than the {MAX_BREAKPOINTS}")


# -- hypothesis: speeds, counts and gains, in each command ---------------------------------------


class RunReached(BaseException):
    """An accepted command reached its first simulated run (recorded, then stopped)."""


_ODD_SPEEDS = [0.001, 0.3, 0.5, 1.0, 1.2, 12.0, 99.9, 100.0, 100.1, 1e308, 0.0, -1.0, math.inf, math.nan]
_ODD_GAINS = [1e-7, 1e-6, 1e-3, 0.5, 1e3, 1e6, 2e6, 1e308, 0.0, -1.0, math.inf, math.nan, 5e-324]
speeds = st.one_of(st.sampled_from(_ODD_SPEEDS), st.floats(0.0, 150.0))
steps = st.one_of(st.sampled_from([1e-9, 0.01, 2.0, 40.0]), st.floats(1e-6, 60.0))
gains = st.one_of(st.sampled_from(_ODD_GAINS), st.floats(1e-8, 1e8))
counts = st.one_of(st.integers(0, 4), st.sampled_from([MAX_BREAKPOINTS, MAX_BREAKPOINTS + 1]))


@st.composite
def schedules(draw) -> dict:
    """A change of gains.yaml: its fixed gains, and a schedule of some count, first speed,
    spacing and gains (one row's gains drawn apart)."""
    fixed = {key: draw(gains) for key in KEYS} if draw(st.booleans()) else None
    count, first, step = draw(counts), draw(speeds), draw(steps)
    row_gains = {key: draw(st.one_of(st.just(0.5), gains)) for key in KEYS}
    odd = {key: draw(gains) for key in KEYS}
    odd_index = draw(st.integers(0, max(0, count - 1)))
    rows = [{"speed_kmh": first + index * step, **(odd if index == odd_index else row_gains)} for index in range(count)]
    return {"gains": fixed, "schedule": rows}


def _apply(document: dict, change: dict) -> dict:
    document = copy.deepcopy(document)
    if change["gains"] is not None:
        document["gains"] = change["gains"]
    if change["schedule"]:
        document["schedule"] = change["schedule"]
    else:
        document.pop("schedule", None)
    return document


def _slowest_run_periods(spec, record_speeds: list[float], lengths_m) -> float:
    """Periods of the longest run a command may drive: the slowest speed it reads (the
    spec's and the schedule's), slowed by the box's smallest speed scale, on the longest run."""
    scale = min([1.0, *spec.robustness.speed_scale])
    slowest = min([*spec.operating.speeds_kmh, *record_speeds]) * scale
    track = spec.track
    return (track.lead_s + max(lengths_m) / (slowest / 3.6) + track.settle_s) / spec.controller.sample_time_s


def _in_range(change: dict) -> bool:
    """Whether the tool should accept the change: every number within the spec's ranges."""
    rows = change["schedule"]
    entries = [change["gains"]] if change["gains"] is not None else []
    entries += [{key: row[key] for key in KEYS} for row in rows]
    for entry in entries:
        for key, value in entry.items():
            if not (FILTER_RANGE if key == "tau_f_s" else GAIN_RANGE).contains(value):
                return False
    return len(rows) <= MAX_BREAKPOINTS


COMMANDS = ("check", "route", "report", "export")


@pytest.mark.parametrize("command", COMMANDS)
def test_hostile_schedules_are_refused_or_run_within_the_budget(tmp_path, monkeypatch, command):
    specs = _write_specs(tmp_path)
    spec_path = specs["route" if command == "route" else "plain"]
    spec = load_spec(spec_path)
    if command == "route":
        lengths = run_lengths_m(spec, load_route(spec, spec_path))
    else:
        extra_m = spec.track.transition_m + spec.vehicle.wheelbase_m  # as tuner.spec.budget counts a run
        lengths = [curve.radius_m * math.radians(curve.angle_deg) + extra_m for curve in spec.track.curves]
    base = _gains_document(spec_path)
    one_worker = dataclasses.replace(tuner.runtime.executor._settings, workers=1)
    monkeypatch.setattr(tuner.runtime.executor, "_settings", one_worker)
    runs: list[float] = []
    outcomes: set[str] = set()

    def first_run(real_duration):
        def intercepted(*arguments):
            runs.append(real_duration(*arguments) / spec.controller.sample_time_s)
            raise RunReached

        return intercepted

    # The design side's runs and the gate's own (tuner.gate keeps its own track arithmetic).
    monkeypatch.setattr(tuner.model.track, "_duration_s", first_run(tuner.model.track._duration_s))
    monkeypatch.setattr(tuner.gate.simulate, "run_duration_s", first_run(tuner.gate.simulate.run_duration_s))

    @settings(
        max_examples=12,
        derandomize=True,
        database=None,
        deadline=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(change=schedules())
    @example(change={"gains": None, "schedule": [{"speed_kmh": v, **dict.fromkeys(KEYS, 0.5)} for v in (6.0, 12.0)]})
    def case(change: dict) -> None:
        directory = tmp_path / "results"
        shutil.rmtree(directory, ignore_errors=True)
        directory.mkdir()
        document = _apply(base, change)
        (directory / "gains.yaml").write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
        arguments = {
            "check": ["check", str(spec_path), str(directory)],
            "route": ["route", str(spec_path), str(directory)],
            "report": ["report", str(directory), "--spec", str(spec_path)],
            "export": ["export", str(directory), "--allow-unverified"],
        }[command]
        before = sorted(path.name for path in directory.iterdir())
        runs.clear()
        try:
            code, _out, err = run_main(*arguments)  # any other exception is a traceback: the test fails
        except RunReached:
            code, err = None, ""
        rows = document.get("schedule", [])
        outcomes.add("refused" if code == 2 else "accepted")
        if code == 2:  # refused: one line naming the file, nothing written
            lines = err.splitlines()
            assert len(lines) == 1 and lines[0].startswith("tuner: error: ") and "gains.yaml" in lines[0], err
            assert sorted(path.name for path in directory.iterdir()) == before
            return
        # accepted: every number in range, no more breakpoints than the budget, every run within it
        assert _in_range(change), (change, code, err)
        assert len(rows) <= MAX_BREAKPOINTS
        speeds_read = [row["speed_kmh"] for row in rows]
        if command != "export":
            assert all(speed >= minimum_speed_kmh(spec, lengths) for speed in speeds_read)
            assert _slowest_run_periods(spec, speeds_read, lengths) <= MAX_RUN_SAMPLES * (1 + 1e-9)
            assert code is None and runs and runs[0] <= MAX_RUN_SAMPLES, (code, err)  # it got to a run
        else:
            assert code == 0, err

    case()
    assert outcomes == {"refused", "accepted"}  # both sides of the limits were exercised

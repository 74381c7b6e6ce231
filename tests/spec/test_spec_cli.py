"""Every rejection rule of the spec loader, through the real command line.

docs/results.md: any command exits 2 with a one-line message naming the field (or
file) at fault, and writes nothing, for bad input. STYLE.md habits 3 and 8: the
message names the field and the remedy; CLI tests run the real command in a
subprocess on ``tmp_path``. Each case starts from ``specs/t2000.yaml``, changes one
thing, and runs ``python -m tuner analyze`` on the result.
"""

from __future__ import annotations

import copy
import itertools
import json
import re
import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from tests.helpers import T2000_RESULTS, refused, run_main, run_tuner
from tuner.spec.verdicts import FIGURE_KEYS  # docs/figures.md: the figures of every point

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SPEC = ROOT / "specs" / "t2000.yaml"
EQ20_GAINS = {"kp1": 0.38, "ki1": 0.15873, "kp2": 0.5, "ki2": 7.0, "tau_f_s": 3.0}  # paper eq. 20, tau_f section 4


def default_data() -> dict:
    return yaml.safe_load(DEFAULT_SPEC.read_text(encoding="utf-8"))


_TOKEN = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def _walk(data: dict, path: str) -> tuple[object, str | int]:
    """The container holding the last part of a dotted path like ``track.curves[1].radius_m``."""
    parts = [name if name else int(index) for name, index in _TOKEN.findall(path)]
    node = data
    for part in parts[:-1]:
        node = node[part]
    return node, parts[-1]


def set_at(path: str, value: object) -> Callable[[dict], None]:
    def change(data: dict) -> None:
        node, last = _walk(data, path)
        node[last] = value

    return change


def delete_at(path: str) -> Callable[[dict], None]:
    def change(data: dict) -> None:
        node, last = _walk(data, path)
        del node[last]

    return change


def rename_gain(old: str, new: str) -> Callable[[dict], None]:
    def change(data: dict) -> None:
        gains = data["controller"]["gains"]
        gains[new] = gains.pop(old)

    return change


def combine(*changes: Callable[[dict], None]) -> Callable[[dict], None]:
    def change(data: dict) -> None:
        for each in changes:
            each(data)

    return change


def f_pi_cascade(data: dict) -> None:
    # paper Fig. 11's F-PI, C = 0.5 + 7/s, asked for the cascade topology it cannot have
    data["controller"].update(structure="F-PI", topology="cascade", gains={"kp": 0.5, "ki": 7.0, "tau_f_s": 3.0})
    del data["specs"]["bandwidth_ratio"]
    del data["bounds"]


# (case id, change to the default spec, the field the one-line message must name)
SPEC_CASES = [
    ("unknown-top-level-key", set_at("colour", "red"), "colour"),
    ("unknown-nested-key", set_at("controller.ki_max", 5.0), "controller.ki_max"),
    ("misspelled-gain-key", rename_gain("ki1", "ki_1"), "controller.gains"),
    ("string-for-number", set_at("vehicle.wheelbase_m", "six"), "vehicle.wheelbase_m"),
    # a quoted number is a string all the same: "6.5" must not pass for 6.5
    ("quoted-number-for-number", set_at("vehicle.wheelbase_m", "6.5"), "vehicle.wheelbase_m"),
    # YAML reads `lever_m: yes` as true; it must not pass for a lever of 1 m
    ("boolean-for-number", set_at("vehicle.lever_m", True), "vehicle.lever_m"),
    ("list-for-mapping", set_at("vehicle", [6.5, 0.36, 0.78]), "vehicle"),
    ("list-for-gains-mapping", set_at("controller.gains", [0.38, 0.15873, 0.5, 7.0, 3.0]), "controller.gains"),
    ("missing-lever", delete_at("vehicle.lever_m"), "vehicle.lever_m"),
    ("missing-lateral-peak", delete_at("specs.lateral_peak_mm"), "specs.lateral_peak_mm"),
    ("negative-radius", set_at("track.curves[1].radius_m", -50), "track.curves[1].radius_m"),
    ("zero-wheelbase", set_at("vehicle.wheelbase_m", 0), "vehicle.wheelbase_m"),
    ("zero-sample-time", set_at("controller.sample_time_s", 0), "controller.sample_time_s"),
    ("negative-sample-time", set_at("controller.sample_time_s", -0.01), "controller.sample_time_s"),
    ("negative-delay", set_at("controller.delay_samples", -1), "controller.delay_samples"),
    ("bounds-reversed", set_at("bounds.kp1", [10.0, 1.0]), "bounds.kp1"),
    ("bounds-empty", set_at("bounds.ki2", [7.0, 7.0]), "bounds.ki2"),
    ("bandwidth-ratio-reversed", set_at("specs.bandwidth_ratio", [10, 5]), "specs.bandwidth_ratio"),
    ("cascade-with-F-PI", f_pi_cascade, "controller.topology"),
    # two 15 m clothoids on R = 20 m turn 15/20 rad = 43 deg, more than the curve's 37
    ("transition-too-long", set_at("track.transition_m", 15.0), "track.curves[0].angle_deg"),
    (
        "transition-with-quadratic",
        combine(set_at("track.transition_m", 5.0), set_at("track.disturbance", "quadratic")),
        "track.transition_m",
    ),
    (
        "transition-with-quadratic-unbounded",
        combine(set_at("track.transition_m", 5.0), set_at("track.disturbance", "quadratic_unbounded")),
        "track.transition_m",
    ),
    ("structure-unknown", set_at("controller.structure", "PID"), "controller.structure"),
    ("negative-gain-in-spec", set_at("controller.gains.kp2", -0.5), "controller.gains.kp2"),
]


def names_field(line: str, field: str) -> bool:
    """The message labels ``field`` as a whole dotted path (followed by ':', '.' or '[')."""
    return re.search(r"(^|[\s:])" + re.escape(field) + r"[.:\[]", line) is not None


def assert_rejected(result: subprocess.CompletedProcess[str], field: str, directory: Path, before: set[Path]) -> None:
    lines = result.stderr.splitlines()
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert len(lines) == 1 and result.stderr.endswith("\n"), result.stderr
    assert names_field(lines[0], field), f"message does not name {field!r}: {lines[0]}"
    assert result.stdout == ""
    assert set(directory.rglob("*")) == before  # nothing written


@pytest.mark.parametrize(("change", "field"), [case[1:] for case in SPEC_CASES], ids=[case[0] for case in SPEC_CASES])
def test_bad_spec_exits_2_naming_the_field(tmp_path, change, field):
    data = copy.deepcopy(default_data())
    change(data)
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    before = set(tmp_path.rglob("*"))
    assert_rejected(run_tuner("analyze", str(path), cwd=tmp_path), field, tmp_path, before)


def test_every_spec_error_is_named_at_once_each_on_its_own_line(tmp_path):
    # Five faults in one file, each
    # named on a line of its own in one run; the unknown key explains the missing key it
    # misspells (sample_tme_s for sample_time_s), which gets no line of its own.
    data = default_data()
    set_at("vehicle.wheelbase_m", 0)(data)
    set_at("actuator.time_constant_s", 40)(data)  # probably milliseconds: refused
    data["controller"]["sample_tme_s"] = data["controller"].pop("sample_time_s")
    del data["track"]
    set_at("operating.speeds_kmh", [6, "12"])(data)
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    before = set(tmp_path.rglob("*"))
    result = run_tuner("analyze", str(path), cwd=tmp_path)
    assert result.returncode == 2 and result.stdout == "", result.stderr
    lines = result.stderr.splitlines()
    fields = [
        "vehicle.wheelbase_m",
        "actuator.time_constant_s",
        "controller.sample_tme_s",
        "track",
        "operating.speeds_kmh",
    ]
    assert len(lines) == len(fields), result.stderr
    for line, field in zip(lines, fields, strict=True):
        assert line.startswith(f"tuner: error: {path}: ") and names_field(line, field), (field, line)
    assert "did you mean sample_time_s?" in lines[2] and "sample_time_s: missing" not in result.stderr
    assert set(tmp_path.rglob("*")) == before


def test_unknown_structure_lists_the_accepted_spellings(tmp_path):
    # STYLE.md habit 3: the message gives the remedy. The accepted values are spelled
    # PII, F-PI and F-PII (docs/spec.md); `structure: pii` is itself rejected.
    data = default_data()
    data["controller"]["structure"] = "PID"
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    result = run_tuner("analyze", str(path), cwd=tmp_path)
    assert result.returncode == 2
    for spelling in ("'PII'", "'F-PI'", "'F-PII'"):
        assert spelling in result.stderr, result.stderr


@pytest.mark.parametrize(
    "contents",
    ["name: [t2000\nvehicle: {wheelbase_m: 6.5\n", "", "just a string\n"],
    ids=["not-yaml", "empty-file", "not-a-mapping"],
)
def test_unreadable_spec_exits_2_naming_the_file(tmp_path, contents):
    path = tmp_path / "spec.yaml"
    path.write_text(contents, encoding="utf-8")
    before = set(tmp_path.rglob("*"))
    assert_rejected(run_tuner("analyze", str(path), cwd=tmp_path), str(path), tmp_path, before)


def test_missing_spec_file_exits_2_naming_the_file(tmp_path):
    path = tmp_path / "absent.yaml"
    assert_rejected(run_tuner("analyze", str(path), cwd=tmp_path), str(path), tmp_path, set())


@pytest.mark.parametrize(
    ("gains", "field"),
    [
        ({key: value for key, value in EQ20_GAINS.items() if key != "ki2"}, "gains.ki2"),
        (dict(EQ20_GAINS, kp1=-0.38), "gains.kp1"),
    ],
    ids=["missing-gain", "negative-gain"],
)
def test_bad_gains_file_exits_2_naming_the_gain(tmp_path, gains, field):
    gains_path = tmp_path / "gains.yaml"
    gains_path.write_text(yaml.safe_dump({"gains": gains}), encoding="utf-8")
    before = set(tmp_path.rglob("*"))
    result = run_tuner("analyze", str(DEFAULT_SPEC), "--gains", str(gains_path), cwd=tmp_path)
    assert_rejected(result, field, tmp_path, before)
    assert str(gains_path) in result.stderr


def test_no_gains_anywhere_exits_2_naming_controller_gains(tmp_path):
    data = default_data()
    del data["controller"]["gains"]
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    before = set(tmp_path.rglob("*"))
    assert_rejected(run_tuner("analyze", str(path), cwd=tmp_path), "controller.gains", tmp_path, before)


# -- the passing case -------------------------------------------------------------------


def test_default_spec_prints_a_table(tmp_path):
    result = run_tuner("analyze", str(DEFAULT_SPEC), cwd=tmp_path)
    assert result.returncode == 0, result.stderr  # docs/results.md: analyze exits 0
    assert result.stderr == ""
    assert "lateral mm" in result.stdout and "Ms" in result.stdout  # e_ss mm and the rest with --wide
    # one row per grid point: 3 speeds x 3 radii (specs/t2000.yaml, the paper's section 4)
    rows = [line for line in result.stdout.splitlines() if re.match(r"^│\s*(▶\s*)?(6|12|18)\s*│", line)]
    assert len(rows) == 9
    assert list(tmp_path.iterdir()) == []


def test_default_spec_json_document(tmp_path):
    result = run_tuner("analyze", str(DEFAULT_SPEC), "--json", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    document = json.loads(result.stdout)  # one JSON document, nothing else on stdout
    assert {"points", "worst", "pass"} <= set(document)  # docs/results.md
    assert isinstance(document["pass"], bool) and isinstance(document["worst"], dict)
    points = document["points"]
    assert len(points) == 9
    # the paper's grid, section 4: speeds {6, 12, 18} km/h x radii {20, 50, 129} m
    assert {(p["speed_kmh"], p["radius_m"]) for p in points} == set(itertools.product([6, 12, 18], [20, 50, 129]))
    for point in points:
        for key in FIGURE_KEYS:
            assert key in point, key
        assert isinstance(point["pass"], dict) and point["pass"]
        assert all(isinstance(ok, bool) for ok in point["pass"].values())
    # docs/figures.md: untuned, the paper's gains miss the 8 mm allowance at 18 km/h on 20 m
    (sharpest,) = [p for p in points if p["speed_kmh"] == 18 and p["radius_m"] == 20]
    assert sharpest["pass"]["lateral_peak"] is False and document["pass"] is False
    assert (document["worst"]["speed_kmh"], document["worst"]["radius_m"]) == (18, 20)


@pytest.mark.parametrize(
    ("arguments", "option"),
    [
        (["tune", str(DEFAULT_SPEC), "--time-limit", "0"], "--time-limit"),  # solver.time_limit_s: 1 to 86400 s
        (["tune", str(DEFAULT_SPEC), "--time-limit", "five"], "--time-limit"),
        (["tune", str(DEFAULT_SPEC), "--time-limit", "nan"], "--time-limit"),
        (["tune", str(DEFAULT_SPEC), "--workers", "0"], "--workers"),  # solver.workers: 1 to 64
        (["tune", str(DEFAULT_SPEC), "--workers", "2.5"], "--workers"),
        (["check", str(DEFAULT_SPEC), str(T2000_RESULTS), "--workers", "65"], "--workers"),
        (["route", str(DEFAULT_SPEC), str(T2000_RESULTS), "--workers", "-1"], "--workers"),
    ],
    ids=["zero-time", "word-time", "nan-time", "zero-workers", "fraction-workers", "check-65", "route-negative"],
)
def test_bad_time_limit_or_workers_exits_2_naming_the_option(arguments, option):
    line = refused(arguments, option)
    assert "expected" in line and "got" in line  # the range and what came


def test_time_limit_and_workers_reach_the_tune(monkeypatch, tmp_path):
    # The flags replace solver.time_limit_s and solver.workers of the spec the tune gets,
    # and the executor's local processes; the spec file is not touched.
    import tuner.cli.tune
    from tuner.runtime.executor import current_settings

    seen = {}

    def fake_tune(spec_path, output, wide=False, *, force=False, spec=None):
        seen.update(spec=spec, workers=current_settings().workers)
        return 0

    monkeypatch.setattr(tuner.cli.tune, "run_tune", fake_tune)
    before = DEFAULT_SPEC.read_bytes()
    code, _, err = run_main("tune", str(DEFAULT_SPEC), "--time-limit", "42.5", "--workers", "1")
    assert code == 0, err
    assert (seen["spec"].solver.time_limit_s, seen["spec"].solver.workers, seen["workers"]) == (42.5, 1, 1)
    assert DEFAULT_SPEC.read_bytes() == before


def test_init_writes_a_template_that_loads_and_analyzes(tmp_path):
    # `tuner init PATH` writes a template with every required key
    # (the spec reference's "yes" rows) and the paper's values (section 4: P = 6.5 m,
    # D = 0.36 m, L = 0.78 m, speeds {6, 12, 18} km/h, radii {20, 50, 129} m, 8 mm
    # allowance; eq. 20 gains), commented; it loads and `tuner analyze` runs on it.
    from tuner.spec.reference import reference_rows
    from tuner.spec.schema import load_spec

    path = tmp_path / "cityx.yaml"
    written = run_tuner("init", str(path), cwd=tmp_path)
    assert written.returncode == 0 and written.stderr == "", written.stderr
    text = path.read_text(encoding="utf-8")
    spec = load_spec(path)
    assert spec.name == "cityx"  # the file's stem
    assert (spec.vehicle.wheelbase_m, spec.vehicle.sensor_offset_m, spec.vehicle.lever_m) == (6.5, 0.36, 0.78)
    assert list(spec.operating.speeds_kmh) == [6, 12, 18]
    assert [curve.radius_m for curve in spec.track.curves] == [20, 50, 129]
    assert spec.specs.lateral_peak_mm == 8.0 and dict(spec.controller.gains) == EQ20_GAINS
    data = yaml.safe_load(text)
    for row in reference_rows():
        if row[1] == "yes":
            container, last = _walk(data, row[0].strip("`").replace("[]", "[0]"))
            assert last in container, f"{row[0]} missing from the template"
    assert "track" in data and "section 4" in text and "(mm)" in text and "(m)" in text  # cited, with units
    analyzed = run_tuner("analyze", str(path), cwd=tmp_path)
    assert analyzed.returncode == 0, analyzed.stderr
    # the template is the cascade the README recommends
    assert "cityx: F-PII cascade, gains from the spec's controller.gains" in analyzed.stdout
    # eq. 20's gains were designed for the blocks in series: in the cascade they miss the
    # allowance by far (285.3 mm at 18 km/h on R = 20 m, tuner analyze of this template)
    assert "285.3✗" in analyzed.stdout

    again = run_tuner("init", str(path), cwd=tmp_path)
    assert again.returncode == 2 and again.stdout == ""
    assert again.stderr.splitlines() == [f"tuner: error: {path}: exists; pass --force to replace it"]
    path.write_text("name: mine\n", encoding="utf-8")
    forced = run_tuner("init", str(path), "--force", cwd=tmp_path)
    assert forced.returncode == 0 and path.read_text(encoding="utf-8") == text
    default = run_tuner("init", cwd=tmp_path)  # no PATH: tram.yaml in the working directory
    assert default.returncode == 0 and load_spec(tmp_path / "tram.yaml").name == "tram"

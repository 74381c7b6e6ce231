"""Hostile gains files: ``schedule: 5``, ``speed_kmh: .inf``, gains
that are not finite positive numbers, unsorted or repeated speeds, oversize files and
provenance text that would reach generated code all exit 2 with one line naming the
file and the field, in ``analyze``, ``check`` and ``export`` alike (``tuner.results.gains``).
"""

from __future__ import annotations

import hashlib
import math
import shutil
from pathlib import Path

import pytest
import yaml

from tests.helpers import T2000_GAINS, T2000_SPEC, refused
from tuner.core.reader import MAX_FILE_BYTES

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SPEC = T2000_SPEC
COMMITTED_GAINS = T2000_GAINS  # frozen with its spec (tests/data/README.md)


def gains_directory(tmp_path: Path, change) -> tuple[Path, Path]:
    """A results directory whose gains.yaml is the committed one changed by ``change``."""
    directory = tmp_path / "results"
    directory.mkdir(exist_ok=True)
    spec_path = tmp_path / "spec.yaml"
    shutil.copyfile(DEFAULT_SPEC, spec_path)
    document = yaml.safe_load(COMMITTED_GAINS.read_text(encoding="utf-8"))
    document["spec_sha256"] = hashlib.sha256(spec_path.read_bytes()).hexdigest()
    text = change(document)
    if text is None:
        text = yaml.safe_dump(document, sort_keys=False)
    (directory / "gains.yaml").write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
    return spec_path, directory


def _set(key, value):
    def change(document):
        document[key] = value

    return change


def _row(index, key, value):
    def change(document):
        document["schedule"][index][key] = value

    return change


def _gain(key, value):
    def change(document):
        document["gains"][key] = value

    return change


def _swap_rows(document):
    document["schedule"][1], document["schedule"][2] = document["schedule"][2], document["schedule"][1]


def _repeat_row(document):
    document["schedule"][2]["speed_kmh"] = document["schedule"][1]["speed_kmh"]


def _oversize(document):
    return yaml.safe_dump(document) + "#" * MAX_FILE_BYTES + "\n"


def _bad_byte(document):
    return yaml.safe_dump(document).encode("utf-8").replace(b"spec_name: t2000", b"spec_name: t2\xff00")


def _misspell(document):
    document["gains"]["kp_1"] = document["gains"].pop("kp1")


GAINS_CASES = [
    ("misspelled-gain", _misspell, "gains.kp_1: unknown gain for F-PII; did you mean kp1?"),
    ("schedule-5", _set("schedule", 5), "schedule: expected a list of breakpoints"),
    ("speed-inf", _row(1, "speed_kmh", math.inf), "schedule[1].speed_kmh"),
    ("speed-missing", _row(0, "speed_kmh", None), "schedule[0].speed_kmh"),
    ("gain-nan", _gain("kp1", math.nan), "gains.kp1"),
    ("gain-zero", _gain("ki2", 0), "gains.ki2"),
    ("gain-negative", _gain("kp2", -0.5), "gains.kp2"),
    ("gain-string", _gain("kp2", "0.5"), "gains.kp2"),
    ("gain-bool", _gain("kp2", True), "gains.kp2"),
    ("row-gain-inf", _row(3, "ki1", -math.inf), "schedule[3].ki1"),
    ("unsorted", _swap_rows, "schedule[2].speed_kmh: expected strictly increasing"),
    ("duplicate-speed", _repeat_row, "schedule[2].speed_kmh: expected strictly increasing"),
    ("oversize", _oversize, "more than the"),
    ("bad-byte", _bad_byte, "not UTF-8"),
    ("structure-list", _set("structure", ["F-PII"]), "structure: expected one of"),
    ("name-injection", _set("spec_name", "x */ #error injected /*"), "spec_name: expected a spec name"),
    ("sha-not-hex", _set("spec_sha256", "z" * 64), "spec_sha256: expected 64"),
    ("gains-list", _set("gains", [1, 2]), "gains: expected a mapping"),
]


@pytest.mark.parametrize("command", ["analyze", "check", "export"])
@pytest.mark.parametrize(("change", "named"), [case[1:] for case in GAINS_CASES], ids=[case[0] for case in GAINS_CASES])
def test_bad_gains_file_exits_2_in_every_command(tmp_path, command, change, named):
    spec_path, directory = gains_directory(tmp_path, change)
    gains_path = directory / "gains.yaml"
    arguments = {
        "analyze": ["analyze", str(spec_path), "--gains", str(gains_path)],
        "check": ["check", str(spec_path), str(directory)],
        "export": ["export", str(directory)],
    }[command]
    before = sorted(tmp_path.rglob("*"))
    refused(arguments, str(gains_path), named)
    assert sorted(tmp_path.rglob("*")) == before


@pytest.mark.parametrize("command", ["analyze", "check"])
def test_gains_of_another_structure_are_refused(tmp_path, command):
    # PII takes the F-PII keys but tau_f_s: the file must say the spec's structure
    spec_path, directory = gains_directory(tmp_path, _set("structure", "PII"))
    arguments = ["analyze", str(spec_path), "--gains", str(directory / "gains.yaml")]
    if command == "check":
        arguments = ["check", str(spec_path), str(directory)]
    refused(arguments, "structure: the file holds PII gains, the spec's controller is F-PII")


@pytest.mark.parametrize("command", ["analyze", "check"])
def test_gains_that_computations_cannot_take_are_refused_by_range(tmp_path, command):
    # kp1 = 1e308 gave a LinAlgError; export transcribes any finite positive gain
    spec_path, directory = gains_directory(tmp_path, _gain("kp1", 1e308))
    arguments = ["analyze", str(spec_path), "--gains", str(directory / "gains.yaml")]
    if command == "check":
        arguments = ["check", str(spec_path), str(directory)]
    refused(arguments, "gains.kp1", "six decades")


def test_analyze_of_a_schedule_runs_each_grid_speed_with_its_interpolated_gains():
    # results/t2000's schedule meets every spec at every grid speed (tuner tune and tuner
    # check both say so); analyze once ran the top speed's gain set everywhere and called
    # it "not met: ratio" at 6 km/h. Each point must be the figures code's at the gains the
    # controller interpolates at that speed.
    import json

    from tests.helpers import run_main
    from tuner.model.evaluate import evaluate
    from tuner.results.gains import read_gains_file
    from tuner.results.interpolation import gains_at_speed
    from tuner.spec.schema import load_spec

    code, out, _ = run_main("analyze", str(DEFAULT_SPEC), "--gains", str(COMMITTED_GAINS), "--json")
    assert code == 0
    document = json.loads(out)
    spec = load_spec(DEFAULT_SPEC)
    record = read_gains_file(COMMITTED_GAINS, spec.controller.structure, plausible=True)
    assert document["pass"] and len(document["points"]) == len(spec.operating.speeds_kmh) * len(spec.track.curves)
    for point in document["points"]:
        speed = point["speed_kmh"]
        [expected] = [
            p for p in evaluate(spec, gains_at_speed(record, speed), [speed]).points if p.radius_m == point["radius_m"]
        ]
        assert point["lateral_peak_mm"] == expected.lateral_peak_mm
        assert point["bandwidth_ratio"] == expected.bandwidth_ratio
    slowest = min(spec.operating.speeds_kmh)
    assert gains_at_speed(record, slowest) != dict(record.gains)  # the test can tell the two apart

"""Synthetic ``gains.yaml`` files, as ``tuner tune`` writes them, for the tests of export.

The schedules are made for the tests: their values are chosen to need every digit (1/3,
0.1, ...), to print with an exponent (3e-06; a gain is at most 1e6, the spec's range,
which export holds it to) and to print as integers (7.0, 1e6), so that a writer that
rounds or writes a literal C or IEC 61131-3 cannot read is caught.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from tests.helpers import record_passed_check
from tuner.spec.schema import GAIN_KEYS, Structure

__all__ = ["DIGEST", "OUTPUTS", "SCHEDULES", "SPEEDS_KMH", "schedule_rows", "write_gains"]

OUTPUTS = ("schedule.json", "schedule.csv", "schedule.h", "schedule.st")

# Synthetic schedules, one per structure (values made up for the test, not tuned).
SPEEDS_KMH = (5.0, 12.5, 18.0, 30.0)
SCHEDULES: dict[Structure, dict[str, tuple[float, ...]]] = {
    Structure.F_PII: {
        "kp1": (2.166700781, 1 / 3, 0.1, 7.0),
        "ki1": (3e-06, 0.001, 0.15873, 1e6),
        "kp2": (1.048543066, 0.5, 2 / 3, 1.25),
        "ki2": (10.94249397, 7.0, 12.000000000000002, 9.5),
        "tau_f_s": (0.05, 3.0, 0.2, 1.0),
    },
    Structure.PII: {
        "kp1": (0.38, 0.41, 0.45, 0.5),
        "ki1": (0.15873, 0.2, 0.3, 0.1),
        "kp2": (0.5, 0.6, 0.7, 0.8),
        "ki2": (7.0, 6.0, 5.0, 4.0),
    },
    Structure.F_PI: {
        "kp": (1.5, 1.25, 1.0, 0.75),
        "ki": (0.1, 0.2, 0.30000000000000004, 0.4),
        "tau_f_s": (3.0, 2.0, 1.0, 0.5),
    },
}
DIGEST = "ab" * 32  # stands in for a spec file's sha256


def schedule_rows(structure: Structure) -> list[dict[str, float]]:
    """The synthetic schedule of ``structure`` as ``gains.yaml`` rows."""
    gains = SCHEDULES[structure]
    return [
        {"speed_kmh": speed, **{key: gains[key][index] for key in GAIN_KEYS[structure]}}
        for index, speed in enumerate(SPEEDS_KMH)
    ]


def write_gains(directory: Path, structure: Structure | str | None, schedule: bool = True) -> Path:
    """A ``gains.yaml`` like ``tuner tune`` writes, with a schedule or fixed gains only."""
    rows = schedule_rows(structure if isinstance(structure, Structure) else Structure.F_PII)
    document: dict[str, object] = {
        "gains": {key: value for key, value in rows[1].items() if key != "speed_kmh"},
        "spec_sha256": DIGEST,
        "spec_name": "synthetic",
        "tool_version": "0.1.0",
        "topology": "series",
        "verdict": "met",
        # what tuner tune records of specs/t2000.yaml's controller and actuator
        "controller": {
            "topology": "series",
            "sample_time_s": 0.01,
            "delay_samples": 1,
            "discretization": "backward_euler",
            "tau_ff_s": 0.023,
            "lever_ff_m": 0.78,
            "stroke_limit_mm": 150,
            "stroke_rate_limit_mm_s": 300,
        },
    }
    if structure is not None:
        document["structure"] = str(structure)
    if schedule:
        document["schedule"] = rows
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "gains.yaml").write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    record_passed_check(directory)
    return directory

"""Helpers the tests share: the repository's paths, the command line run in a subprocess
or in this process, and variants of the default spec."""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
from pathlib import Path

from tuner.spec.schema import BandwidthDefinition, Spec, Topology

__all__ = [
    "DATA",
    "ROOT",
    "SPEC_PATH",
    "T2000",
    "T2000_GAINS",
    "T2000_RESULTS",
    "T2000_SPEC",
    "one_point_series",
    "paper_form",
    "record_passed_check",
    "refused",
    "run_main",
    "run_tuner",
    "variant",
    "write_spec_variant",
]

ROOT = Path(__file__).resolve().parents[2]
SPEC_PATH = ROOT / "specs" / "t2000.yaml"
DATA = ROOT / "tests" / "data"
# specs/t2000.yaml and its results directory, frozen (tests/data/README.md): the tests that pin
# the tuned schedule's numbers read these, so a re-tune of results/t2000 moves no pin
T2000 = DATA / "t2000"
T2000_SPEC = T2000 / "t2000.yaml"
T2000_RESULTS = T2000 / "results"
T2000_GAINS = T2000_RESULTS / "gains.yaml"


def run_tuner(*arguments: str, cwd: Path | None = None, timeout: float = 900) -> subprocess.CompletedProcess[str]:
    """``python -m tuner ARGUMENTS`` in a subprocess, with the repository on the path."""
    environment = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(
        [sys.executable, "-m", "tuner", *arguments],
        cwd=cwd,
        env=environment,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def run_main(*arguments: str) -> tuple[int, str, str]:
    """``tuner.cli.app.main(ARGUMENTS)`` in this process: (exit code, stdout, stderr).

    The fast way to run many hostile inputs; exceptions other than ``SystemExit``
    propagate, so a traceback the CLI would print fails the test.
    """
    out, err = io.StringIO(), io.StringIO()
    from tuner.cli.app import main

    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(arguments))
        except SystemExit as exit_:
            code = exit_.code if isinstance(exit_.code, int) else 2
    return code, out.getvalue(), err.getvalue()


def record_passed_check(directory: Path) -> Path:
    """Store in ``directory`` the ``check.json`` that ``tuner check`` stores when it passes
    the ``gains.yaml`` there (one model, no finding), so that ``tuner export`` takes the
    gains as verified. For the tests of what export writes; the tests of the check run it."""
    import hashlib
    import json

    gains = (directory / "gains.yaml").read_bytes()
    document = {
        "tool": "tuner check",
        "gains_sha256": hashlib.sha256(gains).hexdigest(),
        "pass": True,
        "models": [{"name": "nominal", "label": "nominal", "pass": True}],
        "findings": [],
    }
    path = directory / "check.json"
    path.write_text(json.dumps(document), encoding="utf-8")
    return path


def refused(arguments: list[str], *fields: str) -> str:
    """Run the CLI; assert exit 2 with one stderr line naming each of ``fields``; return it."""
    code, out, err = run_main(*arguments)
    lines = err.splitlines()
    assert code == 2, (code, err)
    assert len(lines) == 1 and err.endswith("\n") and lines[0].startswith("tuner: error: "), err
    for field in fields:
        assert field in lines[0], f"{field!r} not named in: {lines[0]}"
    assert out == ""
    return lines[0]


def paper_form(spec: Spec) -> Spec:
    """``spec`` in the form the paper analyses (eqs. 12-19): the blocks in series (one loop,
    so no bandwidth ratio) and the bandwidths by first crossings. specs/t2000.yaml is a
    true cascade read as loop separation (its comments say why); the tests of the paper's
    own analysis take this form."""
    controller = spec.controller.model_copy(update={"topology": Topology.SERIES})
    specs = spec.specs.model_copy(
        update={"bandwidth_definition": BandwidthDefinition.FIRST_CROSSING, "bandwidth_ratio": None}
    )
    return Spec.model_validate(
        {**spec.model_dump(), "controller": controller.model_dump(), "specs": specs.model_dump()}
    )


def variant(spec: Spec, *, controller=None, specs=None, track=None, robustness=None) -> Spec:
    """The spec with some fields of its sections replaced, validated again (F-PI, which
    has one loop, in series unless the change names a topology)."""
    data = spec.model_dump()
    sections = (("controller", controller), ("specs", specs), ("track", track), ("robustness", robustness))
    for section, changes in sections:
        if changes:
            data[section].update(changes)
    if (controller or {}).get("structure") == "F-PI" and "topology" not in (controller or {}):
        data["controller"]["topology"] = "series"
    if data["controller"]["topology"] == "series" and "bandwidth_ratio" not in (specs or {}):
        data["specs"]["bandwidth_ratio"] = None  # one loop: no ratio
    if data["controller"]["topology"] == "series" or data["controller"]["structure"] != "F-PII":
        data["controller"]["feedforward"] = "two_degree_of_freedom"  # the reference path is the cascade F-PII's
    data["bounds"] = None  # the default box of whatever structure the variant has
    return Spec.model_validate(data)


def write_spec_variant(path: Path, changes: dict, data: dict | None = None) -> Path:
    """specs/t2000.yaml (or ``data``) with dotted keys set (a value of None removes the
    key), written to ``path``."""
    import yaml

    data = yaml.safe_load(SPEC_PATH.read_text()) if data is None else data
    for dotted, value in changes.items():
        *parents, leaf = dotted.split(".")
        node = data
        for key in parents:
            node = node[key]
        if value is None:
            node.pop(leaf, None)
        else:
            node[leaf] = value
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def one_point_series(name: str, **robustness) -> dict:
    """specs/t2000.yaml at 18 km/h on its R = 20 m curve alone, in series (one loop, so no
    bandwidth ratio; the bandwidth read as the first crossing), named ``name``, with
    ``robustness`` changed: the data of a spec, to write or validate."""
    import yaml

    data = yaml.safe_load(SPEC_PATH.read_text(encoding="utf-8"))
    data["name"] = name
    data["operating"] = {"speeds_kmh": [18]}
    data["track"]["curves"] = [{"radius_m": 20, "angle_deg": 37}]
    data["track"].pop("speed_changes", None)  # they run through 6-18 km/h; this spec holds 18 only
    data["controller"]["topology"] = "series"
    data["specs"].pop("bandwidth_ratio", None)
    data["specs"]["bandwidth_definition"] = "first_crossing"
    data["robustness"].update(robustness)
    return data

"""Shared fixtures: the default spec, the small spec tuned once, the suite's order, and the
checkout left untouched.
The helpers the tests import are in :mod:`tests.helpers`."""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.helpers import ROOT, SPEC_PATH, run_tuner
from tests.helpers.small_spec import write_small_spec
from tuner.spec.schema import Spec, load_spec


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Tests marked ``long`` (minutes each) first: the suite runs on two processes
    (pytest-xdist), which hand out tests in this order, so a long one never starts last."""
    items.sort(key=lambda item: item.get_closest_marker("long") is None)


def _checkout_status() -> str | None:
    """``git status --porcelain`` of the checkout (untracked files included), or None
    outside a git checkout."""
    try:
        completed = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=all"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=60,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return completed.stdout if completed.returncode == 0 else None


@pytest.fixture(scope="session", autouse=True)
def checkout_untouched():
    """The suite never writes into the checkout: its ``git status`` after the tests is the
    one before them (every test works on copies under tmp_path)."""
    before = _checkout_status()
    yield
    after = _checkout_status()
    if before is not None and after is not None:
        assert after == before, f"the tests changed the checkout:\n{after}"


@pytest.fixture(scope="module")
def spec() -> Spec:
    """The default spec, specs/t2000.yaml (the paper's test tram)."""
    return load_spec(SPEC_PATH)


@pytest.fixture(scope="session")
def small_tuned_once(tmp_path_factory) -> Path:
    """``tuner tune small.yaml -o out`` of the small spec (tests/helpers/small_spec.py), run
    once for the whole suite: a directory holding ``small.yaml``, ``out/`` (the results) and
    ``tune.json`` (the command's exit code, stdout and stderr). pytest-xdist's processes
    share it (the first to arrive tunes, under a file lock, the others wait and read it).
    Tests take copies (:func:`small_tuned`), never this directory itself."""
    # under pytest-xdist each process's base directory sits inside the run's common one
    session = tmp_path_factory.getbasetemp()
    shared = (session.parent if os.environ.get("PYTEST_XDIST_WORKER") else session) / "small_tuned"
    shared.mkdir(exist_ok=True)
    with (shared / ".lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (shared / "tune.json").exists():
            write_small_spec(shared / "small.yaml")
            tuned = run_tuner("tune", "small.yaml", "-o", "out", cwd=shared)
            record = {"returncode": tuned.returncode, "stdout": tuned.stdout, "stderr": tuned.stderr}
            (shared / "tune.json").write_text(json.dumps(record), encoding="utf-8")
    return shared


@pytest.fixture
def small_tuned(small_tuned_once, tmp_path) -> subprocess.CompletedProcess[str]:
    """A copy in ``tmp_path`` of the small spec tuned once (``small.yaml`` and ``out/``, the
    path ``gains.yaml`` records relative to ``tmp_path``, as ``tuner tune small.yaml -o out``
    run there records it), and what the tune printed."""
    shutil.copy2(small_tuned_once / "small.yaml", tmp_path / "small.yaml")
    shutil.copytree(small_tuned_once / "out", tmp_path / "out", symlinks=True)
    record = json.loads((small_tuned_once / "tune.json").read_text(encoding="utf-8"))
    arguments = ["tune", "small.yaml", "-o", "out"]
    return subprocess.CompletedProcess(arguments, record["returncode"], record["stdout"], record["stderr"])

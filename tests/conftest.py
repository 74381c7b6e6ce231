"""Shared fixtures: the default spec, the suite's order, and the checkout left untouched.
The helpers the tests import are in :mod:`tests.helpers`."""

from __future__ import annotations

import subprocess

import pytest

from tests.helpers import ROOT, SPEC_PATH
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

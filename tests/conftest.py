"""Shared fixtures: the default spec and variants of it."""

from __future__ import annotations

from pathlib import Path

import pytest

from tuner.spec import Spec, load_spec

SPEC_PATH = Path(__file__).resolve().parents[1] / "specs" / "t2000.yaml"


@pytest.fixture(scope="module")
def spec() -> Spec:
    """The default spec, specs/t2000.yaml (the paper's test tram)."""
    return load_spec(SPEC_PATH)


def variant(spec: Spec, *, controller=None, specs=None, track=None) -> Spec:
    """The spec with some fields of its sections replaced, validated again."""
    data = spec.model_dump()
    for section, changes in (("controller", controller), ("specs", specs), ("track", track)):
        data[section].update(changes or {})
    data["bounds"] = None  # the default box of whatever structure the variant has
    return Spec.model_validate(data)

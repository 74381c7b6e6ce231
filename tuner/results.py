"""The gains file ``DIR/gains.yaml``: reading it back, with its provenance."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from tuner.errors import GainsError
from tuner.spec import GAIN_KEYS, Structure

__all__ = ["GainsRecord", "read_gains_document", "read_gains_file"]


@dataclass(frozen=True)
class GainsRecord:
    """What a gains file holds: the gains, the spec's hash, and the schedule if any."""

    gains: dict[str, float]
    spec_sha256: str | None = None
    schedule: tuple[dict[str, float], ...] = ()
    metadata: dict[str, object] = field(default_factory=dict)


def _positive_gains(entry: object, structure: Structure, where: str) -> dict[str, float]:
    if not isinstance(entry, dict):
        raise GainsError(f"{where}: expected a mapping of gain names to numbers, got {type(entry).__name__}")
    expected = GAIN_KEYS[structure]
    for key in entry:
        if key not in expected and key != "speed_kmh":
            raise GainsError(f"{where}.{key}: unknown gain for {structure.value} (expected {', '.join(expected)})")
    gains = {}
    for key in expected:
        if key not in entry:
            raise GainsError(f"{where}.{key}: missing gain for {structure.value}")
        value = entry[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise GainsError(f"{where}.{key}: expected a positive number, got {value!r}")
        gains[key] = float(value)
    return gains


def read_gains_document(path: Path) -> object:
    """The parsed YAML of a gains file, unvalidated; ``GainsError`` if unreadable."""
    try:
        return yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise GainsError(f"{path}: cannot read gains file ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise GainsError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None


def read_gains_file(path: str | Path, structure: Structure) -> GainsRecord:
    """Read and validate a gains file for a controller of ``structure``.

    Raises
    ------
    GainsError
        The file is missing, not YAML, or a gain is absent, unknown or not positive.
    """
    path = Path(path)
    data = read_gains_document(path)
    if not isinstance(data, dict) or "gains" not in data:
        raise GainsError(f"{path}: expected a mapping with a 'gains' entry")
    gains = _positive_gains(data["gains"], structure, f"{path}: gains")
    schedule = []
    for index, row in enumerate(data.get("schedule") or []):
        where = f"{path}: schedule[{index}]"
        entry = _positive_gains(row, structure, where)
        speed = row.get("speed_kmh") if isinstance(row, dict) else None
        if isinstance(speed, bool) or not isinstance(speed, (int, float)) or speed <= 0:
            raise GainsError(f"{where}.speed_kmh: expected a positive number, got {speed!r}")
        schedule.append({"speed_kmh": float(speed), **entry})
    speeds = [row["speed_kmh"] for row in schedule]
    if speeds != sorted(set(speeds)):
        raise GainsError(f"{path}: schedule: expected strictly increasing speed_kmh, got {speeds}")
    digest = data.get("spec_sha256")
    metadata = {key: value for key, value in data.items() if key not in ("gains", "spec_sha256", "schedule")}
    return GainsRecord(gains, digest if isinstance(digest, str) else None, tuple(schedule), metadata)

"""Route files: a whole line's curves as CSV (docs/spec.md, routes; ``track.route_file``).

The file is UTF-8 CSV with a header line naming its columns, in any order:

``radius_m``
    Curve radius (m). A sign (left/right) is allowed and ignored: the figures are
    symmetric. More than half the wheelbase, at most :data:`MAX_RADIUS_M`.
``angle_deg``
    Total deflection, tangent to tangent (degrees), in (0, 180).
``transition_m``
    Length of each clothoid (m), entry and exit, >= 0. The two together turn
    ``transition_m / radius_m`` rad, which must not exceed the deflection; a spec
    with a quadratic disturbance mode takes no transitions.
``speed_limit_kmh``
    The line's speed limit on this curve (km/h), in (0, :data:`MAX_SPEED_LIMIT_KMH`].
``name`` (optional)
    A label for the reports; default ``line N``.

Blank lines and lines starting with ``#`` are skipped (comments may say where the
curves come from). One curve per line; at most :data:`MAX_ROUTE_CURVES` curves, the
work budget of one route. Any fault raises :class:`~tuner.core.errors.SpecError` naming
the file, the line and the column.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from tuner.core.errors import SpecError
from tuner.core.numbers import read_cell
from tuner.spec.schema import Curve, Disturbance, Spec

__all__ = [
    "REQUIRED_COLUMNS",
    "MAX_ROUTE_CURVES",
    "MAX_RADIUS_M",
    "MAX_SPEED_LIMIT_KMH",
    "RouteCurve",
    "Route",
    "route_path",
    "load_route",
    "run_lengths_m",
]

REQUIRED_COLUMNS = ("radius_m", "angle_deg", "transition_m", "speed_limit_kmh")
_COLUMNS = (*REQUIRED_COLUMNS, "name")
MAX_ROUTE_CURVES = 2000
"""Work budget: 2000 curves x ~8 speeds x 6 check models is ~10^5 simulated runs, about
2.5 hours on 2 local cores or 20 minutes on 16 Dask workers (benchmarks/route.py measures
0.18 s of CPU a run); beyond that, split the line into several route files."""
MAX_RADIUS_M = 10_000.0  # a larger radius is straight track for this controller
MAX_SPEED_LIMIT_KMH = 100.0  # above any tram's top speed


@dataclass(frozen=True)
class RouteCurve:
    """One curve of a route, as read from its file (lengths in m, angles in degrees)."""

    name: str
    line: int
    radius_m: float
    angle_deg: float
    transition_m: float
    speed_limit_kmh: float

    @property
    def curve(self) -> Curve:
        """The curve's geometry as the simulators take it."""
        return Curve(radius_m=self.radius_m, angle_deg=self.angle_deg)


@dataclass(frozen=True)
class Route:
    """The curves of a route file, in file order."""

    path: Path
    curves: tuple[RouteCurve, ...]


def route_path(spec: Spec, spec_path: Path) -> Path:
    """The route file of a spec, resolved relative to the spec file's directory."""
    if spec.track.route_file is None:
        raise SpecError("track.route_file: missing; a route spec gives track.route_file instead of track.curves")
    return Path(spec_path).parent / spec.track.route_file


def _decode(path: Path, data: bytes) -> str:
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        start = data.rfind(b"\n", 0, error.start) + 1
        line = data.count(b"\n", 0, error.start) + 1
        field = data[start : error.start].count(b",")
        header = data[: data.find(b"\n")].decode("utf-8", "replace").split(",") if line > 1 else []
        column = header[field].strip() if field < len(header) else f"field {field + 1}"
        raise SpecError(
            f"{path}: line {line}, column {column}: not UTF-8 text (byte {error.start - start + 1} of the line)"
        ) from None


def _header(path: Path, line: int, fields: list[str]) -> list[str]:
    names = [field.strip() for field in fields]
    for name in names:
        if name not in _COLUMNS:
            raise SpecError(
                f"{path}: line {line}, column {name!r}: unknown column (expected {', '.join(_COLUMNS)}; name optional)"
            )
        if names.count(name) > 1:
            raise SpecError(f"{path}: line {line}, column {name}: given twice")
    for name in REQUIRED_COLUMNS:
        if name not in names:
            raise SpecError(f"{path}: line {line}: missing column {name} (the header has {', '.join(names)})")
    return names


def _number(path: Path, line: int, column: str, text: str) -> float:
    """A cell the user typed: refused with the route file's own line and column."""
    value = read_cell(text)
    if value is None or not math.isfinite(value):
        raise SpecError(f"{path}: line {line}, column {column}: expected a finite number, got {text!r}")
    return value


def _row(spec: Spec, path: Path, line: int, names: list[str], fields: list[str]) -> RouteCurve:
    if len(fields) < len(names):
        raise SpecError(f"{path}: line {line}, column {names[len(fields)]}: missing value")
    if len(fields) > len(names):
        raise SpecError(f"{path}: line {line}: {len(fields)} fields, but the header names {len(names)} columns")
    cells = {name: field.strip() for name, field in zip(names, fields, strict=True)}
    for name in REQUIRED_COLUMNS:
        if not cells[name]:
            raise SpecError(f"{path}: line {line}, column {name}: missing value")
    where = f"{path}: line {line}, column"
    radius = abs(_number(path, line, "radius_m", cells["radius_m"]))  # the sign only says left or right
    smallest = spec.vehicle.wheelbase_m / 2
    if not smallest < radius <= MAX_RADIUS_M:
        raise SpecError(
            f"{where} radius_m: expected a radius (sign ignored) above half the wheelbase ({smallest:g} m) "
            f"and at most {MAX_RADIUS_M:g} m, got {cells['radius_m']}"
        )
    angle = _number(path, line, "angle_deg", cells["angle_deg"])
    if not 0 < angle < 180:
        raise SpecError(f"{where} angle_deg: expected a deflection between 0 and 180 deg, got {cells['angle_deg']}")
    transition = _number(path, line, "transition_m", cells["transition_m"])
    if transition < 0:
        raise SpecError(f"{where} transition_m: expected a length >= 0 m, got {cells['transition_m']}")
    if transition > 0 and spec.track.disturbance is not Disturbance.EXACT:
        raise SpecError(f"{where} transition_m: the quadratic disturbance modes have no transitions; use 0")
    if transition / radius > math.radians(angle):
        raise SpecError(
            f"{where} transition_m: two transitions of {transition:g} m turn more than {angle:g} deg "
            f"on a {radius:g} m radius"
        )
    limit = _number(path, line, "speed_limit_kmh", cells["speed_limit_kmh"])
    if not 0 < limit <= MAX_SPEED_LIMIT_KMH:
        raise SpecError(
            f"{where} speed_limit_kmh: expected a speed above 0 and at most {MAX_SPEED_LIMIT_KMH:g} km/h, "
            f"got {cells['speed_limit_kmh']}"
        )
    return RouteCurve(cells.get("name") or f"line {line}", line, radius, angle, transition, limit)


def load_route(spec: Spec, spec_path: str | Path) -> Route:
    """Read and validate the route file of a spec (``track.route_file``).

    Parameters
    ----------
    spec : Spec
        The route spec; its vehicle and track settings bound the rows.
    spec_path : path
        The spec file, whose directory the route file is relative to.

    Raises
    ------
    SpecError
        The file is unreadable, not UTF-8, lacks a column, or a row is not valid or
        beyond the work budget; the message names the file, line and column.
    """
    path = route_path(spec, Path(spec_path))
    try:
        data = path.read_bytes()
    except OSError as error:
        raise SpecError(f"track.route_file: cannot read {path} ({error.strerror})") from None
    text = _decode(path, data)
    names: list[str] | None = None
    curves: list[RouteCurve] = []
    for line, raw in enumerate(text.splitlines(), start=1):
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        fields = next(csv.reader([raw]))
        if names is None:
            names = _header(path, line, fields)
            continue
        if len(curves) == MAX_ROUTE_CURVES:
            raise SpecError(
                f"{path}: line {line}: more than {MAX_ROUTE_CURVES} curves, the work budget of one route; "
                "split the line into several route files"
            )
        curves.append(_row(spec, path, line, names, fields))
    if names is None:
        raise SpecError(f"{path}: line 1: no header (expected the columns {', '.join(_COLUMNS)})")
    if not curves:
        raise SpecError(f"{path}: no curves after the header")
    return Route(path, tuple(curves))


def run_lengths_m(spec: Spec, route: Route) -> list[float]:
    """The track (m) each of ``route``'s runs drives from curve entry until the rear pivot
    leaves, as :mod:`tuner.spec.budget` counts a spec's curves: the centreline plus one wheelbase."""
    wheelbase = spec.vehicle.wheelbase_m
    return [curve.radius_m * math.radians(curve.angle_deg) + curve.transition_m + wheelbase for curve in route.curves]

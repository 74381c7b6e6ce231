"""``tuner route SPEC DIR [--json]``: call :func:`tuner.api.reporting.route` and draw its outcome."""

from __future__ import annotations

from pathlib import Path

from tuner.api.reporting import render_route, route, route_document

__all__ = ["run_route"]


def run_route(spec_path: Path, directory: Path, *, as_json: bool) -> int:
    """``tuner route SPEC DIR [--json]``: 0 every curve holds, 1 one does not.

    Writes ``DIR/route.csv`` (atomically) and prints the ten tightest curves, or the
    JSON document with ``--json``.

    Raises
    ------
    SpecError, GainsError
        The spec, its route file or ``DIR/gains.yaml`` is missing or invalid (exit 2).
    """
    outcome = route(spec_path, directory)
    if as_json:
        print(route_document(outcome))
    else:
        render_route(outcome)
    return 0 if outcome.passed else 1

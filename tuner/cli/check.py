"""``tuner check SPEC DIR [--json] [--verbose] [--wide]``: call :func:`tuner.api.checking`
and draw its outcome.

The verdict is the API's (:mod:`tuner.api.checking`); this module prints the limits, a
line per stage off a terminal, the check's tables, and one ``tuner: check failed:``
line on stderr for each finding about DIR.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

from tuner.api.checking import check, check_document, check_stages, render_check
from tuner.api.specs import load_spec
from tuner.core.progress import Progress
from tuner.runtime.display import StagePlan, progress_line
from tuner.spec.limits import applied_limits

__all__ = ["run_check"]


def _stage_lines(stages: list[str], as_json: bool) -> Callable[[Progress], None]:
    """Off a terminal, one line per stage of the check on stdout (a CI log is not silent
    for the minutes the models take); nothing on a terminal, where the fan-outs draw
    their bars, or with ``--json``, whose stdout is the document."""
    plan, started = StagePlan(stages), time.monotonic()
    shown = not as_json and not sys.stdout.isatty()

    def stage(event: Progress) -> None:
        if plan.enter(event.stage) and shown:
            print(progress_line(plan, time.monotonic() - started, None), flush=True)

    return stage


def run_check(spec_path: Path, directory: Path, *, as_json: bool, verbose: bool = False, wide: bool = False) -> int:
    """``tuner check SPEC DIR``: 0 every spec holds in every model, 1 not (or stale).
    ``verbose``: every point's table; ``wide``: every column.

    Raises
    ------
    SpecError, GainsError
        The spec or ``DIR/gains.yaml`` is missing or invalid (the CLI exits with 2).
    """
    spec = load_spec(spec_path)
    if not as_json:
        print("limits applied: " + "; ".join(applied_limits(spec)), flush=True)
    outcome = check(spec, directory, progress=_stage_lines(check_stages(spec), as_json))
    if outcome.stale is not None:
        print(f"tuner: check failed: {outcome.stale}", file=sys.stderr)
        if as_json:
            print(json.dumps(check_document(outcome)))
        return 1
    if as_json:
        print(json.dumps(check_document(outcome), indent=2))
    else:
        render_check(outcome, verbose=verbose, wide=wide)
    if outcome.record_error is not None:
        print(f"tuner: check could not store its record: {outcome.record_error}", file=sys.stderr)
    for finding in outcome.findings:
        print(f"tuner: check failed: {finding}", file=sys.stderr)
    if not as_json:
        if outcome.exports:
            print(f"check failed: {len(outcome.exports)} exported file(s) in {directory} do not match its gains.yaml")
        if any(not row.passed for row in outcome.speed_changes):
            print("check failed: a speed change through a curve does not meet the spec's limits (table above)")
        if outcome.findings:
            print(f"check failed: {len(outcome.findings)} finding(s) about {directory} beyond the models (on stderr)")
    return 0 if outcome.passed else 1

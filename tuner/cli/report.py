"""``tuner report DIR [--spec SPEC] [--figure NAME]``: call :func:`tuner.api.reporting.report`
and say where the page is."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from tuner.api.reporting import report

__all__ = ["run_report"]


def run_report(directory: Path, spec_path: Path | None, figure: str | None = None) -> int:
    """``tuner report DIR [--spec SPEC] [--figure NAME]``: 0 written, 1 stale spec.

    Raises
    ------
    SpecError, GainsError
        Bad input: the spec or the results directory (the CLI exits with 2).
    """
    started = time.perf_counter()
    outcome = report(directory, spec_path, figure)
    if outcome.page is None:
        print(f"tuner: report failed: {outcome.stale} (no report written)", file=sys.stderr)
        return 1
    size = outcome.page.stat().st_size
    print(f"wrote {outcome.page} ({size / 1024:.0f} kB) in {time.perf_counter() - started:.1f} s")
    return 0

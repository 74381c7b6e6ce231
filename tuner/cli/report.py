"""``tuner report DIR [--spec SPEC] [--figure NAME]``: the report of a results directory.

The command wires the results directory's provenance
(:func:`tuner.results.gains.verify_provenance`) and the report stage
(:func:`tuner.report.page.write_report`). Exit codes: :mod:`tuner.report.page`.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from tuner.core.errors import StaleResultError, TunerError
from tuner.report.inputs import read_report_inputs, require_results
from tuner.report.page import write_report
from tuner.results.gains import read_gains_document, require_this_spec, verify_provenance
from tuner.spec.schema import load_spec

__all__ = ["run_report"]


def _default_spec(directory: Path) -> Path:
    document = read_gains_document(directory / "gains.yaml")
    name = document.get("spec_name") if isinstance(document, dict) else None
    path = Path("specs") / f"{name}.yaml"
    if not isinstance(name, str) or not path.exists():
        raise TunerError(f"--spec: not given, and {path if isinstance(name, str) else 'no spec_name'} to fall back on")
    return path


def run_report(directory: Path, spec_path: Path | None, figure: str | None = None) -> int:
    """``tuner report DIR [--spec SPEC] [--figure NAME]``: 0 written, 1 stale spec.

    Raises
    ------
    SpecError, GainsError
        Bad input: the spec or the results directory (the CLI exits with 2).
    """
    started = time.perf_counter()
    directory = Path(directory)
    require_results(directory)
    spec_path = Path(spec_path) if spec_path is not None else _default_spec(directory)
    spec = load_spec(spec_path)
    try:
        require_this_spec(directory / "gains.yaml", spec.name, spec_path)
        record = read_report_inputs(directory, spec).record
        verify_provenance(record, directory / "gains.yaml", spec_path)
    except StaleResultError as stale:
        print(f"tuner: report failed: {stale} (no report written)", file=sys.stderr)
        return 1
    written = write_report(directory, spec, spec_path, figure=figure)
    size = written.stat().st_size
    print(f"wrote {written} ({size / 1024:.0f} kB) in {time.perf_counter() - started:.1f} s")
    return 0

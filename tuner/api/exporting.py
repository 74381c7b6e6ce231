"""``tuner.export``: the gain schedule of a results directory, for the controller."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from tuner.results.export import FORMATS, ExportOutcome, export_schedule

__all__ = ["FORMATS", "ExportOutcome", "export"]


def export(
    results_dir: str | Path, formats: str | Sequence[str] = tuple(FORMATS), *, allow_unverified: bool = False
) -> ExportOutcome:
    """Write ``schedule.json``, ``schedule.csv``, ``schedule.h`` and ``schedule.st`` (or the
    ``formats`` named: ``json``, ``csv``, ``c``, ``st``) into ``results_dir``.

    Only verified gains are written: their tune met the spec and ``results_dir/check.json``
    says that ``tuner check`` passed these very gains (a record of another ``gains.yaml``,
    or none, counts as not checked). Otherwise nothing is written and the outcome's
    ``refused`` says why, unless ``allow_unverified``: then the files are written and
    each (but the CSV) says it is not verified, and why.

    Returns
    -------
    ExportOutcome
        ``written`` (paths), ``verified``, ``refused`` (None when written), ``verdict``
        (in words) and ``check`` (what check.json says).

    Raises
    ------
    TunerError
        A format, ``gains.yaml`` or ``check.json`` is not valid, or a file cannot be
        written; nothing is written.
    """
    return export_schedule(Path(results_dir), formats, allow_unverified=allow_unverified)

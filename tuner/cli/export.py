"""``tuner export DIR [--format ...] [--allow-unverified]``: call :func:`tuner.api.exporting`
and say what it wrote, or why it refused."""

from __future__ import annotations

import sys
from pathlib import Path

from tuner.api.exporting import export

__all__ = ["run_export"]


def run_export(directory: Path, formats: str, *, allow_unverified: bool = False) -> int:
    """0 written, 1 refused (gains not verified, and no ``--allow-unverified``).

    Prints one line per file written; a refusal, or the warning that unverified gains
    were written, on stderr. Raises :class:`~tuner.core.errors.TunerError` (exit 2)
    before writing anything when the formats, ``gains.yaml`` or ``check.json`` are not
    valid, or a file cannot be written.
    """
    outcome = export(directory, formats, allow_unverified=allow_unverified)
    if outcome.refused is not None:
        print(f"tuner: export refused: {outcome.refused}", file=sys.stderr)
        return 1
    for target in outcome.written:
        print(f"wrote {target}")
    if not outcome.verified:
        print(
            f"warning: exported gains that are not verified ({outcome.verdict}); every file but schedule.csv says "
            "so, and schedule.h does not compile unless TUNER_ALLOW_UNVERIFIED is defined",
            file=sys.stderr,
        )
    return 0

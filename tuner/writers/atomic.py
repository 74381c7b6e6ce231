"""Atomic output: a file appears whole or not at all, a results directory likewise."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["write_atomic", "stage_directory", "created_mode"]


def created_mode(directory: bool = False) -> int:
    """The mode ``open`` or ``mkdir`` would give a new file (0666) or directory (0777)
    under the process's umask; ``tempfile`` makes 0600 and 0700, which ignore it."""
    mask = os.umask(0)
    os.umask(mask)
    return (0o777 if directory else 0o666) & ~mask


def write_atomic(path: Path, content: str | bytes) -> None:
    """Write ``content`` to ``path`` through a temporary file renamed into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = content.encode("utf-8") if isinstance(content, str) else content
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as stream:
            os.fchmod(stream.fileno(), created_mode())
            stream.write(data)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


@contextmanager
def stage_directory(target: Path) -> Iterator[Path]:
    """Yield a fresh staging directory that replaces ``target`` when the block succeeds.

    Files already in ``target`` that the block does not write are carried over, so a
    run that writes part of a directory (an export) keeps the rest. On any error the
    staging directory is removed and ``target`` is left as it was.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.staging."))
    staging.chmod(created_mode(directory=True))  # the results directory it becomes honours the umask
    try:
        if target.is_dir():
            shutil.copytree(target, staging, dirs_exist_ok=True)
        yield staging
        retired = None
        if target.exists():
            retired = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.old."))
            retired.rmdir()
            os.replace(target, retired)
        os.replace(staging, target)
        if retired is not None:
            shutil.rmtree(retired, ignore_errors=True)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise

"""Atomic output: a file appears whole or not at all, a results directory likewise.

A results directory is always exactly one run. :func:`stage_directory` hands out an
empty staging directory next to the target (``.<name>.staging.<pid>.<random>``) and,
when the block succeeds, puts it in the target's place in one step: on Linux by
``renameat2(RENAME_EXCHANGE)``, which swaps the two directories atomically, so the
target never stops existing; elsewhere (or on a file system without the exchange)
by renaming the old directory aside (``.<name>.old.<pid>.<random>``) and the new one
in. The directory swapped out is then removed.

A SIGKILL at any instant therefore leaves the previous directory or the new one in
place. What a killed run leaves beside it (a staging directory, the retired old
one) carries the dead run's process id; the next run to the same target removes it,
and if the kill fell between the two renames of the fallback (no target, a retired
directory), puts the retired directory back first. Directories of a live process
(another run to the same target) are left alone; two runs to one target at once end
with the last one's directory, each whole.

Output paths are validated before any work (:func:`check_output_directory`): not a
file, a name that fits the file system with room for the staging suffix, a parent
that can be written, and not a directory that is not a results directory.

Adding files to an existing results directory (:func:`update_directory`, ``tuner
export``) never replaces the directory itself: the files are written and renamed
inside it, so the directory keeps its inode, owner and permissions (a read-only one
refuses the export) and nothing is left beside it.
"""

from __future__ import annotations

import ctypes
import errno
import os
import secrets
import shutil
import sys
from collections.abc import Iterator, Mapping
from contextlib import contextmanager, suppress
from pathlib import Path

from tuner.core.errors import OutputError

__all__ = [
    "write_atomic",
    "stage_directory",
    "update_directory",
    "check_output_directory",
    "results_directory",
    "clean_stale",
    "leftovers",
    "created_mode",
]

_STAGING, _RETIRED = "staging", "old"
_SUFFIX_ROOM = 40  # ".staging.<pid>.<16 hex>" and the leading dot, with room to spare
_RENAME_EXCHANGE = 2  # linux/fs.h
_AT_FDCWD = -100
_RESULTS_MARK = "gains.yaml"  # a non-empty directory without it is not a results directory


def _failure(path: Path, error: OSError) -> OutputError:
    reason = error.strerror or str(error)
    return OutputError(f"{path}: cannot write ({reason})")


def created_mode(directory: bool = False) -> int:
    """The mode ``open`` or ``mkdir`` gives a new file (0666) or directory (0777) under
    the process's umask (what the files and directories made here get)."""
    mask = os.umask(0)
    os.umask(mask)
    return (0o777 if directory else 0o666) & ~mask


def write_atomic(path: Path, content: str | bytes) -> None:
    """Write ``content`` to ``path`` through a temporary file renamed into place.

    Raises
    ------
    OutputError
        The file or its directory cannot be written (the one-line ``OSError`` reason).
    """
    path = Path(path)
    data = content.encode("utf-8") if isinstance(content, str) else content
    temporary = _temporary(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(temporary, "xb") as stream:
            stream.write(data)
        os.replace(temporary, path)
    except OSError as error:
        temporary.unlink(missing_ok=True)
        raise _failure(path, error) from None
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


# -- names of what a run puts beside its target ---------------------------------------


def _temporary(path: Path) -> Path:
    """The name a file is written under before it is renamed to ``path``."""
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(8)}.tmp")


def _dead_temporaries(directory: Path, names) -> list[Path]:
    """The temporary files (:func:`_temporary`) of ``names`` in ``directory`` whose process is gone."""
    found = []
    for name in names:
        for entry in os.scandir(directory):
            if entry.name.endswith(".tmp"):
                pid = _owner(entry.name.removesuffix(".tmp"), name, "")
                if pid is not None and not _alive(pid):
                    found.append(Path(entry.path))
    return found


def _sibling(target: Path, kind: str) -> Path:
    return target.with_name(f".{target.name}.{kind}.{os.getpid()}.{secrets.token_hex(8)}")


def _owner(name: str, target_name: str, kind: str) -> int | None:
    """The process id in a sibling's name of ``kind`` (``""``: a temporary file's), or None
    if it is not one."""
    prefix = f".{target_name}.{kind}." if kind else f".{target_name}."
    if not name.startswith(prefix):
        return None
    pid, _, token = name[len(prefix) :].partition(".")
    if not pid.isdigit() or len(token) != 16:
        return None
    return int(pid)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a zombie has finished: killed, not yet reaped
        return Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def leftovers(target: Path) -> list[Path]:
    """Staging and retired directories beside ``target``, of any process (sorted)."""
    target = Path(target)
    if not target.parent.is_dir():
        return []
    return sorted(
        target.parent / entry.name
        for entry in os.scandir(target.parent)
        if any(_owner(entry.name, target.name, kind) is not None for kind in (_STAGING, _RETIRED))
    )


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with suppress(FileNotFoundError):
            path.unlink()


def clean_stale(target: Path) -> list[Path]:
    """Clean what killed runs left beside ``target``; returns the paths removed.

    If ``target`` is missing and a dead run's retired directory exists (a kill between
    the two renames of the fallback swap), the newest such directory becomes
    ``target`` again. Every other staging or retired directory of a dead process is
    removed; those of live processes are kept.
    """
    target = Path(target)
    dead: dict[str, list[Path]] = {kind: [] for kind in (_STAGING, _RETIRED)}
    for path in leftovers(target):
        for kind in dead:
            pid = _owner(path.name, target.name, kind)
            if pid is not None and not _alive(pid):
                dead[kind].append(path)
    if dead[_RETIRED] and not os.path.lexists(target):
        newest = max(dead[_RETIRED], key=lambda path: path.stat().st_mtime_ns)
        os.rename(newest, target)
        dead[_RETIRED].remove(newest)
    removed = dead[_STAGING] + dead[_RETIRED]
    for path in removed:
        _remove(path)
    return removed


# -- the swap ---------------------------------------------------------------------------


def _exchange(first: Path, second: Path) -> bool:
    """Swap two existing paths atomically; False when the system cannot."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        function = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    function.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    function.restype = ctypes.c_int
    if function(_AT_FDCWD, os.fsencode(first), _AT_FDCWD, os.fsencode(second), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(code, os.strerror(code), str(second))


def _swap_in(staging: Path, target: Path) -> None:
    """Put ``staging`` where ``target`` is; the old directory is removed afterwards."""
    if not os.path.lexists(target):
        os.rename(staging, target)
        return
    if _exchange(staging, target):
        _remove(staging)  # now the previous directory
        return
    retired = _sibling(target, _RETIRED)
    os.rename(target, retired)
    os.rename(staging, target)
    _remove(retired)


@contextmanager
def stage_directory(target: Path) -> Iterator[Path]:
    """Yield an empty staging directory that replaces ``target`` when the block succeeds.

    ``target`` then holds exactly what the block wrote: nothing of the directory it
    replaces survives. What killed runs left beside ``target`` is cleaned first
    (:func:`clean_stale`). On any error the staging directory is removed and
    ``target`` is left as it was.

    Raises
    ------
    OutputError
        The staging directory cannot be made or written, or the swap fails.
    """
    target = Path(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        clean_stale(target)
        staging = _sibling(target, _STAGING)
        staging.mkdir()
    except OSError as error:
        raise _failure(target, error) from None
    try:
        yield staging
        _swap_in(staging, target)
    except OSError as error:
        _remove(staging)
        raise _failure(target, error) from None
    except BaseException:
        _remove(staging)
        raise


def update_directory(target: Path, files: Mapping[str, str | bytes]) -> None:
    """Add or replace ``files`` (name -> content) in the directory ``target``, all or none.

    Every file is first written whole to a temporary file inside ``target``; only when
    all are written is each renamed over its name (one ``rename`` each, atomic per
    file). A write that fails removes the temporary files and leaves ``target`` as it
    was. ``target`` itself is never replaced: it keeps its permissions (a read-only
    directory refuses the export), and nothing is put beside it. A kill between two of
    the final renames leaves some files of the new export and some of the old, each
    whole and naming the ``gains.yaml`` it was made from, which ``tuner check`` compares
    (:func:`tuner.results.export.export_problems`); the temporary files a killed run left are
    removed by the next update.

    Raises
    ------
    OutputError
        ``target`` is not a directory, a name in ``files`` is not a plain file name,
        an entry of that name in ``target`` is not a regular file, or writing fails
        (the message says nothing was written).
    """
    target = Path(os.path.realpath(target))  # a link to DIR stays a link; DIR itself is replaced
    if not target.is_dir():
        raise OutputError(f"{target}: expected a results directory")
    for name in files:
        if name in ("", ".", "..") or "/" in name or os.sep in name:
            raise OutputError(f"{name!r}: expected a file name")
        existing = target / name
        if os.path.lexists(existing) and (existing.is_symlink() or not existing.is_file()):
            raise OutputError(f"{existing}: exists and is not a regular file; remove it or choose another directory")
    for stale in _dead_temporaries(target, files):
        with suppress(OSError):
            stale.unlink()
    written: list[tuple[Path, Path]] = []
    renamed = 0
    try:
        for name, content in files.items():
            data = content.encode("utf-8") if isinstance(content, str) else content
            written.append((_temporary(target / name), target / name))
            written[-1][0].write_bytes(data)
        for temporary, path in written:
            os.replace(temporary, path)
            renamed += 1
    except OSError as error:
        _unlink_all(temporary for temporary, _path in written[renamed:])
        done = "nothing written" if not renamed else f"{renamed} of {len(written)} files replaced"
        raise OutputError(f"{target}: cannot write ({error.strerror or error}); {done}") from None
    except BaseException:
        _unlink_all(temporary for temporary, _path in written[renamed:])
        raise


def _unlink_all(paths) -> None:
    for path in paths:
        with suppress(OSError):
            path.unlink()


# -- validation before any work ----------------------------------------------------------


def _name_limit(directory: Path) -> int:
    probe = directory
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    try:
        return os.pathconf(probe, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def _check_name(name: str, field: str, parent: Path) -> None:
    if name in ("", ".", ".."):
        raise OutputError(f"{field}: expected a directory name, got {name!r}")
    if "/" in name or os.sep in name or "\0" in name:
        raise OutputError(f"{field}: expected a name without path separators, got {name[:80]!r}")
    limit = _name_limit(parent) - _SUFFIX_ROOM
    if len(os.fsencode(name)) > limit:
        raise OutputError(
            f"{field}: expected a name of at most {limit} bytes (the file system's NAME_MAX less room "
            f"for the staging suffix), got {len(os.fsencode(name))}"
        )


def results_directory(name: str, root: Path = Path("results")) -> Path:
    """``root/<name>``, the default results directory of a spec named ``name``.

    Raises
    ------
    OutputError
        ``name`` is ``.``, ``..``, holds a path separator or is too long (the field is ``name``).
    """
    _check_name(name, "name", root)
    return check_output_directory(root / name, "name")


def check_output_directory(target: Path, field: str = "-o") -> Path:
    """Check that ``target`` can become a results directory; returns the path to write.

    A symbolic link is followed (the directory it names is replaced). Nothing is
    written, except the parent directories, which are created.

    Raises
    ------
    OutputError
        ``target`` ends in ``.`` or ``..`` or a name too long, is a file, is a
        non-empty directory without ``gains.yaml``, holds the working directory, or
        its parent cannot be made or written. The message names ``field``.
    """
    raw = os.fspath(target)
    _check_name(os.path.basename(raw.rstrip("/")) if raw.strip("/") else "", field, Path(raw).parent)
    path = Path(os.path.realpath(raw)) if os.path.islink(raw) else Path(os.path.abspath(raw))
    _check_name(path.name, field, path.parent)
    if os.path.lexists(path) and not path.is_dir():
        raise OutputError(f"{field}: {raw} exists and is not a directory; choose a directory path")
    if path.is_dir():
        if Path.cwd().resolve().is_relative_to(path.resolve()):
            raise OutputError(f"{field}: {raw} holds the working directory; choose a directory of its own")
        try:
            entries = os.listdir(path)
        except OSError as error:
            raise OutputError(f"{field}: {raw}: cannot read ({error.strerror})") from None
        if entries and _RESULTS_MARK not in entries:
            raise OutputError(
                f"{field}: {raw} is a directory that holds no {_RESULTS_MARK}, so not a results directory; "
                "it would be replaced whole: choose a new or a results directory"
            )
        if not os.access(path, os.W_OK | os.X_OK):
            raise OutputError(f"{field}: {raw} cannot be written (permission denied)")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputError(f"{field}: cannot make {path.parent} ({error.strerror})") from None
    if not os.access(path.parent, os.W_OK | os.X_OK):
        raise OutputError(f"{field}: {path.parent} cannot be written (permission denied)")
    return path

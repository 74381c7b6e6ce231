"""The spec a call of the API is about: a file's path or a spec loaded from one.

A spec loaded by :func:`load_spec` remembers its file, so that a results directory
written from it records the sha256 of that file's bytes, as ``tuner check`` verifies
(a spec built in Python has no file: it can be tuned, but not into a directory).
"""

from __future__ import annotations

import os
import weakref
from pathlib import Path

from pydantic import ValidationError

from tuner.core.errors import SpecError, TunerError
from tuner.spec import schema
from tuner.spec.schema import Solver, Spec
from tuner.spec.validation import validation_messages

__all__ = ["SpecLike", "load_spec", "spec_of", "source_of", "with_solver"]

SpecLike = Spec | str | os.PathLike
"""A :class:`~tuner.spec.schema.Spec`, or the path of a spec file."""

_SOURCES: dict[int, tuple[weakref.ref, Path]] = {}  # id(spec) -> (the spec, its file), while it lives


def _remember(spec: Spec, path: Path) -> Spec:
    _SOURCES[id(spec)] = (weakref.ref(spec), path)
    weakref.finalize(spec, _SOURCES.pop, id(spec), None)
    return spec


def load_spec(path: str | os.PathLike) -> Spec:
    """Read and validate the spec file at ``path``.

    Returns
    -------
    Spec
        The validated, frozen spec; it remembers ``path`` (:func:`source_of`).

    Raises
    ------
    SpecError
        The file is missing or unreadable, or a field is not valid; one line per field
        at fault, each naming the file and the field.
    """
    return _remember(schema.load_spec(Path(path)), Path(path))


def source_of(spec: Spec) -> Path | None:
    """The file ``spec`` was loaded from by :func:`load_spec`, or None."""
    entry = _SOURCES.get(id(spec))
    return entry[1] if entry is not None and entry[0]() is spec else None


def spec_of(spec: SpecLike) -> tuple[Spec, Path | None]:
    """The spec and its file: ``spec`` itself when it is one, else the file it names, loaded."""
    if isinstance(spec, Spec):
        return spec, source_of(spec)
    path = Path(spec)
    return load_spec(path), path


def with_solver(spec: Spec, **changes: float | int | None) -> Spec:
    """``spec`` with some fields of its ``solver`` section replaced (None: left alone),
    validated; the fields the spec file did not set stay unset, so the limits it
    applies are still marked as defaults. The result remembers the same file.

    Raises
    ------
    TunerError
        A value outside its field's range, naming the field (``solver.time_limit_s``).
    """
    given = {key: value for key, value in changes.items() if value is not None}
    if not given:
        return spec
    try:
        solver = Solver.model_validate({**spec.solver.model_dump(exclude_unset=True), **given})
    except ValidationError as error:
        raise SpecError(*(f"solver.{line}" for line in validation_messages(error, Solver))) from None
    changed = spec.model_copy(update={"solver": solver})
    source = source_of(spec)
    return _remember(changed, source) if source is not None else changed


def require_source(spec: Spec, path: Path | None, what: str) -> Path:
    """The spec's file, or :class:`TunerError` saying that ``what`` needs one."""
    if path is None:
        raise TunerError(f"spec: {what} needs the spec's file; load it with tuner.load_spec(path) or pass the path")
    return path

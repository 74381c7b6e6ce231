"""The one number codec of the results files: how a float is written and read back.

Every float a results file holds is written so that it reads back to the same double:

- YAML and JSON (:func:`document_number`): a finite float as itself (both print its
  shortest ``repr``, which reads back exactly), an infinity as the string ``"inf"`` or
  ``"-inf"`` (JSON has no infinity; YAML's ``.inf`` is not what a reader expects),
  NaN as ``"nan"``;
- CSV (:func:`cell_number`): the shortest ``repr`` text, ``inf`` / ``-inf`` spelled out,
  an empty cell for an absent value (``None`` or NaN).

Read back, :func:`read_number` takes what a document holds (a number, ``"inf"``,
``"-inf"`` or ``"nan"``) and :func:`read_cell` what a CSV cell holds, each giving the
float or ``None``; :func:`required_number` gives a document's float or raises the
reader's own error naming the field at fault (``where``) with what was expected and
what came.
"""

from __future__ import annotations

import math

from tuner.core.reader import quote

__all__ = ["document_number", "document_value", "cell_number", "read_number", "read_cell", "required_number"]

_SPELLED = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}


def document_number(value: float) -> float | str:
    """``value`` as a YAML or JSON document holds it: the float itself when finite (its
    shortest repr reads back to the same double), else ``"inf"``, ``"-inf"`` or ``"nan"``."""
    number = float(value)
    if math.isfinite(number):
        return number
    return "nan" if math.isnan(number) else ("inf" if number > 0 else "-inf")


def document_value(value: object) -> object:
    """``value`` with every float in it as :func:`document_number` writes it, through
    mappings, lists and tuples (a tuple becomes a list, as YAML and JSON read it back)."""
    if isinstance(value, float):
        return document_number(value)
    if isinstance(value, dict):
        return {key: document_value(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [document_value(item) for item in value]
    return value


def cell_number(value: float | None) -> str:
    """``value`` as a CSV cell holds it: the shortest text that reads back (``float(text)``)
    to exactly ``value``, ``inf`` / ``-inf`` spelled out; empty for ``None`` or NaN."""
    if value is None or math.isnan(value):
        return ""
    return repr(float(value))


def read_number(value: object) -> float | None:
    """A number of a YAML or JSON document as :func:`document_number` wrote it, as a float:
    an int or float (not a bool), or the string ``"inf"``, ``"-inf"`` or ``"nan"``; ``None``
    for anything else (other text, a mapping, an integer past the largest double)."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        try:
            return float(value)
        except OverflowError:
            return None
    if isinstance(value, str) and value in _SPELLED:
        return _SPELLED[value]
    return None


def read_cell(text: str) -> float | None:
    """A CSV cell as :func:`cell_number` wrote it (or a person typed it: ``float``'s
    syntax, surrounding blanks allowed), as a float; ``None`` for an empty cell or text
    that is not a number."""
    try:
        return float(text) if text.strip() else None
    except ValueError:
        return None


def required_number(
    value: object,
    where: str,
    error: type[Exception],
    expected: str = "a finite number",
    *,
    finite: bool = True,
    positive: bool = False,
) -> float:
    """``value`` read back as a float (:func:`read_number`), or ``error`` with the one-line
    message ``<where>: expected <expected>, got <value>``.

    Parameters
    ----------
    value
        What the file holds at ``where``.
    where
        The file and the field at fault, as the message names them (``gains.yaml: gains.kp1``).
    error
        The reader's error class (a :class:`tuner.core.errors.TunerError`).
    expected
        What the field must be, in words.
    finite, positive
        Refuse an infinity or NaN; refuse zero and negative numbers.
    """
    number = read_number(value)
    if number is None or math.isnan(number) or (finite and math.isinf(number)) or (positive and number <= 0):
        raise error(f"{where}: expected {expected}, got {quote(value)}")
    return number

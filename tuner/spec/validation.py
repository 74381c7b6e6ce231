"""Plausible ranges of the spec's numbers, and one-line messages of what fails them.

:func:`ranged` makes the type of a number with a plausible range, its unit and the
reason for the range; the spec model (:mod:`tuner.spec.schema`) declares every numeric field
with it, so the reason sits next to the field. :func:`field_reference` reads the ranges
back out of a model (for the spec reference of docs/spec.md), and
:func:`validation_messages` turns each of pydantic's errors into one line naming the
field (:func:`validation_message` the first alone), quoting at most
:data:`~tuner.core.reader.QUOTE_CHARS` characters of the value and, for a misspelled
key, suggesting the nearest valid one.
"""

from __future__ import annotations

import difflib
import math
import re
import types
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Annotated, Any, Union, get_args, get_origin

from pydantic import BaseModel, Field, ValidationError
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from tuner.core.reader import clean, quote

__all__ = [
    "Plausible",
    "FieldReference",
    "ranged",
    "plausible_of",
    "field_reference",
    "nearest",
    "MAX_MESSAGES",
    "validation_message",
    "validation_messages",
]


@dataclass(frozen=True)
class Plausible:
    """A plausible range: ``low`` to ``high`` in ``unit``, and why a tram engineer would expect it."""

    low: float
    high: float
    unit: str
    reason: str
    low_open: bool = False  # the range excludes ``low``
    integer: bool = False

    def contains(self, value: float) -> bool:
        """``value`` is finite and inside the range."""
        above = value > self.low if self.low_open else value >= self.low
        return math.isfinite(value) and above and value <= self.high

    def text(self) -> str:
        """The range as a message gives it: ``a number from 0.0001 to 0.1 s``."""
        low, high = (f"{int(v)}" if self.integer else f"{v:g}" for v in (self.low, self.high))
        kind = "an integer" if self.integer else "a number"
        unit = f" {self.unit}" if self.unit else ""
        if self.low_open:
            return f"{kind} above {low}, at most {high}{unit}"
        return f"{kind} from {low} to {high}{unit}"

    def refusal(self, field: str, value: object) -> str:
        """The one-line message for ``value`` outside the range at ``field``."""
        return f"{field}: expected {self.text()} ({self.reason}), got {quote(value)}"


def ranged(low: float, high: float, unit: str, reason: str, *, low_open: bool = False, integer: bool = False) -> Any:
    """The annotated type of a strict number in ``[low, high]`` (``(low, high]`` if ``low_open``).

    Strict: a quoted number, a boolean or (for a float) NaN or infinity is refused.
    The range, unit and reason travel twice: as a :class:`Plausible` in the
    annotation's metadata (read by :func:`plausible_of`, :func:`field_reference` and
    the messages) and in the JSON schema (``json_schema_extra``: ``unit``, ``range``,
    ``low_open``, ``reason``), so ``Spec.model_json_schema()`` carries them too.
    """
    plausible = Plausible(low, high, unit, reason, low_open, integer)
    extra = {"unit": unit, "range": [low, high], "low_open": low_open, "reason": reason}
    bounds: dict[str, float] = {"gt" if low_open else "ge": low, "le": high}
    if integer:
        field = Field(strict=True, json_schema_extra=extra, **bounds)  # type: ignore[call-overload]
        return Annotated[int, field, plausible]
    field = Field(strict=True, allow_inf_nan=False, json_schema_extra=extra, **bounds)  # type: ignore[call-overload]
    return Annotated[float, field, plausible]


# -- walking a model's annotations ----------------------------------------------------


def _strip(annotation: Any) -> tuple[Any, list[Any]]:
    """The annotation without ``Annotated`` and ``X | None`` wrappers, and the metadata met."""
    metadata: list[Any] = []
    while True:
        origin = get_origin(annotation)
        if origin is Annotated:
            annotation, *more = get_args(annotation)
            metadata.extend(more)
        elif origin in (Union, types.UnionType):
            members = [arg for arg in get_args(annotation) if arg is not type(None)]
            if len(members) != 1:
                return annotation, metadata
            annotation = members[0]
        else:
            return annotation, metadata


def _model(annotation: Any) -> type[BaseModel] | None:
    bare, _ = _strip(annotation)
    return bare if isinstance(bare, type) and issubclass(bare, BaseModel) else None


def _field(model: type[BaseModel], name: str) -> Any:
    info = model.model_fields[name]
    return Annotated[info.annotation, info, *info.metadata]


def _step(annotation: Any, part: object) -> Any | None:
    """The annotation one step along an error location, or None off the model."""
    model = _model(annotation)
    if model is not None:
        return _field(model, part) if isinstance(part, str) and part in model.model_fields else None
    bare, _ = _strip(annotation)
    origin, args = get_origin(bare), get_args(bare)
    if origin is list and args:
        return args[0]
    if origin is tuple and args:
        if len(args) == 2 and args[1] is Ellipsis:
            return args[0]
        return args[part] if isinstance(part, int) and part < len(args) else None
    if origin is dict and len(args) == 2:
        return args[1]
    return None


def plausible_of(annotation: Any) -> Plausible | None:
    """The :class:`Plausible` range of a number's annotation (or of a list's items)."""
    bare, metadata = _strip(annotation)
    for item in metadata:
        if isinstance(item, Plausible):
            return item
    for arg in get_args(bare):
        found = plausible_of(arg) if arg is not Ellipsis else None
        if found is not None:
            return found
    return None


@dataclass(frozen=True)
class FieldReference:
    """One row of the spec reference: a field, its range and reason, and its default."""

    path: str  # dotted, ``[]`` for the items of a list: ``track.curves[].radius_m``
    unit: str | None
    low: float | None
    high: float | None
    low_open: bool
    reason: str | None
    default: object  # ``None`` for an optional field, ``"required"`` when there is none
    description: str | None


def _default(info: FieldInfo) -> object:
    if info.default_factory is not None:
        return info.default_factory()  # type: ignore[call-arg]  # the spec's factories take no data
    if info.default is PydanticUndefined:
        return "required"
    value = info.default
    return value.model_dump(mode="json") if isinstance(value, BaseModel) else value


def field_reference(model: type[BaseModel], prefix: str = "") -> list[FieldReference]:
    """Every field of ``model`` and its sub-models, with the plausible range of each number.

    The rows the spec reference of docs/spec.md is generated from; sections are rows too
    (without a range), followed by their fields.
    """
    rows = []
    for name, info in model.model_fields.items():
        path = f"{prefix}.{name}" if prefix else name
        annotation = _field(model, name)
        plausible = plausible_of(annotation)
        rows.append(
            FieldReference(
                path,
                plausible.unit if plausible else None,
                plausible.low if plausible else None,
                plausible.high if plausible else None,
                plausible.low_open if plausible else False,
                plausible.reason if plausible else None,
                _default(info),
                info.description,
            )
        )
        inner = annotation
        suffix = ""
        while _model(inner) is None and (step := _step(inner, 0)) is not None and _model(step) is not None:
            inner, suffix = step, suffix + "[]"
        submodel = _model(inner)
        if submodel is not None:
            rows.extend(field_reference(submodel, path + suffix))
    return rows


# -- messages ---------------------------------------------------------------------------

MAX_MESSAGES = 20
"""Lines :func:`validation_messages` gives at most (and one saying how many more)."""

_RANGE_ERRORS = {"greater_than", "greater_than_equal", "less_than", "less_than_equal", "finite_number"}


def _format_location(location: tuple[object, ...]) -> str:
    text = ""
    for part in location:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += ("." if text else "") + clean(str(part), 40)
    return text


def _annotation_at(root: type[BaseModel], location: tuple[object, ...]) -> Any | None:
    annotation: Any = root
    for part in location:
        annotation = _step(annotation, part)
        if annotation is None:
            return None
    return annotation


def nearest(key: str, keys: list[str]) -> str | None:
    """The valid key ``key`` is most probably a misspelling of (case and spaces aside), if any."""
    folded = {candidate.lower(): candidate for candidate in keys}
    close = difflib.get_close_matches(key.strip().lower(), list(folded), n=1, cutoff=0.6)
    return folded[close[0]] if close else None


def _keys_at(root: type[BaseModel], location: tuple[object, ...]) -> list[str]:
    """The valid keys of the section at ``location`` (none off the model)."""
    parent = _model(_annotation_at(root, location) or type(None))
    return list(parent.model_fields) if parent is not None else []


def _unknown_key(root: type[BaseModel], location: tuple[object, ...], field: str) -> str:
    keys = _keys_at(root, location[:-1])
    close = nearest(str(location[-1]), keys)
    if close:
        return f"{field}: unknown key; did you mean {close}?"
    return f"{field}: unknown key; expected one of {', '.join(keys)}" if keys else f"{field}: unknown key"


def _error_message(root: type[BaseModel], item: Mapping[str, Any]) -> tuple[str, tuple[object, ...]]:
    """The one line of one pydantic error, and its location (the model's wrappers left out)."""
    location = tuple(
        part
        for part in item["loc"]
        if not (isinstance(part, str) and (part.startswith(("function-", "constrained-")) or part == "[key]"))
    )
    field = _format_location(location) or "spec"
    kind = item["type"]
    message = clean(item["msg"].removeprefix("Value error, "), 400)
    if kind == "extra_forbidden":
        return _unknown_key(root, location, field), location
    if kind == "missing":
        return f"{field}: missing required field", location
    if kind in _RANGE_ERRORS:
        annotation = _annotation_at(root, location)
        plausible = plausible_of(annotation) if annotation is not None else None
        if plausible is not None:
            return plausible.refusal(field, item.get("input")), location
    if kind.startswith("value_error") or "input" not in item:
        # a model's own validator names its sub-field first: "gains: ..." in controller
        named = re.match(r"^([A-Za-z_][\w.\[\]]*): ", message)
        if named and location:
            return f"{field}.{message}", location
        return (message if named else f"{field}: {message}"), location
    return f"{field}: {message[:1].lower()}{message[1:]}, got {quote(item['input'])}", location


def validation_messages(error: ValidationError, root: type[BaseModel]) -> list[str]:
    """One line per field at fault, in the order pydantic found them: the field, what
    was expected, and what came.

    A field pydantic reports more than once (each member of a union refusing it) gets
    its first line only, and a missing key that an unknown key beside it explains
    (``sample_tme_s`` for ``sample_time_s``) gets none: the unknown key's line names it.
    Past :data:`MAX_MESSAGES` lines, one more says how many fields were left out.

    Parameters
    ----------
    error
        What pydantic raised validating ``root``.
    root
        The model validated (the spec, or a section of it).
    """
    errors = error.errors(include_url=False)
    found = [(item["type"], *_error_message(root, item)) for item in errors]
    explained = {  # (section, key) of each missing key an unknown key's suggestion names
        (location[:-1], close)
        for kind, _, location in found
        if kind == "extra_forbidden" and (close := nearest(str(location[-1]), _keys_at(root, location[:-1])))
    }
    lines: list[str] = []
    seen: set[tuple[object, ...]] = set()
    for kind, line, location in found:
        if location in seen or (kind == "missing" and location and (location[:-1], location[-1]) in explained):
            continue
        seen.add(location)
        lines.append(line)
    if len(lines) > MAX_MESSAGES:
        hidden = len(lines) - MAX_MESSAGES
        lines = [*lines[:MAX_MESSAGES], f"{hidden} more field{'s' if hidden > 1 else ''} at fault, not shown"]
    return lines


def validation_message(error: ValidationError, root: type[BaseModel]) -> str:
    """One line naming the first field at fault (an unknown key first: it explains a
    missing one beside it), what was expected, and what came.

    Parameters
    ----------
    error
        What pydantic raised validating ``root``.
    root
        The model validated (the spec, or a section of it).
    """
    errors = error.errors(include_url=False)
    first = next((item for item in errors if item["type"] == "extra_forbidden"), errors[0])
    return _error_message(root, first)[0]

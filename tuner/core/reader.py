"""The one reader of user files: bytes -> text -> plain YAML data, or one error line.

Every file a user hands the tool (a spec, a ``gains.yaml``, a route CSV) comes in
through here. Nothing in such a file reaches a traceback: a file that is missing, too
large, not UTF-8, not YAML, nested too deep, or using YAML's aliases, anchors, tags or
repeated keys raises the caller's :class:`~tuner.core.errors.TunerError` subclass with a
message that names the file and the line. Messages quote at most
:data:`QUOTE_CHARS` characters of any value.

Plain YAML only: mappings, sequences and untagged scalars. Aliases are refused rather
than bounded, so an alias bomb is refused after reading its first alias, in time
proportional to the file's size.
"""

from __future__ import annotations

import math
import os
import re
import stat
from pathlib import Path

import yaml

from tuner.core.errors import TunerError

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_DEPTH",
    "MAX_NODES",
    "QUOTE_CHARS",
    "quote",
    "clean",
    "read_bytes",
    "decode_text",
    "read_text",
    "read_yaml",
]

MAX_FILE_BYTES = 1 << 20  # 1 MiB: a spec is about 3 kB, a gains.yaml with a 200-breakpoint schedule about 60 kB
MAX_DEPTH = 32  # nested mappings and lists; a spec nests 4 deep (track.curves[0].radius_m)
MAX_NODES = 200_000  # mappings, lists and scalars in one file
QUOTE_CHARS = 80  # characters of a value an error message quotes


_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml's parser when present


class _Loader(_SAFE_LOADER):  # type: ignore[misc,valid-type]  # a base chosen at import
    """PyYAML's safe loader (libyaml's parser when present), plus YAML 1.2's floats."""


# YAML 1.1 wants a dot in a float ("1.0e-4"); YAML 1.2 and every engineer write 1e-4.
# Registered after the integer resolver, so "10" stays an integer.
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)
_LOADER = _Loader
_STARTS = (yaml.MappingStartEvent, yaml.SequenceStartEvent)
_MERGE_TAG = "tag:yaml.org,2002:merge"
_PLAIN_TAGS = {f"tag:yaml.org,2002:{name}" for name in ("str", "int", "float", "bool", "null", "timestamp")}


def clean(text: str, limit: int = QUOTE_CHARS) -> str:
    """``text`` on one printable line of at most ``limit`` characters (escapes, then ``...``)."""
    if len(text) > 4 * limit:
        text = text[: 4 * limit]
    printable = "".join(char if char.isprintable() else char.encode("unicode_escape").decode("ascii") for char in text)
    return printable if len(printable) <= limit else printable[: limit - 3] + "..."


def quote(value: object, limit: int = QUOTE_CHARS) -> str:
    """``repr(value)`` cut to at most ``limit`` characters, safe for any value read from a file."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 256:
        try:
            return f"an integer of {len(str(abs(value)))} digits"
        except ValueError:  # past Python's limit on int-to-text conversion
            return f"an integer of about {int(value.bit_length() * math.log10(2)) + 1} digits"
    if isinstance(value, str):
        text = repr(value[: 4 * limit])
    elif isinstance(value, (dict, list, tuple, set)):
        kind = type(value).__name__
        text = f"a {kind} of {len(value)} items" if len(value) > 8 else _short_repr(value, limit)
    else:
        text = repr(value)
    return clean(text, limit)


def _short_repr(value: object, limit: int) -> str:
    try:
        text = repr(value)
    except ValueError:  # an integer too long for str() inside the container
        return f"a {type(value).__name__}"
    return text if len(text) <= 4 * limit else text[: 4 * limit]


def read_bytes(path: str | Path, what: str, error: type[TunerError] = TunerError) -> bytes:
    """The bytes of a regular file of at most :data:`MAX_FILE_BYTES`.

    Parameters
    ----------
    path
        The file.
    what
        What the file is, for the message ("spec file", "gains file").
    error
        The error class to raise.

    Raises
    ------
    TunerError
        (``error``) The file is missing, unreadable, not a regular file, or too large.
    """
    path = Path(path)
    name = clean(str(path), 200)
    try:
        status = os.stat(path)
        if not stat.S_ISREG(status.st_mode):
            raise error(f"{name}: cannot read {what} (not a regular file)")
        if status.st_size > MAX_FILE_BYTES:
            raise error(f"{name}: {what} of {status.st_size} bytes, more than the {MAX_FILE_BYTES} accepted")
        with open(path, "rb") as handle:
            data = handle.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise error(f"{name}: cannot read {what} ({exc.strerror or type(exc).__name__})") from None
    if len(data) > MAX_FILE_BYTES:
        raise error(f"{name}: {what} of more than the {MAX_FILE_BYTES} bytes accepted")
    return data


def _position(data: bytes, offset: int) -> str:
    line = data.count(b"\n", 0, offset) + 1
    column = offset - (data.rfind(b"\n", 0, offset) + 1) + 1
    return f"line {line}, column {column}"


def decode_text(data: bytes, path: str | Path, error: type[TunerError] = TunerError) -> str:
    """``data`` decoded as UTF-8 (one leading byte-order mark dropped).

    Raises
    ------
    TunerError
        (``error``) A byte sequence is not UTF-8, or a control character other than
        tab, line feed and carriage return appears; the message gives its byte offset,
        line and column.
    """
    name = clean(str(path), 200)
    body = data.removeprefix(b"\xef\xbb\xbf")
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError as exc:
        byte = body[exc.start]
        raise error(
            f"{name}: not UTF-8: byte 0x{byte:02x} at offset {exc.start + len(data) - len(body)} "
            f"({_position(body, exc.start)}); save the file as UTF-8"
        ) from None
    for index, char in enumerate(text):
        if (char < " " and char not in "\t\n\r") or char == "\x7f":
            offset = len(text[:index].encode("utf-8"))
            raise error(f"{name}: control character {char!r} at byte offset {offset} ({_position(body, offset)})")
    return text


def read_text(path: str | Path, what: str, error: type[TunerError] = TunerError) -> str:
    """:func:`read_bytes` then :func:`decode_text`: the text of a user file (for CSV too)."""
    return decode_text(read_bytes(path, what, error), path, error)


def _tag(tag: object) -> str:
    return clean(str(tag).replace("tag:yaml.org,2002:", "!!"), 40)


def _mark(node_or_event: object) -> str:
    mark = getattr(node_or_event, "start_mark", None)
    return f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "unknown position"


class _Position:
    """Where the event stream is in the document, as a field path (``track.curves[0]``)."""

    def __init__(self) -> None:
        self._stack: list[list] = []  # [is_mapping, expecting_key, key or index]

    def path(self) -> str:
        text = ""
        for is_mapping, _expecting, part in self._stack:
            if is_mapping:
                text += ("." if text else "") + clean(str(part), 40) if part is not None else ""
            else:
                text += f"[{part}]"
        return clean(text, QUOTE_CHARS)

    def scalar(self, value: str) -> None:
        top = self._stack[-1] if self._stack else None
        if top is not None and top[0] and top[1]:
            top[1], top[2] = False, value
        else:
            self._value_done()

    def start(self, is_mapping: bool) -> None:
        top = self._stack[-1] if self._stack else None
        if top is not None and top[0] and top[1]:
            top[1], top[2] = False, "?"  # a complex key; refused when the document is built
        self._stack.append([is_mapping, True, None] if is_mapping else [False, False, 0])

    def end(self) -> None:
        self._stack.pop()
        self._value_done()

    def _value_done(self) -> None:
        top = self._stack[-1] if self._stack else None
        if top is None:
            return
        if top[0]:
            top[1] = True
        else:
            top[2] += 1


def _screen(text: str, fail) -> None:
    """Walk the event stream once: refuse aliases, anchors, tags, depth and size past the limits."""
    loader = _LOADER(text)
    nodes = documents = 0
    position = _Position()

    def where(event) -> str:
        path = position.path()
        return f"{path}: {_mark(event)}" if path else _mark(event)

    try:
        while loader.check_event():
            event = loader.get_event()
            if isinstance(event, yaml.DocumentStartEvent):
                documents += 1
                if documents > 1:
                    fail(f"{_mark(event)}: a second YAML document; expected one")
            elif isinstance(event, yaml.AliasEvent):
                fail(f"{where(event)}: alias *{clean(str(event.anchor), 40)} not accepted; write the value out")
            elif isinstance(event, (yaml.ScalarEvent, *_STARTS)):
                nodes += 1
                if event.anchor is not None:
                    fail(f"{where(event)}: anchor &{clean(str(event.anchor), 40)} not accepted; plain YAML only")
                if event.tag is not None:
                    fail(f"{where(event)}: tag {_tag(event.tag)} not accepted; plain YAML only")
                if nodes > MAX_NODES:
                    fail(f"{where(event)}: more than {MAX_NODES} values in one file")
                if isinstance(event, _STARTS):
                    if len(position._stack) >= MAX_DEPTH:
                        fail(f"{where(event)}: nested more than {MAX_DEPTH} deep")
                    position.start(isinstance(event, yaml.MappingStartEvent))
                else:
                    position.scalar(event.value)
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                position.end()
    finally:
        loader.dispose()


def _join(path: str, key: object) -> str:
    part = clean(str(key), 40)
    return f"{path}.{part}" if path else part


def _build(node: yaml.Node, path: str, loader, fail) -> object:
    """Plain Python data of a composed node; depth is bounded by :func:`_screen`."""
    if isinstance(node, yaml.ScalarNode):
        if node.tag not in _PLAIN_TAGS:
            fail(f"{path or 'value'}: {_mark(node)}: tag {_tag(node.tag)} not accepted; plain YAML only")
        try:
            return loader.construct_object(node, deep=True)
        except (ValueError, OverflowError, yaml.YAMLError):  # 2024-02-30, an integer of 5000 digits
            fail(f"{path or 'value'}: {_mark(node)}: cannot read {quote(node.value)}")
    if isinstance(node, yaml.SequenceNode):
        return [_build(item, f"{path}[{index}]", loader, fail) for index, item in enumerate(node.value)]
    mapping: dict[object, object] = {}
    lines: dict[object, int] = {}
    for key_node, value_node in node.value:
        if not isinstance(key_node, yaml.ScalarNode):
            fail(f"{path or 'mapping'}: {_mark(key_node)}: a key must be a plain value, not a list or mapping")
        if key_node.tag == _MERGE_TAG:
            fail(f"{path or 'mapping'}: {_mark(key_node)}: merge key << not accepted; write the keys out")
        key = _build(key_node, path, loader, fail)
        where = _join(path, key)
        line = key_node.start_mark.line + 1
        if key in lines:
            fail(f"{where}: duplicate key at lines {lines[key]} and {line}; keep one")
        lines[key] = line
        mapping[key] = _build(value_node, where, loader, fail)
    return mapping


def read_yaml(path: str | Path, what: str, error: type[TunerError] = TunerError) -> object:
    """The plain data (dicts, lists, str, int, float, bool, None) of a one-document YAML file.

    Parameters
    ----------
    path
        The file.
    what
        What the file is, for the message ("spec file", "gains file").
    error
        The error class to raise; its message starts with the file's name.

    Raises
    ------
    TunerError
        (``error``) Anything :func:`read_text` refuses; YAML syntax (line and column);
        an alias, anchor, tag or merge key; nesting deeper than :data:`MAX_DEPTH`; more
        than :data:`MAX_NODES` values; a key repeated in one mapping (both lines named).
    """
    text = read_text(path, what, error)
    name = clean(str(path), 200)

    def fail(message: str):
        raise error(f"{name}: {message}")

    try:
        _screen(text, fail)
        loader = _LOADER(text)
        try:
            node = loader.get_single_node()
            return None if node is None else _build(node, "", loader, fail)
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        problem = clean(str(exc.problem or exc.context or "syntax error"))
        raise error(f"{name}: not valid YAML at {where}{problem}") from None
    except yaml.YAMLError as exc:
        raise error(f"{name}: not valid YAML ({clean(str(exc))})") from None

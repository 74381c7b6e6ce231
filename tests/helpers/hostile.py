"""Hostile files for the fuzz suite: hypothesis strategies that mutate the defaults.

:func:`hostile_files` starts from a parsed YAML document (``specs/t2000.yaml`` or
``results/t2000/gains.yaml``) and changes one to three things: a value (wrong type,
out of range, NaN, infinity, huge, tiny, a unit slip of 10^k), a key (deleted,
misspelled, unknown, repeated), the structure (nesting, anchors and aliases, tags) or
the bytes (non-UTF-8, control characters, truncation, a byte-order mark, CRLF, an
alias bomb, a second document, more than a megabyte). :func:`refused_specs` adds one
fault that no valid spec has. Each case carries the recipe that made it.
"""

from __future__ import annotations

import contextlib
import copy
import math
import re
from pathlib import Path

import yaml
from hypothesis import strategies as st

from tests.helpers import T2000_GAINS

ROOT = Path(__file__).resolve().parents[2]
SPEC_DATA = yaml.safe_load((ROOT / "specs" / "t2000.yaml").read_text(encoding="utf-8"))
GAINS_DATA = yaml.safe_load((T2000_GAINS).read_text(encoding="utf-8"))
MARK = "hostile-marker-7f3a"  # stands where raw YAML text is spliced in after dumping
DUPLICATE = "duplicate-marker-7f3a"  # a key renamed to its sibling's name after dumping


def _paths(data: object, prefix: tuple = ()) -> list[tuple]:
    """Every path (tuple of keys and indices) into ``data``, containers included."""
    found = [prefix] if prefix else []
    if isinstance(data, dict):
        for key, value in data.items():
            found += _paths(value, (*prefix, key))
    elif isinstance(data, list):
        for index, value in enumerate(data):
            found += _paths(value, (*prefix, index))
    return found


def _get(data: object, path: tuple) -> object:
    for part in path:
        data = data[part]
    return data


# fields the default spec leaves out, so hostile values reach them too
ABSENT_SPEC_FIELDS = [
    ("solver", "starts"),
    ("solver", "workers"),
    ("solver", "bound_restarts"),
    ("solver", "max_iter"),
    ("solver", "tolerance"),
    ("solver", "hessian"),
    ("solver", "seed"),
    ("robustness", "noise_seed"),
    ("robustness", "gated_specs"),
    ("specs", "step_duration_s"),
    ("operating", "schedule_smoothing"),
]
SPEC_PATHS = _paths(SPEC_DATA) + ABSENT_SPEC_FIELDS
GAINS_PATHS = [path for path in _paths(GAINS_DATA) if path[0] in ("gains", "schedule", "structure", "spec_name")]
GAINS_PATHS += [path for path in _paths(GAINS_DATA) if path[0] not in ("gains", "schedule")][:12]

SPECIAL_VALUES = [
    0,
    -1,
    -0.0,
    1e308,
    -1e308,
    5e-324,
    1e-308,
    10**30,
    10**400,
    math.nan,
    math.inf,
    -math.inf,
    True,
    False,
    None,
    "",
    "12",
    "yes",
    "0.01",
    "1e-3",
    [],
    {},
    [1, 2],
    {"a": 1},
    [[]],
    "F-PII",
    "series",
    "x */ #error injected /*",
    "../../etc",
    ".",
    "..",
    "a\nb",
    "\x1b[31mred",
    "\u202etxt",
    "é" * 300,
]
hostile_values = st.one_of(
    st.sampled_from(SPECIAL_VALUES),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**25), max_value=10**25),
    st.text(max_size=30),
    st.text(min_size=100, max_size=3000),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=60),
)
RAW_SNIPPETS = [
    "!!set {a, b}",
    "!!python/object/apply:os.system ['true']",
    "!!binary aGk=",
    "!!str 1",
    "!!float 1",
    "!!timestamp 2001-12-14",
    "!foo 1",
    "&anchor 1",
    "2024-02-30",
    "9" * 5000,
    "{<<: {a: 1}}",
    "[1, 2",
    "'unclosed",
    "@reserved",
    "*undefined",
]


@st.composite
def value_changes(draw, paths: list[tuple]) -> tuple:
    path = draw(st.sampled_from(paths))
    kind = draw(st.sampled_from(["set", "set", "set", "scale", "delete", "rename", "unknown", "nest", "raw", "dup"]))
    if kind == "set":
        return ("set", path, draw(hostile_values))
    if kind == "scale":
        return ("scale", path, 10.0 ** draw(st.integers(-12, 12)))
    if kind == "rename":
        return ("rename", path, draw(st.sampled_from(["typo", "case", "space"])))
    if kind == "unknown":
        return ("unknown", path, draw(st.text(min_size=1, max_size=40)))
    if kind == "nest":
        return ("nest", path, draw(st.sampled_from([31, 32, 33, 40, 1000, 20_000])), draw(st.booleans()))
    if kind == "raw":
        return ("raw", path, draw(st.sampled_from(RAW_SNIPPETS)))
    return (kind, path)


@st.composite
def byte_changes(draw) -> tuple:
    kind = draw(st.sampled_from(["bad_byte", "bad_byte", "control", "truncate", "bom", "crlf", "document", "bomb"]))
    where = draw(st.floats(0.0, 1.0))
    if kind == "bad_byte":
        bad = [b"\xe9", b"\xff", b"\x80", b"\xc3\x28", b"\xed\xa0\x80", b"\xc0\xaf", b"\xf4\x90\x80\x80"]
        return ("bad_byte", where, draw(st.sampled_from(bad)))
    if kind == "control":
        return ("control", where, draw(st.sampled_from(["\x00", "\x1b", "\x7f", "\x0c", "\x85", "\u2028"])))
    if kind in ("truncate", "bomb"):
        return (kind, where)
    return (kind,)


def _typo(key: str) -> str:
    return key[:1] + key[2:] if len(key) > 2 else key + "x"


def apply_value_change(data: dict, change: tuple) -> None:
    """Apply one value-level change in place (markers are spliced in after dumping)."""
    kind, path = change[0], change[1]
    parent = _get(data, path[:-1]) if path else data
    last = path[-1] if path else None
    if isinstance(parent, dict) and last not in parent and kind in ("set", "raw", "nest"):
        for index, part in enumerate(path[:-1]):  # an absent field: make its section
            node = _get(data, path[:index])
            if not isinstance(node.get(part), dict):
                node[part] = {}
        parent = _get(data, path[:-1])
    if kind == "set":
        parent[last] = copy.deepcopy(change[2])
    elif kind == "scale":
        old = parent[last] if last in parent or isinstance(parent, list) else None
        if isinstance(old, (int, float)) and not isinstance(old, bool):
            parent[last] = old * change[2]
        elif isinstance(old, list) and old and all(isinstance(item, (int, float)) for item in old):
            parent[last] = [item * change[2] for item in old]
    elif kind == "delete":
        del parent[last]
    elif kind == "rename" and isinstance(parent, dict):
        key = str(last)
        new = {"typo": _typo(key), "case": key.upper(), "space": key + " "}[change[2]]
        parent[new] = parent.pop(last)
    elif kind == "unknown":
        target = _get(data, path)
        (target if isinstance(target, dict) else parent if isinstance(parent, dict) else data)[change[2]] = 1
    elif kind == "nest":
        parent[last] = f"{MARK}nest{change[2]}{'flow' if change[3] else 'block'}"
    elif kind == "raw":
        parent[last] = f"{MARK}raw{RAW_SNIPPETS.index(change[2])}"
    elif kind == "dup":
        mapping = _get(data, path) if isinstance(_get(data, path), dict) else parent
        if isinstance(mapping, dict) and mapping:
            mapping[DUPLICATE] = next(iter(mapping.values()))


def _indent(line: str) -> int:
    """Columns before a line's key, counting a list item's ``- `` as indentation."""
    return len(re.match(r"^((?: *- )* *)", line).group(1))


def _splice(text: str) -> str:
    """Put the raw YAML the markers stand for into the dumped text."""
    lines = text.split("\n")
    for index, line in enumerate(lines):
        nest = re.search(rf"{MARK}nest(\d+)(flow|block)", line)
        if nest:
            depth = int(nest.group(1))
            if nest.group(2) == "flow":
                lines[index] = line.replace(nest.group(0), "[" * depth + "1" + "]" * depth)
            else:
                column = _indent(line)
                block = "".join("\n" + " " * (column + 2 * level) + "-" for level in range(1, depth + 1))
                lines[index] = line.replace(nest.group(0), block)
        raw = re.search(rf"{MARK}raw(\d+)", line)
        if raw:
            lines[index] = line.replace(raw.group(0), RAW_SNIPPETS[int(raw.group(1))])
        if f"{DUPLICATE}:" in line:
            column = _indent(line)
            for above in reversed(lines[:index]):  # the nearest sibling key of the same mapping
                if above.strip() and _indent(above) < column:
                    break
                key = re.match(r"^(?: *- )* *([A-Za-z_]\w*):", above)
                if key and _indent(above) == column:
                    lines[index] = line.replace(DUPLICATE, key.group(1), 1)
                    break
    return "\n".join(lines)


def apply_byte_change(content: bytes, change: tuple) -> bytes:
    kind = change[0]
    if kind in ("bad_byte", "control"):
        offset = int(change[1] * len(content))
        inserted = change[2] if kind == "bad_byte" else change[2].encode("utf-8")
        return content[:offset] + inserted + content[offset:]
    if kind == "truncate":
        return content[: int(change[1] * len(content))]
    if kind == "bom":
        return b"\xef\xbb\xbf" + content
    if kind == "crlf":
        return content.replace(b"\n", b"\r\n")
    if kind == "document":
        return content + b"---\nname: second\n"
    if kind == "bomb":  # the billion laughs, 10^9 strings through nine levels of aliases
        lines = [b'lol0: &lol0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
        lines += [f"lol{n}: &lol{n} [{', '.join([f'*lol{n - 1}'] * 10)}]".encode() for n in range(1, 10)]
        offset = content.find(b"\n", int(change[1] * len(content))) + 1
        return content[:offset] + b"\n".join(lines) + b"\n" + content[offset:]
    return content


def _changed(draw, base: dict, paths: list[tuple], fewest: int, most: int) -> tuple[dict, list[tuple]]:
    """A copy of ``base`` with ``fewest`` to ``most`` value changes, and those that applied."""
    data = copy.deepcopy(base)
    recipe = []
    for _ in range(draw(st.integers(fewest, most))):
        change = draw(value_changes(paths))
        with contextlib.suppress(KeyError, IndexError, TypeError):
            apply_value_change(data, change)
            recipe.append(change)
    return data, recipe


@st.composite
def hostile_files(draw, base: dict, paths: list[tuple], oversize: bool = True) -> tuple[bytes, tuple]:
    """The bytes of a mutated file and the recipe that made it (shown when a case fails)."""
    data, recipe = _changed(draw, base, paths, 1, 3)
    text = _splice(yaml.safe_dump(data, sort_keys=False, allow_unicode=draw(st.booleans())))
    content = text.encode("utf-8", errors="surrogatepass")
    if draw(st.integers(0, 3)) == 0:
        change = draw(byte_changes())
        content = apply_byte_change(content, change)
        recipe.append(change)
    if oversize and draw(st.integers(0, 40)) == 0:
        content += b"#" * (1 << 20) + b"\n"
        recipe.append(("oversize",))
    return content, tuple(recipe)


FAULTS = {
    # a value no range takes, set in a section the spec may or may not have
    "nan-tolerance": ("solver", "tolerance", math.nan),
    "quoted-starts": ("solver", "starts", "12"),
    "negative-seed": ("solver", "seed", -1),
    "tiny-sample-time": ("controller", "sample_time_s", 1e-308),
    "long-settle": ("track", "settle_s", 1e7),
    "fine-schedule": ("operating", "schedule_step_kmh", 1e-6),
    "huge-gain": ("controller", "gains", {"kp1": 1e308}),
}


@st.composite
def refused_specs(draw) -> tuple[bytes, tuple]:
    """Specs that must be refused on reading: each holds, on top of other changes, one
    fault no valid spec has (a bad byte, deep nesting, an alias bomb, a tag, a repeated
    key, a value no range takes)."""
    data, recipe = _changed(draw, SPEC_DATA, SPEC_PATHS, 0, 2)
    fault = draw(st.sampled_from(["bad_byte", "bomb", "nest", "tag", "dup", *FAULTS]))
    if fault in FAULTS:
        section, key, value = FAULTS[fault]
        if not isinstance(data.get(section), dict):
            data[section] = {}
        data[section][key] = value
    elif fault == "nest":
        depth, style = draw(st.sampled_from([33, 1000, 50_000])), draw(st.sampled_from(["flow", "block"]))
        data["name"] = f"{MARK}nest{depth}{style}"
    elif fault == "tag":
        data["name"] = f"{MARK}raw0"  # !!set
    elif fault == "dup":
        data[DUPLICATE] = 1
    content = _splice(yaml.safe_dump(data, sort_keys=False)).encode("utf-8")
    if fault == "bad_byte":
        content = apply_byte_change(content, ("bad_byte", draw(st.floats(0, 1)), b"\xe9"))
    elif fault == "bomb":
        content = apply_byte_change(content, ("bomb", draw(st.floats(0, 1))))
    return content, (*recipe, ("fault", fault))

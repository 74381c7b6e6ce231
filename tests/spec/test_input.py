"""Hostile input, one class at a time: every user file is read by one
reader that answers exit 2 with one line naming the file and the field, never a
traceback; every numeric spec field has a plausible range with its reason; a work
budget is checked before any work starts.

Each case runs ``tuner.cli.app.main`` in this process (``conftest.run_main``) on files
under ``tmp_path``; ``test_spec_cli.py`` runs the same contract through a subprocess.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import pytest
import yaml

from tests.helpers import T2000_GAINS, refused, run_main
from tuner.cli import app as cli
from tuner.core import reader
from tuner.core.errors import SpecError
from tuner.core.reader import MAX_DEPTH, MAX_FILE_BYTES, read_yaml
from tuner.spec.budget import MAX_BREAKPOINTS, MAX_RUN_SAMPLES
from tuner.spec.schema import Spec, load_spec, spec_reference

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SPEC = ROOT / "specs" / "t2000.yaml"
COMMITTED_GAINS = T2000_GAINS  # frozen (tests/data/README.md)
DEFAULT_TEXT = DEFAULT_SPEC.read_text(encoding="utf-8")


def write(tmp_path: Path, content: str | bytes, name: str = "spec.yaml") -> Path:
    path = tmp_path / name
    path.write_bytes(content.encode("utf-8") if isinstance(content, str) else content)
    return path


def edited(old: str, new: str) -> str:
    """The default spec's text with one exact line edited."""
    assert old in DEFAULT_TEXT, old
    return DEFAULT_TEXT.replace(old, new, 1)


def lag_within(text: str, sample_time_s: float) -> str:
    """``text`` with the box's lag of the measured beta within one period of
    ``sample_time_s`` (robustness.beta_delay_s may not exceed it)."""
    old = "  beta_delay_s: [0.0, 0.01]"
    assert old in text, old
    return text.replace(old, f"  beta_delay_s: [0.0, {sample_time_s:g}]")


def refused_spec(tmp_path: Path, content: str | bytes, *fields: str) -> str:
    path = write(tmp_path, content)
    before = sorted(tmp_path.rglob("*"))
    line = refused(["analyze", str(path)], str(path), *fields)
    assert sorted(tmp_path.rglob("*")) == before  # nothing written
    return line


# -- the reader: bytes, YAML, structure ---------------------------------------------------


def test_non_utf8_byte_names_file_offset_and_line(tmp_path):
    # one Latin-1 e-acute (0xE9) in the second line's comment
    content = DEFAULT_TEXT.replace("# Source", "# Sourc\xe9", 1).encode("latin-1", errors="replace")
    offset = content.index(b"\xe9")
    line = refused_spec(tmp_path, content, "not UTF-8", "0xe9", f"offset {offset}", "line 2")
    assert "UnicodeDecodeError" not in line


def test_control_character_is_refused_with_its_position(tmp_path):
    refused_spec(tmp_path, edited("name: t2000", "name: t20\x0000"), "control character", "line 3")


def test_byte_order_mark_is_accepted(tmp_path):
    path = write(tmp_path, b"\xef\xbb\xbf" + DEFAULT_TEXT.encode("utf-8"))
    assert load_spec(path).name == "t2000"


@pytest.mark.parametrize("depth", [MAX_DEPTH + 1, 1000, 100_000])
def test_flow_nesting_past_the_limit_is_refused_without_recursion_error(tmp_path, depth):
    # a `name:` nested 1,000 lists deep must not reach a RecursionError
    refused_spec(tmp_path, edited("name: t2000", "name: " + "[" * depth + "]" * depth), "line 3")


def test_block_nesting_past_the_limit_is_refused(tmp_path):
    nested = "".join("  " * level + "-\n" for level in range(1, MAX_DEPTH + 8))
    refused_spec(tmp_path, edited("name: t2000", "name:\n" + nested), f"nested more than {MAX_DEPTH} deep")


def test_nesting_at_the_limit_is_read(tmp_path):
    depth = MAX_DEPTH - 1  # the document's own mapping is one level
    path = write(tmp_path, "a: " + "[" * depth + "1" + "]" * depth + "\n")
    value = read_yaml(path, "test file")["a"]
    for _ in range(depth):
        (value,) = value
    assert value == 1


def billion_laughs(levels: int = 9) -> str:
    """The classic alias bomb: 10 ** levels copies of one string through 10-way aliases."""
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for level in range(1, levels + 1):
        lines.append(f"a{level}: &a{level} [" + ", ".join([f"*a{level - 1}"] * 10) + "]")
    return "\n".join(lines) + "\n"


def test_alias_bomb_is_refused_at_its_first_anchor(tmp_path):
    text = edited("name: t2000", "name: t2000\n" + billion_laughs())
    line = refused_spec(tmp_path, text, "anchor &a0 not accepted", "line 4")
    assert len(line) < 300  # the message never prints the expansion


@pytest.mark.parametrize(
    ("old", "new", "named"),
    [
        ("  lever_m: 0.78", "  lever_m: &lever 0.78", "anchor &lever"),
        ("  gauge_m: 1.0", "  gauge_m: *lever", "alias *lever"),
        ("name: t2000", "name: !!set {t2000}", "tag !!set"),
        ("name: t2000", "name: !!python/object:os.system ls", "tag !!python/object:os.system"),
        ("name: t2000", "name: !!binary dDIwMDA=", "tag !!binary"),
        ("  lever_m: 0.78", "  lever_m: !!float 0.78", "tag !!float"),
        ("  lever_m: 0.78", "  lever_m: !metres 0.78", "tag !metres"),
        ("vehicle:\n", "vehicle:\n  <<: {gauge_m: 1.0}\n", "merge key"),
        ("name: t2000", "? [name]\n: t2000", "a key must be a plain value"),
    ],
    ids=["anchor", "alias", "set", "python-object", "binary", "explicit-float", "local-tag", "merge", "complex-key"],
)
def test_aliases_anchors_tags_and_merges_are_refused(tmp_path, old, new, named):
    refused_spec(tmp_path, edited(old, new), named)


def test_duplicate_key_names_the_key_and_both_lines(tmp_path):
    # `lever_m: 0.78` then `lever_m: 99` must not be taken as 99
    text = edited("  lever_m: 0.78           # L, section 4", "  lever_m: 0.78\n  lever_m: 99")
    lines = text.splitlines()
    first, second = (index + 1 for index, line in enumerate(lines) if line.startswith("  lever_m:"))
    refused_spec(tmp_path, text, "vehicle.lever_m", "duplicate key", f"lines {first} and {second}")


def test_duplicate_top_level_section_is_refused(tmp_path):
    refused_spec(tmp_path, DEFAULT_TEXT + "objective: noise_gain\n", "objective: duplicate key")


@pytest.mark.parametrize(
    ("text", "position"),
    [
        ("name: [t2000\nvehicle: {wheelbase_m: 6.5\n", "line 2, column 8"),
        ("name: t2000\n  vehicle: 1\n", "line 2, column 10"),
        ("name: 't2000\n", "line 2, column 1"),
    ],
    ids=["unclosed-flow", "bad-indent", "unclosed-quote"],
)
def test_yaml_syntax_error_gives_line_and_column(tmp_path, text, position):
    refused_spec(tmp_path, text, "not valid YAML at", position)


def test_second_document_is_refused(tmp_path):
    refused_spec(tmp_path, DEFAULT_TEXT + "---\nname: other\n", "a second YAML document")


def test_oversize_file_is_refused_before_reading(tmp_path):
    refused_spec(tmp_path, DEFAULT_TEXT + "#" * MAX_FILE_BYTES + "\n", f"more than the {MAX_FILE_BYTES}")


def test_directory_as_spec_is_refused(tmp_path):
    (tmp_path / "spec.yaml").mkdir()
    refused(["analyze", str(tmp_path / "spec.yaml")], "not a regular file")


def test_long_value_is_quoted_to_80_characters(tmp_path):
    line = refused_spec(tmp_path, edited("  structure: F-PII", "  structure: " + "F" * 100_000), "controller.structure")
    quoted = re.search(r"got ('F+\.\.\.)", line).group(1)
    assert len(quoted) <= reader.QUOTE_CHARS


def test_newline_in_a_key_stays_on_one_line(tmp_path):
    line = refused_spec(tmp_path, DEFAULT_TEXT + '"colour\\nred": 1\n', "unknown key")
    assert "colour\\nred" in line


def test_huge_integer_is_quoted_not_printed(tmp_path):
    # 5000 digits is past Python's int-to-text limit; 2000 digits is not, but is past any range
    refused_spec(tmp_path, edited("  delay_samples: 1", "  delay_samples: " + "9" * 5000), "delay_samples")
    line = refused_spec(tmp_path, edited("  delay_samples: 1", "  delay_samples: " + "9" * 2000), "delay_samples")
    assert "an integer of 2000 digits" in line


def test_yaml_12_exponent_floats_are_numbers(tmp_path):
    # YAML 1.1 reads 1e-2 as a string; the reader takes YAML 1.2's float syntax
    spec = load_spec(write(tmp_path, edited("  sample_time_s: 0.01", "  sample_time_s: 1e-2")))
    assert spec.controller.sample_time_s == 0.01
    numbers = read_yaml(write(tmp_path, "a: 10\nb: 1_000\nc: 2.5E+3\n", "n.yaml"), "test")
    assert numbers == {"a": 10, "b": 1000, "c": 2500}


def test_text_helper_reads_csv_bytes_with_the_same_rules(tmp_path):
    path = write(tmp_path, "radius_m,angle_deg\r\n20,37\r\n", "route.csv")
    assert reader.read_text(path, "route file").splitlines() == ["radius_m,angle_deg", "20,37"]
    with pytest.raises(SpecError, match=r"route\.csv: not UTF-8: byte 0xff at offset 3 \(line 1, column 4\)"):
        reader.decode_text(b"abc\xff", tmp_path / "route.csv", SpecError)


# -- strict types and key names ----------------------------------------------------------


@pytest.mark.parametrize(
    ("solver", "field"),
    [
        ("{starts: '12'}", "solver.starts"),
        ("{bound_restarts: 'yes'}", "solver.bound_restarts"),
        ("{workers: 2.0}", "solver.workers"),
        ("{max_iter: true}", "solver.max_iter"),
        ("{tolerance: '1e-6'}", "solver.tolerance"),
    ],
)
def test_strict_types(tmp_path, solver, field):
    refused_spec(tmp_path, edited("objective: lateral_peak", f"objective: lateral_peak\nsolver: {solver}"), field)


def test_quoted_delay_and_boolean_lever_are_refused(tmp_path):
    refused_spec(tmp_path, edited("  delay_samples: 1", "  delay_samples: '1'"), "controller.delay_samples")
    refused_spec(tmp_path, edited("  lever_m: 0.78", "  lever_m: yes"), "vehicle.lever_m")


def test_misspelled_key_suggests_the_nearest(tmp_path):
    line = refused_spec(tmp_path, edited("  sample_time_s: 0.01", "  sample_tme_s: 0.01"), "controller.sample_tme_s")
    assert line.endswith("controller.sample_tme_s: unknown key; did you mean sample_time_s?")


def test_key_in_capitals_or_with_a_space_gets_its_spelling(tmp_path):
    line = refused_spec(tmp_path, edited("  lead_s: 1.0", "  LEAD_S: 1.0"), "track.LEAD_S")
    assert line.endswith("unknown key; did you mean lead_s?")


def test_unknown_key_far_from_any_lists_the_valid_ones(tmp_path):
    line = refused_spec(tmp_path, edited("  lever_m: 0.78", "  lever_m: 0.78\n  zzz: 1"), "vehicle.zzz: unknown key")
    assert "expected one of wheelbase_m, sensor_offset_m, lever_m, gauge_m" in line


# -- plausible ranges ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("old", "new", "field", "reason"),
    [
        ("  time_constant_s: 0.023", "  time_constant_s: 40", "actuator.time_constant_s", "probably ms"),
        ("  sample_time_s: 0.01", "  sample_time_s: 1e-308", "controller.sample_time_s", "10 Hz to 10 kHz"),
        ("  sample_time_s: 0.01", "  sample_time_s: 10", "controller.sample_time_s", "probably ms"),
        ("  settle_s: 8.0", "  settle_s: 1e7", "track.settle_s", "a minute"),
        ("  schedule_step_kmh: 2", "  schedule_step_kmh: 1e-6", "operating.schedule_step_kmh", "apart"),
        ("kp1: 0.38", "kp1: 1e308", "controller.gains.kp1", "six decades"),
        ("kp1: 0.38", "kp1: .inf", "controller.gains.kp1", "six decades"),
        ("tau_f_s: 3.0}", "tau_f_s: 1e5}", "controller.gains.tau_f_s", "feed-forward filter"),
        ("  speeds_kmh: [6, 12, 18]", "  speeds_kmh: [6, 12, 180]", "operating.speeds_kmh[2]", "80 km/h"),
        ("{radius_m: 20, angle_deg: 37}", "{radius_m: 5, angle_deg: 37}", "track.curves[0].radius_m", "15 m"),
        ("  kp1: [0.001, 1000]", "  kp1: [1e-9, 1000]", "bounds.kp1[0]", "six decades"),
        ("  sensor_noise_mm: 0.2", "  sensor_noise_mm: .nan", "robustness.sensor_noise_mm", "noise"),
    ],
)
def test_value_outside_its_plausible_range_is_refused_with_the_reason(tmp_path, old, new, field, reason):
    refused_spec(tmp_path, edited(old, new), field, reason)


def test_negative_seed_and_noise_objective_without_its_figure(tmp_path):
    with_seed = DEFAULT_TEXT.replace("objective: lateral_peak", "objective: lateral_peak\nsolver: {seed: -1}")
    refused_spec(tmp_path, with_seed, "solver.seed", "non-negative")
    no_figure = edited("objective: lateral_peak", "objective: noise_gain")
    no_figure = no_figure.replace("  lateral_target_mm: 5.5", "").replace("  max_noise_gain: 20", "")
    refused_spec(tmp_path, no_figure, "objective: noise_gain needs specs.lateral_target_mm")


def test_target_above_allowance_and_unsafe_names(tmp_path):
    refused_spec(tmp_path, edited("  lateral_target_mm: 5.5", "  lateral_target_mm: 9"), "specs.lateral_target_mm")
    for name in (".", "..", ".hidden", "a/b", "x" * 65):
        refused_spec(tmp_path, edited("name: t2000", f"name: '{name}'"), "name:")


def _numeric_leaves(data: object, path: str = "") -> list[str]:
    """Reference paths (``[]`` for list items, dict-valued gains and bounds by section) of
    every number in ``data``."""
    if isinstance(data, dict):
        leaves = []
        for key, value in data.items():
            where = f"{path}.{key}" if path else str(key)
            leaves += _numeric_leaves(value, path if path in ("controller.gains", "bounds") else where)
        return leaves
    if isinstance(data, list):
        items = [_numeric_leaves(item, f"{path}[]" if isinstance(item, dict) else path) for item in data]
        return [leaf for item in items for leaf in item]
    return [path] if isinstance(data, (int, float)) and not isinstance(data, bool) else []


def test_every_numeric_field_has_a_range_unit_and_reason():
    reference = {row.path: row for row in spec_reference()}
    full = yaml.safe_load(DEFAULT_TEXT)
    full["solver"] = Spec.model_fields["solver"].default.model_dump(mode="json")
    numbers = set(_numeric_leaves(full))
    assert {"controller.sample_time_s", "track.curves[].radius_m", "bounds", "solver.seed"} <= numbers
    for path in numbers:
        row = reference[path]
        assert row.low is not None and row.high is not None and row.low < row.high, path
        assert row.reason and row.unit is not None, path
    # the default spec sits inside every range it sets (it loads); the actuator example of docs/spec.md
    tau = reference["actuator.time_constant_s"]
    assert (tau.low, tau.high, tau.unit) == (0.001, 1.0, "s") and "probably ms" in tau.reason
    assert reference["track.settle_s"].default == 8.0 and reference["vehicle.wheelbase_m"].default == "required"


def test_one_step_past_each_scalar_range_is_refused_naming_the_field():
    # every `section.key` number: the default spec with that one value just past its high end
    checked = 0
    for row in spec_reference():
        if row.low is None or row.path.count(".") != 1 or row.path.startswith("controller.gains"):
            continue
        if isinstance(row.default, list):
            continue  # list-valued: its items are checked by index in the cases above
        section, key = row.path.split(".")
        data = yaml.safe_load(DEFAULT_TEXT)
        data.setdefault(section, {})[key] = row.high + 1 if isinstance(row.high, int) else row.high * (1 + 1e-9)
        if key == "speeds_kmh":
            data[section][key] = [data[section][key]]
        with pytest.raises(ValueError, match=re.escape(row.path)):
            Spec.model_validate(data)
        checked += 1
    assert checked >= 30  # the scalar numbers of spec_reference(): 32 today


# -- the work budget ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("old", "new", "field", "count"),
    [
        # 31 s runs (6 km/h x 0.9 on R = 129 m) at 0.1 ms: 3.1e5 periods
        ("  sample_time_s: 0.01", "  sample_time_s: 0.0001", "controller.sample_time_s", f"{MAX_RUN_SAMPLES}"),
        # 9 km x 170 deg at 0.5 km/h: 6e4 s, too long at any sample time; the curve is named
        (
            "    - {radius_m: 129, angle_deg: 11}",
            "    - {radius_m: 9000, angle_deg: 170}",
            "track.curves[2]",
            f"{MAX_RUN_SAMPLES}",
        ),
        # 0.1 km/h steps over 6 to 18 km/h: 124 breakpoints pass; over 0.5 to 100, 999 do not
        ("  schedule_step_kmh: 2", "  schedule_step_kmh: 0.1", None, None),
    ],
)
def test_work_budget_names_the_field_that_sets_it(tmp_path, old, new, field, count):
    text = edited(old, new)
    if field is None:  # the breakpoint case: widen the speeds too
        assert load_spec(write(tmp_path, text)).operating.schedule_step_kmh == 0.1
        text = text.replace("  speeds_kmh: [6, 12, 18]", "  speeds_kmh: [6, 12, 18, 60]")
        field, count = "operating.schedule_step_kmh", f"{MAX_BREAKPOINTS}"
    if "sample_time_s" in new:
        text = lag_within(text, 0.0001)
    if "9000" in new:
        text = text.replace("  speeds_kmh: [6, 12, 18]", "  speeds_kmh: [0.5, 6]")
        # and no speed-change runs: t2000's run from 12 and 18 km/h, outside [0.5, 6]
        text, removed = re.subn(r"^  speed_changes:\n(?:    .*\n)*", "", text, flags=re.MULTILINE)
        assert removed == 1
    refused_spec(tmp_path, text, f"{field}:", count)


def test_grid_point_budget_names_the_longer_list(tmp_path):
    speeds = ", ".join(str(6 + 0.5 * index) for index in range(50))
    curves = "".join(f"    - {{radius_m: {20 + index}, angle_deg: 10}}\n" for index in range(9))
    text = edited("  speeds_kmh: [6, 12, 18]", f"  speeds_kmh: [{speeds}]")
    text = text.replace("    - {radius_m: 20, angle_deg: 37}\n", curves)
    # 50 speeds x 11 curves = 550 grid points, past MAX_GRID_POINTS (400)
    refused_spec(tmp_path, text, "operating.speeds_kmh:", "grid points")


def test_tune_refuses_before_any_solving(tmp_path, monkeypatch):
    import tuner.api.tuning

    def solving(*_arguments, **_options):
        raise AssertionError("the solver was reached")

    monkeypatch.setattr(tuner.api.tuning, "design_tune", solving)
    monkeypatch.chdir(tmp_path)
    cases = [
        ("  sample_time_s: 0.01", "  sample_time_s: 1e-308", "controller.sample_time_s"),
        ("  settle_s: 8.0", "  settle_s: 1e7", "track.settle_s"),
        ("  schedule_step_kmh: 2", "  schedule_step_kmh: 1e-6", "operating.schedule_step_kmh"),
        ("  sample_time_s: 0.01", "  sample_time_s: 0.0001", "controller.sample_time_s"),
    ]
    for old, new, field in cases:
        text = lag_within(edited(old, new), 0.0001) if new == "  sample_time_s: 0.0001" else edited(old, new)
        path = write(tmp_path, text)
        refused(["tune", str(path), "-o", str(tmp_path / "out")], field)
        assert sorted(path.name for path in tmp_path.iterdir()) == ["spec.yaml"]


# -- the CLI -------------------------------------------------------------------------------


def test_usage_error_is_one_line():
    line = refused(["analyze"], "the following arguments are required: spec", "--help")
    assert "usage:" not in line


def test_programming_error_is_not_swallowed(tmp_path, monkeypatch):
    import tuner.api.analysis

    def broken(*_arguments, **_options):
        raise ZeroDivisionError("a bug, not bad input")

    monkeypatch.setattr(tuner.api.analysis, "evaluate", broken)  # the evaluator analyze calls
    with pytest.raises(ZeroDivisionError):
        run_main("analyze", str(DEFAULT_SPEC))


def test_error_line_survives_a_narrow_terminal_encoding(monkeypatch):
    buffer = io.BytesIO()
    stream = io.TextIOWrapper(buffer, encoding="ascii")
    monkeypatch.setattr("sys.stderr", stream)
    cli._print_error("spec.yaml: name: got '\ud800 caf\xe9\nsecond line'")
    stream.flush()
    text = buffer.getvalue().decode("ascii")
    assert text.count("\n") == 1 and text.startswith("tuner: error: spec.yaml: name:")

"""The exported controller is the designed one, and a controller a vehicle can run.

Two references. Without limits, the design model itself, ``tuner.model.loop.LoopModel.step``
(the discrete closed loop the tuner optimises and the figures evaluate): each period the
test puts into the model's plant states the wheelset angle ``theta`` and the lateral
integral that make the model's sampled ``y`` the test's sequence, runs one step, keeps the
controller's and the delay's states, and records the stroke the model applies
(``out[1]``). The compiled ``tuner_step``, the structured-text block and the Python
reference :class:`tuner.results.controller_reference.ReferenceController` (docs/model.md,
the exported controller) get the same ``y`` (the model's own ``out[0]``), ``beta``,
``theta`` and a speed that sweeps below, across and above the breakpoints; the stroke
sequences must agree to 1e-12 m at every sample, for every structure x topology x
discretisation and for delays 0, 1 and 3, and the ``float`` build stays within its stated
error. With limits, the reference is ``ReferenceController``, and C and ST equal it to
1e-12. The behaviour itself is pinned to closed forms: a speed step at a constant error
moves the stroke by the integration of the error only, 2 s of a 1 mm error stays inside
the limits and the command leaves the limit the period the error reverses (a planted
controller without anti-windup does not), and an unverified header stops the compiler.
"""

from __future__ import annotations

import itertools
import json
import re
import shutil
import subprocess
import types
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.helpers import DATA, record_passed_check
from tuner.cli.export import run_export
from tuner.core.errors import GainsError
from tuner.model.loop import loop_model
from tuner.results.controller_code import FLOAT_ERROR_RELATIVE
from tuner.results.controller_reference import ReferenceController
from tuner.results.export import controller_design
from tuner.results.gains import GainsRecord
from tuner.results.interpolation import interpolate
from tuner.results.schedule_files import safe_text
from tuner.spec.schema import GAIN_KEYS, Controller, Discretization, Feedforward, Structure, Topology

COMPILER = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
STRICT = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wconversion", "-Wdouble-promotion")
needs_cc = pytest.mark.skipif(COMPILER is None, reason="no C compiler on this machine")

# a synthetic schedule (values made up for the test, not tuned), breakpoints in km/h
SPEEDS_KMH = (5.0, 12.5, 18.0, 30.0)
GAINS = {
    "kp1": (2.4, 3.5, 3.3, 2.9),
    "ki1": (2.5, 0.02, 0.001, 0.3),
    "kp2": (0.83, 0.52, 0.57, 0.61),
    "ki2": (11.9, 14.6, 16.1, 12.0),
    "tau_f_s": (0.11, 0.68, 0.89, 1.5),
    "kp": (1.5, 1.25, 1.0, 0.75),
    "ki": (0.1, 0.2, 0.3, 0.4),
}
TAU_FF_S, LEVER_FF_M = 0.023, 0.78  # specs/t2000.yaml's actuator tau and lever
SAMPLE_TIME_S = 0.01
SAMPLES = 700
COMBINATIONS = [
    (structure, topology, method, 1)
    for structure, topology, method in itertools.product(Structure, Topology, Discretization)
    if not (structure is Structure.F_PI and topology is Topology.CASCADE)
] + [
    (Structure.F_PII, Topology.CASCADE, Discretization.TUSTIN, 0),
    (Structure.F_PII, Topology.SERIES, Discretization.BACKWARD_EULER, 3),
]

DRIVER = r"""#include <stdio.h>
#include "schedule.h"

int main(void)
{
    tuner_state_t state;
    double y, beta, speed, theta;
    tuner_init(&state);
    while (scanf("%lf %lf %lf %lf", &y, &beta, &speed, &theta) == 4) {
        printf("%.17g\n", (double)tuner_step(&state, (tuner_real_t)y, (tuner_real_t)beta, (tuner_real_t)speed%s));
    }
    (void)theta;
    return 0;
}
"""


def gains_document(
    structure: Structure,
    topology: Topology,
    method: Discretization,
    delay: int,
    feedforward: Feedforward = Feedforward.TWO_DEGREE_OF_FREEDOM,
) -> dict:
    """A ``gains.yaml`` as ``tuner tune`` writes it, met, with the synthetic schedule."""
    keys = GAIN_KEYS[structure]
    rows = [{"speed_kmh": v, **{k: GAINS[k][i] for k in keys}} for i, v in enumerate(SPEEDS_KMH)]
    return {
        "gains": {k: GAINS[k][1] for k in keys},
        "spec_sha256": "ab" * 32,
        "spec_name": "synthetic",
        "tool_version": "0.1.0",
        "structure": structure.value,
        "topology": topology.value,
        "verdict": "met",
        "controller": {
            "structure": structure.value,
            "topology": topology.value,
            "sample_time_s": SAMPLE_TIME_S,
            "delay_samples": delay,
            "discretization": method.value,
            "feedforward": feedforward.value,
            "tau_ff_s": TAU_FF_S,
            "lever_ff_m": LEVER_FF_M,
        },
        "schedule": rows,
    }


def signals(samples: int) -> tuple[np.ndarray, ...]:
    """Test sequences: beta (rad) of a curve entry, theta (rad), speed (km/h) sweeping
    from below the first breakpoint to above the last, and a lateral reading (m)."""
    k = np.arange(samples + 1)
    t = k * SAMPLE_TIME_S
    beta = 0.16 * np.clip((t - 0.5) / 2.0, 0, 1) + 0.01 * np.sin(3.1 * t)
    theta = -0.12 * np.clip((t - 0.6) / 2.0, 0, 1) + 0.004 * np.cos(7.3 * t)
    speed = np.interp(k, [0, samples * 0.2, samples * 0.8, samples], [2.0, 6.0, 33.0, 40.0])
    lateral = 0.003 * np.sin(1.7 * t) + 0.0015 * np.sin(11.0 * t + 0.3)
    return beta, theta, speed, lateral


_DESIGN_MODEL_RUNS: dict[str, tuple[np.ndarray, np.ndarray]] = {}


def design_model_strokes(document: dict) -> tuple[np.ndarray, np.ndarray]:
    """The design model's applied strokes (m) and its sampled ``y`` (m) on the test signals
    (the model has no limits: one run per controller and schedule, kept for the tests here)."""
    design = {key: value for key, value in document["controller"].items() if "limit" not in key}
    key = json.dumps([design, document["gains"], document["schedule"]], sort_keys=True)
    if key not in _DESIGN_MODEL_RUNS:
        _DESIGN_MODEL_RUNS[key] = _design_model_run(document)
    return _DESIGN_MODEL_RUNS[key]


def _design_model_run(document: dict) -> tuple[np.ndarray, np.ndarray]:
    design = document["controller"]
    structure = Structure(design["structure"])
    controller = Controller(
        structure=structure,
        topology=Topology(design["topology"]),
        sample_time_s=design["sample_time_s"],
        delay_samples=design["delay_samples"],
        discretization=Discretization(design["discretization"]),
        # the form tuner export reads from the file (a cascade F-PII's file without the key
        # predates the two-degree-of-freedom form: the reference path)
        feedforward=controller_design(
            GainsRecord(dict(document["gains"]), metadata=document), structure, Path()
        ).feedforward,
    )
    model = loop_model(controller)
    beta, theta, speed, lateral = signals(SAMPLES)
    sensor_m, tau_s, lever_m = 0.36, 0.05, 0.78  # any plant: only y and theta reach the controller
    controller_state = np.zeros(model.state_size - 2)
    strokes, readings = [], []
    for k in range(SAMPLES):
        speed_m_s = speed[k] / 3.6
        integral = (lateral[k] - sensor_m * (theta[k] + beta[k])) / speed_m_s  # makes y(k) = lateral[k]
        x = np.concatenate([[theta[k], integral], controller_state])
        gains = interpolate(document["schedule"], float(speed[k]))
        vector = np.array([gains[key] for key in GAIN_KEYS[structure]])
        plant = np.array([tau_s, sensor_m, lever_m, speed_m_s, design["tau_ff_s"], design["lever_ff_m"], 1.0, 0.0])
        x_next, out = model.step(x, np.array([0.0, beta[k], beta[k + 1]]), vector, plant)
        controller_state = np.array(x_next).ravel()[2:]
        readings.append(float(out[0]))
        strokes.append(float(out[1]))
    return np.array(strokes), np.array(readings)


def write_document(directory: Path, document: dict) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "gains.yaml").write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    record_passed_check(directory)
    return directory


def limited_document(combination, stroke_mm: float | None, rate_mm_s: float | None, **gains) -> dict:
    """gains_document with the actuator limits (mm, mm/s, as the spec and gains.yaml hold them)
    and optionally some gains replaced at every breakpoint."""
    document = gains_document(*combination)
    document["controller"].update(stroke_limit_mm=stroke_mm, stroke_rate_limit_mm_s=rate_mm_s)
    for row in document["schedule"]:
        row.update({key: value for key, value in gains.items() if key in row})
    return document


def reference(document: dict, anti_windup: bool = True, first_block_hold: bool = True) -> ReferenceController:
    """The Python reference of the controller ``document`` describes."""
    # the controller: section read as tuner export reads it (limits in mm to m, absent: none)
    record = GainsRecord(gains=dict(document["gains"]), metadata=document)
    controller = controller_design(record, Structure(document["controller"]["structure"]), Path("gains.yaml"))
    return ReferenceController(
        controller,
        lambda speed_kmh: interpolate(document["schedule"], float(speed_kmh)),
        anti_windup=anti_windup,
        first_block_hold=first_block_hold,
    )


def reference_strokes(document: dict, inputs: np.ndarray, anti_windup: bool = True, **options) -> np.ndarray:
    """Strokes (m) of the reference for rows ``(y_m, beta_rad, speed_kmh, theta_rad)``."""
    controller = reference(document, anti_windup, **options)
    return np.array([controller.step(*map(float, row)) for row in inputs])


def compiled_strokes(directory: Path, cascade: bool, inputs: np.ndarray, *defines: str) -> np.ndarray:
    """``tuner_step`` of ``directory/schedule.h``, compiled with ``STRICT`` and ``defines``."""
    program = directory / "driver.c"
    program.write_text(DRIVER.replace("%s", ", (tuner_real_t)theta" if cascade else ""), encoding="utf-8")
    binary = directory / "driver"
    build = [COMPILER, *STRICT, *defines, "-I", str(directory), str(program), "-o", str(binary)]
    compiled = subprocess.run(build, capture_output=True, text=True, timeout=60)
    assert compiled.returncode == 0, compiled.stderr
    lines = "".join(" ".join(repr(float(value)) for value in row) + "\n" for row in inputs)
    output = subprocess.run([str(binary)], input=lines, capture_output=True, text=True, timeout=30, check=True)
    return np.array([float(line) for line in output.stdout.split()])


def structured_text_strokes(directory: Path, cascade: bool, inputs: np.ndarray) -> np.ndarray:
    controller = StructuredTextBlock((directory / "schedule.st").read_text(encoding="utf-8"), "FB_TunerController")
    strokes = []
    for k, (y, beta, speed, theta) in enumerate(inputs):
        values = {"reset": k == 0, "y_m": float(y), "beta_rad": float(beta), "speed_kmh": float(speed)}
        controller(**values, **({"theta_rad": float(theta)} if cascade else {}))
        strokes.append(controller.u_m)
    return np.array(strokes)


def drive_inputs(document: dict) -> np.ndarray:
    """The drive of :func:`signals` as rows ``(y, beta, speed, theta)``."""
    _, readings = design_model_strokes(document)
    beta, theta, speed, _ = signals(SAMPLES)
    return np.column_stack([readings, beta[:SAMPLES], speed[:SAMPLES], theta[:SAMPLES]])


def constant_error(error_m: float, speeds_kmh: list[float]) -> np.ndarray:
    """Rows of a constant lateral error ``e = -y`` (m), no beta, no theta, at ``speeds_kmh``."""
    return np.array([(-error_m, 0.0, speed, 0.0) for speed in speeds_kmh])


# --- the structured text: run by a small interpreter of the ST it uses -----------------


class StructuredTextBlock:
    """One instance of a function block of ``schedule.st``, executed by translating its
    statements (assignments, IF/ELSIF/ELSE, FOR, EXIT, calls of block instances) into
    Python, whose floats are IEEE doubles as LREAL is."""

    def __init__(self, text: str, name: str):
        code = re.sub(r"\(\*.*?\*\)", "", text, flags=re.DOTALL)
        block = re.search(rf"^FUNCTION_BLOCK {name}$(.*?)^END_FUNCTION_BLOCK$", code, flags=re.MULTILINE | re.DOTALL)
        assert block is not None, name
        declarations, _, body = block.group(1).rpartition("END_VAR")
        self.__dict__["variables"] = {"TRUE": True, "FALSE": False}
        for variable, kind, initial in re.findall(
            r"^\s*(\w+) : ([^:;]+?)(?: := (.+?))?;\s*$", declarations, re.MULTILINE
        ):
            self.variables[variable] = self._initial(text, kind.strip(), initial)
        self.__dict__["program"] = compile(self._python(body), name, "exec")

    @staticmethod
    def _initial(text: str, kind: str, initial: str):
        if initial:
            return eval(initial.replace("'", '"'))  # a literal: number, string or [list]
        array = re.fullmatch(r"ARRAY\[0\.\.(\d+)\] OF \w+", kind)
        if array:
            return [0.0] * (int(array.group(1)) + 1)
        if kind.startswith("FB_"):
            return StructuredTextBlock(text, kind)
        if kind.startswith("ST_"):
            return types.SimpleNamespace()
        return {"BOOL": False, "INT": 0, "LREAL": 0.0}[kind]

    @staticmethod
    def _python(body: str) -> str:
        lines, depth = [], 0
        for raw in filter(None, (line.strip() for line in body.splitlines())):
            if raw in ("END_IF;", "END_FOR;"):
                depth -= 1
                continue
            if raw.startswith("ELSIF ") or raw == "ELSE":
                depth -= 1
            if match := re.fullmatch(r"(?:IF|ELSIF) (.+) THEN", raw):
                condition = match.group(1).replace(" AND ", " and ").replace(" OR ", " or ").replace("<>", "!=")
                statement = ("if " if raw.startswith("IF") else "elif ") + condition + ":"
            elif raw == "ELSE":
                statement = "else:"
            elif match := re.fullmatch(r"FOR (\w+) := (.+) TO (.+) DO", raw):
                statement = f"for {match.group(1)} in range({match.group(2)}, ({match.group(3)}) + 1):"
            elif raw == "EXIT;":
                statement = "break"
            elif match := re.fullmatch(r"(\w+)\((\w+) := (.+)\);", raw):
                statement = f"{match.group(1)}({match.group(2)}={match.group(3)})"
            else:
                match = re.fullmatch(r"([\w.\[\]]+) := (.+);", raw)
                assert match is not None, raw
                statement = f"{match.group(1)} = {match.group(2)}"
            lines.append("    " * depth + statement)
            depth += statement.endswith(":")
        return "\n".join(lines) + "\n"

    def __call__(self, **inputs) -> None:
        self.variables.update(inputs)
        exec(self.program, {}, self.variables)

    def __getattr__(self, name: str):
        return self.variables[name]


# -- without limits: C, ST and the reference are the design model ------------------------


@needs_cc
@pytest.mark.parametrize(("structure", "topology", "method", "delay"), COMBINATIONS, ids=str)
def test_the_exported_controller_without_limits_is_the_design_model(
    tmp_path, structure, topology, method, delay, capsys
) -> None:
    document = limited_document((structure, topology, method, delay), None, None)
    assert run_export(write_document(tmp_path, document), "c,st") == 0
    header = (tmp_path / "schedule.h").read_text(encoding="utf-8")
    assert f"#define TUNER_DELAY_SAMPLES {delay} " in header
    assert f'#define TUNER_DISCRETIZATION "{method.value}"' in header
    assert f"within {FLOAT_ERROR_RELATIVE:g} of the largest stroke" in header  # the header states it
    expected, _ = design_model_strokes(document)
    inputs = drive_inputs(document)
    cascade = topology is Topology.CASCADE
    compiled = compiled_strokes(tmp_path, cascade, inputs)
    assert compiled.shape == expected.shape
    assert np.max(np.abs(expected)) > 1e-3  # the controller really acts (not all zeros)
    assert np.all(expected[:delay] == 0.0) and np.all(compiled[:delay] == 0.0)  # the delay line starts at rest
    differences = {
        "C": float(np.max(np.abs(compiled - expected))),
        "ST": float(np.max(np.abs(structured_text_strokes(tmp_path, cascade, inputs) - expected))),
        "reference": float(np.max(np.abs(reference_strokes(document, inputs) - expected))),
    }
    single = compiled_strokes(tmp_path, cascade, inputs, "-DTUNER_REAL=float")
    error = float(np.max(np.abs(single - expected)) / np.max(np.abs(expected)))
    with capsys.disabled():
        shown = ", ".join(f"{name} {value:.3g} m" for name, value in differences.items())
        combination = f"{structure.value} {topology.value} {method.value} d={delay}"
        print(f"\n{combination}: max |u - u_model|: {shown}; float build, relative {error:.3g}")
    assert max(differences.values()) <= 1e-12, differences
    assert 0 < error <= FLOAT_ERROR_RELATIVE  # float really is single precision, and within the statement


@needs_cc
def test_injected_spec_name_cannot_break_the_header(tmp_path) -> None:
    # spec_name must not reach the C header verbatim: it would end a comment
    document = gains_document(Structure.F_PII, Topology.SERIES, Discretization.BACKWARD_EULER, 1)
    document["spec_name"] = "x */ #error injected /*"
    document["tool_version"] = "1 *) (* ??/ \\ \n#error"
    (tmp_path / "gains.yaml").write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    record_passed_check(tmp_path)
    # the gains reader refuses such a name before anything is written (tuner.results.gains) ...
    with pytest.raises(GainsError, match="spec_name"):
        run_export(tmp_path, "c,st")
    assert not (tmp_path / "schedule.h").exists()
    # ... and the writers never trust text anyway: every unsafe character is replaced
    assert safe_text("x */ #error injected /*") == "x_____error_injected___"
    assert safe_text("1 *) (* ??/ \\ \n#error") == "1_______________error"
    document["spec_name"], document["tool_version"] = "t2000", "0.1.0"
    (tmp_path / "gains.yaml").write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    record_passed_check(tmp_path)
    assert run_export(tmp_path, "c,st") == 0
    expected, _ = design_model_strokes(document)
    actual = compiled_strokes(tmp_path, False, drive_inputs(document))  # compiles warning-free, and still runs right
    assert float(np.max(np.abs(actual - expected))) <= 1e-12


def test_header_names_the_controller_constants(tmp_path) -> None:
    document = gains_document(Structure.F_PII, Topology.CASCADE, Discretization.TUSTIN, 1)
    (tmp_path / "gains.yaml").write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    record_passed_check(tmp_path)
    assert run_export(tmp_path, "c,st,json") == 0
    header = (tmp_path / "schedule.h").read_text(encoding="utf-8")
    defines = dict(re.findall(r"^#define (TUNER_\w+) (\S+)", header, flags=re.MULTILINE))
    # the values of gains_document's controller section, and the signal conventions of docs/model.md, the loop
    expected = {
        "TUNER_SAMPLE_TIME_S": SAMPLE_TIME_S,
        "TUNER_DELAY_SAMPLES": 1,
        "TUNER_TAU_FF_S": TAU_FF_S,
        "TUNER_LEVER_FF_M": LEVER_FF_M,
        "TUNER_CASCADE": 1,
        "TUNER_DISCRETIZATION_TUSTIN": 1,
        "TUNER_VERIFIED": 1,
    }
    assert {name: float(defines[name]) for name in expected} == expected
    assert defines["TUNER_STRUCTURE"] == '"F-PII"' and defines["TUNER_TOPOLOGY"] == '"cascade"'
    units = {"TUNER_Y_UNIT": '"m"', "TUNER_BETA_UNIT": '"rad"', "TUNER_U_UNIT": '"m"', "TUNER_Y_POSITIVE": '"left"'}
    assert {name: defines[name] for name in units} == units
    assert (
        "tuner_real_t tuner_step(tuner_state_t *state, tuner_real_t y_m, tuner_real_t beta_rad, "
        "tuner_real_t speed_kmh, "
        "tuner_real_t theta_rad)" in header
    )
    text = (tmp_path / "schedule.st").read_text(encoding="utf-8")
    assert "FUNCTION_BLOCK FB_TunerController" in text and "theta_rad : LREAL;" in text
    assert "TUNER_SAMPLE_TIME_S : LREAL := 0.01;" in text


# -- with limits: C and ST are the reference -----------------------------------------------


def binding_limits(combination) -> tuple[float, float]:
    """Limits (mm, mm/s) under which both bind more than ten times on the drive: from a
    quarter of the unlimited drive's stroke peak (at most the spec's largest, 1000 mm) and
    half its largest step, each tightened by a fifth while it binds ten times or fewer."""
    document = limited_document(combination, None, None)
    inputs = drive_inputs(document)
    strokes = reference_strokes(document, inputs)
    stroke_mm = min(1000.0, round(250 * float(np.max(np.abs(strokes))), 3))
    rate_mm_s = round(500 * float(np.max(np.abs(np.diff(strokes)))) / SAMPLE_TIME_S, 3)
    for _ in range(20):
        limited = reference_strokes(limited_document(combination, stroke_mm, rate_mm_s), inputs)
        at_stroke = np.sum(np.isclose(np.abs(limited), stroke_mm / 1000, rtol=0, atol=1e-15))
        at_rate = np.sum(np.isclose(np.abs(np.diff(limited)), rate_mm_s / 1000 * SAMPLE_TIME_S, rtol=1e-9, atol=0))
        if at_stroke > 10 and at_rate > 10:
            break
        stroke_mm = stroke_mm if at_stroke > 10 else round(0.8 * stroke_mm, 3)
        rate_mm_s = rate_mm_s if at_rate > 10 else round(0.8 * rate_mm_s, 3)
    return stroke_mm, rate_mm_s


@needs_cc
@pytest.mark.parametrize(("structure", "topology", "method", "delay"), COMBINATIONS, ids=str)
def test_c_and_structured_text_equal_the_reference_with_the_limits_active(
    tmp_path, structure, topology, method, delay
) -> None:
    combination = (structure, topology, method, delay)
    stroke_mm, rate_mm_s = binding_limits(combination)
    document = limited_document(combination, stroke_mm, rate_mm_s)
    assert run_export(write_document(tmp_path, document), "c,st") == 0
    inputs = drive_inputs(document)
    expected = reference_strokes(document, inputs)
    # both limits bind: strokes at the stroke limit, and steps of exactly the rate limit's step
    assert np.sum(np.isclose(np.abs(expected), stroke_mm / 1000, rtol=0, atol=1e-15)) > 10
    steps = np.abs(np.diff(expected))
    assert np.sum(np.isclose(steps, rate_mm_s / 1000 * SAMPLE_TIME_S, rtol=1e-9, atol=0)) > 10
    assert np.all(np.abs(expected) <= stroke_mm / 1000) and np.all(
        steps <= rate_mm_s / 1000 * SAMPLE_TIME_S * (1 + 1e-12)
    )
    cascade = topology is Topology.CASCADE
    assert float(np.max(np.abs(compiled_strokes(tmp_path, cascade, inputs) - expected))) <= 1e-12
    assert float(np.max(np.abs(structured_text_strokes(tmp_path, cascade, inputs) - expected))) <= 1e-12


# -- bumpless: a speed step at a constant error -------------------------------------------


def closed_form_constant_error(document: dict, error_m: float, speeds_kmh: list[float]) -> np.ndarray:
    """The strokes (m) of a constant error ``e`` from rest, beta = theta = 0, written out from
    the PI's velocity form: a PI block ``kp + ki / s`` moves its output by
    ``kp (in_k - in_{k-1}) + ki Ts in_k`` (backward Euler) or ``... + ki Ts (in_k + in_{k-1}) / 2``
    (Tustin) with the gains of period k; the feed-forward of beta = 0 stays 0."""
    design = document["controller"]
    structure, delay = Structure(design["structure"]), design["delay_samples"]
    tustin = design["discretization"] == "tustin"
    ts = design["sample_time_s"]

    def increment(kp, ki, now, before):
        return kp * (now - before) + ki * ts * ((now + before) / 2 if tustin else now)

    outer = inner = previous_error = 0.0
    strokes = []
    for speed in speeds_kmh:
        gains = interpolate(document["schedule"], speed)
        if structure is Structure.F_PI:
            outer += increment(gains["kp"], gains["ki"], error_m, previous_error)
            strokes.append(outer)
        else:
            before = outer
            outer += increment(gains["kp1"], gains["ki1"], error_m, previous_error)
            inner += increment(gains["kp2"], gains["ki2"], outer, before)
            strokes.append(inner)
        previous_error = error_m
    return np.array([0.0] * delay + strokes[: len(strokes) - delay])


def state_space_strokes(document: dict, error_m: float, speeds_kmh: list[float]) -> np.ndarray:
    """A planted controller without the velocity form (F-PI, backward Euler): ``x+ = x + e``,
    ``u = ki Ts x + (kp + ki Ts) e``, the scheduled ``ki`` multiplying the whole sum."""
    state, strokes = 0.0, []
    for speed in speeds_kmh:
        gains = interpolate(document["schedule"], speed)
        strokes.append(gains["ki"] * SAMPLE_TIME_S * state + (gains["kp"] + gains["ki"] * SAMPLE_TIME_S) * error_m)
        state += error_m
    return np.array(strokes)


@needs_cc
@pytest.mark.parametrize(("structure", "topology", "method", "delay"), COMBINATIONS, ids=str)
def test_a_speed_step_at_a_constant_error_moves_no_output(tmp_path, structure, topology, method, delay) -> None:
    document = limited_document((structure, topology, method, delay), None, None)
    assert run_export(write_document(tmp_path, document), "c") == 0
    # 1 s at 12 km/h, then 12.5 km/h: the step crosses into the synthetic schedule's breakpoint
    speeds = [12.0] * 100 + [12.5] * 100
    inputs = constant_error(0.001, speeds)
    expected = closed_form_constant_error(document, 0.001, speeds)
    assert float(np.max(np.abs(compiled_strokes(tmp_path, topology is Topology.CASCADE, inputs) - expected))) <= 1e-12
    assert float(np.max(np.abs(reference_strokes(document, inputs) - expected))) <= 1e-12


def test_the_state_space_form_of_before_jumps_where_the_velocity_form_does_not() -> None:
    combination = (Structure.F_PI, Topology.SERIES, Discretization.BACKWARD_EULER, 0)
    document = limited_document(combination, None, None)
    speeds = [12.0] * 100 + [12.5] * 100
    velocity = reference_strokes(document, constant_error(0.001, speeds))
    planted = state_space_strokes(document, 0.001, speeds)
    assert float(np.max(np.abs(planted[:100] - velocity[:100]))) <= 1e-15 * 100  # the same at a constant speed
    kp, ki = ([interpolate(document["schedule"], speed)[key] for speed in (12.0, 12.5)] for key in ("kp", "ki"))
    # the velocity form's step at the switch is the integration ki(12.5 km/h) Ts e, nothing more
    assert abs((velocity[100] - velocity[99]) - ki[1] * SAMPLE_TIME_S * 0.001) <= 1e-15
    # the planted form's step adds (ki_new - ki_old) Ts times the 100 errors summed and
    # (kp_new - kp_old) e: a jump of -10 um, ten orders above the velocity form's rounding
    jump = (ki[1] - ki[0]) * SAMPLE_TIME_S * 100 * 0.001 + (kp[1] - kp[0]) * 0.001
    assert abs(jump) > 5e-6 and abs((planted[100] - planted[99]) - ki[1] * SAMPLE_TIME_S * 0.001 - jump) <= 1e-14


# -- limits and windup ---------------------------------------------------------------------

STROKE_MM, RATE_MM_S = 2.0, 10.0  # small enough that 1 mm of error saturates every structure
# outer PIs that integrate more than their kp kicks back: 2 s of error wind them up by
# 4 mm against a 0.4 mm kick when the error reverses (the synthetic schedule's own outer
# PIs kick back more than they integrate, and no windup would show)
SLOW_OUTER = {"kp": 0.2, "ki": 2.0, "kp1": 0.2, "ki1": 2.0}


WINDUP_INPUTS = np.vstack([constant_error(0.001, [12.0] * 200), constant_error(-0.001, [12.0] * 200)])


def windup_run(combination, anti_windup: bool, **options) -> tuple[np.ndarray, int]:
    """2 s of e = +1 mm, then 2 s of e = -1 mm at 12 km/h (``WINDUP_INPUTS``); the strokes
    and the period whose stroke is the first computed from the reversed error."""
    document = limited_document(combination, STROKE_MM, RATE_MM_S, **SLOW_OUTER)
    return reference_strokes(document, WINDUP_INPUTS, anti_windup, **options), 200 + combination[3]


def periods_at_limit(strokes: np.ndarray, first: int) -> int:
    """How many periods from ``first`` on the stroke stays at the stroke limit."""
    at_limit = np.abs(np.abs(strokes[first:]) - STROKE_MM / 1000) <= 1e-15
    return int(np.argmin(at_limit)) if not at_limit.all() else len(at_limit)


@needs_cc
@pytest.mark.parametrize("combination", COMBINATIONS, ids=str)
def test_two_seconds_of_error_stay_in_the_limits_and_leave_them_at_once(tmp_path, combination) -> None:
    strokes, reversal = windup_run(combination, anti_windup=True)
    # the compiled tuner_step runs the same: the anti-windup is the exported one
    document = limited_document(combination, STROKE_MM, RATE_MM_S, **SLOW_OUTER)
    assert run_export(write_document(tmp_path, document), "c") == 0
    compiled = compiled_strokes(tmp_path, combination[1] is Topology.CASCADE, WINDUP_INPUTS)
    assert float(np.max(np.abs(compiled - strokes))) <= 1e-12
    limit, step = STROKE_MM / 1000, RATE_MM_S / 1000 * SAMPLE_TIME_S
    assert np.all(np.abs(strokes) <= limit) and np.all(np.abs(np.diff(strokes)) <= step * (1 + 1e-12))
    assert periods_at_limit(strokes, reversal - 100) == 100  # saturated over the second half of the 2 s
    assert periods_at_limit(strokes, reversal) == 0  # and off the limit the first period it may move
    assert strokes[reversal] < strokes[reversal - 1]
    # the planted controller without anti-windup: wound up, it stays at the limit long after
    planted, _ = windup_run(combination, anti_windup=False)
    assert periods_at_limit(planted, reversal) > 50
    if combination[0] is not Structure.F_PI:  # tracking alone: the first block winds up, the second follows
        planted, _ = windup_run(combination, anti_windup=True, first_block_hold=False)
        assert periods_at_limit(planted, reversal) > 50


# -- the float build of t2000's schedule, and the unverified header ------------------------

T2000 = DATA / "t2000" / "results" / "gains.yaml"  # results/t2000 frozen (tests/data/README.md)


def t2000_document() -> dict:
    """t2000's gains.yaml (its own schedule and controller), no limits."""
    document = yaml.safe_load(T2000.read_text(encoding="utf-8"))
    document["controller"].update(stroke_limit_mm=None, stroke_rate_limit_mm_s=None)
    return document


@needs_cc
def test_the_float_build_of_t2000_stays_within_its_stated_error(tmp_path, capsys) -> None:
    document = t2000_document()
    assert run_export(write_document(tmp_path, document), "c") == 0
    inputs = drive_inputs(document)
    expected, _ = design_model_strokes(document)
    cascade = document["controller"]["topology"] == "cascade"
    single = compiled_strokes(tmp_path, cascade, inputs, "-DTUNER_REAL=float")
    double = compiled_strokes(tmp_path, cascade, inputs)
    error = float(np.max(np.abs(single - expected)) / np.max(np.abs(expected)))
    with capsys.disabled():
        print(f"\nt2000: float build, max |u_float - u_model| / max |u_model| = {error:.3g}")
    assert float(np.max(np.abs(double - expected))) <= 1e-12
    assert 0 < error <= FLOAT_ERROR_RELATIVE


@needs_cc
def test_an_unverified_header_does_not_compile_without_the_define(tmp_path) -> None:
    document = limited_document(COMBINATIONS[6], 150, 300)
    document["verdict"], document["verdict_reasons"] = "not_met", ["Ms 2.4 at 18 km/h"]
    assert run_export(write_document(tmp_path, document), "c") == 1  # refused without the option
    assert run_export(tmp_path, "c", allow_unverified=True) == 0
    program = tmp_path / "unit.c"
    program.write_text('#include "schedule.h"\nint main(void) { return TUNER_VERIFIED; }\n', encoding="utf-8")
    build = [COMPILER, *STRICT, "-I", str(tmp_path), str(program), "-o", str(tmp_path / "unit")]
    refused = subprocess.run(build, capture_output=True, text=True, timeout=60)
    assert refused.returncode != 0 and "TUNER_ALLOW_UNVERIFIED" in refused.stderr
    assert "#error" in refused.stderr or "error:" in refused.stderr
    allowed = subprocess.run([*build, "-DTUNER_ALLOW_UNVERIFIED"], capture_output=True, text=True, timeout=60)
    assert allowed.returncode == 0, allowed.stderr
    # a verified header needs no define
    assert run_export(write_document(tmp_path, limited_document(COMBINATIONS[6], 150, 300)), "c") == 0
    assert subprocess.run(build, capture_output=True, text=True, timeout=60).returncode == 0


def test_the_limits_are_named_constants_in_every_format(tmp_path) -> None:
    import json
    import re

    document = limited_document(COMBINATIONS[6], 150, 300)  # specs/t2000.yaml's 150 mm and 300 mm/s
    assert run_export(write_document(tmp_path, document), "c,st,json") == 0
    header = (tmp_path / "schedule.h").read_text(encoding="utf-8")
    defines = dict(re.findall(r"^#define (TUNER_\w+) (\S+)", header, flags=re.MULTILINE))
    assert float(defines["TUNER_STROKE_LIMIT_M"]) == 0.15 and float(defines["TUNER_STROKE_RATE_LIMIT_M_S"]) == 0.3
    assert defines["TUNER_HAS_STROKE_LIMIT"] == "1" and defines["TUNER_HAS_STROKE_RATE_LIMIT"] == "1"
    text = (tmp_path / "schedule.st").read_text(encoding="utf-8")
    assert "TUNER_STROKE_LIMIT_M : LREAL := 0.14999999999999999;" in text  # %.17g of 0.15
    controller = json.loads((tmp_path / "schedule.json").read_text(encoding="utf-8"))["controller"]
    assert (controller["stroke_limit_m"], controller["stroke_rate_limit_m_s"]) == (0.15, 0.3)
    # no limits in the spec: no constants and no clamp
    assert run_export(write_document(tmp_path, limited_document(COMBINATIONS[6], None, None)), "c") == 0
    header = (tmp_path / "schedule.h").read_text(encoding="utf-8")
    assert "TUNER_STROKE_LIMIT_M" not in header and "#define TUNER_HAS_STROKE_LIMIT 0 " in header
    assert "upper" not in header.split("tuner_step(")[1]


@pytest.mark.skipif(shutil.which("c++") is None, reason="no C++ compiler on this machine")
@pytest.mark.parametrize("real", ["double", "float"])
def test_the_header_compiles_as_cpp(tmp_path, real) -> None:
    document = limited_document(COMBINATIONS[8], 150, 300)  # F-PII cascade: every part of the law
    assert run_export(write_document(tmp_path, document), "c") == 0
    program = tmp_path / "unit.cpp"
    program.write_text(
        '#include "schedule.h"\nint main() { tuner_state_t s; tuner_init(&s);\n'
        "    return tuner_step(&s, TUNER_R(0.001), TUNER_R(0.0), TUNER_R(12.0), TUNER_R(0.0)) < TUNER_R(0.0); }\n",
        encoding="utf-8",
    )
    build = ["c++", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wconversion", f"-DTUNER_REAL={real}"]
    compiled = subprocess.run(
        [*build, "-I", str(tmp_path), str(program), "-o", str(tmp_path / "unit")], capture_output=True, text=True
    )
    assert compiled.returncode == 0, compiled.stderr


@needs_cc
@pytest.mark.parametrize("which", ["stroke", "rate"])
@pytest.mark.parametrize("combination", [COMBINATIONS[4], COMBINATIONS[9]], ids=str)
def test_one_limit_alone_clamps_as_the_reference(tmp_path, combination, which) -> None:
    stroke_mm, rate_mm_s = binding_limits(combination)
    limits = (stroke_mm, None) if which == "stroke" else (None, rate_mm_s)
    document = limited_document(combination, *limits)
    assert run_export(write_document(tmp_path, document), "c,st") == 0
    inputs = drive_inputs(document)
    expected = reference_strokes(document, inputs)
    unlimited = reference_strokes(limited_document(combination, None, None), inputs)
    assert float(np.max(np.abs(expected - unlimited))) > 1e-3  # the one limit binds
    cascade = combination[1] is Topology.CASCADE
    assert float(np.max(np.abs(compiled_strokes(tmp_path, cascade, inputs) - expected))) <= 1e-12
    assert float(np.max(np.abs(structured_text_strokes(tmp_path, cascade, inputs) - expected))) <= 1e-12

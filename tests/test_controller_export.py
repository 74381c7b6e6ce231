"""The exported controller is the designed one: C step function against the design model.

``schedule.h`` defines the controller's constants and a reference step
function. The reference here is the design model itself, ``tuner.model.loop.LoopModel.step``
(the discrete closed loop the tuner optimises and the figures evaluate): each period
the test puts into the model's plant states the wheelset angle ``theta`` and the
lateral integral that make the model's sampled ``y`` the test's sequence, runs one
step, keeps the controller's and the delay's states, and records the stroke the model
applies (``out[1]``). The compiled ``tuner_step`` gets the same ``y`` (the model's own
``out[0]``), ``beta``, ``theta`` and a speed that sweeps below, across and above the
breakpoints; the two stroke sequences must agree to 1e-12 m at every sample, for every
structure x topology x discretisation and for delays 0, 1 and 3.
"""

from __future__ import annotations

import itertools
import re
import shutil
import subprocess
import types
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import record_passed_check

from tuner.cli.export import run_export
from tuner.core.errors import GainsError
from tuner.model.loop import loop_model
from tuner.results.export import controller_design
from tuner.results.gains import GainsRecord
from tuner.results.interpolation import interpolate
from tuner.results.schedule_files import safe_text
from tuner.spec.schema import GAIN_KEYS, Controller, Discretization, Feedforward, Structure, Topology

COMPILER = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
C_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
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

PROGRAM = r"""#include <stdio.h>
#include "schedule.h"

int main(void)
{
    tuner_state_t state;
    double y, beta, speed, theta;
    tuner_init(&state);
    while (scanf("%lf %lf %lf %lf", &y, &beta, &speed, &theta) == 4) {
        printf("%.17g\n", tuner_step(&state, y, beta, speed%s));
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


def design_model_strokes(document: dict) -> tuple[np.ndarray, np.ndarray]:
    """The design model's applied strokes (m) and its sampled ``y`` (m) on the test signals."""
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


def compiled_strokes(directory: Path, cascade: bool, readings: np.ndarray) -> np.ndarray:
    """``tuner_step`` of the exported header, compiled, on the same signals."""
    program = directory / "drive.c"
    program.write_text(PROGRAM.replace("%s", ", theta" if cascade else ""), encoding="utf-8")
    binary = directory / "drive"
    build = [COMPILER, *C_FLAGS, "-I", str(directory), str(program), "-o", str(binary)]
    compiled = subprocess.run(build, capture_output=True, text=True, timeout=60)
    assert compiled.returncode == 0, compiled.stderr
    beta, theta, speed, _ = signals(SAMPLES)
    lines = "".join(
        f"{float(readings[k])!r} {float(beta[k])!r} {float(speed[k])!r} {float(theta[k])!r}\n" for k in range(SAMPLES)
    )
    output = subprocess.run([str(binary)], input=lines, capture_output=True, text=True, timeout=30, check=True)
    return np.array([float(line) for line in output.stdout.split()])


@needs_cc
@pytest.mark.parametrize(("structure", "topology", "method", "delay"), COMBINATIONS, ids=str)
def test_c_step_function_is_the_design_model(tmp_path, structure, topology, method, delay, capsys) -> None:
    document = gains_document(structure, topology, method, delay)
    (tmp_path / "gains.yaml").write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    record_passed_check(tmp_path)
    assert run_export(tmp_path, "c") == 0
    header = (tmp_path / "schedule.h").read_text(encoding="utf-8")
    assert f"#define TUNER_DELAY_SAMPLES {delay} " in header
    assert f'#define TUNER_DISCRETIZATION "{method.value}"' in header
    expected, readings = design_model_strokes(document)
    actual = compiled_strokes(tmp_path, topology is Topology.CASCADE, readings)
    assert actual.shape == expected.shape
    assert np.max(np.abs(expected)) > 1e-3  # the controller really acts (not all zeros)
    assert np.all(expected[:delay] == 0.0) and np.all(actual[:delay] == 0.0)  # the delay line starts at rest
    difference = float(np.max(np.abs(actual - expected)))
    with capsys.disabled():
        print(
            f"\n{structure.value} {topology.value} {method.value} d={delay}: max |u_C - u_model| = {difference:.3g} m"
        )
    assert difference <= 1e-12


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
    expected, readings = design_model_strokes(document)
    actual = compiled_strokes(tmp_path, False, readings)  # compiles warning-free, and still runs right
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


@pytest.mark.parametrize(("structure", "topology", "method", "delay"), COMBINATIONS, ids=str)
def test_structured_text_controller_is_the_design_model(tmp_path, structure, topology, method, delay) -> None:
    document = gains_document(structure, topology, method, delay)
    (tmp_path / "gains.yaml").write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    record_passed_check(tmp_path)
    assert run_export(tmp_path, "st") == 0
    controller = StructuredTextBlock((tmp_path / "schedule.st").read_text(encoding="utf-8"), "FB_TunerController")
    expected, readings = design_model_strokes(document)
    beta, theta, speed, _ = signals(SAMPLES)
    actual = []
    for k in range(SAMPLES):
        inputs = {"reset": k == 0, "y_m": readings[k], "beta_rad": beta[k], "speed_kmh": speed[k]}
        if topology is Topology.CASCADE:
            inputs["theta_rad"] = theta[k]
        controller(**{key: value if isinstance(value, bool) else float(value) for key, value in inputs.items()})
        actual.append(controller.u_m)
    assert np.max(np.abs(expected)) > 1e-3
    assert float(np.max(np.abs(np.array(actual) - expected))) <= 1e-12

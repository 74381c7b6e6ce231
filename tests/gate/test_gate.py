"""``tuner check`` is a gate that shares nothing with the tuner.

Its modules load neither CasADi nor the design model; its controller is python-control's
sampling of the continuous blocks; only a detected divergence is called unstable;
gains outside the spec's bounds fail it; every structure x topology x discretisation
tunes and passes it; and a deliberately wrong discretisation in the design model is
caught by it.
"""

from __future__ import annotations

import ast
import itertools
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import control
import numpy as np
import pytest
import yaml

import tuner.gate.gate
import tuner.gate.points
from tests.helpers import run_tuner
from tests.helpers.small_spec import TUNED_GAINS, small_spec_data, write_small_spec
from tuner.cli.app import main
from tuner.gate.gate import check_model
from tuner.gate.points import CheckModel
from tuner.gate.simulate import DiscreteBlock, sampled_block, simulate_run
from tuner.results.gains import GainsRecord
from tuner.spec.schema import Discretization, load_spec, spec_sha256

ROOT = Path(__file__).resolve().parents[2]
# every module of the design path: the loop model and its figures, the NLP, the
# schedule, the design's track and scenarios, its robustness screen, and what they build on
_DESIGN_MODULES = (
    "casadi",
    "cvxpy",
    "tuner.model",
    "tuner.model.track",
    "tuner.model.scenarios",
    "tuner.model.loop",
    "tuner.model.evaluate",
    "tuner.model.samples",
    "tuner.model.kernels",
    "tuner.design",
    "tuner.design.problem",
    "tuner.design.solve",
    "tuner.design.starts",
    "tuner.design.pipeline",
    "tuner.design.robust",
    "tuner.design.schedule",
    "tuner.design.sensitivity",
    "tuner.design.initial",
    "tuner.design.stability",
)
# the gate's own modules: tuner check and everything it is made of
_GATE_MODULES = (
    "tuner.gate.gate",
    "tuner.gate.certify",
    "tuner.gate.findings",
    "tuner.gate.render",
    "tuner.gate.schedule",
    "tuner.gate.track",
    "tuner.gate.linear",
    "tuner.gate.points",
    "tuner.gate.simulate",
    "tuner.gate.integrate",
)
_SMALL_TUNED = TUNED_GAINS  # tests/helpers/small_spec.py: the check passes them


def _python(code: str, *arguments: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", code, *arguments],
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        capture_output=True,
        text=True,
        timeout=600,
    )


def _gains_file(directory: Path, spec_path: Path, gains: dict[str, float], structure: str = "F-PII") -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    document = {"gains": gains, "spec_sha256": spec_sha256(spec_path), "structure": structure}
    (directory / "gains.yaml").write_text(yaml.safe_dump(document))
    return directory


# -- independence -----------------------------------------------------------------------


def _module_file(root: Path, name: str) -> Path | None:
    """The source of module ``name`` under ``root`` (a module file or a package's
    ``__init__.py``), None for a module from outside the tree."""
    base = root.joinpath(*name.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _imported_names(root: Path, name: str, source: Path) -> set[str]:
    """Every module ``source`` (module ``name``) imports, at any depth of its code
    (a function's deferred import and an ``if TYPE_CHECKING:`` block included), with
    relative imports resolved and ``from package import module`` read as the module."""
    package = name if source.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(source.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1])
                module = f"{base}.{node.module}" if node.module else base
            else:
                module = node.module
            found.add(module)
            found.update(
                f"{module}.{alias.name}" for alias in node.names if _module_file(root, f"{module}.{alias.name}")
            )
    # importing a.b.c runs the packages a and a.b first
    return found | {".".join(item.split(".")[:k]) for item in found for k in range(1, item.count(".") + 1)}


def import_closure(root: Path, modules: tuple[str, ...]) -> dict[str, str]:
    """Every module reached from ``modules`` through imports, as ``{module: the module
    that imports it}``; modules of the tree under ``root`` are followed, others (numpy,
    casadi) are leaves."""
    reached = {name: "" for name in modules}
    pending = list(modules)
    while pending:
        name = pending.pop()
        source = _module_file(root, name)
        if source is None:
            continue
        for imported in sorted(_imported_names(root, name, source)):
            if imported not in reached:
                reached[imported] = name
                pending.append(imported)
    return reached


def _crossings(root: Path) -> list[str]:
    reached = import_closure(root, _GATE_MODULES)
    banned = [name for name in reached if name in _DESIGN_MODULES or name.startswith(("casadi.", "cvxpy."))]
    return sorted(f"{name} (imported by {reached[name]})" for name in banned)


def test_no_module_of_the_gate_imports_the_design():
    # the gate's whole import closure, read from the source, reaches no design module
    # every name here is a module of the tree: a module moved (a package layout) fails this until renamed here
    missing = [name for name in (*_GATE_MODULES, *_DESIGN_MODULES) if name.startswith("tuner")]
    assert [name for name in missing if _module_file(ROOT, name) is None] == []
    reached = import_closure(ROOT, _GATE_MODULES)
    assert {"tuner.gate.track", "tuner.gate.schedule", "tuner.gate.simulate", "tuner.spec.schema"} <= set(reached)
    assert _crossings(ROOT) == []


@pytest.mark.parametrize(
    ("module", "line"),
    [
        ("spec/schema.py", "from tuner.model.track import build_scenario\n"),  # deep in the closure, at the top
        ("gate/findings.py", "def _late():\n    from tuner.model import scenarios\n"),  # deferred, package form
        ("gate/track.py", "from ..design import result\n"),  # relative
        ("results/figures_file.py", "if False:\n    import casadi.tools\n"),
    ],
)
def test_a_planted_design_import_is_found(tmp_path, module, line):
    copy = tmp_path / "tree"
    shutil.copytree(ROOT / "tuner", copy / "tuner", ignore=shutil.ignore_patterns("__pycache__"))
    assert _crossings(copy) == []
    target = copy / "tuner" / module
    target.write_text(target.read_text(encoding="utf-8") + "\n" + line, encoding="utf-8")
    crossings = _crossings(copy)
    assert crossings, line  # casadi.tools is two crossings: the package and its module
    importer = "tuner." + module.removesuffix(".py").replace("/", ".")
    assert all(f"(imported by {importer})" in crossing for crossing in crossings)


def test_importing_the_gate_loads_neither_casadi_nor_the_design_model():
    completed = _python(f"import json, sys, {', '.join(_GATE_MODULES)}; print(json.dumps(sorted(sys.modules)))")
    assert completed.returncode == 0, completed.stderr
    loaded = set(json.loads(completed.stdout))
    assert "tuner.gate.gate" in loaded
    assert loaded.isdisjoint(_DESIGN_MODULES), loaded & set(_DESIGN_MODULES)


def test_a_whole_check_command_runs_without_casadi(tmp_path):
    spec_path = write_small_spec(tmp_path / "small.yaml")
    directory = _gains_file(tmp_path / "results", spec_path, _SMALL_TUNED)
    completed = _python(
        "import json, sys\nfrom tuner.cli.app import main\n"
        f"code = main(['check', {str(spec_path)!r}, {str(directory)!r}])\n"
        "print(json.dumps({'code': code, 'modules': sorted(sys.modules)}))"
    )
    assert completed.returncode == 0, completed.stderr
    answer = json.loads(completed.stdout.splitlines()[-1])
    assert answer["code"] == 0  # the gains pass, and were judged without the design model
    assert set(answer["modules"]).isdisjoint(set(_DESIGN_MODULES))


# -- the controller is python-control's sampling of the continuous blocks -----------------


def _recursion(now_in: float, before_in: float, now_out: float, before_out: float, signal: np.ndarray) -> np.ndarray:
    """``now_out y_k + before_out y_k-1 = now_in x_k + before_in x_k-1`` from rest."""
    out, last_in, last_out = [], 0.0, 0.0
    for value in signal:
        last_out = (now_in * value + before_in * last_in - before_out * last_out) / now_out
        last_in = value
        out.append(last_out)
    return np.array(out)


@pytest.mark.parametrize("method", list(Discretization))
def test_sampled_blocks_are_the_closed_forms_of_each_substitution(method):
    ts, kp, ki = 0.01, 0.5, 7.0  # paper eq. 20's inner PI, the default spec's Ts
    lever, tau, tau_f = 0.78, 0.023, 3.0  # section 4's L, t2000.yaml's tau, the experiment's tau_f
    signal = np.random.default_rng(3).normal(size=200)
    # closed forms: s = (1 - q)/Ts (backward Euler) or s = c (1 - q)/(1 + q), c = 2/Ts (Tustin), q = z^-1,
    # multiplied through by Ts or by (1 + q)
    if method is Discretization.BACKWARD_EULER:
        pi = (kp + ki * ts, -kp, 1.0, -1.0)
        filter_form = (-lever * (tau + ts), lever * tau, tau_f + ts, -tau_f)
    else:
        c = 2 / ts
        pi = (c * kp + ki, ki - c * kp, c, -c)
        filter_form = (-lever * (c * tau + 1), -lever * (1 - c * tau), c * tau_f + 1, 1 - c * tau_f)
    for block, form in (
        (sampled_block([kp, ki], [1.0, 0.0], ts, method), pi),
        (sampled_block([-lever * tau, -lever], [tau_f, 1.0], ts, method), filter_form),
    ):
        expected = _recursion(*form, signal)
        found = np.array([block.update(value) for value in signal])
        np.testing.assert_allclose(found, expected, rtol=1e-9, atol=1e-12)


def test_a_block_of_higher_order_runs_as_python_control_simulates_it():
    # the generic path of the state-space form: both PI blocks of eq. 20 in series, sampled by Tustin
    continuous = control.tf([0.38, 0.15873], [1.0, 0.0]) * control.tf([0.5, 7.0], [1.0, 0.0])
    discrete = control.ss(control.sample_system(continuous, 0.01, method="tustin"))
    assert discrete.nstates == 2
    block = DiscreteBlock(discrete)
    signal = np.random.default_rng(5).normal(size=300)
    found = np.array([block.update(value) for value in signal])
    expected = control.forced_response(discrete, U=signal).outputs  # python-control's own simulation
    np.testing.assert_allclose(found, expected, rtol=1e-9, atol=1e-9)


# -- unstable only when divergence is detected ---------------------------------------------


def test_a_diverging_run_is_detected_not_raised(tmp_path):
    spec = load_spec(write_small_spec(tmp_path / "small.yaml"))
    unstable = {"kp1": 500.0, "ki1": 500.0, "kp2": 500.0, "ki2": 500.0, "tau_f_s": 1.0}  # far past any margin
    curve = spec.track.curves[0]
    # the nonlinear sensor takes sin() of the angle: without detection this ends in ValueError (sin of inf)
    run = simulate_run(spec, unstable, 12.0, curve, substeps=4, nonlinear_sensor=True)
    assert run.diverged and math.isinf(run.lateral_peak_mm)
    [point] = check_model(spec, CheckModel("harsh", nonlinear_sensor=True), GainsRecord(unstable)).points
    assert point.failing[0] == "stable"
    calm = simulate_run(spec, _SMALL_TUNED, 12.0, curve, substeps=4)
    assert not calm.diverged and calm.lateral_peak_mm < 8.0  # the tuned gains' peak, within the allowance


def test_other_errors_propagate_instead_of_reading_as_unstable(tmp_path, monkeypatch):
    spec = load_spec(write_small_spec(tmp_path / "small.yaml"))

    def broken(*arguments, **options):
        raise ValueError("a programming error in the simulation")

    monkeypatch.setattr(tuner.gate.points, "simulate_runs", broken)
    with pytest.raises(ValueError, match="programming error"):
        check_model(spec, CheckModel("nominal"), GainsRecord(dict(_SMALL_TUNED)))


# -- bounds ----------------------------------------------------------------------------------


def test_gains_outside_the_bounds_fail_the_check_naming_the_gain(tmp_path, capsys):
    data = small_spec_data()
    data["bounds"] = {"kp1": [0.001, 2.0], "ki1": [0.001, 1000], "kp2": [0.001, 1000], "ki2": [0.001, 1000]}
    data["bounds"]["tau_f_s"] = [0.05, 10]
    spec_path = write_small_spec(tmp_path / "bounded.yaml", data)
    directory = _gains_file(tmp_path / "results", spec_path, _SMALL_TUNED)
    assert main(["check", str(spec_path), str(directory), "--json"]) == 1
    captured = capsys.readouterr()
    document = json.loads(captured.out)
    assert all(model["pass"] for model in document["models"])  # the loop itself meets every spec
    assert document["pass"] is False
    [line] = [line for line in captured.err.splitlines() if "bounds" in line]
    assert "gains.kp1 = 3.62235715 is outside the spec's bounds [0.001, 2]" in line


# -- every structure x topology x discretisation --------------------------------------------


@pytest.mark.parametrize(
    ("structure", "topology", "discretization"),
    list(itertools.product(["PII", "F-PI", "F-PII"], ["series", "cascade"], ["backward_euler", "tustin"])),
)
def test_every_controller_tunes_and_passes_the_check(request, tmp_path, capsys, structure, topology, discretization):
    if (structure, topology, discretization) == ("F-PII", "series", "backward_euler"):
        # the small spec itself: the suite's one tune of it (conftest: small_tuned)
        spec_path, directory = tmp_path / "small.yaml", tmp_path / "out"
        code = request.getfixturevalue("small_tuned").returncode
    else:
        spec_path = write_small_spec(tmp_path / "spec.yaml", small_spec_data(structure, topology, discretization))
        directory = tmp_path / "results"
        code = main(["tune", str(spec_path), "-o", str(directory)])
    if structure == "F-PI" and topology == "cascade":
        # docs/model.md, the loop: the cascade closes an inner loop; F-PI has none, so the spec is refused
        assert code == 2
        assert "topology" in capsys.readouterr().err
        assert not directory.exists()
        return
    assert code == 0, capsys.readouterr().out[-2000:]
    assert main(["check", str(spec_path), str(directory)]) == 0, capsys.readouterr().out[-3000:]


# -- a wrong design model is caught -----------------------------------------------------------

_FORWARD_EULER_DESIGN = """
import sys
import tuner.model.loop as loop

def forward_euler(b1, b0, a1, a0, sample_time_s, method):
    # the bug: s = (z - 1) / Ts for every block, whatever the spec says
    n1, n0, m1, m0 = b1, b0 * sample_time_s - b1, a1, a0 * sample_time_s - a1
    c1, c0, pole = n1 / m1, n0 / m1, m0 / m1
    return loop._FirstOrder(pole, c0 - c1 * pole, c1)

loop._discretise = forward_euler
from tuner.cli.app import main
sys.exit(main(sys.argv[1:]))
"""


def test_a_wrong_discretisation_in_the_design_model_is_caught(tmp_path, capsys):
    spec_path = write_small_spec(tmp_path / "small.yaml", discretization="tustin")
    directory = tmp_path / "results"
    tuned = _python(_FORWARD_EULER_DESIGN, "tune", str(spec_path), "-o", str(directory))
    assert tuned.returncode == 0, tuned.stdout[-2000:]  # the wrong model believes every spec holds
    assert main(["check", str(spec_path), str(directory), "--json"]) == 1
    document = json.loads(capsys.readouterr().out)
    points = [point for model in document["models"] for point in model["points"]]
    failing = {name for point in points for name, ok in point["pass"].items() if not ok}
    # tuned to the edge of Ms <= 1.8 on the wrong loop; the Tustin loop the spec describes misses it
    assert "max_sensitivity" in failing


_FORWARD_EULER_FEEDFORWARD = _FORWARD_EULER_DESIGN.replace(
    "    # the bug: s = (z - 1) / Ts for every block, whatever the spec says\n",
    "    if a0 != 1:  # the PI blocks are right\n        return original(b1, b0, a1, a0, sample_time_s, method)\n"
    "    # the bug: s = (z - 1) / Ts in the feed-forward filter (tau_f s + 1 below)\n",
).replace("import tuner.model.loop as loop\n", "import tuner.model.loop as loop\noriginal = loop._discretise\n")


# the small spec's tuned gains before the margin rule (specs.min_margin_pct): their feed-forward
# filter is as short as the bounds allow (tau_f = 5 Ts), so a wrong discretisation of it shows
# in the lateral peak; they hold every spec with no margin to spare
_SHORT_FILTER = {"kp1": 2.922938798, "ki1": 9.885332843, "kp2": 0.693481796, "ki2": 14.85922887, "tau_f_s": 0.05}


def test_a_wrong_feedforward_filter_is_caught_though_every_spec_holds(tmp_path, capsys):
    data = small_spec_data()  # backward Euler
    data["specs"]["min_margin_pct"] = 0.0  # the finding looked for is the filter's, not the margin's
    spec_path = write_small_spec(tmp_path / "small.yaml", data)
    directory = _gains_file(tmp_path / "results", spec_path, _SHORT_FILTER)
    # the design model's figures of these gains, as `tune` would write them to figures.json
    analyzed = _python(
        _FORWARD_EULER_FEEDFORWARD, "analyze", str(spec_path), "--gains", str(directory / "gains.yaml"), "--json"
    )
    assert analyzed.returncode == 0, analyzed.stderr
    (directory / "figures.json").write_text(analyzed.stdout)
    assert main(["check", str(spec_path), str(directory), "--json"]) == 1
    captured = capsys.readouterr()
    assert all(model["pass"] for model in json.loads(captured.out)["models"])  # every spec holds in both models
    [finding] = json.loads(captured.out)["findings"]
    assert "figures.json: lateral_peak_mm at 12 km/h on R = 50 m" in finding
    assert finding in captured.err


def test_the_right_design_model_agrees_with_the_gate(tmp_path, capsys):
    spec_path = write_small_spec(tmp_path / "small.yaml")
    directory = _gains_file(tmp_path / "results", spec_path, _SMALL_TUNED)
    assert main(["analyze", str(spec_path), "--gains", str(directory / "gains.yaml"), "--json"]) == 0
    (directory / "figures.json").write_text(capsys.readouterr().out)
    assert main(["check", str(spec_path), str(directory), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["findings"] == []


# -- the committed results pass the gate ------------------------------------------------------


def _committed_specs() -> list[Path]:
    """Every spec in specs/ with its own results directory (a route spec is checked by
    ``tuner route``, tests/runtime/test_dask.py and tests/gate/test_route.py)."""
    chosen = []
    for path in sorted((ROOT / "specs").glob("*.yaml")):
        if not yaml.safe_load(path.read_text(encoding="utf-8"))["track"].get("route_file"):
            chosen.append(path)
    return chosen


@pytest.mark.long
@pytest.mark.parametrize("spec_path", _committed_specs(), ids=lambda path: path.stem)
def test_every_committed_results_directory_passes_the_gate(spec_path, tmp_path):
    # CI's gate: `tuner check SPEC results/NAME` of every spec, exit 0 (the dense speeds,
    # every model, the box certificate), in a subprocess as a user runs it, on a copy of
    # the checkout's specs and results (the check stores check.json in DIR).
    # With relative paths from the copy's root, as the README runs it: the check.json it
    # stores names results/NAME/gains.yaml, so the committed one comes out the same bytes
    name = yaml.safe_load(spec_path.read_text(encoding="utf-8"))["name"]
    shutil.copytree(ROOT / "specs", tmp_path / "specs")
    directory = tmp_path / "results" / name
    shutil.copytree(ROOT / "results" / name, directory)
    committed = (directory / "check.json").read_bytes() if (directory / "check.json").exists() else None
    spec_argument = str(spec_path.relative_to(ROOT))
    completed = run_tuner("check", spec_argument, f"results/{name}", cwd=tmp_path, timeout=1200)
    assert completed.returncode == 0, completed.stdout[-3000:] + completed.stderr
    if committed is not None:  # the committed record is the one this check stores
        assert (directory / "check.json").read_bytes() == committed

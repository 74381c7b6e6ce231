"""The margins a commissioning engineer checks: the outer loop's own Ms, the inner loop's
alone and the delay margin at the plant input (docs/figures.md, the margins).

Each figure is computed three times: by the design model (:mod:`tuner.model.evaluate`,
CasADi on the unit circle), by the gate (:mod:`tuner.gate.linear`, python-control's
blocks evaluated point by point) and here, from python-control's own transfer-function
algebra (``feedback`` and products of the sampled blocks), refined with scipy. The
gains: the paper's eq. 20 (specs/t2000.yaml's controller.gains) and a tuned-looking set
(results/t2000's gains, rounded), at 6, 12 and 18 km/h.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import control
import numpy as np
import pytest
import yaml
from scipy.optimize import brentq, minimize_scalar

from tests.helpers import T2000_GAINS, run_tuner, variant
from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.core.errors import SpecError
from tuner.gate.linear import frequency_figures
from tuner.model.evaluate import design_plant, evaluate, gain_vector, spectral_radius
from tuner.model.loop import loop_model
from tuner.spec.schema import Spec, load_spec

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SPEC = ROOT / "specs" / "t2000.yaml"
COMMITTED_GAINS = T2000_GAINS  # frozen (tests/data/README.md)
TUNED = {"kp1": 1.2983, "ki1": 2.5182, "kp2": 0.25399, "ki2": 18.8405, "tau_f_s": 0.05}
AGREEMENT = 1e-6  # relative: design model, gate and this file's python-control; measured 2e-14 at most
FIGURES = ("outer_max_sensitivity", "inner_max_sensitivity", "delay_margin_s")


@pytest.fixture(scope="module")
def spec() -> Spec:
    return load_spec(DEFAULT_SPEC)


def _refined_peak(response, omegas: np.ndarray) -> float:
    """The largest of ``response`` (a function of omega, rad/s) near its largest grid value,
    by scipy's bounded Brent search between the grid neighbours."""
    values = response(omegas)
    index = int(np.argmax(values))
    low, high = omegas[max(index - 1, 0)], omegas[min(index + 1, omegas.size - 1)]
    found = minimize_scalar(
        lambda w: -response(np.array([w]))[0], bounds=(low, high), method="bounded", options={"xatol": 1e-12}
    )
    return max(float(values[index]), -float(found.fun))


def python_control_margins(spec: Spec, gains: dict[str, float], speed_kmh: float) -> dict[str, float]:
    """The three figures from python-control's transfer-function algebra.

    ``L_y = C1 P_y feedback(z^-d C2, P_theta)`` (the outer loop broken at the lateral
    reading, the inner loop closed), ``L_i = z^-d C2 P_theta`` (the inner loop alone),
    ``L = z^-d C2 (C1 P_y + P_theta)`` (the plant input); the delay margin the smallest
    over the gain crossovers of ``L`` of ``angle(-L)`` in ``[0, 2 pi)`` over the crossover.
    """
    ts, delay_samples = spec.controller.sample_time_s, spec.controller.delay_samples
    tau, lever, offset = spec.actuator.time_constant_s, spec.vehicle.lever_m, spec.vehicle.sensor_offset_m
    speed = speed_kmh / 3.6
    angle = control.sample_system(control.tf([1.0], [lever * tau, lever]), ts, method="zoh")
    lateral = control.sample_system(control.tf([offset, speed], [lever * tau, lever, 0.0]), ts, method="zoh")
    delay = control.tf([1.0], [1.0] + [0.0] * delay_samples, ts)
    outer = control.sample_system(control.tf([gains["kp1"], gains["ki1"]], [1.0, 0.0]), ts, method="backward_diff")
    inner = control.sample_system(control.tf([gains["kp2"], gains["ki2"]], [1.0, 0.0]), ts, method="backward_diff")
    measurement = outer * control.feedback(delay * inner, angle) * lateral
    inner_loop = delay * inner * angle
    plant_input = delay * inner * (outer * lateral + angle)
    assert np.max(np.abs(control.feedback(inner_loop, 1).poles())) < 1  # the inner loop is stable alone

    def at(system):
        return lambda omegas: system(np.exp(1j * np.asarray(omegas) * ts))

    omegas = np.geomspace(1e-3, math.pi / ts, 20_000)
    loop = at(plant_input)
    magnitude = np.abs(loop(omegas))
    delays = []
    for index in np.nonzero(np.diff(np.sign(magnitude - 1)))[0]:
        crossover = brentq(lambda w: abs(loop(w)) - 1, omegas[index], omegas[index + 1], xtol=1e-14, rtol=1e-15)
        delays.append((np.angle(-loop(crossover)) % (2 * math.pi)) / crossover)
    return {
        "outer_max_sensitivity": _refined_peak(lambda w: np.abs(1 / (1 + at(measurement)(w))), omegas),
        "inner_max_sensitivity": _refined_peak(lambda w: np.abs(1 / (1 + at(inner_loop)(w))), omegas),
        "delay_margin_s": min(delays),
    }


CASES = [("eq. 20", None, 6.0), ("tuned", TUNED, 6.0), ("tuned", TUNED, 12.0), ("tuned", TUNED, 18.0)]


@pytest.mark.parametrize(("name", "gains", "speed_kmh"), CASES, ids=[f"{c[0]}-{c[2]:g}" for c in CASES])
def test_each_figure_is_python_controls_in_the_design_model_and_the_gate(spec, name, gains, speed_kmh):
    gains = dict(spec.controller.gains) if gains is None else gains
    expected = python_control_margins(spec, gains, speed_kmh)
    designed = evaluate(spec, gains, speeds_kmh=[speed_kmh]).points[0]
    gated = frequency_figures(spec, gains, speed_kmh)
    for key in FIGURES:
        assert getattr(designed, key) == pytest.approx(expected[key], rel=AGREEMENT), key
        assert gated[key] == pytest.approx(expected[key], rel=AGREEMENT), key
        assert getattr(designed, key) == pytest.approx(gated[key], rel=AGREEMENT), key
    # the numbers as measured on specs/t2000.yaml (tau = 0.023 s): eq. 20 at 6 km/h 1.0522,
    # 1.3634, 126.41 ms; the tuned set at 18 km/h 1.2343, 1.3824, 24.397 ms
    measured = {
        ("eq. 20", 6.0): (1.05219, 1.36337, 0.126414),
        ("tuned", 18.0): (1.23426, 1.38241, 0.0243971),
    }.get((name, speed_kmh))
    if measured is not None:
        assert [getattr(designed, key) for key in FIGURES] == pytest.approx(measured, rel=1e-5)


def test_the_delay_margin_is_the_dead_time_the_loop_stands(spec):
    # One more period of computational delay is exactly Ts more dead time before the plant
    # (z^-1 is exp(-j omega Ts) on the unit circle): the delay margin falls by Ts each time,
    # and the loop turns unstable once the added periods pass it (24.40 ms, 2.44 periods:
    # stable with 2 more, unstable with 3).
    ts = spec.controller.sample_time_s
    nominal = evaluate(spec, TUNED, speeds_kmh=[18]).points[0].delay_margin_s
    radii = {}
    for delay in (2, 3, 4):
        delayed = variant(spec, controller={"delay_samples": delay})
        point = evaluate(delayed, TUNED, speeds_kmh=[18]).points[0]
        model = loop_model(delayed.controller)
        radii[delay] = spectral_radius(model, gain_vector(model, TUNED), design_plant(delayed, 18))
        if radii[delay] < 1:
            assert point.delay_margin_s == pytest.approx(nominal - (delay - 1) * ts, rel=1e-9)
        else:
            assert point.delay_margin_s == 0.0 and point.checks["stable"] is False
    assert nominal / ts == pytest.approx(2.4397, abs=1e-3)
    assert radii[2] < 1 and radii[3] < 1 < radii[4]


def test_series_reports_its_one_loop_and_refuses_an_inner_limit(spec, tmp_path):
    # series closes one loop: broken at the lateral reading its return ratio is the one at
    # the plant input (a single loop has one), so the outer figure is Ms, and there is no
    # inner loop to have an Ms of its own
    series = variant(spec, controller={"topology": "series"})
    point = evaluate(series, TUNED, speeds_kmh=[12]).points[0]
    assert point.outer_max_sensitivity == pytest.approx(point.max_sensitivity, rel=1e-12)
    assert point.inner_max_sensitivity is None
    gated = frequency_figures(series, TUNED, 12)
    assert gated["inner_max_sensitivity"] is None
    assert gated["outer_max_sensitivity"] == pytest.approx(point.outer_max_sensitivity, rel=AGREEMENT)
    assert gated["delay_margin_s"] == pytest.approx(point.delay_margin_s, rel=AGREEMENT)
    data = series.model_dump(mode="json")
    data["specs"]["max_inner_sensitivity"] = 1.5
    with pytest.raises(ValueError, match=r"specs\.max_inner_sensitivity: only a cascade"):
        Spec.model_validate(data)
    path = tmp_path / "series.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    with pytest.raises(SpecError, match=r"specs\.max_inner_sensitivity"):
        load_spec(path)


LIMITS = {"max_outer_sensitivity": 1.2, "max_inner_sensitivity": 1.3, "min_delay_margin_s": 0.05}
"""Each beyond what the tuned set reaches at 18 km/h (1.234, 1.382 and 24.4 ms): all three fail."""


def _limited_spec(directory: Path, limits: dict[str, float]) -> Path:
    """specs/t2000.yaml at 18 km/h alone with one gain set (no schedule, no speed changes, no
    robustness box: the nominal and harsh models only), the tuned set as its gains, and
    ``limits`` added to its specs."""
    data = yaml.safe_load(DEFAULT_SPEC.read_text(encoding="utf-8"))
    data.pop("robustness")
    data["track"].pop("speed_changes")
    data["operating"] = {"speeds_kmh": [18]}
    data["controller"]["gains"] = dict(TUNED)
    data["specs"].update(limits)
    directory.mkdir()
    path = directory / "t2000.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def test_a_failing_limit_fails_analyze_and_check(tmp_path):
    unlimited = run_tuner("analyze", str(_limited_spec(tmp_path / "unlimited", {})), "--json", cwd=tmp_path)
    assert unlimited.returncode == 0, unlimited.stderr
    for point in json.loads(unlimited.stdout)["points"]:  # reported, not judged, without a limit
        assert {"outer_sensitivity", "inner_sensitivity", "delay_margin"}.isdisjoint(point["pass"])
        assert point["outer_max_sensitivity"] == pytest.approx(1.23426, rel=1e-5)
    spec_path = _limited_spec(tmp_path / "limited", LIMITS)
    analyzed = run_tuner("analyze", str(spec_path), "--json", cwd=tmp_path)
    assert analyzed.returncode == 0, analyzed.stderr  # analyze reports; it always exits 0
    document = json.loads(analyzed.stdout)
    assert document["pass"] is False
    for point in document["points"]:
        assert point["pass"]["outer_sensitivity"] is False
        assert point["pass"]["inner_sensitivity"] is False
        assert point["pass"]["delay_margin"] is False
        assert point["delay_margin_s"] == pytest.approx(0.0243971, rel=1e-5)
    assert document["worst"]["delay_margin_s"] == pytest.approx(0.0243971, rel=1e-5)
    printed = run_tuner("analyze", str(spec_path), cwd=tmp_path)
    assert printed.returncode == 0
    flat = " ".join(printed.stdout.split())
    assert "delay margin >= 0.05 s" in flat and "outer-loop Ms <= 1.2" in flat and "inner-loop Ms <= 1.3" in flat
    failing = flat.split("specs not met:")[1]
    assert all(name in failing for name in ("delay_margin", "inner_sensitivity", "outer_sensitivity"))
    assert "worst margins: outer-loop Ms 1.234, inner-loop Ms 1.382, delay margin 24.4 ms" in flat

    record = yaml.safe_load(COMMITTED_GAINS.read_text(encoding="utf-8"))
    for key in ("schedule", "schedule_record"):
        record.pop(key, None)
    record["gains"] = dict(TUNED)
    record["spec_sha256"] = hashlib.sha256(spec_path.read_bytes()).hexdigest()
    results = tmp_path / "limited" / "results"
    results.mkdir()
    (results / "gains.yaml").write_text(yaml.safe_dump(record, sort_keys=False), encoding="utf-8")
    checked = run_tuner("check", str(spec_path), str(results), "--json", cwd=tmp_path)
    assert checked.returncode == 1, checked.stdout + checked.stderr
    nominal = next(model for model in json.loads(checked.stdout)["models"] if model["name"] == "nominal")
    for point in nominal["points"]:
        assert point["pass"]["delay_margin"] is False and point["margins"]["delay_margin"] < 0
        assert point["pass"]["outer_sensitivity"] is False and point["pass"]["inner_sensitivity"] is False
        assert point["delay_margin_s"] == pytest.approx(0.0243971, rel=1e-5)


def test_the_tune_holds_the_loops_own_ms_by_rows(tmp_path):
    # The small spec (tests/helpers/small_spec.py) in cascade, tuned without these limits, ends
    # at an outer-loop Ms of 1.314 and an inner-loop Ms of 1.363 (measured); with 1.25
    # and 1.3 the NLP's rows on |S_outer|^2 and |S_inner|^2 hold both, the outer at its
    # limit less specs.min_margin_pct, and the figures code and the gate agree.
    data = small_spec_data(topology="cascade")
    data["specs"].update(max_outer_sensitivity=1.25, max_inner_sensitivity=1.3)
    spec_path = write_small_spec(tmp_path / "small.yaml", data)
    tuned = run_tuner("tune", str(spec_path), "-o", str(tmp_path / "out"), cwd=tmp_path)
    assert tuned.returncode == 0, tuned.stdout + tuned.stderr
    [point] = json.loads((tmp_path / "out" / "figures.json").read_text(encoding="utf-8"))["points"]
    assert point["pass"]["outer_sensitivity"] and point["pass"]["inner_sensitivity"]
    assert point["outer_max_sensitivity"] <= 1.25 * (1 - 0.005) * (1 + 1e-6)
    assert point["inner_max_sensitivity"] <= 1.3 * (1 - 0.005) * (1 + 1e-6)
    assert point["outer_max_sensitivity"] == pytest.approx(1.25 * (1 - 0.005), rel=1e-3)  # the row binds
    checked = run_tuner("check", str(spec_path), str(tmp_path / "out"), cwd=tmp_path)
    assert checked.returncode == 0, checked.stdout + checked.stderr

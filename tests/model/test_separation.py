"""The bandwidth ratio as loop separation, the peak of |T_outer| and the slowest decay.

docs/figures.md: the ratio's outer bandwidth is the highest -3 dB crossing of
|T_outer| from above (Skogestad and Postlethwaite, *Multivariable Feedback Control*,
section 2.4.5) under ``specs.bandwidth_definition: separation`` (the default), its first
crossing under ``first_crossing`` (python-control's ``bandwidth()``, the paper's). The
reference numbers come from the committed ``results/t2000`` schedule, whose |T_outer|
dips below -3 dB and comes back above it, and from the paper's eq. 20 gains; each is
computed twice, by the design path (:mod:`tuner.model.evaluate`, CasADi) and the independent
one (:mod:`tuner.gate.linear`, python-control), and checked by a third means where
there is one (a brute-force scan, a closed form).
"""

from __future__ import annotations

import hashlib
import math
import re
from pathlib import Path

import control
import numpy as np
import pytest
import yaml

from tests.helpers import T2000_GAINS, run_tuner, variant, write_spec_variant
from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.core.errors import SpecError
from tuner.design.schedule import gains_at_bounds
from tuner.gate.linear import closed_loop_radius, continuous_bandwidths, frequency_figures
from tuner.model.evaluate import design_plant, evaluate, gain_vector
from tuner.model.loop import loop_model
from tuner.results.interpolation import interpolate
from tuner.spec.schema import Spec, load_spec
from tuner.spec.verdicts import spec_margins

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SPEC = ROOT / "specs" / "t2000.yaml"
COMMITTED_GAINS = T2000_GAINS  # frozen (tests/data/README.md)
HALF_POWER = 1 / math.sqrt(2)
RESURGING_KMH = 8.5  # |T_outer| first crosses -3 dB at 5.5 rad/s, is above it again up to ~96 rad/s
AGREEMENT = 1e-6  # relative, figures.py against linear_check.py; measured 3e-9 (first), 1e-9 (last), 1e-10 (inner)


BEFORE = ROOT / "tests" / "data" / "t2000_series_first_crossings.yaml"  # a series schedule read by first crossings


def committed_schedule() -> list[dict[str, float]]:
    """A series schedule of t2000 (tests/data): it holds [5, 10] by first crossings only."""
    return yaml.safe_load(BEFORE.read_text(encoding="utf-8"))["schedule"]


@pytest.fixture(scope="module")
def spec() -> Spec:
    """specs/t2000.yaml read by the tool's default definition, separation (the spec itself
    names first_crossing)."""
    return variant(load_spec(DEFAULT_SPEC), specs={"bandwidth_definition": "separation"})


def with_definition(spec: Spec, definition: str) -> Spec:
    return variant(spec, specs={"bandwidth_definition": definition})


def test_default_definition_is_separation(spec):
    # a spec that does not name the definition gets separation; specs/t2000.yaml names
    # none (it reads the ratio as separation, with its reason in the spec's comments),
    # and naming first_crossing (the paper's letter) is read as written
    data = yaml.safe_load(DEFAULT_SPEC.read_text(encoding="utf-8"))
    assert "bandwidth_definition" not in data["specs"]
    default = Spec.model_validate(data)
    assert default.specs.bandwidth_definition == "separation"
    assert default.specs.slowest_decay_s == 20.0
    assert default.specs.max_complementary_sensitivity is None
    assert load_spec(DEFAULT_SPEC).specs.bandwidth_definition == "separation"
    data["specs"]["bandwidth_definition"] = "first_crossing"
    assert Spec.model_validate(data).specs.bandwidth_definition == "first_crossing"


@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [
        ("bandwidth_definition", "highest", "specs.bandwidth_definition"),
        ("max_complementary_sensitivity", 0.9, "specs.max_complementary_sensitivity"),
        ("slowest_decay_s", "20", "specs.slowest_decay_s"),
        ("slowest_decay_ss", 20.0, "specs.slowest_decay_ss"),  # misspelled: unknown keys are errors
    ],
)
def test_new_spec_fields_are_validated(tmp_path, key, value, expected):
    path = write_spec_variant(tmp_path / "bad.yaml", {f"specs.{key}": value})
    with pytest.raises(SpecError) as raised:
        load_spec(path)
    message = str(raised.value)
    assert "\n" not in message and expected in message, message


def test_last_crossing_of_a_resurging_outer_loop(spec):
    gains = interpolate(committed_schedule(), RESURGING_KMH)
    separation = evaluate(spec, gains, speeds_kmh=[RESURGING_KMH]).points[0]
    paper = evaluate(with_definition(spec, "first_crossing"), gains, speeds_kmh=[RESURGING_KMH]).points[0]
    # first crossing 5.5 rad/s, |T_outer| above -3 dB again up to ~96 rad/s, inner ~50.8 rad/s
    # (measured: 5.52744, 96.3108, 50.7909)
    assert separation.outer_first_crossing_rad_s == pytest.approx(5.5274, rel=1e-4)
    assert separation.outer_last_crossing_rad_s == pytest.approx(96.311, rel=1e-4)
    assert separation.inner_bandwidth_rad_s == pytest.approx(50.791, rel=1e-4)
    assert separation.outer_last_crossing_rad_s > separation.inner_bandwidth_rad_s  # not separated at all
    # the definitions pick their crossing; the first one is today's figure under both
    assert separation.outer_bandwidth_rad_s == separation.outer_last_crossing_rad_s
    assert paper.outer_bandwidth_rad_s == paper.outer_first_crossing_rad_s == separation.outer_first_crossing_rad_s
    # separation: inner / last = 0.527; first crossing: inner / first = 9.19, inside the window
    assert 0.5 < separation.bandwidth_ratio < 0.8
    assert 5 <= paper.bandwidth_ratio <= 10
    assert separation.checks["bandwidth_ratio"] is False and paper.checks["bandwidth_ratio"] is True
    # the independent path, python-control on its own grid, finds the same crossings
    for definition, point in (("separation", separation), ("first_crossing", paper)):
        ours = frequency_figures(with_definition(spec, definition), gains, RESURGING_KMH)
        for key in ("inner_bandwidth_rad_s", "outer_first_crossing_rad_s", "outer_last_crossing_rad_s"):
            assert ours[key] == pytest.approx(getattr(point, key), rel=AGREEMENT), key
        assert ours["outer_bandwidth_rad_s"] == pytest.approx(point.outer_bandwidth_rad_s, rel=AGREEMENT)
        assert ours["max_complementary_sensitivity"] == pytest.approx(point.max_complementary_sensitivity, rel=1e-6)


def test_last_crossing_is_where_a_brute_force_scan_leaves_minus_3_db(spec):
    # A third means: the design model's own |T_outer| on a dense linear grid (not the
    # figures' log grid, not brentq). It leaves -3 dB at the first crossing, rises above
    # it again (measured: at 51.1 rad/s, past the inner bandwidth) and leaves it for
    # good at the last, up to Nyquist.
    gains = interpolate(committed_schedule(), RESURGING_KMH)
    model = loop_model(spec.controller)
    vector, plant = gain_vector(model, gains), design_plant(spec, RESURGING_KMH)
    point = evaluate(spec, gains, speeds_kmh=[RESURGING_KMH]).points[0]
    nyquist = math.pi / spec.controller.sample_time_s
    omegas = np.linspace(0.01, nyquist, 40_000)
    step = omegas[1] - omegas[0]
    outer = np.sqrt(np.array(model.frequency_map(omegas.size)(vector, plant, omegas[None, :])[3]).ravel())
    above = outer >= HALF_POWER
    changes = np.nonzero(np.diff(above.astype(int)))[0]
    assert [bool(above[i]) for i in changes] == [True, False, True]  # down, up, down
    down, up, last = omegas[changes]
    assert down == pytest.approx(point.outer_first_crossing_rad_s, abs=step)
    assert point.inner_bandwidth_rad_s < up == pytest.approx(51.1, abs=0.1)
    assert last == pytest.approx(point.outer_last_crossing_rad_s, abs=step)


def test_max_complementary_sensitivity_is_checked_when_bounded(spec):
    # at 18 km/h |T_outer| comes back up to 1.25 at ~103 rad/s (measured 1.24847)
    gains = interpolate(committed_schedule(), 18)
    unbounded = evaluate(spec, gains, speeds_kmh=[18]).points[0]
    assert unbounded.max_complementary_sensitivity == pytest.approx(1.2485, rel=1e-4)
    assert "max_complementary_sensitivity" not in unbounded.checks
    bounded = variant(spec, specs={"max_complementary_sensitivity": 1.2})
    point = evaluate(bounded, gains, speeds_kmh=[18]).points[0]
    assert point.checks["max_complementary_sensitivity"] is False
    assert spec_margins(bounded, point)["max_complementary_sensitivity"] == pytest.approx(
        (1.2 - 1.24847) / 1.2, rel=1e-3
    )


def separation_spec_text(**changes: str) -> str:
    """specs/t2000.yaml without its robustness section (nominal and harsh models only),
    with ``specs`` keys added after the ratio window. The schedule these texts check
    (tests/data/t2000_series_first_crossings.yaml) was designed with the blocks in series, but
    series closes one loop and has no ratio: its gains are read in the spec's cascade,
    where the fixture's tests above measure its crossings."""
    text = DEFAULT_SPEC.read_text(encoding="utf-8")
    text = re.sub(r"^robustness:\n(?:[ #].*\n?)*", "", text, flags=re.MULTILINE)
    assert "  topology: cascade\n" in text
    # the tool's default definition unless a change names one (specs/t2000.yaml names first_crossing)
    text = re.sub(r"^  bandwidth_definition: .*\n", "", text, flags=re.MULTILINE)
    changes = {"bandwidth_definition": "separation", **changes}
    added = "".join(f"  {key}: {value}\n" for key, value in changes.items())
    assert "  bandwidth_ratio: [5, 10]\n" in text and not re.search(r"^robustness:", text, flags=re.MULTILINE)
    return text.replace("  bandwidth_ratio: [5, 10]\n", "  bandwidth_ratio: [5, 10]\n" + added)


def results_with(directory: Path, spec_text: str, record: dict) -> tuple[Path, Path]:
    """A spec file and a results directory whose gains.yaml holds ``record`` with the spec's
    sha256 (and the cascade topology of :func:`separation_spec_text`)."""
    directory.mkdir()
    spec_path = directory / "t2000.yaml"
    spec_path.write_text(spec_text, encoding="utf-8")
    record = dict(record, spec_sha256=hashlib.sha256(spec_path.read_bytes()).hexdigest(), topology="cascade")
    record["controller"] = dict(record["controller"], topology="cascade")
    results = directory / "results"
    results.mkdir()
    (results / "gains.yaml").write_text(yaml.safe_dump(record, sort_keys=False), encoding="utf-8")
    return spec_path, results


def nominal_failures(output: str) -> str:
    """The nominal model's verdict line, rich's wrapping undone."""
    flat = " ".join(output.split())
    found = re.search(r"nominal: (.*?)(?: nominal: points| harsh:)", flat)
    assert found is not None, flat
    return found.group(1)


def test_one_gain_set_whose_outer_loop_resurges_fails_check_on_the_ratio(tmp_path):
    # The series schedule of tests/data/t2000_series_first_crossings.yaml at 8.5 km/h as one
    # gain set, in the cascade, checked at 8.5 km/h only: under separation inner / last =
    # 0.527 fails [5, 10]; under first_crossing the same bytes of gains pass (9.19). The
    # limits the series design does not hold in the cascade are raised out of the way
    # (measured by the check: the decay 170 s, the lateral peak 23.1 mm on R = 20 m, Ms
    # 2.469), so the ratio is the only difference. (The committed cascade does not
    # resurge: 7.64 by either definition.)
    record = yaml.safe_load(COMMITTED_GAINS.read_text(encoding="utf-8"))
    record.pop("schedule")
    record["gains"] = interpolate(committed_schedule(), RESURGING_KMH)
    record.pop("schedule_record", None)
    completed = {}
    for definition in ("separation", "first_crossing"):
        text = separation_spec_text(bandwidth_definition=definition, slowest_decay_s="1000")
        text = re.sub(r"^  schedule_step_kmh: .*\n", "", text, flags=re.MULTILINE)
        # the speed-change runs (through 6 to 18 km/h) lie outside the one speed checked
        text = re.sub(r"^  speed_changes:\n(?:    .*\n)*", "", text, flags=re.MULTILINE)
        text = text.replace("speeds_kmh: [6, 12, 18]", f"speeds_kmh: [{RESURGING_KMH}]")
        text = re.sub(r"^  lateral_peak_mm: 8.0 ", "  lateral_peak_mm: 25.0 ", text, flags=re.MULTILINE)
        text = re.sub(r"^  max_sensitivity: 1.8\n", "  max_sensitivity: 2.6\n", text, flags=re.MULTILINE)
        assert "lateral_peak_mm: 25.0" in text and "max_sensitivity: 2.6" in text
        spec_path, results = results_with(tmp_path / definition, text, record)
        completed[definition] = run_tuner("check", str(spec_path), str(results), cwd=tmp_path)
    separated = completed["separation"]
    assert separated.returncode == 1, separated.stdout + separated.stderr
    verdict = nominal_failures(separated.stdout)
    assert "bandwidth_ratio" in verdict and "slowest_decay" not in verdict, verdict
    assert completed["first_crossing"].returncode == 0, completed["first_crossing"].stdout


@pytest.mark.long
def test_committed_schedule_fails_check_on_the_ratio_and_the_decay(tmp_path):
    # The series schedule of tests/data/t2000_series_first_crossings.yaml, read in the cascade,
    # resurges past inner / 5 at every speed (inner / last crossing 0.53 to 0.78, the
    # design model); tuner check, judging the ratio by the default separation, fails it,
    # and on the slowest decay (2212 s at 18 km/h, rho = 0.999995). Robustness section
    # removed: nominal and harsh only, for time.
    record = yaml.safe_load(COMMITTED_GAINS.read_text(encoding="utf-8"))
    record["schedule"] = committed_schedule()
    record["gains"] = {key: value for key, value in record["schedule"][-1].items() if key != "speed_kmh"}
    spec_path, results = results_with(tmp_path / "committed", separation_spec_text(), record)
    completed = run_tuner("check", str(spec_path), str(results), cwd=tmp_path)
    assert completed.returncode == 1, completed.stdout + completed.stderr
    verdict = nominal_failures(completed.stdout)
    assert "bandwidth_ratio" in verdict and "slowest_decay" in verdict, verdict
    assert "check failed" in completed.stdout


PAPER_SPEEDS_KMH = (6, 12, 18)


def test_paper_gains_under_both_definitions(spec):
    # The eq. 20 gains (specs/t2000.yaml controller.gains). Their |T_outer| rolls off
    # monotonically past its crossing, so the two definitions agree at every speed.
    rows = []
    for speed in PAPER_SPEEDS_KMH:
        points = {
            d: evaluate(with_definition(spec, d), spec.controller.gains, speeds_kmh=[speed]).points[0]
            for d in ("separation", "first_crossing")
        }
        continuous = continuous_bandwidths(spec, spec.controller.gains, speed)
        rows.append((speed, points, continuous))
        first, last = points["first_crossing"], points["separation"]
        assert last.outer_last_crossing_rad_s == pytest.approx(first.outer_first_crossing_rad_s, rel=1e-9)
        assert last.bandwidth_ratio == pytest.approx(first.bandwidth_ratio, rel=1e-9)
        assert continuous["outer_last_crossing_rad_s"] == pytest.approx(continuous["outer_first_crossing_rad_s"])
        print(
            f"paper gains at {speed} km/h: discrete loop inner {first.inner_bandwidth_rad_s:.4f}, outer first "
            f"{first.outer_first_crossing_rad_s:.4f}, last {last.outer_last_crossing_rad_s:.4f} rad/s; ratio "
            f"first_crossing {first.bandwidth_ratio:.4f}, separation {last.bandwidth_ratio:.4f}; continuous inner "
            f"{continuous['inner_bandwidth_rad_s']:.4f}, outer first {continuous['outer_first_crossing_rad_s']:.4f}, "
            f"last {continuous['outer_last_crossing_rad_s']:.4f}"
        )
    speed, points, continuous = rows[0]
    # paper section 4, eq. 20 at 6 km/h: 7.36 rad/s inner, 0.98 outer, first crossings of
    # the continuous loop; ours 7.3596 and 0.9498 (3.1% low: tests/gate/test_independent.py)
    assert continuous["inner_bandwidth_rad_s"] == pytest.approx(7.36, rel=0.005)
    assert continuous["outer_first_crossing_rad_s"] == pytest.approx(0.98, rel=0.04)
    # the discrete loop (Ts = 10 ms, one period of delay), measured: ratio 8.579 at 6,
    # 4.941 at 12, 3.431 at 18 km/h, by either definition
    measured = {6: 8.5792, 12: 4.9412, 18: 3.4306}
    for speed, points, _ in rows:
        assert points["separation"].bandwidth_ratio == pytest.approx(measured[speed], rel=1e-4)


def control_decay_s(spec: Spec, gains: dict[str, float], speed_kmh: float) -> float:
    """``-Ts / ln(rho)`` with ``rho`` the largest modulus of numpy's eigenvalues of the
    closed loop python-control assembles (:func:`tuner.gate.linear.closed_loop_radius`)."""
    radius = closed_loop_radius(spec, gains, speed_kmh, spec.actuator.time_constant_s)
    return -spec.controller.sample_time_s / math.log(radius)


def test_slowest_decay_against_python_control_and_a_closed_form(spec):
    ts = spec.controller.sample_time_s
    # in series, as the paper analyses eq. 20 (in the cascade the slowest mode is a loop's)
    spec = variant(spec, controller={"topology": "series"})
    # the eq. 20 gains: the slowest mode is the feed-forward filter's own pole, 1/(tau_f s
    # + 1) by backward Euler: z = tau_f / (tau_f + Ts), so -Ts / ln(z) = 3.00500 s (tau_f = 3 s)
    closed_form_s = -ts / math.log(3.0 / (3.0 + ts))
    for speed in PAPER_SPEEDS_KMH:
        point = evaluate(spec, spec.controller.gains, speeds_kmh=[speed]).points[0]
        assert point.slowest_decay_s == pytest.approx(closed_form_s, rel=1e-9)
        assert point.slowest_decay_s == pytest.approx(control_decay_s(spec, spec.controller.gains, speed), rel=1e-6)
        assert point.checks["slowest_decay"] is True
    # the filter pole alone, by python-control, is the same number
    filter_pole = control.sample_system(control.tf([1.0], [3.0, 1.0]), ts, method="backward_diff").poles()
    assert -ts / math.log(abs(filter_pole[0])) == pytest.approx(closed_form_s, rel=1e-12)


def test_committed_design_fails_the_slowest_decay(spec):
    # the series schedule's largest spectral radius is 0.999995 (18 km/h):
    # a 2212 s mode, an outer integrator almost gone; every speed is beyond 20 s
    schedule = committed_schedule()
    for speed in PAPER_SPEEDS_KMH:
        gains = interpolate(schedule, speed)
        point = evaluate(spec, gains, speeds_kmh=[speed]).points[0]
        assert point.slowest_decay_s == pytest.approx(control_decay_s(spec, gains, speed), rel=1e-4)
        assert point.slowest_decay_s > 20 and point.checks["slowest_decay"] is False
        assert point.slowest_decay_s == pytest.approx(-spec.controller.sample_time_s / math.log(point.spectral_radius))
    top = evaluate(spec, interpolate(schedule, 18), speeds_kmh=[18]).points[0]
    assert top.spectral_radius == pytest.approx(0.999995, abs=1e-6)
    assert top.slowest_decay_s > 2000


# -- gains at the bounds of the search box ------------------------------------------


def test_gains_at_bounds_name_the_committed_ki1(spec):
    # the series schedule's ki1 sits at 1.04 times its lower bound (0.001) at
    # 18 km/h (measured 0.001037866); nothing else of its 7 breakpoints is within 5%
    found = gains_at_bounds(spec.gain_bounds(), committed_schedule())
    assert [(f.speed_kmh, f.gain, f.bound, f.limit) for f in found] == [(18.0, "ki1", "lower", 0.001)]
    assert found[0].value == pytest.approx(1.0379e-3, rel=1e-4)
    assert found[0].describe() == "ki1 = 0.00103787 at its lower bound 0.001 (18 km/h)"


def test_gains_at_bounds_reach_five_percent_in_log():
    bounds = {"kp": (0.1, 10.0), "ki": (0.1, 10.0)}
    rows = [
        {"speed_kmh": 6.0, "kp": 0.1 * 1.049, "ki": 10.0 / 1.049},  # both within 5%
        {"speed_kmh": 12.0, "kp": 0.1 * 1.051, "ki": 10.0 / 1.051},  # neither
    ]
    found = gains_at_bounds(bounds, rows)
    assert [(f.speed_kmh, f.gain, f.bound) for f in found] == [(6.0, "kp", "lower"), (6.0, "ki", "upper")]
    assert [(f.speed_kmh, f.gain) for f in gains_at_bounds(bounds, [{"kp": 0.1, "ki": 1.0}])] == [(None, "kp")]


def test_tune_names_gains_at_their_bounds_in_the_summary_and_gains_yaml(tmp_path):
    # the small spec (tests/helpers/small_spec.py) with kp2 boxed in [0.5, 0.51]: whatever the
    # tune makes of it, kp2 lies within 5% of both its bounds
    data = small_spec_data()
    data["bounds"] = {
        "kp1": [0.001, 1000],
        "ki1": [0.001, 1000],
        "kp2": [0.5, 0.51],
        "ki2": [0.001, 1000],
        "tau_f_s": [0.05, 10],
    }
    spec_path = write_small_spec(tmp_path / "small.yaml", data)
    completed = run_tuner("tune", str(spec_path), "-o", str(tmp_path / "out"), cwd=tmp_path)
    assert completed.returncode in (0, 1), completed.stderr
    record = yaml.safe_load((tmp_path / "out" / "gains.yaml").read_text(encoding="utf-8"))
    recorded = [(entry["speed_kmh"], entry["gain"], entry["bound"]) for entry in record["at_bounds"]]
    assert {(None, "kp2", "lower"), (None, "kp2", "upper")} <= set(recorded)
    expected = gains_at_bounds({k: tuple(v) for k, v in data["bounds"].items()}, [record["gains"]])
    assert recorded == [(f.speed_kmh, f.gain, f.bound) for f in expected]
    flat = " ".join(completed.stdout.split())
    assert "gains at a bound of the search box (within 5%):" in flat and "kp2 = " in flat

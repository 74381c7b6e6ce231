"""`tuner check SPEC DIR`: the independent re-verification of a results directory.

docs/results.md: check re-verifies DIR's gains independently, and that they were
tuned from this spec; exit 0 when they hold, 1 when they fall short, 2 on bad input.
Every CLI test runs the real command in a subprocess on copies in ``tmp_path``
(STYLE.md habit 8). Reference numbers come from ``tuner analyze`` (tuner.model.evaluate, the
CasADi design model) on the committed optimum of ``results/t2000/gains.yaml``.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import replace
from pathlib import Path

import pytest
import yaml

from tests.helpers import T2000_GAINS, T2000_SPEC, run_tuner
from tests.helpers.small_spec import small_spec_data
from tuner.gate.gate import gains_at
from tuner.gate.points import check_models, check_point
from tuner.gate.schedule import RANDOM_SPEEDS, check_speeds
from tuner.model.evaluate import evaluate
from tuner.results.gains import GainsRecord, read_gains_file
from tuner.spec.schema import load_spec
from tuner.spec.verdicts import spec_margins

ROOT = Path(__file__).resolve().parents[2]
# specs/t2000.yaml and its results, frozen (tests/data/README.md): the copies here start from them
DEFAULT_SPEC, COMMITTED_GAINS = T2000_SPEC, T2000_GAINS


# A single gain set of the paper's tram in series (no schedule), tuned with the box's
# corners checked and the flange specs gated: Ms = 1.8 is active at 18 km/h. The spec is
# :func:`single_set_spec`; the reference numbers of these tests come from tuner analyze
# on these gains and that spec.
SINGLE_SET = {"kp1": 3.2861, "ki1": 0.001, "kp2": 0.574815, "ki2": 16.1264, "tau_f_s": 0.886499}
# `tuner tune` of tests/helpers/small_spec.py's spec in cascade (12 km/h on R = 50 m, the ratio
# window [2.5, 10] by first crossings), to 9 digits: the ratio's lower edge is active
# (+0.501%, the tune's smallest margin)
SMALL_CASCADE = {"kp1": 1.61706148, "ki1": 17.2668829, "kp2": 0.298663138, "ki2": 17.9229651, "tau_f_s": 1.29777383}


def single_set_spec() -> str:
    """specs/t2000.yaml in the form :data:`SINGLE_SET` was tuned on: in series (one loop,
    so no bandwidth ratio), its bandwidth by first crossings, no schedule, the flange
    specs gated over the box and no box certificate (tests/design/test_robust.py covers it)."""
    text = DEFAULT_SPEC.read_text(encoding="utf-8")
    # the blocks in series, the default 0.5% margin (specs/t2000.yaml is a separated
    # cascade designed to 1.5%)
    text = text.replace("topology: cascade", "topology: series")
    text = text.replace("bandwidth_ratio: [5, 10]", "bandwidth_definition: first_crossing")  # one loop: no ratio
    text = re.sub(r"^  min_margin_pct: .*\n", "", text, flags=re.MULTILINE)
    text = text.replace("stroke_rate_limit_mm_s: 300", "stroke_rate_limit_mm_s: 250")  # the set's limit
    text = re.sub(r"^  schedule_step_kmh: .*\n", "", text, flags=re.MULTILINE)
    flange = "  gated_specs: [stable, lateral_peak, stroke, stroke_rate]\n  samples: 0"
    text = re.sub(r"^  gated_specs: .*$", flange, text, flags=re.MULTILINE)
    assert "bandwidth_ratio" not in text and "  schedule_step_kmh:" not in text and "samples: 0" in text
    assert "topology: series" in text and "first_crossing" in text and "min_margin_pct" not in text
    return text


def results_copy(
    tmp_path: Path,
    *,
    spec_text: str | None = None,
    gain_factors: dict[str, float] | None = None,
    rehash: bool = True,
    keep_schedule: bool = False,
    gains: dict[str, float] | None = None,
) -> tuple[Path, Path]:
    """A spec file and a results directory in ``tmp_path``, copied from the committed ones.

    ``spec_text`` replaces the spec's bytes; with ``rehash`` the gains file records
    the copy's sha256 and name (as if tuned from it), otherwise it keeps the committed ones.
    ``gain_factors`` multiplies gains. With ``keep_schedule`` the copy is the committed
    schedule and spec; otherwise it holds ``gains`` (:data:`SINGLE_SET` unless given) on
    :func:`single_set_spec` (no ``schedule:``), so the check runs on the grid's points only.
    """
    spec_path = tmp_path / "t2000.yaml"
    if spec_text is None:
        spec_text = DEFAULT_SPEC.read_text(encoding="utf-8") if keep_schedule else single_set_spec()
    spec_path.write_text(spec_text)
    record = yaml.safe_load(COMMITTED_GAINS.read_text(encoding="utf-8"))
    if not keep_schedule:
        record.pop("schedule", None)
        record.pop("schedule_record", None)
        record["gains"] = dict(SINGLE_SET if gains is None else gains)
    for key, factor in (gain_factors or {}).items():
        record["gains"][key] *= factor
    if rehash:
        record["spec_sha256"] = hashlib.sha256(spec_path.read_bytes()).hexdigest()
        record["spec_name"] = yaml.safe_load(spec_text)["name"]
    directory = tmp_path / "results"
    directory.mkdir()
    (directory / "gains.yaml").write_text(yaml.safe_dump(record, sort_keys=False))
    return spec_path, directory


def without_robustness() -> str:
    """:func:`single_set_spec` without its robustness section: nominal and harsh (noise-free) models only."""
    text = single_set_spec()
    stripped = re.sub(r"^robustness:\n(?:[ #].*\n?)*", "", text, flags=re.MULTILINE)
    # the section is gone (a comment may still name robustness.sensor_noise_mm)
    assert not re.search(r"^robustness:", stripped, flags=re.MULTILINE) and stripped != text
    return stripped


def flat(text: str) -> str:
    """Output with rich's line wrapping undone."""
    return " ".join(text.split())


@pytest.fixture(scope="module")
def single_set_check(tmp_path_factory):
    """``tuner check --json`` of the single set on its spec (:func:`results_copy`),
    run once for the tests that read it: the spec path, the results directory and the
    completed process."""
    directory = tmp_path_factory.mktemp("single_set")
    spec_path, results = results_copy(directory)
    return spec_path, results, run_tuner("check", str(spec_path), str(results), "--json", cwd=directory)


@pytest.mark.long
def test_committed_optimum_passes(single_set_check):
    # check runs eighteen models: nominal, harsh, and the 16 corners of tau x [0.7, 1.3] x
    # speed x [0.9, 1.1] x the measured beta's scale [0.98, 1.02] x its lag [0, 10 ms].
    # The committed schedule itself (results/t2000 with specs/t2000.yaml, its dense speeds
    # and the box certificate) is CI's own gate, `tuner check` of every spec
    # (tests/gate/test_gate.py); here the single set on its spec.
    grid_spec, grid_directory, as_json = single_set_check
    document = json.loads(as_json.stdout)
    assert [model["name"] for model in document["models"]] == ["nominal", "harsh"] + ["perturbed"] * 16
    # A gated stroke rate is judged on the command before saturation. Every spec holds
    # in the nominal model, and every gated one but the stroke rate in the others; with
    # 0.2 mm of noise on the nonlinear sensor the controller asks for 268 mm/s at 18 km/h
    # on R = 20 m (362 mm/s at tau x0.7, speed x1.1) where 250 mm/s is the limit;
    # saturated, that would read as 250 mm/s and pass.
    # ki1 on its lower bound leaves a closed-loop mode of thousands of seconds, which the
    # default specs.slowest_decay_s (20 s) fails in every model.
    assert as_json.returncode == 1 and document["pass"] is False, as_json.stderr
    nominal = {spec for point in document["models"][0]["points"] for spec, ok in point["pass"].items() if not ok}
    assert nominal == {"slowest_decay"}, nominal
    box_gated = set(load_spec(grid_spec).robustness.gated_specs)
    for model in document["models"][1:]:
        failing = {spec for point in model["points"] for spec, ok in point["pass"].items() if not ok}
        gating = failing & box_gated if model["name"] == "perturbed" else failing
        assert gating <= {"stroke_rate", "lateral_target", "slowest_decay"}, (model["name"], failing)
    harsh = document["models"][1]
    [worst] = [p for p in harsh["points"] if p["speed_kmh"] == 18.0 and p["radius_m"] == 20.0]
    assert worst["pass"]["stroke_rate"] is False and worst["stroke_rate_peak_mm_s"] > 260
    assert document["spec_sha256"] == hashlib.sha256(grid_spec.read_bytes()).hexdigest()
    # the nominal margins are those of tuner analyze (tuner.spec.verdicts.spec_margins) on the
    # same gains; Ms = 1.8 is active at 18 km/h, so the margin there is near zero and
    # must come out on the right side
    spec = load_spec(grid_spec)
    tool = evaluate(spec, read_gains_file(grid_directory / "gains.yaml", spec.controller.structure).gains)
    on_grid = [point for point in document["models"][0]["points"] if point["speed_kmh"] in spec.operating.speeds_kmh]
    for point, reference in zip(on_grid, tool.points, strict=True):
        for name, margin in spec_margins(spec, reference).items():
            assert point["margins"][name] == pytest.approx(margin, abs=1e-3), (name, point["speed_kmh"])


@pytest.mark.long
def test_perturbed_models_gate_the_flange_specs_and_report_the_rest(tmp_path, single_set_check):
    # specs/t2000.yaml robustness: tau x [0.7, 1.3], speed x [0.9, 1.1], the measured
    # beta's scale and lag, gated_specs the flange's (stable, lateral_peak, stroke,
    # stroke_rate). Measured on the single set (Ms = 1.8 active at 18 km/h, `tuner check
    # --json`): tau x0.7 gives Ms of 2.14-2.18, tau x1.3 overshoots of 24.8-30.9% (limit
    # 20%), whatever the measured beta. Those are reported, not gating.
    spec_path, _, completed = single_set_check  # the check test_committed_optimum_passes reads
    document = json.loads(completed.stdout)
    gated = {"stable", "lateral_peak", "stroke", "stroke_rate"}
    reported = set()
    for model in document["models"]:
        failing = {spec for point in model["points"] for spec, ok in point["pass"].items() if not ok}
        # the stroke rate, gated, is judged before saturation and fails outside
        # the nominal model (test_committed_optimum_passes); every other gated spec holds
        if model["name"] == "perturbed":
            assert not failing & (gated - {"stroke_rate"}), (model["label"], failing)
            reported |= failing - gated
        elif model["name"] == "harsh":
            assert failing <= {"lateral_target", "stroke_rate", "slowest_decay"}, (model["name"], failing)
        else:
            # the set's ki1 on its bound: a 3,300 s mode, past the default 20 s decay
            assert failing <= {"lateral_target", "slowest_decay"}, (model["name"], failing)
    assert {"max_sensitivity", "overshoot"} <= reported
    # Gating Ms under the perturbed plants too makes the same results fail.
    strict = spec_path.read_text().replace(
        "gated_specs: [stable, lateral_peak, stroke, stroke_rate]",
        "gated_specs: [stable, lateral_peak, stroke, stroke_rate, max_sensitivity]",
    )
    (tmp_path / "strict").mkdir()
    strict_spec, strict_directory = results_copy(tmp_path / "strict", spec_text=strict)
    completed = run_tuner("check", str(strict_spec), str(strict_directory), cwd=tmp_path)
    assert completed.returncode == 1, completed.stdout
    assert "max_sensitivity" in flat(completed.stdout)


@pytest.mark.parametrize(
    ("form", "key", "factor", "failing"),
    [
        # tuner analyze: kp1 x1.2 raises the single set's Ms at 18 km/h from 1.8 to about 2.12 (-17.8%)
        ("single_set", "kp1", 1.2, "max_sensitivity"),
        # the ratio is the cascade's (series has one loop); tuner analyze: ki2 x0.8 lowers
        # the small cascade's at 12 km/h from 2.51 to 1.73 (-30.7%)
        ("small_cascade", "ki2", 0.8, "bandwidth_ratio"),
    ],
)
def test_a_gain_moved_off_the_optimum_breaks_its_active_constraint(tmp_path, form, key, factor, failing):
    # Moving one gain 20% across an active constraint makes check fail; the worst margin
    # it reports is the one tuner analyze (tuner.model.evaluate) finds.
    if form == "single_set":
        spec_text, gains, speed = without_robustness(), SINGLE_SET, 18
    else:
        spec_text, gains, speed = (
            yaml.safe_dump(small_spec_data(topology="cascade"), sort_keys=False),
            SMALL_CASCADE,
            12,
        )
    spec_path, directory = results_copy(tmp_path, spec_text=spec_text, gains=gains, gain_factors={key: factor})
    completed = run_tuner("check", str(spec_path), str(directory), cwd=tmp_path)
    assert completed.returncode == 1, completed.stdout + completed.stderr
    output = flat(completed.stdout)
    verdict = re.search(r"nominal: specs not met at \d+ of \d+ points: (.*?) harsh:", output)
    assert verdict is not None, output
    worst = re.search(rf"{failing} \(worst ([-+\d.e]+)% at {speed} km/h", verdict.group(1))
    assert worst is not None, verdict.group(1)
    spec = load_spec(spec_path)
    # the constraint is active where the gains were tuned
    assert abs(min(spec_margins(spec, point)[failing] for point in evaluate(spec, gains).points)) < 0.01
    tool = evaluate(spec, read_gains_file(directory / "gains.yaml", spec.controller.structure).gains)
    expected = min(spec_margins(spec, point)[failing] for point in tool.points)
    assert expected < -0.1  # 20% moves it well across
    assert float(worst.group(1)) / 100 == pytest.approx(expected, abs=1e-3)  # 3 digits printed
    assert "check failed" in output


def test_stale_spec_fails_naming_both_hashes(tmp_path):
    # docs/results.md: check verifies the gains were tuned from this spec; a
    # comment added to the spec changes its bytes, so the recorded sha256 is stale.
    text = DEFAULT_SPEC.read_text(encoding="utf-8") + "# edited after tuning\n"
    spec_path, directory = results_copy(tmp_path, spec_text=text, rehash=False)
    recorded = yaml.safe_load(COMMITTED_GAINS.read_text())["spec_sha256"]
    current = hashlib.sha256(spec_path.read_bytes()).hexdigest()
    completed = run_tuner("check", str(spec_path), str(directory), cwd=tmp_path)
    assert completed.returncode == 1
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1
    assert recorded in lines[0] and current in lines[0] and "re-run tuner tune" in lines[0]


def test_hand_edited_gains_fail_with_the_spec_named(tmp_path):
    # Numbers edited by hand (the spec's hash still matches). ki2 x2 leaves the
    # loop stable but oscillatory: tuner analyze on the committed optimum gives overshoot
    # of about 37-61% (limit 20%) and Ms 2.2-2.6 (limit 1.8) at 6-18 km/h.
    spec_path, directory = results_copy(tmp_path, spec_text=without_robustness(), gain_factors={"ki2": 2.0})
    completed = run_tuner("check", str(spec_path), str(directory), cwd=tmp_path)
    assert completed.returncode == 1, completed.stdout + completed.stderr
    output = flat(completed.stdout)
    verdict = re.search(r"nominal: specs not met at (\d+) of \1 points: (.*?) harsh:", output)
    assert verdict is not None, output
    assert "overshoot (worst" in verdict.group(2) and "max_sensitivity (worst" in verdict.group(2)


def test_missing_gains_file_is_bad_input(tmp_path):
    # docs/results.md: bad input exits 2 with one line naming the file.
    spec_path = tmp_path / "t2000.yaml"
    spec_path.write_text(DEFAULT_SPEC.read_text(encoding="utf-8"))
    (tmp_path / "empty").mkdir()
    completed = run_tuner("check", str(spec_path), str(tmp_path / "empty"), cwd=tmp_path)
    assert completed.returncode == 2
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and "gains.yaml" in lines[0] and lines[0].startswith("tuner: error:")
    assert completed.stdout == ""


def relative(value: float, reference: float) -> float:
    return abs(value - reference) / abs(reference)


def test_nominal_model_agrees_with_the_tuner_figures():
    # docs/model.md, the sampled-data discretisation: the tool's figures (tuner.model.evaluate on the CasADi loop) agree
    # within 1% with a fine-step continuous simulation of the same sampled-data loop;
    # here the nominal model of tuner.gate.gate at every grid point of the committed optimum.
    spec = load_spec(T2000_SPEC)
    record = replace(read_gains_file(COMMITTED_GAINS, spec.controller.structure), schedule=())  # the grid only
    nominal = check_models(spec)[0]
    assert nominal.name == "nominal"
    # at the grid's speeds (check_model adds the dense speeds of tuner.check_schedule)
    ours = [point for speed in spec.operating.speeds_kmh for point in check_point(spec, nominal, record.gains, speed)]
    tool = evaluate(spec, record.gains)
    assert len(ours) == len(tool.points) == 9
    for point, reference in zip(ours, tool.points, strict=True):
        figures = point.figures
        assert (figures.speed_kmh, figures.radius_m) == (reference.speed_kmh, reference.radius_m)
        for key in (
            "lateral_peak_mm",
            "stroke_peak_mm",
            "stroke_rate_peak_mm_s",
            "max_sensitivity",
            "noise_gain",
            "inner_bandwidth_rad_s",
            "outer_bandwidth_rad_s",
        ):
            assert relative(getattr(figures, key), getattr(reference, key)) < 0.01, (key, figures.speed_kmh)
        assert relative(figures.overshoot_pct, reference.overshoot_pct) < 0.01
        assert figures.spectral_radius == pytest.approx(reference.spectral_radius, abs=1e-9)
        assert point.passed == reference.passed


def test_schedule_dense_speeds_and_interpolated_gains():
    # The grid and the breakpoints, the midpoints between the NLP's speeds (the
    # breakpoints and schedule_between = 4 evenly spaced inside each interval: here every
    # km/h from 6 to 16, so the midpoints are 6.5 ... 15.5), and seeded random speeds over
    # the grid's range; gains linear per key between breakpoints and clamped beyond (closed form).
    chosen = check_speeds(load_spec(DEFAULT_SPEC), [6.0, 11.0, 16.0])
    assert chosen.midpoints == tuple(6.5 + k for k in range(10))
    assert len(chosen.random) == RANDOM_SPEEDS and all(6.0 <= speed <= 18.0 for speed in chosen.random)
    assert chosen.random == check_speeds(load_spec(DEFAULT_SPEC), [6.0, 11.0, 16.0]).random  # seeded
    assert set(chosen.speeds) == {6.0, 11.0, 12.0, 16.0, 18.0, *chosen.midpoints, *chosen.random}
    assert not {7.0, 8.0, 9.0, 10.0, 13.0, 14.0, 15.0} & set(chosen.speeds)  # the NLP's own speeds
    schedule = (
        {"speed_kmh": 6.0, "kp": 1.0, "ki": 2.0, "tau_f_s": 0.5},
        {"speed_kmh": 16.0, "kp": 3.0, "ki": 2.0, "tau_f_s": 1.5},
    )
    record = GainsRecord({"kp": 9.0, "ki": 9.0, "tau_f_s": 9.0}, "0" * 64, schedule)
    assert gains_at(record, 8.5) == pytest.approx({"kp": 1.5, "ki": 2.0, "tau_f_s": 0.75})
    assert gains_at(record, 3.0) == pytest.approx({"kp": 1.0, "ki": 2.0, "tau_f_s": 0.5})
    assert gains_at(record, 18.0) == pytest.approx({"kp": 3.0, "ki": 2.0, "tau_f_s": 1.5})
    unscheduled = GainsRecord({"kp": 9.0, "ki": 9.0, "tau_f_s": 9.0})
    assert gains_at(unscheduled, 12.0) == {"kp": 9.0, "ki": 9.0, "tau_f_s": 9.0}

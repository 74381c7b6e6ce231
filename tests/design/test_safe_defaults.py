"""Safe defaults: a newcomer's minimal spec gets a safe controller or a clear refusal.

The spec here sets only ``specs.lateral_peak_mm``; here it is tuned on one
speed and one curve (18 km/h on R = 20 m, the paper's hardest point, section 4) to stay
fast. Without safe defaults such a spec tunes to Ms 12.9-33.8 and is called met although
its loop is unstable with tau 30% shorter. Ms <= 2.0 applies by default, every
run says which limits it applied, and ``tune`` does not call a design met whose loop is
unstable under tau x0.7..1.3.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from tests.helpers import run_tuner
from tuner.spec.limits import margins_of

MINIMAL = """\
name: {name}
vehicle: {{wheelbase_m: 6.5, sensor_offset_m: 0.36, lever_m: 0.78}}
actuator: {{time_constant_s: 0.023}}
controller: {{structure: F-PII, sample_time_s: 0.01{gains}}}
track:
  curves: [{{radius_m: 20, angle_deg: 37}}]
operating: {{speeds_kmh: [18]}}
specs: {{lateral_peak_mm: 8.0{extra}}}
"""


def test_margins_of_the_default_ms() -> None:
    # closed forms: GM >= Ms / (Ms - 1) = 2, PM >= 2 asin(1 / (2 Ms)) = 2 asin(0.25) = 28.955 deg
    gain_margin, phase_margin = margins_of(2.0)
    assert gain_margin == pytest.approx(2.0)
    assert phase_margin == pytest.approx(28.955, abs=1e-3)


def test_lateral_only_spec_is_tuned_with_ms_at_most_2_and_says_so(tmp_path: Path) -> None:
    spec = tmp_path / "lateral.yaml"
    spec.write_text(MINIMAL.format(name="lateral_only", extra="", gains=""), encoding="utf-8")
    result = run_tuner("tune", str(spec), "-o", str(tmp_path / "out"), timeout=300)
    output = " ".join(result.stdout.split())  # the console wraps long lines
    assert (
        "Ms <= 2 (gain margin >= 2, phase margin >= 29 deg) [default: the spec sets no specs.max_sensitivity]" in output
    )
    assert "stroke: none (actuator.stroke_limit_mm not set; none assumed)" in output
    assert "robust stability: tau x0.7..1.3 [default: the spec has no robustness section]" in output
    gains_text = (tmp_path / "out" / "gains.yaml").read_text(encoding="utf-8")
    assert "time_s" not in yaml.safe_load(gains_text)["solver"]  # run-to-run values go to run.json, untracked
    assert json.loads((tmp_path / "out" / "run.json").read_text(encoding="utf-8"))["solve_time_s"] > 0
    figures = json.loads((tmp_path / "out" / "figures.json").read_text(encoding="utf-8"))
    assert all(point["max_sensitivity"] <= 2.0 * (1 + 1e-6) for point in figures["points"])
    assert result.returncode in (0, 1), result.stderr
    stable = "robust stability (default tau x0.7..1.3, no robustness section, 15 plants): stable" in output
    # met means verified (docs/results.md): a verified answer at IPOPT's iteration limit is
    # met too (this series spec's C1 C2 is one loop, so its gains have a flat direction)
    verified = figures["status"].endswith(", verified")
    assert (result.returncode == 0) == (stable and verified), output


def test_a_design_unstable_at_a_shorter_tau_is_not_met(tmp_path: Path) -> None:
    # With the default Ms switched off, the same spec tunes to gains whose loop is
    # unstable at tau x0.7 (found when this test was written: spectral radius 1.097
    # at 18 km/h); the design meets the lateral spec at the nominal plant yet must not
    # be called met, and the message names the limits the spec left out.
    spec = tmp_path / "no_ms.yaml"
    spec.write_text(MINIMAL.format(name="no_ms", extra=", max_sensitivity: null", gains=""), encoding="utf-8")
    directory = tmp_path / "out"
    result = run_tuner("tune", str(spec), "-o", str(directory), timeout=300)
    output = " ".join(result.stdout.split())
    assert "Ms: no limit (specs.max_sensitivity: null in the spec)" in output
    assert result.returncode == 1, output
    assert "UNSTABLE" in output and "the spec sets no robustness section, specs.max_sensitivity" in output
    assert "not met" in (directory / "diagnosis.md").read_text(encoding="utf-8")
    # and its export is refused, naming the status
    exported = run_tuner("export", str(directory))
    assert exported.returncode == 1
    assert "verdict not_met" in exported.stderr and "--allow-unverified" in exported.stderr
    assert not list(directory.glob("schedule.*"))


def test_analyze_prints_the_limits_and_the_robust_stability(tmp_path: Path) -> None:
    spec = tmp_path / "lateral.yaml"
    # the paper's gains (eq. 20) on the minimal spec
    gains = ", gains: {kp1: 0.38, ki1: 0.15873, kp2: 0.5, ki2: 7.0, tau_f_s: 3.0}"
    text = MINIMAL.format(name="lateral_only", extra="", gains=gains)
    spec.write_text(text, encoding="utf-8")
    result = run_tuner("analyze", str(spec))
    assert result.returncode == 0, result.stderr
    assert (
        "Ms <= 2 (gain margin >= 2, phase margin >= 29 deg) [default: the spec sets no specs.max_sensitivity]"
        in result.stdout
    )
    assert "robust stability (default tau x0.7..1.3, no robustness section, 15 plants): stable" in result.stdout
    document = json.loads(run_tuner("analyze", str(spec), "--json").stdout)
    assert document["robust_stability"]["stable"] is True
    assert any("[default" in line for line in document["limits"])

"""A physical worst case inside the plant's uncertainty box (tuner.design.robust, tuner.gate.certify):
gains whose Ms holds at every corner of the box but not between them.

The case (found by probing, see the module's last comment): an F-PII series loop with
C1 = 1 + 3.4/s and C2 = 0.7 + 3/s, scheduled at the paper's 6 km/h, over tau x0.7-1.3
and speed x0.7-1.3 (one gain set driven from 4.2 to 7.8 km/h). Near crossover
(3-5 rad/s) the open loop has three integrators (the two PI blocks' and the
kinematics' V/s, eq. 2) and three zeros: the PI zeros at 3.4 and 4.3 rad/s and G1's
V/D. The true speed V raises the loop gain, so the crossover moves up and gains
phase from the PI zeros, while V/D moves up faster and gives less. The phase margin
at crossover is smallest near 6 km/h (30.5 deg, against 34 deg at 3 km/h and 36 deg
at 15 km/h, continuous approximation at tau x1.3), and Ms is largest there: it rises
with the speed, peaks inside the interval and falls. A longer tau only adds lag, so
Ms grows with it over the box: the worst point lies on the tau x1.3 edge, strictly
inside the speed interval, and is no corner.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import yaml

from tuner.design.robust import worst_case
from tuner.gate.certify import certify_box
from tuner.gate.points import check_models, check_point
from tuner.gate.render import print_certificate
from tuner.model.evaluate import evaluate_point
from tuner.model.scenarios import OperatingPoint, PlantModel
from tuner.results.gains import GainsRecord
from tuner.spec.schema import Spec

ROOT = Path(__file__).resolve().parents[2]
GAINS = {"kp1": 1.0, "ki1": 3.4, "kp2": 0.7, "ki2": 3.0, "tau_f_s": 1.0}
SPEED_KMH = 6.0  # the paper's speed (section 4)
# Ms of GAINS at 6 km/h by the figures code (probe of this module's case, a 13 x 25
# grid over the box; tuner.gate.gate's python-control figures agree to 5 digits): 1.9508 at
# (tau x1.3, speed x0.7), 1.9620 at (x1.3, x1.3), 1.8001 and 1.7720 at tau x0.7; the
# largest, 2.0078, at (x1.3, x0.975). The limit lies between the two: every corner
# holds it by 0.9% or more, the worst point misses it by 1.4%.
MS_LIMIT = 1.98


def _spec(samples: int = 200) -> Spec:
    """specs/t2000.yaml at 6 km/h only, Ms gated over the box at MS_LIMIT, one short
    curve and a short step (the time-domain figures are not gated here: they only
    cost time)."""
    data = yaml.safe_load((ROOT / "specs" / "t2000.yaml").read_text())
    data["name"] = "interior"
    data["operating"] = {"speeds_kmh": [SPEED_KMH]}
    data["track"].update(curves=[{"radius_m": 20, "angle_deg": 5}], lead_s=0.3, settle_s=1.0)
    data["track"].pop("speed_changes", None)  # they run through 6-18 km/h; this spec holds 6 only
    data["controller"]["topology"] = "series"  # the module's case is a series loop (specs/t2000.yaml: a cascade)
    data["specs"].pop("bandwidth_ratio", None)  # series closes one loop: no ratio
    data["specs"].update(max_sensitivity=MS_LIMIT, step_duration_s=1.0)
    data["robustness"].update(
        tau_scale=[0.7, 1.3], speed_scale=[0.7, 1.3], gated_specs=["stable", "max_sensitivity"], samples=samples
    )
    # the box is tau and speed: the measured beta exact (Ms does not depend on it)
    data["robustness"].update(beta_scale=[1.0, 1.0], beta_delay_s=[0.0, 0.0])
    return Spec.model_validate(data)


def test_the_certificate_catches_gains_that_hold_at_the_corners_but_fail_inside(capsys):
    # In the uncertainty dimensions the worst point is
    # interior in the speed scale, on the tau x1.3 edge where Ms is largest (no gain
    # set probed had a maximum strictly inside in tau too, see the end of the module).
    # Every perturbed corner model of `tuner check` holds Ms <= 1.98 (its python-control
    # figures: 1.962 at the worst corner, as MS_LIMIT's), and the certificate finds the
    # point inside where it does not (today its search does, from the worst of the 8
    # samples, none of which falls in the failing region).
    spec = _spec(samples=8)
    corners = [model for model in check_models(spec) if model.name == "perturbed"]
    assert sorted((m.tau_scale, m.speed_scale) for m in corners) == list(itertools.product([0.7, 1.3], [0.7, 1.3]))
    for model in corners:
        for point in check_point(spec, model, GAINS, SPEED_KMH):
            assert point.passed, (model.label, point.failing, point.figures.max_sensitivity)
    certificate = certify_box(spec, GainsRecord(dict(GAINS)))
    assert not certificate.held
    worst = next(point for point in certificate.worst if point.spec == "max_sensitivity")
    assert worst.margin < -certificate.tolerance("max_sensitivity")  # zero: no figures.json measured
    assert worst.speed_kmh == SPEED_KMH
    # inside the box: not at a corner, the speed scale well inside its interval
    assert 0.8 < worst.speed_scale < 1.2
    assert worst.tau_scale > 1.1
    # the failure and its point are what `tuner check` prints
    print_certificate(certificate)
    printed = capsys.readouterr().out
    line = next(text for text in printed.splitlines() if text.strip().startswith("max_sensitivity:"))
    assert f"tau x{worst.tau_scale:.4g}" in line and f"speed x{worst.speed_scale:.4g}" in line
    assert "a gated spec fails in the box" in printed


def test_the_worst_case_search_finds_a_worst_point_that_is_no_corner():
    # tuner.design.robust's box search on the same case (design path, figures code): its worst
    # Ms equals the largest of a 7 x 13 grid over the box within 1%, is
    # larger than every corner's by more than 1% (the corners' largest is 1.962, the
    # grid's 2.008: see MS_LIMIT) and lies strictly inside the speed interval.
    spec = _spec()
    found = worst_case(spec, [{"speed_kmh": SPEED_KMH, **GAINS}], [("max_sensitivity", SPEED_KMH, None)])
    worst = next(point for point in found if point.spec == "max_sensitivity")

    def ms(tau: float, speed: float) -> float:
        model = PlantModel(tau, speed)
        return evaluate_point(spec, GAINS, OperatingPoint(SPEED_KMH, model)).points[0].max_sensitivity

    grid = {(t, s): ms(t, s) for t, s in itertools.product(np.linspace(0.7, 1.3, 7), np.linspace(0.7, 1.3, 13))}
    brute = max(grid.values())
    assert 0.99 * brute <= worst.value <= 1.01 * brute
    corners = [ms(t, s) for t, s in itertools.product([0.7, 1.3], [0.7, 1.3])]
    assert worst.value > 1.01 * max(corners)
    assert 0.8 < worst.model.speed_scale < 1.2
    assert worst.margin < 0  # and it is the point that fails MS_LIMIT


# How the case was found (the probe scripts are not kept).
# Over tau x0.3-3 and speed x0.7-1.3 (and x0.1-10 in speed, 1D) the gated figures of
# a tuned series schedule of t2000, a single gain set of it and the paper's eq. 20 gains
# all peak at a corner; Ms and the noise gain of 500 random gain sets over tau x0.1-10
# by speed x0.2-5 had no maximum strictly inside in both scales, 285 stable ones had
# none inside in tau alone, and 159 by the time-domain figures (7 x 7 grid) neither.
# In speed alone Ms has a hump (the paper's gains: 2.82 at 27 km/h against 1.81 at 3
# and 2.68 at 60 km/h, tau x1); a PI pair with close zeros narrows it to the ~2% over
# +-30% in speed used here.

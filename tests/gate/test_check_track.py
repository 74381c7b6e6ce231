"""The gate's own ``beta(t)`` (:mod:`tuner.gate.track`) against the design's (:mod:`tuner.model.track`).

Two formulas of one geometry (docs/model.md, the disturbance): the gate's Fresnel integrals,
circle chords and regula falsi, the design's Gauss-Legendre quadrature and Newton's
method. They must agree to 1e-9 rad on t2000's three curves, with and without
clothoid transitions, at the speeds of its grid; this test may import both, the gate
may not (tests/gate/test_gate.py).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tuner.gate import track as check_track
from tuner.model import track
from tuner.spec.schema import Disturbance, load_spec

ROOT = Path(__file__).resolve().parents[2]
_AGREE_RAD = 1e-9


def _spec(transition_m: float, disturbance: Disturbance = Disturbance.EXACT):
    spec = load_spec(ROOT / "specs" / "t2000.yaml")
    changes = {"transition_m": transition_m, "disturbance": disturbance}
    return spec.model_copy(update={"track": spec.track.model_copy(update=changes)})


@pytest.mark.parametrize("transition_m", [0.0, 5.0, 12.0])  # 12 m leaves 0.9 m of arc on R = 20 m, 37 deg
@pytest.mark.parametrize("speed_kmh", [6.0, 12.0, 18.0])
def test_the_gates_beta_is_the_designs_on_t2000s_curves(transition_m, speed_kmh):
    spec = _spec(transition_m)
    for curve in spec.track.curves:
        duration = track.run_duration_s(spec, speed_kmh, curve)
        assert check_track.run_duration_s(spec, speed_kmh, curve) == pytest.approx(duration, rel=1e-12)
        times = np.arange(0.0, duration, 0.001)
        design = track.beta_of_time(spec, speed_kmh, curve, times)
        gate = check_track.beta_of_time(spec, speed_kmh, curve, times)
        assert np.max(np.abs(gate - design)) < _AGREE_RAD, (curve, transition_m, speed_kmh)
        if transition_m == 0:  # both pivots on the arc: beta is asin(P / 2R) (docs/model.md, the disturbance)
            assert np.max(gate) == pytest.approx(math.asin(spec.vehicle.wheelbase_m / (2 * curve.radius_m)), rel=1e-9)


@pytest.mark.parametrize("disturbance", [Disturbance.QUADRATIC, Disturbance.QUADRATIC_UNBOUNDED])
def test_the_gates_quadratic_disturbances_are_the_papers(disturbance):
    spec = _spec(0.0, disturbance)
    for curve in spec.track.curves:
        times = np.linspace(0.0, track.run_duration_s(spec, 12.0, curve), 5001)
        np.testing.assert_allclose(
            check_track.beta_of_time(spec, 12.0, curve, times),
            track.beta_of_time(spec, 12.0, curve, times),
            rtol=1e-12,
            atol=1e-15,
        )


def test_a_wrong_geometry_is_told_apart():
    # the comparison can fail: half the chord length moves beta by far more than the tolerance
    spec = _spec(5.0)
    curve = spec.track.curves[0]
    times = np.linspace(0.0, 10.0, 2001)
    design = track.beta_of_time(spec, 12.0, curve, times, wheelbase_m=spec.vehicle.wheelbase_m / 2)
    assert np.max(np.abs(check_track.beta_of_time(spec, 12.0, curve, times) - design)) > 1e-2

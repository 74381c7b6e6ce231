"""The robustness certificate of ``tuner check``: the uncertainty box sampled and
searched on the independent path.

``robustness.samples`` seeded uniform samples of (scheduled speed, tau scale, speed
scale) over the schedule's (or the grid's) speed range and the box; every gated spec
is judged at each by the check's own model (:func:`tuner.check.check_point`: RK4 on
the continuous plant, python-control for the frequency figures). Sampling cannot find
a worst case (MathWorks says as much of ``usample``), so from the worst sample of each
gated spec a bounded search (scipy's Nelder-Mead in the box, at that speed) looks for
a worse point. Every point tried must hold every gated spec, within the two
implementations' agreement (:data:`AGREEMENT`).

Only the actuator's tau and the speed are perturbed here: the check's plant has no
lever or sensor-offset scale, so a box that scales those is certified at their
nominal values, and the certificate says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from tuner.results import GainsRecord
from tuner.spec import Spec

__all__ = ["AGREEMENT", "BoxPoint", "Certificate", "certify_box"]

AGREEMENT = 1e-3  # relative: the design model and the RK4 path agree to 4e-4 on strokes (tests/test_independent.py)
_SEARCH_EVALUATIONS = 24  # Nelder-Mead evaluations of each search
_SEARCHED_WITHIN = 0.05  # a gated spec is searched when its worst sample is within 5% of its limit


@dataclass(frozen=True)
class BoxPoint:
    """The smallest margin of one gated spec and where it occurs."""

    spec: str
    margin: float
    speed_kmh: float
    tau_scale: float
    speed_scale: float
    radius_m: float | None
    found_by: str  # "sample" or "search"

    def as_dict(self) -> dict[str, object]:
        return {
            "spec": self.spec,
            "margin": self.margin if math.isfinite(self.margin) else "-inf",
            "speed_kmh": self.speed_kmh,
            "tau_scale": self.tau_scale,
            "speed_scale": self.speed_scale,
            "radius_m": self.radius_m,
            "found_by": self.found_by,
        }


@dataclass(frozen=True)
class Certificate:
    """Per gated spec its smallest margin over every point tried, and the count tried."""

    worst: tuple[BoxPoint, ...]
    samples: int
    searched: int
    sample_margins: tuple[float, ...]  # each sample's smallest gated margin
    note: str

    @property
    def held(self) -> bool:
        return all(point.margin >= -AGREEMENT for point in self.worst)

    def as_dict(self) -> dict[str, object]:
        return {
            "held": self.held,
            "samples": self.samples,
            "search_evaluations": self.searched,
            "agreement": AGREEMENT,
            "worst": [point.as_dict() for point in self.worst],
            "sample_margins": [m if math.isfinite(m) else "-inf" for m in self.sample_margins],
            "note": self.note,
        }


def _margins(spec: Spec, record: GainsRecord, speed: float, tau_scale: float, speed_scale: float):
    """``{spec: (margin, radius)}`` of the gated specs at one box point (the check's model)."""
    from tuner.check import CheckModel, check_point, gains_at

    gated = frozenset(spec.robustness.gated_specs)
    model = CheckModel("box", tau_scale=tau_scale, speed_scale=speed_scale, gated=gated)
    found: dict[str, tuple[float, float | None]] = {}
    for point in check_point(spec, model, gains_at(record, speed), speed):
        names = [name for name in gated if name in point.margins] + ["stable"] * ("stable" in gated)
        for name in names:
            margin = (0.0 if point.figures.checks["stable"] else -math.inf) if name == "stable" else point.margins[name]
            radius = None if name in ("max_sensitivity", "noise_gain", "stable") else point.figures.radius_m
            if name not in found or margin < found[name][0]:
                found[name] = (margin, radius)
    return found


def _sample_task(spec: Spec, record: GainsRecord, sample: tuple[float, float, float]):
    return _margins(spec, record, *sample)


def certify_box(spec: Spec, record: GainsRecord) -> Certificate:
    """Sample and search the spec's robustness box for the gains of ``record``."""
    box = spec.robustness
    speeds = [row["speed_kmh"] for row in record.schedule] or list(spec.operating.speeds_kmh)
    low, high = min(speeds), max(speeds)
    rng = np.random.default_rng(box.noise_seed)
    count = box.samples
    samples = [
        (float(rng.uniform(low, high)), float(rng.uniform(*box.tau_scale)), float(rng.uniform(*box.speed_scale)))
        for _ in range(count)
    ]
    from tuner.executor import open_executor

    with open_executor() as executor:  # local processes, or Dask with --scheduler (tuner.executor)
        judged = executor.starmap(_sample_task, [(spec, record, sample) for sample in samples], label="box samples")
    worst: dict[str, BoxPoint] = {}
    for sample, margins in zip(samples, judged, strict=True):
        for name, (margin, radius) in margins.items():
            if name not in worst or margin < worst[name].margin:
                worst[name] = BoxPoint(name, margin, *sample, radius, "sample")
    searched = 0
    bounds = [tuple(box.tau_scale), tuple(box.speed_scale)]
    for name, start in list(worst.items()):
        if start.margin > _SEARCHED_WITHIN or not math.isfinite(start.margin) or bounds[0][0] == bounds[0][1]:
            continue

        def margin_at(scales: np.ndarray, name=name, speed=start.speed_kmh) -> float:
            margins = _margins(spec, record, speed, float(scales[0]), float(scales[1]))
            value = margins.get(name, (math.inf, None))[0]
            return value if math.isfinite(value) else -1e9

        found = minimize(
            margin_at,
            np.array([start.tau_scale, start.speed_scale]),
            method="Nelder-Mead",
            bounds=bounds,
            options={"maxfev": _SEARCH_EVALUATIONS, "xatol": 1e-4, "fatol": 1e-6},
        )
        searched += int(found.nfev)
        if found.fun < start.margin:
            tau, scale = (float(v) for v in found.x)
            margin, radius = _margins(spec, record, start.speed_kmh, tau, scale)[name]
            worst[name] = BoxPoint(name, margin, start.speed_kmh, tau, scale, radius, "search")
    smallest = tuple(min((m for m, _ in margins.values()), default=math.inf) for margins in judged)
    scaled = [name for name in ("lever_scale", "sensor_offset_scale") if tuple(getattr(box, name)) != (1.0, 1.0)]
    note = (
        f"{', '.join(scaled)} certified at their nominal value (the check's plant has no such scale)"
        if scaled
        else "tau and speed scales over the whole box"
    )
    return Certificate(tuple(sorted(worst.values(), key=lambda p: p.margin)), count, searched, smallest, note)

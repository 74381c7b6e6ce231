"""The robustness certificate of ``tuner check``: the uncertainty box sampled and
searched on the independent path.

``robustness.samples`` seeded uniform samples of (scheduled speed, tau scale, speed
scale, lever scale, sensor-offset scale) over the schedule's (or the grid's) speed
range and the box; an interval of zero width is not drawn, its one value is taken.
Every gated spec is judged at each sample by the check's own model
(:func:`tuner.gate.points.check_points`: RK4 on the continuous plant, python-control for the
frequency figures and the closed-loop poles; the step response only when the box gates
the overshoot, no other figure reads it), the plant's tau, lever L and sensor
offset D scaled and the controller's feed-forward on the spec's tau and L, with the
physics of the check's perturbed models: the nonlinear sensor of eq. 1 on the exact
geometry, the sensor's noise with its seed and the controller's stroke and rate limits
with their anti-windup, judged as those models are (a gated stroke before the limit, a
rate cut failing a gated stroke rate). So the certificate and the box's corners judge
the same plant: a corner that fails cannot sit beside a certificate that holds it.
Stability is graded by the spectral radius of the closed loop the check assembles: its
margin is ``1 - radius``; with ``stable`` gated, ``slowest_decay`` is held over the box
too (``robustness.held_specs``).

Sampling cannot find a worst case (MathWorks says as much of ``usample``), so every
gated spec is searched: a bounded Nelder-Mead (scipy) over the scheduled speed and
every scale whose interval has width, from each of its seeds: its worst sample, its
worst corner of the box in the check's perturbed models, and the worst point the
design path recorded in ``gains.yaml`` (``robustness.worst``). Each search evaluates
only the curve its seed names (none for a figure of the speed alone).

Every point tried must hold every gated spec, with no tolerance beyond the two
implementations' agreement: the largest difference of that spec's margin between the
design's figures (figures.json) and the check's nominal model at the same points
(:func:`tuner.gate.findings.measured_agreement`), stated in the output; zero when
nothing could be compared.

The samples (one chunk per worker, whose runs are simulated together) and the
searches (one task per search) run through
:mod:`tuner.runtime.executor`: local processes, or Dask with ``--scheduler``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import minimize

from tuner.gate.findings import Agreement
from tuner.gate.gate import gains_at
from tuner.gate.points import BOX_NOMINAL, BOX_SCALES, CheckedPoint, ModelResult, check_models, check_points
from tuner.results.gains import GainsRecord
from tuner.runtime.executor import open_executor
from tuner.spec.figures import SPEED_ONLY, current_name
from tuner.spec.schema import Spec

__all__ = ["BoxPoint", "Certificate", "certify_box", "search_seeds"]

_EVALUATIONS_PER_DIMENSION = 8  # Nelder-Mead evaluations of each search, per dimension searched
_FIRST_STEP = 0.25  # the first simplex's step along each dimension, a quarter of its interval


@dataclass(frozen=True)
class BoxPoint:
    """The smallest margin of one gated spec and where it occurs: the scheduled speed
    (km/h), the plant's scales (dimensionless) and the curve (m; None for a figure of
    the speed alone)."""

    spec: str
    margin: float
    speed_kmh: float
    tau_scale: float
    speed_scale: float
    lever_scale: float
    sensor_offset_scale: float
    beta_scale: float
    beta_delay_s: float
    radius_m: float | None
    found_by: str  # "sample" or "search"

    @property
    def scales(self) -> tuple[float, ...]:
        """The box's dimensions at this point, in :data:`tuner.gate.points.BOX_SCALES` order."""
        return tuple(getattr(self, name) for name in BOX_SCALES)

    def as_dict(self) -> dict[str, object]:
        return {
            "spec": self.spec,
            "margin": self.margin if math.isfinite(self.margin) else "-inf",
            "speed_kmh": self.speed_kmh,
            "tau_scale": self.tau_scale,
            "speed_scale": self.speed_scale,
            "lever_scale": self.lever_scale,
            "sensor_offset_scale": self.sensor_offset_scale,
            "beta_scale": self.beta_scale,
            "beta_delay_s": self.beta_delay_s,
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
    agreement: Agreement = field(default_factory=lambda: Agreement({}, 0))

    def tolerance(self, name: str) -> float:
        """How far below zero spec ``name``'s margin may fall: the measured agreement."""
        return self.agreement.tolerance(name)

    @property
    def held(self) -> bool:
        """Every gated spec holds at every point tried, within the measured agreement
        (stability strictly: a spectral radius of 1 is no stable loop)."""
        return all(
            point.margin > 0 if point.spec == "stable" else point.margin >= -self.tolerance(point.spec)
            for point in self.worst
        )

    def as_dict(self) -> dict[str, object]:
        return {
            "held": self.held,
            "samples": self.samples,
            "search_evaluations": self.searched,
            "agreement": self.agreement.as_dict(),
            "worst": [point.as_dict() for point in self.worst],
            "sample_margins": [m if math.isfinite(m) else "-inf" for m in self.sample_margins],
            "note": self.note,
        }


def _box_task(spec: Spec, record: GainsRecord, speed: float, *scales: float, curve_radius: float | None = None):
    """The check's point at one box point: scheduled speed (km/h) and the dimensions of
    :data:`tuner.gate.points.BOX_SCALES`, as a task of :func:`tuner.gate.points.check_points`.
    ``curve_radius`` (m): only that curve is run (a figure of the speed alone is the same
    on every curve)."""
    assert spec.robustness is not None  # the certificate runs only on a spec with a box
    gated = frozenset(spec.robustness.held_specs)
    harsh = check_models(spec)[1]  # the perturbed models' physics: the sensor of eq. 1, the noise, the limits
    model = replace(harsh, name="box", gated=gated, **dict(zip(BOX_SCALES, scales, strict=True)))  # type: ignore[arg-type]
    curves = [curve for curve in spec.track.curves if curve_radius is None or curve.radius_m == curve_radius]
    return spec, model, gains_at(record, speed), speed, curves


def _found(spec: Spec, points: list[CheckedPoint]) -> dict[str, tuple[float, float | None]]:
    """``{spec: (margin, radius)}`` of the gated specs over one box point's curves;
    ``stable``'s margin is ``1 - spectral radius``."""
    assert spec.robustness is not None
    gated = frozenset(spec.robustness.held_specs)
    found: dict[str, tuple[float, float | None]] = {}
    for point in points:
        names = [name for name in gated if name in point.margins] + ["stable"] * ("stable" in gated)
        for name in names:
            if name == "stable":
                radius_margin = 1 - point.figures.spectral_radius
                margin = radius_margin if point.figures.checks["stable"] else min(radius_margin, 0.0)
            else:
                margin = point.margins[name]
            radius = None if name in SPEED_ONLY else point.figures.radius_m
            if name not in found or margin < found[name][0]:
                found[name] = (margin, radius)
    return found


def _margins(spec: Spec, record: GainsRecord, speed: float, *scales: float, curve_radius: float | None = None):
    """``{spec: (margin, radius)}`` of the gated specs at one box point (the check's model),
    as :func:`_box_task` and :func:`_found` say."""
    task = _box_task(spec, record, speed, *scales, curve_radius=curve_radius)
    return _found(spec, check_points([task], overshoot=_gates_overshoot(spec))[0])


def _gates_overshoot(spec: Spec) -> bool:
    """Whether the box gates the overshoot: else no step is simulated for its points."""
    assert spec.robustness is not None
    return "overshoot" in spec.robustness.gated_specs


def _sample_chunk(items: list[tuple[Spec, GainsRecord, tuple[float, ...]]]) -> list[dict]:
    """:func:`_margins` of every sample of a chunk, their runs simulated together
    (:func:`tuner.gate.points.check_points`: the same figures as one by one)."""
    tasks = [_box_task(spec, record, *sample) for spec, record, sample in items]
    points = check_points(tasks, overshoot=any(_gates_overshoot(spec) for spec, _, _ in items))
    return [_found(spec, found) for (spec, _, _), found in zip(items, points, strict=True)]


def _ranges(spec: Spec, record: GainsRecord) -> list[tuple[float, float]]:
    """The search's dimensions: scheduled speed (km/h), then the scales of BOX_SCALES."""
    speeds = [row["speed_kmh"] for row in record.schedule] or list(spec.operating.speeds_kmh)
    return [(min(speeds), max(speeds)), *(tuple(getattr(spec.robustness, name)) for name in BOX_SCALES)]


def _search_task(spec: Spec, record: GainsRecord, start: BoxPoint) -> tuple[BoxPoint, int]:
    """Nelder-Mead from ``start`` over the scheduled speed and the scales with width,
    on ``start``'s curve: the worst point tried (``start`` if none is worse) and the
    evaluations spent."""
    ranges = _ranges(spec, record)
    free = [index for index, (low, high) in enumerate(ranges) if low < high]
    origin = [start.speed_kmh, *start.scales]
    tried: list[tuple[float, list[float]]] = []

    def point_of(unit: np.ndarray) -> list[float]:  # [0, 1] per free dimension to speed and scales
        values = list(origin)
        for index, fraction in zip(free, unit, strict=True):
            low, high = ranges[index]
            values[index] = float(low + min(max(fraction, 0.0), 1.0) * (high - low))
        return values

    curve_radius = start.radius_m if start.radius_m is not None else spec.track.curves[0].radius_m

    def margin_at(unit: np.ndarray) -> float:
        values = point_of(unit)
        margins = _margins(spec, record, *values, curve_radius=curve_radius)
        value = margins.get(start.spec, (math.inf, None))[0]
        tried.append((value, values))
        return value if math.isfinite(value) else -1e9

    if not free:
        return start, 0
    unit = np.array([(origin[i] - ranges[i][0]) / (ranges[i][1] - ranges[i][0]) for i in free])
    simplex = [unit]
    for axis in range(len(free)):  # a step into the box along each dimension
        vertex = unit.copy()
        vertex[axis] += _FIRST_STEP if vertex[axis] + _FIRST_STEP <= 1 else -_FIRST_STEP
        simplex.append(vertex)
    minimize(
        margin_at,
        unit,
        method="Nelder-Mead",
        bounds=[(0.0, 1.0)] * len(free),
        options={"maxfev": _EVALUATIONS_PER_DIMENSION * len(free), "initial_simplex": np.array(simplex)},
    )
    margin, values = min(tried, key=lambda item: item[0])
    if not margin < start.margin:
        return start, len(tried)
    return BoxPoint(start.spec, margin, *values, start.radius_m, "search"), len(tried)  # type: ignore[arg-type, call-arg]


def _note(spec: Spec, record: GainsRecord) -> str:
    """What the certificate covered, in words: the dimensions searched and those held."""
    words = [
        "scheduled speed",
        *(
            name.removesuffix("_scale").replace("_", " ") + " scale" if name.endswith("_scale") else "beta lag"
            for name in BOX_SCALES
        ),
    ]
    ranges = _ranges(spec, record)
    searched = [word for word, (low, high) in zip(words, ranges, strict=True) if low < high]
    held = [f"{word} {low:g}" for word, (low, high) in zip(words, ranges, strict=True) if low == high]
    text = f"{', '.join(searched[:-1])} and {searched[-1]}" if len(searched) > 1 else "".join(searched)
    covered = f"{text} over the whole box" if searched else "a box of one plant"
    return covered + (f"; point intervals: {', '.join(held)}" if held else "")


def search_seeds(
    spec: Spec, record: GainsRecord, sampled: dict[str, BoxPoint], corners: tuple[ModelResult, ...] = ()
) -> list[BoxPoint]:
    """Where each gated spec's searches start: its worst sample, its worst corner point
    in the check's perturbed models (``corners``) and the worst point the design path
    recorded in ``gains.yaml``'s ``robustness.worst``, each once."""
    assert spec.robustness is not None
    gated: set[str] = set(spec.robustness.held_specs)
    seeds = list(sampled.values())
    worst_corner: dict[str, BoxPoint] = {}
    for result in corners:
        scales = [getattr(result.model, name) for name in BOX_SCALES]
        for point in result.points:
            margins = dict(point.margins)
            margins["stable"] = 1 - point.figures.spectral_radius
            for name in gated & margins.keys():
                radius = None if name in SPEED_ONLY else point.figures.radius_m
                candidate = BoxPoint(name, margins[name], point.figures.speed_kmh, *scales, radius, "corner")  # type: ignore[call-arg]
                if name not in worst_corner or candidate.margin < worst_corner[name].margin:
                    worst_corner[name] = candidate
    # a corner's margin is its perturbed model's (harsh physics): the search judges the seed again in its own
    seeds += [replace(seed, margin=math.inf) for seed in worst_corner.values()]
    robustness = record.metadata.get("robustness")
    recorded = robustness.get("worst") if isinstance(robustness, dict) else None
    for entry in recorded if isinstance(recorded, list) else []:
        try:
            plant = entry.get("plant") or {}
            scales = [float(plant.get(name, BOX_NOMINAL[name])) for name in BOX_SCALES]
            name, speed = current_name(str(entry["spec"])), float(entry["speed_kmh"])
            radius = entry.get("radius_m")
            radius = None if radius is None or name in SPEED_ONLY else float(radius)
        except (AttributeError, KeyError, TypeError, ValueError):
            continue  # a hand-edited record: the other seeds remain
        if name in gated:
            seeds.append(BoxPoint(name, math.inf, speed, *scales, radius, "design"))  # type: ignore[call-arg]
    curves = {curve.radius_m for curve in spec.track.curves}
    ranges = _ranges(spec, record)
    usable = []
    for seed in seeds:
        place = [seed.speed_kmh, *seed.scales]
        inside = all(low <= value <= high for value, (low, high) in zip(place, ranges, strict=True))
        if inside and (seed.radius_m is None or seed.radius_m in curves):
            usable.append(seed)
    distinct: dict[tuple, BoxPoint] = {}
    for seed in usable:
        distinct.setdefault((seed.spec, seed.speed_kmh, seed.scales, seed.radius_m), seed)
    return [seed for seed in distinct.values() if seed.spec in sampled]


def certify_box(
    spec: Spec,
    record: GainsRecord,
    *,
    corners: tuple[ModelResult, ...] = (),
    agreement: Agreement | None = None,
) -> Certificate:
    """Sample and search the spec's robustness box for the gains of ``record``.

    ``corners``: the check's perturbed models, whose worst points seed the searches;
    ``agreement``: the two implementations' measured agreement, the only tolerance
    (None: zero).
    """
    box = spec.robustness
    assert box is not None  # the check certifies only a spec with a box
    ranges = _ranges(spec, record)
    rng = np.random.default_rng(box.noise_seed)
    count = box.samples
    samples = [
        tuple(float(rng.uniform(low, high)) if low < high else float(low) for low, high in ranges) for _ in range(count)
    ]
    with open_executor() as executor:  # local processes, or Dask with --scheduler (tuner.runtime.executor)
        items = [(spec, record, sample) for sample in samples]
        size = math.ceil(len(items) / executor.workers)  # one chunk per worker: a chunk's runs step together
        judged = executor.map_chunks(_sample_chunk, items, size, label="box samples")
        worst: dict[str, BoxPoint] = {}
        for sample, margins in zip(samples, judged, strict=True):
            for name, (margin, radius) in margins.items():
                if name not in worst or margin < worst[name].margin:
                    worst[name] = BoxPoint(name, margin, *sample, radius, "sample")  # type: ignore[arg-type, call-arg]
        seeds = search_seeds(spec, record, worst, corners)
        tasks = [(spec, record, seed) for seed in seeds]
        searches = executor.starmap(_search_task, tasks, chunk_size=1, label="box searches")
    searched = 0
    for found, evaluations in searches:
        searched += evaluations
        if found.margin < worst[found.spec].margin:
            worst[found.spec] = found
    # each sample's smallest graded margin (stable's 1 - radius only once it fails), -inf when unstable
    smallest = tuple(
        min((m for name, (m, _) in margins.items() if name != "stable" or m <= 0), default=math.inf)
        for margins in judged
    )
    ordered = tuple(sorted(worst.values(), key=lambda p: p.margin))
    return Certificate(ordered, count, searched, smallest, _note(spec, record), agreement or Agreement({}, 0))

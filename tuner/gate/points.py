"""The gate's models and its evaluation of points (:mod:`tuner.gate.gate`, docs/results.md).

:func:`check_points` judges a list of points, each one design speed of one model
(:class:`CheckModel`) at its gains, on every curve: the small-signal figures from
:mod:`tuner.gate.linear` (python-control) and the time-domain figures from the runs of
:func:`tuner.gate.simulate.simulate_runs`, every curve's run and every stable point's
step simulated together. The pass/fail rules and margins are
:func:`tuner.spec.verdicts.spec_checks` and :func:`tuner.spec.verdicts.spec_margins`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, replace

from tuner.gate.linear import closed_loop_radius, frequency_figures
from tuner.gate.simulate import BATCH_MOST, Run, Simulation, overshoot_pct, simulate_runs, step_run
from tuner.spec.schema import Curve, Disturbance, Spec, Structure
from tuner.spec.verdicts import PointFigures, decay_time_s, spec_checks, spec_margins

__all__ = [
    "BOX_NOMINAL",
    "BOX_SCALES",
    "SUBSTEPS",
    "CheckModel",
    "CheckedPoint",
    "ModelResult",
    "PointTask",
    "check_models",
    "check_point",
    "check_points",
]

SUBSTEPS = 5
"""Runge-Kutta steps per controller period (2 ms at 10 ms, a tenth of the actuator's tau);
tests/gate/test_independent.py: 5 and 20 agree to 1e-5, the gate's cost is proportional."""
_BLOWN_UP_M = 1.0  # a lateral reading or stroke beyond 1 m is a loop that has diverged
_NOT_GATING = frozenset({"lateral_target"})
_ACTUATOR_LIMITS = ("stroke", "stroke_rate")  # the specs the controller's limits would hold by cutting the command
BOX_SCALES = ("tau_scale", "speed_scale", "lever_scale", "sensor_offset_scale", "beta_scale", "beta_delay_s")
"""The dimensions of ``robustness``'s box, as :class:`CheckModel` names its fields: the
plant's scales, the measured beta's scale and its lag (s)."""
BOX_NOMINAL = {name: 0.0 if name == "beta_delay_s" else 1.0 for name in BOX_SCALES}
"""Each dimension's value at the nominal plant."""


@dataclass(frozen=True)
class CheckModel:
    """One model the gains are checked on; the scales are of the plant's actuator tau,
    lever L and sensor offset D and of the speed (true over scheduled), dimensionless.
    The controller's own model stays the spec's (:meth:`plant_options`)."""

    name: str
    tau_scale: float = 1.0
    speed_scale: float = 1.0
    lever_scale: float = 1.0
    sensor_offset_scale: float = 1.0
    beta_scale: float = 1.0  # the controller's measured beta over the true one
    beta_delay_s: float = 0.0  # the measured beta's lag behind the true one (s)
    nonlinear_sensor: bool = False
    exact_geometry: bool = False
    saturate: bool = False  # the controller's own stroke and rate limits, with anti-windup
    sensor_noise_mm: float = 0.0
    seed: int | None = None
    gated: frozenset[str] | None = None  # specs that decide the verdict; None: all but the target

    def gates(self, name: str) -> bool:
        """Whether spec ``name`` decides this model's verdict."""
        return self.gated is None or name in self.gated

    @property
    def label(self) -> str:
        """The name, with the scales of a perturbed model: tau and speed, and lever and
        sensor offset where they are not 1."""
        if self.name != "perturbed":
            return self.name
        scales = [f"tau x{self.tau_scale:g}", f"speed x{self.speed_scale:g}"]
        scales += [f"lever x{self.lever_scale:g}"] * (self.lever_scale != 1)
        scales += [f"sensor offset x{self.sensor_offset_scale:g}"] * (self.sensor_offset_scale != 1)
        scales += [f"beta x{self.beta_scale:g}"] * (self.beta_scale != 1)
        scales += [f"beta delay {1e3 * self.beta_delay_s:g} ms"] * (self.beta_delay_s != 0)
        return f"perturbed ({', '.join(scales)})"

    def plant_options(self, spec: Spec) -> dict[str, float]:
        """The plant's tau (s), lever and sensor offset (m) as the keyword options of
        :func:`tuner.gate.simulate.simulate_run` and :mod:`tuner.gate.linear`, which keep
        the spec's tau and L in the controller's feed-forward."""
        return {
            "plant_tau_s": spec.actuator.time_constant_s * self.tau_scale,
            "plant_lever_m": spec.vehicle.lever_m * self.lever_scale,
            "plant_sensor_offset_m": spec.vehicle.sensor_offset_m * self.sensor_offset_scale,
        }

    @property
    def description(self) -> str:
        """What the model simulates, in words."""
        parts = ["nonlinear sensor (eq. 1)" if self.nonlinear_sensor else "linear sensor (eq. 2)"]
        parts.append("exact geometry" if self.exact_geometry else "the spec's disturbance")
        judged = [name.replace("_", " ") for name in _ACTUATOR_LIMITS if self.gates(name)]
        saturation = "the controller's limits" + (f" ({' and '.join(judged)} judged before them)" if judged else "")
        parts.append(saturation if self.saturate else "no limits")
        noise = f"{self.sensor_noise_mm:g} mm noise (seed {self.seed})" if self.sensor_noise_mm > 0 else "no noise"
        parts.append(noise)
        return ", ".join(parts)


def check_models(spec: Spec) -> tuple[CheckModel, ...]:
    """The nominal model, the harsh one and, with ``robustness``, one perturbed model at
    every corner of the box (the product of its four intervals' ends)."""
    robustness = spec.robustness
    actuator = spec.actuator
    harsh = CheckModel(
        "harsh",
        nonlinear_sensor=True,
        exact_geometry=True,
        saturate=actuator.stroke_limit_mm is not None or actuator.stroke_rate_limit_mm_s is not None,
        sensor_noise_mm=robustness.sensor_noise_mm if robustness is not None else 0.0,
        seed=robustness.noise_seed if robustness is not None else None,
    )
    models = [CheckModel("nominal"), harsh]
    if robustness is not None:
        ends = [sorted(set(getattr(robustness, name))) for name in BOX_SCALES]  # a point interval once
        gated = frozenset(robustness.held_specs)
        for scales in itertools.product(*ends):
            models.append(replace(harsh, name="perturbed", gated=gated, **dict(zip(BOX_SCALES, scales, strict=True))))
    return tuple(models)


@dataclass(frozen=True)
class CheckedPoint:
    """The figures at one grid point of one model, its margins and the gains used.

    ``cut``: the limits the controller cut the command at, each with the figure of the
    command before the limit (the stroke's peak, mm; the largest change a period over
    ``Ts`` that the rate limit cut, mm/s); a cut rate limit fails a gating stroke rate.
    ``saturated``: those of them that do not gate the point (reported at the limit).
    """

    figures: PointFigures
    margins: dict[str, float]
    gains: dict[str, float]
    saturated: frozenset[str] = frozenset()
    gated: frozenset[str] | None = None
    cut: dict[str, float] = field(default_factory=dict)

    def gating(self, name: str) -> bool:
        """Whether spec ``name`` decides this point's verdict (the rest is reported)."""
        return name not in _NOT_GATING and (self.gated is None or name in self.gated)

    @property
    def passed(self) -> bool:
        """All gating specs hold."""
        return not self.failing

    @property
    def failing(self) -> list[str]:
        """Names of the gating specs that do not hold."""
        return [name for name, ok in self.figures.checks.items() if not ok and self.gating(name)]

    @property
    def reported(self) -> list[str]:
        """Names of the specs that do not hold here but do not gate this model."""
        return [name for name, ok in self.figures.checks.items() if not ok and not self.gating(name)]

    @property
    def smallest_margin(self) -> tuple[str, float] | None:
        """The spec with the smallest relative margin, and that margin."""
        if not self.margins:
            return None
        return min(self.margins.items(), key=lambda item: item[1])


@dataclass(frozen=True)
class ModelResult:
    """Every checked point of one model."""

    model: CheckModel
    points: tuple[CheckedPoint, ...]

    @property
    def passed(self) -> bool:
        return all(point.passed for point in self.points)


def _run_spec(spec: Spec, model: CheckModel) -> Spec:
    if not model.exact_geometry or spec.track.disturbance is Disturbance.EXACT:
        return spec
    return spec.model_copy(update={"track": spec.track.model_copy(update={"disturbance": Disturbance.EXACT})})


PointTask = tuple[Spec, CheckModel, dict[str, float], float, list[Curve] | None]
"""One point to check: spec, model, gains, design speed (km/h) and the curves (None: the spec's)."""


@dataclass(frozen=True)
class _Linear:
    """A point's small-signal figures: the closed loop's spectral radius, the frequency
    figures, and the step run (None when unstable: no finite figure)."""

    radius: float
    figures: dict[str, float | None]
    step: Run | None


def _linear(spec: Spec, model: CheckModel, gains: dict[str, float], speed_kmh: float) -> _Linear:
    plant = model.plant_options(spec)
    actual_kmh = speed_kmh * model.speed_scale
    radius = closed_loop_radius(spec, gains, actual_kmh, **plant)
    if not radius < 1:  # as tuner.model.evaluate: an unstable loop (or a radius not a number) has no finite figure
        unstable = {
            "max_sensitivity": math.inf,
            "noise_gain": math.inf,
            "max_complementary_sensitivity": math.inf,
            "outer_first_crossing_rad_s": 0.0,
            "outer_last_crossing_rad_s": 0.0,
            "inner_bandwidth_rad_s": math.inf if spec.controller.structure is not Structure.F_PI else None,
            "outer_bandwidth_rad_s": 0.0,
            "outer_max_sensitivity": math.inf,
            "inner_max_sensitivity": math.inf if spec.controller.has_inner_loop else None,
            "delay_margin_s": 0.0,
        }
        return _Linear(radius, unstable, None)
    step = step_run(spec, gains, speed_kmh, substeps=SUBSTEPS, speed_scale=model.speed_scale, **plant)
    return _Linear(radius, frequency_figures(spec, gains, actual_kmh, **plant), step)


def _curve_run(spec: Spec, model: CheckModel, gains: dict[str, float], speed_kmh: float, curve: Curve) -> Run:
    """The run of one curve; a saturating model runs the controller's limits, as the vehicle does."""
    return Run(
        spec,
        gains,
        speed_kmh,
        curve,
        substeps=SUBSTEPS,
        speed_scale=model.speed_scale,
        nonlinear_sensor=model.nonlinear_sensor,
        saturate=model.saturate,
        sensor_noise_mm=model.sensor_noise_mm,
        seed=model.seed,
        divergence_m=_BLOWN_UP_M,
        beta_scale=model.beta_scale,
        beta_delay_s=model.beta_delay_s,
        **model.plant_options(spec),
    )


def _judged(model: CheckModel) -> frozenset[str]:
    """The controller's limits that gate ``model``: judged on the command before the limit,
    so that a cut command fails; judged after it, a limit could never fail. A
    limit only reported cuts the command as on the vehicle and is reported at the limit."""
    return frozenset(name for name in _ACTUATOR_LIMITS if name not in _NOT_GATING and model.gates(name))


def _limited(spec: Spec, model: CheckModel, peaks: tuple) -> tuple[float, float, frozenset[str], dict[str, float]]:
    """The stroke and stroke-rate figures (mm, mm/s) of a saturating model's run from its
    :func:`_peaks`, the limits it saturated at (those that cut and do not gate) and every
    limit that cut, with the command's figure before it (mm, mm/s).

    A gated stroke is the peak of the command before the limit: where the stroke limit
    cut, it exceeds the limit and fails. A gated stroke rate stays the actuator's rate
    ``L dtheta/dt`` (the design model's figure); where the rate limit cut the command it
    fails, with the change a period over ``Ts`` the command asked for. A limit that does
    not gate the model and cut the command is reported at the limit. A run no limit cut
    has the figures of the unlimited run: its command is the stroke.
    """
    _, stroke, rate, command, stroke_cut, rate_asked = peaks
    actuator, judged = spec.actuator, _judged(model)
    cut = {"stroke": command} if stroke_cut else {}
    cut.update({"stroke_rate": rate_asked} if rate_asked > 0 else {})
    saturated = frozenset(cut) - judged
    if "stroke" in judged:
        stroke = command
    elif "stroke" in saturated:
        stroke = actuator.stroke_limit_mm
    if "stroke_rate" in saturated:
        rate = actuator.stroke_rate_limit_mm_s
    return stroke, rate, saturated, cut


def _checked(
    spec: Spec,
    model: CheckModel,
    gains: dict[str, float],
    speed_kmh: float,
    curve: Curve,
    linear: _Linear,
    overshoot: float,
    peaks: tuple[float, float, float] | None,
) -> CheckedPoint:
    """One curve's point from the figures: ``peaks`` (:func:`_peaks`) None where the loop is
    unstable or its run diverged."""
    lateral, stroke, rate = peaks[:3] if peaks is not None else (math.inf,) * 3
    saturated: frozenset[str] = frozenset()
    cut: dict[str, float] = {}
    if model.saturate and peaks is not None:
        stroke, rate, saturated, cut = _limited(spec, model, peaks)
    figures = linear.figures
    inner, outer = figures["inner_bandwidth_rad_s"], figures["outer_bandwidth_rad_s"]
    ratio = None if inner is None else (inner / outer if outer > 0 else math.inf)  # type: ignore[operator]  # unstable: outer is 0
    values = {
        "lateral_peak_mm": lateral,
        "overshoot_pct": overshoot,
        "inner_bandwidth_rad_s": inner,
        "outer_first_crossing_rad_s": figures["outer_first_crossing_rad_s"],
        "outer_last_crossing_rad_s": figures["outer_last_crossing_rad_s"],
        "outer_bandwidth_rad_s": outer,
        "bandwidth_ratio": ratio,
        "max_sensitivity": figures["max_sensitivity"],
        "max_complementary_sensitivity": figures["max_complementary_sensitivity"],
        "noise_gain": figures["noise_gain"],
        "stroke_peak_mm": stroke,
        "stroke_rate_peak_mm_s": rate,
        "spectral_radius": linear.radius,
        "slowest_decay_s": decay_time_s(linear.radius, spec.controller.sample_time_s),
        "outer_max_sensitivity": figures["outer_max_sensitivity"],
        "inner_max_sensitivity": figures["inner_max_sensitivity"],
        "delay_margin_s": figures["delay_margin_s"],
    }
    checks = spec_checks(spec, values)
    checks["stable"] = checks["stable"] and peaks is not None
    rate_cut = "stroke_rate" in cut and "stroke_rate" not in saturated  # a gated stroke rate the limit cut
    if rate_cut:
        checks["stroke_rate"] = False
    point_figures = PointFigures(
        speed_kmh=speed_kmh,
        radius_m=curve.radius_m,
        angle_deg=curve.angle_deg,
        steady_state_error_mm=math.nan,  # not recomputed: no spec gates it
        checks=checks,
        **values,  # type: ignore[arg-type]  # None where a figure is absent, as PointFigures takes it
    )
    margins = spec_margins(spec, point_figures)
    if rate_cut:  # how far the command asked beyond the rate limit
        limit = spec.actuator.stroke_rate_limit_mm_s
        assert limit is not None  # a cut rate: the spec limits it
        margins["stroke_rate"] = min(margins["stroke_rate"], (limit - cut["stroke_rate"]) / limit)
    return CheckedPoint(point_figures, margins, dict(gains), saturated, model.gated, cut)


def _peaks(run: Simulation) -> tuple[float, float, float, float, bool, float] | None:
    """Lateral peak, stroke and stroke-rate peaks (mm, mm/s), the command's peak before the
    limits (mm), whether the stroke limit cut and the rate the rate limit cut (mm/s, 0:
    never) of a run; None if it diverged."""
    if run.diverged:
        return None
    return (
        run.lateral_peak_mm,
        run.stroke_peak_mm,
        run.stroke_rate_peak_mm_s,
        run.command_peak_mm,
        run.stroke_cut,
        run.rate_cut_mm_s,
    )


def _simulated(runs: list[Run], steps: int) -> list:
    """The figures of each run, the first ``steps`` of them step responses (their
    overshoot, %) and the others curves (:func:`_peaks`). The runs are simulated in
    batches of at most :data:`tuner.gate.simulate.BATCH_MOST`, long and short ones
    mixed, and each batch's signals are let go once read: only the figures are kept."""
    figures: list = [None] * len(runs)
    batches = math.ceil(len(runs) / BATCH_MOST)
    for part in range(batches):
        indices = range(part, len(runs), batches)
        for index, run in zip(indices, simulate_runs([runs[index] for index in indices]), strict=True):
            figures[index] = overshoot_pct(run) if index < steps else _peaks(run)
    return figures


def check_points(tasks: list[PointTask], *, overshoot: bool = True) -> list[list[CheckedPoint]]:
    """Every curve of every point of ``tasks``, the time-domain runs of all of them (each
    curve's and each stable point's step) simulated together by
    :func:`tuner.gate.simulate.simulate_runs`; one list per task, in order. The figures
    are those each point gives alone: a batch shares array operations, never values.

    Points of one plant, actual speed and gains (the nominal and harsh models at one
    speed) share their small-signal figures and step run, computed once. With
    ``overshoot`` False no step is simulated and a stable point's overshoot is NaN (its
    check fails, its margin is ``-inf``): for a caller that reads no overshoot (the box
    certificate of :mod:`tuner.gate.certify`, unless the box gates it).
    """
    linears: dict[tuple, _Linear] = {}
    keys = []
    for spec, model, gains, speed, _ in tasks:
        plant = tuple(sorted(model.plant_options(spec).items()))
        key = (id(spec), tuple(sorted(gains.items())), speed, model.speed_scale, plant)  # tasks hold their specs
        if key not in linears:
            linears[key] = _linear(spec, model, gains, speed)
        keys.append(key)
    stepped = [key for key, linear in linears.items() if linear.step is not None] if overshoot else []
    runs: list[Run] = [step for key in stepped if (step := linears[key].step) is not None]
    run_specs: dict[
        tuple[int, bool], Spec
    ] = {}  # one exact-geometry copy of each spec, so that its beta samples are built once
    curve_runs: list[list[int | None]] = []
    for (spec, model, gains, speed, curves), key in zip(tasks, keys, strict=True):
        run_spec = run_specs.setdefault((id(spec), model.exact_geometry), _run_spec(spec, model))
        indices = []
        for curve in spec.track.curves if curves is None else curves:
            indices.append(None if linears[key].step is None else len(runs))
            if linears[key].step is not None:
                runs.append(_curve_run(run_spec, model, gains, speed, curve))
        curve_runs.append(indices)
    figures = _simulated(runs, len(stepped))
    overshoots = dict(zip(stepped, figures, strict=False))
    answers = []
    for (spec, model, gains, speed, curves), key, indices in zip(tasks, keys, curve_runs, strict=True):
        chosen = spec.track.curves if curves is None else curves
        linear = linears[key]
        overshoot_figure = overshoots.get(key, math.inf if linear.step is None else math.nan)
        answers.append(
            [
                _checked(
                    spec, model, gains, speed, curve, linear, overshoot_figure, None if at is None else figures[at]
                )
                for curve, at in zip(chosen, indices, strict=True)
            ]
        )
    return answers


def check_point(
    spec: Spec, model: CheckModel, gains: dict[str, float], speed_kmh: float, curves: list[Curve] | None = None
) -> list[CheckedPoint]:
    """Every curve (or those of ``curves``) at one design speed (km/h) of one model:
    :func:`check_points` of one task."""
    return check_points([(spec, model, gains, speed_kmh, curves)])[0]

"""The spec file: YAML in, frozen and validated objects out (docs/spec.md).

Every model forbids unknown keys, takes numbers strictly (a quoted number or a YAML
boolean is a wrong type) within a plausible range stated with its reason
(:func:`~tuner.spec.validation.ranged`; :func:`~tuner.spec.validation.field_reference` lists
them), and checks physical sense and a work budget on construction, so code
downstream never re-checks a spec. :func:`load_spec` is the one way in: it reads the
file with :func:`~tuner.core.reader.read_yaml` and turns any failure into a
:class:`~tuner.core.errors.SpecError` whose one-line message names the file and the field.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictStr,
    ValidationError,
    field_validator,
    model_validator,
)

from tuner.core.errors import SpecError
from tuner.core.reader import clean, quote, read_bytes, read_yaml
from tuner.spec.budget import (
    MAX_BREAKPOINTS,
    MAX_GRID_POINTS,
    MAX_GRID_SAMPLES,
    MAX_RUN_SAMPLES,
    MAX_STEP_SAMPLES,
    check_work_budget,
)
from tuner.spec.figures import current_name
from tuner.spec.speed_changes import SpeedChange, check_speed_changes
from tuner.spec.validation import Plausible, field_reference, ranged, validation_message, validation_messages

__all__ = [
    "Structure",
    "Topology",
    "Discretization",
    "Disturbance",
    "Objective",
    "BandwidthDefinition",
    "DEFAULT_BANDWIDTH_RATIO",
    "GAIN_KEYS",
    "Vehicle",
    "Actuator",
    "Controller",
    "Curve",
    "SpeedChange",
    "Track",
    "Operating",
    "Specs",
    "Solver",
    "Robustness",
    "Spec",
    "GAIN_RANGE",
    "FILTER_RANGE",
    "MAX_RUN_SAMPLES",
    "MAX_STEP_SAMPLES",
    "MAX_GRID_POINTS",
    "MAX_GRID_SAMPLES",
    "MAX_BREAKPOINTS",
    "check_gain_keys",
    "check_gain_values",
    "load_spec",
    "spec_reference",
    "spec_sha256",
    "validation_message",
]


# Strict finite numbers without a range, for fields still to get one; every field of a
# spec should say its plausible range with ranged(low, high, unit, reason) instead
# (tests/spec/test_input.py checks that each number of the default spec has one).
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False, strict=True)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False, strict=True)]


class Structure(StrEnum):
    """Controller structure of the paper's section 4."""

    PII = "PII"
    F_PI = "F-PI"
    F_PII = "F-PII"


class Topology(StrEnum):
    """``series``: u = C2(C1(e)); ``cascade``: an inner loop on the sampled angle."""

    SERIES = "series"
    CASCADE = "cascade"


class Feedforward(StrEnum):
    """Where the cascade's feed-forward enters (docs/model.md, the loop).

    ``two_degree_of_freedom``: the stroke command gets eq. 17's ``G_f beta`` and the
    inner loop's reference the angle the actuator model predicts for it, so C2 acts on
    what the feed-forward leaves; ``reference``: only ``-beta / (tau_f s + 1)`` on the
    inner loop's reference, nothing at the stroke. Series and F-PI put eq. 17 at the
    stroke whatever this says.
    """

    TWO_DEGREE_OF_FREEDOM = "two_degree_of_freedom"
    REFERENCE = "reference"


class Discretization(StrEnum):
    """How the PI integrators and the feed-forward filter are discretised."""

    BACKWARD_EULER = "backward_euler"
    TUSTIN = "tustin"


class Disturbance(StrEnum):
    """``exact`` chord geometry, the paper's ``quadratic`` eqs. 4-6, or eq. 8 unbounded."""

    EXACT = "exact"
    QUADRATIC = "quadratic"
    QUADRATIC_UNBOUNDED = "quadratic_unbounded"


class Objective(StrEnum):
    """What ``tuner tune`` minimises; the other specs are constraints."""

    LATERAL_PEAK = "lateral_peak"
    MAX_SENSITIVITY = "max_sensitivity"
    NOISE_GAIN = "noise_gain"


class BandwidthDefinition(StrEnum):
    """Which -3 dB crossing of ``|T_outer|`` is the outer bandwidth of the ratio spec.

    ``separation``: the highest frequency at which ``|T_outer|`` crosses -3 dB from
    above (the textbook T-bandwidth, Skogestad and Postlethwaite section 2.4.5), so a
    loop whose ``|T_outer|`` dips below -3 dB and rises again has not separated;
    ``first_crossing``: the first crossing (python-control's ``bandwidth()``, the
    paper's figures). The inner bandwidth is the first crossing of ``|T_inner|`` in both.
    """

    SEPARATION = "separation"
    FIRST_CROSSING = "first_crossing"


GAIN_KEYS: dict[Structure, tuple[str, ...]] = {
    Structure.PII: ("kp1", "ki1", "kp2", "ki2"),
    Structure.F_PI: ("kp", "ki", "tau_f_s"),
    Structure.F_PII: ("kp1", "ki1", "kp2", "ki2", "tau_f_s"),
}


# The gains' own range: six decades either side of the paper's (0.16 to 7, eq. 20)
# reach well past any design; beyond them the discrete loop's matrices lose every
# digit (kp1 = 1e308 overflows to inf).
GAIN_RANGE = Plausible(1e-6, 1e6, "", "a PI gain within six decades of the paper's 0.16 to 7")
# tau_f_s is a time constant of the feed-forward filter, 3 s in the paper's experiment
FILTER_RANGE = Plausible(1e-3, 1e3, "s", "the feed-forward filter's time constant, 3 s in the paper")
if TYPE_CHECKING:  # to the type checker the ranged numbers are their Python types
    Gain = float
else:
    Gain = ranged(
        min(GAIN_RANGE.low, FILTER_RANGE.low),
        max(GAIN_RANGE.high, FILTER_RANGE.high),
        "",
        "kp and ki within six decades of the paper's 0.16 to 7; tau_f_s from 1 ms to 1000 s",
    )


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


class Vehicle(_Frozen):
    """Geometry of the wagon (metres): wheelbase P, sensor offset D, lever L."""

    wheelbase_m: ranged(1.0, 30.0, "m", "pivot to pivot of a tram wagon: 6.5 m in the paper, 30 m is a whole tram")
    sensor_offset_m: ranged(0.0, 5.0, "m", "the lateral sensor sits near the wheel axis: 0.36 m in the paper")
    lever_m: ranged(0.05, 5.0, "m", "the steering lever is tens of centimetres: 0.78 m in the paper")
    # VBZ Zurich runs on metre gauge; used by eq. 1 only
    gauge_m: ranged(0.6, 1.8, "m", "tram gauges run from 600 mm to the 1668 mm Iberian gauge") = 1.0


class Actuator(_Frozen):
    """First-order actuator (eq. 7) and its optional stroke and rate limits."""

    time_constant_s: ranged(
        0.001, 1.0, "s", "a steering actuator answers in 1 ms to 1 s, 23 ms here; a larger value is probably ms"
    )
    stroke_limit_mm: ranged(1.0, 1000.0, "mm", "a stroke of more than 1 m does not fit under a tram") | None = None
    stroke_rate_limit_mm_s: (
        ranged(1.0, 10_000.0, "mm/s", "steering needs about L V / R, 195 mm/s at 18 km/h on 20 m") | None
    ) = None


class Controller(_Frozen):
    """Structure, topology, sampling and (optionally) the gains to analyse."""

    structure: Structure
    topology: Topology = Topology.SERIES
    sample_time_s: ranged(
        1e-4, 0.1, "s", "a steering controller samples at 10 Hz to 10 kHz, 10 ms in the paper; 10 is probably ms"
    )
    delay_samples: ranged(0, 10, "periods", "a computational delay of a few periods", integer=True) = 1
    discretization: Discretization = Discretization.BACKWARD_EULER
    # the cascade F-PII's feed-forward path; the reference-only form re-verifies older designs
    feedforward: Feedforward = Feedforward.TWO_DEGREE_OF_FREEDOM
    gains: dict[StrictStr, Gain] | None = None

    @model_validator(mode="after")
    def _gains_fit_structure(self) -> Controller:
        if self.structure is Structure.F_PI and self.topology is Topology.CASCADE:
            raise ValueError("topology: cascade needs two loops; F-PI has one, use series")
        if self.feedforward is Feedforward.REFERENCE and not self.reference_feedforward:
            raise ValueError(
                "feedforward: reference is the cascade F-PII's reference-only path; "
                f"{self.structure.value} in {self.topology.value} has none, leave it out"
            )
        if self.gains is not None:
            check_gain_keys(self.gains, self.structure, "gains")
            check_gain_values(self.gains, "gains")
        return self

    @property
    def gain_keys(self) -> tuple[str, ...]:
        """The gain names of this structure, in the order the loop takes them."""
        return GAIN_KEYS[self.structure]

    @property
    def reference_feedforward(self) -> bool:
        """A cascade F-PII: its feed-forward may take the reference-only path."""
        return self.structure is Structure.F_PII and self.topology is Topology.CASCADE

    @property
    def predicts_angle(self) -> bool:
        """The two-degree-of-freedom cascade: the inner reference carries the angle the
        actuator model predicts for the feed-forward's stroke."""
        return self.reference_feedforward and self.feedforward is Feedforward.TWO_DEGREE_OF_FREEDOM

    @property
    def has_inner_loop(self) -> bool:
        """An inner loop closes on the sampled angle: two PI blocks in a cascade (series and
        F-PI close one loop)."""
        return self.structure is not Structure.F_PI and self.topology is Topology.CASCADE


def check_gain_keys(gains: Mapping[str, object], structure: Structure, where: str) -> None:
    """Raise ``ValueError`` unless ``gains`` has exactly the keys of ``structure``."""
    expected = GAIN_KEYS[structure]
    missing = [k for k in expected if k not in gains]
    unknown = [k for k in gains if k not in expected]
    if missing or unknown:
        raise ValueError(
            f"{where}: {structure.value} takes {', '.join(expected)}; "
            f"missing {quote(missing) if missing else 'none'}, unknown {quote(unknown) if unknown else 'none'}"
        )


def check_gain_values(gains: dict[str, float], where: str) -> None:
    """Raise ``ValueError`` naming ``where.key`` for a gain outside its plausible range.

    ``tau_f_s`` takes :data:`FILTER_RANGE`, every other gain :data:`GAIN_RANGE`.
    """
    for key, value in gains.items():
        _check_gain(key, value, f"{where}.{clean(str(key), 40)}")


def _check_gain(key: str, value: object, field: str) -> None:
    plausible = FILTER_RANGE if key == "tau_f_s" else GAIN_RANGE
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not plausible.contains(value):
        raise ValueError(plausible.refusal(field, value))


class Curve(_Frozen):
    """One curve: radius (m) and total deflection, tangent to tangent (degrees)."""

    radius_m: ranged(10.0, 10_000.0, "m", "tram curves start near 15 m in depot loops; past 10 km a curve is straight")
    angle_deg: ranged(0.0, 179.0, "deg", "one curve turns less than a U-turn; split a loop into curves", low_open=True)


class Track(_Frozen):
    """The curves to drive, their transitions and the disturbance model.

    Either ``curves`` or ``route_file``: a CSV of a whole line's curves, each with its
    own transition and speed limit, relative to the spec file (read by
    :func:`tuner.spec.route.load_route`; only ``tuner route`` takes such a spec).
    """

    if TYPE_CHECKING:
        # Every command but `tuner route` refuses a route spec, and tuner.gate.route drives
        # copies of a route spec with their curves filled in: past the readers every spec
        # has its curves, which is what the type checker is told.
        curves: list[Curve]
    else:
        curves: Annotated[list[Curve], Field(min_length=1, max_length=50)] | None = None
    route_file: Annotated[str, Field(min_length=1, max_length=4096, strict=True)] | None = None
    transition_m: ranged(0.0, 200.0, "m", "clothoid transitions on tram track are 0 to tens of metres") = 0.0
    disturbance: Disturbance = Disturbance.EXACT
    lead_s: ranged(0.0, 60.0, "s", "straight driven before the curve; the loop is at rest", low_open=True) = 1.0
    settle_s: ranged(0.0, 60.0, "s", "the loop settles within seconds; a minute is plenty", low_open=True) = 8.0
    # runs whose speed changes through a curve (tuner.spec.speed_changes); analyze and check evaluate them
    speed_changes: Annotated[list[SpeedChange], Field(max_length=50)] = []

    @model_validator(mode="after")
    def _curves_or_route(self) -> Track:
        if (self.curves is None) == (self.route_file is None):
            raise ValueError("curves: give exactly one of track.curves and track.route_file")
        if self.route_file is not None and self.speed_changes:
            raise ValueError("speed_changes: a route's curves have no speed changes; use track.curves")
        if self.route_file is not None and self.transition_m != 0:
            raise ValueError("transition_m: a route gives each curve's transition_m in its file; remove this key")
        return self


class Operating(_Frozen):
    """Speeds of the grid (km/h) and, for a schedule, its breakpoint step (km/h)."""

    speeds_kmh: Annotated[
        list[ranged(0.5, 100.0, "km/h", "trams run from walking pace to 80 km/h on their own track")],
        Field(min_length=1, max_length=50),
    ]
    schedule_step_kmh: ranged(0.1, 50.0, "km/h", "breakpoints a tenth of a km/h to 50 km/h apart") | None = None
    # weight of the squared second differences of the breakpoints' log-gains in the
    # schedule NLP's objective (the objective is the worst lateral peak over its limit)
    schedule_smoothing: ranged(0.0, 10.0, "", "small: the worst lateral peak over its limit is about 0.3") = 1e-3
    schedule_between: ranged(0, 20, "", "speeds inside each interval where the NLP holds every spec", integer=True) = 4
    schedule_verify: ranged(
        10, 100, "", "speeds inside each interval where the figures code verifies the schedule", integer=True
    ) = 10

    @field_validator("speeds_kmh")
    @classmethod
    def _sorted_unique(cls, speeds: list[float]) -> list[float]:
        if len(set(speeds)) != len(speeds):
            raise ValueError(f"expected distinct speeds, got {quote(speeds)}")
        return sorted(speeds)


if TYPE_CHECKING:
    _Ratio = float
else:
    _Ratio = ranged(1.0, 1000.0, "", "inner over outer bandwidth: a cascade's inner loop is the faster one")

DEFAULT_BANDWIDTH_RATIO = (5.0, 1000.0)
"""The inner/outer bandwidth window a cascade is held to when its spec sets no
``specs.bandwidth_ratio``: at least 5, the lower edge of the paper's window (section 4:
5 to 10). Below it the outer loop is not slow enough for the inner one to look like a
unit gain to it, and nothing keeps a two-loop design a cascade (a spec with no window
tunes to an outer loop faster than its inner one). Its upper edge is the top of the
field's range: the paper's 10 bounds how fast the inner loop runs, which the stroke rate
and noise gain limits hold directly where the spec sets them."""


class Specs(_Frozen):
    """The requirements checked at every grid point.

    ``lateral_peak_mm`` is the hard allowance; ``lateral_target_mm`` the design
    target, reported but not gating. Each other limit is optional, but for two with
    defaults: ``max_sensitivity`` (2.0) and ``slowest_decay_s``.

    ``bandwidth_ratio``: the window of inner over outer bandwidth; a cascade whose spec
    leaves it out is held to :data:`DEFAULT_BANDWIDTH_RATIO` (at least 5), and
    ``bandwidth_ratio: off`` (or null) holds it to none.
    ``bandwidth_definition`` says which crossing of ``|T_outer|`` the ratio takes
    (:class:`BandwidthDefinition`); ``max_complementary_sensitivity`` bounds the peak
    of ``|T_outer|`` over frequency (None: not checked).

    The margins a commissioning engineer checks (docs/figures.md), each optional:
    ``max_outer_sensitivity`` bounds the outer loop's own Ms (the loop broken at the
    lateral reading, the inner loop closed; with one loop, series or F-PI, its Ms there,
    the same as Ms), ``max_inner_sensitivity`` the inner loop's alone (the outer loop
    open; the cascade only), ``min_delay_margin_s`` (s) the dead time before the plant
    the loop must stand.

    ``min_margin_pct`` (%): a design is ``met`` only when every limit holds with at
    least this margin, relative to the limit (:func:`tuner.spec.verdicts.spec_margins`);
    the tune designs against the limits moved in by it. ``allow_gains_on_bounds``:
    which gains may end on a bound of the search box in a ``met`` design (``true``
    every one, ``false`` none, or a list of gain names); see :mod:`tuner.spec.trust`.

    ``slowest_decay_s`` (s): every closed-loop mode decays at least this fast, the
    spectral radius ``rho <= exp(-Ts / slowest_decay_s)``; the figure is ``-Ts /
    ln(rho)``. The default is 20 s because the feed-forward filter's own pole, with
    ``tau_f`` up to the 10 s of the default bounds, decays in about ``tau_f`` and must
    stay inside it, while a loop that is stable by the letter only fails: t2000's
    first committed schedule has ``rho = 0.999995``, a 2000 s mode (an outer
    integrator almost gone).
    """

    lateral_peak_mm: ranged(0.1, 100.0, "mm", "the wheelset's lateral play in the track is millimetres, 8 mm here")
    lateral_target_mm: ranged(0.1, 100.0, "mm", "a design target below the lateral allowance") | None = None
    bandwidth_ratio: tuple[_Ratio, _Ratio] | None = None
    bandwidth_definition: BandwidthDefinition = BandwidthDefinition.SEPARATION
    overshoot_pct: ranged(0.0, 100.0, "%", "overshoot of the step response in percent") | None = None
    # the usual robustness limit when the spec sets none (gain margin >= 2, phase margin >= 29 deg)
    max_sensitivity: (
        ranged(1.0, 10.0, "", "Ms is above 1; 1.2 to 2 is usual, past 10 nothing is robust", low_open=True) | None
    ) = 2.0
    max_noise_gain: ranged(1e-3, 1e6, "", "peak of abs(C S), stroke per unit of sensor noise: 20 here") | None = None
    step_duration_s: ranged(0.1, 120.0, "s", "a step response settles in seconds") = 10.0
    max_complementary_sensitivity: (
        ranged(1.0, 10.0, "", "Mt, peak of abs(T_outer), is at least 1; 1.2 to 1.5 is usual") | None
    ) = None
    max_outer_sensitivity: (
        ranged(1.0, 10.0, "", "an Ms is above 1; 1.2 to 2 is usual, past 10 nothing is robust", low_open=True) | None
    ) = None
    max_inner_sensitivity: (
        ranged(1.0, 10.0, "", "an Ms is above 1; 1.2 to 2 is usual, past 10 nothing is robust", low_open=True) | None
    ) = None
    min_delay_margin_s: (
        ranged(0.0, 10.0, "s", "a dead time of milliseconds to a second before the actuator", low_open=True) | None
    ) = None
    # 20 s: above the 10 s of tau_f's default bound, far below t2000's first 2000 s mode
    slowest_decay_s: ranged(0.01, 1000.0, "s", "closed-loop modes decay in seconds; 20 s admits tau_f of 10 s") = 20.0
    # 0.5% of each limit: 20 times the largest disagreement of the design's and the
    # check's margins on t2000 (docs/spec.md, honest verdicts); 0 accepts a touched limit
    min_margin_pct: ranged(0.0, 20.0, "%", "a margin of a few percent of a limit at most; 0.5 by default") = 0.5
    # the gains that may end on a bound of the search box (true: every gain)
    allow_gains_on_bounds: StrictBool | tuple[StrictStr, ...] = False

    @field_validator("bandwidth_ratio", mode="before")
    @classmethod
    def _off(cls, window: object) -> object:
        return None if window is False or window == "off" else window  # YAML reads `off` as false

    @field_validator("bandwidth_ratio")
    @classmethod
    def _ordered(cls, window: tuple[float, float] | None) -> tuple[float, float] | None:
        if window is not None and window[0] >= window[1]:
            raise ValueError(f"expected [low, high] with low < high, got {list(window)}")
        return window

    @model_validator(mode="after")
    def _target_inside_allowance(self) -> Specs:
        if self.lateral_target_mm is not None and self.lateral_target_mm > self.lateral_peak_mm:
            raise ValueError(
                f"lateral_target_mm: expected at most lateral_peak_mm ({self.lateral_peak_mm:g} mm), "
                f"got {self.lateral_target_mm:g}"
            )
        return self


if TYPE_CHECKING:
    _Seed = int
else:
    _Seed = ranged(0, 2**32 - 1, "", "numpy seeds are non-negative", integer=True)


class Solver(_Frozen):
    """Options of the tuning run."""

    starts: ranged(1, 64, "", "IPOPT runs from different starts", integer=True) = 2
    # processes running the starts
    workers: ranged(1, 64, "", "processes; more than the machine's cores only queue", integer=True) = 2
    # restart from the best answer once per gain that ended on a bound, that gain moved
    # a decade inside: a bound often marks the edge of a basin, not the optimum
    bound_restarts: StrictBool = True
    max_iter: ranged(1, 10_000, "", "IPOPT iterations per run; 200 by default", integer=True) = 200
    tolerance: ranged(1e-12, 0.1, "", "IPOPT's relative tolerance", low_open=False) = 1e-6
    hessian: Literal["exact", "limited-memory"] = "limited-memory"
    seed: _Seed = 0
    # the whole tune's wall-clock budget: every IPOPT run gets what is left of it, and a
    # tune that reaches it ends with the best verified design so far (status time_limit)
    time_limit_s: ranged(1.0, 86400.0, "s", "seconds to a day; 300 by default") = 300.0


GatedSpec = Literal[
    "stable",
    "lateral_peak",
    "stroke",
    "stroke_rate",
    "overshoot",
    "max_sensitivity",
    "noise_gain",
    "bandwidth_ratio",
    "max_complementary_sensitivity",
    "slowest_decay",
    "outer_sensitivity",
    "inner_sensitivity",
    "delay_margin",
]


if TYPE_CHECKING:
    _Scale = float
    _Lag = float
else:
    _Scale = ranged(0.1, 10.0, "", "a tenth to ten times the nominal value")
    _Lag = ranged(0.0, 0.1, "s", "a measurement lags by a few controller periods at most")
Interval = tuple[_Scale, _Scale]


class Robustness(_Frozen):
    """The uncertainty box of the plant, [min, max] scales of its nominal values, and
    how the tuner and the independent check treat it (docs/spec.md, docs/model.md)."""

    tau_scale: Interval = (0.7, 1.3)  # actuator time constant (fitted, not in the paper)
    speed_scale: Interval = (0.9, 1.1)  # true speed over the scheduled one
    lever_scale: Interval = (1.0, 1.0)  # plant lever L (vehicle tolerance)
    sensor_offset_scale: Interval = (1.0, 1.0)  # plant sensor offset D (vehicle tolerance)
    # the measured beta (encoder or track map) over the true one, and its lag behind it (s)
    beta_scale: Interval = (1.0, 1.0)
    beta_delay_s: tuple[_Lag, _Lag] = (0.0, 0.0)
    # worst_case: the gated specs are held over the whole box by the tuner; nominal:
    # tuned on the nominal plant only, the box is checked
    tune: Literal["worst_case", "nominal"] = "worst_case"
    samples: ranged(0, 5000, "", "Monte Carlo samples of the box in `tuner check`", integer=True) = 200
    sensor_noise_mm: ranged(0.0, 10.0, "mm", "standard deviation of the lateral sensor's noise") = 0.0
    noise_seed: _Seed = 1
    # The specs that must hold over the whole box. Ms is the robust-stability margin;
    # the bandwidth ratio and the overshoot are design-model specs, nominal only unless
    # listed here.
    gated_specs: tuple[GatedSpec, ...] = (
        "stable",
        "lateral_peak",
        "stroke",
        "stroke_rate",
        "max_sensitivity",
        "noise_gain",
    )

    @property
    def held_specs(self) -> tuple[str, ...]:
        """The specs held over the whole box: ``gated_specs``, and with ``stable`` among them
        ``slowest_decay`` too, so that "stable over the box" means every mode decays within
        ``specs.slowest_decay_s`` at every plant of it, not a spectral radius a hair below 1
        (docs/model.md, the gate's models in the tune)."""
        extra = ("slowest_decay",) if "stable" in self.gated_specs and "slowest_decay" not in self.gated_specs else ()
        return (*self.gated_specs, *extra)

    @field_validator("gated_specs", mode="before")
    @classmethod
    def _current_names(cls, names: object) -> object:
        """A spec's former name (``complementary_sensitivity``) read as its name now."""
        if isinstance(names, (list, tuple)):
            return [current_name(name) if isinstance(name, str) else name for name in names]
        return names

    @field_validator("tau_scale", "speed_scale", "lever_scale", "sensor_offset_scale", "beta_scale", "beta_delay_s")
    @classmethod
    def _interval(cls, interval: tuple[float, float]) -> tuple[float, float]:
        if interval[0] > interval[1]:
            raise ValueError(f"expected [min, max] with min <= max, got {list(interval)}")
        return interval


class Spec(_Frozen):
    """A whole spec file, validated."""

    # a directory name under results/: never "." or "..", never hidden, never too long
    name: Annotated[StrictStr, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")]
    vehicle: Vehicle
    actuator: Actuator
    controller: Controller
    track: Track
    operating: Operating
    specs: Specs
    bounds: dict[StrictStr, tuple[Gain, Gain]] | None = None
    objective: Objective = Objective.LATERAL_PEAK
    solver: Solver = Solver()
    robustness: Robustness | None = None

    @model_validator(mode="after")
    def _consistent(self) -> Spec:
        if self.bounds is not None:
            check_gain_keys(self.bounds, self.controller.structure, "bounds")
            for key, (low, high) in self.bounds.items():
                _check_gain(key, low, f"bounds.{key}[0]")
                _check_gain(key, high, f"bounds.{key}[1]")
                if low >= high:
                    raise ValueError(f"bounds.{key}: expected [low, high] with low < high, got {[low, high]}")
        if self.track.disturbance is not Disturbance.EXACT and self.track.transition_m > 0:
            raise ValueError(
                "track.transition_m: the quadratic disturbance modes have no transitions; "
                "set 0 or use disturbance: exact"
            )
        for index, curve in enumerate(self.track.curves or ()):  # a route's rows: tuner.spec.route
            if self.track.transition_m / curve.radius_m > math.radians(curve.angle_deg):
                raise ValueError(
                    f"track.curves[{index}].angle_deg: two transitions of {self.track.transition_m} m "
                    f"turn more than {curve.angle_deg} deg on a {curve.radius_m} m radius"
                )
            if curve.radius_m <= self.vehicle.wheelbase_m / 2:
                raise ValueError(
                    f"track.curves[{index}].radius_m: expected more than half the wheelbase "
                    f"({self.vehicle.wheelbase_m / 2} m), got {curve.radius_m}"
                )
        check_speed_changes(self)
        allowed = self.specs.allow_gains_on_bounds
        if not isinstance(allowed, bool):
            # a gain of another structure is no typo (a spec switched to PII keeps its
            # tau_f_s): it has no effect here; a name no structure has is an error
            known = sorted({key for keys in GAIN_KEYS.values() for key in keys})
            unknown = [key for key in allowed if key not in known]
            if unknown:
                raise ValueError(
                    f"specs.allow_gains_on_bounds: expected true, false or gain names ({', '.join(known)}), "
                    f"got {quote(unknown)}"
                )
        if self.specs.bandwidth_ratio is not None and self.controller.structure is Structure.F_PI:
            raise ValueError("specs.bandwidth_ratio: F-PI has one loop, so no inner/outer ratio")
        if self.robustness is not None and self.robustness.beta_delay_s[1] > self.controller.sample_time_s * (
            1 + 1e-12
        ):
            raise ValueError(
                f"robustness.beta_delay_s: the measured beta's lag is modelled up to one controller period "
                f"({self.controller.sample_time_s:g} s), got {self.robustness.beta_delay_s[1]:g} s"
            )
        if "bandwidth_ratio" not in self.specs.model_fields_set and self.controller.topology is Topology.CASCADE:
            # a cascade is held apart by default; the field stays unset, so it is printed as a default
            values = {**dict(self.specs), "bandwidth_ratio": DEFAULT_BANDWIDTH_RATIO}
            specs = Specs.model_construct(_fields_set=set(self.specs.model_fields_set), **values)
            object.__setattr__(self, "specs", specs)
        if self.specs.bandwidth_ratio is not None and self.controller.topology is Topology.SERIES:
            raise ValueError(
                "specs.bandwidth_ratio: topology series closes one loop, C1 C2 G2 G1, so there is no "
                "inner loop to separate; use topology cascade or leave the ratio out"
            )
        if self.specs.max_inner_sensitivity is not None and not self.controller.has_inner_loop:
            raise ValueError(
                "specs.max_inner_sensitivity: only a cascade (topology cascade, PII or F-PII) has an inner loop; "
                "series and F-PI close one loop, bounded by specs.max_sensitivity or specs.max_outer_sensitivity"
            )
        noise_figures = (self.specs.lateral_target_mm, self.specs.max_noise_gain)
        if self.objective is Objective.NOISE_GAIN and noise_figures == (None, None):
            raise ValueError(
                "objective: noise_gain needs specs.lateral_target_mm (the lateral constraint it is "
                "minimised under) or specs.max_noise_gain (its scale); give one"
            )
        return self

    @model_validator(mode="after")
    def _within_budget(self) -> Spec:
        check_work_budget(self)
        return self

    def gain_bounds(self) -> dict[str, tuple[float, float]]:
        """The search box of each gain; defaults span five decades either side of 1."""
        default = {key: (1e-3, 1e3) for key in self.controller.gain_keys}
        if "tau_f_s" in default:
            default["tau_f_s"] = (0.05, 10.0)
        return dict(self.bounds) if self.bounds is not None else default


def spec_reference():
    """Every field of a spec with its unit, plausible range, reason and default.

    A list of :class:`~tuner.spec.validation.FieldReference`, in the order of the spec
    file; the spec reference of docs/spec.md is generated from it.
    """
    return field_reference(Spec)


def spec_sha256(path: Path) -> str:
    """Hex sha256 of the spec file's bytes, as recorded in ``gains.yaml``."""
    return hashlib.sha256(read_bytes(path, "spec file", SpecError)).hexdigest()


def load_spec(path: str | Path) -> Spec:
    """Read and validate a spec file.

    Raises
    ------
    SpecError
        The file is missing, unreadable, not plain one-document YAML, or a field is not
        valid; one line per field at fault, each naming the file and the field.
    """
    path = Path(path)
    data = read_yaml(path, "spec file", SpecError)
    name = clean(str(path), 200)
    if not isinstance(data, dict):
        raise SpecError(f"{name}: expected a mapping of spec sections, got {type(data).__name__}")
    try:
        return Spec.model_validate(data)
    except ValidationError as exc:
        raise SpecError(*(f"{name}: {line}" for line in validation_messages(exc, Spec))) from None

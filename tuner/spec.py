"""The spec file: YAML in, frozen and validated objects out (DESIGN.md section 6).

Every model forbids unknown keys and checks physical sense on construction, so code
downstream never re-checks a spec. :func:`load_spec` is the one way in; it turns any
failure into a :class:`~tuner.errors.SpecError` whose message names the field.
"""

from __future__ import annotations

import hashlib
import math
import re
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from tuner.errors import SpecError

__all__ = [
    "Structure",
    "Topology",
    "Discretization",
    "Disturbance",
    "Objective",
    "GAIN_KEYS",
    "Vehicle",
    "Actuator",
    "Controller",
    "Curve",
    "Track",
    "Operating",
    "Specs",
    "Solver",
    "Robustness",
    "Spec",
    "load_spec",
    "spec_sha256",
    "validation_message",
]

# strict: a quoted number or a YAML boolean is a wrong type, not a number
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


GAIN_KEYS: dict[Structure, tuple[str, ...]] = {
    Structure.PII: ("kp1", "ki1", "kp2", "ki2"),
    Structure.F_PI: ("kp", "ki", "tau_f_s"),
    Structure.F_PII: ("kp1", "ki1", "kp2", "ki2", "tau_f_s"),
}


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


class Vehicle(_Frozen):
    """Geometry of the wagon (metres): wheelbase P, sensor offset D, lever L."""

    wheelbase_m: Positive
    sensor_offset_m: NonNegative
    lever_m: Positive
    gauge_m: Positive = 1.0  # VBZ Zurich runs on metre gauge; used by eq. 1 only


class Actuator(_Frozen):
    """First-order actuator (eq. 7) and its optional stroke and rate limits."""

    time_constant_s: Positive
    stroke_limit_mm: Positive | None = None
    stroke_rate_limit_mm_s: Positive | None = None


class Controller(_Frozen):
    """Structure, topology, sampling and (optionally) the gains to analyse."""

    structure: Structure
    topology: Topology = Topology.SERIES
    sample_time_s: Positive
    delay_samples: Annotated[int, Field(ge=0, le=100, strict=True)] = 1
    discretization: Discretization = Discretization.BACKWARD_EULER
    gains: dict[str, Positive] | None = None

    @model_validator(mode="after")
    def _gains_fit_structure(self) -> Controller:
        if self.structure is Structure.F_PI and self.topology is Topology.CASCADE:
            raise ValueError("topology: cascade needs two loops; F-PI has one, use series")
        if self.gains is not None:
            check_gain_keys(self.gains, self.structure, "gains")
        return self

    @property
    def gain_keys(self) -> tuple[str, ...]:
        """The gain names of this structure, in the order the loop takes them."""
        return GAIN_KEYS[self.structure]


def check_gain_keys(gains: dict[str, float], structure: Structure, where: str) -> None:
    """Raise ``ValueError`` unless ``gains`` has exactly the keys of ``structure``."""
    expected = GAIN_KEYS[structure]
    missing = [k for k in expected if k not in gains]
    unknown = [k for k in gains if k not in expected]
    if missing or unknown:
        raise ValueError(
            f"{where}: {structure.value} takes {', '.join(expected)}; "
            f"missing {missing or 'none'}, unknown {unknown or 'none'}"
        )


class Curve(_Frozen):
    """One curve: radius (m) and total deflection, tangent to tangent (degrees)."""

    radius_m: Positive
    angle_deg: Annotated[float, Field(gt=0, lt=180, strict=True)]


class Track(_Frozen):
    """The curves to drive, their transitions and the disturbance model.

    Either ``curves`` or ``route_file``: a CSV of a whole line's curves, each with its
    own transition and speed limit, relative to the spec file (read by
    :func:`tuner.route.load_route`; only ``tuner route`` takes such a spec).
    """

    curves: Annotated[list[Curve], Field(min_length=1)] | None = None
    route_file: Annotated[str, Field(min_length=1, strict=True)] | None = None
    transition_m: NonNegative = 0.0
    disturbance: Disturbance = Disturbance.EXACT
    lead_s: Positive = 1.0
    settle_s: Positive = 8.0

    @model_validator(mode="after")
    def _curves_or_route(self) -> Track:
        if (self.curves is None) == (self.route_file is None):
            raise ValueError("curves: give exactly one of track.curves and track.route_file")
        if self.route_file is not None and self.transition_m != 0:
            raise ValueError("transition_m: a route gives each curve's transition_m in its file; remove this key")
        return self


class Operating(_Frozen):
    """Speeds of the grid (km/h) and, for a schedule, its breakpoint step (km/h)."""

    speeds_kmh: Annotated[list[Positive], Field(min_length=1)]
    schedule_step_kmh: Positive | None = None
    schedule_smoothing: NonNegative = 1.0  # weight of the schedule's curvature against fidelity

    @field_validator("speeds_kmh")
    @classmethod
    def _sorted_unique(cls, speeds: list[float]) -> list[float]:
        if len(set(speeds)) != len(speeds):
            raise ValueError(f"expected distinct speeds, got {speeds}")
        return sorted(speeds)


class Specs(_Frozen):
    """The requirements checked at every grid point.

    ``lateral_peak_mm`` is the hard allowance; ``lateral_target_mm`` the design
    target, reported but not gating. Each other limit is optional.
    """

    lateral_peak_mm: Positive
    lateral_target_mm: Positive | None = None
    bandwidth_ratio: tuple[Positive, Positive] | None = None
    overshoot_pct: NonNegative | None = None
    max_sensitivity: Annotated[float, Field(gt=1, allow_inf_nan=False)] | None = None
    max_noise_gain: Positive | None = None
    step_duration_s: Positive = 10.0

    @field_validator("bandwidth_ratio")
    @classmethod
    def _ordered(cls, window: tuple[float, float] | None) -> tuple[float, float] | None:
        if window is not None and window[0] >= window[1]:
            raise ValueError(f"expected [low, high] with low < high, got {list(window)}")
        return window


class Solver(_Frozen):
    """Options of the tuning run."""

    starts: Annotated[int, Field(ge=1, le=64)] = 2
    workers: Annotated[int, Field(ge=1, le=64, strict=True)] = 2  # processes running the starts
    # restart from the best answer once per gain that ended on a bound, that gain moved
    # a decade inside: a bound often marks the edge of a basin, not the optimum
    bound_restarts: bool = True
    max_iter: Annotated[int, Field(ge=1)] = 200
    tolerance: Positive = 1e-6
    sharpness: Positive = 200.0  # of the smooth maximum, per unit of the spec's limit
    frequency_points: Annotated[int, Field(ge=20, le=5000)] = 160
    hessian: Literal["exact", "limited-memory"] = "limited-memory"
    crossing_guard: NonNegative = 0.0  # room around -3 dB on either side of each bandwidth (0: none)
    seed: int = 0


GatedSpec = Literal[
    "stable", "lateral_peak", "stroke", "stroke_rate", "overshoot", "max_sensitivity", "noise_gain", "bandwidth_ratio"
]


class Robustness(_Frozen):
    """Perturbations the independent check applies on top of the design model."""

    tau_scale: Annotated[list[Positive], Field(min_length=1)] = [0.7, 1.3]
    speed_scale: Annotated[list[Positive], Field(min_length=1)] = [0.9, 1.1]
    sensor_noise_mm: NonNegative = 0.0
    noise_seed: int = 1
    # Under a perturbed plant the specs that keep the flange off the rail decide the
    # verdict; the design-model specs (Ms, noise gain, bandwidth ratio, overshoot) are
    # reported with their margins. Any spec name may be listed to gate it as well.
    gated_specs: tuple[GatedSpec, ...] = ("stable", "lateral_peak", "stroke", "stroke_rate")


class Spec(_Frozen):
    """A whole spec file, validated."""

    name: Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")]
    vehicle: Vehicle
    actuator: Actuator
    controller: Controller
    track: Track
    operating: Operating
    specs: Specs
    bounds: dict[str, tuple[Positive, Positive]] | None = None
    objective: Objective = Objective.LATERAL_PEAK
    solver: Solver = Solver()
    robustness: Robustness | None = None

    @model_validator(mode="after")
    def _consistent(self) -> Spec:
        if self.bounds is not None:
            check_gain_keys(self.bounds, self.controller.structure, "bounds")
            for key, (low, high) in self.bounds.items():
                if low >= high:
                    raise ValueError(f"bounds.{key}: expected [low, high] with low < high, got {[low, high]}")
        if self.track.disturbance is not Disturbance.EXACT and self.track.transition_m > 0:
            raise ValueError(
                "track.transition_m: the quadratic disturbance modes have no transitions; "
                "set 0 or use disturbance: exact"
            )
        for index, curve in enumerate(self.track.curves or ()):  # a route's rows: tuner.route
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
        if self.specs.bandwidth_ratio is not None and self.controller.structure is Structure.F_PI:
            raise ValueError("specs.bandwidth_ratio: F-PI has one loop, so no inner/outer ratio")
        return self

    def gain_bounds(self) -> dict[str, tuple[float, float]]:
        """The search box of each gain; defaults span five decades either side of 1."""
        default = {key: (1e-3, 1e3) for key in self.controller.gain_keys}
        if "tau_f_s" in default:
            default["tau_f_s"] = (0.05, 10.0)
        return dict(self.bounds) if self.bounds is not None else default


def _format_location(location: tuple[object, ...]) -> str:
    text = ""
    for part in location:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += ("." if text else "") + str(part)
    return text


def validation_message(error: ValidationError, source: str) -> str:
    """One line naming the first field at fault, what was expected, and what came."""
    first = error.errors()[0]
    location = tuple(part for part in first["loc"] if not str(part).startswith(("function-", "constrained-")))
    field = _format_location(location) or source
    message = first["msg"].removeprefix("Value error, ")
    if first["type"] == "extra_forbidden":
        return f"{field}: unknown key (check its spelling against the spec reference)"
    if first["type"] == "missing":
        return f"{field}: missing required field"
    if first["type"].startswith("value_error") or "input" not in first:
        # a model's own validator names its sub-field first: "gains: ..." in controller
        named = re.match(r"^([A-Za-z_][\w.\[\]]*): ", message)
        if named and location:
            return f"{field}.{message}"
        return message if named else f"{field}: {message}"
    return f"{field}: {message[:1].lower()}{message[1:]}, got {first['input']!r}"


def spec_sha256(path: Path) -> str:
    """Hex sha256 of the spec file's bytes, as recorded in ``gains.yaml``."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def load_spec(path: str | Path) -> Spec:
    """Read and validate a spec file.

    Raises
    ------
    SpecError
        The file is missing, not YAML, or a field is not valid; the message names it.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SpecError(f"{path}: cannot read spec file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SpecError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise SpecError(f"{path}: expected a mapping of spec sections, got {type(data).__name__}")
    try:
        return Spec.model_validate(data)
    except ValidationError as exc:
        raise SpecError(validation_message(exc, str(path))) from None

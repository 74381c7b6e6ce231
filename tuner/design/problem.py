"""The tuning problem: one CasADi NLP over the breakpoints' log-gains, solved by IPOPT.

The variables are the log-gains at every breakpoint of the scenario set
(:mod:`tuner.model.scenarios`; one gain set is a schedule of one breakpoint). At each
operating point the rows see the gains the controller runs there: the exported
table's linear interpolation at the point's scheduled speed.

Every figure is a maximum, and every maximum is written as its epigraph: one row per
sample that can be the largest, ``sample <= limit``, so the rows bound the very
numbers the figures code takes the maximum of.

* Time domain (lateral peak, stroke, stroke rate, the step's overshoot): the samples
  of each run near its peak, the *window* (:class:`Windows`), from one simulation of
  all the runs at once with their exact derivatives (:mod:`tuner.model.samples`).
* What the exported controller's limits would cut, under the gate's sensor noise: with
  ``robustness.sensor_noise_mm`` each curve's run is driven a second time with the
  spec's noise realisation (:func:`tuner.model.harsh.sensor_noise_m`, the one the gate
  draws) on the reading, on the exact geometry, and its lateral peak, stroke (the
  command before the stroke limit) and stroke rate are rows as the clean run's are; on
  these runs (the clean ones without noise) the command's change per period over
  ``Ts`` is held below the rate limit, so that the rate limit never cuts it. The loop
  is linear, so the noise's share is exact for that realisation; the limits then never
  bind and the harsh model differs from these runs by the nonlinear sensor alone
  (docs/model.md, the gate's models in the tune).
* Frequency domain (Ms, the noise gain, the peak of ``|T_outer|``, the outer loop's own
  Ms and the inner loop's alone): the responses on a fixed frequency grid near each peak.
  The delay margin (``specs.min_delay_margin_s``) has no row: a phase at a crossover is no
  peak on a grid. The figures code judges every answer with it, so a design that misses
  it is not met (its verdict names it).
* The bandwidths: the inner one is a variable tied to the first -3 dB crossing of
  ``|T_inner|`` (an equality, with guards below it). Under ``bandwidth_definition:
  separation`` the outer loop must stay below -3 dB at every grid frequency from the
  inner bandwidth over the window's lower ratio up (so its highest crossing is below
  it) and above -3 dB at the inner bandwidth over the upper ratio; under
  ``first_crossing`` the outer bandwidth is a second variable tied like the inner one.

A sample far inside its limit gets no row (screening): the figures code judges every
answer whole, and a window that missed a peak is widened and the problem solved again
from where it stopped (:func:`tuner.design.solve.run_start`). A row that cannot hold makes
the violation ``s`` positive: the objective is ``t + PENALTY s`` with ``t`` the
epigraph of the objective's rows, so one IPOPT run either meets every row (``s = 0``)
or ends at the least violation (an exact penalty), and the objective never has to
be re-measured.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from tuner.model.buffers import evaluated
from tuner.model.evaluate import scenario_inputs
from tuner.model.harsh import sensor_noise_m
from tuner.model.loop import LoopModel, Output, Response, loop_model
from tuner.model.samples import DecayBatch, FrequencyBatch, FrequencyRow, Pick, Run, RunBatch, frequency_values
from tuner.model.scenarios import OperatingPoint, ScenarioSet, gated_specs, model_plant
from tuner.model.track import STEP_BLOCK, build_scenario
from tuner.results.interpolation import interpolate
from tuner.spec.schema import Disturbance, Objective, Spec

__all__ = [
    "PENALTY",
    "FIDELITY",
    "Windows",
    "Solution",
    "Measured",
    "ProblemData",
    "TuningProblem",
    "harsh_margin",
    "measure",
]

PENALTY = 100.0  # weight of the normalised violation against the normalised objective
FIDELITY = 1e-3  # weight of a schedule's squared log-gain distance from its start (its breakpoints tuned
# alone): below the speed that sets the worst case the objective leaves the gains free, and this makes the
# answer unique, the gains staying near each breakpoint's own best where the worst case does not need them
_MARGIN = 1e-5  # room below each limit kept by the exact rows (time samples)
_GRID_MARGIN = 2e-3  # room below each limit kept by rows on the frequency grid (a peak can fall between)
_GRID_POINTS = 3000  # the fixed frequency grid, 1e-3 rad/s to Nyquist (0.4% apart), as the figures code's
_WINDOW_SHARE = 0.85  # a sample this share of its run's peak or more is a row
_NOISY_SHARE = 0.98  # on a noisy run, the local maxima this share of its peak or more
_NEIGHBOURS = 2  # samples either side of each row's sample that join it
_FREQUENCY_KINDS = {  # the peaks bounded by rows, by row of the loop's frequency function
    Response.SENSITIVITY: "max_sensitivity",
    Response.NOISE_GAIN: "noise_gain",
    Response.T_OUTER: "max_complementary_sensitivity",
    Response.OUTER_SENSITIVITY: "outer_sensitivity",
    Response.INNER_SENSITIVITY: "inner_sensitivity",
}
_HELD_AS = {"max_complementary_sensitivity": "max_sensitivity"}  # the spec whose points hold a kind's rows
_COARSE_EVERY = 25  # every 10th sample of a run with rows is a row too, where it reaches _COARSE_SHARE of the peak
_COARSE_SHARE = 0.5
_SCREEN = 0.6  # a figure below this share of its limit (and of the worst objective) gets no rows
_GUARD_FRACTIONS = np.exp(np.linspace(math.log(0.01), math.log(0.99), 60))  # below a crossing, 8% apart
_GUARD_ROOM = 2e-3  # |T|^2 stays this much (relative) above 1/2 below a crossing
_SEPARATION_ROWS = 0.1  # |T_outer|^2 at or above this (-10 dB) above the inner bandwidth over the ratio: rows
_COMMAND_CHANGE = len(Output)  # after a run's outputs: the command's change per period over Ts (harsh runs' rows)
_OUTPUT_LIMIT_KEYS = ("lateral_peak", "stroke", "stroke_rate", "stroke_rate")  # by Output, then _COMMAND_CHANGE
_STEP = -1  # the position of a point's step response among its runs' keys


@dataclass(frozen=True)
class Windows:
    """Which samples are rows: per run ``(point, curve index or -1 for the step,
    output, sign)`` the sample indices; per point and frequency figure the frequencies
    (rad/s); per ratio point the separation rows' frequencies over the inner bandwidth
    divided by the window's lower ratio."""

    runs: dict[tuple[int, int, int, int], frozenset[int]] = field(default_factory=dict)
    frequencies: dict[tuple[int, int], frozenset[float]] = field(default_factory=dict)
    separation: dict[int, frozenset[float]] = field(default_factory=dict)

    def union(self, other: Windows) -> Windows:
        def merged(a, b):
            return {key: a.get(key, frozenset()) | b.get(key, frozenset()) for key in a.keys() | b.keys()}

        return Windows(
            merged(self.runs, other.runs),
            merged(self.frequencies, other.frequencies),
            merged(self.separation, other.separation),
        )

    def covers(self, other: Windows) -> bool:
        """Whether every row of ``other`` is a row here."""
        return all(
            values <= mine.get(key, frozenset())  # type: ignore[arg-type]  # three dicts, keyed each its own way
            for theirs, mine in (
                (other.runs, self.runs),
                (other.frequencies, self.frequencies),
                (other.separation, self.separation),
            )
            for key, values in theirs.items()
        )

    @property
    def size(self) -> int:
        return sum(len(v) for part in (self.runs, self.frequencies, self.separation) for v in part.values())


@dataclass(frozen=True)
class Solution:
    """What one IPOPT run returned: the gains of each breakpoint, the variables."""

    breakpoints: tuple[dict[str, float], ...]
    variables: np.ndarray
    objective: float
    violation: float
    status: str
    success: bool
    iterations: int
    seconds: float
    at_trust_edge: bool = False  # some gain ended on its trust region's edge


def _holds(spec: Spec, name: str, scenarios: ScenarioSet, index: int) -> bool:
    """Whether the problem holds spec ``name`` at point ``index``. The measured beta's scale
    and lag reach the runs only (the feed-forward is outside the loop): a point that
    differs from another of the set by them alone holds no other spec twice."""
    point = scenarios.points[index]
    gated = gated_specs(spec, point.model)
    if not (gated is None or name in gated):
        return False
    if name in _OUTPUT_LIMIT_KEYS:
        return True
    twin = replace(point.model, beta_scale=1.0, beta_delay_s=0.0)
    return twin == point.model or OperatingPoint(point.speed_kmh, twin) not in scenarios.points


class ProblemData:
    """What every problem over one spec and scenario set shares: the runs' inputs and
    plants, the frequency grid and the limits of each figure's rows."""

    def __init__(self, spec: Spec, scenarios: ScenarioSet, objective: Objective | None = None):
        self.spec, self.scenarios = spec, scenarios
        self.objective = spec.objective if objective is None else objective
        self.model: LoopModel = loop_model(spec.controller)
        self.gain_keys = self.model.gain_keys
        self.nyquist = math.pi / spec.controller.sample_time_s
        self.grid = np.logspace(-3, math.log10(self.nyquist), _GRID_POINTS)
        self.grid_responses = frequency_values(self.model).map(self.grid.size)  # every response on the grid
        self.plants = [model_plant(spec, point.speed_kmh, point.model) for point in scenarios.points]
        self.runs: dict[tuple[int, int], np.ndarray] = {}
        for index, point in enumerate(scenarios.points):
            for position, curve in enumerate(scenarios.curves):
                self.runs[(index, position)] = scenario_inputs(build_scenario(spec, point.true_speed_kmh, curve))
        # the harsh runs: each curve's again under the gate's noise on the exact geometry (the
        # run's position offset by the number of curves), or the clean runs themselves without noise
        count = len(scenarios.curves)
        noisy = spec.robustness is not None and spec.robustness.sensor_noise_mm > 0
        self.harsh_positions = tuple(range(count, 2 * count) if noisy else range(count))
        if noisy:
            exact = spec
            if spec.track.disturbance is not Disturbance.EXACT:
                track = spec.track.model_copy(update={"disturbance": Disturbance.EXACT})
                exact = spec.model_copy(update={"track": track})
            for index, point in enumerate(scenarios.points):
                for position, curve in enumerate(scenarios.curves):
                    inputs = scenario_inputs(build_scenario(exact, point.true_speed_kmh, curve))
                    inputs[0] = -sensor_noise_m(spec, inputs.shape[1])  # e = -(y + n): the noise as a reference
                    self.runs[(index, count + position)] = inputs
        steps = STEP_BLOCK * math.ceil(spec.specs.step_duration_s / spec.controller.sample_time_s / STEP_BLOCK)
        self.step_inputs = np.vstack([np.ones(steps), np.zeros(steps), np.zeros(steps)])
        lateral = spec.specs.lateral_peak_mm
        if self.objective is not Objective.LATERAL_PEAK and spec.specs.lateral_target_mm is not None:
            lateral = spec.specs.lateral_target_mm
        rate = spec.actuator.stroke_rate_limit_mm_s
        self.output_limits = (lateral, spec.actuator.stroke_limit_mm, rate, rate)
        self.step_limit = None if spec.specs.overshoot_pct is None else 1 + spec.specs.overshoot_pct / 100
        squared = [  # by row of the loop's frequency function
            spec.specs.max_sensitivity,
            spec.specs.max_noise_gain,
            None,
            getattr(spec.specs, "max_complementary_sensitivity", None),
            spec.specs.max_outer_sensitivity,
            spec.specs.max_inner_sensitivity,
        ]
        self.frequency_limits = [None if value is None else value**2 for value in squared]
        window = spec.specs.bandwidth_ratio
        self.separation = getattr(spec.specs, "bandwidth_definition", "first_crossing") == "separation"
        self.ratio_points = tuple(
            index
            for index in range(len(scenarios.points))
            if window is not None and self.model.has_inner_loop and _holds(spec, "bandwidth_ratio", scenarios, index)
        )

    def objective_units(self, epigraph: float) -> float:
        """The objective in the figures code's units (mm, or Ms, or the noise gain) from
        the NLP's normalised epigraph."""
        if self.objective is Objective.LATERAL_PEAK:
            return epigraph * self.output_limits[0]
        output = 0 if self.objective is Objective.MAX_SENSITIVITY else 1
        limit = self.frequency_limits[output]
        assert limit is not None  # the objective's figure has its limit
        return math.sqrt(max(epigraph, 0.0) * limit)

    def holds(self, name: str, index: int) -> bool:
        return _holds(self.spec, name, self.scenarios, index)

    def objective_row(self, kind: str, index: int, position: int = 0) -> bool:
        """Whether a row of figure ``kind`` at point ``index`` bounds the objective (the
        clean runs' rows at the nominal plant; a noisy run's rows are limits)."""
        clean = position < len(self.scenarios.curves)
        return clean and self.scenarios.points[index].model.nominal and kind == self.objective.value

    def limit(self, output: int, position: int) -> float | None:
        """The limit of a run's output (mm, mm/s): a noisy run's lateral reading is held to
        the allowance; the command's change only on the harsh runs."""
        if output == _COMMAND_CHANGE and position not in self.harsh_positions:
            return None
        if output == 0 and position >= len(self.scenarios.curves):
            return self.spec.specs.lateral_peak_mm
        return self.output_limits[output]

    def point_gains(self, breakpoints: Sequence[dict[str, float]]) -> np.ndarray:
        """``g x P``: the gains the controller runs at each point."""
        rows = [{"speed_kmh": s, **g} for s, g in zip(self.scenarios.breakpoints_kmh, breakpoints, strict=True)]
        return np.array(
            [[interpolate(rows, point.speed_kmh)[key] for key in self.gain_keys] for point in self.scenarios.points]
        ).T


@dataclass(frozen=True)
class Measured:
    """The full responses at one design: every run's outputs, the step responses, the
    frequency responses on the grid and the inner bandwidths; with the windows they call for."""

    windows: Windows
    inner_bandwidths: dict[int, float]
    outer_bandwidths: dict[int, float]


def _window(values: np.ndarray, share: float, coarse: bool = False, neighbours: int = _NEIGHBOURS) -> frozenset[int]:
    """Indices of every local maximum of ``values`` that reaches ``share`` of their
    largest, with ``neighbours`` either side; with ``coarse``, also every
    :data:`_COARSE_EVERY`-th index where they reach :data:`_COARSE_SHARE` of it (a peak
    that moves in time during the solve meets rows)."""
    top = float(np.max(values))
    if not math.isfinite(top):
        return frozenset()
    inside = np.arange(1, values.size - 1)
    maxima = inside[(values[inside] >= values[inside - 1]) & (values[inside] >= values[inside + 1])]
    near = np.concatenate([maxima, [int(np.argmax(values))]])
    near = near[values[near] >= share * top]
    spread = (near[:, None] + np.arange(-neighbours, neighbours + 1)[None, :]).ravel()
    chosen = {int(i) for i in spread if 0 <= i < values.size}
    if coarse:
        every = np.arange(0, values.size, _COARSE_EVERY)
        chosen |= {int(i) for i in every[values[every] >= _COARSE_SHARE * top]}
    return frozenset(chosen)


def _peaks(omegas: np.ndarray, values: np.ndarray, floor: float) -> frozenset[float]:
    """Where rows go on a frequency response sampled at ``omegas`` (increasing): every
    local maximum at or above ``floor`` with its neighbours, the vertex of the parabola
    through it in log frequency (a sharp resonance peaks between samples), and every
    :data:`_COARSE_EVERY`-th sample at or above ``floor``."""
    chosen: set[float] = set()
    size = values.size
    if size == 0:
        return frozenset()
    inside = np.arange(1, size - 1)
    peaks = inside[(values[inside] >= values[inside - 1]) & (values[inside] >= values[inside + 1])]
    maxima = [int(i) for i in peaks if values[i] >= floor]
    for end in (0, size - 1):
        if values[end] >= floor:
            maxima.append(end)
    logs = np.log(omegas)
    for i in maxima:
        chosen |= {float(omegas[j]) for j in range(max(i - 2, 0), min(i + 3, size))}
        if 0 < i < size - 1:
            y0, y1, y2 = values[i - 1], values[i], values[i + 1]
            curvature = y0 - 2 * y1 + y2
            if curvature < 0 and np.isfinite(curvature):
                shift = 0.5 * (y0 - y2) / curvature
                chosen.add(float(np.exp(logs[i] + shift * (logs[i + 1] - logs[i]))))
    every = np.arange(0, size, _COARSE_EVERY)
    chosen |= {float(omegas[j]) for j in every if values[j] >= floor}
    return frozenset(chosen)


def _first_crossing(grid: np.ndarray, squared: np.ndarray) -> float:
    below = np.nonzero(squared < 0.5)[0]
    if below.size == 0:
        return float(grid[-1])
    index = int(below[0])
    if index == 0:
        return float(grid[0])
    # log-linear between the two grid points around the crossing
    a, b = squared[index - 1] - 0.5, squared[index] - 0.5
    low, high = math.log(grid[index - 1]), math.log(grid[index])
    return float(math.exp(low + a / (a - b) * (high - low)))


def _run_signals(
    data: ProblemData, gains: np.ndarray, keys: list[tuple[int, int]], steps: bool = True
) -> list[list[np.ndarray]]:
    """The runs ``keys`` (point, position) of ``data`` simulated at the points' ``gains``:
    per run its outputs (:class:`~tuner.model.loop.Output`), in the keys' order, followed
    with ``steps`` by each point's step response."""
    count = len(data.scenarios.points)
    runs = [Run(index, data.plants[index], data.runs[(index, position)]) for index, position in keys]
    if steps:
        runs += [Run(index, data.plants[index], data.step_inputs) for index in range(count)]
    if not runs:
        return []
    every = {length: np.arange(length) for length in {run.inputs.shape[1] for run in runs}}  # shared by the picks
    picks = [Pick(r, o, every[run.inputs.shape[1]], 1.0) for r, run in enumerate(runs) for o in range(len(Output))]
    batch = RunBatch(data.model, runs, picks, count)
    flat = np.log(np.maximum(gains, 1e-300)).T.ravel()
    with np.errstate(all="ignore"):
        values = batch.values(flat)
    signals: list[list[np.ndarray]] = [[] for _ in runs]
    start = 0
    for pick in picks:
        signals[pick.run].append(values[start : start + pick.periods.size])
        start += pick.periods.size
    return signals


def _run_windows(
    data: ProblemData, keys: list[tuple[int, int]], signals: list[list[np.ndarray]]
) -> dict[tuple[int, int, int, int], frozenset[int]]:
    """The time-domain rows: per run, output and sign, the samples near each figure's
    peak where the figure is near its limit (or near the worst objective)."""
    windows: dict[tuple[int, int, int, int], frozenset[int]] = {}
    objective_peaks = [
        float(np.max(np.abs(signals[r][Output.LATERAL]))) * 1e3
        for r, (index, position) in enumerate(keys)
        if data.objective_row("lateral_peak", index, position)
    ]
    worst_objective = max(objective_peaks) if objective_peaks else math.inf
    sample_time = data.spec.controller.sample_time_s
    for r, (index, position) in enumerate(keys):
        for output, kind in enumerate(_OUTPUT_LIMIT_KEYS):
            limit = data.limit(output, position)
            if limit is None or not data.holds(kind, index):
                continue
            if output == _COMMAND_CHANGE:  # the command's change per period over Ts (mm/s)
                signal = np.diff(signals[r][Output.STROKE], prepend=0.0) * 1e3 / sample_time
            else:
                signal = signals[r][output] * 1e3
            magnitude = np.abs(signal)
            peak = float(np.max(magnitude)) if np.all(np.isfinite(magnitude)) else math.inf
            objective = data.objective_row(kind, index, position)
            if not (peak >= _SCREEN * limit or (objective and peak >= _SCREEN * worst_objective)):
                continue
            if not math.isfinite(peak):
                magnitude = np.nan_to_num(magnitude, nan=np.inf)
                chosen = frozenset(int(i) for i in np.nonzero(~np.isfinite(magnitude))[0][:1]) or frozenset({0})
            elif position >= len(data.scenarios.curves):  # a noisy run: its top spikes (every local maximum
                # of a noisy plateau is near its peak, and the smooth runs' window would take them all)
                chosen = _window(magnitude, _NOISY_SHARE, neighbours=0)
            else:
                chosen = _window(magnitude, _WINDOW_SHARE, coarse=True)
            for sign in (1, -1):
                periods = frozenset(i for i in chosen if sign * signal[i] >= 0 or not math.isfinite(signal[i]))
                if periods:
                    windows[(index, position, output, sign)] = periods
    if data.step_limit is not None:
        for index in range(len(data.scenarios.points)):
            if not data.holds("overshoot", index):
                continue
            step = signals[len(keys) + index][Output.LATERAL]
            overshoot = float(np.max(step)) - 1 if np.all(np.isfinite(step)) else math.inf
            if overshoot < _SCREEN * (data.step_limit - 1):
                continue
            finite = math.isfinite(overshoot)
            chosen = (
                _window(np.nan_to_num(step - 1, nan=np.inf), _WINDOW_SHARE, coarse=True) if finite else frozenset({0})
            )
            windows[(index, _STEP, int(Output.LATERAL), 1)] = frozenset(chosen)
    return windows


def _frequency_windows(data: ProblemData, gains: np.ndarray) -> tuple[dict, dict[int, float], dict[int, float], dict]:
    """The frequency-domain rows at the points' ``gains``: per point and figure the grid's
    frequencies near its peak, the inner and outer bandwidths (first crossings) of the
    ratio points and, under ``separation``, the separation rows' frequencies."""
    spec = data.spec
    windows: dict[tuple[int, int], frozenset[float]] = {}
    inner: dict[int, float] = {}
    outer: dict[int, float] = {}
    separation: dict[int, frozenset[float]] = {}
    for index in range(len(data.scenarios.points)):
        at_point = evaluated(data.grid_responses, gains[:, index], data.plants[index], data.grid[None, :])
        responses = [response.ravel() for response in at_point]
        for output, kind in _FREQUENCY_KINDS.items():
            limit = data.frequency_limits[output]
            if limit is None or not data.holds(_HELD_AS.get(kind, kind), index):
                continue
            squared = np.nan_to_num(responses[output], nan=np.inf)
            peak = float(np.max(squared))
            if peak < (_SCREEN * math.sqrt(limit)) ** 2 and not data.objective_row(kind, index):
                continue
            windows[(index, output)] = _peaks(data.grid, squared, _WINDOW_SHARE * peak)
        if index not in data.ratio_points:
            continue
        inner[index] = _first_crossing(data.grid, responses[Response.T_INNER])
        outer[index] = _first_crossing(data.grid, responses[Response.T_OUTER])
        if data.separation:
            assert spec.specs.bandwidth_ratio is not None  # a ratio point: the spec sets the window
            lowest = inner[index] / spec.specs.bandwidth_ratio[0]
            above = data.grid >= lowest
            response = np.nan_to_num(responses[Response.T_OUTER][above], nan=np.inf)
            separation[index] = _peaks(data.grid[above] / lowest, response, _SEPARATION_ROWS) | {1.0}
    return windows, inner, outer, separation


def measure(data: ProblemData, breakpoints: Sequence[dict[str, float]]) -> Measured:
    """Simulate every run and step response and sweep every point's frequency responses
    at ``breakpoints``, and choose the rows: each figure near its limit (or near the
    worst objective) gets the samples near its peak."""
    gains = data.point_gains(breakpoints)
    keys = sorted(data.runs)
    signals = _run_signals(data, gains, keys)
    frequencies, inner, outer, separation = _frequency_windows(data, gains)
    return Measured(Windows(_run_windows(data, keys, signals), frequencies, separation), inner, outer)


def harsh_margin(data: ProblemData, breakpoints: Sequence[dict[str, float]]) -> float:
    """The smallest relative margin of the harsh runs' rows at ``breakpoints`` (the module's
    docstring): a noisy run's lateral peak, stroke and stroke rate, and the command's
    change per period over ``Ts`` against the rate limit, each where the point holds it
    (``inf`` when no such row exists). What the figures code does not judge of an answer."""
    count = len(data.scenarios.curves)
    keys = [key for key in sorted(data.runs) if key[1] in data.harsh_positions]
    signals = _run_signals(data, data.point_gains(breakpoints), keys, steps=False)
    margins = [math.inf]
    ts = data.spec.controller.sample_time_s
    for (index, position), outputs in zip(keys, signals, strict=True):
        run = [output * 1e3 for output in outputs]
        run.append(np.diff(run[Output.STROKE], prepend=0.0) / ts)  # _COMMAND_CHANGE
        for output, kind in enumerate(_OUTPUT_LIMIT_KEYS):
            limit = data.limit(output, position)
            if limit is None or not data.holds(kind, index) or (position < count and output != _COMMAND_CHANGE):
                continue  # a clean run's own figures are the figures code's
            peak = float(np.max(np.abs(run[output])))
            margins.append((limit - peak) / limit if math.isfinite(peak) else -math.inf)
    return min(margins)


class _Rows:
    """The NLP's rows by role (``objective``, ``spec``, ``guard``, ``equality``). Each
    source (a callback's output) is sliced once per role: a row per element would make the
    graph, and its Jacobian's construction, grow with the number of rows."""

    def __init__(self) -> None:
        self.roles: dict[str, list[tuple[Any, list[int]]]] = {"objective": [], "spec": [], "guard": [], "equality": []}
        self.spec_room: list[float] = []  # per spec row, the room kept below its limit

    def add(self, source, placed: Sequence[tuple[str, float]]) -> None:
        """Rows of ``source``: ``placed[i]`` is element i's role and room."""
        for role in self.roles:
            chosen = [i for i, (r, _) in enumerate(placed) if r == role]
            if chosen:
                self.roles[role].append((source, chosen))
                if role == "spec":
                    self.spec_room.extend(placed[i][1] for i in chosen)

    def block(self, role: str):
        """The rows of ``role`` stacked (None without any)."""
        parts = [source[chosen] for source, chosen in self.roles[role]]
        return ca.vertcat(*parts) if parts else None


class _Constraints:
    """The NLP's constraint vector ``g`` with its bounds, a block at a time."""

    def __init__(self) -> None:
        self.rows: list[Any] = []
        self.lower: list[np.ndarray] = []
        self.upper: list[np.ndarray] = []

    def _add(self, values, lower, upper) -> None:
        size = values.shape[0]
        self.rows.append(values)
        self.lower.append(np.broadcast_to(np.asarray(lower, float), (size,)))
        self.upper.append(np.broadcast_to(np.asarray(upper, float), (size,)))

    def at_most(self, values, upper, less=0) -> None:
        """``values - less <= upper`` (elementwise; nothing when ``values`` is None)."""
        if values is not None:
            self._add(values - less, -np.inf, upper)

    def at_least(self, values, lower) -> None:
        """``values >= lower`` (nothing when ``values`` is None)."""
        if values is not None:
            self._add(values, lower, np.inf)

    def stacked(self) -> tuple[Any, np.ndarray, np.ndarray]:
        """``g``, its lower and its upper bounds."""
        if not self.rows:
            return ca.MX(0, 1), np.zeros(0), np.zeros(0)
        return ca.vertcat(*self.rows), np.concatenate(self.lower), np.concatenate(self.upper)


class TuningProblem:
    """The NLP of one spec over a scenario set with the rows of ``windows``; with more than
    one breakpoint and an ``anchor`` (the start's breakpoints), the objective adds
    :data:`FIDELITY` times the squared log-gain distance from it (:meth:`distance`)."""

    def __init__(self, data: ProblemData, windows: Windows, anchor: Sequence[dict[str, float]] | None = None):
        self.data, self.windows = data, windows
        self.anchor = None if anchor is None else tuple(anchor)
        spec, scenarios = data.spec, data.scenarios
        self.spec, self.scenarios = spec, scenarios
        self.gain_count = len(data.gain_keys)
        self.breakpoint_count = len(scenarios.breakpoints_kmh)
        self.variable_count = self.gain_count * self.breakpoint_count
        bounds = spec.gain_bounds()
        self.log_lower = np.tile(np.log([bounds[key][0] for key in data.gain_keys]), self.breakpoint_count)
        self.log_upper = np.tile(np.log([bounds[key][1] for key in data.gain_keys]), self.breakpoint_count)
        self.ratio_points = data.ratio_points
        self.first_crossing = not data.separation
        self.bandwidth_count = len(self.ratio_points) * (2 if self.first_crossing else 1)
        self._build()

    # -- expressions ----------------------------------------------------------
    def point_log_gains(self, log_gains):
        """The log-gains at every operating point (a column each) from the breakpoints':
        the controller's interpolation of the gains."""
        count = self.gain_count
        columns = []
        for point in self.scenarios.points:
            lower, upper, fraction = self.scenarios.weights(point.speed_kmh)
            below = log_gains[lower * count : (lower + 1) * count]
            if fraction == 0.0:
                columns.append(below)
            else:
                above = log_gains[upper * count : (upper + 1) * count]
                columns.append(ca.log(ca.exp(below) + fraction * (ca.exp(above) - ca.exp(below))))
        return ca.horzcat(*columns)

    def roughness(self, log_gains):
        """The schedule's roughness: the squared second differences of each log-gain over
        the breakpoints, scaled to the mean spacing (0 with fewer than three)."""
        speeds = list(self.scenarios.breakpoints_kmh)
        if len(speeds) < 3:
            return 0
        count = self.gain_count
        spacing = np.diff(speeds)
        mean = float(np.mean(spacing))
        total: Any = 0  # a CasADi expression once a row is added
        for row in range(len(speeds) - 2):
            left, right = spacing[row], spacing[row + 1]
            weights = np.array([1 / left, -1 / left - 1 / right, 1 / right]) * mean
            second = sum(weights[j] * log_gains[(row + j) * count : (row + j + 1) * count] for j in range(3))
            total = total + ca.sumsqr(second)
        return total

    def distance(self, log_gains):
        """The squared distance of the breakpoints' log-gains from the anchor's (0 without
        one, or with one breakpoint: one gain set has no free breakpoints)."""
        if self.anchor is None or self.breakpoint_count < 2:
            return 0
        anchor = np.log([gains[key] for gains in self.anchor for key in self.data.gain_keys])
        return ca.sumsqr(log_gains - np.clip(anchor, self.log_lower, self.log_upper))

    def _build(self) -> None:
        log_gains = ca.MX.sym("log_gains", self.variable_count)
        log_bandwidths = ca.MX.sym("log_bandwidths", self.bandwidth_count)
        epigraph, violation = ca.MX.sym("objective"), ca.MX.sym("violation")
        columns = self.point_log_gains(log_gains)
        rows = _Rows()
        self._time_rows(columns, rows)
        ratio_rows = self._frequency_rows(columns, log_bandwidths, rows)
        self._decay_rows(columns, rows)
        objective_block = rows.block("objective")
        constraints = _Constraints()
        if objective_block is not None:
            constraints.at_most(objective_block - epigraph, 0.0)
            # the objective's own limit: the epigraph at most 1 (less the room) unless violated
            constraints.at_most(epigraph - violation, 1 - _MARGIN)
        constraints.at_most(rows.block("spec"), 1 - np.array(rows.spec_room), less=violation)
        constraints.at_most(ca.vertcat(*ratio_rows) if ratio_rows else None, -_MARGIN, less=violation)
        constraints.at_most(rows.block("guard"), 0.0, less=violation)
        equality = rows.block("equality")  # |value| <= violation
        constraints.at_most(equality, 0.0, less=violation)
        constraints.at_least(None if equality is None else equality + violation, 0.0)
        self.objective_row_count = 0 if objective_block is None else objective_block.shape[0]
        self.row_count = self.objective_row_count + len(rows.spec_room) + len(ratio_rows)
        smoothing = self.spec.operating.schedule_smoothing * self.roughness(log_gains)
        smoothing += FIDELITY * self.distance(log_gains)
        objective = (epigraph if objective_block is not None else 0) + PENALTY * violation + smoothing
        variables = ca.vertcat(log_gains, log_bandwidths, epigraph, violation)
        g, self._lbg, self._ubg = constraints.stacked()
        self._function = ca.Function("tune_rows", [variables], [objective, g])
        self._nlp = {"x": variables, "f": objective, "g": g}

    def _role(self, kind: str, index: int, position: int = 0) -> str:
        return "objective" if self.data.objective_row(kind, index, position) else "spec"

    def _time_rows(self, columns, rows: _Rows) -> None:
        """The time domain's rows (the windows' samples of each run), in one batch."""
        data, windows = self.data, self.windows
        runs: list[Run] = []
        picks: list[Pick] = []
        row_kinds: list[tuple[str, int, int]] = []  # the kind, the point and the run's position
        run_index: dict[tuple[int, int], int] = {}
        for (index, position, output, sign), periods in sorted(windows.runs.items()):
            if (index, position) not in run_index:
                inputs = data.step_inputs if position == _STEP else data.runs[(index, position)]
                run_index[(index, position)] = len(runs)
                runs.append(Run(index, data.plants[index], inputs))
            change = output == _COMMAND_CHANGE  # the stroke's change a period, over Ts
            if position == _STEP:
                assert data.step_limit is not None  # an overshoot row: the spec limits it
                scale, kind = 1.0 / data.step_limit, "overshoot"
            else:
                limit = data.limit(output, position)
                assert limit is not None  # a row of a limited output
                scale, kind = 1e3 / limit, _OUTPUT_LIMIT_KEYS[output]
                scale /= self.spec.controller.sample_time_s if change else 1.0
            chosen = np.array(sorted(periods), dtype=int)
            picked = Output.STROKE if change else output
            picks.append(Pick(run_index[(index, position)], picked, chosen, sign * scale, change))
            row_kinds += [(kind, index, max(position, 0))] * chosen.size
        self._batch = None
        if picks:
            self._batch = RunBatch(data.model, runs, picks, len(self.scenarios.points))
            self._callback = self._batch.callback("run_samples")
            samples = self._callback(ca.vec(columns))
            rows.add(samples, [(self._role(kind, index, position), _MARGIN) for kind, index, position in row_kinds])

    def _frequency_rows(self, columns, log_bandwidths, rows: _Rows) -> list:
        """The frequency domain's rows, on the grid or relative to a bandwidth, in one
        batch; returns the ratio's rows of ``first_crossing`` (on the log-bandwidths)."""
        data, spec = self.data, self.spec
        frequency_rows: list[FrequencyRow] = []
        placed: list[tuple[str, float]] = []  # (role, room) per row

        def on_circle(row: FrequencyRow, role: str, room: float = 0.0) -> None:
            frequency_rows.append(row)
            placed.append((role, room))

        for (index, output), omegas in sorted(self.windows.frequencies.items()):
            frequency_limit = data.frequency_limits[output]
            assert frequency_limit is not None  # a row of a limited figure
            role = self._role(_FREQUENCY_KINDS[Response(output)], index)
            for omega in sorted(omegas):
                on_circle(FrequencyRow(index, output, omega, 1.0 / frequency_limit), role, _GRID_MARGIN)
        ratio_rows = []
        for slot, index in enumerate(self.ratio_points):
            assert spec.specs.bandwidth_ratio is not None  # a ratio point: the spec sets the window
            low, high = spec.specs.bandwidth_ratio
            inner = slot * (2 if self.first_crossing else 1)
            crossings = [(Response.T_INNER, inner)] + ([(Response.T_OUTER, inner + 1)] if self.first_crossing else [])
            for response, bandwidth in crossings:
                for fraction in _GUARD_FRACTIONS:  # |T|^2 a hair above 1/2 below its crossing
                    on_circle(FrequencyRow(index, response, float(fraction), -2.0, 1 + _GUARD_ROOM, bandwidth), "guard")
                on_circle(FrequencyRow(index, response, 1.0, 2.0, -1.0, bandwidth), "equality")  # |T|^2 = 1/2
            if self.first_crossing:
                ratio = log_bandwidths[inner] - log_bandwidths[inner + 1]
                ratio_rows += [ratio - math.log(high), math.log(low) - ratio]
            else:
                # |T_outer|^2 <= 1/2 at and above inner / low; >= 1/2 at inner / high
                role = self._role("bandwidth_ratio", index)
                for share in sorted(self.windows.separation.get(index, frozenset({1.0}))):
                    on_circle(FrequencyRow(index, Response.T_OUTER, share / low, 2.0, 0.0, inner), role, _GRID_MARGIN)
                on_circle(FrequencyRow(index, Response.T_OUTER, 1.0 / high, -2.0, 1.0, inner), "guard")
        if frequency_rows:
            count = len(self.scenarios.points)
            batch = FrequencyBatch(data.model, data.plants, frequency_rows, count, self.bandwidth_count)
            self._frequency_callback = batch.callback("frequency_rows")
            rows.add(self._frequency_callback(ca.vertcat(ca.vec(columns), log_bandwidths)), placed)
        return ratio_rows

    def _decay_rows(self, columns, rows: _Rows) -> None:
        """The slowest mode: within the spec's decay where it holds, inside the unit circle
        where stability does."""
        decay_points, radii = [], []
        slowest = math.exp(-self.spec.controller.sample_time_s / self.spec.specs.slowest_decay_s)
        for index in range(len(self.scenarios.points)):
            if self.data.holds("slowest_decay", index):
                decay_points.append(index)
                radii.append(slowest)
            elif self.data.holds("stable", index):
                decay_points.append(index)
                radii.append(1.0)
        if decay_points:
            count = len(self.scenarios.points)
            decay_batch = DecayBatch(self.data.model, self.data.plants, decay_points, radii, count, 1 - slowest)
            self._decay_callback = decay_batch.callback("slowest_modes")
            rows.add(self._decay_callback(ca.vec(columns)), [("spec", _MARGIN)] * len(decay_points))

    # -- solving ----------------------------------------------------------------
    def start_vector(self, breakpoints: Sequence[dict[str, float]], measured: Measured) -> np.ndarray:
        if len(breakpoints) == 1:
            breakpoints = list(breakpoints) * self.breakpoint_count
        log_gains = np.log([gains[key] for gains in breakpoints for key in self.data.gain_keys])
        log_gains = np.clip(log_gains, self.log_lower, self.log_upper)
        bandwidths = []
        for index in self.ratio_points:
            bandwidths.append(math.log(measured.inner_bandwidths.get(index, 5.0)))
            if self.first_crossing:
                bandwidths.append(math.log(measured.outer_bandwidths.get(index, 1.0)))
        variables = np.concatenate([log_gains, bandwidths, [0.0, 0.0]])
        objective, rows = (np.array(v).ravel() for v in self._function(variables))
        del objective
        # the epigraph at the largest objective row, the violation at the largest excess
        count = self.objective_row_count
        epigraph = float(np.max(rows[:count])) if count else 0.0
        variables[-2] = epigraph if math.isfinite(epigraph) else 1.0
        _, rows = (np.array(v).ravel() for v in self._function(variables))
        excess = np.maximum(rows - self._ubg, self._lbg - rows)
        worst = float(np.max(excess[np.isfinite(excess)])) if excess.size else 0.0
        variables[-1] = max(worst, 0.0) + 1e-6
        return variables

    def breakpoint_gains(self, log_gains: np.ndarray) -> tuple[dict[str, float], ...]:
        count = self.gain_count
        values = np.exp(np.asarray(log_gains, float)[: self.variable_count]).tolist()
        return tuple(
            dict(zip(self.data.gain_keys, values[b * count : (b + 1) * count], strict=True))
            for b in range(self.breakpoint_count)
        )

    def solve(self, start: np.ndarray, wall_time_s: float, trust_radius: float = math.inf) -> Solution:
        """One IPOPT run from ``start`` (see :meth:`start_vector`), at most ``wall_time_s``,
        each log-gain at most ``trust_radius`` from its start: the rows are samples chosen
        where the start's peaks are, a model of the figures that holds near the start."""
        solver_options = self.spec.solver
        options: dict[str, Any] = {
            "print_time": False,
            "show_eval_warnings": False,
            "ipopt": {
                "print_level": 0,
                "sb": "yes",
                "max_iter": solver_options.max_iter,
                "tol": solver_options.tolerance,
                "acceptable_tol": 1e3 * solver_options.tolerance,
                "mu_strategy": "adaptive",
                # MUMPS orders the KKT system by approximate minimum degree: its default
                # ("auto") takes PORD here, whose back-solves cost twice as much on these
                # problems (thousands of rows sharing the violation's column)
                "mumps_pivot_order": 0,
                "hessian_approximation": solver_options.hessian,
                "limited_memory_max_history": 6,
                # L-BFGS creeps at the end; four acceptable iterations whose objective
                # changes by less than 1e-5 (relative) end the run: the figures code
                # judges the answer, and a window that missed a peak is solved again
                "acceptable_iter": 4,
                "acceptable_obj_change_tol": 1e-5,
                "max_wall_time": max(wall_time_s, 0.5),
            },
        }
        clock = time.perf_counter()
        solver = ca.nlpsol("tune", "ipopt", self._nlp, options)
        lower = np.concatenate([self.log_lower, np.full(self.bandwidth_count, -3 * math.log(10)), [-np.inf, 0.0]])
        upper = np.concatenate(
            [self.log_upper, np.full(self.bandwidth_count, math.log(self.data.nyquist)), [np.inf, np.inf]]
        )
        start = np.clip(start, lower, upper)
        n = self.variable_count
        lower[:n] = np.maximum(lower[:n], start[:n] - trust_radius)
        upper[:n] = np.minimum(upper[:n], start[:n] + trust_radius)
        result = solver(x0=start, lbx=lower, ubx=upper, lbg=self._lbg, ubg=self._ubg)
        stats = solver.stats()
        variables = np.array(result["x"]).ravel()
        variables[:n] = np.clip(variables[:n], lower[:n], upper[:n])
        # a trust edge the answer stands on (not a spec bound): the next run goes on from there
        edge = (variables[:n] <= lower[:n] + 1e-3) & (lower[:n] > self.log_lower)
        edge |= (variables[:n] >= upper[:n] - 1e-3) & (upper[:n] < self.log_upper)
        return Solution(
            breakpoints=self.breakpoint_gains(variables),
            variables=variables,
            objective=float(variables[-2]),
            violation=float(variables[-1]),
            status=str(stats.get("return_status", "unknown")),
            success=bool(stats.get("success", False)),
            iterations=int(stats.get("iter_count", 0)),
            seconds=time.perf_counter() - clock,
            at_trust_edge=bool(np.any(edge)),
        )

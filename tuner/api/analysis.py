"""``tuner.analyze``: the figures of given gains at every grid point, with no tuning."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from tuner.api.specs import SpecLike, spec_of
from tuner.core.console import json_safe
from tuner.core.errors import TunerError
from tuner.design.differences import figure_differences, parameter_keys
from tuner.design.pipeline import grid_evaluation
from tuner.design.sensitivity_files import differences_json, differences_text
from tuner.design.stability import StabilityScreen, robust_stability
from tuner.model.evaluate import evaluate
from tuner.model.loop import loop_model
from tuner.model.speed_change import evaluate_speed_changes
from tuner.results.gains import read_gains_file
from tuner.results.interpolation import breakpoint_gains
from tuner.spec.limits import applied_limits
from tuner.spec.schema import Spec
from tuner.spec.verdicts import Evaluation

__all__ = ["Analysis", "Elasticities", "analyze", "elasticities"]


@dataclass(frozen=True)
class Analysis:
    """The figures of one gain set, or of a schedule, as :func:`analyze` returns them.

    ``figures``: every grid point (nominal plant, the gains the controller runs there);
    ``passed``: every spec holds at every point; ``stability``: the robust stability
    screen; ``speed_changes``: each ``track.speed_changes`` run; ``limits``: the limits
    applied, defaults marked; ``source``: where the gains came from, in words.
    """

    spec: Spec
    gains: dict[str, float]
    schedule: tuple[dict[str, float], ...]
    source: str
    figures: Evaluation
    stability: StabilityScreen
    speed_changes: tuple
    limits: tuple[str, ...]

    @property
    def passed(self) -> bool:
        return self.figures.passed


def _gains_of(
    spec: Spec, gains: dict[str, float] | str | os.PathLike | None
) -> tuple[dict[str, float], tuple[dict[str, float], ...], str]:
    """The gain set, the schedule (empty for one gain set) and where they came from, in words."""
    if isinstance(gains, (str, os.PathLike)):
        record = read_gains_file(Path(gains), spec.controller.structure, plausible=True)
        return dict(record.gains), tuple(record.schedule), str(gains)
    if gains is not None:
        values = {key: float(value) for key, value in gains.items()}
        if set(values) != set(spec.controller.gain_keys):
            keys, given = ", ".join(spec.controller.gain_keys), ", ".join(values) or "no key"
            raise TunerError(f"gains: expected the keys {keys} of {spec.controller.structure.value}, got {given}")
        return values, (), "the gains given"
    if spec.controller.gains is not None:
        return dict(spec.controller.gains), (), "the spec's controller.gains"
    raise TunerError("controller.gains: missing; give gains in the spec or pass --gains FILE")


def analyze(spec: SpecLike, gains: dict[str, float] | str | os.PathLike | None = None) -> Analysis:
    """The figures of ``gains`` on ``spec``'s grid.

    Parameters
    ----------
    spec : Spec or path
        The spec (or its file's path).
    gains : dict or path, optional
        A gain set (the keys of the spec's structure), or a ``gains.yaml`` (its schedule
        when it holds one); default the spec's ``controller.gains``.

    Raises
    ------
    TunerError
        No gains to analyse, or the gains or the spec are not valid.
    """
    spec, _ = spec_of(spec)
    if spec.track.route_file is not None:
        raise TunerError("track.route_file: analyze takes a spec with track.curves; check a route with tuner route")
    values, schedule, source = _gains_of(spec, gains)
    if schedule:  # each grid speed with the gains the controller runs there, as tune and check judge it
        figures = grid_evaluation(spec, [row["speed_kmh"] for row in schedule], breakpoint_gains(schedule))
    else:
        figures = evaluate(spec, values)
    return Analysis(
        spec=spec,
        gains=values,
        schedule=schedule,
        source=source,
        figures=figures,
        stability=robust_stability(spec, values, schedule or None),
        speed_changes=tuple(evaluate_speed_changes(spec, values, schedule)),
        limits=tuple(applied_limits(spec)),
    )


@dataclass(frozen=True)
class Elasticities:
    """The figures the sensitivity tables differentiate, at one parameter 1% lower,
    nominal and 1% higher, and their central and one-sided elasticities (:func:`elasticities`)."""

    spec: Spec
    parameter: str
    rows: tuple
    source: str
    scheduled: bool

    def text(self) -> str:
        """The table as ``tuner analyze --elasticity`` prints it."""
        used = f"the schedule of {self.source}" if self.scheduled else f"gains from {self.source}"
        title = f"{self.spec.name}: elasticities with respect to {self.parameter} ({used})"
        return differences_text(list(self.rows), title)

    def document(self) -> object:
        """The ``--json`` document."""
        return json_safe(differences_json(list(self.rows)))


def elasticities(
    spec: SpecLike, parameter: str, gains: dict[str, float] | str | os.PathLike | None = None
) -> Elasticities:
    """The elasticities of every figure with respect to ``parameter`` (a gain, or a plant
    parameter of :func:`tuner.design.differences.parameter_keys`), at ``gains`` (as
    :func:`analyze` takes them).

    Raises
    ------
    TunerError
        ``parameter`` is not one of the spec's, or the gains or the spec are not valid.
    """
    spec, _ = spec_of(spec)
    values, schedule, source = _gains_of(spec, gains)
    keys = parameter_keys(loop_model(spec.controller), scheduled=bool(schedule))
    if parameter not in keys:
        raise TunerError(f"--elasticity: expected one of {', '.join(keys)}, got {parameter!r}")
    if schedule:
        rows = figure_differences(spec, parameter, schedule=schedule)
    else:
        rows = figure_differences(spec, parameter, values)
    return Elasticities(spec, parameter, tuple(rows), source, bool(schedule))

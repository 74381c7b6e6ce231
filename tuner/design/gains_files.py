"""Writers of ``gains.yaml`` (gains with provenance) and ``diagnosis.md`` (infeasible runs)."""

from __future__ import annotations

import json
import math
import platform
from collections.abc import Mapping, Sequence
from importlib import metadata
from typing import Any

import yaml

from tuner.design.pipeline import SpeedDiagnosis, gains_text
from tuner.design.result import TuneResult
from tuner.design.schedule import Schedule, tuned_at_bounds
from tuner.design.stability import StabilityScreen
from tuner.spec.schema import Spec
from tuner.spec.verdicts import spec_margins

__all__ = ["SOFTWARE", "software_versions", "gains_yaml", "run_json", "diagnosis_markdown", "schedule_verification_csv"]

SOFTWARE = ("casadi", "numpy", "scipy", "cvxpy", "clarabel", "control")
"""The packages whose versions decide the numbers of a tune (requirements.lock pins them all)."""


def software_versions() -> dict[str, str]:
    """The versions of python and of each of :data:`SOFTWARE` this process runs, as
    ``gains.yaml`` records them under ``software:`` (results carry what made them)."""
    versions = {"python": platform.python_version()}
    for name in SOFTWARE:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def _number(value: float) -> float | str:
    """Every digit: YAML prints a float's shortest repr, which reads back to the same double."""
    return float(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")


def _csv_number(value: float) -> str:
    """The shortest text that reads back (``float(text)``) to exactly ``value``."""
    return repr(float(value))


def gains_yaml(
    spec: Spec,
    digest: str,
    result: TuneResult,
    version: str,
    verdict: tuple[bool, list[str]] | None = None,
    warnings: Sequence[Mapping[str, object]] = (),
    spec_path: str | None = None,
    *,
    stability: StabilityScreen | None = None,
) -> str:
    """``gains.yaml`` of docs/results.md, with the solver's record, the schedule, the
    robustness box's record, the verdict (met or not, and why not), the versions of
    python and the numerical packages that made it (``software:``) and the controller
    ``export`` needs besides the gains. ``met`` only when the figures code verified every
    spec at every verified speed and plant. Nothing in it changes from run to run of the
    same spec: the solve time goes to :func:`run_json`. ``warnings`` are the library
    warnings the run raised (``category``, ``message``, ``source``, ``count`` each),
    recorded under ``warnings:`` when there are any. ``spec_path`` is the spec file as
    the command was given it, recorded beside ``spec_name`` (a results directory names its
    spec). ``stability``: the robust stability screen, recorded with the design's smallest
    stability margin."""
    schedule: Schedule | None = result.schedule
    controller = spec.controller
    met, reasons = verdict if verdict is not None else (result.status.met, [])
    document: dict[str, Any] = {
        "gains": {key: _number(value) for key, value in result.gains.items()},
        "spec_sha256": digest,
        "spec_name": spec.name,
        **({"spec_path": spec_path} if spec_path is not None else {}),
        "tool_version": version,
        "software": software_versions(),
        "structure": spec.controller.structure.value,
        "topology": spec.controller.topology.value,
        "verdict": "met" if met else "not_met",
        "verdict_reasons": list(reasons),
        "controller": {
            "structure": controller.structure.value,
            "topology": controller.topology.value,
            "sample_time_s": controller.sample_time_s,
            "delay_samples": controller.delay_samples,
            "discretization": controller.discretization.value,
            "feedforward": controller.feedforward.value,
            "tau_ff_s": spec.actuator.time_constant_s,  # the feed-forward's actuator model: the nominal one
            "lever_ff_m": spec.vehicle.lever_m,
            "stroke_limit_mm": spec.actuator.stroke_limit_mm,  # the exported controller's limits (null: none)
            "stroke_rate_limit_mm_s": spec.actuator.stroke_rate_limit_mm_s,
        },
        "solver": {
            "name": "ipopt (casadi)",
            "status": result.status.outcome.value,
            "verified": result.status.verified,
            "time_limit_s": spec.solver.time_limit_s,
            "stopped_before": result.stopped,
            "iterations": result.iterations,
            "objective": spec.objective.value,
            "objective_value": _number(result.objective),
            "starts": [
                {
                    "name": start.name,
                    "breakpoints": len(start.breakpoints),
                    "passed": start.passed,
                    "objective_value": _number(start.objective),
                    "ipopt_status": start.ipopt_status,
                    "iterations": start.iterations,
                }
                for start in result.starts
            ],
        },
    }
    if schedule is not None:
        document["schedule"] = [{key: _number(value) for key, value in row.items()} for row in schedule.rows]
        nominal = [v for v in schedule.verdicts if v.model.nominal]
        document["schedule_record"] = {
            "design_speeds_between_breakpoints": schedule.design_between,
            "verified_speeds": len(nominal),
            "verified_plant_models": len({v.model for v in schedule.verdicts}),
            "passed": schedule.passed,
            "added_breakpoints_kmh": [float(speed) for speed in schedule.added_kmh],
            "worst_lateral_peak_mm": _number(max(v.lateral_peak_mm for v in nominal)),
            "smallest_margin": _number(min(v.worst_margin for v in schedule.verdicts)),
        }
    # gains within 5% (in log) of a bound of the search box: the optimum may be the box's
    document["at_bounds"] = [found.as_dict() for found in tuned_at_bounds(spec, result)]
    # what the verdict needs besides every limit holding (tuner.spec.trust)
    thinnest = result.smallest_margin
    document["trust"] = {
        "min_margin_pct": spec.specs.min_margin_pct,
        "smallest_margin_pct": None if thinnest is None else _number(100 * thinnest.margin),
        "smallest_margin_spec": None if thinnest is None else thinnest.spec,
        "smallest_margin_at": None if thinnest is None else thinnest.where,
        "allow_gains_on_bounds": _allowed(spec),
        "concerns": list(result.concerns),
    }
    if result.robustness is not None:
        document["robustness"] = result.robustness.as_dict()
    if result.gate is not None:  # the gate's models as the tune verified them (tuner.design.gate_models)
        document["gate_models"] = result.gate.as_dict()
    if stability is not None:  # the smallest stability margin over the box (tuner.design.stability)
        document["stability"] = {
            "decays_within_limit": stability.stable,
            "largest_spectral_radius": _number(stability.radius),
            "smallest_margin": _number(stability.margin),
            "slowest_decay_s": _number(stability.decay_s),
            "slowest_decay_limit_s": stability.decay_limit_s,
            "at_speed_kmh": stability.speed_kmh,
            "at_scales": dict(stability.scales),
            "warning": stability.warning(),
        }
    if result.highest_speeds_kmh:
        document["highest_feasible_speed"] = [
            {
                "radius_m": float(radius),
                "speed_kmh": None if found is None else float(found[0]),
                "gains": None if found is None else {key: _number(value) for key, value in found[1].items()},
            }
            for radius, found in result.highest_speeds_kmh.items()
        ]
    if warnings:
        document["warnings"] = [dict(warning) for warning in warnings]
    return yaml.safe_dump(document, sort_keys=False)


def _allowed(spec: Spec) -> bool | list[str]:
    allowed = spec.specs.allow_gains_on_bounds
    return allowed if isinstance(allowed, bool) else list(allowed)


def run_json(result: TuneResult, version: str, deferred: Sequence[dict[str, str]] = ()) -> str:
    """``run.json``: what differs from run to run (the solve time, s; the parts the time
    limit deferred, each with the command that produces it); not meant to be tracked."""
    record: dict[str, object] = {"tool_version": version, "solve_time_s": round(result.solve_time_s, 3)}
    if deferred:
        record["deferred"] = list(deferred)
    return json.dumps(record, indent=2) + "\n"


def diagnosis_markdown(
    spec: Spec, result: TuneResult, speeds: Sequence[SpeedDiagnosis] = (), reasons: Sequence[str] = ()
) -> str:
    """Why the design is not met; which spec fails where and by how much for the
    least-violating design; per speed, whether that speed alone can meet every spec;
    and the remedy when it can."""
    kind = "schedule" if result.schedule is not None else "gains"
    stopped = result.stopped
    lines = [
        f"# {spec.name}: specs not met",
        "",
        *(f"- {reason}" for reason in reasons),
        *(
            [f"- time limit: the tune's {spec.solver.time_limit_s:g} s (solver.time_limit_s) ran out before {stopped}"]
            if stopped and not any(reason.startswith("time limit") for reason in reasons)
            else []
        ),
        "",
        *([*result.infeasibility.markdown(spec), ""] if result.infeasibility is not None else []),
        _answer_line(kind, result),
        "",
    ]
    failing = []
    for point in result.evaluation.points:
        for name, margin in spec_margins(spec, point).items():
            if margin < 0:
                failing.append(f"| {point.speed_kmh:g} | {point.radius_m:g} | {name} | {100 * margin:.2f} % |")
    if result.schedule is not None:
        for verdict in result.schedule.verdicts:
            if not verdict.passed:
                failing.append(
                    f"| {verdict.speed_kmh:.4g} ({verdict.model.label()}) | all | {', '.join(verdict.failing)} "
                    f"| {100 * verdict.worst_margin:.2f} % |"
                )
    if failing:
        lines += ["| speed km/h | radius m | spec | margin |", "|---:|---:|---|---:|", *failing]
    else:
        lines.append(
            "Every limit holds at every point evaluated"
            + (" (the grid and the schedule's verified speeds)" if result.schedule is not None else " (the grid)")
            + ": the reasons above are why the design is not met."
        )
    if result.robustness is not None and not result.robustness.held:
        lines += ["", "Robustness box: " + result.robustness.summary()]
    if speeds:
        lines += ["", "Each speed alone (every curve, one gain set):", ""]
        lines += ["| speed km/h | alone | gains | least violation |", "|---:|---|---|---:|"]
        for found in speeds:
            tried = found.ended != "not tried"
            gains = gains_text(found.gains) if tried else ""  # every digit: the gains proof_holds verified
            violation = "" if found.feasible or not tried else f"{100 * found.violation:.2f} %"
            lines.append(f"| {found.speed_kmh:g} | {found.describe()} | {gains} | {violation} |")
        if any(found.ended != "ran" for found in speeds):
            lines += [
                "",
                "The time limit stopped this diagnosis: a speed not tried, or infeasible so far, may be "
                "feasible. A longer `solver.time_limit_s` (or `--time-limit`) finishes it.",
            ]
        elif all(found.feasible for found in speeds):
            if result.schedule is None:
                lines += [
                    "",
                    "Every speed alone meets every spec, but one gain set cannot hold them all: "
                    "set `operating.schedule_step_kmh` to design a gain schedule over speed.",
                ]
            else:
                lines += [
                    "",
                    "Every breakpoint alone meets every spec; the schedule fails between them: "
                    "a smaller `operating.schedule_step_kmh` gives it more breakpoints.",
                ]
    if result.highest_speeds_kmh:
        lines += ["", "Highest speed at which every spec can be met, per curve:", ""]
        for radius, highest in result.highest_speeds_kmh.items():
            lines.append(f"- R = {radius:g} m: " + ("none found" if highest is None else f"{highest[0]:g} km/h"))
    elif stopped and result.schedule is None and not result.physical:
        lines += ["", "Highest speed at which every spec can be met, per curve: not searched (time limit)."]
    return "\n".join(lines) + "\n"


def _answer_line(kind: str, result: TuneResult) -> str:
    gains = ", ".join(f"{k} = {v:.6g}" for k, v in result.gains.items())
    if result.physical:
        return (
            "The tune stopped before optimising: the lower bound above exceeds the lateral allowance, so no gains "
            "can meet it (tuner/design/feasibility.py). The figures below are of the spec's gains (else the "
            f"convex first design): {gains}"
        )
    where = " at the highest grid speed" if result.schedule is not None else ""
    return f"Least-violating {kind} (never worse than the spec's own gains or any start): {gains}{where}"


def schedule_verification_csv(schedule: Schedule) -> str:
    """The dense verification of the schedule: one row per speed and plant model checked.

    Numbers in their shortest exact text, so a breakpoint reads back to the speed
    ``gains.yaml`` holds (8.031555, not a rounded 8.03156)."""
    lines = ["speed_kmh,breakpoint,plant,lateral_peak_mm,smallest_margin,smallest_margin_spec,failing,pass"]
    for verdict in schedule.verdicts:
        lines.append(
            f"{_csv_number(verdict.speed_kmh)},{int(verdict.breakpoint)},{verdict.model.label().replace(',', ';')},"
            f"{_csv_number(verdict.lateral_peak_mm)},{_csv_number(verdict.worst_margin)},{verdict.worst_spec},"
            f"{' '.join(verdict.failing)},{int(verdict.passed)}"
        )
    return "\n".join(lines) + "\n"

"""What a tune writes: the record of ``gains.yaml`` (gains with provenance, written by
:func:`tuner.results.gains.gains_yaml`), ``run.json``, ``diagnosis.md`` (infeasible
runs) and ``schedule_verification.csv``."""

from __future__ import annotations

import json
import platform
from collections.abc import Mapping, Sequence
from importlib import metadata

from tuner.core.numbers import cell_number
from tuner.design.pipeline import SpeedDiagnosis, gains_text
from tuner.design.result import TuneResult
from tuner.design.schedule import Schedule, tuned_at_bounds
from tuner.design.stability import StabilityScreen
from tuner.results.gains import GainsRecord
from tuner.spec.schema import Spec
from tuner.spec.verdicts import spec_margins

__all__ = [
    "SOFTWARE",
    "software_versions",
    "gains_record",
    "run_json",
    "diagnosis_markdown",
    "schedule_verification_csv",
]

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


def gains_record(
    spec: Spec,
    digest: str,
    result: TuneResult,
    version: str,
    verdict: tuple[bool, list[str]] | None = None,
    warnings: Sequence[Mapping[str, object]] = (),
    spec_path: str | None = None,
    *,
    stability: StabilityScreen | None = None,
) -> GainsRecord:
    """The record :func:`tuner.results.gains.gains_yaml` writes as ``gains.yaml``
    (docs/results.md): the gains and the schedule, with the solver's record, the
    schedule's and the robustness box's records, the verdict (met or not, and why not),
    the versions of python and the numerical packages that made it (``software:``) and
    the controller ``export`` needs besides the gains. ``met`` only when the figures code
    verified every spec at every verified speed and plant. Nothing in it changes from
    run to run of the same spec: the solve time goes to :func:`run_json`. ``warnings``
    are the library warnings the run raised (``category``, ``message``, ``source``,
    ``count`` each), recorded under ``warnings:`` when there are any. ``spec_path`` is the
    spec file as the command was given it, recorded beside ``spec_name`` (a results
    directory names its spec). ``stability``: the robust stability screen, recorded with
    the design's smallest stability margin."""
    met, reasons = verdict if verdict is not None else (result.status.met, [])
    entries: dict[str, object] = {
        "spec_name": spec.name,
        **({"spec_path": spec_path} if spec_path is not None else {}),
        "tool_version": version,
        "software": software_versions(),
        "topology": spec.controller.topology.value,
        "verdict": "met" if met else "not_met",
        "verdict_reasons": list(reasons),
        "controller": _controller_entry(spec),
        "solver": _solver_entry(spec, result),
    }
    if result.schedule is not None:
        entries["schedule_record"] = _schedule_entry(result.schedule)
    # gains within 5% (in log) of a bound of the search box: the optimum may be the box's
    entries["at_bounds"] = [found.as_dict() for found in tuned_at_bounds(spec, result)]
    entries["trust"] = _trust_entry(spec, result)
    if result.robustness is not None:
        entries["robustness"] = result.robustness.as_dict()
    if result.gate is not None:  # the gate's models as the tune verified them (tuner.design.gate_models)
        entries["gate_models"] = result.gate.as_dict()
    if stability is not None:  # the smallest stability margin over the box (tuner.design.stability)
        entries["stability"] = _stability_entry(stability)
    if result.highest_speeds_kmh:
        entries["highest_feasible_speed"] = _highest_speeds_entry(result)
    if warnings:
        entries["warnings"] = [dict(warning) for warning in warnings]
    schedule = tuple(dict(row) for row in result.schedule.rows) if result.schedule is not None else ()
    return GainsRecord(dict(result.gains), digest, schedule, entries, spec.controller.structure)


def _controller_entry(spec: Spec) -> dict[str, object]:
    """``controller:``, what ``tuner export`` needs besides the gains."""
    controller = spec.controller
    return {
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
    }


def _solver_entry(spec: Spec, result: TuneResult) -> dict[str, object]:
    """``solver:``, the solver's record and each start's."""
    return {
        "name": "ipopt (casadi)",
        "status": result.status.outcome.value,
        "verified": result.status.verified,
        "time_limit_s": spec.solver.time_limit_s,
        "stopped_before": result.stopped,
        "iterations": result.iterations,
        "objective": spec.objective.value,
        "objective_value": float(result.objective),
        "starts": [
            {
                "name": start.name,
                "breakpoints": len(start.breakpoints),
                "passed": start.passed,
                "objective_value": float(start.objective),
                "ipopt_status": start.ipopt_status,
                "iterations": start.iterations,
            }
            for start in result.starts
        ],
    }


def _schedule_entry(schedule: Schedule) -> dict[str, object]:
    """``schedule_record:``, how the schedule was verified."""
    nominal = [v for v in schedule.verdicts if v.model.nominal]
    return {
        "design_speeds_between_breakpoints": schedule.design_between,
        "verified_speeds": len(nominal),
        "verified_plant_models": len({v.model for v in schedule.verdicts}),
        "passed": schedule.passed,
        "added_breakpoints_kmh": [float(speed) for speed in schedule.added_kmh],
        "worst_lateral_peak_mm": float(max(v.lateral_peak_mm for v in nominal)),
        "smallest_margin": float(min(v.worst_margin for v in schedule.verdicts)),
    }


def _trust_entry(spec: Spec, result: TuneResult) -> dict[str, object]:
    """``trust:``, what the verdict needs besides every limit holding (tuner.spec.trust)."""
    thinnest = result.smallest_margin
    return {
        "min_margin_pct": spec.specs.min_margin_pct,
        "smallest_margin_pct": None if thinnest is None else float(100 * thinnest.margin),
        "smallest_margin_spec": None if thinnest is None else thinnest.spec,
        "smallest_margin_at": None if thinnest is None else thinnest.where,
        "allow_gains_on_bounds": _allowed(spec),
        "concerns": list(result.concerns),
    }


def _stability_entry(stability: StabilityScreen) -> dict[str, object]:
    """``stability:``, the smallest stability margin over the robustness box."""
    return {
        "decays_within_limit": stability.stable,
        "largest_spectral_radius": float(stability.radius),
        "smallest_margin": float(stability.margin),
        "slowest_decay_s": float(stability.decay_s),
        "slowest_decay_limit_s": stability.decay_limit_s,
        "at_speed_kmh": stability.speed_kmh,
        "at_scales": dict(stability.scales),
        "warning": stability.warning(),
    }


def _highest_speeds_entry(result: TuneResult) -> list[dict[str, object]]:
    """``highest_feasible_speed:``, per curve the highest speed found feasible and its gains."""
    return [
        {
            "radius_m": float(radius),
            "speed_kmh": None if found is None else float(found[0]),
            "gains": None if found is None else dict(found[1]),
        }
        for radius, found in result.highest_speeds_kmh.items()
    ]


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
    lines += _failing_lines(spec, result)
    if result.robustness is not None and not result.robustness.held:
        lines += ["", "Robustness box: " + result.robustness.summary()]
    if speeds:
        lines += _speed_lines(result, speeds)
    lines += _highest_speed_lines(result)
    return "\n".join(lines) + "\n"


def _failing_lines(spec: Spec, result: TuneResult) -> list[str]:
    """The table of every spec that fails, where and by how much; or why none does."""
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
        return ["| speed km/h | radius m | spec | margin |", "|---:|---:|---|---:|", *failing]
    return [
        "Every limit holds at every point evaluated"
        + (" (the grid and the schedule's verified speeds)" if result.schedule is not None else " (the grid)")
        + ": the reasons above are why the design is not met."
    ]


def _speed_lines(result: TuneResult, speeds: Sequence[SpeedDiagnosis]) -> list[str]:
    """Each speed alone: whether one gain set meets every spec there, and the remedy."""
    lines = ["", "Each speed alone (every curve, one gain set):", ""]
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
    return lines


def _highest_speed_lines(result: TuneResult) -> list[str]:
    """The highest speed at which every spec can be met, per curve (when it was searched)."""
    if result.highest_speeds_kmh:
        lines = ["", "Highest speed at which every spec can be met, per curve:", ""]
        for radius, highest in result.highest_speeds_kmh.items():
            lines.append(f"- R = {radius:g} m: " + ("none found" if highest is None else f"{highest[0]:g} km/h"))
        return lines
    if result.stopped and result.schedule is None and not result.physical:
        return ["", "Highest speed at which every spec can be met, per curve: not searched (time limit)."]
    return []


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
            f"{cell_number(verdict.speed_kmh)},{int(verdict.breakpoint)},{verdict.model.label().replace(',', ';')},"
            f"{cell_number(verdict.lateral_peak_mm)},{cell_number(verdict.worst_margin)},{verdict.worst_spec},"
            f"{' '.join(verdict.failing)},{int(verdict.passed)}"
        )
    return "\n".join(lines) + "\n"

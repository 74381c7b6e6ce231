"""Writers of ``gains.yaml`` (gains with provenance) and ``diagnosis.md`` (infeasible runs)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import yaml

from tuner.figures import spec_margins
from tuner.schedule import Schedule
from tuner.solve import TuneResult
from tuner.spec import Spec

__all__ = ["gains_yaml", "diagnosis_markdown", "schedule_diagnosis_markdown", "schedule_verification_csv"]


def _number(value: float) -> float | str:
    return float(f"{value:.10g}") if math.isfinite(value) else ("inf" if value > 0 else "-inf")


def gains_yaml(
    spec: Spec,
    digest: str,
    result: TuneResult,
    version: str,
    schedule: Schedule | None = None,
    warnings: Sequence[Mapping[str, object]] = (),
) -> str:
    """``gains.yaml`` of DESIGN.md section 5, with the solver's record and the schedule.

    ``warnings`` are the library warnings the run raised (``category``, ``message``,
    ``source``, ``count`` each), recorded under ``warnings:`` when there are any.
    """
    document = {
        "gains": {key: _number(value) for key, value in result.gains.items()},
        "spec_sha256": digest,
        "spec_name": spec.name,
        "tool_version": version,
        "structure": spec.controller.structure.value,
        "topology": spec.controller.topology.value,
        "solver": {
            "name": "ipopt (casadi)",
            "status": result.status.value,
            "iterations": result.iterations,
            "time_s": round(result.solve_time_s, 3),
            "objective": spec.objective.value,
            "objective_value": _number(result.objective),
            "starts": [
                {
                    "name": start.name,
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
        document["schedule_record"] = {
            "verified_speeds": len(schedule.verdicts),
            "passed": schedule.passed,
            "added_breakpoints_kmh": [float(speed) for speed in schedule.added_kmh],
            "anchored_breakpoints_kmh": [float(speed) for speed in schedule.anchored_kmh],
            "worst_lateral_peak_mm": _number(max(v.lateral_peak_mm for v in schedule.verdicts)),
            "smallest_margin": _number(min(v.worst_margin for v in schedule.verdicts)),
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


def diagnosis_markdown(spec: Spec, result: TuneResult) -> str:
    """Which spec fails where and by how much, for the least-violating gains."""
    lines = [
        f"# {spec.name}: specs not met",
        "",
        "Least-violating gains: " + ", ".join(f"{k} = {v:.6g}" for k, v in result.gains.items()),
        "",
        "| speed km/h | radius m | spec | margin |",
        "|---:|---:|---|---:|",
    ]
    for point in result.evaluation.points:
        for name, margin in spec_margins(spec, point).items():
            if margin < 0:
                lines.append(f"| {point.speed_kmh:g} | {point.radius_m:g} | {name} | {100 * margin:.2f} % |")
    lines += ["", "Highest speed at which every spec can be met, per curve:", ""]
    for radius, found in result.highest_speeds_kmh.items():
        lines.append(f"- R = {radius:g} m: " + ("none found" if found is None else f"{found[0]:g} km/h"))
    return "\n".join(lines) + "\n"


def schedule_diagnosis_markdown(spec: Spec, schedule: Schedule) -> str:
    """Where the schedule's dense verification fails: speed, specs, smallest margin."""
    lines = [
        f"# {spec.name}: gain schedule does not meet its specs",
        "",
        f"The grid's gains meet every spec; the schedule, verified at {len(schedule.verdicts)} speeds, does not.",
        "",
        "| speed km/h | breakpoint | failing specs | smallest margin |",
        "|---:|---|---|---:|",
    ]
    for verdict in schedule.verdicts:
        if not verdict.passed:
            lines.append(
                f"| {verdict.speed_kmh:g} | {'yes' if verdict.breakpoint else 'no'} | {', '.join(verdict.failing)} "
                f"| {100 * verdict.worst_margin:.2f} % ({verdict.worst_spec}) |"
            )
    return "\n".join(lines) + "\n"


def schedule_verification_csv(schedule: Schedule) -> str:
    """The dense verification of the schedule: one row per speed checked."""
    lines = ["speed_kmh,breakpoint,lateral_peak_mm,smallest_margin,smallest_margin_spec,failing,pass"]
    for verdict in schedule.verdicts:
        lines.append(
            f"{verdict.speed_kmh:.6g},{int(verdict.breakpoint)},{verdict.lateral_peak_mm:.6g},"
            f"{verdict.worst_margin:.6g},{verdict.worst_spec},{' '.join(verdict.failing)},{int(verdict.passed)}"
        )
    return "\n".join(lines) + "\n"

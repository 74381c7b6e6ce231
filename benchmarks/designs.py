"""Three designs of specs/t2000.yaml side by side: the paper's gains (eq. 20),
the nominal design (the schedule tuned on the nominal plant, ``robustness.tune:
nominal``) and the robust one (the default, ``worst_case``). For each: the worst
lateral peak on the nominal plant at every verified speed, the worst Ms and the worst
lateral peak over the robustness box (the box search of tuner.design.robust, judged by the
figures code), and the tuning time.

    PYTHONPATH=. python benchmarks/designs.py
"""

from __future__ import annotations

import time
from pathlib import Path

from tuner.design.pipeline import tune
from tuner.design.robust import worst_case
from tuner.design.schedule import verify_schedule
from tuner.model.scenarios import between_speeds
from tuner.spec.schema import load_spec

SPEC = Path(__file__).resolve().parents[1] / "specs" / "t2000.yaml"


def figures(spec, rows):
    speeds = between_speeds([row["speed_kmh"] for row in rows], 2) if len(rows) > 1 else [6.0, 12.0, 18.0]
    nominal = max(v.lateral_peak_mm for v in verify_schedule(spec, rows, per_interval=10))
    points = [("max_sensitivity", s, None) for s in speeds]
    points += [("lateral_peak", s, c.radius_m) for s in speeds for c in spec.track.curves]
    worst = worst_case(spec, rows, points)
    by_spec = {w.spec: w for w in worst}
    return nominal, by_spec["max_sensitivity"], by_spec["lateral_peak"]


def main() -> None:
    spec = load_spec(SPEC)
    rows = [{"speed_kmh": 18.0, **spec.controller.gains}]
    designs = [("paper's gains (eq. 20)", rows, 0.0)]
    nominal_spec = spec.model_copy(update={"robustness": spec.robustness.model_copy(update={"tune": "nominal"})})
    for name, variant in (("nominal design", nominal_spec), ("robust design", spec)):
        clock = time.perf_counter()
        result = tune(variant)
        designs.append((name, result.schedule.rows, time.perf_counter() - clock))
    print("| design | nominal lateral peak mm | worst-case Ms over the box | worst-case lateral peak mm | tune s |")
    print("|---|---:|---:|---:|---:|")
    for name, rows, seconds in designs:
        nominal, ms, lateral = figures(spec, rows)
        print(
            f"| {name} | {nominal:.3f} | {ms.value:.3f} ({ms.model.label()}, {ms.speed_kmh:g} km/h) | "
            f"{lateral.value:.3f} ({lateral.model.label()}, {lateral.speed_kmh:g} km/h) | {seconds:.1f} |"
        )


if __name__ == "__main__":
    main()

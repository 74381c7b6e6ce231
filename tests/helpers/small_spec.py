"""A small, fast variant of specs/t2000.yaml for tests that tune many times.

One speed (12 km/h, the middle of the paper's grid), one curve (R = 50 m, 20 deg, the
middle of the paper's three, docs/figures.md), a short run, one start (the convex design;
a test about several starts asks for them), no schedule and no robustness section: every
structure, topology and discretisation tunes in about a second. The vehicle, actuator and
limits are the default spec's.
"""

from __future__ import annotations

import copy
from pathlib import Path

import yaml

__all__ = ["LINEAR_DESIGN", "TUNED_GAINS", "noisy_spec_data", "small_spec_data", "write_small_spec"]

# `tuner tune` of this spec (F-PII series, backward Euler) on the session-7 design core, to
# 9 digits: it meets every spec with the margin specs.min_margin_pct asks (+0.506%, the
# overshoot), and `tuner check` passes it
TUNED_GAINS = {"kp1": 3.62235715, "ki1": 1.61481879, "kp2": 0.487845097, "ki2": 17.6290867, "tau_f_s": 5.59063521}

_SMALL = {
    "name": "small",
    "vehicle": {"wheelbase_m": 6.5, "sensor_offset_m": 0.36, "lever_m": 0.78},  # section 4 of the paper
    "actuator": {"time_constant_s": 0.023, "stroke_limit_mm": 150, "stroke_rate_limit_mm_s": 250},  # t2000.yaml
    "controller": {
        "structure": "F-PII",
        "topology": "series",
        "sample_time_s": 0.01,
        "delay_samples": 1,
        "discretization": "backward_euler",
    },
    "track": {"curves": [{"radius_m": 50, "angle_deg": 20}], "lead_s": 0.3, "settle_s": 2.0},
    "operating": {"speeds_kmh": [12]},
    "specs": {
        "lateral_peak_mm": 8.0,
        "overshoot_pct": 20,
        "max_sensitivity": 1.8,
        "max_noise_gain": 20,
        # the window as first crossings of each |T| (the earlier figures, and the paper's
        # letter): read as separation, one gain set at 12 km/h with these limits is not
        # found within it, and the tests here are about everything else
        "bandwidth_definition": "first_crossing",
        "step_duration_s": 3.0,
        # as specs/t2000.yaml: the shortest feed-forward filter the bounds allow is where
        # both designs go, and the tests here are not about that bound
        "allow_gains_on_bounds": ["tau_f_s"],
    },
    # one start: with two, the second (a random draw) took 292 of the tune's 396 IPOPT
    # iterations and ended worse (0.613 mm against the convex start's 0.459 mm)
    "solver": {"starts": 1, "workers": 1, "bound_restarts": False},
}


def small_spec_data(
    structure: str = "F-PII", topology: str = "series", discretization: str = "backward_euler", **solver: object
) -> dict:
    """The small spec as a dict, with the controller and solver options given."""
    data = copy.deepcopy(_SMALL)
    data["specs"]["bandwidth_ratio"] = [2.5, 10]  # the cascade's window; one loop has none (below)
    data["controller"].update(structure=structure, topology=topology, discretization=discretization)
    data["solver"].update(solver)
    if structure == "F-PI" or topology == "series":
        del data["specs"]["bandwidth_ratio"]  # one loop: no inner/outer ratio
    return data


def write_small_spec(path: Path, data: dict | None = None, **options: object) -> Path:
    """Write the small spec (or ``data``) as YAML to ``path``; returns ``path``."""
    path.write_text(yaml.safe_dump(data if data is not None else small_spec_data(**options), sort_keys=False))
    return path


# the gains of `tuner tune` of the noisy spec below on a design without the harsh rows
# (its NLP held the clean runs only): met there, and the gate's harsh model cut its
# command every period (stroke_rate -136% at 14 km/h)
LINEAR_DESIGN = {"kp1": 5.22281, "ki1": 1.24648, "kp2": 0.61021, "ki2": 26.715, "tau_f_s": 2.06947}


def noisy_spec_data() -> dict:
    """The small spec at Ts = 5 ms with 0.2 mm of sensor noise, a 350 mm/s rate
    limit and a tau box of +-10%: the rate limit is 1.75 mm a period, and the noise moves
    an aggressive command by more than that."""
    data = small_spec_data()
    data["name"] = "noisy"
    data["controller"]["sample_time_s"] = 0.005
    data["actuator"]["stroke_rate_limit_mm_s"] = 350
    data["operating"]["speeds_kmh"] = [10, 14]
    data["robustness"] = {
        "tau_scale": [0.9, 1.1],
        "speed_scale": [1.0, 1.0],
        "sensor_noise_mm": 0.2,
        "samples": 4,
        "gated_specs": ["stable", "lateral_peak", "stroke", "max_sensitivity", "noise_gain"],
    }
    return data

"""Generate specs/route_example.csv: a made-up tram line of 100 curves from stated rules.

Run from the repository root: ``python scripts/make_route_example.py`` (it writes
specs/route_example.csv; the same seed gives the same file). Each rule and where it
comes from:

- Radius: log-uniform over 18..129 m, rounded to whole metres. 18 m is the sharper
  curve of the paper's Fig. 5 (b); 129 m the widest radius of its study (abstract,
  "small radius curves (20..129 m)", and section 4's R = 129 m). Log-uniform because
  the figures scale with 1/R (the paper's eqs. 4-6), so each decade counts alike.
- Side: left or right with probability 1/2, written as the radius' sign (the route
  format allows it and ignores it).
- Deflection angle: the power law through Fig. 5's two measured curves, 37 deg at
  R = 18 m and 11 deg at R = 79 m: angle = 37 deg * (R / 18 m)^-k with
  k = ln(37/11) / ln(79/18) = 0.82; times a log-uniform scatter factor in
  [1/1.5, 1.5] (an assumption: real lines vary); clipped to 5..90 deg and rounded
  to 0.5 deg.
- Speed limit: v = sqrt(a_lat R) with a_lat = 1.0 m/s^2 of uncompensated lateral
  acceleration. The paper's track has no cant ("laid out horizontally", section 2),
  so all of it is felt; 1.0 m/s^2 is a comfort figure we assume, not the paper's.
  Rounded down to whole km/h and capped at 18 km/h, the paper's highest test speed
  (section 4) and the top of the spec's grid.
- Transition (each clothoid): the length over which the lateral acceleration
  v^2 / R builds up at a lateral jerk of j = 0.5 m/s^3 at the curve's speed limit,
  Lc = v^3 / (j R), rounded up to whole metres (our assumed comfort jerk; the paper
  has no transitions). Capped so that both clothoids turn at most 60% of the
  deflection (Lc <= 0.6 alpha R), which keeps a circular arc in every curve.
- Name: C001, C002, ... in the order drawn.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

SEED = 13  # the seed of the committed specs/route_example.csv
CURVES = 100
RADIUS_RANGE_M = (18.0, 129.0)  # Fig. 5 (b) and the abstract / section 4
FIG5_ANGLES = ((18.0, 37.0), (79.0, 11.0))  # (R m, alpha deg), Fig. 5 (b) and (a)
ANGLE_SCATTER = 1.5
ANGLE_RANGE_DEG = (5.0, 90.0)
LATERAL_ACCELERATION_M_S2 = 1.0
SPEED_CAP_KMH = 18.0  # section 4
LATERAL_JERK_M_S3 = 0.5
TRANSITION_SHARE = 0.6  # of the deflection, both clothoids together

OUTPUT = Path(__file__).resolve().parents[1] / "specs" / "route_example.csv"


def curves(seed: int = SEED) -> list[dict[str, object]]:
    """The rows of the example route, drawn by the rules of the module docstring."""
    rng = np.random.default_rng(seed)
    (r_sharp, a_sharp), (r_wide, a_wide) = FIG5_ANGLES
    exponent = math.log(a_sharp / a_wide) / math.log(r_wide / r_sharp)
    rows = []
    for index in range(CURVES):
        low, high = (math.log(value) for value in RADIUS_RANGE_M)
        radius = float(round(math.exp(rng.uniform(low, high))))
        side = 1 if rng.uniform() < 0.5 else -1
        scatter = math.exp(rng.uniform(-math.log(ANGLE_SCATTER), math.log(ANGLE_SCATTER)))
        angle = a_sharp * (radius / r_sharp) ** -exponent * scatter
        angle = round(2 * min(max(angle, ANGLE_RANGE_DEG[0]), ANGLE_RANGE_DEG[1])) / 2
        limit = min(math.floor(3.6 * math.sqrt(LATERAL_ACCELERATION_M_S2 * radius)), SPEED_CAP_KMH)
        speed = limit / 3.6
        transition = math.ceil(speed**3 / (LATERAL_JERK_M_S3 * radius))
        transition = min(transition, math.floor(TRANSITION_SHARE * math.radians(angle) * radius))
        rows.append(
            {
                "name": f"C{index + 1:03d}",
                "radius_m": side * radius,
                "angle_deg": angle,
                "transition_m": transition,
                "speed_limit_kmh": limit,
            }
        )
    return rows


def main() -> None:
    """Write specs/route_example.csv."""
    lines = [
        "# Example tram line: 100 curves drawn by scripts/make_route_example.py (seed 13);",
        "# the rules and their sources are in that script's docstring. Negative radius: a left curve.",
        "name,radius_m,angle_deg,transition_m,speed_limit_kmh",
    ]
    for row in curves():
        lines.append(
            f"{row['name']},{row['radius_m']:g},{row['angle_deg']:g},{row['transition_m']:g},{row['speed_limit_kmh']:g}"
        )
    OUTPUT.write_text("\n".join(lines) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()

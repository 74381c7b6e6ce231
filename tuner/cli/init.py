"""``tuner init [PATH] [--force]``: write a commented template spec to start a tram's from.

The template holds every key the tool requires and the main optional ones, each with
its unit and a comment, set to the paper's test tram: the geometry, speeds, radii and
the lateral allowance and target the paper gives in its section 4 (it gathers them in
the text of that section, not in a table), its eq. 20 gains, and the actuator time
constant fitted to it (docs/figures.md). The written file loads as it is, and
``tuner analyze PATH`` runs on it (the paper's gains on the paper's grid).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from tuner.core.atomic import write_atomic
from tuner.core.errors import OutputError
from tuner.core.reader import clean

__all__ = ["DEFAULT_PATH", "template", "run_init"]

DEFAULT_PATH = Path("tram.yaml")
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")  # tuner.spec.schema.Spec.name

_TEMPLATE = """\
# A tuner spec: the tram, its steering actuator and controller, the curves it drives,
# the speeds and the limits the tuned controller must hold. Units are in the key names.
# Every value below is the paper's test tram ("A Feed-forward Featured Cascade PI
# Control Strategy for Tram Active Steering", section 4) unless a comment says
# otherwise: replace them with your tram's. `tuner analyze {path}` gives the figures of
# controller.gains; `tuner tune {path}` tunes them. Every key: docs/spec.md.
name: {name}                   # results go to results/<name>/
vehicle:                          # required
  wheelbase_m: 6.5                # P, pivot to pivot (m), section 4
  sensor_offset_m: 0.36           # D, wheel axis to the lateral sensor (m), section 4
  lever_m: 0.78                   # L, actuator lever (m), section 4
  gauge_m: 1.0                    # track gauge (m); only the nonlinear sensor (eq. 1) uses it
actuator:                         # required
  time_constant_s: 0.023          # tau of eq. 7 (s): not in the paper, fitted (docs/figures.md)
  stroke_limit_mm: 150            # optional: the stroke limit (mm), checked as a spec
  stroke_rate_limit_mm_s: 300     # optional: the stroke rate limit (mm/s), checked as a spec
controller:                       # required
  structure: F-PII                # PII, F-PI or F-PII (section 4)
  topology: cascade               # cascade: the inner loop closes on the wheelset angle
  #                               # (the paper's Fig. 7; the tram measures it); or series, u = C2(C1(e))
  sample_time_s: 0.01             # Ts, the controller period (s)
  delay_samples: 1                # computational delay (periods)
  discretization: backward_euler  # of the PI blocks and the feed-forward filter
  # the gains `tuner analyze` evaluates and a start of `tuner tune`: eq. 20,
  # C1 = 0.38 + 1/(6.3 s), C2 = 0.5 + 7/s, and tau_f = 3 s as in the experiment
  gains: {{kp1: 0.38, ki1: 0.15873, kp2: 0.5, ki2: 7.0, tau_f_s: 3.0}}
track:                            # required: curves (or route_file, a whole line's CSV)
  curves:                         # the paper's three radii (m), section 4; deflection (deg), Fig. 5
    - {{radius_m: 20, angle_deg: 37}}
    - {{radius_m: 50, angle_deg: 20}}
    - {{radius_m: 129, angle_deg: 11}}
  transition_m: 0                 # clothoid length each side (m)
  lead_s: 1.0                     # straight driven before the curve (s)
  settle_s: 8.0                   # driven after the curve (s)
operating:                        # required
  speeds_kmh: [6, 12, 18]         # the grid's speeds (km/h), section 4
  # schedule_step_kmh: 2          # optional: tune a gain schedule, breakpoints this far apart (km/h)
specs:                            # required
  lateral_peak_mm: 8.0            # the lateral allowance (mm), section 4
  lateral_target_mm: 5.5          # optional: the design target (mm), section 4; reported, not gating
  max_sensitivity: 1.8            # optional: Ms at the plant input (default 2)
  overshoot_pct: 20               # optional: overshoot of the step response (%)
  max_noise_gain: 20              # optional: peak of |C S|, stroke per unit of sensor noise
  # bandwidth_ratio: [5, 10]      # optional: inner / outer bandwidth window, section 4; without
  #                               # it a cascade is held to >= 5 (`off` turns that off). One gain
  #                               # set cannot hold [5, 10] from 6 to 18 km/h: tune a schedule for it
  # bandwidth_definition: first_crossing  # the paper's reading of the outer bandwidth
  # the feed-forward filter sits outside the feedback loop: a faster one only anticipates
  # the curve better, so the tune takes the shortest tau_f the bounds allow, a design
  # limit rather than an edge of the search (specs/t2000.yaml says the same)
  allow_gains_on_bounds: [tau_f_s]
objective: lateral_peak           # what `tuner tune` minimises; the specs are its constraints
solver:                           # optional
  starts: 2                       # IPOPT runs from different starts
  time_limit_s: 300               # wall-clock budget of a tune (s); --time-limit overrides it
# robustness:                     # optional: hold the gated specs over perturbed plants
#   tau_scale: [0.7, 1.3]         # actuator tau x0.7..1.3
#   speed_scale: [0.9, 1.1]       # true speed over the scheduled one
"""


def _name(path: Path) -> str:
    """The spec's name: the file's stem when it is a valid name, else ``tram``."""
    return path.stem if _NAME.fullmatch(path.stem) else "tram"


def template(path: Path) -> str:
    """The template spec written to ``path`` (its ``name`` is the file's stem)."""
    return _TEMPLATE.format(name=_name(path), path=clean(str(path), 200))


def run_init(path: Path | None, *, force: bool = False) -> int:
    """``tuner init [PATH] [--force]``: write the template to ``PATH`` (default
    :data:`DEFAULT_PATH`) atomically; 0 written.

    Raises
    ------
    OutputError
        ``PATH`` exists and ``force`` is not given, is a directory, or cannot be
        written (the CLI exits with 2; nothing is written).
    """
    path = Path(path) if path is not None else DEFAULT_PATH
    shown = clean(str(path), 200)
    if os.path.isdir(path):
        raise OutputError(f"{shown}: is a directory; give the spec file's path")
    if os.path.lexists(path) and not force:
        raise OutputError(f"{shown}: exists; pass --force to replace it")
    write_atomic(path, template(path))
    print(f"wrote {shown}: edit it for your tram, then: tuner analyze {shown}")
    return 0

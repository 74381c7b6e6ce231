# A tuner spec: the tram, its steering actuator and controller, the curves it drives,
# the speeds and the limits the tuned controller must hold. Units are in the key names.
# Every value below is the paper's test tram ("A Feed-forward Featured Cascade PI
# Control Strategy for Tram Active Steering", section 4) unless a comment says
# otherwise: replace them with your tram's. `tuner analyze tmpl.yaml` gives the figures of
# controller.gains; `tuner tune tmpl.yaml` tunes them. Every key: README.md, "The spec file".
name: fpii                   # results go to results/<name>/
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
  topology: series                # series, u = C2(C1(e)), or cascade
  sample_time_s: 0.01             # Ts, the controller period (s)
  delay_samples: 1                # computational delay (periods)
  discretization: backward_euler  # of the PI blocks and the feed-forward filter
  # the gains `tuner analyze` evaluates and a start of `tuner tune`: eq. 20,
  # C1 = 0.38 + 1/(6.3 s), C2 = 0.5 + 7/s, and tau_f = 3 s as in the experiment
  gains: {kp1: 0.38, ki1: 0.15873, kp2: 0.5, ki2: 7.0, tau_f_s: 3.0}
track:                            # required: curves (or route_file, a whole line's CSV)
  curves:                         # the paper's three radii (m), section 4; deflection (deg), Fig. 5
    - {radius_m: 25, angle_deg: 37}
    - {radius_m: 60, angle_deg: 20}
    - {radius_m: 150, angle_deg: 11}
  transition_m: 0                 # clothoid length each side (m)
  lead_s: 1.0                     # straight driven before the curve (s)
  settle_s: 8.0                   # driven after the curve (s)
operating:                        # required
  speeds_kmh: [8, 14, 20]         # the grid's speeds (km/h), section 4
  # schedule_step_kmh: 2          # optional: tune a gain schedule, breakpoints this far apart (km/h)
specs:                            # required
  lateral_peak_mm: 8.0            # the lateral allowance (mm), section 4
  lateral_target_mm: 5.5          # optional: the design target (mm), section 4; reported, not gating
  max_sensitivity: 1.8            # optional: Ms at the plant input (default 2)
  overshoot_pct: 20               # optional: overshoot of the step response (%)
  max_noise_gain: 20              # optional: peak of |C S|, stroke per unit of sensor noise
  # bandwidth_ratio: [5, 10]      # optional: inner / outer bandwidth window, section 4 (one gain
  #                               # set cannot hold it from 6 to 18 km/h: tune a schedule for it)
  # bandwidth_definition: first_crossing  # the paper's reading of the outer bandwidth
objective: lateral_peak           # what `tuner tune` minimises; the specs are its constraints
solver:                           # optional
  starts: 2                       # IPOPT runs from different starts
  time_limit_s: 300               # wall-clock budget of a tune (s); --time-limit overrides it
# robustness:                     # optional: hold the gated specs over perturbed plants
#   tau_scale: [0.7, 1.3]         # actuator tau x0.7..1.3
#   speed_scale: [0.9, 1.1]       # true speed over the scheduled one

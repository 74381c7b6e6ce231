# Benchmark: a 5-speed schedule without a box. specs/t2000.yaml with the
# speeds 6, 9, 12, 15, 18 km/h, breakpoints every 3 km/h, and no robustness (the
# nominal plant only).
# The paper's test tram: VBZ Be 4/6 "Tram 2000" with an actively steered rear wheelset.
# Source of every figure: the paper, section 4, unless a comment says otherwise (docs/figures.md).
name: bench_schedule5
vehicle:
  wheelbase_m: 6.5        # P, section 4
  sensor_offset_m: 0.36   # D, section 4
  lever_m: 0.78           # L, section 4
  gauge_m: 1.0            # Zurich's metre gauge; only the nonlinear sensor (eq. 1) uses it
actuator:
  # tau is not in the paper. Fitted to its inner bandwidth for the eq. 20 gains at
  # 6 km/h (7.36 rad/s) on the continuous loop it analyses (dead time neglected,
  # section 4). Two values give 7.36 rad/s: tau = 0.023 s and tau = 0.31 s. The slow
  # one makes the paper's own PII (eq. 15, C1*C2 in series) unstable at 6 km/h, which
  # Fig. 10 contradicts, so the fast one is taken. The outer bandwidth then is
  # 0.950 rad/s against the paper's 0.98; no tau gives 0.98 (it stays within
  # 0.949-0.971 over 0.01-0.3 s). `pytest tests/test_paper.py -k tau` redoes the fit.
  time_constant_s: 0.023
  # The paper gives no actuator limits. 150 mm keeps clear of the ~127 mm steady
  # stroke L P / (2R) at R = 20 m (docs/figures.md); 250 mm/s leaves room above the
  # ~195 mm/s L V / R that an ideal steering needs at 18 km/h on 20 m.
  stroke_limit_mm: 150
  stroke_rate_limit_mm_s: 250
controller:
  structure: F-PII
  topology: series
  sample_time_s: 0.01
  delay_samples: 1
  discretization: backward_euler
  # eq. 20: C2 = 0.5 + 7/s, C1 = 0.38 + 1/(6.3 s); tau_f = 3 s as in the experiment
  gains: {kp1: 0.38, ki1: 0.15873, kp2: 0.5, ki2: 7.0, tau_f_s: 3.0}
track:
  # Fig. 5 gives 37 deg at R = 18 m and 11 deg at R = 79 m; the paper's three radii
  # are taken with 37, 20 and 11 deg as in docs/figures.md.
  curves:
    - {radius_m: 20, angle_deg: 37}
    - {radius_m: 50, angle_deg: 20}
    - {radius_m: 129, angle_deg: 11}
  transition_m: 0
  disturbance: exact
  lead_s: 1.0       # straight driven before the front pivot reaches the curve
  settle_s: 8.0     # driven after the rear pivot leaves it
operating:
  speeds_kmh: [6, 9, 12, 15, 18]
  schedule_step_kmh: 3
specs:
  lateral_peak_mm: 8.0      # lateral allowance, section 4
  lateral_target_mm: 5.5    # design target, section 4
  # series closes one loop (C1 C2 G2 G1), so there is no inner / outer bandwidth ratio to
  # hold (docs/figures.md); its one loop's bandwidth is read as the first crossing
  bandwidth_definition: first_crossing
  overshoot_pct: 20
  max_sensitivity: 1.8
  max_noise_gain: 20
  # The feed-forward's filter may end on its lower bound (as in specs/t2000.yaml): it sits
  # outside the feedback loop, so its bound is a design limit, not an edge of the search.
  allow_gains_on_bounds: [tau_f_s]
bounds:
  kp1: [0.001, 1000]
  ki1: [0.001, 1000]
  kp2: [0.001, 1000]
  ki2: [0.001, 1000]
  tau_f_s: [0.05, 10]
objective: lateral_peak

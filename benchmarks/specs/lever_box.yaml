# Benchmark: a box over the lever scale, 16 corners. specs/t2000.yaml
# (schedule and box) with the plant's lever L x0.95-1.05 and sensor offset D
# x0.9-1.1 added to its tau and speed scales: every scale a non-degenerate interval.
# The paper's test tram: VBZ Be 4/6 "Tram 2000" with an actively steered rear wheelset.
# Source of every figure: the paper, section 4, unless a comment says otherwise (docs/figures.md).
name: bench_lever_box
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
  speeds_kmh: [6, 12, 18]
  schedule_step_kmh: 2
specs:
  lateral_peak_mm: 8.0      # lateral allowance, section 4
  lateral_target_mm: 5.5    # design target, section 4
  # series closes one loop (C1 C2 G2 G1), so there is no inner / outer bandwidth ratio to
  # hold (docs/figures.md); its one loop's bandwidth is read as the first crossing
  bandwidth_definition: first_crossing
  overshoot_pct: 20
  max_sensitivity: 1.8
  max_noise_gain: 20
bounds:
  kp1: [0.001, 1000]
  ki1: [0.001, 1000]
  kp2: [0.001, 1000]
  ki2: [0.001, 1000]
  tau_f_s: [0.05, 10]
objective: lateral_peak
robustness:
  # tau is fitted, not measured (see actuator above): +-30%; the on-board speed is
  # known to +-10%. The gated specs hold over this whole box (tune: worst_case).
  tau_scale: [0.7, 1.3]
  speed_scale: [0.9, 1.1]
  lever_scale: [0.95, 1.05]
  sensor_offset_scale: [0.9, 1.1]
  # Held over the whole box: stability, the allowance, the stroke, Ms and the noise
  # gain. The stroke rate is not: 10% above the scheduled 18 km/h on R = 20 m the ideal
  # steering alone needs L V / R = 214 mm/s and every tuned loop found needs more than
  # the 250 mm/s limit (291 mm/s at tau x0.7, speed x1.1), so there the actuator runs
  # at its rate limit; the check's harsh model simulates that saturation.
  gated_specs: [stable, lateral_peak, stroke, max_sensitivity, noise_gain]
  sensor_noise_mm: 0.2

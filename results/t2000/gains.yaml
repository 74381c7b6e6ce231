gains:
  kp1: 1.3412436858364158
  ki1: 2.4716327438050376
  kp2: 0.2537833766023674
  ki2: 18.926297400409656
  tau_f_s: 0.05000000000000001
spec_sha256: a1c614261869de98c50a71415e495bb03977eba53be550ee5c5a6aa5f5d7762a
spec_name: t2000
spec_path: specs/t2000.yaml
tool_version: 0.1.0
software:
  python: 3.11.7
  casadi: 3.8.2
  numpy: 2.4.6
  scipy: 1.17.1
  cvxpy: 1.9.3
  clarabel: 0.11.1
  control: 0.10.2
structure: F-PII
topology: cascade
verdict: met
verdict_reasons: []
controller:
  structure: F-PII
  topology: cascade
  sample_time_s: 0.01
  delay_samples: 1
  discretization: backward_euler
  feedforward: two_degree_of_freedom
  tau_ff_s: 0.023
  lever_ff_m: 0.78
  stroke_limit_mm: 150.0
  stroke_rate_limit_mm_s: 300.0
solver:
  name: ipopt (casadi)
  status: converged
  verified: true
  time_limit_s: 300.0
  stopped_before: null
  iterations: 506
  objective: lateral_peak
  objective_value: 4.784340285550207
  starts:
  - name: 18 km/h alone from convex
    breakpoints: 1
    passed: true
    objective_value: 4.784338626904379
    ipopt_status: Solve_Succeeded
    iterations: 142
  - name: 16 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 3.829063823179442
    ipopt_status: Solve_Succeeded
    iterations: 78
  - name: 14 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 2.991814207094086
    ipopt_status: Solve_Succeeded
    iterations: 20
  - name: 12 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 2.263407829479782
    ipopt_status: Solve_Succeeded
    iterations: 22
  - name: 10 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 1.6412206692171696
    ipopt_status: Solve_Succeeded
    iterations: 81
  - name: 8 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 1.1219890163958843
    ipopt_status: Solve_Succeeded
    iterations: 53
  - name: 6 km/h alone from convex
    breakpoints: 1
    passed: true
    objective_value: 0.7021675315039169
    ipopt_status: Solve_Succeeded
    iterations: 93
  - name: breakpoints
    breakpoints: 7
    passed: true
    objective_value: 4.784340285550207
    ipopt_status: Solved_To_Acceptable_Level
    iterations: 17
schedule:
- speed_kmh: 6.0
  kp1: 3.103391628359917
  ki1: 1.8327076923695493
  kp2: 0.16193679582036463
  ki2: 13.680474006614753
  tau_f_s: 0.05006112841674069
- speed_kmh: 8.0
  kp1: 2.591913071910815
  ki1: 1.9990042919975668
  kp2: 0.1803316536914512
  ki2: 14.816047291687685
  tau_f_s: 0.05004377134431193
- speed_kmh: 10.0
  kp1: 2.1938416633665714
  ki1: 2.148195835015891
  kp2: 0.1985795145850122
  ki2: 15.85711240824162
  tau_f_s: 0.05008297439683668
- speed_kmh: 12.0
  kp1: 1.8904152577396764
  ki1: 2.2636934123061088
  kp2: 0.21533357224755276
  ki2: 16.74815291487035
  tau_f_s: 0.05006900262667386
- speed_kmh: 14.0
  kp1: 1.6553406011526641
  ki1: 2.3476148766436955
  kp2: 0.23016666680256354
  ki2: 17.525647611383224
  tau_f_s: 0.05007240361542311
- speed_kmh: 16.0
  kp1: 1.4764791578676792
  ki1: 2.413794330972078
  kp2: 0.24269178879594516
  ki2: 18.26328238206999
  tau_f_s: 0.050040756814938664
- speed_kmh: 18.0
  kp1: 1.3412436858364158
  ki1: 2.4716327438050376
  kp2: 0.2537833766023674
  ki2: 18.926297400409656
  tau_f_s: 0.05000000000000001
schedule_record:
  design_speeds_between_breakpoints: 4
  verified_speeds: 67
  verified_plant_models: 17
  passed: true
  added_breakpoints_kmh: []
  worst_lateral_peak_mm: 4.784340285550207
  smallest_margin: 0.00599557662713542
at_bounds:
- speed_kmh: 6.0
  gain: tau_f_s
  bound: lower
  value: 0.05006112842
  limit: 0.05
- speed_kmh: 8.0
  gain: tau_f_s
  bound: lower
  value: 0.05004377134
  limit: 0.05
- speed_kmh: 10.0
  gain: tau_f_s
  bound: lower
  value: 0.0500829744
  limit: 0.05
- speed_kmh: 12.0
  gain: tau_f_s
  bound: lower
  value: 0.05006900263
  limit: 0.05
- speed_kmh: 14.0
  gain: tau_f_s
  bound: lower
  value: 0.05007240362
  limit: 0.05
- speed_kmh: 16.0
  gain: tau_f_s
  bound: lower
  value: 0.05004075681
  limit: 0.05
- speed_kmh: 18.0
  gain: tau_f_s
  bound: lower
  value: 0.05
  limit: 0.05
trust:
  min_margin_pct: 0.5
  smallest_margin_pct: 0.5995576627135419
  smallest_margin_spec: max_sensitivity
  smallest_margin_at: 18 km/h, tau x0.7, speed x1.1, beta x0.98
  allow_gains_on_bounds:
  - tau_f_s
  concerns: []
robustness:
  held: true
  largest_held_fraction: null
  rounds: 1
  models:
  - tau_scale: 0.7
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 0.98
    beta_delay_s: 0.0
  - tau_scale: 0.7
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 0.98
    beta_delay_s: 0.01
  - tau_scale: 0.7
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.0
  - tau_scale: 0.7
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.01
  - tau_scale: 0.7
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 0.98
    beta_delay_s: 0.0
  - tau_scale: 0.7
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 0.98
    beta_delay_s: 0.01
  - tau_scale: 0.7
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.0
  - tau_scale: 0.7
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.01
  - tau_scale: 1.3
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 0.98
    beta_delay_s: 0.0
  - tau_scale: 1.3
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 0.98
    beta_delay_s: 0.01
  - tau_scale: 1.3
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.0
  - tau_scale: 1.3
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.01
  - tau_scale: 1.3
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 0.98
    beta_delay_s: 0.0
  - tau_scale: 1.3
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 0.98
    beta_delay_s: 0.01
  - tau_scale: 1.3
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.0
  - tau_scale: 1.3
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.01
  worst:
  - spec: max_sensitivity
    speed_kmh: 18.0
    radius_m: null
    plant:
      tau_scale: 1.3
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
      beta_scale: 1.02
      beta_delay_s: 0.01
    value: 1.7892076589805577
    margin: 0.005995745010801319
  - spec: lateral_peak
    speed_kmh: 18.0
    radius_m: 20.0
    plant:
      tau_scale: 1.3
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
      beta_scale: 0.98
      beta_delay_s: 0.01
    value: 7.7131494424146805
    margin: 0.03585631969816494
  - spec: stroke
    speed_kmh: 18.0
    radius_m: 20.0
    plant:
      tau_scale: 1.3
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
      beta_scale: 1.02
      beta_delay_s: 0.01
    value: 138.63868223859106
    margin: 0.07574211840939293
  - spec: noise_gain
    speed_kmh: 6.0
    radius_m: null
    plant:
      tau_scale: 1.3
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
      beta_scale: 1.02
      beta_delay_s: 0.01
    value: 2.2178237902720777
    margin: 0.8891088104863961
gate_models:
  passed: true
  models:
  - harsh
  - perturbed (tau x0.7, speed x0.9, beta x0.98)
  - perturbed (tau x0.7, speed x0.9, beta x0.98, beta delay 10 ms)
  - perturbed (tau x0.7, speed x0.9, beta x1.02)
  - perturbed (tau x0.7, speed x0.9, beta x1.02, beta delay 10 ms)
  - perturbed (tau x0.7, speed x1.1, beta x0.98)
  - perturbed (tau x0.7, speed x1.1, beta x0.98, beta delay 10 ms)
  - perturbed (tau x0.7, speed x1.1, beta x1.02)
  - perturbed (tau x0.7, speed x1.1, beta x1.02, beta delay 10 ms)
  - perturbed (tau x1.3, speed x0.9, beta x0.98)
  - perturbed (tau x1.3, speed x0.9, beta x0.98, beta delay 10 ms)
  - perturbed (tau x1.3, speed x0.9, beta x1.02)
  - perturbed (tau x1.3, speed x0.9, beta x1.02, beta delay 10 ms)
  - perturbed (tau x1.3, speed x1.1, beta x0.98)
  - perturbed (tau x1.3, speed x1.1, beta x0.98, beta delay 10 ms)
  - perturbed (tau x1.3, speed x1.1, beta x1.02)
  - perturbed (tau x1.3, speed x1.1, beta x1.02, beta delay 10 ms)
  speeds: 67
  points: 3417
  smallest_margin_pct: 0.5995576627135419
  smallest_margin_spec: max_sensitivity
  smallest_margin_at: 18 km/h on R = 129 m, perturbed (tau x0.7, speed x1.1, beta
    x0.98)
  failures: []
stability:
  decays_within_limit: true
  largest_spectral_radius: 0.993239885440601
  smallest_margin: 0.006760114559398955
  slowest_decay_s: 1.4742592196824893
  slowest_decay_limit_s: 20.0
  at_speed_kmh: 6.0
  at_scales:
    tau_scale: 0.7
    sensor_offset_scale: 1.0
    lever_scale: 1.0
    speed_scale: 1.1
  warning: null

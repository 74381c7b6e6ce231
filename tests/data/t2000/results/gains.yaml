gains:
  kp1: 1.3412436005123385
  ki1: 2.471632604560076
  kp2: 0.2537833907232195
  ki2: 18.92629667617834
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
  iterations: 484
  objective: lateral_peak
  objective_value: 4.784340586471779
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
    objective_value: 1.6412180689676719
    ipopt_status: Solve_Succeeded
    iterations: 82
  - name: 8 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 1.1221461150516587
    ipopt_status: Solve_Succeeded
    iterations: 58
  - name: 6 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 0.7021673410176371
    ipopt_status: Solve_Succeeded
    iterations: 48
  - name: breakpoints
    breakpoints: 7
    passed: true
    objective_value: 4.784340586471779
    ipopt_status: Solved_To_Acceptable_Level
    iterations: 34
schedule:
- speed_kmh: 6.0
  kp1: 1.6865206735477976
  ki1: 1.3425085891021717
  kp2: 0.1669745030363425
  ki2: 12.927317299778919
  tau_f_s: 0.051963778364287026
- speed_kmh: 8.0
  kp1: 1.6000211581143637
  ki1: 1.4747149736128922
  kp2: 0.179530896050451
  ki2: 13.75495009288949
  tau_f_s: 0.05150960338982318
- speed_kmh: 10.0
  kp1: 1.5279946758996072
  ki1: 1.6260047884840998
  kp2: 0.19300900842870905
  ki2: 14.63812325409014
  tau_f_s: 0.05103024393073035
- speed_kmh: 12.0
  kp1: 1.4589889488121157
  ki1: 1.789511566314754
  kp2: 0.20762341567567155
  ki2: 15.568870245270762
  tau_f_s: 0.05071068317218527
- speed_kmh: 14.0
  kp1: 1.4108590967902326
  ki1: 1.9909568002504716
  kp2: 0.22171310850355258
  ki2: 16.577583665015634
  tau_f_s: 0.05022393684503813
- speed_kmh: 16.0
  kp1: 1.3739027910242823
  ki1: 2.2148232317483894
  kp2: 0.2379948840178794
  ki2: 17.682838782789382
  tau_f_s: 0.050104408237208124
- speed_kmh: 18.0
  kp1: 1.3412436005123385
  ki1: 2.471632604560076
  kp2: 0.2537833907232195
  ki2: 18.92629667617834
  tau_f_s: 0.05000000000000001
schedule_record:
  design_speeds_between_breakpoints: 4
  verified_speeds: 67
  verified_plant_models: 17
  passed: true
  added_breakpoints_kmh: []
  worst_lateral_peak_mm: 4.784340586471779
  smallest_margin: 0.005995602788025911
at_bounds:
- speed_kmh: 6.0
  gain: tau_f_s
  bound: lower
  value: 0.05196377836
  limit: 0.05
- speed_kmh: 8.0
  gain: tau_f_s
  bound: lower
  value: 0.05150960339
  limit: 0.05
- speed_kmh: 10.0
  gain: tau_f_s
  bound: lower
  value: 0.05103024393
  limit: 0.05
- speed_kmh: 12.0
  gain: tau_f_s
  bound: lower
  value: 0.05071068317
  limit: 0.05
- speed_kmh: 14.0
  gain: tau_f_s
  bound: lower
  value: 0.05022393685
  limit: 0.05
- speed_kmh: 16.0
  gain: tau_f_s
  bound: lower
  value: 0.05010440824
  limit: 0.05
- speed_kmh: 18.0
  gain: tau_f_s
  bound: lower
  value: 0.05
  limit: 0.05
trust:
  min_margin_pct: 0.5
  smallest_margin_pct: 0.5995602788025911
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
    value: 1.7892075601678943
    margin: 0.005995799906725422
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
    value: 7.713149908226233
    margin: 0.03585626147172083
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
    value: 138.63868229050036
    margin: 0.07574211806333096
  - spec: noise_gain
    speed_kmh: 18.0
    radius_m: null
    plant:
      tau_scale: 1.3
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
      beta_scale: 1.02
      beta_delay_s: 0.01
    value: 1.430755042992088
    margin: 0.9284622478503956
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
  smallest_margin_pct: 0.5995602788025911
  smallest_margin_spec: max_sensitivity
  smallest_margin_at: 18 km/h on R = 129 m, perturbed (tau x0.7, speed x1.1, beta
    x0.98)
  failures: []
stability:
  decays_within_limit: true
  largest_spectral_radius: 0.9901963813712407
  smallest_margin: 0.009803618628759336
  slowest_decay_s: 1.0150233088590013
  slowest_decay_limit_s: 20.0
  at_speed_kmh: 6.0
  at_scales:
    tau_scale: 1.3
    sensor_offset_scale: 1.0
    lever_scale: 1.0
    speed_scale: 0.9
  warning: null

gains:
  kp1: 1.298317427298009
  ki1: 2.5181674427259826
  kp2: 0.25398891510578964
  ki2: 18.840511061679635
  tau_f_s: 0.05000000000000001
spec_sha256: c260001d5658affd4a67ab4008a07ced24beaba50a5419f63aa36c7a769b0ecf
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
  iterations: 462
  objective: lateral_peak
  objective_value: 6.995161402211854
  starts:
  - name: 18 km/h alone from convex
    breakpoints: 1
    passed: true
    objective_value: 6.995159527144237
    ipopt_status: Solve_Succeeded
    iterations: 154
  - name: 16 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 5.564360410999194
    ipopt_status: Solve_Succeeded
    iterations: 80
  - name: 14 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 4.41985869992768
    ipopt_status: Solve_Succeeded
    iterations: 36
  - name: 12 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 3.4117102873845306
    ipopt_status: Solve_Succeeded
    iterations: 19
  - name: 10 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 2.5365724996544112
    ipopt_status: Solve_Succeeded
    iterations: 59
  - name: 8 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 1.7905997274661456
    ipopt_status: Solve_Succeeded
    iterations: 63
  - name: 6 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 1.1686848624653248
    ipopt_status: Solve_Succeeded
    iterations: 26
  - name: breakpoints
    breakpoints: 7
    passed: true
    objective_value: 6.995161402211854
    ipopt_status: Solved_To_Acceptable_Level
    iterations: 25
schedule:
- speed_kmh: 6.0
  kp1: 1.489345925512645
  ki1: 1.061201264767464
  kp2: 0.20665613023066962
  ki2: 13.659577349376205
  tau_f_s: 0.05898995897187445
- speed_kmh: 8.0
  kp1: 1.457805158088543
  ki1: 1.1996017662907317
  kp2: 0.2160210700783916
  ki2: 14.297370767538366
  tau_f_s: 0.056103719985978344
- speed_kmh: 10.0
  kp1: 1.4221116003974352
  ki1: 1.356134935042622
  kp2: 0.22571892762624565
  ki2: 15.039897800773405
  tau_f_s: 0.05364990307709386
- speed_kmh: 12.0
  kp1: 1.3877612649559945
  ki1: 1.5467487188722613
  kp2: 0.23487710297557854
  ki2: 15.942822721166594
  tau_f_s: 0.05175692503565111
- speed_kmh: 14.0
  kp1: 1.3556358534946398
  ki1: 1.7904129192970502
  kp2: 0.24287081841329086
  ki2: 16.95729058526447
  tau_f_s: 0.05064941161814097
- speed_kmh: 16.0
  kp1: 1.3257148976289188
  ki1: 2.1119725925526076
  kp2: 0.24903341761667996
  ki2: 17.936301018812795
  tau_f_s: 0.05012956633522791
- speed_kmh: 18.0
  kp1: 1.298317427298009
  ki1: 2.5181674427259826
  kp2: 0.25398891510578964
  ki2: 18.840511061679635
  tau_f_s: 0.05000000000000001
schedule_record:
  design_speeds_between_breakpoints: 4
  verified_speeds: 67
  verified_plant_models: 5
  passed: true
  added_breakpoints_kmh: []
  worst_lateral_peak_mm: 6.995161402211854
  smallest_margin: 0.015009837837792861
at_bounds:
- speed_kmh: 12.0
  gain: tau_f_s
  bound: lower
  value: 0.05175692504
  limit: 0.05
- speed_kmh: 14.0
  gain: tau_f_s
  bound: lower
  value: 0.05064941162
  limit: 0.05
- speed_kmh: 16.0
  gain: tau_f_s
  bound: lower
  value: 0.05012956634
  limit: 0.05
- speed_kmh: 18.0
  gain: tau_f_s
  bound: lower
  value: 0.05
  limit: 0.05
trust:
  min_margin_pct: 1.5
  smallest_margin_pct: 1.500983783779286
  smallest_margin_spec: lateral_peak
  smallest_margin_at: 18 km/h, tau x1.3, speed x1.1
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
  - tau_scale: 0.7
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
  - tau_scale: 1.3
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
  - tau_scale: 1.3
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
  worst:
  - spec: lateral_peak
    speed_kmh: 18.0
    radius_m: 20.0
    plant:
      tau_scale: 1.3
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
    value: 7.879921297297657
    margin: 0.015009837837792861
  - spec: max_sensitivity
    speed_kmh: 18.0
    radius_m: null
    plant:
      tau_scale: 0.7
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
    value: 1.7712261121986925
    margin: 0.01598549322294862
  - spec: stroke
    speed_kmh: 18.0
    radius_m: 20.0
    plant:
      tau_scale: 1.3
      speed_scale: 1.097408727735786
      lever_scale: 1.0
      sensor_offset_scale: 1.0
    value: 139.24664119577577
    margin: 0.07168905869482822
  - spec: noise_gain
    speed_kmh: 18.0
    radius_m: null
    plant:
      tau_scale: 1.3
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
    value: 1.375530538770116
    margin: 0.9312234730614943

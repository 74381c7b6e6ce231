gains:
  kp1: 1.298317427298008
  ki1: 2.518167442725987
  kp2: 0.2539889151057899
  ki2: 18.840511061679646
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
  objective_value: 6.995161402211865
  starts:
  - name: 18 km/h alone from convex
    breakpoints: 1
    passed: true
    objective_value: 6.995159527177929
    ipopt_status: Solve_Succeeded
    iterations: 154
  - name: 16 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 5.564360410999211
    ipopt_status: Solve_Succeeded
    iterations: 80
  - name: 14 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 4.419858699927667
    ipopt_status: Solve_Succeeded
    iterations: 36
  - name: 12 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 3.411710287384541
    ipopt_status: Solve_Succeeded
    iterations: 19
  - name: 10 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 2.5365724996544055
    ipopt_status: Solve_Succeeded
    iterations: 59
  - name: 8 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 1.7905997274660728
    ipopt_status: Solve_Succeeded
    iterations: 63
  - name: 6 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 1.1686848624653188
    ipopt_status: Solve_Succeeded
    iterations: 26
  - name: breakpoints
    breakpoints: 7
    passed: true
    objective_value: 6.995161402211865
    ipopt_status: Solved_To_Acceptable_Level
    iterations: 25
schedule:
- speed_kmh: 6.0
  kp1: 1.4893459539633152
  ki1: 1.0612012801635278
  kp2: 0.2066561284759039
  ki2: 13.65957730040285
  tau_f_s: 0.05898995934297831
- speed_kmh: 8.0
  kp1: 1.4578051878278853
  ki1: 1.199601770070814
  kp2: 0.21602106885100175
  ki2: 14.297370778387721
  tau_f_s: 0.05610372015418605
- speed_kmh: 10.0
  kp1: 1.4221116234847246
  ki1: 1.3561349176813746
  kp2: 0.22571892753991998
  ki2: 15.039897841375321
  tau_f_s: 0.05364990311650345
- speed_kmh: 12.0
  kp1: 1.3877612775129566
  ki1: 1.5467486762821148
  kp2: 0.23487710403758136
  ki2: 15.94282270903981
  tau_f_s: 0.05175692513176259
- speed_kmh: 14.0
  kp1: 1.355635855826934
  ki1: 1.79041287066863
  kp2: 0.24287082014392247
  ki2: 16.95729061383069
  tau_f_s: 0.05064941160315747
- speed_kmh: 16.0
  kp1: 1.3257149026502681
  ki1: 2.1119725705393484
  kp2: 0.24903341791746914
  ki2: 17.93630099784157
  tau_f_s: 0.05012956629725573
- speed_kmh: 18.0
  kp1: 1.298317427298008
  ki1: 2.518167442725987
  kp2: 0.2539889151057899
  ki2: 18.840511061679646
  tau_f_s: 0.05000000000000001
schedule_record:
  design_speeds_between_breakpoints: 4
  verified_speeds: 67
  verified_plant_models: 5
  passed: true
  added_breakpoints_kmh: []
  worst_lateral_peak_mm: 6.995161402211865
  smallest_margin: 0.015009837837798967
at_bounds:
- speed_kmh: 12.0
  gain: tau_f_s
  bound: lower
  value: 0.05175692513
  limit: 0.05
- speed_kmh: 14.0
  gain: tau_f_s
  bound: lower
  value: 0.0506494116
  limit: 0.05
- speed_kmh: 16.0
  gain: tau_f_s
  bound: lower
  value: 0.0501295663
  limit: 0.05
- speed_kmh: 18.0
  gain: tau_f_s
  bound: lower
  value: 0.05
  limit: 0.05
trust:
  min_margin_pct: 1.5
  smallest_margin_pct: 1.5009837837798967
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
    value: 7.879921297297608
    margin: 0.015009837837798967
  - spec: max_sensitivity
    speed_kmh: 18.0
    radius_m: null
    plant:
      tau_scale: 0.7
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
    value: 1.7712261121986932
    margin: 0.01598549322294825
  - spec: stroke
    speed_kmh: 18.0
    radius_m: 20.0
    plant:
      tau_scale: 1.3
      speed_scale: 1.0974087277357858
      lever_scale: 1.0
      sensor_offset_scale: 1.0
    value: 139.24664119577585
    margin: 0.07168905869482765
  - spec: noise_gain
    speed_kmh: 18.0
    radius_m: null
    plant:
      tau_scale: 1.3
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
    value: 1.3755305387701167
    margin: 0.9312234730614941

gains:
  kp1: 15.553488745903175
  ki1: 0.7817931204315737
  kp2: 0.11566625505872417
  ki2: 3.9141901600975553
  tau_f_s: 1.2901020816077367
spec_sha256: f9f3dfdfb5eab2fd2ec3b61e33c72853c9e763fe06d44725ae0a2d69f26e130f
spec_name: short_schedule
spec_path: short2.yaml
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
topology: series
verdict: met
verdict_reasons: []
controller:
  structure: F-PII
  topology: series
  sample_time_s: 0.01
  delay_samples: 1
  discretization: backward_euler
  feedforward: two_degree_of_freedom
  tau_ff_s: 0.023
  lever_ff_m: 0.78
  stroke_limit_mm: 150.0
  stroke_rate_limit_mm_s: 250.0
solver:
  name: ipopt (casadi)
  status: converged
  verified: true
  time_limit_s: 300.0
  stopped_before: null
  iterations: 171
  objective: lateral_peak
  objective_value: 1.1355356431198171
  starts:
  - name: 14 km/h alone from convex
    breakpoints: 1
    passed: true
    objective_value: 1.1355319598705242
    ipopt_status: Solve_Succeeded
    iterations: 101
  - name: 12 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 0.9079278758394058
    ipopt_status: Solve_Succeeded
    iterations: 23
  - name: 10 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 0.7106427433008696
    ipopt_status: Solve_Succeeded
    iterations: 35
  - name: breakpoints
    breakpoints: 3
    passed: true
    objective_value: 1.1355356431198171
    ipopt_status: Solve_Succeeded
    iterations: 12
schedule:
- speed_kmh: 10.0
  kp1: 15.261375927759014
  ki1: 0.8093371290057094
  kp2: 0.10780079568649727
  ki2: 4.260856870951874
  tau_f_s: 1.8567634523256227
- speed_kmh: 12.0
  kp1: 15.40670979634455
  ki1: 0.7954481880481136
  kp2: 0.11166398000921576
  ki2: 4.0839602726495015
  tau_f_s: 1.5477395550962623
- speed_kmh: 14.0
  kp1: 15.553488745903175
  ki1: 0.7817931204315737
  kp2: 0.11566625505872417
  ki2: 3.9141901600975553
  tau_f_s: 1.2901020816077367
schedule_record:
  design_speeds_between_breakpoints: 4
  verified_speeds: 23
  verified_plant_models: 1
  passed: true
  added_breakpoints_kmh: []
  worst_lateral_peak_mm: 1.1355356431198171
  smallest_margin: 0.005009959891368432
at_bounds: []
trust:
  min_margin_pct: 0.5
  smallest_margin_pct: 0.5009959891368432
  smallest_margin_spec: slowest_decay
  smallest_margin_at: 14 km/h on R = 25 m
  allow_gains_on_bounds:
  - tau_f_s
  concerns: []

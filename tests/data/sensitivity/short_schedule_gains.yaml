gains:
  kp1: 3.5374191742659282
  ki1: 0.17780769444688824
  kp2: 0.5085667566368616
  ki2: 17.210092897055567
  tau_f_s: 1.290102081611617
spec_sha256: c05931c9b2349dc426255d43910a459c67629938e903ed0bac637bcaac90b583
spec_name: short_schedule
spec_path: short.yaml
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
  iterations: 321
  objective: lateral_peak
  objective_value: 1.1355356431121162
  starts:
  - name: 14 km/h alone from convex
    breakpoints: 1
    passed: true
    objective_value: 1.135532252794489
    ipopt_status: Solve_Succeeded
    iterations: 258
  - name: 12 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 0.9079279362166016
    ipopt_status: Solve_Succeeded
    iterations: 22
  - name: 10 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 0.710642743269204
    ipopt_status: Solve_Succeeded
    iterations: 27
  - name: breakpoints
    breakpoints: 3
    passed: true
    objective_value: 1.1355356431121162
    ipopt_status: Solve_Succeeded
    iterations: 14
schedule:
- speed_kmh: 10.0
  kp1: 3.5096986472595053
  ki1: 0.18571812851891673
  kp2: 0.46349933189242243
  ki2: 19.190168112280137
  tau_f_s: 1.8636449147610974
- speed_kmh: 12.0
  kp1: 3.5245026319169894
  ki1: 0.18171254563224812
  kp2: 0.4854301945826583
  ki2: 18.17262867389034
  tau_f_s: 1.5506856042632218
- speed_kmh: 14.0
  kp1: 3.5374191742659282
  ki1: 0.17780769444688824
  kp2: 0.5085667566368616
  ki2: 17.210092897055567
  tau_f_s: 1.290102081611617
schedule_record:
  design_speeds_between_breakpoints: 4
  verified_speeds: 23
  verified_plant_models: 1
  passed: true
  added_breakpoints_kmh: []
  worst_lateral_peak_mm: 1.1355356431121162
  smallest_margin: 0.00500995988718973
at_bounds: []
trust:
  min_margin_pct: 0.5
  smallest_margin_pct: 0.500995988718973
  smallest_margin_spec: slowest_decay
  smallest_margin_at: 14 km/h on R = 25 m
  allow_gains_on_bounds:
  - tau_f_s
  concerns: []

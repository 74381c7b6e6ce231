gains:
  kp1: 9.89229378140339
  ki1: 0.49723922714825797
  kp2: 0.1920934295694985
  ki2: 4.918435458240621
  tau_f_s: 0.8586277736790399
spec_sha256: c72c4e530c8a3647129a94db40f310873cef85ce096368752af880b9dacb5351
spec_name: fpii
spec_path: fpii.yaml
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
  stroke_rate_limit_mm_s: 300.0
solver:
  name: ipopt (casadi)
  status: converged
  verified: true
  time_limit_s: 300.0
  stopped_before: null
  iterations: 204
  objective: lateral_peak
  objective_value: 1.9499428009903557
  starts:
  - name: convex
    breakpoints: 1
    passed: true
    objective_value: 1.9499428009903557
    ipopt_status: Solve_Succeeded
    iterations: 102
  - name: spec
    breakpoints: 1
    passed: true
    objective_value: 2.198059580541268
    ipopt_status: Solve_Succeeded
    iterations: 102
at_bounds: []
trust:
  min_margin_pct: 0.5
  smallest_margin_pct: 0.5009965485875512
  smallest_margin_spec: slowest_decay
  smallest_margin_at: 8 km/h on R = 25 m
  allow_gains_on_bounds: false
  concerns: []

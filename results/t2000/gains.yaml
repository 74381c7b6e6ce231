gains:
  kp1: 2.166700781
  ki1: 0.001
  kp2: 1.048543066
  ki2: 10.94249397
  tau_f_s: 0.05
spec_sha256: 446ea51f7ae2e2a8330834adbdf1d5708c033a6bde9515e0a60c568705e91e15
spec_name: t2000
tool_version: 0.1.0
structure: F-PII
topology: series
solver:
  name: ipopt (casadi)
  status: optimal
  iterations: 307
  time_s: 15.99
  objective: lateral_peak
  objective_value: 2.406332607
  starts:
  - name: convex
    passed: true
    objective_value: 2.406387418
    ipopt_status: Solve_Succeeded
    iterations: 95
  - name: spec
    passed: true
    objective_value: 2.406405498
    ipopt_status: Solve_Succeeded
    iterations: 83
  - name: random-1
    passed: true
    objective_value: 2.406332607
    ipopt_status: Solve_Succeeded
    iterations: 129
  - name: random-2
    passed: false
    objective_value: inf
    ipopt_status: Diverging_Iterates
    iterations: 0

gains:
  kp1: 2.140543435
  ki1: 0.001000000297
  kp2: 1.064490617
  ki2: 10.77773574
  tau_f_s: 0.05
spec_sha256: 446ea51f7ae2e2a8330834adbdf1d5708c033a6bde9515e0a60c568705e91e15
spec_name: t2000
tool_version: 0.1.0
structure: F-PII
topology: series
solver:
  name: ipopt (casadi)
  status: optimal
  iterations: 250
  time_s: 6.379
  objective: lateral_peak
  objective_value: 2.397192201
  starts:
  - name: convex
    passed: true
    objective_value: 2.397194216
    ipopt_status: Solve_Succeeded
    iterations: 96
  - name: spec
    passed: true
    objective_value: 2.397194006
    ipopt_status: Solve_Succeeded
    iterations: 73
  - name: random-1
    passed: true
    objective_value: 2.397192201
    ipopt_status: Solve_Succeeded
    iterations: 81

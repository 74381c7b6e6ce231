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
  time_s: 6.308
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
schedule:
- speed_kmh: 6.0
  kp1: 2.652500098
  ki1: 0.001000011677
  kp2: 0.9095349782
  ki2: 7.478630107
  tau_f_s: 0.05000048514
- speed_kmh: 7.6
  kp1: 2.516121457
  ki1: 0.00100000084
  kp2: 0.9490837744
  ki2: 8.325969439
  tau_f_s: 0.05000000596
- speed_kmh: 8.0
  kp1: 2.491495926
  ki1: 0.001000000751
  kp2: 0.9558030054
  ki2: 8.542500872
  tau_f_s: 0.05000000578
- speed_kmh: 8.8
  kp1: 2.451765645
  ki1: 0.001000000695
  kp2: 0.9657478773
  ki2: 8.960022262
  tau_f_s: 0.05000000586
- speed_kmh: 10.0
  kp1: 2.363886219
  ki1: 0.001000000591
  kp2: 0.9965177777
  ki2: 9.343456479
  tau_f_s: 0.05000000578
- speed_kmh: 10.4
  kp1: 2.338689064
  ki1: 0.001000000714
  kp2: 1.005554471
  ki2: 9.454660568
  tau_f_s: 0.05000000596
- speed_kmh: 12.0
  kp1: 2.261023262
  ki1: 0.001000010615
  kp2: 1.0315647
  ki2: 9.933101433
  tau_f_s: 0.05000044556
- speed_kmh: 14.0
  kp1: 2.182915113
  ki1: 0.001000015348
  kp2: 1.058161269
  ki2: 10.4207333
  tau_f_s: 0.05000063844
- speed_kmh: 16.0
  kp1: 2.154151128
  ki1: 0.001000012631
  kp2: 1.063529003
  ki2: 10.6514755
  tau_f_s: 0.05000052896
- speed_kmh: 18.0
  kp1: 2.140542776
  ki1: 0.001000000331
  kp2: 1.064490814
  ki2: 10.77774058
  tau_f_s: 0.05000000587
schedule_record:
  verified_speeds: 46
  passed: true
  added_breakpoints_kmh:
  - 7.6
  - 8.8
  - 10.4
  anchored_breakpoints_kmh:
  - 18.0
  worst_lateral_peak_mm: 2.397192427
  smallest_margin: 3.816819064e-06

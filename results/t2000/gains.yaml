gains:
  kp1: 2.122514664
  ki1: 0.001000000303
  kp2: 1.075702751
  ki2: 10.66135591
  tau_f_s: 0.05
spec_sha256: 446ea51f7ae2e2a8330834adbdf1d5708c033a6bde9515e0a60c568705e91e15
spec_name: t2000
tool_version: 0.1.0
structure: F-PII
topology: series
solver:
  name: ipopt (casadi)
  status: optimal
  iterations: 273
  time_s: 7.186
  objective: lateral_peak
  objective_value: 2.39052447
  starts:
  - name: convex
    passed: true
    objective_value: 2.390525328
    ipopt_status: Solve_Succeeded
    iterations: 111
  - name: spec
    passed: true
    objective_value: 2.390525238
    ipopt_status: Solve_Succeeded
    iterations: 73
  - name: random-1
    passed: true
    objective_value: 2.39052447
    ipopt_status: Solve_Succeeded
    iterations: 89
schedule:
- speed_kmh: 6.0
  kp1: 2.615579589
  ki1: 0.001000006526
  kp2: 0.9246654898
  ki2: 7.337656957
  tau_f_s: 0.05000025706
- speed_kmh: 7.6
  kp1: 2.490281014
  ki1: 0.001000000755
  kp2: 0.960605481
  ki2: 8.233201313
  tau_f_s: 0.0500000028
- speed_kmh: 8.0
  kp1: 2.47582285
  ki1: 0.001000000728
  kp2: 0.9629106307
  ki2: 8.484043607
  tau_f_s: 0.05000000274
- speed_kmh: 9.2
  kp1: 2.401766652
  ki1: 0.001000000632
  kp2: 0.9855534137
  ki2: 9.019541178
  tau_f_s: 0.05000000277
- speed_kmh: 10.0
  kp1: 2.330086597
  ki1: 0.001000000554
  kp2: 1.013746094
  ki2: 9.190146073
  tau_f_s: 0.05000000277
- speed_kmh: 10.8
  kp1: 2.299777547
  ki1: 0.001000000495
  kp2: 1.022197464
  ki2: 9.483531509
  tau_f_s: 0.05000000277
- speed_kmh: 12.0
  kp1: 2.25433367
  ki1: 0.00100000046
  kp2: 1.036195802
  ki2: 9.828702068
  tau_f_s: 0.05000000276
- speed_kmh: 12.8
  kp1: 2.214899744
  ki1: 0.001000000416
  kp2: 1.05163906
  ki2: 9.948377641
  tau_f_s: 0.0500000028
- speed_kmh: 14.0
  kp1: 2.180161166
  ki1: 0.001000005412
  kp2: 1.062174663
  ki2: 10.1730153
  tau_f_s: 0.05000016774
- speed_kmh: 15.6
  kp1: 2.14596233
  ki1: 0.00100000422
  kp2: 1.070440461
  ki2: 10.42985689
  tau_f_s: 0.0500000028
- speed_kmh: 16.0
  kp1: 2.136927458
  ki1: 0.001000000331
  kp2: 1.073031208
  ki2: 10.4687235
  tau_f_s: 0.05000000275
- speed_kmh: 17.2
  kp1: 2.122516289
  ki1: 0.001000000308
  kp2: 1.075702642
  ki2: 10.66131695
  tau_f_s: 0.05000000277
- speed_kmh: 18.0
  kp1: 2.122513169
  ki1: 0.001000000309
  kp2: 1.075703029
  ki2: 10.66137615
  tau_f_s: 0.05000000277
schedule_record:
  verified_speeds: 61
  passed: true
  added_breakpoints_kmh:
  - 7.6
  - 9.2
  - 10.8
  - 12.8
  - 15.6
  - 17.2
  anchored_breakpoints_kmh:
  - 17.2
  - 18.0
  worst_lateral_peak_mm: 2.390525351
  smallest_margin: 4.5383374e-06

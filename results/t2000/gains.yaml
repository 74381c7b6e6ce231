gains:
  kp1: 3.286051629
  ki1: 0.001000000527
  kp2: 0.5748268546
  ki2: 16.12616154
  tau_f_s: 0.8864908318
spec_sha256: 446ea51f7ae2e2a8330834adbdf1d5708c033a6bde9515e0a60c568705e91e15
spec_name: t2000
tool_version: 0.1.0
structure: F-PII
topology: series
solver:
  name: ipopt (casadi)
  status: optimal
  iterations: 252
  time_s: 2.653
  objective: lateral_peak
  objective_value: 2.051070362
  starts:
  - name: convex
    passed: true
    objective_value: 2.051070362
    ipopt_status: Solve_Succeeded
    iterations: 108
  - name: spec
    passed: true
    objective_value: 2.390536841
    ipopt_status: Solve_Succeeded
    iterations: 82
  - name: off-bound-ki1
    passed: true
    objective_value: 2.52256022
    ipopt_status: Solve_Succeeded
    iterations: 62
schedule:
- speed_kmh: 6.0
  kp1: 2.866524681
  ki1: 0.001000031836
  kp2: 0.8041955469
  ki2: 8.11763202
  tau_f_s: 0.08430166804
- speed_kmh: 8.0
  kp1: 3.968883182
  ki1: 0.001000031083
  kp2: 0.4643017514
  ki2: 13.68380355
  tau_f_s: 0.8934114393
- speed_kmh: 10.0
  kp1: 4.177931101
  ki1: 0.001000022362
  kp2: 0.4127872971
  ki2: 16.53151512
  tau_f_s: 1.635853725
- speed_kmh: 11.6
  kp1: 3.949796405
  ki1: 0.001000001106
  kp2: 0.4421998399
  ki2: 16.82327993
  tau_f_s: 1.420048251
- speed_kmh: 12.0
  kp1: 3.895366754
  ki1: 0.001000001045
  kp2: 0.4510813716
  ki2: 16.82105039
  tau_f_s: 1.37336503
- speed_kmh: 13.6
  kp1: 3.695239258
  ki1: 0.001000000868
  kp2: 0.4859591171
  ki2: 16.75287892
  tau_f_s: 1.210938878
- speed_kmh: 14.0
  kp1: 3.649308055
  ki1: 0.001000000844
  kp2: 0.4945030335
  ki2: 16.72130521
  tau_f_s: 1.173664359
- speed_kmh: 14.4
  kp1: 3.604910459
  ki1: 0.001000000813
  kp2: 0.5029657198
  ki2: 16.68411891
  tau_f_s: 1.139397415
- speed_kmh: 16.0
  kp1: 3.441476198
  ki1: 0.001000000696
  kp2: 0.535966709
  ki2: 16.48235072
  tau_f_s: 1.018427817
- speed_kmh: 16.4
  kp1: 3.403875776
  ki1: 0.001000000672
  kp2: 0.5439950407
  ki2: 16.41937319
  tau_f_s: 0.9883052179
- speed_kmh: 17.68
  kp1: 3.291301726
  ki1: 0.001000000602
  kp2: 0.5690976447
  ki2: 16.18645839
  tau_f_s: 0.9074376127
- speed_kmh: 18.0
  kp1: 3.286025646
  ki1: 0.001000000601
  kp2: 0.5748276961
  ki2: 16.12616454
  tau_f_s: 0.8864929027
schedule_record:
  verified_speeds: 56
  passed: true
  added_breakpoints_kmh:
  - 11.6
  - 13.6
  - 14.4
  - 16.4
  - 17.68
  anchored_breakpoints_kmh:
  - 18.0
  worst_lateral_peak_mm: 2.051087257
  smallest_margin: 1.394590401e-05

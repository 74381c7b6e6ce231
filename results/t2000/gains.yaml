gains:
  kp1: 3.286096664
  ki1: 0.001000000527
  kp2: 0.5748146799
  ki2: 16.12641846
  tau_f_s: 0.8864987714
spec_sha256: 13a26e904401bf84f9f9bd9882952d9e1141a56397e1c4afc7ba2dbb891d18c6
spec_name: t2000
tool_version: 0.1.0
structure: F-PII
topology: series
solver:
  name: ipopt (casadi)
  status: optimal
  iterations: 205
  time_s: 1.433
  objective: lateral_peak
  objective_value: 2.051022879
  starts:
  - name: convex
    passed: true
    objective_value: 2.051070362
    ipopt_status: Solve_Succeeded
    iterations: 111
  - name: spec
    passed: true
    objective_value: 2.390536866
    ipopt_status: Solve_Succeeded
    iterations: 52
  - name: off-bound-ki1
    passed: true
    objective_value: 2.051022879
    ipopt_status: Solve_Succeeded
    iterations: 42
schedule:
- speed_kmh: 6.0
  kp1: 2.483028825
  ki1: 2.532375341
  kp2: 0.8274488723
  ki2: 11.90006407
  tau_f_s: 0.1122246292
- speed_kmh: 8.0
  kp1: 3.534350852
  ki1: 0.01527198647
  kp2: 0.5203399509
  ki2: 14.5750155
  tau_f_s: 0.6796163227
- speed_kmh: 10.0
  kp1: 3.941283174
  ki1: 0.001516905123
  kp2: 0.4491497028
  ki2: 16.20134071
  tau_f_s: 1.369394486
- speed_kmh: 12.0
  kp1: 3.754340906
  ki1: 0.001000000002
  kp2: 0.4788710506
  ki2: 16.66204595
  tau_f_s: 1.338917303
- speed_kmh: 14.0
  kp1: 3.606627972
  ki1: 0.001000000013
  kp2: 0.5038682433
  ki2: 16.71237857
  tau_f_s: 1.187372782
- speed_kmh: 16.0
  kp1: 3.441114992
  ki1: 0.001000102247
  kp2: 0.5360218218
  ki2: 16.48402148
  tau_f_s: 1.01843783
- speed_kmh: 17.6
  kp1: 3.298010601
  ki1: 0.001000001901
  kp2: 0.5675612456
  ki2: 16.20217201
  tau_f_s: 0.9117095662
- speed_kmh: 18.0
  kp1: 3.286054491
  ki1: 0.001000001827
  kp2: 0.5748163602
  ki2: 16.12642955
  tau_f_s: 0.886499366
schedule_record:
  verified_speeds: 36
  passed: true
  added_breakpoints_kmh:
  - 17.6
  anchored_breakpoints_kmh:
  - 12.0
  - 18.0
  worst_lateral_peak_mm: 2.05105174
  smallest_margin: 1.32855643e-05

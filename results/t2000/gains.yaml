gains:
  kp1: 1.2983174096288754
  ki1: 2.518167486545906
  kp2: 0.2539889189523454
  ki2: 18.840511040242582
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
  iterations: 495
  objective: lateral_peak
  objective_value: 6.995161549718911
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
    objective_value: 4.4198558292199435
    ipopt_status: Solve_Succeeded
    iterations: 73
  - name: 12 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 3.4117104385113173
    ipopt_status: Solve_Succeeded
    iterations: 18
  - name: 10 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 2.5365723350629326
    ipopt_status: Solve_Succeeded
    iterations: 53
  - name: 8 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 1.7905997274662084
    ipopt_status: Solve_Succeeded
    iterations: 63
  - name: 6 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 1.1686845725970205
    ipopt_status: Solve_Succeeded
    iterations: 27
  - name: breakpoints
    breakpoints: 7
    passed: true
    objective_value: 6.995161549718911
    ipopt_status: Solved_To_Acceptable_Level
    iterations: 27
schedule:
- speed_kmh: 6.0
  kp1: 1.420813355054158
  ki1: 1.0243977996059175
  kp2: 0.20734962495287868
  ki2: 13.443450201603643
  tau_f_s: 0.05742888909575793
- speed_kmh: 8.0
  kp1: 1.4165257329528316
  ki1: 1.1824290218786162
  kp2: 0.21677476855087716
  ki2: 14.142204663681108
  tau_f_s: 0.05602785739905719
- speed_kmh: 10.0
  kp1: 1.3998709472526236
  ki1: 1.3908769835956514
  kp2: 0.22518375391540427
  ki2: 15.126571476218452
  tau_f_s: 0.054300512300565394
- speed_kmh: 12.0
  kp1: 1.3779153214678033
  ki1: 1.6260999560149383
  kp2: 0.23274298790517464
  ki2: 16.075818981423975
  tau_f_s: 0.0524923245751881
- speed_kmh: 14.0
  kp1: 1.3399423918673756
  ki1: 1.9115394842891493
  kp2: 0.23909313779180744
  ki2: 16.96948950788634
  tau_f_s: 0.051409729002949746
- speed_kmh: 16.0
  kp1: 1.3203812639758512
  ki1: 2.193666996441917
  kp2: 0.24632391875186602
  ki2: 17.808637535183923
  tau_f_s: 0.050537004031273744
- speed_kmh: 18.0
  kp1: 1.2983174096288754
  ki1: 2.518167486545906
  kp2: 0.2539889189523454
  ki2: 18.840511040242582
  tau_f_s: 0.05000000000000001
schedule_record:
  design_speeds_between_breakpoints: 4
  verified_speeds: 67
  verified_plant_models: 5
  passed: true
  added_breakpoints_kmh: []
  worst_lateral_peak_mm: 6.995161549718911
  smallest_margin: 0.015009846339330224
at_bounds:
- speed_kmh: 12.0
  gain: tau_f_s
  bound: lower
  value: 0.05249232458
  limit: 0.05
- speed_kmh: 14.0
  gain: tau_f_s
  bound: lower
  value: 0.051409729
  limit: 0.05
- speed_kmh: 16.0
  gain: tau_f_s
  bound: lower
  value: 0.05053700403
  limit: 0.05
- speed_kmh: 18.0
  gain: tau_f_s
  bound: lower
  value: 0.05
  limit: 0.05
trust:
  min_margin_pct: 1.5
  smallest_margin_pct: 1.5009846339330224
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
    value: 7.879921229285358
    margin: 0.015009846339330224
  - spec: max_sensitivity
    speed_kmh: 18.0
    radius_m: null
    plant:
      tau_scale: 0.7
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
    value: 1.771226110315037
    margin: 0.01598549426942387
  - spec: stroke
    speed_kmh: 18.0
    radius_m: 20.0
    plant:
      tau_scale: 1.3
      speed_scale: 1.0974087277416142
      lever_scale: 1.0
      sensor_offset_scale: 1.0
    value: 139.24664122809045
    margin: 0.07168905847939698
  - spec: noise_gain
    speed_kmh: 18.0
    radius_m: null
    plant:
      tau_scale: 1.3
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
    value: 1.375530512342388
    margin: 0.9312234743828807

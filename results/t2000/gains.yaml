gains:
  kp1: 2.2872287848316994
  ki1: 0.11496788896077402
  kp2: 0.7150658329833981
  ki2: 14.33634292273947
  tau_f_s: 0.05000000283570007
spec_sha256: 44f188fb3797d4b43b41d561b1f9747af034d919ab0d9de634e0e84a5fe0e35a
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
  iterations: 449
  objective: lateral_peak
  objective_value: 2.8636102062878552
  starts:
  - name: 18 km/h alone from convex
    breakpoints: 1
    passed: true
    objective_value: 2.863610069252077
    ipopt_status: Solve_Succeeded
    iterations: 120
  - name: 16 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 2.4780465567246446
    ipopt_status: Solve_Succeeded
    iterations: 23
  - name: 14 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 2.110880780760801
    ipopt_status: Solve_Succeeded
    iterations: 41
  - name: 12 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 1.7622184972882755
    ipopt_status: Solve_Succeeded
    iterations: 109
  - name: 10 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 1.4371449130862766
    ipopt_status: Solve_Succeeded
    iterations: 59
  - name: 8 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 1.11183385544739
    ipopt_status: Solved_To_Acceptable_Level
    iterations: 56
  - name: 6 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 0.8142236117740435
    ipopt_status: Solved_To_Acceptable_Level
    iterations: 14
  - name: breakpoints
    breakpoints: 7
    passed: true
    objective_value: 2.8636102062878552
    ipopt_status: Solved_To_Acceptable_Level
    iterations: 27
schedule:
- speed_kmh: 6.0
  kp1: 3.0605577573681035
  ki1: 0.1614739430974267
  kp2: 0.463039320407178
  ki2: 16.66632425469224
  tau_f_s: 0.05156713721768534
- speed_kmh: 8.0
  kp1: 2.8654874953354703
  ki1: 0.15340469878219046
  kp2: 0.5059151075315437
  ki2: 17.1440171520267
  tau_f_s: 0.051358371945593416
- speed_kmh: 10.0
  kp1: 2.691398202780908
  ki1: 0.14511778020968208
  kp2: 0.5529538036581298
  ki2: 17.42230141007039
  tau_f_s: 0.051144189298687956
- speed_kmh: 12.0
  kp1: 2.549572431371737
  ki1: 0.1372150714327516
  kp2: 0.5982415585776917
  ki2: 17.311747157949803
  tau_f_s: 0.05093906549766047
- speed_kmh: 14.0
  kp1: 2.4344138786830416
  ki1: 0.1297796326931956
  kp2: 0.6365956738961221
  ki2: 16.61633183216924
  tau_f_s: 0.05062840735052587
- speed_kmh: 16.0
  kp1: 2.3538505518514112
  ki1: 0.12235892946573074
  kp2: 0.6734122116934613
  ki2: 15.547117308279548
  tau_f_s: 0.050319155728058416
- speed_kmh: 18.0
  kp1: 2.2872287848316994
  ki1: 0.11496788896077402
  kp2: 0.7150658329833981
  ki2: 14.33634292273947
  tau_f_s: 0.05000000283570007
schedule_record:
  design_speeds_between_breakpoints: 4
  verified_speeds: 67
  verified_plant_models: 5
  passed: true
  added_breakpoints_kmh: []
  worst_lateral_peak_mm: 2.8636102062878552
  smallest_margin: 0.00501296558523574
at_bounds:
- speed_kmh: 6.0
  gain: tau_f_s
  bound: lower
  value: 0.05156713722
  limit: 0.05
- speed_kmh: 8.0
  gain: tau_f_s
  bound: lower
  value: 0.05135837195
  limit: 0.05
- speed_kmh: 10.0
  gain: tau_f_s
  bound: lower
  value: 0.0511441893
  limit: 0.05
- speed_kmh: 12.0
  gain: tau_f_s
  bound: lower
  value: 0.0509390655
  limit: 0.05
- speed_kmh: 14.0
  gain: tau_f_s
  bound: lower
  value: 0.05062840735
  limit: 0.05
- speed_kmh: 16.0
  gain: tau_f_s
  bound: lower
  value: 0.05031915573
  limit: 0.05
- speed_kmh: 18.0
  gain: tau_f_s
  bound: lower
  value: 0.05000000284
  limit: 0.05
trust:
  min_margin_pct: 0.5
  smallest_margin_pct: 0.501296558523574
  smallest_margin_spec: slowest_decay
  smallest_margin_at: 18 km/h on R = 20 m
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
  - spec: max_sensitivity
    speed_kmh: 18.0
    radius_m: null
    plant:
      tau_scale: 0.7
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
    value: 1.789208077894813
    margin: 0.0059955122806594945
  - spec: stroke
    speed_kmh: 18.0
    radius_m: 20.0
    plant:
      tau_scale: 1.3
      speed_scale: 1.0973480469521542
      lever_scale: 1.0
      sensor_offset_scale: 1.0
    value: 137.02146701980013
    margin: 0.08652355320133248
  - spec: lateral_peak
    speed_kmh: 18.0
    radius_m: 20.0
    plant:
      tau_scale: 1.3
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
    value: 3.8072383996034413
    margin: 0.5240952000495698
  - spec: noise_gain
    speed_kmh: 18.0
    radius_m: null
    plant:
      tau_scale: 0.7
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
    value: 3.261776091824642
    margin: 0.8369111954087678

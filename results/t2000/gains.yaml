gains:
  kp1: 1.3028612386933793
  ki1: 2.47766219844652
  kp2: 0.2537238013344482
  ki2: 18.819631671509736
  tau_f_s: 0.05000000333160042
spec_sha256: 8e971ed3f528c5a99ca73200c69e4dcbd22c221026ab19c763779763c8776038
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
  feedforward: two_degree_of_freedom
  tau_ff_s: 0.023
  lever_ff_m: 0.78
  stroke_limit_mm: 150.0
  stroke_rate_limit_mm_s: 300.0
solver:
  name: ipopt (casadi)
  status: converged
  verified: true
  time_limit_s: 1500.0
  stopped_before: null
  iterations: 1266
  objective: lateral_peak
  objective_value: 4.9553233444820055
  starts:
  - name: 18 km/h alone from convex
    breakpoints: 1
    passed: true
    objective_value: 4.955313456233206
    ipopt_status: Solve_Succeeded
    iterations: 102
  - name: 16 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 3.9137742060436302
    ipopt_status: Solve_Succeeded
    iterations: 18
  - name: 14 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 3.055024787156631
    ipopt_status: Solve_Succeeded
    iterations: 17
  - name: 12 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 2.3089499710495405
    ipopt_status: Solve_Succeeded
    iterations: 18
  - name: 10 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 1.6723204755821341
    ipopt_status: Solve_Succeeded
    iterations: 123
  - name: 8 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 1.141701546402037
    ipopt_status: Solve_Succeeded
    iterations: 58
  - name: 6 km/h alone from neighbour
    breakpoints: 1
    passed: true
    objective_value: 0.7129430359293544
    ipopt_status: Solve_Succeeded
    iterations: 120
  - name: breakpoints
    breakpoints: 7
    passed: true
    objective_value: 4.9553233444820055
    ipopt_status: Solved_To_Acceptable_Level
    iterations: 810
schedule:
- speed_kmh: 6.0
  kp1: 2.9050299919812277
  ki1: 1.7025608302924276
  kp2: 0.16717044588071164
  ki2: 13.123017146463434
  tau_f_s: 0.05110453921256376
- speed_kmh: 8.0
  kp1: 2.393668520774342
  ki1: 1.8275319365730633
  kp2: 0.18325321147192014
  ki2: 14.316114355353264
  tau_f_s: 0.05088835255968965
- speed_kmh: 10.0
  kp1: 2.0223332843612045
  ki1: 1.9538062671808176
  kp2: 0.2005135048568998
  ki2: 15.382815007170741
  tau_f_s: 0.05031745117989468
- speed_kmh: 12.0
  kp1: 1.7412463271497018
  ki1: 2.0537449660000044
  kp2: 0.2165379263533056
  ki2: 16.254345339004537
  tau_f_s: 0.050213081525015496
- speed_kmh: 14.0
  kp1: 1.5214968521405954
  ki1: 2.164252855102724
  kp2: 0.2308568809574652
  ki2: 17.038673970648272
  tau_f_s: 0.0500736738292505
- speed_kmh: 16.0
  kp1: 1.3717956403359208
  ki1: 2.3007555075349475
  kp2: 0.2434029578221279
  ki2: 17.868965857163328
  tau_f_s: 0.05004057353009978
- speed_kmh: 18.0
  kp1: 1.3028612386933793
  ki1: 2.47766219844652
  kp2: 0.2537238013344482
  ki2: 18.819631671509736
  tau_f_s: 0.05000000333160042
schedule_record:
  design_speeds_between_breakpoints: 4
  verified_speeds: 67
  verified_plant_models: 17
  passed: true
  added_breakpoints_kmh: []
  worst_lateral_peak_mm: 4.9553233444820055
  smallest_margin: 0.015985868642498388
at_bounds:
- speed_kmh: 6.0
  gain: tau_f_s
  bound: lower
  value: 0.05110453921
  limit: 0.05
- speed_kmh: 8.0
  gain: tau_f_s
  bound: lower
  value: 0.05088835256
  limit: 0.05
- speed_kmh: 10.0
  gain: tau_f_s
  bound: lower
  value: 0.05031745118
  limit: 0.05
- speed_kmh: 12.0
  gain: tau_f_s
  bound: lower
  value: 0.05021308153
  limit: 0.05
- speed_kmh: 14.0
  gain: tau_f_s
  bound: lower
  value: 0.05007367383
  limit: 0.05
- speed_kmh: 16.0
  gain: tau_f_s
  bound: lower
  value: 0.05004057353
  limit: 0.05
- speed_kmh: 18.0
  gain: tau_f_s
  bound: lower
  value: 0.05000000333
  limit: 0.05
trust:
  min_margin_pct: 1.5
  smallest_margin_pct: 1.5985868642498389
  smallest_margin_spec: max_sensitivity
  smallest_margin_at: 18 km/h, tau x0.7, speed x1.1, beta x0.98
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
    beta_scale: 0.98
    beta_delay_s: 0.0
  - tau_scale: 0.7
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 0.98
    beta_delay_s: 0.01
  - tau_scale: 0.7
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.0
  - tau_scale: 0.7
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.01
  - tau_scale: 0.7
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 0.98
    beta_delay_s: 0.0
  - tau_scale: 0.7
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 0.98
    beta_delay_s: 0.01
  - tau_scale: 0.7
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.0
  - tau_scale: 0.7
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.01
  - tau_scale: 1.3
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 0.98
    beta_delay_s: 0.0
  - tau_scale: 1.3
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 0.98
    beta_delay_s: 0.01
  - tau_scale: 1.3
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.0
  - tau_scale: 1.3
    speed_scale: 0.9
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.01
  - tau_scale: 1.3
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 0.98
    beta_delay_s: 0.0
  - tau_scale: 1.3
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 0.98
    beta_delay_s: 0.01
  - tau_scale: 1.3
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.0
  - tau_scale: 1.3
    speed_scale: 1.1
    lever_scale: 1.0
    sensor_offset_scale: 1.0
    beta_scale: 1.02
    beta_delay_s: 0.01
  worst:
  - spec: max_sensitivity
    speed_kmh: 18.0
    radius_m: null
    plant:
      tau_scale: 0.7
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
      beta_scale: 1.02
      beta_delay_s: 0.01
    value: 1.771225436443503
    margin: 0.015985868642498388
  - spec: lateral_peak
    speed_kmh: 18.0
    radius_m: 20.0
    plant:
      tau_scale: 1.3
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
      beta_scale: 0.98
      beta_delay_s: 0.01
    value: 7.7754016297208945
    margin: 0.02807479628488818
  - spec: stroke
    speed_kmh: 18.0
    radius_m: 20.0
    plant:
      tau_scale: 1.3
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
      beta_scale: 1.02
      beta_delay_s: 0.01
    value: 138.68193429259296
    margin: 0.07545377138271363
  - spec: noise_gain
    speed_kmh: 6.0
    radius_m: null
    plant:
      tau_scale: 1.3
      speed_scale: 1.1
      lever_scale: 1.0
      sensor_offset_scale: 1.0
      beta_scale: 1.02
      beta_delay_s: 0.01
    value: 1.9639053448029646
    margin: 0.9018047327598518
gate_models:
  passed: true
  models:
  - harsh
  - perturbed (tau x0.7, speed x0.9, beta x0.98)
  - perturbed (tau x0.7, speed x0.9, beta x0.98, beta delay 10 ms)
  - perturbed (tau x0.7, speed x0.9, beta x1.02)
  - perturbed (tau x0.7, speed x0.9, beta x1.02, beta delay 10 ms)
  - perturbed (tau x0.7, speed x1.1, beta x0.98)
  - perturbed (tau x0.7, speed x1.1, beta x0.98, beta delay 10 ms)
  - perturbed (tau x0.7, speed x1.1, beta x1.02)
  - perturbed (tau x0.7, speed x1.1, beta x1.02, beta delay 10 ms)
  - perturbed (tau x1.3, speed x0.9, beta x0.98)
  - perturbed (tau x1.3, speed x0.9, beta x0.98, beta delay 10 ms)
  - perturbed (tau x1.3, speed x0.9, beta x1.02)
  - perturbed (tau x1.3, speed x0.9, beta x1.02, beta delay 10 ms)
  - perturbed (tau x1.3, speed x1.1, beta x0.98)
  - perturbed (tau x1.3, speed x1.1, beta x0.98, beta delay 10 ms)
  - perturbed (tau x1.3, speed x1.1, beta x1.02)
  - perturbed (tau x1.3, speed x1.1, beta x1.02, beta delay 10 ms)
  speeds: 67
  points: 3417
  smallest_margin_pct: 1.5014772784634478
  smallest_margin_spec: lateral_peak
  smallest_margin_at: 18 km/h on R = 20 m, perturbed (tau x1.3, speed x1.1, beta x0.98,
    beta delay 10 ms)
  failures: []
stability:
  decays_within_limit: true
  largest_spectral_radius: 0.9932186887304306
  smallest_margin: 0.006781311269569379
  slowest_decay_s: 1.4696353839497744
  slowest_decay_limit_s: 20.0
  at_speed_kmh: 6.0
  at_scales:
    tau_scale: 0.7
    sensor_offset_scale: 1.0
    lever_scale: 1.0
    speed_scale: 1.1
  warning: null

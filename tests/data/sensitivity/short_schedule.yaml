name: short_schedule
vehicle:
  wheelbase_m: 6.5
  sensor_offset_m: 0.36
  lever_m: 0.78
actuator:
  time_constant_s: 0.023
  stroke_limit_mm: 150
  stroke_rate_limit_mm_s: 250
controller:
  structure: F-PII
  topology: series
  sample_time_s: 0.01
  delay_samples: 1
  discretization: backward_euler
track:
  curves:
  - radius_m: 25
    angle_deg: 30
  - radius_m: 50
    angle_deg: 20
  lead_s: 0.3
  settle_s: 2.0
operating:
  speeds_kmh:
  - 10
  - 14
  schedule_step_kmh: 2
specs:
  lateral_peak_mm: 8.0
  overshoot_pct: 20
  max_sensitivity: 1.8
  max_noise_gain: 20
  bandwidth_definition: first_crossing
  step_duration_s: 3.0
  allow_gains_on_bounds:
  - tau_f_s
solver:
  starts: 1
  workers: 1
  bound_restarts: false

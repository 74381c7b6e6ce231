# Benchmark: how long the tune takes to answer when no gains can meet the allowance,
# against the same spec with room (lateral_peak_mm: 8). t2000's vehicle and actuator
# (specs/t2000.yaml) with room in the stroke rate at 20 km/h on R = 20 m (350 mm/s), the
# series F-PII the paper analyses, three speeds, three curves.
# A gain schedule every 6 km/h.
name: feasibility_schedule_0_3mm
vehicle: {wheelbase_m: 6.5, sensor_offset_m: 0.36, lever_m: 0.78, gauge_m: 1.0}
actuator: {time_constant_s: 0.023, stroke_limit_mm: 150, stroke_rate_limit_mm_s: 350}
controller:
  structure: F-PII
  topology: series
  sample_time_s: 0.01
  delay_samples: 1
  discretization: backward_euler
  gains: {kp1: 0.38, ki1: 0.15873, kp2: 0.5, ki2: 7.0, tau_f_s: 3.0}
track:
  curves:
    - {radius_m: 20, angle_deg: 37}
    - {radius_m: 50, angle_deg: 20}
    - {radius_m: 129, angle_deg: 11}
  transition_m: 0
  disturbance: exact
  lead_s: 1.0
  settle_s: 8.0
operating:
  speeds_kmh: [8, 14, 20]
  schedule_step_kmh: 6
specs:
  lateral_peak_mm: 0.3
  overshoot_pct: 20
  max_sensitivity: 1.8
  max_noise_gain: 20
  allow_gains_on_bounds: [tau_f_s]
bounds:
  kp1: [0.001, 1000]
  ki1: [0.001, 1000]
  kp2: [0.001, 1000]
  ki2: [0.001, 1000]
  tau_f_s: [0.05, 10]
objective: lateral_peak

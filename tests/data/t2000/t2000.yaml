# The paper's test tram: VBZ Be 4/6 "Tram 2000" with an actively steered rear wheelset.
# Source of every figure: the paper ("A Feed-forward Featured Cascade PI Control Strategy for Tram Active Steering"), section 4, unless a comment says otherwise (docs/figures.md).
name: t2000
vehicle:
  wheelbase_m: 6.5        # P, section 4
  sensor_offset_m: 0.36   # D, section 4
  lever_m: 0.78           # L, section 4
  gauge_m: 1.0            # Zurich's metre gauge; only the nonlinear sensor (eq. 1) uses it
actuator:
  # tau is not in the paper; it is fitted to its inner bandwidth for the eq. 20 gains at
  # 6 km/h, 7.36 rad/s. The paper computes that figure with the dead time neglected
  # (section 4), on the continuous loop; there two values give it, tau = 0.023 s and
  # tau = 0.31 s. On the loop the tool reports (sampled at Ts = 10 ms, one period of
  # delay, this spec's cascade) two others do: tau = 0.00607 s and tau = 0.342 s; at
  # 0.023 s that loop's inner bandwidth is 8.16 rad/s, the delay's share. Both slow
  # roots make the paper's own PII in series (eq. 15) unstable at 6 km/h, which Fig. 10
  # contradicts. The sampled fast root, 6 ms, is shorter than the period: a held
  # command that ramps at the steering's L V / R then drives the actuator, just after
  # each sample, at (Ts / tau) / (1 - exp(-Ts / tau)) = 2.0 times that ramp, about
  # 400 mm/s at 18 km/h on R = 20 m, above the 300 mm/s limit below whatever the gains.
  # So the continuous fit of the loop the paper analysed is taken: tau = 0.023 s, with
  # the outer bandwidth 0.950 rad/s against the paper's 0.98.
  # `pytest tests/test_paper.py -k tau` redoes both fits.
  time_constant_s: 0.023
  # The paper gives no actuator limits. 150 mm keeps clear of the ~127 mm steady
  # stroke L P / (2R) at R = 20 m (docs/figures.md). 300 mm/s leaves room above the
  # ~195 mm/s L V / R that an ideal steering needs at 18 km/h on 20 m and for what the
  # lateral sensor's noise (robustness.sensor_noise_mm) adds: at 0.2 mm it drives about
  # 20 mm/s of stroke rate (standard deviation) at the tuned gains, and the check's harsh
  # model judges the command before the rate saturates.
  stroke_limit_mm: 150
  stroke_rate_limit_mm_s: 300
controller:
  structure: F-PII
  # A true cascade: the inner loop closes on the wheelset angle, which the T2000
  # measures (angle encoders at every wheelset, section 2.2), as the paper's controller
  # does (abstract; Fig. 7 and 9: an inner loop on the wheel angle, an outer one on the
  # lateral deviation). The paper's analysis multiplies the blocks in series (eqs.
  # 12-19), which closes one loop; only the cascade has two loops to separate (specs
  # below). Its feed-forward has two degrees of freedom (docs/model.md): eq. 17 at the
  # stroke, and the angle the actuator model predicts for that stroke on the inner
  # loop's reference, so the inner PI does not fight it.
  topology: cascade
  feedforward: two_degree_of_freedom
  sample_time_s: 0.01
  delay_samples: 1
  discretization: backward_euler
  # eq. 20: C2 = 0.5 + 7/s, C1 = 0.38 + 1/(6.3 s); tau_f = 3 s as in the experiment
  gains: {kp1: 0.38, ki1: 0.15873, kp2: 0.5, ki2: 7.0, tau_f_s: 3.0}
track:
  # Fig. 5 gives 37 deg at R = 18 m and 11 deg at R = 79 m; the paper's three radii
  # are taken with 37, 20 and 11 deg as in docs/figures.md.
  curves:
    - {radius_m: 20, angle_deg: 37}
    - {radius_m: 50, angle_deg: 20}
    - {radius_m: 129, angle_deg: 11}
  transition_m: 0
  disturbance: exact
  lead_s: 1.0       # straight driven before the front pivot reaches the curve
  settle_s: 8.0     # driven after the rear pivot leaves it
  # Runs whose speed changes through the curve (docs/model.md, "Speed changes through a
  # curve"): braking from the top grid speed to the lowest through the tightest curve,
  # and accelerating from 12 to 18 km/h through it. A speed change can peak above every
  # constant-speed run (docs/model.md), so constant-speed figures alone do not certify
  # them; analyze and check evaluate both, and check gates them.
  speed_changes:
    - {curve: 0, entry_speed_kmh: 18, exit_speed_kmh: 6}    # braking through R = 20 m
    - {curve: 0, entry_speed_kmh: 12, exit_speed_kmh: 18}   # accelerating into the top speed through R = 20 m
operating:
  speeds_kmh: [6, 12, 18]
  schedule_step_kmh: 2
specs:
  lateral_peak_mm: 8.0      # lateral allowance, section 4
  lateral_target_mm: 5.5    # design target, section 4
  # inner / outer bandwidth, 5 to 10 as the paper states it (section 4), held at every
  # speed the controller runs at. The outer bandwidth grows with V (eq. 20: 0.95 ->
  # 2.38 rad/s from 6 to 18 km/h) and the inner one does not, so no single gain set
  # holds this window over a 3:1 speed range: the gain schedule (schedule_step_kmh)
  # is the design. The ratio is read as loop separation (the tool's default
  # bandwidth_definition, separation): the outer bandwidth is the highest -3 dB
  # crossing of |T_outer|, so above inner / 5 the outer loop stays below -3 dB.
  bandwidth_ratio: [5, 10]
  overshoot_pct: 20
  max_sensitivity: 1.8
  max_noise_gain: 20
  # The feed-forward's filter ends on its lower bound, 0.05 s (five periods), at every
  # breakpoint: the faster the feed-forward follows beta, the smaller the lateral peak,
  # and the bound is where this spec stops it (against the measured beta's noise). The
  # filter sits outside the feedback loop (no Ms or bandwidth depends on it; its own
  # pole decays in tau_f), so its bound is a design limit, not an edge of the search:
  # allowed. Any other gain on a bound still makes the design not met.
  allow_gains_on_bounds: [tau_f_s]
  # The design keeps the default 0.5% margin: the tune verifies the check's own models
  # (the nonlinear sensor, the sensor's noise, the controller's limits, every corner of
  # the box) before it calls a design met (docs/model.md, the gate's models in the tune).
bounds:
  kp1: [0.001, 1000]
  ki1: [0.001, 1000]
  kp2: [0.001, 1000]
  ki2: [0.001, 1000]
  tau_f_s: [0.05, 10]
objective: lateral_peak
robustness:
  # tau is fitted, not measured (see actuator above): +-30%; the on-board speed is
  # known to +-10%. The gated specs hold over this whole box (tune: worst_case).
  tau_scale: [0.7, 1.3]
  speed_scale: [0.9, 1.1]
  # The feed-forward acts on the measured beta (the Jacobs-bogie encoder, section 2.2).
  # The paper gives neither its lag nor its gain error; assumed here: up to one
  # controller period of lag (the encoder sampled once a period, read a period late)
  # and a 2% gain error (the encoder against the chord angle). A gain error of 5% is
  # past what this tram can take: with tests/test_feedforward_form.py's 18 km/h gains it
  # alone raises the lateral peak on R = 20 m from 4.997 to 7.665 mm at the nominal
  # plant, and past the allowance at the box's corners.
  beta_scale: [0.98, 1.02]
  beta_delay_s: [0.0, 0.01]
  # Held over the whole box: stability, the allowance, the stroke, Ms and the noise
  # gain. The stroke rate is not: 10% above the scheduled 18 km/h on R = 20 m the ideal
  # steering alone needs L V / R = 214 mm/s, and with the sensor's noise on top the
  # corners of the box ask for more than the limit, so there the actuator runs at its
  # rate limit; the check's perturbed models simulate that saturation.
  gated_specs: [stable, lateral_peak, stroke, max_sensitivity, noise_gain]
  sensor_noise_mm: 0.2

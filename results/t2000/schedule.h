/* schedule.h: gain schedule of the tram active-steering controller, written by `tuner export`.
 * spec: t2000
 * spec_sha256: a1c614261869de98c50a71415e495bb03977eba53be550ee5c5a6aa5f5d7762a
 * gains_sha256: 7ed217a46c0bca05065f817573614c9ef09d4fde086f7f4ce936ac79b3985c3b
 * verdict: met
 * tuner check: passed
 * tuned by tuner 0.1.0, exported by tuner 0.1.0
 * structure: F-PII, topology: cascade
 * 7 breakpoints (km/h), interpolation: linear, clamped at the ends
 * Regenerate rather than edit. */
#ifndef TUNER_SCHEDULE_H
#define TUNER_SCHEDULE_H

#define TUNER_GAINS_SHA256 "7ed217a46c0bca05065f817573614c9ef09d4fde086f7f4ce936ac79b3985c3b" /* of the gains.yaml exported */
#define TUNER_SPEC_SHA256 "a1c614261869de98c50a71415e495bb03977eba53be550ee5c5a6aa5f5d7762a" /* of the spec tuned */
#define TUNER_VERIFIED 1 /* 0: exported with --allow-unverified */

/* the number type: double unless TUNER_REAL is defined (-DTUNER_REAL=float for single precision;
 * measured: the float build's stroke stays within 1e-05 of the largest stroke of the
 * double design model over a 7 s open-loop drive, README, the exported controller) */
#ifndef TUNER_REAL
#define TUNER_REAL double
#endif
typedef TUNER_REAL tuner_real_t;
#define TUNER_R(value) ((tuner_real_t)(value)) /* a literal in tuner_real_t */

/* the controller, signals in SI units: y m (positive to the left), beta rad, u m of stroke */
#define TUNER_SAMPLE_TIME_S 0.01 /* controller period Ts, s: call tuner_step this often */
#define TUNER_DELAY_SAMPLES 1 /* computational delay d, periods (inside tuner_step) */
#define TUNER_DISCRETIZATION "backward_euler" /* of the PI blocks and the feed-forward filter */
#define TUNER_DISCRETIZATION_TUSTIN 0 /* 1 Tustin, 0 backward Euler */
#define TUNER_STRUCTURE "F-PII" /* PII, F-PI or F-PII (the paper's section 4) */
#define TUNER_TOPOLOGY "cascade" /* series: u = C2(C1(e)); cascade: inner loop on theta */
#define TUNER_CASCADE 1 /* 1: tuner_step takes theta_rad, the inner loop closes on it */
#define TUNER_HAS_INNER_LOOP 1 /* 1: two PI blocks (kp1, ki1 outer; kp2, ki2 inner) */
#define TUNER_HAS_FEEDFORWARD 1 /* 1: beta through the feed-forward filter */
#define TUNER_TAU_FF_S 0.023 /* actuator time constant inside the feed-forward, s */
#define TUNER_LEVER_FF_M 0.78000000000000003 /* actuator lever inside the feed-forward, m */
#define TUNER_PREDICTS_ANGLE 1 /* 1: two-degree-of-freedom cascade, eq. 17 at the stroke and its predicted angle on the inner reference */
#define TUNER_MODEL_DECAY 0.64740539208391101 /* exp(-Ts / tau_ff): the actuator model's angle decay per period */
#define TUNER_REFERENCE_M 0.0 /* lateral reference r, m: the error is e = r - y */
#define TUNER_HAS_STROKE_LIMIT 1 /* 1: the command is held within the stroke limit */
#define TUNER_STROKE_LIMIT_M 0.14999999999999999 /* largest stroke command, m (actuator.stroke_limit_mm) */
#define TUNER_HAS_STROKE_RATE_LIMIT 1 /* 1: the command moves at most the rate limit times Ts a period */
#define TUNER_STROKE_RATE_LIMIT_M_S 0.29999999999999999 /* largest command change per period over Ts, m/s (actuator.stroke_rate_limit_mm_s) */
#define TUNER_Y_UNIT "m" /* lateral sensor reading y, positive to the left */
#define TUNER_BETA_UNIT "rad" /* ideal rear-axle angle beta set by the track, the measured disturbance */
#define TUNER_THETA_UNIT "rad" /* wheelset angle theta (cascade only: the inner loop closes on it) */
#define TUNER_U_UNIT "m" /* actuator stroke command u (at rest the wheelset angle is u / L) */
#define TUNER_Y_POSITIVE "left" /* sign of y: positive to the left */

#define TUNER_SCHEDULE_POINTS 7

/* breakpoints, km/h, strictly increasing */
static const tuner_real_t tuner_speed_kmh[TUNER_SCHEDULE_POINTS] = {TUNER_R(6.0), TUNER_R(8.0), TUNER_R(10.0), TUNER_R(12.0), TUNER_R(14.0), TUNER_R(16.0), TUNER_R(18.0)};
static const tuner_real_t tuner_kp1[TUNER_SCHEDULE_POINTS] = {TUNER_R(3.1033916283599172), TUNER_R(2.591913071910815), TUNER_R(2.1938416633665714), TUNER_R(1.8904152577396764), TUNER_R(1.6553406011526641), TUNER_R(1.4764791578676792), TUNER_R(1.3412436858364158)};
static const tuner_real_t tuner_ki1[TUNER_SCHEDULE_POINTS] = {TUNER_R(1.8327076923695493), TUNER_R(1.9990042919975668), TUNER_R(2.148195835015891), TUNER_R(2.2636934123061088), TUNER_R(2.3476148766436955), TUNER_R(2.413794330972078), TUNER_R(2.4716327438050376)};
static const tuner_real_t tuner_kp2[TUNER_SCHEDULE_POINTS] = {TUNER_R(0.16193679582036463), TUNER_R(0.18033165369145121), TUNER_R(0.19857951458501219), TUNER_R(0.21533357224755276), TUNER_R(0.23016666680256354), TUNER_R(0.24269178879594516), TUNER_R(0.25378337660236738)};
static const tuner_real_t tuner_ki2[TUNER_SCHEDULE_POINTS] = {TUNER_R(13.680474006614753), TUNER_R(14.816047291687685), TUNER_R(15.857112408241621), TUNER_R(16.748152914870349), TUNER_R(17.525647611383224), TUNER_R(18.263282382069988), TUNER_R(18.926297400409656)};
static const tuner_real_t tuner_tau_f_s[TUNER_SCHEDULE_POINTS] = {TUNER_R(0.050061128416740687), TUNER_R(0.050043771344311927), TUNER_R(0.050082974396836677), TUNER_R(0.05006900262667386), TUNER_R(0.05007240361542311), TUNER_R(0.050040756814938664), TUNER_R(0.05000000000000001)};

typedef struct {
    tuner_real_t kp1;
    tuner_real_t ki1;
    tuner_real_t kp2;
    tuner_real_t ki2;
    tuner_real_t tau_f_s;
} tuner_gains_t;

/* The gains at speed_kmh (km/h): linear between breakpoints, clamped to the first and
 * last breakpoint outside them (a speed that is not a number gets the first). */
static inline tuner_gains_t tuner_gains_at(tuner_real_t speed_kmh)
{
    tuner_gains_t gains;
    int lower = 0;
    int upper = 0;
    tuner_real_t fraction = TUNER_R(0.0);
    if (speed_kmh >= tuner_speed_kmh[TUNER_SCHEDULE_POINTS - 1]) {
        lower = TUNER_SCHEDULE_POINTS - 1;
        upper = lower;
    } else if (speed_kmh > tuner_speed_kmh[0]) {
        while (speed_kmh >= tuner_speed_kmh[lower + 1]) {
            ++lower;
        }
        upper = lower + 1;
        fraction = (speed_kmh - tuner_speed_kmh[lower]) / (tuner_speed_kmh[upper] - tuner_speed_kmh[lower]);
    }
    gains.kp1 = tuner_kp1[lower] + fraction * (tuner_kp1[upper] - tuner_kp1[lower]);
    gains.ki1 = tuner_ki1[lower] + fraction * (tuner_ki1[upper] - tuner_ki1[lower]);
    gains.kp2 = tuner_kp2[lower] + fraction * (tuner_kp2[upper] - tuner_kp2[lower]);
    gains.ki2 = tuner_ki2[lower] + fraction * (tuner_ki2[upper] - tuner_ki2[lower]);
    gains.tau_f_s = tuner_tau_f_s[lower] + fraction * (tuner_tau_f_s[upper] - tuner_tau_f_s[lower]);
    return gains;
}

/* ---- the controller the tool designed and verified (docs/model.md, the exported controller) ---- */

/* One first-order block (b1 s + b0) / (a1 s + a0), discretised to (c1 z + c0) / (z + pole)
 * and run as out = -pole out_prev + c1 in + c0 in_prev (bumpless under scheduling). */
typedef struct {
    tuner_real_t pole;
    tuner_real_t current_gain; /* c1 */
    tuner_real_t previous_gain; /* c0 */
} tuner_block_t;

static inline tuner_block_t tuner_block(tuner_real_t b1, tuner_real_t b0, tuner_real_t a1, tuner_real_t a0)
{
    tuner_block_t block;
    tuner_real_t n1, n0, m1, m0;
    n1 = b1 + b0 * TUNER_R(TUNER_SAMPLE_TIME_S);
    n0 = -b1;
    m1 = a1 + a0 * TUNER_R(TUNER_SAMPLE_TIME_S);
    m0 = -a1;
    block.pole = m0 / m1;
    block.current_gain = n1 / m1;
    block.previous_gain = n0 / m1;
    return block;
}

typedef struct {
    tuner_real_t outer_previous_out; /* the outer block's previous output */
    tuner_real_t outer_previous_in; /* the outer block's previous input */
    tuner_real_t inner_previous_out; /* the inner block's previous output */
    tuner_real_t inner_previous_in; /* the inner block's previous input */
    tuner_real_t feedforward_previous_out; /* the feedforward block's previous output */
    tuner_real_t feedforward_previous_in; /* the feedforward block's previous input */
    tuner_real_t model_previous_out; /* the actuator model's previous angle, rad */
    tuner_real_t model_previous_in; /* the feed-forward stroke the model last took, m */
    tuner_real_t stroke_delayed_0; /* a feed-forward stroke 1 periods old, m */
    tuner_real_t command_m; /* the previous limited command, m */
    int cut; /* +1 / -1: the previous command was cut from above / below; 0: not cut */
    tuner_real_t delayed_m[TUNER_DELAY_SAMPLES + 1]; /* commands not yet applied, oldest first, m */
} tuner_state_t;

/* Every state zero: the controller at rest, as the design model starts. */
static inline void tuner_init(tuner_state_t *state)
{
    int i;
    state->outer_previous_out = TUNER_R(0.0);
    state->outer_previous_in = TUNER_R(0.0);
    state->inner_previous_out = TUNER_R(0.0);
    state->inner_previous_in = TUNER_R(0.0);
    state->feedforward_previous_out = TUNER_R(0.0);
    state->feedforward_previous_in = TUNER_R(0.0);
    state->model_previous_out = TUNER_R(0.0);
    state->model_previous_in = TUNER_R(0.0);
    state->stroke_delayed_0 = TUNER_R(0.0);
    state->command_m = TUNER_R(0.0);
    state->cut = 0;
    for (i = 0; i <= TUNER_DELAY_SAMPLES; ++i) {
        state->delayed_m[i] = TUNER_R(0.0);
    }
}

/* Call once every TUNER_SAMPLE_TIME_S with the samples of this instant and the measured
 * speed (km/h; the gains follow it, bumpless); write the returned stroke (m) to the
 * actuator at once. The computational delay of TUNER_DELAY_SAMPLES periods is inside:
 * the value returned was computed from the samples of TUNER_DELAY_SAMPLES calls ago
 * (0 until then). Limits: TUNER_STROKE_LIMIT_M, TUNER_STROKE_RATE_LIMIT_M_S.
 * theta_rad: the sampled wheelset angle, on which the inner loop closes.
 */
static inline tuner_real_t tuner_step(tuner_state_t *state, tuner_real_t y_m, tuner_real_t beta_rad, tuner_real_t speed_kmh, tuner_real_t theta_rad)
{
    const tuner_gains_t g = tuner_gains_at(speed_kmh);
    const tuner_block_t outer = tuner_block(g.kp1, g.ki1, TUNER_R(1.0), TUNER_R(0.0));
    const tuner_block_t inner = tuner_block(g.kp2, g.ki2, TUNER_R(1.0), TUNER_R(0.0));
    const tuner_block_t feedforward = tuner_block(-(TUNER_R(TUNER_LEVER_FF_M) * TUNER_R(TUNER_TAU_FF_S)), -TUNER_R(TUNER_LEVER_FF_M), g.tau_f_s, TUNER_R(1.0));
    tuner_real_t error;
    tuner_real_t outer_value;
    tuner_real_t command;
    tuner_real_t limited;
    tuner_real_t shift;
    tuner_real_t inner_signal;
    tuner_real_t predicted;
    tuner_real_t upper;
    tuner_real_t lower;
    tuner_real_t rate_step;
    tuner_real_t applied;
    int cut;
    int i;
    error = TUNER_R(0.0) - y_m;
    outer_value = -outer.pole * state->outer_previous_out + outer.current_gain * error + outer.previous_gain * state->outer_previous_in;
    if ((state->cut > 0 && outer_value > state->outer_previous_out) || (state->cut < 0 && outer_value < state->outer_previous_out)) {
        outer_value = state->outer_previous_out;
    }
    state->outer_previous_out = outer_value;
    state->outer_previous_in = error;
    shift = -feedforward.pole * state->feedforward_previous_out + feedforward.current_gain * beta_rad + feedforward.previous_gain * state->feedforward_previous_in;
    state->feedforward_previous_out = shift;
    state->feedforward_previous_in = beta_rad;
    predicted = TUNER_R(TUNER_MODEL_DECAY) * state->model_previous_out + (TUNER_R(1.0) - TUNER_R(TUNER_MODEL_DECAY)) / TUNER_R(TUNER_LEVER_FF_M) * state->model_previous_in;
    state->model_previous_out = predicted;
    state->model_previous_in = state->stroke_delayed_0;
    state->stroke_delayed_0 = shift;
    inner_signal = outer_value + predicted - theta_rad;
    command = -inner.pole * state->inner_previous_out + inner.current_gain * inner_signal + inner.previous_gain * state->inner_previous_in;
    state->inner_previous_out = command;
    state->inner_previous_in = inner_signal;
    command = command + shift;
    upper = TUNER_R(TUNER_STROKE_LIMIT_M);
    lower = -TUNER_R(TUNER_STROKE_LIMIT_M);
    rate_step = TUNER_R(TUNER_STROKE_RATE_LIMIT_M_S) * TUNER_R(TUNER_SAMPLE_TIME_S);
    if (state->command_m + rate_step < upper) {
        upper = state->command_m + rate_step;
    }
    if (state->command_m - rate_step > lower) {
        lower = state->command_m - rate_step;
    }
    limited = command;
    cut = 0;
    if (command > upper) {
        limited = upper;
        cut = 1;
    }
    if (command < lower) {
        limited = lower;
        cut = -1;
    }
    if (cut != 0) {
        state->inner_previous_out = limited - shift;
    }
    state->command_m = limited;
    state->cut = cut;
    applied = state->delayed_m[0];
    for (i = 0; i + 1 < TUNER_DELAY_SAMPLES; ++i) {
        state->delayed_m[i] = state->delayed_m[i + 1];
    }
    state->delayed_m[TUNER_DELAY_SAMPLES - 1] = limited;
    return applied;
}

#endif /* TUNER_SCHEDULE_H */

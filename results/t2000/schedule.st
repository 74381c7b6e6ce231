(* schedule.st: gain schedule of the tram active-steering controller, written by `tuner export`.
   spec: t2000
   spec_sha256: a1c614261869de98c50a71415e495bb03977eba53be550ee5c5a6aa5f5d7762a
   gains_sha256: 7ed217a46c0bca05065f817573614c9ef09d4fde086f7f4ce936ac79b3985c3b
   verdict: met
   tuner check: passed
   tuned by tuner 0.1.0, exported by tuner 0.1.0
   structure: F-PII, topology: cascade
   7 breakpoints (km/h), interpolation: linear, clamped at the ends
   Regenerate rather than edit. *)

TYPE ST_TunerGains :
STRUCT
    kp1 : LREAL;
    ki1 : LREAL;
    kp2 : LREAL;
    ki2 : LREAL;
    tau_f_s : LREAL;
END_STRUCT
END_TYPE

FUNCTION_BLOCK FB_TunerSchedule
VAR_INPUT
    speed_kmh : LREAL; (* vehicle speed, km/h *)
END_VAR
VAR_OUTPUT
    kp1 : LREAL;
    ki1 : LREAL;
    kp2 : LREAL;
    ki2 : LREAL;
    tau_f_s : LREAL;
    gains : ST_TunerGains; (* the same gains as one structure *)
END_VAR
VAR CONSTANT
    (* breakpoints, km/h, strictly increasing *)
    speed_kmh_table : ARRAY[0..6] OF LREAL := [6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0];
    kp1_table : ARRAY[0..6] OF LREAL := [3.1033916283599172, 2.591913071910815, 2.1938416633665714, 1.8904152577396764, 1.6553406011526641, 1.4764791578676792, 1.3412436858364158];
    ki1_table : ARRAY[0..6] OF LREAL := [1.8327076923695493, 1.9990042919975668, 2.148195835015891, 2.2636934123061088, 2.3476148766436955, 2.413794330972078, 2.4716327438050376];
    kp2_table : ARRAY[0..6] OF LREAL := [0.16193679582036463, 0.18033165369145121, 0.19857951458501219, 0.21533357224755276, 0.23016666680256354, 0.24269178879594516, 0.25378337660236738];
    ki2_table : ARRAY[0..6] OF LREAL := [13.680474006614753, 14.816047291687685, 15.857112408241621, 16.748152914870349, 17.525647611383224, 18.263282382069988, 18.926297400409656];
    tau_f_s_table : ARRAY[0..6] OF LREAL := [0.050061128416740687, 0.050043771344311927, 0.050082974396836677, 0.05006900262667386, 0.05007240361542311, 0.050040756814938664, 0.05000000000000001];
END_VAR
VAR
    i : INT;
    lower : INT;
    upper : INT;
    fraction : LREAL;
END_VAR

(* linear between breakpoints, clamped to the first and last outside them *)
lower := 0;
upper := 0;
fraction := 0.0;
IF speed_kmh >= speed_kmh_table[6] THEN
    lower := 6;
    upper := 6;
ELSIF speed_kmh > speed_kmh_table[0] THEN
    FOR i := 1 TO 6 DO
        IF speed_kmh < speed_kmh_table[i] THEN
            upper := i;
            EXIT;
        END_IF;
    END_FOR;
    lower := upper - 1;
    fraction := (speed_kmh - speed_kmh_table[lower]) / (speed_kmh_table[upper] - speed_kmh_table[lower]);
END_IF;
kp1 := kp1_table[lower] + fraction * (kp1_table[upper] - kp1_table[lower]);
ki1 := ki1_table[lower] + fraction * (ki1_table[upper] - ki1_table[lower]);
kp2 := kp2_table[lower] + fraction * (kp2_table[upper] - kp2_table[lower]);
ki2 := ki2_table[lower] + fraction * (ki2_table[upper] - ki2_table[lower]);
tau_f_s := tau_f_s_table[lower] + fraction * (tau_f_s_table[upper] - tau_f_s_table[lower]);
gains.kp1 := kp1;
gains.ki1 := ki1;
gains.kp2 := kp2;
gains.ki2 := ki2;
gains.tau_f_s := tau_f_s;
END_FUNCTION_BLOCK

FUNCTION_BLOCK FB_TunerController
VAR_INPUT
    reset : BOOL; (* TRUE: zero every state first, as tuner_init *)
    y_m : LREAL; (* lateral sensor reading, m, positive to the left *)
    beta_rad : LREAL; (* ideal rear-axle angle, rad *)
    speed_kmh : LREAL; (* measured vehicle speed, km/h: picks the gains, bumpless *)
    theta_rad : LREAL; (* sampled wheelset angle, rad: the inner loop closes on it *)
END_VAR
VAR_OUTPUT
    u_m : LREAL; (* stroke to apply now, m: computed TUNER_DELAY_SAMPLES calls ago *)
END_VAR
VAR CONSTANT
    TUNER_SAMPLE_TIME_S : LREAL := 0.01; (* controller period Ts, s: call tuner_step this often *)
    TUNER_DELAY_SAMPLES : INT := 1; (* computational delay d, periods (inside tuner_step) *)
    TUNER_DISCRETIZATION : STRING := 'backward_euler'; (* of the PI blocks and the feed-forward filter *)
    TUNER_DISCRETIZATION_TUSTIN : INT := 0; (* 1 Tustin, 0 backward Euler *)
    TUNER_STRUCTURE : STRING := 'F-PII'; (* PII, F-PI or F-PII (the paper's section 4) *)
    TUNER_TOPOLOGY : STRING := 'cascade'; (* series: u = C2(C1(e)); cascade: inner loop on theta *)
    TUNER_CASCADE : INT := 1; (* 1: tuner_step takes theta_rad, the inner loop closes on it *)
    TUNER_HAS_INNER_LOOP : INT := 1; (* 1: two PI blocks (kp1, ki1 outer; kp2, ki2 inner) *)
    TUNER_HAS_FEEDFORWARD : INT := 1; (* 1: beta through the feed-forward filter *)
    TUNER_TAU_FF_S : LREAL := 0.023; (* actuator time constant inside the feed-forward, s *)
    TUNER_LEVER_FF_M : LREAL := 0.78000000000000003; (* actuator lever inside the feed-forward, m *)
    TUNER_PREDICTS_ANGLE : INT := 1; (* 1: two-degree-of-freedom cascade, eq. 17 at the stroke and its predicted angle on the inner reference *)
    TUNER_MODEL_DECAY : LREAL := 0.64740539208391101; (* exp(-Ts / tau_ff): the actuator model's angle decay per period *)
    TUNER_REFERENCE_M : LREAL := 0.0; (* lateral reference r, m: the error is e = r - y *)
    TUNER_HAS_STROKE_LIMIT : INT := 1; (* 1: the command is held within the stroke limit *)
    TUNER_STROKE_LIMIT_M : LREAL := 0.14999999999999999; (* largest stroke command, m (actuator.stroke_limit_mm) *)
    TUNER_HAS_STROKE_RATE_LIMIT : INT := 1; (* 1: the command moves at most the rate limit times Ts a period *)
    TUNER_STROKE_RATE_LIMIT_M_S : LREAL := 0.29999999999999999; (* largest command change per period over Ts, m/s (actuator.stroke_rate_limit_mm_s) *)
    TUNER_Y_UNIT : STRING := 'm'; (* lateral sensor reading y, positive to the left *)
    TUNER_BETA_UNIT : STRING := 'rad'; (* ideal rear-axle angle beta set by the track, the measured disturbance *)
    TUNER_THETA_UNIT : STRING := 'rad'; (* wheelset angle theta (cascade only: the inner loop closes on it) *)
    TUNER_U_UNIT : STRING := 'm'; (* actuator stroke command u (at rest the wheelset angle is u / L) *)
    TUNER_Y_POSITIVE : STRING := 'left'; (* sign of y: positive to the left *)
END_VAR
VAR
    schedule : FB_TunerSchedule;
    outer_previous_out : LREAL; (* the outer block's previous output *)
    outer_previous_in : LREAL; (* the outer block's previous input *)
    inner_previous_out : LREAL; (* the inner block's previous output *)
    inner_previous_in : LREAL; (* the inner block's previous input *)
    feedforward_previous_out : LREAL; (* the feedforward block's previous output *)
    feedforward_previous_in : LREAL; (* the feedforward block's previous input *)
    model_previous_out : LREAL; (* the actuator model's previous angle, rad *)
    model_previous_in : LREAL; (* the feed-forward stroke the model last took, m *)
    stroke_delayed_0 : LREAL; (* a feed-forward stroke 1 periods old, m *)
    command_m : LREAL; (* the previous limited command, m *)
    cut : INT; (* +1 / -1: the previous command was cut from above / below; 0: not cut *)
    delayed_m : ARRAY[0..1] OF LREAL; (* commands not yet applied, oldest first *)
    b1 : LREAL;
    b0 : LREAL;
    a1 : LREAL;
    a0 : LREAL;
    n1 : LREAL;
    n0 : LREAL;
    m1 : LREAL;
    m0 : LREAL;
    outer_pole : LREAL;
    outer_current_gain : LREAL;
    outer_previous_gain : LREAL;
    inner_pole : LREAL;
    inner_current_gain : LREAL;
    inner_previous_gain : LREAL;
    feedforward_pole : LREAL;
    feedforward_current_gain : LREAL;
    feedforward_previous_gain : LREAL;
    error : LREAL;
    outer_value : LREAL;
    command : LREAL;
    limited : LREAL;
    shift : LREAL;
    inner_signal : LREAL;
    predicted : LREAL;
    upper : LREAL;
    lower : LREAL;
    rate_step : LREAL;
    cut : INT;
    i : INT;
END_VAR

IF reset THEN
    outer_previous_out := 0.0;
    outer_previous_in := 0.0;
    inner_previous_out := 0.0;
    inner_previous_in := 0.0;
    feedforward_previous_out := 0.0;
    feedforward_previous_in := 0.0;
    model_previous_out := 0.0;
    model_previous_in := 0.0;
    stroke_delayed_0 := 0.0;
    command_m := 0.0;
    cut := 0;
    FOR i := 0 TO 1 DO
        delayed_m[i] := 0.0;
    END_FOR;
END_IF;
schedule(speed_kmh := speed_kmh);
b1 := schedule.kp1;
b0 := schedule.ki1;
a1 := 1.0;
a0 := 0.0;
n1 := b1 + b0 * TUNER_SAMPLE_TIME_S;
n0 := -b1;
m1 := a1 + a0 * TUNER_SAMPLE_TIME_S;
m0 := -a1;
outer_pole := m0 / m1;
outer_current_gain := n1 / m1;
outer_previous_gain := n0 / m1;
b1 := schedule.kp2;
b0 := schedule.ki2;
a1 := 1.0;
a0 := 0.0;
n1 := b1 + b0 * TUNER_SAMPLE_TIME_S;
n0 := -b1;
m1 := a1 + a0 * TUNER_SAMPLE_TIME_S;
m0 := -a1;
inner_pole := m0 / m1;
inner_current_gain := n1 / m1;
inner_previous_gain := n0 / m1;
b1 := -(TUNER_LEVER_FF_M * TUNER_TAU_FF_S);
b0 := -TUNER_LEVER_FF_M;
a1 := schedule.tau_f_s;
a0 := 1.0;
n1 := b1 + b0 * TUNER_SAMPLE_TIME_S;
n0 := -b1;
m1 := a1 + a0 * TUNER_SAMPLE_TIME_S;
m0 := -a1;
feedforward_pole := m0 / m1;
feedforward_current_gain := n1 / m1;
feedforward_previous_gain := n0 / m1;
error := 0.0 - y_m;
outer_value := -outer_pole * outer_previous_out + outer_current_gain * error + outer_previous_gain * outer_previous_in;
IF (cut > 0 AND outer_value > outer_previous_out) OR (cut < 0 AND outer_value < outer_previous_out) THEN
    outer_value := outer_previous_out;
END_IF;
outer_previous_out := outer_value;
outer_previous_in := error;
shift := -feedforward_pole * feedforward_previous_out + feedforward_current_gain * beta_rad + feedforward_previous_gain * feedforward_previous_in;
feedforward_previous_out := shift;
feedforward_previous_in := beta_rad;
predicted := TUNER_MODEL_DECAY * model_previous_out + (1.0 - TUNER_MODEL_DECAY) / TUNER_LEVER_FF_M * model_previous_in;
model_previous_out := predicted;
model_previous_in := stroke_delayed_0;
stroke_delayed_0 := shift;
inner_signal := outer_value + predicted - theta_rad;
command := -inner_pole * inner_previous_out + inner_current_gain * inner_signal + inner_previous_gain * inner_previous_in;
inner_previous_out := command;
inner_previous_in := inner_signal;
command := command + shift;
upper := TUNER_STROKE_LIMIT_M;
lower := -TUNER_STROKE_LIMIT_M;
rate_step := TUNER_STROKE_RATE_LIMIT_M_S * TUNER_SAMPLE_TIME_S;
IF command_m + rate_step < upper THEN
    upper := command_m + rate_step;
END_IF;
IF command_m - rate_step > lower THEN
    lower := command_m - rate_step;
END_IF;
limited := command;
cut := 0;
IF command > upper THEN
    limited := upper;
    cut := 1;
END_IF;
IF command < lower THEN
    limited := lower;
    cut := -1;
END_IF;
IF cut <> 0 THEN
    inner_previous_out := limited - shift;
END_IF;
command_m := limited;
cut := cut;
u_m := delayed_m[0];
delayed_m[0] := limited;
END_FUNCTION_BLOCK

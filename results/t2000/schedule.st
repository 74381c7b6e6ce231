(* schedule.st: gain schedule of the tram active-steering controller, written by `tuner export`.
   spec: t2000
   spec_sha256: 446ea51f7ae2e2a8330834adbdf1d5708c033a6bde9515e0a60c568705e91e15
   tuned by tuner 0.1.0, exported by tuner 0.1.0
   structure: F-PII, topology: series
   10 breakpoints (km/h), interpolation: linear, clamped at the ends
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
    speed_kmh_table : ARRAY[0..9] OF LREAL := [6.0, 7.5999999999999996, 8.0, 8.8000000000000007, 10.0, 10.4, 12.0, 14.0, 16.0, 18.0];
    kp1_table : ARRAY[0..9] OF LREAL := [2.652500098, 2.5161214570000001, 2.4914959259999998, 2.451765645, 2.3638862189999998, 2.338689064, 2.2610232620000001, 2.182915113, 2.1541511280000001, 2.1405427760000002];
    ki1_table : ARRAY[0..9] OF LREAL := [0.001000011677, 0.0010000008399999999, 0.0010000007510000001, 0.0010000006950000001, 0.001000000591, 0.001000000714, 0.0010000106150000001, 0.0010000153480000001, 0.0010000126310000001, 0.001000000331];
    kp2_table : ARRAY[0..9] OF LREAL := [0.90953497819999995, 0.94908377440000002, 0.95580300539999996, 0.9657478773, 0.99651777770000005, 1.0055544709999999, 1.0315646999999999, 1.058161269, 1.063529003, 1.064490814];
    ki2_table : ARRAY[0..9] OF LREAL := [7.4786301069999999, 8.3259694389999996, 8.5425008719999997, 8.9600222620000007, 9.3434564790000003, 9.4546605679999995, 9.9331014329999991, 10.4207333, 10.6514755, 10.77774058];
    tau_f_s_table : ARRAY[0..9] OF LREAL := [0.050000485140000002, 0.050000005960000003, 0.050000005780000002, 0.050000005860000002, 0.050000005780000002, 0.050000005960000003, 0.050000445560000002, 0.050000638440000002, 0.050000528959999999, 0.050000005870000003];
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
IF speed_kmh >= speed_kmh_table[9] THEN
    lower := 9;
    upper := 9;
ELSIF speed_kmh > speed_kmh_table[0] THEN
    FOR i := 1 TO 9 DO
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

(* schedule.st: gain schedule of the tram active-steering controller, written by `tuner export`.
   spec: t2000
   spec_sha256: 446ea51f7ae2e2a8330834adbdf1d5708c033a6bde9515e0a60c568705e91e15
   tuned by tuner 0.1.0, exported by tuner 0.1.0
   structure: F-PII, topology: series
   13 breakpoints (km/h), interpolation: linear, clamped at the ends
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
    speed_kmh_table : ARRAY[0..12] OF LREAL := [6.0, 7.5999999999999996, 8.0, 9.1999999999999993, 10.0, 10.800000000000001, 12.0, 12.800000000000001, 14.0, 15.6, 16.0, 17.199999999999999, 18.0];
    kp1_table : ARRAY[0..12] OF LREAL := [2.6155795890000002, 2.4902810139999998, 2.4758228500000001, 2.4017666520000001, 2.3300865970000002, 2.2997775470000001, 2.2543336699999998, 2.2148997439999998, 2.180161166, 2.1459623300000001, 2.1369274580000002, 2.122516289, 2.1225131689999999];
    ki1_table : ARRAY[0..12] OF LREAL := [0.001000006526, 0.001000000755, 0.0010000007279999999, 0.0010000006320000001, 0.001000000554, 0.001000000495, 0.0010000004599999999, 0.0010000004160000001, 0.0010000054120000001, 0.0010000042200000001, 0.001000000331, 0.0010000003080000001, 0.0010000003090000001];
    kp2_table : ARRAY[0..12] OF LREAL := [0.92466548979999996, 0.96060548099999998, 0.96291063070000005, 0.98555341370000005, 1.013746094, 1.022197464, 1.0361958019999999, 1.0516390600000001, 1.062174663, 1.070440461, 1.073031208, 1.075702642, 1.075703029];
    ki2_table : ARRAY[0..12] OF LREAL := [7.3376569570000001, 8.2332013130000004, 8.4840436070000003, 9.0195411780000008, 9.1901460729999993, 9.4835315090000005, 9.8287020680000001, 9.9483776410000004, 10.173015299999999, 10.42985689, 10.468723499999999, 10.66131695, 10.661376150000001];
    tau_f_s_table : ARRAY[0..12] OF LREAL := [0.050000257059999997, 0.050000002799999999, 0.050000002740000001, 0.050000002770000003, 0.050000002770000003, 0.050000002770000003, 0.050000002760000002, 0.050000002799999999, 0.050000167739999997, 0.050000002799999999, 0.050000002750000001, 0.050000002770000003, 0.050000002770000003];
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
IF speed_kmh >= speed_kmh_table[12] THEN
    lower := 12;
    upper := 12;
ELSIF speed_kmh > speed_kmh_table[0] THEN
    FOR i := 1 TO 12 DO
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

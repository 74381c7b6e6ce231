(* schedule.st: gain schedule of the tram active-steering controller, written by `tuner export`.
   spec: t2000
   spec_sha256: 13a26e904401bf84f9f9bd9882952d9e1141a56397e1c4afc7ba2dbb891d18c6
   tuned by tuner 0.1.0, exported by tuner 0.1.0
   structure: F-PII, topology: series
   8 breakpoints (km/h), interpolation: linear, clamped at the ends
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
    speed_kmh_table : ARRAY[0..7] OF LREAL := [6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 17.600000000000001, 18.0];
    kp1_table : ARRAY[0..7] OF LREAL := [2.4830288249999999, 3.5343508520000002, 3.9412831740000001, 3.7543409059999999, 3.6066279720000001, 3.4411149920000002, 3.2980106010000001, 3.2860544909999998];
    ki1_table : ARRAY[0..7] OF LREAL := [2.5323753409999998, 0.01527198647, 0.001516905123, 0.001000000002, 0.001000000013, 0.001000102247, 0.001000001901, 0.0010000018270000001];
    kp2_table : ARRAY[0..7] OF LREAL := [0.82744887229999997, 0.52033995089999996, 0.44914970279999999, 0.47887105060000001, 0.50386824330000002, 0.53602182180000002, 0.56756124559999999, 0.57481636020000004];
    ki2_table : ARRAY[0..7] OF LREAL := [11.900064070000001, 14.575015499999999, 16.20134071, 16.66204595, 16.712378569999998, 16.484021479999999, 16.202172010000002, 16.126429550000001];
    tau_f_s_table : ARRAY[0..7] OF LREAL := [0.1122246292, 0.67961632270000005, 1.369394486, 1.3389173029999999, 1.187372782, 1.0184378300000001, 0.91170956619999999, 0.88649936600000001];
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
IF speed_kmh >= speed_kmh_table[7] THEN
    lower := 7;
    upper := 7;
ELSIF speed_kmh > speed_kmh_table[0] THEN
    FOR i := 1 TO 7 DO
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

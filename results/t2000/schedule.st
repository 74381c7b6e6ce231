(* schedule.st: gain schedule of the tram active-steering controller, written by `tuner export`.
   spec: t2000
   spec_sha256: 446ea51f7ae2e2a8330834adbdf1d5708c033a6bde9515e0a60c568705e91e15
   tuned by tuner 0.1.0, exported by tuner 0.1.0
   structure: F-PII, topology: series
   12 breakpoints (km/h), interpolation: linear, clamped at the ends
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
    speed_kmh_table : ARRAY[0..11] OF LREAL := [6.0, 8.0, 10.0, 11.6, 12.0, 13.6, 14.0, 14.4, 16.0, 16.399999999999999, 17.68, 18.0];
    kp1_table : ARRAY[0..11] OF LREAL := [2.866524681, 3.9688831819999999, 4.1779311010000004, 3.9497964049999998, 3.8953667539999999, 3.695239258, 3.6493080550000001, 3.6049104590000001, 3.4414761980000002, 3.403875776, 3.2913017259999999, 3.2860256460000001];
    ki1_table : ARRAY[0..11] OF LREAL := [0.0010000318360000001, 0.0010000310830000001, 0.001000022362, 0.0010000011059999999, 0.001000001045, 0.001000000868, 0.0010000008439999999, 0.001000000813, 0.0010000006960000001, 0.0010000006719999999, 0.001000000602, 0.001000000601];
    kp2_table : ARRAY[0..11] OF LREAL := [0.80419554689999995, 0.46430175140000002, 0.41278729710000001, 0.4421998399, 0.4510813716, 0.4859591171, 0.49450303350000002, 0.50296571980000004, 0.53596670899999999, 0.54399504070000004, 0.56909764470000002, 0.57482769609999995];
    ki2_table : ARRAY[0..11] OF LREAL := [8.1176320200000003, 13.68380355, 16.531515120000002, 16.823279930000002, 16.82105039, 16.752878920000001, 16.721305210000001, 16.684118909999999, 16.482350719999999, 16.419373190000002, 16.186458389999999, 16.126164540000001];
    tau_f_s_table : ARRAY[0..11] OF LREAL := [0.08430166804, 0.8934114393, 1.635853725, 1.4200482510000001, 1.37336503, 1.2109388780000001, 1.173664359, 1.1393974149999999, 1.0184278170000001, 0.98830521790000003, 0.90743761270000001, 0.88649290270000003];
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
IF speed_kmh >= speed_kmh_table[11] THEN
    lower := 11;
    upper := 11;
ELSIF speed_kmh > speed_kmh_table[0] THEN
    FOR i := 1 TO 11 DO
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

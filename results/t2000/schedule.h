/* schedule.h: gain schedule of the tram active-steering controller, written by `tuner export`.
 * spec: t2000
 * spec_sha256: 446ea51f7ae2e2a8330834adbdf1d5708c033a6bde9515e0a60c568705e91e15
 * tuned by tuner 0.1.0, exported by tuner 0.1.0
 * structure: F-PII, topology: series
 * 13 breakpoints (km/h), interpolation: linear, clamped at the ends
 * Regenerate rather than edit. */
#ifndef TUNER_SCHEDULE_H
#define TUNER_SCHEDULE_H

#define TUNER_SCHEDULE_POINTS 13

/* breakpoints, km/h, strictly increasing */
static const double tuner_speed_kmh[TUNER_SCHEDULE_POINTS] = {6.0, 7.5999999999999996, 8.0, 9.1999999999999993, 10.0, 10.800000000000001, 12.0, 12.800000000000001, 14.0, 15.6, 16.0, 17.199999999999999, 18.0};
static const double tuner_kp1[TUNER_SCHEDULE_POINTS] = {2.6155795890000002, 2.4902810139999998, 2.4758228500000001, 2.4017666520000001, 2.3300865970000002, 2.2997775470000001, 2.2543336699999998, 2.2148997439999998, 2.180161166, 2.1459623300000001, 2.1369274580000002, 2.122516289, 2.1225131689999999};
static const double tuner_ki1[TUNER_SCHEDULE_POINTS] = {0.001000006526, 0.001000000755, 0.0010000007279999999, 0.0010000006320000001, 0.001000000554, 0.001000000495, 0.0010000004599999999, 0.0010000004160000001, 0.0010000054120000001, 0.0010000042200000001, 0.001000000331, 0.0010000003080000001, 0.0010000003090000001};
static const double tuner_kp2[TUNER_SCHEDULE_POINTS] = {0.92466548979999996, 0.96060548099999998, 0.96291063070000005, 0.98555341370000005, 1.013746094, 1.022197464, 1.0361958019999999, 1.0516390600000001, 1.062174663, 1.070440461, 1.073031208, 1.075702642, 1.075703029};
static const double tuner_ki2[TUNER_SCHEDULE_POINTS] = {7.3376569570000001, 8.2332013130000004, 8.4840436070000003, 9.0195411780000008, 9.1901460729999993, 9.4835315090000005, 9.8287020680000001, 9.9483776410000004, 10.173015299999999, 10.42985689, 10.468723499999999, 10.66131695, 10.661376150000001};
static const double tuner_tau_f_s[TUNER_SCHEDULE_POINTS] = {0.050000257059999997, 0.050000002799999999, 0.050000002740000001, 0.050000002770000003, 0.050000002770000003, 0.050000002770000003, 0.050000002760000002, 0.050000002799999999, 0.050000167739999997, 0.050000002799999999, 0.050000002750000001, 0.050000002770000003, 0.050000002770000003};

typedef struct {
    double kp1;
    double ki1;
    double kp2;
    double ki2;
    double tau_f_s;
} tuner_gains_t;

/* The gains at speed_kmh (km/h): linear between breakpoints, clamped to the first and
 * last breakpoint outside them (a speed that is not a number gets the first). */
static inline tuner_gains_t tuner_gains_at(double speed_kmh)
{
    tuner_gains_t gains;
    int lower = 0;
    int upper = 0;
    double fraction = 0.0;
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

#endif /* TUNER_SCHEDULE_H */

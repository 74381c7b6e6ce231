/* schedule.h: gain schedule of the tram active-steering controller, written by `tuner export`.
 * spec: t2000
 * spec_sha256: 446ea51f7ae2e2a8330834adbdf1d5708c033a6bde9515e0a60c568705e91e15
 * tuned by tuner 0.1.0, exported by tuner 0.1.0
 * structure: F-PII, topology: series
 * 10 breakpoints (km/h), interpolation: linear, clamped at the ends
 * Regenerate rather than edit. */
#ifndef TUNER_SCHEDULE_H
#define TUNER_SCHEDULE_H

#define TUNER_SCHEDULE_POINTS 10

/* breakpoints, km/h, strictly increasing */
static const double tuner_speed_kmh[TUNER_SCHEDULE_POINTS] = {6.0, 7.5999999999999996, 8.0, 8.8000000000000007, 10.0, 10.4, 12.0, 14.0, 16.0, 18.0};
static const double tuner_kp1[TUNER_SCHEDULE_POINTS] = {2.652500098, 2.5161214570000001, 2.4914959259999998, 2.451765645, 2.3638862189999998, 2.338689064, 2.2610232620000001, 2.182915113, 2.1541511280000001, 2.1405427760000002};
static const double tuner_ki1[TUNER_SCHEDULE_POINTS] = {0.001000011677, 0.0010000008399999999, 0.0010000007510000001, 0.0010000006950000001, 0.001000000591, 0.001000000714, 0.0010000106150000001, 0.0010000153480000001, 0.0010000126310000001, 0.001000000331};
static const double tuner_kp2[TUNER_SCHEDULE_POINTS] = {0.90953497819999995, 0.94908377440000002, 0.95580300539999996, 0.9657478773, 0.99651777770000005, 1.0055544709999999, 1.0315646999999999, 1.058161269, 1.063529003, 1.064490814};
static const double tuner_ki2[TUNER_SCHEDULE_POINTS] = {7.4786301069999999, 8.3259694389999996, 8.5425008719999997, 8.9600222620000007, 9.3434564790000003, 9.4546605679999995, 9.9331014329999991, 10.4207333, 10.6514755, 10.77774058};
static const double tuner_tau_f_s[TUNER_SCHEDULE_POINTS] = {0.050000485140000002, 0.050000005960000003, 0.050000005780000002, 0.050000005860000002, 0.050000005780000002, 0.050000005960000003, 0.050000445560000002, 0.050000638440000002, 0.050000528959999999, 0.050000005870000003};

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

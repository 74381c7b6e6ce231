/* schedule.h: gain schedule of the tram active-steering controller, written by `tuner export`.
 * spec: t2000
 * spec_sha256: 446ea51f7ae2e2a8330834adbdf1d5708c033a6bde9515e0a60c568705e91e15
 * tuned by tuner 0.1.0, exported by tuner 0.1.0
 * structure: F-PII, topology: series
 * 12 breakpoints (km/h), interpolation: linear, clamped at the ends
 * Regenerate rather than edit. */
#ifndef TUNER_SCHEDULE_H
#define TUNER_SCHEDULE_H

#define TUNER_SCHEDULE_POINTS 12

/* breakpoints, km/h, strictly increasing */
static const double tuner_speed_kmh[TUNER_SCHEDULE_POINTS] = {6.0, 8.0, 10.0, 11.6, 12.0, 13.6, 14.0, 14.4, 16.0, 16.399999999999999, 17.68, 18.0};
static const double tuner_kp1[TUNER_SCHEDULE_POINTS] = {2.866524681, 3.9688831819999999, 4.1779311010000004, 3.9497964049999998, 3.8953667539999999, 3.695239258, 3.6493080550000001, 3.6049104590000001, 3.4414761980000002, 3.403875776, 3.2913017259999999, 3.2860256460000001};
static const double tuner_ki1[TUNER_SCHEDULE_POINTS] = {0.0010000318360000001, 0.0010000310830000001, 0.001000022362, 0.0010000011059999999, 0.001000001045, 0.001000000868, 0.0010000008439999999, 0.001000000813, 0.0010000006960000001, 0.0010000006719999999, 0.001000000602, 0.001000000601};
static const double tuner_kp2[TUNER_SCHEDULE_POINTS] = {0.80419554689999995, 0.46430175140000002, 0.41278729710000001, 0.4421998399, 0.4510813716, 0.4859591171, 0.49450303350000002, 0.50296571980000004, 0.53596670899999999, 0.54399504070000004, 0.56909764470000002, 0.57482769609999995};
static const double tuner_ki2[TUNER_SCHEDULE_POINTS] = {8.1176320200000003, 13.68380355, 16.531515120000002, 16.823279930000002, 16.82105039, 16.752878920000001, 16.721305210000001, 16.684118909999999, 16.482350719999999, 16.419373190000002, 16.186458389999999, 16.126164540000001};
static const double tuner_tau_f_s[TUNER_SCHEDULE_POINTS] = {0.08430166804, 0.8934114393, 1.635853725, 1.4200482510000001, 1.37336503, 1.2109388780000001, 1.173664359, 1.1393974149999999, 1.0184278170000001, 0.98830521790000003, 0.90743761270000001, 0.88649290270000003};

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

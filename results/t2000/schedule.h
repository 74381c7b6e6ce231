/* schedule.h: gain schedule of the tram active-steering controller, written by `tuner export`.
 * spec: t2000
 * spec_sha256: 13a26e904401bf84f9f9bd9882952d9e1141a56397e1c4afc7ba2dbb891d18c6
 * tuned by tuner 0.1.0, exported by tuner 0.1.0
 * structure: F-PII, topology: series
 * 8 breakpoints (km/h), interpolation: linear, clamped at the ends
 * Regenerate rather than edit. */
#ifndef TUNER_SCHEDULE_H
#define TUNER_SCHEDULE_H

#define TUNER_SCHEDULE_POINTS 8

/* breakpoints, km/h, strictly increasing */
static const double tuner_speed_kmh[TUNER_SCHEDULE_POINTS] = {6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 17.600000000000001, 18.0};
static const double tuner_kp1[TUNER_SCHEDULE_POINTS] = {2.4830288249999999, 3.5343508520000002, 3.9412831740000001, 3.7543409059999999, 3.6066279720000001, 3.4411149920000002, 3.2980106010000001, 3.2860544909999998};
static const double tuner_ki1[TUNER_SCHEDULE_POINTS] = {2.5323753409999998, 0.01527198647, 0.001516905123, 0.001000000002, 0.001000000013, 0.001000102247, 0.001000001901, 0.0010000018270000001};
static const double tuner_kp2[TUNER_SCHEDULE_POINTS] = {0.82744887229999997, 0.52033995089999996, 0.44914970279999999, 0.47887105060000001, 0.50386824330000002, 0.53602182180000002, 0.56756124559999999, 0.57481636020000004};
static const double tuner_ki2[TUNER_SCHEDULE_POINTS] = {11.900064070000001, 14.575015499999999, 16.20134071, 16.66204595, 16.712378569999998, 16.484021479999999, 16.202172010000002, 16.126429550000001};
static const double tuner_tau_f_s[TUNER_SCHEDULE_POINTS] = {0.1122246292, 0.67961632270000005, 1.369394486, 1.3389173029999999, 1.187372782, 1.0184378300000001, 0.91170956619999999, 0.88649936600000001};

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

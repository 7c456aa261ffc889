/* estimate.h: the state estimator between the sensors and the control laws (docs/control.md, "Estimation").
 *
 * One observer per sensor channel, in the sensor frame (hal.h: the IMU's phi_a, the encoder's q), so each
 * channel's gains match its sensor whatever gripper holds the bar. Per tick: predict angle and rate with the
 * model's acceleration for the torque in force, then correct with the sample, which is `age` old: its angle is
 * compared with the estimate taken back by age, its rate likewise. Gains: ka on the angle from the angle
 * innovation, kb (per tick) on the rate from the angle innovation, kc on the rate from the rate innovation,
 * each scaled down as the channel's own innovations show its sensor to be noisy (estimate.c). */
#ifndef RICOCHET_ESTIMATE_H
#define RICOCHET_ESTIMATE_H

#include <stdbool.h>

typedef struct {
    float ang, rate;
    float ka, kb, kc;         /* gains at their largest */
    float va, vr;             /* running noise variance of the angle and rate samples (from the innovations'
                               * tick-to-tick changes) */
    float ma, mr;             /* the last innovations */
    float acc_prev;           /* the model's acceleration a tick ago (the prediction's second order) */
} rc_obs_chan_t;

typedef struct {
    rc_obs_chan_t ch[2];   /* [0]: phi_a (IMU), [1]: q (encoder) */
    bool init;
    bool acc_fresh;        /* acc_prev is from another dynamics (just released, just caught): not used once */
} rc_est_t;

/* Default gains (docs/control.md), no state yet: the first step takes the sample as it is. */
void rc_est_init(rc_est_t *e);
/* z = (phi_a, dphi_a, q, dq) as sampled, acc = (phi_a'', q'') of the model for the torque in force. */
void rc_est_step(rc_est_t *e, const float z[4], const float acc[2], float age, float dt);
/* Rates taken from the sample as they are (after an impact, when the model's prediction does not hold). */
void rc_est_take_rates(rc_est_t *e, const float z[4]);
/* Variance of the rate estimates' error, (rad/s)^2, the mean over both channels: each channel's rate
 * innovations through its effective gain (a first-order filter of gain g passes g / (2 - g) of the variance). */
float rc_est_rate_var(const rc_est_t *e);
/* The same for one channel: 0 link a (the IMU), 1 the shoulder (the encoder). */
float rc_est_chan_rate_var(const rc_est_t *e, int i);
/* The angle samples' noise variance, rad^2: both channels' running mean squared angle innovations. */
float rc_est_angle_var(const rc_est_t *e);
/* The link-a rate sensor's (the gyro's) noise variance per sample, (rad/s)^2. */
float rc_est_gyro_var(const rc_est_t *e);
/* The dynamics changed (release: hanging -> flight): the next prediction does not extrapolate the old
 * accelerations. */
void rc_est_new_dynamics(rc_est_t *e);

#endif

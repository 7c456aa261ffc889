/* estimate.c: per-channel observers with model feed-forward (estimate.h). */
#include "ricochet/estimate.h"
#include "ricochet/model.h"
#include <math.h>

#define JUMP_ANG 0.1f   /* rad: an angle innovation this large is a jump, not noise (IMU noise: mrad) */
#define JUMP_RATE 3.0f  /* rad/s: likewise for a rate (a 14-bit encoder differenced at 1 kHz: < 0.4 rad/s) */

/* Gains at their largest (clean sensors: the sample is nearly the state) and the noise levels at which they
 * halve: each channel keeps a running estimate of its sensor's noise variance (from the innovations' tick-to-tick
 * changes, rc_est_step) and scales its gains by 1 / (1 + variance / level), a steady-state Kalman gain's shape
 * without the matrices. Clean samples (exact rates,
 * a model a little off) keep the estimate on the sample; 2 mrad / 0.05 rad/s of IMU noise or a differenced
 * 14-bit encoder turn the gains down to a few per cent, where the model's prediction carries the state. */
static const rc_obs_chan_t DEFAULTS[2] = {
    {0.0f, 0.0f, 0.1f, 0.002f, 1.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f},
    {0.0f, 0.0f, 0.5f, 0.05f, 1.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f},
};
#define VA0 (5e-4f * 5e-4f)   /* rad^2: angle innovation variance at which the angle gains halve */
#define VR0 (0.015f * 0.015f) /* (rad/s)^2: the same for the rate gain (0.02: noise class 189/200; 0.015: 195;
                               * 0.01: 197 but the realistic profile 81 against 109-114, its model errors) */
#define V_EMA 0.01f           /* weight of each new squared innovation (about 100 ticks) */

void rc_est_init(rc_est_t *e)
{
    e->ch[0] = DEFAULTS[0];
    e->ch[1] = DEFAULTS[1];
    e->init = false;
    e->acc_fresh = true;
}

float rc_est_chan_rate_var(const rc_est_t *e, int i)
{
    const rc_obs_chan_t *c = &e->ch[i];
    const float g = c->kc / (1.0f + c->vr / VR0);
    return 0.5f * c->vr * g / (2.0f - g);
}

float rc_est_rate_var(const rc_est_t *e)
{
    return rc_est_chan_rate_var(e, 0) + rc_est_chan_rate_var(e, 1);
}

float rc_est_angle_var(const rc_est_t *e)
{
    return e->ch[0].va + e->ch[1].va;
}

float rc_est_gyro_var(const rc_est_t *e)
{
    return e->ch[0].vr;
}

void rc_est_new_dynamics(rc_est_t *e)
{
    e->acc_fresh = true;
}

void rc_est_take_rates(rc_est_t *e, const float z[4])
{
    e->ch[0].rate = z[1];
    e->ch[1].rate = z[3];
    e->acc_fresh = true;
}

void rc_est_step(rc_est_t *e, const float z[4], const float acc[2], float age, float dt)
{
    if (!e->init) {
        for (int i = 0; i < 2; i++) {
            e->ch[i].ang = z[2 * i] + z[2 * i + 1] * age;
            e->ch[i].rate = z[2 * i + 1] + acc[i] * age;
            e->ch[i].acc_prev = acc[i];
        }
        e->init = true;
        e->acc_fresh = false;
        return;
    }
    for (int i = 0; i < 2; i++) {
        rc_obs_chan_t *c = &e->ch[i];
        /* acc[i] is the acceleration at the start of this tick; with the one before it, its change over the
         * tick (second order); the old dynamics' acceleration is no guide across a release or an impact */
        const float ap = e->acc_fresh ? acc[i] : c->acc_prev;
        const float am = 1.5f * acc[i] - 0.5f * ap;
        c->acc_prev = acc[i];
        c->ang += (c->rate + dt * (acc[i] * (1.0f / 6.0f) + am * (1.0f / 3.0f))) * dt;
        c->rate += am * dt;
        /* what the sensor saw, age ago, according to the estimate */
        const float ang_then = c->ang - (c->rate - 0.5f * acc[i] * age) * age;
        const float rate_then = c->rate - acc[i] * age;
        float ea = z[2 * i] - ang_then;
        const float er = z[2 * i + 1] - rate_then;
        if (ea > 3.14159265f || ea < -3.14159265f) /* an IMU that wraps its angle */
            ea = rc_wrap_pi(ea);
        if (fabsf(ea) > JUMP_ANG || fabsf(er) > JUMP_RATE) {
            /* far beyond any sensor noise: the state jumped (an impact the phase machine did not see, a robot
             * set down by hand); the sample is the best estimate */
            c->ang = z[2 * i] + z[2 * i + 1] * age;
            c->rate = z[2 * i + 1] + acc[i] * age;
            c->acc_prev = acc[i];
            continue;
        }
        /* the sensor's noise from the innovations' tick-to-tick changes (half their mean square is the noise
         * variance for white noise): noise turns the gains down; an offset (an estimate that is off after an
         * impact) changes them once and must not, or it would keep itself. Each change counts at most ten
         * times the present variance, so one step cannot swamp it. */
        const float da = ea - c->ma, dr = er - c->mr;
        c->ma = ea;
        c->mr = er;
        const float qa = 0.5f * da * da, qr = 0.5f * dr * dr;
        const float qa_max = 10.0f * c->va + 0.01f * VA0, qr_max = 10.0f * c->vr + 0.01f * VR0;
        c->va += V_EMA * ((qa < qa_max ? qa : qa_max) - c->va);
        c->vr += V_EMA * ((qr < qr_max ? qr : qr_max) - c->vr);
        const float sa = 1.0f / (1.0f + c->va / VA0), sr = 1.0f / (1.0f + c->vr / VR0);
        c->ang += sa * c->ka * ea;
        c->rate += sa * c->kb * ea / dt + sr * c->kc * er;
    }
    e->acc_fresh = false;
}

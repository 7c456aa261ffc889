/* model.c: the reduced two-link model (model.h), parameters from the generated robot_params.h. */
#include <math.h>
#include "ricochet/fmath.h"
#include "ricochet/model.h"
#include "robot_params.h"

#define RC_PI 3.14159265358979f

float rc_wrap_pi(float a)
{
    const float two_pi = 2.0f * RC_PI;
    if (!(a > -1e6f && a < 1e6f)) /* NaN or absurd: leave it for the sensor check */
        return a;
    a -= two_pi * floorf((a + RC_PI) / two_pi);
    if (a > RC_PI) a -= two_pi; /* rounding at the edges */
    if (a <= -RC_PI) a += two_pi;
    return a;
}

void rc_model_make(rc_model_t *m, float m1, float m2, float l1, float l2, float lc1, float lc2, float I1,
                   float I2, float g)
{
    m->m1 = m1; m->m2 = m2; m->l1 = l1; m->l2 = l2; m->lc1 = lc1; m->lc2 = lc2; m->I1 = I1; m->I2 = I2;
    m->g = g;
    m->M = m1 + m2;
    m->P = m1 * lc1 + m2 * l1;
    m->Q = m2 * lc2;
    /* (5), c2 corrected: M (I1 + I2) + m1 m2 ((l1 - lc1)^2 + lc2^2) (docs/control.md) */
    const float a = l1 - lc1;
    m->c1 = 1.0f / m->M;
    m->c2 = m->M * (I1 + I2) + m1 * m2 * (a * a + lc2 * lc2);
    m->c3 = 2.0f * m1 * m2 * a * lc2;
    m->c4 = m->M * I2 + m1 * m2 * lc2 * lc2;
    m->c5 = m1 * m2 * a * lc2;
    m->tip_a = l1 - m->P / m->M;
    m->tip_b = l2 - m->Q / m->M;
    /* hanging: the paper's omegas */
    const float w1 = I1 + m1 * lc1 * lc1 + m2 * l1 * l1;
    const float w2 = I2 + m2 * lc2 * lc2;
    m->hang.A = w1 + w2;
    m->hang.B = m2 * l1 * lc2;
    m->hang.C = w2;
    m->hang.W4 = m->P;
    m->hang.W5 = m->Q;
    m->hang.g = g;
    /* ballistic flight: rotation about the CoM */
    m->fly.A = m->c1 * m->c2;
    m->fly.B = m->c1 * m->c5;
    m->fly.C = m->c1 * m->c4;
    m->fly.W4 = 0.0f;
    m->fly.W5 = 0.0f;
    m->fly.g = g;
}

void rc_model_init(rc_model_t *m, bool swapped)
{
    const float m1 = (float)RC_ROBOT_M1, m2 = (float)RC_ROBOT_M2;
    const float l1 = (float)RC_ROBOT_L1, l2 = (float)RC_ROBOT_L2;
    const float lc1 = (float)RC_ROBOT_LC1, lc2 = (float)RC_ROBOT_LC2;
    const float I1 = (float)RC_ROBOT_I1, I2 = (float)RC_ROBOT_I2;
    if (!swapped)
        rc_model_make(m, m1, m2, l1, l2, lc1, lc2, I1, I2, (float)RC_ROBOT_G);
    else /* seen from gripper 2: lc is measured from the new gripper 1 and from the shoulder */
        rc_model_make(m, m2, m1, l2, l1, l2 - lc2, l1 - lc1, I2, I1, (float)RC_ROBOT_G);
}

void rc_dyn_mass(const rc_dyn_t *d, float th2, float *d11, float *d12, float *d22)
{
    const float c = rc_cosf(th2);
    *d11 = d->A + 2.0f * d->B * c;
    *d12 = d->C + d->B * c;
    *d22 = d->C;
}

void rc_dyn_bias(const rc_dyn_t *d, const rc_joint_t *s, float *n1, float *n2)
{
    const float s2 = rc_sinf(s->th2);
    const float g12 = d->g * d->W5 * rc_sinf(s->th1 + s->th2);
    *n1 = -d->B * s2 * s->dth2 * (2.0f * s->dth1 + s->dth2) + d->g * d->W4 * rc_sinf(s->th1) + g12;
    *n2 = d->B * s2 * s->dth1 * s->dth1 + g12;
}

void rc_dyn_accel(const rc_dyn_t *d, const rc_joint_t *s, float tau, float *ddth1, float *ddth2)
{
    /* rc_dyn_mass and rc_dyn_bias with two sincos instead of four sines and cosines (the estimator runs this
     * every tick): sin(th1 + th2) by its sum formula; no gravity terms in flight */
    float s2, c2;
    rc_sincosf(s->th2, &s2, &c2);
    const float d11 = d->A + 2.0f * d->B * c2, d12 = d->C + d->B * c2, d22 = d->C;
    float g1 = 0.0f, g12 = 0.0f;
    if (d->W4 != 0.0f || d->W5 != 0.0f) {
        float s1, c1;
        rc_sincosf(s->th1, &s1, &c1);
        g12 = d->g * d->W5 * (s1 * c2 + c1 * s2);
        g1 = d->g * d->W4 * s1;
    }
    const float n1 = -d->B * s2 * s->dth2 * (2.0f * s->dth1 + s->dth2) + g1 + g12;
    const float n2 = d->B * s2 * s->dth1 * s->dth1 + g12;
    const float det = d11 * d22 - d12 * d12;
    const float r1 = -n1, r2 = tau - n2;
    *ddth1 = (d22 * r1 - d12 * r2) / det;
    *ddth2 = (d11 * r2 - d12 * r1) / det;
}

float rc_model_potential(const rc_model_t *m, float th1, float th2)
{
    return m->g * (m->P * (1.0f - rc_cosf(th1)) + m->Q * (1.0f - rc_cosf(th1 + th2)));
}

float rc_model_energy(const rc_model_t *m, const rc_joint_t *s)
{
    float d11, d12, d22;
    rc_dyn_mass(&m->hang, s->th2, &d11, &d12, &d22);
    const float ke = 0.5f * (d11 * s->dth1 * s->dth1 + 2.0f * d12 * s->dth1 * s->dth2 + d22 * s->dth2 * s->dth2);
    return ke + rc_model_potential(m, s->th1, s->th2);
}

rc_vec2_t rc_model_com(const rc_model_t *m, float th1, float th2)
{
    float s1, c1, s12, c12;
    rc_sincosf(th1, &s1, &c1);
    rc_sincosf(th1 + th2, &s12, &c12);
    rc_vec2_t r = {(m->P * s1 + m->Q * s12) / m->M, -(m->P * c1 + m->Q * c12) / m->M};
    return r;
}

rc_vec2_t rc_model_com_vel(const rc_model_t *m, const rc_joint_t *s)
{
    const float w12 = s->dth1 + s->dth2;
    float s1, c1, s12, c12;
    rc_sincosf(s->th1, &s1, &c1);
    rc_sincosf(s->th1 + s->th2, &s12, &c12);
    rc_vec2_t v = {(m->P * c1 * s->dth1 + m->Q * c12 * w12) / m->M,
                   (m->P * s1 * s->dth1 + m->Q * s12 * w12) / m->M};
    return v;
}

rc_fly_coef_t rc_model_fly_coef(const rc_model_t *m)
{
    const rc_fly_coef_t k = {m->c1, m->c2, m->c3, m->c4, m->c5};
    return k;
}

float rc_fly_momentum(const rc_fly_coef_t *k, const rc_joint_t *s)
{
    const float c = rc_cosf(s->th2);
    return k->c1 * ((k->c2 + k->c3 * c) * s->dth1 + (k->c4 + k->c5 * c) * s->dth2);
}

float rc_model_momentum(const rc_model_t *m, const rc_joint_t *s)
{
    const rc_fly_coef_t k = rc_model_fly_coef(m);
    return rc_fly_momentum(&k, s);
}

rc_vec2_t rc_model_tip(const rc_model_t *m, float th1, float th2)
{
    float s1, c1, s12, c12;
    rc_sincosf(th1, &s1, &c1);
    rc_sincosf(th1 + th2, &s12, &c12);
    rc_vec2_t r = {m->l1 * s1 + m->l2 * s12, -(m->l1 * c1 + m->l2 * c12)};
    return r;
}

float rc_model_tip_radius(const rc_model_t *m, float th2)
{
    const float r2 = m->tip_a * m->tip_a + m->tip_b * m->tip_b + 2.0f * m->tip_a * m->tip_b * rc_cosf(th2);
    return sqrtf(r2 > 0.0f ? r2 : 0.0f);
}

float rc_model_flight_dth1(const rc_model_t *m, float H, float th2, float dth2)
{
    const float c = rc_cosf(th2);
    const float j11 = m->c2 + m->c3 * c;
    return (H / m->c1 - (m->c4 + m->c5 * c) * dth2) / j11;
}

float rc_fly_path_term(const rc_fly_coef_t *m, float th2)
{
    /* (c4 + c5 cos x)/(c2 + c3 cos x) = c5/c3 + (c4 - c2 c5/c3) / (c2 + c3 cos x); c2 > c3 >= 0 always */
    if (m->c3 < 1e-6f * m->c2)
        return m->c4 / m->c2 * th2;
    const float k0 = m->c5 / m->c3;
    const float k1 = m->c4 - m->c2 * k0;
    const float root = sqrtf(m->c2 * m->c2 - m->c3 * m->c3);
    float sh, ch; /* tan(th2 / 2) = sh / ch */
    rc_sincosf(0.5f * th2, &sh, &ch);
    const float gx = 2.0f / root * rc_atanf(sqrtf((m->c2 - m->c3) / (m->c2 + m->c3)) * (sh / ch));
    return k0 * th2 + k1 * gx;
}

float rc_model_path_term(const rc_model_t *m, float th2)
{
    const rc_fly_coef_t k = rc_model_fly_coef(m);
    return rc_fly_path_term(&k, th2);
}

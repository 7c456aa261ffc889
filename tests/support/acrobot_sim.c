/* acrobot_sim.c: reduced-model plant for the closed-loop unit tests (see acrobot_sim.h). */
#include <math.h>
#include <string.h>
#include "acrobot_sim.h"
#include "robot_params.h"

static const double PI = 3.14159265358979323846;

void sim_init(acrobot_sim_t *s)
{
    memset(s, 0, sizeof *s);
    sim_params_t a = {RC_ROBOT_M1, RC_ROBOT_M2, RC_ROBOT_L1, RC_ROBOT_L2, RC_ROBOT_LC1, RC_ROBOT_LC2,
                      RC_ROBOT_I1, RC_ROBOT_I2, RC_ROBOT_G};
    sim_params_t b = {a.m2, a.m1, a.l2, a.l1, a.l2 - a.lc2, a.l1 - a.lc1, a.I2, a.I1, a.g};
    s->par[0] = a;
    s->par[1] = b;
    s->tau_max = RC_ROBOT_TAU_MAX;
    s->bar_viscous = 0.0;
    s->grip_cmd[0] = true;
    s->catch_tol = 0.02;
    s->nbars = 1;
    s->target_bar = 1;
    s->min_miss = 1e9;
    s->miss_at_close = -1.0;
}

void sim_add_bar(acrobot_sim_t *s, double x, double y)
{
    if (s->nbars < SIM_BARS_MAX) {
        s->bar[s->nbars][0] = x;
        s->bar[s->nbars][1] = y;
        s->nbars++;
    }
}

void sim_set_state(acrobot_sim_t *s, double th1, double th2, double dth1, double dth2)
{
    s->th1 = th1; s->th2 = th2; s->dth1 = dth1; s->dth2 = dth2;
}

/* Hanging: the paper's (1)-(2) written out directly. */
static void hang_accel(const sim_params_t *p, const double x[4], double tau, double bar_c, double a[2])
{
    const double w1 = p->I1 + p->m1 * p->lc1 * p->lc1 + p->m2 * p->l1 * p->l1;
    const double w2 = p->I2 + p->m2 * p->lc2 * p->lc2, w3 = p->m2 * p->l1 * p->lc2;
    const double w4 = p->m1 * p->lc1 + p->m2 * p->l1, w5 = p->m2 * p->lc2;
    const double c2 = cos(x[1]), s2 = sin(x[1]);
    const double d11 = w1 + w2 + 2 * w3 * c2, d12 = w2 + w3 * c2, d22 = w2;
    const double h1 = -w3 * x[3] * s2 * (2 * x[2] + x[3]), h2 = w3 * x[2] * x[2] * s2;
    const double f1 = w4 * p->g * sin(x[0]) + w5 * p->g * sin(x[0] + x[1]), f2 = w5 * p->g * sin(x[0] + x[1]);
    const double r1 = -h1 - f1 - bar_c * x[2], r2 = tau - h2 - f2, det = d11 * d22 - d12 * d12;
    a[0] = (d22 * r1 - d12 * r2) / det;
    a[1] = (d11 * r2 - d12 * r1) / det;
}

/* Free flight about the CoM: kinetic energy of the two bodies relative to the CoM. */
static void fly_coeffs(const sim_params_t *p, double th2, double *j11, double *j12, double *j22, double *bb)
{
    const double mu = p->m1 * p->m2 / (p->m1 + p->m2), a = p->l1 - p->lc1, c = p->lc2;
    *bb = mu * a * c;
    *j11 = mu * (a * a + c * c + 2 * a * c * cos(th2)) + p->I1 + p->I2;
    *j12 = mu * (c * c + a * c * cos(th2)) + p->I2;
    *j22 = mu * c * c + p->I2;
}

static void fly_accel(const sim_params_t *p, const double x[4], double tau, double a[2])
{
    double j11, j12, j22, bb;
    fly_coeffs(p, x[1], &j11, &j12, &j22, &bb);
    const double s2 = sin(x[1]);
    const double r1 = bb * s2 * x[3] * (2 * x[2] + x[3]), r2 = tau - bb * s2 * x[2] * x[2];
    const double det = j11 * j22 - j12 * j12;
    a[0] = (j22 * r1 - j12 * r2) / det;
    a[1] = (j11 * r2 - j12 * r1) / det;
}

static void deriv(const acrobot_sim_t *s, const double x[4], double tau, double dx[4])
{
    double a[2];
    if (s->flying)
        fly_accel(&s->par[s->frame], x, tau, a);
    else
        hang_accel(&s->par[s->frame], x, tau, s->bar_viscous, a);
    dx[0] = x[2]; dx[1] = x[3]; dx[2] = a[0]; dx[3] = a[1];
}

/* CoM relative to gripper 1 and its velocity, frame coordinates. */
static void com_rel(const sim_params_t *p, const double x[4], double r[2], double v[2])
{
    const double M = p->m1 + p->m2, P = p->m1 * p->lc1 + p->m2 * p->l1, Q = p->m2 * p->lc2;
    const double t12 = x[0] + x[1], w12 = x[2] + x[3];
    r[0] = (P * sin(x[0]) + Q * sin(t12)) / M;
    r[1] = -(P * cos(x[0]) + Q * cos(t12)) / M;
    v[0] = (P * cos(x[0]) * x[2] + Q * cos(t12) * w12) / M;
    v[1] = (P * sin(x[0]) * x[2] + Q * sin(t12) * w12) / M;
}

/* World position and velocity of gripper 1 of the frame. */
static void grip1(const acrobot_sim_t *s, const double x[4], double g[2], double vg[2])
{
    if (!s->flying) {
        g[0] = s->px; g[1] = s->py; vg[0] = vg[1] = 0.0;
        return;
    }
    double r[2], v[2];
    com_rel(&s->par[s->frame], x, r, v);
    g[0] = s->xc - r[0]; g[1] = s->yc - r[1];
    vg[0] = s->vxc - v[0]; vg[1] = s->vyc - v[1];
}

void sim_grip_pos(const acrobot_sim_t *s, int which, double *x, double *y)
{
    const double st[4] = {s->th1, s->th2, s->dth1, s->dth2};
    double g[2], vg[2];
    grip1(s, st, g, vg);
    if (which == s->frame) {
        *x = g[0]; *y = g[1];
        return;
    }
    const sim_params_t *p = &s->par[s->frame];
    *x = g[0] + p->l1 * sin(s->th1) + p->l2 * sin(s->th1 + s->th2);
    *y = g[1] - p->l1 * cos(s->th1) - p->l2 * cos(s->th1 + s->th2);
}

/* The velocity of gripper `which` in the world. */
static void grip_vel(const acrobot_sim_t *s, int which, double v[2])
{
    const double st[4] = {s->th1, s->th2, s->dth1, s->dth2};
    double g[2], vg[2];
    grip1(s, st, g, vg);
    v[0] = vg[0]; v[1] = vg[1];
    if (which == s->frame)
        return;
    const sim_params_t *p = &s->par[s->frame];
    const double w12 = s->dth1 + s->dth2;
    v[0] += p->l1 * cos(s->th1) * s->dth1 + p->l2 * cos(s->th1 + s->th2) * w12;
    v[1] += p->l1 * sin(s->th1) * s->dth1 + p->l2 * sin(s->th1 + s->th2) * w12;
}

static double link_a_angle(const acrobot_sim_t *s)
{
    return s->frame == 0 ? s->th1 : s->th1 + s->th2 - PI;   /* phi_a = theta1 - q - pi, q = -theta2 */
}

double sim_energy(const acrobot_sim_t *s)
{
    const sim_params_t *p = &s->par[s->frame];
    const double w1 = p->I1 + p->m1 * p->lc1 * p->lc1 + p->m2 * p->l1 * p->l1;
    const double w2 = p->I2 + p->m2 * p->lc2 * p->lc2, w3 = p->m2 * p->l1 * p->lc2;
    const double c2 = cos(s->th2);
    const double ke = 0.5 * ((w1 + w2 + 2 * w3 * c2) * s->dth1 * s->dth1 +
                             2 * (w2 + w3 * c2) * s->dth1 * s->dth2 + w2 * s->dth2 * s->dth2);
    const double P = p->m1 * p->lc1 + p->m2 * p->l1, Q = p->m2 * p->lc2;
    return ke + p->g * (P * (1 - cos(s->th1)) + Q * (1 - cos(s->th1 + s->th2)));
}

double sim_momentum(const acrobot_sim_t *s)
{
    double j11, j12, j22, bb;
    fly_coeffs(&s->par[s->frame], s->th2, &j11, &j12, &j22, &bb);
    return j11 * s->dth1 + j12 * s->dth2;
}

void sim_sensors(const acrobot_sim_t *s, rc_inputs_t *in)
{
    memset(in, 0, sizeof *in);
    in->t = (float)s->t;
    double phi_a, q, dphi_a, dq;
    if (s->frame == 0) {
        phi_a = s->th1; q = s->th2; dphi_a = s->dth1; dq = s->dth2;
    } else { /* theta1 = phi_a + q + pi, theta2 = -q */
        q = -s->th2; dq = -s->dth2;
        phi_a = s->th1 - q - PI; dphi_a = s->dth1 - dq;
    }
    phi_a = atan2(sin(phi_a), cos(phi_a)); /* the IMU reports a wrapped angle */
    in->phi_a = (float)phi_a; in->dphi_a = (float)dphi_a;
    in->q = (float)q; in->dq = (float)dq;
    if (s->have_acc) {
        in->acc_a[0] = (float)s->acc_a[0]; in->acc_a[1] = (float)s->acc_a[1];
    } else { /* at rest */
        in->acc_a[0] = (float)(-s->par[0].g * cos(phi_a)); in->acc_a[1] = (float)(s->par[0].g * sin(phi_a));
    }
    in->acc_ok = true;
    for (int i = 0; i < 2; i++) {
        in->grip_closed[i] = s->grip_cmd[i];
        in->grip_on_bar[i] = !s->flying && s->frame == i;
    }
    in->sensors_ok = true;
}

static void rk4(acrobot_sim_t *s, double tau, double h)
{
    double x[4] = {s->th1, s->th2, s->dth1, s->dth2}, k1[4], k2[4], k3[4], k4[4], y[4];
    deriv(s, x, tau, k1);
    for (int i = 0; i < 4; i++) y[i] = x[i] + 0.5 * h * k1[i];
    deriv(s, y, tau, k2);
    for (int i = 0; i < 4; i++) y[i] = x[i] + 0.5 * h * k2[i];
    deriv(s, y, tau, k3);
    for (int i = 0; i < 4; i++) y[i] = x[i] + h * k3[i];
    deriv(s, y, tau, k4);
    s->th1 += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]);
    s->th2 += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]);
    s->dth1 += h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]);
    s->dth2 += h / 6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3]);
    if (s->flying) { /* the CoM's parabola is exact */
        s->xc += s->vxc * h;
        s->yc += s->vyc * h - 0.5 * s->par[0].g * h * h;
        s->vyc -= s->par[0].g * h;
    }
}

static void release(acrobot_sim_t *s)
{
    double x[4] = {s->th1, s->th2, s->dth1, s->dth2}, r[2], v[2];
    com_rel(&s->par[s->frame], x, r, v);
    s->xc = s->px + r[0]; s->yc = s->py + r[1];
    s->vxc = v[0]; s->vyc = v[1];
    s->flying = true;
    s->min_miss = 1e9;
    s->miss_at_close = -1.0;
}

/* Plastic catch at the free tip: new frame with the catching link as link 1; generalised momenta conserved. */
static void catch_at_tip(acrobot_sim_t *s, int bar)
{
    const sim_params_t *p = &s->par[s->frame];
    const double x[4] = {s->th1, s->th2, s->dth1, s->dth2};
    double g[2], vg[2];
    grip1(s, x, g, vg);
    const double u1[2] = {sin(x[0]), -cos(x[0])}, n1[2] = {cos(x[0]), sin(x[0])};
    const double u12[2] = {sin(x[0] + x[1]), -cos(x[0] + x[1])}, n12[2] = {cos(x[0] + x[1]), sin(x[0] + x[1])};
    const double w1 = x[2], w2 = x[2] + x[3];
    double c1[2], v1[2], sh[2], vsh[2], c2[2], v2[2], tip[2];
    for (int i = 0; i < 2; i++) {
        c1[i] = g[i] + p->lc1 * u1[i];
        v1[i] = vg[i] + p->lc1 * w1 * n1[i];
        sh[i] = g[i] + p->l1 * u1[i];
        vsh[i] = vg[i] + p->l1 * w1 * n1[i];
        c2[i] = sh[i] + p->lc2 * u12[i];
        v2[i] = vsh[i] + p->lc2 * w2 * n12[i];
        tip[i] = sh[i] + p->l2 * u12[i];
    }
#define CROSS(r, o, v) (((r)[0] - (o)[0]) * (v)[1] - ((r)[1] - (o)[1]) * (v)[0])
    /* new link 1 = old link 2 (pivot at the tip), new link 2 = old link 1 */
    const double Hp = p->m1 * CROSS(c1, tip, v1) + p->I1 * w1 + p->m2 * CROSS(c2, tip, v2) + p->I2 * w2;
    const double Hs = p->m1 * CROSS(c1, sh, v1) + p->I1 * w1;
#undef CROSS
    s->frame = 1 - s->frame;
    s->flying = false;
    /* the hand closes around the bar: the body hangs from the bar itself (a rigid shift of at most the
     * catch tolerance; velocities from the impact map about the tip) */
    s->px = s->bar[bar][0]; s->py = s->bar[bar][1];
    s->th1 = x[0] + x[1] + PI;
    s->th1 = atan2(sin(s->th1), cos(s->th1));
    s->th2 = -x[1];
    const sim_params_t *q = &s->par[s->frame];
    const double W1 = q->I1 + q->m1 * q->lc1 * q->lc1 + q->m2 * q->l1 * q->l1;
    const double W2 = q->I2 + q->m2 * q->lc2 * q->lc2, W3 = q->m2 * q->l1 * q->lc2;
    const double cc = cos(s->th2);
    const double d11 = W1 + W2 + 2 * W3 * cc, d12 = W2 + W3 * cc, d22 = W2, det = d11 * d22 - d12 * d12;
    s->dth1 = (d22 * Hp - d12 * Hs) / det;
    s->dth2 = (d11 * Hs - d12 * Hp) / det;
    s->catches++;
}

void sim_step(acrobot_sim_t *s, const rc_outputs_t *out, double dt, int n)
{
    double tau = out->tau;
    if (tau > s->tau_max) tau = s->tau_max;
    if (tau < -s->tau_max) tau = -s->tau_max;
    const int free_grip = 1 - s->frame;
    double va0[2];
    grip_vel(s, 0, va0);
    const double pa0 = link_a_angle(s), t0 = s->t;
    if (!s->flying && !out->grip_close[s->frame])
        release(s);
    if (s->flying && out->grip_close[free_grip] && !s->grip_cmd[free_grip] && s->target_bar < s->nbars) {
        double x, y;
        sim_grip_pos(s, free_grip, &x, &y);
        s->miss_at_close = hypot(x - s->bar[s->target_bar][0], y - s->bar[s->target_bar][1]);
    }
    s->grip_cmd[0] = out->grip_close[0];
    s->grip_cmd[1] = out->grip_close[1];
    const double h = dt / n;
    for (int k = 0; k < n; k++) {
        const double tau_m = s->frame == 0 ? tau : -tau;
        s->tau_applied = tau_m;
        rk4(s, tau_m, h);
        if (!s->flying)
            continue;
        double x, y;
        sim_grip_pos(s, free_grip, &x, &y);
        if (s->target_bar < s->nbars) {
            const double dm = hypot(x - s->bar[s->target_bar][0], y - s->bar[s->target_bar][1]);
            if (dm < s->min_miss) s->min_miss = dm;
        }
        if (!s->grip_cmd[free_grip])
            continue;
        for (int b = 0; b < s->nbars; b++) {
            if (hypot(x - s->bar[b][0], y - s->bar[b][1]) < s->catch_tol) {
                catch_at_tip(s, b); /* the rest of this step hangs from the new bar */
                break;
            }
        }
    }
    s->t += dt;
    /* the accelerometer: gripper a's velocity change over the step, less gravity, in link a's frame at the step's
     * middle angle (a catch inside the step shows as the impact it is) */
    double va1[2];
    grip_vel(s, 0, va1);
    const double pa1 = link_a_angle(s), pm = pa0 + 0.5 * atan2(sin(pa1 - pa0), cos(pa1 - pa0));
    const double fx = (va1[0] - va0[0]) / (s->t - t0), fy = (va1[1] - va0[1]) / (s->t - t0) + s->par[0].g;
    s->acc_a[0] = fx * sin(pm) - fy * cos(pm);
    s->acc_a[1] = fx * cos(pm) + fy * sin(pm);
    s->have_acc = true;
}

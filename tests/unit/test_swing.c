/* test_swing.c: hanging control against the reduced-model plant: PFL drives y to zero, the pump reaches its
 * target from rest within the cap and the actuator limits (time reported), damping, tables at their edges,
 * the handover blend, the landing law. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <math.h>
#include <cmocka.h>
#include "ricochet/control.h"
#include "acrobot_sim.h"
#include "robot_params.h"

#define near(a, b, tol) near_at((double)(a), (double)(b), (double)(tol), __LINE__)
static void near_at(double a, double b, double tol, int line)
{
    if (!(fabs(a - b) <= tol)) {
        printf("line %d: %.9g vs %.9g (tol %.3g)\n", line, a, b, tol);
        fail();
    }
}

static float clamp_tau(float t)
{
    const float m = (float)RC_ROBOT_TAU_MAX;
    return t > m ? m : (t < -m ? -m : t);
}

static rc_joint_t joints(const acrobot_sim_t *s)
{
    rc_inputs_t in;
    sim_sensors(s, &in);
    const rc_joint_t j = {in.phi_a, in.q, in.dphi_a, in.dq};
    return j;
}

/* y = theta2 - k theta1 - b starts at 0.3 rad; PFL makes it critically damped (kp 400, kd 40: w = 20 rad/s). */
static void test_pfl_drives_y_to_zero(void **st)
{
    (void)st;
    acrobot_sim_t s;
    sim_init(&s);
    sim_set_state(&s, 0.8, 0.7, 0.0, 0.0);
    rc_model_t m;
    rc_model_init(&m, false);
    const rc_gains_t g = {400.0f, 40.0f};
    const float k = 0.5f, b = 0.0f;
    const double y0 = 0.7 - 0.5 * 0.8;
    double y = 0, worst_dev = 0;
    for (int i = 0; i < 1000; i++) {
        const rc_joint_t j = joints(&s);
        rc_ref_t r = {k * j.th1 + b, k, 0, 0, 0, 0};
        float yo, dyo;
        rc_outputs_t o = {0};
        o.grip_close[0] = true;
        o.tau = clamp_tau(rc_pfl_torque(&m.hang, &j, &r, &g, &yo, &dyo));
        y = yo;
        const double t = i * 1e-3, ideal = y0 * (1 + 20 * t) * exp(-20 * t);
        if (fabs(y - ideal) > worst_dev) worst_dev = fabs(y - ideal);
        sim_step(&s, &o, 1e-3, 4);
    }
    printf("y after 1 s: %.2e rad; worst deviation from the critically damped ideal %.2e rad\n", y, worst_dev);
    assert_true(fabs(y) < 1e-4);
    assert_true(worst_dev < 0.02 * y0);
}

/* The same on a take-off-like curved constraint phi(theta1) (slope and curvature feed-forward). */
static void test_pfl_curved_constraint(void **st)
{
    (void)st;
    acrobot_sim_t s;
    sim_init(&s);
    sim_set_state(&s, -1.2, -0.6, 0.0, 0.0);
    rc_model_t m;
    rc_model_init(&m, false);
    const rc_gains_t g = {400.0f, 40.0f};
    double worst = 0;
    for (int i = 0; i < 3000; i++) {
        const rc_joint_t j = joints(&s);
        /* phi = 0.5 theta1 + 0.3 sin(theta1) */
        rc_ref_t r = {0.5f * j.th1 + 0.3f * sinf(j.th1), 0.5f + 0.3f * cosf(j.th1), -0.3f * sinf(j.th1), 0, 0, 0};
        float yo, dyo;
        rc_outputs_t o = {0};
        o.grip_close[0] = true;
        o.tau = clamp_tau(rc_pfl_torque(&m.hang, &j, &r, &g, &yo, &dyo));
        if (i > 300 && fabs((double)yo) > worst) worst = fabs((double)yo);
        sim_step(&s, &o, 1e-3, 4);
    }
    printf("curved constraint: worst |y| after 0.3 s %.2e rad\n", worst);
    /* the torque is held over each 1 ms tick while the feed-forward changes: a few mrad remain (measured 4.9) */
    assert_true(worst < 1e-2);
}

typedef struct {
    double t_reach, e_final, e_max, tau_max, rate_max, th2_max;
} pump_result_t;

/* Deterministic sensor noise (uniform, +-amplitude) for the robustness cases. */
static uint32_t lcg = 12345u;
static float noise(float amp)
{
    lcg = lcg * 1664525u + 1013904223u;
    return amp * (2.0f * (float)(lcg >> 8) / 16777216.0f - 1.0f);
}

static float noise_ang, noise_rate;
static double th1_max;
static double bar_c;          /* the plant's friction at the bar, N m s/rad */
static float loss_max = -1.0f; /* >= 0: overrides the pump's largest believed loss */

static pump_result_t pump_from_rest(float e_target, float e_cap)
{
    acrobot_sim_t s;
    sim_init(&s);
    s.bar_viscous = bar_c;
    rc_model_t m;
    rc_model_init(&m, false);
    const rc_gains_t g = {400.0f, 40.0f};
    rc_pump_cfg_t c;
    rc_pump_cfg_default(&c);
    if (loss_max >= 0.0f)
        c.loss_max = loss_max;
    rc_pump_t p;
    rc_pump_reset(&p, 0.0f);
    pump_result_t res = {-1, 0, 0, 0, 0, 0};
    th1_max = 0;
    for (int i = 0; i < 60000; i++) {
        rc_joint_t j = joints(&s);
        if (fabs(s.th1) > th1_max) th1_max = fabs(s.th1);
        j.th1 += noise(noise_ang); j.th2 += noise(noise_ang);
        j.dth1 += noise(noise_rate); j.dth2 += noise(noise_rate);
        const float e = rc_model_energy(&m, &j);
        rc_ref_t r = {0.5f * j.th1, 0.5f, 0, 0, 0, 0};
        rc_pump_step(&p, &c, &m.hang, &j, e, e_target, e_cap, 1e-3f, &r);
        rc_outputs_t o = {0};
        o.grip_close[0] = true;
        o.tau = clamp_tau(rc_pfl_torque(&m.hang, &j, &r, &g, 0, 0));
        if (fabs((double)o.tau) > res.tau_max) res.tau_max = fabs((double)o.tau);
        if (fabs((double)j.dth2) > res.rate_max) res.rate_max = fabs((double)j.dth2);
        if (fabs((double)j.th2) > res.th2_max) res.th2_max = fabs((double)j.th2);
        if ((double)e > res.e_max) res.e_max = e;
        if (p.back_extreme && p.at_target && res.t_reach < 0) {
            res.t_reach = i * 1e-3;
            res.e_final = p.e_ext;
            break;
        }
        sim_step(&s, &o, 1e-3, 4);
    }
    return res;
}

/* From hanging at rest to the target at a back extreme (where take-off starts), across the take-off range. */
static void test_pump_reaches_target(void **st)
{
    (void)st;
    /* up to the most the firmware accepts (phase.c: 0.97 of the highest swing below the bar on this constraint,
     * the cap at most 0.99 of it); a target above that swing can only be met by going over the bar */
    rc_model_t mb;
    rc_model_init(&mb, false);
    const float barrier = rc_swing_barrier(&mb, 0.5f, 0.0f);
    const float targets[] = {8.0f, 15.0f, 22.0f, 28.0f, 31.0f, 34.0f, 0.97f * barrier};
    for (unsigned i = 0; i < sizeof targets / sizeof targets[0]; i++) {
        const float et = targets[i], cap = et + 0.1f * et < 0.99f * barrier ? et + 0.1f * et : 0.99f * barrier;
        const pump_result_t r = pump_from_rest(et, cap);
        printf("pump to %.0f J: reached %.3f J at %.2f s; peak energy %.2f J (cap %.1f), |tau| %.1f N m, "
               "|theta2'| %.1f rad/s, |theta2| %.0f deg\n", (double)et, r.e_final, r.t_reach, r.e_max, (double)cap,
               r.tau_max, r.rate_max, r.th2_max * 180 / 3.14159265);
        assert_true(r.t_reach > 0 && r.t_reach < 40.0);
        near(r.e_final, et, 0.15 + 1e-3);
        assert_true(r.e_max <= (double)cap);
        assert_true(r.tau_max <= RC_ROBOT_TAU_MAX);
        assert_true(r.rate_max <= RC_ROBOT_RATE_MAX);
        assert_true(r.th2_max <= RC_ROBOT_THETA2_MAX);
    }
}

/* Friction at the bar, which no shoulder torque cancels, takes energy every half-swing: the pump learns that
 * loss and still meets its target (a pump that only learns its gain stalls short of it, where a small
 * amplitude's growth just covers the loss). Up to 2.5x the realistic profile's 0.02 N m s/rad. */
static void test_pump_against_bar_friction(void **st)
{
    (void)st;
    const double cs[] = {0.01, 0.02, 0.05};
    const float targets[] = {15.0f, 28.0f, 34.0f};
    for (unsigned i = 0; i < 3; i++)
        for (unsigned j = 0; j < 3; j++) {
            bar_c = cs[i];
            const float et = targets[j], cap = et + 0.1f * et;
            const pump_result_t r = pump_from_rest(et, cap);
            printf("bar friction %.2f N m s/rad, pump to %.0f J: reached %.3f J at %.2f s, peak %.2f J\n", cs[i],
                   (double)et, r.e_final, r.t_reach, r.e_max);
            assert_true(r.t_reach > 0 && r.t_reach < 40.0);
            near(r.e_final, et, 0.15 + 1e-3);
            assert_true(r.e_max <= (double)cap);
        }
    /* the same pump believing in no loss stalls */
    bar_c = 0.02;
    loss_max = 0.0f;
    const pump_result_t r0 = pump_from_rest(34.0f, 37.4f);
    loss_max = -1.0f;
    bar_c = 0.0;
    printf("without the loss term: %s\n", r0.t_reach < 0 ? "never reached 34 J in 60 s" : "reached");
    assert_true(r0.t_reach < 0);
}

/* With sensor noise the pump still finds its extremes (no chatter at p1 = 0) and never goes over the bar:
 * the highest swing below the bar on theta2 = theta1/2 (rc_swing_barrier), 0.95 of it as the planner does. */
static void test_pump_with_noise(void **st)
{
    (void)st;
    rc_model_t m;
    rc_model_init(&m, false);
    const float barrier = rc_swing_barrier(&m, 0.5f, 0.0f);
    const float et = 0.95f * barrier, cap = 0.99f * barrier;
    noise_ang = 0.002f;
    noise_rate = 0.05f;
    const pump_result_t r = pump_from_rest(et, cap);
    noise_ang = noise_rate = 0.0f;
    printf("barrier %.2f J; with noise (2 mrad, 0.05 rad/s) to %.2f J: %.3f J at %.2f s, peak %.2f J, max |theta1| "
           "%.2f rad\n", (double)barrier, (double)et, r.e_final, r.t_reach, r.e_max, th1_max);
    assert_true(r.t_reach > 0 && r.t_reach < 40.0);
    assert_true(th1_max < 3.14159);
    assert_true(r.e_max < (double)barrier);
}

/* The barrier (stepped cosines) equals the same 48-sample maximum of rc_model_potential, for several
 * constraints and both grip directions (links swap roles after a catch). */
static void test_barrier_matches_potential(void **st)
{
    (void)st;
    static const float kb[][2] = {{0.5f, 0.0f}, {0.0f, 0.0f}, {1.2f, 0.3f}, {-0.6f, -0.4f}, {1.9f, 0.9f}};
    for (int swapped = 0; swapped < 2; swapped++) {
        rc_model_t m;
        rc_model_init(&m, swapped != 0);
        for (unsigned j = 0; j < sizeof kb / sizeof kb[0]; j++) {
            const float k = kb[j][0], b = kb[j][1];
            double best[2] = {0.0, 0.0};
            for (int side = 0; side < 2; side++)
                for (int i = 1; i <= 24; i++) {
                    const float th = (side ? -1.0f : 1.0f) * 3.14159265f * (float)i / 24.0f;
                    const double v = rc_model_potential(&m, th, k * th + b);
                    if (v > best[side])
                        best[side] = v;
                }
            const double want = best[0] < best[1] ? best[0] : best[1];
            near(rc_swing_barrier(&m, k, b), want, 1e-3);
        }
    }
}

/* The cap holds even when the target is set above it. */
static void test_pump_cap(void **st)
{
    (void)st;
    const pump_result_t r = pump_from_rest(60.0f, 30.0f);
    printf("target 60 J, cap 30 J: peak energy %.2f J\n", r.e_max);
    assert_true(r.t_reach < 0); /* never at the target */
    assert_true(r.e_max <= 30.0 + 3.5); /* the cap stops the pumping; a swing's energy wobbles ~5 % inside it */
}

/* Damping: from a big swing to rest (the landing and the safe swing). */
static void test_pump_damps(void **st)
{
    (void)st;
    acrobot_sim_t s;
    sim_init(&s);
    sim_set_state(&s, -1.6, -0.8, 0.0, 0.0);
    rc_model_t m;
    rc_model_init(&m, false);
    const rc_gains_t g = {400.0f, 40.0f};
    rc_pump_cfg_t c;
    rc_pump_cfg_default(&c);
    rc_pump_t p;
    const rc_joint_t j0 = joints(&s);
    const float e0 = rc_model_energy(&m, &j0);
    rc_pump_reset(&p, e0);
    double t_half = -1;
    float e = e0;
    for (int i = 0; i < 60000; i++) {
        const rc_joint_t j = joints(&s);
        e = rc_model_energy(&m, &j);
        if (t_half < 0 && e < 0.5f * e0) t_half = i * 1e-3;
        rc_ref_t r = {0.5f * j.th1, 0.5f, 0, 0, 0, 0};
        rc_pump_step(&p, &c, &m.hang, &j, e, 0.0f, 40.0f, 1e-3f, &r);
        rc_outputs_t o = {0};
        o.grip_close[0] = true;
        o.tau = clamp_tau(rc_pfl_torque(&m.hang, &j, &r, &g, 0, 0));
        sim_step(&s, &o, 1e-3, 4);
    }
    printf("damping from %.1f J: half at %.1f s, %.3f J after 60 s\n", (double)e0, t_half, (double)e);
    assert_true(t_half > 0 && t_half < 15.0);
    assert_true(e < 0.05f * e0);
}

/* The landing law from post-catch states: the SIL's (model frame, 2 ms after the catch, ricochet fly --log) for
 * (d, h) = (5.55, -0.38), (5.727, 0.008), (7.999, -0.304), (4, -0.5), and harder ones: circling with the arm
 * straight either way (60 J), near the top. The energy falls below the hand-over level (0.9 of the least energy
 * with link 1 up) within the budget, never at the actuator limit, within the rate and angle limits. */
static void test_land_removes_energy(void **st)
{
    (void)st;
    static const double S0[][4] = {{-1.773, 1.880, 6.517, 5.994}, {0.259, -2.468, 9.892, 7.848},
                                   {-0.078, -1.322, 7.215, 0.959}, {-0.450, -0.334, 5.959, -2.866},
                                   {0.0, 0.0, 6.7, 0.0}, {0.0, 0.0, -6.7, 0.0}, {3.0, 0.2, 1.5, -1.0},
                                   {0.3, 1.2, -6.6, 0.0}};
    rc_model_t m;
    rc_model_init(&m, false);
    rc_land_cfg_t c;
    rc_land_cfg_default(&c, (float)RC_ROBOT_TAU_MAX, (float)RC_ROBOT_RATE_MAX);
    const float budget = c.s_max + c.d_max;
    const float e_out = 0.9f * rc_model_potential(&m, 3.14159265f, 3.14159265f);
    assert_true(budget < 0.9f * (float)RC_ROBOT_TAU_MAX);
    for (unsigned k = 0; k < sizeof S0 / sizeof S0[0]; k++) {
        acrobot_sim_t s;
        sim_init(&s);
        sim_set_state(&s, S0[k][0], S0[k][1], S0[k][2], S0[k][3]);
        const rc_joint_t j0 = joints(&s);
        const float e0 = rc_model_energy(&m, &j0);
        double t_out = -1, tau_pk = 0, rate_pk = 0, th2_pk = 0;
        for (int i = 0; i < 8000 && t_out < 0; i++) {
            const rc_joint_t j = joints(&s);
            if (rc_model_energy(&m, &j) < e_out) t_out = i * 1e-3;
            rc_outputs_t o = {0};
            o.grip_close[0] = true;
            o.tau = rc_land_torque(&c, &m.hang, &j);
            tau_pk = fmax(tau_pk, fabs((double)o.tau));
            rate_pk = fmax(rate_pk, fabs((double)j.dth2));
            th2_pk = fmax(th2_pk, fabs((double)j.th2));
            sim_step(&s, &o, 1e-3, 4);
        }
        printf("landing from %.1f J (%.2f, %.2f, %.2f, %.2f): below %.1f J at %.2f s, peak |tau| %.1f N m, "
               "|theta2'| %.1f rad/s, |theta2| %.2f rad\n", (double)e0, S0[k][0], S0[k][1], S0[k][2], S0[k][3],
               (double)e_out, t_out, tau_pk, rate_pk, th2_pk);
        assert_true(e0 > e_out);
        assert_true(t_out > 0 && t_out < 6.0);
        assert_true(tau_pk <= (double)budget + 1e-4);
        assert_true(rate_pk <= 0.9 * RC_ROBOT_RATE_MAX);
        assert_true(th2_pk <= RC_ROBOT_THETA2_MAX);
    }
}

/* The law is 2 pi-periodic in theta1 (a circling swing sees no jump), zero at rest, within its budget anywhere. */
static void test_land_periodic_bounded(void **st)
{
    (void)st;
    rc_model_t m;
    rc_model_init(&m, false);
    rc_land_cfg_t c;
    rc_land_cfg_default(&c, (float)RC_ROBOT_TAU_MAX, (float)RC_ROBOT_RATE_MAX);
    const rc_joint_t rest = {0.0f, 0.0f, 0.0f, 0.0f};
    near(rc_land_torque(&c, &m.hang, &rest), 0.0, 1e-6);
    uint32_t x = 12345u;
    for (int i = 0; i < 2000; i++) {
        float u[4];
        for (int k = 0; k < 4; k++) {
            x ^= x << 13; x ^= x >> 17; x ^= x << 5;
            u[k] = (float)(x % 20001u) / 10000.0f - 1.0f;
        }
        rc_joint_t j = {3.14159265f * u[0], 2.7f * u[1], 12.0f * u[2], 30.0f * u[3]};
        const float t0 = rc_land_torque(&c, &m.hang, &j);
        assert_true(fabsf(t0) <= c.s_max + c.d_max + 1e-4f);
        j.th1 += 6.2831853f;
        near(rc_land_torque(&c, &m.hang, &j), t0, 2e-3);
    }
}

/* Tables: a cubic is reproduced exactly; the edges; outside (hold vs extend); NaN; two samples. */
static void test_table_edges(void **st)
{
    (void)st;
    enum { N = 9 };
    float y[N], dy[N];
    const float x0 = -1.5f, x1 = 0.5f;
    for (int i = 0; i < N; i++) {
        const float x = x0 + (x1 - x0) * (float)i / (N - 1);
        y[i] = 0.2f * x * x * x - 0.5f * x * x + x - 0.1f;
        dy[i] = 0.6f * x * x - 1.0f * x + 1.0f;
    }
    rc_table_t t = {y, dy, N, x0, x1, false};
    float v, dv, ddv;
    for (float x = x0; x <= x1; x += 0.0371f) {
        rc_table_eval(&t, x, &v, &dv, &ddv);
        near(v, 0.2f * x * x * x - 0.5f * x * x + x - 0.1f, 2e-6);
        near(dv, 0.6f * x * x - x + 1.0f, 2e-5);
        near(ddv, 1.2f * x - 1.0f, 2e-3);
    }
    rc_table_eval(&t, x0, &v, &dv, &ddv);
    near(v, y[0], 1e-7);
    near(dv, dy[0], 1e-6);
    rc_table_eval(&t, x1, &v, &dv, &ddv);
    near(v, y[N - 1], 1e-6);
    near(dv, dy[N - 1], 1e-5);
    /* outside, extend: linear with the edge slope (the take-off table continues the pump constraint) */
    rc_table_eval(&t, x0 - 0.2f, &v, &dv, &ddv);
    near(v, y[0] - 0.2f * dy[0], 1e-6);
    near(dv, dy[0], 0);
    near(ddv, 0, 0);
    rc_table_eval(&t, x1 + 0.3f, &v, &dv, &ddv);
    near(v, y[N - 1] + 0.3f * dy[N - 1], 1e-6);
    /* outside, hold (the flight table past tf) */
    t.hold = true;
    rc_table_eval(&t, x1 + 0.3f, &v, &dv, &ddv);
    near(v, y[N - 1], 0);
    near(dv, 0, 0);
    rc_table_eval(&t, x0 - 1.0f, &v, &dv, &ddv);
    near(v, y[0], 0);
    /* NaN lands on the first sample instead of propagating */
    rc_table_eval(&t, NAN, &v, &dv, &ddv);
    near(v, y[0], 0);
    /* two samples: one cubic segment */
    const float y2[2] = {0.0f, 1.0f}, d2[2] = {0.0f, 0.0f};
    rc_table_t t2 = {y2, d2, 2, 0.0f, 2.0f, true};
    rc_table_eval(&t2, 1.0f, &v, &dv, &ddv);
    near(v, 0.5f, 1e-7);
    near(dv, 0.75f, 1e-6);
}

static void test_blend(void **st)
{
    (void)st;
    float v, dv, ddv;
    rc_blend_eval(0.4f, -2.0f, 0.1f, 0.0f, &v, &dv, &ddv);
    near(v, 0.4f, 1e-7);
    near(dv, -2.0f, 1e-6);
    const float h = 1e-3f;
    float v1, dv1, dd1, v2, dv2, dd2;
    rc_blend_eval(0.4f, -2.0f, 0.1f, 0.05f - h, &v1, &dv1, &dd1);
    rc_blend_eval(0.4f, -2.0f, 0.1f, 0.05f + h, &v2, &dv2, &dd2);
    rc_blend_eval(0.4f, -2.0f, 0.1f, 0.05f, &v, &dv, &ddv);
    near((v2 - v1) / (2 * h), dv, 1e-3);
    near((dv2 - dv1) / (2 * h), ddv, 1e-2);
    rc_blend_eval(0.4f, -2.0f, 0.1f, 1.0f, &v, &dv, &ddv);
    assert_true(fabsf(v) < 1e-3f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pfl_drives_y_to_zero),
        cmocka_unit_test(test_pfl_curved_constraint),
        cmocka_unit_test(test_pump_reaches_target),
        cmocka_unit_test(test_pump_cap),
        cmocka_unit_test(test_barrier_matches_potential),
        cmocka_unit_test(test_pump_with_noise),
        cmocka_unit_test(test_pump_against_bar_friction),
        cmocka_unit_test(test_pump_damps),
        cmocka_unit_test(test_land_removes_energy),
        cmocka_unit_test(test_land_periodic_bounded),
        cmocka_unit_test(test_table_edges),
        cmocka_unit_test(test_blend),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_swing.c: hanging control against the reduced-model plant: PFL drives y to zero, the pump reaches its
 * target from rest within the cap and the actuator limits (the climb within 3.6 s, the per-half-swing law),
 * against bar friction, sensor noise and a robot that is not the belief, damping, tables at their edges, the
 * handover blend, the landing law. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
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
    double lev_max;   /* the climb's level (the energy the swing reaches on the bare constraint), its highest */
    double sat_max;   /* s: the longest stretch of torque at the actuator's limit */
    double th1_max;   /* rad: the largest |theta1| (the bar's hump is above 2.8 rad on the constraints here) */
    double e_after;   /* the energy at the extreme after the target's, the shoulder on the bare constraint */
    double e0;        /* the energy at the start */
    double ext_first; /* the level at the first extreme */
    double ext_max;   /* the highest level at the extremes after it */
    int near_miss;    /* back extremes before the target's whose level was within 1 J of it (each costs a period) */
    double miss_max;  /* J: the largest |level - target| of those */
} pump_result_t;

/* Deterministic sensor noise (uniform, +-amplitude) for the robustness cases. */
static uint32_t lcg = 12345u;
static float noise(float amp)
{
    lcg = lcg * 1664525u + 1013904223u;
    return amp * (2.0f * (float)(lcg >> 8) / 16777216.0f - 1.0f);
}

static float noise_ang, noise_rate;
static double bar_c;          /* the plant's friction at the bar, N m s/rad */
static float loss_max = -1.0f; /* >= 0: overrides the pump's largest believed loss */
static bool no_climb;          /* the per-half-swing law from rest (the climb off) */
static float con_k = 0.5f, con_b = 0.0f; /* the swing's constraint theta2 = k theta1 + b */
static double plant_m2 = 1.0, plant_lc1 = 1.0; /* the plant's link-2 mass and inertia, and lc1, against the belief */

/* Each pump test starts from the nominal case (a failed test leaves its settings behind otherwise). */
static void pump_defaults(void)
{
    noise_ang = noise_rate = 0.0f;
    bar_c = 0.0;
    loss_max = -1.0f;
    no_climb = false;
    con_k = 0.5f;
    con_b = 0.0f;
    plant_m2 = plant_lc1 = 1.0;
}

/* The pump from the plant state x0 (theta1, theta2, theta1', theta2'), on theta2 = con_k theta1 + con_b plus,
 * with blend_tb > 0, the phase machine's C1 blend from x0's offset off the constraint (time constant blend_tb),
 * until the target at a back extreme (where take-off starts), then the bare constraint to the next extreme. */
static pump_result_t pump_run(const double x0[4], double blend_tb, float e_target, float e_cap)
{
    acrobot_sim_t s;
    sim_init(&s);
    sim_set_state(&s, x0[0], x0[1], x0[2], x0[3]);
    s.bar_viscous = bar_c;
    s.par[0].m2 *= plant_m2;
    s.par[0].I2 *= plant_m2;
    s.par[0].lc1 *= plant_lc1;
    rc_model_t m;
    rc_model_init(&m, false);
    const rc_gains_t g = {400.0f, 40.0f};
    rc_pump_cfg_t c;
    rc_pump_cfg_default(&c);
    if (loss_max >= 0.0f)
        c.loss_max = loss_max;
    if (no_climb)
        c.a_climb = 0.0f;
    rc_pump_t p;
    const rc_joint_t j0 = joints(&s);
    rc_pump_reset(&p, rc_model_energy(&m, &j0));
    const float by0 = j0.th2 - (con_k * j0.th1 + con_b), bdy0 = j0.dth2 - con_k * j0.dth1;
    pump_result_t res = {-1, 0, 0, 0, 0, 0, 0, 0, 0, -1, 0, 0, 0, 0, 0};
    res.e0 = rc_model_energy(&m, &j0);
    double sat = 0.0;
    int sgn_last = 0, n_ext = 0;
    int after = -1; /* ticks since the target was reached (then the shoulder holds the bare constraint) */
    for (int i = 0; i < 60000; i++) {
        rc_joint_t j = joints(&s);
        if (fabs(s.th1) > res.th1_max) res.th1_max = fabs(s.th1);
        j.th1 += noise(noise_ang); j.th2 += noise(noise_ang);
        j.dth1 += noise(noise_rate); j.dth2 += noise(noise_rate);
        const float e = rc_model_energy(&m, &j);
        rc_ref_t r = {con_k * j.th1 + con_b, con_k, 0, 0, 0, 0};
        rc_outputs_t o = {0};
        o.grip_close[0] = true;
        if (after >= 0) {
            /* after the target: the bare constraint to the next extreme, whose energy is the swing's level there */
            float d11, d12, d22;
            rc_dyn_mass(&m.hang, j.th2, &d11, &d12, &d22);
            const double p1 = (double)d11 * s.dth1 + (double)d12 * s.dth2;
            if (after > 200 && p1 < 0.0) { /* the front extreme after the back one of the target */
                res.e_after = sim_energy(&s);
                break;
            }
            o.tau = clamp_tau(rc_pfl_torque(&m.hang, &j, &r, &g, 0, 0));
            sim_step(&s, &o, 1e-3, 4);
            after++;
            continue;
        }
        rc_pump_step(&p, &c, &m.hang, &j, e, e_target, e_cap, 1e-3f, &r);
        if (blend_tb > 0.0) {
            float bo, bd, bdd;
            rc_blend_eval(by0, bdy0, (float)blend_tb, (float)(i * 1e-3), &bo, &bd, &bdd);
            r.off += bo;
            r.doff += bd;
            r.ddoff += bdd;
        }
        o.tau = clamp_tau(rc_pfl_torque(&m.hang, &j, &r, &g, 0, 0));
        if (fabs((double)o.tau) > res.tau_max) res.tau_max = fabs((double)o.tau);
        sat = fabs((double)o.tau) >= RC_ROBOT_TAU_MAX ? sat + 1e-3 : 0.0;
        if (sat > res.sat_max) res.sat_max = sat;
        if (fabs((double)j.dth2) > res.rate_max) res.rate_max = fabs((double)j.dth2);
        if (fabs((double)j.th2) > res.th2_max) res.th2_max = fabs((double)j.th2);
        if ((double)e > res.e_max) res.e_max = e;
        if (p.climb && p.lev_built > 0 && (double)p.lev > res.lev_max) res.lev_max = p.lev;
        if (p.sgn != sgn_last) { /* an extreme (or the first half-swing's start) */
            if (sgn_last != 0 && n_ext++ > 0 && (double)p.e_ext > res.ext_max)
                res.ext_max = p.e_ext;
            if (n_ext == 1)
                res.ext_first = p.e_ext;
            sgn_last = p.sgn;
        }
        if (p.back_extreme && !p.at_target && res.t_reach < 0 && fabs((double)p.e_ext - (double)e_target) <= 1.0) {
            res.near_miss++;
            res.miss_max = fmax(res.miss_max, fabs((double)p.e_ext - (double)e_target));
        }
        if (p.back_extreme && p.at_target && res.t_reach < 0) {
            res.t_reach = i * 1e-3;
            res.e_final = p.e_ext;
            after = 0;
        }
        sim_step(&s, &o, 1e-3, 4);
    }
    return res;
}

static pump_result_t pump_from_rest(float e_target, float e_cap)
{
    static const double rest[4] = {0.0, 0.0, 0.0, 0.0};
    return pump_run(rest, 0.0, e_target, e_cap);
}

/* The limits every pump from rest keeps: the actuator's torque, never at its limit for long (a fault after
 * sat_time_max, 0.2 s), the shoulder's rate and range, no swing over the bar. */
static void assert_limits(const pump_result_t *r)
{
    assert_true(r->tau_max <= RC_ROBOT_TAU_MAX);
    assert_true(r->sat_max < 0.1);
    assert_true(r->rate_max <= RC_ROBOT_RATE_MAX);
    assert_true(r->th2_max <= RC_ROBOT_THETA2_MAX);
    assert_true(r->th1_max < 2.8);
}

/* From hanging at rest to the target at a back extreme (where take-off starts), across the take-off range, every
 * half joule from 8 J to the most the firmware accepts (phase.c: 0.97 of the highest swing below the bar on this
 * constraint, the cap at most 0.99 of it; a target above that swing can only be met by going over the bar). The
 * climb gets there at the third extreme, within 3.6 s: with the take-off's second (about 1 s) and the IMU's
 * calibration (0.3 s), the first release within 5 s of starting at rest. The level it reaches is the swing's: on
 * the bare constraint the next extreme's energy is within 0.3 J of it. The climb's cap is on the level; the
 * energy itself holds the joules of the shoulder's fast flips (printed), which it gives back. */
static void test_pump_reaches_target(void **st)
{
    (void)st;
    pump_defaults();
    rc_model_t mb;
    rc_model_init(&mb, false);
    const float barrier = rc_swing_barrier(&mb, 0.5f, 0.0f);
    double t_worst = 0.0;
    for (float et = 8.0f; et < 0.97f * barrier + 0.5f; et += 0.5f) {
        if (et > 0.97f * barrier)
            et = 0.97f * barrier;
        const float cap = et + 0.1f * et < 0.99f * barrier ? et + 0.1f * et : 0.99f * barrier;
        const pump_result_t r = pump_from_rest(et, cap);
        printf("pump to %.2f J: reached %.3f J at %.2f s (%.3f J at the next extreme); peak level %.2f J (cap %.2f), "
               "energy %.1f J, |tau| %.1f N m (at the limit %.3f s), |theta2'| %.1f rad/s, |theta2| %.0f deg, "
               "|theta1| %.2f rad\n", (double)et, r.e_final, r.t_reach, r.e_after, r.lev_max, (double)cap, r.e_max,
               r.tau_max, r.sat_max, r.rate_max, r.th2_max * 180 / 3.14159265, r.th1_max);
        assert_true(r.t_reach > 0 && r.t_reach <= 3.6);
        near(r.e_final, et, 0.15 + 1e-3);
        near(r.e_after, et, 0.3);
        assert_true(r.lev_max <= (double)cap);
        assert_limits(&r);
        t_worst = r.t_reach > t_worst ? r.t_reach : t_worst;
    }
    printf("climb: worst %.2f s\n", t_worst);
}

/* The per-half-swing law (damping to rest, the pump on constraints the climb is not for; the climb off) still
 * reaches its targets from rest within the limits, as before the climb (12-17 s). */
static void test_pump_per_half_swing(void **st)
{
    (void)st;
    pump_defaults();
    rc_model_t mb;
    rc_model_init(&mb, false);
    const float barrier = rc_swing_barrier(&mb, 0.5f, 0.0f);
    const float targets[] = {8.0f, 15.0f, 22.0f, 28.0f, 31.0f, 34.0f, 0.97f * barrier};
    no_climb = true;
    for (unsigned i = 0; i < sizeof targets / sizeof targets[0]; i++) {
        const float et = targets[i], cap = et + 0.1f * et < 0.99f * barrier ? et + 0.1f * et : 0.99f * barrier;
        const pump_result_t r = pump_from_rest(et, cap);
        printf("per half-swing to %.2f J: reached %.3f J at %.2f s; peak energy %.2f J (cap %.1f), |tau| %.1f N m, "
               "|theta2'| %.1f rad/s, |theta2| %.0f deg\n", (double)et, r.e_final, r.t_reach, r.e_max, (double)cap,
               r.tau_max, r.rate_max, r.th2_max * 180 / 3.14159265);
        assert_true(r.t_reach > 0 && r.t_reach < 40.0);
        near(r.e_final, et, 0.15 + 1e-3);
        assert_true(r.e_max <= (double)cap);
        assert_limits(&r);
    }
    no_climb = false;
}

/* Friction at the bar, which no shoulder torque cancels, takes energy every half-swing. The climb's level is
 * measured, so it pays what the bar takes as it goes: within 3.6 s still, up to 2.5x the realistic profile's
 * 0.02 N m s/rad. The per-half-swing law learns that loss; without the loss term it stalls short of the target,
 * where a small amplitude's growth just covers the loss. */
static void test_pump_against_bar_friction(void **st)
{
    (void)st;
    pump_defaults();
    const double cs[] = {0.01, 0.02, 0.05};
    const float targets[] = {15.0f, 28.0f, 34.0f};
    for (unsigned i = 0; i < 3; i++)
        for (unsigned j = 0; j < 3; j++) {
            bar_c = cs[i];
            const float et = targets[j], cap = et + 0.1f * et;
            const pump_result_t r = pump_from_rest(et, cap);
            printf("bar friction %.2f N m s/rad, pump to %.0f J: reached %.3f J at %.2f s (%.3f J at the next "
                   "extreme, the bar's friction in between), peak level %.2f J\n", cs[i], (double)et, r.e_final,
                   r.t_reach, r.e_after, r.lev_max);
            assert_true(r.t_reach > 0 && r.t_reach <= 3.6);
            near(r.e_final, et, 0.15 + 1e-3);
            assert_true(r.lev_max <= (double)cap);
            assert_limits(&r);
            no_climb = true;
            const pump_result_t h = pump_from_rest(et, cap);
            no_climb = false;
            printf("  per half-swing: reached %.3f J at %.2f s, peak %.2f J\n", h.e_final, h.t_reach, h.e_max);
            assert_true(h.t_reach > 0 && h.t_reach < 40.0);
            near(h.e_final, et, 0.15 + 1e-3);
            assert_true(h.e_max <= (double)cap);
        }
    /* the per-half-swing law believing in no loss stalls */
    bar_c = 0.02;
    loss_max = 0.0f;
    no_climb = true;
    const pump_result_t r0 = pump_from_rest(34.0f, 37.4f);
    no_climb = false;
    loss_max = -1.0f;
    bar_c = 0.0;
    printf("without the loss term: %s\n", r0.t_reach < 0 ? "never reached 34 J in 60 s" : "reached");
    assert_true(r0.t_reach < 0);
}

/* With sensor noise the pump still finds its extremes (no chatter at p1 = 0: the climb's p1 follows its
 * gravity-torque rate) and never goes over the bar: the highest swing below the bar on theta2 = theta1/2
 * (rc_swing_barrier), 0.95 of it as the planner does. */
static void test_pump_with_noise(void **st)
{
    (void)st;
    pump_defaults();
    rc_model_t m;
    rc_model_init(&m, false);
    const float barrier = rc_swing_barrier(&m, 0.5f, 0.0f);
    const float et = 0.95f * barrier, cap = 0.99f * barrier;
    noise_ang = 0.002f;
    noise_rate = 0.05f;
    const pump_result_t r = pump_from_rest(et, cap);
    no_climb = true;
    const pump_result_t h = pump_from_rest(et, cap);
    no_climb = false;
    noise_ang = noise_rate = 0.0f;
    printf("barrier %.2f J; with noise (2 mrad, 0.05 rad/s) to %.2f J: %.3f J at %.2f s (%.3f J at the next "
           "extreme), peak level %.2f J, max |theta1| %.2f rad; per half-swing %.3f J at %.2f s, peak %.2f J, max "
           "|theta1| %.2f rad\n", (double)barrier, (double)et, r.e_final, r.t_reach, r.e_after, r.lev_max, r.th1_max,
           h.e_final, h.t_reach, h.e_max, h.th1_max);
    assert_true(r.t_reach > 0 && r.t_reach <= 3.6);
    near(r.e_final, et, 0.15 + 1e-3);
    assert_true(r.lev_max < (double)barrier);
    assert_limits(&r);
    assert_true(h.t_reach > 0 && h.t_reach < 40.0);
    assert_true(h.th1_max < 3.14159);
    assert_true(h.e_max < (double)barrier);
}

/* A robot that is not the belief (link 2 +-10 % in mass and inertia, lc1 +-5 %) and constraints around the
 * planner's (k 0.3..1, b +-0.2): the climb never takes the swing over the bar, and reaches every target, within
 * 3.6 s on the planner's constraint, within 9 s on the others (a miss at the third extreme costs a period). Outside
 * the constraints it knows (k < 0 or > 1, |b| > 0.3) the per-half-swing law pumps. */
static void test_pump_climb_robust(void **st)
{
    (void)st;
    pump_defaults();
    static const double plants[][2] = {{1.1, 1.0}, {0.9, 1.0}, {1.0, 1.05}, {1.0, 0.95}, {1.05, 0.97}};
    for (unsigned i = 0; i < sizeof plants / sizeof plants[0]; i++) {
        plant_m2 = plants[i][0];
        plant_lc1 = plants[i][1];
        for (float et = 8.0f; et <= 34.0f; et += 2.0f) {
            const pump_result_t r = pump_from_rest(et, 1.1f * et);
            if (!(r.t_reach > 0 && r.t_reach <= 3.6))
                printf("plant m2 x %.2f, lc1 x %.2f, to %.0f J: %.2f s\n", plants[i][0], plants[i][1], (double)et,
                       r.t_reach);
            assert_true(r.t_reach > 0 && r.t_reach <= 3.6);
            near(r.e_final, et, 0.15 + 1e-3);
            assert_limits(&r);
        }
    }
    plant_m2 = plant_lc1 = 1.0;
    static const float kb[][2] = {{0.3f, 0.0f}, {0.4f, 0.0f}, {0.6f, 0.0f}, {0.8f, 0.0f}, {1.0f, 0.0f},
                                  {0.5f, 0.2f}, {0.5f, -0.2f}, {0.0f, 0.0f}};
    rc_model_t mb;
    rc_model_init(&mb, false);
    for (unsigned i = 0; i < sizeof kb / sizeof kb[0]; i++) {
        con_k = kb[i][0];
        con_b = kb[i][1];
        const float barrier = rc_swing_barrier(&mb, con_k, con_b);
        double worst = 0.0, th1 = 0.0;
        for (float et = 8.0f; et < 0.95f * barrier; et += 3.0f) {
            const float cap = et + 0.1f * et < 0.99f * barrier ? et + 0.1f * et : 0.99f * barrier;
            const pump_result_t r = pump_from_rest(et, cap);
            worst = r.t_reach < 0 || r.t_reach > worst ? (r.t_reach < 0 ? 99.0 : r.t_reach) : worst;
            th1 = r.th1_max > th1 ? r.th1_max : th1;
            assert_true(r.t_reach > 0 && r.t_reach < 9.0);
            near(r.e_final, et, 0.15 + 1e-3);
            assert_true(r.th1_max < 2.9);
            assert_true(r.tau_max <= RC_ROBOT_TAU_MAX && r.rate_max <= RC_ROBOT_RATE_MAX);
            assert_true(r.th2_max <= RC_ROBOT_THETA2_MAX);
        }
        printf("constraint k %.1f, b %+.1f (barrier %.2f J): worst %.2f s, max |theta1| %.2f rad\n", (double)con_k,
               (double)con_b, (double)barrier, worst, th1);
    }
    con_k = 0.5f;
    con_b = 0.0f;
}

/* A swing of energy E on theta2 = con_k theta1 + con_b with the arm off it by off, doff (the state a landing or a
 * catch leaves; the pump's blend takes it back): link 1 at frac of the bare swing's extreme on side dir (+-1),
 * moving with sign mv (+-1; 0: at rest there, the energy then whatever the posture and doff give). */
static void swing_state(float e, float frac, float dir, float mv, double off, double doff, double x[4])
{
    rc_model_t m;
    rc_model_init(&m, false);
    float th_e = 0.0f;   /* the extreme on side dir: where the potential reaches the energy */
    for (float th = 0.0f; th < 3.1f; th += 1e-4f)
        if (rc_model_potential(&m, dir * th, con_k * dir * th + con_b) >= e) {
            th_e = dir * th;
            break;
        }
    const double k = (double)con_k, th1 = (double)(frac * th_e), th2 = k * th1 + (double)con_b + off;
    float d11, d12, d22;
    rc_dyn_mass(&m.hang, (float)th2, &d11, &d12, &d22);
    /* E = V + 1/2 (d11 w^2 + 2 d12 w (k w + doff) + d22 (k w + doff)^2), solved for w of sign mv */
    const double ke = (double)e - (double)rc_model_potential(&m, (float)th1, (float)th2);
    const double qa = 0.5 * ((double)d11 + 2.0 * k * (double)d12 + k * k * (double)d22);
    const double qb = ((double)d12 + k * (double)d22) * doff, qc = 0.5 * (double)d22 * doff * doff - ke;
    const double disc = qb * qb - 4.0 * qa * qc;
    const double w = mv == 0.0f || disc < 0.0 ? 0.0 : (-qb + (double)mv * sqrt(disc)) / (2.0 * qa);
    x[0] = th1;
    x[1] = th2;
    x[2] = w;
    x[3] = k * w + doff;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : (x > y ? 1 : 0);
}

/* The climb from a swing (after a catch or a landing, a stalled take-off): from energies below and above the next
 * leap's target (3 J to 29.4 J, e_wrap: a catch above it is landed first, and the landing hands over below 26.5 J)
 * to every target of the range (8 J to 0.97 of the barrier), at six phases of the swing, with the arm on the
 * constraint or off it (0.6 rad, -3 rad/s; -0.8 rad, +4 rad/s: the posture a catch or a landing leaves, which the
 * phase machine's 0.3 s blend takes back): 540 starts. Each reaches its target at a back extreme (where take-off
 * starts) within 0.15 J, the next extreme on the bare constraint within 0.3 J, within 8 s, half of them within
 * 3 s and nine in ten within 5.5 s (the swing's period is 2.5-4 s near the top; a back extreme missed costs one);
 * within the actuator's limits (the torque at its limit for less than 0.15 s at a time), never over the bar (|theta1| < 2.8 rad), the level at no extreme after the first
 * above the cap or the first's. The per-half-swing law (the pump after a catch before) from the same states on
 * the constraint, at the bottom and at the front extreme (60 of them), for comparison. */
static void test_pump_from_swing(void **st)
{
    (void)st;
    pump_defaults();
    rc_model_t mb;
    rc_model_init(&mb, false);
    const float barrier = rc_swing_barrier(&mb, 0.5f, 0.0f);
    const float levels[] = {3.0f, 10.0f, 18.0f, 26.5f, 29.4f};
    const float targets[] = {8.0f, 15.0f, 22.0f, 28.0f, 31.0f, 0.97f * barrier};
    static const float ph[][3] = {{0.0f, 1.0f, 1.0f}, {0.0f, 1.0f, -1.0f}, {0.6f, 1.0f, 1.0f}, {0.6f, -1.0f, 1.0f},
                                  {1.0f, 1.0f, 0.0f}, {1.0f, -1.0f, 0.0f}};
    static const double arm[][3] = {{0.0, 0.0, 0.0}, {0.6, -3.0, 0.3}, {-0.8, 4.0, 0.3}};
    enum { N = 5 * 6 * 6 * 3 };
    static double ts[N], th[N];
    int n = 0, nh = 0, n_miss = 0;
    double tau = 0.0, sat = 0.0, rate = 0.0, th2 = 0.0, th1 = 0.0, miss = 0.0;
    printf("from E (J) to target (J): climb fastest..slowest s [per-half-swing law, at the bottom and the front "
           "extreme]\n");
    for (unsigned li = 0; li < sizeof levels / sizeof levels[0]; li++)
        for (unsigned ti = 0; ti < sizeof targets / sizeof targets[0]; ti++) {
            double tw = 0.0, tb = 99.0, hw = 0.0, hb = 99.0;
            const float et = targets[ti];
            const float cap = et + 0.1f * et < 0.99f * barrier ? et + 0.1f * et : 0.99f * barrier;
            for (unsigned pi = 0; pi < sizeof ph / sizeof ph[0]; pi++)
                for (unsigned ai = 0; ai < sizeof arm / sizeof arm[0]; ai++) {
                    double x[4];
                    swing_state(levels[li], ph[pi][0], ph[pi][1], ph[pi][2], arm[ai][0], arm[ai][1], x);
                    const pump_result_t r = pump_run(x, arm[ai][2], et, cap);
                    const bool ok = r.t_reach > 0 && r.t_reach <= 8.0 && fabs(r.e_final - (double)et) <= 0.151 &&
                                    fabs(r.e_after - (double)et) <= 0.3 && r.th1_max < 2.8 &&
                                    r.ext_max <= fmax((double)cap, r.ext_first) + 1e-3;
                    if (!ok)
                        printf("from E0 %.2f J (%.2f %.2f %.2f %.2f) to %.2f J: %.3f J at %.2f s (next extreme %.3f "
                               "J), extremes' level: first %.2f, then at most %.2f (cap %.2f), |theta1| %.2f\n", r.e0,
                               x[0], x[1], x[2], x[3], (double)et, r.e_final, r.t_reach, r.e_after, r.ext_first,
                               r.ext_max, (double)cap, r.th1_max);
                    assert_true(ok);
                    /* the limits of assert_limits, but the torque at its limit up to 0.15 s at a time (the saturation
                     * fault is at 0.2 s): a start with the arm 0.6 rad off and the swing's level at 2.8 J (10 J
                     * with the arm's motion) pumps at full amplitude while the blend still moves the arm (0.12 s) */
                    assert_true(r.tau_max <= RC_ROBOT_TAU_MAX && r.sat_max < 0.15);
                    assert_true(r.rate_max <= RC_ROBOT_RATE_MAX && r.th2_max <= RC_ROBOT_THETA2_MAX);
                    tau = fmax(tau, r.tau_max);
                    sat = fmax(sat, r.sat_max);
                    rate = fmax(rate, r.rate_max);
                    th2 = fmax(th2, r.th2_max);
                    th1 = fmax(th1, r.th1_max);
                    ts[n++] = r.t_reach;
                    if (r.near_miss > 0) {
                        n_miss++;
                        miss = fmax(miss, r.miss_max);
                    }
                    tw = fmax(tw, r.t_reach);
                    tb = fmin(tb, r.t_reach);
                    if (ai == 0 && (pi == 0 || pi == 4)) {
                        no_climb = true;
                        const pump_result_t h = pump_run(x, 0.0, et, cap);
                        no_climb = false;
                        th[nh++] = h.t_reach < 0 ? 99.0 : h.t_reach;
                        hw = fmax(hw, th[nh - 1]);
                        hb = fmin(hb, th[nh - 1]);
                    }
                }
            printf("  %4.1f -> %5.2f: %.2f..%.2f s [%.2f..%.2f s]\n", (double)levels[li], (double)et, tb, tw, hb,
                   hw);
        }
    qsort(ts, (size_t)n, sizeof ts[0], cmp_double);
    qsort(th, (size_t)nh, sizeof th[0], cmp_double);
    printf("climb from a swing, %d starts: median %.2f s, 90 %% within %.2f s, worst %.2f s; peak |tau| %.1f N m (at "
           "the limit %.3f s at most), |theta2'| %.1f rad/s, |theta2| %.0f deg, |theta1| %.2f rad. Per-half-swing "
           "law, %d starts: median %.2f s, worst %.2f s\n", n, ts[n / 2], ts[(9 * n) / 10], ts[n - 1], tau, sat,
           rate, th2 * 180 / 3.14159265, th1, nh, th[nh / 2], th[nh - 1]);
    printf("climb from a swing: %d of %d starts meet a back extreme within 1 J of the target but outside 0.15 J "
           "before reaching it (a period lost each), the worst %.3f J off\n", n_miss, n, miss);
    assert_true(ts[n / 2] <= 3.0);
    assert_true(ts[(9 * n) / 10] <= 5.5);
    /* a back extreme within a joule of the target but outside the tolerance: at most 12 % of the starts (14.3 %,
     * 77 of 540, with the level judged as far ahead as from rest; 58 now) */
    assert_true(n_miss * 100 <= 12 * n);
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

/* The cap holds even when the target is set above it: the climb aims at the cap, and its level (the energy the
 * swing reaches) stays below it, the swing never over the bar; so does the per-half-swing law's energy. */
static void test_pump_cap(void **st)
{
    (void)st;
    pump_defaults();
    const pump_result_t r = pump_from_rest(60.0f, 30.0f);
    no_climb = true;
    const pump_result_t h = pump_from_rest(60.0f, 30.0f);
    no_climb = false;
    printf("target 60 J, cap 30 J: climb's peak level %.2f J, max |theta1| %.2f rad; per half-swing peak energy "
           "%.2f J\n", r.lev_max, r.th1_max, h.e_max);
    assert_true(r.t_reach < 0 && h.t_reach < 0); /* never at the target */
    assert_true(r.lev_max <= 30.0 + 1.0);
    assert_true(r.th1_max < 2.8);
    assert_true(h.e_max <= 30.0 + 3.5); /* the cap stops the pumping; a swing's energy wobbles ~5 % inside it */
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

/* The landing's target with the next leap armed (rc_land_target): e_pump plus the margin, or the safe share of the
 * plan constraint's barrier when that is higher (the pump takes over any swing below it), never above the top
 * share; and when a landing is over (rc_land_done): below e_pump at once, below the target once the arm is out of
 * a fold. */
static void test_land_target(void **st)
{
    (void)st;
    rc_land_cfg_t c;
    rc_land_cfg_default(&c, (float)RC_ROBOT_TAU_MAX, (float)RC_ROBOT_RATE_MAX);
    rc_model_t m;
    rc_model_init(&m, false);
    const float bar = rc_swing_barrier(&m, 0.5f, 0.0f);   /* 35.94 J (TABLE I, k = 0.5, b = 0) */
    near(bar, 35.94, 0.05);
    assert_true(c.margin > 0.0f && c.safe_frac < c.top_frac && c.top_frac < 1.0f);
    /* a low e_pump: the pump takes over anything under the safe share and trims the rest */
    near(rc_land_target(&c, 14.8f, bar), c.safe_frac * bar, 1e-4);
    near(rc_land_target(&c, 28.8f, bar), c.safe_frac * bar, 1e-4);
    /* an e_pump near the barrier (the planner's largest: 0.95 of it; the phase machine's refusal: above 0.97) */
    const float ep = 0.965f * bar;
    near(rc_land_target(&c, ep, bar), c.top_frac * bar, 1e-4);      /* e_pump + margin is over the top share */
    near(rc_land_target(&c, 0.94f * bar, bar), c.top_frac * bar < 0.94f * bar + c.margin ? c.top_frac * bar
                                                : 0.94f * bar + c.margin, 1e-4);
    float last = 0.0f;
    for (float e = 5.0f; e <= 0.97f * bar; e += 0.25f) {   /* monotone, at or above e_pump, never over the top */
        const float t = rc_land_target(&c, e, bar);
        assert_true(t >= last && t >= e && t <= c.top_frac * bar + 1e-5f && t >= c.safe_frac * bar - 1e-5f);
        last = t;
    }
    /* over: below e_pump whatever the arm does; below the target only with the arm out of a fold */
    const float tg = rc_land_target(&c, 28.8f, bar);
    assert_true(rc_land_done(&c, tg, 28.8f, 28.7f, 12.0f));
    assert_true(rc_land_done(&c, tg, 28.8f, tg - 0.1f, 0.5f * c.calm_rate));
    assert_true(rc_land_done(&c, tg, 28.8f, tg - 0.1f, -0.5f * c.calm_rate));
    assert_false(rc_land_done(&c, tg, 28.8f, tg - 0.1f, 2.0f * c.calm_rate));
    assert_false(rc_land_done(&c, tg, 28.8f, tg + 0.1f, 0.0f));
    assert_false(rc_land_done(&c, tg, 28.8f, 60.0f, 0.0f));
}

/* The climb's damping amplitude from a swing above its target (rc_pump_trim_amp): what takes the excess out at
 * trim_rate of the level per radian, within trim_min..a_trim; a_trim at or below the target (the level's own cut
 * then, as from rest). */
static void test_pump_trim_amp(void **st)
{
    (void)st;
    rc_pump_cfg_t c;
    rc_pump_cfg_default(&c);
    assert_true(c.trim_rate > 0.0f && c.trim_min > 0.0f && c.trim_min < c.a_trim);
    /* 31.7 J to 28.8 J: 2.9 J of 31.7 J at 0.2 per rad: 0.457 rad */
    near(rc_pump_trim_amp(&c, 31.7f, 28.8f), (31.7f - 28.8f) / (c.trim_rate * 31.7f), 1e-5);
    /* the amplitude takes out the excess: trim_rate x A x level = level - target */
    for (float lv = 27.0f; lv < 36.0f; lv += 0.5f) {
        const float a = rc_pump_trim_amp(&c, lv, 26.5f);
        if (a > c.trim_min && a < c.a_trim)
            near(c.trim_rate * a * lv, lv - 26.5f, 1e-4);
        assert_true(a >= c.trim_min - 1e-6f && a <= c.a_trim + 1e-6f);
    }
    near(rc_pump_trim_amp(&c, 28.9f, 28.8f), c.trim_min, 1e-7);    /* a small excess: the least amplitude */
    near(rc_pump_trim_amp(&c, 60.0f, 14.8f), c.a_trim, 1e-7);      /* a large one: all of it */
    near(rc_pump_trim_amp(&c, 20.0f, 28.8f), c.a_trim, 1e-7);      /* below the target */
    near(rc_pump_trim_amp(&c, 28.8f, 28.8f), c.a_trim, 1e-7);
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
        cmocka_unit_test(test_pump_per_half_swing),
        cmocka_unit_test(test_pump_climb_robust),
        cmocka_unit_test(test_pump_from_swing),
        cmocka_unit_test(test_pump_damps),
        cmocka_unit_test(test_land_removes_energy),
        cmocka_unit_test(test_land_periodic_bounded),
        cmocka_unit_test(test_table_edges),
        cmocka_unit_test(test_blend),
        cmocka_unit_test(test_land_target),
        cmocka_unit_test(test_pump_trim_amp),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

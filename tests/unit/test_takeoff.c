/* test_takeoff.c: the take-off's start for the robot a model describes (takeoff.c, rc_to_start_*): for the
 * planner's own robot it is the planner's start; for robots off the belief, swung from it along the plan's
 * take-off table (an independent forward integration in double), they release at the plan's theta10'. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <math.h>
#include <cmocka.h>
#include "ricochet/control.h"
#include "ricochet/model.h"
#include "robot_params.h"
#include "fixture_planner_plans.h"

#define N_PLANS (sizeof PLANS / sizeof PLANS[0])
#define STEPS 256u

static rc_table_t to_table(unsigned i)
{
    const rc_table_t t = {PLANS[i].to_y, PLANS[i].to_m, PLANS[i].nto, PLANS[i].theta1_to, PLANS[i].theta10, false};
    return t;
}

/* Plan i's pass down to lo, two steps a call as the pump runs it: its end state in *s, the calls it took. */
static rc_to_start_state_t pass(const rc_model_t *m, const rc_table_t *tab, unsigned i, float lo, rc_to_start_t *s,
                                unsigned *calls)
{
    rc_to_start_begin(s, &m->hang, tab, PLANS[i].theta10, PLANS[i].dtheta10, lo, STEPS);
    *calls = 0u;
    while (s->state == RC_TO_START_RUNNING) {
        rc_to_start_step(s, &m->hang, tab, 2u);
        (*calls)++;
    }
    return s->state;
}

static rc_to_start_state_t run(const rc_model_t *m, const rc_table_t *tab, unsigned i, float lo, float *th_s,
                               unsigned *calls)
{
    rc_to_start_t s;
    const rc_to_start_state_t st = pass(m, tab, i, lo, &s, calls);
    *th_s = s.th_start;
    return st;
}

/* theta1' at theta10 from rest at th_s on theta2 = phi(theta1): RK4 in time (0.1 ms), double, the crossing
 * located by a linear step fraction. The constrained row 1 written from the model's A, B, C, W4, W5. */
static const rc_bend_t *g_bend;          /* the table's bend and offset shape the RK4 runs along (none: NULL, 0) */
static float g_amp, g_full, g_end;

static double accel(const rc_model_t *m, const rc_table_t *tab, double th, double w)
{
    float phi, dphi, ddphi;
    rc_table_eval(tab, (float)th, &phi, &dphi, &ddphi);
    if (g_bend) {
        float y, dy, ddy;
        rc_bend_eval(g_bend, (float)th, &y, &dy, &ddy);
        phi += y, dphi += dy, ddphi += ddy;
    }
    if (g_amp != 0.0f) {
        float y, dy, ddy;
        rc_offset_shape((float)th, g_full, g_end, &y, &dy, &ddy);
        phi += g_amp * y, dphi += g_amp * dy, ddphi += g_amp * ddy;
    }
    const rc_dyn_t *d = &m->hang;
    const double A = d->A, B = d->B, C = d->C, W4 = d->W4, W5 = d->W5, g = d->g;
    const double p = phi, dp = dphi, ddp = ddphi;
    const double c2 = cos(p), s2 = sin(p);
    const double d11 = A + 2.0 * B * c2, d12 = C + B * c2;
    const double a = d11 + d12 * dp, b = d12 * ddp - B * s2 * dp * (2.0 + dp);
    const double c = g * (W4 * sin(th) + W5 * sin(th + p));
    return -(b * w * w + c) / a;
}

/* theta1' at th_q from theta1' = w0 at th_s, by that RK4; -1 if it stalls first. */
static double rate_from(const rc_model_t *m, const rc_table_t *tab, double th_s, double w0, double th_q)
{
    double th = th_s, w = w0;
    const double h = 1e-4;
    for (int k = 0; k < 200000; k++) {
        const double k1t = w, k1w = accel(m, tab, th, w);
        const double k2t = w + 0.5 * h * k1w, k2w = accel(m, tab, th + 0.5 * h * k1t, k2t);
        const double k3t = w + 0.5 * h * k2w, k3w = accel(m, tab, th + 0.5 * h * k2t, k3t);
        const double k4t = w + h * k3w, k4w = accel(m, tab, th + h * k3t, k4t);
        const double th_n = th + h / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t);
        const double w_n = w + h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
        if (th_n >= th_q)
            return w + (th_q - th) / (th_n - th) * (w_n - w);
        if (w_n < 0.0 && th_n > th_s + 0.1)
            return -1.0;
        th = th_n;
        w = w_n;
    }
    return -1.0;
}

/* theta1' at th_q (theta10 for the release rate, or any point on the way) from rest at th_s. */
static double rate_at(const rc_model_t *m, const rc_table_t *tab, double th_s, double th_q)
{
    return rate_from(m, tab, th_s, 0.0, th_q);
}

static double release_rate(const rc_model_t *m, const rc_table_t *tab, double th_s, double th10)
{
    return rate_at(m, tab, th_s, th10);   /* (a stall reads -1) */
}

/* The back extreme at energy e on the table extended below theta1_to (the pump constraint), by bisection. */
static float start_at_energy(const rc_model_t *m, const rc_table_t *tab, float e)
{
    float lo = tab->x0 - 1.0f, hi = 0.0f;
    for (int k = 0; k < 60; k++) {
        const float mid = 0.5f * (lo + hi);
        float phi, dphi, ddphi;
        rc_table_eval(tab, mid, &phi, &dphi, &ddphi);
        if (rc_model_potential(m, mid, phi) > e)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5f * (lo + hi);
}

/* The planner's robot: its own start (the pump's back extreme at the plan's e_pump) within 0.02 J and, swung from what is found, the plan's release rate within 0.1 %. */
static void test_belief_starts_where_the_plan_does(void **state)
{
    (void)state;
    rc_model_t m;
    rc_model_init(&m, false);
    for (unsigned i = 0; i < N_PLANS; i++) {
        const rc_table_t tab = to_table(i);
        float th_s;
        unsigned calls;
        assert_int_equal(run(&m, &tab, i, PLANS[i].theta1_to - 0.5f, &th_s, &calls), RC_TO_START_FOUND);
        const double w = release_rate(&m, &tab, th_s, (double)PLANS[i].theta10);
        float phi, dphi, ddphi;
        rc_table_eval(&tab, th_s, &phi, &dphi, &ddphi);
        const double e = rc_model_potential(&m, th_s, phi), e_plan = PLANS[i].e_pump, w_plan = PLANS[i].dtheta10;
        printf("plan %u (d %.1f h %+.1f): start %.5f at %.4f J (plan %.4f J), release rate %.5f (plan %.5f), %u "
               "calls\n", i, (double)PLANS[i].d, (double)PLANS[i].h, (double)th_s, e, e_plan, w, w_plan, calls);
        assert_true(fabs(e - e_plan) < 0.02);
        assert_true(fabs(w / w_plan - 1.0) < 1e-3);
        assert_true(calls <= STEPS / 2u + 1u);
    }
}

/* Robots off the belief (link 2 heavier and its CoM further out, link 1 lighter; and the reverse), for which the
 * back extreme at the plan's e_pump (in their own energy) releases up to 3 % off: from the start found, the plan's release rate within 0.2 %. */
static void test_off_robot_releases_at_the_plan_rate(void **state)
{
    (void)state;
    const float f[2][4] = {{0.95f, 1.05f, 1.03f, 0.92f}, {1.05f, 0.95f, 0.97f, 1.08f}};
    for (int r = 0; r < 2; r++) {
        rc_model_t m;
        rc_model_make(&m, (float)RC_ROBOT_M1 * f[r][0], (float)RC_ROBOT_M2 * f[r][1], (float)RC_ROBOT_L1,
                      (float)RC_ROBOT_L2, (float)RC_ROBOT_LC1, (float)RC_ROBOT_LC2 * f[r][2],
                      (float)RC_ROBOT_I1 * f[r][3], (float)RC_ROBOT_I2, (float)RC_ROBOT_G);
        for (unsigned i = 0; i < N_PLANS; i++) {
            const rc_table_t tab = to_table(i);
            const double th10 = PLANS[i].theta10, w_plan = PLANS[i].dtheta10;
            const double w_plan_start = release_rate(&m, &tab, start_at_energy(&m, &tab, PLANS[i].e_pump), th10);
            float th_s;
            unsigned calls;
            assert_int_equal(run(&m, &tab, i, PLANS[i].theta1_to - 0.5f, &th_s, &calls), RC_TO_START_FOUND);
            const double w = release_rate(&m, &tab, th_s, th10);
            printf("robot %d plan %u: from e_pump %.4f (%+.2f %%), from %.5f: %.5f (%+.3f %%)\n", r, i,
                   w_plan_start, 100.0 * (w_plan_start / w_plan - 1.0), (double)th_s, w, 100.0 * (w / w_plan - 1.0));
            assert_true(fabs(w / w_plan - 1.0) < 2e-3);
        }
    }
}

/* The release a moving swing heads for (rc_to_start_release_z, the take-off on the way's measure): along the
 * table from the start found, the swing's theta1' at points on the way gives back the plan's release z within
 * 0.3 %, and a swing 2 % faster or slower there reads above or below it; outside the pass's range there is no
 * answer. */
static void test_release_z_from_any_point_on_the_way(void **state)
{
    (void)state;
    rc_model_t m;
    rc_model_init(&m, false);
    for (unsigned i = 0; i < N_PLANS; i++) {
        const rc_table_t tab = to_table(i);
        rc_to_start_t s;
        unsigned calls;
        assert_int_equal(pass(&m, &tab, i, PLANS[i].theta1_to - 0.5f, &s, &calls), RC_TO_START_FOUND);
        double worst = 0.0;
        for (int j = 1; j <= 4; j++) {
            const double q = (double)s.th_start + ((double)PLANS[i].theta10 - (double)s.th_start) * 0.2 * j;
            const double w = rate_at(&m, &tab, s.th_start, q);
            assert_true(w > 0.0);
            float zr, zf, zs;
            assert_true(rc_to_start_release_z(&s, (float)q, (float)(0.5 * w * w), &zr));
            assert_true(rc_to_start_release_z(&s, (float)q, (float)(0.5 * 1.02 * 1.02 * w * w), &zf));
            assert_true(rc_to_start_release_z(&s, (float)q, (float)(0.5 * 0.98 * 0.98 * w * w), &zs));
            const double e = (double)(zr / s.z_rel) - 1.0;
            worst = fabs(e) > worst ? fabs(e) : worst;
            assert_true(zf > s.z_rel && zs < s.z_rel);
        }
        printf("plan %u: release z from points on the way within %.4f %%\n", i, 100.0 * worst);
        assert_true(worst < 3e-3);
        float z;
        assert_false(rc_to_start_release_z(&s, PLANS[i].theta10 + 0.1f, 1.0f, &z));
        assert_false(rc_to_start_release_z(&s, PLANS[i].theta1_to - 0.6f, 1.0f, &z));
    }
}

/* The take-off on the way's passes (rc_to_start_bend, rc_to_start_shape): along the table bent from an arm off it
 * (0.05 rad, its slope -0.1 per rad, joining by theta10 - 0.25), and along that with the steering's shape on it
 * (0.05 rad, full to theta10 - 0.75, none from theta10 - 0.25), the release z from a moving swing matches the RK4
 * along the same bent (and shaped) table within 0.1 % (the shape's ends on the pass's nodes: inside a step they put
 * it 0.5 % off); and the shape moves it measurably (the difference the
 * steering reads as its sensitivity). */
static void test_bent_and_shaped_passes_match_a_forward_integration(void **state)
{
    (void)state;
    rc_model_t m;
    rc_model_init(&m, false);
    for (unsigned i = 0; i < N_PLANS; i++) {
        const rc_table_t tab = to_table(i);
        const double th10 = PLANS[i].theta10;
        rc_to_start_t s0;
        unsigned calls;
        assert_int_equal(pass(&m, &tab, i, PLANS[i].theta1_to - 0.5f, &s0, &calls), RC_TO_START_FOUND);
        const double q = (double)s0.th_start + 0.3 * (th10 - (double)s0.th_start);
        const double w = rate_at(&m, &tab, s0.th_start, q);
        assert_true(w > 0.0);
        const rc_bend_t bd = {true, (float)q, 0.05f, -0.1f, (float)(th10 - 0.25)};
        rc_to_start_t s;
        rc_to_start_begin(&s, &m.hang, &tab, PLANS[i].theta10, PLANS[i].dtheta10, (float)q - 0.3f, STEPS);
        rc_to_start_bend(&s, &bd);
        rc_to_start_shape(&s, 0.05f, (float)(th10 - 0.75), (float)(th10 - 0.25));
        while (s.state == RC_TO_START_RUNNING)
            rc_to_start_step(&s, &m.hang, &tab, 4u);
        assert_true(s.n_rec2 == s.n_rec && s.n_rec > 2u);
        float zb, zs;
        assert_true(rc_to_start_release_z(&s, (float)q, (float)(0.5 * w * w), &zb));
        assert_true(rc_to_start_release_z_shaped(&s, (float)q, (float)(0.5 * w * w), &zs));
        g_bend = &bd;
        const double wb = rate_from(&m, &tab, q, w, th10);
        g_amp = 0.05f, g_full = s.sh_full, g_end = s.sh_end;   /* (on the pass's nodes) */
        const double ws = rate_from(&m, &tab, q, w, th10);
        g_bend = NULL, g_amp = 0.0f;
        const double eb = (double)zb / (0.5 * wb * wb) - 1.0, es = (double)zs / (0.5 * ws * ws) - 1.0;
        printf("plan %u: bent release z %+.4f %%, shaped %+.4f %% off the RK4's; the shape moves it %+.2f %%\n", i,
               100.0 * eb, 100.0 * es, 100.0 * (ws * ws / (wb * wb) - 1.0));
        assert_true(fabs(eb) < 1e-3 && fabs(es) < 1e-3);
        assert_true(fabs(ws * ws / (wb * wb) - 1.0) > 3e-3);
        float z;   /* no shape: no shaped answer */
        assert_false(rc_to_start_release_z_shaped(&s0, (float)q, 1.0f, &z));
    }
}

/* A release rate the swing cannot reach from within the range: FAILED (the caller keeps the plan's energy),
 * with the range spent; a pass with no range fails at once. */
static void test_unreachable_rate_fails(void **state)
{
    (void)state;
    rc_model_t m;
    rc_model_init(&m, false);
    const rc_table_t tab = to_table(0);
    rc_to_start_t s;
    rc_to_start_begin(&s, &m.hang, &tab, PLANS[0].theta10, 3.0f * PLANS[0].dtheta10, PLANS[0].theta1_to - 0.3f,
                      STEPS);
    unsigned calls = 0u;
    while (rc_to_start_step(&s, &m.hang, &tab, 2u) == RC_TO_START_RUNNING)
        calls++;
    assert_int_equal(s.state, RC_TO_START_FAILED);
    assert_true(s.th <= PLANS[0].theta1_to - 0.3f + 0.5f * s.h);   /* the range spent, */
    assert_true(s.n_rec <= STEPS + 1u && calls >= (s.n_rec - 1u) / 2u - 1u);   /* within its steps, 2 a call */
    rc_to_start_begin(&s, &m.hang, &tab, PLANS[0].theta10, PLANS[0].dtheta10, PLANS[0].theta10, STEPS);
    assert_int_equal(s.state, RC_TO_START_FAILED);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_belief_starts_where_the_plan_does),
        cmocka_unit_test(test_off_robot_releases_at_the_plan_rate),
        cmocka_unit_test(test_release_z_from_any_point_on_the_way),
        cmocka_unit_test(test_bent_and_shaped_passes_match_a_forward_integration),
        cmocka_unit_test(test_unreachable_rate_fails),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

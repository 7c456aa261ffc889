/* test_model.c: the reduced model (firmware/src/model.c) against the planner's golden values
 * (tests/golden/model_v1.json, written by python -m ricochet.plan.model), against the independent double-precision
 * plant (tests/support/acrobot_sim.c), and its own identities (swapped frame, energy, momentum, tip). */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <cmocka.h>
#include "ricochet/model.h"
#include "acrobot_sim.h"
#include "robot_params.h"

static const double PI_D = 3.14159265358979323846;

#define near(a, b, tol) near_at((double)(a), (double)(b), (double)(tol), __LINE__)
static void near_at(double a, double b, double tol, int line)
{
    if (!(fabs(a - b) <= tol)) {
        printf("line %d: %.9g vs %.9g (tol %.3g)\n", line, a, b, tol);
        fail();
    }
}

/* ---- a reader for the golden file's regular layout: find a key after a position, read numbers ---- */
static char *golden;

static char *load_golden(void)
{
    FILE *f = fopen("tests/golden/model_v1.json", "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    const long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    if (buf)
        buf[n] = 0;
    fclose(f);
    return buf;
}

static const char *key_after(const char *p, const char *key)
{
    char pat[64];
    snprintf(pat, sizeof pat, "\"%s\"", key);
    const char *q = strstr(p, pat);
    return q ? q + strlen(pat) : NULL;
}

/* Read n numbers following p (skipping ':', '[', ',', whitespace). Returns the position after them. */
static const char *numbers(const char *p, double *v, int n)
{
    for (int i = 0; i < n; i++) {
        while (*p && strchr(": [,\n\r\t", *p))
            p++;
        char *end;
        v[i] = strtod(p, &end);
        assert_true(end != p);
        p = end;
    }
    return p;
}

static int setup(void **st)
{
    (void)st;
    golden = load_golden();
    return golden ? 0 : -1;
}

static int teardown(void **st)
{
    (void)st;
    free(golden);
    return 0;
}

static void check_robot(const char *name)
{
    const char *r = key_after(golden, name);
    assert_non_null(r);
    const char *next = strstr(r, "\"robot\"");
    next = next ? strstr(next + 7, "\"robot\"") : NULL; /* the following robot, if any */
    double m1, l1, lc1, I1, m2, l2, lc2, I2, g;
    numbers(key_after(r, "m1"), &m1, 1);
    numbers(key_after(r, "l1"), &l1, 1);
    numbers(key_after(r, "lc1"), &lc1, 1);
    numbers(key_after(r, "I1"), &I1, 1);
    numbers(key_after(r, "m2"), &m2, 1);
    numbers(key_after(r, "l2"), &l2, 1);
    numbers(key_after(r, "lc2"), &lc2, 1);
    numbers(key_after(r, "I2"), &I2, 1);
    numbers(key_after(r, "g"), &g, 1);
    rc_model_t m;
    rc_model_make(&m, (float)m1, (float)m2, (float)l1, (float)l2, (float)lc1, (float)lc2, (float)I1, (float)I2,
                  (float)g);
    double c[5];
    numbers(key_after(r, "c"), c, 5);
    const float mc[5] = {m.c1, m.c2, m.c3, m.c4, m.c5};
    for (int i = 0; i < 5; i++)
        near(mc[i], c[i], 1e-6 * (1 + fabs(c[i])));
    int n = 0;
    const char *p = key_after(r, "states");
    while ((p = key_after(p, "state")) != NULL && (next == NULL || p < next)) {
        double s[4], com[2], lc, thc, H, v[2], e;
        p = numbers(p, s, 4);
        numbers(key_after(p, "com"), com, 2);
        numbers(key_after(p, "l_c"), &lc, 1);
        numbers(key_after(p, "theta_c"), &thc, 1);
        numbers(key_after(p, "H"), &H, 1);
        numbers(key_after(p, "v_com"), v, 2);
        numbers(key_after(p, "energy"), &e, 1);
        const rc_joint_t j = {(float)s[0], (float)s[1], (float)s[2], (float)s[3]};
        const rc_vec2_t rc = rc_model_com(&m, j.th1, j.th2);
        const rc_vec2_t vc = rc_model_com_vel(&m, &j);
        near(rc.x, com[0], 1e-5);
        near(rc.y, com[1], 1e-5);
        near(hypot((double)rc.x, (double)rc.y), lc, 1e-5);
        near(atan2((double)rc.x, -(double)rc.y), thc, 1e-5);
        near(vc.x, v[0], 1e-4 * (1 + fabs(v[0])));
        near(vc.y, v[1], 1e-4 * (1 + fabs(v[1])));
        near(rc_model_momentum(&m, &j), H, 1e-4 * (1 + fabs(H)));
        /* the golden energy has its zero at the bar; ours at hanging at rest */
        const double e_rest = -g * ((double)m.P + (double)m.Q);
        near(rc_model_energy(&m, &j), e - e_rest, 1e-3 * (1 + fabs(e)));
        n++;
    }
    printf("%s: %d golden states match\n", name, n);
    assert_true(n >= 5);
}

static void test_golden_table1(void **st)
{
    (void)st;
    check_robot("table1");
}

static void test_golden_unequal(void **st)
{
    (void)st;
    check_robot("unequal");
}

/* The generated parameters reach the model; TABLE I coefficients (ncp-math.md). */
static void test_init_from_params(void **st)
{
    (void)st;
    rc_model_t m;
    rc_model_init(&m, false);
    near(m.m1, RC_ROBOT_M1, 1e-7);
    near(m.lc2, RC_ROBOT_LC2, 1e-7);
    near(m.P, RC_ROBOT_M1 * RC_ROBOT_LC1 + RC_ROBOT_M2 * RC_ROBOT_L1, 1e-6);
    /* corrected c2 = M (I1 + I2) + m1 m2 ((l1 - lc1)^2 + lc2^2) */
    const double M = RC_ROBOT_M1 + RC_ROBOT_M2, a = RC_ROBOT_L1 - RC_ROBOT_LC1;
    near(m.c2, M * (RC_ROBOT_I1 + RC_ROBOT_I2) + RC_ROBOT_M1 * RC_ROBOT_M2 * (a * a + RC_ROBOT_LC2 *
                       RC_ROBOT_LC2), 1e-6);
}

/* The swapped model describes the same body: CoM, tip and energy agree in the world frame. */
static void test_swapped_frame(void **st)
{
    (void)st;
    rc_model_t ma, mb;
    rc_model_make(&ma, 1.3f, 0.8f, 0.9f, 1.1f, 0.35f, 0.6f, 0.07f, 0.11f, 9.81f);
    rc_model_make(&mb, 0.8f, 1.3f, 1.1f, 0.9f, 1.1f - 0.6f, 0.9f - 0.35f, 0.11f, 0.07f, 9.81f);
    const rc_joint_t s = {0.4f, -0.9f, 1.5f, -2.0f};
    /* gripper b's tip in a's frame is the new pivot */
    const rc_vec2_t tip = rc_model_tip(&ma, s.th1, s.th2);
    const rc_joint_t sb = {s.th1 + s.th2 + (float)PI_D, -s.th2, s.dth1 + s.dth2, -s.dth2};
    const rc_vec2_t ca = rc_model_com(&ma, s.th1, s.th2), cb = rc_model_com(&mb, sb.th1, sb.th2);
    near(ca.x, tip.x + cb.x, 1e-5);
    near(ca.y, tip.y + cb.y, 1e-5);
    const rc_vec2_t back = rc_model_tip(&mb, sb.th1, sb.th2);
    near(tip.x + back.x, 0.0f, 1e-5);
    near(tip.y + back.y, 0.0f, 1e-5);
    /* the momentum about the CoM is a property of the motion, not of the frame */
    near(rc_model_momentum(&ma, &s), rc_model_momentum(&mb, &sb), 1e-4);
    /* the model from robot_params.h swaps the same way */
    rc_model_t pa, pb;
    rc_model_init(&pa, false);
    rc_model_init(&pb, true);
    near(pb.m1, pa.m2, 0);
    near(pb.lc1, pa.l2 - pa.lc2, 1e-7);
    near(pb.lc2, pa.l1 - pa.lc1, 1e-7);
}

/* Forward dynamics of the firmware model against the plant's own (double) equations: one RK4 step apart. */
static void test_dynamics_against_plant(void **st)
{
    (void)st;
    rc_model_t m;
    rc_model_init(&m, false);
    acrobot_sim_t s;
    sim_init(&s);
    sim_set_state(&s, 0.7, -0.4, 1.3, -2.2);
    const double h = 1e-4;
    rc_outputs_t o = {0};
    o.tau = 3.0f;
    o.grip_close[0] = true;
    rc_joint_t j = {0.7f, -0.4f, 1.3f, -2.2f};
    float a1, a2;
    rc_dyn_accel(&m.hang, &j, 3.0f, &a1, &a2);
    sim_step(&s, &o, h, 1);
    near((s.dth1 - 1.3) / h, a1, 2e-2 * (1 + fabs((double)a1)));
    near((s.dth2 + 2.2) / h, a2, 2e-2 * (1 + fabs((double)a2)));
    /* passive swing: the model's energy is conserved along the plant's trajectory */
    sim_set_state(&s, 1.0, 0.5, 0.0, 0.0);
    o.tau = 0.0f;
    const rc_joint_t j0 = {1.0f, 0.5f, 0.0f, 0.0f};
    const float e0 = rc_model_energy(&m, &j0);
    for (int i = 0; i < 3000; i++)
        sim_step(&s, &o, 1e-3, 4);
    const rc_joint_t j1 = {(float)s.th1, (float)s.th2, (float)s.dth1, (float)s.dth2};
    near(rc_model_energy(&m, &j1), e0, 1e-3 * (double)e0);
    near(sim_energy(&s), e0, 1e-3 * (double)e0);
}

/* Free flight: the firmware's flight dynamics keep H; (6) is their momentum equation; the plant agrees. */
static void test_flight_dynamics(void **st)
{
    (void)st;
    rc_model_t m;
    rc_model_init(&m, false);
    rc_joint_t j = {0.5f, 0.3f, 6.0f, -4.0f};
    const float H0 = rc_model_momentum(&m, &j);
    /* the structure's p1 in flight is H */
    float d11, d12, d22;
    rc_dyn_mass(&m.fly, j.th2, &d11, &d12, &d22);
    near(d11 * j.dth1 + d12 * j.dth2, H0, 1e-5);
    near(rc_model_flight_dth1(&m, H0, j.th2, j.dth2), j.dth1, 1e-5);
    /* integrate the firmware's flight dynamics with a torque: H stays */
    const float h = 1e-4f;
    for (int i = 0; i < 5000; i++) {
        float a1, a2;
        rc_dyn_accel(&m.fly, &j, 5.0f * sinf(0.01f * (float)i), &a1, &a2);
        j.dth1 += h * a1; j.dth2 += h * a2;
        j.th1 += h * j.dth1; j.th2 += h * j.dth2;
    }
    near(rc_model_momentum(&m, &j), H0, 2e-3 * fabs((double)H0));
    /* the plant's free flight conserves the same H */
    acrobot_sim_t s;
    sim_init(&s);
    sim_set_state(&s, 0.5, 0.3, 6.0, -4.0);
    rc_outputs_t o = {0};
    o.tau = 7.0f;
    sim_step(&s, &o, 1e-3, 4); /* gripper a opens: released */
    assert_true(s.flying);
    for (int i = 0; i < 500; i++)
        sim_step(&s, &o, 1e-3, 4);
    near(sim_momentum(&s), H0, 1e-4);
    /* the path term is the antiderivative of (c4 + c5 cos)/(c2 + c3 cos) */
    rc_model_t u;
    rc_model_make(&u, 1.3f, 0.8f, 0.9f, 1.1f, 0.35f, 0.6f, 0.07f, 0.11f, 9.81f);
    for (float x = -2.5f; x < 2.5f; x += 0.5f) {
        const float dx = 1e-3f;
        const float num = (rc_model_path_term(&u, x + dx) - rc_model_path_term(&u, x - dx)) / (2 * dx);
        const float ex = (u.c4 + u.c5 * cosf(x)) / (u.c2 + u.c3 * cosf(x));
        near(num, ex, 2e-3);
    }
}

static void test_tip_and_wrap(void **st)
{
    (void)st;
    rc_model_t m;
    rc_model_init(&m, false);
    const rc_vec2_t t0 = rc_model_tip(&m, 0.0f, 0.0f);
    near(t0.x, 0.0f, 1e-7);
    near(t0.y, -(float)(RC_ROBOT_L1 + RC_ROBOT_L2), 1e-6);
    const float th1 = 0.8f, th2 = -1.1f;
    const rc_vec2_t c = rc_model_com(&m, th1, th2), t = rc_model_tip(&m, th1, th2);
    near(hypotf(t.x - c.x, t.y - c.y), rc_model_tip_radius(&m, th2), 1e-5);
    near(rc_wrap_pi(3.5f), 3.5f - 2.0f * (float)PI_D, 1e-6);
    near(rc_wrap_pi(-7.0f), -7.0f + 2.0f * (float)PI_D, 1e-5);
    assert_true(isnan(rc_wrap_pi(NAN)));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_golden_table1),
        cmocka_unit_test(test_golden_unequal),
        cmocka_unit_test(test_init_from_params),
        cmocka_unit_test(test_swapped_frame),
        cmocka_unit_test(test_dynamics_against_plant),
        cmocka_unit_test(test_flight_dynamics),
        cmocka_unit_test(test_tip_and_wrap),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

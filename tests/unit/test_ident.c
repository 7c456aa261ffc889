/* test_ident.c: the identification on the bar (firmware/src/ident.c) against the reduced-model plant of
 * tests/support/acrobot_sim.c with a robot that differs from robot.json (masses 5 % apart with the total kept,
 * CoM and inertias off): from a forced swing (a torque rich enough to excite every direction) it recovers the
 * plant's base parameters, noise-free and with 2 mrad / 0.05 rad/s of sensor noise; the physical robot it builds
 * has the plant's hanging, flying and swapped dynamics; too few rows are not trusted. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>

#include "acrobot_sim.h"
#include "ricochet/ident.h"

#define DT 1e-3
#ifndef AMP_NOISY
#define AMP_NOISY 8.0
#endif

typedef struct { double A, C, P, Q; } base_t;

static base_t base_of(const sim_params_t *p)
{
    const double C = p->I2 + p->m2 * p->lc2 * p->lc2;
    return (base_t){p->I1 + p->m1 * p->lc1 * p->lc1 + p->m2 * p->l1 * p->l1 + C, C, p->m1 * p->lc1 + p->m2 * p->l1,
                    p->m2 * p->lc2};
}

static uint64_t rng = 88172645463325252ull;
static double gauss(void)
{
    double u[2];
    for (int i = 0; i < 2; i++) {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        u[i] = ((double)(rng >> 11) + 0.5) / 9007199254740992.0;
    }
    return sqrt(-2.0 * log(u[0])) * cos(6.283185307179586 * u[1]);
}

/* A forced swing of `seconds` on a robot off the belief, through a motor that lags its command by motor_lag
 * and with the shoulder's sample sample_age ticks old; returns the estimate and the plant's truth. */
static void identify_lagged(double seconds, double amp, double noise_ang, double noise_rate, double motor_lag,
                            int sample_age, rc_ident_est_t *e, base_t *truth, rc_model_t *belief)
{
    acrobot_sim_t s;
    sim_init(&s);
    sim_params_t *p = &s.par[0];
    p->m1 *= 1.05; p->m2 *= 0.95; p->lc1 *= 0.98; p->lc2 *= 1.03; p->I1 *= 1.08; p->I2 *= 0.93;
    *truth = base_of(p);
    rc_model_init(belief, false);
    static rc_ident_t id;
    rc_ident_reset(&id, belief);
    rc_outputs_t out = {0};
    out.grip_close[0] = true;
    const long n = (long)(seconds / DT);
    /* the motor: a first-order lag behind the command (exact per tick for a held command); the shoulder's
     * sample: sample_age ticks old (a ring of past angles) */
    const double lag_keep = motor_lag > 0.0 ? exp(-DT / motor_lag) : 0.0;
    double tau_motor = 0.0, th2_past[8] = {0};
    float tau_cmd_prev = 0.0f;
    for (long k = 0; k < n; k++) {
        const double t = k * DT;
        /* two incommensurate tones on the shoulder and a slow swing build-up: every regressor moves */
        const double cmd = amp * (2.0 * sin(2.3 * t) + sin(5.1 * t + 0.4)) - 2.0 * s.dth2;
        rc_joint_t j = {(float)(s.th1 + noise_ang * gauss()), (float)(s.th2 + noise_ang * gauss()),
                        (float)(s.dth1 + noise_rate * gauss()), (float)(s.dth2 + noise_rate * gauss())};
        for (int i = 7; i > 0; i--)
            th2_past[i] = th2_past[i - 1];
        th2_past[0] = j.th2;
        const float th2_sampled = (float)th2_past[k >= sample_age ? sample_age : k];
        /* the torque that acted over the tick that ends now: the command, as the firmware knows it (the
         * identifier's lag term takes the motor's lag) */
        rc_ident_tick(&id, &j, th2_sampled, k > 0 ? tau_cmd_prev : 0.0f, (float)DT);
        /* the motor's mean torque over the coming tick of a held command */
        const double tau_end = cmd + (tau_motor - cmd) * lag_keep;
        out.tau = (float)(motor_lag > 0.0 ? cmd + (tau_motor - tau_end) * motor_lag / DT : cmd);
        tau_motor = tau_end;
        sim_step(&s, &out, DT, 4);
        tau_cmd_prev = motor_lag > 0.0 ? (float)cmd : (float)s.tau_applied;
    }
    rc_ident_solve(&id, e);
}

static void identify(double seconds, double amp, double noise_ang, double noise_rate, rc_ident_est_t *e,
                     base_t *truth, rc_model_t *belief)
{
    identify_lagged(seconds, amp, noise_ang, noise_rate, 0.0, 0, e, truth, belief);
}

static void check(const char *what, const rc_ident_est_t *e, const base_t *b, double tol, bool want_ok)
{
    const double err[4] = {(double)e->x[0] / b->A - 1, (double)e->x[1] / b->C - 1, (double)e->x[2] / b->P - 1,
                            (double)e->x[3] / b->Q - 1};
    printf("ident %s: %d rows, residual %.2e, standard error %.2f %%; A %+.3f %%, C %+.3f %%, P %+.3f %%, Q %+.3f %%; "
           "friction %.4f %.4f %.4f; trusted %d\n", what, e->rows, (double)e->resid_rel, 100 * (double)e->se_rel,
           100 * err[0], 100 * err[1], 100 * err[2], 100 * err[3], (double)e->x[4], (double)e->x[5], (double)e->x[6],
           e->ok);
    for (int i = 0; i < 4; i++)
        assert_true(fabs(err[i]) < tol);
    assert_true(e->ok == want_ok);
}

static void test_recovers_the_base_parameters_noise_free(void **st)
{
    (void)st;
    rc_ident_est_t e;
    base_t b;
    rc_model_t belief;
    identify(20.0, 3.0, 0, 0, &e, &b, &belief);
    check("noise-free", &e, &b, 0.002, true);
    /* the belief was 3-8 % off: the estimate is much closer than the belief */
    assert_true(fabs((double)belief.P / b.P - 1) > 0.004);
}

static void test_recovers_the_base_parameters_with_noise(void **st)
{
    (void)st;
    rc_ident_est_t e;
    base_t b;
    rc_model_t belief;
    identify(30.0, AMP_NOISY, 0.002, 0.05, &e, &b, &belief);
    /* within 0.3 %: the rows run from the swing's start, so each row's noise (its block's mean energy) is its
     * own, averaged over the whole block, and the work it is weighed against grows to tens of joules (per-window
     * rows with 16-tick ends left 1-4 % here). Whether it is trusted is the standard error's call, which must
     * cover the error. */
    check("2 mrad, 0.05 rad/s", &e, &b, 0.003, e.se_rel < 0.015f);
    for (int i = 0; i < 4; i++) {
        const double truth[4] = {b.A, b.C, b.P, b.Q};
        assert_true(fabs((double)e.x[i] / truth[i] - 1) < 3.0 * (double)e.se_rel);
    }
}

static void test_the_motor_lag_and_the_sample_age_are_identified(void **st)
{
    (void)st;
    rc_ident_est_t e, plain;
    base_t b;
    rc_model_t belief;
    /* a 2 ms motor behind a shoulder sample 1 ms old: both shift the work by lag x int tau' w2 */
    identify_lagged(20.0, 3.0, 0, 0, 0.002, 1, &e, &b, &belief);
    printf("ident lag: %.2f ms identified (2 ms motor + 1 ms sample age)\n", 1e3 * (double)e.x[7]);
    check("2 ms motor lag, 1 ms sample age", &e, &b, 0.005, e.se_rel < 0.015f);
    /* the same swing without either */
    identify(20.0, 3.0, 0, 0, &plain, &b, &belief);
    printf("ident lag without either: %.2f ms\n", 1e3 * (double)plain.x[7]);
    /* the lag term moves with the lag, if by less than all of it: the test's torque (tones and a shoulder damper,
     * -2 w2) makes its column trade with the shoulder's kinetic energy (tau' w2 = -2 w2' w2 + ...); the base
     * parameters are what must come out right, and did above */
    const double moved = (double)(e.x[7] - plain.x[7]);
    assert_true(moved > 0.001 && moved < 0.004);
}

static void test_the_built_robot_has_the_plants_dynamics(void **st)
{
    (void)st;
    rc_ident_est_t e;
    base_t b;
    rc_model_t belief, m, sw;
    identify(20.0, 3.0, 0, 0, &e, &b, &belief);
    assert_true(rc_ident_robot(&e, &belief, &m, &sw));
    /* the hanging coefficients it flies with are the estimate's; the swapped robot hangs from the other end */
    assert_true(fabsf(m.hang.A / e.x[0] - 1.0f) < 1e-4f && fabsf(m.hang.C / e.x[1] - 1.0f) < 1e-4f);
    assert_true(fabsf(m.P / e.x[2] - 1.0f) < 1e-4f && fabsf(m.Q / e.x[3] - 1.0f) < 1e-4f);
    assert_true(fabsf(sw.M - m.M) < 1e-5f && fabsf(sw.P - (m.M * m.l2 - m.Q)) < 1e-4f);
    /* a non-physical estimate is refused */
    rc_ident_est_t bad = e;
    bad.x[1] = 10.0f; /* C > A */
    assert_false(rc_ident_robot(&bad, &belief, &m, &sw));
}

static void test_too_few_rows_are_not_trusted(void **st)
{
    (void)st;
    rc_ident_est_t e;
    base_t b;
    rc_model_t belief;
    identify(2.0, 3.0, 0, 0, &e, &b, &belief);
    assert_false(e.ok);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recovers_the_base_parameters_noise_free),
        cmocka_unit_test(test_recovers_the_base_parameters_with_noise),
        cmocka_unit_test(test_the_motor_lag_and_the_sample_age_are_identified),
        cmocka_unit_test(test_the_built_robot_has_the_plants_dynamics),
        cmocka_unit_test(test_too_few_rows_are_not_trusted),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_estimate.c: the per-channel state estimator (firmware/src/estimate.c) on known trajectories: clean
 * samples are taken as they are, noisy ones are filtered without lag behind a fast-changing acceleration (the
 * second-order prediction), a persistent offset is corrected instead of turning its own gain down, and the
 * variances it reports match the noise it sees. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <math.h>
#include <cmocka.h>
#include "ricochet/estimate.h"

/* A whip-like trajectory for both channels: angle, rate and acceleration at t (the acceleration changes fast:
 * 300 rad/s^2 amplitude at 6 Hz, as in a take-off). */
static void traj(double t, int ch, double *a, double *w, double *acc)
{
    const double A = ch == 0 ? 2.0 : 3.0, om = 2.0 * 3.14159265358979 * 6.0, k = A * om * om / 40.0;
    *a = 0.3 * ch + (A / 40.0) * -cos(om * t) * 1.0 + 2.0 * t;
    *w = k / om * sin(om * t) * 1.0 + 2.0;
    *acc = k * cos(om * t);
}

static uint32_t lcg = 2024u;
static double gauss(void)
{
    double s = 0.0; /* Irwin-Hall: 12 uniforms, unit variance */
    for (int i = 0; i < 12; i++) {
        lcg = lcg * 1664525u + 1013904223u;
        s += (double)(lcg >> 8) / 16777216.0;
    }
    return s - 6.0;
}

typedef struct {
    double ang_rms, rate_rms, rate_mean, rate_var_reported, ang_var_reported;
} run_t;

/* n ticks at 1 kHz; the acceleration given to the estimator is the one at each tick's start (as phase.c gives
 * the model's), samples carry noise (sa, sr) and, from tick `off_at` on, an offset `off` on channel 0's angle. */
static run_t run(int n, double sa, double sr, int off_at, double off)
{
    rc_est_t e;
    rc_est_init(&e);
    const double dt = 1e-3;
    run_t r = {0, 0, 0, 0, 0};
    int cnt = 0;
    for (int k = 0; k < n; k++) {
        const double t = k * dt;
        float z[4], acc[2];
        double a, w, ac;
        for (int ch = 0; ch < 2; ch++) {
            traj(t, ch, &a, &w, &ac);
            z[2 * ch] = (float)(a + sa * gauss() + (ch == 0 && k >= off_at ? off : 0.0));
            z[2 * ch + 1] = (float)(w + sr * gauss());
            traj(t - dt, ch, &a, &w, &ac);
            acc[ch] = (float)ac;
        }
        rc_est_step(&e, z, acc, 0.0f, (float)dt);
        if (k >= n / 2) { /* the second half: settled */
            traj(t, 0, &a, &w, &ac);
            const double ea = (double)e.ch[0].ang - a - (k >= off_at ? off : 0.0), er = (double)e.ch[0].rate - w;
            r.ang_rms += ea * ea;
            r.rate_rms += er * er;
            r.rate_mean += er;
            cnt++;
        }
    }
    r.ang_rms = sqrt(r.ang_rms / cnt);
    r.rate_rms = sqrt(r.rate_rms / cnt);
    r.rate_mean /= cnt;
    r.rate_var_reported = (double)rc_est_rate_var(&e);
    r.ang_var_reported = (double)rc_est_angle_var(&e);
    return r;
}

/* Clean samples: the estimate is the sample (to float rounding), whatever the acceleration does. */
static void test_clean_samples_are_taken_whole(void **st)
{
    (void)st;
    const run_t r = run(2000, 0.0, 0.0, 1 << 30, 0.0);
    printf("clean: angle rms %.2e rad, rate rms %.2e rad/s; reported rate variance %.1e\n", r.ang_rms, r.rate_rms,
           r.rate_var_reported);
    assert_true(r.ang_rms < 1e-4);
    assert_true(r.rate_rms < 1e-3);
    assert_true(r.rate_var_reported < 1e-6);
}

/* The realistic IMU (2 mrad, 0.05 rad/s): the estimate is well inside the noise and, with the second-order
 * prediction, not biased by the acceleration's change (a first-order prediction lags by half a tick's
 * change of it, 0.5 dt^2 da/dt per tick, and the small gains let that accumulate). */
static void test_noisy_samples_are_filtered_without_lag(void **st)
{
    (void)st;
    const run_t r = run(4000, 0.002, 0.05, 1 << 30, 0.0);
    printf("2 mrad, 0.05 rad/s: angle rms %.2e rad, rate rms %.2e rad/s, rate bias %+.1e rad/s; reported rate "
           "variance %.1e (rms %.1e), angle %.1e\n", r.ang_rms, r.rate_rms, r.rate_mean, r.rate_var_reported,
           sqrt(r.rate_var_reported), r.ang_var_reported);
    assert_true(r.ang_rms < 0.001);
    assert_true(r.rate_rms < 0.02);
    assert_true(fabs(r.rate_mean) < 0.005);
    /* the reported rate error variance is of the size of the error seen (within a factor 4) */
    assert_true(r.rate_var_reported > r.rate_rms * r.rate_rms / 4 && r.rate_var_reported < 4 * r.rate_rms * r.rate_rms);
    /* the angle variance is the noise's (both channels), to 30 % */
    assert_true(fabs(r.ang_var_reported / (2 * 0.002 * 0.002) - 1) < 0.3);
}

/* A persistent offset of 60 mrad (below the jump threshold, as after an impact the model did not predict):
 * corrected within half a second. Gains that follow the innovations' mean square would see it as noise, turn
 * themselves down by 10^4 and keep it. */
static void test_a_persistent_offset_does_not_lock_the_gain(void **st)
{
    (void)st;
    const run_t r = run(3000, 0.0, 0.0, 1000, 0.06);
    printf("60 mrad offset from t = 1 s: angle rms %.2e rad over the last 1.5 s\n", r.ang_rms);
    assert_true(r.ang_rms < 1e-3);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_clean_samples_are_taken_whole),
        cmocka_unit_test(test_noisy_samples_are_filtered_without_lag),
        cmocka_unit_test(test_a_persistent_offset_does_not_lock_the_gain),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_fmath.c: the firmware's own sin, cos, atan (ricochet/fmath.h) against the host's double libm, over dense
 * sweeps of the ranges the header states, plus symmetries and the special values. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <cmocka.h>
#include "ricochet/fmath.h"

#define PI_D 3.14159265358979323846

/* One ulp of the float nearest to v (the smallest subnormal step below FLT_MIN). */
static double ulp_of(double v)
{
    const float f = fabsf((float)v);
    return f < FLT_MIN ? ldexp(1.0, -149) : (double)(nextafterf(f, INFINITY) - f);
}

/* Largest error over n points evenly spread on [-lim, lim], in ulp and absolute. */
static void sweep_sincos(double lim, long n, double *ulp_max, double *abs_max)
{
    *ulp_max = *abs_max = 0.0;
    for (long i = 0; i < n; i++) {
        const float x = (float)(-lim + 2.0 * lim * ((double)i + 0.5) / (double)n);
        float s, c;
        rc_sincosf(x, &s, &c);
        const double ds = sin((double)x), dc = cos((double)x);
        assert_true(s == rc_sinf(x) && c == rc_cosf(x));
        const double es = fabs((double)s - ds), ec = fabs((double)c - dc);
        if (es / ulp_of(ds) > *ulp_max) *ulp_max = es / ulp_of(ds);
        if (ec / ulp_of(dc) > *ulp_max) *ulp_max = ec / ulp_of(dc);
        if (es > *abs_max) *abs_max = es;
        if (ec > *abs_max) *abs_max = ec;
    }
}

static void test_sincos_within_2_ulp_to_64_rad(void **state)
{
    (void)state;
    double u, a;
    sweep_sincos(0.8, 400000, &u, &a); /* the kernels alone (|x| <= pi/4 plus a little) */
    assert_true(u <= 2.0);
    sweep_sincos(64.0, 2000000, &u, &a);
    print_message("sin/cos to 64 rad: %.2f ulp, %.3g absolute\n", u, a);
    assert_true(u <= 2.0);
}

static void test_sincos_within_3_ulp_to_8192_rad(void **state)
{
    (void)state;
    double u, a;
    sweep_sincos(8192.0, 2000000, &u, &a);
    print_message("sin/cos to 8192 rad: %.2f ulp, %.3g absolute\n", u, a);
    assert_true(u <= 3.0 && a <= 1e-7);
}

/* The hardest arguments for the reduction: the floats nearest to k pi/2, where sin or cos is tiny and all of
 * its bits come from the reduction's last parts. */
static void test_sincos_near_multiples_of_half_pi(void **state)
{
    (void)state;
    double umax = 0.0;
    for (int k = 1; k < 8192; k++) {
        const float x0 = (float)(k * (PI_D / 2.0));
        const float xs[3] = {nextafterf(x0, 0.0f), x0, nextafterf(x0, INFINITY)};
        for (int j = 0; j < 3; j++) {
            const double v = (k % 2) ? cos((double)xs[j]) : sin((double)xs[j]);
            const float got = (k % 2) ? rc_cosf(xs[j]) : rc_sinf(xs[j]);
            const double e = fabs((double)got - v) / ulp_of(v);
            if (e > umax) umax = e;
        }
    }
    print_message("near k pi/2: %.2f ulp\n", umax);
    assert_true(umax <= 3.0);
}

static void test_sincos_exact_points_and_symmetry(void **state)
{
    (void)state;
    assert_true(rc_sinf(0.0f) == 0.0f && rc_cosf(0.0f) == 1.0f);
    for (float x = 1e-30f; x < 1e-3f; x *= 7.0f)
        assert_true(rc_sinf(x) == x); /* below 1e-3 sin x = x in float */
    for (int i = 0; i < 10000; i++) {
        const float x = 0.0123f * (float)i;
        assert_true(rc_sinf(-x) == -rc_sinf(x));
        assert_true(rc_cosf(-x) == rc_cosf(x));
        float s, c;
        rc_sincosf(x, &s, &c);
        assert_true(fabsf(s * s + c * c - 1.0f) < 3e-7f);
    }
}

static void test_sincos_special_values(void **state)
{
    (void)state;
    assert_true(isnan(rc_sinf(NAN)) && isnan(rc_cosf(NAN)));
    assert_true(isnan(rc_sinf(INFINITY)) && isnan(rc_cosf(-INFINITY)));
    const float big[] = {1e5f, -3.3e7f, 1e30f, -FLT_MAX};
    for (unsigned i = 0; i < sizeof big / sizeof big[0]; i++) { /* coarse beyond 8192 rad, but bounded */
        float s, c;
        rc_sincosf(big[i], &s, &c);
        assert_true(fabsf(s) <= 1.0f && fabsf(c) <= 1.0f);
    }
}

static void test_atan_within_2_ulp(void **state)
{
    (void)state;
    double umax = 0.0;
    for (long i = 0; i < 2000000; i++) {
        const double t = -1.5707 + 3.1414 * ((double)i + 0.5) / 2000000.0; /* tan of it spans +-1e4 */
        const float x = (float)tan(t) * (i % 2 ? 1.0f : 1e-3f);
        const float a = rc_atanf(x);
        const double e = fabs((double)a - atan((double)x)) / ulp_of(atan((double)x));
        if (e > umax) umax = e;
        assert_true(rc_atanf(-x) == -a);
    }
    print_message("atan: %.2f ulp\n", umax);
    assert_true(umax <= 2.0);
    assert_true(rc_atanf(INFINITY) == (float)(PI_D / 2) && rc_atanf(-INFINITY) == -(float)(PI_D / 2));
    assert_true(rc_atanf(1.0f) == (float)(PI_D / 4) && rc_atanf(0.0f) == 0.0f);
    assert_true(rc_atanf(1e-20f) == 1e-20f && isnan(rc_atanf(NAN)));
}

/* exp, log, pow, tanh against double libm over the ranges the pump, the blends and the landing use and beyond */
static void test_exp_log_pow_tanh(void **state)
{
    (void)state;
    double worst_exp = 0, worst_log = 0, worst_pow = 0, worst_tanh = 0;
    for (int i = 0; i <= 200000; i++) {
        const float x = -80.0f + 160.0f * (float)i / 200000.0f;
        const double e = exp((double)x);
        worst_exp = fmax(worst_exp, fabs((double)rc_expf(x) - e) / ulp_of(e));
        const float t = -12.0f + 24.0f * (float)i / 200000.0f;
        worst_tanh = fmax(worst_tanh, fabs((double)rc_tanhf(t) - tanh((double)t)));
        const float a = 1e-6f + 1e4f * (float)i / 200000.0f;
        worst_log = fmax(worst_log, fabs((double)rc_logf(a) - log((double)a)) / fmax(ulp_of(fabs(log((double)a))), 1e-7));
        const float r = 0.05f + 20.0f * (float)i / 200000.0f;
        const double pw = pow((double)r, 0.7);
        worst_pow = fmax(worst_pow, fabs((double)rc_powf(r, 0.7f) - pw) / ulp_of(pw));
    }
    printf("fmath: exp %.1f ulp (|x| <= 80), log %.1f ulp (1e-6..1e4, 1e-7 absolute near 1), pow(x, 0.7) %.1f ulp, "
           "tanh %.1e absolute\n", worst_exp, worst_log, worst_pow, worst_tanh);
    assert_true(worst_exp <= 4.0);
    assert_true(worst_log <= 4.0);
    assert_true(worst_pow <= 8.0);
    assert_true(worst_tanh <= 2e-7);
    assert_true(rc_expf(0.0f) == 1.0f && rc_logf(1.0f) == 0.0f && rc_powf(3.0f, 0.0f) == 1.0f);
    assert_true(rc_expf(100.0f) == INFINITY && rc_expf(-100.0f) == 0.0f);
    assert_true(isnan(rc_logf(-1.0f)) && rc_logf(0.0f) == -INFINITY && isnan(rc_expf(NAN)));
    assert_true(rc_tanhf(20.0f) == 1.0f && rc_tanhf(-20.0f) == -1.0f && rc_tanhf(0.0f) == 0.0f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sincos_within_2_ulp_to_64_rad),
        cmocka_unit_test(test_sincos_within_3_ulp_to_8192_rad),
        cmocka_unit_test(test_sincos_near_multiples_of_half_pi),
        cmocka_unit_test(test_sincos_exact_points_and_symmetry),
        cmocka_unit_test(test_sincos_special_values),
        cmocka_unit_test(test_atan_within_2_ulp),
        cmocka_unit_test(test_exp_log_pow_tanh),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

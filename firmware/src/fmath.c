/* fmath.c: see ricochet/fmath.h. Cody-Waite reduction by pi/2 and polynomial kernels on [-pi/4, pi/4]. */
#include <math.h>
#include <stdint.h>
#include "ricochet/fmath.h"

/* pi/2 = P1 + P2 + P3 + P4 to 1e-19: P1, P2, P3 have at most 11 significant bits, so k P1, k P2, k P3 are
 * exact for |k| < 2^13, and a result near a zero of sin or cos keeps its relative accuracy. */
#define P1 1.5703125f
#define P2 4.837512969970703e-4f
#define P3 7.549533620476723e-8f
#define P4 2.5633440682570896e-12f
#define TWO_OVER_PI 0.636619772367581f
#define REDUCE_MAX 12867.0f /* 8192 pi/2: |k| < 2^13 */
#define TWO_PI 6.28318530717959f

/* Taylor kernels: on |r| <= pi/4 the first omitted terms are 1.8e-9 (sin) and 1.1e-10 (cos), below half an
 * ulp of the result. */
static float ksin(float r)
{
    const float z = r * r;
    return r + r * z * (-1.0f / 6.0f + z * (1.0f / 120.0f + z * (-1.0f / 5040.0f + z * (1.0f / 362880.0f))));
}

/* 1 - z/2 rounded once, its rounding error recovered exactly and added back with the higher terms */
static float kcos(float r)
{
    const float z = r * r, hz = 0.5f * z, w = 1.0f - hz;
    const float q = z * z * (1.0f / 24.0f + z * (-1.0f / 720.0f + z * (1.0f / 40320.0f + z * (-1.0f / 3628800.0f))));
    return w + (((1.0f - w) - hz) + q);
}

/* x = k pi/2 + r, |r| <= pi/4 (a little more where x (2/pi) rounds the other way); *r NaN for NaN and inf */
static int32_t reduce(float x, float *r)
{
    if (!(fabsf(x) <= REDUCE_MAX)) {
        if (!(fabsf(x) < INFINITY)) { /* NaN, +-inf */
            *r = x - x;
            return 0;
        }
        x = fmodf(x, TWO_PI); /* exact remainder by float(2 pi): coarse, bounded; the firmware never gets here */
    }
    if (fabsf(x) <= 0.785398163f) { /* no reduction needed: most of the firmware's shoulder angles */
        *r = x;
        return 0;
    }
    const int32_t k = (int32_t)(x * TWO_OVER_PI + (x >= 0.0f ? 0.5f : -0.5f));
    const float kf = (float)k;
    *r = (((x - kf * P1) - kf * P2) - kf * P3) - kf * P4;
    return k;
}

void rc_sincosf(float x, float *s, float *c)
{
    float r;
    const uint32_t q = (uint32_t)reduce(x, &r) & 3u;
    const float sr = ksin(r), cr = kcos(r);
    switch (q) {
    case 0u: *s = sr; *c = cr; break;
    case 1u: *s = cr; *c = -sr; break;
    case 2u: *s = -sr; *c = -cr; break;
    default: *s = -cr; *c = sr; break;
    }
}

/* One kernel each: sin x = sin r, cos r, -sin r, -cos r in quadrants 0..3; cos x is sin x a quadrant on. */
float rc_sinf(float x)
{
    float r;
    const uint32_t q = (uint32_t)reduce(x, &r) & 3u;
    const float v = (q & 1u) ? kcos(r) : ksin(r);
    return (q & 2u) ? -v : v;
}

float rc_cosf(float x)
{
    float r;
    const uint32_t q = ((uint32_t)reduce(x, &r) + 1u) & 3u;
    const float v = (q & 1u) ? kcos(r) : ksin(r);
    return (q & 2u) ? -v : v;
}

/* atan u = u + u^3 P(u^2) on |u| <= tan(pi/8): P fitted by least squares in relative error on Chebyshev nodes
 * (numpy), 7e-10 relative; the larger arguments are folded in by atan a = pi/4 + atan((a-1)/(a+1)) and
 * atan a = pi/2 - atan(1/a). */
float rc_atanf(float x)
{
    const float a = fabsf(x);
    float y, ylo, u; /* atan a = (y + ylo) + atan u, y + ylo = 0, pi/4 or pi/2 to 1e-15 */
    if (!(a == a))
        return x;
    if (a > 2.41421356f) { /* tan(3 pi/8) */
        y = 1.57079637f; ylo = -4.37113901e-8f;
        u = -1.0f / a;
    } else if (a > 0.414213562f) { /* tan(pi/8) */
        y = 0.785398185f; ylo = -2.18556950e-8f;
        u = (a - 1.0f) / (a + 1.0f);
    } else {
        y = 0.0f; ylo = 0.0f;
        u = a;
    }
    const float z = u * u;
    const float p = -0.333333135f + z * (0.199984416f + z * (-0.142430648f + z * (0.105907731f +
                                                                                 z * -0.0607130416f)));
    const float r = y + (u + (u * z * p + ylo));
    return x < 0.0f ? -r : r;
}

/* ---- exp, log, pow, tanh: the pump and the blends (swing.c) feed the estimator through the torque, so these
 * must give the host and the image the same bits too ---- */
#define LN2_HI 0.693145751953125f      /* ln 2 = LN2_HI + LN2_LO, LN2_HI with 16 significant bits: k LN2_HI exact */
#define LN2_LO 1.428606765330187e-06f
#define INV_LN2 1.44269504088896f

static float two_to(int32_t k) /* 2^k for -126 <= k <= 127 */
{
    const uint32_t bits = (uint32_t)(k + 127) << 23;
    float f;
    __builtin_memcpy(&f, &bits, sizeof f);
    return f;
}

float rc_expf(float x)
{
    if (x != x)
        return x;
    if (x > 88.5f)
        return INFINITY;
    if (x < -87.0f)
        return 0.0f;
    const int32_t k = (int32_t)(x * INV_LN2 + (x >= 0.0f ? 0.5f : -0.5f));
    const float kf = (float)k, r = (x - kf * LN2_HI) - kf * LN2_LO;   /* |r| <= ln2 / 2 + a little */
    /* Taylor to r^7 / 7!: the first omitted term, 0.35^8 / 8!, is 5e-9 */
    const float p = 1.0f + r * (1.0f + r * (0.5f + r * (1.0f / 6.0f + r * (1.0f / 24.0f + r * (1.0f / 120.0f
                    + r * (1.0f / 720.0f + r * (1.0f / 5040.0f)))))));
    return p * two_to(k);
}

float rc_logf(float x)
{
    if (!(x > 0.0f))
        return x == 0.0f ? -INFINITY : (x - x) / (x - x);   /* log 0 = -inf, log of a negative or NaN: NaN */
    if (x == INFINITY)
        return x;
    uint32_t bits;
    __builtin_memcpy(&bits, &x, sizeof bits);
    int32_t k = (int32_t)((bits >> 23) & 0xffu) - 127;
    if (k == -127) { /* subnormal: scale up first */
        x *= 8388608.0f;
        __builtin_memcpy(&bits, &x, sizeof bits);
        k = (int32_t)((bits >> 23) & 0xffu) - 127 - 23;
    }
    bits = (bits & 0x007fffffu) | 0x3f800000u; /* m in [1, 2) */
    float m;
    __builtin_memcpy(&m, &bits, sizeof m);
    if (m > 1.41421356f) {
        m *= 0.5f;
        k++;
    }
    /* log m = 2 atanh s, s = (m - 1) / (m + 1), |s| <= 0.172: the series to s^11 leaves 3e-10 */
    const float s = (m - 1.0f) / (m + 1.0f), z = s * s;
    const float l = 2.0f * s * (1.0f + z * (1.0f / 3.0f + z * (1.0f / 5.0f + z * (1.0f / 7.0f + z * (1.0f / 9.0f
                    + z * (1.0f / 11.0f))))));
    const float kf = (float)k;
    return kf * LN2_HI + (kf * LN2_LO + l);
}

float rc_powf(float a, float b)
{
    if (a == 1.0f || b == 0.0f)
        return 1.0f;
    return rc_expf(b * rc_logf(a));
}

float rc_tanhf(float x)
{
    const float ax = fabsf(x);
    if (ax > 9.0f)
        return x > 0.0f ? 1.0f : -1.0f;   /* within an ulp of +-1 */
    if (ax < 0.004f) /* x - x^3/3: the next term is below an ulp */
        return x - x * x * x * (1.0f / 3.0f);
    const float e = rc_expf(2.0f * ax), t = (e - 1.0f) / (e + 1.0f);
    return x > 0.0f ? t : -t;
}

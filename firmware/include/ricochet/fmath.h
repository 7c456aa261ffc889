/* fmath.h: the firmware's own single-precision sine, cosine and arctangent.
 *
 * Why not libm's sinf/cosf/atanf: the host build links glibc's and the Cortex-M image newlib's, and the two
 * differ in the last bit for some arguments. The flight re-solve (flight.c) makes accept/reject decisions on
 * predicted misses, so such a bit can send the host and the target down different solver paths (measured:
 * 0.0037 N m of torque apart in flight, docs/firmware.md). These use only IEEE-754 float +, -, *, / (no fused
 * multiply-add: ISO C mode), which both targets round identically, so host and image compute the same bits.
 *
 * Accuracy (tests/unit/test_fmath.c, against double libm): sin, cos within 2 ulp for |x| <= 64 rad, 3 ulp and
 * 1e-7 absolute for |x| <= 8192 rad, near the zeros too (beyond 8192 rad a coarse reduction: the result stays in
 * [-1, 1]); atan within 2 ulp everywhere. NaN and infinities give NaN (sin, cos) and +-pi/2 (atan of +-inf), as
 * libm does. glibc's are closer to correctly rounded (they differ from these in the last bit for about 15 % of
 * arguments), far below the encoder's 4e-4 rad. */
#ifndef RICOCHET_FMATH_H
#define RICOCHET_FMATH_H

/* sin x and cos x with one shared argument reduction. */
void rc_sincosf(float x, float *s, float *c);
float rc_sinf(float x);
float rc_cosf(float x);
float rc_atanf(float x);
/* exp, log, pow (a > 0) and tanh on the same footing (the pump and the blends, swing.c): within a few ulp of
 * double libm (tests/unit/test_fmath.c); exp overflows to inf past 88.5, underflows to 0 below -87. */
float rc_expf(float x);
float rc_logf(float x);
float rc_powf(float a, float b);
float rc_tanhf(float x);

#endif

/* ident.h: identification of the hanging robot on the bar (docs/control.md, "Identification").
 *
 * The hanging dynamics (model.h) are linear in the base parameters x = (A, C, P, Q) (with B = l1 Q: the link
 * lengths are measured) and so is the energy, E = A e_A + C e_C + P e_P + Q e_Q with
 *   e_A = w1^2 / 2,  e_C = w1 w2 + w2^2 / 2,  e_P = -g cos th1,  e_Q = l1 cos th2 (w1^2 + w1 w2) - g cos(th1 + th2).
 * The energy balance with the shoulder's work and three friction terms,
 *   dE = int tau w2 - cv int w2^2 - cc int |w2| - bv int w1^2 - lag int tau' w2,
 * is linear in (A, C, P, Q, cv, cc, bv, lag) and needs no acceleration (robustness notes: accelerations by
 * differencing made noisy regressors that biased the fit). `lag` is the motor's lag behind its command plus the
 * samples' age: to first order either shifts the work the commanded torque seems to do by lag int tau' w2 (a lag
 * of 1-3 ms biased the estimate by 0.5-1 % and showed up as friction without it). One row per block of
 * RC_ID_WINDOW ticks: the block's mean energy less the first block's against the block's mean of the integrals
 * since the start (exact for any block length; the sensors' noise averages over the whole block). The rows'
 * normal equations are accumulated for the deviation from the belief (robot.json's values, no friction, no lag),
 * with a weak prior on it, so a poorly excited direction stays at the belief; rc_ident_solve gives the estimate
 * and a verdict (enough rows, a small residual and standard error, a physical robot). */
#ifndef RICOCHET_IDENT_H
#define RICOCHET_IDENT_H

#include <stdbool.h>
#include "ricochet/model.h"

#define RC_ID_N 8           /* A, C, P, Q, cv, cc, bv, lag */
#define RC_ID_WINDOW 200    /* ticks per block: one row per block */

typedef struct {
    float N[RC_ID_N][RC_ID_N], r[RC_ID_N];   /* normal equations of the rows (without the prior) */
    float ww;                                 /* sum of the squared works of the blocks (the prior's scale) */
    float yy;                                 /* sum of the squared right-hand sides (less the belief's) */
    float prior[RC_ID_N];                     /* the belief */
    /* blocks of RC_ID_WINDOW ticks: the energy basis summed over the block, and the integrals (int w2^2,
     * int |w2|, int w1^2, work, int tau' w2) as they were at the block's start (base), within it (inb) and summed
     * over its ticks (sinb); the first block's means are the rows' reference */
    float blk[4];
    float base[5], inb[5], sinb[5];
    float ref[4 + 5];
    int nblk;
    bool have_ref;
    float tau_prev;                           /* the torque of the previous tick (its rate: the lag column) */
    float w1_prev;                            /* link 1's rate at the previous tick (its trapezoid) */
    float th2_prev;                           /* the shoulder's angle at the previous tick (the increments) */
    long ticks;
    int rows;
    float l1, g;
} rc_ident_t;

typedef struct {
    float x[RC_ID_N];       /* A, C, P, Q (model.h's hanging A, C and P, Q), cv, cc, bv, lag (s) */
    float resid_rel;        /* RMS residual of a row over the RMS work of one window */
    float se_rel;           /* largest relative standard error of A, C, P, Q */
    float se[4];            /* the standard errors of A, C, P, Q */
    int rows;
    bool ok;                /* trusted: enough rows, small residual, a physical robot */
} rc_ident_est_t;

/* Starts over for the robot m hangs as (the belief as the prior). */
void rc_ident_reset(rc_ident_t *id, const rc_model_t *m);
/* One tick: the hanging state s (model frame, at the tick: the energy), the shoulder's sampled angle (its
 * increments: the work) and the torque commanded over the tick that ends now. */
void rc_ident_tick(rc_ident_t *id, const rc_joint_t *s, float th2_sampled, float tau, float dt);
void rc_ident_solve(const rc_ident_t *id, rc_ident_est_t *e);
/* The physical robot (m1, m2, lc1, lc2, I1, I2) for an estimate, with the belief's m2 closing the one direction
 * the hanging dynamics cannot see (every model the firmware uses, hanging, flying and swapped, is the same for
 * any m2); false when it is not physical. */
bool rc_ident_robot(const rc_ident_est_t *e, const rc_model_t *belief, rc_model_t *out, rc_model_t *swapped);

#endif

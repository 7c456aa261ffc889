/* ident.c: energy-balance identification on the bar (ident.h). */
#include "ricochet/ident.h"

#include <math.h>
#include "ricochet/fmath.h"

#define PRIOR_REL 0.05f     /* the prior: a 5 % change of a parameter ... */
#define PRIOR_ROWS 1e-4f    /* ... costs 1e-4 of one block's mean square work (the data decide) */
#define ROWS_MIN 20         /* 4 s of swing */
#define RESID_MAX 0.05f     /* RMS residual of a row below 5 % of a block's RMS work (0.1-0.6 % without noise, 1-3 %
                             * under the realistic sensors) */
#define SE_MAX 0.015f       /* largest relative standard error of a base parameter that is trusted: the firmware
                             * flies an estimate only where it refutes the belief by 3 standard errors
                             * (phase.c), so a loose estimate confirms more than it replaces */
#define CHANGE_MAX 0.3f     /* an estimate 30 % off the belief is not believed */
#define LAG_MAX 0.02f       /* s: a lag beyond this is not a motor's or a sensor's */
#define FRICTION_NEG 0.2f   /* N m s/rad, N m: a friction this far below 0 says the rows are wrong (a little below 0 is
                             * the viscous and Coulomb columns trading under noise: -0.07 N m vetoed a realistic
                             * plant's estimate, 0.2-0.5 % right, and its 2-3 % wrong belief flew) */
#define FRICTION_MAX 2.0f   /* N m s/rad, N m: beyond any joint this robot could have */
#define LAG_SCALE 0.01f     /* s: the lag's prior, far wider than any motor's or sensor's (the data decide) */
#define BAR_SCALE 0.02f     /* N m s/rad: the bar's friction's prior. Fitted (cumulative rows carry its whole effect;
                             * held near 0, as the per-window rows needed under noise, it biased C by 0.5-0.8 % on
                             * the friction plants) */

static void basis(const rc_ident_t *id, const rc_joint_t *s, float e[4])
{
    float s1, c1, s2, c2;
    rc_sincosf(s->th1, &s1, &c1);
    rc_sincosf(s->th2, &s2, &c2);
    const float c12 = c1 * c2 - s1 * s2;
    const float w1 = s->dth1, w2 = s->dth2;
    e[0] = 0.5f * w1 * w1;
    e[1] = w1 * w2 + 0.5f * w2 * w2;
    e[2] = -id->g * c1;
    e[3] = id->l1 * c2 * (w1 * w1 + w1 * w2) - id->g * c12;
}

void rc_ident_reset(rc_ident_t *id, const rc_model_t *m)
{
    *id = (rc_ident_t){0};
    id->prior[0] = m->hang.A;
    id->prior[1] = m->hang.C;
    id->prior[2] = m->P;
    id->prior[3] = m->Q;
    id->l1 = m->l1;
    id->g = m->g;
}

void rc_ident_tick(rc_ident_t *id, const rc_joint_t *s, float th2_sampled, float tau, float dt)
{
    const float w1 = s->dth1;
    if (id->ticks > 0) {
        /* the tick that ends now. The torque was held over it, so its work is tau times the shoulder's angle
         * increment: exact, and unbiased under sensor noise (the torque, made from the samples up to the
         * tick's start, cannot correlate with the noise of its end; tau times a noisy rate can, through the
         * feedback, and biased the work by several per cent under the realistic noise). The shoulder's friction
         * columns likewise from its increments; link 1's by the trapezoid of its rates. */
        const float d2 = th2_sampled - id->th2_prev;
        id->inb[0] += d2 * d2 / dt;
        id->inb[1] += fabsf(d2);
        id->inb[2] += 0.5f * (id->w1_prev * id->w1_prev + w1 * w1) * dt;
        id->inb[3] += tau * d2;
        id->inb[4] += (tau - id->tau_prev) / dt * d2;
    }
    id->ticks++;
    id->tau_prev = tau;
    id->w1_prev = w1;
    id->th2_prev = th2_sampled;
    /* this tick's energy basis and the integrals up to it, summed over the block: a block's mean energy less the
     * first block's equals the block's mean of the integrals since then, exactly, however long the block (no
     * end effects), and the energy's noise averages over the whole block */
    float e[4];
    basis(id, s, e);
    for (int i = 0; i < 4; i++)
        id->blk[i] += e[i];
    for (int k = 0; k < 5; k++)
        id->sinb[k] += id->inb[k];
    if (++id->nblk < RC_ID_WINDOW)
        return;
    const float n = (float)id->nblk;
    float avg[4 + 5];
    for (int i = 0; i < 4; i++)
        avg[i] = id->blk[i] / n;
    for (int k = 0; k < 5; k++)
        avg[4 + k] = id->base[k] + id->sinb[k] / n;   /* the block's mean of the integrals since the start */
    const float w_blk = id->inb[3];
    for (int k = 0; k < 5; k++) {
        id->base[k] += id->inb[k];
        id->inb[k] = 0.0f;
        id->sinb[k] = 0.0f;
    }
    for (int i = 0; i < 4; i++)
        id->blk[i] = 0.0f;
    id->nblk = 0;
    if (!id->have_ref) {
        for (int i = 0; i < 4 + 5; i++)
            id->ref[i] = avg[i];
        id->have_ref = true;
        return;
    }
    /* one row from the first block to this one: each row's noise (its block's energy) is its own, weighed
     * against a work that grows to tens of joules */
    float row[RC_ID_N];
    for (int i = 0; i < 4; i++)
        row[i] = avg[i] - id->ref[i];
    row[4] = avg[4] - id->ref[4];
    row[5] = avg[5] - id->ref[5];
    row[6] = avg[6] - id->ref[6];
    row[7] = avg[8] - id->ref[8];
    /* the work grows to tens of joules while the misfit stays a fraction of one: the normal equations are kept
     * for the deviation from the belief, y - row . prior, or float's rounding of the residual (|Rx - y|^2 from
     * them) would drown it */
    float y = avg[7] - id->ref[7];
    for (int i = 0; i < 4; i++)
        y -= row[i] * id->prior[i];
    for (int i = 0; i < RC_ID_N; i++) {
        for (int j = 0; j <= i; j++)
            id->N[i][j] += row[i] * row[j];
        id->r[i] += row[i] * y;
    }
    id->yy += y * y;
    id->ww += w_blk * w_blk;
    id->rows++;
}

/* Cholesky factor of the (lower-stored) symmetric system in place; false if it is not positive definite. */
static bool chol_factor(float a[RC_ID_N][RC_ID_N])
{
    for (int j = 0; j < RC_ID_N; j++) {
        float d = a[j][j];
        for (int k = 0; k < j; k++)
            d -= a[j][k] * a[j][k];
        if (!(d > 0.0f))
            return false;
        a[j][j] = sqrtf(d);
        for (int i = j + 1; i < RC_ID_N; i++) {
            float v = a[i][j];
            for (int k = 0; k < j; k++)
                v -= a[i][k] * a[j][k];
            a[i][j] = v / a[j][j];
        }
    }
    return true;
}

static void chol_solve(const float a[RC_ID_N][RC_ID_N], float b[RC_ID_N])
{
    for (int i = 0; i < RC_ID_N; i++) {
        for (int k = 0; k < i; k++)
            b[i] -= a[i][k] * b[k];
        b[i] /= a[i][i];
    }
    for (int i = RC_ID_N - 1; i >= 0; i--) {
        for (int k = i + 1; k < RC_ID_N; k++)
            b[i] -= a[k][i] * b[k];
        b[i] /= a[i][i];
    }
}

void rc_ident_solve(const rc_ident_t *id, rc_ident_est_t *e)
{
    float a[RC_ID_N][RC_ID_N], b[RC_ID_N];
    for (int i = 0; i < RC_ID_N; i++) {
        for (int j = 0; j <= i; j++)
            a[i][j] = id->N[i][j];
        b[i] = id->r[i];
    }
    /* the prior: a 5 % change of each parameter (friction: a tenth of a unit) costs PRIOR_ROWS of one block's mean
     * square work: enough to keep a direction the swing never excites at the belief */
    const float wr = id->rows > 0 ? id->ww / (float)id->rows : 1.0f;
    for (int i = 0; i < RC_ID_N; i++) {
        const float scale = i < 4 ? PRIOR_REL * fabsf(id->prior[i])
                                  : (i < 6 ? 0.1f : (i == 6 ? BAR_SCALE : LAG_SCALE));
        const float w = PRIOR_ROWS * wr / (scale * scale);
        a[i][i] += w;
    }
    e->rows = id->rows;
    e->ok = false;
    e->resid_rel = 1.0f;
    if (!chol_factor(a)) {
        for (int i = 0; i < RC_ID_N; i++)
            e->x[i] = i < 4 ? id->prior[i] : 0.0f;
        return;
    }
    chol_solve(a, b);   /* b: the deviation from the belief */
    for (int i = 0; i < RC_ID_N; i++)
        e->x[i] = (i < 4 ? id->prior[i] : 0.0f) + b[i];
    /* residual of the rows from the normal equations: |R dx - y|^2 = dx'N dx - 2 dx'r + y'y */
    float xnx = 0.0f, xr = 0.0f;
    for (int i = 0; i < RC_ID_N; i++) {
        xr += b[i] * id->r[i];
        for (int j = 0; j < RC_ID_N; j++)
            xnx += b[i] * (i >= j ? id->N[i][j] : id->N[j][i]) * b[j];
    }
    const float ss = xnx - 2.0f * xr + id->yy;
    e->resid_rel = id->ww > 0.0f ? sqrtf(fmaxf(ss, 0.0f) / id->ww) : 1.0f;
    /* each base parameter's standard error from the rows' scatter: a swing that has not excited a direction
     * leaves it uncertain however small the residual is */
    const float s2 = fmaxf(ss, 0.0f) / (float)(id->rows > RC_ID_N ? id->rows - RC_ID_N : 1);
    e->se_rel = 0.0f;
    for (int i = 0; i < 4; i++) {
        /* (N^-1)_ii = |L^-1 e_i|^2 (N = L L'): a forward substitution from row i on, the rows above are 0 */
        float u[RC_ID_N], nii = 0.0f;
        for (int r = i; r < RC_ID_N; r++) {
            float v = r == i ? 1.0f : 0.0f;
            for (int k = i; k < r; k++)
                v -= a[r][k] * u[k];
            u[r] = v / a[r][r];
            nii += u[r] * u[r];
        }
        e->se[i] = sqrtf(fmaxf(s2 * nii, 0.0f));
        const float se = e->se[i] / fabsf(e->x[i]);
        e->se_rel = se > e->se_rel ? se : e->se_rel;
    }
    bool ok = id->rows >= ROWS_MIN && e->resid_rel < RESID_MAX && e->se_rel < SE_MAX;
    for (int i = 0; i < 4; i++)
        ok = ok && fabsf(e->x[i] / id->prior[i] - 1.0f) < CHANGE_MAX;
    for (int i = 4; i < 7; i++)
        ok = ok && e->x[i] > -FRICTION_NEG && e->x[i] < FRICTION_MAX;
    ok = ok && fabsf(e->x[7]) < LAG_MAX;
    e->ok = ok;
}

bool rc_ident_robot(const rc_ident_est_t *e, const rc_model_t *belief, rc_model_t *out, rc_model_t *swapped)
{
    const float A = e->x[0], C = e->x[1], P = e->x[2], Q = e->x[3];
    const float M = belief->M, m2 = belief->m2, m1 = M - m2, l1 = belief->l1, l2 = belief->l2;
    const float lc2 = Q / m2, lc1 = (P - m2 * l1) / m1;
    const float I2 = C - m2 * lc2 * lc2, I1 = A - C - m1 * lc1 * lc1 - m2 * l1 * l1;
    if (!(lc1 > 0.0f && lc1 <= l1 && lc2 > 0.0f && lc2 <= l2 && I1 > 0.0f && I2 > 0.0f))
        return false;
    rc_model_make(out, m1, m2, l1, l2, lc1, lc2, I1, I2, belief->g);
    rc_model_make(swapped, m2, m1, l2, l1, l2 - lc2, l1 - lc1, I2, I1, belief->g);
    return true;
}

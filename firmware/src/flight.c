/* flight.c: flight tracking of the plan's theta2(t) table plus an in-flight correction re-solved for the
 * catch (docs/control.md, "Flight").
 *
 * From the measured release state the CoM parabola and H are known. For a catch time T the CoM position is
 * known; the reference is the table plus a C1 correction Delta(t) that starts at the present value and rate
 * and ends at Delta_f with zero rate at the catch time T. Integrating (6) along it predicts theta1(T), hence
 * the tip of gripper 2 at T. The two unknowns (T, Delta_f) are solved for the tip on the bar by damped
 * Gauss-Newton steps spread over ticks (one prediction per tick, an update every third tick, each from the
 * present measured state). With a release exactly as planned the correction is zero: the table. */
#include <math.h>
#include "ricochet/control.h"
#include "ricochet/fmath.h"

#define PI_F 3.14159265358979f
#define REF_LAG 1.0f        /* per tick: the reference parameters' lag (5 ms at 1 kHz) */
#define SOLVE_DT 0.001f     /* s: finite-difference step in T */
#define SOLVE_DD 0.002f     /* rad: finite-difference step in Delta_f */
#define DSTEP_MAX 0.1f      /* rad: largest change of Delta_f per update */
#define STEP_MAX 0.03f      /* s: largest change of T per Newton update */
#define T_FREEZE 0.03f      /* s: no new corrections closer than this to the catch */
#define SCAN_TRIGGER 0.005f /* m: a stalled solve predicting a bigger miss than this scans */
#define SCANS_MAX 2u
#define DF_MAX 1.0f         /* rad: largest correction of theta2 at the catch (and of the tuck) */
#define SNAP_WINDOW 0.15f   /* s: this close to the catch, T is held on the jaws' grid */

/* The correction on the whole flight, anchored at release: from (dc, ddc) at t = 0 to df with zero rate at T,
 * plus a mid-flight tuck bp sin^2(pi s), s = t / T: value, rate, acceleration at t. Zero parameters and a
 * release as planned (dc = ddc = 0) give zero: the table. */
static void corr_eval(const rc_flight_t *f, float T, float df, float bp, float t, float *v, float *dv, float *ddv)
{
    if (t >= T || T <= 0.0f) {
        *v = df; *dv = 0.0f; *ddv = 0.0f;
        return;
    }
    float s = t / T;
    if (s < 0.0f) s = 0.0f;
    float sn, c;
    rc_sincosf(PI_F * s, &sn, &c);
    const float w = PI_F / T, q = 1.0f - s;
    const float dfc = df - f->dc;
    *v = f->dc + dfc * 0.5f * (1.0f - c) + f->ddc * T * s * q * q + bp * sn * sn;
    *dv = dfc * 0.5f * w * sn + f->ddc * (q * q - 2.0f * s * q) + bp * 2.0f * w * sn * c;
    *ddv = dfc * 0.5f * w * w * c + f->ddc * (6.0f * s - 4.0f) / T + bp * 2.0f * w * w * (c * c - sn * sn);
}

/* The value alone at s = t / T in [0, 1), given sn = sin(pi s) and c = cos(pi s): the prediction's nodes. */
static float corr_value(const rc_flight_t *f, float T, float df, float bp, float s, float sn, float c)
{
    const float q = 1.0f - s;
    return f->dc + (df - f->dc) * 0.5f * (1.0f - c) + f->ddc * T * s * q * q + bp * sn * sn;
}

static void com_at(const rc_flight_t *f, float t, float *x, float *y)
{
    *x = f->x0 + f->vx0 * t;
    *y = f->y0 + f->vy0 * t - 0.5f * f->g * t * t;
}

void rc_flight_start(rc_flight_t *f, const rc_model_t *m, const rc_table_t *tab, const rc_joint_t *s,
                     float d, float h, float tf)
{
    const rc_vec2_t c = rc_model_com(m, s->th1, s->th2);
    const rc_vec2_t v = rc_model_com_vel(m, s);
    f->d = d; f->h = h;
    f->x0 = c.x; f->y0 = c.y; f->vx0 = v.x; f->vy0 = v.y;
    f->g = m->g;
    f->H = rc_model_momentum(m, s);
    f->nH = 1u;
    f->rel = *s;
    f->H_rel = f->H;
    float y, dy, ddy;
    rc_table_eval(tab, 0.0f, &y, &dy, &ddy);
    /* start the reference at the measured shoulder state: no tracking transient at release */
    f->dc = s->th2 - y;
    f->ddc = s->dth2 - dy;
    f->T = tf;
    f->df = 0.0f; /* the table alone is the zero correction; the first residuals decide */
    f->bp = 0.0f;
    f->Tr = tf; f->dfr = 0.0f; f->bpr = 0.0f;
    f->stage = 0;
    f->scans = 0u;
    f->scan_best = 1e9f;
    f->scan_df = 0.0f;
    f->scan_bp = 0.0f;
    f->tries = 0u;
    f->lam = 1e-3f;
    f->pred_miss = 0.0f;
    f->frozen = false;
    f->dist_prev = -1.0f; /* none yet */
    f->updates = 0u;
    f->grid = 0.0f;
    f->lead = 0.0f;
}

void rc_flight_set_catch_grid(rc_flight_t *f, float grid, float lead)
{
    f->grid = grid > 0.0f ? grid : 0.0f;
    f->lead = lead > 0.0f ? lead : 0.0f;
}

/* The catch time on the jaws' grid nearest T: a tick misses a tip passing at 8 m/s by up to 8 mm. */
static float snap_T(const rc_flight_t *f, float T)
{
    const float n = floorf((T - f->lead) / f->grid + 0.5f);
    return f->lead + n * f->grid;
}

void rc_flight_ref(const rc_flight_t *f, const rc_table_t *tab, float t, float *th2, float *dth2, float *ddth2)
{
    float y, dy, ddy, v, dv, ddv;
    rc_table_eval(tab, t, &y, &dy, &ddy);
    corr_eval(f, f->Tr, f->dfr, f->bpr, t, &v, &dv, &ddv);
    *th2 = y + v;
    *dth2 = dy + dv;
    *ddth2 = ddy + ddv;
}

rc_vec2_t rc_flight_predict(const rc_flight_t *f, const rc_model_t *m, const rc_table_t *tab, const rc_joint_t *s,
                            float t, float T, float df, float bp)
{
    float y, dy, ddy, v, dv, ddv;
    const float tr = T - t;
    /* theta1(T) = theta1 + H/c1 int dt / (c2 + c3 cos theta2) - [F(theta2(T)) - F(theta2)]  (6) */
    float sum = 0.0f;
    if (tr > 0.0f && t >= 0.0f) {
        /* the nodes are evenly spaced in pi s: their sin and cos by rotation from the first, one sincos for all
         * (the tick budget; 16 rotations stay within a few ulp) */
        const float h = tr / (float)RC_FLIGHT_NODES;
        float sn, c, sd, cd;
        rc_sincosf(PI_F * (t + 0.5f * h) / T, &sn, &c);
        rc_sincosf(PI_F * h / T, &sd, &cd);
        for (unsigned i = 0; i < RC_FLIGHT_NODES; i++) {
            const float tn = t + ((float)i + 0.5f) * (1.0f / (float)RC_FLIGHT_NODES) * tr;
            rc_table_eval(tab, tn, &y, &dy, &ddy);
            v = corr_value(f, T, df, bp, tn / T, sn, c);
            sum += 1.0f / (m->c2 + m->c3 * rc_cosf(y + v));
            const float sn1 = sn * cd + c * sd;
            c = c * cd - sn * sd;
            sn = sn1;
        }
    } else {
        for (unsigned i = 0; i < RC_FLIGHT_NODES; i++) {
            const float tn = t + ((float)i + 0.5f) * (1.0f / (float)RC_FLIGHT_NODES) * tr;
            rc_table_eval(tab, tn, &y, &dy, &ddy);
            corr_eval(f, T, df, bp, tn, &v, &dv, &ddv);
            sum += 1.0f / (m->c2 + m->c3 * rc_cosf(y + v));
        }
    }
    rc_table_eval(tab, T, &y, &dy, &ddy);
    const float th2T = y + df;
    const float th1T = s->th1 + f->H / m->c1 * sum * tr / (float)RC_FLIGHT_NODES -
                       (rc_model_path_term(m, th2T) - rc_model_path_term(m, s->th2));
    float xc, yc;
    com_at(f, T, &xc, &yc);
    float s1, c1, s12, c12;
    rc_sincosf(th1T, &s1, &c1);
    rc_sincosf(th1T + th2T, &s12, &c12);
    rc_vec2_t e = {xc + m->tip_a * s1 + m->tip_b * s12 - f->d, yc - m->tip_a * c1 - m->tip_b * c12 - f->h};
    return e;
}

void rc_flight_solve_tick(rc_flight_t *f, const rc_model_t *m, const rc_table_t *tab, const rc_joint_t *s,
                          float t)
{
    /* H is conserved in flight: average its measurements against sensor noise */
    const float Hm = rc_model_momentum(m, s);
    f->nH++;
    f->H += (Hm - f->H) / (float)f->nH;
    if (f->nH % 16u == 0u) {
        /* The release rates fix the parabola but were measured once; H, averaged over the flight so far, is a
         * better measurement of one combination of them, H = J11 theta1' + J12 theta2' at release: move the
         * release rates onto it (least change) and recompute the CoM velocity. */
        const float c = rc_cosf(f->rel.th2);
        const float a1 = m->c1 * (m->c2 + m->c3 * c), a2 = m->c1 * (m->c4 + m->c5 * c);
        const float k = (f->H - f->H_rel) / (a1 * a1 + a2 * a2);
        rc_joint_t r = f->rel;
        r.dth1 += k * a1;
        r.dth2 += k * a2;
        const rc_vec2_t v = rc_model_com_vel(m, &r);
        f->vx0 = v.x;
        f->vy0 = v.y;
    }
    /* the reference's parameters follow the solution through a first-order lag: no steps in the reference */
    f->Tr += REF_LAG * (f->T - f->Tr);
    f->dfr += REF_LAG * (f->df - f->dfr);
    f->bpr += REF_LAG * (f->bp - f->bpr);
    if (f->frozen || f->T - t < T_FREEZE) {
        f->frozen = true;
        return;
    }
    /* Levenberg-Marquardt on the predicted tip-to-bar error e(p), p = (T, Delta_f, bump), one prediction per
     * tick: stage 0 e, stages 1-3 the Jacobian column by column, stage 4 tries the damped step; a step is taken
     * only if it lowers the predicted miss (the reference follows the solution through a short lag). Three
     * unknowns for two equations: the damping picks the small correction. */
    static const float DP[3] = {SOLVE_DT, SOLVE_DD, SOLVE_DD};
    if (f->stage < 0) {
        /* a coarse scan over (Delta_f, tuck) on a 5 x 5 grid around the stalled solution: the local solve alone
         * can stall in a valley far from the correction a slow release on a long leap needs */
        static const float GD[5] = {0.0f, -0.3f, 0.3f, -0.6f, 0.6f}, GB[5] = {0.0f, -0.4f, 0.4f, -0.8f, 0.8f};
        const int i = f->stage + RC_FLIGHT_SCAN; /* 0 .. 24, the present solution first */
        float dfi = f->scan_base[0] + GD[i % 5], bpi = f->scan_base[1] + GB[i / 5];
        if (dfi > DF_MAX) dfi = DF_MAX;
        if (dfi < -DF_MAX) dfi = -DF_MAX;
        if (bpi > DF_MAX) bpi = DF_MAX;
        if (bpi < -DF_MAX) bpi = -DF_MAX;
        const rc_vec2_t e = rc_flight_predict(f, m, tab, s, t, f->T, dfi, bpi);
        const float miss = sqrtf(e.x * e.x + e.y * e.y);
        if (i == 0)
            f->scan_best = 1e9f;
        if (miss < f->scan_best) {
            f->scan_best = miss;
            f->scan_df = dfi;
            f->scan_bp = bpi;
        }
        f->stage++;
        if (f->stage == 0) {
            f->df = f->scan_df;
            f->bp = f->scan_bp;
            f->lam = 1e-3f;
        }
        return;
    }
    const float p0[3] = {f->T, f->df, f->bp};
    if (f->stage == 0) {
        f->e0 = rc_flight_predict(f, m, tab, s, t, p0[0], p0[1], p0[2]);
        f->pred_miss = sqrtf(f->e0.x * f->e0.x + f->e0.y * f->e0.y);
        f->stage = 1;
        return;
    }
    if (f->stage <= 3) {
        const int k = f->stage - 1;
        float pk[3] = {p0[0], p0[1], p0[2]};
        pk[k] += DP[k];
        const rc_vec2_t e = rc_flight_predict(f, m, tab, s, t, pk[0], pk[1], pk[2]);
        f->J[k] = (e.x - f->e0.x) / DP[k];
        f->J[3 + k] = (e.y - f->e0.y) / DP[k];
        f->tries = 0u;
        f->stage++;
        return;
    }
    /* (J^T J + lam diag(J^T J) + mu I) x = -J^T e, solved by Gaussian elimination (3 x 3) */
    const float *J = f->J;
    float A[3][4];
    for (int i = 0; i < 3; i++) {
        for (int k = 0; k < 3; k++)
            A[i][k] = J[i] * J[k] + J[3 + i] * J[3 + k];
        A[i][3] = -(J[i] * f->e0.x + J[3 + i] * f->e0.y);
    }
    for (int i = 0; i < 3; i++)
        A[i][i] = A[i][i] * (1.0f + f->lam) + 1e-9f;
    float dT = 0.0f;
    if (f->grid > 0.0f && p0[0] - t < SNAP_WINDOW) {
        /* near the catch: T moves onto the grid, (Delta_f, tuck) take the rest (the row for T fixes its step) */
        dT = snap_T(f, p0[0]) - p0[0];
        for (int r = 1; r < 3; r++) {
            A[r][3] -= A[r][0] * dT;
            A[r][0] = 0.0f;
        }
        A[0][0] = 1.0f; A[0][1] = 0.0f; A[0][2] = 0.0f; A[0][3] = dT;
    }
    for (int c = 0; c < 3; c++) {
        const float piv = A[c][c];
        if (!(piv > 0.0f))
            return;
        for (int r = c + 1; r < 3; r++) {
            const float fac = A[r][c] / piv;
            for (int k = c; k < 4; k++)
                A[r][k] -= fac * A[c][k];
        }
    }
    float x[3];
    for (int r = 2; r >= 0; r--) {
        float acc = A[r][3];
        for (int k = r + 1; k < 3; k++)
            acc -= A[r][k] * x[k];
        x[r] = acc / A[r][r];
    }
    /* limit the step as a whole (clamping components one by one would turn it off the descent direction) */
    static const float XMAX[3] = {STEP_MAX, DSTEP_MAX, DSTEP_MAX};
    float scale = 1.0f;
    for (int k = 0; k < 3; k++) {
        const float r = fabsf(x[k]) / XMAX[k];
        if (r > 1.0f && 1.0f / r < scale)
            scale = 1.0f / r;
    }
    for (int k = 0; k < 3; k++)
        x[k] *= scale;
    float Tn = p0[0] + x[0], dfn = p0[1] + x[1], bpn = p0[2] + x[2];
    if (Tn < t + T_FREEZE) Tn = t + T_FREEZE;
    if (dfn > DF_MAX) dfn = DF_MAX;
    if (dfn < -DF_MAX) dfn = -DF_MAX;
    if (bpn > DF_MAX) bpn = DF_MAX;
    if (bpn < -DF_MAX) bpn = -DF_MAX;
    const rc_vec2_t e = rc_flight_predict(f, m, tab, s, t, Tn, dfn, bpn);
    const float miss = sqrtf(e.x * e.x + e.y * e.y);
    /* the step onto the grid is taken even if the miss it predicts is a little larger: T is no longer free */
    if (miss < f->pred_miss || (dT != 0.0f && Tn == snap_T(f, Tn))) {
        f->T = Tn; f->df = dfn; f->bp = bpn;
        f->e0 = e;
        f->pred_miss = miss;
        f->lam = f->lam * 0.1f > 1e-6f ? f->lam * 0.1f : 1e-6f;
        f->updates++;
        f->stage = 1; /* a fresh Jacobian at the new point */
        return;
    }
    f->lam = f->lam * 3.0f < 1e6f ? f->lam * 3.0f : 1e6f;
    if (++f->tries >= 6u) {
        f->stage = 0; /* no progress on this Jacobian: start again from the present state */
        if (f->lam >= 1e5f && f->pred_miss > SCAN_TRIGGER && f->scans < SCANS_MAX && f->T - t > 0.15f) {
            f->scans++; /* stalled short of the bar: look around once more, coarsely */
            f->scan_base[0] = f->df;
            f->scan_base[1] = f->bp;
            f->stage = -RC_FLIGHT_SCAN;
        }
    }
}

float rc_flight_torque(const rc_flight_t *f, const rc_model_t *m, const rc_table_t *tab, const rc_joint_t *s,
                       float t, const rc_gains_t *g)
{
    rc_ref_t r = {0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
    rc_flight_ref(f, tab, t, &r.off, &r.doff, &r.ddoff);
    return rc_pfl_torque(&m->fly, s, &r, g, 0, 0);
}

rc_vec2_t rc_flight_tip_to_bar(const rc_flight_t *f, const rc_model_t *m, const rc_joint_t *s, float t)
{
    float xc, yc;
    com_at(f, t, &xc, &yc);
    float s1, c1, s12, c12;
    rc_sincosf(s->th1, &s1, &c1);
    rc_sincosf(s->th1 + s->th2, &s12, &c12);
    rc_vec2_t r = {xc + m->tip_a * s1 + m->tip_b * s12 - f->d, yc - m->tip_a * c1 - m->tip_b * c12 - f->h};
    return r;
}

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
#define H_MODEL_REL 0.003f  /* relative error of the model's H (a belief a fraction of a per cent off) */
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
    f->x0m = c.x; f->y0m = c.y; f->vx0m = v.x; f->vy0m = v.y;
    f->com_scale = 1.0f;
    f->tip_a = m->tip_a;
    f->tip_b = m->tip_b;
    f->u1 = m->P / m->M;
    f->u2 = m->Q / m->M;
    f->l1 = m->l1;
    f->l2 = m->l2;
    f->relf = *s;
    f->acc_ref = false;
    f->acc_fitted = false;
    f->acc_n = 0u;
    f->acc_carry = false;
    f->g = m->g;
    f->k = rc_model_fly_coef(m);
    f->rel_k = f->k;
    f->H = rc_fly_momentum(&f->k, s);
    f->nH = 1u;
    for (int i = 0; i < 6; i++) f->fitN[i] = 0.0f;
    for (int i = 0; i < 3; i++) f->fitr[i] = 0.0f;
    f->fit_n = 0u;
    f->fitted = false;
    f->rel = *s;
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
    f->rate_var[0] = f->rate_var[1] = 1e6f; /* unknown: the release rates move onto H */
    f->incr_var = 1e-5f; /* unknown: 3 mrad a tick, the fit hardly moves off the model */
    f->model_var = 0.05f * 0.05f; /* unknown: a model nobody identified, 5 % */
}

void rc_flight_set_rate_var(rc_flight_t *f, float var1, float var2)
{
    f->rate_var[0] = var1 > 0.0f ? var1 : 0.0f;
    f->rate_var[1] = var2 > 0.0f ? var2 : 0.0f;
}

void rc_flight_set_incr_var(rc_flight_t *f, float var)
{
    f->incr_var = var > 0.0f ? var : 0.0f;
}

void rc_flight_set_model_var(rc_flight_t *f, float rel_var)
{
    f->model_var = rel_var > 0.0f ? rel_var : 0.0f;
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
    (void)m; /* the flight's own coefficients and lever arms (rc_flight_start copies them from m, the fits refine) */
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
            sum += 1.0f / (f->k.c2 + f->k.c3 * rc_cosf(y + v));
            const float sn1 = sn * cd + c * sd;
            c = c * cd - sn * sd;
            sn = sn1;
        }
    } else {
        for (unsigned i = 0; i < RC_FLIGHT_NODES; i++) {
            const float tn = t + ((float)i + 0.5f) * (1.0f / (float)RC_FLIGHT_NODES) * tr;
            rc_table_eval(tab, tn, &y, &dy, &ddy);
            corr_eval(f, T, df, bp, tn, &v, &dv, &ddv);
            sum += 1.0f / (f->k.c2 + f->k.c3 * rc_cosf(y + v));
        }
    }
    rc_table_eval(tab, T, &y, &dy, &ddy);
    const float th2T = y + df;
    const float th1T = s->th1 + f->H / f->k.c1 * sum * tr / (float)RC_FLIGHT_NODES -
                       (rc_fly_path_term(&f->k, th2T) - rc_fly_path_term(&f->k, s->th2));
    float xc, yc;
    com_at(f, T, &xc, &yc);
    float s1, c1, s12, c12;
    rc_sincosf(th1T, &s1, &c1);
    rc_sincosf(th1T + th2T, &s12, &c12);
    rc_vec2_t e = {xc + f->tip_a * s1 + f->tip_b * s12 - f->d, yc - f->tip_a * c1 - f->tip_b * c12 - f->h};
    return e;
}

/* The flight's ratios b' = beta / alpha, g' = gamma / alpha with (parallel axes, u = 1 / M)
 *   alpha = A - (P^2 + Q^2) u,  beta = Q (l1 - P u),  gamma = C - Q^2 u
 * from the hanging model's A, C, P, Q: two equations linear in u, solved together by least squares. The CoM's
 * offset from gripper 1 is (P e1 + Q e12) u: its scale against the model's is u M. */
#define SCALE_RANGE 0.02f   /* a scale this far from 1 is not believed (the total mass is weighed) */
#define SCALE_PRIOR_SD 0.003f /* the weighed total mass's spread (+-0.5 %, uniform: 0.29 %) */
/* Gaussian elimination of a 3 x 3 system with its right-hand side in column 3, in place (the upper triangle
 * stays in A); false on a pivot that is not positive (both systems here are positive definite). */
static bool eliminate3(float A[3][4])
{
    for (int c = 0; c < 3; c++) {
        const float piv = A[c][c];
        if (!(piv > 0.0f))
            return false;
        for (int r = c + 1; r < 3; r++) {
            const float fac = A[r][c] / piv;
            for (int k = c; k < 4; k++)
                A[r][k] -= fac * A[c][k];
        }
    }
    return true;
}

static void back3(float A[3][4], float x[3])
{
    for (int r = 2; r >= 0; r--) {
        float acc = A[r][3];
        for (int k = r + 1; k < 3; k++)
            acc -= A[r][k] * x[k];
        x[r] = acc / A[r][r];
    }
}

/* p: the hanging model's A, C, P, Q */
static float scale_of(const float p[4], float l1, float M, float b1, float g1)
{
    const float A = p[0], C = p[1], P = p[2], Q = p[3], S = P * P + Q * Q;
    const float d1 = P * Q - b1 * S, n1 = Q * l1 - b1 * A;
    const float d2 = Q * Q - g1 * S, n2 = C - g1 * A;
    const float dd = d1 * d1 + d2 * d2;
    return dd > 0.0f ? (d1 * n1 + d2 * n2) / dd * M : 0.0f;
}

/* The scale from the fitted ratios, weighed against the weighed mass: its variance is the ratios' (vb, vg,
 * from the flight) plus the hanging model's (model_var, each of A, C, P, Q relative): alpha = A - (P^2 + Q^2)/M
 * is a quarter of A, so the scale moves about four times as much as A does, and a model a tenth of a per cent
 * off would put the CoM's parabola centimetres off at the catch. The prior: the total mass within SCALE_PRIOR_SD. */
static void com_scale_from_ratios(rc_flight_t *f, const rc_model_t *m, float b1, float g1, float vb, float vg)
{
    if (f->acc_fitted)
        return;   /* the accelerometer sees the CoM itself */
    float p[4] = {m->hang.A, m->hang.C, m->P, m->Q};
    const float sc = scale_of(p, m->l1, m->M, b1, g1);
    const float h = 1e-3f;
    const float sb = (scale_of(p, m->l1, m->M, b1 + h, g1) - sc) / h, sg = (scale_of(p, m->l1, m->M, b1, g1 + h) - sc) / h;
    float var = sb * sb * vb + sg * sg * vg;
    for (int i = 0; i < 4; i++) {   /* d scale / d ln p_i, by a relative step of 1e-3 */
        const float keep = p[i];
        p[i] = keep * (1.0f + h);
        const float si = (scale_of(p, m->l1, m->M, b1, g1) - sc) / h;
        p[i] = keep;
        var += si * si * f->model_var;
    }
    if (!(fabsf(sc - 1.0f) <= SCALE_RANGE) || !(var >= 0.0f))
        return;
    const float vp = SCALE_PRIOR_SD * SCALE_PRIOR_SD;
    const float fused = 1.0f + (sc - 1.0f) * vp / (vp + var);
    f->com_scale = fused;
    f->x0 = fused * f->x0m; f->y0 = fused * f->y0m;
    f->vx0 = fused * f->vx0m; f->vy0 = fused * f->vy0m;
    f->tip_a = m->l1 - fused * m->P / m->M;
    f->tip_b = m->l2 - fused * m->Q / m->M;
    f->u1 = fused * m->P / m->M;
    f->u2 = fused * m->Q / m->M;
}

/* The rotation in flight depends on the inertia ratios only: with H = c1 [(c2 + c3 cos) w1 + (c4 + c5 cos) w2]
 * conserved and c3 = 2 c5, integrated over a window of the flight:
 *   Delta theta1 = h Delta t - b' int cos(theta2) (2 dtheta1 + dtheta2) - g' Delta theta2,
 * h = H / (c1 c2), b' = c5 / c2, g' = c4 / c2. The hanging identification leaves b', g' a few tenths of a per
 * cent off, centimetres at the tip over a body turn of several radians; the flight measures them itself as the
 * shoulder moves. Angles only (the raw samples): no rate's timing or differencing biases the rows, and the
 * estimator's model does not colour them. A row per FIT_WIN ticks; from FIT_MIN_ROWS on, every row re-solves
 * the 3 x 3 least squares with the model's b', g' as a prior of weight FIT_PRIOR. */
#define FIT_WIN 16u
#define FIT_MIN_ROWS 4u
#define FIT_PRIOR_REL 0.02f /* the prior's spread: the model's ratios within about 2 % */
#define FIT_VAR_MIN 1e-10f  /* rad^2: a row's error floor (the trapezoid over 1 ms steps: ~1e-5 rad per window) */
#define FIT_RANGE 0.15f     /* a fitted ratio this far (relative) from the model's is not believed */
void rc_flight_fit_sample(rc_flight_t *f, const rc_model_t *m, const rc_joint_t *s, float dt)
{
    const float c = rc_cosf(s->th2);
    if (f->fit_n == 0u) {
        f->w_prev[0] = s->dth1; f->w_prev[1] = s->th2; f->w_prev[2] = c;
        f->w_acc[0] = f->w_acc[1] = f->w_acc[2] = 0.0f;
        f->fit_n = 1u;
        return;
    }
    /* link 1's increment from its rate (the gyro's trapezoid: by the realistic sensor figures 0.05 rad/s of white
     * noise integrates to 0.2 mrad over a window, where the IMU's 2 mrad angles differenced give 2.8 mrad, on
     * both sides of the row); the shoulder's from its angle (the encoder) */
    const float d1 = 0.5f * (s->dth1 + f->w_prev[0]) * dt, d2 = s->th2 - f->w_prev[1];
    f->w_acc[0] += d1;
    f->w_acc[1] += d2;
    f->w_acc[2] += 0.5f * (c + f->w_prev[2]) * (2.0f * d1 + d2);
    f->w_prev[0] = s->dth1; f->w_prev[1] = s->th2; f->w_prev[2] = c;
    if (f->fit_n++ % FIT_WIN != 0u)
        return;
    const float x[3] = {(float)FIT_WIN * dt, -f->w_acc[2], -f->w_acc[1]}, y = f->w_acc[0];
    f->w_acc[0] = f->w_acc[1] = f->w_acc[2] = 0.0f;
    float *N = f->fitN;
    N[0] += x[0] * x[0];
    N[1] += x[1] * x[0]; N[2] += x[1] * x[1];
    N[3] += x[2] * x[0]; N[4] += x[2] * x[1]; N[5] += x[2] * x[2];
    for (int i = 0; i < 3; i++)
        f->fitr[i] += x[i] * y;
    if (f->fit_n < FIT_MIN_ROWS * FIT_WIN)
        return;
    const float b0 = f->rel_k.c5 / f->rel_k.c2, g0 = f->rel_k.c4 / f->rel_k.c2;
    /* (N + prior) p = r + prior p0, Gaussian elimination on the symmetric 3 x 3; the prior's weight is a
     * row's error variance (twice the angles' noise at each end) over the prior's own */
    const float vrow = (float)FIT_WIN * f->incr_var + FIT_VAR_MIN;
    const float wb = vrow / (FIT_PRIOR_REL * FIT_PRIOR_REL * b0 * b0), wg = vrow / (FIT_PRIOR_REL * FIT_PRIOR_REL * g0 * g0);
    float A[3][4] = {{N[0], N[1], N[3], f->fitr[0]},
                     {N[1], N[2] + wb, N[4], f->fitr[1] + wb * b0},
                     {N[3], N[4], N[5] + wg, f->fitr[2] + wg * g0}};
    /* h's variance, vrow times the (0, 0) entry of the inverse, by cofactors before the elimination */
    const float c00 = A[1][1] * A[2][2] - A[1][2] * A[1][2];
    const float det = A[0][0] * c00 - A[0][1] * (A[0][1] * A[2][2] - A[1][2] * A[0][2])
                      + A[0][2] * (A[0][1] * A[1][2] - A[1][1] * A[0][2]);
    const float vh = det > 0.0f ? vrow * c00 / det : 1.0f;
    if (!eliminate3(A))
        return;
    float p[3];
    back3(A, p);
    const float p0 = p[0], p1 = p[1], p2 = p[2];
    if (fabsf(p1 / b0 - 1.0f) > FIT_RANGE || fabsf(p2 / g0 - 1.0f) > FIT_RANGE)
        return;
    /* the ratios' variances: once h is eliminated, [[u11, u12], [u12, u22 + u12^2 / u11]] (from the
     * elimination's upper triangle) is the marginal precision of (b', g'); vrow times its inverse's diagonal */
    const float u11 = A[1][1], u12 = A[1][2], u22 = A[2][2];
    const float s22 = u22 + u12 * u12 / u11, det2 = u11 * s22 - u12 * u12;
    const float vb = det2 > 0.0f ? vrow * s22 / det2 : 1.0f, vg = det2 > 0.0f ? vrow * u11 / det2 : 1.0f;
    f->k.c5 = p1 * f->k.c2;
    f->k.c3 = 2.0f * f->k.c5;
    f->k.c4 = p2 * f->k.c2;
    f->H = p0 * f->k.c1 * f->k.c2;
    f->H_var = vh * (f->k.c1 * f->k.c2) * (f->k.c1 * f->k.c2);
    f->fitted = true;
    com_scale_from_ratios(f, m, p1, p2, vb, vg);
}

/* ---- the accelerometer: where the CoM is ----
 * In ballistic flight the CoM falls with g, so the IMU's specific force is the second derivative of the sensor's offset
 * from the CoM, r(t) = K(t) - u1 e1(t) - u2 e12(t) (e1, e12: the links' unit vectors; K = 0 with the sensor at
 * gripper 1, K = l1 e1 + l2 e12 with it at link 2's end). Rotated into the world with link a's angle and
 * integrated twice from a reference sample, D(t) = r(t) - r(0) - r'(0) t, so
 *   D(t) - K(t) = -u1 e1(t) - u2 e12(t) + a + b t,   a = -r(0), b = -r'(0):
 * linear in (u1, u2, a, b) and made of angles only (no rate, no differencing). u1 = P/M and u2 = Q/M are the
 * CoM's offsets the hanging model knows only through the weighed mass, and they fix the parabola (a 0.5 % heavier
 * robot launched 35 mm/s slow on a 7 m leap). Least squares with the model's u as a prior of ACC_U_SD. */
#define ACC_ROW_SD 2e-3f   /* m: a row's error (2 mrad of IMU angle over 0.75 m; the integrals' noise is less) */
#define ACC_U_SD 0.01f     /* the prior's spread of u1, u2, relative */
#define ACC_AB_SD 0.1f     /* m, m/s: the prior's spread of a, b (weak: the data decide) */
#define ACC_MIN_TICKS 100u /* the fit flies from 0.1 s of samples on */
#define ACC_SOLVE_EVERY 16u
#define ACC_SOLVE_PHASE 8u /* between the rotation fit's solves (the tick budget) */
#define ACC_RANGE 0.05f    /* a fitted u this far (relative) from the model's is not believed */

/* The release CoM state and the lever arms from u1, u2 and the fused release state. */
static void apply_com(rc_flight_t *f)
{
    f->tip_a = f->l1 - f->u1;
    f->tip_b = f->l2 - f->u2;
    if (f->acc_fitted && !f->acc_sensor_tip) {
        /* the sensor was on the bar at the reference: the fit's a, b are the CoM and its velocity at the release,
         * measured (the rates' put 0.05 rad/s of gyro noise into them) */
        f->x0 = f->acc_c[0];
        f->y0 = f->acc_c[1];
        f->vx0 = f->acc_c[2];
        f->vy0 = f->acc_c[3];
        return;
    }
    if (f->acc_fitted && f->acc_carry) {
        /* the sensor was the far end, its state at the reference carried from the take-off's fit:
         * a = c0 - s(ref) + s'(ref) t0, b = v0 - s'(ref) */
        f->x0 = f->acc_c[0] + f->acc_s[0] - f->acc_v[0] * f->acc_t0;
        f->y0 = f->acc_c[1] + f->acc_s[1] - f->acc_v[1] * f->acc_t0;
        f->vx0 = f->acc_c[2] + f->acc_v[0];
        f->vy0 = f->acc_c[3] + f->acc_v[1];
        return;
    }
    const rc_joint_t *r = &f->relf;
    float s1, c1, s12, c12;
    rc_sincosf(r->th1, &s1, &c1);
    rc_sincosf(r->th1 + r->th2, &s12, &c12);
    const float w12 = r->dth1 + r->dth2;
    f->x0 = f->u1 * s1 + f->u2 * s12;
    f->y0 = -(f->u1 * c1 + f->u2 * c12);
    f->vx0 = f->u1 * c1 * r->dth1 + f->u2 * c12 * w12;
    f->vy0 = f->u1 * s1 * r->dth1 + f->u2 * s12 * w12;
}

/* L D L^T of the n x n (n <= RC_FIT_MAX) symmetric positive definite a (lower triangle used), in place, without
 * square roots; false if it is not positive definite. The solve is split over two ticks (the tick budget): the
 * factor on one, the substitutions on the next. Inlined with the fits' constant n. */
#if defined(__GNUC__)
#define LDL_INLINE inline __attribute__((always_inline))   /* inlined in both fits: the flight's tick budget */
#else
#define LDL_INLINE inline
#endif
static LDL_INLINE bool ldl_factor(float a[][RC_FIT_MAX], int n)
{
    for (int j = 0; j < n; j++) {
        float d = a[j][j];
        for (int k = 0; k < j; k++)
            d -= a[j][k] * a[j][k] * a[k][k];
        if (!(d > 0.0f))
            return false;
        a[j][j] = d;
        const float inv = 1.0f / d;
        for (int i = j + 1; i < n; i++) {
            float v = a[i][j];
            for (int k = 0; k < j; k++)
                v -= a[i][k] * a[j][k] * a[k][k];
            a[i][j] = v * inv;
        }
    }
    return true;
}

static LDL_INLINE void ldl_solve(const float a[][RC_FIT_MAX], float b[], int n)
{
    for (int i = 0; i < n; i++)
        for (int k = 0; k < i; k++)
            b[i] -= a[i][k] * b[k];
    for (int i = 0; i < n; i++)
        b[i] /= a[i][i];
    for (int i = n - 1; i >= 0; i--)
        for (int k = i + 1; k < n; k++)
            b[i] -= a[k][i] * b[k];
}

/* Normal equations N (lower triangle by rows) of n unknowns, r, with a diagonal prior (weights w, means p), solved
 * over two ticks (the tick budget): on sample ns with ns % ACC_SOLVE_EVERY == ACC_SOLVE_PHASE formed and factored
 * into L, b; on the next, solved in b. True on the tick the solution is ready. */
static LDL_INLINE bool split_solve(unsigned ns, int n, const float *N, const float *r, const float *w,
                                   const float *p, float L[][RC_FIT_MAX], float *b, bool *factored)
{
    const unsigned ph = ns % ACC_SOLVE_EVERY;
    if (ph == ACC_SOLVE_PHASE) {
        int k = 0;
        for (int i = 0; i < n; i++) {
            for (int j = 0; j <= i; j++)
                L[i][j] = N[k++];
            L[i][i] += w[i];
            b[i] = r[i] + w[i] * p[i];
        }
        *factored = ldl_factor(L, n);
        return false;
    }
    if (ph != ACC_SOLVE_PHASE + 1u || !*factored)
        return false;
    ldl_solve(L, b, n);
    *factored = false;
    return true;
}

/* The rotation of the sensor frame into the world at the period's middle angle (from phi_prev, the previous
 * sample's link-a angle, to phi). */
static inline void mid_rotation(float phi_prev, float phi, float *sp, float *cp)
{
    rc_sincosf(phi_prev + 0.5f * rc_wrap_pi(phi - phi_prev), sp, cp);
}

/* A world-frame specific force w over one period into F (trapezoid) and D. */
static inline void integrate_world(const float w[2], float dt, float F[2], float D[2])
{
    for (int i = 0; i < 2; i++) {
        const float Fn = F[i] + w[i] * dt;
        D[i] += 0.5f * (F[i] + Fn) * dt;
        F[i] = Fn;
    }
}

/* One period of the accelerometer: its mean specific force into the world at the period's middle angle, then its
 * velocity F and position D since the reference. */
static inline void integrate_acc(float *phi_prev, float phi, const float acc[2], float dt, float F[2], float D[2],
                                 float *t)
{
    float sp, cp;
    mid_rotation(*phi_prev, phi, &sp, &cp);
    const float w[2] = {acc[0] * sp + acc[1] * cp, -acc[0] * cp + acc[1] * sp};
    integrate_world(w, dt, F, D);
    *t += dt;
    *phi_prev = phi;
}

void rc_flight_acc_sample(rc_flight_t *f, const rc_joint_t *raw, float phi_a, const float acc[2], float t_sample,
                          bool sensor_at_tip, float dt)
{
    float s1, c1, s12, c12;
    rc_sincosf(raw->th1, &s1, &c1);
    rc_sincosf(raw->th1 + raw->th2, &s12, &c12);
    const float kx = sensor_at_tip ? f->l1 * s1 + f->l2 * s12 : 0.0f;
    const float ky = sensor_at_tip ? -(f->l1 * c1 + f->l2 * c12) : 0.0f;
    if (!f->acc_ref || t_sample <= 0.0f) {
        /* the reference: the last sample taken while the gripper still held (the release tick's own, or a later
         * one as old as the samples are). The prior of a and b: the model's CoM and its velocity then */
        const float w12 = raw->dth1 + raw->dth2;
        float kvx = sensor_at_tip ? f->l1 * c1 * raw->dth1 + f->l2 * c12 * w12 : 0.0f;
        float kvy = sensor_at_tip ? f->l1 * s1 * raw->dth1 + f->l2 * s12 * w12 : 0.0f;
        float kx0 = kx, ky0 = ky, du1 = 0.0f, du2 = 0.0f;
        if (sensor_at_tip && f->acc_carry) {
            /* the sensor's state from the take-off (the rows' u is then u less the lengths' error) */
            kx0 = f->acc_s[0] - f->acc_v[0] * t_sample;
            ky0 = f->acc_s[1] - f->acc_v[1] * t_sample;
            kvx = f->acc_v[0];
            kvy = f->acc_v[1];
            du1 = f->acc_dl[0];
            du2 = f->acc_dl[1];
        }
        f->acc_p[0] = f->u1 - du1;
        f->acc_p[1] = f->u2 - du2;
        f->acc_p[2] = f->u1 * s1 + f->u2 * s12 - kx0;
        f->acc_p[3] = -(f->u1 * c1 + f->u2 * c12) - ky0;
        f->acc_p[4] = f->u1 * c1 * raw->dth1 + f->u2 * c12 * w12 - kvx;
        f->acc_p[5] = f->u1 * s1 * raw->dth1 + f->u2 * s12 * w12 - kvy;
        for (int i = 0; i < 6; i++) {
            const float sd = i < 2 ? ACC_U_SD * f->acc_p[i] : ACC_AB_SD;
            f->acc_w[i] = (ACC_ROW_SD * ACC_ROW_SD) / (sd * sd);
        }
        for (int i = 0; i < 21; i++) f->accN[i] = 0.0f;
        for (int i = 0; i < 6; i++) f->accr[i] = 0.0f;
        f->accF[0] = f->accF[1] = f->accD[0] = f->accD[1] = 0.0f;
        f->acc_t = 0.0f;
        f->acc_t0 = t_sample;
        f->acc_phi = phi_a;
        f->acc_n = 0u;
        f->acc_ref = true;
        f->acc_factored = false;
        return;
    }
    integrate_acc(&f->acc_phi, phi_a, acc, dt, f->accF, f->accD, &f->acc_t);
    /* the two rows of this sample, t after the release (tr after the reference) */
    const float tr = f->acc_t, t = tr + f->acc_t0;
    const float rx[6] = {-s1, -s12, 1.0f, 0.0f, t, 0.0f}, ry[6] = {c1, c12, 0.0f, 1.0f, 0.0f, t};
    const float yx = f->accD[0] - kx, yy = f->accD[1] - 0.5f * f->g * (tr * tr - t * t) - ky;
    int k = 0;
    for (int i = 0; i < 6; i++) {
        for (int j = 0; j <= i; j++)
            f->accN[k++] += rx[i] * rx[j] + ry[i] * ry[j];
        f->accr[i] += rx[i] * yx + ry[i] * yy;
    }
    f->acc_n++;
    if (f->acc_n < ACC_MIN_TICKS)
        return;
    if (!split_solve(f->acc_n, 6, f->accN, f->accr, f->acc_w, f->acc_p, f->accL, f->accb, &f->acc_factored))
        return;
    const float *b = f->accb;   /* solved: the fit flies */
    if (!(fabsf(b[0] / f->acc_p[0] - 1.0f) < ACC_RANGE && fabsf(b[1] / f->acc_p[1] - 1.0f) < ACC_RANGE))
        return;
    f->u1 = b[0];
    f->u2 = b[1];
    f->com_scale = b[0] / f->acc_p[0];
    f->acc_fitted = true;
    f->acc_sensor_tip = sensor_at_tip;
    for (int i = 0; i < 4; i++)
        f->acc_c[i] = b[2 + i];
    apply_com(f);
}

void rc_flight_acc_carry(rc_flight_t *f, const float s[2], const float v[2], const float dl[2])
{
    for (int i = 0; i < 2; i++) {
        f->acc_s[i] = s[i];
        f->acc_v[i] = v[i];
        f->acc_dl[i] = dl[i];
    }
    f->acc_carry = true;
}

/* ---- the sensor's own motion in the take-off from gripper b ----
 * Still hanging, the far end's position is kinematic, s(t) - bar = (l1 + dl1) e1 + (l2 + dl2) e12; the specific
 * force integrated twice from a reference gives D(t) = s(t) - s(ref) - s'(ref) tau + g tau^2 / 2, so
 *   D(t) - g tau^2 / 2 - (l1 e1 + l2 e12) = dl1 e1 + dl2 e12 - (s(ref) - bar) - s'(ref) tau:
 * the flight's rows with -dl in place of u, angles only. The lengths (0.2 % off: 16 mm/s at the far end's
 * speed) and the far end's velocity at the reference come out; carried across the release, they are what the
 * flight's fit needs to read the CoM off its a, b. */
#define HANG_DL_SD 0.002f   /* the prior's spread of the lengths, relative (robot.json's tolerance) */
#define HANG_MIN 100u       /* samples before the first solve */
#define HANG_GAIN_SD 5e-4f  /* the prior's spread of the calibration's gain error along link a: the first bar's
                             * calibration's is 0.048 % (SD over the 50 realistic traverses); a prior twice as wide
                             * followed the noise more (7/7 on 46 of those 50 where this gave 48 and 45) */
void rc_acc_hang_start(rc_acc_hang_t *h, const rc_model_t *m, const rc_joint_t *raw, float phi_a, float c)
{
    float s1, c1, s12, c12;
    rc_sincosf(raw->th1, &s1, &c1);
    rc_sincosf(raw->th1 + raw->th2, &s12, &c12);
    const float w12 = raw->dth1 + raw->dth2;
    h->l1 = m->l1;
    h->l2 = m->l2;
    h->g = m->g;
    h->c = c;
    h->p[0] = 0.0f;
    h->p[1] = 0.0f;
    h->p[2] = -(m->l1 * s1 + m->l2 * s12);
    h->p[3] = m->l1 * c1 + m->l2 * c12;
    h->p[4] = -(m->l1 * c1 * raw->dth1 + m->l2 * c12 * w12);
    h->p[5] = -(m->l1 * s1 * raw->dth1 + m->l2 * s12 * w12);
    h->p[6] = 0.0f;
    for (int i = 0; i < 7; i++) {
        const float sd = i == 0 ? HANG_DL_SD * m->l1
                                : (i == 1 ? HANG_DL_SD * m->l2 : (i < 6 ? ACC_AB_SD : HANG_GAIN_SD));
        h->w[i] = (ACC_ROW_SD * ACC_ROW_SD) / (sd * sd);
        h->r[i] = 0.0f;
    }
    for (int i = 0; i < 28; i++) h->N[i] = 0.0f;
    for (int i = 0; i < 2; i++)
        h->F[i] = h->D[i] = h->Fe[i] = h->De[i] = 0.0f;
    h->t = 0.0f;
    h->phi = phi_a;
    h->n = 0u;
    h->on = true;
    h->solved = false;
    h->factored = false;
}

void rc_acc_hang_sample(rc_acc_hang_t *h, const rc_joint_t *raw, float phi_a, const float acc[2], float dt)
{
    if (!h->on)
        return;
    {   /* the reading along link a less its centroid, integrated as the whole reading is (integrate_acc): the
         * gain error's regressor */
        float sp, cp;
        mid_rotation(h->phi, phi_a, &sp, &cp);
        const float e = acc[0] - h->c, w[2] = {e * sp, -e * cp};
        integrate_world(w, dt, h->Fe, h->De);
    }
    integrate_acc(&h->phi, phi_a, acc, dt, h->F, h->D, &h->t);
    float s1, c1, s12, c12;
    rc_sincosf(raw->th1, &s1, &c1);
    rc_sincosf(raw->th1 + raw->th2, &s12, &c12);
    const float tau = h->t;
    /* true D = D + eps De: with the unknown -eps, the regressor is De */
    const float rx[7] = {-s1, -s12, 1.0f, 0.0f, tau, 0.0f, h->De[0]};
    const float ry[7] = {c1, c12, 0.0f, 1.0f, 0.0f, tau, h->De[1]};
    const float yx = h->D[0] - (h->l1 * s1 + h->l2 * s12);
    const float yy = h->D[1] - 0.5f * h->g * tau * tau + (h->l1 * c1 + h->l2 * c12);
    int k = 0;
    for (int i = 0; i < 7; i++) {
        for (int j = 0; j <= i; j++)
            h->N[k++] += rx[i] * rx[j] + ry[i] * ry[j];
        h->r[i] += rx[i] * yx + ry[i] * yy;
    }
    h->n++;
    if (h->n < HANG_MIN)
        return;
    if (!split_solve(h->n, 7, h->N, h->r, h->w, h->p, h->L, h->b, &h->factored))
        return;
    if (!(fabsf(h->b[0]) < 5.0f * HANG_DL_SD * h->l1 && fabsf(h->b[1]) < 5.0f * HANG_DL_SD * h->l2
          && fabsf(h->b[6]) < 5.0f * HANG_GAIN_SD))
        return;   /* lengths a percent off, or a calibration half a percent: not this robot, or not a clean take-off */
    for (int i = 0; i < 7; i++)
        h->x[i] = h->b[i];
    h->solved = true;
}

bool rc_acc_hang_state(const rc_acc_hang_t *h, float s[2], float v[2], float dl[2])
{
    if (!h->on || !h->solved)
        return false;
    const float tau = h->t, e = -h->x[6];
    /* s(t) = s(ref) + s'(ref) tau + D - g tau^2 / 2, s'(t) = s'(ref) + F - g tau (relative to the bar), D and F
     * with the calibration's error taken out */
    s[0] = -h->x[2] - h->x[4] * tau + h->D[0] + e * h->De[0];
    s[1] = -h->x[3] - h->x[5] * tau + h->D[1] + e * h->De[1] - 0.5f * h->g * tau * tau;
    v[0] = -h->x[4] + h->F[0] + e * h->Fe[0];
    v[1] = -h->x[5] + h->F[1] + e * h->Fe[1] - h->g * tau;
    dl[0] = -h->x[0];
    dl[1] = -h->x[1];
    return true;
}

bool rc_acc_hang_gain_err(const rc_acc_hang_t *h, float *eps)
{
    if (!h->on || !h->solved)
        return false;
    *eps = -h->x[6];
    return true;
}

void rc_flight_solve_tick(rc_flight_t *f, const rc_model_t *m, const rc_table_t *tab, const rc_joint_t *s,
                          float t)
{
    /* H is conserved in flight: average its measurements against sensor noise (until the fit takes over) */
    f->nH++;
    if (!f->fitted)
        f->H += (rc_fly_momentum(&f->k, s) - f->H) / (float)f->nH;
    if (f->nH % 16u == 0u) {
        /* The release rates fix the parabola but were estimated once; H, averaged over the flight so far,
         * measures one combination of them, H = J11 theta1' + J12 theta2' at release. Fuse the two by their
         * variances: each rate's from the estimator (rate_var), H's from the fit (or, before it, the averaged
         * rates') plus the model's share (a model H_MODEL_REL off makes H wander by about that much as the
         * shoulder moves). Clean sensors keep their rates; noisy ones move onto H. Then recompute the CoM
         * velocity. */
        const float c = rc_cosf(f->rel.th2);
        const float a1 = f->k.c1 * (f->k.c2 + f->k.c3 * c), a2 = f->k.c1 * (f->k.c4 + f->k.c5 * c);
        /* H's own variance: the fit's (its rows' noise through the normal equations), or, averaged from the
         * estimate's rates before the fit, the rates' (their errors are correlated over many ticks: no credit
         * for the average); plus the model's share */
        /* the release rates' H with the same coefficients as the measured H (the fit's, once it has them: H is
         * a small difference of large terms, and the model's coefficients put it 40-80 % apart from the fit's
         * on the long leaps' fast shoulder) */
        const float H_rel = a1 * f->rel.dth1 + a2 * f->rel.dth2;
        const float sh = H_MODEL_REL * H_rel;
        /* each rate moves by its own variance's share (link 1's, from the gyro, is usually the less certain) */
        const float v1 = f->rate_var[0], v2 = f->rate_var[1], vr = a1 * a1 * v1 + a2 * a2 * v2;
        const float vH = sh * sh + (f->fitted ? f->H_var : vr);
        const float k = (f->H - H_rel) / (vr + vH + 1e-12f);
        rc_joint_t r = f->rel;
        r.dth1 += k * a1 * v1;
        r.dth2 += k * a2 * v2;
        f->relf = r;
        if (f->acc_fitted) {
            apply_com(f);   /* the accelerometer's u1, u2 */
        } else {
            const rc_vec2_t v = rc_model_com_vel(m, &r);
            f->vx0m = v.x;
            f->vy0m = v.y;
            f->vx0 = f->com_scale * v.x;
            f->vy0 = f->com_scale * v.y;
        }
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
    if (!eliminate3(A))
        return;
    float x[3];
    back3(A, x);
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
    if (dT != 0.0f)
        x[0] = dT;   /* onto the grid whatever the rest's limit (half a tick at most) */
    float Tn = p0[0] + x[0], dfn = p0[1] + x[1], bpn = p0[2] + x[2];
    if (Tn < t + T_FREEZE) Tn = t + T_FREEZE;
    if (dfn > DF_MAX) dfn = DF_MAX;
    if (dfn < -DF_MAX) dfn = -DF_MAX;
    if (bpn > DF_MAX) bpn = DF_MAX;
    if (bpn < -DF_MAX) bpn = -DF_MAX;
    const rc_vec2_t e = rc_flight_predict(f, m, tab, s, t, Tn, dfn, bpn);
    const float miss = sqrtf(e.x * e.x + e.y * e.y);
    /* the step onto the grid is taken even if the miss it predicts is a little larger: T is fixed now */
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
        /* no progress on this Jacobian: start again from the present state, undamped (a damping left at its
         * ceiling froze the correction for the rest of the flight while the predicted miss grew to 59 mm) */
        f->stage = 0;
        if (f->lam >= 1e5f && f->pred_miss > SCAN_TRIGGER && f->scans < SCANS_MAX && f->T - t > 0.15f) {
            f->scans++; /* stalled short of the bar: look around once more, coarsely */
            f->scan_base[0] = f->df;
            f->scan_base[1] = f->bp;
            f->stage = -RC_FLIGHT_SCAN;
        }
        f->lam = 1e-3f;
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
    (void)m;
    float xc, yc;
    com_at(f, t, &xc, &yc);
    float s1, c1, s12, c12;
    rc_sincosf(s->th1, &s1, &c1);
    rc_sincosf(s->th1 + s->th2, &s12, &c12);
    rc_vec2_t r = {xc + f->tip_a * s1 + f->tip_b * s12 - f->d, yc - f->tip_a * c1 - f->tip_b * c12 - f->h};
    return r;
}

/* test_flight.c: flight tracking and the in-flight correction, closed loop against the reduced-model plant.
 * Nominal plans are solved here in double (the C1 profile of the planner, the catch as a 1-D root in tf) from
 * the reachable release states of the feasibility study (shared/notes/takeoff.md), so the bar is exactly where
 * the nominal flight puts gripper 2. The releases are then perturbed (+-1 % rate, +-5 mrad) and flown. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <cmocka.h>
#include "ricochet/control.h"
#include "acrobot_sim.h"

static const double PI_D = 3.14159265358979323846;

typedef struct {
    double th1, th2, dth1, dth2;
} rel_t;

/* ---- a double-precision nominal flight (independent of flight.c) ---- */
typedef struct {
    double m1, m2, l1, l2, lc1, lc2, I1, I2, g, M, P, Q, a, b;
} rob_t;

static rob_t rob_a(void)
{
    acrobot_sim_t s;
    sim_init(&s);
    const sim_params_t *p = &s.par[0];
    rob_t r = {p->m1, p->m2, p->l1, p->l2, p->lc1, p->lc2, p->I1, p->I2, p->g, 0, 0, 0, 0, 0};
    r.M = r.m1 + r.m2;
    r.P = r.m1 * r.lc1 + r.m2 * r.l1;
    r.Q = r.m2 * r.lc2;
    r.a = r.l1 - r.P / r.M;
    r.b = r.l2 - r.Q / r.M;
    return r;
}

static void j_coef(const rob_t *r, double th2, double *j11, double *j12)
{
    const double mu = r->m1 * r->m2 / r->M, a = r->l1 - r->lc1, c = r->lc2;
    *j11 = mu * (a * a + c * c + 2 * a * c * cos(th2)) + r->I1 + r->I2;
    *j12 = mu * (c * c + a * c * cos(th2)) + r->I2;
}

static void c1_profile(const rel_t *R, double th2f, double tf, double t, double *v, double *dv)
{
    const double s = t / tf, q = 1 - s;
    *v = R->th2 + (th2f - R->th2) * 0.5 * (1 - cos(PI_D * s)) + R->dth2 * tf * s * q * q;
    *dv = (th2f - R->th2) * 0.5 * PI_D / tf * sin(PI_D * s) + R->dth2 * (q * q - 2 * s * q);
}

/* Tip of gripper 2 at the end of a nominal flight (ideal tracking of the C1 profile, (6) integrated). */
static void nominal_tip(const rob_t *r, const rel_t *R, double tf, double th2f, double *x, double *y)
{
    const double M = r->M;
    const double t12 = R->th1 + R->th2, w12 = R->dth1 + R->dth2;
    const double x0 = (r->P * sin(R->th1) + r->Q * sin(t12)) / M, y0 = -(r->P * cos(R->th1) + r->Q * cos(t12)) / M;
    const double vx = (r->P * cos(R->th1) * R->dth1 + r->Q * cos(t12) * w12) / M;
    const double vy = (r->P * sin(R->th1) * R->dth1 + r->Q * sin(t12) * w12) / M;
    double j11, j12;
    j_coef(r, R->th2, &j11, &j12);
    const double H = j11 * R->dth1 + j12 * R->dth2;
    const int n = 400; /* Simpson */
    double acc = 0;
    for (int i = 0; i <= n; i++) {
        double v, dv;
        c1_profile(R, th2f, tf, tf * i / n, &v, &dv);
        j_coef(r, v, &j11, &j12);
        acc += (H - j12 * dv) / j11 * ((i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2));
    }
    const double th1 = R->th1 + acc * tf / (3.0 * n);
    *x = x0 + vx * tf + r->a * sin(th1) + r->b * sin(th1 + th2f);
    *y = y0 + vy * tf - 0.5 * r->g * tf * tf - r->a * cos(th1) - r->b * cos(th1 + th2f);
}

/* The (tf, theta2f) whose nominal flight ends nearest (d, h), |theta2f| >= th2f_min; the bar is then put
 * exactly at that tip. */
static void nominal_solve(const rob_t *r, const rel_t *R, double d, double h, double tf_guess, double th2f_min,
                          double *tf, double *th2f, double *bx, double *by)
{
    double best = 1e9, t0 = 0.6 * tf_guess, t1 = 1.4 * tf_guess, a0 = -2.7, a1 = 2.7;
    double bt = tf_guess, ba = th2f_min;
    for (int pass = 0; pass < 3; pass++) {
        for (int i = 0; i <= 40; i++)
            for (int k = 0; k <= 40; k++) {
                const double t = t0 + (t1 - t0) * i / 40, a = a0 + (a1 - a0) * k / 40;
                if (fabs(a) < th2f_min)
                    continue; /* keep a reach margin at the catch: a stretched arm cannot take up a short flight */
                double x, y;
                nominal_tip(r, R, t, a, &x, &y);
                const double e = hypot(x - d, y - h);
                if (e < best) { best = e; bt = t; ba = a; }
            }
        const double wt = (t1 - t0) / 10, wa = (a1 - a0) / 10;
        t0 = bt - wt; t1 = bt + wt; a0 = ba - wa; a1 = ba + wa;
        *tf = bt;
        *th2f = ba;
    }
    nominal_tip(r, R, *tf, *th2f, bx, by);
}

typedef struct {
    float y[64], dy[64];
    rc_table_t tab;
    double tf, th2f;
    rel_t R;
    double d, h;
} fplan_t;

static void make_plan(fplan_t *p, rel_t R, double d, double h, double tf_guess, double th2f_min)
{
    const rob_t r = rob_a();
    p->R = R;
    nominal_solve(&r, &R, d, h, tf_guess, th2f_min, &p->tf, &p->th2f, &p->d, &p->h);
    if (!(fabs(p->d - d) < 0.5 && fabs(p->h - h) < 0.5))
        { printf("nominal bar (%.3f, %.3f) for d = %.1f, h = %.1f, tf %.3f th2f %.3f\n", p->d, p->h, d, h, p->tf, p->th2f); fflush(stdout); }
    assert_true(fabs(p->d - d) < 0.5 && fabs(p->h - h) < 0.5); /* the study's leap, to its rounding */
    for (int i = 0; i < 64; i++) {
        double v, dv;
        c1_profile(&R, p->th2f, p->tf, p->tf * i / 63.0, &v, &dv);
        p->y[i] = (float)v;
        p->dy[i] = (float)dv;
    }
    p->tab.y = p->y;
    p->tab.dy = p->dy;
    p->tab.n = 64;
    p->tab.x0 = 0.0f;
    p->tab.x1 = (float)p->tf;
    p->tab.hold = true;
}

typedef struct {
    double min_miss;   /* closest tip-to-bar distance, m */
    double corr;       /* |correction at the catch|, rad */
    double peak_tau, peak_rate;
    double pred_miss_end;
} fly_result_t;

/* Fly plan p from release R' (perturbed) with or without the correction. */
static fly_result_t fly(const fplan_t *p, rel_t Rp, bool correct)
{
    acrobot_sim_t s;
    sim_init(&s);
    sim_add_bar(&s, p->d, p->h);
    sim_set_state(&s, Rp.th1, Rp.th2, Rp.dth1, Rp.dth2);
    rc_model_t m;
    rc_model_init(&m, false);
    rc_flight_t f;
    rc_gains_t g = {400.0f, 40.0f};
    fly_result_t res = {0, 0, 0, 0, 0};
    rc_inputs_t in;
    sim_sensors(&s, &in);
    rc_joint_t j = {in.phi_a, in.q, in.dphi_a, in.dq};
    rc_flight_start(&f, &m, &p->tab, &j, (float)p->d, (float)p->h, (float)p->tf);
    float th1u = in.phi_a;
    const int n = (int)(1.3 * p->tf / 1e-3);
    for (int i = 0; i < n; i++) {
        sim_sensors(&s, &in);
        th1u += rc_wrap_pi(in.phi_a - rc_wrap_pi(th1u)); /* unwrap the IMU angle */
        j.th1 = th1u; j.th2 = in.q; j.dth1 = in.dphi_a; j.dth2 = in.dq;
        const float t = (float)(i * 1e-3);
        if (correct)
            rc_flight_solve_tick(&f, &m, &p->tab, &j, t);
        if (getenv("FL_DEBUG") && correct && i % 10 == 0)
            printf("t=%.3f T=%.4f df=%+.4f bp=%+.4f lam=%.1e pm=%.4f upd=%u\n", (double)t, (double)f.T, (double)f.df, (double)f.bp, (double)f.lam,
                   (double)f.pred_miss, f.updates);
        float tau = rc_flight_torque(&f, &m, &p->tab, &j, t, &g);
        if (tau > 40.0f) tau = 40.0f;
        if (tau < -40.0f) tau = -40.0f;
        if (fabs((double)tau) > res.peak_tau) res.peak_tau = fabs((double)tau);
        if (fabs((double)j.dth2) > res.peak_rate) res.peak_rate = fabs((double)j.dth2);
        rc_outputs_t o = {0};
        o.tau = tau;
        sim_step(&s, &o, 1e-3, 4);
    }
    res.min_miss = s.min_miss;
    res.corr = fabs(f.df);
    res.pred_miss_end = f.pred_miss;
    return res;
}

/* Release states from the feasibility study (takeoff.md), h = 0. */
/* th2f_min: the nominal catch keeps the arm bent by at least this much, a reach margin (see docs/control.md). */
static const struct {
    double d, tf;
    rel_t R;
    double th2f_min;
} CASES[] = {
    {2.5, 0.49, {0.39, 0.22, 4.37, 2.18}, 0.75},
    {4.0, 0.70, {0.66, -0.14, 7.74, -9.29}, 0.75},
    {4.0, 0.87, {0.56, 1.27, 5.57, 2.78}, 0.75},
    {6.0, 0.89, {0.92, 0.97, 9.74, -17.54}, 1.2},
    {6.0, 1.04, {1.35, -2.00, 9.61, 4.81}, 1.2},
    {8.0, 1.25, {1.04, -2.70, 15.21, -0.31}, 0.3},
};

static void test_zero_correction_is_the_table(void **st)
{
    (void)st;
    fplan_t p;
    make_plan(&p, CASES[0].R, CASES[0].d, 0.0, CASES[0].tf, CASES[0].th2f_min);
    rc_model_t m;
    rc_model_init(&m, false);
    rc_flight_t f;
    rc_joint_t j = {(float)p.R.th1, (float)p.R.th2, (float)p.R.dth1, (float)p.R.dth2};
    rc_flight_start(&f, &m, &p.tab, &j, (float)p.d, (float)p.h, (float)p.tf);
    /* the nominal release: the reference is the table, and the catch residual at tf is ~0 */
    float a, da, dda, y, dy, ddy;
    for (int i = 0; i <= 10; i++) {
        const float t = (float)(p.tf * i / 10.0);
        rc_flight_ref(&f, &p.tab, t, &a, &da, &dda);
        rc_table_eval(&p.tab, t, &y, &dy, &ddy);
        assert_float_equal(a, y, 1e-4f);
        assert_float_equal(da, dy, 1e-3f);
    }
    const rc_vec2_t e = rc_flight_predict(&f, &m, &p.tab, &j, 0.0f, (float)p.tf, 0.0f, 0.0f);
    const double r = hypot((double)e.x, (double)e.y);
    printf("nominal predicted miss at tf: %.2e m\n", r);
    assert_true(r < 1e-3);
}

static void test_correction_across_range(void **st)
{
    (void)st;
    const double pert[][2] = {{0.01, 0.0}, {-0.01, 0.0}, {0.0, 0.005}, {0.0, -0.005}, {0.01, -0.005},
                              {-0.01, 0.005}};
    double worst = 0, worst_open = 0;
    int corrected = 0, reported = 0, total = 0;
    for (size_t c = 0; c < sizeof CASES / sizeof CASES[0]; c++) {
        fplan_t p;
        make_plan(&p, CASES[c].R, CASES[c].d, 0.0, CASES[c].tf, CASES[c].th2f_min);
        fly_result_t nom = fly(&p, p.R, true);
        printf("d=%.3f h=%+.3f tf=%.3f th2f=%+.3f  nominal: miss %.1f mm\n", p.d, p.h, p.tf, p.th2f,
               1e3 * nom.min_miss);
        assert_true(nom.min_miss < 0.005);
        for (size_t k = 0; k < sizeof pert / sizeof pert[0]; k++) {
            rel_t Rp = p.R;
            Rp.dth1 *= 1.0 + pert[k][0];
            Rp.th1 += pert[k][1];
            const fly_result_t open = fly(&p, Rp, false);
            const fly_result_t cl = fly(&p, Rp, true);
            printf("  rate %+.0f%% th1 %+.0f mrad: open loop %6.1f mm, corrected %5.1f mm (corr %.3f rad, "
                   "peak %.1f N m, %.1f rad/s, predicted %.1f mm)\n", 100 * pert[k][0], 1e3 * pert[k][1],
                   1e3 * open.min_miss, 1e3 * cl.min_miss, cl.corr, cl.peak_tau, cl.peak_rate,
                   1e3 * cl.pred_miss_end);
            total++;
            if (cl.min_miss < 0.010) {
                corrected++;
                if (cl.min_miss > worst) worst = cl.min_miss;
            } else {
                /* not corrected: the firmware must know it (it then reports the miss, never a catch) */
                assert_true(cl.pred_miss_end > 0.010);
                reported++;
            }
            if (open.min_miss > worst_open) worst_open = open.min_miss;
            assert_true(cl.peak_tau <= 40.0);
            /* faster or angled releases are always correctable; a slow one only on short leaps */
            if (pert[k][0] >= 0.0 || p.d < 5.0)
                assert_true(cl.min_miss < 0.010);
        }
    }
    printf("corrected %d of %d perturbed releases to <= %.1f mm (open loop worst %.1f mm); %d predicted misses\n",
           corrected, total, 1e3 * worst, 1e3 * worst_open, reported);
}

/* ---- the flight fits the robot it flies (flight.c: rc_flight_fit_sample) ---- */
typedef struct {
    double min_miss, scale, b, g;
    double u1, u2, x0, y0, vx0, vy0;   /* the flight's CoM offsets and release CoM state at the end */
} fit_result_t;

/* A seeded Gaussian (Box-Muller on a 64-bit LCG): the accelerometer's and the IMU angle's noise. */
static uint64_t rng_state = 1;
static double gauss(void)
{
    double u[2];
    for (int i = 0; i < 2; i++) {
        rng_state = rng_state * 6364136223846793005ull + 1442695040888963407ull;
        u[i] = ((double)(rng_state >> 11) + 0.5) / 9007199254740992.0;
    }
    return sqrt(-2.0 * log(u[0])) * cos(6.283185307179586 * u[1]);
}

/* The accelerometer's sensor model for fly_fit: none, exact, or with an MPU-6000-class part's noise (0.08 m/s^2)
 * and 2 mrad of IMU angle noise. */
enum { ACC_NONE, ACC_EXACT, ACC_NOISY };

/* Fly plan p from its nominal release on plant sp (link a holding), the firmware believing model m, with or
 * without the flight's own fit of its inertia ratios and CoM scale. */
static fit_result_t fly_fit_acc(const fplan_t *p, const sim_params_t *sp, const rc_model_t *m, bool fit,
                                float model_var, int acc)
{
    acrobot_sim_t s;
    sim_init(&s);
    s.par[0] = *sp;
    sim_add_bar(&s, p->d, p->h);
    sim_set_state(&s, p->R.th1, p->R.th2, p->R.dth1, p->R.dth2);
    rc_flight_t f;
    rc_gains_t g = {400.0f, 40.0f};
    rc_inputs_t in;
    sim_sensors(&s, &in);
    rc_joint_t j = {in.phi_a, in.q, in.dphi_a, in.dq};
    rc_flight_start(&f, m, &p->tab, &j, (float)p->d, (float)p->h, (float)p->tf);
    rc_flight_set_incr_var(&f, 0.0f);  /* exact samples: the fit's prior is only the floor, */
    rc_flight_set_rate_var(&f, 0.0f, 0.0f); /* and the release rates stay as measured */
    rc_flight_set_model_var(&f, model_var);
    float th1u = in.phi_a;
    const int n = (int)(1.3 * p->tf / 1e-3);
    for (int i = 0; i < n; i++) {
        sim_sensors(&s, &in);
        th1u += rc_wrap_pi(in.phi_a - rc_wrap_pi(th1u));
        j.th1 = th1u; j.th2 = in.q; j.dth1 = in.dphi_a; j.dth2 = in.dq;
        const float t = (float)(i * 1e-3);
        if (fit)
            rc_flight_fit_sample(&f, m, &j, 1e-3f);
        if (acc != ACC_NONE) {
            float a[2] = {in.acc_a[0], in.acc_a[1]};
            rc_joint_t ja = j;
            if (acc == ACC_NOISY) {
                a[0] += (float)(0.08 * gauss());
                a[1] += (float)(0.08 * gauss());
                ja.th1 += (float)(0.002 * gauss());
            }
            rc_flight_acc_sample(&f, &ja, ja.th1, a, t, false, 1e-3f);
        }
        rc_flight_solve_tick(&f, m, &p->tab, &j, t);
        if (getenv("FIT_DEBUG") && i % 50 == 0) {
            double tx, ty;
            sim_grip_pos(&s, 1, &tx, &ty);
            const rc_vec2_t e = rc_flight_tip_to_bar(&f, m, &j, t);
            printf("  t %.3f T %.4f df %+.4f bp %+.4f pm %.4f sc %.5f fitted %d | fw tip err (%.4f %.4f) true (%.4f %.4f)\n",
                   (double)t, (double)f.T, (double)f.df, (double)f.bp, (double)f.pred_miss, (double)f.com_scale,
                   (int)f.fitted, (double)e.x, (double)e.y, tx - p->d, ty - p->h);
        }
        float tau = rc_flight_torque(&f, m, &p->tab, &j, t, &g);
        tau = tau > 40.0f ? 40.0f : (tau < -40.0f ? -40.0f : tau);
        rc_outputs_t o = {0};
        o.tau = tau;
        sim_step(&s, &o, 1e-3, 4);
    }
    const fit_result_t r = {s.min_miss, (double)f.com_scale, (double)(f.k.c5 / f.k.c2), (double)(f.k.c4 / f.k.c2),
                            (double)f.u1, (double)f.u2, (double)f.x0, (double)f.y0, (double)f.vx0, (double)f.vy0};
    return r;
}

static fit_result_t fly_fit(const fplan_t *p, const sim_params_t *sp, const rc_model_t *m, bool fit, float model_var)
{
    return fly_fit_acc(p, sp, m, fit, model_var, ACC_NONE);
}

/* The robot of the fit tests: link a heavier and shifted, link b lighter, inertias 5-8 % off, its lengths scaled
 * by la and lb; and the firmware's model of it: the same hanging A, C, P, Q (as the identification on the bar
 * finds them) with robot.json's lengths and both masses 0.5 % high (what the hanging dynamics cannot see). */
typedef struct {
    double M, P, Q, C, A;   /* the plant's */
} off_robot_t;

static off_robot_t off_robot(double la, double lb, sim_params_t *sp, rc_model_t *m)
{
    acrobot_sim_t s0;
    sim_init(&s0);
    *sp = s0.par[0];
    const double l1m = sp->l1, l2m = sp->l2;
    sp->m1 = 1.03; sp->m2 = 0.98; sp->lc1 = 0.515; sp->lc2 = 0.49; sp->I1 = 0.09; sp->I2 = 0.078;
    sp->l1 *= la; sp->l2 *= lb;
    off_robot_t r;
    r.M = sp->m1 + sp->m2; r.P = sp->m1 * sp->lc1 + sp->m2 * sp->l1; r.Q = sp->m2 * sp->lc2;
    r.C = sp->I2 + sp->m2 * sp->lc2 * sp->lc2;
    r.A = sp->I1 + sp->m1 * sp->lc1 * sp->lc1 + sp->m2 * sp->l1 * sp->l1 + r.C;
    const double eps = 0.005, m1 = sp->m1 * (1 + eps), m2 = sp->m2 * (1 + eps);
    const double lc2 = r.Q / m2, I2 = r.C - r.Q * lc2, lc1 = (r.P - m2 * l1m) / m1;
    const double I1 = r.A - r.C - m1 * lc1 * lc1 - m2 * l1m * l1m;
    rc_model_make(m, (float)m1, (float)m2, (float)l1m, (float)l2m, (float)lc1, (float)lc2, (float)I1, (float)I2,
                  (float)sp->g);
    return r;
}

/* A robot that is not the model: link a heavier and shifted, link b lighter, the inertias 5-8 % off. The
 * firmware's model has this robot's hanging parameters exactly (A, C, P, Q, as the identification on the bar
 * finds them) but a total mass 0.5 % high (the hanging dynamics cannot see it): its CoM sits 0.5 % too close to
 * gripper 1 and, over a long flight, the catch can miss by centimetres. The flight's fit finds the inertia
 * ratios of its rotation to 0.2 % and the CoM's scale to 0.1 %, and every catch comes within 10 mm. */
static void test_flight_fits_the_robot_it_flies(void **st)
{
    (void)st;
    sim_params_t sp;
    rc_model_t m;
    const off_robot_t r = off_robot(1.0, 1.0, &sp, &m);
    const double M = r.M, P = r.P, Q = r.Q, C = r.C, A = r.A, eps = 0.005;
    /* the plant's own flight ratios (flight.c's b' = c5 / c2, g' = c4 / c2 from the parallel axes) */
    const double alpha = A - (P * P + Q * Q) / M, beta = Q * (sp.l1 - P / M), gamma = C - Q * Q / M;
    const double b_true = beta / alpha, g_true = gamma / alpha;
    const size_t cases[] = {3, 4, 5};
    int missed_without = 0;
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        fplan_t p;
        make_plan(&p, CASES[cases[c]].R, CASES[cases[c]].d, 0.0, CASES[cases[c]].tf, CASES[cases[c]].th2f_min);
        /* the hanging model exact (variance 0), as the fit's premise; and known only to 0.2 %, as an
         * identification leaves it: the CoM scale from it is then about 0.6 % uncertain (alpha is a quarter of
         * A), twice the weighed mass's spread, so the mass mostly stays as weighed (a fifth of the way) */
        const fit_result_t off = fly_fit(&p, &sp, &m, false, 0.0f), on = fly_fit(&p, &sp, &m, true, 0.0f);
        const fit_result_t vague = fly_fit(&p, &sp, &m, true, 0.002f * 0.002f);
        printf("  with the hanging model known to 0.2 %%: CoM scale %.5f\n", vague.scale);
        assert_true(fabs(vague.scale - 1.0) < 0.33 * eps);
        printf("d=%.2f: model's flight b' %.4f g' %.4f, plant's %.4f %.4f, fitted %.4f %.4f; CoM scale %.5f "
               "(true %.5f); miss %.1f mm without the fit, %.1f mm with it\n", p.d, (double)(m.c5 / m.c2),
               (double)(m.c4 / m.c2), b_true, g_true, on.b, on.g, on.scale, 1 + eps, 1e3 * off.min_miss,
               1e3 * on.min_miss);
        assert_true(fabs(on.b / b_true - 1) < 0.002 && fabs(on.g / g_true - 1) < 0.002);
        assert_true(fabs(on.scale - (1 + eps)) < 0.001);
        assert_true(on.min_miss < 0.010);
        missed_without += off.min_miss > 0.010;
    }
    assert_true(missed_without >= 1); /* the case is one the model alone does not catch */
}

/* The same robot with the IMU's accelerometer at gripper a: in free flight it reads the rotation of the gripper
 * about the CoM, and the flight's fit of it (rc_flight_acc_sample) gives the CoM's offsets u1 = P/M, u2 = Q/M
 * that the 0.5 % mass error puts off, and the CoM's position and velocity at the release. Measured: u within
 * 0.09 % (exact samples) and 0.04 % (with 0.08 m/s^2 of accelerometer noise and 2 mrad of IMU angle noise); the
 * release CoM within 0.4 mm and 0.4 mm/s exact, 2.1 mm and 10.4 mm/s noisy; catches within 7.5 mm where the
 * hanging model known to 0.2 % misses by 21-24 mm. Asserted with margin: 0.15 %, 1 / 3 mm, 1 / 15 mm/s, 10 mm. */
static void test_accelerometer_finds_the_com(void **st)
{
    (void)st;
    sim_params_t sp;
    rc_model_t m;
    const off_robot_t pl = off_robot(1.0, 1.0, &sp, &m);
    const double M = pl.M, P = pl.P, Q = pl.Q;
    const size_t cases[] = {3, 4, 5};
    int missed_without = 0;
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        fplan_t p;
        make_plan(&p, CASES[cases[c]].R, CASES[cases[c]].d, 0.0, CASES[cases[c]].tf, CASES[cases[c]].th2f_min);
        const rel_t R = p.R;
        /* the plant's CoM at the release, relative to the bar, and its velocity */
        const double x0 = (P * sin(R.th1) + Q * sin(R.th1 + R.th2)) / M, y0 = -(P * cos(R.th1) + Q * cos(R.th1 + R.th2)) / M;
        const double vx0 = (P * cos(R.th1) * R.dth1 + Q * cos(R.th1 + R.th2) * (R.dth1 + R.dth2)) / M;
        const double vy0 = (P * sin(R.th1) * R.dth1 + Q * sin(R.th1 + R.th2) * (R.dth1 + R.dth2)) / M;
        /* the hanging model known to 0.2 %, as an identification leaves it: the rotation's ratios alone then
         * leave the mass mostly as weighed (test_flight_fits_the_robot_it_flies) */
        const float mv = 0.002f * 0.002f;
        const fit_result_t off = fly_fit_acc(&p, &sp, &m, true, mv, ACC_NONE);
        const fit_result_t on = fly_fit_acc(&p, &sp, &m, true, mv, ACC_EXACT);
        rng_state = 1 + c;
        const fit_result_t noisy = fly_fit_acc(&p, &sp, &m, true, mv, ACC_NOISY);
        const fit_result_t *r[2] = {&on, &noisy};
        const double u_tol[2] = {1.5e-3, 1.5e-3}, x_tol[2] = {1e-3, 3e-3}, v_tol[2] = {1e-3, 1.5e-2};
        for (int k = 0; k < 2; k++) {
            printf("d=%.2f %s: u1 %.5f u2 %.5f (plant %.5f %.5f, model %.5f %.5f); release CoM off by (%.2f, %.2f) mm, "
                   "(%.2f, %.2f) mm/s; miss %.1f mm (%.1f mm without the accelerometer)\n", p.d,
                   k ? "noisy" : "exact", r[k]->u1, r[k]->u2, P / M, Q / M, (double)(m.P / m.M), (double)(m.Q / m.M),
                   1e3 * (r[k]->x0 - x0), 1e3 * (r[k]->y0 - y0), 1e3 * (r[k]->vx0 - vx0), 1e3 * (r[k]->vy0 - vy0),
                   1e3 * r[k]->min_miss, 1e3 * off.min_miss);
            assert_true(fabs(r[k]->u1 / (P / M) - 1) < u_tol[k] && fabs(r[k]->u2 / (Q / M) - 1) < u_tol[k]);
            assert_true(fabs(r[k]->x0 - x0) < x_tol[k] && fabs(r[k]->y0 - y0) < x_tol[k]);
            assert_true(fabs(r[k]->vx0 - vx0) < v_tol[k] && fabs(r[k]->vy0 - vy0) < v_tol[k]);
            assert_true(r[k]->min_miss < 0.010);
        }
        missed_without += off.min_miss > 0.010;
    }
    assert_true(missed_without >= 1);
}

/* A leap from gripper b: the IMU's accelerometer (at gripper a) is then the free end, and it moves at the release,
 * so the flight's fit alone leaves its a, b with the sensor's own unknown position and velocity. The take-off's
 * fit (rc_acc_hang_t) follows the sensor while it still hangs, s(t) = bar + l1 e1 + l2 e12, from its first sample
 * (angles only: the lengths' errors and the free end's velocity), and carries its state across the release
 * (rc_flight_acc_carry). The plant (sim frame 1: hanging from gripper b) is test_accelerometer_finds_the_com's
 * robot with its links 0.2 % long and short; the belief has its A, C, P, Q (with the model's lengths) and a mass
 * 0.5 % high. Flown from 0.4 s of hanging (the free swing that arrives at the plan's release) with exact samples:
 * the release CoM velocity within a few mm/s and the catch within 10 mm; without the take-off's fit (the rates
 * for the release velocity, what the firmware did before) the lengths' error alone is 10-20 mm/s. */
typedef struct {
    double min_miss, dx, dy, dvx, dvy;
    float eps;      /* the calibration's gain error along link a the take-off measured */
} gripb_result_t;

/* The first bar's calibration leaves a gain error eps along link a about its centroid c:
 * calibrated = c + (true - c) / (1 + eps). */
static const float ACC_C = -7.0f;
static void miscalibrate(float a[2], float eps)
{
    a[0] = ACC_C + (a[0] - ACC_C) / (1.0f + eps);
}

static gripb_result_t fly_from_b(const fplan_t *p, const sim_params_t *sp, const rc_model_t *m, bool carry, bool noisy,
                                 float eps, bool use_eps)
{
    acrobot_sim_t s;
    sim_init(&s);
    s.par[1] = *sp;   /* frame 1: hanging from gripper b, the sensor (gripper a) the free end */
    const sim_params_t sw = {sp->m2, sp->m1, sp->l2, sp->l1, sp->l2 - sp->lc2, sp->l1 - sp->lc1, sp->I2, sp->I1, sp->g};
    s.par[0] = sw;
    s.frame = 1;
    s.grip_cmd[0] = false;
    s.grip_cmd[1] = true;
    sim_add_bar(&s, p->d, p->h);
    /* the take-off: the free swing that arrives at the release, integrated back 0.4 s and flown forward */
    const int n_to = 1000;
    rc_outputs_t hold = {0};
    hold.grip_close[1] = true;
    sim_set_state(&s, p->R.th1, p->R.th2, p->R.dth1, p->R.dth2);
    sim_step(&s, &hold, -1e-3 * n_to, 8 * n_to);
    s.t = -1e-3 * n_to;
    s.have_acc = false;
    rc_acc_hang_t hg;
    hg.on = false;
    rc_inputs_t in;
    rc_joint_t j;
    for (int i = 0; i <= n_to; i++) {
        sim_sensors(&s, &in);
        j.th1 = in.phi_a + in.q + (float)PI_D; j.th2 = -in.q; j.dth1 = in.dphi_a + in.dq; j.dth2 = -in.dq;
        float a[2] = {in.acc_a[0], in.acc_a[1]};
        rc_joint_t ja = j;
        float pa = in.phi_a;
        if (noisy) {
            a[0] += (float)(0.08 * gauss());
            a[1] += (float)(0.08 * gauss());
            const float e = (float)(0.002 * gauss());
            ja.th1 += e;
            pa += e;
        }
        miscalibrate(a, eps);
        if (i == 0)
            rc_acc_hang_start(&hg, m, &ja, pa, ACC_C);
        else
            rc_acc_hang_sample(&hg, &ja, pa, a, 1e-3f);
        if (i < n_to)
            sim_step(&s, &hold, 1e-3, 4);
    }
    /* the plant's CoM at the release (relative to the bar) and its velocity */
    const double M = sp->m1 + sp->m2, P = sp->m1 * sp->lc1 + sp->m2 * sp->l1, Q = sp->m2 * sp->lc2;
    const double t12 = s.th1 + s.th2, w12 = s.dth1 + s.dth2;
    const double x0 = (P * sin(s.th1) + Q * sin(t12)) / M, y0 = -(P * cos(s.th1) + Q * cos(t12)) / M;
    const double vx0 = (P * cos(s.th1) * s.dth1 + Q * cos(t12) * w12) / M;
    const double vy0 = (P * sin(s.th1) * s.dth1 + Q * sin(t12) * w12) / M;
    rc_flight_t f;
    const rc_gains_t g = {400.0f, 40.0f};
    rc_flight_start(&f, m, &p->tab, &j, (float)p->d, (float)p->h, (float)p->tf);
    rc_flight_set_incr_var(&f, 0.0f);
    rc_flight_set_rate_var(&f, 0.0f, 0.0f);
    rc_flight_set_model_var(&f, 0.002f * 0.002f);
    float sv[3][2], fit_eps = 0.0f;
    if (carry && rc_acc_hang_state(&hg, sv[0], sv[1], sv[2]))
        rc_flight_acc_carry(&f, sv[0], sv[1], sv[2]);
    if (carry && use_eps)
        (void)rc_acc_hang_gain_err(&hg, &fit_eps);   /* the firmware's calibration from here on (phase.c) */
    float th1u = j.th1;
    const int n = (int)(1.3 * p->tf / 1e-3);
    for (int i = 0; i < n; i++) {
        sim_sensors(&s, &in);
        j.th1 = in.phi_a + in.q + (float)PI_D; j.th2 = -in.q; j.dth1 = in.dphi_a + in.dq; j.dth2 = -in.dq;
        th1u += rc_wrap_pi(j.th1 - th1u);
        j.th1 = th1u;
        const float t = (float)(i * 1e-3);
        float a[2] = {in.acc_a[0], in.acc_a[1]};
        rc_joint_t ja = j;
        float pa = in.phi_a;
        if (noisy) {
            a[0] += (float)(0.08 * gauss());
            a[1] += (float)(0.08 * gauss());
            const float e = (float)(0.002 * gauss());
            ja.th1 += e;
            pa += e;
        }
        miscalibrate(a, eps);
        a[0] += fit_eps * (a[0] - ACC_C);
        rc_flight_fit_sample(&f, m, &j, 1e-3f);
        rc_flight_acc_sample(&f, &ja, pa, a, t, true, 1e-3f);
        rc_flight_solve_tick(&f, m, &p->tab, &j, t);
        float tau = rc_flight_torque(&f, m, &p->tab, &j, t, &g);
        tau = tau > 40.0f ? 40.0f : (tau < -40.0f ? -40.0f : tau);
        rc_outputs_t o = {0};
        o.tau = -tau;   /* hal.h: the model frame's torque, holding b, is minus the port's */
        sim_step(&s, &o, 1e-3, 4);
    }
    const gripb_result_t r = {s.min_miss, (double)f.x0 - x0, (double)f.y0 - y0, (double)f.vx0 - vx0,
                              (double)f.vy0 - vy0, fit_eps};
    return r;
}

static void test_accelerometer_from_gripper_b(void **st)
{
    (void)st;
    /* the belief: the model's lengths, the plant's A, C, P, Q, both masses 0.5 % high */
    sim_params_t sp;
    rc_model_t m;
    (void)off_robot(1.002, 0.998, &sp, &m);
    const size_t cases[] = {1, 3, 4, 5};
    int missed_without = 0;
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        fplan_t p;
        make_plan(&p, CASES[cases[c]].R, CASES[cases[c]].d, 0.0, CASES[cases[c]].tf, CASES[cases[c]].th2f_min);
        const gripb_result_t on = fly_from_b(&p, &sp, &m, true, false, 0.0f, true);
        const gripb_result_t off = fly_from_b(&p, &sp, &m, false, false, 0.0f, true);
        rng_state = 11 + c;
        const gripb_result_t noisy = fly_from_b(&p, &sp, &m, true, true, 0.0f, true);
        /* the first bar's calibration 0.1 % off along link a (twice its SD over the realistic plants) */
        const gripb_result_t cal0 = fly_from_b(&p, &sp, &m, true, false, 1e-3f, true);
        const gripb_result_t cal0_kept = fly_from_b(&p, &sp, &m, true, false, 1e-3f, false);
        rng_state = 11 + c;
        const gripb_result_t cal = fly_from_b(&p, &sp, &m, true, true, 1e-3f, true);
        printf("  the calibration's gain along link a 0.1 %% off: measured %.3f %% exact, %.3f %% noisy; release CoM "
               "off by (%.2f, %.2f) mm/s exact ((%.2f, %.2f) mm/s with the calibration kept), (%.2f, %.2f) mm/s "
               "noisy; miss %.1f, %.1f mm\n", 100.0 * (double)cal0.eps, 100.0 * (double)cal.eps, 1e3 * cal0.dvx,
               1e3 * cal0.dvy, 1e3 * cal0_kept.dvx, 1e3 * cal0_kept.dvy, 1e3 * cal.dvx, 1e3 * cal.dvy,
               1e3 * cal0.min_miss, 1e3 * cal.min_miss);
        assert_true(fabsf(cal0.eps - 1e-3f) < 4e-4f && cal.eps > 0.0f);
        assert_true(hypot(cal0.dvx, cal0.dvy) < hypot(cal0_kept.dvx, cal0_kept.dvy));
        assert_true(fabs(cal.dvx) < 1.5e-2 && fabs(cal.dvy) < 1.5e-2 && cal.min_miss < 0.010);
        printf("d=%.2f from gripper b: release CoM off by (%.2f, %.2f) mm, (%.2f, %.2f) mm/s, miss %.1f mm; without "
               "the take-off's fit (%.2f, %.2f) mm, (%.2f, %.2f) mm/s, miss %.1f mm\n", p.d, 1e3 * on.dx, 1e3 * on.dy,
               1e3 * on.dvx, 1e3 * on.dvy, 1e3 * on.min_miss, 1e3 * off.dx, 1e3 * off.dy, 1e3 * off.dvx,
               1e3 * off.dvy, 1e3 * off.min_miss);
        printf("  noisy (0.08 m/s^2, 2 mrad): release CoM off by (%.2f, %.2f) mm, (%.2f, %.2f) mm/s, miss %.1f mm\n",
               1e3 * noisy.dx, 1e3 * noisy.dy, 1e3 * noisy.dvx, 1e3 * noisy.dvy, 1e3 * noisy.min_miss);
        assert_true(fabs(noisy.dx) < 4e-3 && fabs(noisy.dy) < 4e-3);
        assert_true(fabs(noisy.dvx) < 1.5e-2 && fabs(noisy.dvy) < 1.5e-2);
        assert_true(noisy.min_miss < 0.010);
        /* (2.5 mm, 6 mm/s: the gain's unknown, fitted on an exactly calibrated sensor, takes up a little of the
         * plant's other differences from the model: 2.2 mm, 5.2 mm/s on d = 5.91 where they were under 2, 4) */
        assert_true(fabs(on.dx) < 2.5e-3 && fabs(on.dy) < 2.5e-3);
        assert_true(fabs(on.dvx) < 6e-3 && fabs(on.dvy) < 6e-3);
        assert_true(on.min_miss < 0.010);
        missed_without += off.min_miss > 0.010;
    }
    assert_true(missed_without >= 1);
}

/* Jaws that close 15 ms after a command given on a 1 ms tick catch at 15 ms + a whole number of ticks: near the
 * catch the solve holds T on that grid and makes the tip meet the bar there (a tick is 8 mm at 8 m/s). */
static void test_catch_time_on_the_jaws_grid(void **st)
{
    (void)st;
    const float lead = 0.015f, grid = 0.001f;
    for (size_t c = 0; c < sizeof CASES / sizeof CASES[0]; c++) {
        fplan_t p;
        make_plan(&p, CASES[c].R, CASES[c].d, 0.0, CASES[c].tf, CASES[c].th2f_min);
        rel_t Rp = p.R;
        Rp.dth1 *= 1.004; /* a release a little fast: T moves off the plan's */
        acrobot_sim_t s;
        sim_init(&s);
        sim_add_bar(&s, p.d, p.h);
        sim_set_state(&s, Rp.th1, Rp.th2, Rp.dth1, Rp.dth2);
        rc_model_t m;
        rc_model_init(&m, false);
        rc_flight_t f;
        const rc_gains_t g = {400.0f, 40.0f};
        rc_inputs_t in;
        sim_sensors(&s, &in);
        rc_joint_t j = {in.phi_a, in.q, in.dphi_a, in.dq};
        rc_flight_start(&f, &m, &p.tab, &j, (float)p.d, (float)p.h, (float)p.tf);
        rc_flight_set_catch_grid(&f, grid, lead);
        float th1u = in.phi_a;
        for (int i = 0; (float)(i * 1e-3) < f.T - 0.002f; i++) {
            sim_sensors(&s, &in);
            th1u += rc_wrap_pi(in.phi_a - rc_wrap_pi(th1u));
            j.th1 = th1u; j.th2 = in.q; j.dth1 = in.dphi_a; j.dth2 = in.dq;
            const float t = (float)(i * 1e-3);
            rc_flight_solve_tick(&f, &m, &p.tab, &j, t);
            float tau = rc_flight_torque(&f, &m, &p.tab, &j, t, &g);
            rc_outputs_t o = {0};
            o.tau = tau > 40.0f ? 40.0f : (tau < -40.0f ? -40.0f : tau);
            sim_step(&s, &o, 1e-3, 4);
        }
        const double n = ((double)f.T - (double)lead) / (double)grid;
        printf("d=%.2f: catch at T = %.5f s = lead + %.4f ticks, predicted miss %.2f mm\n", p.d, (double)f.T, n,
               1e3 * (double)f.pred_miss);
        assert_true(fabs(n - round(n)) < 0.01);
        assert_true(f.pred_miss < 0.003f);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_zero_correction_is_the_table),
        cmocka_unit_test(test_correction_across_range),
        cmocka_unit_test(test_flight_fits_the_robot_it_flies),
        cmocka_unit_test(test_accelerometer_finds_the_com),
        cmocka_unit_test(test_accelerometer_from_gripper_b),
        cmocka_unit_test(test_catch_time_on_the_jaws_grid),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

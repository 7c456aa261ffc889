/* test_plant.c: fidelity of the ODE plant (sil/plant.c) against the paper's reduced model and free-flight physics.
 *  - swing: ODE vs an RK4 (1e-5 s) of eqs. (1)-(2), passive and with a torque, holding with either gripper
 *  - flight: the CoM stays on the parabola and the angular momentum about the CoM is conserved, also with a
 *    shoulder torque and after a release from a swing
 *  - catch: closes only within the tolerance and only when commanded; the hinge forms at the tip (never pulled
 *    onto the bar); the impact takes energy, never adds it; catch distance and speed as the geometry says
 *  - actuator limits; determinism.
 * Each measured figure is printed ("fidelity: ...") so docs/sil.md can quote this command's output. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "plant.h"

#define DT 1e-3

static sil_robot_t rob;

/* ---- reference: eqs. (1)-(2) for the model frame (link 1 holds the bar) ---- */
typedef struct { double m1, l1, lc1, I1, m2, lc2, I2, g; } model_t;

static model_t model_for(int grip)
{
    /* link 1 = the holding link; lc2 of the model is measured from the shoulder */
    int a = grip, b = 1 - grip;
    model_t m = { rob.m[a], rob.l[a], rob.lc[a], rob.I[a], rob.m[b], rob.l[b] - rob.lc[b], rob.I[b], rob.g };
    return m;
}

static void deriv(const model_t *m, const double x[4], double tau, double dx[4])
{
    double w1 = m->I1 + m->m1 * m->lc1 * m->lc1 + m->m2 * m->l1 * m->l1, w2 = m->I2 + m->m2 * m->lc2 * m->lc2;
    double w3 = m->m2 * m->l1 * m->lc2, w4 = m->m1 * m->lc1 + m->m2 * m->l1, w5 = m->m2 * m->lc2;
    double c2 = cos(x[1]), s2 = sin(x[1]);
    double d11 = w1 + w2 + 2 * w3 * c2, d12 = w2 + w3 * c2, d22 = w2;
    double h1 = -w3 * x[3] * s2 * (2 * x[2] + x[3]), h2 = w3 * x[2] * x[2] * s2;
    double p1 = w4 * m->g * sin(x[0]) + w5 * m->g * sin(x[0] + x[1]), p2 = w5 * m->g * sin(x[0] + x[1]);
    double r1 = -h1 - p1, r2 = tau - h2 - p2, det = d11 * d22 - d12 * d12;
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = (d22 * r1 - d12 * r2) / det;
    dx[3] = (d11 * r2 - d12 * r1) / det;
}

static void rk4(const model_t *m, double x[4], double tau, double dt, int n)
{
    for (int s = 0; s < n; s++) {
        double k1[4], k2[4], k3[4], k4[4], y[4];
        deriv(m, x, tau, k1);
        for (int i = 0; i < 4; i++) y[i] = x[i] + 0.5 * dt * k1[i];
        deriv(m, y, tau, k2);
        for (int i = 0; i < 4; i++) y[i] = x[i] + 0.5 * dt * k2[i];
        deriv(m, y, tau, k3);
        for (int i = 0; i < 4; i++) y[i] = x[i] + dt * k3[i];
        deriv(m, y, tau, k4);
        for (int i = 0; i < 4; i++) x[i] += dt / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
}

static const sil_vec2_t bars2[2] = { { 0, 0 }, { 2.5, -0.5 } };

/* Model-frame state from the plant's measurement, holding with grip. */
static void model_state(const sil_meas_t *m, int grip, double x[4])
{
    if (grip == 0) { x[0] = m->phi_a; x[1] = m->q; x[2] = m->dphi_a; x[3] = m->dq; }
    else { x[0] = m->phi_a + m->q + M_PI; x[1] = -m->q; x[2] = m->dphi_a + m->dq; x[3] = -m->dq; }
}

/* Runs `secs` of swing in both and returns the worst angle and rate errors. tau(t) = amp sin(2t), held per step. */
static void swing_compare(int grip, double amp, double secs, double *ang_err, double *rate_err)
{
    sil_plant_t p;
    model_t m = model_for(grip);
    double x[4] = { 0.6, 0.4, 0.5, -0.3 };
    assert_true(sil_plant_init(&p, &rob, bars2, 2, DT, 0.02));
    sil_plant_hang(&p, grip, 0, x[0], x[1], x[2], x[3]);
    *ang_err = *rate_err = 0;
    int n = (int)lround(secs / DT);
    for (int k = 0; k < n; k++) {
        double tau = amp * sin(2.0 * k * DT);              /* model-frame torque */
        sil_plant_set_torque(&p, grip == 0 ? tau : -tau);  /* plant torque drives q; q = -theta2 on b */
        sil_plant_step(&p);
        rk4(&m, x, tau, 1e-5, 100);
        sil_meas_t me;
        double y[4];
        sil_plant_measure(&p, &me);
        model_state(&me, grip, y);
        for (int i = 0; i < 2; i++) {
            if (fabs(y[i] - x[i]) > *ang_err) *ang_err = fabs(y[i] - x[i]);
            if (fabs(y[i + 2] - x[i + 2]) > *rate_err) *rate_err = fabs(y[i + 2] - x[i + 2]);
        }
        assert_true(sil_plant_holding(&p));
    }
    sil_plant_free(&p);
}

static void test_passive_swing_matches_rk4(void **st)
{
    (void)st;
    double ea, er;
    swing_compare(0, 0.0, 5.0, &ea, &er);
    printf("fidelity: passive swing 5 s, holding a: max |angle err| %.2e rad, max |rate err| %.2e rad/s\n", ea, er);
    assert_true(ea < 1e-4);
    assert_true(er < 1e-3);
}

static void test_forced_swing_on_gripper_b_matches_rk4(void **st)
{
    (void)st;
    double ea, er;
    swing_compare(1, 3.0, 5.0, &ea, &er);
    printf("fidelity: forced swing (3 sin 2t N m) 5 s, holding b: max |angle err| %.2e rad, "
           "max |rate err| %.2e rad/s\n", ea, er);
    assert_true(ea < 1e-4);
    assert_true(er < 1e-3);
}

/* Flight from the current plant state for `secs` with tau(t) = amp sin(5t): worst CoM distance from the parabola
 * through the start state, and worst relative change of the angular momentum about the CoM. */
static void flight_check(sil_plant_t *p, double amp, double secs, double *com_err, double *h_err)
{
    sil_meas_t m0, m;
    sil_plant_measure(p, &m0);
    *com_err = *h_err = 0;
    int n = (int)lround(secs / DT);
    for (int k = 1; k <= n; k++) {
        sil_plant_set_torque(p, amp * sin(5.0 * k * DT));
        sil_plant_step(p);
        sil_plant_measure(p, &m);
        double t = m.t - m0.t;
        double ex = m.com.x - (m0.com.x + m0.vcom.x * t);
        double ey = m.com.y - (m0.com.y + m0.vcom.y * t - 0.5 * rob.g * t * t);
        double e = sqrt(ex * ex + ey * ey);
        if (e > *com_err) *com_err = e;
        double dh = fabs(m.H - m0.H) / fabs(m0.H);
        if (dh > *h_err) *h_err = dh;
    }
}

static void test_free_flight_parabola_and_momentum(void **st)
{
    (void)st;
    sil_plant_t p;
    double ce, he;
    assert_true(sil_plant_init(&p, &rob, bars2, 2, DT, 0.02));
    sil_plant_place(&p, 0, 0, 0.7, 0.3, 3.0, 4.0, 5.0, -2.0);
    assert_false(sil_plant_holding(&p));
    flight_check(&p, 3.0, 1.0, &ce, &he);
    /* H drifts as h^2 here (hinge drift between the kick and the drift step, corrected by ERP): 4x less at
     * h/2, so this is ODE's discretisation, not a leak */
    printf("fidelity: free flight 1 s with 3 sin 5t N m at the shoulder: CoM off the parabola %.2e m, "
           "|dH/H| %.2e\n", ce, he);
    assert_true(ce < 1e-9);
    assert_true(he < 2e-5);
    sil_plant_free(&p);
}

static void test_release_then_flight(void **st)
{
    (void)st;
    sil_plant_t p;
    double ce, he;
    assert_true(sil_plant_init(&p, &rob, bars2, 2, DT, 0.02));
    sil_plant_hang(&p, 0, 0, 1.0, 0.5, 0.0, 0.0);
    for (int k = 0; k < 400; k++) sil_plant_step(&p);   /* swinging down through the bottom */
    sil_plant_set_grip(&p, 0, false);
    assert_true(p.released[0]);
    assert_false(sil_plant_holding(&p));
    flight_check(&p, 0.0, 0.5, &ce, &he);
    printf("fidelity: flight 0.5 s after a release from a swing: CoM off the parabola %.2e m, |dH/H| %.2e\n",
           ce, he);
    assert_true(ce < 1e-6);
    assert_true(he < 1e-5);
    sil_plant_free(&p);
}

/* Straight robot (link a horizontal, q = 0) translating at vx with no spin: tip b is on a parabola from (2, 0).
 * Bar 1 sits `off` above that parabola at x = 2.3. */
static void throw_at_bar(sil_plant_t *p, double off, double tol, bool close)
{
    double vx = 3.0, tc = 0.3 / vx;
    sil_vec2_t bars[2] = { { -10, 0 }, { 2.3, -0.5 * rob.g * tc * tc + off } };
    assert_true(sil_plant_init(p, &rob, bars, 2, DT, tol));
    sil_plant_place(p, 0, 0, M_PI / 2, 0, vx, 0, 0, 0);
    sil_plant_set_grip(p, 1, close);
}

/* Energy of hanging at rest from the bar gripper b holds (potential only). */
static double e_min_rest(const sil_plant_t *p)
{
    double yb = p->bar[p->hold_bar[1]].y, g = rob.g;
    double ycb = yb - rob.lc[1], yca = yb - rob.l[1] - (rob.l[0] - rob.lc[0]);
    return g * (rob.m[1] * ycb + rob.m[0] * yca);
}

static void test_catch_forms_hinge_at_the_bar(void **st)
{
    (void)st;
    sil_plant_t p;
    double off = 0.010, vx = 3.0;
    throw_at_bar(&p, off, 0.02, true);
    /* expected: closest approach of the tip's parabola to the bar (fine sampling) */
    double best = 1e9, tbest = 0;
    for (int i = 0; i <= 400000; i++) {
        double t = 0.2 * i / 400000.0, x = 2 + vx * t, y = -0.5 * rob.g * t * t;
        double dx = x - p.bar[1].x, dy = y - p.bar[1].y, d = sqrt(dx * dx + dy * dy);
        if (d < best) { best = d; tbest = t; }
    }
    sil_meas_t m;
    double e_before = 0, ke_before = 0;
    int k;
    for (k = 0; k < 200 && !p.ev.caught; k++) {
        sil_plant_measure(&p, &m);
        e_before = m.energy;
        ke_before = 0.5 * (rob.m[0] + rob.m[1]) * (m.vcom.x * m.vcom.x + m.vcom.y * m.vcom.y);   /* no spin */
        sil_plant_step(&p);
    }
    assert_true(p.ev.caught);
    assert_int_equal(p.ev.grip, 1);
    assert_int_equal(p.ev.bar, 1);
    double vexp = sqrt(vx * vx + pow(rob.g * tbest, 2));
    printf("fidelity: catch 10 mm off the path: dist %.3f mm (geometry %.3f), speed %.4f m/s (exact %.4f), "
           "t %.5f s (exact %.5f)\n", p.ev.dist * 1e3, best * 1e3, p.ev.speed, vexp, p.ev.t, tbest);
    assert_true(fabs(p.ev.dist - best) < 5e-5);
    assert_true(fabs(p.ev.speed - vexp) / vexp < 1e-2);
    assert_true(fabs(p.ev.t - tbest) < 2e-4);
    sil_vec2_t anchor = m.tip[1];
    sil_plant_measure(&p, &m);
    anchor = m.tip[1];
    /* the closing jaws centre the bar: the tip is on the bar after the catch, not where the 10 mm error left it */
    const double centred = hypot(anchor.x - p.bar[1].x, anchor.y - p.bar[1].y);
    printf("fidelity: after the catch the tip is %.2e m from the bar's centre (caught %.1f mm off)\n", centred,
           p.ev.dist * 1e3);
    assert_true(centred < 1e-6);
    double e_after = m.energy, e_min = 1e9, e_max = -1e9, drift = 0;
    assert_true(e_after < e_before);   /* plastic impact */
    for (k = 0; k < 3000; k++) {
        sil_plant_step(&p);
        sil_plant_measure(&p, &m);
        double dx = m.tip[1].x - anchor.x, dy = m.tip[1].y - anchor.y;
        if (sqrt(dx * dx + dy * dy) > drift) drift = sqrt(dx * dx + dy * dy);
        if (m.energy < e_min) e_min = m.energy;
        if (m.energy > e_max) e_max = m.energy;
    }
    printf("fidelity: after the catch: impact took %.1f %% of the kinetic energy; 3 s passive swing: tip drift "
           "%.2e m, energy band %.2e of the energy above rest\n", 100 * (e_before - e_after) / ke_before, drift,
           (e_max - e_min) / (e_after - e_min_rest(&p)));
    assert_true(p.hold_bar[1] == 1);
    assert_true(drift < 1e-4);
    assert_true((e_max - e_min) / (e_after - e_min_rest(&p)) < 1e-3);
    sil_plant_free(&p);
}

/* A catch in a real leap shape: swing, release, a spinning flight; bar 1 is put 5 mm beside the tip's path in the
 * middle of step 300 of a dry run. The wet run must catch it there, 5 mm off, with the impact taking energy. */
static void release_and_fly(sil_plant_t *p, const sil_vec2_t *bars, bool close_b)
{
    assert_true(sil_plant_init(p, &rob, bars, 2, DT, 0.02));
    sil_plant_hang(p, 0, 0, 1.2, 0.6, 0.0, 0.0);
    for (int k = 0; k < 420; k++) {
        sil_plant_set_torque(p, 2.0);
        sil_plant_step(p);
    }
    sil_plant_set_grip(p, 0, false);
    sil_plant_set_grip(p, 1, close_b);
}

static void test_catch_in_a_spinning_flight(void **st)
{
    (void)st;
    sil_plant_t p;
    sil_meas_t m;
    sil_vec2_t bars[2] = { { 0, 0 }, { 50, 50 } };   /* bar 1 out of the way for the dry run */
    static sil_vec2_t tip[400];
    release_and_fly(&p, bars, false);
    double t0 = p.t, w = 0;
    for (int k = 0; k < 400; k++) {
        sil_plant_set_torque(&p, -1.0);
        sil_plant_step(&p);
        sil_plant_measure(&p, &m);
        tip[k] = m.tip[1];
        if (k == 300) w = m.dphi_a;
    }
    sil_plant_free(&p);
    int j = 300;
    sil_vec2_t a = tip[j - 1], b = tip[j], mid = { 0.5 * (a.x + b.x), 0.5 * (a.y + b.y) };
    double dx = b.x - a.x, dy = b.y - a.y, n = sqrt(dx * dx + dy * dy);
    bars[1].x = mid.x - 0.005 * dy / n;
    bars[1].y = mid.y + 0.005 * dx / n;
    release_and_fly(&p, bars, true);
    double e_before = 0;
    int k;
    for (k = 0; k < 400 && !p.ev.caught; k++) {
        sil_plant_measure(&p, &m);
        e_before = m.energy;
        sil_plant_set_torque(&p, -1.0);
        sil_plant_step(&p);
    }
    assert_true(p.ev.caught);
    assert_int_equal(p.ev.bar, 1);
    printf("fidelity: catch in a spinning flight (link a at %.1f rad/s): step %d, t %.5f s (expected %.5f), "
           "dist %.3f mm (placed 5 mm off the chord)\n", w, k - 1, p.ev.t - t0, (j + 0.5) * DT, p.ev.dist * 1e3);
    assert_int_equal(k - 1, j);
    assert_true(fabs(p.ev.t - t0 - (j + 0.5) * DT) < 0.1 * DT);
    assert_true(fabs(p.ev.dist - 0.005) < 2e-4);
    sil_plant_measure(&p, &m);
    assert_true(m.energy < e_before);
    assert_int_equal(p.hold_bar[1], 1);
    sil_plant_free(&p);
}

static bool flies_past(double off, double tol, bool close)
{
    sil_plant_t p;
    bool caught = false;
    throw_at_bar(&p, off, tol, close);
    for (int k = 0; k < 300; k++) {
        sil_plant_step(&p);
        caught = caught || p.ev.caught;
    }
    sil_plant_free(&p);
    return !caught;
}

static void test_no_catch_outside_tolerance_or_open(void **st)
{
    (void)st;
    assert_true(flies_past(0.025, 0.02, true));    /* 25 mm off the path, 20 mm tolerance */
    assert_true(flies_past(0.010, 0.02, false));   /* in reach but the jaws are open */
    assert_false(flies_past(0.045, 0.05, true));   /* a wider tolerance catches it */
}

static void test_actuator_limits(void **st)
{
    (void)st;
    sil_plant_t p;
    sil_meas_t m;
    double peak_rate = 0;
    assert_true(sil_plant_init(&p, &rob, bars2, 2, DT, 0.02));
    sil_plant_hang(&p, 0, 0, 0, 0, 0, 0);
    sil_plant_set_torque(&p, 1000.0);
    sil_plant_step(&p);
    assert_true(p.tau_applied == rob.tau_max);
    sil_plant_set_torque(&p, NAN);
    sil_plant_step(&p);
    assert_true(p.tau_applied == 0.0);
    /* full torque in flight: the drive stops driving at its speed limit (past it, it brakes; the free chain's own
     * dynamics may still carry the rate a little over), and the shoulder stops at q_max */
    sil_plant_place(&p, 0, 0, 0, -2.5, 0, 0, 0, 0);
    double peak_q = 0, dq_before = 0;
    for (int k = 0; k < 300; k++) {
        sil_plant_set_torque(&p, rob.tau_max);
        sil_plant_step(&p);
        if (fabs(dq_before) >= rob.rate_max) assert_true(p.tau_applied * dq_before <= 0.0);
        sil_plant_measure(&p, &m);
        dq_before = m.dq;
        if (fabs(m.dq) > peak_rate) peak_rate = fabs(m.dq);
        if (fabs(m.q) > peak_q) peak_q = fabs(m.q);
    }
    printf("fidelity: full torque in flight: peak shoulder rate %.2f rad/s (limit %.1f; 42.6 with no limit), "
           "peak |q| %.4f rad (stop %.4f)\n", peak_rate, rob.rate_max, peak_q, rob.q_max);
    assert_true(peak_rate < rob.rate_max * 1.2);
    assert_true(peak_q < rob.q_max + 0.03);
    sil_plant_free(&p);
}

/* ---- a plant that differs from the belief (plant file terms, sil/plant_file.h) ---- */

/* Real jaws take grip_close_s to close and hold only a bar that is within the tolerance at that instant: the
 * throw of test_catch_forms_hinge_at_the_bar (closest approach at t = 0.1 s, 3 m/s) is caught when the command
 * leads the approach by the closing time, and missed when it comes at the approach (the tip is 45 mm past). */
static bool real_jaws_catch(double lead, double close_s)
{
    sil_robot_t saved = rob;
    rob.grip_close_s = close_s;
    sil_plant_t p;
    throw_at_bar(&p, 0.005, 0.02, false);
    bool caught = false;
    for (int k = 0; k < 300 && !caught; k++) {
        if (fabs(k * DT - (0.1 - lead)) < 0.5 * DT) sil_plant_set_grip(&p, 1, true);
        sil_plant_step(&p);
        caught = p.ev.caught;
        if (caught) assert_true(p.ev.dist <= 0.02);
    }
    sil_plant_free(&p);
    rob = saved;
    return caught;
}

static void test_real_jaws_hold_only_a_bar_inside_them_when_they_close(void **st)
{
    (void)st;
    assert_true(real_jaws_catch(0.015, 0.015));    /* commanded a closing time ahead */
    assert_false(real_jaws_catch(0.0, 0.015));     /* commanded at the approach: closes 45 mm past the bar */
    assert_false(real_jaws_catch(0.030, 0.015));   /* far too early: closed 45 mm short, empty */
    assert_true(real_jaws_catch(0.0, 0.0));        /* ideal jaws: the command at the approach is enough */
}

/* A passive 2 s swing with the given joint terms: energy lost, and the work the viscous terms did on the way
 * (sum of c w^2 dt, w the joint's rate): equal if the friction is what the plant file says. */
static double swing_energy_loss(double cv, double cc, double bv, double *visc_work)
{
    sil_robot_t saved = rob;
    rob.shoulder_viscous = cv; rob.shoulder_coulomb = cc; rob.bar_viscous = bv;
    sil_plant_t p;
    sil_meas_t m;
    assert_true(sil_plant_init(&p, &rob, bars2, 2, DT, 0.02));
    sil_plant_hang(&p, 0, 0, 0.8, 0.5, 0.0, 0.0);
    sil_plant_measure(&p, &m);
    double e0 = m.energy, w = 0.0, prev = cv * m.dq * m.dq + bv * m.dphi_a * m.dphi_a;
    for (int k = 0; k < 2000; k++) {
        sil_plant_step(&p);
        sil_plant_measure(&p, &m);
        double now = cv * m.dq * m.dq + bv * m.dphi_a * m.dphi_a;
        w += 0.5 * (prev + now) * DT;
        prev = now;
    }
    sil_plant_free(&p);
    rob = saved;
    *visc_work = w;
    return e0 - m.energy;
}

static void test_friction_takes_the_energy_it_should(void **st)
{
    (void)st;
    double w0, wv, wb, wc;
    double ideal = swing_energy_loss(0, 0, 0, &w0), sv = swing_energy_loss(0.05, 0, 0, &wv);
    double bv = swing_energy_loss(0, 0, 0.02, &wb), sc = swing_energy_loss(0, 0.3, 0, &wc);
    printf("fidelity: 2 s passive swing from (0.8, 0.5) rad, energy lost: ideal %.2e J; shoulder viscous 0.05: "
           "%.4f J (integral of c dq^2: %.4f J); bar viscous 0.02: %.4f J (%.4f J); shoulder Coulomb 0.3 N m: %.4f J\n",
           ideal, sv, wv, bv, wb, sc);
    assert_true(fabs(ideal) < 1e-3);
    assert_true(fabs(sv - wv) < 0.02 * wv && wv > 0.05);
    assert_true(fabs(bv - wb) < 0.02 * wb && wb > 0.02);
    assert_true(sc > 0.05);
}

static void test_coulomb_friction_holds_the_shoulder_below_its_level(void **st)
{
    (void)st;
    sil_robot_t saved = rob;
    rob.shoulder_coulomb = 0.3;
    sil_plant_t p;
    sil_meas_t m;
    /* in flight with no gravity torque about the shoulder... hanging straight down, a 0.2 N m torque: stuck */
    assert_true(sil_plant_init(&p, &rob, bars2, 2, DT, 0.02));
    sil_plant_hang(&p, 0, 0, 0, 0, 0, 0);
    for (int k = 0; k < 500; k++) { sil_plant_set_torque(&p, 0.2); sil_plant_step(&p); }
    sil_plant_measure(&p, &m);
    double q_stuck = fabs(m.q);
    for (int k = 0; k < 500; k++) { sil_plant_set_torque(&p, 2.0); sil_plant_step(&p); }
    sil_plant_measure(&p, &m);
    printf("fidelity: Coulomb 0.3 N m: shoulder after 0.5 s at 0.2 N m %.2e rad, then at 2 N m %.3f rad\n", q_stuck,
           fabs(m.q));
    assert_true(q_stuck < 1e-3);
    assert_true(fabs(m.q) > 0.05);
    sil_plant_free(&p);
    rob = saved;
}

static void test_motor_lag_is_first_order(void **st)
{
    (void)st;
    sil_robot_t saved = rob;
    rob.motor_lag_s = 0.003;
    sil_plant_t p;
    assert_true(sil_plant_init(&p, &rob, bars2, 2, DT, 0.02));
    sil_plant_hang(&p, 0, 0, 0, 0, 0, 0);
    double worst = 0;
    for (int k = 1; k <= 15; k++) {
        sil_plant_set_torque(&p, 5.0);
        sil_plant_step(&p);
        double want = 5.0 * (1.0 - exp(-k * DT / rob.motor_lag_s));
        if (fabs(p.tau_applied - want) > worst) worst = fabs(p.tau_applied - want);
    }
    printf("fidelity: motor lag 3 ms, 5 N m step: worst error against 1 - exp(-t/T) %.2e N m\n", worst);
    assert_true(worst < 1e-9);
    sil_plant_free(&p);
    rob = saved;
}

static void test_torque_ripple_bounds_the_applied_torque(void **st)
{
    (void)st;
    sil_robot_t saved = rob;
    rob.torque_ripple = 0.05;
    sil_plant_t p;
    assert_true(sil_plant_init(&p, &rob, bars2, 2, DT, 0.02));
    sil_plant_hang(&p, 0, 0, 0.5, 0, 0, 0);
    double lo = 1e9, hi = -1e9;
    for (int k = 0; k < 1500; k++) {
        sil_plant_set_torque(&p, 3.0);
        sil_plant_step(&p);
        lo = fmin(lo, p.tau_applied);
        hi = fmax(hi, p.tau_applied);
    }
    printf("fidelity: 5 %% ripple on 3 N m over 1.5 s of swing: applied %.3f..%.3f N m\n", lo, hi);
    assert_true(lo >= 3.0 * 0.95 - 1e-12 && hi <= 3.0 * 1.05 + 1e-12);
    assert_true(hi - lo > 0.2);   /* the shoulder moved through many ripple periods */
    sil_plant_free(&p);
    rob = saved;
}

/* Same inputs -> bit-identical trajectory (swing, release, flight, catch). */
static void run_scenario(double *out, int n)
{
    sil_plant_t p;
    sil_meas_t m;
    assert_true(sil_plant_init(&p, &rob, bars2, 2, DT, 0.02));
    sil_plant_hang(&p, 0, 0, 0.3, 0.2, 0.0, 0.0);
    for (int k = 0; k < n; k++) {
        sil_plant_set_torque(&p, 4.0 * sin(3.0 * k * DT));
        if (k == n / 2) sil_plant_set_grip(&p, 0, false);
        sil_plant_step(&p);
        sil_plant_measure(&p, &m);
        out[4 * k] = m.phi_a; out[4 * k + 1] = m.q; out[4 * k + 2] = m.com.x; out[4 * k + 3] = m.com.y;
    }
    sil_plant_free(&p);
}

static void test_deterministic(void **st)
{
    (void)st;
    static double a[4 * 2000], b[4 * 2000];
    run_scenario(a, 2000);
    run_scenario(b, 2000);
    assert_memory_equal(a, b, sizeof a);
}

int main(void)
{
    sil_robot_from_params(&rob);
    /* the fidelity tests take ideal jaws and motor; the plant-file tests set their own terms */
    rob.grip_close_s = 0.0;
    rob.motor_lag_s = 0.0;
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_passive_swing_matches_rk4),
        cmocka_unit_test(test_forced_swing_on_gripper_b_matches_rk4),
        cmocka_unit_test(test_free_flight_parabola_and_momentum),
        cmocka_unit_test(test_release_then_flight),
        cmocka_unit_test(test_catch_forms_hinge_at_the_bar),
        cmocka_unit_test(test_catch_in_a_spinning_flight),
        cmocka_unit_test(test_no_catch_outside_tolerance_or_open),
        cmocka_unit_test(test_actuator_limits),
        cmocka_unit_test(test_deterministic),
        cmocka_unit_test(test_real_jaws_hold_only_a_bar_inside_them_when_they_close),
        cmocka_unit_test(test_friction_takes_the_energy_it_should),
        cmocka_unit_test(test_coulomb_friction_holds_the_shoulder_below_its_level),
        cmocka_unit_test(test_motor_lag_is_first_order),
        cmocka_unit_test(test_torque_ripple_bounds_the_applied_torque),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

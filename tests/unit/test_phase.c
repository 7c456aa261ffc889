/* test_phase.c: the phase machine (firmware/src/phase.c), closed loop against the reduced-model plant:
 * whole leaps (hang -> pump -> take-off -> flight -> catch -> swing, twice in a row from bar to bar), and every
 * transition and fault of docs/phases.md. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <math.h>
#include <cmocka.h>
#include "ricochet/firmware.h"
#include "acrobot_sim.h"
#include "robot_params.h"
#include "fixture_planner_plans.h"

static const double PI_D = 3.14159265358979323846;

/* ---- a plan the firmware can fly, built against the plant: natural-constraint take-off, C1 flight ---- */
typedef struct {
    double th1, th2, dth1, dth2;
} rel_t;

static void c1_profile(const rel_t *R, double th2f, double tf, double t, double *v, double *dv)
{
    const double s = t / tf, q = 1 - s;
    *v = R->th2 + (th2f - R->th2) * 0.5 * (1 - cos(PI_D * s)) + R->dth2 * tf * s * q * q;
    *dv = (th2f - R->th2) * 0.5 * PI_D / tf * sin(PI_D * s) + R->dth2 * (q * q - 2 * s * q);
}

/* The release state the natural-constraint swing reaches from the back extreme -A (plant + PFL, ideal). */
static rel_t swing_release(double A, double th10, float k)
{
    acrobot_sim_t s;
    sim_init(&s);
    sim_set_state(&s, -A, -(double)k * A, 0.0, 0.0);
    rc_model_t m;
    rc_model_init(&m, false);
    const rc_gains_t g = {400.0f, 40.0f};
    for (int i = 0; i < 100000 && s.th1 < th10; i++) {
        const rc_joint_t j = {(float)s.th1, (float)s.th2, (float)s.dth1, (float)s.dth2};
        rc_ref_t r = {k * j.th1, k, 0, 0, 0, 0};
        rc_outputs_t o = {0};
        o.grip_close[0] = true;
        o.tau = rc_pfl_torque(&m.hang, &j, &r, &g, 0, 0);
        sim_step(&s, &o, 1e-4, 1);
    }
    rel_t R = {s.th1, s.th2, s.dth1, s.dth2};
    return R;
}

/* Where the tip of gripper 2 ends after flying the C1 profile from R (ideal tracking; plant free flight). */
static void flight_end(const rel_t *R, double tf, double th2f, double *x, double *y)
{
    acrobot_sim_t s;
    sim_init(&s);
    sim_set_state(&s, R->th1, R->th2, R->dth1, R->dth2);
    rc_outputs_t o = {0};
    sim_step(&s, &o, 1e-9, 1); /* release */
    /* prescribe theta2(t): integrate with a stiff tracking torque at a fine step */
    const int n = (int)(tf / 1e-5);
    for (int i = 0; i < n; i++) {
        double v, dv;
        c1_profile(R, th2f, tf, i * 1e-5, &v, &dv);
        o.tau = (float)(4e4 * (v - s.th2) + 400 * (dv - s.dth2));
        sim_step(&s, &o, 1e-5, 1);
    }
    sim_grip_pos(&s, 1, x, y);
}

typedef struct {
    rc_plan_t plan;
    double bar_x, bar_y; /* bar B relative to the holding bar */
} leap_plan_t;

static void build_plan(leap_plan_t *lp, uint32_t id, double A, double th10, double tf, double th2f)
{
    rc_plan_t *p = &lp->plan;
    memset(p, 0, sizeof *p);
    const float k = 0.5f, b = 0.0f;
    rc_model_t m;
    rc_model_init(&m, false);
    p->plan_id = id;
    p->k = k;
    p->b = b;
    p->e_pump = rc_model_potential(&m, (float)-A, (float)(-(double)k * A));
    p->theta1_to = (float)(-A - 0.1);
    p->theta10 = (float)th10;
    p->n_takeoff = 16;
    for (unsigned i = 0; i < 16; i++) {
        const float th = p->theta1_to + (p->theta10 - p->theta1_to) * (float)i / 15.0f;
        p->to_theta2[i] = k * th + b;
        p->to_slope[i] = k;
    }
    const rel_t R = swing_release(A, th10, k);
    p->theta20 = (float)R.th2;
    p->dtheta10 = (float)R.dth1;
    p->dtheta20 = (float)R.dth2;
    p->tf = (float)tf;
    p->theta2f = (float)th2f;
    p->n_flight = 48;
    p->flags = RC_PLAN_FLAG_C1;
    for (unsigned i = 0; i < 48; i++) {
        double v, dv;
        c1_profile(&R, th2f, tf, tf * i / 47.0, &v, &dv);
        p->fl_theta2[i] = (float)v;
        p->fl_dtheta2[i] = (float)dv;
    }
    flight_end(&R, tf, th2f, &lp->bar_x, &lp->bar_y);
    p->d = (float)lp->bar_x;
    p->h = (float)lp->bar_y;
    const rc_joint_t j = {(float)R.th1, (float)R.th2, (float)R.dth1, (float)R.dth2};
    const rc_vec2_t v = rc_model_com_vel(&m, &j);
    p->v0 = hypotf(v.x, v.y);
    p->beta0 = atan2f(v.y, v.x);
    p->H0 = rc_model_momentum(&m, &j);
}

/* ---- the loop: plant, phase machine, an "armed" plan pointer the store would hold ---- */
typedef struct {
    acrobot_sim_t sim;
    rc_behaviour_t beh;
    rc_telemetry_t tel;
    const rc_plan_t *armed;
    rc_outputs_t out;
    rc_inputs_t in;
    unsigned events;
    int trans[32][2];   /* phase entered, at tick */
    int ntrans;
    long tick;
    double peak_tau;
    double pred_at_close;  /* the firmware's predicted miss when it closed the gripper */
    bool dead_actuator;    /* no torque reaches the plant (a broken drive or cable) */
} loop_t;

static void loop_init(loop_t *L)
{
    memset(L, 0, sizeof *L);
    sim_init(&L->sim);
    rc_phase_init(&L->beh, 1e-3f, 0.02f, 0.2f);
}

static void loop_tick(loop_t *L)
{
    sim_sensors(&L->sim, &L->in);
    const int before = L->beh.phase;
    memset(&L->out, 0, sizeof L->out);
    const unsigned ev = rc_phase_step(&L->beh, L->armed, &L->in, &L->out, &L->tel);
    L->events |= ev;
    if (ev & RC_EV_LEAP_DONE)
        L->armed = NULL; /* the store disarms */
    if (L->beh.phase == RC_PHASE_CATCH && before == RC_PHASE_FLIGHT)
        L->pred_at_close = L->tel.pred_miss;
    if (L->beh.phase != before && L->ntrans < 32) {
        L->trans[L->ntrans][0] = L->beh.phase;
        L->trans[L->ntrans][1] = (int)L->tick;
        L->ntrans++;
    }
    if (fabs((double)L->out.tau) > L->peak_tau) L->peak_tau = fabs((double)L->out.tau);
    if (L->dead_actuator)
        L->out.tau = 0.0f;
    sim_step(&L->sim, &L->out, 1e-3, 4);
    L->tick++;
}

/* Run until the phase is `phase` (or ticks run out); returns whether it got there. */
static bool run_until(loop_t *L, int phase, long max_ticks)
{
    for (long i = 0; i < max_ticks; i++) {
        if (L->beh.phase == phase)
            return true;
        loop_tick(L);
    }
    return L->beh.phase == phase;
}

static void run_for(loop_t *L, long ticks)
{
    for (long i = 0; i < ticks; i++)
        loop_tick(L);
}

static long entered(const loop_t *L, int phase)
{
    for (int i = 0; i < L->ntrans; i++)
        if (L->trans[i][0] == phase)
            return L->trans[i][1];
    return -1;
}

/* ---- the whole leap, twice ---- */
static void test_two_leaps_bar_to_bar(void **st)
{
    (void)st;
    static loop_t L;
    loop_init(&L);
    static leap_plan_t lp1, lp2;
    build_plan(&lp1, 11, 1.5, 0.5, 0.4, 0.8);
    build_plan(&lp2, 12, 1.8, 0.5, 0.4, 1.2);
    printf("leap 1: e_pump %.2f J, bar at (%.3f, %.3f); leap 2: e_pump %.2f J, bar (%.3f, %.3f) further\n",
           (double)lp1.plan.e_pump, lp1.bar_x, lp1.bar_y, (double)lp2.plan.e_pump, lp2.bar_x, lp2.bar_y);
    sim_add_bar(&L.sim, lp1.bar_x, lp1.bar_y);
    sim_add_bar(&L.sim, lp1.bar_x + lp2.bar_x, lp1.bar_y + lp2.bar_y);
    L.sim.target_bar = 1;
    run_for(&L, 500);
    assert_int_equal(L.beh.phase, RC_PHASE_HANG);
    assert_true(rc_phase_can_arm(&L.beh) && rc_phase_can_load(&L.beh));
    L.armed = &lp1.plan;
    const long t_arm = L.tick;
    assert_true(run_until(&L, RC_PHASE_PUMP, 3));
    assert_false(rc_phase_can_arm(&L.beh));
    assert_true(rc_phase_can_load(&L.beh));
    assert_true(run_until(&L, RC_PHASE_TAKEOFF, 40000));
    const double pump_s = (L.tick - t_arm) * 1e-3;
    assert_true(rc_phase_can_load(&L.beh));   /* (the next plan arrives during a take-off on the way) */
    assert_true(run_until(&L, RC_PHASE_FLIGHT, 3000));
    assert_false(rc_phase_can_load(&L.beh) || rc_phase_can_arm(&L.beh));   /* in flight */
    assert_true(L.sim.flying);
    printf("leap 1: pumped in %.2f s; release error (%.4f, %.4f, %.3f, %.3f)\n", pump_s,
           (double)L.tel.release_err[0], (double)L.tel.release_err[1], (double)L.tel.release_err[2],
           (double)L.tel.release_err[3]);
    assert_true(pump_s < 40.0);
    assert_true(run_until(&L, RC_PHASE_SWING, 2000));
    assert_true(entered(&L, RC_PHASE_CATCH) > 0);
    assert_true(L.events & RC_EV_LEAP_DONE);
    assert_null(L.armed);
    assert_int_equal(L.sim.catches, 1);
    assert_int_equal(L.beh.holding, RC_GRIP_B);
    assert_int_equal(L.tel.leaps_done, 1);
    printf("leap 1 caught: tip %.1f mm from the bar at closing, predicted miss %.2f mm, correction %.3f rad, "
           "peak |tau| %.1f N m\n", 1e3 * L.sim.miss_at_close, 1e3 * L.pred_at_close, (double)L.tel.correction,
           L.peak_tau);
    assert_true(L.sim.miss_at_close <= 0.02);
    assert_true(L.pred_at_close < 0.005);
    /* the post-catch swing is stable for 3 s: no fault, energy falling, holding bar B */
    const float e_catch = L.tel.energy;
    for (int i = 0; i < 3000; i++) {
        loop_tick(&L);
        assert_int_equal(L.beh.fault, RC_FAULT_NONE);
        assert_false(L.sim.flying);
    }
    printf("after the catch: %.2f J, 3 s later %.2f J\n", (double)e_catch, (double)L.tel.energy);
    assert_true(L.tel.energy < e_catch);
    /* continuous: the next plan pumps from the present swing, no need to stop */
    assert_true(rc_phase_can_arm(&L.beh));
    L.events = 0;
    L.ntrans = 0;
    L.armed = &lp2.plan;
    L.sim.target_bar = 2;
    const long t_arm2 = L.tick;
    assert_true(run_until(&L, RC_PHASE_TAKEOFF, 40000));
    printf("leap 2: pumped in %.2f s from the swing\n", (L.tick - t_arm2) * 1e-3);
    assert_true(run_until(&L, RC_PHASE_SWING, 5000));
    assert_int_equal(L.sim.catches, 2);
    assert_int_equal(L.beh.holding, RC_GRIP_A);
    assert_int_equal(L.tel.leaps_done, 2);
    printf("leap 2 caught: tip %.1f mm from the bar at closing, predicted miss %.2f mm\n",
           1e3 * L.sim.miss_at_close, 1e3 * L.pred_at_close);
    assert_true(L.sim.miss_at_close <= 0.02);
    assert_true(L.pred_at_close < 0.005);
    /* settles to HANG */
    assert_true(run_until(&L, RC_PHASE_HANG, 60000));
    assert_true(L.peak_tau <= RC_ROBOT_TAU_MAX);
}

/* ---- faults and the remaining transitions ---- */
static void synth_inputs(rc_inputs_t *in, float t)
{
    memset(in, 0, sizeof *in);
    in->t = t;
    in->grip_closed[0] = true;
    in->grip_on_bar[0] = true;
    in->sensors_ok = true;
}

static void step_synth(rc_behaviour_t *b, const rc_plan_t *p, rc_inputs_t *in, rc_outputs_t *out,
                       rc_telemetry_t *tel, unsigned *ev)
{
    memset(out, 0, sizeof *out);
    *ev = rc_phase_step(b, p, in, out, tel);
    in->t += 1e-3f;
}

static void test_sensor_fault_and_abort(void **st)
{
    (void)st;
    rc_behaviour_t b;
    rc_telemetry_t tel;
    rc_inputs_t in;
    rc_outputs_t out;
    unsigned ev;
    rc_phase_init(&b, 1e-3f, 0.02f, 0.2f);
    synth_inputs(&in, 0.0f);
    step_synth(&b, NULL, &in, &out, &tel, &ev);
    assert_int_equal(b.phase, RC_PHASE_HANG);
    in.sensors_ok = false;
    step_synth(&b, NULL, &in, &out, &tel, &ev);
    assert_int_equal(b.phase, RC_PHASE_FAULT);
    assert_int_equal(tel.fault, RC_FAULT_SENSOR);
    assert_true(out.tau == 0.0f);           /* no feedback on bad sensors */
    assert_true(out.grip_close[RC_GRIP_A]); /* keeps holding */
    assert_false(rc_phase_can_arm(&b));
    assert_true(rc_phase_can_load(&b));
    /* latched even when the sensors come back */
    in.sensors_ok = true;
    step_synth(&b, NULL, &in, &out, &tel, &ev);
    assert_int_equal(b.phase, RC_PHASE_FAULT);
    /* abort: back to a safe swing, then hanging */
    rc_phase_abort(&b);
    assert_int_equal(b.phase, RC_PHASE_SWING);
    assert_int_equal(b.fault, RC_FAULT_NONE);
    for (int i = 0; i < 2000; i++)
        step_synth(&b, NULL, &in, &out, &tel, &ev);
    assert_int_equal(b.phase, RC_PHASE_HANG);
    /* non-finite and absurd readings are sensor faults too */
    const float bad[][4] = {{NAN, 0, 0, 0}, {0, INFINITY, 0, 0}, {0, 0, 3.5f, 0}, {0, 0, 0, 80.0f}, {2e4f, 0, 0, 0}};
    for (unsigned k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        rc_phase_abort(&b);
        synth_inputs(&in, in.t);
        step_synth(&b, NULL, &in, &out, &tel, &ev);
        in.phi_a = bad[k][0]; in.dphi_a = bad[k][1]; in.q = bad[k][2]; in.dq = bad[k][3];
        step_synth(&b, NULL, &in, &out, &tel, &ev);
        assert_int_equal(b.phase, RC_PHASE_FAULT);
        assert_int_equal(b.fault, RC_FAULT_SENSOR);
        assert_true(out.tau == 0.0f);
    }
}

static void test_overrun_fault(void **st)
{
    (void)st;
    rc_behaviour_t b;
    rc_telemetry_t tel;
    rc_inputs_t in;
    rc_outputs_t out;
    unsigned ev;
    rc_phase_init(&b, 1e-3f, 0.02f, 0.2f);
    synth_inputs(&in, 0.0f);
    in.overrun = true;
    step_synth(&b, NULL, &in, &out, &tel, &ev);
    assert_int_equal(b.phase, RC_PHASE_FAULT);
    assert_int_equal(tel.fault, RC_FAULT_OVERRUN);
    assert_true(out.grip_close[RC_GRIP_A]);
    assert_false(out.grip_close[RC_GRIP_B]);
}

static void test_saturation_fault(void **st)
{
    (void)st;
    rc_behaviour_t b;
    rc_telemetry_t tel;
    rc_inputs_t in;
    rc_outputs_t out;
    unsigned ev;
    rc_phase_init(&b, 1e-3f, 0.02f, 0.2f);
    synth_inputs(&in, 0.0f);
    in.q = 2.5f; /* far off the constraint and not moving (a jammed joint): the torque stays at its limit */
    int n = 0;
    while (b.phase != RC_PHASE_FAULT && n < 1000) {
        step_synth(&b, NULL, &in, &out, &tel, &ev);
        n++;
        if (b.phase != RC_PHASE_FAULT)
            assert_true(fabsf(out.tau) <= (float)RC_ROBOT_TAU_MAX);
    }
    printf("saturation fault after %d ticks at the limit (sat_time_max 0.2 s)\n", n);
    assert_int_equal(b.fault, RC_FAULT_SATURATION);
    assert_in_range(n, 195, 210);
}

static void test_plan_missing_or_invalid(void **st)
{
    (void)st;
    static leap_plan_t lp;
    build_plan(&lp, 21, 1.5, 0.5, 0.4, 0.8);
    rc_behaviour_t b;
    rc_telemetry_t tel;
    rc_inputs_t in;
    rc_outputs_t out;
    unsigned ev;
    /* an armed plan the behaviour cannot fly: fault, the store is told to disarm it */
    rc_plan_t bad = lp.plan;
    bad.e_pump = 45.0f; /* over the bar */
    rc_phase_init(&b, 1e-3f, 0.02f, 0.2f);
    assert_false(rc_phase_plan_ok(&b, &bad));
    assert_true(rc_phase_plan_ok(&b, &lp.plan));
    assert_false(rc_phase_plan_ok(&b, NULL));
    rc_plan_t bad2 = lp.plan;
    bad2.fl_theta2[3] = NAN;
    assert_false(rc_phase_plan_ok(&b, &bad2));
    bad2 = lp.plan;
    bad2.theta10 = bad2.theta1_to - 0.1f;
    assert_false(rc_phase_plan_ok(&b, &bad2));
    synth_inputs(&in, 0.0f);
    step_synth(&b, &bad, &in, &out, &tel, &ev); /* checked on this tick */
    assert_int_equal(b.phase, RC_PHASE_HANG);
    step_synth(&b, &bad, &in, &out, &tel, &ev); /* refused on the next */
    assert_int_equal(b.phase, RC_PHASE_FAULT);
    assert_int_equal(b.fault, RC_FAULT_NO_PLAN);
    assert_true(ev & RC_EV_LEAP_DONE);
    assert_true(out.grip_close[RC_GRIP_A]);
    /* the plan disappears during pumping: fault, keep hanging */
    rc_phase_abort(&b);
    step_synth(&b, &lp.plan, &in, &out, &tel, &ev);
    step_synth(&b, &lp.plan, &in, &out, &tel, &ev);
    assert_int_equal(b.phase, RC_PHASE_PUMP);
    step_synth(&b, NULL, &in, &out, &tel, &ev);
    assert_int_equal(b.phase, RC_PHASE_FAULT);
    assert_int_equal(b.fault, RC_FAULT_NO_PLAN);
    assert_true(out.grip_close[RC_GRIP_A]);
    /* a different plan armed under a leap in progress is not flown either */
    rc_phase_abort(&b);
    step_synth(&b, &lp.plan, &in, &out, &tel, &ev);
    step_synth(&b, &lp.plan, &in, &out, &tel, &ev);
    assert_int_equal(b.phase, RC_PHASE_PUMP);
    rc_plan_t other = lp.plan;
    other.plan_id = 99;
    step_synth(&b, &other, &in, &out, &tel, &ev);
    assert_int_equal(b.fault, RC_FAULT_NO_PLAN);
}

/* Take-off without a plan never releases; a take-off that stalls before theta10 pumps again. */
static void test_takeoff_never_releases_without_plan(void **st)
{
    (void)st;
    static loop_t L;
    loop_init(&L);
    static leap_plan_t lp;
    build_plan(&lp, 31, 1.5, 0.5, 0.4, 0.8);
    L.armed = &lp.plan;
    assert_true(run_until(&L, RC_PHASE_TAKEOFF, 40000));
    run_for(&L, 50);
    L.armed = NULL; /* disarmed in the middle of the final swing */
    run_for(&L, 3000);
    assert_int_equal(L.beh.phase, RC_PHASE_FAULT);
    assert_int_equal(L.beh.fault, RC_FAULT_NO_PLAN);
    assert_false(L.sim.flying);
    assert_true(L.out.grip_close[RC_GRIP_A]);
}

static void test_takeoff_stall_pumps_again(void **st)
{
    (void)st;
    static loop_t L;
    loop_init(&L);
    static leap_plan_t lp;
    build_plan(&lp, 32, 1.5, 0.5, 0.4, 0.8);
    lp.plan.theta10 = 1.6f; /* beyond the front extreme of this swing: it can never cross it */
    for (unsigned i = 0; i < 16; i++)
        lp.plan.to_theta2[i] = 0.5f * (lp.plan.theta1_to + (lp.plan.theta10 - lp.plan.theta1_to) * (float)i / 15.0f);
    L.armed = &lp.plan;
    assert_true(run_until(&L, RC_PHASE_TAKEOFF, 40000));
    assert_true(run_until(&L, RC_PHASE_PUMP, 4000));
    assert_false(L.sim.flying);
    run_for(&L, 8000);
    assert_false(L.sim.flying);
    assert_true(entered(&L, RC_PHASE_FLIGHT) < 0);
}

/* A plan made to take off on the way (RC_PLAN_FLAG_ON_THE_WAY) armed with no swing after a catch to take off on
 * (here from hanging): the same plan is pumped for and flown from a back extreme, and caught; it is not dropped. */
static void test_a_plan_on_the_way_armed_too_late_is_flown_from_a_back_extreme(void **st)
{
    (void)st;
    static loop_t L;
    loop_init(&L);
    static leap_plan_t lp;
    build_plan(&lp, 33, 1.5, 0.5, 0.4, 0.8);
    lp.plan.flags |= RC_PLAN_FLAG_ON_THE_WAY;
    sim_add_bar(&L.sim, lp.bar_x, lp.bar_y);
    L.sim.target_bar = 1;
    run_for(&L, 500);
    L.armed = &lp.plan;
    assert_true(run_until(&L, RC_PHASE_PUMP, 3));
    assert_false(L.events & RC_EV_LEAP_DONE);
    assert_true(run_until(&L, RC_PHASE_TAKEOFF, 40000));
    assert_false(L.beh.rico);   /* from the back extreme, not steered */
    assert_true(run_until(&L, RC_PHASE_FLIGHT, 3000));
    assert_false(L.events & RC_EV_LEAP_DONE);
    assert_true(run_until(&L, RC_PHASE_SWING, 2000));
    assert_int_equal(L.sim.catches, 1);
    assert_true(L.sim.miss_at_close <= 0.02);
}

/* The bar is not where the plan says: the catch window passes, missed-catch fault, both grippers closed. */
static void test_missed_catch(void **st)
{
    (void)st;
    static loop_t L;
    loop_init(&L);
    static leap_plan_t lp;
    build_plan(&lp, 41, 1.5, 0.5, 0.4, 0.8);
    sim_add_bar(&L.sim, lp.bar_x + 0.6, lp.bar_y + 0.4);
    L.armed = &lp.plan;
    assert_true(run_until(&L, RC_PHASE_FLIGHT, 40000));
    assert_true(run_until(&L, RC_PHASE_FAULT, 2000));
    assert_int_equal(L.beh.fault, RC_FAULT_MISSED_CATCH);
    assert_true(entered(&L, RC_PHASE_CATCH) > 0);
    assert_true(L.events & RC_EV_LEAP_DONE);
    assert_true(L.out.grip_close[RC_GRIP_A] && L.out.grip_close[RC_GRIP_B]);
    assert_true(L.sim.flying);
    assert_int_equal(L.tel.leaps_done, 0);
    assert_true(L.sim.min_miss > 0.02);
    /* abort in the air cannot swing: it stays the fault until a gripper holds a bar */
    rc_phase_abort(&L.beh);
    loop_tick(&L);
    assert_int_equal(L.beh.phase, RC_PHASE_FAULT);
}

/* Abort asked in the air is honoured after the catch; a fault in the air closes both grippers. */
static void test_abort_in_air_and_air_faults(void **st)
{
    (void)st;
    static loop_t L;
    loop_init(&L);
    static leap_plan_t lp;
    build_plan(&lp, 51, 1.5, 0.5, 0.4, 0.8);
    sim_add_bar(&L.sim, lp.bar_x, lp.bar_y);
    L.armed = &lp.plan;
    assert_true(run_until(&L, RC_PHASE_FLIGHT, 40000));
    run_for(&L, 20);
    rc_phase_abort(&L.beh);
    loop_tick(&L);
    assert_int_equal(L.beh.phase, RC_PHASE_FLIGHT);
    assert_true(run_until(&L, RC_PHASE_SWING, 2000));
    assert_int_equal(L.beh.fault, RC_FAULT_NONE);
    assert_int_equal(L.sim.catches, 1);

    /* an overrun in the air: fault, both grippers closed, a fixed posture */
    loop_t *M = &L;
    loop_init(M);
    build_plan(&lp, 52, 1.5, 0.5, 0.4, 0.8);
    sim_add_bar(&M->sim, lp.bar_x, lp.bar_y);
    M->armed = &lp.plan;
    assert_true(run_until(M, RC_PHASE_FLIGHT, 40000));
    sim_sensors(&M->sim, &M->in);
    M->in.overrun = true;
    memset(&M->out, 0, sizeof M->out);
    const unsigned ev = rc_phase_step(&M->beh, M->armed, &M->in, &M->out, &M->tel);
    assert_true(ev & RC_EV_LEAP_DONE);
    assert_int_equal(M->beh.phase, RC_PHASE_FAULT);
    assert_int_equal(M->beh.fault, RC_FAULT_OVERRUN);
    assert_true(M->out.grip_close[RC_GRIP_A] && M->out.grip_close[RC_GRIP_B]);
    /* if the closed gripper then lands on a bar, the fault swings safely from it; abort -> SWING */
    M->armed = NULL;
    for (int i = 0; i < 1500 && M->sim.flying; i++)
        loop_tick(M);
    if (!M->sim.flying) {
        loop_tick(M);
        assert_int_equal(M->beh.holding, RC_GRIP_B);
        rc_phase_abort(&M->beh);
        assert_int_equal(M->beh.phase, RC_PHASE_SWING);
        printf("overrun in the air: caught by the closed gripper, then aborted to a swing\n");
    } else {
        printf("overrun in the air: fell (no bar in reach), fault held\n");
        assert_int_equal(M->beh.phase, RC_PHASE_FAULT);
    }
}

/* ---- landing: a swing with energy to go over the top (the SIL's state 2 ms after the (5.727, 0.008) catch) ---- */
static void start_landing(loop_t *L, const double s0[4])
{
    loop_init(L);
    run_for(L, 100);
    assert_int_equal(L->beh.phase, RC_PHASE_HANG);
    sim_set_state(&L->sim, s0[0], s0[1], s0[2], s0[3]);
}
static const double CATCH_5727[4] = {0.259, -2.468, 9.892, 7.848};

/* The landing law takes the energy out within its budget (never at the actuator limit, so no saturation fault).
 * Without a plan it hands over to the swing law below 0.9 e_wrap and the swing settles. With the next leap armed
 * during it, the landing has that leap's target: it is over once the swing is below rc_land_target with the arm
 * out of a fold (or below e_pump), and the leap's pump starts at once (no handover wait); a swing above e_wrap but
 * below the target is not landed at all. */
static void test_landing_takes_energy_out(void **st)
{
    (void)st;
    static loop_t L;
    static leap_plan_t lp;
    build_plan(&lp, 21, 1.5, 0.5, 0.4, 0.8);
    start_landing(&L, CATCH_5727);
    const double e0 = sim_energy(&L.sim);
    const float budget = L.beh.land_cfg.s_max + L.beh.land_cfg.d_max;
    const float bar = rc_swing_barrier(&L.beh.model[RC_GRIP_A], lp.plan.k, lp.plan.b);
    const float e_t = rc_land_target(&L.beh.land_cfg, lp.plan.e_pump, bar);
    long t_end = -1, t_pump = -1;
    double tau_land = 0.0, e_end = 0.0, w_end = 0.0;
    for (long i = 0; i < 20000 && t_pump < 0; i++) {
        if (i == 50)
            L.armed = &lp.plan; /* armed during the landing */
        loop_tick(&L);
        assert_int_equal(L.beh.fault, RC_FAULT_NONE);
        assert_true(L.beh.sat_time == 0.0f);
        if (L.beh.landing) {
            assert_int_equal(L.beh.phase, RC_PHASE_SWING);
            tau_land = fmax(tau_land, fabs((double)L.out.tau));
        } else if (t_end < 0) {
            t_end = i;
            e_end = (double)L.beh.energy;
            w_end = (double)L.beh.js.dth2;
        }
        if (L.beh.phase == RC_PHASE_PUMP)
            t_pump = i;
    }
    printf("landing from %.1f J, the plan (e_pump %.1f J, target %.1f J) armed at 0.05 s: over after %.3f s at "
           "%.1f J (shoulder %.2f rad/s), peak |tau| %.1f N m (budget %.1f); pumps from %.3f s\n", e0,
           (double)lp.plan.e_pump, (double)e_t, t_end * 1e-3, e_end, w_end, tau_land, (double)budget,
           t_pump * 1e-3);
    assert_true(e0 > (double)L.beh.e_wrap[RC_GRIP_A]);
    assert_true(t_end > 50 && t_end < 6000);
    assert_true(tau_land <= (double)budget + 1e-4 && (double)budget < 0.9 * RC_ROBOT_TAU_MAX);
    /* over at its target: below it and out of a fold, or below e_pump */
    assert_true(e_end < (double)e_t);
    assert_true(e_end < (double)lp.plan.e_pump || fabs(w_end) < (double)L.beh.land_cfg.calm_rate);
    assert_true(t_pump >= t_end && t_pump <= t_end + 1); /* straight to the pump: no 2 x 0.3 s handover */

    /* without a plan: over below 0.9 e_wrap, then the swing settles to HANG */
    start_landing(&L, CATCH_5727);
    t_end = -1;
    for (long i = 0; i < 20000 && t_end < 0; i++) {
        loop_tick(&L);
        if (!L.beh.landing)
            t_end = i;
    }
    printf("landing from %.1f J without a plan: over after %.3f s at %.1f J\n", e0, t_end * 1e-3,
           (double)L.beh.energy);
    assert_true(t_end > 0 && (double)L.beh.energy < 0.9 * (double)L.beh.e_wrap[RC_GRIP_A]);
    assert_true(run_until(&L, RC_PHASE_HANG, 120000));
    assert_int_equal(L.beh.fault, RC_FAULT_NONE);
    assert_false(L.beh.landing);

    /* a swing above e_wrap with the plan's target above it: no landing beyond the tick that checks the plan */
    static leap_plan_t hi;
    double A = 1.5;
    do {
        A += 0.05;
        build_plan(&hi, 22, A, 0.5, 0.4, 0.8);
    } while (hi.plan.e_pump < L.beh.e_wrap[RC_GRIP_A] + 2.0f);
    const double S31[4] = {0.0, 0.0, 5.8 * sqrt(((double)L.beh.e_wrap[RC_GRIP_A] + 1.0) / 44.9), 0.0};
    start_landing(&L, S31);
    const double e1 = sim_energy(&L.sim);
    L.armed = &hi.plan;
    int landed = 0;
    t_pump = -1;
    for (long i = 0; i < 200 && t_pump < 0; i++) {
        loop_tick(&L);
        landed += L.beh.landing ? 1 : 0;
        if (L.beh.phase == RC_PHASE_PUMP)
            t_pump = i;
    }
    printf("a %.1f J swing (e_wrap %.1f J), the plan's e_pump %.1f J: landed %d ticks, pumps from tick %ld\n", e1,
           (double)L.beh.e_wrap[RC_GRIP_A], (double)hi.plan.e_pump, landed, t_pump);
    assert_true(e1 > (double)L.beh.e_wrap[RC_GRIP_A] && e1 < (double)hi.plan.e_pump);
    assert_true(landed <= 1 && t_pump >= 0 && t_pump <= 2);
}

/* A landing that cannot take the energy out (the torque does not act) is bounded in time: 8 s, then FAULT
 * SATURATION, whose safe behaviour is the same bounded law, holding the bar. Jammed (synthetic: the sensors frozen
 * in a swing that could go over the top) and closed loop with a dead drive (no torque reaches the plant: the
 * loose arm whips until the sensor check or the time bound faults). A jammed joint under the swing law is
 * test_saturation_fault. */
static void test_dead_actuator_faults(void **st)
{
    (void)st;
    static rc_behaviour_t b;
    rc_telemetry_t tel;
    rc_inputs_t in;
    rc_outputs_t out;
    unsigned ev;
    rc_phase_init(&b, 1e-3f, 0.02f, 0.2f);
    synth_inputs(&in, 0.0f);
    in.phi_a = 2.0f;
    in.dphi_a = 5.0f;
    int n = 0;
    while (b.phase != RC_PHASE_FAULT && n < 20000) {
        step_synth(&b, NULL, &in, &out, &tel, &ev);
        n++;
        if (b.phase != RC_PHASE_FAULT) {
            assert_true(b.landing);
            assert_true(fabsf(out.tau) <= b.land_cfg.s_max + b.land_cfg.d_max);
        }
    }
    printf("jammed in a landing (%.1f J): FAULT %d after %d ticks\n", (double)tel.energy, b.fault, n);
    assert_int_equal(b.fault, RC_FAULT_SATURATION);
    assert_in_range(n, 7990, 8010);
    step_synth(&b, NULL, &in, &out, &tel, &ev);
    assert_true(out.grip_close[RC_GRIP_A] && !out.grip_close[RC_GRIP_B]);
    assert_true(fabsf(out.tau) > 1.0f && fabsf(out.tau) <= b.land_cfg.s_max + b.land_cfg.d_max);
    static loop_t L;
    static const double S[2][4] = {{0.259, -2.468, 9.892, 7.848}, {0.0, 0.0, 5.8, 0.0}}; /* 57 J; 45 J circling */
    for (int k = 0; k < 2; k++) {
        start_landing(&L, S[k]);
        L.dead_actuator = true;
        const long t0 = L.tick;
        assert_true(run_until(&L, RC_PHASE_FAULT, 8200));
        printf("dead drive in a landing from %.1f J: FAULT %d after %.2f s\n", sim_energy(&L.sim), L.beh.fault,
               (L.tick - t0) * 1e-3);
        assert_true(L.beh.fault == RC_FAULT_SATURATION || L.beh.fault == RC_FAULT_SENSOR);
        assert_true(L.out.grip_close[RC_GRIP_A]);
    }
}

/* The planner's plan PLANS[c] as the firmware's plan (what the download's validation would store). */
static void plan_of(rc_plan_t *p, unsigned c, uint32_t id)
{
    memset(p, 0, sizeof *p);
    p->plan_id = id; p->n_takeoff = (uint8_t)PLANS[c].nto; p->n_flight = (uint8_t)PLANS[c].nfl;
    p->flags = RC_PLAN_FLAG_C1;
    p->d = PLANS[c].d; p->h = PLANS[c].h; p->k = PLANS[c].k; p->b = PLANS[c].b; p->e_pump = PLANS[c].e_pump;
    p->theta1_to = PLANS[c].theta1_to; p->theta10 = PLANS[c].theta10; p->theta20 = PLANS[c].theta20;
    p->dtheta10 = PLANS[c].dtheta10; p->dtheta20 = PLANS[c].dtheta20; p->theta1f = PLANS[c].theta1f;
    p->theta2f = PLANS[c].theta2f; p->tf = PLANS[c].tf;
    memcpy(p->to_theta2, PLANS[c].to_y, sizeof p->to_theta2);
    memcpy(p->to_slope, PLANS[c].to_m, sizeof p->to_slope);
    memcpy(p->fl_theta2, PLANS[c].fl_y, sizeof p->fl_theta2);
    memcpy(p->fl_dtheta2, PLANS[c].fl_m, sizeof p->fl_dtheta2);
}

/* Plans from the take-off planner itself, d = 2.5 .. 8 m, flown from hanging at rest to a swing on bar B. */
static void test_planner_plans_fly(void **st)
{
    (void)st;
    for (unsigned c = 0; c < sizeof PLANS / sizeof PLANS[0]; c++) {
        static rc_plan_t p;
        plan_of(&p, c, 100 + c);
        static loop_t L;
        loop_init(&L);
        sim_add_bar(&L.sim, p.d, p.h);
        run_for(&L, 300);
        assert_true(rc_phase_plan_ok(&L.beh, &p));
        L.armed = &p;
        const long t0 = L.tick;
        assert_true(run_until(&L, RC_PHASE_TAKEOFF, 40000));
        const double pump_s = (L.tick - t0) * 1e-3;
        assert_true(run_until(&L, RC_PHASE_FLIGHT, 5000));
        const double release_s = (L.tick - t0) * 1e-3;
        float rel[4];
        memcpy(rel, L.tel.release_err, sizeof rel);
        assert_true(run_until(&L, RC_PHASE_SWING, 3000));
        const double pred = L.pred_at_close, close = L.sim.miss_at_close, corr = L.tel.correction;
        double peak_land = 0;
        for (int i = 0; i < 3000; i++) { /* the landing swing: stable, no fault */
            loop_tick(&L);
            assert_int_equal(L.beh.fault, RC_FAULT_NONE);
            if (fabs((double)L.tel.tau) > peak_land) peak_land = fabs((double)L.tel.tau);
        }
        printf("d=%.1f h=%+.1f e_pump %.1f J: pumped %.2f s, released %.2f s after arming, release err (%+.4f %+.4f %+.3f %+.3f), correction "
               "%.3f rad, closed at %.1f mm (predicted miss %.1f mm), landing peak %.1f N m\n", (double)p.d,
               (double)p.h, (double)p.e_pump, pump_s, release_s, (double)rel[0], (double)rel[1], (double)rel[2],
               (double)rel[3], corr, 1e3 * close, 1e3 * pred, peak_land);
        assert_int_equal(L.sim.catches, 1);
        assert_true(close <= 0.02 && pred < 0.005);
        /* from rest: the climb, then the take-off's swing to the release; with the IMU's 0.3 s of calibration
         * (rc_config_t.imu_cal, none here) the first release within 5 s of starting at rest */
        assert_true(pump_s <= 3.6);
        assert_true(release_s <= 4.7);
        assert_int_equal(L.beh.holding, RC_GRIP_B);
    }
}

/* The first leap from rest waits for the identification only when it says the belief is off: on the robot the
 * belief describes it takes off at the climb's first chance; on one whose link a is heavier towards the shoulder
 * (lc1 0.55 m, I1 0.1 kg m^2: A +4.1 %, P +3.3 %) it pumps on until the estimate is trusted, and flies it. */
static void test_first_leap_waits_for_the_identification(void **st)
{
    (void)st;
    const unsigned c = 3; /* d = 6 m, h = 0 */
    static rc_plan_t p;
    plan_of(&p, c, 200);
    double pump_s[2];
    for (int heavy = 0; heavy < 2; heavy++) {
        static loop_t L;
        loop_init(&L);
        L.beh.id_apply = true;
        if (heavy) {
            L.sim.par[0].lc1 = 0.55;
            L.sim.par[0].I1 = 0.1;
        }
        sim_add_bar(&L.sim, p.d, p.h);
        run_for(&L, 300);
        L.armed = &p;
        const long t0 = L.tick;
        assert_true(run_until(&L, RC_PHASE_TAKEOFF, 40000));
        pump_s[heavy] = (L.tick - t0) * 1e-3;
        printf("%s: pumped %.2f s; identification %s, %s, %d rows, P %.4f (belief %.4f)\n",
               heavy ? "link a heavier" : "the belief's robot", pump_s[heavy],
               L.beh.id_est.ok ? "trusted" : "not trusted", L.beh.id_applied ? "applied" : "not applied",
               L.beh.id_est.rows, (double)L.beh.id_est.x[2], (double)L.beh.ident.prior[2]);
        assert_true(heavy ? L.beh.id_applied : !L.beh.id_applied);
    }
    assert_true(pump_s[0] <= 3.6);
    assert_true(pump_s[1] > pump_s[0] + 1.0 && pump_s[1] < 16.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_two_leaps_bar_to_bar),
        cmocka_unit_test(test_planner_plans_fly),
        cmocka_unit_test(test_first_leap_waits_for_the_identification),
        cmocka_unit_test(test_sensor_fault_and_abort),
        cmocka_unit_test(test_overrun_fault),
        cmocka_unit_test(test_saturation_fault),
        cmocka_unit_test(test_landing_takes_energy_out),
        cmocka_unit_test(test_dead_actuator_faults),
        cmocka_unit_test(test_plan_missing_or_invalid),
        cmocka_unit_test(test_takeoff_never_releases_without_plan),
        cmocka_unit_test(test_takeoff_stall_pumps_again),
        cmocka_unit_test(test_a_plan_on_the_way_armed_too_late_is_flown_from_a_back_extreme),
        cmocka_unit_test(test_missed_catch),
        cmocka_unit_test(test_abort_in_air_and_air_faults),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* phase.c: the phase state machine (phase.h, transition table in docs/phases.md).
 *
 * HANG/SWING: damped swing on the natural constraint theta2 = k theta1 + b (PFL); an armed plan -> PUMP.
 * PUMP: energy pumping to the take-off's start energy (the plan's e_pump, then the robot flown's: rc_to_start_t)
 *       under a hard cap; at the first back extreme at the energy -> TAKEOFF.
 * TAKEOFF: the plan's take-off constraint theta2 = phi(theta1); release when theta1 crosses theta10 rising.
 * FLIGHT: the plan's theta2(t) plus the in-flight correction; close the open gripper near the bar -> CATCH.
 * CATCH: on_bar -> swap the links' roles, SWING (impact absorbed by the damped swing); past the window -> FAULT.
 * Faults latch until rc_phase_abort; each has a defined safe behaviour (on a bar: damped swing, holding gripper
 * closed; in the air: both grippers closed, a fixed posture; bad sensors: no torque). */
#include <math.h>
#include "ricochet/firmware.h"
#include "ricochet/fmath.h"
#include "ricochet/ident.h"
#include "robot_params.h"

#define PI_F 3.14159265358979f
#define E_REST 0.05f         /* J: a swing below this has settled: SWING -> HANG */
#define BLEND_TB 0.1f        /* s: time constant of the handover blends */
#define LAND_TB 0.3f         /* s: the same after a catch or an abort: a softer landing (less peak torque) */
#define CATCH_WINDOW 0.1f    /* s after the predicted catch time before a miss is declared */
#define E_CAP_FRAC 0.97f     /* e_pump above this fraction of the over-the-bar energy is refused */
#define E_CAP_TOP 0.99f      /* the pump's hard cap is never above this fraction of it */
#define CLOSE_FRAC 0.75f      /* close at this fraction of catch_tol: the estimate of the tip is a few mm off */
#define STALL_TIME 0.05f     /* s into the take-off after which theta1' <= 0 counts as a stall */
#define RATE_ABSURD (2.0f * (float)RC_ROBOT_RATE_MAX)
#define ANGLE_ABSURD 1e4f    /* rad: no IMU reports this, even unwrapped */
#define LAND_OUT_FRAC 0.9f   /* the landing law hands over to the swing below this fraction of e_wrap */
#define LAND_TIME_MAX 8.0f   /* s: a landing still above that after this long means the torque is not acting */
#define STILL_RATE 0.05f     /* rad/s: hanging still enough to calibrate the IMU (the rates' RMS below) */
#define STILL_TAU 0.1f       /* s: the RMS's averaging time. A test of each tick's rate restarted the stretch on the
                              * rates' noise (the gyro's 0.05 rad/s, a 14-bit encoder's): 2.5 % of noise-class
                              * robots never found 0.3 s still and flew uncalibrated, up to 5 mrad off; most missed */
#define CAL_GIVE_UP 3.0f     /* s in HANG past imu_cal without a still stretch: fly uncalibrated */
#define JAW_TEST_MAX 0.2f    /* s: a jaw test with no closed feedback by then has failed */
#define AGE_MAX 0.05f        /* s: a sample older than this is not predicted forward (sensors_sane flags it) */
#define ID_EVERY 1.0f        /* s of pumping between identification solves */
#define MODEL_VAR_UNKNOWN (0.05f * 0.05f) /* relative variance of a model nobody identified (robot.json) */
#define ID_SIGMAS 3.0f       /* ... and this many of its standard errors */
#define ID_APPLY_MIN 0.005f  /* a base parameter this far (relative) from the belief ... (1 %: model class 184/200; 0.5 %: 196/200) */
#define ID_WAIT_MAX 8.0f     /* s of pumping the first leap waits at most for an identification that says so */
#define TO_START_N 256u      /* steps of the take-off start's pass over its range (takeoff.c; 0.1 % of release rate) */
#define TO_START_STEPS 2u    /* ... per tick (the budget): the pass takes 128 ticks */
#define TO_START_BELOW 0.5f  /* rad: its range reaches this far below the plan's table */
#define TO_START_RANGE 0.1f  /* a start energy this far (relative) from the plan's is not believed */
#define FRIC_EPS 0.05f       /* rad/s: width of the Coulomb compensation's tanh */
/* The take-off entered on a forward swing after a catch (rico_*): the plan's table reached from the swing the catch
 * left, its release's error (z = theta10'^2 / 2 from the present state along the table, rc_to_start_release_z)
 * steered out by a bend of the table until RICO_END before theta10 */
#define RICO_PASS_STEPS 4u   /* steps per tick of its pass, each along the bent table and the shaped one (the swing
                              * does not wait; with them a take-off tick takes up to 9,923 instructions, make
                              * bench-firmware, 6,650 when the pass ran along one table) */
#define RICO_BELOW 0.3f      /* rad: the pass reaches this far below the angle it starts at */
#define RICO_ENTER_BEFORE 0.6f /* rad: entered at least this far before theta10 */
#define RICO_FULL 0.75f      /* rad before theta10: the steering's shape is full up to here (a ramp over 0.25 rad
                              * at 6 rad/s asked the shoulder for 40 N m) */
#define RICO_END 0.25f       /* ... and none from here, where the error is checked and the bend has joined the table */
#define RICO_GO_ERR 0.06f    /* a release z further off than this at RICO_END: not flown */
#define RICO_RELEASE_SLOW 0.015f /* ... and at theta10 a theta1' this far (relative) below the plan's is not released
                                 * (of 100 realistic plants the default course's leap 2 missed at -1.3 to -2.8 %, and
                                 * was caught up to +2.7 %) */
#define RICO_RELEASE_FAST 0.03f  /* ... nor this far above it */
#define RICO_GAIN 1.0f       /* of the amplitude that takes the error out by the model's sensitivity */
#define RICO_SENS_MIN 0.1f   /* relative z per rad: the sensitivity's regularisation (the shape moves the default
                              * course's leap 2 by 0.02-0.3 of z per rad: at 0.5 it steered a tenth) */
#define RICO_SHAPE_AMP 0.05f /* rad: the shape's amplitude in the pass that measures its effect */
#define RICO_AMAX 0.25f      /* rad: the steering's largest offset */
#define RICO_W 30.0f         /* rad/s: its second-order filter's bandwidth (critically damped) */

static const float TAU_MAX = (float)RC_ROBOT_TAU_MAX;

static void enter(rc_behaviour_t *b, int phase)
{
    b->phase = phase;
    b->t_phase = b->t;
}

void rc_phase_init(rc_behaviour_t *b, float period, float catch_tol, float sat_time_max)
{
    *b = (rc_behaviour_t){0};
    b->still_ms = STILL_RATE * STILL_RATE;   /* at the threshold: a robot moving faster is not still from tick 1 */
    b->period = period;
    b->catch_tol = catch_tol;
    b->sat_time_max = sat_time_max;
    b->jaw_t_cmd = -1.0f;
    rc_est_init(&b->est);
    rc_model_init(&b->model[RC_GRIP_A], false);
    rc_model_init(&b->model[RC_GRIP_B], true);
    rc_ident_reset(&b->ident, &b->model[RC_GRIP_A]);
    b->model_var = MODEL_VAR_UNKNOWN;
    b->holding = RC_GRIP_A;
    b->gains.kp = 400.0f;
    b->gains.kd = 40.0f;
    rc_pump_cfg_default(&b->pump_cfg);
    b->k = 0.5f;
    b->b = 0.0f;
    /* standing on the bar, straight: the least energy that goes over it (either holding gripper) */
    const float ea = rc_model_potential(&b->model[RC_GRIP_A], PI_F, 0.0f);
    const float eb = rc_model_potential(&b->model[RC_GRIP_B], PI_F, 0.0f);
    b->e_top = ea < eb ? ea : eb;
    /* link 1 pointing up needs at least this energy (arm folded down); below it theta1 never wraps */
    b->e_wrap[RC_GRIP_A] = rc_model_potential(&b->model[RC_GRIP_A], PI_F, PI_F);
    b->e_wrap[RC_GRIP_B] = rc_model_potential(&b->model[RC_GRIP_B], PI_F, PI_F);
    rc_land_cfg_default(&b->land_cfg, TAU_MAX, (float)RC_ROBOT_RATE_MAX);
    b->t_land = -1e9f; /* no landing yet */
    b->phase = RC_PHASE_HANG;
    b->fault = RC_FAULT_NONE;
}

bool rc_phase_can_arm(const rc_behaviour_t *b)
{
    return b->phase == RC_PHASE_HANG || b->phase == RC_PHASE_SWING;
}

/* Not in flight: its ticks have no room for a plan check (docs/BENCHMARKS.md); a take-off on the way leaves the bar
 * phases no time, so the next plan is received and checked during the take-off and the catch. */
bool rc_phase_can_load(const rc_behaviour_t *b)
{
    return b->phase != RC_PHASE_FLIGHT;
}

static void start_blend(rc_behaviour_t *b, float phi, float dphi, float tb)
{
    b->blend_tb = tb;
    b->blend_y0 = b->js.th2 - phi;
    b->blend_dy0 = b->js.dth2 - dphi * b->js.dth1;
    b->blend_t0 = b->t;
    b->blend_on = true;
}

void rc_phase_abort(rc_behaviour_t *b)
{
    if (b->air) { /* nothing is safer in the air than the catch: honoured once a gripper holds a bar */
        b->abort_pending = true;
        return;
    }
    b->fault = RC_FAULT_NONE;
    b->plan_id = 0u;
    b->abort_pending = false;
    enter(b, RC_PHASE_SWING);
    start_blend(b, b->k * b->js.th1 + b->b, b->k, LAND_TB);
    rc_pump_reset(&b->pump, b->energy);
}

static bool finite_plan(const rc_plan_t *p)
{
    const float f[] = {p->d, p->h, p->k, p->b, p->e_pump, p->theta1_to, p->theta10, p->theta20, p->dtheta10,
                       p->dtheta20, p->theta1f, p->theta2f, p->tf};
    for (unsigned i = 0; i < sizeof f / sizeof f[0]; i++)
        if (!isfinite(f[i]))
            return false;
    for (unsigned i = 0; i < p->n_takeoff && i < RC_PLAN_TABLE_MAX; i++)
        if (!isfinite(p->to_theta2[i]) || !isfinite(p->to_slope[i]))
            return false;
    for (unsigned i = 0; i < p->n_flight && i < RC_PLAN_TABLE_MAX; i++)
        if (!isfinite(p->fl_theta2[i]) || !isfinite(p->fl_dtheta2[i]))
            return false;
    return true;
}

static bool plan_check(rc_behaviour_t *b, const rc_plan_t *p, float *barrier_out)
{
    if (p == NULL || p->plan_id == 0u)
        return false;
    if (p->n_takeoff < 2u || p->n_takeoff > RC_PLAN_TABLE_MAX || p->n_flight < 2u || p->n_flight > RC_PLAN_TABLE_MAX)
        return false;
    if (!finite_plan(p))
        return false;
    if (!(p->theta10 > p->theta1_to) || !(p->tf > 0.05f) || !(p->d > 0.0f))
        return false;
    /* the swing constraint must keep PFL regular: 1 + k d12/d11 > 0 (k > -1 always suffices for TABLE I) */
    if (!(p->k > -1.0f && p->k < 2.0f) || !(p->b > -1.0f && p->b < 1.0f))
        return false;
    /* the pump's target must lie below going over the bar on this constraint */
    if (!(b->bar_ok && b->bar_hold == b->holding && b->bar_k == p->k && b->bar_b == p->b)) {
        b->bar_val = rc_swing_barrier(&b->model[b->holding], p->k, p->b);
        b->bar_k = p->k;
        b->bar_b = p->b;
        b->bar_hold = b->holding;
        b->bar_ok = true;
    }
    const float barrier = b->bar_val;
    if (barrier_out)
        *barrier_out = barrier;
    if (!(p->e_pump > 0.0f && p->e_pump <= E_CAP_FRAC * barrier))
        return false;
    return true;
}

bool rc_phase_plan_ok(rc_behaviour_t *b, const rc_plan_t *p)
{
    return plan_check(b, p, NULL);
}

static void tables_from_leap(rc_behaviour_t *b)
{
    const rc_plan_t *p = &b->leap;
    b->to_tab = (rc_table_t){p->to_theta2, p->to_slope, p->n_takeoff, p->theta1_to, p->theta10, false};
    b->fl_tab = (rc_table_t){p->fl_theta2, p->fl_dtheta2, p->n_flight, 0.0f, p->tf, true};
}

static bool sensors_sane(const rc_inputs_t *in)
{
    if (!in->sensors_ok)
        return false;
    if (!(in->sample_age >= 0.0f && in->sample_age <= AGE_MAX)) /* stale (or NaN): not this tick's robot */
        return false;
    const float v[4] = {in->phi_a, in->dphi_a, in->q, in->dq};
    for (int i = 0; i < 4; i++)
        if (!isfinite(v[i]))
            return false;
    if (fabsf(in->phi_a) > ANGLE_ABSURD || fabsf(in->q) > (float)RC_ROBOT_THETA2_MAX + 0.35f)
        return false;
    if (fabsf(in->dphi_a) > 3.0f * RATE_ABSURD || fabsf(in->dq) > RATE_ABSURD)
        return false;
    return true;
}

/* The estimate (sensor frame) -> the model frame of the holding (or releasing) gripper (hal.h). */
static void js_from_est(rc_behaviour_t *b)
{
    const float phi_a = b->est.ch[0].ang, dphi_a = b->est.ch[0].rate, q = b->est.ch[1].ang, dq = b->est.ch[1].rate;
    rc_joint_t j;
    if (b->holding == RC_GRIP_A) {
        j.th1 = phi_a; j.th2 = q; j.dth1 = dphi_a; j.dth2 = dq;
    } else {
        j.th1 = phi_a + q + PI_F; j.th2 = -q; j.dth1 = dphi_a + dq; j.dth2 = -dq;
    }
    if (b->air) /* continuous through somersaults */
        j.th1 = b->th1_prev + rc_wrap_pi(j.th1 - b->th1_prev);
    else if (j.th1 > PI_F || j.th1 < -PI_F) /* (the wrap's floor only when it is needed: the tick budget) */
        j.th1 = rc_wrap_pi(j.th1);
    b->th1_prev = j.th1;
    b->js = j;
}

static void sample_of(const rc_behaviour_t *b, const rc_inputs_t *in, float z[4])
{
    z[0] = in->phi_a - b->imu_bias;
    z[1] = in->dphi_a;
    z[2] = in->q;
    z[3] = in->dq;
}

/* An impact changed the rates at once: the estimate takes them from the sample whole (in the holding frame) and the
 * energy follows. */
static void rates_from_sample(rc_behaviour_t *b, const rc_inputs_t *in)
{
    float z[4];
    sample_of(b, in, z);
    rc_est_take_rates(&b->est, z);
    js_from_est(b);
    b->energy = rc_model_energy(&b->model[b->holding], &b->js);
}

/* The sample itself in the model frame (no estimate): the identification's shoulder increments and the flight's
 * fit are made of it, so a model that is off does not colour them through the estimator's prediction. */
static rc_joint_t raw_joint(const rc_behaviour_t *b, const rc_inputs_t *in)
{
    float z[4];
    sample_of(b, in, z);
    rc_joint_t j;
    if (b->holding == RC_GRIP_A) {
        j.th1 = z[0]; j.th2 = z[2]; j.dth1 = z[1]; j.dth2 = z[3];
    } else {
        j.th1 = z[0] + z[2] + PI_F; j.th2 = -z[2]; j.dth1 = z[1] + z[3]; j.dth2 = -z[3];
    }
    return j;
}

/* Sensors -> the estimate: predicted with the model's accelerations for the torque in force (hanging, or in
 * flight), corrected with the sample, which the port says is sample_age old (estimate.h). */
static float friction_comp(const rc_behaviour_t *b);

static void to_model(rc_behaviour_t *b, const rc_inputs_t *in)
{
    float z[4], acc[2] = {0.0f, 0.0f};
    sample_of(b, in, z);
    if (b->est.init) {
        const rc_dyn_t *d = b->air ? &b->model[b->holding].fly : &b->model[b->holding].hang;
        /* the torque that acts: the command through the motor's identified lag, less the identified shoulder
         * friction (the command carries its compensation; the joint takes it back) */
        const float tc = b->tau_mean - friction_comp(b);
        float a1, a2;
        rc_dyn_accel(d, &b->js, tc, &a1, &a2);
        if (b->holding == RC_GRIP_A) {
            acc[0] = a1; acc[1] = a2;
        } else {
            acc[0] = a1 + a2; acc[1] = -a2;
        }
    }
    const float age = in->sample_age > 0.0f && in->sample_age < AGE_MAX ? in->sample_age : 0.0f;
    b->age = age;
    rc_est_step(&b->est, z, acc, age, b->period);
    js_from_est(b);
}

/* Hanging still before the first leap: the mean of theta1 minus where gravity puts it (the CoM below the bar)
 * is the IMU's offset. Any motion restarts the stretch. */
static void calibrate_imu(rc_behaviour_t *b, const rc_inputs_t *in)
{
    if (b->bias_done || b->imu_cal <= 0.0f) {
        b->bias_done = true;
        return;
    }
    const rc_model_t *m = &b->model[b->holding];
    b->still_ms += (b->period / STILL_TAU) * (b->js.dth1 * b->js.dth1 + b->js.dth2 * b->js.dth2 - b->still_ms);
    const bool still = b->still_ms < STILL_RATE * STILL_RATE;
    if (!still) {
        b->bias_sum = 0.0f;
        b->bias_n = 0;
        b->t_still = b->t;
    } else {
        /* the raw samples, not the estimate: their noise averages out over the stretch, the estimate's would not
         * (it is the noise already filtered, correlated over the whole stretch) */
        float z[4];
        sample_of(b, in, z);
        const float th2 = b->holding == RC_GRIP_A ? z[2] : -z[2];
        const float th1 = b->holding == RC_GRIP_A ? z[0] : z[0] + z[2] + PI_F;
        float s2, c2;
        rc_sincosf(th2, &s2, &c2);
        const float eq = -rc_atanf(m->Q * s2 / (m->P + m->Q * c2));   /* P > Q: the denominator stays > 0 */
        b->bias_sum += rc_wrap_pi(th1 - eq);
        b->bias_n++;
        if (b->t - b->t_still >= b->imu_cal && b->bias_n > 0) {
            const float off = b->bias_sum / (float)b->bias_n;
            b->imu_bias += off;
            b->est.ch[0].ang -= off;
            b->bias_done = true;
            js_from_est(b);
        }
    }
    if (!b->bias_done && b->t - b->t_phase > b->imu_cal + CAL_GIVE_UP)
        b->bias_done = true; /* never still: fly on the uncalibrated IMU */
}

/* Closes the open (non-holding) gripper once while pumping and times the closed feedback: that gripper's own
 * closing time, the lead its catch command gets. Returns that gripper's command. */
static bool jaw_test(rc_behaviour_t *b, const rc_inputs_t *in, int free_grip)
{
    if (b->grip_lead <= 0.0f || b->jaw_time[free_grip] != 0.0f)
        return false;
    if (b->jaw_t_cmd < 0.0f) {
        if (in->grip_closed[free_grip])
            return false;   /* wait for the jaws to be open */
        b->jaw_t_cmd = b->t;
        return true;
    }
    if (in->grip_closed[free_grip]) {
        /* closed within the last period: the command went out jaw_time before that on average */
        b->jaw_time[free_grip] = b->t - b->jaw_t_cmd;
        b->jaw_t_cmd = -1.0f;
        return false;
    }
    if (b->t - b->jaw_t_cmd > JAW_TEST_MAX) {
        b->jaw_time[free_grip] = -1.0f;
        b->jaw_t_cmd = -1.0f;
        return false;
    }
    return true;
}

static float blend_offset(const rc_behaviour_t *b, float *doff, float *ddoff)
{
    float off = 0.0f;
    *doff = 0.0f;
    *ddoff = 0.0f;
    if (b->blend_on)
        rc_blend_eval(b->blend_y0, b->blend_dy0, b->blend_tb, b->t - b->blend_t0, &off, doff, ddoff);
    return off;
}

/* Landing on a bar: above e_wrap the swing may go over the top, where theta1 wraps and k theta1 + b jumps, and
 * the natural constraint's PFL would ask for more than the actuator has: the bounded landing law takes the energy
 * out; below LAND_OUT_FRAC e_wrap the swing law takes over through a C1 blend from the present state. */
static void land_end(rc_behaviour_t *b)
{
    b->landing = false;
    rc_ident_reset(&b->ident, &b->model[b->holding]);   /* rows from the swing after the landing */
    b->t_land = b->t;
    start_blend(b, b->k * b->js.th1 + b->b, b->k, LAND_TB);
    rc_pump_reset(&b->pump, b->energy);
}

static void land_update(rc_behaviour_t *b)
{
    const float ew = b->e_wrap[b->holding];
    if (b->landing && b->energy < LAND_OUT_FRAC * ew) {
        land_end(b);
    } else if (!b->landing && b->energy > ew && b->impact_hold == 0) {
        b->landing = true;
        b->t_land = b->t;
    }
}

/* The same with the next leap armed (e_pump and the barrier of its constraint known): the landing's target
 * (rc_land_target, rc_land_done): no landing below it; a landing ends there. True when a landing ended. */
static bool land_update_to_leap(rc_behaviour_t *b, const rc_plan_t *plan)
{
    const float e_t = rc_land_target(&b->land_cfg, plan->e_pump, b->checked_barrier);
    if (b->landing && rc_land_done(&b->land_cfg, e_t, plan->e_pump, b->energy, b->js.dth2)) {
        land_end(b);
        return true;
    }
    if (!b->landing && b->energy > b->e_wrap[b->holding] && b->energy >= e_t && b->impact_hold == 0) {
        b->landing = true;
        b->t_land = b->t;
    }
    return false;
}

/* Swing on the natural constraint with the pump's offset (damping when e_target is below the energy); the
 * landing law instead while landing. */
/* The shoulder's identified friction, given back: viscous, and Coulomb through a tanh (no chatter at rest). */
static float friction_comp(const rc_behaviour_t *b)
{
    const float w = b->js.dth2;
    if (b->fric_cc == 0.0f)   /* none identified (or none there): no tanh to pay for */
        return b->fric_cv * w;
    return b->fric_cv * w + b->fric_cc * rc_tanhf(w / FRIC_EPS);
}

/* The estimate's largest relative distance from the identification's prior (the model it started from). */
static float est_off(const rc_behaviour_t *b)
{
    float off = 0.0f;
    for (int i = 0; i < 4; i++) {
        const float d = fabsf(b->id_est.x[i] / b->ident.prior[i] - 1.0f);
        off = d > off ? d : off;
    }
    return off;
}

/* Each ID_EVERY of pumping: solve the identification; a trusted estimate becomes the robot the firmware flies. */
/* (true: it solved in this tick) */
static bool identify(rc_behaviour_t *b)
{
    if (b->t - b->t_id < ID_EVERY)
        return false;
    b->t_id = b->t;
    rc_ident_solve(&b->ident, &b->id_est);
    if (!b->id_est.ok)
        return true;
    b->fric_cv = b->id_est.x[4] > 0.0f ? b->id_est.x[4] : 0.0f;
    b->fric_cc = b->id_est.x[5] > 0.0f ? b->id_est.x[5] : 0.0f;
    /* the model only when the swing refutes the belief: a base parameter both ID_APPLY_MIN and ID_SIGMAS standard
     * errors off it (the flight's rotation goes with the inertias, and a 0.2 % change of them moves the catch
     * by centimetres, so a belief that is right is kept as it is) */
    bool refuted = false;
    for (int i = 0; i < 4; i++)
        refuted = refuted || (fabsf(b->id_est.x[i] / b->ident.prior[i] - 1.0f) >= ID_APPLY_MIN
                              && fabsf(b->id_est.x[i] - b->ident.prior[i]) > ID_SIGMAS * b->id_est.se[i]);
    const float off = est_off(b);
    /* flown only from the first bar's pump from rest (the longest and cleanest excitation): a later bar's pump,
     * 3-6 s after a catch, gives fewer rows than the estimate needs, and flying them did not help the traverse
     * (docs/robustness.md); they are reported */
    if (b->leaps_done > 0)
        return true;
    /* how well the model flown is known (the flight's CoM scale weighs by it): a belief the estimate confirmed
     * is off by up to their distance */
    b->model_var = (off * off + b->id_est.se_rel * b->id_est.se_rel);
    rc_model_t m, sw;
    if (!b->id_apply || !refuted || !rc_ident_robot(&b->id_est, &b->model[b->holding], &m, &sw)) {
        /* the latest estimate does not refute the belief: fly the belief (an earlier, rougher estimate that
         * did is withdrawn) */
        if (b->id_applied) {
            rc_model_init(&b->model[RC_GRIP_A], false);
            rc_model_init(&b->model[RC_GRIP_B], true);
            b->id_applied = false;
            b->bar_ok = false;
            b->energy = rc_model_energy(&b->model[b->holding], &b->js);
            b->to_start_due = true;
        }
        return true;
    }
    b->model[b->holding] = m;
    b->model[1 - b->holding] = sw;
    b->id_applied = true;
    b->model_var = b->id_est.se_rel * b->id_est.se_rel;
    b->bar_ok = false; /* a new model: a new barrier */
    b->energy = rc_model_energy(&b->model[b->holding], &b->js);
    b->to_start_due = true; /* and a new start for the take-off */
    return true;
}

/* The first leap from rest waits for the identification only when it has something to say: its latest estimate,
 * trusted or not yet (a pump from rest reaches its energy within about 3.5 s, before the identification has the
 * rows it trusts), puts a base parameter ID_APPLY_MIN off the belief; then until it is trusted (and applied),
 * at most ID_WAIT_MAX of pumping. */
static bool ident_allows(const rc_behaviour_t *b)
{
    if (!b->id_apply || b->leaps_done > 0 || b->id_est.ok || b->t - b->t_phase > ID_WAIT_MAX)
        return true;
    if (b->id_est.rows == 0)
        return false;   /* no estimate yet */
    return est_off(b) < ID_APPLY_MIN;
}

static float swing_torque(rc_behaviour_t *b, float e_target, float e_cap)
{
    if (b->landing)
        return rc_land_torque(&b->land_cfg, &b->model[b->holding].hang, &b->js);
    rc_ref_t r = {b->k * b->js.th1 + b->b, b->k, 0.0f, 0.0f, 0.0f, 0.0f};
    rc_pump_step(&b->pump, &b->pump_cfg, &b->model[b->holding].hang, &b->js, b->energy, e_target, e_cap, b->period,
                 &r);
    float d, dd;
    r.off += blend_offset(b, &d, &dd);
    r.doff += d;
    r.ddoff += dd;
    return rc_pfl_torque(&b->model[b->holding].hang, &b->js, &r, &b->gains, 0, 0) + friction_comp(b);
}

/* A take-off on the way's reference at theta1: the plan's table (phi, phi', phi''), the bend from the catch's
 * posture onto it (y, y', y''; rico_bend, which its pass runs along too) and the steering's shape (w, w', w''; its
 * ends on the pass's nodes). */
static void rico_table(const rc_behaviour_t *b, float tab[3], float bend[3], float shape[3])
{
    rc_table_eval(&b->to_tab, b->js.th1, &tab[0], &tab[1], &tab[2]);
    rc_bend_eval(&b->rico_bend, b->js.th1, &bend[0], &bend[1], &bend[2]);
    rc_offset_shape(b->js.th1, b->to_start.sh_full, b->to_start.sh_end, &shape[0], &shape[1], &shape[2]);
}

static float takeoff_torque(rc_behaviour_t *b)
{
    rc_ref_t r = {0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
    if (b->rico) {
        /* the table bent from the catch's posture, and the steering's amp w(theta1), amp moving in time */
        float tab[3], y[3], w[3];
        rico_table(b, tab, y, w);
        r.phi = tab[0] + (y[0] + b->rico_amp * w[0]);
        r.dphi = tab[1] + (y[1] + b->rico_amp * w[1]);
        r.ddphi = tab[2] + (y[2] + b->rico_amp * w[2]);
        r.off = blend_offset(b, &r.doff, &r.ddoff);
        r.doff += b->rico_damp * w[0];
        r.ddoff += b->rico_ddamp * w[0] + 2.0f * b->rico_damp * w[1] * b->js.dth1;
    } else {
        rc_table_eval(&b->to_tab, b->js.th1, &r.phi, &r.dphi, &r.ddphi);
        r.off = blend_offset(b, &r.doff, &r.ddoff);
    }
    return rc_pfl_torque(&b->model[b->holding].hang, &b->js, &r, &b->gains, 0, 0) + friction_comp(b);
}

/* theta1' of a swing with angular momentum p1 about the bar at theta1 put on the constraint (phi, phi'):
 * p1 / (d11 + d12 phi'), the arm's own inertia at phi. */
static float rate_on(const rc_dyn_t *d, float p1, float phi, float dphi)
{
    float d11, d12, d22;
    rc_dyn_mass(d, phi, &d11, &d12, &d22);
    const float a = d11 + d12 * dphi;
    return a > 0.0f ? p1 / a : 0.0f;
}

/* The release a swing heads for along the take-off table from this state: its z = theta1'^2 / 2 through the pass
 * (rc_to_start_release_z), relative to the plan's, less 1; *sens: what amplitude 1 of the steering's shape from
 * here on does to that (relative z per rad), by the pass along the table with the shape on it. The swing's state
 * is its angular momentum about the bar, p1, put on each table: the shoulder's torque moves theta1' and theta2'
 * against each other but not p1, so the steering's own arm motion (20 ms of it took theta1' 10 % down and the
 * release read 45 % short) is not read as an error. The model's sensitivity, not a rule of thumb: the gravity
 * torque's lever alone (g W5 cos(theta1 + theta2)) has the wrong sign over most of the default course's leap 2
 * (it steered a realistic plant's 2 % to 46 %). False where the pass does not reach or the swing is not heading
 * for the release. */
static bool rico_error(const rc_behaviour_t *b, float *err, float *sens)
{
    const rc_dyn_t *d = &b->model[b->holding].hang;
    float d11, d12, d22, tab[3], y[3], w[3], z0, z1;
    rc_dyn_mass(d, b->js.th2, &d11, &d12, &d22);
    const float p1 = d11 * b->js.dth1 + d12 * b->js.dth2;
    rico_table(b, tab, y, w);
    const float phi = tab[0] + y[0], dphi = tab[1] + y[1], amp = b->to_start.sh_amp;
    const float r0 = rate_on(d, p1, phi, dphi), r1 = rate_on(d, p1, phi + amp * w[0], dphi + amp * w[1]);
    if (!(r0 > 0.0f && r1 > 0.0f) || !rc_to_start_release_z(&b->to_start, b->js.th1, 0.5f * r0 * r0, &z0)
        || !rc_to_start_release_z_shaped(&b->to_start, b->js.th1, 0.5f * r1 * r1, &z1))
        return false;
    *err = z0 / b->to_start.z_rel - 1.0f;
    *sens = (z1 - z0) / (amp * b->to_start.z_rel);
    return true;
}

/* A plan made to take off on the way (RC_PLAN_FLAG_ON_THE_WAY: its table starts at the catch before it) enters its
 * take-off as it starts, on the forward swing after that catch, early enough to steer the rest out; else (the swing
 * turned back first, or is past that) it is pumped for from a back extreme like any plan. */
static bool rico_may_enter(rc_behaviour_t *b)
{
    if (!(b->leap.flags & RC_PLAN_FLAG_ON_THE_WAY) || !b->rico_open || b->js.dth1 <= 0.0f
        || b->js.th1 > b->leap.theta10 - RICO_ENTER_BEFORE)
        return false;
    b->rico = true;
    b->rico_open = false;   /* one try per catch */
    b->rico_checked = false;
    b->rico_amp = b->rico_damp = b->rico_ddamp = b->rico_cmd = 0.0f;
    b->rico_err = 0.0f;
    return true;
}

/* Each tick of such a take-off: the offset that steers its release to the plan's, RICO_GAIN of the amplitude the
 * sensitivity says would take the error out, on the shape (full until RICO_FULL before theta10, none from
 * RICO_END); there, a release still RICO_GO_ERR off is not flown (false). */
static bool rico_steer(rc_behaviour_t *b)
{
    float err = 0.0f, sens = 0.0f;
    const bool known = rico_error(b, &err, &sens);
    const float to_go = b->leap.theta10 - b->js.th1;
    if (known)
        b->rico_err = err;
    if (to_go > RICO_END && known) {
        /* the amplitude that takes the error out, regularised where the shape has little effect (its
         * sensitivity goes through zero on the way) */
        const float cmd = -RICO_GAIN * err * sens / (sens * sens + RICO_SENS_MIN * RICO_SENS_MIN);
        b->rico_cmd = cmd > RICO_AMAX ? RICO_AMAX : (cmd < -RICO_AMAX ? -RICO_AMAX : cmd);
    }
    const float dt = b->period;
    b->rico_ddamp = RICO_W * RICO_W * (b->rico_cmd - b->rico_amp) - 2.0f * RICO_W * b->rico_damp;
    b->rico_damp += dt * b->rico_ddamp;
    b->rico_amp += dt * b->rico_damp;
    if (to_go <= RICO_END && !b->rico_checked) {
        b->rico_checked = true;
        if (!known || fabsf(b->rico_err) > RICO_GO_ERR)
            return false;
    }
    return true;
}

static void set_start_energy(rc_behaviour_t *b, float e);

/* A take-off on the way that cannot be flown (heading off its release at RICO_END, off its rate at theta10, or
 * stalled): the same plan from a back extreme instead. Its table goes on below the catch angle back to the pump
 * constraint, and its e_pump is the rest start's there (tools/ricochet/plan/ricochet.py, fit_transition): the swing
 * is pumped (or damped) on that constraint to it and takes off at its back extreme, like any plan, to the same
 * release, so the plan after it stands. */
static void rico_fall_back(rc_behaviour_t *b)
{
    b->rico = false;
    b->rico_open = false;
    start_blend(b, b->k * b->js.th1 + b->b, b->k, BLEND_TB);
    rc_pump_reset(&b->pump, b->energy);
    set_start_energy(b, b->leap.e_pump);
    b->to_start_due = true;   /* the pass over the whole table: the rest start, for the robot flown */
    b->to_start_known = false;
    enter(b, RC_PHASE_PUMP);
}

/* In the air after a fault: hold the plan's catch posture without corrections. */
static float air_hold_torque(rc_behaviour_t *b)
{
    rc_ref_t r = {0.0f, 0.0f, 0.0f, b->leap.plan_id != 0u ? b->leap.theta2f : 0.0f, 0.0f, 0.0f};
    return rc_pfl_torque(&b->model[b->holding].fly, &b->js, &r, &b->gains, 0, 0);
}

static unsigned raise_fault(rc_behaviour_t *b, int fault, const rc_plan_t *plan)
{
    b->fault = fault;
    enter(b, RC_PHASE_FAULT);
    b->flight.frozen = true;
    rc_pump_reset(&b->pump, b->energy);
    const bool used = b->plan_id != 0u || plan != NULL;
    b->plan_id = 0u;
    return used ? RC_EV_LEAP_DONE : 0u;
}

/* One sample of the accelerometer's calibration: hanging from gripper a on a bar, the IMU angle calibrated. */
static void acc_cal_sample(rc_behaviour_t *b, const rc_inputs_t *in)
{
    if (!in->acc_ok || !isfinite(in->acc_a[0]) || !isfinite(in->acc_a[1]))
        return;
    const float g = b->model[RC_GRIP_A].g;
    float sp, cp;
    rc_sincosf(in->phi_a - b->imu_bias, &sp, &cp);
    const float x[2] = {-g * cp, g * sp};
    if (b->acc_n == 0)
        for (int i = 0; i < 2; i++) {
            b->acc_x0[i] = x[i];
            b->acc_y0[i] = in->acc_a[i];
        }
    for (int i = 0; i < 2; i++) {
        const float X = x[i] - b->acc_x0[i], Y = in->acc_a[i] - b->acc_y0[i];
        b->acc_S[i][0] += X;
        b->acc_S[i][1] += X * X;
        b->acc_S[i][2] += Y;
        b->acc_S[i][3] += X * Y;
    }
    b->acc_n++;
}

#define ACC_CAL_N 1000L       /* samples (1 s) before the accelerometer is trusted */
#define ACC_CAL_VAR 1.0f      /* (m/s^2)^2: gravity's reading must vary this much on an axis to fit its gain */
#define ACC_GAIN_MAX 0.2f     /* a gain this far from 1 is a broken sensor: not used */

/* Each axis' gain and offset from the sums (least squares of measured on gravity's reading); an axis that did not
 * swing enough keeps gain 1. */
static void acc_cal_solve(rc_behaviour_t *b)
{
    if (b->acc_refined)
        return;   /* a take-off from gripper b measured it better (flight_acc) */
    b->acc_cal = false;
    if (b->acc_n < ACC_CAL_N)
        return;
    const float n = (float)b->acc_n;
    for (int i = 0; i < 2; i++) {
        const float mx = b->acc_S[i][0] / n, my = b->acc_S[i][2] / n;
        const float vxx = b->acc_S[i][1] / n - mx * mx, vxy = b->acc_S[i][3] / n - mx * my;
        const float k = vxx > ACC_CAL_VAR ? vxy / vxx : 1.0f;
        if (!(fabsf(k - 1.0f) < ACC_GAIN_MAX))
            return;
        b->acc_gain[i] = k;
        b->acc_off[i] = (b->acc_y0[i] + my) - k * (b->acc_x0[i] + mx);
        b->acc_c[i] = b->acc_x0[i] + mx;   /* where the line is best known: its errors turn about it */
    }
    b->acc_cal = true;
}

/* The accelerometer's sample to the flight (calibrated), tf after the release. */
static void flight_acc(rc_behaviour_t *b, const rc_inputs_t *in, float tf)
{
    if (!b->acc_cal || !in->acc_ok)
        return;
    const rc_joint_t raw = raw_joint(b, in);
    const float ts = tf - b->age;
    if (b->holding == RC_GRIP_B && ts > 0.0f && b->acc_hang.on) {
        /* the take-off's last sample is in: its measure of the calibration's errors is the calibration now */
        float eps;
        if (rc_acc_hang_gain_err(&b->acc_hang, &eps)) {
            b->acc_gain[0] /= 1.0f + eps;
            b->acc_off[0] += b->acc_gain[0] * eps * b->acc_c[0];
            b->acc_refined = true;
        }
        b->acc_hang.on = false;
    }
    const float acc[2] = {(in->acc_a[0] - b->acc_off[0]) / b->acc_gain[0],
                          (in->acc_a[1] - b->acc_off[1]) / b->acc_gain[1]};
    if (b->holding == RC_GRIP_B && ts <= 0.0f && b->acc_hang.on) {
        /* a sample still taken on the bar: the take-off's fit follows the sensor to it, the flight's reference */
        if (b->air)   /* (the release tick's own sample the take-off has taken already) */
            rc_acc_hang_sample(&b->acc_hang, &raw, in->phi_a - b->imu_bias, acc, b->period);
        float sp[2], vp[2], dl[2];
        if (rc_acc_hang_state(&b->acc_hang, sp, vp, dl))
            rc_flight_acc_carry(&b->flight, sp, vp, dl);
    }
    rc_flight_acc_sample(&b->flight, &raw, in->phi_a - b->imu_bias, acc, ts, b->holding == RC_GRIP_B, b->period);
}

/* The take-off from gripper b: the accelerometer (the far end) against the angles, from the take-off's first
 * sample on (flight.c, rc_acc_hang_t): the sensor's state at the release. */
static void takeoff_acc(rc_behaviour_t *b, const rc_inputs_t *in)
{
    if (b->holding != RC_GRIP_B || !b->acc_cal || !in->acc_ok)
        return;
    const rc_joint_t raw = raw_joint(b, in);
    const float phi = in->phi_a - b->imu_bias;
    if (!b->acc_hang.on) {
        rc_acc_hang_start(&b->acc_hang, &b->model[RC_GRIP_B], &raw, phi, b->acc_c[0]);
        return;
    }
    const float acc[2] = {(in->acc_a[0] - b->acc_off[0]) / b->acc_gain[0],
                          (in->acc_a[1] - b->acc_off[1]) / b->acc_gain[1]};
    rc_acc_hang_sample(&b->acc_hang, &raw, phi, acc, b->period);
}

/* The pump's target: the energy the take-off starts from, and the cap a margin above it for the swing's own energy
 * wobble, below going over the bar. */
static void set_start_energy(rc_behaviour_t *b, float e)
{
    b->e_start = e;
    b->e_cap = e + (0.1f * e > 1.0f ? 0.1f * e : 1.0f);
    if (b->e_cap > E_CAP_TOP * b->leap_barrier)
        b->e_cap = E_CAP_TOP * b->leap_barrier;
}

/* The plan's release rate is what its robot reaches at theta10 from the back extreme at e_pump; the robot flown
 * (its identified model) reaches it from another start (takeoff.c, rc_to_start_t): the pass runs over the pump's
 * ticks and its start's energy becomes the pump's target. A pass that fails, or a start implausibly far from the
 * plan's, leaves the target where it was. */
static void start_energy_tick(rc_behaviour_t *b)
{
    const rc_dyn_t *d = &b->model[b->holding].hang;
    if (b->to_start_due) {
        b->to_start_due = false;
        /* a take-off on the way needs the pass from its present angle only (it heads for the release, no start to
         * find); else down to below the table's start */
        float lo = b->leap.theta1_to - TO_START_BELOW;
        const float span = b->leap.theta10 - lo;
        if (b->rico)
            lo = b->js.th1 - RICO_BELOW;
        /* the same step; twice it for a take-off on the way (its error is judged to 3 %, not a start to 0.1 %) */
        const float n = (float)(b->rico ? TO_START_N / 2u : TO_START_N) * (b->leap.theta10 - lo) / span;
        rc_to_start_begin(&b->to_start, d, &b->to_tab, b->leap.theta10, b->leap.dtheta10, lo,
                          n < (float)(RC_TO_START_REC - 1u) ? (unsigned)n : RC_TO_START_REC - 1u);
        if (b->rico) {
            rc_to_start_bend(&b->to_start, &b->rico_bend);
            rc_to_start_shape(&b->to_start, RICO_SHAPE_AMP, b->leap.theta10 - RICO_FULL, b->leap.theta10 - RICO_END);
        }
        return;
    }
    const rc_to_start_state_t st =
        rc_to_start_step(&b->to_start, d, &b->to_tab, b->rico ? RICO_PASS_STEPS : TO_START_STEPS);
    if (st == RC_TO_START_FAILED)
        b->to_start_known = true;   /* (the target stays) */
    if (st != RC_TO_START_FOUND)
        return;
    b->to_start.state = RC_TO_START_IDLE;
    b->to_start_known = true;
    float phi, dphi, ddphi;
    rc_table_eval(&b->to_tab, b->to_start.th_start, &phi, &dphi, &ddphi);
    const float e = rc_model_potential(&b->model[b->holding], b->to_start.th_start, phi);
    if (fabsf(e / b->leap.e_pump - 1.0f) < TO_START_RANGE && e <= E_CAP_FRAC * b->leap_barrier)
        set_start_energy(b, e);
}

/* The leap's first pass (about 0.13 s) is waited for, so that the take-off starts from the robot's own start; a
 * pass for a newer model is not (each identification solve begins one, and a swing whose period is a whole number of
 * solves would meet its back extreme inside the pass every time): its predecessor's start stands until it ends. */
static bool start_energy_known(const rc_behaviour_t *b)
{
    return b->to_start_known;
}

static void start_leap(rc_behaviour_t *b, const rc_plan_t *plan, float barrier)
{
    b->leap = *plan;
    b->plan_id = plan->plan_id;
    tables_from_leap(b);
    /* the plan's swing constraint, entered through a blend from the present one */
    b->k = plan->k;
    b->b = plan->b;
    start_blend(b, b->k * b->js.th1 + b->b, b->k, BLEND_TB);
    rc_pump_reset(&b->pump, b->energy);
    if (b->t - b->t_id >= ID_EVERY)
        b->t_id = b->t - 0.5f * ID_EVERY;   /* not in the arming tick (the tick budget): half a second on */
    b->leap_barrier = barrier;
    set_start_energy(b, plan->e_pump);
    b->to_start_due = true;   /* the pass for the robot flown begins on the next tick */
    b->to_start_known = false;
    b->rico = false;          /* (rico_may_enter says whether this leap takes off on the way) */
    enter(b, RC_PHASE_PUMP);
}

static void release(rc_behaviour_t *b, const rc_inputs_t *in)
{
    const rc_plan_t *p = &b->leap;
    /* the release state is the estimate's (the CoM parabola is fixed by it); from here on the flight's dynamics */
    rc_est_new_dynamics(&b->est);
    b->release_err[0] = b->js.th1 - p->theta10;
    b->release_err[1] = b->js.th2 - p->theta20;
    b->release_err[2] = b->js.dth1 - p->dtheta10;
    b->release_err[3] = b->js.dth2 - p->dtheta20;
    rc_flight_start(&b->flight, &b->model[b->holding], &b->fl_tab, &b->js, p->d, p->h, p->tf);
    acc_cal_solve(b);
    flight_acc(b, in, 0.0f);   /* the accelerometer's reference: this sample, taken on the bar */
    {   /* the model frame's rates: holding a, theta1' is link a's (the IMU); holding b, link a's plus the
         * shoulder's */
        const float va = rc_est_chan_rate_var(&b->est, 0), vq = rc_est_chan_rate_var(&b->est, 1);
        rc_flight_set_rate_var(&b->flight, b->holding == RC_GRIP_A ? va : va + vq, vq);
    }
    rc_flight_set_incr_var(&b->flight, rc_est_gyro_var(&b->est) * b->period * b->period);
    rc_flight_set_model_var(&b->flight, b->model_var);
    if (b->grip_lead > 0.0f) /* the jaws close on the tick grid, their closing time after the command */
        rc_flight_set_catch_grid(&b->flight, b->period, b->jaw_time[1 - b->holding] > 0.0f
                                                            ? b->jaw_time[1 - b->holding] : b->grip_lead);
    b->t_release = b->t;
    b->air = true;
    b->th1_prev = b->js.th1;
    b->correction = 0.0f;
    b->pred_miss = 0.0f;
    enter(b, RC_PHASE_FLIGHT);
}

/* Both frames' models rebuilt from frame `g`'s hanging A, C, P, Q with a total mass M and link lengths l1, l2 in
 * that frame (m2 scaled with the mass; the swapped model's base parameters follow from them); false if that is
 * not a physical robot (the models stay). */
static bool rebuild_models(rc_behaviour_t *b, int g, float M, float l1, float l2)
{
    const rc_model_t *h = &b->model[g];
    rc_ident_est_t e = {0};
    e.x[0] = h->hang.A;
    e.x[1] = h->hang.C;
    e.x[2] = h->P;
    e.x[3] = h->Q;
    rc_model_t belief = *h, m, sw;
    belief.m2 = h->m2 * M / h->M;
    belief.M = M;
    belief.l1 = l1;
    belief.l2 = l2;
    if (!rc_ident_robot(&e, &belief, &m, &sw))
        return false;
    b->model[g] = m;
    b->model[1 - g] = sw;
    return true;
}

/* The flight's accelerometer measured the CoM's offsets u1 = P/M and u2 = Q/M: the total mass they imply is what
 * no hanging motion shows (the weighed one is up to 0.5 % off), and the swapped model's base parameters follow from
 * the hanging ones and it (docs/control.md): both frames are rebuilt with it. */
#define MASS_RANGE 0.02f   /* a mass this far from the model's is not believed */
static void mass_from_flight(rc_behaviour_t *b)
{
    const rc_flight_t *f = &b->flight;
    const rc_model_t *h = &b->model[b->holding];
    if (!f->acc_fitted || f->acc_sensor_tip)
        return;   /* (at the far end the sensor's u carry the link lengths' errors; the take-off's fit measures
                   * them, acc_dl, but a mass from them is not measured yet) */
    const float uu = f->u1 * f->u1 + f->u2 * f->u2;
    const float M = (h->P * f->u1 + h->Q * f->u2) / uu;   /* least squares of P = M u1, Q = M u2 */
    if (!(uu > 0.0f && fabsf(M / h->M - 1.0f) < MASS_RANGE))
        return;
    if (rebuild_models(b, b->holding, M, h->l1, h->l2))
        b->mass = M;
}

/* A take-off from gripper b measured the links' lengths (the accelerometer at the far end against the angles,
 * rc_acc_hang_t): both frames' models are rebuilt from gripper a's A, C, P, Q and mass with them (the swapped
 * model's base parameters go with the lengths: M l^2 terms). */
#define LENGTH_RANGE 0.01f   /* a length this far (relative) from the model's is not believed */
static void lengths_from_flight(rc_behaviour_t *b)
{
    const rc_flight_t *f = &b->flight;
    if (b->holding != RC_GRIP_B || !f->acc_carry || !f->acc_fitted)
        return;
    const rc_model_t *a = &b->model[RC_GRIP_A];
    const float la = a->l1 + f->acc_dl[1], lb = a->l2 + f->acc_dl[0];   /* frame b: link 1 is link b */
    if (!(fabsf(la / a->l1 - 1.0f) < LENGTH_RANGE && fabsf(lb / a->l2 - 1.0f) < LENGTH_RANGE))
        return;
    (void)rebuild_models(b, RC_GRIP_A, a->M, la, lb);
}

static void caught(rc_behaviour_t *b, const rc_inputs_t *in)
{
    mass_from_flight(b);
    lengths_from_flight(b);
    b->holding = 1 - b->holding;
    b->air = false;
    b->leaps_done++;
    b->plan_id = 0u;
    /* a new frame for the identification: rows from this bar, the model in use as the prior */
    rc_ident_reset(&b->ident, &b->model[b->holding]);
    b->t_id = b->t;
    /* the impact changed the rates at once: take them from the sample, not the flight's prediction; this tick's
     * sample and any older than the impact are not to be trusted (rc_phase_step holds the torque off) */
    b->impact_hold = 2 + (int)(in->sample_age / b->period);
    rates_from_sample(b, in);
    /* the swing on the natural constraint of the new bar through a C1 blend; enough energy to go over the top
     * starts the landing law once the rates are the impact's (impact_hold: a landing started on the straddling
     * sample's energy ended on the next tick and held the next leap for its 0.6 s handover) */
    b->landing = false;
    start_blend(b, b->k * b->js.th1 + b->b, b->k, LAND_TB);
    rc_pump_reset(&b->pump, b->energy);
    b->fault = b->abort_pending ? RC_FAULT_NONE : b->fault;
    b->abort_pending = false;
    b->rico_open = b->js.dth1 > 0.0f;
    enter(b, RC_PHASE_SWING);
}

unsigned rc_phase_step(rc_behaviour_t *b, const rc_plan_t *plan, const rc_inputs_t *in, rc_outputs_t *out,
                       rc_telemetry_t *tel)
{
    unsigned ev = 0u;
    b->t = in->t;
    const bool sane = sensors_sane(in);
    if (sane) {
        to_model(b, in);
        b->energy = b->air ? 0.0f : rc_model_energy(&b->model[b->holding], &b->js);
    }
    const int free_grip = 1 - b->holding;
    bool grip_hold = !b->air, grip_free = false;
    float tau = 0.0f;

    if (b->phase != RC_PHASE_FAULT) {
        if (!sane)
            ev |= raise_fault(b, RC_FAULT_SENSOR, plan);
        else if (in->overrun)
            ev |= raise_fault(b, RC_FAULT_OVERRUN, plan);
        else if (b->sat_time > b->sat_time_max)
            ev |= raise_fault(b, RC_FAULT_SATURATION, plan);
        else if (b->landing && b->t - b->t_land > LAND_TIME_MAX) /* the landing's torque is not acting */
            ev |= raise_fault(b, RC_FAULT_SATURATION, plan);
    }

    if (b->rico_open && !b->air && b->impact_hold == 0 && b->js.dth1 <= 0.0f)
        b->rico_open = false;   /* the swing after the catch turned back: no take-off on the way */

    switch (b->phase) {
    case RC_PHASE_HANG:
    case RC_PHASE_SWING:
        if (b->phase == RC_PHASE_HANG && sane)
            calibrate_imu(b, in);
        /* the next leap armed and checked good: a landing takes out only what lies above its take-off energy
         * and hands straight to its pump (the paper's landing posture is the next take-off's); else the landing
         * hands over below LAND_OUT_FRAC e_wrap, and a plan waits for its handover blend */
        const bool next_ok = plan != NULL && b->checked_ok && plan->plan_id == b->checked_id
                             && plan->crc == b->checked_crc;
        bool to_leap = false;   /* the landing reached the leap's target */
        if (next_ok)
            to_leap = land_update_to_leap(b, plan);
        else
            land_update(b);
        if (b->landing && b->phase == RC_PHASE_HANG) /* pushed into a big swing while hanging */
            enter(b, RC_PHASE_SWING);
        if (plan != NULL && (plan->plan_id != b->checked_id || plan->crc != b->checked_crc)) {
            /* a newly armed plan: check it this tick, act on the next */
            b->checked_ok = plan_check(b, plan, &b->checked_barrier);
            b->checked_id = plan->plan_id;
            b->checked_crc = plan->crc;
        } else if (plan != NULL && b->checked_ok && !to_leap && (b->landing || b->t - b->t_land < 2.0f * LAND_TB)) {
            /* a good plan armed during a landing that has not reached its target yet, or (armed after a landing
             * without a target) within that landing's handover blend: it waits */
        } else if (plan != NULL && b->checked_ok && !b->bias_done) {
            /* hanging still first: the IMU's offset is calibrated before the first leap */
        } else if (plan != NULL) {
            b->checked_id = 0u;
            if (!b->checked_ok) {
                ev |= raise_fault(b, RC_FAULT_NO_PLAN, plan);
                tau = swing_torque(b, 0.0f, b->e_top);
                break;
            }
            start_leap(b, plan, b->checked_barrier);
            if (rico_may_enter(b)) {   /* the take-off on the way: from this tick */
                /* the arm joins the table along the swing, not in time: on the bend by RICO_END, which the
                 * pass's prediction runs along (a time blend of 0.1 s still had the arm 0.05 rad off at the
                 * release, 0.2 s later, and the release 2 % slower than the pass said) */
                float phi, dphi, ddphi;
                rc_table_eval(&b->to_tab, b->js.th1, &phi, &dphi, &ddphi);
                b->rico_bend.on = true;
                b->rico_bend.th0 = b->js.th1;
                b->rico_bend.y0 = b->js.th2 - phi;
                b->rico_bend.m0 = (b->js.dth2 - dphi * b->js.dth1) / b->js.dth1;   /* (theta1' > 0 here) */
                b->rico_bend.th1 = b->leap.theta10 - RICO_END;
                b->blend_on = false;
                b->acc_hang.on = false;
                enter(b, RC_PHASE_TAKEOFF);
                tau = takeoff_torque(b);
                break;
            }
            /* (a take-off on the way armed too late for it: from a back extreme, as it is pumped now) */
            tau = swing_torque(b, b->e_start, b->e_cap);
            break;
        } else {
            b->checked_id = 0u;
        }
        tau = swing_torque(b, 0.0f, b->e_top);
        if (b->phase == RC_PHASE_SWING && !b->landing && b->energy < E_REST && b->t - b->blend_t0 > 5.0f * b->blend_tb)
            enter(b, RC_PHASE_HANG);
        break;

    case RC_PHASE_PUMP:
        if (plan == NULL || plan->plan_id != b->plan_id) { /* disarmed or replaced under the leap */
            ev |= raise_fault(b, RC_FAULT_NO_PLAN, plan);
            tau = swing_torque(b, 0.0f, b->e_top);
            break;
        }
        if (!identify(b))
            start_energy_tick(b);   /* (not in a solve's tick: the budget) */
        tau = swing_torque(b, b->e_start, b->e_cap);
        grip_free = jaw_test(b, in, free_grip);
        if (b->pump.back_extreme && b->pump.at_target && ident_allows(b) && start_energy_known(b)) {
            float phi, dphi, ddphi;
            rc_table_eval(&b->to_tab, b->js.th1, &phi, &dphi, &ddphi);
            start_blend(b, phi, dphi, BLEND_TB);
            b->acc_hang.on = false;   /* the take-off's accelerometer reference: its first tick */
            enter(b, RC_PHASE_TAKEOFF);
            tau = takeoff_torque(b);
        }
        break;

    case RC_PHASE_TAKEOFF:
        if (plan == NULL || plan->plan_id != b->plan_id) {
            ev |= raise_fault(b, RC_FAULT_NO_PLAN, plan);
            tau = swing_torque(b, 0.0f, b->e_top);
            break;
        }
        if (sane)
            takeoff_acc(b, in);
        if (b->rico && (b->to_start_due || b->to_start.state == RC_TO_START_RUNNING))
            start_energy_tick(b);   /* the pass the steering reads */
        if (b->js.dth1 > 0.0f && b->js.th1 + 0.5f * b->js.dth1 * b->period >= b->leap.theta10) {
            if (b->rico && (b->js.dth1 / b->leap.dtheta10 - 1.0f < -RICO_RELEASE_SLOW
                            || b->js.dth1 / b->leap.dtheta10 - 1.0f > RICO_RELEASE_FAST)) {
                /* the whip after the steering's end went off the plan (a realistic robot's tracking at the
                 * limit): not released, flown from a back extreme */
                rico_fall_back(b);
                tau = swing_torque(b, b->e_start, b->e_cap);
                break;
            }
            release(b, in); /* a valid armed plan, checked just above */
            grip_hold = false;
            tau = rc_flight_torque(&b->flight, &b->model[b->holding], &b->fl_tab, &b->js, 0.0f, &b->gains);
            break;
        }
        const bool steer_ok = !b->rico || rico_steer(b);
        if (b->rico && (!steer_ok || b->js.dth1 <= 0.0f)) {
            /* a take-off on the way heading off the plan's release (or stalled): from a back extreme */
            rico_fall_back(b);
            tau = swing_torque(b, b->e_start, b->e_cap);
            break;
        }
        if (b->js.dth1 <= 0.0f && b->t - b->t_phase > STALL_TIME) {
            /* stalled: pump again, try next swing */
            start_blend(b, b->k * b->js.th1 + b->b, b->k, BLEND_TB);
            rc_pump_reset(&b->pump, b->energy);
            enter(b, RC_PHASE_PUMP);
            tau = swing_torque(b, b->e_start, b->e_cap);
            break;
        }
        tau = takeoff_torque(b);
        break;

    case RC_PHASE_FLIGHT:
    case RC_PHASE_CATCH: {
        const float tf = b->t - b->t_release;
        const rc_model_t *m = &b->model[b->holding];
        if (b->phase == RC_PHASE_CATCH && in->grip_on_bar[free_grip]) {
            b->correction = fabsf(b->flight.df) + fabsf(b->flight.bp);
            caught(b, in);
            ev |= RC_EV_LEAP_DONE | RC_EV_CAUGHT;
            tau = swing_torque(b, 0.0f, b->e_top);
            grip_hold = true;
            break;
        }
        {
            const rc_joint_t raw = raw_joint(b, in);
            rc_flight_fit_sample(&b->flight, m, &raw, b->period);
            flight_acc(b, in, tf);
        }
        rc_flight_solve_tick(&b->flight, m, &b->fl_tab, &b->js, tf);
        tau = rc_flight_torque(&b->flight, m, &b->fl_tab, &b->js, tf, &b->gains);
        b->pred_miss = b->flight.pred_miss;
        b->correction = fabsf(b->flight.df) + fabsf(b->flight.bp);
        grip_hold = false;
        if (b->phase == RC_PHASE_FLIGHT) {
            const rc_vec2_t e = rc_flight_tip_to_bar(&b->flight, m, &b->js, tf);
            const float dist = sqrtf(e.x * e.x + e.y * e.y);
            /* jaws that take grip_lead to close get the command that long before the predicted catch time;
             * instant jaws close on the measured tip distance, or at the predicted catch time at the latest */
            b->flight.dist_prev = dist;
            const float lead = b->jaw_time[free_grip] > 0.0f ? b->jaw_time[free_grip] : b->grip_lead;
            const bool near = b->grip_lead <= 0.0f && dist < CLOSE_FRAC * b->catch_tol;
            if (near || tf + lead + 0.5f * b->period >= b->flight.T) /* the tick nearest T - lead */
                enter(b, RC_PHASE_CATCH);
        }
        if (b->phase == RC_PHASE_CATCH) {
            grip_free = true;
            if (tf > b->flight.T + CATCH_WINDOW) {
                ev |= raise_fault(b, RC_FAULT_MISSED_CATCH, plan);
                tau = air_hold_torque(b);
            }
        }
        break;
    }

    default: /* RC_PHASE_FAULT */
        break;
    }

    if (b->phase == RC_PHASE_FAULT) {
        if (b->air && in->grip_on_bar[free_grip]) { /* fell onto a bar: hold it, swing safely from it */
            b->holding = free_grip;
            b->air = false;
            if (sane) /* the impact's rates, as at a catch, in the new holding frame */
                rates_from_sample(b, in);
            else
                b->energy = rc_model_energy(&b->model[b->holding], &b->js);
            b->landing = false;
            land_update(b);
            start_blend(b, b->k * b->js.th1 + b->b, b->k, LAND_TB);
            if (b->abort_pending) {
                b->abort_pending = false;
                b->fault = RC_FAULT_NONE;
                enter(b, RC_PHASE_SWING);
            }
        }
        if (b->air) {
            grip_hold = true; /* in the air: both grippers closed, fixed posture, no corrections */
            grip_free = true;
            tau = sane ? air_hold_torque(b) : 0.0f;
        } else {
            grip_hold = true;
            grip_free = false;
            if (sane)
                land_update(b);
            tau = sane ? swing_torque(b, 0.0f, b->e_top) : 0.0f;
        }
    }

    /* the ticks after an impact: until a sample from after it arrives, the rates are not known (the catch tick's
     * sample straddles the impact: the landing law answered it with a full-scale tick of the wrong sign on the
     * 6.5-8 m leaps), so no torque, and the rates are taken from each new sample whole */
    if (b->impact_hold > 0 && sane && !b->air) {
        b->impact_hold--;
        rates_from_sample(b, in);
        tau = 0.0f;
    }

    /* actuator limit and its saturation timer (a fault once it lasts longer than sat_time_max) */
    if (!isfinite(tau))
        tau = 0.0f;
    if (tau > TAU_MAX) tau = TAU_MAX;
    if (tau < -TAU_MAX) tau = -TAU_MAX;
    b->sat_time = fabsf(tau) >= TAU_MAX ? b->sat_time + b->period : 0.0f;
    if (sane && !b->air && !b->landing && b->phase != RC_PHASE_FAULT && b->phase != RC_PHASE_HANG
        && b->t_phase != b->t) { /* a row of the identification: on a bar, swinging (hanging still excites
                                  * nothing), not landing (near the top the drive's speed limit is not in the
                                  * model), not in a tick that changed phase (the tick budget), the torque that
                                  * acted over the last tick */
        const float tp = b->tau > TAU_MAX ? TAU_MAX : (b->tau < -TAU_MAX ? -TAU_MAX : b->tau);
        /* the energy from the estimate at the tick (angles and rates at one instant: sampled angles beside
         * predicted rates put the sample age between them), the work from the sampled shoulder's increments */
        rc_ident_tick(&b->ident, &b->js, raw_joint(b, in).th2, tp, b->period);
    }
    /* the accelerometer's calibration from the first bar only: a catch at gripper a strikes the sensor itself
     * (a later bar's rows, impact included, pulled a stairs leap's CoM 2 % off) */
    if (sane && !b->air && b->holding == RC_GRIP_A && b->bias_done && in->grip_on_bar[RC_GRIP_A]
        && b->leaps_done == 0)
        acc_cal_sample(b, in);
    b->tau = tau;
    {   /* the motor's torque over the coming tick (first order behind the command, the identified lag less the
         * samples' age, which the identification's lag term also holds); none identified: the command */
        const float lag = b->id_est.ok ? b->id_est.x[7] - b->age : 0.0f;
        if (lag > 1e-4f) {
            const float end = tau + (b->tau_motor - tau) * rc_expf(-b->period / lag);
            b->tau_mean = tau + (b->tau_motor - end) * lag / b->period;
            b->tau_motor = end;
        } else {
            b->tau_motor = b->tau_mean = tau;
        }
    }

    const int h = b->holding;
    out->tau = h == RC_GRIP_A ? tau : -tau;
    out->grip_close[h] = grip_hold;
    out->grip_close[1 - h] = grip_free;

    tel->t = b->t;
    tel->phase = (uint8_t)b->phase;
    tel->fault = (uint8_t)b->fault;
    tel->holding = (uint8_t)b->holding;
    tel->leaps_done = b->leaps_done;
    tel->theta1 = b->js.th1;
    tel->theta2 = b->js.th2;
    tel->dtheta1 = b->js.dth1;
    tel->dtheta2 = b->js.dth2;
    tel->energy = b->energy;
    tel->tau = tau;
    for (int i = 0; i < 4; i++)
        tel->release_err[i] = b->release_err[i];
    tel->correction = b->correction;
    tel->pred_miss = b->air ? b->pred_miss : 0.0f;
    const bool solved = b->id_est.rows > 0;
    const rc_model_t *m = &b->model[b->holding];
    tel->id_A = solved ? b->id_est.x[0] : m->hang.A;
    tel->id_C = solved ? b->id_est.x[1] : m->hang.C;
    tel->id_P = solved ? b->id_est.x[2] : m->P;
    tel->id_Q = solved ? b->id_est.x[3] : m->Q;
    tel->id_resid_rel = b->id_est.resid_rel;
    tel->id_se_rel = b->id_est.se_rel;
    tel->id_rows = (uint16_t)(b->id_est.rows > 65535 ? 65535 : b->id_est.rows);
    tel->id_trusted = b->id_est.ok ? 1u : 0u;
    tel->id_applied = b->id_applied ? 1u : 0u;
    return ev;
}

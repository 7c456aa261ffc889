/* plant.c: the two-link robot in ODE (see plant.h). Settings and the leapfrog start follow measured facts
 * (docs/sil.md): dWorldStep, ERP 0.9, CFM 1e-10, finite rotation mode, stored velocity = v(t - h/2). */
#include "plant.h"

#include <math.h>
#include <string.h>

#include "robot_params.h"

#define SIL_ERP 0.9
#define SIL_CFM 1e-10
/* The actuator's torque in the direction of motion rolls off linearly over the last 10 % of the speed limit
 * (a motor near its no-load speed); braking torque is always available. */
#define SIL_RATE_ROLLOFF 0.1

void sil_robot_from_params(sil_robot_t *r)
{
    r->m[0] = RC_ROBOT_M1; r->l[0] = RC_ROBOT_L1; r->lc[0] = RC_ROBOT_LC1; r->I[0] = RC_ROBOT_I1;
    /* robot.json measures lc2 from the shoulder; the plant measures each link's CoM from its own gripper */
    r->m[1] = RC_ROBOT_M2; r->l[1] = RC_ROBOT_L2; r->lc[1] = RC_ROBOT_L2 - RC_ROBOT_LC2; r->I[1] = RC_ROBOT_I2;
    r->g = RC_ROBOT_G; r->tau_max = RC_ROBOT_TAU_MAX; r->rate_max = RC_ROBOT_RATE_MAX;
    r->q_max = RC_ROBOT_THETA2_MAX;
    /* what a builder measured on the bench is part of the nominal robot too; friction and ripple are not known */
    r->motor_lag_s = RC_ROBOT_MOTOR_LAG_S;
    r->grip_close_s = RC_ROBOT_GRIP_CLOSE_S;
    r->shoulder_viscous = r->shoulder_coulomb = r->bar_viscous = r->torque_ripple = 0.0;
}

static sil_vec2_t u_dir(double phi) { sil_vec2_t v = { sin(phi), -cos(phi) }; return v; }
static sil_vec2_t add(sil_vec2_t a, sil_vec2_t b) { sil_vec2_t v = { a.x + b.x, a.y + b.y }; return v; }
static sil_vec2_t scl(sil_vec2_t a, double k) { sil_vec2_t v = { a.x * k, a.y * k }; return v; }
static sil_vec2_t sub(sil_vec2_t a, sil_vec2_t b) { sil_vec2_t v = { a.x - b.x, a.y - b.y }; return v; }
static sil_vec2_t perp(sil_vec2_t a) { sil_vec2_t v = { -a.y, a.x }; return v; }   /* z x a */

/* ---- body state: save/restore for the catch re-step and the leapfrog probe ---- */
typedef struct { dReal pos[3], quat[4], lin[3], ang[3]; } body_state_t;
typedef struct { body_state_t b[2]; } plant_state_t;

static void save_state(const sil_plant_t *p, plant_state_t *s)
{
    for (int i = 0; i < 2; i++) {
        memcpy(s->b[i].pos, dBodyGetPosition(p->body[i]), sizeof s->b[i].pos);
        memcpy(s->b[i].quat, dBodyGetQuaternion(p->body[i]), sizeof s->b[i].quat);
        memcpy(s->b[i].lin, dBodyGetLinearVel(p->body[i]), sizeof s->b[i].lin);
        memcpy(s->b[i].ang, dBodyGetAngularVel(p->body[i]), sizeof s->b[i].ang);
    }
}

static void restore_state(sil_plant_t *p, const plant_state_t *s)
{
    p->meas_valid = false;
    for (int i = 0; i < 2; i++) {
        const body_state_t *b = &s->b[i];
        dBodySetPosition(p->body[i], b->pos[0], b->pos[1], b->pos[2]);
        dBodySetQuaternion(p->body[i], b->quat);
        dBodySetLinearVel(p->body[i], b->lin[0], b->lin[1], b->lin[2]);
        dBodySetAngularVel(p->body[i], b->ang[0], b->ang[1], b->ang[2]);
    }
}

static void get_vel(const sil_plant_t *p, double v[2][6])
{
    for (int i = 0; i < 2; i++) {
        const dReal *l = dBodyGetLinearVel(p->body[i]), *a = dBodyGetAngularVel(p->body[i]);
        for (int k = 0; k < 3; k++) { v[i][k] = l[k]; v[i][3 + k] = a[k]; }
    }
}

static void set_vel(sil_plant_t *p, double v[2][6])
{
    p->meas_valid = false;
    for (int i = 0; i < 2; i++) {
        dBodySetLinearVel(p->body[i], v[i][0], v[i][1], v[i][2]);
        dBodySetAngularVel(p->body[i], v[i][3], v[i][4], v[i][5]);
    }
}

/* Velocity at the current time t: stored is v(t - h/2), v_prev is v(t - 3h/2); extrapolate half a step. */
static void vel_now(const sil_plant_t *p, double v[2][6])
{
    get_vel(p, v);
    if (!p->have_prev) return;
    for (int i = 0; i < 2; i++)
        for (int k = 0; k < 6; k++) v[i][k] = 1.5 * v[i][k] - 0.5 * p->v_prev[i][k];
}

/* ---- actuator ---- */
static double shoulder_rate(const sil_plant_t *p)
{
    double v[2][6];
    vel_now(p, v);
    return v[1][5] - v[0][5];
}

static double limit_torque(const sil_plant_t *p, double tau)
{
    const sil_robot_t *r = &p->rob;
    if (!isfinite(tau)) tau = 0.0;
    if (tau > r->tau_max) tau = r->tau_max;
    if (tau < -r->tau_max) tau = -r->tau_max;
    double dq = shoulder_rate(p), band = SIL_RATE_ROLLOFF * r->rate_max, over = fabs(dq) - r->rate_max;
    if (over > 0.0) {
        /* past the limit the drive brakes (a speed clamp), or brakes harder if so commanded */
        double brake = -(dq > 0.0 ? 1.0 : -1.0) * r->tau_max * (over < band ? over / band : 1.0);
        if (tau * dq > 0.0 || fabs(tau) < fabs(brake)) tau = brake;
    } else if (tau * dq > 0.0 && -over < band) {
        tau *= -over / band;
    }
    return tau;
}

/* One dWorldStep of length dt with the current torque; ERP scaled with the step so the correction per unit time
 * stays that of a full step. */
static void raw_step(sil_plant_t *p, double dt, double tau)
{
    const sil_robot_t *r = &p->rob;
    /* viscous terms from the velocities at the step's start (explicit: their time constants, I / c >= 1 s for
     * any plausible c, are far above the step); each only when present, so an ideal plant steps as before */
    if (r->shoulder_viscous > 0.0) tau -= r->shoulder_viscous * shoulder_rate(p);
    if (r->bar_viscous > 0.0) {
        double v[2][6];
        vel_now(p, v);
        for (int i = 0; i < 2; i++)
            if (p->hold_bar[i] >= 0) dBodyAddTorque(p->body[i], 0, 0, -r->bar_viscous * v[i][5]);
    }
    p->meas_valid = false;
    dJointAddHingeTorque(p->shoulder, tau);
    if (dt != p->h) dWorldSetERP(p->world, p->erp * dt / p->h);
    dWorldStep(p->world, dt);
    if (dt != p->h) dWorldSetERP(p->world, p->erp);
}

/* Re-start the leapfrog from the bodies' current velocities taken as exact at the current time: probe one step
 * for the acceleration a, restore, store v - (h/2) a (and a history consistent with it). */
static void leapfrog_restart(sil_plant_t *p)
{
    plant_state_t s;
    double v0[2][6], v1[2][6], vs[2][6];
    save_state(p, &s);
    get_vel(p, v0);
    raw_step(p, p->h, p->tau_applied);
    get_vel(p, v1);
    restore_state(p, &s);
    for (int i = 0; i < 2; i++)
        for (int k = 0; k < 6; k++) {
            double a = (v1[i][k] - v0[i][k]) / p->h;
            vs[i][k] = v0[i][k] - 0.5 * p->h * a;
            p->v_prev[i][k] = vs[i][k] - p->h * a;
        }
    set_vel(p, vs);
    p->have_prev = true;
}

/* Sets the bodies' stored velocity to the best estimate at the current time (before a topology change). */
static void velocities_to_now(sil_plant_t *p)
{
    double v[2][6];
    vel_now(p, v);
    set_vel(p, v);
}

/* ---- geometry ---- */
static double link_angle(const sil_plant_t *p, int i)
{
    const dReal *R = dBodyGetRotation(p->body[i]);
    return atan2(R[4], R[0]);   /* rotation about z: R = [[c, -s], [s, c]] */
}

static sil_vec2_t body_pos(const sil_plant_t *p, int i)
{
    const dReal *x = dBodyGetPosition(p->body[i]);
    sil_vec2_t v = { x[0], x[1] };
    return v;
}

/* Tip of gripper i: link a's gripper lies lc[0] behind its CoM along u(phi_a); link b's gripper lies lc[1]
 * beyond its CoM along u(phi_b) (link b points shoulder -> gripper b). */
static sil_vec2_t tip_pos(const sil_plant_t *p, int i)
{
    const dReal *R = dBodyGetRotation(p->body[i]);
    sil_vec2_t u = { R[4], -R[0] };   /* u(phi) = (sin phi, -cos phi), no atan2 needed */
    return i == 0 ? sub(body_pos(p, 0), scl(u, p->rob.lc[0])) : add(body_pos(p, 1), scl(u, p->rob.lc[1]));
}

static double wrap_pi(double a)
{
    return a - 2.0 * M_PI * floor((a + M_PI) / (2.0 * M_PI));
}

static void update_unwrap(sil_plant_t *p)
{
    double a = link_angle(p, 0);
    p->phi_unwrap += wrap_pi(a - p->phi_unwrap);
}

/* ---- construction ---- */
bool sil_plant_init(sil_plant_t *p, const sil_robot_t *r, const sil_vec2_t *bars, int n_bars, double h,
                    double catch_tol)
{
    if (n_bars < 1 || n_bars > SIL_BARS_MAX || !(h > 0.0) || !(catch_tol > 0.0)) return false;
    memset(p, 0, sizeof *p);
    p->rob = *r;
    memcpy(p->bar, bars, (size_t)n_bars * sizeof bars[0]);
    p->n_bars = n_bars;
    p->h = h;
    p->erp = SIL_ERP;
    p->cfm = SIL_CFM;
    p->catch_tol = catch_tol;
    p->hold_bar[0] = p->hold_bar[1] = -1;

    dInitODE2(0);
    p->world = dWorldCreate();
    dWorldSetGravity(p->world, 0, -r->g, 0);
    dWorldSetERP(p->world, p->erp);
    dWorldSetCFM(p->world, p->cfm);
    dWorldSetAutoDisableFlag(p->world, 0);

    /* Built at the zero pose (hanging straight down, gripper a at the origin): the shoulder hinge's zero angle
     * is the pose at its anchor/axis call. */
    double lcb_from_shoulder = r->l[1] - r->lc[1];
    double cy[2] = { -r->lc[0], -r->l[0] - lcb_from_shoulder };
    for (int i = 0; i < 2; i++) {
        dMass m;
        p->body[i] = dBodyCreate(p->world);
        /* only I_zz matters in the plane; a valid full tensor keeps ODE happy */
        dMassSetParameters(&m, r->m[i], 0, 0, 0, r->I[i], r->I[i], r->I[i], 0, 0, 0);
        dBodySetMass(p->body[i], &m);
        dBodySetPosition(p->body[i], 0, cy[i], 0);
        dBodySetFiniteRotationMode(p->body[i], 1);
        dBodySetFiniteRotationAxis(p->body[i], 0, 0, 0);
        dBodySetGyroscopicMode(p->body[i], 1);
    }
    /* (link b, link a): the hinge angle is q and +torque drives q up */
    p->shoulder = dJointCreateHinge(p->world, 0);
    dJointAttach(p->shoulder, p->body[1], p->body[0]);
    dJointSetHingeAnchor(p->shoulder, 0, -r->l[0], 0);
    dJointSetHingeAxis(p->shoulder, 0, 0, 1);
    dJointSetHingeParam(p->shoulder, dParamLoStop, -r->q_max);
    dJointSetHingeParam(p->shoulder, dParamHiStop, r->q_max);
    dJointSetHingeParam(p->shoulder, dParamBounce, 0.0);
    if (r->shoulder_coulomb > 0.0) {
        /* Coulomb friction as a velocity-0 motor with bounded torque: ODE solves it with the other constraints,
         * so it sticks at rest and slides at |tau| > shoulder_coulomb without the chatter of a sign() torque */
        dJointSetHingeParam(p->shoulder, dParamVel, 0.0);
        dJointSetHingeParam(p->shoulder, dParamFMax, r->shoulder_coulomb);
    }
    p->jaws_at[0] = p->jaws_at[1] = INFINITY;
    return true;
}

void sil_plant_free(sil_plant_t *p)
{
    if (p->world) dWorldDestroy(p->world);
    p->world = 0;
    dCloseODE();
}

static void set_plane(sil_plant_t *p, bool on)
{
    if (on && !p->plane) {
        p->plane = dJointCreatePlane2D(p->world, 0);
        dJointAttach(p->plane, p->body[0], 0);
    } else if (!on && p->plane) {
        dJointDestroy(p->plane);
        p->plane = 0;
    }
}

static void drop_grip(sil_plant_t *p, int i)
{
    if (p->grip_joint[i]) dJointDestroy(p->grip_joint[i]);
    p->grip_joint[i] = 0;
    p->hold_bar[i] = -1;
}

/* The bar hinge (and the shoulder hinge) keep the robot in the plane; with no bar held, a Plane2D joint does. */
static void update_plane(sil_plant_t *p)
{
    set_plane(p, p->hold_bar[0] < 0 && p->hold_bar[1] < 0);
}

static void make_grip(sil_plant_t *p, int i, int bar, sil_vec2_t at)
{
    p->grip_joint[i] = dJointCreateHinge(p->world, 0);
    dJointAttach(p->grip_joint[i], p->body[i], 0);
    dJointSetHingeAnchor(p->grip_joint[i], at.x, at.y, 0);
    dJointSetHingeAxis(p->grip_joint[i], 0, 0, 1);
    p->hold_bar[i] = bar;
    update_plane(p);
}

/* Sets the bodies to a pose and exact velocities (no leapfrog start yet), holding nothing. */
static void place_bodies(sil_plant_t *p, double xa, double ya, double phi_a, double q, double vxa, double vya,
                         double dphi_a, double dq)
{
    const sil_robot_t *r = &p->rob;
    drop_grip(p, 0);
    drop_grip(p, 1);
    sil_vec2_t pa = { xa, ya }, va = { vxa, vya };
    double phi_b = phi_a + q, wb = dphi_a + dq;
    sil_vec2_t s = add(pa, scl(u_dir(phi_a), r->l[0]));
    sil_vec2_t ca = add(pa, scl(u_dir(phi_a), r->lc[0]));
    sil_vec2_t cb = add(s, scl(u_dir(phi_b), r->l[1] - r->lc[1]));
    sil_vec2_t vca = add(va, scl(perp(sub(ca, pa)), dphi_a));
    sil_vec2_t vs = add(va, scl(perp(sub(s, pa)), dphi_a));
    sil_vec2_t vcb = add(vs, scl(perp(sub(cb, s)), wb));
    double ang[2] = { phi_a, phi_b }, w[2] = { dphi_a, wb };
    sil_vec2_t c[2] = { ca, cb }, v[2] = { vca, vcb };
    for (int i = 0; i < 2; i++) {
        dMatrix3 R;
        dRFromAxisAndAngle(R, 0, 0, 1, ang[i]);
        dBodySetRotation(p->body[i], R);
        dBodySetPosition(p->body[i], c[i].x, c[i].y, 0);
        dBodySetLinearVel(p->body[i], v[i].x, v[i].y, 0);
        dBodySetAngularVel(p->body[i], 0, 0, w[i]);
    }
    p->phi_unwrap = phi_a;
    p->jaws_at[0] = p->jaws_at[1] = INFINITY;
    p->have_prev = false;
    p->acc_have_prev = false;
    p->meas_valid = false;
    memset(&p->ev, 0, sizeof p->ev);
}

void sil_plant_place(sil_plant_t *p, double xa, double ya, double phi_a, double q, double vxa, double vya,
                     double dphi_a, double dq)
{
    place_bodies(p, xa, ya, phi_a, q, vxa, vya, dphi_a, dq);
    update_plane(p);
    leapfrog_restart(p);
}

void sil_plant_hang(sil_plant_t *p, int grip, int bar, double theta1, double theta2, double dtheta1,
                    double dtheta2)
{
    const sil_robot_t *r = &p->rob;
    double phi_a, q, dphi_a, dq;
    sil_vec2_t pa, va = { 0, 0 };
    if (grip == 0) {
        phi_a = theta1; q = theta2; dphi_a = dtheta1; dq = dtheta2;
        pa = p->bar[bar];
    } else {
        /* holding with b: theta1 = phi_a + q + pi, theta2 = -q (hal.h) */
        q = -theta2; phi_a = theta1 - q - M_PI; dq = -dtheta2; dphi_a = dtheta1 + dtheta2;
        double phi_b = phi_a + q, wb = dphi_a + dq;
        sil_vec2_t s = sub(p->bar[bar], scl(u_dir(phi_b), r->l[1]));
        sil_vec2_t vs = scl(perp(sub(s, p->bar[bar])), wb);
        pa = sub(s, scl(u_dir(phi_a), r->l[0]));
        va = add(vs, scl(perp(sub(pa, s)), dphi_a));
    }
    place_bodies(p, pa.x, pa.y, phi_a, q, va.x, va.y, dphi_a, dq);
    make_grip(p, grip, bar, p->bar[bar]);
    p->grip_cmd[grip] = true;
    p->jaws_at[grip] = -INFINITY;
    leapfrog_restart(p);
}

bool sil_plant_holding(const sil_plant_t *p) { return p->hold_bar[0] >= 0 || p->hold_bar[1] >= 0; }

void sil_plant_set_torque(sil_plant_t *p, double tau) { p->tau_cmd = tau; }

bool sil_plant_jaws_closed(const sil_plant_t *p, int grip)
{
    return p->grip_cmd[grip] && p->t >= p->jaws_at[grip];
}

void sil_plant_set_grip(sil_plant_t *p, int grip, bool close)
{
    p->released[grip] = false;
    if (close && !p->grip_cmd[grip]) p->jaws_at[grip] = p->t + p->rob.grip_close_s;
    if (!close) p->jaws_at[grip] = INFINITY;   /* the jaws open at once */
    p->grip_cmd[grip] = close;
    if (!close && p->hold_bar[grip] >= 0) {
        /* release now: the hanging dynamics' half-step velocity offset is wrong for flight, so restart it */
        velocities_to_now(p);
        drop_grip(p, grip);
        update_plane(p);
        leapfrog_restart(p);
        p->released[grip] = true;
    }
}

/* Closest approach of the segment a->b to point c: fraction in [0, 1] and distance. */
static double closest(sil_vec2_t a, sil_vec2_t b, sil_vec2_t c, double *frac)
{
    sil_vec2_t d = sub(b, a), e = sub(c, a);
    double dd = d.x * d.x + d.y * d.y;
    double s = dd > 0.0 ? (d.x * e.x + d.y * e.y) / dd : 0.0;
    if (s < 0.0) s = 0.0;
    if (s > 1.0) s = 1.0;
    *frac = s;
    sil_vec2_t r = sub(add(a, scl(d, s)), c);
    return sqrt(r.x * r.x + r.y * r.y);
}

void sil_plant_step(sil_plant_t *p)
{
    plant_state_t pre;
    double vstore[2][6];
    sil_vec2_t tip0[2];
    bool cand[2];
    bool any = false;
    memset(&p->ev, 0, sizeof p->ev);
    const sil_robot_t *r = &p->rob;
    p->tau_prev = p->tau_applied;
    /* command -> motor lag -> ripple -> the drive's torque and speed limits */
    double tau = p->tau_cmd;
    if (r->motor_lag_s > 0.0) {
        if (!isfinite(tau)) tau = 0.0;
        p->tau_lagged += -expm1(-p->h / r->motor_lag_s) * (tau - p->tau_lagged);
        tau = p->tau_lagged;
    }
    if (r->torque_ripple > 0.0) tau *= 1.0 + r->torque_ripple * sin(SIL_RIPPLE_PER_RAD * dJointGetHingeAngle(p->shoulder));
    p->tau_applied = limit_torque(p, tau);
    /* catch candidates: ideal jaws (grip_close_s = 0) hold any bar the closed gripper's tip path passes within
     * catch_tol; real jaws take hold only at the instant they finish closing, so the bar must be within
     * catch_tol then (closs = that instant as a fraction of the step) */
    const bool real_jaws = r->grip_close_s > 0.0;
    double closs[2] = { 0.0, 0.0 };
    for (int i = 0; i < 2; i++) {
        cand[i] = p->grip_cmd[i] && p->hold_bar[i] < 0;
        if (cand[i] && real_jaws) {
            cand[i] = p->t + p->h > p->jaws_at[i] && isfinite(p->jaws_at[i]);
            if (cand[i]) {
                closs[i] = (p->jaws_at[i] - p->t) / p->h;
                if (closs[i] < 0.0) closs[i] = 0.0;
                p->jaws_at[i] = -INFINITY;   /* closed from now on, whether or not a bar is in them */
            }
        }
        if (cand[i]) { tip0[i] = tip_pos(p, i); any = true; }
    }
    if (any) save_state(p, &pre);
    get_vel(p, vstore);
    /* The leapfrog kick at t_n stands for the force over t_n -+ h/2: with a torque held over each step (a 1 kHz
     * controller's zero-order hold) that is the mean of the previous and the current step's torque. */
    raw_step(p, p->h, 0.5 * (p->tau_prev + p->tau_applied));

    /* catch test: the first (earliest in the step) bar within tolerance of a closed free gripper's tip path */
    int cg = -1, cb = -1;
    double cs = 2.0;
    for (int i = 0; any && i < 2; i++) {
        if (!cand[i]) continue;
        sil_vec2_t tip1 = tip_pos(p, i);
        for (int j = 0; j < p->n_bars; j++) {
            double s, dist;
            if (real_jaws) {
                s = closs[i];
                sil_vec2_t at = add(tip0[i], scl(sub(tip1, tip0[i]), s)), e = sub(at, p->bar[j]);
                dist = sqrt(e.x * e.x + e.y * e.y);
            } else {
                dist = closest(tip0[i], tip1, p->bar[j], &s);
                /* s == 1: the tip is still closing on the bar; the closest approach comes in a later step */
                if (s >= 1.0) continue;
            }
            if (dist <= p->catch_tol && s < cs) { cs = s; cg = i; cb = j; }
        }
    }
    if (cg < 0) {
        memcpy(p->v_prev, vstore, sizeof vstore);
        p->have_prev = true;
        p->t += p->h;
        update_unwrap(p);
        return;
    }

    /* Catch: back to the start of the step, velocities at t_n, re-step to the closest approach, the robot moved
     * by the tip's offset so the bar sits in the jaws' centre (closing jaws pull the bar in: the next leap starts
     * from the bar itself, not from wherever this catch's error left the tip), the hinge there, then the rest of
     * the step with the hinge (the plastic impact). */
    restore_state(p, &pre);
    velocities_to_now(p);
    if (cs > 0.0) raw_step(p, cs * p->h, p->tau_applied);
    sil_vec2_t tip = tip_pos(p, cg);
    dVector3 vt;
    dBodyGetPointVel(p->body[cg], tip.x, tip.y, 0, vt);
    sil_vec2_t dv = sub(tip, p->bar[cb]);
    p->ev.caught = true;
    p->ev.grip = cg;
    p->ev.bar = cb;
    p->ev.t = p->t + cs * p->h;
    p->ev.dist = sqrt(dv.x * dv.x + dv.y * dv.y);
    p->ev.speed = sqrt(vt[0] * vt[0] + vt[1] * vt[1]);
    for (int i = 0; i < 2; i++) {
        const dReal *pos = dBodyGetPosition(p->body[i]);
        dBodySetPosition(p->body[i], pos[0] - dv.x, pos[1] - dv.y, pos[2]);
    }
    make_grip(p, cg, cb, p->bar[cb]);
    raw_step(p, (1.0 - cs) * p->h, p->tau_applied);
    p->t += p->h;
    update_unwrap(p);
    leapfrog_restart(p);
}

void sil_plant_measure(sil_plant_t *p, sil_meas_t *out)
{
    /* the runner's end-of-tick row and the next tick's sensor read see the same state: compute it once */
    if (p->meas_valid) { *out = p->meas; return; }
    sil_meas_t *m = &p->meas;
    const sil_robot_t *r = &p->rob;
    double v[2][6], vs[2][6];
    vel_now(p, v);
    get_vel(p, vs);
    m->t = p->t;
    double raw = link_angle(p, 0);
    m->phi_a = p->phi_unwrap + wrap_pi(raw - p->phi_unwrap);
    m->dphi_a = v[0][5];
    m->q = dJointGetHingeAngle(p->shoulder);
    m->dq = v[1][5] - v[0][5];
    m->tip[0] = tip_pos(p, 0);
    m->tip[1] = tip_pos(p, 1);
    double M = r->m[0] + r->m[1];
    sil_vec2_t c[2] = { body_pos(p, 0), body_pos(p, 1) };
    sil_vec2_t vc[2] = { { v[0][0], v[0][1] }, { v[1][0], v[1][1] } };
    m->com = scl(add(scl(c[0], r->m[0]), scl(c[1], r->m[1])), 1.0 / M);
    m->vcom = scl(add(scl(vc[0], r->m[0]), scl(vc[1], r->m[1])), 1.0 / M);
    /* the accelerometer at gripper a: its velocity change over the period since the last measure, less gravity,
     * in link a's frame at the period's mid angle (what a delta-velocity IMU output gives) */
    {
        sil_vec2_t ra = sub(m->tip[0], c[0]);
        sil_vec2_t va = { v[0][0] - v[0][5] * ra.y, v[0][1] + v[0][5] * ra.x };
        sil_vec2_t f = { 0.0, r->g };
        double ph = m->phi_a;
        if (p->acc_have_prev && p->t > p->acc_t_prev) {
            const double dt = p->t - p->acc_t_prev;
            f.x += (va.x - p->acc_v_prev.x) / dt;
            f.y += (va.y - p->acc_v_prev.y) / dt;
            ph = 0.5 * (m->phi_a + p->acc_phi_prev);
        }
        m->acc_a[0] = f.x * sin(ph) - f.y * cos(ph);
        m->acc_a[1] = f.x * cos(ph) + f.y * sin(ph);
        p->acc_v_prev = va;
        p->acc_phi_prev = m->phi_a;
        p->acc_t_prev = p->t;
        p->acc_have_prev = true;
    }
    sil_vec2_t vsc = { (r->m[0] * vs[0][0] + r->m[1] * vs[1][0]) / M, (r->m[0] * vs[0][1] + r->m[1] * vs[1][1]) / M };
    m->H = 0.0;
    m->energy = 0.0;
    for (int i = 0; i < 2; i++) {
        /* H from the stored (t - h/2) velocities with the current positions: the leapfrog's own invariant, exact
         * in free flight up to round-off */
        sil_vec2_t dr = sub(c[i], m->com), dvv = { vs[i][0] - vsc.x, vs[i][1] - vsc.y };
        m->H += r->m[i] * (dr.x * dvv.y - dr.y * dvv.x) + r->I[i] * vs[i][5];
        m->energy += 0.5 * r->m[i] * (vc[i].x * vc[i].x + vc[i].y * vc[i].y) + 0.5 * r->I[i] * v[i][5] * v[i][5]
                     + r->m[i] * r->g * c[i].y;
    }
    p->meas_valid = true;
    *out = *m;
}

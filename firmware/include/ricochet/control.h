/* control.h: the control laws (docs/control.md): table interpolation, partial feedback linearisation on a
 * virtual constraint, energy pumping, the take-off constraint, flight tracking with in-flight correction.
 * Pure functions and caller-owned state; time and dt are passed in. Model frame (model.h). */
#ifndef RICOCHET_CONTROL_H
#define RICOCHET_CONTROL_H

#include <stdbool.h>
#include "ricochet/model.h"

#define RC_FIT_MAX 8   /* unknowns of the accelerometer's least-squares fits (flight.c) */

/* ---- tables: cubic Hermite on a uniform grid of values y and slopes dy (both from the plan) ---- */
typedef struct {
    const float *y, *dy;
    unsigned n;           /* >= 2 */
    float x0, x1;         /* grid x0..x1, x1 > x0 */
    bool hold;            /* outside the grid: true = hold the edge value (slope 0), false = extend linearly */
} rc_table_t;

void rc_table_eval(const rc_table_t *t, float x, float *y, float *dy, float *ddy);

/* ---- the take-off's start for the robot a model describes (takeoff.c) ----
 * On theta2 = phi(theta1) the hanging swing has one degree of freedom, a theta1'' + b theta1'^2 + c = 0 (a, b, c
 * functions of theta1 through phi, phi', phi'' and the model), so z = theta1'^2 / 2 obeys the linear
 * dz/dtheta1 = -(2 b / a) z - c / a. From rest at theta_s it reaches the release angle theta10 with
 *     z(theta10) = int_{theta_s}^{theta10} (-c / a) W ds,   W(s) = exp(-int_s^{theta10} 2 b / a),
 * so one pass backwards from theta10 gives the release rate of every start: the start at which this robot
 * releases at the plan's theta10' is where the integral reaches the plan's z. Spread over ticks (the budget).
 * The pass steps are a whole fraction of the table's segments, from its end, and each step's integrand is taken at
 * its midpoint: phi'' jumps at the table's nodes (by 15 /rad^2 at the catch angle of a take-off on the way), and
 * a trapezoid step across or onto a jump put that start 1 J low, where the midpoints are within 0.01 J. */
/* A bend of the take-off table, phi + y(theta1), that brings an arm off the table onto it along the swing: from
 * y0 with slope m0 (per rad of theta1) at th0 to 0 with slope 0 at th1 (> th0), a cubic; y0 + m0 (theta1 - th0)
 * below th0, 0 from th1. In theta1, not in time, so that the pass sees the constraint the arm is flown on. */
typedef struct {
    bool on;
    float th0, y0, m0, th1;
} rc_bend_t;
void rc_bend_eval(const rc_bend_t *bd, float th, float *y, float *dy, float *ddy);

typedef enum { RC_TO_START_IDLE, RC_TO_START_RUNNING, RC_TO_START_FOUND, RC_TO_START_FAILED } rc_to_start_state_t;
#define RC_TO_START_REC 321u  /* samples of the pass kept (its n + 1 at most): the release from any state on it */
typedef struct {
    float th, lo, h;          /* the pass's present angle, its lowest, its step (> 0, taken downwards) */
    float th10;               /* where it began */
    float R, I;               /* int_th^th10 2b/a, int_th^th10 (-c/a) W */
    float z_rel;              /* the plan's theta10'^2 / 2 */
    float th_start;           /* the answer (FOUND) */
    bool found;               /* th_start is known (the pass goes on to th_lo, keeping R and I) */
    unsigned n_rec;           /* R, I kept at th10 - k h for k < n_rec */
    float rec_R[RC_TO_START_REC], rec_I[RC_TO_START_REC];
    rc_to_start_state_t state;
    /* the same pass along the table with an offset shape on it (rc_to_start_shape; amp 0: none): the release's
     * sensitivity to that offset, by their difference */
    rc_bend_t bend;           /* both passes run along the table with this bend on it (rc_to_start_bend) */
    float sh_amp, sh_full, sh_end;
    float R2, I2;
    unsigned n_rec2;          /* R2, I2 kept for k < n_rec2 (it stops where the shifted inertia is not regular) */
    float rec_R2[RC_TO_START_REC], rec_I2[RC_TO_START_REC];
} rc_to_start_t;
/* A pass from the release (theta10, dtheta10 > 0; the table's end) down to th_lo in at most n steps, on the
 * hanging dynamics d along the take-off table (one evaluation here, the steps in rc_to_start_step with the same d
 * and tab). */
void rc_to_start_begin(rc_to_start_t *s, const rc_dyn_t *d, const rc_table_t *tab, float th10, float dth10,
                       float th_lo, unsigned n);
/* At most `steps` steps of the pass; returns the state (FOUND or FAILED once it has reached th_lo or a point
 * where the constrained inertia is not regular; FOUND if a start was met on the way). */
rc_to_start_state_t rc_to_start_step(rc_to_start_t *s, const rc_dyn_t *d, const rc_table_t *tab, unsigned steps);
/* The release z = theta10'^2 / 2 that a swing at th with z = theta1'^2 / 2 reaches along the table,
 * z e^-R(th) + I(th) (R, I interpolated between the pass's samples); false where the pass has not been. */
bool rc_to_start_release_z(const rc_to_start_t *s, float th, float z, float *z_rel);
/* The offset shape w(theta1): 1 up to th_full, 0 from th_end (> th_full), a smoothstep between (C1, so the
 * shifted table's phi'' stays finite), with its first two derivatives in theta1. */
void rc_offset_shape(float th, float th_full, float th_end, float *w, float *dw, float *ddw);
/* After rc_to_start_begin: the pass runs along phi + the bend (none unless this is called). */
void rc_to_start_bend(rc_to_start_t *s, const rc_bend_t *bd);
/* After rc_to_start_begin: the pass also runs along phi + amp w(theta1) (amp != 0, a small test amplitude), the
 * shape's ends moved to the pass's nearest nodes (sh_full, sh_end: what the steering then flies). */
void rc_to_start_shape(rc_to_start_t *s, float amp, float th_full, float th_end);
/* The release z along the table with the shape's offset on it (rc_to_start_shape's amp), for a swing on that
 * table at th with z = theta1'^2 / 2; false where the shifted pass has not been. */
bool rc_to_start_release_z_shaped(const rc_to_start_t *s, float th, float z, float *z_rel);

/* ---- partial feedback linearisation on y = theta2 - phi(theta1) - off(t) ---- */
typedef struct {
    float phi, dphi, ddphi;   /* constraint phi(theta1) and its first two derivatives in theta1 */
    float off, doff, ddoff;   /* time-varying offset and its time derivatives (feed-forward) */
} rc_ref_t;

typedef struct {
    float kp, kd;             /* y'' = -kp y - kd y' (a 1 kHz discrete loop holds kp ~ 400, kd ~ 40) */
} rc_gains_t;

/* Torque (unclamped) that makes y'' = -kp y - kd y' on dynamics d. *y_out, *dy_out: the output and its rate. */
float rc_pfl_torque(const rc_dyn_t *d, const rc_joint_t *s, const rc_ref_t *r, const rc_gains_t *g,
                    float *y_out, float *dy_out);

/* ---- energy pumping on the natural constraint theta2 = k theta1 + b + A(E) tanh(theta1'/eps) ---- */
typedef struct {
    float a_max;      /* rad: largest pumping amplitude */
    float a_damp;     /* rad: largest damping amplitude above e_damp (a gentle landing) */
    float e_damp;     /* J */
    float gamma;      /* fraction of the remaining log energy ratio to aim at per half-swing */
    float gain0;      /* initial guess of the growth per half-swing per rad of amplitude */
    float a_learn;    /* rad: a half-swing of a larger amplitude teaches the gain */
    float loss_max;   /* J: the largest loss per half-swing the pump believes in */
    float loss_gain;  /* per half-swing: the share of the level's error added to the loss (integral action) */
    float loss_band;  /* the integral acts while the level is within this fraction of the target */
    float e_tol;      /* J: the target counts as reached within this */
    float eps_rel;    /* width of the tanh as a fraction of the last half-swing's peak |p1| */
    float eps_min;    /* smallest width (swings from near rest), kg m^2/s */
    float kick;       /* rad: shoulder offset that starts a swing from rest (the per-half-swing law) */
    float kick_time;  /* s */
    float e_rest;     /* J: below this the robot counts as at rest (the kick is needed) */
    float p_min;      /* kg m^2/s: smallest |p1| peak that counts as a half-swing */
    float hyst_rel;   /* a half-swing counts once its |p1| peak exceeds this fraction of the previous one's */
    /* the climb (the pump from rest, docs/control.md): the amplitude follows, every tick, the level the swing would
     * reach on the bare constraint from where it is now (rc_pump_t.lev), not a per-half-swing growth model */
    float a_climb;    /* rad: largest amplitude of the climb (0: no climb) */
    float climb_kick; /* +-1: direction of the climb's kick, a step of the shoulder to a_climb */
    float climb_ramp; /* s: the step's ramp */
    float k_climb[2], b_climb; /* the constraints the climb is for: k within k_climb, |b| <= b_climb */
    float k_lev;      /* rad/J: amplitude per joule of the level's shortfall (judged ahead) */
    float a_trim;     /* rad: the largest damping amplitude of the climb */
    float grow;       /* a half-swing of the climb reaches about this times the last one's gain */
    float reach_margin; /* its amplitude aims at a reach this fraction above the target (and a_hold within it) */
    float half_min;   /* fraction of a_climb: the least amplitude of a climb's half-swing */
    float a_slew;     /* rad/s: the climb's amplitude changes at most this fast (no reference step) */
    float t_ahead;    /* s: the level is judged this far ahead (besides the offset's own return) */
    float v_off;      /* rad/s: the climb's offset changes at most this fast */
    float p1_blend;   /* per tick: the share of the measured p1 in the climb's p1 (the rest its gravity-torque rate) */
    float dd_blend;   /* per tick: filter of the level's second rate */
    float a_hold;     /* rad: the climb's largest amplitude once the last extreme was within reach_margin of the target */
    float front_frac; /* the climb from a swing pumps to this fraction of the target at most on a half-swing to a
                       * front extreme (the back one, where take-off starts, makes the last of it) */
    float ahead_swing; /* the climb from a swing judges the level this fraction as far ahead as from rest (its
                        * half-swings, cut from a larger swing, were cut early: most first back extremes missed were
                        * short) */
    float trim_rate;  /* per rad: the share of the level a damping half-swing of the climb takes (rc_pump_trim_amp) */
    float trim_min;   /* rad: the least damping amplitude of the climb from a swing above its target */
    float th2_lim;    /* rad: the climb keeps k theta1 + b + offset within +-th2_lim */
} rc_pump_cfg_t;

#define RC_LEV_N 32   /* nodes a side of the level tables, pi / RC_LEV_N apart */

typedef struct {
    float e_ext;      /* energy at the last extreme of the swing (p1 = 0): the swing's energy level */
    float e_prev;     /* the one before */
    float gain;       /* learned growth per half-swing per rad of amplitude */
    float loss;       /* J: learned energy lost per half-swing to friction the pump cannot see (bar, joints) */
    unsigned settled; /* the climb's consecutive half-swings settled short of its target (swing.c) */
    float prev_p1;    /* previous p1 (momentum about the bar) */
    float kick_t;     /* time left of the kick's ramp, s */
    float kick_dir;   /* the kick's direction (+-1) while it holds, 0 otherwise */
    float amp;        /* amplitude in use (changes only at an extreme, where tanh ~ 0) */
    float peak, eps;  /* peak |p1| of this half-swing; tanh width from the previous one */
    float last_peak;  /* peak |p1| of the previous half-swing */
    int sgn;          /* direction of this half-swing (sign of p1), 0 before the first */
    bool started;
    bool back_extreme;/* this tick: p1 crossed 0 upwards with theta1 < 0 */
    bool at_target;   /* the last extreme was within e_tol of the target */
    /* the level tables of the constraint theta2 = k theta1 + b, side 0 theta1 >= 0, side 1 theta1 <= 0, node i at
     * |theta1| = i pi / RC_LEV_N: U = int_0^theta1 m(s) dV/dtheta1 ds (m = d11 + k d12, so 1/2 p1^2 + U is
     * constant on the constraint) and the potential V; built a node a tick (lev_built of 2 (RC_LEV_N + 1)) */
    float lev_u[2][RC_LEV_N + 1], lev_v[2][RC_LEV_N + 1];
    float lev_f[2];   /* dU/d|theta1| at the last node built a side */
    float lev_k, lev_b;
    rc_dyn_t lev_dyn; /* the dynamics they were built for */
    int lev_n[2];     /* last node a side before the hump of the zero dynamics (-1: not reached yet) */
    int lev_built;
    int lev_i;        /* the predicted extreme's node last tick (where the search starts) */
    float lev;        /* the level the swing would reach on the bare constraint from this tick's state */
    float lev_here;   /* the potential where it is (on the bare constraint): the level at an extreme */
    float amp_c;      /* amplitude of the climb in use */
    float dlev;       /* rate of lev, J/s */
    float ddlev;      /* its rate (filtered), J/s^2 */
    float a_half;     /* rad: the climb's largest amplitude in this half-swing */
    float d_half;     /* rad: from a swing, its largest damping amplitude in this half-swing (rc_pump_trim_amp) */
    float p1f;        /* the climb's p1, kg m^2/s */
    bool climb;       /* the climb (from rest or a swing) rather than the per-half-swing law */
    bool from_swing;  /* the climb started from a swing (no kick) */
    float off_prev;   /* the offset of the last tick */
} rc_pump_t;

void rc_pump_cfg_default(rc_pump_cfg_t *c);
void rc_pump_reset(rc_pump_t *p, float energy_now);
/* One tick: updates the extreme detection and returns the reference offset (off, doff) to add to k theta1 + b.
 * e_target: energy to reach at an extreme, e_cap: hard cap on the instantaneous energy (in the climb on its level).
 * r holds the constraint on entry (phi = k theta1 + b, dphi = k: the climb's level tables are built for it). */
void rc_pump_step(rc_pump_t *p, const rc_pump_cfg_t *c, const rc_dyn_t *d, const rc_joint_t *s, float energy,
                  float e_target, float e_cap, float dt, rc_ref_t *r);

/* The climb from a swing above its target e_aim: the largest damping amplitude of a half-swing from the level
 * `level`, the one that takes out the excess (about trim_rate x amplitude x level a half-swing), within
 * trim_min..a_trim; a_trim at or below the target. */
float rc_pump_trim_amp(const rc_pump_cfg_t *c, float level, float e_aim);

/* The least energy (above hanging at rest) that carries a swing on theta2 = k theta1 + b over the bar. */
float rc_swing_barrier(const rc_model_t *m, float k, float b);

/* ---- landing: the catch's energy taken out with a torque budget below the actuator limit ----
 * tau = -sat(kp (theta2 - c), s_max) - sat(kd theta2', d_max), c = sigma fold (1 - cos(theta1 - lead sgn sigma))/2,
 * sigma = tanh(p1 / p_sign): a bounded spring towards a posture folded at the top and straight at the bottom
 * (2 pi-periodic in theta1, so a swing that circles the bar sees no jump), and a damper on the shoulder rate;
 * near the rate limit a brake against the shoulder's motion. |tau| <= s_max + d_max by construction (docs/control.md, "Landing"). */
typedef struct {
    float kp, kd;         /* N m/rad, N m s/rad */
    float s_max, d_max;   /* N m: budgets of the spring and the damper */
    float fold;           /* rad: the posture's fold at the top */
    float lead;           /* rad: the fold leads the rotation by this */
    float p_sign;         /* kg m^2/s: tanh width of the rotation's direction (p1 the momentum about the bar) */
    float v_guard, v_full;/* rad/s: the shoulder rate at which a brake (the whole budget) starts and takes over */
    /* the landing's target with the next leap armed (rc_land_target, rc_land_done) */
    float margin;         /* J: above the leap's e_pump, ... */
    float safe_frac;      /* ... or up to this fraction of the plan constraint's barrier, whichever is higher, */
    float top_frac;       /* ... but never above this fraction of it */
    float calm_rate;      /* rad/s: the arm counts as out of a fold below this shoulder rate */
} rc_land_cfg_t;

void rc_land_cfg_default(rc_land_cfg_t *c, float tau_max, float rate_max);
float rc_land_torque(const rc_land_cfg_t *c, const rc_dyn_t *d, const rc_joint_t *s);
/* With the next leap armed (its take-off energy e_pump known), the landing has a target: it hands straight to
 * that leap's pump (the climb from a swing, which trims the rest at the next back extreme) as soon as the swing
 * lies below rc_land_target (a swing on the plan's constraint that the pump can take over without going over the
 * bar: the higher of e_pump + margin and safe x the constraint's barrier, at most top x the barrier) with the arm
 * not in a fold (|theta2'| below calm_rate: mid-fold the arm's motion still moves joules), or at once once it
 * is below e_pump itself (each fold more is a joule the pump must put back). A catch that leaves less than the
 * target is not landed at all (docs/control.md, "Catch and landing"). */
float rc_land_target(const rc_land_cfg_t *c, float e_pump, float barrier);
bool rc_land_done(const rc_land_cfg_t *c, float e_target, float e_pump, float energy, float dth2);

/* ---- blend: a C1 offset that starts at (y0, y0') and decays critically damped with time constant tb ---- */
void rc_blend_eval(float y0, float dy0, float tb, float t, float *off, float *doff, float *ddoff);

/* ---- flight: tracking of theta2_table(t) + a correction, re-solved for the catch ---- */
#define RC_FLIGHT_NODES 16
#define RC_FLIGHT_SCAN 25   /* candidates of the coarse start of the in-flight solve (one per tick) */

typedef struct {
    float d, h;               /* bar B relative to gripper 1's bar */
    float x0, y0, vx0, vy0;   /* CoM at release relative to bar A, and its velocity */
    float g;
    float H;                  /* angular momentum about the CoM (running mean of measurements) */
    unsigned nH;
    rc_joint_t rel;           /* the release state as measured */
    /* correction profile, anchored at release: from (dc, ddc) to df at the catch time T with zero rate, plus
     * bp sin^2(pi t/T) (a mid-flight tuck that changes the spin, not the end); Delta(t) is C1 */
    float dc, ddc, T, df, bp;  /* the solution */
    float Tr, dfr, bpr;        /* what the reference uses: follows the solution through a short lag */
    /* solver */
    int stage;                /* -25..-1: coarse scan (after a stall), 0: e, 1..3: Jacobian columns, 4: the step */
    float scan_base[2], scan_best, scan_df, scan_bp; /* the scan: its centre and best candidate */
    unsigned scans;           /* scans done this flight */
    rc_vec2_t e0;             /* prediction at the present (T, df, bp) */
    float J[6];               /* de/d(T, df, bp): row x then row y */
    float lam;                /* Marquardt damping */
    unsigned tries;           /* rejected steps on this Jacobian */
    float pred_miss;          /* predicted tip-to-bar distance at the catch, m */
    bool frozen;              /* no more corrections (too close to the catch or a fault) */
    float dist_prev;          /* measured tip-to-bar distance of the previous tick (closing decision) */
    unsigned updates;
    float grid, lead;         /* s: jaws commanded on ticks of this period close lead later, so the catch
                               * happens at lead + a whole number of ticks after release; 0: any time */
    float rate_var[2];        /* (rad/s)^2: variances of the release rates' estimates (how far H may move each) */
    float incr_var;           /* rad^2: noise variance of one tick's theta1 increment (how far the fit may go) */
    float model_var;          /* relative variance of the hanging model's A, C, P, Q (how far the CoM scale may
                               * trust them) */
    /* the flight's own fit of its rotation (flight.c): d theta1 = h dt - b' cos theta2 (2 d theta1 + d theta2)
     * - g' d theta2 over windows, least squares with the model as a weak prior */
    rc_fly_coef_t k;          /* the coefficients the prediction uses: the model's, then the fit's */
    rc_fly_coef_t rel_k;      /* the model's (the fit's prior) */
    float fitN[6], fitr[3];   /* normal equations (lower triangle) and right-hand side of (h, b', g') */
    unsigned fit_n;           /* samples seen */
    float w_prev[3], w_acc[3];/* the window's last sample (theta1', theta2, cos theta2) and its integrals */
    bool fitted;              /* k and H are the fit's */
    float H_var;              /* the fit's variance of H */
    /* the CoM's distance from gripper 1 scaled by com_scale: the hanging model fixes P and Q but not the total
     * mass they are divided by (the hanging dynamics do not see it); the flight's inertia ratios do */
    float com_scale;
    float x0m, y0m, vx0m, vy0m; /* the release CoM state of the unscaled model (x0.. = com_scale x0m..) */
    float tip_a, tip_b;       /* CoM-to-tip lever arms along link 1 and 2 with that scale */
    float u1, u2;             /* the CoM's offset from gripper 1 along link 1 and link 2 (the model's P/M, Q/M, then
                               * the fits'): x0.. and tip_a, tip_b follow from them */
    float l1, l2;
    rc_joint_t relf;          /* the release state with its rates fused with H */
    /* the accelerometer's fit (flight.c, rc_flight_acc_sample): the IMU at gripper a sees the rotation of gripper a
     * about the CoM; its double integral against the angles gives u1, u2 (what no hanging motion shows) */
    bool acc_ref, acc_fitted, acc_sensor_tip; /* reference taken; fitted; the sensor is link 2's end (holding b) */
    float acc_phi, acc_t;     /* the previous sample's link-a angle; s since the reference */
    float acc_t0;             /* s: the reference sample's time after the release (<= 0: on the bar) */
    float acc_c[4];           /* the fit's a, b: with the sensor at gripper 1, the CoM relative to the bar and its
                               * velocity at the release */
    float accF[2], accD[2];   /* velocity and position of (sensor - CoM) relative to the reference's, less its
                               * velocity times time: the integrals of the specific force */
    float accN[21], accr[6];  /* normal equations of (u1, u2, -r(0), -r'(0)), lower triangle */
    float acc_p[6], acc_w[6]; /* the prior: the model's u1, u2 and what it says of a, b; its weights */
    float accL[6][RC_FIT_MAX], accb[6];  /* the last solve's factor and right-hand side (two ticks) */
    bool acc_factored;
    unsigned acc_n;
    float acc_var;            /* m^2: a row's error variance (the prior's weight) */
    /* the sensor's own state at the reference, carried across the release from the take-off (rc_acc_hang_t):
     * with gripper b holding the sensor is the far end and moves at the reference; known, the fit's a, b give
     * the CoM and its velocity as they do for gripper a */
    bool acc_carry;
    float acc_s[2], acc_v[2]; /* m, m/s: the sensor's position relative to the bar and velocity at the reference */
    float acc_dl[2];          /* m: the links' lengths less the model's (the take-off's fit) */
} rc_flight_t;

/* ---- the sensor's own motion in the take-off from gripper b (flight.c, rc_acc_hang_*) ----
 * Hanging from gripper b the IMU at gripper a is the far end, s(t) = bar + l1 e1 + l2 e12: its specific force
 * integrated twice from a reference sample against the angles gives the lengths' errors dl1, dl2, the sensor's
 * velocity at the reference, and the first bar's calibration's gain error eps on the axis along link a (about
 * the calibration's centroid c: true = calibrated + eps (calibrated - c)). That axis carries the far end's
 * centripetal acceleration, many g on a long leap's whip where the calibration saw one: its integral does not
 * cancel, and a gain 0.05 % off made 10-20 mm/s of the sensor's velocity at the release. Angles only (no rates).
 * Least squares on the flight's rows, 7 unknowns. */
typedef struct {
    bool on;                  /* reference taken */
    bool solved, factored;
    float l1, l2, g;
    float c;                  /* m/s^2: the calibration's centroid on the axis along link a */
    float phi, t;             /* the previous sample's link-a angle; s since the reference */
    float F[2], D[2];         /* the specific force's integrals (world), from the reference */
    float Fe[2], De[2];       /* the same of the reading along link a less its centroid (eps' regressor) */
    float N[28], r[7];        /* normal equations of (-dl1, -dl2, -(s(ref) - bar), -s'(ref), -eps), lower triangle */
    float p[7], w[7];         /* the prior (the model's lengths, the angles' and rates' reference state, the
                               * calibration), weights */
    float L[7][RC_FIT_MAX], b[7]; /* the factor and right-hand side (split over two ticks) */
    float x[7];               /* the last solution */
    unsigned n;
} rc_acc_hang_t;

/* The reference sample (model frame, gripper b holding: link 1 is link b), link a's angle, the calibration's
 * centroid on the axis along link a (m/s^2). */
void rc_acc_hang_start(rc_acc_hang_t *h, const rc_model_t *m, const rc_joint_t *raw, float phi_a, float c);
/* One calibrated accelerometer sample with its raw joint sample, still hanging; solves every 16th. */
void rc_acc_hang_sample(rc_acc_hang_t *h, const rc_joint_t *raw, float phi_a, const float acc[2], float dt);
/* The sensor at the last sample: position relative to the bar, velocity, and the lengths' errors (false if not
 * solved yet). */
bool rc_acc_hang_state(const rc_acc_hang_t *h, float s[2], float v[2], float dl[2]);
/* The calibration's gain error along link a that the take-off measured (false if not solved). */
bool rc_acc_hang_gain_err(const rc_acc_hang_t *h, float *eps);
/* The flight's accelerometer reference is the sensor at s, moving at v (relative to the bar): call before the
 * reference sample. */
void rc_flight_acc_carry(rc_flight_t *f, const float s[2], const float v[2], const float dl[2]);

/* Start a flight from the measured release state s (model frame, gripper 1 on bar A at the origin).
 * tab: the plan's flight table on 0..tf (hold outside). */
void rc_flight_start(rc_flight_t *f, const rc_model_t *m, const rc_table_t *tab, const rc_joint_t *s,
                     float d, float h, float tf);
/* The reference theta2 at flight time t (table + correction): value, rate, acceleration. */
void rc_flight_ref(const rc_flight_t *f, const rc_table_t *tab, float t, float *th2, float *dth2, float *ddth2);
/* Jaws that close lead after a command given on a tick of period grid: near the catch the solve holds T on
 * lead + a whole number of ticks (rc_flight_start sets no grid). */
void rc_flight_set_catch_grid(rc_flight_t *f, float grid, float lead);
/* The release rates' error variance, from the estimator (rc_flight_start assumes them unknown). */
void rc_flight_set_rate_var(rc_flight_t *f, float var1, float var2);
/* The noise variance of one tick's theta1 increment from the rate samples (the gyro's noise times dt^2), for
 * the flight's own fit. */
void rc_flight_set_incr_var(rc_flight_t *f, float var);
/* How well the hanging model's A, C, P, Q are known (relative variance; rc_flight_start assumes the 5 % of a
 * model nobody identified): the CoM scale the flight finds from them weighs against the weighed mass by it. */
void rc_flight_set_model_var(rc_flight_t *f, float rel_var);
/* One raw sample (model frame, not the estimate: its prediction would colour the fit with the model) for the
 * flight's fit of its inertia ratios and, from them and m's hanging parameters, of the CoM's scale. */
void rc_flight_fit_sample(rc_flight_t *f, const rc_model_t *m, const rc_joint_t *raw, float dt);
/* One accelerometer sample in flight (hal.h's acc_a, less its calibrated offset) with the raw joint sample taken
 * with it (model frame) and link a's angle; t_sample: when it was taken, s after the release (samples from before
 * it are skipped); sensor_at_tip: the IMU is at link 2's end (gripper b holds the model's link 1). Refines u1, u2
 * and with them the CoM's parabola and lever arms. */
void rc_flight_acc_sample(rc_flight_t *f, const rc_joint_t *raw, float phi_a, const float acc[2], float t_sample,
                          bool sensor_at_tip, float dt);
/* One tick of the in-flight re-solve (about one residual evaluation per tick). */
void rc_flight_solve_tick(rc_flight_t *f, const rc_model_t *m, const rc_table_t *tab, const rc_joint_t *s,
                          float t);
/* Torque for flight tracking of the reference at t. */
float rc_flight_torque(const rc_flight_t *f, const rc_model_t *m, const rc_table_t *tab, const rc_joint_t *s,
                       float t, const rc_gains_t *g);
/* Tip of gripper 2 relative to bar B at flight time t from the measured shape, m (x, y). */
rc_vec2_t rc_flight_tip_to_bar(const rc_flight_t *f, const rc_model_t *m, const rc_joint_t *s, float t);
/* Predicted tip-of-gripper-2 minus bar at catch time T with correction df at the catch, from the state s at
 * flight time t (the solver's one evaluation; exposed for tests). */
rc_vec2_t rc_flight_predict(const rc_flight_t *f, const rc_model_t *m, const rc_table_t *tab, const rc_joint_t *s,
                            float t, float T, float df, float bp);

#endif

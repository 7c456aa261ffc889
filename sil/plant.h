/* plant.h: the robot in ODE. Two links (a: gripper a -> shoulder, b: shoulder -> gripper b), a shoulder hinge with
 * a torque- and speed-limited actuator, a gripper hinge from a holding gripper to its bar, gravity, planar motion.
 * No firmware, no HAL: the runner (main.c) and the fidelity tests drive it with sil_plant_step().
 *
 * World frame: x towards the next bars, y up, z out of the plane; angles from the downward vertical, CCW positive,
 * u(phi) = (sin phi, -cos phi). phi_a = absolute angle of link a, q = angle of link b relative to link a
 * (hal.h). Numerical facts behind the choices: docs/sil.md and ../shared/notes/ode-plant.md. */
#ifndef RICOCHET_SIL_PLANT_H
#define RICOCHET_SIL_PLANT_H

#include <stdbool.h>
#include <ode/ode.h>

#define SIL_BARS_MAX 64

/* What the robot truly is (a plant file, sil/plant_file.h; by default firmware/config/robot.json). The joint,
 * motor and gripper terms are ideal at 0. */
typedef struct {
    double m[2], l[2], I[2];
    double lc[2];        /* CoM of each link measured from its own gripper */
    double g, tau_max, rate_max, q_max;
    double shoulder_viscous;   /* N m s/rad, between the links */
    double shoulder_coulomb;   /* N m, as ODE's friction motor on the shoulder hinge (no chatter at rest) */
    double bar_viscous;        /* N m s/rad, a holding gripper on its bar */
    double motor_lag_s;        /* first-order lag of the applied torque behind the command, s */
    double torque_ripple;      /* applied = (1 + r sin(SIL_RIPPLE_PER_RAD q)) x lagged command, fraction */
    double grip_close_s;       /* the jaws close this long after the close command, s */
} sil_robot_t;

/* Torque ripple periods per radian of shoulder angle: a 21 pole-pair motor behind a 6:1 gear, ripple at its
 * 6th electrical harmonic would be 756; the plant uses the electrical frequency itself (126), slow enough for
 * a 1 kHz step to resolve at the swing's rates. */
#define SIL_RIPPLE_PER_RAD 126.0

typedef struct { double x, y; } sil_vec2_t;

/* A gripper event of the last step (catch or release), for the runner's leap bookkeeping. */
typedef struct {
    bool caught;         /* a catch happened in the last sil_plant_step */
    int grip, bar;       /* which gripper, which bar */
    double t;            /* time of the catch (closest approach, inside the step) */
    double dist;         /* tip-to-bar distance when the hinge formed, m */
    double speed;        /* tip speed relative to the bar just before the hinge formed, m/s */
} sil_catch_t;

/* What the sensors would see and what the log records, at the plant's current time. */
typedef struct {
    double t;
    double phi_a, dphi_a;   /* phi_a is continuous (unwrapped) */
    double q, dq;
    sil_vec2_t tip[2];      /* gripper tips */
    sil_vec2_t com, vcom;   /* system CoM and its velocity */
    double H;               /* angular momentum about the system CoM, kg m^2/s (z) */
    double acc_a[2];        /* the IMU's accelerometer at gripper a: the mean specific force (acceleration less
                             * gravity) over the last period, in link a's frame: [0] along link a (gripper a ->
                             * shoulder), [1] across it (CCW), m/s^2 */
    double energy;          /* kinetic + potential, J, potential zero at y = 0 */
} sil_meas_t;

typedef struct {
    sil_robot_t rob;
    sil_vec2_t bar[SIL_BARS_MAX];
    int n_bars;
    double h;            /* ODE step, s */
    double erp, cfm;
    double catch_tol;    /* m */
    double t;
    dWorldID world;
    dBodyID body[2];
    dJointID shoulder;
    dJointID grip_joint[2];  /* hinge to a bar, 0 when the gripper holds nothing */
    dJointID plane;          /* planar constraint on link a while no bar holds the robot */
    int hold_bar[2];         /* bar held by each gripper, -1 none */
    bool grip_cmd[2];        /* jaws commanded closed */
    double tau_cmd;          /* shoulder torque command, N m */
    double tau_applied;      /* after the actuator limits, last step */
    double tau_prev;         /* the step before (the leapfrog kick uses the mean of the two) */
    /* leapfrog bookkeeping: ODE's stored velocity belongs to t - h/2 */
    double v_prev[2][6];     /* stored body velocities before the last step (lin xyz, ang xyz) */
    bool have_prev;
    double phi_unwrap;       /* continuous phi_a */
    sil_catch_t ev;
    sil_vec2_t acc_v_prev;   /* gripper a's velocity, angle and time at the previous measure (the accelerometer) */
    double acc_phi_prev, acc_t_prev;
    bool acc_have_prev;
    sil_meas_t meas;         /* cache of sil_plant_measure for the current state */
    bool meas_valid;
    bool released[2];        /* a release happened in the last sil_plant_set_grip */
    double tau_lagged;       /* the motor's torque after its lag (= tau_cmd when motor_lag_s = 0) */
    double jaws_at[2];       /* time the jaws finish closing after the last close command (-inf: closed) */
} sil_plant_t;

void sil_robot_from_params(sil_robot_t *r);   /* build/gen/robot_params.h */

/* Creates the world (no robot holding anything yet). Returns false on bad arguments. */
bool sil_plant_init(sil_plant_t *p, const sil_robot_t *r, const sil_vec2_t *bars, int n_bars, double h,
                    double catch_tol);
void sil_plant_free(sil_plant_t *p);

/* Places the robot: gripper a at (xa, ya) moving at (vxa, vya), the angles and their rates. Holding nothing. */
void sil_plant_place(sil_plant_t *p, double xa, double ya, double phi_a, double q, double vxa, double vya,
                     double dphi_a, double dq);
/* Places the robot hanging from bar `bar` by gripper `grip` with the model-frame state (theta1 of the holding
 * link, theta2 of the shoulder, their rates), the gripper closed around the bar. */
void sil_plant_hang(sil_plant_t *p, int grip, int bar, double theta1, double theta2, double dtheta1,
                    double dtheta2);

/* Gripper command. Opening a holding gripper releases its bar (takes effect now); closing arms the catch. */
void sil_plant_set_grip(sil_plant_t *p, int grip, bool close);
void sil_plant_set_torque(sil_plant_t *p, double tau);
/* One ODE step of h, with the catch test. */
void sil_plant_step(sil_plant_t *p);
void sil_plant_measure(sil_plant_t *p, sil_meas_t *m);
bool sil_plant_holding(const sil_plant_t *p);   /* any gripper on a bar */
bool sil_plant_jaws_closed(const sil_plant_t *p, int grip);   /* commanded closed and done closing */

#endif

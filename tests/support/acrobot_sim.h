/* acrobot_sim.h: a reduced-model plant for closed-loop unit tests (host only, double precision).
 * Hanging: RK4 of the paper's (1)-(2) about the holding gripper. Free flight: the CoM on its parabola and the
 * two-link chain rotating about it (H conserved), RK4. Release opens the hinge; a catch is a plastic impact at
 * the free gripper's tip (generalised momenta about the new pivot and of the swinging link about the shoulder
 * conserved); the body then hangs from the bar itself. Written independently of firmware/src/model.c (own equations, double) so each checks the other.
 * Sensors follow hal.h: phi_a, q (and rates) in hardware terms whichever gripper holds. */
#ifndef RICOCHET_ACROBOT_SIM_H
#define RICOCHET_ACROBOT_SIM_H

#include <stdbool.h>
#include "ricochet/hal.h"

#define SIM_BARS_MAX 4

typedef struct {
    double m1, m2, l1, l2, lc1, lc2, I1, I2, g; /* link 1 = the frame's holding link */
} sim_params_t;

typedef struct {
    sim_params_t par[2];    /* [0]: seen from gripper a (robot.json), [1]: seen from gripper b (swapped) */
    double tau_max;
    double bar_viscous;     /* N m s/rad: friction at the holding gripper, -c theta1' (0 after sim_init) */
    int frame;              /* 0: coordinates with link a as link 1, 1: with link b */
    bool flying;
    double px, py;          /* hanging: pivot (holding gripper) in the world */
    double th1, th2, dth1, dth2;
    double xc, yc, vxc, vyc; /* flight: CoM in the world */
    double t;
    bool grip_cmd[2];
    int nbars;
    double bar[SIM_BARS_MAX][2];
    double catch_tol;
    int target_bar;         /* bar whose closest approach is tracked in flight */
    double min_miss;        /* closest tip-to-target distance seen in this flight, m */
    double miss_at_close;   /* tip-to-target distance when the free gripper was first commanded closed */
    int catches;
    double tau_applied;     /* model-frame torque of the last step */
    double acc_a[2];        /* the IMU's accelerometer at gripper a (hal.h acc_a): the mean specific force over the
                             * last sim_step, link a's frame */
    bool have_acc;
} acrobot_sim_t;

/* Robot from the generated robot_params.h, hanging at rest from gripper a on bar 0 at the origin. */
void sim_init(acrobot_sim_t *s);
void sim_add_bar(acrobot_sim_t *s, double x, double y);
/* Set the hanging state in the current frame. */
void sim_set_state(acrobot_sim_t *s, double th1, double th2, double dth1, double dth2);
/* Sensors as the HAL reports them. */
void sim_sensors(const acrobot_sim_t *s, rc_inputs_t *in);
/* Apply the outputs for dt seconds (n RK4 sub-steps): torque, release and catch. */
void sim_step(acrobot_sim_t *s, const rc_outputs_t *out, double dt, int n);
/* Energy relative to hanging at rest on the current pivot (hanging only). */
double sim_energy(const acrobot_sim_t *s);
/* World position of gripper "which" (0 a, 1 b) tip. */
void sim_grip_pos(const acrobot_sim_t *s, int which, double *x, double *y);
/* Flight: angular momentum about the CoM. */
double sim_momentum(const acrobot_sim_t *s);

#endif

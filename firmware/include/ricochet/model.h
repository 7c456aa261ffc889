/* model.h: the reduced two-link model of the paper, (1)-(2) hanging and (4)-(6) in ballistic flight, for any
 * (m1, m2, l1, l2, lc1, lc2, I1, I2) (docs/control.md has the derivation).
 *
 * Model frame: gripper 1 (the holding one) at the origin, x towards the next bar, y up; angles from the
 * downward vertical, counter-clockwise positive, u(phi) = (sin phi, -cos phi). theta1: absolute angle of
 * link 1 (gripper 1 -> shoulder), theta2: shoulder angle (link 2 relative to link 1).
 *
 * Both phases share one structure: with A, B, C, the inertia
 *     d11 = A + 2 B cos theta2,  d12 = C + B cos theta2,  d22 = C
 *     n1 = -B sin theta2 theta2' (2 theta1' + theta2') + g (W4 sin theta1 + W5 sin(theta1 + theta2))
 *     n2 =  B sin theta2 theta1'^2 + g W5 sin(theta1 + theta2)
 *     d11 theta1'' + d12 theta2'' + n1 = 0,   d12 theta1'' + d22 theta2'' + n2 = tau
 * Hanging: A = w1 + w2, B = w3, C = w2, W4 = w4, W5 = w5 (the paper's omegas).
 * Flight (rotation about the CoM, which flies its parabola): A = c1 c2, B = c1 c5, C = c1 c4, no gravity;
 * then p1 = d11 theta1' + d12 theta2' is H of (4). Float: the target's FPU is single precision.
 */
#ifndef RICOCHET_MODEL_H
#define RICOCHET_MODEL_H

#include <stdbool.h>

typedef struct {
    float A, B, C;     /* inertia coefficients, see above */
    float W4, W5;      /* gravity coefficients (0 in flight) */
    float g;
} rc_dyn_t;

typedef struct {
    float m1, m2, l1, l2, lc1, lc2, I1, I2, g;
    float M, P, Q;            /* M = m1 + m2, P = m1 lc1 + m2 l1, Q = m2 lc2 */
    float c1, c2, c3, c4, c5; /* (5), with the corrected c2 */
    float tip_a, tip_b;       /* tip of gripper 2 = CoM + tip_a u(theta1) + tip_b u(theta1 + theta2) */
    rc_dyn_t hang, fly;
} rc_model_t;

typedef struct {
    float th1, th2, dth1, dth2;
} rc_joint_t;

typedef struct {
    float x, y;
} rc_vec2_t;

/* From the generated robot_params.h; swapped: the robot seen from gripper 2 (link roles exchanged). */
void rc_model_init(rc_model_t *m, bool swapped);
/* The general constructor the init uses (also for tests with other robots). */
void rc_model_make(rc_model_t *m, float m1, float m2, float l1, float l2, float lc1, float lc2, float I1,
                   float I2, float g);

/* Mass matrix d11, d12, d22 and the bias n1, n2 of the structure above. */
void rc_dyn_mass(const rc_dyn_t *d, float th2, float *d11, float *d12, float *d22);
void rc_dyn_bias(const rc_dyn_t *d, const rc_joint_t *s, float *n1, float *n2);
/* Accelerations for a torque (forward dynamics). */
void rc_dyn_accel(const rc_dyn_t *d, const rc_joint_t *s, float tau, float *ddth1, float *ddth2);

/* Energy while hanging: kinetic + potential, relative to hanging at rest (theta1 = theta2 = 0). */
float rc_model_energy(const rc_model_t *m, const rc_joint_t *s);
/* Potential energy only (same reference). */
float rc_model_potential(const rc_model_t *m, float th1, float th2);
/* CoM position and velocity relative to gripper 1 (while hanging; in flight relative to where gripper 1 is). */
rc_vec2_t rc_model_com(const rc_model_t *m, float th1, float th2);
rc_vec2_t rc_model_com_vel(const rc_model_t *m, const rc_joint_t *s);
/* Angular momentum about the CoM, (4) with the corrected c2. */
float rc_model_momentum(const rc_model_t *m, const rc_joint_t *s);
/* Tip of gripper 2 relative to gripper 1. */
rc_vec2_t rc_model_tip(const rc_model_t *m, float th1, float th2);
/* |tip - CoM| as a function of theta2. */
float rc_model_tip_radius(const rc_model_t *m, float th2);
/* theta1' in ballistic flight from H and theta2, theta2' (6). */
float rc_model_flight_dth1(const rc_model_t *m, float H, float th2, float dth2);
/* Antiderivative of (c4 + c5 cos x) / (c2 + c3 cos x) for |x| < pi: the path term of integrating (6). */
float rc_model_path_term(const rc_model_t *m, float th2);

/* The flight's coefficients (5) alone: what the flight's rotation depends on, so that a flight can refit them
 * from its own measurements (flight.c) without touching the model. */
typedef struct {
    float c1, c2, c3, c4, c5;
} rc_fly_coef_t;
rc_fly_coef_t rc_model_fly_coef(const rc_model_t *m);
float rc_fly_momentum(const rc_fly_coef_t *k, const rc_joint_t *s);
float rc_fly_path_term(const rc_fly_coef_t *k, float th2);

float rc_wrap_pi(float a);

#endif

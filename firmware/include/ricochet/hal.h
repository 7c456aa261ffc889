/* hal.h: the firmware's only door to hardware.
 *
 * The firmware core never touches a register, a socket or a simulator. Each control period the port (the
 * Cortex-M board in firmware/port/<board>/, or the SIL in sil/) fills an rc_inputs_t from its sensors,
 * calls rc_fw_step(), and applies the rc_outputs_t to its actuators. Everything is in physical terms of
 * the robot's two links, "a" and "b", each with its own gripper; which one holds the bar, and so which is
 * link 1 of the paper's model, is the firmware's business.
 *
 * Conventions (docs/ARCHITECTURE.md): angles in rad, rates in rad/s, torque in N m, time in s.
 * phi_a     absolute angle of link a (gripper a -> shoulder) from the downward vertical, CCW positive (IMU)
 * q         shoulder angle: absolute angle of link b (shoulder -> gripper b) minus phi_a (encoder)
 * tau       shoulder torque, positive drives q up
 * Holding with a: theta1 = phi_a, theta2 = q.  Holding with b: theta1 = phi_a + q + pi, theta2 = -q.
 */
#ifndef RICOCHET_HAL_H
#define RICOCHET_HAL_H

#include <stdbool.h>
#include <stdint.h>

#define RC_CAN_RX_MAX 16 /* frames the port may hand in per tick */
#define RC_CAN_TX_MAX 16 /* frames the firmware may emit per tick */

enum { RC_GRIP_A = 0, RC_GRIP_B = 1 };

typedef struct {
    uint32_t id;      /* 11-bit standard or 29-bit extended identifier */
    uint8_t dlc;      /* 0..8 */
    bool extended;
    uint8_t data[8];
} rc_can_frame_t;

typedef struct {
    float t;                  /* time of this tick, s (the port's clock; the firmware never reads one) */
    float sample_age;         /* s: how long before t the port sampled the sensors (0 when it does not know);
                               * the firmware predicts the state forward by it */
    float phi_a, dphi_a;      /* IMU: absolute angle and rate of link a */
    float q, dq;              /* shoulder encoder: angle and rate */
    float acc_a[2];           /* IMU accelerometer, mounted at gripper a: the specific force (acceleration less
                               * gravity, m/s^2) averaged over the period up to the sample, in link a's frame:
                               * [0] along link a (gripper a -> shoulder), [1] across it (CCW). Hanging still
                               * from a: (-g cos phi_a, g sin phi_a). In ballistic flight it sees only the rotation
                               * about the CoM, so it shows where the CoM is (flight.c) */
    bool acc_ok;              /* the port has an accelerometer and this sample of it is good */
    bool grip_closed[2];      /* gripper a/b feedback: jaws closed */
    bool grip_on_bar[2];      /* gripper a/b feedback: jaws closed around a bar (load switch) */
    bool sensors_ok;          /* port's own sanity check of its sensors (bus error, stale sample) */
    bool overrun;             /* the port missed the previous tick deadline */
    uint8_t n_rx;
    rc_can_frame_t rx[RC_CAN_RX_MAX];
} rc_inputs_t;

typedef struct {
    float tau;                /* shoulder torque command, N m (already clamped to the actuator limit) */
    bool grip_close[2];       /* gripper a/b command: true = close */
    uint8_t n_tx;
    rc_can_frame_t tx[RC_CAN_TX_MAX];
} rc_outputs_t;

/* Implemented by each port (not by the firmware core): */
void rc_hal_read(rc_inputs_t *in);
void rc_hal_write(const rc_outputs_t *out);

#endif

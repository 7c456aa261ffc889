/* sil_hal.h: the SIL's port of hal.h. rc_hal_read() samples the ODE plant (with optional seeded noise and latency)
 * and the CAN bus; rc_hal_write() hands the torque and gripper commands to the plant and the frames to the bus.
 * hal.h's functions take no context, so the runner binds one plant (and bus) before the first tick. */
#ifndef RICOCHET_SIL_HAL_H
#define RICOCHET_SIL_HAL_H

#include <stdint.h>
#include "plant.h"
#include "bus.h"

#define SIL_LATENCY_MAX 256   /* ticks */

/* The sensors and the bus as the port sees them. All 0 = ideal. */
typedef struct {
    double noise_angle;   /* rad, std dev of the angle noise (IMU and encoder, --noise); 0 = none */
    double noise_rate;    /* rad/s, std dev of the rate noise */
    double latency_s;     /* age of every sample when the firmware gets it, s (0..SIL_LATENCY_MAX periods); a
                           * fraction of a period is the linear blend of the two samples around it */
    double encoder_counts;  /* shoulder encoder counts per revolution (0 = exact): q is quantised and the port's
                             * dq is the difference of two quantised readings over the period */
    double imu_noise, imu_rate_noise;   /* rad, rad/s: std dev of the IMU's angle and rate noise (phi_a) */
    double imu_bias;      /* rad: constant offset of the IMU's angle */
    double imu_acc_noise; /* m/s^2: std dev of the accelerometer's noise, each axis */
    double imu_acc_bias[2]; /* m/s^2: constant offsets of the accelerometer's axes (along, across link a) */
    double imu_acc_scale[2];/* fraction: each axis' gain error (reads (1 + scale) x the specific force) */
    double can_loss;      /* fraction of CAN frames lost, each way */
    uint64_t seed;        /* noise generator seed: same seed, same noise */
} sil_sensor_opts_t;

/* period: the control period (the tick time the HAL reports is k * period). bus may be NULL. */
void sil_hal_bind(sil_plant_t *plant, const sil_sensor_opts_t *opts, sil_bus_t *bus, double period);
/* The tick counter the HAL stamps on the inputs; advanced by the runner after each plant advance. */
void sil_hal_tick(void);

#endif

/* telemetry.h: what the firmware reports about itself each tick (filled by the phase machine, streamed by proto,
 * logged by the SIL). Model frame: theta1/theta2 of the paper with the holding gripper as gripper 1. */
#ifndef RICOCHET_TELEMETRY_H
#define RICOCHET_TELEMETRY_H

#include <stdint.h>

typedef struct {
    float t;
    uint8_t phase;           /* rc_phase_t */
    uint8_t fault;           /* rc_fault_t */
    uint8_t holding;         /* RC_GRIP_A / RC_GRIP_B: the gripper that is (or was last) on a bar */
    uint8_t leaps_done;      /* catches since init */
    float theta1, theta2, dtheta1, dtheta2;
    float energy;            /* J above hanging at rest on the current bar */
    float tau;               /* shoulder torque command, model frame */
    uint32_t armed_plan_id;  /* 0 when none */
    /* last leap: measured release minus planned (theta1, theta2, dtheta1, dtheta2), in-flight correction */
    float release_err[4];
    float correction;        /* size of the in-flight correction applied (rad of theta2 at the catch) */
    float pred_miss;         /* predicted tip-to-bar distance, m (flight), else 0 */
    /* the identification's last solve (ident.h): base parameters, fit, verdicts */
    float id_A, id_C, id_P, id_Q, id_resid_rel, id_se_rel;
    uint16_t id_rows;
    uint8_t id_trusted, id_applied;
} rc_telemetry_t;

#endif

/* firmware.h: the firmware's public API. One context struct owned by the caller, an init, one fixed-step tick.
 *
 *   rc_fw_t fw;                        // static storage, the caller's
 *   rc_fw_init(&fw, &cfg);             // once, robot parameters come from the generated robot_params.h
 *   for (;;) { rc_hal_read(&in); rc_fw_step(&fw, &in, &out); rc_hal_write(&out); }
 *
 * Plans arrive as a container (docs/plan-container.md) either over CAN (ISO-TP, handled inside rc_fw_step)
 * or, in the SIL, through rc_fw_load_plan(): the same validation path either way.
 * Module headers (model.h, control.h, plan.h, phase.h, proto.h) hold the pieces; this one ties them together.
 */
#ifndef RICOCHET_FIRMWARE_H
#define RICOCHET_FIRMWARE_H

#include <stddef.h>
#include <stdint.h>
#include <stdbool.h>
#include "ricochet/hal.h"
#include "ricochet/result.h"

typedef enum {
    RC_PHASE_HANG = 0,    /* hanging at rest on a bar, waiting for an armed plan */
    RC_PHASE_PUMP = 1,    /* energy accumulation on the swing */
    RC_PHASE_TAKEOFF = 2, /* final swing towards the planned pre-fly state */
    RC_PHASE_FLIGHT = 3,  /* released, table-driven shoulder profile with in-flight correction */
    RC_PHASE_CATCH = 4,   /* open gripper closing in the planned window */
    RC_PHASE_SWING = 5,   /* swinging on the new bar, impact absorbed, ready for the next leap */
    RC_PHASE_FAULT = 6    /* see rc_fault_t: each fault has a defined safe behaviour (docs/phases.md) */
} rc_phase_t;

typedef enum {
    RC_FAULT_NONE = 0,
    RC_FAULT_MISSED_CATCH = 1,
    RC_FAULT_NO_PLAN = 2,
    RC_FAULT_SENSOR = 3,
    RC_FAULT_SATURATION = 4,
    RC_FAULT_OVERRUN = 5
} rc_fault_t;

/* rc_result_t, the reasons a plan, a command or a configuration is refused: ricochet/result.h */

typedef struct rc_config_s {
    float period;          /* control period, s (default 1e-3) */
    float catch_tol;       /* m: tip-to-bar distance at which to close the open gripper */
    float sat_time_max;    /* s: torque saturated longer than this -> RC_FAULT_SATURATION */
    float grip_lead;       /* s: the jaws' closing time; the close goes out this long before the predicted catch
                            * (default robot.json grip_close_s; 0 = instant jaws: close on the tip distance).
                            * With real jaws the firmware measures each gripper's own time once and uses that */
    float imu_cal;         /* s: hang still this long before the first leap to calibrate the IMU's angle offset
                            * (default 0.3; 0 = no calibration) */
    bool id_apply;         /* fly the model identified on bar 0 when it is trusted and refutes the belief (a
                            * base parameter 0.5 % and 3 standard errors off; default true: model class 197/200
                            * with it at 90b1f70, docs/robustness.md) */
    uint32_t can_node;     /* CAN node id (0..15), selects the frame ids, see the DBC */
} rc_config_t;

void rc_config_default(rc_config_t *cfg);

#include "ricochet/fw_state.h" /* defines rc_fw_t (the context struct) from the module states */

rc_result_t rc_fw_init(rc_fw_t *fw, const rc_config_t *cfg);
void rc_fw_step(rc_fw_t *fw, const rc_inputs_t *in, rc_outputs_t *out);

/* Plan store door, shared by the CAN download and the SIL's plan file. */
rc_result_t rc_fw_load_plan(rc_fw_t *fw, const uint8_t *buf, size_t len, uint32_t *plan_id, uint32_t *crc);
/* The same door in steps, for the download inside the tick (rc_fw_load_plan is exactly these run to the end):
 * begin refuses at once with RC_ERR_PHASE when no plan may be loaded now, else starts the container check;
 * the caller advances it with rc_plan_check_step (plan.h) a bounded number of bytes per tick, buf untouched;
 * finish asks the phase machine again and stores the plan (or returns the check's reason, RC_ERR_BUSY if the
 * check has not finished). */
rc_result_t rc_fw_load_plan_begin(rc_fw_t *fw, rc_plan_check_t *ck, const uint8_t *buf, size_t len);
rc_result_t rc_fw_load_plan_finish(rc_fw_t *fw, const rc_plan_check_t *ck, const uint8_t *buf, uint32_t *plan_id,
                                   uint32_t *crc);
rc_result_t rc_fw_arm(rc_fw_t *fw, uint32_t plan_id);
/* During a leap (its plan armed, not hanging or swinging, no fault): a stored plan queued for the bar the leap
 * catches, armed on the catch's tick when the robot there can fly it (the latest queued; dropped if the leap ends
 * another way). RC_ERR_PHASE on a bar: a plan for this bar is armed with rc_fw_arm. */
rc_result_t rc_fw_arm_next(rc_fw_t *fw, uint32_t plan_id);
/* A plan download's check may run now: not in flight, and no plan queued for the next bar (its slot is the one a
 * load writes); else the received container waits (rc_proto). */
bool rc_fw_can_load(const rc_fw_t *fw);
rc_result_t rc_fw_abort(rc_fw_t *fw);

rc_phase_t rc_fw_phase(const rc_fw_t *fw);
rc_fault_t rc_fw_fault(const rc_fw_t *fw);

#endif

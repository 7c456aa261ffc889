/* firmware.c: the public API (firmware.h). Ties the modules together: checks the configuration, owns the one
 * tick (CAN in, phase machine, actuator limits, CAN out) and is the plan store's door, asking the phase machine
 * whether a plan may be loaded or armed now. */
#include <math.h>
#include "ricochet/firmware.h"
#include "robot_params.h"

#define TAU_MAX_F ((float)RC_ROBOT_TAU_MAX)

/* Configuration bounds: what the control law and the CAN id scheme can live with. */
#define PERIOD_MIN 1e-4f      /* 10 kHz: the tick must still fit the CPU budget */
#define PERIOD_MAX 1e-2f      /* 100 Hz: slower and the catch window (a few ms) is missed */
#define CATCH_TOL_MAX 0.2f    /* m: closing farther than this from the bar misses it */
#define SAT_TIME_MAX 5.0f     /* s */
#define GRIP_LEAD_MAX 0.1f    /* s: a gripper slower than this cannot catch a bar passing at several m/s */
#define IMU_CAL_MAX 5.0f      /* s */
#define CAN_NODE_MAX 15u

void rc_config_default(rc_config_t *cfg)
{
    cfg->period = 1e-3f;
    cfg->catch_tol = 0.02f;
    cfg->sat_time_max = 0.2f;
    cfg->grip_lead = (float)RC_ROBOT_GRIP_CLOSE_S;
    cfg->imu_cal = 0.3f;
    cfg->id_apply = true;
    cfg->can_node = 0u;
}

static rc_result_t config_check(const rc_config_t *c)
{
    if (!isfinite(c->period) || !isfinite(c->catch_tol) || !isfinite(c->sat_time_max) || !isfinite(c->grip_lead)
        || !isfinite(c->imu_cal))
        return RC_ERR_NAN;
    if (!(c->period >= PERIOD_MIN && c->period <= PERIOD_MAX))
        return RC_ERR_RANGE;
    if (!(c->catch_tol > 0.0f && c->catch_tol <= CATCH_TOL_MAX))
        return RC_ERR_RANGE;
    if (!(c->sat_time_max > 0.0f && c->sat_time_max <= SAT_TIME_MAX))
        return RC_ERR_RANGE;
    if (!(c->grip_lead >= 0.0f && c->grip_lead <= GRIP_LEAD_MAX))
        return RC_ERR_RANGE;
    if (!(c->imu_cal >= 0.0f && c->imu_cal <= IMU_CAL_MAX))
        return RC_ERR_RANGE;
    if (c->can_node > CAN_NODE_MAX)
        return RC_ERR_RANGE;
    return RC_OK;
}

rc_result_t rc_fw_init(rc_fw_t *fw, const rc_config_t *cfg)
{
    if (fw == NULL || cfg == NULL)
        return RC_ERR_RANGE;
    const rc_result_t r = config_check(cfg);
    if (r != RC_OK)
        return r;  /* fw untouched: a running firmware keeps its configuration */
    fw->cfg = *cfg;
    rc_plan_store_init(&fw->plans);
    fw->tel = (rc_telemetry_t){0};
    rc_phase_init(&fw->beh, cfg->period, cfg->catch_tol, cfg->sat_time_max);
    fw->beh.grip_lead = cfg->grip_lead;
    fw->beh.imu_cal = cfg->imu_cal;
    fw->beh.id_apply = cfg->id_apply;
    rc_proto_init(&fw->proto, cfg->can_node);
    return RC_OK;
}

void rc_fw_step(rc_fw_t *fw, const rc_inputs_t *in, rc_outputs_t *out)
{
    /* Defaults before the phase machine writes its commands: no torque, grippers as they are. */
    out->tau = 0.0f;
    out->grip_close[RC_GRIP_A] = in->grip_closed[RC_GRIP_A];
    out->grip_close[RC_GRIP_B] = in->grip_closed[RC_GRIP_B];
    out->n_tx = 0u;

    const unsigned n_rx = in->n_rx <= RC_CAN_RX_MAX ? in->n_rx : RC_CAN_RX_MAX;
    for (unsigned i = 0; i < n_rx; i++)
        rc_proto_rx(&fw->proto, fw, &in->rx[i], in->t);

    const unsigned ev = rc_phase_step(&fw->beh, rc_plan_store_armed(&fw->plans), in, out, &fw->tel);
    if (ev & RC_EV_LEAP_DONE) {
        rc_plan_store_disarm(&fw->plans);
        /* the next leap, armed during this one: from the catch's tick (the landing swing is its take-off); a
         * plan the robot on the new bar cannot fly stays unarmed (the host's arm then gets the reason) */
        const rc_plan_t *p = (ev & RC_EV_CAUGHT) ? rc_plan_store_find(&fw->plans, fw->next_id) : NULL;
        if (p != NULL && rc_phase_plan_ok(&fw->beh, p))
            (void)rc_plan_store_arm(&fw->plans, fw->next_id);
        fw->next_id = 0u;
    }

    /* The actuator limit holds whatever the control law asked; a non-finite command becomes no torque. */
    if (!isfinite(out->tau))
        out->tau = 0.0f;
    else if (out->tau > TAU_MAX_F)
        out->tau = TAU_MAX_F;
    else if (out->tau < -TAU_MAX_F)
        out->tau = -TAU_MAX_F;

    const rc_plan_t *armed = rc_plan_store_armed(&fw->plans);
    fw->tel.armed_plan_id = armed != NULL ? armed->plan_id : 0u;

    rc_proto_tx(&fw->proto, fw, in->t, out);
}

rc_result_t rc_fw_load_plan_begin(rc_fw_t *fw, rc_plan_check_t *ck, const uint8_t *buf, size_t len)
{
    if (!rc_fw_can_load(fw))
        return RC_ERR_PHASE;
    rc_plan_check_begin(ck, buf, len);
    return RC_OK;
}

rc_result_t rc_fw_load_plan_finish(rc_fw_t *fw, const rc_plan_check_t *ck, const uint8_t *buf, uint32_t *plan_id,
                                   uint32_t *crc)
{
    if (!rc_fw_can_load(fw))
        return RC_ERR_PHASE;   /* asked again: the phase may have moved on while the check ran */
    return rc_plan_store_commit(&fw->plans, ck, buf, plan_id, crc);
}

/* The synchronous door is the stepped one run to the end, so the two cannot disagree. */
rc_result_t rc_fw_load_plan(rc_fw_t *fw, const uint8_t *buf, size_t len, uint32_t *plan_id, uint32_t *crc)
{
    rc_plan_check_t ck;
    const rc_result_t r = rc_fw_load_plan_begin(fw, &ck, buf, len);
    if (r != RC_OK)
        return r;
    (void)rc_plan_check_step(&ck, buf, RC_PLAN_MAX_BYTES);
    return rc_fw_load_plan_finish(fw, &ck, buf, plan_id, crc);
}

/* (a plan queued for the next bar sits in the slot a load would write: the load waits for the catch) */
bool rc_fw_can_load(const rc_fw_t *fw)
{
    return rc_phase_can_load(&fw->beh) && fw->next_id == 0u;
}

rc_result_t rc_fw_arm_next(rc_fw_t *fw, uint32_t plan_id)
{
    const rc_plan_t *p = rc_plan_store_find(&fw->plans, plan_id);
    const rc_plan_t *armed = rc_plan_store_armed(&fw->plans);
    /* a leap in progress (its plan armed, off the bar's swing phases), not faulted */
    if (armed == NULL || rc_phase_can_arm(&fw->beh) || fw->beh.phase == RC_PHASE_FAULT)
        return RC_ERR_PHASE;
    if (p == NULL)
        return RC_ERR_NO_PLAN;
    if (plan_id == armed->plan_id)
        return RC_ERR_PHASE;
    fw->next_id = plan_id;
    return RC_OK;
}

rc_result_t rc_fw_arm(rc_fw_t *fw, uint32_t plan_id)
{
    if (!rc_phase_can_arm(&fw->beh))
        return RC_ERR_PHASE;
    const rc_plan_t *p = rc_plan_store_find(&fw->plans, plan_id);
    if (p == NULL)
        return RC_ERR_NO_PLAN;
    /* A valid container the behaviour still cannot fly (e.g. a pump target above its cap) is refused here,
     * with a reason, rather than faulting at take-off. */
    if (!rc_phase_plan_ok(&fw->beh, p))
        return RC_ERR_RANGE;
    const rc_result_t r = rc_plan_store_arm(&fw->plans, plan_id);
    if (r == RC_OK)
        fw->tel.armed_plan_id = plan_id;
    return r;
}

rc_result_t rc_fw_abort(rc_fw_t *fw)
{
    rc_phase_abort(&fw->beh);
    rc_plan_store_disarm(&fw->plans);
    fw->next_id = 0u;
    fw->tel.armed_plan_id = 0u;
    return RC_OK;
}

rc_phase_t rc_fw_phase(const rc_fw_t *fw)
{
    return (rc_phase_t)fw->beh.phase;
}

rc_fault_t rc_fw_fault(const rc_fw_t *fw)
{
    return (rc_fault_t)fw->beh.fault;  /* latched by the phase machine until an abort */
}

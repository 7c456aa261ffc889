/* fw_state.h: the one context struct, composed of the modules' states. Owned by the caller; sized at build time. */
#ifndef RICOCHET_FW_STATE_H
#define RICOCHET_FW_STATE_H

#include "ricochet/plan.h"
#include "ricochet/phase.h"
#include "ricochet/proto.h"
#include "ricochet/telemetry.h"

typedef struct rc_fw {
    rc_config_t cfg;
    rc_plan_store_t plans;
    rc_behaviour_t beh;
    rc_proto_t proto;
    rc_telemetry_t tel;
    uint32_t next_id;         /* a plan armed during a leap, for the bar it catches (0: none) */
} rc_fw_t;

#endif

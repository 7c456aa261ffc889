/* plan.h: the plan container decoder and the double-buffered plan store (docs/plan-container.md). */
#ifndef RICOCHET_PLAN_H
#define RICOCHET_PLAN_H

#include <stddef.h>
#include <stdint.h>
#include <stdbool.h>
#include "ricochet/result.h"

#define RC_PLAN_MAGIC 0x4C504352u
#define RC_PLAN_VERSION 1u
#define RC_PLAN_TABLE_MAX 64u
#define RC_PLAN_HEADER_BYTES 80u
#define RC_PLAN_MAX_BYTES (RC_PLAN_HEADER_BYTES + 8u * 2u * RC_PLAN_TABLE_MAX + 4u)
#define RC_PLAN_FLAG_C1 0x01u
#define RC_PLAN_FLAG_ON_THE_WAY 0x02u /* the take-off starts at the catch before it (phase.c rico_*) */

/* A decoded, validated plan: the container's fields in order. */
typedef struct {
    uint32_t plan_id;
    uint32_t crc;
    uint8_t n_takeoff, n_flight, flags;
    float d, h, k, b, e_pump;
    float theta1_to, theta10, theta20, dtheta10, dtheta20;
    float theta1f, theta2f, tf, v0, beta0, H0;
    float to_theta2[RC_PLAN_TABLE_MAX], to_slope[RC_PLAN_TABLE_MAX];
    float fl_theta2[RC_PLAN_TABLE_MAX], fl_dtheta2[RC_PLAN_TABLE_MAX];
} rc_plan_t;

/* Two slots: one may be armed (in use by a leap) while the other receives the next plan. */
typedef struct {
    rc_plan_t slot[2];
    bool valid[2];
    int8_t armed;            /* slot index armed, -1 none */
    uint8_t last_loaded;     /* slot that received the newest plan */
} rc_plan_store_t;

/* Decode and validate one container (docs/plan-container.md) into *out. Every rule of the document is checked,
 * and the robot limits (theta2_max, rate_max) come from robot_params.h. Checks run in this order, the first
 * failure is the reason: length < 16 or > RC_PLAN_MAX_BYTES -> LENGTH; magic -> MAGIC; version -> VERSION;
 * header length != len or != 80 + 8 (n_takeoff + n_flight) + 4 -> LENGTH; CRC -> CRC; any float not finite
 * -> NAN; then field ranges (plan_id 0, table sizes, flags, reserved, each float) -> RANGE.
 * Bounds are compared in float32 (a bound such as pi is rounded to the nearest float, as the encoder's
 * float32(pi) is). *out is written only when the result is RC_OK. */
rc_result_t rc_plan_decode(const uint8_t *buf, size_t len, rc_plan_t *out);

/* The same check in steps, for a caller with a per-tick budget (the CAN download, proto.c). One implementation:
 * rc_plan_decode and rc_plan_store_load run exactly these two functions to the end. begin does the header's
 * checks (length, magic, version, header length) at once; step sweeps at most max_bytes more of the container
 * (rounded down to whole 4-byte words, 0: none) through the CRC, the NaN and the range checks, and returns true
 * once the verdict is in ck->result (the same reason, in the same order, as rc_plan_decode's). buf must not change
 * between begin and the last step. */
typedef struct {
    uint16_t len;            /* container length (0 if the header already failed) */
    uint16_t off;            /* bytes swept so far */
    uint32_t crc;            /* CRC-32 of bytes 0..off-1 */
    uint8_t n_takeoff, n_flight;
    uint8_t result;          /* rc_result_t, final once done */
    bool done;
    bool nan, range;         /* a non-finite value / a field out of range seen so far (ranked after the CRC) */
} rc_plan_check_t;

void rc_plan_check_begin(rc_plan_check_t *ck, const uint8_t *buf, size_t len);
bool rc_plan_check_step(rc_plan_check_t *ck, const uint8_t *buf, size_t max_bytes);

/* The store. Nothing here asks the phase machine: firmware.c does that before calling in. */
void rc_plan_store_init(rc_plan_store_t *s);
/* Validate and keep a new plan in the slot that is not armed (the older of the two when none is armed); the
 * armed slot is never written. On any error the store is unchanged. plan_id/crc (may be NULL) get the new
 * plan's id and CRC on success. */
rc_result_t rc_plan_store_load(rc_plan_store_t *s, const uint8_t *buf, size_t len, uint32_t *plan_id,
                               uint32_t *crc);
/* Keep a container whose check is done (the same slot rule as rc_plan_store_load): the check's verdict when it
 * refused the container (store unchanged), RC_ERR_BUSY if the check has not finished. buf is the checked buffer. */
rc_result_t rc_plan_store_commit(rc_plan_store_t *s, const rc_plan_check_t *ck, const uint8_t *buf,
                                 uint32_t *plan_id, uint32_t *crc);
/* Arm the stored plan with this id (the newest when both slots hold it). RC_ERR_NO_PLAN, store unchanged,
 * when no valid slot holds it (id 0 never matches). Arming another plan disarms the previous one. */
rc_result_t rc_plan_store_arm(rc_plan_store_t *s, uint32_t plan_id);
/* The stored plan with this id (the newest when both slots hold it), or NULL; id 0 never matches. */
const rc_plan_t *rc_plan_store_find(const rc_plan_store_t *s, uint32_t plan_id);
/* The leap ended (caught, faulted or aborted): nothing armed; both plans stay stored and may be re-armed. */
void rc_plan_store_disarm(rc_plan_store_t *s);
/* The armed plan, or NULL. */
const rc_plan_t *rc_plan_store_armed(const rc_plan_store_t *s);

#endif

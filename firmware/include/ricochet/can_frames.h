/* can_frames.h: the fixed-layout CAN frames of firmware/config/ricochet.dbc as a C table, and a table-driven codec.
 *
 * The DBC is the one definition. This table is its C mirror, written by hand and held to it by
 * tests/python/test_protocol_dbc.py (every message id, length, cycle time and signal start, length, sign, scale,
 * offset, minimum and maximum compared with cantools' reading of the DBC, and frames encoded by cantools decoded
 * here and vice versa), so the two cannot drift. Ids are for node 0: node N uses id + N. */
#ifndef RICOCHET_CAN_FRAMES_H
#define RICOCHET_CAN_FRAMES_H

#include <stdbool.h>
#include <stdint.h>

#define RC_PROTO_VERSION 1u
#define RC_CAN_NODE_MAX 15u

/* Message indices into rc_can_msgs[] (DBC order). */
enum {
    RC_MSG_COMMAND, RC_MSG_CMD_ACK, RC_MSG_PLAN_ACK, RC_MSG_PLAN_REJECT, RC_MSG_STATUS, RC_MSG_TEL_ANGLES,
    RC_MSG_TEL_DRIVE, RC_MSG_TEL_RELEASE, RC_MSG_TEL_IDENT, RC_MSG_TEL_IDENT_FIT, RC_MSG_ISOTP_FROM_ROBOT, RC_MSG_ISOTP_TO_ROBOT, RC_MSG_HEARTBEAT,
    RC_MSG_COUNT
};

/* Signal indices, per message, in DBC order. */
enum { RC_COMMAND_OPCODE, RC_COMMAND_SEQ, RC_COMMAND_PLAN_ID, RC_COMMAND_RESERVED };
enum { RC_CMD_ACK_OPCODE, RC_CMD_ACK_SEQ, RC_CMD_ACK_RESULT, RC_CMD_ACK_PHASE, RC_CMD_ACK_PLAN_ID };
enum { RC_PLAN_ACK_PLAN_ID, RC_PLAN_ACK_CRC };
enum { RC_PLAN_REJECT_REASON, RC_PLAN_REJECT_PHASE, RC_PLAN_REJECT_LENGTH, RC_PLAN_REJECT_PLAN_ID };
enum { RC_STATUS_PHASE, RC_STATUS_FAULT, RC_STATUS_HOLDING, RC_STATUS_LEAPS_DONE, RC_STATUS_ARMED_PLAN_ID };
enum { RC_TEL_ANGLES_THETA1, RC_TEL_ANGLES_THETA2, RC_TEL_ANGLES_DTHETA1, RC_TEL_ANGLES_DTHETA2 };
enum { RC_TEL_DRIVE_ENERGY, RC_TEL_DRIVE_TAU, RC_TEL_DRIVE_PRED_MISS, RC_TEL_DRIVE_CORRECTION };
enum { RC_TEL_RELEASE_ERR_THETA1, RC_TEL_RELEASE_ERR_THETA2, RC_TEL_RELEASE_ERR_DTHETA1,
       RC_TEL_RELEASE_ERR_DTHETA2 };
enum { RC_TEL_IDENT_A, RC_TEL_IDENT_C, RC_TEL_IDENT_P, RC_TEL_IDENT_Q };
enum { RC_TEL_IDENT_FIT_ROWS, RC_TEL_IDENT_FIT_RESID_REL, RC_TEL_IDENT_FIT_SE_REL, RC_TEL_IDENT_FIT_TRUSTED,
       RC_TEL_IDENT_FIT_APPLIED };
enum { RC_HEARTBEAT_COUNTER, RC_HEARTBEAT_PROTO_VERSION, RC_HEARTBEAT_RX_ERRORS, RC_HEARTBEAT_RX_IGNORED,
       RC_HEARTBEAT_TIME_MS };

/* Command opcodes (DBC VAL_ 256 opcode). */
enum { RC_OP_ARM = 1, RC_OP_ABORT = 2, RC_OP_PING = 3, RC_OP_GET_PLAN = 4, RC_OP_ARM_NEXT = 5 };

typedef struct {
    const char *name;
    uint8_t start, len;     /* little-endian (Intel) bit position of the LSB, width in bits (<= 32) */
    bool is_signed;
    float scale, offset;
    float min, max;         /* physical range (DBC [min|max]) */
} rc_can_sig_t;

typedef struct {
    const char *name;
    uint32_t id;            /* node 0 */
    uint8_t dlc;
    uint16_t cycle_ms;      /* 0: event-driven */
    uint8_t n_sig;
    const rc_can_sig_t *sig;
} rc_can_msg_t;

extern const rc_can_msg_t rc_can_msgs[RC_MSG_COUNT];

/* Raw field access on an 8-byte payload. */
int64_t rc_can_get_raw(const uint8_t data[8], const rc_can_sig_t *s);
void rc_can_put_raw(uint8_t data[8], const rc_can_sig_t *s, int64_t raw);
/* Physical value in, raw out, saturated to the signal's [min, max]; a NaN encodes as 0 (offset). */
void rc_can_put_phys(uint8_t data[8], const rc_can_sig_t *s, float v);
float rc_can_get_phys(const uint8_t data[8], const rc_can_sig_t *s);
/* The same on a whole payload held as one little-endian 64-bit word (a frame built signal by signal without
 * re-reading its bytes each time): rc_can_word(data) / rc_can_store(data, w) convert. */
uint64_t rc_can_word(const uint8_t data[8]);
void rc_can_store(uint8_t data[8], uint64_t w);
uint64_t rc_can_pack(uint64_t w, const rc_can_sig_t *s, int64_t raw);
/* Physical value -> raw, saturated to [min, max], NaN -> the raw of 0 (offset). */
int64_t rc_can_phys_to_raw(const rc_can_sig_t *s, float v);
/* The raw value lies in the signal's [min, max]. */
bool rc_can_raw_in_range(const rc_can_sig_t *s, int64_t raw);

/* Frame id of message m for node. */
static inline uint32_t rc_can_id(unsigned m, uint32_t node) { return rc_can_msgs[m].id + node; }

#endif

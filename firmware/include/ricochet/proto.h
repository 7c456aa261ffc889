/* proto.h: the CAN protocol endpoint inside the firmware: DBC frames, the ISO-TP plan download, status and
 * telemetry streaming (docs/protocol.md). Purely reactive: fed frames and time by rc_fw_step, no background work.
 * Frames: firmware/config/ricochet.dbc (C mirror: can_frames.h). Transport: isotp.h. A received plan is checked
 * over the following ticks, RC_PROTO_PLAN_CHECK_BYTES per tick, and answered when the check ends. */
#ifndef RICOCHET_PROTO_H
#define RICOCHET_PROTO_H

#include <stdint.h>
#include "ricochet/hal.h"
#include "ricochet/plan.h"
#include "ricochet/isotp.h"
#include "ricochet/can_frames.h"

struct rc_fw;

#define RC_PROTO_QUEUE 16u        /* answers waiting for a transmit slot */
#define RC_PROTO_FAST_S 0.010f    /* Status, TelAngles, TelDrive: 100 Hz, and at once on a phase change */
#define RC_PROTO_SLOW_S 0.100f    /* TelRelease, Heartbeat: 10 Hz; TelIdent, TelIdentFit: 10 Hz, half a period
                                   * later (the tick budget: not all four frames' encoding in one tick) */
/* The flow control the robot grants a plan download. Default: block size 0 and STmin 0, the whole container after
 * the first frame (one round trip; the port queues what a tick cannot take: the SIL's endpoint and a socket do).
 * A port whose CAN controller cannot hold a burst until the next tick (bxCAN: a 3-frame FIFO read once per tick)
 * builds with e.g. -DRC_PROTO_ISOTP_STMIN=1 (one frame per 1 ms tick; a full download then takes ~0.2 s) or
 * drains the FIFO from its receive interrupt. */
#ifndef RC_PROTO_ISOTP_BS
#define RC_PROTO_ISOTP_BS 0u
#endif
#ifndef RC_PROTO_ISOTP_STMIN
#define RC_PROTO_ISOTP_STMIN 0u   /* ISO 15765-2 encoding: 0..127 ms, 0xF1..0xF9 100..900 us */
#endif
#define RC_PROTO_ISOTP_TX_MAX 8u  /* ISO-TP frames (flow control + readback data) sent per tick */
/* Container bytes the plan check sweeps per tick (CRC, NaN, ranges: rc_plan_check_step), from the tick after the
 * last frame; the tick after the sweep stores the plan (~2,400) and answers. 128 bytes cost ~1,700 host
 * instructions (2,400 for the first, the 16 header fields), so a check tick fits next to the heaviest tick a load
 * is allowed in (PUMP with its streams); a full 1108-byte
 * container is answered 10 ticks after its last frame (docs/protocol.md, make bench-can). */
#ifndef RC_PROTO_PLAN_CHECK_BYTES
#define RC_PROTO_PLAN_CHECK_BYTES 128u
#endif

typedef struct {
    uint32_t node;
    rc_isotp_t tp;
    /* Two container buffers: one receives the next download, the other keeps the last accepted container
     * (the GET_PLAN readback sends it). They swap when a download is accepted. */
    uint8_t buf[2][RC_PLAN_MAX_BYTES];
    uint8_t rx_idx;               /* buffer receiving */
    bool have_accepted;           /* buf[rx_idx ^ 1] holds an accepted container of accepted_len bytes */
    uint16_t accepted_len;
    /* The received container under check, buf[rx_idx]: no reception writes it until the check is answered (a new
     * first or single frame drops the check, answered RC_ERR_BUSY). */
    rc_plan_check_t check;
    bool checking;
    bool check_fresh;             /* started this tick: the sweep begins at the next one */
    bool check_waits;             /* received while no check may run (rc_fw_can_load): held until one may */
    uint16_t check_len;
    rc_can_frame_t queue[RC_PROTO_QUEUE];
    uint8_t q_head, q_n;
    bool streaming;
    float next_fast, next_slow, next_ident;
    uint8_t last_phase;           /* phase in the last Status sent */
    uint8_t hb_counter;
    uint8_t rx_errors, rx_ignored, tx_dropped;   /* saturating counters */
} rc_proto_t;

void rc_proto_init(rc_proto_t *p, uint32_t node);
/* A frame received this tick; may call rc_fw_load_plan_begin / rc_fw_arm / rc_fw_abort on fw. */
void rc_proto_rx(rc_proto_t *p, struct rc_fw *fw, const rc_can_frame_t *f, float t);
/* End of tick: this tick's share of a plan check (rc_fw_load_plan_finish when it is done), then append this
 * tick's frames (acks, status, telemetry, ISO-TP flow control) to out->tx. */
void rc_proto_tx(rc_proto_t *p, struct rc_fw *fw, float t, rc_outputs_t *out);

#endif

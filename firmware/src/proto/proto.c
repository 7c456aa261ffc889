/* proto.c: the firmware's CAN endpoint (proto.h, docs/protocol.md). Commands are answered with a CmdAck, plan
 * downloads with a PlanAck (plan id, CRC) or a PlanReject (reason); every decision about plans and phases is the
 * firmware API's (rc_fw_load_plan_begin/finish, rc_fw_arm, rc_fw_abort), so a frame cannot bypass a check.
 * A received container is checked a bounded share per tick (the tick budget holds whatever its size) and
 * answered when the check ends. */
#include "ricochet/firmware.h"
#include "ricochet/proto.h"

static void inc_sat(uint8_t *c)
{
    if (*c < 255u)
        (*c)++;
}

void rc_proto_init(rc_proto_t *p, uint32_t node)
{
    *p = (rc_proto_t){ 0 };
    p->last_phase = 0xFFu;
    p->node = node <= RC_CAN_NODE_MAX ? node : RC_CAN_NODE_MAX;
    rc_isotp_init(&p->tp, p->buf[0], (uint16_t)RC_PLAN_MAX_BYTES, RC_PROTO_ISOTP_BS, RC_PROTO_ISOTP_STMIN);
}

/* A frame under construction: signals packed into one 64-bit word, stored into the payload once at the end. */
typedef struct {
    rc_can_frame_t f;
    unsigned msg;
    uint64_t w;
} builder_t;

static void frame_new(builder_t *b, unsigned msg, uint32_t node)
{
    b->f = (rc_can_frame_t){ 0 };
    b->f.id = rc_can_id(msg, node);
    b->f.dlc = rc_can_msgs[msg].dlc;
    b->msg = msg;
    b->w = 0;
}

static void put(builder_t *b, unsigned sig, int64_t raw)
{
    b->w = rc_can_pack(b->w, &rc_can_msgs[b->msg].sig[sig], raw);
}

static void putf(builder_t *b, unsigned sig, float v)
{
    const rc_can_sig_t *s = &rc_can_msgs[b->msg].sig[sig];
    b->w = rc_can_pack(b->w, s, rc_can_phys_to_raw(s, v));
}

static const rc_can_frame_t *done(builder_t *b)
{
    rc_can_store(b->f.data, b->w);
    return &b->f;
}

static int64_t get(const rc_can_frame_t *f, unsigned msg, unsigned sig)
{
    return rc_can_get_raw(f->data, &rc_can_msgs[msg].sig[sig]);
}

static void enqueue(rc_proto_t *p, const rc_can_frame_t *f)
{
    if (p->q_n == RC_PROTO_QUEUE) {
        inc_sat(&p->tx_dropped);
        return;
    }
    p->queue[(p->q_head + p->q_n) % RC_PROTO_QUEUE] = *f;
    p->q_n++;
}

static uint32_t armed_id(const struct rc_fw *fw)
{
    const rc_plan_t *a = rc_plan_store_armed(&fw->plans);
    return a != NULL ? a->plan_id : 0u;
}

static void cmd_ack(rc_proto_t *p, const struct rc_fw *fw, unsigned op, unsigned seq, rc_result_t r,
                    uint32_t plan_id)
{
    builder_t b;
    frame_new(&b, RC_MSG_CMD_ACK, p->node);
    put(&b, RC_CMD_ACK_OPCODE, op);
    put(&b, RC_CMD_ACK_SEQ, seq);
    put(&b, RC_CMD_ACK_RESULT, r);
    put(&b, RC_CMD_ACK_PHASE, rc_fw_phase(fw));
    put(&b, RC_CMD_ACK_PLAN_ID, plan_id);
    enqueue(p, done(&b));
}

static uint32_t rd_u32(const uint8_t *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}

/* have: bytes of the container received so far (the plan id sits at bytes 8..11). */
static void plan_reject(rc_proto_t *p, const struct rc_fw *fw, unsigned reason, unsigned len, unsigned have)
{
    builder_t b;
    frame_new(&b, RC_MSG_PLAN_REJECT, p->node);
    put(&b, RC_PLAN_REJECT_REASON, reason);
    put(&b, RC_PLAN_REJECT_PHASE, rc_fw_phase(fw));
    put(&b, RC_PLAN_REJECT_LENGTH, len);
    put(&b, RC_PLAN_REJECT_PLAN_ID, have >= 12u ? rd_u32(p->buf[p->rx_idx] + 8) : 0u);
    enqueue(p, done(&b));
}

static void command(rc_proto_t *p, struct rc_fw *fw, const rc_can_frame_t *f, float t)
{
    const unsigned op = f->dlc >= 1u ? f->data[0] : 0u;
    const unsigned seq = f->dlc >= 2u ? f->data[1] : 0u;
    if (f->dlc != rc_can_msgs[RC_MSG_COMMAND].dlc) {
        inc_sat(&p->rx_errors);
        cmd_ack(p, fw, op, seq, RC_ERR_FRAME, 0u);
        return;
    }
    const rc_can_msg_t *m = &rc_can_msgs[RC_MSG_COMMAND];
    for (unsigned i = 0; i < m->n_sig; i++) {
        if (!rc_can_raw_in_range(&m->sig[i], get(f, RC_MSG_COMMAND, i))) {
            inc_sat(&p->rx_errors);
            cmd_ack(p, fw, op, seq, RC_ERR_FRAME, 0u);
            return;
        }
    }
    const uint32_t plan_id = (uint32_t)get(f, RC_MSG_COMMAND, RC_COMMAND_PLAN_ID);
    rc_result_t r;
    switch (op) {
    case RC_OP_ARM:
        r = rc_fw_arm(fw, plan_id);
        cmd_ack(p, fw, op, seq, r, plan_id);
        return;
    case RC_OP_ARM_NEXT:
        r = rc_fw_arm_next(fw, plan_id);
        cmd_ack(p, fw, op, seq, r, plan_id);
        return;
    case RC_OP_ABORT:
        r = rc_fw_abort(fw);
        break;
    case RC_OP_GET_PLAN:
        if (!p->have_accepted)
            r = RC_ERR_NO_PLAN;
        else   /* RC_ERR_BUSY while a readback is still going out */
            r = rc_isotp_send(&p->tp, p->buf[p->rx_idx ^ 1u], p->accepted_len, t);
        if (r == RC_OK) {
            cmd_ack(p, fw, op, seq, r, rd_u32(p->buf[p->rx_idx ^ 1u] + 8));
            return;
        }
        break;
    default: /* PING */
        r = RC_OK;
        break;
    }
    cmd_ack(p, fw, op, seq, r, armed_id(fw));
}

/* The end of a check: r is rc_fw_load_plan_finish's result (the plan stored when RC_OK); answer it. */
static void plan_answer(rc_proto_t *p, struct rc_fw *fw, rc_result_t r, uint32_t id, uint32_t crc)
{
    p->checking = false;
    if (r != RC_OK) {
        plan_reject(p, fw, r, p->check_len, p->check_len);
        return;
    }
    builder_t b;
    frame_new(&b, RC_MSG_PLAN_ACK, p->node);
    put(&b, RC_PLAN_ACK_PLAN_ID, id);
    put(&b, RC_PLAN_ACK_CRC, crc);
    enqueue(p, done(&b));
    if (rc_isotp_tx_busy(&p->tp))
        return;   /* the readback still reads the other buffer: keep receiving into this one */
    p->accepted_len = p->check_len;
    p->have_accepted = true;
    p->rx_idx ^= 1u;
    rc_isotp_set_rx_buf(&p->tp, p->buf[p->rx_idx]);
}

/* Store (if the check is done and the phase allows) and answer; false while the check still has bytes to sweep
 * and the phase allows a load. */
static bool plan_try_finish(rc_proto_t *p, struct rc_fw *fw)
{
    uint32_t id = 0u, crc = 0u;
    const rc_result_t r = rc_fw_load_plan_finish(fw, &p->check, p->buf[p->rx_idx], &id, &crc);
    if (r == RC_ERR_BUSY)
        return false;
    plan_answer(p, fw, r, id, crc);
    return true;
}

static void isotp_frame(rc_proto_t *p, struct rc_fw *fw, const rc_can_frame_t *f, float t)
{
    if ((p->checking || p->check_waits) && f->dlc >= 1u && (f->data[0] >> 4) <= 1u) {
        /* A single or first frame would be received over the container under check: that one is dropped,
         * unstored, and answered, before the new message starts (ISO 15765-2: the new message wins). */
        p->checking = false;
        p->check_waits = false;
        plan_reject(p, fw, RC_ERR_BUSY, p->check_len, p->check_len);
    }
    const uint16_t had = p->tp.rx_got;
    const bool was_active = rc_isotp_rx_busy(&p->tp);
    const rc_isotp_ev_t e = rc_isotp_rx(&p->tp, f->data, f->dlc, t);
    switch (e.kind) {
    case RC_ISOTP_EV_RX_DONE: {
        p->check_len = e.len;
        if (!rc_fw_can_load(fw)) {   /* in flight, or a plan queued for the next bar: the check waits */
            p->check_waits = true;
            return;
        }
        const rc_result_t r = rc_fw_load_plan_begin(fw, &p->check, p->buf[p->rx_idx], e.len);
        if (r != RC_OK) {
            plan_reject(p, fw, r, e.len, e.len);
            return;
        }
        p->checking = true;
        p->check_fresh = true;
        if (rc_plan_check_step(&p->check, p->buf[p->rx_idx], 0u))
            (void)plan_try_finish(p, fw);   /* the header alone decided (length, magic, version): at once */
        return;
    }
    case RC_ISOTP_EV_RX_ERROR:
        inc_sat(&p->rx_errors);
        plan_reject(p, fw, e.reason, e.len, was_active ? had : 0u);
        return;
    case RC_ISOTP_EV_IGNORED:
        if (e.reason != RC_OK)
            inc_sat(&p->rx_errors);
        else
            inc_sat(&p->rx_ignored);
        return;
    default:
        return;
    }
}

void rc_proto_rx(rc_proto_t *p, struct rc_fw *fw, const rc_can_frame_t *f, float t)
{
    if (f->extended || f->dlc > 8u) {
        inc_sat(f->dlc > 8u ? &p->rx_errors : &p->rx_ignored);
        return;
    }
    if (f->id == rc_can_id(RC_MSG_COMMAND, p->node))
        command(p, fw, f, t);
    else if (f->id == rc_can_id(RC_MSG_ISOTP_TO_ROBOT, p->node))
        isotp_frame(p, fw, f, t);
    else
        inc_sat(&p->rx_ignored);   /* a shared bus: other nodes' frames, and our own kinds we never receive */
}

static bool room(const rc_outputs_t *out, unsigned n)
{
    return (unsigned)out->n_tx + n <= RC_CAN_TX_MAX;
}

static void emit(rc_outputs_t *out, const rc_can_frame_t *f)
{
    out->tx[out->n_tx++] = *f;
}

static void stream_fast(const rc_proto_t *p, const struct rc_fw *fw, rc_outputs_t *out)
{
    const rc_telemetry_t *tel = &fw->tel;
    builder_t b;
    frame_new(&b, RC_MSG_STATUS, p->node);
    put(&b, RC_STATUS_PHASE, rc_fw_phase(fw));
    put(&b, RC_STATUS_FAULT, rc_fw_fault(fw));
    put(&b, RC_STATUS_HOLDING, tel->holding);
    put(&b, RC_STATUS_LEAPS_DONE, tel->leaps_done);
    put(&b, RC_STATUS_ARMED_PLAN_ID, armed_id(fw));
    emit(out, done(&b));
    frame_new(&b, RC_MSG_TEL_ANGLES, p->node);
    putf(&b, RC_TEL_ANGLES_THETA1, tel->theta1);
    putf(&b, RC_TEL_ANGLES_THETA2, tel->theta2);
    putf(&b, RC_TEL_ANGLES_DTHETA1, tel->dtheta1);
    putf(&b, RC_TEL_ANGLES_DTHETA2, tel->dtheta2);
    emit(out, done(&b));
    frame_new(&b, RC_MSG_TEL_DRIVE, p->node);
    putf(&b, RC_TEL_DRIVE_ENERGY, tel->energy);
    putf(&b, RC_TEL_DRIVE_TAU, tel->tau);
    putf(&b, RC_TEL_DRIVE_PRED_MISS, tel->pred_miss);
    putf(&b, RC_TEL_DRIVE_CORRECTION, tel->correction);
    emit(out, done(&b));
}

#define SLOW_FRAMES 2u   /* TelRelease, Heartbeat: stream_slow needs this much room */
#define IDENT_FRAMES 2u  /* TelIdent, TelIdentFit: stream_ident */

static void stream_ident(const rc_proto_t *p, const struct rc_fw *fw, rc_outputs_t *out)
{
    const rc_telemetry_t *tel = &fw->tel;
    builder_t b;
    frame_new(&b, RC_MSG_TEL_IDENT, p->node);
    putf(&b, RC_TEL_IDENT_A, tel->id_A);
    putf(&b, RC_TEL_IDENT_C, tel->id_C);
    putf(&b, RC_TEL_IDENT_P, tel->id_P);
    putf(&b, RC_TEL_IDENT_Q, tel->id_Q);
    emit(out, done(&b));
    frame_new(&b, RC_MSG_TEL_IDENT_FIT, p->node);
    put(&b, RC_TEL_IDENT_FIT_ROWS, tel->id_rows);
    putf(&b, RC_TEL_IDENT_FIT_RESID_REL, tel->id_resid_rel);
    putf(&b, RC_TEL_IDENT_FIT_SE_REL, tel->id_se_rel);
    put(&b, RC_TEL_IDENT_FIT_TRUSTED, tel->id_trusted);
    put(&b, RC_TEL_IDENT_FIT_APPLIED, tel->id_applied);
    emit(out, done(&b));
}

static void stream_slow(rc_proto_t *p, const struct rc_fw *fw, float t, rc_outputs_t *out)
{
    const rc_telemetry_t *tel = &fw->tel;
    builder_t b;
    frame_new(&b, RC_MSG_TEL_RELEASE, p->node);
    for (unsigned i = 0; i < 4u; i++)
        putf(&b, RC_TEL_RELEASE_ERR_THETA1 + i, tel->release_err[i]);
    emit(out, done(&b));
    frame_new(&b, RC_MSG_HEARTBEAT, p->node);
    put(&b, RC_HEARTBEAT_COUNTER, p->hb_counter++);
    put(&b, RC_HEARTBEAT_PROTO_VERSION, RC_PROTO_VERSION);
    put(&b, RC_HEARTBEAT_RX_ERRORS, p->rx_errors);
    put(&b, RC_HEARTBEAT_RX_IGNORED, p->rx_ignored);
    const float ms = t * 1000.0f;
    put(&b, RC_HEARTBEAT_TIME_MS, ms > 0.0f && ms < 4.0e9f ? (int64_t)ms : 0);
    emit(out, done(&b));
}

/* The plan check's share of this tick: a sweep of RC_PROTO_PLAN_CHECK_BYTES, or, once swept, the store and the
 * answer (a tick of their own: filling the slot costs about as much as a sweep). Each tick first asks whether a
 * check may run (rc_fw_can_load: not in flight, no plan queued for the next bar): a check overtaken by the flight
 * pauses and costs it nothing, and goes on after the catch. No sweep in the tick that received the last frames: it
 * has paid for up to RC_CAN_RX_MAX. */
static void plan_check_tick(rc_proto_t *p, struct rc_fw *fw)
{
    if (p->check_waits) {   /* a container received while no check could run: its check begins once one may */
        if (!rc_fw_can_load(fw))
            return;
        p->check_waits = false;
        const rc_result_t r = rc_fw_load_plan_begin(fw, &p->check, p->buf[p->rx_idx], p->check_len);
        if (r != RC_OK) {
            plan_reject(p, fw, r, p->check_len, p->check_len);
            return;
        }
        p->checking = true;
        if (rc_plan_check_step(&p->check, p->buf[p->rx_idx], 0u))
            (void)plan_try_finish(p, fw);
        return;
    }
    if (!p->checking || !rc_fw_can_load(fw))
        return;   /* (a check overtaken by the flight pauses, and goes on after the catch) */
    if (p->check_fresh) {
        p->check_fresh = false;
        return;
    }
    if (!plan_try_finish(p, fw))
        (void)rc_plan_check_step(&p->check, p->buf[p->rx_idx], RC_PROTO_PLAN_CHECK_BYTES);
}

void rc_proto_tx(rc_proto_t *p, struct rc_fw *fw, float t, rc_outputs_t *out)
{
    plan_check_tick(p, fw);

    /* 1. ISO-TP: our flow control first (the sender is waiting on it), then readback data. */
    rc_isotp_frame_t tf[RC_PROTO_ISOTP_TX_MAX];
    unsigned n = 0;
    rc_isotp_ev_t txe;
    const unsigned free_tx = out->n_tx < RC_CAN_TX_MAX ? (unsigned)RC_CAN_TX_MAX - out->n_tx : 0u;
    const unsigned cap = free_tx < RC_PROTO_ISOTP_TX_MAX ? free_tx : RC_PROTO_ISOTP_TX_MAX;
    const uint16_t had = p->tp.rx_got;
    const rc_isotp_ev_t rxe = rc_isotp_poll(&p->tp, t, tf, cap, &n, &txe);
    for (unsigned i = 0; i < n; i++) {
        rc_can_frame_t f = { 0 };
        f.id = rc_can_id(RC_MSG_ISOTP_FROM_ROBOT, p->node);
        f.dlc = tf[i].dlc;
        for (unsigned k = 0; k < 8u; k++)
            f.data[k] = tf[i].data[k];
        emit(out, &f);
    }
    if (rxe.kind == RC_ISOTP_EV_RX_ERROR)
        plan_reject(p, fw, rxe.reason, rxe.len, had);
    (void)txe;   /* a readback that failed (peer gone, overflow) leaves nothing to undo */

    /* 2. Answers, oldest first. */
    while (p->q_n > 0u && room(out, 1u)) {
        emit(out, &p->queue[p->q_head]);
        p->q_head = (uint8_t)((p->q_head + 1u) % RC_PROTO_QUEUE);
        p->q_n--;
    }

    /* 3. Streams, on the robot clock; a stream that finds no room goes out at the next tick. */
    const float half = 0.5f * fw->cfg.period;
    if (!p->streaming) {
        p->streaming = true;
        p->next_fast = t;
        p->next_slow = t;
        p->next_ident = t + 0.5f * RC_PROTO_SLOW_S;
    }
    const uint8_t phase = (uint8_t)rc_fw_phase(fw);
    if (phase != p->last_phase)
        p->next_fast = t;   /* every phase change goes out in the tick it happens: CATCH may last a few ms */
    if (t + half >= p->next_fast && room(out, 3u)) {
        p->last_phase = phase;
        stream_fast(p, fw, out);
        p->next_fast = t + RC_PROTO_FAST_S;   /* from now: after a stall or a phase change, no burst */
    }
    if (t + half >= p->next_slow && room(out, SLOW_FRAMES)) {
        stream_slow(p, fw, t, out);
        p->next_slow += RC_PROTO_SLOW_S;
        if (p->next_slow < t)
            p->next_slow = t + RC_PROTO_SLOW_S;
    }
    if (t + half >= p->next_ident && room(out, IDENT_FRAMES)) {
        stream_ident(p, fw, out);
        p->next_ident += RC_PROTO_SLOW_S;
        if (p->next_ident < t)
            p->next_ident = t + RC_PROTO_SLOW_S;
    }
}

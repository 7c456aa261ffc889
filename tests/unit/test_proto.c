/* test_proto.c: the firmware's CAN endpoint (firmware/src/proto/proto.c) through the real firmware API: frames in
 * through rc_fw_step (or rc_proto_rx/tx where a test must hold the phase), frames out decoded with the DBC's C
 * mirror. Download, ack with (plan id, CRC), arm, abort, readback, stream rates, and every documented rejection
 * leaving the stored plans and the phase as they were. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <string.h>
#include <math.h>
#include <cmocka.h>
#include "ricochet/firmware.h"
#include "ricochet/crc32.h"
#include "plan_builder.h"

#define MAXLOG 4096
static rc_fw_t fw;
static rc_can_frame_t logf_[MAXLOG];
static unsigned nlog;
static float now;
static uint8_t cont[RC_PLAN_MAX_BYTES];
static uint32_t node = 0;

static uint32_t id_of(unsigned m) { return rc_can_id(m, node); }

static void hanging(rc_inputs_t *in)
{
    memset(in, 0, sizeof *in);
    in->t = now;
    in->grip_closed[RC_GRIP_A] = in->grip_on_bar[RC_GRIP_A] = true;
    in->sensors_ok = true;
}

static void collect(const rc_outputs_t *out)
{
    for (unsigned i = 0; i < out->n_tx && nlog < MAXLOG; i++)
        logf_[nlog++] = out->tx[i];
}

/* One tick of the whole firmware with these frames in. */
static void tick(const rc_can_frame_t *f, unsigned n)
{
    rc_inputs_t in;
    rc_outputs_t out;
    hanging(&in);
    for (unsigned i = 0; i < n; i++)
        in.rx[in.n_rx++] = f[i];
    rc_fw_step(&fw, &in, &out);
    assert_true(out.n_tx <= RC_CAN_TX_MAX);
    collect(&out);
    now += fw.cfg.period;
}

/* The endpoint alone (the phase held by the test). */
static void direct(const rc_can_frame_t *f, unsigned n)
{
    rc_outputs_t out;
    memset(&out, 0, sizeof out);
    for (unsigned i = 0; i < n; i++)
        rc_proto_rx(&fw.proto, &fw, &f[i], now);
    rc_proto_tx(&fw.proto, &fw, now, &out);
    collect(&out);
    now += fw.cfg.period;
}

static void init_node(uint32_t nd)
{
    rc_config_t c;
    rc_config_default(&c);
    c.can_node = nd;
    node = nd;
    assert_int_equal(rc_fw_init(&fw, &c), RC_OK);
    nlog = 0;
    now = 0.0f;
}

static int setup(void **s)
{
    (void)s;
    init_node(0);
    return 0;
}

static const rc_can_frame_t *find(unsigned m, unsigned from)
{
    for (unsigned i = from; i < nlog; i++)
        if (logf_[i].id == id_of(m))
            return &logf_[i];
    return NULL;
}

static unsigned count(unsigned m)
{
    unsigned n = 0;
    for (unsigned i = 0; i < nlog; i++)
        n += logf_[i].id == id_of(m);
    return n;
}

static int64_t sig(const rc_can_frame_t *f, unsigned m, unsigned s)
{
    assert_non_null(f);
    assert_int_equal(f->dlc, rc_can_msgs[m].dlc);
    return rc_can_get_raw(f->data, &rc_can_msgs[m].sig[s]);
}

static rc_can_frame_t command_frame(unsigned op, unsigned seq, uint32_t plan_id)
{
    rc_can_frame_t f = { 0 };
    f.id = id_of(RC_MSG_COMMAND);
    f.dlc = 8;
    f.data[0] = (uint8_t)op;
    f.data[1] = (uint8_t)seq;
    for (int i = 0; i < 4; i++)
        f.data[2 + i] = (uint8_t)(plan_id >> (8 * i));
    return f;
}

static size_t make_plan(uint32_t id)
{
    rc_plan_t p;
    pb_default(&p, id, 16, 24);
    return pb_encode(&p, cont);
}

/* Ticks until the robot has answered the container it received (its check runs over several ticks). */
static void settle(void (*via)(const rc_can_frame_t *, unsigned))
{
    for (int i = 0; i < 64 && fw.proto.checking; i++)
        via(NULL, 0);
    assert_false(fw.proto.checking);
}

/* A test-side ISO-TP sender (from the standard, not from isotp.c): FF, then CFs in blocks as the robot's flow
 * control grants them. Returns false if the robot stopped granting. via: tick or direct. */
static bool download(const uint8_t *buf, size_t len, void (*via)(const rc_can_frame_t *, unsigned))
{
    rc_can_frame_t f = { 0 };
    f.id = id_of(RC_MSG_ISOTP_TO_ROBOT);
    f.dlc = 8;
    if (len <= 7) {
        f.data[0] = (uint8_t)len;
        memcpy(f.data + 1, buf, len);
        via(&f, 1);
        settle(via);
        return true;
    }
    f.data[0] = (uint8_t)(0x10 | (len >> 8));
    f.data[1] = (uint8_t)len;
    memcpy(f.data + 2, buf, 6);
    unsigned from = nlog;
    via(&f, 1);
    size_t off = 6;
    unsigned sn = 1;
    unsigned granted = 0;      /* CFs the last flow control allows before the next one (0: all) */
    bool cts = false;
    while (off < len) {
        if (!cts) {
            const rc_can_frame_t *fc = find(RC_MSG_ISOTP_FROM_ROBOT, from);
            if (fc == NULL || fc->data[0] != 0x30)
                return false;
            granted = fc->data[1];
            cts = true;
        }
        rc_can_frame_t blk[16];
        unsigned nb = 0, in_block = 0;
        while (off < len && nb < 16 && (granted == 0 || in_block < granted)) {
            rc_can_frame_t *c = &blk[nb++];
            *c = (rc_can_frame_t){ 0 };
            c->id = f.id;
            const size_t k = len - off < 7 ? len - off : 7;
            c->data[0] = (uint8_t)(0x20 | (sn++ & 0x0F));
            memcpy(c->data + 1, buf + off, k);
            c->dlc = (uint8_t)(1 + k);
            off += k;
            in_block++;
        }
        if (granted != 0 && in_block == granted)
            cts = false;   /* block done: wait for the next flow control */
        from = nlog;
        via(blk, nb);
    }
    settle(via);
    return true;
}

static void test_download_acks_id_and_crc(void **s)
{
    (void)s;
    const size_t len = make_plan(0xA1B2C3D4u);
    assert_true(download(cont, len, tick));
    tick(NULL, 0);
    const rc_can_frame_t *a = find(RC_MSG_PLAN_ACK, 0);
    assert_int_equal(sig(a, RC_MSG_PLAN_ACK, RC_PLAN_ACK_PLAN_ID), 0xA1B2C3D4u);
    assert_int_equal(sig(a, RC_MSG_PLAN_ACK, RC_PLAN_ACK_CRC), rc_crc32(cont, len - 4));
    assert_null(find(RC_MSG_PLAN_REJECT, 0));
    assert_int_equal(rc_fw_phase(&fw), RC_PHASE_HANG);
    /* arm it */
    const rc_can_frame_t c = command_frame(RC_OP_ARM, 7, 0xA1B2C3D4u);
    const unsigned from = nlog;
    tick(&c, 1);
    const rc_can_frame_t *k = find(RC_MSG_CMD_ACK, from);
    assert_int_equal(sig(k, RC_MSG_CMD_ACK, RC_CMD_ACK_OPCODE), RC_OP_ARM);
    assert_int_equal(sig(k, RC_MSG_CMD_ACK, RC_CMD_ACK_SEQ), 7);
    assert_int_equal(sig(k, RC_MSG_CMD_ACK, RC_CMD_ACK_RESULT), RC_OK);
    assert_int_equal(sig(k, RC_MSG_CMD_ACK, RC_CMD_ACK_PLAN_ID), 0xA1B2C3D4u);
    assert_non_null(rc_plan_store_armed(&fw.plans));
    assert_int_equal(rc_plan_store_armed(&fw.plans)->plan_id, 0xA1B2C3D4u);
}

static void test_node_id_offsets_every_frame(void **s)
{
    (void)s;
    init_node(5);
    const size_t len = make_plan(42);
    assert_true(download(cont, len, tick));
    for (int i = 0; i < 20; i++)
        tick(NULL, 0);
    assert_int_equal(count(RC_MSG_PLAN_ACK), 1);
    assert_int_equal(id_of(RC_MSG_PLAN_ACK), 0x125u);
    for (unsigned i = 0; i < nlog; i++) {
        assert_int_equal(logf_[i].id & 0x0Fu, 5u);
        assert_false(logf_[i].extended);
    }
    /* frames for node 0 are someone else's: ignored */
    node = 0;
    const rc_can_frame_t c = command_frame(RC_OP_ARM, 1, 42);
    const unsigned from = nlog;
    tick(&c, 1);
    node = 5;
    assert_null(find(RC_MSG_CMD_ACK, from));
    assert_null(rc_plan_store_armed(&fw.plans));
}

static uint32_t stored_ids(void)
{
    uint32_t h = 0;
    for (int i = 0; i < 2; i++)
        h = h * 31u + (fw.plans.valid[i] ? fw.plans.slot[i].plan_id : 0u);
    return h * 31u + (uint32_t)(fw.plans.armed + 1);
}

/* Loads and arms plan 1, so each rejection below can show that the armed plan and the phase stay. */
static void armed_baseline(void)
{
    const size_t len = make_plan(1);
    assert_true(download(cont, len, tick));
    const rc_can_frame_t c = command_frame(RC_OP_ARM, 0, 1);
    tick(&c, 1);
    assert_non_null(rc_plan_store_armed(&fw.plans));
}

static void expect_reject(unsigned from, rc_result_t reason, uint32_t plan_id)
{
    const rc_can_frame_t *r = find(RC_MSG_PLAN_REJECT, from);
    assert_non_null(r);
    assert_int_equal(sig(r, RC_MSG_PLAN_REJECT, RC_PLAN_REJECT_REASON), reason);
    assert_int_equal(sig(r, RC_MSG_PLAN_REJECT, RC_PLAN_REJECT_PLAN_ID), plan_id);
    assert_null(find(RC_MSG_PLAN_ACK, from));
}

static void test_bad_containers_rejected_with_reason(void **s)
{
    (void)s;
    armed_baseline();
    const uint32_t before = stored_ids();
    const rc_phase_t ph = rc_fw_phase(&fw);
    struct { size_t off; int kind; rc_result_t want; } cases[] = {
        { 0, 0, RC_ERR_CRC },                    /* corrupt a byte, keep the CRC */
        { PB_VERSION, 1, RC_ERR_VERSION },
        { PB_D, 2, RC_ERR_NAN },
        { PB_D, 3, RC_ERR_RANGE },               /* d = 50 m */
        { PB_NTO, 4, RC_ERR_LENGTH },            /* header length no longer matches the tables */
    };
    for (unsigned i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        size_t len = make_plan(77);
        switch (cases[i].kind) {
        case 0: cont[PB_D] ^= 0x01; break;
        case 1: pb_put_u16(cont, PB_VERSION, 2); pb_seal(cont, len); break;
        case 2: pb_put_f32(cont, PB_D, NAN); pb_seal(cont, len); break;
        case 3: pb_put_f32(cont, PB_D, 50.0f); pb_seal(cont, len); break;
        case 4: cont[PB_NTO] = 17; pb_seal(cont, len); break;
        }
        const unsigned from = nlog;
        assert_true(download(cont, len, direct));   /* endpoint only: the armed robot would pump on its own */
        expect_reject(from, cases[i].want, 77);
        assert_int_equal(stored_ids(), before);
        assert_int_equal(rc_fw_phase(&fw), ph);
    }
}

/* In flight a download is held unchecked (no answer, the store unchanged) and checked once the robot is at its
 * catch; in take-off it is checked at once. An ARM is refused off a bar (ERR_PHASE); ARM_NEXT queues a stored plan
 * for the next bar during a leap, and is refused on a bar and for the leap's own plan. */
static void test_plan_in_the_air_waits_and_arm_next_queues(void **s)
{
    (void)s;
    armed_baseline();
    const uint32_t before = stored_ids();
    fw.beh.phase = RC_PHASE_FLIGHT;
    size_t len = make_plan(9);
    unsigned from = nlog;
    assert_true(download(cont, len, direct));
    for (int i = 0; i < 30; i++)
        direct(NULL, 0);
    assert_null(find(RC_MSG_PLAN_REJECT, from));
    assert_null(find(RC_MSG_PLAN_ACK, from));
    assert_int_equal(stored_ids(), before);
    assert_true(fw.proto.check_waits);
    const rc_can_frame_t c = command_frame(RC_OP_ARM, 3, 1);
    unsigned f2 = nlog;
    direct(&c, 1);
    assert_int_equal(sig(find(RC_MSG_CMD_ACK, f2), RC_MSG_CMD_ACK, RC_CMD_ACK_RESULT), RC_ERR_PHASE);
    fw.beh.phase = RC_PHASE_CATCH;   /* the catch: the held container is checked and stored */
    for (int i = 0; i < 30; i++)
        direct(NULL, 0);
    const rc_can_frame_t *a = find(RC_MSG_PLAN_ACK, from);
    assert_non_null(a);
    assert_int_equal(sig(a, RC_MSG_PLAN_ACK, RC_PLAN_ACK_PLAN_ID), 9u);
    assert_non_null(rc_plan_store_find(&fw.plans, 9u));
    assert_int_equal(rc_plan_store_armed(&fw.plans)->plan_id, 1u);   /* the leap's plan stays armed */
    /* ARM_NEXT: plan 9 queued behind the leap's plan 1; not plan 1 itself, not an unknown one */
    const rc_can_frame_t n1 = command_frame(RC_OP_ARM_NEXT, 4, 1), n9 = command_frame(RC_OP_ARM_NEXT, 5, 9),
                         n7 = command_frame(RC_OP_ARM_NEXT, 6, 7);
    f2 = nlog;
    direct(&n1, 1);
    assert_int_equal(sig(find(RC_MSG_CMD_ACK, f2), RC_MSG_CMD_ACK, RC_CMD_ACK_RESULT), RC_ERR_PHASE);
    f2 = nlog;
    direct(&n7, 1);
    assert_int_equal(sig(find(RC_MSG_CMD_ACK, f2), RC_MSG_CMD_ACK, RC_CMD_ACK_RESULT), RC_ERR_NO_PLAN);
    f2 = nlog;
    direct(&n9, 1);
    assert_int_equal(sig(find(RC_MSG_CMD_ACK, f2), RC_MSG_CMD_ACK, RC_CMD_ACK_RESULT), RC_OK);
    assert_int_equal(fw.next_id, 9u);
    /* in take-off a download is checked at once, but not over the queued plan's slot: it waits */
    fw.beh.phase = RC_PHASE_TAKEOFF;
    len = make_plan(10);
    from = nlog;
    assert_true(download(cont, len, direct));
    for (int i = 0; i < 30; i++)
        direct(NULL, 0);
    assert_null(find(RC_MSG_PLAN_ACK, from));
    assert_non_null(rc_plan_store_find(&fw.plans, 9u));
    fw.next_id = 0u;   /* (as the catch leaves it) */
    for (int i = 0; i < 30; i++)
        direct(NULL, 0);
    assert_non_null(find(RC_MSG_PLAN_ACK, from));
    assert_non_null(rc_plan_store_find(&fw.plans, 10u));
    /* on a bar ARM_NEXT has nothing to queue behind */
    fw.beh.phase = RC_PHASE_SWING;
    f2 = nlog;
    direct(&n9, 1);
    assert_int_equal(sig(find(RC_MSG_CMD_ACK, f2), RC_MSG_CMD_ACK, RC_CMD_ACK_RESULT), RC_ERR_PHASE);
}

static void test_arm_without_plan(void **s)
{
    (void)s;
    const rc_can_frame_t c = command_frame(RC_OP_ARM, 4, 1234);
    tick(&c, 1);
    const rc_can_frame_t *k = find(RC_MSG_CMD_ACK, 0);
    assert_int_equal(sig(k, RC_MSG_CMD_ACK, RC_CMD_ACK_RESULT), RC_ERR_NO_PLAN);
    assert_int_equal(sig(k, RC_MSG_CMD_ACK, RC_CMD_ACK_PHASE), RC_PHASE_HANG);
    assert_null(rc_plan_store_armed(&fw.plans));
    /* a loaded plan, but the wrong id */
    const size_t len = make_plan(55);
    assert_true(download(cont, len, tick));
    const rc_can_frame_t c2 = command_frame(RC_OP_ARM, 5, 56);
    const unsigned from = nlog;
    tick(&c2, 1);
    assert_int_equal(sig(find(RC_MSG_CMD_ACK, from), RC_MSG_CMD_ACK, RC_CMD_ACK_RESULT), RC_ERR_NO_PLAN);
    assert_null(rc_plan_store_armed(&fw.plans));
}

static void test_malformed_command_frames(void **s)
{
    (void)s;
    armed_baseline();
    const uint32_t before = stored_ids();
    rc_can_frame_t bad[4];
    bad[0] = command_frame(RC_OP_ABORT, 1, 0);
    bad[0].dlc = 7;                               /* wrong DLC */
    bad[1] = command_frame(9, 2, 0);              /* unknown opcode (out of the signal's range) */
    bad[2] = command_frame(0, 3, 0);
    bad[3] = command_frame(RC_OP_ABORT, 4, 0);
    bad[3].data[7] = 1;                           /* reserved not 0 */
    for (unsigned i = 0; i < 4; i++) {
        const unsigned from = nlog;
        tick(&bad[i], 1);
        const rc_can_frame_t *k = find(RC_MSG_CMD_ACK, from);
        assert_int_equal(sig(k, RC_MSG_CMD_ACK, RC_CMD_ACK_RESULT), RC_ERR_FRAME);
        assert_int_equal(sig(k, RC_MSG_CMD_ACK, RC_CMD_ACK_SEQ), i + 1);
        assert_int_equal(stored_ids(), before);
        assert_non_null(rc_plan_store_armed(&fw.plans));   /* the malformed ABORTs did not abort */
    }
    assert_int_equal(fw.proto.rx_errors, 4);
}

static void test_unknown_ids_are_ignored_and_counted(void **s)
{
    (void)s;
    armed_baseline();
    const uint32_t before = stored_ids();
    rc_can_frame_t f = command_frame(RC_OP_ABORT, 1, 0);
    const uint32_t ids[] = { 0x101, 0x7FF, 0x000, 0x140, 0x580, 0x123 };
    const unsigned from = nlog;
    for (unsigned i = 0; i < 6; i++) {
        f.id = ids[i];
        tick(&f, 1);
    }
    f.id = id_of(RC_MSG_COMMAND);
    f.extended = true;                            /* same number, 29-bit: not ours */
    tick(&f, 1);
    assert_null(find(RC_MSG_CMD_ACK, from));
    assert_int_equal(fw.proto.rx_ignored, 7);
    assert_int_equal(stored_ids(), before);
    assert_non_null(rc_plan_store_armed(&fw.plans));
    /* the heartbeat reports the counts */
    for (int i = 0; i < 120; i++)
        tick(NULL, 0);
    const rc_can_frame_t *hb = NULL;
    for (unsigned i = from; i < nlog; i++)
        if (logf_[i].id == id_of(RC_MSG_HEARTBEAT))
            hb = &logf_[i];
    assert_int_equal(sig(hb, RC_MSG_HEARTBEAT, RC_HEARTBEAT_RX_IGNORED), 7);
    assert_int_equal(sig(hb, RC_MSG_HEARTBEAT, RC_HEARTBEAT_PROTO_VERSION), RC_PROTO_VERSION);
}

static void test_broken_streams_rejected(void **s)
{
    (void)s;
    armed_baseline();
    const uint32_t before = stored_ids();
    size_t len = make_plan(88);
    rc_can_frame_t f = { 0 };
    f.id = id_of(RC_MSG_ISOTP_TO_ROBOT);
    f.dlc = 8;
    /* missing CF: FF, CF1, CF3 */
    f.data[0] = (uint8_t)(0x10 | (len >> 8)); f.data[1] = (uint8_t)len; memcpy(f.data + 2, cont, 6);
    unsigned from = nlog;
    tick(&f, 1);
    rc_can_frame_t c1 = f, c3 = f;
    c1.data[0] = 0x21; memcpy(c1.data + 1, cont + 6, 7);
    c3.data[0] = 0x23; memcpy(c3.data + 1, cont + 20, 7);
    tick(&c1, 1);
    tick(&c3, 1);
    expect_reject(from, RC_ERR_SEQUENCE, 88);
    const rc_can_frame_t *r = find(RC_MSG_PLAN_REJECT, from);
    assert_int_equal(sig(r, RC_MSG_PLAN_REJECT, RC_PLAN_REJECT_LENGTH), len);
    /* timeout: FF, CF1, silence */
    from = nlog;
    tick(&f, 1);
    tick(&c1, 1);
    for (int i = 0; i < 1100; i++)
        tick(NULL, 0);
    expect_reject(from, RC_ERR_TIMEOUT, 88);
    /* FF announcing more than a container can be: overflow, length */
    from = nlog;
    f.data[0] = 0x1F; f.data[1] = 0xFF;
    tick(&f, 1);
    expect_reject(from, RC_ERR_LENGTH, 0);
    /* a container cut short: the stream is whole, the container is not */
    from = nlog;
    assert_true(download(cont, len - 8, tick));
    expect_reject(from, RC_ERR_LENGTH, 88);
    assert_int_equal(stored_ids(), before);
    assert_non_null(rc_plan_store_armed(&fw.plans));
    /* and the channel still works afterwards */
    len = make_plan(89);
    from = nlog;
    assert_true(download(cont, len, tick));
    tick(NULL, 0);
    assert_int_equal(sig(find(RC_MSG_PLAN_ACK, from), RC_MSG_PLAN_ACK, RC_PLAN_ACK_PLAN_ID), 89);
}

static void test_abort_and_ping(void **s)
{
    (void)s;
    armed_baseline();
    rc_can_frame_t c = command_frame(RC_OP_PING, 9, 0);
    unsigned from = nlog;
    tick(&c, 1);
    const rc_can_frame_t *k = find(RC_MSG_CMD_ACK, from);
    assert_int_equal(sig(k, RC_MSG_CMD_ACK, RC_CMD_ACK_RESULT), RC_OK);
    assert_int_equal(sig(k, RC_MSG_CMD_ACK, RC_CMD_ACK_PLAN_ID), 1);
    c = command_frame(RC_OP_ABORT, 10, 0);
    from = nlog;
    tick(&c, 1);
    k = find(RC_MSG_CMD_ACK, from);
    assert_int_equal(sig(k, RC_MSG_CMD_ACK, RC_CMD_ACK_RESULT), RC_OK);
    assert_int_equal(sig(k, RC_MSG_CMD_ACK, RC_CMD_ACK_PLAN_ID), 0);
    assert_null(rc_plan_store_armed(&fw.plans));
    const int ph = (int)sig(k, RC_MSG_CMD_ACK, RC_CMD_ACK_PHASE);
    assert_true(ph == RC_PHASE_HANG || ph == RC_PHASE_SWING);
}

static void test_stream_rates(void **s)
{
    (void)s;
    for (int i = 0; i < 1000; i++)   /* 1 s at the default 1 kHz */
        tick(NULL, 0);
    assert_int_equal(count(RC_MSG_STATUS), 100);
    assert_int_equal(count(RC_MSG_TEL_ANGLES), 100);
    assert_int_equal(count(RC_MSG_TEL_DRIVE), 100);
    assert_int_equal(count(RC_MSG_TEL_RELEASE), 10);
    assert_int_equal(count(RC_MSG_HEARTBEAT), 10);
    const rc_can_frame_t *st = find(RC_MSG_STATUS, 0);
    assert_int_equal(sig(st, RC_MSG_STATUS, RC_STATUS_PHASE), RC_PHASE_HANG);
    /* telemetry values go out scaled and saturated */
    fw.tel.theta1 = 1.2345f;
    fw.tel.energy = 1.0e6f;
    fw.tel.tau = NAN;
    rc_outputs_t out;
    memset(&out, 0, sizeof out);
    fw.proto.next_fast = now;
    rc_proto_tx(&fw.proto, &fw, now, &out);
    const rc_can_frame_t *a = NULL, *d = NULL;
    for (unsigned i = 0; i < out.n_tx; i++) {
        if (out.tx[i].id == id_of(RC_MSG_TEL_ANGLES)) a = &out.tx[i];
        if (out.tx[i].id == id_of(RC_MSG_TEL_DRIVE)) d = &out.tx[i];
    }
    assert_int_equal(sig(a, RC_MSG_TEL_ANGLES, RC_TEL_ANGLES_THETA1), 1235);   /* 0.001 rad */
    assert_int_equal(sig(d, RC_MSG_TEL_DRIVE, RC_TEL_DRIVE_ENERGY), 32767);
    assert_int_equal(sig(d, RC_MSG_TEL_DRIVE, RC_TEL_DRIVE_TAU), 0);
}

static void test_phase_change_streams_at_once(void **s)
{
    (void)s;
    for (int i = 0; i < 3; i++)
        direct(NULL, 0);                 /* Status at t = 0, the next due at 10 ms */
    const unsigned from = nlog;
    fw.beh.phase = RC_PHASE_CATCH;       /* a phase that may last only a few ms */
    direct(NULL, 0);
    const rc_can_frame_t *st = find(RC_MSG_STATUS, from);
    assert_int_equal(sig(st, RC_MSG_STATUS, RC_STATUS_PHASE), RC_PHASE_CATCH);
    fw.beh.phase = RC_PHASE_SWING;
    direct(NULL, 0);
    unsigned n = 0;
    for (unsigned i = from; i < nlog; i++)
        n += logf_[i].id == id_of(RC_MSG_STATUS);
    assert_int_equal(n, 2);
    for (int i = 0; i < 8; i++)
        direct(NULL, 0);                 /* then 100 Hz again, counted from the last one */
    n = 0;
    for (unsigned i = from; i < nlog; i++)
        n += logf_[i].id == id_of(RC_MSG_STATUS);
    assert_int_equal(n, 2);
    direct(NULL, 0);
    direct(NULL, 0);
    n = 0;
    for (unsigned i = from; i < nlog; i++)
        n += logf_[i].id == id_of(RC_MSG_STATUS);
    assert_int_equal(n, 3);
}

static void test_readback_returns_the_accepted_container(void **s)
{
    (void)s;
    rc_can_frame_t c = command_frame(RC_OP_GET_PLAN, 1, 0);
    tick(&c, 1);
    assert_int_equal(sig(find(RC_MSG_CMD_ACK, 0), RC_MSG_CMD_ACK, RC_CMD_ACK_RESULT), RC_ERR_NO_PLAN);
    const size_t len = make_plan(321);
    assert_true(download(cont, len, tick));
    c = command_frame(RC_OP_GET_PLAN, 2, 0);
    unsigned from = nlog;
    tick(&c, 1);
    assert_int_equal(sig(find(RC_MSG_CMD_ACK, from), RC_MSG_CMD_ACK, RC_CMD_ACK_PLAN_ID), 321);
    /* the test is the receiving peer: take the FF, grant everything (BS 0), collect */
    const rc_can_frame_t *ff = find(RC_MSG_ISOTP_FROM_ROBOT, from);
    assert_non_null(ff);
    assert_int_equal(ff->data[0] >> 4, 1);
    assert_int_equal(((ff->data[0] & 0x0F) << 8) | ff->data[1], len);
    uint8_t got[RC_PLAN_MAX_BYTES];
    memcpy(got, ff->data + 2, 6);
    size_t have = 6;
    rc_can_frame_t fc = { 0 };
    fc.id = id_of(RC_MSG_ISOTP_TO_ROBOT);
    fc.dlc = 3;
    fc.data[0] = 0x30;
    from = nlog;
    tick(&fc, 1);
    for (int i = 0; i < 100 && have < len; i++)
        tick(NULL, 0);
    unsigned sn = 1;
    for (unsigned i = from; i < nlog && have < len; i++) {
        if (logf_[i].id != id_of(RC_MSG_ISOTP_FROM_ROBOT))
            continue;
        assert_int_equal(logf_[i].data[0], 0x20 | (sn++ & 0x0F));
        const size_t k = len - have < 7 ? len - have : 7;
        memcpy(got + have, logf_[i].data + 1, k);
        have += k;
    }
    assert_int_equal(have, len);
    assert_memory_equal(got, cont, len);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_download_acks_id_and_crc, setup),
        cmocka_unit_test_setup(test_node_id_offsets_every_frame, setup),
        cmocka_unit_test_setup(test_bad_containers_rejected_with_reason, setup),
        cmocka_unit_test_setup(test_plan_in_the_air_waits_and_arm_next_queues, setup),
        cmocka_unit_test_setup(test_arm_without_plan, setup),
        cmocka_unit_test_setup(test_malformed_command_frames, setup),
        cmocka_unit_test_setup(test_unknown_ids_are_ignored_and_counted, setup),
        cmocka_unit_test_setup(test_broken_streams_rejected, setup),
        cmocka_unit_test_setup(test_abort_and_ping, setup),
        cmocka_unit_test_setup(test_stream_rates, setup),
        cmocka_unit_test_setup(test_phase_change_streams_at_once, setup),
        cmocka_unit_test_setup(test_readback_returns_the_accepted_container, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_plan_download.c: a plan checked over several ticks (the CAN download: proto.c, rc_plan_check_step) decides
 * exactly as the synchronous path (rc_fw_load_plan, the SIL's --plan files) for the golden vector and for every
 * kind of corruption: the same accept or reason, the same (plan id, CRC), the same store afterwards. Also: the
 * check really is spread (no tick sweeps more than RC_PROTO_PLAN_CHECK_BYTES), the stepped check agrees with
 * rc_plan_decode at every byte budget, a check overtaken by take-off is refused, the armed slot is never
 * written, and a new download during a check answers the old one (ERR_BUSY) without storing it. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <math.h>
#include <cmocka.h>
#include "ricochet/firmware.h"
#include "plan_builder.h"

static rc_fw_t fw_sync, fw_can;
static uint8_t golden[RC_PLAN_MAX_BYTES];
static size_t golden_len;
static float now;

#define MAXLOG 256
static rc_can_frame_t logf_[MAXLOG];
static unsigned nlog;

typedef struct {
    rc_result_t r;
    uint32_t id, crc;
} verdict_t;

static void fresh(rc_fw_t *fw)
{
    memset(fw, 0, sizeof *fw);   /* both stores start byte-identical, padding included */
    rc_config_t c;
    rc_config_default(&c);
    assert_int_equal(rc_fw_init(fw, &c), RC_OK);
}

static void hanging(rc_inputs_t *in)
{
    memset(in, 0, sizeof *in);
    in->t = now;
    in->grip_closed[RC_GRIP_A] = in->grip_on_bar[RC_GRIP_A] = true;
    in->sensors_ok = true;
}

/* One tick of fw_can: through rc_fw_step (the real tick), or the endpoint alone when the test holds the phase. */
static bool hold_phase;
static void tick(const rc_can_frame_t *f, unsigned n)
{
    rc_outputs_t out;
    memset(&out, 0, sizeof out);
    if (hold_phase) {
        for (unsigned i = 0; i < n; i++)
            rc_proto_rx(&fw_can.proto, &fw_can, &f[i], now);
        rc_proto_tx(&fw_can.proto, &fw_can, now, &out);
    } else {
        rc_inputs_t in;
        hanging(&in);
        for (unsigned i = 0; i < n; i++)
            in.rx[in.n_rx++] = f[i];
        rc_fw_step(&fw_can, &in, &out);
    }
    nlog = 0;
    for (unsigned i = 0; i < out.n_tx && nlog < MAXLOG; i++)
        logf_[nlog++] = out.tx[i];
    now += 1e-3f;
}

static int64_t sig(const rc_can_frame_t *f, unsigned m, unsigned s)
{
    return rc_can_get_raw(f->data, &rc_can_msgs[m].sig[s]);
}

/* The plan answer among this tick's frames: 1 and *v filled, or 0. */
static int answer(verdict_t *v)
{
    int n = 0;
    for (unsigned i = 0; i < nlog; i++) {
        if (logf_[i].id == rc_can_id(RC_MSG_PLAN_ACK, 0)) {
            v->r = RC_OK;
            v->id = (uint32_t)sig(&logf_[i], RC_MSG_PLAN_ACK, RC_PLAN_ACK_PLAN_ID);
            v->crc = (uint32_t)sig(&logf_[i], RC_MSG_PLAN_ACK, RC_PLAN_ACK_CRC);
            n++;
        } else if (logf_[i].id == rc_can_id(RC_MSG_PLAN_REJECT, 0)) {
            v->r = (rc_result_t)sig(&logf_[i], RC_MSG_PLAN_REJECT, RC_PLAN_REJECT_REASON);
            v->id = v->crc = 0u;
            n++;
        }
    }
    assert_true(n <= 1);
    return n;
}

static rc_can_frame_t tp_frame(void)
{
    rc_can_frame_t f = { 0 };
    f.id = rc_can_id(RC_MSG_ISOTP_TO_ROBOT, 0);
    f.dlc = 8;
    return f;
}

static rc_can_frame_t first_frame(const uint8_t *buf, size_t len)
{
    rc_can_frame_t f = tp_frame();
    f.data[0] = (uint8_t)(0x10 | ((len >> 8) & 0x0F));
    f.data[1] = (uint8_t)len;
    memcpy(f.data + 2, buf, 6);
    return f;
}

/* Sends the consecutive frames from off, 16 per tick (the most a tick takes); stops after the tick with the
 * last one. *sn is the next sequence number. */
static void send_cfs(const uint8_t *buf, size_t len, size_t off, unsigned sn)
{
    while (off < len) {
        rc_can_frame_t blk[RC_CAN_RX_MAX];
        unsigned nb = 0;
        while (off < len && nb < RC_CAN_RX_MAX) {
            rc_can_frame_t *c = &blk[nb++];
            *c = tp_frame();
            const size_t k = len - off < 7 ? len - off : 7;
            c->data[0] = (uint8_t)(0x20 | (sn++ & 0x0F));
            memcpy(c->data + 1, buf + off, k);
            c->dlc = (uint8_t)(1 + k);
            off += k;
        }
        tick(blk, nb);
        if (off < len) {
            verdict_t v;
            assert_int_equal(answer(&v), 0);   /* nothing is answered before the last frame */
        }
    }
}

/* The container over CAN into fw_can, then ticks until the answer. *after: ticks after the last frame's tick.
 * Every one of those ticks sweeps at most RC_PROTO_PLAN_CHECK_BYTES of the container. */
static verdict_t can_load(const uint8_t *buf, size_t len, unsigned *after)
{
    verdict_t v = { RC_OK, 0u, 0u };
    *after = 0;
    if (len <= 7) {
        rc_can_frame_t f = tp_frame();
        f.data[0] = (uint8_t)len;
        memcpy(f.data + 1, buf, len);
        tick(&f, 1);
    } else {
        const rc_can_frame_t ff = first_frame(buf, len);
        tick(&ff, 1);
        if (answer(&v))
            return v;   /* refused at the first frame (longer than any container) */
        send_cfs(buf, len, 6, 1);
    }
    while (!answer(&v)) {
        assert_true(fw_can.proto.checking);
        const uint16_t before = fw_can.proto.check.off;
        tick(NULL, 0);
        (*after)++;
        assert_true(fw_can.proto.check.off - before <= (int)RC_PROTO_PLAN_CHECK_BYTES);
        assert_true(*after <= RC_PLAN_MAX_BYTES / RC_PROTO_PLAN_CHECK_BYTES + 3u);
    }
    assert_false(fw_can.proto.checking);
    return v;
}

/* Both paths from the same fresh state; the same decision and the same store afterwards. */
static void same_decision(const uint8_t *buf, size_t len, const char *what)
{
    fresh(&fw_sync);
    fresh(&fw_can);
    verdict_t s;
    s.id = s.crc = 0u;
    s.r = rc_fw_load_plan(&fw_sync, buf, len, &s.id, &s.crc);
    unsigned after;
    const verdict_t c = can_load(buf, len, &after);
    if (s.r != c.r || s.id != c.id || s.crc != c.crc)
        print_error("%s (len %zu): sync %d id %u crc %08x, over CAN %d id %u crc %08x\n", what, len, s.r,
                    (unsigned)s.id, (unsigned)s.crc, c.r, (unsigned)c.id, (unsigned)c.crc);
    assert_int_equal(c.r, s.r);
    assert_int_equal(c.id, s.id);
    assert_int_equal(c.crc, s.crc);
    assert_memory_equal(&fw_can.plans, &fw_sync.plans, sizeof fw_sync.plans);
}

/* ---- the corpus: bases, and corruptions of each ---- */

static size_t base(unsigned which, uint8_t *buf)
{
    rc_plan_t p;
    switch (which) {
    case 0:
        memcpy(buf, golden, golden_len);
        return golden_len;
    case 1:
        pb_default(&p, 0x0A0B0C0Du, RC_PLAN_TABLE_MAX, RC_PLAN_TABLE_MAX);   /* the largest: 1108 bytes */
        return pb_encode(&p, buf);
    default:
        pb_default(&p, 7u, 2, 2);                                           /* the smallest: 116 bytes */
        return pb_encode(&p, buf);
    }
}

static int load_golden(void **state)
{
    (void)state;
    FILE *f = fopen("tests/golden/plan_v1.bin", "rb");
    assert_non_null(f);
    golden_len = fread(golden, 1, sizeof golden, f);
    fclose(f);
    assert_true(golden_len > 80u);
    return 0;
}

static void test_golden_vector_accepted_alike(void **state)
{
    (void)state;
    uint8_t buf[RC_PLAN_MAX_BYTES];
    const size_t len = base(0, buf);
    fresh(&fw_can);
    unsigned after;
    const verdict_t v = can_load(buf, len, &after);
    assert_int_equal(v.r, RC_OK);
    assert_true(after >= 2u);   /* spread: the answer comes ticks after the last frame, not in its tick */
    same_decision(buf, len, "golden");
    for (unsigned b = 1; b < 3; b++) {
        const size_t n = base(b, buf);
        same_decision(buf, n, "builder plan");
    }
}

static void test_length_magic_version_crc_alike(void **state)
{
    (void)state;
    static uint8_t buf[RC_PLAN_MAX_BYTES + 16];
    for (unsigned b = 0; b < 3; b++) {
        size_t len = base(b, buf);
        same_decision(buf, len - 4, "cut short");
        len = base(b, buf);
        memset(buf + len, 0, 4);
        same_decision(buf, len + 4, "4 bytes too many");
        len = base(b, buf);
        pb_put_u16(buf, PB_LENGTH, (uint16_t)(len + 8));
        pb_seal(buf, len);
        same_decision(buf, len, "header length");
        len = base(b, buf);
        buf[PB_NTO]++;
        pb_seal(buf, len);
        same_decision(buf, len, "tables not what the length says");
        len = base(b, buf);
        same_decision(buf, 12, "shorter than a header");
        same_decision(buf, 5, "single frame");
        same_decision(buf, 0, "empty");
        len = base(b, buf);
        buf[PB_MAGIC + 1] ^= 0x40;
        same_decision(buf, len, "magic");
        len = base(b, buf);
        pb_put_u16(buf, PB_VERSION, 2);
        pb_seal(buf, len);
        same_decision(buf, len, "version");
        const size_t flips[] = { PB_ID, PB_D + 1, PB_TABLES + 3, 0 };
        for (unsigned i = 0; i < 4; i++) {
            len = base(b, buf);
            const size_t at = flips[i] ? flips[i] : len - 5;   /* last byte under the CRC */
            buf[at] ^= 0x10;
            same_decision(buf, len, "a byte changed, CRC kept");
        }
        len = base(b, buf);
        buf[len - 1] ^= 0x01;
        same_decision(buf, len, "CRC field");
    }
    memset(buf, 0, sizeof buf);
    same_decision(buf, RC_PLAN_MAX_BYTES + 4, "longer than any container");
}

static void test_every_float_nan_inf_range_alike(void **state)
{
    (void)state;
    uint8_t buf[RC_PLAN_MAX_BYTES];
    const float bad[] = { NAN, INFINITY, -INFINITY, 1.0e6f, -1.0e6f };
    for (unsigned b = 0; b < 3; b++) {
        const size_t len = base(b, buf);
        for (size_t off = PB_D; off < len - 4; off += 4) {
            for (unsigned k = 0; k < sizeof bad / sizeof bad[0]; k++) {
                base(b, buf);
                pb_put_f32(buf, off, bad[k]);
                pb_seal(buf, len);
                same_decision(buf, len, "one float");   /* to_slope has no bound: 1e6 is accepted by both */
            }
        }
        /* each header float just beyond each bound, and the bound itself, as the decoder's float32 bounds */
        for (size_t off = PB_D; off < PB_TABLES; off += 4) {
            base(b, buf);
            const float x = pb_get_f32(buf, off);
            const float probe[] = { nextafterf(x, INFINITY) * 8.0f + 64.0f, -(fabsf(x) * 8.0f + 64.0f), 0.0f };
            for (unsigned k = 0; k < 3; k++) {
                base(b, buf);
                pb_put_f32(buf, off, probe[k]);
                pb_seal(buf, len);
                same_decision(buf, len, "header float probe");
            }
        }
    }
}

static void test_integer_fields_and_precedence_alike(void **state)
{
    (void)state;
    uint8_t buf[RC_PLAN_MAX_BYTES];
    for (unsigned b = 0; b < 3; b++) {
        size_t len = base(b, buf);
        pb_put_u32(buf, PB_ID, 0u);
        pb_seal(buf, len);
        same_decision(buf, len, "plan id 0");
        len = base(b, buf);
        buf[PB_FLAGS] |= 0x02;
        pb_seal(buf, len);
        same_decision(buf, len, "unknown flag");
        len = base(b, buf);
        buf[PB_RESERVED] = 1;
        pb_seal(buf, len);
        same_decision(buf, len, "reserved");
        len = base(b, buf);
        pb_put_f32(buf, PB_THETA10, pb_get_f32(buf, PB_THETA1_TO));
        pb_seal(buf, len);
        same_decision(buf, len, "theta10 not above theta1_to");
        /* precedence: NaN beats a range fault before it; a bad CRC beats both; the version beats the CRC */
        len = base(b, buf);
        pb_put_f32(buf, PB_D, 50.0f);
        pb_put_f32(buf, len - 8, NAN);
        pb_seal(buf, len);
        same_decision(buf, len, "range then NaN");
        buf[PB_TABLES] ^= 0x01;
        same_decision(buf, len, "range, NaN and CRC");
        pb_put_u16(buf, PB_VERSION, 9);
        same_decision(buf, len, "version first");
    }
    /* table sizes outside 2..64 with a length that matches them */
    size_t len = base(2, buf);   /* n_takeoff + n_flight = 4 */
    const uint8_t sizes[][2] = { { 1, 3 }, { 0, 4 }, { 3, 1 }, { 4, 0 } };
    for (unsigned i = 0; i < 4; i++) {
        base(2, buf);
        buf[PB_NTO] = sizes[i][0];
        buf[PB_NFL] = sizes[i][1];
        pb_seal(buf, len);
        same_decision(buf, len, "table size");
    }
    len = base(1, buf);          /* 64 + 64 */
    buf[PB_NTO] = 65;
    buf[PB_NFL] = 63;
    pb_seal(buf, len);
    same_decision(buf, len, "65 take-off samples");
}

/* The check itself at every budget: the same verdict as rc_plan_decode, never more than the budget per step. */
static void test_stepped_check_equals_decode_at_every_budget(void **state)
{
    (void)state;
    uint8_t buf[RC_PLAN_MAX_BYTES];
    const size_t budgets[] = { 0, 4, 5, 8, 12, 28, 100, 128, 256, RC_PLAN_MAX_BYTES };
    for (unsigned b = 0; b < 3; b++) {
        const size_t len = base(b, buf);
        for (size_t off = PB_ID; off < len; off += 4) {
            for (int kind = 0; kind < 3; kind++) {
                base(b, buf);
                if (kind == 0)
                    pb_put_f32(buf, off, NAN);
                else if (kind == 1)
                    pb_put_f32(buf, off, 40.0f);
                else
                    buf[off] ^= 0x80;
                if (kind < 2)
                    pb_seal(buf, len);
                rc_plan_t p;
                const rc_result_t want = rc_plan_decode(buf, len, &p);
                for (unsigned k = 1; k < sizeof budgets / sizeof budgets[0]; k++) {
                    rc_plan_check_t ck;
                    rc_plan_check_begin(&ck, buf, len);
                    assert_int_equal(rc_plan_check_step(&ck, buf, budgets[0]), ck.done);  /* 0: no progress */
                    unsigned steps = 0;
                    for (;;) {
                        const uint16_t was = ck.off;
                        const bool fin = rc_plan_check_step(&ck, buf, budgets[k]);
                        assert_true((size_t)(ck.off - was) <= budgets[k]);
                        if (fin)
                            break;
                        assert_true(++steps <= len);
                    }
                    assert_int_equal(ck.result, want);
                }
            }
        }
    }
}

/* A check overtaken by the flight pauses (the flight's ticks have no room for it) and goes on once the robot is
 * on a bar again: the plan is stored and answered then, exactly as the synchronous door stores it; a container
 * received in flight waits likewise. (A take-off on the way leaves the bar phases no time: the next plan arrives
 * during the take-off and the flight.) In the take-off itself the check runs. */
static void test_check_overtaken_by_flight(void **state)
{
    (void)state;
    uint8_t buf[RC_PLAN_MAX_BYTES];
    const size_t len = base(1, buf);
    fresh(&fw_can);
    fresh(&fw_sync);
    fw_sync.beh.phase = RC_PHASE_FLIGHT;
    assert_int_equal(rc_fw_load_plan(&fw_sync, buf, len, NULL, NULL), RC_ERR_PHASE);
    fw_sync.beh.phase = RC_PHASE_TAKEOFF;
    assert_int_equal(rc_fw_load_plan(&fw_sync, buf, len, NULL, NULL), RC_OK);
    fw_sync.beh.phase = RC_PHASE_HANG;
    hold_phase = true;
    /* overtaken mid-check: no answer while in flight, then the rest of the check after it */
    const rc_can_frame_t ff = first_frame(buf, len);
    tick(&ff, 1);
    send_cfs(buf, len, 6, 1);
    assert_true(fw_can.proto.checking);
    tick(NULL, 0);
    tick(NULL, 0);
    fw_can.beh.phase = RC_PHASE_FLIGHT;
    verdict_t v;
    for (int i = 0; i < 40; i++)
        tick(NULL, 0);
    assert_int_equal(answer(&v), 0);
    assert_true(fw_can.proto.checking);
    fw_can.beh.phase = RC_PHASE_SWING;
    unsigned k = 0;
    while (answer(&v) == 0 && k++ < 40)
        tick(NULL, 0);
    assert_int_equal(v.r, RC_OK);
    assert_false(fw_can.proto.checking);
    assert_memory_equal(&fw_can.plans, &fw_sync.plans, sizeof fw_sync.plans);
    /* received whole in flight: held unchecked until the catch */
    fresh(&fw_can);
    fw_can.beh.phase = RC_PHASE_FLIGHT;
    tick(&ff, 1);
    send_cfs(buf, len, 6, 1);
    for (int i = 0; i < 20; i++)
        tick(NULL, 0);
    assert_true(fw_can.proto.check_waits);
    assert_int_equal(answer(&v), 0);
    fw_can.beh.phase = RC_PHASE_CATCH;
    k = 0;
    while (answer(&v) == 0 && k++ < 40)
        tick(NULL, 0);
    assert_int_equal(v.r, RC_OK);
    assert_memory_equal(&fw_can.plans, &fw_sync.plans, sizeof fw_sync.plans);
    hold_phase = false;
}

/* Plan A armed; B, C, D downloaded one after another: A's slot is never written, each new plan takes the other. */
static void test_armed_slot_never_written(void **state)
{
    (void)state;
    uint8_t buf[RC_PLAN_MAX_BYTES];
    rc_plan_t p;
    fresh(&fw_can);
    hold_phase = true;   /* the test holds the robot hanging: an armed plan would start the pump */
    pb_default(&p, 100u, 40, 50);
    size_t len = pb_encode(&p, buf);
    unsigned after;
    assert_int_equal(can_load(buf, len, &after).r, RC_OK);
    assert_int_equal(rc_fw_arm(&fw_can, 100u), RC_OK);
    const int8_t a = fw_can.plans.armed;
    rc_plan_t keep = fw_can.plans.slot[a];
    for (uint32_t id = 101u; id <= 103u; id++) {
        pb_default(&p, id, 64, 64);
        len = pb_encode(&p, buf);
        const verdict_t v = can_load(buf, len, &after);
        assert_int_equal(v.r, RC_OK);
        assert_int_equal(v.id, id);
        assert_int_equal(fw_can.plans.armed, a);
        assert_memory_equal(&fw_can.plans.slot[a], &keep, sizeof keep);
        assert_int_equal(fw_can.plans.slot[1 - a].plan_id, id);
    }
    hold_phase = false;
}

/* A first frame while the previous container is under check: that one is answered ERR_BUSY and not stored, the new
 * download goes through. */
static void test_new_download_during_check(void **state)
{
    (void)state;
    uint8_t buf[RC_PLAN_MAX_BYTES], buf2[RC_PLAN_MAX_BYTES];
    rc_plan_t p;
    fresh(&fw_can);
    pb_default(&p, 11u, 64, 64);
    const size_t len = pb_encode(&p, buf);
    pb_default(&p, 12u, 30, 30);
    const size_t len2 = pb_encode(&p, buf2);
    rc_plan_store_t before = fw_can.plans;
    const rc_can_frame_t ff = first_frame(buf, len);
    tick(&ff, 1);
    send_cfs(buf, len, 6, 1);
    tick(NULL, 0);
    assert_true(fw_can.proto.checking);
    const rc_can_frame_t ff2 = first_frame(buf2, len2);
    tick(&ff2, 1);
    verdict_t v;
    assert_int_equal(answer(&v), 1);
    assert_int_equal(v.r, RC_ERR_BUSY);
    for (unsigned i = 0; i < nlog; i++)
        if (logf_[i].id == rc_can_id(RC_MSG_PLAN_REJECT, 0)) {
            assert_int_equal(sig(&logf_[i], RC_MSG_PLAN_REJECT, RC_PLAN_REJECT_PLAN_ID), 11);
            assert_int_equal(sig(&logf_[i], RC_MSG_PLAN_REJECT, RC_PLAN_REJECT_LENGTH), len);
        }
    assert_memory_equal(&fw_can.plans, &before, sizeof before);
    send_cfs(buf2, len2, 6, 1);
    while (!answer(&v))
        tick(NULL, 0);
    assert_int_equal(v.r, RC_OK);
    assert_int_equal(v.id, 12u);
    assert_null(rc_plan_store_find(&fw_can.plans, 11u));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_golden_vector_accepted_alike),
        cmocka_unit_test(test_length_magic_version_crc_alike),
        cmocka_unit_test(test_every_float_nan_inf_range_alike),
        cmocka_unit_test(test_integer_fields_and_precedence_alike),
        cmocka_unit_test(test_stepped_check_equals_decode_at_every_budget),
        cmocka_unit_test(test_check_overtaken_by_flight),
        cmocka_unit_test(test_armed_slot_never_written),
        cmocka_unit_test(test_new_download_during_check),
    };
    return cmocka_run_group_tests(tests, load_golden, NULL);
}

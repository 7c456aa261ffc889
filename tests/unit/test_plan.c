/* test_plan.c: the plan container decoder and the two-slot store (firmware/src/plan.c) against
 * docs/plan-container.md: every rejection with its reason, the accepted boundaries, the double buffering, and
 * the shared golden vector tests/golden/plan_v1.bin. Containers are built by tests/support/plan_builder.c. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <string.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <cmocka.h>
#include "ricochet/plan.h"
#include "ricochet/crc32.h"
#include "robot_params.h"
#include "plan_builder.h"

#define PI_D 3.14159265358979323846

static uint8_t buf[RC_PLAN_MAX_BYTES + 16];

static size_t make(uint32_t id, unsigned nt, unsigned nf)
{
    rc_plan_t p;
    pb_default(&p, id, nt, nf);
    return pb_encode(&p, buf);
}

static rc_result_t decode(size_t len)
{
    rc_plan_t out;
    return rc_plan_decode(buf, len, &out);
}

static void test_valid_plan_decodes_every_field(void **state)
{
    (void)state;
    rc_plan_t in, out;
    pb_default(&in, 0xA1B2C3D4u, 11, 23);
    const size_t len = pb_encode(&in, buf);
    memset(&out, 0x5A, sizeof out);
    assert_int_equal(rc_plan_decode(buf, len, &out), RC_OK);
    assert_int_equal(out.plan_id, 0xA1B2C3D4u);
    assert_int_equal(out.crc, rc_crc32(buf, len - 4));
    assert_int_equal(out.n_takeoff, 11);
    assert_int_equal(out.n_flight, 23);
    assert_int_equal(out.flags, RC_PLAN_FLAG_C1);
    const float *a = &in.d, *b = &out.d;  /* d .. H0 are 16 consecutive floats in rc_plan_t */
    for (int i = 0; i < 16; i++)
        assert_memory_equal(&a[i], &b[i], sizeof(float));
    assert_memory_equal(in.to_theta2, out.to_theta2, 11 * sizeof(float));
    assert_memory_equal(in.to_slope, out.to_slope, 11 * sizeof(float));
    assert_memory_equal(in.fl_theta2, out.fl_theta2, 23 * sizeof(float));
    assert_memory_equal(in.fl_dtheta2, out.fl_dtheta2, 23 * sizeof(float));
    for (int i = 11; i < (int)RC_PLAN_TABLE_MAX; i++)  /* unused table tails are zero, not stale */
        assert_true(out.to_theta2[i] == 0.0f && out.to_slope[i] == 0.0f);
    for (int i = 23; i < (int)RC_PLAN_TABLE_MAX; i++)
        assert_true(out.fl_theta2[i] == 0.0f && out.fl_dtheta2[i] == 0.0f);
}

static void test_table_sizes_at_their_limits_decode(void **state)
{
    (void)state;
    const unsigned sizes[][2] = {{2, 2}, {64, 64}, {2, 64}, {64, 2}};
    for (int i = 0; i < 4; i++) {
        const size_t len = make(7, sizes[i][0], sizes[i][1]);
        assert_int_equal(len, 80 + 8 * (sizes[i][0] + sizes[i][1]) + 4);
        assert_int_equal(decode(len), RC_OK);
    }
    assert_int_equal(RC_PLAN_MAX_BYTES, 80 + 8 * 128 + 4);
}

static void test_failed_decode_writes_nothing(void **state)
{
    (void)state;
    const size_t len = make(7, 8, 8);
    buf[20] ^= 1;  /* CRC now wrong */
    rc_plan_t out, before;
    memset(&out, 0x77, sizeof out);
    before = out;
    assert_int_equal(rc_plan_decode(buf, len, &out), RC_ERR_CRC);
    assert_memory_equal(&out, &before, sizeof out);
}

static void test_wrong_length(void **state)
{
    (void)state;
    size_t len = make(7, 8, 8);
    assert_int_equal(decode(len - 1), RC_ERR_LENGTH);  /* truncated */
    assert_int_equal(decode(len + 1), RC_ERR_LENGTH);  /* trailing byte */
    assert_int_equal(decode(0), RC_ERR_LENGTH);
    assert_int_equal(decode(15), RC_ERR_LENGTH);
    assert_int_equal(decode(RC_PLAN_MAX_BYTES + 1), RC_ERR_LENGTH);
    rc_plan_t out;
    assert_int_equal(rc_plan_decode(NULL, len, &out), RC_ERR_LENGTH);
    /* header length field disagreeing with the buffer, even with a good CRC */
    pb_put_u16(buf, PB_LENGTH, (uint16_t)(len + 8));
    pb_seal(buf, len);
    assert_int_equal(decode(len), RC_ERR_LENGTH);
    /* header and buffer agree, but the table sizes say otherwise */
    len = make(7, 8, 8);
    buf[PB_NTO] = 9;
    pb_seal(buf, len);
    assert_int_equal(decode(len), RC_ERR_LENGTH);
}

static void test_bad_magic(void **state)
{
    (void)state;
    const size_t len = make(7, 8, 8);
    pb_put_u32(buf, PB_MAGIC, 0x4C504353u);
    pb_seal(buf, len);
    assert_int_equal(decode(len), RC_ERR_MAGIC);
    pb_put_u32(buf, PB_MAGIC, 0x5243504Cu);  /* "RCPL" read big-endian */
    pb_seal(buf, len);
    assert_int_equal(decode(len), RC_ERR_MAGIC);
}

static void test_wrong_version(void **state)
{
    (void)state;
    const size_t len = make(7, 8, 8);
    const uint16_t bad[] = {0, 2, 0x0100, 0xFFFF};
    for (int i = 0; i < 4; i++) {
        pb_put_u16(buf, PB_VERSION, bad[i]);
        pb_seal(buf, len);
        assert_int_equal(decode(len), RC_ERR_VERSION);
    }
}

static void test_bad_crc(void **state)
{
    (void)state;
    const size_t len = make(7, 8, 8);
    /* any single flipped bit, in the body or in the CRC itself, is caught */
    for (size_t bit = 16 * 8; bit < 8 * len; bit += 13) {
        buf[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        assert_int_equal(decode(len), RC_ERR_CRC);
        buf[bit / 8] ^= (uint8_t)(1u << (bit % 8));
    }
    assert_int_equal(decode(len), RC_OK);
}

static void test_nan_and_inf_in_every_float(void **state)
{
    (void)state;
    const float bad[] = {NAN, -NAN, INFINITY, -INFINITY};
    const size_t len = make(7, 5, 6);
    for (size_t off = PB_D; off < len - 4; off += 4) {
        for (int j = 0; j < 4; j++) {
            make(7, 5, 6);
            pb_put_f32(buf, off, bad[j]);
            pb_seal(buf, len);
            assert_int_equal(decode(len), RC_ERR_NAN);
        }
    }
}

/* Each header float: its documented bounds are accepted, the next float beyond each is refused. */
typedef struct { size_t off; float lo, hi; int sides; } field_range_t;  /* sides: 1 lo, 2 hi, 3 both */

static void test_each_header_field_range(void **state)
{
    (void)state;
    const float pi = (float)PI_D, t2 = (float)RC_ROBOT_THETA2_MAX, r = (float)RC_ROBOT_RATE_MAX;
    const field_range_t f[] = {
        {PB_D, 0.5f, 10.0f, 3}, {PB_H, -2.0f, 2.0f, 3}, {PB_K, -2.0f, 2.0f, 3}, {PB_B, -1.0f, 1.0f, 3},
        {PB_E_PUMP, 0.0f, 200.0f, 3}, {PB_THETA20, -t2, t2, 3}, {PB_DTHETA10, -30.0f, 30.0f, 3},
        {PB_DTHETA20, -r, r, 3}, {PB_THETA1F, -2.0f * pi, 4.0f * pi, 3}, {PB_THETA2F, -t2, t2, 3},
        {PB_TF, 0.05f, 3.0f, 3}, {PB_V0, 0.0f, 20.0f, 3}, {PB_BETA0, -0.5f * pi, 0.5f * pi, 3},
        {PB_H0, -50.0f, 50.0f, 3},
        /* theta10 > theta1_to makes theta1_to's upper and theta10's lower bound unreachable: the other sides */
        {PB_THETA1_TO, -pi, pi, 1}, {PB_THETA10, -pi, pi, 2},
    };
    for (size_t i = 0; i < sizeof f / sizeof f[0]; i++) {
        const float probe[4] = {f[i].lo, f[i].hi, nextafterf(f[i].lo, -INFINITY), nextafterf(f[i].hi, INFINITY)};
        for (int j = 0; j < 4; j++) {
            if (!(f[i].sides & (1 << (j % 2))))
                continue;
            const size_t len = make(7, 8, 8);
            pb_put_f32(buf, f[i].off, probe[j]);
            pb_seal(buf, len);
            const rc_result_t want = j < 2 ? RC_OK : RC_ERR_RANGE;
            if (decode(len) != want)
                fail_msg("field at offset %zu = %.9g: got %d, want %d", f[i].off, (double)probe[j], decode(len),
                         want);
        }
    }
}

static void test_pi_bound_accepts_float32_pi(void **state)
{
    (void)state;
    /* The encoder writes float32(pi) (3.14159274 > pi); the decoder compares in float, so it passes. */
    const size_t len = make(7, 8, 8);
    pb_put_f32(buf, PB_THETA1_TO, -0.1f);
    pb_put_f32(buf, PB_THETA10, (float)PI_D);
    pb_seal(buf, len);
    assert_true((double)(float)PI_D > PI_D);
    assert_int_equal(decode(len), RC_OK);
}

static void test_release_must_follow_takeoff_start(void **state)
{
    (void)state;
    size_t len = make(7, 8, 8);
    pb_put_f32(buf, PB_THETA10, pb_get_f32(buf, PB_THETA1_TO));  /* equal: an empty take-off grid */
    pb_seal(buf, len);
    assert_int_equal(decode(len), RC_ERR_RANGE);
    len = make(7, 8, 8);
    pb_put_f32(buf, PB_THETA10, -1.0f);
    pb_put_f32(buf, PB_THETA1_TO, 1.0f);
    pb_seal(buf, len);
    assert_int_equal(decode(len), RC_ERR_RANGE);
}

static void test_plan_id_zero(void **state)
{
    (void)state;
    const size_t len = make(0, 8, 8);
    assert_int_equal(decode(len), RC_ERR_RANGE);
}

static void test_table_sizes_out_of_range(void **state)
{
    (void)state;
    /* consistent length and CRC, but a table of 0, 1 or 65 samples */
    const unsigned bad[][2] = {{1, 8}, {0, 8}, {8, 1}, {8, 0}, {65, 2}, {2, 65}};
    for (int i = 0; i < 6; i++) {
        rc_plan_t p;
        pb_default(&p, 7, 2, 2);
        p.n_takeoff = (uint8_t)bad[i][0];
        p.n_flight = (uint8_t)bad[i][1];
        const size_t len = pb_encode(&p, buf);
        assert_int_equal(decode(len), RC_ERR_RANGE);
    }
}

static void test_flags_and_reserved(void **state)
{
    (void)state;
    for (unsigned bit = 2; bit < 8; bit++) {   /* bits 0 (C1) and 1 (take-off on the way) are defined */
        const size_t len = make(7, 8, 8);
        buf[PB_FLAGS] = (uint8_t)(RC_PLAN_FLAG_C1 | (1u << bit));
        pb_seal(buf, len);
        assert_int_equal(decode(len), RC_ERR_RANGE);
    }
    size_t len = make(7, 8, 8);
    buf[PB_FLAGS] = (uint8_t)(RC_PLAN_FLAG_C1 | RC_PLAN_FLAG_ON_THE_WAY);
    pb_seal(buf, len);
    assert_int_equal(decode(len), RC_OK);
    buf[PB_FLAGS] = 0;  /* half-sine profile: valid */
    pb_seal(buf, len);
    assert_int_equal(decode(len), RC_OK);
    buf[PB_RESERVED] = 1;
    pb_seal(buf, len);
    assert_int_equal(decode(len), RC_ERR_RANGE);
}

static void test_table_values_out_of_range(void **state)
{
    (void)state;
    const unsigned nt = 6, nf = 9;
    const float t2 = (float)RC_ROBOT_THETA2_MAX, r = (float)RC_ROBOT_RATE_MAX;
    const size_t to_theta2 = PB_TABLES, to_slope = to_theta2 + 4 * nt, fl_theta2 = to_slope + 4 * nt,
                 fl_dtheta2 = fl_theta2 + 4 * nf;
    struct { size_t base; unsigned n; float lim; } tab[] = {
        {to_theta2, nt, t2}, {fl_theta2, nf, t2}, {fl_dtheta2, nf, r}};
    for (int k = 0; k < 3; k++) {
        for (unsigned i = 0; i < tab[k].n; i++) {
            for (int sgn = -1; sgn <= 1; sgn += 2) {
                const size_t len = make(7, nt, nf);
                const float lim = (float)sgn * tab[k].lim;
                pb_put_f32(buf, tab[k].base + 4 * i, lim);  /* the limit itself is allowed */
                pb_seal(buf, len);
                assert_int_equal(decode(len), RC_OK);
                pb_put_f32(buf, tab[k].base + 4 * i, nextafterf(lim, (float)sgn * INFINITY));
                pb_seal(buf, len);
                assert_int_equal(decode(len), RC_ERR_RANGE);
            }
        }
    }
    /* the take-off slope has no bound but finiteness */
    const size_t len = make(7, nt, nf);
    pb_put_f32(buf, to_slope + 4, 1e30f);
    pb_seal(buf, len);
    assert_int_equal(decode(len), RC_OK);
}

/* ---- the store ---- */

static size_t load(rc_plan_store_t *s, uint32_t id, rc_result_t want)
{
    const size_t len = make(id, 8, 8);
    uint32_t got_id = 0, got_crc = 0;
    assert_int_equal(rc_plan_store_load(s, buf, len, &got_id, &got_crc), want);
    if (want == RC_OK) {
        assert_int_equal(got_id, id);
        assert_int_equal(got_crc, rc_crc32(buf, len - 4));
    }
    return len;
}

static void test_store_starts_empty(void **state)
{
    (void)state;
    rc_plan_store_t s;
    memset(&s, 0xCC, sizeof s);
    rc_plan_store_init(&s);
    assert_null(rc_plan_store_armed(&s));
    assert_int_equal(rc_plan_store_arm(&s, 1), RC_ERR_NO_PLAN);  /* arm without a plan */
    assert_int_equal(rc_plan_store_arm(&s, 0), RC_ERR_NO_PLAN);
    assert_null(rc_plan_store_armed(&s));
}

static void test_store_arm_by_id(void **state)
{
    (void)state;
    rc_plan_store_t s;
    rc_plan_store_init(&s);
    load(&s, 11, RC_OK);
    load(&s, 22, RC_OK);
    assert_int_equal(rc_plan_store_arm(&s, 33), RC_ERR_NO_PLAN);  /* wrong id */
    assert_null(rc_plan_store_armed(&s));
    assert_int_equal(rc_plan_store_arm(&s, 11), RC_OK);
    assert_int_equal(rc_plan_store_armed(&s)->plan_id, 11);
    assert_int_equal(rc_plan_store_arm(&s, 33), RC_ERR_NO_PLAN);  /* a wrong id keeps the armed one */
    assert_int_equal(rc_plan_store_armed(&s)->plan_id, 11);
    assert_int_equal(rc_plan_store_arm(&s, 22), RC_OK);           /* re-arm another stored plan */
    assert_int_equal(rc_plan_store_armed(&s)->plan_id, 22);
    rc_plan_store_disarm(&s);
    assert_null(rc_plan_store_armed(&s));
    assert_int_equal(rc_plan_store_arm(&s, 11), RC_OK);           /* plans outlive a disarm */
}

static void test_store_never_overwrites_the_armed_plan(void **state)
{
    (void)state;
    rc_plan_store_t s;
    rc_plan_store_init(&s);
    load(&s, 11, RC_OK);
    assert_int_equal(rc_plan_store_arm(&s, 11), RC_OK);
    const rc_plan_t *armed = rc_plan_store_armed(&s);
    rc_plan_t snapshot = *armed;
    for (uint32_t id = 100; id < 110; id++) {  /* a stream of new plans while one is armed */
        load(&s, id, RC_OK);
        assert_ptr_equal(rc_plan_store_armed(&s), armed);
        assert_memory_equal(armed, &snapshot, sizeof snapshot);
    }
    assert_int_equal(rc_plan_store_arm(&s, 105), RC_ERR_NO_PLAN);  /* replaced in the free slot */
    assert_int_equal(rc_plan_store_arm(&s, 109), RC_OK);           /* the newest is there */
    assert_ptr_not_equal(rc_plan_store_armed(&s), armed);
    /* now 109 is armed; the next plan goes to the slot that held 11 */
    snapshot = *rc_plan_store_armed(&s);
    load(&s, 200, RC_OK);
    assert_memory_equal(rc_plan_store_armed(&s), &snapshot, sizeof snapshot);
    assert_int_equal(rc_plan_store_arm(&s, 11), RC_ERR_NO_PLAN);
}

static void test_store_keeps_the_two_newest_when_none_armed(void **state)
{
    (void)state;
    rc_plan_store_t s;
    rc_plan_store_init(&s);
    load(&s, 1, RC_OK);
    load(&s, 2, RC_OK);
    load(&s, 3, RC_OK);  /* replaces 1, the older */
    assert_int_equal(rc_plan_store_arm(&s, 1), RC_ERR_NO_PLAN);
    assert_int_equal(rc_plan_store_arm(&s, 2), RC_OK);
    assert_int_equal(rc_plan_store_arm(&s, 3), RC_OK);
}

static void test_store_same_id_twice_arms_the_newest(void **state)
{
    (void)state;
    rc_plan_store_t s;
    rc_plan_store_init(&s);
    rc_plan_t p;
    pb_default(&p, 5, 8, 8);
    size_t len = pb_encode(&p, buf);
    assert_int_equal(rc_plan_store_load(&s, buf, len, NULL, NULL), RC_OK);
    p.d = 3.0f;  /* a corrected plan re-sent under the same id */
    len = pb_encode(&p, buf);
    assert_int_equal(rc_plan_store_load(&s, buf, len, NULL, NULL), RC_OK);
    assert_int_equal(rc_plan_store_arm(&s, 5), RC_OK);
    assert_true(rc_plan_store_armed(&s)->d == 3.0f);
}

static void test_store_rejection_changes_nothing(void **state)
{
    (void)state;
    rc_plan_store_t s;
    rc_plan_store_init(&s);
    load(&s, 11, RC_OK);
    load(&s, 12, RC_OK);
    assert_int_equal(rc_plan_store_arm(&s, 12), RC_OK);
    rc_plan_store_t before;
    memcpy(&before, &s, sizeof s);
    const size_t len = make(13, 8, 8);
    struct { size_t off; uint8_t xor_; rc_result_t want; int reseal; } bad[] = {
        {PB_MAGIC, 0x01, RC_ERR_MAGIC, 1}, {PB_VERSION, 0x02, RC_ERR_VERSION, 1}, {PB_D + 1, 0x10, RC_ERR_CRC, 0},
        {PB_RESERVED, 0x01, RC_ERR_RANGE, 1}, {PB_ID, 13, RC_ERR_RANGE, 1} /* id 13 ^ 13 = 0 */,
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        make(13, 8, 8);
        buf[bad[i].off] ^= bad[i].xor_;
        if (bad[i].reseal) pb_seal(buf, len);
        uint32_t id = 0xDEAD, crc = 0xBEEF;
        assert_int_equal(rc_plan_store_load(&s, buf, len, &id, &crc), bad[i].want);
        assert_int_equal(id, 0xDEAD);  /* outputs untouched too */
        assert_int_equal(crc, 0xBEEF);
        assert_memory_equal(&s, &before, sizeof s);
    }
    make(13, 8, 8);
    pb_put_f32(buf, PB_H0, NAN);
    pb_seal(buf, len);
    assert_int_equal(rc_plan_store_load(&s, buf, len, NULL, NULL), RC_ERR_NAN);
    assert_memory_equal(&s, &before, sizeof s);
    assert_int_equal(rc_plan_store_load(&s, buf, len - 1, NULL, NULL), RC_ERR_LENGTH);
    assert_memory_equal(&s, &before, sizeof s);
}

/* ---- the shared golden vector (written by tools/ricochet/can/container.py) ---- */

static char golden_json[65536];

/* The number after "key": in plan_v1.json (a flat object written by the planner), or NAN if absent. */
static double json_num(const char *key)
{
    char pat[64];
    snprintf(pat, sizeof pat, "\"%s\":", key);
    const char *p = strstr(golden_json, pat);
    return p ? strtod(p + strlen(pat), NULL) : (double)NAN;
}

/* Element i of the array "key": [...]. */
static double json_elem(const char *key, unsigned i)
{
    char pat[64];
    snprintf(pat, sizeof pat, "\"%s\":", key);
    const char *p = strstr(golden_json, pat);
    if (!p || !(p = strchr(p, '[')))
        return (double)NAN;
    p++;
    for (unsigned k = 0; k < i; k++)
        if (!(p = strchr(p, ',')))
            return (double)NAN;
        else
            p++;
    return strtod(p, NULL);
}

static void test_golden_vector(void **state)
{
    (void)state;
    FILE *f = fopen("tests/golden/plan_v1.bin", "rb");
    assert_non_null(f);  /* written by `python -m ricochet.can.container --golden tests/golden` */
    static uint8_t g[RC_PLAN_MAX_BYTES + 1];
    const size_t len = fread(g, 1, sizeof g, f);
    fclose(f);
    rc_plan_t p;
    assert_int_equal(rc_plan_decode(g, len, &p), RC_OK);
    assert_int_equal(p.crc, rc_crc32(g, len - 4));
    /* every field as the planner's JSON lists it (float32 values, so equality is exact) */
    FILE *j = fopen("tests/golden/plan_v1.json", "rb");
    assert_non_null(j);
    const size_t jn = fread(golden_json, 1, sizeof golden_json - 1, j);
    fclose(j);
    golden_json[jn] = '\0';
    assert_true(jn > 0 && jn < sizeof golden_json - 1);
    assert_int_equal(json_num("length"), (double)len);
    assert_int_equal(json_num("plan_id"), (double)p.plan_id);
    assert_int_equal(json_num("n_takeoff"), (double)p.n_takeoff);
    assert_int_equal(json_num("n_flight"), (double)p.n_flight);
    assert_int_equal(json_num("flags"), (double)p.flags);
    assert_int_equal(json_num("crc"), (double)p.crc);
    const char *names[16] = {"d", "h", "k", "b", "e_pump", "theta1_to", "theta10", "theta20", "dtheta10",
                             "dtheta20", "theta1f", "theta2f", "tf", "v0", "beta0", "H0"};
    const float *head = &p.d;
    for (int i = 0; i < 16; i++)
        if ((float)json_num(names[i]) != head[i])
            fail_msg("golden %s: json %.9g, decoded %.9g", names[i], json_num(names[i]), (double)head[i]);
    struct { const char *name; const float *v; unsigned n; } tabs[4] = {
        {"to_theta2", p.to_theta2, p.n_takeoff}, {"to_slope", p.to_slope, p.n_takeoff},
        {"fl_theta2", p.fl_theta2, p.n_flight}, {"fl_dtheta2", p.fl_dtheta2, p.n_flight}};
    for (int t = 0; t < 4; t++)
        for (unsigned i = 0; i < tabs[t].n; i++)
            if ((float)json_elem(tabs[t].name, i) != tabs[t].v[i])
                fail_msg("golden %s[%u]: json %.9g, decoded %.9g", tabs[t].name, i, json_elem(tabs[t].name, i),
                         (double)tabs[t].v[i]);
    /* re-encoding the decoded plan with the independent C builder gives back the same bytes */
    static uint8_t again[RC_PLAN_MAX_BYTES];
    assert_int_equal(pb_encode(&p, again), len);
    assert_memory_equal(again, g, len);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_valid_plan_decodes_every_field),
        cmocka_unit_test(test_table_sizes_at_their_limits_decode),
        cmocka_unit_test(test_failed_decode_writes_nothing),
        cmocka_unit_test(test_wrong_length),
        cmocka_unit_test(test_bad_magic),
        cmocka_unit_test(test_wrong_version),
        cmocka_unit_test(test_bad_crc),
        cmocka_unit_test(test_nan_and_inf_in_every_float),
        cmocka_unit_test(test_each_header_field_range),
        cmocka_unit_test(test_pi_bound_accepts_float32_pi),
        cmocka_unit_test(test_release_must_follow_takeoff_start),
        cmocka_unit_test(test_plan_id_zero),
        cmocka_unit_test(test_table_sizes_out_of_range),
        cmocka_unit_test(test_flags_and_reserved),
        cmocka_unit_test(test_table_values_out_of_range),
        cmocka_unit_test(test_store_starts_empty),
        cmocka_unit_test(test_store_arm_by_id),
        cmocka_unit_test(test_store_never_overwrites_the_armed_plan),
        cmocka_unit_test(test_store_keeps_the_two_newest_when_none_armed),
        cmocka_unit_test(test_store_same_id_twice_arms_the_newest),
        cmocka_unit_test(test_store_rejection_changes_nothing),
        cmocka_unit_test(test_golden_vector),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

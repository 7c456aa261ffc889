/* test_firmware.c: the firmware API (firmware/src/firmware.c): configuration checks, the plan store door with
 * the phase machine's say, arming, abort, and the tick's own guarantees (actuator limit, CAN bounds). */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <string.h>
#include <math.h>
#include <cmocka.h>
#include "ricochet/firmware.h"
#include "robot_params.h"
#include "plan_builder.h"
#include "ricochet/crc32.h"
#include "acrobot_sim.h"
#include <stdio.h>

static rc_fw_t fw;
static uint8_t buf[RC_PLAN_MAX_BYTES];

static size_t make(uint32_t id)
{
    rc_plan_t p;
    pb_default(&p, id, 16, 24);
    return pb_encode(&p, buf);
}

static void init_default(void)
{
    rc_config_t c;
    rc_config_default(&c);
    assert_int_equal(rc_fw_init(&fw, &c), RC_OK);
}

/* Hanging still under the bar, gripper a closed on it. */
static void hanging_inputs(rc_inputs_t *in, float t)
{
    memset(in, 0, sizeof *in);
    in->t = t;
    in->grip_closed[RC_GRIP_A] = in->grip_on_bar[RC_GRIP_A] = true;
    in->sensors_ok = true;
}

static void test_default_config_is_accepted(void **state)
{
    (void)state;
    rc_config_t c;
    rc_config_default(&c);
    assert_true(c.period == 1e-3f);  /* 1 kHz */
    assert_true(c.catch_tol > 0.0f && c.sat_time_max > 0.0f);
    assert_int_equal(rc_fw_init(&fw, &c), RC_OK);
    assert_int_equal(rc_fw_phase(&fw), RC_PHASE_HANG);
    assert_int_equal(rc_fw_fault(&fw), RC_FAULT_NONE);
    assert_true(fw.cfg.period == c.period && fw.cfg.can_node == c.can_node);
}

typedef struct { size_t off; float bad; rc_result_t want; } cfg_case_t;

static void test_bad_config_is_rejected_and_changes_nothing(void **state)
{
    (void)state;
    const cfg_case_t cases[] = {
        {offsetof(rc_config_t, period), NAN, RC_ERR_NAN},
        {offsetof(rc_config_t, period), INFINITY, RC_ERR_NAN},
        {offsetof(rc_config_t, period), 0.0f, RC_ERR_RANGE},
        {offsetof(rc_config_t, period), -1e-3f, RC_ERR_RANGE},
        {offsetof(rc_config_t, period), 9.9e-5f, RC_ERR_RANGE},
        {offsetof(rc_config_t, period), 0.0101f, RC_ERR_RANGE},
        {offsetof(rc_config_t, catch_tol), NAN, RC_ERR_NAN},
        {offsetof(rc_config_t, catch_tol), 0.0f, RC_ERR_RANGE},
        {offsetof(rc_config_t, catch_tol), -0.01f, RC_ERR_RANGE},
        {offsetof(rc_config_t, catch_tol), 0.21f, RC_ERR_RANGE},
        {offsetof(rc_config_t, sat_time_max), -INFINITY, RC_ERR_NAN},
        {offsetof(rc_config_t, sat_time_max), 0.0f, RC_ERR_RANGE},
        {offsetof(rc_config_t, sat_time_max), 5.01f, RC_ERR_RANGE},
    };
    init_default();
    /* a running firmware with a plan armed: a bad re-init must leave all of it in force */
    size_t len = make(42);
    assert_int_equal(rc_fw_load_plan(&fw, buf, len, NULL, NULL), RC_OK);
    assert_int_equal(rc_fw_arm(&fw, 42), RC_OK);
    static rc_fw_t before;
    memcpy(&before, &fw, sizeof fw);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        rc_config_t c;
        rc_config_default(&c);
        memcpy((char *)&c + cases[i].off, &cases[i].bad, sizeof(float));
        assert_int_equal(rc_fw_init(&fw, &c), cases[i].want);
        assert_memory_equal(&fw, &before, sizeof fw);
    }
    rc_config_t c;
    rc_config_default(&c);
    c.can_node = 16;
    assert_int_equal(rc_fw_init(&fw, &c), RC_ERR_RANGE);
    assert_memory_equal(&fw, &before, sizeof fw);
    assert_int_equal(rc_fw_init(&fw, NULL), RC_ERR_RANGE);
    assert_memory_equal(&fw, &before, sizeof fw);
}

static void test_config_bounds_are_accepted(void **state)
{
    (void)state;
    const float periods[] = {1e-4f, 1e-2f}, tols[] = {1e-3f, 0.2f}, sats[] = {1e-3f, 5.0f};
    for (int i = 0; i < 2; i++) {
        rc_config_t c;
        rc_config_default(&c);
        c.period = periods[i];
        c.catch_tol = tols[i];
        c.sat_time_max = sats[i];
        c.can_node = i ? 15u : 0u;
        assert_int_equal(rc_fw_init(&fw, &c), RC_OK);
        assert_int_equal(fw.cfg.can_node, c.can_node);
    }
}

static void test_arm_without_a_plan(void **state)
{
    (void)state;
    init_default();
    assert_int_equal(rc_fw_arm(&fw, 1), RC_ERR_NO_PLAN);
    assert_int_equal(rc_fw_arm(&fw, 0), RC_ERR_NO_PLAN);
}

static void test_load_then_arm_by_id(void **state)
{
    (void)state;
    init_default();
    uint32_t id = 0, crc = 0;
    const size_t len = make(42);
    assert_int_equal(rc_fw_load_plan(&fw, buf, len, &id, &crc), RC_OK);
    assert_int_equal(id, 42);
    assert_int_equal(crc, rc_crc32(buf, len - 4));
    assert_int_equal(rc_fw_arm(&fw, 43), RC_ERR_NO_PLAN);  /* wrong id */
    assert_int_equal(fw.tel.armed_plan_id, 0);
    assert_int_equal(rc_fw_arm(&fw, 42), RC_OK);
    rc_inputs_t in;
    rc_outputs_t out;
    hanging_inputs(&in, 0.0f);
    rc_fw_step(&fw, &in, &out);
    assert_int_equal(fw.tel.armed_plan_id, 42);
}

static void test_corrupt_plan_over_the_api_keeps_the_armed_one(void **state)
{
    (void)state;
    init_default();
    size_t len = make(42);
    assert_int_equal(rc_fw_load_plan(&fw, buf, len, NULL, NULL), RC_OK);
    assert_int_equal(rc_fw_arm(&fw, 42), RC_OK);
    static rc_plan_store_t before;
    memcpy(&before, &fw.plans, sizeof before);
    len = make(43);
    buf[100] ^= 0x40;
    assert_int_equal(rc_fw_load_plan(&fw, buf, len, NULL, NULL), RC_ERR_CRC);
    assert_memory_equal(&fw.plans, &before, sizeof before);
}

static void test_arm_refuses_a_plan_the_behaviour_cannot_fly(void **state)
{
    (void)state;
    init_default();
    rc_plan_t p;
    pb_default(&p, 42, 16, 24);
    p.e_pump = 199.0f;  /* inside the container's 0..200 J, but beyond going over the bar for this robot */
    const size_t len = pb_encode(&p, buf);
    assert_int_equal(rc_fw_load_plan(&fw, buf, len, NULL, NULL), RC_OK);
    assert_false(rc_phase_plan_ok(&fw.beh, rc_plan_store_find(&fw.plans, 42)));
    assert_int_equal(rc_fw_arm(&fw, 42), RC_ERR_RANGE);
    assert_null(rc_plan_store_armed(&fw.plans));
}

/* The real path: the planner's 2.6 m leap (the plan inside the PIL recording, tests/pil/leap_inputs.bin, made by
 * `ricochet takeoff`) flown closed loop on the reduced-model plant. In take-off and in flight an arm is refused
 * with RC_ERR_PHASE; the other stored plan is queued for the next bar (rc_fw_arm_next) on the take-off's first
 * tick, and from then every load is refused (its slot is the queued plan's) with the store byte for byte the same;
 * the catch disarms the leap's plan and arms the queued one on its tick. */
static void test_in_the_air_plans_wait_and_the_catch_arms_the_queued_one(void **state)
{
    (void)state;
    static uint8_t rec[24 + RC_PLAN_MAX_BYTES];
    FILE *f = fopen("tests/pil/leap_inputs.bin", "rb");
    assert_non_null(f);
    const size_t got = fread(rec, 1, sizeof rec, f);
    fclose(f);
    assert_true(got >= 24);
    const size_t plan_len = (size_t)rec[12] | (size_t)rec[13] << 8;
    rc_plan_t leap;
    assert_int_equal(rc_plan_decode(rec + 24, plan_len, &leap), RC_OK);

    init_default();
    assert_int_equal(rc_fw_load_plan(&fw, rec + 24, plan_len, NULL, NULL), RC_OK);
    const size_t other_len = make(99);  /* a second plan in the other slot */
    assert_int_equal(rc_fw_load_plan(&fw, buf, other_len, NULL, NULL), RC_OK);
    assert_int_equal(rc_fw_arm(&fw, leap.plan_id), RC_OK);

    static acrobot_sim_t sim;
    sim_init(&sim);
    sim_add_bar(&sim, (double)leap.d, (double)leap.h);
    static rc_plan_store_t before;
    rc_inputs_t in;
    rc_outputs_t out;
    memset(&in, 0, sizeof in);
    int refused[8] = {0};
    bool caught_and_disarmed = false, queued = false;
    assert_int_equal(rc_fw_arm_next(&fw, 99), RC_ERR_PHASE);   /* hanging: nothing to queue behind */
    for (long k = 0; k < 30000 && !caught_and_disarmed; k++) {
        sim_sensors(&sim, &in);
        in.t = 1e-3f * (float)k;
        in.n_rx = 0;
        rc_fw_step(&fw, &in, &out);
        assert_true(fabsf(out.tau) <= (float)RC_ROBOT_TAU_MAX);
        const rc_phase_t ph = rc_fw_phase(&fw);
        assert_int_not_equal(ph, RC_PHASE_FAULT);
        if (ph == RC_PHASE_TAKEOFF && !queued) {
            assert_int_equal(rc_fw_arm_next(&fw, leap.plan_id), RC_ERR_PHASE);   /* (the leap's own) */
            assert_int_equal(rc_fw_arm_next(&fw, 98), RC_ERR_NO_PLAN);
            assert_int_equal(rc_fw_arm_next(&fw, 99), RC_OK);
            queued = true;
        }
        if (ph == RC_PHASE_TAKEOFF || ph == RC_PHASE_FLIGHT) {
            memcpy(&before, &fw.plans, sizeof before);
            const size_t len = make(100);
            assert_int_equal(rc_fw_load_plan(&fw, buf, len, NULL, NULL), RC_ERR_PHASE);
            assert_int_equal(rc_fw_arm(&fw, 99), RC_ERR_PHASE);
            assert_int_equal(rc_fw_arm(&fw, leap.plan_id), RC_ERR_PHASE);
            assert_memory_equal(&fw.plans, &before, sizeof before);
            assert_int_equal(fw.tel.armed_plan_id, leap.plan_id);
            refused[ph]++;
        }
        if (sim.catches == 1 && ph != RC_PHASE_FLIGHT && ph != RC_PHASE_CATCH) {
            /* RC_EV_LEAP_DONE disarmed the leap's plan, RC_EV_CAUGHT armed the queued one, on the catch's tick */
            assert_non_null(rc_plan_store_armed(&fw.plans));
            assert_int_equal(rc_plan_store_armed(&fw.plans)->plan_id, 99u);
            assert_int_equal(fw.tel.armed_plan_id, 99u);
            assert_int_equal(fw.next_id, 0u);
            caught_and_disarmed = true;
        }
        sim_step(&sim, &out, 1e-3, 4);
    }
    print_message("refused in take-off on %d ticks, in flight on %d ticks\n", refused[RC_PHASE_TAKEOFF],
                  refused[RC_PHASE_FLIGHT]);
    assert_true(refused[RC_PHASE_TAKEOFF] > 100 && refused[RC_PHASE_FLIGHT] > 100);
    assert_true(caught_and_disarmed);
    /* on the new bar new plans load again (into the slot of the leap flown) */
    const size_t len = make(101);
    assert_int_equal(rc_fw_load_plan(&fw, buf, len, NULL, NULL), RC_OK);
    assert_int_equal(rc_plan_store_armed(&fw.plans)->plan_id, 99u);
}

static void test_abort_disarms(void **state)
{
    (void)state;
    init_default();
    const size_t len = make(42);
    assert_int_equal(rc_fw_load_plan(&fw, buf, len, NULL, NULL), RC_OK);
    assert_int_equal(rc_fw_arm(&fw, 42), RC_OK);
    assert_int_equal(rc_fw_abort(&fw), RC_OK);
    assert_null(rc_plan_store_armed(&fw.plans));
    assert_int_equal(fw.tel.armed_plan_id, 0);
    assert_int_equal(rc_fw_arm(&fw, 42), RC_OK);  /* the plan is still stored */
}

static void test_step_bounds(void **state)
{
    (void)state;
    init_default();
    rc_inputs_t in;
    rc_outputs_t out;
    hanging_inputs(&in, 0.0f);
    in.n_rx = 255;  /* a port bug: more frames claimed than the array holds; only RC_CAN_RX_MAX are read */
    for (int i = 0; i < RC_CAN_RX_MAX; i++) {
        in.rx[i].id = 0x7FF;
        in.rx[i].dlc = 8;
    }
    memset(&out, 0xA5, sizeof out);
    for (int k = 0; k < 100; k++) {
        in.t = 1e-3f * (float)k;
        rc_fw_step(&fw, &in, &out);
        assert_true(isfinite(out.tau));
        assert_true(fabsf(out.tau) <= (float)RC_ROBOT_TAU_MAX);
        assert_true(out.n_tx <= RC_CAN_TX_MAX);
        assert_true(out.grip_close[RC_GRIP_A]);  /* never lets go of the bar without a plan */
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_default_config_is_accepted),
        cmocka_unit_test(test_bad_config_is_rejected_and_changes_nothing),
        cmocka_unit_test(test_config_bounds_are_accepted),
        cmocka_unit_test(test_arm_without_a_plan),
        cmocka_unit_test(test_load_then_arm_by_id),
        cmocka_unit_test(test_corrupt_plan_over_the_api_keeps_the_armed_one),
        cmocka_unit_test(test_arm_refuses_a_plan_the_behaviour_cannot_fly),
        cmocka_unit_test(test_in_the_air_plans_wait_and_the_catch_arms_the_queued_one),
        cmocka_unit_test(test_abort_disarms),
        cmocka_unit_test(test_step_bounds),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

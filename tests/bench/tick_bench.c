/* tick_bench.c: instructions per firmware tick, per phase, under valgrind --tool=callgrind. The host library
 * flies the reduced-model plant (tests/support/acrobot_sim.c) through a leap; around sampled ticks the counters
 * are zeroed just before rc_fw_step and dumped just after, so each dump holds one tick of firmware only.
 *   valgrind --tool=callgrind --combine-dumps=yes --callgrind-out-file=OUT tick_bench LOG [PLAN.bin] [SECONDS]
 * The robot first hangs HANG_FIRST s with the plan stored but not armed; after its catch the same plan is loaded
 * and armed again for a second leap, from gripper b (robot.json's robot is symmetric, so its swapped model flies
 * the same plan): that take-off carries the accelerometer's fit of the free end. To reach the fault phase too, the IMU is reported bad for 10 ticks 1.5 s before the end, and the firmware is
 * aborted back to a safe phase 0.75 s before the end (so hanging after a fault is measured as well). With PLAN2.bin
 * (a take-off on the way planned from the first leap's catch: `ricochet takeoff --after PLAN.bin`) the second leap
 * flies that instead, armed on the first SWING tick, so its ticks (the pass at 4 steps a tick, the steering) count. 
 * LOG gets one line per dump, in dump order: "tick phase_before phase_after". Without valgrind the client
 * requests do nothing and the run just reports the phases visited. */
#include <stdio.h>
#include <stdlib.h>
#include <valgrind/callgrind.h>
#include "ricochet/firmware.h"
#include "acrobot_sim.h"
#include "plan_builder.h"

#define DENSE_AFTER_CHANGE 50  /* every tick this long after a phase change is sampled, every tick of the short */
#define SPARSE_EVERY 11        /* phases (take-off, flight, catch, fault), every 11th tick otherwise (11: prime to
                                * the CAN streams' 10- and 100-tick periods, so all their phases are sampled), and
                                * every 100th tick, where both streams go out at once: the worst case */
#define HANG_FIRST 1.0         /* s hanging with no plan armed before the plan is armed */

static rc_fw_t fw;
static uint8_t plan[RC_PLAN_MAX_BYTES + 4];

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: %s LOG [PLAN.bin] [SECONDS] [PLAN2.bin]\n", argv[0]);
        return 2;
    }
    const double seconds = argc > 3 ? atof(argv[3]) : 20.0;
    size_t plan_len = 0;
    FILE *pf = argc > 2 ? fopen(argv[2], "rb") : NULL;
    if (pf) {
        plan_len = fread(plan, 1, sizeof plan, pf);
        fclose(pf);
    }
    static uint8_t plan2[RC_PLAN_MAX_BYTES + 4];
    size_t plan2_len = 0;
    FILE *pf2 = argc > 4 ? fopen(argv[4], "rb") : NULL;
    if (pf2) {
        plan2_len = fread(plan2, 1, sizeof plan2, pf2);
        fclose(pf2);
    }
    rc_plan_t p;
    if (plan_len == 0) {
        pb_default(&p, 1u, 16, 32);
        plan_len = pb_encode(&p, plan);
    }
    rc_config_t cfg;
    rc_config_default(&cfg);
    if (rc_plan_decode(plan, plan_len, &p) != RC_OK || rc_fw_init(&fw, &cfg) != RC_OK ||
        rc_fw_load_plan(&fw, plan, plan_len, NULL, NULL) != RC_OK) {
        fprintf(stderr, "tick_bench: plan refused\n");
        return 1;
    }
    acrobot_sim_t sim;
    sim_init(&sim);
    sim_add_bar(&sim, (double)p.d, (double)p.h);
    sim_add_bar(&sim, 2.0 * (double)p.d, 2.0 * (double)p.h);
    int rearmed = 0;
    FILE *log = fopen(argv[1], "w");
    if (!log) {
        perror(argv[1]);
        return 1;
    }
    const long n = (long)(seconds / (double)cfg.period + 0.5);
    long since_change = 0;
    unsigned seen = 0;
    rc_inputs_t in = {0};
    rc_outputs_t out;
    for (long k = 0; k < n; k++) {
        sim_sensors(&sim, &in);
        in.t = (float)k * cfg.period;
        in.n_rx = 0;
        const long fault_at = n - (long)(1.5 / (double)cfg.period), abort_at = n - (long)(0.75 / (double)cfg.period);
        if (k >= fault_at && k < fault_at + 10)
            in.sensors_ok = false;
        if (k == abort_at)
            (void)rc_fw_abort(&fw);
        if (k == (long)(HANG_FIRST / (double)cfg.period) && rc_fw_arm(&fw, p.plan_id) != RC_OK) {
            fprintf(stderr, "tick_bench: arming refused\n");
            return 1;
        }
        if (!rearmed && sim.catches == 1 && rc_fw_phase(&fw) == RC_PHASE_SWING) {
            /* the second leap, from bar 1 with gripper b */
            uint32_t id2 = p.plan_id;
            const uint8_t *b2 = plan2_len ? plan2 : plan;
            if (rc_fw_load_plan(&fw, b2, plan2_len ? plan2_len : plan_len, &id2, NULL) != RC_OK
                || rc_fw_arm(&fw, id2) != RC_OK) {
                fprintf(stderr, "tick_bench: the second leap's plan refused\n");
                return 1;
            }
            rearmed = 1;
        }
        const int before = rc_fw_phase(&fw);
        const int dense = before == RC_PHASE_TAKEOFF || before == RC_PHASE_FLIGHT || before == RC_PHASE_CATCH ||
                          before == RC_PHASE_FAULT;
        const int sample = dense || since_change < DENSE_AFTER_CHANGE || k % SPARSE_EVERY == 0 || k % 100 == 0;
        if (sample)
            CALLGRIND_ZERO_STATS;
        rc_fw_step(&fw, &in, &out);
        if (sample) {
            CALLGRIND_DUMP_STATS;
            fprintf(log, "%ld %d %d\n", k, before, (int)rc_fw_phase(&fw));
        }
        const int after = rc_fw_phase(&fw);
        since_change = after != before ? 0 : since_change + 1;
        seen |= 1u << after;
        sim_step(&sim, &out, (double)cfg.period, 4);
    }
    fclose(log);
    printf("tick_bench: %ld ticks, phases visited (bit = rc_phase_t) 0x%02x, catches %d\n", n, seen, sim.catches);
    return 0;
}

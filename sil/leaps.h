/* leaps.h: per-leap bookkeeping from what the plant and the firmware report each tick (arm, release, catch, the
 * settled swing after it), and the JSON summary (fields in docs/sil.md). A miss is recorded as a miss. */
#ifndef RICOCHET_SIL_LEAPS_H
#define RICOCHET_SIL_LEAPS_H

#include <stdbool.h>
#include <stdint.h>
#include "plant.h"

typedef struct {
    int index, from_bar, to_bar, grip;   /* grip: the gripper holding at take-off */
    uint32_t plan_id;
    double plan_d, plan_h;
    double t_arm, t_release, t_catch, t_end, t_fault;
    bool released, caught, ended;
    int caught_bar;
    double miss_m, catch_speed, closest_m;
    double peak_torque, peak_rate;
    float release_err[4], correction;
    /* the firmware's flight belief against the plant, at the last flight tick: the CoM (relative to the take-off
     * bar) and its velocity, belief minus truth, and the CoM scale the flight fit used */
    bool have_launch;
    double launch_com_err[2], launch_vel_err[2], com_scale;
    double rot_err[3];
    /* the take-off's start energy: the plan's e_pump and the firmware's target for the robot it flies (J) */
    bool have_start;
    double e_plan, e_start;
    double pred_miss, pred_T;   /* the flight's predicted miss (m) and catch time (s after release) */   /* the flight's rotation: b' = c5/c2, g' = c4/c2, h = H/(c1 c2), belief / plant - 1 */
    int phase_end, fault_end;
    double settle_s, e_catch, e_settle_max;   /* peak energy in the first / the last second after the catch */
    bool held, stable, have_e_catch;
    char outcome[128];
} sil_leap_t;

typedef struct {
    sil_leap_t leap[SIL_BARS_MAX];
    int n;
    double settle;   /* s of swing after the catch that the stability check covers */
} sil_leaps_t;

/* What one tick shows: the plant (after its step), the firmware's phase and telemetry. */
typedef struct {
    double t;
    const sil_plant_t *plant;
    const sil_meas_t *m;
    int phase, fault;
    const float *release_err;   /* 4 */
    float correction;
    bool released;              /* the holding gripper let go this tick */
    bool caught;                /* the plant's catch event of this tick */
    int catch_grip, catch_bar;
    double catch_dist, catch_speed;
    double energy_rest;         /* energy above hanging at rest on the bar held */
    const float *flight_belief; /* in flight: the firmware's CoM (x, y) and velocity relative to the take-off bar
                                 * at this tick, its CoM scale, and its rotation's b', g', H against the plant's, relative,
                                 * its predicted miss and catch time (10); NULL otherwise */
} sil_tick_t;

void sil_leaps_init(sil_leaps_t *L, double settle);
/* A plan was armed: a new leap from bar `from_bar` (the previous one, if still open, ends here). */
void sil_leaps_begin(sil_leaps_t *L, const sil_tick_t *k, uint32_t plan_id, double d, double h, int from_bar,
                     int to_bar, int grip);
void sil_leaps_update(sil_leaps_t *L, const sil_tick_t *k);
sil_leap_t *sil_leaps_current(sil_leaps_t *L);   /* NULL before the first */
int sil_leaps_caught(const sil_leaps_t *L);

const char *sil_phase_name(int phase);
const char *sil_fault_name(int fault);

#endif

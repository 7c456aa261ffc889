/* leaps.c: leap bookkeeping (leaps.h). */
#include "leaps.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define FAULT_GRACE_S 0.5     /* a fault after release ends the leap as a miss this long after it shows */
#define FLIGHT_MAX_S 5.0      /* released and nothing caught for this long: a miss */
#define FALL_DEPTH_M 5.0      /* CoM this far below the lowest bar: falling */
/* Settled: over the last second of the settle window the swing's energy (above rest on the new bar) peaks no higher
 * than 5 % (+0.2 J) over its peak in the first second after the impact: the swing is not growing. (The landing
 * control may add energy for a moment right after the impact; what matters is that it does not keep growing.) */
#define STABLE_GROWTH 1.05
#define STABLE_SLACK_J 0.2
#define STABLE_WINDOW_S 1.0

static const char *PHASES[] = { "HANG", "PUMP", "TAKEOFF", "FLIGHT", "CATCH", "SWING", "FAULT" };
static const char *FAULTS[] = { "NONE", "MISSED_CATCH", "NO_PLAN", "SENSOR", "SATURATION", "OVERRUN" };

const char *sil_phase_name(int phase) { return phase >= 0 && phase < 7 ? PHASES[phase] : "UNKNOWN"; }
const char *sil_fault_name(int fault) { return fault >= 0 && fault < 6 ? FAULTS[fault] : "UNKNOWN"; }

void sil_leaps_init(sil_leaps_t *L, double settle)
{
    memset(L, 0, sizeof *L);
    L->settle = settle;
}

sil_leap_t *sil_leaps_current(sil_leaps_t *L) { return L->n > 0 ? &L->leap[L->n - 1] : NULL; }

int sil_leaps_caught(const sil_leaps_t *L)
{
    int c = 0;
    for (int i = 0; i < L->n; i++) c += L->leap[i].caught;
    return c;
}

/* full: the settle window was watched to its end (else the next leap's arming cut it short, and only the hold and
 * the absence of a fault can be judged). */
static void finish(sil_leap_t *lp, const sil_tick_t *k, const char *why, bool full)
{
    if (lp->ended) return;
    lp->ended = true;
    lp->t_end = k->t;
    lp->phase_end = k->phase;
    lp->fault_end = k->fault;
    memcpy(lp->release_err, k->release_err, sizeof lp->release_err);
    lp->correction = k->correction;
    if (lp->caught) {
        lp->settle_s = k->t - lp->t_catch;
        lp->stable = lp->held && k->phase != 6 && lp->have_e_catch
                     && (!full || lp->e_settle_max <= STABLE_GROWTH * lp->e_catch + STABLE_SLACK_J);
    }
    if (!lp->caught && lp->released) lp->miss_m = lp->closest_m;
    snprintf(lp->outcome, sizeof lp->outcome, "%s", why);
}

void sil_leaps_begin(sil_leaps_t *L, const sil_tick_t *k, uint32_t plan_id, double d, double h, int from_bar,
                     int to_bar, int grip)
{
    sil_leap_t *prev = sil_leaps_current(L);
    /* a plan armed in place of one never released from the same bar (a take-off on the way the firmware gave back
     * unflown, then the leap's take-off from a back extreme): the same leap, flown with the new plan */
    if (prev && !prev->ended && !prev->released && prev->from_bar == from_bar) L->n--;
    else if (prev && !prev->ended) finish(prev, k, prev->caught ? "caught (next leap armed)" : "superseded", false);
    if (L->n >= SIL_BARS_MAX) return;
    sil_leap_t *lp = &L->leap[L->n++];
    memset(lp, 0, sizeof *lp);
    lp->index = L->n - 1;
    lp->from_bar = from_bar;
    lp->to_bar = to_bar;
    lp->grip = grip;
    lp->plan_id = plan_id;
    lp->plan_d = d;
    lp->plan_h = h;
    lp->t_arm = k->t;
    lp->caught_bar = -1;
    lp->closest_m = INFINITY;
    lp->miss_m = NAN;
    lp->catch_speed = NAN;
    lp->t_release = lp->t_catch = lp->t_fault = NAN;
}

void sil_leaps_update(sil_leaps_t *L, const sil_tick_t *k)
{
    sil_leap_t *lp = sil_leaps_current(L);
    if (!lp || lp->ended) return;
    const sil_plant_t *p = k->plant;
    if (fabs(p->tau_applied) > lp->peak_torque) lp->peak_torque = fabs(p->tau_applied);
    if (fabs(k->m->dq) > lp->peak_rate) lp->peak_rate = fabs(k->m->dq);

    if (!lp->released) {
        if (k->released) {
            lp->released = true;
            lp->t_release = k->t;
        } else if (k->phase == 6) {
            char why[96];
            snprintf(why, sizeof why, "fault before take-off (%s), still hanging", sil_fault_name(k->fault));
            finish(lp, k, why, true);
            return;
        }
    }
    if (lp->released && !lp->caught) {
        int free_grip = 1 - lp->grip;
        if (k->flight_belief && lp->from_bar >= 0) {
            const float *fb = k->flight_belief;
            sil_vec2_t a = p->bar[lp->from_bar];
            lp->launch_com_err[0] = fb[0] - (k->m->com.x - a.x);
            lp->launch_com_err[1] = fb[1] - (k->m->com.y - a.y);
            lp->launch_vel_err[0] = fb[2] - k->m->vcom.x;
            lp->launch_vel_err[1] = fb[3] - k->m->vcom.y;
            lp->com_scale = fb[4];
            for (int i = 0; i < 3; i++) lp->rot_err[i] = fb[5 + i];
            lp->pred_miss = fb[8];
            lp->pred_T = fb[9];
            lp->have_launch = true;
        }
        if (lp->to_bar >= 0) {
            sil_vec2_t tip = k->m->tip[free_grip], b = p->bar[lp->to_bar];
            double dist = hypot(tip.x - b.x, tip.y - b.y);
            if (dist < lp->closest_m) lp->closest_m = dist;
        }
        if (k->caught) {
            if (k->catch_bar == lp->to_bar) {
                lp->caught = true;
                lp->caught_bar = k->catch_bar;
                lp->t_catch = k->t;
                lp->miss_m = k->catch_dist;
                lp->catch_speed = k->catch_speed;
                lp->held = true;
                return;   /* the energy after the impact is taken from the next tick */
            }
            char why[96];
            lp->caught_bar = k->catch_bar;
            snprintf(why, sizeof why, "missed: caught bar %d instead of bar %d", k->catch_bar, lp->to_bar);
            finish(lp, k, why, true);
            return;
        }
        double low = p->bar[0].y;
        for (int i = 1; i < p->n_bars; i++) low = fmin(low, p->bar[i].y);
        if (!sil_plant_holding(p) && k->m->com.y < low - FALL_DEPTH_M) { finish(lp, k, "missed: falling", true); return; }
        if (k->t - lp->t_release > FLIGHT_MAX_S) { finish(lp, k, "missed: nothing caught", true); return; }
        if (k->phase == 6 && isnan(lp->t_fault)) lp->t_fault = k->t;
        if (k->phase == 6 && k->t - lp->t_fault > FAULT_GRACE_S) {
            char why[96];
            snprintf(why, sizeof why, "missed (%s)", sil_fault_name(k->fault));
            finish(lp, k, why, true);
        }
        return;
    }
    if (lp->caught) {
        int g = 1 - lp->grip;
        if (p->hold_bar[g] != lp->to_bar) lp->held = false;
        double dt = k->t - lp->t_catch;
        if (!lp->have_e_catch || (dt <= STABLE_WINDOW_S && k->energy_rest > lp->e_catch)) {
            lp->e_catch = k->energy_rest;
            lp->have_e_catch = true;
        }
        if (dt >= L->settle - STABLE_WINDOW_S && k->energy_rest > lp->e_settle_max) lp->e_settle_max = k->energy_rest;
        if (k->t - lp->t_catch >= L->settle - 1e-9) finish(lp, k, "caught", true);
    }
}

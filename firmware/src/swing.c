/* swing.c: hanging control: partial feedback linearisation on a virtual constraint, energy pumping with a
 * cap, and the C1 blend used to hand over without a torque step (docs/control.md). */
#include <math.h>
#include "ricochet/control.h"
#include "ricochet/fmath.h"
#include "robot_params.h"

float rc_pfl_torque(const rc_dyn_t *d, const rc_joint_t *s, const rc_ref_t *r, const rc_gains_t *g,
                    float *y_out, float *dy_out)
{
    float d11, d12, d22, n1, n2;
    rc_dyn_mass(d, s->th2, &d11, &d12, &d22);
    rc_dyn_bias(d, s, &n1, &n2);
    const float y = s->th2 - r->phi - r->off;
    const float dy = s->dth2 - r->dphi * s->dth1 - r->doff;
    const float w = -g->kp * y - g->kd * dy;
    /* y'' = th2'' - phi' th1'' - phi'' th1'^2 - off'' = w, with th1'' = -(d12 th2'' + n1) / d11 from (1) */
    const float den = 1.0f + r->dphi * d12 / d11;
    const float ddth2 = (w + r->ddphi * s->dth1 * s->dth1 + r->ddoff - r->dphi * n1 / d11) / den;
    const float ddth1 = -(d12 * ddth2 + n1) / d11;
    if (y_out) *y_out = y;
    if (dy_out) *dy_out = dy;
    return d12 * ddth1 + d22 * ddth2 + n2;
}

void rc_pump_cfg_default(rc_pump_cfg_t *c)
{
    c->a_max = 1.0f;
    c->a_damp = 0.3f;
    c->e_damp = 8.0f;
    c->p_min = 0.02f;
    c->hyst_rel = 0.1f;
    c->gamma = 0.7f;
    c->gain0 = 0.5f;
    c->a_learn = 0.05f;
    c->loss_max = 2.0f;
    c->loss_gain = 0.25f;
    c->loss_band = 0.1f;
    c->e_tol = 0.15f;
    c->eps_rel = 0.5f;
    c->eps_min = 0.05f;
    c->kick = 0.6f;
    c->kick_time = 0.6f;
    c->climb_kick = -1.0f;
    c->climb_ramp = 0.3f;
    c->k_climb[0] = 0.0f;
    c->k_climb[1] = 1.0f;
    c->b_climb = 0.3f;
    c->e_rest = 0.02f;
    c->a_climb = 2.5f;
    c->a_slew = 20.0f;
    c->t_ahead = 0.05f;
    c->k_lev = 2.0f;
    c->a_trim = 1.0f;
    c->grow = 2.0f;
    c->reach_margin = 0.2f;
    c->half_min = 0.3f;
    c->v_off = 15.0f;
    c->p1_blend = 0.05f;
    c->dd_blend = 0.05f;
    c->a_hold = 0.75f;
    c->front_frac = 0.9f;
    c->ahead_swing = 0.75f;
    c->trim_rate = 0.2f;
    c->trim_min = 0.2f;
    c->th2_lim = (float)RC_ROBOT_THETA2_MAX - 0.3f;
}

void rc_pump_reset(rc_pump_t *p, float energy_now)
{
    p->e_ext = energy_now;
    p->e_prev = energy_now;
    p->gain = 0.0f;
    p->loss = 0.0f;
    p->settled = 0u;
    p->prev_p1 = 0.0f;
    p->kick_t = 0.0f;
    p->kick_dir = 0.0f;
    p->off_prev = 0.0f;
    p->amp = 0.0f;
    p->peak = 0.0f;
    p->last_peak = 0.0f;
    p->sgn = 0;
    p->eps = 0.0f;
    p->started = false;
    p->back_extreme = false;
    p->at_target = false;
    p->lev_n[0] = p->lev_n[1] = -1;
    p->lev_built = 0;
    p->lev_i = 0;
    p->lev_dyn.A = p->lev_dyn.B = p->lev_dyn.C = p->lev_dyn.W4 = p->lev_dyn.W5 = p->lev_dyn.g = 0.0f;
    p->lev = energy_now;
    p->amp_c = 0.0f;
    p->dlev = 0.0f;
    p->climb = false;
    p->from_swing = false;
    p->a_half = 0.0f;
    p->d_half = 0.0f;
    p->p1f = 0.0f;
    p->ddlev = 0.0f;
}

#define CLIMB_SETTLED 4u   /* half-swings (see the climb's integral in rc_pump_step) */

static float clampf(float x, float lo, float hi) { return x > hi ? hi : (x < lo ? lo : x); }

/* Amplitude for the next half-swing. Model of one half-swing: E' = E (1 + gain A) - loss. The growth (measured:
 * ~1.5-2 per rad) is aimed at the fraction gamma of the remaining log-ratio; the loss is friction's share
 * (the bar's own friction no shoulder torque can cancel), paid on top. Without it the pump stalls where a small
 * amplitude's growth just covers the loss, short of the target. */
static float next_amp(const rc_pump_t *p, const rc_pump_cfg_t *c, float e_target)
{
    if (fabsf(e_target - p->e_ext) <= c->e_tol && p->loss <= 0.0f)
        return 0.0f;
    const float e = p->e_ext > c->e_rest ? p->e_ext : c->e_rest;
    const float ratio = fabsf(e_target - p->e_ext) <= c->e_tol
                            ? 1.0f : rc_powf((e_target > 0.0f ? e_target : c->e_rest) / e, c->gamma);
    /* damp gently from big swings (their torques are large), firmly once the swing is small */
    const float damp = p->e_ext > c->e_damp ? c->a_damp : c->a_max;
    return clampf((ratio - 1.0f + p->loss / e) / p->gain, -damp, c->a_max);
}

/* The last half-swing, from e_prev to e_ext at amplitude amp: a big amplitude teaches the growth per rad. Near
 * the target, once the amplitude is small, the level's error itself feeds `loss` (integral action over the mean
 * of the swing's two ends,
 * which differ by a fraction of a joule with the constraint's offset): friction the growth model cannot see,
 * such as the bar's, makes the pump settle short of the target without it, where a small amplitude's growth
 * just covers the loss. */
static void learn(rc_pump_t *p, const rc_pump_cfg_t *c, float e_target)
{
    if (fabsf(p->amp) > c->a_learn) {
        const float gm = clampf((p->e_ext / p->e_prev - 1.0f) / p->amp, 0.3f, 4.0f);
        p->gain = 0.5f * (p->gain + gm);
    }
    const float level = 0.5f * (p->e_ext + p->e_prev);
    /* only once the pump is settling (a small amplitude): on the way up the error is the climb, not friction */
    if (e_target > c->e_damp && fabsf(p->amp) <= 2.0f * c->a_learn && fabsf(level - e_target) < c->loss_band * e_target)
        p->loss = clampf(p->loss + c->loss_gain * (e_target - level), 0.0f, c->loss_max);
}

#define LEV_H (3.14159265f / (float)RC_LEV_N)
#define LEV_NODES (2 * (RC_LEV_N + 1))
#define LEV_OVER 1.0e3f   /* the level of a swing that goes over the hump */

/* One node of the level tables (sides alternate): a tick's share of building them, three sincos. */
static void lev_node(rc_pump_t *p, const rc_dyn_t *d)
{
    const int sd = p->lev_built & 1, i = p->lev_built >> 1;
    const float dir = sd ? -1.0f : 1.0f, th = dir * (float)i * LEV_H;
    float s1, c1, s2, c2, s12, c12;
    rc_sincosf(th, &s1, &c1);
    rc_sincosf(p->lev_k * th + p->lev_b, &s2, &c2);
    rc_sincosf(th + p->lev_k * th + p->lev_b, &s12, &c12);
    const float m = d->A + 2.0f * d->B * c2 + p->lev_k * (d->C + d->B * c2);   /* p1 = m theta1' on the constraint */
    const float f = dir * m * d->g * (d->W4 * s1 + d->W5 * s12);                /* dU/d|theta1| */
    p->lev_v[sd][i] = d->g * (d->W4 * (1.0f - c1) + d->W5 * (1.0f - c12));
    p->lev_u[sd][i] = i == 0 ? 0.0f : p->lev_u[sd][i - 1] + 0.5f * LEV_H * (p->lev_f[sd] + f);
    if (p->lev_n[sd] < 0 && i > 0 && p->lev_f[sd] > 0.0f && f <= 0.0f)
        p->lev_n[sd] = i - 1;   /* the zero dynamics' hump lies between i - 1 and i: beyond, the swing goes over */
    else if (p->lev_n[sd] < 0 && i == RC_LEV_N)
        p->lev_n[sd] = RC_LEV_N;
    p->lev_f[sd] = f;
    p->lev_built++;
}

/* The level the swing reaches on the bare constraint from (theta1, p1): on it 1/2 p1^2 + U(theta1) is constant
 * (p1' = -dV/dtheta1, p1 = m theta1'), so the next extreme, in the direction of p1, is where U equals it; the
 * level is V there (theta1: where link 1 would be with the shoulder on the bare constraint, rc_pump_step). Also
 * dL/dU there, dU/dtheta1 here and, in lev_here, V here. A few table steps a tick (the search starts where it
 * ended); LEV_OVER past the hump. */
static float lev_of(rc_pump_t *p, float th1, float p1, float *dl_du, float *du_dth)
{
    const int a = th1 >= 0.0f ? 0 : 1, sd = p1 >= 0.0f ? 0 : 1, n = p->lev_n[sd];
    const float x = fabsf(th1) / LEV_H;
    if (!(x < (float)RC_LEV_N) || n < 1)   /* also a NaN: no cast of it */
        return LEV_OVER;
    const int i = (int)x;
    if (i >= p->lev_n[a])
        return LEV_OVER;
    const float ua = p->lev_u[a][i + 1] - p->lev_u[a][i];
    const float u = p->lev_u[a][i] + (x - (float)i) * ua + 0.5f * p1 * p1;
    p->lev_here = p->lev_v[a][i] + (x - (float)i) * (p->lev_v[a][i + 1] - p->lev_v[a][i]);
    *du_dth = (a ? -ua : ua) / LEV_H;
    const float *tu = p->lev_u[sd], *tv = p->lev_v[sd];
    if (u >= tu[n])
        return LEV_OVER;
    int j = p->lev_i < 0 ? 0 : (p->lev_i > n - 1 ? n - 1 : p->lev_i);
    while (j < n - 1 && tu[j + 1] < u)
        j++;
    while (j > 0 && tu[j] > u)
        j--;
    p->lev_i = j;
    const float du = tu[j + 1] - tu[j];
    const float fr = du > 0.0f ? clampf((u - tu[j]) / du, 0.0f, 1.0f) : 0.0f;
    *dl_du = du > 0.0f ? (tv[j + 1] - tv[j]) / du : 0.0f;
    return tv[j] + fr * (tv[j + 1] - tv[j]);
}

/* The climb from a swing above its target: the largest damping amplitude of a half-swing, what takes out the
 * excess over it (a half-swing at amplitude A takes about trim_rate A of the level: the flip at its extreme), at
 * least trim_min, at most a_trim. With the whole a_trim on every half-swing a level 10 % above the target came
 * back 15-20 % under it (a period lost pumping it back). */
float rc_pump_trim_amp(const rc_pump_cfg_t *c, float level, float e_aim)
{
    if (!(level > e_aim) || !(level > 0.0f))
        return c->a_trim;   /* below it: the damping is the level's own cut, as from rest */
    return clampf((level - e_aim) / (c->trim_rate * level), c->trim_min, c->a_trim);
}

void rc_pump_step(rc_pump_t *p, const rc_pump_cfg_t *c, const rc_dyn_t *d, const rc_joint_t *s, float energy,
                  float e_target, float e_cap, float dt, rc_ref_t *r)
{
    /* Phase signal: p1 = d11 theta1' + d12 theta2', the angular momentum about the bar. Its rate is the gravity
     * torque alone (theta1 is cyclic in the kinetic energy), so the shoulder cannot make it chatter the way it
     * makes theta1' chatter around zero. */
    float d11, d12, d22;
    rc_dyn_mass(d, s->th2, &d11, &d12, &d22);
    float p1 = d11 * s->dth1 + d12 * s->dth2;
    p->back_extreme = false;
    if (!p->started) {
        p->started = true;
        p->e_ext = energy;
        p->e_prev = energy;
        p->gain = c->gain0;
        p->loss = 0.0f;
        p->settled = 0u;
        p->amp = next_amp(p, c, e_target);
        p->at_target = p->amp == 0.0f;
        const float k = r->dphi, b = r->phi - r->dphi * s->th1;
        const float e_aim0 = e_target < e_cap ? e_target : e_cap;
        const bool known = c->a_climb > 0.0f && k >= c->k_climb[0] && k <= c->k_climb[1] && fabsf(b) <= c->b_climb;
        if (known && energy < c->e_rest && e_target > energy) {
            /* from rest on a constraint it knows: the climb, started by its own kick */
            p->climb = true;
            p->kick_t = c->climb_ramp;
            p->kick_dir = c->climb_kick;
            p->amp = 0.0f;
            p->a_half = c->a_climb;
            p->p1f = 0.0f;
        } else if (known && e_target > c->e_rest) {
            /* from a swing (after a catch, a stalled take-off), to a leap's energy above or below it: the climb,
             * no kick; the shoulder holds the bare constraint while the tables are built (66 ms). The first
             * half-swing's largest amplitude as at an extreme of the climb, with what a half-swing at full
             * amplitude adds taken as grow times the swing's energy (from rest the climb's half-swings double
             * or triple the level: 3 J, 14 J, 35 J) */
            p->climb = true;
            p->amp = 0.0f;
            const float need = (1.0f + c->reach_margin) * e_aim0 - energy, reach = c->grow * energy;
            p->a_half = need < reach ? c->a_climb * clampf(need / reach, c->half_min, 1.0f) : c->a_climb;
            if (energy > (1.0f - c->reach_margin) * e_aim0 && p->a_half > c->a_hold)
                p->a_half = c->a_hold;
            p->d_half = rc_pump_trim_amp(c, energy, e_aim0);
            p->p1f = p1;
            p->from_swing = true;
        } else if (energy < c->e_rest && e_target > energy) {
            p->kick_t = c->kick_time;
        }
        p->sgn = 0;
        p->peak = 0.0f;
        p->last_peak = 0.0f;
    }
    const float e_aim = e_target < e_cap ? e_target : e_cap;
    bool ready = false;
    if (p->climb) {
        if (d->A != p->lev_dyn.A || d->B != p->lev_dyn.B || d->C != p->lev_dyn.C || d->W4 != p->lev_dyn.W4 ||
            d->W5 != p->lev_dyn.W5 || d->g != p->lev_dyn.g) {
            /* a new model (the identification's): new tables; the per-half-swing amplitude meanwhile (none) */
            p->lev_dyn = *d;
            p->lev_built = 0;
            p->lev_n[0] = p->lev_n[1] = -1;
        }
        if (p->lev_built < LEV_NODES) {
            if (p->lev_built == 0) {
                p->lev_k = r->dphi;
                p->lev_b = r->phi - r->dphi * s->th1;
            }
            lev_node(p, d);
        }
        ready = p->lev_built >= LEV_NODES;
        /* p1 from its rate, the gravity torque (known from the angles), the measured p1 only correcting it: the
         * rates' noise makes false extremes where the climb's shoulder flips */
        const float dp1 = -d->g * (d->W4 * rc_sinf(s->th1) + d->W5 * rc_sinf(s->th1 + s->th2));
        p->p1f += dp1 * dt;
        p->p1f += c->p1_blend * (p1 - p->p1f);
        p1 = p->p1f;
        if (ready) {
            /* where theta1 would be with the shoulder back on the bare constraint: a fast shoulder motion keeps
             * p1, so theta1 moves by -(d12/d11) dtheta2 (the ratio halfway); the level from there, and its rate
             * from the state (not differenced: noise), dL/dU (U' theta1_bare' + p1 p1') */
            const float th2b = p->lev_k * s->th1 + p->lev_b, cm = rc_cosf(0.5f * (s->th2 + th2b));
            const float rr = (d->C + d->B * cm) / (d->A + 2.0f * d->B * cm);
            const float den = 1.0f / (1.0f + rr * p->lev_k);
            float dl_du = 0.0f, du_dth = 0.0f;
            p->lev = lev_of(p, (s->th1 + rr * (s->th2 - p->lev_b)) * den, p1, &dl_du, &du_dth);
            const float dl = p->lev < LEV_OVER ? dl_du * (du_dth * (s->dth1 + rr * s->dth2) * den + p1 * dp1) : 0.0f;
            p->ddlev += c->dd_blend * ((dl - p->dlev) / dt - p->ddlev);
            p->dlev = dl;
        }
    }
    const int sp = p1 > 0.0f ? 1 : (p1 < 0.0f ? -1 : 0);
    /* an extreme: p1 changes sign after a real half-swing (its peak above a threshold: sensor noise near
     * p1 = 0 must not count as swings); none while the kick holds */
    const float hyst = c->p_min > c->hyst_rel * p->last_peak ? c->p_min : c->hyst_rel * p->last_peak;
    if (p->sgn == 0) {
        if (fabsf(p1) > c->p_min)
            p->sgn = sp;
    } else if (sp == -p->sgn && p->peak > hyst && p->kick_dir == 0.0f) {
        /* on the constraint theta1' = theta2' = 0 here: E is the swing's level (in the climb the shoulder may
         * still be on its way back: the level is the bare constraint's) */
        p->e_prev = p->e_ext;
        p->e_ext = ready && p->lev < LEV_OVER ? p->lev_here : energy;
        if (p->climb) {
            /* settled short of its target (CLIMB_SETTLED half-swings each within e_tol of the last, more than e_tol
             * short): friction its level law cannot see holds it there (0.3 J short for 300 s on a realistic plant
             * from gripper b, no take-off): integral action on its aim from then on */
            const bool short_settled = fabsf(p->e_ext - p->e_prev) < c->e_tol && e_aim - p->e_ext > c->e_tol
                                       && e_aim - p->e_ext < c->loss_band * e_aim;
            p->settled = short_settled ? p->settled + 1u : 0u;
            if (p->settled >= CLIMB_SETTLED)
                p->loss = clampf(p->loss + c->loss_gain * (e_aim - p->e_ext), 0.0f, c->loss_max);
            /* the next half-swing's largest amplitude: all of it while what it can add (the last half-swing's gain,
             * grow times) is short of the target (reach_margin above), less as the target lies nearer: the level
             * is cut accurately only late in a half-swing. The climb's half-swings teach the per-half-swing law
             * nothing (another amplitude, another law). */
            /* (from a swing, what a half-swing at full amplitude adds is at least grow times the level, as at
             * the start: a half-swing that lost energy, or a false extreme of the arm's motion, says nothing) */
            const float gain = p->e_ext - p->e_prev, own = p->from_swing ? p->e_ext : 0.0f;
            const float reach = c->grow * (gain > own ? gain : own);
            const float need = (1.0f + c->reach_margin) * e_aim - p->e_ext;
            p->a_half = reach > 0.0f && need < reach ? c->a_climb * clampf(need / reach, c->half_min, 1.0f) : c->a_climb;
            if (p->e_ext > (1.0f - c->reach_margin) * e_aim && p->a_half > c->a_hold)
                p->a_half = c->a_hold;
            p->d_half = p->from_swing ? rc_pump_trim_amp(c, p->e_ext, e_aim) : c->a_trim;
        } else {
            if (p->e_prev > c->e_rest)
                learn(p, c, e_target);
            p->amp = next_amp(p, c, e_target);
        }
        p->at_target = fabsf(e_target - p->e_ext) <= c->e_tol;
        p->eps = c->eps_rel * p->peak;
        p->last_peak = p->peak;
        p->peak = 0.0f;
        if (p->sgn < 0 && s->th1 < 0.0f)
            p->back_extreme = true;
        p->sgn = sp;
    }
    if (sp == p->sgn && fabsf(p1) > p->peak)
        p->peak = fabsf(p1);
    p->prev_p1 = p1;
    const float th = rc_tanhf(p1 / (p->eps > c->eps_min ? p->eps : c->eps_min));
    r->doff = 0.0f;
    r->ddoff = 0.0f;
    if (p->kick_dir != 0.0f) {
        /* from rest: the shoulder steps to kick_dir a_climb (a sin^2 ramp over kick_time) and holds it; the swing
         * that starts turns at its first extreme towards the step, where the climb's own offset takes the step's
         * sign: it takes over once it is as large */
        const float room = c->th2_lim - p->kick_dir * r->phi;
        const float ak = clampf(c->a_climb, 0.0f, room > 0.0f ? room : 0.0f);
        float w = 1.0f, dw = 0.0f;
        if (p->kick_t > 0.0f) {
            float sx, cx;
            rc_sincosf(1.5707963f * (1.0f - p->kick_t / c->climb_ramp), &sx, &cx);
            w = sx * sx;
            dw = 2.0f * sx * cx * 1.5707963f / c->climb_ramp;
            p->kick_t -= dt;
        }
        if (p->kick_t > 0.0f || th * p->kick_dir < 0.95f * w || !ready) {
            r->off = p->kick_dir * ak * w;
            r->doff = p->kick_dir * ak * dw;
            p->off_prev = r->off;
            return;
        }
        p->kick_dir = 0.0f;
        p->amp_c = ak;
    }
    float a = p->amp;
    if (ready) {
        /* the climb: the amplitude from the shortfall of the level the swing would reach with the shoulder back
         * on the bare constraint, judged ahead by the time the offset takes to return (the level grows fastest
         * just before the extreme); no more than this half-swing's, nor than keeps k theta1 + b + offset within
         * th2_lim (the offset's sign is the amplitude's times p1's) */
        const float ta = (c->t_ahead + 0.5f * fabsf(p->off_prev) / c->v_off) * (p->from_swing ? c->ahead_swing : 1.0f);
        const float dd = p->ddlev > 0.0f ? p->ddlev : 0.0f, dl = p->dlev > 0.0f ? p->dlev : 0.0f;
        const float ahead = p->lev + dl * ta + 0.5f * dd * ta * ta;
        /* from a swing, a half-swing to a front extreme leaves the last of the climb to the back one (take-off
         * starts there): it pumps to front_frac of the aim at most, and a level between that and the aim holds */
        float aim = e_aim + p->loss;   /* (the settled climb's integral, above) */
        if (p->from_swing && p1 > 0.0f && ahead < e_aim)
            aim = ahead > c->front_frac * e_aim ? ahead : c->front_frac * e_aim;
        float want = clampf(c->k_lev * (aim - ahead), -(p->from_swing ? p->d_half : c->a_trim), p->a_half);
        /* on the way down the level dips and recovers whatever the offset does (more of a pumping offset, more
         * dip): no more amplitude there than it has, or the dip feeds itself */
        if ((s->th1 >= 0.0f) != (p1 >= 0.0f) && want > p->amp_c)
            want = p->amp_c;
        const float room = c->th2_lim - ((want >= 0.0f) == (p1 >= 0.0f) ? r->phi : -r->phi);
        want = clampf(want, -(room > 0.0f ? room : 0.0f), room > 0.0f ? room : 0.0f);
        p->amp_c += clampf(want - p->amp_c, -c->a_slew * dt, c->a_slew * dt);
        a = p->amp_c;
    }
    /* hard cap: above it, damp, whatever the level estimate says (a circling swing has no extremes). The climb's
     * cap is on the level (LEV_OVER past the hump): the energy itself then holds the joules of the shoulder's own
     * flip, which it gives back */
    if ((ready ? p->lev : energy) > e_cap && a > -c->a_damp)
        a = -c->a_damp;
    r->off = a * th;
    if (p->climb) { /* the climb's offset moves at most v_off (its flips are large); the reference stays within
                     * +-th2_lim */
        r->off = clampf(r->off, p->off_prev - c->v_off * dt, p->off_prev + c->v_off * dt);
        r->off = clampf(r->off, -c->th2_lim - r->phi, c->th2_lim - r->phi);
    }
    p->off_prev = r->off;
    if (!p->climb && p->kick_t > 0.0f) { /* a smooth shoulder pulse sin^2 that sets a swing going from rest */
        const float ph = 3.14159265f * (1.0f - p->kick_t / c->kick_time);
        const float w = 3.14159265f / c->kick_time;
        r->off += c->kick * rc_sinf(ph) * rc_sinf(ph);
        r->doff += c->kick * w * rc_sinf(2.0f * ph);
        r->ddoff += 2.0f * c->kick * w * w * rc_cosf(2.0f * ph);
        p->kick_t -= dt;
    }
}

float rc_swing_barrier(const rc_model_t *m, float k, float b)
{
    /* The least energy that carries a swing on theta2 = k theta1 + b over the bar: the lower of the highest
     * potentials on either side of the bottom (the zero dynamics stall below it). 24 samples a side of
     * V = g (P (1 - cos theta1) + Q (1 - cos(theta1 + theta2))) (rc_model_potential), with the cosines stepped by
     * rotation from one sincos each, so the check costs a few hundred instructions, not 48 cosines: it runs in the
     * tick that arms a plan. */
    float best[2] = {0.0f, 0.0f};
    float sd, cd, sk, ck, sb, cb;
    rc_sincosf(3.14159265f / 24.0f, &sd, &cd);
    rc_sincosf((1.0f + k) * 3.14159265f / 24.0f, &sk, &ck);
    rc_sincosf(b, &sb, &cb);
    for (int side = 0; side < 2; side++) {
        const float dir = side ? -1.0f : 1.0f;
        float c1 = 1.0f, s1 = 0.0f;   /* cos, sin of theta1 = dir i pi/24 */
        float c12 = cb, s12 = sb;     /* of theta1 + theta2 = b + dir i (1 + k) pi/24 */
        for (int i = 1; i <= 24; i++) {
            const float c1n = c1 * cd - dir * s1 * sd, s1n = s1 * cd + dir * c1 * sd;
            const float c12n = c12 * ck - dir * s12 * sk, s12n = s12 * ck + dir * c12 * sk;
            c1 = c1n; s1 = s1n; c12 = c12n; s12 = s12n;
            const float v = m->g * (m->P * (1.0f - c1) + m->Q * (1.0f - c12));
            if (v > best[side])
                best[side] = v;
        }
    }
    return best[0] < best[1] ? best[0] : best[1];
}

void rc_blend_eval(float y0, float dy0, float tb, float t, float *off, float *doff, float *ddoff)
{
    /* off(t) = (y0 + (dy0 + y0/tb) t) exp(-t/tb): off(0) = y0, off'(0) = dy0, critically damped */
    if (t < 0.0f) t = 0.0f;
    const float e = rc_expf(-t / tb);
    const float a = y0, b = dy0 + y0 / tb;
    *off = (a + b * t) * e;
    *doff = (b - (a + b * t) / tb) * e;
    *ddoff = (-2.0f * b / tb + (a + b * t) / (tb * tb)) * e;
}

void rc_land_cfg_default(rc_land_cfg_t *c, float tau_max, float rate_max)
{
    c->kp = 40.0f;
    c->kd = 3.0f;
    c->s_max = 0.5f * tau_max;   /* spring + damper: 0.875 tau_max, so the landing never sits on the limit */
    c->d_max = 0.375f * tau_max;
    c->fold = 2.0f;
    c->lead = 0.3f;
    c->p_sign = 1.0f;
    c->v_guard = 0.6f * rate_max;
    c->v_full = 0.8f * rate_max;
    c->margin = 1.0f;
    c->safe_frac = 0.95f;
    c->top_frac = 0.99f;
    c->calm_rate = 3.0f;
}

float rc_land_torque(const rc_land_cfg_t *c, const rc_dyn_t *d, const rc_joint_t *s)
{
    /* The damper takes out what the arm's own motion carries (a catch leaves the arm swinging: most of the
     * energy goes in the first 0.1-0.3 s). A rigid posture would keep a circling swing circling (the zero
     * dynamics of a constraint conserve energy); folding at the top and stretching at the bottom, in the
     * direction of the rotation, takes energy out on every turn (the reverse of pumping a playground swing). */
    float d11, d12, d22;
    rc_dyn_mass(d, s->th2, &d11, &d12, &d22);
    const float sigma = rc_tanhf((d11 * s->dth1 + d12 * s->dth2) / c->p_sign);
    const float ph = s->th1 - (sigma >= 0.0f ? c->lead : -c->lead);
    const float post = sigma * c->fold * 0.5f * (1.0f - rc_cosf(ph));
    const float tau = -clampf(c->kp * (s->th2 - post), -c->s_max, c->s_max) -
                      clampf(c->kd * s->dth2, -c->d_max, c->d_max);
    /* rate guard: from v_guard to v_full the whole budget turns against the shoulder's motion (the loose arm
     * whips past rate_max otherwise) */
    const float w = clampf((fabsf(s->dth2) - c->v_guard) / (c->v_full - c->v_guard), 0.0f, 1.0f);
    const float brake = s->dth2 > 0.0f ? -(c->s_max + c->d_max) : (c->s_max + c->d_max);
    return (1.0f - w) * tau + w * brake;
}

float rc_land_target(const rc_land_cfg_t *c, float e_pump, float barrier)
{
    /* a landing that took the swing below the next take-off's energy has to be pumped back (a swing's period or
     * more): it stops where the pump can take over, and the climb takes the rest out on its way to the back
     * extreme (each half-swing damps only the excess, rc_pump_trim_amp) */
    const float a = e_pump + (c->margin > 0.0f ? c->margin : 0.0f), s = c->safe_frac * barrier;
    const float e = a > s ? a : s, lim = c->top_frac * barrier;
    return e < lim ? e : lim;
}

bool rc_land_done(const rc_land_cfg_t *c, float e_target, float e_pump, float energy, float dth2)
{
    return energy < e_pump || (energy < e_target && fabsf(dth2) < c->calm_rate);
}

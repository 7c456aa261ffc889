/* main.c: ricochet-sil, the lockstep runner. It owns the clock: each control period it reads the sensors through
 * the SIL HAL, steps the firmware (the same library as the unit tests and the image), applies its outputs and
 * advances the ODE plant by fixed substeps. No wall clock unless --realtime. Usage: docs/sil.md. */
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ricochet/firmware.h"
#include "ricochet/plan.h"
#include "course.h"
#include "leaps.h"
#include "plant.h"
#include "plant_file.h"
#include "sil_hal.h"
#include "sil_log.h"

#define MAX_PLANS SIL_BARS_MAX
#define AFTER_MISS_S 1.0   /* keep logging this long after a miss, then stop */

enum { EXIT_OK = 0, EXIT_MISS = 1, EXIT_USAGE = 2, EXIT_REJECTED = 3 };

typedef struct {
    const char *course, *bus, *log, *summary, *plan[MAX_PLANS], *plant;
    int n_plans, log_every, substeps, until_phase;
    double duration, catch_tol, period, realtime, settle, dwell, latency_s, theta1_0, theta2_0;
    sil_sensor_opts_t sens;
    sil_robot_t rob;      /* the simulated robot: robot.json, or the --plant file over it */
    bool quiet, latency_set;
} opts_t;

static const char *result_name(rc_result_t r)
{
    static const char *n[] = { "OK", "LENGTH: container length wrong", "MAGIC: not a plan container",
                               "VERSION: unknown container version", "CRC: checksum mismatch",
                               "NAN: a field is not finite", "RANGE: a field outside its documented range",
                               "PHASE: not accepted in the current phase", "NO_PLAN: no matching plan loaded",
                               "BUSY", "TIMEOUT", "SEQUENCE", "FRAME" };
    return (unsigned)r < sizeof n / sizeof n[0] ? n[r] : "unknown reason";
}

static void usage(FILE *f)
{
    fputs("usage: ricochet-sil [--course FILE] [--plan FILE]... [--bus SPEC] [--log FILE] [--log-every N]\n"
          "       [--summary FILE] [--duration S] [--until-phase NAME] [--catch-tol M] [--noise ANG[:RATE]]\n"
          "       [--latency S] [--seed N] [--realtime FACTOR] [--substeps N] [--settle S] [--dwell S]\n"
          "       [--start THETA1[:THETA2]] [--plant FILE] [--quiet]\n"
          "Runs the firmware on the ODE plant from hanging at rest on the course's first bar (docs/sil.md).\n", f);
}

static int phase_from_name(const char *s)
{
    for (int i = 0; i < 7; i++)
        if (strcasecmp(s, sil_phase_name(i)) == 0) return i;
    return -1;
}

static bool parse(int argc, char **argv, opts_t *o)
{
    static const struct option lo[] = {
        { "course", 1, 0, 'c' }, { "plan", 1, 0, 'p' }, { "bus", 1, 0, 'b' }, { "log", 1, 0, 'l' },
        { "log-every", 1, 0, 'L' }, { "summary", 1, 0, 's' }, { "duration", 1, 0, 'd' },
        { "until-phase", 1, 0, 'u' }, { "catch-tol", 1, 0, 't' }, { "noise", 1, 0, 'n' },
        { "latency", 1, 0, 'a' }, { "seed", 1, 0, 'S' }, { "realtime", 1, 0, 'r' }, { "substeps", 1, 0, 'k' },
        { "settle", 1, 0, 'e' }, { "dwell", 1, 0, 'w' }, { "start", 1, 0, 'x' }, { "quiet", 0, 0, 'q' },
        { "plant", 1, 0, 'P' },
        { "help", 0, 0, 'h' }, { 0, 0, 0, 0 }
    };
    memset(o, 0, sizeof *o);
    sil_plant_defaults(&o->rob, &o->sens);
    o->log_every = 1;
    o->substeps = 1;
    o->until_phase = -1;
    o->duration = 120.0;
    o->catch_tol = 0.02;
    o->period = 1e-3;
    o->settle = 3.0;
    o->dwell = 0.5;
    int c;
    char *end;
    while ((c = getopt_long(argc, argv, "", lo, NULL)) != -1) {
        switch (c) {
        case 'c': o->course = optarg; break;
        case 'p':
            if (o->n_plans >= MAX_PLANS) { fprintf(stderr, "ricochet-sil: at most %d plans\n", MAX_PLANS); return false; }
            o->plan[o->n_plans++] = optarg;
            break;
        case 'b': o->bus = optarg; break;
        case 'l': o->log = optarg; break;
        case 'L': o->log_every = atoi(optarg); break;
        case 's': o->summary = optarg; break;
        case 'd': o->duration = strtod(optarg, NULL); break;
        case 'u':
            o->until_phase = phase_from_name(optarg);
            if (o->until_phase < 0) { fprintf(stderr, "ricochet-sil: unknown phase '%s'\n", optarg); return false; }
            break;
        case 't': o->catch_tol = strtod(optarg, NULL); break;
        case 'n':
            o->sens.noise_angle = strtod(optarg, &end);
            o->sens.noise_rate = *end == ':' ? strtod(end + 1, NULL) : 10.0 * o->sens.noise_angle;
            break;
        case 'a': o->latency_s = strtod(optarg, NULL); o->latency_set = true; break;
        case 'P': o->plant = optarg; break;
        case 'S': o->sens.seed = strtoull(optarg, NULL, 0); break;
        case 'r': o->realtime = strtod(optarg, NULL); break;
        case 'k': o->substeps = atoi(optarg); break;
        case 'e': o->settle = strtod(optarg, NULL); break;
        case 'w': o->dwell = strtod(optarg, NULL); break;
        case 'x':
            o->theta1_0 = strtod(optarg, &end);
            o->theta2_0 = *end == ':' ? strtod(end + 1, NULL) : 0.0;
            break;
        case 'q': o->quiet = true; break;
        case 'h': usage(stdout); exit(EXIT_OK);
        default: usage(stderr); return false;
        }
    }
    if (optind < argc) { fprintf(stderr, "ricochet-sil: unexpected argument '%s'\n", argv[optind]); return false; }
    if (!(o->duration > 0) || !(o->catch_tol > 0) || o->substeps < 1 || o->substeps > 100 || o->log_every < 1
        || !(o->settle >= 0) || !(o->dwell >= 0) || !(o->latency_s >= 0) || !(o->realtime >= 0)
        || !(o->sens.noise_angle >= 0) || !(o->sens.noise_rate >= 0)) {
        fprintf(stderr, "ricochet-sil: an option value is out of range\n");
        return false;
    }
    /* the plant file over robot.json; --latency overrides its latency_s; --noise comes on top of its sensor terms */
    char err[300];
    if (o->plant && !sil_plant_file_load(o->plant, &o->rob, &o->sens, err, sizeof err)) {
        fprintf(stderr, "ricochet-sil: plant file rejected: %s\n", err);
        return false;
    }
    if (o->latency_set) o->sens.latency_s = o->latency_s;
    if (o->sens.latency_s > SIL_LATENCY_MAX * o->period + 1e-12) {
        fprintf(stderr, "ricochet-sil: latency at most %g s\n", SIL_LATENCY_MAX * o->period);
        return false;
    }
    return true;
}

static bool read_file(const char *path, uint8_t *buf, size_t max, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f) return false;
    *len = fread(buf, 1, max, f);
    bool ok = !ferror(f);
    /* one byte more than a container can be: still read, so the decoder reports the length */
    fclose(f);
    return ok;
}

static double clock_s(clockid_t id)
{
    struct timespec ts;
    clock_gettime(id, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static double wall_now(void) { return clock_s(CLOCK_MONOTONIC); }
/* the process's own CPU time: the one-core cost, unaffected by other processes sharing the machine */
static double cpu_now(void) { return clock_s(CLOCK_PROCESS_CPUTIME_ID); }

/* Potential energy of hanging at rest from bar `bar` by gripper g (the zero of "energy above rest"). */
static double rest_energy(const sil_plant_t *p, int g, int bar)
{
    const sil_robot_t *r = &p->rob;
    double yb = p->bar[bar].y;
    return r->g * (r->m[g] * (yb - r->lc[g]) + r->m[1 - g] * (yb - r->l[g] - (r->l[1 - g] - r->lc[1 - g])));
}

static json_t *num_or_null(double v) { return isfinite(v) ? json_real(v) : json_null(); }

/* The simulated robot in robot.json's terms and the plant file's keys (the truth beside what the firmware
 * believes or identifies). */
static json_t *plant_json(const sil_robot_t *r, const sil_sensor_opts_t *s)
{
    json_t *o = json_object();
    const struct { const char *k; double v; } kv[] = {
        { "m1", r->m[0] }, { "l1", r->l[0] }, { "lc1", r->lc[0] }, { "I1", r->I[0] },
        { "m2", r->m[1] }, { "l2", r->l[1] }, { "lc2", r->l[1] - r->lc[1] }, { "I2", r->I[1] },
        { "g", r->g }, { "tau_max", r->tau_max }, { "rate_max", r->rate_max }, { "theta2_max", r->q_max },
        { "shoulder_viscous", r->shoulder_viscous }, { "shoulder_coulomb", r->shoulder_coulomb },
        { "bar_viscous", r->bar_viscous }, { "motor_lag_s", r->motor_lag_s }, { "torque_ripple", r->torque_ripple },
        { "grip_close_s", r->grip_close_s }, { "latency_s", s->latency_s },
        { "encoder_counts_per_rev", s->encoder_counts }, { "imu_noise_rad", s->imu_noise },
        { "imu_rate_noise_rad_s", s->imu_rate_noise }, { "imu_bias_rad", s->imu_bias }, { "can_loss", s->can_loss },
        { "imu_acc_noise_m_s2", s->imu_acc_noise }, { "imu_acc_bias_x_m_s2", s->imu_acc_bias[0] },
        { "imu_acc_bias_y_m_s2", s->imu_acc_bias[1] }, { "imu_acc_scale_x", s->imu_acc_scale[0] },
        { "imu_acc_scale_y", s->imu_acc_scale[1] },
    };
    for (size_t i = 0; i < sizeof kv / sizeof kv[0]; i++) json_object_set_new(o, kv[i].k, json_real(kv[i].v));
    return o;
}

static json_t *leap_json(const sil_leap_t *lp)
{
    json_t *o = json_object();
    json_object_set_new(o, "index", json_integer(lp->index));
    json_object_set_new(o, "from_bar", json_integer(lp->from_bar));
    json_object_set_new(o, "to_bar", json_integer(lp->to_bar));
    json_object_set_new(o, "plan_id", json_integer(lp->plan_id));
    json_object_set_new(o, "d", json_real(lp->plan_d));
    json_object_set_new(o, "h", json_real(lp->plan_h));
    json_object_set_new(o, "caught", json_boolean(lp->caught));
    json_object_set_new(o, "outcome", json_string(lp->ended ? lp->outcome : "in progress"));
    json_object_set_new(o, "miss_mm", num_or_null(lp->miss_m * 1e3));
    json_object_set_new(o, "catch_speed", num_or_null(lp->catch_speed));
    json_object_set_new(o, "t_arm", json_real(lp->t_arm));
    json_object_set_new(o, "t_release", num_or_null(lp->t_release));
    json_object_set_new(o, "t_catch", lp->caught ? json_real(lp->t_catch) : json_null());
    json_object_set_new(o, "pump_time_s", lp->released ? json_real(lp->t_release - lp->t_arm) : json_null());
    json_object_set_new(o, "flight_time_s", lp->caught ? json_real(lp->t_catch - lp->t_release) : json_null());
    json_object_set_new(o, "peak_torque", json_real(lp->peak_torque));
    json_object_set_new(o, "peak_rate", json_real(lp->peak_rate));
    json_object_set_new(o, "phase_at_end", json_string(sil_phase_name(lp->phase_end)));
    json_object_set_new(o, "fault_at_end", json_string(sil_fault_name(lp->fault_end)));
    json_t *re = json_array();
    for (int i = 0; i < 4; i++) json_array_append_new(re, num_or_null(lp->release_err[i]));
    json_object_set_new(o, "release_err", re);
    json_object_set_new(o, "correction", num_or_null(lp->correction));
    if (lp->have_start) {
        json_t *se = json_object();
        json_object_set_new(se, "plan_J", json_real(lp->e_plan));
        json_object_set_new(se, "flown_J", json_real(lp->e_start));
        json_object_set_new(o, "start_energy", se);
    }
    if (lp->have_launch) {
        json_t *la = json_object();
        json_object_set_new(la, "com_err_mm", json_pack("[f, f]", lp->launch_com_err[0] * 1e3, lp->launch_com_err[1] * 1e3));
        json_object_set_new(la, "vel_err_mm_s", json_pack("[f, f]", lp->launch_vel_err[0] * 1e3, lp->launch_vel_err[1] * 1e3));
        json_object_set_new(la, "com_scale", json_real(lp->com_scale));
        json_object_set_new(la, "rotation_rel_err", json_pack("[f, f, f]", lp->rot_err[0], lp->rot_err[1], lp->rot_err[2]));
        json_object_set_new(la, "predicted_miss_mm", json_real(lp->pred_miss * 1e3));
        json_object_set_new(la, "predicted_catch_s", json_real(lp->pred_T));
        json_object_set_new(o, "launch", la);
    } else json_object_set_new(o, "launch", json_null());
    json_object_set_new(o, "settle_s", lp->caught ? json_real(lp->settle_s) : json_null());
    json_object_set_new(o, "stable", json_boolean(lp->caught && lp->stable));
    json_object_set_new(o, "energy_after_catch", lp->have_e_catch ? json_real(lp->e_catch) : json_null());
    json_object_set_new(o, "energy_end_settle", lp->have_e_catch ? json_real(lp->e_settle_max) : json_null());
    return o;
}

typedef struct {
    const opts_t *o;
    const sil_course_t *course;
    const sil_leaps_t *leaps;
    const char *rejected, *stop_reason;
    int phase, fault, holding_bar;
    double sim_t, wall_s, cpu_s;
    const rc_behaviour_t *beh;   /* what the firmware found out about the robot */
    int id_grip;                 /* the gripper that held when the identification was last solved */
} summary_in_t;

/* The firmware's flight belief at this tick (its ballistic CoM from the release state it flies, at the firmware's
 * plant's time since release) in the SIL's frame: x along the course, y up, relative to the take-off bar. */
static void flight_belief(const rc_behaviour_t *b, const sil_plant_t *p, double H_plant, double t_plant, float fb[10])
{
    const rc_flight_t *f = &b->flight;
    /* the rotation's coefficients (model.c's c2, c4, c5) of the plant, in the frame of the gripper that let go */
    const sil_robot_t *r = &p->rob;
    const int h = b->holding, o = 1 - h;
    const double m1 = r->m[h], m2 = r->m[o], a = r->l[h] - r->lc[h], lc2 = r->l[o] - r->lc[o], M = m1 + m2;
    const double c2 = M * (r->I[h] + r->I[o]) + m1 * m2 * (a * a + lc2 * lc2);
    const double c4 = M * r->I[o] + m1 * m2 * lc2 * lc2, c5 = m1 * m2 * a * lc2;
    fb[5] = (float)((f->k.c5 / f->k.c2) / (c5 / c2) - 1.0);
    fb[6] = (float)((f->k.c4 / f->k.c2) / (c4 / c2) - 1.0);
    fb[7] = (float)((f->H / (f->k.c1 * f->k.c2)) / (H_plant / (c2 / M)) - 1.0);   /* h = H / (c1 c2), c1 = 1/M */
    fb[8] = f->pred_miss;
    fb[9] = f->T;
    const float tf = (float)(t_plant - b->t_release);   /* the plant's state is a tick ahead of the firmware's */
    fb[0] = f->x0 + f->vx0 * tf;
    fb[1] = f->y0 + f->vy0 * tf - 0.5f * f->g * tf * tf;
    fb[2] = f->vx0;
    fb[3] = f->vy0 - f->g * tf;
    fb[4] = f->com_scale;
}

/* A solve of the identification happened since `seen` (field by field: a struct's padding is not compared). */
static bool id_changed(const rc_ident_est_t *seen, const rc_ident_est_t *now)
{
    if (seen->rows != now->rows || seen->ok != now->ok || seen->resid_rel != now->resid_rel
        || seen->se_rel != now->se_rel)
        return true;
    for (int i = 0; i < RC_ID_N; i++)
        if (seen->x[i] != now->x[i])
            return true;
    return false;
}

/* The firmware's own findings, beside the plant's truth: each gripper's closing time (0: not measured) and the
 * IMU's angle offset; the identification's own estimate (rc_ident_est_t, in the frame of the gripper that held
 * when it was solved, id_grip) and, apart from it, the model the firmware flies (its belief, robot.json, unless the
 * estimate was applied). */
static json_t *estimates_json(const rc_behaviour_t *b, int id_grip)
{
    json_t *o = json_object();
    json_object_set_new(o, "jaw_time_a_s", json_real(b->jaw_time[0]));
    json_object_set_new(o, "jaw_time_b_s", json_real(b->jaw_time[1]));
    json_object_set_new(o, "mass_kg", b->mass > 0.0f ? json_real(b->mass) : json_null());   /* from the flight */
    json_object_set_new(o, "accelerometer_calibrated", json_boolean(b->acc_cal));
    json_object_set_new(o, "accelerometer_gain", json_pack("[f, f]", b->acc_gain[0], b->acc_gain[1]));
    json_object_set_new(o, "accelerometer_offset_m_s2", json_pack("[f, f]", b->acc_off[0], b->acc_off[1]));
    json_object_set_new(o, "imu_bias_rad", json_real(b->imu_bias));
    json_object_set_new(o, "imu_calibrated", json_boolean(b->bias_done));
    const rc_ident_est_t *e = &b->id_est;
    json_t *id = json_object();
    json_object_set_new(id, "applied", json_boolean(b->id_applied));
    json_object_set_new(id, "trusted", json_boolean(e->ok));
    json_object_set_new(id, "rows", json_integer(e->rows));
    json_object_set_new(id, "resid_rel", json_real(e->resid_rel));
    json_object_set_new(id, "se_rel", json_real(e->se_rel));
    json_object_set_new(id, "holding", json_string(id_grip == 0 ? "a" : "b"));
    /* base parameters (model.h's hanging A, C and P, Q) the three friction terms and the lag, as solved; null before the
     * first solve */
    const char *names[RC_ID_N] = { "A", "C", "P", "Q", "shoulder_viscous", "shoulder_coulomb", "bar_viscous",
                                    "lag_s" };
    for (int i = 0; i < RC_ID_N; i++)
        json_object_set_new(id, names[i], e->rows > 0 ? json_real(e->x[i]) : json_null());
    /* the physical robot the estimate stands for (the belief's m2 closes the direction no swing sees), when it is
     * physical */
    rc_model_t m, sw;
    if (e->rows > 0 && rc_ident_robot(e, &b->model[id_grip], &m, &sw)) {
        json_t *r = json_object();
        const struct { const char *k; float v; } kv[] = {
            { "m1", m.m1 }, { "m2", m.m2 }, { "lc1", m.lc1 }, { "lc2", m.lc2 }, { "I1", m.I1 }, { "I2", m.I2 },
        };
        for (size_t i = 0; i < sizeof kv / sizeof kv[0]; i++) json_object_set_new(r, kv[i].k, json_real(kv[i].v));
        json_object_set_new(id, "robot", r);
    } else {
        json_object_set_new(id, "robot", json_null());
    }
    json_object_set_new(o, "identified", id);
    /* what the firmware flies at the end, in the frame of the gripper that holds (or last held) */
    const rc_model_t *f = &b->model[b->holding];
    json_t *fl = json_object();
    json_object_set_new(fl, "holding", json_string(b->holding == 0 ? "a" : "b"));
    const struct { const char *k; float v; } kf[] = {
        { "m1", f->m1 }, { "m2", f->m2 }, { "lc1", f->lc1 }, { "lc2", f->lc2 }, { "I1", f->I1 }, { "I2", f->I2 },
        { "l1", f->l1 }, { "l2", f->l2 }, { "A", f->hang.A }, { "C", f->hang.C }, { "P", f->P }, { "Q", f->Q },
        { "shoulder_viscous", b->fric_cv }, { "shoulder_coulomb", b->fric_cc },
    };
    for (size_t i = 0; i < sizeof kf / sizeof kf[0]; i++) json_object_set_new(fl, kf[i].k, json_real(kf[i].v));
    json_object_set_new(o, "flown", fl);
    return o;
}

static void write_summary(const summary_in_t *s)
{
    json_t *o = json_object(), *bars = json_array(), *leaps = json_array();
    for (int i = 0; i < s->course->n_bars; i++) {
        json_t *b = json_array();
        json_array_append_new(b, json_real(s->course->bar[i].x));
        json_array_append_new(b, json_real(s->course->bar[i].y));
        json_array_append_new(bars, b);
    }
    int attempted = 0;
    for (int i = 0; i < s->leaps->n; i++) {
        json_array_append_new(leaps, leap_json(&s->leaps->leap[i]));
        attempted++;
    }
    json_object_set_new(o, "course", json_string(s->course->name));
    json_object_set_new(o, "bars", bars);
    json_object_set_new(o, "catch_tol_m", json_real(s->o->catch_tol));
    json_object_set_new(o, "period_s", json_real(s->o->period));
    json_object_set_new(o, "substeps", json_integer(s->o->substeps));
    json_object_set_new(o, "seed", json_integer((json_int_t)s->o->sens.seed));
    json_object_set_new(o, "noise_angle", json_real(s->o->sens.noise_angle));
    json_object_set_new(o, "noise_rate", json_real(s->o->sens.noise_rate));
    json_object_set_new(o, "latency_s", json_real(s->o->sens.latency_s));
    json_object_set_new(o, "plant_file", s->o->plant ? json_string(s->o->plant) : json_null());
    json_object_set_new(o, "plant", plant_json(&s->o->rob, &s->o->sens));
    json_object_set_new(o, "firmware_estimates", estimates_json(s->beh, s->id_grip));
    json_object_set_new(o, "rejected", s->rejected ? json_string(s->rejected) : json_null());
    json_object_set_new(o, "leaps", leaps);
    json_object_set_new(o, "leaps_attempted", json_integer(attempted));
    json_object_set_new(o, "leaps_caught", json_integer(sil_leaps_caught(s->leaps)));
    json_object_set_new(o, "phase_at_end", json_string(sil_phase_name(s->phase)));
    json_object_set_new(o, "fault_at_end", json_string(sil_fault_name(s->fault)));
    json_object_set_new(o, "holding_bar", json_integer(s->holding_bar));
    json_object_set_new(o, "stop_reason", json_string(s->stop_reason));
    json_object_set_new(o, "sim_time_s", json_real(s->sim_t));
    json_object_set_new(o, "wall_time_s", json_real(s->wall_s));
    json_object_set_new(o, "realtime_factor", s->wall_s > 0 ? json_real(s->sim_t / s->wall_s) : json_null());
    json_object_set_new(o, "cpu_time_s", json_real(s->cpu_s));
    json_object_set_new(o, "cpu_realtime_factor", s->cpu_s > 0 ? json_real(s->sim_t / s->cpu_s) : json_null());
    if (s->o->summary) {
        if (json_dump_file(o, s->o->summary, JSON_INDENT(2) | JSON_REAL_PRECISION(10)) != 0)
            fprintf(stderr, "ricochet-sil: cannot write %s\n", s->o->summary);
    }
    json_decref(o);
}

static void print_leap(const sil_leap_t *lp)
{
    printf("leap %d: bar %d -> %d (d %.3f, h %.3f): %s", lp->index, lp->from_bar, lp->to_bar, lp->plan_d,
           lp->plan_h, lp->outcome);
    if (isfinite(lp->miss_m)) printf(", miss %.1f mm", lp->miss_m * 1e3);
    if (lp->caught) printf(", catch speed %.2f m/s, flight %.3f s", lp->catch_speed, lp->t_catch - lp->t_release);
    if (lp->released) printf(", pump %.2f s", lp->t_release - lp->t_arm);
    printf(", peak torque %.1f N m, %s\n", lp->peak_torque, sil_phase_name(lp->phase_end));
}

int main(int argc, char **argv)
{
    opts_t o;
    if (!parse(argc, argv, &o)) return EXIT_USAGE;

    /* Plans first: read and decode each through the firmware's own decoder, before anything moves. */
    static uint8_t pbuf[MAX_PLANS][RC_PLAN_MAX_BYTES + 1];
    static size_t plen[MAX_PLANS];
    static rc_plan_t pdec[MAX_PLANS];
    char why[300];
    const char *rejected = NULL;
    for (int i = 0; i < o.n_plans; i++) {
        if (!read_file(o.plan[i], pbuf[i], sizeof pbuf[i], &plen[i])) {
            fprintf(stderr, "ricochet-sil: cannot read plan %s\n", o.plan[i]);
            return EXIT_USAGE;
        }
    }

    sil_course_t course;
    if (o.course) {
        if (!sil_course_load(o.course, &course, why, sizeof why)) {
            fprintf(stderr, "ricochet-sil: course rejected: %s\n", why);
            return EXIT_USAGE;
        }
    } else {
        /* no course: bar A and the bar the first plan is for */
        rc_plan_t p0;
        if (o.n_plans > 0 && rc_plan_decode(pbuf[0], plen[0], &p0) == RC_OK) sil_course_pair(&course, p0.d, p0.h);
        else sil_course_pair(&course, 2.5, 0.0);
    }
    if (o.n_plans > course.n_bars - 1) {
        snprintf(why, sizeof why, "%d plans for a course of %d leaps", o.n_plans, course.n_bars - 1);
        rejected = why;
    }
    for (int i = 0; i < o.n_plans && !rejected; i++) {
        rc_result_t r = rc_plan_decode(pbuf[i], plen[i], &pdec[i]);
        double d = course.bar[i + 1].x - course.bar[i].x, h = course.bar[i + 1].y - course.bar[i].y;
        if (r != RC_OK) {
            snprintf(why, sizeof why, "plan %s rejected: %s", o.plan[i], result_name(r));
            rejected = why;
        } else if (fabs(pdec[i].d - d) > 1e-3 || fabs(pdec[i].h - h) > 1e-3) {
            snprintf(why, sizeof why, "plan %s is for d = %.3f, h = %.3f but gap %d of the course is d = %.3f, "
                     "h = %.3f", o.plan[i], pdec[i].d, pdec[i].h, i, d, h);
            rejected = why;
        }
    }

    static sil_plant_t plant;
    if (!sil_plant_init(&plant, &o.rob, course.bar, course.n_bars, o.period / o.substeps, o.catch_tol)) {
        fprintf(stderr, "ricochet-sil: plant setup failed\n");
        return EXIT_USAGE;
    }
    sil_plant_hang(&plant, RC_GRIP_A, 0, o.theta1_0, o.theta2_0, 0, 0);

    static rc_fw_t fw;
    rc_config_t cfg;
    rc_config_default(&cfg);
    cfg.period = (float)o.period;
    rc_result_t ir = rc_fw_init(&fw, &cfg);
    if (ir != RC_OK) {
        fprintf(stderr, "ricochet-sil: firmware init refused the configuration: %s\n", result_name(ir));
        return EXIT_USAGE;
    }

    sil_bus_t *bus = NULL;
    if (o.bus) {
#ifdef SIL_HAVE_BUS
        char berr[200];
        bus = sil_bus_open(o.bus, berr, sizeof berr);
        if (!bus) { fprintf(stderr, "ricochet-sil: --bus %s: %s\n", o.bus, berr); return EXIT_USAGE; }
#else
        fprintf(stderr, "ricochet-sil: built without a CAN endpoint (sil/bus.c), --bus unavailable\n");
        return EXIT_USAGE;
#endif
    }
    sil_hal_bind(&plant, &o.sens, bus, o.period);

    sil_log_t lg = { 0 };
    if (o.log && !sil_log_open(&lg, o.log, o.log_every)) {
        fprintf(stderr, "ricochet-sil: cannot write %s\n", o.log);
        return EXIT_USAGE;
    }
    sil_leaps_t leaps;
    sil_leaps_init(&leaps, o.settle);

    const char *stop = "duration";
    int next_plan = 0, model_grip = RC_GRIP_A, last_bar = 0;
    uint32_t last_armed = 0;
    int id_grip = RC_GRIP_A;   /* frame of the last identification solve (it runs while pumping) */
    rc_ident_est_t id_seen = fw.beh.id_est;
    double t_stop_after = INFINITY, wall0 = wall_now(), cpu0 = cpu_now();
    /* --realtime paces the loop at 1x until the first plan is armed: the host's download then takes its real time
     * in the simulated clock too (at 20x, a 70 ms download was 1.4 s of the robot hanging before its first
     * leap), then at FACTOR */
    double paced_wall = 0.0, paced_t = 0.0;
    bool first_armed = false;
    long n_ticks = (long)ceil(o.duration / o.period - 1e-9);
    long k;
    if (rejected) { stop = "plan rejected"; n_ticks = 0; }
    for (k = 0; k < n_ticks; k++) {
        double t = k * o.period;
        rc_inputs_t in;
        rc_outputs_t out;
        rc_hal_read(&in);

        /* --plan: load and arm through the CAN download's door, in a safe phase (HANG, or SWING after a catch) */
        sil_leap_t *cur = sil_leaps_current(&leaps);
        if (next_plan < o.n_plans) {
            bool ready = next_plan == 0 ? true
                       : cur && cur->caught && rc_fw_phase(&fw) == RC_PHASE_SWING && t - cur->t_catch >= o.dwell;
            if (ready) {
                uint32_t id = 0, crc = 0;
                rc_result_t r = rc_fw_load_plan(&fw, pbuf[next_plan], plen[next_plan], &id, &crc);
                if (r == RC_OK) r = rc_fw_arm(&fw, id);
                if (r == RC_OK) next_plan++;
                else if (r != RC_ERR_PHASE || t > 5.0 + (cur ? cur->t_catch : 0.0)) {
                    snprintf(why, sizeof why, "plan %s rejected by the firmware: %s", o.plan[next_plan],
                             result_name(r));
                    rejected = why;
                    stop = "plan rejected";
                    break;
                }
            }
        }

        rc_fw_step(&fw, &in, &out);
        if (id_changed(&id_seen, &fw.beh.id_est)) {   /* solved this tick */
            id_seen = fw.beh.id_est;
            id_grip = fw.beh.holding;
        }
        /* a new leap whenever a plan becomes armed (the store disarms after each leap, so a reused id counts) */
        if (fw.tel.armed_plan_id != 0 && fw.tel.armed_plan_id != last_armed) {
            const rc_plan_t *ap = rc_plan_store_armed(&fw.plans);
            int from = plant.hold_bar[0] >= 0 ? plant.hold_bar[0] : plant.hold_bar[1];
            int grip = plant.hold_bar[0] >= 0 ? 0 : 1;
            if (from < 0) from = last_bar;
            sil_tick_t tk = { .t = t, .plant = &plant, .phase = rc_fw_phase(&fw), .fault = rc_fw_fault(&fw),
                              .release_err = fw.tel.release_err, .correction = fw.tel.correction };
            sil_leap_t *open_leap = sil_leaps_current(&leaps);
            if (open_leap && open_leap->ended) open_leap = NULL;
            sil_leaps_begin(&leaps, &tk, fw.tel.armed_plan_id, ap ? ap->d : NAN, ap ? ap->h : NAN, from,
                            from + 1 < course.n_bars ? from + 1 : -1, grip);
            if (open_leap && !o.quiet) print_leap(open_leap);   /* closed by this arming */
        }
        last_armed = fw.tel.armed_plan_id;
        rc_hal_write(&out);
        bool released = plant.released[0] || plant.released[1];
        if (released && sil_leaps_current(&leaps) && !sil_leaps_current(&leaps)->ended) {
            sil_leap_t *rl = sil_leaps_current(&leaps);
            rl->have_start = true;
            rl->e_plan = fw.beh.leap.e_pump;
            rl->e_start = fw.beh.e_start;
        }

        sil_catch_t ev = { 0 };
        for (int s = 0; s < o.substeps; s++) {
            sil_plant_step(&plant);
            if (plant.ev.caught && !ev.caught) ev = plant.ev;
        }
        sil_hal_tick();

        sil_meas_t m;
        sil_plant_measure(&plant, &m);
        int holding = plant.hold_bar[0] >= 0 ? 0 : plant.hold_bar[1] >= 0 ? 1 : -1;
        if (holding >= 0) { model_grip = holding; last_bar = plant.hold_bar[holding]; }
        double e_rest = m.energy - rest_energy(&plant, model_grip, last_bar);
        float fb[10];
        const bool in_flight = rc_fw_phase(&fw) == RC_PHASE_FLIGHT;
        if (in_flight) flight_belief(&fw.beh, &plant, m.H, m.t, fb);
        sil_tick_t tk = { .t = m.t, .plant = &plant, .m = &m, .phase = rc_fw_phase(&fw), .fault = rc_fw_fault(&fw),
                          .release_err = fw.tel.release_err, .correction = fw.tel.correction,
                          .flight_belief = in_flight ? fb : NULL, .released = released, .caught = ev.caught, .catch_grip = ev.grip, .catch_bar = ev.bar,
                          .catch_dist = ev.dist, .catch_speed = ev.speed, .energy_rest = e_rest };
        sil_leap_t *before = sil_leaps_current(&leaps);
        bool was_ended = before ? before->ended : true;
        sil_leaps_update(&leaps, &tk);
        if (before && !was_ended && before->ended) {
            if (!o.quiet) print_leap(before);
            if (!before->caught) t_stop_after = fmin(t_stop_after, m.t + AFTER_MISS_S);
        }

        sil_log_row_t row = { .t = m.t, .phase = tk.phase, .fault = tk.fault, .leap = leaps.n - 1,
                              .holding = holding, .bar = holding >= 0 ? plant.hold_bar[holding] : -1,
                              .model_grip = model_grip, .m = &m, .tau_cmd = out.tau, .tau = plant.tau_applied,
                              .grip_closed = { sil_plant_jaws_closed(&plant, 0), sil_plant_jaws_closed(&plant, 1) },
                              .on_bar = { plant.hold_bar[0] >= 0, plant.hold_bar[1] >= 0 }, .energy_rest = e_rest };
        sil_log_write(&lg, &row);

        /* stop rules */
        sil_leap_t *lp = sil_leaps_current(&leaps);
        if (o.until_phase >= 0 && tk.phase == o.until_phase) { stop = "until-phase"; k++; break; }
        if (m.t >= t_stop_after) { stop = "leap missed"; k++; break; }
        if (o.n_plans > 0 && next_plan == o.n_plans && lp && lp->ended && lp->caught && lp->index == leaps.n - 1
            && leaps.n == o.n_plans) { stop = "plans done"; k++; break; }
        if (!o.n_plans && lp && lp->ended && lp->caught && lp->to_bar == course.n_bars - 1) {
            stop = "course done"; k++; break;
        }
        double low = course.bar[0].y;
        for (int i = 1; i < course.n_bars; i++) low = fmin(low, course.bar[i].y);
        if (holding < 0 && m.com.y < low - 10.0) { stop = "falling"; k++; break; }

        if (o.realtime > 0) {
            first_armed = first_armed || fw.tel.armed_plan_id != 0 || fw.tel.leaps_done > 0;
            paced_wall += (m.t - paced_t) / (first_armed ? o.realtime : 1.0);
            paced_t = m.t;
            double lag = paced_wall - (wall_now() - wall0);
            if (lag > 0) {
                struct timespec ts = { (time_t)lag, (long)((lag - floor(lag)) * 1e9) };
                nanosleep(&ts, NULL);
            }
        }
    }
    double wall = wall_now() - wall0, cpu = cpu_now() - cpu0;
    sil_leap_t *lp = sil_leaps_current(&leaps);
    if (lp && !lp->ended) {
        sil_meas_t m;
        sil_plant_measure(&plant, &m);
        sil_tick_t tk = { .t = m.t, .plant = &plant, .m = &m, .phase = rc_fw_phase(&fw), .fault = rc_fw_fault(&fw),
                          .release_err = fw.tel.release_err, .correction = fw.tel.correction };
        /* the run ended inside a leap: caught-but-short settle keeps its catch, anything else is not a catch */
        char w[96];
        snprintf(w, sizeof w, "%s before the leap finished", stop);
        lp->held = lp->held && plant.hold_bar[1 - lp->grip] == lp->to_bar;
        sil_leaps_update(&leaps, &tk);
        if (!lp->ended) {
            lp->ended = false;
            lp->t_end = m.t;
            lp->phase_end = tk.phase;
            lp->fault_end = tk.fault;
            memcpy(lp->release_err, fw.tel.release_err, sizeof lp->release_err);
            lp->correction = fw.tel.correction;
            if (lp->caught) {
                lp->settle_s = m.t - lp->t_catch;
                lp->stable = false;   /* not watched for the whole settle window */
            } else if (lp->released) lp->miss_m = lp->closest_m;
            snprintf(lp->outcome, sizeof lp->outcome, "%s", w);
            lp->ended = true;
        }
        if (!o.quiet) print_leap(lp);
    }
    if (rejected) fprintf(stderr, "ricochet-sil: %s; the robot stays hanging on bar 0\n", rejected);

    int holding = plant.hold_bar[0] >= 0 ? 0 : plant.hold_bar[1] >= 0 ? 1 : -1;
    summary_in_t si = { .o = &o, .course = &course, .leaps = &leaps, .rejected = rejected, .stop_reason = stop,
                        .phase = rc_fw_phase(&fw), .fault = rc_fw_fault(&fw),
                        .holding_bar = holding >= 0 ? plant.hold_bar[holding] : -1, .sim_t = k * o.period,
                        .wall_s = wall, .cpu_s = cpu, .beh = &fw.beh, .id_grip = id_grip };
    write_summary(&si);
    if (!o.quiet)
        printf("%d/%d leaps caught; %s at t = %.3f s (%s); %.0fx real time\n", sil_leaps_caught(&leaps), leaps.n,
               sil_phase_name(si.phase), si.sim_t, stop, wall > 0 ? si.sim_t / wall : 0.0);
    sil_log_close(&lg);
#ifdef SIL_HAVE_BUS
    if (bus) sil_bus_close(bus);
#endif
    sil_plant_free(&plant);
    if (rejected) return EXIT_REJECTED;
    return sil_leaps_caught(&leaps) == leaps.n ? EXIT_OK : EXIT_MISS;
}

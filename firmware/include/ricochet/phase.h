/* phase.h: the phase state machine and the behaviour it drives (hang, pump, take-off, flight, catch, swing,
 * faults). Transition table: docs/phases.md; control laws: docs/control.md. */
#ifndef RICOCHET_PHASE_H
#define RICOCHET_PHASE_H

#include <stdbool.h>
#include <stdint.h>
#include "ricochet/hal.h"
#include "ricochet/plan.h"
#include "ricochet/telemetry.h"
#include "ricochet/model.h"
#include "ricochet/control.h"
#include "ricochet/estimate.h"
#include "ricochet/ident.h"

struct rc_config_s;

typedef struct {
    int phase;                /* rc_phase_t */
    int fault;                /* rc_fault_t (latched until rc_phase_abort) */
    float period, catch_tol, sat_time_max;
    float grip_lead;          /* s: close command this long before the predicted catch (0: on the tip distance) */
    /* finding out the robot it has (docs/robustness.md): each gripper's closing time, measured by closing the
     * open gripper once while pumping (0: not measured, grip_lead is used; < 0: the test failed), and the IMU's
     * angle offset, from hanging still before the first leap */
    float jaw_time[2];
    float jaw_t_cmd;          /* when the running jaw test closed the open gripper (< 0: none running) */
    float imu_cal;            /* s of hanging still that calibrate the IMU offset (0: no calibration) */
    float imu_bias, bias_sum, t_still;
    float still_ms;               /* (rad/s)^2: the rates' mean square over STILL_TAU (calibrate_imu) */
    /* the accelerometer's calibration (hal.h acc_a): hanging from gripper a it sits at the pivot and reads gravity
     * alone, (-g cos phi_a, g sin phi_a), so each axis' gain and offset come from a regression over the swing */
    float acc_x0[2], acc_y0[2];   /* each axis' first sample (gravity's reading, the measured): the sums' origin */
    float acc_S[2][4];            /* sums of x, x^2, y, x y about that origin */
    long acc_n;
    float acc_gain[2], acc_off[2];/* measured = gain x true + off, set at each release */
    float acc_c[2];               /* the calibration's centroid (m/s^2): its errors turn the line about it */
    bool acc_refined;             /* a take-off from gripper b measured the calibration's errors (flight_acc) */
    bool acc_cal;                 /* calibrated: the flight uses the accelerometer */
    rc_acc_hang_t acc_hang;       /* the sensor's motion in the take-off from gripper b (control.h) */
    float mass;                   /* kg: the total mass the last flight's accelerometer implied (0: none yet) */
    /* the hanging robot identified from the swing (ident.h): rows while on a bar, a solve each second of
     * pumping; a trusted estimate replaces the models (both frames) and brings the shoulder friction's
     * compensation */
    rc_ident_t ident;
    rc_ident_est_t id_est;
    bool id_applied;
    int impact_hold;          /* ticks after a catch with no torque, the rates taken from the samples */
    float model_var;          /* relative variance of the flown model's A, C, P, Q (the flight's CoM scale) */
    /* the last over-the-bar energy computed for a plan's constraint (the endpoint and the phase machine both
     * check a newly armed plan in the same tick: one barrier scan, not two, keeps that tick within budget) */
    float bar_k, bar_b, bar_val;
    int bar_hold;
    bool bar_ok;
    bool id_apply;            /* a trusted estimate may replace the models (rc_config_t.id_apply) */
    float t_id;               /* last solve */
    float fric_cv, fric_cc;   /* shoulder friction compensated: N m s/rad, N m */
    float tau_motor, tau_mean;/* N m: the motor's torque as the estimator's model has it (the lagged command):
                               * at the last tick's end, and its mean over that tick */
    float age;                /* s: the last sample's age */
    int bias_n;
    bool bias_done;
    rc_model_t model[2];      /* [RC_GRIP_A]: hanging from gripper a (robot.json), [RC_GRIP_B]: swapped */
    int holding;              /* gripper on the bar (or, in flight, the one that let go) */
    rc_gains_t gains;
    rc_pump_cfg_t pump_cfg;
    rc_pump_t pump;
    float k, b;               /* swing constraint theta2 = k theta1 + b in use */
    float e_top;              /* J: the energy of standing on the bar: an unregulated swing goes over it */
    float e_cap;              /* J: hard cap of the pump in use */
    float e_start;            /* J: the pump's target, the energy the take-off starts from (the robot flown's) */
    float leap_barrier;       /* J: the over-the-bar energy of the leap's swing constraint */
    rc_to_start_t to_start;   /* the pass that finds e_start for the model flown (takeoff.c) */
    bool to_start_due;        /* a pass is to begin (a new leap or a new model) */
    bool to_start_known;      /* a pass has ended since the leap began (e_start is the robot flown's or stays) */
    /* the take-off entered on a forward swing (after a catch: the paper's landing posture is the next take-off
     * posture): the release the swing is heading for (the pass's R, I) steered by an offset on the table */
    bool rico_open;           /* the swing since the last catch has not turned back yet: one take-off on the way
                               * may be tried on it */
    bool rico;                /* this take-off was entered on the way (phase.c, rico_*) */
    bool rico_checked;        /* ... and its error was checked at the end of the steering */
    float rico_amp, rico_damp, rico_ddamp; /* rad, /s, /s^2: the steering's amplitude on its shape (second order
                                            * behind its command) */
    float rico_cmd;           /* rad: that command (held while the pass has no answer) */
    rc_bend_t rico_bend;      /* the table's bend from the posture the catch left onto it by RICO_END */
    float rico_err;           /* the release's z = theta10'^2 / 2 it heads for, relative to the plan's, less 1 */
    float t;                  /* time of this tick (the port's clock) */
    float t_phase;            /* when the present phase began */
    float blend_y0, blend_dy0, blend_t0, blend_tb; /* C1 handover offset on the swing constraint */
    bool blend_on;
    float sat_time;           /* s the torque has been at its limit */
    float th1_prev;           /* for unwrapping theta1 in flight */
    bool air;                 /* released and not caught */
    bool abort_pending;       /* abort asked in the air: honoured once on a bar */
    /* the leap in progress: what it needs of the plan is copied in, so the store may change under it */
    uint32_t plan_id;
    uint32_t checked_id, checked_crc; /* the armed plan checked on an earlier tick (the check and the start of a
                                       * leap take a tick each: the per-tick budget) */
    bool checked_ok;
    float checked_barrier;
    rc_plan_t leap;
    rc_table_t to_tab, fl_tab;
    rc_flight_t flight;
    float t_release;
    /* last leap, for telemetry */
    float release_err[4];
    float correction, pred_miss;
    uint8_t leaps_done;
    rc_est_t est;             /* the state estimate, sensor frame (estimate.h) */
    rc_joint_t js;            /* model-frame state of this tick, from the estimate */
    float energy;
    float tau;                /* model-frame torque command of this tick */
    /* landing: on a bar with enough energy to go over the top, the bounded energy-removing law (rc_land_torque)
     * instead of the natural constraint (whose theta2 = k theta1 + b jumps when theta1 wraps) */
    rc_land_cfg_t land_cfg;
    bool landing;
    float t_land;             /* when the present landing began (while landing), or the last one ended */
    float e_wrap[2];          /* J: least energy with link 1 pointing up (folded), per holding gripper */
} rc_behaviour_t;

/* Events the phase machine reports to its caller from one step. */
#define RC_EV_LEAP_DONE 0x01u  /* the armed plan has been used (caught or faulted): the store disarms it */
#define RC_EV_CAUGHT 0x02u     /* ... by a catch: a plan queued for the next bar is armed (rc_fw_arm) */

void rc_phase_init(rc_behaviour_t *b, float period, float catch_tol, float sat_time_max);
/* One tick. plan: the armed plan or NULL. Writes out->tau and out->grip_close, fills tel; returns RC_EV_* bits. */
unsigned rc_phase_step(rc_behaviour_t *b, const rc_plan_t *plan, const rc_inputs_t *in, rc_outputs_t *out,
                       rc_telemetry_t *tel);
bool rc_phase_can_arm(const rc_behaviour_t *b);   /* a safe phase: hanging or swinging */
bool rc_phase_can_load(const rc_behaviour_t *b);  /* a plan may be stored now (never during take-off or flight) */
void rc_phase_abort(rc_behaviour_t *b);           /* back to a safe swing or hang */

/* Whether the behaviour can fly this plan (beyond the store's range checks); reason in docs/phases.md. */
bool rc_phase_plan_ok(rc_behaviour_t *b, const rc_plan_t *plan);

#endif

/* plant_file.c: the plant file reader (plant_file.h). One table names every key, where it lands and its range,
 * so the reader, the error messages and docs/robustness.md's key list cannot drift apart. */
#include "plant_file.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

typedef struct {
    const char *key;
    double lo, hi;
    bool lo_open;              /* key > lo (masses, lengths) rather than key >= lo */
    double *(*field)(sil_robot_t *r, sil_sensor_opts_t *s);
    const char *what;
} plant_key_t;

#define FIELD(name, expr) static double *name(sil_robot_t *r, sil_sensor_opts_t *s) { (void)r; (void)s; return &(expr); }
FIELD(f_m1, r->m[0]) FIELD(f_l1, r->l[0]) FIELD(f_lc1, r->lc[0]) FIELD(f_I1, r->I[0])
FIELD(f_m2, r->m[1]) FIELD(f_l2, r->l[1]) FIELD(f_lc2, r->lc[1]) FIELD(f_I2, r->I[1])
FIELD(f_g, r->g) FIELD(f_tau, r->tau_max) FIELD(f_rate, r->rate_max) FIELD(f_qmax, r->q_max)
FIELD(f_sv, r->shoulder_viscous) FIELD(f_sc, r->shoulder_coulomb) FIELD(f_bv, r->bar_viscous)
FIELD(f_lag, r->motor_lag_s) FIELD(f_rip, r->torque_ripple) FIELD(f_grip, r->grip_close_s)
FIELD(f_lat, s->latency_s) FIELD(f_enc, s->encoder_counts) FIELD(f_in, s->imu_noise)
FIELD(f_irn, s->imu_rate_noise) FIELD(f_ib, s->imu_bias) FIELD(f_can, s->can_loss)
FIELD(f_an, s->imu_acc_noise) FIELD(f_abx, s->imu_acc_bias[0]) FIELD(f_aby, s->imu_acc_bias[1])
FIELD(f_asx, s->imu_acc_scale[0]) FIELD(f_asy, s->imu_acc_scale[1])

static const plant_key_t KEYS[] = {
    { "m1", 0, 100, true, f_m1, "kg" }, { "l1", 0, 10, true, f_l1, "m" }, { "lc1", 0, 10, true, f_lc1, "m" },
    { "I1", 0, 100, true, f_I1, "kg m^2" }, { "m2", 0, 100, true, f_m2, "kg" }, { "l2", 0, 10, true, f_l2, "m" },
    { "lc2", 0, 10, true, f_lc2, "m" }, { "I2", 0, 100, true, f_I2, "kg m^2" }, { "g", 0, 100, true, f_g, "m/s^2" },
    { "tau_max", 0, 1000, true, f_tau, "N m" }, { "rate_max", 0, 1000, true, f_rate, "rad/s" },
    { "theta2_max", 0, M_PI, true, f_qmax, "rad" },
    { "shoulder_viscous", 0, 10, false, f_sv, "N m s/rad" }, { "shoulder_coulomb", 0, 10, false, f_sc, "N m" },
    { "bar_viscous", 0, 10, false, f_bv, "N m s/rad" }, { "motor_lag_s", 0, 0.1, false, f_lag, "s" },
    { "torque_ripple", 0, 0.5, false, f_rip, "fraction" }, { "grip_close_s", 0, 0.1, false, f_grip, "s" },
    { "latency_s", 0, SIL_LATENCY_MAX * 1e-3, false, f_lat, "s" },
    { "encoder_counts_per_rev", 16, 16777216, false, f_enc, "counts" },
    { "imu_noise_rad", 0, 0.1, false, f_in, "rad" }, { "imu_rate_noise_rad_s", 0, 5, false, f_irn, "rad/s" },
    { "imu_bias_rad", -0.1, 0.1, false, f_ib, "rad" }, { "can_loss", 0, 0.5, false, f_can, "fraction" },
    { "imu_acc_noise_m_s2", 0, 5, false, f_an, "m/s^2" }, { "imu_acc_bias_x_m_s2", -2, 2, false, f_abx, "m/s^2" },
    { "imu_acc_bias_y_m_s2", -2, 2, false, f_aby, "m/s^2" },
    { "imu_acc_scale_x", -0.2, 0.2, false, f_asx, "fraction" }, { "imu_acc_scale_y", -0.2, 0.2, false, f_asy, "fraction" },
};
#define N_KEYS (sizeof KEYS / sizeof KEYS[0])

void sil_plant_defaults(sil_robot_t *r, sil_sensor_opts_t *s)
{
    sil_robot_from_params(r);
    memset(s, 0, sizeof *s);
}

bool sil_plant_file_load(const char *path, sil_robot_t *r_out, sil_sensor_opts_t *s_out, char *err, size_t n)
{
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    if (!root) { snprintf(err, n, "%s: %s (line %d)", path, je.text, je.line); return false; }
    bool ok = false;
    if (!json_is_object(root)) { snprintf(err, n, "%s: not a JSON object", path); goto out; }
    sil_robot_t r = *r_out;
    sil_sensor_opts_t s = *s_out;
    /* robot.json keeps lc2 from the shoulder; the plant measures each CoM from its own gripper */
    r.lc[1] = r.l[1] - r.lc[1];
    const char *k;
    json_t *v;
    json_object_foreach(root, k, v) {
        if (k[0] == '_') continue;
        if (strcmp(k, "version") == 0) {
            if (!json_is_integer(v) || json_integer_value(v) != 1) {
                snprintf(err, n, "%s: version must be 1", path);
                goto out;
            }
            continue;
        }
        const plant_key_t *key = NULL;
        for (size_t i = 0; i < N_KEYS && !key; i++)
            if (strcmp(KEYS[i].key, k) == 0) key = &KEYS[i];
        if (!key) { snprintf(err, n, "%s: unknown key '%s'", path, k); goto out; }
        if (!json_is_number(v)) { snprintf(err, n, "%s: %s must be a number (%s)", path, k, key->what); goto out; }
        double x = json_number_value(v);
        bool in = isfinite(x) && (key->lo_open ? x > key->lo : x >= key->lo) && x <= key->hi;
        if (!in) {
            snprintf(err, n, "%s: %s = %g must be %s %g and <= %g (%s)", path, k, x, key->lo_open ? ">" : ">=",
                     key->lo, key->hi, key->what);
            goto out;
        }
        if (strcmp(k, "encoder_counts_per_rev") == 0 && x != floor(x)) {
            snprintf(err, n, "%s: encoder_counts_per_rev = %g must be a whole number", path, x);
            goto out;
        }
        *key->field(&r, &s) = x;
    }
    if (!(r.lc[0] <= r.l[0]) || !(r.lc[1] <= r.l[1])) {
        snprintf(err, n, "%s: a link's CoM (lc1, lc2) must lie on the link (<= its length)", path);
        goto out;
    }
    /* back to the plant's frame; untouched link-2 geometry keeps its bits */
    if (json_object_get(root, "lc2") || json_object_get(root, "l2")) r.lc[1] = r.l[1] - r.lc[1];
    else r.lc[1] = r_out->lc[1];
    *r_out = r;
    *s_out = s;
    ok = true;
out:
    json_decref(root);
    return ok;
}

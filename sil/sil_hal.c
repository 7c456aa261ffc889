/* sil_hal.c: hal.h for the SIL (see sil_hal.h). The noise generator is our own (xorshift64* and Box-Muller) so a
 * seed gives the same noise on every machine and C library. */
#include "sil_hal.h"

#include <math.h>
#include <string.h>

#include "ricochet/hal.h"

typedef struct { double phi_a, dphi_a, q, dq, acc[2]; } sample_t;

static struct {
    sil_plant_t *plant;
    sil_bus_t *bus;
    sil_sensor_opts_t o;
    double period;
    uint64_t tick;
    uint64_t rng, rng_can;   /* separate streams: CAN loss never shifts the sensor noise */
    sample_t ring[SIL_LATENCY_MAX + 2];
    uint64_t n_samples;
    int lat_ticks;           /* whole periods of the sample age */
    double lat_frac;         /* and the fraction of one more */
    double enc_step, q_enc_prev;
    bool have_enc_prev;
} hal;

static double uniform01(uint64_t *st)
{
    /* xorshift64*: top 53 bits -> (0, 1) */
    *st ^= *st >> 12;
    *st ^= *st << 25;
    *st ^= *st >> 27;
    uint64_t r = *st * 2685821657736338717ull;
    return ((double)(r >> 11) + 0.5) / 9007199254740992.0;
}

static double gauss(void)
{
    double u = uniform01(&hal.rng), v = uniform01(&hal.rng);
    return sqrt(-2.0 * log(u)) * cos(2.0 * M_PI * v);
}

static bool can_lost(void) { return hal.o.can_loss > 0.0 && uniform01(&hal.rng_can) < hal.o.can_loss; }

void sil_hal_bind(sil_plant_t *plant, const sil_sensor_opts_t *opts, sil_bus_t *bus, double period)
{
    memset(&hal, 0, sizeof hal);
    hal.plant = plant;
    hal.bus = bus;
    hal.o = *opts;
    hal.period = period;
    double a = hal.o.latency_s > 0.0 ? hal.o.latency_s / period : 0.0;
    /* a whole number of periods within a part in 1e9 is that number exactly (no blend, as a tick latency was) */
    double whole = floor(a + 1e-9);
    hal.lat_ticks = (int)whole;
    hal.lat_frac = a - whole > 1e-9 ? a - whole : 0.0;
    if (hal.lat_ticks > SIL_LATENCY_MAX) { hal.lat_ticks = SIL_LATENCY_MAX; hal.lat_frac = 0.0; }
    hal.enc_step = hal.o.encoder_counts > 0.0 ? 2.0 * M_PI / hal.o.encoder_counts : 0.0;
    hal.rng = opts->seed ^ 0x9E3779B97F4A7C15ull;
    if (hal.rng == 0) hal.rng = 1;
    hal.rng_can = opts->seed ^ 0xD1B54A32D192ED03ull;
    if (hal.rng_can == 0) hal.rng_can = 1;
}

void sil_hal_tick(void) { hal.tick++; }

void rc_hal_read(rc_inputs_t *in)
{
    sil_meas_t m;
    sil_plant_measure(hal.plant, &m);
    sample_t s = { m.phi_a, m.dphi_a, m.q, m.dq, { m.acc_a[0], m.acc_a[1] } };
    if (hal.o.noise_angle > 0.0 || hal.o.noise_rate > 0.0) {
        s.phi_a += hal.o.noise_angle * gauss();
        s.q += hal.o.noise_angle * gauss();
        s.dphi_a += hal.o.noise_rate * gauss();
        s.dq += hal.o.noise_rate * gauss();
    }
    /* latency: the sample taken lat_ticks (+ lat_frac) periods ago (the oldest one we have at the start) */
    const int n = SIL_LATENCY_MAX + 2;
    hal.ring[hal.n_samples % (uint64_t)n] = s;
    hal.n_samples++;
    uint64_t back = (uint64_t)hal.lat_ticks < hal.n_samples ? (uint64_t)hal.lat_ticks : hal.n_samples - 1;
    sample_t d = hal.ring[(hal.n_samples - 1 - back) % (uint64_t)n];
    if (hal.lat_frac > 0.0 && back + 1 < hal.n_samples) {
        const sample_t *o = &hal.ring[(hal.n_samples - 2 - back) % (uint64_t)n];
        const double f = hal.lat_frac;
        d.phi_a += f * (o->phi_a - d.phi_a);
        d.dphi_a += f * (o->dphi_a - d.dphi_a);
        d.q += f * (o->q - d.q);
        d.dq += f * (o->dq - d.dq);
        for (int i = 0; i < 2; i++) d.acc[i] += f * (o->acc[i] - d.acc[i]);
    }
    /* the IMU (link a): noise and bias on its angle, noise on its rate */
    if (hal.o.imu_noise > 0.0) d.phi_a += hal.o.imu_noise * gauss();
    if (hal.o.imu_rate_noise > 0.0) d.dphi_a += hal.o.imu_rate_noise * gauss();
    d.phi_a += hal.o.imu_bias;
    /* its accelerometer: a gain error, a constant offset and noise on each axis */
    for (int i = 0; i < 2; i++) {
        d.acc[i] *= 1.0 + hal.o.imu_acc_scale[i];
        if (hal.o.imu_acc_noise > 0.0) d.acc[i] += hal.o.imu_acc_noise * gauss();
        d.acc[i] += hal.o.imu_acc_bias[i];
    }
    /* the shoulder encoder: whole counts; the port differentiates them for the rate */
    if (hal.enc_step > 0.0) {
        double qe = hal.enc_step * floor(d.q / hal.enc_step + 0.5);
        d.dq = hal.have_enc_prev ? (qe - hal.q_enc_prev) / hal.period : 0.0;
        hal.q_enc_prev = qe;
        hal.have_enc_prev = true;
        d.q = qe;
    }

    memset(in, 0, sizeof *in);
    in->t = (float)((double)hal.tick * hal.period);
    in->sample_age = (float)hal.o.latency_s;   /* what a real port knows about its own sensors */
    in->phi_a = (float)d.phi_a;
    in->dphi_a = (float)d.dphi_a;
    in->q = (float)d.q;
    in->dq = (float)d.dq;
    in->acc_a[0] = (float)d.acc[0];
    in->acc_a[1] = (float)d.acc[1];
    in->acc_ok = true;
    for (int i = 0; i < 2; i++) {
        in->grip_closed[i] = sil_plant_jaws_closed(hal.plant, i);
        in->grip_on_bar[i] = hal.plant->hold_bar[i] >= 0;
    }
    in->sensors_ok = true;
    in->overrun = false;
#ifdef SIL_HAVE_BUS
    if (hal.bus) {
        int k = sil_bus_recv(hal.bus, in->rx, RC_CAN_RX_MAX), kept = 0;
        for (int i = 0; i < k; i++)
            if (!can_lost()) in->rx[kept++] = in->rx[i];
        in->n_rx = (uint8_t)kept;
    }
#endif
}

void rc_hal_write(const rc_outputs_t *out)
{
    sil_plant_set_torque(hal.plant, out->tau);
    for (int i = 0; i < 2; i++) sil_plant_set_grip(hal.plant, i, out->grip_close[i]);
#ifdef SIL_HAVE_BUS
    if (hal.bus && out->n_tx > 0) {
        rc_can_frame_t tx[RC_CAN_TX_MAX];
        int n = 0;
        for (int i = 0; i < out->n_tx && i < RC_CAN_TX_MAX; i++)
            if (!can_lost()) tx[n++] = out->tx[i];
        if (n > 0) sil_bus_send(hal.bus, tx, n);
    }
#endif
}

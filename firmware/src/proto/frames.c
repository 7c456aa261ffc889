/* frames.c: the C mirror of firmware/config/ricochet.dbc (checked against it by tests/python/test_protocol_dbc.py)
 * and the table-driven little-endian signal codec. */
#include <math.h>
#include "ricochet/can_frames.h"

#define U8(n, start) { n, start, 8, false, 1.0f, 0.0f, 0.0f, 255.0f }

static const rc_can_sig_t command[] = {
    { "opcode", 0, 8, false, 1.0f, 0.0f, 1.0f, 5.0f },
    { "seq", 8, 8, false, 1.0f, 0.0f, 0.0f, 255.0f },
    { "plan_id", 16, 32, false, 1.0f, 0.0f, 0.0f, 4294967295.0f },
    { "reserved", 48, 16, false, 1.0f, 0.0f, 0.0f, 0.0f },
};
static const rc_can_sig_t cmd_ack[] = {
    U8("opcode", 0),
    { "seq", 8, 8, false, 1.0f, 0.0f, 0.0f, 255.0f },
    { "result", 16, 8, false, 1.0f, 0.0f, 0.0f, 12.0f },
    { "phase", 24, 8, false, 1.0f, 0.0f, 0.0f, 6.0f },
    { "plan_id", 32, 32, false, 1.0f, 0.0f, 0.0f, 4294967295.0f },
};
static const rc_can_sig_t plan_ack[] = {
    { "plan_id", 0, 32, false, 1.0f, 0.0f, 1.0f, 4294967295.0f },
    { "crc", 32, 32, false, 1.0f, 0.0f, 0.0f, 4294967295.0f },
};
static const rc_can_sig_t plan_reject[] = {
    { "reason", 0, 8, false, 1.0f, 0.0f, 1.0f, 12.0f },
    { "phase", 8, 8, false, 1.0f, 0.0f, 0.0f, 6.0f },
    { "length", 16, 16, false, 1.0f, 0.0f, 0.0f, 65535.0f },
    { "plan_id", 32, 32, false, 1.0f, 0.0f, 0.0f, 4294967295.0f },
};
static const rc_can_sig_t status[] = {
    { "phase", 0, 8, false, 1.0f, 0.0f, 0.0f, 6.0f },
    { "fault", 8, 8, false, 1.0f, 0.0f, 0.0f, 5.0f },
    { "holding", 16, 8, false, 1.0f, 0.0f, 0.0f, 1.0f },
    { "leaps_done", 24, 8, false, 1.0f, 0.0f, 0.0f, 255.0f },
    { "armed_plan_id", 32, 32, false, 1.0f, 0.0f, 0.0f, 4294967295.0f },
};
static const rc_can_sig_t tel_angles[] = {
    { "theta1", 0, 16, true, 0.001f, 0.0f, -32.768f, 32.767f },
    { "theta2", 16, 16, true, 0.001f, 0.0f, -32.768f, 32.767f },
    { "dtheta1", 32, 16, true, 0.01f, 0.0f, -327.68f, 327.67f },
    { "dtheta2", 48, 16, true, 0.01f, 0.0f, -327.68f, 327.67f },
};
static const rc_can_sig_t tel_drive[] = {
    { "energy", 0, 16, true, 0.01f, 0.0f, -327.68f, 327.67f },
    { "tau", 16, 16, true, 0.01f, 0.0f, -327.68f, 327.67f },
    { "pred_miss", 32, 16, false, 0.001f, 0.0f, 0.0f, 65.535f },
    { "correction", 48, 16, true, 0.001f, 0.0f, -32.768f, 32.767f },
};
static const rc_can_sig_t tel_release[] = {
    { "err_theta1", 0, 16, true, 0.001f, 0.0f, -32.768f, 32.767f },
    { "err_theta2", 16, 16, true, 0.001f, 0.0f, -32.768f, 32.767f },
    { "err_dtheta1", 32, 16, true, 0.001f, 0.0f, -32.768f, 32.767f },
    { "err_dtheta2", 48, 16, true, 0.001f, 0.0f, -32.768f, 32.767f },
};
static const rc_can_sig_t tel_ident[] = {
    { "A", 0, 16, false, 0.0001f, 0.0f, 0.0f, 6.5535f },
    { "C", 16, 16, false, 0.0001f, 0.0f, 0.0f, 6.5535f },
    { "P", 32, 16, false, 0.0001f, 0.0f, 0.0f, 6.5535f },
    { "Q", 48, 16, false, 0.0001f, 0.0f, 0.0f, 6.5535f },
};
static const rc_can_sig_t tel_ident_fit[] = {
    { "rows", 0, 16, false, 1.0f, 0.0f, 0.0f, 65535.0f },
    { "resid_rel", 16, 16, false, 0.0001f, 0.0f, 0.0f, 6.5535f },
    { "se_rel", 32, 16, false, 1e-05f, 0.0f, 0.0f, 0.65535f },
    { "trusted", 48, 8, false, 1.0f, 0.0f, 0.0f, 1.0f },
    { "applied", 56, 8, false, 1.0f, 0.0f, 0.0f, 1.0f },
};
static const rc_can_sig_t isotp_pci[] = {
    { "pci_type", 4, 4, false, 1.0f, 0.0f, 0.0f, 3.0f },
};
static const rc_can_sig_t heartbeat[] = {
    U8("counter", 0),
    U8("proto_version", 8),
    U8("rx_errors", 16),
    U8("rx_ignored", 24),
    { "time_ms", 32, 32, false, 1.0f, 0.0f, 0.0f, 4294967295.0f },
};

#define MSG(name, id, cyc, tab) { name, id, 8, cyc, (uint8_t)(sizeof tab / sizeof tab[0]), tab }

const rc_can_msg_t rc_can_msgs[RC_MSG_COUNT] = {
    [RC_MSG_COMMAND] = MSG("Command", 0x100u, 0, command),
    [RC_MSG_CMD_ACK] = MSG("CmdAck", 0x110u, 0, cmd_ack),
    [RC_MSG_PLAN_ACK] = MSG("PlanAck", 0x120u, 0, plan_ack),
    [RC_MSG_PLAN_REJECT] = MSG("PlanReject", 0x130u, 0, plan_reject),
    [RC_MSG_STATUS] = MSG("Status", 0x140u, 10, status),
    [RC_MSG_TEL_ANGLES] = MSG("TelAngles", 0x150u, 10, tel_angles),
    [RC_MSG_TEL_DRIVE] = MSG("TelDrive", 0x160u, 10, tel_drive),
    [RC_MSG_TEL_RELEASE] = MSG("TelRelease", 0x170u, 100, tel_release),
    [RC_MSG_TEL_IDENT] = MSG("TelIdent", 0x180u, 100, tel_ident),
    [RC_MSG_TEL_IDENT_FIT] = MSG("TelIdentFit", 0x190u, 100, tel_ident_fit),
    [RC_MSG_ISOTP_FROM_ROBOT] = MSG("IsoTpFromRobot", 0x580u, 0, isotp_pci),
    [RC_MSG_ISOTP_TO_ROBOT] = MSG("IsoTpToRobot", 0x600u, 0, isotp_pci),
    [RC_MSG_HEARTBEAT] = MSG("Heartbeat", 0x700u, 100, heartbeat),
};

static uint64_t load_le(const uint8_t d[8])
{
    uint64_t v = 0;
    for (int i = 7; i >= 0; i--)
        v = (v << 8) | d[i];
    return v;
}

static void store_le(uint8_t d[8], uint64_t v)
{
    for (int i = 0; i < 8; i++) {
        d[i] = (uint8_t)v;
        v >>= 8;
    }
}

static uint64_t mask_of(unsigned len)
{
    return len >= 64u ? ~(uint64_t)0 : (((uint64_t)1 << len) - 1u);
}

int64_t rc_can_get_raw(const uint8_t data[8], const rc_can_sig_t *s)
{
    const uint64_t m = mask_of(s->len);
    const uint64_t u = (load_le(data) >> s->start) & m;
    if (s->is_signed && (u >> (s->len - 1u)) & 1u)
        return (int64_t)u - (int64_t)(m + 1u);
    return (int64_t)u;
}

uint64_t rc_can_word(const uint8_t data[8]) { return load_le(data); }
void rc_can_store(uint8_t data[8], uint64_t w) { store_le(data, w); }

uint64_t rc_can_pack(uint64_t w, const rc_can_sig_t *s, int64_t raw)
{
    const uint64_t m = mask_of(s->len);
    return (w & ~(m << s->start)) | (((uint64_t)raw & m) << s->start);
}

void rc_can_put_raw(uint8_t data[8], const rc_can_sig_t *s, int64_t raw)
{
    store_le(data, rc_can_pack(load_le(data), s, raw));
}

/* lroundf (half away from zero), without the library call (telemetry packs a dozen signals a tick: the tick
 * budget). |x| >= 2^23 is a whole number already; below, x less its truncation is exact. */
static int64_t round_half_away(float x)
{
    if (!(fabsf(x) < 8388608.0f))
        return (int64_t)x;
    const float t = (float)(int32_t)x, d = x - t;
    return (int64_t)t + (d >= 0.5f ? 1 : (d <= -0.5f ? -1 : 0));
}

/* Raw bounds of the physical range (exact for this protocol's scales: the ranges are whole raw counts). */
static int64_t raw_lo(const rc_can_sig_t *s) { return round_half_away((s->min - s->offset) / s->scale); }
static int64_t raw_hi(const rc_can_sig_t *s)
{
    if (s->len == 32u && !s->is_signed && s->scale == 1.0f)
        return (int64_t)0xFFFFFFFFu;   /* float cannot hold 2^32 - 1 exactly */
    return round_half_away((s->max - s->offset) / s->scale);
}

int64_t rc_can_phys_to_raw(const rc_can_sig_t *s, float v)
{
    if (isnan(v))
        return 0;
    const float r = (v - s->offset) / s->scale;
    const int64_t lo = raw_lo(s), hi = raw_hi(s);
    return r <= (float)lo ? lo : r >= (float)hi ? hi : round_half_away(r);
}

void rc_can_put_phys(uint8_t data[8], const rc_can_sig_t *s, float v)
{
    rc_can_put_raw(data, s, rc_can_phys_to_raw(s, v));
}

float rc_can_get_phys(const uint8_t data[8], const rc_can_sig_t *s)
{
    return (float)rc_can_get_raw(data, s) * s->scale + s->offset;
}

bool rc_can_raw_in_range(const rc_can_sig_t *s, int64_t raw)
{
    return raw >= raw_lo(s) && raw <= raw_hi(s);
}

/* plan.c: the plan container decoder (docs/plan-container.md, the one place the layout is defined) and the
 * two-slot plan store. A container is checked completely against the raw bytes before anything is written,
 * so a rejected plan leaves the store exactly as it was. */
#include <math.h>
#include "ricochet/plan.h"
#include "ricochet/crc32.h"
#include "robot_params.h"

#define PI_F 3.14159265358979f
#define THETA2_MAX_F ((float)RC_ROBOT_THETA2_MAX)
#define RATE_MAX_F ((float)RC_ROBOT_RATE_MAX)

/* Header offsets, as in the document's table. */
enum {
    OFF_MAGIC = 0, OFF_VERSION = 4, OFF_LENGTH = 6, OFF_ID = 8, OFF_NTO = 12, OFF_NFL = 13, OFF_FLAGS = 14,
    OFF_RESERVED = 15, OFF_FLOATS = 16, N_HEADER_FLOATS = 16, OFF_TABLES = 80
};

static uint32_t rd_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static uint16_t rd_u16(const uint8_t *p)
{
    return (uint16_t)((uint16_t)p[0] | ((uint16_t)p[1] << 8));
}

/* IEEE-754 binary32 from its little-endian bytes (the union is C99's sanctioned reinterpretation). */
static float rd_f32(const uint8_t *p)
{
    union { uint32_t u; float f; } v;
    v.u = rd_u32(p);
    return v.f;
}

static bool in_range(float x, float lo, float hi)
{
    return x >= lo && x <= hi;
}

/* Header floats in container order with their documented ranges ([lo, hi], inclusive). */
typedef struct { float lo, hi; } range_t;
static const range_t header_range[N_HEADER_FLOATS] = {
    {0.5f, 10.0f},                    /* d */
    {-2.0f, 2.0f},                    /* h */
    {-2.0f, 2.0f},                    /* k */
    {-1.0f, 1.0f},                    /* b */
    {0.0f, 200.0f},                   /* e_pump */
    {-PI_F, PI_F},                    /* theta1_to */
    {-PI_F, PI_F},                    /* theta10 (and > theta1_to, checked below) */
    {-THETA2_MAX_F, THETA2_MAX_F},    /* theta20 */
    {-30.0f, 30.0f},                  /* dtheta10 */
    {-RATE_MAX_F, RATE_MAX_F},        /* dtheta20 */
    {-2.0f * PI_F, 4.0f * PI_F},      /* theta1f */
    {-THETA2_MAX_F, THETA2_MAX_F},    /* theta2f */
    {0.05f, 3.0f},                    /* tf */
    {0.0f, 20.0f},                    /* v0 */
    {-0.5f * PI_F, 0.5f * PI_F},      /* beta0 */
    {-50.0f, 50.0f},                  /* H0 */
};

/* Every rule of the document, on the raw bytes, resumable: begin takes the header's checks that decide whether
 * the rest can be read at all; step sweeps the bytes in order (CRC, finiteness, ranges) so that the work can be
 * spread over ticks. The verdict ranks as the document says: CRC, then NaN, then RANGE, whatever their order in
 * the bytes. Writes nothing but *ck. */
void rc_plan_check_begin(rc_plan_check_t *ck, const uint8_t *buf, size_t len)
{
    *ck = (rc_plan_check_t){ 0 };
    ck->done = true;
    if (buf == NULL || len < OFF_FLOATS || len > RC_PLAN_MAX_BYTES) {
        ck->result = RC_ERR_LENGTH;
        return;
    }
    if (rd_u32(buf + OFF_MAGIC) != RC_PLAN_MAGIC) {
        ck->result = RC_ERR_MAGIC;
        return;
    }
    if (rd_u16(buf + OFF_VERSION) != RC_PLAN_VERSION) {
        ck->result = RC_ERR_VERSION;
        return;
    }
    const unsigned n_to = buf[OFF_NTO], n_fl = buf[OFF_NFL];
    const size_t expect = RC_PLAN_HEADER_BYTES + 8u * (n_to + n_fl) + 4u;
    if (rd_u16(buf + OFF_LENGTH) != len || expect != len) {
        ck->result = RC_ERR_LENGTH;
        return;
    }
    ck->len = (uint16_t)len;
    ck->n_takeoff = (uint8_t)n_to;
    ck->n_flight = (uint8_t)n_fl;
    ck->range = rd_u32(buf + OFF_ID) == 0u || n_to < 2u || n_to > RC_PLAN_TABLE_MAX || n_fl < 2u ||
                n_fl > RC_PLAN_TABLE_MAX || (buf[OFF_FLAGS] & ~(RC_PLAN_FLAG_C1 | RC_PLAN_FLAG_ON_THE_WAY)) != 0u || buf[OFF_RESERVED] != 0u;
    ck->result = RC_OK;
    ck->done = false;
}

/* The stretch of the container that starts at off and shares one range: the integer header (no float), one
 * header float, or one table. Returns its end; *lo, *hi its bounds. */
static size_t segment(const rc_plan_check_t *ck, size_t off, float *lo, float *hi)
{
    if (off < OFF_FLOATS)
        return OFF_FLOATS;
    if (off < OFF_TABLES) {
        const range_t *r = &header_range[(off - OFF_FLOATS) / 4u];
        *lo = r->lo;
        *hi = r->hi;
        return off + 4u;
    }
    const size_t j = (off - OFF_TABLES) / 4u, nt = ck->n_takeoff, nf = ck->n_flight;
    size_t end;
    float lim;
    if (j < nt) {
        end = nt, lim = THETA2_MAX_F;         /* to_theta2 */
    } else if (j < 2u * nt) {
        end = 2u * nt, lim = INFINITY;        /* to_slope: no documented bound beyond being finite */
    } else if (j < 2u * nt + nf) {
        end = 2u * nt + nf, lim = THETA2_MAX_F;   /* fl_theta2 */
    } else {
        end = 2u * (nt + nf), lim = RATE_MAX_F;   /* fl_dtheta2 */
    }
    *lo = -lim;
    *hi = lim;
    return OFF_TABLES + 4u * end;
}

bool rc_plan_check_step(rc_plan_check_t *ck, const uint8_t *buf, size_t max_bytes)
{
    if (ck->done)
        return true;
    const size_t body = ck->len - 4u;   /* the CRC covers bytes 0..len-5; floats end there too */
    size_t budget = max_bytes & ~(size_t)3u;
    while (ck->off < body && budget > 0u) {
        const size_t off = ck->off;
        float lo = 0.0f, hi = 0.0f;
        size_t end = segment(ck, off, &lo, &hi);
        if (end - off > budget)
            end = off + budget;
        ck->crc = rc_crc32_update(ck->crc, buf + off, end - off);
        if (off >= OFF_FLOATS) {
            for (size_t o = off; o < end; o += 4u) {
                const float x = rd_f32(buf + o);
                if (!isfinite(x))
                    ck->nan = true;
                else if (!in_range(x, lo, hi))
                    ck->range = true;
            }
        }
        budget -= end - off;
        ck->off = (uint16_t)end;
    }
    if (ck->off < body)
        return false;
    if (!(rd_f32(buf + 40) > rd_f32(buf + 36)))  /* theta10 > theta1_to: the take-off grid runs forwards */
        ck->range = true;
    ck->result = ck->crc != rd_u32(buf + body) ? RC_ERR_CRC
               : ck->nan ? RC_ERR_NAN
               : ck->range ? RC_ERR_RANGE : RC_OK;
    ck->done = true;
    return true;
}

/* The whole check at once: the synchronous paths (rc_plan_decode, rc_plan_store_load). */
static rc_result_t check(const uint8_t *buf, size_t len)
{
    rc_plan_check_t ck;
    rc_plan_check_begin(&ck, buf, len);
    (void)rc_plan_check_step(&ck, buf, RC_PLAN_MAX_BYTES);
    return (rc_result_t)ck.result;
}

static void read_table(const uint8_t *p, unsigned n, float *dst)
{
    for (unsigned i = 0; i < RC_PLAN_TABLE_MAX; i++)
        dst[i] = i < n ? rd_f32(p + 4u * i) : 0.0f;
}

/* Fill a plan from a container that check() accepted. */
static void fill(const uint8_t *buf, size_t len, rc_plan_t *p)
{
    const uint8_t *f = buf + OFF_FLOATS;
    p->plan_id = rd_u32(buf + OFF_ID);
    p->crc = rd_u32(buf + len - 4u);
    p->n_takeoff = buf[OFF_NTO];
    p->n_flight = buf[OFF_NFL];
    p->flags = buf[OFF_FLAGS];
    p->d = rd_f32(f + 0);
    p->h = rd_f32(f + 4);
    p->k = rd_f32(f + 8);
    p->b = rd_f32(f + 12);
    p->e_pump = rd_f32(f + 16);
    p->theta1_to = rd_f32(f + 20);
    p->theta10 = rd_f32(f + 24);
    p->theta20 = rd_f32(f + 28);
    p->dtheta10 = rd_f32(f + 32);
    p->dtheta20 = rd_f32(f + 36);
    p->theta1f = rd_f32(f + 40);
    p->theta2f = rd_f32(f + 44);
    p->tf = rd_f32(f + 48);
    p->v0 = rd_f32(f + 52);
    p->beta0 = rd_f32(f + 56);
    p->H0 = rd_f32(f + 60);
    const uint8_t *t = buf + OFF_TABLES;
    read_table(t, p->n_takeoff, p->to_theta2);
    t += 4u * p->n_takeoff;
    read_table(t, p->n_takeoff, p->to_slope);
    t += 4u * p->n_takeoff;
    read_table(t, p->n_flight, p->fl_theta2);
    t += 4u * p->n_flight;
    read_table(t, p->n_flight, p->fl_dtheta2);
}

rc_result_t rc_plan_decode(const uint8_t *buf, size_t len, rc_plan_t *out)
{
    const rc_result_t r = check(buf, len);
    if (r == RC_OK)
        fill(buf, len, out);
    return r;
}

void rc_plan_store_init(rc_plan_store_t *s)
{
    for (int i = 0; i < 2; i++) {
        s->valid[i] = false;
        s->slot[i].plan_id = 0u;
    }
    s->armed = -1;
    s->last_loaded = 1u;  /* so the first plan goes to slot 0 */
}

/* Keep a checked container: the armed slot is never the target. */
static void put(rc_plan_store_t *s, const uint8_t *buf, size_t len, uint32_t *plan_id, uint32_t *crc)
{
    /* The armed slot is never the target; with none armed, replace the older plan and keep the newer. */
    const uint8_t dst = s->armed >= 0 ? (uint8_t)(1 - s->armed) : (uint8_t)(1u - s->last_loaded);
    fill(buf, len, &s->slot[dst]);
    s->valid[dst] = true;
    s->last_loaded = dst;
    if (plan_id != NULL)
        *plan_id = s->slot[dst].plan_id;
    if (crc != NULL)
        *crc = s->slot[dst].crc;
}

rc_result_t rc_plan_store_load(rc_plan_store_t *s, const uint8_t *buf, size_t len, uint32_t *plan_id,
                               uint32_t *crc)
{
    const rc_result_t r = check(buf, len);
    if (r == RC_OK)
        put(s, buf, len, plan_id, crc);
    return r;
}

rc_result_t rc_plan_store_commit(rc_plan_store_t *s, const rc_plan_check_t *ck, const uint8_t *buf,
                                 uint32_t *plan_id, uint32_t *crc)
{
    if (!ck->done)
        return RC_ERR_BUSY;
    if (ck->result == RC_OK)
        put(s, buf, ck->len, plan_id, crc);
    return (rc_result_t)ck->result;
}

static int find_slot(const rc_plan_store_t *s, uint32_t plan_id)
{
    const int newest = s->last_loaded, older = 1 - newest;
    if (plan_id != 0u && s->valid[newest] && s->slot[newest].plan_id == plan_id)
        return newest;
    if (plan_id != 0u && s->valid[older] && s->slot[older].plan_id == plan_id)
        return older;
    return -1;
}

const rc_plan_t *rc_plan_store_find(const rc_plan_store_t *s, uint32_t plan_id)
{
    const int i = find_slot(s, plan_id);
    return i >= 0 ? &s->slot[i] : NULL;
}

rc_result_t rc_plan_store_arm(rc_plan_store_t *s, uint32_t plan_id)
{
    const int hit = find_slot(s, plan_id);
    if (hit < 0)
        return RC_ERR_NO_PLAN;
    s->armed = (int8_t)hit;
    return RC_OK;
}

void rc_plan_store_disarm(rc_plan_store_t *s)
{
    s->armed = -1;
}

const rc_plan_t *rc_plan_store_armed(const rc_plan_store_t *s)
{
    return s->armed >= 0 ? &s->slot[s->armed] : NULL;
}

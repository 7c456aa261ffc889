/* takeoff.c: the plan's tables, evaluated as cubic Hermite curves on their uniform grids (values and slopes
 * both come from the plan), so the take-off constraint phi(theta1) and the flight reference theta2(t) are C1
 * with exact first derivatives (the feed-forward) and a usable second derivative. */
#include <math.h>
#include "ricochet/control.h"
#include "ricochet/fmath.h"

void rc_table_eval(const rc_table_t *t, float x, float *y, float *dy, float *ddy)
{
    const unsigned n = t->n;
    const float h = (t->x1 - t->x0) / (float)(n - 1u);
    if (!(x >= t->x0)) { /* before the first sample (NaN lands here too and gets the edge value) */
        const float dx = (x == x) ? x - t->x0 : 0.0f;
        *y = t->hold ? t->y[0] : t->y[0] + t->dy[0] * dx;
        *dy = t->hold ? 0.0f : t->dy[0];
        *ddy = 0.0f;
        return;
    }
    if (x > t->x1) {
        *y = t->hold ? t->y[n - 1u] : t->y[n - 1u] + t->dy[n - 1u] * (x - t->x1);
        *dy = t->hold ? 0.0f : t->dy[n - 1u];
        *ddy = 0.0f;
        return;
    }
    const float u = (x - t->x0) / h;
    unsigned i = (unsigned)u;
    if (i > n - 2u) i = n - 2u;
    const float s = u - (float)i, s2 = s * s, s3 = s2 * s;
    const float y0 = t->y[i], y1 = t->y[i + 1u], m0 = t->dy[i] * h, m1 = t->dy[i + 1u] * h;
    *y = (2.0f * s3 - 3.0f * s2 + 1.0f) * y0 + (s3 - 2.0f * s2 + s) * m0 + (-2.0f * s3 + 3.0f * s2) * y1 +
         (s3 - s2) * m1;
    *dy = ((6.0f * s2 - 6.0f * s) * (y0 - y1) + (3.0f * s2 - 4.0f * s + 1.0f) * m0 + (3.0f * s2 - 2.0f * s) * m1) / h;
    *ddy = ((12.0f * s - 6.0f) * (y0 - y1) + (6.0f * s - 4.0f) * m0 + (6.0f * s - 2.0f) * m1) / (h * h);
}

/* a = d11 + d12 phi', b = d12 phi'' - B sin(phi) phi' (2 + phi'), c = g (W4 sin theta1 + W5 sin(theta1 + phi)):
 * row 1 of the hanging dynamics (model.h) with theta2 = phi(theta1). r = 2 b / a, f = -c / a; false where the
 * constrained inertia a is not clearly positive (the planner keeps it regular; a robot off the plan may not). */
static bool terms_on(const rc_dyn_t *d, float th, float phi, float dphi, float ddphi, float *r, float *f)
{
    float s2, c2, s1, c1, s12, c12;
    rc_sincosf(phi, &s2, &c2);
    rc_sincosf(th, &s1, &c1);
    rc_sincosf(th + phi, &s12, &c12);
    const float d11 = d->A + 2.0f * d->B * c2, d12 = d->C + d->B * c2;
    const float a = d11 + d12 * dphi;
    if (!(a > 0.05f * d11))
        return false;
    const float bb = d12 * ddphi - d->B * s2 * dphi * (2.0f + dphi);
    *r = 2.0f * bb / a;
    *f = -d->g * (d->W4 * s1 + d->W5 * s12) / a;
    return true;
}

void rc_bend_eval(const rc_bend_t *bd, float th, float *y, float *dy, float *ddy)
{
    *y = *dy = *ddy = 0.0f;
    if (!bd->on || th >= bd->th1)
        return;
    if (th <= bd->th0) {
        *y = bd->y0 + bd->m0 * (th - bd->th0);
        *dy = bd->m0;
        return;
    }
    const float L = bd->th1 - bd->th0, u = (th - bd->th0) / L, lm = L * bd->m0;
    *y = bd->y0 * (2.0f * u * u * u - 3.0f * u * u + 1.0f) + lm * (u * u * u - 2.0f * u * u + u);
    *dy = (bd->y0 * (6.0f * u * u - 6.0f * u) + lm * (3.0f * u * u - 4.0f * u + 1.0f)) / L;
    *ddy = (bd->y0 * (12.0f * u - 6.0f) + lm * (6.0f * u - 4.0f)) / (L * L);
}

/* The table with the pass's bend on it. */
static void bent_eval(const rc_to_start_t *s, const rc_table_t *tab, float th, float *phi, float *dphi, float *ddphi)
{
    float y, dy, ddy;
    rc_table_eval(tab, th, phi, dphi, ddphi);
    rc_bend_eval(&s->bend, th, &y, &dy, &ddy);
    *phi += y;
    *dphi += dy;
    *ddphi += ddy;
}

static bool to_start_terms(const rc_to_start_t *s, const rc_dyn_t *d, const rc_table_t *tab, float th, float *r,
                           float *f)
{
    float phi, dphi, ddphi;
    bent_eval(s, tab, th, &phi, &dphi, &ddphi);
    return terms_on(d, th, phi, dphi, ddphi, r, f);
}

void rc_offset_shape(float th, float th_full, float th_end, float *w, float *dw, float *ddw)
{
    const float L = th_end - th_full;
    float u = L > 0.0f ? (th_end - th) / L : (th < th_end ? 1.0f : 0.0f);
    if (!(u > 0.0f) || !(u < 1.0f)) {
        *w = u >= 1.0f ? 1.0f : 0.0f;
        *dw = *ddw = 0.0f;
        return;
    }
    *w = u * u * (3.0f - 2.0f * u);
    *dw = -6.0f * u * (1.0f - u) / L;      /* du/dtheta = -1/L */
    *ddw = (6.0f - 12.0f * u) / (L * L);
}

/* The terms along the table with the shape's offset on it. */
static bool shifted_terms(const rc_to_start_t *s, const rc_dyn_t *d, const rc_table_t *tab, float th, float *r,
                          float *f)
{
    float phi, dphi, ddphi, w, dw, ddw;
    bent_eval(s, tab, th, &phi, &dphi, &ddphi);
    rc_offset_shape(th, s->sh_full, s->sh_end, &w, &dw, &ddw);
    return terms_on(d, th, phi + s->sh_amp * w, dphi + s->sh_amp * dw, ddphi + s->sh_amp * ddw, r, f);
}

void rc_to_start_begin(rc_to_start_t *s, const rc_dyn_t *d, const rc_table_t *tab, float th10, float dth10,
                       float th_lo, unsigned n)
{
    if (n > RC_TO_START_REC - 1u)
        n = RC_TO_START_REC - 1u;
    s->th = th10;
    s->th10 = th10;
    s->lo = th_lo;
    s->h = 0.0f;
    if (n > 0u && th10 > th_lo) {
        /* the step: the table's segment over the most whole parts that keep the pass within n steps */
        const float seg = (tab->x1 - tab->x0) / (float)(tab->n - 1u);
        const float parts = floorf((float)n * seg / (th10 - th_lo));
        s->h = parts >= 1.0f ? seg / parts : (th10 - th_lo) / (float)n;
    }
    s->R = 0.0f;
    s->I = 0.0f;
    s->z_rel = 0.5f * dth10 * dth10;
    s->th_start = th10;
    s->found = false;
    s->n_rec = 0u;
    s->bend.on = false;
    s->sh_amp = 0.0f;
    s->n_rec2 = 0u;
    float r, f;
    s->state = s->h > 0.0f && dth10 > 0.0f && to_start_terms(s, d, tab, th10, &r, &f) ? RC_TO_START_RUNNING
                                                                                    : RC_TO_START_FAILED;
    if (s->state == RC_TO_START_RUNNING) {
        s->rec_R[0] = 0.0f;
        s->rec_I[0] = 0.0f;
        s->n_rec = 1u;
    }
}

void rc_to_start_bend(rc_to_start_t *s, const rc_bend_t *bd)
{
    s->bend = *bd;
}

void rc_to_start_shape(rc_to_start_t *s, float amp, float th_full, float th_end)
{
    /* its ends on the pass's nodes: phi'' jumps there, and a jump inside a midpoint step put the release 0.5 %
     * off (test_takeoff) */
    s->sh_amp = amp;
    s->sh_full = s->h > 0.0f ? s->th10 - s->h * roundf((s->th10 - th_full) / s->h) : th_full;
    s->sh_end = s->h > 0.0f ? s->th10 - s->h * roundf((s->th10 - th_end) / s->h) : th_end;
    if (!(s->sh_end > s->sh_full))
        s->sh_amp = 0.0f;
    s->R2 = s->I2 = 0.0f;
    s->n_rec2 = 0u;
    if (amp != 0.0f && s->state == RC_TO_START_RUNNING && s->n_rec == 1u) {
        s->rec_R2[0] = 0.0f;
        s->rec_I2[0] = 0.0f;
        s->n_rec2 = 1u;
    }
}

static rc_to_start_state_t pass_end(rc_to_start_t *s)
{
    s->state = s->found ? RC_TO_START_FOUND : RC_TO_START_FAILED;
    return s->state;
}

rc_to_start_state_t rc_to_start_step(rc_to_start_t *s, const rc_dyn_t *d, const rc_table_t *tab, unsigned steps)
{
    for (unsigned k = 0u; k < steps && s->state == RC_TO_START_RUNNING; k++) {
        if (s->n_rec >= RC_TO_START_REC)
            return pass_end(s);
        const float th = s->th10 - s->h * (float)s->n_rec;   /* (not accumulated: the nodes stay on the table's) */
        float r, f;
        if (!to_start_terms(s, d, tab, 0.5f * (s->th + th), &r, &f))   /* midpoint rule */
            return pass_end(s);
        const float R = s->R + s->h * r;
        const float I = s->I + s->h * f * rc_expf(-0.5f * (s->R + R));
        if (!s->found && I >= s->z_rel && s->I < s->z_rel) {   /* the start: between th and this step, linearly */
            s->th_start = s->th - (s->th - th) * (s->z_rel - s->I) / (I - s->I);
            s->found = true;
        }
        if (s->n_rec2 == s->n_rec) {   /* the shifted pass, the same step */
            float r2, f2;
            if (shifted_terms(s, d, tab, 0.5f * (s->th + th), &r2, &f2)) {
                const float R2 = s->R2 + s->h * r2;
                s->I2 += s->h * f2 * rc_expf(-0.5f * (s->R2 + R2));
                s->R2 = R2;
                s->rec_R2[s->n_rec2] = s->R2;
                s->rec_I2[s->n_rec2] = s->I2;
                s->n_rec2++;
            }
        }
        s->th = th;
        s->R = R;
        s->I = I;
        s->rec_R[s->n_rec] = R;
        s->rec_I[s->n_rec] = I;
        s->n_rec++;
        if (th <= s->lo + 0.5f * s->h)
            return pass_end(s);
    }
    return s->state;
}

/* z e^-R(th) + I(th) from n samples of a pass. */
static bool release_from(const rc_to_start_t *s, const float *rec_R, const float *rec_I, unsigned n, float th,
                         float z, float *z_rel)
{
    if (n < 2u || !(s->h > 0.0f))
        return false;
    const float u = (s->th10 - th) / s->h;
    if (!(u >= 0.0f && u <= (float)(n - 1u)))
        return false;
    unsigned i = (unsigned)u;
    if (i > n - 2u)
        i = n - 2u;
    const float w = u - (float)i;
    const float R = rec_R[i] + w * (rec_R[i + 1u] - rec_R[i]);
    const float I = rec_I[i] + w * (rec_I[i + 1u] - rec_I[i]);
    *z_rel = z * rc_expf(-R) + I;
    return true;
}

bool rc_to_start_release_z(const rc_to_start_t *s, float th, float z, float *z_rel)
{
    return release_from(s, s->rec_R, s->rec_I, s->n_rec, th, z, z_rel);
}

bool rc_to_start_release_z_shaped(const rc_to_start_t *s, float th, float z, float *z_rel)
{
    return s->sh_amp != 0.0f && release_from(s, s->rec_R2, s->rec_I2, s->n_rec2, th, z, z_rel);
}

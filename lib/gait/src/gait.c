/* gait: reference trajectories of spec section 2 in fixed point (see gait.h).
 * The double-precision reference is host/marcha/gait.py; test/test_gait checks this code against
 * it through test/vectors/gait_vectors.h. */
#include "gait.h"

#include <stddef.h>

#define Q30 ((int64_t)1 << 30)
#define US_PER_S 1000000LL

/* right-leg sign of each mapped joint q1..q4 (spec 1.1: knee flexion = -q3) */
static const int8_t JOINT_SIGN[GAIT_HUMAN_JOINTS] = { 1, 1, -1, 1 };

static int64_t mulq30(int64_t a, int64_t b_q30) { return (a * b_q30 + (Q30 >> 1)) >> 30; }

/* fraction num/den in Q30, 0 <= num <= den */
static int32_t frac_q30(int64_t num, int64_t den) { return (int32_t)(((num << 30) + den / 2) / den); }

void gait_q5_q30(int32_t u_q30, int64_t out_q30[3])
{
    const int64_t u = u_q30;
    const int64_t u2 = mulq30(u, u), u3 = mulq30(u2, u);
    out_q30[0] = mulq30(u3, 10 * Q30 - 15 * u + 6 * u2);
    const int64_t w = mulq30(u, Q30 - u);                 /* u (1 - u) */
    out_q30[1] = 30 * mulq30(w, w);
    out_q30[2] = 60 * mulq30(w, Q30 - 2 * u);
}

/* 3s^2 - 2s^3, Q30 */
static int64_t smooth3_q30(int64_t s) { return mulq30(mulq30(s, s), 3 * Q30 - 2 * s); }

/* amplitude (um) times a d/du (Q30) of a piece of duration dur_us: um/s, and um/s^2 for d2 */
static int32_t rate1(int64_t amp_um, int64_t d_q30, int64_t dur_us)
{
    return (int32_t)((((amp_um * d_q30) / dur_us) * US_PER_S) >> 30);
}

static int32_t rate2(int64_t amp_um, int64_t d_q30, int64_t dur_us)
{
    return (int32_t)((((((amp_um * d_q30) / dur_us) * US_PER_S) / dur_us) * US_PER_S) >> 30);
}

static int usable(const gait_params_t *p)
{
    return p && p->t_us > 0 && p->samples_per_step > 0 && p->tss_us > 0 && p->tsd_us > 0 && p->k > 0 &&
           p->t_us % p->samples_per_step == 0;
}

int32_t gait_sample_period_us(const gait_params_t *p) { return p->t_us / (int32_t)p->samples_per_step; }

uint32_t gait_start_samples(const gait_params_t *p)
{
    return (uint32_t)(p->tsd_us / gait_sample_period_us(p));
}

uint32_t gait_sample_count(const gait_params_t *p)
{
    if (!usable(p)) return 0u;
    return gait_start_samples(p) + (uint32_t)p->k * p->samples_per_step + 1u;
}

/* ---------------------------------------------------------------- human joint references */
void gait_human_angles(uint32_t phase, int32_t h_bam[GAIT_HUMAN_JOINTS])
{
    const uint64_t pos = (uint64_t)phase * GAIT_HUMAN_ROWS;
    const uint32_t i = (uint32_t)(pos >> 32), i1 = (i + 1u) % GAIT_HUMAN_ROWS;
    const int64_t f = (int64_t)(uint32_t)pos;               /* fraction, Q32 */
    for (int c = 0; c < GAIT_HUMAN_JOINTS; c++) {
        const int64_t a = GAIT_HUMAN_BAM[i][c], b = GAIT_HUMAN_BAM[i1][c];
        h_bam[c] = (int32_t)(a + (((b - a) * f + ((int64_t)1 << 31)) >> 32));
    }
}

static int64_t mdeg_to_bam(int64_t mdeg) { return (mdeg * ((int64_t)1 << 32)) / 360000; }

void gait_joint_refs(const gait_params_t *p, int32_t t_us, uint32_t phase[2], uint32_t q_bam[2][MODEL_JOINTS])
{
    const int64_t cycle = 2 * (int64_t)p->t_us;
    const int64_t t_hs = (int64_t)p->tsd_us + p->t_us + p->tss_us;  /* a right heel strike */
    int64_t r = ((int64_t)t_us - t_hs) % cycle;
    if (r < 0) r += cycle;
    phase[MODEL_RIGHT] = (uint32_t)(((uint64_t)r << 32) / (uint64_t)cycle);
    phase[MODEL_LEFT] = phase[MODEL_RIGHT] +
                        (uint32_t)(((uint64_t)p->phase_shift_mpct << 32) / 100000u);
    const int32_t scale_q16[GAIT_HUMAN_JOINTS] = { p->map_scale_q1_q16, p->map_scale_q2_q16,
                                                   p->map_scale_q3_q16, p->map_scale_q4_q16 };
    const int32_t offset_mdeg[GAIT_HUMAN_JOINTS] = { p->map_offset_q1_mdeg, p->map_offset_q2_mdeg,
                                                     p->map_offset_q3_mdeg, p->map_offset_q4_mdeg };
    for (int side = 0; side < 2; side++) {
        int32_t h[GAIT_HUMAN_JOINTS];
        gait_human_angles(phase[side], h);
        for (int c = 0; c < GAIT_HUMAN_JOINTS; c++) {
            int64_t q = (((int64_t)h[c] * scale_q16[c] + (1 << 15)) >> 16) + mdeg_to_bam(offset_mdeg[c]);
            q *= JOINT_SIGN[c];
            if (side == MODEL_LEFT) q = -q;
            q_bam[side][c] = (uint32_t)(int32_t)q;
        }
        q_bam[side][4] = 0u;
    }
}

/* ---------------------------------------------------------------- support polygon */
static int64_t cross(const int32_t o[2], const int32_t a[2], const int32_t b[2])
{
    return ((int64_t)a[0] - o[0]) * ((int64_t)b[1] - o[1]) - ((int64_t)a[1] - o[1]) * ((int64_t)b[0] - o[0]);
}

uint8_t gait_convex_hull(const int32_t pts[][2], uint8_t n, int32_t hull[GAIT_POLY_MAX][2])
{
    int32_t s[GAIT_POLY_MAX][2];
    uint8_t m = 0;
    if (n > GAIT_POLY_MAX) n = GAIT_POLY_MAX;
    /* insertion sort by (x, y), dropping duplicates */
    for (uint8_t i = 0; i < n; i++) {
        uint8_t j = m, dup = 0;
        for (uint8_t k = 0; k < m; k++)
            if (s[k][0] == pts[i][0] && s[k][1] == pts[i][1]) dup = 1;
        if (dup) continue;
        while (j > 0 && (s[j - 1][0] > pts[i][0] || (s[j - 1][0] == pts[i][0] && s[j - 1][1] > pts[i][1]))) {
            s[j][0] = s[j - 1][0];
            s[j][1] = s[j - 1][1];
            j--;
        }
        s[j][0] = pts[i][0];
        s[j][1] = pts[i][1];
        m++;
    }
    if (m <= 2) {
        for (uint8_t i = 0; i < m; i++) { hull[i][0] = s[i][0]; hull[i][1] = s[i][1]; }
        return m;
    }
    int32_t h[2 * GAIT_POLY_MAX][2];
    uint8_t k = 0;
    for (uint8_t i = 0; i < m; i++) {                       /* lower chain */
        while (k >= 2 && cross(h[k - 2], h[k - 1], s[i]) <= 0) k--;
        h[k][0] = s[i][0]; h[k][1] = s[i][1]; k++;
    }
    const uint8_t lower = (uint8_t)(k + 1);
    for (int i = (int)m - 2; i >= 0; i--) {                 /* upper chain */
        while (k >= lower && cross(h[k - 2], h[k - 1], s[i]) <= 0) k--;
        h[k][0] = s[i][0]; h[k][1] = s[i][1]; k++;
    }
    k--;                                                    /* the last point repeats the first */
    if (k > GAIT_POLY_MAX) k = GAIT_POLY_MAX;
    for (uint8_t i = 0; i < k; i++) { hull[i][0] = h[i][0]; hull[i][1] = h[i][1]; }
    return k;
}

int gait_inside_polygon(const int32_t poly[][2], uint8_t n, int32_t x_um, int32_t y_um)
{
    const int32_t pt[2] = { x_um, y_um };
    for (uint8_t i = 0; i < n; i++)
        if (cross(poly[i], poly[(i + 1u) % n], pt) < 0) return 0;
    return n >= 3;
}

static void sole_corners(const vec3_um_t *f, int32_t out[4][2])
{
    const int32_t hl = MODEL_SOLE_LENGTH_UM / 2, hw = MODEL_SOLE_WIDTH_UM / 2;
    out[0][0] = f->x - hl; out[0][1] = f->y - hw;
    out[1][0] = f->x + hl; out[1][1] = f->y - hw;
    out[2][0] = f->x + hl; out[2][1] = f->y + hw;
    out[3][0] = f->x - hl; out[3][1] = f->y + hw;
}

static void support_polygon(gait_sample_t *o)
{
    int32_t pts[8][2];
    uint8_t n = 0;
    for (int side = 0; side < 2; side++) {
        if (!(o->support & (side == MODEL_RIGHT ? GAIT_SUPPORT_RIGHT : GAIT_SUPPORT_LEFT))) continue;
        sole_corners(&o->foot[side], &pts[n]);
        n = (uint8_t)(n + 4);
    }
    o->poly_n = gait_convex_hull((const int32_t(*)[2])pts, n, o->poly_um);
}

/* ---------------------------------------------------------------- trajectories */
static int32_t footprint_y(const gait_params_t *p, int32_t j) { return (j % 2 == 0) ? -p->lcp_um : p->lcp_um; }
static int32_t footprint_x(const gait_params_t *p, int32_t j) { return (int32_t)(((int64_t)j * p->lp_um) / 2); }

static void fill(const gait_params_t *p, int32_t j, int32_t tau_us, int single, gait_sample_t *o)
{
    if (j < 0) {                                           /* standing start phase */
        o->phase = GAIT_PHASE_START;
        o->support = GAIT_SUPPORT_BOTH;
        o->foot[MODEL_RIGHT] = (vec3_um_t){ 0, -p->lcp_um, 0 };
        o->foot[MODEL_LEFT] = (vec3_um_t){ 0, p->lcp_um, 0 };
        const int64_t w = frac_q30(tau_us, p->tsd_us);
        o->zmp_um[0] = 0;
        o->zmp_um[1] = (int32_t)mulq30(footprint_y(p, 0), w);
        o->hip = (vec3_um_t){ p->dcp_um, 0, p->hc_um };
        o->hip_vel = (vec3_um_t){ 0, 0, 0 };
        o->hip_acc = (vec3_um_t){ 0, 0, 0 };
        return;
    }
    const int sup = (j % 2 == 0) ? MODEL_RIGHT : MODEL_LEFT, sw = 1 - sup;
    const int32_t sgn = (sup == MODEL_RIGHT) ? -1 : 1;     /* towards the support foot */
    int64_t q[3];

    /* hip x: one Q5 over the step; the last step stands still */
    const int64_t dx = (j < (int32_t)p->k - 1) ? p->lp_um / 2 : 0;
    gait_q5_q30(frac_q30(tau_us, p->t_us), q);
    o->hip.x = (int32_t)(p->dcp_um + footprint_x(p, j) + mulq30(dx, q[0]));
    o->hip_vel.x = rate1(dx, q[1], p->t_us);
    o->hip_acc.x = rate2(dx, q[2], p->t_us);

    /* hip y, z: Q5 up over the first half, down over the second */
    const int64_t half = p->t_us / 2;
    int64_t b0, ud;
    if (2 * (int64_t)tau_us <= p->t_us) {
        gait_q5_q30(frac_q30(2 * (int64_t)tau_us, p->t_us), q);
        b0 = q[0];
        ud = 1;
    } else {
        gait_q5_q30(frac_q30(2 * (int64_t)tau_us - p->t_us, p->t_us), q);
        b0 = Q30 - q[0];
        ud = -1;
    }
    const int64_t fc = (int64_t)sgn * p->fc_um, ec = p->ec_um;
    o->hip.y = (int32_t)mulq30(fc, b0);
    o->hip.z = (int32_t)(p->hc_um + mulq30(ec, b0));
    if (2 * half == p->t_us) {
        o->hip_vel.y = (int32_t)ud * rate1(fc, q[1], half);
        o->hip_vel.z = (int32_t)ud * rate1(ec, q[1], half);
        o->hip_acc.y = (int32_t)ud * rate2(fc, q[2], half);
        o->hip_acc.z = (int32_t)ud * rate2(ec, q[2], half);
    } else {                                               /* odd T in us: use 2*amp over T */
        o->hip_vel.y = (int32_t)ud * rate1(2 * fc, q[1], p->t_us);
        o->hip_vel.z = (int32_t)ud * rate1(2 * ec, q[1], p->t_us);
        o->hip_acc.y = (int32_t)ud * rate2(4 * fc, q[2], p->t_us);
        o->hip_acc.z = (int32_t)ud * rate2(4 * ec, q[2], p->t_us);
    }

    /* feet */
    const int32_t fx = footprint_x(p, j), fy = footprint_y(p, j);
    o->foot[sup] = (vec3_um_t){ fx, fy, 0 };
    const int32_t xa = footprint_x(p, j > 0 ? j - 1 : 0);
    const int32_t xb = footprint_x(p, j + 1 < (int32_t)p->k ? j + 1 : (int32_t)p->k - 1);
    const int32_t ys = -sgn;                               /* the swing foot's side */
    if (single) {
        const int64_t s = frac_q30(tau_us, p->tss_us);
        const int64_t bump = (2 * s <= Q30) ? smooth3_q30(2 * s) : smooth3_q30(2 * Q30 - 2 * s);
        o->foot[sw].x = (int32_t)(xa + mulq30((int64_t)xb - xa, smooth3_q30(s)));
        o->foot[sw].y = (int32_t)(ys * (p->lcp_um + mulq30((int64_t)p->fp_um - p->lcp_um, bump)));
        o->foot[sw].z = (int32_t)mulq30(p->ep_um, bump);
        o->phase = GAIT_PHASE_SINGLE;
        o->support = (sup == MODEL_RIGHT) ? GAIT_SUPPORT_RIGHT : GAIT_SUPPORT_LEFT;
        o->zmp_um[0] = fx;
        o->zmp_um[1] = fy;
    } else {
        o->foot[sw] = (vec3_um_t){ xb, ys * p->lcp_um, 0 };
        o->phase = GAIT_PHASE_DOUBLE;
        o->support = GAIT_SUPPORT_BOTH;
        int32_t nx, ny;
        if (j < (int32_t)p->k - 1) {
            nx = footprint_x(p, j + 1);
            ny = footprint_y(p, j + 1);
        } else {
            nx = fx;                                       /* end centred between the feet */
            ny = 0;
        }
        const int64_t w = frac_q30((int64_t)tau_us - p->tss_us, p->tsd_us);
        o->zmp_um[0] = (int32_t)(fx + mulq30((int64_t)nx - fx, w));
        o->zmp_um[1] = (int32_t)(fy + mulq30((int64_t)ny - fy, w));
    }
}

int gait_sample_at(const gait_params_t *p, uint32_t n, gait_sample_t *out)
{
    const uint32_t count = gait_sample_count(p);
    if (count == 0u || n >= count || out == NULL) return -1;
    const int32_t dt = gait_sample_period_us(p);
    const uint32_t s0 = gait_start_samples(p), N = p->samples_per_step;
    int32_t j;
    uint32_t i;
    int single = 0;
    if (n < s0) {
        j = -1;
        i = n;
    } else {
        j = (int32_t)((n - s0) / N);
        i = (n - s0) % N;
        if (j >= (int32_t)p->k) {
            j = (int32_t)p->k - 1;
            i = N;
        }
        single = i < N - s0;
    }
    out->n = n;
    out->t_us = (int32_t)n * dt;
    out->step = (int16_t)j;
    out->i = (uint16_t)i;
    fill(p, j, (int32_t)i * dt, single, out);
    if (n == count - 1u) out->phase = GAIT_PHASE_END;
    support_polygon(out);
    gait_joint_refs(p, out->t_us, out->phase_human, out->q_bam);
    return 0;
}

int gait_sample(const gait_params_t *p, uint16_t step_index, uint16_t sample_index, gait_sample_t *out)
{
    if (!usable(p) || step_index >= p->k || sample_index > p->samples_per_step) return -1;
    if (sample_index == p->samples_per_step && step_index != p->k - 1u) return -1;
    return gait_sample_at(p, gait_start_samples(p) + (uint32_t)step_index * p->samples_per_step + sample_index, out);
}

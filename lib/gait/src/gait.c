/* gait: reference trajectories of spec section 2 in fixed point (see gait.h), and the cart-table
 * hip of hip_mode 1 (docs/gait.md "Cart-table hip").
 * The double-precision reference is host/marcha/gait/reference.py; test/test_gait checks this code against
 * it through test/vectors/gait_vectors.h. */
#include "gait.h"

#include <stddef.h>

#include "fixmath.h"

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
    int64_t offset_bam[GAIT_HUMAN_JOINTS];   /* once per sample, not per side (64-bit divisions) */
    for (int c = 0; c < GAIT_HUMAN_JOINTS; c++) offset_bam[c] = mdeg_to_bam(offset_mdeg[c]);
    for (int side = 0; side < 2; side++) {
        int32_t h[GAIT_HUMAN_JOINTS];
        gait_human_angles(phase[side], h);
        for (int c = 0; c < GAIT_HUMAN_JOINTS; c++) {
            int64_t q = (((int64_t)h[c] * scale_q16[c] + (1 << 15)) >> 16) + offset_bam[c];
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

/* a + (b - a) num / den rounded to the nearest um (den > 0, 0 <= num <= den). 32-bit: |b - a| is
 * at most 2 Lcp or Lp/2 + 2 Zx (<= 200 mm after gait_params_check) and num <= N <= 500. */
static int32_t lerp_um(int32_t a_um, int32_t b_um, int32_t num, int32_t den)
{
    const int32_t x = (b_um - a_um) * num;
    return a_um + (x >= 0 ? (x + den / 2) / den : -((-x + den / 2) / den));
}

/* The ZMP reference of the single support of step j at its start (end = 0) or its end (end = 1)
 * (marcha.gait.reference.sole_zmp at u = 0 / 1): the footprint's centre moved Zy towards the walking
 * line and Zx behind / ahead of it. */
static void sole_zmp_end(const gait_params_t *p, int32_t j, int end, int32_t out_um[2])
{
    out_um[0] = footprint_x(p, j) + (end ? p->zx_um : -p->zx_um);
    out_um[1] = footprint_y(p, j) + ((j % 2 == 0) ? p->zy_um : -p->zy_um);
}

/* zmp_ref with the ZMP under the sole (Zy or Zx > 0, docs/gait.md "ZMP under the sole"): in single
 * support from sole_zmp_end 0 to 1 in a straight line over the Nss samples (x only; none when Zx
 * = 0), in double support the straight line from its end to the next step's start (the last
 * step: to the centre between the feet), in the start phase from the centre to step 0's start.
 * Not inlined, so that the held reference (Zy = Zx = 0) costs what it did. */
__attribute__((noinline)) static void zmp_ref_sole(const gait_params_t *p, int32_t j, uint32_t i, uint32_t s0,
                                                  int32_t out_um[2])
{
    const uint32_t nss = p->samples_per_step - s0;         /* single-support samples */
    int32_t a[2], b[2];
    if (j < 0) {
        sole_zmp_end(p, 0, 0, b);
        out_um[0] = lerp_um(0, b[0], (int32_t)i, (int32_t)s0);
        out_um[1] = lerp_um(0, b[1], (int32_t)i, (int32_t)s0);
        return;
    }
    sole_zmp_end(p, j, 0, a);
    if (i < nss) {
        out_um[0] = p->zx_um ? lerp_um(a[0], a[0] + 2 * p->zx_um, (int32_t)i, (int32_t)nss) : a[0];
        out_um[1] = a[1];
        return;
    }
    a[0] += 2 * p->zx_um;                                  /* the single support's end */
    if (j < (int32_t)p->k - 1) {
        sole_zmp_end(p, j + 1, 0, b);
    } else {
        b[0] = footprint_x(p, j);
        b[1] = 0;
    }
    out_um[0] = lerp_um(a[0], b[0], (int32_t)(i - nss), (int32_t)s0);
    out_um[1] = lerp_um(a[1], b[1], (int32_t)(i - nss), (int32_t)s0);
}

/* The ZMP reference of sample i of step j (j = -1: the start phase; s0 = start samples): the
 * support footprint in single support, a straight line to the next footprint (the last step: to
 * the centre between the feet) in double support, from the centre to the first footprint in the
 * start phase; with Zy or Zx > 0 the points under the sole instead (zmp_ref_sole). Tsd is a whole
 * number S0 of sample periods (PHASE_GRID), so the line's fraction is (i - (N - S0)) / S0: one
 * 32-bit division, no 64-bit one (the cart-table hip calls this ~2K times a sample). */
static void zmp_ref(const gait_params_t *p, int32_t j, uint32_t i, uint32_t s0, int32_t out_um[2])
{
    if (p->zx_um | p->zy_um) {
        zmp_ref_sole(p, j, i, s0, out_um);
        return;
    }
    if (j < 0) {
        out_um[0] = 0;
        out_um[1] = lerp_um(0, footprint_y(p, 0), (int32_t)i, (int32_t)s0);
        return;
    }
    const int32_t fx = footprint_x(p, j), fy = footprint_y(p, j);
    const uint32_t nss = p->samples_per_step - s0;         /* single-support samples */
    if (i < nss) {
        out_um[0] = fx;
        out_um[1] = fy;
        return;
    }
    int32_t nx = fx, ny = 0;                               /* the last step ends centred between the feet */
    if (j < (int32_t)p->k - 1) {
        nx = footprint_x(p, j + 1);
        ny = footprint_y(p, j + 1);
    }
    out_um[0] = lerp_um(fx, nx, (int32_t)(i - nss), (int32_t)s0);
    out_um[1] = lerp_um(fy, ny, (int32_t)(i - nss), (int32_t)s0);
}

/* step j (-1 = start) and sample i in it of global sample n (s0 start samples) */
static int32_t locate(const gait_params_t *p, uint32_t n, uint32_t s0, uint32_t *i)
{
    const uint32_t N = p->samples_per_step;
    if (n < s0) {
        *i = n;
        return -1;
    }
    int32_t j = (int32_t)((n - s0) / N);
    *i = (n - s0) % N;
    if (j >= (int32_t)p->k) {
        j = (int32_t)p->k - 1;
        *i = N;
    }
    return j;
}

/* The rest shifts of hip_mode 1 (docs/gait.md "Start and stop at rest"; the reference is
 * marcha.gait.reference.rest_shift / rest_plan): over the start phase (sample i = 0..S0) and over
 * the last double support (i - Nss = 0..S0) the ZMP reference adds alpha * 4 u (1 - u), u the
 * fraction of the phase, kept as a_q16 = alpha * 4 / S0^2 in Q16 um, so the shift is
 * a_q16 * i (S0 - i) / 2^16. on[0] / on[1]: the start / end shift is applied (set only where a
 * call reaches that phase; 0 = the straight lines of the spec). */
typedef struct {
    int64_t a_q16[2][2];                                   /* [start | end][x | y] */
    uint8_t on[2];
} ct_rest_t;

static int32_t rest_bump_um(int64_t a_q16, uint32_t i, uint32_t s0)
{
    const int64_t v = a_q16 * (int64_t)(i * (s0 - i));     /* |a_q16| < 2^35 / S0^2: < 2^35 */
    return (int32_t)(v >= 0 ? (v + (1 << 15)) >> 16 : -((-v + (1 << 15)) >> 16));
}

/* the ZMP reference of hip_mode 1: zmp_ref plus the rest shifts (rest NULL: zmp_ref) */
static void zmp_plan(const gait_params_t *p, int32_t j, uint32_t i, uint32_t s0, const ct_rest_t *rest,
                     int32_t out_um[2])
{
    zmp_ref(p, j, i, s0, out_um);
    if (rest == NULL) return;
    if (j < 0) {
        if (!rest->on[0]) return;
        for (int c = 0; c < 2; c++) out_um[c] += rest_bump_um(rest->a_q16[0][c], i, s0);
        return;
    }
    const uint32_t nss = p->samples_per_step - s0;
    if (!rest->on[1] || j != (int32_t)p->k - 1 || i < nss) return;
    for (int c = 0; c < 2; c++) out_um[c] += rest_bump_um(rest->a_q16[1][c], i - nss, s0);
}

/* A walker over the sample grid for the cart-table sums: global sample m as (step j, sample i),
 * moved by one sample without a division. It stops at the walk's ends (the kernel holds the ZMP
 * reference beyond them). cur_next / cur_prev return 1 when the ZMP reference may have changed,
 * 0 when it cannot have: the cursor did not move, or it moved inside one single support with
 * Zx = 0 (where the reference is held: zmp_ref), so the caller keeps its value. */
typedef struct {
    int32_t j;
    uint32_t i, m;
} ct_cursor_t;

static void cur_init(const gait_params_t *p, uint32_t m, uint32_t s0, ct_cursor_t *c)
{
    c->m = m;
    c->j = locate(p, m, s0, &c->i);
}

static int cur_next(const gait_params_t *p, uint32_t s0, uint32_t last, ct_cursor_t *c)
{
    if (c->m >= last) return 0;
    c->m++;
    c->i++;
    if (c->j < 0) {
        if (c->i == s0) {
            c->j = 0;
            c->i = 0;
        }
        return 1;
    }
    if (c->i == p->samples_per_step && c->j < (int32_t)p->k - 1) {
        c->j++;
        c->i = 0;
        return 1;
    }
    return c->i >= p->samples_per_step - s0 || p->zx_um != 0;   /* 0: still in a held single support */
}

static int cur_prev(const gait_params_t *p, uint32_t s0, ct_cursor_t *c)
{
    if (c->m == 0u) return 0;
    c->m--;
    if (c->i > 0u) {
        c->i--;
        return c->j < 0 || c->i + 1u >= p->samples_per_step - s0 || p->zx_um != 0;   /* 0: came from a held single support */
    }
    if (c->j == 0) {
        c->j = -1;
        c->i = s0 - 1u;
    } else {
        c->j--;
        c->i = p->samples_per_step - 1u;
    }
    return 1;
}

static void fill(const gait_params_t *p, int32_t j, uint32_t i, uint32_t s0, int32_t tau_us, int single,
                 gait_sample_t *o)
{
    if (j < 0) {                                           /* standing start phase */
        o->phase = GAIT_PHASE_START;
        o->support = GAIT_SUPPORT_BOTH;
        o->foot[MODEL_RIGHT] = (vec3_um_t){ 0, -p->lcp_um, 0 };
        o->foot[MODEL_LEFT] = (vec3_um_t){ 0, p->lcp_um, 0 };
        zmp_ref(p, j, i, s0, o->zmp_um);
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
    } else {
        o->foot[sw] = (vec3_um_t){ xb, ys * p->lcp_um, 0 };
        o->phase = GAIT_PHASE_DOUBLE;
        o->support = GAIT_SUPPORT_BOTH;
    }
    zmp_ref(p, j, i, s0, o->zmp_um);
}

/* ---------------------------------------------------------------- cart-table hip (hip_mode 1) */
/* The hip x, y whose cart-table ZMP (CoM = hip, height Zc) is the ZMP reference on every sample
 * (docs/gait.md "Cart-table hip"; the reference is marcha.gait.reference.cart_table_hip):
 *   c[n] = conv[n] + (zmp[0] - conv[0]) r^n + (zmp[L] - conv[L]) r^(L-n),   L = count - 1,
 *   conv[n] = sum_{k=-K..K} r^|k| zmp[clamp(n+k)] / sum_{k=-K..K} r^|k|,
 * hip.x = c.x + Dcp, hip.y = c.y, acc = (c - zmp) g / Zc, vel = central difference of c.
 * Stateless per sample: every call rebuilds the kernel (r, K, 1/W) and sums over the window. */

/* round(a 2^30 / b) for 0 <= a <= b < 2^62: restoring division, 31 quotient bits (no 64-bit
 * division call) */
static int32_t ratio_q30(uint64_t a, uint64_t b)
{
    uint64_t q = 0;
    for (int bit = 0; bit < 31; bit++) {
        a <<= 1;
        q <<= 1;
        if (a >= b) {
            a -= b;
            q |= 1u;
        }
    }
    return (int32_t)((q + 1u) >> 1);
}

static uint32_t bits64(uint64_t x) { return x ? 64u - (uint32_t)__builtin_clzll(x) : 0u; }

/* r = 1 + b/2 - sqrt(b + b^2/4), b = g dt^2 / Zc, in the cancellation-free form
 * r = 2 / (2 + b + sqrt(b (4 + b))) = 2D / (2D + M + sqrt(M (M + 4D))) with M = g dt^2 and
 * D = Zc 10^12 (g um/s^2, dt us, Zc um: the same unit). M <= 9.81e6 * 1.25e6^2 = 1.53e19 fits a
 * uint64 (dt <= 1.25 s: T <= 5 s, N >= 4); both are shifted right alike (the ratio stays) until
 * M (M + 4D) fits 64 bits, which keeps >= 22 significant bits in M (b >= 6e-6 at dt 0.4 ms, Zc
 * 250 mm: r's relative error < 1e-9). */
static int32_t ct_decay_q30(const gait_params_t *p)
{
    const uint64_t dt = (uint64_t)gait_sample_period_us(p);
    uint64_t m = (uint64_t)MODEL_G_UM_S2 * dt * dt;
    uint64_t d = (uint64_t)p->zc_um * 1000000000000ull;
    const uint32_t bm = bits64(m), bd = bits64(d) + 2u;   /* bits of M and of 4D */
    const uint32_t need = bm + (bd > bm ? bd : bm) + 1u;  /* >= bits of M (M + 4D) */
    if (need > 64u) {
        const uint32_t s = (need - 64u + 1u) / 2u;        /* each shift removes one bit from both */
        m >>= s;
        d >>= s;
    }
    const uint64_t root = fx_isqrt64(m * (m + 4u * d));
    return ratio_q30(2u * d, 2u * d + m + root);
}

/* The kernel: decay r (returned, Q30), half-width K (weights r^k >= the cutoff, k <= K) and the
 * weight sum W = 1 + 2 (r + ... + r^K), Q30 */
static int32_t ct_kernel(const gait_params_t *p, uint16_t *k_out, int64_t *wsum_out)
{
    const int32_t r = ct_decay_q30(p);
    int32_t w = (int32_t)Q30;
    int64_t wsum = Q30;
    uint16_t k = 0;
    while (k < GAIT_CT_K_MAX) {
        const int32_t wn = (int32_t)mulq30(w, r);
        if (wn < GAIT_CT_W_MIN_Q30) break;
        w = wn;
        k++;
        wsum += 2 * (int64_t)w;
    }
    *k_out = k;
    *wsum_out = wsum;
    return r;
}

/* r^e in Q30 (square and multiply; 0 once below the cutoff's square, where no caller looks) */
static int32_t ct_pow_q30(int32_t r_q30, uint32_t e)
{
    int64_t acc = Q30, b = r_q30;
    while (e && acc >= GAIT_CT_W_MIN_Q30) {
        if (e & 1u) acc = mulq30(acc, b);
        e >>= 1;
        b = mulq30(b, b);
        if (b == 0) {
            if (e) acc = 0;
            break;
        }
    }
    return (int32_t)acc;
}

/* x * f / 2^30 rounded, for any int64 x (split so no product exceeds 2^63) */
static int64_t mul_q30_wide(int64_t x, int32_t f_q30)
{
    const int64_t hi = x >> 30, lo = x & (Q30 - 1);
    return hi * f_q30 + ((lo * f_q30 + (Q30 >> 1)) >> 30);
}

/* x / d rounded to nearest (d > 0) */
static int64_t div_round(int64_t x, int64_t d) { return x >= 0 ? (x + d / 2) / d : -((-x + d / 2) / d); }

/* normalized weight w / W in Q30 from the unnormalized Q30 weight w and inv = 2^62 / W */
static int32_t ct_norm(int32_t w_q30, uint32_t inv) { return (int32_t)(((uint64_t)(uint32_t)w_q30 * inv + (1u << 31)) >> 32); }

/* conv[centre] - zmp[centre] (Q30 um, x and y) at an end of the walk (centre 0 or last): the side
 * beyond the end is held at zmp[centre], so only the inner side counts */
static void ct_end_sum(const gait_params_t *p, uint32_t centre, int forward, int32_t r, uint16_t K, uint32_t inv,
                       uint32_t s0, uint32_t last, const ct_rest_t *rest, int64_t out_q30[2])
{
    int32_t z0[2], z[2];
    ct_cursor_t cur;
    cur_init(p, centre, s0, &cur);
    zmp_plan(p, cur.j, cur.i, s0, rest, z0);
    z[0] = z0[0];
    z[1] = z0[1];
    int64_t sx = 0, sy = 0;
    int32_t w = (int32_t)Q30;
    for (uint32_t d = 1; d <= K; d++) {
        w = (int32_t)mulq30(w, r);
        const int32_t wn = ct_norm(w, inv);
        if (forward ? cur_next(p, s0, last, &cur) : cur_prev(p, s0, &cur)) zmp_plan(p, cur.j, cur.i, s0, rest, z);
        sx += (int64_t)wn * (z[0] - z0[0]);
        sy += (int64_t)wn * (z[1] - z0[1]);
    }
    out_q30[0] = sx;
    out_q30[1] = sy;
}

/* The rest shift of one end (forward: the start, else the end): S = sum_{d=1..K} w'(d) (z[d] - z[0])
 * on the straight reference (Q30 um, ct_end_sum), B = sum_{d=1..S0} w'(d) d (S0 - d) (Q30), and
 * a_q16 = -S 2^16 / B, so that the shifted reference has S = 0: its cart-table hip stands at
 * rest at that end. Not inlined: only the calls that reach an end's phase pay for it. */
__attribute__((noinline)) static void ct_rest_end(const gait_params_t *p, int forward, int32_t r, uint16_t K,
                                                 uint32_t inv, uint32_t s0, uint32_t last, int64_t a_q16[2])
{
    int64_t sum[2];
    ct_end_sum(p, forward ? 0u : last, forward, r, K, inv, s0, last, NULL, sum);
    int64_t b = 0;
    int32_t w = (int32_t)Q30;
    for (uint32_t d = 1; d < s0; d++) {
        w = (int32_t)mulq30(w, r);
        b += (int64_t)ct_norm(w, inv) * (int64_t)(d * (s0 - d));   /* < 2^30 S0^2 / 4 < 2^46 */
    }
    for (int c = 0; c < 2; c++) {
        if (b == 0) {                                      /* S0 < 2: no shift fits the phase */
            a_q16[c] = 0;
            continue;
        }
        /* -S 2^16 / B in two divisions: |S| < 2^52 would overflow with the shift */
        const int64_t x = -sum[c];
        const int64_t q = x / b, rem = x - q * b;          /* |rem| < B < 2^46 */
        a_q16[c] = q * 65536 + div_round(rem * 65536, b);
    }
}

/* hip x, y, vel, acc of sample n from the three sums conv[lo|n|hi] - zmp[n] (Q30 um) and the
 * boundary terms (a0, al: conv - zmp at the walk's ends, ra, rb: their powers of r) */
static void ct_finish(const gait_params_t *p, uint32_t n, uint32_t lo, uint32_t hi, const int32_t zn[2],
                      const int64_t s_c[2], const int64_t s_p[2], const int64_t s_m[2], const int64_t a0[2],
                      const int64_t al[2], const int32_t ra[3], const int32_t rb[3], gait_sample_t *o)
{
    const int32_t dt = gait_sample_period_us(p);
    for (int c = 0; c < 2; c++) {
        /* e_m = c[m] - zmp[n], Q30 um (a0, al hold conv - zmp at the ends: the terms subtract) */
        const int64_t s_lo = lo < n ? s_m[c] : s_c[c], s_hi = hi > n ? s_p[c] : s_c[c];
        const int64_t e_lo = s_lo - mul_q30_wide(a0[c], ra[0]) - mul_q30_wide(al[c], rb[hi - lo]);
        const int64_t e_n = s_c[c] - mul_q30_wide(a0[c], ra[n - lo]) - mul_q30_wide(al[c], rb[hi - n]);
        const int64_t e_hi = s_hi - mul_q30_wide(a0[c], ra[hi - lo]) - mul_q30_wide(al[c], rb[0]);
        const int32_t pos = (int32_t)(zn[c] + div_round(e_n, Q30));
        /* acc = (c - zmp) g / Zc: e in Q16 um (|e| < 2^22 um) times g < 2^23.3 stays below 2^62 */
        const int32_t acc = (int32_t)div_round(div_round(e_n, (int64_t)1 << 14) * MODEL_G_UM_S2, (int64_t)p->zc_um << 16);
        /* vel: the difference in Q14 um (< 2^37) times 10^6 < 2^57 */
        const int64_t de_q14 = div_round(e_hi - e_lo, (int64_t)1 << 16);
        const int32_t vel = (int32_t)div_round(de_q14 * US_PER_S, ((int64_t)(hi - lo) * dt) << 14);
        if (c == 0) {
            o->hip.x = pos + p->dcp_um;
            o->hip_vel.x = vel;
            o->hip_acc.x = acc;
        } else {
            o->hip.y = pos;
            o->hip_vel.y = vel;
            o->hip_acc.y = acc;
        }
    }
}

/* not inlined: the spec-hip path (hip_mode 0) keeps its small frame */
__attribute__((noinline)) static void cart_table_hip(const gait_params_t *p, uint32_t n, uint32_t s0, uint32_t last,
                                                    gait_sample_t *o)
{
    /* c is needed at lo, n, hi: the velocity is (c[hi] - c[lo]) / ((hi - lo) dt), central inside,
     * one-sided at the walk's two ends */
    const uint32_t lo = n > 0u ? n - 1u : 0u, hi = n < last ? n + 1u : last;
    uint16_t K;
    int64_t wsum;
    const int32_t r = ct_kernel(p, &K, &wsum);
    /* r^lo and r^(last - hi); a boundary term whose factor is below the cutoff is skipped (this
     * is not the same as lo > K: with K at its cap r^n stays above 2^-16 beyond K) */
    const int32_t pow_a = ct_pow_q30(r, lo), pow_b = ct_pow_q30(r, last - hi);
    /* 1/W as a 32-bit factor: W >= 2^30 (1 + 2^-15) when K >= 1, so 2^62 / W < 2^32 */
    const uint64_t inv64 = ((uint64_t)1 << 62) / (uint64_t)wsum;
    const uint32_t inv = inv64 > 0xFFFFFFFFull ? 0xFFFFFFFFu : (uint32_t)inv64;

    /* the rest shifts, for the calls whose samples reach the start phase or the last double
     * support (the window lo - K - 1 .. hi + K + 1 and the end sums' 0..K, last - K..last) */
    ct_rest_t rest = { { { 0, 0 }, { 0, 0 } }, { 0u, 0u } };
    const uint32_t reach = (uint32_t)K + 2u;
    const uint32_t first = pow_a >= GAIT_CT_W_MIN_Q30 || n < reach ? 0u : n - reach;
    const uint32_t final = pow_b >= GAIT_CT_W_MIN_Q30 || n + reach > last ? last : n + reach;
    if (first < s0) {
        ct_rest_end(p, 1, r, K, inv, s0, last, rest.a_q16[0]);
        rest.on[0] = 1u;
    }
    if (final + s0 > last) {
        ct_rest_end(p, 0, r, K, inv, s0, last, rest.a_q16[1]);
        rest.on[1] = 1u;
    }

    /* the three sums conv[lo|n|hi] - zmp[n] in one pass outwards from n: at distance d the
     * samples n + d (a) and n - d (b), weights w'(d-1), w'(d), w'(d+1) normalized (0 beyond K):
     *   centre n:      w'(d) (a + b)
     *   centre n +- 1: w'(d-1) a + w'(d+1) b  and  w'(d+1) a + w'(d-1) b,
     * kept as their sum (w'(d-1) + w'(d+1)) (a + b) and difference (w'(d-1) - w'(d+1)) (a - b):
     * three multiply-accumulates an axis. Relative to zmp[n] the terms stay small: a window
     * spans K dt < 3 s (K dt = 11.1 sqrt(Zc/g) x / (2 asinh(x/2)), x = sqrt(b) <= 12.4), i.e. at
     * most 16 steps of T >= 0.2 s, over which the ZMP reference moves < 16 * 160 mm < 2^22 um; the
     * normalized weights sum to 2^30, so a sum stays below 2^52. */
    int32_t zn[2], za[2], zb[2];
    ct_cursor_t fwd, bwd;
    cur_init(p, n, s0, &fwd);
    zmp_plan(p, fwd.j, fwd.i, s0, &rest, zn);
    o->zmp_um[0] = zn[0];
    o->zmp_um[1] = zn[1];
    bwd = fwd;
    za[0] = zb[0] = zn[0];
    za[1] = zb[1] = zn[1];
    int64_t sc_x = 0, sc_y = 0, st_x = 0, st_y = 0, sd_x = 0, sd_y = 0;
    int32_t w_next = K >= 1u ? (int32_t)mulq30(Q30, r) : 0;            /* unnormalized w(d + 1) */
    int32_t wm = ct_norm((int32_t)Q30, inv), wc = ct_norm(w_next, inv);
    int32_t w_ahead = K >= 2u ? (int32_t)mulq30(w_next, r) : 0;        /* w(d + 2) */
    for (uint32_t d = 1; d <= (uint32_t)K + 1u; d++) {
        const int32_t wp = d + 1u <= K ? ct_norm(w_ahead, inv) : 0;
        if (cur_next(p, s0, last, &fwd)) zmp_plan(p, fwd.j, fwd.i, s0, &rest, za);   /* held at the ends */
        if (cur_prev(p, s0, &bwd)) zmp_plan(p, bwd.j, bwd.i, s0, &rest, zb);
        const int32_t ws = wm + wp, wd = wm - wp;
        const int32_t ax = za[0] - zn[0], bx = zb[0] - zn[0], ay = za[1] - zn[1], by = zb[1] - zn[1];
        sc_x += (int64_t)wc * (ax + bx);
        st_x += (int64_t)ws * (ax + bx);
        sd_x += (int64_t)wd * (ax - bx);
        sc_y += (int64_t)wc * (ay + by);
        st_y += (int64_t)ws * (ay + by);
        sd_y += (int64_t)wd * (ay - by);
        wm = wc;
        wc = wp;
        w_ahead = d + 2u <= K ? (int32_t)mulq30(w_ahead, r) : 0;
    }
    /* centre n, n + 1, n - 1 (the sum of the two side sums is even: 2 w'(d-1) a + 2 w'(d+1) b) */
    const int64_t s_c[2] = { sc_x, sc_y };
    const int64_t s_p[2] = { (st_x + sd_x) / 2, (st_y + sd_y) / 2 }, s_m[2] = { (st_x - sd_x) / 2, (st_y - sd_y) / 2 };

    /* boundary terms (zmp[0] - conv[0]) r^m and (zmp[L] - conv[L]) r^(L-m) for m = lo, n, hi */
    int64_t a0[2] = { 0, 0 }, al[2] = { 0, 0 };
    int32_t ra[3] = { 0, 0, 0 }, rb[3] = { 0, 0, 0 };                  /* r^(lo+i), r^(last-hi+i) */
    if (pow_a >= GAIT_CT_W_MIN_Q30) {
        ct_end_sum(p, 0u, 1, r, K, inv, s0, last, &rest, a0);
        ra[0] = pow_a;
        for (int q = 1; q < 3; q++) ra[q] = (int32_t)mulq30(ra[q - 1], r);
    }
    if (pow_b >= GAIT_CT_W_MIN_Q30) {
        ct_end_sum(p, last, 0, r, K, inv, s0, last, &rest, al);
        rb[0] = pow_b;
        for (int q = 1; q < 3; q++) rb[q] = (int32_t)mulq30(rb[q - 1], r);
    }
    ct_finish(p, n, lo, hi, zn, s_c, s_p, s_m, a0, al, ra, rb, o);
}

/* The per-walk constants of the cart-table hip, computed once per parameter set (issue 14: the
 * firmware planner's windowed correction samples ~500 instants a window): the kernel (r, K, 1/W),
 * both rest shifts, the two end sums conv - zmp at the walk's ends (with the rest shifts) and the
 * prefix sums P(d) = w'(0) + ... + w'(d - 1) of the normalized weights (w' = 0 beyond K) when
 * K + 4 <= GAIT_CT_MEMO_W. A fixed-size static table; its key is every parameter these depend on
 * (the ZMP reference's and the kernel's). */
#define GAIT_CT_MEMO_W 128
#define GAIT_CT_MEMO_KEYS 9
typedef struct {
    uint8_t valid;
    int32_t key[GAIT_CT_MEMO_KEYS];                        /* t, N, Tsd, k, Lp, Lcp, Zc, Zy, Zx */
    int32_t r;
    uint16_t K;
    uint32_t inv;
    ct_rest_t rest;
    int64_t a0[2], al[2];                                  /* conv - zmp at 0 and at last, Q30 um */
    uint8_t tabled;                                        /* psum holds P(0..GAIT_CT_MEMO_W - 1) */
    int32_t psum[GAIT_CT_MEMO_W];                          /* Q30, P(K + 1) = sum_{0..K} w' < 2^30 */
} ct_memo_t;

static ct_memo_t ct_memo;

static const ct_memo_t *ct_constants(const gait_params_t *p, uint32_t s0, uint32_t last)
{
    /* Zy, Zx: the ZMP reference near the walk's ends (the start phase runs to step 0's sole point,
     * the last double support from its single support's end), hence the rest shifts and end sums */
    const int32_t key[GAIT_CT_MEMO_KEYS] = { p->t_us, (int32_t)p->samples_per_step, p->tsd_us, (int32_t)p->k,
                                             p->lp_um, p->lcp_um, p->zc_um, p->zy_um, p->zx_um };
    ct_memo_t *m = &ct_memo;
    if (m->valid) {
        int same = 1;
        for (int i = 0; i < GAIT_CT_MEMO_KEYS; i++) same &= m->key[i] == key[i];
        if (same) return m;
    }
    int64_t wsum;
    m->r = ct_kernel(p, &m->K, &wsum);
    /* 1/W as a 32-bit factor: W >= 2^30 (1 + 2^-15) when K >= 1, so 2^62 / W < 2^32 */
    const uint64_t inv64 = ((uint64_t)1 << 62) / (uint64_t)wsum;
    m->inv = inv64 > 0xFFFFFFFFull ? 0xFFFFFFFFu : (uint32_t)inv64;
    ct_rest_end(p, 1, m->r, m->K, m->inv, s0, last, m->rest.a_q16[0]);
    ct_rest_end(p, 0, m->r, m->K, m->inv, s0, last, m->rest.a_q16[1]);
    m->rest.on[0] = m->rest.on[1] = 1u;
    ct_end_sum(p, 0u, 1, m->r, m->K, m->inv, s0, last, &m->rest, m->a0);
    ct_end_sum(p, last, 0, m->r, m->K, m->inv, s0, last, &m->rest, m->al);
    m->tabled = (uint32_t)m->K + 4u <= GAIT_CT_MEMO_W;
    if (m->tabled) {
        int32_t w = (int32_t)Q30, acc = 0;
        for (uint32_t d = 0; d < GAIT_CT_MEMO_W; d++) {
            m->psum[d] = acc;
            if (d <= m->K) acc += ct_norm(w, m->inv);
            w = (int32_t)mulq30(w, m->r);
        }
    }
    for (int i = 0; i < GAIT_CT_MEMO_KEYS; i++) m->key[i] = key[i];
    m->valid = 1u;
    return m;
}

/* lerp_um(a, b, i, den) = a + sgn floor((|b - a| i + den/2) / den) walked one index at a time
 * without a division (issue 14's moving ZMP: the cart-table sums over a single support with Zx > 0
 * sample every point of its line): q, r the quotient and remainder at the walker's index */
typedef struct {
    int32_t a, sgn, q, r, dq, dr, den;
} ct_lerp_t;

static void lerp_init(ct_lerp_t *w, int32_t a_um, int32_t b_um, int32_t i, int32_t den)
{
    const int32_t d = b_um - a_um, ad = d < 0 ? -d : d;   /* |d| i < 2^28 as lerp_um's product */
    const int32_t num = ad * i + den / 2;
    w->a = a_um;
    w->sgn = d < 0 ? -1 : 1;
    w->den = den;
    w->dq = ad / den;
    w->dr = ad - w->dq * den;
    w->q = num / den;
    w->r = num - w->q * den;
}

__attribute__((always_inline)) static inline int32_t lerp_value(const ct_lerp_t *w) { return w->sgn < 0 ? w->a - w->q : w->a + w->q; }

__attribute__((always_inline)) static inline void lerp_step(ct_lerp_t *w, int forward)
{
    if (forward) {
        w->q += w->dq;
        w->r += w->dr;
        if (w->r >= w->den) {
            w->r -= w->den;
            w->q++;
        }
    } else {
        w->q -= w->dq;
        w->r -= w->dr;
        if (w->r < 0) {
            w->r += w->den;
            w->q--;
        }
    }
}

/* The straight piece of the ZMP reference under the sole (zmp_ref_sole) that sample i of step j
 * lies on: a single support (x moving when Zx > 0, y held) or the double support to the next
 * step's start, as x and y walkers at i; returns its samples from i on in the direction walked
 * (i included), 0 where the rest shifts add their bump (the start phase, the last double support). */
static uint32_t sole_piece(const gait_params_t *p, int32_t j, uint32_t i, uint32_t s0, int forward, ct_lerp_t w[2])
{
    const uint32_t N = p->samples_per_step, nss = N - s0;
    if (j < 0 || (j >= (int32_t)p->k - 1 && i >= nss)) return 0u;
    int32_t a[2], b[2];
    sole_zmp_end(p, j, 0, a);
    if (i < nss) {
        lerp_init(&w[0], a[0], a[0] + 2 * p->zx_um, (int32_t)i, (int32_t)nss);
        lerp_init(&w[1], a[1], a[1], (int32_t)i, (int32_t)nss);
        return forward ? nss - i : i + 1u;
    }
    a[0] += 2 * p->zx_um;                                  /* the single support's end */
    sole_zmp_end(p, j + 1, 0, b);
    lerp_init(&w[0], a[0], b[0], (int32_t)(i - nss), (int32_t)s0);
    lerp_init(&w[1], a[1], b[1], (int32_t)(i - nss), (int32_t)s0);
    return forward ? N - i : i - nss + 1u;
}

/* One side of the window around n (forward: n + d, else n - d, d = 1..K+1, held at the walk's
 * ends): acc[k][c] = sum_d w'(d + k - 1) (z[n +- d] - z[n]), k = 0..2. Where the ZMP reference
 * stays (the rest of a single support with Zx = 0, beyond the walk's end) a run of samples d1..d2 adds
 * (z - z[n]) (P(d2 + k) - P(d1 + k - 1)) at once: the same integer sum. Under the sole (Zy or Zx
 * > 0) a straight piece of the reference (sole_piece) is summed sample by sample from its two
 * walkers and the weights w'(d) = P(d + 1) - P(d): the same integers as zmp_plan's, no division. */
static void ct_side(const gait_params_t *p, const ct_cursor_t *from, int forward, uint32_t s0, uint32_t last,
                    const ct_memo_t *m, const int32_t zn[2], int64_t acc[3][2])
{
    ct_cursor_t c = *from;
    int32_t z[2] = { zn[0], zn[1] };
    int64_t x0 = 0, x1 = 0, x2 = 0, y0 = 0, y1 = 0, y2 = 0;
    const int32_t *ps = m->psum;
    const uint32_t dmax = (uint32_t)m->K + 1u, nss = p->samples_per_step - s0;
    const int sole = (p->zx_um | p->zy_um) != 0;
    for (uint32_t d = 1; d <= dmax;) {
        const uint32_t m0 = c.m;
        const int moved_ref = forward ? cur_next(p, s0, last, &c) : cur_prev(p, s0, &c);
        ct_lerp_t lw[2];
        uint32_t len;
        if (sole && c.m != m0 && (c.i >= nss || p->zx_um != 0) &&
            (len = sole_piece(p, c.j, c.i, s0, forward, lw)) > 0u) {
            /* samples d..e on the piece: e <= K + 1, so P(e + 2) is in the table (K + 4 <= its size) */
            const uint32_t e = d + len - 1u < dmax ? d + len - 1u : dmax;
            int32_t p0 = ps[d - 1u], p1 = ps[d], p2 = ps[d + 1u];
            if (c.i < nss) {   /* single support: y held (a run as above), x on its line */
                const int32_t dy = lw[1].a - zn[1];
                y0 += (int64_t)(ps[e] - p0) * dy;
                y1 += (int64_t)(ps[e + 1u] - p1) * dy;
                y2 += (int64_t)(ps[e + 2u] - p2) * dy;
                z[1] = lw[1].a;
                for (uint32_t t = d;; t++) {
                    const int32_t p3 = ps[t + 2u];
                    z[0] = lerp_value(&lw[0]);
                    const int32_t dx = z[0] - zn[0];
                    x0 += (int64_t)(p1 - p0) * dx;
                    x1 += (int64_t)(p2 - p1) * dx;
                    x2 += (int64_t)(p3 - p2) * dx;
                    if (t == e) break;
                    p0 = p1;
                    p1 = p2;
                    p2 = p3;
                    lerp_step(&lw[0], forward);
                }
            } else {
                for (uint32_t t = d;; t++) {
                    const int32_t p3 = ps[t + 2u];
                    z[0] = lerp_value(&lw[0]);
                    z[1] = lerp_value(&lw[1]);
                    const int32_t dx = z[0] - zn[0], dy = z[1] - zn[1];
                    const int32_t wa = p1 - p0, wb = p2 - p1, wc = p3 - p2;
                    x0 += (int64_t)wa * dx;
                    x1 += (int64_t)wb * dx;
                    x2 += (int64_t)wc * dx;
                    y0 += (int64_t)wa * dy;
                    y1 += (int64_t)wb * dy;
                    y2 += (int64_t)wc * dy;
                    if (t == e) break;
                    p0 = p1;
                    p1 = p2;
                    p2 = p3;
                    lerp_step(&lw[0], forward);
                    lerp_step(&lw[1], forward);
                }
            }
            const uint32_t jump = e - d;                   /* inside the piece: j stays */
            c.m = forward ? c.m + jump : c.m - jump;
            c.i = forward ? c.i + jump : c.i - jump;
            d = e + 1u;
            continue;
        }
        if (moved_ref) zmp_plan(p, c.j, c.i, s0, &m->rest, z);
        /* samples after this one (outwards) with the same reference */
        uint32_t run = 0;
        if (forward ? c.m >= last : c.m == 0u)
            run = dmax;
        else if (c.j >= 0 && c.i < nss && p->zx_um == 0)   /* held single support (Zx > 0: it moves) */
            run = forward ? nss - 1u - c.i : c.i;
        const uint32_t e = d + run < dmax ? d + run : dmax;
        const int32_t dx = z[0] - zn[0], dy = z[1] - zn[1];
        const int64_t wa = ps[e] - ps[d - 1u], wb = ps[e + 1u] - ps[d], wc = ps[e + 2u] - ps[d + 1u];
        x0 += wa * dx;
        x1 += wb * dx;
        x2 += wc * dx;
        y0 += wa * dy;
        y1 += wb * dy;
        y2 += wc * dy;
        if (e > d) {   /* the cursor jumps over the run (inside one single support, or held) */
            const uint32_t jump = e - d;
            if (!(forward ? c.m >= last : c.m == 0u)) {
                c.m = forward ? c.m + jump : c.m - jump;
                c.i = forward ? c.i + jump : c.i - jump;
            }
        }
        d = e + 1u;
    }
    acc[0][0] = x0; acc[1][0] = x1; acc[2][0] = x2;
    acc[0][1] = y0; acc[1][1] = y1; acc[2][1] = y2;
}

/* the tabled path of cart_table_hip: the same sums (exact integers, any order) over the memo */
static void cart_table_hip_tabled(const gait_params_t *p, uint32_t n, uint32_t s0, uint32_t last,
                                  const ct_memo_t *m, gait_sample_t *o)
{
    const uint32_t lo = n > 0u ? n - 1u : 0u, hi = n < last ? n + 1u : last;
    const int32_t r = m->r;
    const int32_t pow_a = ct_pow_q30(r, lo), pow_b = ct_pow_q30(r, last - hi);
    int32_t zn[2];
    ct_cursor_t cur;
    cur_init(p, n, s0, &cur);
    zmp_plan(p, cur.j, cur.i, s0, &m->rest, zn);
    o->zmp_um[0] = zn[0];
    o->zmp_um[1] = zn[1];
    int64_t fa[3][2], ba[3][2];   /* [w'(d-1) | w'(d) | w'(d+1)] x [x | y], forward (a) and backward (b) */
    ct_side(p, &cur, 1, s0, last, m, zn, fa);
    ct_side(p, &cur, 0, s0, last, m, zn, ba);
    /* centre n: w'(d) (a + b); n + 1: w'(d-1) a + w'(d+1) b; n - 1: w'(d+1) a + w'(d-1) b */
    const int64_t s_c[2] = { fa[1][0] + ba[1][0], fa[1][1] + ba[1][1] };
    const int64_t s_p[2] = { fa[0][0] + ba[2][0], fa[0][1] + ba[2][1] };
    const int64_t s_m[2] = { fa[2][0] + ba[0][0], fa[2][1] + ba[0][1] };
    const int64_t zero[2] = { 0, 0 };
    const int64_t *a0 = zero, *al = zero;
    int32_t ra[3] = { 0, 0, 0 }, rb[3] = { 0, 0, 0 };                  /* r^(lo+i), r^(last-hi+i) */
    if (pow_a >= GAIT_CT_W_MIN_Q30) {
        a0 = m->a0;
        ra[0] = pow_a;
        for (int q = 1; q < 3; q++) ra[q] = (int32_t)mulq30(ra[q - 1], r);
    }
    if (pow_b >= GAIT_CT_W_MIN_Q30) {
        al = m->al;
        rb[0] = pow_b;
        for (int q = 1; q < 3; q++) rb[q] = (int32_t)mulq30(rb[q - 1], r);
    }
    ct_finish(p, n, lo, hi, zn, s_c, s_p, s_m, a0, al, ra, rb, o);
}

int32_t gait_ct_kernel(const gait_params_t *p, uint16_t *k_out)
{
    /* the walk's memo (ct_constants) for a walk with a start phase; the kernel alone otherwise (a
     * sample period longer than Tsd: no walk, but the kernel is defined) */
    if (usable(p) && gait_sample_count(p) >= 2u && gait_start_samples(p) >= 1u) {
        const ct_memo_t *m = ct_constants(p, gait_start_samples(p), gait_sample_count(p) - 1u);
        if (k_out) *k_out = m->K;
        return m->r;
    }
    uint16_t k;
    int64_t wsum;
    const int32_t r = ct_kernel(p, &k, &wsum);
    if (k_out) *k_out = k;
    return r;
}

/* the samples' common part: everything but the cart-table hip, the polygon and the joint references */
static int sample_base(const gait_params_t *p, uint32_t n, uint32_t count, uint32_t s0, gait_sample_t *out)
{
    if (count == 0u || n >= count || out == NULL) return -1;
    const int32_t dt = gait_sample_period_us(p);
    const uint32_t N = p->samples_per_step;
    uint32_t i;
    const int32_t j = locate(p, n, s0, &i);
    const int single = j >= 0 && i < N - s0;
    out->n = n;
    out->t_us = (int32_t)n * dt;
    out->step = (int16_t)j;
    out->i = (uint16_t)i;
    fill(p, j, i, s0, (int32_t)i * dt, single, out);
    return 0;
}

int gait_sample_at(const gait_params_t *p, uint32_t n, gait_sample_t *out)
{
    const uint32_t count = gait_sample_count(p);
    const uint32_t s0 = count ? gait_start_samples(p) : 0u;
    if (sample_base(p, n, count, s0, out) != 0) return -1;
    if (p->hip_mode == 1u) {
        const ct_memo_t *m = ct_constants(p, s0, count - 1u);
        if (m->tabled)
            cart_table_hip_tabled(p, n, s0, count - 1u, m, out);
        else
            cart_table_hip(p, n, s0, count - 1u, out);
    }
    if (n == count - 1u) out->phase = GAIT_PHASE_END;
    support_polygon(out);
    gait_joint_refs(p, out->t_us, out->phase_human, out->q_bam);
    return 0;
}

int gait_sample_base_at(const gait_params_t *p, uint32_t n, gait_sample_t *out)
{
    const uint32_t count = gait_sample_count(p);
    const uint32_t s0 = count ? gait_start_samples(p) : 0u;
    if (sample_base(p, n, count, s0, out) != 0) return -1;
    if (p->hip_mode == 1u) {   /* the ZMP reference with the rest shifts, as cart_table_hip sets it */
        const ct_memo_t *m = ct_constants(p, s0, count - 1u);
        ct_cursor_t c;
        cur_init(p, n, s0, &c);
        zmp_plan(p, c.j, c.i, s0, &m->rest, out->zmp_um);
    }
    if (n == count - 1u) out->phase = GAIT_PHASE_END;
    out->poly_n = 0u;
    return 0;
}

int gait_sample(const gait_params_t *p, uint16_t step_index, uint16_t sample_index, gait_sample_t *out)
{
    if (!usable(p) || step_index >= p->k || sample_index > p->samples_per_step) return -1;
    if (sample_index == p->samples_per_step && step_index != p->k - 1u) return -1;
    return gait_sample_at(p, gait_start_samples(p) + (uint32_t)step_index * p->samples_per_step + sample_index, out);
}

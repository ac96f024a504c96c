/* gait: reference trajectories of spec section 2 in fixed point (see gait.h): the samples (hip and
 * feet trajectories, phases, support), with the cart-table hip of hip_mode 1 (docs/gait.md
 * "Cart-table hip"). The parts: see gait_internal.h.
 * The double-precision reference is host/marcha/gait/reference.py; test/test_gait checks this code against
 * it through test/vectors/gait_vectors.h. */
#include "gait_internal.h"

#include "fixmath.h"

void gait_q5_q30(int32_t u_q30, int64_t out_q30[3])
{
    const int64_t u = u_q30;
    const int64_t u2 = mulq30(u, u), u3 = mulq30(u2, u);
    out_q30[0] = mulq30(u3, 10 * Q30 - 15 * u + 6 * u2);
    const int64_t w = mulq30(u, Q30 - u);                 /* u (1 - u) */
    out_q30[1] = 30 * mulq30(w, w);
    out_q30[2] = 60 * mulq30(w, Q30 - 2 * u);
}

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

void gait_pivot(const gait_walk_t *w, int32_t j, int32_t num, int32_t den, int32_t out_um[2])
{
    gait_pivot_inline(w, j, num, den, out_um);
}

static void fill(const gait_walk_t *w, int32_t j, uint32_t i, uint32_t s0, int32_t tau_us, int single,
                 gait_sample_t *o)
{
    const gait_params_t *p = w->p;
    if (j < 0) {                                           /* standing start phase */
        o->phase = GAIT_PHASE_START;
        o->support = GAIT_SUPPORT_BOTH;
        if (w->ring) {
            const int32_t x0 = footprint_x(w, 0), y0 = footprint_y(w, 0), x1 = footprint_x(w, -1), y1 = footprint_y(w, -1);
            o->foot[MODEL_RIGHT] = (vec3_um_t){ x0, y0, 0 };
            o->foot[MODEL_LEFT] = (vec3_um_t){ x1, y1, 0 };
            o->hip = (vec3_um_t){ p->dcp_um + (x0 + x1) / 2, (y0 + y1) / 2, p->hc_um };
        } else {
            o->foot[MODEL_RIGHT] = (vec3_um_t){ 0, -p->lcp_um, 0 };
            o->foot[MODEL_LEFT] = (vec3_um_t){ 0, p->lcp_um, 0 };
            o->hip = (vec3_um_t){ p->dcp_um, 0, p->hc_um };
        }
        gait_zmp_ref(w, j, i, s0, o->zmp_um);
        o->hip_vel = (vec3_um_t){ 0, 0, 0 };
        o->hip_acc = (vec3_um_t){ 0, 0, 0 };
        return;
    }
    const int32_t k = walk_k(w);
    const int sup = (j % 2 == 0) ? MODEL_RIGHT : MODEL_LEFT, sw = 1 - sup;
    const int32_t sgn = (sup == MODEL_RIGHT) ? -1 : 1;     /* towards the support foot */
    const int32_t fx = footprint_x(w, j), fy = footprint_y(w, j);
    const int32_t xb = footprint_x_clamped(w, j + 1), yb = footprint_y(w, j + 1);   /* the landing (placement k: beside) */
    int64_t q[3];

    /* hip x: one Q5 over the step; the last step stands still */
    const int64_t dx = (j < k - 1) ? (w->ring ? (int64_t)xb - fx : p->lp_um / 2) : 0;
    gait_q5_q30(frac_q30(tau_us, p->t_us), q);
    const int64_t q_step = q[0], q_step1 = q[1], q_step2 = q[2];
    o->hip.x = (int32_t)(p->dcp_um + fx + mulq30(dx, q[0]));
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
    if (w->ring) {   /* the sway about the walking line between the feet, which moves over the step */
        const int32_t m0 = (footprint_y(w, j - 1) + fy) / 2, dm = (fy + yb) / 2 - m0;
        if (m0 != 0 || dm != 0) {
            o->hip.y += m0 + (int32_t)mulq30(dm, q_step);
            o->hip_vel.y += rate1(dm, q_step1, p->t_us);
            o->hip_acc.y += rate2(dm, q_step2, p->t_us);
        }
    }

    /* feet */
    o->foot[sup] = (vec3_um_t){ fx, fy, 0 };
    const int32_t ys = -sgn;                               /* the swing foot's side */
    const uint32_t nss = p->samples_per_step - s0;
    if (single) {
        const int64_t s = frac_q30(tau_us, p->tss_us);
        const int64_t bump = (2 * s <= Q30) ? smooth3_q30(2 * s) : smooth3_q30(2 * Q30 - 2 * s);
        const int64_t c = smooth3_q30(s);
        if (w->ring) {
            int32_t a[2];
            gait_pivot(w, j - 1, 1, 1, a);                  /* where the swing foot lifted off */
            o->foot[sw].x = (int32_t)(a[0] + mulq30((int64_t)xb - a[0], c));
            o->foot[sw].y = (int32_t)(a[1] + mulq30((int64_t)yb - a[1], c) + ys * mulq30((int64_t)p->fp_um - p->lcp_um, bump));
        } else {
            const int32_t xa = footprint_x_clamped(w, j - 1);
            o->foot[sw].x = (int32_t)(xa + mulq30((int64_t)xb - xa, c));
            o->foot[sw].y = (int32_t)(ys * (p->lcp_um + mulq30((int64_t)p->fp_um - p->lcp_um, bump)));
        }
        o->foot[sw].z = (int32_t)mulq30(p->ep_um, bump);
        o->phase = GAIT_PHASE_SINGLE;
        o->support = (sup == MODEL_RIGHT) ? GAIT_SUPPORT_RIGHT : GAIT_SUPPORT_LEFT;
    } else {
        o->foot[sw] = (vec3_um_t){ xb, w->ring ? yb : ys * p->lcp_um, 0 };
        if (footprint_turn(w, j)) {                        /* the trailing foot on its circle */
            int32_t t[2];
            gait_pivot(w, j, (int32_t)(i - nss), (int32_t)s0, t);
            o->foot[sup] = (vec3_um_t){ t[0], t[1], 0 };
        }
        o->phase = GAIT_PHASE_DOUBLE;
        o->support = GAIT_SUPPORT_BOTH;
    }
    gait_zmp_ref(w, j, i, s0, o->zmp_um);
}

/* the tabled path of gait_cart_table_hip: the same sums (exact integers, any order) over the memo */
static void cart_table_hip_tabled(const gait_walk_t *w, uint32_t n, uint32_t s0, uint32_t last,
                                  const ct_memo_t *m, gait_sample_t *o)
{
    const gait_params_t *p = w->p;
    const uint32_t lo = n > 0u ? n - 1u : 0u, hi = n < last ? n + 1u : last;
    const int32_t r = m->r;
    const int32_t pow_a = ct_pow_q30(r, lo), pow_b = m->has_end ? ct_pow_q30(r, last - hi) : 0;
    int32_t zn[2];
    ct_cursor_t cur;
    cur_init(w, n, s0, &cur);
    gait_zmp_plan(w, cur.j, cur.i, s0, &m->rest, zn);
    o->zmp_um[0] = zn[0];
    o->zmp_um[1] = zn[1];
    int64_t fa[3][2], ba[3][2];   /* [w'(d-1) | w'(d) | w'(d+1)] x [x | y], forward (a) and backward (b) */
    gait_ct_side(w, &cur, 1, s0, last, m, zn, fa);
    gait_ct_side(w, &cur, 0, s0, last, m, zn, ba);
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
    gait_ct_finish(p, n, lo, hi, zn, s_c, s_p, s_m, a0, al, ra, rb, o);
}

int32_t gait_ct_kernel(const gait_params_t *p, uint16_t *k_out)
{
    /* the memo's kernel when it holds a walk of these parameters (a footstep ring's walk too: asking
     * for the kernel must not evict the ring walk's memo, which the next sample would rebuild); else
     * the formula walk's memo (gait_ct_constants) for a walk with a start phase; the kernel alone
     * otherwise (a sample period longer than Tsd: no walk, but the kernel is defined) */
    int32_t r_memo;
    uint16_t k_memo;
    if (gait_ct_memo_kernel(p, &r_memo, &k_memo) == 0) {
        if (k_out) *k_out = k_memo;
        return r_memo;
    }
    if (usable(p) && gait_sample_count(p) >= 2u && gait_start_samples(p) >= 1u) {
        const gait_walk_t w = { p, 0 };
        const ct_memo_t *m = gait_ct_constants(&w, gait_start_samples(p), gait_sample_count(p) - 1u);
        if (k_out) *k_out = m->K;
        return m->r;
    }
    uint16_t k;
    int64_t wsum;
    const int32_t r = gait_ct_kernel_sum(p, &k, &wsum);
    if (k_out) *k_out = k;
    return r;
}

uint32_t gait_walk_sample_count(const gait_walk_t *w)
{
    if (!w || !usable(w->p)) return 0u;
    if (!w->ring) return gait_sample_count(w->p);
    const int32_t k = w->ring->k;
    if (k < 1) return 0u;
    if (k == GAIT_K_OPEN) return UINT32_MAX;
    const uint64_t n = (uint64_t)gait_start_samples(w->p) + (uint64_t)k * w->p->samples_per_step + 1u;
    return n >= UINT32_MAX ? UINT32_MAX : (uint32_t)n;
}

/* the samples' common part: everything but the cart-table hip, the polygon and the joint references */
static int sample_base(const gait_walk_t *w, uint32_t n, uint32_t count, uint32_t s0, gait_sample_t *out)
{
    if (count == 0u || n >= count || out == NULL) return -1;
    const gait_params_t *p = w->p;
    const int32_t dt = gait_sample_period_us(p);
    const uint32_t N = p->samples_per_step;
    uint32_t i;
    const int32_t j = locate(w, n, s0, &i);
    const int single = j >= 0 && i < N - s0;
    out->n = n;
    out->t_us = (int32_t)((uint32_t)n * (uint32_t)dt);   /* wraps after 2^31 us of an open walk */
    out->step = (int16_t)j;
    out->i = (uint16_t)i;
    fill(w, j, i, s0, (int32_t)i * dt, single, out);
    return 0;
}

/* gait_walk_sample_at and gait_sample_at: one body, the walk built in its frame (the two doors are
 * tail calls, no frame of their own on the planner's deepest stack) */
static int walk_sample_at(const gait_params_t *p, const gait_ring_t *ring, uint32_t n, gait_sample_t *out)
{
    const gait_walk_t wk = { p, ring }, *w = &wk;
    const uint32_t count = gait_walk_sample_count(w);
    const uint32_t s0 = count ? gait_start_samples(p) : 0u;
    if (sample_base(w, n, count, s0, out) != 0) return -1;
    if (p->hip_mode == 1u) {
        const ct_memo_t *m = gait_ct_constants(w, s0, count - 1u);
        if (m->tabled)
            cart_table_hip_tabled(w, n, s0, count - 1u, m, out);
        else
            gait_cart_table_hip(w, n, s0, count - 1u, out);
    }
    if (n == count - 1u) out->phase = GAIT_PHASE_END;
    support_polygon(out);
    /* the joint references' phase at n modulo the gait cycle of 2N samples (T = N dt exactly): the
     * same phase, without the wrap of t_us on an open walk */
    const uint32_t cyc = 2u * p->samples_per_step;
    gait_joint_refs(p, (int32_t)((n % cyc) * (uint32_t)gait_sample_period_us(p)), out->phase_human, out->q_bam);
    return 0;
}

int gait_walk_sample_at(const gait_walk_t *w, uint32_t n, gait_sample_t *out)
{
    if (!w) return -1;
    return walk_sample_at(w->p, w->ring, n, out);
}

int gait_sample_at(const gait_params_t *p, uint32_t n, gait_sample_t *out)
{
    return walk_sample_at(p, 0, n, out);
}

int gait_walk_sample_base_at(const gait_walk_t *w, uint32_t n, gait_sample_t *out)
{
    const uint32_t count = gait_walk_sample_count(w);
    const uint32_t s0 = count ? gait_start_samples(w->p) : 0u;
    if (sample_base(w, n, count, s0, out) != 0) return -1;
    if (w->p->hip_mode == 1u) {   /* the ZMP reference with the rest shifts, as gait_cart_table_hip sets it */
        const ct_memo_t *m = gait_ct_constants(w, s0, count - 1u);
        ct_cursor_t c;
        cur_init(w, n, s0, &c);
        gait_zmp_plan(w, c.j, c.i, s0, &m->rest, out->zmp_um);
    }
    if (n == count - 1u) out->phase = GAIT_PHASE_END;
    out->poly_n = 0u;
    return 0;
}

int gait_sample_base_at(const gait_params_t *p, uint32_t n, gait_sample_t *out)
{
    const gait_walk_t w = { p, 0 };
    return gait_walk_sample_base_at(&w, n, out);
}

int gait_sample(const gait_params_t *p, uint16_t step_index, uint16_t sample_index, gait_sample_t *out)
{
    if (!usable(p) || step_index >= p->k || sample_index > p->samples_per_step) return -1;
    if (sample_index == p->samples_per_step && step_index != p->k - 1u) return -1;
    return gait_sample_at(p, gait_start_samples(p) + (uint32_t)step_index * p->samples_per_step + sample_index, out);
}

/* gait: the cart-table hip of hip_mode 1 (docs/gait.md "Cart-table hip"): its kernel (decay r,
 * half-width K, 1/W), the hip of a sample from its sums, the direct hip (every sum rebuilt) and
 * the per-walk memo the tabled hip (gait.c) sums over (gait_zmp.c: the sums over the reference at
 * the walk's ends and one side of a sample's window). The parts: see gait_internal.h. */
#include "gait_internal.h"

#include "fixmath.h"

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
    const uint64_t dt = (uint64_t)gait_period_us(p);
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
int32_t gait_ct_kernel_sum(const gait_params_t *p, uint16_t *k_out, int64_t *wsum_out)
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

/* x * f / 2^30 rounded, for any int64 x (split so no product exceeds 2^63) */
static int64_t mul_q30_wide(int64_t x, int32_t f_q30)
{
    const int64_t hi = x >> 30, lo = x & (Q30 - 1);
    return hi * f_q30 + ((lo * f_q30 + (Q30 >> 1)) >> 30);
}

/* hip x, y, vel, acc of sample n from the three sums conv[lo|n|hi] - zmp[n] (Q30 um) and the
 * boundary terms (a0, al: conv - zmp at the walk's ends, ra, rb: their powers of r) */
void gait_ct_finish(const gait_params_t *p, uint32_t n, uint32_t lo, uint32_t hi, const int32_t zn[2],
                      const int64_t s_c[2], const int64_t s_p[2], const int64_t s_m[2], const int64_t a0[2],
                      const int64_t al[2], const int32_t ra[3], const int32_t rb[3], gait_sample_t *o)
{
    const int32_t dt = gait_period_us(p);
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
__attribute__((noinline)) void gait_cart_table_hip(const gait_walk_t *w, uint32_t n, uint32_t s0, uint32_t last,
                                                    gait_sample_t *o)
{
    /* c is needed at lo, n, hi: the velocity is (c[hi] - c[lo]) / ((hi - lo) dt), central inside,
     * one-sided at the walk's two ends */
    const uint32_t lo = n > 0u ? n - 1u : 0u, hi = n < last ? n + 1u : last;
    uint16_t K;
    int64_t wsum;
    const gait_params_t *p = w->p;
    const int32_t r = gait_ct_kernel_sum(p, &K, &wsum);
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
        gait_ct_rest_end(w, 1, r, K, inv, s0, last, rest.a_q16[0]);
        rest.on[0] = 1u;
    }
    if (final + s0 > last) {
        gait_ct_rest_end(w, 0, r, K, inv, s0, last, rest.a_q16[1]);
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
    cur_init(w, n, s0, &fwd);
    gait_zmp_plan(w, fwd.j, fwd.i, s0, &rest, zn);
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
        if (gait_cur_next(p, s0, last, &fwd)) gait_zmp_plan(w, fwd.j, fwd.i, s0, &rest, za);   /* held at the ends */
        if (gait_cur_prev(p, s0, &bwd)) gait_zmp_plan(w, bwd.j, bwd.i, s0, &rest, zb);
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
        gait_ct_end_sum(w, 0u, 1, r, K, inv, s0, last, &rest, a0);
        ra[0] = pow_a;
        for (int q = 1; q < 3; q++) ra[q] = (int32_t)mulq30(ra[q - 1], r);
    }
    if (pow_b >= GAIT_CT_W_MIN_Q30) {
        gait_ct_end_sum(w, last, 0, r, K, inv, s0, last, &rest, al);
        rb[0] = pow_b;
        for (int q = 1; q < 3; q++) rb[q] = (int32_t)mulq30(rb[q - 1], r);
    }
    gait_ct_finish(p, n, lo, hi, zn, s_c, s_p, s_m, a0, al, ra, rb, o);
}

static ct_memo_t ct_memo;

int gait_ct_memo_kernel(const gait_params_t *p, int32_t *r, uint16_t *k)
{
    const ct_memo_t *m = &ct_memo;
    const int32_t key[GAIT_CT_MEMO_KEYS] = { p->t_us, (int32_t)p->samples_per_step, p->tsd_us, 0, p->lp_um, p->lcp_um,
                                             p->zc_um, p->zy_um, p->zx_um };
    if (!m->valid) return -1;
    for (int i = 0; i < GAIT_CT_MEMO_KEYS; i++)
        if (i != 3 && m->key[i] != key[i]) return -1;   /* key 3, the walk's steps, is not the kernel's */
    *r = m->r;
    *k = m->K;
    return 0;
}

const ct_memo_t *gait_ct_constants(const gait_walk_t *w, uint32_t s0, uint32_t last)
{
    /* Zy, Zx: the ZMP reference near the walk's ends (the start phase runs to step 0's sole point,
     * the last double support from its single support's end), hence the rest shifts and end sums;
     * a ring's footprints: its identity and generation */
    const gait_params_t *p = w->p;
    const int32_t key[GAIT_CT_MEMO_KEYS] = { p->t_us, (int32_t)p->samples_per_step, p->tsd_us, walk_k(w),
                                             p->lp_um, p->lcp_um, p->zc_um, p->zy_um, p->zx_um };
    const uint32_t gen = w->ring ? w->ring->gen : 0u;
    ct_memo_t *m = &ct_memo;
    if (m->valid && m->ring == w->ring && m->gen == gen) {
        int same = 1;
        for (int i = 0; i < GAIT_CT_MEMO_KEYS; i++) same &= m->key[i] == key[i];
        if (same) return m;
    }
    int64_t wsum;
    m->r = gait_ct_kernel_sum(p, &m->K, &wsum);
    /* 1/W as a 32-bit factor: W >= 2^30 (1 + 2^-15) when K >= 1, so 2^62 / W < 2^32 */
    const uint64_t inv64 = ((uint64_t)1 << 62) / (uint64_t)wsum;
    m->inv = inv64 > 0xFFFFFFFFull ? 0xFFFFFFFFu : (uint32_t)inv64;
    m->has_end = walk_k(w) != GAIT_K_OPEN;
    /* a ring that has released the walk's start (its placements -1..: slots reused) serves no sample
     * within reach of the start's terms: they are 0 (as the samples would find them below the cutoff) */
    const int has_start = !w->ring || w->ring->lo <= -1;
    if (has_start) {
        gait_ct_rest_end(w, 1, m->r, m->K, m->inv, s0, last, m->rest.a_q16[0]);
    } else {
        m->rest.a_q16[0][0] = m->rest.a_q16[0][1] = 0;
    }
    m->rest.on[0] = (uint8_t)has_start;
    if (m->has_end) {
        gait_ct_rest_end(w, 0, m->r, m->K, m->inv, s0, last, m->rest.a_q16[1]);
        m->rest.on[1] = 1u;
    } else {
        m->rest.a_q16[1][0] = m->rest.a_q16[1][1] = 0;
        m->rest.on[1] = 0u;
    }
    if (has_start) {
        gait_ct_end_sum(w, 0u, 1, m->r, m->K, m->inv, s0, last, &m->rest, m->a0);
    } else {
        m->a0[0] = m->a0[1] = 0;
    }
    if (m->has_end) {
        gait_ct_end_sum(w, last, 0, m->r, m->K, m->inv, s0, last, &m->rest, m->al);
    } else {
        m->al[0] = m->al[1] = 0;
    }
    m->tabled = (uint32_t)m->K + 4u <= GAIT_CT_MEMO_W;
    if (m->tabled) {
        int32_t wt = (int32_t)Q30, acc = 0;
        for (uint32_t d = 0; d < GAIT_CT_MEMO_W; d++) {
            m->psum[d] = acc;
            if (d <= m->K) acc += ct_norm(wt, m->inv);
            wt = (int32_t)mulq30(wt, m->r);
        }
    }
    for (int i = 0; i < GAIT_CT_MEMO_KEYS; i++) m->key[i] = key[i];
    m->ring = w->ring;
    m->gen = gen;
    m->valid = 1u;
    return m;
}

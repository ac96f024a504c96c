/* lib/gait private: the helpers, types and internal functions its source files share; not a public
 * header (gait.h is the door). The files, each calling only those listed above it:
 *
 *   gait_joints.c       the human joint references (gait_human_angles, gait_joint_refs)
 *   gait_polygon.c      convex hull and point-in-polygon (the support polygon's geometry)
 *   gait_zmp.c          the ZMP reference of every sample, the walker over the sample grid and the
 *                       cart-table sums over the reference (an end's sum, an end's rest shift, one
 *                       side of a sample's window over the memo)
 *   gait_cart_table.c   the cart-table hip's kernel, its per-walk memo, the direct hip of a sample
 *                       and the hip, velocity and acceleration of a sample from its sums
 *   gait.c              the samples: hip and feet trajectories, phases, support polygon, the
 *                       tabled cart-table hip, gait_sample_at
 *
 * (gait_human_table.c: the human joint table, generated.) */
#ifndef GAIT_INTERNAL_H
#define GAIT_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "fixmath.h"
#include "gait.h"

#define Q30 ((int64_t)1 << 30)
#define US_PER_S 1000000LL

/* gait_sample_period_us, for the files other than gait.c */
static inline int32_t gait_period_us(const gait_params_t *p) { return p->t_us / (int32_t)p->samples_per_step; }

static inline int64_t mulq30(int64_t a, int64_t b_q30) { return (a * b_q30 + (Q30 >> 1)) >> 30; }

/* fraction num/den in Q30, 0 <= num <= den */
static inline int32_t frac_q30(int64_t num, int64_t den) { return (int32_t)(((num << 30) + den / 2) / den); }

/* 3s^2 - 2s^3, Q30 */
static inline int64_t smooth3_q30(int64_t s) { return mulq30(mulq30(s, s), 3 * Q30 - 2 * s); }

/* the walk's steps: the formula's k, or the ring's (GAIT_K_OPEN: no end yet) */
static inline int32_t walk_k(const gait_walk_t *w) { return w->ring ? w->ring->k : (int32_t)w->p->k; }

static inline const gait_footstep_t *ring_at(const gait_ring_t *r, int32_t j)
{
    return &r->fs[(uint32_t)(j + 1) & (GAIT_RING_N - 1u)];
}

/* the footprints of step j (placement j: -1 the other foot at the start, k the last landing): the
 * ring's, or the formula's (y alternates, step 0 on the right; x advances half a step length a step;
 * its x is for j = 0..k-1 only: the placements -1 and k lie beside 0 and k - 1, footprint_x_clamped) */
static inline int32_t footprint_y(const gait_walk_t *w, int32_t j)
{
    if (w->ring) return ring_at(w->ring, j)->y_um;
    return (j % 2 == 0) ? -w->p->lcp_um : w->p->lcp_um;
}
static inline int32_t footprint_x(const gait_walk_t *w, int32_t j)
{
    if (w->ring) return ring_at(w->ring, j)->x_um;
    return (int32_t)(((int64_t)j * w->p->lp_um) / 2);
}
static inline int32_t footprint_x_clamped(const gait_walk_t *w, int32_t j)
{
    if (w->ring) return ring_at(w->ring, j)->x_um;
    const int32_t k = (int32_t)w->p->k;
    return footprint_x(w, j < 0 ? 0 : j >= k ? k - 1 : j);
}
/* the pivot of the double support that ends step j (0: none; the formula has none) */
static inline int32_t footprint_turn(const gait_walk_t *w, int32_t j)
{
    return (w->ring && j >= 0 && j < walk_k(w) - 1) ? ring_at(w->ring, j)->turn_bam : 0;
}

/* placement j turned about placement j + 1 by the turn of step j times smooth3(num / den) (the
 * trailing foot in the double support that ends step j; num = den: where it lifts off): inline in the
 * ZMP reference (no frame of its own on the cart-table sums' deepest stack), gait_pivot out of line */
__attribute__((always_inline)) static inline void gait_pivot_inline(const gait_walk_t *w, int32_t j, int32_t num,
                                                                    int32_t den, int32_t out_um[2])
{
    const int32_t fx = footprint_x(w, j), fy = footprint_y(w, j);
    const int32_t turn = footprint_turn(w, j);
    if (turn == 0 || num == 0) {
        out_um[0] = fx;
        out_um[1] = fy;
        return;
    }
    const int32_t cx = footprint_x(w, j + 1), cy = footprint_y(w, j + 1);
    const int64_t s3 = num >= den ? Q30 : smooth3_q30(frac_q30(num, den));
    /* the world-fixed footprint in the frame of the pelvis turned by turn x s3: rotated by minus that */
    const int32_t a = -(int32_t)(((int64_t)turn * s3 + (Q30 >> 1)) >> 30);
    const int32_t sn = fx_sin_q30((uint32_t)a), cs = fx_sin_q30((uint32_t)a + FX_BAM_90);
    const int64_t dx = (int64_t)fx - cx, dy = (int64_t)fy - cy;
    out_um[0] = cx + (int32_t)((cs * dx - sn * dy + (Q30 >> 1)) >> 30);
    out_um[1] = cy + (int32_t)((sn * dx + cs * dy + (Q30 >> 1)) >> 30);
}
void gait_pivot(const gait_walk_t *w, int32_t j, int32_t num, int32_t den, int32_t out_um[2]);

/* The ZMP reference of the single support of step j at its start (end = 0) or its end (end = 1)
 * (marcha.gait.reference.sole_zmp at u = 0 / 1): the footprint's centre moved Zy towards the walking
 * line and Zx behind / ahead of it. */
static inline void sole_zmp_end(const gait_walk_t *w, int32_t j, int end, int32_t out_um[2])
{
    const gait_params_t *p = w->p;
    out_um[0] = footprint_x(w, j) + (end ? p->zx_um : -p->zx_um);
    out_um[1] = footprint_y(w, j) + ((j % 2 == 0) ? p->zy_um : -p->zy_um);
}

/* step j (-1 = start) and sample i in it of global sample n (s0 start samples) */
static inline int32_t locate(const gait_walk_t *w, uint32_t n, uint32_t s0, uint32_t *i)
{
    const uint32_t N = w->p->samples_per_step;
    const int32_t k = walk_k(w);
    if (n < s0) {
        *i = n;
        return -1;
    }
    int32_t j = (int32_t)((n - s0) / N);
    *i = (n - s0) % N;
    if (j >= k) {
        j = k - 1;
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

/* A walker over the sample grid for the cart-table sums: global sample m as (step j, sample i),
 * moved by one sample without a division. It stops at the walk's ends (the kernel holds the ZMP
 * reference beyond them). gait_cur_next / gait_cur_prev return 1 when the ZMP reference may have changed,
 * 0 when it cannot have: the cursor did not move, or it moved inside one single support with
 * Zx = 0 (where the reference is held: gait_zmp_ref), so the caller keeps its value. */
typedef struct {
    int32_t j;
    uint32_t i, m;
    int32_t k1;                  /* the walk's last step (k - 1), walk_k once */
} ct_cursor_t;

static inline void cur_init(const gait_walk_t *w, uint32_t m, uint32_t s0, ct_cursor_t *c)
{
    c->m = m;
    c->j = locate(w, m, s0, &c->i);
    c->k1 = walk_k(w) - 1;
}

/* r^e in Q30 (square and multiply; 0 once below the cutoff's square, where no caller looks) */
static inline int32_t ct_pow_q30(int32_t r_q30, uint32_t e)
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

/* x / d rounded to nearest (d > 0) */
static inline int64_t div_round(int64_t x, int64_t d) { return x >= 0 ? (x + d / 2) / d : -((-x + d / 2) / d); }

/* normalized weight w / W in Q30 from the unnormalized Q30 weight w and inv = 2^62 / W */
static inline int32_t ct_norm(int32_t w_q30, uint32_t inv) { return (int32_t)(((uint64_t)(uint32_t)w_q30 * inv + (1u << 31)) >> 32); }

/* The per-walk constants of the cart-table hip, computed once per walk (issue 14: the firmware
 * planner's windowed correction samples ~500 instants a window): the kernel (r, K, 1/W), both rest
 * shifts, the two end sums conv - zmp at the walk's ends (with the rest shifts) and the prefix sums
 * P(d) = w'(0) + ... + w'(d - 1) of the normalized weights (w' = 0 beyond K) when K + 4 <=
 * GAIT_CT_MEMO_W. A fixed-size static table; its key is every parameter these depend on (the ZMP
 * reference's and the kernel's) and the walk's footprints: the formula's (ring NULL), or a ring's
 * identity and generation (gait_ring_t.gen: the start's and the end's footprints, the walk's end).
 * An open walk (no end yet) has no end terms (has_end 0). */
#define GAIT_CT_MEMO_W 128
#define GAIT_CT_MEMO_KEYS 9
typedef struct {
    uint8_t valid;
    int32_t key[GAIT_CT_MEMO_KEYS];                        /* t, N, Tsd, k, Lp, Lcp, Zc, Zy, Zx */
    const gait_ring_t *ring;                               /* the walk's ring (NULL: the formula) */
    uint32_t gen;                                          /* and its generation */
    int32_t r;
    uint16_t K;
    uint32_t inv;
    ct_rest_t rest;
    int64_t a0[2], al[2];                                  /* conv - zmp at 0 and at last, Q30 um */
    uint8_t has_end;                                       /* the walk has an end (al, the end's rest shift) */
    uint8_t tabled;                                        /* psum holds P(0..GAIT_CT_MEMO_W - 1) */
    int32_t psum[GAIT_CT_MEMO_W];                          /* Q30, P(K + 1) = sum_{0..K} w' < 2^30 */
} ct_memo_t;

/* gait_zmp.c: the ZMP reference of sample i of step j (j = -1: the start phase; s0 = start
 * samples); with the rest shifts of hip_mode 1 (rest NULL: the reference alone); the walker's moves;
 * an end's sum conv - zmp; an end's rest shift; one side of the window around a sample over the
 * memo */
void gait_zmp_ref(const gait_walk_t *w, int32_t j, uint32_t i, uint32_t s0, int32_t out_um[2]);
void gait_zmp_plan(const gait_walk_t *w, int32_t j, uint32_t i, uint32_t s0, const ct_rest_t *rest, int32_t out_um[2]);
void gait_ct_end_sum(const gait_walk_t *w, uint32_t centre, int forward, int32_t r, uint16_t K, uint32_t inv, uint32_t s0, uint32_t last, const ct_rest_t *rest, int64_t out_q30[2]);
void gait_ct_rest_end(const gait_walk_t *w, int forward, int32_t r, uint16_t K, uint32_t inv, uint32_t s0, uint32_t last, int64_t a_q16[2]);
int gait_cur_next(const gait_params_t *p, uint32_t s0, uint32_t last, ct_cursor_t *c);
int gait_cur_prev(const gait_params_t *p, uint32_t s0, ct_cursor_t *c);
void gait_ct_side(const gait_walk_t *w, const ct_cursor_t *from, int forward, uint32_t s0, uint32_t last, const ct_memo_t *m, const int32_t zn[2], int64_t acc[3][2]);

/* gait_cart_table.c: the kernel (r returned, Q30; K; the weight sum W, Q30); hip x, y, vel, acc of
 * sample n from its sums; the direct cart-table hip of sample n (every sum rebuilt); the per-walk
 * memo */
int32_t gait_ct_kernel_sum(const gait_params_t *p, uint16_t *k_out, int64_t *wsum_out);
void gait_ct_finish(const gait_params_t *p, uint32_t n, uint32_t lo, uint32_t hi, const int32_t zn[2], const int64_t s_c[2], const int64_t s_p[2], const int64_t s_m[2], const int64_t a0[2], const int64_t al[2], const int32_t ra[3], const int32_t rb[3], gait_sample_t *o);
void gait_cart_table_hip(const gait_walk_t *w, uint32_t n, uint32_t s0, uint32_t last, gait_sample_t *o);
const ct_memo_t *gait_ct_constants(const gait_walk_t *w, uint32_t s0, uint32_t last);
/* the kernel (r, K) of p from the memo when it holds a walk of the same gait parameters (any ring,
 * generation or end: the kernel is the parameters' alone), without rebuilding it; -1 when it does not */
int gait_ct_memo_kernel(const gait_params_t *p, int32_t *r, uint16_t *k);

#endif /* GAIT_INTERNAL_H */

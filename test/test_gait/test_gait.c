/* gait: cross-check against the double-precision reference (test/vectors/gait_vectors.h, every
 * sample of a default and a non-default walk: 0.05 mm / 0.01 deg (the two cart-table hip walks:
 * test_gait_cart);
 * the cart-table kernel over the parameter ranges) and the properties of spec 2: continuity, swing
 * landing, still support foot, ZMP reference inside the support polygon, standing start and end;
 * for hip_mode 1 the cart-table ZMP consistency and continuity of the hip. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "gait.h"
#include "unity.h"
#include "gait_check.h"

void tearDown(void) {}

static const gait_params_t DEF = GAIT_PARAMS_DEFAULT_INIT;
/* the spec's reference (section 2 as written: quintic hip, 50 samples per step, 20 mm foot lift),
 * whose properties (Q5 jerk bounds, standing still at both ends, 20 ms grid) the spec tests check */
static gait_params_t SPEC;
static void spec_init(void)
{
    SPEC = DEF;
    SPEC.hip_mode = 0;
    SPEC.samples_per_step = 50;
    SPEC.ep_um = 20000;
}
void setUp(void) { spec_init(); }

static void test_default_walk_matches_python(void) { check_vec(&GAIT_VEC_PARAMS_DEFAULT, GAIT_VEC_DEFAULT, GAIT_VEC_DEFAULT_COUNT); }
static void test_other_walk_matches_python(void) { check_vec(&GAIT_VEC_PARAMS_OTHER, GAIT_VEC_OTHER, GAIT_VEC_OTHER_COUNT); }

static void test_vector_params_are_valid_and_default_is_the_header_default(void)
{
    TEST_ASSERT_EQUAL_INT(PARAM_OK, gait_params_check(&GAIT_VEC_PARAMS_DEFAULT, NULL));
    TEST_ASSERT_EQUAL_INT(PARAM_OK, gait_params_check(&GAIT_VEC_PARAMS_OTHER, NULL));
    TEST_ASSERT_EQUAL_INT(PARAM_OK, gait_params_check(&GAIT_VEC_PARAMS_CART, NULL));
    TEST_ASSERT_EQUAL_INT(PARAM_OK, gait_params_check(&GAIT_VEC_PARAMS_CART2, NULL));
    TEST_ASSERT_EQUAL_UINT16(1, GAIT_VEC_PARAMS_CART.hip_mode);
    TEST_ASSERT_EQUAL_UINT16(1, GAIT_VEC_PARAMS_CART2.hip_mode);
    TEST_ASSERT_EQUAL_MEMORY(&DEF, &GAIT_VEC_PARAMS_DEFAULT, sizeof DEF);
}

/* ---------------------------------------------------------------- cart-table hip (hip_mode 1) */
/* r (Q30) and K against marcha.gait.reference.cart_table_kernel over the parameter ranges: dt 0.4 ms ..
 * 1.25 s, Zc 100..250 mm, K from 2 to the cap */
static void test_cart_table_kernel_matches_python(void)
{
    for (uint32_t c = 0; c < GAIT_CT_KERNEL_VEC_COUNT; c++) {
        gait_params_t p = DEF;
        p.t_us = GAIT_CT_KERNEL_VEC[c].t_us;
        p.samples_per_step = GAIT_CT_KERNEL_VEC[c].samples_per_step;
        p.zc_um = GAIT_CT_KERNEL_VEC[c].zc_um;
        uint16_t k = 0;
        const int32_t r = gait_ct_kernel(&p, &k);
        TEST_ASSERT_INT32_WITHIN(2, GAIT_CT_KERNEL_VEC[c].r_q30, r);
        TEST_ASSERT_EQUAL_UINT16(GAIT_CT_KERNEL_VEC[c].k, k);
    }
    TEST_ASSERT_INT32_WITHIN(2, GAIT_CT_KERNEL_VEC[0].r_q30, gait_ct_kernel(&DEF, NULL));
}

/* The cart-table ZMP of the hip (CoM = hip at height Zc): hip - Dcp - (Zc / g) acc equals the ZMP
 * reference at every sample, to the rounding of the um and um/s^2 outputs (1 um, plus 0.5 um/s^2
 * times Zc / g < 0.03 um); the walk starts and ends on the reference; everything but hip x, y and
 * their derivatives is the spec's (hip_mode 0). */
static void test_cart_table_hip_is_zmp_consistent(void)
{
    const gait_params_t *ps[] = { &GAIT_VEC_PARAMS_CART, &GAIT_VEC_PARAMS_CART2 };
    for (int w = 0; w < 2; w++) {
        const gait_params_t *p = ps[w];
        gait_params_t spec = *p;
        spec.hip_mode = 0;
        const uint32_t count = gait_sample_count(p);
        for (uint32_t n = 0; n < count; n++) {
            gait_sample_t s, q;
            memset(&s, 0, sizeof s);                        /* unused polygon slots compare equal */
            memset(&q, 0, sizeof q);
            TEST_ASSERT_EQUAL_INT(0, gait_sample_at(p, n, &s));
            TEST_ASSERT_EQUAL_INT(0, gait_sample_at(&spec, n, &q));
            const int64_t zx = (int64_t)s.hip.x - p->dcp_um - (int64_t)s.hip_acc.x * p->zc_um / MODEL_G_UM_S2;
            const int64_t zy = (int64_t)s.hip.y - (int64_t)s.hip_acc.y * p->zc_um / MODEL_G_UM_S2;
            TEST_ASSERT_INT64_WITHIN(2, s.zmp_um[0], zx);
            TEST_ASSERT_INT64_WITHIN(2, s.zmp_um[1], zy);
            /* the spec's part is untouched: copy the cart-table fields over and compare everything */
            q.hip.x = s.hip.x;
            q.hip.y = s.hip.y;
            q.hip_vel.x = s.hip_vel.x;
            q.hip_vel.y = s.hip_vel.y;
            q.hip_acc.x = s.hip_acc.x;
            q.hip_acc.y = s.hip_acc.y;
            /* the ZMP reference differs by the rest shifts, over the start phase and the last
             * double support only */
            const uint32_t s0 = gait_start_samples(p);
            if (n < s0 || n + s0 >= count - 1u) {
                q.zmp_um[0] = s.zmp_um[0];
                q.zmp_um[1] = s.zmp_um[1];
            }
            TEST_ASSERT_EQUAL_MEMORY(&q, &s, sizeof s);
            if (n == 0u || n == count - 1u) {
                TEST_ASSERT_INT32_WITHIN(1, s.zmp_um[0] + p->dcp_um, s.hip.x);
                TEST_ASSERT_INT32_WITHIN(1, s.zmp_um[1], s.hip.y);
                TEST_ASSERT_INT32_WITHIN(1, 0, s.hip_acc.x);
                TEST_ASSERT_INT32_WITHIN(1, 0, s.hip_acc.y);
            }
        }
    }
}

/* Start and stop at rest (docs/gait.md): with the rest shifts the hip's velocity at both ends
 * (one-sided difference) is within 10 um/s of zero (the um rounding; Python: 2 um/s) and the first / last step of the hip is within
 * 1 um; the straight ramps (hip_mode 1 without the shifts, Python) gave -106 mm/s. The ZMP
 * reference moves towards the swing foot first: at the start it reaches > +4 mm (left; Python: CART
 * 10.4 mm, CART2 4.8 mm, 5.9 mm without its ZMP inset Zy) before it goes to the right footprint,
 * and it stays inside the support polygon. */
static void test_cart_table_hip_starts_and_ends_at_rest(void)
{
    const gait_params_t *ps[] = { &GAIT_VEC_PARAMS_CART, &GAIT_VEC_PARAMS_CART2 };
    for (int w = 0; w < 2; w++) {
        const gait_params_t *p = ps[w];
        const uint32_t count = gait_sample_count(p), s0 = gait_start_samples(p);
        gait_sample_t a, b;
        const uint32_t ends[2][2] = { { 0u, 1u }, { count - 1u, count - 2u } };
        for (int e = 0; e < 2; e++) {
            TEST_ASSERT_EQUAL_INT(0, gait_sample_at(p, ends[e][0], &a));
            TEST_ASSERT_EQUAL_INT(0, gait_sample_at(p, ends[e][1], &b));
            TEST_ASSERT_INT32_WITHIN(10, 0, a.hip_vel.x);
            TEST_ASSERT_INT32_WITHIN(10, 0, a.hip_vel.y);
            TEST_ASSERT_INT32_WITHIN(1, a.hip.x, b.hip.x);
            TEST_ASSERT_INT32_WITHIN(1, a.hip.y, b.hip.y);
        }
        int32_t ymax = -1000000;
        for (uint32_t n = 0; n <= s0; n++) {
            TEST_ASSERT_EQUAL_INT(0, gait_sample_at(p, n, &a));
            if (a.zmp_um[1] > ymax) ymax = a.zmp_um[1];
            TEST_ASSERT_TRUE(gait_inside_polygon((const int32_t(*)[2])a.poly_um, a.poly_n, a.zmp_um[0], a.zmp_um[1]));
        }
        TEST_ASSERT_TRUE(ymax > 4000);
    }
}

/* Continuity on the grid: the acceleration is the second difference of the hip over dt^2 (the
 * discrete cart-table model both parts of c satisfy), the velocity the central difference, and no
 * step of the hip is larger than the ZMP reference's largest step plus (1 - r) times the two
 * boundary amplitudes (a normalized positive kernel does not steepen a signal; the r^n terms
 * change by at most (1 - r) of their amplitude, bounded by the ZMP's range, 2 Lcp and k Lp/2). */
static void test_cart_table_hip_continuity(void)
{
    const gait_params_t *ps[] = { &GAIT_VEC_PARAMS_CART, &GAIT_VEC_PARAMS_CART2 };
    for (int w = 0; w < 2; w++) {
        const gait_params_t *p = ps[w];
        const int64_t dt = gait_sample_period_us(p);
        const uint32_t count = gait_sample_count(p), s0 = gait_start_samples(p);
        const int64_t r = gait_ct_kernel(p, NULL);
        const int64_t one_minus_r = (1 << 30) - r;
        const int64_t step_bound[2] = {
            (p->lp_um / 2 + (int64_t)s0 - 1) / s0 + 1 + ((2 * (int64_t)p->k * p->lp_um / 2) * one_minus_r >> 30),
            (2 * (int64_t)p->lcp_um + s0 - 1) / s0 + 1 + ((2 * 2 * (int64_t)p->lcp_um) * one_minus_r >> 30) };
        gait_sample_t a, b, c;
        gait_sample_at(p, 0, &a);
        gait_sample_at(p, 1, &b);
        for (uint32_t n = 2; n < count; n++) {
            gait_sample_at(p, n, &c);
            const int32_t pa[2] = { a.hip.x, a.hip.y }, pb[2] = { b.hip.x, b.hip.y }, pc[2] = { c.hip.x, c.hip.y };
            const int32_t vb[2] = { b.hip_vel.x, b.hip_vel.y }, ab[2] = { b.hip_acc.x, b.hip_acc.y };
            for (int k = 0; k < 2; k++) {
                /* second difference (um) = acc dt^2: 2 um for the rounding of the three positions */
                const int64_t d2 = (int64_t)pc[k] - 2 * (int64_t)pb[k] + pa[k];
                TEST_ASSERT_INT64_WITHIN(2, (int64_t)ab[k] * dt / 1000 * dt / 1000000000, d2);
                /* central difference = vel * 2 dt, 1 um of rounding */
                TEST_ASSERT_INT64_WITHIN(1, (int64_t)vb[k] * 2 * dt / 1000000, (int64_t)pc[k] - pa[k]);
                TEST_ASSERT_TRUE(llabs((int64_t)pc[k] - pb[k]) <= step_bound[k]);
            }
            a = b;
            b = c;
        }
    }
}

/* lib/gait keeps one walk's cart-table constants (its static memo: the kernel, the rest shifts, the
 * end sums conv - zmp at the walk's two ends); the end sums and the rest shifts depend on the ZMP
 * reference near the ends, which Zy and Zx move. A walk that differs from the memo's only in Zx
 * (or only in Zy) is sampled exactly as from a fresh memo (one built after a walk of another Zc):
 * every hip field of every sample. The variants' hips differ from the base walk's at the start (so
 * a memo kept from the base walk would give other hips). */
#define MEMO_TEST_MAX 400u
/* every sample's hip, position, velocity, acceleration, of walk p, sampled after walk other and
 * then walk before (at sample 0): the memo holds before's constants, built afresh, when p is sampled */
static void sample_hips(const gait_params_t *other, const gait_params_t *before, const gait_params_t *p,
                        vec3_um_t out[][3], uint32_t *count)
{
    gait_sample_t s;
    TEST_ASSERT_EQUAL_INT(0, gait_sample_at(other, 0u, &s));
    TEST_ASSERT_EQUAL_INT(0, gait_sample_at(before, 0u, &s));
    *count = gait_sample_count(p);
    TEST_ASSERT_TRUE(*count <= MEMO_TEST_MAX);
    for (uint32_t n = 0; n < *count; n++) {
        TEST_ASSERT_EQUAL_INT(0, gait_sample_at(p, n, &s));
        out[n][0] = s.hip;
        out[n][1] = s.hip_vel;
        out[n][2] = s.hip_acc;
    }
}

static void test_cart_table_memo_is_keyed_by_zy_and_zx(void)
{
    static vec3_um_t fresh[MEMO_TEST_MAX][3], kept[MEMO_TEST_MAX][3], base[MEMO_TEST_MAX][3];
    const gait_params_t a = GAIT_VEC_PARAMS_CART2;                  /* Zy 7.5 mm, Zx 12 mm, tabled */
    TEST_ASSERT_TRUE(a.zx_um > 0 && a.zy_um > 0);
    gait_params_t other = a;
    other.zc_um += 10000;                                            /* another memo key */
    gait_params_t vs[3] = { a, a, a };
    vs[0].zx_um = 0;
    vs[1].zy_um = 0;
    vs[2].zx_um = 2 * a.zx_um;
    uint32_t nb, nf, nk;
    sample_hips(&other, &a, &a, base, &nb);
    for (int v = 0; v < 3; v++) {
        TEST_ASSERT_EQUAL_INT(PARAM_OK, gait_params_check(&vs[v], NULL));
        sample_hips(&other, &vs[v], &vs[v], fresh, &nf);
        sample_hips(&other, &a, &vs[v], kept, &nk);
        TEST_ASSERT_EQUAL_UINT32(nb, nf);
        TEST_ASSERT_EQUAL_UINT32(nf, nk);
        TEST_ASSERT_EQUAL_MEMORY(fresh, kept, nf * sizeof fresh[0]);
        TEST_ASSERT_TRUE(memcmp(&fresh[0], &base[0], sizeof fresh[0]) != 0 ||
                         memcmp(&fresh[nf - 1u], &base[nb - 1u], sizeof fresh[0]) != 0);
    }
}

static void test_q5_values(void)
{
    int64_t q[3];
    gait_q5_q30(0, q);
    TEST_ASSERT_EQUAL_INT64(0, q[0]);
    TEST_ASSERT_EQUAL_INT64(0, q[1]);
    TEST_ASSERT_EQUAL_INT64(0, q[2]);
    gait_q5_q30(FX_Q30_ONE, q);
    TEST_ASSERT_EQUAL_INT64(FX_Q30_ONE, q[0]);
    TEST_ASSERT_EQUAL_INT64(0, q[1]);
    TEST_ASSERT_EQUAL_INT64(0, q[2]);
    gait_q5_q30(FX_Q30_ONE / 2, q);
    TEST_ASSERT_INT64_WITHIN(2, FX_Q30_ONE / 2, q[0]);
    TEST_ASSERT_INT64_WITHIN(32, (int64_t)FX_Q30_ONE * 15 / 8, q[1]);   /* 30/16 */
    TEST_ASSERT_INT64_WITHIN(64, 0, q[2]);
    gait_q5_q30(FX_Q30_ONE / 4, q);                                       /* 60 u (1-u)(1-2u) = 5.625 */
    TEST_ASSERT_INT64_WITHIN(64, (int64_t)FX_Q30_ONE * 45 / 8, q[2]);
}

static int32_t iabs(int32_t v) { return v < 0 ? -v : v; }

/* Position and velocity continuous everywhere (the hip's acceleration too): between consecutive
 * samples the position changes by the mean of the two velocities times dt, and the velocity by the
 * mean of the two accelerations, up to the curvature term; a jump of 1 mm would fail. */
static void test_hip_continuity(void)
{
    const gait_params_t *ps[] = { &SPEC, &GAIT_VEC_PARAMS_OTHER };
    for (int w = 0; w < 2; w++) {
        const gait_params_t *p = ps[w];
        const int64_t dt = gait_sample_period_us(p);
        const int64_t t3 = (int64_t)p->t_us * p->t_us / 1000000 * p->t_us / 1000000;   /* T^3, us */
        const int64_t jerk_bound[3] = { 60 * (int64_t)(p->lp_um / 2) * dt / t3 * 1000000 + 2,
                                        60 * 8 * (int64_t)p->fc_um * dt / t3 * 1000000 + 2,
                                        60 * 8 * (int64_t)iabs(p->ec_um) * dt / t3 * 1000000 + 2 };
        gait_sample_t a, b;
        gait_sample_at(p, 0, &a);
        for (uint32_t n = 1; n < gait_sample_count(p); n++) {
            gait_sample_at(p, n, &b);
            const int32_t pa[3] = { a.hip.x, a.hip.y, a.hip.z }, pb[3] = { b.hip.x, b.hip.y, b.hip.z };
            const int32_t va[3] = { a.hip_vel.x, a.hip_vel.y, a.hip_vel.z }, vb[3] = { b.hip_vel.x, b.hip_vel.y, b.hip_vel.z };
            const int32_t aa[3] = { a.hip_acc.x, a.hip_acc.y, a.hip_acc.z }, ab[3] = { b.hip_acc.x, b.hip_acc.y, b.hip_acc.z };
            for (int c = 0; c < 3; c++) {
                const int64_t dp = (int64_t)(va[c] + vb[c]) * dt / 2000000;         /* trapezoid, um */
                const int64_t dv = (int64_t)(aa[c] + ab[c]) * dt / 2000000;         /* um/s */
                TEST_ASSERT_INT64_WITHIN(60, dp, (int64_t)pb[c] - pa[c]);
                TEST_ASSERT_INT64_WITHIN(400, dv, (int64_t)vb[c] - va[c]);
                /* acceleration: Q5's third derivative is at most 60 (at u = 0 and 1), so per sample the
                 * acceleration changes by at most 60 * amp * dt / d^3 (d = T for x, T/2 for y, z) */
                TEST_ASSERT_INT64_WITHIN(jerk_bound[c], aa[c], ab[c]);
            }
            a = b;
        }
    }
}

static void test_feet_support_still_swing_lands_on_footprint(void)
{
    const gait_params_t *ps[] = { &DEF, &GAIT_VEC_PARAMS_OTHER };
    for (int w = 0; w < 2; w++) {
        const gait_params_t *p = ps[w];
        const int64_t dt = gait_sample_period_us(p);
        gait_sample_t a, b;
        gait_sample_at(p, 0, &a);
        for (uint32_t n = 1; n < gait_sample_count(p); n++) {
            gait_sample_at(p, n, &b);
            for (int side = 0; side < 2; side++) {
                /* continuity of the feet: the cubic moves at most 1.5 * Lp / Tss */
                const int64_t maxstep = (int64_t)3 * p->lp_um * dt / (2 * (int64_t)p->tss_us) + 2;
                TEST_ASSERT_TRUE(llabs((int64_t)b.foot[side].x - a.foot[side].x) <= maxstep);
                TEST_ASSERT_TRUE(llabs((int64_t)b.foot[side].z - a.foot[side].z) <= 3 * (int64_t)p->ep_um * dt / p->tss_us + 2);
                const int sup_mask = side == MODEL_RIGHT ? GAIT_SUPPORT_RIGHT : GAIT_SUPPORT_LEFT;
                if ((a.support & sup_mask) && (b.support & sup_mask) && b.step == a.step) {
                    /* a supporting foot does not move and rests on the floor */
                    TEST_ASSERT_EQUAL_INT32(a.foot[side].x, b.foot[side].x);
                    TEST_ASSERT_EQUAL_INT32(a.foot[side].y, b.foot[side].y);
                    TEST_ASSERT_EQUAL_INT32(0, b.foot[side].z);
                }
            }
            if (a.phase == GAIT_PHASE_SINGLE && b.phase != GAIT_PHASE_SINGLE) {
                /* landing: the swing foot is exactly on the next support footprint */
                const int sw = (a.support == GAIT_SUPPORT_RIGHT) ? MODEL_LEFT : MODEL_RIGHT;
                const int32_t j = b.step;
                const int32_t land = (int32_t)(((int64_t)(j + 1 < p->k ? j + 1 : p->k - 1) * p->lp_um) / 2);
                TEST_ASSERT_EQUAL_INT32(land, b.foot[sw].x);
                TEST_ASSERT_EQUAL_INT32(sw == MODEL_RIGHT ? -p->lcp_um : p->lcp_um, b.foot[sw].y);
                TEST_ASSERT_EQUAL_INT32(0, b.foot[sw].z);
            }
            a = b;
        }
    }
}

static void test_zmp_reference_inside_support_polygon(void)
{
    const gait_params_t *ps[] = { &DEF, &GAIT_VEC_PARAMS_OTHER };
    for (int w = 0; w < 2; w++) {
        for (uint32_t n = 0; n < gait_sample_count(ps[w]); n++) {
            gait_sample_t s;
            gait_sample_at(ps[w], n, &s);
            TEST_ASSERT_TRUE(s.poly_n == 4 || s.poly_n == 6);
            TEST_ASSERT_EQUAL_INT(1, gait_inside_polygon((const int32_t(*)[2])s.poly_um, s.poly_n, s.zmp_um[0], s.zmp_um[1]));
        }
    }
    /* and the test can fail: a point beyond the sole is outside */
    gait_sample_t s;
    gait_sample(&DEF, 0, 0, &s);
    TEST_ASSERT_EQUAL_INT(GAIT_SUPPORT_RIGHT, s.support);
    TEST_ASSERT_EQUAL_INT(0, gait_inside_polygon((const int32_t(*)[2])s.poly_um, s.poly_n, 0, 0));
}

static void assert_standing(const gait_params_t *p, const gait_sample_t *s, int32_t x_um)
{
    TEST_ASSERT_EQUAL_INT(GAIT_SUPPORT_BOTH, s->support);
    TEST_ASSERT_EQUAL_INT32(x_um, s->foot[MODEL_RIGHT].x);
    TEST_ASSERT_EQUAL_INT32(x_um, s->foot[MODEL_LEFT].x);
    TEST_ASSERT_EQUAL_INT32(-p->lcp_um, s->foot[MODEL_RIGHT].y);
    TEST_ASSERT_EQUAL_INT32(p->lcp_um, s->foot[MODEL_LEFT].y);
    TEST_ASSERT_EQUAL_INT32(0, s->foot[MODEL_RIGHT].z);
    TEST_ASSERT_EQUAL_INT32(0, s->foot[MODEL_LEFT].z);
    TEST_ASSERT_EQUAL_INT32(x_um, s->zmp_um[0]);
    TEST_ASSERT_EQUAL_INT32(0, s->zmp_um[1]);
    TEST_ASSERT_EQUAL_INT32(x_um + p->dcp_um, s->hip.x);
    TEST_ASSERT_EQUAL_INT32(0, s->hip.y);
    TEST_ASSERT_EQUAL_INT32(p->hc_um, s->hip.z);
    TEST_ASSERT_INT32_WITHIN(1, 0, s->hip_vel.x);
    TEST_ASSERT_INT32_WITHIN(1, 0, s->hip_vel.y);
    TEST_ASSERT_INT32_WITHIN(1, 0, s->hip_acc.x);
    TEST_ASSERT_INT32_WITHIN(1, 0, s->hip_acc.y);
}

static void test_walk_starts_and_ends_standing(void)
{
    const gait_params_t *ps[] = { &SPEC, &GAIT_VEC_PARAMS_OTHER };
    for (int w = 0; w < 2; w++) {
        const gait_params_t *p = ps[w];
        gait_sample_t s;
        TEST_ASSERT_EQUAL_INT(0, gait_sample_at(p, 0, &s));
        TEST_ASSERT_EQUAL_INT(GAIT_PHASE_START, s.phase);
        assert_standing(p, &s, 0);
        TEST_ASSERT_EQUAL_INT(0, gait_sample_at(p, gait_sample_count(p) - 1u, &s));
        TEST_ASSERT_EQUAL_INT(GAIT_PHASE_END, s.phase);
        assert_standing(p, &s, (int32_t)(((int64_t)(p->k - 1) * p->lp_um) / 2));
        /* first and last swings move the foot by Lp/2, the others by Lp */
        gait_sample_t a, b;
        gait_sample(p, 0, 0, &a);
        gait_sample(p, 0, p->samples_per_step - 1u, &b);
        TEST_ASSERT_EQUAL_INT32(p->lp_um / 2, b.foot[MODEL_LEFT].x - a.foot[MODEL_LEFT].x);
        gait_sample(p, 1, 0, &a);
        gait_sample(p, 1, p->samples_per_step - 1u, &b);
        TEST_ASSERT_EQUAL_INT32(p->lp_um, b.foot[MODEL_RIGHT].x - a.foot[MODEL_RIGHT].x);
        gait_sample(p, (uint16_t)(p->k - 1u), 0, &a);
        gait_sample(p, (uint16_t)(p->k - 1u), p->samples_per_step, &b);
        const int sw = ((p->k - 1u) % 2u == 0u) ? MODEL_LEFT : MODEL_RIGHT;
        TEST_ASSERT_EQUAL_INT32(p->lp_um / 2, b.foot[sw].x - a.foot[sw].x);
    }
}

static void test_addressing(void)
{
    gait_sample_t a, b;
    memset(&a, 0, sizeof a);
    memset(&b, 0, sizeof b);
    const uint32_t s0 = gait_start_samples(&SPEC);
    TEST_ASSERT_EQUAL_UINT32(15, s0);                   /* Tsd 0.3 s at 20 ms */
    TEST_ASSERT_EQUAL_UINT32(15 + 6 * 50 + 1, gait_sample_count(&SPEC));
    TEST_ASSERT_EQUAL_INT(0, gait_sample(&SPEC, 2, 7, &a));
    TEST_ASSERT_EQUAL_INT(0, gait_sample_at(&SPEC, s0 + 2 * 50 + 7, &b));
    TEST_ASSERT_EQUAL_MEMORY(&a, &b, sizeof a);
    TEST_ASSERT_EQUAL_INT(-1, gait_sample_at(&SPEC, gait_sample_count(&SPEC), &a));
    TEST_ASSERT_EQUAL_INT(-1, gait_sample(&SPEC, 6, 0, &a));
    TEST_ASSERT_EQUAL_INT(-1, gait_sample(&SPEC, 1, 50, &a));
    TEST_ASSERT_EQUAL_INT(0, gait_sample(&SPEC, 5, 50, &a));
    gait_params_t bad = SPEC;
    bad.samples_per_step = 0;
    TEST_ASSERT_EQUAL_UINT32(0, gait_sample_count(&bad));
    TEST_ASSERT_EQUAL_INT(-1, gait_sample_at(&bad, 0, &a));
}

static void test_human_table_and_joint_signs(void)
{
    int32_t h[GAIT_HUMAN_JOINTS];
    gait_human_angles(0u, h);
    for (int c = 0; c < GAIT_HUMAN_JOINTS; c++) TEST_ASSERT_EQUAL_INT32(GAIT_HUMAN_BAM[0][c], h[c]);
    gait_human_angles(0x80000000u, h);                  /* 50 %: row 25 */
    for (int c = 0; c < GAIT_HUMAN_JOINTS; c++) TEST_ASSERT_EQUAL_INT32(GAIT_HUMAN_BAM[25][c], h[c]);
    /* the left leg at the same human phase is the mirror (negated angles) of the right */
    gait_params_t p = DEF;
    p.phase_shift_mpct = 0;
    uint32_t ph[2], q[2][MODEL_JOINTS];
    gait_joint_refs(&p, 123456, ph, q);
    TEST_ASSERT_EQUAL_UINT32(ph[0], ph[1]);
    for (int j = 0; j < MODEL_JOINTS; j++) TEST_ASSERT_EQUAL_INT32(-(int32_t)q[0][j], (int32_t)q[1][j]);
    /* knee flexion = -q3: the mapped right knee is flexed (q3 < 0) over the whole cycle */
    for (uint32_t n = 0; n < gait_sample_count(&DEF); n++) {
        gait_sample_t s;
        gait_sample_at(&DEF, n, &s);
        TEST_ASSERT_TRUE((int32_t)s.q_bam[MODEL_RIGHT][2] < 0);
        TEST_ASSERT_TRUE((int32_t)s.q_bam[MODEL_LEFT][2] > 0);
        TEST_ASSERT_EQUAL_UINT32(0u, s.q_bam[MODEL_RIGHT][4]);
    }
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_vector_params_are_valid_and_default_is_the_header_default);
    RUN_TEST(test_default_walk_matches_python);
    RUN_TEST(test_other_walk_matches_python);
    RUN_TEST(test_cart_table_kernel_matches_python);
    RUN_TEST(test_cart_table_hip_is_zmp_consistent);
    RUN_TEST(test_cart_table_hip_starts_and_ends_at_rest);
    RUN_TEST(test_cart_table_hip_continuity);
    RUN_TEST(test_cart_table_memo_is_keyed_by_zy_and_zx);
    RUN_TEST(test_q5_values);
    RUN_TEST(test_hip_continuity);
    RUN_TEST(test_feet_support_still_swing_lands_on_footprint);
    RUN_TEST(test_zmp_reference_inside_support_polygon);
    RUN_TEST(test_walk_starts_and_ends_standing);
    RUN_TEST(test_addressing);
    RUN_TEST(test_human_table_and_joint_signs);
    return UNITY_END();
}

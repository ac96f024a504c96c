/* fixmath: table sine/cosine, Q30 multiply, integer square roots. */
#include <stdint.h>
#include <stdio.h>

#include "fixmath.h"
#include "unity.h"
#include "vectors/fixmath_vectors.h"

void setUp(void) {}
void tearDown(void) {}

/* angle in millidegrees -> bam32 */
static uint32_t bam_mdeg(int64_t mdeg) { return (uint32_t)(int64_t)((mdeg * 4294967296LL) / 360000LL); }

static void test_sin_cos_exact_at_quadrants(void)
{
    TEST_ASSERT_EQUAL_INT32(0, fx_sin_q30(0u));
    TEST_ASSERT_EQUAL_INT32(FX_Q30_ONE, fx_sin_q30(FX_BAM_90));
    TEST_ASSERT_EQUAL_INT32(0, fx_sin_q30(FX_BAM_180));
    TEST_ASSERT_EQUAL_INT32(-FX_Q30_ONE, fx_sin_q30(FX_BAM_180 + FX_BAM_90));
    TEST_ASSERT_EQUAL_INT32(FX_Q30_ONE, fx_cos_q30(0u));
    TEST_ASSERT_EQUAL_INT32(-FX_Q30_ONE, fx_cos_q30(FX_BAM_180));
}

static void test_sin_known_values(void)
{
    /* sin 30 deg = 0.5, sin 45 deg = 0.70710678, sin -123.8 deg = -0.83098 (Q30 within 5e-6) */
    const int32_t tol = 5369; /* 5e-6 * 2^30 */
    TEST_ASSERT_INT32_WITHIN(tol, FX_Q30_ONE / 2, fx_sin_q30(bam_mdeg(30000)));
    TEST_ASSERT_INT32_WITHIN(tol, 759250125, fx_sin_q30(bam_mdeg(45000)));
    TEST_ASSERT_INT32_WITHIN(tol, -892262780, fx_sin_q30(bam_mdeg(-123800)));
    TEST_ASSERT_INT32_WITHIN(tol, -FX_Q30_ONE / 2, fx_cos_q30(bam_mdeg(120000)));
}

static void test_sin_is_odd_and_pythagorean(void)
{
    /* sweep one turn in odd steps: sin(-x) = -sin(x) within one LSB, sin^2 + cos^2 = 1 within 1e-5 */
    for (uint32_t a = 12345u; a < 0xFFF00000u; a += 0x00A3D70Bu) {
        int32_t s = fx_sin_q30(a), c = fx_cos_q30(a);
        TEST_ASSERT_INT32_WITHIN(1, -s, fx_sin_q30((uint32_t)0u - a));
        int64_t one = ((int64_t)s * s + (int64_t)c * c) >> 30;
        TEST_ASSERT_INT64_WITHIN(10737, FX_Q30_ONE, one);
    }
}

static void test_mul_q30_rounds_to_nearest(void)
{
    TEST_ASSERT_EQUAL_INT32(222760, fx_mul_q30(222760, FX_Q30_ONE));
    TEST_ASSERT_EQUAL_INT32(-111380, fx_mul_q30(222760, -FX_Q30_ONE / 2));
    TEST_ASSERT_EQUAL_INT32(2, fx_mul_q30(3, FX_Q30_ONE / 2)); /* 1.5 rounds up */
    TEST_ASSERT_EQUAL_INT32(-1, fx_mul_q30(-3, FX_Q30_ONE / 2)); /* -1.5 rounds up to -1 */
}

static void test_isqrt(void)
{
    TEST_ASSERT_EQUAL_UINT32(0u, fx_isqrt32(0u));
    TEST_ASSERT_EQUAL_UINT32(1u, fx_isqrt32(3u));
    TEST_ASSERT_EQUAL_UINT32(2u, fx_isqrt32(4u));
    TEST_ASSERT_EQUAL_UINT32(65535u, fx_isqrt32(0xFFFFFFFFu));
    TEST_ASSERT_EQUAL_UINT32(4294967295u, fx_isqrt64(0xFFFFFFFFFFFFFFFFull));
    TEST_ASSERT_EQUAL_UINT32(3000000000u, fx_isqrt64(9000000000000000000ull));
    TEST_ASSERT_EQUAL_UINT32(2999999999u, fx_isqrt64(8999999999999999999ull));
    for (uint64_t r = 1u; r < 4000000000ull; r = r * 3u + 7u) {
        TEST_ASSERT_EQUAL_UINT32((uint32_t)r, fx_isqrt64(r * r));
        TEST_ASSERT_EQUAL_UINT32((uint32_t)r, fx_isqrt64(r * r + 2u * r));
        TEST_ASSERT_EQUAL_UINT32((uint32_t)r - 1u, fx_isqrt64(r * r - 1u));
    }
}

static void test_norms(void)
{
    TEST_ASSERT_EQUAL_UINT32(5u, fx_norm2(3, -4));
    TEST_ASSERT_EQUAL_UINT32(13u, fx_norm3(-3, 4, 12));
    /* 222.76 mm leg in um: 3-4-12 scaled */
    TEST_ASSERT_EQUAL_UINT32(1300000u, fx_norm3(300000, -400000, 1200000));
}

/* fx_sincos_q30 is the same table interpolation as fx_sin_q30 / fx_cos_q30, bit for bit */
static void test_sincos_equals_sin_and_cos(void)
{
    for (uint32_t a = 7u; a < 0xFFF00000u; a += 0x0034F1C3u) {
        int32_t s, c;
        fx_sincos_q30(a, &s, &c);
        TEST_ASSERT_EQUAL_INT32(fx_sin_q30(a), s);
        TEST_ASSERT_EQUAL_INT32(fx_cos_q30(a), c);
    }
}

/* r = floor(sqrt(x)) <=> r^2 <= x and x - r^2 <= 2r (no overflow at r = 2^32 - 1) */
static int is_floor_sqrt(uint64_t x, uint32_t r)
{
    uint64_t r2 = (uint64_t)r * r;
    return r2 <= x && x - r2 <= 2u * (uint64_t)r;
}

/* the Newton square roots (seed + 2 steps + correction) are exact floors: every x below 2^21,
 * every 32-bit square and its neighbours, and a pseudo-random sweep of 64-bit values */
static void test_isqrt_newton_is_exact(void)
{
    for (uint32_t x = 0u; x < (1u << 21); ++x) {
        TEST_ASSERT_TRUE(is_floor_sqrt(x, fx_isqrt32(x)));
    }
    for (uint32_t r = 1u; r < 65536u; r += 3u) {
        uint32_t sq = r * r;
        TEST_ASSERT_EQUAL_UINT32(r, fx_isqrt32(sq));
        TEST_ASSERT_EQUAL_UINT32(r - 1u, fx_isqrt32(sq - 1u));
    }
    uint64_t s = 0x9E3779B97F4A7C15ull;
    for (int i = 0; i < 200000; ++i) {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        uint64_t x = s >> (i % 40); /* every magnitude from 2^24 to 2^64 */
        TEST_ASSERT_TRUE(is_floor_sqrt(x, fx_isqrt64(x)));
        uint32_t lo = (uint32_t)s;
        TEST_ASSERT_TRUE(is_floor_sqrt(lo, fx_isqrt32(lo)));
    }
    for (uint32_t k = 32u; k < 64u; ++k) { /* powers of two and their neighbours */
        uint64_t p = (uint64_t)1 << k;
        TEST_ASSERT_TRUE(is_floor_sqrt(p, fx_isqrt64(p)));
        TEST_ASSERT_TRUE(is_floor_sqrt(p - 1u, fx_isqrt64(p - 1u)));
        TEST_ASSERT_TRUE(is_floor_sqrt(p + 1u, fx_isqrt64(p + 1u)));
    }
}

/* fx_atan2_bam's one-UDIV reciprocal seed at its extremes (normalised denominator 2^31, 2^31 + 1,
 * 2^32 - 1: seed up to 2^31 in Q30, no overflow) and on both operand paths (32 and 64 bit): the
 * diagonal is 45 deg and a tiny ratio 0, within 1e-7 rad (68 bam) */
static void test_atan2_reciprocal_seed_extremes(void)
{
    const int64_t ds[6] = { 1, (int64_t)1 << 31, ((int64_t)1 << 31) + 1, 0xFFFFFFFFll,
                            ((int64_t)1 << 62) + 1, INT64_MAX };
    for (int i = 0; i < 6; ++i) {
        const int64_t d = ds[i];
        TEST_ASSERT_INT32_WITHIN(68, (int32_t)(FX_BAM_90 / 2u), (int32_t)fx_atan2_bam(d, d));
        TEST_ASSERT_INT32_WITHIN(68, (int32_t)(FX_BAM_90 / 2u + FX_BAM_90), (int32_t)fx_atan2_bam(d, -d));
        TEST_ASSERT_INT32_WITHIN(68, 0, (int32_t)fx_atan2_bam(d / 0x40000000ll, d));
        TEST_ASSERT_INT32_WITHIN(68, (int32_t)FX_BAM_90, (int32_t)fx_atan2_bam(d, d / 0x40000000ll));
    }
}

/* fx_atan2_bam against Python's math.atan2 (test/vectors/fixmath_vectors.h): every octant, the
 * axes and diagonals, magnitudes 1 .. 2^62; 1e-7 rad = 68 bam */
static void test_atan2_matches_double_precision(void)
{
    int32_t worst = 0;
    for (unsigned i = 0; i < FX_ATAN2_VECTOR_COUNT; ++i) {
        const fx_atan2_vector_t *v = &FX_ATAN2_VECTORS[i];
        int32_t d = (int32_t)(fx_atan2_bam(v->y, v->x) - v->atan2_bam);
        if (d < 0) {
            d = -d;
        }
        if (d > worst) {
            worst = d;
        }
        TEST_ASSERT_INT32_WITHIN(68, 0, d);
    }
    TEST_ASSERT_EQUAL_UINT32(0u, fx_atan2_bam(0, 0));
    TEST_ASSERT_EQUAL_UINT32(FX_BAM_90, fx_atan2_bam(12345, 0));
    TEST_ASSERT_EQUAL_UINT32(FX_BAM_180, fx_atan2_bam(0, -7));
    TEST_ASSERT_EQUAL_UINT32(FX_BAM_180 + FX_BAM_90, fx_atan2_bam(-1, 0));
    TEST_ASSERT_EQUAL_UINT32(FX_BAM_90 / 2u, fx_atan2_bam(INT64_MAX, INT64_MAX));
    TEST_ASSERT_EQUAL_UINT32(FX_BAM_180 + FX_BAM_90 + FX_BAM_90 / 2u, fx_atan2_bam(INT64_MIN + 1, INT64_MAX));
    char msg[64];
    snprintf(msg, sizeof msg, "max |atan2 - double| = %ld bam", (long)worst);
    TEST_MESSAGE(msg);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_sin_cos_exact_at_quadrants);
    RUN_TEST(test_sin_known_values);
    RUN_TEST(test_sin_is_odd_and_pythagorean);
    RUN_TEST(test_mul_q30_rounds_to_nearest);
    RUN_TEST(test_isqrt);
    RUN_TEST(test_norms);
    RUN_TEST(test_sincos_equals_sin_and_cos);
    RUN_TEST(test_isqrt_newton_is_exact);
    RUN_TEST(test_atan2_matches_double_precision);
    RUN_TEST(test_atan2_reciprocal_seed_extremes);
    return UNITY_END();
}

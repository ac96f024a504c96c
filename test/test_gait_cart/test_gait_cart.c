/* gait, cart-table hip (hip_mode 1): every sample of two cart-table walks against the
 * double-precision reference (test/vectors/gait_vectors.h), 0.05 mm / 0.01 deg. Split from
 * test_gait so that each suite fits the Teensy 3.1's flash (issue 16, docs/testing.md). */
#include "gait_check.h"

void setUp(void) {}
void tearDown(void) {}

static void test_cart_table_walk_matches_python(void) { check_vec(&GAIT_VEC_PARAMS_CART, GAIT_VEC_CART, GAIT_VEC_CART_COUNT); }
static void test_cart_table_walk2_matches_python(void) { check_vec(&GAIT_VEC_PARAMS_CART2, GAIT_VEC_CART2, GAIT_VEC_CART2_COUNT); }

/* lib/gait keeps one walk's cart-table constants (its static memo, keyed by the parameters they
 * depend on): two walks sampled in turn, sample by sample, each still matches its vectors. The
 * first walk's kernel is too wide for the memo's weight table (K = 144: the per-sample path), the
 * second's is tabled (K = 30). */
static void test_two_walks_interleaved_match_python(void)
{
    uint16_t k1 = 0, k2 = 0;
    (void)gait_ct_kernel(&GAIT_VEC_PARAMS_CART, &k1);
    (void)gait_ct_kernel(&GAIT_VEC_PARAMS_CART2, &k2);
    TEST_ASSERT_GREATER_THAN_UINT32(124u, k1);
    TEST_ASSERT_LESS_THAN_UINT32(124u, k2);
    for (uint32_t n = 0; n < GAIT_VEC_CART_COUNT; n++) {
        check_sample(&GAIT_VEC_PARAMS_CART, GAIT_VEC_CART, n);
        check_sample(&GAIT_VEC_PARAMS_CART2, GAIT_VEC_CART2, n % GAIT_VEC_CART2_COUNT);
    }
}

/* gait_sample_base_at: every field it sets is gait_sample_at's (the ZMP reference with the rest
 * shifts included), on both walks and on the spec hip (hip_mode 0) */
static void check_base(const gait_params_t *p)
{
    const uint32_t count = gait_sample_count(p);
    for (uint32_t n = 0; n < count; n++) {
        gait_sample_t a, b;
        TEST_ASSERT_EQUAL_INT(0, gait_sample_at(p, n, &a));
        TEST_ASSERT_EQUAL_INT(0, gait_sample_base_at(p, n, &b));
        TEST_ASSERT_EQUAL_UINT32(a.n, b.n);
        TEST_ASSERT_EQUAL_INT32(a.t_us, b.t_us);
        TEST_ASSERT_EQUAL_INT(a.step, b.step);
        TEST_ASSERT_EQUAL_UINT(a.i, b.i);
        TEST_ASSERT_EQUAL_UINT(a.phase, b.phase);
        TEST_ASSERT_EQUAL_UINT(a.support, b.support);
        TEST_ASSERT_EQUAL_INT32(a.hip.z, b.hip.z);
        TEST_ASSERT_EQUAL_MEMORY(&a.foot[0].x, &b.foot[0].x, 3 * sizeof(int32_t));
        TEST_ASSERT_EQUAL_MEMORY(&a.foot[1].x, &b.foot[1].x, 3 * sizeof(int32_t));
        TEST_ASSERT_EQUAL_MEMORY(a.zmp_um, b.zmp_um, sizeof a.zmp_um);
        TEST_ASSERT_EQUAL_UINT(0u, b.poly_n);
    }
    gait_sample_t s;
    TEST_ASSERT_EQUAL_INT(-1, gait_sample_base_at(p, count, &s));
}

static void test_sample_base_is_sample_at_without_the_hip(void)
{
    check_base(&GAIT_VEC_PARAMS_CART);
    check_base(&GAIT_VEC_PARAMS_CART2);
    gait_params_t spec = GAIT_VEC_PARAMS_CART2;
    spec.hip_mode = 0u;
    check_base(&spec);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_cart_table_walk_matches_python);
    RUN_TEST(test_cart_table_walk2_matches_python);
    RUN_TEST(test_two_walks_interleaved_match_python);
    RUN_TEST(test_sample_base_is_sample_at_without_the_hip);
    return UNITY_END();
}

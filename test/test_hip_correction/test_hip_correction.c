/* ga_hip_correction (lib/gait_optimizer, the played-consistent hip) against its Python twin
 * marcha.optimize.consistent.corrected_reference on every sample of two walks, the correction's
 * effect on the multi-body ZMP, its rest at both ends, and bad arguments.
 * Vectors: test/vectors/correct_vectors.h. */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "gait.h"
#include "gait_optimizer.h"
#include "unity.h"
#include "vectors/correct_vectors.h"

/* C (integer um centres, fixed-point kernel) vs Python (double): the measured largest difference is
 * printed (5 um at the commit that added it); the bound is 20 um */
#define DC_TOL_UM 20

#define N_MAX 200
static int32_t dc[N_MAX][2], work[N_MAX][2];

void setUp(void) {}
void tearDown(void) {}

static int32_t max_diff(const int32_t (*want)[2], uint16_t n)
{
    int32_t worst = 0;
    for (uint16_t m = 0; m < n; ++m)
        for (int c = 0; c < 2; ++c) {
            int32_t d = dc[m][c] - want[m][c];
            if (d < 0) d = -d;
            if (d > worst) worst = d;
        }
    return worst;
}

static void check_walk(const gait_params_t *p, uint8_t it, uint16_t n, const int32_t (*want)[2], const char *tag)
{
    TEST_ASSERT_EQUAL_UINT32(n, gait_sample_count(p));
    memset(dc, 0, sizeof dc);
    TEST_ASSERT_EQUAL_INT(0, ga_hip_correction(p, it, n, dc, work));
    const int32_t worst = max_diff(want, n);
    printf("ga_hip_correction %s (%u samples, %u iterations): largest C - Python difference %d um\n", tag,
           (unsigned)n, (unsigned)it, (int)worst);
    TEST_ASSERT_LESS_OR_EQUAL_INT32(DC_TOL_UM, worst);
}

static void test_correction_matches_python_short_walk(void)
{
    check_walk(&CORRECT_PARAMS_SHORT, CORRECT_ITER_SHORT, CORRECT_N_SHORT, CORRECT_DC_SHORT, "SHORT");
}

static void test_correction_matches_python_coarse_walk(void)
{
    check_walk(&CORRECT_PARAMS_COARSE, CORRECT_ITER_COARSE, CORRECT_N_COARSE, CORRECT_DC_COARSE, "COARSE");
}

/* mean |e| (um) of the multi-body ZMP error after `it` corrections: one more iteration with its
 * work buffer is e itself (negated, with the rest shifts at the ends only) */
static int64_t mean_error_um(const gait_params_t *p, uint16_t n, uint8_t it)
{
    memset(dc, 0, sizeof dc);
    TEST_ASSERT_EQUAL_INT(0, ga_hip_correction(p, it, n, dc, work));
    TEST_ASSERT_EQUAL_INT(0, ga_hip_correction(p, 1, n, dc, work));
    const uint32_t s0 = gait_start_samples(p);
    int64_t sum = 0;
    uint16_t cnt = 0;
    for (uint16_t m = (uint16_t)(s0 + 1u); m + s0 + 1u < n; ++m, ++cnt)   /* away from the shifted ends */
        sum += (work[m][0] < 0 ? -work[m][0] : work[m][0]) + (work[m][1] < 0 ? -work[m][1] : work[m][1]);
    return sum / cnt;
}

static void test_correction_drives_the_multibody_zmp_to_the_reference(void)
{
    const gait_params_t *p = &CORRECT_PARAMS_SHORT;
    const uint16_t n = CORRECT_N_SHORT;
    const int64_t e0 = mean_error_um(p, n, 0), e1 = mean_error_um(p, n, 1), e2 = mean_error_um(p, n, 2);
    printf("mean |e_x| + |e_y| after 0 / 1 / 2 corrections: %lld / %lld / %lld um\n", (long long)e0,
           (long long)e1, (long long)e2);
    TEST_ASSERT_TRUE(e0 > 8000);
    TEST_ASSERT_TRUE(e1 * 2 < e0);
    TEST_ASSERT_TRUE(e2 * 2 < e1);
}

static void test_correction_rests_at_both_ends(void)
{
    const uint16_t n = CORRECT_N_SHORT;
    memset(dc, 0, sizeof dc);
    TEST_ASSERT_EQUAL_INT(0, ga_hip_correction(&CORRECT_PARAMS_SHORT, 2, n, dc, work));
    for (int c = 0; c < 2; ++c) {
        TEST_ASSERT_INT32_WITHIN(2, dc[0][c], dc[1][c]);          /* < 2 um a sample at both ends */
        TEST_ASSERT_INT32_WITHIN(2, dc[n - 1][c], dc[n - 2][c]);
    }
    TEST_ASSERT_TRUE(dc[0][0] > 5000);    /* the static CoM-hip offset in x is corrected (~8 mm) */
}

static void test_zero_iterations_and_bad_arguments(void)
{
    const uint16_t n = CORRECT_N_SHORT;
    for (uint16_t m = 0; m < n; ++m) dc[m][0] = dc[m][1] = 7;
    TEST_ASSERT_EQUAL_INT(0, ga_hip_correction(&CORRECT_PARAMS_SHORT, 0, n, dc, work));
    for (uint16_t m = 0; m < n; ++m) TEST_ASSERT_EQUAL_INT32(7, dc[m][0]);
    TEST_ASSERT_EQUAL_INT(-1, ga_hip_correction(&CORRECT_PARAMS_SHORT, 1, (uint16_t)(n - 1u), dc, work));
    TEST_ASSERT_EQUAL_INT(-1, ga_hip_correction(&CORRECT_PARAMS_SHORT, GA_CORRECT_ITER_MAX + 1, n, dc, work));
    for (uint16_t m = 0; m < n; ++m) TEST_ASSERT_EQUAL_INT32(7, dc[m][1]);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_correction_matches_python_short_walk);
    RUN_TEST(test_correction_matches_python_coarse_walk);
    RUN_TEST(test_correction_drives_the_multibody_zmp_to_the_reference);
    RUN_TEST(test_correction_rests_at_both_ends);
    RUN_TEST(test_zero_iterations_and_bad_arguments);
    return UNITY_END();
}

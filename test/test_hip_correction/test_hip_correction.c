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

/* ---------------------------------------------------------------- the windowed correction */
/* the windowed correction on the default walk (2 iterations): 53 um at sample 9 at the commit that
 * added it, near the start where the rest shift's amplitude weighs e[0]; the fixed-point poses' e
 * alternates by about 0.1 mm sample to sample in the second iteration (integer-um hips through the
 * IK and the second differences), in the whole-walk function too. Elsewhere within 2 um. */
#define DCW_TOL_UM 80
#define W_ROWS 1200
static int32_t wdc[N_MAX][2], wwork[W_ROWS][2], wstitch[520][2], wpad[520][2];

/* every window of a walk (one per step) by ga_correct_begin / ga_correct_step(units), stitched;
 * wpad[m] the dc of sample m that the window before m's own computed as its neighbour (m = s1) */
static void run_windows(const gait_params_t *p, uint8_t it, uint32_t units, uint32_t *steps_max)
{
    const uint16_t n = (uint16_t)gait_sample_count(p), w = p->samples_per_step;
    *steps_max = 0;
    for (uint16_t s0 = 0; s0 < n; s0 = (uint16_t)(s0 + w)) {
        const uint16_t s1 = (uint16_t)(s0 + w < n ? s0 + w : n);
        ga_correct_state_t st;
        TEST_ASSERT_TRUE(ga_correct_work(p, it, s0, s1) <= W_ROWS);
        TEST_ASSERT_EQUAL_INT(0, ga_correct_begin(&st, p, it, s0, s1, wdc, wwork, W_ROWS));
        uint32_t steps = 0;
        int rc;
        while ((rc = ga_correct_step(&st, units)) == 0) ++steps;
        TEST_ASSERT_EQUAL_INT(1, rc);
        if (steps > *steps_max) *steps_max = steps;
        const uint16_t o0 = s0 ? (uint16_t)(s0 - 1u) : 0u;
        for (uint16_t m = s0; m < s1; ++m) {
            wstitch[m][0] = wdc[m - o0][0];
            wstitch[m][1] = wdc[m - o0][1];
        }
        if (s1 < n) {
            wpad[s1][0] = wdc[s1 - o0][0];
            wpad[s1][1] = wdc[s1 - o0][1];
        }
    }
}

static void check_windowed(const gait_params_t *p, uint8_t it, uint16_t n, const int32_t (*want)[2], const char *tag)
{
    TEST_ASSERT_EQUAL_UINT32(n, gait_sample_count(p));
    uint32_t steps1 = 0, stepsbig = 0;
    run_windows(p, it, 0xffffffffu, &stepsbig);
    static int32_t once[520][2];
    memcpy(once, wstitch, sizeof once);
    run_windows(p, it, 1u, &steps1);   /* one unit a call: the same numbers */
    TEST_ASSERT_EQUAL_MEMORY(once, wstitch, (size_t)n * sizeof once[0]);
    TEST_ASSERT_EQUAL_UINT32(0, stepsbig);
    int32_t worst = 0, seam = 0;
    for (uint16_t m = 0; m < n; ++m)
        for (int c = 0; c < 2; ++c) {
            int32_t d = wstitch[m][c] - want[m][c];
            if (d < 0) d = -d;
            if (d > worst) worst = d;
        }
    for (uint16_t m = p->samples_per_step; m < n; m = (uint16_t)(m + p->samples_per_step))
        for (int c = 0; c < 2; ++c) {
            int32_t d = wpad[m][c] - wstitch[m][c];
            if (d < 0) d = -d;
            if (d > seam) seam = d;
        }
    printf("ga_correct windows %s (%u samples, %u iterations): largest C - Python difference %d um; a window's "
           "neighbour sample vs the next window's own %d um; %u calls of 1 unit in the longest window\n",
           tag, (unsigned)n, (unsigned)it, (int)worst, (int)seam, (unsigned)(steps1 + 1u));
    TEST_ASSERT_LESS_OR_EQUAL_INT32(DCW_TOL_UM, worst);
    TEST_ASSERT_LESS_OR_EQUAL_INT32(DC_TOL_UM, seam);
}

static void test_windowed_correction_matches_python_default_walk(void)
{
    check_windowed(&CORRECTW_PARAMS_DEFAULT, CORRECTW_ITER_DEFAULT, CORRECTW_N_DEFAULT, CORRECTW_DC_DEFAULT, "DEFAULT");
}

static void test_windowed_correction_matches_python_coarse_walk(void)
{
    check_windowed(&CORRECTW_PARAMS_COARSE, CORRECTW_ITER_COARSE, CORRECTW_N_COARSE, CORRECTW_DC_COARSE, "COARSE");
}

static void test_windowed_correction_bad_arguments(void)
{
    const gait_params_t *p = &CORRECTW_PARAMS_DEFAULT;
    ga_correct_state_t st;
    const uint32_t need = ga_correct_work(p, 2, 80, 160);
    TEST_ASSERT_EQUAL_INT(-1, ga_correct_begin(&st, p, 2, 80, 160, wdc, wwork, need - 1u));
    TEST_ASSERT_EQUAL_INT(0, ga_correct_begin(&st, p, 2, 80, 160, wdc, wwork, need));
    TEST_ASSERT_EQUAL_INT(-1, ga_correct_begin(&st, p, 0, 80, 160, wdc, wwork, W_ROWS));
    TEST_ASSERT_EQUAL_INT(-1, ga_correct_begin(&st, p, GA_CORRECT_ITER_MAX + 1, 80, 160, wdc, wwork, W_ROWS));
    TEST_ASSERT_EQUAL_INT(-1, ga_correct_begin(&st, p, 2, 160, 160, wdc, wwork, W_ROWS));
    TEST_ASSERT_EQUAL_INT(-1, ga_correct_begin(&st, p, 2, 0, (uint16_t)(CORRECTW_N_DEFAULT + 1), wdc, wwork, W_ROWS));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_correction_matches_python_short_walk);
    RUN_TEST(test_correction_matches_python_coarse_walk);
    RUN_TEST(test_correction_drives_the_multibody_zmp_to_the_reference);
    RUN_TEST(test_correction_rests_at_both_ends);
    RUN_TEST(test_zero_iterations_and_bad_arguments);
    RUN_TEST(test_windowed_correction_matches_python_default_walk);
    RUN_TEST(test_windowed_correction_matches_python_coarse_walk);
    RUN_TEST(test_windowed_correction_bad_arguments);
    return UNITY_END();
}

/* lib/balance: the tick law against its Python twin (test/vectors/balance_vectors.h, make gen), and
 * the rules that the vectors cannot show by themselves: off is nothing, a new swing starts from the
 * landed offsets, the separation and the clamps hold. */
#include <string.h>

#include "balance.h"
#include "unity.h"
#include "vectors/balance_vectors.h"

void setUp(void) {}
void tearDown(void) {}

static void test_exp_matches_the_twin_and_exp(void)
{
    for (unsigned k = 0; k < BAL_EXP_VECTOR_COUNT; k++)
        TEST_ASSERT_EQUAL_INT32(BAL_EXP_VECTORS[k][1], bal_exp_q16(BAL_EXP_VECTORS[k][0]));
    /* exp(1) = 2.71828: within 0.1 % */
    int32_t e = bal_exp_q16(65536);
    TEST_ASSERT_INT32_WITHIN(180, 178145, e);
    TEST_ASSERT_EQUAL_INT32(65536, bal_exp_q16(-5));
}

static void test_streams_match_the_twin(void)
{
    for (unsigned c = 0; c < BAL_VECTOR_CONFIGS; c++) {
        bal_t b;
        bal_init(&b, &BAL_VECTOR_CONFIG[c]);
        for (unsigned k = 0; k < BAL_VECTOR_TICKS; k++) {
            const bal_vector_t *v = &BAL_VECTOR_STREAM[c][k];
            bal_out_t o;
            bal_step(&b, &v->in, &o);
            for (int a = 0; a < 2; a++) {
                TEST_ASSERT_EQUAL_INT32(v->out.hip_um[a], o.hip_um[a]);
                TEST_ASSERT_EQUAL_INT32(v->out.foot_um[0][a], o.foot_um[0][a]);
                TEST_ASSERT_EQUAL_INT32(v->out.foot_um[1][a], o.foot_um[1][a]);
            }
            TEST_ASSERT_EQUAL_INT32(v->out.rate_q16, o.rate_q16);
            TEST_ASSERT_EQUAL_INT32(v->out.d_hip_pitch_bam, o.d_hip_pitch_bam);
            TEST_ASSERT_EQUAL_INT32(v->out.d_hip_roll_bam, o.d_hip_roll_bam);
        }
    }
}

static bal_in_t single(int16_t step, uint8_t stance, uint32_t t_us, int32_t ex, int32_t ey)
{
    bal_in_t i;
    memset(&i, 0, sizeof i);
    i.valid = 1;
    i.phase = BAL_PHASE_SINGLE;
    i.stance = stance;
    i.step = step;
    i.t_us = t_us;
    i.phase_us = 700000;
    i.dxi_um[0] = ex;
    i.dxi_um[1] = ey;
    i.foot_y_um[0] = -35355;
    i.foot_y_um[1] = 35355;
    i.omega_q16 = 503906;
    return i;
}

/* the default configuration, switched on, and the law's state at its start */
static void started(bal_t *b, bal_config_t *c)
{
    bal_config_default(c);
    c->on = 1;
    bal_init(b, c);
}

static void test_off_is_nothing(void)
{
    bal_config_t c;
    bal_config_default(&c);   /* on = 0 */
    bal_t b;
    bal_init(&b, &c);
    bal_in_t i = single(3, 0, 100000, 60000, -40000);
    i.pitch_bam = 10000000;
    i.gyro_x_urad_s = 3000000;
    bal_out_t o;
    bal_step(&b, &i, &o);
    TEST_ASSERT_EQUAL_INT32(BAL_RATE_ONE, o.rate_q16);
    TEST_ASSERT_EQUAL_INT32(0, o.hip_um[0] | o.hip_um[1] | o.foot_um[0][0] | o.foot_um[0][1] | o.foot_um[1][0] |
                                   o.foot_um[1][1] | o.d_hip_pitch_bam | o.d_hip_roll_bam);
}

static void test_a_forward_error_steps_forward_within_reach_and_hurries(void)
{
    bal_config_t c;
    bal_t b;
    started(&b, &c);
    bal_out_t o;
    /* right stance, left swing: a 90 mm forward error over the whole swing */
    for (uint32_t t = 0; t <= 700000; t += 10000) {
        bal_in_t i = single(4, 0, t, 90000, 0);
        bal_step(&b, &i, &o);
    }
    TEST_ASSERT_EQUAL_INT32(c.step_max_mm * 1000, o.foot_um[1][0]);   /* the left foot at its bound */
    TEST_ASSERT_EQUAL_INT32(0, o.foot_um[0][0]);                       /* the stance foot stays */
    TEST_ASSERT_EQUAL_INT32(-c.hip_max_mm * 1000, o.hip_um[0]);        /* the hip against the error */
    /* early in a new swing with the need beyond reach: the clock runs faster, within rate_max */
    bal_in_t i = single(5, 1, 0, 90000, 0);
    bal_step(&b, &i, &o);
    TEST_ASSERT_TRUE(o.rate_q16 > BAL_RATE_ONE);
    TEST_ASSERT_TRUE(o.rate_q16 <= (int32_t)(c.rate_max_pct * 65536 / 100));
    /* the left foot, now the stance foot, keeps where it landed */
    TEST_ASSERT_EQUAL_INT32(c.step_max_mm * 1000, o.foot_um[1][0]);
}

static void test_the_swing_foot_never_comes_closer_than_sep_min(void)
{
    bal_config_t c;
    bal_t b;
    started(&b, &c);
    bal_out_t o;
    /* right stance, left swing, an error towards the right (-y): the left foot would move inward */
    for (uint32_t t = 0; t <= 700000; t += 10000) {
        bal_in_t i = single(2, 0, t, 0, -80000);
        bal_step(&b, &i, &o);
        const int32_t y_left = 35355 + o.foot_um[1][1], y_right = -35355 + o.foot_um[0][1];
        TEST_ASSERT_TRUE(y_left - y_right >= c.sep_min_mm * 1000 - 1);
    }
}

static void test_double_support_holds_while_the_com_lags(void)
{
    bal_config_t c;
    bal_t b;
    started(&b, &c);
    bal_out_t o;
    bal_in_t i = single(2, 0, 0, 0, 0);
    i.phase = BAL_PHASE_DOUBLE;
    i.stance = 1;                /* the left foot landed: the CoM should move towards +y */
    i.phase_us = 300000;
    i.dxi_um[1] = -30000;        /* it lags 30 mm to the right */
    bal_step(&b, &i, &o);
    TEST_ASSERT_TRUE(o.rate_q16 < BAL_RATE_ONE);
    TEST_ASSERT_TRUE(o.rate_q16 >= (int32_t)(c.hold_min_pct * 65536 / 100));
    i.dxi_um[1] = 30000;         /* ahead of it: no hold */
    bal_step(&b, &i, &o);
    TEST_ASSERT_EQUAL_INT32(BAL_RATE_ONE, o.rate_q16);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_exp_matches_the_twin_and_exp);
    RUN_TEST(test_streams_match_the_twin);
    RUN_TEST(test_off_is_nothing);
    RUN_TEST(test_a_forward_error_steps_forward_within_reach_and_hurries);
    RUN_TEST(test_the_swing_foot_never_comes_closer_than_sep_min);
    RUN_TEST(test_double_support_holds_while_the_com_lags);
    return UNITY_END();
}

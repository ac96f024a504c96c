/* lib/sag_ff against the double-precision model (host/marcha/optimize/sag.py) through
 * test/vectors/sag_ff_vectors.h, and the compliance law's inverse on its own. */
#include "sag_ff.h"
#include "../vectors/sag_ff_vectors.h"
#include "../vectors/sag_fb_vectors.h"
#include "unity.h"

void setUp(void) {}
void tearDown(void) {}

static void pose_of(const sag_ff_vector_t *v, uint32_t qr[MODEL_JOINTS], uint32_t ql[MODEL_JOINTS], vec3_um_t *hip,
                    model_pose_t *pose)
{
    for (uint8_t j = 0; j < MODEL_JOINTS; j++) {
        qr[j] = v->q_bam[j];
        ql[j] = v->q_bam[MODEL_JOINTS + j];
    }
    hip->x = v->hip_um[0];
    hip->y = v->hip_um[1];
    hip->z = v->hip_um[2];
    model_pose(qr, ql, hip, pose);
}

static int64_t abs64(int64_t x) { return x < 0 ? -x : x; }
static int32_t sat32(int64_t x) { return x > INT32_MAX ? INT32_MAX : (int32_t)x; }

static void test_torques_equal_the_python_model(void)
{
    int64_t worst = 0;
    for (uint32_t k = 0; k < SAG_FF_VECTOR_COUNT; k++) {
        const sag_ff_vector_t *v = &SAG_FF_VECTORS[k];
        uint32_t qr[MODEL_JOINTS], ql[MODEL_JOINTS];
        vec3_um_t hip;
        model_pose_t pose;
        pose_of(v, qr, ql, &hip, &pose);
        int64_t tau[2 * MODEL_JOINTS];
        sag_ff_torques(qr, ql, &hip, &pose, v->support, tau);
        for (uint8_t j = 0; j < 2u * MODEL_JOINTS; j++) {
            int64_t d = abs64(tau[j] - v->tau_nnm[j]);
            if (d > worst) worst = d;
        }
    }
    /* 0.2 mN m: the fixed-point pose (um) and the link weights rounded to the mN */
    TEST_ASSERT_LESS_OR_EQUAL_INT32(200000, sat32(worst));
}

static void test_offsets_equal_the_python_model(void)
{
    int64_t worst = 0, biggest = 0;
    for (uint32_t k = 0; k < SAG_FF_VECTOR_COUNT; k++) {
        const sag_ff_vector_t *v = &SAG_FF_VECTORS[k];
        uint32_t qr[MODEL_JOINTS], ql[MODEL_JOINTS];
        vec3_um_t hip;
        model_pose_t pose;
        pose_of(v, qr, ql, &hip, &pose);
        int32_t dq[2 * MODEL_JOINTS];
        sag_ff_offsets(&v->cfg, qr, ql, &hip, &pose, v->support, dq);
        for (uint8_t j = 0; j < 2u * MODEL_JOINTS; j++) {
            int64_t d = abs64((int64_t)dq[j] - v->dq_bam[j]);
            if (d > worst) worst = d;
            if (abs64(v->dq_bam[j]) > biggest) biggest = abs64(v->dq_bam[j]);
        }
    }
    TEST_ASSERT_GREATER_THAN_INT32(11930464, sat32(biggest));   /* the vectors hold offsets above 1 deg */
    TEST_ASSERT_LESS_OR_EQUAL_INT32(59652, sat32(worst));      /* within 0.005 deg (59652 bam) */
}

static void test_inverse_law_margin_punch_slope_and_limit(void)
{
    const sag_ff_config_t c = { 1, 32, 32, 100 };
    const int64_t stall = MODEL_SERVO_STALL_NNM;
    TEST_ASSERT_EQUAL_INT32(0, sag_ff_error_q16(&c, 0));
    /* half the punch torque: half the margin */
    TEST_ASSERT_INT32_WITHIN(2, 32768, sag_ff_error_q16(&c, stall * 16 / 1023));
    /* the punch: the margin's edge; a quarter of the way from the punch to full: margin + 8 */
    TEST_ASSERT_INT32_WITHIN(2, 65536, sag_ff_error_q16(&c, stall * 32 / 1023));
    int64_t quarter = stall * 32 / 1023 + (stall * 991 / 1023) / 4;
    TEST_ASSERT_INT32_WITHIN(4, 9 * 65536, sag_ff_error_q16(&c, quarter));
    TEST_ASSERT_INT32_WITHIN(4, -9 * 65536, sag_ff_error_q16(&c, -quarter));
    /* at and beyond the stall torque: margin + slope */
    TEST_ASSERT_EQUAL_INT32(33 * 65536, sag_ff_error_q16(&c, stall));
    TEST_ASSERT_EQUAL_INT32(33 * 65536, sag_ff_error_q16(&c, 3 * stall));
    /* no punch: any torque is past the margin */
    const sag_ff_config_t z = { 2, 8, 0, 100 };
    TEST_ASSERT_INT32_WITHIN(2, 2 * 65536 + 4 * 65536, sag_ff_error_q16(&z, stall / 2));
    /* gain 0: no offsets */
    const sag_ff_config_t off = { 1, 32, 32, 0 };
    uint32_t qr[MODEL_JOINTS], ql[MODEL_JOINTS];
    vec3_um_t hip;
    model_pose_t pose;
    pose_of(&SAG_FF_VECTORS[3], qr, ql, &hip, &pose);
    int32_t dq[2 * MODEL_JOINTS];
    sag_ff_offsets(&off, qr, ql, &hip, &pose, SAG_FF_VECTORS[3].support, dq);
    for (uint8_t j = 0; j < 2u * MODEL_JOINTS; j++) TEST_ASSERT_EQUAL_INT32(0, dq[j]);
}

/* ------------------------------------------------------------------ sag feedback */
static void test_feedback_equals_the_python_twin(void)
{
    sag_fb_t s;
    sag_fb_begin(&s, &SAG_FB_VECTOR_FF, SAG_FB_VECTOR_GAIN);
    for (uint32_t k = 0; k < SAG_FB_VECTOR_COUNT; k++) {
        const sag_fb_vector_t *v = &SAG_FB_VECTORS[k];
        sag_fb_read(&s, v->joint, v->status, v->present_bam);
        sag_fb_sent(&s, v->goal_bam, v->duty_q15);
        TEST_ASSERT_EQUAL_INT32(v->slope_q8[0], s.slope_q8[0]);
        TEST_ASSERT_EQUAL_INT32(v->slope_q8[1], s.slope_q8[1]);
        for (uint8_t j = 0; j < SAG_FB_JOINTS; j++)
            TEST_ASSERT_EQUAL_INT32(v->corr_bam[j], sag_fb_correction_bam(&s, j, v->duty_q15[j]));
    }
    TEST_ASSERT_EQUAL_UINT32(SAG_FB_VECTOR_ACCEPTED, s.accepted);
    TEST_ASSERT_EQUAL_UINT16(SAG_FB_VECTOR_DROPPED, s.dropped);
}

#define UNIT_BAM 3498702   /* one AX unit, 2^32 x 5 / 6138 bam, rounded */

/* A stance-like walk on a static compliant plant of slope true_slope (whole-unit readings, one READ
 * a tick round-robin over the ten joints): the duties of a stance leg alternating every 100 ticks,
 * the goals the planned angle plus the feed-forward at the parameter's slope plus the correction.
 * read_fn may spoil a reading (NULL: none). Returns the ticks run. */
typedef uint8_t (*spoil_fn)(uint32_t k, uint8_t j, int32_t *present);
static void run_plant(sag_fb_t *s, const sag_ff_config_t *ff, int32_t true_slope, uint32_t ticks, spoil_fn spoil)
{
    int32_t prev_goal[SAG_FB_JOINTS] = { 0 }, prev_duty[SAG_FB_JOINTS] = { 0 };
    for (uint32_t k = 0; k < ticks; k++) {
        int32_t goal[SAG_FB_JOINTS], duty[SAG_FB_JOINTS];
        const uint8_t stance = (uint8_t)((k / 100u) & 1u);
        for (uint8_t j = 0; j < SAG_FB_JOINTS; j++) {
            const uint8_t leg = (uint8_t)(j / MODEL_JOINTS), q = (uint8_t)(j % MODEL_JOINTS);
            /* hip roll and knee carry the weight (0.3, 0.35 of stall), the others little */
            const int32_t amp = q == 0 ? 9830 : q == 2 ? 11469 : 1311;
            duty[j] = leg == stance ? ((j & 1u) ? -amp : amp) : 0;
            const int32_t ff_q8 = sag_fb_inside_q8(ff, duty[j]) + (int32_t)(((int64_t)ff->slope * sag_fb_ramp_q15(ff, duty[j])) / 128);
            goal[j] = (int32_t)(q * 20 * UNIT_BAM) + (int32_t)((int64_t)ff_q8 * UNIT_BAM / 256) + sag_fb_correction_bam(s, j, duty[j]);
        }
        const uint8_t j = (uint8_t)(k % SAG_FB_JOINTS);
        const int32_t err_q8 = sag_fb_inside_q8(ff, prev_duty[j]) + (int32_t)(((int64_t)true_slope * sag_fb_ramp_q15(ff, prev_duty[j])) / 128);
        int64_t u = ((int64_t)prev_goal[j] * 256 - (int64_t)err_q8 * UNIT_BAM);
        u = u >= 0 ? (u + 128 * UNIT_BAM) / (256 * (int64_t)UNIT_BAM) : -((-u + 128 * (int64_t)UNIT_BAM) / (256 * (int64_t)UNIT_BAM));
        int32_t present = (int32_t)(u * UNIT_BAM);
        uint8_t status = spoil ? spoil(k, j, &present) : SAG_FB_READ_OK;
        sag_fb_read(s, j, status, present);
        sag_fb_sent(s, goal, duty);
        for (uint8_t i = 0; i < SAG_FB_JOINTS; i++) {
            prev_goal[i] = goal[i];
            prev_duty[i] = duty[i];
        }
    }
}

static void test_feedback_converges_to_softer_and_stiffer_servos(void)
{
    const sag_ff_config_t ff = { 1, 32, 32, 100 };
    const int32_t slopes[3] = { 16, 64, 100 };   /* stiffer, half as stiff (the robustness case), softer still */
    for (uint8_t t = 0; t < 3u; t++) {
        sag_fb_t s;
        sag_fb_begin(&s, &ff, 100);
        TEST_ASSERT_EQUAL_INT32(32 * 256, s.slope_q8[0]);
        run_plant(&s, &ff, slopes[t], 2000, 0);   /* 20 s: about 200 reads of each joint */
        /* within 8 % or 2 units, the larger (whole-unit readings bias a stiff servo's small errors) */
        const int32_t tol = slopes[t] * 256 * 8 / 100 > 512 ? slopes[t] * 256 * 8 / 100 : 512;
        for (uint8_t l = 0; l < SAG_FB_LEGS; l++) TEST_ASSERT_INT32_WITHIN(tol, slopes[t] * 256, s.slope_q8[l]);
        TEST_ASSERT_GREATER_THAN_UINT32(200u, s.accepted);
        /* the knee of the stance leg at duty 0.35: (s - 32) x ramp x 100 % x 100 % */
        const int32_t ramp = sag_fb_ramp_q15(&ff, 11469);
        const int64_t want = (int64_t)(s.slope_q8[0] - 32 * 256) * ramp / 32768 * UNIT_BAM / 256;
        TEST_ASSERT_INT32_WITHIN(UNIT_BAM / 64 + 2, (int32_t)want, sag_fb_correction_bam(&s, 2, 11469));
    }
    /* the slope of the parameter: the estimate stays there, the correction near 0 */
    sag_fb_t s;
    sag_fb_begin(&s, &ff, 100);
    run_plant(&s, &ff, 32, 2000, 0);
    TEST_ASSERT_INT32_WITHIN(32 * 256 * 8 / 100, 32 * 256, s.slope_q8[0]);
    /* gain 0: no correction, no estimate */
    sag_fb_begin(&s, &ff, 0);
    run_plant(&s, &ff, 64, 500, 0);
    TEST_ASSERT_EQUAL_UINT32(0u, s.accepted);
    TEST_ASSERT_EQUAL_INT32(0, sag_fb_correction_bam(&s, 2, 11469));
}

static uint8_t silent_knee(uint32_t k, uint8_t j, int32_t *present)
{
    (void)present;
    return k >= 1000u && j == 2u ? SAG_FB_READ_MISSED : SAG_FB_READ_OK;
}
static uint32_t rng = 12345u;
static uint8_t wild_left(uint32_t k, uint8_t j, int32_t *present)
{
    if (k >= 1000u && j >= MODEL_JOINTS) {
        rng = rng * 1103515245u + 12345u;
        *present = (int32_t)rng;   /* any angle at all */
    }
    return SAG_FB_READ_OK;
}
static uint8_t alarm_hip(uint32_t k, uint8_t j, int32_t *present)
{
    (void)present;
    return k == 1500u && j == 0u ? SAG_FB_READ_ALARM : SAG_FB_READ_OK;
}
static uint8_t garbage(uint32_t k, uint8_t j, int32_t *present)
{
    (void)j;
    rng = rng * 1103515245u + 12345u;
    *present += (int32_t)((rng >> 8) % (40u * UNIT_BAM)) - (int32_t)(20u * UNIT_BAM);   /* +-20 units of noise */
    return (k % 7u) == 0u ? SAG_FB_READ_MISSED : SAG_FB_READ_OK;
}

static void test_feedback_falls_back_to_the_feed_forward_on_hostile_reads(void)
{
    const sag_ff_config_t ff = { 1, 32, 32, 100 };
    sag_fb_t s;
    /* the right knee stops replying after 10 s: three missed reads drop it, its leg goes back to s0
     * (correction 0) and stays there; the left leg keeps its estimate */
    sag_fb_begin(&s, &ff, 100);
    run_plant(&s, &ff, 64, 2000, silent_knee);
    TEST_ASSERT_EQUAL_UINT16(1u << 2, s.dropped);
    TEST_ASSERT_EQUAL_INT32(32 * 256, s.slope_q8[0]);
    TEST_ASSERT_EQUAL_INT32(0, sag_fb_correction_bam(&s, 2, 11469));
    TEST_ASSERT_INT32_WITHIN(64 * 256 * 8 / 100, 64 * 256, s.slope_q8[1]);
    /* the left leg's readings turn to random angles: dropped after three wild ones, back to s0 */
    sag_fb_begin(&s, &ff, 100);
    run_plant(&s, &ff, 64, 2000, wild_left);
    TEST_ASSERT_NOT_EQUAL(0, s.dropped & 0x3E0u);
    TEST_ASSERT_EQUAL_INT32(32 * 256, s.slope_q8[1]);
    TEST_ASSERT_INT32_WITHIN(64 * 256 * 8 / 100, 64 * 256, s.slope_q8[0]);
    /* a servo alarm drops the joint at once */
    sag_fb_begin(&s, &ff, 100);
    run_plant(&s, &ff, 64, 2000, alarm_hip);
    TEST_ASSERT_EQUAL_UINT16(1u, s.dropped);
    TEST_ASSERT_EQUAL_INT32(32 * 256, s.slope_q8[0]);
    /* noisy readings (+-20 units) and every 7th read missed (never three in a row for one joint):
     * the estimate stays within its bounds at every tick */
    sag_fb_begin(&s, &ff, 100);
    for (uint32_t r = 0; r < 40u; r++) {
        run_plant(&s, &ff, 64, 50, garbage);
        for (uint8_t l = 0; l < SAG_FB_LEGS; l++) {
            TEST_ASSERT_GREATER_OR_EQUAL_INT32(8 * 256, s.slope_q8[l]);
            TEST_ASSERT_LESS_OR_EQUAL_INT32(128 * 256, s.slope_q8[l]);
        }
    }
    /* out-of-range joints and statuses are ignored */
    TEST_ASSERT_EQUAL_INT(0, sag_fb_read(&s, 10, SAG_FB_READ_OK, 0));
    TEST_ASSERT_EQUAL_INT32(0, sag_fb_correction_bam(&s, 10, 11469));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_torques_equal_the_python_model);
    RUN_TEST(test_offsets_equal_the_python_model);
    RUN_TEST(test_inverse_law_margin_punch_slope_and_limit);
    RUN_TEST(test_feedback_equals_the_python_twin);
    RUN_TEST(test_feedback_converges_to_softer_and_stiffer_servos);
    RUN_TEST(test_feedback_falls_back_to_the_feed_forward_on_hostile_reads);
    return UNITY_END();
}

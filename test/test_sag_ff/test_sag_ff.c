/* lib/sag_ff against the double-precision model (host/marcha/optimize/sag.py) through
 * test/vectors/sag_ff_vectors.h, and the compliance law's inverse on its own. */
#include "sag_ff.h"
#include "../vectors/sag_ff_vectors.h"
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

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_torques_equal_the_python_model);
    RUN_TEST(test_offsets_equal_the_python_model);
    RUN_TEST(test_inverse_law_margin_punch_slope_and_limit);
    return UNITY_END();
}

/* robot_model: the spec's check values (section 1.1 to 1.3) and the cross-check against the
 * double-precision Python model through test/vectors/model_vectors.h (tolerance 0.05 mm). */
#include <stdint.h>
#include <stdio.h>

#include "robot_model.h"
#include "unity.h"
#include "vectors/model_vectors.h"

#define CROSS_TOL_UM 50   /* issue requirement: C within 0.05 mm of the Python model */
#define SPEC_TOL_UM 6     /* spec values are printed to 0.01 mm */
#define UNIT_TOL_Q30 10737 /* 1e-5 on unit vectors: the sine table is within 5e-6 per lookup */

void setUp(void) {}
void tearDown(void) {}

static const uint32_t ZERO_Q[MODEL_JOINTS] = { 0u, 0u, 0u, 0u, 0u };
static const vec3_um_t ORIGIN = { 0, 0, 0 };

static uint32_t bam_mdeg(int64_t mdeg) { return (uint32_t)(int64_t)((mdeg * 4294967296LL) / 360000LL); }

static void assert_vec_within(int32_t tol, int32_t ex, int32_t ey, int32_t ez, vec3_um_t v)
{
    TEST_ASSERT_INT32_WITHIN(tol, ex, v.x);
    TEST_ASSERT_INT32_WITHIN(tol, ey, v.y);
    TEST_ASSERT_INT32_WITHIN(tol, ez, v.z);
}

static void test_zero_pose_sole_points(void)
{
    model_pose_t p;
    model_pose(ZERO_Q, ZERO_Q, &ORIGIN, &p);
    assert_vec_within(SPEC_TOL_UM, -1620, -35360, -222760, p.sole[MODEL_RIGHT]);
    assert_vec_within(SPEC_TOL_UM, -1620, 35360, -222760, p.sole[MODEL_LEFT]);
    /* soles parallel to the floor: normal (0, 0, 1) */
    TEST_ASSERT_INT32_WITHIN(UNIT_TOL_Q30, 0, p.sole_normal_q30[MODEL_RIGHT][0]);
    TEST_ASSERT_INT32_WITHIN(UNIT_TOL_Q30, 0, p.sole_normal_q30[MODEL_RIGHT][1]);
    TEST_ASSERT_INT32_WITHIN(UNIT_TOL_Q30, FX_Q30_ONE, p.sole_normal_q30[MODEL_RIGHT][2]);
}

/* joint j's axis is the z axis of the frame before the row that carries q_j */
static const model_frame_t *axis_frame(const model_frame_t *frames, int joint)
{
    for (int k = 0; k < MODEL_DH_ROWS; ++k) {
        if (MODEL_DH[k].joint == joint) {
            return &frames[k];
        }
    }
    return NULL;
}

static void test_zero_pose_joint_axes(void)
{
    model_frame_t f[MODEL_FRAMES];
    model_leg_frames(MODEL_RIGHT, ZERO_Q, &ORIGIN, f);
    const int32_t one = FX_Q30_ONE;
    /* q1 along x through (0, -16, 0) */
    const model_frame_t *a = axis_frame(f, 1);
    TEST_ASSERT_INT32_WITHIN(UNIT_TOL_Q30, one, a->r[0][2]);
    assert_vec_within(SPEC_TOL_UM, 0, -16000, 0, a->o);
    /* q2 along -y at z = -41.09 */
    a = axis_frame(f, 2);
    TEST_ASSERT_INT32_WITHIN(UNIT_TOL_Q30, -one, a->r[1][2]);
    TEST_ASSERT_INT32_WITHIN(SPEC_TOL_UM, -41090, a->o.z);
    /* q3 along -y at (-16.12, -35.36, -115.37) */
    a = axis_frame(f, 3);
    TEST_ASSERT_INT32_WITHIN(UNIT_TOL_Q30, -one, a->r[1][2]);
    TEST_ASSERT_INT32_WITHIN(SPEC_TOL_UM, -16120, a->o.x);
    TEST_ASSERT_INT32_WITHIN(SPEC_TOL_UM, -115370, a->o.z);
    /* q4 along -y at z = -190.06 */
    a = axis_frame(f, 4);
    TEST_ASSERT_INT32_WITHIN(UNIT_TOL_Q30, -one, a->r[1][2]);
    TEST_ASSERT_INT32_WITHIN(SPEC_TOL_UM, -190060, a->o.z);
    /* q5 along x */
    a = axis_frame(f, 5);
    TEST_ASSERT_INT32_WITHIN(UNIT_TOL_Q30, one, a->r[0][2]);
}

static void test_total_mass_and_zero_pose_com(void)
{
    int32_t sum_dg = 0, sum_w = 0;
    for (int i = 0; i < MODEL_CENTRES; ++i) {
        sum_dg += MODEL_MASS_DG[i];
        sum_w += MODEL_MASS_W_Q30[i];
    }
    TEST_ASSERT_EQUAL_INT32(15137, sum_dg);           /* 1513.7 g */
    TEST_ASSERT_EQUAL_INT32(MODEL_TOTAL_MASS_DG, sum_dg);
    TEST_ASSERT_EQUAL_INT32(FX_Q30_ONE, sum_w);
    model_pose_t p;
    model_pose(ZERO_Q, ZERO_Q, &ORIGIN, &p);
    assert_vec_within(SPEC_TOL_UM, -5310, 0, -50780, p.com);
    TEST_ASSERT_INT32_WITHIN(SPEC_TOL_UM, 44000, p.centre[0].z);      /* torso */
    TEST_ASSERT_INT32_WITHIN(SPEC_TOL_UM, -68900, p.centre[2].z);     /* right thigh */
    TEST_ASSERT_INT32_WITHIN(SPEC_TOL_UM, -68900, p.centre[7].z);     /* left thigh */
    TEST_ASSERT_INT32_WITHIN(SPEC_TOL_UM, -221850, p.centre[5].z);    /* right foot */
    TEST_ASSERT_INT32_WITHIN(SPEC_TOL_UM, -221850, p.centre[10].z);   /* left foot */
}

static void test_com_translates_with_hip(void)
{
    model_pose_t a, b;
    const vec3_um_t hip = { 123456, -7890, 215000 };
    uint32_t q[MODEL_JOINTS] = { bam_mdeg(5000), bam_mdeg(20000), bam_mdeg(-40000), bam_mdeg(20000), 0u };
    model_pose(q, q, &ORIGIN, &a);
    model_pose(q, q, &hip, &b);
    assert_vec_within(1, a.com.x + hip.x, a.com.y + hip.y, a.com.z + hip.z, b.com);
}

static void test_left_of_minus_q_mirrors_right_of_q(void)
{
    /* for any q, left(-q) = mirror_y(right(q)) for the sole and every link centre */
    uint32_t seed = 12345u;
    for (int n = 0; n < 50; ++n) {
        uint32_t qr[MODEL_JOINTS], ql[MODEL_JOINTS];
        for (int j = 0; j < MODEL_JOINTS; ++j) {
            seed = seed * 1664525u + 1013904223u;
            qr[j] = bam_mdeg((int64_t)(seed >> 16) % 120000 - 60000);
            ql[j] = (uint32_t)0u - qr[j];
        }
        model_pose_t p;
        model_pose(qr, ql, &ORIGIN, &p);
        assert_vec_within(2, p.sole[MODEL_RIGHT].x, -p.sole[MODEL_RIGHT].y, p.sole[MODEL_RIGHT].z, p.sole[MODEL_LEFT]);
        for (int k = 0; k < MODEL_LEG_LINKS; ++k) {
            vec3_um_t r = p.centre[1 + k], l = p.centre[1 + MODEL_LEG_LINKS + k];
            assert_vec_within(2, r.x, -r.y, r.z, l);
        }
    }
}

static int32_t max_err = 0;
static void track(int32_t tol, int32_t expected, int32_t actual)
{
    int32_t d = actual > expected ? actual - expected : expected - actual;
    if (d > max_err) {
        max_err = d;
    }
    TEST_ASSERT_INT32_WITHIN(tol, expected, actual);
}

static void track_vec(const int32_t e[3], vec3_um_t a)
{
    track(CROSS_TOL_UM, e[0], a.x);
    track(CROSS_TOL_UM, e[1], a.y);
    track(CROSS_TOL_UM, e[2], a.z);
}

static void test_pose_matches_python_reference(void)
{
    max_err = 0;
    for (unsigned i = 0; i < MODEL_POSE_VECTOR_COUNT; ++i) {
        const model_pose_vector_t *v = &MODEL_POSE_VECTORS[i];
        vec3_um_t hip = { v->hip[0], v->hip[1], v->hip[2] };
        model_pose_t p;
        model_pose(v->q_right, v->q_left, &hip, &p);
        track_vec(v->sole_right, p.sole[MODEL_RIGHT]);
        track_vec(v->sole_left, p.sole[MODEL_LEFT]);
        track_vec(v->com, p.com);
        for (int k = 0; k < MODEL_CENTRES; ++k) {
            track_vec(v->centres[k], p.centre[k]);
        }
    }
    char msg[96];
    snprintf(msg, sizeof msg, "%u poses: max |C - Python| = %ld um (tolerance %d um)",
             (unsigned)MODEL_POSE_VECTOR_COUNT, (long)max_err, CROSS_TOL_UM);
    TEST_MESSAGE(msg);
}

static void test_zmp_matches_python_reference_both_forms(void)
{
    for (unsigned i = 0; i < MODEL_ZMP_VECTOR_COUNT; ++i) {
        const model_zmp_vector_t *v = &MODEL_ZMP_VECTORS[i];
        vec3_um_t com = { v->com[0], v->com[1], v->com[2] };
        vec3_um_t acc = { v->acc[0], v->acc[1], v->acc[2] };
        int32_t z[2];
        TEST_ASSERT_EQUAL_INT(0, model_zmp(&com, &acc, MODEL_ZMP_CORRECTED, z));
        TEST_ASSERT_INT32_WITHIN(CROSS_TOL_UM, v->zmp_corrected[0], z[0]);
        TEST_ASSERT_INT32_WITHIN(CROSS_TOL_UM, v->zmp_corrected[1], z[1]);
        TEST_ASSERT_EQUAL_INT(0, model_zmp(&com, &acc, MODEL_ZMP_SOURCE, z));
        TEST_ASSERT_INT32_WITHIN(CROSS_TOL_UM, v->zmp_source[0], z[0]);
        TEST_ASSERT_INT32_WITHIN(CROSS_TOL_UM, v->zmp_source[1], z[1]);
    }
}

static void test_zmp_sign_with_known_acceleration(void)
{
    /* CoM 200 mm high accelerating forward at 1 m/s^2: the ZMP lies BEHIND the CoM by
     * z*ax/g = 200 * 1000 / 9806.65 = 20.394 mm. The source's printed form puts it in front. */
    vec3_um_t com = { 0, 0, 200000 }, acc = { 1000000, 0, 0 };
    int32_t z[2];
    TEST_ASSERT_EQUAL_INT(0, model_zmp(&com, &acc, MODEL_ZMP_CORRECTED, z));
    TEST_ASSERT_INT32_WITHIN(1, -20394, z[0]);
    TEST_ASSERT_EQUAL_INT32(0, z[1]);
    TEST_ASSERT_EQUAL_INT(0, model_zmp(&com, &acc, MODEL_ZMP_SOURCE, z));
    TEST_ASSERT_INT32_WITHIN(1, 20394, z[0]);
    /* at rest the ZMP is the CoM's floor projection */
    vec3_um_t still = { 0, 0, 0 }, c2 = { 31000, -12000, 180000 };
    TEST_ASSERT_EQUAL_INT(0, model_zmp(&c2, &still, MODEL_ZMP_CORRECTED, z));
    TEST_ASSERT_EQUAL_INT32(31000, z[0]);
    TEST_ASSERT_EQUAL_INT32(-12000, z[1]);
}

static void test_zmp_rejects_free_fall(void)
{
    vec3_um_t com = { 0, 0, 200000 }, acc = { 0, 0, -MODEL_G_UM_S2 };
    int32_t z[2] = { 77, 77 };
    TEST_ASSERT_EQUAL_INT(-1, model_zmp(&com, &acc, MODEL_ZMP_CORRECTED, z));
    TEST_ASSERT_EQUAL_INT32(77, z[0]);
}

/* ---- model_pose's speed tricks (lib/robot_model/src/robot_model.c, docs/performance.md) */

/* pseudo-random joint angles within +-70 deg and a hip near standing height */
static void random_pose(uint32_t *seed, uint32_t qr[MODEL_JOINTS], uint32_t ql[MODEL_JOINTS], vec3_um_t *hip)
{
    for (int j = 0; j < 2 * MODEL_JOINTS; ++j) {
        *seed = *seed * 1664525u + 1013904223u;
        uint32_t a = bam_mdeg((int64_t)(*seed >> 12) % 140000 - 70000);
        if (j < MODEL_JOINTS) {
            qr[j] = a;
        } else {
            ql[j - MODEL_JOINTS] = a;
        }
    }
    *seed = *seed * 1664525u + 1013904223u;
    hip->x = (int32_t)(*seed >> 12) - 500000;
    hip->y = (int32_t)(*seed >> 20) - 2000;
    hip->z = 200000 + (int32_t)(*seed >> 26);
}

/* the planar-run / quarter-turn / unrolled model_pose agrees with the literal row-by-row frames
 * (model_leg_frames: one DH product per row) on soles, normals and every link centre */
static void test_fast_pose_matches_row_by_row_frames(void)
{
    uint32_t seed = 777u;
    for (int n = 0; n < 300; ++n) {
        uint32_t qr[MODEL_JOINTS], ql[MODEL_JOINTS];
        vec3_um_t hip;
        random_pose(&seed, qr, ql, &hip);
        model_pose_t p;
        model_pose(qr, ql, &hip, &p);
        for (int side = 0; side < 2; ++side) {
            model_frame_t f[MODEL_FRAMES];
            model_leg_frames((model_side_t)side, side == 0 ? qr : ql, &hip, f);
            const model_frame_t *sole = &f[MODEL_FRAMES - 1];
            /* each path is within ~4 um of the double model (rounding in different places) */
            assert_vec_within(8, sole->o.x, sole->o.y, sole->o.z, p.sole[side]);
            for (int i = 0; i < 3; ++i) {
                /* both paths carry the table sine's 5e-6 per lookup, on different angles */
                TEST_ASSERT_INT32_WITHIN(2 * UNIT_TOL_Q30, -sole->r[i][0], p.sole_normal_q30[side][i]);
            }
            for (int k = 0; k < MODEL_LEG_LINKS; ++k) {
                const model_frame_t *fr = &f[MODEL_LINKS[k].after_row];
                const int32_t *off = MODEL_LINKS[k].offset_um;
                int32_t oy = side == 0 ? off[1] : -off[1];
                int32_t e[3];
                for (int i = 0; i < 3; ++i) {
                    e[i] = (&fr->o.x)[i] + fx_mul_q30(off[0], fr->r[i][0]) + fx_mul_q30(oy, fr->r[i][1]) +
                           fx_mul_q30(off[2], fr->r[i][2]);
                }
                assert_vec_within(8, e[0], e[1], e[2], p.centre[1 + side * MODEL_LEG_LINKS + k]);
            }
        }
    }
}

static void assert_pose_equal(const model_pose_t *a, const model_pose_t *b)
{
    for (int s = 0; s < 2; ++s) {
        assert_vec_within(0, a->sole[s].x, a->sole[s].y, a->sole[s].z, b->sole[s]);
        for (int i = 0; i < 3; ++i) {
            TEST_ASSERT_EQUAL_INT32(a->sole_normal_q30[s][i], b->sole_normal_q30[s][i]);
        }
    }
    for (int k = 0; k < MODEL_CENTRES; ++k) {
        assert_vec_within(0, a->centre[k].x, a->centre[k].y, a->centre[k].z, b->centre[k]);
    }
    assert_vec_within(0, a->com.x, a->com.y, a->com.z, b->com);
}

/* recomputing only the mutated leg gives exactly the full recomputation */
static void test_pose_leg_update_equals_full_pose(void)
{
    uint32_t seed = 4242u;
    for (int n = 0; n < 100; ++n) {
        uint32_t qr[MODEL_JOINTS], ql[MODEL_JOINTS], q2r[MODEL_JOINTS], q2l[MODEL_JOINTS];
        vec3_um_t hip, hip2;
        random_pose(&seed, qr, ql, &hip);
        random_pose(&seed, q2r, q2l, &hip2);
        model_pose_t inc, full;
        model_pose(qr, ql, &hip, &inc);
        model_side_t side = (n & 1) ? MODEL_LEFT : MODEL_RIGHT;
        model_pose_leg(side, side == MODEL_RIGHT ? q2r : q2l, &hip, &inc);
        if (side == MODEL_RIGHT) {
            model_pose(q2r, ql, &hip, &full);
        } else {
            model_pose(qr, q2l, &hip, &full);
        }
        assert_pose_equal(&full, &inc);
    }
}

/* moving the hip translates every point and the CoM exactly (hip genes as a translation) */
static void test_pose_translate_equals_pose_at_moved_hip(void)
{
    uint32_t seed = 99u;
    for (int n = 0; n < 100; ++n) {
        uint32_t qr[MODEL_JOINTS], ql[MODEL_JOINTS];
        vec3_um_t hip, hip2;
        random_pose(&seed, qr, ql, &hip);
        random_pose(&seed, qr, ql, &hip2);  /* only hip2 is used from this draw */
        random_pose(&seed, qr, ql, &hip);
        model_pose_t moved, direct;
        model_pose(qr, ql, &hip, &moved);
        vec3_um_t d = { hip2.x - hip.x, hip2.y - hip.y, hip2.z - hip.z };
        model_pose_translate(&moved, &d);
        model_pose(qr, ql, &hip2, &direct);
        assert_pose_equal(&direct, &moved);
    }
}

/* model_pose_lean (the IK fitness's pose: weighted centre sum rotated by q1 once, no link
 * centres) agrees with model_pose on soles and CoM within 2 um and on the sole normals within the
 * table sine's error, for arbitrary joint angles (so for IK legs clamped at a limit too) */
static void test_pose_lean_matches_pose(void)
{
    uint32_t seed = 4242u;
    int32_t worst = 0;
    for (int n = 0; n < 2000; ++n) {
        uint32_t qr[MODEL_JOINTS], ql[MODEL_JOINTS];
        vec3_um_t hip;
        random_pose(&seed, qr, ql, &hip);
        if (n % 4 == 1) {   /* every joint at a limit, both legs (right-leg signs mirrored on the left) */
            for (int j = 0; j < MODEL_JOINTS; ++j) {
                qr[j] = ((n >> 2) + j) % 2 == 0 ? MODEL_JOINT_MIN_BAM[j] : MODEL_JOINT_MAX_BAM[j];
                ql[j] = (uint32_t)0u - (((n >> 3) + j) % 2 == 0 ? MODEL_JOINT_MAX_BAM[j] : MODEL_JOINT_MIN_BAM[j]);
            }
        }
        if (n % 4 == 2) {   /* level-sole IK legs: q4 = -(q2 + q3), q5 = -q1 (the lookups skipped) */
            qr[3] = (uint32_t)0u - qr[1] - qr[2];
            qr[4] = (uint32_t)0u - qr[0];
            ql[3] = (uint32_t)0u - ql[1] - ql[2];
            ql[4] = (uint32_t)0u - ql[0];
        }
        model_pose_t p;
        model_pose_lean_t l;
        model_pose(qr, ql, &hip, &p);
        model_pose_lean(qr, ql, &hip, &l);
        assert_vec_within(2, p.com.x, p.com.y, p.com.z, l.com);
        for (int s = 0; s < 2; ++s) {
            assert_vec_within(2, p.sole[s].x, p.sole[s].y, p.sole[s].z, l.sole[s]);
            for (int i = 0; i < 2; ++i) {
                TEST_ASSERT_INT32_WITHIN(2 * UNIT_TOL_Q30, p.sole_normal_q30[s][i], l.sole_normal_xy_q30[s][i]);
            }
        }
        int32_t e = l.com.x - p.com.x;
        e = e < 0 ? -e : e;
        worst = e > worst ? e : worst;
    }
    char msg[64];
    snprintf(msg, sizeof msg, "model_pose_lean vs model_pose: worst CoM x %d um", (int)worst);
    TEST_MESSAGE(msg);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_zero_pose_sole_points);
    RUN_TEST(test_zero_pose_joint_axes);
    RUN_TEST(test_total_mass_and_zero_pose_com);
    RUN_TEST(test_com_translates_with_hip);
    RUN_TEST(test_left_of_minus_q_mirrors_right_of_q);
    RUN_TEST(test_pose_matches_python_reference);
    RUN_TEST(test_zmp_matches_python_reference_both_forms);
    RUN_TEST(test_zmp_sign_with_known_acceleration);
    RUN_TEST(test_zmp_rejects_free_fall);
    RUN_TEST(test_fast_pose_matches_row_by_row_frames);
    RUN_TEST(test_pose_leg_update_equals_full_pose);
    RUN_TEST(test_pose_translate_equals_pose_at_moved_hip);
    RUN_TEST(test_pose_lean_matches_pose);
    return UNITY_END();
}

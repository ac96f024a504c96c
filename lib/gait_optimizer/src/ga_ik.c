/* Closed-form leg IK with a level sole (GA_FLAG_IK) and a CORDIC atan2, fixed point.
 * Geometry constants are generated from the model (ga_ik_constants.h); the double-precision
 * twin is marcha.optimizer.ik_right / ik_legs. */
#include "gait_optimizer.h"
#include "ga_ik_constants.h"

/* CORDIC vectoring in 32-bit arithmetic for GA_CORDIC_ITER steps, then the residual angle
 * atan(y/x) ~ y/x (|y/x| < 2^-13 there, so the error is below 1e-12 rad) by one division. */
#define GA_CORDIC_ITER 14u
#define GA_BAM_PER_RAD 683565276LL      /* 2^32 / (2 pi) */

uint32_t ga_atan2_bam(int64_t y, int64_t x)
{
    if (x == 0 && y == 0) return 0u;
    uint32_t angle = 0u;
    if (x < 0) {      /* rotate by 180 deg into the right half-plane */
        x = -x;
        y = -y;
        angle = 0x80000000u;
    }
    /* scale the larger magnitude into [2^28, 2^29): the iterations' gain (1.65 x sqrt 2) stays
     * below 2^31 */
    uint64_t m = (uint64_t)(x > (y < 0 ? -y : y) ? x : (y < 0 ? -y : y));
    while (m < ((uint64_t)1 << 28)) {
        x *= 2;
        y *= 2;
        m <<= 1;
    }
    while (m >= ((uint64_t)1 << 29)) {
        x /= 2;
        y /= 2;
        m >>= 1;
    }
    int32_t xs32 = (int32_t)x, ys32 = (int32_t)y;
    for (uint32_t i = 0; i < GA_CORDIC_ITER; ++i) {
        int32_t xs = xs32 >> i, ys = ys32 >> i;
        if (ys32 > 0) {
            xs32 += ys;
            ys32 -= xs;
            angle += GA_CORDIC_ATAN_BAM[i];
        } else {
            xs32 -= ys;
            ys32 += xs;
            angle -= GA_CORDIC_ATAN_BAM[i];
        }
    }
    int64_t r = (int64_t)ys32 * GA_BAM_PER_RAD;
    r = r >= 0 ? (r + xs32 / 2) / xs32 : -((-r + xs32 / 2) / xs32);
    return angle + (uint32_t)(int32_t)r;
}

static int32_t clamp_joint(int32_t q, uint32_t j)
{
    int32_t lo = (int32_t)MODEL_JOINT_MIN_BAM[j], hi = (int32_t)MODEL_JOINT_MAX_BAM[j];
    return q < lo ? lo : (q > hi ? hi : q);
}

/* right leg, target = sole point relative to the hip (um) */
static void ik_right(int64_t tx, int64_t ty, int64_t tz, int32_t q[MODEL_JOINTS])
{
    tz += GA_IK_ANKLE_H_UM;                       /* ankle pitch axis above the level sole */
    const int64_t wy = ty - GA_IK_ROLL_Y_UM, wz = tz;
    int64_t r2 = wy * wy + wz * wz - (int64_t)GA_IK_PLANE_DY_UM * GA_IK_PLANE_DY_UM;
    if (r2 < 1) r2 = 1;
    const int64_t h = -(int64_t)fx_isqrt64((uint64_t)r2);
    const uint32_t q1 = ga_atan2_bam(wz, wy) - ga_atan2_bam(h, GA_IK_PLANE_DY_UM);
    const int64_t dx = tx - GA_IK_O2_X_UM, dz = h - GA_IK_O2_Z_UM;
    const int64_t den = GA_IK_2L1L2_UM2;
    int64_t num = dx * dx + dz * dz - GA_IK_L1SQ_PLUS_L2SQ_UM2;
    if (num > GA_IK_NUM_MAX) num = GA_IK_NUM_MAX;   /* knee margin: cos <= cos(10 deg) */
    if (num < -den) num = -den;
    const int64_t c = ((num << 28) / den) << 2;                  /* cos, Q30 */
    const int64_t s = (int64_t)fx_isqrt64((uint64_t)(((int64_t)1 << 60) - c * c));   /* sin >= 0, Q30 */
    /* flexed-knee branch: b = -acos(c) - beta0 */
    const uint32_t b = (uint32_t)0u - ga_atan2_bam(s, c) - GA_IK_BETA0_BAM;
    const int32_t cb = fx_cos_q30(b), sb = fx_sin_q30(b);
    const int64_t vx = GA_IK_V1_X_UM + fx_mul_q30(cb, GA_IK_V2_X_UM) - fx_mul_q30(sb, GA_IK_V2_Z_UM);
    const int64_t vz = GA_IK_V1_Z_UM + fx_mul_q30(sb, GA_IK_V2_X_UM) + fx_mul_q30(cb, GA_IK_V2_Z_UM);
    const uint32_t a = ga_atan2_bam(dz, dx) - ga_atan2_bam(vz, vx);
    q[0] = (int32_t)q1;
    q[1] = (int32_t)a;
    q[2] = (int32_t)b;
    q[3] = (int32_t)((uint32_t)0u - a - b);
    q[4] = (int32_t)((uint32_t)0u - q1);
}

void ga_leg_ik(model_side_t side, const vec3_um_t *hip, const vec3_um_t *foot, uint32_t q_bam[MODEL_JOINTS])
{
    int64_t tx = (int64_t)foot->x - hip->x, ty = (int64_t)foot->y - hip->y, tz = (int64_t)foot->z - hip->z;
    int32_t q[MODEL_JOINTS];
    /* the left leg is the mirror image: IK of the mirrored target, angles negated */
    ik_right(tx, side == MODEL_RIGHT ? ty : -ty, tz, q);
    for (uint32_t j = 0; j < MODEL_JOINTS; ++j) {
        int32_t v = clamp_joint(q[j], j);
        q_bam[j] = side == MODEL_RIGHT ? (uint32_t)v : (uint32_t)0u - (uint32_t)v;
    }
}

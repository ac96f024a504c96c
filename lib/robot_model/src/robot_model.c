#include "robot_model.h"

/* Round-to-nearest (a*b)/2^30 with one 32x32->64 multiply. */
#define MUL_Q30(a, b) fx_mul_q30((a), (b))

/* Post-multiply a frame by one DH row: R <- R Rot_z(theta); o <- o + l R x; R <- R Rot_x(alpha).
 * The twist alpha is 0 or +-90 deg, so Rot_x is a signed swap of two columns (no multiply). */
static void apply_row(model_frame_t *f, int32_t c, int32_t s, int32_t l_um, int8_t twist)
{
    for (int i = 0; i < 3; ++i) {
        int32_t x = f->r[i][0];
        int32_t y = f->r[i][1];
        f->r[i][0] = (int32_t)(((int64_t)c * x + (int64_t)s * y + ((int64_t)1 << 29)) >> 30);
        f->r[i][1] = (int32_t)(((int64_t)c * y - (int64_t)s * x + ((int64_t)1 << 29)) >> 30);
    }
    if (l_um != 0) {
        f->o.x += MUL_Q30(l_um, f->r[0][0]);
        f->o.y += MUL_Q30(l_um, f->r[1][0]);
        f->o.z += MUL_Q30(l_um, f->r[2][0]);
    }
    if (twist != 0) {
        for (int i = 0; i < 3; ++i) {
            int32_t y = f->r[i][1];
            int32_t z = f->r[i][2];
            /* alpha = +90: y' = z, z' = -y;  alpha = -90: y' = -z, z' = y */
            f->r[i][1] = twist > 0 ? z : -z;
            f->r[i][2] = twist > 0 ? -y : y;
        }
    }
}

/* cos/sin of row k's theta for this leg and joint angles. */
static void row_trig(const model_dh_row_t *row, model_side_t side, const uint32_t q[MODEL_JOINTS],
                     int32_t *c, int32_t *s)
{
    if (row->joint == 0u) {
        /* constant row: the cosine is even and the sine odd in the side's sign */
        *c = row->cos_q30;
        *s = side == MODEL_RIGHT ? row->sin_q30 : -row->sin_q30;
        return;
    }
    uint32_t theta = side == MODEL_RIGHT ? row->theta_bam : (uint32_t)0u - row->theta_bam;
    theta += q[row->joint - 1u];
    *c = fx_cos_q30(theta);
    *s = fx_sin_q30(theta);
}

void model_leg_frames(model_side_t side, const uint32_t q_bam[MODEL_JOINTS], const vec3_um_t *hip,
                      model_frame_t frames[MODEL_FRAMES])
{
    model_frame_t f = { { { FX_Q30_ONE, 0, 0 }, { 0, FX_Q30_ONE, 0 }, { 0, 0, FX_Q30_ONE } }, *hip };
    frames[0] = f;
    for (int k = 0; k < MODEL_DH_ROWS; ++k) {
        const model_dh_row_t *row = &MODEL_DH[k];
        int32_t c, s;
        row_trig(row, side, q_bam, &c, &s);
        apply_row(&f, c, s, row->l_um, side == MODEL_RIGHT ? row->twist : (int8_t)-row->twist);
        frames[k + 1] = f;
    }
}

/* p = o + R * offset */
static vec3_um_t frame_point(const model_frame_t *f, const int32_t off_um[3], int32_t y_sign)
{
    int32_t oy = y_sign * off_um[1];
    vec3_um_t p;
    p.x = f->o.x + MUL_Q30(off_um[0], f->r[0][0]) + MUL_Q30(oy, f->r[0][1]) + MUL_Q30(off_um[2], f->r[0][2]);
    p.y = f->o.y + MUL_Q30(off_um[0], f->r[1][0]) + MUL_Q30(oy, f->r[1][1]) + MUL_Q30(off_um[2], f->r[1][2]);
    p.z = f->o.z + MUL_Q30(off_um[0], f->r[2][0]) + MUL_Q30(oy, f->r[2][1]) + MUL_Q30(off_um[2], f->r[2][2]);
    return p;
}

void model_pose(const uint32_t q_right_bam[MODEL_JOINTS], const uint32_t q_left_bam[MODEL_JOINTS],
                const vec3_um_t *hip, model_pose_t *out)
{
    model_frame_t frames[MODEL_FRAMES];
    model_frame_t hip_frame = { { { FX_Q30_ONE, 0, 0 }, { 0, FX_Q30_ONE, 0 }, { 0, 0, FX_Q30_ONE } }, *hip };
    out->centre[0] = frame_point(&hip_frame, MODEL_TORSO_OFFSET_UM, 1);
    for (int side = 0; side < 2; ++side) {
        model_leg_frames((model_side_t)side, side == MODEL_RIGHT ? q_right_bam : q_left_bam, hip, frames);
        const model_frame_t *sole = &frames[MODEL_FRAMES - 1];
        out->sole[side] = sole->o;
        for (int i = 0; i < 3; ++i) {
            out->sole_normal_q30[side][i] = -sole->r[i][0];
        }
        for (int k = 0; k < MODEL_LEG_LINKS; ++k) {
            out->centre[1 + side * MODEL_LEG_LINKS + k] =
                frame_point(&frames[MODEL_LINKS[k].after_row], MODEL_LINKS[k].offset_um,
                            side == MODEL_RIGHT ? 1 : -1);
        }
    }
    /* CoM = sum of Q30 mass fractions times centres; the fractions sum to exactly 2^30 */
    int64_t sx = 0, sy = 0, sz = 0;
    for (int i = 0; i < MODEL_CENTRES; ++i) {
        sx += (int64_t)MODEL_MASS_W_Q30[i] * out->centre[i].x;
        sy += (int64_t)MODEL_MASS_W_Q30[i] * out->centre[i].y;
        sz += (int64_t)MODEL_MASS_W_Q30[i] * out->centre[i].z;
    }
    const int64_t half = (int64_t)1 << 29;
    out->com.x = (int32_t)((sx + half) >> 30);
    out->com.y = (int32_t)((sy + half) >> 30);
    out->com.z = (int32_t)((sz + half) >> 30);
}

/* num / den in Q30, den > 0, rounded to nearest (64-bit division: once per instant) */
static int32_t ratio_q30(int32_t num, int32_t den)
{
    int64_t n = (int64_t)num * FX_Q30_ONE;
    int64_t q = (n >= 0 ? n + den / 2 : n - den / 2) / den;
    return (int32_t)q;
}

int model_zmp_coeffs(const vec3_um_t *acc_um_s2, model_zmp_form_t form, model_zmp_coeffs_t *out)
{
    if (form == MODEL_ZMP_SOURCE) {
        /* x + (z*ax - x*az)/g = x*(1 - az/g) + z*(ax/g) */
        int32_t kz = FX_Q30_ONE - ratio_q30(acc_um_s2->z, MODEL_G_UM_S2);
        out->kxx_q30 = kz;
        out->kyy_q30 = kz;
        out->kxz_q30 = ratio_q30(acc_um_s2->x, MODEL_G_UM_S2);
        out->kyz_q30 = ratio_q30(acc_um_s2->y, MODEL_G_UM_S2);
        return 0;
    }
    int32_t den = acc_um_s2->z + MODEL_G_UM_S2;
    if (den <= 0) {
        return -1;
    }
    /* x - z*ax/(az + g) */
    out->kxx_q30 = FX_Q30_ONE;
    out->kyy_q30 = FX_Q30_ONE;
    out->kxz_q30 = -ratio_q30(acc_um_s2->x, den);
    out->kyz_q30 = -ratio_q30(acc_um_s2->y, den);
    return 0;
}

void model_zmp_apply(const model_zmp_coeffs_t *k, const vec3_um_t *com, int32_t zmp_um[2])
{
    const int64_t half = (int64_t)1 << 29;
    zmp_um[0] = (int32_t)(((int64_t)com->x * k->kxx_q30 + (int64_t)com->z * k->kxz_q30 + half) >> 30);
    zmp_um[1] = (int32_t)(((int64_t)com->y * k->kyy_q30 + (int64_t)com->z * k->kyz_q30 + half) >> 30);
}

int model_zmp(const vec3_um_t *com, const vec3_um_t *acc_um_s2, model_zmp_form_t form, int32_t zmp_um[2])
{
    model_zmp_coeffs_t k;
    if (model_zmp_coeffs(acc_um_s2, form, &k) != 0) {
        return -1;
    }
    model_zmp_apply(&k, com, zmp_um);
    return 0;
}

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

/* ---- model_pose: the same chain, folded (measured with `make bench-m4`, docs/performance.md).
 *
 * A run of DH rows with zero twist turns about one fixed axis (the z axis of the frame where the
 * run starts), so model_pose keeps the chain as a base frame B plus an angle phi and a planar
 * offset (u, v): frame = (B.R Rot_z(phi), B.o + B.R (u, v, 0)). Angles add exactly in bam32, each
 * row costs one sin/cos lookup and two multiply-accumulates, and the 3x3 rotation is formed only
 * where a twist ends a run (the leg has three: rows 1, 3 and 8; rows 4..8 are the knee plane).
 * model_leg_frames above stays the literal row-by-row reference that the tests compare with. */
typedef struct {
    model_frame_t base;     /* B */
    uint32_t phi_bam;       /* angle turned about B's z axis since B */
    int32_t c_q30, s_q30;   /* cos, sin of phi */
    int64_t u, v;           /* offset in B's xy-plane, um * 2^30 (rounded once, where used) */
} chain_t;

static int32_t round_q30(int64_t x) { return (int32_t)((x + ((int64_t)1 << 29)) >> 30); }

/* The row loop below is unrolled and specialised per side at compile time (always_inline plus
 * GCC unroll): every row's joint, length, twist and link is then a constant, so zero lengths,
 * untwisted rows and the identity start cost nothing (measured: see docs/performance.md). */
#define CHAIN_INLINE static inline __attribute__((always_inline))

/* End the planar run: B <- B Rot_z(phi) Trans(u, v) Rot_x(twist). From the identity (the hip
 * frame: first run of every leg) the new rotation is Rot_z(phi) itself: no multiply. */
CHAIN_INLINE void chain_rebase(chain_t *ch, int8_t twist, int base_is_identity)
{
    const int32_t c = ch->c_q30, s = ch->s_q30;
    const int32_t u = round_q30(ch->u), v = round_q30(ch->v);
    model_frame_t *b = &ch->base;
    for (int i = 0; i < 3; ++i) {
        int32_t x, y, z;
        if (base_is_identity) {
            x = i == 0 ? c : i == 1 ? s : 0;
            y = i == 0 ? -s : i == 1 ? c : 0;
            z = i == 2 ? FX_Q30_ONE : 0;
        } else {
            int32_t a = b->r[i][0], bb = b->r[i][1];
            x = round_q30((int64_t)c * a + (int64_t)s * bb);
            y = round_q30((int64_t)c * bb - (int64_t)s * a);
            z = b->r[i][2];
        }
        if (base_is_identity) {
            (&b->o.x)[i] += i == 0 ? u : i == 1 ? v : 0;
        } else {
            (&b->o.x)[i] += round_q30((int64_t)b->r[i][0] * u + (int64_t)b->r[i][1] * v);
        }
        /* alpha = +90: y' = z, z' = -y;  alpha = -90: y' = -z, z' = y;  0: unchanged */
        b->r[i][0] = x;
        b->r[i][1] = twist == 0 ? y : twist > 0 ? z : -z;
        b->r[i][2] = twist == 0 ? z : twist > 0 ? -y : y;
    }
    ch->phi_bam = 0u;
    ch->c_q30 = FX_Q30_ONE;
    ch->s_q30 = 0;
    ch->u = ch->v = 0;
}

/* World position of a point given in the current frame (after the last row processed). */
CHAIN_INLINE vec3_um_t chain_point(const chain_t *ch, int32_t ox, int32_t oy, int32_t oz)
{
    const int32_t c = ch->c_q30, s = ch->s_q30;
    const int32_t pu = round_q30(ch->u + (int64_t)c * ox - (int64_t)s * oy);
    const int32_t pv = round_q30(ch->v + (int64_t)s * ox + (int64_t)c * oy);
    const model_frame_t *b = &ch->base;
    vec3_um_t p;
    p.x = b->o.x + round_q30((int64_t)b->r[0][0] * pu + (int64_t)b->r[0][1] * pv + (int64_t)b->r[0][2] * oz);
    p.y = b->o.y + round_q30((int64_t)b->r[1][0] * pu + (int64_t)b->r[1][1] * pv + (int64_t)b->r[1][2] * oz);
    p.z = b->o.z + round_q30((int64_t)b->r[2][0] * pu + (int64_t)b->r[2][1] * pv + (int64_t)b->r[2][2] * oz);
    return p;
}

/* One leg's sole point, sole normal and link centres into out (the CoM is not touched). */
CHAIN_INLINE void pose_leg_impl(model_side_t side, const uint32_t q[MODEL_JOINTS], const vec3_um_t *hip,
                                model_pose_t *out)
{
    chain_t ch = { { { { FX_Q30_ONE, 0, 0 }, { 0, FX_Q30_ONE, 0 }, { 0, 0, FX_Q30_ONE } }, *hip },
                   0u, FX_Q30_ONE, 0, 0, 0 };
    const int32_t y_sign = side == MODEL_RIGHT ? 1 : -1;
    int identity = 1;
    vec3_um_t *centre = &out->centre[1 + (int)side * MODEL_LEG_LINKS];
#pragma GCC unroll 16
    for (int k = 0; k < MODEL_DH_ROWS; ++k) {
        const model_dh_row_t *row = &MODEL_DH[k];
        uint32_t theta = side == MODEL_RIGHT ? row->theta_bam : (uint32_t)0u - row->theta_bam;
        if (row->joint != 0u) {
            theta += q[row->joint - 1u];
        }
        ch.phi_bam += theta;
        if (row->joint == 0u && (row->theta_bam & (FX_BAM_90 - 1u)) == 0u) {
            /* a constant quarter-turn row (the leg has three): rotate (cos, sin) by 90 deg
             * steps, exact and without a table lookup */
            for (uint32_t t = theta; t != 0u; t -= FX_BAM_90) {
                int32_t c = ch.c_q30;
                ch.c_q30 = -ch.s_q30;
                ch.s_q30 = c;
            }
        } else if (row->joint == 0u) {
            /* another constant row (the leg has one, -33.8 deg): rotate (cos, sin) by the row's
             * generated cos/sin, four multiplies instead of two table interpolations */
            const int32_t cr = row->cos_q30, sr = y_sign * row->sin_q30;
            const int32_t c = ch.c_q30, s = ch.s_q30;
            ch.c_q30 = round_q30((int64_t)c * cr - (int64_t)s * sr);
            ch.s_q30 = round_q30((int64_t)s * cr + (int64_t)c * sr);
        } else {
            fx_sincos_q30(ch.phi_bam, &ch.s_q30, &ch.c_q30);
        }
        ch.u += (int64_t)row->l_um * ch.c_q30;
        ch.v += (int64_t)row->l_um * ch.s_q30;
        if (row->twist != 0) {
            chain_rebase(&ch, (int8_t)(y_sign * row->twist), identity);
            identity = 0;
        }
        /* link centres are fixed offsets in the frame after their row */
#pragma GCC unroll 16
        for (int j = 0; j < MODEL_LEG_LINKS; ++j) {
            if (MODEL_LINKS[j].after_row == k + 1) {
                const int32_t *off = MODEL_LINKS[j].offset_um;
                centre[j] = chain_point(&ch, off[0], y_sign * off[1], off[2]);
            }
        }
    }
    out->sole[side] = chain_point(&ch, 0, 0, 0);
    /* sole normal = -x axis of the last frame = -(c B.x + s B.y) */
    for (int i = 0; i < 3; ++i) {
        out->sole_normal_q30[side][i] =
            -round_q30((int64_t)ch.c_q30 * ch.base.r[i][0] + (int64_t)ch.s_q30 * ch.base.r[i][1]);
    }
}

static void pose_leg(model_side_t side, const uint32_t q[MODEL_JOINTS], const vec3_um_t *hip,
                     model_pose_t *out)
{
    if (side == MODEL_RIGHT) {
        pose_leg_impl(MODEL_RIGHT, q, hip, out);
    } else {
        pose_leg_impl(MODEL_LEFT, q, hip, out);
    }
}

/* CoM = sum of Q30 mass fractions times centres; the fractions sum to exactly 2^30 */
static void pose_com(model_pose_t *out)
{
    int64_t sx = 0, sy = 0, sz = 0;
    for (int i = 0; i < MODEL_CENTRES; ++i) {
        sx += (int64_t)MODEL_MASS_W_Q30[i] * out->centre[i].x;
        sy += (int64_t)MODEL_MASS_W_Q30[i] * out->centre[i].y;
        sz += (int64_t)MODEL_MASS_W_Q30[i] * out->centre[i].z;
    }
    out->com.x = round_q30(sx);
    out->com.y = round_q30(sy);
    out->com.z = round_q30(sz);
}

void model_pose(const uint32_t q_right_bam[MODEL_JOINTS], const uint32_t q_left_bam[MODEL_JOINTS],
                const vec3_um_t *hip, model_pose_t *out)
{
    out->centre[0].x = hip->x + MODEL_TORSO_OFFSET_UM[0];
    out->centre[0].y = hip->y + MODEL_TORSO_OFFSET_UM[1];
    out->centre[0].z = hip->z + MODEL_TORSO_OFFSET_UM[2];
    pose_leg(MODEL_RIGHT, q_right_bam, hip, out);
    pose_leg(MODEL_LEFT, q_left_bam, hip, out);
    pose_com(out);
}

void model_pose_leg(model_side_t side, const uint32_t q_bam[MODEL_JOINTS], const vec3_um_t *hip,
                    model_pose_t *pose)
{
    pose_leg(side, q_bam, hip, pose);
    pose_com(pose);
}

static inline void add_um(vec3_um_t *p, int32_t dx, int32_t dy, int32_t dz)
{
    p->x += dx;
    p->y += dy;
    p->z += dz;
}

void model_pose_translate(model_pose_t *pose, const vec3_um_t *delta_um)
{
    /* every position is the hip plus hip-independent rounded terms, and the mass fractions sum
     * to exactly 2^30, so moving the hip moves every point and the CoM by exactly delta */
    const int32_t dx = delta_um->x, dy = delta_um->y, dz = delta_um->z;
    add_um(&pose->sole[0], dx, dy, dz);
    add_um(&pose->sole[1], dx, dy, dz);
    add_um(&pose->com, dx, dy, dz);
    for (int i = 0; i < MODEL_CENTRES; ++i) {
        add_um(&pose->centre[i], dx, dy, dz);
    }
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

/* ---- model_pose_lean: sole points, sole normals and CoM without the link centres (issue 8).
 *
 * Rows 1 and 3 are constant quarter-turns with a twist, so the frame after row 3 is the hip
 * plus a rotation by q1 alone: for a point with coordinates L in that frame (right leg),
 *   world - hip = (L.y, -16 mm - (c1 P - s1 R), -(s1 P + c1 R)),  P = 19.36 mm + L.z, R = 41.09 mm + L.x
 * (the hip-roll centre after row 2 has the same form with P = 19.36 mm + off.x, R = off.y,
 * X = off.z). This map is affine, so the leg's mass-weighted centre sum is accumulated in those
 * (X, P, R) coordinates and rotated by q1 once (4 multiplies instead of 9 per centre), and the
 * knee-plane rows 4..8 and row 9 are planar rotations with generated constants. The left leg is
 * the y-mirror image of the right leg at negated angles (as in ga_leg_ik). Rounding differs from
 * model_pose by a few um (tested within 2 um on the CoM and soles); model_pose stays the
 * reference. Measured with `make bench-m4` (docs/performance.md). */
#define LEAN_INLINE static inline __attribute__((always_inline))

LEAN_INLINE int32_t lean_rnd(int64_t x) { return (int32_t)((x + ((int64_t)1 << 29)) >> 30); }
LEAN_INLINE int32_t lean_floor(int64_t x) { return (int32_t)(x >> 30); }

/* one leg in right-leg form (angles already mirrored for the left leg): sole and normal relative
 * to the hip (right-leg form, the caller mirrors y), and the weighted centre sums, Q30 um */
LEAN_INLINE void lean_leg(const uint32_t qs[MODEL_JOINTS], int mirror, const int32_t *w, const vec3_um_t *hip,
                          vec3_um_t *sole, int32_t normal[2], int64_t sum[3])
{
    const model_link_t *lk = MODEL_LINKS;
    int32_t s1, c1, s, c, s6, c6, s8, c8, s5, c5;
    uint32_t q[MODEL_JOINTS];
    for (int j = 0; j < MODEL_JOINTS; ++j) {
        q[j] = mirror ? (uint32_t)0u - qs[j] : qs[j];   /* the left leg at negated angles */
    }
    fx_sincos_q30(q[0], &s1, &c1);
    /* hip-roll centre (after row 2) */
    /* the knee-plane centres' (lx, ly) below are floored, not rounded (2 instructions less
     * each); their mean floor loss of 1/2 um, times each weight, is added back here */
    const int64_t half = ((int64_t)w[1] + w[2] + w[3] + w[4]) >> 1;
    int64_t sx = (int64_t)w[0] * lk[0].offset_um[2] + half;
    int64_t sp = (int64_t)w[0] * (MODEL_DH[1].l_um + lk[0].offset_um[0]);
    int64_t sr_ = (int64_t)w[0] * lk[0].offset_um[1] + half;
    /* knee plane (rows 4..8) in the frame after row 3: offset (u, v), um * 2^30 */
    fx_sincos_q30(q[1], &s, &c);                                   /* row 4: q2 */
    int64_t u = (int64_t)MODEL_DH[3].l_um * c, v = (int64_t)MODEL_DH[3].l_um * s;
    {   /* thigh centre after row 4 */
        const int32_t *o = lk[1].offset_um;
        const int32_t lx = lean_floor(u + (int64_t)c * o[0] - (int64_t)s * o[1]);
        const int32_t ly = lean_floor(v + (int64_t)s * o[0] + (int64_t)c * o[1]);
        sx += (int64_t)w[1] * ly;
        sp += (int64_t)w[1] * (MODEL_DH[1].l_um + o[2]);
        sr_ += (int64_t)w[1] * (MODEL_DH[2].l_um + lx);
    }
    u += (int64_t)MODEL_DH[4].l_um * s;                            /* row 5: -90 deg: (s, -c) */
    v -= (int64_t)MODEL_DH[4].l_um * c;
    fx_sincos_q30(q[1] + MODEL_DH[4].theta_bam + q[2] + MODEL_DH[5].theta_bam, &s6, &c6);   /* row 6 */
    u += (int64_t)MODEL_DH[5].l_um * c6;
    v += (int64_t)MODEL_DH[5].l_um * s6;
    /* row 7: the constant -33.8 deg by its generated cos/sin */
    const int32_t c7 = lean_rnd((int64_t)c6 * MODEL_DH[6].cos_q30 - (int64_t)s6 * MODEL_DH[6].sin_q30);
    const int32_t s7 = lean_rnd((int64_t)s6 * MODEL_DH[6].cos_q30 + (int64_t)c6 * MODEL_DH[6].sin_q30);
    u += (int64_t)MODEL_DH[6].l_um * c7;
    v += (int64_t)MODEL_DH[6].l_um * s7;
    {   /* shank centre after row 7 */
        const int32_t *o = lk[2].offset_um;
        const int32_t lx = lean_floor(u + (int64_t)c7 * o[0] - (int64_t)s7 * o[1]);
        const int32_t ly = lean_floor(v + (int64_t)s7 * o[0] + (int64_t)c7 * o[1]);
        sx += (int64_t)w[2] * ly;
        sp += (int64_t)w[2] * (MODEL_DH[1].l_um + o[2]);
        sr_ += (int64_t)w[2] * (MODEL_DH[2].l_um + lx);
    }
    /* row 8: q4, no length, twist -90: a point (a, b, cz) of frame 8 is (u + c8 a - s8 cz,
     * v + s8 a + c8 cz, -b) in the knee plane */
    const uint32_t phi8 = q[1] + MODEL_DH[4].theta_bam + q[2] + MODEL_DH[5].theta_bam + MODEL_DH[6].theta_bam + q[3];
    if (phi8 == 0u) {   /* a level-sole IK leg off its limits (q4 = -(q2 + q3)): no lookup */
        s8 = 0;
        c8 = FX_Q30_ONE;
    } else {
        fx_sincos_q30(phi8, &s8, &c8);
    }
    {   /* ankle centre after row 8 */
        const int32_t *o = lk[3].offset_um;
        const int32_t lx = lean_floor(u + (int64_t)c8 * o[0] - (int64_t)s8 * o[2]);
        const int32_t ly = lean_floor(v + (int64_t)s8 * o[0] + (int64_t)c8 * o[2]);
        sx += (int64_t)w[3] * ly;
        sp += (int64_t)w[3] * (MODEL_DH[1].l_um - o[1]);
        sr_ += (int64_t)w[3] * (MODEL_DH[2].l_um + lx);
    }
    /* row 9: q5, length 32.7 mm: a point (a, b, cz) of frame 9 is (c5 (l + a) - s5 b,
     * s5 (l + a) + c5 b, cz) in frame 8 */
    if (q[4] == (uint32_t)0u - q[0]) {   /* q5 = -q1 (level-sole IK leg off its limits): no lookup */
        s5 = -s1;
        c5 = c1;
    } else {
        fx_sincos_q30(q[4], &s5, &c5);
    }
    {   /* foot centre after row 9 */
        const int32_t *o = lk[4].offset_um;
        const int32_t l9 = MODEL_DH[8].l_um + o[0];
        const int32_t a = lean_rnd((int64_t)c5 * l9 - (int64_t)s5 * o[1]);
        const int32_t b = lean_rnd((int64_t)s5 * l9 + (int64_t)c5 * o[1]);
        const int32_t lx = lean_floor(u + (int64_t)c8 * a - (int64_t)s8 * o[2]);
        const int32_t ly = lean_floor(v + (int64_t)s8 * a + (int64_t)c8 * o[2]);
        sx += (int64_t)w[4] * ly;
        sp += (int64_t)w[4] * (MODEL_DH[1].l_um - b);
        sr_ += (int64_t)w[4] * (MODEL_DH[2].l_um + lx);
    }
    /* sole point = frame 9 origin */
    const int32_t a9 = lean_rnd((int64_t)c5 * MODEL_DH[8].l_um), b9 = lean_rnd((int64_t)s5 * MODEL_DH[8].l_um);
    const int32_t pp = MODEL_DH[1].l_um - b9;
    const int32_t pr = MODEL_DH[2].l_um + lean_rnd(u + (int64_t)c8 * a9);
    const int32_t dy = -MODEL_DH[0].l_um - lean_rnd((int64_t)c1 * pp - (int64_t)s1 * pr);
    sole->x = hip->x + lean_rnd(v + (int64_t)s8 * a9);
    sole->y = mirror ? hip->y - dy : hip->y + dy;                  /* the left leg: y-mirror */
    sole->z = hip->z - lean_rnd((int64_t)s1 * pp + (int64_t)c1 * pr);
    /* sole normal = -x axis of frame 9 = -(c8 c5, s8 c5, -s5) in the knee plane; its world x, y
     * (the z part, not needed for the tilt, would be c1 c8 c5 - s1 s5) */
    normal[0] = -lean_rnd((int64_t)s8 * c5);
    const int32_t ny = -lean_rnd((int64_t)c1 * s5 + (int64_t)s1 * lean_rnd((int64_t)c8 * c5));
    normal[1] = mirror ? -ny : ny;
    /* rotate the weighted (P, R) sums by q1 at 2^-8 um resolution (|sum| < 2^48: 2^25 after;
     * truncated, not rounded: the bias is below 2^-8 um) */
    const int32_t p8 = (int32_t)(sp >> 22), r8 = (int32_t)(sr_ >> 22);
    const int64_t wleg = (int64_t)w[0] + w[1] + w[2] + w[3] + w[4];
    sum[0] = sx;
    sum[1] = -wleg * MODEL_DH[0].l_um - (((int64_t)c1 * p8 - (int64_t)s1 * r8) >> 8);
    sum[2] = -(((int64_t)s1 * p8 + (int64_t)c1 * r8) >> 8);
}

void model_pose_lean(const uint32_t q_right_bam[MODEL_JOINTS], const uint32_t q_left_bam[MODEL_JOINTS],
                     const vec3_um_t *hip, model_pose_lean_t *out)
{
    int64_t sr[3], sl[3];
    lean_leg(q_right_bam, 0, &MODEL_MASS_W_Q30[1], hip, &out->sole[MODEL_RIGHT],
             out->sole_normal_xy_q30[MODEL_RIGHT], sr);
    lean_leg(q_left_bam, 1, &MODEL_MASS_W_Q30[1 + MODEL_LEG_LINKS], hip, &out->sole[MODEL_LEFT],
             out->sole_normal_xy_q30[MODEL_LEFT], sl);
    /* CoM = hip + (torso weight x torso offset + both legs' sums) / 2^30: the fractions sum to 2^30 */
    const int64_t w0 = MODEL_MASS_W_Q30[0];
    out->com.x = hip->x + lean_rnd(w0 * MODEL_TORSO_OFFSET_UM[0] + sr[0] + sl[0]);
    out->com.y = hip->y + lean_rnd(w0 * MODEL_TORSO_OFFSET_UM[1] + sr[1] - sl[1]);
    out->com.z = hip->z + lean_rnd(w0 * MODEL_TORSO_OFFSET_UM[2] + sr[2] + sl[2]);
}

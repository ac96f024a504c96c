/* The fitness of spec section 3 on the fixed-point robot model. */
#include "gait_optimizer.h"

static int32_t sat32(int64_t v)
{
    return v > INT32_MAX ? INT32_MAX : (v < 0 ? 0 : (int32_t)v);
}

/* Square root for the fitness's penalty norms: the exact floor below 2^32 (a distance < 65.5 mm in
 * um); above, x is shifted right by the smallest even k that fits 32 bits and the 32-bit root is
 * scaled back by 2^(k/2), which keeps clamped-leg foot errors off the 64-bit root (issue 8: IK
 * fitness 3,161 -> 2,893 incl. clamped legs, docs/performance.md). Bound: 0 <= floor(sqrt(x)) - result < 2^(k/2) <=
 * sqrt(x) / 2^15 (under 2 um below 131 mm, under 16 um below 1 m; test_penalty_sqrt_bound). */
uint32_t ga_penalty_sqrt(uint64_t x)
{
    const uint32_t hi = (uint32_t)(x >> 32);
    if (hi == 0u) {
        return fx_isqrt32((uint32_t)x);
    }
    /* k = 32 - s, s = clz(hi) rounded down to even (0..30): x >> k = hi << s | lo >> (32 - s), the
     * low word's shift split in two so that none reaches 32 (no 64-bit shift: issue 14) */
    const uint32_t s = (uint32_t)__builtin_clz(hi) & ~1u;
    const uint32_t top = (hi << s) | (((uint32_t)x >> 1) >> (31u - s));
    return fx_isqrt32(top) << (16u - (s >> 1));
}

uint32_t ga_penalty_norm3(int32_t x, int32_t y, int32_t z)
{
    return ga_penalty_sqrt((uint64_t)((int64_t)x * x) + (uint64_t)((int64_t)y * y) + (uint64_t)((int64_t)z * z));
}

uint32_t ga_penalty_norm2(int32_t x, int32_t y)
{
    return ga_penalty_sqrt((uint64_t)((int64_t)x * x) + (uint64_t)((int64_t)y * y));
}

void ga_leg_angles(const int32_t genes4[4], uint8_t flags, uint32_t q_bam[MODEL_JOINTS])
{
    for (int j = 0; j < 4; ++j) {
        q_bam[j] = (uint32_t)genes4[j];
    }
    /* q5: 0 as in the source, or -q1 so that hip roll does not roll the sole (also in IK mode,
     * whose joint genes are the IK's q1..q4) */
    q_bam[4] = (flags & (GA_FLAG_FLAT_ANKLE | GA_FLAG_IK)) != 0u ? (uint32_t)0u - (uint32_t)genes4[0] : 0u;
}

/* one joint of the joint-rate limit: within lim of the previous instant's (signed difference:
 * both within a half turn of each other) */
static inline void limit_joint(uint32_t *q, int32_t prev, int32_t lim)
{
    const int32_t d = (int32_t)(*q - (uint32_t)prev);
    if (d > lim) *q = (uint32_t)prev + (uint32_t)lim;
    else if (d < -lim) *q = (uint32_t)prev - (uint32_t)lim;
}

void ga_ik_legs_limited(const ga_instant_ref_t *ref, const ga_params_t *p, const vec3_um_t *hip,
                        uint32_t qr[MODEL_JOINTS], uint32_t ql[MODEL_JOINTS])
{
    ga_leg_ik(MODEL_RIGHT, hip, &ref->foot_um[MODEL_RIGHT], qr);
    ga_leg_ik(MODEL_LEFT, hip, &ref->foot_um[MODEL_LEFT], ql);
    if (p->max_step_bam == 0u || !ref->has_prev_q) return;
    const int32_t lim = (int32_t)p->max_step_bam;   /* <= 2^29: no overflow below */
    const int32_t *prev = ref->prev_q_bam;
    /* the 8 joints unrolled: the loop's own counting cost 16 of the default-configuration
     * fitness's instructions (issue 16: 3,018 -> <= 3,000, docs/performance.md) */
    limit_joint(&qr[0], prev[0], lim);
    limit_joint(&qr[1], prev[1], lim);
    limit_joint(&qr[2], prev[2], lim);
    limit_joint(&qr[3], prev[3], lim);
    limit_joint(&ql[0], prev[4], lim);
    limit_joint(&ql[1], prev[5], lim);
    limit_joint(&ql[2], prev[6], lim);
    limit_joint(&ql[3], prev[7], lim);
    qr[4] = (uint32_t)0u - qr[0];   /* the ankle roll follows the (clamped) hip roll */
    ql[4] = (uint32_t)0u - ql[0];
}

/* GA_FLAG_COM: |d| + w_acc |d - 2 d1 + d2|, d = CoM_xy - target (um). The differences wrap modulo
 * 2^32 (as limit_joint's): CoM, targets and deviations are within metres, far inside it. */
static inline uint32_t com_term(const ga_instant_ref_t *ref, const ga_params_t *p, const vec3_um_t *com, int32_t dev[2])
{
    dev[0] = (int32_t)((uint32_t)com->x - (uint32_t)ref->com_target_um[0]);
    dev[1] = (int32_t)((uint32_t)com->y - (uint32_t)ref->com_target_um[1]);
    uint64_t e = ga_penalty_norm2(dev[0], dev[1]);
    if (p->w_acc_q16 != 0u) {
        const int32_t (*pd)[2] = ref->prev_dev_um;
        const int32_t ax = (int32_t)((uint32_t)dev[0] - 2u * (uint32_t)pd[0][0] + (uint32_t)pd[1][0]);
        const int32_t ay = (int32_t)((uint32_t)dev[1] - 2u * (uint32_t)pd[0][1] + (uint32_t)pd[1][1]);
        e += ((uint64_t)p->w_acc_q16 * ga_penalty_norm2(ax, ay)) >> 16;   /* < 2^58 */
    }
    return e > UINT32_MAX ? UINT32_MAX : (uint32_t)e;
}

/* The fitness with the mode of its first term a compile-time constant (com: GA_FLAG_COM): ga_fitness
 * tests the flag once and tail-calls the CoM body, so the default body is the one it was before the
 * CoM mode (tested inline, the mode cost the default configuration's worst 15 M4 instructions) */
static inline __attribute__((always_inline)) int32_t fitness_body(const ga_instant_ref_t *ref, const ga_params_t *p,
                                                                  const int32_t genes[GA_GENES], ga_terms_t *terms,
                                                                  const int com)
{
    uint32_t qr[MODEL_JOINTS], ql[MODEL_JOINTS];
    const vec3_um_t hip = { genes[GA_GENE_HIP_X], genes[GA_GENE_HIP_Y], genes[GA_GENE_HIP_Z] };
    /* the terms need only the soles, their normals and the CoM */
    const vec3_um_t *sole, *com_pos;
    const int32_t *normal[2];   /* each sole normal's x, y */
    model_pose_t full;
    model_pose_lean_t lean;
    if ((p->flags & GA_FLAG_IK) != 0u) {
        ga_ik_legs_limited(ref, p, &hip, qr, ql);   /* with the joint-rate limit, when set */
        /* IK mode: the pose without link centres (issue 8, IK fitness 3,771 -> 2,880 M4
         * instructions, docs/performance.md; within 2 um of model_pose,
         * test_ik_fitness_pose_lean_matches_model_pose) */
        model_pose_lean(qr, ql, &hip, &lean);
        sole = lean.sole;
        normal[0] = lean.sole_normal_xy_q30[0];
        normal[1] = lean.sole_normal_xy_q30[1];
        com_pos = &lean.com;
    } else {
        ga_leg_angles(&genes[0], p->flags, qr);
        ga_leg_angles(&genes[4], p->flags, ql);
        model_pose(qr, ql, &hip, &full);
        sole = full.sole;
        normal[0] = full.sole_normal_q30[0];
        normal[1] = full.sole_normal_q30[1];
        com_pos = &full.com;
    }
    int32_t zmp[2];
    model_zmp_apply(&ref->zmp_k, com_pos, zmp);

    uint32_t zerr;
    int32_t dev[2];
    if (!com) {
        zerr = ga_penalty_norm2(ref->zmp_ref_um[0] - zmp[0], ref->zmp_ref_um[1] - zmp[1]);
    } else {
        zerr = com_term(ref, p, com_pos, dev);
    }
    uint32_t d[2], tilt[2];
    for (int s = 0; s < 2; ++s) {
        d[s] = ga_penalty_norm3(sole[s].x - ref->foot_um[s].x, sole[s].y - ref->foot_um[s].y,
                        sole[s].z - ref->foot_um[s].z);
        /* |horizontal part| of the unit sole normal = sin(tilt from level), Q30 */
        tilt[s] = ga_penalty_norm2(normal[s][0], normal[s][1]);   /* Q30 error < tilt / 2^15 */
    }
    int64_t f = (int64_t)zerr + (int64_t)(((uint64_t)p->w_foot_q16 * ((uint64_t)d[0] + d[1])) >> 17) +
                (int64_t)(((uint64_t)p->w_tilt_um * ((uint64_t)tilt[0] + tilt[1])) >> 31);
    if (p->w_smooth_q16 != 0u && ref->has_prev) {   /* the weight first: 0 by default */
        int64_t dx = (int64_t)hip.x - ref->prev_hip_um.x, dy = (int64_t)hip.y - ref->prev_hip_um.y;
        int64_t dz = (int64_t)hip.z - ref->prev_hip_um.z;
        uint64_t d2_mum = (uint64_t)(dx * dx + dy * dy + dz * dz) / 1000u;   /* um^2 / 1000 = um per mm */
        f += (int64_t)(((uint64_t)p->w_smooth_q16 * d2_mum) >> 16);
    }
    if (terms != 0) {
        terms->zmp_um[0] = zmp[0];
        terms->zmp_um[1] = zmp[1];
        terms->zmp_err_um = sat32((int64_t)zerr);
        for (int s = 0; s < 2; ++s) {
            terms->foot_err_um[s] = sat32((int64_t)d[s]);
            terms->tilt_q30[s] = (int32_t)tilt[s];
        }
        if (com) {
            terms->com_dev_um[0] = dev[0];
            terms->com_dev_um[1] = dev[1];
        }
    }
    return sat32(f);
}

static __attribute__((noinline)) int32_t fitness_com(const ga_instant_ref_t *ref, const ga_params_t *p,
                                                     const int32_t genes[GA_GENES], ga_terms_t *terms)
{
    return fitness_body(ref, p, genes, terms, 1);
}

int32_t ga_fitness(const ga_instant_ref_t *ref, const ga_params_t *p, const int32_t genes[GA_GENES],
                   ga_terms_t *terms)
{
    if ((p->flags & GA_FLAG_COM) != 0u) return fitness_com(ref, p, genes, terms);   /* a tail call */
    return fitness_body(ref, p, genes, terms, 0);
}

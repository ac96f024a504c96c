/* The [ga] group of data/params.toml (gait_ga_params_t, lib/gait_params) as the GA's ga_params_t:
 * the one integer mapping, shared with marcha.optimize.ga.ga_fixed (checked by vectors). */
#include "gait_optimizer.h"
#include "gait_params.h"

static int32_t div_round_pos(int64_t a, int64_t b)   /* a >= 0, b > 0 */
{
    return (int32_t)((a + b / 2) / b);
}

void ga_params_from_gait(const gait_ga_params_t *u, ga_params_t *o)
{
    o->pop = (uint8_t)u->pop;
    o->gens = (uint8_t)u->gens;
    o->pc_q16 = (uint32_t)u->pc_q16;
    o->pm_q16 = (uint32_t)u->pm_q16;
    o->lambda_q16 = (uint32_t)u->lambda_q16;
    o->conv_q16 = (uint32_t)u->conv_q16;
    o->nonuniform_b = (uint8_t)u->nonuniform_b;
    o->flags = (uint8_t)((u->elitism ? GA_FLAG_ELITISM : 0u) | (u->warm_start ? GA_FLAG_WARM_START : 0u) |
                         (u->nonuniform ? GA_FLAG_NONUNIFORM : 0u) | (u->flat_ankle ? GA_FLAG_FLAT_ANKLE : 0u) |
                         (u->ik ? GA_FLAG_IK : 0u) | (u->predict ? GA_FLAG_PREDICT : 0u) |
                         (u->fitness == 1u ? GA_FLAG_COM : 0u));
    o->w_foot_q16 = (uint32_t)u->w_q16;
    /* um of fitness per deg -> per unit sin(tilt): x 180/pi */
    o->w_tilt_um = (uint32_t)div_round_pos((int64_t)u->w_tilt_um_per_deg * 5729578, 100000);
    o->gate_um = u->threshold_um;
    /* band = depth (Q16) x unit: joints mdeg -> bam32 (x 2^32 / 360000), hip um */
    const int32_t bj = div_round_pos((int64_t)u->depth_q16 * u->band_joint_mdeg * 65536, 360000);
    const int32_t bh = div_round_pos((int64_t)u->depth_q16 * u->band_hip_um, 65536);
    const int32_t bz = div_round_pos((int64_t)u->depth_q16 * u->band_hip_z_um, 65536);
    for (uint32_t g = 0; g < GA_JOINT_GENES; ++g) o->band[g] = bj;
    o->band[GA_GENE_HIP_X] = bh;
    o->band[GA_GENE_HIP_Y] = bh;
    o->band[GA_GENE_HIP_Z] = bz;
    o->w_smooth_q16 = (uint32_t)u->w_smooth_q16;
    o->track_um = u->track_um;
    /* joint-rate limit mdeg -> bam32 (x 2^32 / 360000) */
    o->max_step_bam = (uint32_t)div_round_pos((int64_t)u->max_step_mdeg << 32, 360000);
    /* the CoM-tracking fitness's weight (Q16 as the params file's c_scale); [ga] correct is the
     * caller's (the hip reference it corrects), not the GA's */
    o->w_acc_q16 = (uint32_t)u->w_acc_q16;
}

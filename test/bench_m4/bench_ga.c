/* Benchmark cases of the GA (lib/gait_optimizer): its fitness, one instant, the replanning of one
 * step and the Fourier smoothing, on the optimizer's cross-check references
 * (test/vectors/optimizer_vectors.h), worst case: every instant optimized (gate off), no early
 * stop (conv 0), pop 12, 12 generations. */
#include "bench.h"

#include "gait_optimizer.h"
#include "vectors/optimizer_vectors.h"

/* the budget's step (issue 8: 50 instants, pop 12, 12 generations); the default gait's step has
 * 80 (docs/performance.md) */
#define BENCH_STEP_INSTANTS 50u
#define BENCH_SMOOTH_TRAJ GA_JOINT_GENES   /* the 8 optimized joint trajectories */

static ga_instant_ref_t refs[OPT_MODEL_N];
static ga_result_t step_results[BENCH_STEP_INSTANTS];
static ga_workspace_t ws;
static ga_params_t worst;     /* the source's joint-gene GA (OPT_MODEL[0], "faithful") */
static ga_params_t worst_ik;  /* the same in analytic-IK mode (GA_FLAG_IK: hip genes searched, legs by IK) */
static ga_params_t fit_ik;    /* OPT_FIT_CASE's parameters in IK mode */
static int32_t smooth_out[OPT_SMOOTH_N];

void bench_ga_setup(void)
{
    for (int i = 0; i < OPT_MODEL_N; ++i) {
        const opt_ref_vector_t *v = &OPT_MODEL_REF[i];
        ga_instant_ref_t *r = &refs[i];
        for (int s = 0; s < 2; ++s) {
            for (int j = 0; j < 4; ++j) {
                r->q_bam[s][j] = v->q_bam[s][j];
            }
            r->foot_um[s].x = v->foot[s][0];
            r->foot_um[s].y = v->foot[s][1];
            r->foot_um[s].z = v->foot[s][2];
        }
        r->hip_um.x = v->hip[0];
        r->hip_um.y = v->hip[1];
        r->hip_um.z = v->hip[2];
        vec3_um_t acc = { v->acc[0], v->acc[1], v->acc[2] };
        (void)model_zmp_coeffs(&acc, MODEL_ZMP_CORRECTED, &r->zmp_k);
        r->zmp_ref_um[0] = v->zmp_ref[0];
        r->zmp_ref_um[1] = v->zmp_ref[1];
    }
    worst = OPT_MODEL[0].p;
    worst.pop = 12u;
    worst.gens = 12u;
    worst.conv_q16 = 0u;   /* no early stop */
    worst.gate_um = -1;    /* every instant unstable: optimize all */
    worst_ik = worst;
    worst_ik.flags |= GA_FLAG_IK;
    fit_ik = OPT_MODEL[OPT_FIT_CASE].p;
    fit_ik.flags |= GA_FLAG_IK;
}

/* inputs 0..5: the optimizer's fitness vectors (genes near reference 3); 6..17: the same genes
 * against each of the 12 references, far from most of them, so every distance takes the 64-bit
 * square-root path (the data-dependent worst case) */
uint32_t bench_ga_fitness_count(void) { return OPT_FIT_N + OPT_MODEL_N; }

static void ga_fitness_case(uint32_t idx, const ga_params_t *p)
{
    ga_terms_t t;
    const ga_instant_ref_t *ref = idx < OPT_FIT_N ? &refs[OPT_FIT_REF] : &refs[(idx - OPT_FIT_N) % OPT_MODEL_N];
    int32_t f = ga_fitness(ref, p, OPT_FIT[idx % OPT_FIT_N].genes, &t);
    bench_out_n = 0u;
    bench_out[bench_out_n++] = f;
    bench_out[bench_out_n++] = t.zmp_um[0];
    bench_out[bench_out_n++] = t.zmp_um[1];
    bench_out[bench_out_n++] = t.foot_err_um[0];
    bench_out[bench_out_n++] = t.foot_err_um[1];
    bench_out[bench_out_n++] = t.tilt_q30[0];
    bench_out[bench_out_n++] = t.tilt_q30[1];
}

void bench_ga_fitness(uint32_t idx) { ga_fitness_case(idx, &OPT_MODEL[OPT_FIT_CASE].p); }
void bench_ga_fitness_ik(uint32_t idx) { ga_fitness_case(idx, &fit_ik); }

/* Clamped-leg IK inputs: the same genes and references with the hip moved so that the IK drives
 * the legs onto a joint limit (hip y +70 mm, z -110 mm; z -30 mm instead leaves the legs level, out
 * of reach, so it is not used): the lookups that a
 * level leg skips are taken and the foot errors exceed 65.5 mm (the data-dependent worst case of
 * the IK fitness). bench_ga_clamped_legs (a separate, uncounted call) gives how many of the two
 * legs the IK clamped; the benchmark requires >= 1 on every clamped input. */
static const int32_t CLAMP_HIP_DY_UM = 70000;
static const int32_t CLAMP_HIP_DZ_UM = -110000;

static int leg_clamped(const uint32_t q[MODEL_JOINTS])
{
    /* off its limits the IK returns a level sole: q2 + q3 + q4 = 0 and q5 = -q1 (bam32) */
    return (uint32_t)(q[1] + q[2] + q[3]) != 0u || q[4] != (uint32_t)0u - q[0];
}

static void bench_clamped_genes(uint32_t idx, int32_t genes[GA_GENES], const ga_instant_ref_t **ref)
{
    for (uint32_t k = 0; k < GA_GENES; ++k) {
        genes[k] = OPT_FIT[idx % OPT_FIT_N].genes[k];
    }
    genes[GA_GENE_HIP_Y] += CLAMP_HIP_DY_UM;
    genes[GA_GENE_HIP_Z] += CLAMP_HIP_DZ_UM;
    *ref = idx < OPT_FIT_N ? &refs[OPT_FIT_REF] : &refs[(idx - OPT_FIT_N) % OPT_MODEL_N];
}

void bench_ga_fitness_ik_clamped(uint32_t idx)
{
    int32_t genes[GA_GENES];
    const ga_instant_ref_t *ref;
    bench_clamped_genes(idx, genes, &ref);
    ga_terms_t t;
    int32_t f = ga_fitness(ref, &fit_ik, genes, &t);
    bench_out_n = 0u;
    bench_out[bench_out_n++] = f;
    bench_out[bench_out_n++] = t.zmp_um[0];
    bench_out[bench_out_n++] = t.zmp_um[1];
    bench_out[bench_out_n++] = t.foot_err_um[0];
    bench_out[bench_out_n++] = t.foot_err_um[1];
    bench_out[bench_out_n++] = t.tilt_q30[0];
    bench_out[bench_out_n++] = t.tilt_q30[1];
}

void bench_ga_clamped_legs(uint32_t idx)
{
    int32_t genes[GA_GENES];
    const ga_instant_ref_t *ref;
    bench_clamped_genes(idx, genes, &ref);
    const vec3_um_t hip = { genes[GA_GENE_HIP_X], genes[GA_GENE_HIP_Y], genes[GA_GENE_HIP_Z] };
    uint32_t q[MODEL_JOINTS];
    int32_t n_clamped = 0;
    for (int s = 0; s < 2; ++s) {
        ga_leg_ik((model_side_t)s, &hip, &ref->foot_um[s], q);
        n_clamped += leg_clamped(q);
    }
    bench_out_n = 0u;
    bench_out[bench_out_n++] = n_clamped;
}

static void out_result(const ga_result_t *r)
{
    for (uint32_t k = 0; k < GA_GENES && bench_out_n < BENCH_OUT_MAX; ++k) {
        bench_out[bench_out_n++] = r->genes[k];
    }
    if (bench_out_n + 3u <= BENCH_OUT_MAX) {
        bench_out[bench_out_n++] = r->fitness_um;
        bench_out[bench_out_n++] = (int32_t)r->evals;
        bench_out[bench_out_n++] = (int32_t)r->gens_run;
    }
}

static void ga_instant_case(uint32_t idx, const ga_params_t *p)
{
    ga_result_t r;
    int rc = ga_run_instant(&refs[idx % OPT_MODEL_N], p, 1234u + idx, 0, &ws, &r);
    bench_out_n = 0u;
    bench_out[bench_out_n++] = rc;
    out_result(&r);
}

void bench_ga_instant(uint32_t idx) { ga_instant_case(idx, &worst); }
void bench_ga_instant_ik(uint32_t idx) { ga_instant_case(idx, &worst_ik); }

static void replan_case(uint32_t idx, const ga_params_t *p)
{
    /* ga_replan's loop over the cross-check references taken cyclically (no copy of a step's
     * references: the harness's RAM holds the firmware too) */
    int rc = ga_params_check(p) != 0 ? -1 : (int)BENCH_STEP_INSTANTS;
    for (uint32_t i = 0; rc > 0 && i < BENCH_STEP_INSTANTS; ++i) {
        ga_instant_ref_t r = refs[i % OPT_MODEL_N];
        int32_t pred[GA_GENES];
        const int32_t *warm = ga_link_previous(p, i > 0u ? step_results[i - 1u].genes : 0,
                                               i > 1u ? step_results[i - 2u].genes : 0, &r, pred);
        if (ga_run_instant(&r, p, ga_instant_seed(4242u + idx, i), warm, &ws, &step_results[i]) != 0) rc = -1;
    }
    bench_out_n = 0u;
    bench_out[bench_out_n++] = rc;
    int32_t evals = 0;
    for (uint32_t i = 0; i < BENCH_STEP_INSTANTS; ++i) {
        evals += step_results[i].evals;
        if (bench_out_n < BENCH_OUT_MAX) {
            bench_out[bench_out_n++] = step_results[i].fitness_um;
        }
    }
    bench_out[bench_out_n++] = evals;
    out_result(&step_results[BENCH_STEP_INSTANTS - 1u]);
}

void bench_replan_step(uint32_t idx) { replan_case(idx, &worst); }
void bench_replan_step_ik(uint32_t idx) { replan_case(idx, &worst_ik); }

void bench_fourier(uint32_t idx)
{
    (void)idx;
    int rc = 0;
    int64_t sum = 0;
    for (uint32_t j = 0; j < BENCH_SMOOTH_TRAJ; ++j) {
        rc |= ga_smooth_fourier(OPT_SMOOTH_ROUGH, OPT_SMOOTH_N, OPT_SMOOTH_H, smooth_out);
        sum += smooth_out[j * 7u % OPT_SMOOTH_N];
    }
    bench_out_n = 0u;
    bench_out[bench_out_n++] = rc;
    bench_out[bench_out_n++] = (int32_t)sum;
    for (uint32_t i = 0; i < OPT_SMOOTH_N && bench_out_n < BENCH_OUT_MAX; i += 9u) {
        bench_out[bench_out_n++] = smooth_out[i];
    }
}

/* atan2 as the IK needs it (um-scale and Q30-scale arguments): the GA's CORDIC and fixmath's
 * table version, on the same inputs, to show what the IK mode would gain */
static const int64_t ATAN2_IN[8][2] = {
    { -190000, -35360 }, { 162000, 41090 }, { 1003741824, -201326592 }, { -88000, 120000 },
    { 5, -3 }, { -1073741824, 1 }, { 123456789012LL, -98765432109LL }, { 20000, 150000 },
};

void bench_atan2_ga(uint32_t idx)
{
    bench_out_n = 0u;
    bench_out[bench_out_n++] = (int32_t)ga_atan2_bam(ATAN2_IN[idx % 8u][0], ATAN2_IN[idx % 8u][1]);
}

void bench_atan2_fx(uint32_t idx)
{
    bench_out_n = 0u;
    bench_out[bench_out_n++] = (int32_t)fx_atan2_bam(ATAN2_IN[idx % 8u][0], ATAN2_IN[idx % 8u][1]);
}

/* The IK fitness in the firmware's default configuration (GAIT_GA_PARAMS_DEFAULT_INIT through
 * ga_params_from_gait: analytic IK, joint-rate limit max_step on, continuity term on) with a
 * previous instant present (has_prev_q, has_prev), as every instant after a window's first runs.
 * 3 x 18 inputs, the genes and references of the fitness inputs: kind 0 the level-leg hips, kind 1
 * the clamped-leg hips (as bench_ga_fitness_ik_clamped), kind 2 the level-leg hips with a previous
 * pose equal to the IK's own (the limit does not bind). In kinds 0 and 1 the previous joints are the
 * IK's joints moved by 3/2 max_step, alternately up and down, so the limit binds on every joint and
 * the soles tilt (q2 + q3 + q4 != 0: the pose's two lookups are taken). bench_ga_default_legs (a
 * separate, uncounted call) gives how many legs are clamped at a joint limit and how many soles tilt. */
static ga_params_t fit_default;
static int fit_default_ready;

uint32_t bench_ga_default_count(void) { return 3u * (OPT_FIT_N + OPT_MODEL_N); }

static void default_input(uint32_t idx, int32_t genes[GA_GENES], ga_instant_ref_t *r)
{
    if (!fit_default_ready) {
        const gait_ga_params_t u = GAIT_GA_PARAMS_DEFAULT_INIT;
        ga_params_from_gait(&u, &fit_default);
        fit_default_ready = 1;
    }
    const uint32_t n = OPT_FIT_N + OPT_MODEL_N, kind = idx / n, i = idx % n;
    const ga_instant_ref_t *ref;
    if (kind == 1u) {
        bench_clamped_genes(i, genes, &ref);
    } else {
        for (uint32_t k = 0; k < GA_GENES; ++k) genes[k] = OPT_FIT[i % OPT_FIT_N].genes[k];
        ref = i < OPT_FIT_N ? &refs[OPT_FIT_REF] : &refs[(i - OPT_FIT_N) % OPT_MODEL_N];
    }
    *r = *ref;
    const vec3_um_t hip = { genes[GA_GENE_HIP_X], genes[GA_GENE_HIP_Y], genes[GA_GENE_HIP_Z] };
    uint32_t q[2][MODEL_JOINTS];
    ga_leg_ik(MODEL_RIGHT, &hip, &r->foot_um[MODEL_RIGHT], q[MODEL_RIGHT]);
    ga_leg_ik(MODEL_LEFT, &hip, &r->foot_um[MODEL_LEFT], q[MODEL_LEFT]);
    const int32_t off = kind == 2u ? 0 : (int32_t)(fit_default.max_step_bam + fit_default.max_step_bam / 2u);
    for (uint32_t s = 0; s < 2u; ++s) {
        for (uint32_t j = 0; j < 4u; ++j) {
            const int32_t sign = ((s * 4u + j + i) & 1u) ? 1 : -1;
            r->prev_q_bam[s * 4u + j] = (int32_t)q[s][j] + sign * off;
        }
    }
    r->has_prev_q = 1u;
    r->has_prev = 1u;
    r->prev_hip_um.x = hip.x - 4000;
    r->prev_hip_um.y = hip.y + 3000;
    r->prev_hip_um.z = hip.z;
}

static int32_t default_genes[GA_GENES];
static ga_instant_ref_t default_ref;

void bench_ga_default_setup(uint32_t idx) { default_input(idx, default_genes, &default_ref); }

void bench_ga_fitness_default(uint32_t idx)
{
    (void)idx;
    ga_terms_t t;
    int32_t f = ga_fitness(&default_ref, &fit_default, default_genes, &t);
    bench_out_n = 0u;
    bench_out[bench_out_n++] = f;
    bench_out[bench_out_n++] = t.zmp_um[0];
    bench_out[bench_out_n++] = t.zmp_um[1];
    bench_out[bench_out_n++] = t.foot_err_um[0];
    bench_out[bench_out_n++] = t.foot_err_um[1];
    bench_out[bench_out_n++] = t.tilt_q30[0];
    bench_out[bench_out_n++] = t.tilt_q30[1];
}

void bench_ga_default_legs(uint32_t idx)
{
    int32_t genes[GA_GENES];
    ga_instant_ref_t r;
    default_input(idx, genes, &r);
    const vec3_um_t hip = { genes[GA_GENE_HIP_X], genes[GA_GENE_HIP_Y], genes[GA_GENE_HIP_Z] };
    uint32_t q[2][MODEL_JOINTS];
    int32_t n_clamped = 0, n_tilted = 0;
    for (int s = 0; s < 2; ++s) {
        ga_leg_ik((model_side_t)s, &hip, &r.foot_um[s], q[s]);
        n_clamped += leg_clamped(q[s]);
    }
    ga_ik_legs_limited(&r, &fit_default, &hip, q[MODEL_RIGHT], q[MODEL_LEFT]);
    for (int s = 0; s < 2; ++s) n_tilted += (uint32_t)(q[s][1] + q[s][2] + q[s][3]) != 0u;
    bench_out_n = 0u;
    bench_out[bench_out_n++] = n_clamped;
    bench_out[bench_out_n++] = n_tilted;
    bench_out[bench_out_n++] = (fit_default.flags & GA_FLAG_IK) != 0u;
    bench_out[bench_out_n++] = (int32_t)fit_default.max_step_bam;
}

/* The CoM-tracking fitness ([ga] fitness = 1 with w_acc 5 on the default configuration: GA_FLAG_COM,
 * the second-difference term on) on the default configuration's inputs: each instant's target the
 * CoM of the IK pose at its reference hip (ga_com_target, as the firmware's planner), the previous
 * deviations 1 mm and -0.5 mm off (x, y). */
static ga_params_t fit_com;
static ga_instant_ref_t com_ref;
static int32_t com_genes[GA_GENES];

void bench_ga_com_setup(uint32_t idx)
{
    default_input(idx, com_genes, &com_ref);
    fit_com = fit_default;
    fit_com.flags |= GA_FLAG_COM;
    fit_com.w_acc_q16 = 5u << 16;
    ga_com_target(&com_ref.hip_um, com_ref.foot_um, com_ref.com_target_um);
    const int32_t d1[2] = { 1000, -500 }, d2[2] = { 500, 0 };
    ga_link_com(d1, d2, &com_ref);
}

void bench_ga_fitness_com(uint32_t idx)
{
    (void)idx;
    ga_terms_t t;
    int32_t f = ga_fitness(&com_ref, &fit_com, com_genes, &t);
    bench_out_n = 0u;
    bench_out[bench_out_n++] = f;
    bench_out[bench_out_n++] = t.zmp_err_um;
    bench_out[bench_out_n++] = t.com_dev_um[0];
    bench_out[bench_out_n++] = t.com_dev_um[1];
    bench_out[bench_out_n++] = t.foot_err_um[0];
    bench_out[bench_out_n++] = t.foot_err_um[1];
    bench_out[bench_out_n++] = t.tilt_q30[0];
    bench_out[bench_out_n++] = t.tilt_q30[1];
}

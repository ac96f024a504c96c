/* gait_optimizer: PRNG and GA decisions bit for bit against the Python twin (synthetic fitness),
 * the model-fitness GA against the twin per instant (bounded), the GA's invariants, the gate,
 * determinism, and the truncated-Fourier smoothing. Vectors: test/vectors/optimizer_vectors.h. */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "gait_optimizer.h"
#include "unity.h"
#include "vectors/optimizer_vectors.h"

/* C fitness vs the double model on the same genes: model_pose is within ~2 um of model.py */
#define FIT_TOL_UM 30
/* final per-instant ZMP error, C GA vs Python GA: spec'd agreement 0.1 mm */
#define ZMP_AGREE_UM 100
/* smoothing: the sine table's interpolation error (5e-6 of 30 deg) summed over 10 harmonics */
#define SMOOTH_PURE_TOL_BAM 12000    /* ~0.001 deg */
#define SMOOTH_FIT_TOL_BAM 24000     /* ~0.002 deg */

static ga_workspace_t ws;

void setUp(void) {}
void tearDown(void) {}

static void test_prng_sequences_match_python(void)
{
    for (int s = 0; s < OPT_PRNG_SEEDS; ++s) {
        uint32_t st = ga_rng_seed(OPT_PRNG_SEED[s]);
        for (int i = 0; i < OPT_PRNG_N; ++i) TEST_ASSERT_EQUAL_UINT32(OPT_PRNG_SEQ[s][i], ga_rng_next(&st));
    }
}

static void test_prng_range_matches_python(void)
{
    for (int c = 0; c < OPT_RANGE_CASES; ++c) {
        uint32_t st = ga_rng_seed(OPT_RANGE[c].seed);
        for (int i = 0; i < OPT_RANGE_N; ++i) {
            int32_t v = ga_rng_range(&st, (int32_t)OPT_RANGE[c].lo, (int32_t)OPT_RANGE[c].hi);
            TEST_ASSERT_EQUAL_INT64(OPT_RANGE[c].v[i], (int64_t)v);
        }
    }
}

static int32_t syn_fitness(const void *ctx, const int32_t g[GA_GENES], ga_terms_t *t)
{
    (void)ctx;
    int32_t f = 0;
    for (uint32_t k = 0; k < GA_GENES; ++k) {
        int64_t d = (int64_t)g[k] - OPT_SYN_TARGET[k];
        f += (int32_t)((d < 0 ? -d : d) >> OPT_SYN_SHIFT[k]);
    }
    if (t != 0) {
        memset(t, 0, sizeof(*t));
        t->zmp_err_um = f;
    }
    return f;
}

static void syn_ranges(const ga_params_t *p, int32_t lo[GA_GENES], int32_t hi[GA_GENES])
{
    for (uint32_t k = 0; k < GA_GENES; ++k) {
        lo[k] = OPT_SYN_START[k] - p->band[k];
        hi[k] = OPT_SYN_START[k] + p->band[k];
    }
}

static void test_ga_decisions_match_python_bit_for_bit(void)
{
    for (int c = 0; c < OPT_SYN_N; ++c) {
        const opt_syn_vector_t *v = &OPT_SYN[c];
        int32_t lo[GA_GENES], hi[GA_GENES];
        syn_ranges(&v->p, lo, hi);
        ga_result_t r;
        TEST_ASSERT_EQUAL_INT(0, ga_run_custom(syn_fitness, 0, &v->p, v->seed, lo, hi, OPT_SYN_START,
                                               v->warm, &ws, &r));
        char msg[64];
        snprintf(msg, sizeof msg, "case %d (%s, seed %u)", c, v->name, (unsigned)v->seed);
        TEST_ASSERT_EQUAL_INT32_MESSAGE(v->fitness, r.fitness_um, msg);
        TEST_ASSERT_EQUAL_INT32_MESSAGE(v->ref_fitness, r.ref_fitness_um, msg);
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(v->evals, r.evals, msg);
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(v->gens_run, r.gens_run, msg);
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(v->skipped, r.skipped, msg);
        for (uint32_t k = 0; k < GA_GENES; ++k) TEST_ASSERT_EQUAL_INT32_MESSAGE(v->genes[k], r.genes[k], msg);
    }
}

static uint32_t counted_calls;
static int32_t counted_fitness(const void *ctx, const int32_t g[GA_GENES], ga_terms_t *t)
{
    counted_calls++;
    return syn_fitness(ctx, g, t);
}

/* a child equal to a parent keeps its fitness: with every range a single point all children
 * equal their parents (crossover on, mutation off), so after the start pose and the initial
 * population the GA evaluates nothing more (before the rule: pop - 1 per further generation) */
static void test_children_equal_to_a_parent_are_not_re_evaluated(void)
{
    ga_params_t p = OPT_SYN[0].p;
    p.pc_q16 = 65535u;
    p.pm_q16 = 0u;
    p.conv_q16 = 0u;
    p.gate_um = -1;
    const int32_t *lo = OPT_SYN_START, *hi = OPT_SYN_START;
    ga_result_t r;
    counted_calls = 0u;
    TEST_ASSERT_EQUAL_INT(0, ga_run_custom(counted_fitness, 0, &p, 7u, lo, hi, OPT_SYN_START, 0, &ws, &r));
    TEST_ASSERT_EQUAL_UINT32(p.gens, r.gens_run);
    TEST_ASSERT_EQUAL_UINT32(1u + p.pop, r.evals);
    TEST_ASSERT_EQUAL_UINT32(r.evals, counted_calls);
    /* and with a real range the children are evaluated (one call per counted evaluation) */
    int32_t lo2[GA_GENES], hi2[GA_GENES];
    syn_ranges(&p, lo2, hi2);
    counted_calls = 0u;
    TEST_ASSERT_EQUAL_INT(0, ga_run_custom(counted_fitness, 0, &p, 7u, lo2, hi2, OPT_SYN_START, 0, &ws, &r));
    TEST_ASSERT_GREATER_THAN_UINT32(1u + p.pop, r.evals);
    TEST_ASSERT_EQUAL_UINT32(r.evals, counted_calls);
}

static void make_ref(const opt_ref_vector_t *v, ga_instant_ref_t *r)
{
    memcpy(r->q_bam, v->q_bam, sizeof r->q_bam);
    r->hip_um = (vec3_um_t){ v->hip[0], v->hip[1], v->hip[2] };
    const vec3_um_t acc = { v->acc[0], v->acc[1], v->acc[2] };
    TEST_ASSERT_EQUAL_INT(0, model_zmp_coeffs(&acc, MODEL_ZMP_CORRECTED, &r->zmp_k));
    for (int s = 0; s < 2; ++s) r->foot_um[s] = (vec3_um_t){ v->foot[s][0], v->foot[s][1], v->foot[s][2] };
    r->zmp_ref_um[0] = v->zmp_ref[0];
    r->zmp_ref_um[1] = v->zmp_ref[1];
    r->com_target_um[0] = v->com_target[0];   /* read only with GA_FLAG_COM */
    r->com_target_um[1] = v->com_target[1];
}

static ga_instant_ref_t refs[OPT_MODEL_N];
static ga_result_t res[OPT_MODEL_N];

static void load_refs(void)
{
    for (int i = 0; i < OPT_MODEL_N; ++i) make_ref(&OPT_MODEL_REF[i], &refs[i]);
}

static void test_gene_ranges_match_python(void)
{
    load_refs();
    for (int c = 0; c < OPT_MODEL_CASES; ++c) {
        for (int i = 0; i < OPT_MODEL_N; ++i) {
            int32_t lo[GA_GENES], hi[GA_GENES];
            ga_gene_ranges(&refs[i], &OPT_MODEL[c].p, lo, hi);
            for (uint32_t k = 0; k < GA_GENES; ++k) {
                TEST_ASSERT_EQUAL_INT32(OPT_MODEL[c].lo[i][k], lo[k]);
                TEST_ASSERT_EQUAL_INT32(OPT_MODEL[c].hi[i][k], hi[k]);
            }
        }
    }
}

static void test_fitness_terms_match_python(void)
{
    load_refs();
    const ga_params_t *p = &OPT_MODEL[OPT_FIT_CASE].p;
    for (int i = 0; i < OPT_FIT_N; ++i) {
        ga_terms_t t;
        int32_t f = ga_fitness(&refs[OPT_FIT_REF], p, OPT_FIT[i].genes, &t);
        TEST_ASSERT_INT32_WITHIN(FIT_TOL_UM, OPT_FIT[i].fitness, f);
        TEST_ASSERT_INT32_WITHIN(FIT_TOL_UM, OPT_FIT[i].zmp[0], t.zmp_um[0]);
        TEST_ASSERT_INT32_WITHIN(FIT_TOL_UM, OPT_FIT[i].zmp[1], t.zmp_um[1]);
        for (int s = 0; s < 2; ++s) {
            TEST_ASSERT_INT32_WITHIN(FIT_TOL_UM, OPT_FIT[i].foot_err[s], t.foot_err_um[s]);
            TEST_ASSERT_INT32_WITHIN(20000, OPT_FIT[i].tilt_q30[s], t.tilt_q30[s]);   /* 2e-5 */
        }
    }
}

/* Same params and seed, and per instant the same inputs: instant i is linked (ga_link_previous:
 * warm start, prediction, the rate limit's previous joints) to Python's results of instants i-1
 * and i-2, as ga_replan links to its own, so that a difference cannot be carried on along the
 * chain (the constant-velocity prediction carries a 10 um decision difference on linearly, 10 um
 * more per instant). Final per-instant ZMP errors within 0.1 mm where both GAs made the same
 * decisions; a 1-2 um fitness difference can flip a tournament, after which the runs are two
 * different samples of the same search. The bound: all instants agree in gate decision and
 * within ZMP_AGREE_UM on at least 3/4 of the instants, and the mean |difference| < 0.5 mm. */
static void test_model_ga_matches_python_per_instant(void)
{
    load_refs();
    for (int c = 0; c < OPT_MODEL_CASES; ++c) {
        const opt_model_vector_t *v = &OPT_MODEL[c];
        for (int i = 0; i < OPT_MODEL_N; ++i) {
            ga_instant_ref_t r = refs[i];
            int32_t pred[GA_GENES];
            const int32_t *warm = ga_link_previous(&v->p, i > 0 ? v->genes[i - 1] : 0, i > 1 ? v->genes[i - 2] : 0, &r, pred);
            if ((v->p.flags & GA_FLAG_COM) != 0u)   /* and Python's CoM deviations of i-1, i-2 */
                ga_link_com(i > 0 ? v->com_dev[i - 1] : 0, i > 1 ? v->com_dev[i - 2] : 0, &r);
            TEST_ASSERT_EQUAL_INT(0, ga_run_instant(&r, &v->p, ga_instant_seed(OPT_MODEL_RUN_SEED, (uint32_t)i), warm, &ws, &res[i]));
        }
        int agree = 0;
        int64_t sum = 0;
        for (int i = 0; i < OPT_MODEL_N; ++i) {
            TEST_ASSERT_EQUAL_UINT8(v->skipped[i], res[i].skipped);
            /* with a warm start the starting pose is the previous instant's best, itself within
             * the agreement bound; without, it is the reference pose (model tolerance) */
            TEST_ASSERT_INT32_WITHIN((v->p.flags & GA_FLAG_WARM_START) != 0u ? ZMP_AGREE_UM : FIT_TOL_UM,
                                     v->ref_fitness[i], res[i].ref_fitness_um);
            int32_t d = res[i].terms.zmp_err_um - v->zmp_err[i];
            d = d < 0 ? -d : d;
            agree += d <= ZMP_AGREE_UM;
            sum += d;
            if (d > ZMP_AGREE_UM)
                printf("  %s instant %2d: zmp err C %6d um, Python %6d um; fitness C %6d, Python %6d\n", v->name, i,
                   (int)res[i].terms.zmp_err_um, (int)v->zmp_err[i], (int)res[i].fitness_um, (int)v->fitness[i]);
        }
        TEST_ASSERT_GREATER_OR_EQUAL_INT(3 * OPT_MODEL_N / 4, agree);
        TEST_ASSERT_LESS_THAN_INT32(500 * OPT_MODEL_N, (int32_t)sum);
    }
}

/* The joint-rate limit: with max_step set, no joint gene of ga_replan's results moves more than
 * max_step between neighbouring instants (these strided instants would step by up to ~20 deg),
 * and it binds (some step reaches the limit). */
static void test_joint_rate_limit_holds(void)
{
    load_refs();
    int cases = 0;
    for (int c = 0; c < OPT_MODEL_CASES; ++c) {
        const ga_params_t *p = &OPT_MODEL[c].p;
        if (p->max_step_bam == 0u) continue;
        ++cases;
        TEST_ASSERT_EQUAL_INT(OPT_MODEL_N, ga_replan(refs, OPT_MODEL_N, 0, OPT_MODEL_N, p, OPT_MODEL_RUN_SEED, &ws, res));
        uint32_t worst = 0;
        for (int i = 1; i < OPT_MODEL_N; ++i) {
            for (uint32_t g = 0; g < GA_JOINT_GENES; ++g) {
                int32_t d = (int32_t)((uint32_t)res[i].genes[g] - (uint32_t)res[i - 1].genes[g]);
                uint32_t a = d < 0 ? (uint32_t)0u - (uint32_t)d : (uint32_t)d;
                TEST_ASSERT_LESS_OR_EQUAL_UINT32(p->max_step_bam, a);
                if (a > worst) worst = a;
            }
        }
        TEST_ASSERT_EQUAL_UINT32(p->max_step_bam, worst);
    }
    TEST_ASSERT_EQUAL_INT(5, cases);   /* the [ga] defaults, limit_ik, limit_joints, com, com_acc */
}

static void test_ga_stays_in_bands_limits_and_never_worsens(void)
{
    load_refs();
    for (int c = 0; c < OPT_MODEL_CASES; ++c) {
        ga_params_t p = OPT_MODEL[c].p;
        p.gate_um = -1;   /* optimize every instant */
        for (int i = 0; i < OPT_MODEL_N; ++i) {
            int32_t lo[GA_GENES], hi[GA_GENES];
            ga_gene_ranges(&refs[i], &p, lo, hi);
            for (uint32_t seed = 1; seed <= 3; ++seed) {
                ga_result_t r;
                TEST_ASSERT_EQUAL_INT(0, ga_run_instant(&refs[i], &p, seed, 0, &ws, &r));
                TEST_ASSERT_LESS_OR_EQUAL_INT32(r.ref_fitness_um, r.fitness_um);
                TEST_ASSERT_EQUAL_UINT8(0, r.skipped);
                for (uint32_t k = 0; k < GA_GENES; ++k) {
                    int32_t band = p.band[k];
                    int32_t ref = k < 8u ? refs[i].q_bam[k / 4u][k % 4u]
                                         : (k == 8u ? refs[i].hip_um.x : (k == 9u ? refs[i].hip_um.y : refs[i].hip_um.z));
                    if (k >= GA_GENE_HIP_X || (p.flags & GA_FLAG_IK) == 0u) {
                        TEST_ASSERT_GREATER_OR_EQUAL_INT32(lo[k], r.genes[k]);
                        TEST_ASSERT_LESS_OR_EQUAL_INT32(hi[k], r.genes[k]);
                    }
                    if (k >= GA_GENE_HIP_X || (p.flags & GA_FLAG_IK) == 0u) {   /* IK: joints are not genes */
                        TEST_ASSERT_TRUE((int64_t)r.genes[k] >= (int64_t)ref - band);
                        TEST_ASSERT_TRUE((int64_t)r.genes[k] <= (int64_t)ref + band);
                    }
                    if (k < 8u) {
                        uint32_t j = k % 4u;
                        int32_t mn = (int32_t)MODEL_JOINT_MIN_BAM[j], mx = (int32_t)MODEL_JOINT_MAX_BAM[j];
                        if (k >= 4u) {
                            int32_t t = mn;
                            mn = -mx;
                            mx = -t;
                        }
                        TEST_ASSERT_GREATER_OR_EQUAL_INT32(mn, r.genes[k]);
                        TEST_ASSERT_LESS_OR_EQUAL_INT32(mx, r.genes[k]);
                    }
                }
                TEST_ASSERT_LESS_OR_EQUAL_INT32(0, r.genes[2]);   /* right knee never hyperextended */
                TEST_ASSERT_GREATER_OR_EQUAL_INT32(0, r.genes[6]);  /* left knee: mirrored sign */
                TEST_ASSERT_LESS_OR_EQUAL_UINT32(1u + (uint32_t)p.pop * p.gens, r.evals);
            }
        }
    }
}

static void test_knee_never_hyperextended_with_a_straight_reference(void)
{
    load_refs();
    ga_instant_ref_t r = refs[0];
    r.q_bam[0][2] = 0;      /* straight knees: the band reaches into hyperextension */
    r.q_bam[1][2] = 0;
    ga_params_t p = OPT_MODEL[0].p;
    p.gate_um = -1;
    ga_result_t out;
    TEST_ASSERT_EQUAL_INT(0, ga_run_instant(&r, &p, 5u, 0, &ws, &out));
    TEST_ASSERT_LESS_OR_EQUAL_INT32(0, out.genes[2]);
    TEST_ASSERT_GREATER_OR_EQUAL_INT32(0, out.genes[6]);
    for (uint32_t i = 0; i < p.pop; ++i) {
        TEST_ASSERT_LESS_OR_EQUAL_INT32(0, ws.genes[0][i][2]);
        TEST_ASSERT_GREATER_OR_EQUAL_INT32(0, ws.genes[0][i][6]);
    }
}

static void test_gate_skips_stable_instants(void)
{
    load_refs();
    ga_params_t p = OPT_MODEL[0].p;
    p.gate_um = 1000000;   /* 1 m: every instant is within the gate */
    for (int i = 0; i < OPT_MODEL_N; ++i) {
        ga_result_t r;
        TEST_ASSERT_EQUAL_INT(0, ga_run_instant(&refs[i], &p, 9u, 0, &ws, &r));
        TEST_ASSERT_EQUAL_UINT8(1, r.skipped);
        TEST_ASSERT_EQUAL_UINT32(1u, r.evals);
        TEST_ASSERT_EQUAL_INT32(r.ref_fitness_um, r.fitness_um);
        for (uint32_t k = 0; k < 8u; ++k) TEST_ASSERT_EQUAL_INT32(refs[i].q_bam[k / 4u][k % 4u], r.genes[k]);
        TEST_ASSERT_EQUAL_INT32(refs[i].hip_um.y, r.genes[GA_GENE_HIP_Y]);
    }
    /* the gate is inclusive: threshold = the reference's ZMP error skips, 1 um less optimizes */
    int32_t lo[GA_GENES], hi[GA_GENES], g0[GA_GENES];
    ga_gene_ranges(&refs[3], &p, lo, hi);
    ga_reference_genes(&refs[3], lo, hi, g0);
    ga_terms_t t;
    (void)ga_fitness(&refs[3], &p, g0, &t);
    TEST_ASSERT_GREATER_THAN_INT32(0, t.zmp_err_um);
    ga_result_t r;
    p.gate_um = t.zmp_err_um;
    TEST_ASSERT_EQUAL_INT(0, ga_run_instant(&refs[3], &p, 9u, 0, &ws, &r));
    TEST_ASSERT_EQUAL_UINT8(1, r.skipped);
    p.gate_um = t.zmp_err_um - 1;
    TEST_ASSERT_EQUAL_INT(0, ga_run_instant(&refs[3], &p, 9u, 0, &ws, &r));
    TEST_ASSERT_EQUAL_UINT8(0, r.skipped);
    TEST_ASSERT_GREATER_THAN_UINT32(1u, r.evals);
}

static void test_determinism_for_a_fixed_seed(void)
{
    load_refs();
    static ga_result_t a[OPT_MODEL_N], b[OPT_MODEL_N];
    const ga_params_t *p = &OPT_MODEL[1].p;
    TEST_ASSERT_EQUAL_INT(OPT_MODEL_N, ga_replan(refs, OPT_MODEL_N, 0, OPT_MODEL_N, p, 77u, &ws, a));
    /* the same run in two slices (as the firmware replans a step) */
    TEST_ASSERT_EQUAL_INT(5, ga_replan(refs, OPT_MODEL_N, 0, 5, p, 77u, &ws, b));
    TEST_ASSERT_EQUAL_INT(OPT_MODEL_N - 5, ga_replan(refs, OPT_MODEL_N, 5, OPT_MODEL_N - 5, p, 77u, &ws, b));
    TEST_ASSERT_EQUAL_MEMORY(a, b, sizeof a);
    /* another seed gives another run */
    TEST_ASSERT_EQUAL_INT(OPT_MODEL_N, ga_replan(refs, OPT_MODEL_N, 0, OPT_MODEL_N, p, 78u, &ws, b));
    int differ = 0;
    for (int i = 0; i < OPT_MODEL_N; ++i) differ += memcmp(a[i].genes, b[i].genes, sizeof a[i].genes) != 0;
    TEST_ASSERT_GREATER_THAN_INT(0, differ);
}

static void test_params_rejected_with_field_index(void)
{
    ga_params_t p = OPT_MODEL[0].p;
    TEST_ASSERT_EQUAL_INT(0, ga_params_check(&p));
    p.pop = GA_POP_MAX + 1u;
    TEST_ASSERT_EQUAL_INT(1, ga_params_check(&p));
    p = OPT_MODEL[0].p;
    p.gens = 0u;
    TEST_ASSERT_EQUAL_INT(2, ga_params_check(&p));
    p = OPT_MODEL[0].p;
    p.pc_q16 = 65537u;
    TEST_ASSERT_EQUAL_INT(3, ga_params_check(&p));
    p = OPT_MODEL[0].p;
    p.band[10] = -1;
    TEST_ASSERT_EQUAL_INT(12, ga_params_check(&p));
    ga_params_t q = OPT_MODEL[0].p;
    q.w_acc_q16 = (1000u << 16) + 1u;   /* [ga] w_acc's 1000 */
    TEST_ASSERT_EQUAL_INT(16, ga_params_check(&q));
    q.w_acc_q16 = 1000u << 16;
    q.flags |= 0x80u;
    TEST_ASSERT_EQUAL_INT(8, ga_params_check(&q));
    ga_result_t r;
    TEST_ASSERT_EQUAL_INT(-1, ga_run_instant(&refs[0], &p, 1u, 0, &ws, &r));
    TEST_ASSERT_EQUAL_INT(-1, ga_replan(refs, OPT_MODEL_N, OPT_MODEL_N - 2, 3, &OPT_MODEL[0].p, 1u, &ws, res));
}

static void test_params_mapping_matches_python(void)
{
    for (int i = 0; i < OPT_MAP_N; ++i) {
        ga_params_t p;
        memset(&p, 0xA5, sizeof p);
        TEST_ASSERT_EQUAL_INT(PARAM_OK, gait_ga_params_check(&OPT_MAP[i].u, 0));
        ga_params_from_gait(&OPT_MAP[i].u, &p);
        const ga_params_t *e = &OPT_MAP[i].p;
        TEST_ASSERT_EQUAL_UINT32(e->pop, p.pop);
        TEST_ASSERT_EQUAL_UINT32(e->gens, p.gens);
        TEST_ASSERT_EQUAL_UINT32(e->pc_q16, p.pc_q16);
        TEST_ASSERT_EQUAL_UINT32(e->pm_q16, p.pm_q16);
        TEST_ASSERT_EQUAL_UINT32(e->lambda_q16, p.lambda_q16);
        TEST_ASSERT_EQUAL_UINT32(e->conv_q16, p.conv_q16);
        TEST_ASSERT_EQUAL_UINT32(e->nonuniform_b, p.nonuniform_b);
        TEST_ASSERT_EQUAL_UINT32(e->flags, p.flags);
        TEST_ASSERT_EQUAL_UINT32(e->w_foot_q16, p.w_foot_q16);
        TEST_ASSERT_EQUAL_UINT32(e->w_tilt_um, p.w_tilt_um);
        TEST_ASSERT_EQUAL_INT32(e->gate_um, p.gate_um);
        for (uint32_t g = 0; g < GA_GENES; ++g) TEST_ASSERT_EQUAL_INT32(e->band[g], p.band[g]);
        TEST_ASSERT_EQUAL_UINT32(e->w_smooth_q16, p.w_smooth_q16);
        TEST_ASSERT_EQUAL_INT32(e->track_um, p.track_um);
        TEST_ASSERT_EQUAL_UINT32(e->max_step_bam, p.max_step_bam);
        TEST_ASSERT_EQUAL_UINT32(e->w_acc_q16, p.w_acc_q16);
        TEST_ASSERT_EQUAL_INT(0, ga_params_check(&p));
    }
}

static void test_atan2_matches_python(void)
{
    for (int i = 0; i < OPT_ATAN_N; ++i) {
        uint32_t a = ga_atan2_bam(OPT_ATAN[i].y, OPT_ATAN[i].x);
        TEST_ASSERT_INT32_WITHIN(2000, 0, (int32_t)(a - OPT_ATAN[i].bam));   /* 3e-6 rad */
    }
}

/* the IK's joints against the double-precision IK: the knee is ill-conditioned near the leg's
 * reach peak (q3 about -23 deg: 1 um of hip-ankle distance moves it by ~1e-4 rad), so joints
 * agree within 1e-4 rad; what matters, the sole point, lands within 10 um of its target, level */
static void test_leg_ik_matches_python_and_places_the_foot(void)
{
    for (int i = 0; i < OPT_IK_N; ++i) {
        const opt_ik_vector_t *v = &OPT_IK[i];
        const vec3_um_t hip = { v->hip[0], v->hip[1], v->hip[2] };
        uint32_t q[2][MODEL_JOINTS];
        for (int s = 0; s < 2; ++s) {
            const vec3_um_t foot = { v->foot[s][0], v->foot[s][1], v->foot[s][2] };
            ga_leg_ik((model_side_t)s, &hip, &foot, q[s]);
            const uint32_t *ex = s == 0 ? v->q_right : v->q_left;
            for (int j = 0; j < MODEL_JOINTS; ++j) TEST_ASSERT_INT32_WITHIN(68000, 0, (int32_t)(q[s][j] - ex[j]));
        }
        model_pose_t p;
        model_pose(q[0], q[1], &hip, &p);
        for (int s = 0; s < 2; ++s) {
            const vec3_um_t foot = { v->foot[s][0], v->foot[s][1], v->foot[s][2] };
            uint32_t d = fx_norm3(p.sole[s].x - foot.x, p.sole[s].y - foot.y, p.sole[s].z - foot.z);
            TEST_ASSERT_LESS_OR_EQUAL_UINT32(10u, d);
            TEST_ASSERT_LESS_OR_EQUAL_UINT32(20000u, fx_norm2(p.sole_normal_q30[s][0], p.sole_normal_q30[s][1]));
        }
    }
}

/* ga_ik_sqrt64 (the IK's square root without the exact-floor fix) is within 1 of the exact floor
 * fx_isqrt64 on squares and their neighbours, powers of two and random values up to 2^62 */
static void test_ik_sqrt_within_one_of_the_floor(void)
{
    uint64_t st = 0x9E3779B97F4A7C15ull;
    for (int i = 0; i < 20000; ++i) {
        st = st * 6364136223846793005ull + 1442695040888963407ull;
        const uint64_t k = (st >> 33) & 0x7FFFFFFFull;        /* root < 2^31: square < 2^62 */
        const uint64_t xs[4] = { k * k, k * k - (k != 0u), k * k + 1u, (st >> 2) >> (st & 31u) };
        for (int j = 0; j < 4; ++j) {
            const int64_t d = (int64_t)ga_ik_sqrt64(xs[j]) - (int64_t)fx_isqrt64(xs[j]);
            TEST_ASSERT_INT64_WITHIN(1, 0, d);
        }
    }
    for (uint32_t b = 0; b < 62u; ++b) {
        const uint64_t x = (uint64_t)1 << b;
        TEST_ASSERT_INT64_WITHIN(1, (int64_t)fx_isqrt64(x), (int64_t)ga_ik_sqrt64(x));
        TEST_ASSERT_INT64_WITHIN(1, (int64_t)fx_isqrt64(x - 1u), (int64_t)ga_ik_sqrt64(x - 1u));
    }
    TEST_ASSERT_EQUAL_UINT32(1073741824u, ga_ik_sqrt64((uint64_t)1 << 60));   /* the IK's sin of 0 */
    TEST_ASSERT_EQUAL_UINT32(0u, ga_ik_sqrt64(0u));
}

/* ga_penalty_norm3 / ga_penalty_sqrt (the fitness's norms) against the exact fx_norm3 /
 * fx_isqrt64 over random vectors at every scale: equal below 2^32 (65.5 mm in um), else
 * 0 <= exact - fast and (exact - fast + 1) 2^15 <= exact (the documented bound, error < 2^(k/2)
 * <= sqrt(x) / 2^15), so at most 1 um under 65.5..131 mm and under 16 um below 1 m */
static void test_penalty_sqrt_bound(void)
{
    uint64_t st = 0x2545F4914F6CDD1Dull;
    uint32_t n_large = 0u, worst_err_1m = 0u;
    for (int i = 0; i < 30000; ++i) {
        int32_t c[3];
        for (int j = 0; j < 3; ++j) {
            st = st * 6364136223846793005ull + 1442695040888963407ull;
            const uint32_t bits = (uint32_t)(st >> 59);           /* magnitude 2^0 .. 2^31 */
            c[j] = (int32_t)(((uint32_t)(st >> 17) & 0x7FFFFFFFu) >> (31u - bits));
            if (st & 0x100u) c[j] = -c[j];
        }
        const uint32_t exact = fx_norm3(c[0], c[1], c[2]);
        const uint32_t fast = ga_penalty_norm3(c[0], c[1], c[2]);
        const uint64_t x2 = (uint64_t)((int64_t)c[0] * c[0]) + (uint64_t)((int64_t)c[1] * c[1]) +
                            (uint64_t)((int64_t)c[2] * c[2]);
        if (x2 <= 0xFFFFFFFFull) {
            TEST_ASSERT_EQUAL_UINT32(exact, fast);
        } else {
            ++n_large;
            TEST_ASSERT_TRUE(fast <= exact);
            TEST_ASSERT_TRUE(((uint64_t)(exact - fast) + 1u) * 32768u <= exact);
            if (exact < 1000000u && exact - fast > worst_err_1m) worst_err_1m = exact - fast;
        }
        const uint32_t exact2 = fx_norm2(c[0], c[1]), fast2 = ga_penalty_norm2(c[0], c[1]);
        TEST_ASSERT_TRUE(fast2 == exact2 || (fast2 < exact2 && ((uint64_t)(exact2 - fast2) + 1u) * 32768u <= exact2));
    }
    TEST_ASSERT_GREATER_THAN_UINT32(10000u, n_large);   /* the scaled path is exercised */
    TEST_ASSERT_LESS_THAN_UINT32(16u, worst_err_1m);
    /* the edges: 2^32 - 1 exact, 2^32 and 2^64 - 1 scaled */
    TEST_ASSERT_EQUAL_UINT32(65535u, ga_penalty_sqrt(0xFFFFFFFFull));
    TEST_ASSERT_EQUAL_UINT32(65536u, ga_penalty_sqrt((uint64_t)1 << 32));
    TEST_ASSERT_EQUAL_UINT32(0xFFFF0000u, ga_penalty_sqrt(0xFFFFFFFFFFFFFFFFull));
    TEST_ASSERT_EQUAL_UINT32(0u, ga_penalty_sqrt(0u));
    /* a clamped-leg foot error: (70, 80, 30) mm, |v| = 110.4 mm, within 1 um of the floor */
    TEST_ASSERT_INT64_WITHIN(1, (int64_t)fx_norm3(70000, -80000, 30000), (int64_t)ga_penalty_norm3(70000, -80000, 30000));
}

static void test_smoothing_preserves_a_pure_harmonic(void)
{
    static int32_t y[OPT_SMOOTH_N];
    TEST_ASSERT_EQUAL_INT(0, ga_smooth_fourier(OPT_SMOOTH_PURE, OPT_SMOOTH_N, OPT_SMOOTH_H, y));
    for (int i = 0; i < OPT_SMOOTH_N; ++i) TEST_ASSERT_INT32_WITHIN(SMOOTH_PURE_TOL_BAM, OPT_SMOOTH_PURE[i], y[i]);
    /* with fewer harmonics than the signal's (3), only the mean is left */
    TEST_ASSERT_EQUAL_INT(0, ga_smooth_fourier(OPT_SMOOTH_PURE, OPT_SMOOTH_N, 2, y));
    int64_t mean = 0;
    for (int i = 0; i < OPT_SMOOTH_N; ++i) mean += OPT_SMOOTH_PURE[i];
    mean /= OPT_SMOOTH_N;
    for (int i = 0; i < OPT_SMOOTH_N; ++i) TEST_ASSERT_INT64_WITHIN(SMOOTH_PURE_TOL_BAM, mean, (int64_t)y[i]);
}

static void test_smoothing_matches_python(void)
{
    static int32_t y[OPT_SMOOTH_N];
    TEST_ASSERT_EQUAL_INT(0, ga_smooth_fourier(OPT_SMOOTH_ROUGH, OPT_SMOOTH_N, OPT_SMOOTH_H, y));
    for (int i = 0; i < OPT_SMOOTH_N; ++i) TEST_ASSERT_INT32_WITHIN(SMOOTH_FIT_TOL_BAM, OPT_SMOOTH_ROUGH_FIT[i], y[i]);
    TEST_ASSERT_EQUAL_INT(-1, ga_smooth_fourier(OPT_SMOOTH_ROUGH, OPT_SMOOTH_N, 50, y));   /* 2h = n */
    TEST_ASSERT_EQUAL_INT(-1, ga_smooth_fourier(OPT_SMOOTH_ROUGH, 1, 0, y));
}

/* the IK-mode fitness takes its soles, tilt and CoM from model_pose_lean (issue 8): on IK legs
 * (level soles, and legs clamped at a joint limit by out-of-reach hips) it agrees with
 * model_pose within 2 um on the CoM and soles and within 2e-5 on the normals' x, y */
static void test_ik_fitness_pose_lean_matches_model_pose(void)
{
    uint32_t seed = 2026u;
    int level = 0, clamped = 0;
    for (int n = 0; n < 400; ++n) {
        vec3_um_t hip, foot[2];
        seed = seed * 1664525u + 1013904223u;
        hip.x = (int32_t)(seed >> 16) % 120000 - 60000;
        seed = seed * 1664525u + 1013904223u;
        hip.y = (int32_t)(seed >> 16) % 120000 - 60000;
        seed = seed * 1664525u + 1013904223u;
        hip.z = 110000 + (int32_t)(seed >> 16) % 130000;   /* knee beyond its limit .. leg stretched */
        for (int s = 0; s < 2; ++s) {
            seed = seed * 1664525u + 1013904223u;
            foot[s].x = (int32_t)(seed >> 16) % 80000 - 40000;
            foot[s].y = (s == 0 ? -37000 : 37000) + (int32_t)(seed >> 24) - 128;
            foot[s].z = (int32_t)(seed >> 28);
        }
        uint32_t qr[MODEL_JOINTS], ql[MODEL_JOINTS];
        ga_leg_ik(MODEL_RIGHT, &hip, &foot[0], qr);
        ga_leg_ik(MODEL_LEFT, &hip, &foot[1], ql);
        for (int s = 0; s < 2; ++s) {
            const uint32_t *q = s == 0 ? qr : ql;
            if (q[1] + q[2] + q[3] == 0u && q[4] == (uint32_t)0u - q[0]) {
                ++level;
            } else {
                ++clamped;
            }
        }
        model_pose_t p;
        model_pose_lean_t l;
        model_pose(qr, ql, &hip, &p);
        model_pose_lean(qr, ql, &hip, &l);
        TEST_ASSERT_INT32_WITHIN(2, p.com.x, l.com.x);
        TEST_ASSERT_INT32_WITHIN(2, p.com.y, l.com.y);
        TEST_ASSERT_INT32_WITHIN(2, p.com.z, l.com.z);
        for (int s = 0; s < 2; ++s) {
            TEST_ASSERT_INT32_WITHIN(2, p.sole[s].x, l.sole[s].x);
            TEST_ASSERT_INT32_WITHIN(2, p.sole[s].y, l.sole[s].y);
            TEST_ASSERT_INT32_WITHIN(2, p.sole[s].z, l.sole[s].z);
            TEST_ASSERT_INT32_WITHIN(21475, p.sole_normal_q30[s][0], l.sole_normal_xy_q30[s][0]);
            TEST_ASSERT_INT32_WITHIN(21475, p.sole_normal_q30[s][1], l.sole_normal_xy_q30[s][1]);
        }
    }
    /* both paths of model_pose_lean were exercised (lookups skipped, and not) */
    TEST_ASSERT_GREATER_THAN_INT(50, level);
    TEST_ASSERT_GREATER_THAN_INT(50, clamped);
    char msg[80];
    snprintf(msg, sizeof msg, "IK legs: %d level, %d at a joint limit", level, clamped);
    TEST_MESSAGE(msg);
}

static void assert_same_result(const ga_result_t *a, const ga_result_t *b, const char *msg)
{
    TEST_ASSERT_EQUAL_INT32_MESSAGE(a->fitness_um, b->fitness_um, msg);
    TEST_ASSERT_EQUAL_INT32_MESSAGE(a->ref_fitness_um, b->ref_fitness_um, msg);
    TEST_ASSERT_EQUAL_UINT32_MESSAGE(a->evals, b->evals, msg);
    TEST_ASSERT_EQUAL_UINT32_MESSAGE(a->gens_run, b->gens_run, msg);
    TEST_ASSERT_EQUAL_UINT32_MESSAGE(a->skipped, b->skipped, msg);
    for (uint32_t k = 0; k < GA_GENES; ++k) TEST_ASSERT_EQUAL_INT32_MESSAGE(a->genes[k], b->genes[k], msg);
    TEST_ASSERT_EQUAL_INT32_MESSAGE(a->terms.zmp_err_um, b->terms.zmp_err_um, msg);
}

/* Issue 16: the resumable GA in slices of at most B evaluations makes the one-shot run's
 * decisions for every B (1 = one evaluation per slice, 3, 12, the run's own count): the same
 * result, evaluation count and generations, and no slice exceeds its budget. Synthetic fitness
 * (every mode of the Python cross-check vectors) and the model fitness of the optimizer's
 * references in IK mode with a warm start. */
static void test_resumable_ga_equals_one_shot(void)
{
    static const uint32_t budgets[] = { 1u, 2u, 3u, 7u, 12u, 1000u };
    char msg[80];
    for (int c = 0; c < OPT_SYN_N; ++c) {
        const opt_syn_vector_t *v = &OPT_SYN[c];
        int32_t lo[GA_GENES], hi[GA_GENES];
        syn_ranges(&v->p, lo, hi);
        ga_result_t one, sl;
        TEST_ASSERT_EQUAL_INT(0, ga_run_custom(syn_fitness, 0, &v->p, v->seed, lo, hi, OPT_SYN_START, v->warm, &ws, &one));
        for (size_t b = 0; b < sizeof budgets / sizeof budgets[0]; ++b) {
            ga_run_t st;
            TEST_ASSERT_EQUAL_INT(0, ga_run_begin(&st, syn_fitness, 0, &v->p, v->seed, lo, hi, OPT_SYN_START, v->warm, &ws, &sl));
            uint32_t slices = 0, last = sl.evals;
            while (ga_run_step(&st, budgets[b]) == 0) {
                TEST_ASSERT_TRUE(sl.evals - last <= budgets[b]);
                last = sl.evals;
                TEST_ASSERT_TRUE(++slices < 10000u);
            }
            TEST_ASSERT_TRUE(sl.evals - last <= budgets[b]);
            TEST_ASSERT_EQUAL_INT(1, ga_run_step(&st, budgets[b]));   /* done stays done */
            snprintf(msg, sizeof msg, "syn case %d (%s), budget %u", c, v->name, (unsigned)budgets[b]);
            assert_same_result(&one, &sl, msg);
        }
    }
    load_refs();
    ga_params_t p = OPT_MODEL[0].p;
    p.flags |= GA_FLAG_IK | GA_FLAG_WARM_START;
    p.gate_um = -1;
    int32_t warm[GA_GENES];
    for (int i = 0; i < OPT_MODEL_N; ++i) {
        ga_result_t one, sl;
        const int32_t *w = i > 0 ? warm : 0;
        TEST_ASSERT_EQUAL_INT(0, ga_run_instant(&refs[i], &p, ga_instant_seed(77u, (uint32_t)i), w, &ws, &one));
        for (size_t b = 0; b < 3u; ++b) {
            ga_run_t st;
            TEST_ASSERT_EQUAL_INT(0, ga_instant_begin(&st, &refs[i], &p, ga_instant_seed(77u, (uint32_t)i), w, &ws, &sl));
            while (ga_run_step(&st, budgets[b]) == 0) {}
            ga_instant_finish(&st);
            snprintf(msg, sizeof msg, "model instant %d, budget %u", i, (unsigned)budgets[b]);
            assert_same_result(&one, &sl, msg);
        }
        for (uint32_t k = 0; k < GA_GENES; ++k) warm[k] = one.genes[k];
    }
}

/* GA_FLAG_COM: the CoM target of ga_com_target (IK pose at the reference hip, model_pose) is
 * Python's (consistent.com_targets' pose, the vectors' input) within the model's 2 um on all 55
 * instants; the CoM-tracking fitness of the reference pose in IK mode is then |d| < 3 um; the
 * second-difference term adds w_acc |d - 2 d1 + d2| for given previous deviations (d1 = 1 mm x,
 * d2 = -0.5 mm y: |d - (2 mm, 0.5 mm)| = 2.06 mm, x 5); and ga_link_com's three cases. */
static void test_com_tracking_fitness(void)
{
    load_refs();
    const ga_params_t *p = 0;
    for (int c = 0; c < OPT_MODEL_CASES; ++c)
        if ((OPT_MODEL[c].p.flags & GA_FLAG_COM) != 0u && OPT_MODEL[c].p.w_acc_q16 != 0u) p = &OPT_MODEL[c].p;
    TEST_ASSERT_NOT_NULL(p);
    TEST_ASSERT_EQUAL_UINT32(5u << 16, p->w_acc_q16);
    TEST_ASSERT_TRUE((p->flags & GA_FLAG_IK) != 0u);
    ga_params_t p0 = *p;
    p0.w_acc_q16 = 0u;
    p0.max_step_bam = 0u;
    ga_params_t pa = *p;
    pa.max_step_bam = 0u;
    int32_t worst = 0;
    for (int i = 0; i < OPT_MODEL_N; ++i) {
        int32_t t[2];
        ga_com_target(&refs[i].hip_um, refs[i].foot_um, t);
        TEST_ASSERT_INT32_WITHIN(2, OPT_MODEL_REF[i].com_target[0], t[0]);
        TEST_ASSERT_INT32_WITHIN(2, OPT_MODEL_REF[i].com_target[1], t[1]);
        int32_t lo[GA_GENES], hi[GA_GENES], g[GA_GENES];
        ga_gene_ranges(&refs[i], &p0, lo, hi);
        ga_reference_genes(&refs[i], lo, hi, g);
        ga_instant_ref_t r = refs[i];
        ga_link_com(0, 0, &r);
        ga_terms_t tm;
        const int32_t f0 = ga_fitness(&r, &p0, g, &tm);
        TEST_ASSERT_INT32_WITHIN(2, 0, tm.com_dev_um[0]);   /* the lean pose's 2 um */
        TEST_ASSERT_INT32_WITHIN(2, 0, tm.com_dev_um[1]);
        TEST_ASSERT_TRUE(tm.zmp_err_um <= 3);
        if (tm.zmp_err_um > worst) worst = tm.zmp_err_um;
        const int32_t d1[2] = { 1000, 0 }, d2[2] = { 0, -500 };
        ga_link_com(d1, d2, &r);
        ga_terms_t ta;
        const int32_t fa = ga_fitness(&r, &pa, g, &ta);
        /* 5 |d - (2000, 500)| with |d| <= 3 um: 5 x 2061.6 um within 5 x 3 um (and the floors) */
        TEST_ASSERT_INT32_WITHIN(20, 10308 + tm.zmp_err_um, ta.zmp_err_um);
        TEST_ASSERT_EQUAL_INT32(f0 - tm.zmp_err_um + ta.zmp_err_um, fa);   /* the other terms stay */
    }
    char msg[64];
    snprintf(msg, sizeof msg, "reference pose off its CoM target by at most %d um", (int)worst);
    TEST_MESSAGE(msg);
    /* ga_link_com: the first instant at rest on the target, the second the first pose held */
    ga_instant_ref_t r;
    memset(&r, 0x5A, sizeof r);
    const int32_t a[2] = { 7, -9 }, b[2] = { 11, 13 };
    ga_link_com(0, 0, &r);
    TEST_ASSERT_EQUAL_INT32(0, r.prev_dev_um[0][0]);
    TEST_ASSERT_EQUAL_INT32(0, r.prev_dev_um[1][1]);
    ga_link_com(a, 0, &r);
    TEST_ASSERT_EQUAL_INT32(7, r.prev_dev_um[0][0]);
    TEST_ASSERT_EQUAL_INT32(-9, r.prev_dev_um[0][1]);
    TEST_ASSERT_EQUAL_INT32(7, r.prev_dev_um[1][0]);
    TEST_ASSERT_EQUAL_INT32(-9, r.prev_dev_um[1][1]);
    ga_link_com(a, b, &r);
    TEST_ASSERT_EQUAL_INT32(11, r.prev_dev_um[1][0]);
    TEST_ASSERT_EQUAL_INT32(13, r.prev_dev_um[1][1]);
}

/* the smoothing as first written: each angle k i / n by two 64-bit divisions (the reference for
 * the division-free angle sequence of issue 16) */
static uint32_t ref_turn_bam(uint32_t k, uint32_t i, uint32_t n)
{
    uint32_t m = (uint32_t)(((uint64_t)k * i) % n);
    return (uint32_t)(((uint64_t)m << 32) / n);
}

static int64_t ref_div_round(int64_t a, int64_t b)
{
    return a >= 0 ? (a + b / 2) / b : -((-a + b / 2) / b);
}

static void ref_smooth(const int32_t *x, uint32_t n, uint32_t h, int32_t *y)
{
    int64_t sum = 0;
    for (uint32_t i = 0; i < n; ++i) sum += x[i];
    const int64_t a0 = ref_div_round(sum, n);
    static int64_t a[GA_SMOOTH_MAX_H + 1u], b[GA_SMOOTH_MAX_H + 1u];
    for (uint32_t k = 1; k <= h; ++k) {
        int64_t sc = 0, ss = 0;
        for (uint32_t i = 0; i < n; ++i) {
            uint32_t th = ref_turn_bam(k, i, n);
            sc += ((int64_t)x[i] * fx_cos_q30(th) + ((int64_t)1 << 29)) >> 30;
            ss += ((int64_t)x[i] * fx_sin_q30(th) + ((int64_t)1 << 29)) >> 30;
        }
        a[k] = ref_div_round(2 * sc, n);
        b[k] = ref_div_round(2 * ss, n);
    }
    for (uint32_t i = 0; i < n; ++i) {
        int64_t v = a0;
        for (uint32_t k = 1; k <= h; ++k) {
            uint32_t th = ref_turn_bam(k, i, n);
            v += (a[k] * fx_cos_q30(th) + b[k] * fx_sin_q30(th) + ((int64_t)1 << 29)) >> 30;
        }
        y[i] = v > INT32_MAX ? INT32_MAX : (v < INT32_MIN ? INT32_MIN : (int32_t)v);
    }
}

/* Issue 16: ga_smooth_fourier without per-sample divisions is bit-identical to the division form
 * on every n 2..130, n = 255, 256, 997, 1024 (all h up to the bound for the small n, 7 values
 * for the large), random trajectories of up to +-2^31 */
static void test_smoothing_angles_without_division_are_exact(void)
{
    static int32_t x[GA_SMOOTH_MAX_N], y[GA_SMOOTH_MAX_N], yr[GA_SMOOTH_MAX_N];
    uint32_t rng = 12345u;
    static const uint16_t big[] = { 255u, 256u, 997u, 1024u };
    for (uint32_t n = 2; n <= 130u + 4u; ++n) {
        const uint32_t nn = n <= 130u ? n : big[n - 131u];
        for (uint32_t i = 0; i < nn; ++i) {
            uint32_t r = ga_rng_next(&rng);
            x[i] = (int32_t)(r >> (r & 7u));
        }
        const uint32_t hmax = (nn - 1u) / 2u < GA_SMOOTH_MAX_H ? (nn - 1u) / 2u : GA_SMOOTH_MAX_H;
        for (uint32_t h = 0; h <= hmax; h += nn <= 130u ? 1u : 1u + hmax / 7u) {
            TEST_ASSERT_EQUAL_INT(0, ga_smooth_fourier(x, (uint16_t)nn, (uint16_t)h, y));
            ref_smooth(x, nn, h, yr);
            char msg[48];
            snprintf(msg, sizeof msg, "n %u h %u", (unsigned)nn, (unsigned)h);
            for (uint32_t i = 0; i < nn; ++i) TEST_ASSERT_EQUAL_INT32_MESSAGE(yr[i], y[i], msg);
        }
    }
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_prng_sequences_match_python);
    RUN_TEST(test_prng_range_matches_python);
    RUN_TEST(test_ga_decisions_match_python_bit_for_bit);
    RUN_TEST(test_children_equal_to_a_parent_are_not_re_evaluated);
    RUN_TEST(test_gene_ranges_match_python);
    RUN_TEST(test_fitness_terms_match_python);
    RUN_TEST(test_model_ga_matches_python_per_instant);
    RUN_TEST(test_joint_rate_limit_holds);
    RUN_TEST(test_ga_stays_in_bands_limits_and_never_worsens);
    RUN_TEST(test_knee_never_hyperextended_with_a_straight_reference);
    RUN_TEST(test_gate_skips_stable_instants);
    RUN_TEST(test_determinism_for_a_fixed_seed);
    RUN_TEST(test_params_rejected_with_field_index);
    RUN_TEST(test_com_tracking_fitness);
    RUN_TEST(test_params_mapping_matches_python);
    RUN_TEST(test_atan2_matches_python);
    RUN_TEST(test_leg_ik_matches_python_and_places_the_foot);
    RUN_TEST(test_ik_sqrt_within_one_of_the_floor);
    RUN_TEST(test_penalty_sqrt_bound);
    RUN_TEST(test_ik_fitness_pose_lean_matches_model_pose);
    RUN_TEST(test_smoothing_preserves_a_pure_harmonic);
    RUN_TEST(test_smoothing_matches_python);
    RUN_TEST(test_resumable_ga_equals_one_shot);
    RUN_TEST(test_smoothing_angles_without_division_are_exact);
    return UNITY_END();
}

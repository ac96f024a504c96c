/* The per-instant genetic algorithm of spec section 3 (and the project's improvements behind
 * flags). Every decision is integer, so host/marcha/optimize/ga.py makes exactly the same ones
 * from the same seed and the same fitness values. */
#include "gait_optimizer.h"

#define Q16_ONE 65536u

int ga_params_check(const ga_params_t *p)
{
    if (p->pop < 2u || p->pop > GA_POP_MAX) return 1;
    if (p->gens < 1u || p->gens > GA_GEN_MAX) return 2;
    if (p->pc_q16 > Q16_ONE) return 3;
    if (p->pm_q16 > Q16_ONE) return 4;
    if (p->lambda_q16 > Q16_ONE) return 5;
    if (p->conv_q16 > Q16_ONE) return 6;
    if (p->nonuniform_b > 16u) return 7;
    if ((p->flags & ~GA_FLAGS_ALL) != 0u) return 8;
    if (p->w_foot_q16 > (64u << 16)) return 9;
    if (p->w_tilt_um > 10000000u) return 10;
    if (p->gate_um < -1) return 11;
    for (uint32_t g = 0; g < GA_GENES; ++g) {
        if (p->band[g] < 0) return 12;
    }
    if (p->w_smooth_q16 > (10u << 16)) return 13;
    if (p->track_um < 0 || p->track_um > 20000) return 14;
    if (p->max_step_bam > GA_MAX_STEP_BAM_MAX) return 15;
    if (p->w_acc_q16 > (1000u << 16)) return 16;
    return 0;
}

static int32_t clamp32(int64_t v, int32_t lo, int32_t hi)
{
    return v < lo ? lo : (v > hi ? hi : (int32_t)v);
}

void ga_gene_ranges(const ga_instant_ref_t *ref, const ga_params_t *p, int32_t lo[GA_GENES],
                    int32_t hi[GA_GENES])
{
    for (uint32_t side = 0; side < 2u; ++side) {
        for (uint32_t j = 0; j < 4u; ++j) {
            uint32_t g = side * 4u + j;
            int32_t lim_lo = (int32_t)MODEL_JOINT_MIN_BAM[j];
            int32_t lim_hi = (int32_t)MODEL_JOINT_MAX_BAM[j];
            if (side == (uint32_t)MODEL_LEFT) {   /* mirrored range -max..-min */
                int32_t t = lim_lo;
                lim_lo = -lim_hi;
                lim_hi = -t;
            }
            int64_t r = ref->q_bam[side][j];
            int64_t a = r - p->band[g];
            int64_t b = r + p->band[g];
            if (a > lim_hi) {
                lo[g] = hi[g] = lim_hi;
            } else if (b < lim_lo) {
                lo[g] = hi[g] = lim_lo;
            } else {
                lo[g] = clamp32(a, lim_lo, lim_hi);
                hi[g] = clamp32(b, lim_lo, lim_hi);
            }
        }
    }
    const int32_t hip[3] = { ref->hip_um.x, ref->hip_um.y, ref->hip_um.z };
    for (uint32_t k = 0; k < 3u; ++k) {
        uint32_t g = GA_GENE_HIP_X + k;
        lo[g] = clamp32((int64_t)hip[k] - p->band[g], INT32_MIN, INT32_MAX);
        hi[g] = clamp32((int64_t)hip[k] + p->band[g], INT32_MIN, INT32_MAX);
    }
    if (p->max_step_bam != 0u && ref->has_prev_q && (p->flags & GA_FLAG_IK) == 0u) {
        /* joint-rate limit: within prev +- max_step; when that misses the band, the limit wins
         * (the point of prev +- max_step nearest the band) */
        for (uint32_t g = 0; g < GA_JOINT_GENES; ++g) {
            const int64_t a = (int64_t)ref->prev_q_bam[g] - p->max_step_bam;
            const int64_t b = (int64_t)ref->prev_q_bam[g] + p->max_step_bam;
            if (b < lo[g]) {
                lo[g] = hi[g] = (int32_t)b;
            } else if (a > hi[g]) {
                lo[g] = hi[g] = (int32_t)a;
            } else {
                if (a > lo[g]) lo[g] = (int32_t)a;
                if (b < hi[g]) hi[g] = (int32_t)b;
            }
        }
    }
}

void ga_reference_genes(const ga_instant_ref_t *ref, const int32_t lo[GA_GENES],
                        const int32_t hi[GA_GENES], int32_t genes[GA_GENES])
{
    for (uint32_t side = 0; side < 2u; ++side) {
        for (uint32_t j = 0; j < 4u; ++j) {
            uint32_t g = side * 4u + j;
            genes[g] = clamp32(ref->q_bam[side][j], lo[g], hi[g]);
        }
    }
    genes[GA_GENE_HIP_X] = clamp32(ref->hip_um.x, lo[GA_GENE_HIP_X], hi[GA_GENE_HIP_X]);
    genes[GA_GENE_HIP_Y] = clamp32(ref->hip_um.y, lo[GA_GENE_HIP_Y], hi[GA_GENE_HIP_Y]);
    genes[GA_GENE_HIP_Z] = clamp32(ref->hip_um.z, lo[GA_GENE_HIP_Z], hi[GA_GENE_HIP_Z]);
}

/* true when std(F) < conv * mean(F) over the population (integer form, as the twin) */
static int converged(const int32_t *fit, uint32_t pop, uint32_t conv_q16)
{
    int64_t sum = 0;
    for (uint32_t i = 0; i < pop; ++i) sum += fit[i];
    int64_t mean = sum / (int64_t)pop;
    uint64_t var = 0;
    for (uint32_t i = 0; i < pop; ++i) {
        int64_t d = (int64_t)fit[i] - mean;
        var += (uint64_t)(d * d);
    }
    var /= pop;
    uint64_t sd = fx_isqrt64(var);
    return (int64_t)(sd << 16) < mean * (int64_t)conv_q16;
}

static uint32_t tournament(uint32_t *rng, const int32_t *fit, uint32_t pop)
{
    uint32_t i = (uint32_t)ga_rng_range(rng, 0, (int32_t)pop - 1);
    uint32_t j = (uint32_t)ga_rng_range(rng, 0, (int32_t)pop - 1);
    return fit[j] < fit[i] ? j : i;
}

/* (1 - g/gmax)^b in Q16 */
static uint32_t nonuniform_factor(uint32_t g, uint32_t gmax, uint32_t b)
{
    uint32_t t = Q16_ONE - (uint32_t)(((uint64_t)g << 16) / gmax);
    uint32_t f = Q16_ONE;
    for (uint32_t k = 0; k < b; ++k) f = (uint32_t)(((uint64_t)f * t) >> 16);
    return f;
}

/* Mutation with probability pm: one random gene redrawn in its band (or the non-uniform step).
 * Returns 1 when the child changed its draw. */
static int mutate(uint32_t *rng, const ga_params_t *p, const int32_t *lo, const int32_t *hi,
                  uint32_t gen, int32_t *c)
{
    if ((ga_rng_next(rng) >> 16) >= p->pm_q16) return 0;
    const int32_t first = (p->flags & GA_FLAG_IK) != 0u ? (int32_t)GA_GENE_HIP_X : 0;
    uint32_t g = (uint32_t)ga_rng_range(rng, first, (int32_t)GA_GENES - 1);
    if ((p->flags & GA_FLAG_NONUNIFORM) == 0u) {
        c[g] = ga_rng_range(rng, lo[g], hi[g]);
    } else {
        uint32_t up = ga_rng_next(rng) >> 31;
        uint64_t r = ga_rng_next(rng) >> 16;   /* Q16 */
        uint64_t f = nonuniform_factor(gen, p->gens, p->nonuniform_b);
        int64_t span = up != 0u ? (int64_t)hi[g] - c[g] : (int64_t)c[g] - lo[g];
        int64_t delta = (int64_t)(((uint64_t)span * r * f) >> 32);
        c[g] = clamp32(up != 0u ? (int64_t)c[g] + delta : (int64_t)c[g] - delta, lo[g], hi[g]);
    }
    return 1;
}

/* genes g0.. equal (g0 = the first searched gene: in IK mode the fitness is a function of the
 * hip genes alone, the joint genes are recomputed by the IK) */
static int genes_equal(const int32_t *x, const int32_t *y, uint32_t g0)
{
    for (uint32_t g = g0; g < GA_GENES; ++g) {
        if (x[g] != y[g]) return 0;
    }
    return 1;
}

static void keep_if_better(ga_result_t *out, const int32_t *genes, int32_t f, const ga_terms_t *t)
{
    if (f < out->fitness_um) {
        for (uint32_t g = 0; g < GA_GENES; ++g) out->genes[g] = genes[g];
        out->fitness_um = f;
        out->terms = *t;
    }
}

int ga_run_begin(ga_run_t *st, ga_fitness_fn fit, const void *ctx, const ga_params_t *p, uint32_t seed,
                 const int32_t lo[GA_GENES], const int32_t hi[GA_GENES], const int32_t start[GA_GENES],
                 const int32_t *warm, ga_workspace_t *ws, ga_result_t *out)
{
    st->phase = 2u;
    if (ga_params_check(p) != 0) return -1;
    st->fit = fit;
    st->ctx = ctx;
    st->p = p;
    st->ws = ws;
    st->out = out;
    st->warm_on = warm != 0 && (p->flags & GA_FLAG_WARM_START) != 0u;
    if (st->warm_on) start = warm;   /* the unoptimized pose is the previous instant's best */
    for (uint32_t g = 0; g < GA_GENES; ++g) {
        ws->lo[g] = lo[g];
        ws->hi[g] = hi[g];
        out->genes[g] = clamp32(start[g], lo[g], hi[g]);
        if (st->warm_on) st->warm[g] = clamp32(warm[g], lo[g], hi[g]);
    }
    out->terms.com_dev_um[0] = out->terms.com_dev_um[1] = 0;   /* written by GA_FLAG_COM's fitness only */
    out->fitness_um = fit(ctx, out->genes, &out->terms);
    out->ref_fitness_um = out->fitness_um;
    out->evals = 1u;
    out->gens_run = 0u;
    out->skipped = 0u;
    if (p->gate_um >= 0 && out->terms.zmp_err_um <= p->gate_um) {
        out->skipped = 1u;
        return 0;
    }
    ws->rng = ga_rng_seed(seed);
    st->phase = 0u;
    st->i = 0u;
    st->cur = 0u;
    return 0;
}

/* the next pair of children of generation st->gen: selection, crossover, mutation, and the
 * parents' fitness for a child equal to a parent (no evaluation) */
static void make_pair(ga_run_t *st)
{
    const ga_params_t *p = st->p;
    ga_workspace_t *ws = st->ws;
    const uint32_t pop = p->pop, cur = st->cur;
    const int32_t *lo = ws->lo, *hi = ws->hi;
    const uint32_t g0 = (p->flags & GA_FLAG_IK) != 0u ? (uint32_t)GA_GENE_HIP_X : 0u;   /* first searched gene */
    uint32_t a = tournament(&ws->rng, ws->fit[cur], pop);
    uint32_t b = tournament(&ws->rng, ws->fit[cur], pop);
    int32_t (*c)[GA_GENES] = st->c;
    st->fc[0] = ws->fit[cur][a];
    st->fc[1] = ws->fit[cur][b];
    int dirty[2] = { 0, 0 };
    const int32_t *p1 = ws->genes[cur][a];
    const int32_t *p2 = ws->genes[cur][b];
    if ((ga_rng_next(&ws->rng) >> 16) < p->pc_q16) {
        for (uint32_t g = 0; g < g0; ++g) {   /* IK mode: joint genes unused, passed on */
            c[0][g] = p2[g];
            c[1][g] = p1[g];
        }
        for (uint32_t g = g0; g < GA_GENES; ++g) {
            int64_t d = (int64_t)p1[g] - p2[g];
            int64_t w = (d * (int64_t)p->lambda_q16 + 32768) >> 16;
            c[0][g] = clamp32((int64_t)p2[g] + w, lo[g], hi[g]);   /* l p1 + (1-l) p2 */
            c[1][g] = clamp32((int64_t)p1[g] - w, lo[g], hi[g]);   /* (1-l) p1 + l p2 */
        }
        dirty[0] = dirty[1] = 1;
    } else {
        for (uint32_t g = 0; g < GA_GENES; ++g) {
            c[0][g] = p1[g];
            c[1][g] = p2[g];
        }
    }
    for (uint32_t k = 0; k < 2u; ++k) {
        dirty[k] |= mutate(&ws->rng, p, lo, hi, st->gen, c[k]);
        /* a child equal to a parent (identical parents, a crossover or mutation that
         * lands on a parent, e.g. at a band edge) keeps that parent's fitness: the
         * fitness is deterministic, so this saves an evaluation and changes nothing */
        if (dirty[k] && genes_equal(c[k], p1, g0)) {
            st->fc[k] = ws->fit[cur][a];
            dirty[k] = 0;
        } else if (dirty[k] && genes_equal(c[k], p2, g0)) {
            st->fc[k] = ws->fit[cur][b];
            dirty[k] = 0;
        }
        st->dirty[k] = (uint8_t)dirty[k];
    }
    st->k = 0u;
    st->pending = 1u;
}

int ga_run_step(ga_run_t *st, uint32_t max_evals)
{
    if (st->phase == 2u) return 1;
    const ga_params_t *p = st->p;
    ga_workspace_t *ws = st->ws;
    ga_result_t *out = st->out;
    const uint32_t pop = p->pop;
    const int32_t *lo = ws->lo, *hi = ws->hi;
    uint32_t used = 0u;
    ga_terms_t t;
    t.com_dev_um[0] = t.com_dev_um[1] = 0;   /* written by GA_FLAG_COM's fitness only */
    if (st->phase == 0u) {
        /* initial population: uniform in the bands (already within the joint limits) */
        while (st->i < pop) {
            if (used >= max_evals) return 0;
            const uint32_t i = st->i;
            int32_t *c = ws->genes[0][i];
            if (i == 0u && st->warm_on) {
                for (uint32_t g = 0; g < GA_GENES; ++g) c[g] = st->warm[g];
            } else if ((p->flags & GA_FLAG_IK) != 0u) {   /* joints follow from the hip */
                for (uint32_t g = 0; g < GA_GENES; ++g)
                    c[g] = g < GA_GENE_HIP_X ? out->genes[g] : ga_rng_range(&ws->rng, lo[g], hi[g]);
            } else {
                for (uint32_t g = 0; g < GA_GENES; ++g) c[g] = ga_rng_range(&ws->rng, lo[g], hi[g]);
            }
            ws->fit[0][i] = st->fit(st->ctx, c, &t);
            used++;
            out->evals++;
            keep_if_better(out, c, ws->fit[0][i], &t);
            st->i++;
        }
        out->gens_run = 1u;
        st->phase = 1u;
        st->gen = 1u;
        st->gen_open = 0u;
        st->pending = 0u;
    }
    for (;;) {
        if (!st->gen_open) {
            if (st->gen >= p->gens || (p->conv_q16 != 0u && converged(ws->fit[st->cur], pop, p->conv_q16))) {
                st->phase = 2u;
                return 1;
            }
            const uint32_t cur = st->cur, nxt = cur ^ 1u;
            st->n = 0u;
            if ((p->flags & GA_FLAG_ELITISM) != 0u) {
                uint32_t b = 0u;
                for (uint32_t i = 1; i < pop; ++i) {
                    if (ws->fit[cur][i] < ws->fit[cur][b]) b = i;
                }
                for (uint32_t g = 0; g < GA_GENES; ++g) ws->genes[nxt][0][g] = ws->genes[cur][b][g];
                ws->fit[nxt][0] = ws->fit[cur][b];
                st->n = 1u;
            }
            st->gen_open = 1u;
            st->pending = 0u;
        }
        const uint32_t nxt = st->cur ^ 1u;
        if (!st->pending) {
            if (st->n >= pop) {   /* generation complete */
                st->cur = (uint8_t)nxt;
                out->gens_run++;
                st->gen++;
                st->gen_open = 0u;
                continue;
            }
            make_pair(st);
        }
        while (st->k < 2u && st->n < pop) {
            const uint32_t k = st->k;
            if (st->dirty[k] && used >= max_evals) return 0;
            int32_t *dst = ws->genes[nxt][st->n];
            for (uint32_t g = 0; g < GA_GENES; ++g) dst[g] = st->c[k][g];
            if (st->dirty[k]) {
                st->fc[k] = st->fit(st->ctx, dst, &t);
                used++;
                out->evals++;
                keep_if_better(out, dst, st->fc[k], &t);
            }
            ws->fit[nxt][st->n] = st->fc[k];
            st->k++;
            st->n++;
        }
        st->pending = 0u;
    }
}

int ga_run_custom(ga_fitness_fn fit, const void *ctx, const ga_params_t *p, uint32_t seed,
                  const int32_t lo[GA_GENES], const int32_t hi[GA_GENES],
                  const int32_t start[GA_GENES], const int32_t *warm, ga_workspace_t *ws,
                  ga_result_t *out)
{
    ga_run_t st;
    if (ga_run_begin(&st, fit, ctx, p, seed, lo, hi, start, warm, ws, out) != 0) return -1;
    (void)ga_run_step(&st, GA_STEP_ALL);
    return 0;
}

static int32_t model_fitness(const void *ctx, const int32_t genes[GA_GENES], ga_terms_t *terms)
{
    const ga_model_ctx_t *m = (const ga_model_ctx_t *)ctx;
    return ga_fitness(m->ref, m->p, genes, terms);
}

int ga_instant_begin(ga_run_t *st, const ga_instant_ref_t *ref, const ga_params_t *p, uint32_t seed,
                     const int32_t *warm, ga_workspace_t *ws, ga_result_t *out)
{
    st->phase = 2u;
    st->p = p;
    st->out = out;
    if (ga_params_check(p) != 0) return -1;
    int32_t lo[GA_GENES], hi[GA_GENES], start[GA_GENES];
    ga_gene_ranges(ref, p, lo, hi);
    if (p->track_um != 0 && warm != 0) {   /* tracking band around the warm hip */
        for (uint32_t g = GA_GENE_HIP_X; g < GA_GENES; ++g) {
            int32_t w = clamp32(warm[g], lo[g], hi[g]);
            if ((int64_t)w - p->track_um > lo[g]) lo[g] = w - p->track_um;
            if ((int64_t)w + p->track_um < hi[g]) hi[g] = w + p->track_um;
        }
    }
    ga_reference_genes(ref, lo, hi, start);
    st->r = *ref;
    st->r.has_prev = 0u;
    if (warm != 0 && p->w_smooth_q16 != 0u) {
        st->r.has_prev = 1u;
        st->r.prev_hip_um = (vec3_um_t){ warm[GA_GENE_HIP_X], warm[GA_GENE_HIP_Y], warm[GA_GENE_HIP_Z] };
    }
    st->mctx.ref = &st->r;
    st->mctx.p = p;
    return ga_run_begin(st, model_fitness, &st->mctx, p, seed, lo, hi, start, warm, ws, out);
}

void ga_instant_finish(ga_run_t *st)
{
    const ga_params_t *p = st->p;
    ga_result_t *out = st->out;
    if ((p->flags & GA_FLAG_IK) != 0u) {   /* report the joints the hip implies */
        const vec3_um_t hip = { out->genes[GA_GENE_HIP_X], out->genes[GA_GENE_HIP_Y], out->genes[GA_GENE_HIP_Z] };
        uint32_t q[2][MODEL_JOINTS];
        ga_ik_legs_limited(&st->r, p, &hip, q[MODEL_RIGHT], q[MODEL_LEFT]);
        for (uint32_t side = 0; side < 2u; ++side)
            for (uint32_t j = 0; j < 4u; ++j) out->genes[side * 4u + j] = (int32_t)q[side][j];
    }
}

int ga_run_instant(const ga_instant_ref_t *ref, const ga_params_t *p, uint32_t seed,
                   const int32_t *warm, ga_workspace_t *ws, ga_result_t *out)
{
    ga_run_t st;
    if (ga_instant_begin(&st, ref, p, seed, warm, ws, out) != 0) return -1;
    (void)ga_run_step(&st, GA_STEP_ALL);
    ga_instant_finish(&st);
    return 0;
}

const int32_t *ga_link_previous(const ga_params_t *p, const int32_t *prev, const int32_t *prev2,
                                ga_instant_ref_t *r, int32_t warm[GA_GENES])
{
    r->has_prev_q = 0u;
    if (prev == 0) return 0;
    if (p->max_step_bam != 0u) {   /* joint-rate limit from the previous instant */
        r->has_prev_q = 1u;
        for (uint32_t g = 0; g < GA_JOINT_GENES; ++g) r->prev_q_bam[g] = prev[g];
    }
    if ((p->flags & GA_FLAG_PREDICT) == 0u || prev2 == 0) return prev;
    for (uint32_t g = 0; g < GA_GENES; ++g)   /* constant-velocity guess */
        warm[g] = clamp32(2 * (int64_t)prev[g] - prev2[g], INT32_MIN, INT32_MAX);
    return warm;
}

void ga_link_com(const int32_t *dev1, const int32_t *dev2, ga_instant_ref_t *r)
{
    if (dev2 == 0) dev2 = dev1;   /* the second instant: the first pose held before it */
    for (uint32_t k = 0; k < 2u; ++k) {
        r->prev_dev_um[0][k] = dev1 != 0 ? dev1[k] : 0;   /* the first: at rest on the target */
        r->prev_dev_um[1][k] = dev2 != 0 ? dev2[k] : 0;
    }
}

void ga_com_target(const vec3_um_t *hip_um, const vec3_um_t foot_um[2], int32_t target_um[2])
{
    uint32_t q[2][MODEL_JOINTS];
    model_pose_t pose;
    ga_leg_ik(MODEL_RIGHT, hip_um, &foot_um[MODEL_RIGHT], q[MODEL_RIGHT]);
    ga_leg_ik(MODEL_LEFT, hip_um, &foot_um[MODEL_LEFT], q[MODEL_LEFT]);
    model_pose(q[MODEL_RIGHT], q[MODEL_LEFT], hip_um, &pose);
    target_um[0] = pose.com.x;
    target_um[1] = pose.com.y;
}

int ga_replan(const ga_instant_ref_t *refs, uint16_t n, uint16_t first, uint16_t count,
              const ga_params_t *p, uint32_t run_seed, ga_workspace_t *ws, ga_result_t *results)
{
    if (ga_params_check(p) != 0 || (uint32_t)first + count > n) return -1;
    for (uint32_t i = first; i < (uint32_t)first + count; ++i) {
        ga_instant_ref_t r = refs[i];
        int32_t pred[GA_GENES];
        const int32_t *warm = ga_link_previous(p, i > 0u ? results[i - 1u].genes : 0,
                                               i > 1u ? results[i - 2u].genes : 0, &r, pred);
        if ((p->flags & GA_FLAG_COM) != 0u)
            ga_link_com(i > 0u ? results[i - 1u].terms.com_dev_um : 0, i > 1u ? results[i - 2u].terms.com_dev_um : 0, &r);
        if (ga_run_instant(&r, p, ga_instant_seed(run_seed, i), warm, ws, &results[i]) != 0)
            return -1;
    }
    return (int)count;
}

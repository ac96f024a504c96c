/* gait: the gait reference generator (spec section 2) in fixed point, sample by sample.
 *
 * For a parameter set (gait_params_t, see gait_params.h; it must have passed
 * gait_params_check) and a sample index, gait_sample_at() gives everything the optimizer starts
 * from at that instant: hip position/velocity/acceleration, both feet, the support, the ZMP
 * reference, the support polygon and the human joint references mapped to robot joint angles.
 * With hip_mode 1 the hip x, y are the cart-table hip (the CoM whose cart-table ZMP is the ZMP
 * reference, docs/gait.md "Cart-table hip"), computed per sample from the ZMP reference around it.
 * No arrays over the walk are needed: the firmware plans step by step.
 *
 * Time line (identical to host/marcha/gait/reference.py, documented in docs/gait.md):
 *   samples n = 0 .. gait_sample_count()-1 at t = n * dt, dt = T / samples_per_step (us);
 *   n < S0 = Tsd/dt: the standing start phase (both feet at x = 0, ZMP moving from the centre
 *   to the first support footprint); then k steps of N = samples_per_step samples: single support
 *   (Tss) then double support (Tsd); step j is supported by the right foot when j is even; the
 *   last sample (step k-1, i = N) is the final standing instant.
 *
 * Units: um, us, um/s, um/s^2, joint angles bam32 (uint32, 2^32 = one turn), polynomials Q30.
 * No heap, no float, no double. */
#ifndef GAIT_H
#define GAIT_H

#include <stdint.h>

#include "gait_params.h"
#include "robot_model.h"

#ifdef __cplusplus
extern "C" {
#endif

#define GAIT_POLY_MAX 8            /* vertices of a support polygon (hull of two rectangles) */
#define GAIT_HUMAN_JOINTS 4        /* hip adduction, hip flexion, knee flexion, ankle dorsiflexion */

typedef enum { GAIT_PHASE_START = 0, GAIT_PHASE_SINGLE = 1, GAIT_PHASE_DOUBLE = 2, GAIT_PHASE_END = 3 } gait_phase_t;

/* bit mask of the supporting feet */
#define GAIT_SUPPORT_RIGHT 1u
#define GAIT_SUPPORT_LEFT 2u
#define GAIT_SUPPORT_BOTH 3u

typedef struct {
    uint32_t n;                           /* global sample index */
    int32_t t_us;                         /* walk time n * dt */
    int16_t step;                         /* 0..k-1, -1 = start phase */
    uint16_t i;                           /* sample within the step (or the start phase) */
    uint8_t phase;                        /* gait_phase_t */
    uint8_t support;                      /* GAIT_SUPPORT_* */
    vec3_um_t hip;                        /* hip (pelvis centre) reference, um */
    vec3_um_t hip_vel;                    /* um/s */
    vec3_um_t hip_acc;                    /* um/s^2 (the CoM acceleration of the cart-table ZMP) */
    vec3_um_t foot[2];                    /* sole point references by model_side_t, um */
    int32_t zmp_um[2];                    /* ZMP reference x, y */
    uint8_t poly_n;                       /* support polygon: counter-clockwise vertices, um */
    int32_t poly_um[GAIT_POLY_MAX][2];
    uint32_t phase_human[2];              /* human gait phase of the right / left leg, 2^32 = one cycle */
    uint32_t q_bam[2][MODEL_JOINTS];      /* human joint references mapped to q1..q5 (q5 = 0), by side */
} gait_sample_t;

/* ---------------------------------------------------------------- footsteps (docs/gait.md "Footsteps")
 * A walk of k steps places k + 2 feet: placement -1 the other foot at the start (beside the first
 * support foot), placement j = 0..k-1 the support foot of step j (the right foot when j is even),
 * placement k where the last swing lands (beside placement k-1). Coordinates: the unrolled plane,
 * each footprint placed from the one before in the pelvis's frame (um). turn_bam: the pivot of the
 * double support that ends step j, about placement j + 1 (signed bam32, + left; 0 for step k - 1):
 * the trailing foot moves on the circle about it by turn x (3w^2 - 2w^3), w the fraction of the
 * double support (marcha.gait.footsteps). */
typedef struct {
    int32_t x_um, y_um;          /* the footprint's sole point, unrolled plane */
    int32_t turn_bam;            /* the pivot of the double support that ends this step */
    int16_t fwd_mm, lat_mm;      /* the step's command: the next footprint's forward and lateral travel */
} gait_footstep_t;

/* a step's command (marcha.gait.ring.Cmd): forward and lateral travel mm, the pivot centi-degrees */
typedef struct {
    int16_t fwd_mm, lat_mm, turn_cdeg;
} gait_cmd_t;

#define GAIT_RING_N 16u          /* placements a ring holds (a power of two) */
#define GAIT_K_OPEN 0x7FFFFFFF   /* a walk whose end is not placed yet */

/* A footstep ring: placements lo..hi (hi - lo < GAIT_RING_N) at fs[(j + 1) % GAIT_RING_N]; k the
 * walk's steps (GAIT_K_OPEN: no end yet); gen counts the changes (the cart-table memo's key: any
 * change of a placement, of k or of lo..hi must increase it); target the command the next placements
 * move towards, by at most change per step (gait_ring_*). */
typedef struct {
    gait_footstep_t fs[GAIT_RING_N];
    int32_t lo, hi;
    int32_t k;
    uint32_t gen;
    gait_cmd_t target, change;
} gait_ring_t;

/* The commanded walk on a ring (docs/firmware.md "Commanded walking"; twin marcha.gait.ring):
 * gait_ring_start: standing (placement -1 = (0, +Lcp), 0 = (0, -Lcp)), an open walk, step 0's command
 * the first change from standing towards target; gait_ring_extend: place up to placement upto (each from
 * the one before by its step's command, the next command moving towards the target; at most the walk's
 * end and GAIT_RING_N placements from lo; returns hi); gait_ring_release: forget the placements below lo;
 * gait_ring_command: a command from step from on (its command the first to follow target; stop: from is
 * the last step, its command 0, the end placed beside); -1 when from is not in lo + 1 .. k - 1 or the ring
 * cannot hold the steps up to it, and nothing changes. Every change increases gen. */
void gait_ring_start(gait_ring_t *r, const gait_params_t *p, const gait_cmd_t *target, const gait_cmd_t *change);
int32_t gait_ring_extend(gait_ring_t *r, const gait_params_t *p, int32_t upto);
void gait_ring_release(gait_ring_t *r, int32_t lo);
int gait_ring_command(gait_ring_t *r, const gait_params_t *p, const gait_cmd_t *target, int32_t from, int stop);
/* a pivot in centi-degrees as signed bam32, and back (exact within a half turn, -18000..18000) */
int32_t gait_turn_bam(int16_t cdeg);
int16_t gait_turn_cdeg(int32_t bam);
/* The first step whose command no planned window up to sample last can see, with the hip correction's
 * iterations correct ([ga] correct): S0 + j N reaches past their poses (the window's samples, the hip
 * correction's first range I (P + 1) + 1 further) and S0 + j N + Nss past the ZMP reference those poses'
 * cart-table hip reads (K + 1 further): a command changes the feet from its step's start, the ZMP
 * reference from its double support's (docs/firmware.md "Commanded walking") */
int32_t gait_walk_first_changeable(const gait_params_t *p, uint32_t last_sample, uint8_t correct_iterations);
/* the commands the parameters' reach allows (rule HC_REACH with the footprint advance and the lead
 * foot's lateral offset, the lateral range at the forward command fwd_mm), within the static ranges
 * stat (fwd_min_mm .. fwd_max_mm, lat_max_mm, turn_max_cdeg; the message's) */
typedef struct {
    int16_t fwd_min_mm, fwd_max_mm, lat_max_mm, turn_max_cdeg;
} gait_walk_limits_t;
void gait_walk_limits(const gait_params_t *p, int16_t fwd_mm, const gait_walk_limits_t *stat, gait_walk_limits_t *out);

/* A walk: its parameters and its footprints (ring NULL: the formula's of p, p->k steps). The
 * gait_walk_* functions take it; gait_sample_at(p, ...) is the walk of p's formula. */
typedef struct {
    const gait_params_t *p;
    const gait_ring_t *ring;
} gait_walk_t;

/* Cart-table hip (hip_mode 1, docs/gait.md "Cart-table hip"): the ZMP reference convolved with
 * the normalized kernel r^|k|, k = -K..K, on the sample grid; K counts the weights r^k >= 2^-16
 * (GAIT_CT_W_MIN_Q30), at most GAIT_CT_K_MAX (marcha.gait.reference CT_W_MIN, CT_K_MAX). */
#define GAIT_CT_K_MAX 512
#define GAIT_CT_W_MIN_Q30 (1 << 14)

/* The kernel of a parameter set: returns its decay r (Q30, r = 1 + b/2 - sqrt(b + b^2/4),
 * b = g dt^2 / Zc) and, when k_out is not NULL, its half-width K (marcha.gait.reference.cart_table_kernel). */
int32_t gait_ct_kernel(const gait_params_t *p, uint16_t *k_out);

/* human joint table (generated from host/marcha/data/human_gait_schwartz2008_free.csv, flash):
 * GAIT_HUMAN_ROWS rows at equal phase steps from 0 % (right heel strike), signed bam32,
 * columns hip adduction, hip flexion, knee flexion, ankle dorsiflexion (human conventions). */
#define GAIT_HUMAN_ROWS 50
extern const int32_t GAIT_HUMAN_BAM[GAIT_HUMAN_ROWS][GAIT_HUMAN_JOINTS];

/* Q5(u) = 10u^3 - 15u^4 + 6u^5 and its first and second derivatives at u (Q30, 0..2^30). */
void gait_q5_q30(int32_t u_q30, int64_t out_q30[3]);

/* samples of the start phase (S0), per step (N) and in the whole walk (S0 + k*N + 1) */
uint32_t gait_start_samples(const gait_params_t *p);
uint32_t gait_sample_count(const gait_params_t *p);
int32_t gait_sample_period_us(const gait_params_t *p);

/* All references at sample n. Returns 0, or -1 when n >= gait_sample_count(p) or p is unusable
 * (zero period or samples); *out is then unchanged. With hip_mode 1 the hip x, y, their velocity
 * and acceleration are the cart-table hip (a sum over 2K + 3 samples' ZMP references, and K + 1
 * more per end of the walk within K + 1 samples of it); hip z and everything else are the same
 * in both modes. */
int gait_sample_at(const gait_params_t *p, uint32_t n, gait_sample_t *out);

/* The part of gait_sample_at that does not depend on the hip's x, y: n, t_us, step, i, phase,
 * support, the feet, hip z and the ZMP reference (with hip_mode 1's rest shifts), each the value
 * gait_sample_at gives. Not set: hip x, y and their velocity and acceleration (hip_mode 1: not the
 * cart-table hip's), poly_n = 0 (no polygon), phase_human and q_bam. For a caller that places the
 * hip itself (the windowed hip correction's later iterations). Returns as gait_sample_at. */
int gait_sample_base_at(const gait_params_t *p, uint32_t n, gait_sample_t *out);

/* The walk versions: the samples of a walk's footprints (gait_sample_at is the formula's walk).
 * gait_walk_sample_count: S0 + k N + 1, or UINT32_MAX for an open ring (no end: no final sample).
 * A sample whose cart-table sums reach a placement outside the ring's lo..hi reads the ring slot
 * that placement maps to: the caller keeps the ring placed over the samples' reach. */
uint32_t gait_walk_sample_count(const gait_walk_t *w);
int gait_walk_sample_at(const gait_walk_t *w, uint32_t n, gait_sample_t *out);
int gait_walk_sample_base_at(const gait_walk_t *w, uint32_t n, gait_sample_t *out);

/* The same addressed by step (0..k-1) and sample in the step (0..N-1; N only for the last step,
 * the final standing instant). The start phase is reached through gait_sample_at. */
int gait_sample(const gait_params_t *p, uint16_t step_index, uint16_t sample_index, gait_sample_t *out);

/* Human gait phase of both legs at walk time t_us, and the mapped joint angles (both legs). */
void gait_joint_refs(const gait_params_t *p, int32_t t_us, uint32_t phase[2], uint32_t q_bam[2][MODEL_JOINTS]);

/* Human joint angles (signed bam32, human conventions) at gait phase (2^32 = one cycle). */
void gait_human_angles(uint32_t phase, int32_t h_bam[GAIT_HUMAN_JOINTS]);

/* Counter-clockwise convex hull (monotone chain, collinear points dropped) of up to
 * GAIT_POLY_MAX points; returns the vertex count. Same algorithm as marcha.gait.polygon.convex_hull. */
uint8_t gait_convex_hull(const int32_t pts[][2], uint8_t n, int32_t hull[GAIT_POLY_MAX][2]);

/* 1 when (x, y) is inside the counter-clockwise convex polygon or on its edge, else 0. */
int gait_inside_polygon(const int32_t poly[][2], uint8_t n, int32_t x_um, int32_t y_um);

#ifdef __cplusplus
}
#endif

#endif /* GAIT_H */

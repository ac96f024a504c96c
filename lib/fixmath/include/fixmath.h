/* fixmath: integer arithmetic for a Cortex-M4 without FPU.
 *
 * Conventions used across marcha's C libraries:
 *   - angles: uint32_t binary angles ("bam32"), 2^32 = one turn, wraps naturally;
 *     a signed angle is the same bits read as int32_t.
 *   - trigonometric values and rotations: int32_t Q30 (1.0 = 2^30).
 *   - lengths: int32_t micrometres (suffix _um).
 * Products use 32x32->64 multiplies (one SMULL on the M4); nothing here uses float or double.
 */
#ifndef FIXMATH_H
#define FIXMATH_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define FX_Q30_ONE ((int32_t)1 << 30)
#define FX_SIN_TABLE_BITS 10
#define FX_SIN_TABLE_SIZE (1u << FX_SIN_TABLE_BITS)

/* bam32 of a quarter and half turn */
#define FX_BAM_90 0x40000000u
#define FX_BAM_180 0x80000000u

/* generated table: sin(2*pi*i/FX_SIN_TABLE_SIZE) in Q30, i = 0..FX_SIN_TABLE_SIZE */
extern const int32_t fx_sin_table_q30[FX_SIN_TABLE_SIZE + 1];

/* sin and cos of a bam32 angle, Q30, table with linear interpolation (|error| < 5e-6) */
int32_t fx_sin_q30(uint32_t angle_bam);
static inline int32_t fx_cos_q30(uint32_t angle_bam) { return fx_sin_q30(angle_bam + FX_BAM_90); }
/* both at once, bit-identical to fx_sin_q30 / fx_cos_q30 */
void fx_sincos_q30(uint32_t angle_bam, int32_t *sin_q30, int32_t *cos_q30);

/* generated table: atan(i / FX_ATAN_TABLE_SIZE) as bam32, i = 0..FX_ATAN_TABLE_SIZE (0..45 deg) */
#define FX_ATAN_TABLE_BITS 10
#define FX_ATAN_TABLE_SIZE (1u << FX_ATAN_TABLE_BITS)
extern const uint32_t fx_atan_table_bam[FX_ATAN_TABLE_SIZE + 1];

/* atan2(y, x) as bam32 (any int64 inputs; atan2(0, 0) = 0), within 1e-7 rad: octant
 * reduction, one Newton reciprocal (no division instruction), table with interpolation */
uint32_t fx_atan2_bam(int64_t y, int64_t x);

/* a * b / 2^30 rounded to nearest; b is Q30, a any scale */
static inline int32_t fx_mul_q30(int32_t a, int32_t b)
{
    return (int32_t)(((int64_t)a * b + ((int64_t)1 << 29)) >> 30);
}

/* floor(sqrt(x)) */
uint32_t fx_isqrt32(uint32_t x);
uint32_t fx_isqrt64(uint64_t x);

/* Euclidean norm of a 2-D / 3-D integer vector, same unit as the components (floor) */
uint32_t fx_norm2(int32_t x, int32_t y);
uint32_t fx_norm3(int32_t x, int32_t y, int32_t z);

#ifdef __cplusplus
}
#endif

#endif /* FIXMATH_H */

#include "fixmath.h"

/* Table index and interpolation weight of a bam32 angle: the top FX_SIN_TABLE_BITS bits index
 * the table, all remaining bits interpolate (using every bit keeps sin(-x) = -sin(x) to one
 * LSB, which the leg mirror test needs). */
#define FX_FRAC_BITS (32u - FX_SIN_TABLE_BITS)

static int32_t sin_interp(uint32_t angle_bam)
{
    uint32_t i = angle_bam >> FX_FRAC_BITS;
    int64_t frac = (int64_t)(angle_bam & ((1u << FX_FRAC_BITS) - 1u));
    int32_t a = fx_sin_table_q30[i];
    int32_t b = fx_sin_table_q30[i + 1u];
    return a + (int32_t)(((int64_t)(b - a) * frac + ((int64_t)1 << (FX_FRAC_BITS - 1u))) >> FX_FRAC_BITS);
}

int32_t fx_sin_q30(uint32_t angle_bam) { return sin_interp(angle_bam); }

void fx_sincos_q30(uint32_t angle_bam, int32_t *sin_q30, int32_t *cos_q30)
{
    /* the same two interpolations as fx_sin_q30 and fx_cos_q30, in one call (the kinematics
     * needs both of every angle; one call saves the second call's overhead) */
    *sin_q30 = sin_interp(angle_bam);
    *cos_q30 = sin_interp(angle_bam + FX_BAM_90);
}

/* Exact floor square roots by Newton's method instead of bit by bit: the M4 divides in one
 * instruction (UDIV, 2-12 cycles), so a normalised linear seed and two Newton steps (relative
 * error 3 % -> 5e-4 -> 1e-7) plus a +-1 correction cost ~25 instructions instead of ~130. */

/* floor(sqrt(m)) within +-1 for m in [2^30, 2^32): result in [2^15, 2^16) */
static uint32_t sqrt_norm32(uint32_t m)
{
    /* chord of sqrt on [1/4, 1) shifted to halve the worst error: sqrt(t) ~ (2t + 1.0625)/3 */
    uint32_t s = (uint32_t)(((uint64_t)m * 43691u) >> 32) + 23211u; /* 2^16 (2t/3 + 0.354), t = m/2^32 */
    s = (s + m / s) >> 1;
    s = (s + m / s) >> 1;
    return s;
}

/* exact floor from an estimate within a few units */
static uint32_t sqrt_fix(uint64_t x, uint32_t r)
{
    while ((uint64_t)r * r > x) {
        --r;
    }
    while (r != 0xFFFFFFFFu && (uint64_t)(r + 1u) * (r + 1u) <= x) {
        ++r;
    }
    return r;
}

uint32_t fx_isqrt32(uint32_t x)
{
    if (x == 0u) {
        return 0u;
    }
    uint32_t k = (uint32_t)__builtin_clz(x) & ~1u; /* even shift: m = x * 4^(k/2) in [2^30, 2^32) */
    uint32_t r = sqrt_norm32(x << k) >> (k >> 1);
    return sqrt_fix(x, r);
}

uint32_t fx_isqrt64(uint64_t x)
{
    if (x <= 0xFFFFFFFFull) {
        return fx_isqrt32((uint32_t)x);
    }
    /* x = y * 4^k + rest with y in [2^30, 2^32): s = isqrt(y), r0 = s * 2^k <= sqrt(x) within
     * 2^k; one Newton step from r0, r0 + (x - r0^2) / (2 r0), needs only a 32-bit division
     * because (x - r0^2) / 2^(k+1) < 2^32 and r0 / 2^k = s */
    uint32_t k = (33u - (uint32_t)__builtin_clzll(x)) >> 1;   /* x >> 2k has 31 or 32 bits */
    uint32_t y = (uint32_t)(x >> (2u * k));
    uint32_t s = sqrt_fix(y, sqrt_norm32(y));
    uint64_t r0 = (uint64_t)s << k;
    uint64_t d = x - r0 * r0;
    uint32_t q = (uint32_t)(d >> (k + 1u)) / s;                 /* 32-bit UDIV, q < 2^17 */
    uint64_t r = r0 + q;
    return sqrt_fix(x, r > 0xFFFFFFFFull ? 0xFFFFFFFFu : (uint32_t)r);
}

uint32_t fx_norm2(int32_t x, int32_t y)
{
    return fx_isqrt64((uint64_t)((int64_t)x * x) + (uint64_t)((int64_t)y * y));
}

uint32_t fx_norm3(int32_t x, int32_t y, int32_t z)
{
    return fx_isqrt64((uint64_t)((int64_t)x * x) + (uint64_t)((int64_t)y * y) +
                      (uint64_t)((int64_t)z * z));
}

/* atan2 without CORDIC: the M4 has no 64/32 divide, and a bit-serial CORDIC on 64-bit values
 * costs ~1,400 instructions, so the ratio min/max comes from a Newton reciprocal (a 16-bit seed
 * by one 32-bit UDIV, then one step of r <- r (2 - d r): relative error 5e-5 -> 3e-9) and its
 * arctangent from a 1024-interval table. */
uint32_t fx_atan2_bam(int64_t y, int64_t x)
{
    if (x == 0 && y == 0) {
        return 0u;
    }
    const uint64_t ax = x < 0 ? (uint64_t)0u - (uint64_t)x : (uint64_t)x;
    const uint64_t ay = y < 0 ? (uint64_t)0u - (uint64_t)y : (uint64_t)y;
    const int swap = ay > ax; /* second octant: atan(x/y) = 90 deg - atan(y/x) */
    const uint64_t n = swap ? ax : ay, d = swap ? ay : ax; /* 0 <= n <= d, d > 0 */
    uint32_t dd, nn; /* d' = dd / 2^32 in [1/2, 1) and n scaled alike */
    if ((d >> 32) == 0u) { /* 32-bit operands (um, Q30): 32-bit shifts only */
        const uint32_t k = (uint32_t)__builtin_clz((uint32_t)d);
        dd = (uint32_t)d << k;
        nn = (uint32_t)n << k;
    } else {
        const uint32_t k = (uint32_t)__builtin_clz((uint32_t)(d >> 32)); /* 0..31 */
        dd = (uint32_t)((d << k) >> 32);
        nn = (uint32_t)((n << k) >> 32);
    }
    /* seed 1/d' in Q30 by one 32-bit UDIV (2^46 / (dd >> 16), relative error < 5e-5, at most 2^31
     * since dd >= 2^31) instead of a shift-only seed and two more Newton steps; one Newton step
     * r <- r (2 - d' r) then leaves 3e-9 (it converges from below, so n/d stays <= 1) */
    uint32_t r = (0xFFFFFFFFu / (dd >> 16)) << 14;
    const uint32_t p = (uint32_t)(((uint64_t)dd * r) >> 32); /* d' r, Q30 */
    r = (uint32_t)(((uint64_t)r * ((1u << 31) - p)) >> 30);
    uint64_t t = ((uint64_t)nn * r) >> 30; /* n / d, Q32, in [0, 1] */
    if (t > 0xFFFFFFFFu) {
        t = 0xFFFFFFFFu;
    }
    const uint32_t frac_bits = 32u - FX_ATAN_TABLE_BITS;
    const uint32_t i = (uint32_t)t >> frac_bits;
    const int64_t frac = (int64_t)((uint32_t)t & ((1u << frac_bits) - 1u));
    const int32_t a0 = (int32_t)fx_atan_table_bam[i];
    const int32_t a1 = (int32_t)fx_atan_table_bam[i + 1u];
    uint32_t a = (uint32_t)(a0 + (int32_t)(((int64_t)(a1 - a0) * frac + ((int64_t)1 << (frac_bits - 1u))) >> frac_bits));
    if (swap) {
        a = FX_BAM_90 - a;
    }
    if (x < 0) {
        a = FX_BAM_180 - a;
    }
    return y < 0 ? (uint32_t)0u - a : a;
}

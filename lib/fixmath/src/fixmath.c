#include "fixmath.h"

int32_t fx_sin_q30(uint32_t angle_bam)
{
    /* the top FX_SIN_TABLE_BITS bits index the table, all remaining bits interpolate
     * (using every bit keeps sin(-x) = -sin(x) to one LSB, which the leg mirror test needs) */
    const uint32_t frac_bits = 32u - FX_SIN_TABLE_BITS;
    uint32_t i = angle_bam >> frac_bits;
    int64_t frac = (int64_t)(angle_bam & ((1u << frac_bits) - 1u));
    int32_t a = fx_sin_table_q30[i];
    int32_t b = fx_sin_table_q30[i + 1u];
    return a + (int32_t)(((int64_t)(b - a) * frac + ((int64_t)1 << (frac_bits - 1u))) >> frac_bits);
}

uint32_t fx_isqrt32(uint32_t x)
{
    uint32_t res = 0u;
    uint32_t bit = 1u << 30;
    while (bit > x) {
        bit >>= 2;
    }
    while (bit != 0u) {
        if (x >= res + bit) {
            x -= res + bit;
            res = (res >> 1) + bit;
        } else {
            res >>= 1;
        }
        bit >>= 2;
    }
    return res;
}

uint32_t fx_isqrt64(uint64_t x)
{
    if (x <= 0xFFFFFFFFull) {
        return fx_isqrt32((uint32_t)x);
    }
    uint64_t res = 0u;
    uint64_t bit = (uint64_t)1 << 62;
    while (bit > x) {
        bit >>= 2;
    }
    while (bit != 0u) {
        if (x >= res + bit) {
            x -= res + bit;
            res = (res >> 1) + bit;
        } else {
            res >>= 1;
        }
        bit >>= 2;
    }
    return (uint32_t)res;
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

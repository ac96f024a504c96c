/* Truncated Fourier smoothing of a periodic trajectory, fixed point. */
#include "gait_optimizer.h"

/* angle of k*i/n turns, bam32 */
static uint32_t turn_bam(uint32_t k, uint32_t i, uint32_t n)
{
    uint32_t m = (uint32_t)(((uint64_t)k * i) % n);
    return (uint32_t)(((uint64_t)m << 32) / n);
}

static int64_t div_round(int64_t a, int64_t b)   /* b > 0 */
{
    return a >= 0 ? (a + b / 2) / b : -((-a + b / 2) / b);
}

int ga_smooth_fourier(const int32_t *x, uint16_t n, uint16_t h, int32_t *y)
{
    if (n < 2u || n > GA_SMOOTH_MAX_N || h > GA_SMOOTH_MAX_H || 2u * (uint32_t)h >= n) return -1;
    int64_t sum = 0;
    for (uint32_t i = 0; i < n; ++i) sum += x[i];
    const int64_t a0 = div_round(sum, n);
    int64_t a[GA_SMOOTH_MAX_H + 1u], b[GA_SMOOTH_MAX_H + 1u];   /* 2/n * sum x cos, 2/n * sum x sin */
    for (uint32_t k = 1; k <= h; ++k) {
        int64_t sc = 0, ss = 0;
        for (uint32_t i = 0; i < n; ++i) {
            uint32_t th = turn_bam(k, i, n);
            sc += ((int64_t)x[i] * fx_cos_q30(th) + ((int64_t)1 << 29)) >> 30;
            ss += ((int64_t)x[i] * fx_sin_q30(th) + ((int64_t)1 << 29)) >> 30;
        }
        a[k] = div_round(2 * sc, n);
        b[k] = div_round(2 * ss, n);
    }
    for (uint32_t i = 0; i < n; ++i) {
        int64_t v = a0;
        for (uint32_t k = 1; k <= h; ++k) {
            uint32_t th = turn_bam(k, i, n);
            v += (a[k] * fx_cos_q30(th) + b[k] * fx_sin_q30(th) + ((int64_t)1 << 29)) >> 30;
        }
        y[i] = v > INT32_MAX ? INT32_MAX : (v < INT32_MIN ? INT32_MIN : (int32_t)v);
    }
    return 0;
}

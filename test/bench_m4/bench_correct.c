/* The played-consistent hip's cost (lib/gait_optimizer ga_hip_correction): one correction of the
 * default gait on 2 steps (the C = Python vector walk SHORT of test/test_hip_correction), whole walk. */
#include "bench.h"

#include "gait_optimizer.h"
#include "vectors/correct_vectors.h"

static int32_t dc[CORRECT_N_SHORT][2], work[CORRECT_N_SHORT][2];

void bench_hip_correction(uint32_t idx)
{
    (void)idx;
    for (uint32_t m = 0; m < CORRECT_N_SHORT; ++m) dc[m][0] = dc[m][1] = 0;
    const int rc = ga_hip_correction(&CORRECT_PARAMS_SHORT, 1u, CORRECT_N_SHORT, dc, work);
    bench_out_n = 0u;
    bench_out[bench_out_n++] = rc;
    bench_out[bench_out_n++] = CORRECT_N_SHORT;
    for (uint32_t m = 0; m < CORRECT_N_SHORT && bench_out_n + 2u <= BENCH_OUT_MAX; m += 5u) {
        bench_out[bench_out_n++] = dc[m][0];
        bench_out[bench_out_n++] = dc[m][1];
    }
}

/* Accuracy over the whole default gait (lib/gait): at every sample the on-target pose, CoM and
 * ZMP of the unoptimized reference (joint references, hip reference and its acceleration), in
 * the bench_accuracy layout, for the runner to compare with the double-precision model. */
#include "bench.h"

#include "gait.h"

static const gait_params_t gait_default = GAIT_PARAMS_DEFAULT_INIT;

uint32_t bench_gait_count(void) { return gait_sample_count(&gait_default); }

void bench_gait_accuracy(uint32_t n)
{
    static gait_sample_t s;
    bench_out_n = 0u;
    if (gait_sample_at(&gait_default, n, &s) != 0) {
        return;
    }
    model_zmp_coeffs_t k;
    vec3_um_t acc = s.hip_acc;
    if (model_zmp_coeffs(&acc, MODEL_ZMP_CORRECTED, &k) != 0) {
        return;
    }
    model_pose_t p;
    model_pose(s.q_bam[MODEL_RIGHT], s.q_bam[MODEL_LEFT], &s.hip, &p);
    int32_t zmp[2];
    model_zmp_apply(&k, &p.com, zmp);
    for (int side = 0; side < 2; ++side) {
        for (int j = 0; j < MODEL_JOINTS; ++j) {
            bench_out[bench_out_n++] = (int32_t)s.q_bam[side][j];
        }
    }
    const vec3_um_t *v3[] = { &s.hip, &acc, &p.sole[0], &p.sole[1], &p.com };
    for (int i = 0; i < 5; ++i) {
        bench_out[bench_out_n++] = v3[i]->x;
        bench_out[bench_out_n++] = v3[i]->y;
        bench_out[bench_out_n++] = v3[i]->z;
    }
    bench_out[bench_out_n++] = zmp[0];
    bench_out[bench_out_n++] = zmp[1];
}

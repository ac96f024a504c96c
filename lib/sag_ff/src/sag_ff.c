/* sag_ff: see sag_ff.h. The arithmetic follows host/marcha/optimize/sag.py step by step; the C = Python
 * vectors of test/test_sag_ff hold the two within a few thousandths of a degree. */
#include "sag_ff.h"

#define SAG_DG_G_PER_MN 10000000   /* (0.1 g) x (um/s^2) per mN: 1e-4 kg x 1e-6 m/s^2 = 1e-10 N */

static int32_t clamp32(int32_t v, int32_t lo, int32_t hi) { return v < lo ? lo : v > hi ? hi : v; }

static int64_t div_round(int64_t n, int64_t d)   /* d > 0, half away from zero */
{
    return n >= 0 ? (n + d / 2) / d : -((-n + d / 2) / d);
}

static int32_t weight_mn(int32_t mass_dg)
{
    return (int32_t)div_round((int64_t)mass_dg * MODEL_G_UM_S2, SAG_DG_G_PER_MN);
}

/* torque (nN m) about a joint axis (Q30) through p of a vertical force f_mn (up: > 0) at c (um) */
static void moment_add(const vec3_um_t *c, const vec3_um_t *p, int32_t f_mn, int64_t m[2])
{
    int64_t dx = (int64_t)c->x - p->x, dy = (int64_t)c->y - p->y;
    /* (dx, dy, dz) x (0, 0, f) = (dy f, -dx f, 0) */
    m[0] += dy * f_mn;
    m[1] -= dx * f_mn;
}

static vec3_um_t clamp_to_sole(int32_t x, int32_t y, const vec3_um_t *sole)
{
    const int32_t hx = MODEL_SOLE_LENGTH_UM / 2, hy = MODEL_SOLE_WIDTH_UM / 2;
    vec3_um_t r = { clamp32(x, sole->x - hx, sole->x + hx), clamp32(y, sole->y - hy, sole->y + hy), sole->z };
    return r;
}

static void leg_torques(model_side_t side, const uint32_t q[MODEL_JOINTS], const vec3_um_t *hip,
                        const model_pose_t *pose, const vec3_um_t *cop, int32_t load_mn, int64_t tau[MODEL_JOINTS])
{
    model_frame_t f[MODEL_FRAMES];
    model_leg_frames(side, q, hip, f);
    uint8_t j = 0;
    for (uint8_t k = 0; k < MODEL_DH_ROWS && j < MODEL_JOINTS; k++) {
        if (MODEL_DH[k].joint != j + 1u) continue;
        /* joint j + 1 turns about the z axis of the frame before its row (frame k) */
        const vec3_um_t *p = &f[k].o;
        int64_t m[2] = { 0, 0 };
        for (uint8_t l = 0; l < MODEL_LEG_LINKS; l++)
            if (MODEL_LINKS[l].after_row >= k + 1u)
                moment_add(&pose->centre[1u + (uint8_t)side * MODEL_LEG_LINKS + l], p,
                           -weight_mn(MODEL_MASS_DG[1u + (uint8_t)side * MODEL_LEG_LINKS + l]), m);
        if (load_mn > 0) moment_add(cop, p, load_mn, m);
        const int64_t ax = f[k].r[0][2] >> 10, ay = f[k].r[1][2] >> 10;   /* Q20 */
        tau[j] = -div_round(m[0] * ax + m[1] * ay, (int64_t)1 << 20);
        j++;
    }
}

void sag_ff_torques(const uint32_t q_right_bam[MODEL_JOINTS], const uint32_t q_left_bam[MODEL_JOINTS],
                    const vec3_um_t *hip, const model_pose_t *pose, uint8_t support, int64_t tau_nnm[2 * MODEL_JOINTS])
{
    int32_t w = 0;
    for (uint8_t i = 0; i < 1u + 2u * MODEL_LEG_LINKS; i++) w += weight_mn(MODEL_MASS_DG[i]);
    const vec3_um_t *sr = &pose->sole[MODEL_RIGHT], *sl = &pose->sole[MODEL_LEFT];
    int32_t cx = pose->com.x, cy = pose->com.y;          /* static: the CoM over the floor */
    vec3_um_t cop[2];
    int32_t load[2] = { 0, 0 };
    if (support == SAG_FF_SUPPORT_RIGHT || support == SAG_FF_SUPPORT_LEFT) {
        uint8_t s = support == SAG_FF_SUPPORT_RIGHT ? MODEL_RIGHT : MODEL_LEFT;
        cop[s] = clamp_to_sole(cx, cy, &pose->sole[s]);
        load[s] = w;
    } else {
        /* split along the line between the sole points; the CoP keeps its offset across it */
        int64_t dx = (int64_t)sl->x - sr->x, dy = (int64_t)sl->y - sr->y;
        int64_t dd = dx * dx + dy * dy, num = ((int64_t)cx - sr->x) * dx + ((int64_t)cy - sr->y) * dy;
        int64_t lam = dd > 0 ? div_round(num * 65536, dd) : 0;   /* Q16, the left foot's share */
        if (lam < 0) lam = 0;
        if (lam > 65536) lam = 65536;
        int32_t ox = cx - (int32_t)(sr->x + div_round(lam * dx, 65536));
        int32_t oy = cy - (int32_t)(sr->y + div_round(lam * dy, 65536));
        load[MODEL_LEFT] = (int32_t)div_round(lam * w, 65536);
        load[MODEL_RIGHT] = (int32_t)div_round((65536 - lam) * w, 65536);
        cop[MODEL_RIGHT] = clamp_to_sole(sr->x + ox, sr->y + oy, sr);
        cop[MODEL_LEFT] = clamp_to_sole(sl->x + ox, sl->y + oy, sl);
    }
    leg_torques(MODEL_RIGHT, q_right_bam, hip, pose, &cop[MODEL_RIGHT], load[MODEL_RIGHT], &tau_nnm[0]);
    leg_torques(MODEL_LEFT, q_left_bam, hip, pose, &cop[MODEL_LEFT], load[MODEL_LEFT], &tau_nnm[MODEL_JOINTS]);
}

int32_t sag_ff_error_q16(const sag_ff_config_t *c, int64_t tau_nnm)
{
    int64_t a = tau_nnm < 0 ? -tau_nnm : tau_nnm;
    if (a == 0) return 0;
    const int64_t stall = MODEL_SERVO_STALL_NNM, a1023 = a * 1023;
    const int64_t pt = stall * c->punch;                                  /* punch torque x 1023 */
    const int64_t span = stall * ((int64_t)MODEL_SERVO_TORQUE_LIMIT - c->punch);   /* limit - punch, x 1023 */
    int64_t inside = (int64_t)c->margin << 16;
    if (pt > 0 && a1023 < pt) inside = (int64_t)c->margin * div_round(a1023 << 16, pt);   /* linear to the margin */
    int64_t ramp = 0;
    if (a1023 > pt) ramp = span > 0 ? div_round((a1023 - pt) << 16, span) : 65536;
    if (ramp > 65536) ramp = 65536;
    int64_t e = inside + (int64_t)c->slope * ramp;
    return (int32_t)(tau_nnm < 0 ? -e : e);
}

void sag_ff_offsets(const sag_ff_config_t *c, const uint32_t q_right_bam[MODEL_JOINTS],
                    const uint32_t q_left_bam[MODEL_JOINTS], const vec3_um_t *hip, const model_pose_t *pose,
                    uint8_t support, int32_t dq_bam[2 * MODEL_JOINTS])
{
    if (c->gain_pct == 0) {
        for (uint8_t j = 0; j < 2u * MODEL_JOINTS; j++) dq_bam[j] = 0;
        return;
    }
    int64_t tau[2 * MODEL_JOINTS];
    sag_ff_torques(q_right_bam, q_left_bam, hip, pose, support, tau);
    for (uint8_t j = 0; j < 2u * MODEL_JOINTS; j++) {
        /* 1 unit = 300/1023 deg = 2^32 x 5 / 6138 bam: bam = e_q16 x 2^16 x 5 / 6138, then x gain % */
        int64_t e = sag_ff_error_q16(c, tau[j]);
        dq_bam[j] = (int32_t)div_round(e * 327680 * c->gain_pct, (int64_t)6138 * 100);
    }
}

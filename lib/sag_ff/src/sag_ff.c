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
    sag_ff_offsets_duty(c, q_right_bam, q_left_bam, hip, pose, support, dq_bam, 0);
}

void sag_ff_offsets_duty(const sag_ff_config_t *c, const uint32_t q_right_bam[MODEL_JOINTS],
                         const uint32_t q_left_bam[MODEL_JOINTS], const vec3_um_t *hip, const model_pose_t *pose,
                         uint8_t support, int32_t dq_bam[2 * MODEL_JOINTS], int8_t duty_q7[2 * MODEL_JOINTS])
{
    if (c->gain_pct == 0) {
        for (uint8_t j = 0; j < 2u * MODEL_JOINTS; j++) {
            dq_bam[j] = 0;
            if (duty_q7) duty_q7[j] = 0;
        }
        return;
    }
    int64_t tau[2 * MODEL_JOINTS];
    sag_ff_torques(q_right_bam, q_left_bam, hip, pose, support, tau);
    for (uint8_t j = 0; j < 2u * MODEL_JOINTS; j++) {
        if (duty_q7) {
            int64_t d = div_round(tau[j] * 128, MODEL_SERVO_STALL_NNM);
            duty_q7[j] = (int8_t)(d > 127 ? 127 : d < -127 ? -127 : d);
        }
        /* 1 unit = 300/1023 deg = 2^32 x 5 / 6138 bam: bam = e_q16 x 2^16 x 5 / 6138, then x gain % */
        int64_t e = sag_ff_error_q16(c, tau[j]);
        dq_bam[j] = (int32_t)div_round(e * 327680 * c->gain_pct, (int64_t)6138 * 100);
    }
}

/* ------------------------------------------------------------------ sag feedback */
static int64_t div_trunc(int64_t n, int64_t d) { return n / d; }   /* C99: toward zero (the Python twin too) */

static int32_t slope_lo_q8(const sag_fb_t *s) { return s->s0_q8 / 4; }
static int32_t slope_hi_q8(const sag_fb_t *s)
{
    int32_t hi = 4 * s->s0_q8;
    return hi > 255 * 256 ? 255 * 256 : hi;
}

static void leg_reset(sag_fb_t *s, uint8_t leg)
{
    s->sxy[leg] = 0;
    s->sxx[leg] = 0;
    s->slope_q8[leg] = s->s0_q8;
}

void sag_fb_begin(sag_fb_t *s, const sag_ff_config_t *ff, uint16_t gain_pct)
{
    s->ff = *ff;
    s->gain_pct = gain_pct;
    s->s0_q8 = (int32_t)ff->slope * 256;
    for (uint8_t l = 0; l < SAG_FB_LEGS; l++) leg_reset(s, l);
    for (uint8_t j = 0; j < SAG_FB_JOINTS; j++) {
        s->goal_bam[0][j] = s->goal_bam[1][j] = 0;
        s->duty_q15[j] = 0;
        s->missed[j] = s->wild[j] = 0;
    }
    s->sent = 0;
    s->dropped = 0;
    s->accepted = s->rejected = 0;
}

int32_t sag_fb_ramp_q15(const sag_ff_config_t *c, int32_t duty_q15)
{
    const int64_t a1023 = (int64_t)(duty_q15 < 0 ? -duty_q15 : duty_q15) * 1023;
    const int64_t pt = (int64_t)c->punch * 32768;
    if (a1023 <= pt) return 0;
    const int64_t span = (int64_t)MODEL_SERVO_TORQUE_LIMIT - c->punch;
    int64_t r = span > 0 ? div_trunc(a1023 - pt, span) : 32768;
    if (r > 32768) r = 32768;
    return (int32_t)(duty_q15 < 0 ? -r : r);
}

int32_t sag_fb_inside_q8(const sag_ff_config_t *c, int32_t duty_q15)
{
    const int64_t a1023 = (int64_t)(duty_q15 < 0 ? -duty_q15 : duty_q15) * 1023;
    if (a1023 == 0) return 0;
    const int64_t pt = (int64_t)c->punch * 32768, m = (int64_t)c->margin * 256;
    int64_t v = a1023 >= pt ? m : div_trunc(m * a1023, pt);
    return (int32_t)(duty_q15 < 0 ? -v : v);
}

/* units Q8 -> bam32: 1 unit = 2^32 x 5 / 6138 bam, so bam = q8 x 5 x 2^24 / 6138 */
int32_t sag_fb_correction_bam(const sag_fb_t *s, uint8_t j, int32_t duty_q15)
{
    if (s->gain_pct == 0 || s->ff.gain_pct == 0 || j >= SAG_FB_JOINTS) return 0;
    const uint8_t leg = (uint8_t)(j / MODEL_JOINTS);
    const int64_t e_q8 = div_round((int64_t)(s->slope_q8[leg] - s->s0_q8) * sag_fb_ramp_q15(&s->ff, duty_q15), 32768);
    return (int32_t)div_round(e_q8 * 83886080 * s->ff.gain_pct * s->gain_pct, (int64_t)6138 * 10000);
}

static void leg_estimate(sag_fb_t *s, uint8_t leg)
{
    const int64_t pxy = (int64_t)s->s0_q8 * (SAG_FB_PRIOR_XX >> 15);   /* Q23 */
    int64_t v = div_trunc((s->sxy[leg] + pxy) * 32768, s->sxx[leg] + SAG_FB_PRIOR_XX);
    const int32_t lo = slope_lo_q8(s), hi = slope_hi_q8(s);
    s->slope_q8[leg] = v < lo ? lo : v > hi ? hi : (int32_t)v;
}

static void drop_joint(sag_fb_t *s, uint8_t j)
{
    s->dropped |= (uint16_t)(1u << j);
    leg_reset(s, (uint8_t)(j / MODEL_JOINTS));
}

int sag_fb_read(sag_fb_t *s, uint8_t j, uint8_t status, int32_t present_bam)
{
    if (s->gain_pct == 0 || j >= SAG_FB_JOINTS) return 0;
    const uint16_t leg_mask = (uint16_t)(((1u << MODEL_JOINTS) - 1u) << (j / MODEL_JOINTS * MODEL_JOINTS));
    if (s->dropped & leg_mask) return 0;   /* a dropped joint keeps its leg on the feed-forward */
    if (status == SAG_FB_READ_ALARM) {
        drop_joint(s, j);
        return 0;
    }
    if (status != SAG_FB_READ_OK) {
        if (++s->missed[j] >= SAG_FB_MISSED_MAX) drop_joint(s, j);
        return 0;
    }
    s->missed[j] = 0;
    if (s->sent < 2u) return 0;   /* no goal one tick before yet */
    /* deflection: the goal the servo followed over the tick before the read minus the reading */
    const int64_t d_bam = (int64_t)s->goal_bam[0][j] - present_bam;
    const int64_t d_q8 = div_trunc(d_bam * 6138, (int64_t)5 << 24);
    const int64_t wild_q8 = ((int64_t)s->ff.margin + 4 * (int64_t)s->ff.slope + SAG_FB_WILD_UNITS) * 256;
    if (d_q8 > wild_q8 || d_q8 < -wild_q8) {
        if (++s->wild[j] >= SAG_FB_MISSED_MAX) drop_joint(s, j);
        s->rejected++;
        return 0;
    }
    s->wild[j] = 0;
    const uint8_t leg = (uint8_t)(j / MODEL_JOINTS);
    const int64_t mv_bam = (int64_t)s->goal_bam[0][j] - s->goal_bam[1][j];
    const int64_t mv_q8 = div_trunc((mv_bam < 0 ? -mv_bam : mv_bam) * 6138, (int64_t)5 << 24);
    const int32_t duty = s->duty_q15[j];
    const int64_t x = sag_fb_ramp_q15(&s->ff, duty);
    const int64_t ax = x < 0 ? -x : x;
    if (mv_q8 > SAG_FB_MOVE_MAX_Q8 || ax * s->ff.slope < (int64_t)SAG_FB_MIN_UNITS * 32768) {
        s->rejected++;
        return 0;
    }
    const int64_t y = d_q8 - sag_fb_inside_q8(&s->ff, duty);
    s->sxy[leg] -= div_trunc(s->sxy[leg], (int64_t)1 << SAG_FB_FORGET_SHIFT);
    s->sxx[leg] -= div_trunc(s->sxx[leg], (int64_t)1 << SAG_FB_FORGET_SHIFT);
    s->sxy[leg] += x * y;
    s->sxx[leg] += x * x;
    leg_estimate(s, leg);
    s->accepted++;
    return 1;
}

void sag_fb_sent(sag_fb_t *s, const int32_t goal_bam[SAG_FB_JOINTS], const int32_t duty_q15[SAG_FB_JOINTS])
{
    for (uint8_t j = 0; j < SAG_FB_JOINTS; j++) {
        s->goal_bam[1][j] = s->goal_bam[0][j];
        s->goal_bam[0][j] = goal_bam[j];
        s->duty_q15[j] = duty_q15[j];
    }
    if (s->sent < 2u) s->sent++;
}

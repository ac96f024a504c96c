/* Benchmark case of one servo tick's encoding (lib/dynamixel): the ten joint goals (bam32) to
 * AX-18A goal positions through the joint map (clamped), then one SYNC_WRITE packet. The bus I/O
 * itself (UART, echo, timing) is not part of it: that is line time, not CPU time. */
#include "bench.h"

#include "app_ports.h"
#include "dynamixel.h"
#include "gait.h"
#include "host_link_msgs.h"
#include "robot_model.h"
#include "sag_ff.h"

static dxl_joint_map_t map;
static uint8_t packet[64];
static uint32_t goal[DXL_JOINTS];

/* not counted: the joint map, and the default gait's joint references at sample idx standing for
 * the planner's goals */
void bench_servo_setup(uint32_t idx)
{
    static const gait_params_t params = GAIT_PARAMS_DEFAULT_INIT;
    static gait_sample_t s;
    dxl_joint_map_init(&map);
    if (gait_sample_at(&params, idx, &s) == 0) {
        for (uint32_t j = 0; j < DXL_JOINTS; ++j) {
            goal[j] = s.q_bam[j / MODEL_JOINTS][j % MODEL_JOINTS];
        }
    }
}

/* counted: goals -> clamped goal positions -> SYNC_WRITE bytes */
void bench_servo_tick(uint32_t idx)
{
    (void)idx;
    uint8_t ids[DXL_JOINTS];
    uint8_t data[2u * DXL_JOINTS];
    for (uint8_t j = 0; j < DXL_JOINTS; ++j) {
        uint16_t pos = dxl_joint_to_position(&map, j, goal[j]);
        ids[j] = map.joint[j].id;
        data[2u * j] = (uint8_t)(pos & 0xFFu);
        data[2u * j + 1u] = (uint8_t)(pos >> 8);
    }
    uint16_t n = dxl_encode_sync_write(packet, (uint16_t)sizeof packet, DXL_AX_GOAL_POSITION, 2u, ids, data,
                                       (uint8_t)DXL_JOINTS);
    bench_out_n = 0u;
    bench_out[bench_out_n++] = n;
    for (uint16_t i = 0; i < n && bench_out_n < BENCH_OUT_MAX; ++i) {
        bench_out[bench_out_n++] = packet[i];
    }
}

/* The servo tick's sag feedback ([app] sag_fb 100 with sag_ff 100; lib/sag_ff sag_fb_*), the work
 * lib/app's walk tick adds (app_walk.c sag_goals and sag_reads, the present() port's reads): each
 * joint's modelled duty interpolated between two instants and its correction added to the goal, then
 * the ten present-position reads into the estimate and the tick's goals and duties recorded. */
static sag_fb_t fb;
static int8_t fb_duty[2][APP_SAG_DUTIES];     /* the two instants' duties (Q7), as app_instant_t */
static int32_t fb_present[DXL_JOINTS];        /* what the servos report: the goals minus a sag */
static int32_t fb_goal[DXL_JOINTS], fb_duty_q15[DXL_JOINTS];

static int32_t fb_duty_of(const int8_t d[APP_SAG_DUTIES], uint8_t j)   /* as app_walk.c sag_duty_of */
{
    for (uint8_t k = 0; k < APP_SAG_DUTIES; k++)
        if (APP_SAG_JOINT(k) == j) return (int32_t)d[k] * 256;
    return 0;
}

/* not counted: the estimate two ticks into a walk of the default gait at sample
 * BENCH_SERVO_FB_SAMPLE + idx, in step 0's single support (the duties and offsets of sag_ff 100 at
 * that sample and the next; the servos sag by those offsets, so the loaded joints' reads are fitted) */
#define BENCH_SERVO_FB_SAMPLE 40u
void bench_servo_fb_setup(uint32_t idx)
{
    idx += BENCH_SERVO_FB_SAMPLE;
    static const gait_params_t params = GAIT_PARAMS_DEFAULT_INIT;
    const sag_ff_config_t ff = { (uint8_t)hl_app_param_default[HL_APP_SERVO_MARGIN],
                                 (uint8_t)hl_app_param_default[HL_APP_SERVO_SLOPE],
                                 (uint16_t)hl_app_param_default[HL_APP_SERVO_PUNCH], 100u };
    sag_fb_begin(&fb, &ff, 100u);
    for (uint32_t t = 0; t < 2u; t++) {
        static gait_sample_t s;
        static model_pose_t pose;
        int32_t dq[DXL_JOINTS];
        int8_t duty[DXL_JOINTS];
        (void)gait_sample_at(&params, idx + t, &s);
        model_pose(s.q_bam[MODEL_RIGHT], s.q_bam[MODEL_LEFT], &s.hip, &pose);
        sag_ff_offsets_duty(&ff, s.q_bam[MODEL_RIGHT], s.q_bam[MODEL_LEFT], &s.hip, &pose, s.support, dq, duty);
        for (uint8_t k = 0; k < APP_SAG_DUTIES; k++) fb_duty[t][k] = duty[APP_SAG_JOINT(k)];
        for (uint32_t j = 0; j < DXL_JOINTS; ++j) {
            fb_goal[j] = (int32_t)s.q_bam[j / MODEL_JOINTS][j % MODEL_JOINTS] + dq[j];
            fb_duty_q15[j] = fb_duty_of(fb_duty[t], (uint8_t)j);
            fb_present[j] = fb_goal[j] - dq[j];
        }
        sag_fb_sent(&fb, fb_goal, fb_duty_q15);
    }
}

/* counted: one tick's sag feedback half-way between the two instants; out: samples fitted, both
 * legs' slopes (units Q8), the goals' corrections summed (bam) */
void bench_servo_tick_fb(uint32_t idx)
{
    (void)idx;
    int32_t next[DXL_JOINTS], duty[DXL_JOINTS], corr = 0;
    for (uint8_t j = 0; j < DXL_JOINTS; j++) {   /* sag_goals: num / den = 1 / 2 */
        const int32_t d0 = fb_duty_of(fb_duty[0], j), d1 = fb_duty_of(fb_duty[1], j);
        duty[j] = d0 + (int32_t)((int64_t)(d1 - d0) * 1 / 2);
        const int32_t c = sag_fb_correction_bam(&fb, j, duty[j]);
        next[j] = fb_goal[j] + c;
        corr += c;
    }
    int fitted = 0;
    for (uint8_t j = 0; j < DXL_JOINTS; j++) fitted += sag_fb_read(&fb, j, SAG_FB_READ_OK, fb_present[j]);
    sag_fb_sent(&fb, next, duty);
    bench_out_n = 0u;
    bench_out[bench_out_n++] = fitted;
    bench_out[bench_out_n++] = fb.slope_q8[0];
    bench_out[bench_out_n++] = fb.slope_q8[1];
    bench_out[bench_out_n++] = corr;
}

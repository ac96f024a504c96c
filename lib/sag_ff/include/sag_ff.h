/* sag_ff: the servos' sag feed-forward of one planned pose, fixed point (the twin of
 * host/marcha/optimize/sag.py; docs/physics.md "Sag feed-forward").
 *
 * An AX-18A holds a load only with a position error (its compliance law: no torque inside the
 * margin, then from the punch to full duty over the slope). For a planned pose this computes the
 * joint torques of the static model (every leg joint carries the gravity of the links below it and,
 * for a foot on the floor, its share of the robot's weight at the CoM over the floor: clamped into
 * the support sole in single support, split between the feet by where it lies along the line
 * between their sole points in double support), the position error of the compliance law at that
 * torque, and returns gain x that error as joint-angle offsets to add to the goals.
 *
 * Units: um, bam32 joint angles (signed in int32), torques nN m (int64 inside). No heap, no float.
 */
#ifndef SAG_FF_H
#define SAG_FF_H

#include <stdint.h>

#include "robot_model.h"

#ifdef __cplusplus
extern "C" {
#endif

/* the supporting feet (lib/gait's GAIT_SUPPORT_*: bit 0 right, bit 1 left) */
#define SAG_FF_SUPPORT_RIGHT 1u
#define SAG_FF_SUPPORT_LEFT 2u

typedef struct {
    uint8_t margin;      /* compliance margin, AX position units (registers 26/27) */
    uint8_t slope;       /* compliance slope, units (28/29): 2, 4, ..., 128 */
    uint16_t punch;      /* punch, of 1023 (48) */
    uint16_t gain_pct;   /* % of the modelled error added (0: the offsets are 0) */
} sag_ff_config_t;

/* Joint torques (nN m, joint sign: positive turns q up) of one pose: tau[side * 5 + j]. The pose
 * (model_pose of the same q and hip) gives the link centres, CoM and sole points. */
void sag_ff_torques(const uint32_t q_right_bam[MODEL_JOINTS], const uint32_t q_left_bam[MODEL_JOINTS],
                    const vec3_um_t *hip, const model_pose_t *pose, uint8_t support, int64_t tau_nnm[2 * MODEL_JOINTS]);

/* The compliance law's inverse: the position error (units, Q16, signed) at which the servo gives
 * this torque (nN m); beyond the torque limit: margin + slope. */
int32_t sag_ff_error_q16(const sag_ff_config_t *c, int64_t tau_nnm);

/* The offsets (signed bam32) to add to the ten goals (right q1..q5, left q1..q5) of the pose. */
void sag_ff_offsets(const sag_ff_config_t *c, const uint32_t q_right_bam[MODEL_JOINTS],
                    const uint32_t q_left_bam[MODEL_JOINTS], const vec3_um_t *hip, const model_pose_t *pose,
                    uint8_t support, int32_t dq_bam[2 * MODEL_JOINTS]);

/* The same, and each joint's modelled duty (torque / stall, signed Q7, saturated at +-127) for the
 * feedback below (duty_q7 may be NULL). */
void sag_ff_offsets_duty(const sag_ff_config_t *c, const uint32_t q_right_bam[MODEL_JOINTS],
                         const uint32_t q_left_bam[MODEL_JOINTS], const vec3_um_t *hip, const model_pose_t *pose,
                         uint8_t support, int32_t dq_bam[2 * MODEL_JOINTS], int8_t duty_q7[2 * MODEL_JOINTS]);

/* ------------------------------------------------------------------ sag feedback (sag_fb)
 * The servos' real stiffness from their present positions (docs/physics.md "Sag feedback").
 * The compliance law's inverse splits a duty's error into the margin part (inside, no unknown) and
 * the slope part slope x ramp(duty), ramp = (|duty| - punch) / (limit - punch) in 0..1. The servos'
 * real slope s is estimated per leg by a forgetting least-squares fit of the measured deflection
 * (goal sent one tick before a read minus the present position read, joint sign) minus the inside
 * part on the ramp of the modelled duty:
 *     s = (Sxy + P s0) / (Sxx + P),   Sxy = sum ramp (d - inside),   Sxx = sum ramp^2
 * over the samples whose slope part is at least SAG_FB_MIN_UNITS at the parameter's slope s0 and
 * whose goal moved at most SAG_FB_MOVE_MAX_Q8 over the tick before the read (a static reading, no
 * tracking lag); each accepted sample first scales both sums by 1 - 2^-SAG_FB_FORGET_SHIFT. P is the
 * prior (the parameter's slope s0 worth a few samples). s is bounded to [s0 / 4, min(4 s0, 255)].
 * The goals then get gain x (s - s0) x ramp(duty) on top of the feed-forward (computed at s0).
 * A joint whose read fails SAG_FB_MISSED_MAX times in a row, or whose reads are wild
 * (|d| beyond margin + 4 s0 + SAG_FB_WILD_UNITS) SAG_FB_MISSED_MAX times in a row, or that reports
 * a servo alarm, is dropped and its leg's estimate goes back to s0 for the rest of the walk: the
 * plain feed-forward.
 * Units: duty Q15 (signed, 32768 = stall), ramp Q15, deflections AX units Q8 (1 unit = 300/1023
 * deg), slopes units Q8, sums int64 (Sxy Q23, Sxx Q30), goals signed bam32. */
#define SAG_FB_FORGET_SHIFT 6u        /* memory of about 64 accepted samples */
#define SAG_FB_MIN_UNITS 2            /* slope part at s0 of a usable sample, units */
#define SAG_FB_MOVE_MAX_Q8 256        /* goal motion over the tick before the read, units Q8 */
#define SAG_FB_PRIOR_XX (1LL << 27)   /* P: 8 samples at ramp 1/8, Q30 */
#define SAG_FB_WILD_UNITS 16          /* tracking slack beyond the law's largest error, units */
#define SAG_FB_MISSED_MAX 3u
#define SAG_FB_LEGS 2u
#define SAG_FB_JOINTS (2u * MODEL_JOINTS)

/* what one read of a servo gave */
#define SAG_FB_READ_OK 0u
#define SAG_FB_READ_MISSED 1u   /* no (valid) reply */
#define SAG_FB_READ_ALARM 2u    /* a servo error bit (overload, overheating...) */

typedef struct {
    sag_ff_config_t ff;           /* the feed-forward's compliance and gain */
    uint16_t gain_pct;            /* % of the estimated slope change applied (0: off) */
    int32_t s0_q8;                /* the parameter's slope, units Q8 */
    int32_t slope_q8[SAG_FB_LEGS];/* the bounded estimate of each leg */
    int64_t sxy[SAG_FB_LEGS], sxx[SAG_FB_LEGS];
    int32_t goal_bam[2][SAG_FB_JOINTS];   /* goals sent one [0] and two [1] ticks ago */
    int32_t duty_q15[SAG_FB_JOINTS];      /* the modelled duty of the goal sent one tick ago */
    uint8_t sent;                 /* ticks recorded (saturates at 2) */
    uint8_t missed[SAG_FB_JOINTS], wild[SAG_FB_JOINTS];
    uint16_t dropped;             /* bit j: joint j is out of the estimate */
    uint32_t accepted, rejected;  /* samples fitted / not usable (counts) */
} sag_fb_t;

/* The estimate of a walk's start: s = s0 on both legs, no samples. */
void sag_fb_begin(sag_fb_t *s, const sag_ff_config_t *ff, uint16_t gain_pct);
/* ramp(duty) Q15 (signed as the duty) and the inside part (units Q8, signed) of the law's inverse */
int32_t sag_fb_ramp_q15(const sag_ff_config_t *c, int32_t duty_q15);
int32_t sag_fb_inside_q8(const sag_ff_config_t *c, int32_t duty_q15);
/* what to add to joint j's goal (signed bam32): ff gain x fb gain x (s - s0) x ramp(duty) */
int32_t sag_fb_correction_bam(const sag_fb_t *s, uint8_t j, int32_t duty_q15);
/* A read of joint j this tick (SAG_FB_READ_*; present_bam: its joint angle when OK). Call it for
 * the reads of a tick after its goals went out and before sag_fb_sent of the same tick: the
 * sample pairs it with the goals of the tick before. Returns 1 when the sample was fitted. */
int sag_fb_read(sag_fb_t *s, uint8_t j, uint8_t status, int32_t present_bam);
/* the goals (after the joint-limit clamp) and modelled duties this tick sent */
void sag_fb_sent(sag_fb_t *s, const int32_t goal_bam[SAG_FB_JOINTS], const int32_t duty_q15[SAG_FB_JOINTS]);

#ifdef __cplusplus
}
#endif

#endif /* SAG_FF_H */

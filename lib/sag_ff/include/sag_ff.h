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

#ifdef __cplusplus
}
#endif

#endif /* SAG_FF_H */

/* Joint angle (bam32) <-> AX goal position, with calibration and clamping to the joint limits. */
#include "dynamixel.h"

#include "robot_model_constants.h"

/* AX units: 1023 units over 300 deg; 300 deg = 5/6 turn = 5 * 2^32 / 6 bam32.
 * units = bam * 1023 / (5 * 2^32 / 6) = bam * 6138 / (5 * 2^32) */
#define UNITS_NUM 6138LL
#define UNITS_DEN (5LL << 32)

static int64_t div_round(int64_t n, int64_t d) /* d > 0, rounds half away from zero */
{
    return n >= 0 ? (n + d / 2) / d : -((-n + d / 2) / d);
}

int32_t dxl_bam_to_units(int32_t angle_bam)
{
    return (int32_t)div_round((int64_t)angle_bam * UNITS_NUM, UNITS_DEN);
}

int32_t dxl_units_to_bam(int32_t units)
{
    return (int32_t)div_round((int64_t)units * UNITS_DEN, UNITS_NUM);
}

/* servo position for a joint angle, unclamped (may leave 0..1023) */
static int32_t raw_position(const dxl_joint_t *j, int32_t angle_bam)
{
    int64_t servo = (int64_t)j->dir * angle_bam + j->zero_bam;
    if (servo > INT32_MAX) servo = INT32_MAX;
    if (servo < INT32_MIN) servo = INT32_MIN;
    return (int32_t)DXL_AX_POSITION_CENTRE + dxl_bam_to_units((int32_t)servo);
}

static uint16_t clamp_pos(int32_t p)
{
    if (p < 0) return 0;
    if (p > (int32_t)DXL_AX_POSITION_MAX) return DXL_AX_POSITION_MAX;
    return (uint16_t)p;
}

void dxl_joint_map_update(dxl_joint_map_t *m, uint8_t j)
{
    if (j >= DXL_JOINTS) return;
    dxl_joint_t *jt = &m->joint[j];
    uint16_t a = clamp_pos(raw_position(jt, jt->min_bam));
    uint16_t b = clamp_pos(raw_position(jt, jt->max_bam));
    jt->pos_min = a < b ? a : b;
    jt->pos_max = a < b ? b : a;
}

void dxl_joint_map_init(dxl_joint_map_t *m)
{
    for (uint8_t k = 0; k < MODEL_JOINTS; k++) {
        dxl_joint_t *r = &m->joint[k];
        dxl_joint_t *l = &m->joint[MODEL_JOINTS + k];
        r->id = MODEL_SERVO_ID_RIGHT[k];
        r->dir = MODEL_SERVO_DIR_RIGHT[k];
        r->zero_bam = (int32_t)MODEL_SERVO_ZERO_BAM_RIGHT[k];
        r->min_bam = (int32_t)MODEL_JOINT_MIN_BAM[k];
        r->max_bam = (int32_t)MODEL_JOINT_MAX_BAM[k];
        l->id = MODEL_SERVO_ID_LEFT[k];
        l->dir = MODEL_SERVO_DIR_LEFT[k];
        l->zero_bam = (int32_t)MODEL_SERVO_ZERO_BAM_LEFT[k];
        l->min_bam = -(int32_t)MODEL_JOINT_MAX_BAM[k]; /* left leg: -max..-min */
        l->max_bam = -(int32_t)MODEL_JOINT_MIN_BAM[k];
    }
    for (uint8_t j = 0; j < DXL_JOINTS; j++) {
        m->clamped[j] = 0;
        dxl_joint_map_update(m, j);
    }
    m->clamped_total = 0;
}

int8_t dxl_joint_of_id(const dxl_joint_map_t *m, uint8_t id)
{
    for (uint8_t j = 0; j < DXL_JOINTS; j++)
        if (m->joint[j].id == id) return (int8_t)j;
    return -1;
}

static void count(dxl_joint_map_t *m, uint8_t j)
{
    m->clamped[j]++;
    m->clamped_total++;
}

uint16_t dxl_joint_to_position(dxl_joint_map_t *m, uint8_t j, uint32_t angle_bam)
{
    if (j >= DXL_JOINTS) return DXL_AX_POSITION_CENTRE;
    const dxl_joint_t *jt = &m->joint[j];
    int32_t a = (int32_t)angle_bam;
    uint8_t clamped = 0;
    if (a < jt->min_bam) { a = jt->min_bam; clamped = 1; }
    if (a > jt->max_bam) { a = jt->max_bam; clamped = 1; }
    int32_t p = raw_position(jt, a);
    /* the limits mapped inside 0..1023 by construction; a miscalibration is clamped too */
    if (p < (int32_t)jt->pos_min) { p = jt->pos_min; clamped = 1; }
    if (p > (int32_t)jt->pos_max) { p = jt->pos_max; clamped = 1; }
    if (clamped) count(m, j);
    return (uint16_t)p;
}

uint32_t dxl_position_to_joint(const dxl_joint_map_t *m, uint8_t j, uint16_t position)
{
    if (j >= DXL_JOINTS) return 0;
    const dxl_joint_t *jt = &m->joint[j];
    int64_t servo = dxl_units_to_bam((int32_t)position - (int32_t)DXL_AX_POSITION_CENTRE);
    int64_t a = (servo - jt->zero_bam) * jt->dir;
    return (uint32_t)(int32_t)a;
}

uint8_t dxl_joint_clamp_goal(dxl_joint_map_t *m, uint8_t id, uint16_t *position)
{
    int8_t j = dxl_joint_of_id(m, id);
    if (j < 0) return 0;
    const dxl_joint_t *jt = &m->joint[(uint8_t)j];
    if (*position < jt->pos_min) {
        *position = jt->pos_min;
    } else if (*position > jt->pos_max) {
        *position = jt->pos_max;
    } else {
        return 0;
    }
    count(m, (uint8_t)j);
    return 1;
}

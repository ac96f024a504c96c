/* The AX-18A control table as data (e-manual, AX-18A control table), result names, write checks. */
#include "dynamixel.h"

#include <stddef.h>

#define E DXL_AREA_EEPROM
#define R DXL_AREA_RAM

/* addr, size, area, writable, initial, min, max, name. Read-only registers carry min = max = 0;
 * "initial 0" on a measured register means "whatever the servo measures". */
const dxl_reg_t DXL_AX18A_TABLE[] = {
    { DXL_AX_MODEL_NUMBER, 2, E, 0, DXL_AX_MODEL, 0, 0, "model number" },
    { DXL_AX_FIRMWARE, 1, E, 0, 0, 0, 0, "firmware version" },
    { DXL_AX_ID, 1, E, 1, 1, 0, DXL_MAX_ID, "ID" },
    { DXL_AX_BAUD_RATE, 1, E, 1, 1, 0, 254, "baud rate" },
    { DXL_AX_RETURN_DELAY, 1, E, 1, 250, 0, 254, "return delay time" },
    { DXL_AX_CW_LIMIT, 2, E, 1, 0, 0, 1023, "CW angle limit" },
    { DXL_AX_CCW_LIMIT, 2, E, 1, 1023, 0, 1023, "CCW angle limit" },
    { DXL_AX_TEMPERATURE_LIMIT, 1, E, 1, 75, 0, 150, "temperature limit" },
    { DXL_AX_MIN_VOLTAGE, 1, E, 1, 60, 50, 250, "min voltage limit" },
    { DXL_AX_MAX_VOLTAGE, 1, E, 1, 140, 50, 250, "max voltage limit" },
    { DXL_AX_MAX_TORQUE, 2, E, 1, 983, 0, 1023, "max torque" },
    { DXL_AX_STATUS_RETURN, 1, E, 1, 2, 0, 2, "status return level" },
    { DXL_AX_ALARM_LED, 1, E, 1, 36, 0, 127, "alarm LED" },
    { DXL_AX_SHUTDOWN, 1, E, 1, 36, 0, 127, "shutdown" },
    { DXL_AX_TORQUE_ENABLE, 1, R, 1, 0, 0, 1, "torque enable" },
    { DXL_AX_LED, 1, R, 1, 0, 0, 1, "LED" },
    { DXL_AX_CW_MARGIN, 1, R, 1, 1, 0, 255, "CW compliance margin" },
    { DXL_AX_CCW_MARGIN, 1, R, 1, 1, 0, 255, "CCW compliance margin" },
    { DXL_AX_CW_SLOPE, 1, R, 1, 32, 0, 254, "CW compliance slope" },
    { DXL_AX_CCW_SLOPE, 1, R, 1, 32, 0, 254, "CCW compliance slope" },
    { DXL_AX_GOAL_POSITION, 2, R, 1, DXL_AX_POSITION_CENTRE, 0, 1023, "goal position" },
    { DXL_AX_MOVING_SPEED, 2, R, 1, 0, 0, 2047, "moving speed" },
    { DXL_AX_TORQUE_LIMIT, 2, R, 1, 983, 0, 1023, "torque limit" },
    { DXL_AX_PRESENT_POSITION, 2, R, 0, 0, 0, 0, "present position" },
    { DXL_AX_PRESENT_SPEED, 2, R, 0, 0, 0, 0, "present speed" },
    { DXL_AX_PRESENT_LOAD, 2, R, 0, 0, 0, 0, "present load" },
    { DXL_AX_PRESENT_VOLTAGE, 1, R, 0, 0, 0, 0, "present voltage" },
    { DXL_AX_PRESENT_TEMPERATURE, 1, R, 0, 0, 0, 0, "present temperature" },
    { DXL_AX_REGISTERED, 1, R, 0, 0, 0, 0, "registered" },
    { DXL_AX_MOVING, 1, R, 0, 0, 0, 0, "moving" },
    { DXL_AX_LOCK, 1, R, 1, 0, 0, 1, "lock" },
    { DXL_AX_PUNCH, 2, R, 1, 32, 0, 1023, "punch" },
};
const uint8_t DXL_AX18A_REG_COUNT = (uint8_t)(sizeof DXL_AX18A_TABLE / sizeof DXL_AX18A_TABLE[0]);

#undef E
#undef R

const dxl_reg_t *dxl_reg_at(uint8_t addr)
{
    for (uint8_t i = 0; i < DXL_AX18A_REG_COUNT; i++)
        if (DXL_AX18A_TABLE[i].addr == addr) return &DXL_AX18A_TABLE[i];
    return NULL;
}

const dxl_reg_t *dxl_reg_covering(uint8_t addr)
{
    for (uint8_t i = 0; i < DXL_AX18A_REG_COUNT; i++) {
        const dxl_reg_t *r = &DXL_AX18A_TABLE[i];
        if (addr >= r->addr && addr < r->addr + r->size) return r;
    }
    return NULL;
}

dxl_result_t dxl_check_write(uint8_t addr, const uint8_t *data, uint8_t len, uint8_t allow_eeprom,
                             const dxl_reg_t **bad)
{
    if (bad) *bad = NULL;
    if (data == NULL || len == 0 || (uint16_t)addr + len > DXL_AX_TABLE_SIZE) return DXL_E_ARG;
    uint8_t off = 0;
    while (off < len) {
        const dxl_reg_t *r = dxl_reg_at((uint8_t)(addr + off));
        if (r == NULL || off + r->size > len) { /* a gap, or a register split by the write */
            if (bad) *bad = dxl_reg_covering((uint8_t)(addr + off));
            return DXL_E_ARG;
        }
        if (bad) *bad = r;
        if (!r->writable) return DXL_E_READ_ONLY;
        if (r->area == DXL_AREA_EEPROM && !allow_eeprom) return DXL_E_EEPROM;
        uint16_t v = data[off];
        if (r->size == 2) v = (uint16_t)(v | ((uint16_t)data[off + 1] << 8));
        if (v < r->min || v > r->max) return DXL_E_VALUE;
        off = (uint8_t)(off + r->size);
    }
    if (bad) *bad = NULL;
    return DXL_OK;
}

const char *dxl_result_name(dxl_result_t r)
{
    static const char *const names[DXL_RESULT_COUNT] = {
        "ok", "no reply", "truncated reply", "reply checksum", "wrong ID", "reply length",
        "transmit timeout", "bad argument", "read-only register", "value out of range",
        "EEPROM write through dxl_write", "reset not confirmed", "servo overload (alarm)",
        "servo overheating (alarm)", "servo instruction error", "servo checksum error",
        "servo range error", "servo angle limit error", "servo input voltage error",
    };
    return (unsigned)r < DXL_RESULT_COUNT ? names[r] : "invalid result";
}

dxl_result_t dxl_result_from_error(uint8_t e)
{
    if (e & DXL_ERRBIT_OVERLOAD) return DXL_E_SERVO_OVERLOAD;
    if (e & DXL_ERRBIT_OVERHEATING) return DXL_E_SERVO_OVERHEATING;
    if (e & DXL_ERRBIT_INSTRUCTION) return DXL_E_SERVO_INSTRUCTION;
    if (e & DXL_ERRBIT_CHECKSUM) return DXL_E_SERVO_CHECKSUM;
    if (e & DXL_ERRBIT_RANGE) return DXL_E_SERVO_RANGE;
    if (e & DXL_ERRBIT_ANGLE_LIMIT) return DXL_E_SERVO_ANGLE_LIMIT;
    if (e & DXL_ERRBIT_VOLTAGE) return DXL_E_SERVO_VOLTAGE;
    return DXL_OK; /* bit 7 is reserved: ignored */
}

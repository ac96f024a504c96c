/* param_store: the parameter groups (gait, GA, app) kept in an EEPROM-like byte array.
 *
 * One record at address 0:  magic u32 'MRCH' | layout version u16 | counts u8[PS_GROUPS] |
 * values i32[sum of counts] (little-endian) | CRC-16/CCITT-FALSE (big-endian) over all before.
 * Loading checks magic, version, counts, CRC, then the caller's validator; any failure gives the
 * caller's defaults and a status that says why (the firmware reports it as a warning event).
 * Storage is behind a tiny port (read/write bytes). No heap; sizes in this header. */
#ifndef PARAM_STORE_H
#define PARAM_STORE_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define PS_MAGIC 0x4D524348u        /* "MRCH" */
#define PS_LAYOUT_VERSION 1u        /* bump when a group's meaning changes */
#define PS_GROUPS 3u                /* gait, ga, app (HL_GROUP_*) */
#define PS_MAX_VALUES 32u           /* per group */
#define PS_HEADER_SIZE (4u + 2u + PS_GROUPS)
#define PS_MAX_RECORD (PS_HEADER_SIZE + 4u * PS_GROUPS * PS_MAX_VALUES + 2u)

typedef struct {
    void *ctx;
    uint16_t size;   /* bytes of storage */
    /* copy n bytes at addr; return 0 on success */
    int (*read)(void *ctx, uint16_t addr, uint8_t *buf, uint16_t n);
    /* store n bytes at addr (only bytes that differ need to be written); return 0 on success */
    int (*write)(void *ctx, uint16_t addr, const uint8_t *buf, uint16_t n);
} ps_storage_port_t;

typedef struct {
    uint8_t count[PS_GROUPS];
    int32_t values[PS_GROUPS][PS_MAX_VALUES];
} ps_record_t;

typedef enum {
    PS_OK = 0,        /* stored record loaded */
    PS_BLANK = 1,     /* no record (erased storage): defaults */
    PS_CORRUPT = 2,   /* CRC, version, count or value check failed: defaults */
    PS_IO = 3         /* the port failed */
} ps_status_t;

/* Validator: 0 when group g of rec is acceptable. */
typedef int (*ps_validate_fn)(void *ctx, uint8_t group, const int32_t *values, uint8_t count);

/* Load into *out. On anything but PS_OK *out is a copy of *defaults. expect_count: the count each
 * group must have (a record with other counts is from another layout: PS_CORRUPT). */
ps_status_t ps_load(const ps_storage_port_t *port, const ps_record_t *defaults, const uint8_t expect_count[PS_GROUPS],
                    ps_validate_fn validate, void *vctx, ps_record_t *out);

/* Write the whole record (with a fresh CRC). Returns PS_OK or PS_IO (also when it does not fit). */
ps_status_t ps_save(const ps_storage_port_t *port, const ps_record_t *rec);

/* Size in bytes of rec's encoding. */
uint16_t ps_record_size(const ps_record_t *rec);

#ifdef __cplusplus
}
#endif

#endif /* PARAM_STORE_H */

/* param_store: versioned, CRC-checked parameter record (see param_store.h). */
#include "param_store.h"

#include "host_link.h"   /* hl_crc16: the one CRC-16/CCITT-FALSE of the firmware */

static void put32(uint8_t *p, uint32_t v)
{
    for (uint8_t i = 0; i < 4u; i++) p[i] = (uint8_t)(v >> (8u * i));
}

static uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

uint16_t ps_record_size(const ps_record_t *rec)
{
    uint16_t n = PS_HEADER_SIZE + 2u;
    for (uint8_t g = 0; g < PS_GROUPS; g++) n = (uint16_t)(n + 4u * rec->count[g]);
    return n;
}

static void copy_record(ps_record_t *dst, const ps_record_t *src)
{
    for (uint8_t g = 0; g < PS_GROUPS; g++) {
        dst->count[g] = src->count[g];
        for (uint8_t i = 0; i < PS_MAX_VALUES; i++) dst->values[g][i] = src->values[g][i];
    }
}

ps_status_t ps_save(const ps_storage_port_t *port, const ps_record_t *rec)
{
    uint8_t buf[PS_MAX_RECORD];
    for (uint8_t g = 0; g < PS_GROUPS; g++)
        if (rec->count[g] > PS_MAX_VALUES) return PS_IO;
    uint16_t size = ps_record_size(rec);
    if (size > port->size) return PS_IO;
    put32(buf, PS_MAGIC);
    buf[4] = (uint8_t)PS_LAYOUT_VERSION;
    buf[5] = (uint8_t)(PS_LAYOUT_VERSION >> 8);
    uint16_t o = 6;
    for (uint8_t g = 0; g < PS_GROUPS; g++) buf[o++] = rec->count[g];
    for (uint8_t g = 0; g < PS_GROUPS; g++)
        for (uint8_t i = 0; i < rec->count[g]; i++, o = (uint16_t)(o + 4u)) put32(buf + o, (uint32_t)rec->values[g][i]);
    uint16_t crc = hl_crc16(buf, o, 0xFFFFu);
    buf[o++] = (uint8_t)(crc >> 8);
    buf[o++] = (uint8_t)crc;
    return port->write(port->ctx, 0, buf, o) == 0 ? PS_OK : PS_IO;
}

ps_status_t ps_load(const ps_storage_port_t *port, const ps_record_t *defaults, const uint8_t expect_count[PS_GROUPS],
                    ps_validate_fn validate, void *vctx, ps_record_t *out)
{
    uint8_t buf[PS_MAX_RECORD];
    ps_status_t st = PS_CORRUPT;
    copy_record(out, defaults);
    if (port->size < PS_HEADER_SIZE + 2u || port->read(port->ctx, 0, buf, PS_HEADER_SIZE) != 0) return PS_IO;
    uint32_t magic = get32(buf);
    if (magic == 0xFFFFFFFFu || magic == 0) {
        uint8_t blank = 1;   /* erased EEPROM reads 0xFF (or 0 on some parts) everywhere */
        for (uint8_t i = 4; i < PS_HEADER_SIZE; i++) blank &= (uint8_t)(buf[i] == buf[0]);
        if (blank) return PS_BLANK;
    }
    if (magic != PS_MAGIC) return PS_CORRUPT;
    if ((uint16_t)(buf[4] | (buf[5] << 8)) != PS_LAYOUT_VERSION) return PS_CORRUPT;
    ps_record_t rec;
    for (uint8_t g = 0; g < PS_GROUPS; g++) {
        rec.count[g] = buf[6u + g];
        if (rec.count[g] != expect_count[g] || rec.count[g] > PS_MAX_VALUES) return PS_CORRUPT;
    }
    uint16_t size = ps_record_size(&rec);
    if (size > port->size) return PS_CORRUPT;
    if (port->read(port->ctx, PS_HEADER_SIZE, buf + PS_HEADER_SIZE, (uint16_t)(size - PS_HEADER_SIZE)) != 0) return PS_IO;
    uint16_t crc = hl_crc16(buf, (uint16_t)(size - 2u), 0xFFFFu);
    if (crc != (uint16_t)((buf[size - 2u] << 8) | buf[size - 1u])) return PS_CORRUPT;
    uint16_t o = PS_HEADER_SIZE;
    for (uint8_t g = 0; g < PS_GROUPS; g++) {
        for (uint8_t i = 0; i < PS_MAX_VALUES; i++) rec.values[g][i] = 0;
        for (uint8_t i = 0; i < rec.count[g]; i++, o = (uint16_t)(o + 4u)) rec.values[g][i] = (int32_t)get32(buf + o);
        if (validate && validate(vctx, g, rec.values[g], rec.count[g]) != 0) return st;
    }
    copy_record(out, &rec);
    return PS_OK;
}

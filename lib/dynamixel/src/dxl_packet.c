/* Protocol 1.0 instruction packet encoding and the status packet parser. */
#include "dynamixel.h"

#include <stddef.h>

uint8_t dxl_checksum(const uint8_t *from_id, uint16_t len)
{
    uint32_t sum = 0;
    for (uint16_t i = 0; i < len; i++) sum += from_id[i];
    return (uint8_t)(~sum & 0xFFu);
}

static uint16_t encode_raw(uint8_t *out, uint16_t cap, uint8_t id, uint8_t inst,
                           const uint8_t *p1, uint16_t n1, const uint8_t *p2, uint16_t n2)
{
    uint32_t n_params = (uint32_t)n1 + n2;
    uint32_t total = 6u + n_params;
    if (out == NULL || id == DXL_ANY_ID || n_params + 2u > 0xFFu || total > cap) return 0;
    if ((n1 && p1 == NULL) || (n2 && p2 == NULL)) return 0;
    out[0] = DXL_HEADER;
    out[1] = DXL_HEADER;
    out[2] = id;
    out[3] = (uint8_t)(n_params + 2u);
    out[4] = inst;
    for (uint16_t i = 0; i < n1; i++) out[5 + i] = p1[i];
    for (uint16_t i = 0; i < n2; i++) out[5 + n1 + i] = p2[i];
    out[total - 1u] = dxl_checksum(&out[2], (uint16_t)(total - 3u));
    return (uint16_t)total;
}

uint16_t dxl_encode(uint8_t *out, uint16_t cap, uint8_t id, uint8_t inst, const uint8_t *params,
                    uint16_t n_params)
{
    if (inst == DXL_INST_RESET) return 0;
    return encode_raw(out, cap, id, inst, params, n_params, NULL, 0);
}

uint16_t dxl_encode_ping(uint8_t *out, uint16_t cap, uint8_t id)
{
    return encode_raw(out, cap, id, DXL_INST_PING, NULL, 0, NULL, 0);
}

uint16_t dxl_encode_read(uint8_t *out, uint16_t cap, uint8_t id, uint8_t addr, uint8_t len)
{
    uint8_t p[2] = { addr, len };
    if (id == DXL_BROADCAST_ID || len == 0 || len > DXL_MAX_READ) return 0;
    return encode_raw(out, cap, id, DXL_INST_READ, p, 2, NULL, 0);
}

uint16_t dxl_encode_write(uint8_t *out, uint16_t cap, uint8_t id, uint8_t addr, const uint8_t *data,
                          uint8_t len)
{
    if (len == 0) return 0;
    return encode_raw(out, cap, id, DXL_INST_WRITE, &addr, 1, data, len);
}

uint16_t dxl_encode_reg_write(uint8_t *out, uint16_t cap, uint8_t id, uint8_t addr,
                              const uint8_t *data, uint8_t len)
{
    if (len == 0) return 0;
    return encode_raw(out, cap, id, DXL_INST_REG_WRITE, &addr, 1, data, len);
}

uint16_t dxl_encode_action(uint8_t *out, uint16_t cap, uint8_t id)
{
    return encode_raw(out, cap, id, DXL_INST_ACTION, NULL, 0, NULL, 0);
}

uint16_t dxl_encode_reset(uint8_t *out, uint16_t cap, uint8_t id, uint32_t confirm)
{
    if (confirm != DXL_RESET_CONFIRM || id == DXL_BROADCAST_ID) return 0;
    return encode_raw(out, cap, id, DXL_INST_RESET, NULL, 0, NULL, 0);
}

uint16_t dxl_encode_sync_write(uint8_t *out, uint16_t cap, uint8_t addr, uint8_t data_len,
                               const uint8_t *ids, const uint8_t *data, uint8_t count)
{
    uint32_t n_params = 2u + (uint32_t)count * (1u + data_len);
    uint32_t total = 6u + n_params;
    if (out == NULL || ids == NULL || data == NULL || count == 0 || data_len == 0 ||
        n_params + 2u > 0xFFu || total > cap)
        return 0;
    for (uint8_t i = 0; i < count; i++)
        if (ids[i] > DXL_MAX_ID) return 0;
    out[0] = DXL_HEADER;
    out[1] = DXL_HEADER;
    out[2] = DXL_BROADCAST_ID;
    out[3] = (uint8_t)(n_params + 2u);
    out[4] = DXL_INST_SYNC_WRITE;
    out[5] = addr;
    out[6] = data_len;
    uint32_t k = 7;
    for (uint8_t i = 0; i < count; i++) {
        out[k++] = ids[i];
        for (uint8_t b = 0; b < data_len; b++) out[k++] = data[(uint32_t)i * data_len + b];
    }
    out[k] = dxl_checksum(&out[2], (uint16_t)(k - 2u));
    return (uint16_t)total;
}

const char *dxl_error_bit_name(uint8_t bit)
{
    static const char *const names[8] = { "voltage", "angle limit", "overheating", "range",
                                          "checksum", "overload", "instruction", "reserved" };
    return bit < 8 ? names[bit] : "invalid";
}

/* ------------------------------------------------------------------ status parser */
enum { S_H1 = 0, S_H2, S_ID, S_LEN, S_ERR, S_PAR, S_CHK };

void dxl_parser_reset(dxl_parser_t *p, uint8_t expect_id)
{
    p->state = S_H1;
    p->raw_len = 0;
    p->q_head = 0;
    p->q_len = 0;
    p->sum = 0;
    p->expect_id = expect_id;
}

void dxl_parser_init(dxl_parser_t *p)
{
    p->packets = p->wrong_id = p->bad_id = p->bad_length = p->bad_checksum = p->noise_bytes = 0;
    p->pkt.id = p->pkt.error = p->pkt.n_params = 0;
    dxl_parser_reset(p, DXL_ANY_ID);
}

#define QCAP ((uint8_t)(2u * DXL_STATUS_MAX_BYTES))

static void q_push_back(dxl_parser_t *p, uint8_t b)
{
    if (p->q_len == QCAP) { /* cannot happen (bounded by construction); drop the oldest */
        p->q_head = (uint8_t)((p->q_head + 1u) % QCAP);
        p->q_len--;
        p->noise_bytes++;
    }
    p->queue[(p->q_head + p->q_len) % QCAP] = b;
    p->q_len++;
}

/* put raw[1..raw_len) in front of the queue, in order */
static void q_push_front_raw(dxl_parser_t *p)
{
    for (uint8_t i = p->raw_len; i > 1; i--) {
        if (p->q_len == QCAP) break; /* cannot happen: see q_push_back */
        p->q_head = (uint8_t)((p->q_head + QCAP - 1u) % QCAP);
        p->queue[p->q_head] = p->raw[i - 1u];
        p->q_len++;
    }
    p->noise_bytes++; /* raw[0] is given up */
    p->raw_len = 0;
    p->state = S_H1;
}

/* one byte through the state machine */
static dxl_parse_t step(dxl_parser_t *p, uint8_t b)
{
    switch (p->state) {
    case S_H1:
        if (b == DXL_HEADER) {
            p->raw[0] = b;
            p->raw_len = 1;
            p->state = S_H2;
        } else {
            p->noise_bytes++;
        }
        return DXL_PARSE_MORE;
    case S_H2:
        if (b == DXL_HEADER) {
            p->raw[1] = b;
            p->raw_len = 2;
            p->state = S_ID;
        } else {
            p->noise_bytes += 2u;
            p->raw_len = 0;
            p->state = S_H1;
        }
        return DXL_PARSE_MORE;
    case S_ID:
        if (b == DXL_HEADER) { /* a longer preamble: keep the last two FF */
            p->noise_bytes++;
            return DXL_PARSE_MORE;
        }
        p->raw[p->raw_len++] = b;
        if (b == DXL_BROADCAST_ID) {
            p->bad_id++;
            q_push_front_raw(p);
            return DXL_PARSE_BAD_ID;
        }
        p->pkt.id = b;
        p->sum = b;
        p->state = S_LEN;
        return DXL_PARSE_MORE;
    case S_LEN:
        p->raw[p->raw_len++] = b;
        if (b < 2u || b > DXL_MAX_READ + 2u) {
            p->bad_length++;
            q_push_front_raw(p);
            return DXL_PARSE_BAD_LENGTH;
        }
        p->pkt.n_params = (uint8_t)(b - 2u);
        p->sum = (uint8_t)(p->sum + b);
        p->state = S_ERR;
        return DXL_PARSE_MORE;
    case S_ERR:
        p->raw[p->raw_len++] = b;
        p->pkt.error = b;
        p->sum = (uint8_t)(p->sum + b);
        p->state = p->pkt.n_params ? S_PAR : S_CHK;
        return DXL_PARSE_MORE;
    case S_PAR: {
        uint8_t k = (uint8_t)(p->raw_len - 5u);
        p->raw[p->raw_len++] = b;
        p->pkt.params[k] = b;
        p->sum = (uint8_t)(p->sum + b);
        if (k + 1u == p->pkt.n_params) p->state = S_CHK;
        return DXL_PARSE_MORE;
    }
    case S_CHK:
    default:
        p->raw[p->raw_len++] = b;
        uint8_t want = (uint8_t)(0xFFu - p->sum);
        if (want != b) {
            p->bad_checksum++;
            q_push_front_raw(p);
            return DXL_PARSE_BAD_CHECKSUM;
        }
        p->raw_len = 0;
        p->state = S_H1;
        if (p->expect_id != DXL_ANY_ID && p->pkt.id != p->expect_id) {
            p->wrong_id++;
            return DXL_PARSE_WRONG_ID;
        }
        p->packets++;
        return DXL_PARSE_PACKET;
    }
}

dxl_parse_t dxl_parser_poll(dxl_parser_t *p)
{
    dxl_parse_t last = DXL_PARSE_MORE;
    while (p->q_len) {
        uint8_t b = p->queue[p->q_head];
        p->q_head = (uint8_t)((p->q_head + 1u) % QCAP);
        p->q_len--;
        dxl_parse_t r = step(p, b);
        if (r == DXL_PARSE_PACKET || r == DXL_PARSE_WRONG_ID) return r;
        if (r != DXL_PARSE_MORE) last = r;
    }
    return last;
}

dxl_parse_t dxl_parser_feed(dxl_parser_t *p, uint8_t byte)
{
    q_push_back(p, byte);
    return dxl_parser_poll(p);
}

/* Host link framing: CRC-16/CCITT-FALSE, COBS encoder and streaming decoder (see host_link.h). */
#include "host_link.h"

/* CRC-16/CCITT (polynomial 0x1021, MSB first) a nibble at a time: the remainders of the 16 nibble
 * values (32 B of flash; two lookups a byte, no data-dependent branches) */
static const uint16_t crc16_nibble[16] = {
    0x0000u, 0x1021u, 0x2042u, 0x3063u, 0x4084u, 0x50A5u, 0x60C6u, 0x70E7u,
    0x8108u, 0x9129u, 0xA14Au, 0xB16Bu, 0xC18Cu, 0xD1ADu, 0xE1CEu, 0xF1EFu,
};

uint16_t hl_crc16(const uint8_t *p, size_t n, uint16_t crc)
{
    for (size_t i = 0; i < n; i++) {
        crc = (uint16_t)((uint16_t)(crc << 4) ^ crc16_nibble[((crc >> 12) ^ (p[i] >> 4)) & 0x0Fu]);
        crc = (uint16_t)((uint16_t)(crc << 4) ^ crc16_nibble[((crc >> 12) ^ p[i]) & 0x0Fu]);
    }
    return crc;
}

size_t hl_frame_encode(uint8_t type, uint8_t seq, const uint8_t *payload, uint8_t len, uint8_t *out, size_t cap)
{
    uint8_t raw[HL_MAX_RAW];
    if (len > HL_MAX_PAYLOAD || cap < HL_MAX_WIRE) return 0;
    raw[0] = type;
    raw[1] = seq;
    raw[2] = len;
    for (uint8_t i = 0; i < len; i++) raw[HL_HEADER_SIZE + i] = payload[i];
    size_t n = HL_HEADER_SIZE + (size_t)len;
    uint16_t crc = hl_crc16(raw, n, 0xFFFFu);
    raw[n++] = (uint8_t)(crc >> 8);
    raw[n++] = (uint8_t)crc;
    /* COBS: each block = code byte (distance to the next zero, 0xFF = 254 data bytes, no zero) */
    size_t o = 0, code_at = o++;
    uint8_t code = 1;
    for (size_t i = 0; i < n; i++) {
        if (raw[i] == 0) {
            out[code_at] = code;
            code_at = o++;
            code = 1;
        } else {
            out[o++] = raw[i];
            if (++code == 0xFFu) {
                out[code_at] = code;
                code_at = o++;
                code = 1;
            }
        }
    }
    out[code_at] = code;
    out[o++] = 0;
    return o;
}

void hl_decoder_init(hl_decoder_t *d)
{
    d->n = 0;
    d->code = 0xFFu;
    d->left = 0;
    d->started = 0;
    d->overflow = 0;
    d->error = 0;
    d->err_type = 0;
    d->err_seq = 0;
}

static void restart(hl_decoder_t *d)
{
    d->n = 0;
    d->code = 0xFFu;
    d->left = 0;
    d->started = 0;
    d->overflow = 0;
}

static void put(hl_decoder_t *d, uint8_t b)
{
    if (d->n < HL_MAX_RAW)
        d->raw[d->n++] = b;
    else
        d->overflow = 1;
}

static hl_dec_result_t fail(hl_decoder_t *d, uint8_t reason)
{
    d->error = reason;
    d->err_type = d->n >= 1u ? d->raw[0] : 0;
    d->err_seq = d->n >= 2u ? d->raw[1] : 0;
    restart(d);
    return HL_DEC_ERROR;
}

hl_dec_result_t hl_decoder_push(hl_decoder_t *d, uint8_t byte, hl_frame_t *out)
{
    if (byte != 0) {
        if (!d->started) {
            d->started = 1;
            d->code = 0xFFu;   /* no implicit zero before the first block */
            d->left = 0;
        }
        if (d->left == 0) {
            if (d->code != 0xFFu) put(d, 0);   /* the zero a block of less than 254 bytes ended with */
            d->code = byte;
            d->left = (uint8_t)(byte - 1u);
        } else {
            put(d, byte);
            d->left--;
        }
        return HL_DEC_MORE;
    }
    /* delimiter */
    if (!d->started) return HL_DEC_MORE;
    if (d->overflow) return fail(d, HL_NACK_LENGTH);
    if (d->left != 0) return fail(d, HL_NACK_FRAMING);   /* block announced more bytes than came */
    if (d->n < HL_HEADER_SIZE + HL_CRC_SIZE) return fail(d, HL_NACK_LENGTH);
    uint16_t len = (uint16_t)(d->n - HL_HEADER_SIZE - HL_CRC_SIZE);
    if (len > HL_MAX_PAYLOAD || d->raw[2] != len) return fail(d, HL_NACK_LENGTH);
    uint16_t crc = hl_crc16(d->raw, (size_t)(d->n - HL_CRC_SIZE), 0xFFFFu);
    if (crc != (uint16_t)(((uint16_t)d->raw[d->n - 2u] << 8) | d->raw[d->n - 1u])) return fail(d, HL_NACK_CRC);
    out->type = d->raw[0];
    out->seq = d->raw[1];
    out->len = (uint8_t)len;
    for (uint16_t i = 0; i < len; i++) out->payload[i] = d->raw[HL_HEADER_SIZE + i];
    restart(d);
    return HL_DEC_FRAME;
}

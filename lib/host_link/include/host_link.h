/* marcha host link: framing of the messages between the host tool and the firmware.
 *
 * Wire format (docs/protocol.md):  COBS( type u8 | seq u8 | len u8 | payload[len] | crc16 BE ) 0x00
 * CRC-16/CCITT-FALSE over type..payload. The message layouts are generated from
 * host/marcha/data/protocol.toml into host_link_msgs.h (structs, hl_msg_pack/unpack).
 * Portable C: no heap, every buffer sized in host_link_config.h. */
#ifndef HOST_LINK_H
#define HOST_LINK_H

#include <stddef.h>
#include <stdint.h>

#include "host_link_config.h"
#include "host_link_msgs.h"

#ifdef __cplusplus
extern "C" {
#endif

/* CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no xorout); crc = 0xFFFF to start.
 * Check value: "123456789" -> 0x29B1. */
uint16_t hl_crc16(const uint8_t *p, size_t n, uint16_t crc);

/* Encode one frame into out (capacity cap, HL_MAX_WIRE is always enough), delimiter included.
 * Returns the number of bytes, or 0 when len > HL_MAX_PAYLOAD or cap is too small. */
size_t hl_frame_encode(uint8_t type, uint8_t seq, const uint8_t *payload, uint8_t len, uint8_t *out, size_t cap);

typedef struct {
    uint8_t type, seq, len;
    uint8_t payload[HL_MAX_PAYLOAD];
} hl_frame_t;

typedef enum {
    HL_DEC_MORE = 0,   /* byte taken, no frame complete */
    HL_DEC_FRAME = 1,  /* *out holds a frame whose length and CRC are right */
    HL_DEC_ERROR = 2   /* a frame ended but is bad: dec->error is HL_NACK_CRC / _LENGTH / _FRAMING */
} hl_dec_result_t;

/* Streaming COBS decoder, one byte at a time, bounded: at most HL_MAX_RAW bytes are kept; a longer
 * frame is dropped up to its delimiter and reported as HL_NACK_LENGTH. Empty frames (0x00 runs)
 * are ignored, so a host can send 0x00 to resynchronize. */
typedef struct {
    uint8_t raw[HL_MAX_RAW];
    uint16_t n;           /* decoded bytes so far */
    uint8_t code;         /* current COBS block code */
    uint8_t left;         /* data bytes left in the block */
    uint8_t started;      /* a non-zero byte was seen since the last delimiter */
    uint8_t overflow;     /* frame longer than HL_MAX_RAW */
    uint8_t error;        /* reason of the last HL_DEC_ERROR */
    uint8_t err_type;     /* best-effort type/seq of the last bad frame (0 when unknown) */
    uint8_t err_seq;
} hl_decoder_t;

void hl_decoder_init(hl_decoder_t *d);
hl_dec_result_t hl_decoder_push(hl_decoder_t *d, uint8_t byte, hl_frame_t *out);

#ifdef __cplusplus
}
#endif

#endif /* HOST_LINK_H */

/* libFuzzer target: the host link frame decoder and message unpacker on arbitrary bytes.
 * Checks, besides the sanitizers: every decoded frame's payload fits; a payload that unpacks
 * packs back to the same bytes; a decoded frame re-encodes and decodes to itself.
 * Run: make fuzz-link FUZZ_SECONDS=60 (-O2 and -max_len=1024, five largest wire frames: the Makefile;
 * libFuzzer's default 4096-byte inputs spent most of the time in traced compares per byte, see
 * docs/testing.md "Fuzzing") */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "host_link.h"

static void check(int ok)
{
    if (!ok) abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static hl_decoder_t dec;
    static hl_frame_t f, g;
    hl_decoder_init(&dec);
    for (size_t i = 0; i < size; i++) {
        hl_dec_result_t r = hl_decoder_push(&dec, data[i], &f);
        if (r == HL_DEC_ERROR) {
            check(dec.error == HL_NACK_CRC || dec.error == HL_NACK_LENGTH || dec.error == HL_NACK_FRAMING);
            continue;
        }
        if (r != HL_DEC_FRAME) continue;
        check(f.len <= HL_MAX_PAYLOAD);
        hl_msg_t m;
        hl_field_error_t err;
        uint8_t reason = hl_msg_unpack(f.type, f.payload, f.len, &m, &err);
        if (reason == 0) {
            uint8_t again[HL_MAX_PAYLOAD];
            int16_t n = hl_msg_pack(f.type, &m, again);
            check(n == f.len && memcmp(again, f.payload, (size_t)n) == 0);
        } else {
            check(reason == HL_NACK_UNKNOWN_TYPE || reason == HL_NACK_LENGTH || reason == HL_NACK_RANGE);
        }
        uint8_t wire[HL_MAX_WIRE];
        size_t w = hl_frame_encode(f.type, f.seq, f.payload, f.len, wire, sizeof wire);
        check(w > 0 && w <= HL_MAX_WIRE);
        hl_decoder_t d2;
        hl_decoder_init(&d2);
        int frames = 0;
        for (size_t k = 0; k < w; k++) {
            hl_dec_result_t r2 = hl_decoder_push(&d2, wire[k], &g);
            check(r2 != HL_DEC_ERROR);
            if (r2 == HL_DEC_FRAME) frames++;
        }
        check(frames == 1 && g.type == f.type && g.seq == f.seq && g.len == f.len &&
              memcmp(g.payload, f.payload, f.len) == 0);
    }
    return 0;
}

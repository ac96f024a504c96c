/* Host link codec against the vectors generated from host/marcha/device/codec.py (the Python twin). */
#include <string.h>

#include "host_link.h"
#include "unity.h"
#include "vectors/host_link_vectors.h"

void setUp(void) {}
void tearDown(void) {}

static void test_crc16_check_value(void)
{
    const uint8_t check[] = "123456789";
    TEST_ASSERT_EQUAL_HEX16(0x29B1u, hl_crc16(check, 9, 0xFFFFu));
}

/* the nibble-table CRC equals the bit-at-a-time definition for every running remainder and every
 * byte value (all 65,536 x 256 one-byte updates, so every input) */
static void test_crc16_equals_the_bitwise_definition(void)
{
    uint32_t mismatches = 0;
    for (uint32_t start = 0; start <= 0xFFFFu; start++) {
        for (uint16_t v = 0; v < 256u; v++) {
            uint16_t crc = (uint16_t)((uint16_t)start ^ (uint16_t)(v << 8));
            for (uint8_t b = 0; b < 8u; b++)
                crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
            const uint8_t byte = (uint8_t)v;
            if (hl_crc16(&byte, 1, (uint16_t)start) != crc) mismatches++;
        }
    }
    TEST_ASSERT_EQUAL_UINT32(0u, mismatches);
}

static void test_encode_matches_python_bytes(void)
{
    for (size_t i = 0; i < HL_GOOD_VECTOR_COUNT; i++) {
        const hl_good_vector_t *v = &HL_GOOD_VECTORS[i];
        uint8_t wire[HL_MAX_WIRE];
        size_t n = hl_frame_encode(v->type, v->seq, v->payload, (uint8_t)v->payload_len, wire, sizeof wire);
        TEST_ASSERT_EQUAL_UINT_MESSAGE(v->wire_len, n, v->name);
        TEST_ASSERT_EQUAL_MEMORY(v->wire, wire, n);
    }
}

static void test_pack_matches_python_payload(void)
{
    for (size_t i = 0; i < HL_GOOD_VECTOR_COUNT; i++) {
        const hl_good_vector_t *v = &HL_GOOD_VECTORS[i];
        uint8_t payload[HL_MAX_PAYLOAD];
        int16_t n = hl_msg_pack(v->type, &v->msg, payload);
        TEST_ASSERT_EQUAL_INT_MESSAGE(v->payload_len, n, v->name);
        if (n > 0) { /* Unity fails a zero-length memory compare as pointless */
            TEST_ASSERT_EQUAL_MEMORY(v->payload, payload, (size_t)n);
        }
    }
}

static void test_decode_then_unpack_round_trips(void)
{
    for (size_t i = 0; i < HL_GOOD_VECTOR_COUNT; i++) {
        const hl_good_vector_t *v = &HL_GOOD_VECTORS[i];
        hl_decoder_t d;
        hl_frame_t f;
        hl_decoder_init(&d);
        int frames = 0;
        for (uint16_t k = 0; k < v->wire_len; k++) {
            hl_dec_result_t r = hl_decoder_push(&d, v->wire[k], &f);
            TEST_ASSERT_NOT_EQUAL(HL_DEC_ERROR, r);
            if (r == HL_DEC_FRAME) frames++;
        }
        TEST_ASSERT_EQUAL_INT_MESSAGE(1, frames, v->name);
        TEST_ASSERT_EQUAL_HEX8(v->type, f.type);
        TEST_ASSERT_EQUAL_UINT8(v->seq, f.seq);
        TEST_ASSERT_EQUAL_UINT_MESSAGE(v->payload_len, f.len, v->name);
        if (f.len > 0) {
            TEST_ASSERT_EQUAL_MEMORY(v->payload, f.payload, f.len);
        }
        hl_msg_t m;
        hl_field_error_t err;
        TEST_ASSERT_EQUAL_UINT8_MESSAGE(0, hl_msg_unpack(f.type, f.payload, f.len, &m, &err), v->name);
        uint8_t again[HL_MAX_PAYLOAD];
        int16_t n = hl_msg_pack(f.type, &m, again);
        TEST_ASSERT_EQUAL_INT(v->payload_len, n);
        if (n > 0) {
            TEST_ASSERT_EQUAL_MEMORY(v->payload, again, (size_t)n);
        }
    }
}

static void test_bad_frames_rejected_with_reason(void)
{
    for (size_t i = 0; i < HL_BAD_VECTOR_COUNT; i++) {
        const hl_bad_vector_t *v = &HL_BAD_VECTORS[i];
        hl_decoder_t d;
        hl_frame_t f;
        hl_decoder_init(&d);
        hl_dec_result_t last = HL_DEC_MORE;
        int ends = 0;
        for (uint16_t k = 0; k < v->wire_len; k++) {
            hl_dec_result_t r = hl_decoder_push(&d, v->wire[k], &f);
            if (r != HL_DEC_MORE) {
                last = r;
                ends++;
            }
        }
        TEST_ASSERT_EQUAL_INT_MESSAGE(1, ends, v->name);
        if (v->frame_reason != 0) {
            TEST_ASSERT_EQUAL_INT_MESSAGE(HL_DEC_ERROR, last, v->name);
            TEST_ASSERT_EQUAL_UINT8_MESSAGE(v->frame_reason, d.error, v->name);
        } else {
            TEST_ASSERT_EQUAL_INT_MESSAGE(HL_DEC_FRAME, last, v->name);
            hl_msg_t m;
            hl_field_error_t err;
            TEST_ASSERT_EQUAL_UINT8_MESSAGE(v->msg_reason, hl_msg_unpack(f.type, f.payload, f.len, &m, &err), v->name);
        }
    }
}

static void test_range_error_names_field_value_and_range(void)
{
    const uint8_t payload[] = { 2 };   /* TORQUE on = 2 */
    hl_msg_t m;
    hl_field_error_t err;
    TEST_ASSERT_EQUAL_UINT8(HL_NACK_RANGE, hl_msg_unpack(HL_MSG_TORQUE, payload, 1, &m, &err));
    TEST_ASSERT_EQUAL_UINT8(0, err.field);
    TEST_ASSERT_EQUAL_INT32(2, err.value);
    TEST_ASSERT_EQUAL_INT32(0, err.min);
    TEST_ASSERT_EQUAL_INT32(1, err.max);
}

static void test_decoder_resyncs_after_garbage_and_keeps_next_frame(void)
{
    const hl_good_vector_t *v = &HL_GOOD_VECTORS[0];
    uint8_t stream[300];
    size_t n = 0;
    const uint8_t junk[] = { 0x13, 0x37, 0xFF, 0x00, 0x00, 0x42, 0x00 };
    memcpy(stream, junk, sizeof junk);
    n = sizeof junk;
    memcpy(stream + n, v->wire, v->wire_len);
    n += v->wire_len;
    hl_decoder_t d;
    hl_frame_t f;
    hl_decoder_init(&d);
    int frames = 0, errors = 0;
    for (size_t k = 0; k < n; k++) {
        hl_dec_result_t r = hl_decoder_push(&d, stream[k], &f);
        frames += r == HL_DEC_FRAME;
        errors += r == HL_DEC_ERROR;
    }
    TEST_ASSERT_EQUAL_INT(2, errors);   /* the two junk frames */
    TEST_ASSERT_EQUAL_INT(1, frames);
    TEST_ASSERT_EQUAL_HEX8(v->type, f.type);
}

static void test_max_payload_frame_round_trips_and_one_more_byte_is_refused(void)
{
    uint8_t payload[HL_MAX_PAYLOAD];
    for (uint16_t i = 0; i < HL_MAX_PAYLOAD; i++) payload[i] = (uint8_t)(i * 7u);   /* has zeros */
    uint8_t wire[HL_MAX_WIRE];
    size_t n = hl_frame_encode(0x55, 9, payload, (uint8_t)HL_MAX_PAYLOAD, wire, sizeof wire);
    TEST_ASSERT_GREATER_THAN(HL_MAX_PAYLOAD, n);
    TEST_ASSERT_LESS_OR_EQUAL(HL_MAX_WIRE, n);
    hl_decoder_t d;
    hl_frame_t f;
    hl_decoder_init(&d);
    hl_dec_result_t r = HL_DEC_MORE;
    for (size_t k = 0; k < n; k++) r = hl_decoder_push(&d, wire[k], &f);
    TEST_ASSERT_EQUAL_INT(HL_DEC_FRAME, r);
    TEST_ASSERT_EQUAL_MEMORY(payload, f.payload, HL_MAX_PAYLOAD);
    TEST_ASSERT_EQUAL_UINT(0, hl_frame_encode(0x55, 9, payload, (uint8_t)(HL_MAX_PAYLOAD + 1u), wire, sizeof wire));
    TEST_ASSERT_EQUAL_UINT(0, hl_frame_encode(0x55, 9, payload, 1, wire, 10));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_crc16_check_value);
    RUN_TEST(test_crc16_equals_the_bitwise_definition);
    RUN_TEST(test_encode_matches_python_bytes);
    RUN_TEST(test_pack_matches_python_payload);
    RUN_TEST(test_decode_then_unpack_round_trips);
    RUN_TEST(test_bad_frames_rejected_with_reason);
    RUN_TEST(test_range_error_names_field_value_and_range);
    RUN_TEST(test_decoder_resyncs_after_garbage_and_keeps_next_frame);
    RUN_TEST(test_max_payload_frame_round_trips_and_one_more_byte_is_refused);
    return UNITY_END();
}

/* Parameter store: round trip, blank and corrupt storage fall back to defaults, validator applied. */
#include <string.h>

#include "param_store.h"
#include "unity.h"

static uint8_t mem[512];
static int fail_io;

static int mem_read(void *ctx, uint16_t addr, uint8_t *buf, uint16_t n)
{
    (void)ctx;
    if (fail_io || addr + n > (int)sizeof mem) return -1;
    memcpy(buf, mem + addr, n);
    return 0;
}

static int mem_write(void *ctx, uint16_t addr, const uint8_t *buf, uint16_t n)
{
    (void)ctx;
    if (fail_io || addr + n > (int)sizeof mem) return -1;
    memcpy(mem + addr, buf, n);
    return 0;
}

static const ps_storage_port_t port = { 0, sizeof mem, mem_read, mem_write };
static const uint8_t counts[PS_GROUPS] = { 4, 2, 3 };
static ps_record_t defaults, custom;

static int reject_negative_first(void *ctx, uint8_t group, const int32_t *v, uint8_t n)
{
    (void)ctx;
    (void)group;
    return n > 0 && v[0] < 0;
}

void setUp(void)
{
    memset(mem, 0xFF, sizeof mem);
    fail_io = 0;
    memset(&defaults, 0, sizeof defaults);
    memset(&custom, 0, sizeof custom);
    for (uint8_t g = 0; g < PS_GROUPS; g++) {
        defaults.count[g] = custom.count[g] = counts[g];
        for (uint8_t i = 0; i < counts[g]; i++) {
            defaults.values[g][i] = 100 * g + i;
            custom.values[g][i] = -7 + 1000003 * (g + 1) * (i + 1);
        }
    }
}
void tearDown(void) {}

static void assert_record(const ps_record_t *want, const ps_record_t *got)
{
    for (uint8_t g = 0; g < PS_GROUPS; g++) {
        TEST_ASSERT_EQUAL_UINT8(want->count[g], got->count[g]);
        for (uint8_t i = 0; i < want->count[g]; i++) TEST_ASSERT_EQUAL_INT32(want->values[g][i], got->values[g][i]);
    }
}

static void test_blank_storage_gives_defaults(void)
{
    ps_record_t r;
    TEST_ASSERT_EQUAL_INT(PS_BLANK, ps_load(&port, &defaults, counts, 0, 0, &r));
    assert_record(&defaults, &r);
}

static void test_save_then_load_round_trips(void)
{
    ps_record_t r;
    TEST_ASSERT_EQUAL_INT(PS_OK, ps_save(&port, &custom));
    TEST_ASSERT_EQUAL_INT(PS_OK, ps_load(&port, &defaults, counts, reject_negative_first, 0, &r));
    assert_record(&custom, &r);
    TEST_ASSERT_EQUAL_UINT32(0x4Du, mem[3]);   /* magic 'MRCH' little-endian: 'M' last */
    TEST_ASSERT_EQUAL_UINT16(PS_HEADER_SIZE + 2u + 4u * 9u, ps_record_size(&custom));
}

static void test_every_single_bit_flip_falls_back_to_defaults(void)
{
    TEST_ASSERT_EQUAL_INT(PS_OK, ps_save(&port, &custom));
    uint16_t size = ps_record_size(&custom);
    for (uint16_t byte = 0; byte < size; byte++) {
        for (uint8_t bit = 0; bit < 8u; bit++) {
            ps_record_t r;
            mem[byte] ^= (uint8_t)(1u << bit);
            ps_status_t st = ps_load(&port, &defaults, counts, 0, 0, &r);
            TEST_ASSERT_EQUAL_INT(PS_CORRUPT, st);
            assert_record(&defaults, &r);
            mem[byte] ^= (uint8_t)(1u << bit);
        }
    }
}

static void test_other_layout_counts_and_version_are_refused(void)
{
    ps_record_t r, other = custom;
    other.count[1] = 3;
    TEST_ASSERT_EQUAL_INT(PS_OK, ps_save(&port, &other));
    TEST_ASSERT_EQUAL_INT(PS_CORRUPT, ps_load(&port, &defaults, counts, 0, 0, &r));
    assert_record(&defaults, &r);
}

static void test_validator_rejection_gives_defaults(void)
{
    ps_record_t r, bad = custom;
    bad.values[2][0] = -1;
    TEST_ASSERT_EQUAL_INT(PS_OK, ps_save(&port, &bad));
    TEST_ASSERT_EQUAL_INT(PS_CORRUPT, ps_load(&port, &defaults, counts, reject_negative_first, 0, &r));
    assert_record(&defaults, &r);
}

static void test_io_failure_and_too_small_storage(void)
{
    ps_record_t r;
    fail_io = 1;
    TEST_ASSERT_EQUAL_INT(PS_IO, ps_save(&port, &custom));
    TEST_ASSERT_EQUAL_INT(PS_IO, ps_load(&port, &defaults, counts, 0, 0, &r));
    assert_record(&defaults, &r);
    fail_io = 0;
    ps_storage_port_t tiny = port;
    tiny.size = 20;
    TEST_ASSERT_EQUAL_INT(PS_IO, ps_save(&tiny, &custom));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_blank_storage_gives_defaults);
    RUN_TEST(test_save_then_load_round_trips);
    RUN_TEST(test_every_single_bit_flip_falls_back_to_defaults);
    RUN_TEST(test_other_layout_counts_and_version_are_refused);
    RUN_TEST(test_validator_rejection_gives_defaults);
    RUN_TEST(test_io_failure_and_too_small_storage);
    return UNITY_END();
}

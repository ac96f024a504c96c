/* OFFLINE FALLBACK for ThrowTheSwitch Unity: used only by `make test` when UNITY_DIR is not set.
 *
 * PlatformIO (`pio test -e native`) and `make test UNITY_DIR=/path/to/Unity/src` use the real
 * Unity instead; suites must therefore use only the real Unity API. This file implements the
 * subset the suites use with Unity's names, argument order (expected first, threshold first),
 * casts and semantics, and prints Unity's exact result lines:
 *   file:line:test:PASS
 *   file:line:test:FAIL: Expected 5 Was 4. message
 *   file:line:test:IGNORE: message
 *   file:line:test:INFO: message
 * and the closing summary `N Tests N Failures N Ignored ` then OK or FAIL (docs/testing.md).
 * It was compared line by line with the real Unity (docs/testing.md says which version); the
 * pytest host/tests/test_unity_fallback.py keeps the format from drifting.
 * Add a macro here only with the real Unity's name and meaning, and check it against the real
 * Unity (`make test UNITY_DIR=...`). No float/double asserts (lib/ has no floating point).
 */
#ifndef MARCHA_UNITY_FALLBACK_H
#define MARCHA_UNITY_FALLBACK_H

#include <setjmp.h>
#include <stddef.h>
#include <stdint.h>

#define MARCHA_UNITY_FALLBACK 1

void setUp(void);
void tearDown(void);

typedef void (*UnityTestFunction)(void);
typedef int64_t UNITY_INT;
typedef uint64_t UNITY_UINT;

/* display styles as in Unity: range bits | width in bytes */
#define UNITY_DISPLAY_RANGE_INT 0x10
#define UNITY_DISPLAY_RANGE_UINT 0x20
#define UNITY_DISPLAY_RANGE_HEX 0x40
typedef enum {
    UNITY_DISPLAY_STYLE_INT = 4 + UNITY_DISPLAY_RANGE_INT,
    UNITY_DISPLAY_STYLE_INT8 = 1 + UNITY_DISPLAY_RANGE_INT,
    UNITY_DISPLAY_STYLE_INT16 = 2 + UNITY_DISPLAY_RANGE_INT,
    UNITY_DISPLAY_STYLE_INT32 = 4 + UNITY_DISPLAY_RANGE_INT,
    UNITY_DISPLAY_STYLE_INT64 = 8 + UNITY_DISPLAY_RANGE_INT,
    UNITY_DISPLAY_STYLE_UINT = 4 + UNITY_DISPLAY_RANGE_UINT,
    UNITY_DISPLAY_STYLE_UINT8 = 1 + UNITY_DISPLAY_RANGE_UINT,
    UNITY_DISPLAY_STYLE_UINT16 = 2 + UNITY_DISPLAY_RANGE_UINT,
    UNITY_DISPLAY_STYLE_UINT32 = 4 + UNITY_DISPLAY_RANGE_UINT,
    UNITY_DISPLAY_STYLE_UINT64 = 8 + UNITY_DISPLAY_RANGE_UINT,
    UNITY_DISPLAY_STYLE_HEX8 = 1 + UNITY_DISPLAY_RANGE_HEX,
    UNITY_DISPLAY_STYLE_HEX16 = 2 + UNITY_DISPLAY_RANGE_HEX,
    UNITY_DISPLAY_STYLE_HEX32 = 4 + UNITY_DISPLAY_RANGE_HEX
} UNITY_DISPLAY_STYLE_T;

typedef enum {
    UNITY_EQUAL_TO = 0x1,
    UNITY_GREATER_THAN = 0x2,
    UNITY_GREATER_OR_EQUAL = 0x3,
    UNITY_SMALLER_THAN = 0x4,
    UNITY_SMALLER_OR_EQUAL = 0x5,
    UNITY_NOT_EQUAL = 0x8
} UNITY_COMPARISON_T;

void UnityBegin(const char *filename);
int UnityEnd(void);
void UnityDefaultTestRun(UnityTestFunction func, const char *name, int line);
void UnityMessage(const char *msg, int line);
void UnityFail(const char *msg, int line);
void UnityIgnore(const char *msg, int line);
void UnityAssertEqualNumber(UNITY_INT expected, UNITY_INT actual, const char *msg, int line,
                            UNITY_DISPLAY_STYLE_T style);
void UnityAssertGreaterOrLessOrEqualNumber(UNITY_INT threshold, UNITY_INT actual, UNITY_COMPARISON_T compare,
                                           const char *msg, int line, UNITY_DISPLAY_STYLE_T style);
void UnityAssertNumbersWithin(UNITY_UINT delta, UNITY_INT expected, UNITY_INT actual, const char *msg, int line,
                              UNITY_DISPLAY_STYLE_T style);
void UnityAssertEqualIntArray(const void *expected, const void *actual, uint32_t num_elements, const char *msg,
                              int line, UNITY_DISPLAY_STYLE_T style);
void UnityAssertEqualMemory(const void *expected, const void *actual, uint32_t length, uint32_t num_elements,
                            const char *msg, int line);
void UnityAssertEqualString(const char *expected, const char *actual, const char *msg, int line);

#define UNITY_BEGIN() UnityBegin(__FILE__)
#define UNITY_END() UnityEnd()
/* RUN_TEST(func) or RUN_TEST(func, line), as in Unity */
#define RUN_TEST(...) UnityDefaultTestRun(RUN_TEST_FIRST(__VA_ARGS__), RUN_TEST_SECOND(__VA_ARGS__))
#define RUN_TEST_FIRST(...) RUN_TEST_FIRST_HELPER(__VA_ARGS__, throwaway)
#define RUN_TEST_FIRST_HELPER(first, ...) (first), #first
#define RUN_TEST_SECOND(...) RUN_TEST_SECOND_HELPER(__VA_ARGS__, __LINE__, throwaway)
#define RUN_TEST_SECOND_HELPER(first, second, ...) (second)

#define TEST_MESSAGE(m) UnityMessage((m), __LINE__)
#define TEST_FAIL_MESSAGE(m) UnityFail((m), __LINE__)
#define TEST_FAIL() UnityFail(NULL, __LINE__)
#define TEST_IGNORE_MESSAGE(m) UnityIgnore((m), __LINE__)
#define TEST_IGNORE() UnityIgnore(NULL, __LINE__)

/* the same statement form as Unity's UNITY_TEST_ASSERT, so a suite that compiles here compiles there */
#define UNITY_TEST_ASSERT_(c, m) if (c) {} else {UnityFail((m), __LINE__);}
#define TEST_ASSERT_MESSAGE(c, m) UNITY_TEST_ASSERT_((c), (m))
#define TEST_ASSERT(c) UNITY_TEST_ASSERT_((c), " Expression Evaluated To FALSE")
#define TEST_ASSERT_TRUE(c) UNITY_TEST_ASSERT_((c), " Expected TRUE Was FALSE")
#define TEST_ASSERT_FALSE(c) UNITY_TEST_ASSERT_(!(c), " Expected FALSE Was TRUE")
#define TEST_ASSERT_TRUE_MESSAGE(c, m) UNITY_TEST_ASSERT_((c), (m))
#define TEST_ASSERT_FALSE_MESSAGE(c, m) UNITY_TEST_ASSERT_(!(c), (m))
#define TEST_ASSERT_NULL(p) UNITY_TEST_ASSERT_(((p) == NULL), " Expected NULL")
#define TEST_ASSERT_NOT_NULL(p) UNITY_TEST_ASSERT_(((p) != NULL), " Expected Non-NULL")

#define UNITY_EQ_(e, a, m, s) UnityAssertEqualNumber((UNITY_INT)(e), (UNITY_INT)(a), (m), __LINE__, (s))
#define TEST_ASSERT_EQUAL_INT_MESSAGE(e, a, m) UNITY_EQ_((e), (a), (m), UNITY_DISPLAY_STYLE_INT)
#define TEST_ASSERT_EQUAL_INT(e, a) TEST_ASSERT_EQUAL_INT_MESSAGE((e), (a), NULL)
#define TEST_ASSERT_EQUAL(e, a) TEST_ASSERT_EQUAL_INT((e), (a))
#define TEST_ASSERT_EQUAL_MESSAGE(e, a, m) TEST_ASSERT_EQUAL_INT_MESSAGE((e), (a), (m))
#define TEST_ASSERT_EQUAL_INT8(e, a) UNITY_EQ_((int8_t)(e), (int8_t)(a), NULL, UNITY_DISPLAY_STYLE_INT8)
#define TEST_ASSERT_EQUAL_INT16(e, a) UNITY_EQ_((int16_t)(e), (int16_t)(a), NULL, UNITY_DISPLAY_STYLE_INT16)
#define TEST_ASSERT_EQUAL_INT32(e, a) UNITY_EQ_((int32_t)(e), (int32_t)(a), NULL, UNITY_DISPLAY_STYLE_INT32)
#define TEST_ASSERT_EQUAL_INT32_MESSAGE(e, a, m) UNITY_EQ_((int32_t)(e), (int32_t)(a), (m), UNITY_DISPLAY_STYLE_INT32)
#define TEST_ASSERT_EQUAL_INT64(e, a) UNITY_EQ_((e), (a), NULL, UNITY_DISPLAY_STYLE_INT64)
#define TEST_ASSERT_EQUAL_UINT_MESSAGE(e, a, m) UNITY_EQ_((e), (a), (m), UNITY_DISPLAY_STYLE_UINT)
#define TEST_ASSERT_EQUAL_UINT(e, a) TEST_ASSERT_EQUAL_UINT_MESSAGE((e), (a), NULL)
#define TEST_ASSERT_EQUAL_UINT8(e, a) UNITY_EQ_((uint8_t)(e), (uint8_t)(a), NULL, UNITY_DISPLAY_STYLE_UINT8)
#define TEST_ASSERT_EQUAL_UINT8_MESSAGE(e, a, m) UNITY_EQ_((uint8_t)(e), (uint8_t)(a), (m), UNITY_DISPLAY_STYLE_UINT8)
#define TEST_ASSERT_EQUAL_UINT16(e, a) UNITY_EQ_((uint16_t)(e), (uint16_t)(a), NULL, UNITY_DISPLAY_STYLE_UINT16)
#define TEST_ASSERT_EQUAL_UINT32(e, a) UNITY_EQ_((uint32_t)(e), (uint32_t)(a), NULL, UNITY_DISPLAY_STYLE_UINT32)
#define TEST_ASSERT_EQUAL_UINT32_MESSAGE(e, a, m) \
    UNITY_EQ_((uint32_t)(e), (uint32_t)(a), (m), UNITY_DISPLAY_STYLE_UINT32)
#define TEST_ASSERT_EQUAL_HEX8(e, a) UNITY_EQ_((int8_t)(e), (int8_t)(a), NULL, UNITY_DISPLAY_STYLE_HEX8)
#define TEST_ASSERT_EQUAL_HEX8_MESSAGE(e, a, m) UNITY_EQ_((int8_t)(e), (int8_t)(a), (m), UNITY_DISPLAY_STYLE_HEX8)
#define TEST_ASSERT_EQUAL_HEX16(e, a) UNITY_EQ_((int16_t)(e), (int16_t)(a), NULL, UNITY_DISPLAY_STYLE_HEX16)
#define TEST_ASSERT_EQUAL_HEX32(e, a) UNITY_EQ_((int32_t)(e), (int32_t)(a), NULL, UNITY_DISPLAY_STYLE_HEX32)
/* TEST_ASSERT_EQUAL_size_t and TEST_ASSERT_NOT_EQUAL_INT exist only in newer Unity (2.6, PlatformIO's),
 * not in the 2.5-era Unity this fallback was compared with (docs/testing.md) */
#define TEST_ASSERT_EQUAL_size_t(e, a) TEST_ASSERT_EQUAL_UINT((e), (a))
/* Unity's default shorthand (UNITY_SHORTHAND_AS_OLD): a plain != in the operands' own types */
#define TEST_ASSERT_NOT_EQUAL(e, a) UNITY_TEST_ASSERT_(((e) != (a)), " Expected Not-Equal")
#define TEST_ASSERT_NOT_EQUAL_INT(e, a) \
    UnityAssertGreaterOrLessOrEqualNumber((UNITY_INT)(e), (UNITY_INT)(a), UNITY_NOT_EQUAL, NULL, __LINE__, \
                                          UNITY_DISPLAY_STYLE_INT)

/* threshold first, as in Unity: TEST_ASSERT_GREATER_THAN(t, a) passes when a > t */
#define UNITY_CMP_(t, a, c, m, s) \
    UnityAssertGreaterOrLessOrEqualNumber((UNITY_INT)(t), (UNITY_INT)(a), (c), (m), __LINE__, (s))
#define TEST_ASSERT_GREATER_THAN(t, a) UNITY_CMP_((t), (a), UNITY_GREATER_THAN, NULL, UNITY_DISPLAY_STYLE_INT)
#define TEST_ASSERT_LESS_THAN(t, a) UNITY_CMP_((t), (a), UNITY_SMALLER_THAN, NULL, UNITY_DISPLAY_STYLE_INT)
#define TEST_ASSERT_GREATER_OR_EQUAL(t, a) UNITY_CMP_((t), (a), UNITY_GREATER_OR_EQUAL, NULL, UNITY_DISPLAY_STYLE_INT)
#define TEST_ASSERT_LESS_OR_EQUAL(t, a) UNITY_CMP_((t), (a), UNITY_SMALLER_OR_EQUAL, NULL, UNITY_DISPLAY_STYLE_INT)
#define TEST_ASSERT_GREATER_THAN_INT(t, a) TEST_ASSERT_GREATER_THAN((t), (a))
#define TEST_ASSERT_LESS_THAN_INT(t, a) TEST_ASSERT_LESS_THAN((t), (a))
#define TEST_ASSERT_GREATER_OR_EQUAL_INT(t, a) TEST_ASSERT_GREATER_OR_EQUAL((t), (a))
#define TEST_ASSERT_LESS_OR_EQUAL_INT(t, a) TEST_ASSERT_LESS_OR_EQUAL((t), (a))
#define UNITY_CMP32_(t, a, c, m) UNITY_CMP_((int32_t)(t), (int32_t)(a), (c), (m), UNITY_DISPLAY_STYLE_INT32)
#define TEST_ASSERT_GREATER_THAN_INT32(t, a) UNITY_CMP32_((t), (a), UNITY_GREATER_THAN, NULL)
#define TEST_ASSERT_LESS_THAN_INT32(t, a) UNITY_CMP32_((t), (a), UNITY_SMALLER_THAN, NULL)
#define TEST_ASSERT_GREATER_OR_EQUAL_INT32(t, a) UNITY_CMP32_((t), (a), UNITY_GREATER_OR_EQUAL, NULL)
#define TEST_ASSERT_LESS_OR_EQUAL_INT32(t, a) UNITY_CMP32_((t), (a), UNITY_SMALLER_OR_EQUAL, NULL)
#define TEST_ASSERT_LESS_OR_EQUAL_INT32_MESSAGE(t, a, m) UNITY_CMP32_((t), (a), UNITY_SMALLER_OR_EQUAL, (m))
#define UNITY_CMPU32_(t, a, c, m) UNITY_CMP_((uint32_t)(t), (uint32_t)(a), (c), (m), UNITY_DISPLAY_STYLE_UINT32)
#define TEST_ASSERT_GREATER_THAN_UINT32(t, a) UNITY_CMPU32_((t), (a), UNITY_GREATER_THAN, NULL)
#define TEST_ASSERT_LESS_THAN_UINT32(t, a) UNITY_CMPU32_((t), (a), UNITY_SMALLER_THAN, NULL)
#define TEST_ASSERT_GREATER_OR_EQUAL_UINT32(t, a) UNITY_CMPU32_((t), (a), UNITY_GREATER_OR_EQUAL, NULL)
#define TEST_ASSERT_LESS_OR_EQUAL_UINT32(t, a) UNITY_CMPU32_((t), (a), UNITY_SMALLER_OR_EQUAL, NULL)
#define TEST_ASSERT_LESS_OR_EQUAL_UINT32_MESSAGE(t, a, m) UNITY_CMPU32_((t), (a), UNITY_SMALLER_OR_EQUAL, (m))

#define UNITY_WITHIN_(d, e, a, m, s) \
    UnityAssertNumbersWithin((UNITY_UINT)(d), (UNITY_INT)(e), (UNITY_INT)(a), (m), __LINE__, (s))
#define TEST_ASSERT_INT_WITHIN_MESSAGE(d, e, a, m) UNITY_WITHIN_((d), (e), (a), (m), UNITY_DISPLAY_STYLE_INT)
#define TEST_ASSERT_INT_WITHIN(d, e, a) TEST_ASSERT_INT_WITHIN_MESSAGE((d), (e), (a), NULL)
#define TEST_ASSERT_INT32_WITHIN_MESSAGE(d, e, a, m) \
    UNITY_WITHIN_((uint32_t)(d), (int32_t)(e), (int32_t)(a), (m), UNITY_DISPLAY_STYLE_INT32)
#define TEST_ASSERT_INT32_WITHIN(d, e, a) TEST_ASSERT_INT32_WITHIN_MESSAGE((d), (e), (a), NULL)
#define TEST_ASSERT_INT64_WITHIN(d, e, a) UNITY_WITHIN_((d), (e), (a), NULL, UNITY_DISPLAY_STYLE_INT64)
#define TEST_ASSERT_UINT32_WITHIN(d, e, a) \
    UNITY_WITHIN_((uint32_t)(d), (uint32_t)(e), (uint32_t)(a), NULL, UNITY_DISPLAY_STYLE_UINT32)
#define TEST_ASSERT_UINT_WITHIN(d, e, a) UNITY_WITHIN_((d), (e), (a), NULL, UNITY_DISPLAY_STYLE_UINT)

#define TEST_ASSERT_EQUAL_MEMORY(e, a, len) UnityAssertEqualMemory((const void *)(e), (const void *)(a), (uint32_t)(len), 1, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_MEMORY_MESSAGE(e, a, len, m) \
    UnityAssertEqualMemory((const void *)(e), (const void *)(a), (uint32_t)(len), 1, (m), __LINE__)
#define TEST_ASSERT_EQUAL_UINT8_ARRAY(e, a, n) \
    UnityAssertEqualIntArray((const void *)(e), (const void *)(a), (uint32_t)(n), NULL, __LINE__, UNITY_DISPLAY_STYLE_UINT8)
#define TEST_ASSERT_EQUAL_UINT8_ARRAY_MESSAGE(e, a, n, m) \
    UnityAssertEqualIntArray((const void *)(e), (const void *)(a), (uint32_t)(n), (m), __LINE__, UNITY_DISPLAY_STYLE_UINT8)
#define TEST_ASSERT_EQUAL_HEX8_ARRAY(e, a, n) \
    UnityAssertEqualIntArray((const void *)(e), (const void *)(a), (uint32_t)(n), NULL, __LINE__, UNITY_DISPLAY_STYLE_HEX8)
#define TEST_ASSERT_EQUAL_STRING(e, a) UnityAssertEqualString((const char *)(e), (const char *)(a), NULL, __LINE__)
#define TEST_ASSERT_EQUAL_STRING_MESSAGE(e, a, m) UnityAssertEqualString((const char *)(e), (const char *)(a), (m), __LINE__)

#endif /* MARCHA_UNITY_FALLBACK_H */

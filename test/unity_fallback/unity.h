/* OFFLINE FALLBACK for ThrowTheSwitch Unity: used only by `make test` when UNITY_DIR is not set.
 *
 * PlatformIO (`pio test -e native`) and `make test UNITY_DIR=/path/to/Unity/src` use the real
 * Unity instead; suites must therefore use only the real Unity API. This file implements the
 * subset the suites use, with Unity's semantics (argument order: expected first, threshold
 * first) and Unity's output lines ("file:line:test:PASS", "N Tests N Failures N Ignored").
 * Add a macro here only with the real Unity's name and meaning.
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

void UnityBegin(const char *filename);
int UnityEnd(void);
void UnityDefaultTestRun(UnityTestFunction func, const char *name, int line);
void UnityMessage(const char *msg, int line);
void UnityFail(const char *msg, int line);
void UnityIgnore(const char *msg, int line);
void UnityAssertIntCompare(int cmp, int64_t threshold, int64_t actual, const char *msg, int line, int is_unsigned);
void UnityAssertIntWithin(uint64_t delta, int64_t expected, int64_t actual, const char *msg, int line, int is_unsigned);
void UnityAssertMemory(const void *expected, const void *actual, size_t len, size_t count, const char *msg, int line);
void UnityAssertString(const char *expected, const char *actual, const char *msg, int line);

#define UNITY_CMP_EQ 0
#define UNITY_CMP_NE 1
#define UNITY_CMP_GT 2
#define UNITY_CMP_LT 3
#define UNITY_CMP_GE 4
#define UNITY_CMP_LE 5

#define UNITY_BEGIN() UnityBegin(__FILE__)
#define UNITY_END() UnityEnd()
#define RUN_TEST(func) UnityDefaultTestRun(func, #func, __LINE__)

#define TEST_MESSAGE(m) UnityMessage((m), __LINE__)
#define TEST_FAIL_MESSAGE(m) UnityFail((m), __LINE__)
#define TEST_FAIL() UnityFail(NULL, __LINE__)
#define TEST_IGNORE_MESSAGE(m) UnityIgnore((m), __LINE__)
#define TEST_IGNORE() UnityIgnore(NULL, __LINE__)

#define TEST_ASSERT_MESSAGE(c, m) do { if (!(c)) UnityFail((m) ? (m) : "Expression Evaluated To FALSE", __LINE__); } while (0)
#define TEST_ASSERT(c) TEST_ASSERT_MESSAGE((c), "Expression Evaluated To FALSE")
#define TEST_ASSERT_TRUE(c) TEST_ASSERT_MESSAGE((c), "Expected TRUE Was FALSE")
#define TEST_ASSERT_FALSE(c) TEST_ASSERT_MESSAGE(!(c), "Expected FALSE Was TRUE")
#define TEST_ASSERT_TRUE_MESSAGE(c, m) TEST_ASSERT_MESSAGE((c), (m))
#define TEST_ASSERT_FALSE_MESSAGE(c, m) TEST_ASSERT_MESSAGE(!(c), (m))
#define TEST_ASSERT_NULL(p) TEST_ASSERT_MESSAGE((p) == NULL, "Expected NULL")
#define TEST_ASSERT_NOT_NULL(p) TEST_ASSERT_MESSAGE((p) != NULL, "Expected Non-NULL")

#define UNITY_ICMP_(cmp, t, a, m, u) UnityAssertIntCompare((cmp), (int64_t)(t), (int64_t)(a), (m), __LINE__, (u))
#define TEST_ASSERT_EQUAL_INT_MESSAGE(e, a, m) UNITY_ICMP_(UNITY_CMP_EQ, (e), (a), (m), 0)
#define TEST_ASSERT_EQUAL_INT(e, a) TEST_ASSERT_EQUAL_INT_MESSAGE((e), (a), NULL)
#define TEST_ASSERT_EQUAL(e, a) TEST_ASSERT_EQUAL_INT((e), (a))
#define TEST_ASSERT_EQUAL_MESSAGE(e, a, m) TEST_ASSERT_EQUAL_INT_MESSAGE((e), (a), (m))
#define TEST_ASSERT_EQUAL_INT8(e, a) TEST_ASSERT_EQUAL_INT((int8_t)(e), (int8_t)(a))
#define TEST_ASSERT_EQUAL_INT16(e, a) TEST_ASSERT_EQUAL_INT((int16_t)(e), (int16_t)(a))
#define TEST_ASSERT_EQUAL_INT32(e, a) TEST_ASSERT_EQUAL_INT((int32_t)(e), (int32_t)(a))
#define TEST_ASSERT_EQUAL_INT64(e, a) TEST_ASSERT_EQUAL_INT((int64_t)(e), (int64_t)(a))
#define TEST_ASSERT_EQUAL_INT32_MESSAGE(e, a, m) TEST_ASSERT_EQUAL_INT_MESSAGE((int32_t)(e), (int32_t)(a), (m))
#define TEST_ASSERT_EQUAL_UINT_MESSAGE(e, a, m) UNITY_ICMP_(UNITY_CMP_EQ, (e), (a), (m), 1)
#define TEST_ASSERT_EQUAL_UINT(e, a) TEST_ASSERT_EQUAL_UINT_MESSAGE((e), (a), NULL)
#define TEST_ASSERT_EQUAL_UINT8(e, a) TEST_ASSERT_EQUAL_UINT((uint8_t)(e), (uint8_t)(a))
#define TEST_ASSERT_EQUAL_UINT16(e, a) TEST_ASSERT_EQUAL_UINT((uint16_t)(e), (uint16_t)(a))
#define TEST_ASSERT_EQUAL_UINT32(e, a) TEST_ASSERT_EQUAL_UINT((uint32_t)(e), (uint32_t)(a))
#define TEST_ASSERT_EQUAL_UINT32_MESSAGE(e, a, m) TEST_ASSERT_EQUAL_UINT_MESSAGE((uint32_t)(e), (uint32_t)(a), (m))
#define TEST_ASSERT_EQUAL_UINT8_MESSAGE(e, a, m) TEST_ASSERT_EQUAL_UINT_MESSAGE((uint8_t)(e), (uint8_t)(a), (m))
#define TEST_ASSERT_EQUAL_HEX8(e, a) TEST_ASSERT_EQUAL_UINT8((e), (a))
#define TEST_ASSERT_EQUAL_HEX16(e, a) TEST_ASSERT_EQUAL_UINT16((e), (a))
#define TEST_ASSERT_EQUAL_HEX32(e, a) TEST_ASSERT_EQUAL_UINT32((e), (a))
#define TEST_ASSERT_EQUAL_HEX8_MESSAGE(e, a, m) TEST_ASSERT_EQUAL_UINT8_MESSAGE((e), (a), (m))
#define TEST_ASSERT_EQUAL_size_t(e, a) TEST_ASSERT_EQUAL_UINT((size_t)(e), (size_t)(a))
#define TEST_ASSERT_NOT_EQUAL(e, a) UNITY_ICMP_(UNITY_CMP_NE, (e), (a), NULL, 0)
#define TEST_ASSERT_NOT_EQUAL_INT(e, a) TEST_ASSERT_NOT_EQUAL((e), (a))

/* threshold first, as in Unity: TEST_ASSERT_GREATER_THAN(t, a) passes when a > t */
#define TEST_ASSERT_GREATER_THAN(t, a) UNITY_ICMP_(UNITY_CMP_GT, (t), (a), NULL, 0)
#define TEST_ASSERT_LESS_THAN(t, a) UNITY_ICMP_(UNITY_CMP_LT, (t), (a), NULL, 0)
#define TEST_ASSERT_GREATER_OR_EQUAL(t, a) UNITY_ICMP_(UNITY_CMP_GE, (t), (a), NULL, 0)
#define TEST_ASSERT_LESS_OR_EQUAL(t, a) UNITY_ICMP_(UNITY_CMP_LE, (t), (a), NULL, 0)
#define TEST_ASSERT_GREATER_THAN_INT(t, a) TEST_ASSERT_GREATER_THAN((t), (a))
#define TEST_ASSERT_LESS_THAN_INT(t, a) TEST_ASSERT_LESS_THAN((t), (a))
#define TEST_ASSERT_GREATER_OR_EQUAL_INT(t, a) TEST_ASSERT_GREATER_OR_EQUAL((t), (a))
#define TEST_ASSERT_LESS_OR_EQUAL_INT(t, a) TEST_ASSERT_LESS_OR_EQUAL((t), (a))
#define TEST_ASSERT_GREATER_THAN_INT32(t, a) TEST_ASSERT_GREATER_THAN((int32_t)(t), (int32_t)(a))
#define TEST_ASSERT_LESS_THAN_INT32(t, a) TEST_ASSERT_LESS_THAN((int32_t)(t), (int32_t)(a))
#define TEST_ASSERT_GREATER_OR_EQUAL_INT32(t, a) TEST_ASSERT_GREATER_OR_EQUAL((int32_t)(t), (int32_t)(a))
#define TEST_ASSERT_LESS_OR_EQUAL_INT32(t, a) TEST_ASSERT_LESS_OR_EQUAL((int32_t)(t), (int32_t)(a))
#define TEST_ASSERT_GREATER_THAN_UINT32(t, a) UNITY_ICMP_(UNITY_CMP_GT, (uint32_t)(t), (uint32_t)(a), NULL, 1)
#define TEST_ASSERT_LESS_THAN_UINT32(t, a) UNITY_ICMP_(UNITY_CMP_LT, (uint32_t)(t), (uint32_t)(a), NULL, 1)
#define TEST_ASSERT_GREATER_OR_EQUAL_UINT32(t, a) UNITY_ICMP_(UNITY_CMP_GE, (uint32_t)(t), (uint32_t)(a), NULL, 1)
#define TEST_ASSERT_LESS_OR_EQUAL_UINT32(t, a) UNITY_ICMP_(UNITY_CMP_LE, (uint32_t)(t), (uint32_t)(a), NULL, 1)
#define TEST_ASSERT_LESS_OR_EQUAL_UINT32_MESSAGE(t, a, m) UNITY_ICMP_(UNITY_CMP_LE, (uint32_t)(t), (uint32_t)(a), (m), 1)
#define TEST_ASSERT_LESS_OR_EQUAL_INT32_MESSAGE(t, a, m) UNITY_ICMP_(UNITY_CMP_LE, (int32_t)(t), (int32_t)(a), (m), 0)

#define TEST_ASSERT_INT_WITHIN_MESSAGE(d, e, a, m) UnityAssertIntWithin((uint64_t)(d), (int64_t)(e), (int64_t)(a), (m), __LINE__, 0)
#define TEST_ASSERT_INT_WITHIN(d, e, a) TEST_ASSERT_INT_WITHIN_MESSAGE((d), (e), (a), NULL)
#define TEST_ASSERT_INT32_WITHIN(d, e, a) TEST_ASSERT_INT_WITHIN((d), (int32_t)(e), (int32_t)(a))
#define TEST_ASSERT_INT32_WITHIN_MESSAGE(d, e, a, m) TEST_ASSERT_INT_WITHIN_MESSAGE((d), (int32_t)(e), (int32_t)(a), (m))
#define TEST_ASSERT_INT64_WITHIN(d, e, a) TEST_ASSERT_INT_WITHIN((d), (int64_t)(e), (int64_t)(a))
#define TEST_ASSERT_UINT32_WITHIN(d, e, a) UnityAssertIntWithin((uint64_t)(d), (int64_t)(uint32_t)(e), (int64_t)(uint32_t)(a), NULL, __LINE__, 1)
#define TEST_ASSERT_UINT_WITHIN(d, e, a) TEST_ASSERT_UINT32_WITHIN((d), (e), (a))

#define TEST_ASSERT_EQUAL_MEMORY(e, a, len) UnityAssertMemory((e), (a), (len), 1, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_MEMORY_MESSAGE(e, a, len, m) UnityAssertMemory((e), (a), (len), 1, (m), __LINE__)
#define TEST_ASSERT_EQUAL_UINT8_ARRAY(e, a, n) UnityAssertMemory((e), (a), (n), 1, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_HEX8_ARRAY(e, a, n) UnityAssertMemory((e), (a), (n), 1, NULL, __LINE__)
#define TEST_ASSERT_EQUAL_UINT8_ARRAY_MESSAGE(e, a, n, m) UnityAssertMemory((e), (a), (n), 1, (m), __LINE__)
#define TEST_ASSERT_EQUAL_STRING(e, a) UnityAssertString((e), (a), NULL, __LINE__)
#define TEST_ASSERT_EQUAL_STRING_MESSAGE(e, a, m) UnityAssertString((e), (a), (m), __LINE__)

#endif /* MARCHA_UNITY_FALLBACK_H */

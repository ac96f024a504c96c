/* OFFLINE FALLBACK for ThrowTheSwitch Unity: see unity.h. */
#include "unity.h"

#include <inttypes.h>
#include <stdio.h>
#include <string.h>

static struct {
    const char *file;
    const char *test;
    int line;
    unsigned tests, failures, ignored;
    int failed, was_ignored;
    jmp_buf abort_frame;
} U;

void UnityBegin(const char *filename)
{
    memset(&U, 0, sizeof U);
    U.file = filename;
}

static void finish_test(void)
{
    if (U.was_ignored) {
        U.ignored++;
    } else if (U.failed) {
        U.failures++;
    } else {
        printf("%s:%d:%s:PASS\n", U.file, U.line, U.test);
    }
}

void UnityDefaultTestRun(UnityTestFunction func, const char *name, int line)
{
    U.test = name;
    U.line = line;
    U.failed = 0;
    U.was_ignored = 0;
    U.tests++;
    if (setjmp(U.abort_frame) == 0) {
        setUp();
        func();
    }
    if (setjmp(U.abort_frame) == 0) {
        tearDown();
    }
    finish_test();
    fflush(stdout);
}

int UnityEnd(void)
{
    printf("\n-----------------------\n%u Tests %u Failures %u Ignored \n%s\n", U.tests, U.failures, U.ignored,
           U.failures ? "FAIL" : "OK");
    fflush(stdout);
    return (int)U.failures;
}

void UnityMessage(const char *msg, int line)
{
    printf("%s:%d:%s:INFO: %s\n", U.file, line, U.test ? U.test : "", msg ? msg : "");
}

static void fail_line(int line, const char *what, const char *msg)
{
    printf("%s:%d:%s:FAIL: %s%s%s\n", U.file, line, U.test, what, msg ? ". " : "", msg ? msg : "");
    U.failed = 1;
    longjmp(U.abort_frame, 1);
}

void UnityFail(const char *msg, int line)
{
    fail_line(line, msg ? msg : "", NULL);
}

void UnityIgnore(const char *msg, int line)
{
    printf("%s:%d:%s:IGNORE%s%s\n", U.file, line, U.test, msg ? ": " : "", msg ? msg : "");
    U.was_ignored = 1;
    longjmp(U.abort_frame, 1);
}

static int compare(int cmp, int64_t t, int64_t a, int is_unsigned)
{
    if (is_unsigned) {
        uint64_t ut = (uint64_t)t, ua = (uint64_t)a;
        switch (cmp) {
        case UNITY_CMP_EQ: return ua == ut;
        case UNITY_CMP_NE: return ua != ut;
        case UNITY_CMP_GT: return ua > ut;
        case UNITY_CMP_LT: return ua < ut;
        case UNITY_CMP_GE: return ua >= ut;
        default: return ua <= ut;
        }
    }
    switch (cmp) {
    case UNITY_CMP_EQ: return a == t;
    case UNITY_CMP_NE: return a != t;
    case UNITY_CMP_GT: return a > t;
    case UNITY_CMP_LT: return a < t;
    case UNITY_CMP_GE: return a >= t;
    default: return a <= t;
    }
}

void UnityAssertIntCompare(int cmp, int64_t threshold, int64_t actual, const char *msg, int line, int is_unsigned)
{
    static const char *const words[] = { "", "Not ", "greater than ", "less than ", "greater or equal to ",
                                         "less or equal to " };
    if (compare(cmp, threshold, actual, is_unsigned)) {
        return;
    }
    char buf[160];
    if (cmp == UNITY_CMP_EQ) {
        snprintf(buf, sizeof buf, "Expected %" PRId64 " Was %" PRId64, threshold, actual);
    } else {
        snprintf(buf, sizeof buf, "Expected %s%" PRId64 " Was %" PRId64, words[cmp], threshold, actual);
    }
    fail_line(line, buf, msg);
}

void UnityAssertIntWithin(uint64_t delta, int64_t expected, int64_t actual, const char *msg, int line, int is_unsigned)
{
    uint64_t diff = actual > expected ? (uint64_t)(actual - expected) : (uint64_t)(expected - actual);
    (void)is_unsigned;
    if (diff <= delta) {
        return;
    }
    char buf[160];
    snprintf(buf, sizeof buf, "Values Not Within Delta %" PRIu64 " Expected %" PRId64 " Was %" PRId64, delta,
             expected, actual);
    fail_line(line, buf, msg);
}

void UnityAssertMemory(const void *expected, const void *actual, size_t len, size_t count, const char *msg, int line)
{
    const uint8_t *e = expected, *a = actual;
    for (size_t i = 0; i < len * count; ++i) {
        if (e[i] != a[i]) {
            char buf[120];
            snprintf(buf, sizeof buf, "Memory Mismatch. Byte %zu Expected 0x%02X Was 0x%02X", i, e[i], a[i]);
            fail_line(line, buf, msg);
        }
    }
}

void UnityAssertString(const char *expected, const char *actual, const char *msg, int line)
{
    if (expected && actual && strcmp(expected, actual) == 0) {
        return;
    }
    char buf[200];
    snprintf(buf, sizeof buf, "Expected '%s' Was '%s'", expected ? expected : "NULL", actual ? actual : "NULL");
    fail_line(line, buf, msg);
}

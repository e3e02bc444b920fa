/*
 * sr_test.h - a minimal C test harness: CHECK records a failure with file
 * and line and carries on; sr_test_done() prints the plain closing line
 * "N passed, N failed" and returns the exit status.
 */
#ifndef SR_TEST_H
#define SR_TEST_H

#include <stdio.h>
#include <stdlib.h>


static int sr_test_pass, sr_test_fail;

#define CHECK(cond, ...) do { \
    if (cond) { sr_test_pass++; } else { \
        sr_test_fail++; \
        fprintf(stderr, "%s:%d: check failed: %s: ", __FILE__, __LINE__, #cond); \
        fprintf(stderr, __VA_ARGS__); fputc('\n', stderr); \
    } } while (0)

static inline int sr_test_done(const char *name)
{
    printf("%s: %d passed, %d failed\n", name, sr_test_pass, sr_test_fail);
    return sr_test_fail ? 1 : 0;
}

#endif

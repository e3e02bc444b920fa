/*
 * sr_test_support.c - what the core needs from its port in the C test
 * builds: with SR_ASSERTS=1 a failed SR_ASSERT aborts the test program.
 */
#include <stdio.h>
#include <stdlib.h>
#include "sr_config.h"

void sr_assert_fail(const char *file, int line)
{
    fprintf(stderr, "%s:%d: SR_ASSERT failed\n", file, line);
    abort();
}

/* A minimal test harness: CHECK records a failure with its line and goes on, so one run
 * reports every broken property; main returns the failure count. */
#ifndef SIXPOLE_TEST_CHECK_H
#define SIXPOLE_TEST_CHECK_H

#include <math.h>
#include <stdio.h>

static int check_failures;
static int check_count;

#define CHECK(cond)                                                                   \
    do {                                                                              \
        ++check_count;                                                                \
        if (!(cond)) {                                                                \
            ++check_failures;                                                         \
            printf("%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);           \
        }                                                                             \
    } while (0)

#define CHECK_CLOSE(got, want, tol)                                                   \
    do {                                                                              \
        const double got_ = (double)(got);                                            \
        const double want_ = (double)(want);                                          \
        ++check_count;                                                                \
        if (!(fabs(got_ - want_) <= (tol))) {                                         \
            ++check_failures;                                                         \
            printf("%s:%d: %s = %.17g, expected %.17g (tolerance %.3g)\n", __FILE__,  \
                   __LINE__, #got, got_, want_, (double)(tol));                       \
        }                                                                             \
    } while (0)

static int check_report(const char *name)
{
    printf("%s: %d checks, %d failed\n", name, check_count, check_failures);
    return check_failures == 0 ? 0 : 1;
}

#endif

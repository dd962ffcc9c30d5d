/* Minimal unit-test harness: each test binary runs its cases and prints one line per case,
 * "PASS name" or "FAIL name: why", which tests/run counts. A failed CHECK ends its case. */
#ifndef AVFACE_CHECK_H
#define AVFACE_CHECK_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static int check_failed_cases;
static int check_case_failed;

#define CHECK(cond)                                                                          \
    do {                                                                                     \
        if (!(cond)) {                                                                       \
            printf("  %s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #cond);                \
            check_case_failed = 1;                                                           \
            return;                                                                          \
        }                                                                                    \
    } while (0)

#define CHECK_NEAR(a, b, tol)                                                                \
    do {                                                                                     \
        double check_a_ = (a), check_b_ = (b);                                               \
        if (!(fabs(check_a_ - check_b_) <= (tol))) {                                         \
            printf("  %s:%d: %s = %.9g, want %s = %.9g within %g\n", __FILE__, __LINE__, #a,  \
                   check_a_, #b, check_b_, (double)(tol));                                   \
            check_case_failed = 1;                                                           \
            return;                                                                          \
        }                                                                                    \
    } while (0)

#define RUN(fn)                                                                              \
    do {                                                                                     \
        check_case_failed = 0;                                                               \
        fn();                                                                                \
        printf("%s %s\n", check_case_failed ? "FAIL" : "PASS", #fn);                         \
        fflush(stdout);                                                                      \
        check_failed_cases += check_case_failed;                                             \
    } while (0)

#define CHECK_EXIT() return check_failed_cases ? 1 : 0

#endif

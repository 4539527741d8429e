/* gs_test.h: the smallest test harness that can fail.
 *
 *   TEST(name) { CHECK(cond, "fmt", ...); CHECK_NEAR(a, b, tol, "what"); }
 *   int main(void) { RUN(name); ...; return TEST_SUMMARY(); }
 *
 * Each RUN prints "PASS name" or "FAIL name" (after the failed checks, with file and
 * line); scripts/run_tests.sh counts those lines. TEST_SUMMARY() returns non-zero when
 * any test failed, so a test program alone also fails in a shell. */
#ifndef GS_TEST_H
#define GS_TEST_H

#include <math.h>
#include <stdio.h>

static int gs_test_checks_failed; /* failed checks in the running test */
static int gs_test_failed;        /* failed tests in this program */

#define TEST(name) static void name(void)

#define RUN(name)                                                               \
    do {                                                                        \
        gs_test_checks_failed = 0;                                              \
        name();                                                                 \
        printf("%s %s\n", gs_test_checks_failed ? "FAIL" : "PASS", #name);       \
        fflush(stdout);                                                         \
        if (gs_test_checks_failed) gs_test_failed++;                            \
    } while (0)

#define CHECK(cond, ...)                                                        \
    do {                                                                        \
        if (!(cond)) {                                                          \
            gs_test_checks_failed++;                                            \
            printf("  %s:%d: check failed: %s: ", __FILE__, __LINE__, #cond);   \
            printf(__VA_ARGS__);                                                \
            printf("\n");                                                       \
        }                                                                       \
    } while (0)

/* |a - b| <= tol, and neither is NaN. */
#define CHECK_NEAR(a, b, tol, ...)                                              \
    do {                                                                        \
        double gs_a_ = (a), gs_b_ = (b), gs_tol_ = (tol);                       \
        if (!(fabs(gs_a_ - gs_b_) <= gs_tol_)) {                                \
            gs_test_checks_failed++;                                            \
            printf("  %s:%d: %s = %.10g, expected %.10g (tol %.3g): ",          \
                   __FILE__, __LINE__, #a, gs_a_, gs_b_, gs_tol_);              \
            printf(__VA_ARGS__);                                                \
            printf("\n");                                                       \
        }                                                                       \
    } while (0)

#define TEST_SUMMARY() (gs_test_failed ? 1 : 0)

#endif

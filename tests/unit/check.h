/* Minimal unit-test harness: each test binary runs its cases and prints one line per case,
 * "PASS name", "FAIL name" (after the failed checks' lines) or "SKIP name: reason", which
 * tests/run counts apart. A failed CHECK ends its case; SKIP(reason) ends it as a skip (a
 * model or shared directory that is not here: never a pass). check_shared_path is the one
 * lookup of the team's shared data. */
#ifndef AVFACE_CHECK_H
#define AVFACE_CHECK_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include <string.h>
#include <unistd.h>

static int check_failed_cases;
static int check_case_failed;
static char check_skip_reason[4200];

/* End the current case as a skip: printf-style reason. */
#define SKIP(...)                                                                            \
    do {                                                                                     \
        snprintf(check_skip_reason, sizeof check_skip_reason, __VA_ARGS__);                  \
        return;                                                                              \
    } while (0)

/* The path of rel under the shared data directory ($AVFACE_SHARED, exported by tests/run;
 * else $AVFACE_ROOT/../shared, else /work/shared) in buf; returns buf when it exists, NULL
 * when not (buf then names the path looked at, for the skip reason). */
static inline const char *check_shared_path(const char *rel, char *buf, size_t n)
{
    const char *d = getenv("AVFACE_SHARED");
    if (d && *d) {
        snprintf(buf, n, "%s/%s", d, rel);
        return access(buf, F_OK) == 0 ? buf : NULL;
    }
    const char *root = getenv("AVFACE_ROOT");
    snprintf(buf, n, "%s/../shared/%s", root ? root : ".", rel);
    if (access(buf, F_OK) == 0)
        return buf;
    snprintf(buf, n, "/work/shared/%s", rel);
    return access(buf, F_OK) == 0 ? buf : NULL;
}

/* The path of rel under the checkout ($AVFACE_ROOT, exported by tests/run; else the current
 * directory) in buf; returns buf. For the committed data (data/face.model, build/models). */
static inline const char *check_root_path(const char *rel, char *buf, size_t n)
{
    const char *root = getenv("AVFACE_ROOT");
    snprintf(buf, n, "%s/%s", root && *root ? root : ".", rel);
    return buf;
}

/* The whole file at path into a new malloc'd *buf (one byte more than its *len, so that an empty
 * file still gets a buffer); 0, or -1 when it cannot be opened or read whole. */
static inline int check_read_file(const char *path, uint8_t **buf, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return -1;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    *buf = n >= 0 ? malloc((size_t)n + 1) : NULL;
    *len = *buf ? fread(*buf, 1, (size_t)n, f) : 0;
    fclose(f);
    return *buf && *len == (size_t)n ? 0 : -1;
}

/* Write len bytes of text (len < 0: strlen) to dir/name and return its path, in one of four
 * rotating buffers (a case may hold four at once). A file that cannot be written still gives
 * its path: the reader under test then fails to open it, which the case sees. */
static inline const char *check_put_file(const char *dir, const char *name, const char *text,
                                         long len)
{
    static char path[4][512];
    static int k;
    char *p = path[k = (k + 1) % 4];
    snprintf(p, sizeof path[0], "%s/%s", dir, name);
    FILE *f = fopen(p, "w");
    if (f) {
        fwrite(text, 1, len < 0 ? strlen(text) : (size_t)len, f);
        fclose(f);
    }
    return p;
}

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
        check_skip_reason[0] = 0;                                                            \
        fn();                                                                                \
        if (!check_case_failed && check_skip_reason[0])                                      \
            printf("SKIP %s: %s\n", #fn, check_skip_reason);                                 \
        else                                                                                 \
            printf("%s %s\n", check_case_failed ? "FAIL" : "PASS", #fn);                     \
        fflush(stdout);                                                                      \
        check_failed_cases += check_case_failed;                                             \
    } while (0)

#define CHECK_EXIT() return check_failed_cases ? 1 : 0

#endif

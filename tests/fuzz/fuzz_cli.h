/* Shared by the fuzz targets of the option values cmd/common/opts.c parses (fuzz_option_files,
 * fuzz_program_texts): stubs for the cli.c functions opts.c refers to (its option-table parser
 * is never called, so the targets need neither cli.c nor what it links; a call aborts), the
 * refusal check (one line of printable ASCII), and the promises of an accepted --size WxH. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "common/cli.h"
#include "common/opts.h"

void cli_die(int code, const char *fmt, ...)
{
    (void)code, (void)fmt;
    abort();
}
void cli_usage_error(const char *fmt, ...)
{
    (void)fmt;
    abort();
}
const char *cli_need_arg(int argc, char **argv, int *i)
{
    (void)argc, (void)argv, (void)i;
    abort();
}
double cli_parse_double(const char *opt, const char *val, double lo, double hi)
{
    (void)opt, (void)val, (void)lo, (void)hi;
    abort();
}
long cli_parse_long(const char *opt, const char *val, long lo, long hi)
{
    (void)opt, (void)val, (void)lo, (void)hi;
    abort();
}

/* A refusal (rc < 0): one line of printable ASCII, naming what (or out of memory). */
static inline void fuzz_check_refusal(int rc, const char *err, const char *what)
{
    if (rc >= 0 || !err[0] || (!strstr(err, what) && !strstr(err, "out of memory")))
        abort();
    for (const char *c = err; *c; c++)
        if ((unsigned char)*c < 0x20 || (unsigned char)*c > 0x7e)
            abort();
}

/* cli_size_parse(v, min, max, max_pixels): an accepted value is digits x digits, each side in
 * min..max, the pixel count within max_pixels; a refused one leaves *w, *h as they were. */
static inline void fuzz_check_size(const char *v, int min, int max, unsigned long long max_pixels)
{
    int w = -1, h = -1;
    char why[256] = "";
    if (cli_size_parse(v, min, max, max_pixels, &w, &h, why, sizeof why)) {
        fuzz_check_refusal(-1, why, "");
        if (w != -1 || h != -1)
            abort();
        return;
    }
    size_t nx = strspn(v, "0123456789");
    if (!nx || v[nx] != 'x' || !v[nx + 1] || v[nx + 1 + strspn(v + nx + 1, "0123456789")] ||
        w < min || h < min || w > max || h > max ||
        (unsigned long long)w * (unsigned long long)h > max_pixels ||
        strtoull(v, NULL, 10) != (unsigned long long)w ||
        strtoull(v + nx + 1, NULL, 10) != (unsigned long long)h)
        abort();
}

/* An option value from the input's bytes s[0..len): up to its first NUL byte, as argv holds
 * it, in a new string the caller frees (NULL when out of memory: the input is skipped). */
static inline char *fuzz_option_value(const char *s, size_t len)
{
    char *v = malloc(len + 1);
    if (v) {
        memcpy(v, s, len);
        v[len] = 0;
    }
    return v;
}

#include "cli.h"

#include <cblas.h>
#include <stdint.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <limits.h>
#include <unistd.h>

#include "frame/schema.h"
#include "util/clock.h"

static const char *g_prog = "avface";

/* The stage log (cli.h, AVFACE_STAGE_LOG): one file per process, written through a large stdio
 * buffer and closed at exit, so a frame costs one clock_gettime and one fprintf. */
static FILE *g_log;
static int64_t g_log_key_t = INT64_MIN; /* t_us of the frame whose results the next flush writes */
static const char *g_log_key_type = "-";
static char g_log_key_num[16];
static uint64_t g_log_written;

static void log_close(void)
{
    if (g_log)
        fclose(g_log);
    g_log = NULL;
}

static void log_open(void)
{
    const char *dir = getenv("AVFACE_STAGE_LOG");
    if (!dir || !*dir)
        return;
    char path[PATH_MAX];
    snprintf(path, sizeof path, "%s/%s.%ld.log", dir, g_prog, (long)getpid());
    g_log = fopen(path, "w");
    if (!g_log) {
        cli_warn("cannot write the stage log '%s': %s (AVFACE_STAGE_LOG names an existing "
                 "directory); carrying on without it", path, strerror(errno));
        return;
    }
    setvbuf(g_log, NULL, _IOFBF, 1 << 20);
    fprintf(g_log, "# %s %ld\n", g_prog, (long)getpid());
    atexit(log_close);
}

static const char *type_name(uint16_t type)
{
    const schema_type_t *s = schema_by_type(type);
    if (s)
        return s->name;
    snprintf(g_log_key_num, sizeof g_log_key_num, "%u", type);
    return g_log_key_num;
}

void cli_init(const char *prog)
{
    g_prog = prog;
    log_open();
    /* One BLAS thread per program: a pipeline already runs its stages in parallel processes,
     * and OpenBLAS's worker threads spin (sched_yield) on small products, which cost avsynth
     * a fifth of its time. A program that wants more (training) raises it after cli_init. */
    openblas_set_num_threads(1);
}
const char *cli_prog(void) { return g_prog; }

static void vmsg(const char *fmt, va_list ap)
{
    fprintf(stderr, "%s: ", g_prog);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
}

void cli_die(int code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vmsg(fmt, ap);
    va_end(ap);
    exit(code);
}

void cli_warn(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vmsg(fmt, ap);
    va_end(ap);
}

void cli_usage_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "%s: ", g_prog);
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, " (try '%s --help')\n", g_prog);
    va_end(ap);
    exit(EXIT_USAGE);
}

double cli_parse_double(const char *opt, const char *val, double lo, double hi)
{
    char *end;
    errno = 0;
    double v = strtod(val, &end);
    if (errno || end == val || *end || !isfinite(v))
        cli_usage_error("%s wants a number, got '%s'", opt, val);
    if (v < lo || v > hi)
        cli_usage_error("%s %s is out of range [%g, %g]", opt, val, lo, hi);
    return v;
}

long cli_parse_long(const char *opt, const char *val, long lo, long hi)
{
    char *end;
    errno = 0;
    long v = strtol(val, &end, 10);
    if (errno || end == val || *end)
        cli_usage_error("%s wants an integer, got '%s'", opt, val);
    if (v < lo || v > hi)
        cli_usage_error("%s %s is out of range [%ld, %ld]", opt, val, lo, hi);
    return v;
}

uint32_t cli_parse_float_list(const char *opt, const char *list, float *w, uint32_t n, double lo,
                              double hi)
{
    char *copy = strdup(list), *save = NULL;
    if (!copy)
        cli_die(EXIT_RUNTIME, "out of memory");
    uint32_t k = 0;
    for (char *tok = strtok_r(copy, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        if (k >= n)
            cli_usage_error("%s has more than the model's %u values", opt, n);
        char *end;
        errno = 0;
        double v = strtod(tok, &end);
        if (end == tok || *end || errno || !isfinite(v))
            cli_usage_error("%s wants numbers separated by commas, got '%s'", opt, list);
        if (v < lo || v > hi)
            cli_usage_error("%s value %s is out of range [%g, %g]", opt, tok, lo, hi);
        w[k++] = (float)v;
    }
    free(copy);
    return k;
}

void cli_check_write(frame_writer_t *w, int rc, const char *what)
{
    if (rc == FRAME_OK)
        return;
    if (rc == FRAME_EPIPE)
        exit(EXIT_OK);
    cli_die(EXIT_RUNTIME, "cannot write %s: %s", what, frame_writer_error(w));
}

void cli_flush(frame_writer_t *w)
{
    /* Stamped before the write: when the results were ready (a full pipe may block it). */
    long long t = g_log ? (long long)avf_wall_us() : 0;
    cli_check_write(w, frame_writer_flush(w), "output");
    if (g_log) {
        uint64_t n = frame_writer_count(w);
        if (n > g_log_written)
            fprintf(g_log, "f %s %lld %lld %llu\n", g_log_key_type, (long long)g_log_key_t, t,
                    (unsigned long long)(n - g_log_written));
        g_log_written = n;
    }
}

void cli_close_writer(frame_writer_t *w)
{
    cli_flush(w);
    cli_writer_close_rc(w);
}

int cli_read(frame_reader_t *r, frame_t *f)
{
    static int reading;
    if (g_log && !reading) { /* set up (models loaded): scripts/live starts the source */
        fprintf(g_log, "ready %lld\n", (long long)avf_wall_us());
        fflush(g_log);
    }
    reading = 1;
    int rc = frame_read(r, f);
    if (rc == FRAME_OK) {
        if (g_log) {
            g_log_key_type = type_name(f->type);
            g_log_key_t = f->t_us;
            fprintf(g_log, "r %s %lld %lld\n", g_log_key_type, (long long)f->t_us, (long long)avf_wall_us());
        }
        return 1;
    }
    if (rc == FRAME_EOF)
        return 0;
    cli_die(EXIT_RUNTIME, "%s", frame_reader_error(r));
}

void cli_decode_failed(const frame_t *f, const char *where, const char *reason)
{
    const schema_type_t *s = schema_by_type(f->type);
    char num[16];
    snprintf(num, sizeof num, "%u", f->type);
    cli_die(EXIT_RUNTIME, "%s%sbad %s frame at %lld us: %s", where ? where : "", where ? ": " : "",
            s ? s->name : num, (long long)f->t_us, reason);
}

void cli_pace_until(long long offset_us)
{
    static struct timespec t0;
    static int started;
    if (!started) {
        clock_gettime(CLOCK_MONOTONIC, &t0);
        started = 1;
    }
    if (g_log) {
        g_log_key_type = "pace";
        g_log_key_t = offset_us;
    }
    if (offset_us <= 0)
        return;
    /* Seconds and nanoseconds apart, saturating: offset_us * 1000 overflows int64 beyond
     * ~106 days (issue 12); a later target than time_t holds sleeps as long as it can. */
    long long sec = offset_us / 1000000LL;
    long nsec = (long)(offset_us % 1000000LL) * 1000L + t0.tv_nsec;
    if (nsec >= 1000000000L) {
        nsec -= 1000000000L;
        sec++;
    }
    struct timespec ts = {t0.tv_sec, nsec};
    ts.tv_sec = sec > (long long)INT64_MAX - (long long)t0.tv_sec ? (time_t)INT64_MAX
                                                                  : (time_t)(t0.tv_sec + sec);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR)
        ;
}

/* The open handles (see cli.h): the one root that keeps a stream reachable when the process
 * exits from inside its loop. Volatile, so that stores to a table nothing else reads are not
 * optimised away. A slot is taken at open and given back at close; a handle past
 * CLI_MAX_HANDLES open at once is simply not kept. */
#define CLI_MAX_HANDLES 16
static void *volatile g_handles[CLI_MAX_HANDLES];

static void keep(void *p)
{
    for (int i = 0; i < CLI_MAX_HANDLES; i++)
        if (!g_handles[i]) {
            g_handles[i] = p;
            return;
        }
}

static void forget(const void *p)
{
    for (int i = 0; i < CLI_MAX_HANDLES; i++)
        if (p && g_handles[i] == p)
            g_handles[i] = NULL;
}

void cli_reader_close(frame_reader_t *r)
{
    forget(r);
    frame_reader_close(r);
}

int cli_writer_close_rc(frame_writer_t *w)
{
    forget(w);
    return frame_writer_close(w);
}

frame_reader_t *cli_reader_open(int fd, const char *name)
{
    frame_reader_t *r = frame_reader_open(fd, name);
    if (!r)
        cli_die(EXIT_RUNTIME, "out of memory");
    keep(r);
    return r;
}

frame_writer_t *cli_writer_open(int fd)
{
    frame_writer_t *w = frame_writer_open(fd);
    if (!w)
        cli_die(EXIT_RUNTIME, "out of memory");
    keep(w);
    return w;
}

const char *cli_need_arg(int argc, char **argv, int *i)
{
    if (*i + 1 >= argc)
        cli_usage_error("option '%s' needs a value", argv[*i]);
    return argv[++*i];
}

const char *cli_root_path(const char *rel)
{
    static char bufs[4][PATH_MAX + 64];
    static int k;
    char *p = bufs[k = (k + 1) % 4];
    const char *root = getenv("AVFACE_ROOT");
    if (root && *root) {
        snprintf(p, sizeof bufs[0], "%s/%s", root, rel);
        return p;
    }
    if (access(rel, F_OK) == 0)
        return rel;
    char exe[PATH_MAX];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n > 0) {
        exe[n] = 0;
        char *slash = strrchr(exe, '/');
        if (slash) {
            *slash = 0;
            snprintf(p, sizeof bufs[0], "%s/../%s", exe, rel);
            if (access(p, F_OK) == 0)
                return p;
        }
    }
    return rel;
}

void *cli_grow(void *p, size_t *cap, size_t need, size_t elem, const char *what)
{
    if (need <= *cap)
        return p;
    size_t c = *cap ? *cap : 1024;
    while (c < need && c <= SIZE_MAX / 2)
        c *= 2;
    void *q = c >= need && c <= SIZE_MAX / elem ? realloc(p, c * elem) : NULL;
    if (!q)
        cli_die(EXIT_RUNTIME, "out of memory %s (%zu items)", what, need);
    *cap = c;
    return q;
}

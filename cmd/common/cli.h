/* Helpers every program shares: the one-line error convention and the frame loop plumbing.
 * Errors are one line "PROG: message" on stderr; exit 0 ok, 1 runtime/data error, 2 usage. */
#ifndef AVFACE_CLI_H
#define AVFACE_CLI_H

#include <stdint.h>

#include "frame/frame.h"

enum { EXIT_OK = 0, EXIT_RUNTIME = 1, EXIT_USAGE = 2 };

/* Set once at the top of main (the program name used in every message).
 *
 * Stage log: when the environment has AVFACE_STAGE_LOG=DIR, cli_init opens DIR/PROG.PID.log and
 * the frame plumbing below stamps, on the CLOCK_MONOTONIC microseconds every process shares,
 *   "r TYPE T_US WALL_US"          each frame cli_read returns (TYPE its schema name);
 *   "f TYPE T_US WALL_US N"        each cli_flush / cli_close_writer that wrote N >= 1 frames
 *                                  (stamped as the flush starts),
 *                                  keyed by the last frame read (or, in a source, the last
 *                                  cli_pace_until offset, TYPE "pace"): when the results of
 *                                  that input left the program;
 * after a first line "# PROG PID", and "ready WALL_US" (written at once) when the program first
 * asks for a frame, i.e. has loaded what it needs. scripts/live reads them for the per-stage latencies. No
 * program needs code of its own for it; a directory that cannot be written is one warning. */
void cli_init(const char *prog);
const char *cli_prog(void);

/* Print "PROG: message" and exit with code. */
_Noreturn void cli_die(int code, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Print "PROG: message" to stderr and carry on (warnings). */
void cli_warn(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* Usage error: message, then "Try 'PROG --help'." and exit 2. */
_Noreturn void cli_usage_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* The value of option argv[*i] (advancing *i), or a usage error when it is the last argument. */
const char *cli_need_arg(int argc, char **argv, int *i);

/* Where a data file named relative to the project root (e.g. "data/face.model") is found:
 * $AVFACE_ROOT/rel when AVFACE_ROOT is set; else rel when it exists relative to the working
 * directory; else beside the program (its directory/../rel) when that exists; else rel, so the
 * caller's "cannot open" message names the path it was told to use. The string lives in one
 * of 4 rotating static buffers. */
const char *cli_root_path(const char *rel);

/* Parse numbers from option values; on failure a usage error naming the option. */
double cli_parse_double(const char *opt, const char *val, double lo, double hi);
long cli_parse_long(const char *opt, const char *val, long lo, long hi);

/* A comma-separated list "a,b,c" of option opt into w[0..n): each value a number in [lo, hi],
 * at most n of them (usage error otherwise). Returns how many were given; w[k..n) is kept. */
uint32_t cli_parse_float_list(const char *opt, const char *list, float *w, uint32_t n, double lo,
                              double hi);

/* Writer helpers: on FRAME_EPIPE exit 0 quietly (downstream is done, like `head`); on any
 * other failure report and exit 1. */
void cli_check_write(frame_writer_t *w, int rc, const char *what);
void cli_flush(frame_writer_t *w);
void cli_close_writer(frame_writer_t *w);

/* frame_reader_open / frame_writer_open for programs: exit 1 on allocation failure, and keep
 * the handle reachable from cmd/common's own table until it is closed, so that an error exit
 * (cli_die, a closed pipe) from inside a frame loop is not reported by LeakSanitizer as a leak
 * of a handle the process was still using; no program needs a global of its own for that.
 * Close them with cli_reader_close and cli_close_writer (or cli_writer_close_rc), which give
 * the table's slot back; frame_reader_close / frame_writer_close would leave it taken. */
frame_reader_t *cli_reader_open(int fd, const char *name);
frame_writer_t *cli_writer_open(int fd);
void cli_reader_close(frame_reader_t *r);
/* frame_writer_close for a cli_writer_open writer: flush, free; returns the flush result
 * (FRAME_OK, ...) for a caller that reports it itself (cli_close_writer exits on failure). */
int cli_writer_close_rc(frame_writer_t *w);

/* Read the next frame; returns 1 for a frame, 0 at a clean end, and exits 1 with the reader's
 * message (byte offset included) on a truncated or corrupt stream. */
int cli_read(frame_reader_t *r, frame_t *f);

/* Decode frame f's payload as KIND with the generated codec (frame_KIND_decode, from
 * frame_schema.h) into *out, or exit 1 with the one message for a bad payload:
 *   "PROG: WHERE: bad TYPE frame at T us: REASON"   (WHERE: the input's name; NULL leaves it out)
 * e.g. CLI_DECODE(face, &f, &face, "stdin"); the caller releases *out (frame_KIND_release). */
#define CLI_DECODE(KIND, f, out, where)                                                       \
    do {                                                                                      \
        char cli_decode_err_[512];                                                            \
        if (frame_##KIND##_decode((f), (out), cli_decode_err_, sizeof cli_decode_err_))        \
            cli_decode_failed((f), (where), cli_decode_err_);                                 \
    } while (0)
_Noreturn void cli_decode_failed(const frame_t *f, const char *where, const char *reason);

/* Sleep until `offset_us` after the first call (a monotonic clock): --realtime pacing of
 * sources that replay recordings at capture speed. Returns at once for offsets <= 0; the
 * arithmetic cannot overflow (an offset past what time_t holds sleeps as long as it can). */
void cli_pace_until(long long offset_us);

/* Grow a malloc'd array p of *cap elements of elem bytes to hold at least need (doubling,
 * from 1024): returns the (possibly moved) array and updates *cap; exits 1 with "out of
 * memory WHAT (N items)" when it cannot. */
void *cli_grow(void *p, size_t *cap, size_t need, size_t elem, const char *what);

#endif

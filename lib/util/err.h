/* The one error code set of lib/ and the one printf-style formatter for a caller's error
 * buffer (char *err, size_t errsz), as taken by most lib/ functions. The formatters tolerate
 * err == NULL or errsz == 0 (nothing is written); a message longer than errsz - 1 bytes is
 * truncated, and the buffer is always terminated. */
#ifndef AVFACE_ERR_H
#define AVFACE_ERR_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* What a lib/ function returns: 0, or one of these negative codes with the message (which
 * names the file, value or size) in the caller's err buffer. A module's own names (ML_EIO,
 * MESH_EFORMAT, CORR_EMODEL...) are these values, so a code passes up through modules
 * unchanged. The frame stream keeps its own FRAME_E... set (frame/frame.h): EPIPE, ETRUNC and
 * ENOEND steer the readers and writers and are not errors of this kind. */
typedef enum {
    AVF_OK = 0,
    AVF_EIO = -1,          /* cannot open / read / write (errno text in the message) */
    AVF_EFORMAT = -2,      /* not the expected format, truncated, CRC mismatch, bad value */
    AVF_ENOMEM = -3,       /* out of memory */
    AVF_EARG = -4,         /* bad argument: sizes, indices, options, NULL */
    AVF_EMODEL = -5,       /* input built for another model, or the model lacks a needed part */
    AVF_ESOLVE = -6,       /* a numerical solve failed (CHOLMOD, LAPACKE: not definite) */
    AVF_EUNSUPPORTED = -7, /* valid input this code cannot handle (operator, codec, version) */
    AVF_ETOOBIG = -8,      /* over a size limit (pixels, cells, parameters) */
    AVF_ENONFINITE = -9,   /* a NaN or infinite value where numbers are needed */
    AVF_EORDER = -10,      /* timestamps going backwards */
    AVF_EPATH = -11,       /* a path leaving its directory (.., absolute, symlink) */
    AVF_ENOTFOUND = -12,   /* no such device, or a host name that does not resolve */
    AVF_EPERM = -13,       /* no permission */
    AVF_EBUSY = -14,       /* another program has it */
    AVF_EDISCONNECT = -15, /* a device stopped mid-stream */
    AVF_EEXTERNAL = -16,   /* a library we call failed at run time (XNNPACK, a decoder, FLANN) */
} avf_err_t;

/* A short fixed name of code ("I/O error", "out of memory"...; "unknown error" for a code
 * outside the set, "ok" for 0), for messages that have nothing better to say. */
const char *avf_strerror(int code);

/* Format fmt into err[0..errsz). */
void err_set(char *err, size_t errsz, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* Control bytes (below 0x20, 0x7f) in s become '?', in place: for a library's message that
 * quotes a file's bytes (OpenEXR's "Invalid type string '...'"), kept for a one-line error. */
void err_one_line(char *s);

/* A file's bytes s[0..len) made fit to quote in a one-line message: printable ASCII as it is,
 * every other byte (NUL, control, 0x7f and above) as \xNN, cut with "..." after 40 bytes.
 * Writes out[0..outsz) (64 bytes hold any result; always terminated when outsz > 0) and
 * returns out. */
const char *err_quote(const char *s, size_t len, char *out, size_t outsz);

/* err_set, then return code: `return err_fail(err, errsz, X_EARG, "bad %d", v);`. */
int err_fail(char *err, size_t errsz, int code, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

#ifdef __cplusplus
}
#endif

#endif

/* The one printf-style formatter for a caller's error buffer (char *err, size_t errsz), as
 * taken by most lib/ functions. Both tolerate err == NULL or errsz == 0 (nothing is written);
 * a message longer than errsz - 1 bytes is truncated, and the buffer is always terminated. */
#ifndef AVFACE_ERR_H
#define AVFACE_ERR_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Format fmt into err[0..errsz). */
void err_set(char *err, size_t errsz, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* err_set, then return code: `return err_fail(err, errsz, X_EARG, "bad %d", v);`. */
int err_fail(char *err, size_t errsz, int code, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

#ifdef __cplusplus
}
#endif

#endif

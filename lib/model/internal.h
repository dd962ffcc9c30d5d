/* Shared between the lib/model sources; not a public interface. */
#ifndef AVFACE_MODEL_INTERNAL_H
#define AVFACE_MODEL_INTERNAL_H

#include <stdarg.h>
#include <stdio.h>

#include "model.h"

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the model file is little-endian and mapped in place: a little-endian host is required"
#endif

struct ml_model {
    ml_spec_t s; /* arrays point into data */
    uint8_t *data;
    size_t len;
    int mapped; /* data is an mmap (else aligned malloc) */
};

static inline int ml_fail(char *err, size_t errsz, int code, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static inline int ml_fail(char *err, size_t errsz, int code, const char *fmt, ...)
{
    if (err && errsz) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errsz, fmt, ap);
        va_end(ap);
    }
    return code;
}

#endif

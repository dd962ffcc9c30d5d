/* Shared between the lib/model sources; not a public interface. */
#ifndef AVFACE_MODEL_INTERNAL_H
#define AVFACE_MODEL_INTERNAL_H

#include <stdio.h>

#include "model.h"
#include "util/err.h"

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the model file is little-endian and mapped in place: a little-endian host is required"
#endif

struct ml_model {
    ml_spec_t s; /* arrays point into data */
    uint8_t *data;
    size_t len;
    int mapped; /* data is an mmap (else aligned malloc) */
};

#endif

/* Table-driven payload codec. tools/schemagen turns schemas/NAME.frame into one schema_type_t
 * per frame type plus a C struct per type (build/gen/frame_schema.h); these functions encode,
 * decode and print any of them from the table, so there is no hand-written layout anywhere. */
#ifndef AVFACE_SCHEMA_H
#define AVFACE_SCHEMA_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "frame.h"

typedef enum {
    SK_U8, SK_U16, SK_U32, SK_U64, SK_I16, SK_I32, SK_I64, SK_F32, SK_F64, SK_CHAR
} schema_kind_t;

#define SCHEMA_MAX_FACTORS 3

typedef struct {
    const char *name;
    schema_kind_t kind;
    /* 0 = scalar, 1 = inline fixed array (fixed_count), 2 = variable array (heap pointer). */
    int shape;
    uint32_t fixed_count;
    /* Variable arrays: count = const_factor * product of the fields with these indices. */
    int n_factor_fields;
    int factor_fields[SCHEMA_MAX_FACTORS];
    uint32_t const_factor;
    size_t offset; /* offsetof in the generated struct */
    const char *unit;
    int summary;
    /* Float fields only: 1 when the schema marks the field `nonfinite` (NaN/Inf are data there,
     * e.g. a marker that was not seen). Every other float field must be finite: the decoder
     * rejects and the encoder refuses a NaN or infinite value in it. */
    int nonfinite;
    const char *doc;
} schema_field_t;

typedef struct {
    const char *name;
    uint16_t type;
    size_t struct_size;
    int n_fields;
    const schema_field_t *fields;
    const char *doc;
} schema_type_t;

size_t schema_kind_size(schema_kind_t k);

/* Look up a frame type by number or by name; NULL when unknown. */
const schema_type_t *schema_by_type(uint16_t type);
const schema_type_t *schema_by_name(const char *name);
/* Every known type, NULL-terminated. */
extern const schema_type_t *const schema_all[];

/* Decode payload into *out (a struct of s's type). Variable arrays are malloc'd; release them
 * with schema_release(). Returns 0, or FRAME_ESCHEMA with a reason in err (size errsz) when the
 * length does not match the schema exactly, or FRAME_ENOMEM. On failure *out holds no
 * allocations. */
int schema_decode(const schema_type_t *s, const uint8_t *payload, size_t len, void *out,
                  char *err, size_t errsz);
void schema_release(const schema_type_t *s, void *obj);

/* Payload size of obj, or 0 with err set if counts overflow. */
size_t schema_encoded_size(const schema_type_t *s, const void *obj, char *err, size_t errsz);
/* Encode obj into buf (capacity cap). Returns bytes written, or 0 with err set. */
size_t schema_encode(const schema_type_t *s, const void *obj, uint8_t *buf, size_t cap,
                     char *err, size_t errsz);

/* Print the payload's fields as JSON object members (`"name":value,...`, no braces) to out.
 * Arrays marked summary print {"n","min","max","mean"}. Returns 0 or FRAME_ESCHEMA. */
int schema_print_json(const schema_type_t *s, const uint8_t *payload, size_t len, FILE *out,
                      char *err, size_t errsz);

/* Encode obj and append it to w as one frame of s's type at t_us. Returns FRAME_OK or a
 * negative code (FRAME_EPIPE when downstream has gone; FRAME_ESCHEMA with err set). */
int schema_write(frame_writer_t *w, const schema_type_t *s, int64_t t_us, const void *obj,
                 char *err, size_t errsz);

#endif

/* A small, bounds-checked reader of FlexBuffers (the schemaless format of flatbuffers' flexbuffers
 * documentation), enough for the custom_options of MediaPipe's TFLite custom operators: a root
 * map whose values are ints, floats and vectors of ints. Written for avface from the format's
 * description: a buffer ends with the root's packed type byte and the root's byte width; a packed
 * type is (type << 2) | log2(bit width); an offset-typed value (string, key, map, vector, blob,
 * indirect scalar) is an unsigned offset back from where it is stored; a vector's length sits one
 * element width before its first element, an untyped vector's element types follow its
 * elements one byte each, and a map is an untyped vector of values preceded by its keys vector's
 * offset and byte width.
 *
 * Every read is checked against the buffer, every width must be 1, 2, 4 or 8, and a key must be
 * NUL-terminated inside the buffer; anything else is refused (-1). Nothing is allocated. */
#ifndef AVFACE_CNN_FLEXBUF_H
#define AVFACE_CNN_FLEXBUF_H

#include <stddef.h>
#include <stdint.h>

/* FlexBuffers value types (the values stored in a packed type's upper six bits). */
enum {
    FXB_NULL = 0, FXB_INT = 1, FXB_UINT = 2, FXB_FLOAT = 3, FXB_KEY = 4, FXB_STRING = 5,
    FXB_INDIRECT_INT = 6, FXB_INDIRECT_UINT = 7, FXB_INDIRECT_FLOAT = 8, FXB_MAP = 9,
    FXB_VECTOR = 10, FXB_VECTOR_INT = 11, FXB_VECTOR_UINT = 12, FXB_VECTOR_FLOAT = 13,
    FXB_VECTOR_KEY = 14, FXB_VECTOR_INT2 = 16, FXB_VECTOR_INT4 = 22, FXB_BLOB = 25, FXB_BOOL = 26,
};

/* One value: where it is stored (pos, parent_width bytes) and its type and own byte width. */
typedef struct {
    const uint8_t *b;
    size_t len;
    size_t pos;
    int parent_width;
    int width;
    int type;
} fxb_ref_t;

/* The root value of the len bytes at b. 0, or -1 for a buffer that is not a FlexBuffer. */
int fxb_root(const uint8_t *b, size_t len, fxb_ref_t *out);

/* Elements of a map or a vector (typed, fixed-length typed or untyped); -1 for another type or a
 * length that does not fit the buffer. */
int64_t fxb_size(const fxb_ref_t *r);

/* Element i of a vector (or the value i of a map, in key order): 0, or -1. */
int fxb_elem(const fxb_ref_t *r, int64_t i, fxb_ref_t *out);

/* Key i of a map (NUL-terminated, inside the buffer): 0, or -1. */
int fxb_key(const fxb_ref_t *r, int64_t i, const char **key);

/* A scalar as an integer (INT, UINT, BOOL, their indirect forms; a FLOAT only when it is a whole
 * number in int64 range) or as a double (any of those): 0, or -1 for another type. */
int fxb_int(const fxb_ref_t *r, int64_t *v);
int fxb_float(const fxb_ref_t *r, double *v);

#endif

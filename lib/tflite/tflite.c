/* TFLite flatbuffer reader (tflite.h). Flatbuffer layout, as the flatbuffers documentation
 * describes it: the file starts with a uoffset to the root table and a 4-byte identifier; a
 * table starts with an soffset back to its vtable; a vtable is uint16 [vtable bytes, table
 * bytes, field offsets...]; a field at table+offset holds a scalar or a uoffset (relative to
 * the field itself) to a table, vector (uint32 count, elements) or string (a byte vector
 * followed by a NUL). Field ids below are those of schema.fbs, in declaration order, with a
 * union taking two ids (its type byte, then its value). */
#include "tflite/tflite.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/err.h"

/* schema.fbs field ids */
enum { MODEL_VERSION = 0, MODEL_OPCODES = 1, MODEL_SUBGRAPHS = 2, MODEL_DESCRIPTION = 3,
       MODEL_BUFFERS = 4 };
enum { SG_TENSORS = 0, SG_INPUTS = 1, SG_OUTPUTS = 2, SG_OPERATORS = 3 };
enum { TENSOR_SHAPE = 0, TENSOR_TYPE = 1, TENSOR_BUFFER = 2, TENSOR_NAME = 3,
       TENSOR_IS_VARIABLE = 5 };
enum { BUF_DATA = 0, BUF_OFFSET = 1, BUF_SIZE = 2 };
enum { OPC_DEPRECATED_CODE = 0, OPC_CUSTOM = 1, OPC_VERSION = 2, OPC_CODE = 3 };
enum { OP_OPCODE_INDEX = 0, OP_INPUTS = 1, OP_OUTPUTS = 2, OP_OPTIONS_TYPE = 3,
       OP_OPTIONS = 4, OP_CUSTOM_OPTIONS = 5 };

typedef struct {
    const uint8_t *b;
    size_t len;
    char *err;
    size_t errsz;
} rd_t;

typedef struct {
    size_t pos;     /* table start */
    size_t vt;      /* vtable start */
    unsigned vtlen; /* vtable bytes */
    unsigned tlen;  /* table bytes */
} table_t;

static int fail(rd_t *r, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int fail(rd_t *r, const char *fmt, ...)
{
    if (r->err && r->errsz) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(r->err, r->errsz, fmt, ap);
        va_end(ap);
    }
    return TFL_EFORMAT;
}

/* Little-endian loads; callers have checked the bytes are in the buffer. */
static uint16_t ld16(const uint8_t *p) { return (uint16_t)(p[0] | p[1] << 8); }
static uint32_t ld32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static uint64_t ld64(const uint8_t *p) { return ld32(p) | (uint64_t)ld32(p + 4) << 32; }

static int in_buf(const rd_t *r, size_t pos, size_t n) { return pos <= r->len && n <= r->len - pos; }

/* The table at pos, its vtable validated. */
static int table_at(rd_t *r, size_t pos, table_t *t, const char *what)
{
    if (!in_buf(r, pos, 4))
        return fail(r, "%s table at byte %zu is outside the %zu-byte file", what, pos, r->len);
    int64_t vt = (int64_t)pos - (int64_t)(int32_t)ld32(r->b + pos);
    if (vt < 0 || !in_buf(r, (size_t)vt, 4))
        return fail(r, "%s table at byte %zu: vtable outside the file", what, pos);
    t->pos = pos;
    t->vt = (size_t)vt;
    t->vtlen = ld16(r->b + t->vt);
    t->tlen = ld16(r->b + t->vt + 2);
    if (t->vtlen < 4 || (t->vtlen & 1) || !in_buf(r, t->vt, t->vtlen))
        return fail(r, "%s table at byte %zu: bad vtable size %u", what, pos, t->vtlen);
    if (t->tlen < 4 || !in_buf(r, pos, t->tlen))
        return fail(r, "%s table at byte %zu: table size %u runs past the file", what, pos,
                    t->tlen);
    return 0;
}

/* Byte position of field id (size bytes) of t, 0 when absent; -1 (after fail) when the
 * field would lie outside its table. */
static int64_t field(rd_t *r, const table_t *t, int id, unsigned size)
{
    unsigned slot = 4 + 2 * (unsigned)id;
    if (slot + 2 > t->vtlen)
        return 0;
    unsigned off = ld16(r->b + t->vt + slot);
    if (off == 0)
        return 0;
    if (off < 4 || off + size > t->tlen) {
        fail(r, "table at byte %zu: field %d at offset %u outside the %u-byte table", t->pos,
             id, off, t->tlen);
        return -1;
    }
    return (int64_t)(t->pos + off);
}

static int get_u8(rd_t *r, const table_t *t, int id, int def, int *out)
{
    int64_t p = field(r, t, id, 1);
    if (p < 0)
        return TFL_EFORMAT;
    *out = p ? r->b[p] : def;
    return 0;
}

static int get_i8(rd_t *r, const table_t *t, int id, int def, int *out)
{
    int64_t p = field(r, t, id, 1);
    if (p < 0)
        return TFL_EFORMAT;
    *out = p ? (int)(int8_t)r->b[p] : def;
    return 0;
}

static int get_i32(rd_t *r, const table_t *t, int id, int32_t def, int32_t *out)
{
    int64_t p = field(r, t, id, 4);
    if (p < 0)
        return TFL_EFORMAT;
    *out = p ? (int32_t)ld32(r->b + p) : def;
    return 0;
}

static int get_u64(rd_t *r, const table_t *t, int id, uint64_t *out)
{
    int64_t p = field(r, t, id, 8);
    if (p < 0)
        return TFL_EFORMAT;
    *out = p ? ld64(r->b + p) : 0;
    return 0;
}

/* Follow the uoffset field id of t: *target = its target (0 when the field is absent). */
static int get_ref(rd_t *r, const table_t *t, int id, size_t *target)
{
    int64_t p = field(r, t, id, 4);
    if (p < 0)
        return TFL_EFORMAT;
    *target = 0;
    if (!p)
        return 0;
    uint64_t to = (uint64_t)p + ld32(r->b + p);
    if (to >= r->len)
        return fail(r, "offset at byte %lld points past the end of the file", (long long)p);
    *target = (size_t)to;
    return 0;
}

/* The vector at pos: n elements of elem bytes start at *data. */
static int vector_at(rd_t *r, size_t pos, unsigned elem, uint32_t *n, size_t *data,
                     const char *what)
{
    if (!in_buf(r, pos, 4))
        return fail(r, "%s vector at byte %zu is outside the file", what, pos);
    uint32_t count = ld32(r->b + pos);
    if ((uint64_t)count * elem > r->len - pos - 4)
        return fail(r, "%s vector at byte %zu: %u elements run past the end of the file", what,
                    pos, count);
    *n = count;
    *data = pos + 4;
    return 0;
}

/* Optional vector field: n = 0, data = 0 when absent. */
static int get_vector(rd_t *r, const table_t *t, int id, unsigned elem, uint32_t *n,
                      size_t *data, const char *what)
{
    size_t at;
    int rc = get_ref(r, t, id, &at);
    *n = 0;
    *data = 0;
    if (rc || !at)
        return rc;
    return vector_at(r, at, elem, n, data, what);
}

/* Optional int32 vector field as a pointer into the buffer (aligned, so it can be used as
 * an array); NULL with n = 0 when absent. */
static int get_i32_vector(rd_t *r, const table_t *t, int id, int *n, const int32_t **out,
                          const char *what)
{
    uint32_t count;
    size_t data;
    int rc = get_vector(r, t, id, 4, &count, &data, what);
    if (rc)
        return rc;
    *n = 0;
    *out = NULL;
    if (!data)
        return 0;
    if (count > (uint32_t)INT32_MAX)
        return fail(r, "%s vector at byte %zu is too long", what, data - 4);
    *n = (int)count;
    if (((uintptr_t)(r->b + data)) % 4)
        return fail(r, "%s vector at byte %zu is not 4-byte aligned", what, data);
    *out = (const int32_t *)(const void *)(r->b + data);
    return 0;
}

/* Optional string field: points at its bytes, NUL-terminated as the format requires. */
static int get_string(rd_t *r, const table_t *t, int id, const char **out, const char *what)
{
    uint32_t n;
    size_t data;
    int rc = get_vector(r, t, id, 1, &n, &data, what);
    *out = "";
    if (rc || !data)
        return rc;
    if (!in_buf(r, data + n, 1) || r->b[data + n] != 0)
        return fail(r, "%s string at byte %zu is not NUL-terminated", what, data - 4);
    *out = (const char *)(r->b + data);
    return 0;
}

/* A name the messages quote (tensor names, custom operator codes): control bytes (a newline,
 * an escape) would break the one-line error that echoes it, and no real model has them. */
static int get_name(rd_t *r, const table_t *t, int id, const char **out, const char *what)
{
    int rc = get_string(r, t, id, out, what);
    if (rc)
        return rc;
    for (const unsigned char *p = (const unsigned char *)*out; *p; p++)
        if (*p < 0x20 || *p == 0x7f)
            return fail(r, "%s holds control byte 0x%02x at character %td (a damaged model?)",
                        what, *p, (const char *)p - *out);
    return 0;
}

/* Element i of the offset vector whose elements start at data: the table it points to. */
static int vector_table(rd_t *r, size_t data, uint32_t i, table_t *t, const char *what)
{
    size_t p = data + 4 * (size_t)i;
    uint64_t to = (uint64_t)p + ld32(r->b + p);
    if (to >= r->len)
        return fail(r, "%s %u: offset at byte %zu points past the end of the file", what, i, p);
    return table_at(r, (size_t)to, t, what);
}

static void default_options(tfl_options_t *o)
{
    memset(o, 0, sizeof *o);
    o->padding = TFL_PAD_SAME;
    o->dilation_w = o->dilation_h = 1;
    o->activation = TFL_ACT_NONE;
    o->n_new_shape = -1;
}

static int read_options(rd_t *r, const table_t *t, int type, tfl_options_t *o)
{
    int32_t v[7];
    int rc = 0;
    switch (type) {
    case TFL_OPT_CONV_2D: /* padding, stride_w, stride_h, activation, dilation_w, dilation_h */
        rc = get_i8(r, t, 0, TFL_PAD_SAME, &o->padding);
        rc = rc ? rc : get_i32(r, t, 1, 0, &v[1]);
        rc = rc ? rc : get_i32(r, t, 2, 0, &v[2]);
        rc = rc ? rc : get_i8(r, t, 3, TFL_ACT_NONE, &o->activation);
        rc = rc ? rc : get_i32(r, t, 4, 1, &v[4]);
        rc = rc ? rc : get_i32(r, t, 5, 1, &v[5]);
        if (rc)
            return rc;
        o->stride_w = v[1], o->stride_h = v[2], o->dilation_w = v[4], o->dilation_h = v[5];
        return 0;
    case TFL_OPT_DEPTHWISE_CONV_2D: /* padding, stride_w, stride_h, depth_multiplier,
                                       activation, dilation_w, dilation_h */
        rc = get_i8(r, t, 0, TFL_PAD_SAME, &o->padding);
        rc = rc ? rc : get_i32(r, t, 1, 0, &v[1]);
        rc = rc ? rc : get_i32(r, t, 2, 0, &v[2]);
        rc = rc ? rc : get_i32(r, t, 3, 0, &v[3]);
        rc = rc ? rc : get_i8(r, t, 4, TFL_ACT_NONE, &o->activation);
        rc = rc ? rc : get_i32(r, t, 5, 1, &v[5]);
        rc = rc ? rc : get_i32(r, t, 6, 1, &v[6]);
        if (rc)
            return rc;
        o->stride_w = v[1], o->stride_h = v[2], o->depth_multiplier = v[3];
        o->dilation_w = v[5], o->dilation_h = v[6];
        return 0;
    case TFL_OPT_POOL_2D: /* padding, stride_w, stride_h, filter_w, filter_h, activation */
        rc = get_i8(r, t, 0, TFL_PAD_SAME, &o->padding);
        rc = rc ? rc : get_i32(r, t, 1, 0, &v[1]);
        rc = rc ? rc : get_i32(r, t, 2, 0, &v[2]);
        rc = rc ? rc : get_i32(r, t, 3, 0, &v[3]);
        rc = rc ? rc : get_i32(r, t, 4, 0, &v[4]);
        rc = rc ? rc : get_i8(r, t, 5, TFL_ACT_NONE, &o->activation);
        if (rc)
            return rc;
        o->stride_w = v[1], o->stride_h = v[2], o->filter_w = v[3], o->filter_h = v[4];
        return 0;
    case TFL_OPT_CONCATENATION: /* axis, activation */
        rc = get_i32(r, t, 0, 0, &v[0]);
        rc = rc ? rc : get_i8(r, t, 1, TFL_ACT_NONE, &o->activation);
        o->axis = v[0];
        return rc;
    case TFL_OPT_ADD: /* activation */
    case TFL_OPT_MUL:
        return get_i8(r, t, 0, TFL_ACT_NONE, &o->activation);
    case TFL_OPT_STRIDED_SLICE: /* begin_mask, end_mask, ellipsis_mask, new_axis_mask,
                                   shrink_axis_mask, offset (bool) */
        for (int k = 0; k < 5 && !rc; k++)
            rc = get_i32(r, t, k, 0, &v[k]);
        rc = rc ? rc : get_u8(r, t, 5, 0, &o->offset);
        o->begin_mask = v[0], o->end_mask = v[1], o->ellipsis_mask = v[2];
        o->new_axis_mask = v[3], o->shrink_axis_mask = v[4];
        return rc;
    case TFL_OPT_RESHAPE: { /* new_shape */
        int n;
        const int32_t *s;
        rc = get_i32_vector(r, t, 0, &n, &s, "reshape new_shape");
        if (rc)
            return rc;
        if (!s)
            return 0;
        if (n > TFL_MAX_DIMS)
            return fail(r, "reshape options at byte %zu: %d dimensions (at most %d)", t->pos, n,
                        TFL_MAX_DIMS);
        o->n_new_shape = n;
        memcpy(o->new_shape, s, (size_t)n * 4);
        return 0;
    }
    default: /* options avface does not use: skipped */
        return 0;
    }
}

void tfl_init(tfl_model_t *m) { memset(m, 0, sizeof *m); }

void tfl_free(tfl_model_t *m)
{
    if (!m)
        return;
    free(m->tensors);
    free(m->operators);
    free(m->owned_);
    memset(m, 0, sizeof *m);
}

/* Check a tensor index vector: each entry in [lo, n). */
static int check_indices(rd_t *r, const int32_t *v, int n, int lo, int n_tensors,
                         const char *what, int which)
{
    for (int i = 0; i < n; i++)
        if (v[i] < lo || v[i] >= n_tensors)
            return fail(r, "%s %d: tensor index %d (of %d tensors) out of range", what, which,
                        (int)v[i], n_tensors);
    return 0;
}

/* Where the model's vectors are, as parse_model and parse_subgraph find them. */
typedef struct {
    uint32_t n_opc, n_buf;
    size_t opc_v, buf_v;     /* operator_codes, buffers */
    size_t t_v, op_v;        /* subgraph 0's tensors and operators */
} layout_t;

/* The model table: file identifier, version, description, and its three vectors. */
static int parse_model(rd_t *r, tfl_model_t *m, layout_t *l, size_t *sg_v)
{
    if (r->len < 8)
        return fail(r, "%zu bytes is too short for a TFLite model", r->len);
    if (memcmp(r->b + 4, "TFL3", 4))
        return fail(r, "no TFL3 file identifier at byte 4: not a TFLite model");
    if ((uintptr_t)r->b % 4)
        return fail(r, "model bytes are not 4-byte aligned in memory");
    table_t model;
    int rc = table_at(r, ld32(r->b), &model, "model");
    if (rc)
        return rc;
    int32_t version;
    if ((rc = get_i32(r, &model, MODEL_VERSION, 0, &version)))
        return rc;
    m->version = (uint32_t)version;
    if ((rc = get_string(r, &model, MODEL_DESCRIPTION, &m->description, "description")))
        return rc;
    uint32_t n_sg;
    if ((rc = get_vector(r, &model, MODEL_OPCODES, 4, &l->n_opc, &l->opc_v, "operator_codes")) ||
        (rc = get_vector(r, &model, MODEL_SUBGRAPHS, 4, &n_sg, sg_v, "subgraphs")) ||
        (rc = get_vector(r, &model, MODEL_BUFFERS, 4, &l->n_buf, &l->buf_v, "buffers")))
        return rc;
    if (n_sg == 0)
        return fail(r, "the model has no subgraph");
    m->n_subgraphs = (int)n_sg;
    m->n_buffers = (int)l->n_buf;
    return 0;
}

/* Subgraph 0: its vectors and input/output indices, and room for its tensors and operators. */
static int parse_subgraph(rd_t *r, tfl_model_t *m, size_t sg_v, layout_t *l)
{
    table_t sg;
    int rc;
    if ((rc = vector_table(r, sg_v, 0, &sg, "subgraph")))
        return rc;
    uint32_t n_t, n_op;
    if ((rc = get_vector(r, &sg, SG_TENSORS, 4, &n_t, &l->t_v, "tensors")) ||
        (rc = get_vector(r, &sg, SG_OPERATORS, 4, &n_op, &l->op_v, "operators")) ||
        (rc = get_i32_vector(r, &sg, SG_INPUTS, &m->n_inputs, &m->inputs, "subgraph inputs")) ||
        (rc = get_i32_vector(r, &sg, SG_OUTPUTS, &m->n_outputs, &m->outputs,
                             "subgraph outputs")))
        return rc;
    m->n_tensors = (int)n_t;
    m->n_operators = (int)n_op;
    if ((rc = check_indices(r, m->inputs, m->n_inputs, 0, m->n_tensors, "subgraph input", 0)) ||
        (rc = check_indices(r, m->outputs, m->n_outputs, 0, m->n_tensors, "subgraph output", 0)))
        return rc;
    /* Counts are bounded by the file size (4 bytes per entry), so these are too. */
    m->tensors = calloc(n_t ? n_t : 1, sizeof *m->tensors);
    m->operators = calloc(n_op ? n_op : 1, sizeof *m->operators);
    if (!m->tensors || !m->operators) {
        err_set(r->err, r->errsz, "out of memory for %u tensors and %u operators", n_t, n_op);
        return TFL_ENOMEM;
    }
    return 0;
}

/* Tensor i: shape, type, name, and its constant data (in the flatbuffer or after it). */
static int parse_tensor(rd_t *r, tfl_model_t *m, const layout_t *l, uint32_t i)
{
    tfl_tensor_t *tt = &m->tensors[i];
    table_t t;
    int n_dims, rc;
    const int32_t *dims;
    int32_t buffer;
    if ((rc = vector_table(r, l->t_v, i, &t, "tensor")) ||
        (rc = get_i32_vector(r, &t, TENSOR_SHAPE, &n_dims, &dims, "tensor shape")) ||
        (rc = get_i8(r, &t, TENSOR_TYPE, TFL_FLOAT32, &tt->type)) ||
        (rc = get_i32(r, &t, TENSOR_BUFFER, 0, &buffer)) ||
        (rc = get_name(r, &t, TENSOR_NAME, &tt->name, "tensor name")) ||
        (rc = get_u8(r, &t, TENSOR_IS_VARIABLE, 0, &tt->is_variable)))
        return rc;
    if (n_dims > TFL_MAX_DIMS)
        return fail(r, "tensor %u '%s' has %d dimensions (at most %d)", i, tt->name, n_dims,
                    TFL_MAX_DIMS);
    tt->n_dims = n_dims;
    if (n_dims)
        memcpy(tt->dims, dims, (size_t)n_dims * 4);
    tt->buffer = (uint32_t)buffer;
    if (tt->buffer >= l->n_buf && !(tt->buffer == 0 && l->n_buf == 0))
        return fail(r, "tensor %u '%s': buffer %u of %u", i, tt->name, tt->buffer, l->n_buf);
    if (tt->buffer == 0)
        return 0;
    table_t bt;
    uint32_t n;
    size_t data;
    uint64_t off, size;
    if ((rc = vector_table(r, l->buf_v, tt->buffer, &bt, "buffer")) ||
        (rc = get_vector(r, &bt, BUF_DATA, 1, &n, &data, "buffer data")) ||
        (rc = get_u64(r, &bt, BUF_OFFSET, &off)) || (rc = get_u64(r, &bt, BUF_SIZE, &size)))
        return rc;
    if (data && n) {
        tt->data = r->b + data;
        tt->data_len = n;
    } else if (off > 1) { /* data kept after the flatbuffer (models over 2 GB) */
        if (off > r->len || size > r->len - off)
            return fail(r, "tensor %u '%s': buffer %u at bytes %llu+%llu is outside the "
                           "%zu-byte file", i, tt->name, tt->buffer,
                        (unsigned long long)off, (unsigned long long)size, r->len);
        tt->data = size ? r->b + off : NULL;
        tt->data_len = (size_t)size;
    }
    return 0;
}

/* Operator i: its tensor indices, its operator code (builtin code, version, custom name) and
 * its builtin options. */
static int parse_operator(rd_t *r, tfl_model_t *m, const layout_t *l, uint32_t i)
{
    tfl_operator_t *op = &m->operators[i];
    table_t t;
    int32_t opc_index;
    int rc;
    default_options(&op->opt);
    if ((rc = vector_table(r, l->op_v, i, &t, "operator")) ||
        (rc = get_i32(r, &t, OP_OPCODE_INDEX, 0, &opc_index)) ||
        (rc = get_i32_vector(r, &t, OP_INPUTS, &op->n_inputs, &op->inputs,
                             "operator inputs")) ||
        (rc = get_i32_vector(r, &t, OP_OUTPUTS, &op->n_outputs, &op->outputs,
                             "operator outputs")) ||
        (rc = get_u8(r, &t, OP_OPTIONS_TYPE, TFL_OPT_NONE, &op->options_type)))
        return rc;
    if ((rc = check_indices(r, op->inputs, op->n_inputs, -1, m->n_tensors,
                            "input of operator", (int)i)) ||
        (rc = check_indices(r, op->outputs, op->n_outputs, 0, m->n_tensors,
                            "output of operator", (int)i)))
        return rc;
    if (opc_index < 0 || (uint32_t)opc_index >= l->n_opc)
        return fail(r, "operator %u: opcode index %d of %u operator codes", i,
                    (int)opc_index, l->n_opc);
    table_t oc;
    int deprecated;
    int32_t code, ver;
    if ((rc = vector_table(r, l->opc_v, (uint32_t)opc_index, &oc, "operator code")) ||
        (rc = get_i8(r, &oc, OPC_DEPRECATED_CODE, 0, &deprecated)) ||
        (rc = get_name(r, &oc, OPC_CUSTOM, &op->custom_code, "custom code")) ||
        (rc = get_i32(r, &oc, OPC_VERSION, 1, &ver)) ||
        (rc = get_i32(r, &oc, OPC_CODE, 0, &code)))
        return rc;
    /* Old files fill only the byte field, new ones both (the byte saturating at 127). */
    op->opcode = code > deprecated ? code : deprecated;
    op->opcode_version = ver;
    if (op->opcode < 0)
        return fail(r, "operator %u: negative builtin code %d", i, op->opcode);
    size_t opt_at;
    if ((rc = get_ref(r, &t, OP_OPTIONS, &opt_at)))
        return rc;
    if (opt_at && op->options_type != TFL_OPT_NONE) {
        table_t ot;
        if ((rc = table_at(r, opt_at, &ot, "operator options")) ||
            (rc = read_options(r, &ot, op->options_type, &op->opt)))
            return rc;
    }
    uint32_t n_co;
    size_t co;
    if ((rc = get_vector(r, &t, OP_CUSTOM_OPTIONS, 1, &n_co, &co, "custom options")))
        return rc;
    op->custom_options = co && n_co ? r->b + co : NULL;
    op->custom_options_len = op->custom_options ? n_co : 0;
    return 0;
}

static int parse(rd_t *r, tfl_model_t *m)
{
    layout_t l;
    size_t sg_v;
    int rc;
    if ((rc = parse_model(r, m, &l, &sg_v)) || (rc = parse_subgraph(r, m, sg_v, &l)))
        return rc;
    for (uint32_t i = 0; i < (uint32_t)m->n_tensors; i++)
        if ((rc = parse_tensor(r, m, &l, i)))
            return rc;
    for (uint32_t i = 0; i < (uint32_t)m->n_operators; i++)
        if ((rc = parse_operator(r, m, &l, i)))
            return rc;
    return 0;
}

int tfl_parse(const void *buf, size_t len, tfl_model_t *m, char *err, size_t errsz)
{
    rd_t r = {buf, len, err, errsz};
    tfl_init(m);
    if (!buf)
        return fail(&r, "no model bytes");
    int rc = parse(&r, m);
    if (rc)
        tfl_free(m);
    return rc;
}

int tfl_load(const char *path, tfl_model_t *m, char *err, size_t errsz)
{
    tfl_init(m);
    FILE *f = fopen(path, "rb");
    if (!f) {
        err_set(err, errsz, "cannot open '%s': %s", path, strerror(errno));
        return TFL_EIO;
    }
    size_t cap = 1 << 20, len = 0;
    uint8_t *b = malloc(cap);
    for (;;) {
        if (!b) {
            fclose(f);
            err_set(err, errsz, "out of memory reading '%s'", path);
            return TFL_ENOMEM;
        }
        len += fread(b + len, 1, cap - len, f);
        if (len < cap)
            break;
        uint8_t *nb = cap > SIZE_MAX / 2 ? NULL : realloc(b, cap * 2);
        if (!nb)
            free(b);
        b = nb;
        cap *= 2;
    }
    int bad = ferror(f);
    fclose(f);
    if (bad) {
        free(b);
        err_set(err, errsz, "cannot read '%s'", path);
        return TFL_EIO;
    }
    int rc = tfl_parse(b, len, m, err, errsz);
    if (rc) {
        free(b);
        if (err && errsz) { /* prefix the path: "'x.tflite': reason" */
            char tmp[512];
            snprintf(tmp, sizeof tmp, "%s", err);
            err_set(err, errsz, "'%s': %s", path, tmp);
        }
        return rc;
    }
    m->owned_ = b;
    m->size_ = len;
    return TFL_OK;
}

static const char *const op_names[] = {
    "ADD", "AVERAGE_POOL_2D", "CONCATENATION", "CONV_2D", "DEPTHWISE_CONV_2D",
    "DEPTH_TO_SPACE", "DEQUANTIZE", "EMBEDDING_LOOKUP", "FLOOR", "FULLY_CONNECTED",
    "HASHTABLE_LOOKUP", "L2_NORMALIZATION", "L2_POOL_2D", "LOCAL_RESPONSE_NORMALIZATION",
    "LOGISTIC", "LSH_PROJECTION", "LSTM", "MAX_POOL_2D", "MUL", "RELU", "RELU_N1_TO_1",
    "RELU6", "RESHAPE", "RESIZE_BILINEAR", "RNN", "SOFTMAX", "SPACE_TO_DEPTH", "SVDF", "TANH",
    "CONCAT_EMBEDDINGS", "SKIP_GRAM", "CALL", "CUSTOM", "EMBEDDING_LOOKUP_SPARSE", "PAD",
    "UNIDIRECTIONAL_SEQUENCE_RNN", "GATHER", "BATCH_TO_SPACE_ND", "SPACE_TO_BATCH_ND",
    "TRANSPOSE", "MEAN", "SUB", "DIV", "SQUEEZE", "UNIDIRECTIONAL_SEQUENCE_LSTM",
    "STRIDED_SLICE", "BIDIRECTIONAL_SEQUENCE_RNN", "EXP", "TOPK_V2", "SPLIT", "LOG_SOFTMAX",
    "DELEGATE", "BIDIRECTIONAL_SEQUENCE_LSTM", "CAST", "PRELU", "MAXIMUM", "ARG_MAX",
    "MINIMUM", "LESS", "NEG", "PADV2", "GREATER", "GREATER_EQUAL", "LESS_EQUAL", "SELECT",
    "SLICE", "SIN", "TRANSPOSE_CONV", "SPARSE_TO_DENSE", "TILE", "EXPAND_DIMS", "EQUAL",
    "NOT_EQUAL", "LOG", "SUM", "SQRT", "RSQRT", "SHAPE", "POW", "ARG_MIN", "FAKE_QUANT",
    "REDUCE_PROD", "REDUCE_MAX", "PACK", "LOGICAL_OR", "ONE_HOT", "LOGICAL_AND",
    "LOGICAL_NOT", "UNPACK", "REDUCE_MIN", "FLOOR_DIV", "REDUCE_ANY", "SQUARE", "ZEROS_LIKE",
    "FILL", "FLOOR_MOD", "RANGE", "RESIZE_NEAREST_NEIGHBOR", "LEAKY_RELU",
    "SQUARED_DIFFERENCE", "MIRROR_PAD", "ABS", "SPLIT_V", "UNIQUE", "CEIL", "REVERSE_V2",
    "ADD_N", "GATHER_ND", "COS", "WHERE", "RANK", "ELU", "REVERSE_SEQUENCE", "MATRIX_DIAG",
    "QUANTIZE", "MATRIX_SET_DIAG", "ROUND",
};

const char *tfl_op_name(int opcode)
{
    if (opcode < 0 || (size_t)opcode >= sizeof op_names / sizeof op_names[0])
        return "?";
    return op_names[opcode];
}

static const char *const type_names[] = {
    "FLOAT32", "FLOAT16", "INT32", "UINT8", "INT64", "STRING", "BOOL", "INT16", "COMPLEX64",
    "INT8", "FLOAT64", "COMPLEX128", "UINT64", "RESOURCE", "VARIANT", "UINT32", "UINT16",
    "INT4", "BFLOAT16",
};

const char *tfl_type_name(int type)
{
    if (type < 0 || (size_t)type >= sizeof type_names / sizeof type_names[0])
        return "?";
    return type_names[type];
}

/* Bytes per element of a TensorType; 0 for STRING, INT4, RESOURCE, VARIANT and unknowns. */
static size_t tfl_type_size(int type)
{
    switch (type) {
    case TFL_UINT8: case TFL_BOOL: case TFL_INT8: return 1;
    case TFL_FLOAT16: case TFL_INT16: case TFL_UINT16: case TFL_BFLOAT16: return 2;
    case TFL_FLOAT32: case TFL_INT32: case TFL_UINT32: return 4;
    case TFL_INT64: case TFL_COMPLEX64: case TFL_FLOAT64: case TFL_UINT64: return 8;
    case TFL_COMPLEX128: return 16;
    default: return 0;
    }
}

const char *tfl_padding_name(int padding)
{
    return padding == TFL_PAD_SAME ? "SAME" : padding == TFL_PAD_VALID ? "VALID" : "?";
}

const char *tfl_activation_name(int activation)
{
    static const char *const names[] = {"NONE", "RELU", "RELU_N1_TO_1", "RELU6", "TANH",
                                        "SIGN_BIT"};
    if (activation < 0 || activation > 5)
        return "?";
    return names[activation];
}

int64_t tfl_tensor_elements(const tfl_tensor_t *t)
{
    int64_t n = 1;
    for (int i = 0; i < t->n_dims; i++) {
        if (t->dims[i] < 0)
            return -1;
        if (t->dims[i] && n > INT64_MAX / t->dims[i])
            return -1;
        n *= t->dims[i];
    }
    return n;
}

/* ---- the supported set ---- */

typedef struct {
    int opcode;
    int min_in, max_in; /* input count range */
    int required_in;    /* leading inputs that must be present (not -1) */
    int options;        /* TFL_OPT_* the operator carries, TFL_OPT_NONE for none */
} op_rule_t;

static const op_rule_t rules[] = {
    {TFL_OP_ADD, 2, 2, 2, TFL_OPT_ADD},
    {TFL_OP_CONCATENATION, 1, 1 << 20, 1, TFL_OPT_CONCATENATION},
    {TFL_OP_CONV_2D, 2, 3, 2, TFL_OPT_CONV_2D},
    {TFL_OP_DEPTHWISE_CONV_2D, 2, 3, 2, TFL_OPT_DEPTHWISE_CONV_2D},
    {TFL_OP_DEQUANTIZE, 1, 1, 1, TFL_OPT_NONE},
    {TFL_OP_MAX_POOL_2D, 1, 1, 1, TFL_OPT_POOL_2D},
    {TFL_OP_MUL, 2, 2, 2, TFL_OPT_NONE},
    {TFL_OP_PAD, 2, 2, 2, TFL_OPT_NONE},
    {TFL_OP_PRELU, 2, 2, 2, TFL_OPT_NONE},
    {TFL_OP_RELU, 1, 1, 1, TFL_OPT_NONE},
    {TFL_OP_RESHAPE, 1, 2, 1, TFL_OPT_NONE},
    {TFL_OP_STRIDED_SLICE, 4, 4, 4, TFL_OPT_NONE},
    {TFL_OP_CUSTOM, 1, 2, 1, TFL_OPT_NONE}, /* only the names of custom_names */
};

/* MediaPipe's custom operators lib/cnn runs (its cnn_custom.c checks their options). */
static const char *const custom_names[] = {"Landmarks2TransformMatrix", "TransformTensorBilinear",
                                           "TransformLandmarks"};

static const char supported_list[] = "ADD, CONCATENATION, CONV_2D, DEPTHWISE_CONV_2D, "
                                     "DEQUANTIZE, MAX_POOL_2D, MUL, PAD, PRELU, RELU, RESHAPE, "
                                     "STRIDED_SLICE; custom Landmarks2TransformMatrix, "
                                     "TransformTensorBilinear, TransformLandmarks";

int tfl_check_supported(const tfl_model_t *m, char *err, size_t errsz)
{
    for (int i = 0; i < m->n_operators; i++) {
        const tfl_operator_t *op = &m->operators[i];
        const op_rule_t *rule = NULL;
        for (size_t k = 0; k < sizeof rules / sizeof rules[0]; k++)
            if (rules[k].opcode == op->opcode)
                rule = &rules[k];
        if (rule && op->opcode == TFL_OP_CUSTOM) {
            int known = 0;
            for (size_t k = 0; k < sizeof custom_names / sizeof custom_names[0]; k++)
                known |= !strcmp(op->custom_code, custom_names[k]);
            if (!known)
                rule = NULL;
        }
        const char *name = tfl_op_name(op->opcode);
        if (!rule) {
            if (op->opcode == TFL_OP_CUSTOM)
                err_set(err, errsz, "operator %d is the custom operator '%s', not in the "
                        "supported set (%s)", i, op->custom_code, supported_list);
            else if (strcmp(name, "?"))
                err_set(err, errsz, "operator %d is %s (builtin %d), not in the supported set "
                        "(%s)", i, name, op->opcode, supported_list);
            else
                err_set(err, errsz, "operator %d is builtin %d, not in the supported set (%s)",
                        i, op->opcode, supported_list);
            return TFL_EUNSUPPORTED;
        }
        const char *why = NULL;
        const tfl_options_t *o = &op->opt;
        if (op->n_inputs < rule->min_in || op->n_inputs > rule->max_in)
            why = "wrong number of inputs";
        else if (op->n_outputs != 1)
            why = "not exactly one output";
        for (int k = 0; !why && k < rule->required_in; k++)
            if (op->inputs[k] < 0)
                why = "a required input is missing";
        if (!why && rule->options != TFL_OPT_NONE && op->options_type != rule->options)
            why = "its options table is missing or of another operator";
        if (!why && (o->activation < TFL_ACT_NONE || o->activation > TFL_ACT_RELU6))
            why = "its fused activation is not a clamp (NONE, RELU, RELU_N1_TO_1, RELU6)";
        if (!why && (rule->options == TFL_OPT_CONV_2D || rule->options == TFL_OPT_POOL_2D ||
                     rule->options == TFL_OPT_DEPTHWISE_CONV_2D)) {
            if (o->padding != TFL_PAD_SAME && o->padding != TFL_PAD_VALID)
                why = "padding is neither SAME nor VALID";
            else if (o->stride_w < 1 || o->stride_h < 1)
                why = "a stride is below 1";
            else if (o->dilation_w < 1 || o->dilation_h < 1)
                why = "a dilation is below 1";
            else if (rule->options == TFL_OPT_POOL_2D && (o->filter_w < 1 || o->filter_h < 1))
                why = "a pool filter size is below 1";
            else if (rule->options == TFL_OPT_DEPTHWISE_CONV_2D && o->depth_multiplier < 0)
                why = "the depth multiplier is negative";
        }
        if (why) {
            err_set(err, errsz, "operator %d (%s): %s", i, name, why);
            return TFL_EUNSUPPORTED;
        }
    }
    for (int i = 0; i < m->n_tensors; i++) {
        const tfl_tensor_t *t = &m->tensors[i];
        if (!t->data)
            continue;
        int64_t n = tfl_tensor_elements(t);
        size_t es = tfl_type_size(t->type);
        if (n < 0 || !es || (uint64_t)n > SIZE_MAX / es || (size_t)n * es != t->data_len) {
            err_set(err, errsz, "constant tensor %d '%s' (%s, %lld elements) holds %zu bytes", i,
                    t->name, tfl_type_name(t->type), (long long)n, t->data_len);
            return TFL_EUNSUPPORTED;
        }
    }
    return TFL_OK;
}

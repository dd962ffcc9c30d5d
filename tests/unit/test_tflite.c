/* TFLite reader: a small model assembled byte by byte here from the flatbuffer layout and
 * schema.fbs field ids (independent of the reader's code), damaged copies of it and of the
 * real MediaPipe models (truncated at every length up to a bound, bytes flipped), and the
 * known facts of the two models scripts/fetch-face-models installs in build/models. */
#include <stdint.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "tflite/tflite.h"

static char err[512];

/* ---- a forward flatbuffer assembler: objects are appended, references patched later, so
 * every uoffset points forward as the format requires ---- */
typedef struct {
    _Alignas(16) uint8_t b[8192];
    size_t n;
} fb_t;

typedef struct {
    size_t pos;
    size_t slot[16]; /* byte position of each present field (4-byte slots) */
} tbl_t;

static void align(fb_t *f, size_t a)
{
    while (f->n % a)
        f->b[f->n++] = 0;
}
static void set8(fb_t *f, size_t at, uint8_t v) { f->b[at] = v; }
static void set16(fb_t *f, size_t at, uint16_t v)
{
    f->b[at] = (uint8_t)v;
    f->b[at + 1] = (uint8_t)(v >> 8);
}
static void set32(fb_t *f, size_t at, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        f->b[at + (size_t)i] = (uint8_t)(v >> (8 * i));
}
static size_t put32(fb_t *f, uint32_t v)
{
    align(f, 4);
    size_t at = f->n;
    set32(f, at, v);
    f->n += 4;
    return at;
}
static void patch(fb_t *f, size_t at, size_t target) { set32(f, at, (uint32_t)(target - at)); }

/* A table of nfields field ids of which those in mask are present, each in a 4-byte slot;
 * the vtable goes right before the table. */
static tbl_t table(fb_t *f, int nfields, uint32_t mask)
{
    tbl_t t;
    memset(&t, 0, sizeof t);
    int present = 0;
    for (int i = 0; i < nfields; i++)
        present += (mask >> i) & 1;
    align(f, 2);
    size_t vt = f->n;
    set16(f, vt, (uint16_t)(4 + 2 * nfields));
    set16(f, vt + 2, (uint16_t)(4 + 4 * present));
    int k = 0;
    for (int i = 0; i < nfields; i++)
        set16(f, vt + 4 + 2 * (size_t)i, (mask >> i & 1) ? (uint16_t)(4 + 4 * k++) : 0);
    f->n = vt + 4 + 2 * (size_t)nfields;
    align(f, 4);
    t.pos = f->n;
    set32(f, t.pos, (uint32_t)(t.pos - vt)); /* soffset: vtable = table - soffset */
    memset(f->b + t.pos + 4, 0, 4 * (size_t)present);
    f->n = t.pos + 4 + 4 * (size_t)present;
    k = 0;
    for (int i = 0; i < nfields; i++)
        if (mask >> i & 1)
            t.slot[i] = t.pos + 4 + 4 * (size_t)k++;
    return t;
}

static size_t vec_i32(fb_t *f, int n, const int32_t *v)
{
    size_t at = put32(f, (uint32_t)n);
    for (int i = 0; i < n; i++)
        put32(f, (uint32_t)v[i]);
    return at;
}
static size_t vec_bytes(fb_t *f, size_t n, const void *v)
{
    size_t at = put32(f, (uint32_t)n);
    memcpy(f->b + f->n, v, n);
    f->n += n;
    return at;
}
static size_t str(fb_t *f, const char *s)
{
    size_t at = vec_bytes(f, strlen(s), s);
    f->b[f->n++] = 0;
    return at;
}
static size_t vec_refs(fb_t *f, int n) /* n uoffsets patched later; returns the count */
{
    size_t at = put32(f, (uint32_t)n);
    for (int i = 0; i < n; i++)
        put32(f, 0);
    return at;
}
static void ref_field(fb_t *f, const tbl_t *t, int id, size_t target) { patch(f, t->slot[id], target); }
static void ref_elem(fb_t *f, size_t vec, int i, size_t target)
{
    patch(f, vec + 4 + 4 * (size_t)i, target);
}

/* Variants of the hand model, to see the checks fire. */
enum { V_GOOD, V_SOFTMAX, V_NO_CONV_OPTIONS, V_BAD_OUTPUT_INDEX, V_BAD_BUFFER_INDEX,
       V_SHORT_WEIGHTS, V_CUSTOM, V_HIGH, V_CUSTOM_CTRL, V_NAME_CTRL };

static const float w_vals[6] = {1, 2, 3, 4, 5, 6};
static const float b_vals[3] = {0.5f, -0.5f, 0.25f};
static const uint16_t alpha_vals[3] = {0x3c00, 0x3800, 0x0000}; /* fp16 1, 0.5, 0 */

/* Model: tensors in[1,4,4,2] f32, w[3,1,1,2] f32 const, b[3] f32 const, c[1,2,2,3] f32,
 * alpha[3] f16 const, y[1,2,2,3] f32; op 0 CONV_2D(in,w,b)->c VALID stride 2x2 RELU6,
 * op 1 PRELU(c,alpha)->y; inputs [0], outputs [5]. */
static void build(fb_t *f, int variant)
{
    memset(f, 0, sizeof *f);
    f->n = 8;
    memcpy(f->b + 4, "TFL3", 4);
    /* Model: version, operator_codes, subgraphs, description, buffers */
    tbl_t model = table(f, 5, 0x1f);
    patch(f, 0, model.pos);
    set32(f, model.slot[0], 3);

    size_t opcodes = vec_refs(f, 2);
    ref_field(f, &model, 1, opcodes);
    /* OperatorCode 0: only the old byte field (CONV_2D); 1: only the int field (PRELU) */
    tbl_t oc0 = table(f, 4, 0x5);
    set8(f, oc0.slot[0], TFL_OP_CONV_2D);
    set32(f, oc0.slot[2], 1);
    ref_elem(f, opcodes, 0, oc0.pos);
    /* (V_SOFTMAX: both fields, as current converters write codes below 127; V_HIGH: the byte
     * saturated at 127 and the real code in the int field) */
    int code = variant == V_SOFTMAX ? 25 : variant == V_HIGH ? 150
             : variant == V_CUSTOM || variant == V_CUSTOM_CTRL ? TFL_OP_CUSTOM : TFL_OP_PRELU;
    int custom = variant == V_CUSTOM || variant == V_CUSTOM_CTRL;
    tbl_t oc1 = table(f, 4, custom ? 0xb : variant == V_GOOD || variant == V_NAME_CTRL ? 0x8 : 0x9);
    if (variant != V_GOOD && variant != V_NAME_CTRL)
        set8(f, oc1.slot[0], (uint8_t)(code > 127 ? 127 : code));
    set32(f, oc1.slot[3], (uint32_t)code);
    if (custom) /* V_CUSTOM_CTRL: a newline inside, as a damaged file may hold */
        ref_field(f, &oc1, 1, str(f, variant == V_CUSTOM ? "FancyOp" : "Fancy\nOp"));
    ref_elem(f, opcodes, 1, oc1.pos);

    size_t subgraphs = vec_refs(f, 1);
    ref_field(f, &model, 2, subgraphs);
    ref_field(f, &model, 3, str(f, "hand"));
    /* SubGraph: tensors, inputs, outputs, operators, name */
    tbl_t sg = table(f, 5, 0x1f);
    ref_elem(f, subgraphs, 0, sg.pos);
    size_t tensors = vec_refs(f, 6);
    ref_field(f, &sg, 0, tensors);
    ref_field(f, &sg, 1, vec_i32(f, 1, (int32_t[]){0}));
    ref_field(f, &sg, 2, vec_i32(f, 1, (int32_t[]){variant == V_BAD_OUTPUT_INDEX ? 6 : 5}));
    size_t ops = vec_refs(f, 2);
    ref_field(f, &sg, 3, ops);
    ref_field(f, &sg, 4, str(f, "main"));

    static const struct {
        const char *name;
        int type, n_dims, dims[4], buffer;
    } ts[6] = {
        {"in", TFL_FLOAT32, 4, {1, 4, 4, 2}, 0}, {"w", TFL_FLOAT32, 4, {3, 1, 1, 2}, 1},
        {"b", TFL_FLOAT32, 1, {3}, 2},           {"c", TFL_FLOAT32, 4, {1, 2, 2, 3}, 0},
        {"alpha", TFL_FLOAT16, 1, {3}, 3},       {"y", TFL_FLOAT32, 4, {1, 2, 2, 3}, 0},
    };
    for (int i = 0; i < 6; i++) {
        /* Tensor: shape, type, buffer, name */
        tbl_t t = table(f, 4, ts[i].buffer ? 0xf : 0xb);
        ref_elem(f, tensors, i, t.pos);
        set8(f, t.slot[1], (uint8_t)ts[i].type);
        if (ts[i].buffer)
            set32(f, t.slot[2], variant == V_BAD_BUFFER_INDEX && i == 4 ? 9u
                                                                        : (uint32_t)ts[i].buffer);
        ref_field(f, &t, 0, vec_i32(f, ts[i].n_dims, ts[i].dims));
        ref_field(f, &t, 3, str(f, variant == V_NAME_CTRL && i == 3 ? "c\033[2J" : ts[i].name));
    }

    /* Operator 0: opcode_index, inputs, outputs, options type, options */
    tbl_t op0 = table(f, 5, variant == V_NO_CONV_OPTIONS ? 0x7 : 0x1f);
    ref_elem(f, ops, 0, op0.pos);
    set32(f, op0.slot[0], 0);
    ref_field(f, &op0, 1, vec_i32(f, 3, (int32_t[]){0, 1, 2}));
    ref_field(f, &op0, 2, vec_i32(f, 1, (int32_t[]){3}));
    if (variant != V_NO_CONV_OPTIONS) {
        set8(f, op0.slot[3], TFL_OPT_CONV_2D);
        /* Conv2DOptions: padding, stride_w, stride_h, activation (dilations absent) */
        tbl_t co = table(f, 6, 0xf);
        ref_field(f, &op0, 4, co.pos);
        set8(f, co.slot[0], TFL_PAD_VALID);
        set32(f, co.slot[1], 2);
        set32(f, co.slot[2], 3);
        set8(f, co.slot[3], TFL_ACT_RELU6);
    }
    tbl_t op1 = table(f, 3, 0x7);
    ref_elem(f, ops, 1, op1.pos);
    set32(f, op1.slot[0], 1);
    ref_field(f, &op1, 1, vec_i32(f, 2, (int32_t[]){3, 4}));
    ref_field(f, &op1, 2, vec_i32(f, 1, (int32_t[]){5}));

    size_t buffers = vec_refs(f, 4);
    ref_field(f, &model, 4, buffers);
    tbl_t b0 = table(f, 1, 0); /* the empty sentinel */
    ref_elem(f, buffers, 0, b0.pos);
    const void *data[3] = {w_vals, b_vals, alpha_vals};
    size_t sizes[3] = {variant == V_SHORT_WEIGHTS ? 20 : sizeof w_vals, sizeof b_vals,
                       sizeof alpha_vals};
    for (int i = 0; i < 3; i++) {
        tbl_t bt = table(f, 1, 1);
        ref_elem(f, buffers, i + 1, bt.pos);
        align(f, 16);
        f->n += 12; /* so that the data itself starts 16-aligned, as converters do */
        ref_field(f, &bt, 0, vec_bytes(f, sizes[i], data[i]));
    }
}

/* Whatever the reader accepts must point inside the bytes it was given. */
static int consistent(const tfl_model_t *m, const uint8_t *b, size_t len)
{
    for (int i = 0; i < m->n_tensors; i++) {
        const tfl_tensor_t *t = &m->tensors[i];
        if (t->data && (t->data < b || t->data_len > len || (size_t)(t->data - b) > len - t->data_len))
            return 0;
        if (t->n_dims < 0 || t->n_dims > TFL_MAX_DIMS)
            return 0;
        if (*t->name && ((const uint8_t *)t->name < b ||
                         (const uint8_t *)t->name + strlen(t->name) >= b + len))
            return 0;
    }
    for (int i = 0; i < m->n_operators; i++) {
        const tfl_operator_t *op = &m->operators[i];
        for (int k = 0; k < op->n_inputs; k++)
            if (op->inputs[k] < -1 || op->inputs[k] >= m->n_tensors)
                return 0;
        for (int k = 0; k < op->n_outputs; k++)
            if (op->outputs[k] < 0 || op->outputs[k] >= m->n_tensors)
                return 0;
    }
    for (int i = 0; i < m->n_inputs; i++)
        if (m->inputs[i] < 0 || m->inputs[i] >= m->n_tensors)
            return 0;
    for (int i = 0; i < m->n_outputs; i++)
        if (m->outputs[i] < 0 || m->outputs[i] >= m->n_tensors)
            return 0;
    return 1;
}

static void test_hand_model(void)
{
    static fb_t f;
    build(&f, V_GOOD);
    tfl_model_t m;
    CHECK(tfl_parse(f.b, f.n, &m, err, sizeof err) == TFL_OK);
    CHECK(consistent(&m, f.b, f.n));
    CHECK(m.version == 3);
    CHECK(!strcmp(m.description, "hand"));
    CHECK(m.n_subgraphs == 1 && m.n_buffers == 4);
    CHECK(m.n_tensors == 6 && m.n_operators == 2);
    CHECK(m.n_inputs == 1 && m.inputs[0] == 0 && m.n_outputs == 1 && m.outputs[0] == 5);
    CHECK(!strcmp(m.tensors[0].name, "in") && m.tensors[0].type == TFL_FLOAT32);
    CHECK(m.tensors[0].n_dims == 4 && m.tensors[0].dims[1] == 4 && m.tensors[0].dims[3] == 2);
    CHECK(!m.tensors[0].data && m.tensors[0].data_len == 0);
    CHECK(m.tensors[1].data_len == sizeof w_vals && !memcmp(m.tensors[1].data, w_vals, 24));
    CHECK(m.tensors[2].data_len == sizeof b_vals && !memcmp(m.tensors[2].data, b_vals, 12));
    CHECK(!strcmp(m.tensors[4].name, "alpha") && m.tensors[4].type == TFL_FLOAT16);
    CHECK(m.tensors[4].data_len == 6 && !memcmp(m.tensors[4].data, alpha_vals, 6));
    CHECK(((uintptr_t)m.tensors[1].data) % 16 == 0);
    CHECK(tfl_tensor_elements(&m.tensors[3]) == 12);
    const tfl_operator_t *c = &m.operators[0], *p = &m.operators[1];
    CHECK(c->opcode == TFL_OP_CONV_2D && c->opcode_version == 1);
    CHECK(c->n_inputs == 3 && c->inputs[0] == 0 && c->inputs[1] == 1 && c->inputs[2] == 2);
    CHECK(c->n_outputs == 1 && c->outputs[0] == 3);
    CHECK(c->options_type == TFL_OPT_CONV_2D);
    CHECK(c->opt.padding == TFL_PAD_VALID && c->opt.stride_w == 2 && c->opt.stride_h == 3);
    CHECK(c->opt.dilation_w == 1 && c->opt.dilation_h == 1); /* schema defaults */
    CHECK(c->opt.activation == TFL_ACT_RELU6);
    CHECK(p->opcode == TFL_OP_PRELU && p->options_type == TFL_OPT_NONE);
    CHECK(p->n_inputs == 2 && p->inputs[1] == 4 && p->outputs[0] == 5);
    CHECK(!strcmp(tfl_op_name(p->opcode), "PRELU") && !strcmp(tfl_op_name(999), "?"));
    CHECK(tfl_check_supported(&m, err, sizeof err) == TFL_OK);
    tfl_free(&m);
    CHECK(m.tensors == NULL && m.n_tensors == 0);
}

static void test_unsupported_named(void)
{
    static fb_t f;
    tfl_model_t m;
    build(&f, V_SOFTMAX); /* (MUL, the old example, is in the set since lib/cnn runs it) */
    CHECK(tfl_parse(f.b, f.n, &m, err, sizeof err) == TFL_OK);
    CHECK(tfl_check_supported(&m, err, sizeof err) == TFL_EUNSUPPORTED);
    CHECK(strstr(err, "operator 1 is SOFTMAX (builtin 25)"));
    tfl_free(&m);

    build(&f, V_HIGH);
    CHECK(tfl_parse(f.b, f.n, &m, err, sizeof err) == TFL_OK);
    CHECK(m.operators[1].opcode == 150);
    CHECK(tfl_check_supported(&m, err, sizeof err) == TFL_EUNSUPPORTED);
    CHECK(strstr(err, "operator 1 is builtin 150, not in the supported set"));
    tfl_free(&m);

    build(&f, V_CUSTOM);
    CHECK(tfl_parse(f.b, f.n, &m, err, sizeof err) == TFL_OK);
    CHECK(m.operators[1].opcode == TFL_OP_CUSTOM);
    CHECK(tfl_check_supported(&m, err, sizeof err) == TFL_EUNSUPPORTED);
    CHECK(strstr(err, "custom operator 'FancyOp'"));
    tfl_free(&m);

    /* Names the messages quote: a control byte (newline, escape) is refused at parse time, so
     * no error line can carry one (found by fuzz_cnn: a custom code with a newline) */
    build(&f, V_CUSTOM_CTRL);
    CHECK(tfl_parse(f.b, f.n, &m, err, sizeof err) == TFL_EFORMAT);
    CHECK(strstr(err, "custom code holds control byte 0x0a at character 5") && !strchr(err, '\n'));
    build(&f, V_NAME_CTRL);
    CHECK(tfl_parse(f.b, f.n, &m, err, sizeof err) == TFL_EFORMAT);
    CHECK(strstr(err, "tensor name holds control byte 0x1b at character 1"));

    build(&f, V_NO_CONV_OPTIONS);
    CHECK(tfl_parse(f.b, f.n, &m, err, sizeof err) == TFL_OK);
    CHECK(m.operators[0].options_type == TFL_OPT_NONE && m.operators[0].opt.stride_w == 0);
    CHECK(tfl_check_supported(&m, err, sizeof err) == TFL_EUNSUPPORTED);
    CHECK(strstr(err, "operator 0 (CONV_2D)"));
    tfl_free(&m);

    build(&f, V_SHORT_WEIGHTS);
    CHECK(tfl_parse(f.b, f.n, &m, err, sizeof err) == TFL_OK);
    CHECK(tfl_check_supported(&m, err, sizeof err) == TFL_EUNSUPPORTED);
    CHECK(strstr(err, "tensor 1 'w'") && strstr(err, "20 bytes"));
    tfl_free(&m);
}

static void test_bad_indices_rejected(void)
{
    static fb_t f;
    tfl_model_t m;
    build(&f, V_BAD_OUTPUT_INDEX);
    CHECK(tfl_parse(f.b, f.n, &m, err, sizeof err) == TFL_EFORMAT);
    CHECK(strstr(err, "out of range"));
    CHECK(m.tensors == NULL && m.n_tensors == 0);
    build(&f, V_BAD_BUFFER_INDEX);
    CHECK(tfl_parse(f.b, f.n, &m, err, sizeof err) == TFL_EFORMAT);
    CHECK(strstr(err, "buffer 9 of 4"));
    build(&f, V_GOOD);
    memcpy(f.b + 4, "TFL2", 4);
    CHECK(tfl_parse(f.b, f.n, &m, err, sizeof err) == TFL_EFORMAT);
    CHECK(strstr(err, "identifier"));
    CHECK(tfl_parse(f.b, 3, &m, err, sizeof err) == TFL_EFORMAT);
    build(&f, V_GOOD);
    CHECK(tfl_parse(f.b + 4, f.n - 4, &m, err, sizeof err) == TFL_EFORMAT); /* shifted */
}

/* Parse a copy of the first len bytes in its own allocation, so ASan sees any overread. */
static int parse_copy(const uint8_t *b, size_t len, int *ok)
{
    uint8_t *c = malloc(len ? len : 1);
    if (!c)
        return 0;
    memcpy(c, b, len);
    tfl_model_t m;
    int rc = tfl_parse(c, len, &m, err, sizeof err);
    int good = 1;
    if (rc == TFL_OK) {
        good = consistent(&m, c, len);
        tfl_check_supported(&m, err, sizeof err);
        tfl_free(&m);
    } else if (m.tensors || m.operators || !err[0]) {
        good = 0; /* a failure leaves the model empty and says why */
    }
    free(c);
    *ok = rc == TFL_OK;
    return good;
}

static void test_hand_truncated_and_flipped(void)
{
    static fb_t f;
    build(&f, V_GOOD);
    int ok;
    for (size_t len = 0; len < f.n; len++) {
        CHECK(parse_copy(f.b, len, &ok));
        /* the last bytes are the alpha buffer's data: every shorter copy loses something */
        CHECK(!ok);
    }
    CHECK(parse_copy(f.b, f.n, &ok) && ok);
    for (size_t at = 0; at < f.n; at++)
        for (int bit = 0; bit < 8; bit++) {
            f.b[at] ^= (uint8_t)(1u << bit);
            CHECK(parse_copy(f.b, f.n, &ok));
            f.b[at] ^= (uint8_t)(1u << bit);
        }
    for (size_t at = 0; at < f.n; at++) {
        uint8_t keep = f.b[at];
        f.b[at] = 0xff;
        CHECK(parse_copy(f.b, f.n, &ok));
        f.b[at] = 0x80;
        CHECK(parse_copy(f.b, f.n, &ok));
        f.b[at] = keep;
    }
}

/* ---- the MediaPipe models (scripts/fetch-face-models) ---- */

static int model_path(char *out, size_t n, const char *file)
{
    const char *dir = getenv("AVFACE_MODELS");
    snprintf(out, n, "%s/%s", dir && *dir ? dir : "build/models", file);
    return access(out, R_OK) == 0;
}

static int have_models(void)
{
    char p[512];
    return model_path(p, sizeof p, "face_landmark.tflite") &&
           model_path(p, sizeof p, "face_detection_short_range.tflite");
}

static int count_op(const tfl_model_t *m, int opcode)
{
    int n = 0;
    for (int i = 0; i < m->n_operators; i++)
        n += m->operators[i].opcode == opcode;
    return n;
}

static int dims_are(const tfl_tensor_t *t, int n, const int *d)
{
    if (t->n_dims != n)
        return 0;
    for (int i = 0; i < n; i++)
        if (t->dims[i] != d[i])
            return 0;
    return 1;
}

/* Every operator is in allowed (n codes). */
static int ops_within(const tfl_model_t *m, const int *allowed, int n)
{
    for (int i = 0; i < m->n_operators; i++) {
        int hit = 0;
        for (int k = 0; k < n; k++)
            hit |= m->operators[i].opcode == allowed[k];
        if (!hit)
            return 0;
    }
    return 1;
}

static void test_face_landmark_model(void)
{
    char p[512];
    if (!model_path(p, sizeof p, "face_landmark.tflite")) {
        printf("PASS test_face_landmark_model skipped: no %s (run scripts/fetch-face-models)\n", p);
        return;
    }
    tfl_model_t m;
    CHECK(tfl_load(p, &m, err, sizeof err) == TFL_OK);
    CHECK(m.version == 3 && m.n_subgraphs == 1);
    CHECK(m.n_inputs == 1 && m.n_outputs == 2);
    const tfl_tensor_t *in = &m.tensors[m.inputs[0]];
    CHECK(in->type == TFL_FLOAT32 && dims_are(in, 4, (int[]){1, 192, 192, 3}));
    /* 468 landmarks x (x, y, z) and the face-presence score */
    CHECK(dims_are(&m.tensors[m.outputs[0]], 4, (int[]){1, 1, 1, 1404}));
    CHECK(dims_are(&m.tensors[m.outputs[1]], 4, (int[]){1, 1, 1, 1}));
    static const int allowed[] = {TFL_OP_CONV_2D, TFL_OP_PRELU, TFL_OP_DEPTHWISE_CONV_2D,
                                  TFL_OP_ADD, TFL_OP_MAX_POOL_2D, TFL_OP_PAD,
                                  TFL_OP_DEQUANTIZE};
    CHECK(ops_within(&m, allowed, 7));
    CHECK(m.n_operators == 210);
    CHECK(count_op(&m, TFL_OP_CONV_2D) == 25 && count_op(&m, TFL_OP_PRELU) == 23);
    CHECK(count_op(&m, TFL_OP_DEPTHWISE_CONV_2D) == 20 && count_op(&m, TFL_OP_ADD) == 20);
    CHECK(count_op(&m, TFL_OP_MAX_POOL_2D) == 6 && count_op(&m, TFL_OP_PAD) == 3);
    CHECK(count_op(&m, TFL_OP_DEQUANTIZE) == 113);
    /* weights are fp16 constants, each DEQUANTIZE turns one into an fp32 tensor */
    for (int i = 0; i < m.n_operators; i++)
        if (m.operators[i].opcode == TFL_OP_DEQUANTIZE) {
            const tfl_tensor_t *src = &m.tensors[m.operators[i].inputs[0]];
            CHECK(src->type == TFL_FLOAT16 && src->data);
            CHECK(src->data_len == 2 * (size_t)tfl_tensor_elements(src));
            CHECK(m.tensors[m.operators[i].outputs[0]].type == TFL_FLOAT32);
        }
    /* the first layer: 3x3 stride-2 SAME convolution to 16 channels */
    int first = -1;
    for (int i = 0; i < m.n_operators && first < 0; i++)
        if (m.operators[i].opcode == TFL_OP_CONV_2D)
            first = i;
    CHECK(first >= 0);
    const tfl_operator_t *c = &m.operators[first];
    CHECK(c->inputs[0] == m.inputs[0] && c->opt.stride_w == 2 && c->opt.stride_h == 2);
    CHECK(c->opt.padding == TFL_PAD_SAME);
    CHECK(dims_are(&m.tensors[c->inputs[1]], 4, (int[]){16, 3, 3, 3}));
    CHECK(tfl_check_supported(&m, err, sizeof err) == TFL_OK);
    tfl_free(&m);
}

static void test_face_detection_model(void)
{
    char p[512];
    if (!model_path(p, sizeof p, "face_detection_short_range.tflite")) {
        printf("PASS test_face_detection_model skipped: no %s (run scripts/fetch-face-models)\n",
               p);
        return;
    }
    tfl_model_t m;
    CHECK(tfl_load(p, &m, err, sizeof err) == TFL_OK);
    CHECK(m.n_inputs == 1 && m.n_outputs == 2);
    const tfl_tensor_t *in = &m.tensors[m.inputs[0]];
    CHECK(in->type == TFL_FLOAT32 && dims_are(in, 4, (int[]){1, 128, 128, 3}));
    /* 896 anchors: 16 box/keypoint regressors and one score each */
    CHECK(dims_are(&m.tensors[m.outputs[0]], 3, (int[]){1, 896, 16}));
    CHECK(dims_are(&m.tensors[m.outputs[1]], 3, (int[]){1, 896, 1}));
    static const int allowed[] = {TFL_OP_CONV_2D, TFL_OP_PRELU, TFL_OP_DEPTHWISE_CONV_2D,
                                  TFL_OP_ADD, TFL_OP_MAX_POOL_2D, TFL_OP_PAD,
                                  TFL_OP_DEQUANTIZE, TFL_OP_RELU, TFL_OP_RESHAPE,
                                  TFL_OP_CONCATENATION};
    CHECK(ops_within(&m, allowed, 10));
    CHECK(count_op(&m, TFL_OP_RELU) == 17 && count_op(&m, TFL_OP_RESHAPE) == 4);
    CHECK(count_op(&m, TFL_OP_CONCATENATION) == 2);
    for (int i = 0; i < m.n_operators; i++) {
        const tfl_operator_t *op = &m.operators[i];
        if (op->opcode == TFL_OP_CONCATENATION)
            CHECK(op->opt.axis == 1 && op->n_inputs == 2);
        if (op->opcode == TFL_OP_RESHAPE)
            CHECK(op->opt.n_new_shape == 3);
    }
    CHECK(tfl_check_supported(&m, err, sizeof err) == TFL_OK);
    tfl_free(&m);
}

static uint64_t lcg = 0x9e3779b97f4a7c15ull;
static uint32_t rnd(void)
{
    lcg = lcg * 6364136223846793005ull + 1442695040888963407ull;
    return (uint32_t)(lcg >> 33);
}

static void damage_real(const char *file)
{
    char p[512];
    model_path(p, sizeof p, file);
    FILE *fp = fopen(p, "rb");
    CHECK(fp);
    fseek(fp, 0, SEEK_END);
    long n = ftell(fp);
    fseek(fp, 0, SEEK_SET);
    CHECK(n > 0);
    uint8_t *b = malloc((size_t)n);
    CHECK(b);
    CHECK(fread(b, 1, (size_t)n, fp) == (size_t)n);
    fclose(fp);
    int ok, good = 1;
    /* truncated at every length up to 16 KiB, then at scattered lengths and just short */
    for (size_t len = 0; len <= 16384 && good; len++)
        good = parse_copy(b, len, &ok) && !ok;
    for (int k = 0; k < 200 && good; k++)
        good = parse_copy(b, (size_t)(rnd() % (uint32_t)n), &ok) && !ok;
    for (size_t len = (size_t)n - 64; len < (size_t)n && good; len++)
        good = parse_copy(b, len, &ok);
    if (!good)
        printf("  %s: a truncated copy was accepted or inconsistent (%s)\n", file, err);
    /* flipped bytes, in place (the whole file is too big to copy each time) */
    for (int k = 0; k < 3000 && good; k++) {
        size_t at[3];
        uint8_t keep[3];
        int nflip = 1 + (int)(rnd() % 3);
        for (int j = 0; j < nflip; j++) {
            at[j] = rnd() % (uint32_t)n;
            keep[j] = b[at[j]];
            b[at[j]] ^= (uint8_t)(1 + rnd() % 255);
        }
        tfl_model_t m;
        if (tfl_parse(b, (size_t)n, &m, err, sizeof err) == TFL_OK) {
            good = consistent(&m, b, (size_t)n);
            tfl_check_supported(&m, err, sizeof err);
            tfl_free(&m);
        }
        for (int j = nflip - 1; j >= 0; j--)
            b[at[j]] = keep[j];
    }
    free(b);
    CHECK(good);
}

static void test_real_models_damaged(void)
{
    if (!have_models()) {
        printf("PASS test_real_models_damaged skipped: models absent (run scripts/fetch-face-models)\n");
        return;
    }
    damage_real("face_detection_short_range.tflite");
    if (check_case_failed)
        return;
    damage_real("face_landmark.tflite");
}

static void test_load_errors(void)
{
    tfl_model_t m;
    CHECK(tfl_load("/nonexistent/x.tflite", &m, err, sizeof err) == TFL_EIO);
    CHECK(strstr(err, "/nonexistent/x.tflite"));
    char tmp[] = "/tmp/test_tflite_XXXXXX";
    int fd = mkstemp(tmp);
    CHECK(fd >= 0);
    CHECK(write(fd, "not a model at all", 18) == 18);
    close(fd);
    int rc = tfl_load(tmp, &m, err, sizeof err);
    unlink(tmp);
    CHECK(rc == TFL_EFORMAT && strstr(err, tmp) && strstr(err, "TFL3"));
}

int main(void)
{
    RUN(test_hand_model);
    RUN(test_unsupported_named);
    RUN(test_bad_indices_rejected);
    RUN(test_hand_truncated_and_flipped);
    RUN(test_load_errors);
    if (have_models()) {
        RUN(test_face_landmark_model);
        RUN(test_face_detection_model);
        RUN(test_real_models_damaged);
    } else {
        test_face_landmark_model();
        test_face_detection_model();
        test_real_models_damaged();
    }
    CHECK_EXIT();
}

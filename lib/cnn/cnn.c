/* TFLite -> XNNPACK subgraph (cnn.h). Value ids are the TFLite tensor indices (the subgraph
 * reserves one external id per tensor), so no id map is needed. */
#include "cnn/cnn.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <xnnpack.h>

#include "util/err.h"

struct cnn_net {
    int n_tensors;
    char **names;            /* copies of the names of the model's inputs/outputs */
    cnn_shape_t *shapes;     /* per tensor */
    float **constf;          /* fp32 constant data per tensor (owned), NULL if not constant */
    float **buf;             /* owned activation buffers for inputs, external/host tensors */
    int n_in, n_out;
    int *in_t, *out_t;       /* tensor indices */
    int n_host;              /* operators run in C, in order */
    struct host_op {
        int opcode, axis, activation;
        int n_inputs;
        int *inputs;
        int output;
    } *host;
    xnn_subgraph_t subgraph;
    xnn_runtime_t runtime;
};

float cnn_half_to_float(unsigned short h)
{
    uint32_t sign = (uint32_t)(h >> 15) << 31, exp = (h >> 10) & 0x1f, man = h & 0x3ff, bits;
    if (exp == 0x1f) {
        bits = sign | 0x7f800000u | (man << 13);
    } else if (exp) {
        bits = sign | ((exp + 112) << 23) | (man << 13);
    } else if (!man) {
        bits = sign;
    } else { /* subnormal: renormalise */
        int e = -1;
        do {
            e++;
            man <<= 1;
        } while (!(man & 0x400));
        bits = sign | ((uint32_t)(112 - e) << 23) | ((man & 0x3ff) << 13);
    }
    float f;
    memcpy(&f, &bits, sizeof f);
    return f;
}

static int32_t rd_i32(const uint8_t *p)
{
    return (int32_t)((uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 |
                     (uint32_t)p[3] << 24);
}

static float rd_f32(const uint8_t *p)
{
    uint32_t b = (uint32_t)rd_i32(p);
    float f;
    memcpy(&f, &b, sizeof f);
    return f;
}

static const char *xnn_status_name(enum xnn_status s)
{
    switch (s) {
    case xnn_status_success: return "success";
    case xnn_status_uninitialized: return "uninitialized";
    case xnn_status_invalid_parameter: return "invalid parameter";
    case xnn_status_invalid_state: return "invalid state";
    case xnn_status_unsupported_parameter: return "unsupported parameter";
    case xnn_status_unsupported_hardware: return "unsupported hardware";
    case xnn_status_out_of_memory: return "out of memory";
    }
    return "?";
}

/* Clamp range of a fused activation; 0, or -1 for one that is not a clamp. */
static int act_range(int act, float *lo, float *hi)
{
    switch (act) {
    case TFL_ACT_NONE: *lo = -INFINITY; *hi = INFINITY; return 0;
    case TFL_ACT_RELU: *lo = 0; *hi = INFINITY; return 0;
    case TFL_ACT_RELU_N1_TO_1: *lo = -1; *hi = 1; return 0;
    case TFL_ACT_RELU6: *lo = 0; *hi = 6; return 0;
    }
    return -1;
}

int cnn_n_inputs(const cnn_net_t *net) { return net ? net->n_in : 0; }
int cnn_n_outputs(const cnn_net_t *net) { return net ? net->n_out : 0; }

cnn_shape_t cnn_input_shape(const cnn_net_t *net, int i)
{
    cnn_shape_t z = {"", 0, {0}, 0};
    return net && i >= 0 && i < net->n_in ? net->shapes[net->in_t[i]] : z;
}

cnn_shape_t cnn_output_shape(const cnn_net_t *net, int i)
{
    cnn_shape_t z = {"", 0, {0}, 0};
    return net && i >= 0 && i < net->n_out ? net->shapes[net->out_t[i]] : z;
}

float *cnn_input(cnn_net_t *net, int i)
{
    return net && i >= 0 && i < net->n_in ? net->buf[net->in_t[i]] : NULL;
}

const float *cnn_output(const cnn_net_t *net, int i)
{
    return net && i >= 0 && i < net->n_out ? net->buf[net->out_t[i]] : NULL;
}

void cnn_destroy(cnn_net_t *net)
{
    if (!net)
        return;
    if (net->runtime)
        xnn_delete_runtime(net->runtime);
    if (net->subgraph)
        xnn_delete_subgraph(net->subgraph);
    for (int t = 0; t < net->n_tensors; t++) {
        if (net->constf)
            free(net->constf[t]);
        if (net->buf)
            free(net->buf[t]);
        if (net->names)
            free(net->names[t]);
    }
    for (int k = 0; k < net->n_host; k++)
        free(net->host[k].inputs);
    free(net->host);
    free(net->constf);
    free(net->buf);
    free(net->names);
    free(net->shapes);
    free(net->in_t);
    free(net->out_t);
    free(net);
}

/* ---- building ----------------------------------------------------------------------------- */

typedef struct {
    const tfl_model_t *m;
    cnn_net_t *net;
    uint8_t *defined;   /* per tensor: XNNPACK value defined */
    uint8_t *ext_out;   /* per tensor: external output of the XNNPACK runtime */
    uint8_t *is_input;
    char *err;
    size_t errsz;
} build_t;

/* The fp32 constant behind tensor t (a FLOAT32 constant or a DEQUANTIZE output), converted
 * and owned by the net on first use; NULL when t is not constant. */
static const float *constant_of(build_t *b, int t)
{
    return b->net->constf[t];
}

static int load_constant(build_t *b, int t, const tfl_tensor_t *src)
{
    const tfl_tensor_t *dst = &b->m->tensors[t];
    int64_t n = tfl_tensor_elements(src);
    if (n < 0 || n != tfl_tensor_elements(dst))
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED, "constant tensor %d '%s': bad shape", t,
                        dst->name);
    size_t esz = src->type == TFL_FLOAT16 ? 2 : src->type == TFL_FLOAT32 ? 4 : 0;
    if (!esz || !src->data || src->data_len != (size_t)n * esz)
        return err_fail(
            b->err, b->errsz, CNN_EUNSUPPORTED,
            "constant tensor %d '%s': %s data of %zu bytes is not %lld fp16/fp32 values", t,
            dst->name, tfl_type_name(src->type), src->data_len, (long long)n);
    float *v = malloc((size_t)(n ? n : 1) * sizeof *v);
    if (!v)
        return err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory for constant %d", t);
    for (int64_t i = 0; i < n; i++)
        v[i] = esz == 2 ? cnn_half_to_float((unsigned short)(src->data[2 * i] |
                                                             src->data[2 * i + 1] << 8))
                        : rd_f32(src->data + 4 * i);
    free(b->net->constf[t]);
    b->net->constf[t] = v;
    return CNN_OK;
}

/* Define tensor t as an XNNPACK value (once). flat_c > 0 forces a 1-D shape of flat_c
 * elements (PRELU slopes). */
static int value(build_t *b, int t, size_t flat_c)
{
    if (b->defined[t])
        return CNN_OK;
    const cnn_shape_t *s = &b->net->shapes[t];
    size_t dims[TFL_MAX_DIMS];
    size_t nd = (size_t)s->n_dims;
    for (size_t i = 0; i < nd; i++)
        dims[i] = (size_t)s->dims[i];
    if (flat_c) {
        nd = 1;
        dims[0] = flat_c;
    }
    uint32_t flags = 0;
    if (b->is_input[t])
        flags |= XNN_VALUE_FLAG_EXTERNAL_INPUT;
    if (b->ext_out[t])
        flags |= XNN_VALUE_FLAG_EXTERNAL_OUTPUT;
    uint32_t id;
    enum xnn_status st = xnn_define_tensor_value(b->net->subgraph, xnn_datatype_fp32, nd, dims,
                                                 constant_of(b, t), (uint32_t)t, flags, &id);
    if (st != xnn_status_success)
        return err_fail(b->err, b->errsz, CNN_EXNN, "xnn_define_tensor_value(tensor %d '%s'): %s",
                        t, b->m->tensors[t].name, xnn_status_name(st));
    b->defined[t] = 1;
    return CNN_OK;
}

/* TFLite output size and explicit padding of one spatial axis; -1 when the model's output size
 * disagrees. */
static int axis_pad(int padding, int in, int k, int stride, int dil, int out_model,
                    uint32_t *lo, uint32_t *hi)
{
    int eff = (k - 1) * dil + 1, out;
    if (padding == TFL_PAD_SAME) {
        out = (in + stride - 1) / stride;
        int total = (out - 1) * stride + eff - in;
        if (total < 0)
            total = 0;
        *lo = (uint32_t)(total / 2);
        *hi = (uint32_t)(total - total / 2);
    } else {
        out = in >= eff ? (in - eff) / stride + 1 : 0;
        *lo = *hi = 0;
    }
    return out == out_model ? 0 : -1;
}

static int is_4d(const cnn_shape_t *s) { return s->n_dims == 4; }

/* The output shape checks below exist because XNNPACK (2022) takes the extent of a node's work
 * from its inputs' shapes alone and writes that many elements into the output, whatever shape
 * the output value was defined with: an output smaller than its inputs imply is a heap overflow
 * in code ASan does not see (a CONV_2D of a batch-48 input into a batch-1 output wrote 576
 * floats into a 12-float buffer). Every node's output must be exactly what its inputs make. */
static int same_shape(const cnn_shape_t *a, const cnn_shape_t *b)
{
    if (a->n_dims != b->n_dims)
        return 0;
    for (int d = 0; d < a->n_dims; d++)
        if (a->dims[d] != b->dims[d])
            return 0;
    return 1;
}

/* Whether out is the NumPy broadcast of a and b (dimensions aligned at the right; each pair
 * equal or one of them 1), as ADD computes it. */
static int is_broadcast(const cnn_shape_t *a, const cnn_shape_t *b, const cnn_shape_t *out)
{
    int n = a->n_dims > b->n_dims ? a->n_dims : b->n_dims;
    if (out->n_dims != n)
        return 0;
    for (int k = 1; k <= n; k++) {
        int da = k <= a->n_dims ? a->dims[a->n_dims - k] : 1;
        int db = k <= b->n_dims ? b->dims[b->n_dims - k] : 1;
        if (da != db && da != 1 && db != 1)
            return 0;
        if (out->dims[n - k] != (da == 1 ? db : da))
            return 0;
    }
    return 1;
}

/* One operator being defined as XNNPACK nodes: what every define_* below reads, and the
 * XNNPACK call it made with that call's status (checked once, in define_op). */
typedef struct {
    build_t *b;
    int oi;
    const tfl_operator_t *op;
    const char *name;        /* the operator's TFLite name, for messages */
    int in0, o;              /* first input (-1: none) and output tensor */
    const cnn_shape_t *si, *so;
    float lo, hi;            /* the fused activation's clamp range */
    const char *call;        /* the XNNPACK function called ... */
    enum xnn_status st;      /* ... and what it returned */
} op_def_t;

static int define_conv(op_def_t *d)
{
    build_t *b = d->b;
    const tfl_operator_t *op = d->op;
    const cnn_shape_t *si = d->si, *so = d->so;
    int oi = d->oi, in0 = d->in0, o = d->o, rc;
    const char *name = d->name;
    int dw = op->opcode == TFL_OP_DEPTHWISE_CONV_2D;
    int f = op->inputs[1], bias = op->n_inputs > 2 ? op->inputs[2] : -1;
    const cnn_shape_t *sf = &b->net->shapes[f];
    if (!is_4d(si) || !is_4d(sf) || !is_4d(so) || !constant_of(b, f))
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: needs 4-D input/output and a constant 4-D filter", oi,
                        name);
    int kh = sf->dims[1], kw = sf->dims[2], cin = si->dims[3], cout = so->dims[3];
    /* cin < 1 before cout % cin: a 0-channel input divided by zero (SIGFPE) */
    if (dw ? (cin < 1 || sf->dims[0] != 1 || sf->dims[3] != cout || cout % cin)
           : (sf->dims[0] != cout || sf->dims[3] != cin))
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: filter %dx%dx%dx%d does not fit %d -> %d channels", oi,
                        name, sf->dims[0], kh, kw, sf->dims[3], cin, cout);
    if (so->dims[0] != si->dims[0])
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: output batch %d is not the input's %d", oi, name,
                        so->dims[0], si->dims[0]);
    uint32_t pt, pb, pl, pr;
    if (axis_pad(op->opt.padding, si->dims[1], kh, op->opt.stride_h, op->opt.dilation_h,
                 so->dims[1], &pt, &pb) ||
        axis_pad(op->opt.padding, si->dims[2], kw, op->opt.stride_w, op->opt.dilation_w,
                 so->dims[2], &pl, &pr))
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: output %dx%d does not follow from input %dx%d", oi,
                        name, so->dims[1], so->dims[2], si->dims[1], si->dims[2]);
    if (bias < 0 || !constant_of(b, bias) || b->net->shapes[bias].count != (size_t)cout)
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: bias must be %d constant values", oi, name, cout);
    if ((rc = value(b, in0, 0)) || (rc = value(b, f, 0)) || (rc = value(b, bias, 0)) ||
        (rc = value(b, o, 0)))
        return rc;
    xnn_subgraph_t sg = b->net->subgraph;
    if (dw) {
        d->call = "xnn_define_depthwise_convolution_2d";
        d->st = xnn_define_depthwise_convolution_2d(
            sg, pt, pr, pb, pl, (uint32_t)kh, (uint32_t)kw, (uint32_t)op->opt.stride_h,
            (uint32_t)op->opt.stride_w, (uint32_t)op->opt.dilation_h,
            (uint32_t)op->opt.dilation_w, (uint32_t)(cout / cin), (size_t)cin, d->lo, d->hi,
            (uint32_t)in0, (uint32_t)f, (uint32_t)bias, (uint32_t)o, 0);
    } else {
        d->call = "xnn_define_convolution_2d";
        d->st = xnn_define_convolution_2d(
            sg, pt, pr, pb, pl, (uint32_t)kh, (uint32_t)kw, (uint32_t)op->opt.stride_h,
            (uint32_t)op->opt.stride_w, (uint32_t)op->opt.dilation_h,
            (uint32_t)op->opt.dilation_w, 1, (size_t)cin, (size_t)cout, d->lo, d->hi,
            (uint32_t)in0, (uint32_t)f, (uint32_t)bias, (uint32_t)o, 0);
    }
    return CNN_OK;
}

static int define_max_pool(op_def_t *d)
{
    build_t *b = d->b;
    const tfl_operator_t *op = d->op;
    const cnn_shape_t *si = d->si, *so = d->so;
    int rc;
    uint32_t pt, pb, pl, pr;
    if (!is_4d(si) || !is_4d(so) || so->dims[0] != si->dims[0] || so->dims[3] != si->dims[3] ||
        axis_pad(op->opt.padding, si->dims[1], op->opt.filter_h, op->opt.stride_h, 1,
                 so->dims[1], &pt, &pb) ||
        axis_pad(op->opt.padding, si->dims[2], op->opt.filter_w, op->opt.stride_w, 1,
                 so->dims[2], &pl, &pr))
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: output shape does not follow from the input", d->oi,
                        d->name);
    if ((rc = value(b, d->in0, 0)) || (rc = value(b, d->o, 0)))
        return rc;
    d->call = "xnn_define_max_pooling_2d";
    d->st = xnn_define_max_pooling_2d(b->net->subgraph, pt, pr, pb, pl,
                                      (uint32_t)op->opt.filter_h, (uint32_t)op->opt.filter_w,
                                      (uint32_t)op->opt.stride_h, (uint32_t)op->opt.stride_w, 1,
                                      1, d->lo, d->hi, (uint32_t)d->in0, (uint32_t)d->o, 0);
    return CNN_OK;
}

static int define_prelu(op_def_t *d)
{
    build_t *b = d->b;
    const cnn_shape_t *si = d->si;
    int sl = d->op->inputs[1], rc;
    if (!is_4d(si) || !constant_of(b, sl) || b->net->shapes[sl].count != (size_t)si->dims[3] ||
        !same_shape(si, d->so))
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: needs a 4-D input, %d constant per-channel slopes and "
                        "an output of the input's shape", d->oi, d->name,
                        si->n_dims == 4 ? si->dims[3] : 0);
    if ((rc = value(b, d->in0, 0)) || (rc = value(b, sl, (size_t)si->dims[3])) ||
        (rc = value(b, d->o, 0)))
        return rc;
    d->call = "xnn_define_prelu";
    d->st = xnn_define_prelu(b->net->subgraph, (uint32_t)d->in0, (uint32_t)sl, (uint32_t)d->o, 0);
    return CNN_OK;
}

static int define_pad(op_def_t *d)
{
    build_t *b = d->b;
    const cnn_shape_t *si = d->si, *so = d->so;
    const tfl_tensor_t *pt = &b->m->tensors[d->op->inputs[1]];
    size_t pre[TFL_MAX_DIMS], post[TFL_MAX_DIMS];
    int rc;
    if (pt->type != TFL_INT32 || !pt->data || pt->n_dims != 2 || pt->dims[0] != si->n_dims ||
        pt->dims[1] != 2 || pt->data_len != (size_t)si->n_dims * 8)
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: paddings must be a constant INT32 [%d,2] tensor", d->oi,
                        d->name, si->n_dims);
    if (so->n_dims != si->n_dims)
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: output of rank %d from an input of rank %d", d->oi,
                        d->name, so->n_dims, si->n_dims);
    for (int k = 0; k < si->n_dims; k++) {
        int32_t a = rd_i32(pt->data + 8 * k), z = rd_i32(pt->data + 8 * k + 4);
        if (a < 0 || z < 0 || si->dims[k] + a + z != so->dims[k])
            return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                            "operator %d %s: paddings %d,%d of axis %d do not give the output",
                            d->oi, d->name, a, z, k);
        pre[k] = (size_t)a;
        post[k] = (size_t)z;
    }
    if ((rc = value(b, d->in0, 0)) || (rc = value(b, d->o, 0)))
        return rc;
    d->call = "xnn_define_static_constant_pad";
    d->st = xnn_define_static_constant_pad(b->net->subgraph, pre, post, 0.0f, (uint32_t)d->in0,
                                           (uint32_t)d->o, 0);
    return CNN_OK;
}

static int define_reshape(op_def_t *d)
{
    build_t *b = d->b;
    const cnn_shape_t *si = d->si, *so = d->so;
    size_t dims[TFL_MAX_DIMS];
    int rc;
    if (si->count != so->count)
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: %zu elements cannot become %zu", d->oi, d->name,
                        si->count, so->count);
    for (int k = 0; k < so->n_dims; k++)
        dims[k] = (size_t)so->dims[k];
    if ((rc = value(b, d->in0, 0)) || (rc = value(b, d->o, 0)))
        return rc;
    d->call = "xnn_define_static_reshape";
    d->st = xnn_define_static_reshape(b->net->subgraph, (size_t)so->n_dims, dims,
                                      (uint32_t)d->in0, (uint32_t)d->o, 0);
    return CNN_OK;
}

/* ADD and RELU: their operands as values, then the node. */
static int define_elementwise(op_def_t *d)
{
    build_t *b = d->b;
    int rc;
    if (d->op->opcode == TFL_OP_ADD) {
        int in1 = d->op->inputs[1];
        if (in1 < 0 || !is_broadcast(d->si, &b->net->shapes[in1], d->so))
            return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                            "operator %d %s: output is not the broadcast of the inputs' shapes",
                            d->oi, d->name);
        if ((rc = value(b, d->in0, 0)) || (rc = value(b, in1, 0)) || (rc = value(b, d->o, 0)))
            return rc;
        d->call = "xnn_define_add2";
        d->st = xnn_define_add2(b->net->subgraph, d->lo, d->hi, (uint32_t)d->in0, (uint32_t)in1,
                                (uint32_t)d->o, 0);
        return CNN_OK;
    }
    if (!same_shape(d->si, d->so))
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: output shape is not the input's", d->oi, d->name);
    if ((rc = value(b, d->in0, 0)) || (rc = value(b, d->o, 0)))
        return rc;
    d->call = "xnn_define_clamp";
    d->st = xnn_define_clamp(b->net->subgraph, 0.0f, INFINITY, (uint32_t)d->in0, (uint32_t)d->o, 0);
    return CNN_OK;
}

/* Operator oi as XNNPACK nodes: its fused activation and inputs checked, then the node of its
 * kind; CNN_EUNSUPPORTED for what XNNPACK cannot run here, CNN_EXNN when XNNPACK refuses. */
static int define_op(build_t *b, int oi)
{
    const tfl_operator_t *op = &b->m->operators[oi];
    cnn_net_t *net = b->net;
    op_def_t d = {b, oi, op, tfl_op_name(op->opcode), op->n_inputs > 0 ? op->inputs[0] : -1,
                  op->outputs[0], NULL, NULL, 0, 0, "", xnn_status_success};
    d.si = d.in0 >= 0 ? &net->shapes[d.in0] : NULL;
    d.so = &net->shapes[d.o];

    if (act_range(op->opt.activation, &d.lo, &d.hi))
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED, "operator %d %s: fused activation %s",
                        oi, d.name, tfl_activation_name(op->opt.activation));
    for (int k = 0; k < op->n_inputs; k++)
        if (op->inputs[k] >= 0 && net->buf[op->inputs[k]] && !b->is_input[op->inputs[k]] &&
            !b->ext_out[op->inputs[k]])
            return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                            "operator %d %s: its input %d comes from an operator run outside "
                            "XNNPACK (CONCATENATION inside the network)", oi, d.name,
                            op->inputs[k]);
    if (net->constf[d.o])
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: its output %d is a constant tensor", oi, d.name, d.o);
    int rc;
    switch (op->opcode) {
    case TFL_OP_CONV_2D:
    case TFL_OP_DEPTHWISE_CONV_2D: rc = define_conv(&d); break;
    case TFL_OP_MAX_POOL_2D: rc = define_max_pool(&d); break;
    case TFL_OP_ADD:
    case TFL_OP_RELU: rc = define_elementwise(&d); break;
    case TFL_OP_PRELU: rc = define_prelu(&d); break;
    case TFL_OP_PAD: rc = define_pad(&d); break;
    case TFL_OP_RESHAPE: rc = define_reshape(&d); break;
    default:
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d: %s (%d) cannot run under XNNPACK here", oi, d.name,
                        op->opcode);
    }
    if (rc)
        return rc;
    if (d.st != xnn_status_success)
        return err_fail(b->err, b->errsz, CNN_EXNN, "operator %d %s: %s: %s", oi, d.name, d.call,
                        xnn_status_name(d.st));
    return CNN_OK;
}

static int alloc_buf(build_t *b, int t)
{
    if (b->net->buf[t])
        return CNN_OK;
    size_t n = b->net->shapes[t].count;
    /* XNNPACK may read a few bytes past the end of an external tensor (XNN_EXTRA_BYTES). */
    b->net->buf[t] = calloc(n + 16, sizeof(float));
    return b->net->buf[t] ? CNN_OK : err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory");
}

/* Sizes first (issue 12): every tensor's element count, saturating, and their sum against the
 * budget before any buffer or constant is allocated. */
static int size_tensors(build_t *b)
{
    const tfl_model_t *m = b->m;
    uint64_t total = 0;
    for (int t = 0; t < m->n_tensors; t++) {
        const tfl_tensor_t *tt = &m->tensors[t];
        cnn_shape_t *s = &b->net->shapes[t];
        s->name = tt->name;
        s->n_dims = tt->n_dims;
        uint64_t count = 1;
        for (int d = 0; d < tt->n_dims; d++) {
            s->dims[d] = tt->dims[d] > 0 ? tt->dims[d] : 0;
            count = count > CNN_MAX_ELEMENTS ? count : count * (uint64_t)s->dims[d];
        }
        total += count > CNN_MAX_ELEMENTS ? (uint64_t)CNN_MAX_ELEMENTS + 1 : count;
        if (total > CNN_MAX_ELEMENTS)
            return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                            "tensors up to %d '%s' hold more than %u M values (the %u MiB "
                            "budget of a net)", t, tt->name, CNN_MAX_ELEMENTS >> 20,
                            (CNN_MAX_ELEMENTS >> 20) * 4);
        s->count = (size_t)count;
    }
    return CNN_OK;
}

/* The FLOAT32 constants converted, and the model's inputs and outputs checked and marked. */
static int load_constants_and_io(build_t *b)
{
    const tfl_model_t *m = b->m;
    int rc;
    for (int t = 0; t < m->n_tensors; t++) {
        const tfl_tensor_t *tt = &m->tensors[t];
        if (tt->data && tt->type == TFL_FLOAT32 && (rc = load_constant(b, t, tt)))
            return rc;
    }
    for (int i = 0; i < m->n_inputs + m->n_outputs; i++) {
        int t = i < m->n_inputs ? m->inputs[i] : m->outputs[i - m->n_inputs];
        const tfl_tensor_t *tt = &m->tensors[t];
        if (tt->type != TFL_FLOAT32 || tt->n_dims < 1 || !b->net->shapes[t].count || tt->data)
            return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                            "model %s '%s' must be a FLOAT32 tensor of known shape",
                            i < m->n_inputs ? "input" : "output", tt->name);
        if (i < m->n_inputs)
            b->is_input[t] = 1;
    }
    return CNN_OK;
}

/* Which operators run in C: CONCATENATION, and RESHAPEs feeding only those or nothing
 * (walking backwards, every consumer of an operator's output is already classified).
 * host[oi] set for those; host has n_operators + 1 bytes. */
static void mark_host_ops(const tfl_model_t *m, uint8_t *host)
{
    int no = m->n_operators;
    for (int oi = no - 1; oi >= 0; oi--) {
        const tfl_operator_t *op = &m->operators[oi];
        if (op->opcode == TFL_OP_CONCATENATION) {
            host[oi] = 1;
        } else if (op->opcode == TFL_OP_RESHAPE) {
            int all_host = 1;
            for (int c = oi + 1; c < no && all_host; c++)
                for (int k = 0; k < m->operators[c].n_inputs; k++)
                    if (m->operators[c].inputs[k] == op->outputs[0] && !host[c])
                        all_host = 0;
            host[oi] = (uint8_t)all_host;
        }
    }
}

/* A host CONCATENATION's inputs against its output along its axis (h->axis made >= 0), or a
 * host RESHAPE's element counts. */
static int check_host_op(build_t *b, int oi, struct host_op *h)
{
    const cnn_net_t *net = b->net;
    if (h->opcode != TFL_OP_CONCATENATION) {
        if (net->shapes[h->inputs[0]].count != net->shapes[h->output].count)
            return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                            "operator %d RESHAPE: sizes differ", oi);
        return CNN_OK;
    }
    const cnn_shape_t *so = &net->shapes[h->output];
    int ax = h->axis < 0 ? h->axis + so->n_dims : h->axis, rc = CNN_OK;
    size_t sum = 0;
    for (int k = 0; k < h->n_inputs; k++) {
        const cnn_shape_t *s = &net->shapes[h->inputs[k]];
        int ok = s->n_dims == so->n_dims && ax >= 0 && ax < so->n_dims;
        for (int d = 0; ok && d < so->n_dims; d++)
            ok = d == ax || s->dims[d] == so->dims[d];
        if (!ok) {
            rc = err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                          "operator %d CONCATENATION: input %d does not fit axis %d", oi,
                          h->inputs[k], h->axis);
            break;
        }
        sum += (size_t)s->dims[ax];
    }
    if (!rc && sum != (size_t)so->dims[ax])
        rc = err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                      "operator %d CONCATENATION: inputs do not add up", oi);
    h->axis = ax;
    return rc;
}

/* Host operator oi into the net's list: its inputs (buffers; those it does not make itself
 * come out of XNNPACK, per host_made), checked, and its output's buffer. */
static int plan_host_op(build_t *b, int oi, uint8_t *host_made)
{
    const tfl_operator_t *op = &b->m->operators[oi];
    cnn_net_t *net = b->net;
    int rc = CNN_OK;
    struct host_op *h = &net->host[net->n_host++];
    h->opcode = op->opcode;
    h->axis = op->opt.axis;
    h->activation = op->opcode == TFL_OP_CONCATENATION ? op->opt.activation : TFL_ACT_NONE;
    h->output = op->outputs[0];
    h->n_inputs = op->opcode == TFL_OP_RESHAPE ? 1 : op->n_inputs;
    h->inputs = calloc((size_t)h->n_inputs + 1, sizeof *h->inputs);
    if (!h->inputs)
        return err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory");
    float lo, hi;
    if (act_range(h->activation, &lo, &hi))
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED, "operator %d %s: fused activation %s",
                        oi, tfl_op_name(op->opcode), tfl_activation_name(h->activation));
    for (int k = 0; k < h->n_inputs; k++) {
        int t = op->inputs[k];
        h->inputs[k] = t;
        if (t < 0)
            return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED, "operator %d: missing input", oi);
        if (!host_made[t] && !net->constf[t] && !b->is_input[t])
            b->ext_out[t] = 1;
        if (!net->constf[t] && (rc = alloc_buf(b, t)))
            return rc;
    }
    if ((rc = check_host_op(b, oi, h)))
        return rc;
    host_made[h->output] = 1;
    return alloc_buf(b, h->output);
}

/* The host operators' list (net->host), in order. */
static int plan_host_ops(build_t *b, const uint8_t *host)
{
    int no = b->m->n_operators, nh = 0, rc;
    for (int oi = 0; oi < no; oi++)
        nh += host[oi];
    b->net->host = calloc((size_t)nh + 1, sizeof *b->net->host);
    if (!b->net->host)
        return err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory");
    uint8_t *host_made = calloc((size_t)b->m->n_tensors, 1);
    rc = host_made ? CNN_OK : err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory");
    for (int oi = 0; oi < no && !rc; oi++)
        if (host[oi])
            rc = plan_host_op(b, oi, host_made);
    free(host_made);
    return rc;
}

/* How many of operator op's inputs its XNNPACK node reads (PAD's paddings and RESHAPE's shape
 * are read here, not by XNNPACK). */
static int xnn_inputs_of(const tfl_operator_t *op)
{
    return op->opcode == TFL_OP_PAD || op->opcode == TFL_OP_RESHAPE ? 1 : op->n_inputs;
}

/* XNNPACK (2022) drops a value that no node reads and that is not an external output, but
 * keeps the node that writes it, which then asserts on its NULL output (abort) when the
 * runtime is set up: a model with no outputs, or an operator whose result nothing uses. Such a
 * result is made an external output with a buffer of its own (counted in the budget like every
 * tensor), so the node writes somewhere and the net builds. */
static int keep_dead_ends(build_t *b, const uint8_t *host)
{
    const tfl_model_t *m = b->m;
    uint8_t *read = calloc((size_t)m->n_tensors, 1);
    if (!read)
        return err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory");
    for (int oi = 0; oi < m->n_operators; oi++) {
        const tfl_operator_t *op = &m->operators[oi];
        if (host[oi] || op->opcode == TFL_OP_DEQUANTIZE)
            continue;
        for (int k = 0; k < xnn_inputs_of(op); k++)
            if (op->inputs[k] >= 0)
                read[op->inputs[k]] = 1;
    }
    int rc = CNN_OK;
    for (int oi = 0; oi < m->n_operators && !rc; oi++) {
        const tfl_operator_t *op = &m->operators[oi];
        int o = op->outputs[0];
        if (host[oi] || op->opcode == TFL_OP_DEQUANTIZE || read[o] || b->ext_out[o] ||
            b->is_input[o])
            continue;
        b->ext_out[o] = 1;
        rc = alloc_buf(b, o);
    }
    free(read);
    return rc;
}

/* The model's inputs' and outputs' buffers, DEQUANTIZE outputs as fp32 constants, and every
 * other non-host operator as XNNPACK nodes. */
static int define_nodes(build_t *b, const uint8_t *host)
{
    const tfl_model_t *m = b->m;
    int rc = CNN_OK;
    for (int i = 0; i < m->n_inputs + m->n_outputs && !rc; i++) {
        int t = i < m->n_inputs ? m->inputs[i] : m->outputs[i - m->n_inputs];
        if (i >= m->n_inputs && !b->net->buf[t])
            b->ext_out[t] = 1;
        rc = alloc_buf(b, t);
    }
    if (!rc)
        rc = keep_dead_ends(b, host);
    for (int oi = 0; oi < m->n_operators && !rc; oi++) {
        const tfl_operator_t *op = &m->operators[oi];
        if (host[oi])
            continue;
        if (op->opcode == TFL_OP_DEQUANTIZE) {
            const tfl_tensor_t *src = &m->tensors[op->inputs[0]];
            if (!src->data)
                rc = err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                              "operator %d DEQUANTIZE: only of constant weights", oi);
            else
                rc = load_constant(b, op->outputs[0], src);
            continue;
        }
        rc = define_op(b, oi);
    }
    return rc;
}

/* The XNNPACK runtime of the defined subgraph, with the external tensors bound to the net's
 * buffers. */
static int start_runtime(build_t *b)
{
    cnn_net_t *net = b->net;
    int nt = b->m->n_tensors;
    enum xnn_status st = xnn_create_runtime_v2(net->subgraph, NULL, 0, &net->runtime);
    if (st != xnn_status_success)
        return err_fail(b->err, b->errsz, CNN_EXNN, "xnn_create_runtime_v2: %s",
                        xnn_status_name(st));
    struct xnn_external_value *ev = calloc((size_t)nt + 1, sizeof *ev);
    if (!ev)
        return err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory");
    size_t nev = 0;
    for (int t = 0; t < nt; t++)
        if ((b->is_input[t] && b->defined[t]) || b->ext_out[t]) {
            if (!b->defined[t]) {
                free(ev);
                return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                                "tensor %d '%s' is needed but no operator makes it", t,
                                b->m->tensors[t].name);
            }
            ev[nev].id = (uint32_t)t;
            ev[nev].data = net->buf[t];
            nev++;
        }
    st = xnn_setup_runtime(net->runtime, nev, ev);
    free(ev);
    if (st != xnn_status_success)
        return err_fail(b->err, b->errsz, CNN_EXNN, "xnn_setup_runtime: %s", xnn_status_name(st));
    return CNN_OK;
}

/* The net from the model, stage by stage: sizes, constants and I/O, the operators run in C,
 * the XNNPACK nodes, the runtime. */
static int build(build_t *b)
{
    int rc;
    if ((rc = size_tensors(b)) || (rc = load_constants_and_io(b)))
        return rc;
    uint8_t *host = calloc((size_t)b->m->n_operators + 1, 1);
    if (!host)
        return err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory");
    mark_host_ops(b->m, host);
    rc = plan_host_ops(b, host);
    if (!rc)
        rc = define_nodes(b, host);
    free(host);
    return rc ? rc : start_runtime(b);
}

int cnn_create(const tfl_model_t *m, cnn_net_t **out, char *err, size_t errsz)
{
    if (!out)
        return err_fail(err, errsz, CNN_EARG, "cnn_create: no output handle");
    *out = NULL;
    if (!m || m->n_tensors <= 0)
        return err_fail(err, errsz, CNN_EARG, "cnn_create: empty model");
    char why[256];
    if (tfl_check_supported(m, why, sizeof why) != TFL_OK)
        return err_fail(err, errsz, CNN_EUNSUPPORTED, "%s", why);
    enum xnn_status st = xnn_initialize(NULL);
    if (st != xnn_status_success)
        return err_fail(err, errsz, CNN_EXNN, "xnn_initialize: %s", xnn_status_name(st));

    cnn_net_t *net = calloc(1, sizeof *net);
    build_t b = {m, net, NULL, NULL, NULL, err, errsz};
    int nt = m->n_tensors, rc = CNN_ENOMEM;
    if (!net)
        return err_fail(err, errsz, CNN_ENOMEM, "out of memory");
    net->n_tensors = nt;
    net->shapes = calloc((size_t)nt, sizeof *net->shapes);
    net->constf = calloc((size_t)nt, sizeof *net->constf);
    net->buf = calloc((size_t)nt, sizeof *net->buf);
    net->names = calloc((size_t)nt, sizeof *net->names);
    net->in_t = calloc((size_t)m->n_inputs + 1, sizeof *net->in_t);
    net->out_t = calloc((size_t)m->n_outputs + 1, sizeof *net->out_t);
    b.defined = calloc((size_t)nt, 1);
    b.ext_out = calloc((size_t)nt, 1);
    b.is_input = calloc((size_t)nt, 1);
    if (!net->shapes || !net->constf || !net->buf || !net->names || !net->in_t || !net->out_t ||
        !b.defined || !b.ext_out || !b.is_input) {
        err_fail(err, errsz, CNN_ENOMEM, "out of memory");
        goto done;
    }
    st = xnn_create_subgraph((uint32_t)nt, 0, &net->subgraph);
    if (st != xnn_status_success) {
        rc = err_fail(err, errsz, CNN_EXNN, "xnn_create_subgraph: %s", xnn_status_name(st));
        goto done;
    }
    rc = build(&b);
    if (rc)
        goto done;
    /* Names are the only pointers into the model that outlive cnn_create. */
    for (int t = 0; t < nt; t++) {
        net->names[t] = strdup(net->shapes[t].name ? net->shapes[t].name : "");
        if (!net->names[t]) {
            rc = err_fail(err, errsz, CNN_ENOMEM, "out of memory");
            goto done;
        }
        net->shapes[t].name = net->names[t];
    }
    net->n_in = m->n_inputs;
    net->n_out = m->n_outputs;
    for (int i = 0; i < m->n_inputs; i++)
        net->in_t[i] = m->inputs[i];
    for (int i = 0; i < m->n_outputs; i++)
        net->out_t[i] = m->outputs[i];
done:
    free(b.defined);
    free(b.ext_out);
    free(b.is_input);
    if (rc) {
        cnn_destroy(net);
        return rc;
    }
    *out = net;
    return CNN_OK;
}

/* ---- running ------------------------------------------------------------------------------ */

static const float *tensor_data(const cnn_net_t *net, int t)
{
    return net->buf[t] ? net->buf[t] : net->constf[t];
}

int cnn_run(cnn_net_t *net, char *err, size_t errsz)
{
    if (!net)
        return err_fail(err, errsz, CNN_EARG, "cnn_run: no net");
    enum xnn_status st = xnn_invoke_runtime(net->runtime);
    if (st != xnn_status_success)
        return err_fail(err, errsz, CNN_EXNN, "xnn_invoke_runtime: %s", xnn_status_name(st));
    for (int k = 0; k < net->n_host; k++) {
        const struct host_op *h = &net->host[k];
        float *dst = net->buf[h->output];
        const cnn_shape_t *so = &net->shapes[h->output];
        if (h->opcode == TFL_OP_RESHAPE) {
            memcpy(dst, tensor_data(net, h->inputs[0]), so->count * sizeof *dst);
            continue;
        }
        size_t outer = 1, inner = 1;
        for (int d = 0; d < h->axis; d++)
            outer *= (size_t)so->dims[d];
        for (int d = h->axis + 1; d < so->n_dims; d++)
            inner *= (size_t)so->dims[d];
        float *p = dst;
        for (size_t i = 0; i < outer; i++)
            for (int j = 0; j < h->n_inputs; j++) {
                size_t len = (size_t)net->shapes[h->inputs[j]].dims[h->axis] * inner;
                memcpy(p, tensor_data(net, h->inputs[j]) + i * len, len * sizeof *p);
                p += len;
            }
        float lo = -INFINITY, hi = INFINITY;
        act_range(h->activation, &lo, &hi);
        if (h->activation != TFL_ACT_NONE)
            for (size_t i = 0; i < so->count; i++)
                dst[i] = dst[i] < lo ? lo : dst[i] > hi ? hi : dst[i];
    }
    return CNN_OK;
}

/* TFLite -> XNNPACK subgraphs and host operators (cnn.h). Value ids are the TFLite tensor
 * indices (each subgraph reserves one external id per tensor), so no id map is needed. */
#include "cnn/cnn.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <xnnpack.h>

#include "cnn/cnn_ops.h"
#include "util/err.h"

/* What a host operator computes. */
enum { H_CONCAT, H_RESHAPE, H_MUL, H_SLICE, H_L2T, H_TTB, H_TL };

struct cnn_net {
    int n_tensors;
    char **names;            /* copies of the names of the model's inputs/outputs */
    cnn_shape_t *shapes;     /* per tensor */
    float **constf;          /* fp32 constant data per tensor (owned), NULL if not constant */
    float **buf;             /* owned activation buffers for inputs, external/host tensors */
    int n_in, n_out;
    int *in_t, *out_t;       /* tensor indices */
    int n_host;              /* operators run in C, in model order */
    struct host_op {
        int kind, opcode, axis, activation;
        int after;           /* runs after XNNPACK segment `after` (-1: before the first) */
        int n_inputs;
        int *inputs;
        int output;
        cnn_l2t_t *l2t;      /* H_L2T's options (owned) */
        /* H_SLICE: first element and step of each output axis in the input; H_MUL: each
         * operand's element step along each output axis (0 where it is broadcast) */
        int n_dims;
        int64_t start[TFL_MAX_DIMS], step[TFL_MAX_DIMS], step_b[TFL_MAX_DIMS];
    } *host;
    int n_seg;               /* XNNPACK segments, run in order with host operators between */
    xnn_subgraph_t *subgraph;
    xnn_runtime_t *runtime;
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
    for (int k = 0; k < net->n_seg; k++) {
        if (net->runtime && net->runtime[k])
            xnn_delete_runtime(net->runtime[k]);
        if (net->subgraph && net->subgraph[k])
            xnn_delete_subgraph(net->subgraph[k]);
    }
    free(net->runtime);
    free(net->subgraph);
    for (int t = 0; t < net->n_tensors; t++) {
        if (net->constf)
            free(net->constf[t]);
        if (net->buf)
            free(net->buf[t]);
        if (net->names)
            free(net->names[t]);
    }
    for (int k = 0; k < net->n_host && net->host; k++) {
        free(net->host[k].inputs);
        free(net->host[k].l2t);
    }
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
    uint8_t *defined;   /* per tensor: XNNPACK value defined in the current segment */
    uint8_t *ext_out;   /* per tensor: external output of the runtime of the segment making it */
    uint8_t *is_input;
    char *err;
    size_t errsz;
    uint8_t *host;      /* per operator: run in C */
    int *seg;           /* per operator: the XNNPACK segment of a non-host operator */
    int *made_seg;      /* per tensor: the segment whose XNNPACK node makes it, or -1 */
    uint8_t *host_made; /* per tensor: made by a host operator */
    int cur;            /* the segment being defined, and its subgraph */
    xnn_subgraph_t sg;
    const uint8_t *want; /* per model output: computed (NULL: all) */
    uint8_t *dead;      /* per operator: no wanted output needs it (not run) */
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
    /* a model input, or a tensor made before this segment: host-made or by an earlier one */
    if (b->is_input[t] || b->host_made[t] || (b->made_seg[t] >= 0 && b->made_seg[t] < b->cur))
        flags |= XNN_VALUE_FLAG_EXTERNAL_INPUT;
    if (b->ext_out[t] && b->made_seg[t] == b->cur)
        flags |= XNN_VALUE_FLAG_EXTERNAL_OUTPUT;
    uint32_t id;
    enum xnn_status st = xnn_define_tensor_value(b->sg, xnn_datatype_fp32, nd, dims,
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
    xnn_subgraph_t sg = b->sg;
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
    d->st = xnn_define_max_pooling_2d(b->sg, pt, pr, pb, pl,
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
    d->st = xnn_define_prelu(b->sg, (uint32_t)d->in0, (uint32_t)sl, (uint32_t)d->o, 0);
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
    d->st = xnn_define_static_constant_pad(b->sg, pre, post, 0.0f, (uint32_t)d->in0,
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
    d->st = xnn_define_static_reshape(b->sg, (size_t)so->n_dims, dims,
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
        d->st = xnn_define_add2(b->sg, d->lo, d->hi, (uint32_t)d->in0, (uint32_t)in1,
                                (uint32_t)d->o, 0);
        return CNN_OK;
    }
    if (!same_shape(d->si, d->so))
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: output shape is not the input's", d->oi, d->name);
    if ((rc = value(b, d->in0, 0)) || (rc = value(b, d->o, 0)))
        return rc;
    d->call = "xnn_define_clamp";
    d->st = xnn_define_clamp(b->sg, 0.0f, INFINITY, (uint32_t)d->in0, (uint32_t)d->o, 0);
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

static int is_host_opcode(int opcode)
{
    return opcode == TFL_OP_CONCATENATION || opcode == TFL_OP_MUL ||
           opcode == TFL_OP_STRIDED_SLICE || opcode == TFL_OP_CUSTOM;
}

/* Every operator writes a tensor of its own: not a constant, not a model input, not one another
 * operator writes; and a host operator reads only constants, model inputs and what an earlier
 * operator wrote (the model's order is an execution order). An XNNPACK operator may read a
 * tensor nothing makes, as before segments: XNNPACK holds it as an internal value. */
static int check_dataflow(build_t *b)
{
    const tfl_model_t *m = b->m;
    uint8_t *made = calloc((size_t)m->n_tensors, 1);
    if (!made)
        return err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory");
    int rc = CNN_OK;
    for (int oi = 0; oi < m->n_operators && !rc; oi++) {
        const tfl_operator_t *op = &m->operators[oi];
        const char *name = tfl_op_name(op->opcode);
        for (int k = 0; k < op->n_inputs && !rc; k++) {
            int t = op->inputs[k];
            if (t >= 0 && !made[t] && !m->tensors[t].data && !b->is_input[t] &&
                is_host_opcode(op->opcode))
                rc = err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                              "operator %d %s: it reads tensor %d before any operator makes it",
                              oi, name, t);
        }
        int o = op->outputs[0];
        if (!rc && m->tensors[o].data)
            rc = err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                          "operator %d %s: its output %d is a constant tensor", oi, name, o);
        else if (!rc && (made[o] || b->is_input[o]))
            rc = err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                          "operator %d %s: its output %d is a model input or another operator's "
                          "output", oi, name, o);
        made[o] = 1;
    }
    free(made);
    return rc;
}

/* The operators no wanted output needs (b->dead): walking backwards from the wanted outputs,
 * an operator is needed when its output is, and then so are its inputs. All wanted: none dead. */
static int mark_dead(build_t *b)
{
    const tfl_model_t *m = b->m;
    b->dead = calloc((size_t)m->n_operators + 1, 1);
    uint8_t *need = calloc((size_t)m->n_tensors + 1, 1);
    if (!b->dead || !need) {
        free(need);
        return err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory");
    }
    if (b->want) {
        for (int i = 0; i < m->n_outputs; i++)
            if (b->want[i])
                need[m->outputs[i]] = 1;
        for (int oi = m->n_operators - 1; oi >= 0; oi--) {
            const tfl_operator_t *op = &m->operators[oi];
            if (!need[op->outputs[0]]) {
                b->dead[oi] = 1;
                continue;
            }
            for (int k = 0; k < op->n_inputs; k++)
                if (op->inputs[k] >= 0)
                    need[op->inputs[k]] = 1;
        }
    }
    free(need);
    return CNN_OK;
}

/* DEQUANTIZE outputs as fp32 constants, before anything is planned. */
static int load_dequantized(build_t *b)
{
    const tfl_model_t *m = b->m;
    int rc = CNN_OK;
    for (int oi = 0; oi < m->n_operators && !rc; oi++) {
        const tfl_operator_t *op = &m->operators[oi];
        if (op->opcode != TFL_OP_DEQUANTIZE || b->dead[oi])
            continue;
        const tfl_tensor_t *src = &m->tensors[op->inputs[0]];
        if (!src->data)
            rc = err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                          "operator %d DEQUANTIZE: only of constant weights", oi);
        else
            rc = load_constant(b, op->outputs[0], src);
    }
    return rc;
}

/* Which operators run in C: CONCATENATION, MUL, STRIDED_SLICE, the custom operators, and
 * RESHAPEs feeding only host operators or nothing (walking backwards, every consumer of an
 * operator's output is already classified). */
static void mark_host_ops(build_t *b)
{
    const tfl_model_t *m = b->m;
    int no = m->n_operators;
    for (int oi = no - 1; oi >= 0; oi--) {
        const tfl_operator_t *op = &m->operators[oi];
        if (b->dead[oi])
            continue;
        if (is_host_opcode(op->opcode)) {
            b->host[oi] = 1;
        } else if (op->opcode == TFL_OP_RESHAPE) {
            int all_host = 1;
            for (int c = oi + 1; c < no && all_host; c++)
                for (int k = 0; k < m->operators[c].n_inputs && !b->dead[c]; k++)
                    if (m->operators[c].inputs[k] == op->outputs[0] && !b->host[c])
                        all_host = 0;
            b->host[oi] = (uint8_t)all_host;
        }
    }
}

/* Segments: an XNNPACK operator runs in the first segment after everything it reads exists (a
 * host operator's result is there for the segment after the one the host operator follows); a
 * host operator runs after the last segment that makes one of its inputs. after[oi] for host
 * operators, b->seg for the others, b->made_seg/host_made per tensor, net->n_seg. */
static void assign_segments(build_t *b, int *after)
{
    const tfl_model_t *m = b->m;
    int *ready = after + m->n_operators; /* per tensor: made by the end of segment ready[t] */
    for (int t = 0; t < m->n_tensors; t++)
        ready[t] = -1, b->made_seg[t] = -1;
    int n_seg = 0;
    for (int oi = 0; oi < m->n_operators; oi++) {
        const tfl_operator_t *op = &m->operators[oi];
        int o = op->outputs[0];
        if (op->opcode == TFL_OP_DEQUANTIZE || b->dead[oi])
            continue;
        if (b->host[oi]) {
            int a = -1;
            for (int k = 0; k < op->n_inputs; k++)
                if (op->inputs[k] >= 0 && ready[op->inputs[k]] > a)
                    a = ready[op->inputs[k]];
            after[oi] = a;
            ready[o] = a;
            b->host_made[o] = 1;
        } else {
            int s = 0;
            for (int k = 0; k < op->n_inputs; k++) {
                int t = op->inputs[k];
                int first = t < 0 ? 0 : b->made_seg[t] >= 0 ? b->made_seg[t]
                                      : b->host_made[t] ? ready[t] + 1 : 0;
                s = first > s ? first : s;
            }
            b->seg[oi] = s;
            b->made_seg[o] = s;
            ready[o] = s;
            n_seg = s + 1 > n_seg ? s + 1 : n_seg;
        }
    }
    b->net->n_seg = n_seg;
}

/* A host CONCATENATION's inputs against its output along its axis (h->axis made >= 0). */
static int check_concat(build_t *b, int oi, struct host_op *h)
{
    const cnn_net_t *net = b->net;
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

/* Element steps of a tensor of shape s along each axis of the n-D broadcast output (0 where s
 * has extent 1 or lacks the axis). */
static void broadcast_steps(const cnn_shape_t *s, int n, int64_t *step)
{
    int64_t st = 1;
    for (int d = n - 1; d >= 0; d--) {
        int k = d - (n - s->n_dims);
        int ext = k >= 0 ? s->dims[k] : 1;
        step[d] = ext == 1 ? 0 : st;
        st *= ext;
    }
}

static int check_mul(build_t *b, int oi, struct host_op *h)
{
    const cnn_shape_t *sa = &b->net->shapes[h->inputs[0]], *sb = &b->net->shapes[h->inputs[1]];
    const cnn_shape_t *so = &b->net->shapes[h->output];
    if (!is_broadcast(sa, sb, so))
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d MUL: output is not the broadcast of the inputs' shapes", oi);
    h->n_dims = so->n_dims;
    broadcast_steps(sa, so->n_dims, h->step);
    broadcast_steps(sb, so->n_dims, h->step_b);
    return CNN_OK;
}

/* The INT32 constant vector of n values that operator oi's input k must be. */
static int int_vector(build_t *b, int oi, int k, int n, int32_t *v)
{
    int t = b->m->operators[oi].inputs[k];
    const tfl_tensor_t *tt = &b->m->tensors[t];
    if (tt->type != TFL_INT32 || !tt->data || tt->n_dims != 1 || tt->dims[0] != n ||
        tt->data_len != (size_t)n * 4)
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d STRIDED_SLICE: input %d must be %d constant INT32 values", oi,
                        k, n);
    for (int i = 0; i < n; i++)
        v[i] = rd_i32(tt->data + 4 * i);
    return CNN_OK;
}

/* STRIDED_SLICE with constant begin/end/strides and begin/end masks (TFLite's rules: a negative
 * index counts from the end, a masked one is the whole axis, indices clamp to the axis); each
 * output axis's extent must be what they give. h->start[0] becomes the flat offset of the first
 * element, h->step the flat step along each axis. */
static int check_slice(build_t *b, int oi, struct host_op *h)
{
    const tfl_operator_t *op = &b->m->operators[oi];
    const cnn_shape_t *si = &b->net->shapes[h->inputs[0]], *so = &b->net->shapes[h->output];
    const tfl_options_t *o = &op->opt;
    int n = si->n_dims, rc;
    int32_t bg[TFL_MAX_DIMS], en[TFL_MAX_DIMS], st[TFL_MAX_DIMS];
    if (o->ellipsis_mask || o->new_axis_mask || o->shrink_axis_mask || o->offset)
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d STRIDED_SLICE: ellipsis, new-axis, shrink-axis masks and "
                        "offset are not supported", oi);
    if (n < 1 || so->n_dims != n)
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d STRIDED_SLICE: output rank %d is not the input's %d", oi,
                        so->n_dims, n);
    if ((rc = int_vector(b, oi, 1, n, bg)) || (rc = int_vector(b, oi, 2, n, en)) ||
        (rc = int_vector(b, oi, 3, n, st)))
        return rc;
    int64_t base = 0, in_step = 1;
    h->n_dims = n;
    for (int d = n - 1; d >= 0; d--) {
        int64_t dim = si->dims[d], s = st[d], lo, hi, cnt;
        if (s == 0)
            return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                            "operator %d STRIDED_SLICE: stride 0 on axis %d", oi, d);
        lo = (o->begin_mask >> d) & 1 ? (s > 0 ? 0 : dim - 1) : bg[d] < 0 ? bg[d] + dim : bg[d];
        hi = (o->end_mask >> d) & 1 ? (s > 0 ? dim : -1) : en[d] < 0 ? en[d] + dim : en[d];
        if (s > 0) {
            lo = lo < 0 ? 0 : lo > dim ? dim : lo;
            hi = hi < 0 ? 0 : hi > dim ? dim : hi;
            cnt = hi > lo ? (hi - lo + s - 1) / s : 0;
        } else {
            lo = lo < -1 ? -1 : lo > dim - 1 ? dim - 1 : lo;
            hi = hi < -1 ? -1 : hi > dim - 1 ? dim - 1 : hi;
            cnt = lo > hi ? (lo - hi - s - 1) / -s : 0;
        }
        if (cnt != so->dims[d])
            return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                            "operator %d STRIDED_SLICE: axis %d gives %lld elements, the output "
                            "has %d", oi, d, (long long)cnt, so->dims[d]);
        if (cnt)
            base += lo * in_step;
        h->step[d] = s * in_step;
        in_step *= dim;
    }
    h->start[0] = base;
    return CNN_OK;
}

static int dims_are(const cnn_shape_t *s, int n, const int *want)
{
    if (s->n_dims != n)
        return 0;
    for (int d = 0; d < n; d++)
        if (want[d] >= 0 && s->dims[d] != want[d])
            return 0;
    return 1;
}

/* MediaPipe's custom operators: version 2, their inputs' and output's shapes, their options. */
static int check_custom(build_t *b, int oi, struct host_op *h)
{
    const tfl_operator_t *op = &b->m->operators[oi];
    const char *name = op->custom_code;
    const cnn_net_t *net = b->net;
    const cnn_shape_t *s0 = &net->shapes[h->inputs[0]], *so = &net->shapes[h->output];
    const cnn_shape_t *s1 = h->n_inputs > 1 ? &net->shapes[h->inputs[1]] : NULL;
    char why[200];
    int rc;
    h->kind = !strcmp(name, "Landmarks2TransformMatrix") ? H_L2T
            : !strcmp(name, "TransformTensorBilinear")   ? H_TTB
            : !strcmp(name, "TransformLandmarks")        ? H_TL : -1;
    if (h->kind < 0)
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d: custom operator '%.60s' is not one this runner knows", oi,
                        name);
    if (op->opcode_version != 2)
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: version %d (only version 2 runs here)", oi, name,
                        op->opcode_version);
    if (op->n_inputs != (h->kind == H_L2T ? 1 : 2))
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: %d inputs", oi, name, op->n_inputs);
    static const int mat[] = {1, 4, 4};
    if (h->kind == H_L2T) {
        h->l2t = malloc(sizeof *h->l2t);
        if (!h->l2t)
            return err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory");
        if ((rc = cnn_l2t_options(op->custom_options, op->custom_options_len, h->l2t, why,
                                  sizeof why)))
            return err_fail(b->err, b->errsz, rc, "operator %d %s", oi, why);
        int want[] = {1, -1, 3};
        if (!dims_are(s0, 3, want) || !dims_are(so, 3, mat) ||
            cnn_l2t_max_index(h->l2t) >= s0->dims[1])
            return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                            "operator %d %s: needs landmarks [1,N,3] with N above every index "
                            "its options name, and a [1,4,4] output", oi, name);
        return CNN_OK;
    }
    if (s1->count != 16 || !dims_are(s1, 3, mat))
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: its matrix input must be [1,4,4]", oi, name);
    if (h->kind == H_TTB) {
        int oh = 0, ow = 0;
        if ((rc = cnn_ttb_options(op->custom_options, op->custom_options_len, &oh, &ow, why,
                                  sizeof why)))
            return err_fail(b->err, b->errsz, rc, "operator %d %s", oi, why);
        int want[] = {1, oh, ow, s0->n_dims == 4 ? s0->dims[3] : -1};
        if (s0->n_dims != 4 || s0->dims[0] != 1 || !dims_are(so, 4, want))
            return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                            "operator %d %s: needs a [1,H,W,C] input and a [1,%d,%d,C] output",
                            oi, name, oh, ow);
        return CNN_OK;
    }
    if ((rc = cnn_tl_options(op->custom_options, op->custom_options_len, why, sizeof why)))
        return err_fail(b->err, b->errsz, rc, "operator %d %s", oi, why);
    if (s0->n_dims != 3 || s0->dims[0] != 1 || (s0->dims[2] != 2 && s0->dims[2] != 3) ||
        !same_shape(s0, so))
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                        "operator %d %s: needs landmarks [1,N,2 or 3] and an output of their "
                        "shape", oi, name);
    return CNN_OK;
}

/* Host operator oi into the net's list: its data inputs (constants, or buffers: those an
 * XNNPACK segment makes become its external outputs), checked, and its output's buffer. */
static int plan_host_op(build_t *b, int oi, int after)
{
    const tfl_operator_t *op = &b->m->operators[oi];
    cnn_net_t *net = b->net;
    int rc = CNN_OK;
    struct host_op *h = &net->host[net->n_host++];
    h->kind = op->opcode == TFL_OP_CONCATENATION ? H_CONCAT
            : op->opcode == TFL_OP_RESHAPE       ? H_RESHAPE
            : op->opcode == TFL_OP_MUL           ? H_MUL
            : op->opcode == TFL_OP_STRIDED_SLICE ? H_SLICE : H_L2T;
    h->opcode = op->opcode;
    h->after = after;
    h->axis = op->opt.axis;
    h->activation = op->opcode == TFL_OP_CONCATENATION || op->opcode == TFL_OP_MUL
                        ? op->opt.activation : TFL_ACT_NONE;
    h->output = op->outputs[0];
    h->n_inputs = op->opcode == TFL_OP_RESHAPE || op->opcode == TFL_OP_STRIDED_SLICE ? 1
                                                                                      : op->n_inputs;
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
        if (b->m->tensors[t].type != TFL_FLOAT32 || (b->m->tensors[t].data && !net->constf[t]))
            return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                            "operator %d %s: input %d is not FLOAT32 data", oi,
                            tfl_op_name(op->opcode), t);
        if (b->made_seg[t] >= 0)
            b->ext_out[t] = 1;
        if (!net->constf[t] && (rc = alloc_buf(b, t)))
            return rc;
    }
    if (b->m->tensors[h->output].type != TFL_FLOAT32)
        return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED, "operator %d %s: output is not FLOAT32",
                        oi, tfl_op_name(op->opcode));
    switch (h->kind) {
    case H_CONCAT: rc = check_concat(b, oi, h); break;
    case H_RESHAPE:
        if (net->shapes[h->inputs[0]].count != net->shapes[h->output].count)
            rc = err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                          "operator %d RESHAPE: sizes differ", oi);
        break;
    case H_MUL: rc = check_mul(b, oi, h); break;
    case H_SLICE: rc = check_slice(b, oi, h); break;
    default: rc = check_custom(b, oi, h); break;
    }
    return rc ? rc : alloc_buf(b, h->output);
}

/* The host operators' list (net->host), in model order, and their segments. */
static int plan_host_ops(build_t *b)
{
    const tfl_model_t *m = b->m;
    int no = m->n_operators, nh = 0, rc = CNN_OK;
    for (int oi = 0; oi < no; oi++)
        nh += b->host[oi];
    b->net->host = calloc((size_t)nh + 1, sizeof *b->net->host);
    int *after = malloc(((size_t)no + (size_t)m->n_tensors + 1) * sizeof *after);
    if (!b->net->host || !after) {
        free(after);
        return err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory");
    }
    assign_segments(b, after);
    for (int oi = 0; oi < no && !rc; oi++)
        if (b->host[oi])
            rc = plan_host_op(b, oi, after[oi]);
    free(after);
    return rc;
}

/* How many of operator op's inputs its XNNPACK node reads (PAD's paddings and RESHAPE's shape
 * are read here, not by XNNPACK). */
static int xnn_inputs_of(const tfl_operator_t *op)
{
    return op->opcode == TFL_OP_PAD || op->opcode == TFL_OP_RESHAPE ? 1 : op->n_inputs;
}

/* Buffers and external outputs: the model's inputs and outputs; what a later segment reads of
 * an earlier one's. XNNPACK (2022) drops a value that no node reads and that is not an external
 * output, but keeps the node that writes it, which then asserts on its NULL output (abort) when
 * the runtime is set up: a model with no outputs, or an operator whose result nothing uses. Such
 * a result is made an external output with a buffer of its own (counted in the budget like
 * every tensor), so the node writes somewhere and the net builds. */
static int plan_externals(build_t *b)
{
    const tfl_model_t *m = b->m;
    int rc = CNN_OK;
    for (int i = 0; i < m->n_inputs + m->n_outputs && !rc; i++) {
        int t = i < m->n_inputs ? m->inputs[i] : m->outputs[i - m->n_inputs];
        if (i >= m->n_inputs && !b->is_input[t] && b->made_seg[t] < 0 && !b->host_made[t] &&
            (!b->want || b->want[i - m->n_inputs]))
            return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED,
                            "tensor %d '%s' is needed but no operator makes it", t,
                            m->tensors[t].name);
        if (b->made_seg[t] >= 0)
            b->ext_out[t] = 1;
        rc = alloc_buf(b, t);
    }
    uint8_t *read = calloc((size_t)m->n_tensors, 1);
    if (!read)
        return err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory");
    for (int oi = 0; oi < m->n_operators && !rc; oi++) {
        const tfl_operator_t *op = &m->operators[oi];
        if (op->opcode == TFL_OP_DEQUANTIZE || b->dead[oi])
            continue;
        for (int k = 0; k < (b->host[oi] ? op->n_inputs : xnn_inputs_of(op)) && !rc; k++) {
            int t = op->inputs[k];
            if (t < 0)
                continue;
            read[t] = 1;
            if (!b->host[oi] && b->made_seg[t] >= 0 && b->made_seg[t] < b->seg[oi]) {
                b->ext_out[t] = 1;
                rc = alloc_buf(b, t);
            }
        }
    }
    for (int oi = 0; oi < m->n_operators && !rc; oi++) {
        const tfl_operator_t *op = &m->operators[oi];
        int o = op->outputs[0];
        if (b->host[oi] || op->opcode == TFL_OP_DEQUANTIZE || b->dead[oi] || read[o] ||
            b->ext_out[o])
            continue;
        b->ext_out[o] = 1;
        rc = alloc_buf(b, o);
    }
    free(read);
    return rc;
}

/* Segment s: its XNNPACK subgraph (its operators as nodes) and runtime, with its external
 * values bound to the net's buffers. */
static int build_segment(build_t *b, int s)
{
    cnn_net_t *net = b->net;
    const tfl_model_t *m = b->m;
    int nt = m->n_tensors, rc = CNN_OK;
    enum xnn_status st = xnn_create_subgraph((uint32_t)nt, 0, &net->subgraph[s]);
    if (st != xnn_status_success)
        return err_fail(b->err, b->errsz, CNN_EXNN, "xnn_create_subgraph: %s",
                        xnn_status_name(st));
    b->cur = s;
    b->sg = net->subgraph[s];
    memset(b->defined, 0, (size_t)nt);
    for (int oi = 0; oi < m->n_operators && !rc; oi++)
        if (!b->host[oi] && !b->dead[oi] && m->operators[oi].opcode != TFL_OP_DEQUANTIZE &&
            b->seg[oi] == s)
            rc = define_op(b, oi);
    if (rc)
        return rc;
    st = xnn_create_runtime_v2(net->subgraph[s], NULL, 0, &net->runtime[s]);
    if (st != xnn_status_success)
        return err_fail(b->err, b->errsz, CNN_EXNN, "xnn_create_runtime_v2: %s",
                        xnn_status_name(st));
    struct xnn_external_value *ev = calloc((size_t)nt + 1, sizeof *ev);
    if (!ev)
        return err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory");
    size_t nev = 0;
    for (int t = 0; t < nt; t++) {
        if (!b->defined[t] || net->constf[t])
            continue;
        int ext_in = b->is_input[t] || b->host_made[t] ||
                     (b->made_seg[t] >= 0 && b->made_seg[t] < s);
        int ext_out = b->ext_out[t] && b->made_seg[t] == s;
        if (!ext_in && !ext_out)
            continue;
        if (!net->buf[t]) {
            free(ev);
            return err_fail(b->err, b->errsz, CNN_EUNSUPPORTED, "tensor %d '%s' has no buffer",
                            t, m->tensors[t].name);
        }
        ev[nev].id = (uint32_t)t;
        ev[nev].data = net->buf[t];
        nev++;
    }
    st = xnn_setup_runtime(net->runtime[s], nev, ev);
    free(ev);
    if (st != xnn_status_success)
        return err_fail(b->err, b->errsz, CNN_EXNN, "xnn_setup_runtime: %s", xnn_status_name(st));
    return CNN_OK;
}

/* The net from the model, stage by stage: sizes, constants and I/O, the order of the data flow,
 * the operators run in C and the segments, buffers, then each segment's XNNPACK runtime. */
static int build(build_t *b)
{
    int rc, nt = b->m->n_tensors, no = b->m->n_operators;
    if ((rc = size_tensors(b)) || (rc = load_constants_and_io(b)) || (rc = check_dataflow(b)) ||
        (rc = mark_dead(b)) || (rc = load_dequantized(b)))
        return rc;
    b->host = calloc((size_t)no + 1, 1);
    b->seg = calloc((size_t)no + 1, sizeof *b->seg);
    b->made_seg = calloc((size_t)nt + 1, sizeof *b->made_seg);
    b->host_made = calloc((size_t)nt + 1, 1);
    if (!b->host || !b->seg || !b->made_seg || !b->host_made)
        return err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory");
    mark_host_ops(b);
    if ((rc = plan_host_ops(b)) || (rc = plan_externals(b)))
        return rc;
    cnn_net_t *net = b->net;
    net->subgraph = calloc((size_t)net->n_seg + 1, sizeof *net->subgraph);
    net->runtime = calloc((size_t)net->n_seg + 1, sizeof *net->runtime);
    if (!net->subgraph || !net->runtime) {
        net->n_seg = 0;
        return err_fail(b->err, b->errsz, CNN_ENOMEM, "out of memory");
    }
    for (int s = 0; s < net->n_seg && !rc; s++)
        rc = build_segment(b, s);
    return rc;
}

int cnn_create(const tfl_model_t *m, cnn_net_t **out, char *err, size_t errsz)
{
    return cnn_create_some(m, NULL, out, err, errsz);
}

int cnn_create_some(const tfl_model_t *m, const uint8_t *want, cnn_net_t **out, char *err,
                    size_t errsz)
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
    build_t b = {m, net, NULL, NULL, NULL, err, errsz, NULL, NULL, NULL, NULL, 0, NULL, want,
                 NULL};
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
    free(b.host);
    free(b.seg);
    free(b.made_seg);
    free(b.host_made);
    free(b.dead);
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

static void run_concat(const cnn_net_t *net, const struct host_op *h, float *dst)
{
    const cnn_shape_t *so = &net->shapes[h->output];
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
}

/* MUL (broadcast) and STRIDED_SLICE: one walk over the output's index space, each source's
 * offset moved by its step per axis. */
static void run_strided(const cnn_net_t *net, const struct host_op *h, float *dst)
{
    const cnn_shape_t *so = &net->shapes[h->output];
    const float *a = tensor_data(net, h->inputs[0]);
    const float *bb = h->kind == H_MUL ? tensor_data(net, h->inputs[1]) : NULL;
    int64_t idx[TFL_MAX_DIMS] = {0}, pa = h->kind == H_SLICE ? h->start[0] : 0, pb = 0;
    for (size_t i = 0; i < so->count; i++) {
        dst[i] = bb ? a[pa] * bb[pb] : a[pa];
        for (int d = h->n_dims - 1; d >= 0; d--) {
            pa += h->step[d];
            pb += h->kind == H_MUL ? h->step_b[d] : 0;
            if (++idx[d] < so->dims[d])
                break;
            pa -= h->step[d] * so->dims[d];
            pb -= (h->kind == H_MUL ? h->step_b[d] : 0) * so->dims[d];
            idx[d] = 0;
        }
    }
}

static void run_host_op(cnn_net_t *net, const struct host_op *h)
{
    float *dst = net->buf[h->output];
    const cnn_shape_t *so = &net->shapes[h->output];
    const cnn_shape_t *s0 = &net->shapes[h->inputs[0]];
    switch (h->kind) {
    case H_RESHAPE: memcpy(dst, tensor_data(net, h->inputs[0]), so->count * sizeof *dst); break;
    case H_CONCAT: run_concat(net, h, dst); break;
    case H_MUL:
    case H_SLICE: run_strided(net, h, dst); break;
    case H_L2T: cnn_l2t(h->l2t, tensor_data(net, h->inputs[0]), dst); break;
    case H_TTB:
        cnn_ttb(tensor_data(net, h->inputs[0]), s0->dims[1], s0->dims[2], s0->dims[3],
                tensor_data(net, h->inputs[1]), dst, so->dims[1], so->dims[2]);
        break;
    case H_TL:
        cnn_tl(tensor_data(net, h->inputs[0]), s0->dims[1], s0->dims[2],
               tensor_data(net, h->inputs[1]), dst);
        break;
    }
    float lo = -INFINITY, hi = INFINITY;
    act_range(h->activation, &lo, &hi);
    if (h->activation != TFL_ACT_NONE)
        for (size_t i = 0; i < so->count; i++)
            dst[i] = dst[i] < lo ? lo : dst[i] > hi ? hi : dst[i];
}

int cnn_run(cnn_net_t *net, char *err, size_t errsz)
{
    if (!net)
        return err_fail(err, errsz, CNN_EARG, "cnn_run: no net");
    for (int s = -1; s < net->n_seg; s++) {
        if (s >= 0) {
            enum xnn_status st = xnn_invoke_runtime(net->runtime[s]);
            if (st != xnn_status_success)
                return err_fail(err, errsz, CNN_EXNN, "xnn_invoke_runtime: %s",
                                xnn_status_name(st));
        }
        for (int k = 0; k < net->n_host; k++)
            if (net->host[k].after == s)
                run_host_op(net, &net->host[k]);
    }
    return CNN_OK;
}

/* lib/cnn: XNNPACK's results on MediaPipe's real face models against a naive C executor of the
 * same TFLite operators written here from the TFLite operator semantics (NHWC activations,
 * OHWI conv filters, [1,H,W,C*M] depthwise filters, SAME padding with the odd pixel at the
 * bottom/right, max pooling ignoring padded cells). Tolerance: max |difference| <= 1e-3 of
 * the reference output's range. Skips (with a PASS line saying so) when the models are absent. */
#include <math.h>
#include <stdint.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "cnn/cnn.h"
#include "tflite/tflite.h"

static char err[512];

static int model_path(char *p, size_t n, const char *file)
{
    const char *root = getenv("AVFACE_ROOT");
    snprintf(p, n, "%s/build/models/%s", root ? root : ".", file);
    return access(p, R_OK) == 0;
}

/* ---- the reference executor --------------------------------------------------------------- */

static float half_ref(uint16_t h)
{
    int e = (h >> 10) & 31, mant = h & 1023;
    float v = e == 0 ? ldexpf((float)mant, -24)
              : e == 31 ? (mant ? NAN : INFINITY)
                        : ldexpf((float)(mant + 1024), e - 25);
    return (h & 0x8000) ? -v : v;
}

static int32_t i32_at(const uint8_t *p) { int32_t v; memcpy(&v, p, 4); return v; }

static float act(int a, float v)
{
    if (a == TFL_ACT_RELU) return v < 0 ? 0 : v;
    if (a == TFL_ACT_RELU6) return v < 0 ? 0 : v > 6 ? 6 : v;
    if (a == TFL_ACT_RELU_N1_TO_1) return v < -1 ? -1 : v > 1 ? 1 : v;
    return v;
}

static int pad_before(int padding, int in, int out, int k, int s, int d)
{
    if (padding != TFL_PAD_SAME)
        return 0;
    int total = (out - 1) * s + (k - 1) * d + 1 - in;
    return total > 0 ? total / 2 : 0;
}

/* Run every operator of m on input x; returns per-tensor buffers (caller frees). */
static float **ref_run(const tfl_model_t *m, const float *x)
{
    float **v = calloc((size_t)m->n_tensors, sizeof *v);
    for (int t = 0; t < m->n_tensors; t++) {
        const tfl_tensor_t *tt = &m->tensors[t];
        int64_t n = tfl_tensor_elements(tt);
        v[t] = calloc((size_t)(n > 0 ? n : 1), sizeof(float));
        if (tt->data && tt->type == TFL_FLOAT32)
            memcpy(v[t], tt->data, (size_t)n * 4);
    }
    memcpy(v[m->inputs[0]], x, (size_t)tfl_tensor_elements(&m->tensors[m->inputs[0]]) * 4);
    for (int oi = 0; oi < m->n_operators; oi++) {
        const tfl_operator_t *op = &m->operators[oi];
        const tfl_options_t *o = &op->opt;
        const tfl_tensor_t *ti = &m->tensors[op->inputs[0]], *to = &m->tensors[op->outputs[0]];
        float *in = v[op->inputs[0]], *out = v[op->outputs[0]];
        int64_t n_out = tfl_tensor_elements(to);
        switch (op->opcode) {
        case TFL_OP_DEQUANTIZE:
            for (int64_t i = 0; i < n_out; i++)
                out[i] = half_ref((uint16_t)(ti->data[2 * i] | ti->data[2 * i + 1] << 8));
            break;
        case TFL_OP_CONV_2D:
        case TFL_OP_DEPTHWISE_CONV_2D: {
            int dw = op->opcode == TFL_OP_DEPTHWISE_CONV_2D;
            const tfl_tensor_t *tf = &m->tensors[op->inputs[1]];
            const float *w = v[op->inputs[1]], *bias = v[op->inputs[2]];
            int H = ti->dims[1], W = ti->dims[2], C = ti->dims[3];
            int OH = to->dims[1], OW = to->dims[2], OC = to->dims[3];
            int KH = tf->dims[1], KW = tf->dims[2], M = dw ? OC / C : 1;
            int pt = pad_before(o->padding, H, OH, KH, o->stride_h, o->dilation_h);
            int pl = pad_before(o->padding, W, OW, KW, o->stride_w, o->dilation_w);
            for (int oy = 0; oy < OH; oy++)
                for (int ox = 0; ox < OW; ox++)
                    for (int oc = 0; oc < OC; oc++) {
                        double s = bias[oc];
                        for (int ky = 0; ky < KH; ky++) {
                            int iy = oy * o->stride_h - pt + ky * o->dilation_h;
                            if (iy < 0 || iy >= H)
                                continue;
                            for (int kx = 0; kx < KW; kx++) {
                                int ix = ox * o->stride_w - pl + kx * o->dilation_w;
                                if (ix < 0 || ix >= W)
                                    continue;
                                const float *px = in + ((size_t)iy * W + ix) * C;
                                if (dw) {
                                    s += (double)px[oc / M] * w[((size_t)ky * KW + kx) * OC + oc];
                                } else {
                                    const float *wk = w + (((size_t)oc * KH + ky) * KW + kx) * C;
                                    for (int c = 0; c < C; c++)
                                        s += (double)px[c] * wk[c];
                                }
                            }
                        }
                        out[((size_t)oy * OW + ox) * OC + oc] = act(o->activation, (float)s);
                    }
            break;
        }
        case TFL_OP_MAX_POOL_2D: {
            int H = ti->dims[1], W = ti->dims[2], C = ti->dims[3];
            int OH = to->dims[1], OW = to->dims[2];
            int pt = pad_before(o->padding, H, OH, o->filter_h, o->stride_h, 1);
            int pl = pad_before(o->padding, W, OW, o->filter_w, o->stride_w, 1);
            for (int oy = 0; oy < OH; oy++)
                for (int ox = 0; ox < OW; ox++)
                    for (int c = 0; c < C; c++) {
                        float best = -INFINITY;
                        for (int ky = 0; ky < o->filter_h; ky++)
                            for (int kx = 0; kx < o->filter_w; kx++) {
                                int iy = oy * o->stride_h - pt + ky, ix = ox * o->stride_w - pl + kx;
                                if (iy >= 0 && iy < H && ix >= 0 && ix < W &&
                                    in[((size_t)iy * W + ix) * C + c] > best)
                                    best = in[((size_t)iy * W + ix) * C + c];
                            }
                        out[((size_t)oy * OW + ox) * C + c] = act(o->activation, best);
                    }
            break;
        }
        case TFL_OP_ADD: {
            const float *b = v[op->inputs[1]];
            for (int64_t i = 0; i < n_out; i++)
                out[i] = act(o->activation, in[i] + b[i]);
            break;
        }
        case TFL_OP_RELU:
            for (int64_t i = 0; i < n_out; i++)
                out[i] = in[i] < 0 ? 0 : in[i];
            break;
        case TFL_OP_PRELU: {
            const float *a = v[op->inputs[1]];
            int C = ti->dims[3];
            for (int64_t i = 0; i < n_out; i++)
                out[i] = in[i] >= 0 ? in[i] : in[i] * a[i % C];
            break;
        }
        case TFL_OP_PAD: { /* 4-D only, as in these models */
            const uint8_t *p = m->tensors[op->inputs[1]].data;
            int pre[4], d[4], od[4];
            for (int k = 0; k < 4; k++) {
                pre[k] = i32_at(p + 8 * k);
                d[k] = ti->dims[k];
                od[k] = to->dims[k];
            }
            memset(out, 0, (size_t)n_out * 4);
            for (int a = 0; a < d[0]; a++)
                for (int b = 0; b < d[1]; b++)
                    for (int c = 0; c < d[2]; c++)
                        for (int e = 0; e < d[3]; e++)
                            out[(((size_t)(a + pre[0]) * od[1] + b + pre[1]) * od[2] + c + pre[2]) *
                                    od[3] + e + pre[3]] =
                                in[(((size_t)a * d[1] + b) * d[2] + c) * d[3] + e];
            break;
        }
        case TFL_OP_RESHAPE:
            memcpy(out, in, (size_t)n_out * 4);
            break;
        case TFL_OP_CONCATENATION: { /* along axis 1 of 3-D tensors, as in the detector */
            size_t outer = (size_t)to->dims[0], inner = (size_t)to->dims[2], pos = 0;
            for (size_t i = 0; i < outer; i++)
                for (int k = 0; k < op->n_inputs; k++) {
                    size_t len = (size_t)m->tensors[op->inputs[k]].dims[1] * inner;
                    memcpy(out + pos, v[op->inputs[k]] + i * len, len * 4);
                    pos += len;
                }
            break;
        }
        default:
            printf("  reference: operator %d %s not implemented\n", oi, tfl_op_name(op->opcode));
            break;
        }
    }
    return v;
}

/* ---- cases -------------------------------------------------------------------------------- */

static void test_half(void)
{
    CHECK(cnn_half_to_float(0x3c00) == 1.0f);
    CHECK(cnn_half_to_float(0xc000) == -2.0f);
    CHECK(cnn_half_to_float(0x7bff) == 65504.0f);
    CHECK(cnn_half_to_float(0x0001) == ldexpf(1, -24));
    CHECK(cnn_half_to_float(0x03ff) == ldexpf(1023, -24));
    CHECK(isinf(cnn_half_to_float(0xfc00)) && cnn_half_to_float(0xfc00) < 0);
    CHECK(isnan(cnn_half_to_float(0x7e00)));
    for (unsigned h = 0; h < 0x7c00; h += 7)
        CHECK(cnn_half_to_float((unsigned short)h) == half_ref((uint16_t)h));
}

/* XNNPACK vs reference on one model; shapes are checked against want_in/out (count elements). */
static void compare_model(const char *file, size_t want_in, int n_out, const size_t *want_out)
{
    char p[512];
    if (!model_path(p, sizeof p, file)) {
        printf("PASS compare %s skipped: no %s (run scripts/fetch-face-models)\n", file, p);
        return;
    }
    tfl_model_t m;
    tfl_init(&m);
    CHECK(tfl_load(p, &m, err, sizeof err) == TFL_OK);
    cnn_net_t *net = NULL;
    int rc = cnn_create(&m, &net, err, sizeof err);
    if (rc)
        printf("  cnn_create: %s\n", err);
    CHECK(rc == CNN_OK && net);
    CHECK(cnn_n_inputs(net) == 1 && cnn_n_outputs(net) == n_out);
    cnn_shape_t si = cnn_input_shape(net, 0);
    CHECK(si.count == want_in);
    for (int i = 0; i < n_out; i++)
        CHECK(cnn_output_shape(net, i).count == want_out[i]);

    float *x = cnn_input(net, 0);
    uint32_t s = 12345;
    for (int trial = 0; trial < 2; trial++) {
        for (size_t i = 0; i < si.count; i++) {
            s = s * 1664525u + 1013904223u;
            x[i] = (float)(s >> 8) / (float)(1u << 24) * 2 - 1;
        }
        CHECK(cnn_run(net, err, sizeof err) == CNN_OK);
        float **ref = ref_run(&m, x);
        for (int i = 0; i < n_out; i++) {
            const float *got = cnn_output(net, i), *want = ref[m.outputs[i]];
            float lo = INFINITY, hi = -INFINITY, dmax = 0;
            for (size_t k = 0; k < want_out[i]; k++) {
                lo = fminf(lo, want[k]);
                hi = fmaxf(hi, want[k]);
                dmax = fmaxf(dmax, fabsf(got[k] - want[k]));
            }
            float range = hi - lo > 1e-6f ? hi - lo : fabsf(hi) + 1e-6f;
            printf("  %s output %d '%s': range %.4g, max |xnn - ref| %.3g (%.2g of range)\n",
                   file, i, cnn_output_shape(net, i).name, range, dmax, dmax / range);
            if (!(dmax <= 1e-3f * range))
                check_case_failed = 1;
        }
        for (int t = 0; t < m.n_tensors; t++)
            free(ref[t]);
        free(ref);
        if (check_case_failed)
            break;
    }
    cnn_destroy(net);
    tfl_free(&m);
}

static void test_landmark_vs_reference(void)
{
    compare_model("face_landmark.tflite", 192 * 192 * 3, 2, (size_t[]){1404, 1});
}

static void test_detector_vs_reference(void)
{
    compare_model("face_detection_short_range.tflite", 128 * 128 * 3, 2,
                  (size_t[]){896 * 16, 896});
}

/* An operator the runner lacks is refused with a message naming it. */
static void test_unsupported_operator(void)
{
    char p[512];
    if (!model_path(p, sizeof p, "face_landmark.tflite")) {
        printf("PASS test_unsupported_operator skipped: no model\n");
        return;
    }
    tfl_model_t m;
    tfl_init(&m);
    CHECK(tfl_load(p, &m, err, sizeof err) == TFL_OK);
    m.operators[4].opcode = 41; /* SUB */
    cnn_net_t *net = (cnn_net_t *)&m;
    CHECK(cnn_create(&m, &net, err, sizeof err) == CNN_EUNSUPPORTED);
    CHECK(net == NULL);
    CHECK(strstr(err, "SUB") != NULL);
    tfl_free(&m);
}

/* A RELU whose output is given 0 channels before a depthwise convolution: this used to reach
 * the depthwise node and divide by zero (cout % cin, SIGFPE, found by mutating the detector);
 * since RELU outputs must have their input's shape (test_cnn_shapes, where the depthwise
 * guard itself is tested) it is refused at the RELU. Either way: refused, not killed. */
static void test_zero_channel_depthwise_refused(void)
{
    char p[512];
    if (!model_path(p, sizeof p, "face_detection_short_range.tflite"))
        SKIP("no %s", p);
    tfl_model_t m;
    tfl_init(&m);
    CHECK(tfl_load(p, &m, err, sizeof err) == TFL_OK);
    int hit = -1;
    for (int oi = 1; oi < m.n_operators && hit < 0; oi++) {
        if (m.operators[oi].opcode != TFL_OP_DEPTHWISE_CONV_2D)
            continue;
        int in = m.operators[oi].inputs[0];
        for (int pi = 0; pi < oi; pi++)
            if (m.operators[pi].opcode == TFL_OP_RELU && m.operators[pi].outputs[0] == in)
                hit = oi;
    }
    CHECK(hit >= 0);
    tfl_tensor_t *t = &m.tensors[m.operators[hit].inputs[0]];
    CHECK(t->n_dims == 4);
    t->dims[3] = 0;
    cnn_net_t *net = (cnn_net_t *)&m;
    int rc = cnn_create(&m, &net, err, sizeof err);
    if (rc != CNN_EUNSUPPORTED)
        printf("  cnn_create: %d %s\n", rc, err);
    CHECK(rc == CNN_EUNSUPPORTED && net == NULL);
    CHECK(strstr(err, "RELU") != NULL && strstr(err, "shape") != NULL);
    tfl_free(&m);
}

int main(void)
{
    RUN(test_half);
    RUN(test_landmark_vs_reference);
    RUN(test_detector_vs_reference);
    RUN(test_unsupported_operator);
    RUN(test_zero_channel_depthwise_refused);
    CHECK_EXIT();
}

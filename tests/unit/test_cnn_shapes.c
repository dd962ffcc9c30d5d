/* lib/cnn (issue 12): an XNNPACK node's output must have exactly the shape its inputs make.
 * XNNPACK (Debian's 2022 build) sizes a node's work from its inputs alone and writes that many
 * elements into the output value whatever shape it was defined with, so an output smaller
 * than that is a heap overflow inside XNNPACK, which ASan does not instrument: fuzz_cnn found a
 * CONV_2D of a batch-48 input into a batch-1 output (576 floats written into a 12-float
 * buffer; the corrupted allocator header showed up thousands of inputs later as an ASan CHECK
 * in free). Each case below is refused, and the same operator with the right output shape
 * still builds and runs. Uses tests/data/conv.tflite (one CONV_2D, input 'in' [1,4,4,2],
 * output 'c' [1,2,2,3], stride 3x2, VALID padding), its operator turned into the others in
 * memory. */
#include <string.h>

#include "check.h"
#include "cnn/cnn.h"
#include "tflite/tflite.h"

static char err[512];
static const int32_t in_one[1] = {0}, in_twice[2] = {0, 0};

static int load_conv(tfl_model_t *m)
{
    char p[512];
    tfl_init(m);
    int rc = tfl_load(check_root_path("tests/data/conv.tflite", p, sizeof p), m, err, sizeof err);
    if (rc == TFL_OK && (m->n_operators != 1 || m->inputs[0] != 0 || m->outputs[0] != 3 ||
                         m->operators[0].inputs[0] != 0 || m->operators[0].outputs[0] != 3))
        rc = -1; /* not the model this test was written against */
    return rc;
}

static void set_dims(tfl_model_t *m, int t, int n0, int n1, int n2, int n3)
{
    tfl_tensor_t *x = &m->tensors[t];
    x->n_dims = 4;
    x->dims[0] = n0;
    x->dims[1] = n1;
    x->dims[2] = n2;
    x->dims[3] = n3;
}

/* cnn_create refuses m with CNN_EUNSUPPORTED, no net, and a one-line reason containing what. */
static void check_refused(const tfl_model_t *m, const char *what)
{
    cnn_net_t *net = (cnn_net_t *)m;
    err[0] = 0;
    int rc = cnn_create(m, &net, err, sizeof err);
    if (rc != CNN_EUNSUPPORTED || !strstr(err, what))
        printf("  cnn_create: %d '%s' (wanted a refusal naming '%s')\n", rc, err, what);
    CHECK(rc == CNN_EUNSUPPORTED);
    CHECK(net == NULL);
    CHECK(strstr(err, what) != NULL && strchr(err, '\n') == NULL);
    if (rc == CNN_OK)
        cnn_destroy(net); /* not run: running it is the overflow */
}

/* cnn_create builds m; it runs, and its output holds want elements, all of them finite. */
static void check_runs(const tfl_model_t *m, size_t want)
{
    cnn_net_t *net = NULL;
    int rc = cnn_create(m, &net, err, sizeof err);
    if (rc)
        printf("  cnn_create: %s\n", err);
    CHECK(rc == CNN_OK && net);
    if (rc)
        return;
    cnn_shape_t si = cnn_input_shape(net, 0), so = cnn_output_shape(net, 0);
    CHECK(so.count == want);
    float *in = cnn_input(net, 0);
    for (size_t k = 0; k < si.count; k++)
        in[k] = (float)(k % 7) - 3.0f;
    CHECK(cnn_run(net, err, sizeof err) == CNN_OK);
    const float *o = cnn_output(net, 0);
    int finite = 1;
    for (size_t k = 0; k < so.count; k++)
        finite &= o[k] == o[k] && o[k] - o[k] == 0.0f;
    CHECK(finite);
    cnn_destroy(net);
}

/* The fuzzer's case: CONV_2D batch 48 in, batch 1 out; and the other way round. */
static void test_conv_batch(void)
{
    tfl_model_t m;
    CHECK(load_conv(&m) == TFL_OK);
    check_runs(&m, 12);
    m.tensors[0].dims[0] = 48;
    check_refused(&m, "batch");
    m.tensors[3].dims[0] = 48;
    check_runs(&m, 48 * 12);
    m.tensors[0].dims[0] = 1;
    check_refused(&m, "batch");
    tfl_free(&m);
}

/* RELU: the output must be the input's shape ([1,2,2,3] is 12 of its 32 values). */
static void test_relu_shape(void)
{
    tfl_model_t m;
    CHECK(load_conv(&m) == TFL_OK);
    tfl_operator_t *op = &m.operators[0];
    op->opcode = TFL_OP_RELU;
    op->n_inputs = 1;
    op->inputs = in_one;
    op->options_type = TFL_OPT_NONE;
    check_refused(&m, "shape");
    set_dims(&m, 3, 1, 4, 4, 2);
    check_runs(&m, 32);
    set_dims(&m, 3, 1, 4, 8, 1); /* the same count, another shape */
    check_refused(&m, "shape");
    tfl_free(&m);
}

/* ADD of the input to itself: the output must be the inputs' (broadcast) shape. */
static void test_add_shape(void)
{
    tfl_model_t m;
    CHECK(load_conv(&m) == TFL_OK);
    tfl_operator_t *op = &m.operators[0];
    op->opcode = TFL_OP_ADD;
    op->n_inputs = 2;
    op->inputs = in_twice;
    op->options_type = TFL_OPT_ADD;
    op->opt.activation = TFL_ACT_NONE;
    check_refused(&m, "broadcast");
    set_dims(&m, 3, 1, 4, 4, 2);
    check_runs(&m, 32);
    set_dims(&m, 3, 2, 4, 4, 2); /* larger than the inputs make */
    check_refused(&m, "broadcast");
    tfl_free(&m);
}

/* MAX_POOL_2D 2x2, stride 2, VALID: [1,4,4,2] -> [1,2,2,2]; channels and batch must pass
 * through. */
static void test_max_pool_shape(void)
{
    tfl_model_t m;
    CHECK(load_conv(&m) == TFL_OK);
    tfl_operator_t *op = &m.operators[0];
    op->opcode = TFL_OP_MAX_POOL_2D;
    op->n_inputs = 1;
    op->inputs = in_one;
    op->options_type = TFL_OPT_POOL_2D;
    op->opt.filter_h = op->opt.filter_w = 2; /* XNNPACK refuses a 1x1 pool */
    op->opt.stride_h = op->opt.stride_w = 2;
    op->opt.padding = TFL_PAD_VALID;
    op->opt.activation = TFL_ACT_NONE;
    check_refused(&m, "output shape"); /* 3 channels out of 2 */
    set_dims(&m, 3, 1, 2, 2, 2);
    check_runs(&m, 8);
    set_dims(&m, 3, 1, 2, 2, 1); /* 1 channel: XNNPACK would write 2 per pixel */
    check_refused(&m, "output shape");
    set_dims(&m, 0, 4, 4, 4, 2);
    set_dims(&m, 3, 1, 2, 2, 2); /* batch 4 in, 1 out */
    check_refused(&m, "output shape");
    tfl_free(&m);
}

/* DEPTHWISE_CONV_2D of a 0-channel input (a tensor nothing makes, so no other check comes
 * first): refused naming the channels, not a division by zero (cout % cin, SIGFPE). */
static void test_zero_channel_depthwise(void)
{
    static const int32_t dw_in[3] = {4, 1, 2}; /* 'alpha', 'w', 'b' */
    tfl_model_t m;
    CHECK(load_conv(&m) == TFL_OK);
    tfl_operator_t *op = &m.operators[0];
    op->opcode = TFL_OP_DEPTHWISE_CONV_2D;
    op->inputs = dw_in;
    op->options_type = TFL_OPT_DEPTHWISE_CONV_2D;
    tfl_tensor_t *a = &m.tensors[4];
    a->data = NULL; /* no longer a constant: an activation nothing makes */
    a->data_len = 0;
    a->type = TFL_FLOAT32;
    set_dims(&m, 4, 1, 2, 2, 0);
    check_refused(&m, "channels");
    tfl_free(&m);
}

/* A model with no outputs: its CONV_2D's result is read by nothing, which XNNPACK drops while
 * keeping the node (an assertion, abort, when the runtime is set up; found by fuzz_cnn once the
 * overflow was fixed). It builds and runs. The CONV_2D writing into a constant (the bias) is
 * refused (its own filter here). */
static void test_unused_result_and_constant_output(void)
{
    tfl_model_t m;
    CHECK(load_conv(&m) == TFL_OK);
    m.n_outputs = 0;
    cnn_net_t *net = NULL;
    int rc = cnn_create(&m, &net, err, sizeof err);
    if (rc)
        printf("  cnn_create: %s\n", err);
    CHECK(rc == CNN_OK && net && cnn_n_outputs(net) == 0);
    if (net) {
        CHECK(cnn_run(net, err, sizeof err) == CNN_OK);
        cnn_destroy(net);
    }
    static const int32_t to_filter[1] = {1};
    m.n_outputs = 1;
    m.operators[0].outputs = to_filter;
    check_refused(&m, "constant");
    tfl_free(&m);
}

int main(void)
{
    RUN(test_conv_batch);
    RUN(test_relu_shape);
    RUN(test_add_shape);
    RUN(test_max_pool_shape);
    RUN(test_zero_channel_depthwise);
    RUN(test_unused_result_and_constant_output);
    CHECK_EXIT();
}

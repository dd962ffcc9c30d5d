/* lib/cnn's memory budget (issue 12): a model whose tensor shapes add up to more than
 * CNN_MAX_ELEMENTS values is refused from its shapes alone, before any buffer is allocated,
 * even when a product of dimensions overflows 64 bits; the unchanged model still builds and
 * runs. Uses tests/data/conv.tflite: tests/data/tiny.tflite with its PRELU dropped (byte 200,
 * the subgraph output, 5 -> 3; byte 204, the operator count, 2 -> 1): one CONV_2D. */
#include <limits.h>
#include <stdint.h>
#include <string.h>

#include "check.h"
#include "cnn/cnn.h"
#include "tflite/tflite.h"

static char err[512];

static int load_tiny(tfl_model_t *m)
{
    char p[512];
    tfl_init(m);
    return tfl_load(check_root_path("tests/data/conv.tflite", p, sizeof p), m, err, sizeof err);
}

/* The unchanged model is within the budget: it builds and runs. */
static void test_tiny_builds(void)
{
    tfl_model_t m;
    CHECK(load_tiny(&m) == TFL_OK);
    cnn_net_t *net = NULL;
    int rc = cnn_create(&m, &net, err, sizeof err);
    if (rc)
        printf("  cnn_create: %s\n", err);
    CHECK(rc == CNN_OK && net);
    CHECK(cnn_n_inputs(net) == 1);
    CHECK(cnn_run(net, err, sizeof err) == CNN_OK);
    cnn_destroy(net);
    tfl_free(&m);
}

/* Input dims 1 x 65536 x 65536 x C (over 4 G values): refused naming the budget. */
static void test_huge_input_refused(void)
{
    tfl_model_t m;
    CHECK(load_tiny(&m) == TFL_OK);
    tfl_tensor_t *t = &m.tensors[m.inputs[0]];
    CHECK(t->n_dims == 4);
    t->dims[1] = t->dims[2] = 65536;
    cnn_net_t *net = (cnn_net_t *)&m;
    CHECK(cnn_create(&m, &net, err, sizeof err) == CNN_EUNSUPPORTED);
    CHECK(net == NULL);
    CHECK(strstr(err, "budget") != NULL);
    CHECK(strchr(err, '\n') == NULL);
    tfl_free(&m);
}

/* Four dims of INT32_MAX: the product (2^124) would wrap a 64-bit count to a small number. */
static void test_overflowing_shape_refused(void)
{
    tfl_model_t m;
    CHECK(load_tiny(&m) == TFL_OK);
    tfl_tensor_t *t = &m.tensors[m.outputs[0]];
    CHECK(t->n_dims == 4);
    for (int d = 0; d < 4; d++)
        t->dims[d] = INT32_MAX;
    cnn_net_t *net = (cnn_net_t *)&m;
    CHECK(cnn_create(&m, &net, err, sizeof err) == CNN_EUNSUPPORTED);
    CHECK(net == NULL);
    CHECK(strstr(err, "budget") != NULL);
    tfl_free(&m);
}

/* Just over the budget in total, though no single tensor is: the sum is what counts. */
static void test_sum_over_budget_refused(void)
{
    tfl_model_t m;
    CHECK(load_tiny(&m) == TFL_OK);
    tfl_tensor_t *in = &m.tensors[m.inputs[0]], *out = &m.tensors[m.outputs[0]];
    CHECK(in->n_dims == 4 && out->n_dims == 4);
    /* each 1 x 8192 x 8192 x 1 = 2^26 values; together 2^27 plus the filter and bias */
    in->dims[0] = out->dims[0] = 1;
    in->dims[1] = in->dims[2] = out->dims[1] = out->dims[2] = 8192;
    in->dims[3] = out->dims[3] = 1;
    cnn_net_t *net = (cnn_net_t *)&m;
    CHECK(cnn_create(&m, &net, err, sizeof err) == CNN_EUNSUPPORTED);
    CHECK(net == NULL);
    CHECK(strstr(err, "budget") != NULL);
    tfl_free(&m);
}

int main(void)
{
    RUN(test_tiny_builds);
    RUN(test_huge_input_refused);
    RUN(test_overflowing_shape_refused);
    RUN(test_sum_over_budget_refused);
    CHECK_EXIT();
}

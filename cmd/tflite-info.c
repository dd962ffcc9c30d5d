/* tflite-info: show what a TFLite model holds and whether avface can run it. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/cli.h"
#include "common/opts.h"
#include "tflite/tflite.h"

typedef struct {
    int ops_only;
    int check;
    const char *path;
} options;

static void model_arg(void *opts, const char *opt, const char *arg)
{
    options *o = opts;
    (void)opt;
    if (o->path)
        cli_usage_error("one model at most, got '%s' after '%s'", arg, o->path);
    o->path = arg;
}

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--ops", NULL, CLI_FLAG, ops_only, 0, 0, "only the operators (and the summary lines)"),
    OPT("--check", NULL, CLI_FLAG, check, 0, 0,
        "exit 1 when the model is not runnable (default: exit 0 once parsed)"),
    CLI_OPT_ARGS(model_arg),
};
static const cli_cmd_t cmdline = {
    "tflite-info: list a TFLite model's inputs, outputs, operators and tensors, and say\n"
    "whether avface's TFLite runner supports every operator.\n"
    "Usage: tflite-info [options] MODEL.tflite\n",
    opt_table, CLI_NOPTS(opt_table), 15,
    "Output, one line each: 'model', 'input', 'output', 'op' (index, name, input and output\n"
    "tensors, options), 'tensor' (index, name, type, shape, constant bytes), 'opcount' per\n"
    "operator kind, and last 'runnable: yes' or 'runnable: no: REASON'. Shapes are as\n"
    "stored (NHWC); strides, dilations and pool filters are printed height x width.\n"
    "Face models: scripts/fetch-face-models puts MediaPipe's in build/models/.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0, 0, NULL};
    cli_opts_parse(&cmdline, argc, argv, &o, NULL, 0);
    if (!o.path)
        cli_usage_error("no model given");
    return o;
}

static void print_shape(const tfl_tensor_t *t)
{
    if (t->n_dims == 0)
        fputs("scalar", stdout);
    for (int d = 0; d < t->n_dims; d++)
        printf("%s%d", d ? "x" : "", (int)t->dims[d]);
}

static void print_tensor_ref(const tfl_model_t *m, int32_t i)
{
    if (i < 0) {
        fputs(" -", stdout);
        return;
    }
    const tfl_tensor_t *t = &m->tensors[i];
    printf(" %d:%s:", (int)i, tfl_type_name(t->type));
    print_shape(t);
}

static void print_options(const tfl_operator_t *op)
{
    const tfl_options_t *o = &op->opt;
    switch (op->options_type) {
    case TFL_OPT_CONV_2D:
    case TFL_OPT_DEPTHWISE_CONV_2D:
        printf(" padding=%s stride=%dx%d dilation=%dx%d", tfl_padding_name(o->padding),
               o->stride_h, o->stride_w, o->dilation_h, o->dilation_w);
        if (op->options_type == TFL_OPT_DEPTHWISE_CONV_2D)
            printf(" depth_multiplier=%d", o->depth_multiplier);
        break;
    case TFL_OPT_POOL_2D:
        printf(" padding=%s stride=%dx%d filter=%dx%d", tfl_padding_name(o->padding),
               o->stride_h, o->stride_w, o->filter_h, o->filter_w);
        break;
    case TFL_OPT_CONCATENATION:
        printf(" axis=%d", o->axis);
        break;
    case TFL_OPT_RESHAPE:
        if (o->n_new_shape >= 0) {
            fputs(" new_shape=", stdout);
            for (int d = 0; d < o->n_new_shape; d++)
                printf("%s%d", d ? "x" : "", (int)o->new_shape[d]);
        }
        break;
    default:
        break;
    }
    if (o->activation != TFL_ACT_NONE)
        printf(" activation=%s", tfl_activation_name(o->activation));
}

int main(int argc, char **argv)
{
    cli_init("tflite-info");
    options o = parse_cmdline(argc, argv);
    tfl_model_t m;
    char err[512];
    int rc = tfl_load(o.path, &m, err, sizeof err);
    if (rc)
        cli_die(EXIT_RUNTIME, "%s%s", err,
                rc == TFL_EFORMAT ? " (truncated, or not a TFLite model?)" : "");

    size_t const_bytes = 0;
    for (int i = 0; i < m.n_tensors; i++)
        const_bytes += m.tensors[i].data_len;
    printf("model: %s schema %u, %d subgraph(s), %d tensors, %d operators, %d buffers, "
           "%zu constant bytes%s%s\n",
           o.path, m.version, m.n_subgraphs, m.n_tensors, m.n_operators, m.n_buffers,
           const_bytes, *m.description ? ", description: " : "", m.description);
    for (int i = 0; i < m.n_inputs; i++) {
        printf("input %d: tensor %d '%s' %s ", i, (int)m.inputs[i], m.tensors[m.inputs[i]].name,
               tfl_type_name(m.tensors[m.inputs[i]].type));
        print_shape(&m.tensors[m.inputs[i]]);
        putchar('\n');
    }
    for (int i = 0; i < m.n_outputs; i++) {
        const tfl_tensor_t *t = &m.tensors[m.outputs[i]];
        printf("output %d: tensor %d '%s' %s ", i, (int)m.outputs[i], t->name,
               tfl_type_name(t->type));
        print_shape(t);
        putchar('\n');
    }
    int counts[256] = {0}, other = 0;
    for (int i = 0; i < m.n_operators; i++) {
        const tfl_operator_t *op = &m.operators[i];
        if (op->opcode < 256)
            counts[op->opcode]++;
        else
            other++;
        printf("op %d: %s", i, tfl_op_name(op->opcode));
        if (op->opcode == TFL_OP_CUSTOM)
            printf(" '%s'", op->custom_code);
        else if (!strcmp(tfl_op_name(op->opcode), "?"))
            printf("(builtin %d)", op->opcode);
        fputs(" in", stdout);
        for (int k = 0; k < op->n_inputs; k++)
            print_tensor_ref(&m, op->inputs[k]);
        fputs(" out", stdout);
        for (int k = 0; k < op->n_outputs; k++)
            print_tensor_ref(&m, op->outputs[k]);
        print_options(op);
        putchar('\n');
    }
    if (!o.ops_only)
        for (int i = 0; i < m.n_tensors; i++) {
            const tfl_tensor_t *t = &m.tensors[i];
            printf("tensor %d: '%s' %s ", i, t->name, tfl_type_name(t->type));
            print_shape(t);
            if (t->data)
                printf(" const %zu bytes", t->data_len);
            if (t->is_variable)
                fputs(" variable", stdout);
            putchar('\n');
        }
    for (int c = 0; c < 256; c++)
        if (counts[c])
            printf("opcount: %s %d\n", tfl_op_name(c), counts[c]);
    if (other)
        printf("opcount: builtin>255 %d\n", other);
    rc = tfl_check_supported(&m, err, sizeof err);
    if (rc)
        printf("runnable: no: %s\n", err);
    else
        printf("runnable: yes\n");
    tfl_free(&m);
    if (fflush(stdout) || ferror(stdout))
        cli_die(EXIT_RUNTIME, "cannot write the listing");
    return rc && o.check ? EXIT_RUNTIME : EXIT_OK;
}

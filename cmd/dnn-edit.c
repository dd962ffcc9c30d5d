/* dnn-edit: post-training edits of an acoustic model file (paper Sec. 4.1; issue 16): weight
 * averaging of a model with a fine-tune of it, and a shift of the silence classes' prior. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/cli.h"
#include "common/opts.h"
#include "dnn/dnn.h"

typedef struct {
    const char *model, *mix, *output;
    double alpha, bias;
} options;

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--model", "FILE", CLI_STR, model, 0, 0,
        "the model to start from (schemas/acoustic-model.md)"),
    OPT("--mix", "FILE", CLI_STR, mix, 0, 0,
        "a fine-tune of it (dnn-train --init FILE: the same widths,\n"
        "context, activation and input normalisation): every weight and\n"
        "bias becomes (1 - X) model + X mix"),
    OPT("--alpha", "X", CLI_DOUBLE, alpha, 0, 1, "the weight of --mix (default 0.5; 0..1)"),
    OPT("--silence-bias", "B", CLI_DOUBLE, bias, -10, 10,
        "add B to the output biases of the sil classes, applied after\n"
        "--mix: the odds of the PSPP silence element are multiplied by\n"
        "exp(B), the other classes keep their ratios (-10..10; default 0)"),
    OPT("-o, --output", "FILE", CLI_STR, output, 0, 0, "the model file to write; required"),
};
static const cli_cmd_t cmdline = {
    "dnn-edit: edit an acoustic model file after training: average it with a fine-tune of\n"
    "it, shift the prior of its silence classes.\n"
    "Usage: dnn-edit --model FILE [--mix FILE [--alpha X]] [--silence-bias B] -o FILE\n",
    opt_table, CLI_NOPTS(opt_table), 22,
    "Writes nothing on stdout. Example (scripts/train-acoustic, round 6):\n"
    "  dnn-edit --model data/acoustic.model --mix fine-tuned.model --alpha 0.5 \\\n"
    "    --silence-bias 0.27 -o mixed.model\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {.alpha = 0.5};
    int pos[1];
    if (cli_opts_parse(&cmdline, argc, argv, &o, pos, 1))
        cli_usage_error("unexpected argument '%s' (give the model with --model)", argv[pos[0]]);
    if (!o.output)
        cli_usage_error("no output file: give -o MODEL");
    if (!o.model)
        cli_usage_error("no model: give --model FILE");
    if (cli_opts_given(&cmdline, "--alpha") && !o.mix)
        cli_usage_error("--alpha weighs the --mix model: give --mix FILE too");
    return o;
}

int main(int argc, char **argv)
{
    cli_init("dnn-edit");
    options o = parse_cmdline(argc, argv);
    char err[1024];
    dnn_t *net, *mix = NULL;
    if (dnn_load(o.model, &net, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    if (o.mix) {
        if (dnn_load(o.mix, &mix, err, sizeof err)) {
            dnn_free(net);
            cli_die(EXIT_RUNTIME, "%s", err);
        }
        char why[256];
        int rc = dnn_mix_weights(net, mix, o.alpha, why, sizeof why);
        dnn_free(mix);
        if (rc) {
            dnn_free(net);
            cli_die(EXIT_RUNTIME, "cannot mix '%s' into '%s': %s", o.mix, o.model, why);
        }
    }
    if (o.bias != 0 && dnn_shift_silence(net, o.bias) == 0) {
        dnn_free(net);
        cli_die(EXIT_RUNTIME, "--silence-bias: '%s' has no class named sil or sil_N", o.model);
    }
    int rc = dnn_save(net, o.output, err, sizeof err);
    dnn_free(net);
    if (rc)
        cli_die(EXIT_RUNTIME, "%s", err);
    return EXIT_OK;
}

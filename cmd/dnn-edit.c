/* dnn-edit: post-training edits of an acoustic model file (paper Sec. 4.1; issue 16): weight
 * averaging of a model with a fine-tune of it, and a shift of the silence classes' prior. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/cli.h"
#include "dnn/dnn.h"

static const char usage[] =
    "dnn-edit: edit an acoustic model file after training: average it with a fine-tune of\n"
    "it, shift the prior of its silence classes.\n"
    "Usage: dnn-edit --model FILE [--mix FILE [--alpha X]] [--silence-bias B] -o FILE\n"
    "  --model FILE        the model to start from (schemas/acoustic-model.md)\n"
    "  --mix FILE          a fine-tune of it (dnn-train --init FILE: the same widths,\n"
    "                      context, activation and input normalisation): every weight and\n"
    "                      bias becomes (1 - X) model + X mix\n"
    "  --alpha X           the weight of --mix (default 0.5; 0..1)\n"
    "  --silence-bias B    add B to the output biases of the sil classes, applied after\n"
    "                      --mix: the odds of the PSPP silence element are multiplied by\n"
    "                      exp(B), the other classes keep their ratios (-10..10; default 0)\n"
    "  -o, --output FILE   the model file to write; required\n"
    "  -h, --help          this text\n"
    "Writes nothing on stdout. Example (scripts/train-acoustic, round 6):\n"
    "  dnn-edit --model data/acoustic.model --mix fine-tuned.model --alpha 0.5 \\\n"
    "    --silence-bias 0.27 -o mixed.model\n";

typedef struct {
    const char *model, *mix, *output;
    double alpha, bias;
    int have_alpha;
} options;

static options parse_cmdline(int argc, char **argv)
{
    options o = {.alpha = 0.5};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            fputs(usage, stdout);
            exit(EXIT_OK);
        } else if (!strcmp(a, "--model") && i + 1 < argc) {
            o.model = argv[++i];
        } else if (!strcmp(a, "--mix") && i + 1 < argc) {
            o.mix = argv[++i];
        } else if ((!strcmp(a, "-o") || !strcmp(a, "--output")) && i + 1 < argc) {
            o.output = argv[++i];
        } else if (!strcmp(a, "--alpha") && i + 1 < argc) {
            o.alpha = cli_parse_double(a, argv[++i], 0, 1);
            o.have_alpha = 1;
        } else if (!strcmp(a, "--silence-bias") && i + 1 < argc) {
            o.bias = cli_parse_double(a, argv[++i], -10, 10);
        } else if (a[0] == '-') {
            cli_bad_option(a, "--model --mix --alpha --silence-bias -o --output");
        } else {
            cli_usage_error("unexpected argument '%s' (give the model with --model)", a);
        }
    }
    if (!o.output)
        cli_usage_error("no output file: give -o MODEL");
    if (!o.model)
        cli_usage_error("no model: give --model FILE");
    if (o.have_alpha && !o.mix)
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

/* face2csv: FACE frames -> a CSV table (or JSON lines) of the expression weights under ARKit
 * blendshape names and the head pose, one row per FACE frame (issue 11 item 3), for
 * spreadsheets, plotting and animation tools that import per-frame blendshape curves. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avatar/avatar.h"
#include "common/cli.h"
#include "common/opts.h"
#include "common/face_model.h"
#include "frame_schema.h"
#include "model/model.h"

typedef struct {
    const char *model, *map;
    int json, model_names;
} options;

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("-m, --model", "FILE", CLI_STR, model, 0, 0,
        "face model whose expressions the FACE weights are (default\n"
        "$AVFACE_ROOT/data/face.model)"),
    OPT("--json", NULL, CLI_FLAG, json, 0, 0, "one JSON object per FACE frame instead of CSV"),
    OPT("--model-names", NULL, CLI_FLAG, model_names, 0, 0,
        "the model's own names (eyeBlink_L) instead of ARKit's (eyeBlinkLeft)"),
    OPT("--map", "FILE", CLI_STR, map, 0, 0,
        "rename or leave out shapes, as vmc-send --map: lines 'model_name\n"
        "target_name' or 'model_name -'"),
};
static const cli_cmd_t cmdline = {
    "face2csv: write FACE frames' expression weights and head pose as CSV (or JSON lines).\n"
    "Usage: face2csv [options] < FRAMES > TABLE\n",
    opt_table, CLI_NOPTS(opt_table), 21,
    "CSV: a header t,<names...>,qw,qx,qy,qz,tx,ty,tz, then one row per FACE frame: t in seconds\n"
    "(the frame's timestamp), the weights, the rotation quaternion (model to camera) and the\n"
    "translation in cm, in the stream's own camera frame (schemas/README.md: +x right, +y up,\n"
    "+z towards the viewer). JSON: {\"t\":..., \"<name>\":..., ..., \"qw\":..., ..., \"tz\":...}\n"
    "with the same keys. Names: ARKit's (the model's _L/_R as Left/Right; browInnerUp and\n"
    "cheekPuff the mean of the model's two halves; ARKit's tongueOut is not in the model, so no\n"
    "column). Other frame types are ignored. Values are printed with 7 significant digits. The\n"
    "header comes with the first FACE frame: a stream without one gives no output.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    int pos[1];
    if (cli_opts_parse(&cmdline, argc, argv, &o, pos, 1))
        cli_usage_error("unexpected argument '%s' (face2csv reads frames on stdin)",
                        argv[pos[0]]);
    return o;
}

static const char *const pose_cols[7] = {"qw", "qx", "qy", "qz", "tx", "ty", "tz"};

static void write_or_die(FILE *out)
{
    if (ferror(out) || fflush(out))
        cli_die(EXIT_RUNTIME, "cannot write to stdout");
}

int main(int argc, char **argv)
{
    cli_init("face2csv");
    options o = parse_cmdline(argc, argv);
    char err[512];
    const char *mpath;
    ml_model_t *m = cli_face_model(o.model, &mpath);
    uint32_t n_exp = ml_n_exp(m);
    const char **names = calloc(n_exp + 1, sizeof *names);
    if (!names)
        cli_die(EXIT_RUNTIME, "out of memory");
    for (uint32_t i = 0; i < n_exp; i++)
        names[i] = ml_expr_name(m, i);
    avatar_map_t *map = avatar_map_new(names, n_exp, !o.model_names, err, sizeof err);
    free(names);
    ml_free(m);
    if (!map)
        cli_die(EXIT_RUNTIME, "face model '%s': %s", mpath, err);
    if (o.map) {
        int rc = avatar_map_load(map, o.map, err, sizeof err);
        if (rc) {
            avatar_map_free(map);
            cli_die(rc == AVATAR_EFORMAT ? EXIT_USAGE : EXIT_RUNTIME, "--map: %s", err);
        }
    }
    uint32_t n_tgt = avatar_map_n_targets(map);
    float *values = calloc(n_tgt + 1, sizeof *values);
    if (!values)
        cli_die(EXIT_RUNTIME, "out of memory");

    FILE *out = stdout;
    frame_reader_t *rd = cli_reader_open(0, "stdin");
    frame_t f;
    frame_init(&f);
    long n_in = 0;
    int header_done = 0;
    while (cli_read(rd, &f)) {
        n_in++;
        if (f.type != FRAME_FACE)
            continue;
        frame_face_t face;
        cli_decode_face(&f, n_in - 1, n_exp, mpath, &face);
        if (!o.json && !header_done) {
            /* The header only once a FACE frame checks out, so a bad stream writes nothing. */
            fputs("t", out);
            for (uint32_t k = 0; k < n_tgt; k++)
                fprintf(out, ",%s", avatar_map_target(map, k));
            for (int k = 0; k < 7; k++)
                fprintf(out, ",%s", pose_cols[k]);
            fputc('\n', out);
            header_done = 1;
        }
        avatar_map_apply(map, face.w_exp, values);
        float pose[7];
        memcpy(pose, face.rotation, sizeof face.rotation);
        memcpy(pose + 4, face.translation, sizeof face.translation);
        const double t = (double)f.t_us / 1e6;
        if (o.json) {
            fprintf(out, "{\"t\":%.6f", t);
            for (uint32_t k = 0; k < n_tgt; k++)
                fprintf(out, ",\"%s\":%.7g", avatar_map_target(map, k), values[k]);
            for (int k = 0; k < 7; k++)
                fprintf(out, ",\"%s\":%.7g", pose_cols[k], pose[k]);
            fputs("}\n", out);
        } else {
            fprintf(out, "%.6f", t);
            for (uint32_t k = 0; k < n_tgt; k++)
                fprintf(out, ",%.7g", values[k]);
            for (int k = 0; k < 7; k++)
                fprintf(out, ",%.7g", pose[k]);
            fputc('\n', out);
        }
        write_or_die(out);
        frame_face_release(&face);
    }
    cli_reader_close(rd);
    frame_free(&f);
    free(values);
    avatar_map_free(map);
    return EXIT_OK;
}

/* mlbuild: build the face model file (paper Sec. 3, 5.1) from meshes. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/cli.h"
#include "model/model.h"

static const char usage[] =
    "mlbuild: build the avface face model file (schemas/facemodel.md) from meshes.\n"
    "Usage: mlbuild (--ict DIR | --facewarehouse DIR) -o FILE [options]\n"
    "  --ict DIR            ICT FaceKit layout: generic_neutral_mesh, identityNNN and one mesh\n"
    "                       per vertex_indices.json \"expressions\" name (.obj or .obj.gz);\n"
    "                       additive model, cropped to face, head/neck, mouth socket, eye\n"
    "                       sockets, gums/tongue, teeth, eyeballs\n"
    "  --id-modes N         ICT: identity modes kept, the first N (default 50; 0 = all)\n"
    "  --facewarehouse DIR  FaceWarehouse layout: DIR/NAME[/Blendshape]/shape_0.obj ...\n"
    "                       shape_K.obj per identity; Tucker/HOSVD core (Cao et al. 2014)\n"
    "  --id-rank R          FaceWarehouse: identity rank kept (default all; the paper: 50)\n"
    "  --exp-rank E         FaceWarehouse: expression rank kept (default all; the paper: 25)\n"
    "  --landmarks FILE     FaceWarehouse: 68 0-based landmark vertex indices (iBUG order);\n"
    "                       without it the model has no landmarks, lip vertices or mouth region\n"
    "  --scale S            multiply input coordinates by S to get centimetres (default 1)\n"
    "  -o, --output FILE    model file to write (replaced atomically)\n"
    "  -q, --quiet          no progress on stderr\n"
    "  -h, --help           this text\n"
    "The default model: mlbuild --ict ../shared/ict-face-model -o data/face.model\n";

typedef struct {
    const char *ict, *fw, *out, *landmarks;
    long id_modes, id_rank, exp_rank;
    double scale;
    int quiet;
} options;


static options parse_cmdline(int argc, char **argv)
{
    options o = {NULL, NULL, NULL, NULL, 50, 0, 0, 1.0, 0};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            fputs(usage, stdout);
            exit(EXIT_OK);
        } else if (!strcmp(a, "--ict")) {
            o.ict = cli_need_arg(argc, argv, &i);
        } else if (!strcmp(a, "--facewarehouse")) {
            o.fw = cli_need_arg(argc, argv, &i);
        } else if (!strcmp(a, "-o") || !strcmp(a, "--output")) {
            o.out = cli_need_arg(argc, argv, &i);
        } else if (!strcmp(a, "--id-modes")) {
            o.id_modes = cli_parse_long(a, cli_need_arg(argc, argv, &i), 0, 1024);
        } else if (!strcmp(a, "--id-rank")) {
            o.id_rank = cli_parse_long(a, cli_need_arg(argc, argv, &i), 1, 1024);
        } else if (!strcmp(a, "--exp-rank")) {
            o.exp_rank = cli_parse_long(a, cli_need_arg(argc, argv, &i), 1, 1025);
        } else if (!strcmp(a, "--landmarks")) {
            o.landmarks = cli_need_arg(argc, argv, &i);
        } else if (!strcmp(a, "--scale")) {
            o.scale = cli_parse_double(a, cli_need_arg(argc, argv, &i), 1e-6, 1e6);
        } else if (!strcmp(a, "-q") || !strcmp(a, "--quiet")) {
            o.quiet = 1;
        } else {
            cli_usage_error("unknown option '%s'", a);
        }
    }
    if (!o.ict == !o.fw)
        cli_usage_error("give exactly one of --ict DIR or --facewarehouse DIR");
    if (!o.out)
        cli_usage_error("no output file: add -o FILE (e.g. -o data/face.model)");
    return o;
}

static void show_progress(void *ctx, const char *stage, unsigned done, unsigned total)
{
    (void)ctx;
    if (done != total && !isatty(2)) /* logs get one line per stage, terminals a counter */
        return;
    fprintf(stderr, "\r%s: %s %u/%u%s", cli_prog(), stage, done, total,
            done == total ? "\n" : "");
    fflush(stderr);
}

int main(int argc, char **argv)
{
    cli_init("mlbuild");
    options o = parse_cmdline(argc, argv);
    ml_build_opts_t bo;
    ml_build_opts_default(&bo);
    bo.id_modes = (unsigned)o.id_modes;
    bo.id_rank = (unsigned)o.id_rank;
    bo.exp_rank = (unsigned)o.exp_rank;
    bo.scale = (float)o.scale;
    bo.landmarks_path = o.landmarks;
    if (!o.quiet)
        bo.progress = show_progress;
    ml_spec_t spec;
    char err[512];
    int rc = o.ict ? ml_build_ict(o.ict, &bo, &spec, err, sizeof err)
                   : ml_build_facewarehouse(o.fw, &bo, &spec, err, sizeof err);
    if (rc) {
        if (!o.quiet)
            fputc('\n', stderr);
        cli_die(rc == ML_EARG ? EXIT_USAGE : EXIT_RUNTIME, "%s", err);
    }
    uint64_t bytes = ml_file_size(&spec);
    if ((rc = ml_write(&spec, o.out, err, sizeof err))) {
        ml_spec_free(&spec);
        cli_die(EXIT_RUNTIME, "%s", err);
    }
    if (!o.quiet)
        fprintf(stderr,
                "%s: wrote '%s': %s, %u vertices, %u triangles, %u identity x %u expression "
                "weights, %u mouth vertices, %.2f MB\n",
                cli_prog(), o.out, spec.kind == ML_KIND_ADDITIVE ? "additive" : "tucker",
                spec.n_vertices, spec.n_triangles, spec.n_id, spec.n_exp, spec.n_mouth,
                bytes / 1e6);
    ml_spec_free(&spec);
    return EXIT_OK;
}

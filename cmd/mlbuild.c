/* mlbuild: build the face model file (paper Sec. 3, 5.1) from meshes. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/cli.h"
#include "common/opts.h"
#include "model/model.h"

typedef struct {
    const char *ict, *fw, *out;
    int quiet;
    ml_build_opts_t bo; /* the builder's options, parsed straight into */
} options;


#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--ict", "DIR", CLI_STR, ict, 0, 0,
        "ICT FaceKit layout: generic_neutral_mesh, identityNNN and one mesh\n"
        "per vertex_indices.json \"expressions\" name (.obj or .obj.gz);\n"
        "additive model, cropped to face, head/neck, mouth socket, eye\n"
        "sockets, gums/tongue, teeth, eyeballs"),
    OPT("--id-modes", "N", CLI_UINT, bo.id_modes, 0, 1024,
        "ICT: identity modes kept, the first N (default 50; 0 = all)"),
    OPT("--facewarehouse", "DIR", CLI_STR, fw, 0, 0,
        "FaceWarehouse layout: DIR/NAME[/Blendshape]/shape_0.obj ...\n"
        "shape_K.obj per identity; Tucker/HOSVD core (Cao et al. 2014)"),
    OPT("--id-rank", "R", CLI_UINT, bo.id_rank, 1, 1024,
        "FaceWarehouse: identity rank kept (default all; the paper: 50)"),
    OPT("--exp-rank", "E", CLI_UINT, bo.exp_rank, 1, 1025,
        "FaceWarehouse: expression rank kept (default all; the paper: 25)"),
    OPT("--landmarks", "FILE", CLI_STR, bo.landmarks_path, 0, 0,
        "FaceWarehouse: 68 0-based landmark vertex indices (iBUG order);\n"
        "without it the model has no landmarks, lip vertices or mouth region"),
    OPT("--scale", "S", CLI_FLOAT, bo.scale, 1e-6, 1e6,
        "multiply input coordinates by S to get centimetres (default 1)"),
    OPT("-o, --output", "FILE", CLI_STR, out, 0, 0, "model file to write (replaced atomically)"),
    OPT("-q, --quiet", NULL, CLI_FLAG, quiet, 0, 0, "no progress on stderr"),
};
static const cli_cmd_t cmdline = {
    "mlbuild: build the avface face model file (schemas/facemodel.md) from meshes.\n"
    "Usage: mlbuild (--ict DIR | --facewarehouse DIR) -o FILE [options]\n",
    opt_table, CLI_NOPTS(opt_table), 23,
    "The default model: mlbuild --ict ../shared/ict-face-model -o data/face.model\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {NULL, NULL, NULL, 0, {0}};
    ml_build_opts_default(&o.bo);
    int pos[1];
    if (cli_opts_parse(&cmdline, argc, argv, &o, pos, 1))
        cli_usage_error("unknown option '%s'", argv[pos[0]]);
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
    ml_build_opts_t bo = o.bo;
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

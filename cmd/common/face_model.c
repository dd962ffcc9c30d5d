#include <stdio.h>

#include "common/face_model.h"

#include "common/cli.h"

ml_model_t *cli_face_model(const char *path, const char **used)
{
    static char chosen[4096];
    const char *p = path ? path : cli_root_path("data/face.model");
    char err[512];
    ml_model_t *m;
    if (ml_load(p, &m, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s (pass the model with -m%s)", err,
                path ? "" : "; make face-model rebuilds the default");
    /* cli_root_path's buffers rotate: keep our own copy of the path */
    snprintf(chosen, sizeof chosen, "%s", p);
    if (used)
        *used = chosen;
    return m;
}

void cli_decode_face(const frame_t *f, long index, uint32_t n_exp, const char *mpath,
                     frame_face_t *face)
{
    CLI_DECODE(face, f, face, "stdin");
    if (face->n_exp != n_exp) {
        uint32_t got = face->n_exp;
        frame_face_release(face);
        cli_check_n_exp("FACE", index, got, n_exp, mpath);
    }
}

void cli_check_n_exp(const char *type, long index, uint32_t n, uint32_t n_exp,
                     const char *mpath)
{
    if (n != n_exp)
        cli_die(EXIT_RUNTIME, "input frame %ld: %s frame has %u expression weights, the face "
                "model '%s' %u (give the model it was made with: -m)", index, type, n, mpath,
                n_exp);
}

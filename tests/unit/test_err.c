/* lib/util/err: the one code set. Codes from different modules mean the same thing (a mesh
 * read error passes up through the model builder unchanged, so MESH_EIO must be ML_EIO), every
 * code has its own name, and the buffer formatter truncates and terminates. */
#include <string.h>

#include "check.h"
#include "c3d/c3d.h"
#include "correspond/correspond.h"
#include "eval/eval.h"
#include "mesh/mesh.h"
#include "mocap/mocap.h"
#include "mocap/tracks.h"
#include "model/model.h"
#include "util/err.h"

static void modules_share_codes(void)
{
    CHECK(MESH_EIO == ML_EIO && ML_EIO == C3D_EIO && C3D_EIO == CORR_EIO && CORR_EIO == EVAL_EIO);
    CHECK(MESH_EFORMAT == ML_EFORMAT && ML_EFORMAT == C3D_EFORMAT &&
          C3D_EFORMAT == CORR_EFORMAT && CORR_EFORMAT == EVAL_EFORMAT);
    CHECK(MESH_ENOMEM == ML_ENOMEM && ML_ENOMEM == MOCAP_ENOMEM && MOCAP_ENOMEM == TRACKS_ENOMEM &&
          TRACKS_ENOMEM == CORR_ENOMEM && CORR_ENOMEM == EVAL_ENOMEM && EVAL_ENOMEM == C3D_ENOMEM);
    CHECK(ML_EARG == MOCAP_EARG && MOCAP_EARG == TRACKS_EARG && TRACKS_EARG == CORR_EARG &&
          CORR_EARG == EVAL_EARG && EVAL_EARG == C3D_EARG);
    CHECK(CORR_EMODEL == AVF_EMODEL && MOCAP_ESOLVE == AVF_ESOLVE);
}

static void names_distinct(void)
{
    const char *seen[32];
    int n = 0;
    for (int c = AVF_EEXTERNAL; c <= AVF_OK; c++) {
        const char *s = avf_strerror(c);
        CHECK(s && *s && strcmp(s, "unknown error") != 0);
        for (int k = 0; k < n; k++)
            CHECK(strcmp(seen[k], s) != 0);
        seen[n++] = s;
    }
    CHECK(n == 17);
    CHECK(!strcmp(avf_strerror(AVF_EEXTERNAL - 1), "unknown error"));
    CHECK(!strcmp(avf_strerror(1), "unknown error"));
}

static void formatter(void)
{
    char buf[8];
    CHECK(err_fail(buf, sizeof buf, AVF_EARG, "value %d too big", 12345) == AVF_EARG);
    CHECK(!strcmp(buf, "value 1")); /* 7 characters and the terminator */
    CHECK(err_fail(NULL, 0, AVF_EIO, "x") == AVF_EIO);
    err_set(buf, 1, "abc");
    CHECK(buf[0] == 0);
}

int main(void)
{
    RUN(modules_share_codes);
    RUN(names_distinct);
    RUN(formatter);
    CHECK_EXIT();
}

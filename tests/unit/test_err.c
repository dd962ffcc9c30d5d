/* lib/util/err: the one code set. Codes from different modules mean the same thing (a mesh
 * read error passes up through the model builder unchanged, so MESH_EIO must be ML_EIO; an
 * image's through the recording reader and capture, so IMAGE_EIO must be CAPTURE_EIO), every
 * code has its own name, and the buffer formatter truncates and terminates. */
#include <string.h>

#include "align/align.h"
#include "capture/capture.h"
#include "check.h"
#include "c3d/c3d.h"
#include "cnn/cnn.h"
#include "frame/frame.h"
#include "image/image.h"
#include "media/media.h"
#include "recording/recording.h"
#include "render/render.h"
#include "tflite/tflite.h"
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

/* Issue 13: the capture path's modules (frame, image, media, recording, capture, tflite, cnn,
 * align, render) on the same set: a recording's or an image's code passes up through replay
 * and capture unchanged, and each name is the class its comment gives. */
static void capture_path_shares_codes(void)
{
    CHECK(IMAGE_EIO == AVF_EIO && RECORDING_EIO == AVF_EIO && CAPTURE_EIO == AVF_EIO &&
          MEDIA_EIO == AVF_EIO && TFL_EIO == AVF_EIO && FRAME_EIO == AVF_EIO);
    CHECK(IMAGE_EFORMAT == AVF_EFORMAT && RECORDING_EFORMAT == AVF_EFORMAT &&
          CAPTURE_EFORMAT == AVF_EFORMAT && MEDIA_EFORMAT == AVF_EFORMAT &&
          TFL_EFORMAT == AVF_EFORMAT && MEDIA_EDECODE == AVF_EFORMAT);
    CHECK(IMAGE_ENOMEM == AVF_ENOMEM && RECORDING_ENOMEM == AVF_ENOMEM &&
          CAPTURE_ENOMEM == AVF_ENOMEM && MEDIA_ENOMEM == AVF_ENOMEM && TFL_ENOMEM == AVF_ENOMEM &&
          CNN_ENOMEM == AVF_ENOMEM && ALIGN_ENOMEM == AVF_ENOMEM && RENDER_ENOMEM == AVF_ENOMEM &&
          FRAME_ENOMEM == AVF_ENOMEM);
    CHECK(IMAGE_EARG == AVF_EARG && RECORDING_EARG == AVF_EARG && CAPTURE_EARG == AVF_EARG &&
          CNN_EARG == AVF_EARG && ALIGN_EARG == AVF_EARG && RENDER_EARG == AVF_EARG);
    CHECK(RECORDING_ETOOBIG == AVF_ETOOBIG && ALIGN_ETOOBIG == AVF_ETOOBIG &&
          MEDIA_EINTERLEAVE == AVF_ETOOBIG && FRAME_ETOOBIG == AVF_ETOOBIG);
    CHECK(RECORDING_EORDER == AVF_EORDER && CAPTURE_EORDER == AVF_EORDER);
    CHECK(RECORDING_EPATH == AVF_EPATH);
    CHECK(TFL_EUNSUPPORTED == AVF_EUNSUPPORTED && CNN_EUNSUPPORTED == AVF_EUNSUPPORTED &&
          MEDIA_ECODEC == AVF_EUNSUPPORTED);
    CHECK(CNN_EXNN == AVF_EEXTERNAL && ALIGN_EBEAM == AVF_ESOLVE);
    CHECK(CAPTURE_ENOTFOUND == AVF_ENOTFOUND && CAPTURE_EPERM == AVF_EPERM &&
          CAPTURE_EBUSY == AVF_EBUSY && CAPTURE_EDISCONNECT == AVF_EDISCONNECT);
    /* align_viterbi's codes stay distinct from one another (dnn-align tells ETOOSHORT apart) */
    CHECK(ALIGN_ETOOSHORT != ALIGN_EARG && ALIGN_ETOOSHORT != ALIGN_EBEAM &&
          ALIGN_ETOOSHORT != ALIGN_ETOOBIG && ALIGN_ETOOSHORT != ALIGN_ENOMEM);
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

/* err_quote: printable ASCII kept, every other byte \xNN (NUL included, by length), cut with
 * "..." after 40 bytes, never past the buffer. */
static void quote(void)
{
    char q[64];
    CHECK(!strcmp(err_quote("640x480", 7, q, sizeof q), "640x480"));
    CHECK(!strcmp(err_quote("a\0b\x1b\x7f\xff", 6, q, sizeof q), "a\\x00b\\x1b\\x7f\\xff"));
    CHECK(!strcmp(err_quote("", 0, q, sizeof q), ""));
    char many[100];
    memset(many, 'z', sizeof many);
    err_quote(many, sizeof many, q, sizeof q);
    CHECK(strlen(q) == 43 && !strcmp(q + 40, "..."));
    memset(many, 1, sizeof many); /* 40 escapes do not fit 64 bytes: cut, terminated */
    err_quote(many, sizeof many, q, sizeof q);
    CHECK(strlen(q) < sizeof q && !strncmp(q, "\\x01\\x01", 8));
    char small[6];
    CHECK(!strcmp(err_quote("\x01\x02", 2, small, sizeof small), "\\x01"));
}

int main(void)
{
    RUN(modules_share_codes);
    RUN(capture_path_shares_codes);
    RUN(names_distinct);
    RUN(formatter);
    RUN(quote);
    CHECK_EXIT();
}

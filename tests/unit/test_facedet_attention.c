/* lib/facedet with MediaPipe's attention mesh (face_landmark_with_attention.tflite) on frames of a
 * real face (the GRID clip of ../shared/av-real): on the same crop its 468 points agree with the
 * plain mesh's within a few pixels; its 80 refined lip points lie within a few pixels of the
 * mesh points facedet_lip_index maps them to, each nearer its own than the table neighbours'
 * points, give or take LIP_SLACK_PX (so no entry is off by one or swapped); facedet_set_refine_lips replaces exactly those points' x, y and
 * keeps their z; the plain model has no lips and refuses refinement; the refined eyes
 * (test_eyes). Skips without the models or the clip. */
#include <math.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "facedet/facedet.h"
#include "media/media.h"

static char err[1024];

static facedet_t *open_mesh(const char *file)
{
    char det[1024], mesh[1024];
    check_root_path("build/models/face_detection_short_range.tflite", det, sizeof det);
    snprintf(mesh, sizeof mesh, "%s/build/models/%s",
             getenv("AVFACE_ROOT") && *getenv("AVFACE_ROOT") ? getenv("AVFACE_ROOT") : ".", file);
    if (access(det, R_OK) || access(mesh, R_OK))
        return NULL;
    facedet_t *fd = NULL;
    if (facedet_open(det, mesh, &fd, err, sizeof err))
        printf("  facedet_open %s: %s\n", file, err);
    return fd;
}

#define N_FRAMES 12
/* Adjacent lip mesh points are 2.3..3 px apart on this face and the refined points lie 1.3 px
 * from theirs on average, so at the mouth corners (mesh 291, 306) a refined point can lie a
 * little nearer its neighbour's mesh point (0.14 px nearer for 306 with lib/media's frames;
 * 0.05 px farther with OpenCV's, whose colour conversion rounds differently); an entry off by
 * one or swapped is a whole spacing off. */
#define LIP_SLACK_PX 0.5

/* The clip, video only (lib/media), and its stated frame size; NULL with the reason in err. */
static media_t *open_clip(const char *clip, int *w, int *h)
{
    media_opts_t mo = {.want_video = 1};
    media_t *m = media_open(clip, &mo, err, sizeof err);
    media_info_t info = {0};
    if (m)
        media_get_info(m, &info);
    *w = info.width;
    *h = info.height;
    return m;
}

/* The clip's next frame if it has the stated size (the handle's picture, valid until the next
 * call), else NULL. */
static const uint8_t *next_frame(media_t *m, int w, int h)
{
    media_video_t f;
    if (media_video_next(m, &f, err, sizeof err) != 1 || f.width != w || f.height != h)
        return NULL;
    return f.rgb;
}

/* Both tests' inputs: the GRID clip's path and the plain and attention meshes. NULL when all
 * are there, else why the test must skip (nothing left open). */
static const char *open_inputs(char clip[1024], facedet_t **plain, facedet_t **attn)
{
    *plain = *attn = NULL;
    if (!check_shared_path("av-real/bbaf2n.mpg", clip, 1024))
        return "no GRID clip (av-real/bbaf2n.mpg)";
    *plain = open_mesh("face_landmark.tflite");
    *attn = open_mesh("face_landmark_with_attention.tflite");
    if (!*plain || !*attn) {
        facedet_close(*plain);
        facedet_close(*attn);
        return "no face models in build/models (run scripts/fetch-face-models)";
    }
    return NULL;
}

static void test_attention_vs_plain(void)
{
    char clip[1024];
    facedet_t *plain, *attn;
    const char *why = open_inputs(clip, &plain, &attn);
    if (why)
        SKIP("%s", why);
    CHECK(!facedet_has_lips(plain) && facedet_has_lips(attn));
    CHECK(facedet_set_refine_lips(plain, 1, err, sizeof err) == FACEDET_EARG);
    CHECK(strstr(err, "no refined lips output"));
    int w, h;
    media_t *v = open_clip(clip, &w, &h);
    CHECK(v != NULL);
    const uint8_t *rgb;
    static facedet_mesh_t mp, ma, mr;
    double all = 0, worst = 0, lips = 0, shifted = 0, width = 0;
    static double self[FACEDET_N_LIPS], prev[FACEDET_N_LIPS], next[FACEDET_N_LIPS];
    int frames = 0;
    for (int f = 0; f < N_FRAMES; f++) {
        CHECK((rgb = next_frame(v, w, h)) != NULL);
        facedet_box_t box;
        CHECK(facedet_detect(plain, rgb, w, h, &box, err, sizeof err) == 1);
        facedet_roi_t roi;
        facedet_roi_from_box(&box, &roi);
        CHECK(facedet_mesh(plain, rgb, w, h, &roi, &mp, err, sizeof err) == FACEDET_OK);
        CHECK(facedet_set_refine_lips(attn, 0, err, sizeof err) == FACEDET_OK);
        CHECK(facedet_mesh(attn, rgb, w, h, &roi, &ma, err, sizeof err) == FACEDET_OK);
        CHECK(facedet_set_refine_lips(attn, 1, err, sizeof err) == FACEDET_OK);
        CHECK(facedet_mesh(attn, rgb, w, h, &roi, &mr, err, sizeof err) == FACEDET_OK);
        CHECK(mp.n_lips == 0 && ma.n_lips == FACEDET_N_LIPS && mr.n_lips == FACEDET_N_LIPS);
        CHECK(mp.presence > 0.5f && ma.presence > 0.5f);
        for (int i = 0; i < FACEDET_N_MESH; i++) {
            double d = hypot(mp.pts[i][0] - ma.pts[i][0], mp.pts[i][1] - ma.pts[i][1]);
            all += d;
            worst = d > worst ? d : worst;
        }
        uint8_t is_lip[FACEDET_N_MESH] = {0};
        for (int k = 0; k < FACEDET_N_LIPS; k++) {
            int i = facedet_lip_index[k], j = facedet_lip_index[(k + 1) % FACEDET_N_LIPS];
            CHECK(!is_lip[i]); /* 80 different points */
            is_lip[i] = 1;
            int q = facedet_lip_index[(k + FACEDET_N_LIPS - 1) % FACEDET_N_LIPS];
            self[k] += hypot(ma.lips[k][0] - ma.pts[i][0], ma.lips[k][1] - ma.pts[i][1]);
            next[k] += hypot(ma.lips[k][0] - ma.pts[j][0], ma.lips[k][1] - ma.pts[j][1]);
            prev[k] += hypot(ma.lips[k][0] - ma.pts[q][0], ma.lips[k][1] - ma.pts[q][1]);
            lips += hypot(ma.lips[k][0] - ma.pts[i][0], ma.lips[k][1] - ma.pts[i][1]);
            shifted += hypot(ma.lips[k][0] - ma.pts[j][0], ma.lips[k][1] - ma.pts[j][1]);
            CHECK(mr.pts[i][0] == mr.lips[k][0] && mr.pts[i][1] == mr.lips[k][1]);
            CHECK(mr.pts[i][2] == ma.pts[i][2]); /* z stays the mesh's */
        }
        for (int i = 0; i < FACEDET_N_MESH; i++)
            if (!is_lip[i])
                CHECK(!memcmp(mr.pts[i], ma.pts[i], sizeof mr.pts[i]));
        width += hypot(ma.pts[61][0] - ma.pts[291][0], ma.pts[61][1] - ma.pts[291][1]);
        frames++;
    }
    all /= frames * FACEDET_N_MESH;
    lips /= frames * FACEDET_N_LIPS;
    shifted /= frames * FACEDET_N_LIPS;
    width /= frames;
    printf("  %d GRID frames (mouth %.1f px wide): attention vs plain mesh mean %.2f px, max %.2f; "
           "refined lips from their mesh points %.2f px (the next table entry's: %.2f)\n",
           frames, width, all, worst, lips, shifted);
    CHECK(all < 2.5 && worst < 8);
    CHECK(lips < 2.5 && shifted > 3 * lips);
    /* each refined point nearer its own mesh point than its table neighbours' (LIP_SLACK_PX) */
    int bad = 0;
    for (int k = 0; k < FACEDET_N_LIPS; k++)
        if (!(self[k] < prev[k] + LIP_SLACK_PX * frames &&
              self[k] < next[k] + LIP_SLACK_PX * frames)) {
            printf("  refined lip %d (mesh %d): %.2f px from it, %.2f / %.2f from its neighbours'\n",
                   k, facedet_lip_index[k], self[k] / frames, prev[k] / frames, next[k] / frames);
            bad++;
        }
    CHECK(bad == 0);
    media_close(v);
    facedet_close(plain);
    facedet_close(attn);
}

/* The refined eyes (facedet_set_refine_eyes): the plain model refuses them naming itself; on
 * the attention mesh the 468 points, presence and lips stay bit-identical with the eye
 * sub-networks built; each eye's table points (facedet_eye_key) lie within a few pixels of the
 * mesh's corners and lid middles of the same eye (output_left_eye on mesh 33/133/159/145, the
 * subject's right eye; output_right_eye on 263/362/386/374), the lid middles nearer their mesh
 * point than any other refined point of the lid contour but their neighbours, and the other
 * eye's points far away. */
static void test_eyes(void)
{
    char clip[1024];
    facedet_t *plain, *attn;
    const char *why = open_inputs(clip, &plain, &attn);
    if (why)
        SKIP("%s", why);
    CHECK(!facedet_has_eyes(plain) && !facedet_has_eyes(attn));
    CHECK(facedet_set_refine_eyes(plain, 1, err, sizeof err) == FACEDET_EARG);
    CHECK(strstr(err, "no refined eye outputs") && strstr(err, "face_landmark.tflite"));
    CHECK(!facedet_has_eyes(plain));
    int w, h;
    media_t *v = open_clip(clip, &w, &h);
    CHECK(v != NULL);
    const uint8_t *rgb;
    static facedet_mesh_t before[N_FRAMES], after;
    static facedet_roi_t rois[N_FRAMES];
    CHECK(facedet_set_refine_lips(attn, 1, err, sizeof err) == FACEDET_OK);
    for (int f = 0; f < N_FRAMES; f++) {
        CHECK((rgb = next_frame(v, w, h)) != NULL);
        facedet_box_t box;
        CHECK(facedet_detect(attn, rgb, w, h, &box, err, sizeof err) == 1);
        facedet_roi_from_box(&box, &rois[f]);
        CHECK(facedet_mesh(attn, rgb, w, h, &rois[f], &before[f], err, sizeof err) == FACEDET_OK);
        CHECK(before[f].n_eye == 0);
    }
    media_close(v);
    CHECK(facedet_set_refine_eyes(attn, 1, err, sizeof err) == FACEDET_OK);
    CHECK(facedet_has_eyes(attn));
    CHECK((v = open_clip(clip, &w, &h)) != NULL);
    static const int mesh_key[2][4] = {{33, 133, 159, 145}, {263, 362, 386, 374}};
    double key_px[2][4] = {{0}}, far_px = 1e9;
    int lid_nearest = 0, lid_total = 0;
    for (int f = 0; f < N_FRAMES; f++) {
        CHECK((rgb = next_frame(v, w, h)) != NULL);
        CHECK(facedet_mesh(attn, rgb, w, h, &rois[f], &after, err, sizeof err) == FACEDET_OK);
        CHECK(after.n_eye == FACEDET_N_EYE);
        CHECK(!memcmp(after.pts, before[f].pts, sizeof after.pts));
        CHECK(!memcmp(after.lips, before[f].lips, sizeof after.lips));
        CHECK(after.presence == before[f].presence);
        for (int e = 0; e < 2; e++) {
            for (int k = 0; k < 4; k++) {
                const float *q = after.eye[e][facedet_eye_key[e][k]];
                const float *m = after.pts[mesh_key[e][k]];
                key_px[e][k] += hypot(q[0] - m[0], q[1] - m[1]) / N_FRAMES;
                const float *o = after.pts[mesh_key[1 - e][k]];
                double d = hypot(q[0] - o[0], q[1] - o[1]);
                far_px = d < far_px ? d : far_px;
            }
            for (int k = 2; k < 4; k++) { /* the lid middles: nearest of the contour 0..15 */
                const float *m = after.pts[mesh_key[e][k]];
                int best = 0;
                double bd = 1e9;
                for (int i = 0; i < 16; i++) {
                    double d = hypot(after.eye[e][i][0] - m[0], after.eye[e][i][1] - m[1]);
                    if (d < bd)
                        bd = d, best = i;
                }
                lid_nearest += abs(best - facedet_eye_key[e][k]) <= 1;
                lid_total++;
            }
        }
    }
    printf("  refined eye table points from their mesh points (px, outer/inner/upper/lower): "
           "output_left_eye %.2f %.2f %.2f %.2f, output_right_eye %.2f %.2f %.2f %.2f; the other "
           "eye's >= %.1f px; lid middles nearest (+-1) on %d of %d\n",
           key_px[0][0], key_px[0][1], key_px[0][2], key_px[0][3], key_px[1][0], key_px[1][1],
           key_px[1][2], key_px[1][3], far_px, lid_nearest, lid_total);
    for (int e = 0; e < 2; e++)
        for (int k = 0; k < 4; k++)
            CHECK(key_px[e][k] < 3);
    CHECK(far_px > 15);
    CHECK(lid_nearest == lid_total);
    media_close(v);
    facedet_close(plain);
    facedet_close(attn);
}

int main(void)
{
    RUN(test_attention_vs_plain);
    RUN(test_eyes);
    CHECK_EXIT();
}

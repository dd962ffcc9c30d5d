/* lib/facedet with MediaPipe's attention mesh (face_landmark_with_attention.tflite) on frames of a
 * real face (the GRID clip of ../shared/av-real): on the same crop its 468 points agree with the
 * plain mesh's within a few pixels; its 80 refined lip points lie within a few pixels of the
 * mesh points facedet_lip_index maps them to, each nearer its own than the table neighbours'
 * points (so no entry is off by one or swapped); facedet_set_refine_lips replaces exactly those points' x, y and
 * keeps their z; the plain model has no lips and refuses refinement; the refined eyes
 * (test_eyes). Skips without the models or the clip. */
#include <math.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "facedet/facedet.h"
#include "image/video.h"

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
    image_video_t *v;
    int w, h;
    CHECK(image_video_open(clip, &v, &w, &h, NULL, err, sizeof err) == 0);
    uint8_t *rgb = malloc((size_t)w * h * 3);
    static facedet_mesh_t mp, ma, mr;
    double all = 0, worst = 0, lips = 0, shifted = 0, width = 0;
    static double self[FACEDET_N_LIPS], prev[FACEDET_N_LIPS], next[FACEDET_N_LIPS];
    int frames = 0;
    for (int f = 0; f < N_FRAMES; f++) {
        CHECK(image_video_next_rgb(v, rgb, err, sizeof err) == 1);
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
    /* each refined point nearer its own mesh point than its table neighbours' */
    int bad = 0;
    for (int k = 0; k < FACEDET_N_LIPS; k++)
        if (!(self[k] < prev[k] && self[k] < next[k])) {
            printf("  refined lip %d (mesh %d): %.2f px from it, %.2f / %.2f from its neighbours'\n",
                   k, facedet_lip_index[k], self[k] / frames, prev[k] / frames, next[k] / frames);
            bad++;
        }
    CHECK(bad == 0);
    image_video_close(v);
    free(rgb);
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
    image_video_t *v;
    int w, h;
    CHECK(image_video_open(clip, &v, &w, &h, NULL, err, sizeof err) == 0);
    uint8_t *rgb = malloc((size_t)w * h * 3);
    static facedet_mesh_t before[N_FRAMES], after;
    static facedet_roi_t rois[N_FRAMES];
    CHECK(facedet_set_refine_lips(attn, 1, err, sizeof err) == FACEDET_OK);
    for (int f = 0; f < N_FRAMES; f++) {
        CHECK(image_video_next_rgb(v, rgb, err, sizeof err) == 1);
        facedet_box_t box;
        CHECK(facedet_detect(attn, rgb, w, h, &box, err, sizeof err) == 1);
        facedet_roi_from_box(&box, &rois[f]);
        CHECK(facedet_mesh(attn, rgb, w, h, &rois[f], &before[f], err, sizeof err) == FACEDET_OK);
        CHECK(before[f].n_eye == 0);
    }
    image_video_close(v);
    CHECK(facedet_set_refine_eyes(attn, 1, err, sizeof err) == FACEDET_OK);
    CHECK(facedet_has_eyes(attn));
    CHECK(image_video_open(clip, &v, &w, &h, NULL, err, sizeof err) == 0);
    static const int mesh_key[2][4] = {{33, 133, 159, 145}, {263, 362, 386, 374}};
    double key_px[2][4] = {{0}}, far_px = 1e9;
    int lid_nearest = 0, lid_total = 0;
    for (int f = 0; f < N_FRAMES; f++) {
        CHECK(image_video_next_rgb(v, rgb, err, sizeof err) == 1);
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
    image_video_close(v);
    free(rgb);
    facedet_close(plain);
    facedet_close(attn);
}

int main(void)
{
    RUN(test_attention_vs_plain);
    RUN(test_eyes);
    CHECK_EXIT();
}

/* lib/facedet's detector output in absolute image positions: on a render of the face model
 * (frontal and turned, 640x480, 60 cm) the BlazeFace keypoints must land on the projected
 * model landmarks — eye centres (mean of iBUG 36-41 / 42-47), nose tip (30), mouth centre
 * (mean of 48-67) — and the box must contain them. The projection (lib/correspond's pinhole,
 * lib/render's convention) is independent of the detector. The existing tests check only the
 * keypoints' order and the box's size, which a half-cell shift of the SSD anchors (20-40 px
 * here) passes. Needs build/models (scripts/fetch-face-models) and data/face.model. */
#include <math.h>
#include <stdlib.h>
#include <unistd.h>

#include "actor/appearance.h"
#include "check.h"
#include "correspond/correspond.h"
#include "facedet/facedet.h"
#include "model/model.h"
#include "render/render.h"

static char err[1024];

static char pdet[1024], pmesh[1024], pmodel[1024];

static void test_keypoints_on_rendered_landmarks(void)
{
    const char *det = check_root_path("build/models/face_detection_short_range.tflite", pdet,
                                      sizeof pdet);
    const char *mesh = check_root_path("build/models/face_landmark.tflite", pmesh, sizeof pmesh);
    if (access(det, R_OK) || access(mesh, R_OK))
        SKIP("no face models in build/models (scripts/fetch-face-models)");
    ml_model_t *m;
    if (ml_load(check_root_path("data/face.model", pmodel, sizeof pmodel), &m, err, sizeof err))
        SKIP("no face model: %s", err);
    facedet_t *fd;
    CHECK(facedet_open(det, mesh, &fd, err, sizeof err) == 0);
    uint32_t nv = ml_n_vertices(m), nt, nl;
    const uint32_t *tri = ml_triangles(m, &nt), *lm = ml_landmarks(m, &nl);
    float *w_id = calloc(ml_n_id(m), sizeof(float)), *v = malloc(sizeof(float) * 3 * nv);
    uint8_t *mat = malloc(nv);
    CHECK(w_id && v && mat && nl == 68);
    CHECK(ml_eval(m, w_id, NULL, v) == 0);
    CHECK(actor_vertex_materials(m, v, mat) == 0);
    float pivot[3] = {0, 0, 0};
    for (int i = 0; i < 68; i++)
        for (int d = 0; d < 3; d++)
            pivot[d] += v[3 * lm[i] + d] / 68;
    render_camera_t cam = render_camera_kinect(640, 480);
    render_t *r = render_create(&cam, err, sizeof err);
    CHECK(r);
    const float views[3][3] = {{0, 0, 0}, {15, -5, 3}, {-10, 8, -4}}; /* yaw, pitch, roll */
    for (int view = 0; view < 3; view++) {
        render_pose_t pose;
        corr_head_pose(pivot, views[view][0], views[view][1], views[view][2], 60,
                       pose.rotation, pose.translation);
        render_background_t bg = render_background_default();
        render_clear(r, &bg);
        render_mesh_t rm = {(int)nv, v, (int)nt, (const int32_t *)tri, NULL, NULL, mat, NULL,
                            RENDER_MAT_SKIN, 0};
        CHECK(render_draw_mesh(r, &rm, &pose, err, sizeof err) == 0);
        /* projected truth: right eye (subject's, image left), left eye, nose tip, mouth */
        float want[4][2] = {{0}}, uv[2];
        const int lo[4] = {36, 42, 30, 48}, hi[4] = {41, 47, 30, 67};
        for (int k = 0; k < 4; k++) {
            for (int i = lo[k]; i <= hi[k]; i++) {
                corr_project(pose.rotation, pose.translation, cam.fx, cam.fy, cam.cx, cam.cy,
                             v + 3 * lm[i], uv);
                want[k][0] += uv[0] / (float)(hi[k] - lo[k] + 1);
                want[k][1] += uv[1] / (float)(hi[k] - lo[k] + 1);
            }
        }
        facedet_box_t b;
        CHECK(facedet_detect(fd, render_rgb(r), 640, 480, &b, err, sizeof err) == 1);
        float worst = 0, mean_dx = 0, mean_dy = 0;
        for (int k = 0; k < 4; k++) {
            float e = hypotf(b.kp[k][0] - want[k][0], b.kp[k][1] - want[k][1]);
            worst = fmaxf(worst, e);
            mean_dx += (b.kp[k][0] - want[k][0]) / 4;
            mean_dy += (b.kp[k][1] - want[k][1]) / 4;
            CHECK(want[k][0] > b.x0 && want[k][0] < b.x1 && want[k][1] > b.y0 &&
                  want[k][1] < b.y1);
        }
        float eyes = hypotf(want[1][0] - want[0][0], want[1][1] - want[0][1]);
        printf("  view %d: box %.0f..%.0f x %.0f..%.0f, keypoints vs projected landmarks: "
               "worst %.1f px, mean offset (%.1f, %.1f) px (eye distance %.0f px)\n", view,
               (double)b.x0, (double)b.x1, (double)b.y0, (double)b.y1, (double)worst,
               (double)mean_dx, (double)mean_dy, (double)eyes);
        CHECK(eyes > 40);
        CHECK(worst < 14);
        CHECK(fabsf(mean_dx) < 10 && fabsf(mean_dy) < 10); /* no shift of the whole set */
    }
    render_destroy(r);
    facedet_close(fd);
    free(w_id), free(v), free(mat);
    ml_free(m);
}

int main(void)
{
    RUN(test_keypoints_on_rendered_landmarks);
    CHECK_EXIT();
}

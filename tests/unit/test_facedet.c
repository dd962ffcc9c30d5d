/* lib/facedet on real faces: frames of a GRID clip (../shared/av-real) through the detector,
 * the mesh and the tracker. Plausibility, not ground truth: the face is found with score > 0.5,
 * its box lies inside the 360x288 image and is 60..250 px wide; the mesh's eyes lie above the
 * nose, above the lips, above the chin, with the subject's right eye on the image's left.
 * Skips (PASS ... skipped) when the models or the clip are absent. */
#include <math.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "facedet/facedet.h"
#include "media/media.h"

static char err[1024];

static const char *root(void)
{
    const char *r = getenv("AVFACE_ROOT");
    return r ? r : ".";
}

static facedet_t *open_models(const char *test)
{
    char det[1024], mesh[1024];
    snprintf(det, sizeof det, "%s/build/models/face_detection_short_range.tflite", root());
    snprintf(mesh, sizeof mesh, "%s/build/models/face_landmark.tflite", root());
    if (access(det, R_OK) || access(mesh, R_OK)) {
        printf("PASS %s skipped: no models in %s/build/models (run scripts/fetch-face-models)\n",
               test, root());
        return NULL;
    }
    facedet_t *fd = NULL;
    if (facedet_open(det, mesh, &fd, err, sizeof err)) {
        printf("  facedet_open: %s\n", err);
        check_case_failed = 1;
        return NULL;
    }
    return fd;
}

/* Frames first..first+n-1 of the GRID clip into *rgb (n frames, caller frees). */
static int grid_frames(const char *test, int first, int n, uint8_t **rgb, int *w, int *h)
{
    char p[1024];
    snprintf(p, sizeof p, "%s/../shared/av-real/bbaf2n.mpg", root());
    if (access(p, R_OK))
        snprintf(p, sizeof p, "/work/shared/av-real/bbaf2n.mpg");
    if (access(p, R_OK)) {
        printf("PASS %s skipped: no GRID clip (../shared/av-real/bbaf2n.mpg)\n", test);
        return 0;
    }
    media_opts_t mo = {.want_video = 1};
    media_t *m = media_open(p, &mo, err, sizeof err);
    if (!m) {
        printf("  %s\n", err);
        check_case_failed = 1;
        return 0;
    }
    media_info_t info;
    media_get_info(m, &info);
    *w = info.width;
    *h = info.height;
    size_t fsz = (size_t)*w * *h * 3;
    *rgb = malloc(fsz * (size_t)n);
    int got = 0;
    media_video_t f;
    for (int i = 0; i < first + n; i++) {
        /* the picture is the handle's: the wanted ones are copied out, all of the stated size */
        if (media_video_next(m, &f, err, sizeof err) != 1 || f.width != *w || f.height != *h)
            break;
        if (i >= first)
            memcpy(*rgb + fsz * (size_t)got++, f.rgb, fsz);
    }
    media_close(m);
    if (got != n) {
        printf("  clip has fewer than %d frames\n", first + n);
        free(*rgb);
        check_case_failed = 1;
        return 0;
    }
    return 1;
}

static void test_open_missing(void)
{
    facedet_t *fd = (facedet_t *)err;
    CHECK(facedet_open("/nonexistent/det.tflite", "/nonexistent/mesh.tflite", &fd, err,
                       sizeof err) == FACEDET_EIO);
    CHECK(fd == NULL && strstr(err, "/nonexistent/det.tflite"));
}

static void test_roi_from_box(void)
{
    facedet_box_t b = {100, 50, 180, 150, 0.9f, {{120, 80}, {160, 80}, {140, 100}, {140, 130},
                                                 {100, 90}, {180, 90}}};
    facedet_roi_t r;
    facedet_roi_from_box(&b, &r);
    CHECK_NEAR(r.cx, 140, 1e-4);
    CHECK_NEAR(r.cy, 100, 1e-4);
    CHECK_NEAR(r.size, 150, 1e-4); /* 1.5 x the longer side (100) */
    CHECK_NEAR(r.angle, 0, 1e-6);
    b.kp[1][1] = 120; /* left eye 40 px lower: the crop turns by 45 degrees */
    facedet_roi_from_box(&b, &r);
    CHECK_NEAR(r.angle, M_PI / 4, 1e-5);
}

static void check_face_order(const facedet_mesh_t *m)
{
    const float(*p)[3] = m->pts;
    float eyes = (p[FACEDET_MESH_RIGHT_EYE_OUTER][1] + p[FACEDET_MESH_LEFT_EYE_OUTER][1]) / 2;
    CHECK(p[FACEDET_MESH_RIGHT_EYE_OUTER][0] < p[FACEDET_MESH_LEFT_EYE_OUTER][0]);
    CHECK(p[FACEDET_MESH_FOREHEAD][1] < eyes);
    CHECK(eyes < p[FACEDET_MESH_NOSE_TIP][1]);
    CHECK(p[FACEDET_MESH_NOSE_TIP][1] < p[FACEDET_MESH_UPPER_LIP][1]);
    CHECK(p[FACEDET_MESH_UPPER_LIP][1] <= p[FACEDET_MESH_LOWER_LIP][1]);
    CHECK(p[FACEDET_MESH_LOWER_LIP][1] < p[FACEDET_MESH_CHIN][1]);
    CHECK(p[FACEDET_MESH_MOUTH_RIGHT][0] < p[FACEDET_MESH_MOUTH_LEFT][0]);
}

static void test_grid_frame(void)
{
    facedet_t *fd = open_models("test_grid_frame");
    if (!fd)
        return;
    uint8_t *rgb;
    int w, h;
    if (!grid_frames("test_grid_frame", 30, 1, &rgb, &w, &h)) {
        facedet_close(fd);
        return;
    }
    facedet_box_t b;
    int found = facedet_detect(fd, rgb, w, h, &b, err, sizeof err);
    facedet_mesh_t m;
    facedet_roi_t roi;
    int mesh_rc = -1;
    if (found == 1) {
        facedet_roi_from_box(&b, &roi);
        mesh_rc = facedet_mesh(fd, rgb, w, h, &roi, &m, err, sizeof err);
    }
    free(rgb);
    facedet_close(fd);
    CHECK(found == 1);
    printf("  box %.1f %.1f %.1f %.1f score %.3f, presence %.3f\n", b.x0, b.y0, b.x1, b.y1,
           b.score, mesh_rc ? -1.0 : m.presence);
    CHECK(b.score > 0.5f && b.score <= 1);
    CHECK(b.x0 >= 0 && b.y0 >= 0 && b.x1 <= w && b.y1 <= h);
    CHECK(b.x1 - b.x0 >= 60 && b.x1 - b.x0 <= 250);
    CHECK(b.y1 - b.y0 >= 60 && b.y1 - b.y0 <= 250);
    CHECK(b.kp[0][0] < b.kp[1][0] && b.kp[0][1] < b.kp[3][1] && b.kp[2][1] < b.kp[3][1]);
    CHECK(mesh_rc == FACEDET_OK);
    CHECK(m.presence > 0.5f);
    check_face_order(&m);
    /* The mesh lies on the detected face: the eye corners in the box. */
    for (int k = 0; k < 2; k++) {
        const float *e = m.pts[k ? FACEDET_MESH_LEFT_EYE_OUTER : FACEDET_MESH_RIGHT_EYE_OUTER];
        CHECK(e[0] > b.x0 - 10 && e[0] < b.x1 + 10 && e[1] > b.y0 && e[1] < b.y1);
    }
}

/* Twenty-five frames: one detection, then the mesh follows the face on its own. */
static void test_grid_tracking(void)
{
    facedet_t *fd = open_models("test_grid_tracking");
    if (!fd)
        return;
    uint8_t *rgb;
    int w, h, n = 25;
    if (!grid_frames("test_grid_tracking", 0, n, &rgb, &w, &h)) {
        facedet_close(fd);
        return;
    }
    facedet_track_t t;
    facedet_track_reset(&t);
    int found = 0, detections = 0, bad_order = 0;
    for (int i = 0; i < n; i++) {
        facedet_result_t r;
        int rc = facedet_track(fd, &t, rgb + (size_t)i * w * h * 3, w, h, &r, err, sizeof err);
        found += rc == 1;
        detections += r.detected;
        if (rc == 1) {
            const float(*p)[3] = r.mesh.pts;
            bad_order += !(p[FACEDET_MESH_RIGHT_EYE_OUTER][1] < p[FACEDET_MESH_NOSE_TIP][1] &&
                           p[FACEDET_MESH_NOSE_TIP][1] < p[FACEDET_MESH_CHIN][1]);
        }
    }
    /* A uniform grey frame has no face: the tracker lets go. */
    memset(rgb, 128, (size_t)w * h * 3);
    facedet_result_t r;
    int lost = facedet_track(fd, &t, rgb, w, h, &r, err, sizeof err);
    free(rgb);
    facedet_close(fd);
    printf("  %d/%d frames found, %d detections\n", found, n, detections);
    CHECK(found == n);
    CHECK(detections == 1);
    CHECK(bad_order == 0);
    CHECK(lost == 0 && !r.found && r.detected && !t.tracking);
}

int main(void)
{
    RUN(test_open_missing);
    RUN(test_roi_from_box);
    RUN(test_grid_frame);
    RUN(test_grid_tracking);
    CHECK_EXIT();
}

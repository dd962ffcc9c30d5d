/* lib/correspond and data/face-mediapipe.map: the committed map loads, fits data/face.model,
 * covers the 468 points with valid triangles and vertices; damaged maps are refused; and on a
 * fresh render (an identity, expression and pose that bin/mlcorrespond did not use) the mapped
 * points reproject onto the detector's points: median < 2 px and 90th percentile < 4.5 px at
 * 640x480 over the points visible in the render, and < 8 px at most for the points the map
 * does not flag as outline points (err_px <= 10). Measured when written: median 1.41 px,
 * 90th percentile 2.49 px over 448 visible points, 5.95 px at most over the 437 unflagged ones;
 * the 11 outline points, which the detector slides along the silhouette, reach 36 px.
 * The render test skips (PASS ... skipped) when the face models are absent (offline). */
#include <math.h>
#include <string.h>
#include <unistd.h>

#include "actor/appearance.h"
#include "check.h"
#include "correspond/correspond.h"
#include "facedet/facedet.h"
#include "model/model.h"
#include "render/render.h"
#include "util/rng.h"

static char err[1024];

static const char *root(void)
{
    const char *r = getenv("AVFACE_ROOT");
    return r ? r : ".";
}

static const char *path_in_root(const char *rel)
{
    static char p[4][1024];
    static int k;
    k = (k + 1) % 4;
    snprintf(p[k], sizeof p[k], "%s/%s", root(), rel);
    return p[k];
}

static char *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    char *buf = malloc(CORR_MAX_FILE + 1);
    *len = buf ? fread(buf, 1, CORR_MAX_FILE + 1, f) : 0;
    fclose(f);
    return buf;
}

static void test_closest_on_triangle(void)
{
    const float a[3] = {0, 0, 0}, b[3] = {2, 0, 0}, c[3] = {0, 2, 0};
    float bary[3];
    const float above[3] = {0.5f, 0.5f, 3};
    CHECK_NEAR(corr_closest_on_triangle(above, a, b, c, bary), 9, 1e-5);
    CHECK_NEAR(bary[0], 0.5, 1e-6);
    CHECK_NEAR(bary[1], 0.25, 1e-6);
    CHECK_NEAR(bary[2], 0.25, 1e-6);
    const float beyond_b[3] = {3, -1, 0}; /* nearest: corner b */
    CHECK_NEAR(corr_closest_on_triangle(beyond_b, a, b, c, bary), 2, 1e-5);
    CHECK_NEAR(bary[1], 1, 1e-6);
    const float past_hyp[3] = {2, 2, 0}; /* nearest: the middle of edge b-c */
    CHECK_NEAR(corr_closest_on_triangle(past_hyp, a, b, c, bary), 2, 1e-5);
    CHECK_NEAR(bary[1], 0.5, 1e-6);
    CHECK_NEAR(bary[2], 0.5, 1e-6);
    const float degenerate_c[3] = {1, 0, 0}; /* a line: still the nearest point on it */
    const float q[3] = {1.5f, 1, 0};
    CHECK_NEAR(corr_closest_on_triangle(q, a, b, degenerate_c, bary), 1, 1e-5);
    CHECK_NEAR(bary[0] + bary[1] + bary[2], 1, 1e-6);
}

static void test_map_loads_and_fits_model(void)
{
    static corr_map_t map;
    int rc = corr_load(path_in_root("data/face-mediapipe.map"), &map, err, sizeof err);
    if (rc)
        printf("  %s\n", err);
    CHECK(rc == CORR_OK);
    ml_model_t *m;
    rc = ml_load(path_in_root("data/face.model"), &m, err, sizeof err);
    if (rc)
        printf("  %s\n", err);
    CHECK(rc == 0);
    uint32_t nt, nl;
    const uint32_t *tri = ml_triangles(m, &nt);
    rc = corr_check_model(&map, ml_n_vertices(m), tri, nt, err, sizeof err);
    if (rc)
        printf("  %s\n", err);
    CHECK(rc == CORR_OK);
    uint8_t *face = malloc(ml_n_vertices(m));
    CHECK(face && ml_region_mask(m, (uint32_t)ml_region_index(m, "face"), face) == 0);
    int on_face = 0, distinct_ibug = 0;
    for (int i = 0; i < CORR_N_POINTS; i++) {
        const corr_point_t *p = &map.point[i];
        CHECK(p->triangle < nt && p->vertex < ml_n_vertices(m) && p->views > 0);
        on_face += face[p->vertex];
    }
    CHECK(on_face == CORR_N_POINTS);
    /* The iBUG inner-lip and eye landmarks must each get their own point. */
    for (int i = 0; i < CORR_N_IBUG; i++) {
        int dup = 0;
        for (int j = 0; j < i; j++)
            dup |= map.ibug[j] == map.ibug[i];
        distinct_ibug += !dup;
    }
    CHECK(distinct_ibug >= 60);
    /* Known MediaPipe points land near the matching iBUG landmarks (nose tip 1 <-> 30, chin 152
     * <-> 8, right eye outer corner 33 <-> 36, mouth corners 61/291 <-> 48/54). */
    float *v = malloc(sizeof(float) * 3 * ml_n_vertices(m)), pts[CORR_N_POINTS * 3];
    CHECK(v && ml_eval(m, NULL, NULL, v) == 0);
    corr_eval(&map, v, tri, pts);
    const uint32_t *lm = ml_landmarks(m, &nl);
    const int pairs[][2] = {{1, 30}, {152, 8}, {33, 36}, {263, 45}, {61, 48}, {291, 54}};
    for (size_t k = 0; k < sizeof pairs / sizeof pairs[0]; k++) {
        const float *a = pts + 3 * pairs[k][0], *b = v + 3 * lm[pairs[k][1]];
        float d = sqrtf(powf(a[0] - b[0], 2) + powf(a[1] - b[1], 2) + powf(a[2] - b[2], 2));
        if (d > 1.0f)
            printf("  MediaPipe %d is %.2f cm from iBUG %d\n", pairs[k][0], (double)d, pairs[k][1]);
        CHECK(d <= 1.0f);
    }
    /* With the jaw open the inner lips part: iBUG 62 / 66 (upper / lower inner lip centre)
     * must come from MediaPipe's 13 / 14, not from one point between them. */
    float *wexp = calloc(ml_n_exp(m), sizeof(float));
    CHECK(wexp);
    wexp[ml_expr_index(m, "jawOpen")] = 0.3f;
    CHECK(ml_eval(m, NULL, wexp, v) == 0);
    corr_eval(&map, v, tri, pts);
    const int lips[][2] = {{13, 62}, {14, 66}};
    for (size_t k = 0; k < 2; k++) {
        const float *a = pts + 3 * lips[k][0], *b = v + 3 * lm[lips[k][1]];
        float d = sqrtf(powf(a[0] - b[0], 2) + powf(a[1] - b[1], 2) + powf(a[2] - b[2], 2));
        if (d > 0.5f)
            printf("  jaw open: MediaPipe %d is %.2f cm from iBUG %d\n", lips[k][0], (double)d,
                   lips[k][1]);
        CHECK(d <= 0.5f);
        CHECK(map.ibug[lips[k][1]] == (uint32_t)lips[k][0]);
    }
    free(wexp), free(v), free(face);
    ml_free(m);
}

static void test_damaged_maps_rejected(void)
{
    size_t len;
    char *buf = slurp(path_in_root("data/face-mediapipe.map"), &len);
    CHECK(buf && len > 1000);
    static corr_map_t map;
    CHECK(corr_parse(buf, len, &map, err, sizeof err) == CORR_OK);
    /* truncated anywhere */
    const size_t cuts[] = {0, 7, 40, len / 2, len - 20, len - 1};
    for (size_t k = 0; k < sizeof cuts / sizeof cuts[0]; k++) {
        int rc = corr_parse(buf, cuts[k], &map, err, sizeof err);
        if (rc != CORR_EFORMAT)
            printf("  cut at %zu: rc %d\n", cuts[k], rc);
        CHECK(rc == CORR_EFORMAT);
    }
    /* one digit changed in a point line: the CRC line catches it */
    char *p = strstr(buf, "\np 200 ");
    CHECK(p);
    char *digit = p + 7, orig = *digit;
    *digit = orig == '1' ? '2' : '1';
    CHECK(corr_parse(buf, len, &map, err, sizeof err) == CORR_EFORMAT);
    CHECK(strstr(err, "CRC") != NULL);
    *digit = orig;
    /* not a map */
    CHECK(corr_parse("AVFMODEL\n", 9, &map, err, sizeof err) == CORR_EFORMAT);
    CHECK(corr_load(path_in_root("data/face.model"), &map, err, sizeof err) == CORR_EFORMAT);
    CHECK(corr_load(path_in_root("no/such.map"), &map, err, sizeof err) == CORR_EIO);
    /* a map for another topology loads but does not fit the model */
    CHECK(corr_parse(buf, len, &map, err, sizeof err) == CORR_OK);
    uint32_t tri[6] = {0, 1, 2, 2, 1, 3};
    CHECK(corr_check_model(&map, 4, tri, 2, err, sizeof err) == CORR_EMODEL);
    /* write -> parse round trip, and out-of-range values refused on write */
    char path[1024];
    snprintf(path, sizeof path, "/tmp/test_correspond_%d.map", (int)getpid());
    CHECK(corr_write(&map, path, err, sizeof err) == CORR_OK);
    static corr_map_t back;
    CHECK(corr_load(path, &back, err, sizeof err) == CORR_OK);
    CHECK(back.point[100].triangle == map.point[100].triangle);
    CHECK(back.ibug[30] == map.ibug[30]);
    map.point[3].triangle = map.model_triangles;
    CHECK(corr_write(&map, path, err, sizeof err) == CORR_EFORMAT);
    unlink(path);
    free(buf);
}

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

static void test_reprojection_on_fresh_render(void)
{
    const char *det = path_in_root("build/models/face_detection_short_range.tflite");
    const char *mesh = path_in_root("build/models/face_landmark.tflite");
    if (access(det, R_OK) || access(mesh, R_OK)) {
        printf("PASS test_reprojection_on_fresh_render skipped: no models in %s/build/models "
               "(run scripts/fetch-face-models)\n", root());
        return;
    }
    static corr_map_t map;
    CHECK(corr_load(path_in_root("data/face-mediapipe.map"), &map, err, sizeof err) == CORR_OK);
    ml_model_t *m;
    CHECK(ml_load(path_in_root("data/face.model"), &m, err, sizeof err) == 0);
    facedet_t *fd;
    int rc = facedet_open(det, mesh, &fd, err, sizeof err);
    if (rc)
        printf("  %s\n", err);
    CHECK(rc == 0);
    uint32_t nv = ml_n_vertices(m), nt, ni = ml_n_id(m), ne = ml_n_exp(m);
    const uint32_t *tri = ml_triangles(m, &nt);
    CHECK(corr_check_model(&map, nv, tri, nt, err, sizeof err) == CORR_OK);
    /* An identity from a seed stream mlcorrespond does not use, a little jaw and smile, and a
     * pose between its views (yaw 12, pitch -6, roll 4 degrees, 60 cm). */
    float *w_id = calloc(ni, sizeof(float)), *w_exp = calloc(ne, sizeof(float));
    float *neutral = malloc(sizeof(float) * 3 * nv), *v = malloc(sizeof(float) * 3 * nv);
    uint8_t *mat = malloc(nv), *face = malloc(nv);
    CHECK(w_id && w_exp && neutral && v && mat && face);
    rng_t rng;
    rng_seed(&rng, 424242);
    for (uint32_t k = 0; k < ni; k++)
        w_id[k] = (float)(0.7 * rng_normal(&rng));
    w_exp[ml_expr_index(m, "jawOpen")] = 0.15f;
    w_exp[ml_expr_index(m, "mouthSmile_L")] = 0.2f;
    CHECK(ml_eval(m, w_id, NULL, neutral) == 0 && ml_eval(m, w_id, w_exp, v) == 0);
    CHECK(actor_vertex_materials(m, neutral, mat) == 0);
    CHECK(ml_region_mask(m, (uint32_t)ml_region_index(m, "face"), face) == 0);
    float pivot[3] = {0, 0, 0};
    int nf = 0;
    for (uint32_t k = 0; k < nv; k++)
        if (face[k]) {
            for (int d = 0; d < 3; d++)
                pivot[d] += neutral[3 * k + d];
            nf++;
        }
    for (int d = 0; d < 3; d++)
        pivot[d] /= (float)nf;
    render_pose_t pose;
    corr_head_pose(pivot, 12, -6, 4, 60, pose.rotation, pose.translation);
    render_camera_t cam = render_camera_kinect(640, 480);
    render_t *r = render_create(&cam, err, sizeof err);
    CHECK(r);
    render_background_t bg = render_background_default();
    render_clear(r, &bg);
    render_mesh_t rm = {(int)nv, v, (int)nt, (const int32_t *)tri, NULL, NULL, mat, NULL,
                        RENDER_MAT_SKIN, 0};
    CHECK(render_draw_mesh(r, &rm, &pose, err, sizeof err) == 0);
    float *depth = malloc(sizeof(float) * 640 * 480);
    CHECK(depth);
    render_depth_cm(r, depth);
    facedet_track_t tr;
    facedet_result_t res;
    facedet_track_reset(&tr);
    CHECK(facedet_track(fd, &tr, render_rgb(r), 640, 480, &res, err, sizeof err) == 1);
    CHECK(facedet_track(fd, &tr, render_rgb(r), 640, 480, &res, err, sizeof err) == 1);
    float pts[CORR_N_POINTS * 3], e_vis[CORR_N_POINTS], e_all[CORR_N_POINTS], e_max_inner = 0;
    corr_eval(&map, v, tri, pts);
    int n_vis = 0, n_outline = 0;
    for (int k = 0; k < CORR_N_POINTS; k++) {
        float uv[2];
        float w = corr_project(pose.rotation, pose.translation, cam.fx, cam.fy, cam.cx, cam.cy,
                               pts + 3 * k, uv);
        float e = hypotf(uv[0] - res.mesh.pts[k][0], uv[1] - res.mesh.pts[k][1]);
        e_all[k] = e;
        int i = (int)floorf(uv[1]), j = (int)floorf(uv[0]);
        /* visible: the render's depth at the projection is this point's (not in front of it) */
        if (i >= 0 && j >= 0 && i < 480 && j < 640 && fabsf(depth[i * 640 + j] - w) < 0.5f) {
            e_vis[n_vis++] = e;
            /* points the map does not flag as outline points (err_px <= 10) stay close */
            if (map.point[k].err_px <= 10)
                e_max_inner = e > e_max_inner ? e : e_max_inner;
            else
                n_outline++;
        }
    }
    qsort(e_vis, (size_t)n_vis, sizeof(float), cmp_float);
    qsort(e_all, CORR_N_POINTS, sizeof(float), cmp_float);
    float med = e_vis[n_vis / 2], p90 = e_vis[(int)(0.9 * (n_vis - 1) + 0.5)];
    printf("  fresh render: %d of 468 points visible; reprojection median %.2f px, p90 %.2f px, "
           "max %.2f px (all 468: median %.2f, p90 %.2f)\n", n_vis, (double)med, (double)p90,
           (double)e_vis[n_vis - 1], (double)e_all[CORR_N_POINTS / 2],
           (double)e_all[(int)(0.9 * (CORR_N_POINTS - 1) + 0.5)]);
    printf("  fresh render: max %.2f px over the %d visible points with err_px <= 10 (%d outline "
           "points visible)\n", (double)e_max_inner, n_vis - n_outline, n_outline);
    CHECK(n_vis >= 400);
    CHECK(e_max_inner < 8);
    CHECK(med < 2.0f);
    CHECK(p90 < 4.5f);
    free(depth), free(w_id), free(w_exp), free(neutral), free(v), free(mat), free(face);
    render_destroy(r);
    facedet_close(fd);
    ml_free(m);
}

int main(void)
{
    RUN(test_closest_on_triangle);
    RUN(test_map_loads_and_fits_model);
    RUN(test_damaged_maps_rejected);
    RUN(test_reprojection_on_fresh_render);
    CHECK_EXIT();
}

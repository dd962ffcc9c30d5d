/* mlcorrespond: compute which face model surface point each of MediaPipe's 468 face-mesh points
 * is, by rendering the model in many views, running the real detector on each render and lifting
 * its points through the rendered depth onto the model (schemas/facemodel-mediapipe.md). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "actor/appearance.h"
#include "common/cli.h"
#include "common/face_model.h"
#include "correspond/build.h"
#include "correspond/correspond.h"
#include "facedet/facedet.h"
#include "image/image.h"
#include "model/model.h"
#include "render/render.h"
#include "util/quat.h"
#include "util/rng.h"

static const char usage[] =
    "mlcorrespond: map MediaPipe's 468 face-mesh points onto the face model via its renders.\n"
    "Usage: mlcorrespond [options] -o FILE.map\n"
    "  -o, --out FILE      the map to write (schemas/facemodel-mediapipe.md), e.g.\n"
    "                      data/face-mediapipe.map\n"
    "  -m, --model FILE    face model (default $AVFACE_ROOT/data/face.model)\n"
    "  --models DIR        face_detection_short_range.tflite and face_landmark.tflite\n"
    "                      (default $AVFACE_MODELS or build/models; scripts/fetch-face-models)\n"
    "  --identities N      identities rendered: the mean one and N-1 seeded ones (default 4)\n"
    "  --seed S            seed of those identities (default 1; weights ~ N(0, 0.7^2))\n"
    "  --distance CM       head distance from the camera (default 55)\n"
    "  --size WxH          image size (default 640x480; Kinect v1 intrinsics scaled)\n"
    "  --png-dir DIR       also write each render with the detected points (green) and the\n"
    "                      mapped points reprojected (red) as DIR/NNN.png\n"
    "  -q, --quiet         no summary on stderr\n"
    "  -h, --help          this text\n"
    "Views: every identity x {neutral, jawOpen 0.3, mouthSmile 0.4} x {frontal, yaw +-20,\n"
    "pitch +-10 degrees}. A point is lifted through the rendered depth onto the model's face\n"
    "region in a view unless it falls on the background, a depth edge or a grazing surface, or\n"
    "lands more than 1 cm from the face region; each lift is carried to the mean neutral mesh\n"
    "through the triangle it landed on, and the point's entry is the lift (or the robust median\n"
    "of the lifts) that reprojects best onto the detections. The summary (stderr) gives the\n"
    "views used, the per-point spread and the reprojection error (px) against the detector.\n"
    "Deterministic: the same model and detector give the same file. Exit 0, 1 on a data error\n"
    "(model or detector missing, face not found in most renders), 2 on a usage error.\n";

typedef struct {
    const char *out, *model, *models, *png_dir;
    int identities, quiet, width, height;
    long seed;
    double distance;
} options;

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.identities = 4;
    o.seed = 1;
    o.distance = 55;
    o.width = 640;
    o.height = 480;
    const char *value_opts = "-o --out -m --model --models --identities --seed --distance --size "
                             "--png-dir";
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
#define OPT(name) (!strcmp(a, name) && v && ++i)
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            fputs(usage, stdout);
            exit(EXIT_OK);
        } else if (!strcmp(a, "-q") || !strcmp(a, "--quiet")) {
            o.quiet = 1;
        } else if (OPT("-o") || OPT("--out")) {
            o.out = v;
        } else if (OPT("-m") || OPT("--model")) {
            o.model = v;
        } else if (OPT("--models")) {
            o.models = v;
        } else if (OPT("--png-dir")) {
            o.png_dir = v;
        } else if (OPT("--identities")) {
            o.identities = (int)cli_parse_long(a, v, 1, 100);
        } else if (OPT("--seed")) {
            o.seed = cli_parse_long(a, v, 0, 1L << 40);
        } else if (OPT("--distance")) {
            o.distance = cli_parse_double(a, v, 20, 300);
        } else if (OPT("--size")) {
            int w, h;
            char tail;
            if (sscanf(v, "%dx%d%c", &w, &h, &tail) != 2 || w < 64 || h < 64 || w > 4096 ||
                h > 4096)
                cli_usage_error("--size '%s': want WxH, each 64..4096 (e.g. 640x480)", v);
            o.width = w, o.height = h;
        } else if (a[0] == '-') {
            cli_bad_option(a, value_opts);
        } else {
            cli_usage_error("unexpected argument '%s' (the map goes to -o FILE)", a);
        }
#undef OPT
    }
    if (!o.out)
        cli_usage_error("no output given (-o data/face-mediapipe.map)");
    if (!o.models) {
        o.models = getenv("AVFACE_MODELS");
        if (!o.models || !*o.models)
            o.models = "build/models";
    }
    return o;
}


static void *xmalloc(size_t n)
{
    void *p = malloc(n ? n : 1);
    if (!p)
        cli_die(EXIT_RUNTIME, "out of memory (%zu bytes)", n);
    return p;
}

static const char *const expr_label[] = {"neutral", "jawOpen 0.3", "mouthSmile 0.4"};
static const float pose_table[][2] = {{0, 0}, {20, 0}, {-20, 0}, {0, 10}, {0, -10}};

/* Expression weights for expression number e. */
static void set_expression(const ml_model_t *m, int e, float *w)
{
    memset(w, 0, ml_n_exp(m) * sizeof *w);
    if (e == 1) {
        int j = ml_expr_index(m, "jawOpen");
        if (j >= 0)
            w[j] = 0.3f;
    } else if (e == 2) {
        int l = ml_expr_index(m, "mouthSmile_L"), r = ml_expr_index(m, "mouthSmile_R");
        if (l >= 0)
            w[l] = 0.4f;
        if (r >= 0)
            w[r] = 0.4f;
    }
}

static void dot(uint8_t *rgb, int w, int h, float x, float y, uint8_t r, uint8_t g, uint8_t b)
{
    int j = (int)floorf(x), i = (int)floorf(y);
    if (i < 0 || j < 0 || i >= h || j >= w)
        return;
    uint8_t *p = rgb + 3 * ((size_t)i * (size_t)w + (size_t)j);
    p[0] = r, p[1] = g, p[2] = b;
}

int main(int argc, char **argv)
{
    cli_init("mlcorrespond");
    options o = parse_cmdline(argc, argv);
    char err[1024];
    if (o.png_dir) {
        struct stat st;
        if (stat(o.png_dir, &st) || !S_ISDIR(st.st_mode))
            cli_die(EXIT_RUNTIME, "--png-dir '%s' is not a directory (create it first)",
                    o.png_dir);
    }
    const char *mpath;
    ml_model_t *m = cli_face_model(o.model, &mpath);
    char det[2048], mesh_path[2048];
    snprintf(det, sizeof det, "%s/face_detection_short_range.tflite", o.models);
    snprintf(mesh_path, sizeof mesh_path, "%s/face_landmark.tflite", o.models);
    facedet_t *fd;
    if (facedet_open(det, mesh_path, &fd, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s (--models DIR; scripts/fetch-face-models fetches them)", err);

    uint32_t NV = ml_n_vertices(m), NI = ml_n_id(m), NE = ml_n_exp(m), NT, NL;
    const uint32_t *tri = ml_triangles(m, &NT);
    const uint32_t *lm = ml_landmarks(m, &NL);
    int face_r = ml_region_index(m, "face");
    if (face_r < 0)
        cli_die(EXIT_RUNTIME, "the model '%s' has no 'face' region to map onto", mpath);
    if (NL != CORR_N_IBUG)
        cli_die(EXIT_RUNTIME, "the model '%s' has %u landmarks, not the %d iBUG ones", mpath, NL,
                CORR_N_IBUG);
    uint8_t *in_face = xmalloc(NV);
    ml_region_mask(m, (uint32_t)face_r, in_face);
    corr_face_tris_t ft;
    if (corr_face_tris_init(&ft, tri, NT, in_face))
        cli_die(EXIT_RUNTIME, "out of memory");

    float *canon = xmalloc(3 * sizeof(float) * NV), *verts = xmalloc(3 * sizeof(float) * NV);
    float *neutral = xmalloc(3 * sizeof(float) * NV), *w_exp = xmalloc((NE + 1) * sizeof(float));
    float *w_ids = xmalloc((size_t)o.identities * (NI + 1) * sizeof(float));
    uint8_t *mat = xmalloc(NV);
    if (ml_eval(m, NULL, NULL, canon))
        cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
    rng_t rng;
    rng_seed(&rng, (uint64_t)o.seed * 104729u + 3);
    for (int i = 0; i < o.identities; i++)
        for (uint32_t k = 0; k < NI; k++)
            w_ids[(size_t)i * NI + k] = i == 0 ? 0 : (float)(0.7 * rng_normal(&rng));

    render_camera_t cam = render_camera_kinect(o.width, o.height);
    const corr_camera_t ccam = {cam.fx, cam.fy, cam.cx, cam.cy};
    render_t *r = render_create(&cam, err, sizeof err);
    if (!r)
        cli_die(EXIT_RUNTIME, "%s", err);
    render_background_t bg = render_background_default();
    size_t npx = (size_t)o.width * (size_t)o.height;
    float *depth = xmalloc(npx * sizeof *depth);
    uint8_t *rgb = xmalloc(3 * npx);

    int n_expr = 3, n_pose = (int)(sizeof pose_table / sizeof pose_table[0]);
    int n_views = o.identities * n_expr * n_pose;
    corr_view_t *views = xmalloc((size_t)n_views * sizeof *views);
    /* Per view: the posed mesh (model coordinates), its depth, and the detection; per point
     * the lifts (surface point on the view's mesh, carried to the mean neutral mesh). */
    float *view_verts = xmalloc((size_t)n_views * 3 * NV * sizeof(float));
    uint16_t *view_depth = xmalloc((size_t)n_views * npx * sizeof(uint16_t));
    float *det_xy = xmalloc((size_t)n_views * CORR_N_POINTS * 2 * sizeof(float));
    corr_lift_t *samples = xmalloc((size_t)n_views * CORR_N_POINTS * sizeof *samples);
    int *n_samples = calloc(CORR_N_POINTS, sizeof(int));
    if (!n_samples)
        cli_die(EXIT_RUNTIME, "out of memory");
    int found_views = 0;
    long skipped[CORR_SKIP_KINDS] = {0};
    int v_i = 0;
    for (int id = 0; id < o.identities; id++) {
        const float *w_id = w_ids + (size_t)id * NI;
        if (ml_eval(m, w_id, NULL, neutral))
            cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
        if (actor_vertex_materials(m, neutral, mat))
            cli_die(EXIT_RUNTIME, "the model '%s' has no landmarks to place lips and brows", mpath);
        /* Turn the head about the centre of its face region. */
        float pivot[3] = {0, 0, 0};
        uint32_t nf = 0;
        for (uint32_t k = 0; k < NV; k++)
            if (in_face[k]) {
                for (int d = 0; d < 3; d++)
                    pivot[d] += neutral[3 * k + d];
                nf++;
            }
        for (int d = 0; d < 3; d++)
            pivot[d] /= (float)nf;
        for (int e = 0; e < n_expr; e++) {
            set_expression(m, e, w_exp);
            if (ml_eval(m, w_id, w_exp, verts))
                cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
            corr_face_tris_update(&ft, tri, verts);
            for (int p = 0; p < n_pose; p++, v_i++) {
                corr_view_t *vw = &views[v_i];
                vw->identity = id, vw->expression = e, vw->found = 0;
                vw->yaw = pose_table[p][0], vw->pitch = pose_table[p][1];
                memcpy(view_verts + (size_t)v_i * 3 * NV, verts, 3 * NV * sizeof(float));
                render_pose_t pose;
                corr_head_pose(pivot, vw->yaw, vw->pitch, 0, (float)o.distance, vw->q, vw->t);
                memcpy(pose.rotation, vw->q, sizeof vw->q);
                memcpy(pose.translation, vw->t, sizeof vw->t);
                render_clear(r, &bg);
                render_mesh_t rm = {(int)NV, verts, (int)NT, (const int32_t *)tri, NULL, NULL,
                                    mat, NULL, RENDER_MAT_SKIN, 0};
                if (render_draw_mesh(r, &rm, &pose, err, sizeof err))
                    cli_die(EXIT_RUNTIME, "%s", err);
                memcpy(rgb, render_rgb(r), 3 * npx);
                render_depth_cm(r, depth);
                render_depth_mm(r, view_depth + (size_t)v_i * npx);
                /* Detect, then run the mesh once more from its own ROI, as facemark does while
                 * tracking: these are the points a tracked face gets. */
                facedet_track_t tr;
                facedet_result_t res;
                facedet_track_reset(&tr);
                int f = facedet_track(fd, &tr, rgb, o.width, o.height, &res, err, sizeof err);
                if (f == 1)
                    f = facedet_track(fd, &tr, rgb, o.width, o.height, &res, err, sizeof err);
                if (f < 0)
                    cli_die(EXIT_RUNTIME, "view %d: %s", v_i, err);
                if (f != 1) {
                    cli_warn("view %d (identity %d, %s, yaw %g pitch %g): no face found", v_i,
                             id, expr_label[e], (double)vw->yaw, (double)vw->pitch);
                    continue;
                }
                vw->found = 1;
                found_views++;
                for (int k = 0; k < CORR_N_POINTS; k++) {
                    float *xy = det_xy + ((size_t)v_i * CORR_N_POINTS + k) * 2;
                    xy[0] = res.mesh.pts[k][0], xy[1] = res.mesh.pts[k][1];
                    corr_lift_t *s = &samples[(size_t)k * n_views + (size_t)n_samples[k]];
                    int why = corr_lift(xy, depth, o.width, o.height, (float)o.distance + 25,
                                        &ccam, vw, &ft, tri, verts, canon, s);
                    if (why != CORR_LIFTED) {
                        skipped[why]++;
                        continue;
                    }
                    s->view = v_i;
                    n_samples[k]++;
                }
            }
        }
    }
    if (found_views < n_views / 2)
        cli_die(EXIT_RUNTIME, "the detector found the face in only %d of %d renders: the renders "
                "are not face-like enough for this model", found_views, n_views);

    static corr_map_t map;
    map.model_vertices = NV;
    map.model_triangles = NT;
    map.topology_crc = corr_topology_crc(tri, NT);
    corr_face_tris_update(&ft, tri, canon);
    float *tmp = xmalloc((size_t)(n_views + 1) * sizeof(float));
    float *spreads = xmalloc(CORR_N_POINTS * sizeof(float));
    float *errs_in = xmalloc((size_t)n_views * CORR_N_POINTS * sizeof(float));
    float *errs_vis = xmalloc((size_t)n_views * CORR_N_POINTS * sizeof(float));
    size_t n_in = 0, n_vis = 0;
    int min_views = n_views, unseen = 0;
    for (int k = 0; k < CORR_N_POINTS; k++) {
        int n = n_samples[k];
        if (n == 0) {
            unseen++;
            continue;
        }
        const corr_lift_t *s = samples + (size_t)k * n_views;
        corr_lift_t best;
        if (corr_choose_point(s, n, views, view_verts, NV, tri, &ccam,
                              det_xy + (size_t)k * 2, CORR_N_POINTS * 2, &ft, canon, &best))
            cli_die(EXIT_RUNTIME, "out of memory");
        corr_point_t *cp = &map.point[k];
        corr_point_fill(cp, &best, s, n, canon, in_face, NV, tri);
        const uint32_t *tv = tri + 3 * (size_t)cp->triangle;
        spreads[k] = cp->spread_cm;
        min_views = n < min_views ? n : min_views;
        /* Reprojection: in the views that lifted the point, and in every view where the mapped
         * point is visible (the detector may slide a point there, e.g. along the silhouette). */
        for (int j = 0; j < n; j++)
            errs_in[n_in++] = corr_reproj_error(&best, &views[s[j].view],
                                           view_verts + (size_t)s[j].view * 3 * NV, tri, &ccam,
                                           det_xy + ((size_t)s[j].view * CORR_N_POINTS + k) * 2,
                                           NULL);
        int nk = 0;
        for (int vi = 0; vi < n_views; vi++) {
            if (!views[vi].found)
                continue;
            float w;
            float e = corr_reproj_error(&best, &views[vi], view_verts + (size_t)vi * 3 * NV, tri, &ccam,
                                   det_xy + ((size_t)vi * CORR_N_POINTS + k) * 2, &w);
            float uv[2];
            const float *vv = view_verts + (size_t)vi * 3 * NV;
            float pp[3];
            for (int d = 0; d < 3; d++)
                pp[d] = cp->bary[0] * vv[3 * tv[0] + d] + cp->bary[1] * vv[3 * tv[1] + d] +
                        cp->bary[2] * vv[3 * tv[2] + d];
            corr_project(views[vi].q, views[vi].t, cam.fx, cam.fy, cam.cx, cam.cy, pp, uv);
            int i = (int)floorf(uv[1]), jj = (int)floorf(uv[0]);
            if (i < 0 || jj < 0 || i >= o.height || jj >= o.width)
                continue;
            uint16_t dmm = view_depth[(size_t)vi * npx + (size_t)i * o.width + jj];
            if (!dmm || fabsf(dmm / 10.0f - w) > 0.5f)
                continue;
            errs_vis[n_vis++] = e;
            tmp[nk++] = e;
        }
        cp->err_px = nk ? corr_quantile(tmp, (size_t)nk, 0.9) : 0;
    }
    if (unseen)
        cli_die(EXIT_RUNTIME, "%d of the %d points were never lifted onto the face in %d views "
                "(more poses or identities may help)", unseen, CORR_N_POINTS, found_views);

    /* iBUG-68: each landmark vertex gets its own mapped point (corr_assign_ibug). */
    float *mapped = xmalloc(CORR_N_POINTS * 3 * sizeof(float));
    float *mapped_open = xmalloc(CORR_N_POINTS * 3 * sizeof(float));
    corr_eval(&map, canon, tri, mapped);
    set_expression(m, 1, w_exp);
    if (ml_eval(m, NULL, w_exp, verts))
        cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
    corr_eval(&map, verts, tri, mapped_open);
    if (corr_assign_ibug(&map, lm, mapped, canon, mapped_open, verts))
        cli_die(EXIT_RUNTIME, "cannot assign the iBUG landmarks: the mapped points are not finite");
    free(mapped_open);
    if (corr_write(&map, o.out, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);

    if (o.png_dir) {
        float *pts = xmalloc(CORR_N_POINTS * 3 * sizeof(float));
        for (int vi = 0; vi < n_views; vi++) {
            const corr_view_t *vw = &views[vi];
            const float *vv = view_verts + (size_t)vi * 3 * NV;
            if (ml_eval(m, w_ids + (size_t)vw->identity * NI, NULL, neutral) ||
                actor_vertex_materials(m, neutral, mat))
                cli_die(EXIT_RUNTIME, "cannot derive the materials");
            render_pose_t pose = {{vw->q[0], vw->q[1], vw->q[2], vw->q[3]},
                                  {vw->t[0], vw->t[1], vw->t[2]}};
            render_clear(r, &bg);
            render_mesh_t rm = {(int)NV, vv, (int)NT, (const int32_t *)tri, NULL, NULL, mat,
                                NULL, RENDER_MAT_SKIN, 0};
            if (render_draw_mesh(r, &rm, &pose, err, sizeof err))
                cli_die(EXIT_RUNTIME, "%s", err);
            memcpy(rgb, render_rgb(r), 3 * npx);
            corr_eval(&map, vv, tri, pts);
            const float *dxy = det_xy + (size_t)vi * CORR_N_POINTS * 2;
            for (int k = 0; k < CORR_N_POINTS; k++) {
                float uv[2];
                corr_project(vw->q, vw->t, cam.fx, cam.fy, cam.cx, cam.cy, pts + 3 * k, uv);
                if (vw->found)
                    dot(rgb, o.width, o.height, dxy[2 * k], dxy[2 * k + 1], 0, 255, 0);
                dot(rgb, o.width, o.height, uv[0], uv[1], 255, 0, 0);
            }
            char path[4096];
            snprintf(path, sizeof path, "%s/%03d.png", o.png_dir, vi);
            if (image_png_write_rgb(path, o.width, o.height, rgb, err, sizeof err))
                cli_die(EXIT_RUNTIME, "%s", err);
        }
        free(pts);
    }
    if (!o.quiet) {
        float sp50 = corr_quantile(spreads, CORR_N_POINTS, 0.5), sp90 = corr_quantile(spreads, CORR_N_POINTS, 0.9);
        float spmax = spreads[CORR_N_POINTS - 1];
        float ib_max = 0;
        for (int l = 0; l < CORR_N_IBUG; l++)
            ib_max = map.ibug_dist_cm[l] > ib_max ? map.ibug_dist_cm[l] : ib_max;
        fprintf(stderr, "mlcorrespond: views %d, face found in %d; points 468, views per point "
                "min %d\n", n_views, found_views, min_views);
        fprintf(stderr, "mlcorrespond: lifts skipped: %ld outside image, %ld background, %ld depth "
                "edge, %ld grazing, %ld off the face region\n", skipped[CORR_SKIP_OUTSIDE],
                skipped[CORR_SKIP_BACKGROUND], skipped[CORR_SKIP_EDGE],
                skipped[CORR_SKIP_GRAZING], skipped[CORR_SKIP_FAR]);
        fprintf(stderr, "mlcorrespond: spread (cm, per point): median %.3f, p90 %.3f, max %.3f\n",
                (double)sp50, (double)sp90, (double)spmax);
        fprintf(stderr, "mlcorrespond: reprojection (px) in the views that lifted each point "
                "(%zu): median %.2f, p90 %.2f\n", n_in, (double)corr_quantile(errs_in, n_in, 0.5),
                (double)corr_quantile(errs_in, n_in, 0.9));
        fprintf(stderr, "mlcorrespond: reprojection (px) wherever the mapped point is visible "
                "(%zu): median %.2f, p90 %.2f\n", n_vis, (double)corr_quantile(errs_vis, n_vis, 0.5),
                (double)corr_quantile(errs_vis, n_vis, 0.9));
        fprintf(stderr, "mlcorrespond: iBUG-68 from mapped points: max distance %.3f cm\n",
                (double)ib_max);
        fprintf(stderr, "mlcorrespond: wrote %s\n", o.out);
    }
    facedet_close(fd);
    render_destroy(r);
    ml_free(m);
    corr_face_tris_free(&ft);
    free(in_face), free(canon), free(verts), free(neutral);
    free(w_exp), free(w_ids), free(mat), free(depth), free(rgb), free(views), free(det_xy);
    free(view_verts), free(view_depth), free(samples), free(n_samples), free(tmp);
    free(spreads), free(mapped), free(errs_in), free(errs_vis);
    return EXIT_OK;
}

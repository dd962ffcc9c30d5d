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
#include "common/opts.h"
#include "util/err.h"
#include "common/face_model.h"
#include "correspond/build.h"
#include "correspond/correspond.h"
#include "facedet/facedet.h"
#include "image/image.h"
#include "model/model.h"
#include "render/render.h"
#include "util/quat.h"
#include "util/rng.h"

typedef struct {
    const char *out, *model, *models, *png_dir;
    int identities, quiet, width, height, refine_lips;
    long seed;
    double distance;
} options;

static void size_opt(void *opts, const char *opt, const char *v)
{
    (void)opt;
    options *o = opts;
    int w, h;
    char why[256], q[64];
    if (cli_size_parse(v, 64, 4096, IMAGE_MAX_PIXELS, &w, &h, why, sizeof why))
        cli_usage_error("--size '%s': want WxH, each 64..4096 (e.g. 640x480): %s",
                        err_quote(v, strlen(v), q, sizeof q), why);
    o->width = w, o->height = h;
}

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("-o, --out", "FILE", CLI_STR, out, 0, 0,
        "the map to write (schemas/facemodel-mediapipe.md), e.g.\n"
        "data/face-mediapipe.map"),
    OPT("-m, --model", "FILE", CLI_STR, model, 0, 0,
        "face model (default $AVFACE_ROOT/data/face.model)"),
    OPT("--models", "DIR", CLI_STR, models, 0, 0,
        "face_detection_short_range.tflite and face_landmark.tflite\n"
        "(default $AVFACE_MODELS or build/models; scripts/fetch-face-models)"),
    OPT("--identities", "N", CLI_INT, identities, 1, 100,
        "identities rendered: the mean one and N-1 seeded ones (default 4)"),
    OPT("--seed", "S", CLI_LONG, seed, 0, (double)(1L << 40),
        "seed of those identities (default 1; weights ~ N(0, 0.7^2))"),
    OPT("--distance", "CM", CLI_DOUBLE, distance, 20, 300,
        "head distance from the camera (default 55)"),
    CLI_OPT_CALL("--size", "WxH", size_opt,
                 "image size (default 640x480; Kinect v1 intrinsics scaled)"),
    OPT("--png-dir", "DIR", CLI_STR, png_dir, 0, 0,
        "also write each render with the detected points (green) and the\n"
        "mapped points reprojected (red) as DIR/NNN.png"),
    OPT("--refine-lips", NULL, CLI_FLAG, refine_lips, 0, 0,
        "map the detector facemark --refine-lips runs: MediaPipe's attention\n"
        "mesh with its 80 refined lip points (face_landmark_with_attention.tflite;\n"
        "data/face-mediapipe-lips.map): they sit elsewhere on the lips than the\n"
        "plain mesh's, so they need a map of their own"),
    OPT("-q, --quiet", NULL, CLI_FLAG, quiet, 0, 0, "no summary on stderr"),
};
static const cli_cmd_t cmdline = {
    "mlcorrespond: map MediaPipe's 468 face-mesh points onto the face model via its renders.\n"
    "Usage: mlcorrespond [options] -o FILE.map\n",
    opt_table, CLI_NOPTS(opt_table), 22,
    "Views: every identity x {neutral, jawOpen 0.3, mouthSmile 0.4} x {frontal, yaw +-20,\n"
    "pitch +-10 degrees}. A point is lifted through the rendered depth onto the model's face\n"
    "region in a view unless it falls on the background, a depth edge or a grazing surface, or\n"
    "lands more than 1 cm from the face region; each lift is carried to the mean neutral mesh\n"
    "through the triangle it landed on, and the point's entry is the lift (or the robust median\n"
    "of the lifts) that reprojects best onto the detections. The summary (stderr) gives the\n"
    "views used, the per-point spread and the reprojection error (px) against the detector.\n"
    "Deterministic: the same model and detector give the same file. Exit 0, 1 on a data error\n"
    "(model or detector missing, face not found in most renders), 2 on a usage error.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.identities = 4;
    o.seed = 1;
    o.distance = 55;
    o.width = 640;
    o.height = 480;
    int pos[1];
    if (cli_opts_parse(&cmdline, argc, argv, &o, pos, 1))
        cli_usage_error("unexpected argument '%s' (the map goes to -o FILE)", argv[pos[0]]);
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

/* Everything the stages share: the model and its face region, the detector, the renderer, and
 * per view the posed mesh, its depth and the detection; per point the lifts (surface points on
 * a view's mesh, carried to the mean neutral mesh). */
typedef struct {
    const options *o;
    ml_model_t *m;
    const char *mpath;
    facedet_t *fd;
    uint32_t NV, NI, NE, NT, NL;
    const uint32_t *tri, *lm;
    uint8_t *in_face, *mat;
    corr_face_tris_t ft;
    float *canon, *verts, *neutral, *w_exp, *w_ids;
    render_camera_t cam;
    corr_camera_t ccam;
    render_t *r;
    render_background_t bg;
    size_t npx;
    float *depth;
    uint8_t *rgb;
    int n_expr, n_pose, n_views, found_views;
    corr_view_t *views;
    float *view_verts, *det_xy;
    uint16_t *view_depth;
    corr_lift_t *samples;
    int *n_samples;
    long skipped[CORR_SKIP_KINDS];
    /* point statistics for the summary */
    float *spreads, *errs_in, *errs_vis;
    size_t n_in, n_vis;
    int min_views;
} job_t;

/* Model, detector, renderer, the identities' weights and the per-view buffers. */
static void job_open(job_t *j, const options *o)
{
    char err[1024];
    j->o = o;
    j->m = cli_face_model(o->model, &j->mpath);
    char det[2048], mesh_path[2048];
    snprintf(det, sizeof det, "%s/face_detection_short_range.tflite", o->models);
    snprintf(mesh_path, sizeof mesh_path, "%s/%s", o->models,
             o->refine_lips ? "face_landmark_with_attention.tflite" : "face_landmark.tflite");
    if (facedet_open(det, mesh_path, &j->fd, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s (--models DIR; scripts/fetch-face-models fetches them)", err);
    if (o->refine_lips && facedet_set_refine_lips(j->fd, 1, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    ml_model_t *m = j->m;
    j->NV = ml_n_vertices(m), j->NI = ml_n_id(m), j->NE = ml_n_exp(m);
    j->tri = ml_triangles(m, &j->NT);
    j->lm = ml_landmarks(m, &j->NL);
    int face_r = ml_region_index(m, "face");
    if (face_r < 0)
        cli_die(EXIT_RUNTIME, "the model '%s' has no 'face' region to map onto", j->mpath);
    if (j->NL != CORR_N_IBUG)
        cli_die(EXIT_RUNTIME, "the model '%s' has %u landmarks, not the %d iBUG ones", j->mpath,
                j->NL, CORR_N_IBUG);
    const uint32_t NV = j->NV, NI = j->NI;
    j->in_face = xmalloc(NV);
    ml_region_mask(m, (uint32_t)face_r, j->in_face);
    if (corr_face_tris_init(&j->ft, j->tri, j->NT, j->in_face))
        cli_die(EXIT_RUNTIME, "out of memory");
    j->canon = xmalloc(3 * sizeof(float) * NV), j->verts = xmalloc(3 * sizeof(float) * NV);
    j->neutral = xmalloc(3 * sizeof(float) * NV);
    j->w_exp = xmalloc((j->NE + 1) * sizeof(float));
    j->w_ids = xmalloc((size_t)o->identities * (NI + 1) * sizeof(float));
    j->mat = xmalloc(NV);
    if (ml_eval(m, NULL, NULL, j->canon))
        cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
    rng_t rng;
    rng_seed(&rng, (uint64_t)o->seed * 104729u + 3);
    for (int i = 0; i < o->identities; i++)
        for (uint32_t k = 0; k < NI; k++)
            j->w_ids[(size_t)i * NI + k] = i == 0 ? 0 : (float)(0.7 * rng_normal(&rng));
    j->cam = render_camera_kinect(o->width, o->height);
    j->ccam = (corr_camera_t){j->cam.fx, j->cam.fy, j->cam.cx, j->cam.cy};
    if (!(j->r = render_create(&j->cam, err, sizeof err)))
        cli_die(EXIT_RUNTIME, "%s", err);
    j->bg = render_background_default();
    j->npx = (size_t)o->width * (size_t)o->height;
    j->depth = xmalloc(j->npx * sizeof *j->depth);
    j->rgb = xmalloc(3 * j->npx);
    j->n_expr = 3, j->n_pose = (int)(sizeof pose_table / sizeof pose_table[0]);
    j->n_views = o->identities * j->n_expr * j->n_pose;
    const size_t nv = (size_t)j->n_views;
    j->views = xmalloc(nv * sizeof *j->views);
    j->view_verts = xmalloc(nv * 3 * NV * sizeof(float));
    j->view_depth = xmalloc(nv * j->npx * sizeof(uint16_t));
    j->det_xy = xmalloc(nv * CORR_N_POINTS * 2 * sizeof(float));
    j->samples = xmalloc(nv * CORR_N_POINTS * sizeof *j->samples);
    j->n_samples = calloc(CORR_N_POINTS, sizeof(int));
    if (!j->n_samples)
        cli_die(EXIT_RUNTIME, "out of memory");
    j->spreads = xmalloc(CORR_N_POINTS * sizeof(float));
    j->errs_in = xmalloc(nv * CORR_N_POINTS * sizeof(float));
    j->errs_vis = xmalloc(nv * CORR_N_POINTS * sizeof(float));
}

static void job_close(job_t *j)
{
    facedet_close(j->fd);
    render_destroy(j->r);
    ml_free(j->m);
    corr_face_tris_free(&j->ft);
    free(j->in_face), free(j->canon), free(j->verts), free(j->neutral);
    free(j->w_exp), free(j->w_ids), free(j->mat), free(j->depth), free(j->rgb), free(j->views);
    free(j->det_xy), free(j->view_verts), free(j->view_depth), free(j->samples);
    free(j->n_samples), free(j->spreads), free(j->errs_in), free(j->errs_vis);
}

/* Render view v_i (the mesh in j->verts at the view's pose), detect the face as facemark does
 * while tracking, and lift each detected point through the depth (counting the skips). */
static void detect_and_lift(job_t *j, int v_i, int id, int e)
{
    const options *o = j->o;
    const uint32_t NV = j->NV;
    char err[1024];
    corr_view_t *vw = &j->views[v_i];
    memcpy(j->view_verts + (size_t)v_i * 3 * NV, j->verts, 3 * NV * sizeof(float));
    render_pose_t pose;
    memcpy(pose.rotation, vw->q, sizeof vw->q);
    memcpy(pose.translation, vw->t, sizeof vw->t);
    render_clear(j->r, &j->bg);
    render_mesh_t rm = {(int)NV, j->verts, (int)j->NT, (const int32_t *)j->tri, NULL, NULL,
                        j->mat, NULL, RENDER_MAT_SKIN, 0};
    if (render_draw_mesh(j->r, &rm, &pose, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    memcpy(j->rgb, render_rgb(j->r), 3 * j->npx);
    render_depth_cm(j->r, j->depth);
    render_depth_mm(j->r, j->view_depth + (size_t)v_i * j->npx);
    /* Detect, then run the mesh once more from its own ROI, as facemark does while
     * tracking: these are the points a tracked face gets. */
    facedet_track_t tr;
    facedet_result_t res;
    facedet_track_reset(&tr);
    int f = facedet_track(j->fd, &tr, j->rgb, o->width, o->height, &res, err, sizeof err);
    if (f == 1)
        f = facedet_track(j->fd, &tr, j->rgb, o->width, o->height, &res, err, sizeof err);
    if (f < 0)
        cli_die(EXIT_RUNTIME, "view %d: %s", v_i, err);
    if (f != 1) {
        cli_warn("view %d (identity %d, %s, yaw %g pitch %g): no face found", v_i, id,
                 expr_label[e], (double)vw->yaw, (double)vw->pitch);
        return;
    }
    vw->found = 1;
    j->found_views++;
    for (int k = 0; k < CORR_N_POINTS; k++) {
        float *xy = j->det_xy + ((size_t)v_i * CORR_N_POINTS + k) * 2;
        xy[0] = res.mesh.pts[k][0], xy[1] = res.mesh.pts[k][1];
        corr_lift_t *s = &j->samples[(size_t)k * j->n_views + (size_t)j->n_samples[k]];
        int why = corr_lift(xy, j->depth, o->width, o->height, (float)o->distance + 25, &j->ccam,
                            vw, &j->ft, j->tri, j->verts, j->canon, s);
        if (why != CORR_LIFTED) {
            j->skipped[why]++;
            continue;
        }
        s->view = v_i;
        j->n_samples[k]++;
    }
}

/* Every identity x expression x pose: render, detect, lift. */
static void render_views(job_t *j)
{
    const uint32_t NV = j->NV, NI = j->NI;
    int v_i = 0;
    for (int id = 0; id < j->o->identities; id++) {
        const float *w_id = j->w_ids + (size_t)id * NI;
        if (ml_eval(j->m, w_id, NULL, j->neutral))
            cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
        if (actor_vertex_materials(j->m, j->neutral, j->mat))
            cli_die(EXIT_RUNTIME, "the model '%s' has no landmarks to place lips and brows",
                    j->mpath);
        /* Turn the head about the centre of its face region. */
        float pivot[3] = {0, 0, 0};
        uint32_t nf = 0;
        for (uint32_t k = 0; k < NV; k++)
            if (j->in_face[k]) {
                for (int d = 0; d < 3; d++)
                    pivot[d] += j->neutral[3 * k + d];
                nf++;
            }
        for (int d = 0; d < 3; d++)
            pivot[d] /= (float)nf;
        for (int e = 0; e < j->n_expr; e++) {
            set_expression(j->m, e, j->w_exp);
            if (ml_eval(j->m, w_id, j->w_exp, j->verts))
                cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
            corr_face_tris_update(&j->ft, j->tri, j->verts);
            for (int p = 0; p < j->n_pose; p++, v_i++) {
                corr_view_t *vw = &j->views[v_i];
                vw->identity = id, vw->expression = e, vw->found = 0;
                vw->yaw = pose_table[p][0], vw->pitch = pose_table[p][1];
                corr_head_pose(pivot, vw->yaw, vw->pitch, 0, (float)j->o->distance, vw->q, vw->t);
                detect_and_lift(j, v_i, id, e);
            }
        }
    }
    if (j->found_views < j->n_views / 2)
        cli_die(EXIT_RUNTIME, "the detector found the face in only %d of %d renders: the renders "
                "are not face-like enough for this model", j->found_views, j->n_views);
}

/* Point k's reprojection errors: in the views that lifted it (into errs_in), and in every view
 * where the mapped point is visible (errs_vis; the detector may slide a point there, e.g.
 * along the silhouette); returns their 90th percentile over the visible views. */
static float reprojection(job_t *j, int k, const corr_lift_t *best, const corr_lift_t *s, int n,
                          const corr_point_t *cp, float *tmp)
{
    const uint32_t NV = j->NV;
    const render_camera_t *cam = &j->cam;
    for (int v = 0; v < n; v++)
        j->errs_in[j->n_in++] =
            corr_reproj_error(best, &j->views[s[v].view],
                              j->view_verts + (size_t)s[v].view * 3 * NV, j->tri, &j->ccam,
                              j->det_xy + ((size_t)s[v].view * CORR_N_POINTS + k) * 2, NULL);
    const uint32_t *tv = j->tri + 3 * (size_t)cp->triangle;
    int nk = 0;
    for (int vi = 0; vi < j->n_views; vi++) {
        if (!j->views[vi].found)
            continue;
        float w;
        const float *vv = j->view_verts + (size_t)vi * 3 * NV;
        float e = corr_reproj_error(best, &j->views[vi], vv, j->tri, &j->ccam,
                                    j->det_xy + ((size_t)vi * CORR_N_POINTS + k) * 2, &w);
        float uv[2], pp[3];
        for (int d = 0; d < 3; d++)
            pp[d] = cp->bary[0] * vv[3 * tv[0] + d] + cp->bary[1] * vv[3 * tv[1] + d] +
                    cp->bary[2] * vv[3 * tv[2] + d];
        corr_project(j->views[vi].q, j->views[vi].t, cam->fx, cam->fy, cam->cx, cam->cy, pp, uv);
        int i = (int)floorf(uv[1]), jj = (int)floorf(uv[0]);
        if (i < 0 || jj < 0 || i >= j->o->height || jj >= j->o->width)
            continue;
        uint16_t dmm = j->view_depth[(size_t)vi * j->npx + (size_t)i * j->o->width + jj];
        if (!dmm || fabsf(dmm / 10.0f - w) > 0.5f)
            continue;
        j->errs_vis[j->n_vis++] = e;
        tmp[nk++] = e;
    }
    return nk ? corr_quantile(tmp, (size_t)nk, 0.9) : 0;
}

/* Each point's entry from its lifts (corr_choose_point), then the iBUG-68 assignment. */
static void choose_points(job_t *j, corr_map_t *map)
{
    map->model_vertices = j->NV;
    map->model_triangles = j->NT;
    map->topology_crc = corr_topology_crc(j->tri, j->NT);
    corr_face_tris_update(&j->ft, j->tri, j->canon);
    float *tmp = xmalloc((size_t)(j->n_views + 1) * sizeof(float));
    int unseen = 0;
    j->min_views = j->n_views;
    for (int k = 0; k < CORR_N_POINTS; k++) {
        int n = j->n_samples[k];
        if (n == 0) {
            unseen++;
            continue;
        }
        const corr_lift_t *s = j->samples + (size_t)k * j->n_views;
        corr_lift_t best;
        if (corr_choose_point(s, n, j->views, j->view_verts, j->NV, j->tri, &j->ccam,
                              j->det_xy + (size_t)k * 2, CORR_N_POINTS * 2, &j->ft, j->canon,
                              &best))
            cli_die(EXIT_RUNTIME, "out of memory");
        corr_point_t *cp = &map->point[k];
        corr_point_fill(cp, &best, s, n, j->canon, j->in_face, j->NV, j->tri);
        j->spreads[k] = cp->spread_cm;
        j->min_views = n < j->min_views ? n : j->min_views;
        cp->err_px = reprojection(j, k, &best, s, n, cp, tmp);
    }
    free(tmp);
    if (unseen)
        cli_die(EXIT_RUNTIME, "%d of the %d points were never lifted onto the face in %d views "
                "(more poses or identities may help)", unseen, CORR_N_POINTS, j->found_views);

    /* iBUG-68: each landmark vertex gets its own mapped point (corr_assign_ibug). */
    float *mapped = xmalloc(CORR_N_POINTS * 3 * sizeof(float));
    float *mapped_open = xmalloc(CORR_N_POINTS * 3 * sizeof(float));
    corr_eval(map, j->canon, j->tri, mapped);
    set_expression(j->m, 1, j->w_exp);
    if (ml_eval(j->m, NULL, j->w_exp, j->verts))
        cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
    corr_eval(map, j->verts, j->tri, mapped_open);
    if (corr_assign_ibug(map, j->lm, mapped, j->canon, mapped_open, j->verts))
        cli_die(EXIT_RUNTIME, "cannot assign the iBUG landmarks: the mapped points are not finite");
    free(mapped_open);
    free(mapped);
}

/* --png-dir: each render with the detected points (green) and the mapped ones (red). */
static void write_view_pngs(job_t *j, const corr_map_t *map)
{
    const options *o = j->o;
    const uint32_t NV = j->NV;
    const render_camera_t *cam = &j->cam;
    char err[1024];
    float *pts = xmalloc(CORR_N_POINTS * 3 * sizeof(float));
    for (int vi = 0; vi < j->n_views; vi++) {
        const corr_view_t *vw = &j->views[vi];
        const float *vv = j->view_verts + (size_t)vi * 3 * NV;
        if (ml_eval(j->m, j->w_ids + (size_t)vw->identity * j->NI, NULL, j->neutral) ||
            actor_vertex_materials(j->m, j->neutral, j->mat))
            cli_die(EXIT_RUNTIME, "cannot derive the materials");
        render_pose_t pose = {{vw->q[0], vw->q[1], vw->q[2], vw->q[3]},
                              {vw->t[0], vw->t[1], vw->t[2]}};
        render_clear(j->r, &j->bg);
        render_mesh_t rm = {(int)NV, vv, (int)j->NT, (const int32_t *)j->tri, NULL, NULL, j->mat,
                            NULL, RENDER_MAT_SKIN, 0};
        if (render_draw_mesh(j->r, &rm, &pose, err, sizeof err))
            cli_die(EXIT_RUNTIME, "%s", err);
        memcpy(j->rgb, render_rgb(j->r), 3 * j->npx);
        corr_eval(map, vv, j->tri, pts);
        const float *dxy = j->det_xy + (size_t)vi * CORR_N_POINTS * 2;
        for (int k = 0; k < CORR_N_POINTS; k++) {
            float uv[2];
            corr_project(vw->q, vw->t, cam->fx, cam->fy, cam->cx, cam->cy, pts + 3 * k, uv);
            if (vw->found)
                dot(j->rgb, o->width, o->height, dxy[2 * k], dxy[2 * k + 1], 0, 255, 0);
            dot(j->rgb, o->width, o->height, uv[0], uv[1], 255, 0, 0);
        }
        char path[4096];
        snprintf(path, sizeof path, "%s/%03d.png", o->png_dir, vi);
        if (image_png_write_rgb(path, o->width, o->height, j->rgb, err, sizeof err))
            cli_die(EXIT_RUNTIME, "%s", err);
    }
    free(pts);
}

static void print_summary(const job_t *j, const corr_map_t *map)
{
    float sp50 = corr_quantile(j->spreads, CORR_N_POINTS, 0.5);
    float sp90 = corr_quantile(j->spreads, CORR_N_POINTS, 0.9);
    float spmax = j->spreads[CORR_N_POINTS - 1];
    float ib_max = 0;
    for (int l = 0; l < CORR_N_IBUG; l++)
        ib_max = map->ibug_dist_cm[l] > ib_max ? map->ibug_dist_cm[l] : ib_max;
    fprintf(stderr, "mlcorrespond: views %d, face found in %d; points 468, views per point "
            "min %d\n", j->n_views, j->found_views, j->min_views);
    fprintf(stderr, "mlcorrespond: lifts skipped: %ld outside image, %ld background, %ld depth "
            "edge, %ld grazing, %ld off the face region\n", j->skipped[CORR_SKIP_OUTSIDE],
            j->skipped[CORR_SKIP_BACKGROUND], j->skipped[CORR_SKIP_EDGE],
            j->skipped[CORR_SKIP_GRAZING], j->skipped[CORR_SKIP_FAR]);
    fprintf(stderr, "mlcorrespond: spread (cm, per point): median %.3f, p90 %.3f, max %.3f\n",
            (double)sp50, (double)sp90, (double)spmax);
    fprintf(stderr, "mlcorrespond: reprojection (px) in the views that lifted each point "
            "(%zu): median %.2f, p90 %.2f\n", j->n_in,
            (double)corr_quantile(j->errs_in, j->n_in, 0.5),
            (double)corr_quantile(j->errs_in, j->n_in, 0.9));
    fprintf(stderr, "mlcorrespond: reprojection (px) wherever the mapped point is visible "
            "(%zu): median %.2f, p90 %.2f\n", j->n_vis,
            (double)corr_quantile(j->errs_vis, j->n_vis, 0.5),
            (double)corr_quantile(j->errs_vis, j->n_vis, 0.9));
    fprintf(stderr, "mlcorrespond: iBUG-68 from mapped points: max distance %.3f cm\n",
            (double)ib_max);
    fprintf(stderr, "mlcorrespond: wrote %s\n", j->o->out);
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
    static job_t j;
    job_open(&j, &o);
    render_views(&j);
    static corr_map_t map;
    choose_points(&j, &map);
    if (corr_write(&map, o.out, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    if (o.png_dir)
        write_view_pngs(&j, &map);
    if (!o.quiet)
        print_summary(&j, &map);
    job_close(&j);
    return EXIT_OK;
}

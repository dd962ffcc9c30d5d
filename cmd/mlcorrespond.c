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

/* The face region's triangles with a bounding sphere each, for nearest-surface queries. */
typedef struct {
    uint32_t n, *tri;    /* indices into the model's triangle list */
    float *sphere;       /* centre x, y, z and radius per triangle, on the current mesh */
} face_tris_t;

static void face_tris_update(face_tris_t *ft, const uint32_t *tri, const float *v)
{
    for (uint32_t k = 0; k < ft->n; k++) {
        const uint32_t *t = tri + 3 * (size_t)ft->tri[k];
        float *s = ft->sphere + 4 * (size_t)k, r2 = 0;
        for (int d = 0; d < 3; d++)
            s[d] = (v[3 * t[0] + d] + v[3 * t[1] + d] + v[3 * t[2] + d]) / 3;
        for (int c = 0; c < 3; c++) {
            float dd = 0;
            for (int d = 0; d < 3; d++)
                dd += (v[3 * t[c] + d] - s[d]) * (v[3 * t[c] + d] - s[d]);
            r2 = dd > r2 ? dd : r2;
        }
        s[3] = sqrtf(r2);
    }
}

/* Nearest point on the face triangles to p: model triangle index, barycentrics; returns the
 * distance (cm). */
static float face_nearest(const face_tris_t *ft, const uint32_t *tri, const float *v,
                          const float p[3], uint32_t *tri_out, float bary[3])
{
    float best = INFINITY, b[3];
    for (uint32_t k = 0; k < ft->n; k++) {
        const float *s = ft->sphere + 4 * (size_t)k;
        float dx = p[0] - s[0], dy = p[1] - s[1], dz = p[2] - s[2];
        float lo = sqrtf(dx * dx + dy * dy + dz * dz) - s[3];
        if (lo > 0 && lo * lo >= best)
            continue;
        const uint32_t *t = tri + 3 * (size_t)ft->tri[k];
        float d2 = corr_closest_on_triangle(p, v + 3 * t[0], v + 3 * t[1], v + 3 * t[2], b);
        if (d2 < best) {
            best = d2;
            *tri_out = ft->tri[k];
            memcpy(bary, b, sizeof b);
        }
    }
    return sqrtf(best);
}

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* The q-quantile of n values (sorted in place). */
static float quantile(float *x, size_t n, double q)
{
    if (!n)
        return NAN;
    qsort(x, n, sizeof *x, cmp_float);
    size_t k = (size_t)floor(q * (double)(n - 1) + 0.5);
    return x[k];
}

typedef struct {
    int identity, expression, found;
    float yaw, pitch;
    float q[4], t[3]; /* the pose it was rendered with */
} view_t;

/* One lift of a point in one view: the surface point (model triangle, barycentrics) and its
 * position on the mean neutral mesh. */
typedef struct {
    int view;
    uint32_t tri;
    float bary[3];
    float pos[3];
} sample_t;

static float dist3(const float *a, const float *b)
{
    return sqrtf((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                 (a[2] - b[2]) * (a[2] - b[2]));
}

/* Pixel distance between surface point s, posed as in view vw on its mesh vv, and the
 * detection xy; *w (if not NULL) gets the point's distance along the optical axis. */
static float reproj_error(const sample_t *s, const view_t *vw, const float *vv,
                          const uint32_t *tri, const render_camera_t *cam, const float xy[2],
                          float *w)
{
    const uint32_t *tv = tri + 3 * (size_t)s->tri;
    float p[3], uv[2];
    for (int d = 0; d < 3; d++)
        p[d] = s->bary[0] * vv[3 * tv[0] + d] + s->bary[1] * vv[3 * tv[1] + d] +
               s->bary[2] * vv[3 * tv[2] + d];
    float ww = corr_project(vw->q, vw->t, cam->fx, cam->fy, cam->cx, cam->cy, p, uv);
    if (w)
        *w = ww;
    return hypotf(uv[0] - xy[0], uv[1] - xy[1]);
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
    face_tris_t ft = {0, xmalloc(NT * sizeof(uint32_t)), NULL};
    for (uint32_t k = 0; k < NT; k++)
        if (in_face[tri[3 * k]] && in_face[tri[3 * k + 1]] && in_face[tri[3 * k + 2]])
            ft.tri[ft.n++] = k;
    ft.sphere = xmalloc(4 * sizeof(float) * ft.n);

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
    render_t *r = render_create(&cam, err, sizeof err);
    if (!r)
        cli_die(EXIT_RUNTIME, "%s", err);
    render_background_t bg = render_background_default();
    size_t npx = (size_t)o.width * (size_t)o.height;
    float *depth = xmalloc(npx * sizeof *depth);
    uint8_t *rgb = xmalloc(3 * npx);

    int n_expr = 3, n_pose = (int)(sizeof pose_table / sizeof pose_table[0]);
    int n_views = o.identities * n_expr * n_pose;
    view_t *views = xmalloc((size_t)n_views * sizeof *views);
    /* Per view: the posed mesh (model coordinates), its depth, and the detection; per point
     * the lifts (surface point on the view's mesh, carried to the mean neutral mesh). */
    float *view_verts = xmalloc((size_t)n_views * 3 * NV * sizeof(float));
    uint16_t *view_depth = xmalloc((size_t)n_views * npx * sizeof(uint16_t));
    float *det_xy = xmalloc((size_t)n_views * CORR_N_POINTS * 2 * sizeof(float));
    sample_t *samples = xmalloc((size_t)n_views * CORR_N_POINTS * sizeof(sample_t));
    int *n_samples = calloc(CORR_N_POINTS, sizeof(int));
    if (!n_samples)
        cli_die(EXIT_RUNTIME, "out of memory");
    int found_views = 0;
    long skip_bg = 0, skip_edge = 0, skip_far = 0, skip_out = 0, skip_graze = 0;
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
            face_tris_update(&ft, tri, verts);
            for (int p = 0; p < n_pose; p++, v_i++) {
                view_t *vw = &views[v_i];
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
                float qinv[4] = {vw->q[0], -vw->q[1], -vw->q[2], -vw->q[3]};
                for (int k = 0; k < CORR_N_POINTS; k++) {
                    float x = res.mesh.pts[k][0], y = res.mesh.pts[k][1];
                    det_xy[((size_t)v_i * CORR_N_POINTS + k) * 2] = x;
                    det_xy[((size_t)v_i * CORR_N_POINTS + k) * 2 + 1] = y;
                    int j = (int)floorf(x), i = (int)floorf(y);
                    if (i < 2 || j < 2 || i >= o.height - 2 || j >= o.width - 2) {
                        skip_out++;
                        continue;
                    }
                    float w0 = depth[(size_t)i * o.width + j];
                    if (w0 <= 0 || w0 > o.distance + 25) {
                        skip_bg++;
                        continue;
                    }
                    /* A depth edge within 2 px: the point may belong to either side. */
                    float lo = w0, hi = w0;
                    int bg_near = 0;
                    for (int di = -2; di <= 2; di++)
                        for (int dj = -2; dj <= 2; dj++) {
                            float z = depth[(size_t)(i + di) * o.width + (j + dj)];
                            if (z <= 0 || z > o.distance + 25)
                                bg_near = 1;
                            lo = z < lo ? z : lo, hi = z > hi ? z : hi;
                        }
                    if (bg_near || hi - lo > 2.5f) {
                        skip_edge++;
                        continue;
                    }
                    float c[3] = {(x - cam.cx) * w0 / cam.fx, -(y - cam.cy) * w0 / cam.fy, -w0};
                    float dcam[3] = {c[0] - vw->t[0], c[1] - vw->t[1], c[2] - vw->t[2]}, pm[3];
                    quat_rotate(qinv, dcam, pm);
                    uint32_t t;
                    float b[3];
                    float dist = face_nearest(&ft, tri, verts, pm, &t, b);
                    if (dist > 1.0f) {
                        skip_far++;
                        continue;
                    }
                    const uint32_t *tv = tri + 3 * (size_t)t;
                    /* Grazing surface: the detector slides such points along the silhouette
                     * (like the iBUG jaw contour), so their lift is not the point itself. */
                    float e1[3], e2[3], nm[3], nc[3];
                    for (int d = 0; d < 3; d++) {
                        e1[d] = verts[3 * tv[1] + d] - verts[3 * tv[0] + d];
                        e2[d] = verts[3 * tv[2] + d] - verts[3 * tv[0] + d];
                    }
                    nm[0] = e1[1] * e2[2] - e1[2] * e2[1];
                    nm[1] = e1[2] * e2[0] - e1[0] * e2[2];
                    nm[2] = e1[0] * e2[1] - e1[1] * e2[0];
                    quat_rotate(vw->q, nm, nc);
                    float cosv = -(nc[0] * c[0] + nc[1] * c[1] + nc[2] * c[2]) /
                                 (sqrtf(nc[0] * nc[0] + nc[1] * nc[1] + nc[2] * nc[2]) *
                                      sqrtf(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) + 1e-20f);
                    if (cosv < 0.3f) {
                        skip_graze++;
                        continue;
                    }
                    sample_t *s = &samples[(size_t)k * n_views + (size_t)n_samples[k]++];
                    s->view = v_i;
                    s->tri = t;
                    memcpy(s->bary, b, sizeof b);
                    for (int d = 0; d < 3; d++)
                        s->pos[d] = b[0] * canon[3 * tv[0] + d] + b[1] * canon[3 * tv[1] + d] +
                                    b[2] * canon[3 * tv[2] + d];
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
    face_tris_update(&ft, tri, canon);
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
        sample_t *s = samples + (size_t)k * n_views;
        /* Candidates: every lift, and the component-wise median of the lifts near their medoid
         * (the lift nearest all others, which sits in the largest cluster when views
         * disagree) snapped to the face. The winner reprojects best onto the detections of the
         * views that lifted the point (mean squared error, each view capped at 4 px). */
        int medoid = 0;
        double best_sum = INFINITY;
        for (int a = 0; a < n; a++) {
            double sum = 0;
            for (int b = 0; b < n; b++)
                sum += dist3(s[a].pos, s[b].pos);
            if (sum < best_sum)
                best_sum = sum, medoid = a;
        }
        for (int j = 0; j < n; j++)
            tmp[j] = dist3(s[j].pos, s[medoid].pos);
        float radius = 3 * quantile(tmp, (size_t)n, 0.5);
        radius = radius < 0.3f ? 0.3f : radius;
        float med[3];
        for (int d = 0; d < 3; d++) {
            int m_in = 0;
            for (int j = 0; j < n; j++)
                if (dist3(s[j].pos, s[medoid].pos) <= radius)
                    tmp[m_in++] = s[j].pos[d];
            med[d] = quantile(tmp, (size_t)m_in, 0.5);
        }
        sample_t cand_med;
        face_nearest(&ft, tri, canon, med, &cand_med.tri, cand_med.bary);
        double best_score = INFINITY;
        const sample_t *best = &cand_med;
        for (int c = -1; c < n; c++) {
            const sample_t *cs = c < 0 ? &cand_med : &s[c];
            double score = 0;
            for (int j = 0; j < n; j++) {
                float e = reproj_error(cs, &views[s[j].view], view_verts + (size_t)s[j].view * 3 * NV,
                                       tri, &cam, det_xy + ((size_t)s[j].view * CORR_N_POINTS + k) * 2, NULL);
                e = e < 4 ? e : 4;
                score += (double)e * e;
            }
            if (score < best_score)
                best_score = score, best = cs;
        }
        corr_point_t *cp = &map.point[k];
        cp->triangle = best->tri;
        memcpy(cp->bary, best->bary, sizeof cp->bary);
        float sp[3];
        const uint32_t *tv = tri + 3 * (size_t)cp->triangle;
        for (int d = 0; d < 3; d++)
            sp[d] = cp->bary[0] * canon[3 * tv[0] + d] + cp->bary[1] * canon[3 * tv[1] + d] +
                    cp->bary[2] * canon[3 * tv[2] + d];
        float bestv = INFINITY;
        for (uint32_t v = 0; v < NV; v++)
            if (in_face[v]) {
                float dd = dist3(canon + 3 * v, sp);
                if (dd < bestv)
                    bestv = dd, cp->vertex = v;
            }
        for (int j = 0; j < n; j++)
            tmp[j] = dist3(s[j].pos, sp);
        cp->spread_cm = quantile(tmp, (size_t)n, 0.5);
        cp->views = (uint32_t)n;
        spreads[k] = cp->spread_cm;
        min_views = n < min_views ? n : min_views;
        /* Reprojection: in the views that lifted the point, and in every view where the mapped
         * point is visible (the detector may slide a point there, e.g. along the silhouette). */
        for (int j = 0; j < n; j++)
            errs_in[n_in++] = reproj_error(best, &views[s[j].view],
                                           view_verts + (size_t)s[j].view * 3 * NV, tri, &cam,
                                           det_xy + ((size_t)s[j].view * CORR_N_POINTS + k) * 2,
                                           NULL);
        int nk = 0;
        for (int vi = 0; vi < n_views; vi++) {
            if (!views[vi].found)
                continue;
            float w;
            float e = reproj_error(best, &views[vi], view_verts + (size_t)vi * 3 * NV, tri, &cam,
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
        cp->err_px = nk ? quantile(tmp, (size_t)nk, 0.9) : 0;
    }
    if (unseen)
        cli_die(EXIT_RUNTIME, "%d of the %d points were never lifted onto the face in %d views "
                "(more poses or identities may help)", unseen, CORR_N_POINTS, found_views);

    /* iBUG-68: each landmark vertex gets its own mapped point, nearest first (greedy over all
     * pairs). Distances are summed over the mean neutral mesh and the same with the jaw open,
     * which tells the upper inner lip from the lower one (they touch when the mouth is closed). */
    float *mapped = xmalloc(CORR_N_POINTS * 3 * sizeof(float));
    float *mapped_open = xmalloc(CORR_N_POINTS * 3 * sizeof(float));
    float *cost = xmalloc((size_t)CORR_N_IBUG * CORR_N_POINTS * sizeof(float));
    corr_eval(&map, canon, tri, mapped);
    set_expression(m, 1, w_exp);
    if (ml_eval(m, NULL, w_exp, verts))
        cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
    corr_eval(&map, verts, tri, mapped_open);
    for (int l = 0; l < CORR_N_IBUG; l++)
        for (int k = 0; k < CORR_N_POINTS; k++)
            cost[l * CORR_N_POINTS + k] = dist3(mapped + 3 * k, canon + 3 * (size_t)lm[l]) +
                                          dist3(mapped_open + 3 * k, verts + 3 * (size_t)lm[l]);
    uint8_t l_done[CORR_N_IBUG] = {0}, k_used[CORR_N_POINTS] = {0};
    for (int round = 0; round < CORR_N_IBUG; round++) {
        int bl = -1, bk = -1;
        float bc = INFINITY;
        for (int l = 0; l < CORR_N_IBUG; l++)
            for (int k = 0; k < CORR_N_POINTS && !l_done[l]; k++)
                if (!k_used[k] && cost[l * CORR_N_POINTS + k] < bc)
                    bc = cost[l * CORR_N_POINTS + k], bl = l, bk = k;
        l_done[bl] = 1, k_used[bk] = 1;
        map.ibug[bl] = (uint32_t)bk;
        map.ibug_dist_cm[bl] = dist3(mapped + 3 * bk, canon + 3 * (size_t)lm[bl]);
    }
    free(mapped_open), free(cost);
    if (corr_write(&map, o.out, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);

    if (o.png_dir) {
        float *pts = xmalloc(CORR_N_POINTS * 3 * sizeof(float));
        for (int vi = 0; vi < n_views; vi++) {
            const view_t *vw = &views[vi];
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
        float sp50 = quantile(spreads, CORR_N_POINTS, 0.5), sp90 = quantile(spreads, CORR_N_POINTS, 0.9);
        float spmax = spreads[CORR_N_POINTS - 1];
        float ib_max = 0;
        for (int l = 0; l < CORR_N_IBUG; l++)
            ib_max = map.ibug_dist_cm[l] > ib_max ? map.ibug_dist_cm[l] : ib_max;
        fprintf(stderr, "mlcorrespond: views %d, face found in %d; points 468, views per point "
                "min %d\n", n_views, found_views, min_views);
        fprintf(stderr, "mlcorrespond: lifts skipped: %ld outside image, %ld background, %ld depth "
                "edge, %ld grazing, %ld off the face region\n", skip_out, skip_bg, skip_edge,
                skip_graze, skip_far);
        fprintf(stderr, "mlcorrespond: spread (cm, per point): median %.3f, p90 %.3f, max %.3f\n",
                (double)sp50, (double)sp90, (double)spmax);
        fprintf(stderr, "mlcorrespond: reprojection (px) in the views that lifted each point "
                "(%zu): median %.2f, p90 %.2f\n", n_in, (double)quantile(errs_in, n_in, 0.5),
                (double)quantile(errs_in, n_in, 0.9));
        fprintf(stderr, "mlcorrespond: reprojection (px) wherever the mapped point is visible "
                "(%zu): median %.2f, p90 %.2f\n", n_vis, (double)quantile(errs_vis, n_vis, 0.5),
                (double)quantile(errs_vis, n_vis, 0.9));
        fprintf(stderr, "mlcorrespond: iBUG-68 from mapped points: max distance %.3f cm\n",
                (double)ib_max);
        fprintf(stderr, "mlcorrespond: wrote %s\n", o.out);
    }
    facedet_close(fd);
    render_destroy(r);
    ml_free(m);
    free(in_face), free(ft.tri), free(ft.sphere), free(canon), free(verts), free(neutral);
    free(w_exp), free(w_ids), free(mat), free(depth), free(rgb), free(views), free(det_xy);
    free(view_verts), free(view_depth), free(samples), free(n_samples), free(tmp);
    free(spreads), free(mapped), free(errs_in), free(errs_vis);
    return EXIT_OK;
}

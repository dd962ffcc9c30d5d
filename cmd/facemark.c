/* facemark: COLOR -> LANDMARKS (paper Sec. 5.1, the sparse feature points of Fig. 3c).
 * The default detector is the real one: MediaPipe's face detector and 468-point face mesh
 * (lib/facedet), tracked from the previous frame's landmarks and re-detected when lost; all
 * 468 points are passed on (point set 1; mlfit maps them onto the model through
 * data/face-mediapipe.map), or the iBUG 68 picked from them through that map (--points 68). The networks give no per-point
 * confidence, so it is the face presence score, lowered for the outline points the detector
 * slides along the silhouette, and 0 where a DEPTH frame of the same time shows something much
 * nearer than the face (an occluder), so mlfit's c^v falls under occlusion. Without a DEPTH
 * frame (a webcam) the mouth points' confidence is lowered instead by lib/facedet/occlusion's
 * colour cue (an online appearance model of the lip ring; issue 10 items 2-3).
 * --simulate is a benchmark/isolation mode for synthetic recordings that projects the ground
 * truth's landmark vertices, so that mlfit can be measured without detector error. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/camera_check.h"
#include "common/cli.h"
#include "common/opts.h"
#include "correspond/correspond.h"
#include "facedet/facedet.h"
#include "facedet/occlusion.h"
#include "fit/fit.h"
#include "frame/sync.h"
#include "frame_schema.h"
#include "model/model.h"
#include "recording/recording.h"
#include "util/rng.h"

typedef struct {
    const char *simulate, *model, *models, *map, *occ_trace;
    double noise_px, occlusion_cm, outline_conf, occluder_cm, occ_z_on, occ_z_off;
    long min_visible, seed, points, occ_learn;
    int no_occlusion;
} options;

static void opt_points(void *op, const char *opt, const char *val)
{
    options *o = op;
    o->points = cli_parse_long(opt, val, 68, 468);
    if (o->points != 68 && o->points != 468)
        cli_usage_error("--points must be 68 or 468, not %ld", o->points);
}

/* --occlusion-z A:B, 0 < A < B <= 1000. */
static void opt_occlusion_z(void *op, const char *opt, const char *v)
{
    options *o = op;
    char *e1, *e2 = NULL;
    (void)opt;
    o->occ_z_on = strtod(v, &e1);
    if (*e1 == ':')
        o->occ_z_off = strtod(e1 + 1, &e2);
    if (*e1 != ':' || !e2 || e2 == e1 + 1 || *e2 || !(o->occ_z_on > 0) ||
        !(o->occ_z_off > o->occ_z_on) || o->occ_z_off > 1000)
        cli_usage_error("--occlusion-z wants A:B with 0 < A < B <= 1000 (e.g. 3:4.5), "
                        "not '%s'", v);
}

/* facemark takes no positional argument: as any other stray argument, "unknown option". */
static void opt_positional(void *op, const char *opt, const char *val)
{
    (void)op, (void)opt;
    cli_usage_error("unknown option '%s'", val);
}

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    CLI_OPT_CALL("--points", "N", opt_points,
                 "468 (default): point set 1, the whole mesh (mlfit places each point\n"
                 "on the model through the map: the more accurate fit); 68: point\n"
                 "set 0, the iBUG 68 landmarks, each the mesh point the map names\n"
                 "for it (the only set --simulate gives)"),
    OPT("--models", "DIR", CLI_STR, models, 0, 0,
        "face_detection_short_range.tflite and face_landmark.tflite (default\n"
        "$AVFACE_MODELS, else $AVFACE_ROOT/build/models, else build/models;\n"
        "scripts/fetch-face-models)"),
    OPT("--map", "FILE", CLI_STR, map, 0, 0,
        "MediaPipe -> face model map (default\n$AVFACE_ROOT/data/face-mediapipe.map)"),
    OPT("--outline-conf", "F", CLI_DOUBLE, outline_conf, 0, 1,
        "confidence factor of the outline points (map err_px > 10: the\n"
        "detector slides them along the silhouette) and of iBUG landmarks\n"
        "whose stand-in point is over 1 cm from them (default 0.3)"),
    OPT("--occluder-cm", "D", CLI_DOUBLE, occluder_cm, 0, 1000,
        "with a DEPTH frame of the same time: a point whose depth is nearer\n"
        "than the median over the face's points by more than D gets\n"
        "confidence 0 (an occluder; default 4)"),
    OPT("--no-occlusion", NULL, CLI_FLAG, no_occlusion, 0, 0,
        "without a DEPTH frame, keep the mouth points' confidence (no colour\n"
        "occlusion cue). The cue (default on, colour-only frames only): the\n"
        "colour contrast between the lips and the skin just outside them at\n"
        "20 places round the mouth (a log ratio per channel, so a change of\n"
        "light cancels), against a model learned on the first\n"
        "--occlusion-learn tracked frames of the session (keep the mouth\n"
        "clear then) and adapted slowly on clear frames; mouth points where\n"
        "the contrast departs from it get a lower confidence, 0 when far off\n"
        "(an occluder of any colour, skin included)"),
    CLI_OPT_SHOWN(options, "--occlusion-learn", "N", CLI_LONG, occ_learn, 1, 100000,
                  "--occlusion-learn N  ", "frames learned before the cue scores (default 20)"),
    CLI_OPT_CALL("--occlusion-z", "A:B", opt_occlusion_z,
                 "ring z-score where the mouth confidence starts to fall / reaches 0\n"
                 "(default 3:4.5)"),
    CLI_OPT_SHOWN(options, "--occlusion-trace", "FILE", CLI_STR, occ_trace, 0, 0,
                  "--occlusion-trace FILE  ",
                  "one line per LANDMARKS frame without depth: t_us, scored (0 =\n"
                  "learning, off or no face), mean ring z, occluded fraction of the ring,\n"
                  "mean confidence factor of the 20 outer-lip points, the cue's\n"
                  "CPU time (us)"),
    CLI_OPT_TEXT(NULL, "  Confidence of the other points = the face presence score (the networks "
                       "give none per\n"
                       "  point). score = presence; box = the bounding box of the 468 mesh "
                       "points.\n"
                       "Benchmark mode:"),
    OPT("--simulate", "DIR", CLI_STR, simulate, 0, 0,
        "BENCHMARK / ISOLATION MODE, never for real input: DIR is an\n"
        "avsynth recording (truth.frames, identity.txt); the 68 iBUG\n"
        "landmark vertices of its ground truth, interpolated to each COLOR\n"
        "frame's time, are projected with the frame's intrinsics, with\n"
        "Gaussian pixel noise; jaw points 0-16 slide to the model's contour\n"
        "substitutes as the head turns; points hidden in the DEPTH frame of\n"
        "the same time (surface nearer than the vertex by more than\n"
        "--occlusion-cm: occluders, the face itself) get confidence 0;\n"
        "without a DEPTH frame every point inside the image counts as seen"),
    OPT("-m, --model", "FILE", CLI_STR, model, 0, 0,
        "face model (default $AVFACE_ROOT/data/face.model); must be the one\n"
        "the recording was made with"),
    OPT("--noise-px", "S", CLI_DOUBLE, noise_px, 0, 100,
        "Gaussian noise sigma per coordinate, px (default 1.0)"),
    OPT("--occlusion-cm", "D", CLI_DOUBLE, occlusion_cm, 0, 1000,
        "depth margin for hidden points (default 1.0)"),
    OPT("--min-visible", "N", CLI_LONG, min_visible, 1, 68,
        "fewer visible points than this = no face (default 10)"),
    OPT("--seed", "N", CLI_LONG, seed, 0, (double)(1L << 62), "noise seed (default 1)"),
    CLI_OPT_ARGS(opt_positional),
};
static const cli_cmd_t cmdline = {
    "facemark: 2D facial landmarks of each COLOR frame.\n"
    "Usage: facemark [options] < FRAMES > FRAMES\n"
    "       facemark --simulate DIR [options] < FRAMES > FRAMES\n"
    "Default: the real detector, MediaPipe's face detector and 468-point face mesh (XNNPACK,\n"
    "one thread), tracked from the previous frame's points, re-detected when lost.\n",
    opt_table, CLI_NOPTS(opt_table), 21,
    "Every input frame passes through. Each COLOR frame is followed by one LANDMARKS frame\n"
    "with its timestamp (schemas/landmarks.frame; point_set 0 = iBUG 68, 1 = MediaPipe 468;\n"
    "--simulate: always 0 with score 1): score > 0 with the points, or score 0 and no points\n"
    "when no face was found. Lookahead: when a DEPTH frame of the same time follows the COLOR\n"
    "frame it is read (and passed on) first; one of the same time just before it is used too\n"
    "(lib/frame/sync's exact-time match). Exit 1 when the models are missing.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.noise_px = 1.0;
    o.occlusion_cm = 1.0;
    o.min_visible = 10;
    o.seed = 1;
    o.points = 0; /* unset: 468 for the real detector, 68 for --simulate */
    o.outline_conf = 0.3;
    o.occluder_cm = 4.0;
    o.occ_learn = 20;
    o.occ_z_on = 3;
    o.occ_z_off = 4.5;
    cli_opts_parse(&cmdline, argc, argv, &o, NULL, 0);
    /* The 468-point default: mouth-vertex Avd 0.165 cm against 0.25 cm with the 68
     * (scripts/bench.d/facemark.sh). --simulate projects the 68 landmark vertices. */
    if (!o.points)
        o.points = o.simulate ? 68 : 468;
    if (o.simulate && o.points != 68)
        cli_usage_error("--simulate gives the 68 iBUG points only, not --points %ld", o.points);
    return o;
}


static const char *default_model_path(void)
{
    return cli_root_path("data/face.model");
}

/* ---- the simulated detector ---------------------------------------------------------------- */

typedef struct {
    size_t n;
    uint32_t n_exp;
    int64_t *t_us;
    float *rot, *trans, *w;
} truth_t;

/* dir/name of an avsynth recording, refused when it leaves the directory (lib/recording). */
static void simulate_path(const char *dir, const char *name, char *path, size_t n)
{
    char err[512];
    if (recording_path(dir, name, path, n, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s (is --simulate an avsynth recording?)", err);
}

static void read_truth(const char *dir, uint32_t n_exp, truth_t *t)
{
    char path[4096];
    simulate_path(dir, "truth.frames", path, sizeof path);
    FILE *fp = fopen(path, "rb");
    if (!fp)
        cli_die(EXIT_RUNTIME, "cannot open '%s' (is --simulate an avsynth recording?)", path);
    frame_reader_t *r = cli_reader_open(fileno(fp), path);
    if (!r)
        cli_die(EXIT_RUNTIME, "out of memory");
    frame_t f;
    frame_init(&f);
    size_t cap = 0;
    memset(t, 0, sizeof *t);
    t->n_exp = n_exp;
    while (cli_read(r, &f)) {
        if (f.type != FRAME_FACE)
            continue;
        frame_face_t fc;
        CLI_DECODE(face, &f, &fc, path);
        if (fc.n_exp != n_exp)
            cli_die(EXIT_RUNTIME, "'%s' has %u expression weights, the model %u (pass the "
                    "recording's model with -m)", path, fc.n_exp, n_exp);
        if (t->n == cap) {
            cap = cap ? 2 * cap : 1024;
            t->t_us = realloc(t->t_us, cap * sizeof *t->t_us);
            t->rot = realloc(t->rot, cap * 4 * sizeof *t->rot);
            t->trans = realloc(t->trans, cap * 3 * sizeof *t->trans);
            t->w = realloc(t->w, cap * n_exp * sizeof *t->w);
            if (!t->t_us || !t->rot || !t->trans || !t->w)
                cli_die(EXIT_RUNTIME, "out of memory reading '%s'", path);
        }
        t->t_us[t->n] = f.t_us;
        memcpy(t->rot + 4 * t->n, fc.rotation, 4 * sizeof(float));
        memcpy(t->trans + 3 * t->n, fc.translation, 3 * sizeof(float));
        memcpy(t->w + n_exp * t->n, fc.w_exp, n_exp * sizeof(float));
        t->n++;
        frame_face_release(&fc);
    }
    frame_free(&f);
    frame_reader_close(r);
    fclose(fp);
    if (!t->n)
        cli_die(EXIT_RUNTIME, "'%s' has no FACE frames", path);
}

/* Pose and weights at t_us: linear (nlerp) between the bracketing truth frames. */
static void truth_at(const truth_t *t, int64_t t_us, float rot[4], float trans[3], float *w)
{
    size_t lo = 0, hi = t->n - 1;
    if (t_us <= t->t_us[0] || t_us >= t->t_us[hi]) {
        size_t k = t_us <= t->t_us[0] ? 0 : hi;
        memcpy(rot, t->rot + 4 * k, 4 * sizeof(float));
        memcpy(trans, t->trans + 3 * k, 3 * sizeof(float));
        memcpy(w, t->w + t->n_exp * k, t->n_exp * sizeof(float));
        return;
    }
    while (hi - lo > 1) {
        size_t mid = (lo + hi) / 2;
        if (t->t_us[mid] <= t_us)
            lo = mid;
        else
            hi = mid;
    }
    float u = (float)((double)(t_us - t->t_us[lo]) / (double)(t->t_us[hi] - t->t_us[lo]));
    quat_nlerp(t->rot + 4 * lo, t->rot + 4 * hi, u, rot);
    for (int i = 0; i < 3; i++)
        trans[i] = (1 - u) * t->trans[3 * lo + i] + u * t->trans[3 * hi + i];
    for (uint32_t i = 0; i < t->n_exp; i++)
        w[i] = (1 - u) * t->w[t->n_exp * lo + i] + u * t->w[t->n_exp * hi + i];
}

static void read_identity(const char *dir, float *w, uint32_t n)
{
    char path[4096], line[256];
    simulate_path(dir, "identity.txt", path, sizeof path);
    FILE *fp = fopen(path, "r");
    if (!fp)
        cli_die(EXIT_RUNTIME, "cannot open '%s' (is --simulate an avsynth recording?)", path);
    uint32_t k = 0;
    while (fgets(line, sizeof line, fp)) {
        if (line[0] == '#' || line[0] == '\n')
            continue;
        if (k >= n)
            cli_die(EXIT_RUNTIME, "'%s' has more than the model's %u identity weights", path, n);
        char *end;
        w[k++] = strtof(line, &end);
        if (end == line)
            cli_die(EXIT_RUNTIME, "'%s': not a number: %.40s", path, line);
    }
    fclose(fp);
    if (k != n)
        cli_die(EXIT_RUNTIME, "'%s' has %u identity weights, the model %u", path, k, n);
}

typedef struct {
    const options *o;
    truth_t truth;
    ml_subset_t *sub; /* landmarks (68), then the contour substitutes */
    uint32_t n_right, n_left, n_sub;
    float *w, *verts, *cam;
    rng_t rng;
} sim_t;

/* One LANDMARKS frame for a COLOR frame at t_us (depth: the DEPTH frame of that time, or
 * NULL). Writes into pts (136) and conf (68); returns the number of visible points. */
static int simulate(sim_t *s, int64_t t_us, const fit_camera_t *cam, const fit_depth_t *depth,
                    float *pts, float *conf, float box[4])
{
    float rot[4], trans[3];
    truth_at(&s->truth, t_us, rot, trans, s->w);
    ml_subset_eval(s->sub, s->w, s->verts);
    for (uint32_t i = 0; i < s->n_sub; i++) {
        quat_rotate(rot, s->verts + 3 * i, s->cam + 3 * i);
        for (int k = 0; k < 3; k++)
            s->cam[3 * i + k] += trans[k];
    }
    uint8_t use[17];
    fit_jaw_choose(cam, s->cam, s->cam + 3 * 68, s->n_right, s->n_left, use);
    int visible = 0;
    float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
    for (int i = 0; i < 68; i++) {
        const float *p = s->cam + 3 * i;
        if (i < 17 && use[i])
            p = s->cam + 3 * (68 + (i < 8 ? i : (int)s->n_right + i - 9));
        float uv[2] = {0, 0};
        /* Noise is drawn for every point so that the stream does not depend on visibility. */
        float nu = (float)(s->o->noise_px * rng_normal(&s->rng));
        float nv = (float)(s->o->noise_px * rng_normal(&s->rng));
        int ok = fit_project(cam, p, uv);
        ok = ok && uv[0] >= 0 && uv[1] >= 0 && uv[0] < cam->width && uv[1] < cam->height;
        if (ok && depth) {
            float d;
            /* radius 0: the pixel the vertex falls in, as a z-buffer would decide. */
            if (fit_depth_at(depth, cam, uv[0], uv[1], 0, &d) &&
                d < -p[2] - (float)s->o->occlusion_cm)
                ok = 0;
        }
        pts[2 * i] = uv[0] + nu;
        pts[2 * i + 1] = uv[1] + nv;
        conf[i] = ok ? 1.0f : 0.0f;
        if (ok) {
            visible++;
            x0 = fminf(x0, pts[2 * i]), x1 = fmaxf(x1, pts[2 * i]);
            y0 = fminf(y0, pts[2 * i + 1]), y1 = fmaxf(y1, pts[2 * i + 1]);
        }
    }
    if (visible) {
        box[0] = x0, box[1] = y0, box[2] = x1 - x0, box[3] = y1 - y0;
    } else {
        memset(box, 0, 4 * sizeof *box);
    }
    return visible;
}

/* The detector interface: one COLOR frame (and the DEPTH frame of its time, or NULL) to one
 * LANDMARKS payload, whose points/confidence arrays the detector owns until its next call;
 * score 0 and no points when there is no face. Two implementations: the real detector
 * (real_detect, the default) and the simulated one (--simulate). */
typedef struct detector {
    void (*detect)(struct detector *d, int64_t t_us, const frame_color_t *c,
                   const frame_depth_t *depth, frame_landmarks_t *lm);
    void *ctx;
} detector_t;

static void simulated_detect(detector_t *det, int64_t t_us, const frame_color_t *c,
                             const frame_depth_t *d, frame_landmarks_t *lm)
{
    sim_t *s = det->ctx;
    static float pts[136], conf[68];
    fit_camera_t cam = {(int)c->width, (int)c->height, c->fx, c->fy, c->cx, c->cy};
    fit_depth_t dep;
    if (d) {
        dep.cam = (fit_camera_t){(int)d->width, (int)d->height, d->fx, d->fy, d->cx, d->cy};
        dep.mm = d->depth_mm;
    }
    memset(lm, 0, sizeof *lm);
    lm->point_set = 0;
    if (!(c->fx > 0 && c->fy > 0))
        return; /* an uncalibrated camera: nothing to project with */
    int vis = simulate(s, t_us, &cam, d && d->fx > 0 ? &dep : NULL, pts, conf, lm->box);
    if (vis >= s->o->min_visible) {
        lm->score = 1;
        lm->n_points = 68;
        lm->points = pts;
        lm->confidence = conf;
    } else {
        memset(lm->box, 0, sizeof lm->box);
    }
}

/* ---- the real detector ----------------------------------------------------------------------- */

/* Outline points: the map's reprojection error says the detector slides them along the
 * silhouette (schemas/facemodel-mediapipe.md: above 10 px for exactly those). */
#define OUTLINE_ERR_PX 10.0f
/* An iBUG landmark whose stand-in mesh point is farther than this from it on the mean face
 * (the high jaw points 1 and 2, 3.3 and 1.1 cm) is trusted as little as an outline point. */
#define IBUG_FAR_CM 1.0f

typedef struct {
    const options *o;
    facedet_t *fd;
    facedet_track_t track;
    corr_map_t map;
    float pts[2 * CORR_N_POINTS], conf[2 * CORR_N_POINTS], all_conf[CORR_N_POINTS];
    float all[2 * CORR_N_POINTS], depth[CORR_N_POINTS], sorted[CORR_N_POINTS];
    occl_t occ;                      /* the colour occlusion cue's model */
    float occ_factor[CORR_N_POINTS];
    FILE *trace;                     /* --occlusion-trace */
} real_t;

/* The 20 outer-lip mesh points (the cue's ring), for the trace's mean factor. */
static const int outer_lip[20] = {61,  185, 40,  39,  37,  0,   267, 269, 270, 409,
                                  291, 375, 321, 405, 314, 17,  84,  181, 91,  146};

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* Confidence 0 for the points whose depth is much nearer than the median over the face's
 * (non-outline) points: something in front of the face. */
static void mark_occluded(real_t *r, const fit_camera_t *cam, const fit_depth_t *dep)
{
    int n = 0;
    for (int i = 0; i < CORR_N_POINTS; i++) {
        float d;
        r->depth[i] = fit_depth_at(dep, cam, r->all[2 * i], r->all[2 * i + 1], 1, &d) ? d : 0;
        if (r->depth[i] > 0 && r->map.point[i].err_px <= OUTLINE_ERR_PX)
            r->sorted[n++] = r->depth[i];
    }
    if (n < 10)
        return; /* too little depth on the face to judge */
    qsort(r->sorted, (size_t)n, sizeof *r->sorted, cmp_float);
    float median = r->sorted[n / 2];
    for (int i = 0; i < CORR_N_POINTS; i++)
        if (r->depth[i] > 0 && r->depth[i] < median - (float)r->o->occluder_cm)
            r->all_conf[i] = 0;
}

static void real_detect(detector_t *det, int64_t t_us, const frame_color_t *c,
                        const frame_depth_t *d, frame_landmarks_t *lm)
{
    real_t *r = det->ctx;
    char err[512];
    facedet_result_t res;
    memset(lm, 0, sizeof *lm);
    lm->point_set = r->o->points == 468 ? 1 : 0;
    int found = facedet_track(r->fd, &r->track, c->rgb, (int)c->width, (int)c->height, &res, err,
                              sizeof err);
    if (found < 0)
        cli_die(EXIT_RUNTIME, "frame at %lld us: %s", (long long)t_us, err);
    if (!found) {
        if (r->trace && !(d && d->fx > 0))
            fprintf(r->trace, "%lld 0 0 0 1 0\n", (long long)t_us);
        return;
    }
    float presence = res.mesh.presence;
    for (int i = 0; i < CORR_N_POINTS; i++) {
        r->all[2 * i] = res.mesh.pts[i][0];
        r->all[2 * i + 1] = res.mesh.pts[i][1];
        r->all_conf[i] = presence * (r->map.point[i].err_px > OUTLINE_ERR_PX
                                         ? (float)r->o->outline_conf : 1.0f);
    }
    if (d && d->fx > 0 && c->fx > 0) {
        fit_camera_t cam = {(int)c->width, (int)c->height, c->fx, c->fy, c->cx, c->cy};
        fit_depth_t dep = {{(int)d->width, (int)d->height, d->fx, d->fy, d->cx, d->cy},
                           d->depth_mm};
        mark_occluded(r, &cam, &dep);
    } else if (!r->o->no_occlusion) {
        /* Colour only: the lip-ring appearance cue (lib/facedet/occlusion.h). */
        occl_result_t occ;
        struct timespec c0, c1;
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c0);
        if (occl_frame(&r->occ, c->rgb, (int)c->width, (int)c->height,
                       (const float(*)[3])res.mesh.pts, r->occ_factor, &occ) == OCCL_OK)
            for (int i = 0; i < CORR_N_POINTS; i++)
                r->all_conf[i] *= r->occ_factor[i];
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c1);
        if (r->trace) {
            double sum = 0;
            for (int k = 0; k < 20; k++)
                sum += r->occ_factor[outer_lip[k]];
            fprintf(r->trace, "%lld %d %.3f %.3f %.3f %.1f\n", (long long)t_us, occ.scored,
                    occ.score, occ.occluded_fraction, sum / 20,
                    1e6 * (double)(c1.tv_sec - c0.tv_sec) + 1e-3 * (double)(c1.tv_nsec - c0.tv_nsec));
        }
    } else if (r->trace) {
        fprintf(r->trace, "%lld 0 0 0 1 0\n", (long long)t_us);
    }
    if (lm->point_set == 1) {
        memcpy(r->pts, r->all, sizeof r->all);
        memcpy(r->conf, r->all_conf, sizeof r->all_conf);
        lm->n_points = CORR_N_POINTS;
    } else {
        for (int k = 0; k < CORR_N_IBUG; k++) {
            uint32_t i = r->map.ibug[k];
            r->pts[2 * k] = r->all[2 * i];
            r->pts[2 * k + 1] = r->all[2 * i + 1];
            r->conf[k] = r->all_conf[i];
            if (r->map.ibug_dist_cm[k] > IBUG_FAR_CM)
                r->conf[k] *= (float)r->o->outline_conf;
        }
        lm->n_points = CORR_N_IBUG;
    }
    lm->score = presence;
    facedet_box_t box; /* the mesh's extent, whether detected or tracked this frame */
    facedet_box_from_mesh(&res.mesh, &box);
    lm->box[0] = box.x0, lm->box[1] = box.y0;
    lm->box[2] = box.x1 - box.x0, lm->box[3] = box.y1 - box.y0;
    lm->points = r->pts;
    lm->confidence = r->conf;
}

static void real_open(const options *o, real_t *r)
{
    char det[4096], mesh[4096], err[1024];
    const char *map = o->map ? o->map : cli_root_path("data/face-mediapipe.map");
    if (corr_load(map, &r->map, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s (give the map with --map; make face-mediapipe-map rebuilds it)",
                err);
    const char *dir = o->models;
    if (!dir) {
        dir = getenv("AVFACE_MODELS");
        if (!dir || !*dir)
            dir = cli_root_path("build/models");
    }
    snprintf(det, sizeof det, "%s/face_detection_short_range.tflite", dir);
    snprintf(mesh, sizeof mesh, "%s/face_landmark.tflite", dir);
    int rc = facedet_open(det, mesh, &r->fd, err, sizeof err);
    if (rc)
        cli_die(EXIT_RUNTIME, "%s%s", err,
                rc == FACEDET_EIO ? " (run scripts/fetch-face-models, or give --models DIR)" : "");
    facedet_track_reset(&r->track);
    r->o = o;
    occl_params_t op;
    occl_default_params(&op);
    op.init_frames = (int)o->occ_learn;
    op.z_on = (float)o->occ_z_on, op.z_off = (float)o->occ_z_off;
    occl_init(&r->occ, &op);
    if (o->occ_trace && !(r->trace = fopen(o->occ_trace, "w")))
        cli_die(EXIT_RUNTIME, "cannot write the --occlusion-trace file '%s' (check the path)",
                o->occ_trace);
}

static void emit(frame_writer_t *wr, detector_t *det, int64_t t_us, const frame_color_t *c,
                 const frame_depth_t *d)
{
    char err[256];
    frame_landmarks_t lm;
    det->detect(det, t_us, c, d, &lm);
    /* Never a non-finite value in a frame (issue 12): a detector output that is not finite is
     * no face. */
    int ok = isfinite(lm.score);
    for (uint32_t i = 0; ok && i < lm.n_points; i++)
        ok = isfinite(lm.points[2 * i]) && isfinite(lm.points[2 * i + 1]) &&
             isfinite(lm.confidence[i]);
    for (int k = 0; ok && k < 4; k++)
        ok = isfinite(lm.box[k]);
    if (!ok)
        memset(&lm, 0, sizeof lm);
    cli_check_write(wr, frame_landmarks_write(wr, t_us, &lm, err, sizeof err), "LANDMARKS");
}

/* The LANDMARKS frame of the COLOR frame at t_us, with the DEPTH frame of exactly that time
 * when sync holds one; releases the colour image. */
static void emit_matched(frame_writer_t *wr, detector_t *det, const frame_sync_t *sync,
                         int64_t t_us, frame_color_t *colour)
{
    const frame_t *df = frame_sync_at(sync, FRAME_DEPTH, t_us, 0);
    if (df && df->t_us == t_us) {
        frame_depth_t d;
        CLI_DECODE(depth, df, &d, "stdin");
        emit(wr, det, t_us, colour, &d);
        frame_depth_release(&d);
    } else {
        emit(wr, det, t_us, colour, NULL);
    }
    frame_color_release(colour);
}

/* Load the model and the recording's truth for --simulate; returns the model. */
static ml_model_t *sim_open(const options *op, sim_t *sp, uint32_t **idxp, float **w_idp)
{
    const options o = *op;
    sim_t s = {0};
    char err[512];
    const char *mpath = o.model ? o.model : default_model_path();
    ml_model_t *m;
    if (ml_load(mpath, &m, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s (pass the model with -m)", err);
    uint32_t n_lm, NI = ml_n_id(m), NE = ml_n_exp(m);
    s.o = op;
    const uint32_t *lmv = ml_landmarks(m, &n_lm);
    const uint32_t *ctr = ml_contour(m, &s.n_right, &s.n_left);
    if (n_lm != 68)
        cli_die(EXIT_RUNTIME, "the face model '%s' has %u landmarks, not the 68 iBUG ones",
                mpath, n_lm);
    s.n_sub = 68 + s.n_right + s.n_left;
    uint32_t *idx = malloc(s.n_sub * sizeof *idx);
    float *w_id = calloc(NI + 1, sizeof *w_id);
    s.w = calloc(NE + 1, sizeof *s.w);
    s.verts = malloc(3 * s.n_sub * sizeof *s.verts);
    s.cam = malloc(3 * s.n_sub * sizeof *s.cam);
    if (!idx || !w_id || !s.w || !s.verts || !s.cam)
        cli_die(EXIT_RUNTIME, "out of memory");
    memcpy(idx, lmv, 68 * sizeof *idx);
    memcpy(idx + 68, ctr, (s.n_right + s.n_left) * sizeof *idx);
    read_identity(o.simulate, w_id, NI);
    read_truth(o.simulate, NE, &s.truth);
    s.sub = ml_subset_new(m, idx, s.n_sub, w_id, err, sizeof err);
    if (!s.sub)
        cli_die(EXIT_RUNTIME, "%s", err);
    rng_seed(&s.rng, (uint64_t)o.seed);
    *sp = s;
    *idxp = idx;
    *w_idp = w_id;
    return m;
}

int main(int argc, char **argv)
{
    cli_init("facemark");
    options o = parse_cmdline(argc, argv);
    sim_t s = {0};
    ml_model_t *m = NULL;
    uint32_t *idx = NULL;
    float *w_id = NULL;
    static real_t real;
    detector_t det;
    if (o.simulate) {
        m = sim_open(&o, &s, &idx, &w_id);
        det = (detector_t){simulated_detect, &s};
    } else {
        real_open(&o, &real);
        det = (detector_t){real_detect, &real};
    }

    frame_reader_t *rd = cli_reader_open(0, "stdin");
    frame_writer_t *wr = cli_writer_open(1);
    if (!rd || !wr)
        cli_die(EXIT_RUNTIME, "out of memory");
    frame_t f;
    frame_init(&f);
    frame_color_t colour = {0};
    /* The DEPTH frame of a COLOR frame's time, matched by lib/frame/sync (exact time). */
    frame_sync_t *sync = frame_sync_new(0);
    if (!sync || frame_sync_track(sync, FRAME_DEPTH, 1))
        cli_die(EXIT_RUNTIME, "out of memory");
    int pending = 0; /* a COLOR frame waits for a DEPTH frame of its time */
    int64_t pending_t = 0;
    long n_in = 0;
    while (cli_read(rd, &f)) {
        n_in++;
        if (f.type == FRAME_DEPTH)
            cli_check_depth_frame(&f, n_in - 1); /* before it is passed on or used */
        if (frame_sync_push(sync, &f) == FRAME_ENOMEM)
            cli_die(EXIT_RUNTIME, "out of memory");
        if (pending && f.type == FRAME_DEPTH && f.t_us == pending_t) {
            cli_check_write(wr, frame_write_frame(wr, &f), "frame");
            emit_matched(wr, &det, sync, pending_t, &colour);
            pending = 0;
            cli_flush(wr);
            continue;
        }
        if (pending) {
            emit_matched(wr, &det, sync, pending_t, &colour);
            pending = 0;
        }
        /* A COLOR frame is checked before it is passed on (issue 12: never forward a bad
         * one). */
        if (f.type == FRAME_COLOR) {
            char where[48];
            snprintf(where, sizeof where, "input frame %ld", n_in - 1);
            CLI_DECODE(color, &f, &colour, where);
            cli_check_intrinsics(n_in - 1, "COLOR", colour.fx, colour.fy, colour.cx, colour.cy, 1);
            pending = 1;
            pending_t = f.t_us;
        }
        cli_check_write(wr, frame_write_frame(wr, &f), "frame");
        cli_flush(wr);
    }
    if (pending)
        emit_matched(wr, &det, sync, pending_t, &colour);
    frame_sync_free(sync);
    cli_close_writer(wr);
    frame_reader_close(rd);
    frame_free(&f);
    if (real.fd)
        facedet_close(real.fd);
    if (real.trace)
        fclose(real.trace);
    ml_subset_free(s.sub);
    ml_free(m);
    free(idx), free(w_id), free(s.w), free(s.verts), free(s.cam);
    free(s.truth.t_us), free(s.truth.rot), free(s.truth.trans), free(s.truth.w);
    return EXIT_OK;
}

/* facemark-sim: COLOR -> LANDMARKS from an avsynth recording's ground truth, not from the
 * image (paper Sec. 5.1's sparse feature points, without detector error): a benchmark and
 * isolation tool, so that mlfit can be measured apart from the real detector (facemark). The
 * 68 iBUG landmark vertices of the truth's face, interpolated to each COLOR frame's time, are
 * projected with the frame's intrinsics, with Gaussian pixel noise; the jaw points slide to the
 * model's contour substitutes as the head turns (lib/model/contour.h); points the DEPTH frame
 * of the same time shows hidden get confidence 0. It was `facemark --simulate DIR` until
 * issue 13 made it its own program (another detector, other options, another input). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/cli.h"
#include "common/landmark_stage.h"
#include "common/opts.h"
#include "fit/fit.h"
#include "frame_schema.h"
#include "model/contour.h"
#include "model/model.h"
#include "recording/recording.h"
#include "util/rng.h"

typedef struct {
    const char *dir, *model;
    double noise_px, occlusion_cm;
    long min_visible, seed;
} options;

/* The one positional argument: the recording directory. */
static void opt_dir(void *op, const char *opt, const char *val)
{
    options *o = op;
    (void)opt;
    if (o->dir)
        cli_usage_error("unexpected argument '%s' (one recording directory: facemark-sim DIR)",
                        val);
    o->dir = val;
}

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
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
    CLI_OPT_ARGS(opt_dir),
};
static const cli_cmd_t cmdline = {
    "facemark-sim: ground-truth 2D landmarks of each COLOR frame of an avsynth recording.\n"
    "Usage: facemark-sim [options] DIR < FRAMES > FRAMES\n"
    "BENCHMARK / ISOLATION MODE, never for real input (the real detector is facemark): DIR is\n"
    "an avsynth recording (truth.frames, identity.txt) and FRAMES its replay (kinect-grab\n"
    "--replay DIR); the 68 iBUG landmark vertices of its ground truth, interpolated to each\n"
    "COLOR frame's time, are projected with the frame's intrinsics, with Gaussian pixel noise;\n"
    "jaw points 0-16 slide to the model's contour substitutes as the head turns; points hidden\n"
    "in the DEPTH frame of the same time (surface nearer than the vertex by more than\n"
    "--occlusion-cm: occluders, the face itself) get confidence 0; without a DEPTH frame every\n"
    "point inside the image counts as seen. (The old spelling, facemark --simulate DIR, now\n"
    "fails with a line naming this program.)\n",
    opt_table, CLI_NOPTS(opt_table), 21,
    "Every input frame passes through. Each COLOR frame is followed by one LANDMARKS frame\n"
    "with its timestamp (schemas/landmarks.frame, point_set 0 = iBUG 68): score 1 with the 68\n"
    "points when at least --min-visible of them are seen, else score 0 and no points (so too\n"
    "for a COLOR frame without intrinsics). The same input and --seed give the same output.\n"
    "Lookahead: when a DEPTH frame of the same time follows the COLOR frame it is read (and\n"
    "passed on) first; one of the same time just before it is used too (lib/frame/sync's\n"
    "exact-time match).\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.noise_px = 1.0;
    o.occlusion_cm = 1.0;
    o.min_visible = 10;
    o.seed = 1;
    cli_opts_parse(&cmdline, argc, argv, &o, NULL, 0);
    if (!o.dir)
        cli_usage_error("no recording directory given (facemark-sim DIR < FRAMES > FRAMES, DIR "
                        "an avsynth recording)");
    return o;
}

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
        cli_die(EXIT_RUNTIME, "%s (is DIR an avsynth recording?)", err);
}

static void read_truth(const char *dir, uint32_t n_exp, truth_t *t)
{
    char path[4096];
    simulate_path(dir, "truth.frames", path, sizeof path);
    FILE *fp = fopen(path, "rb");
    if (!fp)
        cli_die(EXIT_RUNTIME, "cannot open '%s' (is DIR an avsynth recording?)", path);
    frame_reader_t *r = cli_reader_open(fileno(fp), path);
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
    cli_reader_close(r);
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
    char path[4096], err[512];
    simulate_path(dir, "identity.txt", path, sizeof path);
    FILE *fp = fopen(path, "r");
    if (!fp)
        cli_die(EXIT_RUNTIME, "cannot open '%s' (is DIR an avsynth recording?)", path);
    int rc = ml_identity_read_fp(fp, path, w, n, err, sizeof err);
    fclose(fp);
    if (rc)
        cli_die(EXIT_RUNTIME, "%s", err);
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
        int sub = ml_contour_substitute(i, s->n_right, s->n_left);
        if (sub >= 0 && use[i])
            p = s->cam + 3 * (68 + sub);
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

/* The detector of landmark_stage_run: the truth's 68 points at t_us as the camera of c sees
 * them; score 1 with the points, or score 0 and none (too few seen, no intrinsics). */
static void simulated_detect(void *ctx, int64_t t_us, const frame_color_t *c,
                             const frame_depth_t *d, frame_landmarks_t *lm)
{
    sim_t *s = ctx;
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

/* Load the model and the recording's truth; returns the model. */
static ml_model_t *sim_open(const options *op, sim_t *sp, uint32_t **idxp, float **w_idp)
{
    const options o = *op;
    sim_t s = {0};
    char err[512];
    const char *mpath = o.model ? o.model : cli_root_path("data/face.model");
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
    read_identity(o.dir, w_id, NI);
    read_truth(o.dir, NE, &s.truth);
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
    cli_init("facemark-sim");
    options o = parse_cmdline(argc, argv);
    sim_t s = {0};
    uint32_t *idx = NULL;
    float *w_id = NULL;
    ml_model_t *m = sim_open(&o, &s, &idx, &w_id);
    landmark_stage_run(simulated_detect, &s);
    ml_subset_free(s.sub);
    ml_free(m);
    free(idx), free(w_id), free(s.w), free(s.verts), free(s.cam);
    free(s.truth.t_us), free(s.truth.rot), free(s.truth.trans), free(s.truth.w);
    return EXIT_OK;
}

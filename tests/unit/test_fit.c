/* mlfit + facemark-sim end to end on an avsynth recording (320x240, one prompt, a hand
 * over the mouth for 1.0-1.8 s, identity seed 5, not the default actor): pose, mouth-vertex
 * (Avd) and landmark reprojection errors against the ground truth; c^v falls under the
 * occlusion and as the head turns far (a second recording, yaw amplitude 45 deg); the fit
 * recovers after the landmarks are lost; colour-only mode tracks with lower c^v; the same with
 * the real detector (facemark's default, point sets 0 and 1; skipped without build/models).
 * Runs bin/avsynth, kinect-grab, facemark, mlfit (BIN in the environment).
 *
 * `test_fit --eval DIR FIT_FRAMES` prints the figures of a fit of recording DIR as one JSON
 * line (scripts/bench.d/fit.sh). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "correspond/correspond.h"
#include "fit/fit.h"
#include "frame_schema.h"
#include "model/model.h"
#include "recording/recording.h"

static const char *bin;
static char dir[128], tmp[128];
static ml_model_t *model;

typedef struct {
    size_t n;
    int64_t *t;
    float *rot, *trans, *w;
} truth_t;

static int read_truth(const char *d, truth_t *t, float *w_id, uint32_t NI, uint32_t NE)
{
    char path[256];
    memset(t, 0, sizeof *t);
    snprintf(path, sizeof path, "%s/truth.frames", d);
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return -1;
    frame_reader_t *r = frame_reader_open(fileno(fp), path);
    frame_t f;
    frame_init(&f);
    size_t cap = 4096;
    t->t = malloc(cap * sizeof *t->t);
    t->rot = malloc(cap * 4 * sizeof(float));
    t->trans = malloc(cap * 3 * sizeof(float));
    t->w = malloc(cap * NE * sizeof(float));
    char err[128];
    while (frame_read(r, &f) == FRAME_OK && t->n < cap) {
        frame_face_t fc;
        if (f.type != FRAME_FACE || frame_face_decode(&f, &fc, err, sizeof err))
            continue;
        t->t[t->n] = f.t_us;
        memcpy(t->rot + 4 * t->n, fc.rotation, 16);
        memcpy(t->trans + 3 * t->n, fc.translation, 12);
        memcpy(t->w + NE * t->n, fc.w_exp, NE * sizeof(float));
        t->n++;
        frame_face_release(&fc);
    }
    frame_free(&f);
    frame_reader_close(r);
    fclose(fp);
    snprintf(path, sizeof path, "%s/identity.txt", d);
    fp = fopen(path, "r");
    if (!fp)
        return -1;
    char line[128];
    uint32_t k = 0;
    while (fgets(line, sizeof line, fp) && k < NI)
        if (line[0] != '#')
            w_id[k++] = strtof(line, NULL);
    fclose(fp);
    return t->n && k == NI ? 0 : -1;
}

static void truth_at(const truth_t *t, int64_t us, uint32_t NE, float q[4], float T[3], float *w)
{
    size_t k = 0;
    while (k + 1 < t->n && t->t[k + 1] <= us)
        k++;
    size_t k1 = k + 1 < t->n ? k + 1 : k;
    float u = k1 == k ? 0 : (float)(us - t->t[k]) / (float)(t->t[k1] - t->t[k]);
    quat_nlerp(t->rot + 4 * k, t->rot + 4 * k1, u, q);
    for (int i = 0; i < 3; i++)
        T[i] = (1 - u) * t->trans[3 * k + i] + u * t->trans[3 * k1 + i];
    for (uint32_t i = 0; i < NE; i++)
        w[i] = (1 - u) * t->w[NE * k + i] + u * t->w[NE * k1 + i];
}

/* Figures of one fit; "clear" = outside [occ0, occ1] and tracked. */
typedef struct {
    long n_fit, n_tracked, n_clear;
    double rot_deg, trans_cm, avd_cm, reproj_px; /* means over clear frames */
    double avd_max;
    double c_clear, c_occ;                       /* mean c^v outside / inside the occlusion */
    long n_occ;
    double c_lost;                               /* max c^v over untracked frames */
    long n_lost;
} figures_t;

/* Landmark and contour vertices of a mesh (w_id, w_exp) posed (q, T) projected with the jaw
 * rule of the detector; uv gets 68 x 2. */
static void project_landmarks(const ml_model_t *m, const float *w_id, const float *w_exp,
                              const float q[4], const float T[3], const fit_camera_t *c,
                              float *uv)
{
    uint32_t n_lm, nr, nl;
    const uint32_t *lm = ml_landmarks(m, &n_lm), *ct = ml_contour(m, &nr, &nl);
    uint32_t idx[84];
    memcpy(idx, lm, 68 * 4);
    memcpy(idx + 68, ct, (nr + nl) * 4);
    float X[84 * 3];
    ml_eval_subset(m, w_id, w_exp, idx, 68 + nr + nl, X);
    for (uint32_t i = 0; i < 68 + nr + nl; i++) {
        quat_rotate(q, X + 3 * i, X + 3 * i);
        for (int k = 0; k < 3; k++)
            X[3 * i + k] += T[k];
    }
    uint8_t use[17];
    fit_jaw_choose(c, X, X + 3 * 68, nr, nl, use);
    for (int i = 0; i < 68; i++) {
        const float *p = X + 3 * i;
        if (i < 17 && use[i])
            p = X + 3 * (68 + (i < 8 ? i : (int)nr + i - 9));
        uv[2 * i] = uv[2 * i + 1] = 0;
        fit_project(c, p, uv + 2 * i);
    }
}

static int evaluate(const char *d, const char *fit_path, double occ0, double occ1,
                    const fit_camera_t *cam, figures_t *fg)
{
    uint32_t NI = ml_n_id(model), NE = ml_n_exp(model), n_mouth;
    const uint32_t *mouth = ml_mouth_vertices(model, &n_mouth);
    float *w_id = calloc(NI, sizeof *w_id), *w = calloc(NE, sizeof *w);
    float *lip = malloc(3 * n_mouth * sizeof *lip);
    truth_t tr;
    memset(fg, 0, sizeof *fg);
    if (read_truth(d, &tr, w_id, NI, NE))
        return -1;
    ml_subset_t *lips = ml_subset_new(model, mouth, n_mouth, NULL, NULL, 0);
    FILE *fp = fopen(fit_path, "rb");
    if (!fp || !lips)
        return -1;
    frame_reader_t *r = frame_reader_open(fileno(fp), fit_path);
    frame_t f;
    frame_init(&f);
    char err[128];
    while (frame_read(r, &f) == FRAME_OK) {
        frame_fit_t ft;
        if (f.type != FRAME_FIT || frame_fit_decode(&f, &ft, err, sizeof err))
            continue;
        fg->n_fit++;
        double t = f.t_us / 1e6;
        int occluded = t >= occ0 && t <= occ1;
        if (!ft.tracked) {
            fg->n_lost++;
            if (ft.c_visual > fg->c_lost)
                fg->c_lost = ft.c_visual;
            frame_fit_release(&ft);
            continue;
        }
        fg->n_tracked++;
        if (occluded) {
            fg->c_occ += ft.c_visual;
            fg->n_occ++;
            frame_fit_release(&ft);
            continue;
        }
        float q[4], T[3];
        truth_at(&tr, f.t_us, NE, q, T, w);
        fg->n_clear++;
        fg->c_clear += ft.c_visual;
        fg->rot_deg += fit_quat_angle_deg(q, ft.rotation);
        fg->trans_cm += sqrt(pow(T[0] - ft.translation[0], 2) + pow(T[1] - ft.translation[1], 2) +
                             pow(T[2] - ft.translation[2], 2));
        ml_subset_eval(lips, w, lip);
        double avd = 0;
        for (uint32_t i = 0; i < n_mouth; i++)
            avd += sqrt(pow(lip[3 * i] - ft.lip[3 * i], 2) + pow(lip[3 * i + 1] - ft.lip[3 * i + 1], 2) +
                        pow(lip[3 * i + 2] - ft.lip[3 * i + 2], 2));
        avd /= n_mouth;
        fg->avd_cm += avd;
        if (avd > fg->avd_max)
            fg->avd_max = avd;
        float a[136], b[136];
        project_landmarks(model, w_id, w, q, T, cam, a);
        project_landmarks(model, ft.w_id, ft.w_exp, ft.rotation, ft.translation, cam, b);
        double e = 0;
        for (int i = 0; i < 68; i++)
            e += hypot(a[2 * i] - b[2 * i], a[2 * i + 1] - b[2 * i + 1]);
        fg->reproj_px += e / 68;
        frame_fit_release(&ft);
    }
    frame_free(&f);
    frame_reader_close(r);
    fclose(fp);
    if (fg->n_clear) {
        fg->rot_deg /= fg->n_clear, fg->trans_cm /= fg->n_clear, fg->avd_cm /= fg->n_clear;
        fg->reproj_px /= fg->n_clear, fg->c_clear /= fg->n_clear;
    }
    if (fg->n_occ)
        fg->c_occ /= fg->n_occ;
    ml_subset_free(lips);
    free(w_id), free(w), free(lip), free(tr.t), free(tr.rot), free(tr.trans), free(tr.w);
    return 0;
}

static void print_figures(const char *name, const figures_t *g)
{
    printf("  %s: %ld FIT, %ld tracked, %ld lost; clear frames: rotation %.2f deg, translation "
           "%.2f cm, Avd %.3f cm (max %.3f), reprojection %.2f px, c^v %.3f; occluded c^v %.3f "
           "(%ld frames)\n", name, g->n_fit, g->n_tracked, g->n_lost, g->rot_deg, g->trans_cm,
           g->avd_cm, g->avd_max, g->reproj_px, g->c_clear, g->c_occ, g->n_occ);
}

/* Run "BIN/mlfit OPTS < TMP/IN > TMP/OUT". */
static int mlfit(const char *opts, const char *in, const char *out)
{
    char cmd[2048];
    snprintf(cmd, sizeof cmd, "%s/mlfit %s < %s/%s > %s/%s", bin, opts, tmp, in, tmp, out);
    return system(cmd);
}

static fit_camera_t camera320(void) { return (fit_camera_t){320, 240, 262.5f, 262.5f, 160, 120}; }

static void test_simulated_detector(void)
{
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "%s/framecat --count %s/lm.frames > %s/lm.count", bin, tmp, tmp);
    CHECK(system(cmd) == 0);
    snprintf(cmd, sizeof cmd, "grep -q '^COLOR 159' %s/lm.count && grep -q '^LANDMARKS 159' "
             "%s/lm.count && grep -q '^DEPTH 159' %s/lm.count && grep -q '^AUDIO' %s/lm.count",
             tmp, tmp, tmp, tmp);
    CHECK(system(cmd) == 0);
    /* The hand hides points: fewer confident points in the occlusion than outside. */
    snprintf(cmd, sizeof cmd, "%s/lm.frames", tmp);
    FILE *fp = fopen(cmd, "rb");
    CHECK(fp);
    frame_reader_t *r = frame_reader_open(fileno(fp), cmd);
    frame_t f;
    frame_init(&f);
    double vis_occ = 0, vis_clear = 0;
    long n_occ = 0, n_clear = 0;
    char err[128];
    while (frame_read(r, &f) == FRAME_OK) {
        frame_landmarks_t lm;
        if (f.type != FRAME_LANDMARKS || frame_landmarks_decode(&f, &lm, err, sizeof err))
            continue;
        double v = 0;
        for (uint32_t i = 0; i < lm.n_points; i++)
            v += lm.confidence[i];
        double t = f.t_us / 1e6;
        if (t > 1.25 && t < 1.55)
            vis_occ += v, n_occ++;
        else if (t < 0.9 || t > 1.9)
            vis_clear += v, n_clear++;
        frame_landmarks_release(&lm);
    }
    frame_free(&f);
    frame_reader_close(r);
    fclose(fp);
    printf("  visible landmarks: %.1f clear, %.1f under the hand\n", vis_clear / n_clear,
           vis_occ / n_occ);
    CHECK(n_occ > 5 && n_clear > 100);
    CHECK(vis_clear / n_clear > 60);
    CHECK(vis_occ / n_occ < vis_clear / n_clear - 10);
}

static void test_fit_accuracy(void)
{
    CHECK(mlfit("", "lm.frames", "fit.frames") == 0);
    char path[256];
    snprintf(path, sizeof path, "%s/fit.frames", tmp);
    fit_camera_t cam = camera320();
    figures_t g;
    CHECK(evaluate(dir, path, 1.0, 1.8, &cam, &g) == 0);
    print_figures("rgb-d", &g);
    CHECK(g.n_fit == 159 && g.n_tracked == 159);
    CHECK(g.rot_deg < 2.0);
    CHECK(g.trans_cm < 0.5);
    CHECK(g.avd_cm < 0.25);
    CHECK(g.reproj_px < 1.0);
    /* Eq. 2 under the hand. */
    CHECK(g.c_occ < 0.5 * g.c_clear);
}

static void test_colour_only(void)
{
    CHECK(mlfit("--no-depth", "lm.frames", "fit_rgb.frames") == 0);
    char path[256];
    snprintf(path, sizeof path, "%s/fit_rgb.frames", tmp);
    fit_camera_t cam = camera320();
    figures_t g, gd;
    CHECK(evaluate(dir, path, 1.0, 1.8, &cam, &g) == 0);
    print_figures("colour-only", &g);
    snprintf(path, sizeof path, "%s/fit.frames", tmp);
    CHECK(evaluate(dir, path, 1.0, 1.8, &cam, &gd) == 0);
    CHECK(g.n_tracked == 159);
    CHECK(g.reproj_px < 1.5);
    CHECK(g.rot_deg < 3.0);
    CHECK(g.avd_cm < 0.5);
    /* The learned c^v (lib/fit/cv.c, the default) is a probability that the mouth fit is
     * right in either mode: under the hand it is low, on clear frames well above that. */
    CHECK(g.c_occ < 0.3);
    CHECK(g.c_occ < 0.5 * g.c_clear);
    /* Eq. 2 alone (--cv-model none): colour-only has no depth residual to be sure of, so its
     * clear-frame confidence stays well under the RGB-D fit's. */
    CHECK(mlfit("--cv-model none", "lm.frames", "fit_eq2.frames") == 0);
    CHECK(mlfit("--no-depth --cv-model none", "lm.frames", "fit_rgb_eq2.frames") == 0);
    snprintf(path, sizeof path, "%s/fit_rgb_eq2.frames", tmp);
    CHECK(evaluate(dir, path, 1.0, 1.8, &cam, &g) == 0);
    snprintf(path, sizeof path, "%s/fit_eq2.frames", tmp);
    CHECK(evaluate(dir, path, 1.0, 1.8, &cam, &gd) == 0);
    printf("  Eq. 2 alone: c^v clear %.3f colour-only vs %.3f RGB-D\n", g.c_clear, gd.c_clear);
    CHECK(g.c_clear < 0.5 * gd.c_clear);
}

/* Test-only filter: LANDMARKS between 2.0 and 2.6 s become 'no face'. */
static int drop_landmarks(const char *in, const char *out)
{
    FILE *fi = fopen(in, "rb"), *fo = fopen(out, "wb");
    if (!fi || !fo)
        return -1;
    frame_reader_t *r = frame_reader_open(fileno(fi), in);
    frame_writer_t *w = frame_writer_open(fileno(fo));
    frame_t f;
    frame_init(&f);
    char err[128];
    int rc = 0;
    while (frame_read(r, &f) == FRAME_OK) {
        if (f.type == FRAME_LANDMARKS && f.t_us >= 2000000 && f.t_us <= 2600000) {
            frame_landmarks_t lm = {0};
            rc |= frame_landmarks_write(w, f.t_us, &lm, err, sizeof err);
        } else {
            rc |= frame_write_frame(w, &f);
        }
    }
    rc |= frame_writer_close(w);
    frame_free(&f);
    frame_reader_close(r);
    fclose(fi);
    fclose(fo);
    return rc;
}

/* Test-only filter: DEPTH images shifted by dx pixels (colour/depth misregistration). */
static int shift_depth(const char *in, const char *out, int dx)
{
    FILE *fi = fopen(in, "rb"), *fo = fopen(out, "wb");
    if (!fi || !fo)
        return -1;
    frame_reader_t *r = frame_reader_open(fileno(fi), in);
    frame_writer_t *w = frame_writer_open(fileno(fo));
    frame_t f;
    frame_init(&f);
    char err[128];
    int rc = 0;
    while (frame_read(r, &f) == FRAME_OK) {
        frame_depth_t d;
        if (f.type == FRAME_DEPTH && frame_depth_decode(&f, &d, err, sizeof err) == 0) {
            for (uint32_t y = 0; y < d.height; y++) {
                uint16_t *row = d.depth_mm + (size_t)y * d.width;
                memmove(row + dx, row, (d.width - (uint32_t)dx) * sizeof *row);
                memset(row, 0, (size_t)dx * sizeof *row);
            }
            rc |= frame_depth_write(w, f.t_us, &d, err, sizeof err);
            frame_depth_release(&d);
        } else {
            rc |= frame_write_frame(w, &f);
        }
    }
    rc |= frame_writer_close(w);
    frame_free(&f);
    frame_reader_close(r);
    fclose(fi);
    fclose(fo);
    return rc;
}

/* Depth 2 px (~0.5 cm at the face) off the colour image: still tracked, the lip vector close
 * to the registered fit's; the pose absorbs part of the shift as yaw (measured 3.6 deg). */
static void test_misregistered_depth(void)
{
    char a[256], b[256];
    snprintf(a, sizeof a, "%s/lm.frames", tmp);
    snprintf(b, sizeof b, "%s/lm_shift.frames", tmp);
    CHECK(shift_depth(a, b, 2) == 0);
    CHECK(mlfit("--drop-input", "lm_shift.frames", "fit_shift.frames") == 0);
    snprintf(b, sizeof b, "%s/fit_shift.frames", tmp);
    fit_camera_t cam = camera320();
    figures_t g;
    CHECK(evaluate(dir, b, 1.0, 1.8, &cam, &g) == 0);
    print_figures("depth 2 px off", &g);
    CHECK(g.n_tracked == 159);
    CHECK(g.rot_deg < 4.5 && g.trans_cm < 1.0 && g.reproj_px < 1.2 && g.avd_cm < 0.3);
}

static void test_lost_face_recovery(void)
{
    char a[256], b[256];
    snprintf(a, sizeof a, "%s/lm.frames", tmp);
    snprintf(b, sizeof b, "%s/lm_lost.frames", tmp);
    CHECK(drop_landmarks(a, b) == 0);
    CHECK(mlfit("", "lm_lost.frames", "fit_lost.frames") == 0);
    snprintf(b, sizeof b, "%s/fit_lost.frames", tmp);
    fit_camera_t cam = camera320();
    figures_t g;
    CHECK(evaluate(dir, b, 1.0, 1.8, &cam, &g) == 0);
    print_figures("lost 2.0-2.6 s", &g);
    CHECK(g.n_fit == 159);
    CHECK(g.n_lost >= 17 && g.n_lost <= 19);
    CHECK(g.c_lost == 0);
    /* After the loss it tracks as well as before. */
    CHECK(g.rot_deg < 2.0 && g.reproj_px < 1.0 && g.avd_cm < 0.25);
}

/* c^v falls as the head turns far: mean c^v for |yaw| > 25 deg below that for |yaw| < 10. */
static void test_extreme_pose(void)
{
    char cmd[2048], path[256];
    snprintf(cmd, sizeof cmd,
             "%s/avsynth -q --out %s/yaw --count 1 --render --size 320x240 --identity-seed 7 "
             "--yaw 45 && %s/kinect-grab --replay %s/yaw | %s/facemark-sim %s/yaw | "
             "%s/mlfit --drop-input > %s/fit_yaw.frames", bin, tmp, bin, tmp, bin, tmp, bin, tmp);
    CHECK(system(cmd) == 0);
    uint32_t NI = ml_n_id(model), NE = ml_n_exp(model);
    float *w_id = calloc(NI, sizeof *w_id), *w = calloc(NE, sizeof *w);
    truth_t tr;
    snprintf(path, sizeof path, "%s/yaw", tmp);
    CHECK(read_truth(path, &tr, w_id, NI, NE) == 0);
    snprintf(path, sizeof path, "%s/fit_yaw.frames", tmp);
    FILE *fp = fopen(path, "rb");
    CHECK(fp);
    frame_reader_t *r = frame_reader_open(fileno(fp), path);
    frame_t f;
    frame_init(&f);
    char err[128];
    double c_far = 0, c_front = 0, rot_err = 0;
    long n_far = 0, n_front = 0, n = 0, tracked = 0;
    while (frame_read(r, &f) == FRAME_OK) {
        frame_fit_t ft;
        if (f.type != FRAME_FIT || frame_fit_decode(&f, &ft, err, sizeof err))
            continue;
        float q[4], T[3];
        truth_at(&tr, f.t_us, NE, q, T, w);
        double yaw = fabs(2 * asin(q[2]) * 180 / M_PI);
        if (yaw > 25)
            c_far += ft.c_visual, n_far++;
        else if (yaw < 10)
            c_front += ft.c_visual, n_front++;
        rot_err += fit_quat_angle_deg(q, ft.rotation);
        n++;
        tracked += ft.tracked;
        frame_fit_release(&ft);
    }
    frame_free(&f);
    frame_reader_close(r);
    fclose(fp);
    free(w_id), free(w), free(tr.t), free(tr.rot), free(tr.trans), free(tr.w);
    printf("  yaw 45: %ld of %ld tracked, rotation error %.2f deg; c^v %.3f at |yaw| < 10 "
           "(%ld frames), %.3f beyond 25 (%ld)\n", tracked, n, rot_err / n, c_front / n_front,
           n_front, c_far / n_far, n_far);
    CHECK(n > 100 && tracked == n && n_far >= 5 && n_front >= 10);
    CHECK(rot_err / n < 3.0);
    CHECK(c_far / n_far < 0.6 * (c_front / n_front));
}

/* Means over the FIT frames of fit_path within [t0, t1] s: mouth Avd of the fit and of a
 * neutral face (w_exp = 0) against the truth, c^v; and the largest fitted-minus-true left/right
 * difference of a mouth expression pair (X_L, X_R), averaged over the frames. 0 or -1. */
static int window_figures(const char *d, const char *fit_path, double t0, double t1, double *avd,
                          double *avd_neutral, double *cv, double *asym, long *n)
{
    uint32_t NI = ml_n_id(model), NE = ml_n_exp(model), n_mouth;
    const uint32_t *mouth = ml_mouth_vertices(model, &n_mouth);
    float *w_id = calloc(NI, sizeof *w_id), *w = calloc(NE, sizeof *w), *w0 = calloc(NE, sizeof *w0);
    float *lip = malloc(3 * n_mouth * sizeof *lip), *lip0 = malloc(3 * n_mouth * sizeof *lip0);
    double *sum_asym = calloc(NE, sizeof *sum_asym);
    truth_t tr;
    *avd = *avd_neutral = *cv = *asym = 0, *n = 0;
    if (read_truth(d, &tr, w_id, NI, NE))
        return -1;
    ml_subset_t *lips = ml_subset_new(model, mouth, n_mouth, NULL, NULL, 0);
    FILE *fp = fopen(fit_path, "rb");
    if (!fp || !lips)
        return -1;
    ml_subset_eval(lips, w0, lip0);
    frame_reader_t *r = frame_reader_open(fileno(fp), fit_path);
    frame_t f;
    frame_init(&f);
    char err[128];
    while (frame_read(r, &f) == FRAME_OK) {
        frame_fit_t ft;
        if (f.type != FRAME_FIT || frame_fit_decode(&f, &ft, err, sizeof err))
            continue;
        double t = f.t_us / 1e6;
        if (t >= t0 && t <= t1 && ft.tracked && ft.n_lip == n_mouth && ft.n_exp == NE) {
            float q[4], T[3];
            truth_at(&tr, f.t_us, NE, q, T, w);
            ml_subset_eval(lips, w, lip);
            double a = 0, a0 = 0;
            for (uint32_t i = 0; i < n_mouth; i++) {
                a += sqrt(pow(lip[3 * i] - ft.lip[3 * i], 2) + pow(lip[3 * i + 1] - ft.lip[3 * i + 1], 2) +
                          pow(lip[3 * i + 2] - ft.lip[3 * i + 2], 2));
                a0 += sqrt(pow(lip[3 * i] - lip0[3 * i], 2) + pow(lip[3 * i + 1] - lip0[3 * i + 1], 2) +
                           pow(lip[3 * i + 2] - lip0[3 * i + 2], 2));
            }
            *avd += a / n_mouth, *avd_neutral += a0 / n_mouth, *cv += ft.c_visual, (*n)++;
            for (uint32_t j = 0; j < NE; j++) {
                const char *nm = ml_expr_name(model, j);
                size_t len = strlen(nm);
                if (strncmp(nm, "mouth", 5) || len < 3 || strcmp(nm + len - 2, "_L"))
                    continue;
                char o[64];
                snprintf(o, sizeof o, "%.*s_R", (int)(len - 2), nm);
                int k = ml_expr_index(model, o);
                if (k >= 0)
                    sum_asym[j] += (ft.w_exp[j] - w[j]) - (ft.w_exp[k] - w[k]);
            }
        }
        frame_fit_release(&ft);
    }
    frame_free(&f);
    frame_reader_close(r);
    fclose(fp);
    if (*n) {
        *avd /= *n, *avd_neutral /= *n, *cv /= *n;
        for (uint32_t j = 0; j < NE; j++)
            if (fabs(sum_asym[j] / *n) > *asym)
                *asym = fabs(sum_asym[j] / *n);
    }
    ml_subset_free(lips);
    free(w_id), free(w), free(w0), free(lip), free(lip0), free(sum_asym);
    free(tr.t), free(tr.rot), free(tr.trans), free(tr.w);
    return 0;
}

/* Issue 14: while the hand covers the mouth (the middle of its pass, 1.24-1.56 s of 1.0-1.8),
 * the RGB-D fit neither follows it into an extreme expression (mouth Avd no worse than a
 * neutral face's; the tracker before the hold: 0.615 against 0.579 cm) nor trusts it
 * (c^v < 0.1); on the clear frames c^v is that of a right fit (>= 0.7, the fusion's threshold
 * being 0.5; before: 0.445) and the symmetric actor's mouth is fitted without a left/right lean
 * (fitted-minus-true of every mouthX_L minus that of mouthX_R, mean over the frames, within
 * 0.03; before: 0.059). */
static void test_occluder_hold(void)
{
    char path[256];
    snprintf(path, sizeof path, "%s/fit.frames", tmp);
    double avd, avd0, cv, asym;
    long n;
    CHECK(window_figures(dir, path, 1.24, 1.56, &avd, &avd0, &cv, &asym, &n) == 0);
    printf("  under the hand (%ld frames): mouth Avd %.3f cm (neutral face %.3f), c^v %.3f\n", n,
           avd, avd0, cv);
    CHECK(n >= 8);
    CHECK(avd <= avd0);
    CHECK(cv < 0.1);
    double avd_c, avd0_c, cv_c, asym_c;
    long n_c;
    CHECK(window_figures(dir, path, 0.0, 0.95, &avd_c, &avd0_c, &cv_c, &asym_c, &n_c) == 0);
    printf("  clear 0-0.95 s (%ld frames): Avd %.3f cm (neutral %.3f), c^v %.3f, largest "
           "left/right lean %.3f\n", n_c, avd_c, avd0_c, cv_c, asym_c);
    CHECK(n_c >= 25);
    CHECK(cv_c >= 0.7);
    CHECK(asym_c < 0.03);
}

/* The c^v of every FIT frame of a file, in order (up to max); the count. */
static long read_cv(const char *path, float *cv, long max)
{
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return -1;
    frame_reader_t *r = frame_reader_open(fileno(fp), path);
    frame_t f;
    frame_init(&f);
    char err[128];
    long n = 0;
    while (frame_read(r, &f) == FRAME_OK) {
        frame_fit_t ft;
        if (f.type != FRAME_FIT || frame_fit_decode(&f, &ft, err, sizeof err))
            continue;
        if (n < max)
            cv[n] = ft.c_visual;
        n++;
        frame_fit_release(&ft);
    }
    frame_free(&f);
    frame_reader_close(r);
    fclose(fp);
    return n;
}

/* cv_recover: after the hand (held mouth, 1.24-1.56 s) c^v ramps up instead of jumping back
 * (the expression is still converging from the held one); it only ever lowers c^v, and once
 * the ramp is over (20 frames) the figures are those of --cv-recover 0 exactly. */
static void test_cv_recover(void)
{
    CHECK(mlfit("--cv-recover 0", "lm.frames", "fit_norecover.frames") == 0);
    char p0[256], p1[256];
    snprintf(p0, sizeof p0, "%s/fit_norecover.frames", tmp);
    snprintf(p1, sizeof p1, "%s/fit.frames", tmp);
    static float c0[400], c1[400];
    long n0 = read_cv(p0, c0, 400), n1 = read_cv(p1, c1, 400);
    CHECK(n0 == 159 && n1 == 159);
    if (n0 != 159 || n1 != 159)
        return;
    int lower = 1, ramped = 0, same_after = 1;
    for (long i = 0; i < n0; i++) {
        double t = i / 30.0;
        lower &= c1[i] <= c0[i] + 1e-6f;
        ramped += t > 1.5 && t < 2.3 && c1[i] < 0.8f * c0[i] && c0[i] > 0.3f;
        if (t > 2.6)
            same_after &= fabsf(c1[i] - c0[i]) < 1e-6f;
    }
    printf("  c^v ramp after the hold: %d frames below 0.8 x the unramped c^v\n", ramped);
    CHECK(lower);
    CHECK(ramped >= 3);
    CHECK(same_after);
}

static int mouth_hidden_mode(const char *d, double margin_cm, FILE *out);

/* --mouth-hidden's measurement (the benchmarks' measured occlusion label, issue 14) on the
 * test recording (the hand over the mouth 1.0-1.8 s, held in front of it 1.24-1.56 s): no lip
 * vertex hidden on any frame away from the window (the face's own relief is not an occluder),
 * nearly all hidden while the hand is held over the mouth, and the window's first frames, the
 * hand still on its way in, not counted as hidden. */
static void mouth_hidden_case(const char *rec, const char *what)
{
    char path[256];
    snprintf(path, sizeof path, "%s/mouth_hidden.txt", tmp);
    FILE *fp = fopen(path, "w+");
    CHECK(fp && mouth_hidden_mode(rec, 2.0, fp) == 0);
    if (!fp)
        return;
    rewind(fp);
    char line[256];
    long n = 0, n_clear = 0, clear_hidden = 0, n_held = 0, held_hidden = 0, n_in = 0, in_hidden = 0,
         sparse = 0;
    while (fgets(line, sizeof line, fp)) {
        double t, f;
        unsigned nm, nr, nh;
        if (line[0] == '#' || sscanf(line, "%lf %u %u %u %lf", &t, &nm, &nr, &nh, &f) != 5)
            continue;
        n++;
        if (t < 0.9 || t > 1.9) {
            n_clear++, clear_hidden += nh > 0;
            sparse += nr < nm * 8 / 10;
        } else if (t >= 1.24 && t <= 1.56) {
            n_held++, held_hidden += f >= 0.9;
        } else if (t >= 1.0 && t <= 1.06) {
            n_in++, in_hidden += f >= 0.5;
        }
    }
    fclose(fp);
    printf("  mouth hidden, %s: %ld frames; clear %ld (any vertex hidden on %ld, outside the image "
           "on %ld), held %ld (>= 90 %% hidden on %ld), entering %ld (>= half hidden on %ld)\n",
           what, n, n_clear, clear_hidden, sparse, n_held, held_hidden, n_in, in_hidden);
    CHECK(n >= 150 && n_clear >= 100 && n_held >= 8 && n_in >= 1);
    CHECK(clear_hidden == 0);
    CHECK(sparse == 0);
    CHECK(held_hidden == n_held);
    CHECK(in_hidden == 0);
}

/* The same on the test recording, and with a box held over the mouth of a face 55 cm away: the
 * box is nearer than the depth sensor's range (render_camera_kinect), so no reading at all where
 * the lips are; hidden all the same. */
static void test_mouth_hidden(void)
{
    mouth_hidden_case(dir, "hand at 70 cm");
    char near[256], cmd[1024];
    snprintf(near, sizeof near, "%s/near", tmp);
    snprintf(cmd, sizeof cmd, "%s/avsynth -q --out %s --count 1 --render --size 320x240 "
             "--identity-seed 5 --distance 55 --occluder box --occlude 1.0:1.8", bin, near);
    CHECK(system(cmd) == 0);
    mouth_hidden_case(near, "box at 55 cm");
}

/* The real detector (MediaPipe through facemark) on the same recording: point set 0 (iBUG 68
 * through the map) and 1 (all 468 points on the model's triangles), with depth. */
static void test_real_detector(void)
{
    const char *root = getenv("AVFACE_ROOT"), *models = getenv("AVFACE_MODELS");
    char path[512], cmd[2048];
    if (models && *models)
        snprintf(path, sizeof path, "%s/face_landmark.tflite", models);
    else
        snprintf(path, sizeof path, "%s/build/models/face_landmark.tflite", root ? root : ".");
    if (access(path, R_OK)) {
        printf("PASS real_detector skipped: no face models (%s; scripts/fetch-face-models)\n",
               path);
        return;
    }
    static const char *const pts[2] = {"68", "468"};
    for (int k = 0; k < 2; k++) {
        snprintf(cmd, sizeof cmd, "%s/kinect-grab --replay %s | %s/facemark --points %s > "
                 "%s/real%s.frames", bin, dir, bin, pts[k], tmp, pts[k]);
        CHECK(system(cmd) == 0);
        char in[64], out[64];
        snprintf(in, sizeof in, "real%s.frames", pts[k]);
        snprintf(out, sizeof out, "realfit%s.frames", pts[k]);
        CHECK(mlfit("", in, out) == 0);
        snprintf(path, sizeof path, "%s/%s", tmp, out);
        fit_camera_t cam = camera320();
        figures_t g;
        CHECK(evaluate(dir, path, 1.0, 1.8, &cam, &g) == 0);
        print_figures(k ? "real detector, 468 points" : "real detector, iBUG 68", &g);
        CHECK(g.n_fit == 159 && g.n_tracked >= 155);
        CHECK(g.rot_deg < 3.0);
        CHECK(g.trans_cm < 0.6);
        CHECK(g.reproj_px < (k ? 1.0 : 1.2)); /* 320x240: half the 640x480 pixels */
        CHECK(g.avd_cm < (k ? 0.25 : 0.35));
        CHECK(g.c_occ < 0.5 * g.c_clear);
    }
}

static void test_eval_mode(const char *d, const char *fit, const char *occ)
{
    char err[256];
    char path[256];
    snprintf(path, sizeof path, "%s/camera.json", d);
    FILE *fp = fopen(path, "r");
    fit_camera_t cam = camera320();
    if (fp) {
        if (fscanf(fp, "{\"width\":%d,\"height\":%d,\"fx\":%f,\"fy\":%f,\"cx\":%f,\"cy\":%f", &cam.width,
                   &cam.height, &cam.fx, &cam.fy, &cam.cx, &cam.cy) != 6)
            fprintf(stderr, "camera.json not understood\n");
        fclose(fp);
    }
    double o0 = 1e9, o1 = -1e9;
    if (occ && sscanf(occ, "%lf:%lf", &o0, &o1) != 2)
        o0 = 1e9, o1 = -1e9;
    figures_t g;
    if (evaluate(d, fit, o0, o1, &cam, &g)) {
        snprintf(err, sizeof err, "cannot evaluate %s against %s", fit, d);
        fprintf(stderr, "%s\n", err);
        exit(1);
    }
    printf("{\"frames\":%ld,\"tracked\":%ld,\"clear_frames\":%ld,\"rotation_deg\":%.3f,"
           "\"translation_cm\":%.3f,\"avd_cm\":%.4f,\"avd_max_cm\":%.4f,\"reprojection_px\":%.3f,"
           "\"c_visual_clear\":%.3f,\"c_visual_occluded\":%.3f}\n", g.n_fit, g.n_tracked,
           g.n_clear, g.rot_deg, g.trans_cm, g.avd_cm, g.avd_max, g.reproj_px, g.c_clear, g.c_occ);
}

/* `test_fit --frames DIR FIT_FRAMES [T0:T1[,T0:T1...]]`: one line per FIT frame, "t_s tracked
 * occluded c_visual avd_cm yaw_deg fit_error mouth_w..." (avd against the truth interpolated
 * to the frame's time, lips on the neutral identity as in evaluate(); yaw of the true pose;
 * occluded = inside one of the ranges; then the fitted minus the true weight of each of the
 * model's expressions, then the fitted and the true lip vectors, 3 n_lip numbers each), for scripts/bench.d/fit-heldout.sh's reliability curve and bias
 * figures. */
static int frames_mode(const char *d, const char *fit_path, const char *occ)
{
    double r0[16], r1[16];
    int nr = 0;
    for (const char *p = occ; p && *p && nr < 16;) {
        if (sscanf(p, "%lf:%lf", &r0[nr], &r1[nr]) != 2)
            break;
        nr++;
        p = strchr(p, ',');
        p = p ? p + 1 : NULL;
    }
    uint32_t NI = ml_n_id(model), NE = ml_n_exp(model), n_mouth;
    const uint32_t *mouth = ml_mouth_vertices(model, &n_mouth);
    float *w_id = calloc(NI, sizeof *w_id), *w = calloc(NE, sizeof *w);
    float *lip = malloc(3 * n_mouth * sizeof *lip);
    truth_t tr;
    if (read_truth(d, &tr, w_id, NI, NE))
        return -1;
    ml_subset_t *lips = ml_subset_new(model, mouth, n_mouth, NULL, NULL, 0);
    FILE *fp = fopen(fit_path, "rb");
    float *lip0 = malloc(3 * n_mouth * sizeof *lip0), *w0 = calloc(NE, sizeof *w0);
    if (!fp || !lips || !lip0 || !w0)
        return -1;
    ml_subset_eval(lips, w0, lip0);
    printf("# t_s tracked occluded c_visual avd_cm yaw_deg fit_error avd_neutral_cm");
    for (uint32_t i = 0; i < NE; i++)
        printf(" %s", ml_expr_name(model, i));
    printf("\n");
    frame_reader_t *r = frame_reader_open(fileno(fp), fit_path);
    frame_t f;
    frame_init(&f);
    char err[128];
    while (frame_read(r, &f) == FRAME_OK) {
        frame_fit_t ft;
        if (f.type != FRAME_FIT || frame_fit_decode(&f, &ft, err, sizeof err))
            continue;
        double t = f.t_us / 1e6;
        int occluded = 0;
        for (int k = 0; k < nr; k++)
            occluded |= t >= r0[k] && t <= r1[k];
        float q[4], T[3];
        truth_at(&tr, f.t_us, NE, q, T, w);
        ml_subset_eval(lips, w, lip);
        double avd = 0, avd0 = 0;
        for (uint32_t i = 0; i < n_mouth; i++)
            avd0 += sqrt(pow(lip[3 * i] - lip0[3 * i], 2) + pow(lip[3 * i + 1] - lip0[3 * i + 1], 2) +
                         pow(lip[3 * i + 2] - lip0[3 * i + 2], 2));
        avd0 /= n_mouth;
        for (uint32_t i = 0; i < n_mouth && ft.n_lip == n_mouth; i++)
            avd += sqrt(pow(lip[3 * i] - ft.lip[3 * i], 2) + pow(lip[3 * i + 1] - ft.lip[3 * i + 1], 2) +
                        pow(lip[3 * i + 2] - ft.lip[3 * i + 2], 2));
        avd /= n_mouth;
        /* yaw: rotation about the camera's y axis of the model's forward (+z) axis */
        float fz[3] = {0, 0, 1}, rz[3];
        quat_rotate(q, fz, rz);
        double yaw = atan2(rz[0], rz[2]) * 180 / M_PI;
        printf("%.4f %u %d %.5f %.5f %.2f %.4f %.5f", t, ft.tracked, occluded, ft.c_visual, avd,
               yaw, ft.fit_error, avd0);
        for (uint32_t i = 0; i < NE; i++)
            printf(" %.4f", (i < ft.n_exp ? ft.w_exp[i] : 0) - w[i]);
        /* then the fitted and the true lip vectors, 3 n_lip each */
        for (uint32_t i = 0; i < 3 * n_mouth; i++)
            printf(" %.4f", ft.n_lip == n_mouth ? ft.lip[i] : 0);
        for (uint32_t i = 0; i < 3 * n_mouth; i++)
            printf(" %.4f", lip[i]);
        printf("\n");
        frame_fit_release(&ft);
    }
    frame_free(&f);
    frame_reader_close(r);
    fclose(fp);
    ml_subset_free(lips);
    free(w_id), free(w), free(lip), free(lip0), free(w0), free(tr.t), free(tr.rot), free(tr.trans),
        free(tr.w);
    return 0;
}

/* --true-points DIR: per truth frame of the recording, "t_us u0 v0 ... u467 v467", the
 * MediaPipe points of the face-mesh map (data/face-mediapipe.map) on the true mesh, projected
 * with DIR/camera.json's intrinsics: what a perfect detector would give mlfit (the target of
 * a learned landmark correction, and of facemark's figures). */
static int true_points_mode(const char *d)
{
    char path[512], err[256], js[512];
    const char *root = getenv("AVFACE_ROOT");
    snprintf(path, sizeof path, "%s/data/face-mediapipe.map", root ? root : ".");
    static corr_map_t map;
    uint32_t n_tri, NV = ml_n_vertices(model), NI = ml_n_id(model), NE = ml_n_exp(model);
    const uint32_t *tri = ml_triangles(model, &n_tri);
    if (corr_load(path, &map, err, sizeof err) || corr_check_model(&map, NV, tri, n_tri, err, sizeof err)) {
        fprintf(stderr, "%s\n", err);
        return -1;
    }
    snprintf(path, sizeof path, "%s/camera.json", d);
    FILE *fp = fopen(path, "r");
    size_t n = fp ? fread(js, 1, sizeof js - 1, fp) : 0;
    if (fp)
        fclose(fp);
    js[n] = 0;
    fit_camera_t c = {0};
    const char *k;
    if (!(k = strstr(js, "\"width\":")) || sscanf(k, "\"width\":%d", &c.width) != 1 ||
        !(k = strstr(js, "\"height\":")) || sscanf(k, "\"height\":%d", &c.height) != 1 ||
        !(k = strstr(js, "\"fx\":")) || sscanf(k, "\"fx\":%f", &c.fx) != 1 ||
        !(k = strstr(js, "\"fy\":")) || sscanf(k, "\"fy\":%f", &c.fy) != 1 ||
        !(k = strstr(js, "\"cx\":")) || sscanf(k, "\"cx\":%f", &c.cx) != 1 ||
        !(k = strstr(js, "\"cy\":")) || sscanf(k, "\"cy\":%f", &c.cy) != 1)
        return -1;
    float *w_id = calloc(NI, sizeof *w_id), *w = calloc(NE, sizeof *w);
    float *V = malloc(3 * (size_t)NV * sizeof *V), P[3 * CORR_N_POINTS];
    truth_t tr;
    if (!w_id || !w || !V || read_truth(d, &tr, w_id, NI, NE))
        return -1;
    for (size_t f = 0; f < tr.n; f++) {
        float q[4], T[3];
        truth_at(&tr, tr.t[f], NE, q, T, w);
        ml_eval(model, w_id, w, V);
        corr_eval(&map, V, tri, P);
        printf("%lld", (long long)tr.t[f]);
        for (int i = 0; i < CORR_N_POINTS; i++) {
            float X[3], uv[2] = {0, 0};
            quat_rotate(q, P + 3 * i, X);
            for (int j = 0; j < 3; j++)
                X[j] += T[j];
            fit_project(&c, X, uv);
            printf(" %.3f %.3f", uv[0], uv[1]);
        }
        printf("\n");
    }
    free(w_id), free(w), free(V), free(tr.t), free(tr.rot), free(tr.trans), free(tr.w);
    return 0;
}

/* --true-points3d DIR: as --true-points but 3D, for measuring the face mesh's relative depth
 * z against the truth (issue 10, scripts/bench.d/fit-meshz.sh): per truth frame "t_us", the
 * pose's rotation quaternion (w x y z) and translation (cm), then,
 * per map point, its camera-space X Y Z (cm; the camera looks down -Z, so depth = -Z) and
 * its head-frame (model-space, before the pose) x y z (cm). */
static int true_points3d_mode(const char *d)
{
    char path[512], err[256];
    const char *root = getenv("AVFACE_ROOT");
    snprintf(path, sizeof path, "%s/data/face-mediapipe.map", root ? root : ".");
    static corr_map_t map;
    uint32_t n_tri, NV = ml_n_vertices(model), NI = ml_n_id(model), NE = ml_n_exp(model);
    const uint32_t *tri = ml_triangles(model, &n_tri);
    if (corr_load(path, &map, err, sizeof err) || corr_check_model(&map, NV, tri, n_tri, err, sizeof err)) {
        fprintf(stderr, "%s\n", err);
        return -1;
    }
    float *w_id = calloc(NI, sizeof *w_id), *w = calloc(NE, sizeof *w);
    float *V = malloc(3 * (size_t)NV * sizeof *V), P[3 * CORR_N_POINTS];
    truth_t tr;
    if (!w_id || !w || !V || read_truth(d, &tr, w_id, NI, NE))
        return -1;
    for (size_t f = 0; f < tr.n; f++) {
        float q[4], T[3];
        truth_at(&tr, tr.t[f], NE, q, T, w);
        ml_eval(model, w_id, w, V);
        corr_eval(&map, V, tri, P);
        printf("%lld %.6f %.6f %.6f %.6f %.4f %.4f %.4f", (long long)tr.t[f], q[0], q[1], q[2], q[3],
               T[0], T[1], T[2]);
        for (int i = 0; i < CORR_N_POINTS; i++) {
            float X[3];
            quat_rotate(q, P + 3 * i, X);
            printf(" %.4f %.4f %.4f %.4f %.4f %.4f", X[0] + T[0], X[1] + T[1], X[2] + T[2],
                   P[3 * i], P[3 * i + 1], P[3 * i + 2]);
        }
        printf("\n");
    }
    free(w_id), free(w), free(V), free(tr.t), free(tr.rot), free(tr.trans), free(tr.w);
    return 0;
}

/* --true-pose DIR: per truth frame "t_us qw qx qy qz tx ty tz", the recording's true pose
 * (model to camera, cm): mlfit --pose-oracle's file, to split the fit's error into pose and
 * expression (issue 10). */
static int true_pose_mode(const char *d)
{
    uint32_t NI = ml_n_id(model), NE = ml_n_exp(model);
    float *w_id = calloc(NI, sizeof *w_id);
    truth_t tr;
    if (!w_id || read_truth(d, &tr, w_id, NI, NE))
        return -1;
    for (size_t f = 0; f < tr.n; f++) {
        const float *q = tr.rot + 4 * f, *T = tr.trans + 3 * f;
        printf("%lld %.7f %.7f %.7f %.7f %.5f %.5f %.5f\n", (long long)tr.t[f], q[0], q[1], q[2],
               q[3], T[0], T[1], T[2]);
    }
    free(w_id), free(tr.t), free(tr.rot), free(tr.trans), free(tr.w);
    return 0;
}

/* --mouth-hidden DIR [MARGIN_CM]: how much of the true mouth an occluder hides, measured (issue
 * 14: the benchmarks' "covered" label, the middle of each occlusion window, is a guess about
 * where avsynth's occluder is; this is what the recording shows). Per video frame of recording
 * DIR, "t_s n_mouth n_image n_hidden hidden_fraction": of the model's n_mouth lip vertices
 * (the ones mouth Avd is taken over) on the true mesh (identity, pose and expression of the
 * truth at the frame's time), projected with camera.json's intrinsics, the n_image inside the
 * image and of those the n_hidden whose depth reading (the median of the 3 x 3 pixels around
 * the projection) is nearer than the vertex by more than MARGIN_CM (default 2 cm: the face's
 * own relief in front of a lip vertex at +-35 deg yaw stays within it, measured on clear
 * frames; avsynth's occluder sits ~5 cm in front of the mouth), or that have no reading at
 * all in the 5 x 5 pixels around it (an occluder nearer than the sensor's range, as a box at
 * 55 cm: the scattered holes of the depth noise never empty such a window on a clear frame);
 * hidden_fraction = n_hidden / n_image (0 when none is in the image). Read by
 * scripts/bench.d/fit_summary.py and scripts/train-cv (CV_LABEL=measured). */
static int mouth_hidden_mode(const char *d, double margin_cm, FILE *out)
{
    char err[256];
    uint32_t NI = ml_n_id(model), NE = ml_n_exp(model), NV = ml_n_vertices(model), n_mouth;
    const uint32_t *mouth = ml_mouth_vertices(model, &n_mouth);
    recording_t *rec = recording_open(d, RECORDING_VIDEO, 0, err, sizeof err);
    if (!rec) {
        fprintf(stderr, "test_fit: %s\n", err);
        return -1;
    }
    const image_intrinsics_t *in = recording_intrinsics(rec);
    fit_camera_t c = {in->width, in->height, in->fx, in->fy, in->cx, in->cy};
    float *w_id = calloc(NI, sizeof *w_id), *w = calloc(NE, sizeof *w);
    float *V = malloc(3 * (size_t)NV * sizeof *V);
    truth_t tr;
    int rc = -1;
    if (!w_id || !w || !V || read_truth(d, &tr, w_id, NI, NE))
        goto done;
    fprintf(out, "# t_s n_mouth n_image n_hidden hidden_fraction\n");
    recording_video_t v;
    int k;
    while ((k = recording_next_video(rec, &v, err, sizeof err)) == 1) {
        if (!v.depth_mm || v.width != c.width || v.height != c.height)
            continue;
        fit_depth_t dep = {c, v.depth_mm};
        float q[4], T[3];
        truth_at(&tr, v.t_us, NE, q, T, w);
        ml_eval(model, w_id, w, V);
        uint32_t nr = 0, nh = 0;
        for (uint32_t i = 0; i < n_mouth; i++) {
            float X[3], uv[2], dist;
            quat_rotate(q, V + 3 * (size_t)mouth[i], X);
            for (int j = 0; j < 3; j++)
                X[j] += T[j];
            if (!fit_project(&c, X, uv) || uv[0] < 0 || uv[1] < 0 || uv[0] > c.width - 1 ||
                uv[1] > c.height - 1)
                continue;
            nr++;
            if (fit_depth_at(&dep, &c, uv[0], uv[1], 1, &dist))
                nh += dist < -X[2] - margin_cm;
            else /* no reading in 5 x 5 pixels where a lip is: something too near to range */
                nh += !fit_depth_at(&dep, &c, uv[0], uv[1], 2, &dist);
        }
        fprintf(out, "%.4f %u %u %u %.4f\n", v.t_us / 1e6, n_mouth, nr, nh, nr ? (double)nh / nr : 0.0);
    }
    if (k < 0)
        fprintf(stderr, "test_fit: %s\n", err);
    else
        rc = 0;
    free(tr.t), free(tr.rot), free(tr.trans), free(tr.w);
done:
    recording_close(rec);
    free(w_id), free(w), free(V);
    return rc;
}

/* --lip-basis: the lip vector's rows at the neutral identity, "L0 b_1 ... b_NE" per lip
 * coordinate (x, y, z of each mouth vertex): v = L0 + B w_exp (for analyses in weight space of
 * the lip-vector error, issue 10). */
static int lip_basis_mode(void)
{
    uint32_t NE = ml_n_exp(model), n_mouth;
    const uint32_t *mouth = ml_mouth_vertices(model, &n_mouth);
    ml_subset_t *lips = ml_subset_new(model, mouth, n_mouth, NULL, NULL, 0);
    float *w0 = calloc(NE + 1, sizeof *w0), *L0 = malloc(3 * n_mouth * sizeof *L0);
    if (!lips || !w0 || !L0)
        return -1;
    ml_subset_eval(lips, w0, L0);
    const float *B = ml_subset_basis(lips);
    for (uint32_t r = 0; r < 3 * n_mouth; r++) {
        printf("%.6f", L0[r]);
        for (uint32_t j = 0; j < NE; j++)
            printf(" %.6f", B[(size_t)r * NE + j]);
        printf("\n");
    }
    ml_subset_free(lips);
    free(w0), free(L0);
    return 0;
}

int main(int argc, char **argv)
{
    bin = getenv("BIN");
    if (!bin)
        bin = "bin";
    const char *root = getenv("AVFACE_ROOT");
    char mpath[512];
    snprintf(mpath, sizeof mpath, "%s/data/face.model", root ? root : ".");
    char err[256];
    if (ml_load(mpath, &model, err, sizeof err)) {
        printf("PASS skipped_no_model (%s)\n", err);
        return 0;
    }
    if (argc >= 4 && !strcmp(argv[1], "--frames")) {
        int rc = frames_mode(argv[2], argv[3], argc > 4 ? argv[4] : NULL);
        if (rc)
            fprintf(stderr, "cannot evaluate %s against %s\n", argv[3], argv[2]);
        ml_free(model);
        return rc ? 1 : 0;
    }
    if (argc >= 3 && !strcmp(argv[1], "--true-points3d")) {
        int rc = true_points3d_mode(argv[2]);
        if (rc)
            fprintf(stderr, "cannot compute the true 3D points of %s\n", argv[2]);
        ml_free(model);
        return rc ? 1 : 0;
    }
    if (argc >= 3 && !strcmp(argv[1], "--mouth-hidden")) {
        double margin = argc > 3 ? strtod(argv[3], NULL) : 2.0;
        int rc = -1;
        if (!(margin > 0))
            fprintf(stderr, "test_fit: --mouth-hidden margin '%s' cm: want a number > 0\n", argv[3]);
        else if ((rc = mouth_hidden_mode(argv[2], margin, stdout)))
            fprintf(stderr, "test_fit: cannot measure the hidden mouth of %s (see the line above)\n",
                    argv[2]);
        ml_free(model);
        return rc ? 1 : 0;
    }
    if (argc >= 2 && !strcmp(argv[1], "--lip-basis")) {
        int rc = lip_basis_mode();
        ml_free(model);
        return rc ? 1 : 0;
    }
    if (argc >= 3 && !strcmp(argv[1], "--true-pose")) {
        int rc = true_pose_mode(argv[2]);
        if (rc)
            fprintf(stderr, "cannot read the true pose of %s\n", argv[2]);
        ml_free(model);
        return rc ? 1 : 0;
    }
    if (argc >= 3 && !strcmp(argv[1], "--true-points")) {
        int rc = true_points_mode(argv[2]);
        if (rc)
            fprintf(stderr, "cannot compute the true points of %s\n", argv[2]);
        ml_free(model);
        return rc ? 1 : 0;
    }
    if (argc >= 4 && !strcmp(argv[1], "--eval")) {
        test_eval_mode(argv[2], argv[3], argc > 4 ? argv[4] : NULL);
        ml_free(model);
        return 0;
    }
    char tmpl[] = "/tmp/fit-test-XXXXXX";
    char *base = mkdtemp(tmpl);
    if (!base)
        return 1;
    snprintf(tmp, sizeof tmp, "%s", base);
    snprintf(dir, sizeof dir, "%s/rec", base);
    char cmd[2048];
    snprintf(cmd, sizeof cmd,
             "%s/avsynth -q --out %s --count 1 --render --size 320x240 --identity-seed 5 "
             "--occlude 1.0:1.8 && %s/kinect-grab --replay %s | %s/facemark-sim %s "
             "> %s/lm.frames", bin, dir, bin, dir, bin, dir, tmp);
    if (system(cmd)) {
        printf("FAIL setup: %s\n", cmd);
        return 1;
    }
    RUN(test_simulated_detector);
    RUN(test_fit_accuracy);
    RUN(test_colour_only);
    RUN(test_occluder_hold);
    RUN(test_cv_recover);
    RUN(test_mouth_hidden);
    RUN(test_lost_face_recovery);
    RUN(test_misregistered_depth);
    RUN(test_extreme_pose);
    RUN(test_real_detector);
    snprintf(cmd, sizeof cmd, "rm -rf %s", base);
    if (system(cmd))
        return 1;
    ml_free(model);
    CHECK_EXIT();
}

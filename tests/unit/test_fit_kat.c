/* lib/fit's temporal smoothing of the expression (fit.h: "smooth: temporal weight on
 * ||w_exp - w_exp(t-1)||^2"), measured on the tracker itself, colour-only, with landmarks
 * made here by projecting the face model's 68 landmark vertices (mean identity, given to the
 * tracker, a known expression and pose, a 640x480 pinhole). Known answers:
 *  - the smoothing term pulls towards the previous frame's weights, so on a held expression it
 *    costs nothing once settled: after 40 identical frames the weights with smooth = 100 equal
 *    those with smooth = 0 to 0.01 (a term pulling towards 0 instead would bias every frame);
 *  - on landmarks with 1 px Gaussian jitter the frame-to-frame change of the mouth weights is
 *    less than half as large with smooth = 100 as without (measured 0.0033 vs 0.0108, both runs
 *    on the same jitter; the default smooth = 1 gives 0.0105: barely any effect here).
 * Needs data/face.model (skips without it). */
#include <math.h>
#include <stdlib.h>

#include "check.h"
#include "fit/fit.h"
#include "model/model.h"
#include "util/quat.h"
#include "util/rng.h"

#define SMOOTH 100 /* the default 1 barely moves 1 px jitter here (see above) */
static ml_model_t *model;

enum { NLM = 68, NFR = 40 };

/* Landmarks of expression w (model weights) under the pose for camera c. */
static void make_landmarks(const float *w_id, const float *w, const fit_camera_t *c,
                           const float T[3], float *pts)
{
    uint32_t nl;
    const uint32_t *lm = ml_landmarks(model, &nl);
    float X[3 * NLM];
    ml_eval_subset(model, w_id, w, lm, NLM, X);
    for (int i = 0; i < NLM; i++) {
        float p[3] = {X[3 * i] + T[0], X[3 * i + 1] + T[1], X[3 * i + 2] + T[2]};
        fit_project(c, p, pts + 2 * i);
    }
}

/* Run NFR frames of the expression w (jitter_px Gaussian noise on every point, seeded) with
 * the given smoothing; jaw[] gets the fitted jawOpen per frame, last[] the final weights. */
static int run(float smooth, double jitter_px, const float *w, float *jaw, float *last)
{
    char err[256];
    fit_opts_t o;
    fit_opts_default(&o);
    o.smooth = smooth;
    fit_tracker_t *t = fit_tracker_new(model, &o, err, sizeof err);
    if (!t)
        return -1;
    uint32_t ni = ml_n_id(model), ne = ml_n_exp(model);
    float *w_id = calloc(ni, sizeof *w_id);
    fit_tracker_set_identity(t, w_id);
    fit_camera_t cam = {640, 480, 525, 525, 320, 240};
    const float T[3] = {0, 2, -65};
    float clean[2 * NLM], pts[2 * NLM], conf[NLM];
    make_landmarks(w_id, w, &cam, T, clean);
    for (int i = 0; i < NLM; i++)
        conf[i] = 1;
    rng_t g;
    rng_seed(&g, 99);
    int jaw_i = ml_expr_index(model, "jawOpen"), rc = 0;
    for (int f = 0; f < NFR && !rc; f++) {
        for (int k = 0; k < 2 * NLM; k++)
            pts[k] = clean[k] + (float)(jitter_px * rng_normal(&g));
        fit_landmarks_t lm = {0, 1.0f, NLM, pts, conf};
        fit_result_t res;
        rc = fit_tracker_frame(t, &cam, &lm, NULL, &res, err, sizeof err);
        if (!rc && !res.tracked)
            rc = -2;
        if (!rc) {
            jaw[f] = res.w_exp[jaw_i];
            for (uint32_t j = 0; j < ne; j++)
                last[j] = res.w_exp[j];
        }
    }
    free(w_id);
    fit_tracker_free(t);
    return rc;
}

static void test_smoothing_target_is_previous_frame(void)
{
    uint32_t ne = ml_n_exp(model);
    float *w = calloc(ne, sizeof *w), *a = malloc(ne * sizeof *a), *b = malloc(ne * sizeof *b);
    float jaw0[NFR], jaw1[NFR];
    CHECK(w && a && b);
    w[ml_expr_index(model, "jawOpen")] = 0.45f;
    w[ml_expr_index(model, "mouthSmile_L")] = 0.3f;
    w[ml_expr_index(model, "mouthSmile_R")] = 0.3f;
    CHECK(run(0, 0, w, jaw0, a) == 0);
    CHECK(run(SMOOTH, 0, w, jaw1, b) == 0);
    double d = 0;
    for (uint32_t j = 0; j < ne; j++)
        d = fmax(d, fabs(a[j] - b[j]));
    printf("  held expression, frame %d: jawOpen %.4f unsmoothed, %.4f smoothed; largest "
           "weight difference %.2g\n", NFR, jaw0[NFR - 1], jaw1[NFR - 1], d);
    CHECK(jaw0[NFR - 1] > 0.2f); /* the fit sees the open jaw */
    CHECK(d < 0.01);
    free(w), free(a), free(b);
}

static void test_smoothing_reduces_jitter(void)
{
    uint32_t ne = ml_n_exp(model);
    float *w = calloc(ne, sizeof *w), *a = malloc(ne * sizeof *a);
    float jaw0[NFR], jaw1[NFR];
    CHECK(w && a);
    w[ml_expr_index(model, "jawOpen")] = 0.3f;
    CHECK(run(0, 1.0, w, jaw0, a) == 0);
    CHECK(run(SMOOTH, 1.0, w, jaw1, a) == 0);
    double j0 = 0, j1 = 0;
    for (int f = 11; f < NFR; f++)
        j0 += fabs(jaw0[f] - jaw0[f - 1]), j1 += fabs(jaw1[f] - jaw1[f - 1]);
    j0 /= NFR - 11, j1 /= NFR - 11;
    printf("  1 px jitter: mean |jawOpen(t) - jawOpen(t-1)| %.4f unsmoothed, %.4f smoothed\n",
           j0, j1);
    CHECK(j0 > 0.002); /* the jitter reaches the weights */
    CHECK(j1 < 0.5 * j0);
    free(w), free(a);
}

int main(void)
{
    const char *root = getenv("AVFACE_ROOT");
    char path[1024], err[256];
    snprintf(path, sizeof path, "%s/data/face.model", root ? root : ".");
    if (ml_load(path, &model, err, sizeof err)) {
        printf("SKIP test_fit_kat: no face model (%s)\n", err);
        return 0;
    }
    RUN(test_smoothing_target_is_previous_frame);
    RUN(test_smoothing_reduces_jitter);
    ml_free(model);
    CHECK_EXIT();
}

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
 * And c^v (Eq. 2, colour-only) in absolute terms: on exact landmarks the fitted pose is the
 * one the landmarks were made with (translation to 0.3 cm in x, y, 2 cm in z; rotation to
 * 1 degree) and c^v = 1 (the fit leaves less than the landmark noise); with 1 px jitter on the
 * 20 mouth landmarks c^v equals the documented formula (track.c's visual_confidence:
 * exp(-max(0, sum_i (e_i - 2 (lm_sigma_px z_i / f)^2)) / (20 tol^2)), e_i the squared 2D
 * residual of mouth landmark i in cm at its distance, capped at 1) evaluated here from the
 * returned pose and weights.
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

static void test_cv_absolute_colour_only(void)
{
    char err[256];
    uint32_t ni = ml_n_id(model), ne = ml_n_exp(model), nl;
    const uint32_t *lmv = ml_landmarks(model, &nl);
    float *w_id = calloc(ni, sizeof *w_id), *w = calloc(ne, sizeof *w);
    CHECK(w_id && w);
    w[ml_expr_index(model, "jawOpen")] = 0.3f;
    fit_opts_t o;
    fit_opts_default(&o);
    fit_camera_t cam = {640, 480, 525, 525, 320, 240};
    const float T[3] = {3, 2, -65};
    float clean[2 * NLM], pts[2 * NLM], conf[NLM];
    make_landmarks(w_id, w, &cam, T, clean);
    for (int i = 0; i < NLM; i++)
        conf[i] = 1;
    for (int jitter = 0; jitter <= 1; jitter++) {
        fit_tracker_t *t = fit_tracker_new(model, &o, err, sizeof err);
        CHECK(t);
        fit_tracker_set_identity(t, w_id);
        rng_t g;
        rng_seed(&g, 5);
        fit_result_t res;
        for (int f = 0; f < 10; f++) {
            for (int k = 0; k < 2 * NLM; k++)
                pts[k] = clean[k] + (jitter && k >= 2 * 48 ? (float)rng_normal(&g) : 0.0f);
            fit_landmarks_t lm = {0, 1.0f, NLM, pts, conf};
            CHECK(fit_tracker_frame(t, &cam, &lm, NULL, &res, err, sizeof err) == 0);
            CHECK(res.tracked);
        }
        /* Eq. 2 as documented, from the returned fit */
        float X[3 * 20];
        CHECK(ml_eval_subset(model, w_id, res.w_exp, lmv + 48, 20, X) == 0);
        double sum = 0, noise = 0;
        for (int i = 0; i < 20; i++) {
            float p[3], uv[2];
            quat_rotate(res.rotation, X + 3 * i, p);
            for (int k = 0; k < 3; k++)
                p[k] += res.translation[k];
            CHECK(fit_project(&cam, p, uv));
            double z = -p[2], du = (uv[0] - pts[2 * (48 + i)]) * z / cam.fx,
                   dv = (uv[1] - pts[2 * (48 + i) + 1]) * z / cam.fy,
                   sg = o.lm_sigma_px * z / cam.fx;
            sum += fmin(1.0, du * du + dv * dv), noise += 2 * sg * sg;
        }
        double excess = fmax(0, (sum - noise) / 20);
        double want = exp(-excess / ((double)o.cv_tol_2d_cm * o.cv_tol_2d_cm));
        float q0[4] = {1, 0, 0, 0};
        double ang = fit_quat_angle_deg(res.rotation, q0);
        printf("  %s: T (%.2f, %.2f, %.2f) cm, rotation %.2f deg, c^v %.4f, by Eq. 2 %.4f\n",
               jitter ? "1 px mouth jitter" : "exact landmarks", res.translation[0],
               res.translation[1], res.translation[2], ang, res.c_visual, want);
        CHECK_NEAR(res.translation[0], T[0], 0.3);
        CHECK_NEAR(res.translation[1], T[1], 0.3);
        CHECK_NEAR(res.translation[2], T[2], 2.0);
        CHECK(ang < 1.0);
        CHECK_NEAR(res.mouth_seen, 1, 1e-6);
        CHECK_NEAR(res.c_visual, want, 0.02);
        if (jitter)
            CHECK(res.c_visual > 0.02 && res.c_visual < 0.9); /* a value the formula decides */
        else
            CHECK(res.c_visual > 0.99);
        fit_tracker_free(t);
    }
    free(w_id), free(w);
}

/* exp_gain_2d (issue 10, session 11): colour-only, the FIT's mouth weights are the fitted ones
 * times the gain, at most 1, and the lip vector is that of the output weights; the pose, c^v
 * and the other weights are the fit's own (the tracker's state keeps the fitted weights). */
static void test_exp_gain_colour_only(void)
{
    char err[256];
    uint32_t ni = ml_n_id(model), ne = ml_n_exp(model), n_mouth;
    const uint32_t *mouth = ml_mouth_vertices(model, &n_mouth);
    float *w_id = calloc(ni, sizeof *w_id), *w = calloc(ne, sizeof *w);
    float *out[2] = {malloc(ne * sizeof(float)), malloc(ne * sizeof(float))};
    float *lipw = malloc(3 * n_mouth * sizeof *lipw), *lip1 = malloc(3 * n_mouth * sizeof *lip1);
    CHECK(w_id && w && out[0] && out[1] && lipw && lip1);
    int jaw = ml_expr_index(model, "jawOpen"), sm = ml_expr_index(model, "mouthSmile_L");
    w[jaw] = 0.3f, w[sm] = 0.4f, w[ml_expr_index(model, "mouthSmile_R")] = 0.4f;
    fit_camera_t cam = {640, 480, 525, 525, 320, 240};
    const float T[3] = {1, 2, -65};
    float pts[2 * NLM], conf[NLM];
    make_landmarks(w_id, w, &cam, T, pts);
    for (int i = 0; i < NLM; i++)
        conf[i] = 1;
    fit_result_t res[2];
    fit_tracker_t *t[2];
    for (int k = 0; k < 2; k++) {
        fit_opts_t o;
        fit_opts_default(&o);
        o.exp_gain_2d = k ? 1.5f : 1.0f;
        t[k] = fit_tracker_new(model, &o, err, sizeof err);
        CHECK(t[k]);
        fit_tracker_set_identity(t[k], w_id);
        for (int f = 0; f < 10; f++) {
            fit_landmarks_t lm = {0, 1.0f, NLM, pts, conf};
            CHECK(fit_tracker_frame(t[k], &cam, &lm, NULL, &res[k], err, sizeof err) == 0);
        }
        for (uint32_t j = 0; j < ne; j++)
            out[k][j] = res[k].w_exp[j];
    }
    int scaled = 0, same = 0;
    for (uint32_t j = 0; j < ne; j++) {
        float g = fminf(1, 1.5f * out[0][j]);
        if (fabsf(out[1][j] - out[0][j]) < 1e-6f)
            same++; /* not a mouth weight, or 0 */
        else if (fabsf(out[1][j] - g) < 1e-5f)
            scaled++;
    }
    printf("  gain 1.5: jawOpen %.4f -> %.4f, mouthSmile_L %.4f -> %.4f; %d weights scaled, %d "
           "unchanged of %u; c^v %.4f / %.4f\n", out[0][jaw], out[1][jaw], out[0][sm], out[1][sm],
           scaled, same, ne, res[0].c_visual, res[1].c_visual);
    CHECK(out[0][jaw] > 0.15f);
    CHECK_NEAR(out[1][jaw], fminf(1, 1.5f * out[0][jaw]), 1e-5);
    CHECK_NEAR(out[1][sm], fminf(1, 1.5f * out[0][sm]), 1e-5);
    CHECK(scaled >= 3 && scaled + same == (int)ne);
    CHECK_NEAR(res[1].c_visual, res[0].c_visual, 1e-6);
    for (int k = 0; k < 4; k++)
        CHECK_NEAR(res[1].rotation[k], res[0].rotation[k], 1e-6);
    /* the lip vector is the output weights' (mouth vertices on the neutral identity) */
    CHECK(ml_eval_subset(model, NULL, out[1], mouth, n_mouth, lipw) == 0);
    CHECK(ml_eval_subset(model, NULL, out[0], mouth, n_mouth, lip1) == 0);
    double dl = 0, d01 = 0;
    for (uint32_t i = 0; i < 3 * n_mouth; i++)
        dl = fmax(dl, fabs(lipw[i] - res[1].lip[i])), d01 = fmax(d01, fabs(lip1[i] - lipw[i]));
    CHECK(dl < 1e-4 && d01 > 0.05);
    for (int k = 0; k < 2; k++)
        fit_tracker_free(t[k]);
    free(w_id), free(w), free(out[0]), free(out[1]), free(lipw), free(lip1);
}

int main(void)
{
    char path[1024], err[256];
    if (ml_load(check_root_path("data/face.model", path, sizeof path), &model, err, sizeof err)) {
        printf("SKIP test_fit_kat: no face model (%s)\n", err);
        return 0;
    }
    RUN(test_smoothing_target_is_previous_frame);
    RUN(test_smoothing_reduces_jitter);
    RUN(test_cv_absolute_colour_only);
    RUN(test_exp_gain_colour_only);
    ml_free(model);
    CHECK_EXIT();
}

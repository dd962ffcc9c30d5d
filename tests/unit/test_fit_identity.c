/* lib/fit's identity frames when the speaker does not start neutral (fit_opts_t.id_joint):
 * colour-only, landmarks made here by projecting the face model's 68 landmark vertices of a
 * known identity (seeded, weights ~ N(0, 0.7^2) as avsynth draws them) under a fixed pose on a
 * 640x480 pinhole, the mouth already open in every frame (jawOpen 0.35, mouthStretch 0.2 a
 * side) from the first one. The paper's identity fit (id_joint 0) fixes w_expr = 0 on the
 * identity frames, so the open mouth goes into w_id and the fitted jawOpen afterwards comes out
 * short of the truth; the joint passes (the default) explain it by the expression. Known
 * answers: after 30 frames the lip vector (mouth vertices on the neutral identity) is closer
 * to the true one with the joint passes than without, by at least a fifth of the paper
 * fit's error (measured 0.56 vs 0.40 cm); and on a neutral start both give the same lips
 * (within 0.01 cm; measured 0.209 vs 0.213), so the passes cost nothing on the paper's
 * protocol.
 * Needs data/face.model (skips without it). */
#include <math.h>
#include <stdlib.h>

#include "check.h"
#include "fit/fit.h"
#include "model/model.h"
#include "util/rng.h"

static ml_model_t *model;

enum { NLM = 68, NFR = 30, NCLOSED = 6 };

/* Mean lip-vector distance (cm) to the truth after NFR frames of expression w (w0 on the first
 * three, the identity frames, then wc on the next NCLOSED) with id_joint passes and id_closed;
 * -1 on a tracker error. */
static float id_open;     /* fit_opts_t.id_open of run_closed's tracker */
static int id_closed_run; /* and its id_closed_run (0: the default) */

static double run_closed(int id_joint, float id_closed, const float *w_id, const float *w0,
                         const float *wc, const float *w)
{
    char err[256];
    fit_opts_t o;
    fit_opts_default(&o);
    o.id_joint = id_joint;
    o.id_closed = id_closed;
    o.id_open = id_open;
    if (id_closed_run)
        o.id_closed_run = id_closed_run;
    fit_tracker_t *t = fit_tracker_new(model, &o, err, sizeof err);
    if (!t)
        return -1;
    uint32_t nl, n_mouth;
    const uint32_t *lm = ml_landmarks(model, &nl);
    ml_mouth_vertices(model, &n_mouth);
    fit_camera_t cam = {640, 480, 525, 525, 320, 240};
    const float T[3] = {0, 2, -65};
    float X[3 * NLM], pts[2 * NLM], conf[NLM];
    for (int i = 0; i < NLM; i++)
        conf[i] = 1;
    fit_result_t res;
    int rc = 0;
    for (int f = 0; f < NFR && !rc; f++) {
        ml_eval_subset(model, w_id, f < 3 ? w0 : f < 3 + NCLOSED ? wc : w, lm, NLM, X);
        for (int i = 0; i < NLM; i++) {
            float p[3] = {X[3 * i] + T[0], X[3 * i + 1] + T[1], X[3 * i + 2] + T[2]};
            fit_project(&cam, p, pts + 2 * i);
        }
        fit_landmarks_t in = {0, 1.0f, NLM, pts, conf};
        rc = fit_tracker_frame(t, &cam, &in, NULL, &res, err, sizeof err);
        if (!rc && !res.tracked)
            rc = -2;
    }
    double d = -1;
    if (!rc) {
        const uint32_t *mouth = ml_mouth_vertices(model, &n_mouth);
        float *lip = malloc(3 * (size_t)n_mouth * sizeof *lip);
        if (lip && !ml_eval_subset(model, NULL, w, mouth, n_mouth, lip)) {
            d = 0;
            for (uint32_t i = 0; i < n_mouth; i++)
                d += sqrt(pow(lip[3 * i] - res.lip[3 * i], 2) +
                          pow(lip[3 * i + 1] - res.lip[3 * i + 1], 2) +
                          pow(lip[3 * i + 2] - res.lip[3 * i + 2], 2));
            d /= n_mouth;
        }
        free(lip);
    }
    fit_tracker_free(t);
    return d;
}

static double run(int id_joint, const float *w_id, const float *w0, const float *w)
{
    return run_closed(id_joint, 0, w_id, w0, w, w);
}

static void test_open_mouth_start(void)
{
    uint32_t ni = ml_n_id(model), ne = ml_n_exp(model);
    float *w_id = calloc(ni, sizeof *w_id), *w = calloc(ne, sizeof *w), *w0 = calloc(ne, sizeof *w0);
    CHECK(w_id && w && w0);
    rng_t g;
    rng_seed(&g, 4242);
    for (uint32_t j = 0; j < ni; j++)
        w_id[j] = (float)(0.7 * rng_normal(&g));
    int jaw = ml_expr_index(model, "jawOpen"), sl = ml_expr_index(model, "mouthStretch_L"),
        sr = ml_expr_index(model, "mouthStretch_R");
    CHECK(jaw >= 0 && sl >= 0 && sr >= 0);
    w[jaw] = 0.35f, w[sl] = w[sr] = 0.2f;
    double paper = run(0, w_id, w, w), joint = run(4, w_id, w, w);
    printf("  open mouth from frame 0: lip error %.3f cm (paper's neutral identity fit), %.3f cm "
           "(4 joint passes)\n", paper, joint);
    CHECK(paper > 0 && joint >= 0);
    CHECK(joint < paper * 0.8);
    double paper_n = run(0, w_id, w0, w), joint_n = run(4, w_id, w0, w);
    printf("  neutral start: %.3f cm and %.3f cm\n", paper_n, joint_n);
    CHECK(paper_n >= 0 && joint_n >= 0);
    CHECK(fabs(paper_n - joint_n) < 0.01);
    free(w_id), free(w), free(w0);
}

/* id_closed: the speaker starts mid-word with the mouth wide open (jawOpen 0.6, mouthLowerDown
 * 0.3 a side, as n9b-gcathy's first frames), closes it (neutral) for NCLOSED frames, then
 * speaks (the open-mouth test's expression). The joint passes leave part of the wide-open
 * mouth in w_id; with id_closed the identity is fitted again on the closed frames. Known
 * answers: the final lip error at least a fifth lower with it; on a neutral start (lips
 * closed in the identity frames) no refit: the same lips as without to 1e-6 cm; nor with
 * id_open above the open start's gap; id_closed_run 3 refits as well, NCLOSED + 1 (the
 * lips never closed that long) does not. */
static void test_closed_refit(void)
{
    uint32_t ni = ml_n_id(model), ne = ml_n_exp(model);
    float *w_id = calloc(ni, sizeof *w_id), *w = calloc(ne, sizeof *w),
          *w0 = calloc(ne, sizeof *w0), *wo = calloc(ne, sizeof *wo);
    CHECK(w_id && w && w0 && wo);
    rng_t g;
    rng_seed(&g, 4243);
    for (uint32_t j = 0; j < ni; j++)
        w_id[j] = (float)(0.7 * rng_normal(&g));
    int jaw = ml_expr_index(model, "jawOpen"), sl = ml_expr_index(model, "mouthStretch_L"),
        sr = ml_expr_index(model, "mouthStretch_R"), dl = ml_expr_index(model, "mouthLowerDown_L"),
        dr = ml_expr_index(model, "mouthLowerDown_R");
    CHECK(jaw >= 0 && sl >= 0 && sr >= 0 && dl >= 0 && dr >= 0);
    w[jaw] = 0.35f, w[sl] = w[sr] = 0.2f;
    wo[jaw] = 0.6f, wo[dl] = wo[dr] = 0.3f;
    double off = run_closed(4, 0, w_id, wo, w0, w), on = run_closed(4, 0.1f, w_id, wo, w0, w);
    printf("  wide open from frame 0, closed at frames 3-%d: lip error %.3f cm without "
           "id_closed, %.3f cm with 0.1\n", 2 + NCLOSED, off, on);
    CHECK(off > 0 && on >= 0);
    CHECK(on < off * 0.8);
    /* id_open over the start's gap: the identity frames do not count as apart, no refit */
    id_open = 0.95f;
    double on_o = run_closed(4, 0.1f, w_id, wo, w0, w);
    id_open = 0;
    printf("  the same with id_open 0.95 (no refit): %.4f cm\n", on_o);
    CHECK(fabs(on_o - off) < 1e-6);
    /* id_closed_run: 3 closed frames in a row (of NCLOSED) still refit; NCLOSED + 1 never */
    id_closed_run = 3;
    double on_r3 = run_closed(4, 0.1f, w_id, wo, w0, w);
    id_closed_run = NCLOSED + 1;
    double on_rn = run_closed(4, 0.1f, w_id, wo, w0, w);
    id_closed_run = 0;
    printf("  id_closed_run 3: %.3f cm; %d: %.4f cm (no refit)\n", on_r3, NCLOSED + 1, on_rn);
    CHECK(on_r3 >= 0 && on_r3 < off * 0.8);
    CHECK(fabs(on_rn - off) < 1e-6);
    double off_n = run_closed(4, 0, w_id, w0, w0, w), on_n = run_closed(4, 0.1f, w_id, w0, w0, w);
    printf("  neutral start: %.4f cm and %.4f cm\n", off_n, on_n);
    CHECK(off_n >= 0 && fabs(off_n - on_n) < 1e-6);
    free(w_id), free(w), free(w0), free(wo);
}

int main(void)
{
    char path[1024], err[256];
    if (ml_load(check_root_path("data/face.model", path, sizeof path), &model, err, sizeof err)) {
        printf("SKIP test_fit_identity: no face model (%s)\n", err);
        return 0;
    }
    RUN(test_open_mouth_start);
    RUN(test_closed_refit);
    ml_free(model);
    CHECK_EXIT();
}

/* lib/compose (Sec. 5.4) on the real face model data/face.model: identity when both inputs
 * agree, mouth-only and brow-only expressions taken from the right input, the composed mouth
 * region closer to B w^M than B w^exp is, and the least-squares optimality of the projection
 * checked against the basis directly (normal equations), not through compose's matrices. */
#include <string.h>

#include "check.h"
#include "compose/compose.h"
#include "model/model.h"

static ml_model_t *model;
static compose_t *comp;
static float *B, *base; /* 3V x n_exp, row-major; 3V */
static uint8_t *mask;
static size_t V, NE;

static void fill(float *w, unsigned seed, float lo, float hi)
{
    unsigned s = seed * 2654435761u + 1;
    for (size_t i = 0; i < NE; i++) {
        s = s * 1103515245u + 12345u;
        w[i] = lo + (hi - lo) * (float)((s >> 8) & 0xffff) / 65535.0f;
    }
}

static void test_equal_inputs_give_the_input(void)
{
    float w[64], out[64];
    CHECK(NE <= 64);
    for (unsigned seed = 1; seed <= 5; seed++) {
        fill(w, seed, 0.1f, 0.9f);
        compose_apply(comp, w, w, out);
        for (size_t i = 0; i < NE; i++)
            CHECK_NEAR(out[i], w[i], 1e-4);
    }
}

static void test_no_mouth_gives_w_exp(void)
{
    float w[64], out[64];
    fill(w, 7, -0.2f, 1.2f);
    compose_apply(comp, NULL, w, out);
    for (size_t i = 0; i < NE; i++)
        CHECK_NEAR(out[i], w[i] < 0 ? 0 : w[i] > 1 ? 1 : w[i], 0);
}

static void test_mouth_only_from_w_mouth(void)
{
    int jaw = ml_expr_index(model, "jawOpen");
    CHECK(jaw >= 0);
    float wm[64] = {0}, we[64] = {0}, out[64];
    wm[jaw] = 0.8f;
    compose_apply(comp, wm, we, out);
    CHECK_NEAR(out[jaw], 0.8, 0.05); /* the mouth's jawOpen wins over the visual 0 */
    /* the other way round: a visual jawOpen is overridden by the mouth's closed jaw */
    memset(wm, 0, sizeof wm);
    we[jaw] = 0.8f;
    compose_apply(comp, wm, we, out);
    CHECK(out[jaw] < 0.05);
}

static void test_brow_only_from_w_exp(void)
{
    int brow = ml_expr_index(model, "browInnerUp_L"); /* ICT splits it into _L and _R */
    CHECK(brow >= 0);
    float wm[64] = {0}, we[64] = {0}, out[64];
    we[brow] = 0.7f;
    compose_apply(comp, wm, we, out);
    CHECK_NEAR(out[brow], 0.7, 0.02);
    memset(we, 0, sizeof we);
    wm[brow] = 0.7f; /* a brow raise in the mouth vector is ignored */
    compose_apply(comp, wm, we, out);
    CHECK(out[brow] < 0.02);
}

/* Sum over mouth-region coordinates of (B (a - b))^2. */
static double mouth_dist2(const float *a, const float *b)
{
    double s = 0;
    for (size_t v = 0; v < V; v++) {
        if (!mask[v])
            continue;
        for (int k = 0; k < 3; k++) {
            const float *row = B + (3 * v + (size_t)k) * NE;
            double d = 0;
            for (size_t j = 0; j < NE; j++)
                d += row[j] * ((double)a[j] - b[j]);
            s += d * d;
        }
    }
    return s;
}

static void test_mouth_region_follows_w_mouth(void)
{
    float wm[64], we[64], out[64];
    for (unsigned seed = 11; seed <= 13; seed++) {
        fill(wm, seed, 0.0f, 0.6f);
        fill(we, seed + 100, 0.0f, 0.6f);
        compose_apply(comp, wm, we, out);
        double composed = mouth_dist2(out, wm), visual = mouth_dist2(we, wm);
        CHECK(visual > 0);
        CHECK(composed < 0.5 * visual);
    }
}

/* Unclamped w = P_M w^M + P_R w^exp must satisfy B^T (B w - y) = 0 with
 * y = M B w^M + (I - M) B w^exp: the least-squares solution that B+ gives. */
static void test_normal_equations(void)
{
    float wm[64], we[64];
    double w[64], g[64] = {0}, gscale[64] = {0};
    fill(wm, 21, 0.0f, 1.0f);
    fill(we, 22, 0.0f, 1.0f);
    const double *pm = compose_pm(comp), *pr = compose_pr(comp);
    for (size_t i = 0; i < NE; i++) {
        w[i] = 0;
        for (size_t j = 0; j < NE; j++)
            w[i] += pm[i * NE + j] * wm[j] + pr[i * NE + j] * we[j];
    }
    for (size_t r = 0; r < 3 * V; r++) {
        const float *row = B + r * NE;
        double bw = 0, y = 0;
        for (size_t j = 0; j < NE; j++) {
            bw += row[j] * w[j];
            y += row[j] * (double)(mask[r / 3] ? wm[j] : we[j]);
        }
        for (size_t j = 0; j < NE; j++) {
            g[j] += row[j] * (bw - y);
            gscale[j] += fabs(row[j] * y);
        }
    }
    for (size_t j = 0; j < NE; j++)
        CHECK(fabs(g[j]) <= 1e-4 * (gscale[j] + 1e-9));
}

/* compose's defaults (the auto mouth region: lips' and chin's skin added to the model's mouth
 * region; the prior 0.01 towards the shape-wise choice): a mouth vector with only one mouth
 * shape gives that shape and moves no brow or eye shape; with ICT's own mouth region (teeth,
 * gums, socket) and the plain B+ the chin lies outside M and other shapes take up the jaw. */
static void test_auto_region_no_leak(void)
{
    char err[256];
    compose_t *a = compose_new(model, NULL, COMPOSE_REGION_AUTO, NULL, 0.01, err, sizeof err);
    CHECK(a != NULL);
    if (!a)
        return;
    CHECK(compose_region_vertices(a) > compose_region_vertices(comp));
    const char *shapes[] = {"jawOpen", "mouthSmile_L", "mouthFunnel"};
    float wm[64] = {0}, we[64] = {0}, out[64], out_paper[64];
    for (int s = 0; s < 3; s++) {
        int k = ml_expr_index(model, shapes[s]);
        CHECK(k >= 0);
        memset(wm, 0, sizeof wm);
        wm[k] = 0.8f;
        compose_apply(a, wm, we, out);
        compose_apply(comp, wm, we, out_paper);
        CHECK_NEAR(out[k], 0.8, 0.03);
        double leak = 0, leak_paper = 0; /* the largest weight of any other shape */
        for (size_t j = 0; j < NE; j++)
            if ((int)j != k) {
                leak = out[j] > leak ? out[j] : leak;
                leak_paper = out_paper[j] > leak_paper ? out_paper[j] : leak_paper;
            }
        printf("# %s 0.8 in w^M: largest other weight %.3f (defaults), %.3f (ICT mouth region, "
               "plain B+)\n", shapes[s], leak, leak_paper);
        CHECK(leak < 0.05);
        CHECK(leak_paper > leak);
    }
    /* a brow raise still comes from the visual weights */
    int brow = ml_expr_index(model, "browInnerUp_L");
    memset(wm, 0, sizeof wm);
    we[brow] = 0.7f;
    compose_apply(a, wm, we, out);
    CHECK_NEAR(out[brow], 0.7, 0.03);
    compose_free(a);
}

static void test_bad_region(void)
{
    char err[256] = "";
    CHECK(compose_new(model, NULL, "elbow", NULL, 0.0, err, sizeof err) == NULL);
    CHECK(strstr(err, "elbow") && strstr(err, "mouth"));
}

int main(void)
{
    const char *root = getenv("AVFACE_ROOT");
    char mpath[512], err[256];
    snprintf(mpath, sizeof mpath, "%s/data/face.model", root ? root : ".");
    if (ml_load(mpath, &model, err, sizeof err)) {
        printf("PASS skipped_no_model (%s)\n", err);
        return 0;
    }
    comp = compose_new(model, NULL, ML_REGION_MOUTH, NULL, 0.0, err, sizeof err);
    if (!comp) {
        printf("FAIL compose_new: %s\n", err);
        return 1;
    }
    V = ml_n_vertices(model), NE = ml_n_exp(model);
    B = malloc(3 * V * NE * sizeof *B), base = malloc(3 * V * sizeof *base), mask = malloc(V);
    if (!B || !base || !mask || ml_expr_basis(model, NULL, base, B) ||
        ml_region_mask(model, (uint32_t)ml_region_index(model, ML_REGION_MOUTH), mask))
        return 1;
    RUN(test_equal_inputs_give_the_input);
    RUN(test_no_mouth_gives_w_exp);
    RUN(test_mouth_only_from_w_mouth);
    RUN(test_brow_only_from_w_exp);
    RUN(test_mouth_region_follows_w_mouth);
    RUN(test_normal_equations);
    RUN(test_auto_region_no_leak);
    RUN(test_bad_region);
    compose_free(comp);
    ml_free(model);
    free(B), free(base), free(mask);
    CHECK_EXIT();
}

/* lib/compose's prior (compose.h): with prior p > 0 the composed weights minimise
 *   ||B w - y||^2 + l ||w - w0||^2,  y = M B w^M + (I - M) B w^exp,  l = p trace(B^T B) / n,
 * w0 the mouth/jaw shapes (names jaw*, mouth*, cheekPuff) from w^M, the rest from w^exp. The
 * test checks the stationarity condition B^T (B w - y) + l (w - w0) = 0 against the model's
 * basis directly (not compose's matrices), for p = 0.05 on the paper's form (every vertex a
 * row of B, ICT's mouth region as M). test_compose checks p = 0 only. Needs data/face.model. */
#include <string.h>

#include "check.h"
#include "compose/compose.h"
#include "model/model.h"

static int mouth_or_jaw(const char *name)
{
    return !strncmp(name, "jaw", 3) || !strncmp(name, "mouth", 5) || !strncmp(name, "cheekPuff", 9);
}

static void test_prior_stationarity(void)
{
    char path[1024], err[256];
    ml_model_t *m;
    if (ml_load(check_root_path("data/face.model", path, sizeof path), &m, err, sizeof err))
        SKIP("no face model: %s", err);
    const double p = 0.05;
    compose_t *c = compose_new(m, NULL, ML_REGION_MOUTH, NULL, p, err, sizeof err);
    CHECK(c);
    size_t V = ml_n_vertices(m), n = ml_n_exp(m);
    CHECK(n <= 64 && compose_n_exp(c) == n);
    float *B = malloc(3 * V * n * sizeof *B), *base = malloc(3 * V * sizeof *base);
    uint8_t *mask = malloc(V);
    CHECK(B && base && mask);
    CHECK(ml_expr_basis(m, NULL, base, B) == 0);
    CHECK(ml_region_mask(m, (uint32_t)ml_region_index(m, ML_REGION_MOUTH), mask) == 0);
    double tr = 0;
    for (size_t k = 0; k < 3 * V * n; k++)
        tr += (double)B[k] * B[k];
    const double l = p * tr / (double)n;
    float wm[64], we[64];
    double w[64], w0[64], g[64], scale[64];
    unsigned s = 12345;
    for (size_t j = 0; j < n; j++) {
        s = s * 1103515245u + 12345u;
        wm[j] = (float)((s >> 8) & 0xffff) / 65535.0f;
        s = s * 1103515245u + 12345u;
        we[j] = (float)((s >> 8) & 0xffff) / 65535.0f;
        w0[j] = mouth_or_jaw(ml_expr_name(m, (uint32_t)j)) ? wm[j] : we[j];
    }
    const double *pm = compose_pm(c), *pr = compose_pr(c);
    for (size_t i = 0; i < n; i++) {
        w[i] = 0;
        for (size_t j = 0; j < n; j++)
            w[i] += pm[i * n + j] * wm[j] + pr[i * n + j] * we[j];
        g[i] = l * (w[i] - w0[i]);
        scale[i] = l * (fabs(w[i]) + fabs(w0[i]));
    }
    for (size_t r = 0; r < 3 * V; r++) {
        const float *row = B + r * n;
        double bw = 0, y = 0;
        for (size_t j = 0; j < n; j++) {
            bw += row[j] * w[j];
            y += row[j] * (double)(mask[r / 3] ? wm[j] : we[j]);
        }
        for (size_t j = 0; j < n; j++) {
            g[j] += row[j] * (bw - y);
            scale[j] += fabs(row[j] * y);
        }
    }
    double worst = 0, moved = 0;
    for (size_t j = 0; j < n; j++) {
        worst = fmax(worst, fabs(g[j]) / (scale[j] + 1e-12));
        moved = fmax(moved, fabs(w[j] - w0[j]));
    }
    printf("  prior %.2f (l = %.4g): worst relative gradient %.3g; largest |w - w0| %.3f\n", p,
           l, worst, moved);
    CHECK(moved > 0.01); /* the geometry still decides somewhere */
    CHECK(worst < 1e-4);
    compose_free(c);
    free(B), free(base), free(mask);
    ml_free(m);
}

int main(void)
{
    RUN(test_prior_stationarity);
    CHECK_EXIT();
}

/* Sec. 5.4 composition: P_M = B+ M B and P_R = B+ (I - M) B, precomputed (contract in
 * compose.h). B+ = (B^T B)+ B^T, so P_M = G+ H and P_R = G+ (G - H) with G = B^T B and
 * H = B^T M B = (MB)^T (MB) (M is a 0/1 diagonal, so M = M^T M). G+ comes from the symmetric
 * eigendecomposition (LAPACKE_dsyevd), dropping eigenvalues below 1e-12 of the largest, which is
 * the pseudo-inverse also when some expression leaves the mesh unchanged. With a domain region D
 * the rows of B are those of D's vertices only (B_D+ (M B)_D ...): the least squares then
 * ignores geometry outside D (ICT's teeth, gums and mouth socket, which dominate B^T B). */
#include "compose/compose.h"

#include <cblas.h>
#include <lapacke.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/err.h"

struct compose {
    size_t n_exp, region_vertices;
    double *pm, *pr; /* n_exp x n_exp, row-major */
};

void compose_free(compose_t *c)
{
    if (!c)
        return;
    free(c->pm), free(c->pr);
    free(c);
}

/* The list of the model's region names, for the error message. */
static void region_list(const ml_model_t *m, char *buf, size_t cap)
{
    size_t pos = 0;
    buf[0] = 0;
    for (uint32_t r = 0; r < ml_n_regions(m) && pos + 1 < cap; r++) {
        int k = snprintf(buf + pos, cap - pos, "%s%s", r ? ", " : "", ml_region_name(m, r));
        if (k < 0)
            break;
        pos += (size_t)k;
    }
}

/* A mouth or jaw expression: the shapes the lip motion regressor's w^M stands for. */
static int mouth_shape(const char *name)
{
    return !strncmp(name, "jaw", 3) || !strncmp(name, "mouth", 5) || !strncmp(name, "cheekPuff", 9);
}

/* COMPOSE_REGION_AUTO: the model's mouth region, plus every vertex that the mouth and jaw
 * shapes move more than all the other shapes together (sum of squared displacements): the
 * lips' and chin's skin, which ICT's "mouth" region (teeth, gums, socket and the lips' inner
 * rim) leaves out. Without them the chin of w^M is outside M and the least squares explains
 * the open jaw of the inside with the other shapes (brows among them). */
static void auto_mask(const ml_model_t *m, const float *B, uint8_t *mask)
{
    const size_t V = ml_n_vertices(m), n = ml_n_exp(m);
    int ri = ml_region_index(m, ML_REGION_MOUTH);
    if (ri >= 0)
        ml_region_mask(m, (uint32_t)ri, mask);
    else
        memset(mask, 0, V);
    for (size_t v = 0; v < V; v++) {
        double em = 0, eo = 0;
        for (size_t k = 0; k < 3; k++)
            for (size_t j = 0; j < n; j++) {
                double b = B[(3 * v + k) * n + j];
                if (mouth_shape(ml_expr_name(m, (uint32_t)j)))
                    em += b * b;
                else
                    eo += b * b;
            }
        if (em > eo && em > 0)
            mask[v] = 1;
    }
}

compose_t *compose_new(const ml_model_t *m, const float *w_id, const char *region,
                       const char *domain, double prior, char *err, size_t errsz)
{
    int autoreg = !strcmp(region, COMPOSE_REGION_AUTO);
    int ri = autoreg ? 0 : ml_region_index(m, region), di = domain ? ml_region_index(m, domain) : -1;
    if (ri < 0 || (domain && di < 0)) {
        char names[512];
        region_list(m, names, sizeof names);
        err_set(err, errsz, "no region '%s' in the face model (regions: %s)",
                ri < 0 ? region : domain, names);
        return NULL;
    }
    const size_t V = ml_n_vertices(m), n = ml_n_exp(m), R = 3 * V;
    compose_t *c = calloc(1, sizeof *c);
    uint8_t *mask = malloc(V), *dmask = malloc(V);
    float *base = malloc(R * sizeof *base), *B = malloc(R * n * sizeof *B);
    double *Bd = malloc(R * n * sizeof *Bd);
    double *G = malloc(n * n * sizeof *G), *H = malloc(n * n * sizeof *H);
    double *Q = malloc(n * n * sizeof *Q), *lam = malloc(n * sizeof *lam);
    double *Gp = malloc(n * n * sizeof *Gp), *T = malloc(n * n * sizeof *T);
    if (c) {
        c->pm = malloc(n * n * sizeof *c->pm);
        c->pr = malloc(n * n * sizeof *c->pr);
    }
    compose_t *ret = NULL;
    if (!c || !mask || !dmask || !base || !B || !Bd || !G || !H || !Q || !lam || !Gp || !T || !c->pm ||
        !c->pr || n == 0) {
        err_set(err, errsz, n ? "out of memory for the %zu x %zu expression basis"
                              : "the face model has no expressions (%zu x %zu basis)", R, n);
        goto out;
    }
    if (domain)
        ml_region_mask(m, (uint32_t)di, dmask);
    else
        memset(dmask, 1, V);
    if (ml_expr_basis(m, w_id, base, B)) {
        err_set(err, errsz, "out of memory evaluating the expression basis");
        goto out;
    }
    if (autoreg)
        auto_mask(m, B, mask);
    else
        ml_region_mask(m, (uint32_t)ri, mask);
    /* MB: the masked rows gathered at the top of Bd (their order does not matter for H). */
    size_t nm = 0, nd = 0;
    for (size_t v = 0; v < V; v++)
        if (mask[v] && dmask[v]) {
            for (size_t k = 0; k < 3 * n; k++)
                Bd[nm * 3 * n + k] = B[v * 3 * n + k];
            nm++;
        }
    c->region_vertices = nm;
    if (!nm) {
        err_set(err, errsz, "region '%s' of the face model has no vertices%s%s", region,
                domain ? " inside " : "", domain ? domain : "");
        goto out;
    }
    cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, (int)n, (int)n, (int)(3 * nm), 1.0, Bd,
                (int)n, Bd, (int)n, 0.0, H, (int)n);
    for (size_t v = 0; v < V; v++)
        if (dmask[v]) {
            for (size_t k = 0; k < 3 * n; k++)
                Bd[nd * 3 * n + k] = B[v * 3 * n + k];
            nd++;
        }
    cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, (int)n, (int)n, (int)(3 * nd), 1.0, Bd,
                (int)n, Bd, (int)n, 0.0, G, (int)n);
    /* The prior towards w0 (compose.h): G + l I and H + l S, G - H + l (I - S) below. */
    double tr = 0;
    for (size_t i = 0; i < n; i++)
        tr += G[i * n + i];
    const double l = prior > 0 ? prior * tr / (double)n : 0.0;
    double *Gl = Bd; /* Bd (3 x nd x n doubles) is free now: G + l I */
    for (size_t k = 0; k < n * n; k++)
        Gl[k] = G[k];
    for (size_t i = 0; i < n; i++)
        Gl[i * n + i] += l;
    /* G+ = Q diag(1/lambda) Q^T over the eigenvalues that are not numerically zero. */
    memcpy(Q, Gl, n * n * sizeof *Q);
    lapack_int info = LAPACKE_dsyevd(LAPACK_ROW_MAJOR, 'V', 'U', (lapack_int)n, Q, (lapack_int)n,
                                     lam);
    if (info) {
        err_set(err, errsz, "eigendecomposition of B^T B failed (LAPACKE_dsyevd info %d)",
                (int)info);
        goto out;
    }
    double lmax = lam[n - 1] > 0 ? lam[n - 1] : 0;
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++)
            T[i * n + j] = lam[j] > 1e-12 * lmax && lam[j] > 0 ? Q[i * n + j] / lam[j] : 0.0;
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, (int)n, (int)n, (int)n, 1.0, T, (int)n, Q,
                (int)n, 0.0, Gp, (int)n);
    c->n_exp = n;
    for (size_t k = 0; k < n * n; k++)
        T[k] = H[k];
    for (size_t j = 0; j < n; j++)
        T[j * n + j] += mouth_shape(ml_expr_name(m, (uint32_t)j)) ? l : 0.0;
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)n, (int)n, (int)n, 1.0, Gp,
                (int)n, T, (int)n, 0.0, c->pm, (int)n);
    for (size_t k = 0; k < n * n; k++)
        T[k] = G[k] - H[k];
    for (size_t j = 0; j < n; j++)
        T[j * n + j] += mouth_shape(ml_expr_name(m, (uint32_t)j)) ? 0.0 : l;
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)n, (int)n, (int)n, 1.0, Gp,
                (int)n, T, (int)n, 0.0, c->pr, (int)n);
    ret = c;
    c = NULL;
out:
    compose_free(c);
    free(mask), free(dmask), free(base), free(B), free(Bd), free(G), free(H), free(Q), free(lam), free(Gp),
        free(T);
    return ret;
}

size_t compose_n_exp(const compose_t *c) { return c->n_exp; }
size_t compose_region_vertices(const compose_t *c) { return c->region_vertices; }
const double *compose_pm(const compose_t *c) { return c->pm; }
const double *compose_pr(const compose_t *c) { return c->pr; }

static float clamp01(double x) { return x < 0 ? 0.0f : x > 1 ? 1.0f : (float)x; }

void compose_apply(const compose_t *c, const float *w_mouth, const float *w_exp, float *out)
{
    const size_t n = c->n_exp;
    for (size_t i = 0; i < n; i++) {
        if (!w_mouth) {
            out[i] = clamp01(w_exp[i]);
            continue;
        }
        const double *pm = c->pm + i * n, *pr = c->pr + i * n;
        double s = 0;
        for (size_t j = 0; j < n; j++)
            s += pm[j] * w_mouth[j] + pr[j] * w_exp[j];
        out[i] = clamp01(s);
    }
}

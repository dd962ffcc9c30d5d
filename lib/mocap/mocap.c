/* Marker path of the audio-visual database (paper Sec. 4.2): neutral alignment, per-frame
 * robust head pose, Laplacian deformation of the neutral scan (Botsch & Sorkine 2008) driven by
 * the markers, and the additive model's expression weights fitted to the deformed mesh.
 *
 * Deformation. With d = x - x0 the displacement of the scan x0, the energy
 *     E(d) = sum_{i in F} ||(L d)_i||^2 + sum_j lambda_j ||d_{m_j} - r_j||^2
 * (||L x - L x0||^2 + lambda sum ||x_m - p_m||^2 of Botsch & Sorkine, r_j the marker's
 * displacement from the scan in model coordinates) is minimised over the free vertices F: the
 * scan vertices within region_radius_cm of a marker and connected to one inside that ball
 * union; every other vertex, the region's boundary included, keeps d = 0. The normal matrix
 * A = L_FF^T L_FF + lambda C^T C (C picks the marker vertices) is the same for x, y and z; it is
 * built as a cholmod_sparse and factored once (cholmod_analyze + cholmod_factorize).
 *
 * Linear response. A per-frame cholmod_solve of the three right-hand sides takes 1.2-2 ms of
 * CPU on avsynth's ~5 900-vertex region (scripts/bench.d/mocap.sh), well over the 0.3 ms a
 * frame may spend. But d = A^-1 C^T s with s_j = lambda r_j is linear in the marker
 * displacements: G = A^-1 C^T (one back-substitution per marker, all in one cholmod_solve at
 * set-up) gives d = G s exactly (the same numbers as the per-frame cholmod_solve up to
 * rounding, by linearity; test_mocap checks it to 1e-9 cm). A marker that is missing or
 * down-weighted as an outlier changes lambda_j to lambda w_j; that is a low-rank change of A,
 * handled by the Woodbury identity on the response instead of refactoring: with I the markers
 * whose w_j < 1, D = diag(lambda (1 - w_j)), P = C G (marker-to-marker response),
 *     d = G z,  z = s + scatter_I((D^-1 - P_II)^-1 P_I. s),  s_j = lambda w_j r_j,
 * a |I| x |I| Cholesky per frame (test_mocap checks it against refactoring A with the reduced
 * constraints). One factorisation therefore serves every valid set.
 *
 * Weights: normalised cotangent weights, w_ij = (cot a + cot b) / sum_k (cot a + cot b), with
 * negative cotangents clamped to a small positive value. Cotangent rather than uniform because
 * the ICT mesh's density varies (dense at the lips, coarse on the cheeks): uniform weights make
 * the interpolated displacement depend on the triangulation, cotangent weights approximate the
 * surface's Laplace-Beltrami operator. Normalising each row keeps (L d)_i in cm like the
 * constraint term, so lambda means the same as with uniform weights; clamping keeps every row
 * diagonally dominant, so L_FF (each component touching the boundary or a marker) and A are
 * nonsingular. MOCAP_LAPLACIAN_UNIFORM is kept for comparison: on test_mocap's exact markers
 * the mouth Avd is 0.004 cm with cotangent and 0.010 cm with uniform weights (less bias); on
 * avsynth takes with 0.3 mm marker noise the noise dominates and the two differ by ~3 %
 * (0.031 vs 0.030 cm on seed 5).
 *
 * Pose (per frame). A robust weighted Procrustes (Kabsch) of the valid markers against scan +
 * previous expression at their vertices starts the pose; then pose_iterations Gauss-Newton
 * steps of the joint marker fit over rotation, translation and w (pose_expression_step), each
 * followed by the robust weights from its residuals (1 within outlier_cm, (outlier_cm / e)^2
 * beyond, 0 past 3 outlier_cm). Pure alternation (Procrustes for the pose, then the
 * expression fit, repeated) was tried first: the head's rotation and the jaw/lip shapes trade
 * off, so it zig-zags and was still 1.5 deg off after 20 rounds on test_mocap's case; the joint
 * step converges in two. The weights then drive the Laplacian deformation (down-weighted and
 * missing markers through the Woodbury form) and its expression fit gives w.
 *
 * Expression fit. For the ICT additive model the expression basis B does not depend on the
 * identity, so d ~ B w over the fit vertices (those of F within 2 fit_radius_cm of a marker,
 * weighted by exp(-dist^2 / (2 fit_radius^2))). Only near the markers is the deformed mesh
 * measured: between them the Laplacian interpolates smoothly where the model's shapes do not
 * (the lip gap opens), and fitting those vertices biases w — on test_mocap's exact markers the
 * mouth Avd is 0.004 cm with fit_radius 0.2 cm, 0.04 cm with 0.5 and 0.08 cm with 1:
 *     min_w  sum_i W_i ||B_i w - d_i||^2 / sum_i W_i + exp_reg ||w||^2,  0 <= w <= 1.
 * B^T W d = B^T W G z = sum_c H_c z_c with H_c = B_c^T W G precomputed, so a frame costs
 * O(n_exp x n_markers), not O(region); the box-constrained problem is solved exactly by a primal
 * active-set method warm-started from the previous frame. */
#include "mocap/mocap.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <suitesparse/cholmod.h>

#include "mocap/mocap_internal.h"
#include "util/err.h"

struct mocap {
    const ml_model_t *m;
    mocap_opts_t o;
    uint32_t nv, nm, ne;
    uint32_t *mvert;  /* nm marker vertices */
    float *scan;      /* 3 nv */
    /* region */
    uint32_t nf;
    uint32_t *fvert;  /* nf free vertices */
    int32_t *fidx;    /* nv: position in fvert or -1 */
    uint32_t *mf;     /* nm: free index of each marker vertex */
    cholmod_common cc;
    int cc_started;
    cholmod_sparse *A; /* upper triangle, stype 1 */
    cholmod_factor *L;
    double *G;        /* nf x nm, column-major (column j = response to marker j) */
    double *P;        /* nm x nm, column-major: P[j + nm k] = G[mf[j] + nf k] */
    double *H;        /* 3 x ne x nm: H[(c ne + e) nm + j] */
    double *Q;        /* ne x ne: normalised B^T W B + exp_reg I */
    double *Bm;       /* 3 nm x ne: the expression basis at the marker vertices */
    double *Bgram;    /* ne x ne: sum_j B_mj^T B_mj over every marker */
    double *gq, *gb, *gx, *glo, *ghi; /* the joint pose + expression step, 6 + ne unknowns */
    ml_subset_t *mouth;
    uint32_t n_mouth;
    /* state */
    int have_pose;
    double R[9], t[3]; /* model -> capture */
    double *w;         /* ne: previous frame's weights */
    double *wcur;      /* ne: this frame's, committed to w on success */
    /* scratch */
    double *s, *z, *b, *mw, *qm, *res, *work;
    uint32_t *iset;
};

void mocap_opts_default(mocap_opts_t *o)
{
    o->constraint_weight = 10.0f;
    o->region_radius_cm = 3.0f;
    o->exp_reg = 1e-4f;
    o->pose_iterations = 3;
    o->outlier_cm = 1.0f;
    o->fit_radius_cm = 0.2f;
    o->laplacian = MOCAP_LAPLACIAN_COTANGENT;
}

void mocap_free(mocap_t *s)
{
    if (!s)
        return;
    if (s->cc_started) {
        cholmod_free_factor(&s->L, &s->cc);
        cholmod_free_sparse(&s->A, &s->cc);
        cholmod_finish(&s->cc);
    }
    ml_subset_free(s->mouth);
    free(s->mvert), free(s->scan), free(s->fvert), free(s->fidx), free(s->mf);
    free(s->G), free(s->P), free(s->H), free(s->Q), free(s->Bm), free(s->w);
    free(s->s), free(s->z), free(s->b), free(s->mw), free(s->qm), free(s->res), free(s->work);
    free(s->iset), free(s->Bgram), free(s->gq), free(s->gb), free(s->gx), free(s->glo);
    free(s->ghi), free(s->wcur);
    free(s);
}

static double dist2f(const float *a, const float *b)
{
    double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return dx * dx + dy * dy + dz * dz;
}

/* Cotangent of the angle at a in triangle a b c. */
static double cot_at(const float *a, const float *b, const float *c)
{
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    double dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    double cx = u[1] * v[2] - u[2] * v[1], cy = u[2] * v[0] - u[0] * v[2],
           cz = u[0] * v[1] - u[1] * v[0];
    double cr = sqrt(cx * cx + cy * cy + cz * cz);
    return cr > 1e-12 ? dot / cr : 0;
}

/* Edge list with weights: for each vertex its neighbours and w_ij (unnormalised). CSR. */
typedef struct {
    uint32_t *start, *nb;
    double *wt;
} adj_t;

static void adj_free(adj_t *a)
{
    free(a->start), free(a->nb), free(a->wt);
}

static int build_adjacency(const mocap_t *s, adj_t *a)
{
    uint32_t nt;
    const uint32_t *tri = ml_triangles(s->m, &nt);
    memset(a, 0, sizeof *a);
    /* Each triangle gives 6 directed half-edges; a pair (i, j) may appear twice (two triangles):
     * gather them all, sort per vertex and merge duplicates, summing the weights. */
    size_t nh = (size_t)nt * 6;
    uint32_t *cnt = calloc((size_t)s->nv + 1, sizeof *cnt);
    uint32_t *hn = malloc(sizeof *hn * (nh ? nh : 1));
    double *hw = malloc(sizeof *hw * (nh ? nh : 1));
    uint32_t *pos = malloc(sizeof *pos * ((size_t)s->nv + 1));
    if (!cnt || !hn || !hw || !pos) {
        free(cnt), free(hn), free(hw), free(pos);
        return -1;
    }
    for (uint32_t t = 0; t < nt; t++)
        for (int k = 0; k < 3; k++)
            cnt[tri[3 * t + k] + 1] += 2;
    for (uint32_t v = 0; v < s->nv; v++)
        cnt[v + 1] += cnt[v];
    memcpy(pos, cnt, sizeof *pos * ((size_t)s->nv + 1));
    int uniform = s->o.laplacian == MOCAP_LAPLACIAN_UNIFORM;
    for (uint32_t t = 0; t < nt; t++) {
        for (int k = 0; k < 3; k++) {
            uint32_t i = tri[3 * t + k], j = tri[3 * t + (k + 1) % 3], o = tri[3 * t + (k + 2) % 3];
            /* the edge i-j is opposite vertex o */
            double w = uniform ? 1.0
                               : 0.5 * cot_at(s->scan + 3 * (size_t)o, s->scan + 3 * (size_t)i,
                                              s->scan + 3 * (size_t)j);
            hn[pos[i]] = j, hw[pos[i]++] = w;
            hn[pos[j]] = i, hw[pos[j]++] = w;
        }
    }
    free(pos);
    /* merge duplicates (simple insertion per vertex: degrees are small) */
    a->start = calloc((size_t)s->nv + 1, sizeof *a->start);
    a->nb = malloc(sizeof *a->nb * (nh ? nh : 1));
    a->wt = malloc(sizeof *a->wt * (nh ? nh : 1));
    if (!a->start || !a->nb || !a->wt) {
        free(cnt), free(hn), free(hw), adj_free(a);
        return -1;
    }
    size_t out = 0;
    for (uint32_t v = 0; v < s->nv; v++) {
        a->start[v] = (uint32_t)out;
        for (uint32_t h = cnt[v]; h < cnt[v + 1]; h++) {
            size_t q = a->start[v];
            while (q < out && a->nb[q] != hn[h])
                q++;
            if (q == out)
                a->nb[out] = hn[h], a->wt[out++] = 0;
            a->wt[q] += hw[h];
        }
    }
    a->start[s->nv] = (uint32_t)out;
    free(cnt), free(hn), free(hw);
    /* Uniform weights count each edge once whatever its multiplicity. */
    for (size_t q = 0; q < out; q++)
        if (uniform)
            a->wt[q] = 1.0;
        else if (a->wt[q] < 1e-3)
            a->wt[q] = 1e-3; /* clamp obtuse-angle negatives: keeps rows diagonally dominant */
    return 0;
}

/* Free vertices: within radius of a marker and connected, through such vertices, to a marker
 * vertex (a component without a marker would be left undetermined). */
static int build_region(mocap_t *s, const adj_t *a, float *mindist)
{
    double r2 = (double)s->o.region_radius_cm * s->o.region_radius_cm;
    uint8_t *in = calloc(s->nv, 1);
    uint32_t *queue = malloc(sizeof *queue * s->nv);
    s->fidx = malloc(sizeof *s->fidx * s->nv);
    if (!in || !queue || !s->fidx) {
        free(in), free(queue);
        return -1;
    }
    for (uint32_t v = 0; v < s->nv; v++) {
        double best = 1e30;
        for (uint32_t j = 0; j < s->nm; j++) {
            double d = dist2f(s->scan + 3 * (size_t)v, s->scan + 3 * (size_t)s->mvert[j]);
            if (d < best)
                best = d;
        }
        mindist[v] = (float)sqrt(best);
        in[v] = best <= r2;
        s->fidx[v] = -1;
    }
    uint32_t qh = 0, qt = 0;
    for (uint32_t j = 0; j < s->nm; j++)
        if (s->fidx[s->mvert[j]] < 0)
            s->fidx[s->mvert[j]] = 0, queue[qt++] = s->mvert[j];
    while (qh < qt) {
        uint32_t v = queue[qh++];
        for (uint32_t q = a->start[v]; q < a->start[v + 1]; q++) {
            uint32_t u = a->nb[q];
            if (in[u] && s->fidx[u] < 0)
                s->fidx[u] = 0, queue[qt++] = u;
        }
    }
    free(in);
    /* number in vertex order (keeps the matrix banded like the mesh) */
    s->nf = 0;
    for (uint32_t v = 0; v < s->nv; v++)
        if (s->fidx[v] >= 0)
            queue[s->nf] = v, s->fidx[v] = (int32_t)s->nf++;
    s->fvert = realloc(queue, sizeof *queue * (s->nf ? s->nf : 1));
    if (!s->fvert) {
        free(queue);
        return -1;
    }
    s->mf = malloc(sizeof *s->mf * s->nm);
    if (!s->mf)
        return -1;
    for (uint32_t j = 0; j < s->nm; j++)
        s->mf[j] = (uint32_t)s->fidx[s->mvert[j]];
    return 0;
}

/* A = L_FF^T L_FF + sum_j lambda_j e_{m_j} e_{m_j}^T (upper triangle, stype 1). lam has nm
 * entries (NULL = all lambda). */
static cholmod_sparse *build_normal(mocap_t *s, const adj_t *a, const double *lam)
{
    /* rows of L_FF: L_ii = 1, L_ij = -w_ij / sum_k w_ik for neighbours j in F */
    size_t nnz = s->nm;
    for (uint32_t f = 0; f < s->nf; f++) {
        uint32_t v = s->fvert[f];
        size_t k = 1;
        for (uint32_t q = a->start[v]; q < a->start[v + 1]; q++)
            k += s->fidx[a->nb[q]] >= 0;
        nnz += k * (k + 1) / 2;
    }
    cholmod_triplet *T = cholmod_allocate_triplet(s->nf, s->nf, nnz, 1, CHOLMOD_REAL, &s->cc);
    if (!T)
        return NULL;
    int *ti = T->i, *tj = T->j;
    double *tx = T->x;
    size_t n = 0;
    uint32_t rc[64];
    double rv[64];
    for (uint32_t f = 0; f < s->nf; f++) {
        uint32_t v = s->fvert[f];
        double sum = 0;
        for (uint32_t q = a->start[v]; q < a->start[v + 1]; q++)
            sum += a->wt[q];
        int k = 0;
        rc[k] = f, rv[k++] = 1.0;
        for (uint32_t q = a->start[v]; q < a->start[v + 1] && k < 64; q++)
            if (s->fidx[a->nb[q]] >= 0)
                rc[k] = (uint32_t)s->fidx[a->nb[q]], rv[k++] = -a->wt[q] / sum;
        for (int x = 0; x < k; x++)
            for (int y = 0; y < k; y++) {
                if (rc[x] > rc[y])
                    continue;
                ti[n] = (int)rc[x], tj[n] = (int)rc[y], tx[n++] = rv[x] * rv[y];
            }
    }
    for (uint32_t j = 0; j < s->nm; j++)
        ti[n] = tj[n] = (int)s->mf[j], tx[n++] = lam ? lam[j] : s->o.constraint_weight;
    T->nnz = n;
    cholmod_sparse *A = cholmod_triplet_to_sparse(T, n, &s->cc);
    cholmod_free_triplet(&T, &s->cc);
    return A;
}

static int response(mocap_t *s, char *err, size_t errsz)
{
    cholmod_dense *E = cholmod_zeros(s->nf, s->nm, CHOLMOD_REAL, &s->cc);
    if (!E)
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory for the %u x %u marker response",
                        s->nf, s->nm);
    double *e = E->x;
    for (uint32_t j = 0; j < s->nm; j++)
        e[s->mf[j] + (size_t)s->nf * j] = 1.0;
    cholmod_dense *X = cholmod_solve(CHOLMOD_A, s->L, E, &s->cc);
    cholmod_free_dense(&E, &s->cc);
    if (!X)
        return err_fail(err, errsz, AVF_ESOLVE, "CHOLMOD back-substitution failed (status %d)",
                        s->cc.status);
    s->G = malloc(sizeof *s->G * (size_t)s->nf * s->nm);
    s->P = malloc(sizeof *s->P * (size_t)s->nm * s->nm);
    if (!s->G || !s->P) {
        cholmod_free_dense(&X, &s->cc);
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    }
    const double *x = X->x;
    for (uint32_t j = 0; j < s->nm; j++)
        memcpy(s->G + (size_t)s->nf * j, x + X->d * j, sizeof *s->G * s->nf);
    cholmod_free_dense(&X, &s->cc);
    for (uint32_t k = 0; k < s->nm; k++)
        for (uint32_t j = 0; j < s->nm; j++)
            s->P[j + (size_t)s->nm * k] = s->G[s->mf[j] + (size_t)s->nf * k];
    return 0;
}

/* H_c = B_c^T W G and Q = B^T W B / sum W + exp_reg I over the fit vertices. */
static int fit_matrices(mocap_t *s, const float *mindist, char *err, size_t errsz)
{
    uint32_t ne = s->ne;
    float *B = malloc(sizeof *B * 3 * (size_t)s->nv * ne);
    float *base = malloc(sizeof *base * 3 * (size_t)s->nv);
    uint32_t *fit = malloc(sizeof *fit * (s->nf ? s->nf : 1));
    double *W = malloc(sizeof *W * (s->nf ? s->nf : 1));
    if (!B || !base || !fit || !W) {
        free(B), free(base), free(fit), free(W);
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory for the expression basis");
    }
    if (ml_expr_basis(s->m, NULL, base, B)) {
        free(B), free(base), free(fit), free(W);
        return err_fail(err, errsz, AVF_ENOMEM, "cannot evaluate the expression basis");
    }
    free(base);
    double fr = s->o.fit_radius_cm, wsum = 0;
    uint32_t nfit = 0;
    for (uint32_t f = 0; f < s->nf; f++) {
        double dd = mindist[s->fvert[f]];
        if (dd > 2 * fr)
            continue;
        fit[nfit] = f;
        W[nfit] = exp(-0.5 * dd * dd / (fr * fr));
        wsum += W[nfit++];
    }
    s->H = calloc((size_t)3 * ne * s->nm, sizeof *s->H);
    s->Q = calloc((size_t)ne * ne, sizeof *s->Q);
    s->Bm = malloc(sizeof *s->Bm * 3 * (size_t)s->nm * ne);
    double *Bc = malloc(sizeof *Bc * (size_t)(nfit ? nfit : 1) * ne); /* nfit x ne, W-scaled */
    double *Gf = malloc(sizeof *Gf * (size_t)(nfit ? nfit : 1) * s->nm); /* nfit x nm */
    if (!s->H || !s->Q || !s->Bm || !Bc || !Gf) {
        free(B), free(fit), free(W), free(Bc), free(Gf);
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory for the fit matrices");
    }
    for (uint32_t i = 0; i < nfit; i++)
        for (uint32_t j = 0; j < s->nm; j++)
            Gf[(size_t)i * s->nm + j] = s->G[fit[i] + (size_t)s->nf * j];
    for (int c = 0; c < 3; c++) {
        for (uint32_t i = 0; i < nfit; i++) {
            const float *row = B + (3 * (size_t)s->fvert[fit[i]] + (size_t)c) * ne;
            for (uint32_t e = 0; e < ne; e++)
                Bc[(size_t)i * ne + e] = row[e] * W[i] / wsum;
        }
        /* H_c (ne x nm) = Bc^T Gf */
        cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, (int)ne, (int)s->nm, (int)nfit, 1.0,
                    Bc, (int)ne, Gf, (int)s->nm, 0.0, s->H + (size_t)c * ne * s->nm, (int)s->nm);
        /* Q += Bc^T B_c (unscaled rows): undo one W / wsum by using the raw basis */
        for (uint32_t i = 0; i < nfit; i++) {
            const float *row = B + (3 * (size_t)s->fvert[fit[i]] + (size_t)c) * ne;
            for (uint32_t e = 0; e < ne; e++)
                for (uint32_t g = 0; g < ne; g++)
                    s->Q[e * ne + g] += Bc[(size_t)i * ne + e] * row[g];
        }
    }
    for (uint32_t e = 0; e < ne; e++)
        s->Q[e * ne + e] += s->o.exp_reg + 1e-9;
    for (uint32_t j = 0; j < s->nm; j++)
        for (int c = 0; c < 3; c++)
            for (uint32_t e = 0; e < ne; e++)
                s->Bm[(3 * (size_t)j + (size_t)c) * ne + e] =
                    B[(3 * (size_t)s->mvert[j] + (size_t)c) * ne + e];
    for (size_t r = 0; r < 3 * (size_t)s->nm; r++)
        for (uint32_t e = 0; e < ne; e++)
            for (uint32_t g = 0; g < ne; g++)
                s->Bgram[e * ne + g] += s->Bm[r * ne + e] * s->Bm[r * ne + g];
    free(B), free(fit), free(W), free(Bc), free(Gf);
    return 0;
}

mocap_t *mocap_new(const ml_model_t *m, const float *scan_v, uint32_t n_markers,
                   const uint32_t *marker_vertex, const mocap_opts_t *o, char *err, size_t errsz)
{
    mocap_opts_t def;
    if (!o) {
        mocap_opts_default(&def);
        o = &def;
    }
    if (!m || !scan_v || !marker_vertex) {
        err_set(err, errsz, "mocap_new: NULL model, scan or marker list");
        return NULL;
    }
    if (ml_kind(m) != ML_KIND_ADDITIVE) {
        err_set(err, errsz, "the marker fit needs an additive (ICT) face model, whose expression "
                            "basis does not depend on identity; this model is kind %d (Tucker)",
                ml_kind(m));
        return NULL;
    }
    if (n_markers < 6 || n_markers > 4096) {
        err_set(err, errsz, "%u markers: need 6 to 4096", n_markers);
        return NULL;
    }
    if (!(o->constraint_weight > 0) || !(o->region_radius_cm > 0) || !(o->exp_reg >= 0) ||
        o->pose_iterations < 1 || o->pose_iterations > 100 || !(o->outlier_cm > 0) ||
        !(o->fit_radius_cm > 0) ||
        (o->laplacian != MOCAP_LAPLACIAN_UNIFORM && o->laplacian != MOCAP_LAPLACIAN_COTANGENT)) {
        err_set(err, errsz, "bad mocap options: constraint weight %g, region radius %g cm, "
                            "exp_reg %g, pose iterations %d, outlier %g cm, fit radius %g cm, "
                            "laplacian %d (all > 0, exp_reg >= 0, iterations 1..100)",
                o->constraint_weight, o->region_radius_cm, o->exp_reg, o->pose_iterations,
                o->outlier_cm, o->fit_radius_cm, o->laplacian);
        return NULL;
    }
    uint32_t nv = ml_n_vertices(m);
    for (uint32_t j = 0; j < n_markers; j++)
        if (marker_vertex[j] >= nv) {
            err_set(err, errsz, "marker %u sits on vertex %u, but the model has %u vertices", j,
                    marker_vertex[j], nv);
            return NULL;
        }
    for (size_t k = 0; k < 3 * (size_t)nv; k++)
        if (!isfinite(scan_v[k])) {
            err_set(err, errsz, "scan vertex %zu is not finite", k / 3);
            return NULL;
        }
    mocap_t *s = calloc(1, sizeof *s);
    if (!s) {
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    s->m = m, s->o = *o, s->nv = nv, s->nm = n_markers, s->ne = ml_n_exp(m);
    s->mvert = malloc(sizeof *s->mvert * n_markers);
    s->scan = malloc(sizeof *s->scan * 3 * (size_t)nv);
    float *mindist = malloc(sizeof *mindist * nv);
    size_t nm = n_markers, ne = s->ne;
    s->w = calloc(ne, sizeof *s->w);
    s->wcur = calloc(ne, sizeof *s->wcur);
    s->s = malloc(sizeof(double) * 3 * nm);
    s->z = malloc(sizeof(double) * 3 * nm);
    s->b = malloc(sizeof(double) * ne);
    s->mw = malloc(sizeof(double) * nm);
    s->qm = malloc(sizeof(double) * 3 * nm);
    s->res = malloc(sizeof(double) * 3 * nm);
    size_t ng = ne + 6, nwork = nm * nm + 3 * nm;
    if (nwork < ng * ng + 2 * ng)
        nwork = ng * ng + 2 * ng;
    s->work = malloc(sizeof(double) * nwork);
    s->Bgram = calloc(ne * ne, sizeof(double));
    s->gq = malloc(sizeof(double) * ng * ng);
    s->gb = malloc(sizeof(double) * ng);
    s->gx = malloc(sizeof(double) * ng);
    s->glo = malloc(sizeof(double) * ng);
    s->ghi = malloc(sizeof(double) * ng);
    s->iset = malloc(sizeof *s->iset * nm);
    adj_t adj = {0};
    if (!s->mvert || !s->scan || !mindist || !s->w || !s->s || !s->z || !s->b || !s->mw ||
        !s->qm || !s->res || !s->work || !s->iset || !s->Bgram || !s->gq || !s->gb || !s->gx ||
        !s->glo || !s->ghi || !s->wcur) {
        err_set(err, errsz, "out of memory");
        goto fail;
    }
    memcpy(s->mvert, marker_vertex, sizeof *s->mvert * n_markers);
    memcpy(s->scan, scan_v, sizeof *s->scan * 3 * (size_t)nv);
    if (build_adjacency(s, &adj) || build_region(s, &adj, mindist)) {
        err_set(err, errsz, "out of memory for the mesh adjacency");
        goto fail;
    }
    cholmod_start(&s->cc);
    s->cc_started = 1;
    s->cc.print = 0;
    s->A = build_normal(s, &adj, NULL);
    if (!s->A) {
        err_set(err, errsz, "out of memory for the %u x %u Laplacian normal matrix", s->nf, s->nf);
        goto fail;
    }
    s->L = cholmod_analyze(s->A, &s->cc);
    if (!s->L || !cholmod_factorize(s->A, s->L, &s->cc) || s->cc.status != CHOLMOD_OK ||
        !s->L->is_ll) {
        err_set(err, errsz, "CHOLMOD could not factor the %u x %u Laplacian normal matrix "
                            "(status %d): not positive definite", s->nf, s->nf, s->cc.status);
        goto fail;
    }
    if (response(s, err, errsz) || fit_matrices(s, mindist, err, errsz))
        goto fail;
    uint32_t nmouth;
    const uint32_t *mouth = ml_mouth_vertices(m, &nmouth);
    s->n_mouth = nmouth;
    s->mouth = ml_subset_new(m, mouth, nmouth, NULL, err, errsz);
    if (!s->mouth)
        goto fail;
    adj_free(&adj);
    free(mindist);
    for (int k = 0; k < 9; k++)
        s->R[k] = k % 4 == 0;
    return s;
fail:
    adj_free(&adj);
    free(mindist);
    mocap_free(s);
    return NULL;
}

/* ---- rigid alignment -------------------------------------------------------------------- */

/* Weighted Kabsch: R, t minimising sum w_j ||R q_j + t - p_j||^2. 0, or -1 when degenerate. */
static int kabsch(const double *q, const double *p, const double *w, uint32_t n, double R[9],
                  double t[3])
{
    double ws = 0, qc[3] = {0}, pc[3] = {0};
    for (uint32_t j = 0; j < n; j++) {
        ws += w[j];
        for (int c = 0; c < 3; c++)
            qc[c] += w[j] * q[3 * j + c], pc[c] += w[j] * p[3 * j + c];
    }
    if (!(ws > 0))
        return -1;
    for (int c = 0; c < 3; c++)
        qc[c] /= ws, pc[c] /= ws;
    double Hm[9] = {0}; /* H = sum w (q - qc)(p - pc)^T, row-major */
    for (uint32_t j = 0; j < n; j++)
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                Hm[3 * a + b] += w[j] * (q[3 * j + a] - qc[a]) * (p[3 * j + b] - pc[b]);
    double S[3], U[9], Vt[9], sup[2];
    if (LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'A', 'A', 3, 3, Hm, 3, S, U, 3, Vt, 3, sup))
        return -1;
    /* R = V diag(1, 1, det(V U^T)) U^T */
    double Rt[9];
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) {
            double x = 0;
            for (int k = 0; k < 3; k++)
                x += Vt[3 * k + a] * U[3 * b + k];
            Rt[3 * a + b] = x;
        }
    double det = Rt[0] * (Rt[4] * Rt[8] - Rt[5] * Rt[7]) - Rt[1] * (Rt[3] * Rt[8] - Rt[5] * Rt[6]) +
                 Rt[2] * (Rt[3] * Rt[7] - Rt[4] * Rt[6]);
    double dg = det < 0 ? -1 : 1;
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            R[3 * a + b] = Vt[3 * 0 + a] * U[3 * b + 0] + Vt[3 * 1 + a] * U[3 * b + 1] +
                           dg * Vt[3 * 2 + a] * U[3 * b + 2];
    for (int a = 0; a < 3; a++)
        t[a] = pc[a] - (R[3 * a] * qc[0] + R[3 * a + 1] * qc[1] + R[3 * a + 2] * qc[2]);
    return 0;
}

/* Model-space targets q_j = scan + B w at the marker vertices. */
static void marker_targets(const mocap_t *s, const double *w, double *q)
{
    for (uint32_t j = 0; j < s->nm; j++)
        for (int c = 0; c < 3; c++) {
            const double *row = s->Bm + (3 * (size_t)j + (size_t)c) * s->ne;
            double x = s->scan[3 * (size_t)s->mvert[j] + (size_t)c];
            for (uint32_t e = 0; e < s->ne; e++)
                x += row[e] * w[e];
            q[3 * j + c] = x;
        }
}

/* Robust weights from the residuals of pose R, t: 1 within outlier_cm, (tau/e)^2 beyond, 0
 * past 3 tau (a marker that far off is a swap or a jump, not skin). */
static uint32_t robust_weights(const mocap_t *s, const double *q, const double *p,
                               const uint8_t *valid, const double R[9], const double t[3],
                               double *w)
{
    double tau = s->o.outlier_cm;
    uint32_t n = 0;
    for (uint32_t j = 0; j < s->nm; j++) {
        if (!valid[j]) {
            w[j] = 0;
            continue;
        }
        double e2 = 0;
        for (int a = 0; a < 3; a++) {
            double x = R[3 * a] * q[3 * j] + R[3 * a + 1] * q[3 * j + 1] +
                       R[3 * a + 2] * q[3 * j + 2] + t[a] - p[3 * j + a];
            e2 += x * x;
        }
        double e = sqrt(e2);
        w[j] = e <= tau ? 1.0 : e <= 3 * tau ? (tau / e) * (tau / e) : 0.0;
        n += w[j] > 0;
    }
    return n;
}

static int check_markers(const mocap_t *s, const float *markers, const uint8_t *valid,
                         double *p, char *err, size_t errsz)
{
    uint32_t n = 0;
    for (uint32_t j = 0; j < s->nm; j++) {
        int ok = valid[j] && isfinite(markers[3 * j]) && isfinite(markers[3 * j + 1]) &&
                 isfinite(markers[3 * j + 2]);
        n += ok != 0;
        for (int c = 0; c < 3; c++)
            p[3 * j + c] = ok ? markers[3 * j + c] : 0;
    }
    if (n < 6)
        return err_fail(err, errsz, AVF_EARG, "%u valid markers of %u: need at least 6", n,
                        s->nm);
    return 0;
}

int mocap_align_neutral(mocap_t *s, const float *markers, const uint8_t *valid, char *err,
                        size_t errsz)
{
    if (!s || !markers || !valid)
        return err_fail(err, errsz, AVF_EARG, "mocap_align_neutral: NULL argument");
    double *p = s->res;
    int rc = check_markers(s, markers, valid, p, err, errsz);
    if (rc)
        return rc;
    uint8_t *ok = (uint8_t *)s->iset; /* nm * 4 bytes of scratch, nm needed */
    for (uint32_t j = 0; j < s->nm; j++)
        ok[j] = valid[j] && isfinite(markers[3 * j]) && isfinite(markers[3 * j + 1]) &&
                isfinite(markers[3 * j + 2]);
    for (uint32_t e = 0; e < s->ne; e++)
        s->w[e] = 0;
    marker_targets(s, s->w, s->qm);
    for (uint32_t j = 0; j < s->nm; j++)
        s->mw[j] = ok[j] ? 1.0 : 0.0;
    double R[9], t[3];
    for (int it = 0; it < 3; it++) {
        if (kabsch(s->qm, p, s->mw, s->nm, R, t))
            return err_fail(err, errsz, AVF_EARG, "the neutral markers are degenerate");
        if (it < 2 && robust_weights(s, s->qm, p, ok, R, t, s->mw) < 6)
            for (uint32_t j = 0; j < s->nm; j++)
                s->mw[j] = ok[j] ? 1.0 : 0.0;
    }
    memcpy(s->R, R, sizeof R), memcpy(s->t, t, sizeof t);
    s->have_pose = 1;
    return 0;
}

/* ---- deformation -------------------------------------------------------------------------- */

/* z (3 nm, column c = coordinate) from displacements r (3 per marker) and weights mw: the
 * Woodbury form above. Returns 0 or AVF_ESOLVE. */
static int deform_z(mocap_t *s, const double *r, const double *mw, double *z)
{
    uint32_t nm = s->nm, ni = 0;
    double lam = s->o.constraint_weight;
    for (uint32_t j = 0; j < nm; j++) {
        for (int c = 0; c < 3; c++)
            z[(size_t)c * nm + j] = lam * mw[j] * r[3 * j + c];
        if (mw[j] < 1.0)
            s->iset[ni++] = j;
    }
    if (!ni)
        return 0;
    double *M = s->work;             /* ni x ni */
    double *y = s->work + (size_t)nm * nm; /* ni x 3, column-major */
    for (uint32_t a = 0; a < ni; a++) {
        uint32_t ja = s->iset[a];
        for (uint32_t b = 0; b < ni; b++)
            M[a + (size_t)ni * b] = -s->P[ja + (size_t)nm * s->iset[b]];
        M[a + (size_t)ni * a] += 1.0 / (lam * (1.0 - mw[ja]));
        for (int c = 0; c < 3; c++) {
            double x = 0;
            const double *zc = z + (size_t)c * nm;
            for (uint32_t k = 0; k < nm; k++)
                x += s->P[ja + (size_t)nm * k] * zc[k];
            y[a + (size_t)ni * c] = x;
        }
    }
    if (LAPACKE_dposv(LAPACK_COL_MAJOR, 'L', (int)ni, 3, M, (int)ni, y, (int)ni))
        return AVF_ESOLVE;
    for (uint32_t a = 0; a < ni; a++)
        for (int c = 0; c < 3; c++)
            z[(size_t)c * nm + s->iset[a]] += y[a + (size_t)ni * c];
    return 0;
}

/* ---- box-constrained expression fit ------------------------------------------------------ */

/* min 1/2 x^T Q x - b^T x, lo <= x <= hi (NULL lo/hi = 0 / 1; +-HUGE_VAL = unbounded), by a
 * primal active-set method warm-started at x (clamped): solve on the free variables; step to
 * the first bound crossed, or, when none is, free the bound variable whose multiplier has the
 * wrong sign. Q must be positive definite (the Tikhonov term sees to it). n <= 256. work holds
 * n * n + 2 n doubles. */
static void box_qp(const double *Q, const double *b, uint32_t n, const double *lo,
                   const double *hi, double *x, double *work)
{
    signed char st[256]; /* 0 free, -1 at lo, +1 at hi */
    double *Qf = work, *rhs = work + (size_t)n * n;
    uint32_t fi[256];
#define LO(i) (lo ? lo[i] : 0.0)
#define HI(i) (hi ? hi[i] : 1.0)
    for (uint32_t i = 0; i < n; i++) {
        x[i] = x[i] < LO(i) ? LO(i) : x[i] > HI(i) ? HI(i) : x[i];
        st[i] = x[i] <= LO(i) ? -1 : x[i] >= HI(i) ? 1 : 0;
    }
    for (int it = 0; it < 8 * (int)n + 20; it++) {
        uint32_t nf = 0;
        for (uint32_t i = 0; i < n; i++)
            if (!st[i])
                fi[nf++] = i;
        if (nf) {
            for (uint32_t a = 0; a < nf; a++) {
                double r = b[fi[a]];
                for (uint32_t k = 0; k < n; k++)
                    if (st[k])
                        r -= Q[fi[a] * n + k] * x[k];
                rhs[a] = r;
                for (uint32_t c = 0; c < nf; c++)
                    Qf[a * nf + c] = Q[fi[a] * n + fi[c]];
            }
            /* Qf is symmetric: its row-major lower triangle is the column-major upper one
             * (the _work call skips LAPACKE's transposition and NaN scan) */
            if (LAPACKE_dposv_work(LAPACK_COL_MAJOR, 'U', (int)nf, 1, Qf, (int)nf, rhs,
                                   (int)nf))
                return; /* not positive definite: keep the feasible x */
            double alpha = 1.0;
            int block = -1, side = 0;
            for (uint32_t a = 0; a < nf; a++) {
                uint32_t i = fi[a];
                double d = rhs[a] - x[i];
                if (rhs[a] < LO(i) && d < 0 && (LO(i) - x[i]) / d < alpha)
                    alpha = (LO(i) - x[i]) / d, block = (int)a, side = -1;
                else if (rhs[a] > HI(i) && d > 0 && (HI(i) - x[i]) / d < alpha)
                    alpha = (HI(i) - x[i]) / d, block = (int)a, side = 1;
            }
            if (block >= 0) {
                for (uint32_t a = 0; a < nf; a++)
                    x[fi[a]] += alpha * (rhs[a] - x[fi[a]]);
                uint32_t i = fi[block];
                st[i] = (signed char)side;
                x[i] = side < 0 ? LO(i) : HI(i);
                continue;
            }
            for (uint32_t a = 0; a < nf; a++)
                x[fi[a]] = rhs[a];
        }
        /* multipliers of the bound variables: release the most violated */
        int worst = -1;
        double wv = -1e-12;
        for (uint32_t i = 0; i < n; i++) {
            if (!st[i])
                continue;
            double gi = -b[i];
            for (uint32_t k = 0; k < n; k++)
                gi += Q[i * n + k] * x[k];
            double mult = st[i] < 0 ? gi : -gi;
            if (mult < wv)
                wv = mult, worst = (int)i;
        }
        if (worst < 0)
            return;
        st[worst] = 0;
    }
#undef LO
#undef HI
}

static void expression_fit(mocap_t *s, const double *z, double *w)
{
    uint32_t ne = s->ne, nm = s->nm;
    for (uint32_t e = 0; e < ne; e++) {
        double x = 0;
        for (int c = 0; c < 3; c++) {
            const double *h = s->H + ((size_t)c * ne + e) * nm;
            const double *zc = z + (size_t)c * nm;
            for (uint32_t j = 0; j < nm; j++)
                x += h[j] * zc[j];
        }
        s->b[e] = x;
    }
    box_qp(s->Q, s->b, ne, NULL, NULL, w, s->work);
}

/* R exp([th]_x) -> R (Rodrigues). */
static void rotate_by(double R[9], const double th[3])
{
    double a = sqrt(th[0] * th[0] + th[1] * th[1] + th[2] * th[2]);
    double E[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    if (a > 1e-15) {
        double k[3] = {th[0] / a, th[1] / a, th[2] / a}, c = cos(a), sn = sin(a);
        double K[9] = {0, -k[2], k[1], k[2], 0, -k[0], -k[1], k[0], 0};
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                double kk = 0;
                for (int m = 0; m < 3; m++)
                    kk += K[3 * i + m] * K[3 * m + j];
                E[3 * i + j] += sn * K[3 * i + j] + (1 - c) * kk;
            }
    }
    double o[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            o[3 * i + j] = R[3 * i] * E[j] + R[3 * i + 1] * E[3 + j] + R[3 * i + 2] * E[6 + j];
    memcpy(R, o, sizeof o);
}

/* One Gauss-Newton step of the joint marker fit
 *     min_{R, t, w} sum_j mw_j ||R (scan_j + B_j w) + t - p_j||^2 / sum mw + exp_reg ||w||^2
 * over 0 <= w <= 1, linearised in the rotation (R <- R exp([dth]), in model coordinates, where
 * the residual is R^T (p - t) - scan - B w and B_j^T B_j does not depend on the pose). The
 * rotation and the jaw/lip shapes trade off against each other, so a pose-only Procrustes
 * alternating with an expression-only fit zig-zags (1.5 deg off after 20 alternations in
 * test_mocap's case); solving both at once converges in two or three steps. w is updated in
 * place (the marker-level estimate, warm start of the Laplacian fit). */
static void pose_expression_step(mocap_t *s, const double *p, double R[9], double t[3],
                                 double *w)
{
    uint32_t ne = s->ne, nm = s->nm, n = ne + 6;
    double *Q = s->gq, *b = s->gb, *x = s->gx;
    memset(Q, 0, sizeof *Q * n * n);
    memset(b, 0, sizeof *b * n);
    double ws = 0;
    for (uint32_t j = 0; j < nm; j++)
        ws += s->mw[j];
    /* w-w block: every marker's Gram minus the down-weighted part */
    for (uint32_t e = 0; e < ne; e++)
        for (uint32_t g = 0; g < ne; g++)
            Q[(6 + e) * n + 6 + g] = s->Bgram[e * ne + g];
    for (uint32_t j = 0; j < nm; j++) {
        double om = s->mw[j];
        if (om < 1.0)
            for (int c = 0; c < 3; c++) {
                const double *row = s->Bm + (3 * (size_t)j + (size_t)c) * ne;
                for (uint32_t e = 0; e < ne; e++)
                    for (uint32_t g = 0; g < ne; g++)
                        Q[(6 + e) * n + 6 + g] -= (1.0 - om) * row[e] * row[g];
            }
        if (!(om > 0))
            continue;
        double d[3] = {p[3 * j] - t[0], p[3 * j + 1] - t[1], p[3 * j + 2] - t[2]}, pm[3];
        for (int a = 0; a < 3; a++)
            pm[a] = R[a] * d[0] + R[3 + a] * d[1] + R[6 + a] * d[2];
        /* R <- R exp([dth]), t <- t + R dt: pm <- pm + pm x dth - dt, so the residual
         * e = scan + B w_new - pm is c - [pm]_x dth + dt + B w_new with c = scan - pm (w is
         * linear: the current w only warm-starts the solver) */
        double J[3][6] = {{0, pm[2], -pm[1], 1, 0, 0}, {-pm[2], 0, pm[0], 0, 1, 0},
                          {pm[1], -pm[0], 0, 0, 0, 1}};
        for (int a = 0; a < 3; a++) {
            const double *row = s->Bm + (3 * (size_t)j + (size_t)a) * ne;
            double c = s->scan[3 * (size_t)s->mvert[j] + (size_t)a] - pm[a];
            for (int u = 0; u < 6; u++) {
                b[u] -= om * J[a][u] * c;
                for (int v = 0; v < 6; v++)
                    Q[u * n + v] += om * J[a][u] * J[a][v];
                double ou = om * J[a][u];
                if (ou != 0)
                    for (uint32_t e = 0; e < ne; e++)
                        Q[u * n + 6 + e] += ou * row[e]; /* mirrored below */
            }
            for (uint32_t e = 0; e < ne; e++)
                b[6 + e] -= om * row[e] * c;
        }
    }
    for (int u = 0; u < 6; u++)
        for (uint32_t e = 0; e < ne; e++)
            Q[(6 + e) * n + (uint32_t)u] = Q[(uint32_t)u * n + 6 + e];
    for (uint32_t i = 0; i < n * n; i++)
        Q[i] /= ws;
    for (uint32_t i = 0; i < n; i++) {
        b[i] /= ws;
        Q[i * n + i] += i < 6 ? 1e-9 : s->o.exp_reg + 1e-9;
        s->glo[i] = i < 6 ? -HUGE_VAL : 0.0;
        s->ghi[i] = i < 6 ? HUGE_VAL : 1.0;
        x[i] = i < 6 ? 0.0 : w[i - 6];
    }
    box_qp(Q, b, n, s->glo, s->ghi, x, s->work);
    /* t' = R dt (the translation step was in model coordinates), then the rotation */
    for (int a = 0; a < 3; a++)
        t[a] += R[3 * a] * x[3] + R[3 * a + 1] * x[4] + R[3 * a + 2] * x[5];
    rotate_by(R, x);
    for (uint32_t e = 0; e < ne; e++)
        w[e] = x[6 + e];
}

/* r_j = R^T (p_j - t) - scan_j: the markers' displacement in model coordinates. */
static void model_displacements(const mocap_t *s, const double *p, const double R[9],
                                const double t[3], const double *mw, double *r)
{
    for (uint32_t j = 0; j < s->nm; j++) {
        if (!(mw[j] > 0)) {
            r[3 * j] = r[3 * j + 1] = r[3 * j + 2] = 0;
            continue;
        }
        double d[3] = {p[3 * j] - t[0], p[3 * j + 1] - t[1], p[3 * j + 2] - t[2]};
        for (int a = 0; a < 3; a++)
            r[3 * j + a] = R[a] * d[0] + R[3 + a] * d[1] + R[6 + a] * d[2] -
                           s->scan[3 * (size_t)s->mvert[j] + (size_t)a];
    }
}

int mocap_frame(mocap_t *s, const float *markers, const uint8_t *valid, float *w, float *v,
                float *deformed, float *rms_cm, char *err, size_t errsz)
{
    if (!s || !markers || !valid || !w || !v)
        return err_fail(err, errsz, AVF_EARG, "mocap_frame: NULL argument");
    uint32_t nm = s->nm, ne = s->ne;
    double *p = malloc(sizeof *p * 3 * nm), *r = malloc(sizeof *r * 3 * nm);
    uint8_t *ok = calloc(nm, 1);
    if (!p || !r || !ok) {
        free(p), free(r), free(ok);
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    }
    int rc = check_markers(s, markers, valid, p, err, errsz);
    if (rc)
        goto done;
    for (uint32_t j = 0; j < nm; j++)
        ok[j] = valid[j] && isfinite(markers[3 * j]) && isfinite(markers[3 * j + 1]) &&
                isfinite(markers[3 * j + 2]);
    double *wk = s->wcur; /* warm start: the previous frame; s->w changes only on success */
    memcpy(wk, s->w, sizeof *wk * ne);
    double R[9], t[3];
    marker_targets(s, wk, s->qm);
    /* Weights from the previous pose's prediction (the head moves little in 10 ms); all valid
     * markers when there is no pose yet or it explains fewer than half of them. */
    uint32_t nvalid = 0;
    for (uint32_t j = 0; j < nm; j++)
        nvalid += ok[j];
    if (!s->have_pose || robust_weights(s, s->qm, p, ok, s->R, s->t, s->mw) < (nvalid + 1) / 2)
        for (uint32_t j = 0; j < nm; j++)
            s->mw[j] = ok[j];
    /* start: robust weighted Procrustes against scan + previous expression */
    if (kabsch(s->qm, p, s->mw, nm, R, t)) {
        rc = err_fail(err, errsz, AVF_EARG, "the valid markers are degenerate (collinear)");
        goto done;
    }
    for (int it = 0; it < s->o.pose_iterations; it++) {
        /* pose (with the marker-level expression), then the weights from its residuals */
        pose_expression_step(s, p, R, t, wk);
        marker_targets(s, wk, s->qm);
        if (robust_weights(s, s->qm, p, ok, R, t, s->mw) < 6) {
            rc = err_fail(err, errsz, AVF_EARG,
                          "fewer than 6 markers within %.3g cm of the fitted face",
                          3 * s->o.outlier_cm);
            goto done;
        }
        /* intermediate Laplacian fits would only warm-start the next joint step, which
         * re-solves w anyway (the same figures on avsynth takes, 40 % more time) */
        if (it + 1 < s->o.pose_iterations)
            continue;
        /* expression: Laplacian deformation of the scan to the pose-free markers, w fitted */
        model_displacements(s, p, R, t, s->mw, r);
        if (deform_z(s, r, s->mw, s->z)) {
            rc = err_fail(err, errsz, AVF_ESOLVE, "the reduced constraint system is singular");
            goto done;
        }
        expression_fit(s, s->z, wk);
        marker_targets(s, wk, s->qm);
    }
    memcpy(s->R, R, sizeof R), memcpy(s->t, t, sizeof t);
    memcpy(s->w, wk, sizeof *wk * ne);
    s->have_pose = 1;
    for (uint32_t e = 0; e < ne; e++)
        w[e] = (float)wk[e];
    ml_subset_eval(s->mouth, w, v);
    if (rms_cm) {
        double se = 0, n = 0;
        for (uint32_t j = 0; j < nm; j++) {
            if (!(s->mw[j] > 0))
                continue;
            for (int a = 0; a < 3; a++) {
                double x = s->R[3 * a] * s->qm[3 * j] + s->R[3 * a + 1] * s->qm[3 * j + 1] +
                           s->R[3 * a + 2] * s->qm[3 * j + 2] + s->t[a] - p[3 * j + a];
                se += x * x;
            }
            n++;
        }
        *rms_cm = (float)sqrt(se / (n > 0 ? n : 1));
    }
    if (deformed) {
        memcpy(deformed, s->scan, sizeof *deformed * 3 * (size_t)s->nv);
        for (int c = 0; c < 3; c++) {
            const double *zc = s->z + (size_t)c * nm;
            for (uint32_t f = 0; f < s->nf; f++) {
                double x = 0;
                for (uint32_t j = 0; j < nm; j++)
                    x += s->G[f + (size_t)s->nf * j] * zc[j];
                deformed[3 * (size_t)s->fvert[f] + (size_t)c] += (float)x;
            }
        }
    }
done:
    free(p), free(r), free(ok);
    return rc;
}

int mocap_pose(const mocap_t *s, float q[4], float t[3])
{
    if (!s || !s->have_pose)
        return AVF_EARG;
    const double *R = s->R;
    double w, x, y, z, tr = R[0] + R[4] + R[8];
    if (tr > 0) {
        double k = 0.5 / sqrt(tr + 1.0);
        w = 0.25 / k, x = (R[7] - R[5]) * k, y = (R[2] - R[6]) * k, z = (R[3] - R[1]) * k;
    } else if (R[0] > R[4] && R[0] > R[8]) {
        double k = 2.0 * sqrt(1.0 + R[0] - R[4] - R[8]);
        w = (R[7] - R[5]) / k, x = 0.25 * k, y = (R[1] + R[3]) / k, z = (R[2] + R[6]) / k;
    } else if (R[4] > R[8]) {
        double k = 2.0 * sqrt(1.0 + R[4] - R[0] - R[8]);
        w = (R[2] - R[6]) / k, x = (R[1] + R[3]) / k, y = 0.25 * k, z = (R[5] + R[7]) / k;
    } else {
        double k = 2.0 * sqrt(1.0 + R[8] - R[0] - R[4]);
        w = (R[3] - R[1]) / k, x = (R[2] + R[6]) / k, y = (R[5] + R[7]) / k, z = 0.25 * k;
    }
    double n = sqrt(w * w + x * x + y * y + z * z);
    if (w < 0)
        n = -n;
    q[0] = (float)(w / n), q[1] = (float)(x / n), q[2] = (float)(y / n), q[3] = (float)(z / n);
    for (int a = 0; a < 3; a++)
        t[a] = (float)s->t[a];
    return 0;
}

/* ---- internals for tests and benchmarks (mocap_internal.h) ------------------------------ */

uint32_t mocap_region_size(const mocap_t *s)
{
    return s->nf;
}

int mocap_deform(mocap_t *s, const double *r, const double *mw, int method, double *d)
{
    uint32_t nm = s->nm, nf = s->nf;
    memset(d, 0, sizeof *d * 3 * (size_t)s->nv);
    if (method == MOCAP_DEFORM_RESPONSE) {
        if (deform_z(s, r, mw, s->z))
            return AVF_ESOLVE;
        for (int c = 0; c < 3; c++)
            for (uint32_t f = 0; f < nf; f++) {
                double x = 0;
                for (uint32_t j = 0; j < nm; j++)
                    x += s->G[f + (size_t)nf * j] * s->z[(size_t)c * nm + j];
                d[3 * (size_t)s->fvert[f] + (size_t)c] = x;
            }
        return 0;
    }
    double lam = s->o.constraint_weight;
    cholmod_factor *F = s->L;
    cholmod_sparse *A = NULL;
    if (method == MOCAP_DEFORM_REFACTOR) {
        double *lj = malloc(sizeof *lj * nm);
        adj_t adj;
        if (!lj || build_adjacency(s, &adj)) {
            free(lj);
            return AVF_ENOMEM;
        }
        for (uint32_t j = 0; j < nm; j++)
            lj[j] = lam * mw[j];
        A = build_normal(s, &adj, lj);
        adj_free(&adj);
        free(lj);
        if (!A)
            return AVF_ENOMEM;
        F = cholmod_analyze(A, &s->cc);
        if (!F || !cholmod_factorize(A, F, &s->cc) || s->cc.status != CHOLMOD_OK) {
            cholmod_free_factor(&F, &s->cc);
            cholmod_free_sparse(&A, &s->cc);
            return AVF_ESOLVE;
        }
    } else {
        for (uint32_t j = 0; j < nm; j++)
            if (mw[j] != 1.0)
                return AVF_EARG; /* the set-up factor holds only for every marker at lambda */
    }
    cholmod_dense *B = cholmod_zeros(nf, 3, CHOLMOD_REAL, &s->cc), *X = NULL;
    int rc = AVF_ENOMEM;
    if (B) {
        double *bx = B->x;
        for (uint32_t j = 0; j < nm; j++)
            for (int c = 0; c < 3; c++)
                bx[s->mf[j] + B->d * (size_t)c] += lam * mw[j] * r[3 * j + c];
        X = cholmod_solve(CHOLMOD_A, F, B, &s->cc);
        rc = X ? 0 : AVF_ESOLVE;
    }
    if (X) {
        const double *x = X->x;
        for (int c = 0; c < 3; c++)
            for (uint32_t f = 0; f < nf; f++)
                d[3 * (size_t)s->fvert[f] + (size_t)c] = x[f + X->d * (size_t)c];
    }
    cholmod_free_dense(&B, &s->cc);
    cholmod_free_dense(&X, &s->cc);
    if (A) {
        cholmod_free_factor(&F, &s->cc);
        cholmod_free_sparse(&A, &s->cc);
    }
    return rc;
}

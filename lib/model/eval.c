/* Accessors and evaluation of the face model (paper Sec. 3, 5.1; kinds explained in model.h).
 * Vertex-coordinate rows are contiguous in every basis (row-major, 3 rows per vertex), so a
 * vertex subset costs only its own rows and the full mesh is one cblas_sgemv. */
#include <cblas.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"

int ml_kind(const ml_model_t *m) { return (int)m->s.kind; }
uint32_t ml_n_vertices(const ml_model_t *m) { return m->s.n_vertices; }
uint32_t ml_n_id(const ml_model_t *m) { return m->s.n_id; }
uint32_t ml_n_exp(const ml_model_t *m) { return m->s.n_exp; }
const char *ml_units(const ml_model_t *m) { return m->s.units; }

const char *ml_expr_name(const ml_model_t *m, uint32_t i)
{
    return i < m->s.n_exp ? m->s.exp_names[i] : NULL;
}

int ml_expr_index(const ml_model_t *m, const char *name)
{
    for (uint32_t i = 0; i < m->s.n_exp; i++)
        if (!strcmp(m->s.exp_names[i], name))
            return (int)i;
    return -1;
}

const uint32_t *ml_triangles(const ml_model_t *m, uint32_t *n_tri)
{
    if (n_tri)
        *n_tri = m->s.n_triangles;
    return m->s.triangles;
}

const uint32_t *ml_tri_uvs(const ml_model_t *m) { return m->s.n_uvs ? m->s.tri_uv : NULL; }

const float *ml_uvs(const ml_model_t *m, uint32_t *n_uv)
{
    if (n_uv)
        *n_uv = m->s.n_uvs;
    return m->s.uvs;
}

uint32_t ml_n_regions(const ml_model_t *m) { return m->s.n_regions; }

const char *ml_region_name(const ml_model_t *m, uint32_t r)
{
    return r < m->s.n_regions ? m->s.region_names[r] : NULL;
}

int ml_region_index(const ml_model_t *m, const char *name)
{
    for (uint32_t i = 0; i < m->s.n_regions; i++)
        if (!strcmp(m->s.region_names[i], name))
            return (int)i;
    return -1;
}

const uint32_t *ml_region_masks(const ml_model_t *m) { return m->s.region_mask; }

int ml_region_mask(const ml_model_t *m, uint32_t r, uint8_t *mask)
{
    if (r >= m->s.n_regions)
        return AVF_EARG;
    for (uint32_t v = 0; v < m->s.n_vertices; v++)
        mask[v] = (uint8_t)((m->s.region_mask[v] >> r) & 1u);
    return AVF_OK;
}

const uint32_t *ml_landmarks(const ml_model_t *m, uint32_t *n)
{
    *n = m->s.n_landmarks;
    return m->s.landmarks;
}

const uint32_t *ml_contour(const ml_model_t *m, uint32_t *n_right, uint32_t *n_left)
{
    *n_right = m->s.n_contour_right;
    *n_left = m->s.n_contour_left;
    return m->s.contour;
}

const uint32_t *ml_mouth_vertices(const ml_model_t *m, uint32_t *n)
{
    *n = m->s.n_mouth;
    return m->s.mouth;
}

const uint32_t *ml_rigid_vertices(const ml_model_t *m, uint32_t *n)
{
    *n = m->s.n_rigid;
    return m->s.rigid;
}

const uint32_t *ml_source_index(const ml_model_t *m, uint32_t *n_source)
{
    if (n_source)
        *n_source = m->s.n_source;
    return m->s.source_index;
}

const float *ml_training_identities(const ml_model_t *m, uint32_t *n)
{
    *n = m->s.n_train_id;
    return m->s.id_train;
}

/* Tucker: identity coordinates u = u_mean + s .* w_id. */
static void tucker_u(const ml_spec_t *s, const float *w_id, float *u)
{
    const float *mean = s->id_mean_scale, *scale = s->id_mean_scale + s->core_id;
    for (uint32_t r = 0; r < s->core_id; r++)
        u[r] = mean[r] + (w_id ? scale[r] * w_id[r] : 0.0f);
}

/* Tucker: expression coordinates d = d_0 + sum_j w_j (d_{j+1} - d_0). */
static void tucker_d(const ml_spec_t *s, const float *w_exp, float *d)
{
    uint32_t R = s->core_exp;
    const float *d0 = s->exp_coord;
    memcpy(d, d0, R * sizeof *d);
    if (!w_exp)
        return;
    for (uint32_t j = 0; j < s->n_exp; j++) {
        float w = w_exp[j];
        if (w == 0.0f)
            continue;
        const float *dj = s->exp_coord + (size_t)(j + 1) * R;
        for (uint32_t k = 0; k < R; k++)
            d[k] += w * (dj[k] - d0[k]);
    }
}

/* Tucker: x = kron(u, d), so that each output coordinate is core_row . x. */
static float *tucker_kron(const ml_spec_t *s, const float *w_id, const float *w_exp)
{
    uint32_t Ri = s->core_id, Re = s->core_exp;
    float *x = malloc(((size_t)Ri * Re + Ri + Re) * sizeof *x);
    if (!x)
        return NULL;
    float *u = x + (size_t)Ri * Re, *d = u + Ri;
    tucker_u(s, w_id, u);
    tucker_d(s, w_exp, d);
    for (uint32_t r = 0; r < Ri; r++)
        for (uint32_t k = 0; k < Re; k++)
            x[(size_t)r * Re + k] = u[r] * d[k];
    return x;
}

/* Additive: add the sparse expression deltas of vertex v, scaled by w_exp, to o[0..2]. */
static inline void add_expr(const ml_spec_t *s, uint32_t v, const float *w_exp, float *o)
{
    for (uint32_t p = s->exp_rowptr[v]; p < s->exp_rowptr[v + 1]; p++) {
        float w = w_exp[s->exp_col[p]];
        const float *d = s->exp_val + 3 * (size_t)p;
        o[0] += w * d[0];
        o[1] += w * d[1];
        o[2] += w * d[2];
    }
}

int ml_eval(const ml_model_t *m, const float *w_id, const float *w_exp, float *out)
{
    const ml_spec_t *s = &m->s;
    int rows = (int)(3 * s->n_vertices);
    if (s->kind == ML_KIND_ADDITIVE) {
        memcpy(out, s->neutral, (size_t)rows * sizeof *out);
        if (w_id && s->n_id)
            cblas_sgemv(CblasRowMajor, CblasNoTrans, rows, (int)s->n_id, 1.0f, s->id_basis,
                        (int)s->n_id, w_id, 1, 1.0f, out, 1);
        if (w_exp)
            for (uint32_t v = 0; v < s->n_vertices; v++)
                add_expr(s, v, w_exp, out + 3 * (size_t)v);
        return AVF_OK;
    }
    float *x = tucker_kron(s, w_id, w_exp);
    if (!x)
        return AVF_ENOMEM;
    int K = (int)(s->core_id * s->core_exp);
    cblas_sgemv(CblasRowMajor, CblasNoTrans, rows, K, 1.0f, s->core, K, x, 1, 0.0f, out, 1);
    free(x);
    return AVF_OK;
}

int ml_eval_subset(const ml_model_t *m, const float *w_id, const float *w_exp,
                   const uint32_t *idx, size_t n, float *out)
{
    const ml_spec_t *s = &m->s;
    for (size_t i = 0; i < n; i++)
        if (idx[i] >= s->n_vertices)
            return AVF_EARG;
    if (s->kind == ML_KIND_ADDITIVE) {
        int K = (int)s->n_id;
        for (size_t i = 0; i < n; i++) {
            size_t v = idx[i];
            float *o = out + 3 * i;
            for (int c = 0; c < 3; c++) {
                o[c] = s->neutral[3 * v + c];
                if (w_id && K)
                    o[c] += cblas_sdot(K, s->id_basis + (3 * v + c) * (size_t)K, 1, w_id, 1);
            }
            if (w_exp)
                add_expr(s, (uint32_t)v, w_exp, o);
        }
        return AVF_OK;
    }
    float *x = tucker_kron(s, w_id, w_exp);
    if (!x)
        return AVF_ENOMEM;
    int K = (int)(s->core_id * s->core_exp);
    for (size_t i = 0; i < n; i++)
        for (int c = 0; c < 3; c++)
            out[3 * i + c] = cblas_sdot(K, s->core + (3 * (size_t)idx[i] + c) * K, 1, x, 1);
    free(x);
    return AVF_OK;
}

/* Base and dense expression basis of the rows of vertices idx[0..n) (idx NULL = all), for one
 * identity: the shared worker of ml_expr_basis and the subset bake. B may be NULL. */
static int bake(const ml_spec_t *s, const uint32_t *idx, size_t n, const float *w_id,
                float *base, float *B)
{
    uint32_t E = s->n_exp;
    if (B)
        memset(B, 0, 3 * n * E * sizeof *B);
    if (s->kind == ML_KIND_ADDITIVE) {
        int K = (int)s->n_id;
        for (size_t i = 0; i < n; i++) {
            size_t v = idx ? idx[i] : i;
            for (int c = 0; c < 3; c++) {
                base[3 * i + c] = s->neutral[3 * v + c];
                if (w_id && K)
                    base[3 * i + c] +=
                        cblas_sdot(K, s->id_basis + (3 * v + c) * (size_t)K, 1, w_id, 1);
            }
            if (!B)
                continue;
            for (uint32_t p = s->exp_rowptr[v]; p < s->exp_rowptr[v + 1]; p++) {
                uint32_t j = s->exp_col[p];
                for (int c = 0; c < 3; c++)
                    B[(3 * i + c) * E + j] = s->exp_val[3 * (size_t)p + c];
            }
        }
        return AVF_OK;
    }
    uint32_t Ri = s->core_id, Re = s->core_exp;
    float *u = malloc(((size_t)Ri + (size_t)Re * (E + 1) + Re) * sizeof *u);
    if (!u)
        return AVF_ENOMEM;
    float *P = u + Ri;      /* one row of C_r x2 u: Re floats */
    float *Dd = P + Re;     /* (d_{j+1} - d_0) rows: E x Re */
    tucker_u(s, w_id, u);
    const float *d0 = s->exp_coord;
    for (uint32_t j = 0; j < E; j++)
        for (uint32_t k = 0; k < Re; k++)
            Dd[(size_t)j * Re + k] = s->exp_coord[(size_t)(j + 1) * Re + k] - d0[k];
    for (size_t i = 0; i < n; i++) {
        size_t v = idx ? idx[i] : i;
        for (int c = 0; c < 3; c++) {
            const float *row = s->core + (3 * v + c) * (size_t)Ri * Re;
            cblas_sgemv(CblasRowMajor, CblasTrans, (int)Ri, (int)Re, 1.0f, row, (int)Re, u, 1,
                        0.0f, P, 1);
            base[3 * i + c] = cblas_sdot((int)Re, P, 1, d0, 1);
            if (B)
                cblas_sgemv(CblasRowMajor, CblasNoTrans, (int)E, (int)Re, 1.0f, Dd, (int)Re, P,
                            1, 0.0f, B + (3 * i + c) * E, 1);
        }
    }
    free(u);
    return AVF_OK;
}

int ml_expr_basis(const ml_model_t *m, const float *w_id, float *base, float *B)
{
    return bake(&m->s, NULL, m->s.n_vertices, w_id, base, B);
}

struct ml_subset {
    const ml_model_t *m;
    size_t n;
    uint32_t *idx;
    float *base; /* 3n */
    float *B;    /* 3n x n_exp */
};

ml_subset_t *ml_subset_new(const ml_model_t *m, const uint32_t *idx, size_t n,
                           const float *w_id, char *err, size_t errsz)
{
    for (size_t i = 0; i < n; i++)
        if (idx[i] >= m->s.n_vertices) {
            err_fail(err, errsz, AVF_EARG, "subset vertex %u out of range (model has %u)", idx[i],
                     m->s.n_vertices);
            return NULL;
        }
    ml_subset_t *s = calloc(1, sizeof *s);
    if (s) {
        s->m = m;
        s->n = n;
        s->idx = malloc((n + 1) * sizeof *s->idx);
        s->base = malloc((3 * n + 1) * sizeof *s->base);
        s->B = malloc((3 * n * m->s.n_exp + 1) * sizeof *s->B);
    }
    if (!s || !s->idx || !s->base || !s->B) {
        ml_subset_free(s);
        err_fail(err, errsz, AVF_ENOMEM, "out of memory for a %zu-vertex subset", n);
        return NULL;
    }
    if (n)
        memcpy(s->idx, idx, n * sizeof *idx);
    if (ml_subset_set_identity(s, w_id)) {
        ml_subset_free(s);
        err_fail(err, errsz, AVF_ENOMEM, "out of memory for a %zu-vertex subset", n);
        return NULL;
    }
    return s;
}

int ml_subset_set_identity(ml_subset_t *s, const float *w_id)
{
    return bake(&s->m->s, s->idx, s->n, w_id, s->base, s->B);
}

void ml_subset_eval(const ml_subset_t *s, const float *w_exp, float *out)
{
    memcpy(out, s->base, 3 * s->n * sizeof *out);
    int E = (int)s->m->s.n_exp;
    if (w_exp && E && s->n)
        cblas_sgemv(CblasRowMajor, CblasNoTrans, (int)(3 * s->n), E, 1.0f, s->B, E, w_exp, 1,
                    1.0f, out, 1);
}

const float *ml_subset_basis(const ml_subset_t *s) { return s->B; }

void ml_subset_free(ml_subset_t *s)
{
    if (!s)
        return;
    free(s->idx);
    free(s->base);
    free(s->B);
    free(s);
}

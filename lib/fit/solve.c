/* The solves of the visual tracker (paper Sec. 5.1): the Gauss-Newton pose step, the
 * normal equations of the residuals in a linear basis, the box-constrained expression step
 * with its priors, and their alternation per frame. */
#include <cblas.h>
#include <math.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif
#include <stdlib.h>
#include <string.h>

#include "track_int.h"

/* Pivots at or below this: H is not positive definite. */
static const double PD_EPS = 1e-12;
/* Levenberg-Marquardt damping of the pose step, relative to each diagonal entry. */
static const double POSE_DAMPING = 1e-3;
/* Projected Gauss-Seidel of the expression step: at most this many sweeps, stopping when the
 * weights change by less than EXP_TOL (sum of |change|) in one. */
enum { EXP_SWEEPS = 30 };
static const double EXP_TOL = 1e-5;

/* Solve the symmetric positive definite n x n system H x = b in place (Cholesky); returns 0,
 * or -1 when H is not positive definite (x untouched). H is destroyed. */
int ft_chol_solve(double *H, double *b, int n)
{
    for (int j = 0; j < n; j++) {
        double d = H[j * n + j];
        for (int k = 0; k < j; k++)
            d -= H[j * n + k] * H[j * n + k];
        if (!(d > PD_EPS))
            return -1;
        d = sqrt(d);
        H[j * n + j] = d;
        for (int i = j + 1; i < n; i++) {
            double s = H[i * n + j];
            for (int k = 0; k < j; k++)
                s -= H[i * n + k] * H[j * n + k];
            H[i * n + j] = s / d;
        }
    }
    for (int i = 0; i < n; i++) {
        double s = b[i];
        for (int k = 0; k < i; k++)
            s -= H[i * n + k] * b[k];
        b[i] = s / H[i * n + i];
    }
    for (int i = n - 1; i >= 0; i--) {
        double s = b[i];
        for (int k = i + 1; k < n; k++)
            s -= H[k * n + i] * b[k];
        b[i] = s / H[i * n + i];
    }
    return 0;
}

static void quat_from_rotvec(const double w[3], float q[4])
{
    double th = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    double s = th > 1e-12 ? sin(th / 2) / th : 0.5;
    q[0] = (float)cos(th / 2);
    q[1] = (float)(w[0] * s), q[2] = (float)(w[1] * s), q[3] = (float)(w[2] * s);
}

void ft_quat_normalise(float q[4])
{
    float n = sqrtf(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (int i = 0; i < 4; i++)
        q[i] = n > 0 ? q[i] / n : (i == 0);
}

/* Gauss-Newton step on the 6 pose parameters. */
void ft_pose_step(fit_tracker_t *t, const vset_t *s)
{
    if (t->pose_fixed) /* fit_tracker_fix_pose: the oracle's pose */
        return;
    double H[36] = {0}, b[6] = {0};
    for (size_t k = 0; k < t->n_res; k++) {
        const resid_t *e = &t->res[k];
        float Y[3], J[6];
        if (e->nv == 3) {
            for (int i = 0; i < 3; i++)
                Y[i] = e->bw[0] * s->X[3 * e->v3[0] + i] + e->bw[1] * s->X[3 * e->v3[1] + i] +
                       e->bw[2] * s->X[3 * e->v3[2] + i] - t->T[i];
        } else {
            for (int i = 0; i < 3; i++)
                Y[i] = s->X[3 * e->v + i] - t->T[i];
        }
        J[0] = e->g[0], J[1] = e->g[1], J[2] = e->g[2];
        ft_cross(Y, e->g, J + 3);
        for (int i = 0; i < 6; i++) {
            b[i] -= e->wt * J[i] * e->r;
            for (int j = 0; j <= i; j++)
                H[i * 6 + j] += e->wt * J[i] * J[j];
        }
    }
    for (int i = 0; i < 6; i++) {
        for (int j = 0; j < i; j++)
            H[j * 6 + i] = H[i * 6 + j];
        H[i * 6 + i] += POSE_DAMPING * (1 + H[i * 6 + i]);
    }
    if (ft_chol_solve(H, b, 6))
        return;
    double w[3] = {b[3], b[4], b[5]};
    float dq[4];
    quat_from_rotvec(w, dq);
    quat_mul(dq, t->q, t->q);
    ft_quat_normalise(t->q);
    for (int i = 0; i < 3; i++)
        t->T[i] += (float)b[i];
}

/* One row of the normal equations' matrix: a[j] = c[0] R[0][j] + c[1] R[1][j] + ... (m terms,
 * summed left to right in float, as the scalar expression it replaces, then widened), four
 * columns at a time with SSE2 where there is SSE2: the same IEEE single operations on each
 * element, so the same numbers; the scalar loop it replaces ran one column per ~4 cycles and
 * was a quarter of the fit (468 points: ~1400 rows x 53 columns, 4 times a frame). */
static void basis_row(double *a, const float *const *R, const float *c, int m, uint32_t K)
{
    uint32_t j = 0;
#ifdef __SSE2__
    if (m == 3) { /* the per-frame rows: one vertex or mesh point */
        __m128 c0 = _mm_set1_ps(c[0]), c1 = _mm_set1_ps(c[1]), c2 = _mm_set1_ps(c[2]);
        for (; j + 4 <= K; j += 4) {
            __m128 acc = _mm_add_ps(_mm_add_ps(_mm_mul_ps(c0, _mm_loadu_ps(R[0] + j)),
                                               _mm_mul_ps(c1, _mm_loadu_ps(R[1] + j))),
                                    _mm_mul_ps(c2, _mm_loadu_ps(R[2] + j)));
            _mm_storeu_pd(a + j, _mm_cvtps_pd(acc));
            _mm_storeu_pd(a + j + 2, _mm_cvtps_pd(_mm_movehl_ps(acc, acc)));
        }
    }
    for (; j + 4 <= K; j += 4) {
        __m128 acc = _mm_mul_ps(_mm_set1_ps(c[0]), _mm_loadu_ps(R[0] + j));
        for (int k = 1; k < m; k++)
            acc = _mm_add_ps(acc, _mm_mul_ps(_mm_set1_ps(c[k]), _mm_loadu_ps(R[k] + j)));
        _mm_storeu_pd(a + j, _mm_cvtps_pd(acc));
        _mm_storeu_pd(a + j + 2, _mm_cvtps_pd(_mm_movehl_ps(acc, acc)));
    }
#endif
    for (; j < K; j++) {
        float v = c[0] * R[0][j];
        for (int k = 1; k < m; k++)
            v += c[k] * R[k][j];
        a[j] = v;
    }
}

/* Normal equations of the residuals in weights x of a linear basis (3n rows x K, row-major):
 * H = sum wt a a^T, b = sum wt a (a . x0 - r), formed as A^T A and A^T y from the rows
 * sqrt(wt) a (BLAS: with the 468 mesh points there are ~1400 residuals a frame). Returns 0 or
 * -1 (out of memory for the rows). */
int ft_normal_equations(fit_tracker_t *t, const float *basis, const float *pt_basis,
                        uint32_t K, const float *x0)
{
    size_t n = t->n_res;
    if (n * K > t->cap_A) {
        double *A = realloc(t->A, 2 * n * K * sizeof *A);
        if (!A)
            return -1;
        t->A = A, t->cap_A = 2 * n * K;
    }
    if (n > t->cap_y) {
        double *y = realloc(t->y, 2 * n * sizeof *y);
        if (!y)
            return -1;
        t->y = y, t->cap_y = 2 * n;
    }
    /* Each row (basis_row), then a . x0 of four rows while they are in the cache (A, ~600 KB
     * with the 468 points, does not stay there): each row's sum runs over j in order as
     * before (the same doubles), and four independent sums keep the adder busy where one sum
     * waited on each addition. */
    double *xd = t->b; /* x0 as doubles (t->b is written only below) */
    for (uint32_t j = 0; j < K; j++)
        xd[j] = x0[j];
    float qi[4] = {t->q[0], -t->q[1], -t->q[2], -t->q[3]};
    for (size_t k0 = 0; k0 < n; k0 += 4) {
        size_t k1 = k0 + 4 < n ? k0 + 4 : n;
        for (size_t k = k0; k < k1; k++) {
            const resid_t *e = &t->res[k];
            double *a = t->A + k * K;
            float h[3];
            quat_rotate(qi, e->g, h); /* R^T g */
            double sw = sqrt(e->wt > 0 ? e->wt : 0);
            for (int i = 0; i < 3; i++)
                h[i] *= (float)sw;
            if (e->nv == 3 && pt_basis) {
                const float *B0 = pt_basis + (size_t)3 * e->v * K;
                const float *R[3] = {B0, B0 + K, B0 + 2 * (size_t)K};
                basis_row(a, R, h, 3, K);
            } else if (e->nv == 3) {
                const float *R[9], *B;
                float c9[9];
                for (int q = 0; q < 3; q++) {
                    B = basis + (size_t)3 * e->v3[q] * K;
                    for (int i = 0; i < 3; i++)
                        R[3 * q + i] = B + i * (size_t)K, c9[3 * q + i] = e->bw[q] * h[i];
                }
                basis_row(a, R, c9, 9, K);
            } else {
                const float *B0 = basis + (size_t)3 * e->v * K;
                const float *R[3] = {B0, B0 + K, B0 + 2 * (size_t)K};
                basis_row(a, R, h, 3, K);
            }
            t->y[k] = sw * e->r;
        }
        if (k1 - k0 == 4) {
            const double *a0 = t->A + k0 * K, *a1 = a0 + K, *a2 = a1 + K, *a3 = a2 + K;
            double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
            for (uint32_t j = 0; j < K; j++)
                s0 += a0[j] * xd[j], s1 += a1[j] * xd[j], s2 += a2[j] * xd[j],
                    s3 += a3[j] * xd[j];
            t->y[k0] = s0 - t->y[k0], t->y[k0 + 1] = s1 - t->y[k0 + 1];
            t->y[k0 + 2] = s2 - t->y[k0 + 2], t->y[k0 + 3] = s3 - t->y[k0 + 3];
        } else {
            for (size_t k = k0; k < k1; k++) {
                const double *a = t->A + k * K;
                double ax = 0;
                for (uint32_t j = 0; j < K; j++)
                    ax += a[j] * xd[j];
                t->y[k] = ax - t->y[k];
            }
        }
    }
    double *H = t->H;
    if (n) {
        cblas_dsyrk(CblasRowMajor, CblasLower, CblasTrans, (int)K, (int)n, 1.0, t->A, (int)K,
                    0.0, H, (int)K);
        cblas_dgemv(CblasRowMajor, CblasTrans, (int)n, (int)K, 1.0, t->A, (int)K, t->y, 1, 0.0,
                    t->b, 1);
    } else {
        memset(H, 0, (size_t)K * K * sizeof *H);
        memset(t->b, 0, K * sizeof *t->b);
    }
    for (uint32_t i = 0; i < K; i++)
        for (uint32_t j = 0; j < i; j++)
            H[(size_t)j * K + i] = H[(size_t)i * K + j];
    return 0;
}

/* Box-constrained [0, 1] expression step: minimise 0.5 w'(H + (l + mu) I + P) w -
 * (b + mu w_prev)'w by projected Gauss-Seidel, warm-started at the current weights. P holds the
 * priors: sym_reg (w_L - w_R)^2 per left/right pair and pair_reg w_a w_b per opposing pair. After
 * the first frame each weight stays within max_step of the previous frame's; with the mouth held
 * (t->held) the mouth expressions are fixed at t->w_conf. With close_le_jaw, mouthClose <= jawOpen
 * (the sweep projects onto that half-space as well as onto the box). 0, or -1 out of memory. */
static int expression_step(fit_tracker_t *t, int first)
{
    uint32_t K = t->NE;
    const float *basis = ml_subset_basis(t->S);
    if (t->have_map && !t->pt_basis_ok) {
        if (!t->pt_basis && !(t->pt_basis = malloc((size_t)3 * N_MESH * K * sizeof *t->pt_basis)))
            return -1;
        for (uint32_t p = 0; p < N_MESH; p++)
            for (size_t r = 0; r < 3 * (size_t)K; r++) {
                float v = 0;
                for (int c = 0; c < 3; c++)
                    v += t->pt_b[3 * p + c] * basis[(size_t)3 * t->pt_c[3 * p + c] * K + r];
                t->pt_basis[(size_t)3 * p * K + r] = v;
            }
        t->pt_basis_ok = 1;
    }
    if (ft_normal_equations(t, basis, t->have_map ? t->pt_basis : NULL, K, t->w_exp))
        return -1;
    float mu = first ? 0 : t->o.smooth;
    float reg = !t->depth_now && t->o.exp_reg_2d >= 0 ? t->o.exp_reg_2d : t->o.exp_reg;
    for (uint32_t i = 0; i < K; i++) {
        t->H[(size_t)i * K + i] += reg + mu;
        t->b[i] += mu * t->w_prev[i];
    }
    /* The learned mouth prior (prior.c): prior_reg (w - mean)' P (w - mean). */
    const fit_prior_t *pr = t->o.mouth_prior;
    float lp = t->depth_now ? t->o.prior_reg : t->o.prior_reg_2d;
    double ms = 1;
    if (pr && lp > 0 && pr->n_exp == K && t->o.prior_adapt) {
        /* The mean's pull scaled by how far the last frame's mouth was from rest, relative to
         * the prior's mean: a resting mouth is not pulled open. */
        double a = 0, am = 0;
        for (uint32_t j = 0; j < K; j++)
            a += first ? 0 : t->w_prev[j] * (pr->mean[j] != 0), am += pr->mean[j];
        ms = am > 0 ? fmin(1, t->o.prior_adapt * a / am) : 0;
    }
    if (pr && lp > 0 && pr->n_exp == K)
        for (uint32_t i = 0; i < K; i++) {
            const float *Pi = pr->prec + (size_t)i * K;
            double pm = 0;
            for (uint32_t j = 0; j < K; j++) {
                t->H[(size_t)i * K + j] += lp * Pi[j];
                pm += Pi[j] * pr->mean[j];
            }
            t->b[i] += lp * ms * pm;
        }
    for (uint32_t k = 0; k < t->n_sym; k++) {
        size_t a = t->sym[2 * k], c = t->sym[2 * k + 1];
        t->H[a * K + a] += t->o.sym_reg, t->H[c * K + c] += t->o.sym_reg;
        t->H[a * K + c] -= t->o.sym_reg, t->H[c * K + a] -= t->o.sym_reg;
    }
    for (uint32_t k = 0; k < t->n_pair; k++) {
        size_t a = t->pair[2 * k], c = t->pair[2 * k + 1];
        t->H[a * K + c] += 0.5 * t->o.pair_reg, t->H[c * K + a] += 0.5 * t->o.pair_reg;
    }
    double *w = t->wd, *lo = t->bnd, *hi = t->bnd + K;
    float step = first ? 0 : t->o.max_step;
    for (uint32_t i = 0; i < K; i++) {
        lo[i] = 0, hi[i] = 1;
        if (step > 0) {
            lo[i] = fmax(0, t->w_prev[i] - step);
            hi[i] = fmin(1, t->w_prev[i] + step);
        }
        if (t->held && t->exp_mouth[i])
            lo[i] = hi[i] = t->w_conf[i];
        w[i] = fmin(hi[i], fmax(lo[i], t->w_exp[i]));
    }
    int couple = t->o.close_le_jaw && t->jaw >= 0 && t->close >= 0;
    for (int sweep = 0; sweep < EXP_SWEEPS; sweep++) {
        double change = 0;
        for (uint32_t i = 0; i < K; i++) {
            if (lo[i] == hi[i])
                continue;
            const double *Hi = t->H + (size_t)i * K;
            double s = t->b[i];
            for (uint32_t j = 0; j < K; j++)
                s -= Hi[j] * w[j];
            double nw = w[i] + s / Hi[i], l = lo[i], h = hi[i];
            if (couple && (int)i == t->close && w[t->jaw] < h)
                h = fmax(l, w[t->jaw]);
            if (couple && (int)i == t->jaw && w[t->close] > l)
                l = fmin(h, w[t->close]);
            nw = nw < l ? l : nw > h ? h : nw;
            change += fabs(nw - w[i]);
            w[i] = nw;
        }
        if (change < EXP_TOL)
            break;
    }
    for (uint32_t i = 0; i < K; i++)
        t->w_exp[i] = (float)w[i];
    return 0;
}

/* Pose and expression alternations of one frame on the per-frame set s (Sec. 5.1). 0 or
 * FIT_ENOMEM. */
int ft_fit_pose_expression(fit_tracker_t *t, vset_t *s, const fit_camera_t *c,
                           const fit_landmarks_t *lm, const fit_depth_t *depth, int first)
{
    for (int it = 0; it < t->o.iterations; it++) {
        ft_to_camera(t, s);
        if (ft_build(t, s, c, lm, depth, t->o.pose_depth_wt < 0 ? t->o.depth_wt : t->o.pose_depth_wt))
            return FIT_ENOMEM;
        ft_pose_step(t, s);
        ft_to_camera(t, s);
        if (ft_build(t, s, c, lm, depth, t->o.depth_wt))
            return FIT_ENOMEM;
        if (expression_step(t, first))
            return FIT_ENOMEM;
        ml_subset_eval(t->S, t->w_exp, t->PS);
    }
    return FIT_OK;
}

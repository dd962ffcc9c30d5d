/* Building the MediaPipe-to-model map from renders: lifting, choosing, iBUG assignment
 * (correspond/build.h). */
#include "correspond/build.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "util/quat.h"

static float dist3(const float *a, const float *b)
{
    return sqrtf((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                 (a[2] - b[2]) * (a[2] - b[2]));
}

int corr_face_tris_init(corr_face_tris_t *ft, const uint32_t *tri, uint32_t n_tri,
                        const uint8_t *in_face)
{
    ft->n = 0;
    ft->tri = malloc((n_tri ? n_tri : 1) * sizeof *ft->tri);
    ft->sphere = malloc(4 * sizeof(float) * (n_tri ? n_tri : 1));
    if (!ft->tri || !ft->sphere) {
        corr_face_tris_free(ft);
        return AVF_ENOMEM;
    }
    for (uint32_t k = 0; k < n_tri; k++)
        if (in_face[tri[3 * k]] && in_face[tri[3 * k + 1]] && in_face[tri[3 * k + 2]])
            ft->tri[ft->n++] = k;
    return AVF_OK;
}

void corr_face_tris_free(corr_face_tris_t *ft)
{
    free(ft->tri), free(ft->sphere);
    ft->tri = NULL, ft->sphere = NULL, ft->n = 0;
}

void corr_face_tris_update(corr_face_tris_t *ft, const uint32_t *tri, const float *v)
{
    for (uint32_t k = 0; k < ft->n; k++) {
        const uint32_t *t = tri + 3 * (size_t)ft->tri[k];
        float *s = ft->sphere + 4 * (size_t)k, r2 = 0;
        for (int d = 0; d < 3; d++)
            s[d] = (v[3 * t[0] + d] + v[3 * t[1] + d] + v[3 * t[2] + d]) / 3;
        for (int c = 0; c < 3; c++) {
            float dd = 0;
            for (int d = 0; d < 3; d++)
                dd += (v[3 * t[c] + d] - s[d]) * (v[3 * t[c] + d] - s[d]);
            r2 = dd > r2 ? dd : r2;
        }
        s[3] = sqrtf(r2);
    }
}

float corr_face_nearest(const corr_face_tris_t *ft, const uint32_t *tri, const float *v,
                        const float p[3], uint32_t *tri_out, float bary[3])
{
    float best = INFINITY, b[3];
    for (uint32_t k = 0; k < ft->n; k++) {
        const float *s = ft->sphere + 4 * (size_t)k;
        float dx = p[0] - s[0], dy = p[1] - s[1], dz = p[2] - s[2];
        float lo = sqrtf(dx * dx + dy * dy + dz * dz) - s[3];
        /* The sphere bounds the triangle: it cannot beat the best so far. */
        if (lo > 0 && lo * lo >= best)
            continue;
        const uint32_t *t = tri + 3 * (size_t)ft->tri[k];
        float d2 = corr_closest_on_triangle(p, v + 3 * t[0], v + 3 * t[1], v + 3 * t[2], b);
        if (d2 < best) {
            best = d2;
            *tri_out = ft->tri[k];
            memcpy(bary, b, sizeof b);
        }
    }
    return sqrtf(best);
}

int corr_lift(const float xy[2], const float *depth, int width, int height, float max_depth_cm,
              const corr_camera_t *cam, const corr_view_t *vw, const corr_face_tris_t *ft,
              const uint32_t *tri, const float *verts, const float *canon, corr_lift_t *out)
{
    float x = xy[0], y = xy[1];
    int j = (int)floorf(x), i = (int)floorf(y);
    if (i < 2 || j < 2 || i >= height - 2 || j >= width - 2)
        return CORR_SKIP_OUTSIDE;
    float w0 = depth[(size_t)i * width + j];
    if (w0 <= 0 || w0 > max_depth_cm)
        return CORR_SKIP_BACKGROUND;
    /* A depth edge within 2 px: the point may belong to either side. */
    float lo = w0, hi = w0;
    for (int di = -2; di <= 2; di++)
        for (int dj = -2; dj <= 2; dj++) {
            float z = depth[(size_t)(i + di) * width + (j + dj)];
            if (z <= 0 || z > max_depth_cm)
                return CORR_SKIP_EDGE;
            lo = z < lo ? z : lo, hi = z > hi ? z : hi;
        }
    if (hi - lo > 2.5f)
        return CORR_SKIP_EDGE;
    float c[3] = {(x - cam->cx) * w0 / cam->fx, -(y - cam->cy) * w0 / cam->fy, -w0};
    float dcam[3] = {c[0] - vw->t[0], c[1] - vw->t[1], c[2] - vw->t[2]}, pm[3];
    float qinv[4] = {vw->q[0], -vw->q[1], -vw->q[2], -vw->q[3]};
    quat_rotate(qinv, dcam, pm);
    uint32_t t;
    float b[3];
    if (corr_face_nearest(ft, tri, verts, pm, &t, b) > 1.0f)
        return CORR_SKIP_FAR;
    const uint32_t *tv = tri + 3 * (size_t)t;
    /* Grazing surface: the angle between the triangle's normal and the viewing ray. */
    float e1[3], e2[3], nm[3], nc[3];
    for (int d = 0; d < 3; d++) {
        e1[d] = verts[3 * tv[1] + d] - verts[3 * tv[0] + d];
        e2[d] = verts[3 * tv[2] + d] - verts[3 * tv[0] + d];
    }
    nm[0] = e1[1] * e2[2] - e1[2] * e2[1];
    nm[1] = e1[2] * e2[0] - e1[0] * e2[2];
    nm[2] = e1[0] * e2[1] - e1[1] * e2[0];
    quat_rotate(vw->q, nm, nc);
    float cosv = -(nc[0] * c[0] + nc[1] * c[1] + nc[2] * c[2]) /
                 (sqrtf(nc[0] * nc[0] + nc[1] * nc[1] + nc[2] * nc[2]) *
                      sqrtf(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) + 1e-20f);
    if (cosv < 0.3f)
        return CORR_SKIP_GRAZING;
    out->tri = t;
    memcpy(out->bary, b, sizeof b);
    for (int d = 0; d < 3; d++)
        out->pos[d] = b[0] * canon[3 * tv[0] + d] + b[1] * canon[3 * tv[1] + d] +
                      b[2] * canon[3 * tv[2] + d];
    return CORR_LIFTED;
}

float corr_reproj_error(const corr_lift_t *s, const corr_view_t *vw, const float *vv,
                        const uint32_t *tri, const corr_camera_t *cam, const float xy[2],
                        float *w)
{
    const uint32_t *tv = tri + 3 * (size_t)s->tri;
    float p[3], uv[2];
    for (int d = 0; d < 3; d++)
        p[d] = s->bary[0] * vv[3 * tv[0] + d] + s->bary[1] * vv[3 * tv[1] + d] +
               s->bary[2] * vv[3 * tv[2] + d];
    float ww = corr_project(vw->q, vw->t, cam->fx, cam->fy, cam->cx, cam->cy, p, uv);
    if (w)
        *w = ww;
    return hypotf(uv[0] - xy[0], uv[1] - xy[1]);
}

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

float corr_quantile(float *x, size_t n, double q)
{
    if (!n)
        return NAN;
    qsort(x, n, sizeof *x, cmp_float);
    size_t k = (size_t)floor(q * (double)(n - 1) + 0.5);
    return x[k];
}

int corr_choose_point(const corr_lift_t *s, int n, const corr_view_t *views,
                      const float *view_verts, uint32_t n_vertices, const uint32_t *tri,
                      const corr_camera_t *cam, const float *det_xy, size_t det_stride,
                      const corr_face_tris_t *ft, const float *canon, corr_lift_t *best)
{
    if (n < 1)
        return AVF_EARG;
    float *tmp = malloc((size_t)n * sizeof *tmp);
    if (!tmp)
        return AVF_ENOMEM;
    int medoid = 0;
    double best_sum = INFINITY;
    for (int a = 0; a < n; a++) {
        double sum = 0;
        for (int b = 0; b < n; b++)
            sum += dist3(s[a].pos, s[b].pos);
        if (sum < best_sum)
            best_sum = sum, medoid = a;
    }
    for (int j = 0; j < n; j++)
        tmp[j] = dist3(s[j].pos, s[medoid].pos);
    float radius = 3 * corr_quantile(tmp, (size_t)n, 0.5);
    radius = radius < 0.3f ? 0.3f : radius;
    float med[3];
    for (int d = 0; d < 3; d++) {
        int m_in = 0;
        for (int j = 0; j < n; j++)
            if (dist3(s[j].pos, s[medoid].pos) <= radius)
                tmp[m_in++] = s[j].pos[d];
        med[d] = corr_quantile(tmp, (size_t)m_in, 0.5);
    }
    free(tmp);
    corr_lift_t cand_med = {.view = -1};
    corr_face_nearest(ft, tri, canon, med, &cand_med.tri, cand_med.bary);
    memcpy(cand_med.pos, med, sizeof med);
    double best_score = INFINITY;
    const corr_lift_t *win = &cand_med;
    for (int c = -1; c < n; c++) {
        const corr_lift_t *cs = c < 0 ? &cand_med : &s[c];
        double score = 0;
        for (int j = 0; j < n; j++) {
            int v = s[j].view;
            float e = corr_reproj_error(cs, &views[v], view_verts + (size_t)v * 3 * n_vertices,
                                        tri, cam, det_xy + (size_t)v * det_stride, NULL);
            e = e < 4 ? e : 4;
            score += (double)e * e;
        }
        if (score < best_score)
            best_score = score, win = cs;
    }
    *best = *win;
    return AVF_OK;
}

void corr_point_fill(corr_point_t *cp, const corr_lift_t *best, const corr_lift_t *s, int n,
                     const float *canon, const uint8_t *in_face, uint32_t n_vertices,
                     const uint32_t *tri)
{
    cp->triangle = best->tri;
    memcpy(cp->bary, best->bary, sizeof cp->bary);
    float sp[3];
    const uint32_t *tv = tri + 3 * (size_t)cp->triangle;
    for (int d = 0; d < 3; d++)
        sp[d] = cp->bary[0] * canon[3 * tv[0] + d] + cp->bary[1] * canon[3 * tv[1] + d] +
                cp->bary[2] * canon[3 * tv[2] + d];
    float bestv = INFINITY;
    cp->vertex = tv[0];
    for (uint32_t v = 0; v < n_vertices; v++)
        if (in_face[v]) {
            float dd = dist3(canon + 3 * v, sp);
            if (dd < bestv)
                bestv = dd, cp->vertex = v;
        }
    /* The median of the distances, by selection over a small stack copy when it fits. */
    float stack[256], *tmp = n <= 256 ? stack : malloc((size_t)n * sizeof *tmp);
    if (tmp) {
        for (int j = 0; j < n; j++)
            tmp[j] = dist3(s[j].pos, sp);
        cp->spread_cm = corr_quantile(tmp, (size_t)n, 0.5);
        if (tmp != stack)
            free(tmp);
    } else {
        cp->spread_cm = NAN;
    }
    cp->views = (uint32_t)n;
}

int corr_assign_ibug(corr_map_t *map, const uint32_t *lm, const float *mapped,
                     const float *neutral, const float *mapped_open, const float *open)
{
    float *cost = malloc((size_t)CORR_N_IBUG * CORR_N_POINTS * sizeof *cost);
    if (!cost)
        return AVF_ENOMEM;
    for (int l = 0; l < CORR_N_IBUG; l++)
        for (int k = 0; k < CORR_N_POINTS; k++)
            cost[l * CORR_N_POINTS + k] = dist3(mapped + 3 * k, neutral + 3 * (size_t)lm[l]) +
                                          dist3(mapped_open + 3 * k, open + 3 * (size_t)lm[l]);
    uint8_t l_done[CORR_N_IBUG] = {0}, k_used[CORR_N_POINTS] = {0};
    for (int round = 0; round < CORR_N_IBUG; round++) {
        int bl = -1, bk = -1;
        float bc = INFINITY;
        for (int l = 0; l < CORR_N_IBUG; l++)
            for (int k = 0; k < CORR_N_POINTS && !l_done[l]; k++)
                if (!k_used[k] && cost[l * CORR_N_POINTS + k] < bc)
                    bc = cost[l * CORR_N_POINTS + k], bl = l, bk = k;
        if (bl < 0) { /* every remaining cost non-finite: the meshes hold NaN */
            free(cost);
            return AVF_EARG;
        }
        l_done[bl] = 1, k_used[bk] = 1;
        map->ibug[bl] = (uint32_t)bk;
        map->ibug_dist_cm[bl] = dist3(mapped + 3 * bk, neutral + 3 * (size_t)lm[bl]);
    }
    free(cost);
    return AVF_OK;
}

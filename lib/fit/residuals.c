/* The visual tracker's residuals (paper Sec. 5.1; the list in track.c's head comment):
 * landmarks in 2D and lifted through the depth, depth samples point-to-plane, each a scalar
 * residual of one vertex (or mesh-map point) in camera coordinates with its gradient. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "model/contour.h"
#include "track_int.h"

/* depth_plane: the normal from the depth this many colour pixels either way (~0.5 cm at
 * 70 cm for 320x240), and no plane across a step of more than DEPTH_STEP_CM to a neighbour
 * (silhouettes, occluder edges). */
static const float NORMAL_SPAN_PX = 2.0f;
static const float DEPTH_STEP_CM = 1.5f;
/* The jaw landmarks (iBUG 0-16) follow the silhouette, less reliably than the inner ones. */
static const float JAW_LM_WT = 0.3f;
/* iBUG 48-67 are the mouth's. */
enum { FIRST_MOUTH_LM = 48 };


void ft_cross(const float a[3], const float b[3], float o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

static int push(fit_tracker_t *t, uint32_t v, const float g[3], float r, float wt, uint8_t kind)
{
    if (t->n_res == t->cap_res) {
        size_t cap = t->cap_res ? 2 * t->cap_res : 1024;
        resid_t *n = realloc(t->res, cap * sizeof *n);
        if (!n)
            return -1;
        t->res = n, t->cap_res = cap;
    }
    resid_t *e = &t->res[t->n_res++];
    e->v = v, e->g[0] = g[0], e->g[1] = g[1], e->g[2] = g[2], e->r = r, e->wt = wt;
    e->kind = kind;
    e->nv = 1;
    return 0;
}

/* A residual of MediaPipe point p (point set 1): its triangle's corners, barycentric. */
static int push_point(fit_tracker_t *t, uint32_t p, const float g[3], float r, float wt,
                      uint8_t kind)
{
    if (push(t, 0, g, r, wt, kind))
        return -1;
    resid_t *e = &t->res[t->n_res - 1];
    e->nv = 3;
    e->v = p; /* the row of pt_basis */
    for (int k = 0; k < 3; k++)
        e->v3[k] = t->pt_c[3 * p + k], e->bw[k] = t->pt_b[3 * p + k];
    return 0;
}

/* Position of MediaPipe point p on a vertex set's coordinates (model P or camera X): the
 * barycentric combination of its triangle's corners, as corr_eval computes it on a full mesh. */
static void point_at(const fit_tracker_t *t, const float *V, uint32_t p, float out[3])
{
    for (int k = 0; k < 3; k++)
        out[k] = 0;
    for (int j = 0; j < 3; j++) {
        const float *c = V + 3 * t->pt_c[3 * p + j];
        float b = t->pt_b[3 * p + j];
        for (int k = 0; k < 3; k++)
            out[k] += b * c[k];
    }
}

/* Landmark i of lm (either point set) on vertex-set coordinates V (only the 68 iBUG vertices
 * themselves for point set 0: no contour sliding). */
void ft_landmark_at(const fit_tracker_t *t, const fit_landmarks_t *lm, const float *V,
                    uint32_t i, float out[3])
{
    if (lm->point_set == 1)
        point_at(t, V, i, out);
    else
        memcpy(out, V + 3 * i, 3 * sizeof *out);
}

/* Whether landmark i is one the pose initialisation and the point count use: not the jaw
 * (iBUG 0-16) or the outline points, whose positions follow the silhouette. */
int ft_landmark_inner(const fit_tracker_t *t, const fit_landmarks_t *lm, uint32_t i)
{
    return lm->point_set == 1 ? !t->pt_outline[i] : i >= N_JAW;
}

/* Whether landmark i lies on the mouth (iBUG 48-67; mesh points within 1 cm of the lips). */
int ft_landmark_mouth(const fit_tracker_t *t, const fit_landmarks_t *lm, uint32_t i)
{
    return lm->point_set == 1 ? t->pt_mouth[i] : i >= FIRST_MOUTH_LM;
}

void ft_to_camera(const fit_tracker_t *t, vset_t *s)
{
    for (uint32_t i = 0; i < s->n; i++) {
        quat_rotate(t->q, s->P + 3 * i, s->X + 3 * i);
        for (int k = 0; k < 3; k++)
            s->X[3 * i + k] += t->T[k];
    }
}

/* Depth point and surface normal (towards the camera) at colour pixel (u, v). */
int ft_depth_plane(fit_tracker_t *t, const fit_depth_t *d, const fit_camera_t *c, float u,
                   float v, float p[3], float nrm[3])
{
    float dist, a, b, e, f;
    if (!ft_depth_at1(t, d, c, u, v, &dist))
        return 0;
    const float h = NORMAL_SPAN_PX;
    if (!ft_depth_at1(t, d, c, u - h, v, &a) || !ft_depth_at1(t, d, c, u + h, v, &b) ||
        !ft_depth_at1(t, d, c, u, v - h, &e) || !ft_depth_at1(t, d, c, u, v + h, &f))
        return 0;
    if (fabsf(a - dist) > DEPTH_STEP_CM || fabsf(b - dist) > DEPTH_STEP_CM || fabsf(e - dist) > DEPTH_STEP_CM ||
        fabsf(f - dist) > DEPTH_STEP_CM)
        return 0;
    float pa[3], pb[3], pe[3], pf[3], du[3], dv[3];
    fit_backproject(c, u, v, dist, p);
    fit_backproject(c, u - h, v, a, pa), fit_backproject(c, u + h, v, b, pb);
    fit_backproject(c, u, v - h, e, pe), fit_backproject(c, u, v + h, f, pf);
    for (int k = 0; k < 3; k++)
        du[k] = pb[k] - pa[k], dv[k] = pf[k] - pe[k];
    ft_cross(du, dv, nrm);
    float n = sqrtf(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
    if (!(n > 0))
        return 0;
    if (nrm[0] * p[0] + nrm[1] * p[1] + nrm[2] * p[2] > 0)
        n = -n;
    for (int k = 0; k < 3; k++)
        nrm[k] /= n;
    return 1;
}

/* Build the residuals of the current pose for vertex set s (camera coordinates in s->X). */
int ft_build(fit_tracker_t *t, const vset_t *s, const fit_camera_t *c,
             const fit_landmarks_t *lm, const fit_depth_t *depth, float depth_wt)
{
    t->n_res = 0;
    if (lm->point_set == 1) {
        /* Each point weighs 68 / (points used), so that the landmarks together weigh as the
         * 68 iBUG ones do against the depth samples and the priors. */
        uint32_t used = 0;
        for (uint32_t i = 0; i < N_MESH; i++)
            used += !t->pt_outline[i] && lm->confidence[i] > 0;
        float scale = used ? (float)N_LM / (float)used : 0;
        for (uint32_t i = 0; i < N_MESH; i++) {
            if (t->pt_outline[i] || !(lm->confidence[i] > 0) ||
                (t->mouth_occ && t->pt_mouth[i]))
                continue;
            float X[3];
            point_at(t, s->X, i, X);
            float w = -X[2];
            if (!(w > 1))
                continue;
            float uv[2];
            fit_project(c, X, uv);
            float wt = scale * lm->confidence[i] *
                       (t->pt_mouth[i] ? (depth ? t->o.lip_wt : t->o.lip_wt_2d) : 1.0f);
            float gu[3] = {1, 0, X[0] / w}, gv[3] = {0, -1, -X[1] / w};
            if (push_point(t, i, gu, (uv[0] - lm->points[2 * i]) * w / c->fx, wt, 0) ||
                push_point(t, i, gv, (uv[1] - lm->points[2 * i + 1]) * w / c->fy, wt, 0))
                return -1;
            if (depth && t->lift[i] > 0 && fabsf(t->lift[i] - w) < t->o.reject_cm &&
                w - t->lift[i] < t->o.front_cm) {
                float gz[3] = {0, 0, -1};
                if (push_point(t, i, gz, w - t->lift[i], wt, 1))
                    return -1;
            }
        }
        goto samples;
    }
    uint8_t use[N_JAW];
    fit_jaw_choose(c, s->X, s->X + 3 * N_LM, t->n_right, t->n_left, use);
    for (uint32_t i = 0; i < N_LM; i++) {
        if (!(lm->confidence[i] > 0) || (t->mouth_occ && i >= FIRST_MOUTH_LM))
            continue;
        uint32_t v = i;
        if (i < N_JAW && use[i])
            v = N_LM + (uint32_t)ml_contour_substitute((int)i, t->n_right, t->n_left);
        const float *X = s->X + 3 * v;
        float w = -X[2];
        if (!(w > 1))
            continue;
        float uv[2];
        fit_project(c, X, uv);
        float wt = (i < N_JAW ? JAW_LM_WT : i < FIRST_MOUTH_LM ? 1.0f : depth ? t->o.lip_wt : t->o.lip_wt_2d) *
                   lm->confidence[i];
        float gu[3] = {1, 0, X[0] / w}, gv[3] = {0, -1, -X[1] / w};
        if (push(t, v, gu, (uv[0] - lm->points[2 * i]) * w / c->fx, wt, 0) ||
            push(t, v, gv, (uv[1] - lm->points[2 * i + 1]) * w / c->fy, wt, 0))
            return -1;
        /* The jaw's depth is the silhouette's: not a correspondence. */
        if (depth && i >= N_JAW && t->lift[i] > 0 && fabsf(t->lift[i] - w) < t->o.reject_cm &&
            w - t->lift[i] < t->o.front_cm) {
            float gz[3] = {0, 0, -1};
            if (push(t, v, gz, w - t->lift[i], wt, 1))
                return -1;
        }
    }
samples:
    if (depth && depth_wt > 0) {
        for (uint32_t j = s->ds0; j < s->n; j++) {
            const float *X = s->X + 3 * j;
            float uv[2], p[3], nrm[3];
            if (!fit_project(c, X, uv) || !ft_depth_plane(t, depth, c, uv[0], uv[1], p, nrm))
                continue;
            /* Farther off than reject_cm, or nearer than the model by front_cm (an occluder in
             * front of the face): no correspondence. */
            if (fabsf(p[2] - X[2]) > t->o.reject_cm || p[2] - X[2] > t->o.front_cm)
                continue;
            float r = nrm[0] * (X[0] - p[0]) + nrm[1] * (X[1] - p[1]) + nrm[2] * (X[2] - p[2]);
            /* the lip vector is the output that matters downstream (Sec. 5.3) */
            float wj = depth_wt * (j < s->ds0 + t->n_mouth && s->ds0 == t->off_mouth ? t->o.mouth_depth_wt : 1.0f);
            if (push(t, j, nrm, r, wj, 2))
                return -1;
        }
    }
    return 0;
}

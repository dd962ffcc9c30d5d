/* The visual tracker's initial pose: rigid alignment of the landmark vertices to the
 * landmarks lifted through the depth, or a frontal guess refined in 2D without it. */
#include <math.h>

#include "track_int.h"

/* Rigid alignment (Horn's quaternion method) of model points P to camera points Q, weights. */
static int align_rigid(const float *P, const float *Q, const float *wt, int n, float q[4],
                       float T[3])
{
    double sw = 0, cp[3] = {0}, cq[3] = {0};
    for (int i = 0; i < n; i++) {
        sw += wt[i];
        for (int k = 0; k < 3; k++)
            cp[k] += wt[i] * P[3 * i + k], cq[k] += wt[i] * Q[3 * i + k];
    }
    if (sw <= 0)
        return -1;
    for (int k = 0; k < 3; k++)
        cp[k] /= sw, cq[k] /= sw;
    double S[3][3] = {{0}};
    for (int i = 0; i < n; i++)
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                S[a][b] += wt[i] * (P[3 * i + a] - cp[a]) * (Q[3 * i + b] - cq[b]);
    double N[4][4] = {
        {S[0][0] + S[1][1] + S[2][2], S[1][2] - S[2][1], S[2][0] - S[0][2], S[0][1] - S[1][0]},
        {S[1][2] - S[2][1], S[0][0] - S[1][1] - S[2][2], S[0][1] + S[1][0], S[2][0] + S[0][2]},
        {S[2][0] - S[0][2], S[0][1] + S[1][0], -S[0][0] + S[1][1] - S[2][2], S[1][2] + S[2][1]},
        {S[0][1] - S[1][0], S[2][0] + S[0][2], S[1][2] + S[2][1], -S[0][0] - S[1][1] + S[2][2]}};
    /* Largest eigenvector by power iteration on N + c I (c makes it positive definite). */
    double c = 0;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            c += fabs(N[i][j]);
    double v[4] = {1, 0, 0, 0};
    for (int it = 0; it < 200; it++) {
        double nv[4] = {0}, nn = 0;
        for (int i = 0; i < 4; i++) {
            for (int j = 0; j < 4; j++)
                nv[i] += N[i][j] * v[j];
            nv[i] += c * v[i];
            nn += nv[i] * nv[i];
        }
        nn = sqrt(nn);
        if (!(nn > 0))
            return -1;
        for (int i = 0; i < 4; i++)
            v[i] = nv[i] / nn;
    }
    for (int i = 0; i < 4; i++)
        q[i] = (float)v[i];
    ft_quat_normalise(q);
    float cpf[3] = {(float)cp[0], (float)cp[1], (float)cp[2]}, rc[3];
    quat_rotate(q, cpf, rc);
    for (int k = 0; k < 3; k++)
        T[k] = (float)cq[k] - rc[k];
    return 0;
}

/* Initial pose from the landmarks: rigid alignment to the lifted points when the depth gives
 * enough of them, else a frontal guess scaled by the eye distance and refined in 2D. */
void ft_init_pose(fit_tracker_t *t, vset_t *s, const fit_camera_t *c,
                  const fit_landmarks_t *lm, const fit_depth_t *depth)
{
    if (t->pose_fixed) /* fit_tracker_fix_pose: the oracle's pose */
        return;
    float *P = t->init_P, *Q = t->init_Q, *wt = t->init_wt;
    int n = 0;
    uint32_t n_lm = lm->n_points;
    if (depth) {
        for (uint32_t i = 0; i < n_lm; i++) {
            if (!ft_landmark_inner(t, lm, i) || !(lm->confidence[i] > 0) || !(t->lift[i] > 0))
                continue;
            ft_landmark_at(t, lm, s->P, i, P + 3 * n);
            fit_backproject(c, lm->points[2 * i], lm->points[2 * i + 1], t->lift[i], Q + 3 * n);
            wt[n++] = 1;
        }
    }
    if (n >= 6 && !align_rigid(P, Q, wt, n, t->q, t->T)) {
        /* Once more without the points the first alignment explains worst (occluders,
         * misregistration). */
        for (int i = 0; i < n; i++) {
            float x[3];
            quat_rotate(t->q, P + 3 * i, x);
            float d = 0;
            for (int k = 0; k < 3; k++)
                d += (x[k] + t->T[k] - Q[3 * i + k]) * (x[k] + t->T[k] - Q[3 * i + k]);
            wt[i] = d < t->o.reject_cm * t->o.reject_cm ? 1.0f : 0.0f;
        }
        align_rigid(P, Q, wt, n, t->q, t->T);
    } else {
        /* Frontal: model faces +z, the camera looks down -z. */
        t->q[0] = 1, t->q[1] = t->q[2] = t->q[3] = 0;
        double su = 0, sv = 0, sm[3] = {0};
        int k = 0;
        for (uint32_t i = 0; i < n_lm; i++) {
            if (!ft_landmark_inner(t, lm, i) || !(lm->confidence[i] > 0))
                continue;
            float Pi[3];
            ft_landmark_at(t, lm, s->P, i, Pi);
            su += lm->points[2 * i], sv += lm->points[2 * i + 1];
            for (int j = 0; j < 3; j++)
                sm[j] += Pi[j];
            k++;
        }
        if (!k)
            return;
        /* Scale from the spread of the points about their centroid. */
        double cu = su / k, cv = sv / k, spread_px = 0, spread_cm = 0;
        for (uint32_t i = 0; i < n_lm; i++) {
            if (!ft_landmark_inner(t, lm, i) || !(lm->confidence[i] > 0))
                continue;
            float Pi[3];
            ft_landmark_at(t, lm, s->P, i, Pi);
            spread_px += hypot((lm->points[2 * i] - cu) / c->fx, (lm->points[2 * i + 1] - cv) / c->fy);
            spread_cm += hypot(Pi[0] - sm[0] / k, Pi[1] - sm[1] / k);
        }
        double dist = spread_px > 0 ? spread_cm / spread_px : 70;
        float at[3];
        fit_backproject(c, (float)cu, (float)cv, (float)(dist - sm[2] / k), at);
        for (int j = 0; j < 3; j++)
            t->T[j] = at[j] - (float)(sm[j] / k);
    }
    for (int it = 0; it < 8; it++) {
        ft_to_camera(t, s);
        if (ft_build(t, s, c, lm, depth, 0))
            return;
        ft_pose_step(t, s);
    }
}

/* The visual confidence c^v (paper Eq. 2, Sec. 5.3), the fraction of the mouth seen, and
 * the per-frame cues of the learned c^v (fit.h FIT_CUE_*; lib/fit/cv.c reads its model). */
#include <math.h>

#include "track_int.h"

/* Eq. 2 with depth: the depth pixels searched for a lip vertex's nearest point, within this
 * many cm of its projection (a radius of 1 to 4 pixels). */
static const float ASSOC_CM = 0.5f;
/* The surface's cosine to the line of sight, at least this (grazing lips). */
static const double MIN_COS = 0.3;
/* FIT_CUE_EXCESS: -log of Eq. 2, capped at EXCESS_CAP (Eq. 2 below exp(-10)). */
static const float EXCESS_CAP = 10.0f, EQ2_FLOOR = 4.54e-5f;
/* FIT_CUE_YAW: |yaw| in units of this many degrees. */
static const double YAW_UNIT_DEG = 45;

/* Eq. 2 (Sec. 5.3): c^v = exp(-sum_i ||v_fit_i - v_depth_i||^2) over the n lip-vector
 * vertices. The paper gives no unit or scale; here the scale is explicit, from the depth noise
 * model, so that c^v reads as the probability that the mouth fit is right:
 *     c^v = exp(-max(0, sum_i (||v_fit_i - v_depth_i||^2 - 2 sigma_i^2)) / (n tol^2))
 * with sigma_i = depth_sigma_cm (z_i / 100 cm)^2 the depth noise at the vertex's distance z_i
 * (Kinect-like: sigma grows as z^2; 1.5 mm at 1 m is avsynth's default, 0.74 mm at 70 cm), so
 * the sum of 2 sigma_i^2 is what a right fit leaves (noise at the nearest of the window's depth
 * points, about twice the per-pixel variance, measured), and tol = cv_tol_cm the RMS misfit
 * beyond the noise at which c^v falls to 1/e. v_fit_i is lip vertex i of the fitted mesh (the
 * user's identity, pose and expression, camera coordinates, cm); v_depth_i the back-projected
 * depth pixel nearest to it within ~0.5 cm of its projection (the ICP correspondence; the
 * nearest rather than the one straight behind so that a lip edge against the open mouth is not
 * counted as a misfit). A vertex without a reading, or off by more than 1 cm, counts 1 cm^2, so
 * an occluder in front of the mouth (several cm nearer) drives c^v to 0.
 * Colour-only there is no v_depth: the same form on the mouth landmarks' 2D residuals (cm at
 * the vertex's distance), the noise 2 (lm_sigma_px z / f)^2 per landmark, tol = cv_tol_2d_cm.
 * Returns that Eq. 2 value: the cue FIT_CUE_EQ2 of the learned c^v (cv_model), or, without
 * a model, scaled by the fraction of the mouth seen (t->seen) and the recovery ramp. */
float ft_visual_confidence(fit_tracker_t *t, const vset_t *s, const fit_camera_t *c,
                           const fit_landmarks_t *lm, const fit_depth_t *depth)
{
    double sum = 0, noise = 0, tol;
    uint32_t n = 0;
    if (depth) {
        tol = t->o.cv_tol_cm;
        for (uint32_t i = 0; i < t->n_mouth; i++) {
            const float *X = s->X + 3 * (t->off_mouth + i);
            float uv[2];
            double e = 1;
            if (fit_project(c, X, uv)) {
                int r = (int)ceilf(ASSOC_CM * c->fx / -X[2]);
                r = r < 1 ? 1 : r > 4 ? 4 : r;
                for (int dv = -r; dv <= r; dv++)
                    for (int du = -r; du <= r; du++) {
                        float d, p[3], pu = uv[0] + (float)du, pv = uv[1] + (float)dv;
                        if (!fit_depth_at(depth, c, pu, pv, 0, &d))
                            continue;
                        fit_backproject(c, pu, pv, d, p);
                        double q = 0;
                        for (int k = 0; k < 3; k++)
                            q += (X[k] - p[k]) * (X[k] - p[k]);
                        if (q < e)
                            e = q;
                    }
            }
            /* What a right fit leaves: the depth noise (twice its variance, measured) and the
             * sampling of the surface by the depth pixels, a pixel of a x a/cos(theta) on the
             * surface (theta its angle to the line of sight; a = z / f), whose nearest sample
             * lies (a^2 + a^2/cos^2)/12 away in the mean. */
            double z = -X[2], sg = t->o.depth_sigma_cm * (z / 100.0) * (z / 100.0);
            double a = z / c->fx, ct = MIN_COS;
            float p[3], nrm[3];
            if (ft_depth_plane(t, depth, c, uv[0], uv[1], p, nrm)) {
                double rl = sqrt(X[0] * X[0] + X[1] * X[1] + X[2] * X[2]);
                ct = fabs(nrm[0] * X[0] + nrm[1] * X[1] + nrm[2] * X[2]) / rl;
                ct = ct < MIN_COS ? MIN_COS : ct;
            }
            sum += e, noise += 2 * sg * sg + a * a * (1 + 1 / (ct * ct)) / 12, n++;
        }
    } else {
        tol = t->o.cv_tol_2d_cm;
        for (uint32_t l = 48; l < N_LM; l++) {
            /* point set 1: the mesh points standing in for iBUG 48-67 */
            uint32_t i = lm->point_set == 1 ? t->pt_ibug[l] : l;
            float X[3];
            ft_landmark_at(t, lm, s->X, i, X);
            float uv[2];
            double e = 1, w = -X[2];
            if (lm->confidence[i] > 0 && fit_project(c, X, uv)) {
                double du = (uv[0] - lm->points[2 * i]) * w / c->fx,
                       dv = (uv[1] - lm->points[2 * i + 1]) * w / c->fy;
                e = du * du + dv * dv;
                if (e > 1)
                    e = 1;
            }
            double sg = t->o.lm_sigma_px * w / c->fx;
            sum += e, noise += 2 * sg * sg, n++;
        }
    }
    double excess = n ? (sum - noise) / n : 1;
    if (excess < 0)
        excess = 0;
    return (float)exp(-excess / (tol * tol));
}

/* The fraction of the mouth seen: of the mouth landmarks those with a confidence (the detector
 * zeroes the ones behind an occluder when it has depth), and with depth, of the lip vertices
 * (pose and expression of s) those whose depth reading is not nearer than the model by more
 * than front_cm; the smaller of the two. */
float ft_mouth_seen(const fit_tracker_t *t, const vset_t *s, const fit_camera_t *c,
                    const fit_landmarks_t *lm, const fit_depth_t *depth)
{
    uint32_t nl = 0, nv = 0;
    for (uint32_t i = 0; i < lm->n_points; i++)
        if (ft_landmark_mouth(t, lm, i) && ft_landmark_inner(t, lm, i))
            nl++, nv += lm->confidence[i] > 0;
    float f = nl ? (float)nv / (float)nl : 1;
    if (depth) {
        uint32_t fg = 0;
        for (uint32_t i = 0; i < t->n_mouth; i++) {
            const float *X = s->X + 3 * (t->off_mouth + i);
            float uv[2], d;
            if (fit_project(c, X, uv) && fit_depth_at(depth, c, uv[0], uv[1], 1, &d) &&
                d < -X[2] - t->o.front_cm)
                fg++;
        }
        float g = 1 - (float)fg / (float)t->n_mouth;
        f = g < f ? g : f;
    }
    return f;
}

/* The cues of the learned c^v (fit.h FIT_CUE_*) into res->cues; eq2 is visual_confidence's
 * value, t->seen this frame's mouth seen, t->w_prev the last frame's expression. */
void ft_frame_cues(fit_tracker_t *t, const vset_t *s, const fit_camera_t *c,
                   const fit_landmarks_t *lm, const fit_depth_t *depth, float eq2,
                   fit_result_t *res)
{
    float *q = res->cues;
    q[FIT_CUE_EQ2] = eq2;
    q[FIT_CUE_EXCESS] = eq2 > EQ2_FLOOR ? -logf(eq2) : EXCESS_CAP;
    q[FIT_CUE_SEEN] = t->seen;
    double sc = 0, mn = 1;
    uint32_t n = 0;
    for (uint32_t i = 0; i < lm->n_points; i++)
        if (ft_landmark_mouth(t, lm, i) && ft_landmark_inner(t, lm, i)) {
            float v = lm->confidence[i] > 0 ? lm->confidence[i] : 0;
            sc += v, n++;
            mn = v < mn ? v : mn;
        }
    q[FIT_CUE_LM_CONF] = n ? (float)(sc / n) : 0;
    q[FIT_CUE_LM_MIN] = n ? (float)mn : 0;
    float fz[3] = {0, 0, 1}, rz[3];
    quat_rotate(t->q, fz, rz);
    q[FIT_CUE_YAW] = (float)(fabs(atan2(rz[0], rz[2])) * 180 / M_PI / YAW_UNIT_DEG);
    q[FIT_CUE_RECOVER] = t->o.cv_recover <= 0 || t->since_hold >= t->o.cv_recover
                             ? 1.0f
                             : (float)t->since_hold / (float)t->o.cv_recover;
    double step = 0, act = 0;
    for (uint32_t j = 0; j < t->NE; j++)
        if (t->exp_mouth[j])
            step += fabs(t->w_exp[j] - t->w_prev[j]), act += t->w_exp[j];
    q[FIT_CUE_STEP] = (float)step;
    q[FIT_CUE_ACTIVITY] = (float)act;
    q[FIT_CUE_FIT_ERR] = res->fit_error;
    uint32_t fg = 0, nd = 0;
    for (uint32_t j = s->ds0; depth && j < s->n; j++) {
        const float *X = s->X + 3 * j;
        float uv[2], d;
        if (fit_project(c, X, uv) && ft_depth_at1(t, depth, c, uv[0], uv[1], &d))
            nd++, fg += d < -X[2] - t->o.front_cm;
    }
    q[FIT_CUE_FRONT] = nd ? (float)fg / (float)nd : 0;
    q[FIT_CUE_PREV_CONF] = t->prev_conf;
    q[FIT_CUE_HELD] = (float)t->mouth_occ;
    t->prev_conf = q[FIT_CUE_LM_CONF];
}

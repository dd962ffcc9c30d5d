/* The visual tracker's identity fit (paper Sec. 5.1): w_id from the first frames' landmarks
 * and depth, with the joint passes (id_joint) for a speaker who does not start neutral. */
#include <stdlib.h>
#include <string.h>

#include "track_int.h"

/* Colour-only identity fits have only the landmarks' 2D residuals, no depth samples: this
 * times id_reg keeps the prior's weight per residual about the same (measured on avsynth
 * actors: stronger priors bias the lip vector more than they steady it). */
static const float COLOUR_ID_REG = 0.5f;

/* The identity set's model coordinates at the current w_id: PI = id_base + id_off + id_U w_id,
 * each row's sum in column order, four rows at a time (independent sums that keep the adder
 * busy; the same doubles as one row after another). */
static void identity_positions(fit_tracker_t *t, uint32_t n)
{
    uint32_t NI = t->NI;
    const float *w = t->w_id;
    size_t rows = 3 * (size_t)n, r = 0;
    for (; r + 4 <= rows; r += 4) {
        double v0 = t->id_base[r] + t->id_off[r], v1 = t->id_base[r + 1] + t->id_off[r + 1],
               v2 = t->id_base[r + 2] + t->id_off[r + 2], v3 = t->id_base[r + 3] + t->id_off[r + 3];
        const float *U0 = t->id_U + r * NI, *U1 = U0 + NI, *U2 = U1 + NI, *U3 = U2 + NI;
        for (uint32_t j = 0; j < NI; j++)
            v0 += U0[j] * w[j], v1 += U1[j] * w[j], v2 += U2[j] * w[j], v3 += U3[j] * w[j];
        t->PI[r] = (float)v0, t->PI[r + 1] = (float)v1, t->PI[r + 2] = (float)v2;
        t->PI[r + 3] = (float)v3;
    }
    for (; r < rows; r++) {
        double v = t->id_base[r] + t->id_off[r];
        const float *U = t->id_U + r * NI;
        for (uint32_t j = 0; j < NI; j++)
            v += U[j] * w[j];
        t->PI[r] = (float)v;
    }
}

/* One identity frame's estimate of w_id (pose and w_id alternating, warm-started from the
 * current w_id), with the current expression t->w_exp held as an offset of the identity set's
 * vertices: 0 on a neutral frame (Sec. 5.1), the frame's fitted expression in the joint passes
 * (id_joint), so that a mouth already moving is explained by the expression rather than
 * absorbed into the identity. The caller averages the frames' estimates (identity_accumulate). */
static int fit_identity(fit_tracker_t *t, const fit_camera_t *c, const fit_landmarks_t *lm,
                        const fit_depth_t *depth, int init)
{
    uint32_t NI = t->NI, n = t->nI;
    if (!t->id_base) {
        /* The identity basis of the sample vertices at the neutral expression, column by
         * column (exact for both model kinds, which are linear in w_id at fixed w_exp). */
        t->id_base = malloc(3 * (size_t)n * sizeof *t->id_base);
        t->id_U = malloc(3 * (size_t)n * NI * sizeof *t->id_U);
        t->id_off = malloc(3 * (size_t)n * sizeof *t->id_off);
        float *e = calloc(NI, sizeof *e), *col = malloc(3 * (size_t)n * sizeof *col);
        if (!t->id_base || !t->id_U || !t->id_off || !e || !col) {
            free(e), free(col);
            return FIT_ENOMEM;
        }
        if (ml_eval_subset(t->m, NULL, NULL, t->idxI, n, t->id_base)) {
            free(e), free(col);
            return FIT_ENOMEM;
        }
        for (uint32_t j = 0; j < NI; j++) {
            e[j] = 1;
            if (ml_eval_subset(t->m, e, NULL, t->idxI, n, col)) {
                free(e), free(col);
                return FIT_ENOMEM;
            }
            e[j] = 0;
            for (size_t r = 0; r < 3 * (size_t)n; r++)
                t->id_U[r * NI + j] = col[r] - t->id_base[r];
        }
        free(e), free(col);
    }
    /* The expression's displacement of the identity set at the current identity (exact for the
     * additive kind, where it does not depend on w_id). */
    int any = 0;
    for (uint32_t j = 0; j < t->NE; j++)
        any |= t->w_exp[j] != 0;
    if (any) {
        if (ml_eval_subset(t->m, t->w_id, t->w_exp, t->idxI, n, t->id_off) ||
            ml_eval_subset(t->m, t->w_id, NULL, t->idxI, n, t->XI))
            return FIT_ENOMEM;
        for (size_t r = 0; r < 3 * (size_t)n; r++)
            t->id_off[r] -= t->XI[r];
    } else {
        memset(t->id_off, 0, 3 * (size_t)n * sizeof *t->id_off);
    }
    vset_t s = {n, N_LM + t->n_ctr + t->n_corner, t->PI, t->XI};
    float reg = depth ? t->o.id_reg : COLOUR_ID_REG * t->o.id_reg;
    for (int it = 0; it < t->o.id_iterations; it++) {
        identity_positions(t, n);
        if (it == 0 && init)
            ft_init_pose(t, &s, c, lm, depth);
        for (int k = 0; k < 2; k++) {
            ft_to_camera(t, &s);
            if (ft_build(t, &s, c, lm, depth, 0.5f))
                return FIT_ENOMEM;
            ft_pose_step(t, &s);
        }
        ft_to_camera(t, &s);
        if (ft_build(t, &s, c, lm, depth, 0.5f))
            return FIT_ENOMEM;
        /* The residuals are linear in w_id about the current one: the solve gives the new w_id
         * directly (the offset rides in the residual, as x0 = w_id). */
        if (ft_normal_equations(t, t->id_U, NULL, NI, t->w_id))
            return FIT_ENOMEM;
        for (uint32_t j = 0; j < NI; j++)
            t->H[(size_t)j * NI + j] += reg;
        if (ft_chol_solve(t->H, t->b, (int)NI) == 0)
            for (uint32_t j = 0; j < NI; j++)
                t->w_id[j] = (float)t->b[j];
    }
    t->pt_basis_ok = 0;
    if (ml_subset_set_identity(t->S, t->w_id))
        return FIT_ENOMEM;
    return FIT_OK;
}

/* This frame's estimate (t->w_id) joins the identity frames': w_id becomes their mean, which
 * averages out the depth and landmark noise of single frames. */
static int identity_accumulate(fit_tracker_t *t)
{
    t->id_done++;
    for (uint32_t j = 0; j < t->NI; j++) {
        t->id_sum[j] += t->w_id[j];
        t->w_id[j] = (float)(t->id_sum[j] / t->id_done);
    }
    t->pt_basis_ok = 0;
    return ml_subset_set_identity(t->S, t->w_id) ? FIT_ENOMEM : FIT_OK;
}

/* An identity frame (Sec. 5.1): the identity estimate at the neutral expression, then
 * id_joint passes that fit the frame's expression at that identity and estimate the identity
 * again with the expression as an offset (a speaker who does not start neutral); the estimate
 * joins the identity frames' mean. w_exp is left at the last pass's expression (0 without
 * passes). 0 or FIT_ENOMEM. */
int ft_identity_frame(fit_tracker_t *t, vset_t *s, const fit_camera_t *c,
                      const fit_landmarks_t *lm, const fit_depth_t *depth)
{
    int init = t->id_done == 0 || t->need_init;
    memset(t->w_exp, 0, t->NE * sizeof *t->w_exp);
    for (int pass = 0; pass <= t->o.id_joint; pass++) {
        if (fit_identity(t, c, lm, depth, init && pass == 0))
            return FIT_ENOMEM;
        if (pass == t->o.id_joint)
            break;
        ml_subset_eval(t->S, t->w_exp, t->PS);
        if (ft_fit_pose_expression(t, s, c, lm, depth, 1))
            return FIT_ENOMEM;
        /* What both of an opposing pair share (mouthLeft plus mouthRight: a wider mouth;
         * jawOpen plus mouthClose: a longer chin with the lips together) is as likely the
         * identity's shape; kept in the offset, the identity compensates for it and every
         * later neutral frame needs it again (the rest bias of fit-rest.sh, RGB-D: mouthRight
         * 0.065 at rest with it, 0.042 without; on the tuning rest take, seed 7401, jawOpen
         * 0.057 and mouthClose 0.050 -> 0.033 and below). Only the pair's difference is the
         * expression's (id_joint_pairs 1: the opposing pairs; 2: also jawOpen/mouthClose). */
        if (t->o.id_joint_pairs)
            for (uint32_t k = 0; k < t->n_pair; k++) {
                float *a = &t->w_exp[t->pair[2 * k]], *b = &t->w_exp[t->pair[2 * k + 1]];
                float common = *a < *b ? *a : *b;
                *a -= common, *b -= common;
            }
        if (t->o.id_joint_pairs > 1 && t->jaw >= 0 && t->close >= 0) {
            float *a = &t->w_exp[t->jaw], *b = &t->w_exp[t->close];
            float common = *a < *b ? *a : *b;
            *a -= common, *b -= common;
        }
    }
    if (!t->o.id_joint_keep)
        memset(t->w_exp, 0, t->NE * sizeof *t->w_exp);
    return identity_accumulate(t);
}

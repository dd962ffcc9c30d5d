/* The visual tracker of paper Sec. 5.1 (identity by ICP on the first neutral frame, then pose
 * and expression per frame from landmarks lifted through the depth) and the visual confidence
 * c^v_t of Eq. 2 (Sec. 5.3).
 *
 * Every term is a scalar residual r(X) of one model vertex X in camera coordinates, in cm,
 * with its gradient g = dr/dX, so one linearisation serves the pose (dX = w x (X - T) + dT),
 * the expression weights (dX = R B_v dw, the identity-baked basis of ml_subset) and the
 * identity weights (dX = R U_v dw_id). With point set 1 (MediaPipe 468) X is instead a point
 * on a model triangle, the barycentric mix of its three corners (data/face-mediapipe.map), and
 * its basis rows the same mix of theirs; the 11 outline points are left out, and each point
 * weighs 68 / (points used) so that the landmarks together weigh as the iBUG 68 do:
 *  - landmark i, 2D: the reprojection error in px times w/f (cm at the vertex's distance w);
 *  - landmark i, depth: the vertex distance minus the depth read at the landmark (median of a
 *    5x5 window, robust to holes), dropped when they disagree by more than reject_cm
 *    (misregistration, occluders). The 2D pair and the depth term together are the distance
 *    to the landmark lifted to 3D through the depth image, the correspondence of Sec. 5.1;
 *  - depth sample j, point-to-plane: n . (X - p) with p the depth point at X's projection
 *    (projective association, ICP [Besl and McKay 1992]) and n the depth surface normal.
 * The pose step is Gauss-Newton (6x6, lightly damped), the expression step a box-constrained
 * [0, 1] quadratic solved by projected Gauss-Seidel with Tikhonov and temporal terms, the
 * identity step a Tikhonov-regularised linear solve; they alternate.
 * The expression priors (issue 10; measured on held-out avsynth actors, RGB-D and H.264
 * colour-only): a strong Tikhonov term (exp_reg 5: mouth Avd 0.19 -> 0.14 cm RGB-D, 0.26 ->
 * 0.19 colour-only on the tuning takes, Cor up too), left/right symmetry (sym_reg) and
 * opposing pairs (pair_reg), each a small further gain.
 * Mouth occlusion (issue 14): depth nearer than the model by front_cm is an occluder, never a
 * correspondence; when less than occ_trust of the mouth is seen (lip vertices not behind an
 * occluder in the depth, mouth landmarks the detector kept) the mouth landmarks get no weight
 * and the mouth expressions are held: the last confident expression (c^v >= conf_cv) relaxing
 * by hold_decay a frame towards the running mean of the confident ones (hold_mean). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "track_int.h"

/* Map points whose reprojection error against the detector exceeds this are the outline
 * points it slides along the silhouette (schemas/facemodel-mediapipe.md): not fitted. */
static const float OUTLINE_ERR_PX = 10.0f;
/* Half the per-frame set's depth samples lie within this of the mouth's centre (its shape),
 * the others anywhere on the face (pose). */
static const float MOUTH_SAMPLE_CM = 5.0f;
/* An expression that moves some lip vertex by more than this (cm per unit weight) is a mouth
 * expression: held under an occluder, in the step cue. */
static const float MOUTH_MOVE_CM = 0.05f;
/* A face to fit has at least this many inner points seen: 8 of the 51 inner iBUG points, as
 * large a share of the 457 inner mesh points. */
enum { MIN_IBUG_SEEN = 8, MIN_MESH_SEEN = 72 };
/* The running mean of the confident expressions (hold_mean): rate per confident frame, a time
 * constant of 50 of them. */
static const float MEAN_RATE = 0.02f;
/* An RMS landmark residual beyond this many reject_cm is not tracking: re-initialise. */
static const float LOST_RESIDUALS = 3;

void fit_opts_default(fit_opts_t *o)
{
    o->use_depth = 1;
    o->id_frames = 3;
    o->id_iterations = 8;
    o->iterations = 4;
    o->id_reg = 0.1f;
    o->exp_reg = 5.0f;
    o->smooth = 1.0f;
    o->reject_cm = 2.0f;
    o->min_score = 0.1f;
    o->depth_sigma_cm = 0.15f;
    o->cv_tol_cm = 0.12f;
    o->lm_sigma_px = 0.8f;
    o->cv_tol_2d_cm = 0.1f;
    o->front_cm = 1.0f;
    o->occ_trust = 0.75f;
    o->hold_decay = 0.95f;
    o->hold_mean = 1.0f;
    o->conf_cv = 0.5f;
    o->max_step = 0.3f;
    o->sym_reg = 10.0f;
    o->pair_reg = 2.0f;
    o->close_le_jaw = 1;
    o->cv_recover = 20;
    o->id_joint = 4;
    o->id_joint_keep = 0;
    /* The identity refit after an open-mouth start (session 10): chosen after n9b-gcathy
     * (0.411 -> 0.176 cm), adopted by bench.d/fit-idclosed.sh's rule, fixed before the seven
     * n10-/n10b- takes were rendered: clear-frame mouth Avd pooled RGB-D 0.189 -> 0.166,
     * colour 0.283 -> 0.269, no take worse (it acted on three). */
    o->id_closed = 0.06f;
    o->id_closed_run = 3;
    o->id_open = 0.15f;
    o->id_joint_pairs = 2;
    o->mouth_prior = NULL;
    o->prior_reg = 10.0f;
    o->prior_reg_2d = 0;
    o->prior_adapt = 2.0f;
    o->lip_wt_2d = 1.0f;
    o->lip_wt = 1.0f;
    o->depth_wt = 0.5f;
    o->mouth_depth_wt = 4.0f;
    o->pose_depth_wt = -1.0f;
    o->exp_reg_2d = -1.0f;
    o->exp_gain_2d = 1.0f;
    /* The colour-only output map (session 11): mlfit loads data/fit-map-2d.txt by default,
     * adopted by bench.d/fit-colour11.sh's rule fixed before the five n11v- takes were
     * rendered: clear-frame mouth Avd pooled 0.2393 -> 0.2148 cm, every take lower, Cor
     * 0.51 -> 0.59, rest bias 0.035 at most; RGB-D untouched. The library has no file. */
    o->exp_map_2d = NULL;
    o->cv_model = NULL;
}

/* Up to max vertices of mask-selected vertices (every k-th), optionally within radius of c. */
static uint32_t pick_vertices(const float *neutral, uint32_t NV, const uint32_t *masks,
                              uint32_t bit, const float *c, float radius, uint32_t max,
                              uint32_t *out)
{
    uint32_t cand = 0;
    for (uint32_t v = 0; v < NV; v++) {
        if (masks && !(masks[v] & bit))
            continue;
        if (c) {
            float dx = neutral[3 * v] - c[0], dy = neutral[3 * v + 1] - c[1],
                  dz = neutral[3 * v + 2] - c[2];
            if (dx * dx + dy * dy + dz * dz > radius * radius)
                continue;
        }
        cand++;
    }
    if (!cand)
        return 0;
    uint32_t stride = (cand + max - 1) / max, k = 0, n = 0;
    for (uint32_t v = 0; v < NV && n < max; v++) {
        if (masks && !(masks[v] & bit))
            continue;
        if (c) {
            float dx = neutral[3 * v] - c[0], dy = neutral[3 * v + 1] - c[1],
                  dz = neutral[3 * v + 2] - c[2];
            if (dx * dx + dy * dy + dz * dz > radius * radius)
                continue;
        }
        if (k++ % stride == 0)
            out[n++] = v;
    }
    return n;
}

/* (Re)build the per-frame and identity vertex sets, their buffers and the per-frame subset,
 * with t->corner_v (the point-set-1 triangle corners, possibly none) after the contour. */
static int make_sets(fit_tracker_t *t, char *err, size_t errsz)
{
    const ml_model_t *m = t->m;
    uint32_t n_lm, n_mouth, nr, nl;
    const uint32_t *lm = ml_landmarks(m, &n_lm), *mouth = ml_mouth_vertices(m, &n_mouth);
    const uint32_t *ctr = ml_contour(m, &nr, &nl);
    uint32_t NV = ml_n_vertices(m), nc = t->n_corner;
    ml_subset_free(t->S), ml_subset_free(t->lip_neutral);
    t->S = t->lip_neutral = NULL;
    free(t->idxS), free(t->idxI), free(t->PS), free(t->XS), free(t->PI), free(t->XI);
    free(t->id_base), free(t->id_U), free(t->id_off);
    t->id_base = t->id_U = t->id_off = NULL;
    float *neutral = malloc(3 * (size_t)NV * sizeof *neutral);
    const uint32_t MAX_DS = 48, MAX_ID = 600;
    t->idxS = malloc((N_LM + t->n_ctr + nc + n_mouth + 2 * MAX_DS) * sizeof *t->idxS);
    t->idxI = malloc((N_LM + t->n_ctr + nc + MAX_ID) * sizeof *t->idxI);
    if (!neutral || !t->idxS || !t->idxI || ml_eval(m, NULL, NULL, neutral)) {
        free(neutral);
        return err_fail(err, errsz, FIT_ENOMEM, "out of memory for the tracker");
    }
    int r_face = ml_region_index(m, "face_narrow");
    if (r_face < 0)
        r_face = ml_region_index(m, "face");
    const uint32_t *masks = r_face >= 0 ? ml_region_masks(m) : NULL;
    uint32_t bit = r_face >= 0 ? 1u << r_face : 0;

    /* Per-frame set: depth samples around the mouth (its shape) and elsewhere on the face
     * (pose). */
    uint32_t n = 0;
    memcpy(t->idxS, lm, N_LM * sizeof *lm), n += N_LM;
    memcpy(t->idxS + n, ctr, t->n_ctr * sizeof *ctr), n += t->n_ctr;
    if (nc)
        memcpy(t->idxS + n, t->corner_v, nc * sizeof *t->corner_v), n += nc;
    t->off_mouth = n;
    memcpy(t->idxS + n, mouth, n_mouth * sizeof *mouth), n += n_mouth;
    float mc[3] = {0, 0, 0};
    for (uint32_t i = 0; i < n_mouth; i++)
        for (int k = 0; k < 3; k++)
            mc[k] += neutral[3 * mouth[i] + k] / (float)n_mouth;
    n += pick_vertices(neutral, NV, masks, bit, mc, MOUTH_SAMPLE_CM, MAX_DS, t->idxS + n);
    n += pick_vertices(neutral, NV, masks, bit, NULL, 0, MAX_DS, t->idxS + n);
    t->nS = n;
    /* Identity set. */
    n = 0;
    memcpy(t->idxI, lm, N_LM * sizeof *lm), n += N_LM;
    memcpy(t->idxI + n, ctr, t->n_ctr * sizeof *ctr), n += t->n_ctr;
    if (nc)
        memcpy(t->idxI + n, t->corner_v, nc * sizeof *t->corner_v), n += nc;
    n += pick_vertices(neutral, NV, masks, bit, NULL, 0, MAX_ID, t->idxI + n);
    t->nI = n;
    free(neutral);
    t->PS = malloc(3 * (size_t)t->nS * sizeof *t->PS);
    t->XS = malloc(3 * (size_t)t->nS * sizeof *t->XS);
    t->PI = malloc(3 * (size_t)t->nI * sizeof *t->PI);
    t->XI = malloc(3 * (size_t)t->nI * sizeof *t->XI);
    if (!t->PS || !t->XS || !t->PI || !t->XI)
        return err_fail(err, errsz, FIT_ENOMEM, "out of memory for the tracker");
    t->S = ml_subset_new(m, t->idxS, t->nS, t->w_id, err, errsz);
    t->lip_neutral = t->S ? ml_subset_new(m, mouth, n_mouth, NULL, err, errsz) : NULL;
    if (!t->S || !t->lip_neutral)
        return FIT_ENOMEM;
    ml_subset_eval(t->lip_neutral, t->w_exp, t->lip);
    return FIT_OK;
}

fit_tracker_t *fit_tracker_new(const ml_model_t *m, const fit_opts_t *o, char *err, size_t errsz)
{
    uint32_t n_lm, n_mouth, nr, nl;
    ml_landmarks(m, &n_lm), ml_mouth_vertices(m, &n_mouth);
    ml_contour(m, &nr, &nl);
    if (n_lm != N_LM || !n_mouth) {
        err_fail(err, errsz, FIT_EMODEL, "the face model needs the 68 iBUG landmarks and mouth vertices");
        return NULL;
    }
    if (nr > 8 || nl > 8) {
        err_fail(err, errsz, FIT_EMODEL, "the face model has more than 8 contour substitutes a side");
        return NULL;
    }
    fit_tracker_t *t = calloc(1, sizeof *t);
    if (!t)
        goto nomem;
    t->m = m;
    if (o)
        t->o = *o;
    else
        fit_opts_default(&t->o);
    t->NI = ml_n_id(m), t->NE = ml_n_exp(m);
    t->n_right = nr, t->n_left = nl, t->n_ctr = nr + nl, t->n_mouth = n_mouth;
    t->w_id = calloc(t->NI + 1, sizeof *t->w_id);
    t->id_sum = calloc(t->NI + 1, sizeof *t->id_sum);
    t->w_exp = calloc(t->NE + 1, sizeof *t->w_exp);
    t->w_prev = calloc(t->NE + 1, sizeof *t->w_prev);
    t->w_out = calloc(t->NE + 1, sizeof *t->w_out);
    t->w_conf = calloc(t->NE + 1, sizeof *t->w_conf);
    t->w_mean = calloc(t->NE + 1, sizeof *t->w_mean);
    t->bnd = malloc(2 * (t->NE + 1) * sizeof *t->bnd);
    t->exp_mouth = calloc(t->NE + 1, 1);
    t->sym = malloc(2 * (t->NE + 1) * sizeof *t->sym);
    t->pair = malloc(2 * (t->NE + 1) * sizeof *t->pair);
    t->lip = calloc(3 * (size_t)n_mouth, sizeof *t->lip);
    uint32_t K = (t->NI > t->NE ? t->NI : t->NE) + 6;
    t->H = malloc((size_t)K * K * sizeof *t->H);
    t->b = malloc(K * sizeof *t->b);
    t->a = malloc(K * sizeof *t->a);
    t->wd = malloc(K * sizeof *t->wd);
    if (!t->w_id || !t->id_sum || !t->w_exp || !t->w_prev || !t->w_out || !t->lip || !t->H || !t->b || !t->a ||
        !t->wd || !t->w_conf || !t->w_mean || !t->bnd || !t->exp_mouth || !t->sym || !t->pair)
        goto nomem;
    if (make_sets(t, err, errsz)) {
        fit_tracker_free(t);
        return NULL;
    }
    /* The expressions that move the lip vector (more than 0.5 mm at some lip vertex): the
     * ones held under a mouth occluder. */
    const float *LB = ml_subset_basis(t->lip_neutral);
    for (uint32_t v = 0; v < 3 * n_mouth; v++)
        for (uint32_t j = 0; j < t->NE; j++)
            if (fabsf(LB[(size_t)v * t->NE + j]) > MOUTH_MOVE_CM)
                t->exp_mouth[j] = 1;
    /* Left/right pairs by name (X_L, X_R) and the opposing pairs. */
    for (uint32_t j = 0; j < t->NE; j++) {
        const char *nm = ml_expr_name(m, j);
        size_t len = nm ? strlen(nm) : 0;
        if (len < 3 || len > ML_NAME_MAX || strcmp(nm + len - 2, "_L"))
            continue;
        char other[ML_NAME_MAX + 1];
        memcpy(other, nm, len + 1);
        other[len - 1] = 'R';
        int k = ml_expr_index(m, other);
        if (k >= 0)
            t->sym[2 * t->n_sym] = j, t->sym[2 * t->n_sym + 1] = (uint32_t)k, t->n_sym++;
    }
    static const char *const opposing[][2] = {{"mouthLeft", "mouthRight"},
                                              {"jawLeft", "jawRight"},
                                              {"mouthSmile_L", "mouthFrown_L"},
                                              {"mouthSmile_R", "mouthFrown_R"}};
    for (size_t k = 0; k < sizeof opposing / sizeof *opposing && t->n_pair <= t->NE; k++) {
        int a = ml_expr_index(m, opposing[k][0]), b = ml_expr_index(m, opposing[k][1]);
        if (a >= 0 && b >= 0)
            t->pair[2 * t->n_pair] = (uint32_t)a, t->pair[2 * t->n_pair + 1] = (uint32_t)b,
            t->n_pair++;
    }
    t->jaw = ml_expr_index(m, "jawOpen");
    t->close = ml_expr_index(m, "mouthClose");
    t->q[0] = 1;
    t->need_init = 1;
    t->since_hold = INT32_MAX;
    return t;
nomem:
    fit_tracker_free(t);
    err_fail(err, errsz, FIT_ENOMEM, "out of memory for the tracker");
    return NULL;
}

void fit_tracker_free(fit_tracker_t *t)
{
    if (!t)
        return;
    ml_subset_free(t->S);
    ml_subset_free(t->lip_neutral);
    free(t->idxS), free(t->idxI), free(t->id_base), free(t->id_U), free(t->id_off);
    free(t->PS), free(t->XS), free(t->PI), free(t->XI);
    free(t->w_id), free(t->id_sum), free(t->w_exp), free(t->w_prev), free(t->w_out), free(t->lip);
    free(t->w_conf), free(t->w_mean), free(t->bnd), free(t->exp_mouth), free(t->sym), free(t->pair);
    free(t->res), free(t->H), free(t->b), free(t->a), free(t->wd), free(t->corner_v);
    free(t->A), free(t->y), free(t->pt_basis), free(t->dmed);
    free(t);
}

int fit_tracker_set_identity(fit_tracker_t *t, const float *w)
{
    memcpy(t->w_id, w, t->NI * sizeof *w);
    t->pt_basis_ok = 0;
    if (ml_subset_set_identity(t->S, t->w_id))
        return FIT_ENOMEM;
    t->id_done = t->o.id_frames > 0 ? t->o.id_frames : 1;
    t->id_closed_state = 3;
    return FIT_OK;
}

void fit_tracker_fix_pose(fit_tracker_t *t, const float q[4], const float T[3])
{
    memcpy(t->q, q, sizeof t->q);
    ft_quat_normalise(t->q);
    memcpy(t->T, T, sizeof t->T);
    t->pose_fixed = 1;
}

void fit_tracker_set_exp_map_2d(fit_tracker_t *t, const float *map) { t->o.exp_map_2d = map; }

void fit_tracker_set_cv_model(fit_tracker_t *t, const fit_cv_model_t *m) { t->o.cv_model = m; }

int fit_tracker_set_mesh_map(fit_tracker_t *t, const corr_map_t *map, char *err, size_t errsz)
{
    uint32_t n_tri;
    const uint32_t *tri = ml_triangles(t->m, &n_tri);
    if (corr_check_model(map, ml_n_vertices(t->m), tri, n_tri, err, errsz))
        return FIT_EMODEL;
    if (t->frames)
        return err_fail(err, errsz, FIT_EARG, "the mesh map must be set before the first frame");
    uint32_t *cv = malloc(3 * N_MESH * sizeof *cv);
    if (!cv)
        return err_fail(err, errsz, FIT_ENOMEM, "out of memory for the mesh map");
    uint32_t nc = 0;
    for (int i = 0; i < N_MESH; i++) {
        const corr_point_t *p = &map->point[i];
        t->pt_outline[i] = p->err_px > OUTLINE_ERR_PX;
        for (int k = 0; k < 3; k++) {
            uint32_t v = tri[3 * p->triangle + k], j = 0;
            while (j < nc && cv[j] != v)
                j++;
            if (j == nc)
                cv[nc++] = v;
            t->pt_c[3 * i + k] = N_LM + t->n_ctr + j;
            t->pt_b[3 * i + k] = p->bary[k];
        }
    }
    memcpy(t->pt_ibug, map->ibug, sizeof t->pt_ibug);
    /* Mouth points: on the neutral mesh within 1 cm of a lip-vector vertex. */
    {
        uint32_t NV = ml_n_vertices(t->m), n_mouth;
        const uint32_t *mouth = ml_mouth_vertices(t->m, &n_mouth);
        float *nv = malloc(3 * (size_t)NV * sizeof *nv);
        if (!nv || ml_eval(t->m, NULL, NULL, nv)) {
            free(nv), free(cv);
            return err_fail(err, errsz, FIT_ENOMEM, "out of memory for the mesh map");
        }
        for (int i = 0; i < N_MESH; i++) {
            float X[3] = {0, 0, 0};
            for (int k = 0; k < 3; k++)
                for (int c = 0; c < 3; c++)
                    X[c] += map->point[i].bary[k] * nv[3 * tri[3 * map->point[i].triangle + k] + c];
            t->pt_mouth[i] = 0;
            for (uint32_t j = 0; j < n_mouth && !t->pt_mouth[i]; j++) {
                const float *M = nv + 3 * mouth[j];
                float d2 = (X[0] - M[0]) * (X[0] - M[0]) + (X[1] - M[1]) * (X[1] - M[1]) +
                           (X[2] - M[2]) * (X[2] - M[2]);
                t->pt_mouth[i] = d2 < 1.0f;
            }
        }
        free(nv);
    }
    free(t->corner_v);
    t->corner_v = cv, t->n_corner = nc;
    t->pt_basis_ok = 0;
    int rc = make_sets(t, err, errsz); /* the subset takes the current w_id */
    if (rc)
        return rc;
    t->have_map = 1;
    return FIT_OK;
}

static void fill_result(fit_tracker_t *t, fit_result_t *res)
{
    memset(res, 0, sizeof *res);
    memcpy(res->rotation, t->q, sizeof t->q);
    memcpy(res->translation, t->T, sizeof t->T);
    res->w_id = t->w_id, res->w_exp = t->w_out, res->lip = t->lip, res->n_lip = t->n_mouth;
}

/* The argument checks of fit_tracker_frame: 0 or FIT_EARG with err set. */
static int check_frame_args(const fit_tracker_t *t, const fit_camera_t *c,
                            const fit_landmarks_t *lm, char *err, size_t errsz)
{
    if (!(c->fx > 0 && c->fy > 0))
        return err_fail(err, errsz, FIT_EARG, "the colour frame has no intrinsics (fx, fy = 0)");
    int has = lm->score > 0 && lm->n_points;
    if (has && lm->point_set > 1)
        return err_fail(err, errsz, FIT_EARG, "landmark point set not 0 (iBUG 68) or 1 (MediaPipe 468)");
    if (has && lm->point_set == 0 && lm->n_points != N_LM)
        return err_fail(err, errsz, FIT_EARG, "point set 0 needs 68 landmarks");
    if (has && lm->point_set == 1 && lm->n_points != N_MESH)
        return err_fail(err, errsz, FIT_EARG, "point set 1 needs 468 landmarks");
    if (has && lm->point_set == 1 && !t->have_map)
        return err_fail(err, errsz, FIT_EARG, "point set 1 needs the mesh map (fit_tracker_set_mesh_map)");
    return FIT_OK;
}

/* Whether the frame has a face to fit: a score of at least min_score and enough inner points
 * seen (8 of the 51 inner iBUG points; as large a share of the 457 inner mesh points). */
static int face_present(const fit_tracker_t *t, const fit_landmarks_t *lm)
{
    int n_seen = 0;
    uint32_t n_lm = lm->point_set == 1 ? N_MESH : N_LM;
    if (lm->score >= t->o.min_score && lm->n_points == n_lm)
        for (uint32_t i = 0; i < n_lm; i++)
            n_seen += ft_landmark_inner(t, lm, i) && lm->confidence[i] > 0;
    return n_seen >= (lm->point_set == 1 ? MIN_MESH_SEEN : MIN_IBUG_SEEN);
}

/* Issue 14: too little of the mouth trustworthy (an occluder in front of it) -> its landmarks
 * get no weight (t->mouth_occ) and its expression is not fitted: the last confident one,
 * relaxing towards the rest expression by hold_decay a frame. s holds this frame's start. */
static void mouth_hold_update(fit_tracker_t *t, vset_t *s, const fit_camera_t *c,
                              const fit_landmarks_t *lm, const fit_depth_t *depth, int first,
                              int identity_now)
{
    ft_to_camera(t, s);
    t->seen = ft_mouth_seen(t, s, c, lm, depth);
    t->mouth_occ = !first && t->seen < t->o.occ_trust;
    if (t->mouth_occ || (first && !identity_now && t->frames > 0))
        t->since_hold = 0;
    else if (t->since_hold < INT32_MAX)
        t->since_hold++;
    if (t->mouth_occ) {
        t->held++;
        for (uint32_t j = 0; j < t->NE; j++)
            if (t->exp_mouth[j]) {
                t->w_conf[j] = t->o.hold_decay * t->w_conf[j] +
                               (1 - t->o.hold_decay) * t->o.hold_mean * t->w_mean[j];
                t->w_exp[j] = t->w_conf[j];
            }
        ml_subset_eval(t->S, t->w_exp, t->PS);
    } else {
        t->held = 0;
    }
}

/* The FIT's weights t->w_out (and so the lip vector v_t): the fitted t->w_exp; colour-only
 * through the output map exp_map_2d (C w + c) and the gain exp_gain_2d on the mouth expressions,
 * clipped to [0, 1], mouthClose <= jawOpen kept (issue 10, session 11: the 2D solve under the
 * Tikhonov prior and the detector's compressed lip motion fits too small a mouth, pucker and
 * stretch not at all; both through 0, so a mouth at rest stays at rest). */
static void output_weights(fit_tracker_t *t)
{
    uint32_t K = t->NE;
    memcpy(t->w_out, t->w_exp, K * sizeof *t->w_out);
    if (t->depth_now || (t->o.exp_gain_2d == 1 && !t->o.exp_map_2d))
        return;
    const float *C = t->o.exp_map_2d;
    for (uint32_t j = 0; j < K; j++) {
        double v = t->w_exp[j];
        if (C) {
            v = C[(size_t)K * K + j]; /* the offset */
            for (uint32_t k = 0; k < K; k++)
                v += (double)C[(size_t)j * K + k] * t->w_exp[k];
        }
        if (t->exp_mouth[j])
            v *= t->o.exp_gain_2d;
        t->w_out[j] = v < 0 ? 0 : v > 1 ? 1 : (float)v;
    }
    if (t->o.close_le_jaw && t->jaw >= 0 && t->close >= 0 && t->w_out[t->close] > t->w_out[t->jaw])
        t->w_out[t->close] = t->w_out[t->jaw];
}

/* The result of a fitted frame: RMS landmark residual, v_t, c^v (Eq. 2 with the recovery
 * ramp), the hold state; the confident expression and its running mean follow. 0 or
 * FIT_ENOMEM. */
static int finish_frame(fit_tracker_t *t, vset_t *s, const fit_camera_t *c,
                        const fit_landmarks_t *lm, const fit_depth_t *depth, int identity_now,
                        fit_result_t *res)
{
    ft_to_camera(t, s);
    if (ft_build(t, s, c, lm, depth, 0))
        return FIT_ENOMEM;
    /* RMS distance to the landmarks: 2D residuals (cm at the vertex) and depth terms. */
    double ss = 0;
    size_t nl = 0;
    for (size_t k = 0; k < t->n_res; k++)
        if (t->res[k].kind <= 1) {
            ss += (double)t->res[k].r * t->res[k].r;
            nl += t->res[k].kind == 0; /* two per landmark */
        }
    nl /= 2;
    output_weights(t);
    ml_subset_eval(t->lip_neutral, t->w_out, t->lip);
    t->frames++;
    fill_result(t, res);
    res->tracked = 1;
    res->identity_fitted = identity_now;
    res->fit_error = nl ? (float)sqrt(ss / (double)nl) : 0;
    t->seen = ft_mouth_seen(t, s, c, lm, depth);
    float eq2 = ft_visual_confidence(t, s, c, lm, depth);
    ft_frame_cues(t, s, c, lm, depth, eq2, res);
    if (t->o.cv_model) {
        const fit_cv_model_t *m = t->o.cv_model;
        int mode = depth ? 0 : 1;
        double z = m->bias[mode];
        for (int k = 0; k < FIT_N_CUES; k++)
            z += (double)m->w[mode][k] * res->cues[k];
        res->c_visual = (float)(1 / (1 + exp(-z)));
    } else {
        res->c_visual = eq2 * t->seen;
        /* Leaving a hold (or a re-initialisation) the expression converges from the held one
         * within max_step and the smoothing: not right yet, whatever the residual says
         * (measured on the tune take: mouth Avd 0.3 cm in the 0.3 s after the hand left while
         * the residual gave c^v 1). */
        if (t->o.cv_recover > 0 && t->since_hold < t->o.cv_recover)
            res->c_visual *= (float)t->since_hold / (float)t->o.cv_recover;
    }
    res->mouth_held = t->mouth_occ;
    res->mouth_seen = t->seen;
    if (!t->mouth_occ && res->c_visual >= t->o.conf_cv) {
        memcpy(t->w_conf, t->w_exp, t->NE * sizeof *t->w_exp);
        for (uint32_t j = 0; j < t->NE; j++)
            t->w_mean[j] += MEAN_RATE * (t->w_exp[j] - t->w_mean[j]);
    }
    t->mouth_occ = 0;
    /* A fit this far off is not tracking: start over from the landmarks next frame. */
    if (res->fit_error > LOST_RESIDUALS * t->o.reject_cm)
        t->need_init = 1;
    return FIT_OK;
}

/* id_closed: the detector's inner-lip gap over the mouth width (point set 0: iBUG 62/66 over
 * the corners 48/54; 1: MediaPipe 13/14 over 61/291), -1 when one of them is not seen. */
static float lip_gap(const fit_landmarks_t *lm)
{
    static const int ibug[4] = {62, 66, 48, 54}, mesh[4] = {13, 14, 61, 291};
    const int *k = lm->point_set == 1 ? mesh : ibug;
    if (lm->n_points != (lm->point_set == 1 ? N_MESH : N_LM))
        return -1;
    for (int i = 0; i < 4; i++)
        if (!(lm->confidence[k[i]] > 0))
            return -1;
    const float *P = lm->points;
    double gap = hypot(P[2 * k[0]] - P[2 * k[1]], P[2 * k[0] + 1] - P[2 * k[1] + 1]),
           wid = hypot(P[2 * k[2]] - P[2 * k[3]], P[2 * k[2] + 1] - P[2 * k[3] + 1]);
    return wid > 0 ? (float)(gap / wid) : -1;
}

/* id_closed's states (t->id_closed_state): 0 the identity frames so far had their lips closed;
 * 1 one had them apart (or unseen): the next frame with closed lips starts the identity over;
 * 2 refitting: the identity frames are the closed-lip frames only, until id_frames of them;
 * 3 done (or off). Returns 1 if this frame may be an identity frame. */
static int id_closed_update(fit_tracker_t *t, const fit_landmarks_t *lm, int id_n)
{
    if (!(t->o.id_closed > 0) || t->id_closed_state == 3)
        return 1;
    float g = lip_gap(lm);
    int closed = g >= 0 && g < t->o.id_closed;
    t->id_closed_run = closed ? t->id_closed_run + 1 : 0;
    /* after the identity frames a frame counts as closed when the lips have been closed for
     * id_closed_run frames in a row (a pause rather than a bilabial inside a word) */
    if (t->id_closed_state > 0)
        closed = t->id_closed_run >= (t->o.id_closed_run > 1 ? t->o.id_closed_run : 1);
    if (t->id_closed_state == 0) {
        if (t->id_done >= id_n) {
            t->id_closed_state = 3;
            return 1;
        }
        /* apart: at or over id_open (default id_closed itself) */
        float open = t->o.id_open > 0 ? t->o.id_open : t->o.id_closed;
        if (!(g >= 0 && g < open))
            t->id_closed_state = 1;
        return 1;
    }
    if (t->id_closed_state == 1 && closed) {
        t->id_done = 0;
        memset(t->id_sum, 0, t->NI * sizeof *t->id_sum);
        t->id_closed_state = 2;
    }
    if (t->id_closed_state == 2 && t->id_done >= id_n)
        t->id_closed_state = 3;
    return t->id_closed_state == 1 || closed;
}

static int tracker_frame(fit_tracker_t *t, const fit_camera_t *c, const fit_landmarks_t *lm,
                         const fit_depth_t *depth, fit_result_t *res, char *err, size_t errsz);

int fit_tracker_frame(fit_tracker_t *t, const fit_camera_t *c, const fit_landmarks_t *lm,
                      const fit_depth_t *depth, fit_result_t *res, char *err, size_t errsz)
{
    int rc = tracker_frame(t, c, lm, depth, res, err, errsz);
    t->pose_fixed = 0; /* fit_tracker_fix_pose holds for one frame */
    return rc;
}

static int tracker_frame(fit_tracker_t *t, const fit_camera_t *c, const fit_landmarks_t *lm,
                         const fit_depth_t *depth, fit_result_t *res, char *err, size_t errsz)
{
    fill_result(t, res);
    int rc = check_frame_args(t, c, lm, err, errsz);
    if (rc)
        return rc;
    if (!t->o.use_depth || (depth && !(depth->cam.fx > 0 && depth->mm)))
        depth = NULL;
    /* A new depth image: the cached medians of the last are stale. */
    if (++t->dgen == 0) {
        if (t->dmed)
            memset(t->dmed, 0, t->n_dmed * sizeof *t->dmed);
        t->dgen = 1;
    }
    if (!face_present(t, lm)) {
        /* Lost: the last pose and weights, no confidence; re-initialise on return. */
        t->need_init = 1;
        return FIT_OK;
    }
    uint32_t n_lm = lm->point_set == 1 ? N_MESH : N_LM;
    for (uint32_t i = 0; i < n_lm; i++) {
        float d;
        t->lift[i] = depth && lm->confidence[i] > 0 &&
                             fit_depth_at(depth, c, lm->points[2 * i], lm->points[2 * i + 1], 2, &d)
                         ? d
                         : 0;
    }
    t->depth_now = depth != NULL;
    vset_t s = {t->nS, t->off_mouth, t->PS, t->XS};
    int identity_now = 0, id_n = t->o.id_frames > 0 ? t->o.id_frames : 1;
    if (id_closed_update(t, lm, id_n) && t->id_done < id_n) {
        if (ft_identity_frame(t, &s, c, lm, depth))
            return err_fail(err, errsz, FIT_ENOMEM, "out of memory in the identity fit");
        identity_now = 1;
        t->need_init = 0;
    }
    ml_subset_eval(t->S, t->w_exp, t->PS);
    int first = identity_now || t->need_init;
    if (t->need_init) {
        memset(t->w_exp, 0, t->NE * sizeof *t->w_exp);
        memset(t->w_conf, 0, t->NE * sizeof *t->w_conf);
        ml_subset_eval(t->S, t->w_exp, t->PS);
        ft_init_pose(t, &s, c, lm, depth);
        t->need_init = 0;
    }
    memcpy(t->w_prev, t->w_exp, t->NE * sizeof *t->w_exp);
    mouth_hold_update(t, &s, c, lm, depth, first, identity_now);
    if (ft_fit_pose_expression(t, &s, c, lm, depth, first) ||
        finish_frame(t, &s, c, lm, depth, identity_now, res))
        return err_fail(err, errsz, FIT_ENOMEM, "out of memory");
    return FIT_OK;
}

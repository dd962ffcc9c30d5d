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
#include <cblas.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <stdio.h>

#include "correspond/correspond.h"
#include "fit.h"

enum { N_LM = 68, N_JAW = 17, N_MESH = CORR_N_POINTS };
/* Map points whose reprojection error against the detector exceeds this are the outline
 * points it slides along the silhouette (schemas/facemodel-mediapipe.md): not fitted. */
static const float OUTLINE_ERR_PX = 10.0f;
/* Colour-only identity fits have only the landmarks' 2D residuals, no depth samples: this
 * times id_reg keeps the prior's weight per residual about the same (measured on avsynth
 * actors: stronger priors bias the lip vector more than they steady it). */
static const float COLOUR_ID_REG = 0.5f;
/* Depth samples on the lip vertices count this much more than elsewhere on the face: the lip
 * vector is the output that matters downstream (Sec. 5.3). */
static const float MOUTH_WT = 4.0f;

typedef struct {
    uint32_t v; /* vertex index in the active vertex set */
    uint32_t v3[3]; /* nv == 3: a surface point, bw-weighted corners (v: its point index) */
    float bw[3];
    uint8_t nv;     /* 1 or 3 */
    float g[3]; /* dr/dX (camera) */
    float r;    /* residual, cm */
    float wt;   /* weight */
    uint8_t kind; /* 0 landmark 2D, 1 landmark depth, 2 depth sample */
} resid_t;

/* A vertex set laid out as [68 landmarks][contour substitutes][mesh-map triangle corners]
 * [depth samples]. */
typedef struct {
    uint32_t n, ds0; /* total, first depth sample */
    const float *P;  /* model coordinates, 3n */
    float *X;        /* camera coordinates, 3n (scratch) */
} vset_t;

struct fit_tracker {
    const ml_model_t *m;
    fit_opts_t o;
    uint32_t NI, NE, n_right, n_left, n_ctr, n_mouth;
    /* Point set 1: per MediaPipe point its triangle's corners as indices into the vertex
     * sets (N_LM + n_ctr + k, the k-th distinct corner), barycentrics, outline flags. */
    uint32_t n_corner, *corner_v; /* distinct corner vertices (model indices) */
    uint32_t pt_c[3 * N_MESH];
    float pt_b[3 * N_MESH];
    uint8_t pt_outline[N_MESH];
    uint32_t pt_ibug[N_LM];
    int have_map;
    /* Per-frame set: [lm][contour][corners][mouth vertices][face depth samples],
     * identity-baked. */
    uint32_t nS, off_mouth;
    uint32_t *idxS;
    ml_subset_t *S, *lip_neutral;
    float *PS, *XS;
    /* Identity-fit set: [lm][contour][face samples]. */
    uint32_t nI;
    uint32_t *idxI;
    float *id_base, *id_U, *id_off, *PI, *XI; /* id_off: the expression's displacement */
    /* State. */
    int id_done, need_init, frames; /* id_done: frames that went into w_id */
    double *id_sum;                  /* sum of the per-frame identity estimates */
    float *w_id, *w_exp, *w_prev, *lip;
    float q[4], T[3];
    float lift[N_MESH]; /* depth at each landmark, cm (0 = none) */
    float init_P[3 * N_MESH], init_Q[3 * N_MESH], init_wt[N_MESH]; /* init_pose scratch */
    /* Scratch. */
    resid_t *res;
    size_t n_res, cap_res;
    double *H, *b, *a, *wd;
    double *A, *y; /* normal_equations rows sqrt(wt) a and right sides, cap_A / cap_y doubles */
    /* Mouth occlusion and priors (issues 10, 14). */
    uint8_t *exp_mouth;     /* per expression: 1 if it moves the lip vertices */
    uint32_t n_sym, n_pair, *sym, *pair; /* index pairs (2 per entry) */
    int jaw, close;         /* jawOpen, mouthClose (-1: the model has none) */
    uint8_t pt_mouth[N_MESH];            /* point set 1: the point lies on the mouth */
    float *w_conf;          /* the last confident expression (held under occlusion) */
    float *w_mean;          /* running mean of the confident expressions (hold_mean) */
    double *bnd;            /* expression_step: per weight lower, upper bound (2 NE) */
    int mouth_occ;          /* this frame: mouth landmarks get no weight */
    int held;               /* frames the mouth has been held */
    int since_hold;         /* frames fitted since the mouth was last held or the pose
                               re-initialised after a loss (cv_recover) */
    float seen;             /* this frame's fraction of the mouth seen */
    float prev_conf;        /* the last frame's mean mouth-landmark confidence (FIT_CUE_PREV_CONF) */
    float *pt_basis; /* point set 1: each point's rows of the per-frame expression basis (3 x NE),
                        the barycentric mix of its corners' rows; valid while pt_basis_ok */
    int pt_basis_ok;
    size_t cap_A, cap_y;
};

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
    o->cv_model = NULL;
}

/* ---- small dense algebra ------------------------------------------------------------------ */

/* Solve the symmetric positive definite n x n system H x = b in place (Cholesky); returns 0,
 * or -1 when H is not positive definite (x untouched). H is destroyed. */
static int chol_solve(double *H, double *b, int n)
{
    for (int j = 0; j < n; j++) {
        double d = H[j * n + j];
        for (int k = 0; k < j; k++)
            d -= H[j * n + k] * H[j * n + k];
        if (!(d > 1e-12))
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

static void quat_normalise(float q[4])
{
    float n = sqrtf(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (int i = 0; i < 4; i++)
        q[i] = n > 0 ? q[i] / n : (i == 0);
}

static void cross(const float a[3], const float b[3], float o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

/* ---- construction -------------------------------------------------------------------------- */

static int fail(char *err, size_t errsz, int code, const char *msg)
{
    if (err && errsz)
        snprintf(err, errsz, "%s", msg);
    return code;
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
        return fail(err, errsz, FIT_ENOMEM, "out of memory for the tracker");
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
    n += pick_vertices(neutral, NV, masks, bit, mc, 5.0f, MAX_DS, t->idxS + n);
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
        return fail(err, errsz, FIT_ENOMEM, "out of memory for the tracker");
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
        fail(err, errsz, FIT_EMODEL, "the face model needs the 68 iBUG landmarks and mouth vertices");
        return NULL;
    }
    if (nr > 8 || nl > 8) {
        fail(err, errsz, FIT_EMODEL, "the face model has more than 8 contour substitutes a side");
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
    if (!t->w_id || !t->id_sum || !t->w_exp || !t->w_prev || !t->lip || !t->H || !t->b || !t->a ||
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
            if (fabsf(LB[(size_t)v * t->NE + j]) > 0.05f)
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
    fail(err, errsz, FIT_ENOMEM, "out of memory for the tracker");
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
    free(t->w_id), free(t->id_sum), free(t->w_exp), free(t->w_prev), free(t->lip);
    free(t->w_conf), free(t->w_mean), free(t->bnd), free(t->exp_mouth), free(t->sym), free(t->pair);
    free(t->res), free(t->H), free(t->b), free(t->a), free(t->wd), free(t->corner_v);
    free(t->A), free(t->y), free(t->pt_basis);
    free(t);
}

int fit_tracker_set_identity(fit_tracker_t *t, const float *w)
{
    memcpy(t->w_id, w, t->NI * sizeof *w);
    t->pt_basis_ok = 0;
    if (ml_subset_set_identity(t->S, t->w_id))
        return FIT_ENOMEM;
    t->id_done = t->o.id_frames > 0 ? t->o.id_frames : 1;
    return FIT_OK;
}

int fit_tracker_set_mesh_map(fit_tracker_t *t, const corr_map_t *map, char *err, size_t errsz)
{
    uint32_t n_tri;
    const uint32_t *tri = ml_triangles(t->m, &n_tri);
    if (corr_check_model(map, ml_n_vertices(t->m), tri, n_tri, err, errsz))
        return FIT_EMODEL;
    if (t->frames)
        return fail(err, errsz, FIT_EARG, "the mesh map must be set before the first frame");
    uint32_t *cv = malloc(3 * N_MESH * sizeof *cv);
    if (!cv)
        return fail(err, errsz, FIT_ENOMEM, "out of memory for the mesh map");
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
            return fail(err, errsz, FIT_ENOMEM, "out of memory for the mesh map");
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

/* ---- residuals ------------------------------------------------------------------------------ */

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
static void landmark_at(const fit_tracker_t *t, const fit_landmarks_t *lm, const float *V,
                        uint32_t i, float out[3])
{
    if (lm->point_set == 1)
        point_at(t, V, i, out);
    else
        memcpy(out, V + 3 * i, 3 * sizeof *out);
}

/* Whether landmark i is one the pose initialisation and the point count use: not the jaw
 * (iBUG 0-16) or the outline points, whose positions follow the silhouette. */
static int landmark_inner(const fit_tracker_t *t, const fit_landmarks_t *lm, uint32_t i)
{
    return lm->point_set == 1 ? !t->pt_outline[i] : i >= N_JAW;
}

/* Whether landmark i lies on the mouth (iBUG 48-67; mesh points within 1 cm of the lips). */
static int landmark_mouth(const fit_tracker_t *t, const fit_landmarks_t *lm, uint32_t i)
{
    return lm->point_set == 1 ? t->pt_mouth[i] : i >= 48;
}

static void to_camera(const fit_tracker_t *t, vset_t *s)
{
    for (uint32_t i = 0; i < s->n; i++) {
        quat_rotate(t->q, s->P + 3 * i, s->X + 3 * i);
        for (int k = 0; k < 3; k++)
            s->X[3 * i + k] += t->T[k];
    }
}

/* Depth point and surface normal (towards the camera) at colour pixel (u, v). */
static int depth_plane(const fit_depth_t *d, const fit_camera_t *c, float u, float v, float p[3],
                       float nrm[3])
{
    float dist, a, b, e, f;
    if (!fit_depth_at(d, c, u, v, 1, &dist))
        return 0;
    /* Two pixels either way (colour pixels; ~0.5 cm at 70 cm for 320x240). */
    const float h = 2.0f;
    if (!fit_depth_at(d, c, u - h, v, 1, &a) || !fit_depth_at(d, c, u + h, v, 1, &b) ||
        !fit_depth_at(d, c, u, v - h, 1, &e) || !fit_depth_at(d, c, u, v + h, 1, &f))
        return 0;
    /* Reject steps (silhouettes, occluder edges): neighbours within 1.5 cm. */
    if (fabsf(a - dist) > 1.5f || fabsf(b - dist) > 1.5f || fabsf(e - dist) > 1.5f ||
        fabsf(f - dist) > 1.5f)
        return 0;
    float pa[3], pb[3], pe[3], pf[3], du[3], dv[3];
    fit_backproject(c, u, v, dist, p);
    fit_backproject(c, u - h, v, a, pa), fit_backproject(c, u + h, v, b, pb);
    fit_backproject(c, u, v - h, e, pe), fit_backproject(c, u, v + h, f, pf);
    for (int k = 0; k < 3; k++)
        du[k] = pb[k] - pa[k], dv[k] = pf[k] - pe[k];
    cross(du, dv, nrm);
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
static int build(fit_tracker_t *t, const vset_t *s, const fit_camera_t *c,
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
            float wt = scale * lm->confidence[i];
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
        if (!(lm->confidence[i] > 0) || (t->mouth_occ && i >= 48))
            continue;
        uint32_t v = i;
        if (i < N_JAW && use[i])
            v = N_LM + (i < 8 ? i : t->n_right + i - 9);
        const float *X = s->X + 3 * v;
        float w = -X[2];
        if (!(w > 1))
            continue;
        float uv[2];
        fit_project(c, X, uv);
        float wt = (i < N_JAW ? 0.3f : 1.0f) * lm->confidence[i];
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
            if (!fit_project(c, X, uv) || !depth_plane(depth, c, uv[0], uv[1], p, nrm))
                continue;
            /* Farther off than reject_cm, or nearer than the model by front_cm (an occluder in
             * front of the face): no correspondence. */
            if (fabsf(p[2] - X[2]) > t->o.reject_cm || p[2] - X[2] > t->o.front_cm)
                continue;
            float r = nrm[0] * (X[0] - p[0]) + nrm[1] * (X[1] - p[1]) + nrm[2] * (X[2] - p[2]);
            float wj = depth_wt * (j < s->ds0 + t->n_mouth && s->ds0 == t->off_mouth ? MOUTH_WT : 1.0f);
            if (push(t, j, nrm, r, wj, 2))
                return -1;
        }
    }
    return 0;
}

/* Gauss-Newton step on the 6 pose parameters. */
static void pose_step(fit_tracker_t *t, const vset_t *s)
{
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
        cross(Y, e->g, J + 3);
        for (int i = 0; i < 6; i++) {
            b[i] -= e->wt * J[i] * e->r;
            for (int j = 0; j <= i; j++)
                H[i * 6 + j] += e->wt * J[i] * J[j];
        }
    }
    for (int i = 0; i < 6; i++) {
        for (int j = 0; j < i; j++)
            H[j * 6 + i] = H[i * 6 + j];
        H[i * 6 + i] += 1e-3 * (1 + H[i * 6 + i]); /* Levenberg-Marquardt damping */
    }
    if (chol_solve(H, b, 6))
        return;
    double w[3] = {b[3], b[4], b[5]};
    float dq[4];
    quat_from_rotvec(w, dq);
    quat_mul(dq, t->q, t->q);
    quat_normalise(t->q);
    for (int i = 0; i < 3; i++)
        t->T[i] += (float)b[i];
}

/* Normal equations of the residuals in weights x of a linear basis (3n rows x K, row-major):
 * H = sum wt a a^T, b = sum wt a (a . x0 - r), formed as A^T A and A^T y from the rows
 * sqrt(wt) a (BLAS: with the 468 mesh points there are ~1400 residuals a frame). Returns 0 or
 * -1 (out of memory for the rows). */
static int normal_equations(fit_tracker_t *t, const float *basis, const float *pt_basis,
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
    float qi[4] = {t->q[0], -t->q[1], -t->q[2], -t->q[3]};
    for (size_t k = 0; k < n; k++) {
        const resid_t *e = &t->res[k];
        double *a = t->A + k * K;
        float h[3];
        quat_rotate(qi, e->g, h); /* R^T g */
        double sw = sqrt(e->wt > 0 ? e->wt : 0);
        for (int i = 0; i < 3; i++)
            h[i] *= (float)sw;
        double ax = 0;
        if (e->nv == 3 && pt_basis) {
            const float *B0 = pt_basis + (size_t)3 * e->v * K;
            for (uint32_t j = 0; j < K; j++) {
                a[j] = h[0] * B0[j] + h[1] * B0[K + j] + h[2] * B0[2 * K + j];
                ax += a[j] * x0[j];
            }
        } else if (e->nv == 3) {
            const float *B0 = basis + (size_t)3 * e->v3[0] * K,
                        *B1 = basis + (size_t)3 * e->v3[1] * K,
                        *B2 = basis + (size_t)3 * e->v3[2] * K;
            float h0[3], h1[3], h2[3];
            for (int i = 0; i < 3; i++)
                h0[i] = e->bw[0] * h[i], h1[i] = e->bw[1] * h[i], h2[i] = e->bw[2] * h[i];
            for (uint32_t j = 0; j < K; j++) {
                a[j] = h0[0] * B0[j] + h0[1] * B0[K + j] + h0[2] * B0[2 * K + j] +
                       h1[0] * B1[j] + h1[1] * B1[K + j] + h1[2] * B1[2 * K + j] +
                       h2[0] * B2[j] + h2[1] * B2[K + j] + h2[2] * B2[2 * K + j];
                ax += a[j] * x0[j];
            }
        } else {
            const float *B0 = basis + (size_t)3 * e->v * K;
            for (uint32_t j = 0; j < K; j++) {
                a[j] = h[0] * B0[j] + h[1] * B0[K + j] + h[2] * B0[2 * K + j];
                ax += a[j] * x0[j];
            }
        }
        t->y[k] = ax - sw * e->r;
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
    if (normal_equations(t, basis, t->have_map ? t->pt_basis : NULL, K, t->w_exp))
        return -1;
    float mu = first ? 0 : t->o.smooth;
    for (uint32_t i = 0; i < K; i++) {
        t->H[(size_t)i * K + i] += t->o.exp_reg + mu;
        t->b[i] += mu * t->w_prev[i];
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
    for (int sweep = 0; sweep < 30; sweep++) {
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
        if (change < 1e-5)
            break;
    }
    for (uint32_t i = 0; i < K; i++)
        t->w_exp[i] = (float)w[i];
    return 0;
}

/* ---- pose initialisation -------------------------------------------------------------------- */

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
    quat_normalise(q);
    float cpf[3] = {(float)cp[0], (float)cp[1], (float)cp[2]}, rc[3];
    quat_rotate(q, cpf, rc);
    for (int k = 0; k < 3; k++)
        T[k] = (float)cq[k] - rc[k];
    return 0;
}

/* Initial pose from the landmarks: rigid alignment to the lifted points when the depth gives
 * enough of them, else a frontal guess scaled by the eye distance and refined in 2D. */
static void init_pose(fit_tracker_t *t, vset_t *s, const fit_camera_t *c,
                      const fit_landmarks_t *lm, const fit_depth_t *depth)
{
    float *P = t->init_P, *Q = t->init_Q, *wt = t->init_wt;
    int n = 0;
    uint32_t n_lm = lm->n_points;
    if (depth) {
        for (uint32_t i = 0; i < n_lm; i++) {
            if (!landmark_inner(t, lm, i) || !(lm->confidence[i] > 0) || !(t->lift[i] > 0))
                continue;
            landmark_at(t, lm, s->P, i, P + 3 * n);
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
            if (!landmark_inner(t, lm, i) || !(lm->confidence[i] > 0))
                continue;
            float Pi[3];
            landmark_at(t, lm, s->P, i, Pi);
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
            if (!landmark_inner(t, lm, i) || !(lm->confidence[i] > 0))
                continue;
            float Pi[3];
            landmark_at(t, lm, s->P, i, Pi);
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
        to_camera(t, s);
        if (build(t, s, c, lm, depth, 0))
            return;
        pose_step(t, s);
    }
}

/* ---- identity fit (Sec. 5.1) ---------------------------------------------------------------- */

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
        for (size_t r = 0; r < 3 * (size_t)n; r++) {
            double v = t->id_base[r] + t->id_off[r];
            const float *U = t->id_U + r * NI;
            for (uint32_t j = 0; j < NI; j++)
                v += U[j] * t->w_id[j];
            t->PI[r] = (float)v;
        }
        if (it == 0 && init)
            init_pose(t, &s, c, lm, depth);
        for (int k = 0; k < 2; k++) {
            to_camera(t, &s);
            if (build(t, &s, c, lm, depth, 0.5f))
                return FIT_ENOMEM;
            pose_step(t, &s);
        }
        to_camera(t, &s);
        if (build(t, &s, c, lm, depth, 0.5f))
            return FIT_ENOMEM;
        /* The residuals are linear in w_id about the current one: the solve gives the new w_id
         * directly (the offset rides in the residual, as x0 = w_id). */
        if (normal_equations(t, t->id_U, NULL, NI, t->w_id))
            return FIT_ENOMEM;
        for (uint32_t j = 0; j < NI; j++)
            t->H[(size_t)j * NI + j] += reg;
        if (chol_solve(t->H, t->b, (int)NI) == 0)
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

/* ---- per frame ------------------------------------------------------------------------------- */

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
static float visual_confidence(fit_tracker_t *t, const vset_t *s, const fit_camera_t *c,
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
                int r = (int)ceilf(0.5f * c->fx / -X[2]);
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
            double a = z / c->fx, ct = 0.3;
            float p[3], nrm[3];
            if (depth_plane(depth, c, uv[0], uv[1], p, nrm)) {
                double rl = sqrt(X[0] * X[0] + X[1] * X[1] + X[2] * X[2]);
                ct = fabs(nrm[0] * X[0] + nrm[1] * X[1] + nrm[2] * X[2]) / rl;
                ct = ct < 0.3 ? 0.3 : ct;
            }
            sum += e, noise += 2 * sg * sg + a * a * (1 + 1 / (ct * ct)) / 12, n++;
        }
    } else {
        tol = t->o.cv_tol_2d_cm;
        for (uint32_t l = 48; l < N_LM; l++) {
            /* point set 1: the mesh points standing in for iBUG 48-67 */
            uint32_t i = lm->point_set == 1 ? t->pt_ibug[l] : l;
            float X[3];
            landmark_at(t, lm, s->X, i, X);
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
static float mouth_seen(const fit_tracker_t *t, const vset_t *s, const fit_camera_t *c,
                        const fit_landmarks_t *lm, const fit_depth_t *depth)
{
    uint32_t nl = 0, nv = 0;
    for (uint32_t i = 0; i < lm->n_points; i++)
        if (landmark_mouth(t, lm, i) && landmark_inner(t, lm, i))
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

static void fill_result(fit_tracker_t *t, fit_result_t *res)
{
    memset(res, 0, sizeof *res);
    memcpy(res->rotation, t->q, sizeof t->q);
    memcpy(res->translation, t->T, sizeof t->T);
    res->w_id = t->w_id, res->w_exp = t->w_exp, res->lip = t->lip, res->n_lip = t->n_mouth;
}

/* The argument checks of fit_tracker_frame: 0 or FIT_EARG with err set. */
static int check_frame_args(const fit_tracker_t *t, const fit_camera_t *c,
                            const fit_landmarks_t *lm, char *err, size_t errsz)
{
    if (!(c->fx > 0 && c->fy > 0))
        return fail(err, errsz, FIT_EARG, "the colour frame has no intrinsics (fx, fy = 0)");
    int has = lm->score > 0 && lm->n_points;
    if (has && lm->point_set > 1)
        return fail(err, errsz, FIT_EARG, "landmark point set not 0 (iBUG 68) or 1 (MediaPipe 468)");
    if (has && lm->point_set == 0 && lm->n_points != N_LM)
        return fail(err, errsz, FIT_EARG, "point set 0 needs 68 landmarks");
    if (has && lm->point_set == 1 && lm->n_points != N_MESH)
        return fail(err, errsz, FIT_EARG, "point set 1 needs 468 landmarks");
    if (has && lm->point_set == 1 && !t->have_map)
        return fail(err, errsz, FIT_EARG, "point set 1 needs the mesh map (fit_tracker_set_mesh_map)");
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
            n_seen += landmark_inner(t, lm, i) && lm->confidence[i] > 0;
    return n_seen >= (lm->point_set == 1 ? 72 : 8);
}

/* Pose and expression alternations of one frame on the per-frame set s (Sec. 5.1). 0 or
 * FIT_ENOMEM. */
static int fit_pose_expression(fit_tracker_t *t, vset_t *s, const fit_camera_t *c,
                               const fit_landmarks_t *lm, const fit_depth_t *depth, int first)
{
    for (int it = 0; it < t->o.iterations; it++) {
        to_camera(t, s);
        if (build(t, s, c, lm, depth, 0.5f))
            return FIT_ENOMEM;
        pose_step(t, s);
        to_camera(t, s);
        if (build(t, s, c, lm, depth, 0.5f))
            return FIT_ENOMEM;
        if (expression_step(t, first))
            return FIT_ENOMEM;
        ml_subset_eval(t->S, t->w_exp, t->PS);
    }
    return FIT_OK;
}

/* An identity frame (Sec. 5.1): the identity estimate at the neutral expression, then
 * id_joint passes that fit the frame's expression at that identity and estimate the identity
 * again with the expression as an offset (a speaker who does not start neutral); the estimate
 * joins the identity frames' mean. w_exp is left at the last pass's expression (0 without
 * passes). 0 or FIT_ENOMEM. */
static int identity_frame(fit_tracker_t *t, vset_t *s, const fit_camera_t *c,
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
        if (fit_pose_expression(t, s, c, lm, depth, 1))
            return FIT_ENOMEM;
    }
    if (!t->o.id_joint_keep)
        memset(t->w_exp, 0, t->NE * sizeof *t->w_exp);
    return identity_accumulate(t);
}

/* Issue 14: too little of the mouth trustworthy (an occluder in front of it) -> its landmarks
 * get no weight (t->mouth_occ) and its expression is not fitted: the last confident one,
 * relaxing towards the rest expression by hold_decay a frame. s holds this frame's start. */
static void mouth_hold_update(fit_tracker_t *t, vset_t *s, const fit_camera_t *c,
                              const fit_landmarks_t *lm, const fit_depth_t *depth, int first,
                              int identity_now)
{
    to_camera(t, s);
    t->seen = mouth_seen(t, s, c, lm, depth);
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

/* The cues of the learned c^v (fit.h FIT_CUE_*) into res->cues; eq2 is visual_confidence's
 * value, t->seen this frame's mouth seen, t->w_prev the last frame's expression. */
static void frame_cues(fit_tracker_t *t, const vset_t *s, const fit_camera_t *c,
                       const fit_landmarks_t *lm, const fit_depth_t *depth, float eq2,
                       fit_result_t *res)
{
    float *q = res->cues;
    q[FIT_CUE_EQ2] = eq2;
    q[FIT_CUE_EXCESS] = eq2 > 4.54e-5f ? -logf(eq2) : 10.0f;
    q[FIT_CUE_SEEN] = t->seen;
    double sc = 0, mn = 1;
    uint32_t n = 0;
    for (uint32_t i = 0; i < lm->n_points; i++)
        if (landmark_mouth(t, lm, i) && landmark_inner(t, lm, i)) {
            float v = lm->confidence[i] > 0 ? lm->confidence[i] : 0;
            sc += v, n++;
            mn = v < mn ? v : mn;
        }
    q[FIT_CUE_LM_CONF] = n ? (float)(sc / n) : 0;
    q[FIT_CUE_LM_MIN] = n ? (float)mn : 0;
    float fz[3] = {0, 0, 1}, rz[3];
    quat_rotate(t->q, fz, rz);
    q[FIT_CUE_YAW] = (float)(fabs(atan2(rz[0], rz[2])) * 180 / M_PI / 45);
    q[FIT_CUE_RECOVER] = t->o.cv_recover <= 0 || t->since_hold >= t->o.cv_recover
                             ? 1.0f
                             : (float)t->since_hold / (float)t->o.cv_recover;
    double step = 0;
    for (uint32_t j = 0; j < t->NE; j++)
        if (t->exp_mouth[j])
            step += fabs(t->w_exp[j] - t->w_prev[j]);
    q[FIT_CUE_STEP] = (float)step;
    q[FIT_CUE_FIT_ERR] = res->fit_error;
    uint32_t fg = 0, nd = 0;
    for (uint32_t j = s->ds0; depth && j < s->n; j++) {
        const float *X = s->X + 3 * j;
        float uv[2], d;
        if (fit_project(c, X, uv) && fit_depth_at(depth, c, uv[0], uv[1], 1, &d))
            nd++, fg += d < -X[2] - t->o.front_cm;
    }
    q[FIT_CUE_FRONT] = nd ? (float)fg / (float)nd : 0;
    q[FIT_CUE_PREV_CONF] = t->prev_conf;
    q[FIT_CUE_HELD] = (float)t->mouth_occ;
    t->prev_conf = q[FIT_CUE_LM_CONF];
}

/* The result of a fitted frame: RMS landmark residual, v_t, c^v (Eq. 2 with the recovery
 * ramp), the hold state; the confident expression and its running mean follow. 0 or
 * FIT_ENOMEM. */
static int finish_frame(fit_tracker_t *t, vset_t *s, const fit_camera_t *c,
                        const fit_landmarks_t *lm, const fit_depth_t *depth, int identity_now,
                        fit_result_t *res)
{
    to_camera(t, s);
    if (build(t, s, c, lm, depth, 0))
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
    ml_subset_eval(t->lip_neutral, t->w_exp, t->lip);
    t->frames++;
    fill_result(t, res);
    res->tracked = 1;
    res->identity_fitted = identity_now;
    res->fit_error = nl ? (float)sqrt(ss / (double)nl) : 0;
    t->seen = mouth_seen(t, s, c, lm, depth);
    float eq2 = visual_confidence(t, s, c, lm, depth);
    frame_cues(t, s, c, lm, depth, eq2, res);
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
            t->w_mean[j] += 0.02f * (t->w_exp[j] - t->w_mean[j]);
    }
    t->mouth_occ = 0;
    /* A fit this far off is not tracking: start over from the landmarks next frame. */
    if (res->fit_error > 3 * t->o.reject_cm)
        t->need_init = 1;
    return FIT_OK;
}

int fit_tracker_frame(fit_tracker_t *t, const fit_camera_t *c, const fit_landmarks_t *lm,
                      const fit_depth_t *depth, fit_result_t *res, char *err, size_t errsz)
{
    fill_result(t, res);
    int rc = check_frame_args(t, c, lm, err, errsz);
    if (rc)
        return rc;
    if (!t->o.use_depth || (depth && !(depth->cam.fx > 0 && depth->mm)))
        depth = NULL;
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
    vset_t s = {t->nS, t->off_mouth, t->PS, t->XS};
    int identity_now = 0;
    if (t->id_done < (t->o.id_frames > 0 ? t->o.id_frames : 1)) {
        if (identity_frame(t, &s, c, lm, depth))
            return fail(err, errsz, FIT_ENOMEM, "out of memory in the identity fit");
        identity_now = 1;
        t->need_init = 0;
    }
    ml_subset_eval(t->S, t->w_exp, t->PS);
    int first = identity_now || t->need_init;
    if (t->need_init) {
        memset(t->w_exp, 0, t->NE * sizeof *t->w_exp);
        memset(t->w_conf, 0, t->NE * sizeof *t->w_conf);
        ml_subset_eval(t->S, t->w_exp, t->PS);
        init_pose(t, &s, c, lm, depth);
        t->need_init = 0;
    }
    memcpy(t->w_prev, t->w_exp, t->NE * sizeof *t->w_exp);
    mouth_hold_update(t, &s, c, lm, depth, first, identity_now);
    if (fit_pose_expression(t, &s, c, lm, depth, first) ||
        finish_frame(t, &s, c, lm, depth, identity_now, res))
        return fail(err, errsz, FIT_ENOMEM, "out of memory");
    return FIT_OK;
}

/* lib/fit's tracker internals, shared by its files (not a public header): the tracker's
 * state, the residual and vertex-set types, and the steps one file calls in another.
 *   track.c       construction, options, the per-frame driver (fit_tracker_frame)
 *   residuals.c   the scalar residuals of landmarks and depth samples (build)
 *   solve.c       the pose, expression and linear solves of Sec. 5.1
 *   pose_init.c   the initial pose from the landmarks
 *   identity.c    the identity fit of the first frames (Sec. 5.1, id_joint)
 *   confidence.c  Eq. 2 (Sec. 5.3), the mouth seen and the learned c^v's cues */
#ifndef AVFACE_FIT_TRACK_INT_H
#define AVFACE_FIT_TRACK_INT_H

#include <stddef.h>
#include <stdint.h>

#include "correspond/correspond.h"
#include "fit.h"
#include "models_int.h"

enum { N_LM = 68, N_JAW = 17, N_MESH = CORR_N_POINTS };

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
/* One depth pixel of the per-frame median cache (ft_depth_at1). */
typedef struct {
    uint32_t stamp; /* the frame (dgen) cm was computed in */
    float cm;       /* the radius-1 median, cm; 0: no reading */
} ft_depth_cell_t;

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
    int id_closed_run;   /* id_closed: consecutive frames with the lips closed */
    int id_closed_state; /* id_closed: 0 watching the identity frames, 1 their lips were apart:
                            waiting for closed ones, 2 refitting on closed frames, 3 done */
    int id_done, need_init, frames; /* id_done: frames that went into w_id */
    double *id_sum;                  /* sum of the per-frame identity estimates */
    float *w_id, *w_exp, *w_prev, *lip;
    float *w_out; /* the FIT's weights: w_exp, colour-only times exp_gain_2d (the lip's) */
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
    int depth_now;          /* this frame has depth */
    int pose_fixed;         /* fit_tracker_fix_pose: this frame's pose is given, not fitted */
    float prev_conf;        /* the last frame's mean mouth-landmark confidence (FIT_CUE_PREV_CONF) */
    float *pt_basis; /* point set 1: each point's rows of the per-frame expression basis (3 x NE),
                        the barycentric mix of its corners' rows; valid while pt_basis_ok */
    int pt_basis_ok;
    size_t cap_A, cap_y;
    /* The radius-1 depth medians of this frame by depth pixel (ft_depth_at1): the depth
     * samples' planes ask for the same pixels in every build of the frame (8 a frame, and the
     * identity frames' many), each a 3 x 3 median. dgen counts frames (never 0). */
    ft_depth_cell_t *dmed;
    size_t n_dmed;
    uint32_t dgen;
};

/* ---- residuals (residuals.c) ---- */

void ft_cross(const float a[3], const float b[3], float o[3]);

/* Landmark i of lm (either point set) on vertex-set coordinates V (only the 68 iBUG vertices
 * themselves for point set 0: no contour sliding). */
void ft_landmark_at(const fit_tracker_t *t, const fit_landmarks_t *lm, const float *V,
                    uint32_t i, float out[3]);

/* Whether landmark i is one the pose initialisation and the point count use: not the jaw
 * (iBUG 0-16) or the outline points, whose positions follow the silhouette. */
int ft_landmark_inner(const fit_tracker_t *t, const fit_landmarks_t *lm, uint32_t i);

/* Whether landmark i lies on the mouth (iBUG 48-67; mesh points within 1 cm of the lips). */
int ft_landmark_mouth(const fit_tracker_t *t, const fit_landmarks_t *lm, uint32_t i);

void ft_to_camera(const fit_tracker_t *t, vset_t *s);

/* fit_depth_at(d, colour, u, v, 1, dist_cm) through t's cache of this frame's medians (the
 * same value; computed once per depth pixel and frame). */
int ft_depth_at1(fit_tracker_t *t, const fit_depth_t *d, const fit_camera_t *colour, float u,
                 float v, float *dist_cm);

/* Depth point and surface normal (towards the camera) at colour pixel (u, v). */
int ft_depth_plane(fit_tracker_t *t, const fit_depth_t *d, const fit_camera_t *c, float u, float v, float p[3],
                   float nrm[3]);

/* Build the residuals of the current pose for vertex set s (camera coordinates in s->X). */
int ft_build(fit_tracker_t *t, const vset_t *s, const fit_camera_t *c,
             const fit_landmarks_t *lm, const fit_depth_t *depth, float depth_wt);

/* ---- solves (solve.c) ---- */

/* Solve the symmetric positive definite n x n system H x = b in place (Cholesky); returns 0,
 * or -1 when H is not positive definite (x untouched). H is destroyed. */
int ft_chol_solve(double *H, double *b, int n);

void ft_quat_normalise(float q[4]);

/* Gauss-Newton step on the 6 pose parameters. */
void ft_pose_step(fit_tracker_t *t, const vset_t *s);

/* Normal equations of the residuals in weights x of a linear basis (3n rows x K, row-major):
 * H = sum wt a a^T, b = sum wt a (a . x0 - r), formed as A^T A and A^T y from the rows
 * sqrt(wt) a (BLAS: with the 468 mesh points there are ~1400 residuals a frame). Returns 0 or
 * -1 (out of memory for the rows). */
int ft_normal_equations(fit_tracker_t *t, const float *basis, const float *pt_basis,
                        uint32_t K, const float *x0);

/* Pose and expression alternations of one frame on the per-frame set s (Sec. 5.1). 0 or
 * FIT_ENOMEM. */
int ft_fit_pose_expression(fit_tracker_t *t, vset_t *s, const fit_camera_t *c,
                           const fit_landmarks_t *lm, const fit_depth_t *depth, int first);

/* ---- pose initialisation (pose_init.c) ---- */

/* Initial pose from the landmarks: rigid alignment to the lifted points when the depth gives
 * enough of them, else a frontal guess scaled by the eye distance and refined in 2D. */
void ft_init_pose(fit_tracker_t *t, vset_t *s, const fit_camera_t *c,
                  const fit_landmarks_t *lm, const fit_depth_t *depth);

/* ---- identity fit (identity.c) ---- */

/* An identity frame (Sec. 5.1): the identity estimate at the neutral expression, then
 * id_joint passes that fit the frame's expression at that identity and estimate the identity
 * again with the expression as an offset (a speaker who does not start neutral); the estimate
 * joins the identity frames' mean. w_exp is left at the last pass's expression (0 without
 * passes). 0 or FIT_ENOMEM. */
int ft_identity_frame(fit_tracker_t *t, vset_t *s, const fit_camera_t *c,
                      const fit_landmarks_t *lm, const fit_depth_t *depth);

/* ---- confidence (confidence.c) ---- */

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
                           const fit_landmarks_t *lm, const fit_depth_t *depth);

/* The fraction of the mouth seen: of the mouth landmarks those with a confidence (the detector
 * zeroes the ones behind an occluder when it has depth), and with depth, of the lip vertices
 * (pose and expression of s) those whose depth reading is not nearer than the model by more
 * than front_cm; the smaller of the two. */
float ft_mouth_seen(const fit_tracker_t *t, const vset_t *s, const fit_camera_t *c,
                    const fit_landmarks_t *lm, const fit_depth_t *depth);

/* The cues of the learned c^v (fit.h FIT_CUE_*) into res->cues; eq2 is visual_confidence's
 * value, t->seen this frame's mouth seen, t->w_prev the last frame's expression. */
void ft_frame_cues(fit_tracker_t *t, const vset_t *s, const fit_camera_t *c,
                   const fit_landmarks_t *lm, const fit_depth_t *depth, float eq2,
                   fit_result_t *res);

#endif

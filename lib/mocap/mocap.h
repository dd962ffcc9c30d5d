/* Marker-driven reconstruction of the database actor's mouth motion (paper Sec. 4.2): the
 * markers of a neutral frame rigidly aligned to the actor's neutral scan; per frame the head
 * pose removed (robust Procrustes start, then joint pose + expression Gauss-Newton steps with
 * outlier down-weighting), the scan deformed by Laplacian mesh editing (Botsch & Sorkine 2008,
 * cotangent weights) with the markers as soft positional constraints, the sparse normal
 * equations factored once with SuiteSparse CHOLMOD and applied per frame through their
 * precomputed linear response (missing markers by the Woodbury identity, no refactoring); the
 * additive model then fitted to the deformed mesh near the markers -> the mouth coefficient
 * vector w_i (expression weights in [0, 1]) and the lip vector v_i (the mouth vertices of w_i on
 * the neutral identity). lib/mocap/mocap.c gives the derivations and the measured reasons.
 *
 * Inputs are in the face model's topology (the scan is an OBJ with the model's vertices) and
 * in cm; marker positions are camera/capture coordinates in cm (lib/c3d gives units). Each
 * marker sits on one model vertex (marker_map.txt).
 *
 * lib/ convention: 0 or a negative MOCAP_E* code, message in the caller's err buffer. */
#ifndef AVFACE_MOCAP_H
#define AVFACE_MOCAP_H

#include <stddef.h>
#include <stdint.h>

#include "model/model.h"
#include "util/err.h"

/* The codes of util/err.h under this module's names (one type: they compare freely). */
#define MOCAP_OK AVF_OK
#define MOCAP_EARG AVF_EARG      /* sizes, indices, too few markers */
#define MOCAP_ENOMEM AVF_ENOMEM
#define MOCAP_ESOLVE AVF_ESOLVE  /* CHOLMOD failed (not positive definite) */

typedef struct {
    float constraint_weight; /* lambda: soft marker constraints vs Laplacian (default 10) */
    float region_radius_cm;  /* deform only scan vertices within this distance of a marker
                                (default 3); the rest stay as the scan (fixed boundary) */
    float exp_reg;           /* Tikhonov weight on ||w||^2 in the expression fit */
    int pose_iterations;     /* joint pose + expression Gauss-Newton steps per frame, each
                                re-weighting the markers (default 3; lib/mocap/mocap.c says why
                                joint rather than alternating) */
    float outlier_cm;        /* a marker farther than this from its predicted position after
                                the pose is down-weighted by (outlier_cm / e)^2, and dropped
                                beyond 3 outlier_cm (swapped labels, jumps; default 1) */
    float fit_radius_cm;     /* the expression fit uses deformed vertices within 2 x this of a
                                marker, weighted exp(-dist^2 / (2 fit_radius^2)) (default 0.2) */
    int laplacian;           /* MOCAP_LAPLACIAN_COTANGENT (default) or _UNIFORM weights */
} mocap_opts_t;

enum { MOCAP_LAPLACIAN_UNIFORM = 0, MOCAP_LAPLACIAN_COTANGENT = 1 };

/* Defaults: constraint_weight 10, region_radius_cm 3, exp_reg 1e-4 (the fit's data term is
 * the weighted mean squared vertex distance in cm^2), pose_iterations 3, outlier_cm 1,
 * fit_radius_cm 0.2, cotangent weights. */
void mocap_opts_default(mocap_opts_t *o);

typedef struct mocap mocap_t;

/* Set up for one actor: model m (borrowed, must outlive the solver), the neutral scan scan_v
 * (3 * ml_n_vertices floats, cm, copied), n_markers markers on vertices marker_vertex[]
 * (copied). Builds the Laplacian of the region around the markers and factors it once.
 * Only ML_KIND_ADDITIVE models (their expression basis does not depend on identity); a Tucker
 * model, fewer than 6 markers, a vertex out of range or bad options fail. NULL on failure with
 * err set. */
mocap_t *mocap_new(const ml_model_t *m, const float *scan_v, uint32_t n_markers,
                   const uint32_t *marker_vertex, const mocap_opts_t *o, char *err, size_t errsz);
void mocap_free(mocap_t *s);

/* Rigid alignment of a neutral frame's markers (3 * n_markers floats, cm; valid[i] 0 = not
 * seen) to the scan (robust weighted Kabsch, expression zero): the model-to-capture pose
 * (mocap_pose) the next frame starts from; the expression warm start is reset to neutral.
 * 0, or MOCAP_EARG (NULL arguments, fewer than 6 valid markers, degenerate positions). */
int mocap_align_neutral(mocap_t *s, const float *markers, const uint8_t *valid, char *err,
                        size_t errsz);

/* One frame: markers (3 * n_markers floats, cm, capture coordinates) with valid[] flags.
 * Out: w (ml_n_exp floats in [0, 1]), v (3 * n_lip floats: ml_mouth_vertices of w on the
 * neutral identity), and when not NULL the deformed mesh (3 * ml_n_vertices, model
 * coordinates) and the RMS marker residual after the fit (cm). Invalid markers are dropped
 * from the pose and the constraints, and so are markers farther than 3 outlier_cm from the
 * fitted face. Frames are warm-started from the previous successful one (or the neutral
 * alignment); a failed frame changes nothing. Not thread-safe on one solver (scratch lives in
 * s). Returns 0, MOCAP_EARG (fewer than 6 valid markers, or fewer than 6 left within
 * 3 outlier_cm of the fit, or NULL arguments), MOCAP_ENOMEM, MOCAP_ESOLVE. */
int mocap_frame(mocap_t *s, const float *markers, const uint8_t *valid, float *w, float *v,
                float *deformed, float *rms_cm, char *err, size_t errsz);

/* Head pose of the last mocap_frame (or of mocap_align_neutral before any frame): model to
 * capture, p_capture = R(q) p_model + t (q = w, x, y, z; t in cm). 0, or MOCAP_EARG when no
 * pose has been estimated yet. */
int mocap_pose(const mocap_t *s, float q[4], float t[3]);

#endif

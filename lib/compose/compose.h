/* Composition of the visual expression and the regressed mouth (paper Sec. 5.4):
 *
 *   w_t = B+ M B w^M_t + B+ (I - M) B w^exp_t
 *
 * B is the face model's expression basis (3V x n_exp, ml_expr_basis for one identity), M the
 * diagonal 0/1 mask of a region's vertex coordinates (the mouth region), B+ = (B^T B)+ B^T the
 * pseudo-inverse. Both n_exp x n_exp products P_M = B+ M B and P_R = B+ (I - M) B are formed
 * once at compose_new (B^T B and B^T M B with OpenBLAS, the pseudo-inverse solve with LAPACKE),
 * so that each frame costs two small matrix-vector products. The result is clamped to [0, 1].
 *
 * lib/ convention: compose_new returns NULL with a message in the caller's err buffer;
 * nothing is printed. A compose_t is immutable after compose_new (apply may run on threads). */
#ifndef AVFACE_COMPOSE_H
#define AVFACE_COMPOSE_H

#include <stddef.h>

#include "model/model.h"

typedef struct compose compose_t;

/* Region name for compose_new: the model's mouth region plus the skin the mouth and jaw
 * expressions move most (lips, chin): see compose.c auto_mask. */
#define COMPOSE_REGION_AUTO "auto"

/* Precompute P_M and P_R for model m, identity w_id (ml_n_id floats; NULL = neutral; for the
 * ICT additive model B does not depend on it) and the region named region (e.g.
 * ML_REGION_MOUTH, or COMPOSE_REGION_AUTO). domain NULL: every vertex is a row of B (the
 * paper's formula); else only the vertices of that region (e.g. "face", the skin) enter the
 * least squares. prior (>= 0, relative to the mean eigenvalue of B^T B; 0 = the paper's
 * B+ exactly) adds prior ||w - w0||^2 to the least squares, w0 taking the mouth and jaw shapes
 * from w^M and the others from w^exp: directions the geometry barely fixes (eye shapes that
 * hardly move the skin) then stay at w0 instead of absorbing residuals:
 *   P_M = (G + l I)^-1 (H + l S),  P_R = (G + l I)^-1 (G - H + l (I - S)),
 * G = B^T B, H = B^T M B, S the 0/1 diagonal of mouth/jaw shapes, l = prior trace(G) / n.
 * NULL on failure with err set ("no region 'x' in the model (regions: ...)", out of memory,
 * solve failure). The model may be freed after this call. */
compose_t *compose_new(const ml_model_t *m, const float *w_id, const char *region,
                       const char *domain, double prior, char *err, size_t errsz);
void compose_free(compose_t *c);

/* Number of expression weights (the length of every vector below). */
size_t compose_n_exp(const compose_t *c);
/* Vertices in the region used for M. */
size_t compose_region_vertices(const compose_t *c);

/* out = clamp(P_M w_mouth + P_R w_exp, 0, 1), n_exp floats each; w_mouth NULL (no MOUTH for
 * this frame) gives out = clamp(w_exp). out may alias neither input. */
void compose_apply(const compose_t *c, const float *w_mouth, const float *w_exp, float *out);

/* The precomputed n_exp x n_exp row-major matrices (for tests and inspection). */
const double *compose_pm(const compose_t *c);
const double *compose_pr(const compose_t *c);

#endif

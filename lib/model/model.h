/* The face model (paper Sec. 3, 5.1): a mesh M = C_r x2 w_id x3 w_exp from identity weights
 * w_id and named expression weights w_exp, with the topology, UVs, region masks, landmark,
 * jaw-contour, lip (mouth) and rigid vertex sets that tracking, composition and rendering use.
 * The file format is schemas/facemodel.md. Two kinds share one evaluation interface:
 *
 *  ML_KIND_ADDITIVE (ICT FaceKit): M = n + U_id w_id + U_exp w_exp. This is the bilinear form
 *    with augmented weights [1, w_id] x [1, w_exp] and a core whose only non-zero slices are
 *    C[:,0,0] = n (neutral), C[:,i,0] = identity mode i, C[:,0,j] = expression delta j; the file
 *    stores exactly those factors (U_exp sparse by vertex, since expressions are local).
 *  ML_KIND_TUCKER (FaceWarehouse, Cao et al. 2014): the data tensor (coordinates x identities
 *    x expressions) reduced by HOSVD to a core C_r (3V x R_id x R_exp) and expression-mode
 *    factor rows d_j (R_exp); identity coordinates u = u_mean + s .* w_id (so w_id ~ N(0,1)
 *    gives plausible people, as for ICT), expression coordinates d = d_0 + sum_j w_j (d_j - d_0)
 *    (blendshape weights in [0,1], as in Cao et al.'s per-user blendshapes), M = C_r x2 u x3 d.
 *
 * For both kinds w_id = 0 is the average (neutral) identity and w_exp = 0 the neutral
 * expression; units are centimetres, +y up, +z towards the viewer. A NULL weight vector means
 * all zeros. Vertex positions are x, y, z floats per vertex.
 *
 * lib/ convention: functions return 0 or a negative ML_E* code with a message in the caller's
 * err buffer; nothing is printed. A loaded model is immutable: evaluation functions only read
 * it and may be called from several threads at once. */
#ifndef AVFACE_MODEL_H
#define AVFACE_MODEL_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "util/err.h"

/* The codes of util/err.h under this module's names (one type: they compare freely). */
#define ML_OK AVF_OK
#define ML_EIO AVF_EIO           /* cannot open / read / write */
#define ML_EFORMAT AVF_EFORMAT   /* not a model file, or inconsistent / corrupt contents */
#define ML_ENOMEM AVF_ENOMEM
#define ML_EARG AVF_EARG         /* bad argument (index out of range, unknown name, wrong size) */

enum { ML_KIND_ADDITIVE = 1, ML_KIND_TUCKER = 2 };

#define ML_MAGIC "AVFMODEL"
#define ML_VERSION 1
#define ML_NAME_MAX 63 /* longest expression / region name */

/* Standard region names (region masks are per-vertex bit sets; see ml_region_index). */
#define ML_REGION_MOUTH "mouth" /* the mouth region: the diagonal matrix M of Sec. 5.4 */

typedef struct ml_model ml_model_t;

/* ---- loading ---------------------------------------------------------------------------- */

/* Map the model file at path read-only and validate it: magic, version, header dimensions
 * (bounded before anything is allocated), every section's offset, size and alignment, the
 * CRCs, every index against its range and every float for finiteness. On success *out is a
 * model the caller frees with ml_free; on failure *out = NULL and err says what is wrong. */
int ml_load(const char *path, ml_model_t **out, char *err, size_t errsz);

/* The same from bytes in memory (copied; the caller keeps buf). */
int ml_load_buffer(const void *buf, size_t len, ml_model_t **out, char *err, size_t errsz);

void ml_free(ml_model_t *m);

/* Write m back to path (bit-identical to the file it was loaded from). */
int ml_save(const ml_model_t *m, const char *path, char *err, size_t errsz);

/* ---- dimensions, names, vertex sets ------------------------------------------------------ */

int ml_kind(const ml_model_t *m);
uint32_t ml_n_vertices(const ml_model_t *m);
uint32_t ml_n_id(const ml_model_t *m);  /* length of w_id */
uint32_t ml_n_exp(const ml_model_t *m); /* length of w_exp */
const char *ml_units(const ml_model_t *m); /* "cm" */

/* Name of expression i (NULL when out of range) and the index of a name (-1 when unknown),
 * e.g. ml_expr_index(m, "jawOpen"). */
const char *ml_expr_name(const ml_model_t *m, uint32_t i);
int ml_expr_index(const ml_model_t *m, const char *name);

/* Triangles (3 vertex indices each) and, when the model has UVs, their per-corner UV indices
 * into ml_uvs (2 floats each); *n_tri / *n_uv get the counts. Pointers live as long as m;
 * ml_tri_uvs returns NULL when the model has no UVs. */
const uint32_t *ml_triangles(const ml_model_t *m, uint32_t *n_tri);
const uint32_t *ml_tri_uvs(const ml_model_t *m);
const float *ml_uvs(const ml_model_t *m, uint32_t *n_uv);

/* Regions: names, and a per-vertex bit set (bit r set = vertex in region r). Regions overlap
 * (the "mouth" region of Sec. 5.4 lies on the face). ml_region_index returns -1 if absent. */
uint32_t ml_n_regions(const ml_model_t *m);
const char *ml_region_name(const ml_model_t *m, uint32_t r);
int ml_region_index(const ml_model_t *m, const char *name);
const uint32_t *ml_region_masks(const ml_model_t *m);
/* Fill mask[0..n_vertices) with 1 for vertices in region r, else 0. ML_EARG if r is bad. */
int ml_region_mask(const ml_model_t *m, uint32_t r, uint8_t *mask);

/* Vertex sets (indices into the model's vertices; pointers live as long as m):
 *   landmarks: the 68 Multi-PIE / iBUG points (Sec. 5.1 tracks them in the colour image);
 *   contour:   substitute jawline vertices, *n_right then *n_left of them, for landmarks 0-7 /
 *              9-16, which slide along the visible jaw contour as the head turns;
 *   mouth:     the n vertices of the lip performance vector v (Sec. 3), evaluated on the
 *              neutral identity (w_id = 0);
 *   rigid:     vertices that move rigidly with the skull, for pose estimation. */
const uint32_t *ml_landmarks(const ml_model_t *m, uint32_t *n);
const uint32_t *ml_contour(const ml_model_t *m, uint32_t *n_right, uint32_t *n_left);
const uint32_t *ml_mouth_vertices(const ml_model_t *m, uint32_t *n);
const uint32_t *ml_rigid_vertices(const ml_model_t *m, uint32_t *n);
/* Index of each model vertex in the source mesh before cropping (ICT: generic_neutral_mesh). */
const uint32_t *ml_source_index(const ml_model_t *m, uint32_t *n_source);
/* Identity weights of the training subjects (Tucker builds; *n = 0 for ICT). Row i, n_id
 * floats, reproduces subject i of the input. */
const float *ml_training_identities(const ml_model_t *m, uint32_t *n);

/* ---- evaluation ------------------------------------------------------------------------- */

/* Full mesh: out (3 * n_vertices floats, caller-owned) = M(w_id, w_exp). w_id has ml_n_id
 * floats, w_exp ml_n_exp (NULL = zeros). Returns 0, or ML_ENOMEM (Tucker scratch). */
int ml_eval(const ml_model_t *m, const float *w_id, const float *w_exp, float *out);

/* Just the vertices idx[0..n) (e.g. the mouth or landmark set): out gets 3 * n floats.
 * Costs O(n) rows of the model, not the whole mesh. ML_EARG if an index is out of range. */
int ml_eval_subset(const ml_model_t *m, const float *w_id, const float *w_exp,
                   const uint32_t *idx, size_t n, float *out);

/* Identity-baked expression basis: for fixed w_id the model is linear in w_exp,
 * M = base + B w_exp. Fills base (3 * n_vertices) and, if B is not NULL, B (3 * n_vertices
 * rows x n_exp columns, row-major): the face expression basis B of Sec. 5.4. */
int ml_expr_basis(const ml_model_t *m, const float *w_id, float *base, float *B);

/* Fast path for a fixed vertex subset: per-vertex base and expression basis precomputed for one
 * identity, so each evaluation is a small dense 3n x n_exp product (the lip vector of Sec. 3 is
 * evaluated every frame on the neutral identity). The subset copies idx; NULL on failure with
 * err set (ML_EARG / ML_ENOMEM reasons). */
typedef struct ml_subset ml_subset_t;
ml_subset_t *ml_subset_new(const ml_model_t *m, const uint32_t *idx, size_t n,
                           const float *w_id, char *err, size_t errsz);
/* Re-bake for another identity. 0 or ML_ENOMEM. */
int ml_subset_set_identity(ml_subset_t *s, const float *w_id);
/* out (3 * n floats) = base + B w_exp for the subset. */
void ml_subset_eval(const ml_subset_t *s, const float *w_exp, float *out);
/* The baked basis (3n x n_exp, row-major), e.g. as a fitting Jacobian. */
const float *ml_subset_basis(const ml_subset_t *s);
void ml_subset_free(ml_subset_t *s);

/* ---- building and writing (mlbuild, tests) ----------------------------------------------- */

/* Everything a model file holds, as plain arrays. For ml_write the caller owns the arrays;
 * the builders allocate theirs, freed by ml_spec_free. Arrays not used by the kind are NULL with count 0. */
typedef struct {
    uint32_t kind;
    uint32_t n_vertices, n_triangles, n_uvs, n_id, n_exp;
    uint32_t core_id, core_exp; /* Tucker ranks R_id, R_exp; additive: n_id and 0 */
    uint32_t exp_nnz;           /* additive: entries of the sparse expression basis */
    uint32_t n_regions, n_landmarks, n_contour_right, n_contour_left, n_mouth, n_rigid;
    uint32_t n_train_id, n_source;
    char units[8];
    char **exp_names;    /* n_exp */
    char **region_names; /* n_regions */
    float *neutral;      /* additive: 3V */
    float *id_basis;     /* additive: 3V x n_id, row-major (row = one coordinate) */
    uint32_t *exp_rowptr; /* additive: V + 1; vertex v's entries are rowptr[v] .. rowptr[v+1] */
    uint16_t *exp_col;   /* additive: exp_nnz expression indices */
    float *exp_val;      /* additive: exp_nnz x 3 displacements */
    float *core;         /* Tucker: 3V x core_id x core_exp, row-major */
    float *id_mean_scale; /* Tucker: 2 x core_id (u_mean, then s) */
    float *exp_coord;    /* Tucker: (n_exp + 1) x core_exp; row 0 is the neutral expression */
    float *id_train;     /* n_train_id x n_id */
    uint32_t *triangles; /* n_triangles x 3 */
    uint32_t *tri_uv;    /* n_triangles x 3 when n_uvs > 0 */
    float *uvs;          /* n_uvs x 2 */
    uint32_t *region_mask; /* V */
    uint32_t *landmarks, *contour, *mouth, *rigid; /* contour: right then left */
    uint32_t *source_index; /* V */
} ml_spec_t;

/* Validate spec (same rules as ml_load) and write it to path. 0 or ML_EFORMAT / ML_EIO. */
int ml_write(const ml_spec_t *spec, const char *path, char *err, size_t errsz);
/* Free a spec made by a builder (every non-NULL array and name). */
void ml_spec_free(ml_spec_t *spec);
/* Bytes the file for spec takes (header, table, aligned sections). */
uint64_t ml_file_size(const ml_spec_t *spec);

/* Region definitions for the ICT builder: vertex index range [first, last] of the source
 * mesh, and whether the vertices are kept in the cropped model. */
typedef struct {
    const char *name;
    uint32_t first, last;
    int keep;
} ml_region_def_t;

/* Progress: called with a stage name and done/total counts (for stderr in the caller). */
typedef void (*ml_progress_fn)(void *ctx, const char *stage, unsigned done, unsigned total);

typedef struct {
    unsigned id_modes;  /* ICT: identity modes kept (first N); 0 = all */
    unsigned id_rank;   /* FaceWarehouse: kept identity rank (0 = all) */
    unsigned exp_rank;  /* FaceWarehouse: kept expression rank (0 = all) */
    float scale;        /* multiply input coordinates by this to get cm (1 for ICT) */
    const ml_region_def_t *regions; /* ICT regions (default: the ICT FaceKit table) */
    unsigned n_regions;
    const uint32_t *contour_right, *contour_left; /* source indices (default: ICT's) */
    unsigned n_contour_right, n_contour_left;
    const char *landmarks_path; /* FaceWarehouse: text file of 68 0-based vertex indices */
    ml_progress_fn progress;
    void *progress_ctx;
} ml_build_opts_t;

/* Defaults: ICT region table and contour sets, id_modes 50, scale 1, full Tucker ranks. */
void ml_build_opts_default(ml_build_opts_t *o);

/* Build from an ICT FaceKit directory: generic_neutral_mesh.obj[.gz], identityNNN.obj[.gz],
 * one <name>.obj[.gz] per name of vertex_indices.json "expressions", and that file's index
 * sets. Crops to the kept regions (remapping every index), triangulates, selects the mouth
 * vertices and the mouth region. *spec is allocated (ml_spec_free). */
int ml_build_ict(const char *dir, const ml_build_opts_t *o, ml_spec_t *spec, char *err,
                 size_t errsz);

/* Build from a FaceWarehouse layout: DIR holds one sub-directory per identity (natural sort
 * order, e.g. Tester_1 ... Tester_150), each with shape_0.obj ... shape_K.obj directly or in
 * a Blendshape/ sub-directory (shape_0 is the neutral expression). HOSVD of the data tensor
 * (LAPACKE SVD of the mode Gram matrices), core reduced to the ranks in o. */
int ml_build_facewarehouse(const char *dir, const ml_build_opts_t *o, ml_spec_t *spec,
                           char *err, size_t errsz);

/* ---- identity.txt ---------------------------------------------------------------------- */

/* The largest |w_id| an identity file may hold: w_id ~ N(0, 1) are plausible people (avsynth
 * draws N(0, 0.7^2)); 100 standard deviations is past any face, and keeps the mesh finite. */
#define ML_ID_WEIGHT_MAX 100.0f

/* An avsynth recording's identity.txt (what facemark-sim reads): the n identity weights, one
 * decimal number a line (blanks around it allowed), '#' comment lines and blank lines skipped,
 * into w[0..n). 0, or ML_EFORMAT with a one-line message naming path and the line (its bytes
 * escaped) when a value is not a number, has anything after it, is NaN, infinite or over
 * ML_ID_WEIGHT_MAX, when there are more or fewer than n, a line is over ML_ID_LINE_MAX bytes
 * or holds a NUL or control byte; ML_EIO on a read error. w may be partly written on failure.
 * The caller owns fp (opened, and closed after). */
#define ML_ID_LINE_MAX 255
int ml_identity_read_fp(FILE *fp, const char *path, float *w, uint32_t n, char *err,
                        size_t errsz);

#endif
